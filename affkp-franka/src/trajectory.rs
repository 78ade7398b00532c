//! Time parametrisation of joint waypoints within velocity and acceleration
//! limits.
//!
//! Between consecutive waypoints the arm moves on the straight joint-space
//! line `q(t) = q_a + s(t) (q_b - q_a)`, stopping at every waypoint (the
//! task waypoints are where the gripper acts or the motion changes
//! direction). `s` follows the time-optimal trapezoidal (bang-coast-bang)
//! profile under `|ds/dt| <= V = min_i v_i / |dq_i|` and
//! `|d2s/dt2| <= A = min_i a_i / |dq_i|`, which is the synchronised
//! multi-joint trapezoid of Biagiotti & Melchiorri, "Trajectory Planning for
//! Automatic Machines and Robots" (2008), section 3.2 and 5.1. For the FR3,
//! whose velocity limits depend on the position, the segment is then slowed
//! down uniformly (time scaling `t -> k t` divides velocities by `k` and
//! accelerations by `k^2`) until every densely checked point is within the
//! position-dependent bound. Jerk is not limited (the profile's acceleration
//! steps); libfranka's rate limiter or a higher-order profile must smooth it
//! before streaming at 1 kHz.

use serde::{Deserialize, Serialize};

use crate::error::{FrankaError, Result};
use crate::limits::{JointLimits, Joints};

/// Scaling of the limits and the output sampling.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrajectoryConfig {
    /// Fraction of the velocity limits used, in (0, 1].
    pub velocity_scale: f64,
    /// Fraction of the acceleration limits used, in (0, 1].
    pub acceleration_scale: f64,
    /// Period of [`Trajectory::samples`] (s).
    pub sample_period_s: f64,
}

impl Default for TrajectoryConfig {
    fn default() -> Self {
        Self {
            velocity_scale: 0.5,
            acceleration_scale: 0.5,
            sample_period_s: 0.01,
        }
    }
}

/// Shortest sample period accepted (s): libfranka's 1 kHz control rate.
pub const MIN_SAMPLE_PERIOD_S: f64 = 1e-3;

/// Most samples a trajectory may have (100 s at 1 kHz, 1000 s at the
/// default 10 ms): [`Trajectory::new`] refuses a trajectory longer than
/// this many periods, which bounds [`Trajectory::samples`].
pub const MAX_TRAJECTORY_SAMPLES: f64 = 1.0e5;

impl TrajectoryConfig {
    /// Checks the scales (in (0, 1]) and the period (in [1 ms, 1 s]).
    ///
    /// # Errors
    /// [`FrankaError::InvalidParameter`] naming the field.
    pub fn validate(&self) -> Result<()> {
        for (name, v) in [
            ("velocity_scale", self.velocity_scale),
            ("acceleration_scale", self.acceleration_scale),
        ] {
            if !(v > 0.0 && v <= 1.0) {
                return Err(FrankaError::InvalidParameter {
                    name,
                    value: v,
                    reason: "must be in (0, 1]",
                });
            }
        }
        if !(self.sample_period_s.is_finite()
            && (MIN_SAMPLE_PERIOD_S..=1.0).contains(&self.sample_period_s))
        {
            return Err(FrankaError::InvalidParameter {
                name: "sample_period_s",
                value: self.sample_period_s,
                reason: "must be in [0.001, 1] s (libfranka runs at 1 kHz)",
            });
        }
        Ok(())
    }
}

/// A joint waypoint and how long to stay there after arriving (for the
/// gripper to act, or to hold a lifted object).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct JointWaypoint {
    /// Joint angles (rad).
    pub q: Joints,
    /// Dwell time at this waypoint (s).
    pub dwell_s: f64,
}

/// One state of the trajectory.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrajectorySample {
    /// Time from the start (s).
    pub t: f64,
    /// Joint positions (rad).
    pub q: Joints,
    /// Joint velocities (rad/s).
    pub dq: Joints,
    /// Joint accelerations (rad/s^2).
    pub ddq: Joints,
}

/// One rest-to-rest straight-line segment (or a dwell when `delta` is 0).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Segment {
    start_t: f64,
    from: Joints,
    delta: Joints,
    duration: f64,
    /// Acceleration of `s` (1/s^2) and duration of its acceleration phase (s).
    acc: f64,
    t_acc: f64,
}

impl Segment {
    /// `(s, ds, dds)` at local time `t` in `[0, duration]`.
    fn profile(&self, t: f64) -> (f64, f64, f64) {
        if self.acc == 0.0 {
            return (0.0, 0.0, 0.0);
        }
        let t = t.clamp(0.0, self.duration);
        let (a, ta, tt) = (self.acc, self.t_acc, self.duration);
        let vp = a * ta;
        if t < ta {
            (0.5 * a * t * t, a * t, a)
        } else if t <= tt - ta {
            (0.5 * a * ta * ta + vp * (t - ta), vp, 0.0)
        } else {
            let r = tt - t;
            (1.0 - 0.5 * a * r * r, a * r, -a)
        }
    }

    fn state(&self, t: f64) -> (Joints, Joints, Joints) {
        let (s, ds, dds) = self.profile(t);
        (
            std::array::from_fn(|i| self.from[i] + self.delta[i] * s),
            std::array::from_fn(|i| self.delta[i] * ds),
            std::array::from_fn(|i| self.delta[i] * dds),
        )
    }
}

/// A time-parametrised joint trajectory through waypoints.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    segments: Vec<Segment>,
    start_q: Joints,
    waypoint_times: Vec<f64>,
    duration: f64,
    sample_period_s: f64,
}

/// The trapezoid for `s` in [0, 1] under `|ds| <= v`, `|dds| <= a`:
/// `(acceleration, acceleration time, duration)`.
fn trapezoid(v: f64, a: f64) -> (f64, f64, f64) {
    if v * v >= a {
        // Triangular: the peak velocity sqrt(a) stays below v.
        let ta = (1.0 / a).sqrt();
        (a, ta, 2.0 * ta)
    } else {
        let ta = v / a;
        (a, ta, 1.0 / v + ta)
    }
}

impl Trajectory {
    /// Times the waypoints (every one must be within the position limits).
    ///
    /// # Errors
    /// [`FrankaError::JointOutOfLimits`] / [`FrankaError::NonFinite`] for a bad
    /// waypoint, [`FrankaError::InvalidParameter`] for a bad config, and
    /// [`FrankaError::Trajectory`] when a segment cannot move within the FR3's
    /// position-dependent velocity limits (it ends where moving on is not allowed).
    pub fn new(
        waypoints: &[JointWaypoint],
        limits: &JointLimits,
        config: &TrajectoryConfig,
    ) -> Result<Self> {
        config.validate()?;
        for i in 0..7 {
            for (name, v) in [("dq_max", limits.dq_max[i]), ("ddq_max", limits.ddq_max[i])] {
                if !(v > 0.0 && v.is_finite()) {
                    return Err(FrankaError::InvalidParameter {
                        name,
                        value: v,
                        reason: "limits must be finite and > 0",
                    });
                }
            }
        }
        if waypoints.is_empty() {
            return Err(FrankaError::Trajectory {
                segment: 0,
                reason: "no waypoints".to_string(),
            });
        }
        for w in waypoints {
            limits.check(&w.q)?;
            if !(w.dwell_s >= 0.0 && w.dwell_s.is_finite()) {
                return Err(FrankaError::InvalidParameter {
                    name: "dwell_s",
                    value: w.dwell_s,
                    reason: "must be >= 0",
                });
            }
        }
        let mut segments = Vec::new();
        let mut waypoint_times = Vec::with_capacity(waypoints.len());
        let mut t = 0.0;
        let dwell = |t: f64, q: Joints, d: f64| Segment {
            start_t: t,
            from: q,
            delta: [0.0; 7],
            duration: d,
            acc: 0.0,
            t_acc: 0.0,
        };
        waypoint_times.push(0.0);
        if waypoints[0].dwell_s > 0.0 {
            segments.push(dwell(t, waypoints[0].q, waypoints[0].dwell_s));
            t += waypoints[0].dwell_s;
        }
        for (k, pair) in waypoints.windows(2).enumerate() {
            let (a, b) = (pair[0].q, pair[1].q);
            let delta: Joints = std::array::from_fn(|i| b[i] - a[i]);
            let mut v = f64::INFINITY;
            let mut acc = f64::INFINITY;
            for i in 0..7 {
                let d = delta[i].abs();
                if d > 0.0 {
                    v = v.min(config.velocity_scale * limits.dq_max[i] / d);
                    acc = acc.min(config.acceleration_scale * limits.ddq_max[i] / d);
                }
            }
            if v.is_finite() {
                let (mut a_s, mut ta, mut dur) = trapezoid(v, acc);
                if limits.velocity_law.is_some() {
                    let seg = Segment {
                        start_t: 0.0,
                        from: a,
                        delta,
                        duration: dur,
                        acc: a_s,
                        t_acc: ta,
                    };
                    let k_scale = Self::velocity_law_scale(&seg, limits, config.velocity_scale)
                        .map_err(|reason| FrankaError::Trajectory { segment: k, reason })?;
                    if k_scale > 1.0 {
                        a_s /= k_scale * k_scale;
                        ta *= k_scale;
                        dur *= k_scale;
                    }
                }
                segments.push(Segment {
                    start_t: t,
                    from: a,
                    delta,
                    duration: dur,
                    acc: a_s,
                    t_acc: ta,
                });
                t += dur;
            }
            waypoint_times.push(t);
            if pair[1].dwell_s > 0.0 {
                segments.push(dwell(t, b, pair[1].dwell_s));
                t += pair[1].dwell_s;
            }
        }
        let samples = t / config.sample_period_s;
        if samples.is_nan() || samples > MAX_TRAJECTORY_SAMPLES {
            return Err(FrankaError::InvalidParameter {
                name: "sample_period_s",
                value: config.sample_period_s,
                reason: "gives more than 100000 samples for this trajectory (the limit); use a longer period or faster scales",
            });
        }
        Ok(Self {
            segments,
            start_q: waypoints[0].q,
            waypoint_times,
            duration: t,
            sample_period_s: config.sample_period_s,
        })
    }

    /// Time scaling (>= 1) that brings a segment within the position-dependent
    /// velocity bounds, checked at 400 evenly spaced points and at 2 x 200
    /// points that crowd quadratically toward both ends (where the speed of
    /// a trapezoid goes like the square root of the distance and the bound
    /// only linearly, so their ratio peaks close to the end), plus a 1 %
    /// margin. Uniform time scaling divides the speed at every point of the
    /// path by the same factor, so one pass suffices.
    fn velocity_law_scale(
        seg: &Segment,
        limits: &JointLimits,
        scale: f64,
    ) -> std::result::Result<f64, String> {
        const N: usize = 400;
        const M: usize = 200;
        let even = (1..N).map(|n| n as f64 / N as f64);
        let ends = (1..M).flat_map(|n| {
            let x = (n as f64 / M as f64).powi(2) * 0.05;
            [x, 1.0 - x]
        });
        let mut k: f64 = 1.0;
        for f in even.chain(ends) {
            let (q, dq, _) = seg.state(seg.duration * f);
            let (lo, up) = limits.velocity_bounds(&q);
            for i in 0..7 {
                let bound = scale * if dq[i] > 0.0 { up[i] } else { -lo[i] };
                let need = dq[i].abs();
                if need == 0.0 {
                    continue;
                }
                if bound <= 0.0 {
                    return Err(format!(
                        "joint {} must move at q = {:.4} rad where its FR3 velocity limit in that direction is 0",
                        i + 1,
                        q[i]
                    ));
                }
                k = k.max(need / bound * 1.01);
            }
        }
        Ok(k)
    }

    /// Total duration (s).
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// Arrival time of every waypoint (s).
    pub fn waypoint_times(&self) -> &[f64] {
        &self.waypoint_times
    }

    /// The state at time `t` (clamped to `[0, duration]`).
    pub fn sample(&self, t: f64) -> TrajectorySample {
        let t = if t.is_finite() {
            t.clamp(0.0, self.duration)
        } else {
            0.0
        };
        let seg = self
            .segments
            .iter()
            .rev()
            .find(|s| s.start_t <= t)
            .or(self.segments.first());
        match seg {
            Some(s) => {
                let (q, dq, ddq) = s.state(t - s.start_t);
                TrajectorySample { t, q, dq, ddq }
            }
            None => TrajectorySample {
                t,
                q: self.start_q,
                dq: [0.0; 7],
                ddq: [0.0; 7],
            },
        }
    }

    /// Samples every `sample_period_s` from 0, plus the final state.
    pub fn samples(&self) -> Vec<TrajectorySample> {
        let n = (self.duration / self.sample_period_s).floor() as usize;
        let mut out: Vec<_> = (0..=n)
            .map(|k| self.sample(k as f64 * self.sample_period_s))
            .collect();
        if out.last().is_none_or(|s| s.t < self.duration) {
            out.push(self.sample(self.duration));
        }
        out
    }
}
