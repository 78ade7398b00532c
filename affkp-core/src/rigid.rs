//! The one reader of rigid transforms in affkp: 4x4 row-major pose
//! matrices, 3x3 row-major rotations and `[x, y, z, w]` quaternions, all
//! checked against one tolerance, [`RIGID_TOLERANCE`].
//!
//! The interchange form of a pose is a row-major 4x4 matrix
//! `[[r00, r01, r02, x], [r10, r11, r12, y], [r20, r21, r22, z], [0, 0, 0, 1]]`
//! (`rows[i][j]` is row i, column j; the columns of the rotation block are
//! the frame's x, y, z axes in the parent frame; translation in metres).
//! Every affkp crate and every `affkp` command reads poses through these
//! functions, so a file one of them accepts, all accept: affkp-frames for
//! the frame JSON and hand-eye extrinsics, affkp-franka for IK targets and
//! task frames.
//!
//! ```
//! use affkp_core::{isometry_from_rows, isometry_to_rows};
//! let rows = [
//!     [0.0, -1.0, 0.0, 0.5],
//!     [1.0, 0.0, 0.0, 0.0],
//!     [0.0, 0.0, 1.0, 0.2],
//!     [0.0, 0.0, 0.0, 1.0],
//! ];
//! let t = isometry_from_rows(&rows)?;
//! let p = t * affkp_core::nalgebra::Point3::new(1.0, 0.0, 0.0);
//! assert!((p - affkp_core::nalgebra::Point3::new(0.5, 1.0, 0.2)).norm() < 1e-12);
//! assert!((isometry_to_rows(&t)[0][1] + 1.0).abs() < 1e-12);
//! // A scaled matrix is not a rigid transform.
//! assert!(isometry_from_rows(&[[2.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0],
//!     [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]).is_err());
//! # Ok::<(), affkp_core::CoreError>(())
//! ```

use nalgebra::{Isometry3, Matrix3, Matrix4, Quaternion, Rotation3, Translation3, UnitQuaternion};

use crate::error::{CoreError, Result};

/// How far a matrix read from a file may be from a rotation: the largest
/// entry of `R^T R - I`, the largest difference of the bottom row from
/// `[0, 0, 0, 1]`, and how far a quaternion's norm may be from 1. Loose
/// enough for matrices printed with four or more decimals (hand-eye
/// calibration files), tight enough to catch a scaled, sheared or
/// transposed-with-translation matrix.
pub const RIGID_TOLERANCE: f64 = 1e-4;

fn not_rigid(reason: String) -> CoreError {
    CoreError::NotRigid { reason }
}

fn check_finite<'a>(what: &'static str, values: impl IntoIterator<Item = &'a f64>) -> Result<()> {
    match values.into_iter().find(|v| !v.is_finite()) {
        Some(&value) => Err(CoreError::NonFinite { what, value }),
        None => Ok(()),
    }
}

/// The rotation of a 3x3 matrix, projected onto the nearest unit
/// quaternion.
///
/// # Errors
/// [`CoreError::NonFinite`] for a NaN or infinite entry;
/// [`CoreError::NotRigid`] when the matrix is not orthonormal within
/// [`RIGID_TOLERANCE`] or is a reflection (determinant < 0).
pub fn rotation_from_matrix(m: &Matrix3<f64>) -> Result<UnitQuaternion<f64>> {
    check_finite("rotation entry", m.iter())?;
    let err = (m.transpose() * m - Matrix3::identity()).amax();
    if err > RIGID_TOLERANCE {
        return Err(not_rigid(format!(
            "rotation is not orthonormal: max |R^T R - I| = {err:e} > {RIGID_TOLERANCE:e}"
        )));
    }
    let det = m.determinant();
    if det < 0.0 {
        return Err(not_rigid(format!(
            "rotation has determinant {det} (a reflection, not right-handed)"
        )));
    }
    let mut q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*m));
    q.renormalize();
    Ok(q)
}

/// The rotation whose matrix has rows `rows` (the frame JSON's
/// `rotation`); see [`rotation_from_matrix`].
///
/// # Errors
/// As [`rotation_from_matrix`].
pub fn rotation_from_rows(rows: &[[f64; 3]; 3]) -> Result<UnitQuaternion<f64>> {
    rotation_from_matrix(&Matrix3::from_fn(|r, c| rows[r][c]))
}

/// The rotation of a quaternion written `[x, y, z, w]` (ROS order),
/// renormalised.
///
/// # Errors
/// [`CoreError::NonFinite`] for a NaN or infinite entry;
/// [`CoreError::NotRigid`] when its norm is not within [`RIGID_TOLERANCE`]
/// of 1.
pub fn quaternion_from_xyzw(q: &[f64; 4]) -> Result<UnitQuaternion<f64>> {
    check_finite("quaternion entry", q.iter())?;
    let raw = Quaternion::new(q[3], q[0], q[1], q[2]);
    let n = raw.norm();
    if (n - 1.0).abs() > RIGID_TOLERANCE {
        return Err(not_rigid(format!(
            "quaternion {q:?} has norm {n}, expected 1"
        )));
    }
    Ok(UnitQuaternion::from_quaternion(raw))
}

/// The rigid transform of a homogeneous 4x4 matrix (e.g. `base_T_camera`
/// from a hand-eye calibration, or an IK target).
///
/// # Errors
/// [`CoreError::NonFinite`] for a NaN or infinite entry;
/// [`CoreError::NotRigid`] when the bottom row is not `[0, 0, 0, 1]`
/// within [`RIGID_TOLERANCE`] (a row/column-major mix-up shows here) or
/// the rotation block is not a rotation (see [`rotation_from_matrix`]).
pub fn isometry_from_matrix(m: &Matrix4<f64>) -> Result<Isometry3<f64>> {
    check_finite("matrix entry", m.iter())?;
    let bottom = [m[(3, 0)], m[(3, 1)], m[(3, 2)], m[(3, 3)]];
    let off = [0.0, 0.0, 0.0, 1.0]
        .iter()
        .zip(bottom.iter())
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    if off > RIGID_TOLERANCE {
        return Err(not_rigid(format!(
            "last row is {bottom:?}, expected [0, 0, 0, 1] (row/column-major mix-up?)"
        )));
    }
    let q = rotation_from_matrix(&m.fixed_view::<3, 3>(0, 0).into_owned())?;
    let t = Translation3::new(m[(0, 3)], m[(1, 3)], m[(2, 3)]);
    Ok(Isometry3::from_parts(t, q))
}

/// The rigid transform of a row-major 4x4 matrix (`rows[i][j]` = row i,
/// column j); see [`isometry_from_matrix`].
///
/// # Errors
/// As [`isometry_from_matrix`].
pub fn isometry_from_rows(rows: &[[f64; 4]; 4]) -> Result<Isometry3<f64>> {
    isometry_from_matrix(&Matrix4::from_fn(|i, j| rows[i][j]))
}

/// The row-major 4x4 matrix of a rigid transform.
pub fn isometry_to_rows(pose: &Isometry3<f64>) -> [[f64; 4]; 4] {
    let m = pose.to_homogeneous();
    [0, 1, 2, 3].map(|r| [m[(r, 0)], m[(r, 1)], m[(r, 2)], m[(r, 3)]])
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    const ID: [[f64; 4]; 4] = [
        [1.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0],
        [0.0, 0.0, 0.0, 1.0],
    ];

    #[test]
    fn round_trip_and_half_turn() {
        let t = Isometry3::from_parts(
            Translation3::new(0.3, -0.2, 1.1),
            UnitQuaternion::from_axis_angle(
                &nalgebra::Unit::new_normalize(Vector3::new(1.0, 2.0, -0.5)),
                2.9,
            ),
        );
        let back = isometry_from_rows(&isometry_to_rows(&t)).unwrap();
        assert!((back.translation.vector - t.translation.vector).norm() < 1e-15);
        assert!(back.rotation.angle_to(&t.rotation) < 1e-12);
        let mut half = ID;
        half[1][1] = -1.0;
        half[2][2] = -1.0;
        let expected = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
        assert!(
            isometry_from_rows(&half)
                .unwrap()
                .rotation
                .angle_to(&expected)
                < 1e-12
        );
    }

    #[test]
    fn non_rigid_matrices_are_rejected_at_one_tolerance() {
        let edit = |i: usize, j: usize, v: f64| {
            let mut m = ID;
            m[i][j] = v;
            m
        };
        assert!(matches!(
            isometry_from_rows(&edit(1, 3, f64::NAN)),
            Err(CoreError::NonFinite { .. })
        ));
        for m in [edit(2, 2, -1.0), edit(0, 1, 0.1), edit(3, 0, 0.5)] {
            assert!(matches!(
                isometry_from_rows(&m),
                Err(CoreError::NotRigid { .. })
            ));
        }
        // Just inside and just outside the tolerance.
        assert!(isometry_from_rows(&edit(3, 0, 0.5 * RIGID_TOLERANCE)).is_ok());
        assert!(isometry_from_rows(&edit(3, 0, 2.0 * RIGID_TOLERANCE)).is_err());
        // Rounded to 5 decimals, a rotation is still accepted.
        let (s, c) = 0.3f64.sin_cos();
        let round = |v: f64| (v * 1e5).round() / 1e5;
        let rows = [
            [round(c), round(-s), 0.0],
            [round(s), round(c), 0.0],
            [0.0, 0.0, 1.0],
        ];
        assert!((rotation_from_rows(&rows).unwrap().angle() - 0.3).abs() < 1e-4);
        assert!(quaternion_from_xyzw(&[0.0, 0.0, 0.0, 1.0 + 0.5 * RIGID_TOLERANCE]).is_ok());
        assert!(quaternion_from_xyzw(&[0.0, 0.0, 0.0, 1.1]).is_err());
    }
}
