//! The error type of affkp-vote.

/// Everything that can go wrong in affkp-vote. Each variant names the value
/// at fault.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum VoteError {
    /// A bandwidth that is NaN, infinite or not strictly positive.
    #[error("invalid bandwidth {0} m (must be finite and > 0)")]
    InvalidBandwidth(f64),
    /// A configuration value outside its valid range.
    #[error("invalid configuration: {field} = {value} ({reason})")]
    InvalidConfig {
        /// The field name.
        field: &'static str,
        /// The offending value, as text.
        value: String,
        /// What the value must satisfy.
        reason: &'static str,
    },
    /// An input with no points where points are required.
    #[error("{what} is empty")]
    EmptyInput {
        /// Which input.
        what: &'static str,
    },
    /// An array whose shape differs from the one required.
    #[error("{what} has shape {actual:?} but {expected} was expected")]
    ShapeMismatch {
        /// Which array.
        what: &'static str,
        /// Its shape.
        actual: Vec<usize>,
        /// The required shape, e.g. `[N, 4, 3] with N = 12288`.
        expected: String,
    },
    /// A NaN or infinite value where a finite one is required.
    #[error("{what} has a non-finite value {value} at row {index}")]
    NonFinite {
        /// Which input.
        what: &'static str,
        /// The row (point or seed index).
        index: usize,
        /// The value.
        value: f64,
    },
    /// A hard label outside 0..=6.
    #[error("label {label} at point {index} is not an affordance id (expected 0..=6)")]
    InvalidLabel {
        /// The point index.
        index: usize,
        /// The label value.
        label: u8,
    },
    /// No seed had any point within one bandwidth (scikit-learn raises a
    /// `ValueError` here too).
    #[error("no point was within bandwidth {bandwidth} of any seed")]
    NoPointNearSeeds {
        /// The bandwidth in metres.
        bandwidth: f64,
    },
    /// The k-d tree could not be built (more than `u32::MAX` points).
    #[error("cannot build the k-d tree: {0}")]
    Tree(String),
}

/// Result alias of affkp-vote.
pub type Result<T, E = VoteError> = std::result::Result<T, E>;
