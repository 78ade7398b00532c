//! `affkp frames` on files written here; expected frames worked out by hand
//! from the design's rules (the table in `affkp_frames::rules`).

use std::path::Path;
use std::process::{Command, Output};

use serde_json::{Value, json};

fn affkp() -> Command {
    Command::new(env!("CARGO_BIN_EXE_affkp"))
}

/// A knife 0.5 m in front of the camera: its handle (grasp) and blade (cut),
/// and a bowl (contain) seen from above.
fn regions() -> Value {
    json!([
        {"affordance": "grasp", "score": 0.9, "points": 120, "keypoints":
            [[-0.10, 0.0, 0.5], [0.0, 0.0, 0.5], [-0.05, -0.01, 0.5], [-0.05, 0.01, 0.5]]},
        {"affordance": "cut", "score": 0.8, "points": 300, "keypoints":
            [[0.06, -0.012, 0.5], [0.06, 0.012, 0.5], [0.0, 0.0, 0.5], [0.12, 0.0, 0.5]]},
        {"affordance": "contain", "score": 0.95, "points": 2000, "keypoints":
            [[-0.08, 0.0, 0.6], [0.08, 0.0, 0.6], [0.0, -0.07, 0.6], [0.0, 0.07, 0.6]]}
    ])
}

fn write(dir: &Path, name: &str, v: &Value) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, serde_json::to_string(v).unwrap()).unwrap();
    p
}

fn run_ok(cmd: &mut Command) -> Value {
    let out: Output = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn assert_close(v: &Value, expected: &[f64], what: &str) {
    let got: Vec<f64> = serde_json::from_value(v.clone()).unwrap();
    assert_eq!(got.len(), expected.len(), "{what}");
    for (g, e) in got.iter().zip(expected) {
        assert!((g - e).abs() < 1e-12, "{what}: {got:?} != {expected:?}");
    }
}

fn assert_scalar(v: &Value, expected: f64, what: &str) {
    let got = v
        .as_f64()
        .unwrap_or_else(|| panic!("{what}: {v} is not a number"));
    assert!(
        (got - expected).abs() < 1e-12,
        "{what}: {got} != {expected}"
    );
}

fn assert_rows(v: &Value, rows: [[f64; 3]; 3], what: &str) {
    for r in 0..3 {
        assert_close(&v[r], &rows[r], what);
    }
}

#[test]
fn frames_in_the_camera_frame() {
    let dir = tempfile::tempdir().unwrap();
    let regions = write(dir.path(), "regions.json", &regions());
    let frames = run_ok(affkp().args(["frames", "--regions"]).arg(&regions));
    let frames = frames.as_array().unwrap();
    assert_eq!(frames.len(), 3);

    // Grasp: kp3 -> kp4 gives y = (0,1,0), x = (1,0,0), z = (0,0,1), away
    // from the camera; by default kp3/kp4 swap so z faces the camera:
    // y = (0,-1,0), z = (0,0,-1). Rows of [x y z]:
    let g = &frames[0];
    assert_eq!(g["affordance"], "grasp");
    assert_close(&g["origin"], &[-0.05, 0.0, 0.5], "grasp origin");
    assert_rows(
        &g["rotation"],
        [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]],
        "grasp rotation",
    );
    // A half turn about x: q = (1, 0, 0, 0) up to sign.
    let q: Vec<f64> = serde_json::from_value(g["quaternion"].clone()).unwrap();
    assert!((q[0].abs() - 1.0).abs() < 1e-12 && q[1..].iter().all(|v| v.abs() < 1e-12));
    assert_scalar(&g["width_m"], 0.02, "grasp width");

    // Cut: y = kp1 -> kp2 = (0,1,0), x = kp3 -> kp4 = (1,0,0), z = (0,0,1)
    // (no symmetric pair, so kept); contact kp2, direction y.
    let c = &frames[1];
    assert_eq!(c["affordance"], "cut");
    assert_close(&c["origin"], &[0.06, 0.0, 0.5], "cut origin");
    assert_rows(
        &c["rotation"],
        [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        "cut rotation",
    );
    assert_close(&c["contact"], &[0.06, 0.012, 0.5], "contact");
    assert_close(&c["direction"], &[0.0, 1.0, 0.0], "direction");

    // Contain: y = (0,1,0), z = (1,0,0), x = y × z = (0,0,-1): the opening
    // already faces the camera, so the detected order is kept.
    let b = &frames[2];
    assert_eq!(b["affordance"], "contain");
    assert_rows(
        &b["rotation"],
        [[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]],
        "contain rotation",
    );
    assert_close(&b["opening_center"], &[0.0, 0.0, 0.6], "opening centre");
    assert_close(&b["opening_size_m"], &[0.16, 0.14], "opening size");
    assert!(b.get("width_m").is_none());
}

#[test]
fn exact_keeps_the_detected_order() {
    let dir = tempfile::tempdir().unwrap();
    let regions = write(dir.path(), "regions.json", &regions());
    let frames = run_ok(
        affkp()
            .args(["frames", "--exact", "--regions"])
            .arg(&regions),
    );
    assert_rows(
        &frames[0]["rotation"],
        [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        "exact grasp rotation",
    );
}

#[test]
fn extrinsic_moves_frames_into_the_base() {
    let dir = tempfile::tempdir().unwrap();
    let regions = write(dir.path(), "regions.json", &regions());
    // Camera 1 m above the base origin + 0.5 m in x, looking straight down:
    // R = diag(1, -1, -1), t = (0.5, 0, 1).
    let t = write(
        dir.path(),
        "T.json",
        &json!([[1, 0, 0, 0.5], [0, -1, 0, 0], [0, 0, -1, 1], [0, 0, 0, 1]]),
    );
    let frames = run_ok(
        affkp()
            .args(["frames", "--regions"])
            .arg(&regions)
            .arg("--extrinsic")
            .arg(&t),
    );
    // Grasp origin (-0.05, 0, 0.5) -> (0.45, 0, 0.5); its rotation
    // diag(1,-1,-1) becomes diag(1,-1,-1)^2 = I: z points up, toward the camera.
    let g = &frames[0];
    assert_close(&g["origin"], &[0.45, 0.0, 0.5], "grasp origin in base");
    assert_rows(
        &g["rotation"],
        [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        "grasp rotation in base",
    );
    assert_scalar(&g["width_m"], 0.02, "width unchanged");
    // Cut contact (0.06, 0.012, 0.5) -> (0.56, -0.012, 0.5); direction (0,1,0) -> (0,-1,0).
    let c = &frames[1];
    assert_close(&c["contact"], &[0.56, -0.012, 0.5], "contact in base");
    assert_close(&c["direction"], &[0.0, -1.0, 0.0], "direction in base");
    // Bowl centre (0, 0, 0.6) -> (0.5, 0, 0.4).
    assert_close(
        &frames[2]["opening_center"],
        &[0.5, 0.0, 0.4],
        "bowl in base",
    );
}

fn run_err(cmd: &mut Command) -> String {
    let out = cmd.output().unwrap();
    assert!(!out.status.success(), "expected failure");
    assert!(out.stdout.is_empty());
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn bad_input_fails_with_a_message() {
    let dir = tempfile::tempdir().unwrap();
    // kp3 == kp4 in the second region.
    let mut bad = regions();
    bad[1]["keypoints"][3] = bad[1]["keypoints"][2].clone();
    let path = write(dir.path(), "degenerate.json", &bad);
    let err = run_err(affkp().args(["frames", "--regions"]).arg(&path));
    assert!(
        err.contains("region 1 (cut)") && err.contains("kp3 and kp4"),
        "{err}"
    );

    let bg = write(
        dir.path(),
        "background.json",
        &json!([{"affordance": "background", "keypoints": [[0,0,1],[1,0,1],[0,1,1],[1,1,1]]}]),
    );
    let err = run_err(affkp().args(["frames", "--regions"]).arg(&bg));
    assert!(err.contains("background"), "{err}");

    let garbage = dir.path().join("garbage.json");
    std::fs::write(&garbage, "{not json").unwrap();
    run_err(affkp().args(["frames", "--regions"]).arg(&garbage));
    run_err(
        affkp()
            .args(["frames", "--regions"])
            .arg(dir.path().join("missing.json")),
    );

    let regions = write(dir.path(), "regions.json", &regions());
    let scaled = write(
        dir.path(),
        "scaled.json",
        &json!([[2, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]),
    );
    let err = run_err(
        affkp()
            .args(["frames", "--regions"])
            .arg(&regions)
            .arg("--extrinsic")
            .arg(&scaled),
    );
    assert!(err.contains("not a rigid transform"), "{err}");
    let err = run_err(
        affkp()
            .args(["frames", "--min-separation-m=-1", "--regions"])
            .arg(&regions),
    );
    assert!(err.contains("min_separation_m"), "{err}");
}

#[test]
fn prefer_up_in_the_base() {
    let dir = tempfile::tempdir().unwrap();
    // A mug seen from the side, its rim 5 cm above the camera's optical
    // axis (camera y points down): rim kp1/kp2 across x, kp3/kp4 along depth.
    let rim = write(
        dir.path(),
        "mug.json",
        &json!([{"affordance": "contain", "keypoints":
            [[-0.04, -0.05, 0.6], [0.04, -0.05, 0.6], [0.0, -0.05, 0.56], [0.0, -0.05, 0.64]]}]),
    );
    // Camera looking horizontally along base +x from 0.3 m height: its x
    // (right) is base -y, its y (down) base -z, its z (forward) base +x.
    let t = write(
        dir.path(),
        "T.json",
        &json!([[0, 0, 1, 0], [-1, 0, 0, 0], [0, -1, 0, 0.3], [0, 0, 0, 1]]),
    );
    let x_axis = |frames: &Value| -> Vec<f64> {
        (0..3)
            .map(|r| frames[0]["rotation"][r][0].as_f64().unwrap())
            .collect()
    };
    // Toward the camera, the opening axis x points down, toward the camera
    // below the rim: camera (0,1,0) = base (0,0,-1).
    let toward = run_ok(
        affkp()
            .args(["frames", "--regions"])
            .arg(&rim)
            .arg("--extrinsic")
            .arg(&t),
    );
    assert_close(&json!(x_axis(&toward)), &[0.0, 0.0, -1.0], "toward camera");
    // Up: x = base +z, out of the opening.
    let up = run_ok(
        affkp()
            .args(["frames", "--prefer", "up", "--regions"])
            .arg(&rim)
            .arg("--extrinsic")
            .arg(&t),
    );
    assert_close(&json!(x_axis(&up)), &[0.0, 0.0, 1.0], "up");
    // Rim centre (0, -0.05, 0.6) -> base (0.6, 0, 0.35) either way.
    assert_close(&up[0]["origin"], &[0.6, 0.0, 0.35], "origin in base");
    // "up" needs to know where up is.
    let err = run_err(
        affkp()
            .args(["frames", "--prefer", "up", "--regions"])
            .arg(&rim),
    );
    assert!(err.contains("--extrinsic"), "{err}");
}
