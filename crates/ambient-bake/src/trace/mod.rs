//! Occlusion queries against one BVH over the whole scene.
//!
//! The geometry is moved into a normalised frame (centre at the origin, bounding diagonal 1) before the
//! BVH is built: obvhs's node test clamps entry distances at an absolute 1e-4, and floating-point error
//! scales with coordinate magnitude, so a normalised frame gives every scene the same precision.
//! Directions are unchanged by the similarity; distances scale by [`Tracer::scale`].
//!
//! Three queries give the same answers (tested against brute force on random rays, on and off
//! surfaces):
//! * [`Tracer::occluded_plain`]: obvhs's `ray_traverse_miss` on obvhs's medium build — the baseline a
//!   plain obvhs user gets (it can miss hits closer than 1e-4, which the bake must not);
//! * [`Tracer::occluded`]: obvhs's traversal on the bake's BVH (padded primitive boxes, the near-hit rule);
//! * [`Tracer::occluded_bundle`], the bake's: up to 128 rays that share an origin walk the BVH together
//!   (child boxes decoded to floats once, tested four rays at a time with glam's SSE `Vec4`). The rays
//!   are regrouped so that each quad of four points one way, and a box is slab-tested only against the
//!   quads whose bounding cones can reach it; a box the origin lies deep inside is met by every ray
//!   without a test; geometry behind the origin's tangent plane is skipped for the whole bundle; and
//!   subtrees that fewer than 24 rays reach are finished one ray at a time ([`Tracer::occluded_wide`]).
//!   Child boxes are shrunk to the boxes of their geometry (inside obvhs's quantised ones), and the
//!   bundle walk is also compiled for AVX-512 and for AVX2, with wide forms of its lane tests
//!   (`lanes`; AVX2's in intrinsics, `arch`) that test a box against all the bundle's rays without
//!   cones, chosen at run time; the AVX2 build leaves the rays in their order. Both walks prefetch
//!   the nodes they will visit and the triangles they will test.
//!
//! What the work costs was measured with cachegrind (instructions, simulated branch mispredictions,
//! misses of a 2 MiB L2; the portable build only, since valgrind hides AVX-512) on a sample of the
//! benchmark's knot, and in time by A/B runs paired in one process, because whole runs on the shared
//! 2-core machines vary by ±30%: `docs/performance.md` has the numbers.
//!
//! The module's rooms: `build` (the BVH and its decoded nodes), `single` (the single-ray walk),
//! `bundle` (the 128-ray walk), `lanes` (the walks' box and triangle tests, in the portable and wide
//! forms), `arch` (prefetching, the AVX2 form of the lane tests and the AVX-512/AVX2 dispatch — every
//! `unsafe` of the crate), and the tests.

use std::time::{Duration, Instant};

use glam::{Vec3, Vec3A};
use obvhs::aabb::Aabb;
use obvhs::cwbvh::CwBvh;
use obvhs::cwbvh::builder::build_cwbvh_from_tris;
use obvhs::ray::Ray;
use obvhs::rt_triangle::RtTriangle;
use obvhs::triangle::Triangle;
use obvhs::{BvhBuildParams, traverse};

mod arch;
mod build;
mod bundle;
mod lanes;
mod single;
#[cfg(test)]
mod tests;

use build::{WideNode, build_padded, depth_first, tighten};
pub use bundle::{BUNDLE, Bundle, Mask, first_rays};
use glam::UVec2;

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

/// Most triangles kept out of the BVH as far triangles ([`Tracer`]); a scene with more is built
/// into one BVH as it is.
const MAX_FAR: usize = 4096;

/// A BVH over world-space triangles with occlusion queries.
///
/// The normalised frame is that of the scene's robust extent ([`crate::robust::Extent`]), and the
/// triangles that touch a stray vertex far outside it (*far* triangles, at most [`MAX_FAR`]) are
/// kept out of the BVH and tested against every ray by brute force: one such vertex would
/// otherwise crush all real geometry into one cell of the BVH's spatial sort (a build hundreds of
/// times slower) and into a sliver of the f32 frame. An ordinary scene has none, and its frame is
/// its bounding box, as it always was.
pub struct Tracer {
    bvh: CwBvh,
    /// The BVH's triangles in the normalised frame, for the plain (baseline) query through `primitive_indices`.
    triangles: Vec<Triangle>,
    /// Index in the caller's order of each of `triangles` (`None`: the identity, no far triangles).
    core_ids: Option<Vec<u32>>,
    /// The far triangles: index in the caller's order, plain and precomputed forms.
    far: Vec<(u32, Triangle, RtTriangle)>,
    /// The same triangles in BVH order, precomputed for intersection: the fast path reads them contiguously.
    ordered: Vec<RtTriangle>,
    /// The BVH's nodes with their child boxes decoded to floats, for [`Tracer::occluded_wide`].
    wide: Vec<WideNode>,
    center: Vec3,
    scale: f32,
    build_time: Duration,
}

impl Tracer {
    /// Builds the BVH over `triangles` (indices into `positions`).
    pub fn new(positions: &[Vec3], triangles: &[[u32; 3]], quality: BuildQuality) -> Self {
        match quality {
            BuildQuality::Medium => Self::build(positions, triangles, None),
            BuildQuality::High => Self::build(positions, triangles, Some((BvhBuildParams::slow_build(), BOX_PADDING))),
        }
    }

    /// Builds with explicit obvhs parameters and box padding (`None`: obvhs's own medium build, unpadded).
    fn build(positions: &[Vec3], triangles: &[[u32; 3]], params: Option<(BvhBuildParams, f32)>) -> Self {
        let start = Instant::now();
        let extent = crate::robust::Extent::of(positions);
        let bounds = extent.as_ref().map(|e| e.core);
        let center = bounds.map_or(Vec3::ZERO, |b| b.center());
        let diag = bounds.map_or(0.0, |b| b.diagonal());
        let scale = if diag.is_finite() && diag > 0.0 { 1.0 / diag } else { 1.0 };
        let local = |p: Vec3| Vec3A::from((p - center) * scale);
        let tri = |t: &[u32; 3]| Triangle {
            v0: local(positions[t[0] as usize]),
            v1: local(positions[t[1] as usize]),
            v2: local(positions[t[2] as usize]),
        };
        let mut stray = vec![false; positions.len()];
        for &i in extent.as_ref().map_or(&[][..], |e| &e.outliers[..]) {
            stray[i as usize] = true;
        }
        let is_far = |t: &[u32; 3]| t.iter().any(|&i| stray[i as usize]);
        let far_count = triangles.iter().filter(|t| is_far(t)).count();
        let (tris, core_ids, far) = if far_count == 0 || far_count > MAX_FAR {
            (triangles.iter().map(tri).collect::<Vec<_>>(), None, Vec::new())
        } else {
            let mut core = Vec::with_capacity(triangles.len() - far_count);
            let mut ids = Vec::with_capacity(triangles.len() - far_count);
            let mut far = Vec::with_capacity(far_count);
            for (i, t) in triangles.iter().enumerate() {
                let plain = tri(t);
                if is_far(t) {
                    far.push((i as u32, plain, RtTriangle::from(&plain)));
                } else {
                    core.push(plain);
                    ids.push(i as u32);
                }
            }
            (core, Some(ids), far)
        };
        let bvh = match params {
            None => build_cwbvh_from_tris(&tris, BvhBuildParams::medium_build(), &mut Duration::default()),
            Some((params, pad)) => build_padded(&tris, params, pad),
        };
        let ordered = bvh.primitive_indices.iter().map(|&i| RtTriangle::from(&tris[i as usize])).collect();
        let mut wide = depth_first(bvh.nodes.iter().map(WideNode::decode).collect());
        let pad = params.map_or(0.0, |p| p.1);
        tighten(&mut wide, |i| {
            let b = tris[bvh.primitive_indices[i as usize] as usize].aabb();
            Aabb::new(b.min - pad, b.max + pad)
        });
        Tracer { bvh, triangles: tris, core_ids, far, ordered, wide, center, scale, build_time: start.elapsed() }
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
        self.triangles.len() + self.far.len()
    }

    /// Number of far triangles (kept out of the BVH, tested by brute force).
    pub fn far_count(&self) -> usize {
        self.far.len()
    }

    /// Whether a far triangle blocks `ray` under the rule of [`Tracer::occluded`].
    #[inline(always)]
    fn far_blocks(&self, ray: &Ray, tmax: f32, near: f32) -> bool {
        self.far.iter().any(|(_, _, t)| blocks(t, ray, tmax, near))
    }

    /// Baseline: obvhs's single-ray `ray_traverse_miss` with the plain triangle test through
    /// `primitive_indices`. `origin` is in the tracer's frame, `dir` a unit vector; hits count for
    /// `t` in `[0, tmax]` (tracer frame).
    pub fn occluded_plain(&self, origin: Vec3A, dir: Vec3A, tmax: f32) -> bool {
        let ray = Ray::new(origin, dir, 0.0, tmax);
        // `intersect` returns the distance of a hit in [tmin, tmax], else infinity.
        self.far.iter().any(|(_, t, _)| t.intersect(&ray) < f32::INFINITY)
            || !self
                .bvh
                .ray_traverse_miss(ray, |r, id| self.triangles[self.bvh.primitive_indices[id] as usize].intersect(r))
    }

    /// The bake's query. A hit on the front of a triangle at `t ∈ [−FP_BAND, tmax]` blocks the ray; a
    /// hit on its back only at `t ∈ [near, tmax]`: a closer back-face hit is the ray leaving a surface it
    /// starts on (a vertex at the foot of a wall lies on the wall's plane, so every ray meets that plane
    /// at `t ≈ 0`; only the rays going into the wall's front are blocked by it). Away from surfaces
    /// the answer is [`Tracer::occluded_plain`]'s.
    ///
    /// This is obvhs's own traversal on the bake's padded BVH: the reference the faster queries
    /// ([`Tracer::occluded_bundle`], [`Tracer::occluded_wide`]) are tested against.
    ///
    /// Distances below 2·10⁻⁴ for `tmax` are traversed as 2·10⁻⁴ (obvhs's node clamp) and the hit
    /// distance checked against `tmax` exactly.
    pub fn occluded(&self, origin: Vec3A, dir: Vec3A, tmax: f32, near: f32) -> bool {
        self.occluded_where(origin, dir, tmax, near, |_, _| true)
    }
}

impl Tracer {
    /// [`Tracer::occluded`]'s rule, but a triangle blocks only where `accept(triangle, t)` says so
    /// (`triangle` in the order given to [`Tracer::new`], `t` in the tracer's frame): every hit along
    /// the ray is offered until one is accepted. For surfaces whose texture cuts texels away.
    pub fn occluded_where(
        &self,
        origin: Vec3A,
        dir: Vec3A,
        tmax: f32,
        near: f32,
        accept: impl Fn(u32, f32) -> bool,
    ) -> bool {
        let ray = Ray::new(origin, dir, -FP_BAND, tmax.max(BOX_PADDING));
        let id_of = |i: u32| self.core_ids.as_ref().map_or(i, |ids| ids[i as usize]);
        for (i, _, t) in &self.far {
            if blocking_hit(t, &ray, tmax, near).is_some_and(|h| accept(*i, h)) {
                return true;
            }
        }
        let mut state = self.bvh.new_traversal(ray.direction);
        let mut node;
        let mut blocked = false;
        'outer: {
            traverse!(self.bvh, node, state, node.intersect_ray(&ray, state.oct_inv4), {
                let id = state.primitive_id as usize;
                if blocking_hit(&self.ordered[id], &ray, tmax, near)
                    .is_some_and(|h| accept(id_of(self.bvh.primitive_indices[id]), h))
                {
                    blocked = true;
                    break 'outer;
                }
            });
        }
        blocked
    }

    /// The closest triangle a world-space ray meets at `t > 0` (either side): `(triangle index in
    /// the order given to [`Tracer::new`], world distance)`. For primary rays of the reference renderer.
    pub fn closest_hit(&self, origin: Vec3, dir: Vec3) -> Option<(u32, f32)> {
        self.closest_hit_after(origin, dir, 0.0)
    }

    /// [`Tracer::closest_hit`] among the hits beyond the world distance `after`.
    pub fn closest_hit_after(&self, origin: Vec3, dir: Vec3, after: f32) -> Option<(u32, f32)> {
        let ray = Ray::new(self.to_local(origin), Vec3A::from(dir), after * self.scale, f32::INFINITY);
        let mut hit = obvhs::ray::RayHit::none();
        let found = self
            .bvh
            .ray_traverse(ray, &mut hit, |r, id| self.triangles[self.bvh.primitive_indices[id] as usize].intersect(r));
        let core = (found && hit.t.is_finite()).then(|| {
            let i = self.bvh.primitive_indices[hit.primitive_id as usize];
            (self.core_ids.as_ref().map_or(i, |ids| ids[i as usize]), hit.t)
        });
        let far = self
            .far
            .iter()
            .map(|(i, t, _)| (*i, t.intersect(&ray)))
            .filter(|(_, t)| t.is_finite())
            .min_by(|a, b| a.1.total_cmp(&b.1));
        let best = match (core, far) {
            (Some(c), Some(f)) => Some(if f.1 < c.1 { f } else { c }),
            (c, f) => c.or(f),
        };
        best.map(|(i, t)| (i, t / self.scale))
    }
}

/// Traversal stack entries: depth ≤ 32 (obvhs's limit) with at most 7 siblings pending per level.
const STACK: usize = 256;

/// Whether `tri` blocks `ray` at `t ≤ tmax` under the near-hit rule of [`Tracer::occluded`]
/// (`ray.tmax` may exceed `tmax`: obvhs's node clamp needs at least 2·10⁻⁴).
#[inline(always)]
fn blocks(tri: &RtTriangle, ray: &Ray, tmax: f32, near: f32) -> bool {
    blocking_hit(tri, ray, tmax, near).is_some()
}

/// [`blocks`], with the hit's distance.
#[inline(always)]
fn blocking_hit(tri: &RtTriangle, ray: &Ray, tmax: f32, near: f32) -> Option<f32> {
    let t = tri.intersect(ray);
    // `intersect` returns infinity for a miss; `ng` is −(counter-clockwise normal): `ng · d > 0`
    // means the ray meets the front face.
    (t < f32::INFINITY && t <= tmax && (t >= near || tri.ng.dot(ray.direction) > 0.0)).then_some(t)
}
