//! How the WFb evaluator reads its inputs: foreground maps of several value
//! types and layouts (probabilities, grey levels, hard label masks) and GT
//! masks (booleans or `labels == class`), row by row without copies.

use ndarray::{ArrayView2, Zip};

use crate::error::{MetricsError, Result};

/// Values of a foreground map: a probability in [0, 1] as `f64` or `f32`, or
/// an 8-bit grey level read as `v / 255`. (`Sync` so that the classes of a
/// tensor can be scored in parallel.)
pub trait MapValue: Copy + Sync {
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

/// A foreground map as the evaluator reads it: row by row (validated) and
/// at single pixels.
pub(crate) trait PredSource {
    /// Writes row `r` as probabilities into `out` (length cols).
    ///
    /// # Errors
    /// [`MetricsError::ValueOutOfRange`] for NaN or values outside [0, 1].
    fn read_row(&self, r: usize, out: &mut [f64]) -> Result<()>;
    /// The probability at (`r`, `c`), in range (not validated).
    fn at(&self, r: usize, c: usize) -> f64;
    /// `Some(true)` when row `r` is known to be 0 on every pixel outside the
    /// GT, so the evaluator may skip reading it; `None` when unknown (the
    /// row is read, which also validates it).
    #[inline]
    fn row_is_background_free(&self, _r: usize) -> Option<bool> {
        None
    }
}

/// A ground-truth mask as the evaluator reads it, row by row.
pub(crate) trait GtSource {
    /// Writes row `r` into `out` (length cols).
    fn read_row(&self, r: usize, out: &mut [bool]);
}

/// A map of [`MapValue`]s.
pub(crate) struct ViewPred<'a, T>(pub ArrayView2<'a, T>);

impl<T: MapValue> PredSource for ViewPred<'_, T> {
    #[inline]
    fn read_row(&self, r: usize, out: &mut [f64]) -> Result<()> {
        let row = self.0.row(r);
        let mut ok = true;
        let mut put = |o: &mut f64, v: T| {
            let p = v.to_unit();
            ok &= (0.0..=1.0).contains(&p);
            *o = p;
        };
        match row.as_slice() {
            Some(src) => out.iter_mut().zip(src).for_each(|(o, &v)| put(o, v)),
            // Zip walks a strided row without ndarray's per-element dispatch.
            None => Zip::from(&mut *out).and(row).for_each(|o, &v| put(o, v)),
        }
        if ok {
            Ok(())
        } else {
            Err(out_of_range(r, out))
        }
    }

    #[inline]
    fn at(&self, r: usize, c: usize) -> f64 {
        self.0[[r, c]].to_unit()
    }
}

/// The error for row `r` of a map read into `out`, which holds a value
/// outside [0, 1] (NaN included): the first such value.
#[cold]
fn out_of_range(r: usize, out: &[f64]) -> MetricsError {
    let col = out
        .iter()
        .position(|p| !(0.0..=1.0).contains(p))
        .unwrap_or(0);
    MetricsError::ValueOutOfRange {
        row: r,
        col,
        value: out[col],
    }
}

/// Channel `k` of a contiguous channel-last tensor (rows, cols, `C`), read
/// in place: a row of it is every `C`-th value of the tensor's row (`C` a
/// constant, so the strided loads unroll).
pub(crate) struct ChannelPred<'a, T, const C: usize> {
    pub flat: &'a [T],
    pub cols: usize,
    pub k: usize,
}

impl<T: MapValue, const C: usize> PredSource for ChannelPred<'_, T, C> {
    #[inline]
    fn read_row(&self, r: usize, out: &mut [f64]) -> Result<()> {
        let n = self.cols * C;
        let src = &self.flat[r * n..(r + 1) * n];
        let k = self.k.min(C - 1);
        let mut ok = true;
        for (o, px) in out.iter_mut().zip(src.chunks_exact(C)) {
            let p = px[k].to_unit();
            ok &= (0.0..=1.0).contains(&p);
            *o = p;
        }
        if ok {
            Ok(())
        } else {
            Err(out_of_range(r, out))
        }
    }

    #[inline]
    fn at(&self, r: usize, c: usize) -> f64 {
        self.flat[(r * self.cols + c) * C + self.k].to_unit()
    }
}

/// Applies `f` to row `r` of `a` and `out` element-wise, fast for
/// contiguous rows.
#[inline]
fn map_row<T: Copy, U>(a: &ArrayView2<T>, r: usize, out: &mut [U], f: impl Fn(T) -> U) {
    let row = a.row(r);
    match row.as_slice() {
        Some(src) => out.iter_mut().zip(src).for_each(|(o, &v)| *o = f(v)),
        None => Zip::from(out).and(row).for_each(|o, &v| *o = f(v)),
    }
}

/// The hard map `labels == class`, 0 or 1.
pub(crate) struct HardPred<'a> {
    pub labels: ArrayView2<'a, u8>,
    pub class: u8,
    /// Per row, whether some pixel has `labels == class` where the GT is
    /// another class (computed for all classes in one pass); `None`: unknown.
    pub rows_off_gt: Option<&'a [bool]>,
}

impl PredSource for HardPred<'_> {
    #[inline]
    fn read_row(&self, r: usize, out: &mut [f64]) -> Result<()> {
        let class = self.class;
        map_row(&self.labels, r, out, |l| if l == class { 1.0 } else { 0.0 });
        Ok(())
    }

    #[inline]
    fn at(&self, r: usize, c: usize) -> f64 {
        if self.labels[[r, c]] == self.class {
            1.0
        } else {
            0.0
        }
    }

    #[inline]
    fn row_is_background_free(&self, r: usize) -> Option<bool> {
        self.rows_off_gt.map(|rows| !rows[r])
    }
}

/// A boolean GT mask.
pub(crate) struct BoolGt<'a>(pub ArrayView2<'a, bool>);

impl GtSource for BoolGt<'_> {
    #[inline]
    fn read_row(&self, r: usize, out: &mut [bool]) {
        map_row(&self.0, r, out, |g| g);
    }
}

/// The GT mask `labels == class`.
pub(crate) struct LabelGt<'a> {
    pub labels: ArrayView2<'a, u8>,
    pub class: u8,
}

impl GtSource for LabelGt<'_> {
    #[inline]
    fn read_row(&self, r: usize, out: &mut [bool]) {
        let class = self.class;
        map_row(&self.labels, r, out, |l| l == class);
    }
}
