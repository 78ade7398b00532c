//! `affkp kp-metrics` on JSON files written to a temporary directory.

use std::path::Path;
use std::process::{Command, Output};

use serde_json::{Value, json};

fn affkp(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_affkp"))
        .args(args)
        .output()
        .unwrap()
}

/// A quadruplet with spread 0.1 m centred at (x, 0, 1).
fn quad(x: f64) -> Value {
    json!([
        [x - 0.1, 0.0, 1.0],
        [x + 0.1, 0.0, 1.0],
        [x, 0.1, 1.0],
        [x, -0.1, 1.0]
    ])
}

fn write(dir: &Path, name: &str, v: &Value) -> String {
    let p = dir.join(name);
    std::fs::write(&p, serde_json::to_string(v).unwrap()).unwrap();
    p.to_str().unwrap().to_owned()
}

fn files(dir: &Path) -> (String, String) {
    let gt = json!({"images": [
        {"name": "a", "regions": [
            {"affordance": "grasp", "keypoints": quad(0.0)},
            {"affordance": "wrap-grasp", "keypoints": quad(1.0), "symmetry": 1}
        ]},
        {"name": "b", "regions": [{"affordance": "grasp", "keypoints": quad(0.0)}]}
    ]});
    // Image a: grasp 0.02 m off (e = 0.2), wrap-grasp with kp1/kp2 swapped
    // (allowed, e = 0); image b: the grasp is predicted as cut (missed).
    let mut swapped = quad(1.0);
    swapped.as_array_mut().unwrap().swap(0, 1);
    let pred = json!({"images": [
        {"name": "a", "regions": [
            {"affordance": "grasp", "keypoints": quad(0.02), "score": 0.9, "points": 100},
            {"affordance": "wrap-grasp", "keypoints": swapped, "score": 0.8, "points": 50, "members": [1, 2]}
        ]},
        {"name": "b", "regions": [{"affordance": "cut", "keypoints": quad(0.0), "score": 0.5, "points": 10}]}
    ]});
    (write(dir, "gt.json", &gt), write(dir, "pred.json", &pred))
}

fn report(o: &Output) -> Value {
    assert!(
        o.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&o.stdout).unwrap()
}

#[test]
fn prints_the_report_json() {
    let dir = tempfile::tempdir().unwrap();
    let (gt, pred) = files(dir.path());
    let r = report(&affkp(&["kp-metrics", "--pred", &pred, "--gt", &gt]));
    assert!((r["nmse"]["grasp"].as_f64().unwrap() - 0.2).abs() < 1e-9);
    assert_eq!(r["nmse"]["wrap-grasp"], 0.0);
    assert!(r["nmse"]["cut"].is_null());
    assert_eq!(r["pck"]["grasp"], 50.0); // b's grasp is missed
    assert_eq!(r["pck"]["wrap-grasp"], 100.0);
    assert_eq!(r["pck"]["mean"], 75.0);
    assert!(r["wfb"]["grasp"].is_null());
    assert_eq!(
        (r["matched"].as_u64(), r["missed"].as_u64()),
        (Some(2), Some(1))
    );
    // A tighter threshold drops the grasp match.
    let r = report(&affkp(&[
        "kp-metrics",
        "--pred",
        &pred,
        "--gt",
        &gt,
        "--threshold",
        "0.1",
    ]));
    assert_eq!(r["pck"]["grasp"], 0.0);
    assert_eq!(r["threshold"], 0.1);
}

#[test]
fn rules_plot_and_markdown() {
    let dir = tempfile::tempdir().unwrap();
    let (gt, pred) = files(dir.path());
    for rule in ["mean", "all4", "per-kp"] {
        let r = report(&affkp(&[
            "kp-metrics",
            "--pred",
            &pred,
            "--gt",
            &gt,
            "--rule",
            rule,
        ]));
        assert_eq!(r["rule"], rule);
        assert_eq!(r["pck"]["grasp"], 50.0, "{rule}"); // all four errors are 0.2
    }
    let png = dir.path().join("pck.png");
    let o = affkp(&[
        "kp-metrics",
        "--pred",
        &pred,
        "--gt",
        &gt,
        "--plot",
        png.to_str().unwrap(),
        "--markdown",
    ]);
    assert!(o.status.success());
    let md = String::from_utf8(o.stdout).unwrap();
    assert!(
        md.contains("| PCK@0.3 | 50.00 | - | - | - | - | 100.00 | 75.00 |"),
        "{md}"
    );
    assert_eq!(&std::fs::read(&png).unwrap()[1..4], b"PNG");
}

#[test]
fn bad_input_exits_non_zero() {
    let dir = tempfile::tempdir().unwrap();
    let (gt, pred) = files(dir.path());
    let fails = |args: &[&str], needle: &str| {
        let o = affkp(args);
        assert!(!o.status.success(), "{args:?} succeeded");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
    };
    fails(
        &[
            "kp-metrics",
            "--pred",
            &pred,
            "--gt",
            &gt,
            "--rule",
            "median",
        ],
        "median",
    );
    fails(
        &[
            "kp-metrics",
            "--pred",
            &pred,
            "--gt",
            &gt,
            "--threshold",
            "-1",
        ],
        "threshold",
    );
    let junk = write(dir.path(), "junk.json", &json!({"images": [{"name": "a"}]}));
    fails(
        &["kp-metrics", "--pred", &junk, "--gt", &gt],
        "not a valid predictions file",
    );
    let other = write(
        dir.path(),
        "other.json",
        &json!({"images": [{"name": "zzz", "regions": []}]}),
    );
    fails(&["kp-metrics", "--pred", &other, "--gt", &gt], "zzz");
    let bad_aff = write(
        dir.path(),
        "bad.json",
        &json!({"images": [{"name": "a", "regions": [{"affordance": "hold", "keypoints": quad(0.0)}]}]}),
    );
    fails(
        &["kp-metrics", "--pred", &pred, "--gt", &bad_aff],
        "not a valid ground-truth file",
    );
    fails(
        &["kp-metrics", "--pred", "/nonexistent.json", "--gt", &gt],
        "cannot read",
    );
}
