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
//!   (`lanes`; AVX2's in intrinsics, `avx2`) that test a box against all the bundle's rays without
//!   cones, chosen at run time; the AVX2 build leaves the rays in their order. Both walks prefetch
//!   the nodes they will visit and the triangles they will test.
//!
//! What the work costs was measured with cachegrind (instructions, simulated branch mispredictions,
//! misses of a 2 MiB L2; the portable build only, since valgrind hides AVX-512) on a sample of the
//! benchmark's knot, and in time by A/B runs paired in one process, because whole runs on shared
//! machines vary more than the changes measured: `docs/performance.md` has the method and numbers.
//!
//! The module is a chain: each file uses only those before it — `rays` (the near-hit rule's
//! distances, the bundle and its quads, the triangle rules), `build` (the [`Tracer`] and its BVH),
//! `prefetch` (the cache hints), `lanes` (the walks' box and triangle tests as one trait, in the
//! portable and wide forms), `avx2` (their AVX2 form in intrinsics), `single` (the single-ray
//! walk), `bundle` (the 128-ray walk), `dispatch` (the choice of the bundle walk's build at run
//! time) — and this file, the public entry, uses them all. Every `unsafe` of the crate is in
//! `prefetch`, `avx2` and `dispatch`.

// `traverse!` names `UVec2`.
use glam::{UVec2, Vec3, Vec3A};
use obvhs::ray::Ray;
use obvhs::traverse;

// The chain: each file uses only those before it (tests/repo_invariants.rs::no_module_cycles).
mod avx2;
mod build;
mod bundle;
mod dispatch;
mod lanes;
mod prefetch;
mod rays;
mod single;
#[cfg(test)]
mod tests;

pub use build::{BuildQuality, Tracer};
use rays::{BOX_PADDING, blocking_hit};
pub use rays::{BUNDLE, Bundle, FP_BAND, Mask, first_rays};

impl Tracer {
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

    /// [`Tracer::occluded`] for every ray of `bundle` at once; bit `i` of the result is set when ray `i`
    /// is blocked. Same answers as the single-ray query, faster for rays that share their origin: the
    /// bundle walks the BVH together while many of its rays are alive in a subtree, testing each
    /// child box against the quads of rays whose cones reach it, with the origin's offset computed
    /// once, and hands subtrees that only a few rays reach to the single-ray traversal.
    pub fn occluded_bundle(&self, bundle: &Bundle, tmax: f32, near: f32) -> Mask {
        if bundle.is_empty() || (self.wide.is_empty() && self.far.is_empty()) {
            return 0;
        }
        self.occluded_bundle_dispatch(bundle, tmax, near)
    }
}
