//! The weighted F-measure F^w_beta of Margolin, Zelnik-Manor & Tal, "How to
//! Evaluate Foreground Maps?", CVPR 2014, computed step by step as the
//! authors' `WFb.m` (beta = 1), with scipy's tie rule for the nearest
//! foreground pixel (see [`crate::edt`]). The steps of `WFb.m` (copies in
//! `jiwei0921/Saliency-Evaluation-Toolbox`, `saliency_evaluation/WFb.m`; a
//! Python port in `lartpang/PySODMetrics`, `WeightedFmeasure.cal_wfm`), for
//! a map FG in [0, 1] and a binary mask GT; each is marked in the code:
//!
//! 1. `E = |FG - GT|`.
//! 2. `[Dst, IDXT] = bwdist(GT)`: the Euclidean distance of every pixel to
//!    the nearest GT pixel (0 on GT) and that pixel.
//! 3. `Et = E`; on the background `Et(p) = E(IDXT(p))`.
//! 4. `EA = imfilter(Et, K)`, `K = fspecial('gaussian', 7, 5)`: a 7x7
//!    Gaussian with standard deviation 5 (the paper's text says sigma^2 = 5;
//!    the code uses sigma = 5), normalised to sum 1, applied as a
//!    correlation of 'same' size with zero padding outside the image.
//! 5. `MIN_E_EA = E`; where `GT & EA < E` (strict), `MIN_E_EA = EA`.
//! 6. `B = 1` on GT; on the background `B = 2 - exp(alpha * Dst)`,
//!    `alpha = ln(0.5) / 5` ([`WFB_ALPHA`]).
//! 7. `Ew = MIN_E_EA .* B`.
//! 8. `TPw = |GT| - sum(Ew on GT)`; `FPw = sum(Ew on background)`.
//! 9. `R = 1 - mean(Ew on GT)`; `P = TPw / (eps + TPw + FPw)`.
//! 10. `Q = 2 R P / (eps + R + P)` (beta = 1), `eps = 2^-52`.
//!
//! An empty GT cannot be scored (not a score of 0). Checks: FG == GT gives
//! exactly 1; an all-zero FG against a GT in the interior gives 0; against a
//! GT square in an image corner about 0.2463, because the zero padding
//! lowers EA near the border.
//!
//! The computation is fused into two sweeps over the image so that no
//! full-size intermediate (E, Et, distances) is stored:
//!
//! - scan: the GT mask row by row, the GT rows of every column, |GT|
//!   and the GT bounding box;
//! - top-down, in memory order: per column the nearest GT rows above and
//!   below (updated only at GT pixels), so the column-nearest GT row (pass 1
//!   of the feature transform, over the GT's columns), then pass 2 for the
//!   row; with the nearest GT pixel and squared distance of every pixel of
//!   the row, the background sum `FPw = sum E * B` and `Et` within 3 pixels
//!   of the GT box (the only place the Gaussian reads it). Rows away from
//!   the GT box whose background is all 0 cost O(GT pixels in the row).
//!
//! Memory is O(width + |GT| + GT box), whatever the image size. The sweep
//! is one call per row ([`WfbEvaluator`]'s crate-internal `sweep_row`), so
//! the per-class evaluation sweeps several classes of one tensor in
//! lockstep, reading each row once.
//!
//! On GT pixels `E = 1 - FG`, on the background `E = FG`, so E is read from
//! the map where needed.

use std::ops::Range;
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
    /// The GT rows of every column, column-major, ascending; column `c`'s
    /// are `col_rows[col_start[c]..col_start[c + 1]]`.
    col_rows: Vec<u32>,
    col_start: Vec<usize>,
    /// The GT columns of every row, row-major; row `r`'s are
    /// `gt_cols[row_start[r]..row_start[r + 1]]`.
    gt_cols: Vec<u32>,
    row_start: Vec<usize>,
    /// During the sweep, per column: the nearest GT row at or above the
    /// current row (-1 for none), the index in `col_rows` of the nearest GT
    /// row at or below, and that row (-1 for none).
    up: Vec<i32>,
    cursor: Vec<usize>,
    next: Vec<i32>,
    /// Per-row scratch: GT row (scan only), map row, map row with its GT
    /// pixels zeroed (E on the background), column-nearest GT rows, pass-2
    /// output.
    gt_row: Vec<bool>,
    p_row: Vec<f64>,
    e_bg: Vec<f64>,
    line: Vec<i32>,
    fcol: Vec<u32>,
    stack: Vec<(i64, i64)>,
    /// The runs of pass 2 of the current row: (site column, squared row
    /// offset, columns).
    runs: Vec<(usize, i64, Range<usize>)>,
    /// Et on the window (GT box grown by 3, clipped to the image).
    et: Vec<f64>,
    tmp: Vec<f64>,
    ea: Vec<f64>,
    /// The map being scored: its GT box and Et window.
    frame: Frame,
    /// FPw = sum of Ew on the background, over the rows swept so far.
    fp_w: f64,
}

/// The GT bounding box (`r0..=r1`, `c0..=c1`) and the window of Et the
/// Gaussian reads (the box grown by 3, clipped: `er0..=er1`, `ec0..=ec1`).
#[derive(Clone, Copy, Debug, Default)]
struct Frame {
    r0: usize,
    r1: usize,
    c0: usize,
    c1: usize,
    er0: usize,
    er1: usize,
    ec0: usize,
    ec1: usize,
}

/// Entries of [`WeightTable`]: a power of two above the saturation point,
/// so that masking an index proves it in bounds.
const WEIGHT_TABLE_LEN: usize = 1 << 17;

/// The pixel-importance weight `B = 2 - exp(alpha * sqrt(d2))` of WFb.m for
/// every squared distance `d2` (pixels^2) up to `last`, the first one where
/// it rounds to exactly 2.0 in f64 (about 265^2), which stands for all
/// larger ones. Built once per process with the reference's expression, so
/// a lookup gives the same bits as computing it.
struct WeightTable {
    values: Box<[f64; WEIGHT_TABLE_LEN]>,
    last: u64,
}

impl WeightTable {
    /// `B(d2)`. Clamping (instead of a range check) keeps the lookup
    /// branch-free; the mask lets the compiler drop the bounds check.
    #[inline(always)]
    fn get(&self, d2: u64) -> f64 {
        self.values[d2.min(self.last) as usize & (WEIGHT_TABLE_LEN - 1)]
    }
}

fn weight_table() -> &'static WeightTable {
    static TABLE: OnceLock<WeightTable> = OnceLock::new();
    TABLE.get_or_init(|| {
        let mut values = Box::new([2.0; WEIGHT_TABLE_LEN]);
        for (d2, v) in values.iter_mut().enumerate() {
            let b = 2.0 - (WFB_ALPHA * (d2 as f64).sqrt()).exp();
            *v = b;
            if b == 2.0 {
                // Every later entry is 2.0 already (and never read).
                return WeightTable {
                    values,
                    last: d2 as u64,
                };
            }
        }
        unreachable!("B(d) reaches 2.0 at d ~ 265, d2 ~ 70_000 < 2^17")
    })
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

    /// Scan: the GT pixels row by row and column by column (pass 1 of the
    /// feature transform needs, per pixel, the nearest GT row above and
    /// below in its column). Returns the GT bounding box (r0, r1, c0, c1),
    /// `None` for an empty GT.
    fn scan_gt(
        &mut self,
        (rows, cols): (usize, usize),
        gt: &impl GtSource,
    ) -> Option<(usize, usize, usize, usize)> {
        self.gt_row.resize(cols, false);
        let (mut r0, mut r1, mut c0, mut c1) = (usize::MAX, 0, usize::MAX, 0);
        self.gt_cols.clear();
        self.row_start.clear();
        for r in 0..rows {
            self.row_start.push(self.gt_cols.len());
            gt.read_row(r, &mut self.gt_row);
            if !self.gt_row.iter().fold(false, |acc, &g| acc | g) {
                continue;
            }
            // Blocks without GT are passed over with one vector test each.
            const BLOCK: usize = 32;
            for (b, block) in self.gt_row.chunks(BLOCK).enumerate() {
                if !block.iter().fold(false, |acc, &g| acc | g) {
                    continue;
                }
                for (j, _) in block.iter().enumerate().filter(|(_, g)| **g) {
                    self.gt_cols.push((b * BLOCK + j) as u32);
                }
            }
            let row = &self.gt_cols[self.row_start[r]..];
            c0 = c0.min(row[0] as usize);
            c1 = c1.max(row[row.len() - 1] as usize);
            r0 = r0.min(r);
            r1 = r;
        }
        self.row_start.push(self.gt_cols.len());
        if self.gt_cols.is_empty() {
            return None;
        }
        // The column-major lists, by counting sort of the row-major ones
        // (rows ascending within a column, as they are visited in order).
        self.col_start.clear();
        self.col_start.resize(cols + 1, 0);
        for &c in &self.gt_cols {
            self.col_start[c as usize + 1] += 1;
        }
        for c in 0..cols {
            self.col_start[c + 1] += self.col_start[c];
        }
        self.col_rows.resize(self.gt_cols.len(), 0);
        self.cursor.clear();
        self.cursor.extend_from_slice(&self.col_start[..cols]);
        for r in r0..=r1 {
            for &c in &self.gt_cols[self.row_start[r]..self.row_start[r + 1]] {
                let k = &mut self.cursor[c as usize];
                self.col_rows[*k] = r as u32;
                *k += 1;
            }
        }
        Some((r0, r1, c0, c1))
    }

    /// The error for an invalid map: its first bad value in row-major order,
    /// whichever row the sweep met first; `None` for a valid map.
    pub(crate) fn first_bad_value(
        &mut self,
        rows: usize,
        pred: &impl PredSource,
    ) -> Option<MetricsError> {
        (0..rows).find_map(|r| pred.read_row(r, &mut self.p_row).err())
    }

    /// Steps 1 to 10 of WFb.m on a map and mask of shape `(rows, cols)`.
    pub(crate) fn score_sources(
        &mut self,
        dim: (usize, usize),
        pred: &impl PredSource,
        gt: &impl GtSource,
    ) -> Result<Option<f64>> {
        let has_gt = self.begin(dim, gt)?;
        if !has_gt {
            // Still validate the map, so bad input is an error either way.
            return match self.first_bad_value(dim.0, pred) {
                Some(e) => Err(e),
                None => Ok(None),
            };
        }
        for r in 0..dim.0 {
            if !self.sweep_row(r, pred) {
                return Err(self
                    .first_bad_value(dim.0, pred)
                    .expect("the sweep met a bad value"));
            }
        }
        Ok(Some(self.finish(pred)))
    }

    /// Starts scoring a map of shape `(rows, cols)` against `gt`: the GT
    /// scan and the sweep's state. Returns `false` for an empty GT (nothing
    /// to sweep). Then [`Self::sweep_row`] for rows `0..rows` in order, then
    /// [`Self::finish`]; several evaluators can sweep in lockstep over one
    /// tensor's rows.
    ///
    /// # Errors
    /// [`MetricsError::EmptyMap`] for a map without pixels.
    pub(crate) fn begin(
        &mut self,
        (rows, cols): (usize, usize),
        gt: &impl GtSource,
    ) -> Result<bool> {
        if rows == 0 || cols == 0 {
            return Err(MetricsError::EmptyMap {
                what: "ground truth",
                rows,
                cols,
            });
        }
        self.p_row.resize(cols, 0.0);
        self.e_bg.resize(cols, 0.0);
        self.line.resize(cols, -1);
        self.fcol.resize(cols, 0);
        let Some((r0, r1, c0, c1)) = self.scan_gt((rows, cols), gt) else {
            return Ok(false);
        };
        let f = Frame {
            r0,
            r1,
            c0,
            c1,
            er0: r0.saturating_sub(3),
            er1: (r1 + 3).min(rows - 1),
            ec0: c0.saturating_sub(3),
            ec1: (c1 + 3).min(cols - 1),
        };
        self.frame = f;
        self.et
            .resize((f.er1 + 1 - f.er0) * (f.ec1 + 1 - f.ec0), 0.0);
        self.fp_w = 0.0;
        // Columns outside c0..=c1 have no GT pixel: their column-nearest GT
        // row stays -1 and the pass-2 sites lie within c0..=c1.
        self.line.fill(-1);
        self.up.clear();
        self.up.resize(cols, -1);
        self.cursor.clear();
        self.cursor.extend_from_slice(&self.col_start[..cols]);
        self.next.clear();
        for c in 0..cols {
            let (k, end) = (self.col_start[c], self.col_start[c + 1]);
            self.next
                .push(if k < end { self.col_rows[k] as i32 } else { -1 });
        }
        Ok(true)
    }

    /// Row `r` of the top-down sweep (rows in memory order): updates the
    /// per-column state and, where the row's distances are needed, computes
    /// them, adds the row's Ew to FPw and stores its Et. Returns `false`
    /// when the map's row has a bad value (nothing is added then).
    ///
    /// The column state changes only at GT pixels, so it is updated from
    /// the GT lists, and a row costs O(cols) only when its distances are
    /// needed.
    #[inline]
    pub(crate) fn sweep_row(&mut self, r: usize, pred: &impl PredSource) -> bool {
        let f = self.frame;
        let ri = r as i32;
        let gt_here = &self.gt_cols[self.row_start[r]..self.row_start[r + 1]];
        // The nearest GT row at or below moves down once the sweep has
        // passed it: only in the columns of row r - 1's GT pixels.
        if r > 0 {
            for &c in &self.gt_cols[self.row_start[r - 1]..self.row_start[r]] {
                let c = c as usize;
                let k = self.cursor[c] + 1;
                self.cursor[c] = k;
                self.next[c] = if k < self.col_start[c + 1] {
                    self.col_rows[k] as i32
                } else {
                    -1
                };
            }
        }
        // The nearest GT row at or above becomes r in row r's GT columns.
        for &c in gt_here {
            self.up[c as usize] = ri;
        }
        // A row needs distances only where Ew can be nonzero (background
        // pixels with FG > 0) or where Et is read (the window); hard masks
        // and sparse maps skip most rows.
        let in_window = (f.er0..=f.er1).contains(&r);
        if !in_window && pred.row_is_background_free(r) == Some(true) {
            return true;
        }
        // Step 3 below needs the row's FG on GT pixels only in the window;
        // elsewhere the row is read straight into E.
        let dst = if in_window {
            &mut self.p_row
        } else {
            &mut self.e_bg
        };
        if pred.read_row(r, dst).is_err() {
            return false;
        }
        if in_window {
            self.e_bg.copy_from_slice(&self.p_row);
        }
        // E on the background is FG; GT pixels get 0 so that they add
        // exactly nothing to FPw (x + 0.0 == x).
        for &c in gt_here {
            self.e_bg[c as usize] = 0.0;
        }
        if !in_window && self.e_bg.iter().all(|&e| e == 0.0) {
            return true;
        }
        // Step 2, pass 1 (lower half): the feature below wins only when
        // strictly nearer (scipy's walk advances on strict improvement).
        let cr = f.c0..f.c1 + 1;
        for ((&n, &u), l) in self.next[cr.clone()]
            .iter()
            .zip(&self.up[cr.clone()])
            .zip(&mut self.line[cr.clone()])
        {
            let take_down = n >= 0 && (u < 0 || n - ri < ri - u);
            *l = if take_down { n } else { u };
        }
        // Step 2, pass 2, as runs of pixels sharing their nearest GT pixel.
        let runs = &mut self.runs;
        runs.clear();
        row_runs(&self.line, cr, r, &mut self.stack, |s, s_r, run| {
            runs.push((s, s_r, run))
        });
        // Per run, steps 5-8 on the background: MIN_E_EA = E = FG there and
        // Ew = E * B with B = 2 - exp(alpha * Dst).
        let table = weight_table();
        let mut fp_w = self.fp_w;
        for (s, s_r, run) in self.runs.iter().cloned() {
            let mut d2 = (s as i64 - run.start as i64).pow(2) + s_r;
            // (x + 1 - s)^2 = (x - s)^2 + 2(x - s) + 1
            let mut step = 2 * (run.start as i64 - s as i64) + 1;
            // Two partial sums keep the additions independent.
            let (mut a0, mut a1) = (0.0, 0.0);
            let mut pairs = self.e_bg[run.clone()].chunks_exact(2);
            for pair in &mut pairs {
                a0 += pair[0] * table.get(d2 as u64);
                d2 += step;
                a1 += pair[1] * table.get(d2 as u64);
                d2 += step + 2;
                step += 4;
            }
            if let [e] = pairs.remainder() {
                a0 += e * table.get(d2 as u64);
            }
            fp_w += a0 + a1;
            if in_window {
                self.fcol[run].fill(s as u32);
            }
        }
        self.fp_w = fp_w;
        // Step 3: Et = E on GT and Et(~GT) = E(IDXT(~GT)); both are E of a
        // GT pixel, 1 - FG there (a GT pixel is its own nearest).
        if in_window {
            let wcols = f.ec1 + 1 - f.ec0;
            let dst = &mut self.et[(r - f.er0) * wcols..(r - f.er0 + 1) * wcols];
            let p = &self.p_row;
            for (&fc, d) in self.fcol[f.ec0..=f.ec1].iter().zip(dst.iter_mut()) {
                let fc = fc as usize;
                let fr = self.line[fc] as usize;
                *d = 1.0 - if fr == r { p[fc] } else { pred.at(fr, fc) };
            }
        }
        true
    }

    /// Steps 4 to 10 once every row has been swept: the score.
    pub(crate) fn finish(&mut self, pred: &impl PredSource) -> f64 {
        let f = self.frame;
        // Step 4: EA = imfilter(Et, K) on the GT box (step 5 uses EA only on
        // GT). Outside the window the filter sees zeros, which is right at
        // the image border, and never reached elsewhere.
        filter_window(
            &self.et,
            f.er1 + 1 - f.er0,
            f.ec1 + 1 - f.ec0,
            (f.r0 - f.er0)..(f.r1 + 1 - f.er0),
            (f.c0 - f.ec0)..(f.c1 + 1 - f.ec0),
            &mut self.tmp,
            &mut self.ea,
        );
        let bw = f.c1 + 1 - f.c0;
        let mut sum_gt = 0.0;
        for r in f.r0..=f.r1 {
            let ea = &self.ea[(r - f.r0) * bw..(r - f.r0 + 1) * bw];
            for &c in &self.gt_cols[self.row_start[r]..self.row_start[r + 1]] {
                let c = c as usize;
                let e = 1.0 - pred.at(r, c);
                let ea = ea[c - f.c0];
                // Step 5 (strict <) and step 7 with B = 1 on GT.
                sum_gt += if ea < e { ea } else { e };
            }
        }
        let n = self.gt_cols.len() as f64;
        // Steps 8-10.
        let tp_w = n - sum_gt;
        let recall = 1.0 - sum_gt / n;
        let precision = tp_w / (EPS + tp_w + self.fp_w);
        2.0 * recall * precision / (EPS + recall + precision)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::{Array2, s};

    #[test]
    fn weight_table_matches_formula() {
        let table = weight_table();
        // The weight saturates at 2.0 once 0.5^(d/5) < 2^-53, i.e. d ~ 265.
        assert!(
            (260 * 260..270 * 270).contains(&table.last),
            "{}",
            table.last
        );
        assert_eq!(table.get(table.last), 2.0);
        assert!(table.get(table.last - 1) < 2.0);
        for d2 in [0u64, 1, 2, 25, 1023, 1024, 5000, 70_000, 80_000, 1 << 40] {
            let d = (d2 as f64).sqrt();
            // B = 2 - 0.5^(d/5): half-way to 2 at 5 pixels.
            let expected = 2.0 - 0.5f64.powf(d / 5.0);
            assert!((table.get(d2) - expected).abs() < 1e-14, "d2 {d2}");
            assert_eq!(table.get(d2), 2.0 - (WFB_ALPHA * d).exp());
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
