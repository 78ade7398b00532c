//! A timed path of the Franka Hand: TCP poses and finger openings, from
//! affkp-franka's task waypoints or from a planned joint trajectory.

use affkp_franka::{EndFrame, FRANKA_HAND_MAX_WIDTH_M, Gripper, Motion, Plan, Robot, TcpWaypoint};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{Result, SimError, check_fields};

/// One command of the hand: at time `t_s` the TCP is at `tcp` (robot base
/// frame, the Franka Hand TCP convention of affkp-frames: z toward the
/// object, fingers closing along y) and the fingers are `width_m` apart.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HandCommand {
    /// Time, seconds from the trajectory's start.
    pub t_s: f64,
    /// TCP pose in the base frame.
    pub tcp: Isometry3<f64>,
    /// Distance between the finger pads, metres (0..=0.08).
    pub width_m: f64,
}

/// When the hand is at one task waypoint: it arrives at `arrive_s` and
/// leaves after its gripper command and dwell, at `leave_s`.
#[derive(Clone, Debug, PartialEq)]
pub struct Phase {
    /// The waypoint's name (`grasp`, `lift`, `cut-start`, ...).
    pub name: &'static str,
    /// Arrival time, seconds.
    pub arrive_s: f64,
    /// Departure time, seconds.
    pub leave_s: f64,
}

/// A hand trajectory: commands in time order, interpolated between them
/// (position by a smooth step, `3s^2 - 2s^3`, so the hand starts and stops
/// at every command; rotation by slerp with the same profile; the width
/// linearly), and the waypoint phases the success rules read.
#[derive(Clone, Debug, PartialEq)]
pub struct HandTrajectory {
    commands: Vec<HandCommand>,
    phases: Vec<Phase>,
}

/// How task waypoints become a hand trajectory.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MotionConfig {
    /// Mean TCP speed of a move, m/s.
    pub speed_m_s: f64,
    /// Mean TCP turning rate of a move, rad/s.
    pub turn_rad_s: f64,
    /// Shortest move, seconds.
    pub min_move_s: f64,
    /// Time for a gripper command that comes without a dwell, seconds.
    pub gripper_s: f64,
    /// A `Grasp { width_m }` commands the fingers to `width_m - squeeze_m`.
    /// The Franka Hand's grasp closes until it feels the object and then
    /// holds a force; in the simulation the fingers stop
    /// [`crate::PhysicsConfig::grip_squeeze_m`] past the width at which
    /// both pads meet the object ([`crate::SimWorld::step`]), so this
    /// margin only says how much too wide a width may be and still grip.
    /// Default 2 cm: a perceived width runs up to about 1.5 cm wide (the
    /// shipped model's tomato frames were 0.9 to 1.1 cm too wide in most
    /// of the trials a 6 mm margin dropped); exact widths grip as before,
    /// since the pads stop at the object either way.
    pub squeeze_m: f64,
    /// Clearance of a transfer (a `Motion::Joint` waypoint) above the
    /// higher of its two ends: the hand rises, moves level and descends,
    /// as a collision-aware planner over a table top would.
    pub transfer_clearance_m: f64,
}

impl Default for MotionConfig {
    fn default() -> Self {
        MotionConfig {
            speed_m_s: 0.2,
            turn_rad_s: 1.0,
            min_move_s: 0.3,
            gripper_s: 0.5,
            squeeze_m: 0.02,
            transfer_clearance_m: 0.0,
        }
    }
}

impl MotionConfig {
    /// Checks the ranges.
    ///
    /// # Errors
    /// [`SimError::InvalidParameter`] naming the field.
    pub fn validate(&self) -> Result<()> {
        check_fields(&[
            ("speed_m_s", self.speed_m_s, 1e-3, 5.0),
            ("turn_rad_s", self.turn_rad_s, 1e-3, 20.0),
            ("min_move_s", self.min_move_s, 0.0, 10.0),
            ("gripper_s", self.gripper_s, 0.0, 10.0),
            ("squeeze_m", self.squeeze_m, 0.0, 0.05),
            ("transfer_clearance_m", self.transfer_clearance_m, 0.0, 1.0),
        ])
    }
}

fn smooth(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s * s * (3.0 - 2.0 * s)
}

fn pose_finite(p: &Isometry3<f64>) -> bool {
    p.translation.vector.iter().all(|v| v.is_finite())
        && p.rotation.coords.iter().all(|v| v.is_finite())
}

impl HandTrajectory {
    /// A trajectory from commands (times non-decreasing, from 0 or later)
    /// and phases.
    ///
    /// # Errors
    /// [`SimError::NonFinite`] for a NaN or infinite time, pose or width;
    /// [`SimError::InvalidTrajectory`] for no commands, times going back, or
    /// a width outside `0..=0.08` m.
    pub fn new(commands: Vec<HandCommand>, phases: Vec<Phase>) -> Result<Self> {
        if commands.is_empty() {
            return Err(SimError::InvalidTrajectory("no commands".into()));
        }
        let mut last = 0.0;
        for (index, c) in commands.iter().enumerate() {
            if !c.t_s.is_finite() {
                return Err(SimError::NonFinite {
                    index,
                    what: "time",
                });
            }
            if !pose_finite(&c.tcp) {
                return Err(SimError::NonFinite {
                    index,
                    what: "pose",
                });
            }
            if !c.width_m.is_finite() {
                return Err(SimError::NonFinite {
                    index,
                    what: "width",
                });
            }
            if c.t_s < last || c.t_s < 0.0 {
                return Err(SimError::InvalidTrajectory(format!(
                    "command {index} at {} s comes before {last} s",
                    c.t_s
                )));
            }
            if !(0.0..=FRANKA_HAND_MAX_WIDTH_M + 1e-9).contains(&c.width_m) {
                return Err(SimError::InvalidTrajectory(format!(
                    "command {index} opens the hand to {} m (0..=0.08)",
                    c.width_m
                )));
            }
            last = c.t_s;
        }
        Ok(HandTrajectory { commands, phases })
    }

    /// The commands.
    pub fn commands(&self) -> &[HandCommand] {
        &self.commands
    }

    /// The waypoint phases.
    pub fn phases(&self) -> &[Phase] {
        &self.phases
    }

    /// The first phase of this name.
    pub fn phase(&self, name: &str) -> Option<&Phase> {
        self.phases.iter().find(|p| p.name == name)
    }

    /// The last command's time, seconds.
    pub fn duration_s(&self) -> f64 {
        self.commands.last().map_or(0.0, |c| c.t_s)
    }

    /// The TCP pose and width at `t_s` (held before the first and after
    /// the last command).
    pub fn sample(&self, t_s: f64) -> (Isometry3<f64>, f64) {
        let first = &self.commands[0];
        if t_s.is_nan() || t_s <= first.t_s {
            return (first.tcp, first.width_m);
        }
        let k = self.commands.partition_point(|c| c.t_s <= t_s);
        if k >= self.commands.len() {
            let c = self.commands[self.commands.len() - 1];
            return (c.tcp, c.width_m);
        }
        let (a, b) = (&self.commands[k - 1], &self.commands[k]);
        let span = b.t_s - a.t_s;
        let s = if span > 0.0 {
            (t_s - a.t_s) / span
        } else {
            1.0
        };
        let e = smooth(s);
        let p = a.tcp.translation.vector.lerp(&b.tcp.translation.vector, e);
        let r = a
            .tcp
            .rotation
            .try_slerp(&b.tcp.rotation, e, 1e-9)
            .unwrap_or(if e < 0.5 {
                a.tcp.rotation
            } else {
                b.tcp.rotation
            });
        let w = a.width_m + (b.width_m - a.width_m) * s;
        (Isometry3::from_parts(Translation3::from(p), r), w)
    }

    /// The hand's path through affkp-franka's task waypoints
    /// ([`affkp_franka::task_waypoints`]) from `start` at opening
    /// `start_width_m`: straight moves (`Motion::Linear`), transfers that
    /// rise, move level and descend (`Motion::Joint`), gripper commands
    /// executed on arrival over the waypoint's dwell (or
    /// [`MotionConfig::gripper_s`]), then the dwell.
    ///
    /// # Errors
    /// As [`HandTrajectory::new`]; [`SimError::InvalidParameter`] for a bad
    /// config.
    pub fn from_waypoints(
        start: &Isometry3<f64>,
        start_width_m: f64,
        waypoints: &[TcpWaypoint],
        cfg: &MotionConfig,
    ) -> Result<Self> {
        cfg.validate()?;
        let mut commands = vec![HandCommand {
            t_s: 0.0,
            tcp: *start,
            width_m: start_width_m,
        }];
        let mut phases = Vec::new();
        let (mut t, mut at, mut width) = (0.0, *start, start_width_m);
        let go = |commands: &mut Vec<HandCommand>,
                  to: Isometry3<f64>,
                  t: &mut f64,
                  at: &mut Isometry3<f64>,
                  width: f64| {
            let d = (to.translation.vector - at.translation.vector).norm();
            let a = at.rotation.angle_to(&to.rotation);
            let dt = (d / cfg.speed_m_s)
                .max(a / cfg.turn_rad_s)
                .max(cfg.min_move_s);
            *t += if dt.is_finite() { dt } else { cfg.min_move_s };
            *at = to;
            commands.push(HandCommand {
                t_s: *t,
                tcp: to,
                width_m: width,
            });
        };
        for w in waypoints {
            if w.motion == Motion::Joint {
                let (from, to) = (at.translation.vector, w.pose.translation.vector);
                let z = from.z.max(to.z) + cfg.transfer_clearance_m;
                if z > from.z + 1e-4 {
                    let up =
                        Isometry3::from_parts(Translation3::new(from.x, from.y, z), at.rotation);
                    go(&mut commands, up, &mut t, &mut at, width);
                }
                if z > to.z + 1e-4 {
                    let over =
                        Isometry3::from_parts(Translation3::new(to.x, to.y, z), w.pose.rotation);
                    go(&mut commands, over, &mut t, &mut at, width);
                }
            }
            go(&mut commands, w.pose, &mut t, &mut at, width);
            let arrive = t;
            let hold = w.dwell_s.max(0.0);
            if let Some(g) = w.gripper {
                let target = match g {
                    Gripper::Open { width_m } => width_m,
                    Gripper::Grasp { width_m } => width_m - cfg.squeeze_m,
                }
                .clamp(0.0, FRANKA_HAND_MAX_WIDTH_M);
                let dt = if hold > 0.0 { hold } else { cfg.gripper_s };
                width = target;
                t += dt;
                commands.push(HandCommand {
                    t_s: t,
                    tcp: at,
                    width_m: width,
                });
            } else if hold > 0.0 {
                t += hold;
                commands.push(HandCommand {
                    t_s: t,
                    tcp: at,
                    width_m: width,
                });
            }
            phases.push(Phase {
                name: w.name,
                arrive_s: arrive,
                leave_s: t,
            });
        }
        HandTrajectory::new(commands, phases)
    }

    /// The hand's path along a planned joint trajectory (affkp-franka's
    /// [`Plan`]): the TCP by forward kinematics every `period_s`, the
    /// gripper commands of [`Plan::gripper_events`] executed over the
    /// waypoint's dwell (or [`MotionConfig::gripper_s`]) from its arrival,
    /// starting open at `start_width_m`.
    ///
    /// # Errors
    /// As [`HandTrajectory::new`]; [`SimError::InvalidParameter`] for a
    /// period outside `[1e-3, 1]` s.
    pub fn from_plan(
        robot: &Robot,
        plan: &Plan,
        start_width_m: f64,
        period_s: f64,
        cfg: &MotionConfig,
    ) -> Result<Self> {
        cfg.validate()?;
        if !(period_s.is_finite() && (1e-3..=1.0).contains(&period_s)) {
            return Err(SimError::InvalidParameter {
                name: "period_s",
                value: period_s,
                expected: "within [0.001, 1] s",
            });
        }
        let times = plan.trajectory.waypoint_times();
        let mut phases = Vec::new();
        let mut events = Vec::new();
        for (i, w) in plan.waypoints.iter().enumerate() {
            let arrive = times.get(i + 1).copied().unwrap_or(0.0);
            let hold = w.waypoint.dwell_s.max(0.0);
            phases.push(Phase {
                name: w.waypoint.name,
                arrive_s: arrive,
                leave_s: arrive + hold,
            });
            if let Some(g) = w.waypoint.gripper {
                let target = match g {
                    Gripper::Open { width_m } => width_m,
                    Gripper::Grasp { width_m } => width_m - cfg.squeeze_m,
                };
                let dt = if hold > 0.0 { hold } else { cfg.gripper_s };
                events.push((arrive, dt, target.clamp(0.0, FRANKA_HAND_MAX_WIDTH_M)));
            }
        }
        let width_at = |t: f64| {
            let mut w = start_width_m;
            for &(t0, dt, target) in &events {
                if t >= t0 + dt {
                    w = target;
                } else if t > t0 {
                    w += (target - w) * (t - t0) / dt;
                }
            }
            w
        };
        let duration = plan.trajectory.duration();
        let n = ((duration / period_s).ceil() as usize)
            .min(affkp_franka::MAX_TRAJECTORY_SAMPLES as usize);
        let commands = (0..=n)
            .map(|k| {
                let t = (k as f64 * period_s).min(duration);
                let q = plan.trajectory.sample(t).q;
                HandCommand {
                    t_s: t,
                    tcp: robot.fk(&q, EndFrame::Tcp),
                    width_m: width_at(t),
                }
            })
            .collect();
        HandTrajectory::new(commands, phases)
    }
}

/// A TCP pose from above at `p`, fingers closing along `closing` (made
/// horizontal), for hand-written trajectories.
pub fn top_down_tcp(p: &Point3<f64>, closing: &Vector3<f64>) -> Isometry3<f64> {
    let z = -Vector3::z();
    let y = Vector3::new(closing.x, closing.y, 0.0)
        .try_normalize(1e-12)
        .unwrap_or(Vector3::y());
    let x = y.cross(&z);
    let r = nalgebra::Rotation3::from_basis_unchecked(&[x, y, z]);
    Isometry3::from_parts(
        Translation3::from(p.coords),
        UnitQuaternion::from_rotation_matrix(&r),
    )
}
