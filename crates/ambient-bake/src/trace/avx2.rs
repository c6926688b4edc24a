//! The fifth link of the trace chain (beside `single`, neither using the other): the AVX2 form of the walks' lane tests ([`Avx2`]), with the
//! `unsafe` it needs — the AVX load from a slice of eight `f32`s, and the calls of the
//! `#[target_feature]` tests, reached only through an [`Avx2`] value, which only a detection of
//! the processor's features makes. It uses `rays`, `build` and `lanes`.

#[cfg(target_arch = "x86_64")]
use glam::Vec3A;
#[cfg(target_arch = "x86_64")]
use obvhs::rt_triangle::RtTriangle;

#[cfg(target_arch = "x86_64")]
use super::build::WideNode;
#[cfg(target_arch = "x86_64")]
use super::lanes::{Lanes, edge_planes};
#[cfg(target_arch = "x86_64")]
use super::rays::{BUNDLE, FP_BAND, Grouped, Mask, OBVHS_NODE_EPSILON, Quads};

/// Whether the processor has the bit instructions both wide builds are compiled with (BMI1, BMI2,
/// LZCNT, POPCNT); the standard library caches each answer.
#[cfg(target_arch = "x86_64")]
fn has_bit_ops() -> bool {
    std::arch::is_x86_feature_detected!("bmi1")
        && std::arch::is_x86_feature_detected!("bmi2")
        && std::arch::is_x86_feature_detected!("lzcnt")
        && std::arch::is_x86_feature_detected!("popcnt")
}

/// Whether the processor has the features of the AVX-512 build of the bundle walk.
#[cfg(target_arch = "x86_64")]
pub(super) fn has_avx512() -> bool {
    std::arch::is_x86_feature_detected!("avx512f")
        && std::arch::is_x86_feature_detected!("avx512vl")
        && std::arch::is_x86_feature_detected!("avx512bw")
        && std::arch::is_x86_feature_detected!("avx512dq")
        && has_bit_ops()
}

/// Whether the processor has the features of the AVX2 build of the bundle walk.
#[cfg(target_arch = "x86_64")]
fn has_avx2() -> bool {
    std::arch::is_x86_feature_detected!("avx2") && has_bit_ops()
}

/// The walks' lane tests with AVX intrinsics, eight lanes an instruction: what [`Wide`]'s plain
/// lanes compute, lane for lane, but each test's lanes gathered into its bit set by one `movmsk`
/// (compiled for AVX2 from plain lanes, the gathering was a shift per lane and a tree of `or`s:
/// docs/notebook/big-scenes.md#the-lane-tests-with-avx2-intrinsics). A value exists only where the processor
/// has AVX2: only [`Avx2::detect`] makes one, after [`has_avx2`].
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
pub(super) struct Avx2(());

#[cfg(target_arch = "x86_64")]
impl Avx2 {
    /// An [`Avx2`] where the processor has AVX2 and the bit instructions of the AVX2 build.
    pub(super) fn detect() -> Option<Avx2> {
        has_avx2().then_some(Avx2(()))
    }
}

#[cfg(target_arch = "x86_64")]
impl Lanes for Avx2 {
    // Its box test has no cones, and regrouping cost more than the triangle tests' skipped parts
    // save (docs/notebook/big-scenes.md#the-avx2-build-takes-the-rays-in-their-order).
    const GROUPED: bool = false;

    #[inline(always)]
    fn node_hits(self, node: &WideNode, inv: Vec3A, oi: Vec3A, tmax: f32) -> u32 {
        #[allow(unsafe_code)]
        // SAFETY: the function needs AVX, and an `Avx2` exists only where the processor has AVX2
        // (its type doc).
        unsafe {
            avx::node_hits(node, inv, oi, tmax)
        }
    }

    #[inline(always)]
    fn box_hits(self, g: &Grouped, lo: Vec3A, hi: Vec3A, tmax: f32, mask: Mask, _: u32) -> Mask {
        #[allow(unsafe_code)]
        // SAFETY: as in `node_hits`.
        unsafe {
            avx::box_hits(&g.rays, lo, hi, tmax, mask)
        }
    }

    #[inline(always)]
    fn tri_hits(self, tri: &RtTriangle, b: &Quads, mask: Mask, tmax: f32, near: f32) -> Mask {
        #[allow(unsafe_code)]
        // SAFETY: as in `node_hits`.
        unsafe {
            avx::tri_hits(tri, b, mask, tmax, near)
        }
    }
}

/// The AVX forms of `lanes::node_hits8`, `lanes::slab_mask_all` and
/// `lanes::tri_mask_all`: the same operations in the same order. `_mm256_min_ps(a, b)` is
/// `if a < b { a } else { b }` and `_mm256_max_ps(a, b)` `if a > b { a } else { b }`, as there; the
/// ordered comparisons are false for NaN, as Rust's `<=` and `>=` are, and `!=` is the unordered one.
#[cfg(target_arch = "x86_64")]
mod avx {
    use core::arch::x86_64::*;

    use super::*;

    /// Eight lanes of `a` from `i`: the slice has them or this panics.
    #[target_feature(enable = "avx")]
    #[inline]
    #[allow(unsafe_code)]
    fn load(a: &[f32], i: usize) -> __m256 {
        let s = &a[i..i + 8];
        // SAFETY: `s` holds eight `f32`s, and the load is the unaligned one.
        unsafe { _mm256_loadu_ps(s.as_ptr()) }
    }

    #[target_feature(enable = "avx")]
    #[inline]
    pub(super) fn node_hits(node: &WideNode, inv: Vec3A, oi: Vec3A, tmax: f32) -> u32 {
        let slab = |k: usize| {
            let (i, o) = (_mm256_set1_ps(inv[k]), _mm256_set1_ps(oi[k]));
            let lo = _mm256_sub_ps(_mm256_mul_ps(load(&node.lo[k], 0), i), o);
            let hi = _mm256_sub_ps(_mm256_mul_ps(load(&node.hi[k], 0), i), o);
            (lo, hi)
        };
        let ((x0, x1), (y0, y1), (z0, z1)) = (slab(0), slab(1), slab(2));
        let t_near = _mm256_max_ps(_mm256_max_ps(_mm256_min_ps(x0, x1), _mm256_min_ps(y0, y1)), _mm256_min_ps(z0, z1));
        let t_far = _mm256_min_ps(_mm256_min_ps(_mm256_max_ps(x0, x1), _mm256_max_ps(y0, y1)), _mm256_max_ps(z0, z1));
        let hit = _mm256_and_ps(
            _mm256_cmp_ps::<_CMP_LE_OQ>(t_near, _mm256_min_ps(t_far, _mm256_set1_ps(tmax))),
            _mm256_cmp_ps::<_CMP_GE_OQ>(t_far, _mm256_setzero_ps()),
        );
        _mm256_movemask_ps(hit) as u32
    }

    #[target_feature(enable = "avx")]
    #[inline]
    pub(super) fn box_hits(b: &Quads, lo: Vec3A, hi: Vec3A, tmax: f32, mask: Mask) -> Mask {
        let (l, h) = (lo.to_array().map(|x| _mm256_set1_ps(x)), hi.to_array().map(|x| _mm256_set1_ps(x)));
        let (eps, tmax) = (_mm256_set1_ps(OBVHS_NODE_EPSILON), _mm256_set1_ps(tmax));
        let mut bytes = [0u8; BUNDLE / 8];
        for (part, byte) in bytes.iter_mut().enumerate() {
            let slab = |k: usize| {
                let inv = load(&b.inv[k], 8 * part);
                (_mm256_mul_ps(l[k], inv), _mm256_mul_ps(h[k], inv))
            };
            let ((x0, x1), (y0, y1), (z0, z1)) = (slab(0), slab(1), slab(2));
            let t_near = _mm256_max_ps(
                _mm256_max_ps(_mm256_max_ps(_mm256_min_ps(x0, x1), _mm256_min_ps(y0, y1)), _mm256_min_ps(z0, z1)),
                eps,
            );
            let t_far = _mm256_min_ps(
                _mm256_min_ps(_mm256_min_ps(_mm256_max_ps(x0, x1), _mm256_max_ps(y0, y1)), _mm256_max_ps(z0, z1)),
                tmax,
            );
            *byte = _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(t_near, t_far)) as u8;
        }
        Mask::from_le_bytes(bytes) & mask
    }

    #[target_feature(enable = "avx")]
    #[inline]
    pub(super) fn tri_hits(tri: &RtTriangle, b: &Quads, mask: Mask, tmax: f32, near: f32) -> Mask {
        let (planes, ng_c) = edge_planes(tri, b.origin);
        let splat = |v: Vec3A| v.to_array().map(|x| _mm256_set1_ps(x));
        let p = planes.map(splat);
        let (ng, ng_c) = (splat(tri.ng), _mm256_set1_ps(ng_c));
        let (zero, band) = (_mm256_setzero_ps(), _mm256_set1_ps(-FP_BAND));
        let (tmax, near) = (_mm256_set1_ps(tmax), _mm256_set1_ps(near));
        let mut bytes = [0u8; BUNDLE / 8];
        for (part, byte) in bytes.iter_mut().enumerate() {
            if (mask >> (8 * part)) as u8 == 0 {
                continue;
            }
            let d = [load(&b.dir[0], 8 * part), load(&b.dir[1], 8 * part), load(&b.dir[2], 8 * part)];
            let side = |p: &[__m256; 3]| {
                _mm256_add_ps(
                    _mm256_add_ps(_mm256_mul_ps(d[0], p[0]), _mm256_mul_ps(d[1], p[1])),
                    _mm256_mul_ps(d[2], p[2]),
                )
            };
            let (s0, s1, s2) = (side(&p[0]), side(&p[1]), side(&p[2]));
            let ge = |a| _mm256_cmp_ps::<_CMP_GE_OQ>(a, zero);
            let le = |a| _mm256_cmp_ps::<_CMP_LE_OQ>(a, zero);
            let pos = _mm256_and_ps(_mm256_and_ps(ge(s0), ge(s1)), ge(s2));
            let neg = _mm256_and_ps(_mm256_and_ps(le(s0), le(s1)), le(s2));
            let det = side(&ng);
            let t = _mm256_div_ps(ng_c, det);
            let in_range = _mm256_and_ps(
                _mm256_and_ps(_mm256_cmp_ps::<_CMP_GE_OQ>(t, band), _mm256_cmp_ps::<_CMP_LE_OQ>(t, tmax)),
                _mm256_cmp_ps::<_CMP_NEQ_UQ>(det, zero),
            );
            let counts = _mm256_or_ps(_mm256_cmp_ps::<_CMP_GE_OQ>(t, near), _mm256_cmp_ps::<_CMP_GT_OQ>(det, zero));
            let hit = _mm256_and_ps(_mm256_and_ps(_mm256_or_ps(pos, neg), in_range), counts);
            *byte = _mm256_movemask_ps(hit) as u8;
        }
        Mask::from_le_bytes(bytes) & mask
    }
}
