//! From perceived affordance frames to the frames a task's waypoints need.
//!
//! A network's frames are noisy in ways that its region origins (the mean
//! of four keypoints) are not: orientations and widths suffer first. These
//! adjustments rebuild what a task needs from the robust parts, the
//! camera's position (which tells the side the keypoints were seen from)
//! and the table's height. They are exact on true frames that follow
//! affkp's keypoint conventions, so a ground-truth frame is unchanged.
//! [`plan_task`](crate::plan_task) and
//! [`plan_task_in_scene`](crate::plan_task_in_scene) apply them when
//! [`PlanConfig::perceived`](crate::PlanConfig::perceived) is set; affkp's
//! simulated trials measured each on 30 trials per task.
//!
//! - **Where a round body's axis is.** A wrap-grasp frame's origin is
//!   `(kp3 + kp4) / 2`, which affkp's keypoint convention puts on the
//!   surface facing the camera (cup and sausage: on the body's outline;
//!   tomato: kp3/kp4 at 60 degrees above and below the equator, half a
//!   radius in front of the centre), and kp1/kp2 lie across the body at
//!   [`ACROSS_FRACTION`] of its radius, so the radius is `width_m / 1.9`.
//!   The body's centre is the origin moved away from the camera,
//!   perpendicular to the frame's x (the body's axis), by one radius (cup,
//!   sausage) or half a radius (tomato). A body lying on the table
//!   (sausage, tomato) has its centre one radius above the table top, so
//!   with a known table its radius comes from the origin's height instead,
//!   which perception gets better than the width (sausage centre error
//!   across its axis, median of 30 trials: 10.8 mm from the width, 6.4 mm
//!   from the height).
//! - **tomato**: the tomato task picks a `grasp` frame from above; a
//!   tomato's region is wrap-grasp, so (when a wrap-grasp frame is given)
//!   the grasp frame is built at its centre, z up, closing along the level
//!   line of sight from the camera (the wrap-grasp y made level when the
//!   camera is straight above). The centre is least certain along that
//!   line (it is the seen surface pushed back half a radius); closing
//!   along it, the fingers push the tomato onto their middle, where an
//!   error across the fingers' 2 cm pads rolls it out of the grasp. With
//!   the fingers closing across the line of sight a model whose tomato
//!   centres were 3-4 mm worse put 25 of 30 tomatoes into the bowl on two
//!   seeds; closing along it, 29 and 30 (ground truth 30 of 30 either way).
//! - **cut**: unless [`TaskConfig::cut_target`] is set, the target is the
//!   centre of the first wrap-grasp frame (the sausage), and the stroke
//!   crosses its axis ([`TaskConfig::cut_across`]). A blade lying flat on
//!   a known table (its contact point perceived within
//!   [`BLADE_ON_TABLE_M`] of it) has its contact point, on the blade's top
//!   face, at [`BLADE_TOP_M`] over the table: the level stroke slices at
//!   the sausage's mid-height only if the edge's height in the hand is
//!   right to a few millimetres, and perception's is not (with the shipped
//!   model's frames 3 of 30 cuts succeeded with the perceived height, 6
//!   with the table's; a later model's 4 and 9; ground truth 30 either
//!   way). The knife is grasped
//!   on its handle's axis rather than at the grasp frame's origin half a
//!   radius above it, and [`KNIFE_GRASP_SHIFT_M`] toward the blade: both
//!   keep a heavy blade from pitching in the fingers.
//! - **wrap**: the wrap-grasp frame's origin is moved onto the cup's axis
//!   (a cup lying on its side is a lying body), and, for a standing cup
//!   with its own contain frame (an opening centre over its axis), up
//!   toward the rim where the tilted hand's palm would otherwise hit the
//!   rim of a tall, wide cup ([`PALM_RIM_CLEARANCE_M`]).
//! - **A flat tool's axis from two origins.** For `cut` and `scoop` the
//!   handle's frame is turned about the vertical so its x runs along the
//!   level line from the handle region's origin to the blade's or spoon
//!   bowl's, z up; the `scoop` frame gets z along that line and x up (as
//!   perceived, up or down), and the bowl's `contain` frame is made level.
//!   On the shipped model a spoon handle's frame came out 50 degrees off in
//!   yaw where the line between the two origins was 6 degrees off. Of
//!   several tool and `grasp` frames, the pair nearest each other is the
//!   tool ([`tool_and_grasp`]).
//! - **scoop**: the spoon is pitched by [`Perceived::scoop_tilt_rad`]
//!   about its bowl's centre while it is over and in the bowl, handle up,
//!   so that the handle clears the bowl's rim (a level spoon whose bowl is
//!   below the rim has its handle through the wall).
//!
//! All positions are in the robot's base frame, z up.

use affkp_core::Affordance;
use affkp_frames::AffordanceFrame;
use nalgebra::{Isometry3, Point3, Rotation3, Translation3, Unit, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{FrankaError, Result};
use crate::task::{
    HandTurn, Task, TaskConfig, TcpWaypoint, find, level_unit, task_waypoints_with_hand,
    tool_and_grasp,
};

/// The height of a blade's top face over the table it lies flat on,
/// metres: a table knife's blade is 2-3 mm thick.
pub const BLADE_TOP_M: f64 = 0.0025;

/// A `cut` frame's contact point perceived within this height of the
/// table (metres) belongs to a blade lying flat on it.
pub const BLADE_ON_TABLE_M: f64 = 0.03;

/// kp1/kp2 of a wrap-grasp region (and kp3/kp4 of a handle) lie this
/// fraction of the radius from the axis (affkp-core's keypoint convention,
/// which affkp-data draws and affkp-frames' cylinder fit builds frames
/// with).
pub use affkp_core::ACROSS_FRACTION;

/// The Franka Hand's geometry in the TCP frame (metres): each finger pad is
/// a box `2 * FINGER_HALF` centred `FINGER_CENTER_Z` along the TCP z, its
/// inner face at `y = +-width / 2`; the palm a box `2 * PALM_HALF` centred
/// at `PALM_CENTER_Z`. From `franka_description`'s hand: fingers 54 mm long
/// ending 9 mm past the TCP, pads about 21 mm wide.
pub const FINGER_HALF: [f64; 3] = [0.0105, 0.006, 0.027];
/// Centre of a finger pad along the TCP z axis (metres).
pub const FINGER_CENTER_Z: f64 = -0.018;
/// Half extents of the palm (hand housing), metres.
pub const PALM_HALF: [f64; 3] = [0.025, 0.1, 0.025];
/// Centre of the palm along the TCP z axis (metres).
pub const PALM_CENTER_Z: f64 = -0.07;

/// How far the finger pads reach past the TCP (their bottom edge below a
/// top-down TCP), metres.
const FINGERTIP_REACH_M: f64 = FINGER_CENTER_Z + FINGER_HALF[2];

/// Least height of the fingertips above the table in a top-down grasp,
/// metres.
pub const FINGERTIP_TABLE_CLEARANCE_M: f64 = 0.001;

/// How far a knife's grasp moves from the handle's middle toward the
/// blade, metres: the shortest handle in affkp-data's catalog (9 cm) keeps
/// the pads (21 mm wide) a centimetre inside its end.
pub const KNIFE_GRASP_SHIFT_M: f64 = 0.025;

/// Least level distance between a handle's origin and its tool region's
/// origin (blade, spoon bowl) for the line between them to give the
/// handle's axis, metres.
pub const MIN_HANDLE_SPAN_M: f64 = 0.02;

/// Clearance kept between the palm's face and a cup's rim, metres.
pub const PALM_RIM_CLEARANCE_M: f64 = 0.005;

/// Where perceived frames were seen from, and what they rest on: turns on
/// the adjustments of the [module docs](crate::perceived).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Perceived {
    /// The camera's position in the base frame (metres), e.g. the
    /// translation of the extrinsic `base_T_camera`.
    pub eye: Point3<f64>,
    /// Height of the table top in the base frame (metres), when known:
    /// lying bodies then take their radius from their height, and
    /// top-down grasps keep their fingertips above it.
    pub table_z_m: Option<f64>,
    /// Pitch of the spoon over and in the bowl, handle up, radians
    /// (`[0, 1.2]`; 0 keeps it level).
    pub scoop_tilt_rad: f64,
}

impl Default for Perceived {
    /// A camera 1 m above the base, the table top at z = 0, a 35 degree
    /// scoop tilt.
    fn default() -> Self {
        Perceived {
            eye: Point3::new(0.0, 0.0, 1.0),
            table_z_m: Some(0.0),
            scoop_tilt_rad: 35f64.to_radians(),
        }
    }
}

impl Perceived {
    /// Checks the fields: a finite eye and table height, a tilt in
    /// `[0, 1.2]` rad.
    ///
    /// # Errors
    /// [`FrankaError::InvalidParameter`] naming the field.
    pub fn validate(&self) -> Result<()> {
        let bad = |name, value, reason| {
            Err(FrankaError::InvalidParameter {
                name,
                value,
                reason,
            })
        };
        if let Some(v) = self.eye.iter().find(|v| !v.is_finite()) {
            return bad("eye", *v, "must be finite");
        }
        if let Some(z) = self.table_z_m.filter(|z| !z.is_finite()) {
            return bad("table_z_m", z, "must be finite");
        }
        if !(self.scoop_tilt_rad.is_finite() && (0.0..=1.2).contains(&self.scoop_tilt_rad)) {
            return bad(
                "scoop_tilt_rad",
                self.scoop_tilt_rad,
                "must be in [0, 1.2] rad",
            );
        }
        Ok(())
    }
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

fn input(task: Task, reason: impl Into<String>) -> FrankaError {
    FrankaError::TaskInput {
        task: task.name(),
        reason: reason.into(),
    }
}

/// The centre of a round body from its wrap-grasp frame (module docs):
/// the origin moved away from `eye` by `depth` radii, perpendicular to x.
/// The radius is the frame's `width_m / 1.9`, except for a body lying on
/// a known table (top at `table_z`): its centre is one radius above it,
/// so `h - depth r t_z = r` (with `h` the origin's height over the table
/// and `t` the unit direction toward the camera) gives
/// `r = h / (1 + depth t_z)`.
fn body_center(
    task: Task,
    f: &AffordanceFrame,
    p: &Perceived,
    depth: f64,
    rest: Rest,
) -> Result<Point3<f64>> {
    let w = f
        .width_m
        .ok_or_else(|| input(task, "the wrap-grasp frame has no width_m"))?;
    let x = f.x_axis().into_inner();
    let view = p.eye - f.origin();
    let toward = (view - x * x.dot(&view))
        .try_normalize(1e-9)
        .unwrap_or_else(|| f.z_axis().into_inner());
    let r = match (rest, p.table_z_m) {
        (Rest::OnTable, Some(table)) => {
            let r = (f.origin().z - table) / (1.0 + depth * toward.z);
            if r > 0.0 && r.is_finite() && toward.z >= 0.0 {
                r
            } else {
                round_radius(w)
            }
        }
        _ => round_radius(w),
    };
    let c = f.origin() - toward * (depth * r);
    if c.iter().all(|v| v.is_finite()) {
        Ok(c)
    } else {
        Err(input(task, "the wrap-grasp frame is not finite"))
    }
}

/// A handle's grasp frame lowered onto the handle's axis, no lower than
/// keeps the fingertips [`FINGERTIP_TABLE_CLEARANCE_M`] above a known
/// table.
///
/// The frame's origin (the mean of its keypoints: kp1, kp2 on top of the
/// handle, kp3, kp4 across its middle) lies half a radius above the axis,
/// the radius being `width_m / 1.9` ([`ACROSS_FRACTION`]). Pads closing
/// there meet the handle with their bottom edges below its equator; the
/// edges dig in and squeeze a round handle up between them, and the knife
/// pitches in the hand by up to 5 degrees, which lifts or drops a blade's
/// contact point by a centimetre at the sausage. Pads centred on the axis
/// meet it with their faces only.
fn on_handle_axis(g: &AffordanceFrame, table_z: Option<f64>) -> AffordanceFrame {
    let mut g = g.clone();
    if let Some(w) = g.width_m {
        let r = round_radius(w);
        let t = &mut g.pose.translation.vector;
        let floor = table_z.map_or(f64::NEG_INFINITY, |z| {
            z + FINGERTIP_REACH_M + FINGERTIP_TABLE_CLEARANCE_M
        });
        t.z = (t.z - r / 2.0).max(floor).min(t.z);
    }
    g
}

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
    level_unit(&(tool.origin() - handle.origin()), MIN_HANDLE_SPAN_M)
}

/// A tool lying on the table, its frames made level from the two region
/// origins (module docs). The handle's frame (`grasp`) gets x along the
/// line toward the tool region and z up, so the fingers close level
/// across the handle; a `scoop` frame gets z along the line away from the
/// handle and x (the bowl's opening) up or down as perceived; a `cut`
/// frame gets x along the line and y (its cutting `direction`, toward the
/// edge) level across it, on the side perceived. Frames of a true flat
/// tool already have this form, so the ground truth is unchanged.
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
    let y = level_unit(&y, 0.1).or_else(|| level_unit(&z, 0.1).map(|z| x.cross(&z)));
    if let Some(y) = y {
        c.pose.rotation = from_x_z(x, x.cross(&y));
    }
    c
}

/// The farthest below a cup's rim the TCP of a wrap grasp may be, for a
/// cup of radius `r` and a hand tilted down by `tilt` rad: the hand comes
/// from above and behind, so the near side of the rim sits at
/// `r cos(tilt) + drop sin(tilt)` behind the TCP along the approach and
/// must stay in front of the palm's face (the fingers reach
/// `-(PALM_CENTER_Z + PALM_HALF[2])` = 4.5 cm past it), less
/// [`PALM_RIM_CLEARANCE_M`].
fn rim_drop_max(r: f64, tilt: f64) -> f64 {
    let reach = -(PALM_CENTER_Z + PALM_HALF[2]) - PALM_RIM_CLEARANCE_M;
    let s = tilt.sin();
    if s < 1e-6 {
        f64::INFINITY
    } else {
        (reach - r * tilt.cos()) / s
    }
}

/// The frames a task's waypoints read, from the perceived ones (see the
/// [module docs](crate::perceived)), and the task config with the cut
/// target set from the sausage when it was not given.
///
/// # Errors
/// [`FrankaError::TaskInput`] for a missing or unusable frame;
/// [`FrankaError::InvalidParameter`] for a bad `p`.
pub fn perceived_task_frames(
    task: Task,
    frames: &[AffordanceFrame],
    p: &Perceived,
    cfg: &TaskConfig,
) -> Result<(Vec<AffordanceFrame>, TaskConfig)> {
    p.validate()?;
    let mut tc = *cfg;
    let of = |a: Affordance| frames.iter().find(|f| f.affordance == a);
    let out = match task {
        Task::Tomato => {
            let c = find(task, frames, Affordance::Contain)?;
            match of(Affordance::WrapGrasp) {
                Some(w) => {
                    let center = body_center(task, w, p, 0.5, Rest::OnTable)?;
                    // Close along the level line of sight (module docs);
                    // seen from straight above, across the body as seen.
                    let across = level_unit(&w.y_axis(), 1e-9).unwrap_or(Vector3::y());
                    let y = level_unit(&(center - p.eye), 1e-6).unwrap_or(across);
                    let z = Vector3::z();
                    let mut g = AffordanceFrame::new(
                        Affordance::Grasp,
                        Isometry3::from_parts(
                            Translation3::from(center.coords),
                            from_x_z(y.cross(&z), z),
                        ),
                    );
                    g.width_m = w.width_m;
                    vec![g, c.clone()]
                }
                None => vec![find(task, frames, Affordance::Grasp)?.clone(), c.clone()],
            }
        }
        Task::Cut => {
            if tc.cut_target.is_none()
                && let Some(s) = of(Affordance::WrapGrasp)
            {
                let center = body_center(task, s, p, 1.0, Rest::OnTable)?;
                tc.cut_target = Some([center.x, center.y, center.z]);
                let a = s.x_axis().into_inner();
                tc.cut_across = Some([a.x, a.y, a.z]);
            }
            let (cut, handle) = tool_and_grasp(task, frames, Affordance::Cut)?;
            let (handle, mut cut) = level_tool(handle, cut);
            if let (Some(table), Some(contact)) = (p.table_z_m, cut.contact.as_mut())
                && (contact.z - table).abs() <= BLADE_ON_TABLE_M
            {
                contact.z = table + BLADE_TOP_M;
            }
            let grasp = toward_blade(&on_handle_axis(&handle, p.table_z_m), &cut.origin());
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
            let lying = crate::task::lies_on_its_side(w);
            let rest = if lying { Rest::OnTable } else { Rest::Standing };
            let mut center = body_center(task, w, p, 1.0, rest)?;
            let r = w.width_m.map_or(0.0, round_radius);
            // The cup's own opening: a contain frame whose opening centre
            // lies over the cup's axis (within its radius and 2 cm).
            let rim = frames
                .iter()
                .filter(|c| c.affordance == Affordance::Contain)
                .map(|c| c.opening_center.unwrap_or_else(|| c.origin()))
                .find(|o| (o.xy() - center.xy()).norm() <= r + 0.02);
            if let (false, Some(rim)) = (lying, rim) {
                center.z = center.z.max(rim.z - rim_drop_max(r, tc.wrap_tilt_rad));
            }
            let mut moved = w.clone();
            moved.pose.translation.vector = center.coords;
            vec![moved]
        }
    };
    Ok((out, tc))
}

/// The TCP waypoints of `task` from perceived frames: the adjustments of
/// [`perceived_task_frames`], the task's waypoints
/// ([`task_waypoints_with_hand`]), then the scoop's tilt.
///
/// # Errors
/// As [`perceived_task_frames`] and [`crate::task_waypoints`].
pub fn perceived_task_waypoints(
    task: Task,
    frames: &[AffordanceFrame],
    p: &Perceived,
    cfg: &TaskConfig,
    hand: HandTurn,
) -> Result<Vec<TcpWaypoint>> {
    let (frames, tc) = perceived_task_frames(task, frames, p, cfg)?;
    let mut waypoints = task_waypoints_with_hand(task, &frames, &tc, hand)?;
    if task == Task::Scoop && p.scoop_tilt_rad > 0.0 {
        tilt_scoop(&frames, &mut waypoints, p.scoop_tilt_rad);
    }
    Ok(waypoints)
}

/// Pitches the spoon, handle up, about its bowl's centre at the waypoints
/// over and in the bowl.
fn tilt_scoop(frames: &[AffordanceFrame], waypoints: &mut [TcpWaypoint], tilt: f64) {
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
        let view = Perceived {
            eye,
            ..Perceived::default()
        };
        let t = Vector3::new(eye.x - c.x, 0.0, eye.z - c.z).normalize();
        let o = c + t * r;
        for width in [1.9 * r, 0.04, 0.01] {
            let mut f = frame(Affordance::WrapGrasp, [o.x, o.y, o.z], Vector3::y(), t);
            f.width_m = Some(width);
            let lying = body_center(Task::Cut, &f, &view, 1.0, Rest::OnTable).unwrap();
            assert!((lying - c).norm() < 1e-9, "{width}: {lying}");
            // Standing, the radius is the width's: right only for the true one.
            let standing = body_center(Task::Cut, &f, &view, 1.0, Rest::Standing).unwrap();
            let want = o - t * (width / 1.9);
            assert!((standing - want).norm() < 1e-9, "{width}: {standing}");
        }
        // With no table known, a lying body's radius is the width's too;
        // a table 10 cm higher (the body and the camera with it) gives the
        // same centre, 10 cm up.
        let mut f = frame(Affordance::WrapGrasp, [o.x, o.y, o.z], Vector3::y(), t);
        f.width_m = Some(0.04);
        let no_table = Perceived {
            table_z_m: None,
            ..view
        };
        let from_width = body_center(Task::Cut, &f, &no_table, 1.0, Rest::OnTable).unwrap();
        assert!((from_width - (o - t * (0.04 / 1.9))).norm() < 1e-9);
        let up = Vector3::z() * 0.1;
        let mut raised = f.clone();
        raised.pose.translation.vector += up;
        let high = Perceived {
            eye: eye + up,
            table_z_m: Some(0.1),
            ..view
        };
        let c_high = body_center(Task::Cut, &raised, &high, 1.0, Rest::OnTable).unwrap();
        assert!((c_high - (c + up)).norm() < 1e-9, "{c_high}");
        // A tomato (half a radius deep) on the table.
        let o = c + t * (0.5 * r);
        let mut f = frame(Affordance::WrapGrasp, [o.x, o.y, o.z], Vector3::y(), t);
        f.width_m = Some(0.05);
        let lying = body_center(Task::Tomato, &f, &view, 0.5, Rest::OnTable).unwrap();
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
