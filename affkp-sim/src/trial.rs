//! Running a trial and judging it by the task's success rule.
//!
//! # Success rules
//!
//! Measured on the simulated bodies (thresholds in [`SuccessRules`]):
//!
//! - **tomato**: after the trajectory and [`TrialConfig::settle_s`], the
//!   tomato's centre lies inside the bowl (closer to the bowl's axis than
//!   the rim's radius, below the rim, above the table top) and it is at
//!   rest (slower than `rest_speed_m_s`).
//! - **wrap**: when the hand arrives at `lift`, the cup is at least
//!   `min_lift_m` above where it stood; the hand then holds it for
//!   `hold_s`, and the cup's position in the hand's frame moves by at most
//!   `max_slip_m` over the hold.
//! - **cut**: the knife stays in the hand (from the lift to the end of the
//!   trajectory, the point of the handle that was at the TCP moves by at
//!   most `in_hand_m` in the hand's frame and the knife turns by at most
//!   `in_hand_rad` in it), and during the stroke (`cut-start` to
//!   `cut-end`) the edge's contact point enters the sausage and leaves it
//!   on the far side: it starts and ends outside, passes within half a
//!   radius of the sausage's axis, and its path through the sausage runs
//!   within `max_direction_rad` of the knife's cutting direction. Rapier
//!   has no fracture, so the blade passes through the sausage (their
//!   contact is disabled); the handle and the hand still collide with it.
//! - **scoop**: the spoon's bowl centre (the scoop region's centre) goes
//!   below the bowl's rim while inside its rim circle, and when the hand
//!   arrives at `leave` the spoon's bowl is above the rim again with the
//!   spoon in the hand (as for the knife, from the lift to `leave`).

use affkp_core::Affordance;
use affkp_data::{Convex, KeypointRule, Tool};
use affkp_franka::Task;
use nalgebra::{Isometry3, Point3, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{Result, SimError};
use crate::scene::{Role, TrialScene};
use crate::trajectory::HandTrajectory;
use crate::world::{PhysicsConfig, SimWorld, TABLE_TOP_XY_M};

/// Most simulation steps of one trial (at 240 Hz, about 7 minutes).
pub const MAX_STEPS: usize = 100_000;

/// The thresholds of the success rules (module docs).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SuccessRules {
    /// Least lift of the cup, metres.
    pub min_lift_m: f64,
    /// How long the lifted cup must be held, seconds.
    pub hold_s: f64,
    /// Most slip of the cup in the hand over the hold, metres.
    pub max_slip_m: f64,
    /// Most movement of a held tool's grasped point (the point at the TCP
    /// when the lift starts) in the hand, metres.
    pub in_hand_m: f64,
    /// Most turn of a held tool in the hand, radians.
    pub in_hand_rad: f64,
    /// Largest speed of a tomato at rest, m/s.
    pub rest_speed_m_s: f64,
    /// Largest angle between the edge's path and the cutting direction.
    pub max_direction_rad: f64,
}

impl Default for SuccessRules {
    fn default() -> Self {
        SuccessRules {
            min_lift_m: 0.10,
            hold_s: 2.0,
            max_slip_m: 0.01,
            in_hand_m: 0.02,
            in_hand_rad: 20f64.to_radians(),
            rest_speed_m_s: 0.02,
            max_direction_rad: 30f64.to_radians(),
        }
    }
}

/// Everything a trial needs besides the scene and the trajectory.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrialConfig {
    /// The physics.
    pub physics: PhysicsConfig,
    /// The success thresholds.
    pub rules: SuccessRules,
    /// Time simulated after the trajectory's end, seconds.
    pub settle_s: f64,
    /// How many snapshots to keep for a picture (evenly spaced, first and
    /// last included; 0 keeps none).
    pub snapshots: usize,
}

impl Default for TrialConfig {
    fn default() -> Self {
        TrialConfig {
            physics: PhysicsConfig::default(),
            rules: SuccessRules::default(),
            settle_s: 1.0,
            snapshots: 6,
        }
    }
}

/// The state of the world at one instant, for pictures.
#[derive(Clone, Debug, PartialEq)]
pub struct Snapshot {
    /// Time, seconds.
    pub t_s: f64,
    /// TCP pose, base frame.
    pub tcp: Isometry3<f64>,
    /// Finger opening, metres.
    pub width_m: f64,
    /// The objects' poses, in scene order.
    pub objects: Vec<Isometry3<f64>>,
}

/// The numbers a rule measured (metres, seconds, radians; `None` where the
/// task does not measure it).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TrialMetrics {
    /// wrap: the cup's lift when the hand arrived at `lift`.
    pub lift_m: Option<f64>,
    /// wrap: the cup's slip in the hand over the hold.
    pub slip_m: Option<f64>,
    /// cut, scoop: the held tool's grasped point's largest movement in the hand.
    pub in_hand_m: Option<f64>,
    /// cut, scoop: the held tool's largest turn in the hand.
    pub in_hand_rad: Option<f64>,
    /// tomato: the tomato's final distance from the bowl's axis.
    pub axis_distance_m: Option<f64>,
    /// tomato: final height above the rim (negative: inside); scoop: the
    /// deepest the spoon's bowl went below the rim (negative: below).
    pub above_rim_m: Option<f64>,
    /// tomato: final speed.
    pub speed_m_s: Option<f64>,
    /// cut: closest approach of the edge to the sausage's axis.
    pub edge_to_axis_m: Option<f64>,
    /// cut: angle between the edge's path and the cutting direction.
    pub direction_rad: Option<f64>,
}

/// The result of a trial.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TrialOutcome {
    /// The task.
    pub task: Task,
    /// Whether the task's rule held.
    pub success: bool,
    /// Why it failed (`None` on success).
    pub reason: Option<String>,
    /// What the rule measured.
    pub metrics: TrialMetrics,
    /// Steps simulated.
    pub steps: usize,
    /// Time simulated, seconds.
    pub sim_time_s: f64,
    /// Snapshots for a picture (not serialised).
    #[serde(skip)]
    pub snapshots: Vec<Snapshot>,
}

/// One recorded step.
struct Sample {
    t: f64,
    tcp: Isometry3<f64>,
    objects: Vec<Isometry3<f64>>,
}

struct Trace {
    samples: Vec<Sample>,
}

impl Trace {
    /// The sample at or just after `t`.
    fn at(&self, t: f64) -> &Sample {
        let k = self.samples.partition_point(|s| s.t < t - 1e-9);
        &self.samples[k.min(self.samples.len() - 1)]
    }

    fn between(&self, t0: f64, t1: f64) -> impl Iterator<Item = &Sample> {
        self.samples
            .iter()
            .filter(move |s| s.t >= t0 - 1e-9 && s.t <= t1 + 1e-9)
    }
}

fn scene_error(task: Task, reason: impl Into<String>) -> SimError {
    SimError::Scene {
        task: task.name(),
        reason: reason.into(),
    }
}

/// Runs `trajectory` in the world of `scene` and judges the outcome by
/// the task's rule (module docs). The same inputs give the same outcome
/// (rapier is deterministic on one thread).
///
/// # Errors
/// [`SimError::Scene`] when the scene lacks the task's objects (or their
/// regions); [`SimError::TooManySteps`] beyond [`MAX_STEPS`];
/// [`SimError::InvalidParameter`] for a bad config. A failed task is not
/// an error but an outcome with `success: false`.
pub fn run_trial(
    task: Task,
    scene: &TrialScene,
    trajectory: &HandTrajectory,
    cfg: &TrialConfig,
) -> Result<TrialOutcome> {
    cfg.physics.validate()?;
    if !(cfg.settle_s.is_finite() && (0.0..=60.0).contains(&cfg.settle_s)) {
        return Err(SimError::InvalidParameter {
            name: "settle_s",
            value: cfg.settle_s,
            expected: "within [0, 60] s",
        });
    }
    let rule = Rule::for_scene(task, scene)?;
    let dt = cfg.physics.dt_s;
    let total = trajectory.duration_s() + cfg.settle_s;
    let steps = (total / dt).ceil() as usize;
    if steps > MAX_STEPS {
        return Err(SimError::TooManySteps {
            steps,
            max: MAX_STEPS,
        });
    }
    let (tcp0, w0) = trajectory.sample(0.0);
    let mut world = SimWorld::new(scene, &tcp0, w0, &cfg.physics)?;
    let mut trace = Trace {
        samples: vec![Sample {
            t: 0.0,
            tcp: tcp0,
            objects: world.object_poses(),
        }],
    };
    let snap_every = if cfg.snapshots > 1 {
        steps.div_ceil(cfg.snapshots - 1).max(1)
    } else {
        usize::MAX
    };
    let mut snapshots = Vec::new();
    if cfg.snapshots > 0 {
        snapshots.push(Snapshot {
            t_s: 0.0,
            tcp: tcp0,
            width_m: w0,
            objects: world.object_poses(),
        });
    }
    let mut speeds = Vec::new();
    for k in 1..=steps {
        let t = k as f64 * dt;
        let (tcp, w) = trajectory.sample(t);
        world.step(&tcp, w);
        let objects = world.object_poses();
        if cfg.snapshots > 1 && (k % snap_every == 0 || k == steps) {
            snapshots.push(Snapshot {
                t_s: t,
                tcp,
                width_m: world.width_m(),
                objects: objects.clone(),
            });
        }
        trace.samples.push(Sample { t, tcp, objects });
        if k == steps {
            speeds = world.object_speeds();
        }
    }
    let (reason, metrics) = rule.judge(trajectory, &trace, &speeds, &cfg.rules);
    Ok(TrialOutcome {
        task,
        success: reason.is_none(),
        reason,
        metrics,
        steps,
        sim_time_s: steps as f64 * dt,
        snapshots,
    })
}

/// What a task's rule needs from the scene, in the objects' frames.
enum Rule {
    Tomato {
        held: usize,
        bowl: usize,
        center: Point3<f64>,
        rim: (Point3<f64>, f64),
    },
    Wrap {
        cup: usize,
    },
    Cut {
        knife: usize,
        sausage: usize,
        /// Edge contact point and spine point (knife frame).
        contact: Point3<f64>,
        spine: Point3<f64>,
        /// The sausage's capsule: pose (sausage frame), radius, half length.
        capsule: (Isometry3<f64>, f64, f64),
    },
    Scoop {
        spoon: usize,
        bowl: usize,
        center: Point3<f64>,
        rim: (Point3<f64>, f64),
    },
}

fn index_of(task: Task, scene: &TrialScene, role: Role) -> Result<usize> {
    scene
        .objects
        .iter()
        .position(|o| o.role == role)
        .ok_or_else(|| scene_error(task, format!("no {role:?} object")))
}

fn region_points(task: Task, tool: &Tool, a: Affordance) -> Result<Vec<KeypointRule>> {
    tool.regions
        .iter()
        .find(|r| r.affordance == a)
        .map(|r| r.keypoints.to_vec())
        .ok_or_else(|| {
            scene_error(
                task,
                format!("the {} has no {} region", tool.category, a.name()),
            )
        })
}

/// A bowl's rim: centre and radius from its contain region's kp3 (on the
/// rim, facing the camera), in the bowl's frame.
fn rim(task: Task, tool: &Tool) -> Result<(Point3<f64>, f64)> {
    let kp = region_points(task, tool, Affordance::Contain)?;
    match kp[2] {
        KeypointRule::Facing { center, radius, .. } => Ok((center, radius)),
        _ => Err(scene_error(
            task,
            "the bowl's rim keypoint is not a rim rule",
        )),
    }
}

fn fixed_point(task: Task, rule: &KeypointRule) -> Result<Point3<f64>> {
    match rule {
        KeypointRule::At(p) => Ok(*p),
        _ => Err(scene_error(task, "expected a fixed keypoint")),
    }
}

impl Rule {
    fn for_scene(task: Task, scene: &TrialScene) -> Result<Rule> {
        let held = index_of(task, scene, Role::Held)?;
        let tool = &scene.objects[held].tool;
        Ok(match task {
            Task::Tomato | Task::Scoop => {
                let bowl = index_of(task, scene, Role::Target)?;
                let rim = rim(task, &scene.objects[bowl].tool)?;
                if task == Task::Tomato {
                    let center = tool
                        .parts
                        .first()
                        .map(|p| Point3::from(p.outer.pose.translation.vector))
                        .ok_or_else(|| scene_error(task, "the tomato has no part"))?;
                    Rule::Tomato {
                        held,
                        bowl,
                        center,
                        rim,
                    }
                } else {
                    let kp = region_points(task, tool, Affordance::Scoop)?;
                    let mut c = Vector3::zeros();
                    for k in &kp {
                        c += fixed_point(task, k)?.coords / 4.0;
                    }
                    Rule::Scoop {
                        spoon: held,
                        bowl,
                        center: Point3::from(c),
                        rim,
                    }
                }
            }
            Task::Wrap => Rule::Wrap { cup: held },
            Task::Cut => {
                let sausage = index_of(task, scene, Role::Target)?;
                let kp = region_points(task, tool, Affordance::Cut)?;
                let (spine, contact) = (fixed_point(task, &kp[0])?, fixed_point(task, &kp[1])?);
                let capsule = scene.objects[sausage]
                    .tool
                    .parts
                    .iter()
                    .find_map(|p| match p.outer.shape {
                        Convex::Capsule {
                            radius,
                            half_length,
                        } => Some((p.outer.pose, radius, half_length)),
                        _ => None,
                    })
                    .ok_or_else(|| scene_error(task, "the sausage has no capsule part"))?;
                Rule::Cut {
                    knife: held,
                    sausage,
                    contact,
                    spine,
                    capsule,
                }
            }
        })
    }

    fn judge(
        &self,
        traj: &HandTrajectory,
        trace: &Trace,
        speeds: &[f64],
        rules: &SuccessRules,
    ) -> (Option<String>, TrialMetrics) {
        let mut m = TrialMetrics::default();
        let end = trace.samples.last().expect("a trace has its first sample");
        let phase = |name: &str| traj.phase(name).map(|p| (p.arrive_s, p.leave_s));
        // Largest movement of a tool point in the hand's frame over [t0, t1].
        let in_hand = |obj: usize, p: &Point3<f64>, t0: f64, t1: f64| {
            let rel = |s: &Sample| s.tcp.inverse() * (s.objects[obj] * p);
            let r0 = rel(trace.at(t0));
            trace
                .between(t0, t1)
                .map(|s| (rel(s) - r0).norm())
                .fold(0.0, f64::max)
        };
        let fail = |m: TrialMetrics, s: String| (Some(s), m);
        // The held tool's pose in the hand relative to the lift's start:
        // the grasped point's largest shift and the largest turn.
        let grip = |obj: usize, t0: f64, t1: f64| {
            let s0 = trace.at(t0);
            let rel0 = s0.tcp.inverse() * s0.objects[obj];
            let grasped = s0.objects[obj].inverse() * Point3::from(s0.tcp.translation.vector);
            trace.between(t0, t1).fold((0.0f64, 0.0f64), |(d, a), s| {
                let rel = s.tcp.inverse() * s.objects[obj];
                (
                    d.max((rel * grasped - rel0 * grasped).norm()),
                    a.max(rel.rotation.angle_to(&rel0.rotation)),
                )
            })
        };
        match *self {
            Rule::Tomato {
                held,
                bowl,
                center,
                rim: (rc, rr),
            } => {
                let world = end.objects[held] * center;
                // A tomato under the table top went over its edge, or
                // through the slab (a finger pressed it in, or it
                // tunnelled): not in the bowl, even where it lies below
                // the bowl's rim circle.
                if world.z < 0.0 {
                    let [[x0, x1], [y0, y1]] = TABLE_TOP_XY_M;
                    let over = (x0..=x1).contains(&world.x) && (y0..=y1).contains(&world.y);
                    return fail(
                        m,
                        format!(
                            "the tomato fell {} the table: its centre ended {:.1} cm below the table top",
                            if over { "through" } else { "off" },
                            -world.z * 100.0
                        ),
                    );
                }
                let c = end.objects[bowl].inverse() * world;
                let d = (c.x - rc.x).hypot(c.y - rc.y);
                let above = c.z - rc.z;
                let v = speeds.get(held).copied().unwrap_or(0.0);
                m.axis_distance_m = Some(d);
                m.above_rim_m = Some(above);
                m.speed_m_s = Some(v);
                if d >= rr {
                    return fail(
                        m,
                        format!(
                            "the tomato ended {:.1} cm from the bowl's axis, outside its rim (radius {:.1} cm)",
                            d * 100.0,
                            rr * 100.0
                        ),
                    );
                }
                if above >= 0.0 {
                    return fail(
                        m,
                        format!(
                            "the tomato ended {:.1} cm above the bowl's rim",
                            above * 100.0
                        ),
                    );
                }
                if v > rules.rest_speed_m_s {
                    return fail(m, format!("the tomato is still moving at {v:.3} m/s"));
                }
                (None, m)
            }
            Rule::Wrap { cup } => {
                let Some((arrive, leave)) = phase("lift") else {
                    return fail(m, "the trajectory has no lift".into());
                };
                let z0 = trace.samples[0].objects[cup].translation.vector.z;
                let lift = trace.at(arrive).objects[cup].translation.vector.z - z0;
                m.lift_m = Some(lift);
                if lift < rules.min_lift_m {
                    return fail(
                        m,
                        format!(
                            "the cup rose {:.1} cm, less than {:.0} cm",
                            lift * 100.0,
                            rules.min_lift_m * 100.0
                        ),
                    );
                }
                if leave - arrive < rules.hold_s - 1e-6 {
                    return fail(
                        m,
                        format!(
                            "the trajectory holds the cup {:.2} s, less than {} s",
                            leave - arrive,
                            rules.hold_s
                        ),
                    );
                }
                let slip = in_hand(cup, &Point3::origin(), arrive, arrive + rules.hold_s);
                m.slip_m = Some(slip);
                if slip > rules.max_slip_m {
                    return fail(
                        m,
                        format!(
                            "the cup slipped {:.1} cm in the hand during the hold",
                            slip * 100.0
                        ),
                    );
                }
                (None, m)
            }
            Rule::Cut {
                knife,
                sausage,
                contact,
                spine,
                capsule: (cap_pose, r, half),
            } => {
                let (Some((lifted, _)), Some((start, _)), Some((stop, _))) =
                    (phase("lift"), phase("cut-start"), phase("cut-end"))
                else {
                    return fail(m, "the trajectory has no lift, cut-start or cut-end".into());
                };
                let (slip, turn) = grip(knife, lifted, traj.duration_s());
                m.in_hand_m = Some(slip);
                m.in_hand_rad = Some(turn);
                if slip > rules.in_hand_m || turn > rules.in_hand_rad {
                    return fail(
                        m,
                        format!(
                            "the knife slipped {:.1} cm and turned {:.0} degrees in the hand",
                            slip * 100.0,
                            turn.to_degrees()
                        ),
                    );
                }
                // The edge point in the capsule's frame, and its distance to
                // the capsule's axis segment.
                let local = |s: &Sample| {
                    (s.objects[sausage] * cap_pose).inverse() * (s.objects[knife] * contact)
                };
                let dist =
                    |q: &Point3<f64>| (q - Point3::new(0.0, 0.0, q.z.clamp(-half, half))).norm();
                let track: Vec<(Point3<f64>, &Sample)> =
                    trace.between(start, stop).map(|s| (local(s), s)).collect();
                let closest = track
                    .iter()
                    .map(|(q, _)| dist(q))
                    .fold(f64::INFINITY, f64::min);
                m.edge_to_axis_m = Some(closest);
                let inside: Vec<usize> = (0..track.len())
                    .filter(|&i| dist(&track[i].0) < r)
                    .collect();
                let (Some(&first), Some(&last)) = (inside.first(), inside.last()) else {
                    return fail(
                        m,
                        format!(
                            "the edge missed the sausage (closest {:.1} cm from its axis, radius {:.1} cm)",
                            closest * 100.0,
                            r * 100.0
                        ),
                    );
                };
                let (starts, stops) = (first == 0, last + 1 >= track.len());
                if starts || stops {
                    let which = match (starts, stops) {
                        (true, true) => "starts and stops",
                        (true, false) => "starts",
                        _ => "stops",
                    };
                    return fail(
                        m,
                        format!("the edge did not pass through the sausage: it {which} inside it"),
                    );
                }
                if closest > r / 2.0 {
                    return fail(
                        m,
                        format!(
                            "the edge only grazed the sausage ({:.1} cm from its axis, radius {:.1} cm)",
                            closest * 100.0,
                            r * 100.0
                        ),
                    );
                }
                let (a, b) = (track[first].1, track[last].1);
                let path = b.objects[knife] * contact - a.objects[knife] * contact;
                let dir = a.objects[knife] * (contact - spine);
                let angle = path.angle(&dir);
                m.direction_rad = Some(angle);
                if angle.is_nan() || angle > rules.max_direction_rad {
                    return fail(
                        m,
                        format!(
                            "the edge crossed the sausage {:.0} degrees off the cutting direction",
                            angle.to_degrees()
                        ),
                    );
                }
                (None, m)
            }
            Rule::Scoop {
                spoon,
                bowl,
                center,
                rim: (rc, rr),
            } => {
                let (Some((lifted, _)), Some((leave, _))) = (phase("lift"), phase("leave")) else {
                    return fail(m, "the trajectory has no lift or leave".into());
                };
                let local = |s: &Sample| s.objects[bowl].inverse() * (s.objects[spoon] * center);
                let deepest = trace
                    .samples
                    .iter()
                    .map(local)
                    .filter(|q| (q.x - rc.x).hypot(q.y - rc.y) < rr)
                    .map(|q| q.z - rc.z)
                    .fold(f64::INFINITY, f64::min);
                m.above_rim_m = deepest.is_finite().then_some(deepest);
                let (slip, turn) = grip(spoon, lifted, leave);
                m.in_hand_m = Some(slip);
                m.in_hand_rad = Some(turn);
                if deepest.is_nan() || deepest >= 0.0 {
                    return fail(
                        m,
                        "the spoon's bowl never went below the bowl's rim inside it".into(),
                    );
                }
                if slip > rules.in_hand_m || turn > rules.in_hand_rad {
                    return fail(
                        m,
                        format!(
                            "the spoon slipped {:.1} cm and turned {:.0} degrees in the hand",
                            slip * 100.0,
                            turn.to_degrees()
                        ),
                    );
                }
                let out = local(trace.at(leave));
                if out.z <= rc.z {
                    return fail(m, "the spoon's bowl did not leave the bowl".into());
                }
                (None, m)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trajectory::MotionConfig;

    /// The tomato rule's verdict on a tomato (radius 3 cm) at rest at
    /// height `z` on the axis of a bowl standing at (0.5, 0, 0) with its
    /// rim 6 cm up, radius 8 cm.
    fn tomato_at(z: f64) -> Option<String> {
        tomato_at_xyz(0.5, 0.0, z)
    }

    /// As [`tomato_at`], the tomato's centre at `(x, y, z)`.
    fn tomato_at_xyz(x: f64, y: f64, z: f64) -> Option<String> {
        let rule = Rule::Tomato {
            held: 0,
            bowl: 1,
            center: Point3::origin(),
            rim: (Point3::new(0.0, 0.0, 0.06), 0.08),
        };
        let objects = vec![
            Isometry3::translation(x, y, z),
            Isometry3::translation(0.5, 0.0, 0.0),
        ];
        let trace = Trace {
            samples: vec![Sample {
                t: 0.0,
                tcp: Isometry3::identity(),
                objects,
            }],
        };
        let start = Isometry3::translation(0.3, 0.0, 0.4);
        let traj =
            HandTrajectory::from_waypoints(&start, 0.08, &[], &MotionConfig::default()).unwrap();
        rule.judge(&traj, &trace, &[0.0, 0.0], &SuccessRules::default())
            .0
    }

    #[test]
    fn a_tomato_in_the_bowl_succeeds_and_one_under_the_table_fell_through() {
        assert_eq!(tomato_at(0.035), None);
        assert!(tomato_at(0.09).unwrap().contains("above the bowl's rim"));
        // Straight under the bowl, inside its rim circle and below its rim:
        // only the table top tells it is not in the bowl.
        let r = tomato_at(-0.3).unwrap();
        assert!(
            r.contains("fell through the table") && r.contains("30.0 cm"),
            "{r}"
        );
        // Beyond the table top's edge (x up to 1.05 m, y up to 0.7 m): it
        // went over the edge.
        for (x, y) in [(1.2, 0.0), (0.5, -0.8), (-0.3, 0.0)] {
            let r = tomato_at_xyz(x, y, -2.0).unwrap();
            assert!(
                r.contains("fell off the table") && r.contains("200.0 cm"),
                "{r}"
            );
        }
        let r = tomato_at_xyz(1.0, 0.65, -0.01).unwrap();
        assert!(r.contains("fell through the table"), "{r}");
    }
}
