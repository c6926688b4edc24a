//! Alpha-tested occluders in the bake: a floor vertex under a square slab whose texture cuts away
//! half of it. `V_c` and `V_u` are checked against the closed forms for a rectangle above a point
//! (the form factor of a differential area to a parallel rectangle with one corner above it, and
//! the rectangle's solid angle), within the Monte Carlo error of the bake's rays.

#![allow(clippy::unwrap_used)]

use ambient_bake::{BakeSettings, bake};
use ambient_core::surface::{AlphaMode, Filter, IDENTITY_TRANSFORM, Image, Sampler, SurfaceMaterial, TextureRef, Wrap};
use ambient_scene::Scene;
use glam::Vec3;
use std::f64::consts::PI;

/// Form factor from a point (normal towards the rectangle) to a parallel rectangle `a × b` at height
/// `h` with one corner straight above the point.
fn corner_form_factor(a: f64, b: f64, h: f64) -> f64 {
    let (x, y) = (a / h, b / h);
    let (sx, sy) = ((1.0 + x * x).sqrt(), (1.0 + y * y).sqrt());
    (x / sx * (y / sx).atan() + y / sy * (x / sy).atan()) / (2.0 * PI)
}

/// Solid angle of that rectangle.
fn corner_solid_angle(a: f64, b: f64, h: f64) -> f64 {
    (a * b / (h * (h * h + a * a + b * b).sqrt())).atan()
}

/// The scene: a floor fan around the probe vertex 0 at the origin, and the slab `[−a, a]²` at
/// height `h` whose 2×1 texture has alpha `left` for x < 0 and 255 for x > 0.
fn scene(a: f32, h: f32, left: u8, mode: AlphaMode) -> Scene {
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
    let slab = vec![Vec3::new(-a, h, -a), Vec3::new(a, h, -a), Vec3::new(a, h, a), Vec3::new(-a, h, a)];
    let uvs = vec![[0.0, 0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0], [1.0, 1.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]];
    s.push_instance_uv((1, 1, 0), slab, None, None, Some(uvs), vec![[0, 2, 1], [0, 3, 2]], [1.0; 4]);
    let sampler = Sampler {
        wrap_s: Wrap::ClampToEdge,
        wrap_t: Wrap::ClampToEdge,
        mag: Filter::Nearest,
        min: Filter::Nearest,
        mipmap: None,
    };
    s.images.push(Image {
        name: "half".into(),
        width: 2,
        height: 1,
        rgba: vec![255, 255, 255, left, 255, 255, 255, 255],
    });
    s.materials.push(SurfaceMaterial {
        texture: Some(TextureRef { image: 0, sampler, tex_coord: 0, transform: IDENTITY_TRANSFORM }),
        alpha_mode: mode,
        ..Default::default()
    });
    s.instances[1].material = Some(0);
    s.validate().unwrap();
    s
}

#[test]
fn cut_away_texels_do_not_occlude() {
    let (a, h) = (1.0f32, 0.8f32);
    let (a64, h64) = (f64::from(a), f64::from(h));
    let f = corner_form_factor(a64, a64, h64);
    let o = corner_solid_angle(a64, a64, h64);
    let settings = BakeSettings { rays: 65536, ..Default::default() }.validate().unwrap();
    // (texture alpha left of x = 0, alpha mode, corner rectangles that remain)
    for (left, mode, corners) in [
        (0u8, AlphaMode::Mask, 2.0),
        (255, AlphaMode::Mask, 4.0),
        (0, AlphaMode::Opaque, 4.0),
        (0, AlphaMode::Blend, 4.0),
    ] {
        let s = scene(a, h, left, mode);
        let baked = bake(&s, &settings, &|_, _| true).unwrap();
        let v = baked.vertices[0];
        let (want_c, want_u) = (1.0 - corners * f, 1.0 - corners * o / (2.0 * PI));
        // Half the rays estimate each of V_c and V_u: σ ≤ √(¼ / 32768) ≈ 0.0028; 0.01 is 3.6σ.
        assert!((f64::from(v.v_c) - want_c).abs() < 0.01, "{mode:?} alpha {left}: V_c {} vs {want_c}", v.v_c);
        assert!((f64::from(v.v_u) - want_u).abs() < 0.01, "{mode:?} alpha {left}: V_u {} vs {want_u}", v.v_u);
    }
}
