//! The offset-length calibration: binning by the true length, means, merge,
//! refusals, and its place in the report.

use affkp_metrics::{MetricsError, OffsetCalibration, Report};
use proptest::prelude::*;

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

#[test]
fn pairs_fall_into_the_bin_of_their_true_length() {
    let mut c = OffsetCalibration::new(0.05, 3).unwrap();
    // 3-4-5: a true length of exactly 0.05 opens the second bin.
    c.add([0.03, 0.04, 0.0], [0.0, 0.0, 0.0]).unwrap();
    c.add([0.0, 0.0, 0.049], [0.0, 0.0, 0.049]).unwrap();
    // Far beyond the last edge: the open-ended last bin.
    c.add([1.0, 0.0, 0.0], [0.0, 0.5, 0.0]).unwrap();
    c.add([0.12, 0.0, 0.0], [0.0, 0.0, 0.0]).unwrap();
    let b = c.bins();
    // 0.15 / 0.05 rounds to 2.999...: the edge 3 * 0.05 decides.
    let mut edge = OffsetCalibration::new(0.05, 5).unwrap();
    edge.add([0.15, 0.0, 0.0], [0.0; 3]).unwrap();
    let e = edge.bins();
    let k = usize::from(0.15 >= 3.0 * 0.05) + 2;
    assert_eq!(e[k].count, 1, "{e:?}");
    assert_eq!(c.count(), 4);
    assert_eq!(b.iter().map(|b| b.count).collect::<Vec<_>>(), [1, 1, 2]);
    assert_eq!((b[0].from_m, b[0].to_m), (0.0, Some(0.05)));
    assert_eq!((b[2].from_m, b[2].to_m), (0.1, None));
    assert!((b[0].true_mean_m.unwrap() - 0.049).abs() < 1e-12);
    assert!(b[0].error_mean_m.unwrap().abs() < 1e-12);
    assert!((b[1].true_mean_m.unwrap() - 0.05).abs() < 1e-12);
    assert_eq!(b[1].predicted_mean_m, Some(0.0));
    assert!((b[1].error_mean_m.unwrap() - 0.05).abs() < 1e-12);
    // (1 + 0.12) / 2 true, (0.5 + 0) / 2 predicted, errors sqrt(1.25) and 0.12.
    assert!((b[2].true_mean_m.unwrap() - 0.56).abs() < 1e-12);
    assert!((b[2].predicted_mean_m.unwrap() - 0.25).abs() < 1e-12);
    let e = (1.25f64.sqrt() + 0.12) / 2.0;
    assert!((b[2].error_mean_m.unwrap() - e).abs() < 1e-12);
}

#[test]
fn empty_bins_have_no_means_and_the_default_is_eight_of_four_cm() {
    let c = OffsetCalibration::default();
    let b = c.bins();
    assert_eq!(b.len(), 8);
    assert_eq!(b[7].from_m, 0.28);
    assert!(b[6].to_m.is_some_and(|t| (t - 0.28).abs() < 1e-12));
    assert!(b.iter().all(|b| b.count == 0 && b.true_mean_m.is_none()));
    assert!(
        b.iter()
            .all(|b| b.predicted_mean_m.is_none() && b.error_mean_m.is_none())
    );
}

#[test]
fn bad_bins_and_non_finite_pairs_are_refused() {
    for (w, n) in [
        (0.0, 4),
        (-0.1, 4),
        (f64::NAN, 4),
        (f64::INFINITY, 4),
        (0.1, 0),
    ] {
        assert!(
            matches!(
                OffsetCalibration::new(w, n),
                Err(MetricsError::InvalidParameter { .. })
            ),
            "{w} {n}"
        );
    }
    assert!(OffsetCalibration::new(0.1, affkp_metrics::MAX_OFFSET_BINS + 1).is_err());
    let mut c = OffsetCalibration::new(0.1, 2).unwrap();
    assert!(c.add([f64::NAN, 0.0, 0.0], [0.0; 3]).is_err());
    assert!(c.add([0.0; 3], [0.0, f64::INFINITY, 0.0]).is_err());
    assert_eq!(c.count(), 0, "a refused pair is not added");
    let other = OffsetCalibration::new(0.2, 2).unwrap();
    assert!(c.merge(&other).is_err());
}

#[test]
fn the_report_carries_the_bins_only_when_measured() {
    let empty = Report::new().with_offset_calibration(&OffsetCalibration::default());
    assert!(empty.offset_lengths.is_none());
    assert!(empty.to_json().get("offset_lengths").is_none());
    assert!(!empty.to_markdown().contains("true length"));
    let mut c = OffsetCalibration::default();
    c.add([0.0, 0.1, 0.0], [0.0, 0.06, 0.0]).unwrap();
    let r = Report::new().with_offset_calibration(&c);
    let json = r.to_json();
    let bins = json["offset_lengths"].as_array().unwrap();
    assert_eq!(bins.len(), 8);
    assert_eq!(bins[2]["count"], 1);
    assert!(bins[7]["to_m"].is_null());
    let back: Report = serde_json::from_value(json).unwrap();
    assert_eq!(back, r);
    let md = r.to_markdown();
    assert!(md.contains("| 8-12 | 1 | 10.0 | 6.0 | 4.0 |"), "{md}");
    assert!(md.contains("| >= 28 | 0 | - | - | - |"), "{md}");
}

fn pair() -> impl Strategy<Value = ([f64; 3], [f64; 3])> {
    (
        prop::array::uniform3(-0.4f64..0.4),
        prop::array::uniform3(-0.4f64..0.4),
    )
}

proptest! {
    /// Every pair lands in exactly one bin; each bin's true mean lies in
    /// it; merging two halves equals adding all; and per bin the mean
    /// error is at least the gap of the mean lengths (triangle inequality,
    /// pair by pair).
    #[test]
    fn bins_partition_the_pairs(pairs in prop::collection::vec(pair(), 0..60), split in 0usize..60) {
        let mut all = OffsetCalibration::new(0.05, 6).unwrap();
        let (mut a, mut b) = (all.clone(), all.clone());
        for (k, &(t, p)) in pairs.iter().enumerate() {
            all.add(t, p).unwrap();
            if k < split { a.add(t, p).unwrap() } else { b.add(t, p).unwrap() }
        }
        a.merge(&b).unwrap();
        let (x, y) = (a.bins(), all.bins());
        prop_assert_eq!(x.len(), y.len());
        for (p, q) in x.iter().zip(&y) {
            prop_assert_eq!(p.count, q.count);
            for (u, v) in [(p.true_mean_m, q.true_mean_m), (p.error_mean_m, q.error_mean_m)] {
                prop_assert!(u.zip(v).is_none_or(|(u, v)| (u - v).abs() < 1e-12));
            }
        }
        prop_assert_eq!(all.count(), pairs.len() as u64);
        for (k, bin) in y.iter().enumerate() {
            let inside = pairs.iter().filter(|(t, _)| {
                let l = norm(*t);
                l >= bin.from_m && bin.to_m.is_none_or(|to| l < to)
            }).count();
            prop_assert_eq!(bin.count, inside as u64, "bin {}", k);
            if let (Some(t), Some(p), Some(e)) = (bin.true_mean_m, bin.predicted_mean_m, bin.error_mean_m) {
                prop_assert!(t >= bin.from_m - 1e-12 && bin.to_m.is_none_or(|to| t < to));
                prop_assert!(e + 1e-12 >= (t - p).abs());
            }
        }
    }
}

#[test]
fn pair_direction_counts_each_class_apart_and_refuses_bad_pairs() {
    use affkp_core::Affordance;
    use affkp_metrics::PairDirection;
    let mut d = PairDirection::new();
    // Cut: edge 2 cm along -x of the spine. Right (dot 0.0003 > 0), wrong,
    // perpendicular (dot 0: not right).
    d.add(Affordance::Cut, [-0.02, 0.0, 0.0], [-0.015, 0.01, 0.0])
        .unwrap();
    d.add(Affordance::Cut, [-0.02, 0.0, 0.0], [0.005, 0.0, 0.0])
        .unwrap();
    d.add(Affordance::Cut, [-0.02, 0.0, 0.0], [0.0, 0.03, 0.0])
        .unwrap();
    // Grasp: 10 cm along z, right.
    d.add(Affordance::Grasp, [0.0, 0.0, 0.1], [0.0, 0.0, 0.04])
        .unwrap();
    // A true pair of zero length has no side: not added.
    d.add(Affordance::Pound, [0.0; 3], [0.01, 0.0, 0.0])
        .unwrap();
    assert_eq!(d.count(), 4);
    let cut = d.class(Affordance::Cut).unwrap();
    assert_eq!((cut.points, cut.right), (3, 1));
    // Projections on -x: 1.5, -0.5, 0 cm; true lengths 2 cm each.
    assert!((cut.projected_mean_m() - 0.01 / 3.0).abs() < 1e-12);
    assert!((cut.true_mean_m() - 0.02).abs() < 1e-12);
    let g = d.class(Affordance::Grasp).unwrap();
    assert_eq!(g.right_percent(), 100.0);
    assert!(d.class(Affordance::Pound).is_none());
    assert!(d.class(Affordance::Background).is_none());
    let p = d.right_percent();
    assert_eq!(p[0], Some(100.0));
    assert!((p[1].unwrap() - 100.0 / 3.0).abs() < 1e-9);
    assert!(p[2..].iter().all(Option::is_none));
    // Refused: the background, non-finite numbers; nothing is added.
    assert!(matches!(
        d.add(Affordance::Background, [1.0, 0.0, 0.0], [1.0, 0.0, 0.0]),
        Err(MetricsError::InvalidParameter { .. })
    ));
    assert!(
        d.add(Affordance::Cut, [f64::NAN, 0.0, 0.0], [1.0, 0.0, 0.0])
            .is_err()
    );
    assert!(
        d.add(Affordance::Cut, [1.0, 0.0, 0.0], [0.0, f64::INFINITY, 0.0])
            .is_err()
    );
    assert_eq!(d.count(), 4);
    // Merging two halves equals adding all.
    let mut a = PairDirection::new();
    a.add(Affordance::Cut, [-0.02, 0.0, 0.0], [-0.015, 0.01, 0.0])
        .unwrap();
    let mut b = PairDirection::new();
    b.add(Affordance::Cut, [-0.02, 0.0, 0.0], [0.005, 0.0, 0.0])
        .unwrap();
    b.add(Affordance::Cut, [-0.02, 0.0, 0.0], [0.0, 0.03, 0.0])
        .unwrap();
    b.add(Affordance::Grasp, [0.0, 0.0, 0.1], [0.0, 0.0, 0.04])
        .unwrap();
    a.merge(&b);
    assert_eq!(a, d);
    // In the report: percent per class, in JSON and Markdown, only when measured.
    let empty = Report::new().with_pair_direction(&PairDirection::new());
    assert!(empty.to_json().get("pair_direction").is_none());
    assert!(!empty.to_markdown().contains("kp1 -> kp2"));
    let r = Report::new().with_pair_direction(&d);
    let json = r.to_json();
    assert_eq!(json["pair_direction"]["grasp"], 100.0);
    assert!(json["pair_direction"]["scoop"].is_null());
    let back: Report = serde_json::from_value(json).unwrap();
    assert_eq!(back, r);
    let md = r.to_markdown();
    assert!(
        md.contains("| kp1 -> kp2 | 100.00 | 33.33 | - | - | - | - | 66.67 |"),
        "{md}"
    );
}
