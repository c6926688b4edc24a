//! The single-ray walk over the decoded nodes ([`Tracer::occluded_wide`]): the bake's query for a
//! ray alone, and what a bundle hands its sparse subtrees to.

use glam::{Vec3A, Vec4};
use obvhs::ray::Ray;

use super::arch::{prefetch_node, prefetch_tris};
use super::build::WideNode;
use super::{FP_BAND, STACK, Tracer, blocks};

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
        !self.wide.is_empty() && self.occluded_wide_from::<false>(0, origin, dir, inv, tmax, near, &mut [0; STACK])
    }

    /// [`Tracer::occluded_wide`] in the subtree of node `start`, with the caller's traversal stack
    /// (reused across calls: a bundle hands many rays to this, and zeroing 1 KiB each time showed).
    /// `W8`: the node test as one 8-lane test ([`node_hits8`]), for the AVX-512 build.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub(super) fn occluded_wide_from<const W8: bool>(
        &self,
        start: u32,
        origin: Vec3A,
        dir: Vec3A,
        inv: Vec3A,
        tmax: f32,
        near: f32,
        stack: &mut [u32; STACK],
    ) -> bool {
        let ray = Ray { origin, direction: dir, inv_direction: inv, tmin: -FP_BAND, tmax };
        let (ix, iy, iz) = (Vec4::splat(inv.x), Vec4::splat(inv.y), Vec4::splat(inv.z));
        let oi = origin * inv;
        let (ox, oy, oz) = (Vec4::splat(oi.x), Vec4::splat(oi.y), Vec4::splat(oi.z));
        let tmax4 = Vec4::splat(tmax);
        stack[0] = start;
        let mut sp = 1usize;
        while sp > 0 {
            sp -= 1;
            let node = &self.wide[stack[sp] as usize];
            let mut hits = 0u32;
            if W8 {
                hits = node_hits8(node, inv, oi, tmax);
            } else {
                for h in 0..2 {
                    let (x0, x1) = (lanes(&node.lo[0], h) * ix - ox, lanes(&node.hi[0], h) * ix - ox);
                    let (y0, y1) = (lanes(&node.lo[1], h) * iy - oy, lanes(&node.hi[1], h) * iy - oy);
                    let (z0, z1) = (lanes(&node.lo[2], h) * iz - oz, lanes(&node.hi[2], h) * iz - oz);
                    let t_near = x0.min(x1).max(y0.min(y1)).max(z0.min(z1));
                    let t_far = x0.max(x1).min(y0.max(y1)).min(z0.max(z1));
                    let hit = t_near.cmple(t_far.min(tmax4)) & t_far.cmpge(Vec4::ZERO);
                    hits |= hit.bitmask() << (4 * h);
                }
            }
            let hits = hits & u32::from(node.valid);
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

/// The single-ray node test of [`Tracer::occluded_wide_from`] on all eight children as plain lanes,
/// for the AVX-512 build, where the compiler makes it one 8-wide test. `min`/`max` are SSE's (the
/// second operand unless the first is strictly smaller/larger), so every lane computes exactly what the
/// two `Vec4` halves do.
#[inline(always)]
pub(super) fn node_hits8(node: &WideNode, inv: Vec3A, oi: Vec3A, tmax: f32) -> u32 {
    let mn = |a: f32, b: f32| if a < b { a } else { b };
    let mx = |a: f32, b: f32| if a > b { a } else { b };
    let mut hits = 0u32;
    for c in 0..8 {
        let slab = |k: usize| (node.lo[k][c] * inv[k] - oi[k], node.hi[k][c] * inv[k] - oi[k]);
        let ((x0, x1), (y0, y1), (z0, z1)) = (slab(0), slab(1), slab(2));
        let t_near = mx(mx(mn(x0, x1), mn(y0, y1)), mn(z0, z1));
        let t_far = mn(mn(mx(x0, x1), mx(y0, y1)), mx(z0, z1));
        hits |= u32::from(t_near <= mn(t_far, tmax) && t_far >= 0.0) << c;
    }
    hits
}

/// Lanes `4q..4q + 4` of `a` as a `Vec4` (one load). Lanes are kept as plain `f32` arrays: indexing a
/// `Vec4` by a variable lane compiles to a jump table.
#[inline(always)]
pub(super) fn lanes(a: &[f32], q: usize) -> Vec4 {
    Vec4::from_slice(&a[4 * q..4 * q + 4])
}
