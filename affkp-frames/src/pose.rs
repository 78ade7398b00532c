//! Rigid transforms as the row-major matrices of the interchange formats
//! (DESIGN.md, "A pose": `[[...],[...],[...],[0,0,0,1]]`; "A frame":
//! `rotation` row-major).

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion};

use crate::error::{FrameError, Result};

/// How far a matrix read from a file may be from a rotation: the largest
/// entry of `R^T R - I`, and of the bottom row's difference from
/// `[0, 0, 0, 1]`. Loose enough for matrices printed with four or more
/// decimals (hand-eye calibration files), tight enough to catch a scaled,
/// sheared or transposed-with-translation matrix.
pub const RIGID_TOLERANCE: f64 = 1e-4;

/// The rotation whose matrix has rows `rows`, projected onto the nearest
/// unit quaternion.
///
/// # Errors
/// [`FrameError::NotRigid`] when an entry is not finite, the matrix is not
/// orthonormal within [`RIGID_TOLERANCE`], or it is a reflection
/// (determinant < 0).
pub fn rotation_from_rows(rows: &[[f64; 3]; 3]) -> Result<UnitQuaternion<f64>> {
    let m = Matrix3::from_fn(|r, c| rows[r][c]);
    if let Some(v) = m.iter().find(|v| !v.is_finite()) {
        return Err(FrameError::NotRigid {
            reason: format!("rotation entry {v} is not finite"),
        });
    }
    let err = (m.transpose() * m - Matrix3::identity()).amax();
    if err > RIGID_TOLERANCE {
        return Err(FrameError::NotRigid {
            reason: format!(
                "rotation is not orthonormal: max |R^T R - I| = {err:e} > {RIGID_TOLERANCE:e}"
            ),
        });
    }
    let det = m.determinant();
    if det < 0.0 {
        return Err(FrameError::NotRigid {
            reason: format!("rotation has determinant {det} (a reflection, not right-handed)"),
        });
    }
    let mut q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m));
    q.renormalize();
    Ok(q)
}

/// The rigid transform of a 4x4 row-major matrix (e.g. `base_T_camera`
/// from a hand-eye calibration).
///
/// # Errors
/// [`FrameError::NotRigid`] when an entry is not finite, the bottom row is
/// not `[0, 0, 0, 1]` within [`RIGID_TOLERANCE`], or the rotation block is
/// not a rotation (see [`rotation_from_rows`]).
///
/// ```
/// use affkp_frames::{isometry_from_rows, isometry_to_rows};
/// let rows = [
///     [0.0, -1.0, 0.0, 0.5],
///     [1.0, 0.0, 0.0, 0.0],
///     [0.0, 0.0, 1.0, 0.2],
///     [0.0, 0.0, 0.0, 1.0],
/// ];
/// let t = isometry_from_rows(&rows).unwrap();
/// let p = t * nalgebra::Point3::new(1.0, 0.0, 0.0);
/// assert!((p - nalgebra::Point3::new(0.5, 1.0, 0.2)).norm() < 1e-12);
/// let back = isometry_to_rows(&t);
/// assert!((back[0][1] + 1.0).abs() < 1e-12);
/// assert!(isometry_from_rows(&[[2.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0],
///     [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]).is_err());
/// ```
pub fn isometry_from_rows(rows: &[[f64; 4]; 4]) -> Result<Isometry3<f64>> {
    if let Some(v) = rows.iter().flatten().find(|v| !v.is_finite()) {
        return Err(FrameError::NotRigid {
            reason: format!("matrix entry {v} is not finite"),
        });
    }
    let bottom = rows[3];
    let off = [0.0, 0.0, 0.0, 1.0]
        .iter()
        .zip(bottom.iter())
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    if off > RIGID_TOLERANCE {
        return Err(FrameError::NotRigid {
            reason: format!("bottom row is {bottom:?}, expected [0, 0, 0, 1]"),
        });
    }
    let r = [0, 1, 2].map(|i| [rows[i][0], rows[i][1], rows[i][2]]);
    let q = rotation_from_rows(&r)?;
    let t = Translation3::new(rows[0][3], rows[1][3], rows[2][3]);
    Ok(Isometry3::from_parts(t, q))
}

/// The 4x4 row-major matrix of a rigid transform.
pub fn isometry_to_rows(pose: &Isometry3<f64>) -> [[f64; 4]; 4] {
    let m = pose.to_homogeneous();
    [0, 1, 2, 3].map(|r| [m[(r, 0)], m[(r, 1)], m[(r, 2)], m[(r, 3)]])
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn round_trip_of_a_general_transform() {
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
    }

    #[test]
    fn half_turn_is_read_correctly() {
        // A 180-degree turn about x: the case where naive conversions fail.
        let rows = [
            [1.0, 0.0, 0.0, 0.0],
            [0.0, -1.0, 0.0, 0.0],
            [0.0, 0.0, -1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
        ];
        let t = isometry_from_rows(&rows).unwrap();
        let expected = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
        assert!(t.rotation.angle_to(&expected) < 1e-12);
    }

    #[test]
    fn non_rigid_matrices_are_rejected() {
        let id = [
            [1.0, 0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
        ];
        isometry_from_rows(&id).unwrap();
        let mut reflect = id;
        reflect[2][2] = -1.0;
        let mut sheared = id;
        sheared[0][1] = 0.1;
        let mut bottom = id;
        bottom[3][0] = 0.5;
        let mut nan = id;
        nan[1][3] = f64::NAN;
        for (name, m) in [
            ("reflection", reflect),
            ("shear", sheared),
            ("bottom", bottom),
            ("nan", nan),
        ] {
            assert!(
                matches!(isometry_from_rows(&m), Err(FrameError::NotRigid { .. })),
                "{name} accepted"
            );
        }
        // Rounded to 5 decimals, a rotation is still accepted.
        let c = (0.3f64).cos();
        let s = (0.3f64).sin();
        let round = |v: f64| (v * 1e5).round() / 1e5;
        let rows = [
            [round(c), round(-s), 0.0],
            [round(s), round(c), 0.0],
            [0.0, 0.0, 1.0],
        ];
        let q = rotation_from_rows(&rows).unwrap();
        assert!((q.angle() - 0.3).abs() < 1e-4);
    }
}
