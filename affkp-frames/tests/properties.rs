//! Invariants of the frame rules on random quadruplets (proptest):
//! orthonormal and right-handed frames that satisfy each rule's defining
//! relations, errors exactly for degenerate quadruplets (by an independent
//! acos-based check), equivariance under rigid transforms, symmetric swaps
//! as half turns, the preferred frame as the best ordering, and JSON round
//! trips.

use affkp_core::{Affordance, Keypoints};
use affkp_frames::{
    AffordanceFrame, FrameError, FrameTolerance, Preference, TIE_TOLERANCE, frame_from,
    natural_symmetry, preferred_frame,
};
use nalgebra::{Isometry3, Matrix3, Point3, Translation3, Unit, UnitQuaternion, Vector3};
use proptest::prelude::*;

/// (task-axis pair, second pair) 0-based, and the axis the second pair gives.
fn rule(a: Affordance) -> ((usize, usize), (usize, usize), usize) {
    match a {
        Affordance::Grasp => ((2, 3), (0, 1), 0),
        Affordance::Contain | Affordance::Scoop => ((2, 3), (0, 1), 2),
        _ => ((0, 1), (2, 3), 0),
    }
}

fn point() -> impl Strategy<Value = Point3<f64>> {
    (-0.3..0.3f64, -0.3..0.3f64, 0.2..1.5f64).prop_map(|(x, y, z)| Point3::new(x, y, z))
}

fn quad() -> impl Strategy<Value = Keypoints> {
    [point(), point(), point(), point()].prop_map(Keypoints::new)
}

fn affordance() -> impl Strategy<Value = Affordance> {
    prop::sample::select(Affordance::FOREGROUND.to_vec())
}

fn rigid() -> impl Strategy<Value = Isometry3<f64>> {
    (
        prop::array::uniform3(-1.0..1.0f64),
        -3.1..3.1f64,
        prop::array::uniform3(-2.0..2.0f64),
    )
        .prop_filter_map("axis too short", |(axis, angle, t)| {
            let axis = Unit::try_new(Vector3::from(axis), 1e-3)?;
            Some(Isometry3::from_parts(
                Translation3::from(Vector3::from(t)),
                UnitQuaternion::from_axis_angle(&axis, angle),
            ))
        })
}

/// How far the quadruplet is from the default tolerance's degeneracy
/// boundaries (negative: degenerate), computed with acos rather than the
/// library's sine: min over the pairs of (distance - 1 mm) / 1 mm and the
/// second pair's (angle - 1 deg) / 1 deg.
fn margin(a: Affordance, kp: &Keypoints) -> f64 {
    let p = kp.points();
    let ((ti, tj), (si, sj), _) = rule(a);
    let t = p[tj] - p[ti];
    let s = p[sj] - p[si];
    let tol = FrameTolerance::default();
    let dt = (t.norm() - tol.min_separation_m) / tol.min_separation_m;
    let ds = (s.norm() - tol.min_separation_m) / tol.min_separation_m;
    let cos = (t.dot(&s) / (t.norm() * s.norm())).abs().min(1.0);
    let da = (cos.acos() - tol.min_angle_rad) / tol.min_angle_rad;
    dt.min(ds).min(if dt > 0.0 && ds > 0.0 {
        da
    } else {
        f64::INFINITY
    })
}

fn assert_same(a: &AffordanceFrame, b: &AffordanceFrame, eps: f64) -> Result<(), TestCaseError> {
    prop_assert_eq!(a.affordance, b.affordance);
    prop_assert!(
        (a.origin() - b.origin()).norm() < eps,
        "origin {} vs {}",
        a.origin(),
        b.origin()
    );
    prop_assert!((a.rotation_matrix() - b.rotation_matrix()).amax() < eps);
    let close = |x: Option<f64>, y: Option<f64>| match (x, y) {
        (Some(x), Some(y)) => (x - y).abs() < eps,
        (None, None) => true,
        _ => false,
    };
    prop_assert!(close(a.width_m, b.width_m));
    let pt = |p: Option<Point3<f64>>, q: Option<Point3<f64>>| match (p, q) {
        (Some(p), Some(q)) => (p - q).norm() < eps,
        (None, None) => true,
        _ => false,
    };
    prop_assert!(pt(a.contact, b.contact));
    prop_assert!(pt(a.opening_center, b.opening_center));
    prop_assert!(pt(
        a.direction.map(|d| Point3::from(d.into_inner())),
        b.direction.map(|d| Point3::from(d.into_inner()))
    ));
    prop_assert!(close(
        a.opening_size_m.map(|s| s[0]),
        b.opening_size_m.map(|s| s[0])
    ));
    prop_assert!(close(
        a.opening_size_m.map(|s| s[1]),
        b.opening_size_m.map(|s| s[1])
    ));
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn frames_are_orthonormal_right_handed_and_follow_the_rule(a in affordance(), kp in quad()) {
        let m = margin(a, &kp);
        prop_assume!(m.abs() > 1e-6);
        let result = frame_from(a, &kp);
        if m < 0.0 {
            prop_assert!(matches!(
                result,
                Err(FrameError::CoincidentKeypoints { .. } | FrameError::ParallelToAxis { .. })
            ), "degenerate quadruplet accepted: {result:?}");
            return Ok(());
        }
        let f = result.map_err(|e| TestCaseError::fail(format!("{e}")))?;
        let r = f.rotation_matrix();
        prop_assert!((r.transpose() * r - Matrix3::identity()).amax() < 1e-12);
        prop_assert!((r.determinant() - 1.0).abs() < 1e-12);

        let p = kp.points();
        let ((ti, tj), (si, sj), second) = rule(a);
        // The task axis is y = normalize(kp_b - kp_a).
        let y = (p[tj] - p[ti]).normalize();
        prop_assert!((f.y_axis().into_inner() - y).norm() < 1e-12);
        // The Gram-Schmidt axis lies in span(y, d), orthogonal to y, on d's side.
        let d = p[sj] - p[si];
        let g = r.column(second).into_owned();
        prop_assert!(g.dot(&y).abs() < 1e-12);
        prop_assert!(g.dot(&d) > 0.0);
        prop_assert!(g.dot(&y.cross(&d)).abs() < 1e-9 * d.norm());
        // Origin: quadruplet mean, or the kp3/kp4 midpoint for wrap-grasp.
        let origin = if a == Affordance::WrapGrasp {
            Point3::from((p[2].coords + p[3].coords) / 2.0)
        } else {
            Point3::from(p.iter().map(|q| q.coords).sum::<Vector3<f64>>() / 4.0)
        };
        prop_assert!((f.origin() - origin).norm() < 1e-12);
        // The JSON rotation rows hold the axes as columns.
        let rows = f.rotation_rows();
        for c in 0..3 {
            for (row, rr) in rows.iter().enumerate() {
                prop_assert_eq!(rr[c], r[(row, c)]);
            }
        }
    }

    #[test]
    fn frames_commute_with_rigid_transforms(a in affordance(), kp in quad(), t in rigid()) {
        prop_assume!(margin(a, &kp) > 1e-3);
        let f = frame_from(a, &kp).unwrap();
        let moved = frame_from(a, &kp.transformed(&t)).unwrap();
        assert_same(&moved, &f.transformed(&t), 1e-9)?;
        // And back again.
        assert_same(&moved.transformed(&t.inverse()), &f, 1e-9)?;
    }

    #[test]
    fn preferred_frames_commute_with_rigid_transforms(a in affordance(), kp in quad(), t in rigid()) {
        prop_assume!(margin(a, &kp) > 1e-3);
        let sym = natural_symmetry(a);
        let tol = FrameTolerance::default();
        let camera = Preference::default();
        let f = preferred_frame(a, &kp, sym, &camera, &tol).unwrap();
        // Skip near-ties, where rounding may pick either ordering.
        let scores: Vec<f64> = sym.variants(&kp).map(|v| camera.score(&frame_from(a, &v).unwrap())).collect();
        let best = scores.iter().cloned().fold(f64::MIN, f64::max);
        let scale = (f.origin() - Point3::origin()).norm();
        prop_assume!(scores.iter().all(|s| best - s < 1e-12 * scale || best - s > 1e-6 * scale));
        let seen_from_base = Preference::TowardPoint(t * Point3::origin());
        let moved = preferred_frame(a, &kp.transformed(&t), sym, &seen_from_base, &tol).unwrap();
        assert_same(&moved, &f.transformed(&t), 1e-9)?;
    }

    #[test]
    fn the_preferred_frame_is_the_best_ordering(a in affordance(), kp in quad(), dir in prop::array::uniform3(-1.0..1.0f64)) {
        prop_assume!(margin(a, &kp) > 1e-3);
        prop_assume!(Vector3::from(dir).norm() > 1e-3);
        let sym = natural_symmetry(a);
        let pref = Preference::AlongDirection(Vector3::from(dir));
        let best = preferred_frame(a, &kp, sym, &pref, &FrameTolerance::default()).unwrap();
        let frames: Vec<AffordanceFrame> = sym.variants(&kp).map(|v| frame_from(a, &v).unwrap()).collect();
        prop_assert!(frames.contains(&best));
        for f in &frames {
            let tie = TIE_TOLERANCE * Vector3::from(dir).norm();
            prop_assert!(pref.score(&best) >= pref.score(f) - tie);
        }
        // The approach axis never points away from the preference when a
        // swap could turn it (every natural symmetry but cut's and pound's).
        if frames.len() > 1 {
            prop_assert!(pref.score(&best) >= 0.0);
        }
    }

    #[test]
    fn swapping_a_pair_is_a_half_turn(a in affordance(), kp in quad(), s12 in any::<bool>(), s34 in any::<bool>()) {
        prop_assume!(margin(a, &kp) > 1e-3);
        let f = frame_from(a, &kp).unwrap();
        let g = frame_from(a, &kp.swapped(s12, s34)).unwrap();
        prop_assert!((f.origin() - g.origin()).norm() < 1e-12);
        // R_f^T R_g is diagonal with entries +-1 and determinant +1.
        let d = f.rotation_matrix().transpose() * g.rotation_matrix();
        for r in 0..3 {
            for c in 0..3 {
                let expected_abs = if r == c { 1.0 } else { 0.0 };
                prop_assert!((d[(r, c)].abs() - expected_abs).abs() < 1e-9, "{d}");
            }
        }
        prop_assert!((d.determinant() - 1.0).abs() < 1e-9);
        prop_assert_eq!(s12 || s34, (d - Matrix3::identity()).amax() > 1.0);
    }

    #[test]
    fn json_round_trips(a in affordance(), kp in quad(), t in rigid()) {
        prop_assume!(margin(a, &kp) > 1e-3);
        let f = frame_from(a, &kp).unwrap().transformed(&t);
        let json = serde_json::to_string(&f).unwrap();
        let back: AffordanceFrame = serde_json::from_str(&json).unwrap();
        assert_same(&back, &f, 1e-14)?;
    }
}
