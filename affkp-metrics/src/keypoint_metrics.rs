//! Keypoint metrics of FAKP-Net (paper Sec. IV-B, Eqs. for NMSE_aff, d_aff
//! and PCK_aff@0.3) with AffKp's evaluation rules (`ivalab/AffKpNet`
//! `danet_kp/eval_aff_kp.py`): symmetric swaps per GT region, every GT
//! region in the PCK denominator, predictions matched to GT by class.
//!
//! - `d_aff`: per class, the mean over all GT regions of the class and their
//!   four keypoints of the distance from each keypoint to its quadruplet's
//!   centre ([`Keypoints::spread`] averaged over the regions).
//! - Matching, per image and class: an optimal one-to-one assignment
//!   ([`optimal_assignment`], Hungarian) of predictions to GT regions with
//!   cost = mean keypoint distance under the GT region's best allowed
//!   ordering. Extra predictions stay unmatched; GT regions left without a
//!   prediction of their class (undetected, or detected with another label)
//!   are *missed*.
//! - Per matched region, the ordering allowed by its [`Symmetry`] with the
//!   least mean error is used (AffKp decides on the summed error); its four
//!   normalised errors `e_j = ||kp_j - kp*_j|| / d_aff` are kept.
//! - NMSE_aff: the mean of `e_j` over matched regions and keypoints; the
//!   misses are reported separately.
//! - PCK_aff@t: correct regions / all GT regions, a region being correct
//!   under [`PckRule`]; missed regions are wrong.

use std::collections::HashMap;
use std::fmt;
use std::str::FromStr;

pub use affkp_core::GtRegion;
use affkp_core::{Affordance, Keypoints, Region, Symmetry};
use ndarray::Array2;
use serde::{Deserialize, Serialize};

use crate::error::{MetricsError, Result};
use crate::matching::optimal_assignment;

/// The ground truth of one image.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GtImage {
    /// Name that ties the image to its predictions (unique in a set).
    pub name: String,
    /// Its GT regions.
    pub regions: Vec<GtRegion>,
}

/// The predictions for one image, as affkp-vote produces them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PredImage {
    /// Name of the GT image these predictions are for.
    pub name: String,
    /// Predicted regions, in the region JSON form of [`Region`].
    pub regions: Vec<Region>,
}

/// When a matched quadruplet counts as correct at threshold `t` (errors in
/// units of d_aff).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum PckRule {
    /// The mean of the four errors is at most `t` (the default; AffKp's
    /// summed-error decision).
    #[default]
    #[serde(rename = "mean")]
    Mean,
    /// All four errors are at most `t`.
    #[serde(rename = "all4")]
    AllFour,
    /// Count keypoints instead of quadruplets: correct keypoints / (4 x GT
    /// regions).
    #[serde(rename = "per-kp")]
    PerKeypoint,
}

impl PckRule {
    /// The rule's name on the command line and in JSON.
    pub const fn name(self) -> &'static str {
        match self {
            PckRule::Mean => "mean",
            PckRule::AllFour => "all4",
            PckRule::PerKeypoint => "per-kp",
        }
    }
}

impl fmt::Display for PckRule {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for PckRule {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "mean" => Ok(PckRule::Mean),
            "all4" => Ok(PckRule::AllFour),
            "per-kp" => Ok(PckRule::PerKeypoint),
            _ => Err(format!(
                "unknown PCK rule {s:?} (expected mean, all4 or per-kp)"
            )),
        }
    }
}

/// A ground-truth file: `{"images": [GtImage, ...]}`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GtSet {
    /// The images.
    pub images: Vec<GtImage>,
}

/// A predictions file: `{"images": [PredImage, ...]}`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PredSet {
    /// The images.
    pub images: Vec<PredImage>,
}

/// Results of one class.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClassKeypoints {
    /// The class.
    pub affordance: Affordance,
    /// Its normalising factor, metres; `None` without GT regions.
    pub d_aff: Option<f64>,
    /// Number of GT regions of the class.
    pub gt_regions: usize,
    /// The four normalised errors of every matched GT region (best
    /// ordering), in image order.
    pub errors: Vec<[f64; 4]>,
}

impl ClassKeypoints {
    /// Number of GT regions with a matched prediction.
    pub fn matched(&self) -> usize {
        self.errors.len()
    }

    /// Number of GT regions without one.
    pub fn missed(&self) -> usize {
        self.gt_regions.saturating_sub(self.errors.len())
    }

    /// NMSE_aff over the matched regions; `None` when none matched.
    pub fn nmse(&self) -> Option<f64> {
        (!self.errors.is_empty())
            .then(|| self.errors.iter().flatten().sum::<f64>() / (4 * self.errors.len()) as f64)
    }

    /// PCK_aff@t as a fraction in [0, 1]; `None` without GT regions.
    pub fn pck(&self, t: f64, rule: PckRule) -> Option<f64> {
        if self.gt_regions == 0 {
            return None;
        }
        let n = self.gt_regions as f64;
        Some(match rule {
            PckRule::Mean => {
                self.errors
                    .iter()
                    .filter(|e| e.iter().sum::<f64>() / 4.0 <= t)
                    .count() as f64
                    / n
            }
            PckRule::AllFour => {
                self.errors
                    .iter()
                    .filter(|e| e.iter().all(|&x| x <= t))
                    .count() as f64
                    / n
            }
            PckRule::PerKeypoint => {
                self.errors.iter().flatten().filter(|&&x| x <= t).count() as f64 / (4.0 * n)
            }
        })
    }
}

/// Keypoint results of an evaluation set, per foreground class.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct KeypointEvaluation {
    /// One entry per class of [`Affordance::FOREGROUND`], in that order.
    pub classes: Vec<ClassKeypoints>,
}

impl KeypointEvaluation {
    /// The results of `class` (`None` for background).
    pub fn class(&self, class: Affordance) -> Option<&ClassKeypoints> {
        self.classes.iter().find(|c| c.affordance == class)
    }

    /// Matched GT regions over all classes.
    pub fn matched(&self) -> usize {
        self.classes.iter().map(ClassKeypoints::matched).sum()
    }

    /// Missed GT regions over all classes.
    pub fn missed(&self) -> usize {
        self.classes.iter().map(ClassKeypoints::missed).sum()
    }

    /// PCK curves: for each threshold in `thresholds`, each class's PCK
    /// (fraction) in [`Affordance::FOREGROUND`] order.
    pub fn pck_curve(&self, thresholds: &[f64], rule: PckRule) -> Vec<[Option<f64>; 6]> {
        thresholds
            .iter()
            .map(|&t| {
                let mut row = [None; 6];
                for (slot, c) in row.iter_mut().zip(&self.classes) {
                    *slot = c.pck(t, rule);
                }
                row
            })
            .collect()
    }
}

/// `steps + 1` evenly spaced thresholds from 0 to 1 (PCK-curve abscissae).
pub fn curve_thresholds(steps: usize) -> Vec<f64> {
    let steps = steps.max(1);
    (0..=steps).map(|i| i as f64 / steps as f64).collect()
}

fn region_name(image: &str, kind: &str, i: usize) -> String {
    format!("image {image:?}, {kind} region {i}")
}

fn check_region(
    image: &str,
    kind: &str,
    i: usize,
    affordance: Affordance,
    kp: &Keypoints,
) -> Result<()> {
    if !affordance.is_foreground() {
        return Err(MetricsError::BackgroundRegion {
            what: region_name(image, kind, i),
        });
    }
    kp.check_finite()
        .map_err(|source| MetricsError::NonFiniteKeypoint {
            what: region_name(image, kind, i),
            source,
        })
}

/// The least mean keypoint distance over the orderings `gt` allows, and the
/// four distances of that ordering (the identity wins ties).
pub fn best_ordering_errors(
    pred: &Keypoints,
    gt: &Keypoints,
    symmetry: Symmetry,
) -> (f64, [f64; 4]) {
    let errors = |v: &Keypoints| -> (f64, [f64; 4]) {
        let d: [f64; 4] = std::array::from_fn(|j| (pred.0[j] - v.0[j]).norm());
        (d.iter().sum::<f64>() / 4.0, d)
    };
    // The identity first; another ordering only when strictly better (an
    // overflowing distance stays infinite and never wins).
    let mut best = errors(gt);
    for v in symmetry.variants(gt).skip(1) {
        let e = errors(&v);
        if e.0 < best.0 {
            best = e;
        }
    }
    best
}

/// Most regions of one class in one image (ground truth or predictions)
/// that [`evaluate_keypoints`] matches: the optimal matching is cubic in
/// the count, about a second at this limit. Real images hold a handful.
pub const MAX_REGIONS_PER_CLASS: usize = 512;

/// Evaluates keypoints of `pred` against `gt` (module docs give the rules).
/// Predictions are tied to GT images by name; a GT image without
/// predictions has all its regions missed.
///
/// # Errors
/// [`MetricsError::DuplicateImage`], [`MetricsError::UnknownImage`] (a
/// prediction for an image the GT lacks), [`MetricsError::BackgroundRegion`],
/// [`MetricsError::NonFiniteKeypoint`], and
/// [`MetricsError::DegenerateGroundTruth`] when a class's d_aff is 0.
///
/// ```
/// use affkp_core::{Affordance, Keypoints, Region, Symmetry};
/// use affkp_metrics::{GtImage, GtRegion, PckRule, PredImage, evaluate_keypoints};
/// let kp = Keypoints::from_arrays([[0.0, 0.0, 0.5], [0.1, 0.0, 0.5], [0.05, 0.02, 0.5], [0.05, -0.02, 0.5]]);
/// let gt = vec![GtImage {
///     name: "a".into(),
///     regions: vec![GtRegion { affordance: Affordance::Grasp, keypoints: kp, symmetry: Symmetry::None }],
/// }];
/// let pred = vec![PredImage {
///     name: "a".into(),
///     regions: vec![Region::new(Affordance::Grasp, kp.swapped(false, false), vec![], 1.0)],
/// }];
/// let ev = evaluate_keypoints(&gt, &pred).unwrap();
/// let grasp = ev.class(Affordance::Grasp).unwrap();
/// assert_eq!(grasp.nmse(), Some(0.0));
/// assert_eq!(grasp.pck(0.3, PckRule::Mean), Some(1.0));
/// assert_eq!(ev.class(Affordance::Cut).unwrap().pck(0.3, PckRule::Mean), None);
/// ```
pub fn evaluate_keypoints(gt: &[GtImage], pred: &[PredImage]) -> Result<KeypointEvaluation> {
    let mut by_name: HashMap<&str, usize> = HashMap::new();
    for (k, img) in gt.iter().enumerate() {
        if by_name.insert(img.name.as_str(), k).is_some() {
            return Err(MetricsError::DuplicateImage(
                img.name.clone(),
                "ground truth",
            ));
        }
        for (i, r) in img.regions.iter().enumerate() {
            check_region(&img.name, "ground-truth", i, r.affordance, &r.keypoints)?;
        }
    }
    let mut preds: Vec<Option<&PredImage>> = vec![None; gt.len()];
    for img in pred {
        let k = *by_name
            .get(img.name.as_str())
            .ok_or_else(|| MetricsError::UnknownImage(img.name.clone()))?;
        if preds[k].replace(img).is_some() {
            return Err(MetricsError::DuplicateImage(
                img.name.clone(),
                "predictions",
            ));
        }
        for (i, r) in img.regions.iter().enumerate() {
            check_region(&img.name, "predicted", i, r.affordance, &r.keypoints)?;
        }
    }
    // d_aff per class over the whole set.
    let mut spread_sum = [0.0; Affordance::COUNT];
    let mut count = [0usize; Affordance::COUNT];
    for r in gt.iter().flat_map(|img| &img.regions) {
        spread_sum[r.affordance.index()] += r.keypoints.spread();
        count[r.affordance.index()] += 1;
    }
    let mut classes: Vec<ClassKeypoints> = Affordance::FOREGROUND
        .iter()
        .map(|&a| {
            let n = count[a.index()];
            ClassKeypoints {
                affordance: a,
                d_aff: (n > 0).then(|| spread_sum[a.index()] / n as f64),
                gt_regions: n,
                errors: Vec::new(),
            }
        })
        .collect();
    for c in &classes {
        if let Some(d) = c.d_aff
            && d <= 0.0
        {
            return Err(MetricsError::DegenerateGroundTruth {
                affordance: c.affordance,
                d_aff: d,
            });
        }
    }
    for (img, pimg) in gt.iter().zip(&preds) {
        let Some(pimg) = pimg else { continue };
        for class in classes.iter_mut() {
            let Some(d_aff) = class.d_aff else { continue };
            let g: Vec<&GtRegion> = img
                .regions
                .iter()
                .filter(|r| r.affordance == class.affordance)
                .collect();
            let p: Vec<&Region> = pimg
                .regions
                .iter()
                .filter(|r| r.affordance == class.affordance)
                .collect();
            if g.is_empty() || p.is_empty() {
                continue;
            }
            for (n, set) in [(g.len(), "ground truth"), (p.len(), "predictions")] {
                if n > MAX_REGIONS_PER_CLASS {
                    return Err(MetricsError::TooManyRegions {
                        what: format!("image {:?} in the {set}", img.name),
                        affordance: class.affordance,
                        count: n,
                        max: MAX_REGIONS_PER_CLASS,
                    });
                }
            }
            let cost = Array2::from_shape_fn((g.len(), p.len()), |(i, j)| {
                best_ordering_errors(&p[j].keypoints, &g[i].keypoints, g[i].symmetry).0
            });
            for (i, j) in optimal_assignment(&cost).into_iter().enumerate() {
                if let Some(j) = j {
                    let (_, d) =
                        best_ordering_errors(&p[j].keypoints, &g[i].keypoints, g[i].symmetry);
                    class.errors.push(d.map(|x| x / d_aff));
                }
            }
        }
    }
    Ok(KeypointEvaluation { classes })
}
