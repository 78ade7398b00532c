//! Upper bounds that every affkp reader enforces, so that a hostile or
//! mistyped file gets a clear error instead of an absurd allocation or a
//! result full of NaN and infinity.

use crate::error::{CoreError, Result};

/// Widest or tallest image accepted, pixels (the Kinect Azure's largest
/// mode is 4096x3072).
pub const MAX_IMAGE_SIDE: u32 = 8192;

/// Most pixels an image may have in all (4096 x 4096).
pub const MAX_IMAGE_PIXELS: u64 = 1 << 24;

/// Most points a cloud may be sampled to (2^22, about 250 MB with normals
/// and colours; PVN3D samples 12,288).
pub const MAX_CLOUD_POINTS: usize = 1 << 22;

/// Largest magnitude of a coordinate in metres (keypoints, points, frame
/// origins): 10 km is far beyond any camera or robot workspace, and keeps
/// squared distances (and their sums) far from overflow.
pub const MAX_COORDINATE_M: f64 = 1.0e4;

/// Range of a camera's focal lengths, pixels.
pub const FOCAL_RANGE_PX: (f64, f64) = (1.0, 1.0e6);

/// Largest magnitude of a camera's principal point coordinate, pixels.
pub const MAX_PRINCIPAL_POINT_PX: f64 = 1.0e6;

/// Checks an image size against [`MAX_IMAGE_SIDE`] and [`MAX_IMAGE_PIXELS`].
///
/// # Errors
/// [`CoreError::ImageTooLarge`] naming `what`.
pub fn check_image_size(what: &str, width: u64, height: u64) -> Result<()> {
    let side = u64::from(MAX_IMAGE_SIDE);
    if width > side || height > side || width * height > MAX_IMAGE_PIXELS {
        return Err(CoreError::ImageTooLarge {
            what: what.to_owned(),
            width,
            height,
        });
    }
    Ok(())
}

/// Checks that a coordinate (metres) is finite and within
/// [`MAX_COORDINATE_M`].
///
/// # Errors
/// [`CoreError::NonFinite`] or [`CoreError::OutOfRange`] naming `what`.
pub fn check_coordinate(what: &'static str, value: f64) -> Result<()> {
    if !value.is_finite() {
        return Err(CoreError::NonFinite { what, value });
    }
    if value.abs() > MAX_COORDINATE_M {
        return Err(CoreError::OutOfRange {
            what,
            value,
            allowed: "|x| <= 1e4 m",
        });
    }
    Ok(())
}
