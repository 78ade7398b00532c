//! The Gaussian smoothing of WFb.m: `fspecial('gaussian', 7, 5)` applied with
//! `imfilter` (correlation, 'same' size, zero padding).
//!
//! MATLAB's kernel is `h(x, y) = exp(-(x^2 + y^2) / (2 sigma^2))` on
//! `x, y in -3..=3`, normalised to sum 1; it factors into the outer product
//! of the normalised 1-D kernel `g(x) = exp(-x^2 / (2 sigma^2)) / sum`, so the
//! filter runs as a row pass and a column pass (14 instead of 49 products per
//! pixel). Pixels outside the image count as 0 (imfilter's default, and
//! `scipy.ndimage.convolve(mode="constant", cval=0)` in PySODMetrics).

use ndarray::{Array2, ArrayView2};
use std::ops::Range;

/// Side of the kernel, pixels.
pub const GAUSSIAN_SIZE: usize = 7;
/// Standard deviation of the kernel, pixels (WFb.m uses sigma = 5; the
/// paper's text says sigma^2 = 5, the code is what published numbers use).
pub const GAUSSIAN_SIGMA: f64 = 5.0;

const HALF: usize = GAUSSIAN_SIZE / 2;

/// The normalised 1-D kernel, `g[k]` for offset `k - 3`.
pub fn gaussian_kernel_1d() -> [f64; GAUSSIAN_SIZE] {
    let mut g = [0.0; GAUSSIAN_SIZE];
    for (k, v) in g.iter_mut().enumerate() {
        let x = k as f64 - HALF as f64;
        *v = (-(x * x) / (2.0 * GAUSSIAN_SIGMA * GAUSSIAN_SIGMA)).exp();
    }
    let s: f64 = g.iter().sum();
    g.map(|v| v / s)
}

/// The 7x7 sigma-5 Gaussian of `input` with zero padding, same size.
///
/// ```
/// use affkp_metrics::gaussian_filter;
/// use ndarray::Array2;
/// let ones = Array2::from_elem((9, 9), 1.0);
/// let f = gaussian_filter(ones.view());
/// assert!((f[[4, 4]] - 1.0).abs() < 1e-12); // interior: kernel sums to 1
/// assert!(f[[0, 0]] < 0.35); // corner: most of the kernel is padding
/// ```
pub fn gaussian_filter(input: ArrayView2<f64>) -> Array2<f64> {
    let (rows, cols) = input.dim();
    let src: Vec<f64> = input.iter().copied().collect();
    let mut tmp = Vec::new();
    let mut out = Vec::new();
    filter_window(&src, rows, cols, 0..rows, 0..cols, &mut tmp, &mut out);
    Array2::from_shape_vec((rows, cols), out).expect("window covers the image")
}

/// Filters the window `rows x cols` of the row-major image `src`
/// (`height x width`), writing the window's values row-major into `out`.
/// Pixels outside the image are zero; pixels outside the window but inside
/// the image are read as they are. `tmp` is scratch space.
pub(crate) fn filter_window(
    src: &[f64],
    height: usize,
    width: usize,
    rows: Range<usize>,
    cols: Range<usize>,
    tmp: &mut Vec<f64>,
    out: &mut Vec<f64>,
) {
    let g = gaussian_kernel_1d();
    let wcols = cols.len();
    // Rows the column pass reads.
    let r_lo = rows.start.saturating_sub(HALF);
    let r_hi = (rows.end + HALF).min(height);
    // Row pass into tmp over rows r_lo..r_hi, window columns, via a
    // zero-padded copy of the needed span of each row.
    let c_lo = cols.start.saturating_sub(HALF);
    let c_hi = (cols.end + HALF).min(width);
    let pad_left = HALF - (cols.start - c_lo);
    let mut padded = vec![0.0; wcols + 2 * HALF];
    tmp.clear();
    tmp.resize((r_hi - r_lo) * wcols, 0.0);
    for r in r_lo..r_hi {
        padded.fill(0.0);
        padded[pad_left..pad_left + (c_hi - c_lo)]
            .copy_from_slice(&src[r * width + c_lo..r * width + c_hi]);
        let dst = &mut tmp[(r - r_lo) * wcols..(r - r_lo + 1) * wcols];
        for (c, d) in dst.iter_mut().enumerate() {
            let p = &padded[c..c + GAUSSIAN_SIZE];
            *d = g[0] * p[0]
                + g[1] * p[1]
                + g[2] * p[2]
                + g[3] * p[3]
                + g[4] * p[4]
                + g[5] * p[5]
                + g[6] * p[6];
        }
    }
    // Column pass: rows outside the image contribute nothing.
    out.clear();
    out.resize(rows.len() * wcols, 0.0);
    for (i, r) in rows.clone().enumerate() {
        let dst = &mut out[i * wcols..(i + 1) * wcols];
        for (k, &gk) in g.iter().enumerate() {
            let rr = r as isize + k as isize - HALF as isize;
            if rr < 0 || rr as usize >= height {
                continue;
            }
            let line = &tmp[(rr as usize - r_lo) * wcols..(rr as usize - r_lo + 1) * wcols];
            for (d, &s) in dst.iter_mut().zip(line) {
                *d += gk * s;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Direct 49-tap correlation with zero padding, the textbook definition.
    fn direct(input: &Array2<f64>) -> Array2<f64> {
        let (h, w) = input.dim();
        let mut k2 = [[0.0; 7]; 7];
        let mut s = 0.0;
        for (i, row) in k2.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                let (x, y) = (i as f64 - 3.0, j as f64 - 3.0);
                *v = (-(x * x + y * y) / 50.0).exp();
                s += *v;
            }
        }
        Array2::from_shape_fn((h, w), |(r, c)| {
            let mut acc = 0.0;
            for (i, krow) in k2.iter().enumerate() {
                for (j, k) in krow.iter().enumerate() {
                    let rr = r as isize + i as isize - 3;
                    let cc = c as isize + j as isize - 3;
                    if rr >= 0 && cc >= 0 && (rr as usize) < h && (cc as usize) < w {
                        acc += k / s * input[[rr as usize, cc as usize]];
                    }
                }
            }
            acc
        })
    }

    #[test]
    fn kernel_is_normalised_and_symmetric() {
        let g = gaussian_kernel_1d();
        assert!((g.iter().sum::<f64>() - 1.0).abs() < 1e-15);
        for k in 0..3 {
            assert_eq!(g[k], g[6 - k]);
        }
        // exp(-9/50) / exp(0): ratio of the outermost to the centre tap.
        assert!((g[0] / g[3] - (-0.18f64).exp()).abs() < 1e-15);
    }

    #[test]
    fn separable_equals_direct_and_windows_agree() {
        let (h, w) = (11, 9);
        let img = Array2::from_shape_fn((h, w), |(r, c)| ((r * 7 + c * 13) % 10) as f64 / 9.0);
        let full = gaussian_filter(img.view());
        let reference = direct(&img);
        for (a, b) in full.iter().zip(reference.iter()) {
            assert!((a - b).abs() < 1e-14, "{a} vs {b}");
        }
        let src: Vec<f64> = img.iter().copied().collect();
        let (mut tmp, mut out) = (Vec::new(), Vec::new());
        filter_window(&src, h, w, 2..7, 4..9, &mut tmp, &mut out);
        for (i, r) in (2..7).enumerate() {
            for (j, c) in (4..9).enumerate() {
                assert!((out[i * 5 + j] - reference[[r, c]]).abs() < 1e-14);
            }
        }
    }
}
