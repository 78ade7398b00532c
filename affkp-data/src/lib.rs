//! Data sets for affkp: a synthetic RGB-D affordance generator with
//! keypoint ground truth, readers for the UMD part-affordance and AffKp
//! (UMDGT) layouts, and training examples for FAKP-Net.
//!
//! # Synthetic scenes
//!
//! (Feature `synth`, on by default; with `default-features = false` the
//! crate is data-set I/O alone: our layout, UMD / AffKp, augmentation and
//! training examples, without the renderer.)
//!
//! [`generate`] draws 1 to 4 procedural tools of 15 UMD categories
//! ([`ToolCategory`]: knife, saw, spoon, ladle, scoop, trowel, turner,
//! shovel, mug, cup, bowl, hammer, mallet, tenderizer, tomato; a sausage,
//! the cut task's target, where a configuration asks for it) built from
//! analytic solids with part-level labels, places them on a table plane
//! (lying flat, vessels standing or tipped over, some flat tools laid across
//! others for clutter and occlusion) at random yaw, and ray-casts a camera (the UMD Kinect by default) to
//! an RGB image (per-part colours, Lambert shading, a wood-grain table), a
//! depth image with Kinect noise ([`DepthNoise`]), and label and instance
//! images. Each visible region gets four keypoints in the camera frame
//! following affkp's keypoint conventions per affordance (the table in
//! [`affkp_core::Keypoints`]), on the visible surface, with its
//! symmetry flag. The same seed gives the same sample; [`synthesize`]
//! writes a data set, generating scenes in parallel.
//!
//! # On-disk layout (ours)
//!
//! ```text
//! DIR/camera.json            {"fx":..,"fy":..,"cx":..,"cy":..,"width":..,"height":..}
//! DIR/train.txt, test.txt    one sample id per line
//! DIR/<id>_rgb.png           8-bit RGB
//! DIR/<id>_depth.png         16-bit grey, millimetres, 0 = no depth
//! DIR/<id>_label.png         8-bit grey, affordance ids 0..6
//! DIR/<id>_instance.png      8-bit grey, 0 = no tool, k = tool k
//! DIR/<id>_keypoints.json    {"regions": [{"affordance", "instance",
//!                              "keypoints" (metres, camera frame),
//!                              "symmetry" (0..3), "points", "tool"}]}
//! ```
//!
//! `camera.json` is [`affkp_core::CameraIntrinsics`]'s JSON form (pixels).
//! Ids are six digits (`000000`). Each region entry is also a region in the
//! affkp region JSON form ([`affkp_core::Region`] reads it, ignoring the
//! extra fields).
//!
//! # Real data
//!
//! [`UmdDataset`] reads UMD's `tools/<cat>_<NN>/<cat>_<NN>_<frame>_{rgb.jpg,
//! depth.png, label.mat}` with `gt_label` from the MAT-file ([`parse_mat`],
//! level 5, compressed or not) mapped to our ids, and the split files
//! ([`parse_umd_split`]). [`parse_keypoint_txt`] and [`lift_keypoints`] read
//! AffKp's `*_keypoint.txt` (`ivalab/AffKpNet`, `encoding/datasets/umd.py`:
//! blocks of one affordance-name line and five `x y` pixel lines, kp5 the
//! centre, which is dropped as in UMDKP) and lift kp1..kp4 to 3-D with the
//! depth image, reporting keypoints without depth.
//!
//! # Training
//!
//! [`Dataset`] gives random access to a folder in our layout;
//! [`training_example`] turns a sample into N points with normals and
//! colours (affkp-core's PVN3D sampling), per-point labels, instance ids and
//! offsets `kp_j - x_i` to the keypoints of each point's region, after
//! [`Augment`]ations that keep the ground truth consistent.
//!
//! # Example
//!
//! ```
//! use affkp_data::{generate, training_example, ExampleConfig, SceneConfig};
//! use affkp_core::{Affordance, CloudConfig};
//!
//! // A small 64x48 scene, for speed.
//! let scene = SceneConfig::with_size(64, 48)?;
//! let sample = generate(&scene, 42)?;
//! assert!(sample.regions.iter().all(|r| r.affordance != Affordance::Background));
//!
//! let config = ExampleConfig {
//!     cloud: CloudConfig { num_points: Some(256), min_valid: 50, ..CloudConfig::default() },
//!     ..ExampleConfig::default()
//! };
//! let ex = training_example(&sample, &config, 0)?;
//! assert_eq!(ex.points.dim(), (256, 3));
//! assert_eq!(ex.offsets.dim(), (256, 4, 3));
//! // Each point in a region votes exactly for its region's keypoints.
//! for i in 0..256 {
//!     if ex.region[i] >= 0 {
//!         let kp = &ex.sample.regions[ex.region[i] as usize].keypoints;
//!         let vote = ex.points[[i, 0]] + ex.offsets[[i, 0, 0]];
//!         assert!((vote - kp.0[0].x as f32).abs() < 1e-5);
//!     }
//! }
//! # Ok::<(), affkp_data::DataError>(())
//! ```

// Data-set I/O (always built).
mod augment;
mod dataset;
mod draw;
mod error;
mod mat;
mod rng;
mod sample;
mod umd;
mod umdgt;

// The generator (feature `synth`, on by default). Its modules form a DAG:
// synth -> scene -> {tool -> shape, noise}; render -> {scene, noise, shape};
// catalog -> tool.
#[cfg(feature = "synth")]
mod catalog;
#[cfg(feature = "synth")]
mod noise;
#[cfg(feature = "synth")]
mod render;
#[cfg(feature = "synth")]
mod scene;
#[cfg(feature = "synth")]
mod shape;
#[cfg(feature = "synth")]
mod synth;
#[cfg(feature = "synth")]
mod tool;

pub use augment::Augment;
pub use dataset::{Dataset, ExampleConfig, Split, TrainingExample, training_example};
pub use draw::draw_sample;
pub use error::{DataError, Result};
pub use mat::{MatArray, parse_mat, read_umd_label, umd_label_from_mat, write_mat_u8};
#[cfg(feature = "synth")]
pub use noise::DepthNoise;
pub use rng::mix;
pub use sample::{Sample, SamplePaths, SampleRegion, parse_keypoints_json, parse_split};

/// The former name of [`SampleRegion`], kept so that code written before
/// the ground truth became one type still compiles; new code names
/// [`SampleRegion`], whose [`truth`](SampleRegion::truth) is affkp-core's
/// [`affkp_core::GtRegion`] (what affkp-metrics evaluates).
pub type GtRegion = SampleRegion;
#[cfg(feature = "synth")]
pub use scene::{PlacedTool, Scene, SceneConfig, generate};
#[cfg(feature = "synth")]
pub use shape::{Convex, Hit, Solid};
#[cfg(feature = "synth")]
pub use synth::{MAX_SCENES, SynthConfig, SynthSummary, sample_id, synthesize};
#[cfg(feature = "synth")]
pub use tool::{KeypointRule, Part, RegionSpec, Tool, ToolCategory};
pub use umd::{
    SplitSide, UmdDataset, UmdFrame, parse_umd_split, read_umd_frame, read_umd_frame_with_keypoints,
};
pub use umdgt::{
    InvalidKeypoint, Keypoints2d, Lifted, lift_keypoints, parse_affkp_split, parse_keypoint_txt,
    parse_sym_flags,
};
