//! Franka Emika Panda and FR3 kinematics, inverse kinematics and the
//! FAKP-Net paper's manipulation tasks as joint trajectories.
//!
//! - [`Robot`]: the modified-DH model (table below), flange, the
//!   Franka Hand TCP or a user TCP, [`JointLimits`] (FR3's
//!   position-dependent velocity limits included); forward kinematics of
//!   every link, the geometric Jacobian and manipulability.
//! - [`AnalyticIk`]: He & Liu 2021 with q7 as the free parameter, all
//!   branches, the case-consistent one, a q7 sweep.
//! - [`NumericIk`]: Levenberg-Marquardt with limits and seeded restarts.
//! - [`Trajectory`]: time-optimal synchronised trapezoidal joint motion
//!   through waypoints within velocity and acceleration limits.
//! - [`plan_task`]: the paper's four tasks (tomato into a bowl, cut, scoop,
//!   wrap-grasp a cup) from affordance frames in the robot base frame.
//! - [`Scene`], [`collides`], [`check_path`]: the arm, the Franka Hand and
//!   its fingers as capsules (Franka's own self-collision volumes, see
//!   [`CollisionModel`]) against a point cloud (k-d tree, safety margin),
//!   a table plane and the arm itself, with the grasped object and the
//!   table contact at the grasp allowed explicitly ([`HandState`]).
//! - [`plan_task_in_scene`]: [`plan_task`] made collision-free, with
//!   seeded [`rrt_connect`] detours where a transfer motion collides.
//! - [`perceived`]: frames from a network turned into what each task
//!   needs (round bodies' axes from the side they were seen from, flat
//!   tools levelled from their region origins), on when
//!   [`PlanConfig::perceived`] is set.
//!
//! Every answer is strictly within the joint limits; an unreachable pose is
//! an error, never NaN.
//!
//! # The robot model
//!
//! Modified DH after Craig, `T_{i-1,i} = Rx(alpha) Tx(a) Rz(q) Tz(d)`, from
//! the Franka FCI documentation (`frankaemika/docs`,
//! `source/control_parameters.rst`); the Panda and the FR3 share it
//! ([`DH`], [`FLANGE_D`]):
//!
//! | joint | a (m) | d (m) | alpha (rad) |
//! |---|---|---|---|
//! | 1 | 0 | 0.333 | 0 |
//! | 2 | 0 | 0 | -pi/2 |
//! | 3 | 0 | 0.316 | pi/2 |
//! | 4 | 0.0825 | 0 | pi/2 |
//! | 5 | -0.0825 | 0.384 | -pi/2 |
//! | 6 | 0 | 0 | pi/2 |
//! | 7 | 0.088 | 0 | pi/2 |
//! | flange | 0 | 0.107 | 0 |
//!
//! The Franka Hand TCP is `F_T_EE = Rz(-pi/4) Tz(0.1034)` ([`HAND_TCP_D`];
//! `franka_ros`, `franka_hand.xacro`);
//! each finger opens 0..0.04 m. Checks: `q = 0` puts the flange at
//! (0.088, 0, 0.926) with `R = diag(1, -1, -1)`; [`Q_READY`]
//! `(0, -pi/4, 0, -3pi/4, 0, pi/2, pi/4)` puts the flange at
//! (0.306891, 0, 0.590282) and the TCP at (0.306891, 0, 0.486882).
//!
//! Joint limits ([`JointLimits::panda`], [`JointLimits::fr3`], from the same
//! page), radians:
//!
//! | | q_min | q_max |
//! |---|---|---|
//! | Panda | (-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973) | (2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973) |
//! | FR3 | (-2.9007, -1.8361, -2.9007, -3.0770, -2.8763, 0.4398, -3.0508) | (2.9007, 1.8361, 2.9007, -0.1169, 2.8763, 4.6216, 3.0508) |
//!
//! Panda velocity limits 2.175 rad/s (joints 1-4) and 2.61 rad/s (5-7),
//! accelerations (15, 7.5, 10, 12.5, 15, 20, 20) rad/s^2; the FR3's
//! velocity limits depend on the position ([`PositionVelocityLimit`]).
//!
//! # File formats
//!
//! A pose is a row-major 4x4 matrix
//! `[[r00, r01, r02, x], [r10, r11, r12, y], [r20, r21, r22, z], [0, 0, 0, 1]]`
//! (metres; the rotation's columns are the frame's axes in the parent
//! frame), read by affkp-core's one rigid-transform reader
//! ([`from_row_major`], [`RIGID_TOLERANCE`]); libfranka's `O_T_EE` is the
//! column-major 16-array ([`from_libfranka`]). A joint vector is 7 numbers
//! in radians. Affordance frames are affkp-frames' JSON form (see
//! [`parse_frames`]).
//!
//! # Example
//!
//! ```
//! use affkp_franka::{AnalyticIk, EndFrame, NumericIk, Q_READY, Robot};
//!
//! let robot = Robot::panda();
//! let tcp = robot.fk(&Q_READY, EndFrame::Tcp);
//! assert!((tcp.translation.z - 0.486882).abs() < 1e-6);
//!
//! // Move the TCP 5 cm along x and solve both ways.
//! let mut target = tcp;
//! target.translation.x += 0.05;
//! let a = AnalyticIk::default().solve(&robot, &target, EndFrame::Tcp, &Q_READY)?;
//! let n = NumericIk::default().solve(&robot, &target, EndFrame::Tcp, &Q_READY)?;
//! for q in [a.q, n.q] {
//!     assert!(robot.limits().contains(&q));
//!     let reached = robot.fk(&q, EndFrame::Tcp);
//!     assert!((reached.translation.vector - target.translation.vector).norm() < 1e-6);
//! }
//! # Ok::<(), affkp_franka::FrankaError>(())
//! ```
//!
//! Collision checking against a point cloud:
//!
//! ```
//! use affkp_franka::nalgebra::Point3;
//! use affkp_franka::{HandState, Obstacle, Q_READY, Robot, Scene, SceneConfig, check_path, collides};
//!
//! let robot = Robot::panda();
//! // A post of points 0.3 m in front of the base, and a table at z = 0.
//! let post: Vec<Point3<f64>> = (0..60).map(|k| Point3::new(0.3, 0.0, 0.01 * k as f64)).collect();
//! let scene = Scene::new(&post, SceneConfig::default())?.with_table(0.0)?;
//! let hand = HandState::open(0.08);
//! // Joint 1 turned by -1.5 rad: the arm is well clear of the post.
//! let mut from = Q_READY;
//! from[0] = -1.5;
//! assert_eq!(collides(&robot, &from, &hand, &scene)?, None);
//! // Swinging joint 1 to +1.5 rad sweeps the arm through the post.
//! let mut q = Q_READY;
//! q[0] = 1.5;
//! let hit = check_path(&robot, &from, &q, &hand, &scene, 0.01)?.expect("the post is in the way");
//! assert!(matches!(hit.contact.obstacle, Obstacle::Point { .. }));
//! # Ok::<(), affkp_franka::FrankaError>(())
//! ```

// Joint-indexed math over parallel arrays (q, limits, DH rows) reads best
// with explicit indices.
#![allow(clippy::needless_range_loop)]

pub mod collision;
mod error;
mod ik_analytic;
mod ik_numeric;
mod limits;
pub mod perceived;
mod plan;
pub mod plan_scene;
mod pose;
pub mod report;
mod robot;
pub mod rrt;
pub mod scene;
mod task;
mod task_frame;
mod trajectory;

pub use collision::{
    Body, Capsule, CollisionModel, EXCLUDED_PAIRS, FINGER_JOINT_Z_M, Link, panda_bodies,
    point_segment_distance, segment_distance,
};
pub use error::{FrankaError, Result};
pub use ik_analytic::{AnalyticIk, Branch, IkSolution};
pub use ik_numeric::{FALLBACK_Q7_STEP_RAD, MAX_NUMERIC_ITERATIONS, NumericIk};
pub use limits::{JointLimits, Joints, PositionVelocityLimit};
pub use perceived::{
    ACROSS_FRACTION, BLADE_ON_TABLE_M, BLADE_TOP_M, FINGER_CENTER_Z, FINGER_HALF,
    FINGERTIP_TABLE_CLEARANCE_M, KNIFE_GRASP_SHIFT_M, MIN_HANDLE_SPAN_M, PALM_CENTER_Z, PALM_HALF,
    PALM_RIM_CLEARANCE_M, Perceived, perceived_task_frames, perceived_task_waypoints,
};
pub use plan_scene::{CollisionConfig, plan_task_in_scene, plan_waypoints_in_scene};
pub use pose::{
    RIGID_TOLERANCE, from_libfranka, from_row_major, isometry_from_matrix, pose_distance,
    rotation_log, to_libfranka, to_row_major,
};
pub use robot::{
    DH, EndFrame, FLANGE_D, HAND_TCP_D, Jacobian, Q_READY, Robot, RobotKind, joints_from_slice,
    twist,
};
pub use rrt::{MAX_RRT_ITERATIONS, RrtConfig, rrt_connect};
pub use scene::{
    Contact, HandState, MAX_PATH_CHECKS, MAX_SCENE_POINTS, Obstacle, PathContact, Scene,
    SceneConfig, WRAP_OBJECT_RADIUS_M, check_path, collides, grasped_object_radius_m,
    takes_an_object,
};

pub use plan::{
    Continuity, GRASP_SLIDES_M, MAX_CANDIDATES, MAX_Q7_GRID, Plan, PlanConfig, PlannedWaypoint,
    WRAP_TURNS_RAD, ik_candidates, plan_task, plan_waypoints, solve_near,
};
pub use report::{PlanReport, PlanSummary, SampleReport, WaypointReport};
pub use task::{
    FRANKA_HAND_MAX_WIDTH_M, GRIPPER_OPEN_MARGIN_M, Gripper, HandTurn, MAX_CONTACT_DISTANCE_M,
    MAX_DWELL_S, MAX_TASK_DISTANCE_M, Motion, Task, TaskConfig, TcpWaypoint, task_waypoints,
    task_waypoints_with_hand, tool_and_grasp,
};
pub use task_frame::{TaskFrame, parse_frames};
pub use trajectory::{
    JointWaypoint, MAX_TRAJECTORY_SAMPLES, MIN_SAMPLE_PERIOD_S, Trajectory, TrajectoryConfig,
    TrajectorySample,
};

pub use affkp_core::Affordance;
pub use affkp_frames::AffordanceFrame;
pub use nalgebra;
