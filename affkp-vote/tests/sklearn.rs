//! scikit-learn compatibility of `MeanShift::fit`: hand-checked semantics
//! on small cases, and fixtures produced by `sklearn.cluster.MeanShift`.
//!
//! The hand cases' expectations are derived by hand in the comments (and
//! agree with scikit-learn 1.9.1). The fixture `fixtures/sklearn_meanshift.json`
//! was written by `fixtures/sklearn_meanshift.py` (scikit-learn 1.9.1,
//! numpy 2.4.6): random blobs with uniform outliers in 2D and 3D, every
//! combination of `bin_seeding`, `cluster_all` and `max_iter` in {300, 2}.

// Coordinates indexed by axis read like the formulas they check.
#![allow(clippy::needless_range_loop)]

use affkp_vote::{MeanShift, VoteError};
use serde_json::Value;

fn fit3(
    points: &[[f64; 3]],
    bw: f64,
    bin_seeding: bool,
    cluster_all: bool,
) -> (Vec<[f64; 3]>, Vec<i64>) {
    let ms = MeanShift {
        bin_seeding,
        cluster_all,
        ..MeanShift::new(bw)
    };
    let c = ms.fit(points).unwrap();
    let labels = c
        .labels
        .iter()
        .map(|l| l.map_or(-1, |l| l as i64))
        .collect();
    (c.centers, labels)
}

#[test]
fn window_is_inclusive() {
    // Points 0, 1, 2 on x, bandwidth 1. Seed 1 sees all three points
    // (distance exactly 1 counts): centre 1.0, strength 3. Seeds 0 and 2
    // converge to 0.5 and 1.5 (strength 2), which lie within 1 of 1.0 and
    // are suppressed. An exclusive window would keep three centres.
    let pts = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]];
    let (centers, labels) = fit3(&pts, 1.0, false, true);
    assert_eq!(centers, vec![[1.0, 0.0, 0.0]]);
    assert_eq!(labels, vec![0, 0, 0]);
    // Unlabelled only beyond one bandwidth: 0 and 2 are exactly 1 away.
    let (_, labels) = fit3(&pts, 1.0, false, false);
    assert_eq!(labels, vec![0, 0, 0]);
}

#[test]
fn equal_strengths_order_by_larger_coordinates() {
    // Four pairs, each converging to its midpoint with strength 2:
    // A (0, 0.25), B (5, 0.25), C (0, 5.25), D (5, -4.75). Lexicographically
    // descending: B, D, C, A.
    let pts = [
        [0.0, 0.0, 0.0],
        [0.0, 0.5, 0.0],
        [5.0, 0.0, 0.0],
        [5.0, 0.5, 0.0],
        [0.0, 5.0, 0.0],
        [0.0, 5.5, 0.0],
        [5.0, -5.0, 0.0],
        [5.0, -4.5, 0.0],
    ];
    let (centers, labels) = fit3(&pts, 1.0, false, true);
    assert_eq!(
        centers,
        vec![
            [5.0, 0.25, 0.0],
            [5.0, -4.75, 0.0],
            [0.0, 5.25, 0.0],
            [0.0, 0.25, 0.0]
        ]
    );
    assert_eq!(labels, vec![3, 3, 0, 0, 2, 2, 1, 1]);
}

#[test]
fn bins_round_half_to_even() {
    // x = 0.5, 1.5, 2.5 with bandwidth 1: half-to-even keys 0, 2, 2 give two
    // seeds. Seed 0 -> {0.5} -> 0.5 -> {0.5, 1.5} -> 1.0 (strength 2);
    // seed 2 -> {1.5, 2.5} -> 2.0 (strength 2). Equal strengths: 2.0 first,
    // and it suppresses 1.0 (distance exactly 1).
    let pts = [[0.5, 0.0, 0.0], [1.5, 0.0, 0.0], [2.5, 0.0, 0.0]];
    let (centers, labels) = fit3(&pts, 1.0, true, true);
    assert_eq!(centers, vec![[2.0, 0.0, 0.0]]);
    assert_eq!(labels, vec![0, 0, 0]);
    // 0.5 is 1.5 from the centre: unlabelled without cluster_all.
    let (_, labels) = fit3(&pts, 1.0, true, false);
    assert_eq!(labels, vec![-1, 0, 0]);
    // Rounding half away from zero would give keys 1, 2, 3, one bin per point,
    // hence point seeds and the centre 1.5 (strength 3), as without binning:
    let (centers, _) = fit3(&pts, 1.0, false, true);
    assert_eq!(centers, vec![[1.5, 0.0, 0.0]]);
}

#[test]
fn given_seeds_like_sklearn_seeds_argument() {
    // Seed 0 sees only 1.0 (distance exactly 1), moves there, then sees
    // {1, 1.5, 2}: centre 1.5, strength 3. Seed 8 -> {8, 8.5} -> 8.25. Seed
    // 30 sees nothing and is dropped. 20.0 is nearest to 8.25 but 11.75 away.
    let pts = [[1.0], [2.0], [1.5], [8.0], [8.5], [20.0]];
    let seeds = [[0.0], [8.0], [30.0]];
    let c = MeanShift::new(1.0).fit_with_seeds(&pts, &seeds).unwrap();
    assert_eq!(c.centers, vec![[1.5], [8.25]]);
    assert_eq!(c.strengths, vec![3, 2]);
    let l: Vec<Option<usize>> = [0, 0, 0, 1, 1, 1].into_iter().map(Some).collect();
    assert_eq!(c.labels, l);
    let ms = MeanShift {
        cluster_all: false,
        ..MeanShift::new(1.0)
    };
    let c = ms.fit_with_seeds(&pts, &seeds).unwrap();
    assert_eq!(c.labels[5], None);
    assert_eq!(c.sizes(), vec![3, 2]);
}

#[test]
fn no_point_near_any_seed_is_an_error() {
    let ms = MeanShift::new(0.1);
    let err = ms.fit_with_seeds(&[[0.0, 0.0]], &[[5.0, 5.0]]).unwrap_err();
    assert_eq!(err, VoteError::NoPointNearSeeds { bandwidth: 0.1 });
}

#[test]
fn bad_inputs_are_typed_errors() {
    let ms = MeanShift::new(0.1);
    assert_eq!(
        ms.fit::<3>(&[]).unwrap_err(),
        VoteError::EmptyInput { what: "points" }
    );
    let err = ms
        .fit(&[[0.0, 0.0, 0.0], [f64::NAN, 0.0, 0.0]])
        .unwrap_err();
    assert!(matches!(
        err,
        VoteError::NonFinite {
            what: "points",
            index: 1,
            ..
        }
    ));
    assert!(matches!(
        MeanShift::new(-1.0).fit(&[[0.0]]),
        Err(VoteError::InvalidBandwidth(_))
    ));
}

fn rows<const D: usize>(v: &Value) -> Vec<[f64; D]> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|r| std::array::from_fn(|a| r[a].as_f64().unwrap()))
        .collect()
}

fn check_case<const D: usize>(case: &Value, input: &Value) {
    let points = rows::<D>(&input["points"]);
    let ms = MeanShift {
        bin_seeding: case["bin_seeding"].as_bool().unwrap(),
        cluster_all: case["cluster_all"].as_bool().unwrap(),
        max_iter: case["max_iter"].as_u64().unwrap() as usize,
        ..MeanShift::new(input["bandwidth"].as_f64().unwrap())
    };
    let what = format!("{} {:?}", case["input"], ms);
    let got = ms.fit(&points).unwrap();
    let want = rows::<D>(&case["centers"]);
    assert_eq!(got.centers.len(), want.len(), "{what}");
    for (g, w) in got.centers.iter().zip(&want) {
        for a in 0..D {
            assert!((g[a] - w[a]).abs() <= 1e-12, "{what}: {g:?} vs {w:?}");
        }
    }
    let labels: Vec<i64> = got
        .labels
        .iter()
        .map(|l| l.map_or(-1, |l| l as i64))
        .collect();
    let want_labels: Vec<i64> = case["labels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| l.as_i64().unwrap())
        .collect();
    assert_eq!(labels, want_labels, "{what}");
    assert_eq!(
        got.iterations as u64,
        case["n_iter"].as_u64().unwrap(),
        "{what}"
    );
}

#[test]
fn matches_scikit_learn_fixtures() {
    let fixture: Value =
        serde_json::from_str(include_str!("fixtures/sklearn_meanshift.json")).unwrap();
    let cases = fixture["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 24);
    for case in cases {
        let input = &fixture["inputs"][case["input"].as_str().unwrap()];
        match input["points"][0].as_array().unwrap().len() {
            2 => check_case::<2>(case, input),
            3 => check_case::<3>(case, input),
            d => panic!("unexpected dimension {d}"),
        }
    }
}
