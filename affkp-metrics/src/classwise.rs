//! Per-class weighted F-measure over a set of images, as AffKp's
//! `danet_kp/myEvaluationWFB_bg.m`: for each image and each foreground class
//! present in its ground truth, the class's map is scored against
//! `GT == class`; a class's score is the mean over the images where it is
//! present; the overall score is the mean over the classes that were scored.
//!
//! Every class keeps its own list of scores (the widely copied
//! `evaluate_Fwb_non_rank.m` shares one array between classes and leaks one
//! class's scores into another's mean).

use affkp_core::Affordance;
use ndarray::{ArrayView2, ArrayView3, Axis};

use crate::error::{MetricsError, Result};
use crate::sources::{HardPred, LabelGt, MapValue, ViewPred};
use crate::wfb::WfbEvaluator;

/// Scores of one image per label id (index 0, background, is never scored);
/// `None` where the class is absent from the image's ground truth.
pub type ImageScores = [Option<f64>; Affordance::COUNT];

/// Accumulates per-class WFb over images.
///
/// ```
/// use affkp_metrics::WfbAccumulator;
/// use affkp_core::Affordance;
/// use ndarray::Array2;
/// let mut gt = Array2::<u8>::zeros((16, 16));
/// gt.slice_mut(ndarray::s![2..8, 2..8]).fill(1); // grasp
/// gt.slice_mut(ndarray::s![9..14, 4..12]).fill(2); // cut
/// let mut acc = WfbAccumulator::new();
/// // A perfect hard prediction scores 1 for both classes.
/// let scores = acc.add_labels(gt.view(), gt.view()).unwrap();
/// assert_eq!(scores[1], Some(1.0));
/// assert_eq!(scores[3], None); // scoop absent
/// assert_eq!(acc.class_score(Affordance::Cut), Some(1.0));
/// assert_eq!(acc.mean(), Some(1.0));
/// ```
#[derive(Clone, Debug, Default)]
pub struct WfbAccumulator {
    evaluator: WfbEvaluator,
    scores: [Vec<f64>; Affordance::COUNT],
    /// Class maps of a channel-last tensor, de-interleaved (class-major).
    planes: Vec<f64>,
}

fn check_labels(what: &'static str, labels: ArrayView2<u8>) -> Result<()> {
    let bad = |&l: &u8| l as usize >= Affordance::COUNT;
    let any_bad = match labels.as_slice() {
        Some(s) => s.iter().fold(false, |acc, l| acc | bad(l)),
        None => labels.iter().any(bad),
    };
    if !any_bad {
        return Ok(());
    }
    for ((row, col), &label) in labels.indexed_iter() {
        if bad(&label) {
            return Err(MetricsError::BadLabel {
                what,
                label,
                row,
                col,
            });
        }
    }
    Ok(())
}

fn present_classes(gt: ArrayView2<u8>) -> [bool; Affordance::COUNT] {
    let mut present = [false; Affordance::COUNT];
    for &l in gt {
        present[l as usize] = true;
    }
    present
}

impl WfbAccumulator {
    /// An empty accumulator.
    pub fn new() -> Self {
        Self::default()
    }

    /// Scores one image from per-class probability maps `probs` of shape
    /// (rows, cols, 7) in label order (background first; a (7, rows, cols)
    /// tensor can be passed as `probs.permuted_axes([1, 2, 0])`) against the
    /// label image `gt` (ids 0..=6). Returns this image's scores.
    ///
    /// A contiguous channel-last tensor is first split into one contiguous
    /// f64 plane per class present in `gt` (a buffer the accumulator keeps);
    /// other layouts are read in place. The class-first layout is the
    /// fastest.
    ///
    /// # Errors
    /// [`MetricsError::ClassCount`] when the last axis is not 7,
    /// [`MetricsError::ShapeMismatch`] / [`MetricsError::EmptyMap`] for bad
    /// shapes, [`MetricsError::BadLabel`] for a label above 6,
    /// [`MetricsError::ValueOutOfRange`] for a probability outside [0, 1].
    /// On error nothing is accumulated.
    pub fn add_probabilities<T: MapValue>(
        &mut self,
        probs: ArrayView3<T>,
        gt: ArrayView2<u8>,
    ) -> Result<ImageScores> {
        let (rows, cols, k) = probs.dim();
        if k != Affordance::COUNT {
            return Err(MetricsError::ClassCount { actual: k });
        }
        self.check(rows, cols, gt)?;
        let present = present_classes(gt);
        let classes: Vec<Affordance> = Affordance::FOREGROUND
            .into_iter()
            .filter(|a| present[a.index()])
            .collect();
        let mut image = [None; Affordance::COUNT];
        let n = rows * cols;
        if let Some(flat) = probs.as_slice() {
            // Channel-last and contiguous: reading one class's map strides
            // over the whole tensor, so split the present classes into
            // contiguous planes in one pass first.
            self.planes.resize(classes.len() * n, 0.0);
            for (i, px) in flat.chunks_exact(Affordance::COUNT).enumerate() {
                for (j, a) in classes.iter().enumerate() {
                    self.planes[j * n + i] = px[a.index()].to_unit();
                }
            }
            for (j, a) in classes.iter().enumerate() {
                let plane = ArrayView2::from_shape((rows, cols), &self.planes[j * n..(j + 1) * n])
                    .expect("plane has rows * cols values");
                let gt_class = LabelGt {
                    labels: gt,
                    class: a.id(),
                };
                image[a.index()] =
                    self.evaluator
                        .score_sources(gt.dim(), &ViewPred(plane), &gt_class)?;
            }
            self.push(&image);
            return Ok(image);
        }
        for a in classes {
            let id = a.id();
            let map = ViewPred(probs.index_axis(Axis(2), a.index()));
            let gt_class = LabelGt {
                labels: gt,
                class: id,
            };
            image[a.index()] = self.evaluator.score_sources(gt.dim(), &map, &gt_class)?;
        }
        self.push(&image);
        Ok(image)
    }

    /// Scores one image from a hard prediction: the label image `pred`
    /// (e.g. the per-pixel argmax), whose map for class `k` is
    /// `pred == k`, against `gt`. Returns this image's scores.
    ///
    /// # Errors
    /// [`MetricsError::ShapeMismatch`] / [`MetricsError::EmptyMap`] for bad
    /// shapes, [`MetricsError::BadLabel`] for a label above 6 in either image.
    pub fn add_labels(&mut self, pred: ArrayView2<u8>, gt: ArrayView2<u8>) -> Result<ImageScores> {
        let (rows, cols) = pred.dim();
        self.check(rows, cols, gt)?;
        check_labels("prediction", pred)?;
        let present = present_classes(gt);
        let mut image = [None; Affordance::COUNT];
        for a in Affordance::FOREGROUND {
            let id = a.id();
            if !present[a.index()] {
                continue;
            }
            let map = HardPred {
                labels: pred,
                class: id,
            };
            image[a.index()] = self.evaluator.score_sources(
                gt.dim(),
                &map,
                &LabelGt {
                    labels: gt,
                    class: id,
                },
            )?;
        }
        self.push(&image);
        Ok(image)
    }

    fn check(&self, rows: usize, cols: usize, gt: ArrayView2<u8>) -> Result<()> {
        if (rows, cols) != gt.dim() {
            return Err(MetricsError::ShapeMismatch {
                what: "per-class wfb",
                pred: (rows, cols),
                gt: gt.dim(),
            });
        }
        if rows == 0 || cols == 0 {
            return Err(MetricsError::EmptyMap {
                what: "ground truth",
                rows,
                cols,
            });
        }
        check_labels("ground truth", gt)
    }

    fn push(&mut self, image: &ImageScores) {
        for (list, s) in self.scores.iter_mut().zip(image) {
            if let Some(s) = s {
                list.push(*s);
            }
        }
    }

    /// Number of images in which `class` was scored.
    pub fn count(&self, class: Affordance) -> usize {
        self.scores[class.index()].len()
    }

    /// Mean score of `class` over the images where it is present; `None`
    /// when it was never present.
    pub fn class_score(&self, class: Affordance) -> Option<f64> {
        let s = &self.scores[class.index()];
        (!s.is_empty()).then(|| s.iter().sum::<f64>() / s.len() as f64)
    }

    /// Mean of the class scores over the foreground classes that were
    /// scored at least once; `None` when none was.
    pub fn mean(&self) -> Option<f64> {
        let v: Vec<f64> = Affordance::FOREGROUND
            .iter()
            .filter_map(|&a| self.class_score(a))
            .collect();
        (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
    }

    /// The class scores in the order of [`Affordance::FOREGROUND`].
    pub fn class_scores(&self) -> [Option<f64>; 6] {
        Affordance::FOREGROUND.map(|a| self.class_score(a))
    }
}
