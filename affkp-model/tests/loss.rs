//! The paper's losses against values computed by hand.

use affkp_core::{Affordance, Keypoints, Region, Symmetry};
use affkp_model::burn::tensor::{Int, Tensor, TensorData};
use affkp_model::loss::{
    FOCAL_ALPHA, FOCAL_GAMMA, LossConfig, OffsetNormalisation, OffsetSymmetry, Targets,
    align_to_symmetry, focal_loss, multi_task_loss, multi_task_loss_with, offset_loss,
    offset_loss_normalised, side_loss,
};
use affkp_model::{
    ModelError, Prediction, SIDE_MARGIN, SideTally, name_pairs, near_far_targets, orient_regions,
    side_targets, sided_pairs, vote_prediction,
};
use nalgebra::Point3;
use ndarray::{Array2, Array3};
use proptest::prelude::*;

fn value(t: Tensor<1>) -> f64 {
    f64::from(t.into_data().try_to_vec::<f32>().unwrap()[0])
}

fn logits() -> Tensor<2> {
    let d = affkp_model::default_device();
    // Point A: class 1 has logit ln 3, so p1 = 3 / (6 + 3) = 1/3.
    // Point B: all logits equal, p = 1/7 for every class.
    let mut v = vec![0.0f32; 14];
    v[1] = 3f32.ln();
    Tensor::<2>::from_data(TensorData::new(v, [2, 7]), &d)
}

#[test]
fn focal_loss_by_hand() {
    let d = affkp_model::default_device();
    let labels = Tensor::<1, Int>::from_data(TensorData::new(vec![1i64, 0], [2]), &d);
    let got = value(focal_loss(logits(), labels, &FOCAL_ALPHA, FOCAL_GAMMA));
    let a = -0.12 * (1.0f64 - 1.0 / 3.0).powi(2) * (1.0f64 / 3.0).ln();
    let b = -0.03 * (1.0f64 - 1.0 / 7.0).powi(2) * (1.0f64 / 7.0).ln();
    let want = (a + b) / 2.0; // = 0.0507408...
    assert!((got - want).abs() < 1e-6, "{got} vs {want}");
    assert!((want - 0.050741).abs() < 1e-5);
}

#[test]
fn focal_loss_of_a_confident_right_answer_is_near_zero_and_gamma_zero_is_weighted_ce() {
    let d = affkp_model::default_device();
    let mut v = vec![0.0f32; 7];
    v[4] = 20.0;
    let l = Tensor::<2>::from_data(TensorData::new(v.clone(), [1, 7]), &d);
    let labels = Tensor::<1, Int>::from_data(TensorData::new(vec![4i64], [1]), &d);
    assert!(value(focal_loss(l.clone(), labels.clone(), &FOCAL_ALPHA, 2.0)) < 1e-12);
    // gamma = 0: alpha-weighted cross entropy, -0.17 ln p4.
    let p4 = 20f64.exp() / (20f64.exp() + 6.0);
    let got = value(focal_loss(l, labels, &FOCAL_ALPHA, 0.0));
    assert!((got - (-0.17 * p4.ln())).abs() < 1e-7, "{got}");
}

#[test]
fn offset_loss_counts_region_points_and_divides_by_all_points() {
    let d = affkp_model::default_device();
    // Point A (in a region): every component off by 0.1 -> 12 * 0.1 = 1.2.
    // Point B (background): off by 5 everywhere, ignored.
    let mut pred = vec![0.1f32; 12];
    pred.extend(vec![5.0f32; 12]);
    let pred = Tensor::<3>::from_data(TensorData::new(pred, [2, 4, 3]), &d);
    let target = Tensor::<3>::zeros([2, 4, 3], &d);
    let mask = Tensor::<1>::from_data(TensorData::new(vec![1.0f32, 0.0], [2]), &d);
    let got = value(offset_loss(pred, target, mask));
    assert!((got - 0.6).abs() < 1e-6, "{got}"); // 1.2 / N with N = 2
}

#[test]
fn multi_task_loss_is_kp_plus_100_sem() {
    let d = affkp_model::default_device();
    let mut pred = vec![0.1f32; 12];
    pred.extend(vec![5.0f32; 12]);
    let pred = Tensor::<3>::from_data(TensorData::new(pred, [2, 4, 3]), &d);
    let t = Targets::new(&[1, 0], vec![0.0; 24], &[true, false], &d);
    let (total, sem, kp) = multi_task_loss(logits(), pred, &t);
    let (total, sem, kp) = (value(total), value(sem), value(kp));
    assert!((kp - 0.6).abs() < 1e-6);
    assert!((sem - 0.0507408).abs() < 1e-5);
    assert!((total - (kp + 100.0 * sem)).abs() < 1e-5);
}

#[test]
fn region_normalised_offset_loss_divides_by_region_points() {
    let d = affkp_model::default_device();
    // Three points, two in regions (off by 0.1 and 0.3 per component:
    // 1.2 and 3.6), one background point ignored: (1.2 + 3.6) / (2 + 1e-3).
    let mut pred = vec![0.1f32; 12];
    pred.extend(vec![0.3f32; 12]);
    pred.extend(vec![7.0f32; 12]);
    let pred = Tensor::<3>::from_data(TensorData::new(pred, [3, 4, 3]), &d);
    let target = Tensor::<3>::zeros([3, 4, 3], &d);
    let mask = Tensor::<1>::from_data(TensorData::new(vec![1.0f32, 1.0, 0.0], [3]), &d);
    let got = value(offset_loss_normalised(
        pred.clone(),
        target.clone(),
        mask.clone(),
        OffsetNormalisation::RegionPoints,
    ));
    let want = 4.8 / 2.001;
    assert!((got - want).abs() < 1e-5, "{got} vs {want}");
    // The paper's form of the same batch: 4.8 / 3.
    let paper = value(offset_loss_normalised(
        pred,
        target,
        mask,
        OffsetNormalisation::AllPoints,
    ));
    assert!((paper - 1.6).abs() < 1e-5, "{paper}");
}

#[test]
fn region_normalised_loss_of_a_batch_without_regions_is_zero_not_nan() {
    let d = affkp_model::default_device();
    let pred = Tensor::<3>::ones([2, 4, 3], &d);
    let target = Tensor::<3>::zeros([2, 4, 3], &d);
    let mask = Tensor::<1>::zeros([2], &d);
    let got = value(offset_loss_normalised(
        pred,
        target,
        mask,
        OffsetNormalisation::RegionPoints,
    ));
    assert_eq!(got, 0.0);
}

#[test]
fn offset_class_weights_scale_each_region_point_and_the_region_denominator() {
    let d = affkp_model::default_device();
    // A grasp point off by 0.1 per component (L1 1.2), a cut point off by
    // 0.3 (3.6), a background point (ignored). Cut weighs 3: region
    // points (1.2 + 3 * 3.6) / (1 + 3 + 1e-3), all points 12 / 3.
    let mut pred = vec![0.1f32; 12];
    pred.extend(vec![0.3f32; 12]);
    pred.extend(vec![7.0f32; 12]);
    let pred = Tensor::<3>::from_data(TensorData::new(pred, [3, 4, 3]), &d);
    let t = Targets::new(&[1, 2, 0], vec![0.0; 36], &[true, true, false], &d);
    let mut config = LossConfig {
        semantic_weight: 0.0,
        offset_normalisation: OffsetNormalisation::RegionPoints,
        ..LossConfig::default()
    };
    config.offset_class_weights[2] = 3.0;
    let kp = |c: &LossConfig| value(multi_task_loss_with(logits3(), pred.clone(), &t, c).2);
    let got = kp(&config);
    assert!((got - 12.0 / 4.001).abs() < 1e-5, "{got}");
    config.offset_normalisation = OffsetNormalisation::AllPoints;
    let got = kp(&config);
    assert!((got - 4.0).abs() < 1e-5, "{got}");
    // A zero weight drops the class; unit weights are the plain loss.
    config.offset_class_weights[2] = 0.0;
    assert!((kp(&config) - 0.4).abs() < 1e-5);
    config.offset_class_weights = LossConfig::default().offset_class_weights;
    assert!((kp(&config) - 1.6).abs() < 1e-5);
    // The background's weight is never used: its points are outside regions.
    config.offset_class_weights[0] = 50.0;
    assert!((kp(&config) - 1.6).abs() < 1e-5);
    // Bad weights are refused by validate.
    for bad in [-1.0, f32::NAN, f32::INFINITY] {
        let mut c = LossConfig::default();
        c.offset_class_weights[4] = bad;
        assert!(
            matches!(c.validate(), Err(ModelError::InvalidConfig(_))),
            "{bad}"
        );
    }
    let c = LossConfig {
        semantic_weight: -1.0,
        ..LossConfig::default()
    };
    assert!(c.validate().is_err());
    assert!(LossConfig::default().validate().is_ok());
}

fn logits3() -> Tensor<2> {
    Tensor::<2>::zeros([3, 7], &affkp_model::default_device())
}

#[test]
fn multi_task_loss_with_weights_from_its_config() {
    let d = affkp_model::default_device();
    let mut pred = vec![0.1f32; 12];
    pred.extend(vec![5.0f32; 12]);
    let pred = Tensor::<3>::from_data(TensorData::new(pred, [2, 4, 3]), &d);
    let t = Targets::new(&[1, 0], vec![0.0; 24], &[true, false], &d);
    let config = LossConfig {
        semantic_weight: 10.0,
        offset_normalisation: OffsetNormalisation::RegionPoints,
        offset_symmetry: OffsetSymmetry::BestOrdering,
        ..LossConfig::default()
    };
    let (total, sem, kp) = multi_task_loss_with(logits(), pred, &t, &config);
    let (total, sem, kp) = (value(total), value(sem), value(kp));
    assert!((kp - 1.2 / 1.001).abs() < 1e-5, "{kp}");
    assert!((sem - 0.0507408).abs() < 1e-5);
    assert!((total - (kp + 10.0 * sem)).abs() < 1e-5);
    // The default is the paper's loss.
    assert_eq!(LossConfig::default().semantic_weight, 100.0);
    assert_eq!(
        LossConfig::default().offset_normalisation,
        OffsetNormalisation::AllPoints
    );
    assert_eq!(LossConfig::default().offset_symmetry, OffsetSymmetry::Fixed);
    // A config written before `offset_symmetry` existed reads as Fixed.
    let old: LossConfig = serde_json::from_str(
        r#"{"semantic_weight": 100.0, "offset_normalisation": "region-points"}"#,
    )
    .unwrap();
    assert_eq!(old.offset_symmetry, OffsetSymmetry::Fixed);
    // ... and, written before `offset_class_weights`, with unit weights.
    assert_eq!(old.offset_class_weights, [1.0; 7]);
    let json = serde_json::to_string(&config).unwrap();
    assert_eq!(serde_json::from_str::<LossConfig>(&json).unwrap(), config);
}

/// The L1 cost of one point's 12 predicted numbers against its targets
/// read in the ordering `(swap_12, swap_34)`, written out longhand.
fn cost_by_hand(p: &[f32], t: &[f32], (s12, s34): (bool, bool)) -> f64 {
    let order: [usize; 4] = [
        if s12 { 1 } else { 0 },
        if s12 { 0 } else { 1 },
        if s34 { 3 } else { 2 },
        if s34 { 2 } else { 3 },
    ];
    let mut c = 0.0;
    for (j, &src) in order.iter().enumerate() {
        for a in 0..3 {
            c += f64::from((p[j * 3 + a] - t[src * 3 + a]).abs());
        }
    }
    c
}

#[test]
fn alignment_swaps_only_the_pairs_a_region_allows_and_only_when_nearer() {
    // Two points of one region with Symmetry::Both; the prediction is the
    // target with kp3/kp4 exchanged, so only that swap is chosen.
    let t: Vec<f32> = (0..24).map(|x| x as f32).collect();
    let mut p = t.clone();
    for i in 0..2 {
        for a in 0..3 {
            p.swap(i * 12 + 6 + a, i * 12 + 9 + a);
        }
    }
    let mut got = t.clone();
    let chosen = align_to_symmetry(&p, &mut got, &[0, 0], &[Symmetry::Both]).unwrap();
    assert_eq!(chosen, vec![(false, true)]);
    assert_eq!(got, p);
    // The same prediction for a region whose symmetry allows only kp1/kp2:
    // no allowed ordering is nearer, the targets stay.
    let mut got = t.clone();
    let chosen = align_to_symmetry(&p, &mut got, &[0, 0], &[Symmetry::Swap12]).unwrap();
    assert_eq!(chosen, vec![(false, false)]);
    assert_eq!(got, t);
    // Points outside regions (-1) are never touched, and an exact tie
    // keeps the stored order.
    let mut got = t.clone();
    let chosen = align_to_symmetry(&[0.0; 24], &mut got, &[-1, 0], &[Symmetry::Both]).unwrap();
    assert_eq!(got, t);
    assert_eq!(chosen, vec![(false, false)]);
}

#[test]
fn alignment_reports_bad_lengths_and_regions() {
    let mut t = vec![0.0f32; 24];
    let e = align_to_symmetry(&[0.0; 12], &mut t, &[0, 0], &[Symmetry::Both]).unwrap_err();
    assert!(matches!(e, ModelError::Batch(_)), "{e}");
    let e = align_to_symmetry(&[0.0; 24], &mut t, &[0, 1], &[Symmetry::Both]).unwrap_err();
    assert!(e.to_string().contains("region 1 of 1"), "{e}");
}

fn symmetry() -> impl Strategy<Value = Symmetry> {
    prop_oneof![
        Just(Symmetry::None),
        Just(Symmetry::Swap12),
        Just(Symmetry::Swap34),
        Just(Symmetry::Both),
    ]
}

proptest! {
    /// Near / far order puts the nearer end first; with a head that knows
    /// each point's side, name_pairs gives the named offsets back.
    #[test]
    fn near_far_round_trips_through_a_truthful_head(
        class in 1u8..7,
        off in prop::collection::vec(-0.2f32..0.2, 12),
    ) {
        let mut nf = off.clone();
        near_far_targets(&mut nf, class);
        let sided = sided_pairs(Affordance::from_id(class).unwrap());
        let sq = |o: &[f32], j: usize| (0..3).map(|x| o[j * 3 + x].powi(2)).sum::<f32>();
        let mut truth = [0.0f32; 2];
        for k in 0..2 {
            if sided[k] {
                prop_assert!(sq(&nf, 2 * k) <= sq(&nf, 2 * k + 1));
                truth[k] = if sq(&off, 2 * k + 1) < sq(&off, 2 * k) { 1.0 } else { 0.0 };
            }
        }
        let mut p = prediction(usize::from(class), nf);
        name_pairs(&mut p, &Array2::from_shape_vec((1, 2), truth.to_vec()).unwrap()).unwrap();
        prop_assert_eq!(p.offsets.as_slice().unwrap(), &off[..]);
    }

    /// Against a brute force over the orderings of every region: each
    /// region ends in an allowed ordering of its stored targets, the same
    /// one for all its points, at the least summed cost.
    #[test]
    fn alignment_is_the_least_cost_allowed_ordering_per_region(
        syms in prop::collection::vec(symmetry(), 1..4),
        pts in prop::collection::vec((-1i32..4, prop::collection::vec(-1.0f32..1.0, 24)), 1..30),
    ) {
        let k = syms.len() as i32;
        let region: Vec<i32> = pts.iter().map(|(r, _)| if *r >= k { -1 } else { *r }).collect();
        let pred: Vec<f32> = pts.iter().flat_map(|(_, v)| v[..12].to_vec()).collect();
        let target: Vec<f32> = pts.iter().flat_map(|(_, v)| v[12..].to_vec()).collect();
        let mut got = target.clone();
        let chosen = align_to_symmetry(&pred, &mut got, &region, &syms).unwrap();
        prop_assert_eq!(chosen.len(), syms.len());
        for (r, sym) in syms.iter().enumerate() {
            let members: Vec<usize> =
                (0..region.len()).filter(|&i| region[i] == r as i32).collect();
            let total = |ord| -> f64 {
                members
                    .iter()
                    .map(|&i| cost_by_hand(&pred[i * 12..i * 12 + 12], &target[i * 12..i * 12 + 12], ord))
                    .sum()
            };
            let best = sym.orderings().iter().map(|&o| total(o)).fold(f64::INFINITY, f64::min);
            prop_assert!(sym.orderings().contains(&chosen[r]));
            prop_assert!((total(chosen[r]) - best).abs() <= 1e-9 * (1.0 + best));
            for &i in &members {
                let want = cost_by_hand(&pred[i * 12..i * 12 + 12], &target[i * 12..i * 12 + 12], chosen[r]);
                let now = cost_by_hand(&pred[i * 12..i * 12 + 12], &got[i * 12..i * 12 + 12], (false, false));
                prop_assert!((want - now).abs() < 1e-9);
            }
        }
        for (i, &r) in region.iter().enumerate() {
            if r < 0 {
                prop_assert_eq!(&got[i * 12..i * 12 + 12], &target[i * 12..i * 12 + 12]);
            }
        }
    }
}

/// A blade's keypoints: spine kp1 at y = -1 cm, edge kp2 at y = +1 cm,
/// handle end kp3 at x = 0, tip kp4 at x = 10 cm.
const BLADE: [[f32; 3]; 4] = [
    [0.05, -0.01, 0.0],
    [0.05, 0.01, 0.0],
    [0.0, 0.0, 0.0],
    [0.10, 0.0, 0.0],
];

/// One point's true offsets `[4, 3]` from the point at `x` to the
/// keypoints `kp`.
fn offsets_to(x: [f32; 3], kp: [[f32; 3]; 4]) -> Vec<f32> {
    kp.iter()
        .flat_map(|k| (0..3).map(move |a| k[a] - x[a]))
        .collect()
}

#[test]
fn side_targets_name_the_nearer_end_of_each_sided_pair() {
    let kp = BLADE;
    let cut = Affordance::Cut.id();
    // Near the edge and the tip: nearer kp2 and kp4.
    let (t, w) = side_targets(&offsets_to([0.08, 0.006, 0.0], kp), cut, Symmetry::None);
    assert_eq!((t, w), ([1.0, 1.0], [1.0, 1.0]));
    // Near the spine and the handle end.
    let (t, w) = side_targets(&offsets_to([0.02, -0.006, 0.0], kp), cut, Symmetry::None);
    assert_eq!((t, w), ([0.0, 0.0], [1.0, 1.0]));
    // Within SIDE_MARGIN of the middle (distances 3.19 vs 3.14 cm to kp1
    // and kp2, 0.05 cm apart < 0.1 x the 2 cm pair): left out; kp3 / kp4
    // (2 vs 8 cm) counted.
    let x = [0.02, 0.0008, 0.0];
    let (t, w) = side_targets(&offsets_to(x, kp), cut, Symmetry::None);
    assert_eq!((t, w), ([0.0, 0.0], [0.0, 1.0]));
    const { assert!(SIDE_MARGIN > 0.08 && SIDE_MARGIN < 0.5) };
    // A region whose symmetry lets kp1 / kp2 swap (a mallet's two faces):
    // that pair is left out, the other counted.
    let pound = Affordance::Pound.id();
    let (_, w) = side_targets(&offsets_to([0.08, 0.006, 0.0], kp), pound, Symmetry::Swap12);
    assert_eq!(w, [0.0, 1.0]);
    let (_, w) = side_targets(&offsets_to([0.08, 0.006, 0.0], kp), pound, Symmetry::Both);
    assert_eq!(w, [0.0, 0.0]);
    // Pairs named by handedness are never sided: grasp's kp3 / kp4,
    // contain's both, wrap-grasp's kp1 / kp2.
    let off = offsets_to([0.08, 0.006, 0.0], kp);
    assert_eq!(
        side_targets(&off, Affordance::Grasp.id(), Symmetry::None).1,
        [1.0, 0.0]
    );
    assert_eq!(
        side_targets(&off, Affordance::Contain.id(), Symmetry::None).1,
        [0.0, 0.0]
    );
    assert_eq!(
        side_targets(&off, Affordance::WrapGrasp.id(), Symmetry::None).1,
        [0.0, 1.0]
    );
    // Background, an unknown label, a wrong length or a NaN: nothing.
    for (off, label) in [
        (off.clone(), 0),
        (off.clone(), 9),
        (off[..9].to_vec(), cut),
        (
            {
                let mut o = off.clone();
                o[4] = f32::NAN;
                o
            },
            cut,
        ),
    ] {
        assert_eq!(
            side_targets(&off, label, Symmetry::None),
            ([0.0; 2], [0.0; 2])
        );
    }
    // The table agrees with the handedness table of the mirrors, except
    // for pound's kp1 / kp2 (a hammer's back and face are named; a
    // mallet's two faces are left out by their region's symmetry).
    for a in Affordance::FOREGROUND {
        let handed = affkp_model::mirrored_pairs(a);
        let mut want = [
            !matches!(handed, Symmetry::Swap12 | Symmetry::Both),
            !matches!(handed, Symmetry::Swap34 | Symmetry::Both),
        ];
        if a == Affordance::Pound {
            want[0] = true;
        }
        assert_eq!(sided_pairs(a), want, "{a}");
    }
    assert_eq!(sided_pairs(Affordance::Background), [false, false]);
}

/// A one-class prediction of `n` points with the given offsets.
fn prediction(class: usize, offsets: Vec<f32>) -> Prediction {
    let n = offsets.len() / 12;
    let mut probabilities = Array2::zeros((n, 7));
    probabilities.column_mut(class).fill(1.0);
    Prediction {
        probabilities,
        offsets: Array3::from_shape_vec((n, 4, 3), offsets).unwrap(),
        sides: None,
    }
}

/// A cut region voted with its spine (kp1) and edge (kp2) given, and
/// `points` (x, y) at z = 1 m as members.
fn blade(kp1_y: f64, points: &[(f32, f32)]) -> (Vec<Region>, Array2<f32>) {
    let kp = Keypoints([
        Point3::new(0.0, kp1_y, 1.0),
        Point3::new(0.0, -kp1_y, 1.0),
        Point3::new(-0.05, 0.0, 1.0),
        Point3::new(0.05, 0.0, 1.0),
    ]);
    let region = Region {
        affordance: Affordance::Cut,
        keypoints: kp,
        score: 1.0,
        points: points.len(),
        members: (0..points.len()).collect(),
    };
    let xyz = Array2::from_shape_fn((points.len(), 3), |(i, a)| match a {
        0 => points[i].0,
        1 => points[i].1,
        _ => 1.0,
    });
    (vec![region], xyz)
}

#[test]
fn orient_regions_follows_the_weighted_majority_of_the_members() {
    // Voted: kp1 at y = +1 cm, kp2 at y = -1 cm. Three points at y = +0.8
    // cm, whom the head puts nearer kp2 (0.9, 0.8, 0.7); one at -0.8 cm
    // it puts nearer kp1 (0.2). All four disagree with the vote: swap.
    let pts = [(0.01, 0.008), (0.0, 0.008), (-0.01, 0.008), (0.0, -0.008)];
    let (mut r, xyz) = blade(0.01, &pts);
    let sides =
        Array2::from_shape_vec((4, 2), vec![0.9, 0.5, 0.8, 0.5, 0.7, 0.5, 0.2, 0.5]).unwrap();
    assert_eq!(orient_regions(&mut r, xyz.view(), &sides).unwrap(), 1);
    assert!(r[0].keypoints.0[0].y < 0.0 && r[0].keypoints.0[1].y > 0.0);
    // Once oriented, a second pass agrees and changes nothing.
    assert_eq!(orient_regions(&mut r, xyz.view(), &sides).unwrap(), 0);
    // A confident minority against a hesitant majority: weights 0.45
    // against 3 x 0.05 -> the confident point wins.
    let (mut r, xyz) = blade(0.01, &pts);
    let sides =
        Array2::from_shape_vec((4, 2), vec![0.45, 0.5, 0.45, 0.5, 0.45, 0.5, 0.05, 0.5]).unwrap();
    assert_eq!(orient_regions(&mut r, xyz.view(), &sides).unwrap(), 1);
    // A head that agrees with the vote, or has no opinion (all 1/2, or
    // NaN): nothing moves.
    for v in [
        vec![0.1, 0.5, 0.2, 0.5, 0.3, 0.5, 0.9, 0.5],
        vec![0.5; 8],
        vec![f32::NAN; 8],
    ] {
        let (mut r, xyz) = blade(0.01, &pts);
        let before = r.clone();
        let sides = Array2::from_shape_vec((4, 2), v).unwrap();
        assert_eq!(orient_regions(&mut r, xyz.view(), &sides).unwrap(), 0);
        assert_eq!(r, before);
    }
    // kp3 / kp4 of a cut are sided too: points near the tip (x = +4 cm)
    // that the head puts nearer kp3 swap the blade's ends.
    let (mut r, xyz) = blade(0.01, &[(0.04, 0.0), (0.045, 0.0)]);
    let sides = Array2::from_shape_vec((2, 2), vec![0.5, 0.1, 0.5, 0.2]).unwrap();
    assert_eq!(orient_regions(&mut r, xyz.view(), &sides).unwrap(), 1);
    assert!(r[0].keypoints.0[2].x > 0.0);
    // A contain region is never oriented.
    let (mut r, xyz) = blade(0.01, &pts);
    r[0].affordance = Affordance::Contain;
    let sides = Array2::from_elem((4, 2), 0.99);
    assert_eq!(orient_regions(&mut r, xyz.view(), &sides).unwrap(), 0);
    // Shapes and member indices are checked.
    let (mut r, xyz) = blade(0.01, &pts);
    let e = orient_regions(&mut r, xyz.view(), &Array2::zeros((3, 2))).unwrap_err();
    assert!(
        matches!(e, ModelError::ShapeMismatch { what: "sides", ref actual, .. } if actual == &[3, 2]),
        "{e}"
    );
    let e = orient_regions(
        &mut r,
        xyz.slice(ndarray::s![.., ..2]),
        &Array2::zeros((4, 2)),
    )
    .unwrap_err();
    assert!(
        matches!(e, ModelError::ShapeMismatch { what: "points", ref actual, .. } if actual == &[4, 2]),
        "{e}"
    );
    r[0].members.push(17);
    let sides = Array2::from_elem((4, 2), 0.9);
    let e = orient_regions(&mut r, xyz.view(), &sides).unwrap_err();
    assert!(matches!(e, ModelError::ShapeMismatch { .. }), "{e}");
}

#[test]
fn vote_prediction_votes_then_orients_by_the_side_head() {
    // A blade of 40 points across y in [-1, +1] cm whose offsets all vote
    // kp1 (spine) at y = +1 cm and kp2 (edge) at y = -1 cm; the side head
    // says every point at y > 0 is nearer kp2: the edge is at +1 cm.
    let n = 40;
    let xyz = Array2::from_shape_fn((n, 3), |(i, a)| match a {
        0 => (i % 10) as f32 * 0.01 - 0.045,
        1 => {
            if i < 20 {
                0.008
            } else {
                -0.008
            }
        }
        _ => 0.5,
    });
    let kp = [
        [0.0, 0.01, 0.5],
        [0.0, -0.01, 0.5],
        [-0.05, 0.0, 0.5],
        [0.05, 0.0, 0.5f32],
    ];
    let mut probabilities = Array2::zeros((n, 7));
    probabilities.column_mut(Affordance::Cut.index()).fill(1.0);
    let offsets = Array3::from_shape_fn((n, 4, 3), |(i, j, a)| kp[j][a] - xyz[[i, a]]);
    let sides = Array2::from_shape_fn((n, 2), |(i, k)| match k {
        0 => {
            if i < 20 {
                0.9
            } else {
                0.1
            }
        }
        _ => 0.5,
    });
    let config = affkp_vote::VoteConfig::default();
    let mut prediction = Prediction {
        probabilities,
        offsets,
        sides: None,
    };
    // Without a side head: the vote as it is, identical to affkp-vote's.
    let plain = vote_prediction(xyz.view(), &prediction, &config).unwrap();
    let direct = affkp_vote::vote(
        xyz.view(),
        affkp_vote::PointClasses::Probabilities(prediction.probabilities.view()),
        prediction.offsets.view(),
        &config,
    )
    .unwrap();
    assert_eq!(plain, direct);
    assert_eq!(plain.len(), 1);
    assert!(plain[0].keypoints.0[1].y < 0.0);
    // With one: kp1 / kp2 exchanged, as orient_regions on the vote does.
    prediction.sides = Some(sides.clone());
    let oriented = vote_prediction(xyz.view(), &prediction, &config).unwrap();
    let mut want = direct;
    assert_eq!(orient_regions(&mut want, xyz.view(), &sides).unwrap(), 1);
    assert_eq!(oriented, want);
    assert!(oriented[0].keypoints.0[1].y > 0.0);
    // A bad config is a vote error; mismatched sides a shape error.
    let bad = affkp_vote::VoteConfig {
        keypoint_bandwidth_m: -1.0,
        ..config.clone()
    };
    let e = vote_prediction(xyz.view(), &prediction, &bad).unwrap_err();
    assert!(matches!(e, ModelError::Vote(_)), "{e}");
    prediction.sides = Some(Array2::zeros((3, 2)));
    let e = vote_prediction(xyz.view(), &prediction, &config).unwrap_err();
    assert!(
        matches!(e, ModelError::ShapeMismatch { what: "sides", .. }),
        "{e}"
    );
}

#[test]
fn side_loss_is_the_weighted_binary_cross_entropy() {
    let d = affkp_model::default_device();
    let t2 = |v: Vec<f32>| Tensor::<2>::from_data(TensorData::new(v, [2, 2]), &d);
    // Logits 0 (p = 1/2, loss ln 2), ln 3 with target 1 (p = 3/4, loss
    // ln 4/3), -ln 3 with target 1 (p = 1/4, loss ln 4), 40 with target 0
    // (weight 0: left out).
    let logits = t2(vec![0.0, 3f32.ln(), -(3f32.ln()), 40.0]);
    let targets = t2(vec![0.0, 1.0, 1.0, 0.0]);
    let weights = t2(vec![1.0, 1.0, 1.0, 0.0]);
    let got = value(side_loss(logits.clone(), targets.clone(), weights));
    let want = (2f64.ln() + (4.0f64 / 3.0).ln() + 4f64.ln()) / 3.001;
    assert!((got - want).abs() < 1e-5, "{got} vs {want}");
    // A large logit on the wrong side costs about the logit (stably: no
    // overflow at 40).
    let got = value(side_loss(logits, targets, t2(vec![0.0, 0.0, 0.0, 1.0])));
    assert!((got - 40.0 / 1.001).abs() < 1e-3, "{got}");
    // No weighted pair: 0, not NaN.
    let got = value(side_loss(
        t2(vec![1.0; 4]),
        t2(vec![1.0; 4]),
        t2(vec![0.0; 4]),
    ));
    assert_eq!(got, 0.0);
    // Weights are validated with the others; configs before the field
    // take the default.
    let c = LossConfig {
        side_weight: f32::NAN,
        ..LossConfig::default()
    };
    assert!(c.validate().is_err());
    let old: LossConfig = serde_json::from_str(r#"{"semantic_weight": 100.0}"#).unwrap();
    assert_eq!(old.side_weight, affkp_model::loss::SIDE_WEIGHT);
}

#[test]
fn side_tally_counts_the_weighted_pairs_per_class() {
    let kp = BLADE;
    let off = offsets_to([0.08, 0.006, 0.0], kp); // nearer kp2 and kp4
    let mut t = SideTally::default();
    let cut = Affordance::Cut.id();
    t.add([0.9, 0.2], &off, cut, Symmetry::None); // kp2 right, kp4 wrong
    t.add([0.7, 0.6], &off, cut, Symmetry::None); // both right
    t.add([0.9, 0.9], &off, Affordance::Contain.id(), Symmetry::Both); // nothing counted
    assert_eq!(t.counted[2], 4);
    assert_eq!(t.right[2], 3);
    assert_eq!(t.percent(2), Some(75.0));
    assert_eq!(t.percent(4), None);
    assert_eq!(t.percent(99), None);
}

#[test]
fn near_far_targets_put_the_nearer_end_first_and_the_head_names_them_back() {
    let kp = BLADE;
    let named = offsets_to([0.08, 0.006, 0.0], kp); // nearer kp2 and kp4
    let cut = Affordance::Cut.id();
    let mut nf = named.clone();
    assert_eq!(near_far_targets(&mut nf, cut), [true, true]);
    assert_eq!(&nf[..3], &named[3..6]);
    assert_eq!(&nf[3..6], &named[..3]);
    assert_eq!(&nf[6..9], &named[9..12]);
    // Grasp's kp3 / kp4 (handed) and contain's pairs keep their order.
    let mut g = named.clone();
    assert_eq!(
        near_far_targets(&mut g, Affordance::Grasp.id()),
        [true, false]
    );
    assert_eq!(&g[6..], &named[6..]);
    let mut c = named.clone();
    assert_eq!(
        near_far_targets(&mut c, Affordance::Contain.id()),
        [false, false]
    );
    assert_eq!(c, named);
    // Bad lengths and labels: untouched.
    let mut short = named[..9].to_vec();
    assert_eq!(near_far_targets(&mut short, cut), [false, false]);
    let mut bg = named.clone();
    assert_eq!(near_far_targets(&mut bg, 0), [false, false]);
    // A head that knows the truth names the near / far offsets back.
    let mut p = prediction(Affordance::Cut.index(), nf);
    let truth = Array2::from_shape_vec((1, 2), vec![1.0, 1.0]).unwrap();
    assert_eq!(name_pairs(&mut p, &truth).unwrap(), 2);
    assert_eq!(p.offsets.as_slice().unwrap(), &named[..]);
    // Below 1/2 (and NaN) nothing moves; contain never; a wrong shape errs.
    let mut p = prediction(Affordance::Cut.index(), named.clone());
    let low = Array2::from_shape_vec((1, 2), vec![0.5, f32::NAN]).unwrap();
    assert_eq!(name_pairs(&mut p, &low).unwrap(), 0);
    let mut p = prediction(Affordance::Contain.index(), named.clone());
    assert_eq!(name_pairs(&mut p, &truth).unwrap(), 0);
    assert!(name_pairs(&mut p, &Array2::zeros((3, 2))).is_err());
}
