//! Per-class WFb over images, checked against single-map `wfb` calls.

use affkp_core::Affordance;
use affkp_metrics::{ImageScores, MetricsError, WfbAccumulator, wfb};
use ndarray::{Array2, Array3, Axis, s};
use proptest::prelude::*;

/// A label image with blocks of the given classes side by side.
fn labels(rows: usize, cols: usize, classes: &[u8]) -> Array2<u8> {
    let mut l = Array2::<u8>::zeros((rows, cols));
    let w = cols / (classes.len() + 1);
    for (k, &c) in classes.iter().enumerate() {
        l.slice_mut(s![
            rows / 4..3 * rows / 4,
            w * k + w / 2..w * (k + 1) + w / 4
        ])
        .fill(c);
    }
    l
}

/// Softmax-like probabilities (rows, cols, 7) that favour `labels`, with
/// deterministic noise.
fn probabilities(labels: &Array2<u8>, seed: u64) -> Array3<f64> {
    let (h, w) = labels.dim();
    let mut p = Array3::from_shape_fn((h, w, 7), |(r, c, k)| {
        let x = ((r * 31 + c * 17 + k * 7) as u64 ^ seed).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 40;
        let noise = (x % 1000) as f64 / 1000.0;
        if labels[[r, c]] as usize == k {
            2.0 + noise
        } else {
            noise
        }
    });
    for mut px in p.lanes_mut(Axis(2)) {
        let s: f64 = px.sum();
        px.mapv_inplace(|v| v / s);
    }
    p
}

fn class_mask(l: &Array2<u8>, k: usize) -> Array2<bool> {
    l.mapv(|v| v as usize == k)
}

#[test]
fn probability_form_scores_each_present_class_as_wfb_does() {
    let gt = labels(30, 48, &[1, 3, 6]);
    let probs = probabilities(&gt, 7);
    let mut acc = WfbAccumulator::new();
    let scores = acc.add_probabilities(probs.view(), gt.view()).unwrap();
    for (k, &score) in scores.iter().enumerate() {
        let expected = if [1, 3, 6].contains(&k) {
            let map = probs.index_axis(Axis(2), k).to_owned();
            wfb(map.view(), class_mask(&gt, k).view()).unwrap()
        } else {
            None // background is never scored; absent classes are None
        };
        assert_eq!(score, expected, "class {k}");
    }
    // The same tensor as (7, H, W), permuted: identical scores.
    let chw = probs.view().permuted_axes([2, 0, 1]).to_owned();
    let mut acc2 = WfbAccumulator::new();
    let again = acc2
        .add_probabilities(chw.view().permuted_axes([1, 2, 0]), gt.view())
        .unwrap();
    assert_eq!(again, scores);
    // f32 maps work too.
    let p32 = probs.mapv(|v| v as f32);
    let s32 = WfbAccumulator::new()
        .add_probabilities(p32.view(), gt.view())
        .unwrap();
    assert!((s32[3].unwrap() - scores[3].unwrap()).abs() < 1e-6);
}

#[test]
fn hard_form_scores_the_argmax_mask() {
    let gt = labels(30, 48, &[2, 4, 5]);
    let mut pred = gt.clone();
    pred.slice_mut(s![5..12, ..]).fill(4); // a false-positive band of contain
    pred[[20, 10]] = 0;
    let mut acc = WfbAccumulator::new();
    let scores = acc.add_labels(pred.view(), gt.view()).unwrap();
    for k in [2usize, 4, 5] {
        let map = pred.mapv(|v| if v as usize == k { 1.0 } else { 0.0 });
        assert_eq!(
            scores[k],
            wfb(map.view(), class_mask(&gt, k).view()).unwrap(),
            "class {k}"
        );
    }
    assert!(scores[4].unwrap() < 0.9);
    assert_eq!(scores[1], None);
}

/// Scores of both forms and both tensor layouts, in a pool of `threads`.
fn scores_with_threads(
    threads: usize,
    probs: &Array3<f64>,
    pred: &Array2<u8>,
    gt: &Array2<u8>,
) -> [ImageScores; 3] {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut acc = WfbAccumulator::new();
        let chw = probs.view().permuted_axes([2, 0, 1]).to_owned();
        [
            acc.add_probabilities(probs.view(), gt.view()).unwrap(),
            acc.add_probabilities(chw.view().permuted_axes([1, 2, 0]), gt.view())
                .unwrap(),
            acc.add_labels(pred.view(), gt.view()).unwrap(),
        ]
    })
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    // All six classes, so that two threads split them into groups.
    let gt = labels(36, 70, &[1, 2, 3, 4, 5, 6]);
    let probs = probabilities(&gt, 11);
    let mut pred = gt.clone();
    pred.slice_mut(s![2..6, ..]).fill(3);
    pred.slice_mut(s![20..24, 10..30]).fill(0); // misses parts of classes 1-3
    let one = scores_with_threads(1, &probs, &pred, &gt);
    let two = scores_with_threads(2, &probs, &pred, &gt);
    let three = scores_with_threads(3, &probs, &pred, &gt);
    assert_eq!(one, two);
    assert_eq!(one, three);
    // And each equals the single-map score, bit for bit.
    let [soft, chw, hard] = &one;
    for (k, ((&soft, &chw), &hard)) in soft.iter().zip(chw).zip(hard).enumerate().skip(1) {
        let mask = class_mask(&gt, k);
        let soft_map = probs.index_axis(Axis(2), k).to_owned();
        let hard_map = pred.mapv(|v| (v as usize == k) as u8 as f64);
        assert_eq!(
            soft,
            wfb(soft_map.view(), mask.view()).unwrap(),
            "class {k}"
        );
        assert_eq!(chw, soft);
        assert_eq!(
            hard,
            wfb(hard_map.view(), mask.view()).unwrap(),
            "class {k}"
        );
    }
    // The changed bands lower the hard scores of classes 1-3 only.
    assert!(one[2][3].unwrap() < 0.95);
    assert!(one[2][1].unwrap() < 1.0);
    assert_eq!(one[2][6], Some(1.0));
}

#[test]
fn a_bad_probability_is_reported_for_the_first_bad_class_whatever_the_threads() {
    let gt = labels(30, 70, &[1, 2, 3, 4, 5, 6]);
    let mut probs = probabilities(&gt, 3);
    // Bad values in classes 5 (early row) and 2 (later rows): class 2 is
    // reported, at its first bad pixel in row-major order.
    probs[[1, 3, 5]] = 1.5;
    probs[[20, 7, 2]] = f64::NAN;
    probs[[12, 9, 2]] = -0.5;
    for threads in [1, 2, 4] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        // Both layouts: channel-last, and (7, H, W) passed permuted.
        let chw = probs.view().permuted_axes([2, 0, 1]).to_owned();
        for view in [probs.view(), chw.view().permuted_axes([1, 2, 0])] {
            let mut acc = WfbAccumulator::new();
            let err = pool.install(|| acc.add_probabilities(view, gt.view()));
            assert!(
                matches!(
                    err,
                    Err(MetricsError::ValueOutOfRange {
                        row: 12,
                        col: 9,
                        value
                    }) if value == -0.5
                ),
                "{threads} threads: {err:?}"
            );
            assert_eq!(acc.count(Affordance::Grasp), 0);
        }
    }
}

#[test]
fn class_means_use_only_images_where_the_class_is_present() {
    // Image 1 has grasp and cut, image 2 only cut: grasp's score must be
    // image 1's alone (no leak from image 2), cut's the mean of both.
    let gt1 = labels(24, 40, &[1, 2]);
    let gt2 = labels(24, 40, &[2]);
    let mut pred1 = gt1.clone();
    pred1.slice_mut(s![6..10, ..]).fill(0);
    let pred2 = Array2::<u8>::zeros((24, 40)); // misses everything: cut 0
    let mut acc = WfbAccumulator::new();
    let a = acc.add_labels(pred1.view(), gt1.view()).unwrap();
    let b = acc.add_labels(pred2.view(), gt2.view()).unwrap();
    assert_eq!(b[2], Some(0.0));
    assert_eq!(acc.class_score(Affordance::Grasp), a[1]);
    assert_eq!(acc.count(Affordance::Grasp), 1);
    assert_eq!(acc.count(Affordance::Cut), 2);
    let cut = (a[2].unwrap() + 0.0) / 2.0;
    assert_eq!(acc.class_score(Affordance::Cut), Some(cut));
    assert_eq!(acc.class_score(Affordance::Scoop), None);
    let mean = (a[1].unwrap() + cut) / 2.0;
    assert!((acc.mean().unwrap() - mean).abs() < 1e-15);
    assert_eq!(acc.class_scores()[0], a[1]);
    assert_eq!(WfbAccumulator::new().mean(), None);
}

#[test]
fn bad_inputs_are_errors_and_accumulate_nothing() {
    let gt = labels(20, 30, &[1]);
    let mut acc = WfbAccumulator::new();
    let six = Array3::<f64>::zeros((20, 30, 6));
    assert!(matches!(
        acc.add_probabilities(six.view(), gt.view()),
        Err(MetricsError::ClassCount { actual: 6 })
    ));
    let small = Array3::<f64>::zeros((20, 29, 7));
    assert!(matches!(
        acc.add_probabilities(small.view(), gt.view()),
        Err(MetricsError::ShapeMismatch { .. })
    ));
    let mut bad_gt = gt.clone();
    bad_gt[[3, 4]] = 9;
    assert!(matches!(
        acc.add_labels(gt.view(), bad_gt.view()),
        Err(MetricsError::BadLabel {
            what: "ground truth",
            label: 9,
            row: 3,
            col: 4
        })
    ));
    assert!(matches!(
        acc.add_labels(bad_gt.view(), gt.view()),
        Err(MetricsError::BadLabel {
            what: "prediction",
            ..
        })
    ));
    let mut probs = probabilities(&gt, 1);
    probs[[10, 10, 1]] = f64::NAN;
    assert!(matches!(
        acc.add_probabilities(probs.view(), gt.view()),
        Err(MetricsError::ValueOutOfRange {
            row: 10,
            col: 10,
            ..
        })
    ));
    assert!(matches!(
        acc.add_labels(
            Array2::<u8>::zeros((0, 0)).view(),
            Array2::<u8>::zeros((0, 0)).view()
        ),
        Err(MetricsError::EmptyMap { .. })
    ));
    assert_eq!(acc.count(Affordance::Grasp), 0);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(60))]

    /// Random label images: every score equals wfb on contiguous copies and
    /// lies in [0, 1]; present classes are exactly those in the GT.
    #[test]
    fn random_images_agree_with_wfb(h in 1usize..20, w in 1usize..20, seed in any::<u64>()) {
        let mut state = seed | 1;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let gt = Array2::from_shape_fn((h, w), |_| (next() % 7) as u8);
        let pred = Array2::from_shape_fn((h, w), |_| (next() % 7) as u8);
        let probs = probabilities(&pred, next());
        let hard = WfbAccumulator::new().add_labels(pred.view(), gt.view()).unwrap();
        let soft = WfbAccumulator::new().add_probabilities(probs.view(), gt.view()).unwrap();
        for k in 1..7 {
            let present = gt.iter().any(|&l| l as usize == k);
            let mask = class_mask(&gt, k);
            let hard_map = pred.mapv(|v| (v as usize == k) as u8 as f64);
            let soft_map = probs.index_axis(Axis(2), k).to_owned();
            prop_assert_eq!(hard[k], if present { wfb(hard_map.view(), mask.view()).unwrap() } else { None });
            prop_assert_eq!(soft[k], if present { wfb(soft_map.view(), mask.view()).unwrap() } else { None });
            for q in [hard[k], soft[k]].into_iter().flatten() {
                prop_assert!((0.0..=1.0).contains(&q));
            }
        }
        prop_assert_eq!(hard[0], None);
    }
}
