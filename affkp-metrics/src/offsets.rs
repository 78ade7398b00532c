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

use affkp_core::Affordance;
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

/// Whether a network's offsets put each region's kp2 on the right side of
/// its kp1: per class, the share of points whose predicted `kp1 -> kp2`
/// vector (`offset_2 - offset_1`) has a positive dot product with the true
/// one.
///
/// The two first keypoints of a region name its orientation (the design's
/// conventions: a blade's spine then its edge, a handle's free end then its
/// junction, a head's back then its striking face), and the frame built
/// from them turns with them. NMSE and PCK average a wrong side in with
/// every other error; this share isolates it: 50 % is a coin toss, 100 % an
/// orientation learned. Only regions whose symmetry does not let kp1 and
/// kp2 swap have a side to get right; the caller leaves the others out.
///
/// ```
/// use affkp_core::Affordance;
/// use affkp_metrics::PairDirection;
/// let mut d = PairDirection::new();
/// // A blade whose edge lies 2 cm along +y from its spine: one point
/// // gets it, one points the other way, one has no separation at all.
/// d.add(Affordance::Cut, [0.0, 0.02, 0.0], [0.001, 0.012, 0.0]).unwrap();
/// d.add(Affordance::Cut, [0.0, 0.02, 0.0], [0.0, -0.01, 0.0]).unwrap();
/// d.add(Affordance::Cut, [0.0, 0.02, 0.0], [0.0, 0.0, 0.0]).unwrap();
/// let cut = d.class(Affordance::Cut).unwrap();
/// assert_eq!((cut.points, cut.right), (3, 1));
/// assert!((cut.right_percent() - 100.0 / 3.0).abs() < 1e-9);
/// // The mean predicted separation along the true direction: (1.2 - 1 + 0) / 3 cm.
/// assert!((cut.projected_mean_m() - 0.002 / 3.0).abs() < 1e-12);
/// assert!(d.class(Affordance::Grasp).is_none());
/// ```
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PairDirection {
    /// Per class in [`Affordance::FOREGROUND`] order.
    classes: [PairDirectionClass; 6],
}

/// One class of a [`PairDirection`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PairDirectionClass {
    /// Points added.
    pub points: u64,
    /// Points whose predicted `kp1 -> kp2` has a positive dot product with
    /// the true one (a zero prediction is not right).
    pub right: u64,
    /// Sum over the points of the predicted vector's projection on the
    /// true direction, metres.
    pub projected_sum_m: f64,
    /// Sum over the points of the true vector's length, metres.
    pub true_sum_m: f64,
}

impl PairDirectionClass {
    /// The share of points right, percent (0 when no point was added).
    pub fn right_percent(&self) -> f64 {
        if self.points == 0 {
            0.0
        } else {
            100.0 * self.right as f64 / self.points as f64
        }
    }

    /// The mean predicted separation along the true direction, metres
    /// (negative: the wrong side on average; 0 when empty).
    pub fn projected_mean_m(&self) -> f64 {
        self.projected_sum_m / self.points.max(1) as f64
    }

    /// The mean true separation, metres (0 when empty).
    pub fn true_mean_m(&self) -> f64 {
        self.true_sum_m / self.points.max(1) as f64
    }
}

impl PairDirection {
    /// An empty accumulator.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds one point of a region of `affordance`: the true `kp2 - kp1`
    /// and the predicted `offset_2 - offset_1` (metres, one frame). A true
    /// vector of zero length has no direction and is not added.
    ///
    /// # Errors
    /// [`MetricsError::InvalidParameter`] for the background or a
    /// non-finite coordinate (nothing is added).
    pub fn add(
        &mut self,
        affordance: Affordance,
        truth: [f64; 3],
        predicted: [f64; 3],
    ) -> Result<()> {
        let Some(k) = Affordance::FOREGROUND.iter().position(|&a| a == affordance) else {
            return Err(MetricsError::InvalidParameter {
                name: "affordance",
                why: "the background has no keypoints".into(),
            });
        };
        if truth.iter().chain(&predicted).any(|v| !v.is_finite()) {
            return Err(MetricsError::InvalidParameter {
                name: "pair",
                why: format!("non-finite kp1 -> kp2 pair {truth:?} / {predicted:?}"),
            });
        }
        let len = (truth[0] * truth[0] + truth[1] * truth[1] + truth[2] * truth[2]).sqrt();
        if len == 0.0 {
            return Ok(());
        }
        let dot: f64 = (0..3).map(|a| truth[a] * predicted[a]).sum();
        let c = &mut self.classes[k];
        c.points += 1;
        c.right += u64::from(dot > 0.0);
        c.projected_sum_m += dot / len;
        c.true_sum_m += len;
        Ok(())
    }

    /// Adds every point of another accumulator.
    pub fn merge(&mut self, other: &PairDirection) {
        for (a, b) in self.classes.iter_mut().zip(&other.classes) {
            a.points += b.points;
            a.right += b.right;
            a.projected_sum_m += b.projected_sum_m;
            a.true_sum_m += b.true_sum_m;
        }
    }

    /// Points added, all classes.
    pub fn count(&self) -> u64 {
        self.classes.iter().map(|c| c.points).sum()
    }

    /// The counts of `affordance`, `None` for the background or a class
    /// with no point added.
    pub fn class(&self, affordance: Affordance) -> Option<PairDirectionClass> {
        Affordance::FOREGROUND
            .iter()
            .position(|&a| a == affordance)
            .map(|k| self.classes[k])
            .filter(|c| c.points > 0)
    }

    /// The share right per class, percent, in [`Affordance::FOREGROUND`]
    /// order (`None` where no point was added).
    pub fn right_percent(&self) -> [Option<f64>; 6] {
        std::array::from_fn(|k| {
            let c = self.classes[k];
            (c.points > 0).then(|| c.right_percent())
        })
    }
}
