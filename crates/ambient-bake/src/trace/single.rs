//! The fifth link of the trace chain (it uses `rays`, `build`, `prefetch` and `lanes`): the
//! single-ray walk over the decoded nodes ([`Tracer::occluded_wide`]): the bake's query for a
//! ray alone, and what a bundle hands its sparse subtrees to.

use glam::Vec3A;
use obvhs::ray::Ray;

use super::build::Tracer;
use super::lanes::{Lanes, Portable};
use super::prefetch::{prefetch_node, prefetch_tris};
use super::rays::{FP_BAND, STACK, blocks};

impl Tracer {
    /// [`Tracer::occluded`] on the decoded nodes: the same answers (the boxes are padded, so the node
    /// test needs no entry clamp and takes `t_far ≥ 0`).
    pub fn occluded_wide(&self, origin: Vec3A, dir: Vec3A, tmax: f32, near: f32) -> bool {
        // The reciprocal `Ray::new` takes.
        let inv = dir.map(obvhs::ray::safe_inverse);
        if !self.far.is_empty() {
            let ray = Ray { origin, direction: dir, inv_direction: inv, tmin: -FP_BAND, tmax };
            if self.far_blocks(&ray, tmax, near) {
                return true;
            }
        }
        !self.wide.is_empty() && self.occluded_wide_from(Portable, 0, origin, dir, inv, tmax, near, &mut [0; STACK])
    }

    /// [`Tracer::occluded_wide`] in the subtree of node `start`, with the caller's traversal stack
    /// (reused across calls: a bundle hands many rays to this, and zeroing 1 KiB each time showed),
    /// and the node test of `simd` ([`Lanes::node_hits`]).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub(super) fn occluded_wide_from<L: Lanes>(
        &self,
        simd: L,
        start: u32,
        origin: Vec3A,
        dir: Vec3A,
        inv: Vec3A,
        tmax: f32,
        near: f32,
        stack: &mut [u32; STACK],
    ) -> bool {
        let ray = Ray { origin, direction: dir, inv_direction: inv, tmin: -FP_BAND, tmax };
        let oi = origin * inv;
        stack[0] = start;
        let mut sp = 1usize;
        while sp > 0 {
            sp -= 1;
            let node = &self.wide[stack[sp] as usize];
            let hits = simd.node_hits(node, inv, oi, tmax) & u32::from(node.valid);
            // Internal children first: their nodes are prefetched and pushed, and arrive while the
            // leaves' triangles are tested (traversal is bound by cache misses on both).
            let mut leaves = 0u32;
            let mut h = hits;
            while h != 0 {
                let c = h.trailing_zeros() as usize;
                h &= h - 1;
                if node.count[c] == 0 {
                    if sp < stack.len() {
                        prefetch_node(&self.wide, node.child[c]);
                        stack[sp] = node.child[c];
                        sp += 1;
                    }
                } else {
                    prefetch_tris(&self.ordered, node.child[c], node.count[c]);
                    leaves |= 1 << c;
                }
            }
            while leaves != 0 {
                let c = leaves.trailing_zeros() as usize;
                leaves &= leaves - 1;
                let count = node.count[c];
                let start = node.child[c] as usize;
                for tri in &self.ordered[start..start + count as usize] {
                    if blocks(tri, &ray, tmax, near) {
                        return true;
                    }
                }
            }
        }
        false
    }
}
