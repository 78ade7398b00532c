//! Rigid transforms as the row-major matrices of the interchange formats
//! (a pose is `[[r00, r01, r02, x], [r10, r11, r12, y], [r20, r21, r22, z],
//! [0, 0, 0, 1]]`; a frame's `rotation` is the 3x3 block, row-major).
//!
//! These are affkp-core's readers ([`affkp_core::isometry_from_rows`] and
//! friends, one tolerance for every crate and command) with their errors
//! as [`FrameError::NotRigid`].

use affkp_core::CoreError;
use nalgebra::{Isometry3, UnitQuaternion};

use crate::error::{FrameError, Result};

pub use affkp_core::{RIGID_TOLERANCE, isometry_to_rows};

pub(crate) fn not_rigid(e: CoreError) -> FrameError {
    match e {
        CoreError::NotRigid { reason } => FrameError::NotRigid { reason },
        other => FrameError::NotRigid {
            reason: other.to_string(),
        },
    }
}

/// The rotation whose matrix has rows `rows`, projected onto the nearest
/// unit quaternion ([`affkp_core::rotation_from_rows`]).
///
/// # Errors
/// [`FrameError::NotRigid`] when an entry is not finite, the matrix is not
/// orthonormal within [`RIGID_TOLERANCE`], or it is a reflection
/// (determinant < 0).
pub fn rotation_from_rows(rows: &[[f64; 3]; 3]) -> Result<UnitQuaternion<f64>> {
    affkp_core::rotation_from_rows(rows).map_err(not_rigid)
}

/// The rigid transform of a 4x4 row-major matrix (e.g. `base_T_camera`
/// from a hand-eye calibration; [`affkp_core::isometry_from_rows`]).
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
    affkp_core::isometry_from_rows(rows).map_err(not_rigid)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, Vector3};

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
