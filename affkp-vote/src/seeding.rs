//! Bin seeding for mean shift, exactly as scikit-learn's `get_bin_seeds`
//! (`sklearn/cluster/_mean_shift.py`).

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

/// A multiply-rotate hasher (the rustc `FxHasher` scheme) for the bin and
/// centre maps: their keys are float bit patterns, not attacker-chosen, and
/// SipHash costs more than the mean shift on small vote sets.
#[derive(Default)]
pub(crate) struct FastHasher(u64);

impl Hasher for FastHasher {
    fn write(&mut self, bytes: &[u8]) {
        for chunk in bytes.chunks(8) {
            let mut word = [0u8; 8];
            word[..chunk.len()].copy_from_slice(chunk);
            self.write_u64(u64::from_le_bytes(word));
        }
    }

    fn write_u64(&mut self, x: u64) {
        self.0 = (self.0.rotate_left(5) ^ x).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }

    fn write_usize(&mut self, x: usize) {
        self.write_u64(x as u64);
    }

    fn finish(&self) -> u64 {
        // Float bit patterns of small integers end in long runs of zeros,
        // which a multiply keeps; the table indexes by the low bits, so fold
        // the high bits down (SplitMix64's finaliser).
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
}

/// A `HashMap` with [`FastHasher`].
pub(crate) type FastMap<K, V> = HashMap<K, V, BuildHasherDefault<FastHasher>>;

/// Float coordinates as a hash key: their bit patterns, hashed word by word
/// (no length prefix, no byte slicing).
#[derive(Clone, Copy, PartialEq, Eq)]
pub(crate) struct BitsKey<const D: usize>(pub [u64; D]);

impl<const D: usize> BitsKey<D> {
    /// The key of `x`, with -0.0 and 0.0 equal as Python's dict has them.
    pub(crate) fn of(x: &[f64; D]) -> Self {
        BitsKey(x.map(|v| (v + 0.0).to_bits()))
    }
}

impl<const D: usize> std::hash::Hash for BitsKey<D> {
    fn hash<H: Hasher>(&self, state: &mut H) {
        for w in self.0 {
            state.write_u64(w);
        }
    }
}

/// One occupied bin of the seeding grid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bin<const D: usize> {
    /// The bin's integer key, `round_half_even(x / bin_size)` per axis.
    pub key: [f64; D],
    /// The seed position, `key * bin_size` (rounded like scikit-learn, see
    /// [`bins`]).
    pub seed: [f64; D],
    /// How many points fell into the bin.
    pub count: usize,
}

/// The occupied bins of a grid with spacing `bin_size`, in the order in which
/// the points first fill them.
///
/// As scikit-learn: a point's key is `x / bin_size` rounded half to even per
/// axis (`np.round`), so 0.5 goes to bin 0 and 2.5 to bin 2; the keys are
/// stored as `float32` and multiplied by `bin_size` in `float32`
/// (`np.array(..., dtype=np.float32) * bin_size`), so the seed of key `k` is
/// `f32(k) * f32(bin_size)` widened to `f64`. `-0.0` and `0.0` are the same
/// key, as in a Python dict. Non-finite points must be removed first.
///
/// ```
/// use affkp_vote::bins;
/// let b = bins(&[[0.5], [1.5], [2.5]], 1.0);
/// assert_eq!(b.len(), 2);
/// assert_eq!((b[0].key, b[0].count), ([0.0], 1));
/// assert_eq!((b[1].key, b[1].count), ([2.0], 2));
/// ```
pub fn bins<const D: usize>(points: &[[f64; D]], bin_size: f64) -> Vec<Bin<D>> {
    let mut slot: FastMap<BitsKey<D>, usize> = FastMap::default();
    let mut out: Vec<Bin<D>> = Vec::new();
    for p in points {
        // `+ 0.0` turns -0.0 into 0.0 so both share a key.
        let key = p.map(|x| round_half_even(x / bin_size) + 0.0);
        let bits = BitsKey::of(&key);
        match slot.get(&bits) {
            Some(&i) => out[i].count += 1,
            None => {
                slot.insert(bits, out.len());
                let bs32 = bin_size as f32;
                let seed = key.map(|k| f64::from(k as f32 * bs32));
                out.push(Bin {
                    key,
                    seed,
                    count: 1,
                });
            }
        }
    }
    out
}

/// `x` rounded to the nearest integer, ties to even (`np.round`). Below
/// 2^51 in magnitude, adding and subtracting 1.5 * 2^52 rounds in the FPU's
/// default mode, which is ties-to-even; that is exact and avoids a libm call
/// per coordinate.
#[inline]
fn round_half_even(x: f64) -> f64 {
    const MAGIC: f64 = 6_755_399_441_055_744.0; // 1.5 * 2^52
    if x.abs() < 2_251_799_813_685_248.0 {
        // 2^51
        (x + MAGIC) - MAGIC
    } else {
        x.round_ties_even()
    }
}

/// Seeds for mean shift from the bins with at least `min_bin_freq` points,
/// exactly as scikit-learn's `get_bin_seeds`: bins in first-seen order; if
/// as many bins qualify as there are points (binning did not reduce
/// anything), the points themselves are returned instead.
///
/// ```
/// use affkp_vote::bin_seeds;
/// // 0.5 -> 0, 1.5 -> 2, 2.5 -> 2 (half to even): two seeds.
/// assert_eq!(bin_seeds(&[[0.5], [1.5], [2.5]], 1.0, 1), vec![[0.0], [2.0]]);
/// // 0.4 -> 0, 1.4 -> 1, 2.4 -> 2: one bin per point, so the points seed.
/// assert_eq!(bin_seeds(&[[0.4], [1.4], [2.4]], 1.0, 1), vec![[0.4], [1.4], [2.4]]);
/// ```
pub fn bin_seeds<const D: usize>(
    points: &[[f64; D]],
    bin_size: f64,
    min_bin_freq: usize,
) -> Vec<[f64; D]> {
    let seeds: Vec<[f64; D]> = bins(points, bin_size)
        .into_iter()
        .filter(|b| b.count >= min_bin_freq)
        .map(|b| b.seed)
        .collect();
    if seeds.len() == points.len() {
        return points.to_vec();
    }
    seeds
}

/// The seeds of the `max_seeds` most populated bins with at least
/// `min_bin_freq` points, most populated first (ties: first seen). Used by
/// the densest-mode search, where only the densest basins matter.
pub(crate) fn densest_bin_seeds<const D: usize>(
    points: &[[f64; D]],
    bin_size: f64,
    min_bin_freq: usize,
    max_seeds: usize,
) -> Vec<[f64; D]> {
    let mut b: Vec<Bin<D>> = bins(points, bin_size)
        .into_iter()
        .filter(|b| b.count >= min_bin_freq)
        .collect();
    // Stable sort keeps first-seen order among equal counts.
    b.sort_by_key(|b| std::cmp::Reverse(b.count));
    b.truncate(max_seeds);
    b.into_iter().map(|b| b.seed).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_round_half_to_even_and_negative_zero_merges() {
        let b = bins(&[[-0.5, 0.0], [0.5, -0.0], [-1.5, 3.5]], 1.0);
        // -0.5 -> -0 == 0, 0.5 -> 0; -1.5 -> -2, 3.5 -> 4.
        assert_eq!(b.len(), 2);
        assert_eq!(b[0].key, [0.0, 0.0]);
        assert_eq!(b[0].count, 2);
        assert_eq!(b[1].key, [-2.0, 4.0]);
        assert_eq!(b[1].seed, [-2.0, 4.0]);
    }

    #[test]
    fn fast_rounding_matches_round_ties_even() {
        let mut x = -1e6;
        while x < 1e6 {
            for y in [x, x + 0.5, x - 0.5, x + 0.4999999999, -x - 0.5] {
                assert_eq!(round_half_even(y), y.round_ties_even(), "{y}");
            }
            x += 12345.5;
        }
        for y in [
            0.5,
            1.5,
            2.5,
            -0.5,
            -2.5,
            4.5e15,
            -3e300,
            2.0f64.powi(51) - 0.5,
        ] {
            assert_eq!(round_half_even(y), y.round_ties_even(), "{y}");
        }
    }

    #[test]
    fn seeds_are_float32_products_like_numpy() {
        // np.array([3], dtype=np.float32) * 0.1 == float32(0.3) == 0.30000001192092896
        let b = bins(&[[0.31]], 0.1);
        assert_eq!(b[0].key, [3.0]);
        assert_eq!(b[0].seed, [0.30000001192092896]);
        assert_ne!(b[0].seed[0], 3.0 * 0.1);
    }

    #[test]
    fn min_bin_freq_filters_and_densest_orders_by_count() {
        let pts = [[0.1], [5.0], [5.1], [9.0], [9.1], [9.2]];
        assert_eq!(bin_seeds(&pts, 1.0, 2), vec![[5.0], [9.0]]);
        assert_eq!(densest_bin_seeds(&pts, 1.0, 1, 2), vec![[9.0], [5.0]]);
        assert_eq!(densest_bin_seeds(&pts, 1.0, 1, 10).len(), 3);
    }
}
