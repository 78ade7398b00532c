//! One pose file is accepted, or rejected, by every command alike: `affkp
//! frames --extrinsic`, `affkp ik --poses` and `affkp plan --frames` (a
//! frame whose rotation is the pose's) all read it with affkp-core's one
//! rigid-transform reader.

use std::process::Command;

use serde_json::{Value, json};

fn affkp() -> Command {
    Command::new(env!("CARGO_BIN_EXE_affkp"))
}

/// `[[r, t], [0, 0, 0, 1]]` of a turn by 0.3 rad about z, rounded to
/// `digits` decimals, with `bottom` as the first entry of the last row.
fn pose(digits: i32, bottom: f64) -> [[f64; 4]; 4] {
    let (s, c) = 0.3f64.sin_cos();
    let k = 10f64.powi(digits);
    let r = |v: f64| (v * k).round() / k;
    [
        [r(c), r(-s), 0.0, 0.5],
        [r(s), r(c), 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.3],
        [bottom, 0.0, 0.0, 1.0],
    ]
}

const RIGID: &str = "not a rigid transform";

#[test]
fn one_pose_file_is_accepted_or_rejected_by_every_command_alike() {
    let dir = tempfile::tempdir().unwrap();
    let regions = json!([{"affordance": "wrap-grasp", "score": 1.0, "points": 500, "keypoints":
        [[-0.035, 0.0, 0.5], [0.035, 0.0, 0.5], [0.0, -0.05, 0.47], [0.0, 0.05, 0.47]]}]);
    std::fs::write(dir.path().join("regions.json"), regions.to_string()).unwrap();
    for (name, rows, accepted) in [
        ("exact", pose(15, 0.0), true),
        ("5 decimals", pose(5, 0.0), true),
        ("2 decimals", pose(2, 0.0), false),
        ("bottom row off by 5e-4", pose(15, 5e-4), false),
    ] {
        std::fs::write(dir.path().join("pose.json"), json!(rows).to_string()).unwrap();
        std::fs::write(dir.path().join("poses.json"), json!([rows]).to_string()).unwrap();
        // frames: the extrinsic.
        let out = affkp()
            .current_dir(dir.path())
            .args([
                "frames",
                "--regions",
                "regions.json",
                "--extrinsic",
                "pose.json",
            ])
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.success(), accepted, "frames, {name}: {stderr}");
        // ik: the target (reachable or not, the reader's verdict shows in
        // the error).
        let out = affkp()
            .current_dir(dir.path())
            .args(["ik", "--poses", "poses.json"])
            .output()
            .unwrap();
        let v: Value = serde_json::from_slice(&out.stdout).unwrap();
        let error = v[0]["error"].as_str().unwrap_or("");
        assert_eq!(!error.contains(RIGID), accepted, "ik, {name}: {error}");
        // plan: a frame with the pose's rotation (the bottom row is not
        // part of a frame).
        if name.starts_with("bottom") {
            continue;
        }
        let rotation: Vec<&[f64]> = rows[..3].iter().map(|r| &r[..3]).collect();
        let frames = json!([{"affordance": "wrap-grasp", "origin": [0.55, 0.0, 0.08],
            "rotation": rotation, "width_m": 0.07}]);
        std::fs::write(dir.path().join("frames.json"), frames.to_string()).unwrap();
        let out = affkp()
            .current_dir(dir.path())
            .args(["plan", "--task", "wrap", "--frames", "frames.json"])
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(
            !(stderr.contains(RIGID) || stderr.contains("orthonormal")),
            accepted,
            "plan, {name}: {stderr}"
        );
    }
}
