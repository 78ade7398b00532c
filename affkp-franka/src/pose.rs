//! Pose conversions (libfranka's column-major 16-array, row-major 4x4 JSON
//! matrices) and pose errors.
//!
//! libfranka stores `O_T_EE` column-major (`robot_state.h`: "Pose is
//! represented as a 4x4 matrix in column-major format"); the affkp
//! interchange format is a row-major `[[..4],[..4],[..4],[0,0,0,1]]`
//! (`[[r00, r01, r02, x], [r10, r11, r12, y], [r20, r21, r22, z], [0, 0, 0, 1]]`).
//! Mixing them up transposes the rotation and moves the translation into
//! the last row, which the reader catches.

use nalgebra::{Isometry3, Matrix3, Matrix4, Rotation3, UnitQuaternion, Vector3};

use crate::error::{FrankaError, Result};
use crate::robot::Rt;

pub use affkp_core::RIGID_TOLERANCE;

/// Validates a homogeneous matrix and turns it into an isometry, with
/// affkp-core's reader ([`affkp_core::isometry_from_matrix`], the one
/// reader of every affkp crate and command): the rotation block must be
/// orthonormal with determinant +1 (to [`RIGID_TOLERANCE`]), the last row
/// `[0, 0, 0, 1]`, every entry finite. The rotation is re-orthonormalised
/// through a quaternion.
///
/// # Errors
/// [`FrankaError::NonFinite`] or [`FrankaError::NotRigid`] saying which test failed.
pub fn isometry_from_matrix(m: &Matrix4<f64>) -> Result<Isometry3<f64>> {
    affkp_core::isometry_from_matrix(m).map_err(FrankaError::from)
}

/// A row-major 4x4 (`rows[i][j]` = row i, column j) to an isometry.
///
/// # Errors
/// As [`isometry_from_matrix`].
pub fn from_row_major(rows: &[[f64; 4]; 4]) -> Result<Isometry3<f64>> {
    isometry_from_matrix(&Matrix4::from_fn(|i, j| rows[i][j]))
}

/// An isometry to a row-major 4x4 (`[[r00, r01, r02, x], .., [0, 0, 0, 1]]`).
pub fn to_row_major(t: &Isometry3<f64>) -> [[f64; 4]; 4] {
    let m = t.to_homogeneous();
    std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)]))
}

/// libfranka's column-major 16-array (`O_T_EE`, `F_T_EE`) to an isometry.
///
/// # Errors
/// As [`isometry_from_matrix`].
pub fn from_libfranka(a: &[f64; 16]) -> Result<Isometry3<f64>> {
    isometry_from_matrix(&Matrix4::from_column_slice(a))
}

/// An isometry to libfranka's column-major 16-array.
pub fn to_libfranka(t: &Isometry3<f64>) -> [f64; 16] {
    let m = t.to_homogeneous();
    let mut out = [0.0; 16];
    out.copy_from_slice(m.as_slice()); // nalgebra stores column-major
    out
}

/// Checks that an isometry is finite.
pub(crate) fn check_isometry(t: &Isometry3<f64>) -> Result<()> {
    for &v in t.translation.vector.iter().chain(t.rotation.coords.iter()) {
        crate::error::check_finite("pose entry", v)?;
    }
    Ok(())
}

/// The rotation vector (axis * angle, angle in [0, pi]) of a rotation matrix:
/// the SO(3) logarithm. Uses `atan2(|skew|, (tr - 1) / 2)`, which stays
/// accurate near 0 where `acos` loses half the digits, and a quaternion
/// (Shepperd's method in nalgebra) near pi.
pub fn rotation_log(m: &Matrix3<f64>) -> Vector3<f64> {
    let v = Vector3::new(
        m[(2, 1)] - m[(1, 2)],
        m[(0, 2)] - m[(2, 0)],
        m[(1, 0)] - m[(0, 1)],
    ) * 0.5;
    let s = v.norm();
    let c = (m.trace() - 1.0) * 0.5;
    if c > -0.9 {
        let theta = s.atan2(c);
        if s < 1e-300 {
            Vector3::zeros()
        } else {
            v * (theta / s)
        }
    } else {
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*m)).scaled_axis()
    }
}

/// Error of `actual` against `target`: position vector `p_t - p` (m) and
/// rotation vector `log(R_t R^T)` (rad), both in the base frame, so that
/// `J dq` with the geometric Jacobian moves `actual` toward `target`.
pub(crate) fn pose_error(target: &Rt, actual: &Rt) -> (Vector3<f64>, Vector3<f64>) {
    (
        target.p - actual.p,
        rotation_log(&(target.r * actual.r.transpose())),
    )
}

/// Position error (m) and rotation error (rad) between two poses.
pub fn pose_distance(a: &Isometry3<f64>, b: &Isometry3<f64>) -> (f64, f64) {
    let (ep, er) = pose_error(&Rt::from_isometry(a), &Rt::from_isometry(b));
    (ep.norm(), er.norm())
}
