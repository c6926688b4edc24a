//! The count of table evaluations done in this process (the η and cone tables' generators add
//! to it a row at a time), for `lut`'s progress line. A leaf: the generators and
//! [`crate::lut_work`] both use it.

use std::sync::atomic::{AtomicU64, Ordering};

static EVALUATED: AtomicU64 = AtomicU64::new(0);

/// Counts `n` evaluations done.
pub fn done(n: u64) {
    EVALUATED.fetch_add(n, Ordering::Relaxed);
}

/// Evaluations done by table generation in this process so far.
pub fn evaluated() -> u64 {
    EVALUATED.load(Ordering::Relaxed)
}
