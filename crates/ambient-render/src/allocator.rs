//! One process-wide setting of glibc's allocator for programs that render on a software rasteriser.
//!
//! lavapipe frees and reallocates multi-megabyte blocks on its own threads every frame. glibc's
//! default trims the top of a thread's heap back to the kernel whenever more than 128 KiB is free
//! there, so every frame those pages are unmapped, faulted in again and zeroed by the kernel
//! (`perf`: `exc_page_fault`, `clear_page_erms`, `unmap_page_range` under `heap_trim`). A 512 MiB
//! trim threshold keeps the freed pages for reuse (freed memory is still reused by the process,
//! only not returned to the kernel until that much is free)
//! (docs/notebook/viewer.md#trim-threshold).

/// glibc keeps up to this much freed memory at the top of each heap instead of returning it.
pub const TRIM_THRESHOLD_BYTES: i32 = 512 << 20;

/// Applies [`TRIM_THRESHOLD_BYTES`] (glibc on Linux; elsewhere nothing). Call it first thing in
/// `main`, before any thread starts; a program embedding the renderer in its own process decides for
/// itself. Returns whether the setting was applied. `AMBIENT_DEFAULT_MALLOC=1` leaves glibc's
/// default (the benchmarks' baseline).
pub fn tune_for_software_rendering() -> bool {
    if std::env::var_os("AMBIENT_DEFAULT_MALLOC").is_some_and(|v| v == "1") {
        return false;
    }
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        // SAFETY: `mallopt` only sets an allocator parameter (it takes the allocator's own lock);
        // it has no pointer arguments and no other precondition.
        #[allow(unsafe_code)]
        let ok = unsafe { libc::mallopt(libc::M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES) };
        ok == 1
    }
    #[cfg(not(all(target_os = "linux", target_env = "gnu")))]
    {
        false
    }
}

#[cfg(test)]
mod tests {
    /// glibc accepts the setting (`mallopt` returns 1); elsewhere the function does nothing.
    #[test]
    fn glibc_accepts_the_trim_threshold() {
        if std::env::var_os("AMBIENT_DEFAULT_MALLOC").is_none() {
            assert_eq!(super::tune_for_software_rendering(), cfg!(all(target_os = "linux", target_env = "gnu")));
        }
    }
}
