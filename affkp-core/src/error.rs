//! The error type of affkp-core.

use std::path::PathBuf;

/// Everything that can go wrong in affkp-core. Each variant names the value
/// or file at fault.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CoreError {
    /// An affordance name that is not one of the seven labels.
    #[error(
        "unknown affordance name {0:?} (expected one of background, grasp, cut, scoop, contain, pound, wrap-grasp)"
    )]
    UnknownAffordanceName(String),
    /// An affordance id outside 0..=6.
    #[error("unknown affordance id {0} (expected 0..=6)")]
    UnknownAffordanceId(u8),
    /// A UMD label id outside 0..=7.
    #[error("unknown UMD label id {0} (expected 0..=7)")]
    UnknownUmdId(u8),
    /// A camera parameter that is NaN, infinite or non-positive where it must be positive.
    #[error("invalid camera intrinsic {name} = {value} (must be finite{})", if *.positive { " and > 0" } else { "" })]
    InvalidIntrinsic {
        /// Parameter name (`fx`, `fy`, `cx`, `cy`).
        name: &'static str,
        /// The offending value.
        value: f64,
        /// Whether the parameter must also be strictly positive.
        positive: bool,
    },
    /// A camera with zero width or height.
    #[error("invalid camera size {width}x{height} (both must be > 0)")]
    InvalidCameraSize {
        /// Image width in pixels.
        width: u32,
        /// Image height in pixels.
        height: u32,
    },
    /// An image whose size differs from what the camera or another image says.
    #[error("{what} is {actual:?} (width, height) but {expected:?} was expected")]
    SizeMismatch {
        /// Which image or buffer.
        what: &'static str,
        /// Its size (width, height).
        actual: (usize, usize),
        /// The required size (width, height).
        expected: (usize, usize),
    },
    /// A buffer whose length does not match its stated dimensions.
    #[error("{what} has {actual} elements but {expected} were expected")]
    LengthMismatch {
        /// Which buffer.
        what: &'static str,
        /// Its length.
        actual: usize,
        /// The required length.
        expected: usize,
    },
    /// Too few pixels with valid depth to build a cloud.
    #[error("only {valid} pixels have valid depth, at least {required} are required")]
    TooFewValidPixels {
        /// Number of valid depth pixels found.
        valid: usize,
        /// The configured minimum.
        required: usize,
    },
    /// A cloud with no points where points are required.
    #[error("the point cloud is empty")]
    EmptyCloud,
    /// An invalid configuration value.
    #[error("invalid configuration: {0}")]
    InvalidConfig(String),
    /// A non-finite coordinate where a finite one is required.
    #[error("{what} is not finite: {value}")]
    NonFinite {
        /// Which quantity.
        what: &'static str,
        /// The value.
        value: f64,
    },
    /// A file that could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// An image file that could not be decoded or encoded.
    #[error("bad image file {path}: {reason}")]
    Image {
        /// The file.
        path: PathBuf,
        /// What the decoder or encoder said.
        reason: String,
    },
    /// A JSON document that could not be parsed.
    #[error("bad JSON in {path}: {source}")]
    Json {
        /// The file.
        path: PathBuf,
        /// The parser's error.
        source: serde_json::Error,
    },
    /// A PLY file that could not be parsed.
    #[error("bad PLY data: {0}")]
    Ply(String),
    /// A file that could not be written (the previous file, if any, is
    /// left as it was).
    #[error("cannot write {path}: {source}")]
    Write {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A file longer than its reader accepts.
    #[error("{path} is {bytes} bytes long, more than the {max} bytes this reader accepts")]
    FileTooLarge {
        /// The file.
        path: PathBuf,
        /// Its length.
        bytes: u64,
        /// The limit.
        max: u64,
    },
    /// A `.npy` file that is malformed or holds an unsupported array.
    #[error("bad .npy file {path}: {reason}")]
    Npy {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A finite value outside the range that makes physical sense (or that
    /// could overflow the computations that use it).
    #[error("{what} = {value} is out of range (allowed: {allowed})")]
    OutOfRange {
        /// Which quantity.
        what: &'static str,
        /// The value.
        value: f64,
        /// The allowed range, in words.
        allowed: &'static str,
    },
    /// An image larger than [`crate::MAX_IMAGE_SIDE`] a side or
    /// [`crate::MAX_IMAGE_PIXELS`] in all.
    #[error(
        "{what} is {width}x{height} pixels; at most {max_side} a side and {max_pixels} pixels in all are supported",
        max_side = crate::MAX_IMAGE_SIDE,
        max_pixels = crate::MAX_IMAGE_PIXELS
    )]
    ImageTooLarge {
        /// Which image.
        what: String,
        /// Its width.
        width: u64,
        /// Its height.
        height: u64,
    },
    /// A matrix or quaternion that is not a rigid transform within
    /// [`crate::RIGID_TOLERANCE`].
    #[error("not a rigid transform: {reason}")]
    NotRigid {
        /// What is wrong (orthonormality, determinant, bottom row, norm),
        /// with the offending value.
        reason: String,
    },
    /// More points asked for than [`crate::MAX_CLOUD_POINTS`].
    #[error("num_points = {requested} is more than the {max} points a cloud may have")]
    TooManyPoints {
        /// The requested count.
        requested: usize,
        /// The limit.
        max: usize,
    },
}

/// Result alias of affkp-core.
pub type Result<T, E = CoreError> = std::result::Result<T, E>;

impl CoreError {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        CoreError::Io {
            path: path.into(),
            source,
        }
    }
}
