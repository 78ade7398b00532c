//! From TCP waypoints to joint waypoints (IK with continuity) to a timed
//! joint trajectory.

use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};

use crate::error::{FrankaError, Result};
use crate::ik_analytic::{AnalyticIk, IkSolution};
use crate::ik_numeric::NumericIk;
use crate::limits::Joints;
use crate::robot::{EndFrame, Robot};
use crate::task::{Gripper, Motion, Task, TaskConfig, TcpWaypoint, task_waypoints};
use crate::task_frame::TaskFrame;
use crate::trajectory::{JointWaypoint, Trajectory, TrajectoryConfig};

/// Everything a plan needs besides the robot and the frames.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct PlanConfig {
    /// Task distances and times.
    pub task: TaskConfig,
    /// Limit scaling and sampling of the trajectory.
    pub trajectory: TrajectoryConfig,
    /// Analytic solver (q7 sweep).
    pub analytic: AnalyticIk,
    /// Numerical solver.
    pub numeric: NumericIk,
    /// Continuity rules of linear moves.
    pub continuity: Continuity,
}

/// How linear moves are tracked so that the arm stays on one IK branch.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Continuity {
    /// Largest TCP translation between tracked intermediate poses (m).
    pub step_m: f64,
    /// Largest TCP rotation between tracked intermediate poses (rad).
    pub step_rad: f64,
    /// Largest change of any joint between tracked poses (rad); more means
    /// a branch switch or a singularity, and the waypoint fails.
    pub max_joint_step_rad: f64,
}

impl Default for Continuity {
    fn default() -> Self {
        Self {
            step_m: 0.01,
            step_rad: 0.05,
            max_joint_step_rad: 0.3,
        }
    }
}

/// A TCP waypoint with its joints.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedWaypoint {
    /// The task waypoint.
    pub waypoint: TcpWaypoint,
    /// The joint solution (strictly within limits).
    pub q: Joints,
    /// Its FK errors (m, rad).
    pub pos_err_m: f64,
    /// Its FK rotation error (rad).
    pub rot_err_rad: f64,
}

/// A planned task: waypoints with joints and the timed trajectory, which
/// starts at the start configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// The task.
    pub task: Task,
    /// The start configuration.
    pub start: Joints,
    /// Waypoints in order.
    pub waypoints: Vec<PlannedWaypoint>,
    /// Trajectory through `start` and every waypoint.
    pub trajectory: Trajectory,
}

impl Plan {
    /// The gripper commands with the time they are due (s).
    pub fn gripper_events(&self) -> Vec<(f64, &'static str, Gripper)> {
        let times = self.trajectory.waypoint_times();
        self.waypoints
            .iter()
            .enumerate()
            .filter_map(|(i, w)| {
                w.waypoint
                    .gripper
                    .map(|g| (times[i + 1], w.waypoint.name, g))
            })
            .collect()
    }
}

fn distance(a: &Joints, b: &Joints) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

fn max_step(a: &Joints, b: &Joints) -> (usize, f64) {
    (0..7)
        .map(|i| (i, (a[i] - b[i]).abs()))
        .fold((0, 0.0), |m, x| if x.1 > m.1 { x } else { m })
}

/// IK near `prev`: the numerical solver from `prev` and the analytic q7
/// sweep from `prev`; the answer nearer `prev` wins.
///
/// # Errors
/// [`FrankaError::Unreachable`] combining both solvers' reasons.
pub fn solve_near(
    robot: &Robot,
    pose: &Isometry3<f64>,
    prev: &Joints,
    cfg: &PlanConfig,
) -> Result<IkSolution> {
    let n = cfg.numeric.solve(robot, pose, EndFrame::Tcp, prev);
    let a = cfg.analytic.solve(robot, pose, EndFrame::Tcp, prev);
    match (n, a) {
        (Ok(n), Ok(a)) => Ok(if distance(&n.q, prev) <= distance(&a.q, prev) {
            n
        } else {
            a
        }),
        (Ok(s), Err(_)) | (Err(_), Ok(s)) => Ok(s),
        (Err(en), Err(ea)) => Err(FrankaError::Unreachable {
            reason: format!("numerical: {en}; analytic: {ea}"),
        }),
    }
}

/// Tracks a Cartesian straight line from `from_pose` (reached at `prev`) to
/// `to`, returning the joints at `to`.
fn track_line(
    robot: &Robot,
    from_pose: &Isometry3<f64>,
    to: &Isometry3<f64>,
    prev: &Joints,
    cfg: &PlanConfig,
) -> Result<IkSolution> {
    let c = &cfg.continuity;
    let dp = (to.translation.vector - from_pose.translation.vector).norm();
    let dr = from_pose.rotation.angle_to(&to.rotation);
    let n = ((dp / c.step_m).max(dr / c.step_rad).ceil() as usize).clamp(1, 10_000);
    let mut q = *prev;
    let mut last = None;
    for k in 1..=n {
        let s = k as f64 / n as f64;
        let pose = from_pose.lerp_slerp(to, s);
        // Tracking: the numerical solver from the previous point stays on
        // the branch; the analytic sweep is the fallback.
        let sol = match cfg.numeric.solve(robot, &pose, EndFrame::Tcp, &q) {
            Ok(s) if max_step(&s.q, &q).1 <= c.max_joint_step_rad => s,
            _ => solve_near(robot, &pose, &q, cfg)?,
        };
        let (j, step) = max_step(&sol.q, &q);
        if step > c.max_joint_step_rad {
            return Err(FrankaError::Unreachable {
                reason: format!(
                    "joint {} would jump by {step:.3} rad at {:.0} % of the straight line (limit {:.3} rad): a branch switch or singularity",
                    j + 1,
                    s * 100.0,
                    c.max_joint_step_rad
                ),
            });
        }
        q = sol.q;
        last = Some(sol);
    }
    Ok(last.expect("n >= 1"))
}

/// Plans TCP waypoints from `start`: IK for every waypoint with continuity,
/// then the timed trajectory.
///
/// # Errors
/// [`FrankaError::Waypoint`] naming the waypoint that failed and why;
/// [`FrankaError::JointOutOfLimits`] for a bad start.
pub fn plan_waypoints(
    robot: &Robot,
    task: Task,
    waypoints: &[TcpWaypoint],
    start: &Joints,
    cfg: &PlanConfig,
) -> Result<Plan> {
    robot.check_joints(start)?;
    let mut planned = Vec::with_capacity(waypoints.len());
    let mut q = *start;
    let mut pose = robot.fk(start, EndFrame::Tcp);
    for (index, w) in waypoints.iter().enumerate() {
        let sol = match w.motion {
            Motion::Joint => solve_near(robot, &w.pose, &q, cfg),
            Motion::Linear => track_line(robot, &pose, &w.pose, &q, cfg),
        }
        .map_err(|e| FrankaError::Waypoint {
            task: task.name(),
            index,
            name: w.name.to_string(),
            source: Box::new(e),
        })?;
        q = sol.q;
        pose = w.pose;
        planned.push(PlannedWaypoint {
            waypoint: w.clone(),
            q,
            pos_err_m: sol.pos_err_m,
            rot_err_rad: sol.rot_err_rad,
        });
    }
    let mut joints = vec![JointWaypoint {
        q: *start,
        dwell_s: 0.0,
    }];
    joints.extend(planned.iter().map(|p| JointWaypoint {
        q: p.q,
        dwell_s: p.waypoint.dwell_s,
    }));
    let trajectory = Trajectory::new(&joints, robot.limits(), &cfg.trajectory)?;
    Ok(Plan {
        task,
        start: *start,
        waypoints: planned,
        trajectory,
    })
}

/// Plans one of the paper's tasks from affordance frames in the robot base
/// frame, starting at `start` (e.g. [`crate::Q_READY`]).
///
/// # Errors
/// [`FrankaError::TaskInput`] for missing frames, [`FrankaError::Waypoint`]
/// for a waypoint that cannot be reached, as [`plan_waypoints`].
pub fn plan_task(
    robot: &Robot,
    task: Task,
    frames: &[TaskFrame],
    start: &Joints,
    cfg: &PlanConfig,
) -> Result<Plan> {
    let waypoints = task_waypoints(task, frames, &cfg.task)?;
    plan_waypoints(robot, task, &waypoints, start, cfg)
}
