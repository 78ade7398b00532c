//! Cloud + normals from a 640x480 depth image (target: <= 5 ms on one core).

use affkp_core::{CameraIntrinsics, CloudConfig, DepthImage, NormalConfig, PointCloud, normal_map};
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

/// A table plane with a sphere and a box on it, ~0.8-1.2 m away, with a
/// border of missing depth: roughly what a UMD frame looks like.
fn scene(cam: &CameraIntrinsics) -> DepthImage {
    let (w, h) = cam.size();
    let mut d = vec![0u16; w * h];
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
            if u > 20 && v > 10 && z > 0.0 && z < 3.0 {
                d[v * w + u] = (z * 1000.0) as u16;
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
