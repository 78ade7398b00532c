//! A round body's axis and radius measured from its region's points, not
//! its keypoints.
//!
//! A wrap-grasp frame's origin is `(kp3 + kp4) / 2` and its width
//! `|kp1 - kp2|` ([`crate::rules`]): four voted keypoints, each a few
//! millimetres off. Where the body is a long cylinder (a sausage, a
//! rolling pin, a bottle lying down) its region's points measure it
//! directly: [`fit_cylinder`] fits the axis line and the radius to them by
//! robust least squares (Levenberg-Marquardt on the points' distances from
//! the surface, Tukey's biweight on the residuals, so that points the
//! segmentation bled onto the table or a neighbour drop out), and
//! [`frame_on_cylinder`] rebuilds the wrap-grasp frame from the fit with
//! the same keypoint convention: the origin on the surface facing the
//! camera at the body's middle, x along the axis, y across it as seen, and
//! `width_m` the distance of kp1 / kp2, which lie across the body at
//! [`ACROSS_FRACTION`] of its radius.
//!
//! Only the visible side of a body is in its points (half a cylinder at
//! best), and a capsule's rounded ends are not on its cylinder: the fit
//! starts from the points' principal axis and the circle across it that
//! most of them lie near (RANSAC over circles through three points, with
//! a fixed seed), refines all five parameters, then leaves out the points
//! within a radius of either end of the inliers' extent (a capsule's caps)
//! and refines again. A body as tall as it is wide (a cup standing) does
//! not give its axis by its points' spread: [`fit_cylinder_along`] starts
//! from a given axis instead, [`fit_round_body`] from the voted frame's x
//! and from the two largest principal axes, keeping the fit with the
//! smallest residual for its radius, and a sphere (a tomato) lies on no
//! cylinder and is refused by that residual ([`MAX_RESIDUAL_SHARE`]).
//! A sausage's 300 points take about 0.23 ms, a cup's
//! ([`fit_round_body`], up to three fits) 1.2 ms (`cargo bench -p
//! affkp-frames --bench frame -- fit_`), next to a network pass of
//! hundreds of milliseconds.

use nalgebra::{Matrix3, Matrix5, Point3, Unit, Vector3, Vector5};

use crate::AffordanceFrame;
use crate::width::{Principal, finite_points};

/// Fewest points [`fit_cylinder`] fits a cylinder to.
pub const MIN_CYLINDER_POINTS: usize = 20;

/// Where a wrap-grasp region's kp1 / kp2 lie across its body, as a share of
/// the body's radius (affkp-core's keypoint convention): a frame's
/// `width_m = |kp1 - kp2|` is `2 * ACROSS_FRACTION * radius`.
pub use affkp_core::ACROSS_FRACTION;

/// Tukey's biweight constant, in robust standard deviations (95 %
/// efficiency at Gaussian noise).
const TUKEY_C: f64 = 4.685;

/// The least robust scale of the residuals the weights use: below it
/// noise-free points would make every small residual an outlier.
const MIN_SCALE_M: f64 = 5e-4;

/// How far [`fit_cylinder_along`]'s fit may turn from the axis it starts
/// from: 25 degrees.
pub const MAX_AXIS_TURN_RAD: f64 = 25.0 * std::f64::consts::PI / 180.0;

/// The largest robust residual [`fit_cylinder_along`] accepts, as a share
/// of the radius. On affkp-data's rendered scenes (true segmentation,
/// 12,288 points, depth noise) cups and mugs fitted with 2.4-3.3 %, and no
/// tomato's fit passed.
pub const MAX_RESIDUAL_SHARE: f64 = 0.08;

/// Circles through three points [`ransac_circle`] tries at most.
const RANSAC_TRIES: usize = 300;

/// Circles through three points [`ransac_circle`] tries at least.
const RANSAC_MIN_TRIES: usize = 30;

/// How near a circle a point must lie to count for it in
/// [`ransac_circle`], metres (a depth camera's noise at half a metre).
const RANSAC_TOLERANCE_M: f64 = 1.5e-3;

/// A step this small (metres and radians) ends a refinement.
const CONVERGED: f64 = 1e-8;

/// Levenberg-Marquardt iterations per refinement, at most.
const MAX_ITERATIONS: usize = 50;

/// A circular cylinder fitted to points ([`fit_cylinder`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cylinder {
    /// The axis point halfway between the inliers' extremes along it.
    pub center: Point3<f64>,
    /// The unit axis (its sign is the points' principal axis', arbitrary).
    pub axis: Unit<Vector3<f64>>,
    /// The radius, metres.
    pub radius: f64,
    /// Half the inliers' extent along the axis, metres.
    pub half_length: f64,
    /// The robust standard deviation (1.4826 median absolute deviation)
    /// of the points' distances from the surface, metres, floored at
    /// 0.5 mm (the scale the fit's weights use).
    pub residual_m: f64,
    /// How many points carry weight in the final fit.
    pub inliers: usize,
}

/// The cylinder that a set of surface points lies on; `None` for fewer
/// than [`MIN_CYLINDER_POINTS`] finite points, a set not elongated by
/// [`MIN_ELONGATION`](crate::MIN_ELONGATION) (a cup standing or a tomato, whose axis the points do
/// not define; the ratio of the standard deviations along and across the
/// principal axis), or a fit that does not converge to a radius smaller
/// than the points' own extent (a flat patch). Non-finite points are
/// ignored.
///
/// ```
/// use affkp_frames::fit_cylinder;
/// use nalgebra::{Point3, Vector3};
///
/// // The visible top half of a 1.3 cm sausage, 10 cm long along x, its
/// // axis 1.3 cm above z = 0.
/// let mut points = Vec::new();
/// for i in 0..50 {
///     for j in 0..=12 {
///         let a = std::f64::consts::PI * j as f64 / 12.0;
///         points.push(Point3::new(0.002 * i as f64, 0.013 * a.cos(), 0.013 + 0.013 * a.sin()));
///     }
/// }
/// let c = fit_cylinder(&points).unwrap();
/// assert!((c.radius - 0.013).abs() < 1e-6, "{}", c.radius);
/// assert!((c.center - Point3::new(0.049, 0.0, 0.013)).norm() < 1e-6);
/// assert!(c.axis.dot(&Vector3::x()).abs() > 1.0 - 1e-9);
/// ```
pub fn fit_cylinder(points: &[Point3<f64>]) -> Option<Cylinder> {
    let pts = finite(points)?;
    fit_elongated(&pts, &Principal::of(&pts))
}

/// [`fit_cylinder`] of finite points with their principal axes `pc`.
fn fit_elongated(pts: &[Point3<f64>], pc: &Principal) -> Option<Cylinder> {
    if !pc.elongated() {
        return None;
    }
    let axis = pc.axes[0].try_normalize(1e-12)?;
    fit_from(pts, &Point3::from(pc.mean), axis, &pc.axes[1], &pc.axes[2])
}

/// The cylinder along (about) `axis` that a set of surface points lies
/// on, for a body too short for its points to define the axis themselves
/// (a cup standing: as tall as it is wide): [`fit_cylinder`]'s fit started
/// from `axis` (a voted frame's x) instead of the points' principal axis,
/// without the elongation test. `None` for fewer than
/// [`MIN_CYLINDER_POINTS`] finite points, a fit whose axis turned more
/// than [`MAX_AXIS_TURN_RAD`] from `axis`, or points that are not on a
/// cylinder: a robust residual over [`MAX_RESIDUAL_SHARE`] of the radius
/// (a tomato's sphere, a blob).
///
/// ```
/// use affkp_frames::fit_cylinder_along;
/// use nalgebra::{Point3, Unit, Vector3};
///
/// // The side of a cup facing the camera: radius 4 cm, 9 cm tall along z.
/// let mut points = Vec::new();
/// for i in 0..30 {
///     for j in 0..=16 {
///         let a = std::f64::consts::PI * j as f64 / 16.0;
///         points.push(Point3::new(0.04 * a.cos(), -0.04 * a.sin(), 0.003 * i as f64));
///     }
/// }
/// let guess = Unit::new_normalize(Vector3::new(0.1, 0.0, 1.0));
/// let c = fit_cylinder_along(&points, &guess).unwrap();
/// assert!((c.radius - 0.04).abs() < 1e-6, "{}", c.radius);
/// assert!(c.axis.z.abs() > 1.0 - 1e-9);
/// ```
pub fn fit_cylinder_along(points: &[Point3<f64>], axis: &Unit<Vector3<f64>>) -> Option<Cylinder> {
    let pts = finite(points)?;
    let n = pts.len() as f64;
    let mean = Point3::from(pts.iter().fold(Vector3::zeros(), |s, p| s + p.coords) / n);
    fit_about(&pts, &mean, axis)
}

/// [`fit_cylinder_along`] of finite points whose mean is `mean`.
fn fit_about(
    pts: &[Point3<f64>],
    mean: &Point3<f64>,
    axis: &Unit<Vector3<f64>>,
) -> Option<Cylinder> {
    if !axis.iter().all(|v| v.is_finite()) {
        return None;
    }
    let (e1, e2) = across(axis);
    let c = fit_from(pts, mean, axis.into_inner(), &e1, &e2)?;
    let turned = c.axis.dot(axis).abs() < MAX_AXIS_TURN_RAD.cos();
    (!turned && c.residual_m <= MAX_RESIDUAL_SHARE * c.radius).then_some(c)
}

/// A round body's cylinder from its region's points and the axis its
/// voted frame gives (a wrap-grasp frame's x): [`fit_cylinder`] where the
/// points are elongated (a sausage, a bottle lying down), else the best
/// [`fit_cylinder_along`] (smallest residual for its radius) started from
/// `voted` or from either of the points' two largest principal axes (a
/// cup as tall as it is wide has its axis among them, and a voted axis
/// can be tens of degrees off). `None` when no start gives a cylinder (a
/// tomato's sphere, a blob, too few points).
///
/// ```
/// use affkp_frames::fit_round_body;
/// use nalgebra::{Point3, Unit, Vector3};
///
/// // A cup's side facing the camera, radius 4 cm, 8 cm tall along z,
/// // its voted axis 50 degrees off.
/// let mut points = Vec::new();
/// for i in 0..27 {
///     for j in 0..=16 {
///         let a = std::f64::consts::PI * j as f64 / 16.0;
///         points.push(Point3::new(0.04 * a.cos(), -0.04 * a.sin(), 0.003 * i as f64));
///     }
/// }
/// let voted = Unit::new_normalize(Vector3::new(0.77, 0.0, 0.64));
/// let c = fit_round_body(&points, &voted).unwrap();
/// assert!((c.radius - 0.04).abs() < 1e-6 && c.axis.z.abs() > 1.0 - 1e-9);
/// ```
pub fn fit_round_body(points: &[Point3<f64>], voted: &Unit<Vector3<f64>>) -> Option<Cylinder> {
    // One filter and one principal component analysis for every start.
    let pts = finite(points)?;
    let pc = Principal::of(&pts);
    if let Some(c) = fit_elongated(&pts, &pc) {
        return Some(c);
    }
    let mean = Point3::from(pc.mean);
    let principal = pc.axes[..2].iter().filter_map(|a| Unit::try_new(*a, 1e-12));
    std::iter::once(*voted)
        .chain(principal)
        .filter_map(|axis| fit_about(&pts, &mean, &axis))
        .min_by(|a, b| (a.residual_m / a.radius).total_cmp(&(b.residual_m / b.radius)))
}

/// Two unit vectors orthogonal to the unit vector `a` and to each other.
fn across(a: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let seed = if a.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let e1 = a.cross(&seed).normalize();
    (e1, a.cross(&e1))
}

/// The finite points, if there are [`MIN_CYLINDER_POINTS`] of them.
fn finite(points: &[Point3<f64>]) -> Option<Vec<Point3<f64>>> {
    let pts = finite_points(points);
    (pts.len() >= MIN_CYLINDER_POINTS).then_some(pts)
}

/// The fit from an axis through `mean` with `e1`, `e2` across it: a
/// consensus circle across the axis, a robust refinement of all five
/// parameters, and, on a body longer than four radii, another without the
/// points within a radius of its ends (a capsule's caps).
fn fit_from(
    pts: &[Point3<f64>],
    mean: &Point3<f64>,
    axis: Vector3<f64>,
    e1: &Vector3<f64>,
    e2: &Vector3<f64>,
) -> Option<Cylinder> {
    let extent = pts.iter().map(|p| (p - mean).norm()).fold(0.0, f64::max);
    let (center, radius) = ransac_circle(pts, mean, e1, e2, extent)?;
    let mut fit = Fit {
        center,
        axis,
        radius,
    };
    let all: Vec<usize> = (0..pts.len()).collect();
    fit.refine(pts, &all)?;
    // Leave out a capsule's caps: the points within a radius of either end
    // of the inliers' extent along the axis.
    let (lo, hi) = fit.extent(pts, &all)?;
    if hi - lo > 4.0 * fit.radius {
        let body: Vec<usize> = all
            .iter()
            .copied()
            .filter(|&i| {
                let t = (pts[i] - fit.center).dot(&fit.axis);
                t >= lo + fit.radius && t <= hi - fit.radius
            })
            .collect();
        if body.len() >= MIN_CYLINDER_POINTS {
            fit.refine(pts, &body)?;
        }
    }
    if !(fit.radius > 0.0 && fit.radius < extent) {
        return None;
    }
    let (lo, hi) = fit.extent(pts, &all)?;
    let scale = fit.scale(pts, &all);
    let inliers = all
        .iter()
        .filter(|&&i| fit.residual(&pts[i]).abs() < TUKEY_C * scale)
        .count();
    Some(Cylinder {
        center: fit.center + fit.axis * ((lo + hi) / 2.0),
        axis: Unit::new_unchecked(fit.axis),
        radius: fit.radius,
        half_length: (hi - lo) / 2.0,
        residual_m: scale,
        inliers,
    })
}

/// The wrap-grasp `frame` rebuilt on `cylinder` (its body, fitted to the
/// region's points) for a camera at `eye` (in the frame's coordinates; the
/// origin for a frame in the camera frame), with affkp's wrap-grasp keypoint
/// convention ([`crate::rules`]): origin on the surface facing the camera
/// at the body's middle (`(kp3 + kp4) / 2`), x along the axis (signed like
/// the frame's x), y across the body as seen (signed like the frame's y),
/// `z = x × y`, and `width_m` `2 * ACROSS_FRACTION * radius`. Every other
/// field is the frame's. `None` when the eye lies on the axis line (no side
/// faces it) or a value is not finite.
///
/// ```
/// use affkp_core::Affordance;
/// use affkp_frames::{AffordanceFrame, Cylinder, frame_on_cylinder};
/// use nalgebra::{Isometry3, Point3, Unit, Vector3};
///
/// let body = Cylinder {
///     center: Point3::new(0.0, 0.0, 0.5),
///     axis: Unit::new_normalize(Vector3::x()),
///     radius: 0.02,
///     half_length: 0.05,
///     residual_m: 0.0,
///     inliers: 100,
/// };
/// let voted = AffordanceFrame::new(Affordance::WrapGrasp, Isometry3::translation(0.0, 0.005, 0.47));
/// let f = frame_on_cylinder(&voted, &body, &Point3::origin()).unwrap();
/// // The surface point facing a camera at the origin, 2 cm toward it.
/// assert!((f.origin() - Point3::new(0.0, 0.0, 0.48)).norm() < 1e-12);
/// assert!((f.width_m.unwrap() - 0.038).abs() < 1e-12);
/// ```
pub fn frame_on_cylinder(
    frame: &AffordanceFrame,
    cylinder: &Cylinder,
    eye: &Point3<f64>,
) -> Option<AffordanceFrame> {
    let old = frame.pose.rotation;
    let mut x = cylinder.axis.into_inner();
    if x.dot(&(old * Vector3::x())) < 0.0 {
        x = -x;
    }
    let view = eye - cylinder.center;
    let toward = (view - x * x.dot(&view)).try_normalize(1e-9)?;
    let mut y = x.cross(&toward);
    if y.dot(&(old * Vector3::y())) < 0.0 {
        y = -y;
    }
    let z = x.cross(&y);
    let origin = cylinder.center + toward * cylinder.radius;
    let width = 2.0 * ACROSS_FRACTION * cylinder.radius;
    if !(origin.coords.iter().all(|v| v.is_finite()) && width.is_finite()) {
        return None;
    }
    let r = nalgebra::Rotation3::from_basis_unchecked(&[x, y, z]);
    let mut out = frame.clone();
    out.pose = nalgebra::Isometry3::from_parts(
        nalgebra::Translation3::from(origin.coords),
        nalgebra::UnitQuaternion::from_rotation_matrix(&r),
    );
    out.width_m = Some(width);
    Some(out)
}

/// The circle that most of the points, projected on the plane through
/// `origin` spanned by the unit vectors `e1`, `e2`, lie near (within
/// [`RANSAC_TOLERANCE_M`]): of circles through three of them (drawn by a
/// fixed-seed generator, so the fit is deterministic; as many as make
/// drawing three points of the best circle 99.9 % likely, between
/// [`RANSAC_MIN_TRIES`] and [`RANSAC_TRIES`]) and no larger than
/// `extent`, the one with the most points near it, then
/// refitted to those points algebraically (Kåsa's fit). Its centre (on
/// that plane) and radius. A cluster of outliers beside the body (points
/// the segmentation bled onto the table) pulls a least-squares circle
/// toward itself; a consensus circle passes it by.
fn ransac_circle(
    pts: &[Point3<f64>],
    origin: &Point3<f64>,
    e1: &Vector3<f64>,
    e2: &Vector3<f64>,
    extent: f64,
) -> Option<(Point3<f64>, f64)> {
    let uv: Vec<(f64, f64)> = pts
        .iter()
        .map(|p| {
            let d = p - origin;
            (d.dot(e1), d.dot(e2))
        })
        .collect();
    let n = uv.len();
    let mut state: u64 = 0x9E37_79B9_7F4A_7C15 ^ n as u64;
    let mut draw = || {
        // SplitMix64.
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) % n as u64) as usize
    };
    let mut best: Option<(usize, (f64, f64, f64))> = None;
    let mut tries = RANSAC_TRIES;
    let mut k = 0;
    while k < tries {
        k += 1;
        let (a, b, c) = (uv[draw()], uv[draw()], uv[draw()]);
        let Some(circle) = circle_through(a, b, c) else {
            continue;
        };
        if circle.2 >= extent || circle.2.is_nan() {
            continue;
        }
        let (lo, hi) = (
            (circle.2 - RANSAC_TOLERANCE_M).max(0.0).powi(2),
            (circle.2 + RANSAC_TOLERANCE_M).powi(2),
        );
        let count = uv
            .iter()
            .filter(|&&(u, v)| {
                let d2 = (u - circle.0).powi(2) + (v - circle.1).powi(2);
                lo < d2 && d2 < hi
            })
            .count();
        if best.is_none_or(|(most, _)| count > most) {
            best = Some((count, circle));
            // Enough tries to draw three points near the best circle with
            // probability 0.999, were it the body's.
            let w = (count as f64 / n as f64).powi(3);
            if w > 0.0 && w < 1.0 {
                let need = (0.001f64.ln() / (1.0 - w).ln()).ceil();
                tries = tries.min((need as usize).max(RANSAC_MIN_TRIES));
            }
        }
    }
    let (_, (u0, v0, r0)) = best?;
    let near: Vec<(f64, f64)> = uv
        .into_iter()
        .filter(|&(u, v)| ((u - u0).hypot(v - v0) - r0).abs() < RANSAC_TOLERANCE_M)
        .collect();
    let (u0, v0, r0) = kasa_circle(&near).unwrap_or((u0, v0, r0));
    Some((origin + e1 * u0 + e2 * v0, r0))
}

/// The circle through three points: centre and radius; `None` when they
/// are (nearly) on a line.
fn circle_through(a: (f64, f64), b: (f64, f64), c: (f64, f64)) -> Option<(f64, f64, f64)> {
    let (bx, by) = (b.0 - a.0, b.1 - a.1);
    let (cx, cy) = (c.0 - a.0, c.1 - a.1);
    let d = 2.0 * (bx * cy - by * cx);
    if d.abs() < 1e-12 {
        return None;
    }
    let (b2, c2) = (bx * bx + by * by, cx * cx + cy * cy);
    let ux = (cy * b2 - by * c2) / d;
    let uy = (bx * c2 - cx * b2) / d;
    let r = ux.hypot(uy);
    r.is_finite().then_some((a.0 + ux, a.1 + uy, r))
}

/// An algebraic circle fit (Kåsa's): `u^2 + v^2 + D u + E v + F = 0` in
/// least squares. Centre and radius; `None` for fewer than three points
/// or a degenerate set.
fn kasa_circle(uv: &[(f64, f64)]) -> Option<(f64, f64, f64)> {
    if uv.len() < 3 {
        return None;
    }
    let (mut a, mut b) = (Matrix3::zeros(), Vector3::zeros());
    for &(u, v) in uv {
        let row = Vector3::new(u, v, 1.0);
        a += row * row.transpose();
        b -= row * (u * u + v * v);
    }
    let s = a.lu().solve(&b)?;
    let (u0, v0) = (-s.x / 2.0, -s.y / 2.0);
    let r2 = u0 * u0 + v0 * v0 - s.z;
    (r2 > 0.0 && r2.is_finite()).then(|| (u0, v0, r2.sqrt()))
}

/// The parameters being refined: an axis point, the unit axis, the radius.
struct Fit {
    center: Point3<f64>,
    axis: Vector3<f64>,
    radius: f64,
}

impl Fit {
    /// Two unit vectors orthogonal to the axis and to each other.
    fn basis(&self) -> (Vector3<f64>, Vector3<f64>) {
        across(&self.axis)
    }

    /// A point's distance from the surface (positive outside).
    fn residual(&self, p: &Point3<f64>) -> f64 {
        let q = p - self.center;
        (q - self.axis * q.dot(&self.axis)).norm() - self.radius
    }

    /// The residuals' robust scale (1.4826 median absolute residual),
    /// floored at [`MIN_SCALE_M`].
    fn scale(&self, pts: &[Point3<f64>], idx: &[usize]) -> f64 {
        let mut r: Vec<f64> = idx.iter().map(|&i| self.residual(&pts[i]).abs()).collect();
        let mid = r.len() / 2;
        let (_, median, _) = r.select_nth_unstable_by(mid, f64::total_cmp);
        (1.4826 * *median).max(MIN_SCALE_M)
    }

    /// Tukey's biweight of a residual at scale `s`.
    fn weight(r: f64, s: f64) -> f64 {
        let u = r / (TUKEY_C * s);
        if u.abs() >= 1.0 {
            0.0
        } else {
            (1.0 - u * u).powi(2)
        }
    }

    /// The inliers' extent along the axis, from the centre.
    fn extent(&self, pts: &[Point3<f64>], idx: &[usize]) -> Option<(f64, f64)> {
        let s = self.scale(pts, idx);
        let ts = idx
            .iter()
            .filter(|&&i| self.residual(&pts[i]).abs() < TUKEY_C * s)
            .map(|&i| (pts[i] - self.center).dot(&self.axis));
        let (lo, hi) = ts.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), t| {
            (lo.min(t), hi.max(t))
        });
        (lo <= hi).then_some((lo, hi))
    }

    /// Levenberg-Marquardt on the points `idx`, reweighted every step.
    /// `None` when the parameters stop being finite.
    fn refine(&mut self, pts: &[Point3<f64>], idx: &[usize]) -> Option<()> {
        let mut lambda = 1e-3;
        for _ in 0..MAX_ITERATIONS {
            let s = self.scale(pts, idx);
            let (e1, e2) = self.basis();
            let (mut h, mut g, mut cost) = (Matrix5::zeros(), Vector5::zeros(), 0.0);
            let mut weights = Vec::with_capacity(idx.len());
            for &i in idx {
                let q = pts[i] - self.center;
                let t = q.dot(&self.axis);
                let w = q - self.axis * t;
                let d = w.norm();
                let r = d - self.radius;
                let wt = Self::weight(r, s);
                weights.push(wt);
                if wt == 0.0 || d < 1e-12 {
                    continue;
                }
                let (w1, w2) = (w.dot(&e1) / d, w.dot(&e2) / d);
                let j = Vector5::new(-w1, -w2, -t * w1, -t * w2, -1.0);
                h += j * j.transpose() * wt;
                g += j * (r * wt);
                cost += wt * r * r;
            }
            let mut improved = false;
            for _ in 0..10 {
                let mut damped = h;
                for k in 0..5 {
                    damped[(k, k)] += lambda * h[(k, k)].max(1e-12);
                }
                let step = damped.lu().solve(&(-g))?;
                let trial = Fit {
                    center: self.center + e1 * step[0] + e2 * step[1],
                    axis: (self.axis + e1 * step[2] + e2 * step[3]).try_normalize(1e-12)?,
                    radius: self.radius + step[4],
                };
                let new_cost: f64 = idx
                    .iter()
                    .zip(&weights)
                    .map(|(&i, &wt)| wt * trial.residual(&pts[i]).powi(2))
                    .sum();
                if new_cost.is_finite() && new_cost <= cost {
                    let small = step.norm() < CONVERGED;
                    *self = trial;
                    lambda = (lambda / 10.0).max(1e-9);
                    improved = !small;
                    break;
                }
                lambda *= 10.0;
            }
            if !improved {
                break;
            }
        }
        let finite = self.center.coords.iter().all(|v| v.is_finite())
            && self.axis.iter().all(|v| v.is_finite())
            && self.radius.is_finite();
        finite.then_some(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Isometry3, Translation3, UnitQuaternion};
    use proptest::prelude::*;

    /// Points on the part of a capsule's surface (axis x, centre at the
    /// origin) that faces +z, `rows` along the body and `cols` around it,
    /// the caps included.
    fn capsule_top(radius: f64, half: f64, rows: usize, cols: usize) -> Vec<Point3<f64>> {
        let mut out = Vec::new();
        for i in 0..=rows {
            let x = -half + 2.0 * half * i as f64 / rows as f64;
            for j in 0..=cols {
                let a = std::f64::consts::PI * j as f64 / cols as f64;
                out.push(Point3::new(x, radius * a.cos(), radius * a.sin()));
            }
        }
        // The caps: a quarter sphere at each end, facing +z and outward.
        for end in [-1.0, 1.0] {
            for i in 1..=cols / 2 {
                let polar = std::f64::consts::FRAC_PI_2 * i as f64 / (cols / 2) as f64;
                for j in 0..=cols {
                    let a = std::f64::consts::PI * j as f64 / cols as f64;
                    out.push(Point3::new(
                        end * (half + radius * polar.sin()),
                        radius * polar.cos() * a.cos(),
                        radius * polar.cos() * a.sin(),
                    ));
                }
            }
        }
        out
    }

    #[test]
    fn a_capsule_is_fitted_without_its_caps_pulling_the_axis() {
        let pts = capsule_top(0.014, 0.045, 60, 16);
        let c = fit_cylinder(&pts).unwrap();
        assert!((c.radius - 0.014).abs() < 1e-4, "{}", c.radius);
        assert!(c.center.coords.norm() < 2e-4, "{}", c.center);
        assert!(c.axis.x.abs() > 0.9999);
        // The inliers reach into the caps by less than a radius.
        assert!(c.half_length > 0.045 && c.half_length < 0.045 + 0.014);
    }

    #[test]
    fn points_bled_onto_the_table_do_not_move_the_axis() {
        // The top half of a sausage lying on z = 0 (axis at z = r), and a
        // strip of table points beside it, 6 to 10 mm out, that the
        // segmentation took in. (Table points right at the sausage's foot
        // cannot be told from it: a 180-degree arc and a strip just beside
        // it lie on a larger, lower circle as well.)
        let r = 0.012;
        let mut pts: Vec<Point3<f64>> = capsule_top(r, 0.04, 40, 12)
            .into_iter()
            .map(|p| p + Vector3::new(0.0, 0.0, r))
            .collect();
        for i in 0..40 {
            for k in 0..2 {
                let x = -0.04 + 0.002 * i as f64;
                pts.push(Point3::new(x, r + 0.006 + 0.004 * k as f64, 0.0));
            }
        }
        let c = fit_cylinder(&pts).unwrap();
        assert!((c.radius - r).abs() < 3e-4, "{}", c.radius);
        assert!(
            (c.center - Point3::new(0.0, 0.0, r)).norm() < 5e-4,
            "{}",
            c.center
        );
    }

    #[test]
    fn blobs_planes_and_too_few_points_have_no_cylinder() {
        // A sphere's cap: not elongated.
        let mut ball = Vec::new();
        for i in 0..20 {
            for j in 0..20 {
                let (a, b) = (0.15 * i as f64, 0.15 * j as f64);
                ball.push(Point3::new(a.cos() * b.sin(), a.sin() * b.sin(), b.cos()) * 0.03);
            }
        }
        assert!(fit_cylinder(&ball).is_none());
        // Nor is a sphere a short cylinder about any axis.
        for axis in [
            Vector3::x(),
            Vector3::y(),
            Vector3::z(),
            Vector3::new(1.0, 1.0, 0.0),
        ] {
            assert!(fit_round_body(&ball, &Unit::new_normalize(axis)).is_none());
        }
        // A long flat strip: elongated, but no radius within its extent.
        let strip: Vec<_> = (0..200)
            .map(|i| Point3::new(0.001 * i as f64, 0.001 * (i % 7) as f64, 0.0))
            .collect();
        assert!(fit_cylinder(&strip).is_none());
        let few = capsule_top(0.01, 0.04, 2, 2);
        assert!(few.len() < MIN_CYLINDER_POINTS && fit_cylinder(&few).is_none());
        let nan = vec![Point3::new(f64::NAN, 0.0, 0.0); 100];
        assert!(fit_cylinder(&nan).is_none());
    }

    /// The side of a cup (axis z, 9 cm tall from z = 0) that faces +y: 30
    /// rows of 15 points, each radius moved by up to `jitter` (a fixed
    /// pattern).
    fn cup_side(radius: f64, jitter: f64) -> Vec<Point3<f64>> {
        let mut pts = Vec::new();
        for i in 0..30 {
            for j in 0..=14 {
                let a = std::f64::consts::PI * j as f64 / 14.0;
                let r = radius + jitter * (((i * 31 + j * 17) % 11) as f64 / 5.0 - 1.0);
                pts.push(Point3::new(r * a.cos(), r * a.sin(), 0.003 * i as f64));
            }
        }
        pts
    }

    #[test]
    fn a_cup_is_fitted_about_its_axis_from_a_voted_axis_far_off() {
        // The side of a cup (radius 3.5 cm, 9 cm tall along z) that faces
        // +y, with 1 mm of jitter: as tall as it is wide, not elongated.
        let pts = cup_side(0.035, 0.001);
        assert!(fit_cylinder(&pts).is_none());
        for deg in [0.0f64, 20.0, 50.0, 80.0] {
            let voted = Unit::new_normalize(Vector3::new(
                deg.to_radians().sin(),
                0.0,
                deg.to_radians().cos(),
            ));
            let c = fit_round_body(&pts, &voted).unwrap();
            assert!(c.axis.z.abs() > 0.999, "{deg}: {:?}", c.axis);
            assert!((c.radius - 0.035).abs() < 1e-3, "{deg}: {}", c.radius);
            assert!(
                (c.center - Point3::new(0.0, 0.0, 0.0435)).norm() < 1e-3,
                "{deg}: {}",
                c.center
            );
        }
        // From a start 50 degrees off alone the fit does not turn that far.
        let off = Unit::new_normalize(Vector3::new(0.77, 0.0, 0.64));
        assert!(fit_cylinder_along(&pts, &off).is_none_or(|c| c.axis.z.abs() < 0.999));
    }

    #[test]
    fn a_mugs_handle_bled_into_its_body_does_not_move_the_fit() {
        // A mug's side facing +y (radius 4 cm, 9 cm tall along z) and its
        // handle's loop in the same region: a 5 mm tube bent in a 2.5 cm
        // half ring off the side at x = 4 cm (about a sixth of the points).
        let mut pts = cup_side(0.04, 0.0);
        let body = pts.len();
        for i in 0..=20 {
            let b = std::f64::consts::PI * i as f64 / 20.0;
            let c = Point3::new(0.04 + 0.025 * b.sin(), 0.0, 0.045 + 0.025 * b.cos());
            for k in 0..4 {
                let t = std::f64::consts::FRAC_PI_2 * k as f64 / 3.0;
                pts.push(
                    c + Vector3::new(
                        0.005 * t.cos() * b.sin(),
                        0.005 * t.sin(),
                        0.005 * t.cos() * b.cos(),
                    ),
                );
            }
        }
        assert!(pts.len() - body > body / 7);
        let voted = Unit::new_normalize(Vector3::new(0.3, 0.0, 1.0));
        let c = fit_round_body(&pts, &voted).unwrap();
        assert!(c.axis.z.abs() > 0.999, "{:?}", c.axis);
        assert!((c.radius - 0.04).abs() < 1e-3, "{}", c.radius);
        let off = c.center - Point3::new(0.0, 0.0, c.center.z);
        assert!(off.norm() < 1e-3, "axis {} off", off.norm());
    }

    #[test]
    fn the_frame_follows_the_wrap_grasp_convention() {
        // A sausage on a table seen from a camera up and to the side:
        // the frame's origin is the axis point moved a radius toward the
        // eye, across the axis.
        let body = Cylinder {
            center: Point3::new(0.5, 0.1, 0.015),
            axis: Unit::new_normalize(Vector3::new(1.0, 1.0, 0.0)),
            radius: 0.015,
            half_length: 0.05,
            residual_m: 0.0,
            inliers: 50,
        };
        let eye = Point3::new(0.0, 0.0, 0.6);
        let voted = AffordanceFrame::new(
            Affordance::WrapGrasp,
            Isometry3::from_parts(
                Translation3::new(0.49, 0.1, 0.03),
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -2.0),
            ),
        );
        let f = frame_on_cylinder(&voted, &body, &eye).unwrap();
        let toward = f.origin() - body.center;
        assert!((toward.norm() - 0.015).abs() < 1e-12);
        assert!(toward.dot(&body.axis).abs() < 1e-12);
        // Toward the eye: nearer it than the centre is, by the radius
        // along the eye's direction across the axis.
        assert!((eye - f.origin()).norm() < (eye - body.center).norm());
        // x signed like the voted frame's x (which points to -x-y here).
        let x = f.x_axis().into_inner();
        assert!(x.dot(&(voted.pose.rotation * Vector3::x())) > 0.0);
        assert!((x.abs() - body.axis.into_inner().abs()).norm() < 1e-12);
        // A right-handed orthonormal frame, y across the body.
        let (y, z) = (f.y_axis().into_inner(), f.z_axis().into_inner());
        assert!((x.cross(&y) - z).norm() < 1e-9 && y.dot(&toward).abs() < 1e-12);
        assert!((f.width_m.unwrap() - 2.0 * 0.95 * 0.015).abs() < 1e-12);
        // An eye on the axis line has no side facing it.
        let on_axis = body.center + body.axis.into_inner() * 0.3;
        assert!(frame_on_cylinder(&voted, &body, &on_axis).is_none());
    }

    use affkp_core::Affordance;

    proptest! {
        /// Whatever the points (huge, tiny, repeated, non-finite), the fit
        /// returns, and what it returns is finite with a positive radius.
        #[test]
        fn hostile_points_never_panic(
            raw in prop::collection::vec(
                prop::array::uniform3(prop_oneof![
                    -1e300f64..1e300,
                    -1.0f64..1.0,
                    Just(0.0),
                    Just(f64::NAN),
                    Just(f64::INFINITY),
                ]),
                0..80,
            ),
        ) {
            let pts: Vec<_> = raw.iter().map(|p| Point3::new(p[0], p[1], p[2])).collect();
            if let Some(c) = fit_cylinder(&pts) {
                prop_assert!(c.radius > 0.0 && c.radius.is_finite());
                prop_assert!(c.center.coords.iter().all(|v| v.is_finite()));
                prop_assert!(c.half_length.is_finite() && c.residual_m.is_finite());
            }
        }

        /// Any pose, radius and length, with noise of a depth camera
        /// (±1 mm): the fit finds the axis within a millimetre and the
        /// radius within 1.5 mm, from the half facing one side only.
        #[test]
        fn a_noisy_half_cylinder_anywhere_is_found(
            r in 0.008f64..0.04,
            length in 3.5f64..8.0,
            roll in -3.0f64..3.0,
            pitch in -1.5f64..1.5,
            yaw in -3.0f64..3.0,
            shift in prop::array::uniform3(-0.5f64..0.5),
            seed in 0u64..1000,
        ) {
            let pose = Isometry3::from_parts(
                Translation3::new(shift[0], shift[1], shift[2]),
                UnitQuaternion::from_euler_angles(roll, pitch, yaw),
            );
            // A deterministic ±1 mm jitter along each point's normal.
            let mut state = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            let mut noise = || {
                state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.002
            };
            let half = r * length;
            let mut pts = Vec::new();
            for i in 0..=40 {
                let x = -half + 2.0 * half * i as f64 / 40.0;
                for j in 0..=10 {
                    let a = std::f64::consts::PI * j as f64 / 10.0;
                    let rr = r + noise();
                    pts.push(pose * Point3::new(x, rr * a.cos(), rr * a.sin()));
                }
            }
            let c = fit_cylinder(&pts).unwrap();
            let axis = pose.rotation * Vector3::x();
            let off = c.center - pose * Point3::origin();
            let across = off - axis * off.dot(&axis);
            prop_assert!(across.norm() < 1e-3, "axis {:.4} m off", across.norm());
            prop_assert!((c.radius - r).abs() < 1.5e-3, "radius {} for {}", c.radius, r);
            prop_assert!(c.axis.dot(&axis).abs() > 0.999);
        }
    }
}
