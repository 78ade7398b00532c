//! The four tasks on hand-built scenes in front of the robot.

mod common;

use affkp_core::Affordance;
use affkp_franka::nalgebra::{Matrix3, Point3, Unit, Vector3};
use affkp_franka::{
    EndFrame, FrankaError, Gripper, PlanConfig, Q_READY, Robot, Task, TaskConfig, TaskFrame,
    parse_frames, plan_task, task_waypoints, tool_and_grasp,
};
use common::frame;

/// A knife lying along base y: handle at y = 0, blade toward +y, edge down.
fn knife() -> Vec<TaskFrame> {
    let mut g = frame("grasp", [0.5, 0.0, 0.03], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]);
    g.width_m = Some(0.02);
    let mut c = frame("cut", [0.5, 0.12, 0.03], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]);
    c.contact = Some(Point3::new(0.5, 0.12, 0.01));
    c.direction = Some(Unit::new_normalize(Vector3::new(0.0, 0.0, -1.0)));
    vec![g, c]
}

fn bowl(at: [f64; 3]) -> TaskFrame {
    let mut b = frame("contain", at, [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]);
    b.opening_center = Some(Point3::new(at[0], at[1], at[2] + 0.04));
    b.opening_size_m = Some([0.16, 0.16]);
    b
}

fn scenes() -> Vec<(Task, Vec<TaskFrame>)> {
    let mut tomato = frame("grasp", [0.5, 0.15, 0.04], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]);
    tomato.width_m = Some(0.06);
    let mut spoon = frame(
        "grasp",
        [0.45, 0.15, 0.03],
        [0.0, 1.0, 0.0],
        [-1.0, 0.0, 0.0],
    );
    spoon.width_m = Some(0.015);
    let scoop = frame(
        "scoop",
        [0.45, 0.27, 0.03],
        [0.0, 1.0, 0.0],
        [-1.0, 0.0, 0.0],
    );
    let mut cup = frame(
        "wrap-grasp",
        [0.55, 0.0, 0.08],
        [0.0, 0.0, 1.0],
        [0.0, 1.0, 0.0],
    );
    cup.width_m = Some(0.07);
    vec![
        (Task::Tomato, vec![tomato, bowl([0.45, -0.2, 0.05])]),
        (Task::Cut, knife()),
        (Task::Scoop, vec![spoon, scoop, bowl([0.5, -0.15, 0.05])]),
        (Task::Wrap, vec![cup]),
    ]
}

#[test]
fn every_task_plans_within_limits_on_both_robots() {
    for robot in [Robot::panda(), Robot::fr3()] {
        for (task, frames) in scenes() {
            let cfg = PlanConfig::default();
            let plan = plan_task(&robot, task, &frames, &Q_READY, &cfg)
                .unwrap_or_else(|e| panic!("{} {task}: {e}", robot.kind()));
            let l = robot.limits();
            // Joint waypoints reach their TCP poses.
            for w in &plan.waypoints {
                assert!(l.contains(&w.q));
                let (pe, re) =
                    affkp_franka::pose_distance(&robot.fk(&w.q, EndFrame::Tcp), &w.waypoint.pose);
                assert!(
                    pe < 1e-6 && re < 1e-6,
                    "{task} {}: {pe} {re}",
                    w.waypoint.name
                );
            }
            // Every sample within position, velocity and acceleration limits.
            let tc = cfg.trajectory;
            for s in plan.trajectory.samples() {
                let (lo, up) = l.velocity_bounds(&s.q);
                for i in 0..7 {
                    assert!(s.q[i] > l.q_min[i] && s.q[i] < l.q_max[i]);
                    assert!(
                        s.dq[i] <= tc.velocity_scale * up[i] + 1e-9
                            && s.dq[i] >= tc.velocity_scale * lo[i] - 1e-9,
                        "{task} t {} joint {}",
                        s.t,
                        i + 1
                    );
                    assert!(s.ddq[i].abs() <= tc.acceleration_scale * l.ddq_max[i] + 1e-9);
                }
            }
            // The trajectory starts at the start and ends at the last waypoint.
            let first = plan.trajectory.sample(0.0);
            assert_eq!(first.q, Q_READY);
            let last = plan.trajectory.sample(plan.trajectory.duration());
            let want = plan.waypoints.last().unwrap().q;
            assert!(last.q.iter().zip(&want).all(|(a, b)| (a - b).abs() < 1e-12));
        }
    }
}

#[test]
fn grasps_close_along_the_frame_y_and_approach_from_above() {
    let frames = &scenes()[0].1;
    let wps = task_waypoints(Task::Tomato, frames, &TaskConfig::default()).unwrap();
    let names: Vec<_> = wps.iter().map(|w| w.name).collect();
    assert_eq!(names, ["pre-grasp", "grasp", "lift", "release", "retreat"]);
    let grasp = &wps[1];
    let r = grasp.pose.rotation.to_rotation_matrix().into_inner();
    // Closing axis (TCP y) parallel to the frame's y, approach (TCP z) down.
    assert!((r.column(1).dot(&Vector3::y())).abs() > 1.0 - 1e-12);
    assert!((r.column(2) - Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-12);
    assert!((grasp.pose.translation.vector - Vector3::new(0.5, 0.15, 0.04)).norm() < 1e-12);
    // Pre-grasp 0.10 m above, lift 0.15 m up, release 0.10 m above the opening centre.
    assert!((wps[0].pose.translation.vector - Vector3::new(0.5, 0.15, 0.14)).norm() < 1e-12);
    assert!((wps[2].pose.translation.vector - Vector3::new(0.5, 0.15, 0.19)).norm() < 1e-12);
    assert!((wps[3].pose.translation.vector - Vector3::new(0.45, -0.2, 0.19)).norm() < 1e-12);
    assert_eq!(grasp.gripper, Some(Gripper::Grasp { width_m: 0.06 }));
    assert!(matches!(wps[3].gripper, Some(Gripper::Open { .. })));
}

#[test]
fn cut_moves_the_contact_point_to_the_target_and_along_the_direction() {
    let frames = knife();
    let target = [0.55, -0.1, 0.03];
    let cfg = TaskConfig {
        cut_target: Some(target),
        ..TaskConfig::default()
    };
    let wps = task_waypoints(Task::Cut, &frames, &cfg).unwrap();
    let grasp = wps.iter().find(|w| w.name == "grasp").unwrap().pose;
    let start = wps.iter().find(|w| w.name == "cut-start").unwrap().pose;
    let end = wps.iter().find(|w| w.name == "cut-end").unwrap().pose;
    // The contact point is rigid in the hand.
    let local = grasp.inverse() * Point3::new(0.5, 0.12, 0.01);
    let at_start = start * local;
    let at_end = end * local;
    // Starts approach_m before the target along the cutting direction (down)...
    assert!(
        (at_start.coords - Vector3::new(0.55, -0.1, 0.13)).norm() < 1e-9,
        "{at_start}"
    );
    // ... and ends cut_depth_m past it.
    assert!(
        (at_end.coords - Vector3::new(0.55, -0.1, 0.0)).norm() < 1e-9,
        "{at_end}"
    );
    // The tool keeps its orientation.
    assert!(start.rotation.angle_to(&grasp.rotation) < 1e-12);
}

#[test]
fn scoop_aligns_its_y_with_the_contain_y() {
    let (_, frames) = &scenes()[2];
    let wps = task_waypoints(Task::Scoop, frames, &TaskConfig::default()).unwrap();
    let grasp = wps.iter().find(|w| w.name == "grasp").unwrap().pose;
    let tcp_t_scoop = grasp.inverse() * frames[1].pose;
    for name in ["above-contain", "enter", "sweep", "leave"] {
        let w = wps.iter().find(|w| w.name == name).unwrap();
        let scoop = w.pose * tcp_t_scoop;
        let ys = scoop.rotation * Vector3::y();
        assert!(ys.dot(&Vector3::y()).abs() > 1.0 - 1e-9, "{name}: {ys}");
    }
    let enter = wps.iter().find(|w| w.name == "enter").unwrap().pose * tcp_t_scoop;
    let sweep = wps.iter().find(|w| w.name == "sweep").unwrap().pose * tcp_t_scoop;
    // Enter 2 cm below the opening centre, sweep 6 cm along the contain's y.
    assert!(
        (enter.translation.vector - Vector3::new(0.5, -0.18, 0.07)).norm() < 1e-9,
        "{}",
        enter.translation.vector
    );
    assert!(
        (sweep.translation.vector - enter.translation.vector - Vector3::new(0.0, 0.06, 0.0)).norm()
            < 1e-9
    );
}

#[test]
fn wrap_uses_the_width_lifts_and_holds() {
    let (_, frames) = &scenes()[3];
    let wps = task_waypoints(Task::Wrap, frames, &TaskConfig::default()).unwrap();
    assert_eq!(wps[1].gripper, Some(Gripper::Grasp { width_m: 0.07 }));
    let r: Matrix3<f64> = wps[1].pose.rotation.to_rotation_matrix().into_inner();
    // Approach away from the base (+x), tilted 45 degrees down, closing along y.
    let h = std::f64::consts::FRAC_1_SQRT_2;
    assert!(
        (r.column(2) - Vector3::new(h, 0.0, -h)).norm() < 1e-12,
        "{}",
        r.column(2)
    );
    assert!(r.column(1).dot(&Vector3::y()).abs() > 1.0 - 1e-12);
    assert!((wps[2].pose.translation.vector - Vector3::new(0.55, 0.0, 0.23)).norm() < 1e-12);
    assert_eq!(wps[2].dwell_s, 2.0);
}

#[test]
fn missing_frames_and_unreachable_waypoints_are_named() {
    let e = plan_task(
        &Robot::panda(),
        Task::Tomato,
        &knife()[1..],
        &Q_READY,
        &PlanConfig::default(),
    )
    .unwrap_err();
    assert!(
        matches!(e, FrankaError::TaskInput { task: "tomato", .. }),
        "{e}"
    );
    assert!(e.to_string().contains("\"grasp\""), "{e}");
    // A cup 1.5 m away: the pre-grasp fails first and says so.
    let mut cup = frame(
        "wrap-grasp",
        [1.5, 0.0, 0.08],
        [0.0, 0.0, 1.0],
        [0.0, 1.0, 0.0],
    );
    cup.width_m = Some(0.07);
    let e = plan_task(
        &Robot::panda(),
        Task::Wrap,
        &[cup.clone()],
        &Q_READY,
        &PlanConfig::default(),
    )
    .unwrap_err();
    match &e {
        FrankaError::Waypoint {
            task: "wrap",
            index: 0,
            name,
            ..
        } => assert_eq!(name, "pre-grasp"),
        other => panic!("{other}"),
    }
    // Too wide for the hand.
    cup.width_m = Some(0.12);
    let e = task_waypoints(Task::Wrap, &[cup], &TaskConfig::default()).unwrap_err();
    assert!(e.to_string().contains("exceeds"), "{e}");
    // A cut frame without a contact point.
    let mut k = knife();
    k[1].contact = None;
    assert!(task_waypoints(Task::Cut, &k, &TaskConfig::default()).is_err());
}

#[test]
fn frames_json_is_parsed_and_unknown_fields_ignored() {
    let json = r#"[
      {"affordance": "wrap-grasp", "origin": [0.55, 0.0, 0.08],
       "rotation": [[0, 0, -1], [0, 1, 0], [1, 0, 0]], "quaternion": [0, -0.7071, 0, 0.7071],
       "width_m": 0.07, "score": 0.93, "keypoints": [[0,0,0],[0,0,0],[0,0,0],[0,0,0]]},
      {"affordance": "cut", "origin": [0.5, 0.12, 0.03], "rotation": [[0,0,-1],[1,0,0],[0,-1,0]],
       "quaternion": [-0.5, -0.5, 0.5, 0.5], "contact": [0.5, 0.12, 0.01], "direction": [0, 0, -2]}
    ]"#;
    let frames = parse_frames(json).unwrap();
    assert_eq!(frames.len(), 2);
    assert_eq!(frames[0].width_m, Some(0.07));
    // Rotation columns are the axes: x = (0, 0, 1), y = (0, 1, 0), z = (-1, 0, 0).
    let [x, y, z] = frames[0].axes();
    assert!(
        (x - Vector3::z()).norm() < 1e-12
            && (y - Vector3::y()).norm() < 1e-12
            && (z + Vector3::x()).norm() < 1e-12
    );
    assert_eq!(
        frames[1].direction.map(|d| d.into_inner()),
        Some(Vector3::new(0.0, 0.0, -1.0))
    );
    assert_eq!(frames[1].contact, Some(Point3::new(0.5, 0.12, 0.01)));
    // Not orthonormal, or missing origin: errors.
    assert!(
        parse_frames(
            r#"[{"affordance": "grasp", "origin": [0,0,0], "rotation": [[2,0,0],[0,1,0],[0,0,1]]}]"#
        )
        .is_err()
    );
    assert!(
        parse_frames(r#"[{"affordance": "grasp", "rotation": [[1,0,0],[0,1,0],[0,0,1]]}]"#)
            .is_err()
    );
}

/// A grasp frame as a camera sees a handle lying along base y: kp3 -> kp4
/// across it, leaning `lean` rad toward a camera on the -x side.
fn leaning_handle(lean: f64) -> TaskFrame {
    let y = [-lean.cos(), 0.0, lean.sin()];
    let mut g = frame("grasp", [0.5, 0.0, 0.015], [0.0, 1.0, 0.0], y);
    g.width_m = Some(0.02);
    g
}

#[test]
fn top_grasps_approach_straight_down_and_close_level() {
    for lean in [0.0, 14f64.to_radians(), 29f64.to_radians()] {
        let mut frames = knife();
        frames[0] = leaning_handle(lean);
        let wps = task_waypoints(Task::Cut, &frames, &TaskConfig::default()).unwrap();
        let grasp = wps.iter().find(|w| w.name == "grasp").unwrap().pose;
        let r = grasp.rotation.to_rotation_matrix().into_inner();
        // Approach exactly down, closing along base x (the level part of
        // the leaning y), at the frame's origin.
        assert!(
            (r.column(2) - Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-12,
            "{lean}"
        );
        assert!(r.column(1).dot(&Vector3::x()).abs() > 1.0 - 1e-12, "{lean}");
        assert!((grasp.translation.vector - Vector3::new(0.5, 0.0, 0.015)).norm() < 1e-12);
    }
    // A closing axis steeper than 60 degrees keeps the frame's own axes.
    let mut frames = knife();
    frames[0] = leaning_handle(70f64.to_radians());
    let wps = task_waypoints(Task::Cut, &frames, &TaskConfig::default()).unwrap();
    let grasp = wps.iter().find(|w| w.name == "grasp").unwrap().pose;
    let y = grasp.rotation * Vector3::y();
    assert!((y.z.abs() - 70f64.to_radians().sin()).abs() < 1e-9, "{y}");
}

/// A knife whose (level) cutting direction points 10 degrees from base x.
fn flat_knife() -> Vec<TaskFrame> {
    let mut frames = knife();
    let d = Vector3::new(10f64.to_radians().cos(), 10f64.to_radians().sin(), 0.0);
    let c = &mut frames[1];
    c.direction = Some(Unit::new_normalize(d));
    c.contact = Some(c.origin() + d * 0.01);
    frames
}

#[test]
fn cut_across_turns_the_knife_the_least_so_the_stroke_crosses_the_axis() {
    let frames = flat_knife();
    let target = [0.5, 0.1, 0.012];
    let cfg = TaskConfig {
        cut_target: Some(target),
        cut_across: Some([0.0, 1.0, 0.0]),
        cut_crossing_rad: 30f64.to_radians(),
        ..TaskConfig::default()
    };
    let wps = task_waypoints(Task::Cut, &frames, &cfg).unwrap();
    let grasp = wps.iter().find(|w| w.name == "grasp").unwrap().pose;
    let start = wps.iter().find(|w| w.name == "cut-start").unwrap().pose;
    let end = wps.iter().find(|w| w.name == "cut-end").unwrap().pose;
    let local = grasp.inverse() * frames[1].contact.unwrap();
    let (a, b) = (start * local, end * local);
    // The strokes that cross base y at 30 degrees point 60, 120, -60 and
    // -120 degrees from x; from 10 degrees the smallest turn is 50 degrees.
    let want = Vector3::new(60f64.to_radians().cos(), 60f64.to_radians().sin(), 0.0);
    let stroke = b - a;
    assert!((stroke.normalize() - want).norm() < 1e-9, "{stroke}");
    assert!((stroke.norm() - (cfg.approach_m + cfg.cut_depth_m)).abs() < 1e-9);
    assert!(
        (a.coords - (Vector3::from(target) - want * cfg.approach_m)).norm() < 1e-9,
        "{a}"
    );
    // The knife turned about the vertical only, by 50 degrees.
    let turn = start.rotation * grasp.rotation.inverse();
    assert!((turn.angle() - 50f64.to_radians()).abs() < 1e-9);
    assert!(turn.axis().unwrap().z.abs() > 1.0 - 1e-12);
    // Without an axis the knife keeps its yaw.
    let keep = TaskConfig {
        cut_across: None,
        ..cfg
    };
    let wps = task_waypoints(Task::Cut, &frames, &keep).unwrap();
    let start = wps.iter().find(|w| w.name == "cut-start").unwrap().pose;
    assert!(start.rotation.angle_to(&grasp.rotation) < 1e-12);
}

#[test]
fn bad_cut_axis_and_crossing_are_named() {
    let frames = flat_knife();
    for (cfg, name) in [
        (
            TaskConfig {
                cut_across: Some([0.0, 0.0, 0.0]),
                ..TaskConfig::default()
            },
            "cut_across",
        ),
        (
            TaskConfig {
                cut_across: Some([f64::NAN, 1.0, 0.0]),
                ..TaskConfig::default()
            },
            "cut_across",
        ),
        (
            TaskConfig {
                cut_crossing_rad: 0.0,
                ..TaskConfig::default()
            },
            "cut_crossing_rad",
        ),
        (
            TaskConfig {
                cut_crossing_rad: 2.0,
                ..TaskConfig::default()
            },
            "cut_crossing_rad",
        ),
    ] {
        match task_waypoints(Task::Cut, &frames, &cfg) {
            Err(FrankaError::InvalidParameter { name: n, .. }) => assert_eq!(n, name),
            other => panic!("{name}: {other:?}"),
        }
    }
}

#[test]
fn scoop_and_cut_pair_the_tool_frame_with_the_handle_nearest_it() {
    // The spoon of the scoop scene (handle at y 0.15, bowl at y 0.27), a
    // spurious scoop region listed first inside the bowl (y -0.15) and a
    // spurious grasp listed first by the far edge (y 0.45, 18 cm from the
    // spoon's bowl; the handle is 12 cm from it).
    let (_, clean) = &scenes()[2];
    let inside = frame(
        "scoop",
        [0.5, -0.15, 0.03],
        [0.0, 1.0, 0.0],
        [-1.0, 0.0, 0.0],
    );
    let mut far = frame(
        "grasp",
        [0.45, 0.45, 0.03],
        [0.0, 1.0, 0.0],
        [-1.0, 0.0, 0.0],
    );
    far.width_m = Some(0.015);
    let noisy = vec![
        far.clone(),
        inside.clone(),
        clean[0].clone(),
        clean[1].clone(),
        clean[2].clone(),
    ];
    let (s, g) = tool_and_grasp(Task::Scoop, &noisy, Affordance::Scoop).unwrap();
    assert_eq!(s.pose, clean[1].pose);
    assert_eq!(g.pose, clean[0].pose);
    let cfg = TaskConfig::default();
    let want = task_waypoints(Task::Scoop, clean, &cfg).unwrap();
    let got = task_waypoints(Task::Scoop, &noisy, &cfg).unwrap();
    assert_eq!(want.len(), got.len());
    for (w, g) in want.iter().zip(&got) {
        assert_eq!((w.name, w.pose), (g.name, g.pose));
    }
    // The knife: a far grasp listed first is not the knife's handle.
    let knife = knife();
    let mut far = frame("grasp", [0.5, 0.4, 0.03], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]);
    far.width_m = Some(0.02);
    let noisy: Vec<TaskFrame> = std::iter::once(far).chain(knife.iter().cloned()).collect();
    let want = task_waypoints(Task::Cut, &knife, &cfg).unwrap();
    let got = task_waypoints(Task::Cut, &noisy, &cfg).unwrap();
    for (w, g) in want.iter().zip(&got) {
        assert_eq!((w.name, w.pose), (g.name, g.pose));
    }
    // No handle at all: named.
    let e = tool_and_grasp(Task::Scoop, &clean[1..2], Affordance::Scoop).unwrap_err();
    assert!(e.to_string().contains("\"grasp\""), "{e}");
}
