//! The robot's surroundings as points, and the collision checks of a
//! posture and of a straight joint motion against them and against the arm
//! itself.
//!
//! A [`Scene`] holds three kinds of obstacle, all in the robot base frame
//! (metres):
//!
//! - obstacle points (a k-d tree built once in [`Scene::new`]): nothing of
//!   the robot may come within the safety margin of them;
//! - object points ([`Scene::with_object`]): the object to be grasped, which
//!   the fingers may touch (they open around it and close on it); every
//!   other body keeps the margin, and once the object is in the hand
//!   ([`HandState::holding`]) its points, left behind where it stood, are
//!   no longer checked;
//! - an optional table plane ([`Scene::with_table`]), which takes the
//!   cloud's table points out of the obstacles: links 2 and up keep the
//!   margin above it, links 0 and 1 stand on it, and the fingers may touch
//!   it only where [`HandState::fingertips_on_table`] says so (the motions
//!   into and out of a grasp).
//!
//! The carried object itself is not modelled.

use kiddo::{ImmutableKdTree, SquaredEuclidean};
use nalgebra::Point3;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::sync::Arc;

use crate::collision::{Capsule, CollisionModel, Link, segment_distance};
use crate::error::{FrankaError, Result};
use crate::limits::Joints;
use crate::robot::Robot;
use crate::task::FRANKA_HAND_MAX_WIDTH_M;

/// Margins of a [`Scene`] (metres).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SceneConfig {
    /// Least distance between any body and an obstacle point, an object
    /// point (bodies other than the fingers) or the table.
    pub margin_m: f64,
    /// Least distance between two bodies of the robot that are checked
    /// against each other.
    pub self_margin_m: f64,
    /// Cloud points up to this height above a declared table (and every
    /// point below it) are the table itself and leave the obstacles.
    pub table_tolerance_m: f64,
}

impl Default for SceneConfig {
    fn default() -> Self {
        Self {
            margin_m: 0.01,
            self_margin_m: 0.0,
            table_tolerance_m: 0.01,
        }
    }
}

impl SceneConfig {
    /// Checks that every margin is finite and in [0, 0.5] m.
    ///
    /// # Errors
    /// [`FrankaError::InvalidParameter`] naming the field.
    pub fn validate(&self) -> Result<()> {
        for (name, v) in [
            ("margin_m", self.margin_m),
            ("self_margin_m", self.self_margin_m),
            ("table_tolerance_m", self.table_tolerance_m),
        ] {
            if !(v.is_finite() && (0.0..=0.5).contains(&v)) {
                return Err(FrankaError::InvalidParameter {
                    name,
                    value: v,
                    reason: "must be in [0, 0.5] m",
                });
            }
        }
        Ok(())
    }
}

/// Points with a k-d tree (none when empty).
#[derive(Clone, Default)]
struct PointSet {
    points: Vec<Point3<f64>>,
    // Shared: a cloned scene keeps the one tree.
    tree: Option<Arc<ImmutableKdTree<f64, 3>>>,
    // Bounding box of the points.
    lo: [f64; 3],
    hi: [f64; 3],
}

impl fmt::Debug for PointSet {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "PointSet({} points)", self.points.len())
    }
}

impl PointSet {
    fn new(points: Vec<Point3<f64>>) -> Result<Self> {
        let tree = if points.is_empty() {
            None
        } else {
            let raw: Vec<[f64; 3]> = points.iter().map(|p| [p.x, p.y, p.z]).collect();
            Some(Arc::new(ImmutableKdTree::new_from_slice(&raw).map_err(
                |_| FrankaError::InvalidParameter {
                    name: "scene points",
                    value: points.len() as f64,
                    reason: "the k-d tree could not be built",
                },
            )?))
        };
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for p in &points {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        Ok(Self {
            points,
            tree,
            lo,
            hi,
        })
    }

    /// The deepest point inside `capsule` grown by `margin`: `(index, depth)`.
    #[inline]
    fn deepest(&self, c: &Capsule, margin: f64) -> Option<(usize, f64)> {
        let tree = self.tree.as_ref()?;
        let reach = c.radius_m + margin;
        let mid = nalgebra::center(&c.a, &c.b);
        let ball = (c.b - c.a).norm() * 0.5 + reach;
        // The cloud's bounding box clears a capsule far from every point
        // (most of the arm above a table) without a tree query.
        for k in 0..3 {
            if c.a[k].min(c.b[k]) - reach > self.hi[k] || c.a[k].max(c.b[k]) + reach < self.lo[k] {
                return None;
            }
        }
        let mut best: Option<(usize, f64)> = None;
        tree.query(&[mid.x, mid.y, mid.z])
            .within::<SquaredEuclidean<f64>>(ball * ball)
            .unsorted()
            .visit(|it| {
                let i = it.item as usize;
                let depth = reach - c.axis_distance(&self.points[i]);
                if depth > 0.0 && best.is_none_or(|(_, d)| depth > d) {
                    best = Some((i, depth));
                }
            });
        best
    }
}

/// What a body hit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", tag = "kind")]
pub enum Obstacle {
    /// An obstacle point of the scene.
    Point {
        /// Its index among the obstacle points ([`Scene::obstacle_points`]).
        index: usize,
        /// Where it is (base frame, m).
        point: Point3<f64>,
    },
    /// A point of the object to be grasped, hit by a body other than a finger.
    Object {
        /// Its index among the object points ([`Scene::object_points`]).
        index: usize,
        /// Where it is (base frame, m).
        point: Point3<f64>,
    },
    /// The table plane.
    Table {
        /// Its height (base z, m).
        height_m: f64,
    },
    /// Another body of the robot (self-collision).
    Body {
        /// Its link.
        link: Link,
        /// Its name.
        name: &'static str,
    },
}

/// A collision: which body, what it hit, and how deep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Contact {
    /// The link of the colliding body.
    pub link: Link,
    /// The body's name (e.g. `link5 forearm`).
    pub body: &'static str,
    /// What it hit.
    pub obstacle: Obstacle,
    /// How far it reaches into the obstacle's margin (m, > 0): the margin
    /// plus the radius minus the distance to the body's axis.
    pub depth_m: f64,
}

impl fmt::Display for Contact {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} ", self.body)?;
        match &self.obstacle {
            Obstacle::Point { index, point } => write!(
                f,
                "hits scene point {index} at ({:.3}, {:.3}, {:.3})",
                point.x, point.y, point.z
            )?,
            Obstacle::Object { index, point } => write!(
                f,
                "hits object point {index} at ({:.3}, {:.3}, {:.3})",
                point.x, point.y, point.z
            )?,
            Obstacle::Table { height_m } => write!(f, "hits the table at z = {height_m:.3}")?,
            Obstacle::Body { name, .. } => write!(f, "hits {name}")?,
        }
        write!(f, " ({:.1} mm deep, margin included)", self.depth_m * 1e3)
    }
}

/// The gripper during a check: its opening and what it may touch.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HandState {
    /// Distance between the fingers (m), in [0, 0.08].
    pub width_m: f64,
    /// The object is in the hand: its scene points are not checked.
    pub holding: bool,
    /// The fingers may touch the table (the motions into and out of a grasp).
    pub fingertips_on_table: bool,
}

impl Default for HandState {
    /// Fully open, empty, off the table.
    fn default() -> Self {
        Self {
            width_m: FRANKA_HAND_MAX_WIDTH_M,
            holding: false,
            fingertips_on_table: false,
        }
    }
}

impl HandState {
    /// An empty hand open to `width_m`.
    pub fn open(width_m: f64) -> Self {
        Self {
            width_m,
            ..Self::default()
        }
    }

    fn check(&self) -> Result<()> {
        if !(self.width_m.is_finite() && (0.0..=FRANKA_HAND_MAX_WIDTH_M).contains(&self.width_m)) {
            return Err(FrankaError::InvalidParameter {
                name: "width_m",
                value: self.width_m,
                reason: "the Franka Hand opens 0 to 0.08 m",
            });
        }
        Ok(())
    }
}

/// Least radius of the object around a wrap-grasp frame's origin
/// ([`grasped_object_radius_m`]), metres: the frame sits on the body's
/// side facing the camera, at mid-height, and a cup up to 10 cm tall
/// reaches its far rim from there.
pub const WRAP_OBJECT_RADIUS_M: f64 = 0.11;

/// Whether a frame of affordance `a` is one the hand takes an object by
/// (grasp, wrap-grasp): its object's points are allowed contacts.
pub fn takes_an_object(a: affkp_core::Affordance) -> bool {
    matches!(
        a,
        affkp_core::Affordance::Grasp | affkp_core::Affordance::WrapGrasp
    )
}

/// The radius around a grasp or wrap-grasp frame's origin whose cloud
/// points belong to the object the hand takes (allowed finger and palm
/// contacts): half the frame's width plus 4 cm (a cup's rim above its
/// mid-height), at least 8 cm (8 cm without a width), and at least
/// [`WRAP_OBJECT_RADIUS_M`] for a wrap-grasp frame.
pub fn grasped_object_radius_m(f: &affkp_frames::AffordanceFrame) -> f64 {
    let r = f
        .width_m
        .filter(|w| w.is_finite())
        .map_or(0.08, |w| (0.5 * w + 0.04).clamp(0.08, 1.0));
    if f.affordance == affkp_core::Affordance::WrapGrasp {
        r.max(WRAP_OBJECT_RADIUS_M)
    } else {
        r
    }
}

/// Most points a scene may hold (affkp-core's cloud limit).
pub const MAX_SCENE_POINTS: usize = affkp_core::MAX_CLOUD_POINTS;

/// Obstacles in the robot base frame and the robot's collision model (see
/// the [module docs](crate::scene)).
#[derive(Debug, Clone)]
pub struct Scene {
    config: SceneConfig,
    model: CollisionModel,
    obstacles: PointSet,
    object: PointSet,
    table_m: Option<f64>,
}

impl Scene {
    /// A scene of obstacle points (base frame, m) with the Panda's model;
    /// builds the k-d tree once. An empty slice is free space.
    ///
    /// # Errors
    /// [`FrankaError::NonFinite`] for a NaN or infinite coordinate,
    /// [`FrankaError::InvalidParameter`] for a bad config or more than
    /// [`MAX_SCENE_POINTS`] points.
    pub fn new(points: &[Point3<f64>], config: SceneConfig) -> Result<Self> {
        config.validate()?;
        if points.len() > MAX_SCENE_POINTS {
            return Err(FrankaError::InvalidParameter {
                name: "scene points",
                value: points.len() as f64,
                reason: "more than affkp-core's MAX_CLOUD_POINTS",
            });
        }
        for p in points {
            for v in [p.x, p.y, p.z] {
                crate::error::check_finite("scene point coordinate", v)?;
            }
        }
        Ok(Self {
            config,
            model: CollisionModel::panda(),
            obstacles: PointSet::new(points.to_vec())?,
            object: PointSet::new(Vec::new())?,
            table_m: None,
        })
    }

    /// A scene with no obstacles.
    pub fn empty() -> Self {
        Self {
            config: SceneConfig::default(),
            model: CollisionModel::panda(),
            obstacles: PointSet::default(),
            object: PointSet::default(),
            table_m: None,
        }
    }

    /// Declares the object that `frame` (a grasp or wrap-grasp frame)
    /// takes: the points within [`grasped_object_radius_m`] of its origin.
    ///
    /// # Errors
    /// As [`Scene::with_object`].
    pub fn with_grasped(self, frame: &affkp_frames::AffordanceFrame) -> Result<Self> {
        self.with_object(&frame.origin(), grasped_object_radius_m(frame))
    }

    /// Declares the objects of every grasp and wrap-grasp frame in
    /// `frames` ([`Scene::with_grasped`] each; other frames are left
    /// alone): the scene a task's plan is checked against, whichever of
    /// the perceived objects it takes.
    ///
    /// # Errors
    /// As [`Scene::with_object`].
    pub fn with_grasped_frames(mut self, frames: &[affkp_frames::AffordanceFrame]) -> Result<Self> {
        for f in frames.iter().filter(|f| takes_an_object(f.affordance)) {
            self = self.with_grasped(f)?;
        }
        Ok(self)
    }

    /// Declares the object to be grasped: the obstacle points within
    /// `radius_m` of `center` move to the object points, which the fingers
    /// may touch. Can be called once per object.
    ///
    /// # Errors
    /// [`FrankaError::NonFinite`] / [`FrankaError::InvalidParameter`] for a
    /// non-finite centre or a radius outside [0, 1] m.
    pub fn with_object(self, center: &Point3<f64>, radius_m: f64) -> Result<Self> {
        for v in [center.x, center.y, center.z] {
            crate::error::check_finite("object centre", v)?;
        }
        if !(radius_m.is_finite() && (0.0..=1.0).contains(&radius_m)) {
            return Err(FrankaError::InvalidParameter {
                name: "radius_m",
                value: radius_m,
                reason: "must be in [0, 1] m",
            });
        }
        let r2 = radius_m * radius_m;
        self.split(|p| (p - center).norm_squared() <= r2, false)
    }

    /// Declares a horizontal table at base height `height_m`: cloud points
    /// at or below `height_m + table_tolerance_m` leave the obstacles (they
    /// are the table) and the plane is checked exactly.
    ///
    /// # Errors
    /// [`FrankaError::NonFinite`] for a non-finite height,
    /// [`FrankaError::InvalidParameter`] for one more than 2 m from the base.
    pub fn with_table(mut self, height_m: f64) -> Result<Self> {
        crate::error::check_finite("table height", height_m)?;
        if height_m.abs() > 2.0 {
            return Err(FrankaError::InvalidParameter {
                name: "height_m",
                value: height_m,
                reason: "a table within 2 m of the base",
            });
        }
        let top = height_m + self.config.table_tolerance_m;
        self.table_m = Some(height_m);
        self.split(|p| p.z <= top, true)
    }

    /// Moves the obstacle points that satisfy `take` to the object
    /// (`drop == false`) or discards them.
    fn split(mut self, take: impl Fn(&Point3<f64>) -> bool, drop: bool) -> Result<Self> {
        let (taken, kept): (Vec<_>, Vec<_>) = std::mem::take(&mut self.obstacles.points)
            .into_iter()
            .partition(|p| take(p));
        if !drop && !taken.is_empty() {
            let mut object = std::mem::take(&mut self.object.points);
            object.extend(taken);
            self.object = PointSet::new(object)?;
        }
        if drop {
            let object: Vec<_> = std::mem::take(&mut self.object.points)
                .into_iter()
                .filter(|p| !take(p))
                .collect();
            self.object = PointSet::new(object)?;
        }
        self.obstacles = PointSet::new(kept)?;
        Ok(self)
    }

    /// The margins.
    pub fn config(&self) -> &SceneConfig {
        &self.config
    }

    /// The robot's collision model.
    pub fn model(&self) -> &CollisionModel {
        &self.model
    }

    /// The obstacle points (base frame, m).
    pub fn obstacle_points(&self) -> &[Point3<f64>] {
        &self.obstacles.points
    }

    /// The object points (base frame, m).
    pub fn object_points(&self) -> &[Point3<f64>] {
        &self.object.points
    }

    /// The table's height, when declared (base z, m).
    pub fn table_height_m(&self) -> Option<f64> {
        self.table_m
    }

    /// The first contact of the robot at `q` (see [`collides`]), with the
    /// capsules placed into `buf`.
    pub(crate) fn first_contact(
        &self,
        robot: &Robot,
        q: &Joints,
        hand: &HandState,
        buf: &mut Vec<Capsule>,
    ) -> Option<Contact> {
        self.model.place(robot, q, hand.width_m, buf);
        let bodies = self.model.bodies();
        let margin = self.config.margin_m;
        for (body, c) in bodies.iter().zip(buf.iter()) {
            if body.link == Link::Base {
                continue;
            }
            let contact = |obstacle, depth_m| Contact {
                link: body.link,
                body: body.name,
                obstacle,
                depth_m,
            };
            if let Some((index, depth)) = self.obstacles.deepest(c, margin) {
                let point = self.obstacles.points[index];
                return Some(contact(Obstacle::Point { index, point }, depth));
            }
            if !hand.holding
                && !body.link.is_hand()
                && let Some((index, depth)) = self.object.deepest(c, margin)
            {
                let point = self.object.points[index];
                return Some(contact(Obstacle::Object { index, point }, depth));
            }
            if let Some(height_m) = self.table_m
                && body.link != Link::Arm(1)
                && !(body.link.is_finger() && hand.fingertips_on_table)
            {
                let depth = height_m + margin + c.radius_m - c.a.z.min(c.b.z);
                if depth > 0.0 {
                    return Some(contact(Obstacle::Table { height_m }, depth));
                }
            }
        }
        let self_margin = self.config.self_margin_m;
        for &(i, j) in self.model.self_pairs() {
            let (a, b) = (&buf[i], &buf[j]);
            let reach = a.radius_m + b.radius_m + self_margin;
            let depth = reach - segment_distance(&a.a, &a.b, &b.a, &b.b);
            if depth > 0.0 {
                return Some(Contact {
                    link: bodies[i].link,
                    body: bodies[i].name,
                    obstacle: Obstacle::Body {
                        link: bodies[j].link,
                        name: bodies[j].name,
                    },
                    depth_m: depth,
                });
            }
        }
        None
    }
}

/// Whether the robot at `q`, with the gripper in `hand`'s state, collides
/// with `scene` or with itself; the first contact found. Bodies are checked
/// in chain order (base to fingers), each against the obstacle points, the
/// object points and the table, reporting the deepest point of the first
/// body that reaches into a margin; then the self-collision pairs in the
/// order of [`CollisionModel::self_pairs`].
///
/// # Errors
/// [`FrankaError::NonFinite`] for a non-finite joint,
/// [`FrankaError::InvalidParameter`] for a width outside [0, 0.08] m.
/// Joints outside the limits are checked as they are.
pub fn collides(
    robot: &Robot,
    q: &Joints,
    hand: &HandState,
    scene: &Scene,
) -> Result<Option<Contact>> {
    for &v in q {
        crate::error::check_finite("joint angle", v)?;
    }
    hand.check()?;
    let mut buf = Vec::with_capacity(scene.model.bodies().len());
    Ok(scene.first_contact(robot, q, hand, &mut buf))
}

/// A contact on a straight joint motion.
#[derive(Debug, Clone, PartialEq)]
pub struct PathContact {
    /// Where along the motion, in [0, 1] (0 at `q_a`).
    pub s: f64,
    /// The joints there.
    pub q: Joints,
    /// The contact.
    pub contact: Contact,
}

/// Most configurations [`check_path`] checks on one motion.
pub const MAX_PATH_CHECKS: usize = 1_000_000;

/// Checks the straight joint motion from `q_a` to `q_b` at configurations
/// no joint of which moves more than `max_step_rad` from the last (both
/// ends included), returning the first contact from `q_a`.
///
/// # Errors
/// As [`collides`]; [`FrankaError::InvalidParameter`] for a step that is
/// not finite and positive or needs more than [`MAX_PATH_CHECKS`] checks.
pub fn check_path(
    robot: &Robot,
    q_a: &Joints,
    q_b: &Joints,
    hand: &HandState,
    scene: &Scene,
    max_step_rad: f64,
) -> Result<Option<PathContact>> {
    for v in q_a.iter().chain(q_b) {
        crate::error::check_finite("joint angle", *v)?;
    }
    hand.check()?;
    let n = path_checks(q_a, q_b, max_step_rad)?;
    let mut buf = Vec::with_capacity(scene.model.bodies().len());
    Ok(scene.first_path_contact(robot, q_a, q_b, hand, n, &mut buf))
}

/// Number of steps of a checked motion.
pub(crate) fn path_checks(q_a: &Joints, q_b: &Joints, max_step_rad: f64) -> Result<usize> {
    if !(max_step_rad.is_finite() && max_step_rad > 0.0) {
        return Err(FrankaError::InvalidParameter {
            name: "max_step_rad",
            value: max_step_rad,
            reason: "must be finite and > 0",
        });
    }
    let longest = (0..7).map(|i| (q_b[i] - q_a[i]).abs()).fold(0.0, f64::max);
    let n = (longest / max_step_rad).ceil();
    if n.is_nan() || n >= MAX_PATH_CHECKS as f64 {
        return Err(FrankaError::InvalidParameter {
            name: "max_step_rad",
            value: max_step_rad,
            reason: "needs more than 1000000 checks on this motion",
        });
    }
    Ok((n as usize).max(1))
}

impl Scene {
    /// The first contact on the motion `q_a` to `q_b` in `n` equal steps.
    pub(crate) fn first_path_contact(
        &self,
        robot: &Robot,
        q_a: &Joints,
        q_b: &Joints,
        hand: &HandState,
        n: usize,
        buf: &mut Vec<Capsule>,
    ) -> Option<PathContact> {
        (0..=n).find_map(|k| {
            let s = k as f64 / n as f64;
            let q: Joints = std::array::from_fn(|i| q_a[i] + (q_b[i] - q_a[i]) * s);
            self.first_contact(robot, &q, hand, buf)
                .map(|contact| PathContact { s, q, contact })
        })
    }
}
