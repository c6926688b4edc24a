//! Environment lighting through the `ambient` binary against independent computations
//! (docs/design.md §7): `lambert` of a convex sphere against the exact irradiance of the map,
//! summed here in f64 from the file's texels; the convention (a bright patch at +Z lights the +Z
//! side, and the +X side once turned by 90°); turning the map against turning the scene and the
//! camera.

#![allow(clippy::unwrap_used)] // Test helpers, like the tests, fail loudly on unexpected errors.

mod common;

use std::f64::consts::PI;
use std::path::Path;

use ambient_scene::gltf_write::GltfBuilder;
use ambient_scene::shapes;
use glam::{DVec3, Vec3};

/// An equirectangular map of `f(direction)` at its texel centres (the convention of
/// docs/design.md §7, written out here: u = ½ + atan2(z, x)/2π, row acos(y)/π), written as a
/// Radiance file; returns the texels as the file holds them (RGBE-rounded, read back by the
/// `image` crate) with each texel's direction and solid angle.
fn write_environment(path: &Path, h: u32, f: impl Fn(DVec3) -> [f32; 3]) -> Vec<(DVec3, f64, [f64; 3])> {
    let w = 2 * h;
    let dir = |i: u32, j: u32| {
        let (u, theta) = ((f64::from(i) + 0.5) / f64::from(w), (f64::from(j) + 0.5) / f64::from(h) * PI);
        let phi = (u - 0.5) * 2.0 * PI;
        DVec3::new(theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin())
    };
    let pixels: Vec<image::Rgb<f32>> =
        (0..h).flat_map(|j| (0..w).map(move |i| (i, j))).map(|(i, j)| image::Rgb(f(dir(i, j)))).collect();
    image::codecs::hdr::HdrEncoder::new(std::fs::File::create(path).unwrap())
        .encode(&pixels, w as usize, h as usize)
        .unwrap();
    let back = image::open(path).unwrap().into_rgb32f();
    (0..h)
        .flat_map(|j| (0..w).map(move |i| (i, j)))
        .map(|(i, j)| {
            let (t0, t1) = (f64::from(j) / f64::from(h) * PI, f64::from(j + 1) / f64::from(h) * PI);
            let omega = 2.0 * PI / f64::from(w) * (t0.cos() - t1.cos());
            let p = back.get_pixel(i, j).0;
            (dir(i, j), omega, [f64::from(p[0]), f64::from(p[1]), f64::from(p[2])])
        })
        .collect()
}

/// The fully covered pixels of a `w × h` render (`gpu`, RGBA) of the unit sphere at the origin
/// seen by `cam`: per pixel its index, the analytic normal where the pixel centre's ray meets the
/// sphere (the nearer root of `|o + t d| = 1`) and the ray's direction, for normals facing the eye
/// by at least `facing` (`N·(−d)`: the facets' silhouette left out).
fn sphere_pixels(
    cam: &ambient_core::camera::Camera,
    (w, h): (u32, u32),
    gpu: &[[f32; 4]],
    facing: f64,
) -> Vec<(usize, DVec3, DVec3)> {
    let mut out = Vec::new();
    for i in 0..h {
        for j in 0..w {
            let k = (i * w + j) as usize;
            if gpu[k][3] < 1.0 {
                continue;
            }
            let (o, d) = cam.ray(f64::from(j) + 0.5, f64::from(i) + 0.5, w, h);
            let (o, d) = (o.as_dvec3(), d.as_dvec3());
            let (bq, cq) = (o.dot(d), o.length_squared() - 1.0);
            let disc = bq * bq - cq;
            if disc <= 0.0 {
                continue;
            }
            let n = (o + d * (-bq - disc.sqrt())).normalize();
            if n.dot(-d) >= facing {
                out.push((k, n, d));
            }
        }
    }
    out
}

/// `ambient render SCENE --model lambert --env ENV --env-rotation DEG --kd 1/π --ka 0 --ks 0`
/// with `view`'s options, to `out` (cached in `dir`).
fn render_lambert(dir: &Path, scene: &Path, env: &Path, rotation: f64, view: &[&str], out: &Path) {
    let rotation = rotation.to_string();
    let mut args = vec!["render", scene.to_str().unwrap(), "--model", "lambert", "--env", env.to_str().unwrap()];
    args.extend(["--env-rotation", &rotation, "--kd", "0.3183099", "--ka", "0", "--ks", "0"]);
    args.extend_from_slice(view);
    args.extend(["--out", out.to_str().unwrap()]);
    common::ambient(dir, &args);
}

/// `lambert` under an environment on a white convex sphere against its exact irradiance, and the
/// convention: a map with a soft gradient and a bright patch towards +Z (the hard case for a
/// spherical-harmonic approximation), at rotations 0° and 90°, `k_d = 1/π` so that the image is
/// `E(N)/π`. The exact side is written here: the texels as the file holds them, summed in f64 over
/// the whole map, `E(N) = Σ L_t max(N·R ω_t, 0) ΔΩ_t` with `R` the turn about +Y (+X towards −Z)
/// and `N` the analytic normal where the pixel's ray meets the sphere.
///
/// Tolerance: ≥ 40 dB (peak: the brightest exact pixel) over the pixels the sphere covers in full,
/// the bound the renderer's irradiance map is designed for (its cube of 32² texels a face
/// interpolated, within about 3·10⁻⁴ of the peak away from the patch's terminator; half floats,
/// 5·10⁻⁴; the mesh's interpolated normals against the analytic ones; 70.2 dB measured). And the patch lights the side it faces: with
/// rotation 0 the +Z side is over 1.5× brighter than the +X side, with rotation 90 the +X side over
/// 1.5× the +Z side (both sides see the sky and part of the patch: 2.0× measured).
#[test]
fn lambert_under_an_environment_is_the_exact_irradiance_of_a_convex_sphere() {
    if !common::gpu_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let patch = DVec3::new(0.0, 0.35, 1.0).normalize();
    // The patch, 43° across; and a sun (a disc 3° across, towards the same side, holding about
    // half the light: the renderer splits it off and shadows it per pixel, a convex object
    // shadowing only itself beyond its terminator, where the cosine is zero).
    for (name, height, sun) in [("patch", 64, false), ("sun", 128, true)] {
        let env = dir.path().join(format!("{name}.hdr"));
        let texels = write_environment(&env, height, |d| {
            let glow = if sun {
                if d.dot(patch) > 1.5f64.to_radians().cos() { 2000.0 } else { 0.0 }
            } else if d.dot(patch) > 0.93 {
                6.0
            } else {
                0.0
            };
            [(0.25 + 0.1 * d.y + glow) as f32, (0.3 + 0.1 * d.y + glow) as f32, (0.35 + 0.15 * d.y + glow * 0.8) as f32]
        });
        let mut b = GltfBuilder::default();
        b.add_mesh(&shapes::sphere(Vec3::ZERO, 1.0, 192, 96), "sphere", None);
        let sphere = dir.path().join("sphere.glb");
        std::fs::write(&sphere, b.to_glb()).unwrap();
        // From above and in front, so that the +X and +Z sides are both in view.
        let cam = ambient_core::camera::Camera {
            eye: Vec3::new(2.2, 3.0, 2.2),
            target: Vec3::ZERO,
            up: Vec3::Y,
            fov_y_deg: 40.0,
        };
        let (w, h) = (96u32, 96u32);
        for rotation in [0.0f64, 90.0] {
            let out = dir.path().join(format!("lambert-{name}-{rotation}.exr"));
            let view =
                ["--albedo", "white", "--eye", "2.2,3,2.2", "--target", "0,0,0", "--fov", "40", "--size", "96x96"];
            render_lambert(dir.path(), &sphere, &env, rotation, &view, &out);
            let (_, _, gpu) = common::read_exr(&out);
            let turn = |d: DVec3| {
                let (s, c) = rotation.to_radians().sin_cos();
                DVec3::new(c * d.x + s * d.z, d.y, -s * d.x + c * d.z)
            };
            let turned: Vec<(DVec3, f64, [f64; 3])> = texels.iter().map(|&(d, o, l)| (turn(d), o, l)).collect();
            let (mut sum_sq, mut peak, mut count) = (0.0f64, 0.0f64, 0usize);
            let (mut plus_z, mut plus_x) = ((0.0, 0), (0.0, 0));
            for (k, n, _) in sphere_pixels(&cam, (w, h), &gpu, 0.2) {
                let mut e = [0.0f64; 3];
                for (t, omega, l) in &turned {
                    let c = n.dot(*t).max(0.0) * omega;
                    for ch in 0..3 {
                        e[ch] += l[ch] * c;
                    }
                }
                for ch in 0..3 {
                    let exact = e[ch] / PI;
                    peak = peak.max(exact);
                    sum_sq += (f64::from(gpu[k][ch]) - exact).powi(2);
                }
                count += 1;
                let grey = f64::from(gpu[k][0] + gpu[k][1] + gpu[k][2]);
                if n.z > 0.6 && n.x.abs() < 0.3 {
                    plus_z = (plus_z.0 + grey, plus_z.1 + 1);
                }
                if n.x > 0.6 && n.z.abs() < 0.3 {
                    plus_x = (plus_x.0 + grey, plus_x.1 + 1);
                }
            }
            assert!(count > 2000 && plus_z.1 > 50 && plus_x.1 > 50, "{count} pixels, {} +Z, {} +X", plus_z.1, plus_x.1);
            let psnr = 10.0 * (peak * peak / (sum_sq / (3 * count) as f64)).log10();
            let (z, x) = (plus_z.0 / f64::from(plus_z.1), plus_x.0 / f64::from(plus_x.1));
            eprintln!(
                "{name}, rotation {rotation}°: {psnr:.1} dB against the exact irradiance over {count} pixels; +Z side {z:.3}, +X side {x:.3}"
            );
            assert!(psnr >= 40.0, "{name}, rotation {rotation}°: {psnr:.1} dB");
            if rotation == 0.0 {
                assert!(z > 1.5 * x, "the {name} towards +Z lights the +Z side: {z} against {x}");
            } else {
                assert!(x > 1.5 * z, "turned by 90°, the {name} lights the +X side: {x} against {z}");
            }
        }
    }
}

/// The Phong models' specular under an environment on a white convex sphere against its exact
/// value, `k_s ∫_{N·ω>0} L(ω) max(R·ω, 0)^n dω` with `R = 2N(N·V) − V`, summed here in f64 over the
/// file's texels for the analytic normal where each pixel's ray meets the sphere (a sky with a
/// bright patch 16° across, low in the sky, over a dark ground, turned by 30°), `k_s = 1, k_d = 0`. On a convex object every model's
/// unblocked share is the lobe above the horizon, so each is `2π η(θ, n) P_n(R)`: the lobe map at `R`
/// times the share, exact where the lobe is whole and off, at grazing views, by the share's part
/// below the horizon times the difference of the map's radiance below and above it (docs/design.md
/// §8), which the lobe map's reading direction, raised towards the normal to the clipped lobe's mean
/// elevation, reduces. Tolerance: ≥ 46 dB (peak: the brightest exact pixel) at n = 8 and 32,
/// all pixels but the outermost ring (`N·V < 0.05`, where the mesh's facets part from the
/// analytic sphere); measured 51.6–61.2 dB; read at `R` itself, 42.6 dB at n = 8 (it fails).
#[test]
fn the_phong_models_specular_under_an_environment_is_exact_on_a_convex_sphere() {
    if !common::gpu_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    // A sky over a dark ground, the horizon sharp, and a bright patch low in the sky: where the
    // lobe reaches below a grazing surface's horizon, what it would see there differs most.
    let patch = DVec3::new(0.0, 0.25, 1.0).normalize();
    // The patch; and a sun there instead (a disc 3° across holding about half the light), which
    // the renderer splits off: its specular drawn from its direction and size.
    for (name, height, sun) in [("patch", 64, false), ("sun", 128, true)] {
        let env = dir.path().join(format!("{name}.hdr"));
        let texels = write_environment(&env, height, |d| {
            let glow = if sun {
                if d.dot(patch) > 1.5f64.to_radians().cos() { 2000.0 } else { 0.0 }
            } else if d.dot(patch) > 0.96 {
                8.0
            } else {
                0.0
            };
            let sky = if d.y > 0.0 { 0.3 + 0.9 * d.y } else { 0.04 };
            [(sky + glow) as f32, (sky + 0.05 + glow) as f32, (1.3 * sky + glow * 0.8) as f32]
        });
        let mut b = GltfBuilder::default();
        b.add_mesh(&shapes::sphere(Vec3::ZERO, 1.0, 192, 96), "sphere", None);
        let sphere = dir.path().join("sphere.glb");
        std::fs::write(&sphere, b.to_glb()).unwrap();
        let cam = ambient_core::camera::Camera {
            eye: Vec3::new(2.2, 1.2, 2.6),
            target: Vec3::ZERO,
            up: Vec3::Y,
            fov_y_deg: 40.0,
        };
        let (w, h) = (96u32, 96u32);
        let rotation = 30.0f64;
        let turn = |d: DVec3| {
            let (s, c) = rotation.to_radians().sin_cos();
            DVec3::new(c * d.x + s * d.z, d.y, -s * d.x + c * d.z)
        };
        let turned: Vec<(DVec3, f64, [f64; 3])> = texels.iter().map(|&(d, o, l)| (turn(d), o, l)).collect();
        let cases = [
            ("phong", 8.0),
            ("phong-lagarde", 8.0),
            ("phong-cone", 8.0),
            ("phong-caps", 8.0),
            ("phong", 32.0),
            ("phong-caps", 32.0),
        ];
        for (model, n) in cases {
            let out = dir.path().join(format!("{name}-{model}-{n}.exr"));
            let n_text = n.to_string();
            let mut args = vec!["render", sphere.to_str().unwrap(), "--model", model, "--env", env.to_str().unwrap()];
            args.extend([
                "--env-rotation",
                "30",
                "--kd",
                "0",
                "--ka",
                "0",
                "--ks",
                "1",
                "--n",
                &n_text,
                "--albedo",
                "white",
            ]);
            args.extend(["--eye", "2.2,1.2,2.6", "--target", "0,0,0", "--fov", "40", "--size", "96x96", "--out"]);
            args.push(out.to_str().unwrap());
            common::ambient(dir.path(), &args);
            let (_, _, gpu) = common::read_exr(&out);
            let (mut sum_sq, mut peak, mut count) = (0.0f64, 0.0f64, 0usize);
            for (k, normal, d) in sphere_pixels(&cam, (w, h), &gpu, 0.05) {
                let r = normal * (2.0 * normal.dot(-d)) + d;
                let mut e = [0.0f64; 3];
                for (t, omega, l) in &turned {
                    if normal.dot(*t) <= 0.0 {
                        continue;
                    }
                    let c = r.dot(*t).max(0.0).powf(n) * omega;
                    for ch in 0..3 {
                        e[ch] += l[ch] * c;
                    }
                }
                for ch in 0..3 {
                    peak = peak.max(e[ch]);
                    sum_sq += (f64::from(gpu[k][ch]) - e[ch]).powi(2);
                }
                count += 1;
            }
            assert!(count > 2000, "{count} pixels");
            let psnr = 10.0 * (peak * peak / (sum_sq / (3 * count) as f64)).log10();
            eprintln!(
                "{name}: {model}, n = {n}: {psnr:.1} dB against the exact specular over {count} pixels (peak {peak:.2})"
            );
            assert!(psnr >= 46.0, "{name}: {model}, n = {n}: {psnr:.1} dB");
        }
    }
}

/// Turning the environment by `D` draws what turning the scene and the camera by `−D` draws
/// (docs/design.md §7: the irradiance map is read at `u + D/2π`, the SH coefficients projected from
/// the turned map, the bake's transfer in world axes): two boxes on a floor, the light mostly from
/// one patch, so that the occluded part matters. The two bakes see the same geometry in different
/// frames, so they differ by their Monte Carlo noise only (2048 rays a vertex): at least 42 dB
/// between the images (47.3 measured). The test can fail: the turn's opposite sign (`−D` for the map) leaves the
/// images under 25 dB apart.
#[test]
fn turning_the_environment_is_turning_the_scene_and_the_camera() {
    if !common::gpu_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let patch = DVec3::new(0.6, 0.5, 0.3).normalize();
    let env = dir.path().join("patch.hdr");
    write_environment(&env, 64, |d| {
        let glow = if d.dot(patch) > 0.9 { 5.0 } else { 0.0 };
        [(0.2 + 0.1 * d.y.max(0.0) + glow) as f32, (0.25 + 0.1 * d.y.max(0.0) + glow) as f32, (0.3 + glow) as f32]
    });
    let d = 70f32;
    let turn = |v: Vec3, deg: f32| {
        let (s, c) = deg.to_radians().sin_cos();
        Vec3::new(c * v.x + s * v.z, v.y, -s * v.x + c * v.z)
    };
    let write = |name: &str, deg: f32| {
        let mut b = GltfBuilder::default();
        let meshes =
            [shapes::plane(Vec3::ZERO, 4.0, 16), shapes::grid_box(Vec3::new(-0.3, 0.5, 0.0), Vec3::splat(0.5), 6)];
        for (k, mut m) in meshes.into_iter().enumerate() {
            m.positions.iter_mut().for_each(|p| *p = turn(*p, deg));
            m.normals.iter_mut().for_each(|n| *n = turn(*n, deg));
            b.add_mesh(&m, &format!("part{k}"), None);
        }
        let path = dir.path().join(name);
        std::fs::write(&path, b.to_glb()).unwrap();
        path
    };
    let (upright, turned) = (write("upright.glb", 0.0), write("turned.glb", -d));
    let (eye, target) = (Vec3::new(2.5, 2.2, 3.0), Vec3::new(0.0, 0.3, 0.0));
    let v3 = |v: Vec3| format!("{},{},{}", v.x, v.y, v.z);
    let render = |scene: &Path, rotation: f32, eye: Vec3, target: Vec3, name: &str| {
        let out = dir.path().join(name);
        let (eye, target) = (v3(eye), v3(target));
        let view = ["--rays", "2048", "--eye", &eye, "--target", &target, "--size", "128x96"];
        render_lambert(dir.path(), scene, &env, f64::from(rotation), &view, &out);
        common::read_exr(&out).2
    };
    let a = render(&upright, d, eye, target, "a.exr");
    let b = render(&turned, 0.0, turn(eye, -d), turn(target, -d), "b.exr");
    let wrong = render(&upright, -d, eye, target, "wrong.exr");
    let psnr = |x: &[[f32; 4]], y: &[[f32; 4]]| {
        let (mut sum, mut peak, mut n) = (0.0f64, 0.0f64, 0usize);
        for (p, q) in x.iter().zip(y) {
            if p[3] < 1.0 || q[3] < 1.0 {
                continue;
            }
            for c in 0..3 {
                sum += f64::from(p[c] - q[c]).powi(2);
                peak = peak.max(f64::from(q[c]));
            }
            n += 3;
        }
        assert!(n > 20_000, "{n} values compared");
        10.0 * (peak * peak / (sum / n as f64)).log10()
    };
    let (same, opposite) = (psnr(&a, &b), psnr(&wrong, &b));
    eprintln!("turned map against turned scene: {same:.1} dB; the opposite turn: {opposite:.1} dB");
    assert!(same >= 42.0, "turning the map is not turning the scene: {same:.1} dB");
    assert!(opposite < 25.0, "the opposite turn is indistinguishable ({opposite:.1} dB): the test cannot fail");
}

/// Under a constant map every Phong model's specular is its uniform-sky specular (docs/design.md
/// §8: the lobe map of a constant is that constant, and each model keeps its own unblocked
/// share): the stairs (self-occluding steps, so that the shares differ between the models), the
/// specular term alone, rendered with `--env` of a map of radiance 0.75 and without it at
/// `--ia 0.75`. Tolerance: ≥ 60 dB (peak: the brightest pixel of the uniform image) — 0.75 is
/// exact in RGBE and in half floats, what is left is the lobe map's f32 sums (10⁻⁴) and the
/// order of the shader's products; a share that differs from the model's own (η for the
/// occluded models, say) leaves the images under 30 dB apart.
#[test]
fn under_a_constant_map_the_specular_is_the_uniform_skys() {
    if !common::gpu_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let env = dir.path().join("grey.hdr");
    write_environment(&env, 32, |_| [0.75; 3]);
    let stairs = common::root().join("assets/scenes/stairs.glb");
    for model in ["phong", "phong-lagarde", "phong-cone", "phong-caps"] {
        let mut images = Vec::new();
        for lit in [true, false] {
            let out = dir.path().join(format!("{model}-{lit}.exr"));
            let mut args = vec!["render", stairs.to_str().unwrap(), "--model", model, "--kd", "0", "--ka", "0"];
            args.extend(["--ks", "1", "--n", "16", "--ia", "0.75", "--size", "128x96", "--out", out.to_str().unwrap()]);
            if lit {
                args.extend(["--env", env.to_str().unwrap()]);
            }
            common::ambient(dir.path(), &args);
            images.push(common::read_exr(&out).2);
        }
        let zeros = vec![0.0f32; images[1].len()];
        let e = ambient_core::image_metrics::error(&images[0], &images[1], &zeros);
        eprintln!("{model}: {:.1} dB between the constant map and the uniform sky", e.psnr);
        assert!(e.psnr >= 60.0, "{model}: {:.1} dB", e.psnr);
    }
}

/// Under a map with a sun — a disc 2° across, 40° up, holding about 60 % of the light, over a
/// gradient sky — on the torus knot over its floor, against the ground truth (`compare --env`:
/// exact visibility per pixel, the map importance-sampled; the reference's noise taken out): the
/// split-off sun shadowed per pixel brings `lambert`'s error to at most a third of `lambert-ao`'s
/// and `phong-caps`' to at most a third of `phong-lagarde`'s at n = 8 and 32 (160×120, 64 spp).
/// Measured: lambert 0.07×, phong-caps 0.19× / 0.25×; with the sun left in the SH transfer (no
/// split) lambert is 0.67×, so the test fails without it.
#[test]
fn under_a_sun_the_shadowed_models_cut_the_industrys_error_to_a_third() {
    if !common::gpu_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let sun = DVec3::new(0.5, 0.64, -0.58).normalize();
    let env = dir.path().join("sun.hdr");
    write_environment(&env, 256, |d| {
        let glow = if d.dot(sun) > 1f64.to_radians().cos() { 2500.0 } else { 0.0 };
        let sky = if d.y > 0.0 { 0.25 + 0.5 * d.y } else { 0.08 };
        [(sky + glow) as f32, (sky + 0.03 + glow * 0.95) as f32, (1.4 * sky + glow * 0.85) as f32]
    });
    let knot = common::root().join("assets/scenes/torus-knot.glb");
    for (terms, better, industry) in [("diffuse", "lambert", "lambert-ao"), ("specular", "phong-caps", "phong-lagarde")]
    {
        let json = dir.path().join(format!("{terms}.json"));
        let mut args = vec!["compare", knot.to_str().unwrap(), "--env", env.to_str().unwrap(), "--terms", terms];
        args.extend(["--ia", "1", "--ks", "1", "--exponents", "8,32", "--spp", "64", "--size", "160x120"]);
        args.extend(["--json", json.to_str().unwrap()]);
        common::ambient(dir.path(), &args);
        let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
        for e in v["exponents"].as_array().unwrap() {
            let clean = |m: &str| e["models"][m]["rmse_without_noise"].as_f64().unwrap();
            let (ours, theirs) = (clean(better), clean(industry));
            eprintln!("{terms}, n = {}: {better} {ours:.4}, {industry} {theirs:.4} ({:.2}×)", e["n"], ours / theirs);
            assert!(ours <= theirs / 3.0, "{terms}, n = {}: {better} {ours} against {industry} {theirs}", e["n"]);
        }
    }
}

/// With the levels of detail (`--lod auto`), the suns' shadow maps draw the levels whose error is
/// at most one of the map's texels (docs/design.md §7): on the airliner under a written sun, fewer
/// than half the triangles, and the image stays within the bound levels of detail keep without a
/// sun (tests/lod.rs: ≥ 35 dB of `--lod off`, the same pixels covered). Measured: 23 766 of
/// 73 527 triangles, 39.9 dB; under Blender's city map the image with the shadow's levels is
/// 69 dB from the one whose shadow pass draws every triangle (an experiment).
#[test]
fn a_suns_shadow_with_levels_of_detail_draws_fewer_triangles_within_the_bound() {
    if !common::gpu_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let sun = DVec3::new(-0.4, 0.7, 0.3).normalize();
    let env = dir.path().join("sun.hdr");
    write_environment(&env, 128, |d| {
        let glow = if d.dot(sun) > 2f64.to_radians().cos() { 800.0 } else { 0.0 };
        let sky = if d.y > 0.0 { 0.3 + 0.4 * d.y } else { 0.1 };
        [(sky + glow) as f32, (sky + glow) as f32, (sky + glow) as f32]
    });
    let airliner = common::root().join("assets/scenes/airliner.glb");
    let render = |lod: &str| {
        let out = dir.path().join(format!("{lod}.exr"));
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_ambient"))
            .args(["render", airliner.to_str().unwrap(), "--env", env.to_str().unwrap(), "--model", "lambert"])
            .args(["--lod", lod, "--out", out.to_str().unwrap()])
            .env("AMBIENT_CACHE_DIR", dir.path())
            .env("RUST_LOG", "info")
            .output()
            .unwrap();
        let log = String::from_utf8_lossy(&o.stderr).into_owned();
        assert!(o.status.success(), "{log}");
        (common::read_exr(&out).2, log)
    };
    let ((auto, log), (off, _)) = (render("auto"), render("off"));
    let line = log.lines().find(|l| l.contains("the suns' shadows draw")).unwrap_or_else(|| panic!("{log}"));
    let words: Vec<&str> = line.split_whitespace().collect();
    let at = words.iter().position(|w| *w == "draw").unwrap();
    let (drawn, full): (usize, usize) = (words[at + 1].parse().unwrap(), words[at + 3].parse().unwrap());
    let psnr = ambient_core::image_metrics::display_psnr(&auto, &off);
    let overlap = ambient_core::image_metrics::coverage_overlap(&auto, &off);
    eprintln!("the shadows draw {drawn} of {full} triangles; {psnr:.1} dB, coverage overlap {overlap:.4}");
    assert!(drawn * 2 < full, "{drawn} of {full} triangles");
    assert!(psnr >= 35.0 && overlap >= 0.99, "{psnr} dB, overlap {overlap}");
}
