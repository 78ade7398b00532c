//! From a task and the objects' affordance frames to the hand trajectory a
//! trial executes: affkp-franka's task waypoints, with the adjustments the
//! keypoint conventions call for, timed by [`HandTrajectory::from_waypoints`].
//!
//! The adjustments (all from the frames alone, plus the camera's position
//! that tells which side the keypoints were seen from):
//!
//! - **Where a round body's axis is.** A wrap-grasp frame's origin is
//!   `(kp3 + kp4) / 2`, which affkp's keypoint convention puts on the
//!   surface facing the camera (cup and sausage: on the body's outline;
//!   tomato: kp3/kp4 at 60 degrees above and below the equator, half a
//!   radius in front of the centre), and kp1/kp2 lie across the body at
//!   0.95 of its radius, so the radius is `width_m / 1.9`. The body's centre
//!   is the origin moved away from the camera, perpendicular to the frame's
//!   x (the body's axis), by one radius (cup, sausage) or half a radius
//!   (tomato). A body lying on the table (sausage, tomato) has its centre
//!   one radius above the table top, so its radius comes from the origin's
//!   height instead, which perception gets better than the width.
//! - **tomato**: affkp-franka's tomato task picks a `grasp` frame from
//!   above; the tomato's region is wrap-grasp, so the grasp frame is built
//!   at its centre, closing along the wrap-grasp y made level, z up.
//! - **cut**: the cut target ([`TaskConfig::cut_target`]) is the
//!   sausage's centre, from its wrap-grasp frame, and the knife is turned
//!   after the lift so that its stroke crosses the sausage's axis (the
//!   frame's x) at [`TaskConfig::cut_crossing_rad`] ([`CUT_CROSSING_RAD`]
//!   here; [`TaskConfig::cut_across`]; a stroke along the sausage never
//!   leaves it). The knife is grasped on its handle's axis rather than at the
//!   grasp frame's origin half a radius above it, and
//!   [`KNIFE_GRASP_SHIFT_M`] toward the blade: both keep a heavy blade
//!   from pitching in the fingers (the rule's edge must pass within half
//!   a sausage radius of its axis, 6 to 8 mm).
//! - **wrap**: the wrap-grasp frame's origin is moved onto the cup's axis,
//!   and up toward the rim (the contain frame's opening centre) where the
//!   tilted hand's palm would otherwise hit the rim of a tall, wide cup
//!   ([`PALM_RIM_CLEARANCE_M`]).
//! - **A flat tool's axis from two origins.** For `cut` and `scoop` the
//!   handle's frame is turned about the vertical so its x runs along the
//!   level line from the handle region's origin to the blade's or spoon
//!   bowl's, z up; the `scoop` frame gets z along that line and x up
//!   (as perceived, up or down), and the bowl's `contain` frame is made
//!   level. Region origins are perceived far better than region
//!   orientations; a true flat tool's frames already have this form.
//!   Of several `scoop` and `grasp` frames, the pair nearest each other is
//!   the spoon (affkp-franka's [`tool_and_grasp`]).
//! - **scoop**: the spoon is pitched by [`PlanConfig::scoop_tilt_rad`]
//!   about its bowl's centre while it is over and in the bowl, handle up,
//!   so that the handle clears the bowl's rim (a level spoon whose bowl is
//!   below the rim has its handle through the wall).

use affkp_core::Affordance;
use affkp_frames::AffordanceFrame;
use affkp_franka::{
    FRANKA_HAND_MAX_WIDTH_M, Q_READY, Robot, Task, TaskConfig, task_waypoints, tool_and_grasp,
};
use nalgebra::{Isometry3, Point3, Rotation3, Translation3, Unit, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{Result, SimError};
use crate::trajectory::{HandTrajectory, MotionConfig};
use crate::world::{FINGER_CENTER_Z, FINGER_HALF, PALM_CENTER_Z, PALM_HALF};

/// kp1/kp2 of a wrap-grasp region lie this fraction of the radius from the
/// axis (affkp-data's `Across` rule).
pub const ACROSS_FRACTION: f64 = 0.95;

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
    /// affkp-franka's task distances and times (`cut_target` is set from
    /// the sausage's frame and ignored here).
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
            cut_depth_m: 0.08,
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

fn find(task: Task, frames: &[AffordanceFrame], a: Affordance) -> Result<&AffordanceFrame> {
    frames
        .iter()
        .find(|f| f.affordance == a)
        .ok_or_else(|| SimError::Scene {
            task: task.name(),
            reason: format!("no {} frame among the {} given", a.name(), frames.len()),
        })
}

/// The radius of a round body (or handle) from its frame's `width_m`, the
/// distance between kp1/kp2 (or kp3/kp4) across it at
/// [`ACROSS_FRACTION`] of the radius.
fn round_radius(width_m: f64) -> f64 {
    width_m / (2.0 * ACROSS_FRACTION)
}

/// How a round body stands on the table.
#[derive(Clone, Copy)]
enum Rest {
    /// Lying on it, its centre one radius up (a sausage, a tomato).
    OnTable,
    /// Upright on its base (a cup).
    Standing,
}

/// The centre of a round body from its wrap-grasp frame (module docs):
/// the origin moved away from `eye` by `depth` radii, perpendicular to x.
/// The radius is the frame's `width_m / 1.9`, except for a body lying on
/// the table: its centre is one radius above the table top (z = 0), so
/// `o_z - depth r t_z = r` gives the radius from the origin's height and
/// the unit direction `t` toward the camera, `r = o_z / (1 + depth t_z)`.
/// Perception gets the origin's height better than the width: on 30 cut
/// trials the sausage's centre came out a median 10.8 mm off across its
/// axis from the width, 6.4 mm from the table (widths ran up to 70 %
/// wide, which put the centre under the table top); tomato trials went
/// from 25 to 27 of 30 with it.
fn body_center(
    task: Task,
    f: &AffordanceFrame,
    eye: &Point3<f64>,
    depth: f64,
    rest: Rest,
) -> Result<Point3<f64>> {
    let w = f.width_m.ok_or_else(|| SimError::Scene {
        task: task.name(),
        reason: "the wrap-grasp frame has no width_m".into(),
    })?;
    let x = f.x_axis().into_inner();
    let view = eye - f.origin();
    let toward = (view - x * x.dot(&view))
        .try_normalize(1e-9)
        .unwrap_or_else(|| f.z_axis().into_inner());
    let r = match rest {
        // On the table the centre is one radius up: o_z - depth r t_z = r.
        Rest::OnTable => {
            let r = f.origin().z / (1.0 + depth * toward.z);
            if r > 0.0 && r.is_finite() && toward.z >= 0.0 {
                r
            } else {
                round_radius(w)
            }
        }
        Rest::Standing => round_radius(w),
    };
    let c = f.origin() - toward * (depth * r);
    if c.iter().all(|v| v.is_finite()) {
        Ok(c)
    } else {
        Err(SimError::Scene {
            task: task.name(),
            reason: "the wrap-grasp frame is not finite".into(),
        })
    }
}

/// How far the finger pads reach past the TCP (their bottom edge below a
/// top-down TCP), metres.
const FINGERTIP_REACH_M: f64 = FINGER_CENTER_Z + FINGER_HALF[2];

/// Least height of the fingertips above the table (z = 0) in a top-down
/// grasp, metres.
pub const FINGERTIP_TABLE_CLEARANCE_M: f64 = 0.001;

/// A handle's grasp frame lowered onto the handle's axis, no lower than
/// keeps the fingertips [`FINGERTIP_TABLE_CLEARANCE_M`] above the table.
///
/// The frame's origin (the mean of its keypoints: kp1, kp2 on top of the
/// handle, kp3, kp4 across its middle) lies half a radius above the axis,
/// the radius being `width_m / 1.9` ([`ACROSS_FRACTION`]). Pads closing
/// there meet the handle with their bottom edges below its equator; the
/// edges dig in and squeeze a round handle up between them, and the knife
/// pitches in the hand by up to 5 degrees, which lifts or drops a blade's
/// contact point by a centimetre at the sausage. Pads centred on the axis
/// meet it with their faces only.
fn on_handle_axis(g: &AffordanceFrame) -> AffordanceFrame {
    let mut g = g.clone();
    if let Some(w) = g.width_m {
        let r = round_radius(w);
        let t = &mut g.pose.translation.vector;
        t.z = (t.z - r / 2.0)
            .max(FINGERTIP_REACH_M + FINGERTIP_TABLE_CLEARANCE_M)
            .min(t.z);
    }
    g
}

/// How far a knife's grasp moves from the handle's middle toward the
/// blade, metres: the shortest handle (9 cm) keeps the pads (21 mm wide)
/// a centimetre inside its end.
pub const KNIFE_GRASP_SHIFT_M: f64 = 0.025;

/// A knife's grasp frame moved [`KNIFE_GRASP_SHIFT_M`] along the handle
/// (the frame's x) toward `blade`, the cut frame's origin. A steel blade
/// outweighs its handle: grasped at the handle's middle the knife's centre
/// of mass is 8 to 10 cm out and its weight pitches it in the fingers.
fn toward_blade(g: &AffordanceFrame, blade: &Point3<f64>) -> AffordanceFrame {
    let mut g = g.clone();
    let x = g.x_axis().into_inner();
    let side = (blade - g.origin()).dot(&x).signum();
    g.pose.translation.vector += x * (side * KNIFE_GRASP_SHIFT_M);
    g
}

/// Least level distance between a handle's origin and its tool region's
/// origin (blade, spoon bowl) for the line between them to give the
/// handle's axis, metres.
pub const MIN_HANDLE_SPAN_M: f64 = 0.02;

/// The rotation whose x and z axes are the given orthonormal pair.
fn from_x_z(x: Vector3<f64>, z: Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_basis_unchecked(&[x, z.cross(&x), z]))
}

/// Up or down, whichever `v` leans to (up when level).
fn vertical_like(v: &Vector3<f64>) -> Vector3<f64> {
    if v.z < 0.0 {
        -Vector3::z()
    } else {
        Vector3::z()
    }
}

/// The level unit vector along a tool from its handle's origin toward its
/// tool region's origin, when they lie [`MIN_HANDLE_SPAN_M`] apart.
fn handle_to_tool(handle: &AffordanceFrame, tool: &AffordanceFrame) -> Option<Vector3<f64>> {
    let d = tool.origin() - handle.origin();
    let level = Vector3::new(d.x, d.y, 0.0);
    (level.norm() >= MIN_HANDLE_SPAN_M && level.norm().is_finite()).then(|| level.normalize())
}

/// A tool lying on the table, its frames made level from the two region
/// origins. A region's origin (the mean of its four keypoints) is far
/// better perceived than its orientation (the keypoints' differences): on
/// the shipped model a spoon handle's frame came out 50 degrees off in yaw
/// where the line from its bowl's origin to its handle's was 6 degrees
/// off. The handle's frame (`grasp`) gets x along that line toward the
/// tool region and z up, so the fingers close level across the handle; a
/// `scoop` frame gets z along the line away from the handle and x (the
/// bowl's opening) up or down as perceived; a `cut` frame gets x along the
/// line and y (its cutting `direction`, toward the edge) level across it,
/// on the side perceived. Frames of a true flat tool already have this
/// form (affkp's keypoint conventions), so the ground truth is unchanged.
fn level_tool(
    handle: &AffordanceFrame,
    tool: &AffordanceFrame,
) -> (AffordanceFrame, AffordanceFrame) {
    let (mut g, mut t) = (handle.clone(), tool.clone());
    if let Some(a) = handle_to_tool(handle, tool) {
        g.pose.rotation = from_x_z(a, Vector3::z());
        match t.affordance {
            Affordance::Scoop => {
                let up = vertical_like(&t.x_axis());
                t.pose.rotation = from_x_z(up, a);
            }
            Affordance::Cut => {
                // The edge's side of the blade, as perceived.
                let side = Vector3::z().cross(&a);
                let seen = t
                    .direction
                    .map_or_else(|| t.y_axis().into_inner(), |d| d.into_inner());
                let y = if seen.dot(&side) < 0.0 { -side } else { side };
                t.pose.rotation = from_x_z(a, a.cross(&y));
                if t.direction.is_some() {
                    t.direction = Some(Unit::new_normalize(y));
                }
            }
            _ => {}
        }
    }
    (g, t)
}

/// A bowl's `contain` frame made level: x (the opening's normal) straight
/// up or down as perceived, y its perceived y made level (where y is
/// near vertical, the level part of z turned a quarter about x).
fn level_contain(c: &AffordanceFrame) -> AffordanceFrame {
    let mut c = c.clone();
    let x = vertical_like(&c.x_axis());
    let [_, y, z] = c.axes();
    let level = |v: Vector3<f64>| Vector3::new(v.x, v.y, 0.0).try_normalize(0.1);
    let y = level(y).or_else(|| level(z).map(|z| x.cross(&z)));
    if let Some(y) = y {
        c.pose.rotation = from_x_z(x, x.cross(&y));
    }
    c
}

/// Clearance kept between the palm's face and a cup's rim, metres.
pub const PALM_RIM_CLEARANCE_M: f64 = 0.005;

/// The farthest below a cup's rim the TCP of a wrap grasp may be, for a
/// cup of radius `r` and a hand tilted down by `tilt` rad: the hand comes
/// from above and behind, so the near side of the rim sits at
/// `r cos(tilt) + drop sin(tilt)` behind the TCP along the approach and
/// must stay in front of the palm's face (the fingers reach
/// `-(PALM_CENTER_Z + PALM_HALF[2])` = 4.5 cm past it), less
/// [`PALM_RIM_CLEARANCE_M`]. A TCP at mid-height of a tall, wide cup puts
/// the rim into the palm, which pushes the cup away before the fingers
/// close.
fn rim_drop_max(r: f64, tilt: f64) -> f64 {
    let reach = -(PALM_CENTER_Z + PALM_HALF[2]) - PALM_RIM_CLEARANCE_M;
    let s = tilt.sin();
    if s < 1e-6 {
        f64::INFINITY
    } else {
        (reach - r * tilt.cos()) / s
    }
}

/// The frames affkp-franka's task reads, from the perceived ones, and the
/// task config with the cut target set.
fn task_inputs(
    task: Task,
    frames: &[AffordanceFrame],
    eye: &Point3<f64>,
    cfg: &PlanConfig,
) -> Result<(Vec<AffordanceFrame>, TaskConfig)> {
    let mut tc = cfg.task;
    let out = match task {
        Task::Tomato => {
            let w = find(task, frames, Affordance::WrapGrasp)?;
            let c = find(task, frames, Affordance::Contain)?;
            let center = body_center(task, w, eye, 0.5, Rest::OnTable)?;
            let y = w.y_axis().into_inner();
            let y = Vector3::new(y.x, y.y, 0.0)
                .try_normalize(1e-9)
                .unwrap_or(Vector3::y());
            let z = Vector3::z();
            let mut g = AffordanceFrame::new(
                Affordance::Grasp,
                Isometry3::from_parts(Translation3::from(center.coords), from_x_z(y.cross(&z), z)),
            );
            g.width_m = w.width_m;
            vec![g, c.clone()]
        }
        Task::Cut => {
            let s = find(task, frames, Affordance::WrapGrasp)?;
            let center = body_center(task, s, eye, 1.0, Rest::OnTable)?;
            tc.cut_target = Some([center.x, center.y, center.z]);
            let a = s.x_axis().into_inner();
            tc.cut_across = Some([a.x, a.y, a.z]);
            let (cut, handle) = tool_and_grasp(task, frames, Affordance::Cut)?;
            let (handle, cut) = level_tool(handle, cut);
            let grasp = toward_blade(&on_handle_axis(&handle), &cut.origin());
            vec![cut, grasp]
        }
        Task::Scoop => {
            // One spoon: its bowl and the handle nearest it (a second scoop
            // region, voted inside the bowl, is passed over), and the bowl.
            let (s, g) = tool_and_grasp(task, frames, Affordance::Scoop)?;
            let c = find(task, frames, Affordance::Contain)?;
            let (g, s) = level_tool(g, s);
            vec![g, s, level_contain(c)]
        }
        Task::Wrap => {
            let w = find(task, frames, Affordance::WrapGrasp)?;
            let mut center = body_center(task, w, eye, 1.0, Rest::Standing)?;
            if let Some(c) = frames.iter().find(|f| f.affordance == Affordance::Contain) {
                let rim_z = c.opening_center.unwrap_or_else(|| c.origin()).z;
                let r = w.width_m.map_or(0.0, round_radius);
                center.z = center.z.max(rim_z - rim_drop_max(r, tc.wrap_tilt_rad));
            }
            let mut moved = w.clone();
            moved.pose.translation.vector = center.coords;
            vec![moved]
        }
    };
    Ok((out, tc))
}

/// The hand trajectory of `task` from the objects' affordance frames in
/// the base frame (ground truth from [`ground_truth_frames`](crate::ground_truth_frames)
/// or a perception pipeline's, moved into the base frame) seen from a
/// camera at `eye` (base frame): the adjustments of the
/// [module docs](crate::plan), affkp-franka's [`task_waypoints`], then
/// [`HandTrajectory::from_waypoints`] from `cfg.start`, open.
///
/// # Errors
/// [`SimError::Scene`] for a missing frame or extra; [`SimError::Task`]
/// from affkp-franka; [`SimError::InvalidParameter`] for a bad config.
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
/// [`task_waypoints`] after the adjustments of the [module docs](crate::plan).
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
    if !(cfg.scoop_tilt_rad.is_finite() && (0.0..=1.2).contains(&cfg.scoop_tilt_rad)) {
        return Err(SimError::InvalidParameter {
            name: "scoop_tilt_rad",
            value: cfg.scoop_tilt_rad,
            expected: "within [0, 1.2] rad",
        });
    }
    let (frames, tc) = task_inputs(task, frames, eye, cfg)?;
    let mut waypoints = task_waypoints(task, &frames, &tc)?;
    if task == Task::Scoop && cfg.scoop_tilt_rad > 0.0 {
        tilt_scoop(&frames, &mut waypoints, cfg.scoop_tilt_rad);
    }
    Ok(waypoints)
}

/// Pitches the spoon, handle up, about its bowl's centre at the waypoints
/// over and in the bowl.
fn tilt_scoop(frames: &[AffordanceFrame], waypoints: &mut [affkp_franka::TcpWaypoint], tilt: f64) {
    let (Some(s), Some(grasp)) = (
        frames.iter().find(|f| f.affordance == Affordance::Scoop),
        waypoints.iter().find(|w| w.name == "grasp").map(|w| w.pose),
    ) else {
        return;
    };
    let tcp_t_scoop = grasp.inverse() * s.pose;
    for w in waypoints.iter_mut() {
        if !matches!(w.name, "above-contain" | "enter" | "sweep" | "leave") {
            continue;
        }
        let scoop = w.pose * tcp_t_scoop;
        // The handle runs along the scoop frame's -z (kp1 is the rim end
        // nearer the handle).
        let handle = scoop.rotation * -Vector3::z();
        let level = Vector3::new(handle.x, handle.y, 0.0);
        let Some(axis) = level.cross(&Vector3::z()).try_normalize(1e-9) else {
            continue;
        };
        let turn = UnitQuaternion::from_axis_angle(&Unit::new_unchecked(axis), tilt);
        let p = scoop.translation.vector;
        let about = Translation3::from(p) * turn * Translation3::from(-p);
        w.pose = about * w.pose;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(a: Affordance, o: [f64; 3], x: Vector3<f64>, z: Vector3<f64>) -> AffordanceFrame {
        let (x, z) = (x.normalize(), z.normalize());
        AffordanceFrame::new(
            a,
            Isometry3::from_parts(Translation3::new(o[0], o[1], o[2]), from_x_z(x, z)),
        )
    }

    fn close(a: &Vector3<f64>, b: &Vector3<f64>) -> bool {
        (a - b).norm() < 1e-9
    }

    #[test]
    fn a_flat_tool_takes_its_axis_from_the_two_region_origins() {
        // A spoon along (2, 1) from its handle to its bowl, its frames
        // perceived tilted and turned; the bowl's opening seen facing up.
        let z_of = |x: Vector3<f64>, w: Vector3<f64>| x.cross(&w);
        let gx = Vector3::new(0.3, 0.8, -0.5);
        let g = frame(
            Affordance::Grasp,
            [0.5, 0.1, 0.015],
            gx,
            z_of(gx, Vector3::new(0.2, 0.3, 0.9)),
        );
        let sx = Vector3::new(0.6, 0.2, 0.75);
        let s = frame(
            Affordance::Scoop,
            [0.6, 0.15, 0.012],
            sx,
            z_of(sx, Vector3::new(0.1, -1.0, 0.2)),
        );
        let (lg, ls) = level_tool(&g, &s);
        let a = Vector3::new(2.0, 1.0, 0.0).normalize();
        assert!(close(&lg.x_axis(), &a), "{}", lg.x_axis().into_inner());
        assert!(close(&lg.z_axis(), &Vector3::z()));
        assert!(close(&ls.x_axis(), &Vector3::z()));
        assert!(close(&ls.z_axis(), &a));
        // Right-handed, and the origins stay.
        assert!(close(&lg.y_axis(), &Vector3::z().cross(&a)));
        assert_eq!(lg.origin(), g.origin());
        assert_eq!(ls.origin(), s.origin());
        // Frames already of that form come back as they were.
        let (again_g, again_s) = level_tool(&lg, &ls);
        assert!(again_g.pose.rotation.angle_to(&lg.pose.rotation) < 1e-9);
        assert!(again_s.pose.rotation.angle_to(&ls.pose.rotation) < 1e-9);
        // A bowl seen facing down keeps facing down.
        let down = frame(
            Affordance::Scoop,
            [0.6, 0.15, 0.012],
            -sx,
            z_of(-sx, Vector3::y()),
        );
        assert!(close(&level_tool(&g, &down).1.x_axis(), &-Vector3::z()));
        // Origins under 2 cm apart give no axis: the frames are kept.
        let near = frame(
            Affordance::Scoop,
            [0.51, 0.11, 0.0],
            sx,
            z_of(sx, Vector3::y()),
        );
        let (kg, ks) = level_tool(&g, &near);
        assert_eq!((kg.pose, ks.pose), (g.pose, near.pose));
    }

    #[test]
    fn a_flat_knife_cuts_level_across_its_blade_on_the_side_seen() {
        // Handle at the origin side, blade toward (-2, 1); the cut frame
        // perceived tilted, its direction leaning to one side or the other.
        let g = frame(
            Affordance::Grasp,
            [0.5, 0.0, 0.012],
            Vector3::x(),
            Vector3::z(),
        );
        let a = Vector3::new(-2.0, 1.0, 0.0).normalize();
        let side = Vector3::z().cross(&a);
        for (seen, want) in [(side, side), (-side, -side)] {
            let dir = (seen + Vector3::new(0.1, 0.2, 0.4)).normalize();
            let x = Vector3::new(-0.3, -0.5, -0.8);
            let mut c = frame(Affordance::Cut, [0.42, 0.04, 0.003], x, x.cross(&dir));
            c.direction = Some(Unit::new_normalize(dir));
            c.contact = Some(Point3::new(0.41, 0.03, 0.004));
            let (lg, lc) = level_tool(&g, &c);
            assert!(close(&lg.x_axis(), &a));
            assert!(close(&lc.x_axis(), &a), "{}", lc.x_axis().into_inner());
            assert!(close(&lc.y_axis(), &want), "{}", lc.y_axis().into_inner());
            assert!(close(&lc.direction.unwrap(), &want));
            assert!(close(&lc.z_axis(), &a.cross(&want)));
            // The contact point and the origin are the perceived ones.
            assert_eq!((lc.contact, lc.origin()), (c.contact, c.origin()));
        }
    }

    #[test]
    fn a_lying_body_takes_its_radius_from_the_table_not_the_width() {
        // A sausage along y, radius 13 mm, lying on the table: centre
        // (0.5, 0, 0.013); its frame's origin on the side facing the eye.
        let (c, r) = (Point3::new(0.5, 0.0, 0.013), 0.013);
        let eye = Point3::new(1.2, 0.3, 0.5);
        let t = Vector3::new(eye.x - c.x, 0.0, eye.z - c.z).normalize();
        let o = c + t * r;
        for width in [1.9 * r, 0.04, 0.01] {
            let mut f = frame(Affordance::WrapGrasp, [o.x, o.y, o.z], Vector3::y(), t);
            f.width_m = Some(width);
            let lying = body_center(Task::Cut, &f, &eye, 1.0, Rest::OnTable).unwrap();
            assert!((lying - c).norm() < 1e-9, "{width}: {lying}");
            // Standing, the radius is the width's: right only for the true one.
            let standing = body_center(Task::Cut, &f, &eye, 1.0, Rest::Standing).unwrap();
            let want = o - t * (width / 1.9);
            assert!((standing - want).norm() < 1e-9, "{width}: {standing}");
        }
        // A tomato (half a radius deep) on the table.
        let o = c + t * (0.5 * r);
        let mut f = frame(Affordance::WrapGrasp, [o.x, o.y, o.z], Vector3::y(), t);
        f.width_m = Some(0.05);
        let lying = body_center(Task::Tomato, &f, &eye, 0.5, Rest::OnTable).unwrap();
        assert!((lying - c).norm() < 1e-9, "{lying}");
    }

    #[test]
    fn a_bowl_frame_is_made_level() {
        let x = Vector3::new(0.3, 0.0, 0.95);
        let y = Vector3::new(0.95, 0.1, -0.3);
        let c = frame(Affordance::Contain, [0.4, -0.1, 0.05], x, x.cross(&y));
        let l = level_contain(&c);
        assert!(close(&l.x_axis(), &Vector3::z()));
        let want = Vector3::new(0.95, 0.1, 0.0).normalize();
        assert!(close(&l.y_axis(), &want), "{}", l.y_axis().into_inner());
        assert_eq!(l.origin(), c.origin());
        let again = level_contain(&l);
        assert!(again.pose.rotation.angle_to(&l.pose.rotation) < 1e-9);
    }
}
