//! A fast, deterministic hasher for the integer grid cells the matchers look points up by
//! (the standard library's SipHash guards against adversarial keys, which cell indices are not,
//! and cost 7 % of `igmn map` on Seattle). The maps are only looked up, never iterated, so the
//! hasher changes no result.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

/// Multiply–rotate hashing (the FxHash scheme) of the integers written into it.
#[derive(Debug, Default, Clone, Copy)]
pub(crate) struct CellHasher(u64);

impl CellHasher {
    #[inline]
    fn add(&mut self, x: u64) {
        self.0 = (self.0.rotate_left(5) ^ x).wrapping_mul(0x517c_c1b7_2722_0a95);
    }
}

impl Hasher for CellHasher {
    #[inline]
    fn write(&mut self, bytes: &[u8]) {
        for chunk in bytes.chunks(8) {
            let mut b = [0u8; 8];
            b[..chunk.len()].copy_from_slice(chunk);
            self.add(u64::from_le_bytes(b));
        }
    }
    #[inline]
    fn write_u64(&mut self, x: u64) {
        self.add(x);
    }
    #[inline]
    fn write_i64(&mut self, x: i64) {
        self.add(x as u64);
    }
    #[inline]
    fn write_usize(&mut self, x: usize) {
        self.add(x as u64);
    }
    #[inline]
    fn finish(&self) -> u64 {
        self.0
    }
}

/// A hash map keyed by grid cells (or other small integers) with [`CellHasher`].
pub(crate) type CellMap<K, V> = HashMap<K, V, BuildHasherDefault<CellHasher>>;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn neighbouring_cells_hash_apart_and_lookups_work() {
        let mut m: CellMap<(i64, i64), usize> = CellMap::default();
        for x in -50..50i64 {
            for y in -50..50i64 {
                m.insert((x, y), ((x + 50) * 100 + y + 50) as usize);
            }
        }
        assert_eq!(m.len(), 10_000);
        assert_eq!(m.get(&(-50, -50)), Some(&0));
        assert_eq!(m.get(&(49, 49)), Some(&9_999));
        assert_eq!(m.get(&(50, 0)), None);
        let h = |k: (i64, i64)| {
            let mut s = CellHasher::default();
            std::hash::Hash::hash(&k, &mut s);
            s.finish()
        };
        assert_ne!(h((0, 1)), h((1, 0)));
        assert_ne!(h((0, 0)), h((0, 1)));
    }
}
