//! The rapier3d world of a trial: the table, the objects as rigid bodies
//! of their convex pieces, and the Franka Hand (palm and two fingers) as
//! kinematic bodies.
//!
//! Units are SI throughout; rapier computes in `f32`, the boundary converts
//! from and to our `f64` nalgebra poses (rapier 0.36's glam poses convert to
//! and from nalgebra 0.35).

use affkp_core::Affordance;
use affkp_data::ToolCategory;
use nalgebra::{Isometry3, Point3, Vector3};
use rapier3d::prelude::*;
use serde::{Deserialize, Serialize};

use crate::convex::{ConvexPiece, convex_pieces, y_to_z};
use crate::error::{Result, SimError, check_fields};
use crate::scene::TrialScene;

/// Thickness of the table slab, metres. Its top is the base frame's
/// z = 0 plane (the Panda stands on the table); it spans 1.2 m in x (from
/// -0.15 m to 1.05 m) and 1.4 m in y ([`TABLE_TOP_XY_M`]).
pub const TABLE_THICKNESS_M: f64 = 0.05;

/// The table top's extent in the base frame, metres: `[x_min, x_max]`,
/// `[y_min, y_max]`.
pub const TABLE_TOP_XY_M: [[f64; 2]; 2] = [[-0.15, 1.05], [-0.7, 0.7]];

pub use affkp_franka::{FINGER_CENTER_Z, FINGER_HALF, PALM_CENTER_Z, PALM_HALF};

/// Physical parameters of a trial.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PhysicsConfig {
    /// Time step, seconds.
    pub dt_s: f64,
    /// Solver iterations per step.
    pub solver_iterations: usize,
    /// Friction coefficient of the finger pads (rubber); the pads' is used
    /// against any object (the larger of the two coefficients).
    pub finger_friction: f64,
    /// Friction coefficient of the objects.
    pub object_friction: f64,
    /// Friction coefficient of the table.
    pub table_friction: f64,
    /// Natural frequency of the contacts' spring-like constraint, Hz
    /// (rapier's soft contacts; stiffer contacts squeeze harder).
    pub contact_frequency_hz: f64,
    /// Density of handles (wood, plastic), kg/m^3.
    pub handle_density: f64,
    /// Density of steel blades and spoon bowls, kg/m^3.
    pub steel_density: f64,
    /// Density of ceramic cups and bowls, kg/m^3.
    pub ceramic_density: f64,
    /// Density of food (tomato, sausage), kg/m^3.
    pub food_density: f64,
    /// How far past the width where both pads first touch an object a
    /// closing hand goes, metres (see [`SimWorld::step`]): the Franka
    /// Hand's grasp stops at the object and holds a force, and a kinematic
    /// pad grips by this overlap with the soft contact instead.
    pub grip_squeeze_m: f64,
}

impl Default for PhysicsConfig {
    fn default() -> Self {
        PhysicsConfig {
            dt_s: 1.0 / 240.0,
            solver_iterations: 8,
            finger_friction: 1.5,
            object_friction: 0.6,
            table_friction: 0.5,
            contact_frequency_hz: 120.0,
            handle_density: 900.0,
            steel_density: 7800.0,
            ceramic_density: 2300.0,
            food_density: 1000.0,
            grip_squeeze_m: 0.006,
        }
    }
}

impl PhysicsConfig {
    /// Checks the ranges.
    ///
    /// # Errors
    /// [`SimError::InvalidParameter`] naming the field.
    pub fn validate(&self) -> Result<()> {
        check_fields(&[
            ("dt_s", self.dt_s, 1e-4, 0.02),
            (
                "solver_iterations",
                self.solver_iterations as f64,
                1.0,
                100.0,
            ),
            ("finger_friction", self.finger_friction, 0.0, 5.0),
            ("object_friction", self.object_friction, 0.0, 5.0),
            ("table_friction", self.table_friction, 0.0, 5.0),
            (
                "contact_frequency_hz",
                self.contact_frequency_hz,
                1.0,
                1000.0,
            ),
            ("handle_density", self.handle_density, 1.0, 30_000.0),
            ("steel_density", self.steel_density, 1.0, 30_000.0),
            ("ceramic_density", self.ceramic_density, 1.0, 30_000.0),
            ("food_density", self.food_density, 1.0, 30_000.0),
            ("grip_squeeze_m", self.grip_squeeze_m, 0.0, 0.02),
        ])
    }

    fn density(&self, category: ToolCategory, label: Affordance) -> f64 {
        match category {
            ToolCategory::Tomato | ToolCategory::Sausage => self.food_density,
            ToolCategory::Cup | ToolCategory::Mug | ToolCategory::Bowl => self.ceramic_density,
            _ if label == Affordance::Grasp => self.handle_density,
            _ => self.steel_density,
        }
    }
}

pub(crate) fn to_pose(p: &Isometry3<f64>) -> Pose {
    Pose::from(p.cast::<f32>())
}

pub(crate) fn from_pose(p: &Pose) -> Isometry3<f64> {
    nalgebra::Isometry3::<f32>::from(*p).cast::<f64>()
}

fn vec3(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x as f32, v.y as f32, v.z as f32)
}

fn point(p: &Point3<f64>) -> Vector {
    vec3(&p.coords)
}

/// A rapier collider builder for a convex piece, in its body's frame.
fn collider(piece: &ConvexPiece) -> Option<ColliderBuilder> {
    let b = match piece {
        ConvexPiece::Cuboid { half, pose } => {
            ColliderBuilder::cuboid(half.x as f32, half.y as f32, half.z as f32)
                .position(to_pose(pose))
        }
        ConvexPiece::Capsule {
            radius,
            half_length,
            pose,
        } => {
            ColliderBuilder::capsule_z(*half_length as f32, *radius as f32).position(to_pose(pose))
        }
        ConvexPiece::Cylinder {
            radius,
            half_height,
            pose,
        } => {
            let p = pose * Isometry3::from_parts(Default::default(), y_to_z());
            ColliderBuilder::cylinder(*half_height as f32, *radius as f32).position(to_pose(&p))
        }
        ConvexPiece::Ball { radius, center } => {
            ColliderBuilder::ball(*radius as f32).translation(point(center))
        }
        ConvexPiece::Hull(points) => {
            let pts: Vec<Vector> = points.iter().map(point).collect();
            ColliderBuilder::convex_hull(&pts)?
        }
    };
    Some(b)
}

const OTHERS: Group = Group::GROUP_3;
const BLADES: Group = Group::GROUP_1;
const SAUSAGES: Group = Group::GROUP_2;

/// Physics hooks that change nothing; the hand's colliders ask for them so
/// that rapier computes their contacts afresh every step.
///
/// Rapier's contact recycling (on by default) keeps a collider pair's
/// contact points while the pair's relative pose drifts less than 5 cm, and
/// never recycles a pair with active hooks. A hand squeezing a handle moves
/// a few millimetres against it, so with recycling the pads' contacts stayed
/// where they first touched: a knife pitched 4 to 12 degrees and slid up to
/// 6 mm in the fingers during the lift, and 4 to 5 cut trials in 30 failed
/// with the ground truth. With fresh contacts all 90 trials of three seeds
/// held (and the other tasks' 270).
struct FreshHandContacts;

impl PhysicsHooks for FreshHandContacts {
    fn modify_solver_contacts(&self, _context: &mut ContactModificationContext) {}
}

/// A trial's physics world.
pub struct SimWorld {
    world: PhysicsWorld,
    objects: Vec<RigidBodyHandle>,
    palm: RigidBodyHandle,
    fingers: [RigidBodyHandle; 2],
    pads: [ColliderHandle; 2],
    grip_squeeze_m: f64,
    /// The last commanded opening.
    commanded_m: f64,
    /// Where a closing hand stopped on an object, until it opens again.
    stall_m: Option<f64>,
}

/// The palm's and the two fingers' poses for a TCP pose and opening.
pub fn hand_part_poses(tcp: &Isometry3<f64>, width_m: f64) -> [Isometry3<f64>; 3] {
    let off = width_m / 2.0 + FINGER_HALF[1];
    [
        tcp * Isometry3::translation(0.0, 0.0, PALM_CENTER_Z),
        tcp * Isometry3::translation(0.0, off, FINGER_CENTER_Z),
        tcp * Isometry3::translation(0.0, -off, FINGER_CENTER_Z),
    ]
}

impl SimWorld {
    /// Builds the world of `scene` with the hand at `tcp`, `width_m` open.
    ///
    /// Rapier has no fracture, so a knife's blade (its cut parts) does not
    /// collide with a sausage: the cut rule measures the edge's path
    /// through the sausage instead.
    ///
    /// # Errors
    /// [`SimError::EmptyShape`] for an object without a valid piece;
    /// [`SimError::InvalidParameter`] for a bad config.
    pub fn new(
        scene: &TrialScene,
        tcp: &Isometry3<f64>,
        width_m: f64,
        cfg: &PhysicsConfig,
    ) -> Result<Self> {
        cfg.validate()?;
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::new(0.0, 0.0, -9.81);
        world.integration_parameters.dt = cfg.dt_s as f32;
        world.integration_parameters.num_solver_iterations = cfg.solver_iterations;
        let f = cfg.contact_frequency_hz as f32;
        world
            .integration_parameters
            .contact_softness
            .natural_frequency = f;
        world
            .integration_parameters
            .static_contact_softness
            .natural_frequency = f.max(
            world
                .integration_parameters
                .static_contact_softness
                .natural_frequency,
        );
        let half = (0.5 * TABLE_THICKNESS_M) as f32;
        let [[x0, x1], [y0, y1]] = TABLE_TOP_XY_M;
        let table = world
            .bodies
            .insert(RigidBodyBuilder::fixed().translation(Vector::new(
                (0.5 * (x0 + x1)) as f32,
                (0.5 * (y0 + y1)) as f32,
                -half,
            )));
        world.colliders.insert_with_parent(
            ColliderBuilder::cuboid((0.5 * (x1 - x0)) as f32, (0.5 * (y1 - y0)) as f32, half)
                .friction(cfg.table_friction as f32),
            table,
            &mut world.bodies,
        );
        let mut objects = Vec::new();
        for (index, o) in scene.objects.iter().enumerate() {
            let body = world.bodies.insert(
                RigidBodyBuilder::dynamic()
                    .pose(to_pose(&o.base_from_tool))
                    .can_sleep(false)
                    .ccd_enabled(true),
            );
            let mut n = 0;
            for part in &o.tool.parts {
                let (member, filter) = match (o.tool.category, part.label) {
                    (ToolCategory::Knife | ToolCategory::Saw, Affordance::Cut) => {
                        (BLADES, Group::ALL ^ SAUSAGES)
                    }
                    (ToolCategory::Sausage, _) => (SAUSAGES, Group::ALL ^ BLADES),
                    _ => (OTHERS, Group::ALL),
                };
                let density = cfg.density(o.tool.category, part.label) as f32;
                for piece in convex_pieces(part) {
                    let Some(c) = collider(&piece) else { continue };
                    world.colliders.insert_with_parent(
                        c.density(density)
                            .friction(cfg.object_friction as f32)
                            .collision_groups(InteractionGroups::new(
                                member,
                                filter,
                                InteractionTestMode::And,
                            )),
                        body,
                        &mut world.bodies,
                    );
                    n += 1;
                }
            }
            if n == 0 {
                return Err(SimError::EmptyShape {
                    index,
                    category: o.tool.category.to_string(),
                });
            }
            objects.push(body);
        }
        let poses = hand_part_poses(tcp, width_m);
        let kinematic = |pose: &Isometry3<f64>, half: [f64; 3], world: &mut PhysicsWorld| {
            let h = world
                .bodies
                .insert(RigidBodyBuilder::kinematic_position_based().pose(to_pose(pose)));
            let c = world.colliders.insert_with_parent(
                ColliderBuilder::cuboid(half[0] as f32, half[1] as f32, half[2] as f32)
                    .friction(cfg.finger_friction as f32)
                    .friction_combine_rule(CoefficientCombineRule::Max)
                    // Fresh contacts every step (see `FreshHandContacts`).
                    .active_hooks(ActiveHooks::MODIFY_SOLVER_CONTACTS),
                h,
                &mut world.bodies,
            );
            (h, c)
        };
        let (palm, _) = kinematic(&poses[0], PALM_HALF, &mut world);
        let (f1, c1) = kinematic(&poses[1], FINGER_HALF, &mut world);
        let (f2, c2) = kinematic(&poses[2], FINGER_HALF, &mut world);
        Ok(SimWorld {
            world,
            objects,
            palm,
            fingers: [f1, f2],
            pads: [c1, c2],
            grip_squeeze_m: cfg.grip_squeeze_m,
            commanded_m: width_m,
            stall_m: None,
        })
    }

    /// Moves the hand to `tcp` with the fingers commanded to `width_m`
    /// over the next step, and steps.
    ///
    /// The fingers close like the Franka Hand's grasp, which stops where
    /// it meets the object: once both pads touch an object (a contact at
    /// zero distance or deeper) while the command closes, the opening
    /// stops [`PhysicsConfig::grip_squeeze_m`] inside the width at which
    /// they met, however far the command goes on. A command that opens
    /// again opens the fingers from where they stopped: they stay there
    /// until the command passes that width, and follow it from then on
    /// (releasing the grip never closes them further). A command that
    /// stops before the object is followed as it is (the hand closes on
    /// air, as a grasp whose width is too large does).
    pub fn step(&mut self, tcp: &Isometry3<f64>, width_m: f64) {
        if width_m > self.commanded_m && self.stall_m.is_some_and(|s| width_m >= s) {
            self.stall_m = None;
        }
        let closing = width_m < self.commanded_m;
        self.commanded_m = width_m;
        let width_m = self.width_m();
        let poses = hand_part_poses(tcp, width_m);
        for (h, p) in [self.palm, self.fingers[0], self.fingers[1]]
            .into_iter()
            .zip(poses.iter())
        {
            if let Some(b) = self.world.bodies.get_mut(h) {
                b.set_next_kinematic_position(to_pose(p));
            }
        }
        self.world.step_with_events(&FreshHandContacts, &());
        if closing && self.stall_m.is_none() && self.pads.iter().all(|&c| self.pad_touches(c)) {
            self.stall_m = Some((width_m - self.grip_squeeze_m).max(0.0));
        }
    }

    /// The opening the fingers are at (the command, or where a grasp
    /// stopped on an object), metres.
    pub fn width_m(&self) -> f64 {
        self.stall_m
            .map_or(self.commanded_m, |s| self.commanded_m.max(s))
    }

    /// Whether the pad collider `pad` touches (or overlaps) an object.
    fn pad_touches(&self, pad: ColliderHandle) -> bool {
        self.world.contact_pairs_with(pad).any(|pair| {
            let other = if pair.collider1 == pad {
                pair.collider2
            } else {
                pair.collider1
            };
            let on_object = self
                .world
                .colliders
                .get(other)
                .and_then(|c| c.parent())
                .is_some_and(|b| self.objects.contains(&b));
            on_object
                && pair
                    .find_deepest_contact()
                    .is_some_and(|(_, c)| c.dist <= 0.0)
        })
    }

    /// The objects' poses (base frame), in scene order.
    pub fn object_poses(&self) -> Vec<Isometry3<f64>> {
        self.objects
            .iter()
            .map(|h| {
                self.world
                    .bodies
                    .get(*h)
                    .map_or_else(Isometry3::identity, |b| from_pose(b.position()))
            })
            .collect()
    }

    /// The objects' linear speeds, m/s.
    pub fn object_speeds(&self) -> Vec<f64> {
        self.objects
            .iter()
            .map(|h| {
                self.world
                    .bodies
                    .get(*h)
                    .map_or(0.0, |b| b.linvel().length() as f64)
            })
            .collect()
    }

    /// The objects' masses, kg.
    pub fn object_masses(&self) -> Vec<f64> {
        self.objects
            .iter()
            .map(|h| self.world.bodies.get(*h).map_or(0.0, |b| b.mass() as f64))
            .collect()
    }
}
