//! Core types of affkp: affordance labels,
//! keypoint quadruplets, regions, camera intrinsics, RGB-D images and point
//! clouds with normals, with PNG / JPEG / PLY / JSON input and output.
//!
//! Every other affkp crate builds on these types; this crate depends on no
//! other affkp crate. Image file I/O sits behind the default `image` feature,
//! so a kinematics-only user can turn it off.
//!
//! # Example
//!
//! A depth image (millimetres) becomes a seeded, sampled cloud with normals
//! oriented toward the camera:
//!
//! ```
//! use affkp_core::{Affordance, CameraIntrinsics, CloudConfig, DepthImage, PointCloud};
//!
//! // A 64x48 camera looking at a wall 1 m away.
//! let camera = CameraIntrinsics::new(60.0, 60.0, 32.0, 24.0, 64, 48)?;
//! let depth = DepthImage::from_vec(64, 48, vec![1000; 64 * 48])?;
//! let config = CloudConfig { num_points: Some(500), seed: 7, ..CloudConfig::default() };
//! let cloud = PointCloud::from_depth(&depth, None, &camera, &config)?;
//!
//! assert_eq!(cloud.len(), 500);
//! let n = cloud.normals().unwrap()[0];
//! assert!((n.z + 1.0).abs() < 1e-6); // facing the camera
//!
//! assert_eq!("wrap-grasp".parse::<Affordance>()?.id(), 6);
//! # Ok::<(), affkp_core::CoreError>(())
//! ```

mod affordance;
mod camera;
mod canvas;
mod cloud;
mod error;
mod files;
mod image;
mod keypoints;
mod limits;
mod normals;
mod npy;
mod ply;
mod region;
mod rigid;

pub use affordance::Affordance;
pub use camera::CameraIntrinsics;
pub use canvas::{Canvas, glyph};
pub use cloud::{CloudConfig, PointCloud};
pub use error::{CoreError, Result};
pub use files::{
    MAX_DATA_BYTES, MAX_JSON_BYTES, read_json, read_limited, write_atomic, write_bytes, write_json,
};
pub use image::{DEFAULT_DEPTH_SCALE_M, DepthImage, LabelImage, RgbImage};
pub use keypoints::{ACROSS_FRACTION, Keypoints, Symmetry};
pub use limits::{
    FOCAL_RANGE_PX, MAX_CLOUD_POINTS, MAX_COORDINATE_M, MAX_IMAGE_PIXELS, MAX_IMAGE_SIDE,
    MAX_PRINCIPAL_POINT_PX, check_coordinate, check_image_size,
};
pub use normals::{NormalConfig, normal_map};
pub use npy::{MAX_NPY_DIMS, MAX_NPY_HEADER_BYTES, Npy, NpyData, parse_npy, read_npy};
pub use ply::PlyFormat;
pub use region::{GtRegion, Region};
pub use rigid::{
    RIGID_TOLERANCE, isometry_from_matrix, isometry_from_rows, isometry_to_rows,
    quaternion_from_xyzw, rotation_from_matrix, rotation_from_rows,
};

pub use nalgebra;
pub use ndarray;
