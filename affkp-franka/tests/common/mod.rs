//! Helpers shared by affkp-franka's tests.
#![allow(dead_code)]

use affkp_franka::TaskFrame;
use affkp_franka::nalgebra::{Isometry3, Rotation3, Translation3, UnitQuaternion, Vector3};

/// A frame of `affordance` at `origin` with axes `x` and `y` (normalised
/// here; they must be perpendicular) and `z = x cross y`.
pub fn frame(affordance: &str, origin: [f64; 3], x: [f64; 3], y: [f64; 3]) -> TaskFrame {
    let (x, y) = (Vector3::from(x).normalize(), Vector3::from(y).normalize());
    let r = Rotation3::from_basis_unchecked(&[x, y, x.cross(&y)]);
    TaskFrame::new(
        affordance.parse().unwrap(),
        Isometry3::from_parts(
            Translation3::from(Vector3::from(origin)),
            UnitQuaternion::from_rotation_matrix(&r),
        ),
    )
}
