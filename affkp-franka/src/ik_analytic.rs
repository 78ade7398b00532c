//! Analytic inverse kinematics with q7 as the free parameter, after He & Liu
//! 2021 ("Analytical Inverse Kinematics for Franka Emika Panda - a Geometrical
//! Solver for 7-DOF Manipulators with Unconventional Design", reference code
//! `ffall007/franka_analytical_ik`, `franka_ik_He.hpp`).
//!
//! Outline (after `franka_ik_He.hpp`), written here for any TCP: the target is
//! turned into the flange pose, so joint 7's frame is `p7 = p_F - 0.107 z_F`.
//! For a given q7, frame 6 is fully known: `R6 = R7 Rz(-q7) Rx(-pi/2)` and
//! `p6 = p7 - a7 x6`. The shoulder (joints 1-3) is spherical at
//! `p2 = (0, 0, 0.333)`, and `|p6 - p2|` depends on q4 alone:
//! `|p6 - p2|^2 = K + A cos q4 + B sin q4` with `K = 2 a4^2 + d3^2 + d5^2`,
//! `A = 2 (d3 d5 - a4^2)`, `B = -2 a4 (d3 + d5)` (derived from the DH table),
//! which gives two q4 branches `phi +- acos(..)` (He & Liu keep only one; the
//! second exists near the stretched arm, as GeoFIK notes). With q4 known, `p2`
//! seen from frame 6 fixes q5 (two branches, `asin` and `pi - asin`) and q6;
//! then `R_0_3 = R6 R_3_6^T = Rz(q1) Ry(q2) Rz(q3)` is a ZYZ Euler
//! decomposition with two shoulder branches (`q2` and `-q2`). When
//! `sin q2 = 0` (axes 1 and 3 aligned, the shoulder singularity) only
//! `q1 + q3` is determined; q1 is kept from the current joints as in He & Liu.
//! So up to 8 solutions per q7 (GeoFIK's count); every one is checked against
//! the joint limits (strictly inside) and against forward kinematics.

use std::f64::consts::PI;

use nalgebra::{Isometry3, Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{FrankaError, Result};
use crate::limits::{JointLimits, Joints};
use crate::pose::pose_error;
use crate::robot::{DH, EndFrame, FLANGE_D, Robot, Rt};

// The lengths the geometric solution uses, read from the one DH table.
const D1: f64 = DH[0].1;
const D3: f64 = DH[2].1;
const D5: f64 = DH[4].1;
const A4: f64 = DH[3].0;
const A7: f64 = DH[6].0;
/// `K` of `|p6 - p2|^2 = K + A cos q4 + B sin q4`.
const K_ELBOW: f64 = 2.0 * A4 * A4 + D3 * D3 + D5 * D5;
const A_ELBOW: f64 = 2.0 * (D3 * D5 - A4 * A4);
const B_ELBOW: f64 = -2.0 * A4 * (D3 + D5);

/// Which of the (up to 8) analytic branches a configuration is on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Branch {
    /// q4 above the stretched-arm angle `phi = atan2(B, A)` (about -0.467 rad);
    /// the usual Franka postures have `false`.
    pub elbow: bool,
    /// `cos q5 < 0` (the `pi - asin` branch of q5).
    pub wrist: bool,
    /// `q2 < 0` (the second ZYZ branch of the shoulder).
    pub shoulder: bool,
}

impl Branch {
    /// The branch a joint configuration lies on.
    pub fn of(q: &Joints) -> Self {
        let phi = B_ELBOW.atan2(A_ELBOW);
        let d = q[3] - phi;
        let d = d - (2.0 * PI) * ((d + PI) / (2.0 * PI)).floor();
        Self {
            elbow: d > 0.0,
            wrist: q[4].cos() < 0.0,
            shoulder: q[1] < 0.0,
        }
    }
}

/// One inverse-kinematics solution, verified by forward kinematics.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct IkSolution {
    /// Joint angles (rad), strictly within the limits.
    pub q: Joints,
    /// The analytic branch of `q`.
    pub branch: Branch,
    /// Position error of `FK(q)` against the target (m).
    pub pos_err_m: f64,
    /// Rotation error of `FK(q)` against the target (rad).
    pub rot_err_rad: f64,
}

/// Configuration of the analytic solver.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AnalyticIk {
    /// Step of the q7 sweep (rad).
    pub sweep_step_rad: f64,
    /// Weight of the limit margin in the ranking: cost =
    /// `|q - q_current| - margin_weight * margin(q)`, with `margin` the
    /// smallest distance to a limit as a fraction of the joint's range.
    pub margin_weight: f64,
    /// Largest FK position (m) and rotation (rad) error a solution may have.
    pub verify_tolerance: f64,
    /// `sin q2` below which the shoulder is treated as singular.
    pub singular_tolerance: f64,
}

impl Default for AnalyticIk {
    fn default() -> Self {
        Self {
            sweep_step_rad: 0.01,
            margin_weight: 1.0,
            verify_tolerance: 1e-6,
            singular_tolerance: 1e-9,
        }
    }
}

impl AnalyticIk {
    /// Checks the parameters: a sweep step in [1e-4, 1] rad (at most about
    /// 60,000 q7 values over the joint's range), finite non-negative weights
    /// and tolerances.
    ///
    /// # Errors
    /// [`FrankaError::InvalidParameter`] naming the field.
    pub fn validate(&self) -> Result<()> {
        if !(self.sweep_step_rad.is_finite() && (1e-4..=1.0).contains(&self.sweep_step_rad)) {
            return Err(FrankaError::InvalidParameter {
                name: "sweep_step_rad",
                value: self.sweep_step_rad,
                reason: "must be in [1e-4, 1] rad",
            });
        }
        for (name, v) in [
            ("margin_weight", self.margin_weight),
            ("verify_tolerance", self.verify_tolerance),
            ("singular_tolerance", self.singular_tolerance),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(FrankaError::InvalidParameter {
                    name,
                    value: v,
                    reason: "must be finite and >= 0",
                });
            }
        }
        Ok(())
    }
}

/// Why a q7 gave no in-limit solution (counted over the branches tried).
#[derive(Debug, Default, Clone, Copy)]
struct Failures {
    distance: Option<f64>,
    joint: [u32; 7],
    verify: u32,
}

impl Failures {
    fn describe(&self, q7: f64) -> String {
        if let Some(l) = self.distance {
            let (lmin, lmax) = elbow_range();
            return format!(
                "wrist centre is {l:.4} m from the shoulder, outside the arm's reach [{lmin:.4}, {lmax:.4}] m (q7 = {q7:.4})"
            );
        }
        let mut parts: Vec<String> = (0..7)
            .filter(|&i| self.joint[i] > 0)
            .map(|i| format!("q{}", i + 1))
            .collect();
        if self.verify > 0 {
            parts.push("FK check".to_string());
        }
        if parts.is_empty() {
            format!("no branch exists for q7 = {q7:.4}")
        } else {
            format!(
                "no branch within joint limits for q7 = {q7:.4} (rejected by {})",
                parts.join(", ")
            )
        }
    }
}

/// Shortest and longest shoulder-to-wrist distance `|p6 - p2|` over all q4.
fn elbow_range() -> (f64, f64) {
    let r = A_ELBOW.hypot(B_ELBOW);
    ((K_ELBOW - r).max(0.0).sqrt(), (K_ELBOW + r).sqrt())
}

/// `Rx(+-pi/2) Rz(q)` for the wrist chain, exact entries.
fn rxz(sign: f64, q: f64) -> Matrix3<f64> {
    let (s, c) = q.sin_cos();
    // Rx(sign*pi/2) = [[1,0,0],[0,0,-sign],[0,sign,0]] times Rz(q).
    Matrix3::new(c, -s, 0.0, 0.0, 0.0, -sign, sign * s, sign * c, 0.0)
}

impl AnalyticIk {
    /// Raw solutions for one q7 into `out`; returns how many.
    fn solve_q7(
        &self,
        robot: &Robot,
        flange: &Rt,
        q7: f64,
        q1_current: f64,
        out: &mut [IkSolution; 8],
        fail: &mut Failures,
    ) -> usize {
        let lim: &JointLimits = robot.limits();
        let Some(q7) = lim.wrap_into(6, q7) else {
            fail.joint[6] = fail.joint[6].saturating_add(1);
            return 0;
        };
        let r7 = flange.r;
        let z7 = r7.column(2).into_owned();
        let p7 = flange.p - z7 * FLANGE_D;
        let (s7, c7) = q7.sin_cos();
        let x6 = r7 * Vector3::new(c7, -s7, 0.0);
        let y6 = -z7;
        let z6 = x6.cross(&y6);
        let r6 = Matrix3::from_columns(&[x6, y6, z6]);
        let p6 = p7 - x6 * A7;
        let v = r6.transpose() * (Vector3::new(0.0, 0.0, D1) - p6);
        let ll = v.norm_squared();

        let rc = A_ELBOW.hypot(B_ELBOW);
        let phi = B_ELBOW.atan2(A_ELBOW);
        let kappa = (ll - K_ELBOW) / rc;
        if !(-1.0 - 1e-12..=1.0 + 1e-12).contains(&kappa) {
            fail.distance = Some(ll.sqrt());
            return 0;
        }
        let delta = kappa.clamp(-1.0, 1.0).acos();
        let mut n = 0;
        let elbows: &[(bool, f64)] = if delta > 1e-12 {
            &[(false, phi - delta), (true, phi + delta)]
        } else {
            &[(false, phi)]
        };
        for &(elbow, q4_raw) in elbows {
            let Some(q4) = lim.wrap_into(3, q4_raw) else {
                fail.joint[3] = fail.joint[3].saturating_add(1);
                continue;
            };
            let (s4, c4) = q4.sin_cos();
            // p2 seen from frame 5 is Rz(-q5) u - d5 e_z with u = (ux, 0, uz).
            let ux = A4 - A4 * c4 - D3 * s4;
            let uz = A4 * s4 - D3 * c4;
            if ux.abs() < 1e-12 {
                fail.joint[4] = fail.joint[4].saturating_add(1);
                continue;
            }
            let s5 = v.z / ux;
            if s5.abs() > 1.0 + 1e-9 {
                fail.joint[4] = fail.joint[4].saturating_add(1);
                continue;
            }
            let a5 = s5.clamp(-1.0, 1.0).asin();
            let wrists: &[(bool, f64)] = if (PI / 2.0 - a5.abs()) > 1e-12 {
                &[(false, a5), (true, PI - a5)]
            } else {
                &[(false, a5)]
            };
            for &(wrist, q5_raw) in wrists {
                let Some(q5) = lim.wrap_into(4, q5_raw) else {
                    fail.joint[4] = fail.joint[4].saturating_add(1);
                    continue;
                };
                let mx = ux * q5.cos();
                let my = uz - D5;
                let Some(q6) = lim.wrap_into(5, my.atan2(mx) - v.y.atan2(v.x)) else {
                    fail.joint[5] = fail.joint[5].saturating_add(1);
                    continue;
                };
                let r36 = rxz(1.0, q4) * rxz(-1.0, q5) * rxz(1.0, q6);
                let r03 = r6 * r36.transpose();
                let sb = r03[(0, 2)].hypot(r03[(1, 2)]);
                let cb = r03[(2, 2)];
                let mut shoulders = [(false, [0.0; 3]); 2];
                let ns = if sb < self.singular_tolerance {
                    // Axes 1 and 3 aligned: keep q1, q3 takes the rest of q1 + q3.
                    let sum = r03[(1, 0)].atan2(r03[(0, 0)]);
                    let q1 = q1_current.clamp(lim.q_min[0] + 1e-9, lim.q_max[0] - 1e-9);
                    shoulders[0] = (false, [q1, sb.atan2(cb), sum - q1]);
                    1
                } else {
                    let q2 = sb.atan2(cb);
                    shoulders[0] = (
                        false,
                        [
                            r03[(1, 2)].atan2(r03[(0, 2)]),
                            q2,
                            r03[(2, 1)].atan2(-r03[(2, 0)]),
                        ],
                    );
                    shoulders[1] = (
                        true,
                        [
                            (-r03[(1, 2)]).atan2(-r03[(0, 2)]),
                            -q2,
                            (-r03[(2, 1)]).atan2(r03[(2, 0)]),
                        ],
                    );
                    2
                };
                'branch: for &(shoulder, raw) in &shoulders[..ns] {
                    let mut q123 = [0.0; 3];
                    for j in 0..3 {
                        match lim.wrap_into(j, raw[j]) {
                            Some(a) => q123[j] = a,
                            None => {
                                fail.joint[j] = fail.joint[j].saturating_add(1);
                                continue 'branch;
                            }
                        }
                    }
                    let q = [q123[0], q123[1], q123[2], q4, q5, q6, q7];
                    let (ep, er) = pose_error(flange, &robot.end_rt(&q, EndFrame::Flange));
                    let (pe, re) = (ep.norm(), er.norm());
                    if !(pe <= self.verify_tolerance && re <= self.verify_tolerance) {
                        fail.verify = fail.verify.saturating_add(1);
                        continue;
                    }
                    let branch = if ns == 1 {
                        Branch {
                            shoulder: Branch::of(&q).shoulder,
                            elbow,
                            wrist,
                        }
                    } else {
                        Branch {
                            elbow,
                            wrist,
                            shoulder,
                        }
                    };
                    out[n] = IkSolution {
                        q,
                        branch,
                        pos_err_m: pe,
                        rot_err_rad: re,
                    };
                    n += 1;
                }
            }
        }
        n
    }

    fn flange_of(robot: &Robot, target: &Isometry3<f64>, frame: EndFrame) -> Result<Rt> {
        crate::pose::check_isometry(target)?;
        Ok(robot.flange_target(&Rt::from_isometry(target), frame))
    }

    /// All solutions strictly within the limits for the given q7 (up to 8),
    /// for a target pose of the flange or TCP in the base frame. `current`
    /// supplies q1 at the shoulder singularity.
    ///
    /// # Errors
    /// [`FrankaError::Unreachable`] saying why when no solution exists (never
    /// NaN rows); [`FrankaError::NonFinite`] for non-finite input.
    pub fn solve_all(
        &self,
        robot: &Robot,
        target: &Isometry3<f64>,
        frame: EndFrame,
        q7: f64,
        current: &Joints,
    ) -> Result<Vec<IkSolution>> {
        crate::error::check_finite("q7", q7)?;
        let current = crate::robot::joints_from_slice(current)?;
        let flange = Self::flange_of(robot, target, frame)?;
        let mut buf = [IkSolution {
            q: [0.0; 7],
            branch: Branch::of(&[0.0; 7]),
            pos_err_m: 0.0,
            rot_err_rad: 0.0,
        }; 8];
        let mut fail = Failures::default();
        let n = self.solve_q7(robot, &flange, q7, current[0], &mut buf, &mut fail);
        if n == 0 {
            return Err(FrankaError::Unreachable {
                reason: fail.describe(q7),
            });
        }
        Ok(buf[..n].to_vec())
    }

    /// The "case-consistent" solution: the one on the same [`Branch`] as
    /// `current`, for the given q7 (He & Liu's `franka_IK_EE_CC`).
    ///
    /// # Errors
    /// [`FrankaError::Unreachable`] when that branch has no in-limit solution.
    pub fn solve_case_consistent(
        &self,
        robot: &Robot,
        target: &Isometry3<f64>,
        frame: EndFrame,
        q7: f64,
        current: &Joints,
    ) -> Result<IkSolution> {
        let want = Branch::of(current);
        let all = self.solve_all(robot, target, frame, q7, current)?;
        all.into_iter()
            .find(|s| s.branch == want)
            .ok_or_else(|| FrankaError::Unreachable {
                reason: format!("no solution on the current branch {want:?} for q7 = {q7:.4}"),
            })
    }

    /// Ranking cost of a solution (lower is better).
    pub fn cost(&self, limits: &JointLimits, q: &Joints, current: &Joints) -> f64 {
        let d: f64 = q
            .iter()
            .zip(current)
            .map(|(a, b)| (a - b) * (a - b))
            .sum::<f64>()
            .sqrt();
        d - self.margin_weight * limits.margin(q)
    }

    /// Solutions from a q7 sweep: q7 starts at `current[6]` and moves outward
    /// in both directions by `sweep_step_rad` until some q7 has in-limit
    /// solutions; those are returned ranked by [`AnalyticIk::cost`] (distance
    /// to `current`, limit margin), best first.
    ///
    /// # Errors
    /// [`FrankaError::Unreachable`] when no q7 in the range has a solution.
    pub fn solve_sweep(
        &self,
        robot: &Robot,
        target: &Isometry3<f64>,
        frame: EndFrame,
        current: &Joints,
    ) -> Result<Vec<IkSolution>> {
        let current = crate::robot::joints_from_slice(current)?;
        self.validate()?;
        let flange = Self::flange_of(robot, target, frame)?;
        let lim = robot.limits();
        let q7_0 = current[6].clamp(lim.q_min[6] + 1e-9, lim.q_max[6] - 1e-9);
        let mut buf = [IkSolution {
            q: [0.0; 7],
            branch: Branch::of(&[0.0; 7]),
            pos_err_m: 0.0,
            rot_err_rad: 0.0,
        }; 8];
        let mut fail = Failures::default();
        let mut found = Vec::new();
        let mut k = 0usize;
        loop {
            let mut any_in_range = false;
            for sign in [1.0, -1.0] {
                if k == 0 && sign < 0.0 {
                    continue;
                }
                let q7 = q7_0 + sign * k as f64 * self.sweep_step_rad;
                if !(q7 > lim.q_min[6] && q7 < lim.q_max[6]) {
                    continue;
                }
                any_in_range = true;
                let n = self.solve_q7(robot, &flange, q7, current[0], &mut buf, &mut fail);
                found.extend_from_slice(&buf[..n]);
            }
            if !found.is_empty() || !any_in_range {
                break;
            }
            k += 1;
        }
        if found.is_empty() {
            return Err(FrankaError::Unreachable {
                reason: format!(
                    "no q7 in the sweep gives a solution; at q7 = {q7_0:.4}: {}",
                    fail.describe(q7_0)
                ),
            });
        }
        found.sort_by(|a, b| {
            self.cost(lim, &a.q, &current)
                .total_cmp(&self.cost(lim, &b.q, &current))
        });
        Ok(found)
    }

    /// The best solution of [`AnalyticIk::solve_sweep`].
    ///
    /// # Errors
    /// As [`AnalyticIk::solve_sweep`].
    pub fn solve(
        &self,
        robot: &Robot,
        target: &Isometry3<f64>,
        frame: EndFrame,
        current: &Joints,
    ) -> Result<IkSolution> {
        Ok(self.solve_sweep(robot, target, frame, current)?[0])
    }
}
