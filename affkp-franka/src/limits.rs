//! Joint limits of the Panda and the FR3.
//!
//! Values from the Franka FCI documentation (`frankaemika/docs`,
//! `source/control_parameters.rst`, "Limits for Panda" and "Limits for Franka
//! Research 3"); the crate docs list them. The FR3's
//! position-dependent velocity limits follow libfranka's
//! `computeUpperLimitsJointVelocity` / `computeLowerLimitsJointVelocity`
//! (`rate_limiting.h`), without libfranka's extra packet-loss tolerance.

use serde::{Deserialize, Serialize};

use crate::error::{FrankaError, Result};

/// A joint vector: 7 angles in radians (or their time derivatives).
pub type Joints = [f64; 7];

/// One joint's position-dependent velocity limit (FR3):
/// `upper(q) = min(max_velocity, max(0, -velocity_offset + sqrt(max(0, deceleration * (upper_position - q)))))`
/// and `lower(q) = max(-max_velocity, min(0, velocity_offset - sqrt(max(0, deceleration * (q - lower_position)))))`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PositionVelocityLimit {
    /// Constant cap on |dq| (rad/s).
    pub max_velocity: f64,
    /// Velocity offset of the square-root law (rad/s).
    pub velocity_offset: f64,
    /// Deceleration coefficient of the square-root law (rad/s^2).
    pub deceleration: f64,
    /// Position at which the positive velocity limit reaches the offset (rad).
    pub upper_position: f64,
    /// Position at which the negative velocity limit reaches the offset (rad).
    pub lower_position: f64,
}

impl PositionVelocityLimit {
    /// The allowed velocity interval `(lower, upper)` (rad/s) at position `q`.
    pub fn bounds(&self, q: f64) -> (f64, f64) {
        let up = (-self.velocity_offset
            + (self.deceleration * (self.upper_position - q))
                .max(0.0)
                .sqrt())
        .max(0.0)
        .min(self.max_velocity);
        let lo = (self.velocity_offset
            - (self.deceleration * (q - self.lower_position))
                .max(0.0)
                .sqrt())
        .min(0.0)
        .max(-self.max_velocity);
        (lo, up)
    }
}

/// Joint limits of one robot model. `velocity_law`, when present, tightens
/// `dq_max` depending on the joint position (the FR3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointLimits {
    /// Lower position limits (rad).
    pub q_min: Joints,
    /// Upper position limits (rad).
    pub q_max: Joints,
    /// Velocity limits |dq| (rad/s).
    pub dq_max: Joints,
    /// Acceleration limits |ddq| (rad/s^2).
    pub ddq_max: Joints,
    /// Jerk limits |dddq| (rad/s^3).
    pub jerk_max: Joints,
    /// Torque limits |tau| (N m).
    pub tau_max: Joints,
    /// Position-dependent velocity limits, one per joint (FR3), or `None`.
    pub velocity_law: Option<[PositionVelocityLimit; 7]>,
}

const fn pvl(
    max_velocity: f64,
    velocity_offset: f64,
    deceleration: f64,
    upper_position: f64,
    lower_position: f64,
) -> PositionVelocityLimit {
    PositionVelocityLimit {
        max_velocity,
        velocity_offset,
        deceleration,
        upper_position,
        lower_position,
    }
}

impl JointLimits {
    /// Franka Emika Panda limits (FCI docs, "Limits for Panda").
    pub fn panda() -> Self {
        Self {
            q_min: [
                -2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973,
            ],
            q_max: [2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973],
            dq_max: [2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61],
            ddq_max: [15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0],
            jerk_max: [7500.0, 3750.0, 5000.0, 6250.0, 7500.0, 10000.0, 10000.0],
            tau_max: [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0],
            velocity_law: None,
        }
    }

    /// Franka Research 3 limits (FCI docs, "Limits for Franka Research 3"),
    /// including its position-dependent velocity limits.
    pub fn fr3() -> Self {
        Self {
            q_min: [-2.9007, -1.8361, -2.9007, -3.0770, -2.8763, 0.4398, -3.0508],
            q_max: [2.9007, 1.8361, 2.9007, -0.1169, 2.8763, 4.6216, 3.0508],
            dq_max: [2.62, 2.62, 2.62, 2.62, 5.26, 4.18, 5.26],
            ddq_max: [10.0; 7],
            jerk_max: [5000.0; 7],
            tau_max: [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0],
            velocity_law: Some([
                pvl(2.62, 0.30, 12.0, 2.7501, -2.7501),
                pvl(2.62, 0.20, 5.17, 1.7918, -1.7918),
                pvl(2.62, 0.20, 7.00, 2.9065, -2.9065),
                pvl(2.62, 0.30, 8.00, -0.1458, -3.0481),
                pvl(5.26, 0.35, 34.0, 2.8101, -2.8101),
                pvl(4.18, 0.35, 11.0, 4.5205, 0.54092),
                pvl(5.26, 0.35, 34.0, 3.0196, -3.0196),
            ]),
        }
    }

    /// Whether every joint is strictly inside its position limits (and finite).
    pub fn contains(&self, q: &Joints) -> bool {
        (0..7).all(|i| q[i] > self.q_min[i] && q[i] < self.q_max[i])
    }

    /// Checks that `q` is finite and strictly within the position limits.
    ///
    /// # Errors
    /// [`FrankaError::NonFinite`] or [`FrankaError::JointOutOfLimits`] naming the joint.
    pub fn check(&self, q: &Joints) -> Result<()> {
        for (i, &v) in q.iter().enumerate() {
            crate::error::check_finite("joint angle", v)?;
            if !(v > self.q_min[i] && v < self.q_max[i]) {
                return Err(FrankaError::JointOutOfLimits {
                    joint: i + 1,
                    value: v,
                    min: self.q_min[i],
                    max: self.q_max[i],
                });
            }
        }
        Ok(())
    }

    /// Smallest distance to a position limit over all joints, as a fraction of
    /// that joint's range (0 at a limit, 0.5 at the middle; negative outside).
    pub fn margin(&self, q: &Joints) -> f64 {
        (0..7)
            .map(|i| {
                (q[i] - self.q_min[i]).min(self.q_max[i] - q[i]) / (self.q_max[i] - self.q_min[i])
            })
            .fold(f64::INFINITY, f64::min)
    }

    /// The allowed velocity interval `(lower, upper)` (rad/s) of every joint at
    /// position `q`: `(-dq_max, dq_max)`, tightened by the position-dependent
    /// law where the model has one.
    pub fn velocity_bounds(&self, q: &Joints) -> (Joints, Joints) {
        let mut lo = self.dq_max.map(|v| -v);
        let mut up = self.dq_max;
        if let Some(law) = &self.velocity_law {
            for i in 0..7 {
                let (l, u) = law[i].bounds(q[i]);
                lo[i] = lo[i].max(l);
                up[i] = up[i].min(u);
            }
        }
        (lo, up)
    }

    /// Position limits tightened to where the position-dependent velocity law
    /// still allows at least `min_velocity` (rad/s) toward each limit (the
    /// FR3's upper law is 0 beyond `upper_position - offset^2 / deceleration`,
    /// e.g. q7 > 3.016 rad, inside its position limit 3.0508). Joints moving
    /// into those bands cannot be timed, so the planner solves IK within
    /// these limits. Without a law the limits are returned unchanged.
    pub fn motion_limits(&self, min_velocity: f64) -> JointLimits {
        let mut out = self.clone();
        if let Some(law) = &self.velocity_law {
            let v = min_velocity.max(0.0);
            for i in 0..7 {
                let band = (law[i].velocity_offset + v).powi(2) / law[i].deceleration;
                out.q_max[i] = out.q_max[i].min(law[i].upper_position - band);
                out.q_min[i] = out.q_min[i].max(law[i].lower_position + band);
            }
        }
        out
    }

    /// Wraps `angle` by multiples of 2 pi into joint `joint`'s open limit
    /// interval (0-based index), or `None` when no representative fits.
    /// Every joint's range is narrower than 2 pi, so the answer is unique.
    pub fn wrap_into(&self, joint: usize, angle: f64) -> Option<f64> {
        use std::f64::consts::TAU;
        let (lo, hi) = (self.q_min[joint], self.q_max[joint]);
        let k = ((lo - angle) / TAU).ceil();
        let a = angle + k * TAU;
        let a = if a <= lo { a + TAU } else { a };
        (a > lo && a < hi).then_some(a)
    }
}
