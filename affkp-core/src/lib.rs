//! Core types of affkp.
//!
//! Placeholder crate doc; replaced below once the cloud lands.

mod affordance;
mod camera;
mod error;
mod image;
mod keypoints;
mod region;

pub use affordance::Affordance;
pub use camera::CameraIntrinsics;
pub use error::{CoreError, Result};
pub use image::{DepthImage, LabelImage, RgbImage};
pub use keypoints::{Keypoints, Symmetry};
pub use region::Region;

pub use nalgebra;
pub use ndarray;
