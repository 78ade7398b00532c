//! Where affkp-franka meets the other crates: frames from affkp-frames go
//! into the planner as they are, poses are read by affkp-core's one reader,
//! and the plan's JSON document is derived once.

use affkp_core::{Affordance, Keypoints};
use affkp_frames::{AffordanceFrame, frame_from, isometry_from_rows};
use affkp_franka::{
    PlanConfig, PlanReport, Q_READY, Robot, Task, from_libfranka, from_row_major, parse_frames,
    plan_task, to_libfranka, to_row_major,
};
use serde_json::{Value, json};

/// A cup 0.515 m in front of the robot: kp1, kp2 across its body at the
/// grasp height (7 cm apart), kp3 on its top edge and kp4 on its base, on
/// the side facing the robot.
fn cup() -> AffordanceFrame {
    let kp = Keypoints::from_arrays([
        [0.55, -0.035, 0.08],
        [0.55, 0.035, 0.08],
        [0.515, 0.0, 0.13],
        [0.515, 0.0, 0.03],
    ]);
    frame_from(Affordance::WrapGrasp, &kp).unwrap()
}

#[test]
fn a_frame_from_affkp_frames_is_planned_without_serialisation() {
    let robot = Robot::panda();
    let frame = cup();
    let plan = plan_task(
        &robot,
        Task::Wrap,
        std::slice::from_ref(&frame),
        &Q_READY,
        &PlanConfig::default(),
    )
    .unwrap();
    assert_eq!(plan.waypoints.len(), 3);
    for s in plan.trajectory.samples() {
        assert!(robot.limits().contains(&s.q));
    }
    // The JSON path (what `affkp frames` prints and `affkp plan` reads)
    // plans the same motion.
    let json = serde_json::to_string(&[frame]).unwrap();
    let read = parse_frames(&json).unwrap();
    let again = plan_task(&robot, Task::Wrap, &read, &Q_READY, &PlanConfig::default()).unwrap();
    for (a, b) in plan.waypoints.iter().zip(&again.waypoints) {
        for i in 0..7 {
            assert!(
                (a.q[i] - b.q[i]).abs() < 1e-9,
                "{} q{}",
                a.waypoint.name,
                i + 1
            );
        }
    }
}

#[test]
fn a_misspelt_affordance_is_a_clear_parse_error() {
    let e = parse_frames(
        r#"[{"affordance": "wrap_grasp", "origin": [0.5, 0, 0.1], "quaternion": [0, 0, 0, 1], "width_m": 0.07}]"#,
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("unknown variant") && e.contains("wrap-grasp"),
        "{e}"
    );
}

#[test]
fn one_pose_reader_with_one_tolerance() {
    let (s, c) = 0.3f64.sin_cos();
    let round = |v: f64, digits: i32| (v * 10f64.powi(digits)).round() / 10f64.powi(digits);
    let pose = |digits: i32| {
        [
            [round(c, digits), round(-s, digits), 0.0, 0.5],
            [round(s, digits), round(c, digits), 0.0, 0.1],
            [0.0, 0.0, 1.0, 0.3],
            [0.0, 0.0, 0.0, 1.0],
        ]
    };
    let mut bottom = pose(12);
    bottom[3][0] = 5e-4;
    let mut scaled = pose(12);
    scaled[0][0] *= 1.01;
    // Five decimals (a calibration file) is accepted by both crates, two
    // decimals and a wrong bottom row by neither.
    for (name, rows, ok) in [
        ("exact", pose(12), true),
        ("5 decimals", pose(5), true),
        ("2 decimals", pose(2), false),
        ("bottom row", bottom, false),
        ("scaled", scaled, false),
    ] {
        assert_eq!(from_row_major(&rows).is_ok(), ok, "franka, {name}");
        assert_eq!(isometry_from_rows(&rows).is_ok(), ok, "frames, {name}");
        assert_eq!(
            affkp_core::isometry_from_rows(&rows).is_ok(),
            ok,
            "core, {name}"
        );
        // A frame with that rotation reads the same way.
        let frame = json!({"affordance": "grasp", "origin": [0.5, 0.1, 0.3],
            "rotation": [&rows[0][..3], &rows[1][..3], &rows[2][..3]]});
        if name != "bottom row" {
            assert_eq!(
                parse_frames(&json!([frame]).to_string()).is_ok(),
                ok,
                "frame, {name}"
            );
        }
    }
    let t = from_row_major(&pose(12)).unwrap();
    assert!(
        (from_libfranka(&to_libfranka(&t)).unwrap().to_homogeneous() - t.to_homogeneous()).amax()
            < 1e-12
    );
}

/// The document `affkp plan` printed before it was derived from
/// [`PlanReport`], built by hand as it was.
fn plan_json_by_hand(robot: &Robot, plan: &affkp_franka::Plan) -> Value {
    let times = plan.trajectory.waypoint_times();
    let waypoints: Vec<Value> = plan
        .waypoints
        .iter()
        .enumerate()
        .map(|(i, w)| {
            json!({
                "name": w.waypoint.name,
                "time": times[i + 1],
                "tcp": to_row_major(&w.waypoint.pose),
                "q": w.q,
                "gripper": w.waypoint.gripper,
                "dwell_s": w.waypoint.dwell_s,
            })
        })
        .collect();
    let samples = plan.trajectory.samples();
    let l = robot.limits();
    let (mut v_ratio, mut a_ratio) = (0.0f64, 0.0f64);
    for s in &samples {
        let (lo, up) = l.velocity_bounds(&s.q);
        for i in 0..7 {
            let bound = if s.dq[i] >= 0.0 { up[i] } else { -lo[i] };
            if s.dq[i] != 0.0 {
                v_ratio = v_ratio.max(s.dq[i].abs() / bound);
            }
            a_ratio = a_ratio.max(s.ddq[i].abs() / l.ddq_max[i]);
        }
    }
    let trajectory: Vec<Value> = samples
        .iter()
        .map(|s| json!({"time": s.t, "q": s.q, "dq": s.dq}))
        .collect();
    let summary = json!({
        "waypoints": plan.waypoints.len(),
        "samples": samples.len(),
        "duration_s": plan.trajectory.duration(),
        "max_velocity_fraction": v_ratio,
        "max_acceleration_fraction": a_ratio,
        "max_pos_err_m": plan.waypoints.iter().map(|w| w.pos_err_m).fold(0.0, f64::max),
        "max_rot_err_rad": plan.waypoints.iter().map(|w| w.rot_err_rad).fold(0.0, f64::max),
    });
    json!({
        "task": plan.task.name(),
        "robot": robot.kind().name(),
        "start": plan.start,
        "waypoints": waypoints,
        "trajectory": trajectory,
        "summary": summary,
    })
}

#[test]
fn the_plan_json_before_and_after_parses_the_same() {
    for robot in [Robot::panda(), Robot::fr3()] {
        let plan = plan_task(
            &robot,
            Task::Wrap,
            &[cup()],
            &Q_READY,
            &PlanConfig::default(),
        )
        .unwrap();
        // Compared as parsed documents: both texts go through the same
        // float parser (which may be an ulp off without serde_json's
        // `float_roundtrip`), and key order is not part of JSON.
        let before = plan_json_by_hand(&robot, &plan).to_string();
        let report = plan.report(&robot);
        let after = serde_json::to_string(&report).unwrap();
        let parse = |t: &str| serde_json::from_str::<Value>(t).unwrap();
        assert!(parse(&before) == parse(&after), "the documents differ");
        // The old text reads as the new type, as the new text does.
        let read: PlanReport = serde_json::from_str(&before).unwrap();
        let read_after: PlanReport = serde_json::from_str(&after).unwrap();
        assert!(read == read_after, "the reports differ");
        assert!(read.waypoints.iter().any(|w| w.gripper.is_some()));
    }
}
