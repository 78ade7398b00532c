//! Normals of synthetic depth images against analytic normals.
//!
//! Depth is quantised to whole millimetres (as on disk), so the estimate
//! carries quantisation noise: with k = 5 px at ~1 m, 1 mm steps move the
//! least-squares gradient by up to ~0.1 mm/px, i.e. a few degrees. Tolerances
//! below are stated per test; they were set from the error distribution of
//! this estimator with a margin, and the exact cases are checked to 1e-6.

use affkp_core::{CameraIntrinsics, DepthImage, NormalConfig, normal_map};
use nalgebra::Vector3;

fn cam() -> CameraIntrinsics {
    CameraIntrinsics::umd_kinect()
}

fn ray(cam: &CameraIntrinsics, u: usize, v: usize) -> Vector3<f64> {
    Vector3::new(
        (u as f64 - cam.cx) / cam.fx,
        (v as f64 - cam.cy) / cam.fy,
        1.0,
    )
}

/// Renders `z(u, v)` in millimetres (0 = miss) and the analytic normal.
fn render(
    cam: &CameraIntrinsics,
    mut hit: impl FnMut(Vector3<f64>) -> Option<(f64, Vector3<f64>)>,
) -> (DepthImage, Vec<Option<Vector3<f64>>>) {
    let (w, h) = cam.size();
    let mut depth = vec![0u16; w * h];
    let mut normals = vec![None; w * h];
    for v in 0..h {
        for u in 0..w {
            if let Some((z, n)) = hit(ray(cam, u, v)) {
                depth[v * w + u] = (z * 1000.0).round() as u16;
                normals[v * w + u] = Some(n);
            }
        }
    }
    (DepthImage::from_vec(w, h, depth).unwrap(), normals)
}

fn angle_errors_deg(
    est: &ndarray::Array3<f32>,
    truth: &[Option<Vector3<f64>>],
    keep: impl Fn(usize, usize, &Vector3<f64>) -> bool,
) -> Vec<f64> {
    let (h, w) = (est.shape()[0], est.shape()[1]);
    let mut errs = Vec::new();
    for v in 0..h {
        for u in 0..w {
            let Some(t) = truth[v * w + u] else { continue };
            if !keep(u, v, &t) {
                continue;
            }
            let e = Vector3::new(
                f64::from(est[[v, u, 0]]),
                f64::from(est[[v, u, 1]]),
                f64::from(est[[v, u, 2]]),
            );
            assert!(e.norm() > 0.5, "no normal at ({u}, {v})");
            errs.push(e.normalize().dot(&t).clamp(-1.0, 1.0).acos().to_degrees());
        }
    }
    errs.sort_by(f64::total_cmp);
    errs
}

fn quantile(sorted: &[f64], q: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

#[test]
fn wall_facing_the_camera_is_exact() {
    let cam = cam();
    let (depth, _) = render(&cam, |_| Some((1.25, Vector3::new(0.0, 0.0, -1.0))));
    for correction in [false, true] {
        let cfg = NormalConfig {
            perspective_correction: correction,
            ..NormalConfig::default()
        };
        let n = normal_map(&depth, &cam, 2000, &cfg).unwrap();
        for v in 0..480 {
            for u in 0..640 {
                let e = [n[[v, u, 0]], n[[v, u, 1]], n[[v, u, 2]]];
                if correction {
                    assert!(e[0].abs() < 1e-6 && e[1].abs() < 1e-6, "{e:?} at {u},{v}");
                    assert!((e[2] + 1.0).abs() < 1e-6);
                } else {
                    // normalSpeed's formula also gives (0, 0, -1) on a wall.
                    assert!((e[2] + 1.0).abs() < 1e-6);
                }
            }
        }
    }
}

/// A plane tilted 35 degrees about y and 20 about x, 1 m away.
#[test]
fn tilted_plane_matches_analytic_normal() {
    let cam = cam();
    let n_true =
        nalgebra::Rotation3::from_euler_angles(20f64.to_radians(), 35f64.to_radians(), 0.0)
            * Vector3::new(0.0, 0.0, -1.0);
    let p0 = Vector3::new(0.0, 0.0, 1.0);
    let (depth, truth) = render(&cam, |r| {
        let t = n_true.dot(&p0) / n_true.dot(&r);
        (t > 0.3 && t < 1.9).then_some((t, n_true))
    });
    let cfg = NormalConfig::default();
    let est = normal_map(&depth, &cam, 2000, &cfg).unwrap();
    // Judge pixels whose 5-px neighbourhood lies on the plane (not across the
    // edge where the rendered plane is cut off).
    let on = |u: usize, v: usize| truth.get(v * 640 + u).is_some_and(|t| t.is_some());
    let inside = |u: usize, v: usize| {
        u >= 6
            && v >= 6
            && u + 6 < 640
            && v + 6 < 480
            && on(u - 6, v - 6)
            && on(u + 6, v + 6)
            && on(u - 6, v + 6)
            && on(u + 6, v - 6)
    };
    let errs = angle_errors_deg(&est, &truth, |u, v, _| inside(u, v));
    assert!(errs.len() > 100_000);
    let (med, p95, max) = (
        quantile(&errs, 0.5),
        quantile(&errs, 0.95),
        errs[errs.len() - 1],
    );
    println!("plane, corrected: median {med:.3} p95 {p95:.3} max {max:.3} deg");
    assert!(med < 1.0, "median {med}");
    assert!(p95 < 2.5, "p95 {p95}");

    // normalSpeed's on-axis formula is off away from the optical axis; the
    // correction must be strictly better there.
    let raw = normal_map(
        &depth,
        &cam,
        2000,
        &NormalConfig {
            perspective_correction: false,
            ..cfg
        },
    )
    .unwrap();
    let far = |u: usize, v: usize, _: &Vector3<f64>| {
        inside(u, v) && (!(100..=540).contains(&u) || !(60..=420).contains(&v))
    };
    let errs_raw = angle_errors_deg(&raw, &truth, far);
    let errs_cor = angle_errors_deg(&est, &truth, far);
    let (m_raw, m_cor) = (quantile(&errs_raw, 0.5), quantile(&errs_cor, 0.5));
    println!("plane edges: normalSpeed median {m_raw:.3}, corrected {m_cor:.3} deg");
    assert!(m_cor < m_raw / 2.0, "{m_cor} vs {m_raw}");
}

/// A sphere of radius 0.2 m centred 1 m in front of the camera.
#[test]
fn sphere_matches_analytic_normal() {
    let cam = cam();
    let c = Vector3::new(0.05, -0.03, 1.0);
    let radius = 0.2;
    let (depth, truth) = render(&cam, |r| {
        // |t r - c|^2 = R^2, nearest root.
        let a = r.dot(&r);
        let b = -2.0 * r.dot(&c);
        let cc = c.dot(&c) - radius * radius;
        let disc = b * b - 4.0 * a * cc;
        if disc < 0.0 {
            return None;
        }
        let t = (-b - disc.sqrt()) / (2.0 * a);
        let p = r * t;
        Some((t, (p - c) / radius))
    });
    let est = normal_map(&depth, &cam, 2000, &NormalConfig::default()).unwrap();
    // Judge pixels whose surface faces the camera within 60 degrees and
    // whose 5-px neighbourhood lies on the sphere (not across its rim).
    let w = 640;
    let on = |u: usize, v: usize| truth.get(v * w + u).is_some_and(|t| t.is_some());
    let errs = angle_errors_deg(&est, &truth, |u, v, t| {
        let r = ray(&cam, u, v).normalize();
        -t.dot(&r) > 0.5
            && u >= 6
            && v >= 6
            && on(u - 6, v - 6)
            && on(u + 6, v + 6)
            && on(u - 6, v + 6)
            && on(u + 6, v - 6)
    });
    assert!(errs.len() > 10_000);
    let (med, p95) = (quantile(&errs, 0.5), quantile(&errs, 0.95));
    println!(
        "sphere: median {med:.3} p95 {p95:.3} deg over {} px",
        errs.len()
    );
    assert!(med < 2.0, "median {med}");
    assert!(p95 < 5.0, "p95 {p95}");
}

#[test]
fn pixels_without_depth_have_no_normal() {
    let cam = CameraIntrinsics::new(100.0, 100.0, 16.0, 12.0, 32, 24).unwrap();
    let mut d = vec![900u16; 32 * 24];
    d[5 * 32 + 7] = 0;
    d[6 * 32 + 7] = 2500; // beyond max depth
    let depth = DepthImage::from_vec(32, 24, d).unwrap();
    let n = normal_map(&depth, &cam, 2000, &NormalConfig::default()).unwrap();
    for (u, v) in [(7, 5), (7, 6)] {
        assert_eq!([n[[v, u, 0]], n[[v, u, 1]], n[[v, u, 2]]], [0.0; 3]);
    }
    // Neighbours of the holes still have normals, facing the camera.
    assert!((n[[5, 8, 2]] + 1.0).abs() < 1e-6);
}
