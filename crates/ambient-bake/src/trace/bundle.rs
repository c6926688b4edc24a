//! The sixth link of the trace chain: the bundle walk — up to 128 rays that share an origin traverse
//! the BVH together, regrouped into direction-coherent quads with bounding cones for the forms
//! whose box test uses them, in their own order for the AVX2 form — handing subtrees that few rays
//! reach to the single-ray walk. Generic over the lane tests; `dispatch` picks the build. It uses
//! `rays`, `build`, `prefetch`, `lanes` and `single`.

use glam::Vec3A;

use super::build::Tracer;
use super::lanes::{Lanes, Portable};
use super::prefetch::{prefetch_node, prefetch_tris};
use super::rays::Bundle;
use super::rays::{BOX_PADDING, FP_BAND, Grouped, INSIDE_MARGIN, Mask, STACK, behind, first_rays, quads_of};

/// Below this many live rays a bundle's subtree is finished ray by ray: the single-ray node test
/// beats a bundle step that few lanes use. 24 was the fastest of the thresholds measured in every
/// form of the lane tests (docs/notebook/bake-speed.md#hand-off).
const BUNDLE_MIN_RAYS: u32 = 24;

impl Tracer {
    /// [`Tracer::occluded_bundle`] with the lane tests of `simd`, its rays grouped as that form
    /// asks ([`Lanes::GROUPED`]).
    #[inline(always)]
    pub(super) fn occluded_bundle_with<L: Lanes>(&self, simd: L, bundle: &Bundle, tmax: f32, near: f32) -> Mask {
        self.occluded_bundle_by(L::GROUPED, bundle, tmax, near, |g| self.occluded_grouped(simd, g, tmax, near))
    }

    /// [`Tracer::occluded_bundle`] with `walk` for the BVH walk of the rays, regrouped by direction
    /// (`grouped`) or in their order: the far triangles, then the walk, then the answer in the
    /// caller's order. The builds' dispatch calls this with a walk compiled for their features.
    #[inline(always)]
    pub(super) fn occluded_bundle_by(
        &self,
        grouped: bool,
        bundle: &Bundle,
        tmax: f32,
        near: f32,
        walk: impl FnOnce(&Grouped) -> Mask,
    ) -> Mask {
        let rays = if grouped { Grouped::new(bundle) } else { Grouped::in_order(bundle) };
        let all = first_rays(bundle.len);
        let far =
            self.far.iter().fold(0 as Mask, |m, (_, _, t)| m | Portable.tri_hits(t, &rays.rays, all & !m, tmax, near));
        let blocked = if self.wide.is_empty() || far == all { far } else { far | walk(&rays) };
        if !grouped {
            return blocked;
        }
        let mut out: Mask = 0;
        let mut m = blocked;
        while m != 0 {
            let k = m.trailing_zeros() as usize;
            m &= m - 1;
            out |= (1 as Mask) << rays.perm[k];
        }
        out
    }

    /// [`Tracer::occluded_bundle`] on the regrouped rays (bit `k`: grouped ray `k`), with the lane
    /// tests of `simd` ([`Lanes`]: the portable ones, or a wide build's).
    /// One function, not split into steps: it is the bake's inner loop, and the walk's state (the
    /// stacks, the live set) lives across the loop over a node's children.
    #[inline(always)]
    pub(super) fn occluded_grouped<L: Lanes>(&self, simd: L, g: &Grouped, tmax: f32, near: f32) -> Mask {
        let bundle = &g.rays;
        let n = bundle.len;
        let tmax_nodes = tmax.max(BOX_PADDING);
        let all = first_rays(n);
        let mut alive = all;
        // Node and the rays that go on into it; at most 7 pending siblings per level (STACK).
        let mut stack = [(0u32, 0 as Mask); STACK];
        let mut ray_stack = [0u32; STACK];
        stack[0] = (0, all);
        let mut sp = 1;
        let o = bundle.origin;
        while sp > 0 {
            sp -= 1;
            let (ni, mask) = stack[sp];
            let mask = mask & alive;
            if mask == 0 {
                continue;
            }
            if mask.count_ones() < BUNDLE_MIN_RAYS {
                let mut m = mask;
                while m != 0 {
                    let r = m.trailing_zeros() as usize;
                    m &= m - 1;
                    if self.occluded_wide_from(
                        simd,
                        ni,
                        o,
                        bundle.direction(r),
                        bundle.inverse(r),
                        tmax,
                        near,
                        &mut ray_stack,
                    ) {
                        alive &= !((1 as Mask) << r);
                    }
                }
                continue;
            }
            let node = &self.wide[ni as usize];
            let live_quads = quads_of(mask);
            // Children to visit, nearest box last so that it is popped first.
            let mut kids: [(f32, u32, Mask); 8] = [(0.0, 0, 0); 8];
            let mut nk = 0;
            let mut leaves: [(usize, Mask); 8] = [(0, 0); 8];
            let mut nl = 0;
            let mut valid = node.valid;
            while valid != 0 {
                let c = valid.trailing_zeros() as usize;
                valid &= valid - 1;
                let lo = Vec3A::new(node.lo[0][c], node.lo[1][c], node.lo[2][c]);
                let hi = Vec3A::new(node.hi[0][c], node.hi[1][c], node.hi[2][c]);
                if let Some(n) = bundle.normal {
                    // The box corner farthest along n: behind the tangent plane, so is all of the box.
                    let far = Vec3A::select(n.cmpge(Vec3A::ZERO), hi, lo);
                    if (far - o).dot(n) < -FP_BAND {
                        continue;
                    }
                }
                let hits = if (o - lo).min(hi - o).min_element() > INSIDE_MARGIN {
                    // Deep inside the box, every ray meets it (leaves it past obvhs's 1e-4 entry clamp).
                    mask
                } else {
                    simd.box_hits(g, lo - o, hi - o, tmax_nodes, mask, live_quads)
                };
                if hits == 0 {
                    continue;
                }
                if node.count[c] > 0 {
                    // Tested after the other children's boxes, so the prefetch has time to land.
                    prefetch_tris(&self.ordered, node.child[c], node.count[c]);
                    leaves[nl] = (c, hits);
                    nl += 1;
                } else {
                    prefetch_node(&self.wide, node.child[c]);
                    // Distance from the origin to the box (0 inside): a cheap near-first key.
                    let d = (lo - o).max(o - hi).max(Vec3A::ZERO).length_squared();
                    kids[nk] = (d, node.child[c], hits);
                    nk += 1;
                }
            }
            for &(c, hits) in &leaves[..nl] {
                let start = node.child[c] as usize;
                for tri in &self.ordered[start..start + node.count[c] as usize] {
                    if bundle.normal.is_some_and(|n| behind(tri, o, n)) {
                        continue;
                    }
                    alive &= !simd.tri_hits(tri, bundle, hits & alive, tmax, near);
                }
            }
            let kids = &mut kids[..nk];
            kids.sort_unstable_by(|a, b| b.0.total_cmp(&a.0));
            for k in kids.iter() {
                stack[sp] = (k.1, k.2);
                sp += 1;
            }
        }
        all & !alive
    }
}
