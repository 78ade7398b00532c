//! The paper's frame rules: from a keypoint quadruplet to an
//! [`AffordanceFrame`], one rule per affordance.
//!
//! Source: paper, Sec. VI "Keypoint Interpretation" (the list "Grasp /
//! Contain and scoop / Wrap-grasp / Cut") of "3D Affordance Keypoint
//! Detection for Robotic Manipulation"; the x axis is always the part's
//! principal axis and every frame is right-handed and orthonormal.
//! With `c` the mean of kp1..kp4, "y from kpA -> kpB" meaning
//! `y = normalize(kpB - kpA)` and "x from y and kpA, kpB" the Gram-Schmidt
//! step `x = normalize(d - (d . y) y)` with `d = kpB - kpA`:
//!
//! | affordance | origin | task axis | Gram-Schmidt | cross product | extras |
//! |---|---|---|---|---|---|
//! | grasp | c | y from kp3 -> kp4 | x from kp1, kp2 | z = x × y | `width_m` = \|kp3 - kp4\| |
//! | contain, scoop | c | y from kp3 -> kp4 | z from kp1, kp2 | x = y × z | `opening_center` = c, `opening_size_m` = [\|kp1 - kp2\|, \|kp3 - kp4\|] |
//! | wrap-grasp | (kp3 + kp4) / 2 | y from kp1 -> kp2 | x from kp3, kp4 | z = x × y | `width_m` = \|kp1 - kp2\| |
//! | cut | c | y from kp1 -> kp2 | x from kp3, kp4 | z = x × y | `contact` = kp2, `direction` = y |
//! | pound (ours) | c | y from kp1 -> kp2 | x from kp3, kp4 | z = x × y | `contact` = kp2, `direction` = y |
//!
//! The paper does not state cut's origin; like grasp, contain and scoop it
//! is `c`.
//!
//! **Pound** has no rule in the paper. Ours follows cut, the other tool head
//! with an operating direction, using affkp's pound keypoints (kp1 on
//! the back of the head, kp2 the centre of the striking face, kp3 where the
//! handle joins the head, kp4 opposite it): the striking direction kp1 ->
//! kp2 is the task axis y, as every task direction in the paper is y; the
//! handle connection kp3 -> kp4 (the handle's line continued through the
//! head) completes x by Gram-Schmidt, so x points from the handle into the
//! head and fixes the head's roll about the striking direction; z = x × y is
//! the normal of the head's side. The striking point kp2 is the `contact`
//! extra and the striking direction the `direction` extra, so a task
//! places `contact` on the target and moves along `direction`, exactly as
//! for cut. A hammer head is often longest along the striking direction;
//! we still keep that direction on y and call the handle line the head's
//! principal axis x, because the paper reserves y for the task axis and the
//! handle line is what tells the head's orientation about it.

use affkp_core::{Affordance, Keypoints};
use nalgebra::{Isometry3, Point3, Rotation3, Translation3, Unit, UnitQuaternion, Vector3};

use crate::axis::Axis;
use crate::error::{FrameError, Result};
use crate::frame::AffordanceFrame;
use crate::tolerance::FrameTolerance;

/// Largest accepted keypoint coordinate magnitude, metres (affkp-core's
/// bound, 1e4 m, shared by every reader). Larger values are unit errors and
/// would overflow the squared norms of the rules.
pub const MAX_COORDINATE_M: f64 = affkp_core::MAX_COORDINATE_M;

/// The frame of a region with the default [`FrameTolerance`], by the
/// paper's rule for `affordance` (see the [module docs](self)).
///
/// # Errors
/// As [`frame_from_with`].
pub fn frame_from(affordance: Affordance, keypoints: &Keypoints) -> Result<AffordanceFrame> {
    frame_from_with(affordance, keypoints, &FrameTolerance::default())
}

/// The frame of a region by the paper's rule for `affordance` (see the
/// [module docs](self)), with degeneracy thresholds `tolerance`.
///
/// The keypoints are used exactly in the order given; for the frame a task
/// should prefer among symmetric orderings use
/// [`preferred_frame`](crate::preferred_frame).
///
/// # Errors
/// - [`FrameError::NoFrameRule`] for background;
/// - [`FrameError::InvalidParameter`] for an invalid `tolerance`;
/// - [`FrameError::NonFiniteKeypoint`] / [`FrameError::KeypointOutOfRange`]
///   naming the first bad coordinate;
/// - [`FrameError::CoincidentKeypoints`] when the task-axis pair or the
///   Gram-Schmidt pair is not farther apart than
///   `tolerance.min_separation_m`;
/// - [`FrameError::ParallelToAxis`] when the Gram-Schmidt pair lies within
///   `tolerance.min_angle_rad` of the task axis line.
pub fn frame_from_with(
    affordance: Affordance,
    keypoints: &Keypoints,
    tolerance: &FrameTolerance,
) -> Result<AffordanceFrame> {
    tolerance.validate()?;
    check_coordinates(keypoints)?;
    let axes = AxisBuilder {
        points: keypoints.points(),
        tolerance,
    };
    let p = keypoints.points();
    let c = keypoints.center();
    let mut frame = match affordance {
        Affordance::Background => return Err(FrameError::NoFrameRule { affordance }),
        Affordance::Grasp => {
            let (y, width) = axes.unit(3, 4)?;
            let x = axes.orthogonal(1, 2, &y, Axis::Y)?;
            let mut f = build(affordance, c, x, y, x.cross(&y));
            f.width_m = Some(width);
            f
        }
        Affordance::Contain | Affordance::Scoop => {
            let (y, short) = axes.unit(3, 4)?;
            let z = axes.orthogonal(1, 2, &y, Axis::Y)?;
            let mut f = build(affordance, c, y.cross(&z), y, z);
            f.opening_center = Some(c);
            f.opening_size_m = Some([(p[1] - p[0]).norm(), short]);
            f
        }
        Affordance::WrapGrasp => {
            let (y, width) = axes.unit(1, 2)?;
            let x = axes.orthogonal(3, 4, &y, Axis::Y)?;
            let origin = nalgebra::center(&p[2], &p[3]);
            let mut f = build(affordance, origin, x, y, x.cross(&y));
            f.width_m = Some(width);
            f
        }
        Affordance::Cut | Affordance::Pound => {
            let (y, _) = axes.unit(1, 2)?;
            let x = axes.orthogonal(3, 4, &y, Axis::Y)?;
            let mut f = build(affordance, c, x, y, x.cross(&y));
            f.contact = Some(p[1]);
            f.direction = Some(Unit::new_unchecked(y));
            f
        }
    };
    // The cross product of two orthonormal vectors is unit up to rounding;
    // renormalising the quaternion keeps long chains of transforms exact.
    frame.pose.rotation.renormalize();
    Ok(frame)
}

fn build(
    affordance: Affordance,
    origin: Point3<f64>,
    x: Vector3<f64>,
    y: Vector3<f64>,
    z: Vector3<f64>,
) -> AffordanceFrame {
    let r = Rotation3::from_basis_unchecked(&[x, y, z]);
    let pose = Isometry3::from_parts(
        Translation3::from(origin.coords),
        UnitQuaternion::from_rotation_matrix(&r),
    );
    AffordanceFrame::new(affordance, pose)
}

fn check_coordinates(keypoints: &Keypoints) -> Result<()> {
    for (j, p) in keypoints.points().iter().enumerate() {
        for (coordinate, &value) in ['x', 'y', 'z'].into_iter().zip(p.iter()) {
            if !value.is_finite() {
                return Err(FrameError::NonFiniteKeypoint {
                    keypoint: j + 1,
                    coordinate,
                    value,
                });
            }
            if value.abs() > MAX_COORDINATE_M {
                return Err(FrameError::KeypointOutOfRange {
                    keypoint: j + 1,
                    coordinate,
                    value,
                    max_m: MAX_COORDINATE_M,
                });
            }
        }
    }
    Ok(())
}

/// The two axis steps of every rule, with the degeneracy checks.
struct AxisBuilder<'a> {
    points: &'a [Point3<f64>; 4],
    tolerance: &'a FrameTolerance,
}

impl AxisBuilder<'_> {
    /// `kp_b - kp_a` (1-based indices) and its length, after checking the
    /// pair is not coincident.
    fn difference(&self, a: usize, b: usize) -> Result<(Vector3<f64>, f64)> {
        let d = self.points[b - 1] - self.points[a - 1];
        let len = d.norm();
        // `<=` also rejects a zero length at zero tolerance; `len` is never
        // NaN because the coordinates were checked finite and bounded.
        if len <= self.tolerance.min_separation_m {
            return Err(FrameError::CoincidentKeypoints {
                first: a,
                second: b,
                distance_m: len,
                min_m: self.tolerance.min_separation_m,
            });
        }
        Ok((d, len))
    }

    /// "axis from kp_a -> kp_b": the unit difference and the pair's distance.
    fn unit(&self, a: usize, b: usize) -> Result<(Vector3<f64>, f64)> {
        let (d, len) = self.difference(a, b)?;
        Ok((d / len, len))
    }

    /// "axis from `task` and kp_a, kp_b": the component of `kp_b - kp_a`
    /// orthogonal to the unit `task` axis, normalised (Gram-Schmidt).
    fn orthogonal(
        &self,
        a: usize,
        b: usize,
        task: &Vector3<f64>,
        task_axis: Axis,
    ) -> Result<Vector3<f64>> {
        let (d, len) = self.difference(a, b)?;
        let perp = d - task * d.dot(task);
        let perp_len = perp.norm();
        // sin of the angle between the pair and the task axis line.
        let sin = perp_len / len;
        if sin <= self.tolerance.min_angle_rad.sin() {
            return Err(FrameError::ParallelToAxis {
                first: a,
                second: b,
                axis: task_axis,
                angle_rad: sin.min(1.0).asin(),
                min_rad: self.tolerance.min_angle_rad,
            });
        }
        Ok(perp / perp_len)
    }
}
