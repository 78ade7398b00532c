//! How degenerate a keypoint quadruplet may be before it has no frame.

use serde::{Deserialize, Serialize};

use crate::error::{FrameError, Result};

/// Thresholds below which a quadruplet is called degenerate.
///
/// Every frame rule (the table in [`crate::rules`]) normalises one
/// keypoint difference (the task axis) and takes the component of a second
/// difference orthogonal to it (Gram-Schmidt). Both steps are only
/// meaningful when the differences are long enough and the second one is not
/// along the first, so:
///
/// - a pair not farther apart than `min_separation_m` gives
///   [`FrameError::CoincidentKeypoints`];
/// - a second pair not more than `min_angle_rad` off the task-axis line (parallel or
///   anti-parallel) gives [`FrameError::ParallelToAxis`].
///
/// The defaults (1 mm, 1 degree) are far below the size of a UMD tool part
/// (a few centimetres) and far above floating-point noise, so they reject
/// only quadruplets whose frame would be decided by noise.
///
/// JSON: `{"min_separation_m": 0.001, "min_angle_rad": 0.017453292519943295}`;
/// a missing field takes its default.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FrameTolerance {
    /// Smallest distance between the two keypoints of an axis pair, metres.
    pub min_separation_m: f64,
    /// Smallest angle between the Gram-Schmidt pair and the task axis line,
    /// radians, in [0, pi/2).
    pub min_angle_rad: f64,
}

impl Default for FrameTolerance {
    fn default() -> Self {
        FrameTolerance {
            min_separation_m: 1e-3,
            min_angle_rad: std::f64::consts::PI / 180.0,
        }
    }
}

impl FrameTolerance {
    /// Checks that both thresholds are finite and in range.
    ///
    /// # Errors
    /// [`FrameError::InvalidParameter`] when `min_separation_m` is negative
    /// or not finite, or `min_angle_rad` is not in [0, pi/2).
    pub fn validate(&self) -> Result<()> {
        if !(self.min_separation_m.is_finite() && self.min_separation_m >= 0.0) {
            return Err(FrameError::InvalidParameter {
                name: "min_separation_m",
                value: self.min_separation_m,
                expected: "finite and >= 0",
            });
        }
        if !(self.min_angle_rad >= 0.0 && self.min_angle_rad < std::f64::consts::FRAC_PI_2) {
            return Err(FrameError::InvalidParameter {
                name: "min_angle_rad",
                value: self.min_angle_rad,
                expected: "in [0, pi/2)",
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_bad_values_are_named() {
        FrameTolerance::default().validate().unwrap();
        for (sep, ang, name) in [
            (-1.0, 0.1, "min_separation_m"),
            (f64::NAN, 0.1, "min_separation_m"),
            (f64::INFINITY, 0.1, "min_separation_m"),
            (0.0, -0.1, "min_angle_rad"),
            (0.0, f64::NAN, "min_angle_rad"),
            (0.0, std::f64::consts::FRAC_PI_2, "min_angle_rad"),
        ] {
            let tol = FrameTolerance {
                min_separation_m: sep,
                min_angle_rad: ang,
            };
            match tol.validate() {
                Err(FrameError::InvalidParameter { name: n, .. }) => assert_eq!(n, name),
                other => panic!("{sep} {ang}: expected InvalidParameter, got {other:?}"),
            }
        }
        let zero = FrameTolerance {
            min_separation_m: 0.0,
            min_angle_rad: 0.0,
        };
        zero.validate().unwrap();
    }
}
