//! FAKP-Net for affkp: the network contract ([`NetworkInput`] ->
//! [`Prediction`] through [`AffordanceNetwork`]), a ground-truth stand-in,
//! and FAKP-Net itself in [burn](https://burn.dev) on a pure-Rust CPU
//! backend (or a GPU through the `wgpu` feature), trainable on a laptop
//! with the paper's losses.
//!
//! # The network (Dong et al., "3D Affordance Keypoint Detection for
//! Robotic Manipulation", section III)
//!
//! From one RGB-D frame, N points are sampled from the depth image (each
//! with its normal, colour and pixel). An RGB branch (PSPNet on a dilated
//! ResNet) gives a feature per pixel, sampled at each point's pixel; a
//! geometry branch (PointNet++ MSG over the points with normals and
//! colours) gives a feature per point; DenseFusion joins both; two shared
//! MLP heads predict, per point, the probabilities of the 7 classes
//! (0 background, 1 grasp, 2 cut, 3 scoop, 4 contain, 5 pound, 6 wrap-grasp)
//! and offsets to the four keypoints of its affordance region, with the
//! convention `offset = kp_j - x_i` (metres, camera frame), so each point
//! votes `x_i + offset` (the paper's `vkp_i^j = x_i + of_i^j`). Clustering
//! and mean shift over the votes (affkp-vote) give the keypoints.
//!
//! Losses ([`loss`]): focal loss (gamma 2, alpha (0.03, 0.12, 0.17, 0.21,
//! 0.17, 0.2, 0.1)), L1 offset loss over points inside regions divided by
//! all N points, and `L = L_kp + 100 L_sem`.
//!
//! Beyond the paper, an optional side head ([`FakpConfig::side_head`])
//! classifies each point by which end of its region's sided keypoint
//! pairs it lies nearer (a blade's edge or spine, a hammer's face or
//! back: [`sided_pairs`]), trained with a binary cross-entropy
//! ([`loss::side_loss`] on [`side_targets`]); after voting
//! [`orient_regions`] puts each region's sided pairs in the order its
//! points' side head says.
//!
//! Two presets: [`FakpConfig::paper`] (PVN3D's exact sizes: ResNet34,
//! 12,288 points, 1792-d fused feature) and [`FakpConfig::small`] (the same
//! structure sized for a 2-core CPU). `geometry: false` and `rgb: false`
//! are the fusion ablations.
//!
//! Wrappers of any [`AffordanceNetwork`]: [`ChunkedNetwork`] runs a cloud
//! larger than the network was trained on in chunks of its own size,
//! [`MirroredNetwork`] averages it over the image's mirrors (test-time
//! augmentation), and [`MixedNetwork`] swaps one of its outputs for
//! another network's (oracle ablations).
//!
//! # Example
//!
//! A small network predicts for a synthetic scene, and the ground-truth
//! stand-in answers for the same input:
//!
//! ```
//! use affkp_data::{generate, training_example, ExampleConfig, SceneConfig};
//! use affkp_core::CloudConfig;
//! use affkp_model::{AffordanceNetwork, FakpConfig, FakpModel, FakpNet, GroundTruthNetwork, NetworkInput};
//!
//! let sample = generate(&SceneConfig::with_size(80, 60)?, 3)?;
//! let cloud = CloudConfig { num_points: Some(256), min_valid: 50, ..CloudConfig::default() };
//! let ex = training_example(&sample, &ExampleConfig { cloud, ..Default::default() }, 0)?;
//! let input = NetworkInput::from_example(&ex);
//!
//! // An untrained small network with fewer points, on the CPU.
//! let mut config = FakpConfig::small();
//! config.num_points = 256;
//! let device = affkp_model::default_device();
//! let net = FakpNet::new(&config, &device)?;
//! let model = FakpModel::new(config, &net, device);
//! let p = model.predict(&input)?;
//! assert_eq!(p.probabilities.dim(), (256, 7));
//! assert_eq!(p.offsets.dim(), (256, 4, 3));
//!
//! // The truth: one-hot labels that match the example's.
//! let truth = GroundTruthNetwork::new(ex.sample.clone()).predict(&input)?;
//! assert_eq!(truth.labels(), ex.labels.to_vec());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! # Model folders
//!
//! `config.json` (the [`FakpConfig`], with a format `version`) and
//! `model.bpk` (burnpack weights). [`load_model`] gives a
//! `Box<dyn AffordanceNetwork>`; weights that do not fit the config, a
//! missing or truncated file or another version are errors, never panics.
//!
//! # Features
//!
//! - `wgpu`: burn's wgpu backend; set `AFFKP_DEVICE=wgpu` to run on the GPU.

mod config;
mod error;
mod fakp;
pub mod geometry;
mod input;
pub mod loss;
mod network;
mod pointnet;
mod rgb;
mod sides;
mod store;
mod train;

pub use config::{
    FORMAT_VERSION, FakpConfig, SMALL_OFFSET_SCALE_M, SaConfig, SideDecoding, prior_correction,
};
pub use error::{ModelError, Result};
pub use fakp::{
    Batch, DenseFusion, FakpNet, Fused, Head, IMAGENET_MEAN, IMAGENET_STD, Output, Taps,
    feature_map_size,
};
pub use input::{NUM_CLASSES, NetworkInput, Prediction, class_names};
pub use loss::{LossConfig, OffsetNormalisation, OffsetSymmetry};
pub use network::{
    AffordanceNetwork, Borrowed, ChunkedNetwork, GroundTruthNetwork, MirroredNetwork, Mirrors,
    MixedNetwork, mirror_input, mirrored_pairs,
};
pub use pointnet::{GeometryPlan, MlpLayer, PointNet2, SaLevel, SharedMlp, shuffled_order};
pub use rgb::{BasicBlock, Downsample, PspStage, ResNet, RgbBranch, UpStage};
pub use sides::{
    SIDE_MARGIN, SideTally, name_pairs, near_far_targets, orient_regions, side_targets,
    sided_pairs, vote_prediction,
};
pub use store::{
    CONFIG_FILE, FakpModel, WEIGHTS_FILE, default_device, load_imagenet_resnet, load_model,
    load_weights, parse_config, read_config, save_model,
};
pub use train::{DEFAULT_CLIP_NORM, LrSchedule, OPTIMIZER_FILE, Trainer};

pub use burn;
