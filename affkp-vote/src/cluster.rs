//! Clustering with the same centres, order and labels as scikit-learn's
//! `sklearn.cluster.MeanShift` (`sklearn/cluster/_mean_shift.py`, `fit`).
//!
//! The rules, as `_mean_shift.py` has them: every seed is shifted with the flat
//! kernel and an inclusive window; its strength is the size of its last
//! window; seeds with no point in their first window are dropped; identical
//! centres merge (the later seed's strength wins, as in a dict); centres are
//! sorted by strength, ties by larger coordinates (lexicographically), and
//! greedily suppressed within one bandwidth (inclusive); every point is
//! labelled with its nearest centre, or left unlabelled beyond one bandwidth
//! when `cluster_all` is false.

use std::cmp::Ordering;

use rayon::prelude::*;

use crate::error::{Result, VoteError};
use crate::meanshift::{MeanShift, check_finite};
use crate::seeding::{BitsKey, FastMap, bin_seeds, densest_bin_seeds};
use crate::tree::{LINEAR_SCAN_MAX, PointIndex};

/// The result of [`MeanShift::fit`]: scikit-learn's `cluster_centers_` and
/// `labels_`, plus the strengths that ordered the centres.
#[derive(Clone, Debug, PartialEq)]
pub struct Clustering<const D: usize> {
    /// Cluster centres, strongest first (scikit-learn's `cluster_centers_`).
    pub centers: Vec<[f64; D]>,
    /// Strength of each centre: the number of points in its seed's last
    /// window (flat kernel) or within one bandwidth of it (Gaussian).
    pub strengths: Vec<usize>,
    /// Per point, the index of its centre; `None` for a point farther than
    /// one bandwidth from every centre when `cluster_all` is false
    /// (scikit-learn writes -1).
    pub labels: Vec<Option<usize>>,
    /// The largest number of completed iterations of any seed
    /// (scikit-learn's `n_iter_`).
    pub iterations: usize,
}

impl<const D: usize> Clustering<D> {
    /// Number of points labelled with each centre.
    pub fn sizes(&self) -> Vec<usize> {
        let mut sizes = vec![0; self.centers.len()];
        for l in self.labels.iter().flatten() {
            sizes[*l] += 1;
        }
        sizes
    }
}

impl MeanShift {
    /// Clusters `points` like `sklearn.cluster.MeanShift(bandwidth,
    /// bin_seeding, min_bin_freq, cluster_all, max_iter).fit(points)` with the
    /// flat kernel: the same centres (to rounding), in the same order, and
    /// the same labels. Seeds are every point, or with `bin_seeding` the
    /// bins of [`crate::bin_seeds`] (only the densest `max_seeds` when set,
    /// which scikit-learn lacks). With the Gaussian kernel the same
    /// post-processing runs on the Gaussian modes.
    ///
    /// Ties between equally near centres in labelling go to the lower centre
    /// index (scikit-learn leaves them to its tree).
    ///
    /// ```
    /// use affkp_vote::MeanShift;
    /// let pts = [[0.0, 0.0, 0.0], [0.5, 0.0, 0.0], [10.0, 0.0, 0.0], [10.5, 0.0, 0.0], [10.0, 0.5, 0.0]];
    /// let c = MeanShift::new(1.0).fit(&pts).unwrap();
    /// assert_eq!(c.centers.len(), 2);
    /// assert_eq!(c.strengths, vec![3, 2]);
    /// assert_eq!(c.labels, vec![Some(1), Some(1), Some(0), Some(0), Some(0)]);
    /// ```
    ///
    /// # Errors
    /// Invalid parameters (see [`MeanShift::validate`]),
    /// [`VoteError::EmptyInput`], [`VoteError::NonFinite`] for a NaN or
    /// infinite point, [`VoteError::NoPointNearSeeds`].
    pub fn fit<const D: usize>(&self, points: &[[f64; D]]) -> Result<Clustering<D>> {
        self.validate()?;
        check_finite("points", points)?;
        let seeds = self.seeds(points);
        self.fit_with_seeds(points, &seeds)
    }

    /// The seeds [`MeanShift::fit`] uses for `points`.
    pub(crate) fn seeds<const D: usize>(&self, points: &[[f64; D]]) -> Vec<[f64; D]> {
        match (self.bin_seeding, self.max_seeds) {
            (false, _) => points.to_vec(),
            (true, None) => bin_seeds(points, self.bandwidth_m, self.min_bin_freq),
            (true, Some(k)) => densest_bin_seeds(points, self.bandwidth_m, self.min_bin_freq, k),
        }
    }

    /// [`MeanShift::fit`] from the given seeds (scikit-learn's `seeds=`).
    ///
    /// # Errors
    /// As [`MeanShift::fit`]; also [`VoteError::EmptyInput`] and
    /// [`VoteError::NonFinite`] for the seeds.
    pub fn fit_with_seeds<const D: usize>(
        &self,
        points: &[[f64; D]],
        seeds: &[[f64; D]],
    ) -> Result<Clustering<D>> {
        self.validate()?;
        check_finite("points", points)?;
        check_finite("seeds", seeds)?;
        if points.is_empty() {
            return Err(VoteError::EmptyInput { what: "points" });
        }
        if seeds.is_empty() {
            return Err(VoteError::EmptyInput { what: "seeds" });
        }
        // A small set with few seeds is cheaper to scan than to search.
        let index = if points.len() <= LINEAR_SCAN_MAX
            && seeds.len().saturating_mul(points.len()) <= 1 << 20
        {
            PointIndex::linear(points)?
        } else {
            PointIndex::new(points)?
        };
        let results = self.converge_all(&index, seeds);
        let iterations = results.iter().map(|r| r.iterations).max().unwrap_or(0);

        // Identical centres merge. Seeds that end on the same window have the
        // same mean in scikit-learn (numpy sums the window in tree order);
        // our tree visits windows in query-dependent order, so the window's
        // set (strength and hash) decides identity, then the bits.
        let mut by_window: FastMap<(usize, u64), [f64; D]> = FastMap::default();
        let mut slot: FastMap<BitsKey<D>, usize> = FastMap::default();
        let mut entries: Vec<([f64; D], usize)> = Vec::new();
        for r in results.iter().filter(|r| r.strength > 0) {
            let c = *by_window
                .entry((r.strength, r.window_hash))
                .or_insert(r.center);
            let bits = BitsKey::of(&c);
            match slot.get(&bits) {
                Some(&e) => entries[e].1 = r.strength,
                None => {
                    slot.insert(bits, entries.len());
                    entries.push((c, r.strength));
                }
            }
        }
        if entries.is_empty() {
            return Err(VoteError::NoPointNearSeeds {
                bandwidth: self.bandwidth_m,
            });
        }
        sort_by_strength(&mut entries);
        let sorted: Vec<[f64; D]> = entries.iter().map(|e| e.0).collect();
        let keep = suppress(&sorted, self.bandwidth_m)?;
        let (centers, strengths): (Vec<_>, Vec<_>) = entries
            .into_iter()
            .zip(&keep)
            .filter(|(_, k)| **k)
            .map(|(e, _)| e)
            .unzip();
        let labels = self.label(points, &centers)?;
        Ok(Clustering {
            centers,
            strengths,
            labels,
            iterations,
        })
    }

    /// Nearest-centre labels (scikit-learn: `NearestNeighbors(n_neighbors=1)`
    /// on the centres; `distance <= bandwidth` when `cluster_all` is false).
    fn label<const D: usize>(
        &self,
        points: &[[f64; D]],
        centers: &[[f64; D]],
    ) -> Result<Vec<Option<usize>>> {
        // A few centres are faster to scan than to search.
        let index = if centers.len() <= 32 {
            PointIndex::linear(centers)?
        } else {
            PointIndex::new(centers)?
        };
        let bw = self.bandwidth_m;
        let cluster_all = self.cluster_all;
        Ok(points
            .par_iter()
            .map(|p| {
                let (j, d2) = index.nearest(p);
                (cluster_all || d2.sqrt() <= bw).then_some(j)
            })
            .collect())
    }
}

/// scikit-learn's `sorted(..., key=lambda tup: (tup[1], tup[0]), reverse=True)`:
/// strength descending, then the centre's coordinates descending,
/// lexicographically (all finite, so `partial_cmp` is total here).
fn sort_by_strength<const D: usize>(entries: &mut [([f64; D], usize)]) {
    entries.sort_by(|a, b| {
        b.1.cmp(&a.1).then_with(|| {
            for k in 0..D {
                match b.0[k].partial_cmp(&a.0[k]) {
                    Some(Ordering::Equal) | None => continue,
                    Some(o) => return o,
                }
            }
            Ordering::Equal
        })
    });
}

/// Greedy suppression in order: a kept centre removes every centre within one
/// bandwidth (inclusive) of it.
fn suppress<const D: usize>(sorted: &[[f64; D]], bandwidth: f64) -> Result<Vec<bool>> {
    let index = PointIndex::new(sorted)?;
    let mut unique = vec![true; sorted.len()];
    for i in 0..sorted.len() {
        if unique[i] {
            index.for_each_within(&sorted[i], bandwidth * bandwidth, |j, _| unique[j] = false);
            unique[i] = true;
        }
    }
    Ok(unique)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sort_prefers_strength_then_larger_coordinates() {
        let mut e = vec![
            ([0.0, 5.0], 2),
            ([1.0, -1.0], 2),
            ([0.0, 6.0], 2),
            ([-3.0, 0.0], 3),
        ];
        sort_by_strength(&mut e);
        let order: Vec<[f64; 2]> = e.iter().map(|x| x.0).collect();
        assert_eq!(
            order,
            vec![[-3.0, 0.0], [1.0, -1.0], [0.0, 6.0], [0.0, 5.0]]
        );
    }

    #[test]
    fn suppression_is_greedy_and_inclusive() {
        // 0 removes 1 (distance exactly 1); 2 survives (distance 2 from 0),
        // although it is within 1 of the removed 1.
        let keep = suppress(&[[0.0], [1.0], [2.0], [2.5]], 1.0).unwrap();
        assert_eq!(keep, vec![true, false, true, false]);
    }
}
