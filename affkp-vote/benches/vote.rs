//! Speed of a full `vote`: 12,288 points (PVN3D's points per image,
//! `ethnhe/PVN3D`), six regions (one per foreground affordance), four keypoints
//! each; target <= 5 ms on 2 cores, in f64 and in f32; with the keypoint
//! vote share and the extent refinement of the shipped model's `vote.json`.

use affkp_vote::{ExtentRefinement, PointClasses, VoteConfig, vote};
use criterion::{Criterion, criterion_group, criterion_main};
use ndarray::{Array2, Array3};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

fn normal(rng: &mut StdRng) -> f64 {
    let u: f64 = rng.random::<f64>().max(f64::MIN_POSITIVE);
    let v: f64 = rng.random();
    (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
}

/// 12,288 points: 22 % background, the rest split over six regions 20 cm
/// apart (5 cm patches); offsets to the region's keypoints with 5 mm noise
/// and 10 % wild offsets; soft one-hot probabilities.
fn scene(seed: u64) -> (Array2<f64>, Array2<f64>, Array3<f64>) {
    let n = 12_288;
    let mut rng = StdRng::seed_from_u64(seed);
    let mut points = Array2::zeros((n, 3));
    let mut probs = Array2::from_elem((n, 7), 0.02);
    let mut offsets = Array3::zeros((n, 4, 3));
    for i in 0..n {
        let label = if i % 9 < 2 { 0 } else { 1 + i % 6 };
        let center = [
            0.2 * (label % 3) as f64 - 0.2,
            0.2 * (label / 3) as f64 - 0.1,
            0.8,
        ];
        let x: [f64; 3] = std::array::from_fn(|a| {
            center[a] + rng.random_range(-0.025..0.025) * if a == 2 { 0.2 } else { 1.0 }
        });
        for a in 0..3 {
            points[[i, a]] = x[a];
        }
        probs[[i, label]] = 0.88;
        if label == 0 {
            continue;
        }
        let kp = [
            [0.03, 0.0, 0.0],
            [-0.03, 0.0, 0.0],
            [0.0, 0.02, 0.0],
            [0.0, -0.02, 0.0],
        ];
        let wild = rng.random::<f64>() < 0.1;
        for j in 0..4 {
            for a in 0..3 {
                offsets[[i, j, a]] = if wild {
                    rng.random_range(-0.1..0.1)
                } else {
                    center[a] + kp[j][a] - x[a] + 0.005 * normal(&mut rng)
                };
            }
        }
    }
    (points, probs, offsets)
}

/// Benchmarks `vote` on one scene's arrays under `name`.
fn bench_one<T: affkp_vote::VoteScalar>(
    c: &mut Criterion,
    name: &str,
    (points, probs, offsets): (&Array2<T>, &Array2<T>, &Array3<T>),
    config: &VoteConfig,
) {
    c.bench_function(name, |b| {
        b.iter(|| {
            vote(
                points.view(),
                PointClasses::Probabilities(probs.view()),
                offsets.view(),
                config,
            )
            .unwrap()
        })
    });
}

fn bench_vote(c: &mut Criterion) {
    let (points, probs, offsets) = scene(3);
    let config = VoteConfig::default();
    let regions = vote(
        points.view(),
        PointClasses::Probabilities(probs.view()),
        offsets.view(),
        &config,
    )
    .unwrap();
    eprintln!(
        "{} regions, scores {:?}",
        regions.len(),
        regions.iter().map(|r| r.score).collect::<Vec<_>>()
    );
    let arrays = (&points, &probs, &offsets);
    bench_one(c, "vote_12288_points_6_regions", arrays, &config);
    // Half of each region's points vote each keypoint (the shortest
    // offsets): a selection per keypoint on top of the default's work.
    let share = VoteConfig {
        keypoint_vote_share: 0.5,
        ..VoteConfig::default()
    };
    bench_one(c, "vote_12288_points_6_regions_share_0.5", arrays, &share);
    // And every region's two pairs moved to its extent, one along its
    // voted axis and one across it (a principal-axis fit per region).
    let extent = VoteConfig {
        extent: vec![
            ExtentRefinement {
                pairs: [true, false],
                ..ExtentRefinement::default()
            },
            ExtentRefinement {
                pairs: [false, true],
                across: true,
                ..ExtentRefinement::default()
            },
        ],
        ..share
    };
    bench_one(
        c,
        "vote_12288_points_6_regions_share_0.5_extent",
        arrays,
        &extent,
    );
}

/// The same scene in f32, as a network predicts it: read in place.
fn bench_vote_f32(c: &mut Criterion) {
    let (points, probs, offsets) = scene(3);
    let (points, probs, offsets) = (
        points.mapv(|v| v as f32),
        probs.mapv(|v| v as f32),
        offsets.mapv(|v| v as f32),
    );
    bench_one(
        c,
        "vote_12288_points_6_regions_f32",
        (&points, &probs, &offsets),
        &VoteConfig::default(),
    );
}

criterion_group!(benches, bench_vote, bench_vote_f32);
criterion_main!(benches);
