//! The paper's four tasks as TCP waypoints (FAKP-Net, "3D Affordance
//! Keypoint Detection for Robotic Manipulation", Sec. VI "Manipulation Task
//! Specifications": put a tomato into a bowl, cut a sausage with a knife,
//! scoop from a bowl, wrap-grasp and lift a cup), from affordance frames in
//! the robot base frame.
//!
//! Conventions: the Franka Hand closes along its TCP y axis and approaches
//! along its TCP z axis; base z points up. What each task reads from the
//! frames (by affordance name; other frames are ignored):
//!
//! | task | frames | extras used |
//! |---|---|---|
//! | `tomato` | `grasp` (the tomato), `contain` (the bowl) | grasp `width_m` (default 0.06), contain `opening_center` (default origin) |
//! | `cut` | `grasp` (knife handle), `cut` (blade) | grasp `width_m`; cut `contact` (required), `direction` (default the frame's y) |
//! | `scoop` | `grasp` (spoon handle), `scoop` (spoon bowl), `contain` (the bowl) | grasp `width_m`; contain `opening_center` |
//! | `wrap` | `wrap-grasp` (the cup) | `width_m` (required) |
//!
//! The wrap grasp comes from the robot's side, tilted down by
//! [`TaskConfig::wrap_tilt_rad`], for a body standing up (its frame's x,
//! the body's axis, within 45 degrees of vertical); a body lying on its
//! side (a mug knocked over, a bottle) is gripped from straight above,
//! closing level across its axis.
//!
//! With several frames of one affordance, `tomato` and `wrap` take the first;
//! `cut` and `scoop` take the tool frame (`cut`, `scoop`) and the `grasp`
//! frame nearest each other, the blade or bowl and the handle of one tool
//! ([`tool_and_grasp`]); the others take the first.

use std::fmt;
use std::str::FromStr;

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use affkp_core::Affordance;
use affkp_frames::AffordanceFrame;

use crate::error::{FrankaError, Result};

/// One of the paper's four tasks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Task {
    /// Put a tomato into a bowl: grasp the tomato, release above the contain origin.
    Tomato,
    /// Cut a sausage with a knife: grasp the handle, move the blade contact
    /// point (kp2) along the cutting direction (the cut frame's y).
    Cut,
    /// Scoop from a bowl: grasp the spoon, align the scoop's y with the
    /// contain's y, enter the bowl, sweep and leave.
    Scoop,
    /// Wrap-grasp a cup: close to the width kp1-kp2, lift and hold.
    Wrap,
}

impl Task {
    /// Lower-case name (`tomato`, `cut`, `scoop`, `wrap`).
    pub const fn name(self) -> &'static str {
        match self {
            Self::Tomato => "tomato",
            Self::Cut => "cut",
            Self::Scoop => "scoop",
            Self::Wrap => "wrap",
        }
    }
}

impl fmt::Display for Task {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Task {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "tomato" => Ok(Self::Tomato),
            "cut" => Ok(Self::Cut),
            "scoop" => Ok(Self::Scoop),
            "wrap" | "wrap-grasp" => Ok(Self::Wrap),
            _ => Err(format!(
                "unknown task {s:?} (expected tomato, cut, scoop or wrap)"
            )),
        }
    }
}

/// Distances and times of the tasks (metres, seconds).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TaskConfig {
    /// Pre-grasp offset: the TCP starts this far back along its approach axis.
    pub approach_m: f64,
    /// Retreat after releasing or cutting.
    pub retreat_m: f64,
    /// Lift after grasping (along base z).
    pub lift_m: f64,
    /// Height of the release point above the contain opening (tomato).
    pub release_height_m: f64,
    /// How far the blade travels past the contact point (cut).
    pub cut_depth_m: f64,
    /// Where the blade contact point starts cutting (the sausage), base
    /// frame; `None` cuts where the knife is after lifting.
    pub cut_target: Option<[f64; 3]>,
    /// The axis of the object to cut (a sausage's), base frame. When set,
    /// the knife is turned after the lift about the vertical through its
    /// contact point so that the level part of the cutting direction
    /// crosses this axis at [`TaskConfig::cut_crossing_rad`] (a stroke
    /// along a sausage never leaves it); of the four such turns, the
    /// smallest that keeps the TCP within 0.62 m of the base's z axis
    /// (else the one nearest it).
    /// `None` keeps the knife's yaw from the table.
    pub cut_across: Option<[f64; 3]>,
    /// The angle between the stroke and `cut_across`, in (0, pi/2] rad.
    /// A knife held flat has its blade perpendicular to the stroke: at a
    /// right angle the blade lies along the sausage and its root and
    /// handle cross the sausage's line a half blade from the contact; at
    /// an angle `a` they cross it `1 / sin(a)` times farther out, clear of
    /// the sausage's ends (45 degrees: 1.41 half blades).
    pub cut_crossing_rad: f64,
    /// Depth of the scoop's origin below the opening centre (scoop).
    pub scoop_depth_m: f64,
    /// Length of the scooping sweep along the contain's y (scoop).
    pub scoop_sweep_m: f64,
    /// How long the lifted cup is held (wrap).
    pub hold_s: f64,
    /// Downward tilt of the wrap-grasp approach from the horizontal (rad).
    pub wrap_tilt_rad: f64,
    /// Time given to the gripper to open or close.
    pub gripper_dwell_s: f64,
    /// Object width assumed when a grasp frame has no `width_m`.
    pub default_width_m: f64,
    /// Largest opening of the gripper (Franka Hand: 0.08 m).
    pub max_gripper_width_m: f64,
}

impl Default for TaskConfig {
    fn default() -> Self {
        Self {
            approach_m: 0.10,
            retreat_m: 0.10,
            lift_m: 0.15,
            release_height_m: 0.10,
            cut_depth_m: 0.03,
            cut_target: None,
            cut_across: None,
            cut_crossing_rad: std::f64::consts::FRAC_PI_6,
            scoop_depth_m: 0.02,
            scoop_sweep_m: 0.06,
            hold_s: 2.0,
            wrap_tilt_rad: std::f64::consts::FRAC_PI_4,
            gripper_dwell_s: 0.5,
            default_width_m: 0.06,
            max_gripper_width_m: 0.08,
        }
    }
}

/// A gripper command executed on arrival at a waypoint.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase", tag = "action")]
pub enum Gripper {
    /// Open to `width_m`.
    Open {
        /// Opening (m).
        width_m: f64,
    },
    /// Grasp an object of `width_m`.
    Grasp {
        /// Object width (m).
        width_m: f64,
    },
}

/// How the TCP reaches a waypoint from the previous one.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Motion {
    /// Any joint-space motion (transfer).
    Joint,
    /// A short Cartesian straight line (approach, lift, cut, scoop): tracked
    /// through intermediate poses so that the arm stays on one IK branch.
    Linear,
}

/// A TCP waypoint of a task.
#[derive(Debug, Clone, PartialEq)]
pub struct TcpWaypoint {
    /// Name (`pre-grasp`, `grasp`, `lift`, ...).
    pub name: &'static str,
    /// TCP pose in the base frame.
    pub pose: Isometry3<f64>,
    /// How to get there.
    pub motion: Motion,
    /// Gripper command on arrival.
    pub gripper: Option<Gripper>,
    /// Dwell time on arrival (s).
    pub dwell_s: f64,
    /// The hand works at the table's surface here (a knife's stroke
    /// through a sausage lying on it): on the moves into and out of this
    /// waypoint the fingers may come within the collision margin of the
    /// table, as they may on the moves into and out of a grasp.
    pub at_table: bool,
}

pub(crate) fn find(
    task: Task,
    frames: &[AffordanceFrame],
    affordance: Affordance,
) -> Result<&AffordanceFrame> {
    frames
        .iter()
        .find(|f| f.affordance == affordance)
        .ok_or_else(|| FrankaError::TaskInput {
            task: task.name(),
            reason: format!(
                "needs a {:?} frame, found [{}]",
                affordance.name(),
                frames
                    .iter()
                    .map(|f| f.affordance.name())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        })
}

/// The `tool` frame (`cut` or `scoop`) and the `grasp` frame of one tool:
/// of all such pairs in `frames`, the two nearest each other (a knife's
/// blade and its handle, a spoon's bowl and its handle). Spurious extra
/// frames, such as a second `scoop` region voted inside the bowl the
/// spoon is to scoop from, lie far from any handle and are passed over.
///
/// # Errors
/// [`FrankaError::TaskInput`] when `frames` has no `tool` or no `grasp`
/// frame.
pub fn tool_and_grasp(
    task: Task,
    frames: &[AffordanceFrame],
    tool: Affordance,
) -> Result<(&AffordanceFrame, &AffordanceFrame)> {
    let first = (
        find(task, frames, tool)?,
        find(task, frames, Affordance::Grasp)?,
    );
    let of = |a: Affordance| frames.iter().filter(move |f| f.affordance == a);
    let d = |(t, g): &(&AffordanceFrame, &AffordanceFrame)| {
        (t.pose.translation.vector - g.pose.translation.vector).norm()
    };
    Ok(of(tool)
        .flat_map(|t| of(Affordance::Grasp).map(move |g| (t, g)))
        .filter(|p| d(p).is_finite())
        .min_by(|a, b| d(a).total_cmp(&d(b)))
        .unwrap_or(first))
}

/// The level (base x-y) part of `v` as a unit vector, when that part is
/// at least `min_norm` long (and finite).
pub(crate) fn level_unit(v: &Vector3<f64>, min_norm: f64) -> Option<Vector3<f64>> {
    let h = Vector3::new(v.x, v.y, 0.0);
    let n = h.norm();
    (n.is_finite() && n > 0.0 && n >= min_norm).then(|| h / n)
}

/// Horizontal direction from the base to `p` (x when `p` is above the base).
fn radial(p: &Vector3<f64>) -> Vector3<f64> {
    level_unit(p, 1e-6).unwrap_or(Vector3::x())
}

/// A Franka Hand TCP pose by affkp-frames' rule ([`affkp_frames::hand_pose`]:
/// z along `approach`, closing along y, the half turn whose x is nearer
/// `prefer_x`), with its error as this task's.
fn hand_pose(
    task: Task,
    origin: &Vector3<f64>,
    closing: &Vector3<f64>,
    approach: &Vector3<f64>,
    prefer_x: &Vector3<f64>,
) -> Result<Isometry3<f64>> {
    affkp_frames::hand_pose(&Point3::from(*origin), closing, approach, Some(prefer_x)).map_err(
        |_| FrankaError::TaskInput {
            task: task.name(),
            reason: "closing axis is parallel to the approach axis".to_string(),
        },
    )
}

/// Top-down grasp of a `grasp` frame: approach straight down, close along
/// the frame's y made level. A handle's y (kp3 -> kp4, across the handle
/// as seen by the camera) leans toward the camera by the view's elevation;
/// pads closing along that lean meet a round handle off its equator and
/// wedge it up as they squeeze. A y within 30 degrees of vertical (no
/// level closing to speak of) keeps the frame's own axes: approach along
/// its z turned to point down.
fn top_grasp(task: Task, f: &AffordanceFrame) -> Result<Isometry3<f64>> {
    let [_, y, z] = f.axes();
    let o = f.pose.translation.vector;
    if let Some(level) = level_unit(&y, 30f64.to_radians().sin()) {
        return hand_pose(task, &o, &level, &-UP, &radial(&o));
    }
    let approach = if z.z <= 0.0 { z } else { -z };
    hand_pose(task, &o, &y, &approach, &radial(&o))
}

fn width(task: Task, f: &AffordanceFrame, cfg: &TaskConfig, required: bool) -> Result<f64> {
    let w = match f.width_m {
        Some(w) => w,
        None if required => {
            return Err(FrankaError::TaskInput {
                task: task.name(),
                reason: format!("the {:?} frame has no width_m", f.affordance.name()),
            });
        }
        None => cfg.default_width_m,
    };
    if !(w.is_finite() && w >= 0.0) {
        return Err(FrankaError::TaskInput {
            task: task.name(),
            reason: format!(
                "the {:?} frame's width_m {w} is not a width (finite, >= 0)",
                f.affordance.name()
            ),
        });
    }
    if w > cfg.max_gripper_width_m {
        return Err(FrankaError::TaskInput {
            task: task.name(),
            reason: format!(
                "object width {w:.4} m exceeds the gripper's {:.4} m",
                cfg.max_gripper_width_m
            ),
        });
    }
    Ok(w)
}

fn shifted(p: &Isometry3<f64>, d: Vector3<f64>) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::from(p.translation.vector + d), p.rotation)
}

fn wp(
    name: &'static str,
    pose: Isometry3<f64>,
    motion: Motion,
    gripper: Option<Gripper>,
    dwell_s: f64,
) -> TcpWaypoint {
    TcpWaypoint {
        name,
        pose,
        motion,
        gripper,
        dwell_s,
        at_table: false,
    }
}

/// A waypoint of a knife's stroke at the table ([`TcpWaypoint::at_table`]).
fn stroke(name: &'static str, pose: Isometry3<f64>, motion: Motion) -> TcpWaypoint {
    TcpWaypoint {
        at_table: true,
        ..wp(name, pose, motion, None, 0.0)
    }
}

/// The Franka Hand's largest opening (m).
pub const FRANKA_HAND_MAX_WIDTH_M: f64 = 0.08;

/// How much wider than the object the gripper opens before a grasp (m),
/// capped at [`TaskConfig::max_gripper_width_m`].
pub const GRIPPER_OPEN_MARGIN_M: f64 = 0.02;

/// The opening before grasping an object of width `w`.
fn pre_grasp_opening(w: f64, cfg: &TaskConfig) -> f64 {
    (w + GRIPPER_OPEN_MARGIN_M).min(cfg.max_gripper_width_m)
}

/// Longest distance any task offset may span (m): the Panda reaches 0.855 m.
pub const MAX_TASK_DISTANCE_M: f64 = 1.0;

/// Longest dwell or hold a task may ask for (s).
pub const MAX_DWELL_S: f64 = 60.0;

impl TaskConfig {
    /// Checks every field against the robot's physical limits (the Franka
    /// Hand's 0.08 m opening, the arm's reach); the task functions do it
    /// themselves, this is for a config read from a file.
    ///
    /// ```
    /// use affkp_franka::TaskConfig;
    /// assert!(TaskConfig::default().validate().is_ok());
    /// let broken = TaskConfig { cut_depth_m: f64::NAN, ..TaskConfig::default() };
    /// assert!(broken.validate().is_err());
    /// ```
    ///
    /// # Errors
    /// [`FrankaError::InvalidParameter`] naming the field.
    pub fn validate(&self) -> Result<()> {
        check_config(self)
    }
}

/// Farthest a cut frame's contact point may lie from the frame's origin
/// (m): a blade longer than this is not a kitchen knife.
pub const MAX_CONTACT_DISTANCE_M: f64 = 0.3;

fn out_of_range(name: &'static str, value: f64, reason: &'static str) -> FrankaError {
    FrankaError::InvalidParameter {
        name,
        value,
        reason,
    }
}

/// Checks every field of a [`TaskConfig`] against the robot's physical
/// limits (the Franka Hand's 0.08 m opening, the arm's reach).
pub(crate) fn check_config(cfg: &TaskConfig) -> Result<()> {
    for (name, v) in [
        ("approach_m", cfg.approach_m),
        ("retreat_m", cfg.retreat_m),
        ("lift_m", cfg.lift_m),
        ("release_height_m", cfg.release_height_m),
        ("cut_depth_m", cfg.cut_depth_m),
        ("scoop_depth_m", cfg.scoop_depth_m),
        ("scoop_sweep_m", cfg.scoop_sweep_m),
    ] {
        if !(v.is_finite() && (0.0..=MAX_TASK_DISTANCE_M).contains(&v)) {
            return Err(out_of_range(name, v, "must be in [0, 1] m"));
        }
    }
    for (name, v) in [
        ("hold_s", cfg.hold_s),
        ("gripper_dwell_s", cfg.gripper_dwell_s),
    ] {
        if !(v.is_finite() && (0.0..=MAX_DWELL_S).contains(&v)) {
            return Err(out_of_range(name, v, "must be in [0, 60] s"));
        }
    }
    if !(cfg.wrap_tilt_rad.is_finite()
        && (0.0..=std::f64::consts::FRAC_PI_2).contains(&cfg.wrap_tilt_rad))
    {
        return Err(out_of_range(
            "wrap_tilt_rad",
            cfg.wrap_tilt_rad,
            "must be in [0, pi/2] rad",
        ));
    }
    let w = cfg.max_gripper_width_m;
    if !(w.is_finite() && w > 0.0 && w <= FRANKA_HAND_MAX_WIDTH_M) {
        return Err(out_of_range(
            "max_gripper_width_m",
            w,
            "must be in (0, 0.08] m (the Franka Hand opens 0.08 m)",
        ));
    }
    let d = cfg.default_width_m;
    if !(d.is_finite() && d >= 0.0 && d <= w) {
        return Err(out_of_range(
            "default_width_m",
            d,
            "must be in [0, max_gripper_width_m]",
        ));
    }
    if let Some(t) = cfg.cut_target {
        for v in t {
            if !(v.is_finite() && v.abs() <= 10.0) {
                return Err(out_of_range(
                    "cut_target",
                    v,
                    "coordinates must be finite and within 10 m of the base",
                ));
            }
        }
    }
    let c = cfg.cut_crossing_rad;
    if !(c.is_finite() && c > 0.0 && c <= std::f64::consts::FRAC_PI_2) {
        return Err(out_of_range(
            "cut_crossing_rad",
            c,
            "must be in (0, pi/2] rad",
        ));
    }
    if let Some(a) = cfg.cut_across {
        let n = Vector3::from(a).norm();
        if !(n.is_finite() && n > 1e-9) {
            return Err(out_of_range(
                "cut_across",
                n,
                "must be a finite, non-zero direction",
            ));
        }
    }
    Ok(())
}

/// Pre-grasp, grasp (close) and lift of a top-down grasp.
fn pick(grasp: &Isometry3<f64>, w: f64, cfg: &TaskConfig) -> Vec<TcpWaypoint> {
    let z = grasp.rotation * Vector3::z();
    let open = pre_grasp_opening(w, cfg);
    vec![
        wp(
            "pre-grasp",
            shifted(grasp, -z * cfg.approach_m),
            Motion::Joint,
            Some(Gripper::Open { width_m: open }),
            cfg.gripper_dwell_s,
        ),
        wp(
            "grasp",
            *grasp,
            Motion::Linear,
            Some(Gripper::Grasp { width_m: w }),
            cfg.gripper_dwell_s,
        ),
        wp(
            "lift",
            shifted(grasp, Vector3::z() * cfg.lift_m),
            Motion::Linear,
            None,
            0.0,
        ),
    ]
}

/// Which of the hand's two orientations a task's grasps use: the Franka
/// Hand is symmetric under a half turn about its TCP z axis, so both grasp
/// the same way; the arm's posture differs, which can bring a grasp into
/// the joint limits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum HandTurn {
    /// The orientation the task's rule picks (x toward the base's radial
    /// direction for top grasps, x up for the wrap grasp).
    #[default]
    Natural,
    /// The natural orientation turned by a half turn about the TCP z axis.
    HalfTurn,
}

impl HandTurn {
    fn apply(self, g: Isometry3<f64>) -> Isometry3<f64> {
        match self {
            HandTurn::Natural => g,
            HandTurn::HalfTurn => {
                g * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI)
            }
        }
    }
}

/// The TCP waypoints of `task` from frames in the robot base frame.
///
/// # Errors
/// [`FrankaError::TaskInput`] naming the missing frame or extra (or an object
/// wider than the gripper); [`FrankaError::InvalidParameter`] for a bad config.
pub fn task_waypoints(
    task: Task,
    frames: &[AffordanceFrame],
    cfg: &TaskConfig,
) -> Result<Vec<TcpWaypoint>> {
    task_waypoints_with_hand(task, frames, cfg, HandTurn::Natural)
}

/// As [`task_waypoints`], with the hand in the given orientation.
///
/// # Errors
/// As [`task_waypoints`].
pub fn task_waypoints_with_hand(
    task: Task,
    frames: &[AffordanceFrame],
    cfg: &TaskConfig,
    hand: HandTurn,
) -> Result<Vec<TcpWaypoint>> {
    check_config(cfg)?;
    match task {
        Task::Tomato => tomato(frames, cfg, hand),
        Task::Cut => cut(frames, cfg, hand),
        Task::Scoop => scoop(frames, cfg, hand),
        Task::Wrap => wrap(frames, cfg, hand),
    }
}

const UP: Vector3<f64> = Vector3::new(0.0, 0.0, 1.0);

/// Tomato into a bowl: pick the `grasp` frame from above, release above the
/// contain opening, retreat upward.
fn tomato(
    frames: &[AffordanceFrame],
    cfg: &TaskConfig,
    hand: HandTurn,
) -> Result<Vec<TcpWaypoint>> {
    let task = Task::Tomato;
    let g = find(task, frames, Affordance::Grasp)?;
    let c = find(task, frames, Affordance::Contain)?;
    let grasp = hand.apply(top_grasp(task, g)?);
    let w = width(task, g, cfg, false)?;
    let mut out = pick(&grasp, w, cfg);
    let center = c.opening_center.unwrap_or_else(|| c.origin());
    let release = Isometry3::from_parts(
        Translation3::from(center.coords + UP * cfg.release_height_m),
        grasp.rotation,
    );
    out.push(wp(
        "release",
        release,
        Motion::Joint,
        Some(Gripper::Open {
            width_m: cfg.max_gripper_width_m,
        }),
        cfg.gripper_dwell_s,
    ));
    out.push(wp(
        "retreat",
        shifted(&release, UP * cfg.retreat_m),
        Motion::Linear,
        None,
        0.0,
    ));
    Ok(out)
}

/// Cut: pick the knife by the `grasp` frame nearest its blade, move the blade's
/// contact point along the cutting direction.
fn cut(frames: &[AffordanceFrame], cfg: &TaskConfig, hand: HandTurn) -> Result<Vec<TcpWaypoint>> {
    let task = Task::Cut;
    let (c, g) = tool_and_grasp(task, frames, Affordance::Cut)?;
    let contact = c.contact.ok_or_else(|| FrankaError::TaskInput {
        task: task.name(),
        reason: "the cut frame has no contact point".to_string(),
    })?;
    let reach = (contact - c.origin()).norm();
    if reach.is_nan() || reach > MAX_CONTACT_DISTANCE_M {
        return Err(FrankaError::TaskInput {
            task: task.name(),
            reason: format!(
                "the cut frame's contact point is {reach:.3} m from its origin (at most {MAX_CONTACT_DISTANCE_M} m: a knife's blade)"
            ),
        });
    }
    let d = c.direction.map_or_else(|| c.axes()[1], |d| d.into_inner());
    let grasp = hand.apply(top_grasp(task, g)?);
    let w = width(task, g, cfg, false)?;
    let mut out = pick(&grasp, w, cfg);
    // The knife is rigid in the hand: after the lift the contact
    // point has moved by the lift too.
    let lifted = shifted(&grasp, UP * cfg.lift_m);
    let contact_lifted: Point3<f64> = contact + UP * cfg.lift_m;
    let (lifted, d) = match cfg.cut_across {
        Some(axis) => turn_across(
            &lifted,
            &contact_lifted,
            &d,
            &Vector3::from(axis),
            cfg.cut_crossing_rad,
        ),
        None => (lifted, d),
    };
    let (start, length) = match cfg.cut_target {
        Some(t) => {
            let t = Vector3::from(t);
            (
                shifted(&lifted, t - d * cfg.approach_m - contact_lifted.coords),
                cfg.approach_m + cfg.cut_depth_m,
            )
        }
        None => (lifted, cfg.cut_depth_m),
    };
    out.push(stroke("cut-start", start, Motion::Joint));
    out.push(stroke(
        "cut-end",
        shifted(&start, d * length),
        Motion::Linear,
    ));
    out.push(wp(
        "retreat",
        shifted(&start, UP * cfg.retreat_m),
        Motion::Linear,
        None,
        0.0,
    ));
    Ok(out)
}

/// The knife in the hand at `hand`, turned about the vertical through
/// `contact` so that the level part of its cutting direction `d` meets the
/// level part of `axis` at `crossing` rad ([`TaskConfig::cut_across`]); of
/// the four turns, the smallest that keeps the TCP within [`CUT_REACH_M`]
/// of the base's z axis, else the one nearest it. The
/// hand and `d` unchanged when either level part vanishes (a vertical
/// stroke or axis).
fn turn_across(
    hand: &Isometry3<f64>,
    contact: &Point3<f64>,
    d: &Vector3<f64>,
    axis: &Vector3<f64>,
    crossing: f64,
) -> (Isometry3<f64>, Vector3<f64>) {
    let (Some(dh), Some(ah)) = (level_unit(d, 1e-6), level_unit(axis, 1e-6)) else {
        return (*hand, *d);
    };
    let turned = |want: Vector3<f64>| {
        let angle = dh.cross(&want).z.atan2(dh.dot(&want));
        let r = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), angle);
        let about = Translation3::from(contact.coords) * r * Translation3::from(-contact.coords);
        (angle.abs(), about * hand, r * d)
    };
    let reach = |p: &Isometry3<f64>| p.translation.vector.xy().norm();
    let mut options: Vec<_> = [crossing, -crossing]
        .into_iter()
        .flat_map(|a| {
            let r = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), a);
            [r * ah, -(r * ah)]
        })
        .map(turned)
        .collect();
    // The smallest turn within comfortable reach: a large turn of a
    // knife held by the end of its handle swings its blade and works it
    // loose in the fingers.
    options.sort_by(|a, b| a.0.total_cmp(&b.0));
    let pick = options
        .iter()
        .find(|o| reach(&o.1) <= CUT_REACH_M)
        .or_else(|| {
            options
                .iter()
                .min_by(|a, b| reach(&a.1).total_cmp(&reach(&b.1)))
        });
    pick.map_or((*hand, *d), |o| (o.1, o.2))
}

/// The farthest from the base's z axis (horizontally) a cut's TCP is
/// turned to when a smaller turn is at hand: well inside the Panda's
/// 0.855 m reach at table height with the hand pointing down.
const CUT_REACH_M: f64 = 0.62;

/// Scoop: pick the spoon by the `grasp` frame nearest its bowl, align the scoop's y
/// with the contain's y, enter the bowl, sweep and leave.
fn scoop(frames: &[AffordanceFrame], cfg: &TaskConfig, hand: HandTurn) -> Result<Vec<TcpWaypoint>> {
    let task = Task::Scoop;
    let (s, g) = tool_and_grasp(task, frames, Affordance::Scoop)?;
    let c = find(task, frames, Affordance::Contain)?;
    let grasp = hand.apply(top_grasp(task, g)?);
    let w = width(task, g, cfg, false)?;
    let mut out = pick(&grasp, w, cfg);
    // The spoon is rigid in the hand: tcp_T_scoop stays fixed.
    let tcp_t_scoop = grasp.inverse() * s.pose;
    let ys = s.axes()[1];
    let yc = c.axes()[1];
    let yc = if ys.dot(&yc) >= 0.0 { yc } else { -yc };
    let align = UnitQuaternion::rotation_between(&ys, &yc).unwrap_or_else(UnitQuaternion::identity);
    let rot = align * s.pose.rotation;
    let center = c.opening_center.unwrap_or_else(|| c.origin()).coords;
    let half = yc * (cfg.scoop_sweep_m * 0.5);
    let scoop_at =
        |p: Vector3<f64>| Isometry3::from_parts(Translation3::from(p), rot) * tcp_t_scoop.inverse();
    out.push(wp(
        "above-contain",
        scoop_at(center - half + UP * cfg.approach_m),
        Motion::Joint,
        None,
        0.0,
    ));
    out.push(wp(
        "enter",
        scoop_at(center - half - UP * cfg.scoop_depth_m),
        Motion::Linear,
        None,
        0.0,
    ));
    out.push(wp(
        "sweep",
        scoop_at(center + half - UP * cfg.scoop_depth_m),
        Motion::Linear,
        None,
        0.0,
    ));
    out.push(wp(
        "leave",
        scoop_at(center + half + UP * cfg.approach_m),
        Motion::Linear,
        None,
        0.0,
    ));
    Ok(out)
}

/// Whether a wrap-grasp frame's body lies on its side: its axis (the
/// frame's x) nearer horizontal than vertical.
pub(crate) fn lies_on_its_side(f: &AffordanceFrame) -> bool {
    f.x_axis().z.abs() < std::f64::consts::FRAC_1_SQRT_2
}

/// Wrap-grasp a cup from the robot's side, tilted down, close to the width
/// kp1-kp2, lift and hold; a body lying on its side from above, closing
/// level across its axis.
fn wrap(frames: &[AffordanceFrame], cfg: &TaskConfig, hand: HandTurn) -> Result<Vec<TcpWaypoint>> {
    let task = Task::Wrap;
    let f = find(task, frames, Affordance::WrapGrasp)?;
    let w = width(task, f, cfg, true)?;
    let [x, y, z] = f.axes();
    let o = f.pose.translation.vector;
    if lies_on_its_side(f) {
        let across = UP.cross(&x);
        let grasp = hand.apply(hand_pose(task, &o, &across, &-UP, &radial(&o))?);
        let mut out = pick(&grasp, w, cfg);
        if let Some(lift) = out.last_mut() {
            lift.dwell_s = cfg.hold_s;
        }
        return Ok(out);
    }
    // Approach from the robot's side: TCP z along the frame's z turned
    // away from the base (tilted down, below); the hand's x up (the
    // wrist pitched from its q_ready posture).
    let r = radial(&o);
    let horizontal = if z.dot(&r) >= 0.0 { z } else { -z };
    // Tilted down by wrap_tilt_rad about the closing axis: a level
    // hand needs q6 near 0, at the Panda's limit and beyond the FR3's.
    let side = horizontal - y * horizontal.dot(&y);
    let approach =
        (side.normalize() * cfg.wrap_tilt_rad.cos() - UP * cfg.wrap_tilt_rad.sin()).normalize();
    let grasp = hand.apply(hand_pose(task, &o, &y, &approach, &UP)?);
    Ok(vec![
        wp(
            "pre-grasp",
            shifted(&grasp, -approach * cfg.approach_m),
            Motion::Joint,
            Some(Gripper::Open {
                width_m: pre_grasp_opening(w, cfg),
            }),
            cfg.gripper_dwell_s,
        ),
        wp(
            "grasp",
            grasp,
            Motion::Linear,
            Some(Gripper::Grasp { width_m: w }),
            cfg.gripper_dwell_s,
        ),
        wp(
            "lift",
            shifted(&grasp, UP * cfg.lift_m),
            Motion::Linear,
            None,
            cfg.hold_s,
        ),
    ])
}
