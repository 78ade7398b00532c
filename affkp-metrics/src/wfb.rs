//! The weighted F-measure F^w_beta of Margolin, Zelnik-Manor & Tal, "How to
//! Evaluate Foreground Maps?", CVPR 2014, computed step by step as the
//! authors' `WFb.m` (beta = 1), with scipy's tie rule for the nearest
//! foreground pixel (see [`crate::edt`]). REFERENCE.md section 1 lists the
//! steps; each is marked in [`WfbEvaluator::score`].

use std::sync::OnceLock;

use ndarray::ArrayView2;

use crate::edt::{column_pass, row_pass};
use crate::error::{MetricsError, Result};
use crate::gaussian::filter_window;

/// `alpha = ln(0.5) / 5` of the pixel-importance weight `B = 2 - exp(alpha * Dst)`
/// (WFb.m: `log(1-0.5)/5`).
pub const WFB_ALPHA: f64 = -std::f64::consts::LN_2 / 5.0;

/// MATLAB's `eps`, 2^-52.
const EPS: f64 = f64::EPSILON;

/// Values of a foreground map: a probability in [0, 1] as `f64` or `f32`, or
/// an 8-bit grey level read as `v / 255`.
pub trait MapValue: Copy {
    /// The value as a probability. NaN and values outside [0, 1] are
    /// rejected by the caller.
    fn to_unit(self) -> f64;
}

impl MapValue for f64 {
    #[inline]
    fn to_unit(self) -> f64 {
        self
    }
}

impl MapValue for f32 {
    #[inline]
    fn to_unit(self) -> f64 {
        self as f64
    }
}

impl MapValue for u8 {
    #[inline]
    fn to_unit(self) -> f64 {
        self as f64 / 255.0
    }
}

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
    rows: usize,
    cols: usize,
    /// GT mask, row-major.
    gt: Vec<bool>,
    /// E = |FG - GT|, row-major.
    e: Vec<f64>,
    /// Pass-1 nearest feature row per pixel.
    colrow: Vec<i32>,
    /// Et: E, with background pixels taking E of their nearest GT pixel.
    et: Vec<f64>,
    tmp: Vec<f64>,
    ea: Vec<f64>,
    stack: Vec<(i64, i64)>,
    /// Per-row pass-2 output: nearest feature column and squared distance.
    fcol: Vec<u32>,
    d2: Vec<u32>,
    /// Bounding box of the GT pixels: first row, last row, first col, last col.
    bbox: (usize, usize, usize, usize),
}

/// The pixel-importance weight `B = 2 - exp(alpha * sqrt(d2))` of WFb.m for
/// every squared distance `d2` (pixels^2) below the point where it rounds to
/// exactly 2.0 in f64 (about 265 pixels); beyond the table `B` is 2.0. Built
/// once per process, with the same expression as the reference, so looking
/// it up gives the same bits as computing it.
fn b_table() -> &'static [f64] {
    static TABLE: OnceLock<Vec<f64>> = OnceLock::new();
    TABLE.get_or_init(|| {
        let mut t = Vec::with_capacity(1 << 17);
        loop {
            let b = 2.0 - (WFB_ALPHA * (t.len() as f64).sqrt()).exp();
            if b == 2.0 {
                break t;
            }
            t.push(b);
        }
    })
}

/// `B(d2)`, see [`b_table`].
#[inline]
fn b_weight(table: &[f64], d2: u64) -> f64 {
    table.get(d2 as usize).copied().unwrap_or(2.0)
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
        let n_gt = self.set_gt(gt.dim(), |v| match gt.as_slice() {
            Some(s) => v.extend_from_slice(s),
            None => v.extend(gt.iter()),
        })?;
        self.set_error(pred)?;
        Ok(self.finish(n_gt))
    }

    /// Stores the GT mask through `fill`, which appends `rows * cols` values
    /// row-major; returns |GT|.
    pub(crate) fn set_gt(
        &mut self,
        (rows, cols): (usize, usize),
        fill: impl FnOnce(&mut Vec<bool>),
    ) -> Result<usize> {
        if rows == 0 || cols == 0 {
            return Err(MetricsError::EmptyMap {
                what: "ground truth",
                rows,
                cols,
            });
        }
        self.rows = rows;
        self.cols = cols;
        self.gt.clear();
        fill(&mut self.gt);
        debug_assert_eq!(self.gt.len(), rows * cols);
        let (mut r0, mut r1, mut c0, mut c1) = (usize::MAX, 0, usize::MAX, 0);
        let mut n = 0;
        for (r, line) in self.gt.chunks_exact(cols).enumerate() {
            let k = line.iter().map(|&g| g as usize).sum::<usize>();
            if k == 0 {
                continue;
            }
            n += k;
            r0 = r0.min(r);
            r1 = r;
            c0 = c0.min(line.iter().position(|&g| g).unwrap_or(cols));
            c1 = c1.max(line.iter().rposition(|&g| g).unwrap_or(0));
        }
        self.bbox = (r0, r1, c0, c1);
        Ok(n)
    }

    /// Step 1, `E = |FG - GT|`, validating FG.
    pub(crate) fn set_error<T: MapValue>(&mut self, pred: ArrayView2<T>) -> Result<()> {
        self.e.clear();
        if let Some(p) = pred.as_slice() {
            // Contiguous: one branch-free pass, then locate a bad value only
            // if there is one.
            let mut ok = true;
            self.e.extend(p.iter().zip(&self.gt).map(|(&v, &g)| {
                let p = v.to_unit();
                ok &= (0.0..=1.0).contains(&p);
                (p - if g { 1.0 } else { 0.0 }).abs()
            }));
            if ok {
                return Ok(());
            }
            self.e.clear();
        }
        self.e.reserve(self.gt.len());
        let mut k = 0;
        for (r, line) in pred.rows().into_iter().enumerate() {
            for (c, &v) in line.iter().enumerate() {
                let p = v.to_unit();
                // The negated form also rejects NaN.
                if !(0.0..=1.0).contains(&p) {
                    return Err(MetricsError::ValueOutOfRange {
                        row: r,
                        col: c,
                        value: p,
                    });
                }
                let g = if self.gt[k] { 1.0 } else { 0.0 };
                self.e.push((p - g).abs());
                k += 1;
            }
        }
        Ok(())
    }

    /// Step 1 for a hard mask: E is 0 where `(pred == class) == gt`, else 1.
    pub(crate) fn set_error_hard(&mut self, pred_is_class: impl Iterator<Item = bool>) {
        self.e.clear();
        self.e.extend(
            pred_is_class
                .zip(&self.gt)
                .map(|(p, &g)| if p == g { 0.0 } else { 1.0 }),
        );
    }

    /// Steps 2 to 10 on the stored GT and E.
    pub(crate) fn finish(&mut self, n_gt: usize) -> Option<f64> {
        if n_gt == 0 {
            return None;
        }
        let table = b_table();
        let (rows, cols) = (self.rows, self.cols);
        let (r0, r1, c0, c1) = self.bbox;
        // Et is read by the filter only within 3 pixels of the GT box.
        let (er0, er1) = (r0.saturating_sub(3), (r1 + 3).min(rows - 1));
        let (ec0, ec1) = (c0.saturating_sub(3), (c1 + 3).min(cols - 1));
        // Step 2: [Dst, IDXT] = bwdist(GT).
        column_pass(&self.gt, rows, cols, &mut self.colrow);
        // Every pixel of the window that the filter reads is written below,
        // so stale values elsewhere do not matter.
        self.et.resize(rows * cols, 0.0);
        self.fcol.resize(cols, 0);
        self.d2.resize(cols, 0);
        let mut fp_w = [0.0; 4];
        for r in 0..rows {
            let base = r * cols;
            let line = &self.colrow[base..base + cols];
            row_pass(line, r, &mut self.stack, &mut self.fcol, &mut self.d2);
            let gt = &self.gt[base..base + cols];
            let e = &self.e[base..base + cols];
            // Steps 5-8 on the background: MIN_E_EA = E there, and Ew = E * B
            // with B = 2 - exp(alpha * Dst). Four partial sums keep the
            // additions independent.
            let mut k = 0;
            while k + 4 <= cols {
                for j in 0..4 {
                    let bg = if gt[k + j] { 0.0 } else { 1.0 };
                    fp_w[j] += bg * e[k + j] * b_weight(table, self.d2[k + j] as u64);
                }
                k += 4;
            }
            for j in k..cols {
                let bg = if gt[j] { 0.0 } else { 1.0 };
                fp_w[0] += bg * e[j] * b_weight(table, self.d2[j] as u64);
            }
            // Step 3: Et = E, and Et(~GT) = E(IDXT(~GT)); a GT pixel is its
            // own nearest GT pixel, so one expression serves both.
            if (er0..=er1).contains(&r) {
                for c in ec0..=ec1 {
                    let fc = self.fcol[c] as usize;
                    let fr = line[fc] as usize;
                    self.et[base + c] = self.e[fr * cols + fc];
                }
            }
        }
        let fp_w = (fp_w[0] + fp_w[1]) + (fp_w[2] + fp_w[3]);
        // Step 4: EA = imfilter(Et, K), needed only on GT pixels (step 5
        // replaces E by EA only there), so only over the GT bounding box.
        filter_window(
            &self.et,
            rows,
            cols,
            r0..r1 + 1,
            c0..c1 + 1,
            &mut self.tmp,
            &mut self.ea,
        );
        let wcols = c1 + 1 - c0;
        let mut sum_gt = 0.0;
        for r in r0..=r1 {
            let gt = &self.gt[r * cols + c0..r * cols + c1 + 1];
            let e = &self.e[r * cols + c0..r * cols + c1 + 1];
            let ea = &self.ea[(r - r0) * wcols..(r - r0 + 1) * wcols];
            for ((&g, &e), &ea) in gt.iter().zip(e).zip(ea) {
                if g {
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
        Some(2.0 * recall * precision / (EPS + recall + precision))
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
        let empty = Array2::<f64>::zeros((0, 4));
        assert!(matches!(
            wfb(empty.view(), Array2::from_elem((0, 4), true).view()),
            Err(MetricsError::EmptyMap { .. })
        ));
    }
}
