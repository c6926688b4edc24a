//! The two-cap specular model (`phong-caps`) against independent computations:
//! * on the convex sphere it is the paper's exact Phong term: every pixel against the closed-form
//!   η of eq. (16) at the pixel's N·V, and its PSNR against that image at least 35 dB;
//! * on two scenes made to break a single cone (a slab hovering over the floor, a slot between two
//!   walls) its specular-only error against the CPU ground truth (`compare --terms specular`,
//!   noise removed) is at most half of Lagarde's heuristic at n = 8 and n = 32.

#![allow(clippy::unwrap_used)]

mod common;

use std::f64::consts::PI;
use std::path::Path;

use common::ambient;

/// Nothing on the sphere is blocked (V_u = 1), so the bake's weight is 1 and the model is the
/// unblocked cap, the hemisphere: `phong-caps` = `phong`. Per-pixel tolerance as for `phong-cone`
/// (tests/render_truth.rs): the bent normal's Monte Carlo tilt ε times the slope of (n+1)η, the two
/// tables' errors (η 5e-4, cone 6e-3), in units of k_s 2π i_a/(n+1); the diffuse term is exact.
#[test]
fn phong_caps_is_exact_on_a_convex_sphere() {
    if !common::gpu_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let sphere = common::root().join("assets/scenes/sphere.glb");
    let sphere = sphere.to_str().unwrap();
    let (ia, kd, ks, n) = (1.0f64, 0.2f64, 0.6f64, 10.0f64);
    let look = ["--size", "96x72", "--ia", "1", "--kd", "0.2", "--ks", "0.6", "--n", "10"];
    let path = |name: &str| dir.path().join(name).to_str().unwrap().to_owned();
    let (caps, ndv) = (path("caps.exr"), path("ndv.exr"));
    for (model, out) in [("phong-caps", &caps), ("n-dot-v", &ndv)] {
        let mut args = vec!["render", sphere, "--model", model, "--out", out];
        args.extend(look);
        ambient(dir.path(), &args);
    }
    let (_, _, caps) = common::read_exr(Path::new(&caps));
    let (_, _, ndv) = common::read_exr(Path::new(&ndv));
    // The bent normal is within 1° of N on the sphere (tests/render_truth.rs measures it); the
    // slope of (n+1)η at n = 10 is below 1.5 per radian.
    let unit = ks * 2.0 * PI * ia / (n + 1.0);
    let tolerance = unit * (1.5 * 1f64.to_radians() + 5e-4 + 6e-3) + 1e-4;
    let (mut worst, mut sq, mut peak, mut count) = (0.0f64, 0.0f64, 0.0f64, 0usize);
    for (c, v) in caps.iter().zip(&ndv) {
        if c[3] < 1.0 {
            continue;
        }
        let theta = f64::from(v[0]).clamp(0.0, 1.0).acos();
        let exact = kd * PI * ia + ks * 2.0 * PI * ia * ambient_core::eta::eta(theta, n);
        let d = f64::from(c[0]) - exact;
        worst = worst.max(d.abs());
        sq += d * d;
        peak = peak.max(exact);
        count += 1;
    }
    assert!(count > 1000, "{count} pixels");
    let psnr = 10.0 * (peak * peak / (sq / count as f64)).log10();
    eprintln!("sphere: phong-caps worst |error| {worst:.2e} (tolerance {tolerance:.2e}), PSNR {psnr:.1} dB");
    assert!(worst <= tolerance, "phong-caps off the exact sphere by {worst}");
    assert!(psnr >= 35.0, "PSNR {psnr} dB");
}

/// The goal of the model, at a small size: specular-only RMSE (noise removed) at most half of
/// `phong-lagarde`'s. Measured at 256² with 1024 rays (docs/verification.md): 0.18–0.29× on the
/// canopy, 0.25–0.33× in the slot; here 128², 512 rays, 64 spp (0.20–0.29× and 0.25–0.33×), where
/// the margins still dwarf the estimate's noise; and on a knot over a floor of two triangles.
#[test]
fn phong_caps_halves_lagardes_error_where_the_sky_is_not_one_cap() {
    if !common::gpu_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    // Thick tubes of a knot that occlude one another, over a floor of two triangles, seen from
    // the default view: the floor's few vertices part in their caps (open at the corners, under
    // the knot in the middle), which refinement by the two-cap share splits: 0.25× and 0.28× of
    // Lagarde's error at n = 8 and 32 with it, 0.53× and 0.60× without.
    let mut b = ambient_scene::gltf_write::GltfBuilder::default();
    b.add_mesh(&ambient_scene::shapes::plane(glam::Vec3::ZERO, 12.0, 1), "floor", None);
    let knot = ambient_scene::shapes::torus_knot(2, 3, 1.0, 0.35, 256, 24);
    let low = knot.positions.iter().map(|p| p.y).fold(f32::INFINITY, f32::min);
    b.add_mesh(&knot.translated(glam::Vec3::new(0.0, 0.1 - low, 0.0)), "knot", None);
    let knot_file = dir.path().join("knot-over-two-triangles.glb");
    std::fs::write(&knot_file, b.to_glb()).unwrap();
    for scene in ["canopy", "slot", "knot-over-two-triangles"] {
        let json = dir.path().join(format!("{scene}.json"));
        let file = match scene {
            "knot-over-two-triangles" => knot_file.clone(),
            _ => common::root().join(format!("assets/scenes/{scene}.glb")),
        };
        ambient(
            dir.path(),
            &[
                "compare",
                file.to_str().unwrap(),
                "--terms",
                "specular",
                "--ia",
                "1",
                "--ks",
                "1",
                "--exponents",
                "8,32",
                "--rays",
                "512",
                "--spp",
                "64",
                "--size",
                "128x128",
                "--json",
                json.to_str().unwrap(),
            ],
        );
        let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
        for e in v["exponents"].as_array().unwrap() {
            let clean = |m: &str| e["models"][m]["rmse_without_noise"].as_f64().unwrap();
            let (caps, lagarde) = (clean("phong-caps"), clean("phong-lagarde"));
            eprintln!("{scene} n = {}: phong-caps {caps:.4}, phong-lagarde {lagarde:.4}", e["n"]);
            assert!(caps <= 0.5 * lagarde, "{scene} n = {}: phong-caps {caps} vs phong-lagarde {lagarde}", e["n"]);
            assert!(e["models"].get("lambert").is_none(), "--terms specular scores only specular models");
        }
    }
}
