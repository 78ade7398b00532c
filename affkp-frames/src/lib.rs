//! From a keypoint quadruplet to an executable SE(3) frame per affordance
//! region: the *how* of FAKP-Net (paper, Sec. VI "Keypoint Interpretation").
//!
//! Each region's four keypoints become an [`AffordanceFrame`]: an origin,
//! right-handed orthonormal axes whose x is the part's principal axis, and
//! the quantities its task needs (gripper width, contact point, task
//! direction, opening size). [`frame_from`] applies the paper's rule for
//! the region's affordance (the table in [`rules`]), including a documented
//! rule for pound, which the paper leaves open; degenerate keypoints give a
//! [`FrameError`] naming them, with thresholds set by [`FrameTolerance`].
//! [`preferred_frame`] picks, among the orderings of symmetric keypoint
//! pairs, the frame whose approach axis faces the camera (or any
//! [`Preference`]); [`AffordanceFrame::transformed`] moves a frame into the
//! robot base with a hand-eye extrinsic, and [`AffordanceFrame::tcp_pose`] /
//! [`AffordanceFrame::approach_pose`] give Franka-Hand poses for it.
//! Where a region's own points measure a part better than four voted
//! keypoints, [`width_across_axis`] measures a handle's width and
//! [`fit_cylinder`] a long round body's axis and radius, from which
//! [`frame_on_cylinder`] rebuilds its wrap-grasp frame ([`cylinder`]).
//!
//! # The frame rules
//!
//! From the paper "3D Affordance Keypoint Detection for Robotic
//! Manipulation", Sec. VI "Keypoint Interpretation", with `c` the mean of
//! kp1..kp4 (keypoint meanings as in [`affkp_core::Keypoints`]); "y from
//! kpA -> kpB" is `y = normalize(kpB - kpA)`, "x from kpA, kpB" the
//! component of `kpB - kpA` orthogonal to y, normalised (Gram-Schmidt):
//!
//! - grasp: origin `c`; y from kp3 -> kp4; x from kp1, kp2; `z = x × y`;
//!   width `|kp3 - kp4|`.
//! - contain, scoop: origin `c`; y from kp3 -> kp4; z from kp1, kp2;
//!   `x = y × z` (the opening's axis); opening size `[|kp1 - kp2|, |kp3 - kp4|]`.
//! - wrap-grasp: origin `(kp3 + kp4) / 2`; y from kp1 -> kp2; x from kp3,
//!   kp4; `z = x × y`; width `|kp1 - kp2|`.
//! - cut: origin `c`; y from kp1 -> kp2 (the cutting direction); x from
//!   kp3, kp4; `z = x × y`; contact kp2.
//! - pound (affkp's rule; the paper has none): as cut, y the striking
//!   direction kp1 -> kp2, contact kp2 the striking face.
//!
//! Frames are right-handed and orthonormal, and x is always the part's
//! principal axis. [`rules`] gives the full table and the reasons.
//!
//! ```
//! use affkp_core::{Affordance, Keypoints};
//! use affkp_frames::{frame_from, FrameError};
//! use nalgebra::{Isometry3, Vector3};
//!
//! // A knife's blade, 0.4 m in front of the camera: spine kp1 above the
//! // edge kp2 (camera y points down), heel kp3 and tip kp4 along camera x.
//! let blade = Keypoints::from_arrays([
//!     [0.05, -0.01, 0.4], [0.05, 0.01, 0.4], [0.0, 0.0, 0.4], [0.1, 0.0, 0.4],
//! ]);
//! let cut = frame_from(Affordance::Cut, &blade).unwrap();
//! // y is the cutting direction kp1 -> kp2, x runs along the blade.
//! assert!((cut.y_axis().into_inner() - Vector3::y()).norm() < 1e-12);
//! assert!((cut.x_axis().into_inner() - Vector3::x()).norm() < 1e-12);
//! assert_eq!(cut.contact, Some(blade.points()[1]));
//!
//! // In the robot base (camera 1 m above the table, looking down).
//! let base_t_camera = Isometry3::translation(0.5, 0.0, 1.0)
//!     * nalgebra::UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
//! let in_base = cut.transformed(&base_t_camera);
//! assert!((in_base.origin().z - 0.6).abs() < 1e-12);
//!
//! // Coincident keypoints have no frame.
//! let flat = Keypoints::from_arrays([[0.0, 0.0, 0.4]; 4]);
//! assert!(matches!(
//!     frame_from(Affordance::Cut, &flat),
//!     Err(FrameError::CoincidentKeypoints { first: 1, second: 2, .. })
//! ));
//! ```
//!
//! The frame JSON (what `affkp frames` prints and `affkp plan` reads) is
//! [`AffordanceFrame`]'s serde form; see [`json`].

mod axis;
pub mod cylinder;
mod error;
mod frame;
pub mod hand;
pub mod json;
mod pose;
pub mod prefer;
pub mod rules;
mod tolerance;
pub mod width;

pub use axis::Axis;
pub use cylinder::{
    ACROSS_FRACTION, Cylinder, MAX_AXIS_TURN_RAD, MAX_RESIDUAL_SHARE, MIN_CYLINDER_POINTS,
    fit_cylinder, fit_cylinder_along, fit_round_body, frame_on_cylinder,
};
pub use error::{FrameError, Result};
pub use frame::{AffordanceFrame, approach_axis};
pub use hand::hand_pose;
pub use pose::{RIGID_TOLERANCE, isometry_from_rows, isometry_to_rows, rotation_from_rows};
pub use prefer::{Preference, TIE_TOLERANCE, natural_symmetry, preferred_frame};
pub use rules::{MAX_COORDINATE_M, frame_from, frame_from_with};
pub use tolerance::FrameTolerance;
pub use width::{MIN_ELONGATION, MIN_WIDTH_POINTS, width_across_axis};
