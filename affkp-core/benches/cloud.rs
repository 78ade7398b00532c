//! Cloud + normals from a 640x480 depth image (target: <= 5 ms on one core).

use affkp_core::{CameraIntrinsics, CloudConfig, DepthImage, NormalConfig, PointCloud, normal_map};
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

/// A table plane with a sphere on it, ~0.8-1.2 m away, with a border of
/// missing depth and Kinect-like noise (depth-dependent jitter of a few
/// millimetres and 1 % dropouts, from a fixed LCG): noise makes the
/// neighbour tests of the normal estimator unpredictable, as on real frames.
fn scene(cam: &CameraIntrinsics) -> DepthImage {
    let (w, h) = cam.size();
    let mut d = vec![0u16; w * h];
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut uniform = move || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    for v in 0..h {
        for u in 0..w {
            let r = nalgebra::Vector3::new(
                (u as f64 - cam.cx) / cam.fx,
                (v as f64 - cam.cy) / cam.fy,
                1.0,
            );
            // table: plane through (0, 0.2, 1) tilted toward the camera
            let n = nalgebra::Vector3::new(0.0, -0.8, -0.6).normalize();
            let p0 = nalgebra::Vector3::new(0.0, 0.2, 1.0);
            let mut z = n.dot(&p0) / n.dot(&r);
            let c = nalgebra::Vector3::new(0.0, 0.05, 0.9);
            let (a, b, cc) = (r.dot(&r), -2.0 * r.dot(&c), c.dot(&c) - 0.01);
            let disc = b * b - 4.0 * a * cc;
            if disc >= 0.0 {
                z = z.min((-b - disc.sqrt()) / (2.0 * a));
            }
            // sigma(z) = 1.5 mm + 2.5 mm/m^2 (z - 0.4 m)^2 (Nguyen et al. 2012),
            // as a sum of uniforms
            let sigma = 1.5e-3 + 2.5e-3 * (z - 0.4).powi(2);
            let jitter = (uniform() + uniform() + uniform() - 1.5) * 2.0 * sigma;
            if u > 20 && v > 10 && z > 0.0 && z < 3.0 && uniform() > 0.01 {
                d[v * w + u] = ((z + jitter) * 1000.0).round() as u16;
            }
        }
    }
    DepthImage::from_vec(w, h, d).unwrap()
}

fn bench(c: &mut Criterion) {
    let cam = CameraIntrinsics::umd_kinect();
    let depth = scene(&cam);
    let cfg = CloudConfig::default();
    c.bench_function("cloud_12288_with_normals_640x480", |b| {
        b.iter(|| PointCloud::from_depth(black_box(&depth), None, &cam, &cfg).unwrap())
    });
    let no_normals = CloudConfig {
        normals: None,
        ..cfg
    };
    c.bench_function("cloud_12288_no_normals_640x480", |b| {
        b.iter(|| PointCloud::from_depth(black_box(&depth), None, &cam, &no_normals).unwrap())
    });
    c.bench_function("normal_map_640x480", |b| {
        b.iter(|| normal_map(black_box(&depth), &cam, 2000, &NormalConfig::default()).unwrap())
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
