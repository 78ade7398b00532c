//! Trajectories respect the limits at every sample and pass through the waypoints.

use affkp_franka::{
    FrankaError, JointLimits, JointWaypoint, Joints, Q_READY, Trajectory, TrajectoryConfig,
};
use proptest::prelude::*;

/// Checks every sample against position, (position-dependent) velocity and
/// acceleration limits scaled as configured, and that the velocity is the
/// derivative of the position (central differences).
fn assert_within_limits(tr: &Trajectory, l: &JointLimits, cfg: &TrajectoryConfig) {
    let samples = tr.samples();
    assert!(samples.len() >= 2);
    for s in &samples {
        assert!(
            (0..7).all(|i| s.q[i] >= l.q_min[i] && s.q[i] <= l.q_max[i]),
            "position {:?} at t = {}",
            s.q,
            s.t
        );
        let (lo, up) = l.velocity_bounds(&s.q);
        for i in 0..7 {
            assert!(
                s.dq[i] <= cfg.velocity_scale * up[i] + 1e-9
                    && s.dq[i] >= cfg.velocity_scale * lo[i] - 1e-9,
                "joint {} velocity {} outside [{}, {}] at t = {}",
                i + 1,
                s.dq[i],
                lo[i],
                up[i],
                s.t
            );
            assert!(
                s.ddq[i].abs() <= cfg.acceleration_scale * l.ddq_max[i] + 1e-9,
                "joint {} acceleration {} at t = {}",
                i + 1,
                s.ddq[i],
                s.t
            );
        }
        let h = 1e-6;
        if s.t > h && s.t < tr.duration() - h {
            let (a, b) = (tr.sample(s.t - h), tr.sample(s.t + h));
            for i in 0..7 {
                let fd = (b.q[i] - a.q[i]) / (2.0 * h);
                assert!(
                    (fd - s.dq[i]).abs() < 1e-4 * (1.0 + s.dq[i].abs()),
                    "dq {} vs finite difference {}",
                    s.dq[i],
                    fd
                );
            }
        }
    }
}

#[test]
fn single_joint_trapezoid_by_hand() {
    // Joint 1 of the Panda from 0 to 1 rad at full limits: v = 2.175,
    // a = 15; v^2 / a = 0.315 < 1, so a trapezoid of duration
    // 1 / 2.175 + 2.175 / 15 = 0.604770 s.
    let l = JointLimits::panda();
    let cfg = TrajectoryConfig {
        velocity_scale: 1.0,
        acceleration_scale: 1.0,
        sample_period_s: 0.001,
    };
    let mut b = Q_READY;
    b[0] = 1.0;
    let tr = Trajectory::new(
        &[
            JointWaypoint {
                q: Q_READY,
                dwell_s: 0.0,
            },
            JointWaypoint { q: b, dwell_s: 0.0 },
        ],
        &l,
        &cfg,
    )
    .unwrap();
    assert!(
        (tr.duration() - (1.0 / 2.175 + 2.175 / 15.0)).abs() < 1e-12,
        "{}",
        tr.duration()
    );
    let mid = tr.sample(tr.duration() / 2.0);
    assert!((mid.q[0] - 0.5).abs() < 1e-12 && (mid.dq[0] - 2.175).abs() < 1e-12);
    assert!(tr.sample(0.0).dq[0] == 0.0 && tr.sample(tr.duration()).dq[0].abs() < 1e-12);
    assert!((tr.sample(tr.duration()).q[0] - 1.0).abs() < 1e-12);
    // Short move: triangular, duration 2 sqrt(d / a) = 2 sqrt(0.01 / 15).
    let mut c = Q_READY;
    c[0] = 0.01;
    let tr = Trajectory::new(
        &[
            JointWaypoint {
                q: Q_READY,
                dwell_s: 0.0,
            },
            JointWaypoint { q: c, dwell_s: 0.5 },
        ],
        &l,
        &cfg,
    )
    .unwrap();
    assert!((tr.duration() - (2.0 * (0.01f64 / 15.0).sqrt() + 0.5)).abs() < 1e-12);
    assert_within_limits(&tr, &l, &cfg);
}

#[test]
fn joints_are_synchronised() {
    // Two joints with different distances arrive together and move in
    // proportion (straight line in joint space).
    let l = JointLimits::panda();
    let cfg = TrajectoryConfig::default();
    let mut b = Q_READY;
    b[0] += 1.0;
    b[5] += 0.25;
    let tr = Trajectory::new(
        &[
            JointWaypoint {
                q: Q_READY,
                dwell_s: 0.0,
            },
            JointWaypoint { q: b, dwell_s: 0.0 },
        ],
        &l,
        &cfg,
    )
    .unwrap();
    for s in tr.samples() {
        let s0 = s.q[0] - Q_READY[0];
        let s5 = s.q[5] - Q_READY[5];
        assert!((s5 - 0.25 * s0).abs() < 1e-12);
    }
}

#[test]
fn waypoints_are_reached_at_their_times() {
    let l = JointLimits::fr3();
    let cfg = TrajectoryConfig::default();
    let mut q1 = Q_READY;
    q1[0] = 0.8;
    q1[3] = -2.0;
    let mut q2 = q1;
    q2[6] = -0.5;
    let wps = [
        JointWaypoint {
            q: Q_READY,
            dwell_s: 0.0,
        },
        JointWaypoint {
            q: q1,
            dwell_s: 1.0,
        },
        JointWaypoint {
            q: q2,
            dwell_s: 0.0,
        },
    ];
    let tr = Trajectory::new(&wps, &l, &cfg).unwrap();
    let times = tr.waypoint_times();
    assert_eq!(times.len(), 3);
    for (w, &t) in wps.iter().zip(times) {
        let s = tr.sample(t);
        assert!(s.q.iter().zip(&w.q).all(|(a, b)| (a - b).abs() < 1e-12));
        assert!(s.dq.iter().all(|v| v.abs() < 1e-12));
    }
    // The dwell holds still.
    let s = tr.sample(times[1] + 0.5);
    assert!(s.q.iter().zip(&q1).all(|(a, b)| (a - b).abs() < 1e-12));
    assert_within_limits(&tr, &l, &cfg);
}

#[test]
fn fr3_slows_down_near_its_velocity_limits() {
    // Joint 1 ending at 2.70 rad: the FR3's limit there is
    // -0.3 + sqrt(12 * 0.0501) = 0.475 rad/s, well below 2.62.
    let l = JointLimits::fr3();
    let cfg = TrajectoryConfig {
        velocity_scale: 1.0,
        acceleration_scale: 1.0,
        sample_period_s: 0.001,
    };
    let mut a = Q_READY;
    a[3] = -1.5;
    a[5] = 2.0;
    let mut b = a;
    b[0] = 2.70;
    let wps = [
        JointWaypoint { q: a, dwell_s: 0.0 },
        JointWaypoint { q: b, dwell_s: 0.0 },
    ];
    let fr3 = Trajectory::new(&wps, &l, &cfg).unwrap();
    let mut constant = l.clone();
    constant.velocity_law = None;
    let plain = Trajectory::new(&wps, &constant, &cfg).unwrap();
    assert!(
        fr3.duration() > plain.duration() * 1.2,
        "{} vs {}",
        fr3.duration(),
        plain.duration()
    );
    assert_within_limits(&fr3, &l, &cfg);
    // Moving further up from 2.8 rad is forbidden by the law: an error, not a violation.
    let mut c = a;
    c[0] = 2.8;
    let mut d = a;
    d[0] = 2.85;
    let e = Trajectory::new(
        &[
            JointWaypoint { q: c, dwell_s: 0.0 },
            JointWaypoint { q: d, dwell_s: 0.0 },
        ],
        &l,
        &cfg,
    )
    .unwrap_err();
    assert!(
        matches!(e, FrankaError::Trajectory { segment: 0, .. }),
        "{e}"
    );
}

#[test]
fn bad_inputs_are_errors() {
    let l = JointLimits::panda();
    let cfg = TrajectoryConfig::default();
    assert!(Trajectory::new(&[], &l, &cfg).is_err());
    let mut bad = Q_READY;
    bad[3] = 0.5; // above q4's upper limit
    assert!(matches!(
        Trajectory::new(
            &[
                JointWaypoint {
                    q: Q_READY,
                    dwell_s: 0.0
                },
                JointWaypoint {
                    q: bad,
                    dwell_s: 0.0
                }
            ],
            &l,
            &cfg
        ),
        Err(FrankaError::JointOutOfLimits { joint: 4, .. })
    ));
    let cfg = TrajectoryConfig {
        velocity_scale: 0.0,
        ..TrajectoryConfig::default()
    };
    assert!(
        Trajectory::new(
            &[JointWaypoint {
                q: Q_READY,
                dwell_s: 0.0
            }],
            &l,
            &cfg
        )
        .is_err()
    );
}

fn joints_in(l: JointLimits) -> impl Strategy<Value = Joints> {
    let strat: Vec<_> = (0..7)
        .map(|i| (l.q_min[i] + 1e-3)..(l.q_max[i] - 1e-3))
        .collect();
    strat.prop_map(|v| v.try_into().unwrap())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// Random in-limit waypoints: every sample within limits, on both robots.
    #[test]
    fn random_trajectories_respect_limits(wps in proptest::collection::vec(joints_in(JointLimits::panda()), 2..5), fr3 in any::<bool>(), full in any::<bool>()) {
        let l = if fr3 { JointLimits::fr3() } else { JointLimits::panda() };
        let wps: Vec<Joints> = wps.into_iter().filter(|q| l.contains(q)).collect();
        prop_assume!(wps.len() >= 2);
        let cfg = if full { TrajectoryConfig { velocity_scale: 1.0, acceleration_scale: 1.0, sample_period_s: 0.005 } } else { TrajectoryConfig::default() };
        let wps: Vec<_> = wps.into_iter().map(|q| JointWaypoint { q, dwell_s: 0.0 }).collect();
        match Trajectory::new(&wps, &l, &cfg) {
            Ok(tr) => assert_within_limits(&tr, &l, &cfg),
            // The FR3 law forbids some moves next to its position limits.
            Err(e) => prop_assert!(fr3 && matches!(e, FrankaError::Trajectory { .. }), "{}", e),
        }
    }
}

#[test]
fn zero_velocity_limits_and_huge_sample_counts_are_errors() {
    let mut l = JointLimits::panda();
    l.dq_max[2] = 0.0;
    let wps = [
        JointWaypoint {
            q: Q_READY,
            dwell_s: 0.0,
        },
        JointWaypoint {
            q: Q_READY,
            dwell_s: 1.0,
        },
    ];
    assert!(matches!(
        Trajectory::new(&wps, &l, &TrajectoryConfig::default()),
        Err(FrankaError::InvalidParameter { name: "dq_max", .. })
    ));
    let cfg = TrajectoryConfig {
        sample_period_s: 1e-9,
        ..TrajectoryConfig::default()
    };
    assert!(Trajectory::new(&wps, &JointLimits::panda(), &cfg).is_err());
    // A single waypoint with a dwell is a valid, motionless trajectory.
    let tr = Trajectory::new(
        &wps[1..],
        &JointLimits::panda(),
        &TrajectoryConfig::default(),
    )
    .unwrap();
    assert_eq!(tr.duration(), 1.0);
    assert_eq!(tr.sample(0.5).q, Q_READY);
}
