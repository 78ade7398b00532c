//! Surface normals from a depth image, after `normalSpeed` (the normal
//! estimator PVN3D and FFB6D use; `hfutcgncas/normalSpeed`, `normal.cpp`).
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
#[serde(default, deny_unknown_fields)]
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
    fx: f32,
    fy: f32,
    cx: f32,
    cy: f32,
    inv_k: f32,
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
            fx: camera.fx as f32,
            fy: camera.fy as f32,
            cx: camera.cx as f32,
            cy: camera.cy as f32,
            inv_k: 1.0 / k as f32,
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
            // Branch-free: noisy depth makes these tests unpredictable.
            let ok = i32::from(nd != 0)
                & i32::from(nd <= self.max_depth_mm)
                & i32::from(delta.abs() < self.thr);
            mask |= (ok as usize) << j;
            b0 += su * delta * ok;
            b1 += sv * delta * ok;
        }
        let (a00, a01, a11, det) = self.systems[mask];
        if det == 0 {
            return [0.0; 3];
        }
        // Cramer's rule on the normal equations with offsets in units of k:
        // det * k * (z_u, z_v) = (a11 b0 - a01 b1, a00 b1 - a01 b0). Single
        // precision is enough for a normal stored as f32, and its square
        // root and division are twice as fast as double's.
        let ddx = (a11 * b0 - a01 * b1) as f32 * self.inv_k;
        let ddy = (a00 * b1 - a01 * b0) as f32 * self.inv_k;
        let z = det as f32 * f32::from(c);
        let (du, dv) = (u as f32 - self.cx, v as f32 - self.cy);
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
        [nx * s, ny * s, nz * s]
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

/// Median of up to 9 values: a branch-free selection network for the usual
/// full window of 9, insertion sort otherwise (the mean of the two middle
/// values for an even count).
fn median(values: &mut [f32]) -> f32 {
    if let Ok(v) = <&[f32; 9]>::try_from(&*values) {
        return median9(v);
    }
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

/// The median of 9 by the classic 19-exchange selection network (Paeth;
/// also in Devillard's "Fast median search"), on locals so that it stays in
/// registers, with selects (`minss` / `maxss`) instead of branches.
#[allow(unused_assignments)] // the network leaves some extremes unread
fn median9(p: &[f32; 9]) -> f32 {
    let [
        mut p0,
        mut p1,
        mut p2,
        mut p3,
        mut p4,
        mut p5,
        mut p6,
        mut p7,
        mut p8,
    ] = *p;
    macro_rules! sort2 {
        ($a:ident, $b:ident) => {{
            let (x, y) = ($a, $b);
            $a = if x < y { x } else { y };
            $b = if x < y { y } else { x };
        }};
    }
    sort2!(p1, p2);
    sort2!(p4, p5);
    sort2!(p7, p8);
    sort2!(p0, p1);
    sort2!(p3, p4);
    sort2!(p6, p7);
    sort2!(p1, p2);
    sort2!(p4, p5);
    sort2!(p7, p8);
    sort2!(p0, p3);
    sort2!(p5, p8);
    sort2!(p4, p7);
    sort2!(p3, p6);
    sort2!(p1, p4);
    sort2!(p2, p5);
    sort2!(p4, p7);
    sort2!(p4, p2);
    sort2!(p6, p4);
    sort2!(p4, p2);
    // p0, p8 end as the extremes, not needed by the median.
    let _ = (p0, p8);
    p4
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

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// The selection network agrees with sorting (brute force).
        #[test]
        fn median_of_nine_matches_sorting(v in proptest::array::uniform9(-1.0f32..1.0)) {
            let mut sorted = v;
            sorted.sort_by(f32::total_cmp);
            let mut w = v;
            prop_assert_eq!(median(&mut w), sorted[4]);
        }

        #[test]
        fn median_of_fewer_matches_sorting(v in proptest::collection::vec(-1.0f32..1.0, 1..9)) {
            let mut sorted = v.clone();
            sorted.sort_by(f32::total_cmp);
            let n = sorted.len();
            let expected = if n % 2 == 1 { sorted[n / 2] } else { 0.5 * (sorted[n / 2 - 1] + sorted[n / 2]) };
            let mut w = v;
            prop_assert_eq!(median(&mut w), expected);
        }
    }
}
