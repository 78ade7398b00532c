//! [`FakpNet`]: the RGB branch, the geometry branch, DenseFusion and the two
//! heads, as one burn module; [`Batch`]: inputs turned into tensors and
//! index plans.

use burn::module::{Module, Param};
use burn::nn::{Linear, LinearConfig};
use burn::tensor::activation::{relu, sigmoid, softmax};
use burn::tensor::{Device, Tensor, TensorData};
use ndarray::{Array2, Array3};
use rayon::prelude::*;

use crate::config::FakpConfig;
use crate::error::{ModelError, Result};
use crate::input::{NUM_CLASSES, NetworkInput, Prediction};
use crate::pointnet::{
    FP_REL_FEATURES, GeometryPlan, POINT_FEATURES, PointNet2, SharedMlp, int_tensor,
};
use crate::rgb::RgbBranch;

/// ImageNet channel means (torchvision), applied when
/// [`FakpConfig::imagenet_normalize`] is on.
pub const IMAGENET_MEAN: [f32; 3] = [0.485, 0.456, 0.406];
/// ImageNet channel deviations (torchvision).
pub const IMAGENET_STD: [f32; 3] = [0.229, 0.224, 0.225];

/// DenseFusion (Wang et al. 2019, as in PVN3D): local features of both
/// branches and a global feature averaged over the points.
#[derive(Module, Debug)]
pub struct DenseFusion {
    /// RGB feature to `fusion_local`.
    pub rgb_local: Linear,
    /// Geometry feature to `fusion_local`.
    pub geo_local: Linear,
    /// The global MLP over `[rgb, geo]`.
    pub global: Vec<Linear>,
}

impl DenseFusion {
    fn new(c: &FakpConfig, device: &Device) -> Self {
        let (r, g) = (c.rgb_width(), c.geometry_width());
        let mut w = r + g;
        let global = c
            .fusion_global
            .iter()
            .map(|&o| {
                let l = LinearConfig::new(w, o).init(device);
                w = o;
                l
            })
            .collect();
        DenseFusion {
            rgb_local: LinearConfig::new(r, c.fusion_local).init(device),
            geo_local: LinearConfig::new(g, c.fusion_local).init(device),
            global,
        }
    }

    /// `[f1, f2, global]` for `b` samples of `n` points each, with the
    /// global part kept once per sample (see [`Fused`]).
    fn forward(&self, rgb: Tensor<2>, geo: Tensor<2>, b: usize, n: usize) -> Fused {
        let f1 = Tensor::cat(vec![rgb.clone(), geo.clone()], 1);
        let f2 = Tensor::cat(
            vec![
                relu(self.rgb_local.forward(rgb)),
                relu(self.geo_local.forward(geo)),
            ],
            1,
        );
        let mut gl = f1.clone();
        for l in &self.global {
            gl = relu(l.forward(gl));
        }
        let c = gl.dims()[1];
        let gl = gl.reshape([b, n, c]).mean_dim(1).reshape([b, c]);
        Fused {
            local: Tensor::cat(vec![f1, f2], 1),
            global: Some(gl),
            b,
            n,
        }
    }
}

/// The per-point feature the heads read, `[B * N, C]`, stored as its
/// per-point columns and, with DenseFusion, the global feature once per
/// sample: the full feature of point i of sample s is
/// `[local_(s N + i), global_s]` (DenseFusion's `[f1, f2, global]`).
///
/// A head's first linear layer splits over the two parts,
/// `[l, g] W + c = l W_l + (g W_g + c)`, and the second term is one row
/// per sample, not per point: for `small` that halves the heads' work
/// (the global part is 256 of the 512 columns), with the same outputs as
/// the materialised feature up to float rounding.
#[derive(Clone, Debug)]
pub struct Fused {
    /// The per-point columns `[B * N, C_local]`.
    pub local: Tensor<2>,
    /// The global feature `[B, C_global]` (absent without DenseFusion).
    pub global: Option<Tensor<2>>,
    /// Samples.
    pub b: usize,
    /// Points per sample.
    pub n: usize,
}

impl Fused {
    /// A feature with no global part.
    pub fn local(local: Tensor<2>, b: usize, n: usize) -> Self {
        Fused {
            local,
            global: None,
            b,
            n,
        }
    }

    /// The same feature cut from the autodiff graph: what is computed
    /// from it sends no gradient back.
    pub fn detached(&self) -> Self {
        Fused {
            local: self.local.clone().detach(),
            global: self.global.clone().map(Tensor::detach),
            b: self.b,
            n: self.n,
        }
    }

    /// The full per-point feature `[B * N, C_local + C_global]`, the
    /// global row repeated for every point of its sample.
    pub fn materialise(&self) -> Tensor<2> {
        match &self.global {
            None => self.local.clone(),
            Some(g) => {
                let c = g.dims()[1];
                let rows = g
                    .clone()
                    .reshape([self.b, 1, c])
                    .repeat_dim(1, self.n)
                    .reshape([self.b * self.n, c]);
                Tensor::cat(vec![self.local.clone(), rows], 1)
            }
        }
    }

    /// `linear` applied to every row of the full feature, the global
    /// part's product computed once per sample.
    fn linear(&self, linear: &Linear) -> Tensor<2> {
        let Some(g) = &self.global else {
            return linear.forward(self.local.clone());
        };
        let w = linear.weight.val();
        let [d_in, d_out] = w.dims();
        let cl = self.local.dims()[1];
        let mut per_sample = g.clone().matmul(w.clone().slice([cl..d_in, 0..d_out]));
        if let Some(bias) = &linear.bias {
            per_sample = per_sample + bias.val().reshape([1, d_out]);
        }
        let rows = self.local.clone().matmul(w.slice([0..cl, 0..d_out]));
        (rows.reshape([self.b, self.n, d_out]) + per_sample.reshape([self.b, 1, d_out]))
            .reshape([self.b * self.n, d_out])
    }
}

/// A head: a shared MLP and a final linear layer.
#[derive(Module, Debug)]
pub struct Head {
    /// Linear + batch norm + ReLU layers.
    pub mlp: SharedMlp,
    /// The output layer.
    pub out: Linear,
}

impl Head {
    fn new(c_in: usize, widths: &[usize], c_out: usize, device: &Device) -> Self {
        let last = widths.last().copied().unwrap_or(c_in);
        Head {
            mlp: SharedMlp::new(c_in, widths, device),
            out: LinearConfig::new(last, c_out).init(device),
        }
    }

    /// The head on a materialised feature `[M, C]`.
    pub fn forward(&self, x: Tensor<2>) -> Tensor<2> {
        self.out.forward(self.mlp.forward(x))
    }

    /// The head on a [`Fused`] feature: the same outputs as
    /// `forward(f.materialise())` (up to float rounding), with the first
    /// layer split over the per-point and per-sample parts.
    pub fn forward_fused(&self, f: &Fused) -> Tensor<2> {
        let mut layers = self.mlp.layers.iter();
        let Some(first) = layers.next() else {
            return f.linear(&self.out);
        };
        let x = layers.fold(first.activate(f.linear(&first.linear)), |x, l| l.forward(x));
        self.out.forward(x)
    }
}

/// FAKP-Net (paper section III): per-point class logits and keypoint
/// offsets from an RGB image and a point cloud with normals and colours.
///
/// Built from a [`FakpConfig`] with [`FakpNet::new`]; on a device with
/// autodiff (`Device::flex().autodiff()`) it trains (batch norm uses batch
/// statistics, dropout is on), on a plain device or after
/// [`Module::valid`] it infers.
#[derive(Module, Debug)]
pub struct FakpNet {
    /// The RGB branch (absent when `rgb: false`).
    pub rgb: Option<RgbBranch>,
    /// PointNet++ (absent when `geometry: false`).
    pub geometry: Option<PointNet2>,
    /// DenseFusion (present when both branches are).
    pub fusion: Option<DenseFusion>,
    /// Segmentation head: 7 logits per point.
    pub seg: Head,
    /// Keypoint-offset head: 4 x 3 offsets per point.
    pub kp: Head,
    /// Side head: 2 logits per point, that the point lies nearer kp2 than
    /// kp1 and nearer kp4 than kp3 (present when
    /// [`FakpConfig::side_head`] is set).
    pub side: Option<Head>,
    /// [`FakpConfig::offset_scale_m`]: the head's outputs times this are
    /// the offsets in metres.
    #[module(skip)]
    pub offset_scale_m: Option<f32>,
    /// Whether the side head reads a detached copy of the fused feature,
    /// so that its loss trains the side head alone and no gradient reaches
    /// the trunk (`Trainer::with_side_head_only`). Inference is the same
    /// either way.
    #[module(skip)]
    pub side_detached: bool,
}

/// The network's raw outputs for a batch.
#[derive(Clone, Debug)]
pub struct Output {
    /// Class logits `[B * N, 7]`.
    pub logits: Tensor<2>,
    /// Offsets `[B * N, 4, 3]`, metres (`kp_j - x_i`).
    pub offsets: Tensor<3>,
    /// Side logits `[B * N, 2]` (with a side head): that the point lies
    /// nearer kp2 than kp1, and nearer kp4 than kp3.
    pub sides: Option<Tensor<2>>,
}

impl FakpNet {
    /// Builds the network on `device` with fresh (seeded by the device's
    /// seed) weights.
    ///
    /// # Errors
    /// The errors of [`FakpConfig::validate`].
    pub fn new(config: &FakpConfig, device: &Device) -> Result<Self> {
        config.validate()?;
        let width = config.point_feature_width();
        Ok(FakpNet {
            rgb: config.rgb.then(|| RgbBranch::new(config, device)),
            geometry: config.geometry.then(|| PointNet2::new(config, device)),
            fusion: config.fuses().then(|| DenseFusion::new(config, device)),
            seg: Head::new(width, &config.seg_head, NUM_CLASSES, device),
            kp: Head::new(width, &config.kp_head, 12, device),
            side: config
                .side_head
                .as_ref()
                .map(|w| Head::new(width, w, 2, device)),
            offset_scale_m: config.offset_scale_m,
            side_detached: false,
        })
    }

    /// Turns on [`FakpConfig::fp_rel_xyz`] in a network trained without
    /// it, keeping what it computes: each feature-propagation MLP's first
    /// linear layer gains the 9 input rows of the relative offsets, all
    /// zero, so the widened network gives exactly the outputs it gave
    /// before, and fine-tuning can then learn to use the offsets (the
    /// gradient of a zero weight is not zero). `config` is the network's
    /// present config; returns the network and its config with the option
    /// on.
    ///
    /// # Errors
    /// [`ModelError::InvalidConfig`] when `config` already has the option
    /// on, or has no geometry branch.
    pub fn graft_fp_rel_xyz(mut self, config: &FakpConfig) -> Result<(Self, FakpConfig)> {
        if config.fp_rel_xyz.unwrap_or(false) {
            return Err(ModelError::InvalidConfig(
                "fp_rel_xyz is on already: nothing to graft".into(),
            ));
        }
        let Some(geo) = self.geometry.as_mut() else {
            return Err(ModelError::InvalidConfig(
                "fp_rel_xyz needs the geometry branch (geometry: true)".into(),
            ));
        };
        for mlp in &mut geo.fp {
            let Some(first) = mlp.layers.first_mut() else {
                return Err(ModelError::InvalidConfig(
                    "a feature-propagation MLP without layers".into(),
                ));
            };
            let w = first.linear.weight.val();
            let [_, out] = w.dims();
            let zeros = Tensor::<2>::zeros([FP_REL_FEATURES, out], &w.device());
            // Detached: a parameter must be a leaf of the autodiff graph.
            first.linear.weight = Param::from_tensor(Tensor::cat(vec![w, zeros], 0).detach());
        }
        let mut widened = config.clone();
        widened.fp_rel_xyz = Some(true);
        widened.validate()?;
        Ok((self, widened))
    }

    /// Turns on [`FakpConfig::up_skips`] in a network trained without
    /// them, keeping what it computes: each upsampling stage's 3x3
    /// convolution gains the input channels of its skip feature with zero
    /// weights, so the widened network gives exactly the outputs it gave
    /// before, and fine-tuning can then learn to use the skips (the
    /// gradient of a zero weight is not zero). `config` is the network's
    /// present config; returns the network and its config with the option
    /// on.
    ///
    /// # Errors
    /// [`ModelError::InvalidConfig`] when `config` already has the option
    /// on, or has no RGB branch.
    pub fn graft_up_skips(mut self, config: &FakpConfig) -> Result<(Self, FakpConfig)> {
        if config.up_skips.unwrap_or(false) {
            return Err(ModelError::InvalidConfig(
                "up_skips is on already: nothing to graft".into(),
            ));
        }
        let mut widened = config.clone();
        widened.up_skips = Some(true);
        widened.validate()?;
        let Some(rgb) = self.rgb.as_mut() else {
            return Err(ModelError::InvalidConfig(
                "up_skips needs the RGB branch (rgb: true)".into(),
            ));
        };
        for (k, stage) in rgb.up.iter_mut().enumerate() {
            let w = stage.conv.weight.val();
            let [out, _, kh, kw] = w.dims();
            let extra = widened.up_skip_channels(k);
            let zeros = Tensor::<4>::zeros([out, extra, kh, kw], &w.device());
            // Detached: a parameter must be a leaf of the autodiff graph.
            stage.conv.weight = Param::from_tensor(Tensor::cat(vec![w, zeros], 1).detach());
        }
        Ok((self, widened))
    }

    /// Adds a side head ([`FakpConfig::side_head`], hidden widths `widths`)
    /// with fresh weights to a network trained without one; everything
    /// else it computes is unchanged. `config` is the network's present
    /// config; returns the network and its config with the head.
    ///
    /// # Errors
    /// [`ModelError::InvalidConfig`] when the network has a side head
    /// already, or for a zero width.
    pub fn graft_side_head(
        mut self,
        config: &FakpConfig,
        widths: &[usize],
        device: &Device,
    ) -> Result<(Self, FakpConfig)> {
        if config.side_head.is_some() || self.side.is_some() {
            return Err(ModelError::InvalidConfig(
                "side_head is there already: nothing to graft".into(),
            ));
        }
        let mut widened = config.clone();
        widened.side_head = Some(widths.to_vec());
        widened.validate()?;
        self.side = Some(Head::new(config.point_feature_width(), widths, 2, device));
        Ok((self, widened))
    }

    /// Runs the network on a prepared batch.
    pub fn forward(&self, batch: &Batch) -> Output {
        let (b, n) = (batch.b, batch.n);
        let rgb = self.rgb.as_ref().map(|r| {
            let map = r.forward(batch.images.clone());
            let [bb, c, h, w] = map.dims();
            let flat = map.permute([0, 2, 3, 1]).reshape([bb * h * w, c]);
            let taps = flat
                .select(0, int_tensor(&batch.taps.index, &batch.device))
                .reshape([b * n, 4, c]);
            let w = Tensor::<3>::from_data(
                TensorData::new(batch.taps.weight.clone(), [b * n, 4, 1]),
                &batch.device,
            );
            (taps * w).sum_dim(1).reshape([b * n, c])
        });
        let geo = self
            .geometry
            .as_ref()
            .zip(batch.plan.as_ref())
            .map(|(g, plan)| g.forward(plan, batch.features.clone()));
        let feat = match (rgb, geo, &self.fusion) {
            (Some(r), Some(g), Some(f)) => f.forward(r, g, b, n),
            (Some(r), Some(g), None) => Fused::local(Tensor::cat(vec![r, g], 1), b, n),
            (Some(r), None, _) => Fused::local(r, b, n),
            (None, Some(g), _) => Fused::local(g, b, n),
            (None, None, _) => unreachable!("validated: one branch at least"),
        };
        let logits = self.seg.forward_fused(&feat);
        let mut raw = self.kp.forward_fused(&feat);
        if let Some(s) = self.offset_scale_m {
            raw = raw.mul_scalar(s);
        }
        let offsets = raw.reshape([b * n, 4, 3]);
        let sides = self.side.as_ref().map(|h| {
            if self.side_detached {
                h.forward_fused(&feat.detached())
            } else {
                h.forward_fused(&feat)
            }
        });
        Output {
            logits,
            offsets,
            sides,
        }
    }
}

/// Bilinear taps of each point into the RGB feature map: four flattened
/// `[B * h * w]` row indices and weights per point.
#[derive(Clone, Debug, Default)]
pub struct Taps {
    /// `4 * B * N` row indices.
    pub index: Vec<i64>,
    /// `4 * B * N` weights (each four sum to 1).
    pub weight: Vec<f32>,
}

/// A batch of inputs as tensors: resized, normalised images, the 6 point
/// features, the geometry plan and the bilinear taps.
#[derive(Clone, Debug)]
pub struct Batch {
    /// Samples.
    pub b: usize,
    /// Points per sample.
    pub n: usize,
    /// Images `[B, 3, H, W]` at the config's input size.
    pub images: Tensor<4>,
    /// Point features `[B * N, 6]`: normal, colour.
    pub features: Tensor<2>,
    /// PointNet++ indices (absent without the geometry branch).
    pub plan: Option<GeometryPlan>,
    /// Feature-map taps (empty without the RGB branch).
    pub taps: Taps,
    /// The device the tensors live on.
    pub device: Device,
}

/// The feature map size the RGB branch gives for an input of `h x w`:
/// three stride-2 steps (ceil), then x2 per upsampling stage.
pub fn feature_map_size(config: &FakpConfig) -> (usize, usize) {
    let down = |x: usize| x.div_ceil(2).div_ceil(2).div_ceil(2);
    let up = 1 << config.up_channels.len();
    (
        down(config.image_height) * up,
        down(config.image_width) * up,
    )
}

impl Batch {
    /// Prepares `inputs` (all with the same number of points) for `config`
    /// on `device`.
    ///
    /// # Errors
    /// [`ModelError::Batch`] for an empty batch or mixed point counts; the
    /// errors of [`NetworkInput::validate`].
    pub fn new(config: &FakpConfig, inputs: &[&NetworkInput], device: &Device) -> Result<Self> {
        let b = inputs.len();
        let Some(first) = inputs.first() else {
            return Err(ModelError::Batch("no inputs".into()));
        };
        let n = first.len();
        for (k, x) in inputs.iter().enumerate() {
            x.validate()?;
            if x.len() != n {
                return Err(ModelError::Batch(format!(
                    "input {k} has {} points, input 0 has {n}: a batch needs equal counts",
                    x.len()
                )));
            }
        }
        let (hi, wi) = (config.image_height, config.image_width);
        let images: Vec<Vec<f32>> = inputs
            .par_iter()
            .map(|x| resize_normalise(x, wi, hi, config.imagenet_normalize))
            .collect();
        let images =
            Tensor::<4>::from_data(TensorData::new(images.concat(), [b, 3, hi, wi]), device);
        let mut feats = Vec::with_capacity(b * n * POINT_FEATURES);
        for x in inputs {
            for i in 0..n {
                for a in 0..3 {
                    feats.push(x.normals[[i, a]]);
                }
                for a in 0..3 {
                    feats.push(x.colors[[i, a]]);
                }
            }
        }
        let features =
            Tensor::<2>::from_data(TensorData::new(feats, [b * n, POINT_FEATURES]), device);
        let plan = config.geometry.then(|| {
            let xyz: Vec<Vec<[f32; 3]>> = inputs.iter().map(|x| x.xyz()).collect();
            GeometryPlan::new(config, &xyz)
        });
        let taps = if config.rgb {
            taps(config, inputs)
        } else {
            Taps::default()
        };
        Ok(Batch {
            b,
            n,
            images,
            features,
            plan,
            taps,
            device: device.clone(),
        })
    }
}

/// The bilinear taps of every point (half-pixel centres, clamped at the
/// border).
fn taps(config: &FakpConfig, inputs: &[&NetworkInput]) -> Taps {
    let (h, w) = feature_map_size(config);
    let mut t = Taps::default();
    for (bi, x) in inputs.iter().enumerate() {
        let (w0, h0) = (x.rgb.width() as f32, x.rgb.height() as f32);
        for i in 0..x.len() {
            let fx =
                ((x.pixels[[i, 0]] as f32 + 0.5) * w as f32 / w0 - 0.5).clamp(0.0, (w - 1) as f32);
            let fy =
                ((x.pixels[[i, 1]] as f32 + 0.5) * h as f32 / h0 - 0.5).clamp(0.0, (h - 1) as f32);
            let (x0, y0) = (fx.floor() as usize, fy.floor() as usize);
            let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
            let (ax, ay) = (fx - x0 as f32, fy - y0 as f32);
            let base = bi * h * w;
            for (yy, xx, wt) in [
                (y0, x0, (1.0 - ax) * (1.0 - ay)),
                (y0, x1, ax * (1.0 - ay)),
                (y1, x0, (1.0 - ax) * ay),
                (y1, x1, ax * ay),
            ] {
                t.index.push((base + yy * w + xx) as i64);
                t.weight.push(wt);
            }
        }
    }
    t
}

/// The image resized to `w x h` by area averaging (each output pixel the
/// mean of the input pixels its footprint covers, weighted by overlap),
/// scaled to [0, 1] and optionally ImageNet-normalised, planar `[3, h, w]`.
fn resize_normalise(x: &NetworkInput, w: usize, h: usize, imagenet: bool) -> Vec<f32> {
    let src = x.rgb.as_array();
    let (w0, h0) = (x.rgb.width(), x.rgb.height());
    let spans = |n_out: usize, n_in: usize| -> Vec<Vec<(usize, f32)>> {
        let s = n_in as f32 / n_out as f32;
        (0..n_out)
            .map(|o| {
                let (a, b) = (o as f32 * s, (o + 1) as f32 * s);
                let mut v = Vec::new();
                let mut i = a.floor() as usize;
                while (i as f32) < b && i < n_in {
                    let lo = (i as f32).max(a);
                    let hi = ((i + 1) as f32).min(b);
                    if hi > lo {
                        v.push((i, (hi - lo) / s));
                    }
                    i += 1;
                }
                v
            })
            .collect()
    };
    let (sx, sy) = (spans(w, w0), spans(h, h0));
    let mut out = vec![0f32; 3 * h * w];
    for (oy, ry) in sy.iter().enumerate() {
        for (ox, rx) in sx.iter().enumerate() {
            let mut acc = [0f32; 3];
            for &(iy, wy) in ry {
                for &(ix, wx) in rx {
                    let wt = wy * wx;
                    for c in 0..3 {
                        acc[c] += wt * f32::from(src[[iy, ix, c]]);
                    }
                }
            }
            for c in 0..3 {
                let mut v = acc[c] / 255.0;
                if imagenet {
                    v = (v - IMAGENET_MEAN[c]) / IMAGENET_STD[c];
                }
                out[c * h * w + oy * w + ox] = v;
            }
        }
    }
    out
}

/// Turns the outputs of a batch of one into a [`Prediction`], with a side
/// head's probabilities `[N, 2]` (sigmoid of its logits) in its `sides`.
pub(crate) fn to_prediction(out: Output, n: usize) -> Result<Prediction> {
    let sides = match out.sides {
        Some(logits) => {
            let v = sigmoid(logits)
                .into_data()
                .try_to_vec::<f32>()
                .map_err(|e| ModelError::Batch(format!("sides: {e:?}")))?;
            Some(Array2::from_shape_vec((n, 2), v).map_err(|e| ModelError::Batch(e.to_string()))?)
        }
        None => None,
    };
    let probs = softmax(out.logits, 1).into_data();
    let offs = out.offsets.into_data();
    let probs = probs
        .try_to_vec::<f32>()
        .map_err(|e| ModelError::Batch(format!("probabilities: {e:?}")))?;
    let offs = offs
        .try_to_vec::<f32>()
        .map_err(|e| ModelError::Batch(format!("offsets: {e:?}")))?;
    let p = Prediction {
        probabilities: Array2::from_shape_vec((n, NUM_CLASSES), probs)
            .map_err(|e| ModelError::Batch(e.to_string()))?,
        offsets: Array3::from_shape_vec((n, 4, 3), offs)
            .map_err(|e| ModelError::Batch(e.to_string()))?,
        sides,
    };
    p.validate(n)?;
    Ok(p)
}
