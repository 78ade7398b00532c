//! FAKP-Net's losses (paper section III): the focal loss on the class
//! probabilities, the L1 loss on the keypoint offsets of points inside
//! affordance regions, and the multi-task sum `L = L_kp + 100 L_sem`.

use burn::tensor::activation::log_softmax;
use burn::tensor::{Device, Int, Tensor, TensorData};
use serde::{Deserialize, Serialize};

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
/// [`OffsetNormalisation`]).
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

/// The weights of the multi-task loss `L = L_kp + lambda L_sem`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LossConfig {
    /// lambda, the weight of the semantic term (paper: 100).
    pub semantic_weight: f32,
    /// The offset loss's denominator.
    #[serde(default)]
    pub offset_normalisation: OffsetNormalisation,
}

impl Default for LossConfig {
    /// The paper's loss: lambda = 100, offsets over all points.
    fn default() -> Self {
        LossConfig {
            semantic_weight: SEMANTIC_WEIGHT,
            offset_normalisation: OffsetNormalisation::AllPoints,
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
        }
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
/// `config.offset_normalisation` says.
pub fn multi_task_loss_with(
    logits: Tensor<2>,
    offsets: Tensor<3>,
    t: &Targets,
    config: &LossConfig,
) -> (Tensor<1>, Tensor<1>, Tensor<1>) {
    let sem = focal_loss(logits, t.labels.clone(), &FOCAL_ALPHA, FOCAL_GAMMA);
    let kp = offset_loss_normalised(
        offsets,
        t.offsets.clone(),
        t.in_region.clone(),
        config.offset_normalisation,
    );
    (
        kp.clone() + sem.clone().mul_scalar(config.semantic_weight),
        sem,
        kp,
    )
}
