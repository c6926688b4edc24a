//! The bake against exact answers (issue: "tests against exact answers").
//!
//! Each configuration gets `M` vertices at the same point (vertices no triangle uses are baked too),
//! each with its own hash rotation of the direction lattice, so we test both
//! * every value: `|x − exact| ≤ 4σ + g`, with `σ = √(p(1 − p)/k)` the standard error of the `k`-ray
//!   unblocked fraction under independent sampling (the rotated lattice is an unbiased randomised QMC
//!   rule whose error is in practice below that), and `g` the geometric error of the tessellation;
//! * the mean over the `M` rotations: `|mean − exact| ≤ 4 s/√M + g` with `s` the observed spread:
//!   a bias larger than the noise fails even when every single value is within its tolerance.

#![allow(clippy::unwrap_used)] // Test helpers, like the tests, fail loudly on unexpected errors.

use ambient_bake::bake::{BakeSettings, bake};
use ambient_scene::scene::Scene;
use ambient_scene::shapes;
use glam::Vec3;

const RAYS: u32 = 1024;
const M: usize = 200;

fn with_probes(mut scene: Scene, p: Vec3, n: Vec3) -> (Scene, std::ops::Range<usize>) {
    let first = scene.vertex_count();
    scene.push_instance((99, 99, 0), vec![p; M], Some(vec![n; M]), None, Vec::new(), [1.0; 4]);
    (scene, first..first + M)
}

struct Check {
    name: &'static str,
    geometric: f64,
}

impl Check {
    fn values(&self, what: &str, xs: &[f64], exact: f64, k: u32) {
        let sigma = (exact * (1.0 - exact) / f64::from(k)).sqrt();
        for (i, &x) in xs.iter().enumerate() {
            assert!(
                (x - exact).abs() <= 4.0 * sigma + self.geometric,
                "{}: {what} of probe {i} = {x}, exact {exact}, 4σ = {}",
                self.name,
                4.0 * sigma
            );
        }
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (xs.len() - 1) as f64;
        let se = (var / xs.len() as f64).sqrt();
        eprintln!(
            "{}: {what}: exact {exact:.6}, mean {mean:.6} (bias {:+.2e}), spread {:.2e} (iid σ {sigma:.2e}), se of mean {se:.2e}",
            self.name,
            mean - exact,
            var.sqrt()
        );
        assert!(
            (mean - exact).abs() <= 4.0 * se + self.geometric,
            "{}: mean {what} {mean} is biased: exact {exact}, 4 se = {}",
            self.name,
            4.0 * se
        );
    }
}

fn run(
    scene: &Scene,
    settings: &ambient_bake::ValidSettings,
    probes: std::ops::Range<usize>,
) -> Vec<ambient_bake::BakedVertex> {
    let bake = bake(scene, settings, &|_, _| true).expect("bake");
    bake.vertices[probes].to_vec()
}

#[test]
fn bottom_centre_of_a_cylindrical_well() {
    for (r, h) in [(1.0f32, 1.0f32), (0.5, 2.0), (2.0, 0.5)] {
        let offset = 1e-4 * r.min(h);
        let mesh = shapes::well(r, h, 3.0 * r, 512, 4);
        let mut scene = Scene::default();
        mesh.add_to(&mut scene, (0, 0, 0));
        let (scene, probes) = with_probes(scene, Vec3::new(0.0, -h, 0.0), Vec3::Y);
        let settings = BakeSettings { rays: RAYS, offset: Some(offset), ..Default::default() }.validate().unwrap();
        let out = run(&scene, &settings, probes);
        // The origin is lifted by the offset: the well it sees is that much shallower.
        let a = f64::from(r).atan2(f64::from(h - offset));
        let (kc, ku) = settings.split();
        // A 512-gon inscribed in the circle: radius error r(1 − cos(π/512)) ≈ 1.9e-5 r.
        let check = Check { name: "well", geometric: 1e-4 };
        check.values("V_u", &out.iter().map(|v| f64::from(v.v_u)).collect::<Vec<_>>(), 1.0 - a.cos(), ku);
        check.values("V_c", &out.iter().map(|v| f64::from(v.v_c)).collect::<Vec<_>>(), a.sin().powi(2), kc);
        for v in &out {
            assert!((v.cos_alpha - (1.0 - v.v_u)).abs() < 1e-6);
            // By symmetry the bent normal is the axis; its estimate scatters by about 1/√k radians.
            let tilt = f64::from(Vec3::from(v.bent).angle_between(Vec3::Y));
            assert!(tilt < 4.0 / f64::from(RAYS).sqrt(), "well bent normal tilted by {tilt}");
        }
    }
}

#[test]
fn open_plane_and_convex_sphere_see_everything() {
    let mut scene = Scene::default();
    shapes::plane(Vec3::ZERO, 10.0, 8).add_to(&mut scene, (0, 0, 0));
    let mut sphere_scene = Scene::default();
    shapes::sphere(Vec3::ZERO, 1.0, 48, 24).add_to(&mut sphere_scene, (0, 0, 0));
    for (name, s) in [("plane", scene), ("sphere", sphere_scene)] {
        let bake =
            bake(&s, &BakeSettings { rays: 256, ..Default::default() }.validate().unwrap(), &|_, _| true).unwrap();
        for (i, v) in bake.vertices.iter().enumerate() {
            assert_eq!((v.v_u, v.v_c, v.cos_alpha), (1.0, 1.0, 0.0), "{name} vertex {i}");
            let n = s.normals[i];
            // All rays free: B is the balance-weighted mean of the lattice, within lattice error of N.
            assert!(Vec3::from(v.bent).angle_between(n) < 0.05, "{name} vertex {i}: bent {:?} vs {n}", v.bent);
        }
    }
}

fn wall_scene(d: f32, height: f32, width: f32) -> Scene {
    let mut scene = Scene::default();
    shapes::plane(Vec3::new(0.0, 0.0, 0.0), width, 2).add_to(&mut scene, (0, 0, 0));
    shapes::wall(-d, width, height, 2).add_to(&mut scene, (1, 1, 0));
    scene
}

#[test]
fn point_at_the_foot_of_a_tall_wide_wall() {
    // The probe lies on the wall's bottom edge: half the hemisphere goes into the wall.
    let scene = wall_scene(0.0, 50.0, 100.0);
    let (scene, probes) = with_probes(scene, Vec3::ZERO, Vec3::Y);
    let settings = BakeSettings { rays: RAYS, ..Default::default() }.validate().unwrap();
    let out = run(&scene, &settings, probes);
    let (kc, ku) = settings.split();
    let check = Check { name: "foot of wall", geometric: 1e-9 };
    check.values("V_u", &out.iter().map(|v| f64::from(v.v_u)).collect::<Vec<_>>(), 0.5, ku);
    check.values("V_c", &out.iter().map(|v| f64::from(v.v_c)).collect::<Vec<_>>(), 0.5, kc);
}

#[test]
fn point_at_a_distance_from_a_wide_wall() {
    for (d, height) in [(1.0f32, 1.0f32), (1.0, 3.0), (2.0, 0.5)] {
        let width = 800.0 * d.max(height);
        let scene = wall_scene(d, height, width);
        let (scene, probes) = with_probes(scene, Vec3::ZERO, Vec3::Y);
        let offset = 1e-4 * d.min(height);
        let settings = BakeSettings { rays: RAYS, offset: Some(offset), ..Default::default() }.validate().unwrap();
        let out = run(&scene, &settings, probes);
        // Lifted by the offset, the wall is that much lower.
        let gamma = f64::from(height - offset).atan2(f64::from(d));
        let (kc, ku) = settings.split();
        // Finite width w: the strips beyond |z| > w/2 subtend about H d/(w/2)² / 2π ≈ 1e-6 here.
        let check = Check { name: "wall", geometric: 1e-5 };
        check.values(
            "V_u",
            &out.iter().map(|v| f64::from(v.v_u)).collect::<Vec<_>>(),
            1.0 - gamma / std::f64::consts::PI,
            ku,
        );
        check.values("V_c", &out.iter().map(|v| f64::from(v.v_c)).collect::<Vec<_>>(), (1.0 + gamma.cos()) / 2.0, kc);
        // ∫_Π L dω = (π/2)(sin γ, 1 + cos γ, 0) with the wall on −x: B leans away from it by γ/2.
        let tilts: Vec<f64> = out.iter().map(|v| f64::from(v.bent[0]).atan2(f64::from(v.bent[1]))).collect();
        let mean = tilts.iter().sum::<f64>() / tilts.len() as f64;
        let sd = (tilts.iter().map(|t| (t - mean).powi(2)).sum::<f64>() / (M - 1) as f64).sqrt();
        assert!(
            (mean - gamma / 2.0).abs() <= 4.0 * sd / (M as f64).sqrt() + 1e-5,
            "bent tilt {mean} vs {}",
            gamma / 2.0
        );
    }
}

/// `--max-distance`: from the bottom centre of a well (r = h = 1), the wall is at distance r / sin φ
/// along a ray at angle φ from the axis, so only the rays with sin φ ≥ r/D are blocked:
/// the effective opening is `max(a, asin(r/D))`, and with D < r nothing is blocked.
#[test]
fn max_distance_ignores_farther_occluders() {
    let (r, h) = (1.0f32, 1.0f32);
    let mut scene = Scene::default();
    shapes::well(r, h, 3.0, 512, 4).add_to(&mut scene, (0, 0, 0));
    let (scene, probes) = with_probes(scene, Vec3::new(0.0, -h, 0.0), Vec3::Y);
    for d in [0.8f32, 1.2, 1.6] {
        let offset = 1e-4;
        let settings = BakeSettings { rays: RAYS, offset: Some(offset), max_distance: Some(d), ..Default::default() }
            .validate()
            .unwrap();
        let out = run(&scene, &settings, probes.clone());
        let a = f64::from(r).atan2(f64::from(h - offset));
        let open = if d <= r { std::f64::consts::FRAC_PI_2 } else { a.max((f64::from(r) / f64::from(d)).asin()) };
        let (kc, ku) = settings.split();
        let check = Check { name: "well with max distance", geometric: 1e-4 };
        check.values("V_u", &out.iter().map(|v| f64::from(v.v_u)).collect::<Vec<_>>(), 1.0 - open.cos(), ku);
        check.values("V_c", &out.iter().map(|v| f64::from(v.v_c)).collect::<Vec<_>>(), open.sin().powi(2), kc);
    }
}
