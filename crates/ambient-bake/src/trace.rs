//! Occlusion queries against one BVH over the whole scene.
//!
//! The geometry is moved into a normalised frame (centre at the origin, bounding diagonal 1) before the
//! BVH is built: obvhs's node test clamps entry distances at an absolute 1e-4, and floating-point error
//! scales with coordinate magnitude, so a normalised frame gives every scene the same precision.
//! Directions are unchanged by the similarity; distances scale by [`Tracer::scale`].

use std::time::{Duration, Instant};

// `traverse!` expands to code that names `UVec2`.
use glam::{UVec2, Vec3, Vec3A};
use obvhs::aabb::Aabb;
use obvhs::bvh2::reinsertion::ReinsertionOptimizer;
use obvhs::cwbvh::CwBvh;
use obvhs::cwbvh::builder::build_cwbvh_from_tris;
use obvhs::cwbvh::bvh2_to_cwbvh::bvh2_to_cwbvh;
use obvhs::ploc::PlocBuilder;
use obvhs::ray::Ray;
use obvhs::rt_triangle::RtTriangle;
use obvhs::splits::split_aabbs_preset;
use obvhs::triangle::Triangle;
use obvhs::{BvhBuildParams, traverse};

/// obvhs's node test clamps the entry distance to this absolute value (`cwbvh::node::EPSILON`).
const OBVHS_NODE_EPSILON: f32 = 1e-4;
/// Padding of every primitive box in the bake's BVH (tracer frame): twice the clamp, so a ray that
/// meets a triangle at `t < 1e-4` (a ray leaving the surface it starts on, at the foot of a wall) is
/// still inside that triangle's box at `t = 1e-4` and reaches the triangle test.
const BOX_PADDING: f32 = 2.0 * OBVHS_NODE_EPSILON;
/// Front-face hits count from `t = −FP_BAND` (tracer frame): an origin on a front-facing surface can
/// sit a rounding error behind it, and a ray from there into the surface is blocked by it.
pub const FP_BAND: f32 = 1e-5;

/// Which BVH build to use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BuildQuality {
    /// obvhs's `build_cwbvh_from_tris` with `medium_build`: what a plain obvhs user gets (the
    /// benchmark's baseline). Hits closer than 1e-4 (tracer frame) can be missed.
    Medium,
    /// The bake's BVH: `slow_build`'s spatial pre-splits and reinsertion, primitive boxes padded by
    /// [`BOX_PADDING`] so that no hit is lost to obvhs's entry clamp.
    High,
}

/// A BVH over world-space triangles with occlusion queries.
pub struct Tracer {
    bvh: CwBvh,
    /// Triangles in the normalised frame, for the plain (baseline) query through `primitive_indices`.
    triangles: Vec<Triangle>,
    /// The same triangles in BVH order, precomputed for intersection: the fast path reads them contiguously.
    ordered: Vec<RtTriangle>,
    center: Vec3,
    scale: f32,
    build_time: Duration,
}

impl Tracer {
    /// Builds the BVH over `triangles` (indices into `positions`).
    pub fn new(positions: &[Vec3], triangles: &[[u32; 3]], quality: BuildQuality) -> Self {
        let start = Instant::now();
        let (lo, hi) = positions
            .iter()
            .fold((Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)), |(lo, hi), &p| (lo.min(p), hi.max(p)));
        let center = if positions.is_empty() { Vec3::ZERO } else { 0.5 * (lo + hi) };
        let diag = (hi - lo).length();
        let scale = if diag.is_finite() && diag > 0.0 { 1.0 / diag } else { 1.0 };
        let local = |p: Vec3| Vec3A::from((p - center) * scale);
        let tris: Vec<Triangle> = triangles
            .iter()
            .map(|t| Triangle {
                v0: local(positions[t[0] as usize]),
                v1: local(positions[t[1] as usize]),
                v2: local(positions[t[2] as usize]),
            })
            .collect();
        let bvh = match quality {
            BuildQuality::Medium => {
                build_cwbvh_from_tris(&tris, BvhBuildParams::medium_build(), &mut Duration::default())
            }
            BuildQuality::High => build_padded(&tris, BvhBuildParams::slow_build(), BOX_PADDING),
        };
        let ordered = bvh.primitive_indices.iter().map(|&i| RtTriangle::from(&tris[i as usize])).collect();
        Tracer { bvh, triangles: tris, ordered, center, scale, build_time: start.elapsed() }
    }

    /// Time the build took (frame change, BVH, triangle reordering).
    pub fn build_time(&self) -> Duration {
        self.build_time
    }

    /// World distance × `scale` = distance in the tracer's frame.
    pub fn scale(&self) -> f32 {
        self.scale
    }

    /// A world-space point in the tracer's frame.
    pub fn to_local(&self, p: Vec3) -> Vec3A {
        Vec3A::from((p - self.center) * self.scale)
    }

    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    /// Baseline: obvhs's single-ray `ray_traverse_miss` with the plain triangle test through
    /// `primitive_indices`. `origin` is in the tracer's frame, `dir` a unit vector; hits count for
    /// `t` in `[0, tmax]` (tracer frame).
    pub fn occluded_plain(&self, origin: Vec3A, dir: Vec3A, tmax: f32) -> bool {
        let ray = Ray::new(origin, dir, 0.0, tmax);
        // `intersect` returns the distance of a hit in [tmin, tmax], else infinity.
        !self.bvh.ray_traverse_miss(ray, |r, id| self.triangles[self.bvh.primitive_indices[id] as usize].intersect(r))
    }

    /// The bake's query. A hit on the front of a triangle at `t ∈ [−FP_BAND, tmax]` blocks the ray; a
    /// hit on its back only at `t ∈ [near, tmax]`: a closer back-face hit is the ray leaving a surface it
    /// starts on (a vertex at the foot of a wall lies on the wall's plane, so every ray meets that plane
    /// at `t ≈ 0`; only the rays going into the wall's front are blocked by it). Away from surfaces
    /// the answer is [`Tracer::occluded_plain`]'s.
    ///
    /// `hint` is the BVH-order index of the triangle that blocked the previous ray of this origin
    /// (updated here): rays from one point are often blocked by the same nearby triangle, and testing
    /// it first ends the query without any traversal.
    ///
    /// Distances below 2·10⁻⁴ for `tmax` are traversed as 2·10⁻⁴ (obvhs's node clamp) and the hit
    /// distance checked against `tmax` exactly.
    pub fn occluded(&self, origin: Vec3A, dir: Vec3A, tmax: f32, near: f32, hint: &mut u32) -> bool {
        let mut ray = Ray::new(origin, dir, -FP_BAND, tmax.max(BOX_PADDING));
        if tmax < BOX_PADDING {
            return self.occluded_short(&mut ray, tmax, near);
        }
        if let Some(t) = self.ordered.get(*hint as usize)
            && blocks(t, &ray, near)
        {
            return true;
        }
        let mut state = self.bvh.new_traversal(ray.direction);
        let mut node;
        let mut blocked = false;
        'outer: {
            traverse!(self.bvh, node, state, node.intersect_ray(&ray, state.oct_inv4), {
                let id = state.primitive_id;
                if blocks(&self.ordered[id as usize], &ray, near) {
                    blocked = true;
                    *hint = id;
                    break 'outer;
                }
            });
        }
        blocked
    }
}

impl Tracer {
    /// [`Tracer::occluded`] for `tmax` below the node clamp: traverse to the clamp, test `t ≤ tmax`.
    fn occluded_short(&self, ray: &mut Ray, tmax: f32, near: f32) -> bool {
        let mut blocked = false;
        let mut state = self.bvh.new_traversal(ray.direction);
        let mut node;
        'outer: {
            traverse!(self.bvh, node, state, node.intersect_ray(ray, state.oct_inv4), {
                let tri = &self.ordered[state.primitive_id as usize];
                let t = tri.intersect(ray);
                if t <= tmax && (t >= near || tri.ng.dot(ray.direction) > 0.0) {
                    blocked = true;
                    break 'outer;
                }
            });
        }
        blocked
    }
}

/// obvhs's `build_cwbvh_from_tris`, with every primitive box (after the spatial pre-splits)
/// padded by `pad` on all sides.
fn build_padded(tris: &[Triangle], params: BvhBuildParams, pad: f32) -> CwBvh {
    let mut aabbs: Vec<Aabb> = tris.iter().map(Triangle::aabb).collect();
    let mut indices: Vec<u32> = (0..tris.len() as u32).collect();
    if params.pre_split && !tris.is_empty() {
        let largest = aabbs.iter().map(Aabb::half_area).fold(0.0f32, f32::max);
        let average = aabbs.iter().map(Aabb::half_area).sum::<f32>() / aabbs.len() as f32;
        split_aabbs_preset(&mut aabbs, &mut indices, tris, average, largest);
    }
    for a in &mut aabbs {
        *a = Aabb::new(a.min - pad, a.max + pad);
    }
    let mut bvh2 = PlocBuilder::with_capacity(aabbs.len()).build(
        params.ploc_search_distance,
        &aabbs,
        indices,
        params.sort_precision,
        params.search_depth_threshold,
    );
    bvh2.uses_spatial_splits = params.pre_split;
    ReinsertionOptimizer::default().run(&mut bvh2, params.reinsertion_batch_ratio, None);
    bvh2_to_cwbvh(&bvh2, params.max_prims_per_leaf.clamp(1, 3), true, false)
}

/// Whether `tri` blocks `ray` under the near-hit rule of [`Tracer::occluded`].
#[inline(always)]
fn blocks(tri: &RtTriangle, ray: &Ray, near: f32) -> bool {
    let t = tri.intersect(ray);
    // `ng` is −(counter-clockwise normal): `ng · d > 0` means the ray meets the front face.
    t < f32::INFINITY && (t >= near || tri.ng.dot(ray.direction) > 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Brute force: any front-face hit in [−FP_BAND, tmax], any back-face hit in [near, tmax].
    fn brute(tr: &Tracer, o: Vec3A, d: Vec3A, tmax: f32, near: f32) -> bool {
        let ray = Ray::new(o, d, -FP_BAND, tmax);
        tr.triangles.iter().any(|t| {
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
            let (mut hits, mut hint) = (0, 0u32);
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
                assert_eq!(tr.occluded(o, d, tmax, 0.0, &mut hint), b, "bake query, {quality:?}, o {o} d {d}");
                let near = rng.f32() * 0.05;
                let b_near = brute(&tr, o, d, tmax, near);
                assert_eq!(tr.occluded(o, d, tmax, near, &mut hint), b_near, "bake query, near {near}, o {o} d {d}");
                hits += b as u32;
            }
            // Both outcomes must be well represented for the comparison to mean anything.
            assert!((4000..16000).contains(&hits), "{hits} hits of 20000");
        }
    }
}
