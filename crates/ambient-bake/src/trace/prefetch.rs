//! The third link of the trace chain: the `PREFETCHT0` hints both walks give for the nodes they
//! will visit and the triangles they will test, and its one `unsafe` (a hint reads nothing and
//! cannot fault). It uses only `build`.

use obvhs::rt_triangle::RtTriangle;

use super::build::WideNode;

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
/// nodes and triangles, whose first loads are where `perf annotate` puts the single-ray walk's
/// samples (docs/notebook/bake-speed.md).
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
