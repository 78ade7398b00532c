//! `vote`: synthetic scenes with known keypoints, two instances of one
//! label, outlier offsets, f32 inputs, and every kind of bad input.

// Coordinates indexed by axis read like the formulas they check.
#![allow(clippy::needless_range_loop)]

use affkp_core::{Affordance, Region};
use affkp_vote::{PointClasses, VoteConfig, VoteError, vote, vote_with_report};
use ndarray::{Array2, Array3};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

fn normal(rng: &mut StdRng) -> f64 {
    let u: f64 = rng.random::<f64>().max(f64::MIN_POSITIVE);
    let v: f64 = rng.random();
    (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
}

/// A planted region: label, four keypoints, number of points.
struct Planted {
    label: u8,
    keypoints: [[f64; 3]; 4],
    points: usize,
}

struct Scene {
    points: Array2<f64>,
    labels: Vec<u8>,
    offsets: Array3<f64>,
    /// Which planted region each point belongs to (`None` for background).
    owner: Vec<Option<usize>>,
}

/// Points on a 4 cm patch around each region's keypoint centre, offsets
/// `kp - x` with `noise` (metres) and a share `wild` of uniformly random
/// offsets (within 10 cm); `background` extra points labelled 0.
fn scene(regions: &[Planted], background: usize, noise: f64, wild: f64, seed: u64) -> Scene {
    let mut rng = StdRng::seed_from_u64(seed);
    let n = regions.iter().map(|r| r.points).sum::<usize>() + background;
    let mut points = Array2::zeros((n, 3));
    let mut offsets = Array3::zeros((n, 4, 3));
    let mut labels = vec![0u8; n];
    let mut owner = vec![None; n];
    let mut i = 0;
    for (r, region) in regions.iter().enumerate() {
        let c: [f64; 3] =
            std::array::from_fn(|a| region.keypoints.iter().map(|k| k[a]).sum::<f64>() / 4.0);
        for _ in 0..region.points {
            let x: [f64; 3] = std::array::from_fn(|a| c[a] + rng.random_range(-0.02..0.02));
            let is_wild = rng.random::<f64>() < wild;
            for a in 0..3 {
                points[[i, a]] = x[a];
                for j in 0..4 {
                    offsets[[i, j, a]] = if is_wild {
                        rng.random_range(-0.1..0.1)
                    } else {
                        region.keypoints[j][a] - x[a] + noise * normal(&mut rng)
                    };
                }
            }
            labels[i] = region.label;
            owner[i] = Some(r);
            i += 1;
        }
    }
    for _ in 0..background {
        for a in 0..3 {
            points[[i, a]] = rng.random_range(-0.3..0.3) + if a == 2 { 1.0 } else { 0.0 };
            for j in 0..4 {
                offsets[[i, j, a]] = rng.random_range(-0.1..0.1);
            }
        }
        i += 1;
    }
    Scene {
        points,
        labels,
        offsets,
        owner,
    }
}

fn handle(at: [f64; 3]) -> [[f64; 3]; 4] {
    let [x, y, z] = at;
    [
        [x - 0.04, y, z],
        [x + 0.04, y, z],
        [x, y - 0.01, z],
        [x, y + 0.01, z],
    ]
}

fn dist(a: &nalgebra::Point3<f64>, b: &[f64; 3]) -> f64 {
    ((a.x - b[0]).powi(2) + (a.y - b[1]).powi(2) + (a.z - b[2]).powi(2)).sqrt()
}

fn run(s: &Scene, config: &VoteConfig) -> Vec<Region> {
    vote(
        s.points.view(),
        PointClasses::Labels(&s.labels),
        s.offsets.view(),
        config,
    )
    .unwrap()
}

#[test]
fn two_instances_of_one_label_are_separated() {
    let planted = [
        Planted {
            label: 1,
            keypoints: handle([0.0, 0.0, 0.7]),
            points: 600,
        },
        Planted {
            label: 1,
            keypoints: handle([0.2, 0.05, 0.75]),
            points: 400,
        },
        Planted {
            label: 4,
            keypoints: [
                [0.0, 0.2, 0.8],
                [0.06, 0.2, 0.8],
                [0.03, 0.17, 0.8],
                [0.03, 0.23, 0.8],
            ],
            points: 500,
        },
    ];
    let s = scene(&planted, 800, 0.003, 0.3, 1);
    let regions = run(&s, &VoteConfig::default());
    assert_eq!(regions.len(), 3);
    // Label order, then the stronger instance first.
    assert_eq!(regions[0].affordance, Affordance::Grasp);
    assert_eq!(regions[1].affordance, Affordance::Grasp);
    assert_eq!(regions[2].affordance, Affordance::Contain);
    for (region, p) in regions.iter().zip(&planted) {
        for j in 0..4 {
            let e = dist(&region.keypoints.0[j], &p.keypoints[j]);
            assert!(e < 2e-3, "{} kp{}: error {e}", region.affordance, j + 1);
        }
        // Members: a region holds points of one planted instance only; the
        // wild 30 % vote for random centres and mostly fall out.
        let r = planted.iter().position(|q| std::ptr::eq(q, p)).unwrap();
        assert!(region.members.iter().all(|&i| s.owner[i] == Some(r)));
        assert_eq!(region.points, region.members.len());
        assert!(
            region.points as f64 > 0.65 * p.points as f64,
            "{} of {}",
            region.points,
            p.points
        );
        // Wild points whose mean vote lands near the centre join, but their
        // single votes rarely hit a keypoint: the score is about 0.8.
        assert!(
            region.score > 0.7 && region.score <= 1.0,
            "{}",
            region.score
        );
    }
}

#[test]
fn probabilities_and_labels_agree_and_min_probability_filters() {
    let planted = [Planted {
        label: 2,
        keypoints: handle([0.0, 0.0, 0.6]),
        points: 300,
    }];
    let s = scene(&planted, 100, 0.002, 0.0, 2);
    let n = s.labels.len();
    let mut probs = Array2::from_elem((n, 7), 0.05);
    for (i, &l) in s.labels.iter().enumerate() {
        probs[[i, l as usize]] = 0.7;
    }
    let config = VoteConfig::default();
    let from_probs = vote(
        s.points.view(),
        PointClasses::Probabilities(probs.view()),
        s.offsets.view(),
        &config,
    )
    .unwrap();
    assert_eq!(from_probs, run(&s, &config));
    assert_eq!(from_probs[0].affordance, Affordance::Cut);
    assert_eq!(from_probs[0].points, 300);
    // Every winning probability is 0.7: a threshold above it keeps nothing.
    let strict = VoteConfig {
        min_probability: 0.8,
        ..config
    };
    let none = vote(
        s.points.view(),
        PointClasses::Probabilities(probs.view()),
        s.offsets.view(),
        &strict,
    )
    .unwrap();
    assert!(none.is_empty());
}

#[test]
fn small_instances_are_dropped_and_background_gives_nothing() {
    let planted = [
        Planted {
            label: 3,
            keypoints: handle([0.0, 0.0, 0.6]),
            points: 200,
        },
        Planted {
            label: 3,
            keypoints: handle([0.3, 0.0, 0.6]),
            points: 15,
        },
    ];
    let s = scene(&planted, 50, 0.002, 0.0, 3);
    let report = vote_with_report(
        s.points.view(),
        PointClasses::Labels(&s.labels),
        s.offsets.view(),
        &VoteConfig::default(),
    )
    .unwrap();
    assert_eq!(report.regions.len(), 1);
    assert_eq!(report.regions[0].points, 200);
    assert_eq!(report.unassigned_points, 15);
    assert_eq!(report.skipped_points, 0);
    let keep_small = VoteConfig {
        min_points: 10,
        keep_members: false,
        ..VoteConfig::default()
    };
    let regions = run(&s, &keep_small);
    assert_eq!(regions.len(), 2);
    assert!(regions[1].members.is_empty() && regions[1].points == 15);

    let background = vec![0u8; s.labels.len()];
    let r = vote(
        s.points.view(),
        PointClasses::Labels(&background),
        s.offsets.view(),
        &VoteConfig::default(),
    )
    .unwrap();
    assert!(r.is_empty());
}

#[test]
fn a_sparse_label_gives_no_region_and_no_error() {
    // 30 pound points voting for centres 20 cm apart: no bin of the instance
    // grid holds min_points / 8 of them, so nothing seeds.
    let n = 30;
    let points = Array2::from_shape_fn((n, 3), |(i, a)| if a == 0 { 0.2 * i as f64 } else { 1.0 });
    let offsets = Array3::zeros((n, 4, 3));
    let labels = vec![5u8; n];
    let report = vote_with_report(
        points.view(),
        PointClasses::Labels(&labels),
        offsets.view(),
        &VoteConfig::default(),
    )
    .unwrap();
    assert!(report.regions.is_empty());
    assert_eq!(report.unassigned_points, 30);
}

#[test]
fn nan_points_are_skipped_and_counted() {
    let planted = [Planted {
        label: 6,
        keypoints: handle([0.0, 0.0, 0.6]),
        points: 100,
    }];
    let mut s = scene(&planted, 0, 0.002, 0.0, 4);
    s.points[[3, 2]] = f64::NAN;
    s.points[[7, 0]] = f64::INFINITY;
    let report = vote_with_report(
        s.points.view(),
        PointClasses::Labels(&s.labels),
        s.offsets.view(),
        &VoteConfig::default(),
    )
    .unwrap();
    assert_eq!(report.skipped_points, 2);
    assert_eq!(report.regions.len(), 1);
    assert_eq!(report.regions[0].points, 98);
    assert!(report.regions[0].keypoints.is_finite());
    assert!(!report.regions[0].members.contains(&3));
}

#[test]
fn bad_input_is_a_typed_error() {
    let planted = [Planted {
        label: 1,
        keypoints: handle([0.0, 0.0, 0.6]),
        points: 30,
    }];
    let s = scene(&planted, 0, 0.002, 0.0, 5);
    let config = VoteConfig::default();
    let labels = PointClasses::Labels(&s.labels);

    let empty = Array2::<f64>::zeros((0, 3));
    let empty_offsets = Array3::<f64>::zeros((0, 4, 3));
    let err = vote(
        empty.view(),
        PointClasses::Labels(&[]),
        empty_offsets.view(),
        &config,
    )
    .unwrap_err();
    assert_eq!(err, VoteError::EmptyInput { what: "points" });

    let short = Array3::<f64>::zeros((29, 4, 3));
    let err = vote(s.points.view(), labels, short.view(), &config).unwrap_err();
    assert!(
        matches!(
            err,
            VoteError::ShapeMismatch {
                what: "offsets",
                ..
            }
        ),
        "{err}"
    );

    let err = vote(
        s.points.view(),
        PointClasses::Labels(&s.labels[..10]),
        s.offsets.view(),
        &config,
    )
    .unwrap_err();
    assert!(
        matches!(err, VoteError::ShapeMismatch { what: "labels", .. }),
        "{err}"
    );

    let probs = Array2::<f64>::zeros((30, 6));
    let err = vote(
        s.points.view(),
        PointClasses::Probabilities(probs.view()),
        s.offsets.view(),
        &config,
    )
    .unwrap_err();
    assert!(
        matches!(
            err,
            VoteError::ShapeMismatch {
                what: "probabilities",
                ..
            }
        ),
        "{err}"
    );

    let mut nan_probs = Array2::<f64>::zeros((30, 7));
    nan_probs[[4, 2]] = f64::NAN;
    let err = vote(
        s.points.view(),
        PointClasses::Probabilities(nan_probs.view()),
        s.offsets.view(),
        &config,
    )
    .unwrap_err();
    assert!(
        matches!(
            err,
            VoteError::NonFinite {
                what: "probabilities",
                index: 4,
                ..
            }
        ),
        "{err}"
    );

    let mut nan_offsets = s.offsets.clone();
    nan_offsets[[12, 3, 1]] = f64::NAN;
    let err = vote(s.points.view(), labels, nan_offsets.view(), &config).unwrap_err();
    assert!(
        matches!(
            err,
            VoteError::NonFinite {
                what: "offsets",
                index: 12,
                ..
            }
        ),
        "{err}"
    );

    let mut bad_labels = s.labels.clone();
    bad_labels[9] = 7;
    let err = vote(
        s.points.view(),
        PointClasses::Labels(&bad_labels),
        s.offsets.view(),
        &config,
    )
    .unwrap_err();
    assert_eq!(err, VoteError::InvalidLabel { index: 9, label: 7 });

    let bad_config = VoteConfig {
        keypoint_bandwidth_m: -0.01,
        ..VoteConfig::default()
    };
    assert!(matches!(
        vote(s.points.view(), labels, s.offsets.view(), &bad_config),
        Err(VoteError::InvalidBandwidth(_))
    ));
    let two_d = Array2::<f64>::zeros((30, 2));
    let err = vote(two_d.view(), labels, s.offsets.view(), &config).unwrap_err();
    assert!(
        matches!(err, VoteError::ShapeMismatch { what: "points", .. }),
        "{err}"
    );
}

/// Soft one-hot probabilities: 0.7 on the label, 0.05 elsewhere.
fn one_hot(labels: &[u8]) -> Array2<f64> {
    let mut probs = Array2::from_elem((labels.len(), 7), 0.05);
    for (i, &l) in labels.iter().enumerate() {
        probs[[i, l as usize]] = 0.7;
    }
    probs
}

#[test]
fn f32_inputs_give_the_regions_of_the_same_values_in_f64() {
    let planted = [
        Planted {
            label: 1,
            keypoints: handle([0.0, 0.0, 0.7]),
            points: 600,
        },
        Planted {
            label: 1,
            keypoints: handle([0.2, 0.05, 0.75]),
            points: 400,
        },
        Planted {
            label: 6,
            keypoints: handle([0.0, 0.2, 0.8]),
            points: 500,
        },
    ];
    let mut s = scene(&planted, 800, 0.003, 0.3, 6);
    s.points[[5, 1]] = f64::NAN;
    let points32 = s.points.mapv(|v| v as f32);
    let offsets32 = s.offsets.mapv(|v| v as f32);
    let probs32 = one_hot(&s.labels).mapv(|v| v as f32);
    // The same values, widened.
    let points64 = points32.mapv(f64::from);
    let offsets64 = offsets32.mapv(f64::from);
    let probs64 = probs32.mapv(f64::from);
    let config = VoteConfig::default();

    let from_f32 = vote_with_report(
        points32.view(),
        PointClasses::Labels(&s.labels),
        offsets32.view(),
        &config,
    )
    .unwrap();
    let from_f64 = vote_with_report(
        points64.view(),
        PointClasses::Labels(&s.labels),
        offsets64.view(),
        &config,
    )
    .unwrap();
    assert_eq!(from_f32, from_f64);
    assert_eq!(from_f32.skipped_points, 1);
    assert_eq!(from_f32.regions.len(), 3);
    for (region, p) in from_f32.regions.iter().zip(&planted) {
        for j in 0..4 {
            let e = dist(&region.keypoints.0[j], &p.keypoints[j]);
            assert!(e < 2e-3, "{} kp{}: error {e}", region.affordance, j + 1);
        }
    }

    let probs_f32 = vote(
        points32.view(),
        PointClasses::Probabilities(probs32.view()),
        offsets32.view(),
        &config,
    )
    .unwrap();
    let probs_f64 = vote(
        points64.view(),
        PointClasses::Probabilities(probs64.view()),
        offsets64.view(),
        &config,
    )
    .unwrap();
    assert_eq!(probs_f32, probs_f64);
    assert_eq!(probs_f32, from_f32.regions);

    // Views are read in place whatever their layout: points and
    // probabilities stored channel-first, read through transposed views.
    let points_cn = points32.t().as_standard_layout().into_owned();
    let probs_cn = probs32.t().as_standard_layout().into_owned();
    assert!(!points_cn.t().is_standard_layout() && !probs_cn.t().is_standard_layout());
    let strided = vote(
        points_cn.t(),
        PointClasses::Probabilities(probs_cn.t()),
        offsets32.view(),
        &config,
    )
    .unwrap();
    assert_eq!(strided, probs_f32);
}

#[test]
fn f32_bad_input_is_the_same_typed_error() {
    let planted = [Planted {
        label: 1,
        keypoints: handle([0.0, 0.0, 0.6]),
        points: 30,
    }];
    let s = scene(&planted, 0, 0.002, 0.0, 7);
    let points = s.points.mapv(|v| v as f32);
    let config = VoteConfig::default();

    let mut offsets = s.offsets.mapv(|v| v as f32);
    offsets[[12, 3, 1]] = f32::INFINITY;
    let err = vote(
        points.view(),
        PointClasses::Labels(&s.labels),
        offsets.view(),
        &config,
    )
    .unwrap_err();
    assert_eq!(
        err,
        VoteError::NonFinite {
            what: "offsets",
            index: 12,
            value: f64::INFINITY,
        }
    );

    let offsets = s.offsets.mapv(|v| v as f32);
    let mut probs = Array2::<f32>::zeros((30, 7));
    probs[[4, 2]] = f32::NEG_INFINITY;
    let err = vote(
        points.view(),
        PointClasses::Probabilities(probs.view()),
        offsets.view(),
        &config,
    )
    .unwrap_err();
    assert_eq!(
        err,
        VoteError::NonFinite {
            what: "probabilities",
            index: 4,
            value: f64::NEG_INFINITY,
        }
    );
}

#[test]
fn config_round_trips_through_json() {
    let c = VoteConfig {
        keypoint_kernel: affkp_vote::Kernel::Flat,
        min_points: 7,
        ..VoteConfig::default()
    };
    let json = serde_json::to_string(&c).unwrap();
    assert!(json.contains("\"keypoint_kernel\":\"flat\""), "{json}");
    assert_eq!(serde_json::from_str::<VoteConfig>(&json).unwrap(), c);
    assert!(serde_json::from_str::<VoteConfig>(r#"{"bandwidth": 1}"#).is_err());
}
