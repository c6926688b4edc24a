//! Everything processor-specific, and every `unsafe` of the crate: the `PREFETCHT0` hints of both
//! walks, and the run-time choice of the AVX-512 or AVX2 build of the bundle walk.
//!
//! Three `unsafe` blocks, each with its reason: the prefetch intrinsic (a hint that reads nothing and
//! cannot fault) and the calls of the two `#[target_feature]` functions after their features were
//! detected.

use obvhs::rt_triangle::RtTriangle;

use super::Tracer;
use super::build::WideNode;
use super::bundle::Grouped;

/// Asks the cache for node `i` (a hint: nothing is read, nothing can fault).
#[inline(always)]
pub(super) fn prefetch_node(nodes: &[WideNode], i: u32) {
    if let Some(n) = nodes.get(i as usize) {
        let p: *const u8 = (n as *const WideNode).cast();
        for line in 0..4 {
            prefetch(p.wrapping_add(64 * line));
        }
    }
}

/// Asks the cache for `count` triangles from `start` (BVH order).
#[inline(always)]
pub(super) fn prefetch_tris(tris: &[RtTriangle], start: u32, count: u8) {
    if let Some(t) = tris.get(start as usize..start as usize + count as usize) {
        let p: *const u8 = t.as_ptr().cast();
        for line in 0..=count as usize {
            prefetch(p.wrapping_add(64 * line));
        }
    }
}

/// `PREFETCHT0` of the cache line at `p` (no-op off x86-64): the traversals are bound by cache misses on
/// nodes and triangles (`perf annotate`: 11% and 20% of the single-ray samples on their first loads).
#[inline(always)]
pub(super) fn prefetch(p: *const u8) {
    #[cfg(target_arch = "x86_64")]
    #[allow(unsafe_code)]
    // SAFETY: PREFETCHT0 is a hint: it reads nothing into the program and never faults, whatever the address.
    unsafe {
        core::arch::x86_64::_mm_prefetch::<{ core::arch::x86_64::_MM_HINT_T0 }>(p.cast())
    };
    #[cfg(not(target_arch = "x86_64"))]
    let _ = p;
}

/// Whether the processor has the bit instructions both wide builds are compiled with (BMI1, BMI2,
/// LZCNT, POPCNT); the standard library caches each answer.
#[cfg(target_arch = "x86_64")]
fn has_bit_ops() -> bool {
    std::arch::is_x86_feature_detected!("bmi1")
        && std::arch::is_x86_feature_detected!("bmi2")
        && std::arch::is_x86_feature_detected!("lzcnt")
        && std::arch::is_x86_feature_detected!("popcnt")
}

/// Whether the processor has the features of [`Tracer::occluded_grouped_avx512`].
#[cfg(target_arch = "x86_64")]
pub(super) fn has_avx512() -> bool {
    std::arch::is_x86_feature_detected!("avx512f")
        && std::arch::is_x86_feature_detected!("avx512vl")
        && std::arch::is_x86_feature_detected!("avx512bw")
        && std::arch::is_x86_feature_detected!("avx512dq")
        && has_bit_ops()
}

/// Whether the processor has the features of [`Tracer::occluded_grouped_avx2`].
#[cfg(target_arch = "x86_64")]
pub(super) fn has_avx2() -> bool {
    std::arch::is_x86_feature_detected!("avx2") && has_bit_ops()
}

impl Tracer {
    /// [`Tracer::occluded_grouped`], compiled for AVX-512 (and BMI, POPCNT) where the processor has it,
    /// with its wide forms: the single-ray node test on all eight children at once ([`node_hits8`]) and
    /// the bundle's box test on all its rays at once ([`slab_mask_all`], no cones needed). Every lane
    /// computes what the portable form computes (Rust never fuses a multiply and an add on its own), so
    /// the answers are the same (tested bit for bit). docs/performance.md gives the paired gains.
    pub(super) fn occluded_grouped_dispatch(&self, g: &Grouped, tmax: f32, near: f32) -> super::bundle::Mask {
        #[cfg(target_arch = "x86_64")]
        if has_avx512() {
            #[allow(unsafe_code)]
            // SAFETY: the processor has every feature the function is compiled for (checked just above).
            return unsafe { self.occluded_grouped_avx512(g, tmax, near) };
        }
        #[cfg(target_arch = "x86_64")]
        if has_avx2() {
            #[allow(unsafe_code)]
            // SAFETY: the processor has every feature the function is compiled for (checked just above).
            return unsafe { self.occluded_grouped_avx2(g, tmax, near) };
        }
        self.occluded_grouped::<false>(g, tmax, near)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512vl,avx512bw,avx512dq,bmi1,bmi2,lzcnt,popcnt")]
    fn occluded_grouped_avx512(&self, g: &Grouped, tmax: f32, near: f32) -> super::bundle::Mask {
        self.occluded_grouped::<true>(g, tmax, near)
    }

    /// The same with AVX2 (and BMI, POPCNT), the wide forms as 8-lane instructions: for the
    /// processors without AVX-512.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,bmi1,bmi2,lzcnt,popcnt")]
    fn occluded_grouped_avx2(&self, g: &Grouped, tmax: f32, near: f32) -> super::bundle::Mask {
        self.occluded_grouped::<true>(g, tmax, near)
    }
}
