//! Planning from perceived frames (`PlanConfig::perceived`): the frames a
//! task reads are rebuilt from region origins, the camera and the table.

mod common;

use affkp_franka::nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};
use affkp_franka::{
    BLADE_ON_TABLE_M, BLADE_TOP_M, FrankaError, GRASP_SLIDES_M, HandState, HandTurn, Perceived,
    PlanConfig, Q_READY, Robot, Scene, SceneConfig, Task, TaskConfig, TaskFrame, WRAP_TURNS_RAD,
    collides, perceived_task_frames, perceived_task_waypoints, plan_task, plan_task_in_scene,
    plan_waypoints_in_scene, task_waypoints, task_waypoints_with_hand,
};
use common::frame;

/// A 2 cm knife handle lying along base y at (0.4, 0, 0.012), its blade
/// toward +y.
fn knife_handle() -> TaskFrame {
    let mut handle = frame(
        "grasp",
        [0.4, 0.0, 0.012],
        [0.0, 1.0, 0.0],
        [-1.0, 0.0, 0.0],
    );
    handle.width_m = Some(0.02);
    handle
}

fn pose_of(plan: &affkp_franka::Plan, name: &str) -> Isometry3<f64> {
    plan.waypoints
        .iter()
        .find(|w| w.waypoint.name == name)
        .unwrap_or_else(|| panic!("no {name} waypoint"))
        .waypoint
        .pose
}

/// A cup of radius 3.5 cm standing at (0.55, 0, 0.08), seen from +x: its
/// wrap-grasp origin lies on the side facing the camera, one radius out.
/// With the camera given, the grasp moves onto the cup's axis.
#[test]
fn a_wrap_grasp_moves_onto_the_axis_away_from_the_camera() {
    let r = 0.035;
    let mut cup = frame(
        "wrap-grasp",
        [0.55 + r, 0.0, 0.08],
        [0.0, 0.0, 1.0],
        [0.0, 1.0, 0.0],
    );
    cup.width_m = Some(1.9 * r);
    let robot = Robot::panda();
    let raw = plan_task(
        &robot,
        Task::Wrap,
        &[cup.clone()],
        &Q_READY,
        &PlanConfig::default(),
    )
    .unwrap();
    let cfg = PlanConfig {
        perceived: Some(Perceived {
            eye: Point3::new(1.2, 0.0, 0.5),
            table_z_m: Some(0.0),
            ..Perceived::default()
        }),
        ..PlanConfig::default()
    };
    let moved = plan_task(&robot, Task::Wrap, &[cup], &Q_READY, &cfg).unwrap();
    let (a, b) = (pose_of(&raw, "grasp"), pose_of(&moved, "grasp"));
    let shift = b.translation.vector - a.translation.vector;
    assert!(
        (shift - Vector3::new(-r, 0.0, 0.0)).norm() < 1e-9,
        "{shift}"
    );
    assert!(a.rotation.angle_to(&b.rotation) < 1e-9);
}

/// A sausage of radius 1.3 cm lying along x on the table: the cut target
/// is its centre, from its origin's height over the table, whatever width
/// was perceived; a target given in the config is kept.
#[test]
fn the_cut_target_is_the_sausages_centre_unless_given() {
    let (c, r) = (Point3::new(0.5, 0.25, 0.013), 0.013);
    let eye = Point3::new(0.5, 0.9, 0.6);
    let t = Vector3::new(0.0, eye.y - c.y, eye.z - c.z).normalize();
    let o = c + t * r;
    let mut sausage = frame("wrap-grasp", [o.x, o.y, o.z], [1.0, 0.0, 0.0], t.into());
    sausage.width_m = Some(0.04);
    let handle = knife_handle();
    let mut blade = frame("cut", [0.4, 0.12, 0.01], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]);
    blade.contact = Some(Point3::new(0.41, 0.12, 0.005));
    let frames = [sausage, handle, blade];
    let p = Perceived {
        eye,
        ..Perceived::default()
    };
    let (_, tc) = perceived_task_frames(Task::Cut, &frames, &p, &TaskConfig::default()).unwrap();
    let got = Point3::from(tc.cut_target.unwrap());
    assert!((got - c).norm() < 1e-9, "{got}");
    assert_eq!(tc.cut_across, Some([1.0, 0.0, 0.0]));
    let given = TaskConfig {
        cut_target: Some([0.45, 0.2, 0.02]),
        ..TaskConfig::default()
    };
    let (_, tc) = perceived_task_frames(Task::Cut, &frames, &p, &given).unwrap();
    assert_eq!(tc.cut_target, given.cut_target);
}

/// A blade perceived lying on the table has its contact point at the
/// blade's top face over the table, wherever perception put its height;
/// one perceived higher than BLADE_ON_TABLE_M is kept; with no table, too.
#[test]
fn a_blade_on_the_table_takes_its_contacts_height_from_the_table() {
    let handle = knife_handle();
    let blade_at = |z: f64| {
        let mut b = frame("cut", [0.4, 0.12, z], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]);
        b.contact = Some(Point3::new(0.41, 0.12, z - 0.001));
        b
    };
    let contact = |blade: TaskFrame, p: &Perceived| {
        let (out, _) = perceived_task_frames(
            Task::Cut,
            &[handle.clone(), blade],
            p,
            &TaskConfig::default(),
        )
        .unwrap();
        let cut = out.iter().find(|f| f.affordance.name() == "cut").unwrap();
        cut.contact.unwrap()
    };
    let table = 0.02;
    let p = Perceived {
        eye: Point3::new(0.9, 0.3, 0.7),
        table_z_m: Some(table),
        ..Perceived::default()
    };
    // 9 mm too high, and 6 mm too low: both onto the table's blade height.
    for z in [table + 0.01, table - 0.005] {
        let c = contact(blade_at(z), &p);
        assert!((c.z - (table + BLADE_TOP_M)).abs() < 1e-12, "{c}");
        assert!(
            (c.x - 0.41).abs() < 1e-12 && (c.y - 0.12).abs() < 1e-12,
            "{c}"
        );
    }
    // A blade held up 5 cm over the table is not lying on it.
    let high = table + BLADE_ON_TABLE_M + 0.021;
    assert!((contact(blade_at(high), &p).z - (high - 0.001)).abs() < 1e-12);
    let no_table = Perceived {
        table_z_m: None,
        ..p
    };
    assert!((contact(blade_at(table + 0.01), &no_table).z - (table + 0.009)).abs() < 1e-12);
}

/// The spoon is pitched by the configured tilt over and in the bowl, and
/// not elsewhere.
#[test]
fn the_spoon_is_pitched_over_the_bowl() {
    let mut spoon = frame(
        "grasp",
        [0.45, 0.15, 0.012],
        [0.0, 1.0, 0.0],
        [-1.0, 0.0, 0.0],
    );
    spoon.width_m = Some(0.015);
    let scoop = frame(
        "scoop",
        [0.45, 0.27, 0.012],
        [0.0, 0.0, 1.0],
        [-1.0, 0.0, 0.0],
    );
    let mut bowl = frame(
        "contain",
        [0.5, -0.15, 0.05],
        [0.0, 0.0, 1.0],
        [0.0, 1.0, 0.0],
    );
    bowl.opening_center = Some(Point3::new(0.5, -0.15, 0.08));
    bowl.opening_size_m = Some([0.16, 0.16]);
    let frames = [spoon, scoop, bowl];
    let cfg = TaskConfig::default();
    let at = |tilt: f64| {
        let p = Perceived {
            eye: Point3::new(1.0, 0.0, 0.8),
            scoop_tilt_rad: tilt,
            ..Perceived::default()
        };
        perceived_task_waypoints(Task::Scoop, &frames, &p, &cfg, HandTurn::Natural).unwrap()
    };
    let (level, tilted) = (at(0.0), at(0.5));
    assert_eq!(level.len(), tilted.len());
    for (a, b) in level.iter().zip(&tilted) {
        let angle = a.pose.rotation.angle_to(&b.pose.rotation);
        if matches!(a.name, "above-contain" | "enter" | "sweep" | "leave") {
            assert!((angle - 0.5).abs() < 1e-9, "{}: {angle}", a.name);
        } else {
            assert!(
                angle < 1e-12 && a.pose.translation == b.pose.translation,
                "{}",
                a.name
            );
        }
    }
}

#[test]
fn a_bad_viewpoint_is_named() {
    let mut cup = frame(
        "wrap-grasp",
        [0.55, 0.0, 0.08],
        [0.0, 0.0, 1.0],
        [0.0, 1.0, 0.0],
    );
    cup.width_m = Some(0.07);
    let robot = Robot::panda();
    for (p, name) in [
        (
            Perceived {
                eye: Point3::new(f64::NAN, 0.0, 1.0),
                ..Perceived::default()
            },
            "eye",
        ),
        (
            Perceived {
                table_z_m: Some(f64::INFINITY),
                ..Perceived::default()
            },
            "table_z_m",
        ),
        (
            Perceived {
                scoop_tilt_rad: 2.0,
                ..Perceived::default()
            },
            "scoop_tilt_rad",
        ),
    ] {
        let cfg = PlanConfig {
            perceived: Some(p),
            ..PlanConfig::default()
        };
        match plan_task(&robot, Task::Wrap, &[cup.clone()], &Q_READY, &cfg) {
            Err(FrankaError::InvalidParameter { name: n, .. }) => assert_eq!(n, name),
            other => panic!("{name}: {other:?}"),
        }
    }
}

/// A body lying on its side (axis level) is wrap-grasped from straight
/// above, closing level across its axis; a standing one from the side.
#[test]
fn a_lying_body_is_wrap_grasped_from_above() {
    let axis = Vector3::new(1.0, 1.0, 0.0).normalize();
    let mut mug = frame("wrap-grasp", [0.5, 0.1, 0.04], axis.into(), [0.0, 0.0, 1.0]);
    mug.width_m = Some(0.07);
    let w = task_waypoints(Task::Wrap, &[mug], &TaskConfig::default()).unwrap();
    let grasp = w.iter().find(|w| w.name == "grasp").unwrap();
    let approach = grasp.pose.rotation * Vector3::z();
    let closing = grasp.pose.rotation * Vector3::y();
    assert!((approach + Vector3::z()).norm() < 1e-9, "{approach}");
    assert!(
        closing.z.abs() < 1e-9 && closing.dot(&axis).abs() < 1e-9,
        "{closing}"
    );
    assert_eq!(grasp.pose.translation.vector, Vector3::new(0.5, 0.1, 0.04));
    let pre = w.iter().find(|w| w.name == "pre-grasp").unwrap();
    assert!(pre.pose.translation.z > grasp.pose.translation.z + 0.05);
    // Standing: the approach comes from the side, tilted down by 45 degrees.
    let mut cup = frame(
        "wrap-grasp",
        [0.5, 0.1, 0.04],
        [0.0, 0.0, 1.0],
        [0.0, 1.0, 0.0],
    );
    cup.width_m = Some(0.07);
    let w = task_waypoints(Task::Wrap, &[cup], &TaskConfig::default()).unwrap();
    let approach = w[1].pose.rotation * Vector3::z();
    assert!(
        (approach.z + std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-9,
        "{approach}"
    );
}

/// A point where the rule's wrap approach puts the palm at the pre-grasp
/// blocks it and its
/// half turn; the planner then grips the cup from another side, one of
/// `WRAP_TURNS_RAD` about its axis, and that plan is free of the point.
#[test]
fn a_blocked_wrap_grasp_turns_about_the_cups_axis() {
    let mut cup = frame(
        "wrap-grasp",
        [0.55, 0.0, 0.06],
        [0.0, 0.0, 1.0],
        [0.0, 1.0, 0.0],
    );
    cup.width_m = Some(0.07);
    let robot = Robot::panda();
    let cfg = PlanConfig::default();
    let natural = task_waypoints(Task::Wrap, &[cup.clone()], &cfg.task).unwrap();
    let palm = natural[0].pose * Point3::new(0.0, 0.0, affkp_franka::PALM_CENTER_Z);
    let points = [palm];
    let scene = Scene::new(&points, SceneConfig::default()).unwrap();
    let blocked = plan_waypoints_in_scene(&robot, Task::Wrap, &natural, &Q_READY, &cfg, &scene);
    assert!(blocked.is_err());
    let plan =
        plan_task_in_scene(&robot, Task::Wrap, &[cup.clone()], &Q_READY, &cfg, &scene).unwrap();
    let closing = |r: &UnitQuaternion<f64>| r * Vector3::y();
    let turned = closing(&plan.waypoints[1].waypoint.pose.rotation);
    let angle = closing(&natural[1].pose.rotation).angle(&turned);
    assert!(
        WRAP_TURNS_RAD.iter().any(|t| (t.abs() - angle).abs() < 1e-6
            || (std::f64::consts::PI - t.abs() - angle).abs() < 1e-6),
        "{angle}"
    );
    // Checked here again, on its own: every planned configuration is free.
    for w in &plan.waypoints {
        let hand = HandState::open(0.07);
        assert!(
            matches!(collides(&robot, &w.q, &hand, &scene), Ok(None)),
            "{}",
            w.waypoint.name
        );
    }
}

/// A point beside the palm of the knife's natural grasp at the pre-grasp,
/// on the blade's side, blocks it and its half turn; the planner then grasps the
/// handle a little further along, by one of `GRASP_SLIDES_M` along the
/// line from the blade to the handle, the hand's orientation and the
/// cut stroke's shape unchanged, and that plan is free of the point.
#[test]
fn a_blocked_knife_grasp_slides_along_its_handle() {
    let handle = knife_handle();
    let mut blade = frame("cut", [0.4, 0.12, 0.01], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]);
    blade.contact = Some(Point3::new(0.41, 0.12, 0.005));
    let frames = [handle, blade];
    let robot = Robot::panda();
    let cfg = PlanConfig::default();
    let natural = task_waypoints(Task::Cut, &frames, &cfg.task).unwrap();
    // 2.5 cm from the palm's centre toward the blade: within the palm's
    // reach until the grasp slides far enough away from the blade.
    let palm = natural[0].pose * Point3::new(0.0, 0.0, affkp_franka::PALM_CENTER_Z);
    let points = [palm + Vector3::new(0.0, 0.025, 0.0)];
    let scene = Scene::new(&points, SceneConfig::default()).unwrap();
    assert!(plan_waypoints_in_scene(&robot, Task::Cut, &natural, &Q_READY, &cfg, &scene).is_err());
    let turned =
        task_waypoints_with_hand(Task::Cut, &frames, &cfg.task, HandTurn::HalfTurn).unwrap();
    assert!(plan_waypoints_in_scene(&robot, Task::Cut, &turned, &Q_READY, &cfg, &scene).is_err());
    let plan = plan_task_in_scene(&robot, Task::Cut, &frames, &Q_READY, &cfg, &scene).unwrap();
    // "Away" runs from the blade's origin (0.4, 0.12, 0.01) to the
    // handle's (0.4, 0, 0.012): -y, rising 2 mm over 12 cm.
    let away = Vector3::new(0.0, -0.12, 0.002).normalize();
    let (a, b) = (natural[1].pose, pose_of(&plan, "grasp"));
    let shift = b.translation.vector - a.translation.vector;
    assert!(
        GRASP_SLIDES_M
            .iter()
            .any(|s| (shift - away * *s).norm() < 1e-9),
        "{shift}"
    );
    // The same hand (or its half turn) and the same stroke relative to it.
    let grasp_turn = a.rotation.angle_to(&b.rotation);
    assert!(
        grasp_turn < 1e-9 || (grasp_turn - std::f64::consts::PI).abs() < 1e-9,
        "{grasp_turn}"
    );
    let stroke = |p: Isometry3<f64>, q: Isometry3<f64>| q.translation.vector - p.translation.vector;
    let planned_end = pose_of(&plan, "cut-end");
    let natural_end = natural.iter().find(|w| w.name == "cut-end").unwrap().pose;
    assert!((stroke(b, planned_end) - stroke(a, natural_end)).norm() < 1e-9);
    for w in &plan.waypoints {
        let hand = HandState::open(0.02);
        assert!(
            matches!(collides(&robot, &w.q, &hand, &scene), Ok(None)),
            "{}",
            w.waypoint.name
        );
    }
}

/// A width that is not one (NaN, negative) is refused by name, whether
/// the frames are taken as they are or as perceived.
#[test]
fn a_frame_width_that_is_not_a_width_is_refused() {
    let robot = Robot::panda();
    let perceived = PlanConfig {
        perceived: Some(Perceived::default()),
        ..PlanConfig::default()
    };
    for w in [f64::NAN, -0.01, f64::INFINITY] {
        let mut h = frame(
            "grasp",
            [0.4, 0.0, 0.012],
            [0.0, 1.0, 0.0],
            [-1.0, 0.0, 0.0],
        );
        h.width_m = Some(w);
        let mut b = frame("cut", [0.4, 0.12, 0.01], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]);
        b.contact = Some(Point3::new(0.41, 0.12, 0.005));
        let mut cup = frame(
            "wrap-grasp",
            [0.55, 0.0, 0.08],
            [0.0, 0.0, 1.0],
            [0.0, 1.0, 0.0],
        );
        cup.width_m = Some(w);
        for cfg in [PlanConfig::default(), perceived] {
            for (task, frames) in [
                (Task::Cut, vec![h.clone(), b.clone()]),
                (Task::Wrap, vec![cup.clone()]),
            ] {
                match plan_task(&robot, task, &frames, &Q_READY, &cfg) {
                    Err(FrankaError::TaskInput { reason, .. }) => {
                        assert!(
                            reason.contains("width") || reason.contains("finite"),
                            "{reason}"
                        )
                    }
                    other => panic!("{task:?} width {w}: {other:?}"),
                }
            }
        }
    }
}

/// A tomato of radius 2.5 cm on the table at (0.5, 0.1), seen from a
/// camera at (1.1, 0.5, 0.6): the grasp frame is at its centre, z up,
/// closing (y) along the level line of sight, whatever the wrap-grasp
/// frame's own y says; a camera straight above keeps the seen y made level.
#[test]
fn a_tomato_is_gripped_closing_along_the_line_of_sight() {
    let (c, r) = (Point3::new(0.5, 0.1, 0.025), 0.025);
    let eye = Point3::new(1.1, 0.5, 0.6);
    // The origin, (kp3 + kp4) / 2 of keypoints 60 degrees above and below
    // the equator on the side facing the camera, is half a radius in front
    // of the centre, level; the seen body's x is vertical, its y across the
    // view, level.
    let t = Vector3::new(eye.x - c.x, eye.y - c.y, 0.0).normalize();
    let o = c + t * (0.5 * r);
    let across = Vector3::z().cross(&t).normalize();
    let mut tomato = frame("wrap-grasp", o.into(), [0.0, 0.0, 1.0], across.into());
    tomato.width_m = Some(1.9 * r);
    let bowl = frame(
        "contain",
        [0.3, -0.2, 0.06],
        [0.0, 0.0, 1.0],
        [0.0, 1.0, 0.0],
    );
    let frames = [tomato.clone(), bowl.clone()];
    let p = Perceived {
        eye,
        ..Perceived::default()
    };
    let (out, _) =
        perceived_task_frames(Task::Tomato, &frames, &p, &TaskConfig::default()).unwrap();
    let g = &out[0];
    assert_eq!(g.affordance.name(), "grasp");
    assert!((g.origin() - c).norm() < 1e-9, "{}", g.origin());
    assert!((g.z_axis().into_inner() - Vector3::z()).norm() < 1e-9);
    let sight = Vector3::new(c.x - eye.x, c.y - eye.y, 0.0).normalize();
    let y = g.y_axis().into_inner();
    assert!(y.dot(&sight).abs() > 1.0 - 1e-9, "{y} vs {sight}");
    assert_eq!(g.width_m, tomato.width_m);
    // From straight above the line of sight has no level part.
    let above = Perceived {
        eye: Point3::new(c.x, c.y, 0.8),
        ..Perceived::default()
    };
    let mut seen = frame("wrap-grasp", c.into(), [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]);
    seen.width_m = Some(1.9 * r);
    let (out, _) =
        perceived_task_frames(Task::Tomato, &[seen, bowl], &above, &TaskConfig::default()).unwrap();
    let y = out[0].y_axis().into_inner();
    assert!((y - Vector3::y()).norm() < 1e-9, "{y}");
}
