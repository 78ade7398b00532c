//! How long a network's keypoint offsets come out against the true ones:
//! the mean predicted length per bin of true length.
//!
//! NMSE and PCK say how far the voted keypoints lie from the truth, not
//! why. A regressor that cannot tell where on a long part a point lies
//! answers with a typical offset, and its votes for a far keypoint fall
//! short: the quadruplet shrinks toward its centre. Binning every
//! `(true, predicted)` offset pair by the true length shows it directly:
//! a calibrated network's predicted means follow the true ones, a
//! shrinking one's level off.

use serde::{Deserialize, Serialize};

use crate::error::{MetricsError, Result};

/// One bin of an [`OffsetCalibration`]: the offset pairs whose true length
/// lies in `[from_m, to_m)` (the last bin is open-ended: `to_m` is `None`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct OffsetBin {
    /// Lower edge, metres.
    pub from_m: f64,
    /// Upper edge, metres; `None` for the last bin.
    pub to_m: Option<f64>,
    /// Offset pairs in the bin.
    pub count: u64,
    /// Mean true length, metres (`None` when empty).
    pub true_mean_m: Option<f64>,
    /// Mean predicted length, metres (`None` when empty).
    pub predicted_mean_m: Option<f64>,
    /// Mean distance between the predicted and the true offset, metres
    /// (`None` when empty).
    pub error_mean_m: Option<f64>,
}

/// An accumulator of `(true, predicted)` keypoint offsets binned by the true
/// offset's length.
///
/// ```
/// use affkp_metrics::OffsetCalibration;
/// let mut c = OffsetCalibration::new(0.04, 3).unwrap();
/// c.add([0.02, 0.0, 0.0], [0.02, 0.0, 0.0]).unwrap(); // bin 0, exact
/// c.add([0.0, 0.10, 0.0], [0.0, 0.06, 0.0]).unwrap(); // bin 2 (8 cm and up), short
/// let bins = c.bins();
/// assert_eq!(bins[0].count, 1);
/// assert_eq!(bins[1].count, 0);
/// assert!((bins[2].predicted_mean_m.unwrap() - 0.06).abs() < 1e-12);
/// assert!((bins[2].error_mean_m.unwrap() - 0.04).abs() < 1e-12);
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct OffsetCalibration {
    bin_m: f64,
    /// Per bin: count, sums of true length, predicted length and error.
    sums: Vec<(u64, f64, f64, f64)>,
}

/// Most bins an [`OffsetCalibration`] keeps.
pub const MAX_OFFSET_BINS: usize = 1024;

/// Eight bins of 4 cm (the last from 28 cm on): the default, which spans
/// the tabletop tools' offsets (a point to its region's far keypoint is
/// rarely beyond 30 cm).
impl Default for OffsetCalibration {
    fn default() -> Self {
        OffsetCalibration {
            bin_m: 0.04,
            sums: vec![(0, 0.0, 0.0, 0.0); 8],
        }
    }
}

impl OffsetCalibration {
    /// `bins` bins of width `bin_m` metres from 0, the last open-ended.
    ///
    /// # Errors
    /// [`MetricsError::InvalidParameter`] for a width that is not finite and
    /// positive, or a bin count outside `1..=MAX_OFFSET_BINS`.
    pub fn new(bin_m: f64, bins: usize) -> Result<Self> {
        if !(bin_m.is_finite() && bin_m > 0.0) {
            return Err(MetricsError::InvalidParameter {
                name: "bin_m",
                why: format!("{bin_m} is not a finite positive width"),
            });
        }
        if !(1..=MAX_OFFSET_BINS).contains(&bins) {
            return Err(MetricsError::InvalidParameter {
                name: "bins",
                why: format!("{bins} is not in 1..={MAX_OFFSET_BINS}"),
            });
        }
        Ok(OffsetCalibration {
            bin_m,
            sums: vec![(0, 0.0, 0.0, 0.0); bins],
        })
    }

    /// Adds one pair: the true offset and the predicted one (metres, any
    /// frame, the same for both).
    ///
    /// # Errors
    /// [`MetricsError::InvalidParameter`] for a non-finite coordinate (the
    /// pair is not added).
    pub fn add(&mut self, truth: [f64; 3], predicted: [f64; 3]) -> Result<()> {
        if truth.iter().chain(&predicted).any(|v| !v.is_finite()) {
            return Err(MetricsError::InvalidParameter {
                name: "offset",
                why: format!("non-finite offset pair {truth:?} / {predicted:?}"),
            });
        }
        let norm = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        let t = norm(truth);
        let p = norm(predicted);
        let e = norm(std::array::from_fn(|k| predicted[k] - truth[k]));
        let last = self.sums.len() - 1;
        // Finite and >= 0, so the cast saturates at most; then nudged so
        // that the bin's documented edges, `k * bin_m`, hold exactly (the
        // quotient can round across one).
        let mut k = (t / self.bin_m).floor() as usize;
        if k > 0 && t < k as f64 * self.bin_m {
            k -= 1;
        } else if t >= (k + 1) as f64 * self.bin_m {
            k += 1;
        }
        let k = k.min(last);
        let s = &mut self.sums[k];
        s.0 += 1;
        s.1 += t;
        s.2 += p;
        s.3 += e;
        Ok(())
    }

    /// Adds every pair of another calibration with the same bins.
    ///
    /// # Errors
    /// [`MetricsError::InvalidParameter`] when the bins differ.
    pub fn merge(&mut self, other: &OffsetCalibration) -> Result<()> {
        if other.bin_m != self.bin_m || other.sums.len() != self.sums.len() {
            return Err(MetricsError::InvalidParameter {
                name: "other",
                why: "calibrations of different bins".into(),
            });
        }
        for (a, b) in self.sums.iter_mut().zip(&other.sums) {
            a.0 += b.0;
            a.1 += b.1;
            a.2 += b.2;
            a.3 += b.3;
        }
        Ok(())
    }

    /// Pairs added.
    pub fn count(&self) -> u64 {
        self.sums.iter().map(|s| s.0).sum()
    }

    /// The bins, shortest first.
    pub fn bins(&self) -> Vec<OffsetBin> {
        let last = self.sums.len() - 1;
        self.sums
            .iter()
            .enumerate()
            .map(|(k, &(n, t, p, e))| {
                let mean = |sum: f64| (n > 0).then(|| sum / n as f64);
                OffsetBin {
                    from_m: k as f64 * self.bin_m,
                    to_m: (k < last).then(|| (k + 1) as f64 * self.bin_m),
                    count: n,
                    true_mean_m: mean(t),
                    predicted_mean_m: mean(p),
                    error_mean_m: mean(e),
                }
            })
            .collect()
    }
}
