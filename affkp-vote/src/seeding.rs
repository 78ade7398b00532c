//! Bin seeding for mean shift, exactly as scikit-learn's `get_bin_seeds`
//! (`sklearn/cluster/_mean_shift.py`).

use std::collections::HashMap;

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
    let mut slot: HashMap<[u64; D], usize> = HashMap::new();
    let mut out: Vec<Bin<D>> = Vec::new();
    for p in points {
        // `+ 0.0` turns -0.0 into 0.0 so both share a key.
        let key = p.map(|x| (x / bin_size).round_ties_even() + 0.0);
        let bits = key.map(f64::to_bits);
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
