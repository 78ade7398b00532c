//! The frame JSON form shared with `affkp plan`: field names, extras per
//! affordance, row-major rotation, unknown fields, and bad documents.

use affkp_core::{Affordance, Keypoints};
use affkp_frames::{AffordanceFrame, frame_from};
use serde_json::{Value, json};

fn quad() -> Keypoints {
    Keypoints::from_arrays([
        [-0.05, 0.0, 0.5],
        [0.05, 0.0, 0.5],
        [0.0, -0.02, 0.5],
        [0.0, 0.02, 0.5],
    ])
}

#[test]
fn field_names_and_extras_per_affordance() {
    let expected: [(Affordance, &[&str]); 6] = [
        (Affordance::Grasp, &["width_m"]),
        (Affordance::Cut, &["contact", "direction"]),
        (Affordance::Scoop, &["opening_center", "opening_size_m"]),
        (Affordance::Contain, &["opening_center", "opening_size_m"]),
        (Affordance::Pound, &["contact", "direction"]),
        (Affordance::WrapGrasp, &["width_m"]),
    ];
    for (a, extras) in expected {
        let v = serde_json::to_value(frame_from(a, &quad()).unwrap()).unwrap();
        let obj = v.as_object().unwrap();
        let mut keys: Vec<&str> = obj.keys().map(String::as_str).collect();
        keys.sort_unstable();
        let mut want = vec!["affordance", "origin", "rotation", "quaternion"];
        want.extend_from_slice(extras);
        want.sort_unstable();
        assert_eq!(keys, want, "{a}");
        assert_eq!(v["affordance"], a.name());
    }
}

#[test]
fn values_of_a_grasp_frame() {
    // y = kp3 -> kp4 = (0,1,0), x = (1,0,0), z = (0,0,1): identity rotation.
    let v = serde_json::to_value(frame_from(Affordance::Grasp, &quad()).unwrap()).unwrap();
    assert_eq!(v["origin"], json!([0.0, 0.0, 0.5]));
    assert_eq!(
        v["rotation"],
        json!([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    );
    assert_eq!(v["quaternion"], json!([0.0, 0.0, 0.0, 1.0]));
    assert_eq!(v["width_m"], json!(0.04));

    // Wrap-grasp on the same points: y = kp1 -> kp2 = (1,0,0),
    // x = kp3 -> kp4 = (0,1,0), z = (0,1,0) × (1,0,0) = (0,0,-1); the rows of
    // R = [x y z] are [0,1,0], [1,0,0], [0,0,-1].
    let w = serde_json::to_value(frame_from(Affordance::WrapGrasp, &quad()).unwrap()).unwrap();
    let rows: Vec<Vec<f64>> = serde_json::from_value(w["rotation"].clone()).unwrap();
    let expected = [[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]];
    for r in 0..3 {
        for c in 0..3 {
            assert!((rows[r][c] - expected[r][c]).abs() < 1e-15, "{rows:?}");
        }
    }
    // A half turn about (1,1,0)/sqrt2: q = (sqrt2/2, sqrt2/2, 0, 0) up to sign.
    let q: Vec<f64> = serde_json::from_value(w["quaternion"].clone()).unwrap();
    let h = std::f64::consts::FRAC_1_SQRT_2;
    let sign = q[0].signum();
    for (got, want) in q.iter().zip([h, h, 0.0, 0.0]) {
        assert!((got * sign - want).abs() < 1e-15, "{q:?}");
    }
    assert_eq!(w["width_m"], json!(0.1));
}

#[test]
fn reading_ignores_unknown_fields_and_accepts_either_rotation_form() {
    let base = json!({
        "affordance": "cut",
        "origin": [0.1, 0.2, 0.3],
        "rotation": [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]],
        "quaternion": [0.0, 0.0, std::f64::consts::FRAC_1_SQRT_2, std::f64::consts::FRAC_1_SQRT_2],
        "contact": [0.1, 0.25, 0.3],
        "direction": [0.0, 2.0, 0.0],
        "score": 0.7,
        "note": {"anything": true}
    });
    let f: AffordanceFrame = serde_json::from_value(base.clone()).unwrap();
    assert_eq!(f.affordance, Affordance::Cut);
    // x axis = first column = (0,1,0).
    assert!((f.x_axis().into_inner() - nalgebra::Vector3::y()).norm() < 1e-12);
    // The direction is renormalised.
    assert!((f.direction.unwrap().y - 1.0).abs() < 1e-15);
    assert_eq!(f.width_m, None);

    for drop in ["rotation", "quaternion"] {
        let mut v = base.clone();
        v.as_object_mut().unwrap().remove(drop);
        let g: AffordanceFrame = serde_json::from_value(v).unwrap();
        assert!(
            g.pose.rotation.angle_to(&f.pose.rotation) < 1e-12,
            "without {drop}"
        );
    }
}

fn with(mut v: Value, key: &str, value: Value) -> Value {
    v[key] = value;
    v
}

#[test]
fn bad_documents_are_rejected() {
    let base = json!({
        "affordance": "grasp",
        "origin": [0.0, 0.0, 0.5],
        "rotation": [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        "quaternion": [0.0, 0.0, 0.0, 1.0],
        "width_m": 0.03
    });
    serde_json::from_value::<AffordanceFrame>(base.clone()).unwrap();
    let mut neither = base.clone();
    neither.as_object_mut().unwrap().remove("rotation");
    neither.as_object_mut().unwrap().remove("quaternion");
    let cases = [
        ("no rotation at all", neither),
        (
            "unknown affordance",
            with(base.clone(), "affordance", json!("hold")),
        ),
        (
            "reflection",
            with(
                base.clone(),
                "rotation",
                json!([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]]),
            ),
        ),
        (
            "scaled",
            with(
                base.clone(),
                "rotation",
                json!([[2.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]),
            ),
        ),
        (
            "rotation and quaternion disagree",
            with(base.clone(), "quaternion", json!([1.0, 0.0, 0.0, 0.0])),
        ),
        (
            "quaternion not unit",
            with(base.clone(), "quaternion", json!([0.0, 0.0, 0.0, 2.0])),
        ),
        (
            "negative width",
            with(base.clone(), "width_m", json!(-0.01)),
        ),
        (
            "zero direction",
            with(base.clone(), "direction", json!([0.0, 0.0, 0.0])),
        ),
        (
            "short origin",
            with(base.clone(), "origin", json!([0.0, 0.0])),
        ),
        (
            "negative size",
            with(base.clone(), "opening_size_m", json!([0.1, -0.1])),
        ),
    ];
    for (name, doc) in cases {
        assert!(
            serde_json::from_value::<AffordanceFrame>(doc).is_err(),
            "{name} was accepted"
        );
    }
}
