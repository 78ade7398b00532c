//! The Franka Hand's TCP convention, in one place for every affkp crate
//! (`franka_ros`, `franka_description/robots/common/franka_hand.xacro`):
//! the TCP's z axis points out of the flange toward the object (the
//! approach direction), the fingers close along its y axis, and
//! `x = y x z`. The hand is symmetric under a half turn about z, so each
//! grasp has two TCP orientations; [`hand_pose`] picks one by a preferred
//! x direction.
//!
//! [`AffordanceFrame::tcp_pose`](crate::AffordanceFrame::tcp_pose) and
//! affkp-franka's task waypoints are both built with [`hand_pose`].

use nalgebra::{Isometry3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};

use crate::error::{FrameError, Result};

/// The rotation of a hand approaching along `approach` and closing along
/// `closing` (made orthogonal to the approach), or `None` when the two are
/// parallel (or zero).
fn hand_rotation(
    closing: &Vector3<f64>,
    approach: &Vector3<f64>,
    prefer_x: Option<&Vector3<f64>>,
) -> Option<UnitQuaternion<f64>> {
    let z = approach.try_normalize(1e-12)?;
    let y = closing - z * closing.dot(&z);
    if y.norm() < 1e-6 {
        return None;
    }
    let mut y = y.normalize();
    let mut x = y.cross(&z);
    if prefer_x.is_some_and(|p| x.dot(p) < 0.0) {
        x = -x;
        y = -y;
    }
    let r = Rotation3::from_basis_unchecked(&[x, y, z]);
    Some(UnitQuaternion::from_rotation_matrix(&r))
}

/// A Franka Hand TCP pose at `origin`: z along `approach` (from the hand
/// toward the part), y along `closing` made orthogonal to z (Gram-Schmidt),
/// `x = y x z`. With `prefer_x`, of the two orientations (a half turn about
/// z apart) the one whose x is nearer `prefer_x` is returned; without it,
/// y follows `closing`.
///
/// # Errors
/// [`FrameError::InvalidParameter`] (`closing`) when `closing` is parallel
/// to `approach` (within 1e-6 of it, for unit vectors) or either is zero.
///
/// ```
/// use affkp_frames::hand_pose;
/// use nalgebra::{Point3, Vector3};
/// // From above, closing along base y.
/// let tcp = hand_pose(&Point3::new(0.5, 0.0, 0.1), &Vector3::y(), &-Vector3::z(), None)?;
/// assert!((tcp.rotation * Vector3::z() + Vector3::z()).norm() < 1e-12);
/// assert!((tcp.rotation * Vector3::x() + Vector3::x()).norm() < 1e-12);
/// // Preferring +x turns the hand by a half turn.
/// let turned = hand_pose(&Point3::new(0.5, 0.0, 0.1), &Vector3::y(), &-Vector3::z(),
///     Some(&Vector3::x()))?;
/// assert!((turned.rotation * Vector3::x() - Vector3::x()).norm() < 1e-12);
/// # Ok::<(), affkp_frames::FrameError>(())
/// ```
pub fn hand_pose(
    origin: &Point3<f64>,
    closing: &Vector3<f64>,
    approach: &Vector3<f64>,
    prefer_x: Option<&Vector3<f64>>,
) -> Result<Isometry3<f64>> {
    let rotation =
        hand_rotation(closing, approach, prefer_x).ok_or(FrameError::InvalidParameter {
            name: "closing",
            value: closing.dot(approach),
            expected: "a closing axis not parallel to the approach axis",
        })?;
    Ok(Isometry3::from_parts(
        Translation3::from(origin.coords),
        rotation,
    ))
}

/// [`hand_pose`] for axes known to be orthonormal (a frame's own axes).
pub(crate) fn hand_pose_of_axes(
    origin: &Point3<f64>,
    closing: &Vector3<f64>,
    approach: &Vector3<f64>,
) -> Isometry3<f64> {
    // A frame's axes are orthonormal (its rotation is a unit quaternion),
    // so the fallback (identity) is never taken.
    let rotation = hand_rotation(closing, approach, None).unwrap_or_else(UnitQuaternion::identity);
    Isometry3::from_parts(Translation3::from(origin.coords), rotation)
}
