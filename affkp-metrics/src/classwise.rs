//! Per-class weighted F-measure over a set of images, as AffKp's
//! `danet_kp/myEvaluationWFB_bg.m`: for each image and each foreground class
//! present in its ground truth, the class's map is scored against
//! `GT == class`; a class's score is the mean over the images where it is
//! present; the overall score is the mean over the classes that were scored.
//!
//! Every class keeps its own list of scores (the widely copied
//! `evaluate_Fwb_non_rank.m` shares one array between classes and leaks one
//! class's scores into another's mean).
//!
//! The classes of an image are scored in parallel (rayon), each with its own
//! [`WfbEvaluator`]; a class's score is computed by one thread alone, so the
//! results are the same bits whatever the number of threads.

use affkp_core::Affordance;
use ndarray::{ArrayView2, ArrayView3, Axis};
use rayon::prelude::*;

use crate::error::{MetricsError, Result};
use crate::sources::{ChannelPred, HardPred, LabelGt, MapValue, PredSource, ViewPred};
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
    /// One evaluator (scratch buffers) per class scored in parallel.
    evaluators: Vec<WfbEvaluator>,
    scores: [Vec<f64>; Affordance::COUNT],
    /// Hard form: per label id, per row, whether the prediction has that
    /// label on a pixel whose GT is another label (id-major).
    rows_off_gt: Vec<bool>,
}

/// Which label ids occur in `labels`, checking in the same pass that all are
/// valid (ids 0..=6).
fn scan_labels(what: &'static str, labels: ArrayView2<u8>) -> Result<[bool; Affordance::COUNT]> {
    let mut seen = [false; 256];
    match labels.as_slice() {
        Some(s) => s.iter().for_each(|&l| seen[l as usize] = true),
        None => labels.iter().for_each(|&l| seen[l as usize] = true),
    }
    if seen[Affordance::COUNT..].contains(&true) {
        let ((row, col), &label) = labels
            .indexed_iter()
            .find(|(_, l)| **l as usize >= Affordance::COUNT)
            .expect("a bad label was seen");
        return Err(MetricsError::BadLabel {
            what,
            label,
            row,
            col,
        });
    }
    Ok(std::array::from_fn(|k| seen[k]))
}

/// Scores the classes `classes` (all present in `gt`) of the tensor
/// `probs` with one evaluator each, sweeping the image's rows once for all
/// of them, so that each row of the tensor is read from memory once.
/// Returns the scores in the order of `classes`, or the error of the first
/// class (in that order) whose map has a bad value.
fn score_group<T: MapValue>(
    evaluators: &mut [WfbEvaluator],
    classes: &[Affordance],
    probs: ArrayView3<T>,
    gt: ArrayView2<u8>,
) -> Result<Vec<Option<f64>>> {
    match probs.as_slice() {
        // Contiguous channel-last: a class's row is read with a constant
        // stride from the tensor's row (fetched once for the group).
        Some(flat) => {
            let cols = probs.dim().1;
            let maps: Vec<ChannelPred<T, { Affordance::COUNT }>> = classes
                .iter()
                .map(|a| ChannelPred {
                    flat,
                    cols,
                    k: a.index(),
                })
                .collect();
            sweep_group(evaluators, classes, &maps, gt)
        }
        None => {
            let maps: Vec<_> = classes
                .iter()
                .map(|a| ViewPred(probs.index_axis(Axis(2), a.index())))
                .collect();
            sweep_group(evaluators, classes, &maps, gt)
        }
    }
}

/// [`score_group`] on the class maps `maps`.
fn sweep_group(
    evaluators: &mut [WfbEvaluator],
    classes: &[Affordance],
    maps: &[impl PredSource],
    gt: ArrayView2<u8>,
) -> Result<Vec<Option<f64>>> {
    let (rows, cols) = gt.dim();
    let mut active = Vec::with_capacity(classes.len());
    for (ev, a) in evaluators.iter_mut().zip(classes) {
        let gt_class = LabelGt {
            labels: gt,
            class: a.id(),
        };
        active.push(ev.begin((rows, cols), &gt_class)?);
    }
    let mut ok = true;
    'rows: for r in 0..rows {
        for ((ev, map), &on) in evaluators.iter_mut().zip(maps).zip(&active) {
            if on && !ev.sweep_row(r, map) {
                ok = false;
                break 'rows;
            }
        }
    }
    if !ok {
        // Error path: the first bad value of the first bad class.
        let ev = &mut evaluators[0];
        let err = maps
            .iter()
            .find_map(|map| ev.first_bad_value(rows, map))
            .expect("the sweep met a bad value");
        return Err(err);
    }
    Ok(evaluators
        .iter_mut()
        .zip(maps)
        .zip(&active)
        .map(|((ev, map), &on)| on.then(|| ev.finish(map)))
        .collect())
}

/// The scores of one image from the per-class results (in the order of
/// `classes`); the first error in class order, so that the error does not
/// depend on which thread finished first.
fn collect_scores(
    classes: &[Affordance],
    results: Vec<Result<Option<f64>>>,
) -> Result<ImageScores> {
    let mut image = [None; Affordance::COUNT];
    for (a, s) in classes.iter().zip(results) {
        image[a.index()] = s?;
    }
    Ok(image)
}

impl WfbAccumulator {
    /// An empty accumulator.
    pub fn new() -> Self {
        Self::default()
    }

    /// The present foreground classes of `gt`, with an evaluator for each.
    fn classes(&mut self, present: &[bool; Affordance::COUNT]) -> Vec<Affordance> {
        let classes: Vec<Affordance> = Affordance::FOREGROUND
            .into_iter()
            .filter(|a| present[a.index()])
            .collect();
        if self.evaluators.len() < classes.len() {
            self.evaluators
                .resize_with(classes.len(), WfbEvaluator::new);
        }
        classes
    }

    /// Scores one image from per-class probability maps `probs` of shape
    /// (rows, cols, 7) in label order (background first; a (7, rows, cols)
    /// tensor can be passed as `probs.permuted_axes([1, 2, 0])`) against the
    /// label image `gt` (ids 0..=6). Returns this image's scores.
    ///
    /// The classes present in `gt` are scored in parallel, in one group per
    /// rayon thread; a group sweeps the image's rows once for all its
    /// classes, so every layout is read in place and each row of the tensor
    /// is fetched from memory once per group.
    ///
    /// # Errors
    /// [`MetricsError::ClassCount`] when the last axis is not 7,
    /// [`MetricsError::ShapeMismatch`] / [`MetricsError::EmptyMap`] for bad
    /// shapes, [`MetricsError::BadLabel`] for a label above 6,
    /// [`MetricsError::ValueOutOfRange`] for a probability outside [0, 1]
    /// (the first in row-major order of the first present class that has
    /// one; maps of absent classes are not read).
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
        let present = self.check(rows, cols, gt)?;
        let classes = self.classes(&present);
        // One group of classes per thread; each group sweeps the rows once
        // for all its classes. A class's score does not depend on the
        // grouping, so neither does the result.
        let per_group = classes
            .len()
            .div_ceil(rayon::current_num_threads().max(1))
            .max(1);
        let results: Vec<Result<Vec<Option<f64>>>> = self.evaluators[..classes.len()]
            .par_chunks_mut(per_group)
            .zip(classes.par_chunks(per_group))
            .map(|(evs, group)| score_group(evs, group, probs, gt))
            .collect();
        let mut image = [None; Affordance::COUNT];
        let mut scores = Vec::with_capacity(classes.len());
        for group in results {
            scores.extend(group?);
        }
        for (a, s) in classes.iter().zip(scores) {
            image[a.index()] = s;
        }
        self.push(&image);
        Ok(image)
    }

    /// Scores one image from a hard prediction: the label image `pred`
    /// (e.g. the per-pixel argmax), whose map for class `k` is
    /// `pred == k`, against `gt`. Returns this image's scores.
    ///
    /// The classes present in `gt` are scored in parallel, after one pass
    /// over both images that finds, for every class, the rows where it is
    /// predicted off its GT (the only rows, besides those around the GT,
    /// whose distances WFb needs).
    ///
    /// # Errors
    /// [`MetricsError::ShapeMismatch`] / [`MetricsError::EmptyMap`] for bad
    /// shapes, [`MetricsError::BadLabel`] for a label above 6 in either image.
    pub fn add_labels(&mut self, pred: ArrayView2<u8>, gt: ArrayView2<u8>) -> Result<ImageScores> {
        let (rows, cols) = pred.dim();
        let present = self.check(rows, cols, gt)?;
        scan_labels("prediction", pred)?;
        // rows_off_gt[k * rows + r]: pred == k != gt somewhere in row r.
        self.rows_off_gt.clear();
        self.rows_off_gt.resize(Affordance::COUNT * rows, false);
        for (r, (p_row, g_row)) in pred.rows().into_iter().zip(gt.rows()).enumerate() {
            // Bit k set: label k predicted off its GT in this row (labels
            // are < 7, checked). A register OR per pixel, no memory chain.
            let bit = |p: u8, g: u8| ((p != g) as u32) << (p & 7);
            let off = match (p_row.as_slice(), g_row.as_slice()) {
                (Some(p), Some(g)) => p.iter().zip(g).fold(0, |acc, (&p, &g)| acc | bit(p, g)),
                _ => p_row
                    .iter()
                    .zip(g_row.iter())
                    .fold(0, |acc, (&p, &g)| acc | bit(p, g)),
            };
            for k in 0..Affordance::COUNT {
                self.rows_off_gt[k * rows + r] = off >> k & 1 == 1;
            }
        }
        let classes = self.classes(&present);
        let rows_off_gt = &self.rows_off_gt;
        let results: Vec<Result<Option<f64>>> = self.evaluators[..classes.len()]
            .par_iter_mut()
            .zip(&classes)
            .map(|(ev, a)| {
                let k = a.index();
                let map = HardPred {
                    labels: pred,
                    class: a.id(),
                    rows_off_gt: Some(&rows_off_gt[k * rows..(k + 1) * rows]),
                };
                let gt_class = LabelGt {
                    labels: gt,
                    class: a.id(),
                };
                ev.score_sources(gt.dim(), &map, &gt_class)
            })
            .collect();
        let image = collect_scores(&classes, results)?;
        self.push(&image);
        Ok(image)
    }

    /// Checks the shapes and GT labels; returns which labels `gt` has.
    fn check(
        &self,
        rows: usize,
        cols: usize,
        gt: ArrayView2<u8>,
    ) -> Result<[bool; Affordance::COUNT]> {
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
        scan_labels("ground truth", gt)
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
