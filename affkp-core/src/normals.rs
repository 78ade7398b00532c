//! Surface normals from a depth image, after `normalSpeed` (the normal
//! estimator PVN3D and FFB6D use; REFERENCE.md section 4).
//!
//! For each pixel, the eight neighbours at `±k` pixels whose depth differs
//! from the centre by less than a threshold give a least-squares depth
//! gradient `(z_u, z_v)` (millimetres per pixel). normalSpeed turns it into
//! `n = (fx z_u, fy z_v, -z)`, which is exact only on the optical axis. The
//! exact normal of the back-projected surface `X(u, v) = z(u, v) K^-1 (u, v, 1)`
//! is `∂X/∂u × ∂X/∂v ∝ (fx z_u, fy z_v, -(z + (u - cx) z_u + (v - cy) z_v))`;
//! [`NormalConfig::perspective_correction`] (on by default) uses it, off
//! reproduces normalSpeed. Normals are oriented toward the camera
//! (`n · X < 0`), unit length, then smoothed by a 3x3 median per component
//! over the neighbours that have a normal, and renormalised.
//!
//! Pixels without a normal (no depth, beyond the maximum depth, or fewer than
//! two non-collinear valid neighbours) get the zero vector.

use ndarray::Array3;
use serde::{Deserialize, Serialize};

use crate::camera::CameraIntrinsics;
use crate::error::{CoreError, Result};
use crate::image::DepthImage;

/// Parameters of the depth-image normal estimator. Defaults are
/// normalSpeed's as PVN3D calls it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct NormalConfig {
    /// Neighbour distance `k` in pixels (the 8 neighbours at `±k`); >= 1.
    pub kernel_px: usize,
    /// Neighbours whose depth differs from the centre by this much or more
    /// (millimetres) are ignored, so normals do not mix across edges.
    pub diff_threshold_mm: u16,
    /// Smooth with a 3x3 median per component (normalSpeed does).
    pub median: bool,
    /// Use the exact perspective normal instead of normalSpeed's
    /// on-axis approximation (see the module docs).
    pub perspective_correction: bool,
}

impl Default for NormalConfig {
    fn default() -> Self {
        NormalConfig {
            kernel_px: 5,
            diff_threshold_mm: 20,
            median: true,
            perspective_correction: true,
        }
    }
}

impl NormalConfig {
    pub(crate) fn validate(&self) -> Result<()> {
        if self.kernel_px == 0 {
            return Err(CoreError::InvalidConfig(
                "normals.kernel_px must be >= 1".into(),
            ));
        }
        Ok(())
    }
}

/// The raw (unsmoothed) normal estimator over one depth image.
pub(crate) struct NormalEstimator<'a> {
    depth: &'a [u16],
    width: usize,
    height: usize,
    max_depth_mm: u16,
    k: usize,
    thr: i32,
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    correct: bool,
    median: bool,
    /// Linear index offsets of the 8 neighbours, and their (du, dv) / k signs.
    offsets: [isize; 8],
    signs: [(i32, i32); 8],
    /// Per validity mask of the 8 neighbours: (a00, a01, a11, det) of the
    /// least-squares normal equations, in units of k^2 (resp. k^4 for det).
    systems: [(i32, i32, i32, i32); 256],
}

impl<'a> NormalEstimator<'a> {
    pub(crate) fn new(
        depth: &'a DepthImage,
        camera: &CameraIntrinsics,
        max_depth_mm: u16,
        cfg: &NormalConfig,
    ) -> Self {
        let (width, height) = depth.size();
        let k = cfg.kernel_px;
        let signs: [(i32, i32); 8] = [
            (-1, -1),
            (0, -1),
            (1, -1),
            (-1, 0),
            (1, 0),
            (-1, 1),
            (0, 1),
            (1, 1),
        ];
        let offsets = signs.map(|(su, sv)| {
            (sv as isize * width as isize + su as isize).saturating_mul(k as isize)
        });
        let mut systems = [(0, 0, 0, 0); 256];
        for (mask, sys) in systems.iter_mut().enumerate() {
            let (mut a00, mut a01, mut a11) = (0, 0, 0);
            for (j, &(su, sv)) in signs.iter().enumerate() {
                if mask & (1 << j) != 0 {
                    a00 += su * su;
                    a01 += su * sv;
                    a11 += sv * sv;
                }
            }
            *sys = (a00, a01, a11, a00 * a11 - a01 * a01);
        }
        NormalEstimator {
            depth: depth.as_slice(),
            width,
            height,
            max_depth_mm,
            k,
            thr: i32::from(cfg.diff_threshold_mm),
            fx: camera.fx,
            fy: camera.fy,
            cx: camera.cx,
            cy: camera.cy,
            correct: cfg.perspective_correction,
            median: cfg.median,
            offsets,
            signs,
            systems,
        }
    }

    /// The raw normal at `(u, v)`, zero where undefined.
    #[inline]
    pub(crate) fn raw(&self, u: usize, v: usize) -> [f32; 3] {
        let i = v * self.width + u;
        let c = self.depth[i];
        if c == 0 || c > self.max_depth_mm {
            return [0.0; 3];
        }
        let k = self.k;
        let interior = u >= k && v >= k && u + k < self.width && v + k < self.height;
        let (mut mask, mut b0, mut b1) = (0usize, 0i32, 0i32);
        for j in 0..8 {
            let (su, sv) = self.signs[j];
            if !interior {
                let nu = u as isize + su as isize * k as isize;
                let nv = v as isize + sv as isize * k as isize;
                if nu < 0 || nv < 0 || nu >= self.width as isize || nv >= self.height as isize {
                    continue;
                }
            }
            let nd = self.depth[(i as isize + self.offsets[j]) as usize];
            let delta = i32::from(nd) - i32::from(c);
            if nd != 0 && nd <= self.max_depth_mm && delta.abs() < self.thr {
                mask |= 1 << j;
                b0 += su * delta;
                b1 += sv * delta;
            }
        }
        let (a00, a01, a11, det) = self.systems[mask];
        if det == 0 {
            return [0.0; 3];
        }
        // Cramer's rule on the normal equations with offsets in units of k:
        // det * k * (z_u, z_v) = (a11 b0 - a01 b1, a00 b1 - a01 b0).
        let kf = k as f64;
        let ddx = f64::from(a11 * b0 - a01 * b1) / kf;
        let ddy = f64::from(a00 * b1 - a01 * b0) / kf;
        let z = f64::from(det) * f64::from(c);
        let (du, dv) = (u as f64 - self.cx, v as f64 - self.cy);
        let nx = self.fx * ddx;
        let ny = self.fy * ddy;
        let mut nz = -z;
        let mut sign = 1.0;
        if self.correct {
            // The exact normal satisfies n · X = -z det < 0: it already faces the camera.
            nz -= du * ddx + dv * ddy;
        } else if nx * du / self.fx + ny * dv / self.fy + nz > 0.0 {
            sign = -1.0;
        }
        let s = sign / (nx * nx + ny * ny + nz * nz).sqrt();
        [(nx * s) as f32, (ny * s) as f32, (nz * s) as f32]
    }

    /// The normal at `(u, v)` as configured: the per-component median of the
    /// raw normals over the 3x3 neighbours that have one, renormalised (zero
    /// where the centre has none), or the raw normal.
    pub(crate) fn at(&self, u: usize, v: usize) -> [f32; 3] {
        self.smoothed(u, v, |nu, nv| self.raw(nu, nv))
    }

    fn smoothed(&self, u: usize, v: usize, raw: impl Fn(usize, usize) -> [f32; 3]) -> [f32; 3] {
        let centre = raw(u, v);
        if !self.median || centre == [0.0; 3] {
            return centre;
        }
        let mut comps = [[0.0f32; 9]; 3];
        let mut n = 0;
        for nv in v.saturating_sub(1)..(v + 2).min(self.height) {
            for nu in u.saturating_sub(1)..(u + 2).min(self.width) {
                let p = if (nu, nv) == (u, v) {
                    centre
                } else {
                    raw(nu, nv)
                };
                if p != [0.0; 3] {
                    for c in 0..3 {
                        comps[c][n] = p[c];
                    }
                    n += 1;
                }
            }
        }
        let m = comps.map(|mut c| median(&mut c[..n]));
        let norm = (m[0] * m[0] + m[1] * m[1] + m[2] * m[2]).sqrt();
        if norm > 1e-6 {
            [m[0] / norm, m[1] / norm, m[2] / norm]
        } else {
            centre
        }
    }
}

/// Median by insertion sort (at most 9 values); the mean of the two middle
/// values for an even count.
fn median(values: &mut [f32]) -> f32 {
    for i in 1..values.len() {
        let x = values[i];
        let mut j = i;
        while j > 0 && values[j - 1] > x {
            values[j] = values[j - 1];
            j -= 1;
        }
        values[j] = x;
    }
    let n = values.len();
    if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    }
}

/// The normal of every pixel of a depth image, as a `(height, width, 3)`
/// array of unit vectors in the camera frame, zero where undefined.
///
/// Pixels with depth 0 or above `max_depth_mm` have no normal and do not
/// contribute to their neighbours'.
///
/// # Errors
/// [`CoreError::SizeMismatch`] when the image and camera sizes differ;
/// [`CoreError::InvalidIntrinsic`] for a bad camera;
/// [`CoreError::InvalidConfig`] for `kernel_px == 0`.
///
/// ```
/// use affkp_core::{normal_map, CameraIntrinsics, DepthImage, NormalConfig};
/// let cam = CameraIntrinsics::new(500.0, 500.0, 32.0, 24.0, 64, 48).unwrap();
/// let depth = DepthImage::from_vec(64, 48, vec![1000; 64 * 48]).unwrap();
/// let n = normal_map(&depth, &cam, 2000, &NormalConfig::default()).unwrap();
/// // A wall facing the camera: normals point back along -z.
/// assert!((n[[24, 32, 2]] + 1.0).abs() < 1e-6);
/// ```
pub fn normal_map(
    depth: &DepthImage,
    camera: &CameraIntrinsics,
    max_depth_mm: u16,
    cfg: &NormalConfig,
) -> Result<Array3<f32>> {
    camera.validate()?;
    depth.check_camera(camera)?;
    cfg.validate()?;
    let est = NormalEstimator::new(depth, camera, max_depth_mm, cfg);
    let (w, h) = depth.size();
    let raw: Vec<[f32; 3]> = (0..w * h).map(|i| est.raw(i % w, i / w)).collect();
    let mut out = Array3::zeros((h, w, 3));
    for v in 0..h {
        for u in 0..w {
            let n = est.smoothed(u, v, |nu, nv| raw[nv * w + nu]);
            for c in 0..3 {
                out[[v, u, c]] = n[c];
            }
        }
    }
    Ok(out)
}
