//! The error type of affkp-metrics.

use std::path::PathBuf;

use affkp_core::Affordance;

/// Everything that can go wrong in affkp-metrics. Each variant names the
/// value, position or file at fault.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MetricsError {
    /// Two arrays that must have the same shape do not.
    #[error("{what}: prediction is {pred:?} (rows, cols) but ground truth is {gt:?}")]
    ShapeMismatch {
        /// Which pair of arrays.
        what: &'static str,
        /// Shape of the prediction (rows, cols).
        pred: (usize, usize),
        /// Shape of the ground truth (rows, cols).
        gt: (usize, usize),
    },
    /// A map with zero rows or columns.
    #[error("{what} is empty ({rows}x{cols})")]
    EmptyMap {
        /// Which map.
        what: &'static str,
        /// Number of rows.
        rows: usize,
        /// Number of columns.
        cols: usize,
    },
    /// A foreground-map value that is NaN or outside [0, 1].
    #[error("prediction value {value} at (row {row}, col {col}) is not in [0, 1]")]
    ValueOutOfRange {
        /// Row of the value.
        row: usize,
        /// Column of the value.
        col: usize,
        /// The value.
        value: f64,
    },
    /// A probability tensor whose class axis does not have 7 entries.
    #[error("probability maps have {actual} classes on their last axis, 7 were expected")]
    ClassCount {
        /// Length of the class axis found.
        actual: usize,
    },
    /// A label id outside 0..=6 in a label image.
    #[error("{what} holds label {label} at (row {row}, col {col}), expected 0..=6")]
    BadLabel {
        /// Which label image.
        what: &'static str,
        /// The label found.
        label: u8,
        /// Its row.
        row: usize,
        /// Its column.
        col: usize,
    },
    /// A keypoint coordinate that is NaN or infinite.
    #[error("{what}: {source}")]
    NonFiniteKeypoint {
        /// Which region (image name and index).
        what: String,
        /// The core error naming the coordinate.
        source: affkp_core::CoreError,
    },
    /// All ground-truth quadruplets of a class are collapsed to one point,
    /// so d_aff is 0 and errors cannot be normalised.
    #[error("d_aff of {affordance} is {d_aff}: its ground-truth keypoints are degenerate")]
    DegenerateGroundTruth {
        /// The class.
        affordance: Affordance,
        /// The normalising factor found.
        d_aff: f64,
    },
    /// A ground-truth or predicted region labelled background.
    #[error("{what} is labelled background; keypoint regions need a foreground affordance")]
    BackgroundRegion {
        /// Which region (image name and index).
        what: String,
    },
    /// A PCK threshold that is negative or not finite.
    #[error("PCK threshold {0} must be finite and >= 0")]
    InvalidThreshold(f64),
    /// A parameter or value outside its domain (offset calibration).
    #[error("{name}: {why}")]
    InvalidParameter {
        /// The parameter.
        name: &'static str,
        /// What is wrong with it.
        why: String,
    },
    /// Two images with the same name in one evaluation set.
    #[error("image name {0:?} occurs twice in the {1}")]
    DuplicateImage(String, &'static str),
    /// Predictions for an image that the ground truth does not have.
    #[error("predictions name image {0:?}, which the ground truth does not contain")]
    UnknownImage(String),
    /// More regions of one class in one image than the optimal matching
    /// accepts (its work grows with the cube of the count).
    #[error(
        "{what} has {count} {affordance} regions; at most {max} regions of one class per image are supported"
    )]
    TooManyRegions {
        /// Which image and set (`ground truth` or `predictions`).
        what: String,
        /// The class.
        affordance: Affordance,
        /// Its region count.
        count: usize,
        /// The limit, [`crate::MAX_REGIONS_PER_CLASS`].
        max: usize,
    },
    /// A file that could not be written.
    #[error("cannot write {path}: {reason}")]
    Write {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        reason: String,
    },
}

/// Result alias of affkp-metrics.
pub type Result<T, E = MetricsError> = std::result::Result<T, E>;
