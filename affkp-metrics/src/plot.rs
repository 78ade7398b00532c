//! PCK-curve pictures: PCK (percent) against the threshold (0..1, in units
//! of d_aff), one line per class in the paper's colours
//! ([`Affordance::color`]), drawn on affkp-core's [`Canvas`] and written as
//! PNG by affkp-core. Text (tick labels, axis titles, legend) uses the
//! canvas's built-in 3x5 pixel font, so no font files or font libraries are
//! needed.

use std::path::Path;

use affkp_core::{Affordance, Canvas, RgbImage};

use crate::error::{MetricsError, Result};
use crate::keypoint_metrics::{KeypointEvaluation, PckRule, curve_thresholds};

const WIDTH: u32 = 800;
const HEIGHT: u32 = 560;
const LEFT: i32 = 80;
const RIGHT: i32 = 620;
const TOP: i32 = 30;
const BOTTOM: i32 = 490;
const PLOT_BG: [u8; 3] = [226, 226, 226];
const GRID: [u8; 3] = [250, 250, 250];
const INK: [u8; 3] = [20, 20, 20];

fn text_width(text: &str, s: i32) -> i32 {
    Canvas::text_width(text, i64::from(s)) as i32
}

/// The chart canvas: [`Canvas`] with the `i32` coordinates of the layout
/// constants.
struct Chart(Canvas);

impl Chart {
    fn new() -> Self {
        Chart(Canvas::new(
            WIDTH as usize,
            HEIGHT as usize,
            [255, 255, 255],
        ))
    }

    fn rect(&mut self, x0: i32, y0: i32, x1: i32, y1: i32, c: [u8; 3]) {
        self.0.rect(
            i64::from(x0),
            i64::from(y0),
            i64::from(x1),
            i64::from(y1),
            c,
        );
    }

    /// A line about `2 r + 1` pixels wide.
    fn line(&mut self, a: (f64, f64), b: (f64, f64), r: i32, c: [u8; 3]) {
        // r^2 + r as the squared radius keeps the chart's earlier, rounder pen.
        let r = f64::from(r * r + r).sqrt();
        self.0.line(a, b, r, c);
    }

    fn text(&mut self, x: i32, y: i32, s: i32, text: &str, c: [u8; 3]) {
        self.0
            .text(i64::from(x), i64::from(y), i64::from(s), text, c);
    }
}

/// Draws the PCK curves of `eval` (`steps + 1` thresholds from 0 to 1)
/// under `rule`. Classes without GT regions are left out of the plot and
/// the legend.
pub fn render_pck_curves(eval: &KeypointEvaluation, rule: PckRule, steps: usize) -> RgbImage {
    let mut cv = Chart::new();
    cv.rect(LEFT, TOP, RIGHT, BOTTOM, PLOT_BG);
    let px = |t: f64| LEFT as f64 + t * (RIGHT - LEFT) as f64;
    let py = |p: f64| BOTTOM as f64 - p * (BOTTOM - TOP) as f64;
    for k in 0..=10 {
        let v = k as f64 / 10.0;
        let (x, y) = (px(v).round() as i32, py(v).round() as i32);
        cv.rect(x, TOP, x, BOTTOM, GRID);
        cv.rect(LEFT, y, RIGHT, y, GRID);
        cv.rect(x, BOTTOM, x, BOTTOM + 5, INK);
        cv.rect(LEFT - 5, y, LEFT, y, INK);
        if k % 2 == 0 {
            let xl = format!("{}", v);
            cv.text(x - text_width(&xl, 2) / 2, BOTTOM + 12, 2, &xl, INK);
            let yl = format!("{}", k * 10);
            cv.text(LEFT - 12 - text_width(&yl, 2), y - 5, 2, &yl, INK);
        }
    }
    cv.rect(LEFT, BOTTOM, RIGHT, BOTTOM + 1, INK);
    cv.rect(LEFT - 1, TOP, LEFT, BOTTOM, INK);
    let xt = "THRESHOLD (D_AFF)";
    cv.text(
        (LEFT + RIGHT) / 2 - text_width(xt, 3) / 2,
        BOTTOM + 40,
        3,
        xt,
        INK,
    );
    let yt = format!("PCK % ({})", rule.name());
    cv.text(8, 8, 2, &yt, INK);
    let thresholds = curve_thresholds(steps);
    let curve = eval.pck_curve(&thresholds, rule);
    let mut legend_y = TOP + 10;
    for (k, &a) in Affordance::FOREGROUND.iter().enumerate() {
        let pts: Vec<(f64, f64)> = thresholds
            .iter()
            .zip(&curve)
            .filter_map(|(&t, row)| row[k].map(|p| (px(t), py(p))))
            .collect();
        if pts.is_empty() {
            continue;
        }
        let color = a.color();
        for w in pts.windows(2) {
            cv.line(w[0], w[1], 2, color);
        }
        cv.line(
            ((RIGHT + 20) as f64, (legend_y + 7) as f64),
            ((RIGHT + 50) as f64, (legend_y + 7) as f64),
            2,
            color,
        );
        cv.text(RIGHT + 60, legend_y + 2, 2, a.name(), INK);
        legend_y += 28;
    }
    cv.0.into_image()
}

/// Writes [`render_pck_curves`] (100 steps) as a PNG file.
///
/// # Errors
/// [`MetricsError::Write`] when the file cannot be written. The write is
/// atomic (`affkp_core::write_atomic`): a previous file stays whole.
pub fn write_pck_curves_png(eval: &KeypointEvaluation, rule: PckRule, path: &Path) -> Result<()> {
    let err = |reason: String| MetricsError::Write {
        path: path.to_owned(),
        reason,
    };
    render_pck_curves(eval, rule, 100)
        .write(path)
        .map_err(|e| match e {
            affkp_core::CoreError::Write { source, .. } => err(source.to_string()),
            other => err(other.to_string()),
        })
}

/// One line of a [`render_line_chart`]: a name for the legend, a colour and
/// `(x, y)` points in data units.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Legend text.
    pub name: String,
    /// Line colour.
    pub color: [u8; 3],
    /// Points, in drawing order.
    pub points: Vec<(f64, f64)>,
}

/// Draws `series` as lines over `x_range` x `y_range` (data units; empty or
/// non-finite ranges are widened to 1), with ten grid steps per axis, tick
/// labels, the axis titles and a legend: the picture of a training curve.
/// Non-finite points are skipped.
pub fn render_line_chart(
    title: &str,
    x_title: &str,
    x_range: (f64, f64),
    y_range: (f64, f64),
    series: &[Series],
) -> RgbImage {
    let fix = |(a, b): (f64, f64)| {
        if a.is_finite() && b.is_finite() && b > a {
            (a, b)
        } else if a.is_finite() {
            (a, a + 1.0)
        } else {
            (0.0, 1.0)
        }
    };
    let ((x0, x1), (y0, y1)) = (fix(x_range), fix(y_range));
    let mut cv = Chart::new();
    cv.rect(LEFT, TOP, RIGHT, BOTTOM, PLOT_BG);
    let px = |x: f64| LEFT as f64 + (x - x0) / (x1 - x0) * (RIGHT - LEFT) as f64;
    let py = |y: f64| BOTTOM as f64 - (y - y0) / (y1 - y0) * (BOTTOM - TOP) as f64;
    let label = |v: f64| {
        let a = v.abs();
        if a == 0.0 || (0.01..1000.0).contains(&a) {
            format!("{}", (v * 100.0).round() / 100.0)
        } else {
            format!("{v:.0E}")
        }
    };
    for k in 0..=10 {
        let (xv, yv) = (
            x0 + (x1 - x0) * k as f64 / 10.0,
            y0 + (y1 - y0) * k as f64 / 10.0,
        );
        let (x, y) = (px(xv).round() as i32, py(yv).round() as i32);
        cv.rect(x, TOP, x, BOTTOM, GRID);
        cv.rect(LEFT, y, RIGHT, y, GRID);
        if k % 2 == 0 {
            let xl = label(xv);
            cv.text(x - text_width(&xl, 2) / 2, BOTTOM + 12, 2, &xl, INK);
            let yl = label(yv);
            cv.text(LEFT - 12 - text_width(&yl, 2), y - 5, 2, &yl, INK);
        }
    }
    cv.rect(LEFT, BOTTOM, RIGHT, BOTTOM + 1, INK);
    cv.rect(LEFT - 1, TOP, LEFT, BOTTOM, INK);
    cv.text(
        (LEFT + RIGHT) / 2 - text_width(x_title, 3) / 2,
        BOTTOM + 40,
        3,
        x_title,
        INK,
    );
    cv.text(8, 8, 2, title, INK);
    let mut legend_y = TOP + 10;
    for s in series {
        let pts: Vec<(f64, f64)> = s
            .points
            .iter()
            .filter(|(x, y)| x.is_finite() && y.is_finite())
            .map(|&(x, y)| (px(x), py(y.clamp(y0, y1))))
            .collect();
        if pts.is_empty() {
            continue;
        }
        for w in pts.windows(2) {
            cv.line(w[0], w[1], 2, s.color);
        }
        for &p in &pts {
            cv.line(p, p, 3, s.color);
        }
        cv.line(
            ((RIGHT + 20) as f64, (legend_y + 7) as f64),
            ((RIGHT + 50) as f64, (legend_y + 7) as f64),
            2,
            s.color,
        );
        cv.text(RIGHT + 60, legend_y + 2, 2, &s.name, INK);
        legend_y += 28;
    }
    cv.0.into_image()
}
