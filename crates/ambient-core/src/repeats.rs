//! The first copy of each repeated item: the one rule the tracer (triangles that block the same
//! rays) and the rasteriser (triangles the depth test would hide) leave repeats out by.

use std::hash::{BuildHasher, Hash};

/// For each of `n` items, whether it is the first with its content: `true` unless an earlier item
/// has equal `content`. Items whose content is `None` are never compared (always `true`). Holds a
/// 64-bit hash and an index per distinct item (12 bytes, not the content), and compares contents
/// where hashes meet, so a hash collision never merges two different items.
pub fn first_copies<T: Hash + Eq>(n: usize, content: impl Fn(usize) -> Option<T>) -> Vec<bool> {
    let hasher = std::hash::RandomState::new();
    let mut seen: std::collections::HashMap<u64, u32> = std::collections::HashMap::with_capacity(n);
    (0..n)
        .map(|i| {
            let Some(c) = content(i) else { return true };
            match seen.entry(hasher.hash_one(&c)) {
                std::collections::hash_map::Entry::Vacant(e) => {
                    e.insert(i as u32);
                    true
                }
                std::collections::hash_map::Entry::Occupied(e) => content(*e.get() as usize) != Some(c),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Repeats after their first copy are found, items without content are all kept, and items
    /// whose hashes would meet are told apart by their content.
    #[test]
    fn only_later_copies_are_repeats() {
        let items = [Some(3), Some(5), Some(3), None, None, Some(5), Some(7)];
        assert_eq!(first_copies(items.len(), |i| items[i]), [true, true, false, true, true, false, true]);
        let many: Vec<u32> = (0..100_000).map(|i| i % 1000).collect();
        let kept = first_copies(many.len(), |i| Some(many[i]));
        assert_eq!(kept.iter().filter(|&&k| k).count(), 1000);
        assert!(kept[..1000].iter().all(|&k| k) && kept[1000..].iter().all(|&k| !k));
    }
}
