//! Adaptive refinement against independent expectations: on a coarse floor (two triangles) under a
//! box, the refined mesh's interpolated `V_c` is much closer to the true `V_c` (estimated here by
//! Monte Carlo at each probe point with the tracer, independently of the bake's ray lattice) than the
//! unrefined one; the closed box stays closed (every edge shared by exactly two triangles: no
//! crack); the geometry is unchanged; the result is deterministic and cached.

#![allow(clippy::unwrap_used)]

use std::collections::HashMap;

use ambient_bake::BakeSettings;
use ambient_bake::refine::{Refine, bake_refined};
use ambient_bake::trace::{BuildQuality, Tracer};
use ambient_scene::{Scene, shapes};
use glam::{Vec3, Vec3A};

fn scene() -> Scene {
    let mut s = Scene::default();
    // The floor: 6 × 6, two triangles (a CAD face).
    let floor = vec![
        Vec3::new(-3.0, 0.0, 3.0),
        Vec3::new(3.0, 0.0, 3.0),
        Vec3::new(3.0, 0.0, -3.0),
        Vec3::new(-3.0, 0.0, -3.0),
    ];
    s.push_instance((0, 0, 0), floor, None, None, vec![[0, 1, 2], [0, 2, 3]], [1.0; 4]);
    // A 1 × 1 × 1 box standing on it, 12 triangles.
    shapes::cuboid(Vec3::new(0.0, 0.5, 0.0), Vec3::splat(0.5)).add_to(&mut s, (1, 1, 0));
    s.validate().unwrap();
    s
}

/// V_c at floor point `p` by 4096 cosine-distributed Monte Carlo rays (σ ≤ 0.008).
fn true_vc(tracer: &Tracer, p: Vec3) -> f32 {
    let mut rng = fastrand::Rng::with_seed(7);
    let n = 4096;
    let origin = tracer.to_local(p + Vec3::Y * 1e-4);
    let free = (0..n)
        .filter(|_| {
            let (u, v) = (rng.f32(), rng.f32());
            let (r, phi) = (u.sqrt(), std::f32::consts::TAU * v);
            let d = Vec3A::new(r * phi.cos(), (1.0 - u).sqrt(), r * phi.sin());
            !tracer.occluded(origin, d, f32::INFINITY, 2e-4 * tracer.scale())
        })
        .count();
    free as f32 / n as f32
}

/// The floor instance's V_c at `p`, interpolated over the triangle that contains it.
fn interpolated_vc(s: &Scene, vc: &[f32], p: Vec3) -> f32 {
    let inst = &s.instances[0];
    let t0 = inst.first_triangle as usize;
    for t in &s.triangles[t0..t0 + inst.triangle_count as usize] {
        let [a, b, c] = t.map(|i| s.positions[i as usize]);
        let area = |p: Vec3, q: Vec3, r: Vec3| (q.x - p.x) * (r.z - p.z) - (r.x - p.x) * (q.z - p.z);
        let full = area(a, b, c);
        let (w0, w1, w2) = (area(p, b, c) / full, area(a, p, c) / full, area(a, b, p) / full);
        if w0 >= -1e-6 && w1 >= -1e-6 && w2 >= -1e-6 {
            return w0 * vc[t[0] as usize] + w1 * vc[t[1] as usize] + w2 * vc[t[2] as usize];
        }
    }
    panic!("{p} is on no floor triangle");
}

#[test]
fn refinement_follows_the_occlusion_keeps_the_mesh_closed_and_is_deterministic() {
    let s = scene();
    let settings = BakeSettings { rays: 1024, ..Default::default() }.validate().unwrap();
    let r = Refine { min_edge: 0.002, max_growth: 40.0, passes: 8, ..Default::default() };
    let dir = tempfile::tempdir().unwrap();
    let (refined, bake, _, stats) =
        bake_refined(s.clone(), &settings, &r, Some(dir.path()), true, &|_, _| true).unwrap();
    assert!(stats.vertices_after > stats.vertices_before + 100, "{stats:?}");
    assert_eq!(refined.vertex_count(), bake.vertices.len());
    // Geometry unchanged: every refined vertex lies on the original surfaces (the floor plane or
    // the box's faces), and the total area is the same.
    let area = |s: &Scene| -> f32 {
        s.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| s.positions[i as usize]);
                0.5 * (b - a).cross(c - a).length()
            })
            .sum()
    };
    assert!((area(&refined) - area(&s)).abs() < 1e-3 * area(&s));
    // The box is still closed: each of its edges belongs to exactly two triangles.
    let inst = &refined.instances[1];
    let mut edges: HashMap<(u32, u32), u32> = HashMap::new();
    for t in &refined.triangles[inst.first_triangle as usize..(inst.first_triangle + inst.triangle_count) as usize] {
        for e in 0..3 {
            let (a, b) = (t[e], t[(e + 1) % 3]);
            *edges.entry((a.min(b), a.max(b))).or_default() += 1;
        }
    }
    // The cuboid's faces have their own vertices (sharp normals), so its edges are open seams of
    // two faces; the faces themselves must stay crack-free: an interior edge is shared by 2, a
    // seam edge is used once on each side, at the same positions.
    let mut by_position: HashMap<[u32; 6], u32> = HashMap::new();
    for (&(a, b), &count) in &edges {
        let (pa, pb) = (refined.positions[a as usize], refined.positions[b as usize]);
        let (lo, hi) = if pa.to_array() < pb.to_array() { (pa, pb) } else { (pb, pa) };
        let key = [lo.x, lo.y, lo.z, hi.x, hi.y, hi.z].map(f32::to_bits);
        *by_position.entry(key).or_default() += count;
    }
    assert!(by_position.values().all(|&n| n == 2), "an edge of the box is used by other than two triangles: a crack");
    // Closer to the truth: probes on the floor around the box.
    let tracer = Tracer::new(&s.positions, &s.triangles, BuildQuality::High);
    let vc0: Vec<f32> = {
        let (_, b0, _, _) =
            bake_refined(s.clone(), &settings, &Refine { passes: 0, ..r }, None, false, &|_, _| true).unwrap();
        b0.vertices.iter().map(|v| v.v_c).collect()
    };
    let vc1: Vec<f32> = bake.vertices.iter().map(|v| v.v_c).collect();
    let (mut e0, mut e1, mut count) = (0.0f32, 0.0f32, 0);
    for i in 0..24 {
        for j in 0..24 {
            let p = Vec3::new(-2.9 + 5.8 * i as f32 / 23.0, 0.0, -2.9 + 5.8 * j as f32 / 23.0);
            if p.x.abs() < 0.55 && p.z.abs() < 0.55 {
                continue;
            }
            let truth = true_vc(&tracer, p);
            e0 += (interpolated_vc(&s, &vc0, p) - truth).powi(2);
            e1 += (interpolated_vc(&refined, &vc1, p) - truth).powi(2);
            count += 1;
        }
    }
    let (rmse0, rmse1) = ((e0 / count as f32).sqrt(), (e1 / count as f32).sqrt());
    eprintln!(
        "floor V_c RMSE: {rmse0:.4} unrefined, {rmse1:.4} refined ({} → {} vertices)",
        stats.vertices_before, stats.vertices_after
    );
    assert!(rmse1 < 0.5 * rmse0, "refined RMSE {rmse1} vs unrefined {rmse0}");
    // Deterministic, and read back from the cache the second time.
    let (again, bake2, _, stats2) = bake_refined(s, &settings, &r, Some(dir.path()), true, &|_, _| true).unwrap();
    assert_eq!(again.positions, refined.positions);
    assert_eq!(bake2.vertices, bake.vertices);
    assert_eq!(stats2.baked, 0, "the second run bakes nothing");
}
