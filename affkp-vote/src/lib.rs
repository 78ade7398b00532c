//! Mean-shift voting: from per-point keypoint offsets to affordance regions
//! with four keypoints each, on a CPU in milliseconds.
//!
//! - [`MeanShift`] (Comaniciu & Meer 2002): flat or Gaussian kernel, seeds
//!   from every point, from grid bins ([`bin_seeds`], as scikit-learn) or
//!   given; neighbour queries on a `kiddo` k-d tree (a linear scan where
//!   windows cover most of a small set, with identical decisions); seeds in
//!   parallel with rayon; results independent of the thread count. Any
//!   dimension `D`.
//!   - [`MeanShift::fit`]: the same centres, order and labels as
//!     `sklearn.cluster.MeanShift` (its docs list the rules);
//!   - [`MeanShift::densest_mode`]: the PVN3D-style densest mode with its
//!     inliers, and [`MeanShift::modes`], which peels several modes off.
//! - [`vote`]: points `[N, 3]`, class probabilities `[N, 7]` (or labels) and
//!   offsets `[N, 4, 3]` to [`affkp_core::Region`]s, configured by
//!   [`VoteConfig`]. Offsets follow the affkp-model convention
//!   `offset[i][j] = kp_j - x_i` in metres, so the vote is `x_i +
//!   offset[i][j]`. Inputs are `f32` (a network's outputs, read in place)
//!   or `f64` ([`VoteScalar`]).
//! - [`refine_extents`] (or [`VoteConfig::extent`]): each keypoint pair
//!   moved to its region's extent along the pair's axis, the voted one or
//!   the one across the other pair ([`ExtentRefinement`]).
//!
//! ```
//! use affkp_vote::MeanShift;
//! // Two clusters on a line and one outlier, bandwidth 1 (scikit-learn
//! // gives the same centres, order and labels).
//! let pts = [[1.0], [2.0], [1.5], [8.0], [8.5], [20.0]];
//! let ms = MeanShift { bin_seeding: true, cluster_all: false, ..MeanShift::new(1.0) };
//! let c = ms.fit(&pts).unwrap();
//! assert_eq!(c.centers, vec![[1.5], [8.25], [20.0]]);
//! assert_eq!(c.labels, vec![Some(0), Some(0), Some(0), Some(1), Some(1), Some(2)]);
//! ```

mod cluster;
mod densest;
mod error;
mod extent;
mod meanshift;
mod scalar;
mod seeding;
mod tree;
mod vote;

pub use cluster::Clustering;
pub use densest::Mode;
pub use error::{Result, VoteError};
pub use extent::{ExtentRefinement, refine_extents};
pub use meanshift::{BANDWIDTH_RANGE, Kernel, MAX_ITER, MeanShift};
pub use scalar::VoteScalar;
pub use seeding::{Bin, bin_seeds, bins};
pub use vote::{MAX_BANDWIDTH_M, PointClasses, VoteConfig, VoteReport, vote, vote_with_report};
