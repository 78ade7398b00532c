//! Pictures of a sample: labels in the paper's colours (Fig. 4: background
//! white, grasp red, cut green, scoop blue, contain yellow, pound cyan,
//! wrap-grasp purple) with numbered keypoints.

use affkp_core::{Affordance, Canvas, RgbImage};
use ndarray::Array3;

use crate::sample::Sample;

/// Draws the sample's labels over a lightened copy of its RGB image and its
/// keypoints as numbered dots (kp1 -> kp2 joined by a line).
pub fn draw_sample(sample: &Sample) -> RgbImage {
    let rgb = sample.rgb.as_array();
    let (h, w, _) = rgb.dim();
    let mut img = Array3::<u8>::zeros((h, w, 3));
    for v in 0..h {
        for u in 0..w {
            let l = sample.label.get(u, v).unwrap_or(0);
            let color = Affordance::from_id(l)
                .unwrap_or(Affordance::Background)
                .color();
            // Background: the paper's white, with a trace of the scene;
            // labels: their colour, shaded a little by the image.
            let keep = if l == 0 { 0.3 } else { 0.25 };
            for k in 0..3 {
                let x = keep * rgb[[v, u, k]] as f64 + (1.0 - keep) * color[k] as f64;
                img[[v, u, k]] = x.round().clamp(0.0, 255.0) as u8;
            }
        }
    }
    let mut canvas = Canvas::from_image(RgbImage::from_array(img).expect("three channels"));
    let r = (w as f64 / 160.0).max(1.5);
    let scale = ((w / 320) as i64).max(1);
    let projected: Vec<Vec<Option<(f64, f64)>>> = sample
        .regions
        .iter()
        .map(|region| {
            region
                .keypoints
                .0
                .iter()
                .map(|p| sample.camera.project(p).map(|uv| (uv.x, uv.y)))
                .collect()
        })
        .collect();
    // Lines, then rings, then dots, then digits, so no dot hides another.
    for px in &projected {
        if let (Some(a), Some(b)) = (px[0], px[1]) {
            canvas.line(a, b, 0.0, [40, 40, 40]);
        }
    }
    for (radius, color) in [(r + 1.0, [255, 255, 255]), (r, [0, 0, 0])] {
        for &(u, v) in projected.iter().flatten().flatten() {
            canvas.disc(u, v, radius, color);
        }
    }
    for px in &projected {
        for (j, p) in px.iter().enumerate() {
            if let Some((u, v)) = *p {
                canvas.text(
                    (u + r + 2.0) as i64,
                    (v - r - 2.0 - 4.0 * scale as f64) as i64,
                    scale,
                    &(j + 1).to_string(),
                    [0, 0, 0],
                );
            }
        }
    }
    canvas.into_image()
}

#[cfg(all(test, feature = "synth"))]
mod tests {
    use super::*;
    use crate::scene::{SceneConfig, generate};

    #[test]
    fn labels_in_paper_colours_and_dots_on_keypoints() {
        let s = generate(&SceneConfig::with_size(320, 240).unwrap(), 4).unwrap();
        let img = draw_sample(&s);
        // A labelled pixel far from any keypoint has (mostly) its colour.
        let kp_px: Vec<(f64, f64)> = s
            .regions
            .iter()
            .flat_map(|r| {
                r.keypoints
                    .0
                    .iter()
                    .map(|p| s.camera.project(p).unwrap())
                    .map(|q| (q.x, q.y))
            })
            .collect();
        let mut checked = 0;
        for v in 0..240 {
            for u in 0..320 {
                let (uf, vf) = (u as f64, v as f64);
                let near_dot = kp_px
                    .iter()
                    .any(|&(x, y)| (x - uf).abs() < 12.0 && (y - vf).abs() < 12.0);
                let near_line = kp_px.chunks(4).any(|k| {
                    let ((ax, ay), (bx, by)) = (k[0], k[1]);
                    let (dx, dy) = (bx - ax, by - ay);
                    let t = (((uf - ax) * dx + (vf - ay) * dy) / (dx * dx + dy * dy).max(1e-9))
                        .clamp(0.0, 1.0);
                    (ax + t * dx - uf).hypot(ay + t * dy - vf) < 2.0
                });
                let near = near_dot || near_line;
                let l = s.label.get(u, v).unwrap();
                if l != 0 && !near {
                    let c = Affordance::from_id(l).unwrap().color();
                    let p = img.get(u, v).unwrap();
                    for k in 0..3 {
                        assert!(
                            (p[k] as i32 - c[k] as i32).abs() <= 64,
                            "{l} at ({u},{v}): {p:?} vs {c:?}"
                        );
                    }
                    checked += 1;
                }
            }
        }
        assert!(checked > 0);
        // Each keypoint's pixel is black (the dot).
        for &(x, y) in &kp_px {
            if x >= 0.0 && y >= 0.0 && x < 319.5 && y < 239.5 {
                assert_eq!(
                    img.get(x.round() as usize, y.round() as usize),
                    Some([0, 0, 0])
                );
            }
        }
    }
}
