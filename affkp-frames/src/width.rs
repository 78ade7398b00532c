//! A handle's width measured from its region's points, not its keypoints.
//!
//! A grasp frame's `width_m` is `|kp3 - kp4|` ([`crate::rules`]): the
//! distance of two keypoints that a network votes for. On a thin handle (a
//! spoon's is 8-12 mm across) a few millimetres of keypoint error each way
//! is a width several times too wide, and a grasp commanded a little inside
//! a width that wide closes on air. The region's own points measure the
//! handle directly: a handle is long, so its points' principal axis
//! (largest covariance eigenvector) is the handle's axis, and the visible
//! half of a cylinder seen from a camera spans its full diameter across
//! that axis, along the second principal direction (its depth extent is
//! only a radius). [`width_across_axis`] takes the spread of the points
//! along that second direction between its 5th and 95th percentiles
//! (robust to a few points the segmentation bled onto the table or a
//! neighbour) and divides it by 0.9, the share of a uniform spread that
//! range covers.

use nalgebra::{Matrix3, Point3, SymmetricEigen, Vector3};

/// Fewest points [`width_across_axis`] measures a width from.
pub const MIN_WIDTH_POINTS: usize = 12;

/// Least ratio of the points' spread along their axis to their spread
/// across it (standard deviations) for [`width_across_axis`] to call them
/// elongated: below it the axis is not defined well enough to measure
/// across.
pub const MIN_ELONGATION: f64 = 2.5;

/// The width of an elongated set of surface points (a handle's region)
/// across its principal axis, metres; `None` for fewer than
/// [`MIN_WIDTH_POINTS`] finite points or a set not elongated by
/// [`MIN_ELONGATION`] (a mug's loop seen from above, a blob) or spread
/// less than a micrometre. Non-finite points are ignored.
///
/// ```
/// use affkp_frames::width_across_axis;
/// use nalgebra::Point3;
///
/// // The visible top half of a 1 cm handle, 10 cm long along x.
/// let mut points = Vec::new();
/// for i in 0..40 {
///     for j in 0..=10 {
///         let a = std::f64::consts::PI * j as f64 / 10.0;
///         points.push(Point3::new(0.0025 * i as f64, 0.005 * a.cos(), 0.005 * a.sin()));
///     }
/// }
/// let w = width_across_axis(&points).unwrap();
/// assert!((w - 0.01).abs() < 0.0015, "{w}");
/// ```
pub fn width_across_axis(points: &[Point3<f64>]) -> Option<f64> {
    let finite = finite_points(points);
    if finite.len() < MIN_WIDTH_POINTS {
        return None;
    }
    let pc = Principal::of(&finite);
    if !pc.elongated() {
        return None;
    }
    let axis = pc.axes[1];
    let mut t: Vec<f64> = finite
        .iter()
        .map(|p| (p.coords - pc.mean).dot(&axis))
        .collect();
    t.sort_by(f64::total_cmp);
    let q = |f: f64| t[((t.len() - 1) as f64 * f).round() as usize];
    Some((q(0.95) - q(0.05)) / 0.9)
}

/// The points whose coordinates are all finite.
pub(crate) fn finite_points(points: &[Point3<f64>]) -> Vec<Point3<f64>> {
    points
        .iter()
        .filter(|p| p.coords.iter().all(|c| c.is_finite()))
        .copied()
        .collect()
}

/// A point set's mean and the eigenvalues and unit eigenvectors of its
/// covariance, largest first (principal component analysis).
pub(crate) struct Principal {
    /// The mean.
    pub mean: Vector3<f64>,
    /// The variances along `axes`, largest first.
    pub values: [f64; 3],
    /// The principal directions.
    pub axes: [Vector3<f64>; 3],
}

impl Principal {
    /// Of a non-empty set of finite points.
    pub fn of(points: &[Point3<f64>]) -> Self {
        let n = points.len().max(1) as f64;
        let mean = points.iter().fold(Vector3::zeros(), |s, p| s + p.coords) / n;
        let cov = points.iter().fold(Matrix3::zeros(), |s, p| {
            let d = p.coords - mean;
            s + d * d.transpose()
        }) / n;
        let eig = SymmetricEigen::new(cov);
        let mut order = [0usize, 1, 2];
        order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
        Principal {
            mean,
            values: order.map(|k| eig.eigenvalues[k]),
            axes: order.map(|k| eig.eigenvectors.column(k).into_owned()),
        }
    }

    /// Whether the spread along the first axis is at least
    /// [`MIN_ELONGATION`] times the spread along the second (standard
    /// deviations) and not vanishing: the points define their axis.
    pub fn elongated(&self) -> bool {
        let (along, across) = (self.values[0], self.values[1].max(0.0));
        along.is_finite() && along > 1e-12 && along >= MIN_ELONGATION.powi(2) * across
    }
}
