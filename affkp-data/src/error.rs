//! The error type of affkp-data.

use std::path::PathBuf;

use affkp_core::CoreError;

/// Everything that can go wrong while generating, reading or sampling data.
/// File errors name the file; parse errors name the line or element.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DataError {
    /// An error from affkp-core (images, camera, cloud sampling).
    #[error(transparent)]
    Core(#[from] CoreError),
    /// A file or folder that could not be read (write errors are
    /// [`CoreError::Write`], through [`DataError::Core`]).
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A JSON file that does not hold what it should.
    #[error("bad JSON in {path}: {source}")]
    Json {
        /// The file.
        path: PathBuf,
        /// The parser's error.
        source: serde_json::Error,
    },
    /// A text file (keypoints, symmetry flags, split lists) with a bad line.
    #[error("{path}:{line}: {reason}")]
    Parse {
        /// The file (`<memory>` when parsing a string).
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong with the line.
        reason: String,
    },
    /// A MATLAB `.mat` file that is not a readable level-5 MAT-file or lacks
    /// the wanted variable.
    #[error("bad MAT-file {path}: {reason}")]
    Mat {
        /// The file (`<memory>` when parsing bytes).
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// Images of one sample whose sizes differ.
    #[error("{path}: {what} is {actual:?} (width, height) but {expected:?} was expected")]
    SizeMismatch {
        /// The offending file.
        path: PathBuf,
        /// Which image.
        what: &'static str,
        /// Its size.
        actual: (usize, usize),
        /// The size of the sample's other images.
        expected: (usize, usize),
    },
    /// A label image holding an id that is not an affordance (or UMD) id.
    #[error("{path}: pixel ({u}, {v}) holds label id {id}, expected at most {max}")]
    BadLabel {
        /// The file.
        path: PathBuf,
        /// Column.
        u: usize,
        /// Row.
        v: usize,
        /// The id found.
        id: u8,
        /// The largest valid id.
        max: u8,
    },
    /// A 2D keypoint outside the image it annotates.
    #[error(
        "{path}: {affordance} keypoint {index} at ({u}, {v}) lies outside the {width}x{height} image"
    )]
    KeypointOutsideImage {
        /// The keypoint file.
        path: PathBuf,
        /// The region's affordance name.
        affordance: String,
        /// 1-based keypoint number.
        index: usize,
        /// Column.
        u: f64,
        /// Row.
        v: f64,
        /// Image width.
        width: usize,
        /// Image height.
        height: usize,
    },
    /// A sample id that the data set does not hold.
    #[error("sample index {index} is out of range (the data set has {len} samples)")]
    IndexOutOfRange {
        /// The index asked for.
        index: usize,
        /// The number of samples.
        len: usize,
    },
    /// An invalid configuration value.
    #[error("invalid configuration: {0}")]
    InvalidConfig(String),
    /// A scene that could not be built (e.g. no placement fits the view).
    #[error("scene generation failed: {0}")]
    Generation(String),
}

/// Reads a text file of at most [`affkp_core::MAX_JSON_BYTES`].
pub(crate) fn read_text(path: &std::path::Path) -> Result<String> {
    let bytes =
        affkp_core::read_limited(path, affkp_core::MAX_JSON_BYTES).map_err(|e| match e {
            CoreError::Io { path, source } => DataError::Io { path, source },
            other => DataError::Core(other),
        })?;
    String::from_utf8(bytes).map_err(|_| {
        DataError::io(
            path,
            std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                "the file is not UTF-8 text",
            ),
        )
    })
}

/// Result alias of affkp-data.
pub type Result<T, E = DataError> = std::result::Result<T, E>;

impl DataError {
    /// A write error naming `path`.
    #[cfg(feature = "synth")]
    pub(crate) fn write(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        DataError::Core(CoreError::Write {
            path: path.into(),
            source,
        })
    }

    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        DataError::Io {
            path: path.into(),
            source,
        }
    }

    pub(crate) fn parse(path: impl Into<PathBuf>, line: usize, reason: impl Into<String>) -> Self {
        DataError::Parse {
            path: path.into(),
            line,
            reason: reason.into(),
        }
    }

    pub(crate) fn mat(path: impl Into<PathBuf>, reason: impl Into<String>) -> Self {
        DataError::Mat {
            path: path.into(),
            reason: reason.into(),
        }
    }
}
