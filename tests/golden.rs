//! Golden images: every model and debug view of the embedded default scene, rendered headless by
//! `ambient render` on the GPU (lavapipe in CI) with levels of detail (the default), and `phong`
//! without them (`phong-lod-off`), against the references in `tests/golden/`.
//!
//! Tolerance: a channel may differ from the reference by at most 2 levels of 255, and at most
//! 0.2% of the pixels may exceed that. The references were rendered on lavapipe (Mesa 22.3.6,
//! LLVM 15) and reproduce bit for bit there; the 2 levels absorb other rasterisers' rounding (FMA
//! contraction, the 8-bit sRGB encode, the LUT's filter weights: each at most 1 level), and the
//! 0.2% (about 115 of 57 600 pixels) a silhouette whose coverage flips on another rasteriser. A
//! real change moves far more: the test below shows that a 5% change of k_d fails.
//!
//! A missing reference fails. On failure the actual image and a difference image (×16) are
//! written to `target/golden/`. `cargo xtask golden --update` (which sets
//! `AMBIENT_UPDATE_GOLDEN=1`) rewrites the references; nothing else does.

#![allow(clippy::unwrap_used)] // Test helpers, like the tests, fail loudly on unexpected errors.

mod common;

use std::path::Path;
use std::process::Command;

use ambient_core::models::Model;

const SIZE: &str = "320x180";
const MAX_LEVELS: i32 = 2;
const MAX_OUTLIER_FRACTION: f64 = 0.002;

fn render(cache: &Path, out: &Path, args: &[&str]) {
    let o = Command::new(env!("CARGO_BIN_EXE_ambient"))
        .args(["render", "--size", SIZE, "--out"])
        .arg(out)
        .args(args)
        .env("AMBIENT_CACHE_DIR", cache)
        .output()
        .expect("run ambient");
    assert!(o.status.success(), "ambient render {args:?} failed:\n{}", String::from_utf8_lossy(&o.stderr));
}

/// Pixels beyond the tolerance, the largest difference, and a ×16 difference image.
fn differences(actual: &image::RgbImage, reference: &image::RgbImage) -> (usize, i32, image::RgbImage) {
    let mut outliers = 0;
    let mut worst = 0;
    let mut diff = image::RgbImage::new(actual.width(), actual.height());
    for ((a, r), d) in actual.pixels().zip(reference.pixels()).zip(diff.pixels_mut()) {
        let delta: [i32; 3] = std::array::from_fn(|k| (i32::from(a[k]) - i32::from(r[k])).abs());
        let m = delta.into_iter().max().unwrap_or(0);
        worst = worst.max(m);
        if m > MAX_LEVELS {
            outliers += 1;
        }
        *d = image::Rgb(delta.map(|v| (v * 16).min(255) as u8));
    }
    (outliers, worst, diff)
}

fn within_tolerance(actual: &image::RgbImage, reference: &image::RgbImage) -> Result<(), String> {
    if actual.dimensions() != reference.dimensions() {
        return Err(format!("size {:?}, reference {:?}", actual.dimensions(), reference.dimensions()));
    }
    let (outliers, worst, _) = differences(actual, reference);
    let allowed = (MAX_OUTLIER_FRACTION * f64::from(actual.width() * actual.height())) as usize;
    if outliers > allowed {
        return Err(format!(
            "{outliers} pixels differ by more than {MAX_LEVELS} levels (allowed {allowed}); largest difference {worst}"
        ));
    }
    Ok(())
}

#[test]
fn every_model_and_debug_view_matches_its_reference() {
    if !common::gpu_available() {
        return;
    }
    let update = std::env::var("AMBIENT_UPDATE_GOLDEN").as_deref() == Ok("1");
    let cache = tempfile::tempdir().unwrap();
    let work = tempfile::tempdir().unwrap();
    let golden = common::root().join("tests/golden");
    let failed_dir = common::root().join("target/golden");
    let mut failures = Vec::new();
    // Every model and view with levels of detail (the viewer's default, asked for), and one at the
    // headless default, every triangle.
    let mut cases: Vec<(String, Vec<&str>)> =
        Model::ALL.iter().map(|m| (m.name().to_owned(), vec!["--model", m.name(), "--lod", "auto"])).collect();
    cases.push(("phong-lod-off".into(), vec!["--model", "phong"]));
    // Models under the built-in sky, turned: the diffuse ones, then the industry's specular and the
    // two-cap one.
    for model in ["lambert", "lambert-ao"] {
        cases.push((format!("{model}-env"), vec!["--model", model, "--env", "built-in", "--env-rotation", "30"]));
    }
    // The specular ones at half the exposure: the sky's sun in the platform's reflection would
    // otherwise clip.
    for model in ["phong-lagarde", "phong-caps"] {
        let env = vec!["--model", model, "--env", "built-in", "--env-rotation", "30", "--exposure", "0.5"];
        cases.push((format!("{model}-env"), env));
    }
    for (name, args) in &cases {
        let out = work.path().join(format!("{name}.png"));
        render(cache.path(), &out, args);
        let reference_path = golden.join(format!("{name}.png"));
        if update {
            std::fs::create_dir_all(&golden).unwrap();
            std::fs::copy(&out, &reference_path).unwrap();
            eprintln!("updated {}", reference_path.display());
            continue;
        }
        let actual = image::open(&out).unwrap().to_rgb8();
        let Ok(reference) = image::open(&reference_path) else {
            failures.push(format!(
                "{name}: no reference {} (run `cargo xtask golden --update` and commit)",
                reference_path.display()
            ));
            continue;
        };
        let reference = reference.to_rgb8();
        if let Err(why) = within_tolerance(&actual, &reference) {
            std::fs::create_dir_all(&failed_dir).unwrap();
            let actual_path = failed_dir.join(format!("{name}.actual.png"));
            actual.save(&actual_path).unwrap();
            if actual.dimensions() == reference.dimensions() {
                differences(&actual, &reference).2.save(failed_dir.join(format!("{name}.diff.png"))).unwrap();
            }
            failures.push(format!("{name}: {why}; wrote {} and the diff beside it", actual_path.display()));
        }
    }
    assert!(failures.is_empty(), "golden images differ:\n{}", failures.join("\n"));
}

/// The tolerance can fail: a Lambert render with k_d 5% higher than the default is refused
/// against the Lambert reference, and the same render with the default k_d passes.
#[test]
fn tolerance_rejects_a_five_percent_change() {
    if !common::gpu_available() || std::env::var("AMBIENT_UPDATE_GOLDEN").as_deref() == Ok("1") {
        return;
    }
    let reference_path = common::root().join("tests/golden/lambert.png");
    let Ok(reference) = image::open(&reference_path) else {
        panic!("no reference {} (run `cargo xtask golden --update`)", reference_path.display());
    };
    let reference = reference.to_rgb8();
    let cache = tempfile::tempdir().unwrap();
    let work = tempfile::tempdir().unwrap();
    let kd = ambient_core::models::Material::default().k_d;
    let brighter = work.path().join("brighter.png");
    // The reference is drawn with levels of detail (`every_model_and_debug_view_matches_its_reference`).
    render(cache.path(), &brighter, &["--model", "lambert", "--lod", "auto", "--kd", &(kd * 1.05).to_string()]);
    let err = within_tolerance(&image::open(&brighter).unwrap().to_rgb8(), &reference);
    assert!(err.is_err(), "a 5% brighter k_d passed the golden tolerance");
    let same = work.path().join("same.png");
    render(cache.path(), &same, &["--model", "lambert", "--lod", "auto", "--kd", &kd.to_string()]);
    within_tolerance(&image::open(&same).unwrap().to_rgb8(), &reference).unwrap();
}

/// The `.png` is the `.exr` through the display transform: for a model, radiance × exposure,
/// clamped, sRGB-encoded (IEC 61966-2-1, written out here); for a debug view, the value itself.
/// Within 1 level of 255 (the 8-bit rounding of the GPU's sRGB encode).
#[test]
fn png_is_the_exr_through_the_display_transform() {
    if !common::gpu_available() {
        return;
    }
    let cache = tempfile::tempdir().unwrap();
    let work = tempfile::tempdir().unwrap();
    let encode = |x: f32| {
        let x = x.clamp(0.0, 1.0);
        if x <= 0.003_130_8 { 12.92 * x } else { 1.055 * x.powf(1.0 / 2.4) - 0.055 }
    };
    for (model, exposure, debug) in [("phong", "1.7", false), ("v-c", "1.7", true)] {
        let png = work.path().join(format!("{model}.png"));
        let exr = work.path().join(format!("{model}.exr"));
        render(cache.path(), &png, &["--model", model, "--exposure", exposure]);
        render(cache.path(), &exr, &["--model", model, "--exposure", exposure]);
        let png = image::open(&png).unwrap().to_rgb8();
        let (_, _, linear) = common::read_exr(&exr);
        let e: f32 = exposure.parse().unwrap();
        let mut worst = 0.0f32;
        for (p, l) in png.pixels().zip(&linear) {
            for k in 0..3 {
                let expect = if debug { l[k].clamp(0.0, 1.0) } else { encode(l[k] * e) } * 255.0;
                worst = worst.max((f32::from(p[k]) - expect).abs());
            }
        }
        assert!(worst <= 1.0, "{model}: PNG differs from the display transform of the EXR by {worst} levels");
    }
}
