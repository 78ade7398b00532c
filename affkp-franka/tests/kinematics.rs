//! Forward kinematics against the Franka FCI docs' DH table and the
//! design's reference poses (listed in the crate docs), the Jacobian against finite
//! differences, conversions.

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

use affkp_franka::nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};
use affkp_franka::{
    EndFrame, JointLimits, Joints, Q_READY, Robot, from_libfranka, from_row_major, to_libfranka,
    to_row_major,
};
use proptest::prelude::*;

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

#[test]
fn fk_at_zero_matches_reference() {
    let robot = Robot::panda();
    let f = robot.fk(&[0.0; 7], EndFrame::Flange);
    let p = f.translation.vector;
    assert!((p - Vector3::new(0.088, 0.0, 0.926)).norm() < 1e-12, "{p}");
    let r = f.rotation.to_rotation_matrix().into_inner();
    assert!(
        (r - Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0)))
            .abs()
            .max()
            < 1e-12,
        "{r}"
    );
    // The TCP is 0.1034 m further along the flange's z (down) and turned by -pi/4.
    let t = robot.fk(&[0.0; 7], EndFrame::Tcp);
    assert!((t.translation.vector - Vector3::new(0.088, 0.0, 0.926 - 0.1034)).norm() < 1e-12);
    let rt = t.rotation.to_rotation_matrix().into_inner();
    let s = FRAC_PI_4.sin();
    // diag(1,-1,-1) * Rz(-pi/4): columns (c, s, 0), (s, -c, 0)... computed by hand.
    let expect = Matrix3::new(s, s, 0.0, s, -s, 0.0, 0.0, 0.0, -1.0);
    assert!((rt - expect).abs().max() < 1e-12, "{rt}");
}

#[test]
fn fk_at_ready_matches_reference() {
    for robot in [Robot::panda(), Robot::fr3()] {
        let f = robot.fk(&Q_READY, EndFrame::Flange).translation.vector;
        assert!(
            (f - Vector3::new(0.306891, 0.0, 0.590282)).norm() < 2e-6,
            "{f}"
        );
        let t = robot.fk(&Q_READY, EndFrame::Tcp).translation.vector;
        assert!(
            (t - Vector3::new(0.306891, 0.0, 0.486882)).norm() < 2e-6,
            "{t}"
        );
        // At q_ready the TCP points straight down with its x along base x.
        let r = robot
            .fk(&Q_READY, EndFrame::Tcp)
            .rotation
            .to_rotation_matrix()
            .into_inner();
        assert!(
            (r - Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0)))
                .abs()
                .max()
                < 1e-12,
            "{r}"
        );
    }
}

#[test]
fn fk_links_are_consistent() {
    let robot = Robot::panda();
    let q = [0.3, -0.5, 0.2, -2.0, 0.4, 1.8, -0.7];
    let links = robot.fk_links(&q);
    // Joint 1's frame sits at d1 above the base and turns with q1.
    assert!((links[0].translation.vector - Vector3::new(0.0, 0.0, 0.333)).norm() < 1e-12);
    assert!(
        links[0]
            .rotation
            .angle_to(&UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.3))
            < 1e-12
    );
    // Frames 1 and 2 share their origin; frames 5 and 6 too (the wrist).
    assert!((links[0].translation.vector - links[1].translation.vector).norm() < 1e-12);
    assert!((links[4].translation.vector - links[5].translation.vector).norm() < 1e-12);
    // |p2 p4| and |p4 p6| are the DH link lengths.
    let l24 = (links[3].translation.vector - links[1].translation.vector).norm();
    let l46 = (links[5].translation.vector - links[3].translation.vector).norm();
    assert!(close(
        l24,
        (0.0825f64.powi(2) + 0.316f64.powi(2)).sqrt(),
        1e-12
    ));
    assert!(close(
        l46,
        (0.0825f64.powi(2) + 0.384f64.powi(2)).sqrt(),
        1e-12
    ));
    assert!(
        (links[7].translation.vector - robot.fk(&q, EndFrame::Flange).translation.vector).norm()
            < 1e-12
    );
    assert!(
        (links[8].translation.vector - robot.fk(&q, EndFrame::Tcp).translation.vector).norm()
            < 1e-12
    );
    let m = robot.fk_matrix(&q, EndFrame::Tcp);
    assert!(
        (m - robot.fk(&q, EndFrame::Tcp).to_homogeneous())
            .abs()
            .max()
            < 1e-12
    );
}

#[test]
fn user_tcp_is_applied() {
    let tcp = Isometry3::from_parts(
        Translation3::new(0.01, 0.02, 0.2),
        UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3),
    );
    let robot = Robot::panda().with_tcp(tcp).unwrap();
    let q = [0.1, 0.2, -0.3, -1.5, 0.5, 1.0, 0.2];
    let expect = robot.fk(&q, EndFrame::Flange) * tcp;
    let got = robot.fk(&q, EndFrame::Tcp);
    assert!((got.to_homogeneous() - expect.to_homogeneous()).abs().max() < 1e-12);
}

#[test]
fn libfranka_arrays_are_column_major() {
    let robot = Robot::panda();
    let t = robot.fk(&Q_READY, EndFrame::Tcp);
    let a = to_libfranka(&t);
    // Translation in elements 12..15, last row (3, 7, 11, 15) = (0, 0, 0, 1).
    assert!(
        close(a[12], 0.306891, 2e-6) && close(a[13], 0.0, 1e-9) && close(a[14], 0.486882, 2e-6)
    );
    assert_eq!([a[3], a[7], a[11], a[15]], [0.0, 0.0, 0.0, 1.0]);
    let back = from_libfranka(&a).unwrap();
    assert!((back.to_homogeneous() - t.to_homogeneous()).abs().max() < 1e-12);
    // A row-major matrix passed as if column-major is caught (last row wrong).
    let rows = to_row_major(&t);
    let flat: Vec<f64> = rows.iter().flatten().copied().collect();
    let wrong: [f64; 16] = flat.try_into().unwrap();
    assert!(from_libfranka(&wrong).is_err());
    let rt = from_row_major(&rows).unwrap();
    assert!((rt.to_homogeneous() - t.to_homogeneous()).abs().max() < 1e-12);
}

#[test]
fn bad_matrices_are_rejected() {
    let mut rows = to_row_major(&Isometry3::identity());
    rows[0][0] = f64::NAN;
    assert!(from_row_major(&rows).is_err());
    let mut rows = to_row_major(&Isometry3::identity());
    rows[0][0] = -1.0; // reflection
    assert!(from_row_major(&rows).is_err());
    let mut rows = to_row_major(&Isometry3::identity());
    rows[0][1] = 0.3; // not orthonormal
    assert!(from_row_major(&rows).is_err());
}

#[test]
fn manipulability_vanishes_at_singularity() {
    let robot = Robot::panda();
    // q4 at the elbow's stretched angle phi = atan2(B, A) (the maximum of
    // |p6 - p2|) leaves no motion along the arm: a singularity.
    let phi = (-2.0f64 * 0.0825 * (0.316 + 0.384)).atan2(2.0 * (0.316 * 0.384 - 0.0825 * 0.0825));
    let stretched = [0.0, 0.3, 0.0, phi, 0.0, 1.5, 0.0];
    let m_s = robot.manipulability(&stretched, EndFrame::Flange);
    let m_r = robot.manipulability(&Q_READY, EndFrame::Flange);
    assert!(m_s < 1e-9, "{m_s}");
    assert!(m_r > 1e-3, "{m_r}");
}

#[test]
fn fr3_velocity_limits_shrink_near_position_limits() {
    let l = JointLimits::fr3();
    let (lo, up) = l.velocity_bounds(&[0.0, 0.0, 0.0, -1.5, 0.0, 2.0, 0.0]);
    // Mid-range: the constant caps.
    assert!(close(up[0], 2.62, 1e-12) && close(lo[0], -2.62, 1e-12));
    // Joint 1 at 2.7: upper = -0.3 + sqrt(12 * 0.0501), hand-computed 0.47536.
    let (_, up) = l.velocity_bounds(&[2.7, 0.0, 0.0, -1.5, 0.0, 2.0, 0.0]);
    assert!(
        close(up[0], -0.3 + (12.0f64 * 0.0501).sqrt(), 1e-12),
        "{}",
        up[0]
    );
    // Past 2.7501 moving up is not allowed at all.
    let (lo, up) = l.velocity_bounds(&[2.8, 0.0, 0.0, -1.5, 0.0, 2.0, 0.0]);
    assert_eq!(up[0], 0.0);
    assert!(close(lo[0], -2.62, 1e-12));
    // The Panda has constant limits.
    let (lo, up) = JointLimits::panda().velocity_bounds(&[2.8, 0.0, 0.0, -1.5, 0.0, 2.0, 0.0]);
    assert_eq!(up, JointLimits::panda().dq_max);
    assert_eq!(lo, JointLimits::panda().dq_max.map(|v| -v));
}

#[test]
fn wrap_into_limits() {
    let l = JointLimits::panda();
    // q6 in (-0.0175, 3.7525): -2.8 wraps to 2 pi - 2.8.
    assert!(close(l.wrap_into(5, -2.8).unwrap(), 2.0 * PI - 2.8, 1e-12));
    assert!(close(l.wrap_into(5, 1.0).unwrap(), 1.0, 1e-12));
    assert!(l.wrap_into(5, -1.0).is_none());
    assert!(close(l.wrap_into(0, 2.0 * PI + 0.5).unwrap(), 0.5, 1e-12));
}

fn joints_in_limits() -> impl Strategy<Value = Joints> {
    let l = JointLimits::panda();
    let strat: Vec<_> = (0..7)
        .map(|i| (l.q_min[i] + 1e-3)..(l.q_max[i] - 1e-3))
        .collect();
    strat.prop_map(|v| v.try_into().unwrap())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    /// The geometric Jacobian matches central finite differences of FK:
    /// translation columns d p / d q_i, rotation columns log(R(q+h) R(q-h)^T) / 2h.
    #[test]
    fn jacobian_matches_finite_differences(q in joints_in_limits(), tcp in any::<bool>()) {
        let robot = Robot::fr3();
        let frame = if tcp { EndFrame::Tcp } else { EndFrame::Flange };
        let j = robot.jacobian(&q, frame);
        let h = 1e-6;
        for i in 0..7 {
            let mut qp = q; qp[i] += h;
            let mut qm = q; qm[i] -= h;
            let tp = robot.fk(&qp, frame);
            let tm = robot.fk(&qm, frame);
            let dv = (tp.translation.vector - tm.translation.vector) / (2.0 * h);
            let dw = (tp.rotation * tm.rotation.inverse()).scaled_axis() / (2.0 * h);
            for r in 0..3 {
                prop_assert!((j[(r, i)] - dv[r]).abs() < 1e-6, "v col {} row {}: {} vs {}", i, r, j[(r, i)], dv[r]);
                prop_assert!((j[(r + 3, i)] - dw[r]).abs() < 1e-6, "w col {} row {}: {} vs {}", i, r, j[(r + 3, i)], dw[r]);
            }
        }
    }

    /// Row-major and libfranka conversions round-trip.
    #[test]
    fn conversions_round_trip(q in joints_in_limits()) {
        let t = Robot::panda().fk(&q, EndFrame::Tcp);
        let a = from_libfranka(&to_libfranka(&t)).unwrap();
        let b = from_row_major(&to_row_major(&t)).unwrap();
        prop_assert!((a.to_homogeneous() - t.to_homogeneous()).abs().max() < 1e-12);
        prop_assert!((b.to_homogeneous() - t.to_homogeneous()).abs().max() < 1e-12);
    }
}

#[test]
fn half_pi_rotation_columns_are_exact() {
    // Joint 1 turning by pi/2 moves the q = 0 flange from +x to +y.
    let p = Robot::panda()
        .fk(&[FRAC_PI_2, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], EndFrame::Flange)
        .translation
        .vector;
    assert!((p - Vector3::new(0.0, 0.088, 0.926)).norm() < 1e-12);
}
