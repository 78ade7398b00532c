//! NMSE / PCK / matching against hand-computed cases.

use affkp_core::{Affordance, Keypoints, Region, Symmetry};
use affkp_metrics::{GtImage, GtRegion, MetricsError, PckRule, PredImage, evaluate_keypoints};

/// A quadruplet with spread `s` (distance of every point to the centre)
/// centred at (`x`, 0, 1): kp1/kp2 along x, kp3/kp4 along y.
fn quad(x: f64, s: f64) -> Keypoints {
    Keypoints::from_arrays([
        [x - s, 0.0, 1.0],
        [x + s, 0.0, 1.0],
        [x, s, 1.0],
        [x, -s, 1.0],
    ])
}

fn shifted(kp: &Keypoints, dx: f64) -> Keypoints {
    Keypoints(kp.0.map(|p| p + nalgebra::Vector3::new(dx, 0.0, 0.0)))
}

fn gt(a: Affordance, kp: Keypoints, flag: u8) -> GtRegion {
    GtRegion {
        affordance: a,
        keypoints: kp,
        symmetry: Symmetry::from_flag(flag).unwrap(),
    }
}

fn pred(a: Affordance, kp: Keypoints) -> Region {
    Region::new(a, kp, vec![], 1.0)
}

fn one_image(g: Vec<GtRegion>, p: Vec<Region>) -> (Vec<GtImage>, Vec<PredImage>) {
    (
        vec![GtImage {
            name: "img".into(),
            regions: g,
        }],
        vec![PredImage {
            name: "img".into(),
            regions: p,
        }],
    )
}

const G: Affordance = Affordance::Grasp;

#[test]
fn d_aff_nmse_and_pck_by_hand() {
    // Spreads 1 and 2 -> d_aff = 1.5. Prediction A off by 0.3 in every
    // keypoint (e = 0.2), B off by 0.6 (e = 0.4): NMSE 0.3, PCK@0.3 50 %.
    let (a, b) = (quad(0.0, 1.0), quad(10.0, 2.0));
    let (g, p) = one_image(
        vec![gt(G, a, 0), gt(G, b, 0)],
        vec![pred(G, shifted(&a, 0.3)), pred(G, shifted(&b, -0.6))],
    );
    let ev = evaluate_keypoints(&g, &p).unwrap();
    let c = ev.class(G).unwrap();
    assert!((c.d_aff.unwrap() - 1.5).abs() < 1e-12);
    assert!((c.nmse().unwrap() - 0.3).abs() < 1e-12);
    assert_eq!(c.pck(0.3, PckRule::Mean), Some(0.5));
    assert_eq!(c.pck(0.45, PckRule::Mean), Some(1.0));
    assert_eq!(c.pck(0.1, PckRule::Mean), Some(0.0));
    assert_eq!((c.matched(), c.missed()), (2, 0));
    // Classes without GT have no values.
    let cut = ev.class(Affordance::Cut).unwrap();
    assert_eq!(
        (cut.d_aff, cut.nmse(), cut.pck(0.3, PckRule::Mean)),
        (None, None, None)
    );
}

#[test]
fn the_three_pck_rules() {
    // d_aff = 1.5; kp1 off by 0.9 (e = 0.6), the rest exact: mean 0.15.
    let a = quad(0.0, 1.5);
    let mut p = a;
    p.0[0].y += 0.9;
    let (g, pr) = one_image(vec![gt(G, a, 0)], vec![pred(G, p)]);
    let ev = evaluate_keypoints(&g, &pr).unwrap();
    let c = ev.class(G).unwrap();
    assert!((c.errors[0][0] - 0.6).abs() < 1e-12);
    assert_eq!(c.pck(0.3, PckRule::Mean), Some(1.0));
    assert_eq!(c.pck(0.3, PckRule::AllFour), Some(0.0));
    assert_eq!(c.pck(0.3, PckRule::PerKeypoint), Some(0.75));
    assert_eq!(c.pck(0.6 + 1e-9, PckRule::AllFour), Some(1.0));
}

#[test]
fn undetected_and_mislabelled_regions_are_missed() {
    // Two grasp GT regions; one predicted right, the other predicted as cut.
    let (a, b) = (quad(0.0, 1.0), quad(5.0, 1.0));
    let (g, p) = one_image(
        vec![gt(G, a, 0), gt(G, b, 0)],
        vec![pred(G, a), pred(Affordance::Cut, b)],
    );
    let ev = evaluate_keypoints(&g, &p).unwrap();
    let c = ev.class(G).unwrap();
    assert_eq!((c.gt_regions, c.matched(), c.missed()), (2, 1, 1));
    assert_eq!(c.nmse(), Some(0.0)); // over the matched region only
    assert_eq!(c.pck(0.3, PckRule::Mean), Some(0.5)); // the miss is wrong
    assert_eq!((ev.matched(), ev.missed()), (1, 1));
    // A GT image with no prediction entry at all: everything missed.
    let (g, _) = one_image(vec![gt(G, a, 0)], vec![]);
    let ev = evaluate_keypoints(&g, &[]).unwrap();
    assert_eq!(ev.class(G).unwrap().pck(0.3, PckRule::Mean), Some(0.0));
    assert_eq!(ev.class(G).unwrap().nmse(), None);
}

#[test]
fn symmetry_flags_allow_exactly_their_swaps() {
    let a = quad(0.0, 1.0);
    let sw12 = a.swapped(true, false);
    let sw34 = a.swapped(false, true);
    let both = a.swapped(true, true);
    // Expected zero-error flags per prediction.
    for (p, zero_flags) in [(sw12, [1, 3]), (sw34, [2, 3]), (both, [3, 3])] {
        for flag in 0..4u8 {
            let (g, pr) = one_image(vec![gt(G, a, flag)], vec![pred(G, p)]);
            let ev = evaluate_keypoints(&g, &pr).unwrap();
            let nmse = ev.class(G).unwrap().nmse().unwrap();
            if zero_flags.contains(&flag) {
                assert_eq!(nmse, 0.0, "flag {flag}");
            } else {
                // A swapped pair is 2 apart in two keypoints: mean 1.0 / d_aff 1.
                assert!(nmse > 0.49, "flag {flag}: {nmse}");
            }
        }
    }
    // Swapping both pairs with flag 1 leaves kp3/kp4 wrong: errors 0,0,2,2.
    let (g, pr) = one_image(vec![gt(G, a, 1)], vec![pred(G, both)]);
    let ev = evaluate_keypoints(&g, &pr).unwrap();
    let e = ev.class(G).unwrap().errors[0];
    assert!(e[0].abs() < 1e-12 && e[1].abs() < 1e-12);
    assert!((e[2] - 2.0).abs() < 1e-12 && (e[3] - 2.0).abs() < 1e-12);
}

#[test]
fn more_predictions_than_gt() {
    let a = quad(0.0, 1.0);
    let (g, p) = one_image(
        vec![gt(G, a, 0)],
        vec![
            pred(G, shifted(&a, 0.8)),
            pred(G, shifted(&a, 0.15)),
            pred(G, shifted(&a, -0.5)),
        ],
    );
    let ev = evaluate_keypoints(&g, &p).unwrap();
    let c = ev.class(G).unwrap();
    assert_eq!((c.matched(), c.missed()), (1, 0));
    assert!((c.nmse().unwrap() - 0.15).abs() < 1e-12);
}

#[test]
fn more_gt_than_predictions() {
    let (a, b, c3) = (quad(0.0, 1.0), quad(4.0, 1.0), quad(8.0, 1.0));
    let (g, p) = one_image(
        vec![gt(G, a, 0), gt(G, b, 0), gt(G, c3, 0)],
        vec![pred(G, shifted(&b, 0.2))],
    );
    let ev = evaluate_keypoints(&g, &p).unwrap();
    let c = ev.class(G).unwrap();
    assert_eq!((c.matched(), c.missed()), (1, 2));
    assert!((c.nmse().unwrap() - 0.2).abs() < 1e-12);
    assert!((c.pck(0.3, PckRule::Mean).unwrap() - 1.0 / 3.0).abs() < 1e-12);
}

#[test]
fn matching_is_optimal_not_greedy() {
    // GT at x = 0 and x = 1; predictions at 0.45 and -1. Greedy pairs the
    // closest pair (0.45 -> 0, cost 0.45) and pays 2 for the other; the
    // optimum pairs 0.45 -> 1 (0.55) and -1 -> 0 (1), total 1.55.
    let (a, b) = (quad(0.0, 1.0), quad(1.0, 1.0));
    let (g, p) = one_image(
        vec![gt(G, a, 0), gt(G, b, 0)],
        vec![pred(G, shifted(&a, 0.45)), pred(G, shifted(&a, -1.0))],
    );
    let ev = evaluate_keypoints(&g, &p).unwrap();
    let e: Vec<f64> = ev.class(G).unwrap().errors.iter().map(|e| e[0]).collect();
    assert_eq!(e.len(), 2);
    assert!((e[0] - 1.0).abs() < 1e-12, "{e:?}"); // GT a got the -1 prediction
    assert!((e[1] - 0.55).abs() < 1e-12, "{e:?}");
}

#[test]
fn images_are_matched_by_name_and_classes_separately() {
    let a = quad(0.0, 1.0);
    let g = vec![
        GtImage {
            name: "one".into(),
            regions: vec![gt(G, a, 0), gt(Affordance::Cut, a, 0)],
        },
        GtImage {
            name: "two".into(),
            regions: vec![gt(G, a, 0)],
        },
    ];
    // Predictions listed in the other order; "two" has the exact grasp.
    let p = vec![
        PredImage {
            name: "two".into(),
            regions: vec![pred(G, a)],
        },
        PredImage {
            name: "one".into(),
            regions: vec![pred(Affordance::Cut, shifted(&a, 0.5))],
        },
    ];
    let ev = evaluate_keypoints(&g, &p).unwrap();
    let grasp = ev.class(G).unwrap();
    assert_eq!((grasp.gt_regions, grasp.matched()), (2, 1));
    assert_eq!(grasp.nmse(), Some(0.0));
    assert!((ev.class(Affordance::Cut).unwrap().nmse().unwrap() - 0.5).abs() < 1e-12);
}

#[test]
fn every_error_case() {
    let a = quad(0.0, 1.0);
    let img = |name: &str, r: Vec<GtRegion>| GtImage {
        name: name.into(),
        regions: r,
    };
    let pimg = |name: &str, r: Vec<Region>| PredImage {
        name: name.into(),
        regions: r,
    };
    let dup = vec![img("x", vec![]), img("x", vec![])];
    assert!(
        matches!(evaluate_keypoints(&dup, &[]), Err(MetricsError::DuplicateImage(n, _)) if n == "x")
    );
    let one = vec![img("x", vec![gt(G, a, 0)])];
    assert!(matches!(
        evaluate_keypoints(&one, &[pimg("y", vec![])]),
        Err(MetricsError::UnknownImage(n)) if n == "y"
    ));
    assert!(matches!(
        evaluate_keypoints(&one, &[pimg("x", vec![]), pimg("x", vec![])]),
        Err(MetricsError::DuplicateImage(_, "predictions"))
    ));
    let bg = vec![img("x", vec![gt(Affordance::Background, a, 0)])];
    assert!(matches!(
        evaluate_keypoints(&bg, &[]),
        Err(MetricsError::BackgroundRegion { .. })
    ));
    let mut nan = a;
    nan.0[2].z = f64::NAN;
    assert!(matches!(
        evaluate_keypoints(&one, &[pimg("x", vec![pred(G, nan)])]),
        Err(MetricsError::NonFiniteKeypoint { what, .. }) if what.contains("predicted region 0")
    ));
    let bad_gt = vec![img("x", vec![gt(G, nan, 0)])];
    assert!(matches!(
        evaluate_keypoints(&bad_gt, &[]),
        Err(MetricsError::NonFiniteKeypoint { .. })
    ));
    let collapsed = vec![img("x", vec![gt(G, quad(3.0, 0.0), 0)])];
    assert!(matches!(
        evaluate_keypoints(&collapsed, &[]),
        Err(MetricsError::DegenerateGroundTruth {
            affordance: Affordance::Grasp,
            ..
        })
    ));
}

#[test]
fn pck_curve_is_monotone_and_ends_at_the_detection_rate() {
    let (a, b) = (quad(0.0, 1.0), quad(5.0, 1.0));
    let (g, p) = one_image(
        vec![gt(G, a, 0), gt(G, b, 0)],
        vec![pred(G, shifted(&a, 0.37))],
    );
    let ev = evaluate_keypoints(&g, &p).unwrap();
    let t = affkp_metrics::curve_thresholds(100);
    assert_eq!(t.len(), 101);
    assert_eq!((t[0], t[100]), (0.0, 1.0));
    let curve = ev.pck_curve(&t, PckRule::Mean);
    let grasp: Vec<f64> = curve.iter().map(|row| row[0].unwrap()).collect();
    assert!(grasp.windows(2).all(|w| w[0] <= w[1]));
    assert_eq!(grasp[36], 0.0);
    assert_eq!(grasp[38], 0.5);
    assert_eq!(grasp[100], 0.5); // one of two GT regions is missed
    assert!(curve.iter().all(|row| row[1].is_none()));
}

#[test]
fn enormous_coordinates_are_refused_not_turned_into_nan() {
    // Finite keypoints whose distances would overflow to infinity are beyond
    // affkp_core::MAX_COORDINATE_M: an error naming the coordinate, not a
    // silent NaN or null.
    let a = quad(0.0, 1.0);
    let far = Keypoints::from_arrays([[1e300, -1e300, 1e300]; 4]);
    let (g, p) = one_image(
        vec![gt(G, a, 3), gt(G, shifted(&a, 3.0), 0)],
        vec![pred(G, far), pred(G, a)],
    );
    let e = evaluate_keypoints(&g, &p).unwrap_err().to_string();
    assert!(
        e.contains("predicted region 0") && e.contains("kp1.x"),
        "{e}"
    );
    let r = GtRegion::from_region(&pred(G, a), Symmetry::Swap12);
    assert_eq!(
        (r.affordance, r.keypoints, r.symmetry),
        (G, a, Symmetry::Swap12)
    );
}
