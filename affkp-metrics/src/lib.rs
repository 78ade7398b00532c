//! Evaluation metrics of FAKP-Net.
//!
//! placeholder
mod classwise;
mod edt;
mod error;
mod gaussian;
mod wfb;

pub use classwise::{ImageScores, WfbAccumulator};
pub use edt::{FeatureTransform, feature_transform};
pub use error::{MetricsError, Result};
pub use gaussian::{GAUSSIAN_SIGMA, GAUSSIAN_SIZE, gaussian_filter, gaussian_kernel_1d};
pub use wfb::{MapValue, WFB_ALPHA, WfbEvaluator, wfb};
