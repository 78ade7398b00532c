//! A [`Plan`] as the JSON document `affkp plan` prints, derived once
//! ([`PlanReport`]) so that the CLI, the examples and a user's own tools
//! write and read the same shape:
//!
//! ```json
//! {"task": "wrap", "robot": "panda", "start": [q1, .., q7],
//!  "waypoints": [{"name": "pre-grasp", "time": 1.2, "tcp": [[..4],[..4],[..4],[0,0,0,1]],
//!                 "q": [..7], "gripper": {"action": "open", "width_m": 0.08} | null,
//!                 "dwell_s": 0.5}, ..],
//!  "trajectory": [{"time": 0.0, "q": [..7], "dq": [..7]}, ..],
//!  "summary": {"waypoints": 3, "samples": 412, "duration_s": 4.1,
//!              "max_velocity_fraction": 0.93, "max_acceleration_fraction": 1.0,
//!              "max_pos_err_m": 1e-12, "max_rot_err_rad": 1e-12}}
//! ```
//!
//! Times in seconds from the start, joints in radians (rad/s for `dq`),
//! `tcp` the waypoint's TCP pose in the base frame as a row-major 4x4
//! matrix; `trajectory` is sampled at the trajectory's sample period. The
//! velocity fraction is against the position-dependent velocity bounds
//! ([`crate::JointLimits::velocity_bounds`]), the acceleration fraction
//! against `ddq_max`.

use serde::{Deserialize, Serialize};

use crate::limits::Joints;
use crate::plan::Plan;
use crate::robot::{Robot, RobotKind};
use crate::task::{Gripper, Task};

/// The JSON document of a plan (see the [module docs](self)).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanReport {
    /// The task.
    pub task: Task,
    /// The robot model.
    pub robot: RobotKind,
    /// The start configuration (rad).
    pub start: Joints,
    /// The waypoints in order.
    pub waypoints: Vec<WaypointReport>,
    /// The sampled trajectory.
    pub trajectory: Vec<SampleReport>,
    /// Totals and worst cases.
    pub summary: PlanSummary,
}

/// One planned waypoint of a [`PlanReport`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WaypointReport {
    /// The waypoint's name (`pre-grasp`, `grasp`, `lift`, ...).
    pub name: String,
    /// When the trajectory reaches it (s).
    pub time: f64,
    /// The TCP pose, base frame, row-major 4x4.
    pub tcp: [[f64; 4]; 4],
    /// Its joints (rad).
    pub q: Joints,
    /// The gripper command on arrival.
    pub gripper: Option<Gripper>,
    /// The dwell on arrival (s).
    pub dwell_s: f64,
    /// Collision-free configurations passed through (at rest) on the way
    /// here (rad); absent from the JSON when the straight joint motion is
    /// free.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub via: Vec<Joints>,
}

/// One trajectory sample of a [`PlanReport`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SampleReport {
    /// Time (s).
    pub time: f64,
    /// Joints (rad).
    pub q: Joints,
    /// Joint velocities (rad/s).
    pub dq: Joints,
}

/// Totals and worst cases of a [`PlanReport`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlanSummary {
    /// Number of waypoints.
    pub waypoints: usize,
    /// Number of trajectory samples.
    pub samples: usize,
    /// Duration of the motion (s).
    pub duration_s: f64,
    /// Largest joint speed as a fraction of its position-dependent bound.
    pub max_velocity_fraction: f64,
    /// Largest joint acceleration as a fraction of `ddq_max`.
    pub max_acceleration_fraction: f64,
    /// Largest FK position error of a waypoint (m).
    pub max_pos_err_m: f64,
    /// Largest FK rotation error of a waypoint (rad).
    pub max_rot_err_rad: f64,
}

impl Plan {
    /// The plan as its JSON document, with the limit fractions measured
    /// against `robot`'s limits (the robot it was planned for).
    pub fn report(&self, robot: &Robot) -> PlanReport {
        let times = self.arrival_times();
        let waypoints = self
            .waypoints
            .iter()
            .enumerate()
            .map(|(i, w)| WaypointReport {
                name: w.waypoint.name.to_string(),
                time: times[i],
                via: self.vias.get(i).cloned().unwrap_or_default(),
                tcp: crate::pose::to_row_major(&w.waypoint.pose),
                q: w.q,
                gripper: w.waypoint.gripper,
                dwell_s: w.waypoint.dwell_s,
            })
            .collect();
        let samples = self.trajectory.samples();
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
        let summary = PlanSummary {
            waypoints: self.waypoints.len(),
            samples: samples.len(),
            duration_s: self.trajectory.duration(),
            max_velocity_fraction: v_ratio,
            max_acceleration_fraction: a_ratio,
            max_pos_err_m: self
                .waypoints
                .iter()
                .map(|w| w.pos_err_m)
                .fold(0.0, f64::max),
            max_rot_err_rad: self
                .waypoints
                .iter()
                .map(|w| w.rot_err_rad)
                .fold(0.0, f64::max),
        };
        PlanReport {
            task: self.task,
            robot: robot.kind(),
            start: self.start,
            waypoints,
            trajectory: samples
                .iter()
                .map(|s| SampleReport {
                    time: s.t,
                    q: s.q,
                    dq: s.dq,
                })
                .collect(),
            summary,
        }
    }
}
