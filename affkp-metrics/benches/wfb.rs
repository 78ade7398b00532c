//! Speed of WFb on a Kinect-sized (480x640) map, and of per-class
//! evaluation of one image with 6 classes. Targets (issue 3): WFb <= 1.5 ms
//! on one core (single-map WFb is single-threaded); per-class evaluation
//! <= 6 ms (rayon's global pool: 2 threads on CI). The "1 thread" cases
//! run the per-class evaluation in a one-thread pool, for the single-core
//! cost.

use affkp_metrics::{WfbAccumulator, WfbEvaluator, wfb};
use criterion::{Criterion, criterion_group, criterion_main};
use ndarray::{Array2, Array3};
use std::hint::black_box;

const H: usize = 480;
const W: usize = 640;

/// A deterministic pseudo-random value in [0, 1) per pixel.
fn noise(r: usize, c: usize, k: u64) -> f64 {
    let mut x = (r as u64 * 0x9E37_79B9_7F4A_7C15) ^ (c as u64 * 0xC2B2_AE3D_27D4_EB4F) ^ k;
    x ^= x >> 31;
    x = x.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x ^= x >> 29;
    (x >> 11) as f64 / (1u64 << 53) as f64
}

/// A label image with six tool parts (one per class) side by side, about a
/// quarter of the image foreground, like a UMD frame.
fn labels() -> Array2<u8> {
    Array2::from_shape_fn((H, W), |(r, c)| {
        let (y, x) = (r as f64 - 240.0, c as f64 - 320.0);
        if y.abs() > 60.0 || x.abs() > 270.0 {
            return 0;
        }
        (((x + 270.0) / 90.0) as u8).min(5) + 1
    })
}

fn bench_wfb(c: &mut Criterion) {
    let lab = labels();
    let gt = lab.mapv(|l| l == 2);
    let fg = Array2::from_shape_fn((H, W), |(r, col)| {
        let base = if gt[[r, col]] { 0.8 } else { 0.05 };
        (base + 0.2 * (noise(r, col, 1) - 0.5)).clamp(0.0, 1.0)
    });
    c.bench_function("wfb 480x640 one-shot", |b| {
        b.iter(|| wfb(black_box(fg.view()), black_box(gt.view())).unwrap())
    });
    let mut ev = WfbEvaluator::new();
    c.bench_function("wfb 480x640 reused evaluator", |b| {
        b.iter(|| {
            ev.score(black_box(fg.view()), black_box(gt.view()))
                .unwrap()
        })
    });
    // Per-class evaluation: (H, W, 7) probabilities and the hard-mask form.
    let probs = Array3::from_shape_fn((H, W, 7), |(r, col, k)| {
        let l = lab[[r, col]] as usize;
        let v = if k == l { 0.7 } else { 0.05 };
        v + 0.05 * noise(r, col, k as u64)
    });
    let pred_labels = Array2::from_shape_fn((H, W), |(r, col)| {
        if noise(r, col, 9) < 0.05 {
            0
        } else {
            lab[[r, col]]
        }
    });
    let mut acc = WfbAccumulator::new();
    c.bench_function("per-class wfb 480x640 6 classes, probabilities", |b| {
        b.iter(|| {
            acc.add_probabilities(black_box(probs.view()), black_box(lab.view()))
                .unwrap()
        })
    });
    // The same probabilities stored class-first (7, H, W), passed as a
    // permuted view: each class map is contiguous.
    let chw = probs
        .view()
        .permuted_axes([2, 0, 1])
        .as_standard_layout()
        .into_owned();
    let mut acc = WfbAccumulator::new();
    c.bench_function(
        "per-class wfb 480x640 6 classes, probabilities (7,H,W)",
        |b| {
            b.iter(|| {
                acc.add_probabilities(
                    black_box(chw.view().permuted_axes([1, 2, 0])),
                    black_box(lab.view()),
                )
                .unwrap()
            })
        },
    );
    let mut acc = WfbAccumulator::new();
    c.bench_function("per-class wfb 480x640 6 classes, hard labels", |b| {
        b.iter(|| {
            acc.add_labels(black_box(pred_labels.view()), black_box(lab.view()))
                .unwrap()
        })
    });
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let mut acc = WfbAccumulator::new();
    c.bench_function(
        "per-class wfb 480x640 6 classes, probabilities, 1 thread",
        |b| {
            b.iter(|| {
                one.install(|| {
                    acc.add_probabilities(black_box(probs.view()), black_box(lab.view()))
                        .unwrap()
                })
            })
        },
    );
    let mut acc = WfbAccumulator::new();
    c.bench_function(
        "per-class wfb 480x640 6 classes, hard labels, 1 thread",
        |b| {
            b.iter(|| {
                one.install(|| {
                    acc.add_labels(black_box(pred_labels.view()), black_box(lab.view()))
                        .unwrap()
                })
            })
        },
    );
}

criterion_group!(benches, bench_wfb);
criterion_main!(benches);
