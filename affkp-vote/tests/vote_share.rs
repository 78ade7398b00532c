//! `VoteConfig::keypoint_vote_share`: only the points with the shortest
//! predicted offsets vote for a keypoint.

use affkp_vote::{PointClasses, VoteConfig, VoteError, vote};
use ndarray::{Array2, Array3};
use proptest::prelude::*;

/// The keypoints of the planted grasp region (metres, camera frame).
const KP: [[f64; 3]; 4] = [
    [0.0, 0.0, 0.5],
    [0.1, 0.0, 0.5],
    [0.05, 0.01, 0.5],
    [0.05, -0.01, 0.5],
];

/// Where the far points vote for keypoint 0: 12 cm short of it, as an
/// offset regressor that levels off votes a distant keypoint.
const SHORT: [f64; 3] = [0.12, 0.0, 0.5];

/// 10 points within 1 cm of keypoint 0 that vote every keypoint exactly,
/// and 30 points 30-59 cm from it that vote keypoints 1-3 exactly but
/// keypoint 0 at [`SHORT`].
fn biased_region() -> (Array2<f64>, Array3<f64>, Vec<u8>) {
    let n = 40;
    let points = Array2::from_shape_fn((n, 3), |(i, a)| match a {
        0 if i < 10 => i as f64 * 0.001,
        0 => 0.3 + (i - 10) as f64 * 0.01,
        1 => 0.0,
        _ => 0.5,
    });
    let offsets = Array3::from_shape_fn((n, 4, 3), |(i, j, a)| {
        let target = if j == 0 && i >= 10 { SHORT } else { KP[j] };
        target[a] - points[[i, a]]
    });
    (points, offsets, vec![1u8; n])
}

fn keypoint0(config: &VoteConfig) -> [f64; 3] {
    let (points, offsets, labels) = biased_region();
    let regions = vote(
        points.view(),
        PointClasses::Labels(&labels),
        offsets.view(),
        config,
    )
    .unwrap();
    assert_eq!(regions.len(), 1, "one instance of 40 points");
    assert_eq!(regions[0].points, 40);
    let k = regions[0].keypoints.0[0];
    [k.x, k.y, k.z]
}

fn near(a: [f64; 3], b: [f64; 3]) -> bool {
    (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>().sqrt() < 1e-6
}

#[test]
fn every_point_votes_by_default_and_the_many_far_votes_win() {
    assert_eq!(VoteConfig::default().keypoint_vote_share, 1.0);
    let k = keypoint0(&VoteConfig {
        min_points: 5,
        ..VoteConfig::default()
    });
    assert!(near(k, SHORT), "{k:?}");
}

#[test]
fn a_quarter_share_lets_the_ten_near_points_decide() {
    let k = keypoint0(&VoteConfig {
        min_points: 5,
        keypoint_vote_share: 0.25,
        ..VoteConfig::default()
    });
    assert!(near(k, KP[0]), "{k:?}");
}

#[test]
fn min_points_votes_at_least() {
    // A share of 1 % is one point, but min_points (40 here, all of them)
    // vote: the far votes win again.
    let k = keypoint0(&VoteConfig {
        min_points: 40,
        keypoint_vote_share: 0.01,
        ..VoteConfig::default()
    });
    assert!(near(k, SHORT), "{k:?}");
}

#[test]
fn a_share_outside_zero_one_is_a_config_error() {
    let (points, offsets, labels) = biased_region();
    for bad in [0.0, -0.5, 1.5, f64::NAN, f64::INFINITY] {
        let config = VoteConfig {
            keypoint_vote_share: bad,
            ..VoteConfig::default()
        };
        let err = vote(
            points.view(),
            PointClasses::Labels(&labels),
            offsets.view(),
            &config,
        )
        .unwrap_err();
        assert!(
            matches!(
                err,
                VoteError::InvalidConfig {
                    field: "keypoint_vote_share",
                    ..
                }
            ),
            "{bad}: {err}"
        );
    }
}

#[test]
fn the_share_reads_from_json() {
    let c: VoteConfig = serde_json::from_str(r#"{"keypoint_vote_share": 0.5}"#).unwrap();
    assert_eq!(c.keypoint_vote_share, 0.5);
    assert_eq!(c.min_points, VoteConfig::default().min_points);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Exact votes stay exact under any share: whichever points vote, they
    /// vote the true keypoints, and region sizes and scores do not change.
    #[test]
    fn exact_offsets_give_the_true_keypoints_under_any_share(
        share in 0.01f64..=1.0,
        xs in proptest::collection::vec((-0.05f64..0.05, -0.05f64..0.05), 20..80),
    ) {
        let n = xs.len();
        let points = Array2::from_shape_fn((n, 3), |(i, a)| match a {
            0 => 0.05 + xs[i].0,
            1 => xs[i].1,
            _ => 0.5,
        });
        let offsets = Array3::from_shape_fn((n, 4, 3), |(i, j, a)| KP[j][a] - points[[i, a]]);
        let labels = vec![6u8; n];
        let config = VoteConfig { keypoint_vote_share: share, ..VoteConfig::default() };
        let regions = vote(points.view(), PointClasses::Labels(&labels), offsets.view(), &config).unwrap();
        prop_assert_eq!(regions.len(), 1);
        prop_assert_eq!(regions[0].points, n);
        prop_assert!((regions[0].score - 1.0).abs() < 1e-12);
        for (k, truth) in regions[0].keypoints.0.iter().zip(KP) {
            prop_assert!(near([k.x, k.y, k.z], truth), "{k:?} vs {truth:?}");
        }
    }
}
