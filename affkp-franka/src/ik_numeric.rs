//! Numerical inverse kinematics: Levenberg-Marquardt (damped least squares)
//! with joint limits and seeded random restarts.
//!
//! The step is `dq = J^T (J J^T + lambda I)^-1 e` with the geometric
//! Jacobian and the base-frame error `e = [p_t - p; log(R_t R^T)]`; the
//! damping follows Sugihara 2011 ("Solvability-unconcerned inverse kinematics
//! by the Levenberg-Marquardt method", IEEE T-RO 27(5)): `lambda = E + w_n`
//! with `E = e^T e / 2`, which is large far from the target (a short,
//! gradient-like step) and vanishes near it (Gauss-Newton's quadratic
//! convergence). Joint limits are enforced by clamping every iterate into the
//! open limit box; a run that stalls restarts from a seeded random
//! configuration (as TRAC-IK and the robotics toolbox do).
//!
//! At the outer edge of the workspace (the elbow at the stretch
//! singularity, q4 near -0.467 rad for the Panda, where the shoulder-wrist
//! distance peaks; manipulability below about 1e-3) a pose can be reachable
//! only for q7 inside a narrow window. Damped steps reach such a pose to
//! about 0.1 mm and stall, from the current joints and from every restart.
//! When every attempt fails, the solver therefore sweeps q7 with the
//! analytic solver ([`AnalyticIk::solve_sweep`], He & Liu's closed form,
//! at [`FALLBACK_Q7_STEP_RAD`], outward from the current q7) and returns
//! its solution nearest the current joints that lies inside the limit
//! margin and meets the tolerances (refined by damped steps from there
//! where it does not); only when that finds none either is the answer
//! [`FrankaError::NotConverged`], with the damped steps' best residual.

use nalgebra::{Isometry3, Matrix6, Vector6};
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::error::{FrankaError, Result};
use crate::ik_analytic::{AnalyticIk, Branch, IkSolution};
use crate::limits::Joints;
use crate::pose::pose_error;
use crate::robot::{EndFrame, Robot, Rt};

/// The q7 step of the analytic fallback's sweep (module docs), rad: fine
/// enough for the few-milliradian q7 windows at the stretch singularity
/// (the default analytic sweep's 0.01 rad steps over them); a sweep over
/// the whole q7 range costs a few milliseconds, and runs only after every
/// damped attempt failed.
pub const FALLBACK_Q7_STEP_RAD: f64 = 1e-3;

/// Configuration of the numerical solver.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NumericIk {
    /// Position tolerance (m).
    pub tol_pos_m: f64,
    /// Rotation tolerance (rad).
    pub tol_rot_rad: f64,
    /// Iterations per attempt.
    pub max_iterations: usize,
    /// Random restarts after the first attempt (which starts at the current joints).
    pub max_restarts: usize,
    /// Sugihara's bias `w_n` added to the damping.
    pub damping_bias: f64,
    /// Distance kept from every joint limit (rad), so answers are strictly inside.
    pub limit_margin_rad: f64,
    /// Seed of the restarts.
    pub seed: u64,
    /// When the attempt from the current joints fails, how many restart
    /// solutions to collect (restarts permitting) before returning the one
    /// nearest the current joints.
    pub restart_solutions: usize,
}

impl Default for NumericIk {
    fn default() -> Self {
        Self {
            tol_pos_m: 1e-6,
            tol_rot_rad: 1e-6,
            max_iterations: 100,
            max_restarts: 100,
            damping_bias: 1e-5,
            limit_margin_rad: 1e-6,
            seed: 0,
            restart_solutions: 3,
        }
    }
}

/// Outcome of one attempt.
enum Attempt {
    Converged(Joints, f64, f64),
    Failed(f64, f64),
}

/// Most iterations per attempt, restarts, or restart solutions that
/// [`NumericIk::validate`] accepts.
pub const MAX_NUMERIC_ITERATIONS: usize = 10_000;

impl NumericIk {
    /// Checks the parameters: positive finite tolerances, a finite
    /// non-negative damping bias and limit margin, and iteration, restart
    /// and solution counts of at most [`MAX_NUMERIC_ITERATIONS`].
    ///
    /// # Errors
    /// [`FrankaError::InvalidParameter`] naming the field.
    pub fn validate(&self) -> Result<()> {
        for (name, v) in [
            ("tol_pos_m", self.tol_pos_m),
            ("tol_rot_rad", self.tol_rot_rad),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(FrankaError::InvalidParameter {
                    name,
                    value: v,
                    reason: "must be > 0",
                });
            }
        }
        for (name, v) in [
            ("damping_bias", self.damping_bias),
            ("limit_margin_rad", self.limit_margin_rad),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(FrankaError::InvalidParameter {
                    name,
                    value: v,
                    reason: "must be finite and >= 0",
                });
            }
        }
        for (name, v) in [
            ("max_iterations", self.max_iterations),
            ("max_restarts", self.max_restarts),
            ("restart_solutions", self.restart_solutions),
        ] {
            if v > MAX_NUMERIC_ITERATIONS {
                return Err(FrankaError::InvalidParameter {
                    name,
                    value: v as f64,
                    reason: "must be at most 10000",
                });
            }
        }
        Ok(())
    }

    fn attempt(
        &self,
        robot: &Robot,
        target: &Rt,
        frame: EndFrame,
        seed: Joints,
        lo: &Joints,
        hi: &Joints,
    ) -> Attempt {
        let mut q = seed;
        let mut best = (f64::INFINITY, f64::INFINITY);
        let mut stall = 0usize;
        let mut prev_e = f64::INFINITY;
        for _ in 0..self.max_iterations {
            let (actual, j) = robot.fk_jacobian_rt(&q, frame);
            let (ep, er) = pose_error(target, &actual);
            let (pe, re) = (ep.norm(), er.norm());
            if pe < best.0 + best.1 {
                best = (pe, re);
            }
            if pe <= self.tol_pos_m && re <= self.tol_rot_rad {
                return Attempt::Converged(q, pe, re);
            }
            let e = Vector6::new(ep.x, ep.y, ep.z, er.x, er.y, er.z);
            let big_e = 0.5 * e.norm_squared();
            // A run that no longer makes progress (stuck at a limit or in a
            // local minimum) is abandoned early.
            if big_e > 0.999 * prev_e {
                stall += 1;
                if stall >= 4 {
                    break;
                }
            } else {
                stall = 0;
            }
            prev_e = big_e;
            let lambda = big_e + self.damping_bias;
            let mut a: Matrix6<f64> = j * j.transpose();
            for d in 0..6 {
                a[(d, d)] += lambda;
            }
            let Some(chol) = a.cholesky() else { break };
            let y = chol.solve(&e);
            let dq = j.transpose() * y;
            for i in 0..7 {
                q[i] = (q[i] + dq[i]).clamp(lo[i], hi[i]);
            }
        }
        Attempt::Failed(best.0, best.1)
    }

    /// The analytic q7 sweep of the module docs: its solutions, nearest
    /// `current` first, each taken when it lies inside the bounds
    /// `[lo, hi]` and meets the tolerances, else refined by one damped
    /// attempt from it. `goal` is `target` in the solver's form.
    fn analytic_fallback(
        &self,
        robot: &Robot,
        target: &Isometry3<f64>,
        goal: &Rt,
        frame: EndFrame,
        current: &Joints,
        [lo, hi]: [&Joints; 2],
    ) -> Option<IkSolution> {
        let sweep = AnalyticIk {
            sweep_step_rad: FALLBACK_Q7_STEP_RAD,
            ..AnalyticIk::default()
        };
        let candidates = sweep.solve_sweep(robot, target, frame, current).ok()?;
        candidates.into_iter().find_map(|c| {
            let seed: Joints = std::array::from_fn(|i| c.q[i].clamp(lo[i], hi[i]));
            match self.attempt(robot, goal, frame, seed, lo, hi) {
                Attempt::Converged(q, pe, re) => Some(solution(q, pe, re)),
                Attempt::Failed(..) => None,
            }
        })
    }

    /// Solves for a pose of the flange or TCP (`frame`) in the base frame,
    /// starting at `current`, then from seeded random configurations. Returns
    /// the solution from `current` when that converges (the continuous
    /// answer), else the restart solution nearest `current` among the first
    /// `restart_solutions`; it is strictly inside the limits.
    ///
    /// # Errors
    /// [`FrankaError::NotConverged`] (with the best error reached) when no
    /// attempt converges, e.g. for an unreachable pose; [`FrankaError::NonFinite`]
    /// for non-finite input.
    pub fn solve(
        &self,
        robot: &Robot,
        target: &Isometry3<f64>,
        frame: EndFrame,
        current: &Joints,
    ) -> Result<IkSolution> {
        crate::pose::check_isometry(target)?;
        let current = crate::robot::joints_from_slice(current)?;
        self.validate()?;
        let target_pose = target;
        let target = Rt::from_isometry(target);
        let lim = robot.limits();
        let lo: Joints = std::array::from_fn(|i| lim.q_min[i] + self.limit_margin_rad);
        let hi: Joints = std::array::from_fn(|i| lim.q_max[i] - self.limit_margin_rad);
        for i in 0..7 {
            if lo[i].partial_cmp(&hi[i]) != Some(std::cmp::Ordering::Less) {
                return Err(FrankaError::InvalidParameter {
                    name: "limit_margin_rad",
                    value: self.limit_margin_rad,
                    reason: "leaves an empty joint range",
                });
            }
        }
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(self.seed);
        let mut seed: Joints = std::array::from_fn(|i| current[i].clamp(lo[i], hi[i]));
        let mut best = (f64::INFINITY, f64::INFINITY);
        let mut found: Option<(f64, IkSolution)> = None;
        let mut converged = 0usize;
        for attempt in 0..=self.max_restarts {
            if attempt > 0 {
                seed = std::array::from_fn(|i| rng.random_range(lo[i]..hi[i]));
            }
            match self.attempt(robot, &target, frame, seed, &lo, &hi) {
                Attempt::Converged(q, pe, re) => {
                    let sol = solution(q, pe, re);
                    // From the current joints: the local (continuous) answer.
                    if attempt == 0 {
                        return Ok(sol);
                    }
                    let d: f64 = q.iter().zip(&current).map(|(a, b)| (a - b) * (a - b)).sum();
                    if found.as_ref().is_none_or(|(bd, _)| d < *bd) {
                        found = Some((d, sol));
                    }
                    converged += 1;
                    if converged >= self.restart_solutions.max(1) {
                        break;
                    }
                }
                Attempt::Failed(pe, re) => {
                    if pe + re < best.0 + best.1 {
                        best = (pe, re);
                    }
                }
            }
        }
        if let Some((_, sol)) = found {
            return Ok(sol);
        }
        if let Some(sol) =
            self.analytic_fallback(robot, target_pose, &target, frame, &current, [&lo, &hi])
        {
            return Ok(sol);
        }
        Err(FrankaError::NotConverged {
            attempts: self.max_restarts + 1,
            best_pos_err_m: best.0,
            best_rot_err_rad: best.1,
        })
    }
}

/// A converged attempt's answer.
fn solution(q: Joints, pos_err_m: f64, rot_err_rad: f64) -> IkSolution {
    IkSolution {
        q,
        branch: Branch::of(&q),
        pos_err_m,
        rot_err_rad,
    }
}
