//! The memory budget: allocations whose size an input file or an option decides (subdivision,
//! instancing, images, supersampling) are estimated before they are made and refused above a limit
//! with an error naming what was asked for, instead of exhausting memory or aborting.
//!
//! The limit is half of the machine's physical memory unless set ([`set_limit`], the CLI's
//! `--memory-limit`, or the environment variable `AMBIENT_MEMORY_LIMIT` in bytes or with a `K`,
//! `M`, `G` or `T` suffix).

use std::sync::atomic::{AtomicU64, Ordering};

/// Set explicitly (0: not set).
static LIMIT: AtomicU64 = AtomicU64::new(0);

/// Without a known physical memory size: 8 GiB.
const FALLBACK: u64 = 8 << 30;

/// An estimated allocation above the limit.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{what} needs about {} of memory, more than the limit of {} (--memory-limit raises it)", human(*.needed), human(*.limit))]
pub struct BudgetError {
    /// What would have been allocated.
    pub what: String,
    /// Its estimated size in bytes.
    pub needed: u64,
    /// The limit in bytes.
    pub limit: u64,
}

/// Sets the limit in bytes (0 restores the default).
pub fn set_limit(bytes: u64) {
    LIMIT.store(bytes, Ordering::Relaxed);
}

/// The limit in bytes.
pub fn limit() -> u64 {
    match LIMIT.load(Ordering::Relaxed) {
        0 => std::env::var("AMBIENT_MEMORY_LIMIT")
            .ok()
            .and_then(|v| parse_size(&v))
            .unwrap_or_else(|| physical_memory().map_or(FALLBACK, |m| m / 2)),
        l => l,
    }
}

/// Refuses `needed` bytes for `what` when they pass the limit.
pub fn check(what: &str, needed: u64) -> Result<(), BudgetError> {
    let limit = limit();
    if needed > limit { Err(BudgetError { what: what.to_owned(), needed, limit }) } else { Ok(()) }
}

/// `4096`, `512K`, `1.5G`, `2T` (binary multiples; a trailing `B` or `iB` is accepted) in bytes.
pub fn parse_size(text: &str) -> Option<u64> {
    let t = text.trim().trim_end_matches(['B', 'b']).trim_end_matches('i');
    let (number, unit) = match t.char_indices().last() {
        Some((i, c)) if c.is_ascii_alphabetic() => (&t[..i], c.to_ascii_uppercase()),
        _ => (t, ' '),
    };
    let scale = match unit {
        ' ' => 1u64,
        'K' => 1 << 10,
        'M' => 1 << 20,
        'G' => 1 << 30,
        'T' => 1 << 40,
        _ => return None,
    };
    let v: f64 = number.trim().parse().ok()?;
    (v.is_finite() && v > 0.0 && v * (scale as f64) < 1.8e19).then_some((v * scale as f64) as u64)
}

/// The machine's physical memory (Linux: `MemTotal` of `/proc/meminfo`), read once: a check per
/// node of a file with 10⁶ nodes had read it 10⁶ times (30 s).
fn physical_memory() -> Option<u64> {
    static MEMORY: std::sync::OnceLock<Option<u64>> = std::sync::OnceLock::new();
    *MEMORY.get_or_init(read_physical_memory)
}

fn read_physical_memory() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemTotal:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// `1.5 GiB`.
fn human(bytes: u64) -> String {
    let b = bytes as f64;
    match bytes {
        0..1024 => format!("{bytes} B"),
        1024..1_048_576 => format!("{:.1} KiB", b / 1024.0),
        1_048_576..1_073_741_824 => format!("{:.1} MiB", b / 1_048_576.0),
        _ => format!("{:.1} GiB", b / 1_073_741_824.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse() {
        assert_eq!(parse_size("4096"), Some(4096));
        assert_eq!(parse_size("512K"), Some(512 << 10));
        assert_eq!(parse_size("1.5G"), Some(3 << 29));
        assert_eq!(parse_size("2GiB"), Some(2 << 30));
        assert_eq!(parse_size("8m"), Some(8 << 20));
        for bad in ["", "G", "-1G", "1X", "nan", "1e30T"] {
            assert_eq!(parse_size(bad), None, "{bad}");
        }
    }

    #[test]
    fn the_check_names_what_and_how_much() {
        assert!(check("nothing", 0).is_ok());
        let e = check("a 100000x100000 image", u64::MAX).expect_err("over any limit");
        let msg = e.to_string();
        assert!(
            msg.contains("a 100000x100000 image") && msg.contains("GiB") && msg.contains("--memory-limit"),
            "{msg}"
        );
    }
}
