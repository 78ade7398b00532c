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
//! Limitation: at the outer edge of the workspace (the elbow at the stretch
//! singularity, q4 near -0.467 rad for the Panda, where the shoulder-wrist
//! distance peaks; manipulability below about 1e-3) a pose can be reachable
//! only for q7 inside a window of a few milliradians. Damped steps reach
//! such a pose to about 0.1 mm and stall; the solver then returns
//! [`FrankaError::NotConverged`] with that residual rather than a looser
//! answer. Starting from a configuration near the answer still converges.

use nalgebra::{Isometry3, Matrix6, Vector6};
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::error::{FrankaError, Result};
use crate::ik_analytic::{Branch, IkSolution};
use crate::limits::Joints;
use crate::pose::pose_error;
use crate::robot::{EndFrame, Robot, Rt};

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
                    let sol = IkSolution {
                        q,
                        branch: Branch::of(&q),
                        pos_err_m: pe,
                        rot_err_rad: re,
                    };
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
        Err(FrankaError::NotConverged {
            attempts: self.max_restarts + 1,
            best_pos_err_m: best.0,
            best_rot_err_rad: best.1,
        })
    }
}
