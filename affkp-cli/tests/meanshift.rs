//! `affkp meanshift` on .npy files written to a temporary directory; the
//! expected clusters are the hand-checked scikit-learn cases of affkp-vote.

use std::path::Path;
use std::process::{Command, Output};

use ndarray::{Array2, array};
use ndarray_npy::write_npy;
use serde_json::{Value, json};

fn affkp(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_affkp"))
        .args(args)
        .output()
        .unwrap()
}

fn json_out(o: &Output) -> Value {
    assert!(
        o.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&o.stdout).unwrap()
}

fn meanshift(path: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["meanshift", "--points", path.to_str().unwrap()];
    args.extend_from_slice(extra);
    affkp(&args)
}

#[test]
fn bin_seeding_rounds_half_to_even_and_cluster_all_both_ways() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("votes.npy");
    // Keys 0, 2, 2: seeds 0 and 2, converging to 1.0 and 2.0 (strength 2
    // each); 2.0 sorts first and suppresses 1.0.
    write_npy(
        &path,
        &array![[0.5, 0.0, 0.0], [1.5, 0.0, 0.0], [2.5, 0.0, 0.0]],
    )
    .unwrap();
    let out = json_out(&meanshift(&path, &["--bandwidth", "1", "--bin-seeding"]));
    assert_eq!(out["centers"], json!([[2.0, 0.0, 0.0]]));
    assert_eq!(out["counts"], json!([2]));
    assert_eq!(out["labels"], json!([0, 0, 0]));
    let out = json_out(&meanshift(
        &path,
        &["--bandwidth", "1", "--bin-seeding", "--no-cluster-all"],
    ));
    assert_eq!(out["labels"], json!([-1, 0, 0]));
    assert_eq!(out["sizes"], json!([2]));
    // Without bin seeding every point seeds: the middle one sees all three.
    let out = json_out(&meanshift(&path, &["--bandwidth", "1"]));
    assert_eq!(out["centers"], json!([[1.5, 0.0, 0.0]]));
    assert_eq!(out["counts"], json!([3]));
}

#[test]
fn float32_input_and_strength_order() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("votes32.npy");
    let xs = [1.0f32, 2.0, 1.5, 8.0, 8.5, 20.0];
    let a = Array2::from_shape_fn((6, 3), |(i, k)| if k == 0 { xs[i] } else { 0.0 });
    write_npy(&path, &a).unwrap();
    let out = json_out(&meanshift(&path, &["--bandwidth", "1", "--bin-seeding"]));
    assert_eq!(
        out["centers"],
        json!([[1.5, 0.0, 0.0], [8.25, 0.0, 0.0], [20.0, 0.0, 0.0]])
    );
    assert_eq!(out["counts"], json!([3, 2, 1]));
    assert_eq!(out["labels"], json!([0, 0, 0, 1, 1, 2]));
    // The Gaussian kernel finds the same three groups here.
    let out = json_out(&meanshift(
        &path,
        &[
            "--bandwidth",
            "1",
            "--kernel",
            "gaussian",
            "--max-iter",
            "50",
        ],
    ));
    assert_eq!(out["labels"], json!([0, 0, 0, 1, 1, 2]));
}

#[test]
fn bad_input_exits_non_zero() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("missing.npy");
    let o = meanshift(&missing, &["--bandwidth", "1"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("missing.npy"));

    let bytes = dir.path().join("bytes.npy");
    write_npy(&bytes, &Array2::<u8>::zeros((4, 3))).unwrap();
    let o = meanshift(&bytes, &["--bandwidth", "1"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("dtype"));

    let good = dir.path().join("good.npy");
    write_npy(&good, &array![[0.0, 0.0, 0.0]]).unwrap();
    let o = meanshift(&good, &["--bandwidth", "0"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("bandwidth"));

    let nan = dir.path().join("nan.npy");
    write_npy(&nan, &array![[0.0, f64::NAN, 0.0]]).unwrap();
    assert!(!meanshift(&nan, &["--bandwidth", "1"]).status.success());
}
