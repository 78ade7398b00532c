//! `affkp vote` on .npy files written to a temporary directory.

use std::path::Path;
use std::process::{Command, Output};

use ndarray::{Array1, Array2, Array3};
use ndarray_npy::write_npy;
use serde_json::Value;

const KP: [[f64; 3]; 4] = [
    [0.0, 0.0, 0.5],
    [0.1, 0.0, 0.5],
    [0.05, 0.01, 0.5],
    [0.05, -0.01, 0.5],
];

/// 40 grasp points on a line and 10 background points; every grasp point's
/// offsets point exactly at `KP` (offset = kp - point).
fn write_scene(dir: &Path) {
    let n = 50;
    let points = Array2::from_shape_fn((n, 3), |(i, a)| match a {
        0 => i as f64 * 0.001,
        1 => 0.0,
        _ => 0.5,
    });
    let offsets = Array3::from_shape_fn((n, 4, 3), |(i, j, a)| KP[j][a] - points[[i, a]]);
    let labels = Array1::from_shape_fn(n, |i| if i < 40 { 1u8 } else { 0 });
    let probs = Array2::from_shape_fn((n, 7), |(i, c)| {
        if c == labels[i] as usize {
            0.9f32
        } else {
            0.1 / 6.0
        }
    });
    write_npy(dir.join("points.npy"), &points).unwrap();
    write_npy(dir.join("offsets.npy"), &offsets.mapv(|v| v as f32)).unwrap();
    write_npy(dir.join("labels.npy"), &labels).unwrap();
    write_npy(dir.join("probs.npy"), &probs).unwrap();
}

fn vote(dir: &Path, probs: &str, extra: &[&str]) -> Output {
    let p = |f: &str| dir.join(f).to_str().unwrap().to_owned();
    let mut args = vec![
        "vote".to_owned(),
        "--points".to_owned(),
        p("points.npy"),
        "--probs".to_owned(),
        p(probs),
        "--offsets".to_owned(),
        p("offsets.npy"),
    ];
    args.extend(extra.iter().map(|s| s.to_string()));
    Command::new(env!("CARGO_BIN_EXE_affkp"))
        .args(&args)
        .output()
        .unwrap()
}

fn regions(o: &Output) -> Vec<Value> {
    assert!(
        o.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice::<Value>(&o.stdout)
        .unwrap()
        .as_array()
        .unwrap()
        .clone()
}

#[test]
fn probabilities_or_labels_give_the_planted_region() {
    let dir = tempfile::tempdir().unwrap();
    write_scene(dir.path());
    for probs in ["probs.npy", "labels.npy"] {
        let r = regions(&vote(dir.path(), probs, &[]));
        assert_eq!(r.len(), 1, "{probs}");
        assert_eq!(r[0]["affordance"], "grasp");
        assert_eq!(r[0]["points"], 40);
        assert_eq!(r[0]["score"], 1.0);
        assert!(r[0].get("members").is_none());
        for j in 0..4 {
            for a in 0..3 {
                let got = r[0]["keypoints"][j][a].as_f64().unwrap();
                // float32 offsets: within a float32 rounding of the truth.
                assert!((got - KP[j][a]).abs() < 1e-6, "kp{} axis {a}: {got}", j + 1);
            }
        }
    }
    let r = regions(&vote(dir.path(), "labels.npy", &["--members"]));
    let members: Vec<u64> = r[0]["members"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m.as_u64().unwrap())
        .collect();
    assert_eq!(members, (0..40).collect::<Vec<u64>>());
}

#[test]
fn config_file_is_read() {
    let dir = tempfile::tempdir().unwrap();
    write_scene(dir.path());
    let config = dir.path().join("vote.json");
    std::fs::write(&config, r#"{"min_points": 41}"#).unwrap();
    let r = regions(&vote(
        dir.path(),
        "labels.npy",
        &["--config", config.to_str().unwrap()],
    ));
    assert!(r.is_empty());
    std::fs::write(&config, r#"{"min_pointz": 41}"#).unwrap();
    let o = vote(
        dir.path(),
        "labels.npy",
        &["--config", config.to_str().unwrap()],
    );
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("vote.json"));
}

#[test]
fn bad_input_exits_non_zero() {
    let dir = tempfile::tempdir().unwrap();
    write_scene(dir.path());
    // Offsets for 49 points where 50 are given.
    write_npy(
        dir.path().join("short.npy"),
        &Array3::<f64>::zeros((49, 4, 3)),
    )
    .unwrap();
    let p = |f: &str| dir.path().join(f).to_str().unwrap().to_owned();
    let o = Command::new(env!("CARGO_BIN_EXE_affkp"))
        .args([
            "vote",
            "--points",
            &p("points.npy"),
            "--probs",
            &p("labels.npy"),
            "--offsets",
            &p("short.npy"),
        ])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("offsets"));
    // Probabilities with 6 classes.
    write_npy(dir.path().join("six.npy"), &Array2::<f64>::zeros((50, 6))).unwrap();
    let o = vote(dir.path(), "six.npy", &[]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("probabilities"));
    // A label above 6.
    let mut labels = Array1::<u8>::zeros(50);
    labels[3] = 9;
    write_npy(dir.path().join("bad_labels.npy"), &labels).unwrap();
    assert!(!vote(dir.path(), "bad_labels.npy", &[]).status.success());
}
