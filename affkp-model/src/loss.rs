//! FAKP-Net's losses (paper section III): the focal loss on the class
//! probabilities, the L1 loss on the keypoint offsets of points inside
//! affordance regions, and the multi-task sum `L = L_kp + 100 L_sem`.

use affkp_core::Symmetry;
use burn::tensor::activation::log_softmax;
use burn::tensor::{Device, Int, Tensor, TensorData};
use serde::{Deserialize, Serialize};

use crate::error::{ModelError, Result};
use crate::input::NUM_CLASSES;

/// The focal loss's class balance alpha, in label order (background, grasp,
/// cut, scoop, contain, pound, wrap-grasp): the paper's values.
pub const FOCAL_ALPHA: [f32; NUM_CLASSES] = [0.03, 0.12, 0.17, 0.21, 0.17, 0.2, 0.1];
/// The focal loss's focusing parameter gamma (paper: 2).
pub const FOCAL_GAMMA: f32 = 2.0;
/// The weight lambda of the semantic loss in the multi-task loss (paper: 100).
pub const SEMANTIC_WEIGHT: f32 = 100.0;

/// Focal loss (Lin et al. 2017) as the paper writes it:
/// `L_sem = mean_i [ -alpha_{y_i} (1 - p_i)^gamma log p_i ]` with `p_i` the
/// softmax probability of point i's true class `y_i`. The mean over points
/// is PVN3D's `FocalLoss(size_average=True)`.
///
/// `logits` `[M, 7]`, `labels` `[M]` (ids 0..=6); returns a one-element tensor.
pub fn focal_loss(
    logits: Tensor<2>,
    labels: Tensor<1, Int>,
    alpha: &[f32; NUM_CLASSES],
    gamma: f32,
) -> Tensor<1> {
    let device = logits.device();
    let m = logits.dims()[0];
    let logp = log_softmax(logits, 1)
        .gather(1, labels.clone().reshape([m, 1]))
        .reshape([m]);
    let p = logp.clone().exp();
    let a = Tensor::<1>::from_data(TensorData::new(alpha.to_vec(), [NUM_CLASSES]), &device)
        .select(0, labels);
    let focus = (p.neg() + 1.0).clamp_min(0.0).powf_scalar(gamma);
    (a * focus * logp).neg().mean()
}

/// The keypoint-offset loss of the paper's Eq. 2:
/// `L_kp = (1/N) sum_i sum_j ||of_i^j - of_i^j*||_1 * 1[p_i in a region]`,
/// with N all points (of the batch), the L1 norm summing |dx|+|dy|+|dz|.
///
/// `pred`, `target` `[M, 4, 3]` metres; `in_region` `[M]` 1.0 or 0.0.
pub fn offset_loss(pred: Tensor<3>, target: Tensor<3>, in_region: Tensor<1>) -> Tensor<1> {
    offset_loss_normalised(pred, target, in_region, OffsetNormalisation::AllPoints)
}

/// [`offset_loss`] with a choice of its denominator (see
/// [`OffsetNormalisation`]). `in_region` may hold any non-negative
/// per-point weights in place of 1.0 / 0.0: each point's L1 error is
/// multiplied by its weight, and [`OffsetNormalisation::RegionPoints`]
/// divides by the sum of the weights (+ 1e-3).
pub fn offset_loss_normalised(
    pred: Tensor<3>,
    target: Tensor<3>,
    in_region: Tensor<1>,
    norm: OffsetNormalisation,
) -> Tensor<1> {
    let m = pred.dims()[0];
    let mask = in_region.clone().reshape([m, 1, 1]);
    let sum = ((pred - target).abs() * mask).sum();
    match norm {
        OffsetNormalisation::AllPoints => sum.div_scalar(m as f32),
        OffsetNormalisation::RegionPoints => sum / (in_region.sum() + 1e-3),
    }
}

/// The denominator of the offset loss.
///
/// The paper's Eq. 2 divides by all N points; PVN3D's code (`of_l1_loss`
/// with `normalize=True`) divides by the number of points inside regions
/// (plus 1e-3). Where regions cover a few per cent of the image, as in
/// cluttered table scenes, the paper's form makes the keypoint term tens of
/// times smaller than the semantic one and the offsets learn slowly.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum OffsetNormalisation {
    /// `1/N` over all points (the paper's Eq. 2; the default).
    #[default]
    AllPoints,
    /// `1/(number of points in regions + 1e-3)` (PVN3D's `of_l1_loss`).
    RegionPoints,
}

/// How the offset loss orders the keypoints of a region whose [`Symmetry`]
/// lets pairs swap.
///
/// A pair that may swap has no part-based name (the two contact points
/// across a handle, the two ends of a round rim's diameter), so data sets
/// name its two points by handedness, "the one on the left": AffKp's
/// UMDGT labels and this workspace's generator (`a x view`) alike. An image
/// mirror (the flips of training augmentation) exchanges left and right,
/// and a shape that looks the same turned half a turn (a round cup, a
/// symmetric tray) gives the network nothing that tells the pair apart.
/// With the stored order such targets are two-valued, and an L1 regressor
/// settles between the two points, on neither. The metrics (NMSE, PCK3D)
/// take the best allowed ordering; [`OffsetSymmetry::BestOrdering`] makes
/// the loss do the same, per region, in the spirit of the
/// symmetry-aware ADD-S loss of DenseFusion / PoseCNN.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum OffsetSymmetry {
    /// The targets in their stored order (the paper, PVN3D; the default).
    #[default]
    Fixed,
    /// Each region's targets in the ordering its symmetry allows that lies
    /// nearest the current prediction: the one with the least L1 error
    /// summed over the region's points (the identity on ties). One
    /// ordering per region, so that its points vote for the same keypoint.
    /// See [`align_to_symmetry`].
    BestOrdering,
}

/// Reorders, in place, the target offsets of every region to the ordering
/// its symmetry allows that is nearest the predicted offsets
/// ([`OffsetSymmetry::BestOrdering`]).
///
/// - `pred`, `target`: `[M, 4, 3]` row-major (M * 12 numbers), the same
///   units;
/// - `region`: `[M]`, the index of each point's region into `symmetry`, or
///   any negative number for points outside regions (left alone);
/// - `symmetry`: each region's allowed swaps.
///
/// For region r and each ordering o of [`Symmetry::orderings`] the cost is
/// `sum_{i in r} sum_j ||pred_i^j - target_i^{o(j)}||_1`; the least cost
/// wins, the identity on ties. Returns the chosen ordering of each region
/// as `(swap_12, swap_34)`.
///
/// # Errors
/// [`ModelError::Batch`] when the lengths disagree or a region index is
/// out of range.
///
/// ```
/// use affkp_core::Symmetry;
/// use affkp_model::loss::align_to_symmetry;
///
/// // One point whose region lets kp1/kp2 swap; the prediction has them
/// // the other way round, so the targets are swapped to match it.
/// let target = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0_f32];
/// let pred = [0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0_f32];
/// let mut t = target;
/// let chosen = align_to_symmetry(&pred, &mut t, &[0], &[Symmetry::Swap12])?;
/// assert_eq!(chosen, vec![(true, false)]);
/// assert_eq!(t, pred);
/// # Ok::<(), affkp_model::ModelError>(())
/// ```
pub fn align_to_symmetry(
    pred: &[f32],
    target: &mut [f32],
    region: &[i32],
    symmetry: &[Symmetry],
) -> Result<Vec<(bool, bool)>> {
    let m = region.len();
    if pred.len() != m * 12 || target.len() != m * 12 {
        return Err(ModelError::Batch(format!(
            "align_to_symmetry: {} points but {} predicted and {} target numbers (want {})",
            m,
            pred.len(),
            target.len(),
            m * 12
        )));
    }
    let index = |r: i32| -> Result<Option<usize>> {
        match usize::try_from(r) {
            Err(_) => Ok(None),
            Ok(k) if k < symmetry.len() => Ok(Some(k)),
            Ok(k) => Err(ModelError::Batch(format!(
                "align_to_symmetry: region {k} of {} regions",
                symmetry.len()
            ))),
        }
    };
    let source = |(s12, s34): (bool, bool), j: usize| match j {
        0 | 1 if s12 => 1 - j,
        2 | 3 if s34 => 5 - j,
        _ => j,
    };
    let mut cost = vec![[0.0_f64; 4]; symmetry.len()];
    for (i, &r) in region.iter().enumerate() {
        let Some(k) = index(r)? else { continue };
        let (p, t) = (&pred[i * 12..i * 12 + 12], &target[i * 12..i * 12 + 12]);
        for (o, &ord) in symmetry[k].orderings().iter().enumerate() {
            let mut c = 0.0_f64;
            for j in 0..4 {
                let s = source(ord, j);
                for a in 0..3 {
                    c += f64::from((p[j * 3 + a] - t[s * 3 + a]).abs());
                }
            }
            cost[k][o] += c;
        }
    }
    let chosen: Vec<(bool, bool)> = symmetry
        .iter()
        .zip(&cost)
        .map(|(sym, c)| {
            let ords = sym.orderings();
            let mut best = 0;
            for o in 1..ords.len() {
                if c[o] < c[best] {
                    best = o;
                }
            }
            ords[best]
        })
        .collect();
    for (i, &r) in region.iter().enumerate() {
        let Some(k) = index(r)? else { continue };
        let ord = chosen[k];
        if ord == (false, false) {
            continue;
        }
        let row = &mut target[i * 12..i * 12 + 12];
        let old: [f32; 12] = std::array::from_fn(|x| row[x]);
        for j in 0..4 {
            let s = source(ord, j);
            row[j * 3..j * 3 + 3].copy_from_slice(&old[s * 3..s * 3 + 3]);
        }
    }
    Ok(chosen)
}

/// The side head's loss: the binary cross-entropy of its logits against
/// the targets of [`crate::side_targets`], each pair weighted by its
/// weight (0 or 1), averaged over the weighted pairs:
/// `sum w (softplus(x) - t x) / (sum w + 1e-3)`, computed stably as
/// `max(x, 0) - t x + ln(1 + e^-|x|)`.
///
/// `logits`, `targets`, `weights` `[M, 2]`; returns a one-element tensor.
pub fn side_loss(logits: Tensor<2>, targets: Tensor<2>, weights: Tensor<2>) -> Tensor<1> {
    let bce = logits.clone().clamp_min(0.0) - logits.clone() * targets
        + (logits.abs().neg().exp() + 1.0).log();
    (bce * weights.clone()).sum() / (weights.sum() + 1e-3)
}

/// The side loss's weight when a config does not give one.
pub const SIDE_WEIGHT: f32 = 0.2;

fn default_side_weight() -> f32 {
    SIDE_WEIGHT
}

/// The weights of the multi-task loss `L = L_kp + lambda L_sem`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LossConfig {
    /// lambda, the weight of the semantic term (paper: 100).
    pub semantic_weight: f32,
    /// The offset loss's denominator.
    #[serde(default)]
    pub offset_normalisation: OffsetNormalisation,
    /// How keypoint pairs that may swap are ordered in the offset loss
    /// (configs written before this field: [`OffsetSymmetry::Fixed`]).
    #[serde(default)]
    pub offset_symmetry: OffsetSymmetry,
    /// A weight per class on the offset loss, in label order (background,
    /// grasp, cut, scoop, contain, pound, wrap-grasp; the background's is
    /// unused): each region point's L1 error counts this many times, and
    /// with [`OffsetNormalisation::RegionPoints`] the denominator is the
    /// sum of the weights, so the term stays a (weighted) mean over region
    /// points. All ones is the paper's loss (and configs written before this
    /// field). Not in the paper: a class whose regions are small and thin
    /// (a blade's cut region holds a few per cent of the region points, and
    /// which side is its edge is a centimetre of its offsets) gets little
    /// of the gradient otherwise. Weights must be finite and >= 0
    /// ([`LossConfig::validate`]).
    #[serde(default = "unit_class_weights")]
    pub offset_class_weights: [f32; NUM_CLASSES],
    /// The weight of [`side_loss`] in the total, for a network with a side
    /// head (`FakpConfig::side_head`; unused without one). Configs written
    /// before this field: [`SIDE_WEIGHT`].
    #[serde(default = "default_side_weight")]
    pub side_weight: f32,
}

fn unit_class_weights() -> [f32; NUM_CLASSES] {
    [1.0; NUM_CLASSES]
}

impl LossConfig {
    /// Checks the numbers: `semantic_weight` and every offset class weight
    /// finite and >= 0.
    ///
    /// # Errors
    /// [`ModelError::InvalidConfig`] naming the bad number.
    ///
    /// ```
    /// use affkp_model::LossConfig;
    /// let mut loss = LossConfig::default();
    /// assert!(loss.validate().is_ok());
    /// loss.offset_class_weights[2] = f32::NAN;
    /// assert!(loss.validate().is_err());
    /// ```
    pub fn validate(&self) -> Result<()> {
        let ok = |w: f32| w.is_finite() && w >= 0.0;
        if !ok(self.side_weight) {
            return Err(ModelError::InvalidConfig(format!(
                "loss: side weight {} must be finite and >= 0",
                self.side_weight
            )));
        }
        if !ok(self.semantic_weight) {
            return Err(ModelError::InvalidConfig(format!(
                "loss: semantic weight {} must be finite and >= 0",
                self.semantic_weight
            )));
        }
        if let Some((c, w)) = self
            .offset_class_weights
            .iter()
            .enumerate()
            .find(|(_, w)| !ok(**w))
        {
            return Err(ModelError::InvalidConfig(format!(
                "loss: offset weight {w} of class {c} must be finite and >= 0"
            )));
        }
        Ok(())
    }
}

impl Default for LossConfig {
    /// The paper's loss: lambda = 100, offsets over all points.
    fn default() -> Self {
        LossConfig {
            semantic_weight: SEMANTIC_WEIGHT,
            offset_normalisation: OffsetNormalisation::AllPoints,
            offset_symmetry: OffsetSymmetry::Fixed,
            offset_class_weights: unit_class_weights(),
            side_weight: SIDE_WEIGHT,
        }
    }
}

/// The three terms of the multi-task loss, as plain numbers.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LossValues {
    /// `L = L_kp + 100 L_sem`.
    pub total: f64,
    /// The focal loss.
    pub semantic: f64,
    /// The offset loss.
    pub keypoints: f64,
    /// The side loss (0 without a side head); `total` includes it times
    /// [`LossConfig::side_weight`].
    pub sides: f64,
}

/// Training targets of a batch, as tensors.
#[derive(Clone, Debug)]
pub struct Targets {
    /// Labels `[M]`.
    pub labels: Tensor<1, Int>,
    /// Offsets `[M, 4, 3]`.
    pub offsets: Tensor<3>,
    /// 1.0 for points inside a region, else 0.0, `[M]`.
    pub in_region: Tensor<1>,
    /// The side targets and weights `[M, 2]` each ([`crate::side_targets`]).
    pub sides: Option<(Tensor<2>, Tensor<2>)>,
}

impl Targets {
    /// Targets from flat per-point data: `labels` (M), `offsets` (M*12,
    /// row-major `[M, 4, 3]`), `in_region` (M).
    pub fn new(labels: &[u8], offsets: Vec<f32>, in_region: &[bool], device: &Device) -> Self {
        let m = labels.len();
        let l: Vec<i64> = labels.iter().map(|&x| i64::from(x)).collect();
        let r: Vec<f32> = in_region.iter().map(|&b| f32::from(u8::from(b))).collect();
        Targets {
            labels: Tensor::<1, Int>::from_data(TensorData::new(l, [m]), device),
            offsets: Tensor::<3>::from_data(TensorData::new(offsets, [m, 4, 3]), device),
            in_region: Tensor::<1>::from_data(TensorData::new(r, [m]), device),
            sides: None,
        }
    }

    /// These targets with side targets and weights, `[M, 2]` each, flat
    /// row-major.
    pub fn with_sides(mut self, targets: Vec<f32>, weights: Vec<f32>, device: &Device) -> Self {
        let m = targets.len() / 2;
        self.sides = Some((
            Tensor::<2>::from_data(TensorData::new(targets, [m, 2]), device),
            Tensor::<2>::from_data(TensorData::new(weights, [m, 2]), device),
        ));
        self
    }
}

/// The multi-task loss `L_kp + 100 L_sem` and its two terms (tensors, for
/// backward).
pub fn multi_task_loss(
    logits: Tensor<2>,
    offsets: Tensor<3>,
    t: &Targets,
) -> (Tensor<1>, Tensor<1>, Tensor<1>) {
    multi_task_loss_with(logits, offsets, t, &LossConfig::default())
}

/// [`multi_task_loss`] with the weights of `config`:
/// `L_kp + config.semantic_weight * L_sem`, `L_kp` normalised as
/// `config.offset_normalisation` says, each region point weighted by
/// `config.offset_class_weights` of its label.
pub fn multi_task_loss_with(
    logits: Tensor<2>,
    offsets: Tensor<3>,
    t: &Targets,
    config: &LossConfig,
) -> (Tensor<1>, Tensor<1>, Tensor<1>) {
    let weight = if config.offset_class_weights == unit_class_weights() {
        t.in_region.clone()
    } else {
        let w = Tensor::<1>::from_data(
            TensorData::new(config.offset_class_weights.to_vec(), [NUM_CLASSES]),
            &t.in_region.device(),
        );
        t.in_region.clone() * w.select(0, t.labels.clone())
    };
    let sem = focal_loss(logits, t.labels.clone(), &FOCAL_ALPHA, FOCAL_GAMMA);
    let kp = offset_loss_normalised(
        offsets,
        t.offsets.clone(),
        weight,
        config.offset_normalisation,
    );
    (
        kp.clone() + sem.clone().mul_scalar(config.semantic_weight),
        sem,
        kp,
    )
}
