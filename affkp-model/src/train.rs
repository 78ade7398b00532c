//! Training: [`Trainer`] runs optimiser steps of FAKP-Net on training
//! examples (Adam with gradient clipping, the multi-task loss) and saves and
//! restores its whole state; [`LrSchedule`] gives PVN3D's cyclic learning
//! rate or a cosine decay.

use std::path::Path;

use affkp_data::TrainingExample;
use burn::module::Module;
use burn::optim::grad_clipping::GradientClippingConfig;
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::tensor::Device;
use serde::{Deserialize, Serialize};

use crate::config::FakpConfig;
use crate::error::{ModelError, Result};
use crate::fakp::{Batch, FakpNet};
use crate::input::NetworkInput;
use crate::loss::{
    LossConfig, LossValues, OffsetSymmetry, Targets, align_to_symmetry, multi_task_loss_with,
    side_loss,
};
use crate::sides::{near_far_targets, side_targets};
use crate::store::{FakpModel, WEIGHTS_FILE, default_device, load_weights, temp_path};

/// The learning rate over training.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum LrSchedule {
    /// PyTorch's `CyclicLR` in "triangular" mode as PVN3D uses it: from
    /// `min` up to `max` and back, linearly, over `2 * half_cycle` steps.
    Cyclic {
        /// The lowest rate (PVN3D: 1e-5).
        min: f64,
        /// The highest rate (PVN3D: 1e-3).
        max: f64,
        /// Steps from `min` to `max`.
        half_cycle: u64,
    },
    /// Cosine decay from `max` to `min` over `total` steps (then `min`).
    Cosine {
        /// The rate at step 0.
        max: f64,
        /// The rate at the end.
        min: f64,
        /// Steps of the decay.
        total: u64,
    },
    /// A constant rate.
    Constant {
        /// The rate.
        lr: f64,
    },
}

impl LrSchedule {
    /// The rate at optimiser step `step` (0-based).
    pub fn at(&self, step: u64) -> f64 {
        match *self {
            LrSchedule::Cyclic {
                min,
                max,
                half_cycle,
            } => {
                let h = half_cycle.max(1) as f64;
                let pos = (step as f64 / h) % 2.0;
                let frac = if pos <= 1.0 { pos } else { 2.0 - pos };
                min + (max - min) * frac
            }
            LrSchedule::Cosine { max, min, total } => {
                let t = (step as f64 / total.max(1) as f64).min(1.0);
                min + 0.5 * (max - min) * (1.0 + (std::f64::consts::PI * t).cos())
            }
            LrSchedule::Constant { lr } => lr,
        }
    }
}

/// Trains a [`FakpNet`]: one [`Trainer::step`] per batch.
///
/// The network lives on an autodiff device (batch norm on batch
/// statistics, dropout on); [`Trainer::model`] gives an inference copy.
/// Adam (beta 0.9 / 0.999) with gradient clipping by global norm; the
/// same seed gives the same weights and the same losses.
pub struct Trainer {
    config: FakpConfig,
    net: FakpNet,
    optim: ModuleOptimizer,
    device: Device,
    clip_norm: f32,
    loss: LossConfig,
    side_only: bool,
}

impl std::fmt::Debug for Trainer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Trainer")
            .field("config", &self.config.name)
            .finish_non_exhaustive()
    }
}

/// The default gradient-clipping norm.
pub const DEFAULT_CLIP_NORM: f32 = 10.0;

impl Trainer {
    /// A fresh network (weights drawn from `seed`) and optimiser on
    /// [`default_device`] with autodiff.
    ///
    /// # Errors
    /// The errors of [`FakpConfig::validate`].
    pub fn new(config: &FakpConfig, seed: u64) -> Result<Self> {
        let device = default_device().autodiff();
        device.seed(seed);
        let net = FakpNet::new(config, &device)?;
        Ok(Self::from_net(
            config.clone(),
            net,
            device,
            DEFAULT_CLIP_NORM,
        ))
    }

    /// A trainer around an existing network (e.g. after ImageNet weights
    /// were loaded into it).
    pub fn from_net(config: FakpConfig, net: FakpNet, device: Device, clip_norm: f32) -> Self {
        let optim = AdamConfig::new()
            .with_grad_clipping(Some(GradientClippingConfig::Norm(clip_norm)))
            .init();
        Trainer {
            config,
            net: net.train(),
            optim,
            device,
            clip_norm,
            loss: LossConfig::default(),
            side_only: false,
        }
    }

    /// The same trainer training the side head alone
    /// ([`FakpConfig::side_head`]): each step minimises the side loss
    /// only, on a detached copy of the fused feature, so every other
    /// weight keeps its value (batch norm's running statistics in the
    /// trunk still follow the batches it sees, as in any training-mode
    /// forward). For a side head added to a trained model whose offsets
    /// should stay as they are.
    ///
    /// # Errors
    /// [`ModelError::InvalidConfig`] when the config has no side head.
    pub fn with_side_head_only(mut self) -> Result<Self> {
        if self.config.side_head.is_none() {
            return Err(ModelError::InvalidConfig(
                "training the side head alone needs a side head (side_head)".into(),
            ));
        }
        self.side_only = true;
        Ok(self)
    }

    /// The same trainer with the loss weights of `loss` (default: the
    /// paper's, [`LossConfig::default`]).
    pub fn with_loss(mut self, loss: LossConfig) -> Self {
        self.loss = loss;
        self
    }

    /// The loss weights.
    pub fn loss_config(&self) -> &LossConfig {
        &self.loss
    }

    /// The config.
    pub fn config(&self) -> &FakpConfig {
        &self.config
    }

    /// The network being trained.
    pub fn net(&self) -> &FakpNet {
        &self.net
    }

    /// Mutable access to the network (e.g. to load ImageNet weights before
    /// the first step).
    pub fn net_mut(&mut self) -> &mut FakpNet {
        &mut self.net
    }

    /// The device with autodiff.
    pub fn device(&self) -> &Device {
        &self.device
    }

    /// The losses of a batch without a step (inference mode, no gradients).
    ///
    /// # Errors
    /// As [`Trainer::step`].
    pub fn loss(&self, examples: &[&TrainingExample]) -> Result<LossValues> {
        self.loss.validate()?;
        let inner = default_device();
        let net = self.net.valid();
        let (batch, raw) = prepare(&self.config, examples, &inner)?;
        let out = net.forward(&batch);
        let targets = raw.targets(
            &out.offsets,
            self.loss.offset_symmetry,
            self.config.side_head.is_some(),
            self.near_far(),
            &inner,
        )?;
        let (total, sem, kp, side) = total_loss(out, &targets, &self.loss);
        Ok(LossValues {
            total: scalar(total)?,
            semantic: scalar(sem)?,
            keypoints: scalar(kp)?,
            sides: side.map(scalar).transpose()?.unwrap_or(0.0),
        })
    }

    /// One optimiser step on `examples` (one batch) at learning rate `lr`;
    /// returns the batch's losses before the step.
    ///
    /// # Errors
    /// [`ModelError::Batch`] for an empty batch or mixed point counts;
    /// the input errors of [`NetworkInput::validate`];
    /// [`ModelError::InvalidConfig`] for a loss weight that is negative or
    /// not finite ([`LossConfig::validate`]).
    pub fn step(&mut self, examples: &[&TrainingExample], lr: f64) -> Result<LossValues> {
        self.loss.validate()?;
        let (batch, raw) = prepare(&self.config, examples, &self.device)?;
        self.net.side_detached = self.side_only;
        let out = self.net.forward(&batch);
        let targets = raw.targets(
            &out.offsets,
            self.loss.offset_symmetry,
            self.config.side_head.is_some(),
            self.near_far(),
            &self.device,
        )?;
        let (mut total, sem, kp, side) = total_loss(out, &targets, &self.loss);
        let values = LossValues {
            total: scalar(total.clone())?,
            semantic: scalar(sem)?,
            keypoints: scalar(kp)?,
            sides: side.clone().map(scalar).transpose()?.unwrap_or(0.0),
        };
        if self.side_only
            && let Some(side) = side
        {
            total = side;
        }
        if !values.total.is_finite() {
            return Err(ModelError::Batch(format!(
                "the loss is {} (diverged); no step taken",
                values.total
            )));
        }
        let grads = GradientsParams::from_grads(total.backward(), &self.net);
        self.net = self.optim.step(lr, self.net.clone(), grads);
        Ok(values)
    }

    /// Whether the offset targets of sided pairs are in near / far order
    /// ([`crate::SideDecoding::NearFar`]).
    fn near_far(&self) -> bool {
        self.config.side_head.is_some()
            && self.config.side_decoding == Some(crate::SideDecoding::NearFar)
    }

    /// An inference copy of the current weights.
    pub fn model(&self) -> FakpModel {
        FakpModel::new(self.config.clone(), &self.net, default_device())
    }

    /// Writes the weights (`model.bpk`) and the optimiser state
    /// (`optimizer.bpk`) into `dir`, each atomically.
    ///
    /// # Errors
    /// [`ModelError::Io`] / [`ModelError::Weights`] naming the file.
    pub fn save_state(&self, dir: &Path) -> Result<()> {
        crate::store::save_model(dir, &self.config, &self.net)?;
        let path = dir.join(OPTIMIZER_FILE);
        let tmp = temp_path(&path);
        self.optim.save(&tmp).map_err(|e| ModelError::Weights {
            path: path.clone(),
            reason: format!("{e:?}"),
        })?;
        std::fs::rename(&tmp, &path).map_err(|e| ModelError::io(&path, e))
    }

    /// Restores the weights and optimiser state written by
    /// [`Trainer::save_state`] (the config must be the trainer's).
    ///
    /// # Errors
    /// [`ModelError::Weights`] for missing, corrupt or mismatched files.
    pub fn load_state(&mut self, dir: &Path) -> Result<()> {
        let mut net = FakpNet::new(&self.config, &self.device)?;
        load_weights(&mut net, &dir.join(WEIGHTS_FILE))?;
        let path = dir.join(OPTIMIZER_FILE);
        if !path.is_file() {
            return Err(ModelError::Weights {
                path,
                reason: "no such file".into(),
            });
        }
        let fresh = AdamConfig::new()
            .with_grad_clipping(Some(GradientClippingConfig::Norm(self.clip_norm)))
            .init();
        let optim = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| fresh.load(&path)))
            .map_err(|_| ModelError::Weights {
                path: path.clone(),
                reason: "the file is corrupt (the reader failed)".into(),
            })?
            .map_err(|e| ModelError::Weights {
                path: path.clone(),
                reason: format!("{e:?}"),
            })?;
        self.net = net.train();
        self.optim = optim;
        Ok(())
    }

    /// Loads weights only (e.g. to fine-tune a shipped model).
    ///
    /// # Errors
    /// As [`load_weights`].
    pub fn load_weights(&mut self, path: &Path) -> Result<()> {
        let mut net = FakpNet::new(&self.config, &self.device)?;
        load_weights(&mut net, path)?;
        self.net = net.train();
        Ok(())
    }

    /// Saves the inference weights and config as a model folder.
    ///
    /// # Errors
    /// As [`crate::save_model`].
    pub fn save_model(&self, dir: &Path) -> Result<()> {
        crate::store::save_model(dir, &self.config, &self.net)
    }
}

/// The multi-task loss of `out` and, with a side head, its side loss
/// added at [`LossConfig::side_weight`]: `(total, semantic, keypoints,
/// sides)`.
fn total_loss(
    out: crate::fakp::Output,
    t: &Targets,
    config: &LossConfig,
) -> (
    burn::tensor::Tensor<1>,
    burn::tensor::Tensor<1>,
    burn::tensor::Tensor<1>,
    Option<burn::tensor::Tensor<1>>,
) {
    let (total, sem, kp) = multi_task_loss_with(out.logits, out.offsets, t, config);
    match (out.sides, &t.sides) {
        (Some(logits), Some((target, weight))) => {
            let side = side_loss(logits, target.clone(), weight.clone());
            (
                total + side.clone().mul_scalar(config.side_weight),
                sem,
                kp,
                Some(side),
            )
        }
        _ => (total, sem, kp, None),
    }
}

/// The optimiser-state file of a training checkpoint.
pub const OPTIMIZER_FILE: &str = "optimizer.bpk";

/// The targets of a batch as flat numbers, before any reordering.
struct RawTargets {
    labels: Vec<u8>,
    /// `[M, 4, 3]` row-major.
    offsets: Vec<f32>,
    /// Each point's region as an index into `symmetry` (over the whole
    /// batch), -1 for none.
    region: Vec<i32>,
    symmetry: Vec<affkp_core::Symmetry>,
}

impl RawTargets {
    /// The target tensors; with [`OffsetSymmetry::BestOrdering`] each
    /// region's keypoints are first reordered to match `pred` (its values
    /// only: the reordering is not differentiated). With `sides` (a
    /// network with a side head) the side targets come from the named
    /// order, and with `near_far` the offsets of sided pairs are then put
    /// in near / far order ([`near_far_targets`]).
    fn targets(
        mut self,
        pred: &burn::tensor::Tensor<3>,
        symmetry: OffsetSymmetry,
        sides: bool,
        near_far: bool,
        device: &Device,
    ) -> Result<Targets> {
        if symmetry == OffsetSymmetry::BestOrdering {
            let p = pred
                .clone()
                .into_data()
                .try_to_vec::<f32>()
                .map_err(|e| ModelError::Batch(format!("{e:?}")))?;
            align_to_symmetry(&p, &mut self.offsets, &self.region, &self.symmetry)?;
        }
        let in_region: Vec<bool> = self.region.iter().map(|&r| r >= 0).collect();
        if !sides {
            return Ok(Targets::new(&self.labels, self.offsets, &in_region, device));
        }
        let m = self.labels.len();
        let mut side_t = Vec::with_capacity(2 * m);
        let mut side_w = Vec::with_capacity(2 * m);
        for (i, (&r, &label)) in self.region.iter().zip(&self.labels).enumerate() {
            let (t, w) = match usize::try_from(r).ok().and_then(|k| self.symmetry.get(k)) {
                Some(&sym) => side_targets(&self.offsets[i * 12..i * 12 + 12], label, sym),
                None => ([0.0; 2], [0.0; 2]),
            };
            side_t.extend(t);
            side_w.extend(w);
            if near_far && r >= 0 {
                near_far_targets(&mut self.offsets[i * 12..i * 12 + 12], label);
            }
        }
        Ok(Targets::new(&self.labels, self.offsets, &in_region, device)
            .with_sides(side_t, side_w, device))
    }
}

/// A batch and its targets from training examples.
fn prepare(
    config: &FakpConfig,
    examples: &[&TrainingExample],
    device: &Device,
) -> Result<(Batch, RawTargets)> {
    let inputs: Vec<NetworkInput> = examples
        .iter()
        .map(|e| NetworkInput::from_example(e))
        .collect();
    let refs: Vec<&NetworkInput> = inputs.iter().collect();
    let batch = Batch::new(config, &refs, device)?;
    let mut raw = RawTargets {
        labels: Vec::with_capacity(batch.b * batch.n),
        offsets: Vec::with_capacity(batch.b * batch.n * 12),
        region: Vec::with_capacity(batch.b * batch.n),
        symmetry: Vec::new(),
    };
    for e in examples {
        if e.labels.len() != batch.n
            || e.offsets.dim() != (batch.n, 4, 3)
            || e.region.len() != batch.n
        {
            return Err(ModelError::Batch(
                "an example's targets do not match its points".into(),
            ));
        }
        let base = i32::try_from(raw.symmetry.len())
            .map_err(|_| ModelError::Batch("too many regions in one batch".into()))?;
        let regions = e.sample.regions.len();
        for &r in &e.region {
            if usize::try_from(r).is_ok_and(|k| k >= regions) {
                return Err(ModelError::Batch(format!(
                    "a point's region {r} is not one of the sample's {regions}"
                )));
            }
        }
        raw.labels.extend(e.labels.iter().map(|&l| l.min(6)));
        raw.offsets.extend(e.offsets.iter().copied());
        raw.region
            .extend(e.region.iter().map(|&r| if r >= 0 { base + r } else { -1 }));
        raw.symmetry
            .extend(e.sample.regions.iter().map(|g| g.symmetry));
    }
    Ok((batch, raw))
}

fn scalar(t: burn::tensor::Tensor<1>) -> Result<f64> {
    let v = t
        .into_data()
        .try_to_vec::<f32>()
        .map_err(|e| ModelError::Batch(format!("{e:?}")))?;
    Ok(f64::from(v.first().copied().unwrap_or(f32::NAN)))
}
