//! The bake's two-cap fit (`ambient_bake::specular_fit`) on configurations with a known answer,
//! against the exact lobe integrals (computed here on a grid over the hemisphere, independently of
//! the bake's rays): under a hovering square it takes the occluder cap (whose axis is the normal by
//! symmetry), under two skylights two unblocked caps, each far closer than the single cone; at the
//! bottom of a well, whose sky is one cap around the normal, it keeps the cone. At the default 256
//! rays, pooling each vertex's fit with its like neighbours' brings a patch of vertices that see
//! alike closer to the exact lobe integrals than each vertex's own fit.

#![allow(clippy::unwrap_used)]

use ambient_bake::BakeSettings;
use ambient_bake::bake::{BakedVertex, Occluders, bake_vertices};
use ambient_core::caps::caps_g;
use ambient_core::cone::cone_g;
use ambient_core::reference::lobe_fraction_where;
use ambient_scene::{Scene, shapes};
use glam::{DVec3, Vec3};
use std::f64::consts::PI;

/// Vertex 0 of `scene` baked with 4096 rays.
fn bake_first(scene: &Scene) -> BakedVertex {
    let settings = BakeSettings { rays: 4096, ..Default::default() }.validate().unwrap();
    let occluders = Occluders::new(scene, &settings);
    bake_vertices(scene, &settings, &occluders, &[0], &|_, _| true).unwrap()[0]
}

/// A floor fan around the probe vertex 0 at the origin.
fn floor_fan() -> Scene {
    let mut s = Scene::default();
    let r = 4.0;
    let floor = vec![
        Vec3::ZERO,
        Vec3::new(r, 0.0, 0.0),
        Vec3::new(0.0, 0.0, -r),
        Vec3::new(-r, 0.0, 0.0),
        Vec3::new(0.0, 0.0, r),
    ];
    s.push_instance((0, 0, 0), floor, None, None, vec![[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 1]], [1.0; 4]);
    s
}

/// Adds the horizontal rectangle `[x0, x1] × [z0, z1]` at height `h`, facing down.
fn ceiling(s: &mut Scene, (x0, x1, z0, z1): (f32, f32, f32, f32), h: f32) {
    let k = s.instances.len();
    let quad = vec![Vec3::new(x0, h, z0), Vec3::new(x1, h, z0), Vec3::new(x1, h, z1), Vec3::new(x0, h, z1)];
    s.push_instance((k, k, 0), quad, None, None, vec![[0, 2, 1], [0, 3, 2]], [1.0; 4]);
}

/// The floor fan under the square `[−a, a]²` at height `h`.
fn hovering_square(a: f32, h: f32) -> Scene {
    let mut s = floor_fan();
    ceiling(&mut s, (-a, a, -a, a), h);
    s
}

/// `(n+1)/(2π) ∫ max(R·ω, 0)^n dω` over the directions of the hemisphere about +Y that `free`
/// accepts, on a 600 × 600 equal-area grid (`ambient_core::reference::lobe_fraction_where`, whose
/// hemisphere is about +Z: y and z swap on the way in and out, which keeps every dot product).
fn truth(r: DVec3, n: i32, free: &dyn Fn(DVec3) -> bool) -> f64 {
    let swap = |v: DVec3| DVec3::new(v.x, v.z, v.y);
    lobe_fraction_where(swap(r), f64::from(n), (600, 600), |w| free(swap(w)))
}

/// RMS error in `g` at n = 8 over mirrored views in the x-y plane (0° to 80° from N) of the
/// baked two-cap model and of the single cone, against [`truth`].
fn errors(v: &BakedVertex, free: &dyn Fn(DVec3) -> bool) -> (f64, f64) {
    let truths: Vec<f64> = (0..9).map(|k| truth(view(k), 8, free)).collect();
    errors_against(v, 8, &truths)
}

/// The `k`-th mirrored view of [`errors`]: `10k°` from N in the x-y plane.
fn view(k: u32) -> DVec3 {
    let theta = f64::from(k) * 10f64.to_radians();
    DVec3::new(theta.sin(), theta.cos(), 0.0)
}

/// The RMS errors of [`errors`] at exponent `n` against the exact values `truths` at its views.
fn errors_against(v: &BakedVertex, n: i32, truths: &[f64]) -> (f64, f64) {
    let cap = |k: usize, r: DVec3| {
        let a = Vec3::new(v.caps[k][0], v.caps[k][1], v.caps[k][2]).as_dvec3();
        (r.dot(a).clamp(-1.0, 1.0).acos(), f64::from(v.caps[k][3]).clamp(0.0, 1.0).acos())
    };
    let b = Vec3::from(v.bent).as_dvec3();
    let alpha_u = f64::from(v.cos_alpha).acos();
    let (mut e_caps, mut e_cone) = (0.0, 0.0);
    for (k, &t) in (0..).zip(truths) {
        let r = view(k);
        let theta = r.y.acos();
        let model = caps_g(f64::from(v.mix), theta, cap(0, r), cap(1, r), f64::from(n));
        let cone = cone_g(r.dot(b).clamp(-1.0, 1.0).acos(), alpha_u, f64::from(n))
            .min(ambient_core::eta::g(theta, f64::from(n)));
        e_caps += (model - t).powi(2);
        e_cone += (cone - t).powi(2);
    }
    let k = truths.len() as f64;
    ((e_caps / k).sqrt(), (e_cone / k).sqrt())
}

#[test]
fn under_a_hovering_square_the_fit_takes_the_occluder_cap() {
    let (a, h) = (0.6f32, 0.5f32);
    let v = bake_first(&hovering_square(a, h));
    // By symmetry the occluder axis O is the normal; the estimate's spread with 4096 rays is well
    // under a degree.
    let o = Vec3::new(v.caps[1][0], v.caps[1][1], v.caps[1][2]);
    let off_axis = o.dot(Vec3::Y).clamp(-1.0, 1.0).acos().to_degrees();
    assert!(v.mix < 0.3, "mix {} under a hovering square (the occluder family, mostly the occluder)", v.mix);
    assert!(off_axis < 2.0, "occluder axis {off_axis:.2}° off the normal");
    // Exact V_u of the square: 4 × the corner rectangle's solid angle, / 2π.
    let corner = ((0.6 * 0.6) / (0.5 * (0.25f64 + 0.36 + 0.36).sqrt())).atan();
    let v_u = 1.0 - 4.0 * corner / (2.0 * PI);
    assert!((f64::from(v.v_u) - v_u).abs() < 0.03, "V_u {} vs exact {v_u}", v.v_u);
    assert!((f64::from(v.caps[1][3]) - f64::from(v.v_u)).abs() < 1e-6, "cos α_o = V_u");
    let (a, h) = (f64::from(a), f64::from(h));
    let (e_caps, e_cone) = errors(&v, &|w| {
        let t = h / w.y;
        (w.x * t).abs() > a || (w.z * t).abs() > a
    });
    eprintln!("hovering square: mix {}, RMS error in g: caps {e_caps:.4}, cone {e_cone:.4}", v.mix);
    assert!(e_caps < 0.2 * e_cone, "caps {e_caps} vs cone {e_cone}");
}

/// A floor fan around vertex 0 under a ceiling at height `h` (extent ±40: the sky past its edge is
/// under a degree high) with two square holes of half-size `r` centred at `x = ±d`.
fn skylights(h: f32, d: f32, r: f32) -> Scene {
    let mut s = floor_fan();
    let e = 40.0;
    for rect in [(-e, e, -e, -r), (-e, e, r, e), (-e, -d - r, -r, r), (-d + r, d - r, -r, r), (d + r, e, -r, r)] {
        ceiling(&mut s, rect, h);
    }
    s
}

#[test]
fn under_two_skylights_the_fit_takes_two_unblocked_caps() {
    let (h, d, r) = (0.5f32, 0.45f32, 0.15f32);
    let v = bake_first(&skylights(h, d, r));
    let (h, d, r) = (f64::from(h), f64::from(d), f64::from(r));
    let (e_caps, e_cone) = errors(&v, &|w| {
        let t = h / w.y;
        let (x, z) = (w.x * t, w.z * t);
        x.abs() > 40.0 || z.abs() > 40.0 || (z.abs() < r && ((x - d).abs() < r || (x + d).abs() < r))
    });
    eprintln!("two skylights: V_u {}, mix {}, RMS error in g: caps {e_caps:.4}, cone {e_cone:.4}", v.v_u, v.mix);
    assert!(v.mix > 1.5, "mix {} under two skylights (the two-cap family)", v.mix);
    // The two axes point at the two skylights, at x = −d and x = +d.
    assert!(v.caps[0][0] * v.caps[1][0] < 0.0, "caps {:?}", v.caps);
    assert!(e_caps < 0.5 * e_cone, "caps {e_caps} vs cone {e_cone}");
}

#[test]
fn at_the_bottom_of_a_well_the_fit_keeps_the_unblocked_cap() {
    let mut scene = Scene::default();
    shapes::well(0.5, 1.0, 4.0, 128, 24).add_to(&mut scene, (0, 0, 0));
    let v = bake_first(&scene);
    eprintln!("well bottom: V_u {}, mix {}", v.v_u, v.mix);
    assert!((0.9..=1.1).contains(&v.mix), "mix {} where the sky is one cap (the cone)", v.mix);
}

/// A patch of 9 × 9 vertices 2 cm across under the hovering square of the first test (its views of
/// the square differ by about a degree, far less than the rays' noise): baked at the default 256
/// rays, each vertex's own fit (`bake_vertices`) is noisy; the whole bake pools it with its like
/// neighbours' (`ambient_bake::specular_pool::pool`). Against the exact lobe integrals at n = 8 and
/// 32, on the mean square over the patch, the error of the pooled fit less that of the fit at 4096
/// rays (the model's own error, which no pooling removes) must be under half the own fits' less it.
#[test]
fn pooling_like_neighbours_takes_the_fit_closer_to_the_exact_lobe() {
    let (a, h) = (0.6f32, 0.5f32);
    let mut scene = Scene::default();
    shapes::plane(Vec3::ZERO, 0.02, 8).add_to(&mut scene, (0, 0, 0));
    ceiling(&mut scene, (-a, a, -a, a), h);
    let bake = |rays| {
        let settings = BakeSettings { rays, ..Default::default() }.validate().unwrap();
        ambient_bake::bake(&scene, &settings, &|_, _| true).unwrap().vertices[..81].to_vec()
    };
    let settings = BakeSettings::default().validate().unwrap();
    let patch: Vec<u32> = (0..81).collect();
    let own = bake_vertices(&scene, &settings, &Occluders::new(&scene, &settings), &patch, &|_, _| true).unwrap();
    let (pooled, converged) = (bake(settings.rays), bake(4096));
    let (a, h) = (f64::from(a), f64::from(h));
    let free = |w: DVec3| {
        let t = h / w.y;
        (w.x * t).abs() > a || (w.z * t).abs() > a
    };
    for n in [8, 32] {
        let truths: Vec<f64> = (0..9).map(|k| truth(view(k), n, &free)).collect();
        let mse = |vs: &[BakedVertex]| vs.iter().map(|v| errors_against(v, n, &truths).0.powi(2)).sum::<f64>() / 81.0;
        let (e_own, e_pooled, e_model) = (mse(&own), mse(&pooled), mse(&converged));
        eprintln!("n = {n}: mean square error in g: own fits {e_own:.5}, pooled {e_pooled:.5}, 4096 rays {e_model:.5}");
        assert!(
            e_pooled - e_model < 0.5 * (e_own - e_model),
            "n = {n}: pooled {e_pooled}, own {e_own}, 4096 rays {e_model}"
        );
    }
}
