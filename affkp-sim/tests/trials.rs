//! One short trial per task on a hand-placed scene, asserting its success
//! rule, and trials that must fail.

use affkp_data::{Tool, ToolCategory};
use affkp_sim::{
    HandCommand, HandTrajectory, PlanConfig, Role, SimError, SimObject, Task, TrialConfig,
    TrialOutcome, TrialScene, ground_truth_frames, hand_trajectory, run_trial,
};
use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand::rngs::StdRng;

fn tool(category: ToolCategory, seed: u64) -> Tool {
    Tool::random(category, &mut StdRng::seed_from_u64(seed))
}

fn at(x: f64, y: f64, yaw_deg: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        nalgebra::Translation3::new(x, y, 0.0),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw_deg.to_radians()),
    )
}

fn object(category: ToolCategory, seed: u64, pose: Isometry3<f64>, role: Role) -> SimObject {
    SimObject {
        tool: tool(category, seed),
        base_from_tool: pose,
        role,
    }
}

fn scene(task: Task) -> TrialScene {
    let objects = match task {
        Task::Tomato => vec![
            object(ToolCategory::Tomato, 2, at(0.45, -0.12, 0.0), Role::Held),
            object(ToolCategory::Bowl, 1, at(0.52, 0.1, 0.0), Role::Target),
        ],
        Task::Cut => vec![
            object(ToolCategory::Knife, 1, at(0.42, 0.12, 0.0), Role::Held),
            object(ToolCategory::Sausage, 1, at(0.55, -0.1, 90.0), Role::Target),
        ],
        Task::Scoop => vec![
            object(ToolCategory::Spoon, 2, at(0.42, 0.15, 0.0), Role::Held),
            object(ToolCategory::Bowl, 3, at(0.52, -0.08, 0.0), Role::Target),
        ],
        Task::Wrap => vec![object(ToolCategory::Cup, 4, at(0.5, 0.0, 0.0), Role::Held)],
    };
    TrialScene::new(task, objects)
}

/// The trajectory the default planner makes for `frames` of `scene`.
fn default_path(
    task: Task,
    scene: &TrialScene,
    frames: &[affkp_frames::AffordanceFrame],
) -> HandTrajectory {
    hand_trajectory(
        task,
        frames,
        &scene.camera_position(),
        &PlanConfig::default(),
    )
    .unwrap()
}

fn run(task: Task) -> TrialOutcome {
    let scene = scene(task);
    let frames = ground_truth_frames(&scene).unwrap();
    let path = default_path(task, &scene, &frames);
    run_trial(task, &scene, &path, &TrialConfig::default()).unwrap()
}

#[test]
fn tomato_ends_in_the_bowl_at_rest() {
    let o = run(Task::Tomato);
    assert!(o.success, "{:?} {:?}", o.reason, o.metrics);
    assert!(o.metrics.above_rim_m.unwrap() < 0.0);
    assert!(o.metrics.speed_m_s.unwrap() <= 0.02);
}

#[test]
fn knife_edge_passes_through_the_sausage() {
    let o = run(Task::Cut);
    assert!(o.success, "{:?} {:?}", o.reason, o.metrics);
    assert!(o.metrics.in_hand_m.unwrap() <= 0.02);
    assert!(o.metrics.direction_rad.unwrap() <= 30f64.to_radians());
}

#[test]
fn spoon_enters_the_bowl_and_leaves_in_the_hand() {
    let o = run(Task::Scoop);
    assert!(o.success, "{:?} {:?}", o.reason, o.metrics);
    assert!(o.metrics.above_rim_m.unwrap() < 0.0);
}

#[test]
fn cup_is_lifted_and_held() {
    let o = run(Task::Wrap);
    assert!(o.success, "{:?} {:?}", o.reason, o.metrics);
    assert!(o.metrics.lift_m.unwrap() >= 0.10);
    assert!(o.metrics.slip_m.unwrap() <= 0.01);
}

#[test]
fn a_wrap_grasp_5_cm_short_of_the_cup_misses() {
    let scene = scene(Task::Wrap);
    let mut frames = ground_truth_frames(&scene).unwrap();
    // Move the wrap-grasp frame 5 cm toward the robot's base.
    for f in &mut frames {
        let o = f.pose.translation.vector;
        let toward_base = -Vector3::new(o.x, o.y, 0.0).normalize();
        f.pose.translation.vector += toward_base * 0.05;
    }
    let path = default_path(Task::Wrap, &scene, &frames);
    let o = run_trial(Task::Wrap, &scene, &path, &TrialConfig::default()).unwrap();
    assert!(!o.success);
    assert!(o.metrics.lift_m.unwrap() < 0.10, "{:?}", o.metrics);
    assert!(o.reason.unwrap().contains("cup rose"));
}

#[test]
fn a_tomato_released_beside_the_bowl_fails() {
    let mut scene = scene(Task::Tomato);
    // Swap the bowl far away after planning: the release misses it.
    let frames = ground_truth_frames(&scene).unwrap();
    let path = default_path(Task::Tomato, &scene, &frames);
    scene.objects[1].base_from_tool = at(0.5, 0.35, 0.0);
    let o = run_trial(Task::Tomato, &scene, &path, &TrialConfig::default()).unwrap();
    assert!(!o.success);
    assert!(o.reason.unwrap().contains("outside its rim"));
}

#[test]
fn trials_are_deterministic() {
    let scene = scene(Task::Wrap);
    let frames = ground_truth_frames(&scene).unwrap();
    let path = default_path(Task::Wrap, &scene, &frames);
    let cfg = TrialConfig::default();
    let (a, b) = (
        run_trial(Task::Wrap, &scene, &path, &cfg).unwrap(),
        run_trial(Task::Wrap, &scene, &path, &cfg).unwrap(),
    );
    assert_eq!(a, b);
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let tcp = Isometry3::translation(0.4, 0.0, 0.3);
    let cmd = |t_s: f64, tcp: Isometry3<f64>, width_m: f64| HandCommand { t_s, tcp, width_m };
    assert!(matches!(
        HandTrajectory::new(vec![], vec![]),
        Err(SimError::InvalidTrajectory(_))
    ));
    let mut nan = tcp;
    nan.translation.vector.x = f64::NAN;
    assert!(matches!(
        HandTrajectory::new(vec![cmd(0.0, tcp, 0.08), cmd(1.0, nan, 0.08)], vec![]),
        Err(SimError::NonFinite {
            index: 1,
            what: "pose"
        })
    ));
    assert!(HandTrajectory::new(vec![cmd(1.0, tcp, 0.08), cmd(0.5, tcp, 0.08)], vec![]).is_err());
    assert!(HandTrajectory::new(vec![cmd(0.0, tcp, 0.2)], vec![]).is_err());
    // A hand trajectory far too long is refused, not run.
    let long = HandTrajectory::new(vec![cmd(0.0, tcp, 0.08), cmd(1e6, tcp, 0.08)], vec![]).unwrap();
    assert!(matches!(
        run_trial(
            Task::Wrap,
            &scene(Task::Wrap),
            &long,
            &TrialConfig::default()
        ),
        Err(SimError::TooManySteps { .. })
    ));
    // Missing frames and objects.
    assert!(
        hand_trajectory(
            Task::Cut,
            &[],
            &nalgebra::Point3::origin(),
            &PlanConfig::default()
        )
        .is_err()
    );
    let empty = TrialScene::new(Task::Tomato, vec![]);
    let short = HandTrajectory::new(vec![cmd(0.0, tcp, 0.08)], vec![]).unwrap();
    assert!(matches!(
        run_trial(Task::Tomato, &empty, &short, &TrialConfig::default()),
        Err(SimError::Scene { .. })
    ));
    // An object without parts.
    let mut bare = scene(Task::Wrap);
    bare.objects[0].tool.parts.clear();
    assert!(matches!(
        run_trial(Task::Wrap, &bare, &short, &TrialConfig::default()),
        Err(SimError::EmptyShape { .. })
    ));
}

#[test]
fn a_tall_wide_cup_is_grasped_with_the_palm_clear_of_its_rim() {
    // Seed 0 draws a cup 6.7 cm wide and 8.9 cm tall: a TCP at its
    // mid-height puts the rim into the tilted hand's palm, which pushed the
    // cup away before the fingers closed.
    let scene = TrialScene::random(Task::Wrap, &affkp_sim::SceneSpec::default(), 0).unwrap();
    let frames = ground_truth_frames(&scene).unwrap();
    let path = default_path(Task::Wrap, &scene, &frames);
    let o = run_trial(Task::Wrap, &scene, &path, &TrialConfig::default()).unwrap();
    assert!(o.success, "{:?} {:?}", o.reason, o.metrics);
}

#[test]
fn random_scenes_redraw_a_pair_that_does_not_fit() {
    use affkp_sim::{SCENE_REDRAWS, SceneSpec};
    // A long spoon beside a wide bowl overflows the default area now and
    // then; the scene then draws both anew instead of failing the trial.
    let spec = SceneSpec::default();
    for seed in 0..300 {
        let scene = TrialScene::random(Task::Scoop, &spec, seed).unwrap();
        assert_eq!(scene.objects.len(), 2, "{seed}");
        // Apart by the gap, within the area.
        let centre = |o: &SimObject| {
            let [lo, hi] = o.tool.bounds();
            let c = o.base_from_tool * nalgebra::Point3::from((lo.coords + hi.coords) / 2.0);
            let r = (hi.x - lo.x).hypot(hi.y - lo.y) / 2.0;
            (c, r)
        };
        let ((a, ra), (b, rb)) = (centre(&scene.objects[0]), centre(&scene.objects[1]));
        assert!(
            (a.xy() - b.xy()).norm() >= ra + rb + spec.gap_m - 1e-9,
            "{seed}"
        );
        for (p, _) in [(a, ra), (b, rb)] {
            assert!((p.x - spec.center_m[0]).abs() <= spec.half_extent_m[0] + 1e-9);
            assert!((p.y - spec.center_m[1]).abs() <= spec.half_extent_m[1] + 1e-9);
        }
    }
    // An area no pair fits is an error that says so.
    let tiny = SceneSpec {
        half_extent_m: [0.0, 0.0],
        ..SceneSpec::default()
    };
    match TrialScene::random(Task::Scoop, &tiny, 3) {
        Err(SimError::Scene { reason, .. }) => {
            assert!(
                reason.contains(&format!("{SCENE_REDRAWS} draws")),
                "{reason}"
            )
        }
        other => panic!("{other:?}"),
    }
}

/// A ground-truth cut trial on the CLI's random scene `mix(seed, index)`.
fn random_cut(seed: u64, index: u64, plan: &PlanConfig) -> TrialOutcome {
    let scene = TrialScene::random(
        Task::Cut,
        &affkp_sim::SceneSpec::default(),
        affkp_data::mix(seed, index),
    )
    .unwrap();
    let frames = ground_truth_frames(&scene).unwrap();
    let path = hand_trajectory(Task::Cut, &frames, &scene.camera_position(), plan).unwrap();
    run_trial(Task::Cut, &scene, &path, &TrialConfig::default()).unwrap()
}

#[test]
fn the_fingers_hold_a_heavy_bladed_knife_without_pitching() {
    // `affkp trial --task cut` scenes (seed, trial) where the knife pitched
    // 8 to 12 degrees in the fingers while rapier recycled the pads'
    // contact points; with fresh hand contacts it turns under 2 degrees.
    for (seed, index) in [(0, 3), (1, 8), (1, 24)] {
        let o = random_cut(seed, index, &PlanConfig::default());
        assert!(
            o.success,
            "({seed}, {index}): {:?} {:?}",
            o.reason, o.metrics
        );
        let turn = o.metrics.in_hand_rad.unwrap().to_degrees();
        assert!(turn < 2.0, "({seed}, {index}): turned {turn:.1} degrees");
        assert!(o.metrics.in_hand_m.unwrap() < 0.003, "{:?}", o.metrics);
    }
}

#[test]
fn a_shallow_stroke_keeps_the_handle_off_a_long_sausage() {
    // A scene where a stroke crossing at 30 degrees drives the handle's
    // root into the sausage's end and pushes it aside mid-stroke (the edge
    // then stops inside it); at `CUT_CROSSING_RAD` (20 degrees) the edge
    // cuts. Of the CLI's scenes (seeds 0..5, trials 0..30) it is the one
    // that fails at 30 degrees and not at 20 since the pads stop at the
    // handle (before, (2, 16) failed too); all 150 cut at 20 degrees.
    // (With the 8 cm stroke of that time: 12 cm, today's, carries the
    // edge out of the pushed sausage at 30 degrees too.)
    let short = PlanConfig {
        task: affkp_franka::TaskConfig {
            cut_depth_m: 0.08,
            ..PlanConfig::default().task
        },
        ..PlanConfig::default()
    };
    let steep = PlanConfig {
        task: affkp_franka::TaskConfig {
            cut_crossing_rad: 30f64.to_radians(),
            ..short.task
        },
        ..short
    };
    assert!((affkp_sim::CUT_CROSSING_RAD.to_degrees() - 20.0).abs() < 1e-9);
    let o = random_cut(2, 13, &short);
    assert!(o.success, "(2, 13): {:?} {:?}", o.reason, o.metrics);
    let s = random_cut(2, 13, &steep);
    assert!(!s.success, "(2, 13) at 30 degrees: {:?}", s.metrics);
    assert!(
        s.reason
            .as_deref()
            .unwrap_or("")
            .contains("stops inside it"),
        "{:?}",
        s.reason
    );
}

#[test]
fn a_grasp_commanded_too_narrow_stops_at_the_cup_and_holds_it() {
    // The ground-truth path, with every finger command narrower than the
    // open hand cut to 60 %: the pads are told to close 1.5 cm or more
    // inside the cup's wall on each side.
    let scene = scene(Task::Wrap);
    let frames = ground_truth_frames(&scene).unwrap();
    let truth = frames.iter().find_map(|f| f.width_m).unwrap();
    let path = default_path(Task::Wrap, &scene, &frames);
    let open = path.commands()[0].width_m;
    let narrow: Vec<HandCommand> = path
        .commands()
        .iter()
        .map(|c| HandCommand {
            width_m: if c.width_m < open {
                0.6 * c.width_m
            } else {
                c.width_m
            },
            ..*c
        })
        .collect();
    let commanded = narrow
        .iter()
        .map(|c| c.width_m)
        .fold(f64::INFINITY, f64::min);
    let path = HandTrajectory::new(narrow, path.phases().to_vec()).unwrap();
    let cfg = TrialConfig {
        snapshots: 400,
        ..TrialConfig::default()
    };
    let o = run_trial(Task::Wrap, &scene, &path, &cfg).unwrap();
    // kp1-kp2 lie 0.95 of the diameter apart (`ACROSS_FRACTION`).
    let diameter = truth / 0.95;
    assert!(commanded < diameter - 0.03, "{commanded} vs {diameter}");
    // The pads stop at the cup, `squeeze` inside it, give or take a step's
    // travel (the command closes at most 8 cm in 0.5 s, 0.7 mm a step).
    assert_fingers_stopped_squeeze_inside(&o, diameter, "cup");
    assert!(o.success, "{:?} {:?}", o.reason, o.metrics);
}

/// The fingers' narrowest opening in a trial is
/// [`affkp_sim::PhysicsConfig::grip_squeeze_m`] inside an object
/// `diameter` wide, give or take a step's travel.
fn assert_fingers_stopped_squeeze_inside(o: &TrialOutcome, diameter: f64, what: &str) {
    let squeeze = affkp_sim::PhysicsConfig::default().grip_squeeze_m;
    let narrowest = o
        .snapshots
        .iter()
        .map(|s| s.width_m)
        .fold(f64::INFINITY, f64::min);
    assert!(
        (narrowest - (diameter - squeeze)).abs() < 1.5e-3,
        "the fingers closed to {narrowest} m on a {what} {diameter} m wide"
    );
}

#[test]
fn a_tomato_whose_width_is_seen_1_5_cm_too_wide_is_still_held() {
    // Perception's widths run wide: the shipped model's tomato frames
    // came out 0.9 to 1.1 cm too wide in most of the trials it dropped.
    // The grasp closes `squeeze_m` (2 cm) inside the width it is given
    // and stops at the tomato, so a width 1.5 cm too wide still grips;
    // with a 6 mm margin the fingers stop short of it and the trial fails.
    let scene = scene(Task::Tomato);
    let mut frames = ground_truth_frames(&scene).unwrap();
    for f in &mut frames {
        if f.affordance == affkp_core::Affordance::WrapGrasp {
            f.width_m = f.width_m.map(|w| w + 0.015);
        }
    }
    let run_with = |squeeze_m: f64| {
        let mut cfg = PlanConfig::default();
        cfg.motion.squeeze_m = squeeze_m;
        let path = hand_trajectory(Task::Tomato, &frames, &scene.camera_position(), &cfg).unwrap();
        run_trial(Task::Tomato, &scene, &path, &TrialConfig::default()).unwrap()
    };
    assert!((PlanConfig::default().motion.squeeze_m - 0.02).abs() < 1e-12);
    let o = run_with(0.02);
    assert!(o.success, "{:?} {:?}", o.reason, o.metrics);
    let loose = run_with(0.006);
    assert!(!loose.success, "{:?}", loose.metrics);
}

#[test]
fn releasing_a_deep_grasp_opens_from_where_the_fingers_stopped() {
    // A grasp commanded 4 cm inside the tomato stops at it; the release
    // then ramps the command up from 4 cm inside. The fingers must wait
    // where they stopped until the command passes them, not jump to the
    // command (which flung the tomato off the table).
    let scene = scene(Task::Tomato);
    let frames = ground_truth_frames(&scene).unwrap();
    let truth = frames
        .iter()
        .find(|f| f.affordance == affkp_core::Affordance::WrapGrasp)
        .and_then(|f| f.width_m)
        .unwrap();
    let diameter = truth / affkp_sim::ACROSS_FRACTION;
    let mut plan = PlanConfig::default();
    plan.motion.squeeze_m = 0.04;
    let path = hand_trajectory(Task::Tomato, &frames, &scene.camera_position(), &plan).unwrap();
    let commanded = path
        .commands()
        .iter()
        .map(|c| c.width_m)
        .fold(f64::INFINITY, f64::min);
    assert!(commanded < diameter - 0.035, "{commanded} vs {diameter}");
    let cfg = TrialConfig {
        snapshots: 600,
        ..TrialConfig::default()
    };
    let o = run_trial(Task::Tomato, &scene, &path, &cfg).unwrap();
    // As in the cup's case: `squeeze` inside the tomato.
    assert_fingers_stopped_squeeze_inside(&o, diameter, "tomato");
    assert!(o.success, "{:?} {:?}", o.reason, o.metrics);
}
