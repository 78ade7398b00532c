//! [`FakpConfig`]: every size of FAKP-Net, with the `paper` and `small`
//! presets and the fusion ablation switches.

use burn::config::Config;

use crate::error::ModelError;

/// The version of the model-folder format this crate writes and reads.
/// A config with another `version` is refused by [`crate::load_model`].
pub const FORMAT_VERSION: u32 = 1;

/// The `small` preset's [`FakpConfig::offset_scale_m`]: 5 cm, about the
/// typical distance from a region's points to its keypoints. With raw metres
/// one Adam step at 1e-3 moves a 64-wide output layer's result by several
/// centimetres, as much as the targets themselves; with outputs in units
/// of 5 cm the keypoint loss on 16 fixed samples fell 25 % further in 50
/// steps.
pub const SMALL_OFFSET_SCALE_M: f32 = 0.05;

/// How a network with a side head ([`FakpConfig::side_head`]) gives and
/// reads the offsets of sided keypoint pairs ([`crate::sided_pairs`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SideDecoding {
    /// The offset head gives the pairs in their named order (kp1, kp2);
    /// the side probabilities go with the prediction
    /// ([`crate::Prediction::sides`]), and after voting each region's
    /// sided pairs are put in the order its points' side head says
    /// ([`crate::orient_regions`]). The default.
    Orient,
    /// The offsets as the offset head gives them, the side head unused
    /// (no sides in the prediction).
    Raw,
    /// The offset head gives each sided pair's nearer end first and its
    /// farther end second, which the local geometry decides (the nearer
    /// long side of a blade, whatever it is); the side head names them:
    /// where it says the point is nearer the pair's second keypoint, the
    /// two are exchanged ([`crate::name_pairs`]); the sides go on with the
    /// prediction for [`crate::orient_regions`] as with `Orient`. Training
    /// orders the targets so ([`crate::near_far_targets`]).
    NearFar,
}

/// One set-abstraction level of PointNet++ MSG (multi-scale grouping).
///
/// `npoint` centres are drawn by farthest point sampling from the previous
/// level; around each, for every scale `s`, the first `nsamples[s]` points
/// within `radii_m[s]` are grouped, their features concatenated with their
/// offsets from the centre, passed through the shared MLP `mlps[s]`
/// (1x1 convolution = linear layer, batch norm, ReLU) and max-pooled. The
/// level's feature is the concatenation over scales.
#[derive(Config, Debug, PartialEq)]
pub struct SaConfig {
    /// Number of centres (farthest point sampling).
    pub npoint: usize,
    /// Ball radius of each scale, metres.
    pub radii_m: Vec<f32>,
    /// Points grouped per centre, per scale.
    pub nsamples: Vec<usize>,
    /// Output widths of the shared MLP layers, per scale.
    pub mlps: Vec<Vec<usize>>,
}

impl SaConfig {
    /// The feature width this level outputs (sum of the scales' last widths).
    pub fn out_channels(&self) -> usize {
        self.mlps
            .iter()
            .map(|m| m.last().copied().unwrap_or(0))
            .sum()
    }
}

/// The sizes of FAKP-Net (paper section III, "Feature Encoder"; layer sizes
/// from PVN3D, on which FAKP-Net builds).
///
/// - **RGB**: a ResNet of BasicBlocks (`resnet_blocks`, widths
///   `resnet_widths`) dilated to output stride 8 (layer 3 dilation 2,
///   layer 4 dilation 4), a pyramid pooling module (`psp_bins`, adaptive
///   average pool + 1x1 conv each, bilinear up, concat, 1x1 conv to
///   `psp_out`, ReLU, dropout), `up_channels.len()` upsampling stages
///   (bilinear x2, 3x3 conv, batch norm, PReLU) and a 1x1 conv to
///   `rgb_features`. Each point takes the feature map's value at its pixel
///   by bilinear sampling (so the map may stay below full resolution).
/// - **Geometry**: PointNet++ MSG over the points' xyz with normal and
///   colour as the 6 input features: the `sa` levels, then feature
///   propagation (`fp`, coarsest first) by 3-NN inverse-distance
///   interpolation back to every point.
/// - **DenseFusion**: `f1 = [rgb, geo]`; `f2 = [ReLU(W_r rgb), ReLU(W_g geo)]`
///   of width `fusion_local` each; a global feature from `f1` through
///   `fusion_global` (ReLU after each), averaged over the points and
///   repeated; the point feature is `[f1, f2, global]`.
/// - **Heads**: shared MLPs (linear, batch norm, ReLU) `seg_head` then 7
///   class logits; `kp_head` then 4 x 3 offsets.
///
/// Ablations: `geometry: false` drops PointNet++ and the fusion (the heads
/// see the RGB feature only: the AffKP-like baseline); `rgb: false` drops
/// the RGB branch and the fusion (geometry only).
///
/// JSON round trip: [`Config::save`] / [`Config::load`] (or serde_json).
#[derive(Config, Debug, PartialEq)]
pub struct FakpConfig {
    /// Model-folder format version ([`FORMAT_VERSION`]).
    pub version: u32,
    /// A name for the preset (`"paper"`, `"small"`, ...).
    pub name: String,
    /// Points sampled per image (PVN3D: 12,288).
    pub num_points: usize,
    /// Width of the image the RGB branch sees (the RGB image is resized).
    pub image_width: usize,
    /// Height of the image the RGB branch sees.
    pub image_height: usize,
    /// Use the RGB branch.
    pub rgb: bool,
    /// Use the geometry branch (PointNet++).
    pub geometry: bool,
    /// Subtract the ImageNet mean and divide by its deviation (needed with
    /// ImageNet weights; PVN3D itself never normalises).
    pub imagenet_normalize: bool,
    /// Stem width (7x7 conv, stride 2, then 3x3 max pool, stride 2).
    pub resnet_stem: usize,
    /// BasicBlocks per ResNet layer (ResNet34: `[3, 4, 6, 3]`).
    pub resnet_blocks: Vec<usize>,
    /// Widths of the four ResNet layers (ResNet34: `[64, 128, 256, 512]`).
    pub resnet_widths: Vec<usize>,
    /// Pyramid pooling bins (PSPNet: `[1, 2, 3, 6]`).
    pub psp_bins: Vec<usize>,
    /// Width after the pyramid pooling module (PVN3D: 1024).
    pub psp_out: usize,
    /// Dropout after the pyramid pooling module (PVN3D: 0.3).
    pub psp_dropout: f64,
    /// Widths of the upsampling stages (PVN3D: `[256, 64, 64]`).
    pub up_channels: Vec<usize>,
    /// Per-point RGB feature width (PVN3D: 128).
    pub rgb_features: usize,
    /// PointNet++ set-abstraction levels, finest first.
    pub sa: Vec<SaConfig>,
    /// Feature-propagation MLP widths, coarsest level first (one per SA level).
    pub fp: Vec<Vec<usize>>,
    /// DenseFusion's per-branch width (PVN3D: 256).
    pub fusion_local: usize,
    /// DenseFusion's global MLP widths (PVN3D: `[512, 1024]`).
    pub fusion_global: Vec<usize>,
    /// Segmentation head widths before the 7 logits (PVN3D: `[1024, 512, 128]`).
    pub seg_head: Vec<usize>,
    /// Keypoint-offset head widths before the 12 outputs (PVN3D: `[1024, 512, 256]`).
    pub kp_head: Vec<usize>,
    /// The unit of the keypoint head's raw outputs, metres: the head's 12
    /// outputs are multiplied by it, so that the offsets it must learn
    /// (a few centimetres) are of order one for the layers (`None`: 1 m,
    /// the raw metres of PVN3D and of models written before this field).
    pub offset_scale_m: Option<f32>,
    /// Divide each grouped point's offset from its centre by the ball's
    /// radius before the shared MLP (`normalize_xyz` of the PointNet++
    /// PyTorch implementations), so that the geometry enters the first
    /// layer at the scale of the unit features (normals, colours) rather
    /// than in centimetres (`None`: off, as in models written before this
    /// field).
    pub normalize_xyz: Option<bool>,
    /// Give each feature-propagation MLP, besides the interpolated coarse
    /// feature and the skip feature, the fine point's offsets from its three
    /// coarse neighbours (9 numbers, nearest first, in units of that coarse
    /// level's largest ball radius). A coarse centre's feature can describe
    /// where the keypoints lie from the centre (`kp - c`); the offset a point
    /// must predict is `kp - x = (kp - c) + (c - x)`, and standard PointNet++
    /// feature propagation hands the point no `c - x` at all (`None`: off,
    /// as in PVN3D and in models written before this field).
    pub fp_rel_xyz: Option<bool>,
    /// Give each upsampling stage of the RGB branch, besides the upsampled
    /// coarse map, the ResNet's map at the stage's output stride, as the
    /// skip connections of U-Net (Ronneberger et al. 2015) and FFB6D's
    /// RGB decoder do: layer 1's output at stride 4, the stem's (after its
    /// ReLU) at stride 2, the image itself at stride 1. PVN3D's PSPNet has
    /// none: its per-pixel features come from the stride-8 map alone, where
    /// one cell of a 320 x 240 input spans a blade's whole width, so details
    /// a few pixels wide (a blade's bevel, a hammer's claw) reach the heads
    /// only blurred (`None`: off, as in PVN3D and models written before
    /// this field). The skip's channels enter each stage's 3x3 convolution
    /// as extra inputs.
    pub up_skips: Option<bool>,
    /// Group each finest-level ball from the points in a shuffled order.
    /// PointNet++'s ball query keeps the first `nsample` points within the
    /// radius in index order; PVN3D's data loaders shuffle the sampled
    /// points (`sf_idx`) before the network, so a group is a random subset
    /// of its ball. Clouds sampled from a depth image come in raster order
    /// ([`affkp_core::PointCloud::from_depth`]), where the first points of
    /// a ball are its top image rows: a 4 cm ball on a surface holds about
    /// 75 of 4,096 points, and its 16 form a cap above the centre. With this
    /// option the first level's ball query visits the points in a fixed
    /// pseudo-random order (seeded by the point count: inference stays
    /// deterministic), the coarser levels' points are centres in
    /// farthest-point order, already spread (`None`: off, raster order, as
    /// in models written before this field; the shipped small model was
    /// trained so).
    pub shuffle_points: Option<bool>,
    /// Added to the 7 class logits (label order: background, grasp, cut,
    /// scoop, contain, pound, wrap-grasp) at inference, before the softmax;
    /// training never applies it. A prior correction (logit adjustment,
    /// Menon et al. 2021, "Long-tail learning via logit adjustment") for a
    /// model trained on another class mix than the one it meets, such as
    /// one trained with `affkp train --foreground-share`: entry c is
    /// `ln(pi_infer(c) / pi_train(c))` for the class shares `pi` of the
    /// points (`None`: no shift).
    pub class_logit_bias: Option<Vec<f32>>,
    /// Hidden widths of the side head (not in the paper; `None`: no side
    /// head, as in models written before this field). For every point it
    /// gives two logits: that the point lies nearer kp2 than kp1, and
    /// nearer kp4 than kp3. Which end of a pair is which is what the
    /// offsets learn last: a blade's edge from its spine, a hammer's face
    /// from its claw, whose cue (a bevel, a thinner claw) lies inside one
    /// label, while an L1 loss on 12 offsets gives a centimetre's side
    /// little of its gradient. The side head is trained with a binary
    /// cross-entropy per pair ([`crate::loss::side_loss`]); at inference
    /// its probabilities go with the prediction and
    /// [`crate::orient_regions`] orders each voted region's pairs by them
    /// ([`FakpConfig::side_decoding`]).
    pub side_head: Option<Vec<usize>>,
    /// How the offsets of sided pairs relate to the side head (`None`:
    /// [`SideDecoding::Orient`] with a side head; unused without one).
    pub side_decoding: Option<SideDecoding>,
}

impl FakpConfig {
    /// The paper's network, exactly PVN3D's sizes: dilated ResNet34 + PSP +
    /// three upsampling stages to a 128-d feature per pixel at 640x480;
    /// PointNet++ MSG with the SA table 2048/1024/512/128 and FP back to
    /// 128-d; DenseFusion to 1792-d; both heads; 12,288 points.
    pub fn paper() -> Self {
        let sa = |npoint, r: [f32; 2], mlps: [Vec<usize>; 2]| SaConfig {
            npoint,
            radii_m: r.to_vec(),
            nsamples: vec![16, 32],
            mlps: mlps.to_vec(),
        };
        FakpConfig {
            version: FORMAT_VERSION,
            name: "paper".into(),
            num_points: 12_288,
            image_width: 640,
            image_height: 480,
            rgb: true,
            geometry: true,
            imagenet_normalize: true,
            resnet_stem: 64,
            resnet_blocks: vec![3, 4, 6, 3],
            resnet_widths: vec![64, 128, 256, 512],
            psp_bins: vec![1, 2, 3, 6],
            psp_out: 1024,
            psp_dropout: 0.3,
            up_channels: vec![256, 64, 64],
            rgb_features: 128,
            sa: vec![
                sa(2048, [0.0175, 0.025], [vec![16, 16, 32], vec![32, 32, 64]]),
                sa(1024, [0.025, 0.05], [vec![64, 64, 128], vec![64, 96, 128]]),
                sa(512, [0.05, 0.1], [vec![128, 196, 256], vec![128, 196, 256]]),
                sa(128, [0.1, 0.2], [vec![256, 256, 512], vec![256, 384, 512]]),
            ],
            fp: vec![
                vec![512, 512],
                vec![512, 512],
                vec![256, 256],
                vec![128, 128],
            ],
            fusion_local: 256,
            fusion_global: vec![512, 1024],
            seg_head: vec![1024, 512, 128],
            kp_head: vec![1024, 512, 256],
            offset_scale_m: None,
            normalize_xyz: None,
            fp_rel_xyz: None,
            up_skips: None,
            shuffle_points: Some(true),
            class_logit_bias: None,
            side_head: None,
            side_decoding: None,
        }
    }

    /// The same structure with fewer channels, 4,096 points and a 160x120
    /// RGB input, sized so that a 2-core CPU trains it in hours: ResNet18-like
    /// at widths 16..128, PSP to 128, two upsampling stages (the map stays at
    /// half the input resolution and is sampled bilinearly at the points),
    /// four SA levels 1024/256/64/16, DenseFusion to 448-d, heads of 128/64;
    /// keypoint offsets in units of [`SMALL_OFFSET_SCALE_M`] and grouped
    /// offsets in ball radii ([`FakpConfig::normalize_xyz`]: on 96 training
    /// scenes it lowered the held-out focal loss by a quarter after 80 steps);
    /// feature propagation with the points' offsets from their coarse
    /// neighbours ([`FakpConfig::fp_rel_xyz`]).
    pub fn small() -> Self {
        let sa = |npoint, r: [f32; 2], n: [usize; 2], mlps: [Vec<usize>; 2]| SaConfig {
            npoint,
            radii_m: r.to_vec(),
            nsamples: n.to_vec(),
            mlps: mlps.to_vec(),
        };
        FakpConfig {
            version: FORMAT_VERSION,
            name: "small".into(),
            num_points: 4096,
            image_width: 160,
            image_height: 120,
            rgb: true,
            geometry: true,
            imagenet_normalize: true,
            resnet_stem: 16,
            resnet_blocks: vec![2, 2, 2, 2],
            resnet_widths: vec![16, 32, 64, 128],
            psp_bins: vec![1, 2, 3, 6],
            psp_out: 128,
            psp_dropout: 0.1,
            up_channels: vec![64, 32],
            rgb_features: 64,
            sa: vec![
                sa(
                    1024,
                    [0.02, 0.04],
                    [16, 16],
                    [vec![16, 16, 32], vec![16, 16, 32]],
                ),
                sa(
                    256,
                    [0.04, 0.08],
                    [16, 16],
                    [vec![32, 32, 64], vec![32, 32, 64]],
                ),
                sa(
                    64,
                    [0.08, 0.16],
                    [16, 16],
                    [vec![64, 64, 128], vec![64, 64, 128]],
                ),
                sa(
                    16,
                    [0.16, 0.32],
                    [8, 16],
                    [vec![128, 128, 128], vec![128, 128, 128]],
                ),
            ],
            fp: vec![vec![128, 128], vec![128, 128], vec![64, 64], vec![64, 64]],
            fusion_local: 64,
            fusion_global: vec![128, 256],
            seg_head: vec![128, 64, 64],
            kp_head: vec![128, 64, 64],
            offset_scale_m: Some(SMALL_OFFSET_SCALE_M),
            normalize_xyz: Some(true),
            fp_rel_xyz: Some(true),
            up_skips: None,
            shuffle_points: Some(true),
            class_logit_bias: None,
            side_head: None,
            side_decoding: None,
        }
    }

    /// A preset by name: `"paper"` or `"small"`.
    ///
    /// # Errors
    /// [`ModelError::InvalidConfig`] for any other name.
    pub fn preset(name: &str) -> Result<Self, ModelError> {
        match name {
            "paper" => Ok(Self::paper()),
            "small" => Ok(Self::small()),
            other => Err(ModelError::InvalidConfig(format!(
                "unknown preset {other:?} (allowed: \"paper\", \"small\")"
            ))),
        }
    }

    /// The per-point feature width the RGB branch gives (0 when off).
    pub fn rgb_width(&self) -> usize {
        if self.rgb { self.rgb_features } else { 0 }
    }

    /// The per-point feature width the geometry branch gives (0 when off).
    pub fn geometry_width(&self) -> usize {
        if self.geometry {
            self.fp.last().and_then(|m| m.last().copied()).unwrap_or(0)
        } else {
            0
        }
    }

    /// Whether DenseFusion runs (both branches on).
    pub fn fuses(&self) -> bool {
        self.rgb && self.geometry
    }

    /// The width of the feature the heads see: `r + g + 2 local + global`
    /// with fusion (1792 for the paper), else the one branch's width.
    pub fn point_feature_width(&self) -> usize {
        if self.fuses() {
            self.rgb_width()
                + self.geometry_width()
                + 2 * self.fusion_local
                + self.fusion_global.last().copied().unwrap_or(0)
        } else {
            self.rgb_width() + self.geometry_width()
        }
    }

    /// The channels of the skip feature that upsampling stage `k` (0 =
    /// the first, from stride 8 to 4) receives with
    /// [`FakpConfig::up_skips`]: layer 1's width, the stem's, then the
    /// image's 3; 0 without skips.
    pub fn up_skip_channels(&self, k: usize) -> usize {
        if !self.up_skips.unwrap_or(false) {
            return 0;
        }
        match k {
            0 => self.resnet_widths.first().copied().unwrap_or(0),
            1 => self.resnet_stem,
            _ => 3,
        }
    }

    /// Checks every size, so that building the network cannot fail.
    ///
    /// # Errors
    /// [`ModelError::Version`] for another format version,
    /// [`ModelError::InvalidConfig`] naming the first bad field.
    pub fn validate(&self) -> Result<(), ModelError> {
        if self.up_skips.unwrap_or(false) && !self.rgb {
            return Err(ModelError::InvalidConfig(
                "up_skips: needs the RGB branch (rgb: true)".into(),
            ));
        }
        if self.version != FORMAT_VERSION {
            return Err(ModelError::Version {
                found: self.version,
                expected: FORMAT_VERSION,
            });
        }
        let bad =
            |field: &str, why: &str| Err(ModelError::InvalidConfig(format!("{field}: {why}")));
        if !self.rgb && !self.geometry {
            return bad("rgb/geometry", "at least one branch must be on");
        }
        if self.num_points == 0 || self.num_points > 1 << 20 {
            return bad("num_points", "must be in 1..=1048576");
        }
        if self.rgb {
            if self.image_width < 16 || self.image_height < 16 {
                return bad("image_width/height", "must be at least 16");
            }
            if self.image_width > 4096 || self.image_height > 4096 {
                return bad("image_width/height", "must be at most 4096");
            }
            if self.resnet_blocks.len() != 4 || self.resnet_widths.len() != 4 {
                return bad("resnet_blocks/widths", "need four layers each");
            }
            if self.resnet_blocks.contains(&0) {
                return bad("resnet_blocks", "every layer needs at least one block");
            }
            if self.up_channels.len() > 3 {
                return bad(
                    "up_channels",
                    "at most 3 stages (the map reaches full input size)",
                );
            }
            if self.psp_bins.contains(&0) {
                return bad("psp_bins", "bins must be >= 1");
            }
            if !(0.0..1.0).contains(&self.psp_dropout) {
                return bad("psp_dropout", "must be in [0, 1)");
            }
            let widths = [self.resnet_stem, self.psp_out, self.rgb_features];
            if widths.contains(&0)
                || self.resnet_widths.contains(&0)
                || self.up_channels.contains(&0)
            {
                return bad("rgb widths", "must be >= 1");
            }
        }
        if self.geometry {
            if self.sa.is_empty() || self.sa.len() != self.fp.len() {
                return bad("sa/fp", "need as many FP levels as SA levels (>= 1)");
            }
            for (l, s) in self.sa.iter().enumerate() {
                let n = s.radii_m.len();
                if n == 0 || s.nsamples.len() != n || s.mlps.len() != n {
                    return bad(
                        &format!("sa[{l}]"),
                        "radii_m, nsamples, mlps need one entry per scale",
                    );
                }
                if s.npoint == 0
                    || s.nsamples.iter().any(|&k| k == 0 || k > 1024)
                    || s.mlps.iter().any(|m| m.is_empty() || m.contains(&0))
                    || s.radii_m.iter().any(|r| !(r.is_finite() && *r > 0.0))
                {
                    return bad(
                        &format!("sa[{l}]"),
                        "sizes must be >= 1 (nsample <= 1024), radii finite and > 0",
                    );
                }
            }
            if self.fp.iter().any(|m| m.is_empty() || m.contains(&0)) {
                return bad("fp", "every level needs widths >= 1");
            }
        }
        if self.fuses()
            && (self.fusion_local == 0
                || self.fusion_global.is_empty()
                || self.fusion_global.contains(&0))
        {
            return bad("fusion", "widths must be >= 1");
        }
        if self.seg_head.contains(&0) || self.kp_head.contains(&0) {
            return bad("seg_head/kp_head", "widths must be >= 1");
        }
        if self.side_head.as_ref().is_some_and(|w| w.contains(&0)) {
            return bad("side_head", "widths must be >= 1");
        }
        if self.side_head.is_none() && self.side_decoding == Some(SideDecoding::NearFar) {
            return bad(
                "side_decoding",
                "near-far offsets need a side head to name them (side_head)",
            );
        }
        if let Some(s) = self.offset_scale_m
            && !(s.is_finite() && s > 0.0)
        {
            return bad("offset_scale_m", "must be finite and > 0 (or absent: 1 m)");
        }
        if let Some(b) = &self.class_logit_bias
            && (b.len() != crate::input::NUM_CLASSES || !b.iter().all(|x| x.is_finite()))
        {
            return bad(
                "class_logit_bias",
                "needs 7 finite numbers, one per class in label order (or absent)",
            );
        }
        Ok(())
    }
}

/// The logit adjustment for [`FakpConfig::class_logit_bias`] from class
/// counts: entry c is `ln(pi_infer(c) / pi_train(c))`, with `pi` each
/// count over its total (Menon et al. 2021). `infer` counts the points of
/// each class as inference meets them (for uniform sampling: the valid
/// pixels' labels), `train` as training saw them (the sampled points'
/// labels). A class absent from either side gets 0 (nothing to correct),
/// as do all classes when either side is empty.
///
/// ```
/// use affkp_model::prior_correction;
///
/// // Training saw the foreground 5 times as often as inference will.
/// let b = prior_correction(&[90, 10, 0, 0, 0, 0, 0], &[50, 50, 0, 0, 0, 0, 0]);
/// assert!((b[0] - (0.9f32 / 0.5).ln()).abs() < 1e-6);
/// assert!((b[1] - (0.1f32 / 0.5).ln()).abs() < 1e-6);
/// assert_eq!(&b[2..], &[0.0; 5]);
/// ```
pub fn prior_correction(
    infer: &[u64; crate::input::NUM_CLASSES],
    train: &[u64; crate::input::NUM_CLASSES],
) -> Vec<f32> {
    let (ti, tt) = (infer.iter().sum::<u64>(), train.iter().sum::<u64>());
    infer
        .iter()
        .zip(train)
        .map(|(&i, &t)| {
            if i == 0 || t == 0 || ti == 0 || tt == 0 {
                0.0
            } else {
                ((i as f64 / ti as f64) / (t as f64 / tt as f64)).ln() as f32
            }
        })
        .collect()
}
