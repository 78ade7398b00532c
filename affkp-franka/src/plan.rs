//! From TCP waypoints to joint waypoints (IK with continuity) to a timed
//! joint trajectory.

use affkp_core::Affordance;
use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{FrankaError, Result};
use crate::ik_analytic::{AnalyticIk, IkSolution};
use crate::ik_numeric::NumericIk;
use crate::limits::Joints;
use crate::robot::{EndFrame, Robot};
use crate::task::{
    Gripper, HandTurn, Motion, Task, TaskConfig, TcpWaypoint, task_waypoints_with_hand,
};
use crate::trajectory::{JointWaypoint, Trajectory, TrajectoryConfig};
use affkp_frames::AffordanceFrame;

/// Everything a plan needs besides the robot and the frames.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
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
    /// Collision checking and the collision-free path search
    /// ([`crate::plan_task_in_scene`]; unused by [`plan_task`]).
    pub collision: crate::plan_scene::CollisionConfig,
    /// Frames from perception: where the camera was and the table is.
    /// When set, [`plan_task`] and [`crate::plan_task_in_scene`] first
    /// apply the adjustments of [`crate::perceived`] (none by default:
    /// the frames are taken as they are).
    pub perceived: Option<crate::Perceived>,
}

/// How linear moves are tracked so that the arm stays on one IK branch.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Continuity {
    /// Largest TCP translation between tracked intermediate poses (m).
    pub step_m: f64,
    /// Largest TCP rotation between tracked intermediate poses (rad).
    pub step_rad: f64,
    /// Largest change of any joint between tracked poses (rad); more means
    /// a branch switch or a singularity, and the waypoint fails.
    pub max_joint_step_rad: f64,
    /// Least velocity (rad/s) the FR3's position-dependent law must still
    /// allow toward a limit at any waypoint (see [`crate::JointLimits::motion_limits`]).
    pub min_velocity_rad_s: f64,
    /// Number of q7 values on the grid of transfer-waypoint IK candidates.
    pub q7_grid: usize,
    /// Most IK candidates tried per transfer waypoint.
    pub max_candidates: usize,
}

impl Default for Continuity {
    fn default() -> Self {
        Self {
            step_m: 0.01,
            step_rad: 0.05,
            max_joint_step_rad: 0.3,
            min_velocity_rad_s: 0.1,
            q7_grid: 36,
            max_candidates: 300,
        }
    }
}

/// Most q7 values on the transfer-waypoint grid.
pub const MAX_Q7_GRID: usize = 1000;

/// Most IK candidates per transfer waypoint, and most iterations or
/// restarts of the numerical solver.
pub const MAX_CANDIDATES: usize = 10_000;

impl PlanConfig {
    /// Checks every field: task distances, times and the gripper opening
    /// against the robot's physical limits, the trajectory's scales and
    /// period, and every step or count that bounds the planner's work.
    ///
    /// # Errors
    /// [`FrankaError::InvalidParameter`] naming the field and its range.
    pub fn validate(&self) -> Result<()> {
        crate::task::check_config(&self.task)?;
        self.trajectory.validate()?;
        if let Some(p) = &self.perceived {
            p.validate()?;
        }
        let bad = |name: &'static str, value: f64, reason: &'static str| {
            Err(FrankaError::InvalidParameter {
                name,
                value,
                reason,
            })
        };
        let c = &self.continuity;
        if !(c.step_m.is_finite() && (1e-4..=1.0).contains(&c.step_m)) {
            return bad("step_m", c.step_m, "must be in [1e-4, 1] m");
        }
        if !(c.step_rad.is_finite() && (1e-4..=std::f64::consts::PI).contains(&c.step_rad)) {
            return bad("step_rad", c.step_rad, "must be in [1e-4, pi] rad");
        }
        if !(c.max_joint_step_rad.is_finite() && c.max_joint_step_rad > 0.0) {
            return bad(
                "max_joint_step_rad",
                c.max_joint_step_rad,
                "must be finite and > 0",
            );
        }
        if !(c.min_velocity_rad_s.is_finite() && c.min_velocity_rad_s >= 0.0) {
            return bad(
                "min_velocity_rad_s",
                c.min_velocity_rad_s,
                "must be finite and >= 0",
            );
        }
        if !(1..=MAX_Q7_GRID).contains(&c.q7_grid) {
            return bad("q7_grid", c.q7_grid as f64, "must be in 1..=1000");
        }
        if !(1..=MAX_CANDIDATES).contains(&c.max_candidates) {
            return bad(
                "max_candidates",
                c.max_candidates as f64,
                "must be in 1..=10000",
            );
        }
        self.collision.validate()?;
        self.analytic.validate()?;
        self.numeric.validate()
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
    /// Collision-free configurations the arm passes through (at rest)
    /// before each waypoint, one list per waypoint: empty where the
    /// straight joint motion is free (always, without a scene).
    pub vias: Vec<Vec<Joints>>,
    /// Trajectory through `start`, the vias and every waypoint.
    pub trajectory: Trajectory,
}

impl Plan {
    /// The gripper commands with the time they are due (s).
    pub fn gripper_events(&self) -> Vec<(f64, &'static str, Gripper)> {
        let times = self.arrival_times();
        self.waypoints
            .iter()
            .zip(times)
            .filter_map(|(w, t)| w.waypoint.gripper.map(|g| (t, w.waypoint.name, g)))
            .collect()
    }

    /// When the trajectory reaches each task waypoint (s), vias skipped.
    pub fn arrival_times(&self) -> Vec<f64> {
        let times = self.trajectory.waypoint_times();
        let mut k = 0;
        (0..self.waypoints.len())
            .map(|i| {
                k += 1 + self.vias.get(i).map_or(0, Vec::len);
                times.get(k).copied().unwrap_or(f64::NAN)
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

/// Candidate IK solutions for a transfer (joint-motion) waypoint, best
/// first: the numerical solution from `prev`, then the analytic solutions on
/// a grid of q7 values, ranked by [`AnalyticIk::cost`] (distance to `prev`,
/// limit margin). The planner tries them in turn until the linear moves that
/// follow the waypoint can be tracked.
///
/// # Errors
/// [`FrankaError::Unreachable`] when no solver finds any solution.
pub fn ik_candidates(
    robot: &Robot,
    pose: &Isometry3<f64>,
    prev: &Joints,
    cfg: &PlanConfig,
) -> Result<Vec<IkSolution>> {
    let mut out = Vec::new();
    let numeric = cfg.numeric.solve(robot, pose, EndFrame::Tcp, prev);
    let l = robot.limits();
    let grid = cfg.continuity.q7_grid.max(1);
    let mut last_err = None;
    for k in 0..grid {
        let q7 = l.q_min[6] + (k as f64 + 0.5) * (l.q_max[6] - l.q_min[6]) / grid as f64;
        match cfg.analytic.solve_all(robot, pose, EndFrame::Tcp, q7, prev) {
            Ok(s) => out.extend(s),
            Err(e) => last_err = Some(e),
        }
    }
    out.sort_by(|a, b| {
        cfg.analytic
            .cost(l, &a.q, prev)
            .total_cmp(&cfg.analytic.cost(l, &b.q, prev))
    });
    match numeric {
        Ok(n) => out.insert(0, n),
        Err(e) if out.is_empty() => {
            let analytic = last_err.map(|e| e.to_string()).unwrap_or_default();
            return Err(FrankaError::Unreachable {
                reason: format!("numerical: {e}; analytic: {analytic}"),
            });
        }
        Err(_) => {}
    }
    Ok(out)
}

/// Plans TCP waypoints from `start`: IK for every waypoint with continuity,
/// then the timed trajectory. A transfer waypoint ([`Motion::Joint`]) and the
/// linear moves after it form a group; the group's IK candidates
/// ([`ik_candidates`]) are tried in order until every linear move of the
/// group can be tracked on one branch. IK is solved within
/// [`crate::JointLimits::motion_limits`], so that the FR3's
/// position-dependent velocity limits leave every waypoint reachable.
///
/// # Errors
/// [`FrankaError::Waypoint`] naming the waypoint that failed (for the best
/// candidate) and why; [`FrankaError::JointOutOfLimits`] for a bad start.
pub fn plan_waypoints(
    robot: &Robot,
    task: Task,
    waypoints: &[TcpWaypoint],
    start: &Joints,
    cfg: &PlanConfig,
) -> Result<Plan> {
    plan_waypoints_preferring(robot, task, waypoints, start, cfg, &|_, _| true)
}

/// As [`plan_waypoints`], taking the first IK candidate group whose every
/// configuration `accept(waypoint index, q)` accepts (e.g. free of
/// collisions); when none is accepted, the first group that tracks, as
/// [`plan_waypoints`] would.
pub(crate) fn plan_waypoints_preferring(
    robot: &Robot,
    task: Task,
    waypoints: &[TcpWaypoint],
    start: &Joints,
    cfg: &PlanConfig,
    accept: &dyn Fn(usize, &Joints) -> bool,
) -> Result<Plan> {
    cfg.validate()?;
    robot.check_joints(start)?;
    let ik_robot = robot.clone().with_limits(
        robot
            .limits()
            .motion_limits(cfg.continuity.min_velocity_rad_s),
    );
    let wrap = |index: usize, e: FrankaError| FrankaError::Waypoint {
        task: task.name(),
        index,
        name: waypoints[index].name.to_string(),
        source: Box::new(e),
    };
    let mut planned: Vec<PlannedWaypoint> = Vec::with_capacity(waypoints.len());
    let mut q = *start;
    let mut pose = robot.fk(start, EndFrame::Tcp);
    let mut i = 0;
    while i < waypoints.len() {
        let end = i
            + 1
            + waypoints[i + 1..]
                .iter()
                .take_while(|w| w.motion == Motion::Linear)
                .count();
        let heads = match waypoints[i].motion {
            Motion::Joint => {
                ik_candidates(&ik_robot, &waypoints[i].pose, &q, cfg).map_err(|e| wrap(i, e))?
            }
            Motion::Linear => vec![
                track_line(&ik_robot, &pose, &waypoints[i].pose, &q, cfg)
                    .map_err(|e| wrap(i, e))?,
            ],
        };
        let mut first_err: Option<FrankaError> = None;
        let mut group = None;
        let mut fallback = None;
        for head in heads.iter().take(cfg.continuity.max_candidates.max(1)) {
            let mut sols = vec![*head];
            let mut failed = None;
            for k in i + 1..end {
                let prev = sols.last().expect("non-empty").q;
                match track_line(
                    &ik_robot,
                    &waypoints[k - 1].pose,
                    &waypoints[k].pose,
                    &prev,
                    cfg,
                ) {
                    Ok(s) => sols.push(s),
                    Err(e) => {
                        failed = Some(wrap(k, e));
                        break;
                    }
                }
            }
            match failed {
                None if sols.iter().enumerate().all(|(j, s)| accept(i + j, &s.q)) => {
                    group = Some(sols);
                    break;
                }
                None => {
                    fallback.get_or_insert(sols);
                }
                Some(e) => {
                    first_err.get_or_insert(e);
                }
            }
        }
        let Some(sols) = group.or(fallback) else {
            return Err(first_err.expect("at least one candidate was tried"));
        };
        for (k, sol) in (i..end).zip(sols) {
            planned.push(PlannedWaypoint {
                waypoint: waypoints[k].clone(),
                q: sol.q,
                pos_err_m: sol.pos_err_m,
                rot_err_rad: sol.rot_err_rad,
            });
        }
        q = planned.last().expect("non-empty").q;
        pose = waypoints[end - 1].pose;
        i = end;
    }
    let mut joints = vec![JointWaypoint {
        q: *start,
        dwell_s: 0.0,
    }];
    joints.extend(planned.iter().map(|p| JointWaypoint {
        q: p.q,
        dwell_s: p.waypoint.dwell_s,
    }));
    // Segment k ends at waypoint k: report a timing failure there.
    let trajectory =
        Trajectory::new(&joints, robot.limits(), &cfg.trajectory).map_err(|e| match e {
            FrankaError::Trajectory { segment, .. } if segment < planned.len() => wrap(segment, e),
            other => other,
        })?;
    Ok(Plan {
        task,
        start: *start,
        vias: vec![Vec::new(); planned.len()],
        waypoints: planned,
        trajectory,
    })
}

/// Plans one of the paper's tasks from affordance frames in the robot base
/// frame, starting at `start` (e.g. [`crate::Q_READY`]). When the task's
/// rule cannot be planned it tries, in order, the hand's half turn, the
/// wrap grasp from other sides ([`WRAP_TURNS_RAD`]) and a tool's grasp slid
/// along its handle ([`GRASP_SLIDES_M`]).
///
/// # Errors
/// [`FrankaError::TaskInput`] for missing frames, [`FrankaError::Waypoint`]
/// for a waypoint that cannot be reached, as [`plan_waypoints`].
pub fn plan_task(
    robot: &Robot,
    task: Task,
    frames: &[AffordanceFrame],
    start: &Joints,
    cfg: &PlanConfig,
) -> Result<Plan> {
    cfg.validate()?;
    plan_alternatives(task, frames, cfg, |w| {
        plan_waypoints(robot, task, w, start, cfg)
    })
}

/// Turns of a wrap-grasp frame about its body's axis (its x) that the
/// planners try, in order, when neither the natural hand nor its half
/// turn can be planned (radians): a round body can be gripped from any
/// side, and in clutter the side the rule picks may be blocked.
pub const WRAP_TURNS_RAD: [f64; 6] = [
    std::f64::consts::FRAC_PI_6,
    -std::f64::consts::FRAC_PI_6,
    std::f64::consts::FRAC_PI_3,
    -std::f64::consts::FRAC_PI_3,
    std::f64::consts::FRAC_PI_2,
    -std::f64::consts::FRAC_PI_2,
];

/// Slides of a tool's grasp along its handle that the planners try, in
/// order, for the cut and scoop tasks when neither the natural hand nor its
/// half turn can be planned (metres along the line from the tool's part,
/// a knife's blade or a spoon's bowl, to the handle's grasp origin;
/// positive is away from the part). In clutter the fingers at the
/// handle's middle may meet a neighbour (a bowl's rim beside the knife)
/// that a grasp a little further along the handle clears. The shortest
/// handles of affkp-data's catalog (knives from 9 cm, spoons from 10 cm)
/// keep the pads (21 mm wide) on the handle at the longest slide either
/// way from their middle.
pub const GRASP_SLIDES_M: [f64; 4] = [0.015, -0.015, 0.03, -0.03];

/// Plans the task's waypoints with `plan`: as the task's rule gives them,
/// then with the hand turned by a half turn (another arm posture, the same
/// grasp for a parallel gripper), then, for the wrap task, with the
/// wrap-grasp frames turned about the body's axis by each of
/// [`WRAP_TURNS_RAD`], and for the cut and scoop tasks with the tool's
/// grasp slid along its handle by each of [`GRASP_SLIDES_M`] (each with
/// both hand turns). The first plan found wins; when none is, the first
/// attempt's error is returned.
pub(crate) fn plan_alternatives(
    task: Task,
    frames: &[AffordanceFrame],
    cfg: &PlanConfig,
    mut plan: impl FnMut(&[TcpWaypoint]) -> Result<Plan>,
) -> Result<Plan> {
    let waypoints = config_waypoints(task, frames, cfg, HandTurn::Natural)?;
    let first = match plan(&waypoints) {
        Ok(p) => return Ok(p),
        Err(e) => e,
    };
    let flipped = config_waypoints(task, frames, cfg, HandTurn::HalfTurn)?;
    if let Ok(p) = plan(&flipped) {
        return Ok(p);
    }
    let tool = match task {
        Task::Cut => Some(Affordance::Cut),
        Task::Scoop => Some(Affordance::Scoop),
        Task::Tomato | Task::Wrap => None,
    };
    if let Some((index, away)) = tool.and_then(|tool| grasp_slide_axis(task, frames, tool)) {
        for slide in GRASP_SLIDES_M {
            let mut slid = frames.to_vec();
            slid[index].pose.translation.vector += away * slide;
            for hand in [HandTurn::Natural, HandTurn::HalfTurn] {
                let Ok(w) = config_waypoints(task, &slid, cfg, hand) else {
                    continue;
                };
                if let Ok(p) = plan(&w) {
                    return Ok(p);
                }
            }
        }
    }
    if task == Task::Wrap {
        for turn in WRAP_TURNS_RAD {
            let turned: Vec<AffordanceFrame> = frames
                .iter()
                .map(|f| {
                    let mut f = f.clone();
                    if f.affordance == Affordance::WrapGrasp {
                        f.pose.rotation *=
                            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), turn);
                    }
                    f
                })
                .collect();
            let Ok(w) = config_waypoints(task, &turned, cfg, HandTurn::Natural) else {
                continue;
            };
            if let Ok(p) = plan(&w) {
                return Ok(p);
            }
        }
    }
    Err(first)
}

/// The index in `frames` of the grasp frame of the task's tool
/// ([`crate::tool_and_grasp`]) and the unit line from the tool's part to
/// that grasp's origin, along which [`GRASP_SLIDES_M`] slide it; `None`
/// when the two origins coincide (no line to slide along).
fn grasp_slide_axis(
    task: Task,
    frames: &[AffordanceFrame],
    tool: Affordance,
) -> Option<(usize, Vector3<f64>)> {
    let (t, g) = crate::task::tool_and_grasp(task, frames, tool).ok()?;
    let away = (g.origin() - t.origin()).try_normalize(1e-6)?;
    let index = frames.iter().position(|f| std::ptr::eq(f, g))?;
    Some((index, away))
}

/// The task's waypoints from `frames`, through [`crate::perceived`] when
/// `cfg.perceived` is set.
pub(crate) fn config_waypoints(
    task: Task,
    frames: &[AffordanceFrame],
    cfg: &PlanConfig,
    hand: HandTurn,
) -> Result<Vec<TcpWaypoint>> {
    match &cfg.perceived {
        Some(p) => crate::perceived::perceived_task_waypoints(task, frames, p, &cfg.task, hand),
        None => task_waypoints_with_hand(task, frames, &cfg.task, hand),
    }
}
