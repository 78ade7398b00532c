//! Extent refinement: each keypoint pair moved out (or in) to the region's
//! extent along the pair's axis.
//!
//! Every keypoint of the affkp conventions is an end of the part along one
//! of two axes (a handle's free end and its junction, a blade's spine and
//! edge, a rim's diameter ends, a head's back and striking face), on the
//! visible surface. A network's offsets fall short of distant keypoints
//! (an L1 regression returns the conditional median where a point cannot
//! see how far the keypoint lies), so voted pairs come out too close
//! together. The region's own points show where the part ends: along the
//! line through the voted pair, the members within a cylinder around it
//! span the part, and a low and a high quantile of their positions along
//! the line are the pair's ends.

use affkp_core::{Affordance, Region};
use nalgebra::{Point3, Vector3};
use ndarray::ArrayView2;
use serde::{Deserialize, Serialize};

use crate::error::{Result, VoteError};
use crate::scalar::VoteScalar;

/// Parameters of [`refine_extents`]. JSON uses the field names; missing
/// fields take their defaults.
///
/// ```
/// use affkp_vote::ExtentRefinement;
/// let e: ExtentRefinement = serde_json::from_str(r#"{"quantile": 0.1}"#).unwrap();
/// assert_eq!(e, ExtentRefinement { quantile: 0.1, ..ExtentRefinement::default() });
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ExtentRefinement {
    /// The classes whose regions are refined (default: all six).
    pub affordances: Vec<Affordance>,
    /// Which pairs are refined: `[kp1-kp2, kp3-kp4]` (default both).
    pub pairs: [bool; 2],
    /// Radius of the cylinder around the pair's line, as a share of the
    /// pair's length (default 0.25).
    pub radius_share: f64,
    /// The cylinder's least radius in metres (default 0.005).
    pub min_radius_m: f64,
    /// The share of the cylinder's members beyond each end (default 0.05):
    /// the ends are the `quantile` and `1 - quantile` quantiles of the
    /// members' positions along the line, in [0, 0.5).
    pub quantile: f64,
    /// How far each keypoint moves toward its end, in [0, 1] (default 1:
    /// all the way; 0 leaves it).
    pub strength: f64,
    /// Cylinders with fewer members leave their pair as voted (default 5).
    pub min_points: usize,
    /// Whether a pair's axis is taken across the other pair (default
    /// false: along the voted pair). The conventions make the two pairs
    /// perpendicular in every class; where a pair's side cannot be seen
    /// (a blade's spine and edge, a head's back and face), its voted
    /// keypoints collapse toward the middle and their difference points
    /// anywhere, while the other pair's axis is sound. Across: the unit
    /// vector perpendicular to the other pair's voted axis in the plane
    /// of the region (whose normal is the members' least principal axis),
    /// signed to agree with the voted pair.
    pub across: bool,
    /// Share in [0, 1] of the way the refined pair then moves along the
    /// other pair's axis toward the other pair's midpoint (default 0). The
    /// conventions put each pair across the middle of the other (a
    /// handle's contact points at its middle, a blade's spine and edge
    /// half way along it, a rim's two diameters through its centre, a
    /// head's back and face half way across it): a pair voted off the
    /// middle is moved back.
    pub centring: f64,
    /// Whether a pair's axis is the members' principal axis (their
    /// largest-variance direction, signed to agree with the voted pair;
    /// default false). For parts longer along the pair than across it (a
    /// hammer's head from its back to its face) the points show the axis
    /// that the collapsed vote does not. Not with `across`.
    pub principal: bool,
}

impl Default for ExtentRefinement {
    fn default() -> Self {
        ExtentRefinement {
            affordances: Affordance::ALL[1..].to_vec(),
            pairs: [true, true],
            radius_share: 0.25,
            min_radius_m: 0.005,
            quantile: 0.05,
            strength: 1.0,
            min_points: 5,
            across: false,
            centring: 0.0,
            principal: false,
        }
    }
}

impl ExtentRefinement {
    /// Checks every parameter.
    ///
    /// # Errors
    /// [`VoteError::InvalidConfig`] naming the field.
    pub fn validate(&self) -> Result<()> {
        let bad = |field, value: f64, reason| VoteError::InvalidConfig {
            field,
            value: value.to_string(),
            reason,
        };
        if !(self.radius_share.is_finite() && (0.0..=10.0).contains(&self.radius_share)) {
            return Err(bad(
                "extent.radius_share",
                self.radius_share,
                "must be in [0, 10]",
            ));
        }
        if !(self.min_radius_m.is_finite() && (0.0..=1.0).contains(&self.min_radius_m)) {
            return Err(bad(
                "extent.min_radius_m",
                self.min_radius_m,
                "must be in [0, 1] metres",
            ));
        }
        if !(0.0..0.5).contains(&self.quantile) {
            return Err(bad("extent.quantile", self.quantile, "must be in [0, 0.5)"));
        }
        if !(0.0..=1.0).contains(&self.strength) {
            return Err(bad("extent.strength", self.strength, "must be in [0, 1]"));
        }
        if !(0.0..=1.0).contains(&self.centring) {
            return Err(bad("extent.centring", self.centring, "must be in [0, 1]"));
        }
        if self.across && self.principal {
            return Err(VoteError::InvalidConfig {
                field: "extent.principal",
                value: "true".into(),
                reason: "one axis per refinement: not with extent.across",
            });
        }
        Ok(())
    }
}

/// Moves each refined pair of each region to the region's extent along the
/// pair's axis (see the module docs), in place.
///
/// For a pair `(a, b)`, as the refinement receives it: the axis `u`, the
/// unit vector along `b - a` (with `across`, the one across the other
/// pair; with `principal`, the members' principal axis; both signed like
/// `b - a`), through the midpoint `m`, and the pair's
/// length `L = (b - a) · u`; the region's members `x` within `max(L *
/// radius_share, min_radius_m)` of that line, at positions `t = (x - m) ·
/// u`; their `quantile` and `1 - quantile` quantiles `t_lo <= t_hi` (the
/// nearest-rank order statistics). Then `a += strength * (t_lo + L / 2) *
/// u` and `b += strength * (t_hi - L / 2) * u`: each keypoint moves along
/// the axis only, its distance from the line kept. With `centring` `c`
/// above 0 the pair then moves along the other pair's unit axis `w` by
/// `c * (m' - m) · w`, with `m'` the other pair's midpoint and `m` the
/// moved pair's. Both pairs' axes and midpoints come from the keypoints
/// as received, before either pair moves. A pair whose keypoints
/// coincide, or whose cylinder holds fewer than `min_points` members, is
/// left; so are regions without member indices. The pair's order is kept
/// (`a` takes the low end), so a later orientation ([`Region`] swaps) is
/// unaffected.
///
/// ```
/// use affkp_core::{Affordance, Keypoints, Region};
/// use affkp_vote::{refine_extents, ExtentRefinement};
/// use nalgebra::Point3;
/// use ndarray::Array2;
/// // A handle from x = 0 to x = 0.1 m; its voted ends fell short, at 0.02 and 0.08.
/// let points = Array2::from_shape_fn((101, 3), |(i, a)| if a == 0 { i as f64 * 0.001 } else { 0.0 });
/// let kp = Keypoints::new([
///     Point3::new(0.02, 0.0, 0.0), Point3::new(0.08, 0.0, 0.0),
///     Point3::new(0.05, -0.01, 0.0), Point3::new(0.05, 0.01, 0.0),
/// ]);
/// let mut regions = vec![Region::new(Affordance::Grasp, kp, (0..101).collect(), 1.0)];
/// let config = ExtentRefinement { quantile: 0.0, pairs: [true, false], ..Default::default() };
/// refine_extents(&mut regions, points.view(), &config).unwrap();
/// assert!((regions[0].keypoints.0[0].x - 0.0).abs() < 1e-12);
/// assert!((regions[0].keypoints.0[1].x - 0.1).abs() < 1e-12);
/// ```
///
/// # Errors
/// [`VoteError::ShapeMismatch`] for points that are not `[N, 3]`, or a
/// member index beyond them; invalid parameters (see
/// [`ExtentRefinement::validate`]).
pub fn refine_extents<T: VoteScalar>(
    regions: &mut [Region],
    points: ArrayView2<'_, T>,
    config: &ExtentRefinement,
) -> Result<()> {
    config.validate()?;
    if points.ncols() != 3 {
        return Err(VoteError::ShapeMismatch {
            what: "points",
            actual: points.shape().to_vec(),
            expected: "[N, 3]".into(),
        });
    }
    let n = points.nrows();
    let mut ts = Vec::new();
    for region in regions.iter_mut() {
        if !config.affordances.contains(&region.affordance) {
            continue;
        }
        if let Some(&bad) = region.members.iter().find(|&&i| i >= n) {
            return Err(VoteError::ShapeMismatch {
                what: "region members",
                actual: vec![bad],
                expected: format!("indices below {n}"),
            });
        }
        refine_region(region, points, config, &mut ts);
    }
    Ok(())
}

/// [`refine_extents`] on one region of a class `config` names, whose
/// members index into `points` `[N, 3]`, with a valid `config` (the
/// caller checked all three); `ts` is scratch space.
pub(crate) fn refine_region<T: VoteScalar>(
    region: &mut Region,
    points: ArrayView2<'_, T>,
    config: &ExtentRefinement,
    ts: &mut Vec<f64>,
) {
    // Both axes from the voted keypoints, before either pair moves; the
    // members' principal axes once for both pairs.
    let voted = region.keypoints.0;
    let axes = (config.principal || config.across)
        .then(|| principal_axes(&region.members, points))
        .flatten();
    for (p, _) in config.pairs.iter().enumerate().filter(|(_, on)| **on) {
        let (ia, ib) = (2 * p, 2 * p + 1);
        let (a, b) = (voted[ia], voted[ib]);
        let d = b - a;
        let u = if config.principal || config.across {
            let Some((largest, least)) = axes else {
                continue;
            };
            let axis = if config.principal {
                Some(largest)
            } else {
                // Across the other pair, in the members' plane.
                let other = voted[3 - 2 * p] - voted[2 - 2 * p];
                least.cross(&other).try_normalize(1e-12)
            };
            match axis {
                Some(u) => signed_like(u, &d),
                None => continue,
            }
        } else {
            let len = d.norm();
            if !(len > 1e-9 && len.is_finite()) {
                continue;
            }
            d / len
        };
        // The pair's length along its axis (the voted length when the
        // axis is the voted direction).
        let len = d.dot(&u);
        let m = nalgebra::center(&a, &b);
        let r2 = (len.abs() * config.radius_share)
            .max(config.min_radius_m)
            .powi(2);
        ts.clear();
        for &i in &region.members {
            let x = Point3::new(
                points[[i, 0]].to_f64(),
                points[[i, 1]].to_f64(),
                points[[i, 2]].to_f64(),
            );
            let v: Vector3<f64> = x - m;
            let t = v.dot(&u);
            if v.norm_squared() - t * t <= r2 && t.is_finite() {
                ts.push(t);
            }
        }
        if ts.len() < config.min_points.max(1) {
            continue;
        }
        let last = ts.len() - 1;
        let k = ((config.quantile * ts.len() as f64).floor() as usize).min(last);
        let lo = *ts.select_nth_unstable_by(k, f64::total_cmp).1;
        let hi = *ts.select_nth_unstable_by(last - k, f64::total_cmp).1;
        let s = config.strength;
        let (mut a, mut b) = (
            a + u * (s * (lo + len / 2.0)),
            b + u * (s * (hi - len / 2.0)),
        );
        if config.centring > 0.0 {
            let (oa, ob) = (voted[2 - 2 * p], voted[3 - 2 * p]);
            if let Some(uo) = (ob - oa).try_normalize(1e-9) {
                let gap = (nalgebra::center(&oa, &ob) - nalgebra::center(&a, &b)).dot(&uo);
                let shift = uo * (config.centring * gap);
                (a, b) = (a + shift, b + shift);
            }
        }
        region.keypoints.0[ia] = a;
        region.keypoints.0[ib] = b;
    }
}

/// `u` or `-u`, whichever agrees with `voted` (ties: `u`).
fn signed_like(u: Vector3<f64>, voted: &Vector3<f64>) -> Vector3<f64> {
    if u.dot(voted) < 0.0 { -u } else { u }
}

/// The members' principal axes of largest and of least variance, as
/// nalgebra's `symmetric_eigen` gives them (either sign): with
/// `principal` the first is a pair's axis, with `across` the second is
/// the normal of the region's plane, the axis running across the other
/// pair within it. `None` for fewer than three members or non-finite
/// points.
fn principal_axes<T: VoteScalar>(
    members: &[usize],
    points: ArrayView2<'_, T>,
) -> Option<(Vector3<f64>, Vector3<f64>)> {
    if members.len() < 3 {
        return None;
    }
    let at = |i: usize| {
        Vector3::new(
            points[[i, 0]].to_f64(),
            points[[i, 1]].to_f64(),
            points[[i, 2]].to_f64(),
        )
    };
    let mean = members.iter().map(|&i| at(i)).sum::<Vector3<f64>>() / members.len() as f64;
    let cov = members
        .iter()
        .map(|&i| {
            let v = at(i) - mean;
            v * v.transpose()
        })
        .sum::<nalgebra::Matrix3<f64>>();
    if !cov.iter().all(|v| v.is_finite()) {
        return None;
    }
    let eig = cov.symmetric_eigen();
    let axis = |k: usize| eig.eigenvectors.column(k).into_owned();
    Some((axis(eig.eigenvalues.imax()), axis(eig.eigenvalues.imin())))
}
