//! Speed of one frame (target: well under 1 us, issue 5).

use std::hint::black_box;

use affkp_core::{Affordance, Keypoints};
use affkp_frames::{
    FrameTolerance, Preference, fit_cylinder, fit_round_body, frame_from, natural_symmetry,
    preferred_frame, width_across_axis,
};
use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Point3;

fn bench(c: &mut Criterion) {
    let kp = Keypoints::from_arrays([
        [-0.05, 0.003, 0.5],
        [0.05, -0.002, 0.51],
        [0.001, -0.01, 0.49],
        [-0.002, 0.011, 0.5],
    ]);
    for a in [
        Affordance::Grasp,
        Affordance::Contain,
        Affordance::WrapGrasp,
    ] {
        c.bench_function(&format!("frame_from/{a}"), |b| {
            b.iter(|| frame_from(black_box(a), black_box(&kp)))
        });
    }
    let pref = Preference::default();
    let tol = FrameTolerance::default();
    c.bench_function("preferred_frame/contain (4 orderings)", |b| {
        b.iter(|| {
            preferred_frame(
                black_box(Affordance::Contain),
                black_box(&kp),
                natural_symmetry(Affordance::Contain),
                &pref,
                &tol,
            )
        })
    });
    // A spoon handle's region at 12,288 points per image: about 100 points.
    let handle: Vec<Point3<f64>> = (0..100)
        .map(|k| {
            let y = 0.005 * ((k % 10) as f64 / 4.5 - 1.0);
            Point3::new(
                0.012 * (k / 10) as f64,
                y,
                0.5 + (2.5e-5 - y * y).max(0.0).sqrt(),
            )
        })
        .collect();
    c.bench_function("width_across_axis/100 points", |b| {
        b.iter(|| width_across_axis(black_box(&handle)))
    });
    // A sausage's region: 300 points on the visible half of a 1.3 cm
    // capsule body 9 cm long, with a deterministic +-1 mm jitter.
    let sausage: Vec<Point3<f64>> = (0..300)
        .map(|i| {
            let a = std::f64::consts::PI * (i % 15) as f64 / 14.0;
            let r = 0.013 + 0.001 * (((i * 7919) % 13) as f64 / 6.0 - 1.0);
            Point3::new(0.0045 * (i / 15) as f64, r * a.cos(), 0.013 + r * a.sin())
        })
        .collect();
    c.bench_function("fit_cylinder/300 points", |b| {
        b.iter(|| fit_cylinder(black_box(&sausage)))
    });
    // A cup's side: 300 points, radius 4 cm, 9 cm tall, voted axis 30
    // degrees off (up to three fits about different axes).
    let cup: Vec<Point3<f64>> = (0..300)
        .map(|i| {
            let a = std::f64::consts::PI * (i % 15) as f64 / 14.0;
            let r = 0.04 + 0.001 * (((i * 7919) % 13) as f64 / 6.0 - 1.0);
            Point3::new(r * a.cos(), r * a.sin(), 0.0045 * (i / 15) as f64)
        })
        .collect();
    let voted = nalgebra::Unit::new_normalize(nalgebra::Vector3::new(0.5, 0.0, 0.87));
    c.bench_function("fit_round_body/cup 300 points", |b| {
        b.iter(|| fit_round_body(black_box(&cup), black_box(&voted)))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
