//! The side head's targets and its use at inference: which end of a
//! keypoint pair a point lies nearer ([`FakpConfig::side_head`]).
//!
//! A region's four keypoints form two pairs, kp1 / kp2 and kp3 / kp4. For
//! some classes both ends of a pair are named by the part (a blade's spine
//! kp1 and edge kp2, a hammer's back kp1 and face kp2, a handle's free end
//! kp1 and junction kp2), and getting them the wrong way round moves two
//! keypoints by the whole pair's length. The offsets learn that order
//! last where the cue lies inside one label (a blade's bevel, a hammer's
//! claw): the side head learns it as a per-point classification, "is this
//! point nearer the pair's second keypoint?", which is what a segmentation
//! network learns well, and [`orient_regions`] orders each voted region's
//! pairs by the head's verdict over its points.
//!
//! [`FakpConfig::side_head`]: crate::FakpConfig::side_head

use affkp_core::Region;
use affkp_core::{Affordance, Symmetry};
use affkp_vote::{PointClasses, VoteConfig, vote};
use ndarray::{Array2, ArrayView2};

use crate::error::{ModelError, Result};
use crate::input::{NUM_CLASSES, Prediction};

/// Points whose distances to a pair's two keypoints differ by less than
/// this share of the pair's length are left out of the side loss: on a
/// pair's perpendicular bisector neither answer is right.
pub const SIDE_MARGIN: f32 = 0.1;

/// The pairs of a class, `[kp1 / kp2, kp3 / kp4]`, whose two ends the
/// keypoint conventions name by the part (see `affkp_core::Keypoints`):
/// grasp's free end and junction, cut's spine and edge and its blade's two
/// ends, scoop's handle end of the long diameter, pound's back and face and
/// its handle side, wrap-grasp's top and base. The other pairs are ordered
/// by handedness (contacts across a handle or a bowl, a rim's diameters, a
/// body's width across the line of sight), which a mirror exchanges: no
/// side there.
///
/// ```
/// use affkp_core::Affordance;
/// use affkp_model::sided_pairs;
/// assert_eq!(sided_pairs(Affordance::Cut), [true, true]);
/// assert_eq!(sided_pairs(Affordance::Contain), [false, false]);
/// ```
pub const fn sided_pairs(affordance: Affordance) -> [bool; 2] {
    match affordance {
        Affordance::Grasp | Affordance::Scoop => [true, false],
        Affordance::Cut | Affordance::Pound => [true, true],
        Affordance::WrapGrasp => [false, true],
        Affordance::Contain | Affordance::Background => [false, false],
    }
}

/// The side head's targets for one point: `(targets, weights)` per pair,
/// target 1 when the point is nearer the pair's second keypoint, weight 1
/// where the pair is sided for the point's class ([`sided_pairs`]), the
/// region's symmetry does not let the pair swap (a mallet's two faces),
/// and the point is not within [`SIDE_MARGIN`] of the pair's middle.
///
/// `offsets` is the point's `[4, 3]` true offsets (`kp_j - x`), row-major;
/// `label` its class id.
///
/// ```
/// use affkp_core::{Affordance, Symmetry};
/// use affkp_model::side_targets;
///
/// // A cut point 1 cm from kp2 and 3 cm from kp1; kp3 / kp4 equidistant.
/// let off = [-0.03, 0.0, 0.0, 0.01, 0.0, 0.0, 0.0, 0.05, 0.0, 0.0, -0.05, 0.0_f32];
/// let (t, w) = side_targets(&off, Affordance::Cut.id(), Symmetry::None);
/// assert_eq!(t, [1.0, 0.0]);
/// assert_eq!(w, [1.0, 0.0]); // kp3 / kp4: on the pair's middle
/// ```
pub fn side_targets(offsets: &[f32], label: u8, symmetry: Symmetry) -> ([f32; 2], [f32; 2]) {
    let mut t = [0.0; 2];
    let mut w = [0.0; 2];
    let Ok(class) = Affordance::from_id(label) else {
        return (t, w);
    };
    if offsets.len() != 12 || offsets.iter().any(|v| !v.is_finite()) {
        return (t, w);
    }
    let sided = sided_pairs(class);
    let swaps = match symmetry {
        Symmetry::None => [false, false],
        Symmetry::Swap12 => [true, false],
        Symmetry::Swap34 => [false, true],
        Symmetry::Both => [true, true],
    };
    let norm = |j: usize| {
        let v = &offsets[j * 3..j * 3 + 3];
        (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
    };
    for k in 0..2 {
        if !sided[k] || swaps[k] {
            continue;
        }
        let (a, b) = (2 * k, 2 * k + 1);
        let length = (0..3)
            .map(|x| (offsets[a * 3 + x] - offsets[b * 3 + x]).powi(2))
            .sum::<f32>()
            .sqrt();
        let (da, db) = (norm(a), norm(b));
        if length > 0.0 && (da - db).abs() > SIDE_MARGIN * length {
            t[k] = if db < da { 1.0 } else { 0.0 };
            w[k] = 1.0;
        }
    }
    (t, w)
}

/// A prediction's regions: affkp-vote's `vote` on its probabilities and
/// offsets for the cloud `points` `[N, 3]` it was made on, then, for a
/// network with a side head ([`Prediction::sides`]), [`orient_regions`]:
/// the two steps in the order every consumer of a prediction (a pipeline,
/// an evaluation) needs them.
///
/// ```
/// use affkp_core::Affordance;
/// use affkp_model::{Prediction, vote_prediction};
/// use affkp_vote::VoteConfig;
/// use ndarray::{Array2, Array3};
///
/// // 20 grasp points on a line, each voting the same four keypoints.
/// let points = Array2::from_shape_fn((20, 3), |(i, a)| [i as f32 * 0.005, 0.0, 0.5][a]);
/// let mut probabilities = Array2::zeros((20, 7));
/// probabilities.column_mut(Affordance::Grasp.index()).fill(1.0);
/// let kp = [[0.0, 0.0, 0.5], [0.1, 0.0, 0.5], [0.05, -0.01, 0.5], [0.05, 0.01, 0.5]];
/// let offsets = Array3::from_shape_fn((20, 4, 3), |(i, j, a)| kp[j][a] - points[[i, a]]);
/// let prediction = Prediction { probabilities, offsets, sides: None };
/// let regions = vote_prediction(points.view(), &prediction, &VoteConfig::default())?;
/// assert_eq!(regions.len(), 1);
/// assert!((regions[0].keypoints.0[1].x - 0.1).abs() < 1e-5);
/// # Ok::<(), affkp_model::ModelError>(())
/// ```
///
/// # Errors
/// [`ModelError::Vote`] from voting (shapes, a bad config);
/// [`ModelError::ShapeMismatch`] from [`orient_regions`].
pub fn vote_prediction(
    points: ArrayView2<'_, f32>,
    prediction: &Prediction,
    config: &VoteConfig,
) -> Result<Vec<Region>> {
    let mut regions = vote(
        points,
        PointClasses::Probabilities(prediction.probabilities.view()),
        prediction.offsets.view(),
        config,
    )?;
    if let Some(sides) = &prediction.sides {
        orient_regions(&mut regions, points, sides)?;
    }
    Ok(regions)
}

/// Orients voted regions by the side head: for each region of a class
/// with sided pairs ([`sided_pairs`]) and each such pair, its member
/// points vote, weighted by the head's confidence `|p - 1/2|`, on whether
/// the head's "nearer the pair's second keypoint" agrees with where the
/// point lies against the voted keypoints; where the weighted majority
/// disagrees, the region's two keypoints of the pair are exchanged.
/// Returns how many pairs were exchanged.
///
/// The offset head hedges a pair whose order it cannot tell (a blade's
/// spine and edge, a centimetre apart across it), and a point's own
/// offsets then say little about its side; the voted keypoints are the
/// consensus of a region's points, and each point's position is exact, so
/// the decision rests on the head and the geometry alone.
///
/// `points` `[N, 3]` is the cloud the regions' `members` index into and
/// `sides` the prediction's `[N, 2]` side probabilities.
///
/// # Errors
/// [`ModelError::ShapeMismatch`] when `points` is not `[N, 3]` or `sides`
/// not `[N, 2]` for the same N, or a member index is out of range.
///
/// ```
/// use affkp_core::{Affordance, Keypoints, Region};
/// use affkp_model::orient_regions;
/// use nalgebra::Point3;
/// use ndarray::{Array2, array};
///
/// // A blade voted with kp1 at y = +1 cm and kp2 at y = -1 cm; its two
/// // points at y = +0.8 cm are, the head says, nearer kp2 (the edge).
/// let kp = Keypoints([
///     Point3::new(0.0, 0.01, 0.5),
///     Point3::new(0.0, -0.01, 0.5),
///     Point3::new(-0.05, 0.0, 0.5),
///     Point3::new(0.05, 0.0, 0.5),
/// ]);
/// let mut regions = vec![Region {
///     affordance: Affordance::Cut,
///     keypoints: kp,
///     score: 1.0,
///     points: 2,
///     members: vec![0, 1],
/// }];
/// let points = array![[0.01_f32, 0.008, 0.5], [-0.01, 0.008, 0.5]];
/// let sides = Array2::from_shape_vec((2, 2), vec![0.9, 0.5, 0.8, 0.5]).unwrap();
/// assert_eq!(orient_regions(&mut regions, points.view(), &sides)?, 1);
/// assert!(regions[0].keypoints.0[1].y > 0.0, "kp2 moved to the edge side");
/// # Ok::<(), affkp_model::ModelError>(())
/// ```
pub fn orient_regions(
    regions: &mut [Region],
    points: ArrayView2<'_, f32>,
    sides: &Array2<f32>,
) -> Result<usize> {
    let n = points.nrows();
    if points.ncols() != 3 {
        return Err(ModelError::ShapeMismatch {
            what: "points",
            actual: points.shape().to_vec(),
            expected: "[N, 3]".into(),
        });
    }
    if sides.dim() != (n, 2) {
        return Err(ModelError::ShapeMismatch {
            what: "sides",
            actual: sides.shape().to_vec(),
            expected: format!("[{n}, 2], one row per point"),
        });
    }
    let mut swapped = 0;
    for region in regions.iter_mut() {
        let sided = sided_pairs(region.affordance);
        for k in 0..2 {
            if !sided[k] {
                continue;
            }
            let (a, b) = (2 * k, 2 * k + 1);
            let (ka, kb) = (region.keypoints.0[a], region.keypoints.0[b]);
            let (mut agree, mut total) = (0.0_f64, 0.0_f64);
            for &m in &region.members {
                if m >= n {
                    return Err(ModelError::ShapeMismatch {
                        what: "region members",
                        actual: vec![m],
                        expected: format!("indices below {n}"),
                    });
                }
                let p = f64::from(sides[[m, k]]);
                if !p.is_finite() {
                    continue;
                }
                let x = nalgebra::Point3::new(
                    f64::from(points[[m, 0]]),
                    f64::from(points[[m, 1]]),
                    f64::from(points[[m, 2]]),
                );
                let nearer_b = (x - kb).norm_squared() < (x - ka).norm_squared();
                let w = (p - 0.5).abs();
                total += w;
                if (p > 0.5) == nearer_b {
                    agree += w;
                }
            }
            if total > 0.0 && agree < total / 2.0 {
                region.keypoints.0.swap(a, b);
                swapped += 1;
            }
        }
    }
    Ok(swapped)
}

/// Names each point's near / far offsets of its sided pairs
/// ([`crate::SideDecoding::NearFar`]): the offset head gives a sided pair
/// ([`sided_pairs`] of the point's most probable class) nearer end first;
/// where the side head says the point is nearer the pair's second keypoint
/// (probability above 1/2), the two offsets are exchanged, so that the
/// nearer end becomes the second keypoint. Returns how many pairs were
/// exchanged.
///
/// `sides` is `[N, 2]` as in [`Prediction::sides`]; a NaN is read as
/// "the first".
///
/// # Errors
/// [`ModelError::ShapeMismatch`] when `sides` is not `[N, 2]`.
///
/// ```
/// use affkp_model::{Prediction, name_pairs};
/// use ndarray::{Array2, Array3};
///
/// // A cut point 1 cm from the pair's nearer end, 3 cm from its farther,
/// // and a side head that says it lies nearer kp2 (the edge).
/// let mut probabilities = Array2::zeros((1, 7));
/// probabilities[[0, 2]] = 1.0;
/// let mut offsets = Array3::zeros((1, 4, 3));
/// offsets[[0, 0, 1]] = 0.01;
/// offsets[[0, 1, 1]] = -0.03;
/// let mut p = Prediction { probabilities, offsets, sides: None };
/// let sides = Array2::from_shape_vec((1, 2), vec![0.7, 0.2]).unwrap();
/// assert_eq!(name_pairs(&mut p, &sides)?, 1);
/// assert_eq!((p.offsets[[0, 0, 1]], p.offsets[[0, 1, 1]]), (-0.03, 0.01));
/// # Ok::<(), affkp_model::ModelError>(())
/// ```
pub fn name_pairs(pred: &mut Prediction, sides: &Array2<f32>) -> Result<usize> {
    let n = pred.probabilities.nrows();
    if sides.dim() != (n, 2) {
        return Err(ModelError::ShapeMismatch {
            what: "sides",
            actual: sides.shape().to_vec(),
            expected: format!("[{n}, 2]"),
        });
    }
    let labels = pred.labels();
    let mut swapped = 0;
    for (i, &label) in labels.iter().enumerate() {
        let Ok(class) = Affordance::from_id(label) else {
            continue;
        };
        let sided = sided_pairs(class);
        for k in 0..2 {
            if sided[k] && sides[[i, k]] > 0.5 {
                for x in 0..3 {
                    pred.offsets.swap([i, 2 * k, x], [i, 2 * k + 1, x]);
                }
                swapped += 1;
            }
        }
    }
    Ok(swapped)
}

/// Puts one point's true offsets of its sided pairs ([`sided_pairs`] of
/// `label`) in near / far order ([`crate::SideDecoding::NearFar`]): the
/// nearer end first. Ties and other pairs keep their order; a region's
/// symmetry does not matter (near / far is the same for either naming of
/// a pair). `offsets` is the point's `[4, 3]` offsets, row-major; any
/// other length, or an unknown label, is left alone. Returns which pairs
/// were exchanged.
///
/// ```
/// use affkp_core::Affordance;
/// use affkp_model::near_far_targets;
///
/// // Nearer kp2 (1 cm) than kp1 (3 cm): exchanged; kp3 / kp4 in order.
/// let mut off = [-0.03, 0.0, 0.0, 0.01, 0.0, 0.0, 0.02, 0.0, 0.0, 0.05, 0.0, 0.0_f32];
/// assert_eq!(near_far_targets(&mut off, Affordance::Cut.id()), [true, false]);
/// assert_eq!(&off[..6], &[0.01, 0.0, 0.0, -0.03, 0.0, 0.0]);
/// ```
pub fn near_far_targets(offsets: &mut [f32], label: u8) -> [bool; 2] {
    let mut swapped = [false; 2];
    let Ok(class) = Affordance::from_id(label) else {
        return swapped;
    };
    if offsets.len() != 12 {
        return swapped;
    }
    let sided = sided_pairs(class);
    let sq = |o: &[f32], j: usize| (0..3).map(|x| o[j * 3 + x].powi(2)).sum::<f32>();
    for k in 0..2 {
        let (a, b) = (2 * k, 2 * k + 1);
        if sided[k] && sq(offsets, b) < sq(offsets, a) {
            for x in 0..3 {
                offsets.swap(a * 3 + x, b * 3 + x);
            }
            swapped[k] = true;
        }
    }
    swapped
}

/// How often a side head is right, per class (label order): over the
/// points and pairs where [`side_targets`] gives a weight, the pairs whose
/// probability is on the side of the truth (a validation figure).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SideTally {
    /// Per class: pairs the head got right.
    pub right: [u64; NUM_CLASSES],
    /// Per class: pairs counted.
    pub counted: [u64; NUM_CLASSES],
}

impl SideTally {
    /// Adds one point's pairs: `sides` its two probabilities, `offsets`
    /// its true `[4, 3]` offsets row-major, `label` its true class id,
    /// `symmetry` its region's.
    pub fn add(&mut self, sides: [f32; 2], offsets: &[f32], label: u8, symmetry: Symmetry) {
        let (t, w) = side_targets(offsets, label, symmetry);
        let c = usize::from(label).min(NUM_CLASSES - 1);
        for k in 0..2 {
            if w[k] > 0.0 {
                self.counted[c] += 1;
                if (sides[k] > 0.5) == (t[k] > 0.5) {
                    self.right[c] += 1;
                }
            }
        }
    }

    /// The share (per cent) right for class `c`, `None` where nothing was
    /// counted.
    pub fn percent(&self, c: usize) -> Option<f64> {
        let n = *self.counted.get(c)?;
        (n > 0).then(|| 100.0 * self.right[c] as f64 / n as f64)
    }
}
