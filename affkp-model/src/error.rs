//! The error type of affkp-model.

use std::path::PathBuf;

/// Everything that can go wrong in affkp-model. Each variant names the value
/// or file at fault.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ModelError {
    /// An input array or image whose shape is not the one required.
    #[error("{what} has shape {actual:?} but {expected} was expected")]
    ShapeMismatch {
        /// Which input.
        what: &'static str,
        /// Its shape.
        actual: Vec<usize>,
        /// The required shape.
        expected: String,
    },
    /// A NaN or infinite value in an input.
    #[error("{what} has a non-finite value at row {row}")]
    NonFinite {
        /// Which input.
        what: &'static str,
        /// The first row with such a value.
        row: usize,
    },
    /// An input with no points.
    #[error("the input has no points")]
    EmptyInput,
    /// A point cloud without the per-point pixels the network needs.
    #[error(
        "the point cloud has no pixels: build it with PointCloud::from_depth, or add them with with_pixels"
    )]
    MissingPixels,
    /// A point whose pixel lies outside the RGB image.
    #[error("point {index} has pixel ({u}, {v}) outside the {width}x{height} RGB image")]
    PixelOutOfImage {
        /// The point.
        index: usize,
        /// Its column.
        u: u32,
        /// Its row.
        v: u32,
        /// Image width.
        width: usize,
        /// Image height.
        height: usize,
    },
    /// A configuration value that cannot build a network.
    #[error("invalid model configuration: {0}")]
    InvalidConfig(String),
    /// A model folder written by another format version.
    #[error(
        "model format version {found} is not supported (this affkp-model reads version {expected})"
    )]
    Version {
        /// The version in the file.
        found: u32,
        /// The version this crate reads.
        expected: u32,
    },
    /// A file that cannot be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A JSON file that does not parse as the expected type.
    #[error("{}: {reason}", path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A weights file that is missing, truncated, corrupt or does not fit
    /// the configuration.
    #[error("weights {}: {reason}", path.display())]
    Weights {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A ground-truth network asked about an input it has no truth for.
    #[error("ground truth: {0}")]
    GroundTruth(String),
    /// An error of a training batch (e.g. mixed point counts).
    #[error("batch: {0}")]
    Batch(String),
    /// An error from affkp-core.
    #[error(transparent)]
    Core(#[from] affkp_core::CoreError),
    /// Voting a prediction's regions failed (affkp-vote's reason).
    #[error("voting: {0}")]
    Vote(#[from] affkp_vote::VoteError),
}

/// `Result` with [`ModelError`].
pub type Result<T, E = ModelError> = std::result::Result<T, E>;

impl ModelError {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        ModelError::Io {
            path: path.into(),
            source,
        }
    }
}
