//! Franka Emika Panda and FR3 kinematics, inverse kinematics and the
//! FAKP-Net paper's manipulation tasks as joint trajectories.
//!
//! - [`Robot`]: the modified-DH model (REFERENCE.md section 6), flange, the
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
//!
//! Every answer is strictly within the joint limits; an unreachable pose is
//! an error, never NaN.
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

// Joint-indexed math over parallel arrays (q, limits, DH rows) reads best
// with explicit indices.
#![allow(clippy::needless_range_loop)]

mod error;
mod ik_analytic;
mod ik_numeric;
mod limits;
mod plan;
mod pose;
pub mod report;
mod robot;
mod task;
mod task_frame;
mod trajectory;

pub use error::{FrankaError, Result};
pub use ik_analytic::{AnalyticIk, Branch, IkSolution};
pub use ik_numeric::{MAX_NUMERIC_ITERATIONS, NumericIk};
pub use limits::{JointLimits, Joints, PositionVelocityLimit};
pub use pose::{
    RIGID_TOLERANCE, from_libfranka, from_row_major, isometry_from_matrix, pose_distance,
    rotation_log, to_libfranka, to_row_major,
};
pub use robot::{
    DH, EndFrame, FLANGE_D, HAND_TCP_D, Jacobian, Q_READY, Robot, RobotKind, joints_from_slice,
    twist,
};

pub use plan::{
    Continuity, MAX_CANDIDATES, MAX_Q7_GRID, Plan, PlanConfig, PlannedWaypoint, ik_candidates,
    plan_task, plan_waypoints, solve_near,
};
pub use report::{PlanReport, PlanSummary, SampleReport, WaypointReport};
pub use task::{
    FRANKA_HAND_MAX_WIDTH_M, GRIPPER_OPEN_MARGIN_M, Gripper, HandTurn, MAX_CONTACT_DISTANCE_M,
    MAX_DWELL_S, MAX_TASK_DISTANCE_M, Motion, Task, TaskConfig, TcpWaypoint, task_waypoints,
    task_waypoints_with_hand,
};
pub use task_frame::{TaskFrame, parse_frames};
pub use trajectory::{
    JointWaypoint, MAX_TRAJECTORY_SAMPLES, MIN_SAMPLE_PERIOD_S, Trajectory, TrajectoryConfig,
    TrajectorySample,
};

pub use affkp_core::Affordance;
pub use affkp_frames::AffordanceFrame;
pub use nalgebra;
