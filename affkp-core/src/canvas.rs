//! A small pixel canvas with a 3x5 bitmap font: the one drawing surface of
//! the workspace (affkp-data's sample pictures, affkp-metrics' charts, the
//! pipeline's overlay).
//!
//! Coordinates are pixels, `u` to the right and `v` down, as in
//! [`crate::CameraIntrinsics::project`]; whatever falls outside the image is
//! clipped, so any finite or non-finite coordinate is safe to draw.

use ndarray::Array3;

use crate::image::RgbImage;

/// The most steps a [`Canvas::line`] takes (a line longer than this many
/// half pixels is drawn with coarser steps, never slower).
const MAX_LINE_STEPS: usize = 20_000;

/// The 3x5 glyph of `ch` (case-insensitive): five rows top to bottom, bit 2
/// the left column. Digits, the Latin letters, space and `. - % @ ( ) _ / + :`;
/// `None` for anything else (drawn as a blank by [`Canvas::text`]).
pub fn glyph(ch: char) -> Option<[u8; 5]> {
    Some(match ch.to_ascii_uppercase() {
        '0' | 'O' => [7, 5, 5, 5, 7],
        '1' => [2, 6, 2, 2, 7],
        '2' => [7, 1, 7, 4, 7],
        '3' => [7, 1, 7, 1, 7],
        '4' => [5, 5, 7, 1, 1],
        '5' | 'S' => [7, 4, 7, 1, 7],
        '6' => [7, 4, 7, 5, 7],
        '7' => [7, 1, 1, 1, 1],
        '8' => [7, 5, 7, 5, 7],
        '9' => [7, 5, 7, 1, 7],
        'A' => [2, 5, 7, 5, 5],
        'B' => [6, 5, 6, 5, 6],
        'C' => [7, 4, 4, 4, 7],
        'D' => [6, 5, 5, 5, 6],
        'E' => [7, 4, 6, 4, 7],
        'F' => [7, 4, 6, 4, 4],
        'G' => [7, 4, 5, 5, 7],
        'H' => [5, 5, 7, 5, 5],
        'I' => [7, 2, 2, 2, 7],
        'J' => [1, 1, 1, 5, 7],
        'K' => [5, 5, 6, 5, 5],
        'L' => [4, 4, 4, 4, 7],
        'M' => [5, 7, 7, 5, 5],
        'N' => [6, 5, 5, 5, 5],
        'P' => [7, 5, 7, 4, 4],
        'Q' => [7, 5, 5, 7, 1],
        'R' => [6, 5, 6, 5, 5],
        'T' => [7, 2, 2, 2, 2],
        'U' => [5, 5, 5, 5, 7],
        'V' => [5, 5, 5, 5, 2],
        'W' => [5, 5, 5, 7, 5],
        'X' => [5, 5, 2, 5, 5],
        'Y' => [5, 5, 2, 2, 2],
        'Z' => [7, 1, 2, 4, 7],
        '.' => [0, 0, 0, 0, 2],
        '-' => [0, 0, 7, 0, 0],
        '%' => [5, 1, 2, 4, 5],
        '@' => [7, 5, 7, 4, 7],
        '(' => [1, 2, 2, 2, 1],
        ')' => [4, 2, 2, 2, 4],
        '_' => [0, 0, 0, 0, 7],
        '/' => [1, 1, 2, 4, 4],
        '+' => [0, 2, 7, 2, 0],
        ':' => [0, 2, 0, 2, 0],
        ' ' => [0; 5],
        _ => return None,
    })
}

/// A drawing surface over an RGB image (`[v][u][channel]`).
///
/// ```
/// use affkp_core::Canvas;
///
/// let mut c = Canvas::new(40, 20, [255, 255, 255]);
/// c.line((2.0, 2.0), (30.0, 2.0), 0.0, [0, 0, 0]);
/// let w = c.text(2, 8, 2, "PCK", [200, 0, 0]);
/// assert_eq!(w, Canvas::text_width("PCK", 2));
/// let img = c.into_image();
/// assert_eq!(img.get(10, 2), Some([0, 0, 0]));
/// assert_eq!(img.get(10, 19), Some([255, 255, 255]));
/// ```
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Canvas {
    data: Array3<u8>,
}

impl Canvas {
    /// A `width` x `height` canvas filled with `background`.
    pub fn new(width: usize, height: usize, background: [u8; 3]) -> Self {
        let mut data = Array3::<u8>::zeros((height, width, 3));
        for mut px in data.lanes_mut(ndarray::Axis(2)) {
            px.assign(&ndarray::ArrayView1::from(&background));
        }
        Canvas { data }
    }

    /// A canvas that draws over `image`.
    pub fn from_image(image: RgbImage) -> Self {
        Canvas {
            data: image.into_array(),
        }
    }

    /// The picture.
    pub fn into_image(self) -> RgbImage {
        RgbImage::from_array(self.data).expect("a canvas always has three channels")
    }

    /// `(width, height)` in pixels.
    pub fn size(&self) -> (usize, usize) {
        let (h, w, _) = self.data.dim();
        (w, h)
    }

    /// The colour at `(u, v)`, `None` outside.
    pub fn get(&self, u: usize, v: usize) -> Option<[u8; 3]> {
        let (w, h) = self.size();
        (u < w && v < h).then(|| {
            [
                self.data[[v, u, 0]],
                self.data[[v, u, 1]],
                self.data[[v, u, 2]],
            ]
        })
    }

    /// Sets the pixel `(u, v)` to `color`; outside the image nothing happens.
    pub fn put(&mut self, u: i64, v: i64, color: [u8; 3]) {
        let (w, h) = self.size();
        if u >= 0 && v >= 0 && (u as usize) < w && (v as usize) < h {
            for (k, &x) in color.iter().enumerate() {
                self.data[[v as usize, u as usize, k]] = x;
            }
        }
    }

    /// Fills the rectangle with corners `(u0, v0)` and `(u1, v1)`, both
    /// inclusive (clipped to the image).
    pub fn rect(&mut self, u0: i64, v0: i64, u1: i64, v1: i64, color: [u8; 3]) {
        let (w, h) = self.size();
        let (ua, ub) = (u0.min(u1).max(0), u0.max(u1).min(w as i64 - 1));
        let (va, vb) = (v0.min(v1).max(0), v0.max(v1).min(h as i64 - 1));
        for v in va..=vb {
            for u in ua..=ub {
                self.put(u, v, color);
            }
        }
    }

    /// Fills the disc of radius `r` pixels around `(u, v)` (rounded to the
    /// nearest pixel): the pixels at offsets `du^2 + dv^2 <= r^2`. `r = 0`
    /// sets one pixel; a non-finite centre draws nothing.
    pub fn disc(&mut self, u: f64, v: f64, r: f64, color: [u8; 3]) {
        if !(u.is_finite() && v.is_finite()) {
            return;
        }
        let (w, h) = self.size();
        let r = if r.is_finite() {
            r.clamp(0.0, 1e4)
        } else {
            0.0
        };
        let ri = r.floor() as i64;
        let (uc, vc) = (u.round(), v.round());
        // Far outside: nothing to draw (and no overflow on the casts below).
        if uc < -(ri as f64) - 1.0
            || vc < -(ri as f64) - 1.0
            || uc > (w + ri as usize) as f64 + 1.0
            || vc > (h + ri as usize) as f64 + 1.0
        {
            return;
        }
        let (uc, vc) = (uc as i64, vc as i64);
        for dv in -ri..=ri {
            for du in -ri..=ri {
                if ((du * du + dv * dv) as f64) <= r * r {
                    self.put(uc + du, vc + dv, color);
                }
            }
        }
    }

    /// A line from `a` to `b` `2 r + 1` pixels wide: discs of radius `r`
    /// stamped every half pixel (`r = 0`: a one-pixel line). Non-finite
    /// ends draw nothing.
    pub fn line(&mut self, a: (f64, f64), b: (f64, f64), r: f64, color: [u8; 3]) {
        if ![a.0, a.1, b.0, b.1].iter().all(|x| x.is_finite()) {
            return;
        }
        let len = (b.0 - a.0).hypot(b.1 - a.1);
        let n = ((len * 2.0).ceil() as usize).clamp(1, MAX_LINE_STEPS);
        for i in 0..=n {
            let t = i as f64 / n as f64;
            self.disc(a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1), r, color);
        }
    }

    /// Writes `text` with its top-left corner at `(u, v)`, `scale` pixels per
    /// font pixel (at least 1), a glyph every `4 * scale` pixels; characters
    /// without a [`glyph`] are blanks. Returns the width drawn,
    /// [`Canvas::text_width`].
    pub fn text(&mut self, u: i64, v: i64, scale: i64, text: &str, color: [u8; 3]) -> i64 {
        let s = scale.max(1);
        let mut x = u;
        for ch in text.chars() {
            if let Some(g) = glyph(ch) {
                for (row, bits) in g.iter().enumerate() {
                    for col in 0..3 {
                        if bits >> (2 - col) & 1 == 1 {
                            let (gx, gy) = (x + col * s, v + row as i64 * s);
                            self.rect(gx, gy, gx + s - 1, gy + s - 1, color);
                        }
                    }
                }
            }
            x += 4 * s;
        }
        Self::text_width(text, s)
    }

    /// The width [`Canvas::text`] draws `text` at `scale`: `4 * scale` per
    /// character less the last gap (0 for empty text).
    pub fn text_width(text: &str, scale: i64) -> i64 {
        let s = scale.max(1);
        let n = text.chars().count() as i64;
        if n == 0 { 0 } else { n * 4 * s - s }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn disc_is_the_set_within_the_radius() {
        let mut c = Canvas::new(21, 21, [0; 3]);
        c.disc(10.0, 10.0, 3.0, [9; 3]);
        for v in 0..21usize {
            for u in 0..21usize {
                let d2 = (u as i64 - 10).pow(2) + (v as i64 - 10).pow(2);
                let want = if d2 <= 9 { [9; 3] } else { [0; 3] };
                assert_eq!(c.get(u, v), Some(want), "({u},{v})");
            }
        }
    }

    #[test]
    fn off_image_and_non_finite_drawing_is_clipped() {
        let mut c = Canvas::new(8, 8, [0; 3]);
        c.disc(f64::NAN, 1.0, 2.0, [1; 3]);
        c.disc(1e300, -1e300, 1e300, [1; 3]);
        c.line((f64::INFINITY, 0.0), (3.0, 3.0), 1.0, [1; 3]);
        c.line((-1e9, -1e9), (1e9, 1e9), 0.0, [2; 3]);
        c.rect(-100, -100, -50, -50, [3; 3]);
        c.text(-1000, 3, 2, "ABC", [4; 3]);
        let img = c.into_image();
        let ones = img
            .as_array()
            .iter()
            .filter(|&&x| x == 1 || x == 3 || x == 4);
        assert_eq!(ones.count(), 0);
    }

    #[test]
    fn text_draws_the_glyph_bits() {
        let mut c = Canvas::new(12, 6, [0; 3]);
        assert_eq!(c.text(0, 0, 1, "1-", [5; 3]), 7);
        let g = glyph('1').unwrap();
        for (row, bits) in g.iter().enumerate() {
            for col in 0..3usize {
                let on = bits >> (2 - col) & 1 == 1;
                assert_eq!(c.get(col, row), Some(if on { [5; 3] } else { [0; 3] }));
            }
        }
        // '-' is the middle row of the next cell.
        assert_eq!(c.get(4, 2), Some([5; 3]));
        assert_eq!(c.get(4, 1), Some([0; 3]));
        assert_eq!(Canvas::text_width("", 3), 0);
        assert!(glyph('~').is_none());
        assert_eq!(glyph('a'), glyph('A'));
    }

    #[test]
    fn a_line_joins_its_ends() {
        let mut c = Canvas::new(30, 30, [0; 3]);
        c.line((2.0, 3.0), (25.0, 20.0), 0.0, [7; 3]);
        assert_eq!(c.get(2, 3), Some([7; 3]));
        assert_eq!(c.get(25, 20), Some([7; 3]));
        // Every column between the ends holds a pixel of the line.
        for u in 2..=25usize {
            assert!((0..30).any(|v| c.get(u, v) == Some([7; 3])), "column {u}");
        }
    }
}
