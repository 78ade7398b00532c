//! Mean shift (Comaniciu & Meer, "Mean shift: a robust approach toward
//! feature space analysis", TPAMI 2002): its configuration and the shift of
//! one seed toward the original points.
//!
//! The shift is the non-blurring one of both anchors, scikit-learn's
//! `MeanShift` (`sklearn/cluster/_mean_shift.py`) and PVN3D's
//! `MeanShiftTorch` (`ethnhe/PVN3D`, `pvn3d/lib/utils/meanshift_pytorch.py`):
//! every seed moves to the kernel-weighted mean of the *original* points
//! around it, `m(y) = sum_i K(|x_i - y|) x_i / sum_i K(|x_i - y|)`, until the
//! move is at most `tolerance * bandwidth` or `max_iter` moves were made.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{Result, VoteError};
use crate::tree::{PointIndex, dist2};

/// The mean-shift kernel profile.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Kernel {
    /// `K(d) = 1` for `d <= bandwidth`, else 0 (scikit-learn's `MeanShift`).
    #[default]
    Flat,
    /// `K(d) = exp(-d^2 / (2 bandwidth^2))` (PVN3D's `MeanShiftTorch`; its
    /// normalising constant cancels in the weighted mean), truncated at
    /// `gaussian_cutoff * bandwidth` so that a k-d tree can serve it.
    Gaussian,
}

/// Mean-shift parameters. `Default` gives scikit-learn's defaults with a
/// 2 cm bandwidth: flat kernel, 300 iterations, tolerance `1e-3 *
/// bandwidth`, no bin seeding, `min_bin_freq = 1`, `cluster_all = true`.
///
/// JSON uses the field names below; missing fields take their defaults.
///
/// ```
/// use affkp_vote::{Kernel, MeanShift};
/// let ms: MeanShift = serde_json::from_str(r#"{"bandwidth_m": 0.05, "kernel": "gaussian"}"#).unwrap();
/// assert_eq!(ms.kernel, Kernel::Gaussian);
/// assert_eq!(ms.max_iter, 300);
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MeanShift {
    /// Kernel bandwidth in metres (the window radius of the flat kernel, the
    /// standard deviation of the Gaussian).
    pub bandwidth_m: f64,
    /// Kernel profile.
    pub kernel: Kernel,
    /// Maximum number of shifts per seed (scikit-learn: 300). As scikit-learn
    /// does, a seed stops after its move number `max_iter + 1` at the latest.
    pub max_iter: usize,
    /// Convergence threshold as a fraction of the bandwidth: a seed stops when
    /// it moves by at most `tolerance * bandwidth_m` (both anchors: 1e-3).
    pub tolerance: f64,
    /// Seed from the occupied bins of a grid with spacing `bandwidth_m`
    /// (scikit-learn's `bin_seeding`) instead of from every point.
    pub bin_seeding: bool,
    /// Only bins with at least this many points seed (scikit-learn's
    /// `min_bin_freq`).
    pub min_bin_freq: usize,
    /// With bin seeding, only the `max_seeds` most populated bins seed. Not a
    /// scikit-learn option (leave it `None` for identical results); it bounds
    /// the cost of the densest-mode search.
    pub max_seeds: Option<usize>,
    /// Whether clustering labels every point with its nearest centre
    /// (scikit-learn's `cluster_all`); when false, points farther than one
    /// bandwidth from every centre are left unlabelled.
    pub cluster_all: bool,
    /// Truncation radius of the Gaussian kernel in bandwidths, in `[1, 8]`
    /// (weight `exp(-4.5) = 0.011` at the default 3).
    pub gaussian_cutoff: f64,
}

impl Default for MeanShift {
    fn default() -> Self {
        MeanShift {
            bandwidth_m: 0.02,
            kernel: Kernel::Flat,
            max_iter: 300,
            tolerance: 1e-3,
            bin_seeding: false,
            min_bin_freq: 1,
            max_seeds: None,
            cluster_all: true,
            gaussian_cutoff: 3.0,
        }
    }
}

/// Where one seed ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Converged<const D: usize> {
    /// The converged position.
    pub center: [f64; D],
    /// Points within one bandwidth: for the flat kernel the size of the last
    /// window (scikit-learn's "intensity"), for the Gaussian the count around
    /// the converged position. Zero when the seed had no point near it.
    pub strength: usize,
    /// An order-independent hash of the point set counted in `strength`, so
    /// that seeds that end on the same window can be recognised as identical.
    pub window_hash: u64,
    /// Completed iterations, counted as scikit-learn's `n_iter_`.
    pub iterations: usize,
}

/// Most shifts per seed that [`MeanShift::validate`] accepts (scikit-learn's
/// default is 300): every seed's work is bounded even with `tolerance` 0.
pub const MAX_ITER: usize = 100_000;

/// Range of bandwidths that [`MeanShift::validate`] accepts: squared
/// distances over squared bandwidths stay far from underflow and overflow.
pub const BANDWIDTH_RANGE: (f64, f64) = (1e-100, 1e100);

impl MeanShift {
    /// Default parameters with the given bandwidth (metres).
    pub fn new(bandwidth_m: f64) -> Self {
        MeanShift {
            bandwidth_m,
            ..MeanShift::default()
        }
    }

    /// Checks every parameter.
    ///
    /// # Errors
    /// [`VoteError::InvalidBandwidth`] for a bandwidth that is not finite and
    /// positive; [`VoteError::InvalidConfig`] for a negative or non-finite
    /// tolerance, `max_seeds = Some(0)`, or a Gaussian cutoff outside `[1, 8]`.
    pub fn validate(&self) -> Result<()> {
        if !(self.bandwidth_m.is_finite() && self.bandwidth_m > 0.0) {
            return Err(VoteError::InvalidBandwidth(self.bandwidth_m));
        }
        if !(BANDWIDTH_RANGE.0..=BANDWIDTH_RANGE.1).contains(&self.bandwidth_m) {
            return Err(VoteError::InvalidConfig {
                field: "bandwidth_m",
                value: self.bandwidth_m.to_string(),
                reason: "must be in [1e-100, 1e100]",
            });
        }
        if self.max_iter > MAX_ITER {
            return Err(VoteError::InvalidConfig {
                field: "max_iter",
                value: self.max_iter.to_string(),
                reason: "must be at most 100000",
            });
        }
        if !(self.tolerance.is_finite() && self.tolerance >= 0.0) {
            return Err(VoteError::InvalidConfig {
                field: "tolerance",
                value: self.tolerance.to_string(),
                reason: "must be finite and >= 0",
            });
        }
        if self.max_seeds == Some(0) {
            return Err(VoteError::InvalidConfig {
                field: "max_seeds",
                value: "0".into(),
                reason: "must be at least 1 when set",
            });
        }
        if !(1.0..=8.0).contains(&self.gaussian_cutoff) {
            return Err(VoteError::InvalidConfig {
                field: "gaussian_cutoff",
                value: self.gaussian_cutoff.to_string(),
                reason: "must be in [1, 8] bandwidths",
            });
        }
        Ok(())
    }

    /// Shifts every seed in parallel (rayon); the result is in seed order and
    /// does not depend on the number of threads.
    pub(crate) fn converge_all<const D: usize>(
        &self,
        index: &PointIndex<'_, D>,
        seeds: &[[f64; D]],
    ) -> Vec<Converged<D>> {
        seeds
            .par_iter()
            .map(|s| self.shift_seed(index, *s, true))
            .collect()
    }

    /// Shifts one seed to convergence (scikit-learn's
    /// `_mean_shift_single_seed` for the flat kernel). Without
    /// `track_window` the window hash is left 0 (a faster scan).
    pub(crate) fn shift_seed<const D: usize>(
        &self,
        index: &PointIndex<'_, D>,
        seed: [f64; D],
        track_window: bool,
    ) -> Converged<D> {
        let points = index.points();
        let bw = self.bandwidth_m;
        let stop2 = (self.tolerance * bw) * (self.tolerance * bw);
        let gaussian = self.kernel == Kernel::Gaussian;
        let radius = if gaussian {
            self.gaussian_cutoff * bw
        } else {
            bw
        };
        let inv_two_bw2 = 0.5 / (bw * bw);
        let mut mean = seed;
        let mut iterations = 0;
        let mut expected = 0;
        let mut last_query;
        loop {
            let mut sum = [0.0; D];
            let mut weight = 0.0;
            let mut count = 0;
            if gaussian {
                index.for_each_within_expecting(&mean, radius * radius, expected, |i, d2| {
                    let w = (-d2 * inv_two_bw2).exp();
                    for (s, x) in sum.iter_mut().zip(&points[i]) {
                        *s += w * x;
                    }
                    weight += w;
                    count += 1;
                });
            } else {
                (sum, count) = index.sum_within_expecting(&mean, radius * radius, expected);
                weight = count as f64;
            }
            expected = count;
            if weight == 0.0 {
                return Converged {
                    center: mean,
                    strength: 0,
                    window_hash: 0,
                    iterations,
                };
            }
            last_query = mean;
            mean = sum.map(|s| s / weight);
            // sklearn: `norm(new - old) <= stop_thresh or completed == max_iter`.
            if dist2(&mean, &last_query) <= stop2 || iterations == self.max_iter {
                break;
            }
            iterations += 1;
        }
        // The strength: for the flat kernel the size of the last window (the
        // one around `last_query`), for the Gaussian the count around the
        // end point. Tracking re-visits that window once to hash it.
        let mut window: Vec<u32> = Vec::new();
        let strength = match (gaussian, track_window) {
            (false, false) => expected,
            (true, false) => index.sum_within_expecting(&mean, bw * bw, expected).1,
            (_, true) => {
                let at = if gaussian { mean } else { last_query };
                index.for_each_within_expecting(&at, bw * bw, expected, |i, _| {
                    window.push(i as u32)
                });
                window.len()
            }
        };
        let window_hash = window
            .iter()
            .fold(0u64, |h, &i| h.wrapping_add(mix(u64::from(i))));
        Converged {
            center: mean,
            strength,
            window_hash,
            iterations,
        }
    }
}

/// SplitMix64's finaliser: a bijective mix, so that the wrapping sum of
/// mixed indices identifies a set of indices with high probability.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Checks that every point is finite.
pub(crate) fn check_finite<const D: usize>(what: &'static str, points: &[[f64; D]]) -> Result<()> {
    for (index, p) in points.iter().enumerate() {
        if let Some(&value) = p.iter().find(|v| !v.is_finite()) {
            return Err(VoteError::NonFinite { what, index, value });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flat_shift_on_a_line_uses_the_inclusive_window() {
        // Points 0, 1, 2 with bandwidth 1: from 0 the window is {0, 1}
        // (mean 0.5), from 0.5 still {0, 1}: converged at 0.5, strength 2.
        let pts = [[0.0], [1.0], [2.0]];
        let index = PointIndex::new(&pts).unwrap();
        let ms = MeanShift::new(1.0);
        let c = ms.shift_seed(&index, [0.0], true);
        assert_eq!(c.center, [0.5]);
        assert_eq!(c.strength, 2);
        assert_eq!(c.iterations, 1);
        // From 1 the window is all three points (distance exactly 1 counts).
        let c = ms.shift_seed(&index, [1.0], true);
        assert_eq!((c.center, c.strength, c.iterations), ([1.0], 3, 0));
        // Far from every point: no window, strength 0.
        assert_eq!(ms.shift_seed(&index, [10.0], true).strength, 0);
    }

    #[test]
    fn max_iter_zero_stops_after_one_move() {
        let pts = [[0.0], [1.0], [2.0], [3.0]];
        let index = PointIndex::new(&pts).unwrap();
        let ms = MeanShift {
            max_iter: 0,
            ..MeanShift::new(1.0)
        };
        // One move from 0 to mean{0, 1} = 0.5, then stop.
        let c = ms.shift_seed(&index, [0.0], true);
        assert_eq!((c.center, c.iterations), ([0.5], 0));
    }

    #[test]
    fn gaussian_shift_of_a_symmetric_pair_lands_in_the_middle() {
        let pts = [[-0.5, 0.0], [0.5, 0.0]];
        let index = PointIndex::new(&pts).unwrap();
        let ms = MeanShift {
            kernel: Kernel::Gaussian,
            ..MeanShift::new(1.0)
        };
        // For points at -a, a the shift is y -> a tanh(a y / bw^2), here
        // y -> 0.5 tanh(0.5 y): about 0.25 y per step toward the origin, so it
        // stops within 1e-3 of it.
        let c = ms.shift_seed(&index, [0.5, 0.0], true);
        assert!(
            c.center[0].abs() < 1e-3 && c.center[0] > 0.0,
            "{:?}",
            c.center
        );
        assert_eq!(c.center[1], 0.0);
        assert!(c.iterations >= 4, "{}", c.iterations);
        assert_eq!(c.strength, 2);
    }

    #[test]
    fn validation_names_the_field() {
        assert!(matches!(
            MeanShift::new(0.0).validate(),
            Err(VoteError::InvalidBandwidth(_))
        ));
        assert!(matches!(
            MeanShift::new(f64::NAN).validate(),
            Err(VoteError::InvalidBandwidth(_))
        ));
        let bad = MeanShift {
            gaussian_cutoff: 0.5,
            ..MeanShift::default()
        };
        assert!(matches!(
            bad.validate(),
            Err(VoteError::InvalidConfig {
                field: "gaussian_cutoff",
                ..
            })
        ));
        assert!(MeanShift::default().validate().is_ok());
    }
}
