//! Analytic and numerical IK: round trips, all branches, limits, errors.

use affkp_franka::nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use affkp_franka::{
    AnalyticIk, Branch, EndFrame, FrankaError, JointLimits, Joints, NumericIk, Q_READY, Robot,
};
use proptest::prelude::*;

fn joints_in(l: JointLimits, margin: f64) -> impl Strategy<Value = Joints> {
    let strat: Vec<_> = (0..7)
        .map(|i| (l.q_min[i] + margin)..(l.q_max[i] - margin))
        .collect();
    strat.prop_map(|v| v.try_into().unwrap())
}

fn max_abs_diff(a: &Joints, b: &Joints) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

fn assert_solution(robot: &Robot, target: &Isometry3<f64>, frame: EndFrame, q: &Joints) {
    assert!(robot.limits().contains(q), "{q:?} outside limits");
    let reached = robot.fk(q, frame);
    let (pe, re) = affkp_franka::pose_distance(&reached, target);
    assert!(pe < 1e-6 && re < 1e-6, "FK error {pe} m {re} rad for {q:?}");
}

#[test]
fn analytic_recovers_q_ready() {
    let robot = Robot::panda();
    let target = robot.fk(&Q_READY, EndFrame::Tcp);
    let all = AnalyticIk::default()
        .solve_all(&robot, &target, EndFrame::Tcp, Q_READY[6], &Q_READY)
        .unwrap();
    assert!(
        all.iter().any(|s| max_abs_diff(&s.q, &Q_READY) < 1e-9),
        "{all:?}"
    );
    for s in &all {
        assert_solution(&robot, &target, EndFrame::Tcp, &s.q);
        assert_eq!(s.q[6], Q_READY[6]);
    }
    let cc = AnalyticIk::default()
        .solve_case_consistent(&robot, &target, EndFrame::Tcp, Q_READY[6], &Q_READY)
        .unwrap();
    assert!(max_abs_diff(&cc.q, &Q_READY) < 1e-9, "{cc:?}");
    assert_eq!(cc.branch, Branch::of(&Q_READY));
}

#[test]
fn solutions_are_distinct_and_branches_differ() {
    let robot = Robot::panda();
    let q = [0.4, 0.3, -0.5, -1.9, 0.6, 1.7, 0.3];
    let target = robot.fk(&q, EndFrame::Flange);
    let all = AnalyticIk::default()
        .solve_all(&robot, &target, EndFrame::Flange, q[6], &q)
        .unwrap();
    assert!(all.len() >= 2, "{}", all.len());
    for (i, a) in all.iter().enumerate() {
        for b in &all[i + 1..] {
            assert!(max_abs_diff(&a.q, &b.q) > 1e-6);
            assert_ne!(a.branch, b.branch);
        }
    }
}

#[test]
fn shoulder_singularity_keeps_current_q1() {
    // q2 = 0 aligns axes 1 and 3: only q1 + q3 is defined.
    let robot = Robot::panda();
    let q = [0.5, 0.0, 0.3, -1.8, 0.2, 1.6, 0.4];
    let target = robot.fk(&q, EndFrame::Tcp);
    let current = [0.7, 0.1, 0.0, -1.8, 0.2, 1.6, 0.4];
    let all = AnalyticIk::default()
        .solve_all(&robot, &target, EndFrame::Tcp, q[6], &current)
        .unwrap();
    let s = all
        .iter()
        .find(|s| s.q[1].abs() < 1e-6)
        .expect("a q2 = 0 solution");
    assert!((s.q[0] - 0.7).abs() < 1e-12, "{:?}", s.q);
    assert!((s.q[0] + s.q[2] - 0.8).abs() < 1e-9, "{:?}", s.q);
    assert_solution(&robot, &target, EndFrame::Tcp, &s.q);
}

#[test]
fn unreachable_poses_give_errors() {
    let robot = Robot::panda();
    let far = Isometry3::from_parts(Translation3::new(1.5, 0.0, 0.5), UnitQuaternion::identity());
    let e = AnalyticIk::default()
        .solve_all(&robot, &far, EndFrame::Tcp, 0.0, &Q_READY)
        .unwrap_err();
    assert!(matches!(e, FrankaError::Unreachable { .. }), "{e}");
    assert!(e.to_string().contains("reach"), "{e}");
    assert!(
        AnalyticIk::default()
            .solve_sweep(&robot, &far, EndFrame::Tcp, &Q_READY)
            .is_err()
    );
    let e = NumericIk {
        max_restarts: 5,
        ..NumericIk::default()
    }
    .solve(&robot, &far, EndFrame::Tcp, &Q_READY)
    .unwrap_err();
    match e {
        FrankaError::NotConverged { best_pos_err_m, .. } => {
            assert!(best_pos_err_m > 0.1 && best_pos_err_m.is_finite())
        }
        other => panic!("{other}"),
    }
    // A q7 outside its limits.
    let ok = robot.fk(&Q_READY, EndFrame::Tcp);
    assert!(
        AnalyticIk::default()
            .solve_all(&robot, &ok, EndFrame::Tcp, 3.0, &Q_READY)
            .is_err()
    );
    // NaN input.
    assert!(matches!(
        AnalyticIk::default().solve_all(&robot, &ok, EndFrame::Tcp, f64::NAN, &Q_READY),
        Err(FrankaError::NonFinite { .. })
    ));
    let mut bad = Q_READY;
    bad[2] = f64::NAN;
    assert!(
        NumericIk::default()
            .solve(&robot, &ok, EndFrame::Tcp, &bad)
            .is_err()
    );
}

#[test]
fn sweep_finds_a_solution_when_given_q7_has_none() {
    let robot = Robot::panda();
    // A pose reached with q7 = 2.5; asking at q7 = -2.5 fails, the sweep
    // from a current q7 of -2.5 must still succeed.
    let q = [0.2, 0.4, 0.1, -1.6, 0.3, 1.9, 2.5];
    let target = robot.fk(&q, EndFrame::Tcp);
    let mut current = Q_READY;
    current[6] = -2.5;
    let ik = AnalyticIk::default();
    if let Ok(sols) = ik.solve_all(&robot, &target, EndFrame::Tcp, -2.5, &current) {
        // Then every one of them is still a valid answer.
        for s in sols {
            assert_solution(&robot, &target, EndFrame::Tcp, &s.q);
        }
    }
    let ranked = ik
        .solve_sweep(&robot, &target, EndFrame::Tcp, &current)
        .unwrap();
    for s in &ranked {
        assert_solution(&robot, &target, EndFrame::Tcp, &s.q);
    }
    for w in ranked.windows(2) {
        assert!(
            ik.cost(robot.limits(), &w[0].q, &current)
                <= ik.cost(robot.limits(), &w[1].q, &current)
        );
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// With q7 taken from a random in-limit configuration, that configuration
    /// is among the analytic solutions, and every solution satisfies FK and
    /// the limits (Panda and FR3, flange and TCP, a user TCP too).
    #[test]
    fn analytic_contains_the_configuration(q in joints_in(JointLimits::panda(), 1e-3), which in 0usize..4) {
        let (robot, frame) = match which {
            0 => (Robot::panda(), EndFrame::Tcp),
            1 => (Robot::panda(), EndFrame::Flange),
            2 => (Robot::fr3(), EndFrame::Tcp),
            _ => (Robot::panda().with_tcp(Isometry3::from_parts(Translation3::new(0.02, -0.01, 0.15), UnitQuaternion::from_euler_angles(0.3, -0.2, 0.5))).unwrap(), EndFrame::Tcp),
        };
        prop_assume!(robot.limits().contains(&q));
        // Away from the shoulder singularity, where q1 is free.
        prop_assume!(q[1].abs() > 1e-6);
        let target = robot.fk(&q, frame);
        let all = AnalyticIk::default().solve_all(&robot, &target, frame, q[6], &q).unwrap();
        let best = all.iter().map(|s| max_abs_diff(&s.q, &q)).fold(f64::INFINITY, f64::min);
        prop_assert!(best < 1e-7, "closest solution differs by {}", best);
        for s in &all {
            prop_assert!(robot.limits().contains(&s.q));
            let (pe, re) = affkp_franka::pose_distance(&robot.fk(&s.q, frame), &target);
            prop_assert!(pe < 1e-9 && re < 1e-9, "{} {}", pe, re);
        }
        let cc = AnalyticIk::default().solve_case_consistent(&robot, &target, frame, q[6], &q).unwrap();
        prop_assert!(max_abs_diff(&cc.q, &q) < 1e-7);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Numerical IK from q_ready reaches random reachable TCP poses within
    /// 1e-6 m / 1e-6 rad, strictly inside the limits (singular poses
    /// included: the analytic fallback covers those damped steps miss).
    #[test]
    fn numeric_round_trip(q in joints_in(JointLimits::panda(), 1e-2), seed in 0u64..1000) {
        let robot = Robot::panda();
        let target = robot.fk(&q, EndFrame::Tcp);
        let s = NumericIk { seed, ..NumericIk::default() }.solve(&robot, &target, EndFrame::Tcp, &Q_READY).unwrap();
        prop_assert!(robot.limits().contains(&s.q));
        let (pe, re) = affkp_franka::pose_distance(&robot.fk(&s.q, EndFrame::Tcp), &target);
        prop_assert!(pe <= 1e-6 && re <= 1e-6, "{} {}", pe, re);
        prop_assert!((pe - s.pos_err_m).abs() < 1e-9);
    }

    /// Starting next to the answer, away from singularities, the numerical
    /// solver returns the nearby solution (continuity), not another branch.
    #[test]
    fn numeric_stays_near_current(q in joints_in(JointLimits::panda(), 0.05)) {
        let robot = Robot::panda();
        prop_assume!(robot.manipulability(&q, EndFrame::Tcp) > 0.01);
        let target = robot.fk(&q, EndFrame::Tcp);
        let start: Joints = std::array::from_fn(|i| q[i] + 0.01 * ((i as f64) - 3.0) / 3.0);
        let s = NumericIk::default().solve(&robot, &target, EndFrame::Tcp, &start).unwrap();
        prop_assert!(max_abs_diff(&s.q, &q) < 0.1, "{:?} vs {:?}", s.q, q);
    }
}

#[test]
fn numeric_answers_are_strictly_inside_limits_near_a_limit() {
    let robot = Robot::panda();
    let l = robot.limits();
    let mut q = Q_READY;
    q[3] = l.q_max[3] - 1e-4; // nearly stretched elbow, at its upper limit
    let target = robot.fk(&q, EndFrame::Tcp);
    let s = NumericIk::default()
        .solve(&robot, &target, EndFrame::Tcp, &Q_READY)
        .unwrap();
    assert!(l.contains(&s.q));
    assert_solution(&robot, &target, EndFrame::Tcp, &s.q);
}

#[test]
fn tcp_and_flange_targets_agree() {
    let robot = Robot::panda();
    let q = [0.1, -0.3, 0.2, -2.2, 0.1, 2.0, 0.9];
    let tcp = robot.fk(&q, EndFrame::Tcp);
    let flange = robot.fk(&q, EndFrame::Flange);
    let a = AnalyticIk::default()
        .solve_case_consistent(&robot, &tcp, EndFrame::Tcp, q[6], &q)
        .unwrap();
    let b = AnalyticIk::default()
        .solve_case_consistent(&robot, &flange, EndFrame::Flange, q[6], &q)
        .unwrap();
    assert!(max_abs_diff(&a.q, &b.q) < 1e-9);
    // Passing the flange pose as if it were the TCP pose gives another answer.
    let wrong = AnalyticIk::default().solve_all(&robot, &flange, EndFrame::Tcp, q[6], &q);
    if let Ok(w) = wrong {
        assert!(w.iter().all(|s| max_abs_diff(&s.q, &q) > 1e-3));
    }
    let _ = Vector3::<f64>::zeros();
}

#[test]
fn bad_solver_settings_are_errors_not_panics() {
    let robot = Robot::panda();
    let target = robot.fk(&Q_READY, EndFrame::Tcp);
    let tiny = AnalyticIk {
        sweep_step_rad: 1e-300,
        ..AnalyticIk::default()
    };
    assert!(matches!(
        tiny.solve_sweep(&robot, &target, EndFrame::Tcp, &Q_READY),
        Err(FrankaError::InvalidParameter { .. })
    ));
    let wide = NumericIk {
        limit_margin_rad: 10.0,
        ..NumericIk::default()
    };
    assert!(matches!(
        wide.solve(&robot, &target, EndFrame::Tcp, &Q_READY),
        Err(FrankaError::InvalidParameter { .. })
    ));
    let loose = NumericIk {
        tol_pos_m: 0.0,
        ..NumericIk::default()
    };
    assert!(
        loose
            .solve(&robot, &target, EndFrame::Tcp, &Q_READY)
            .is_err()
    );
}

/// A pose on the edge of the outer workspace boundary (the elbow at the
/// stretch singularity, q4 = -0.4687 against the reach maximum at -0.4673;
/// manipulability 2e-4, reachable only for q7 near 0): damped steps from
/// q_ready and from every restart stall near 0.1 mm (found by a random draw
/// of `numeric_round_trip`); the analytic q7 sweep that follows finds it,
/// so the solver answers within its tolerances, strictly inside the
/// limits. Starting at the answer it returns it. The sweep's default
/// 0.01 rad step passes over this pose's q7 window.
#[test]
fn numeric_at_the_stretch_singularity_falls_back_to_the_analytic_sweep() {
    let robot = Robot::panda();
    let q = [
        -2.1234144639414136,
        -1.2095403094024868,
        0.0,
        -0.4687495379215098,
        0.0,
        2.2811614234184425,
        0.0,
    ];
    assert!(robot.manipulability(&q, EndFrame::Tcp) < 1e-3);
    let target = robot.fk(&q, EndFrame::Tcp);
    assert!(
        AnalyticIk::default()
            .solve_sweep(&robot, &target, EndFrame::Tcp, &Q_READY)
            .is_err()
    );
    let ik = NumericIk::default();
    let s = ik.solve(&robot, &target, EndFrame::Tcp, &Q_READY).unwrap();
    assert!(robot.limits().contains(&s.q));
    let (pe, re) = affkp_franka::pose_distance(&robot.fk(&s.q, EndFrame::Tcp), &target);
    assert!(pe <= ik.tol_pos_m && re <= ik.tol_rot_rad, "{pe} {re}");
    assert!((pe - s.pos_err_m).abs() < 1e-12);
    let at = ik.solve(&robot, &target, EndFrame::Tcp, &q).unwrap();
    assert!(max_abs_diff(&at.q, &q) < 1e-9);
    // An unreachable pose (1 m beyond the reach) is still a clean error.
    let far = affkp_franka::nalgebra::Translation3::new(1.0, 0.0, 0.0) * target;
    assert!(matches!(
        ik.solve(&robot, &far, EndFrame::Tcp, &Q_READY),
        Err(FrankaError::NotConverged { .. })
    ));
}
