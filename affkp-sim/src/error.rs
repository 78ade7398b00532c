//! The crate's error type.

use thiserror::Error;

/// What can go wrong building or running a trial. A trial whose robot
/// fails its task is not an error: it is a [`TrialOutcome`](crate::TrialOutcome)
/// with `success: false` and a reason.
#[derive(Debug, Error)]
pub enum SimError {
    /// A configuration field is out of its range.
    #[error("invalid {name} = {value}: {expected}")]
    InvalidParameter {
        /// The field.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What it should be.
        expected: &'static str,
    },
    /// A pose, width or time of a hand trajectory is NaN or infinite.
    #[error("hand trajectory command {index} has a non-finite {what}")]
    NonFinite {
        /// Index of the command.
        index: usize,
        /// `time`, `pose` or `width`.
        what: &'static str,
    },
    /// A hand trajectory is empty, goes back in time or opens the hand
    /// beyond the Franka Hand's 0.08 m.
    #[error("invalid hand trajectory: {0}")]
    InvalidTrajectory(String),
    /// A trial would need more simulation steps than allowed.
    #[error("the trial needs {steps} steps, more than the limit {max}")]
    TooManySteps {
        /// Steps needed.
        steps: usize,
        /// The limit ([`MAX_STEPS`](crate::MAX_STEPS)).
        max: usize,
    },
    /// The scene lacks an object the task needs, or an object lacks the
    /// part or region its rule measures.
    #[error("{task} scene: {reason}")]
    Scene {
        /// The task's name.
        task: &'static str,
        /// What is missing.
        reason: String,
    },
    /// An object has no collider (no part, or only degenerate parts).
    #[error("object {index} ({category}) has no collision shape")]
    EmptyShape {
        /// Index of the object in the scene.
        index: usize,
        /// Its category.
        category: String,
    },
    /// Turning frames into task waypoints failed (affkp-franka's reason).
    #[error("task waypoints: {0}")]
    Task(#[from] affkp_franka::FrankaError),
    /// A ground-truth frame could not be built (affkp-frames' reason).
    #[error("ground-truth frame: {0}")]
    Frame(#[from] affkp_frames::FrameError),
    /// Writing a picture failed.
    #[error("picture: {0}")]
    Image(#[from] image::ImageError),
}

/// The crate's result type.
pub type Result<T> = std::result::Result<T, SimError>;

/// Checks that each `(name, value, lo, hi)` is finite and within
/// `lo..=hi`: [`SimError::InvalidParameter`] naming the first that is not.
pub(crate) fn check_fields(fields: &[(&'static str, f64, f64, f64)]) -> Result<()> {
    for &(name, value, lo, hi) in fields {
        if !(value.is_finite() && value >= lo && value <= hi) {
            return Err(SimError::InvalidParameter {
                name,
                value,
                expected: "finite and within its documented range",
            });
        }
    }
    Ok(())
}
