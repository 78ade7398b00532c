//! Exact Euclidean feature transform with nearest-feature indices, matching
//! scipy's `distance_transform_edt(return_indices=True)` tie for tie.
//!
//! Algorithm: Maurer, Qi & Raghavan, "A linear time algorithm for computing
//! exact Euclidean distance transforms of binary images in arbitrary
//! dimensions", IEEE TPAMI 25 (2003), as scipy implements it
//! (`scipy/ndimage/src/ni_morphology.c`, `_VoronoiFT` / `_ComputeFT`):
//!
//! 1. along axis 0 (every column) each pixel takes the nearest feature row of
//!    its column; ties (a feature as far above as below) go to the lower row;
//! 2. along axis 1 (every row) the columns that have a feature are sites with
//!    squared row offset `R`; sites are pushed in increasing column order and,
//!    with `u, v` the two top sites and `w` the new one, `a = v - u`,
//!    `b = w - v`, `c = a + b`, `v` is popped while
//!    `c*R_v - b*R_u - a*R_w - a*b*c > 0` (equality keeps it); the query walk
//!    moves from site `l` to `l + 1` only when `l + 1` is strictly closer.
//!
//! Everything is integer arithmetic, so the result is exact. The resulting
//! tie rule, checked against scipy 1.17 on random and symmetric masks and
//! used by this crate's brute-force tests: the nearest feature by squared
//! distance; among equally near ones the lowest column, then the lowest row.

use ndarray::{Array2, Array3, ArrayView2};

/// The nearest feature pixel of every pixel of a mask, and the distance to it.
///
/// Built by [`feature_transform`]. A feature pixel is its own nearest feature
/// (distance 0).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FeatureTransform {
    rows: usize,
    cols: usize,
    /// Row-major flat index of each pixel's nearest feature.
    nearest: Vec<u32>,
    /// Squared distance in pixels to that feature.
    squared: Vec<u64>,
}

impl FeatureTransform {
    /// Shape of the mask, (rows, cols).
    pub fn shape(&self) -> (usize, usize) {
        (self.rows, self.cols)
    }

    /// The (row, col) of the feature nearest to pixel (`row`, `col`), or
    /// `None` outside the mask.
    pub fn nearest(&self, row: usize, col: usize) -> Option<(usize, usize)> {
        if row >= self.rows || col >= self.cols {
            return None;
        }
        let k = self.nearest[row * self.cols + col] as usize;
        Some((k / self.cols, k % self.cols))
    }

    /// The squared Euclidean distance (pixels^2) from (`row`, `col`) to its
    /// nearest feature, or `None` outside the mask.
    pub fn squared_distance(&self, row: usize, col: usize) -> Option<u64> {
        (row < self.rows && col < self.cols).then(|| self.squared[row * self.cols + col])
    }

    /// Distances to the nearest feature in pixels, as scipy's first output.
    pub fn distances(&self) -> Array2<f64> {
        Array2::from_shape_fn((self.rows, self.cols), |(r, c)| {
            (self.squared[r * self.cols + c] as f64).sqrt()
        })
    }

    /// The nearest-feature indices as scipy returns them: shape
    /// (2, rows, cols), `[0]` the row and `[1]` the column.
    pub fn indices(&self) -> Array3<usize> {
        Array3::from_shape_fn((2, self.rows, self.cols), |(a, r, c)| {
            let k = self.nearest[r * self.cols + c] as usize;
            if a == 0 { k / self.cols } else { k % self.cols }
        })
    }
}

/// The exact Euclidean feature transform of `features` (true = feature
/// pixel): for every pixel its nearest feature pixel and the distance to it,
/// with scipy's tie rule (module docs). This is MATLAB's `bwdist(features)`
/// and scipy's `distance_transform_edt(~features, return_indices=True)`.
///
/// Returns `None` when the mask has no feature pixel (nothing is nearest) or
/// has more than `u32::MAX` pixels.
///
/// ```
/// use affkp_metrics::feature_transform;
/// use ndarray::array;
/// let m = array![[false, false, false], [false, false, false], [true, false, true]];
/// let ft = feature_transform(m.view()).unwrap();
/// // (0, 1) is equally far from (2, 0) and (2, 2): the lower column wins.
/// assert_eq!(ft.nearest(0, 1), Some((2, 0)));
/// assert_eq!(ft.squared_distance(0, 1), Some(5));
/// ```
pub fn feature_transform(features: ArrayView2<bool>) -> Option<FeatureTransform> {
    let (rows, cols) = features.dim();
    let n = rows.checked_mul(cols)?;
    if n == 0 || n > u32::MAX as usize {
        return None;
    }
    let mask: Vec<bool> = features.iter().copied().collect();
    if !mask.iter().any(|&m| m) {
        return None;
    }
    let mut colrow = Vec::new();
    column_pass(&mask, rows, cols, &mut colrow);
    let mut nearest = vec![0u32; n];
    let mut squared = vec![0u64; n];
    let mut stack = Vec::new();
    let (mut fcol, mut d2) = (vec![0u32; cols], vec![0u32; cols]);
    for r in 0..rows {
        let line = &colrow[r * cols..(r + 1) * cols];
        row_pass(line, r, &mut stack, &mut fcol, &mut d2);
        for c in 0..cols {
            let fc = fcol[c] as usize;
            let fr = line[fc] as usize;
            nearest[r * cols + c] = (fr * cols + fc) as u32;
            squared[r * cols + c] = (fr.abs_diff(r) as u64).pow(2) + (fc.abs_diff(c) as u64).pow(2);
        }
    }
    Some(FeatureTransform {
        rows,
        cols,
        nearest,
        squared,
    })
}

/// Pass 1 (scipy's `_VoronoiFT` along axis 0): `colrow[r * cols + c]` becomes
/// the row of the feature nearest to (r, c) within column `c` (ties to the
/// lower row), or -1 when the column has none. Two branch-free sweeps over
/// the rows (the column-wise scan of scipy, in row-major order).
pub(crate) fn column_pass(mask: &[bool], rows: usize, cols: usize, colrow: &mut Vec<i32>) {
    colrow.clear();
    colrow.resize(rows * cols, -1);
    let mut last = vec![-1i32; cols];
    for (r, (m, out)) in mask
        .chunks_exact(cols)
        .zip(colrow.chunks_exact_mut(cols))
        .enumerate()
    {
        let ri = r as i32;
        for ((&m, l), o) in m.iter().zip(last.iter_mut()).zip(out.iter_mut()) {
            *l = if m { ri } else { *l };
            *o = *l;
        }
    }
    let next = &mut last;
    next.fill(-1);
    for (r, (m, out)) in mask
        .chunks_exact(cols)
        .zip(colrow.chunks_exact_mut(cols))
        .enumerate()
        .rev()
    {
        let ri = r as i32;
        for ((&m, n), o) in m.iter().zip(next.iter_mut()).zip(out.iter_mut()) {
            *n = if m { ri } else { *n };
            let (up, down) = (*o, *n);
            // The feature below wins only when strictly nearer (scipy's walk
            // advances only on a strict improvement).
            let take_down = down >= 0 && (up < 0 || down - ri < ri - up);
            *o = if take_down { down } else { up };
        }
    }
}

/// Pass 2 (scipy's `_VoronoiFT` along axis 1) for row `r`, whose pass-1
/// result is `line` (`line[c]`: row of the GT pixel nearest in column `c`,
/// or -1). Writes for every column the column of its nearest feature
/// (`fcol`; the feature's row is `line[fcol]`) and the squared distance to
/// it (`d2`, saturating). `stack` is scratch space. A row whose `line` is all
/// -1 leaves the outputs untouched.
pub(crate) fn row_pass(
    line: &[i32],
    r: usize,
    stack: &mut Vec<(i64, i64)>,
    fcol: &mut [u32],
    d2: &mut [u32],
) {
    row_runs(line, 0..line.len(), r, stack, |s, s_r, cols| {
        for x in cols {
            let dx = s as i64 - x as i64;
            fcol[x] = s as u32;
            // Saturates beyond 4e9 pixels^2, where WFb's weight is constant.
            d2[x] = (dx * dx + s_r).min(u32::MAX as i64) as u32;
        }
    });
}

/// Pass 2 for row `r` as runs: calls `run(site, site_r, columns)` for
/// consecutive column ranges, left to right, whose nearest feature is at
/// column `site` with squared row offset `site_r` (the feature's row is
/// `line[site]`, the squared distance of column `x` is
/// `(site - x)^2 + site_r`). The ranges cover the row unless `line` is all -1.
/// Only the columns `sites` are searched for features (`line` must be -1
/// elsewhere).
#[inline]
pub(crate) fn row_runs(
    line: &[i32],
    sites: std::ops::Range<usize>,
    r: usize,
    stack: &mut Vec<(i64, i64)>,
    mut run: impl FnMut(usize, i64, std::ops::Range<usize>),
) {
    stack.clear();
    let ri = r as i64;
    // Build the lower envelope: sites (column, squared row offset).
    let first = sites.start;
    for (col, &fr) in line[sites].iter().enumerate() {
        if fr < 0 {
            continue;
        }
        let w = (first + col) as i64;
        let dw = fr as i64 - ri;
        let w_r = dw * dw;
        while stack.len() >= 2 {
            let (v, v_r) = stack[stack.len() - 1];
            let (u, u_r) = stack[stack.len() - 2];
            let a = v - u;
            let b = w - v;
            let c = a + b;
            if c * v_r - b * u_r - a * w_r - a * b * c <= 0 {
                break;
            }
            stack.pop();
        }
        stack.push((w, w_r));
    }
    // Query. scipy walks every pixel from site l to l + 1 while l + 1 is
    // strictly nearer. For sites s < t the difference of squared distances
    // d_t(x) - d_s(x) = t^2 - s^2 + R_t - R_s - 2x(t - s) falls with x, so t is
    // strictly nearer exactly from x = floor(num / (2(t - s))) + 1 on, and
    // the walk's result is a run of pixels per site. The envelope keeps these
    // switch points non-decreasing (a site is popped only when its run would
    // be empty in the real line, and kept on equality), so emitting the runs
    // in stack order is the walk, without a comparison per pixel.
    let n = line.len() as i64;
    let mut x = 0i64;
    for (l, &(s, s_r)) in stack.iter().enumerate() {
        let end = match stack.get(l + 1) {
            Some(&(t, t_r)) => {
                let num = t * t - s * s + t_r - s_r;
                // Neighbouring sites (the common case inside a GT region's
                // columns) divide by 2: an arithmetic shift is the floor.
                let q = if t - s == 1 {
                    num >> 1
                } else {
                    num.div_euclid(2 * (t - s))
                };
                (q + 1).clamp(x, n)
            }
            None => n,
        };
        if end > x {
            run(s as usize, s_r, x as usize..end as usize);
        }
        x = end;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::array;

    #[test]
    fn single_feature_distances_by_hand() {
        let mut m = Array2::from_elem((3, 4), false);
        m[[1, 1]] = true;
        let ft = feature_transform(m.view()).unwrap();
        assert_eq!(ft.squared_distance(1, 1), Some(0));
        assert_eq!(ft.squared_distance(0, 0), Some(2));
        assert_eq!(ft.squared_distance(2, 3), Some(1 + 4));
        assert_eq!(ft.nearest(2, 3), Some((1, 1)));
        assert!((ft.distances()[[2, 3]] - 5f64.sqrt()).abs() < 1e-15);
        assert_eq!(ft.nearest(3, 0), None);
    }

    #[test]
    fn vertical_tie_goes_to_the_upper_row() {
        let m = array![[true], [false], [true]];
        let ft = feature_transform(m.view()).unwrap();
        assert_eq!(ft.nearest(1, 0), Some((0, 0)));
        let idx = ft.indices();
        assert_eq!(idx[[0, 1, 0]], 0);
        assert_eq!(idx[[1, 1, 0]], 0);
    }

    #[test]
    fn no_feature_is_none() {
        let m = Array2::from_elem((2, 2), false);
        assert!(feature_transform(m.view()).is_none());
        let e = Array2::from_elem((0, 3), true);
        assert!(feature_transform(e.view()).is_none());
    }
}
