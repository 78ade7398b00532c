//! The paper's losses against values computed by hand.

use affkp_model::burn::tensor::{Int, Tensor, TensorData};
use affkp_model::loss::{
    FOCAL_ALPHA, FOCAL_GAMMA, LossConfig, OffsetNormalisation, Targets, focal_loss,
    multi_task_loss, multi_task_loss_with, offset_loss, offset_loss_normalised,
};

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
fn multi_task_loss_with_weights_from_its_config() {
    let d = affkp_model::default_device();
    let mut pred = vec![0.1f32; 12];
    pred.extend(vec![5.0f32; 12]);
    let pred = Tensor::<3>::from_data(TensorData::new(pred, [2, 4, 3]), &d);
    let t = Targets::new(&[1, 0], vec![0.0; 24], &[true, false], &d);
    let config = LossConfig {
        semantic_weight: 10.0,
        offset_normalisation: OffsetNormalisation::RegionPoints,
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
    let json = serde_json::to_string(&config).unwrap();
    assert_eq!(serde_json::from_str::<LossConfig>(&json).unwrap(), config);
}
