//! The three queries against brute force and against each other.

use glam::Vec4;
use obvhs::triangle::Triangle;

use super::lanes::{Lanes, Portable, Wide};
use super::rays::{Grouped, safe_inverse4};
use super::*;

/// Brute force: any front-face hit in [−FP_BAND, tmax], any back-face hit in [near, tmax].
fn brute(tr: &Tracer, o: Vec3A, d: Vec3A, tmax: f32, near: f32) -> bool {
    let ray = Ray::new(o, d, -FP_BAND, tmax);
    tr.triangles.iter().chain(tr.far.iter().map(|f| &f.1)).any(|t| {
        let hit = t.intersect(&ray);
        let front = (t.v1 - t.v0).cross(t.v2 - t.v0).dot(d) < 0.0;
        hit < f32::INFINITY && (hit >= near.max(0.0) || front)
    })
}

fn random_soup(n: usize, rng: &mut fastrand::Rng) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let mut p = Vec::new();
    let mut t = Vec::new();
    for i in 0..n as u32 {
        let c = Vec3::new(rng.f32(), rng.f32(), rng.f32()) * 10.0;
        for _ in 0..3 {
            p.push(c + Vec3::new(rng.f32() - 0.5, rng.f32() - 0.5, rng.f32() - 0.5) * 1.5);
        }
        t.push([3 * i, 3 * i + 1, 3 * i + 2]);
    }
    (p, t)
}

#[test]
fn queries_agree_with_brute_force_on_random_rays() {
    let mut rng = fastrand::Rng::with_seed(7);
    let (p, t) = random_soup(2000, &mut rng);
    for quality in [BuildQuality::Medium, BuildQuality::High] {
        let tr = Tracer::new(&p, &t, quality);
        let mut hits = 0u32;
        for _ in 0..20_000 {
            // Half the origins lie on a triangle, where the near-hit rule decides (only the padded
            // BVH promises exact answers there; the plain one can lose hits closer than 1e-4).
            let on_surface = quality == BuildQuality::High && rng.bool();
            let o = if !on_surface {
                tr.to_local(Vec3::new(rng.f32(), rng.f32(), rng.f32()) * 12.0 - 1.0)
            } else {
                let tri = &tr.triangles[rng.usize(..tr.triangles.len())];
                let (a, b) = (rng.f32(), rng.f32());
                let (a, b) = if a + b > 1.0 { (1.0 - a, 1.0 - b) } else { (a, b) };
                tri.v0 + a * (tri.v1 - tri.v0) + b * (tri.v2 - tri.v0)
            };
            let d = Vec3A::new(rng.f32() - 0.5, rng.f32() - 0.5, rng.f32() - 0.5).normalize();
            let tmax = match rng.u32(0..4) {
                0 | 1 => f32::INFINITY,
                2 => 1e-3 + rng.f32() * 0.3,
                _ if on_surface => rng.f32() * 1e-3,
                _ => 1e-3 + rng.f32() * 0.01,
            };
            let b = brute(&tr, o, d, tmax, 0.0);
            if !on_surface {
                assert_eq!(tr.occluded_plain(o, d, tmax), b, "plain query, {quality:?}, o {o} d {d} tmax {tmax}");
            }
            assert_eq!(tr.occluded(o, d, tmax, 0.0), b, "bake query, {quality:?}, o {o} d {d}");
            let near = rng.f32() * 0.05;
            let b_near = brute(&tr, o, d, tmax, near);
            assert_eq!(tr.occluded(o, d, tmax, near), b_near, "bake query, near {near}, o {o} d {d}");
            if quality == BuildQuality::High {
                assert_eq!(tr.occluded_wide(o, d, tmax, near), b_near, "wide query, near {near}, o {o} d {d}");
            }
            hits += b as u32;
        }
        // Bundles of rays sharing an origin (on and off surfaces) agree with the single-ray query on
        // the bake's BVH (on the plain one, hits that graze a tight box can go either way).
        for k in 0..if quality == BuildQuality::High { 300 } else { 0 } {
            let o = if k % 2 == 0 {
                tr.to_local(Vec3::new(rng.f32(), rng.f32(), rng.f32()) * 12.0 - 1.0)
            } else {
                let tri = &tr.triangles[rng.usize(..tr.triangles.len())];
                let (a, b) = (rng.f32() * 0.5, rng.f32() * 0.5);
                tri.v0 + a * (tri.v1 - tri.v0) + b * (tri.v2 - tri.v0)
            };
            let tmax = if rng.bool() { f32::INFINITY } else { rng.f32() * 0.2 };
            let near = if rng.bool() { 0.0 } else { rng.f32() * 0.02 };
            // Every third bundle is a hemisphere around a random normal (tangent-plane culling on).
            let normal =
                (k % 3 == 0).then(|| Vec3A::new(rng.f32() - 0.5, rng.f32() - 0.5, rng.f32() - 0.5).normalize());
            let mut bundle = normal.map_or(Bundle::new(o), |n| Bundle::hemisphere(o, n));
            let count = rng.usize(1..=BUNDLE);
            let dirs: Vec<Vec3A> = (0..count)
                .map(|_| {
                    let d = Vec3A::new(rng.f32() - 0.5, rng.f32() - 0.5, rng.f32() - 0.5).normalize();
                    match normal {
                        Some(n) if d.dot(n) < 0.0 => -d,
                        _ => d,
                    }
                })
                .collect();
            for d in &dirs {
                assert!(bundle.push(*d));
            }
            let got = tr.occluded_bundle(&bundle, tmax, near);
            for (i, d) in dirs.iter().enumerate() {
                let want = tr.occluded(o, *d, tmax, near);
                assert_eq!(got >> i & 1 == 1, want, "bundle ray {i} of {count}, {quality:?}, o {o} d {d}");
            }
            assert_eq!(got.checked_shr(count as u32).unwrap_or(0), 0, "bits past the bundle");
        }
        // Both outcomes must be well represented for the comparison to mean anything.
        assert!((4000..16000).contains(&hits), "{hits} hits of 20000");
    }
}

#[test]
fn safe_inverse4_is_obvhs_safe_inverse_bit_for_bit() {
    let mut rng = fastrand::Rng::with_seed(3);
    let special = [0.0, -0.0, f32::EPSILON, -f32::EPSILON, f32::EPSILON * 1.0000001, 1e-30, -1e-30, 1.0, -1.0];
    let mut xs: Vec<f32> = special.to_vec();
    xs.extend((0..100_000).map(|k| (rng.f32() * 2.0 - 1.0) * [1.0, 1e-3, 1e-6, 1e-8][k % 4]));
    for x4 in xs.chunks_exact(4) {
        let got = safe_inverse4(Vec4::from_slice(x4)).to_array();
        for (x, g) in x4.iter().zip(got) {
            assert_eq!(g.to_bits(), obvhs::ray::safe_inverse(*x).to_bits(), "x = {x:e}");
        }
    }
}

/// Bundles as the bake casts them (origins lifted off a closed mesh's vertices, cosine-distributed
/// lattice directions around the normal, where the cone and inside-box shortcuts apply most), and
/// full-sphere bundles from the same origins: every bit equals the single-ray query's answer.
#[test]
fn bundles_agree_with_single_rays_on_a_mesh() {
    use crate::sampling::{basis, cosine_dir, lattice};
    let mesh = ambient_scene::shapes::torus_knot(2, 3, 1.0, 0.12, 200, 16);
    let tr = Tracer::new(&mesh.positions, &mesh.triangles, BuildQuality::High);
    let mut rng = fastrand::Rng::with_seed(11);
    let (mut rays, mut blocked) = (0u32, 0u32);
    for k in 0..600 {
        let i = rng.usize(..mesh.positions.len());
        let n = mesh.normals[i];
        // Offsets as the bake uses them (never 0: an origin on the vertex itself meets the
        // neighbouring triangles at t = 0, where the two triangle tests' roundings may differ).
        let offset = [1e-4, 1e-3, 3e-5][k % 3];
        let o = tr.to_local(mesh.positions[i]) + Vec3A::from(n) * offset;
        let (t, b) = basis(n);
        let count = if k % 4 == 0 { rng.usize(1..=BUNDLE) } else { BUNDLE };
        let s = (rng.f64(), rng.f64());
        let sphere = k % 5 == 4;
        let dirs: Vec<Vec3A> = (0..count as u32)
            .map(|j| {
                let l = cosine_dir(lattice(j, count as u32, s)).as_vec3();
                let z = if sphere && j % 2 == 1 { -l.z } else { l.z };
                Vec3A::from((t * l.x + b * l.y + n * z).normalize())
            })
            .collect();
        let mut bundle = if sphere { Bundle::new(o) } else { Bundle::hemisphere(o, Vec3A::from(n)) };
        for d in &dirs {
            assert!(bundle.push(*d));
        }
        let near = 2.0 * offset;
        let got = tr.occluded_bundle(&bundle, f32::INFINITY, near);
        // Every form of the lane tests (the wide ones compiled portably here, so they are checked
        // on any processor), each on the rays regrouped and in their order, answers as the build
        // the processor chose (`got`), which answers as the single-ray query below.
        fn check<L: Lanes>(tr: &Tracer, simd: L, b: &Bundle, near: f32, got: Mask, what: &str) {
            assert_eq!(tr.occluded_bundle_with(simd, b, f32::INFINITY, near), got, "{what}");
            let (grouped, in_order) = (Grouped::new(b), Grouped::in_order(b));
            let regrouped = tr.occluded_grouped(simd, &grouped, f32::INFINITY, near);
            let back = (0..b.len()).fold(0 as Mask, |m, j| m | (regrouped >> j & 1) << grouped.perm[j]);
            assert_eq!(back, got, "{what}, regrouped");
            assert_eq!(tr.occluded_grouped(simd, &in_order, f32::INFINITY, near), got, "{what}, in order");
        }
        check(&tr, Portable, &bundle, near, got, &format!("bundle {k}: portable"));
        check(&tr, Wide, &bundle, near, got, &format!("bundle {k}: wide"));
        #[cfg(target_arch = "x86_64")]
        if let Some(avx2) = super::avx2::Avx2::detect() {
            check(&tr, avx2, &bundle, near, got, &format!("bundle {k}: AVX2"));
        }
        for (j, d) in dirs.iter().enumerate() {
            let want = tr.occluded(o, *d, f32::INFINITY, near);
            assert_eq!(got >> j & 1 == 1, want, "bundle {k} ray {j} of {count}, o {o} d {d}");
            blocked += want as u32;
        }
        rays += count as u32;
    }
    // The knot blocks a fifth of the hemisphere rays and the full-sphere ones into the surface.
    assert!(blocked > rays / 10 && blocked < rays * 6 / 10, "{blocked} of {rays} blocked");
}

/// Stray vertices far outside the scene: the triangles that touch them are kept out of the BVH,
/// and every query still answers as brute force does. The slivers from real vertices out to the
/// strays cross the scene, so they block rays there and the test cannot pass by ignoring them.
#[test]
fn far_triangles_are_found_and_still_block() {
    let mut rng = fastrand::Rng::with_seed(11);
    let (mut p, t) = random_soup(2000, &mut rng);
    for k in 0..6 {
        let dir = Vec3::new(rng.f32() - 0.5, rng.f32() - 0.5, rng.f32() - 0.5).normalize();
        p[3 * (k * 300) + 2] = Vec3::splat(5.0) + dir * 1e9;
    }
    let tr = Tracer::new(&p, &t, BuildQuality::High);
    assert_eq!(tr.far_count(), 6);
    assert_eq!(tr.triangle_count(), 2000);
    // The frame is the scene's, not the strays': a unit of the frame is about the soup's diagonal.
    assert!((tr.scale() * 17.0 - 1.0).abs() < 0.3, "scale {}", tr.scale());
    let (mut far_hits, mut disagree) = (0, 0);
    for k in 0..20_000 {
        let o = tr.to_local(Vec3::new(rng.f32(), rng.f32(), rng.f32()) * 12.0 - 1.0);
        let d = Vec3A::new(rng.f32() - 0.5, rng.f32() - 0.5, rng.f32() - 0.5).normalize();
        let want = brute(&tr, o, d, f32::INFINITY, 0.0);
        let only_far = tr.far.iter().any(|f| f.1.intersect(&Ray::new(o, d, 0.0, f32::INFINITY)) < f32::INFINITY);
        far_hits += u32::from(only_far);
        disagree += u32::from(tr.occluded(o, d, f32::INFINITY, 0.0) != want);
        assert_eq!(tr.occluded(o, d, f32::INFINITY, 0.0), tr.occluded_wide(o, d, f32::INFINITY, 0.0), "ray {k}");
        assert_eq!(tr.occluded(o, d, f32::INFINITY, 0.0), tr.occluded_plain(o, d, f32::INFINITY), "ray {k}");
    }
    assert!(far_hits > 100, "only {far_hits} rays meet a far triangle");
    // The brute force uses obvhs's plain triangle test, the queries the precomputed one; they could
    // round apart on a grazing edge, but on these fixed rays none does (IEEE arithmetic, no FMA
    // contraction: the same on every processor).
    assert_eq!(disagree, 0, "rays that disagree with brute force ({far_hits} meet a far triangle)");
    for _ in 0..200 {
        let o = tr.to_local(Vec3::new(rng.f32(), rng.f32(), rng.f32()) * 12.0 - 1.0);
        let mut bundle = Bundle::new(o);
        let dirs: Vec<Vec3A> =
            (0..BUNDLE).map(|_| Vec3A::new(rng.f32() - 0.5, rng.f32() - 0.5, rng.f32() - 0.5).normalize()).collect();
        for d in &dirs {
            bundle.push(*d);
        }
        let got = tr.occluded_bundle(&bundle, f32::INFINITY, 0.0);
        for (i, d) in dirs.iter().enumerate() {
            assert_eq!(got >> i & 1 == 1, tr.occluded(o, *d, f32::INFINITY, 0.0), "bundle ray {i}");
        }
    }
    // The closest hit sees far triangles too, and names them in the caller's order.
    let o = Vec3::splat(5.0);
    let mut named_far = 0;
    for _ in 0..2000 {
        let d = Vec3::new(rng.f32() - 0.5, rng.f32() - 0.5, rng.f32() - 0.5).normalize();
        if let Some((i, _)) = tr.closest_hit(o + d * 30.0, -d) {
            assert!((i as usize) < t.len());
            named_far += u32::from(tr.far.iter().any(|f| f.0 == i));
        }
    }
    assert!(named_far > 0, "no closest hit on a far triangle");
}

/// `Bundle::fill` is `reset` and a `push` of each direction mapped out of its frame: the same
/// directions to rounding (the four-lane normalisation may round differently from glam's), the
/// same length, the same hemisphere (kept for directions above the plane, dropped when one is
/// below it), and so the same answers from the walk.
#[test]
fn filled_bundles_are_pushed_bundles() {
    use crate::sampling::{basis, cosine_dir, lattice};
    let mut rng = fastrand::Rng::with_seed(5);
    let mesh = ambient_scene::shapes::torus_knot(2, 3, 1.0, 0.12, 200, 16);
    let tr = Tracer::new(&mesh.positions, &mesh.triangles, BuildQuality::High);
    for k in 0..300 {
        let i = rng.usize(..mesh.positions.len());
        let n = mesh.normals[i];
        let (t, b) = basis(n);
        let o = tr.to_local(mesh.positions[i]) + Vec3A::from(n) * 1e-4;
        let count = if k % 3 == 0 { rng.usize(1..=BUNDLE) } else { BUNDLE };
        let below = k % 7 == 3;
        let local: Vec<[f32; 3]> = (0..count as u32)
            .map(|j| {
                let l = cosine_dir(lattice(j, count as u32, (rng.f64(), rng.f64()))).as_vec3();
                // One direction below the tangent plane turns the hemisphere off.
                let z = if below && j == 0 { -l.z - 0.1 } else { l.z };
                [l.x, l.y, z]
            })
            .collect();
        let mut filled = Bundle::new(Vec3A::ZERO);
        filled.fill(o, [Vec3A::from(t), Vec3A::from(b), Vec3A::from(n)], &local);
        let mut pushed = Bundle::hemisphere(o, Vec3A::from(n));
        for l in &local {
            assert!(pushed.push(Vec3A::from((t * l[0] + b * l[1] + n * l[2]).normalize())));
        }
        assert_eq!(filled.len(), pushed.len());
        assert_eq!(filled.normal.is_some(), !below, "bundle {k}: hemisphere");
        assert_eq!(filled.normal.is_some(), pushed.normal.is_some(), "bundle {k}: hemisphere");
        for j in 0..count {
            let (f, p) = (filled.direction(j), pushed.direction(j));
            assert!((f - p).length() < 1e-6 && (f.length() - 1.0).abs() < 1e-6, "bundle {k} ray {j}: {f} against {p}");
        }
        // Each filled direction's answer is the single-ray query's on that direction.
        let got = tr.occluded_bundle(&filled, f32::INFINITY, 2e-4);
        for j in 0..count {
            assert_eq!(
                got >> j & 1 == 1,
                tr.occluded(o, filled.direction(j), f32::INFINITY, 2e-4),
                "bundle {k} ray {j}"
            );
        }
    }
}

/// The lane tests' forms ([`Lanes`]: portable, wide, and AVX2 where the processor has it) give the
/// same bits. Triangles about the origin, with rays that pass exactly at a vertex or along an edge
/// (the directions of a vertex or of a point on an edge, where the side tests meet zero), seen from
/// both faces and from behind; boxes that hold the origin, touch it or lie off it, some flat; node
/// tests from origins inside and outside the children; every kind of subset of a bundle's rays.
#[test]
fn the_lane_tests_agree_in_every_form() {
    use super::build::WideNode;
    use obvhs::rt_triangle::RtTriangle;
    let mut rng = fastrand::Rng::with_seed(23);
    let r3 = |rng: &mut fastrand::Rng| Vec3A::new(rng.f32() - 0.5, rng.f32() - 0.5, rng.f32() - 0.5);
    #[cfg(target_arch = "x86_64")]
    let avx2 = super::avx2::Avx2::detect();
    let (mut tri_hits, mut box_hits, mut node_hits, mut cases) = (0u32, 0u32, 0u32, 0u32);
    for k in 0..2000 {
        let (v0, v1, v2) = (r3(&mut rng) * 2.0, r3(&mut rng) * 2.0, r3(&mut rng) * 2.0);
        let tri = RtTriangle::from(&Triangle { v0, v1, v2 });
        let mut bundle = Bundle::new(Vec3A::ZERO);
        let n = if k % 3 == 0 { 1 + k % BUNDLE } else { BUNDLE };
        for j in 0..n {
            let d = match j % 8 {
                0 => v0,
                1 => (v1 + v2) * 0.5,
                2 => v1 * 0.3 + v2 * 0.7,
                3 => -v2,
                4 => Vec3A::new(r3(&mut rng).x, 0.0, 0.0),
                _ => r3(&mut rng),
            };
            assert!(bundle.push(d.normalize_or(Vec3A::Z)));
        }
        let g = Grouped::new(&bundle);
        let mask = if k % 2 == 0 { first_rays(n) } else { first_rays(n) & (rng.u128(..) | 1) };
        let live = super::rays::quads_of(mask);
        let (a, b) = (r3(&mut rng) * 2.0, r3(&mut rng) * 2.0);
        let (mut lo, mut hi) = (a.min(b), a.max(b));
        match k % 4 {
            1 => lo = lo.min(Vec3A::ZERO),
            2 => hi.y = lo.y,
            _ => {}
        }
        for (tmax, near) in [(f32::INFINITY, 2e-4), (0.5, 0.0), (2.0, 0.1)] {
            let want = Portable.tri_hits(&tri, &g.rays, mask, tmax, near);
            assert_eq!(Wide.tri_hits(&tri, &g.rays, mask, tmax, near), want, "triangle {k}, tmax {tmax}");
            let boxes = Portable.box_hits(&g, lo, hi, tmax, mask, live);
            assert_eq!(Wide.box_hits(&g, lo, hi, tmax, mask, live), boxes, "box {k}, tmax {tmax}");
            #[cfg(target_arch = "x86_64")]
            if let Some(avx2) = avx2 {
                assert_eq!(avx2.tri_hits(&tri, &g.rays, mask, tmax, near), want, "triangle {k}, tmax {tmax}: AVX2");
                assert_eq!(avx2.box_hits(&g, lo, hi, tmax, mask, live), boxes, "box {k}, tmax {tmax}: AVX2");
            }
            tri_hits += want.count_ones();
            box_hits += boxes.count_ones();
            cases += mask.count_ones();
        }
        let mut node = WideNode { lo: [[0.0; 8]; 3], hi: [[0.0; 8]; 3], child: [0; 8], count: [0; 8], valid: 0xFF };
        for c in 0..8 {
            let (a, b) = (r3(&mut rng), r3(&mut rng));
            for axis in 0..3 {
                node.lo[axis][c] = a[axis].min(b[axis]);
                node.hi[axis][c] = a[axis].max(b[axis]);
            }
        }
        let origin = r3(&mut rng);
        for j in 0..8 {
            let dir = if j == 0 { Vec3A::X } else { r3(&mut rng).normalize_or(Vec3A::Y) };
            let inv = dir.map(obvhs::ray::safe_inverse);
            let tmax = [f32::INFINITY, 0.3][j % 2];
            let want = Portable.node_hits(&node, inv, origin * inv, tmax);
            assert_eq!(Wide.node_hits(&node, inv, origin * inv, tmax), want, "node {k} ray {j}");
            #[cfg(target_arch = "x86_64")]
            if let Some(avx2) = avx2 {
                assert_eq!(avx2.node_hits(&node, inv, origin * inv, tmax), want, "node {k} ray {j}: AVX2");
            }
            node_hits += want.count_ones();
        }
    }
    // Both outcomes are well represented.
    assert!(tri_hits > cases / 20 && tri_hits < cases / 2, "{tri_hits} triangle hits of {cases}");
    assert!(box_hits > cases / 20 && box_hits < cases * 9 / 10, "{box_hits} box hits of {cases}");
    assert!(node_hits > 2000 * 8 / 4 && node_hits < 2000 * 8 * 7, "{node_hits} node hits");
}

/// Repeats of a triangle (by index, and by copied corners as instancing makes them) and triangles
/// without area stay out of the BVH, and every query answers as brute force over *all* the
/// triangles given does (the flat ones included: the test shows they are never hit). A copy with
/// the other winding blocks other rays under the near-hit rule and stays in.
#[test]
fn repeated_and_flat_triangles_stay_out_and_the_answers_do_not_change() {
    let mut rng = fastrand::Rng::with_seed(13);
    let (mut p, mut t) = random_soup(300, &mut rng);
    let given = t.len();
    t.extend(std::iter::repeat_n(t[0], 10_000));
    for _ in 0..100 {
        let base = p.len() as u32;
        p.extend([p[3], p[4], p[5]]);
        t.push([base, base + 1, base + 2]);
    }
    t.push([t[2][0], t[2][2], t[2][1]]);
    for corners in [[Vec3::ZERO, Vec3::ZERO, Vec3::ONE], [Vec3::ZERO, Vec3::X, Vec3::X * 2.0]] {
        let base = p.len() as u32;
        p.extend(corners);
        t.push([base, base + 1, base + 2]);
    }
    let tr = Tracer::new(&p, &t, BuildQuality::High);
    assert_eq!(tr.triangle_count(), given + 1, "the repeats and the flat triangles are left out");
    let all: Vec<Triangle> = t
        .iter()
        .map(|x| Triangle {
            v0: tr.to_local(p[x[0] as usize]),
            v1: tr.to_local(p[x[1] as usize]),
            v2: tr.to_local(p[x[2] as usize]),
        })
        .collect();
    let brute_all = |o: Vec3A, d: Vec3A, near: f32| {
        let ray = Ray::new(o, d, -FP_BAND, f32::INFINITY);
        all.iter().any(|t| {
            let hit = t.intersect(&ray);
            let front = (t.v1 - t.v0).cross(t.v2 - t.v0).dot(d) < 0.0;
            hit < f32::INFINITY && (hit >= near.max(0.0) || front)
        })
    };
    let mut blocked = 0;
    for k in 0..20_000 {
        let o = tr.to_local(Vec3::new(rng.f32(), rng.f32(), rng.f32()) * 12.0 - 1.0);
        let d = Vec3A::new(rng.f32() - 0.5, rng.f32() - 0.5, rng.f32() - 0.5).normalize();
        let want = brute_all(o, d, 0.0);
        blocked += u32::from(want);
        assert_eq!(tr.occluded(o, d, f32::INFINITY, 0.0), want, "ray {k}");
        assert_eq!(tr.occluded_wide(o, d, f32::INFINITY, 0.0), want, "ray {k}");
    }
    assert!(blocked > 1000, "{blocked} of 20000 rays blocked");
    // A ray at triangle 0 from the side its normal faces meets its first copy, by its own index.
    let [a, b, c] = t[0].map(|i| p[i as usize]);
    let (centre, n) = ((a + b + c) / 3.0, (b - a).cross(c - a).normalize());
    let (id, _) = tr.closest_hit(centre + n * 1e-3, -n).unwrap();
    assert!(id == 0 || !(given..given + 10_000).contains(&(id as usize)), "hit copy {id}");
}
