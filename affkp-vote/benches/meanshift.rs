//! Mean-shift speed: the scikit-learn-compatible flat mean shift on 10,000
//! votes with bin seeding (4 clusters + 20 % uniform outliers, bandwidth
//! 2 cm; target <= 36 ms; scikit-learn's `MeanShift` with `bin_seeding=True`
//! took about 3.6 s on a 2-core machine), the same without bin seeding, and the densest mode of 2,000
//! keypoint votes.

use affkp_vote::{Kernel, MeanShift};
use criterion::{Criterion, criterion_group, criterion_main};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

/// A standard normal sample (Box-Muller).
fn normal(rng: &mut StdRng) -> f64 {
    let u: f64 = rng.random::<f64>().max(f64::MIN_POSITIVE);
    let v: f64 = rng.random();
    (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
}

/// `n` votes: four Gaussian clusters (sigma 1 cm) 10 cm apart and a share
/// `outliers` spread uniformly over a 50 cm cube.
fn votes(n: usize, outliers: f64, seed: u64) -> Vec<[f64; 3]> {
    let mut rng = StdRng::seed_from_u64(seed);
    let centers = [
        [0.0, 0.0, 0.6],
        [0.1, 0.0, 0.6],
        [0.0, 0.1, 0.65],
        [0.1, 0.1, 0.7],
    ];
    let n_out = (n as f64 * outliers) as usize;
    (0..n)
        .map(|i| {
            if i < n_out {
                std::array::from_fn(|a| {
                    let c = if a == 2 { 0.6 } else { 0.05 };
                    c + rng.random_range(-0.25..0.25)
                })
            } else {
                let c = centers[i % 4];
                std::array::from_fn(|a| c[a] + 0.01 * normal(&mut rng))
            }
        })
        .collect()
}

fn bench_meanshift(c: &mut Criterion) {
    let pts = votes(10_000, 0.2, 7);
    let binned = MeanShift {
        bin_seeding: true,
        ..MeanShift::new(0.02)
    };
    let found = binned.fit(&pts).unwrap();
    eprintln!(
        "sklearn-compatible, bin seeding: {} centres, strongest {:?}",
        found.centers.len(),
        &found.strengths[..4]
    );
    c.bench_function("sklearn_flat_10k_bin_seeding", |b| {
        b.iter(|| binned.fit(&pts).unwrap())
    });
    // Every point seeding (scikit-learn: about 42 s): slow, so few samples.
    let all = MeanShift::new(0.02);
    let mut slow = c.benchmark_group("slow");
    slow.sample_size(10);
    slow.bench_function("sklearn_flat_10k_all_seeds", |b| {
        b.iter(|| all.fit(&pts).unwrap())
    });
    slow.finish();

    let kp_votes = votes(2_000, 0.3, 11);
    let densest = MeanShift {
        kernel: Kernel::Gaussian,
        bin_seeding: true,
        max_seeds: Some(8),
        ..MeanShift::new(0.02)
    };
    c.bench_function("densest_gaussian_2k_8_seeds", |b| {
        b.iter(|| densest.densest_mode(&kp_votes).unwrap())
    });
}

criterion_group!(benches, bench_meanshift);
criterion_main!(benches);
