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
    let env = dir.path().join("patch.hdr");
    let texels = write_environment(&env, 64, |d| {
        let glow = if d.dot(patch) > 0.93 { 6.0 } else { 0.0 };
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
        let out = dir.path().join(format!("lambert-{rotation}.exr"));
        let view = ["--albedo", "white", "--eye", "2.2,3,2.2", "--target", "0,0,0", "--fov", "40", "--size", "96x96"];
        render_lambert(dir.path(), &sphere, &env, rotation, &view, &out);
        let (_, _, gpu) = common::read_exr(&out);
        let turn = |d: DVec3| {
            let (s, c) = rotation.to_radians().sin_cos();
            DVec3::new(c * d.x + s * d.z, d.y, -s * d.x + c * d.z)
        };
        let turned: Vec<(DVec3, f64, [f64; 3])> = texels.iter().map(|&(d, o, l)| (turn(d), o, l)).collect();
        let (mut sum_sq, mut peak, mut count) = (0.0f64, 0.0f64, 0usize);
        let (mut plus_z, mut plus_x) = ((0.0, 0), (0.0, 0));
        for i in 0..h {
            for j in 0..w {
                let k = (i * w + j) as usize;
                if gpu[k][3] < 1.0 {
                    continue;
                }
                let (o, d) = cam.ray(f64::from(j) + 0.5, f64::from(i) + 0.5, w, h);
                let (o, d) = (o.as_dvec3(), d.as_dvec3());
                // |o + t d| = 1: the nearer root.
                let (bq, cq) = (o.dot(d), o.length_squared() - 1.0);
                let disc = bq * bq - cq;
                if disc <= 0.0 {
                    continue;
                }
                let n = (o + d * (-bq - disc.sqrt())).normalize();
                // The facets' silhouette: keep to normals clearly facing the eye.
                if n.dot(-d) < 0.2 {
                    continue;
                }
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
        }
        assert!(count > 2000 && plus_z.1 > 50 && plus_x.1 > 50, "{count} pixels, {} +Z, {} +X", plus_z.1, plus_x.1);
        let psnr = 10.0 * (peak * peak / (sum_sq / (3 * count) as f64)).log10();
        let (z, x) = (plus_z.0 / f64::from(plus_z.1), plus_x.0 / f64::from(plus_x.1));
        eprintln!(
            "rotation {rotation}°: {psnr:.1} dB against the exact irradiance over {count} pixels; +Z side {z:.3}, +X side {x:.3}"
        );
        assert!(psnr >= 40.0, "rotation {rotation}°: {psnr:.1} dB");
        if rotation == 0.0 {
            assert!(z > 1.5 * x, "the patch towards +Z lights the +Z side: {z} against {x}");
        } else {
            assert!(x > 1.5 * z, "turned by 90°, the patch lights the +X side: {x} against {z}");
        }
    }
}

/// Turning the environment by `D` draws what turning the scene and the camera by `−D` draws
/// (docs/design.md §7: the irradiance map is read at `u + D/2π`, the SH coefficients projected from
/// the turned map, the bake's transfer in world axes): two boxes on a floor, the light mostly from
/// one patch, so that the occluded part matters. The two bakes see the same geometry in different
/// frames, so they differ by their Monte Carlo noise only (2048 rays a vertex): at least 42 dB
/// between the images (46.8 measured). The test can fail: the turn's opposite sign (`−D` for the map) leaves the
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
