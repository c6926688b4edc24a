//! `ambient lut` end to end: the three files, their agreement, the texel values against an
//! independent integration, and the committed default's recorded error against the goal.

mod common;

use std::path::Path;
use std::process::Command;

use ambient_core::lut::{EtaLut, Filter, GPU_SUBTEXEL_BITS, LutSpec, StorageFormat};
use ambient_core::lut_files::{self, LutMetadata};
use ambient_core::reference::{eta_defining_integral, r2};

fn ambient(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_ambient")).args(args).output().expect("run ambient")
}

fn load(dir: &Path) -> (LutMetadata, Vec<f32>, (usize, usize, Vec<f32>)) {
    let [exr, f32_path, json] = lut_files::paths(dir);
    let text = std::fs::read_to_string(&json).expect("eta_lut.json");
    let meta = lut_files::parse_metadata(&json, &text).expect("valid metadata");
    (meta, lut_files::read_f32(&f32_path).expect("eta_lut.f32"), lut_files::read_exr(&exr).expect("eta_lut.exr"))
}

/// Stored texels against the 2D defining integral at the texel-centre parameters the metadata
/// lists. Tolerance: half an ulp of the storage format at values in [1/2, 1] (f16: 2⁻¹²,
/// f32: 2⁻²⁵) plus 1e-12 for the reference's own error.
fn check_texels(meta: &LutMetadata, values: &[f32], stride: usize) {
    let half_ulp = match meta.spec.format {
        StorageFormat::F16 => 2f64.powi(-12),
        StorageFormat::F32 => 2f64.powi(-25),
    };
    let (w, h) = (meta.width as usize, meta.height as usize);
    let mut checked = 0;
    for i in (0..h).step_by(stride).chain([h - 1]) {
        for j in (0..w).step_by(stride).chain([w - 1]) {
            let (t, n) = (meta.theta_deg[j].to_radians(), meta.n[i]);
            let exact = (n + 1.0) * eta_defining_integral(t, n);
            let stored = f64::from(values[i * w + j]);
            assert!(
                (stored - exact).abs() <= half_ulp + 1e-12,
                "texel ({j},{i}) θ={}° n={n}: stored {stored} vs exact {exact}",
                meta.theta_deg[j]
            );
            checked += 1;
        }
    }
    assert!(checked > 20);
}

#[test]
fn lut_writes_three_consistent_files() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = ambient(&[
        "lut",
        "--out",
        dir.path().to_str().expect("utf-8"),
        "--width",
        "24",
        "--height",
        "12",
        "--format",
        "f32",
        "--n-max",
        "200",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("max_abs_error") && stdout.contains("rms_abs_error"), "{stdout}");
    let (meta, values, (ew, eh, exr_values)) = load(dir.path());
    assert_eq!((meta.width, meta.height), (24, 12));
    assert_eq!(meta.quantity, "(n+1)*eta");
    assert_eq!(
        meta.spec,
        LutSpec { width: 24, height: 12, n_max: 200.0, format: StorageFormat::F32, ..LutSpec::default() }
    );
    assert_eq!((meta.theta_deg.len(), meta.n.len()), (24, 12));
    assert_eq!((meta.theta_deg[0], *meta.theta_deg.last().expect("θ")), (0.0, 90.0));
    assert_eq!((meta.n[0], *meta.n.last().expect("n")), (0.0, 200.0));
    assert_eq!(values.len(), 24 * 12);
    assert_eq!((ew, eh), (24, 12));
    assert_eq!(exr_values, values, "EXR and raw f32 hold the same texels");
    assert_eq!(meta.errors.len(), 2);
    for e in &meta.errors {
        assert!(e.max_abs_error > 0.0 && e.rms_abs_error > 0.0 && e.rms_abs_error <= e.max_abs_error);
        assert_eq!(e.points, (5 * 23 + 2) * (5 * 11 + 2));
    }
    check_texels(&meta, &values, 1);
}

/// The committed default: texel centres right (every 16th texel and the last row and column, against the 2D reference), and
/// the recorded error as sampled meets the goal of ≤ 1e-3 in 128×128 f16 texels.
#[test]
fn committed_default_lut_meets_the_goal() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets");
    let (meta, values, (_, _, exr_values)) = load(&dir);
    assert_eq!(meta.spec, LutSpec::default());
    assert!(meta.width <= 128 && meta.height <= 128 && meta.spec.format == StorageFormat::F16);
    assert_eq!(exr_values, values);
    for e in &meta.errors {
        assert!(e.max_abs_error <= 1e-3, "{}: {}", e.filter, e.max_abs_error);
    }
    check_texels(&meta, &values, 16);

    // The recorded maximum comes from a structured point set; the goal is claimed for every real
    // (θ, n) in the domain, so check it again at 20 000 points of a low-discrepancy (R2) sequence
    // that is aligned with nothing, half of them within 10° of grazing where the error peaks,
    // sampled with 8-bit GPU weights.
    let lut = EtaLut { spec: meta.spec, values };
    let mut worst = 0.0_f64;
    for k in 0..20_000 {
        let (u, w) = r2(k);
        let theta_deg = if k % 2 == 0 { 90.0 * u } else { 80.0 + 10.0 * u };
        let n = (w * 1025f64.ln()).exp() - 1.0;
        let t = theta_deg.to_radians();
        let err = (lut.sample(t, n, Filter::Quantized(GPU_SUBTEXEL_BITS)) - ambient_core::eta::g(t, n)).abs();
        worst = worst.max(err);
    }
    assert!(worst <= 1e-3, "max error at random points: {worst}");
    eprintln!("default LUT: max |error| of (n+1)η at 20 000 random points = {worst:.3e}");
}

#[test]
fn lut_bad_input_gives_clear_errors() {
    let out = ambient(&["lut", "--out", "/dev/null/lut"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("/dev/null/lut") && !err.contains("panicked"), "{err}");
    let out = ambient(&["lut", "--out", "x", "--width", "1"]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("out of range"));
    let out = ambient(&["lut", "--out", "x", "--n-min", "5", "--n-max", "2"]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("exponent range"));
    let out = ambient(&["lut", "--out", "x", "--theta-mapping", "spiral"]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("possible values: linear, grazing, one-minus-cos"));
}

/// `ambient lut --kind cone`: the three files agree, and the stored texels equal the cone integral
/// computed independently (the 2-D definition about the cap's axis, `reference::cone_specular_2d`)
/// at the texel-centre parameters the metadata lists. Tolerance: half an f32 ulp at values ≤ 1
/// (2⁻²⁵) plus 1e-8 for the 2-D rule on the narrowest lobes.
#[test]
fn cone_lut_writes_files_whose_texels_match_an_independent_integration() {
    use ambient_core::cone_lut;
    use ambient_core::reference::cone_specular_2d;
    let dir = tempfile::tempdir().expect("temp dir");
    let out = ambient(&[
        "lut",
        "--kind",
        "cone",
        "--out",
        dir.path().to_str().expect("utf-8"),
        "--width",
        "12",
        "--height",
        "6",
        "--depth",
        "4",
        "--format",
        "f32",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let [exr, f32_path, json] = cone_lut::paths(dir.path());
    let meta = cone_lut::parse_metadata(&json, &std::fs::read_to_string(&json).expect("json")).expect("metadata");
    let values = lut_files::read_f32(&f32_path).expect("cone_lut.f32");
    let (w, h, from_exr) = lut_files::read_exr(&exr).expect("cone_lut.exr");
    assert_eq!((w, h), (12, 6 * 4), "the EXR stacks the layers");
    assert_eq!(from_exr, values);
    assert_eq!(values.len(), 12 * 6 * 4);
    assert_eq!(meta.errors.len(), 4, "two filters × two regions");
    for k in 0..4 {
        for i in 0..6 {
            for j in 0..12 {
                let (d, a, n) = (meta.d_deg[j].to_radians(), meta.alpha_deg[i].to_radians(), meta.n[k]);
                let delta = (d + a).abs().min(std::f64::consts::PI);
                let exact = (n + 1.0) * cone_specular_2d(delta, a, n);
                let stored = f64::from(values[(k * 6 + i) * 12 + j]);
                assert!(
                    (stored - exact).abs() <= 2f64.powi(-25) + 1e-8,
                    "texel ({j},{i},{k}) d={}° α={}° n={n}: stored {stored} vs exact {exact}",
                    meta.d_deg[j],
                    meta.alpha_deg[i]
                );
            }
        }
    }
    // The committed default records its measured errors; docs/design.md's numbers come from there.
    let default = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/cone_lut.json");
    let meta = cone_lut::parse_metadata(&default, &std::fs::read_to_string(&default).expect("committed")).expect("ok");
    for e in &meta.errors {
        let bound = if e.region == "all" { 1.1e-2 } else { 6e-3 };
        assert!(e.max_abs_error < bound && e.rms_abs_error < 5e-4, "{e:?}");
    }
}

/// `render --lut DIR` / `--cone-lut DIR`: the default tables read from a folder reproduce the
/// embedded image exactly (the committed files, which are what `lut` writes by default:
/// `tests/assets_fresh.rs` regenerates and compares them); a deliberately coarse 8×8 (cone: 4×4×2) table visibly changes it; a
/// folder without a table, a table of the other kind, or files of two runs, is refused naming the
/// file.
#[test]
fn render_uses_generated_tables() {
    if !common::gpu_available() {
        return;
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let p = |name: &str| dir.path().join(name).to_str().expect("utf-8").to_owned();
    let run = |args: &[&str]| {
        let o = Command::new(env!("CARGO_BIN_EXE_ambient"))
            .args(args)
            .env("AMBIENT_CACHE_DIR", dir.path().join("cache"))
            .output()
            .expect("run ambient");
        assert!(o.status.success(), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
    };
    for (kind, coarse) in [
        ("eta", vec!["--width", "8", "--height", "8"]),
        ("cone", vec!["--width", "4", "--height", "4", "--depth", "2"]),
    ] {
        let default = dir.path().join(format!("{kind}-default"));
        std::fs::create_dir_all(&default).unwrap();
        for ext in ["exr", "f32", "json"] {
            let name = format!("{kind}_lut.{ext}");
            std::fs::copy(common::root().join("assets").join(&name), default.join(&name)).unwrap();
        }
        let mut args = vec!["lut", "--kind", kind];
        let out = p(&format!("{kind}-coarse"));
        args.extend(["--out", out.as_str()]);
        args.extend(coarse.iter().copied());
        run(&args);
    }
    // The specular term alone, brightened, at a low exponent: where an 8-row table interpolates
    // between n = 1.7 and n = 6.4 and shows it.
    let common =
        ["render", "--n", "3", "--ka", "0", "--kd", "0", "--exposure", "4", "--size", "160x90", "--rays", "16"];
    let image = |extra: &[&str], name: &str| {
        let out = p(name);
        let mut args: Vec<&str> = common.to_vec();
        args.extend(["--out", out.as_str()]);
        args.extend(extra);
        run(&args);
        image::open(&out).expect("png").to_rgb8()
    };
    let (eta_d, cone_d) = (p("eta-default"), p("cone-default"));
    let mean_diff = |a: &image::RgbImage, b: &image::RgbImage| {
        a.as_raw().iter().zip(b.as_raw()).map(|(x, y)| f64::from(x.abs_diff(*y))).sum::<f64>() / a.as_raw().len() as f64
    };
    // The `eta` view shows the η table's (n+1)·η itself; phong-cone reads the cone table.
    for (model, flag, default_dir, coarse_dir) in
        [("eta", "--lut", &eta_d, "eta-coarse"), ("phong-cone", "--cone-lut", &cone_d, "cone-coarse")]
    {
        let embedded = image(&["--model", model], &format!("{model}-embedded.png"));
        let same = image(&["--model", model, flag, default_dir], &format!("{model}-default.png"));
        assert!(
            embedded == same,
            "{model}: the default table read from a folder does not reproduce the embedded image"
        );
        let coarse = image(&["--model", model, flag, &p(coarse_dir)], &format!("{model}-coarse.png"));
        let d = mean_diff(&embedded, &coarse);
        eprintln!("{model} with a coarse table: mean difference {d:.2} levels");
        let max = embedded.as_raw().iter().zip(coarse.as_raw()).map(|(x, y)| x.abs_diff(*y)).max().unwrap_or(0);
        eprintln!("{model}: largest difference {max} levels");
        // An unused table changes nothing (the default tables reproduce the image exactly, above);
        // "visibly" is taken as a mean of a tenth of a level and at least 4 levels somewhere.
        assert!(d > 0.1 && max >= 4, "{model} {flag} {coarse_dir}: mean {d}, max {max} levels: the table was not used");
    }
    // Refusals name the file.
    let refused = |args: &[&str], says: &str| {
        let o = Command::new(env!("CARGO_BIN_EXE_ambient"))
            .args(args)
            .env("AMBIENT_CACHE_DIR", dir.path().join("cache"))
            .output()
            .expect("run");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.code() == Some(1) && err.contains(says), "{args:?}: {err}");
    };
    let out = p("x.png");
    refused(&["render", "--rays", "8", "--lut", &p("nowhere"), "--out", &out], "eta_lut.json");
    refused(&["render", "--rays", "8", "--lut", &cone_d, "--out", &out], "eta_lut.json");
    refused(&["render", "--rays", "8", "--cone-lut", &eta_d, "--out", &out], "cone_lut.json");
    // Files of two runs in one folder (the set id, `ambient_core::lut_set`): the coarse table's
    // KTX2 or DDS beside the default one's, or a texel of the .f32 changed, is refused by name.
    let mixed = dir.path().join("mixed");
    let fill = || {
        let _ = std::fs::remove_dir_all(&mixed);
        std::fs::create_dir_all(&mixed).unwrap();
        for e in std::fs::read_dir(&eta_d).unwrap() {
            let e = e.unwrap();
            std::fs::copy(e.path(), mixed.join(e.file_name())).unwrap();
        }
    };
    let m = mixed.to_str().unwrap();
    for file in ["eta_lut.ktx2", "eta_lut.dds", "eta_lut.exr"] {
        fill();
        std::fs::copy(dir.path().join("eta-coarse").join(file), mixed.join(file)).unwrap();
        refused(&["render", "--rays", "8", "--lut", m, "--out", &out], &format!("{file}: not of the table"));
    }
    fill();
    let mut texels = std::fs::read(mixed.join("eta_lut.f32")).unwrap();
    texels[400] ^= 1;
    std::fs::write(mixed.join("eta_lut.f32"), texels).unwrap();
    refused(&["render", "--rays", "8", "--lut", m, "--out", &out], "eta_lut.f32: not of the table");
}

/// A table's files are a set, written together or not at all: a bad `--header` is refused before
/// any work, and a header that cannot be written (a folder) leaves the folder's earlier files as
/// they were, with no new one beside them.
#[test]
fn a_lut_whose_files_cannot_all_be_written_writes_none() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("tables");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("eta_lut.ktx2"), b"old").unwrap();
    let small = ["lut", "--width", "16", "--height", "8", "--out", out.to_str().unwrap()];
    let bad = ambient(&[&small[..], &["--header", dir.path().join("t.txt").to_str().unwrap()]].concat());
    assert!(!bad.status.success() && String::from_utf8_lossy(&bad.stderr).contains("--header writes a .h"));
    let folder = dir.path().join("t.h");
    std::fs::create_dir(&folder).unwrap();
    let o = ambient(&[&small[..], &["--header", folder.to_str().unwrap()]].concat());
    assert!(!o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(std::fs::read(out.join("eta_lut.ktx2")).unwrap(), b"old", "an earlier file was replaced");
    let names: Vec<String> =
        std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    assert_eq!(names, ["eta_lut.ktx2"], "files beside the earlier set");
}

/// Tables too large for the memory limit or for an hour's work are refused before any work, by
/// their estimate, and write nothing (a 2048³ cone table needs about 800 GiB and 200 h; an 8192²
/// η table 26 GiB and hours, neither had been refused nor shown progress).
#[test]
fn tables_past_the_memory_limit_or_an_hour_are_refused_up_front() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("lut");
    let o = out.to_str().unwrap();
    let refused = |args: &[&str], says: &str| {
        let start = std::time::Instant::now();
        let r = ambient(args);
        let err = String::from_utf8_lossy(&r.stderr).to_string();
        assert!(!r.status.success() && err.contains(says) && !err.contains("panicked"), "{args:?}: {err}");
        assert!(start.elapsed().as_secs() < 20, "{args:?} took {:?} to refuse", start.elapsed());
        assert!(!out.exists(), "{args:?} wrote {}", out.display());
    };
    refused(
        &["--memory-limit", "1G", "lut", "--out", o, "--width", "8192", "--height", "8192"],
        "the η table 8192x8192",
    );
    refused(&["--memory-limit", "64M", "lut", "--out", o, "--width", "1024", "--height", "1024"], "memory");
    let cone = ["lut", "--kind", "cone", "--out", o, "--width", "2048", "--height", "2048", "--depth", "2048"];
    refused(&cone, "memory");
    refused(&[&["--memory-limit", "2T"][..], &cone].concat(), "at most 60 min");
    refused(&[&["--memory-limit", "2T", "lut", "--sweep", "--kind", "cone"][..], &cone[3..]].concat(), "a sweep");
}
