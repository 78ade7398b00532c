//! Planning a task in a [`Scene`]: today's plan, checked for collisions,
//! with collision-free detours where a transfer motion collides.
//!
//! The trajectory moves on straight joint lines between the configurations
//! it passes through, so those lines are what is checked, at
//! [`CollisionConfig::path_step_rad`]. The gripper's state on each motion
//! follows the task's commands (they act on arrival): the opening of the
//! last command (or [`CollisionConfig::start_width_m`]); the object counts
//! as held after a grasp and until the next opening; the fingers may touch
//! the table on the motions into and out of the grasp waypoint and on a
//! knife's stroke along the table (the moves into and out of waypoints
//! marked [`TcpWaypoint::at_table`]: the cut task's `cut-start` and
//! `cut-end`). Of the IK candidates for a transfer and the straight
//! moves after it, the first whose waypoint configurations are all free
//! is taken (the Panda reaches most poses in several postures); only when
//! none is free does the first that tracks go on to the checks.
//!
//! Where the straight motion into a transfer waypoint ([`Motion::Joint`])
//! collides, [`rrt_connect`] finds a free path and its inner nodes become
//! the waypoint's vias ([`Plan::vias`]), at which the arm stops like at
//! every waypoint. A Cartesian move ([`Motion::Linear`]: approach, lift,
//! cut) must stay straight, so its collision is an error. In free space
//! the plan is exactly [`plan_task`](crate::plan_task)'s.

use serde::{Deserialize, Serialize};

use crate::error::{FrankaError, Result};
use crate::limits::Joints;
use crate::plan::{Plan, PlanConfig, plan_waypoints_preferring};
use crate::robot::Robot;
use crate::rrt::{RrtConfig, rrt_connect};
use crate::scene::{HandState, Scene, SceneConfig, check_path, collides};
use crate::task::{FRANKA_HAND_MAX_WIDTH_M, Gripper, Motion, Task, TcpWaypoint};
use crate::trajectory::{JointWaypoint, Trajectory};
use affkp_frames::AffordanceFrame;

/// Collision checking and path search of [`plan_task_in_scene`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CollisionConfig {
    /// Margins of the scenes built from this configuration (e.g. by
    /// `affkp plan --scene`); a [`Scene`] keeps the margins it was built with.
    pub scene: SceneConfig,
    /// Largest joint step between checked configurations of a motion (rad).
    pub path_step_rad: f64,
    /// The gripper's opening at the start configuration (m).
    pub start_width_m: f64,
    /// Budget and steps of the path search.
    pub rrt: RrtConfig,
}

impl Default for CollisionConfig {
    fn default() -> Self {
        Self {
            scene: SceneConfig::default(),
            path_step_rad: 0.02,
            start_width_m: FRANKA_HAND_MAX_WIDTH_M,
            rrt: RrtConfig::default(),
        }
    }
}

impl CollisionConfig {
    /// Checks every field.
    ///
    /// # Errors
    /// [`FrankaError::InvalidParameter`] naming the field.
    pub fn validate(&self) -> Result<()> {
        self.scene.validate()?;
        self.rrt.validate()?;
        if !(self.path_step_rad.is_finite() && (1e-4..=0.5).contains(&self.path_step_rad)) {
            return Err(FrankaError::InvalidParameter {
                name: "path_step_rad",
                value: self.path_step_rad,
                reason: "must be in [1e-4, 0.5] rad",
            });
        }
        let w = self.start_width_m;
        if !(w.is_finite() && (0.0..=FRANKA_HAND_MAX_WIDTH_M).contains(&w)) {
            return Err(FrankaError::InvalidParameter {
                name: "start_width_m",
                value: w,
                reason: "the Franka Hand opens 0 to 0.08 m",
            });
        }
        Ok(())
    }
}

/// As [`plan_task`](crate::plan_task), collision-free in `scene` (see the [module docs](crate::plan_scene)).
///
/// # Errors
/// As [`plan_task`](crate::plan_task); [`FrankaError::InCollision`] for a start in collision;
/// [`FrankaError::Waypoint`] naming the waypoint whose configuration or
/// Cartesian move collides ([`FrankaError::InCollision`]) or whose detour
/// was not found within the budget ([`FrankaError::NoPath`]).
pub fn plan_task_in_scene(
    robot: &Robot,
    task: Task,
    frames: &[AffordanceFrame],
    start: &Joints,
    cfg: &PlanConfig,
    scene: &Scene,
) -> Result<Plan> {
    cfg.validate()?;
    crate::plan::plan_alternatives(task, frames, cfg, |w| {
        plan_waypoints_in_scene(robot, task, w, start, cfg, scene)
    })
}

/// As [`plan_waypoints`](crate::plan_waypoints), collision-free in `scene` (see the
/// [module docs](crate::plan_scene)).
///
/// # Errors
/// As [`plan_task_in_scene`].
pub fn plan_waypoints_in_scene(
    robot: &Robot,
    task: Task,
    waypoints: &[TcpWaypoint],
    start: &Joints,
    cfg: &PlanConfig,
    scene: &Scene,
) -> Result<Plan> {
    let c = &cfg.collision;
    let states = hand_states(waypoints, c.start_width_m);
    // Of the IK candidates, prefer postures whose waypoints are free.
    let free = |k: usize, q: &Joints| {
        states
            .get(k)
            .is_some_and(|h| matches!(collides(robot, q, h, scene), Ok(None)))
    };
    let mut plan = plan_waypoints_preferring(robot, task, waypoints, start, cfg, &free)?;
    let wrap = |index: usize, e: FrankaError| FrankaError::Waypoint {
        task: task.name(),
        index,
        name: waypoints[index].name.to_string(),
        source: Box::new(e),
    };
    let motion_limits = robot
        .limits()
        .motion_limits(cfg.continuity.min_velocity_rad_s);
    let hand = HandState::open(c.start_width_m);
    if let Some(contact) = collides(robot, start, &hand, scene)? {
        return Err(FrankaError::InCollision {
            what: "the start configuration".to_string(),
            contact: Box::new(contact),
        });
    }
    let mut vias = Vec::with_capacity(plan.waypoints.len());
    let mut prev = *start;
    for (k, w) in plan.waypoints.iter().enumerate() {
        let moving = states[k];
        if let Some(contact) = collides(robot, &w.q, &moving, scene)? {
            return Err(wrap(
                k,
                FrankaError::InCollision {
                    what: "its configuration".to_string(),
                    contact: Box::new(contact),
                },
            ));
        }
        match check_path(robot, &prev, &w.q, &moving, scene, c.path_step_rad)? {
            None => vias.push(Vec::new()),
            Some(hit) if w.waypoint.motion == Motion::Linear => {
                return Err(wrap(
                    k,
                    FrankaError::InCollision {
                        what: format!("the straight move into it ({:.0} % along)", hit.s * 100.0),
                        contact: Box::new(hit.contact),
                    },
                ));
            }
            Some(_) => {
                let limits = if motion_limits.contains(&prev) {
                    &motion_limits
                } else {
                    robot.limits()
                };
                let path = rrt_connect(
                    robot,
                    &prev,
                    &w.q,
                    &moving,
                    scene,
                    limits,
                    &c.rrt,
                    c.path_step_rad,
                )
                .map_err(|e| wrap(k, e))?;
                vias.push(path[1..path.len() - 1].to_vec());
            }
        }
        prev = w.q;
    }
    if vias.iter().all(Vec::is_empty) {
        return Ok(plan);
    }
    let mut joints = vec![JointWaypoint {
        q: *start,
        dwell_s: 0.0,
    }];
    // Trajectory segment -> task waypoint, for naming a timing failure.
    let mut segment_waypoint = Vec::new();
    for (k, (w, v)) in plan.waypoints.iter().zip(&vias).enumerate() {
        joints.extend(v.iter().map(|&q| JointWaypoint { q, dwell_s: 0.0 }));
        joints.push(JointWaypoint {
            q: w.q,
            dwell_s: w.waypoint.dwell_s,
        });
        segment_waypoint.extend(std::iter::repeat_n(k, v.len() + 1));
    }
    plan.trajectory =
        Trajectory::new(&joints, robot.limits(), &cfg.trajectory).map_err(|e| match e {
            FrankaError::Trajectory { segment, .. } if segment < segment_waypoint.len() => {
                wrap(segment_waypoint[segment], e)
            }
            other => other,
        })?;
    plan.vias = vias;
    Ok(plan)
}

/// The hand's state on the move into each waypoint (module docs): the
/// opening and holding of the last gripper command before it, and whether
/// the fingers may touch the table on that move.
fn hand_states(waypoints: &[TcpWaypoint], start_width_m: f64) -> Vec<HandState> {
    let mut hand = HandState::open(start_width_m);
    // Whether the previous waypoint was a grasp or a stroke at the table.
    let mut after_table = false;
    let mut out = Vec::with_capacity(waypoints.len());
    for w in waypoints {
        let at_table = w.at_table || matches!(w.gripper, Some(Gripper::Grasp { .. }));
        out.push(HandState {
            fingertips_on_table: at_table || after_table,
            ..hand
        });
        after_table = at_table;
        match w.gripper {
            Some(Gripper::Open { width_m }) => hand = HandState::open(width_m),
            Some(Gripper::Grasp { width_m }) => {
                hand = HandState {
                    width_m,
                    holding: true,
                    fingertips_on_table: false,
                };
            }
            None => {}
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn config_defaults_validate_and_bad_values_are_named() {
        CollisionConfig::default().validate().unwrap();
        let bad = CollisionConfig {
            path_step_rad: 0.0,
            ..CollisionConfig::default()
        };
        assert!(matches!(
            bad.validate(),
            Err(FrankaError::InvalidParameter {
                name: "path_step_rad",
                ..
            })
        ));
    }
}
