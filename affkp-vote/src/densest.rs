//! The PVN3D-style densest mode of a set of votes, and the multi-mode
//! variant that peels modes off one by one.
//!
//! PVN3D's `MeanShiftTorch.fit` (`pvn3d/lib/utils/meanshift_pytorch.py`)
//! shifts every vote toward the original votes (Gaussian kernel, stop at a
//! move below `1e-3 * bandwidth` or after 300 iterations) and answers one
//! converged position with its inliers. Here, as the affkp issue states it,
//! the answer is the converged position with the most votes within one
//! bandwidth of it, and its inliers are those votes. (PVN3D's code counts
//! the neighbours of the *original* vote instead and returns that vote's
//! converged position; both agree on a clean mode.) PVN3D stops all votes
//! together when the largest move is small; here each seed stops on its
//! own move, which is the same fixed-point condition per seed. FFB6D's
//! several-instance voting peels modes off one by one; [`MeanShift::modes`]
//! does that with this non-blurring shift.

use std::cmp::Ordering;

use rayon::prelude::*;

use crate::error::{Result, VoteError};
use crate::meanshift::{Kernel, MeanShift, check_finite};
use crate::tree::PointIndex;

/// A mode of a set of votes.
#[derive(Clone, Debug, PartialEq)]
pub struct Mode<const D: usize> {
    /// The converged position.
    pub center: [f64; D],
    /// Indices of the votes within one bandwidth of `center` (inclusive),
    /// ascending.
    pub inliers: Vec<usize>,
}

impl MeanShift {
    /// The densest mode of `votes`: every seed (every vote, or the bins with
    /// `bin_seeding`, the densest `max_seeds` of them when set) is shifted
    /// with this kernel toward the original votes; the converged position
    /// with the most votes within one bandwidth wins (ties: larger
    /// coordinates first, as [`MeanShift::fit`] orders centres).
    ///
    /// ```
    /// use affkp_vote::{Kernel, MeanShift};
    /// let votes = [[0.0, 0.0, 0.0], [0.01, 0.0, 0.0], [0.0, 0.01, 0.0], [0.5, 0.5, 0.5]];
    /// let ms = MeanShift { kernel: Kernel::Gaussian, ..MeanShift::new(0.02) };
    /// let mode = ms.densest_mode(&votes).unwrap();
    /// assert_eq!(mode.inliers, vec![0, 1, 2]);
    /// assert!((mode.center[0] - 0.01 / 3.0).abs() < 1e-4);
    /// ```
    ///
    /// # Errors
    /// Invalid parameters, [`VoteError::EmptyInput`] for no votes,
    /// [`VoteError::NonFinite`] for a NaN or infinite vote.
    pub fn densest_mode<const D: usize>(&self, votes: &[[f64; D]]) -> Result<Mode<D>> {
        self.validate()?;
        check_finite("votes", votes)?;
        let index = PointIndex::for_wide_windows(votes)?;
        Ok(self.densest_in(&index))
    }

    /// Several modes, peeled off one by one: find the densest mode, remove
    /// its inliers, repeat on the rest; stop after `max_modes` modes, or when
    /// the next mode would have fewer than `min_inliers` inliers. Inlier
    /// indices refer to `votes`.
    ///
    /// ```
    /// use affkp_vote::MeanShift;
    /// let votes = [[0.0], [0.001], [0.002], [1.0], [1.001], [5.0]];
    /// let modes = MeanShift::new(0.01).modes(&votes, 5, 2).unwrap();
    /// assert_eq!(modes.len(), 2);
    /// assert_eq!(modes[0].inliers, vec![0, 1, 2]);
    /// assert_eq!(modes[1].inliers, vec![3, 4]);
    /// ```
    ///
    /// # Errors
    /// As [`MeanShift::densest_mode`].
    pub fn modes<const D: usize>(
        &self,
        votes: &[[f64; D]],
        max_modes: usize,
        min_inliers: usize,
    ) -> Result<Vec<Mode<D>>> {
        self.validate()?;
        check_finite("votes", votes)?;
        if votes.is_empty() {
            return Err(VoteError::EmptyInput { what: "votes" });
        }
        let mut remaining: Vec<usize> = (0..votes.len()).collect();
        let mut modes = Vec::new();
        while modes.len() < max_modes && !remaining.is_empty() && remaining.len() >= min_inliers {
            let subset: Vec<[f64; D]> = remaining.iter().map(|&i| votes[i]).collect();
            let index = PointIndex::for_wide_windows(&subset)?;
            let mode = self.densest_in(&index);
            if mode.inliers.len() < min_inliers.max(1) {
                break;
            }
            let mut taken = vec![false; remaining.len()];
            for &k in &mode.inliers {
                taken[k] = true;
            }
            let inliers: Vec<usize> = mode.inliers.iter().map(|&k| remaining[k]).collect();
            remaining = remaining
                .into_iter()
                .zip(taken)
                .filter(|(_, t)| !t)
                .map(|(i, _)| i)
                .collect();
            modes.push(Mode {
                center: mode.center,
                inliers,
            });
        }
        Ok(modes)
    }

    /// The densest mode over an index (parameters already validated).
    pub(crate) fn densest_in<const D: usize>(&self, index: &PointIndex<'_, D>) -> Mode<D> {
        let seeds = self.seeds(index.points());
        let bw2 = self.bandwidth_m * self.bandwidth_m;
        let candidates: Vec<([f64; D], usize)> = seeds
            .par_iter()
            .map(|s| {
                let c = self.shift_seed(index, *s, false);
                let support = match self.kernel {
                    // The Gaussian shift already counts around its end point.
                    Kernel::Gaussian => c.strength,
                    Kernel::Flat => index.sum_within_expecting(&c.center, bw2, c.strength).1,
                };
                (c.center, support)
            })
            .collect();
        // Seeds start on or near votes, so at least one candidate exists.
        let best = candidates
            .iter()
            .max_by(|a, b| {
                a.1.cmp(&b.1).then_with(|| {
                    for k in 0..D {
                        match a.0[k].partial_cmp(&b.0[k]) {
                            Some(Ordering::Equal) | None => continue,
                            Some(o) => return o,
                        }
                    }
                    Ordering::Equal
                })
            })
            .map(|c| c.0)
            .unwrap_or(index.points()[0]);
        let mut inliers = Vec::new();
        index.for_each_within(&best, bw2, |i, _| inliers.push(i));
        inliers.sort_unstable();
        Mode {
            center: best,
            inliers,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tree_and_scan_find_the_same_mode() {
        // A deterministic spiral of votes with a dense knot near the origin.
        let votes: Vec<[f64; 3]> = (0..3000)
            .map(|i| {
                let t = i as f64 * 0.01;
                let r = if i % 3 == 0 { 0.002 } else { 0.05 + 0.01 * t };
                [r * t.cos(), r * t.sin(), 0.001 * (i % 7) as f64]
            })
            .collect();
        for kernel in [Kernel::Flat, Kernel::Gaussian] {
            let ms = MeanShift {
                kernel,
                bin_seeding: true,
                max_seeds: Some(6),
                ..MeanShift::new(0.01)
            };
            let tree = PointIndex::new(&votes).unwrap();
            let scan = PointIndex::linear(&votes).unwrap();
            let (a, b) = (ms.densest_in(&tree), ms.densest_in(&scan));
            assert_eq!(a.inliers, b.inliers, "{kernel:?}");
            assert!(a.inliers.len() >= 1000, "{}", a.inliers.len());
            for k in 0..3 {
                assert!((a.center[k] - b.center[k]).abs() < 1e-12, "{kernel:?}");
            }
        }
    }
}
