//! The error type of affkp-frames.

use affkp_core::Affordance;

use crate::axis::Axis;

/// Everything that can go wrong while building, reading or moving a frame.
/// Keypoints are named 1-based (`kp1` .. `kp4`), as in the paper.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum FrameError {
    /// Background regions have no keypoint rule and hence no frame.
    #[error("{affordance} has no frame rule (only the six foreground affordances do)")]
    NoFrameRule {
        /// The affordance asked for.
        affordance: Affordance,
    },
    /// A keypoint coordinate is NaN or infinite.
    #[error("kp{keypoint}.{coordinate} is not finite: {value}")]
    NonFiniteKeypoint {
        /// Which keypoint, 1..=4.
        keypoint: usize,
        /// Which coordinate, `'x'`, `'y'` or `'z'`.
        coordinate: char,
        /// The value.
        value: f64,
    },
    /// A keypoint coordinate farther than [`MAX_COORDINATE_M`](crate::MAX_COORDINATE_M)
    /// from the origin (a unit error: millimetres read as metres, or worse).
    #[error("kp{keypoint}.{coordinate} = {value} m is out of range (|value| <= {max_m} m)")]
    KeypointOutOfRange {
        /// Which keypoint, 1..=4.
        keypoint: usize,
        /// Which coordinate, `'x'`, `'y'` or `'z'`.
        coordinate: char,
        /// The value, metres.
        value: f64,
        /// The limit, metres.
        max_m: f64,
    },
    /// Two keypoints that must span an axis are (nearly) the same point.
    #[error(
        "kp{first} and kp{second} are {distance_m} m apart, not farther apart than the tolerance {min_m} m: they cannot give an axis"
    )]
    CoincidentKeypoints {
        /// The first keypoint of the pair, 1..=4.
        first: usize,
        /// The second keypoint of the pair, 1..=4.
        second: usize,
        /// Their distance, metres.
        distance_m: f64,
        /// The configured minimum, metres ([`FrameTolerance::min_separation_m`](crate::FrameTolerance::min_separation_m)).
        min_m: f64,
    },
    /// The pair that completes the frame by Gram-Schmidt is (nearly)
    /// parallel to the task axis already fixed, so it gives no second axis.
    #[error(
        "kp{first} -> kp{second} is {angle_rad} rad from parallel to the {axis} axis, less than the tolerance {min_rad} rad"
    )]
    ParallelToAxis {
        /// The first keypoint of the pair, 1..=4.
        first: usize,
        /// The second keypoint of the pair, 1..=4.
        second: usize,
        /// The task axis the pair is parallel to.
        axis: Axis,
        /// The angle between the pair and the axis line, radians, in [0, pi/2].
        angle_rad: f64,
        /// The configured minimum, radians ([`FrameTolerance::min_angle_rad`](crate::FrameTolerance::min_angle_rad)).
        min_rad: f64,
    },
    /// A tolerance or parameter outside its valid range.
    #[error("invalid {name} = {value} ({expected})")]
    InvalidParameter {
        /// The parameter's name.
        name: &'static str,
        /// The offending value.
        value: f64,
        /// What a valid value looks like.
        expected: &'static str,
    },
    /// A matrix or quaternion that is not a rigid transform / rotation.
    #[error("not a rigid transform: {reason}")]
    NotRigid {
        /// What is wrong, with the offending value.
        reason: String,
    },
}

/// Result alias of affkp-frames.
pub type Result<T, E = FrameError> = std::result::Result<T, E>;
