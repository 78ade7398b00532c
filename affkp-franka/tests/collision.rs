//! Collision checking against brute force, self-collision, the allowed
//! grasp contacts, the wall detour, free-space plans and errors.

use std::f64::consts::FRAC_PI_4;

use affkp_franka::nalgebra::{Isometry3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use affkp_franka::{
    CollisionModel, EndFrame, FrankaError, HandState, Joints, Link, Motion, Obstacle, Plan,
    PlanConfig, PlannedWaypoint, Q_READY, Robot, RrtConfig, Scene, SceneConfig, Task, TaskConfig,
    TaskFrame, TcpWaypoint, check_path, collides, plan_task, plan_task_in_scene, plan_waypoints,
    plan_waypoints_in_scene, rrt_connect,
};
use proptest::prelude::*;

/// Distance from `p` to the segment `a`-`b`, by dense sampling of the
/// segment (an upper bound, off by at most half the sample spacing).
fn sampled_distance(p: &Point3<f64>, a: &Point3<f64>, b: &Point3<f64>, n: usize) -> f64 {
    (0..=n)
        .map(|k| (a + (b - a) * (k as f64 / n as f64) - p).norm())
        .fold(f64::INFINITY, f64::min)
}

/// The bodies in the base frame, computed from the public FK of every link
/// (`fk_links`, the isometry path) and the bodies' link-frame capsules.
fn world_capsules(
    robot: &Robot,
    q: &Joints,
    width: f64,
) -> Vec<(Link, Point3<f64>, Point3<f64>, f64)> {
    let links = robot.fk_links(q);
    let hand = links[7] * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -FRAC_PI_4);
    CollisionModel::panda()
        .bodies()
        .iter()
        .map(|b| {
            let t: Isometry3<f64> = match b.link {
                Link::Base => Isometry3::identity(),
                Link::Arm(i) => links[usize::from(i) - 1],
                Link::Hand => hand,
                Link::LeftFinger => hand * Translation3::new(0.0, width / 2.0, 0.0584),
                Link::RightFinger => hand * Translation3::new(0.0, -width / 2.0, 0.0584),
            };
            (b.link, t * b.capsule.a, t * b.capsule.b, b.capsule.radius_m)
        })
        .collect()
}

fn random_q(robot: &Robot, u: &[f64; 7]) -> Joints {
    let l = robot.limits();
    std::array::from_fn(|i| l.q_min[i] + (l.q_max[i] - l.q_min[i]) * u[i])
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    /// The k-d tree check finds exactly the scene contacts a brute-force
    /// scan of every point against every capsule finds: the first body in
    /// chain order that reaches into the margin, at its deepest point.
    #[test]
    fn scene_contacts_match_brute_force(
        u in prop::array::uniform7(0.0f64..1.0),
        width in 0.0f64..0.08,
        pts in prop::collection::vec((-0.9f64..0.9, -0.9f64..0.9, -0.1f64..1.2), 0..400),
    ) {
        let robot = Robot::panda();
        let q = random_q(&robot, &u);
        let points: Vec<Point3<f64>> = pts.iter().map(|&(x, y, z)| Point3::new(x, y, z)).collect();
        let cfg = SceneConfig::default();
        let scene = Scene::new(&points, cfg).unwrap();
        let hand = HandState::open(width);
        let got = collides(&robot, &q, &hand, &scene).unwrap();
        let bodies = CollisionModel::panda();
        let mut expected = None;
        for (k, (link, a, b, r)) in world_capsules(&robot, &q, width).into_iter().enumerate() {
            if link == Link::Base {
                continue;
            }
            let deepest = points
                .iter()
                .map(|p| {
                    // Exact point-segment distance by projection.
                    let ab = b - a;
                    let t = ((p - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0);
                    r + cfg.margin_m - (a + ab * t - p).norm()
                })
                .fold(0.0f64, f64::max);
            if deepest > 0.0 {
                expected = Some((bodies.bodies()[k].name, deepest));
                break;
            }
        }
        match (expected, got) {
            (Some((name, depth)), Some(c)) => {
                prop_assert_eq!(c.body, name);
                prop_assert!((c.depth_m - depth).abs() < 1e-9, "{} vs {}", c.depth_m, depth);
                let is_point = matches!(c.obstacle, Obstacle::Point { .. });
                prop_assert!(is_point);
            }
            (None, Some(c)) => {
                // Only a self-collision may remain.
                let is_body = matches!(c.obstacle, Obstacle::Body { .. });
                prop_assert!(is_body, "{c}");
            }
            (Some((name, _)), None) => prop_assert!(false, "missed a contact of {}", name),
            (None, None) => {}
        }
    }

    /// The exact segment distance agrees with dense sampling.
    #[test]
    fn segment_distance_matches_sampling(
        c in prop::array::uniform12(-1.0f64..1.0),
    ) {
        let p = |i: usize| Point3::new(c[i], c[i + 1], c[i + 2]);
        let (p1, q1, p2, q2) = (p(0), p(3), p(6), p(9));
        let exact = affkp_franka::segment_distance(&p1, &q1, &p2, &q2);
        let n = 400;
        let sampled = (0..=n)
            .map(|k| sampled_distance(&(p1 + (q1 - p1) * (k as f64 / n as f64)), &p2, &q2, n))
            .fold(f64::INFINITY, f64::min);
        // Sampling both segments at spacing <= 2 sqrt(3) / 400.
        prop_assert!(exact <= sampled + 1e-12);
        prop_assert!(sampled - exact < 0.01, "{exact} vs {sampled}");
    }
}

#[test]
fn the_ready_pose_is_free_and_a_folded_arm_collides_with_itself() {
    let robot = Robot::panda();
    let scene = Scene::empty();
    let hand = HandState::default();
    assert_eq!(collides(&robot, &Q_READY, &hand, &scene).unwrap(), None);
    // Elbow folded fully, the wrist bent back toward the base column.
    let folded = [0.0, 0.0, 0.0, -3.0, 0.0, 0.2, 0.0];
    let c = collides(&robot, &folded, &hand, &scene)
        .unwrap()
        .expect("folded arm collides");
    let Obstacle::Body { name, link } = c.obstacle else {
        panic!("expected a self-collision, got {c}");
    };
    // Non-adjacent links, and the two capsules really overlap (sampled).
    assert!(c.link.chain_index().abs_diff(link.chain_index()) >= 2);
    let caps = world_capsules(&robot, &folded, 0.08);
    let model = CollisionModel::panda();
    let idx = |n: &str| model.bodies().iter().position(|b| b.name == n).unwrap();
    let (a, b) = (&caps[idx(c.body)], &caps[idx(name)]);
    let gap = (0..=200)
        .map(|k| sampled_distance(&(a.1 + (a.2 - a.1) * (k as f64 / 200.0)), &b.1, &b.2, 200))
        .fold(f64::INFINITY, f64::min);
    assert!(gap < a.3 + b.3, "{c}: gap {gap}");
    assert!(c.depth_m > 0.0);
}

/// A top grasp of a flat object 1.5 cm above a table at z = 0.
fn flat_grasp_frames() -> Vec<TaskFrame> {
    let r = Rotation3::from_basis_unchecked(&[Vector3::x(), Vector3::y(), Vector3::z()]);
    let mut g = TaskFrame::new(
        "grasp".parse().unwrap(),
        Isometry3::from_parts(
            Translation3::new(0.5, 0.1, 0.015),
            UnitQuaternion::from_rotation_matrix(&r),
        ),
    );
    g.width_m = Some(0.03);
    let mut c = TaskFrame::new(
        "contain".parse().unwrap(),
        Isometry3::from_parts(
            Translation3::new(0.45, -0.2, 0.05),
            UnitQuaternion::from_rotation_matrix(&r),
        ),
    );
    c.opening_center = Some(Point3::new(0.45, -0.2, 0.09));
    vec![g, c]
}

/// The planned waypoint of this name.
fn waypoint<'a>(plan: &'a Plan, name: &str) -> &'a PlannedWaypoint {
    plan.waypoints
        .iter()
        .find(|w| w.waypoint.name == name)
        .unwrap_or_else(|| panic!("no {name} waypoint"))
}

/// A 1 cm grid of table points and a small box of object points around
/// the grasp target.
fn table_and_object() -> Vec<Point3<f64>> {
    let mut pts = Vec::new();
    for i in 0..=60 {
        for j in 0..=80 {
            pts.push(Point3::new(
                0.2 + 0.01 * i as f64,
                -0.4 + 0.01 * j as f64,
                0.0,
            ));
        }
    }
    for i in 0..=6 {
        for j in 0..=2 {
            for k in 0..=2 {
                pts.push(Point3::new(
                    0.47 + 0.01 * i as f64,
                    0.09 + 0.01 * j as f64,
                    0.005 + 0.01 * k as f64,
                ));
            }
        }
    }
    pts
}

#[test]
fn fingers_may_touch_the_object_and_the_table_only_where_allowed() {
    let robot = Robot::panda();
    let cfg = PlanConfig::default();
    let frames = flat_grasp_frames();
    let plan = plan_task(&robot, Task::Tomato, &frames, &Q_READY, &cfg).unwrap();
    let grasp = waypoint(&plan, "grasp");
    let table_only = Scene::new(&[], SceneConfig::default())
        .unwrap()
        .with_table(0.0)
        .unwrap();
    // The fingertips reach 9.8 mm beyond the TCP: 5.2 mm above the table,
    // inside the 10 mm margin.
    let closed = HandState {
        width_m: 0.03,
        holding: true,
        fingertips_on_table: false,
    };
    let c = collides(&robot, &grasp.q, &closed, &table_only)
        .unwrap()
        .expect("table contact");
    assert!(c.link.is_finger(), "{c}");
    assert_eq!(c.obstacle, Obstacle::Table { height_m: 0.0 });
    assert!((c.depth_m - (0.01 - (0.015 - 0.0098))).abs() < 1e-3, "{c}");
    let allowed = HandState {
        fingertips_on_table: true,
        ..closed
    };
    assert_eq!(
        collides(&robot, &grasp.q, &allowed, &table_only).unwrap(),
        None
    );

    // The whole scene: without declaring the object the fingers hit it and
    // the plan fails at a named waypoint; declared, the plan is today's.
    let points = table_and_object();
    let undeclared = Scene::new(&points, SceneConfig::default())
        .unwrap()
        .with_table(0.0)
        .unwrap();
    // The table tolerance takes the object's lowest layer (z = 5 mm) too.
    assert_eq!(undeclared.obstacle_points().len(), 7 * 3 * 2);
    let err =
        plan_task_in_scene(&robot, Task::Tomato, &frames, &Q_READY, &cfg, &undeclared).unwrap_err();
    let FrankaError::Waypoint { name, source, .. } = &err else {
        panic!("{err}")
    };
    // The open fingers (0.05 m) pass the 0.02 m wide object; closed to
    // 0.03 m they press into it, which shows on the lift.
    assert_eq!(name, "lift", "{err}");
    let FrankaError::InCollision { contact, .. } = &**source else {
        panic!("{err}")
    };
    assert!(contact.link.is_finger(), "{err}");
    assert!(matches!(contact.obstacle, Obstacle::Point { .. }), "{err}");
    let declared = undeclared
        .with_object(&Point3::new(0.5, 0.1, 0.015), 0.05)
        .unwrap();
    assert_eq!(declared.obstacle_points().len(), 0);
    let in_scene =
        plan_task_in_scene(&robot, Task::Tomato, &frames, &Q_READY, &cfg, &declared).unwrap();
    assert_eq!(in_scene, plan);
}

/// A wall of points in the plane y = 0 (1 cm grid, x 0.15..0.9, z 0..0.35)
/// between two postures on either side of it.
fn wall() -> Vec<Point3<f64>> {
    let mut pts = Vec::new();
    for i in 0..=75 {
        for k in 0..=35 {
            pts.push(Point3::new(0.15 + 0.01 * i as f64, 0.0, 0.01 * k as f64));
        }
    }
    pts
}

const WALL_START: Joints = [-0.9, 0.3, 0.0, -2.0, 0.0, 2.3, 0.785];
const WALL_GOAL: Joints = [0.9, 0.3, 0.0, -2.0, 0.0, 2.3, 0.785];

fn chain_is_free(robot: &Robot, path: &[Joints], scene: &Scene, hand: &HandState) {
    for pair in path.windows(2) {
        let hit = check_path(robot, &pair[0], &pair[1], hand, scene, 0.002).unwrap();
        assert_eq!(hit, None, "{:?} -> {:?}", pair[0], pair[1]);
    }
}

#[test]
fn a_wall_forces_a_deterministic_free_detour() {
    let robot = Robot::panda();
    let scene = Scene::new(&wall(), SceneConfig::default()).unwrap();
    let hand = HandState::default();
    for q in [WALL_START, WALL_GOAL] {
        assert_eq!(collides(&robot, &q, &hand, &scene).unwrap(), None);
    }
    let hit = check_path(&robot, &WALL_START, &WALL_GOAL, &hand, &scene, 0.01).unwrap();
    let hit = hit.expect("the straight motion crosses the wall");
    assert!(matches!(hit.contact.obstacle, Obstacle::Point { .. }));
    assert!(hit.s > 0.0 && hit.s < 1.0);
    let cfg = RrtConfig::default();
    let l = robot.limits();
    let path = rrt_connect(
        &robot,
        &WALL_START,
        &WALL_GOAL,
        &hand,
        &scene,
        l,
        &cfg,
        0.02,
    )
    .unwrap();
    assert!(path.len() >= 3);
    assert_eq!(path[0], WALL_START);
    assert_eq!(*path.last().unwrap(), WALL_GOAL);
    assert!(path.iter().all(|q| l.contains(q)));
    chain_is_free(&robot, &path, &scene, &hand);
    // Same seed, same path; another seed, another (also free) path.
    let again = rrt_connect(
        &robot,
        &WALL_START,
        &WALL_GOAL,
        &hand,
        &scene,
        l,
        &cfg,
        0.02,
    )
    .unwrap();
    assert_eq!(again, path);
    let other = RrtConfig { seed: 7, ..cfg };
    let p7 = rrt_connect(
        &robot,
        &WALL_START,
        &WALL_GOAL,
        &hand,
        &scene,
        l,
        &other,
        0.02,
    )
    .unwrap();
    chain_is_free(&robot, &p7, &scene, &hand);
}

#[test]
fn a_planned_transfer_detours_around_the_wall_and_stays_timed() {
    let robot = Robot::panda();
    let scene = Scene::new(&wall(), SceneConfig::default()).unwrap();
    let cfg = PlanConfig::default();
    let waypoints = [TcpWaypoint {
        name: "across",
        pose: robot.fk(&WALL_GOAL, EndFrame::Tcp),
        motion: Motion::Joint,
        gripper: None,
        dwell_s: 0.0,
        at_table: false,
    }];
    let free = plan_waypoints(&robot, Task::Tomato, &waypoints, &WALL_START, &cfg).unwrap();
    let hand = HandState::default();
    let goal = free.waypoints[0].q;
    assert!(
        check_path(&robot, &WALL_START, &goal, &hand, &scene, 0.01)
            .unwrap()
            .is_some()
    );
    let plan = plan_waypoints_in_scene(&robot, Task::Tomato, &waypoints, &WALL_START, &cfg, &scene)
        .unwrap();
    assert_eq!(plan.waypoints, free.waypoints);
    assert!(!plan.vias[0].is_empty());
    let mut chain = vec![WALL_START];
    chain.extend(&plan.vias[0]);
    chain.push(goal);
    chain_is_free(&robot, &chain, &scene, &hand);
    // The trajectory rests at every via and ends at the waypoint.
    let times = plan.trajectory.waypoint_times();
    assert_eq!(times.len(), chain.len());
    for (t, q) in times.iter().zip(&chain) {
        let s = plan.trajectory.sample(*t);
        assert!(s.q.iter().zip(q).all(|(a, b)| (a - b).abs() < 1e-9));
    }
    assert_eq!(plan.arrival_times(), vec![*times.last().unwrap()]);
    let report = plan.report(&robot);
    assert_eq!(report.waypoints[0].via, plan.vias[0]);

    // Too small a budget: an error naming the waypoint.
    let tight = PlanConfig {
        collision: affkp_franka::CollisionConfig {
            rrt: RrtConfig {
                max_iterations: 1,
                ..RrtConfig::default()
            },
            ..Default::default()
        },
        ..cfg
    };
    let err = plan_waypoints_in_scene(
        &robot,
        Task::Tomato,
        &waypoints,
        &WALL_START,
        &tight,
        &scene,
    )
    .unwrap_err();
    let FrankaError::Waypoint { name, source, .. } = &err else {
        panic!("{err}")
    };
    assert_eq!(name, "across");
    assert!(matches!(**source, FrankaError::NoPath { .. }), "{err}");
    assert!(err.to_string().contains("across"), "{err}");
}

#[test]
fn in_free_space_every_task_plans_exactly_as_today() {
    let robot = Robot::panda();
    let cfg = PlanConfig::default();
    // Points far behind the robot change nothing either.
    let far: Vec<Point3<f64>> = (0..100)
        .map(|i| Point3::new(-2.0, 0.01 * i as f64, 0.5))
        .collect();
    let scenes = [
        Scene::empty(),
        Scene::new(&far, SceneConfig::default()).unwrap(),
    ];
    let frames = flat_grasp_frames();
    let today = plan_task(&robot, Task::Tomato, &frames, &Q_READY, &cfg).unwrap();
    for scene in &scenes {
        let plan =
            plan_task_in_scene(&robot, Task::Tomato, &frames, &Q_READY, &cfg, scene).unwrap();
        assert_eq!(plan, today);
        assert!(plan.vias.iter().all(Vec::is_empty));
        // The JSON has no via field in free space.
        let json = serde_json::to_string(&plan.report(&robot)).unwrap();
        assert!(!json.contains("via"), "{json}");
    }
}

#[test]
fn bad_inputs_are_errors() {
    let robot = Robot::panda();
    let scene = Scene::empty();
    let hand = HandState::default();
    let mut q = Q_READY;
    q[2] = f64::NAN;
    assert!(matches!(
        collides(&robot, &q, &hand, &scene),
        Err(FrankaError::NonFinite { .. })
    ));
    assert!(matches!(
        check_path(&robot, &Q_READY, &q, &hand, &scene, 0.01),
        Err(FrankaError::NonFinite { .. })
    ));
    for step in [0.0, -1.0, f64::NAN, 1e-12] {
        assert!(matches!(
            check_path(&robot, &Q_READY, &WALL_GOAL, &hand, &scene, step),
            Err(FrankaError::InvalidParameter {
                name: "max_step_rad",
                ..
            })
        ));
    }
    let wide = HandState::open(0.2);
    assert!(matches!(
        collides(&robot, &Q_READY, &wide, &scene),
        Err(FrankaError::InvalidParameter {
            name: "width_m",
            ..
        })
    ));
    let bad = [Point3::new(0.0, f64::INFINITY, 0.0)];
    assert!(matches!(
        Scene::new(&bad, SceneConfig::default()),
        Err(FrankaError::NonFinite { .. })
    ));
    let neg = SceneConfig {
        margin_m: -0.1,
        ..SceneConfig::default()
    };
    assert!(matches!(
        Scene::new(&[], neg),
        Err(FrankaError::InvalidParameter {
            name: "margin_m",
            ..
        })
    ));
    assert!(Scene::empty().with_table(f64::NAN).is_err());
    assert!(Scene::empty().with_object(&Point3::origin(), -1.0).is_err());
    // A start inside an obstacle is named as such.
    let blocked = Scene::new(
        // The flange's centre, inside link 7's capsule.
        &[robot
            .fk(&Q_READY, EndFrame::Flange)
            .translation
            .vector
            .into()],
        SceneConfig::default(),
    )
    .unwrap();
    let err = plan_task_in_scene(
        &robot,
        Task::Tomato,
        &flat_grasp_frames(),
        &Q_READY,
        &PlanConfig::default(),
        &blocked,
    )
    .unwrap_err();
    assert!(matches!(err, FrankaError::InCollision { .. }), "{err}");
    assert!(err.to_string().contains("start"), "{err}");
    // RRT ends in collision.
    let l = robot.limits();
    assert!(matches!(
        rrt_connect(
            &robot,
            &Q_READY,
            &WALL_GOAL,
            &hand,
            &blocked,
            l,
            &RrtConfig::default(),
            0.02
        ),
        Err(FrankaError::InCollision { .. })
    ));
}

#[test]
fn a_large_cloud_builds_and_checks() {
    // 200,000 points on a plane well below the arm: built once, checked fast.
    let pts: Vec<Point3<f64>> = (0..200_000)
        .map(|i| {
            Point3::new(
                (i % 500) as f64 * 0.004 - 1.0,
                (i / 500) as f64 * 0.005 - 1.0,
                -0.5,
            )
        })
        .collect();
    let scene = Scene::new(&pts, SceneConfig::default()).unwrap();
    assert_eq!(scene.obstacle_points().len(), 200_000);
    assert_eq!(
        collides(&Robot::panda(), &Q_READY, &HandState::default(), &scene).unwrap(),
        None
    );
}

#[test]
fn a_knife_stroke_along_the_table_may_bring_the_fingers_to_it() {
    let robot = Robot::panda();
    let mut frames = flat_grasp_frames();
    // A knife: handle grasped 1.5 cm above the table, blade 12 cm along x,
    // its edge contact 3 mm above the table, cutting along y.
    let r = Rotation3::from_basis_unchecked(&[Vector3::x(), Vector3::y(), Vector3::z()]);
    let mut cut = TaskFrame::new(
        "cut".parse().unwrap(),
        Isometry3::from_parts(
            Translation3::new(0.62, 0.1, 0.003),
            UnitQuaternion::from_rotation_matrix(&r),
        ),
    );
    cut.contact = Some(Point3::new(0.62, 0.09, 0.003));
    frames[1] = cut;
    let cfg = PlanConfig {
        task: TaskConfig {
            cut_target: Some([0.55, -0.05, 0.005]),
            ..TaskConfig::default()
        },
        ..PlanConfig::default()
    };
    let plan = plan_task(&robot, Task::Cut, &frames, &Q_READY, &cfg).unwrap();
    let table_only = Scene::new(&[], SceneConfig::default())
        .unwrap()
        .with_table(0.0)
        .unwrap();
    // The blade rides 2 mm higher than on the table: at the stroke's end
    // the fingertips are 7 mm above it, within the 10 mm margin...
    let end = waypoint(&plan, "cut-end");
    let held = HandState {
        width_m: 0.03,
        holding: true,
        fingertips_on_table: false,
    };
    let c = collides(&robot, &end.q, &held, &table_only)
        .unwrap()
        .expect("the fingers near the table");
    assert!(c.link.is_finger(), "{c}");
    assert_eq!(c.obstacle, Obstacle::Table { height_m: 0.0 });
    // ... which the planner allows on the stroke: the plan is today's.
    let in_scene =
        plan_task_in_scene(&robot, Task::Cut, &frames, &Q_READY, &cfg, &table_only).unwrap();
    assert_eq!(in_scene, plan);
    // The allowance is the waypoints' `at_table` mark, not their names:
    // the cut task marks exactly its stroke, and without the marks the
    // same waypoints collide with the table.
    let mut wps = affkp_franka::task_waypoints(Task::Cut, &frames, &cfg.task).unwrap();
    let marked: Vec<&str> = wps.iter().filter(|w| w.at_table).map(|w| w.name).collect();
    assert_eq!(marked, ["cut-start", "cut-end"]);
    plan_waypoints_in_scene(&robot, Task::Cut, &wps, &Q_READY, &cfg, &table_only).unwrap();
    for w in &mut wps {
        w.at_table = false;
    }
    let e = plan_waypoints_in_scene(&robot, Task::Cut, &wps, &Q_READY, &cfg, &table_only)
        .unwrap_err()
        .to_string();
    assert!(e.contains("cut-") && e.contains("table"), "{e}");
}

#[test]
fn the_grasped_object_may_touch_the_hand_housing_but_not_the_arm() {
    let robot = Robot::panda();
    let cfg = PlanConfig::default();
    let frames = flat_grasp_frames();
    let plan = plan_task(&robot, Task::Tomato, &frames, &Q_READY, &cfg).unwrap();
    let grasp = waypoint(&plan, "grasp");
    // A point 6 cm above the TCP: inside the hand's housing.
    let tcp = robot.fk_tcp(&grasp.q);
    let inside = tcp * Point3::new(0.0, 0.0, -0.06);
    let open = HandState::open(0.05);
    let as_obstacle = Scene::new(&[inside], SceneConfig::default()).unwrap();
    let c = collides(&robot, &grasp.q, &open, &as_obstacle)
        .unwrap()
        .expect("the housing");
    assert_eq!(c.link, Link::Hand, "{c}");
    let as_object = as_obstacle.with_object(&inside, 0.01).unwrap();
    assert_eq!(collides(&robot, &grasp.q, &open, &as_object).unwrap(), None);
    // An object point at the elbow (joint 4's frame) is still a collision.
    let elbow = Point3::from(robot.fk_links(&grasp.q)[4].translation.vector);
    let at_elbow = Scene::new(&[elbow], SceneConfig::default())
        .unwrap()
        .with_object(&elbow, 0.01)
        .unwrap();
    let c = collides(&robot, &grasp.q, &open, &at_elbow)
        .unwrap()
        .expect("the elbow");
    assert!(!c.link.is_hand(), "{c}");
}

#[test]
fn an_ik_posture_in_collision_gives_way_to_a_free_one() {
    const ELBOW: usize = 3;
    let robot = Robot::panda();
    let cfg = PlanConfig::default();
    let frames = flat_grasp_frames();
    let free = plan_task(&robot, Task::Tomato, &frames, &Q_READY, &cfg).unwrap();
    let pre = &free.waypoints[0];
    assert_eq!(pre.waypoint.name, "pre-grasp");
    // A point at the first posture's elbow, where another posture of the
    // same TCP pose keeps away.
    let elbow = Point3::from(robot.fk_links(&pre.q)[ELBOW].translation.vector);
    let scene = Scene::new(&[elbow], SceneConfig::default()).unwrap();
    let open = HandState::open(0.05);
    assert!(collides(&robot, &pre.q, &open, &scene).unwrap().is_some());
    let plan = plan_task_in_scene(&robot, Task::Tomato, &frames, &Q_READY, &cfg, &scene).unwrap();
    // Same TCP poses, another arm posture, every waypoint free.
    for (a, b) in plan.waypoints.iter().zip(&free.waypoints) {
        let (pa, pb) = (robot.fk_tcp(&a.q), robot.fk_tcp(&b.q));
        assert!((pa.translation.vector - pb.translation.vector).norm() < 1e-3);
    }
    let moved = plan.waypoints[0]
        .q
        .iter()
        .zip(pre.q.iter())
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    assert!(moved > 0.05, "{moved}");
    assert!(
        collides(&robot, &plan.waypoints[0].q, &open, &scene)
            .unwrap()
            .is_none()
    );
}

/// The object around a grasp frame: half its width plus 4 cm, at least
/// 8 cm; around a wrap-grasp frame at least 11 cm; a width that is not
/// finite counts as none.
#[test]
fn the_grasped_object_radius_follows_the_width() {
    use affkp_franka::{Affordance, AffordanceFrame, grasped_object_radius_m};
    let at = |a: Affordance, w: Option<f64>| {
        let mut f = AffordanceFrame::new(a, affkp_franka::nalgebra::Isometry3::identity());
        f.width_m = w;
        grasped_object_radius_m(&f)
    };
    assert_eq!(at(Affordance::Grasp, Some(0.02)), 0.08);
    assert!((at(Affordance::Grasp, Some(0.1)) - 0.09).abs() < 1e-12);
    assert_eq!(at(Affordance::Grasp, None), 0.08);
    assert_eq!(at(Affordance::Grasp, Some(f64::NAN)), 0.08);
    assert_eq!(at(Affordance::WrapGrasp, Some(0.07)), 0.11);
    assert!((at(Affordance::WrapGrasp, Some(0.16)) - 0.12).abs() < 1e-12);
}

/// `with_grasped_frames` declares the object of each grasp and wrap-grasp
/// frame, each with its own radius, and leaves the points near other
/// frames obstacles.
#[test]
fn grasped_frames_take_their_own_points_and_no_others() {
    use affkp_franka::{Affordance, AffordanceFrame, Scene, SceneConfig};
    let at = |a: Affordance, x: f64, w: Option<f64>| {
        let mut f = AffordanceFrame::new(a, Isometry3::translation(x, 0.0, 0.3));
        f.width_m = w;
        f
    };
    // Points 7 cm and 10 cm beside each of three frames.
    let frames = [
        at(Affordance::Grasp, 0.3, Some(0.02)),     // 8 cm
        at(Affordance::WrapGrasp, 0.6, Some(0.07)), // 11 cm
        at(Affordance::Contain, 0.9, Some(0.1)),    // not an object
    ];
    let points: Vec<Point3<f64>> = frames
        .iter()
        .flat_map(|f| [0.07, 0.10].map(|d| f.origin() + Vector3::new(0.0, d, 0.0)))
        .collect();
    let scene = Scene::new(&points, SceneConfig::default())
        .unwrap()
        .with_grasped_frames(&frames)
        .unwrap();
    let object: Vec<(f64, f64)> = scene.object_points().iter().map(|p| (p.x, p.y)).collect();
    assert_eq!(object.len(), 3, "{object:?}");
    for (x, y) in [(0.3, 0.07), (0.6, 0.07), (0.6, 0.10)] {
        assert!(
            object
                .iter()
                .any(|&(a, b)| (a - x).abs() < 1e-9 && (b - y).abs() < 1e-9),
            "({x}, {y}) not in {object:?}"
        );
    }
    assert_eq!(scene.obstacle_points().len(), 3);
}
