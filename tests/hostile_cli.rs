//! Hostile and extreme input through the `ambient` binary: every case ends with exit 0 or a clean
//! error (exit 1 or clap's 2) naming the problem — never a panic (101), a signal, a hang or a false
//! "wrote". Cases are built here: traversal URIs, huge transforms, stray vertices, FIFOs and device
//! files in place of buffers, cache entries and outputs, oversized images, plots and windows, and
//! subdivision near its guard.

#![allow(clippy::unwrap_used)] // Test helpers, like the tests, fail loudly on unexpected errors.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

use ambient_scene::gltf_write::GltfBuilder;
use ambient_scene::shapes;
use glam::Vec3;
use serde_json::json;

/// Runs `ambient` with a private cache, killed after `limit` (a hang fails the test, it does not
/// stall it).
fn run(cache: &Path, args: &[&str], limit: Duration) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_ambient"))
        .args(args)
        .env("AMBIENT_CACHE_DIR", cache)
        .env("XDG_CONFIG_HOME", cache.join("config"))
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("run ambient");
    let start = Instant::now();
    while child.try_wait().expect("wait").is_none() {
        if start.elapsed() > limit {
            let _ = child.kill();
            panic!("ambient {args:?} ran past {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().expect("output")
}

fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

/// A clean refusal: exit 1 (or clap's 2 for a usage error), the message contains `says`, and no
/// "wrote" line.
fn refused(o: &Output, says: &str) {
    let t = text(o);
    assert!(matches!(o.status.code(), Some(1 | 2)), "exit {:?}: {t}", o.status.code());
    assert!(t.contains(says), "expected '{says}' in: {t}");
    assert!(!t.contains("wrote") && !t.contains("panicked"), "{t}");
}

const SECOND: Duration = Duration::from_secs(60);

/// A cube on a floor as a .gltf whose buffer is the external file `uri` (the buffer itself is
/// written to `bin`).
fn external_scene(dir: &Path, uri: &str, bin: &Path) -> PathBuf {
    let mut b = GltfBuilder::default();
    b.add_mesh(&shapes::plane(Vec3::ZERO, 4.0, 4), "floor", None);
    b.add_mesh(&shapes::cuboid(Vec3::new(0.0, 0.5, 0.0), Vec3::splat(0.5)), "cube", None);
    std::fs::write(bin, &b.bin).unwrap();
    let path = dir.join("scene.gltf");
    std::fs::write(&path, serde_json::to_vec(&b.document(Some(uri))).unwrap()).unwrap();
    path
}

#[test]
fn traversal_uris_read_nothing_outside_the_folder() {
    let root = tempfile::tempdir().unwrap();
    let asset = root.path().join("asset");
    std::fs::create_dir_all(&asset).unwrap();
    let cache = root.path().join("cache");
    for uri in ["../secret.bin", "%2e%2e/secret.bin", "..%2Fsecret.bin"] {
        let scene = external_scene(&asset, uri, &root.path().join("secret.bin"));
        let csv = asset.join("out.csv");
        let o = run(&cache, &["bake", scene.to_str().unwrap(), "--rays", "8", "--csv", csv.to_str().unwrap()], SECOND);
        refused(&o, "outside the asset's folder");
        assert!(text(&o).contains(uri), "the URI is named: {}", text(&o));
        assert!(!csv.exists(), "{uri}: a CSV was written");
        let o = run(
            &cache,
            &["bake", scene.to_str().unwrap(), "--rays", "8", "--allow-outside-uris", "--csv", csv.to_str().unwrap()],
            SECOND,
        );
        assert!(o.status.success(), "{uri} with --allow-outside-uris: {}", text(&o));
        assert!(csv.is_file());
        std::fs::remove_file(&csv).unwrap();
    }
}

#[cfg(unix)]
#[test]
fn special_files_as_buffers_cache_entries_and_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    // A FIFO as the buffer: refused at once, not waited on.
    let fifo = dir.path().join("geometry.bin");
    let scene = external_scene(dir.path(), "geometry.bin", &dir.path().join("unused.bin"));
    assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success(), "mkfifo");
    refused(&run(&cache, &["bake", scene.to_str().unwrap(), "--rays", "8"], SECOND), "not a regular file");
    // /dev/zero behind a link as the buffer: refused, nothing read.
    std::fs::remove_file(&fifo).unwrap();
    std::os::unix::fs::symlink("/dev/zero", &fifo).unwrap();
    let o = run(&cache, &["bake", scene.to_str().unwrap(), "--rays", "8", "--allow-outside-uris"], SECOND);
    refused(&o, "not a regular file");

    // A FIFO in place of a cache entry: the bake is redone, and nothing waits on it.
    std::fs::remove_file(&fifo).unwrap();
    std::fs::copy(dir.path().join("unused.bin"), &fifo).unwrap();
    let o = run(&cache, &["bake", scene.to_str().unwrap(), "--rays", "8"], SECOND);
    assert!(o.status.success(), "{}", text(&o));
    let entry = std::fs::read_dir(&cache)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|e| e == "bake"))
        .unwrap();
    std::fs::remove_file(&entry).unwrap();
    assert!(Command::new("mkfifo").arg(&entry).status().unwrap().success(), "mkfifo");
    let o = run(&cache, &["bake", scene.to_str().unwrap(), "--rays", "8"], SECOND);
    assert!(o.status.success() && text(&o).contains("not a regular file"), "{}", text(&o));
    // A link in place of a cache entry: replaced by the entry, never written through.
    let outside = dir.path().join("outside.bake");
    std::fs::write(&outside, b"outside").unwrap();
    std::fs::remove_file(&entry).unwrap();
    std::os::unix::fs::symlink(&outside, &entry).unwrap();
    let o = run(&cache, &["bake", scene.to_str().unwrap(), "--rays", "8", "--no-cache"], SECOND);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(std::fs::read(&outside).unwrap(), b"outside", "the cache wrote through a link");
    assert!(std::fs::symlink_metadata(&entry).unwrap().is_file(), "the link was not replaced");

    // Outputs onto a device: refused, exit 1, no "wrote", the device untouched.
    let full = dir.path().join("full.csv");
    std::os::unix::fs::symlink("/dev/full", &full).unwrap();
    let o = run(&cache, &["bake", scene.to_str().unwrap(), "--rays", "8", "--csv", full.to_str().unwrap()], SECOND);
    refused(&o, "not a regular file");
    assert!(std::fs::symlink_metadata(&full).unwrap().file_type().is_symlink());
    let dev = dir.path().join("dev.png");
    std::os::unix::fs::symlink("/dev/full", &dev).unwrap();
    refused(&run(&cache, &["plot-eta", "--out", dev.to_str().unwrap()], SECOND), "not a regular file");
    refused(&run(&cache, &["plot-eta", "--out", dir.path().join("fig.jpg").to_str().unwrap()], SECOND), ".png");
    assert!(!dir.path().join("fig.jpg").exists(), "a .jpg was left behind");
}

/// A node scale of 1e20 and a vertex at −1e33 are refused with the vertex and node named; a
/// stray vertex at 3e11 is baked, with the same answer as without it.
#[test]
fn huge_coordinates_are_refused_and_strays_do_not_change_the_bake() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let knot = shapes::torus_knot(2, 3, 1.0, 0.25, 200, 16);
    let write = |name: &str, knot: &shapes::Mesh, scale: f32| {
        let mut b = GltfBuilder::default();
        let n = b.add_mesh(knot, "knot", None);
        b.json["nodes"][n]["scale"] = json!([scale, scale, scale]);
        b.add_mesh(&shapes::plane(Vec3::new(0.0, -1.5, 0.0), 8.0, 32), "floor", None);
        let path = dir.path().join(name);
        std::fs::write(&path, b.to_glb()).unwrap();
        path
    };
    let huge = write("huge.glb", &knot, 1e20);
    refused(&run(&cache, &["bake", huge.to_str().unwrap(), "--rays", "8"], SECOND), "node 0");
    let mut far = knot.clone();
    far.positions[10] = Vec3::new(-1e33, 0.0, 0.0);
    refused(&run(&cache, &["bake", write("far.glb", &far, 1.0).to_str().unwrap(), "--rays", "8"], SECOND), "vertex 10");

    let stats = |path: &Path| {
        let start = Instant::now();
        let o = run(&cache, &["bake", path.to_str().unwrap(), "--rays", "64", "--no-cache", "--stats"], SECOND);
        assert!(o.status.success(), "{}", text(&o));
        let t = text(&o);
        let mean = t.lines().find(|l| l.starts_with("mean V_c")).and_then(|l| l.split_whitespace().last()).unwrap();
        (mean.parse::<f64>().unwrap(), start.elapsed(), t)
    };
    let (clean, t_clean, _) = stats(&write("clean.glb", &knot, 1.0));
    let mut stray = knot.clone();
    stray.positions[10] = Vec3::new(3e11, 0.0, 0.0);
    let (with_stray, t_stray, log) = stats(&write("stray.glb", &stray, 1.0));
    assert!(log.contains("vertex 10 of mesh 0") && log.contains("far outside"), "the stray is named: {log}");
    assert!((clean - with_stray).abs() < 0.02, "mean V_c {clean} clean, {with_stray} with the stray");
    // Logged, not asserted (a timing is for benchmarks): before the robust frame this took minutes.
    eprintln!("bake with a stray vertex: {t_stray:?} (clean {t_clean:?})");
}

/// Sizes an option can make absurd are refused up front, by name.
#[test]
fn oversized_images_plots_windows_and_subdivisions_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let out = dir.path().join("big.exr");
    if common::gpu_available() {
        let args = ["--memory-limit", "256M", "render", "--size", "16384x16384", "--out", out.to_str().unwrap()];
        refused(&run(&cache, &args, SECOND), "memory");
        assert!(!out.exists());
        // A render holds about 30 bytes a pixel, a figure its panels too: estimated at 16 bytes a
        // pixel and without the panels, these had passed their limits by 1.9× and 4×.
        let args = ["--memory-limit", "2100M", "render", "--size", "16384x8192", "--out", out.to_str().unwrap()];
        refused(&run(&cache, &args, SECOND), "memory");
        let fig = dir.path().join("fig.png");
        let args = ["--memory-limit", "1G", "figure3", "--size", "8192x8192", "--out", fig.to_str().unwrap()];
        refused(&run(&cache, &args, SECOND), "a figure of 3 panels");
        assert!(!fig.exists());
        let png = out.with_extension("png");
        refused(&run(&cache, &["render", "--fov", "0", "--out", png.to_str().unwrap()], SECOND), "field of view");
        // Narrower than the f32 view arithmetic resolves: it rendered a blank image and exit 0.
        refused(&run(&cache, &["render", "--fov", "1e-6", "--out", png.to_str().unwrap()], SECOND), "field of view");
        refused(&run(&cache, &["reference", "--fov", "1e-6", "--out", png.to_str().unwrap()], SECOND), "field of view");
        refused(&run(&cache, &["render", "--eye", "1e30,0,0", "--out", png.to_str().unwrap()], SECOND), "within");
    }
    refused(&run(&cache, &["plot-eta", "--width", "100000", "--height", "100000"], SECOND), "16384");
    refused(&run(&cache, &["view", "--window", "100000x100", "--frames", "1"], SECOND), "16384");
    // No frame, no scene: a screenshot of it was written all the same.
    let shot = dir.path().join("shot.png");
    refused(&run(&cache, &["view", "--frames", "0", "--screenshot", shot.to_str().unwrap()], SECOND), "--frames");
    assert!(!shot.exists());
    refused(&run(&cache, &["render", "--size", "0x10", "--out", out.to_str().unwrap()], SECOND), "1 to 16384");
    refused(&run(&cache, &["bake", "--max-edge", "0.0005", "--rays", "8"], SECOND), "vertices");
    refused(&run(&cache, &["--memory-limit", "64M", "bake", "--max-edge", "0.01", "--rays", "8"], SECOND), "memory");
    refused(&run(&cache, &["bake", "--rays", "100000000"], SECOND), "rays");
    refused(&run(&cache, &["compare", "--spp", "0"], SECOND), "spp");
    refused(&run(&cache, &["eta", "--theta", "0:90:0.0001", "--n", "0:1000:0.01"], SECOND), "pairs");
}

/// A mostly degenerate mesh — 30 000 vertices on the origin and one real triangle — renders, framed
/// from its bounding box (it was refused with "the eye and the target must differ", though no
/// camera option was given: the robust extent had taken the real triangle's corners for strays).
#[test]
fn a_mostly_degenerate_mesh_renders() {
    if !common::gpu_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let mut positions = vec![Vec3::ZERO; 30_000];
    positions.extend([Vec3::new(1.0, 0.0, 0.0), Vec3::new(0.0, 1.0, 0.0), Vec3::ZERO]);
    let normals = vec![Vec3::Z; positions.len()];
    let mesh = shapes::Mesh { positions, normals, triangles: vec![[0, 1, 2], [30_000, 30_001, 30_002]] };
    let mut b = GltfBuilder::default();
    b.add_mesh(&mesh, "mostly degenerate", None);
    let scene = dir.path().join("degenerate.glb");
    std::fs::write(&scene, b.to_glb()).unwrap();
    let png = dir.path().join("degenerate.png");
    let o = run(
        &dir.path().join("cache"),
        &["render", scene.to_str().unwrap(), "--rays", "8", "--size", "64x64", "--out", png.to_str().unwrap()],
        SECOND,
    );
    assert!(o.status.success(), "{}", text(&o));
    assert!(png.exists());
}

/// A memory limit in the environment that does not parse is refused by name, as the option's is:
/// ignored, it left the work unbounded without a word.
#[test]
fn a_garbage_memory_limit_in_the_environment_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_ambient"))
        .args(["eta", "--theta", "0", "--n", "1"])
        .env("AMBIENT_CACHE_DIR", dir.path())
        .env("AMBIENT_MEMORY_LIMIT", "garbage")
        .output()
        .expect("run ambient");
    refused(&o, "AMBIENT_MEMORY_LIMIT 'garbage'");
    let o = Command::new(env!("CARGO_BIN_EXE_ambient"))
        .args(["eta", "--theta", "0", "--n", "1"])
        .env("AMBIENT_MEMORY_LIMIT", "2G")
        .output()
        .expect("run ambient");
    assert!(o.status.success(), "{}", text(&o));
}

/// Bad environment maps (`--env`) are refused by name before anything is baked: a missing file, a
/// folder, bytes of neither format, a truncated Radiance file, one whose header claims more texels
/// than its bytes hold, a map that is not 2:1, a NaN texel in
/// an OpenEXR file, a map past `--memory-limit`; negative texels are set to zero with a warning.
#[test]
fn bad_environment_maps_are_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let hdr = |name: &str, w: usize, h: usize| {
        let path = d.join(name);
        let pixels = vec![image::Rgb([0.5f32, 0.5, 0.5]); w * h];
        image::codecs::hdr::HdrEncoder::new(std::fs::File::create(&path).unwrap()).encode(&pixels, w, h).unwrap();
        path
    };
    let exr = |name: &str, value: f32| {
        let path = d.join(name);
        exr::prelude::write_rgb_file(&path, 8, 4, |x, y| {
            if (x, y) == (3, 2) { (value, 0.5f32, 0.5f32) } else { (0.5, 0.5, 0.5) }
        })
        .unwrap();
        path
    };
    let out = d.join("out.png");
    let render = |env: &Path, extra: &[&str]| {
        let mut args = vec!["render", "--env", env.to_str().unwrap(), "--out", out.to_str().unwrap()];
        args.extend_from_slice(if extra.contains(&"--model") { &[] } else { &["--model", "lambert"] });
        args.extend_from_slice(extra);
        run(d, &args, SECOND)
    };
    refused(&render(&d.join("missing.hdr"), &[]), "missing.hdr");
    refused(&render(d, &[]), "not a regular file");
    let junk = d.join("junk.hdr");
    std::fs::write(&junk, b"P6 not a radiance file").unwrap();
    refused(&render(&junk, &[]), "not a Radiance .hdr or OpenEXR");
    let good = hdr("good.hdr", 64, 32);
    let cut = d.join("cut.hdr");
    let bytes = std::fs::read(&good).unwrap();
    std::fs::write(&cut, &bytes[..bytes.len() / 3]).unwrap();
    refused(&render(&cut, &[]), "cut.hdr");
    // A 58-byte file whose header claims 16384x8192 texels: refused before the decoder allocates.
    let lie = d.join("lie.hdr");
    std::fs::write(&lie, b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 8192 +X 16384\n\x02\x02\x40\x00\x80\x80").unwrap();
    refused(&render(&lie, &[]), "lie.hdr: its header says 16384x8192 texels, more than its 58 bytes");
    refused(&render(&hdr("square.hdr", 16, 16), &[]), "twice as wide as it is high, this one is 16x16");
    refused(&render(&exr("nan.exr", f32::NAN), &[]), "texel (3, 2) is not a finite radiance");
    refused(&render(&exr("inf.exr", f32::INFINITY), &[]), "inf.exr: texel (3, 2)");
    refused(&render(&hdr("big.hdr", 512, 256), &["--memory-limit", "1M"]), "big.hdr");
    refused(&render(&good, &["--env-rotation", "nan"]), "--env-rotation");
    refused(&render(&good, &["--env-intensity", "-1"]), "--env-intensity");
    // The viewer checks its own environment options before it opens a window.
    refused(&run(d, &["view", "--frames", "1", "--env-intensity", "-1"], SECOND), "--env-intensity");
    refused(&run(d, &["view", "--frames", "1", "--env", junk.to_str().unwrap()], SECOND), "junk.hdr");
    // Negative texels: a warning, and the image is written.
    if !common::gpu_available() {
        return;
    }
    let o = render(&exr("negative.exr", -2.0), &["--size", "64x36"]);
    let t = text(&o);
    assert!(o.status.success() && t.contains("negative.exr: 1 negative texel values set to 0"), "{t}");
}

/// A part moved far from the rest of the scene is refused naming its node (it baked for minutes,
/// every vertex unoccluded), one moved moderately far is baked with a warning, and a scene of one
/// triangle repeated 10⁵ times by its index buffer and 10⁶ times by nodes at one place ends
/// promptly in `bake` and `render` (the BVH build had been quadratic in the copies: > 60 s; the
/// nodes' three million coincident vertices took 27.5 s to bake and refine).
#[test]
fn far_parts_are_named_and_repeated_triangles_end_promptly() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let knot = shapes::torus_knot(2, 3, 1.0, 0.25, 100, 12);
    for (offset, refuses) in [(2f32.powi(31), true), (400.0, false)] {
        let mut b = GltfBuilder::default();
        b.add_mesh(&shapes::plane(Vec3::new(0.0, -1.5, 0.0), 4.0, 8), "floor", None);
        let n = b.add_mesh(&knot, "knot", None);
        let moved = b.json["nodes"].as_array().unwrap().len();
        let mesh = b.json["nodes"][n]["mesh"].clone();
        b.json["nodes"]
            .as_array_mut()
            .unwrap()
            .push(json!({"mesh": mesh, "name": "moved", "translation": [offset, 0.0, 0.0]}));
        b.json["scenes"][0]["nodes"].as_array_mut().unwrap().push(json!(moved));
        let path = dir.path().join(format!("far{offset}.glb"));
        std::fs::write(&path, b.to_glb()).unwrap();
        let o = run(&cache, &["bake", path.to_str().unwrap(), "--rays", "2", "--no-cache", "--refine", "off"], SECOND);
        let named = format!("node {moved} (\"moved\")");
        if refuses {
            refused(&o, &named);
        } else {
            assert!(o.status.success() && text(&o).contains(&named) && text(&o).contains("away"), "{}", text(&o));
        }
    }

    let corners = vec![Vec3::ZERO, Vec3::X, Vec3::Y];
    let mesh = shapes::Mesh { normals: vec![Vec3::Z; 3], positions: corners, triangles: vec![[0, 1, 2]; 100_000] };
    let mut b = GltfBuilder::default();
    let n = b.add_mesh(&mesh, "repeated", None);
    let one = b.add_mesh(&shapes::Mesh { triangles: vec![[0, 1, 2]], ..mesh.clone() }, "once", None);
    let once = b.json["nodes"][one].clone();
    let first = b.json["nodes"].as_array().unwrap().len();
    b.json["nodes"].as_array_mut().unwrap().extend(std::iter::repeat_n(once, 1_000_000));
    b.json["scenes"][0]["nodes"] = json!([n].into_iter().chain(first..first + 1_000_000).collect::<Vec<_>>());
    let path = dir.path().join("repeated.glb");
    std::fs::write(&path, b.to_glb()).unwrap();
    // 10⁶ nodes placing one triangle at one place (27.5 s with refinement, three million coincident
    // vertices baked): one instance, the rest named in a warning.
    let o = run(&cache, &["bake", path.to_str().unwrap(), "--rays", "8", "--stats"], SECOND);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("triangles     100001"), "{}", text(&o));
    let said = format!(
        "999999 nodes place a mesh exactly where another node places it (node {} repeats node {first}'s",
        first + 1
    );
    assert!(text(&o).contains(&said), "{}", text(&o));
    if common::gpu_available() {
        let png = dir.path().join("repeated.png");
        let args = ["render", path.to_str().unwrap(), "--rays", "8", "--size", "64x64", "--out", png.to_str().unwrap()];
        let o = run(&cache, &args, SECOND);
        assert!(o.status.success() && png.exists(), "{}", text(&o));
    }
}

/// `compare` writes its outputs together: a `--json` that cannot be written (a folder) leaves
/// `--images` and `--error-figure` unwritten too (the images had been written before the JSON
/// failed); with a good `--json` all are written.
#[test]
fn compare_writes_all_its_outputs_or_none() {
    if !common::gpu_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let (images, figure, folder) = (dir.path().join("images"), dir.path().join("err.png"), dir.path().join("taken"));
    std::fs::create_dir_all(&folder).unwrap();
    let sphere = common::root().join("assets/scenes/sphere.glb");
    let args = |json: &Path| {
        let v = [sphere.as_path(), Path::new("--models"), Path::new("lambert"), Path::new("--spp"), Path::new("1")];
        let mut a: Vec<String> =
            std::iter::once("compare".to_owned()).chain(v.iter().map(|p| p.display().to_string())).collect();
        for (flag, p) in [
            ("--size", Path::new("16x16")),
            ("--rays", Path::new("8")),
            ("--images", &images),
            ("--error-figure", &figure),
            ("--json", json),
        ] {
            a.extend([flag.to_owned(), p.display().to_string()]);
        }
        a
    };
    let bad = args(&folder);
    let o = run(&cache, &bad.iter().map(String::as_str).collect::<Vec<_>>(), SECOND);
    refused(&o, "taken");
    assert!(
        std::fs::read_dir(&images).map_or(true, |mut d| d.next().is_none()),
        "images written before the JSON failed"
    );
    assert!(!figure.exists());
    let good = args(&dir.path().join("study.json"));
    let o = run(&cache, &good.iter().map(String::as_str).collect::<Vec<_>>(), SECOND);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(std::fs::read_dir(&images).unwrap().count(), 3, "gpu, reference and error images");
    assert!(figure.exists() && dir.path().join("study.json").exists());
}

/// Every output flag pointed at a bad destination — an existing folder, a link to `/dev/full`, a
/// path under a regular file — is refused naming it before any work (a render had baked and drawn
/// for seconds first; `view` refuses before it opens a window), and the folder is left as it was.
/// An existing folder is a good destination for the flags that take one (`compare --images`,
/// `lut --out`): they write into it.
#[cfg(unix)]
#[test]
fn every_output_flag_refuses_a_bad_destination_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let cache = d.join("cache");
    let scene = common::root().join("assets/scenes/corner.glb");
    let scene = scene.to_str().unwrap();
    std::fs::write(d.join("afile"), b"a file").unwrap();
    let flags: [(&str, &str, &str); 16] = [
        ("render", "--out", ".png"),
        ("reference", "--out", ".png"),
        ("figure3", "--out", ".png"),
        ("figure-sky", "--out", ".png"),
        ("compare", "--error-figure", ".png"),
        ("compare", "--json", ".json"),
        ("compare", "--images", "/"),
        ("bake", "--out", ".bake"),
        ("bake", "--csv", ".csv"),
        ("bake", "--npz", ".npz"),
        ("bake", "--gltf-out", ".glb"),
        ("bake", "--gltf-out", ".gltf"),
        ("lut", "--header", ".h"),
        ("lut", "--out", "/"),
        ("plot-eta", "--out", ".png"),
        ("view", "--screenshot", ".png"),
    ];
    let listing = || {
        let mut names: Vec<String> =
            std::fs::read_dir(d).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        names.sort();
        names
    };
    for bad in ["folder", "full", "afile/under"] {
        for (command, flag, ext) in flags {
            let dest = if ext == "/" {
                if bad == "full" { "afile".to_owned() } else { bad.to_owned() }
            } else {
                format!("{bad}{ext}")
            };
            let path = d.join(&dest);
            match bad {
                "folder" if ext != "/" => std::fs::create_dir_all(&path).unwrap(),
                "full" if !path.exists() => std::os::unix::fs::symlink("/dev/full", &path).unwrap(),
                _ => {}
            }
            let good = bad == "folder" && ext == "/";
            if good && command == "compare" && !common::gpu_available() {
                continue;
            }
            let before = listing();
            let mut args = vec![command, flag, path.to_str().unwrap()];
            args.extend(match command {
                "lut" if flag == "--header" => vec!["--width", "8", "--height", "8", "--out", "tables"],
                "lut" => vec!["--width", "8", "--height", "8"],
                "plot-eta" => vec![],
                "view" => vec!["--frames", "1", scene],
                "bake" => vec!["--rays", "2", scene],
                _ => vec!["--rays", "2", "--size", "16x16", scene],
            });
            let o = run(&cache, &args, SECOND);
            if good {
                // A folder is what these flags take.
                assert!(o.status.success() && text(&o).contains("wrote"), "{args:?}: {}", text(&o));
                continue;
            }
            refused(&o, &dest);
            // Each cause once (the chain had printed "Not a directory (os error 20)" twice).
            let t = text(&o);
            let causes = ["not a regular file", "Not a directory", "is not a folder"];
            assert!(causes.iter().map(|c| t.matches(c).count()).sum::<usize>() == 1, "{t}");
            assert_eq!(listing(), before, "{args:?} changed the folder");
            assert!(!text(&o).contains("GPU adapter"), "{args:?}: refused only after opening the device");
        }
    }
    assert_eq!(std::fs::read(d.join("afile")).unwrap(), b"a file");
}
