//! The renderers against independent computations:
//! * `ambient reference` against a brute-force renderer written here (f64 Möller–Trumbore over
//!   every triangle, its own camera, sampler and estimators), pixel by pixel within Monte Carlo noise;
//! * the GPU `phong` render of a convex sphere against the CPU reference and against the closed
//!   form η of eq. (16) at each pixel's N·V: the shader, the LUT and the constants together;
//! * the GPU `lambert` render with `k_d = 1/π, i_a = 1` against the reference's cosine-weighted
//!   visibility on the default scene (`ambient compare --json`), within what per-vertex
//!   interpolation explains.

#![allow(clippy::unwrap_used)] // Test helpers, like the tests, fail loudly on unexpected errors.

mod common;

use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use std::process::Command;

use ambient_scene::gltf_write::GltfBuilder;
use ambient_scene::shapes;
use glam::{DVec3, Vec3};

use common::ambient;

// ---------------------------------------------------------------------------------------------
// An independent renderer: brute force over a triangle list, in f64.

struct Tri {
    a: DVec3,
    e1: DVec3,
    e2: DVec3,
    normal: DVec3,
}

fn triangles(meshes: &[&shapes::Mesh]) -> Vec<Tri> {
    let mut out = Vec::new();
    for m in meshes {
        for t in &m.triangles {
            let [a, b, c] = t.map(|i| m.positions[i as usize].as_dvec3());
            // The test scene's meshes have one normal per face.
            let normal = t.iter().map(|&i| m.normals[i as usize].as_dvec3()).sum::<DVec3>().normalize();
            out.push(Tri { a, e1: b - a, e2: c - a, normal });
        }
    }
    out
}

/// Möller–Trumbore, both sides: the distance of a hit beyond `tmin`.
fn intersect(t: &Tri, o: DVec3, d: DVec3, tmin: f64) -> Option<f64> {
    let p = d.cross(t.e2);
    let det = t.e1.dot(p);
    if det.abs() < 1e-14 {
        return None;
    }
    let s = o - t.a;
    let u = s.dot(p) / det;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let q = s.cross(t.e1);
    let v = d.dot(q) / det;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    let dist = t.e2.dot(q) / det;
    (dist > tmin).then_some(dist)
}

/// A direction around `n` from local coordinates (z along `n`), with a basis of our own.
fn around(n: DVec3, local: DVec3) -> DVec3 {
    let helper = if n.x.abs() < 0.6 { DVec3::X } else { DVec3::Y };
    let t = n.cross(helper).normalize();
    let b = n.cross(t);
    (t * local.x + b * local.y + n * local.z).normalize()
}

struct Independent<'a> {
    tris: &'a [Tri],
    eye: DVec3,
    target: DVec3,
    fov_deg: f64,
    size: (usize, usize),
    offset: f64,
}

impl Independent<'_> {
    /// The ray through image point (x, y): pinhole, vertical field of view, y down from the top.
    fn ray(&self, x: f64, y: f64) -> DVec3 {
        let f = (self.target - self.eye).normalize();
        let r = f.cross(DVec3::Y).normalize();
        let u = r.cross(f);
        let h = (self.fov_deg.to_radians() / 2.0).tan();
        let aspect = self.size.0 as f64 / self.size.1 as f64;
        let sx = (2.0 * x / self.size.0 as f64 - 1.0) * h * aspect;
        let sy = (1.0 - 2.0 * y / self.size.1 as f64) * h;
        (f + r * sx + u * sy).normalize()
    }

    fn closest(&self, o: DVec3, d: DVec3) -> Option<(f64, &Tri)> {
        self.tris.iter().filter_map(|t| intersect(t, o, d, 1e-9).map(|s| (s, t))).min_by(|a, b| a.0.total_cmp(&b.0))
    }

    fn free(&self, p: DVec3, n: DVec3, d: DVec3) -> bool {
        let o = p + n * self.offset;
        !self.tris.iter().any(|t| intersect(t, o, d, 0.0).is_some())
    }

    /// Per pixel, `samples` estimates of `shade(point, normal, view, rng)` (0 for a miss).
    fn render(
        &self,
        samples: usize,
        seed: u64,
        shade: impl Fn(DVec3, DVec3, DVec3, &mut fastrand::Rng) -> f64,
    ) -> Vec<Vec<f64>> {
        let mut rng = fastrand::Rng::with_seed(seed);
        let mut out = Vec::new();
        for i in 0..self.size.1 {
            for j in 0..self.size.0 {
                let vals = (0..samples)
                    .map(|_| {
                        let d = self.ray(j as f64 + rng.f64(), i as f64 + rng.f64());
                        match self.closest(self.eye, d) {
                            None => 0.0,
                            Some((t, tri)) => shade(self.eye + d * t, tri.normal, -d, &mut rng),
                        }
                    })
                    .collect();
                out.push(vals);
            }
        }
        out
    }
}

fn cosine_local(rng: &mut fastrand::Rng) -> DVec3 {
    let (r, phi) = (rng.f64().sqrt(), 2.0 * PI * rng.f64());
    DVec3::new(r * phi.cos(), r * phi.sin(), (1.0 - r * r).max(0.0).sqrt())
}

fn mean_var(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    (m, v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0))
}

/// A 4 × 4 floor with a unit cube on it and a 0.6-high box beside it (flat faces), as a .glb.
fn test_scene(dir: &Path) -> (PathBuf, Vec<Tri>) {
    let floor = shapes::plane(Vec3::ZERO, 4.0, 1);
    let cube = shapes::cuboid(Vec3::new(-0.3, 0.5, 0.0), Vec3::splat(0.5));
    let low = shapes::cuboid(Vec3::new(0.9, 0.3, 0.6), Vec3::new(0.3, 0.3, 0.4));
    let mut b = GltfBuilder::default();
    b.add_mesh(&floor, "floor", None);
    b.add_mesh(&cube, "cube", None);
    b.add_mesh(&low, "low", None);
    let path = dir.join("boxes.glb");
    std::fs::write(&path, b.to_glb()).unwrap();
    (path, triangles(&[&floor, &cube, &low]))
}

const EYE: &str = "3.2,2.6,4.0";
const TARGET: &str = "0.1,0.3,0.1";
const FOV: f64 = 42.0;
const OFFSET: f64 = 1e-4;

/// `ambient reference` agrees with the brute-force renderer pixel by pixel within Monte Carlo
/// noise, for the Lambert (binary estimator) and Phong (mixed estimator) integrals, and without
/// bias over the image.
///
/// Both estimates are independent means of `spp` samples; their difference has variance
/// `σ²_ref/spp + σ²_ind/spp ≈ 2σ²/spp` with σ² estimated from the brute-force samples (floored at
/// one count's worth, `max²/(spp+2)`, where all samples agree). Each pixel is asserted within 4.5
/// such standard errors (768 pixels per model: a false alarm has probability ≈ 768 · 7e-6 ≈ 0.5%,
/// and the seeds are fixed), the mean difference within 4 standard errors of the mean.
#[test]
fn reference_agrees_with_an_independent_renderer() {
    let dir = tempfile::tempdir().unwrap();
    let (scene, tris) = test_scene(dir.path());
    let (w, h, spp) = (32usize, 24usize, 256usize);
    let diag = (DVec3::new(4.0, 1.0, 4.0)).length(); // bounds: floor 4 × 4, cube up to y = 1
    let ind = Independent {
        tris: &tris,
        eye: DVec3::new(3.2, 2.6, 4.0),
        target: DVec3::new(0.1, 0.3, 0.1),
        fov_deg: FOV,
        size: (w, h),
        offset: OFFSET * diag,
    };
    let (ks, n) = (1.0, 8.0);
    let kd = 1.0 / PI;
    for model in ["lambert", "phong"] {
        let out = dir.path().join(format!("{model}.exr"));
        let fov = FOV.to_string();
        let size = format!("{w}x{h}");
        let spp_s = spp.to_string();
        ambient(
            dir.path(),
            &[
                "reference",
                scene.to_str().unwrap(),
                "--model",
                model,
                "--spp",
                &spp_s,
                "--size",
                &size,
                "--eye",
                EYE,
                "--target",
                TARGET,
                "--fov",
                &fov,
                "--ia",
                "1",
                "--kd",
                "0.3183098861837907",
                "--ks",
                "1",
                "--n",
                "8",
                "--out",
                out.to_str().unwrap(),
            ],
        );
        let (rw, rh, cli) = common::read_exr(&out);
        assert_eq!((rw, rh), (w, h));
        let phong = model == "phong";
        let samples = ind.render(spp, 1234, |p, normal, view, rng| {
            let diffuse = kd * PI * f64::from(u8::from(ind.free(p, normal, around(normal, cosine_local(rng)))));
            if !phong {
                return diffuse;
            }
            // Specular: k_s i_a ∫_Π max(R·V, 0)^n dω by uniform hemisphere sampling (a different
            // estimator from the reference's lobe sampling): 2π · E[max(R·V, 0)^n · 1{free}].
            let z = rng.f64();
            let (r, phi) = ((1.0 - z * z).sqrt(), 2.0 * PI * rng.f64());
            let l = around(normal, DVec3::new(r * phi.cos(), r * phi.sin(), z));
            let rv = (normal * (2.0 * normal.dot(l)) - l).dot(view).max(0.0);
            let spec = if rv > 0.0 && ind.free(p, normal, l) { ks * 2.0 * PI * rv.powf(n) } else { 0.0 };
            diffuse + spec
        });
        let max_value = if phong { 1.0 + ks * 2.0 * PI } else { 1.0 };
        let (mut worst, mut sum_d, mut sum_var) = (0.0f64, 0.0f64, 0.0f64);
        for (k, s) in samples.iter().enumerate() {
            let (m, var) = mean_var(s);
            let var = var.max(max_value * max_value / (spp as f64 + 2.0));
            let se = (2.0 * var / spp as f64).sqrt();
            let d = f64::from(cli[k][0]) - m;
            let z = d / se;
            worst = worst.max(z.abs());
            assert!(
                z.abs() < 4.5,
                "{model} pixel ({}, {}): reference {} vs independent {m} ({z:.1} σ)",
                k % w,
                k / w,
                cli[k][0]
            );
            sum_d += d;
            sum_var += 2.0 * var / spp as f64;
        }
        let bias = sum_d / (w * h) as f64;
        let bias_se = sum_var.sqrt() / (w * h) as f64;
        eprintln!("{model}: worst |z| {worst:.2}, mean difference {bias:+.2e} ± {bias_se:.1e}");
        assert!(bias.abs() < 4.0 * bias_se, "{model}: biased by {bias} ± {bias_se}");
    }
}

/// The GPU `phong` render of the convex sphere scene against (a) the closed-form value
/// `k_d π i_a + k_s 2π i_a η(θ, n)` at each pixel's N·V (read from the GPU's `n-dot-v` view, so
/// both sides shade the same interpolated normal) and (b) the CPU reference.
///
/// (a) Tolerance: (n+1)η comes from each vertex's second-order expansion of the horizon fit
/// (`ambient_core::caps::HorizonFit`: the fit within 2e-4, the expansion within the fit's error plus
/// its Taylor remainder, both tested there; the embedded table, which `--lut` would sample instead,
/// is within 5e-4), i.e. a few 1e-4 · k_s 2π i_a/(n+1) in radiance on this mesh's small triangles,
/// plus f32 rounding of N·V (θ error ≤ 1e-3 rad where the slope |dη/dθ| ≤ 1 for n = 10): 2e-3
/// absolute, asserted at every interior pixel (measured worst 9.6e-5).
/// (b) The reference is an independent Monte Carlo estimate: every interior pixel within 4.5 of its
/// standard errors plus the 2e-3 of (a), and the mean difference within 4 standard errors of the
/// mean plus 5e-4: the reference traces the faceted sphere, whose own facets block a sliver of
/// grazing directions around an interpolated normal (V_c slightly below the bake's exact 1; the
/// measured mean difference is −3.4e-4), which the GPU's convex formula does not see.
#[test]
fn gpu_phong_on_a_convex_sphere_matches_the_closed_form_and_the_reference() {
    if !common::gpu_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let sphere = common::root().join("assets/scenes/sphere.glb");
    let sphere = sphere.to_str().unwrap();
    let (ia, kd, ks, n) = (1.0f64, 0.2f64, 0.6f64, 10.0f64);
    let common = ["--size", "96x72", "--ia", "1", "--kd", "0.2", "--ks", "0.6", "--n", "10"];
    let path = |name: &str| dir.path().join(name).to_str().unwrap().to_owned();
    let (gpu, ndv, cpu) = (path("gpu.exr"), path("ndv.exr"), path("cpu.exr"));
    let args = |extra: &[&str]| -> Vec<String> {
        let mut v: Vec<String> = extra.iter().map(|s| (*s).to_owned()).collect();
        v.extend(common.iter().map(|s| (*s).to_owned()));
        v
    };
    let run = |a: Vec<String>| ambient(dir.path(), &a.iter().map(String::as_str).collect::<Vec<_>>());
    // At the default options, which draw every triangle: this checks the shader, the table and the
    // constants pixel by pixel (the levels of detail, asked for, are checked against the reference
    // below, as a whole; drawn by default they would fail the closed form's 2e-3 at the silhouette's
    // and the simplified facets' pixels).
    run(args(&["render", sphere, "--model", "phong", "--out", &gpu]));
    run(args(&["render", sphere, "--model", "n-dot-v", "--out", &ndv]));
    run(args(&["reference", sphere, "--model", "phong", "--spp", "512", "--out", &cpu]));
    let (_, _, gpu) = common::read_exr(Path::new(&gpu));
    let (_, _, ndv) = common::read_exr(Path::new(&ndv));
    let (_, _, cpu) = common::read_exr(Path::new(&cpu));
    let (mut interior, mut worst_exact, mut sum_d) = (0usize, 0.0f64, 0.0f64);
    // Per-sample spread of the reference's estimator: diffuse (binary, V_c ≈ 1 on a convex
    // surface) plus specular k_s i_a 2π/(n+1) · 1{L ∈ H(N)}: at most the specular step.
    let spec_step = ks * ia * 2.0 * PI / (n + 1.0);
    let se = 0.5 * spec_step / 512f64.sqrt() + 1e-9;
    for k in 0..gpu.len() {
        // Interior pixels: covered in full on both sides.
        if gpu[k][3] < 1.0 || cpu[k][3] < 1.0 {
            continue;
        }
        interior += 1;
        let theta = f64::from(ndv[k][0]).clamp(0.0, 1.0).acos();
        let exact = kd * PI * ia + ks * 2.0 * PI * ia * ambient_core::eta::eta(theta, n);
        let g = f64::from(gpu[k][0]);
        worst_exact = worst_exact.max((g - exact).abs());
        assert!(
            (g - exact).abs() < 2e-3,
            "pixel {k}: GPU {g} vs closed form {exact} at θ = {:.2}°",
            theta.to_degrees()
        );
        let d = f64::from(cpu[k][0]) - g;
        assert!(d.abs() < 4.5 * se + 2e-3, "pixel {k}: reference {} vs GPU {g} (se {se:.1e})", cpu[k][0]);
        sum_d += d;
    }
    assert!(interior > 1000, "only {interior} interior pixels");
    // With levels of detail (a sphere 70 pixels across is drawn simplified) the image stays within
    // 35 dB of the reference over the pixels both cover in full, the bound on convex objects.
    let lod = path("lod.exr");
    run(args(&["render", sphere, "--model", "phong", "--lod", "auto", "--out", &lod]));
    let (_, _, lod) = common::read_exr(Path::new(&lod));
    // Over the pixels both cover in full (the library's PSNR: peak the reference's brightest of them).
    let full = |k: usize| lod[k][3] >= 1.0 && cpu[k][3] >= 1.0;
    let only = |img: &[[f32; 4]]| -> Vec<[f32; 4]> {
        img.iter().enumerate().map(|(k, p)| if full(k) { *p } else { [0.0; 4] }).collect()
    };
    let lod_error = ambient_core::image_metrics::error(&only(&lod), &only(&cpu), &vec![0.0; cpu.len()]);
    let (psnr_lod, n_lod) = (lod_error.psnr, lod_error.pixels);
    eprintln!("sphere with levels of detail: {psnr_lod:.1} dB against the reference over {n_lod} pixels");
    assert!(psnr_lod >= 35.0, "levels of detail: {psnr_lod:.1} dB against the reference");
    let bias = sum_d / interior as f64;
    eprintln!(
        "sphere: {interior} pixels, worst |GPU − closed form| {worst_exact:.2e}, mean reference − GPU {bias:+.2e}"
    );
    assert!(bias.abs() < 4.0 * se / (interior as f64).sqrt() + 5e-4, "reference − GPU biased by {bias}");
}

/// The cone model reduces to the paper's Phong where nothing is blocked: on the convex sphere
/// (V_u = 1, so α = 90°, and B ≈ N) the GPU's `phong-cone` and `phong` images agree pixel by pixel.
/// They differ only through (a) the bake's bent normal, which is a Monte Carlo estimate: B′ is
/// off N by at most ε = max angle(B, N) over the vertices (read from the bake's CSV), so δ is off
/// θ by at most ε, which moves (n+1)S by at most ε · max |∂(n+1)η/∂θ| (computed here by finite
/// differences of the closed form); and (b) the two tables' sampling errors (η: 5e-4; cone: 6e-3
/// for apertures of 15° and more, from its metadata — the sphere's are all 90°). All in units of k_s 2π i_a / (n+1), plus 1e-4 of f32.
#[test]
fn phong_cone_reduces_to_phong_on_a_convex_sphere() {
    if !common::gpu_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let sphere = common::root().join("assets/scenes/sphere.glb");
    let sphere = sphere.to_str().unwrap();
    let (ia, ks, n) = (1.0f64, 0.6f64, 10.0f64);
    let path = |name: &str| dir.path().join(name).to_str().unwrap().to_owned();
    let look = ["--size", "96x72", "--ia", "1", "--kd", "0.2", "--ks", "0.6", "--n", "10"];
    let mut images = Vec::new();
    for model in ["phong", "phong-cone"] {
        let out = path(&format!("{model}.exr"));
        let mut args = vec!["render", sphere, "--model", model, "--out", &out];
        args.extend(look);
        ambient(dir.path(), &args);
        images.push(common::read_exr(Path::new(&out)).2);
    }
    let csv = path("bake.csv");
    ambient(dir.path(), &["bake", sphere, "--csv", &csv]);
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (nx, bx, ca) = (col("nx"), col("bx"), col("cos_alpha"));
    let mut eps = 0.0f64;
    for line in lines {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        let dot = v[nx] * v[bx] + v[nx + 1] * v[bx + 1] + v[nx + 2] * v[bx + 2];
        eps = eps.max(dot.clamp(-1.0, 1.0).acos());
        assert_eq!(v[ca], 0.0, "the sphere is convex: cos α = 1 − V_u = 0");
    }
    let slope = (0..900)
        .map(|k| {
            let t = f64::from(k) * 0.1f64.to_radians();
            (ambient_core::eta::g(t + 1e-4, n) - ambient_core::eta::g(t, n)).abs() / 1e-4
        })
        .fold(0.0, f64::max);
    let unit = ks * 2.0 * PI * ia / (n + 1.0);
    let tolerance = unit * (slope * eps + 5e-4 + 6e-3) + 1e-4;
    let (mut worst, mut count) = (0.0f64, 0usize);
    for (a, b) in images[0].iter().zip(&images[1]) {
        if a[3] < 1.0 {
            continue;
        }
        count += 1;
        worst = worst.max(f64::from((a[0] - b[0]).abs()));
    }
    eprintln!(
        "sphere: max angle(B, N) {:.2}°, worst |phong-cone − phong| {worst:.2e} (tolerance {tolerance:.2e}) over {count} pixels",
        eps.to_degrees()
    );
    assert!(count > 1000);
    assert!(worst <= tolerance, "phong-cone differs from phong by {worst} on a convex sphere");
}

/// The error study's claim, kept as a regression test at a small size: on the bowl (non-convex),
/// `phong-cone` is closer to the ground truth than both the paper's `phong` and Lagarde's
/// heuristic, at n = 1 and n = 10 (noise-corrected RMSE; docs/verification.md's table has 0.016 vs 0.049 vs
/// 0.140 at n = 1 and 0.015 vs 0.023 vs 0.037 at n = 10, margins far beyond the noise of the
/// estimate at 64 spp).
#[test]
fn phong_cone_beats_phong_and_lagarde_on_the_bowl() {
    if !common::gpu_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("compare.json");
    let bowl = common::root().join("assets/scenes/bowl.glb");
    let out = ambient(
        dir.path(),
        &[
            "compare",
            bowl.to_str().unwrap(),
            "--models",
            "phong,phong-lagarde,phong-cone",
            "--exponents",
            "1,10",
            "--spp",
            "64",
            "--size",
            "160x90",
            "--json",
            json.to_str().unwrap(),
        ],
    );
    eprintln!("{out}");
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let exponents = v["exponents"].as_array().unwrap();
    assert_eq!(exponents.len(), 2);
    for e in exponents {
        let clean = |m: &str| e["models"][m]["rmse_without_noise"].as_f64().unwrap();
        let (p, l, c) = (clean("phong"), clean("phong-lagarde"), clean("phong-cone"));
        assert!(c < l && c < p, "n = {}: phong-cone {c} vs phong-lagarde {l} vs phong {p}", e["n"]);
    }
}

/// `ambient compare` on the default scene, Lambert with `k_d = 1/π`, `i_a = 1`: the GPU image
/// is the cosine-weighted visibility `V_c` interpolated from the vertices; the reference integrates
/// it per pixel. Their difference is per-vertex interpolation (contact shadows vary faster than
/// the 1/16 vertex spacing resolves) plus the reference's noise and the bake's own Monte Carlo
/// error (256 rays: spread ≈ 0.02 per vertex, mostly averaged out across a pixel's vertices).
/// Asserted: no bias beyond 2e-3 (interpolation of a convex-up V_c profile near the platform's
/// foot can only bias low by h²/8 · |V_c''| ≈ 1e-3 there, and the bake is unbiased) and a
/// noise-corrected RMSE under 0.01 (1% of the unoccluded value; measured 0.005).
#[test]
fn gpu_lambert_is_the_cosine_weighted_visibility() {
    if !common::gpu_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("compare.json");
    let out = ambient(
        dir.path(),
        &[
            "compare",
            "--models",
            "lambert",
            "--kd",
            "0.3183098861837907",
            "--ia",
            "1",
            "--spp",
            "256",
            "--size",
            "240x135",
            "--json",
            json.to_str().unwrap(),
        ],
    );
    eprintln!("{out}");
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let l = &v["models"]["lambert"];
    let (rmse, psnr, bias, clean) = (
        l["rmse"].as_f64().unwrap(),
        l["psnr"].as_f64().unwrap(),
        l["mean_difference"].as_f64().unwrap(),
        l["rmse_without_noise"].as_f64().unwrap(),
    );
    // The noise removal only lowers the RMSE, and by no more than the reference's own noise: a
    // pixel's estimator lies in [0, 1] here (k_d = 1/π, i_a = 1), so its variance is at most 1/4
    // per sample, 1/(4·256) at 256 spp. The PSNR's peak is the reference's brightest pixel, at
    // most 1 and, with the platform's open top in view, above ½: 20 log10(peak / RMSE).
    assert!(clean <= rmse, "noise-corrected {clean} above the raw {rmse}");
    assert!(rmse * rmse - clean * clean <= 1.0 / (4.0 * 256.0), "raw {rmse}, noise-corrected {clean}");
    let unit_peak = -20.0 * rmse.log10();
    assert!(psnr <= unit_peak + 1e-9 && psnr >= unit_peak - 20.0 * 2f64.log10(), "PSNR {psnr} dB for RMSE {rmse}");
    assert!(bias.abs() < 2e-3, "bias {bias}");
    assert!(clean < 0.01, "noise-corrected RMSE {clean}");
}

/// Bad arguments and files give one clear error naming the problem, before any GPU work.
#[test]
fn bad_render_arguments_give_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.png");
    let out = out.to_str().unwrap();
    let missing = dir.path().join("missing.glb");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["render", missing.to_str().unwrap(), "--out", out], "missing.glb"),
        (vec!["render", "--out", "picture.jpg"], "must end in .png"),
        (vec!["render", "--out", out, "--size", "0x10"], "1 to 16384"),
        (vec!["render", "--out", out, "--size", "big"], "WIDTHxHEIGHT"),
        (vec!["render", "--out", out, "--model", "glossy"], "invalid value 'glossy'"),
        (vec!["render", "--out", out, "--eye", "1,nan,2"], "three finite numbers"),
        (vec!["render", "--out", out, "--eye", "0,1,0", "--target", "0,1,0"], "eye and the target must differ"),
        (vec!["render", "--out", out, "--kd=-1"], "--kd -1"),
        (vec!["reference", "--out", out, "--model", "bent-normal"], "reference renders traditional"),
        (vec!["compare", "--models", "eta"], "eta has no reference"),
        (vec!["compare", "--exponents=-1"], "--exponents: -1 must be finite and >= 0"),
        (vec!["compare", "--error-figure", "err.exr"], "--error-figure writes a .png"),
        (vec!["lut", "--kind", "cone", "--out", out, "--depth", "1"], "128x64x1 is out of range"),
        (vec!["figure3", "--out", "fig.exr"], "figure3 writes a .png"),
    ];
    for (args, expect) in cases {
        let o = Command::new(env!("CARGO_BIN_EXE_ambient"))
            .args(&args)
            .env("AMBIENT_CACHE_DIR", dir.path())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{args:?} succeeded");
        assert!(err.contains(expect), "{args:?}: expected '{expect}' in:\n{err}");
        assert!(!err.contains("panicked"), "{args:?} panicked:\n{err}");
    }
}
