//! affkp: affordance keypoints for robot manipulation.
//!
//! From one RGB-D image, affkp tells a robot *what* each object part affords
//! (grasp, cut, scoop, contain, pound, wrap-grasp), *where* to engage it
//! (four 3D keypoints per affordance region) and *how* (an SE(3) frame per
//! region, and Franka Panda joint targets that execute it). It implements
//! FAKP-Net ("3D Affordance Keypoint Detection for Robotic Manipulation").
//!
//! This package re-exports the member crates, each usable alone:
//!
//! | module | crate | what |
//! |---|---|---|
//! | (root) | [`affkp_core`] | labels, keypoints, regions, camera, images, clouds |
//! | [`metrics`] | [`affkp_metrics`] | weighted F-measure, NMSE, PCK3D |
//! | [`vote`] | [`affkp_vote`] | mean-shift voting to regions |
//! | [`frames`] | [`affkp_frames`] | keypoints to SE(3) frames |
//! | [`model`] | [`affkp_model`] | the FAKP-Net network |
//! | [`data`] | [`affkp_data`] | synthetic scenes, UMD readers |
//! | [`franka`] | [`affkp_franka`] | Panda / FR3 kinematics, IK, tasks |
//!
//! ```
//! use affkp::{Affordance, CameraIntrinsics};
//! let cam = CameraIntrinsics::umd_kinect();
//! let p = cam.backproject(320.0, 240.0, 0.8);
//! assert_eq!(p.z, 0.8);
//! assert_eq!(Affordance::from_umd_id(7)?, Affordance::WrapGrasp);
//! # Ok::<(), affkp::CoreError>(())
//! ```

pub mod pipeline;

pub use affkp_core::*;
pub use affkp_data as data;
pub use affkp_frames as frames;
pub use affkp_franka as franka;
pub use affkp_metrics as metrics;
pub use affkp_model as model;
pub use affkp_vote as vote;
