//! The viewer in a real window: `ambient view --frames N --screenshot FILE` under Xvfb on lavapipe.
//! The 3D region of the screenshot must match the headless `ambient render` of the same view and
//! model, and `--switch-model-at` must change the image (to the other model's headless render).
//!
//! Tolerance: both images come from the same pipeline, bake, camera and LUT on the same device;
//! only the target differs (the window's `Bgra8UnormSrgb` swapchain with the scene in a viewport,
//! against an `Rgba8UnormSrgb` texture of the region's size). A channel may differ by 2 levels of
//! 255 (the sRGB encode of another format), and 0.5% of the pixels by more (silhouette pixels,
//! should a rasteriser snap a viewport-offset edge differently). A model switch changes the mean
//! by far more (Lambert to Phong adds the specular term k_s·2π·i_a·η: 7.4 levels on average
//! with the default material; asserted: more than 5).

#![allow(clippy::unwrap_used)] // Test helpers, like the tests, fail loudly on unexpected errors.

use std::path::Path;
use std::process::{Child, Command, Stdio};

struct Xvfb {
    child: Child,
    display: String,
    /// One viewer test at a time: run side by side, each one's frames, drawn back to back, starve
    /// the others' bakes (in the background class) and the binary took three times as long.
    _turn: std::sync::MutexGuard<'static, ()>,
}

static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

impl Drop for Xvfb {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Starts Xvfb on a display it picks itself (`-displayfd 1`: race-free when tests run in
/// parallel), or `None` (loudly) where there is none and CI is not set.
fn xvfb() -> Option<Xvfb> {
    let turn = ONE_AT_A_TIME.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    let mut child = match Command::new("Xvfb")
        .args(["-displayfd", "1", "-screen", "0", "1280x800x24", "-nolisten", "tcp"])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
    {
        Ok(c) => c,
        Err(e) if std::env::var("CI").as_deref() == Ok("true") => panic!("CI=true but Xvfb cannot start: {e}"),
        Err(e) => {
            eprintln!("\n!!!!!!!! SKIPPING VIEWER TEST: Xvfb not available ({e}) !!!!!!!!\n");
            return None;
        }
    };
    let mut line = String::new();
    std::io::BufRead::read_line(&mut std::io::BufReader::new(child.stdout.take().unwrap()), &mut line).unwrap();
    let n: u32 = line.trim().parse().unwrap_or_else(|_| panic!("Xvfb did not report its display: '{line}'"));
    Some(Xvfb { child, display: format!(":{n}"), _turn: turn })
}

fn run(cmd: &mut Command) -> String {
    let o = cmd.output().unwrap();
    let text = format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert!(o.status.success(), "{cmd:?} failed:\n{text}");
    text
}

/// (x, y, w, h) of the 3D region the viewer printed.
fn region(out: &str) -> [u32; 4] {
    let line =
        out.lines().find_map(|l| l.strip_prefix("3D region: ")).unwrap_or_else(|| panic!("no region in:\n{out}"));
    let v: Vec<u32> = line.split_whitespace().map(|x| x.parse::<f32>().unwrap().round() as u32).collect();
    [v[0], v[1], v[2], v[3]]
}

/// Pixels beyond 2 levels and the mean absolute difference of `shot`'s region against `reference`.
fn compare(shot: &image::RgbImage, [x, y, w, h]: [u32; 4], reference: &image::RgbImage) -> (usize, f64) {
    assert_eq!(reference.dimensions(), (w, h));
    let (mut outliers, mut sum) = (0, 0.0);
    for j in 0..h {
        for i in 0..w {
            let (a, b) = (shot.get_pixel(x + i, y + j), reference.get_pixel(i, j));
            let d = (0..3).map(|k| (i32::from(a[k]) - i32::from(b[k])).abs()).max().unwrap();
            if d > 2 {
                outliers += 1;
            }
            sum += f64::from(d);
        }
    }
    (outliers, sum / f64::from(w * h))
}

/// `ambient view ARGS` on display `x`, its cache and settings in `dir`.
fn view_on(x: &Xvfb, dir: &Path, args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_ambient"));
    c.arg("view")
        .args(args)
        .env("DISPLAY", &x.display)
        .env("AMBIENT_CACHE_DIR", dir)
        .env("XDG_CONFIG_HOME", dir.join("config"));
    c
}

#[test]
fn viewer_screenshot_matches_the_headless_render_and_switches_models() {
    let Some(x) = xvfb() else { return };
    let dir = tempfile::tempdir().unwrap();
    let bin = env!("CARGO_BIN_EXE_ambient");
    let viewer = |extra: &[&str], shot: &Path| {
        run(Command::new(bin)
            .args(["view", "--frames", "6", "--window", "960x540", "--screenshot"])
            .arg(shot)
            .args(extra)
            .env("DISPLAY", &x.display)
            .env("AMBIENT_CACHE_DIR", dir.path())
            .env("XDG_CONFIG_HOME", dir.path().join("config"))
            .env("RUST_LOG", "warn"))
    };
    let headless_with = |model: &str, [_, _, w, h]: [u32; 4], extra: &[&str]| {
        let out = dir.path().join(format!("{model}-{}-headless.png", extra.len()));
        run(Command::new(bin)
            .args(["render", "--model", model, "--size", &format!("{w}x{h}"), "--out"])
            .arg(&out)
            .args(extra)
            .env("AMBIENT_CACHE_DIR", dir.path()));
        image::open(&out).unwrap().to_rgb8()
    };
    let headless = |model: &str, r: [u32; 4]| headless_with(model, r, &[]);

    let shot_a = dir.path().join("lambert.png");
    let out = viewer(&["--model", "lambert"], &shot_a);
    let r = region(&out);
    assert!(r[2] > 500 && r[3] > 400, "3D region {r:?}");
    let shot_a = image::open(&shot_a).unwrap().to_rgb8();
    assert_eq!(shot_a.dimensions(), (960, 540));
    let lambert = headless("lambert", r);
    let allowed = (0.005 * f64::from(r[2] * r[3])) as usize;
    let (outliers, mean) = compare(&shot_a, r, &lambert);
    eprintln!("viewer vs headless lambert: {outliers} pixels beyond 2 levels, mean |Δ| {mean:.3}");
    assert!(outliers <= allowed, "{outliers} pixels differ by more than 2 levels (allowed {allowed})");

    let shot_b = dir.path().join("switched.png");
    viewer(&["--model", "lambert", "--switch-model-at", "3:phong"], &shot_b);
    let shot_b = image::open(&shot_b).unwrap().to_rgb8();
    let phong = headless("phong", r);
    let (outliers, mean) = compare(&shot_b, r, &phong);
    eprintln!("switched viewer vs headless phong: {outliers} beyond 2 levels, mean |Δ| {mean:.3}");
    assert!(outliers <= allowed, "after the switch {outliers} pixels differ from the phong render");
    let (_, change) = compare(&shot_b, r, &lambert);
    eprintln!("lambert → phong changes the region by {change:.2} levels on average");
    assert!(change > 5.0, "the model switch did not change the image (mean |Δ| {change:.3} levels)");
    // Under the built-in sky, turned: the viewer draws what `render --env` draws, and not what it
    // draws under the uniform sky.
    let sky = ["--env", "built-in", "--env-rotation", "120"];
    let shot_c = dir.path().join("sky.png");
    // Every triangle on both sides: the irradiance read at each fragment's normal shows what the
    // levels of detail move more than the uniform sky's V_c does.
    viewer(&[&["--model", "lambert", "--lod", "off"][..], &sky].concat(), &shot_c);
    let shot_c = image::open(&shot_c).unwrap().to_rgb8();
    let (outliers, mean) = compare(&shot_c, r, &headless_with("lambert", r, &sky));
    eprintln!("viewer vs headless lambert under the built-in sky: {outliers} beyond 2 levels, mean |Δ| {mean:.3}");
    assert!(outliers <= allowed, "under the sky {outliers} pixels differ from the headless render");
    let (_, change) = compare(&shot_c, r, &lambert);
    assert!(change > 5.0, "the sky did not change the image (mean |Δ| {change:.3} levels)");
    // The panel is in the screenshot: its left strip is not the black of an empty view.
    let panel_mean = (0..r[0]).map(|i| f64::from(shot_a.get_pixel(i, 270)[0])).sum::<f64>() / f64::from(r[0]);
    assert!(panel_mean > 10.0, "no panel in the screenshot");
    // Its background, right of the widgets, is egui's dark panel fill (grey 27) from top to
    // bottom: the cached panel's clear colour stands for it, encoded for the frame's format.
    let column = r[0] - 5;
    for y in (0..540).step_by(7) {
        let p = shot_a.get_pixel(column, y).0;
        assert!(p.iter().all(|&c| c.abs_diff(27) <= 1), "panel background at ({column}, {y}) is {p:?}, not grey 27");
    }
}

/// A scene that cannot be loaded: a scripted run ends with the loader's error naming the file (an
/// interactive one shows it in the panel and keeps the current scene).
#[test]
fn viewer_reports_a_bad_scene() {
    let Some(x) = xvfb() else { return };
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("broken.glb");
    std::fs::write(&bad, b"glTF not really").unwrap();
    let o = view_on(&x, dir.path(), &["--frames", "3"]).arg(&bad).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(err.contains("broken.glb"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

/// Without a display server, `ambient` says so, renders the default view to a PNG and prints its path.
#[test]
fn without_a_display_the_viewer_writes_a_png() {
    if ambient_render::gpu::GpuContext::headless().is_err() && std::env::var("CI").as_deref() != Ok("true") {
        eprintln!("\n!!!!!!!! SKIPPING: no GPU adapter !!!!!!!!\n");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_ambient"))
        .current_dir(dir.path())
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .env("AMBIENT_CACHE_DIR", dir.path())
        .env("XDG_CONFIG_HOME", dir.path().join("config"))
        .output()
        .unwrap();
    let (out, err) = (String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert!(o.status.success(), "{out}{err}");
    assert!(err.contains("no display server"), "{err}");
    assert!(err.contains("wrote") && err.contains("ambient-view.png") && !out.contains("wrote"), "{out}{err}");
    let png = image::open(dir.path().join("ambient-view.png")).unwrap().to_rgb8();
    assert_eq!(png.dimensions(), (1280, 720));
}

/// A window larger than the display (9000×100 on a 1280×800 screen): the display would resize it
/// on every frame, and the surface would never match it. The viewer clamps the request with a
/// warning and a scripted run ends with its screenshot (it had spun for ever, drawing nothing).
#[test]
fn an_oversized_window_is_clamped_and_the_run_ends() {
    let Some(x) = xvfb() else { return };
    let dir = tempfile::tempdir().unwrap();
    let shot = dir.path().join("wide.png");
    let mut child = view_on(&x, dir.path(), &["--frames", "2", "--rays", "16", "--window", "9000x100", "--screenshot"])
        .arg(&shot)
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/scenes/sphere.glb"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = std::time::Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > std::time::Duration::from_secs(120) {
            let _ = child.kill();
            panic!("the viewer with --window 9000x100 --frames 2 did not end within 120 s");
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("larger than the display"), "{err}");
    let png = image::open(&shot).unwrap().to_rgb8();
    assert_eq!(png.dimensions(), (1280, 100), "the window is clamped to the display's width");
}

/// One rule for the ray count at every entry point: `view --rays 8192` bakes with 8192 rays, and so
/// does a re-bake after the panel has been drawn (the panel's slider had stopped at 4096 and set
/// the count to it without a word).
#[test]
fn the_panel_keeps_the_ray_count_it_was_given() {
    let Some(x) = xvfb() else { return };
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("quad.glb");
    let mut b = ambient_scene::gltf_write::GltfBuilder::default();
    b.add_mesh(&ambient_scene::shapes::plane(glam::Vec3::ZERO, 1.0, 1), "quad", None);
    std::fs::write(&scene, b.to_glb()).unwrap();
    let args = ["--frames", "4", "--rays", "8192", "--rebake-at", "2", "--window", "320x240"];
    let o = view_on(&x, dir.path(), &args).arg(&scene).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert_eq!(err.matches("8192 rays per vertex").count(), 2, "the first bake and the re-bake: {err}");
}

/// A turning sky changes the panel every frame (the rotation's slider), and the viewer draws again
/// only where it changed: turned 90° in each of 9 frames, the last frame's panel is the panel a
/// fresh viewer draws whole at 90°, to within egui's dithering (one level), and not the one at 0°
/// (where a panel never drawn again after the first frame would stay).
#[test]
fn a_panel_drawn_again_in_parts_is_the_whole_panel() {
    let Some(x) = xvfb() else { return };
    let dir = tempfile::tempdir().unwrap();
    let shot = |name: &str, args: &[&str]| {
        let path = dir.path().join(name);
        let common =
            ["--rays", "16", "--model", "lambert", "--env", "built-in", "--window", "1280x720", "--screenshot"];
        // A small scene: its bake, in the background class, takes no time even where the other
        // tests' viewers keep both cores busy (the default scene's waited minutes there).
        let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/scenes/sphere.glb");
        let o = view_on(&x, dir.path(), &[args, &common[..]].concat()).arg(&path).arg(scene).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        image::open(&path).unwrap().to_rgb8()
    };
    let turning = shot("turning.png", &["--frames", "9", "--spin-env", "90"]);
    let panel = 250; // Narrower than the panel: its strip, none of the scene's.
    let worst = |reference: &image::RgbImage| {
        let mut worst = 0u8;
        for (x, y, p) in turning.enumerate_pixels().filter(|(x, _, _)| *x < panel) {
            let q = reference.get_pixel(x, y).0;
            worst = worst.max(p.0.iter().zip(q).map(|(a, b)| a.abs_diff(b)).max().unwrap_or(0));
        }
        worst
    };
    let [at_90, at_0] =
        ["90", "0"].map(|r| worst(&shot(&format!("whole-{r}.png"), &["--frames", "2", "--env-rotation", r])));
    eprintln!("largest difference from the whole panel at 90°: {at_90} levels, at 0°: {at_0}");
    assert!(at_90 <= 1, "the panel drawn in parts differs from the whole one by {at_90} levels");
    assert!(at_0 > 20, "the panels at 90° and 0° do not differ ({at_0} levels): the test shows nothing");
}
