//! The weighted F-measure F^w_beta of Margolin, Zelnik-Manor & Tal, "How to
//! Evaluate Foreground Maps?", CVPR 2014, computed step by step as the
//! authors' `WFb.m` (beta = 1), with scipy's tie rule for the nearest
//! foreground pixel (see [`crate::edt`]). REFERENCE.md section 1 lists the
//! steps; each is marked in the code.
//!
//! The computation is fused into two sweeps over the image so that no
//! full-size intermediate (E, Et, distances) is stored:
//!
//! - top-down: the GT mask row by row, the GT rows of every column, |GT|
//!   and the GT bounding box;
//! - bottom-up: per column the nearest GT rows above and below, so the
//!   column-nearest GT row (pass 1 of the feature transform), then pass 2
//!   for the row; with the nearest GT pixel and squared distance of every
//!   pixel of the row, the background sum `FPw = sum E * B` and `Et` within
//!   3 pixels of the GT box (the only place the Gaussian reads it).
//!
//! Memory is O(width + |GT| + GT box), whatever the image size.
//!
//! On GT pixels `E = 1 - FG`, on the background `E = FG`, so E is read from
//! the map where needed.

use std::sync::OnceLock;

use ndarray::ArrayView2;

use crate::edt::row_runs;
use crate::error::{MetricsError, Result};
use crate::gaussian::filter_window;
use crate::sources::{BoolGt, GtSource, MapValue, PredSource, ViewPred};

/// `alpha = ln(0.5) / 5` of the pixel-importance weight `B = 2 - exp(alpha * Dst)`
/// (WFb.m: `log(1-0.5)/5`).
pub const WFB_ALPHA: f64 = -std::f64::consts::LN_2 / 5.0;

/// MATLAB's `eps`, 2^-52.
const EPS: f64 = f64::EPSILON;

/// The weighted F-measure (beta = 1) of the foreground map `pred` against
/// the binary ground truth `gt`, exactly as Margolin's `WFb.m`.
///
/// Returns `Ok(None)` when `gt` has no foreground pixel: the reference cannot
/// score that case, and it is not a score of 0.
///
/// For many images, a [`WfbEvaluator`] reuses its buffers.
///
/// # Errors
/// [`MetricsError::ShapeMismatch`] when the shapes differ,
/// [`MetricsError::EmptyMap`] for a map without pixels,
/// [`MetricsError::ValueOutOfRange`] for a NaN or a value outside [0, 1].
///
/// ```
/// use affkp_metrics::wfb;
/// use ndarray::Array2;
/// let mut gt = Array2::from_elem((20, 20), false);
/// gt.slice_mut(ndarray::s![5..15, 5..15]).fill(true);
/// let perfect = gt.mapv(|g| if g { 1.0 } else { 0.0 });
/// assert_eq!(wfb(perfect.view(), gt.view()).unwrap(), Some(1.0));
/// let nothing = Array2::<f64>::zeros((20, 20));
/// assert_eq!(wfb(nothing.view(), gt.view()).unwrap(), Some(0.0));
/// let empty = Array2::from_elem((20, 20), false);
/// assert_eq!(wfb(nothing.view(), empty.view()).unwrap(), None);
/// ```
pub fn wfb<T: MapValue>(pred: ArrayView2<T>, gt: ArrayView2<bool>) -> Result<Option<f64>> {
    WfbEvaluator::new().score(pred, gt)
}

/// Computes [`wfb`] for many maps, reusing its scratch buffers.
#[derive(Clone, Debug, Default)]
pub struct WfbEvaluator {
    /// The GT rows of each column, ascending.
    col_rows: Vec<Vec<u32>>,
    /// The GT columns of every row, row-major; row `r`'s are
    /// `gt_cols[row_start[r]..row_start[r + 1]]`.
    gt_cols: Vec<u32>,
    row_start: Vec<usize>,
    /// During the bottom-up sweep, per column: the nearest GT row at or above
    /// the current row (-1 for none), its index in `col_rows`, and the
    /// nearest GT row at or below (-1 for none).
    up: Vec<i32>,
    cursor: Vec<i32>,
    next: Vec<i32>,
    /// Per-row scratch: GT row, map row, column-nearest GT rows, pass-2 output.
    gt_row: Vec<bool>,
    p_row: Vec<f64>,
    line: Vec<i32>,
    fcol: Vec<u32>,
    stack: Vec<(i64, i64)>,
    /// Et on the window (GT box grown by 3, clipped to the image).
    et: Vec<f64>,
    tmp: Vec<f64>,
    ea: Vec<f64>,
}

/// The pixel-importance weight `B = 2 - exp(alpha * sqrt(d2))` of WFb.m for
/// every squared distance `d2` (pixels^2) up to the first one where it
/// rounds to exactly 2.0 in f64 (about 265 pixels), which stands for all
/// larger ones. Built once per process with the reference's expression, so
/// a lookup gives the same bits as computing it.
fn b_table() -> &'static [f64] {
    static TABLE: OnceLock<Vec<f64>> = OnceLock::new();
    TABLE.get_or_init(|| {
        let mut t = Vec::with_capacity(1 << 17);
        loop {
            let b = 2.0 - (WFB_ALPHA * (t.len() as f64).sqrt()).exp();
            t.push(b);
            // The last entry, 2.0, stands for every larger distance.
            if b == 2.0 {
                break t;
            }
        }
    })
}

/// `B(d2)`, see [`b_table`].
#[inline]
fn b_weight(table: &[f64], d2: u64) -> f64 {
    // Clamping instead of a range check keeps the lookup branch-free.
    table[(d2.min(table.len() as u64 - 1)) as usize]
}

impl WfbEvaluator {
    /// An evaluator with empty buffers.
    pub fn new() -> Self {
        Self::default()
    }

    /// [`wfb`] of `pred` against `gt`.
    ///
    /// # Errors
    /// As [`wfb`].
    pub fn score<T: MapValue>(
        &mut self,
        pred: ArrayView2<T>,
        gt: ArrayView2<bool>,
    ) -> Result<Option<f64>> {
        if pred.dim() != gt.dim() {
            return Err(MetricsError::ShapeMismatch {
                what: "wfb",
                pred: pred.dim(),
                gt: gt.dim(),
            });
        }
        self.score_sources(gt.dim(), &ViewPred(pred), &BoolGt(gt))
    }

    /// Steps 1 to 10 of WFb.m on a map and mask of shape `(rows, cols)`.
    pub(crate) fn score_sources(
        &mut self,
        (rows, cols): (usize, usize),
        pred: &impl PredSource,
        gt: &impl GtSource,
    ) -> Result<Option<f64>> {
        if rows == 0 || cols == 0 {
            return Err(MetricsError::EmptyMap {
                what: "ground truth",
                rows,
                cols,
            });
        }
        self.gt_row.resize(cols, false);
        self.p_row.resize(cols, 0.0);
        self.line.resize(cols, -1);
        self.fcol.resize(cols, 0);
        self.next.clear();
        self.next.resize(cols, -1);
        if self.col_rows.len() < cols {
            self.col_rows.resize_with(cols, Vec::new);
        }
        for v in &mut self.col_rows[..cols] {
            v.clear();
        }

        // Scan: the GT rows of every column (pass 1 of the feature transform
        // needs, per pixel, the nearest GT row above and below in its
        // column), |GT| and its bounding box.
        let (mut r0, mut r1, mut c0, mut c1) = (usize::MAX, 0, usize::MAX, 0);
        self.gt_cols.clear();
        self.row_start.clear();
        for r in 0..rows {
            self.row_start.push(self.gt_cols.len());
            gt.read_row(r, &mut self.gt_row);
            if !self.gt_row.contains(&true) {
                continue;
            }
            for (c, _) in self.gt_row.iter().enumerate().filter(|(_, g)| **g) {
                self.col_rows[c].push(r as u32);
                self.gt_cols.push(c as u32);
                c0 = c0.min(c);
                c1 = c1.max(c);
            }
            r0 = r0.min(r);
            r1 = r;
        }
        self.row_start.push(self.gt_cols.len());
        let n_gt = self.gt_cols.len();
        if n_gt == 0 {
            // Still validate the map, so bad input is an error either way.
            for r in 0..rows {
                pred.read_row(r, &mut self.p_row)?;
            }
            return Ok(None);
        }
        // The window of Et that the Gaussian reads: the GT box grown by 3.
        let er0 = r0.saturating_sub(3);
        let er1 = (r1 + 3).min(rows - 1);
        let ec0 = c0.saturating_sub(3);
        let ec1 = (c1 + 3).min(cols - 1);
        let wcols = ec1 + 1 - ec0;
        self.et.resize((er1 + 1 - er0) * wcols, 0.0);

        let table = b_table();
        let mut fp_w = 0.0;
        self.next.clear();
        self.next.resize(cols, -1);
        self.up.clear();
        self.cursor.clear();
        for rows_c in &self.col_rows[..cols] {
            self.cursor.push(rows_c.len() as i32 - 1);
            self.up.push(rows_c.last().map_or(-1, |&r| r as i32));
        }
        // Bottom-up sweep.
        for r in (0..rows).rev() {
            gt.read_row(r, &mut self.gt_row);
            pred.read_row(r, &mut self.p_row)?;
            let ri = r as i32;
            // The nearest GT row at or above moves up once the sweep has
            // passed it: only in the columns of row r + 1's GT pixels.
            if r + 1 < rows {
                for &c in &self.gt_cols[self.row_start[r + 1]..self.row_start[r + 2]] {
                    let c = c as usize;
                    let k = self.cursor[c] - 1;
                    self.cursor[c] = k;
                    self.up[c] = if k >= 0 {
                        self.col_rows[c][k as usize] as i32
                    } else {
                        -1
                    };
                }
            }
            // A row needs distances only where Ew can be nonzero (background
            // pixels with FG > 0) or where Et is read (the window); hard masks
            // and sparse maps skip most rows.
            let in_window = (er0..=er1).contains(&r);
            let needed = in_window
                || self
                    .gt_row
                    .iter()
                    .zip(&self.p_row)
                    .fold(false, |acc, (&g, &p)| acc | (!g & (p != 0.0)));
            if !needed {
                for (&g, n) in self.gt_row.iter().zip(self.next.iter_mut()) {
                    *n = if g { ri } else { *n };
                }
                continue;
            }
            // Step 2, pass 1 (lower half): the feature below wins only when
            // strictly nearer (scipy's walk advances on strict improvement).
            let up = &self.up;
            for (((&g, n), &u), l) in self
                .gt_row
                .iter()
                .zip(self.next.iter_mut())
                .zip(up)
                .zip(self.line.iter_mut())
            {
                *n = if g { ri } else { *n };
                let take_down = *n >= 0 && (u < 0 || *n - ri < ri - u);
                *l = if take_down { *n } else { u };
            }
            // Step 2, pass 2, as runs of pixels sharing their nearest GT
            // pixel; per run, steps 5-8 on the background: MIN_E_EA = E = FG
            // there and Ew = E * B with B = 2 - exp(alpha * Dst).
            let (g, p, fcol) = (&self.gt_row, &self.p_row, &mut self.fcol);
            row_runs(&self.line, r, &mut self.stack, |s, s_r, run| {
                let mut d2 = (s as i64 - run.start as i64).pow(2) + s_r;
                // (x + 1 - s)^2 = (x - s)^2 + 2(x - s) + 1
                let mut step = 2 * (run.start as i64 - s as i64) + 1;
                let ew = |x: usize, d2: i64| {
                    if g[x] {
                        0.0
                    } else {
                        p[x] * b_weight(table, d2 as u64)
                    }
                };
                // Two partial sums keep the additions independent.
                let (mut a0, mut a1) = (0.0, 0.0);
                let mut x = run.start;
                while x + 2 <= run.end {
                    a0 += ew(x, d2);
                    d2 += step;
                    a1 += ew(x + 1, d2);
                    d2 += step + 2;
                    step += 4;
                    x += 2;
                }
                if x < run.end {
                    a0 += ew(x, d2);
                }
                fp_w += a0 + a1;
                if in_window {
                    fcol[run].fill(s as u32);
                }
            });
            // Step 3: Et = E on GT and Et(~GT) = E(IDXT(~GT)); both are E of
            // a GT pixel, 1 - FG there (a GT pixel is its own nearest).
            if in_window {
                let dst = &mut self.et[(r - er0) * wcols..(r - er0 + 1) * wcols];
                for (c, d) in (ec0..=ec1).zip(dst.iter_mut()) {
                    let fc = self.fcol[c] as usize;
                    let fr = self.line[fc] as usize;
                    *d = 1.0 - if fr == r { p[fc] } else { pred.at(fr, fc) };
                }
            }
        }
        // Step 4: EA = imfilter(Et, K) on the GT box (step 5 uses EA only on
        // GT). Outside the window the filter sees zeros, which is right at
        // the image border, and never reached elsewhere.
        let eh = er1 + 1 - er0;
        filter_window(
            &self.et,
            eh,
            wcols,
            (r0 - er0)..(r1 + 1 - er0),
            (c0 - ec0)..(c1 + 1 - ec0),
            &mut self.tmp,
            &mut self.ea,
        );
        let bw = c1 + 1 - c0;
        let mut sum_gt = 0.0;
        for r in r0..=r1 {
            gt.read_row(r, &mut self.gt_row);
            pred.read_row(r, &mut self.p_row)?;
            let ea = &self.ea[(r - r0) * bw..(r - r0 + 1) * bw];
            for ((&g, &p), &ea) in self.gt_row[c0..=c1]
                .iter()
                .zip(&self.p_row[c0..=c1])
                .zip(ea)
            {
                if g {
                    let e = 1.0 - p;
                    // Step 5 (strict <) and step 7 with B = 1 on GT.
                    sum_gt += if ea < e { ea } else { e };
                }
            }
        }
        let n = n_gt as f64;
        // Steps 8-10.
        let tp_w = n - sum_gt;
        let recall = 1.0 - sum_gt / n;
        let precision = tp_w / (EPS + tp_w + fp_w);
        Ok(Some(2.0 * recall * precision / (EPS + recall + precision)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::{Array2, s};

    #[test]
    fn weight_table_matches_formula() {
        let table = b_table();
        // The weight saturates at 2.0 once 0.5^(d/5) < 2^-53, i.e. d ~ 265.
        assert!(
            (260 * 260..270 * 270).contains(&table.len()),
            "{}",
            table.len()
        );
        for d2 in [0u64, 1, 2, 25, 1023, 1024, 5000, 70_000, 80_000, 1 << 40] {
            let d = (d2 as f64).sqrt();
            // B = 2 - 0.5^(d/5): half-way to 2 at 5 pixels.
            let expected = 2.0 - 0.5f64.powf(d / 5.0);
            assert!((b_weight(table, d2) - expected).abs() < 1e-14, "d2 {d2}");
            assert_eq!(b_weight(table, d2), 2.0 - (WFB_ALPHA * d).exp());
        }
    }

    #[test]
    fn hand_computed_single_pixel_cases() {
        // GT one pixel in a 1x1 image, FG = 0.25: E = 0.75, EA = 0.75 * g0^2
        // (only the centre tap lies inside), EA < E so Ew = EA on GT.
        let gt = Array2::from_elem((1, 1), true);
        let fg = Array2::from_elem((1, 1), 0.25f64);
        let g = crate::gaussian::gaussian_kernel_1d()[3];
        let ea = 0.75 * g * g;
        let r = 1.0 - ea;
        let p = (1.0 - ea) / (EPS + 1.0 - ea);
        let q = 2.0 * r * p / (EPS + r + p);
        assert!((wfb(fg.view(), gt.view()).unwrap().unwrap() - q).abs() < 1e-15);
    }

    #[test]
    fn strided_and_converted_inputs_agree() {
        let mut gt = Array2::from_elem((12, 10), false);
        gt.slice_mut(s![3..8, 2..6]).fill(true);
        let fg_u8 = Array2::from_shape_fn((12, 10), |(r, c)| ((r * 31 + c * 17) % 256) as u8);
        let fg_f64 = fg_u8.mapv(|v| v as f64 / 255.0);
        let fg_f32 = fg_u8.mapv(|v| v as f32 / 255.0);
        let a = wfb(fg_u8.view(), gt.view()).unwrap().unwrap();
        let b = wfb(fg_f64.view(), gt.view()).unwrap().unwrap();
        let c = wfb(fg_f32.view(), gt.view()).unwrap().unwrap();
        assert_eq!(a, b);
        assert!((a - c).abs() < 1e-6);
        // Transposed (non-contiguous) views score like their owned copies.
        let t = wfb(fg_f64.t(), gt.t()).unwrap().unwrap();
        let t_owned = wfb(fg_f64.t().to_owned().view(), gt.t().to_owned().view())
            .unwrap()
            .unwrap();
        assert_eq!(t, t_owned);
    }

    #[test]
    fn errors_name_the_fault() {
        let gt = Array2::from_elem((4, 4), true);
        let mut fg = Array2::from_elem((4, 4), 0.5f64);
        assert!(matches!(
            wfb(fg.view(), Array2::from_elem((4, 5), true).view()),
            Err(MetricsError::ShapeMismatch {
                pred: (4, 4),
                gt: (4, 5),
                ..
            })
        ));
        fg[[2, 3]] = f64::NAN;
        assert!(matches!(
            wfb(fg.view(), gt.view()),
            Err(MetricsError::ValueOutOfRange { row: 2, col: 3, .. })
        ));
        fg[[2, 3]] = 1.5;
        assert!(matches!(
            wfb(fg.view(), gt.view()),
            Err(MetricsError::ValueOutOfRange { .. })
        ));
        fg[[2, 3]] = -0.0;
        assert!(wfb(fg.view(), gt.view()).is_ok());
        // A bad value is an error even when the GT is empty.
        fg[[0, 0]] = 2.0;
        assert!(matches!(
            wfb(fg.view(), Array2::from_elem((4, 4), false).view()),
            Err(MetricsError::ValueOutOfRange { row: 0, col: 0, .. })
        ));
        let empty = Array2::<f64>::zeros((0, 4));
        assert!(matches!(
            wfb(empty.view(), Array2::from_elem((0, 4), true).view()),
            Err(MetricsError::EmptyMap { .. })
        ));
    }
}
