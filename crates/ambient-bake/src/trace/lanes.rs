//! The fourth link of the trace chain (it uses `rays` and `build`): the walks' lane tests — a ray against a node's eight child boxes, a bundle's rays against one
//! box, a bundle's rays against one triangle — in the forms the builds choose between ([`Lanes`]):
//! [`Portable`] (glam's SSE `Vec4`, with the quads' cones), [`Wide`] (plain lanes that the
//! AVX-512 build's compiler makes 8- and 16-wide tests, no cones) and, in `avx2`, `Avx2` (AVX
//! intrinsics, each test's lanes gathered into a bit set by one `movmsk`). Every form computes
//! every lane with the same operations in the same order (Rust never fuses a multiply and an add on
//! its own, and `min`/`max` are SSE's: the second operand unless the first is strictly
//! smaller/larger), so all give the same bits (tested).

use glam::{Vec3A, Vec4};
use obvhs::rt_triangle::RtTriangle;

use super::build::WideNode;
use super::rays::{BUNDLE, FP_BAND, Grouped, Mask, OBVHS_NODE_EPSILON, QUADS, Quads, lanes};

/// One form of the walks' lane tests (the module doc). Implemented by zero-sized types, passed by
/// value: the walks are generic over them and compiled once per form.
pub(super) trait Lanes: Copy {
    /// Whether the bundle walk regroups the rays by direction, with the quads' cones
    /// ([`Grouped::new`]), or takes them in their order ([`Grouped::in_order`]).
    const GROUPED: bool;
    /// The single-ray node test: bit `c` when the ray (reciprocal direction `inv`, `oi` = origin ×
    /// `inv`) meets child `c`'s box at some `t ∈ [0, tmax]` (the boxes are padded: no entry clamp).
    fn node_hits(self, node: &WideNode, inv: Vec3A, oi: Vec3A, tmax: f32) -> u32;
    /// Which rays of `mask` meet the box `[lo, hi]` (relative to the origin) within `[1e-4, tmax]`,
    /// obvhs's node interval; `live_quads` is [`super::rays::quads_of`]`(mask)`.
    fn box_hits(self, g: &Grouped, lo: Vec3A, hi: Vec3A, tmax: f32, mask: Mask, live_quads: u32) -> Mask;
    /// Which rays of `mask` `tri` blocks ([`tri_mask`]).
    fn tri_hits(self, tri: &RtTriangle, b: &Quads, mask: Mask, tmax: f32, near: f32) -> Mask;
}

/// The portable forms, four lanes at a time with glam's `Vec4` (SSE on x86-64): the box test only
/// for the quads whose cones reach the box ([`Grouped::cone_quads`]).
#[derive(Clone, Copy)]
pub(super) struct Portable;

impl Lanes for Portable {
    const GROUPED: bool = true;

    #[inline(always)]
    fn node_hits(self, node: &WideNode, inv: Vec3A, oi: Vec3A, tmax: f32) -> u32 {
        let (ix, iy, iz) = (Vec4::splat(inv.x), Vec4::splat(inv.y), Vec4::splat(inv.z));
        let (ox, oy, oz) = (Vec4::splat(oi.x), Vec4::splat(oi.y), Vec4::splat(oi.z));
        let tmax4 = Vec4::splat(tmax);
        let mut hits = 0u32;
        for h in 0..2 {
            let (x0, x1) = (lanes(&node.lo[0], h) * ix - ox, lanes(&node.hi[0], h) * ix - ox);
            let (y0, y1) = (lanes(&node.lo[1], h) * iy - oy, lanes(&node.hi[1], h) * iy - oy);
            let (z0, z1) = (lanes(&node.lo[2], h) * iz - oz, lanes(&node.hi[2], h) * iz - oz);
            let t_near = x0.min(x1).max(y0.min(y1)).max(z0.min(z1));
            let t_far = x0.max(x1).min(y0.max(y1)).min(z0.max(z1));
            let hit = t_near.cmple(t_far.min(tmax4)) & t_far.cmpge(Vec4::ZERO);
            hits |= hit.bitmask() << (4 * h);
        }
        hits
    }

    #[inline(always)]
    fn box_hits(self, g: &Grouped, lo: Vec3A, hi: Vec3A, tmax: f32, mask: Mask, live_quads: u32) -> Mask {
        slab_mask(&g.rays, lo, hi, tmax, mask, g.cone_quads(lo, hi) & live_quads)
    }

    #[inline(always)]
    fn tri_hits(self, tri: &RtTriangle, b: &Quads, mask: Mask, tmax: f32, near: f32) -> Mask {
        tri_mask(tri, b, mask, tmax, near)
    }
}

/// The wide forms as plain lanes, for the AVX-512 build (its compiler makes them 8- and 16-wide
/// tests with mask registers): the node test on all eight children at once ([`node_hits8`]), the
/// box test on all the bundle's rays at once without cones ([`slab_mask_all`], cheaper there than
/// the cone test and the loop over the quads it passes), the triangle test sixteen lanes at a time.
#[derive(Clone, Copy)]
pub(super) struct Wide;

impl Lanes for Wide {
    // Measured with the grouping; not measured without (no AVX-512 machine since that change).
    const GROUPED: bool = true;

    #[inline(always)]
    fn node_hits(self, node: &WideNode, inv: Vec3A, oi: Vec3A, tmax: f32) -> u32 {
        node_hits8(node, inv, oi, tmax)
    }

    #[inline(always)]
    fn box_hits(self, g: &Grouped, lo: Vec3A, hi: Vec3A, tmax: f32, mask: Mask, _: u32) -> Mask {
        slab_mask_all(&g.rays, lo, hi, tmax, mask)
    }

    #[inline(always)]
    fn tri_hits(self, tri: &RtTriangle, b: &Quads, mask: Mask, tmax: f32, near: f32) -> Mask {
        tri_mask_all(tri, b, mask, tmax, near)
    }
}

/// SSE's `min`: the second operand unless the first is strictly smaller (so NaN and ties as there).
#[inline(always)]
fn mn(a: f32, b: f32) -> f32 {
    if a < b { a } else { b }
}

/// SSE's `max`: the second operand unless the first is strictly larger.
#[inline(always)]
fn mx(a: f32, b: f32) -> f32 {
    if a > b { a } else { b }
}

/// The single-ray node test of [`Tracer::occluded_wide_from`] on all eight children as plain lanes,
/// for the AVX-512 build, where the compiler makes it one 8-wide test; every lane computes exactly
/// what [`Portable`]'s two `Vec4` halves do.
#[inline(always)]
pub(super) fn node_hits8(node: &WideNode, inv: Vec3A, oi: Vec3A, tmax: f32) -> u32 {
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

/// Which rays of `mask` meet the box `[lo, hi]` (given relative to the origin) within `[1e-4, tmax]`
/// — the interval obvhs's node test uses — four lanes at a time, skipping quads with no ray of `mask`.
#[inline(always)]
pub(super) fn slab_mask(b: &Quads, lo: Vec3A, hi: Vec3A, tmax: f32, mask: Mask, quads: u32) -> Mask {
    let (lx, ly, lz) = (Vec4::splat(lo.x), Vec4::splat(lo.y), Vec4::splat(lo.z));
    let (hx, hy, hz) = (Vec4::splat(hi.x), Vec4::splat(hi.y), Vec4::splat(hi.z));
    let (eps, tmax) = (Vec4::splat(OBVHS_NODE_EPSILON), Vec4::splat(tmax));
    let mut out: Mask = 0;
    let mut live = quads;
    while live != 0 {
        let q = live.trailing_zeros() as usize;
        live &= live - 1;
        let (ix, iy, iz) = (lanes(&b.inv[0], q), lanes(&b.inv[1], q), lanes(&b.inv[2], q));
        let (x0, x1) = (lx * ix, hx * ix);
        let (y0, y1) = (ly * iy, hy * iy);
        let (z0, z1) = (lz * iz, hz * iz);
        let t_near = x0.min(x1).max(y0.min(y1)).max(z0.min(z1)).max(eps);
        let t_far = x0.max(x1).min(y0.max(y1)).min(z0.max(z1)).min(tmax);
        out |= Mask::from(t_near.cmple(t_far).bitmask()) << (4 * q);
    }
    out & mask
}

/// [`slab_mask`] on all the bundle's lanes without the quads' cones ([`Wide`]); with SSE's
/// `min`/`max` ([`mn`], [`mx`]) every lane computes what `slab_mask` does.
#[inline(always)]
pub(super) fn slab_mask_all(b: &Quads, lo: Vec3A, hi: Vec3A, tmax: f32, mask: Mask) -> Mask {
    let mut out: Mask = 0;
    for part in 0..BUNDLE / 16 {
        let mut bits = 0u16;
        for j in 0..16 {
            let i = 16 * part + j;
            let slab = |k: usize| (lo[k] * b.inv[k][i], hi[k] * b.inv[k][i]);
            let ((x0, x1), (y0, y1), (z0, z1)) = (slab(0), slab(1), slab(2));
            let t_near = mx(mx(mx(mn(x0, x1), mn(y0, y1)), mn(z0, z1)), OBVHS_NODE_EPSILON);
            let t_far = mn(mn(mn(mx(x0, x1), mx(y0, y1)), mx(z0, z1)), tmax);
            bits |= u16::from(t_near <= t_far) << j;
        }
        out |= Mask::from(bits) << (16 * part);
    }
    out & mask
}

/// The normals of the three planes through `origin` and each edge of `tri` (a direction `d` meets
/// the triangle's plane inside it when `d` is on the same side of all three), and `N · (v0 − origin)`.
#[inline(always)]
pub(super) fn edge_planes(tri: &RtTriangle, origin: Vec3A) -> ([Vec3A; 3], f32) {
    let c = tri.v0 - origin;
    // Vertices: v0, v1 = v0 − e1, v2 = v0 + e2.
    let v1 = c - tri.e1;
    let v2 = c + tri.e2;
    ([c.cross(v1), v1.cross(v2), v2.cross(c)], tri.ng.dot(c))
}

/// Which rays of `mask` `tri` blocks, under the rule of [`Tracer::occluded`], four lanes at a time:
/// the shared-origin form of the test — the ray's line meets the triangle when `d` lies on the same
/// side of the three planes through the origin and each edge — then the distance
/// `t = N·(v0 − o) / N·d` for the range and near-hit rules.
#[inline(always)]
pub(super) fn tri_mask(tri: &RtTriangle, b: &Quads, mask: Mask, tmax: f32, near: f32) -> Mask {
    let (planes, ng_c) = edge_planes(tri, b.origin);
    let ng_c = Vec4::splat(ng_c);
    let splat3 = |v: Vec3A| (Vec4::splat(v.x), Vec4::splat(v.y), Vec4::splat(v.z));
    let p = planes.map(splat3);
    let ng = splat3(tri.ng);
    let (band, tmax, near) = (Vec4::splat(-FP_BAND), Vec4::splat(tmax), Vec4::splat(near));
    let mut out: Mask = 0;
    for q in 0..QUADS {
        if (mask >> (4 * q)) & 0xF == 0 {
            continue;
        }
        let (dx, dy, dz) = (lanes(&b.dir[0], q), lanes(&b.dir[1], q), lanes(&b.dir[2], q));
        let side = |p: &(Vec4, Vec4, Vec4)| dx * p.0 + dy * p.1 + dz * p.2;
        let (s0, s1, s2) = (side(&p[0]), side(&p[1]), side(&p[2]));
        let pos = s0.cmpge(Vec4::ZERO) & s1.cmpge(Vec4::ZERO) & s2.cmpge(Vec4::ZERO);
        let neg = s0.cmple(Vec4::ZERO) & s1.cmple(Vec4::ZERO) & s2.cmple(Vec4::ZERO);
        let det = side(&ng);
        let t = ng_c / det;
        // `det > 0`: the ray meets the front face (`ng` is minus the counter-clockwise normal).
        let in_range = t.cmpge(band) & t.cmple(tmax) & det.cmpne(Vec4::ZERO);
        let counts = t.cmpge(near) | det.cmpgt(Vec4::ZERO);
        out |= Mask::from(((pos | neg) & in_range & counts).bitmask()) << (4 * q);
    }
    out & mask
}

/// [`tri_mask`] sixteen lanes at a time as plain lanes ([`Wide`]); parts with no ray of `mask` are
/// skipped. Every lane computes what [`tri_mask`]'s `Vec4` lanes do, in the same order.
#[inline(always)]
pub(super) fn tri_mask_all(tri: &RtTriangle, b: &Quads, mask: Mask, tmax: f32, near: f32) -> Mask {
    let (p, ng_c) = edge_planes(tri, b.origin);
    let ng = tri.ng;
    let mut out: Mask = 0;
    for part in 0..BUNDLE / 16 {
        if (mask >> (16 * part)) as u16 == 0 {
            continue;
        }
        let mut bits = 0u16;
        for j in 0..16 {
            let i = 16 * part + j;
            let (dx, dy, dz) = (b.dir[0][i], b.dir[1][i], b.dir[2][i]);
            let side = |p: Vec3A| dx * p.x + dy * p.y + dz * p.z;
            let (s0, s1, s2) = (side(p[0]), side(p[1]), side(p[2]));
            let pos = (s0 >= 0.0) & (s1 >= 0.0) & (s2 >= 0.0);
            let neg = (s0 <= 0.0) & (s1 <= 0.0) & (s2 <= 0.0);
            let det = side(ng);
            let t = ng_c / det;
            let in_range = (t >= -FP_BAND) & (t <= tmax) & (det != 0.0);
            let counts = (t >= near) | (det > 0.0);
            bits |= u16::from((pos | neg) & in_range & counts) << j;
        }
        out |= Mask::from(bits) << (16 * part);
    }
    out & mask
}
