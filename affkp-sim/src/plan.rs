//! From a task and the objects' affordance frames to the hand trajectory a
//! trial executes: affkp-franka's task waypoints after the adjustments for
//! perceived frames ([`affkp_franka::perceived`]: a round body's axis from
//! the side it was seen from, the tomato's top grasp from its wrap-grasp
//! region, the cut target from the sausage, a knife grasped on its handle's
//! axis toward the blade, a flat tool's frames levelled from its two region
//! origins, the wrap grasp moved onto the cup's axis and up toward its rim,
//! the spoon pitched over the bowl), timed by
//! [`HandTrajectory::from_waypoints`]. The trial's table top is the base
//! frame's z = 0 plane.

use affkp_core::Affordance;
use affkp_frames::AffordanceFrame;
use affkp_franka::{
    FRANKA_HAND_MAX_WIDTH_M, HandTurn, Perceived, Q_READY, Robot, Task, TaskConfig,
    perceived_task_waypoints,
};
use nalgebra::{Isometry3, Point3};
use serde::{Deserialize, Serialize};

use crate::error::{Result, SimError};
use crate::trajectory::{HandTrajectory, MotionConfig};

pub use affkp_franka::{
    ACROSS_FRACTION, FINGERTIP_TABLE_CLEARANCE_M, KNIFE_GRASP_SHIFT_M, MIN_HANDLE_SPAN_M,
    PALM_RIM_CLEARANCE_M,
};

/// The angle at which a knife's stroke crosses the sausage in a trial
/// (affkp-franka's [`TaskConfig::cut_crossing_rad`], whose default is 30
/// degrees): 20 degrees.
///
/// The blade's long side is across the stroke, the handle at one end of it,
/// a half blade `L` (5 to 10 cm in affkp-data's catalog) from the contact
/// point. A sausage crossing the stroke at `a` reaches `h sin(a) + r_s`
/// across it (half length `h` up to 5.5 cm, radius `r_s` up to 1.6 cm),
/// and the handle (radius `r_h` up to 1.2 cm) sweeps from `L - r_h` on:
/// they stay apart when `h sin(a) < L - r_h - r_s`, `sin(a) < 0.4` for the
/// shortest blade. At 30 degrees the handle's root pushed the longest
/// sausages aside in the stroke (2 to 4 of 30 trials); at 20 degrees none.
pub const CUT_CROSSING_RAD: f64 = 20.0 * std::f64::consts::PI / 180.0;

/// How a task's frames become a hand trajectory.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlanConfig {
    /// affkp-franka's task distances and times (`cut_target`, left at
    /// `None`, is set from the sausage's frame).
    pub task: TaskConfig,
    /// Timing of the moves and the grasp squeeze.
    pub motion: MotionConfig,
    /// Pitch of the spoon over and in the bowl, handle up, radians.
    pub scoop_tilt_rad: f64,
    /// The TCP's start pose (default: the Panda's ready pose).
    pub start: Isometry3<f64>,
}

impl Default for PlanConfig {
    fn default() -> Self {
        let task = TaskConfig {
            release_height_m: 0.06,
            scoop_depth_m: 0.012,
            scoop_sweep_m: 0.03,
            // The blade runs 12 cm past the sausage's centre: at the
            // 20-degree crossing a stroke 8 cm past left the edge inside
            // the sausage in 26 of 300 perceived cuts (the shipped model,
            // seeds 0-9), 12 cm in 10; 14 cm left the arm's reach in 5 of
            // 300 ground-truth trials.
            cut_depth_m: 0.12,
            cut_crossing_rad: CUT_CROSSING_RAD,
            ..TaskConfig::default()
        };
        PlanConfig {
            task,
            motion: MotionConfig::default(),
            scoop_tilt_rad: 35f64.to_radians(),
            start: Robot::panda().fk_tcp(&Q_READY),
        }
    }
}

impl PlanConfig {
    /// Checks every field: the task distances (affkp-franka's
    /// `TaskConfig::validate`), the motion's ([`MotionConfig::validate`]),
    /// the scoop tilt in [0, 1.2] rad and a finite start pose.
    ///
    /// ```
    /// use affkp_sim::PlanConfig;
    /// assert!(PlanConfig::default().validate().is_ok());
    /// let mut steep = PlanConfig::default();
    /// steep.scoop_tilt_rad = 2.0;
    /// assert!(steep.validate().is_err());
    /// ```
    ///
    /// # Errors
    /// [`SimError::Task`] or [`SimError::InvalidParameter`] naming the field.
    pub fn validate(&self) -> Result<()> {
        self.task.validate()?;
        self.motion.validate()?;
        let t = self.start.translation.vector;
        let r = self.start.rotation.coords;
        crate::error::check_fields(&[
            ("scoop_tilt_rad", self.scoop_tilt_rad, 0.0, 1.2),
            ("start.x", t.x, -10.0, 10.0),
            ("start.y", t.y, -10.0, 10.0),
            ("start.z", t.z, -10.0, 10.0),
            ("start.rotation", r.norm(), 0.999, 1.001),
        ])
    }
}

/// The hand trajectory of `task` from the objects' affordance frames in
/// the base frame (ground truth from [`ground_truth_frames`](crate::ground_truth_frames)
/// or a perception pipeline's, moved into the base frame) seen from a
/// camera at `eye` (base frame): [`hand_waypoints`], then
/// [`HandTrajectory::from_waypoints`] from `cfg.start`, open.
///
/// # Errors
/// [`SimError::Scene`] for a cut without the sausage's wrap-grasp frame
/// (and no `cut_target`); [`SimError::Task`] from affkp-franka (a missing
/// or unusable frame, an eye that is not finite);
/// [`SimError::InvalidParameter`] for a bad config.
pub fn hand_trajectory(
    task: Task,
    frames: &[AffordanceFrame],
    eye: &Point3<f64>,
    cfg: &PlanConfig,
) -> Result<HandTrajectory> {
    let waypoints = hand_waypoints(task, frames, eye, cfg)?;
    HandTrajectory::from_waypoints(&cfg.start, FRANKA_HAND_MAX_WIDTH_M, &waypoints, &cfg.motion)
}

/// The TCP waypoints that [`hand_trajectory`] times: affkp-franka's
/// [`perceived_task_waypoints`] for a camera at `eye` and the table top at
/// z = 0.
/// A planner (IK, collision checks) takes these to decide whether the
/// robot can execute the trial's motion.
///
/// # Errors
/// As [`hand_trajectory`].
pub fn hand_waypoints(
    task: Task,
    frames: &[AffordanceFrame],
    eye: &Point3<f64>,
    cfg: &PlanConfig,
) -> Result<Vec<affkp_franka::TcpWaypoint>> {
    // (`Perceived::validate` checks the scoop tilt.)
    // A trial's cut is of the sausage: without its frame there is no
    // target (affkp-franka would cut where the knife is after the lift).
    if task == Task::Cut
        && cfg.task.cut_target.is_none()
        && !frames.iter().any(|f| f.affordance == Affordance::WrapGrasp)
    {
        return Err(SimError::Scene {
            task: task.name(),
            reason: format!(
                "no wrap-grasp frame (the sausage) among the {} given",
                frames.len()
            ),
        });
    }
    let p = Perceived {
        eye: *eye,
        table_z_m: Some(0.0),
        scoop_tilt_rad: cfg.scoop_tilt_rad,
    };
    Ok(perceived_task_waypoints(
        task,
        frames,
        &p,
        &cfg.task,
        HandTurn::Natural,
    )?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion, Vector3};

    /// A trial's cut needs the sausage: a knife alone is refused (it plans
    /// once a target is given).
    #[test]
    fn a_cut_without_the_sausage_is_refused() {
        let at = |a: Affordance, x: f64, y: f64| {
            let mut f = AffordanceFrame::new(
                a,
                Isometry3::from_parts(Translation3::new(x, y, 0.012), UnitQuaternion::identity()),
            );
            f.width_m = Some(0.02);
            f
        };
        let mut blade = at(Affordance::Cut, 0.5, 0.12);
        blade.contact = Some(Point3::new(0.5, 0.12, 0.002));
        blade.direction = Some(nalgebra::Unit::new_normalize(Vector3::new(1.0, 0.0, 0.0)));
        let knife = [at(Affordance::Grasp, 0.5, 0.0), blade];
        let eye = Point3::new(1.2, 0.0, 0.6);
        let cfg = PlanConfig::default();
        match hand_waypoints(Task::Cut, &knife, &eye, &cfg) {
            Err(SimError::Scene { reason, .. }) => assert!(reason.contains("sausage"), "{reason}"),
            other => panic!("{other:?}"),
        }
        let given = PlanConfig {
            task: TaskConfig {
                cut_target: Some([0.45, 0.3, 0.02]),
                ..cfg.task
            },
            ..cfg
        };
        assert!(hand_waypoints(Task::Cut, &knife, &eye, &given).is_ok());
        // A scoop tilt outside [0, 1.2] rad is refused, by name.
        for tilt in [-0.1, 1.3, f64::NAN] {
            let bad = PlanConfig {
                scoop_tilt_rad: tilt,
                ..given
            };
            match hand_waypoints(Task::Cut, &knife, &eye, &bad) {
                Err(SimError::Task(affkp_franka::FrankaError::InvalidParameter {
                    name, ..
                })) => {
                    assert_eq!(name, "scoop_tilt_rad")
                }
                other => panic!("{tilt}: {other:?}"),
            }
        }
    }
}
