//! The error type of affkp-franka.

/// Everything that can go wrong in affkp-franka. Each variant names the value
/// at fault; no function of this crate returns NaN instead of an error.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum FrankaError {
    /// A number that must be finite is NaN or infinite.
    #[error("{what} is not finite ({value})")]
    NonFinite {
        /// Which input.
        what: &'static str,
        /// The offending value.
        value: f64,
    },
    /// A joint vector component outside the robot's position limits.
    #[error("joint {joint} = {value} rad is outside its limits [{min}, {max}]")]
    JointOutOfLimits {
        /// Joint number, 1..=7.
        joint: usize,
        /// The offending value (rad).
        value: f64,
        /// Lower limit (rad).
        min: f64,
        /// Upper limit (rad).
        max: f64,
    },
    /// A 4x4 matrix (or libfranka 16-array) that is not a rigid transform.
    #[error("not a rigid transform: {reason}")]
    NotRigid {
        /// What is wrong (orthonormality, determinant, last row).
        reason: String,
    },
    /// A slice or array of the wrong length.
    #[error("{what} has {got} elements, expected {expected}")]
    WrongLength {
        /// Which input.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Actual length.
        got: usize,
    },
    /// The requested pose cannot be reached by the arm's geometry or within
    /// its joint limits.
    #[error("pose unreachable: {reason}")]
    Unreachable {
        /// Why: which joint or distance fails.
        reason: String,
    },
    /// The numerical solver did not reach the tolerance.
    #[error(
        "numerical IK did not converge after {attempts} attempts (best error {best_pos_err_m:.3e} m, {best_rot_err_rad:.3e} rad)"
    )]
    NotConverged {
        /// Number of seeded attempts made.
        attempts: usize,
        /// Best position error reached (m).
        best_pos_err_m: f64,
        /// Best rotation error reached (rad).
        best_rot_err_rad: f64,
    },
    /// An invalid configuration value.
    #[error("invalid parameter {name} = {value}: {reason}")]
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// The offending value.
        value: f64,
        /// The rule it breaks.
        reason: &'static str,
    },
    /// A trajectory could not be timed within the limits.
    #[error("trajectory segment {segment}: {reason}")]
    Trajectory {
        /// Segment index (0 = from the first waypoint to the second).
        segment: usize,
        /// Why.
        reason: String,
    },
    /// A task input frame is missing, malformed or unusable.
    #[error("task {task}: {reason}")]
    TaskInput {
        /// Task name.
        task: &'static str,
        /// What is missing or wrong.
        reason: String,
    },
    /// A configuration or a motion that the task needs collides with the
    /// scene or with the robot itself.
    #[error("{what} is in collision: {contact}")]
    InCollision {
        /// What collides (e.g. `the start configuration`, `the straight approach`).
        what: String,
        /// The first contact found.
        contact: Box<crate::scene::Contact>,
    },
    /// The collision-free path search ran out of budget.
    #[error(
        "no collision-free path found within the budget ({iterations} RRT-Connect iterations, {elapsed_s:.2} s, {nodes} nodes)"
    )]
    NoPath {
        /// Iterations made.
        iterations: usize,
        /// Time spent (s).
        elapsed_s: f64,
        /// Nodes in both trees.
        nodes: usize,
    },
    /// A task waypoint could not be turned into joints.
    #[error("task {task}: waypoint {index} ({name}) failed: {source}")]
    Waypoint {
        /// Task name.
        task: &'static str,
        /// Waypoint index, 0-based.
        index: usize,
        /// Waypoint name (e.g. `pre-grasp`).
        name: String,
        /// The underlying failure.
        source: Box<FrankaError>,
    },
}

/// Result alias of affkp-franka.
pub type Result<T> = std::result::Result<T, FrankaError>;

impl From<affkp_core::CoreError> for FrankaError {
    fn from(e: affkp_core::CoreError) -> Self {
        match e {
            affkp_core::CoreError::NonFinite { what, value } => {
                FrankaError::NonFinite { what, value }
            }
            affkp_core::CoreError::NotRigid { reason } => FrankaError::NotRigid { reason },
            other => FrankaError::NotRigid {
                reason: other.to_string(),
            },
        }
    }
}

/// Returns an error when `value` is NaN or infinite.
pub(crate) fn check_finite(what: &'static str, value: f64) -> Result<()> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(FrankaError::NonFinite { what, value })
    }
}
