//! Collision-free joint paths: RRT-Connect with shortcut smoothing.
//!
//! RRT-Connect after Kuffner & LaValle, "RRT-Connect: An Efficient Approach
//! to Single-Query Path Planning" (ICRA 2000): two trees, one from each
//! end, grow toward seeded uniform samples inside the joint limits; after
//! each extension the other tree greedily connects to the new node. The
//! path is then shortened by random shortcuts (pick two nodes, join them
//! by a straight joint motion when it is free), as in Geraerts & Overmars,
//! "Creating High-quality Paths for Motion Planning" (IJRR 2007),
//! section 3. Every edge is checked with [`crate::check_path`]'s rule at
//! the configured joint step. Same seed, same scene, same path: the only
//! source of randomness is the seeded generator, and the time budget only
//! decides whether a path is returned at all.

use std::time::Instant;

use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::collision::Capsule;
use crate::error::{FrankaError, Result};
use crate::limits::{JointLimits, Joints};
use crate::robot::Robot;
use crate::scene::{HandState, Scene, path_checks};

/// The search budget and steps of [`rrt_connect`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RrtConfig {
    /// Seed of the sampling and of the shortcuts.
    pub seed: u64,
    /// Most extensions (both trees together) before giving up.
    pub max_iterations: usize,
    /// Most wall-clock time before giving up (s).
    pub max_time_s: f64,
    /// Longest edge of a tree, Euclidean in joint space (rad).
    pub extend_step_rad: f64,
    /// Number of random shortcut attempts on the found path.
    pub shortcut_attempts: usize,
}

impl Default for RrtConfig {
    fn default() -> Self {
        Self {
            seed: 0,
            max_iterations: 20_000,
            max_time_s: 10.0,
            extend_step_rad: 0.3,
            shortcut_attempts: 200,
        }
    }
}

/// Most RRT extensions or shortcut attempts.
pub const MAX_RRT_ITERATIONS: usize = 1_000_000;

impl RrtConfig {
    /// Checks the budget (1..=1e6 iterations, 0..=1e6 shortcuts, a time in
    /// (0, 3600] s) and the step (in (0, pi] rad).
    ///
    /// # Errors
    /// [`FrankaError::InvalidParameter`] naming the field.
    pub fn validate(&self) -> Result<()> {
        let bad = |name: &'static str, value: f64, reason: &'static str| {
            Err(FrankaError::InvalidParameter {
                name,
                value,
                reason,
            })
        };
        if !(1..=MAX_RRT_ITERATIONS).contains(&self.max_iterations) {
            return bad(
                "max_iterations",
                self.max_iterations as f64,
                "must be in 1..=1000000",
            );
        }
        if self.shortcut_attempts > MAX_RRT_ITERATIONS {
            return bad(
                "shortcut_attempts",
                self.shortcut_attempts as f64,
                "must be at most 1000000",
            );
        }
        if !(self.max_time_s > 0.0 && self.max_time_s <= 3600.0) {
            return bad("max_time_s", self.max_time_s, "must be in (0, 3600] s");
        }
        if !(self.extend_step_rad > 0.0 && self.extend_step_rad <= std::f64::consts::PI) {
            return bad(
                "extend_step_rad",
                self.extend_step_rad,
                "must be in (0, pi] rad",
            );
        }
        Ok(())
    }
}

/// A tree of configurations with parent links.
struct Tree {
    nodes: Vec<Joints>,
    parent: Vec<usize>,
}

enum Extend {
    Reached(usize),
    Advanced(usize),
    Trapped,
}

fn dist2(a: &Joints, b: &Joints) -> f64 {
    (0..7).map(|i| (a[i] - b[i]) * (a[i] - b[i])).sum()
}

impl Tree {
    fn new(root: Joints) -> Self {
        Self {
            nodes: vec![root],
            parent: vec![0],
        }
    }

    /// The nearest node (the lowest index among equals).
    fn nearest(&self, q: &Joints) -> usize {
        let mut best = (0, f64::INFINITY);
        for (i, n) in self.nodes.iter().enumerate() {
            let d = dist2(n, q);
            if d < best.1 {
                best = (i, d);
            }
        }
        best.0
    }

    /// The path from the root to node `i`.
    fn path_to(&self, mut i: usize) -> Vec<Joints> {
        let mut out = vec![self.nodes[i]];
        while i != 0 {
            i = self.parent[i];
            out.push(self.nodes[i]);
        }
        out.reverse();
        out
    }
}

/// The edge checker shared by the search and the smoothing.
struct Edges<'a> {
    robot: &'a Robot,
    hand: &'a HandState,
    scene: &'a Scene,
    step_rad: f64,
    buf: Vec<Capsule>,
}

impl Edges<'_> {
    fn free(&mut self, a: &Joints, b: &Joints) -> bool {
        match path_checks(a, b, self.step_rad) {
            Ok(n) => self
                .scene
                .first_path_contact(self.robot, a, b, self.hand, n, &mut self.buf)
                .is_none(),
            Err(_) => false,
        }
    }
}

fn extend(tree: &mut Tree, target: &Joints, step: f64, edges: &mut Edges<'_>) -> Extend {
    let near = tree.nearest(target);
    let from = tree.nodes[near];
    let d = dist2(&from, target).sqrt();
    let (q_new, reached) = if d <= step {
        (*target, true)
    } else {
        let k = step / d;
        (
            std::array::from_fn(|i| from[i] + (target[i] - from[i]) * k),
            false,
        )
    };
    if !edges.free(&from, &q_new) {
        return Extend::Trapped;
    }
    tree.nodes.push(q_new);
    tree.parent.push(near);
    let i = tree.nodes.len() - 1;
    if reached {
        Extend::Reached(i)
    } else {
        Extend::Advanced(i)
    }
}

/// A collision-free joint path from `start` to `goal` (both included),
/// inside `limits`, for the gripper in `hand`'s state: RRT-Connect, then
/// shortcut smoothing (see the [module docs](crate::rrt)). Every edge is free when
/// checked at `check_step_rad` per joint. A free straight motion comes back
/// as `[start, goal]`.
///
/// # Errors
/// [`FrankaError::InCollision`] when `start` or `goal` collides;
/// [`FrankaError::NoPath`] when the budget runs out;
/// [`FrankaError::JointOutOfLimits`] / [`FrankaError::NonFinite`] for an end
/// outside `limits`; [`FrankaError::InvalidParameter`] for a bad config.
#[allow(clippy::too_many_arguments)]
pub fn rrt_connect(
    robot: &Robot,
    start: &Joints,
    goal: &Joints,
    hand: &HandState,
    scene: &Scene,
    limits: &JointLimits,
    cfg: &RrtConfig,
    check_step_rad: f64,
) -> Result<Vec<Joints>> {
    cfg.validate()?;
    limits.check(start)?;
    limits.check(goal)?;
    for (what, q) in [("start", start), ("goal", goal)] {
        if let Some(contact) = crate::scene::collides(robot, q, hand, scene)? {
            return Err(FrankaError::InCollision {
                what: format!("the path's {what}"),
                contact: Box::new(contact),
            });
        }
    }
    // Validates the step once, so that the edge checker may treat an error
    // as a blocked edge.
    path_checks(start, goal, check_step_rad)?;
    let mut edges = Edges {
        robot,
        hand,
        scene,
        step_rad: check_step_rad,
        buf: Vec::with_capacity(scene.model().bodies().len()),
    };
    if edges.free(start, goal) {
        return Ok(vec![*start, *goal]);
    }
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(cfg.seed);
    // Samples strictly inside the limits, as the trajectory requires.
    let inset = 1e-6;
    let lo: Joints = std::array::from_fn(|i| limits.q_min[i] + inset);
    let hi: Joints = std::array::from_fn(|i| limits.q_max[i] - inset);
    let t0 = Instant::now();
    let mut a = Tree::new(*start);
    let mut b = Tree::new(*goal);
    // `a` is the start's tree while `swapped` is false.
    let mut swapped = false;
    let mut found = None;
    let mut iterations = 0;
    while iterations < cfg.max_iterations {
        if t0.elapsed().as_secs_f64() > cfg.max_time_s {
            break;
        }
        iterations += 1;
        let sample: Joints = std::array::from_fn(|i| rng.random_range(lo[i]..hi[i]));
        let new = match extend(&mut a, &sample, cfg.extend_step_rad, &mut edges) {
            Extend::Trapped => None,
            Extend::Reached(i) | Extend::Advanced(i) => Some(i),
        };
        if let Some(ia) = new {
            let target = a.nodes[ia];
            // Connect: extend `b` toward the new node until blocked.
            loop {
                iterations += 1;
                match extend(&mut b, &target, cfg.extend_step_rad, &mut edges) {
                    Extend::Advanced(_) if iterations < cfg.max_iterations => continue,
                    Extend::Reached(ib) => {
                        found = Some((ia, ib));
                        break;
                    }
                    _ => break,
                }
            }
        }
        if let Some((ia, ib)) = found {
            let (mut from_a, mut from_b) = (a.path_to(ia), b.path_to(ib));
            from_b.pop();
            from_b.reverse();
            from_a.extend(from_b);
            if swapped {
                from_a.reverse();
            }
            return Ok(shortcut(from_a, cfg, &mut rng, &mut edges));
        }
        std::mem::swap(&mut a, &mut b);
        swapped = !swapped;
    }
    Err(FrankaError::NoPath {
        iterations,
        elapsed_s: t0.elapsed().as_secs_f64(),
        nodes: a.nodes.len() + b.nodes.len(),
    })
}

/// Random shortcuts: joins two nodes directly whenever the straight motion
/// between them is free.
fn shortcut(
    mut path: Vec<Joints>,
    cfg: &RrtConfig,
    rng: &mut Xoshiro256PlusPlus,
    edges: &mut Edges<'_>,
) -> Vec<Joints> {
    for _ in 0..cfg.shortcut_attempts {
        if path.len() <= 2 {
            break;
        }
        let i = rng.random_range(0..path.len() - 2);
        let j = rng.random_range(i + 2..path.len());
        if edges.free(&path[i], &path[j]) {
            path.drain(i + 1..j);
        }
    }
    path
}
