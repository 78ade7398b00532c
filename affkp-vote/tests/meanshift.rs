//! Mean shift against an O(N^2) brute-force reference, fixed points of the
//! shift, invariants (proptest) and planted clusters under outliers.

// Coordinates indexed by axis read like the formulas they check.
#![allow(clippy::needless_range_loop)]

use affkp_vote::{Kernel, MeanShift};
use proptest::prelude::*;
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

fn d2(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    (0..3).map(|k| (a[k] - b[k]) * (a[k] - b[k])).sum()
}

fn normal(rng: &mut StdRng) -> f64 {
    let u: f64 = rng.random::<f64>().max(f64::MIN_POSITIVE);
    let v: f64 = rng.random();
    (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
}

/// `n` points: Gaussian clusters (sigma `sigma`) around `centers`, and a
/// share `outliers` uniform in `[-half, half]^3`.
fn planted(
    n: usize,
    centers: &[[f64; 3]],
    sigma: f64,
    outliers: f64,
    half: f64,
    seed: u64,
) -> Vec<[f64; 3]> {
    let mut rng = StdRng::seed_from_u64(seed);
    let n_out = (n as f64 * outliers).round() as usize;
    (0..n)
        .map(|i| {
            if i < n_out {
                std::array::from_fn(|_| rng.random_range(-half..half))
            } else {
                let c = centers[i % centers.len()];
                std::array::from_fn(|a| c[a] + sigma * normal(&mut rng))
            }
        })
        .collect()
}

/// scikit-learn's flat `MeanShift.fit` written out directly: brute-force
/// windows, every point a seed, dict merge, sort, suppression, labels.
fn brute_sklearn(
    points: &[[f64; 3]],
    bw: f64,
    max_iter: usize,
) -> (Vec<[f64; 3]>, Vec<usize>, Vec<usize>) {
    let mut found: Vec<([f64; 3], usize)> = Vec::new();
    for seed in points {
        let mut mean = *seed;
        let mut it = 0;
        let mut n;
        loop {
            let window: Vec<&[f64; 3]> =
                points.iter().filter(|p| d2(p, &mean) <= bw * bw).collect();
            n = window.len();
            let old = mean;
            mean = std::array::from_fn(|a| window.iter().map(|p| p[a]).sum::<f64>() / n as f64);
            if d2(&mean, &old).sqrt() <= 1e-3 * bw || it == max_iter {
                break;
            }
            it += 1;
        }
        // Merge centres equal up to rounding (sklearn merges bit-equal ones;
        // the summation order differs here).
        match found.iter_mut().find(|f| d2(&f.0, &mean) < 1e-24) {
            Some(f) => f.1 = n,
            None => found.push((mean, n)),
        }
    }
    found.sort_by(|a, b| b.1.cmp(&a.1).then(b.0.partial_cmp(&a.0).unwrap()));
    let mut keep = vec![true; found.len()];
    for i in 0..found.len() {
        if keep[i] {
            for j in 0..found.len() {
                if d2(&found[i].0, &found[j].0) <= bw * bw {
                    keep[j] = false;
                }
            }
            keep[i] = true;
        }
    }
    let kept: Vec<([f64; 3], usize)> = found
        .into_iter()
        .zip(keep)
        .filter(|x| x.1)
        .map(|x| x.0)
        .collect();
    let labels = points
        .iter()
        .map(|p| {
            (0..kept.len())
                .min_by(|&i, &j| d2(p, &kept[i].0).partial_cmp(&d2(p, &kept[j].0)).unwrap())
                .unwrap()
        })
        .collect();
    (
        kept.iter().map(|k| k.0).collect(),
        kept.iter().map(|k| k.1).collect(),
        labels,
    )
}

#[test]
fn kd_tree_fit_matches_brute_force() {
    for (seed, max_iter) in [(1, 300), (2, 300), (3, 1)] {
        // 1200 points seeding from every point: large enough for the k-d
        // tree (the fit scans sets below 2^20 point-seed pairs).
        let pts = planted(
            1200,
            &[[0.0, 0.0, 0.5], [0.05, 0.0, 0.5], [0.0, 0.06, 0.52]],
            0.01,
            0.3,
            0.1,
            seed,
        );
        let ms = MeanShift {
            max_iter,
            ..MeanShift::new(0.015)
        };
        let got = ms.fit(&pts).unwrap();
        let (centers, strengths, labels) = brute_sklearn(&pts, 0.015, max_iter);
        assert_eq!(got.centers.len(), centers.len(), "seed {seed}");
        for (g, w) in got.centers.iter().zip(&centers) {
            assert!(d2(g, w).sqrt() < 1e-12, "seed {seed}: {g:?} vs {w:?}");
        }
        assert_eq!(got.strengths, strengths, "seed {seed}");
        let got_labels: Vec<usize> = got.labels.iter().map(|l| l.unwrap()).collect();
        assert_eq!(got_labels, labels, "seed {seed}");
    }
}

/// The truncated-Gaussian shift written out directly.
fn brute_gaussian_mode(votes: &[[f64; 3]], seed: [f64; 3], bw: f64, cutoff: f64) -> [f64; 3] {
    let mut y = seed;
    for _ in 0..=300 {
        let (mut s, mut w) = ([0.0; 3], 0.0);
        for v in votes {
            let d = d2(v, &y);
            if d <= (cutoff * bw).powi(2) {
                let k = (-d / (2.0 * bw * bw)).exp();
                w += k;
                for a in 0..3 {
                    s[a] += k * v[a];
                }
            }
        }
        let old = y;
        y = s.map(|x| x / w);
        if d2(&y, &old).sqrt() <= 1e-3 * bw {
            break;
        }
    }
    y
}

#[test]
fn densest_gaussian_mode_matches_brute_force() {
    // Two modes, the first with twice the votes of the second.
    let votes = planted(
        400,
        &[[0.0, 0.0, 0.6], [0.0, 0.0, 0.6], [0.04, 0.0, 0.6]],
        0.006,
        0.3,
        0.1,
        9,
    );
    let bw = 0.01;
    let ms = MeanShift {
        kernel: Kernel::Gaussian,
        ..MeanShift::new(bw)
    };
    let mode = ms.densest_mode(&votes).unwrap();
    // Brute force: every vote seeds; the converged position with the most
    // votes within one bandwidth wins.
    let best = votes
        .iter()
        .map(|v| brute_gaussian_mode(&votes, *v, bw, 3.0))
        .max_by_key(|c| votes.iter().filter(|v| d2(v, c) <= bw * bw).count())
        .unwrap();
    // Seeds of one basin stop within the tolerance (1e-3 bandwidth) of its
    // mode, and either implementation may pick another of them.
    assert!(
        d2(&mode.center, &best).sqrt() < 2e-3 * bw,
        "{:?} vs {best:?}",
        mode.center
    );
    assert!(d2(&mode.center, &[0.0, 0.0, 0.6]).sqrt() < 2e-3);
    let inliers: Vec<usize> = (0..votes.len())
        .filter(|&i| d2(&votes[i], &mode.center) <= bw * bw)
        .collect();
    assert_eq!(mode.inliers, inliers);
}

#[test]
fn modes_are_fixed_points_of_the_shift() {
    let pts = planted(500, &[[0.0, 0.0, 0.5], [0.1, 0.0, 0.5]], 0.01, 0.2, 0.15, 4);
    let bw = 0.02;
    // Flat kernel, tolerance 0: a seed stops only when its window's mean is
    // exactly where it stands.
    let flat = MeanShift {
        tolerance: 0.0,
        ..MeanShift::new(bw)
    };
    let c = flat.fit(&pts).unwrap();
    for center in &c.centers {
        let window: Vec<&[f64; 3]> = pts.iter().filter(|p| d2(p, center) <= bw * bw).collect();
        let mean: [f64; 3] =
            std::array::from_fn(|a| window.iter().map(|p| p[a]).sum::<f64>() / window.len() as f64);
        assert!(
            d2(&mean, center).sqrt() < 1e-12,
            "{center:?} moves to {mean:?}"
        );
    }
    // Gaussian densest mode with a tight tolerance: one more shift moves it
    // by at most about that tolerance.
    let gauss = MeanShift {
        kernel: Kernel::Gaussian,
        tolerance: 1e-7,
        ..MeanShift::new(bw)
    };
    let mode = gauss.densest_mode(&pts).unwrap();
    let again = brute_gaussian_mode(&pts, mode.center, bw, 3.0);
    assert!(d2(&again, &mode.center).sqrt() < 1e-7 * bw * 2.0);
}

#[test]
fn planted_clusters_are_recovered_under_30_percent_outliers() {
    let truth = [[0.0, 0.0, 0.6], [0.08, 0.0, 0.62], [0.0, 0.08, 0.58]];
    let pts = planted(3000, &truth, 0.004, 0.3, 0.2, 5);
    // scikit-learn-compatible clustering: the three strongest centres are the
    // planted ones; outliers are spread out, so their centres are weak.
    let ms = MeanShift {
        bin_seeding: true,
        ..MeanShift::new(0.015)
    };
    let c = ms.fit(&pts).unwrap();
    assert!(
        c.strengths[2] > 5 * c.strengths[3],
        "{:?}",
        &c.strengths[..5]
    );
    for t in &truth {
        assert!(
            c.centers[..3].iter().any(|m| d2(m, t).sqrt() < 1.5e-3),
            "{t:?} not among {:?}",
            &c.centers[..3]
        );
    }
    // Peeling: three modes, each within 1.5 mm of a planted centre, each
    // holding most of its 700 points (90 % of a 3D Gaussian lies within
    // 2.5 sigma = 1 cm).
    let peel = MeanShift {
        kernel: Kernel::Gaussian,
        bin_seeding: true,
        max_seeds: Some(8),
        ..MeanShift::new(0.01)
    };
    let modes = peel.modes(&pts, 3, 100).unwrap();
    assert_eq!(modes.len(), 3);
    for t in &truth {
        let m = modes.iter().find(|m| d2(&m.center, t).sqrt() < 1.5e-3);
        let m = m.unwrap_or_else(|| panic!("{t:?} not found"));
        assert!(
            m.inliers.len() > 550 && m.inliers.len() < 760,
            "{}",
            m.inliers.len()
        );
    }
    // No fourth mode has 100 inliers among the outliers.
    assert_eq!(peel.modes(&pts, 10, 100).unwrap().len(), 3);
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let pts = planted(
        2000,
        &[[0.0, 0.0, 0.5], [0.05, 0.0, 0.5]],
        0.01,
        0.2,
        0.1,
        6,
    );
    let ms = MeanShift {
        bin_seeding: true,
        ..MeanShift::new(0.01)
    };
    let many = ms.fit(&pts).unwrap();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let one = pool.install(|| ms.fit(&pts).unwrap());
    assert_eq!(many, one);
}

/// Well-separated clusters (radius < 0.3 bandwidth, 4 bandwidths apart) so
/// that no point lies near a window boundary.
fn separated() -> impl Strategy<Value = Vec<[f64; 3]>> {
    prop::collection::vec((0usize..4, prop::array::uniform3(-0.17f64..0.17)), 8..60).prop_map(|v| {
        v.into_iter()
            .map(|(c, d)| [4.0 * c as f64 + d[0], 4.0 * (c % 2) as f64 + d[1], d[2]])
            .collect()
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn translation_equivariance(pts in separated(), t in prop::array::uniform3(-50.0f64..50.0)) {
        let ms = MeanShift::new(1.0);
        let a = ms.fit(&pts).unwrap();
        let moved: Vec<[f64; 3]> = pts.iter().map(|p| std::array::from_fn(|k| p[k] + t[k])).collect();
        let b = ms.fit(&moved).unwrap();
        prop_assert_eq!(&a.labels, &b.labels);
        prop_assert_eq!(&a.strengths, &b.strengths);
        for (x, y) in a.centers.iter().zip(&b.centers) {
            for k in 0..3 {
                prop_assert!((x[k] + t[k] - y[k]).abs() < 1e-9);
            }
        }
        let g = MeanShift { kernel: Kernel::Gaussian, ..MeanShift::new(1.0) };
        let (ma, mb) = (g.densest_mode(&pts).unwrap(), g.densest_mode(&moved).unwrap());
        prop_assert_eq!(&ma.inliers, &mb.inliers);
        for k in 0..3 {
            prop_assert!((ma.center[k] + t[k] - mb.center[k]).abs() < 1e-6);
        }
    }

    #[test]
    fn permutation_invariance(pts in separated(), key in any::<u64>(), bin_seeding in any::<bool>()) {
        let ms = MeanShift { bin_seeding, ..MeanShift::new(1.0) };
        let a = ms.fit(&pts).unwrap();
        let mut order: Vec<usize> = (0..pts.len()).collect();
        let mut rng = StdRng::seed_from_u64(key);
        for i in (1..order.len()).rev() {
            order.swap(i, rng.random_range(0..=i));
        }
        let shuffled: Vec<[f64; 3]> = order.iter().map(|&i| pts[i]).collect();
        let b = ms.fit(&shuffled).unwrap();
        prop_assert_eq!(a.centers.len(), b.centers.len());
        for (x, y) in a.centers.iter().zip(&b.centers) {
            for k in 0..3 {
                prop_assert!((x[k] - y[k]).abs() < 1e-12);
            }
        }
        for (new, &old) in order.iter().enumerate() {
            prop_assert_eq!(b.labels[new], a.labels[old]);
        }
    }
}
