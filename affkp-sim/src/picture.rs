//! Pictures of a trial: its snapshots drawn side by side, each a
//! perspective view of the objects' convex pieces and the hand, filled
//! and shaded, far to near (the painter's algorithm; every piece is convex,
//! so its outline is the convex hull of its projected points).

use image::{Rgb, RgbImage};
use nalgebra::{Isometry3, Point2, Point3, Vector3};
use serde::{Deserialize, Serialize};

use crate::convex::{ConvexPiece, convex_pieces};
use crate::error::Result;
use crate::scene::TrialScene;
use crate::trial::Snapshot;
use crate::world::{FINGER_HALF, PALM_HALF, hand_part_poses};

/// How a trial is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RenderConfig {
    /// Width of one frame, pixels.
    pub width: u32,
    /// Height of one frame, pixels.
    pub height: u32,
    /// Eye position, base frame.
    pub eye: [f64; 3],
    /// Point looked at, base frame.
    pub target: [f64; 3],
    /// Focal length, pixels.
    pub focal_px: f64,
}

impl Default for RenderConfig {
    fn default() -> Self {
        RenderConfig {
            width: 320,
            height: 240,
            eye: [0.9, -0.45, 0.45],
            target: [0.5, 0.0, 0.06],
            focal_px: 380.0,
        }
    }
}

struct View {
    /// Camera-from-base rotation rows and eye.
    eye: Vector3<f64>,
    x: Vector3<f64>,
    y: Vector3<f64>,
    z: Vector3<f64>,
    f: f64,
    c: (f64, f64),
}

impl View {
    fn new(cfg: &RenderConfig) -> View {
        let eye = Vector3::from(cfg.eye);
        let z = (Vector3::from(cfg.target) - eye)
            .try_normalize(1e-12)
            .unwrap_or(-Vector3::z());
        let x = z
            .cross(&Vector3::z())
            .try_normalize(1e-9)
            .unwrap_or(Vector3::x());
        let y = z.cross(&x);
        View {
            eye,
            x,
            y,
            z,
            f: cfg.focal_px,
            c: (cfg.width as f64 / 2.0, cfg.height as f64 / 2.0),
        }
    }

    /// Pixel and depth of a base-frame point (None behind the eye).
    fn project(&self, p: &Point3<f64>) -> Option<(Point2<f64>, f64)> {
        let d = p.coords - self.eye;
        let z = d.dot(&self.z);
        (z > 1e-3).then(|| {
            (
                Point2::new(
                    self.c.0 + self.f * d.dot(&self.x) / z,
                    self.c.1 + self.f * d.dot(&self.y) / z,
                ),
                z,
            )
        })
    }
}

/// 2-D convex hull (Andrew's monotone chain), counter-clockwise.
fn hull(mut p: Vec<Point2<f64>>) -> Vec<Point2<f64>> {
    p.retain(|q| q.x.is_finite() && q.y.is_finite());
    p.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    if p.len() < 3 {
        return p;
    }
    let cross = |o: &Point2<f64>, a: &Point2<f64>, b: &Point2<f64>| {
        (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x)
    };
    let mut h: Vec<Point2<f64>> = Vec::with_capacity(2 * p.len());
    for pass in 0..2 {
        let start = h.len();
        let iter: Box<dyn Iterator<Item = &Point2<f64>>> = if pass == 0 {
            Box::new(p.iter())
        } else {
            Box::new(p.iter().rev())
        };
        for q in iter {
            while h.len() >= start + 2 && cross(&h[h.len() - 2], &h[h.len() - 1], q) <= 0.0 {
                h.pop();
            }
            h.push(*q);
        }
        h.pop();
    }
    h
}

/// Fills a convex polygon into the frame at horizontal offset `ox`.
fn fill(img: &mut RgbImage, ox: u32, w: u32, poly: &[Point2<f64>], color: [u8; 3]) {
    if poly.len() < 3 {
        return;
    }
    let (h, fw) = (img.height() as f64, w as f64);
    let y0 = poly
        .iter()
        .map(|p| p.y)
        .fold(f64::INFINITY, f64::min)
        .max(0.0)
        .floor() as u32;
    let y1 = poly
        .iter()
        .map(|p| p.y)
        .fold(f64::NEG_INFINITY, f64::max)
        .min(h - 1.0)
        .ceil() as u32;
    for y in y0..=y1 {
        let yc = y as f64 + 0.5;
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for i in 0..poly.len() {
            let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
            if (a.y <= yc) != (b.y <= yc) {
                let x = a.x + (yc - a.y) / (b.y - a.y) * (b.x - a.x);
                lo = lo.min(x);
                hi = hi.max(x);
            }
        }
        if lo > hi {
            continue;
        }
        let (xa, xb) = (lo.max(0.0).round() as u32, hi.min(fw - 1.0).round() as u32);
        for x in xa..=xb.min(w - 1) {
            img.put_pixel(ox + x, y, Rgb(color));
        }
    }
}

fn shade(c: [f32; 3], k: f64) -> [u8; 3] {
    c.map(|v| (v as f64 * k * 255.0).clamp(0.0, 255.0) as u8)
}

/// Draws the snapshots of a trial side by side: the table, the objects'
/// convex pieces in their part colours, the hand in grey, each frame
/// `cfg.width` x `cfg.height` pixels. Write it with `image.save(path)`.
pub fn render_trial(scene: &TrialScene, snapshots: &[Snapshot], cfg: &RenderConfig) -> RgbImage {
    let (w, h) = (cfg.width.clamp(16, 4096), cfg.height.clamp(16, 4096));
    let n = snapshots.len().max(1) as u32;
    let mut img = RgbImage::from_pixel(w * n, h, Rgb([235, 238, 242]));
    let view = View::new(&RenderConfig {
        width: w,
        height: h,
        ..*cfg
    });
    let light = Vector3::new(0.3, -0.4, 1.0).normalize();
    let pieces: Vec<Vec<(ConvexPiece, [f32; 3])>> = scene
        .objects
        .iter()
        .map(|o| {
            o.tool
                .parts
                .iter()
                .flat_map(|p| convex_pieces(p).into_iter().map(move |c| (c, p.color)))
                .collect()
        })
        .collect();
    for (i, s) in snapshots.iter().enumerate() {
        let ox = i as u32 * w;
        // The table top.
        let corners = [[-0.1, -0.6], [1.0, -0.6], [1.0, 0.6], [-0.1, 0.6]];
        let table: Vec<Point2<f64>> = corners
            .iter()
            .filter_map(|c| view.project(&Point3::new(c[0], c[1], 0.0)).map(|p| p.0))
            .collect();
        fill(&mut img, ox, w, &hull(table), [176, 140, 102]);
        let mut drawn: Vec<(f64, Vec<Point2<f64>>, [u8; 3])> = Vec::new();
        let mut add = |piece: &ConvexPiece, pose: &Isometry3<f64>, color: [f32; 3]| {
            let pts: Vec<Point3<f64>> = piece.outline_points().iter().map(|p| pose * p).collect();
            let proj: Vec<(Point2<f64>, f64)> =
                pts.iter().filter_map(|p| view.project(p)).collect();
            if proj.len() < 3 {
                return;
            }
            let depth = proj.iter().map(|p| p.1).sum::<f64>() / proj.len() as f64;
            // Shade by the piece's mean upward-facing: its centre's height
            // over the lowest point stands in for a normal.
            let c = pts.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / pts.len() as f64;
            let toward = (view.eye - c).normalize();
            let k = 0.65 + 0.35 * light.dot(&toward).abs();
            drawn.push((
                depth,
                hull(proj.into_iter().map(|p| p.0).collect()),
                shade(color, k),
            ));
        };
        for (o, pose) in pieces.iter().zip(&s.objects) {
            for (piece, color) in o {
                add(piece, pose, *color);
            }
        }
        let hand = hand_part_poses(&s.tcp, s.width_m);
        for (k, pose) in hand.iter().enumerate() {
            let half = if k == 0 { PALM_HALF } else { FINGER_HALF };
            let piece = ConvexPiece::Cuboid {
                half: Vector3::from(half),
                pose: Isometry3::identity(),
            };
            add(&piece, pose, [0.35, 0.36, 0.40]);
        }
        drawn.sort_by(|a, b| b.0.total_cmp(&a.0));
        for (_, poly, color) in &drawn {
            fill(&mut img, ox, w, poly, *color);
        }
        // A thin separator between frames.
        for y in 0..h {
            img.put_pixel(ox, y, Rgb([90, 90, 90]));
        }
    }
    img
}

/// Renders and writes a trial's picture as PNG.
///
/// # Errors
/// [`crate::SimError::Image`] when the file cannot be written.
pub fn save_trial_png(
    path: impl AsRef<std::path::Path>,
    scene: &TrialScene,
    snapshots: &[Snapshot],
    cfg: &RenderConfig,
) -> Result<()> {
    render_trial(scene, snapshots, cfg).save(path)?;
    Ok(())
}
