//! WFb against reference values, hand-computed cases and invariants; the
//! feature transform against a brute-force search.

use affkp_metrics::{MetricsError, feature_transform, wfb};
use ndarray::{Array2, s};
use proptest::prelude::*;

#[derive(serde::Deserialize)]
struct Fixtures {
    cases: Vec<Case>,
}

#[derive(serde::Deserialize)]
struct Case {
    name: String,
    rows: usize,
    cols: usize,
    gt: Vec<String>,
    pred_u8: Vec<u8>,
    wfb: f64,
    alt_tie_wfb: f64,
}

/// Values computed by `tests/fixtures/make_wfb_fixtures.py` (PySODMetrics'
/// port of WFb.m on scipy 1.17); inputs are u8 so both sides see the same bits.
#[test]
fn matches_reference_values_to_1e_9() {
    let text = include_str!("fixtures/wfb_cases.json");
    let fixtures: Fixtures = serde_json::from_str(text).unwrap();
    assert!(fixtures.cases.len() >= 8);
    let mut tie_sensitive = 0;
    for case in &fixtures.cases {
        let gt = Array2::from_shape_fn((case.rows, case.cols), |(r, c)| {
            case.gt[r].as_bytes()[c] == b'1'
        });
        let pred = Array2::from_shape_vec((case.rows, case.cols), case.pred_u8.clone()).unwrap();
        let got = wfb(pred.view(), gt.view()).unwrap().unwrap();
        assert!(
            (got - case.wfb).abs() < 1e-9,
            "{}: {got} vs reference {}",
            case.name,
            case.wfb
        );
        if (case.wfb - case.alt_tie_wfb).abs() > 1e-6 {
            tie_sensitive += 1;
        }
    }
    // Several cases score differently under the opposite tie rule, so the
    // comparison above does check the tie rule.
    assert!(tie_sensitive >= 3);
}

fn square_gt(
    rows: usize,
    cols: usize,
    r: std::ops::Range<usize>,
    c: std::ops::Range<usize>,
) -> Array2<bool> {
    let mut gt = Array2::from_elem((rows, cols), false);
    gt.slice_mut(s![r, c]).fill(true);
    gt
}

#[test]
fn fg_equal_to_gt_scores_exactly_one() {
    let gt = square_gt(30, 40, 7..19, 10..31);
    let fg = gt.mapv(|g| g as u8 as f64);
    assert_eq!(wfb(fg.view(), gt.view()).unwrap(), Some(1.0));
    let fg8 = gt.mapv(|g| if g { 255u8 } else { 0 });
    assert_eq!(wfb(fg8.view(), gt.view()).unwrap(), Some(1.0));
}

#[test]
fn zero_fg_with_interior_gt_scores_zero() {
    // GT at least 3 pixels from every border: EA = E = 1 on GT, so R = 0.
    let gt = square_gt(20, 20, 3..17, 3..17);
    let fg = Array2::<f64>::zeros((20, 20));
    assert_eq!(wfb(fg.view(), gt.view()).unwrap(), Some(0.0));
}

#[test]
fn zero_fg_with_corner_gt_scores_above_zero() {
    // Zero padding lowers EA below E = 1 near the corner; the value is the
    // reference's (fixture "corner_square_zero_fg": 6x6 square, 24x32 image).
    let gt = square_gt(24, 32, 0..6, 0..6);
    let fg = Array2::<f64>::zeros((24, 32));
    let q = wfb(fg.view(), gt.view()).unwrap().unwrap();
    assert!((q - 0.40711903956313084).abs() < 1e-12, "{q}");
    // Hand check of a one-pixel GT in the corner: Et = 1 everywhere (every
    // pixel copies the GT pixel's E = 1), so EA there is the kernel mass
    // inside the image, (g[3] + .. + g[6])^2; Ew = EA on GT, FPw = 0 (FG = 0),
    // so R = 1 - EA, P = 1 and Q = 2R / (1 + R).
    let gt1 = square_gt(10, 10, 0..1, 0..1);
    let g = affkp_metrics::gaussian_kernel_1d();
    let inside: f64 = g[3..].iter().sum::<f64>().powi(2);
    let q1 = wfb(Array2::<f64>::zeros((10, 10)).view(), gt1.view())
        .unwrap()
        .unwrap();
    let r = 1.0 - inside;
    assert!(
        (q1 - 2.0 * r / (1.0 + r)).abs() < 1e-12,
        "{q1} vs {}",
        2.0 * r / (1.0 + r)
    );
}

#[test]
fn empty_gt_is_not_scored() {
    let gt = Array2::from_elem((5, 6), false);
    let fg = Array2::from_elem((5, 6), 0.3f32);
    assert_eq!(wfb(fg.view(), gt.view()).unwrap(), None);
}

#[test]
fn bad_inputs_are_errors() {
    let gt = square_gt(6, 6, 1..3, 1..3);
    let mut fg = Array2::from_elem((6, 6), 0.2f32);
    fg[[5, 0]] = f32::INFINITY;
    assert!(matches!(
        wfb(fg.view(), gt.view()),
        Err(MetricsError::ValueOutOfRange { row: 5, col: 0, .. })
    ));
    fg[[5, 0]] = -0.01;
    assert!(matches!(
        wfb(fg.view(), gt.view()),
        Err(MetricsError::ValueOutOfRange { .. })
    ));
    assert!(matches!(
        wfb(Array2::<u8>::zeros((6, 7)).view(), gt.view()),
        Err(MetricsError::ShapeMismatch { .. })
    ));
}

/// Brute force: nearest feature by squared distance; ties to the lowest
/// column, then the lowest row (scipy's rule, see `affkp_metrics::edt` docs).
fn brute_nearest(mask: &Array2<bool>, r: usize, c: usize) -> ((usize, usize), u64) {
    let mut best: Option<(u64, usize, usize)> = None;
    for ((fr, fc), &m) in mask.indexed_iter() {
        if !m {
            continue;
        }
        let d2 = ((fr as i64 - r as i64).pow(2) + (fc as i64 - c as i64).pow(2)) as u64;
        let key = (d2, fc, fr);
        if best.is_none_or(|b| key < b) {
            best = Some(key);
        }
    }
    let (d2, fc, fr) = best.unwrap();
    ((fr, fc), d2)
}

fn check_against_brute_force(mask: &Array2<bool>) -> Result<(), TestCaseError> {
    let ft = feature_transform(mask.view());
    if !mask.iter().any(|&m| m) {
        prop_assert!(ft.is_none());
        return Ok(());
    }
    let ft = ft.unwrap();
    for ((r, c), _) in mask.indexed_iter() {
        let (nearest, d2) = brute_nearest(mask, r, c);
        prop_assert_eq!(ft.nearest(r, c), Some(nearest), "pixel ({}, {})", r, c);
        prop_assert_eq!(ft.squared_distance(r, c), Some(d2));
    }
    Ok(())
}

fn mask_strategy() -> impl Strategy<Value = Array2<bool>> {
    (1usize..14, 1usize..14, 0.0f64..0.5, any::<u64>(), 0u8..4).prop_map(|(h, w, p, seed, sym)| {
        let mut state = seed | 1;
        let mut m = Array2::from_shape_fn((h, w), |_| {
            // xorshift64: a cheap deterministic stream per case.
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            ((state >> 11) as f64 / (1u64 << 53) as f64) < p
        });
        // Mirror symmetry forces many equidistant features.
        if sym & 1 == 1 {
            let f = m.slice(s![..;-1, ..]).to_owned();
            m.zip_mut_with(&f, |a, &b| *a |= b);
        }
        if sym & 2 == 2 {
            let f = m.slice(s![.., ..;-1]).to_owned();
            m.zip_mut_with(&f, |a, &b| *a |= b);
        }
        m
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn feature_transform_matches_brute_force(mask in mask_strategy()) {
        check_against_brute_force(&mask)?;
    }

    #[test]
    fn wfb_is_bounded(mask in mask_strategy(), seed in any::<u64>()) {
        let mut state = seed | 1;
        let fg = mask.mapv(|_| {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        });
        match wfb(fg.view(), mask.view()).unwrap() {
            None => prop_assert!(!mask.iter().any(|&m| m)),
            Some(q) => prop_assert!((0.0..=1.0).contains(&q), "wfb {}", q),
        }
    }
}

#[test]
fn lattice_and_diagonal_ties_match_brute_force() {
    let lattice = Array2::from_shape_fn((11, 13), |(r, c)| {
        r % 2 == 0 && c % 2 == 0 && r > 1 && c < 11
    });
    check_against_brute_force(&lattice).unwrap();
    let diag = Array2::from_shape_fn((12, 12), |(r, c)| r == c || r + c == 11);
    check_against_brute_force(&diag).unwrap();
    let two = Array2::from_shape_fn((9, 40), |(r, c)| (r, c) == (0, 0) || (r, c) == (8, 39));
    check_against_brute_force(&two).unwrap();
}

/// WFb.m written out literally on full-size arrays: brute-force nearest GT
/// pixel (scipy's tie rule), direct 49-tap zero-padded correlation, the
/// weight formula evaluated per pixel.
fn reference_wfb(fg: &Array2<f64>, gt: &Array2<bool>) -> Option<f64> {
    let (h, w) = gt.dim();
    let n_gt = gt.iter().filter(|&&g| g).count();
    if n_gt == 0 {
        return None;
    }
    let e = Array2::from_shape_fn((h, w), |(r, c)| {
        (fg[[r, c]] - if gt[[r, c]] { 1.0 } else { 0.0 }).abs()
    });
    let mut et = e.clone();
    let mut dst = Array2::<f64>::zeros((h, w));
    for ((r, c), &g) in gt.indexed_iter() {
        if !g {
            let ((fr, fc), d2) = brute_nearest(gt, r, c);
            et[[r, c]] = e[[fr, fc]];
            dst[[r, c]] = (d2 as f64).sqrt();
        }
    }
    let mut k = [[0.0; 7]; 7];
    let mut sum = 0.0;
    for (i, row) in k.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            let (x, y) = (i as f64 - 3.0, j as f64 - 3.0);
            *v = (-(x * x + y * y) / 50.0).exp();
            sum += *v;
        }
    }
    let ea = Array2::from_shape_fn((h, w), |(r, c)| {
        let mut acc = 0.0;
        for (i, row) in k.iter().enumerate() {
            for (j, kv) in row.iter().enumerate() {
                let (rr, cc) = (r as isize + i as isize - 3, c as isize + j as isize - 3);
                if rr >= 0 && cc >= 0 && (rr as usize) < h && (cc as usize) < w {
                    acc += kv / sum * et[[rr as usize, cc as usize]];
                }
            }
        }
        acc
    });
    let alpha = 0.5f64.ln() / 5.0;
    let (mut sum_gt, mut fp_w) = (0.0, 0.0);
    for ((r, c), &g) in gt.indexed_iter() {
        if g {
            sum_gt += if ea[[r, c]] < e[[r, c]] {
                ea[[r, c]]
            } else {
                e[[r, c]]
            };
        } else {
            fp_w += e[[r, c]] * (2.0 - (alpha * dst[[r, c]]).exp());
        }
    }
    let eps = f64::EPSILON;
    let tp_w = n_gt as f64 - sum_gt;
    let rec = 1.0 - sum_gt / n_gt as f64;
    let prec = tp_w / (eps + tp_w + fp_w);
    Some(2.0 * rec * prec / (eps + rec + prec))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(150))]

    /// The fused two-sweep implementation against the literal one, on maps
    /// with many exact zeros (rows the evaluator may skip) and without.
    #[test]
    fn fused_equals_literal_wfb(mask in mask_strategy(), seed in any::<u64>(), zeros in 0.0f64..0.9) {
        let mut state = seed | 1;
        let mut next = || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let fg = mask.mapv(|g| {
            let v = next();
            if v < zeros { if g { 1.0 } else { 0.0 } } else { next() }
        });
        let got = wfb(fg.view(), mask.view()).unwrap();
        let want = reference_wfb(&fg, &mask);
        match (got, want) {
            (None, None) => {}
            (Some(a), Some(b)) => prop_assert!((a - b).abs() < 1e-12, "{} vs {}", a, b),
            other => prop_assert!(false, "{:?}", other),
        }
    }
}

#[test]
fn gt_covering_the_whole_image_and_one_column_match_the_literal_reference() {
    // No background at all: FPw = 0 and EA < E only near the border.
    let full = Array2::from_elem((9, 13), true);
    let fg = Array2::from_shape_fn((9, 13), |(r, c)| ((r * 5 + c * 3) % 11) as f64 / 10.0);
    let got = wfb(fg.view(), full.view()).unwrap().unwrap();
    assert!((got - reference_wfb(&fg, &full).unwrap()).abs() < 1e-12);
    // A single GT column: every background pixel's nearest GT pixel is in it.
    let col = Array2::from_shape_fn((15, 11), |(_, c)| c == 4);
    let got = wfb(
        fg.slice(s![..9, ..11]).to_owned().view(),
        col.slice(s![..9, ..]).view(),
    )
    .unwrap()
    .unwrap();
    let want = reference_wfb(
        &fg.slice(s![..9, ..11]).to_owned(),
        &col.slice(s![..9, ..]).to_owned(),
    )
    .unwrap();
    assert!((got - want).abs() < 1e-12);
}

#[test]
fn distances_beyond_the_weight_saturation_match_the_literal_reference() {
    // B = 2 - exp(alpha * d) rounds to 2.0 from d ~ 265 on; a wide image
    // with GT only at its left end has background pixels on both sides of
    // that point, in rows with and without GT.
    let (h, w) = (12, 620);
    let gt = Array2::from_shape_fn((h, w), |(r, c)| {
        (3..7).contains(&r) && (2..5).contains(&c) || (r, c) == (9, 0)
    });
    let mut state = 0x2545_F491_4F6C_DD1Du64;
    let fg = Array2::from_shape_fn((h, w), |(r, c)| {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        let v = (state >> 11) as f64 / (1u64 << 53) as f64;
        // Exact zeros in some rows, so that the evaluator skips them.
        if r == 1 && c > 100 { 0.0 } else { v }
    });
    let got = wfb(fg.view(), gt.view()).unwrap().unwrap();
    let want = reference_wfb(&fg, &gt).unwrap();
    assert!((got - want).abs() < 1e-12, "{got} vs {want}");
    // The far background dominates FPw here, so the score is low.
    assert!(got < 0.05, "{got}");
}
