//! `affkp plan` on frames written here (robot base frame).

use std::process::Command;

use serde_json::{Value, json};

fn affkp() -> Command {
    Command::new(env!("CARGO_BIN_EXE_affkp"))
}

const H: f64 = std::f64::consts::FRAC_1_SQRT_2;

#[test]
fn plan_prints_a_trajectory_within_limits() {
    let dir = tempfile::tempdir().unwrap();
    // A cup 0.55 m in front of the robot (x along its axis = up, y across),
    // a tomato and a bowl, in the frame JSON `affkp frames` prints.
    let frames = json!([
        {"affordance": "wrap-grasp", "origin": [0.55, 0.0, 0.08], "rotation": [[0, 0, -1], [0, 1, 0], [1, 0, 0]],
         "quaternion": [0, -H, 0, H], "width_m": 0.07, "extra": "ignored"},
        {"affordance": "grasp", "origin": [0.5, 0.15, 0.04], "rotation": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "quaternion": [0, 0, 0, 1], "width_m": 0.06},
        {"affordance": "contain", "origin": [0.45, -0.2, 0.05], "rotation": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "quaternion": [0, 0, 0, 1],
         "opening_center": [0.45, -0.2, 0.09], "opening_size_m": [0.16, 0.16]}
    ]);
    std::fs::write(dir.path().join("frames.json"), frames.to_string()).unwrap();
    for (task, n_waypoints) in [("wrap", 3), ("tomato", 5)] {
        let out = affkp()
            .current_dir(dir.path())
            .args([
                "plan",
                "--task",
                task,
                "--frames",
                "frames.json",
                "--robot",
                "fr3",
            ])
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(v["task"], task);
        assert_eq!(v["waypoints"].as_array().unwrap().len(), n_waypoints);
        let traj = v["trajectory"].as_array().unwrap();
        assert!(traj.len() > 10);
        let mut prev_t = -1.0;
        for s in traj {
            let t = s["time"].as_f64().unwrap();
            assert!(t > prev_t);
            prev_t = t;
            assert_eq!(s["q"].as_array().unwrap().len(), 7);
            // Default scaling uses half the limits: FR3 dq_max >= 2.62 rad/s.
            assert!(
                s["dq"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .all(|d| d.as_f64().unwrap().abs() <= 0.5 * 5.26 + 1e-9)
            );
        }
        let summary = &v["summary"];
        assert!(summary["max_velocity_fraction"].as_f64().unwrap() <= 0.5 + 1e-9);
        assert!(summary["max_acceleration_fraction"].as_f64().unwrap() <= 0.5 + 1e-9);
        assert!((summary["duration_s"].as_f64().unwrap() - prev_t).abs() < 1e-9);
        assert_eq!(v["waypoints"][1]["gripper"]["action"], "grasp");
    }
}

#[test]
fn plan_fails_with_the_missing_frame_or_failing_waypoint() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("none.json"), "[]").unwrap();
    let out = affkp()
        .current_dir(dir.path())
        .args(["plan", "--task", "cut", "--frames", "none.json"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("\"cut\""));
    let far = json!([{"affordance": "wrap-grasp", "origin": [2.0, 0.0, 0.1], "rotation": [[0, 0, -1], [0, 1, 0], [1, 0, 0]], "width_m": 0.05}]);
    std::fs::write(dir.path().join("far.json"), far.to_string()).unwrap();
    let out = affkp()
        .current_dir(dir.path())
        .args(["plan", "--task", "wrap", "--frames", "far.json"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("waypoint 0 (pre-grasp)"), "{err}");
    let out = affkp()
        .current_dir(dir.path())
        .args(["plan", "--task", "juggle", "--frames", "far.json"])
        .output()
        .unwrap();
    assert!(!out.status.success());
}

#[test]
fn plan_cut_takes_a_target() {
    let dir = tempfile::tempdir().unwrap();
    let knife = json!([
        {"affordance": "grasp", "origin": [0.5, 0.0, 0.03], "rotation": [[0, -1, 0], [1, 0, 0], [0, 0, 1]], "width_m": 0.02},
        {"affordance": "cut", "origin": [0.5, 0.12, 0.03], "rotation": [[0, 0, -1], [1, 0, 0], [0, -1, 0]],
         "contact": [0.5, 0.12, 0.01], "direction": [0, 0, -1]}
    ]);
    std::fs::write(dir.path().join("knife.json"), knife.to_string()).unwrap();
    let out = affkp()
        .current_dir(dir.path())
        .args([
            "plan",
            "--task",
            "cut",
            "--frames",
            "knife.json",
            "--cut-target",
            "0.55,-0.1,0.03",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let names: Vec<_> = v["waypoints"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w["name"].as_str().unwrap().to_string())
        .collect();
    assert_eq!(
        names,
        [
            "pre-grasp",
            "grasp",
            "lift",
            "cut-start",
            "cut-end",
            "retreat"
        ]
    );
    // cut-end's TCP is cut-start's moved straight down by approach + depth = 0.13 m.
    let (s, e) = (&v["waypoints"][3]["tcp"], &v["waypoints"][4]["tcp"]);
    let d: Vec<f64> = (0..3)
        .map(|i| e[i][3].as_f64().unwrap() - s[i][3].as_f64().unwrap())
        .collect();
    assert!(
        d[0].abs() < 1e-9 && d[1].abs() < 1e-9 && (d[2] + 0.13).abs() < 1e-9,
        "{d:?}"
    );
    let out = affkp()
        .current_dir(dir.path())
        .args([
            "plan",
            "--task",
            "cut",
            "--frames",
            "knife.json",
            "--cut-target",
            "0.55,x,0.03",
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
}

/// An ASCII PLY of `points` (x y z only).
fn ply(points: &[[f64; 3]]) -> String {
    let mut s = format!(
        "ply\nformat ascii 1.0\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nend_header\n",
        points.len()
    );
    for p in points {
        s.push_str(&format!("{} {} {}\n", p[0], p[1], p[2]));
    }
    s
}

#[test]
fn plan_with_a_scene_is_todays_plan_in_free_space_and_refuses_a_start_in_collision() {
    let dir = tempfile::tempdir().unwrap();
    let frames = json!([
        {"affordance": "wrap-grasp", "origin": [0.55, 0.0, 0.08], "rotation": [[0, 0, -1], [0, 1, 0], [1, 0, 0]],
         "quaternion": [0, -H, 0, H], "width_m": 0.07}
    ]);
    std::fs::write(dir.path().join("frames.json"), frames.to_string()).unwrap();
    // Far from the arm: 2 m to the side, below the table.
    let far: Vec<[f64; 3]> = (0..50)
        .map(|i| [0.0, 2.0 + 0.01 * i as f64, -0.5])
        .collect();
    std::fs::write(dir.path().join("far.ply"), ply(&far)).unwrap();
    // A post through the robot's base link (link0 stands at the origin).
    let post: Vec<[f64; 3]> = (0..20)
        .map(|i| [0.0, 0.0, 0.05 + 0.01 * i as f64])
        .collect();
    std::fs::write(dir.path().join("post.ply"), ply(&post)).unwrap();
    let plan = |extra: &[&str]| {
        affkp()
            .current_dir(dir.path())
            .args(["plan", "--task", "wrap", "--frames", "frames.json"])
            .args(extra)
            .output()
            .unwrap()
    };
    let free = plan(&[]);
    assert!(
        free.status.success(),
        "{}",
        String::from_utf8_lossy(&free.stderr)
    );
    let scene = plan(&["--scene", "far.ply"]);
    assert!(
        scene.status.success(),
        "{}",
        String::from_utf8_lossy(&scene.stderr)
    );
    assert_eq!(
        serde_json::from_slice::<Value>(&free.stdout).unwrap(),
        serde_json::from_slice::<Value>(&scene.stdout).unwrap()
    );
    let blocked = plan(&["--scene", "post.ply"]);
    assert!(!blocked.status.success());
    let err = String::from_utf8_lossy(&blocked.stderr);
    assert!(err.contains("collision"), "{err}");
    let missing = plan(&["--scene", "missing.ply"]);
    assert!(!missing.status.success());
    assert!(String::from_utf8_lossy(&missing.stderr).contains("missing.ply"));
}

/// `--eye` plans from perceived frames: a cup's wrap-grasp origin, seen
/// on its near side from a camera at +x, moves one radius onto its axis;
/// a bad eye or a --table-z with neither --scene nor --eye is refused.
#[test]
fn plan_with_an_eye_moves_the_wrap_grasp_onto_the_cups_axis() {
    let dir = tempfile::tempdir().unwrap();
    let r = 0.035;
    let frames = json!([
        {"affordance": "wrap-grasp", "origin": [0.55 + r, 0.0, 0.08], "rotation": [[0, 0, -1], [0, 1, 0], [1, 0, 0]],
         "width_m": 1.9 * r}
    ]);
    std::fs::write(dir.path().join("frames.json"), frames.to_string()).unwrap();
    let grasp_at = |extra: &[&str]| {
        let out = affkp()
            .current_dir(dir.path())
            .args(["plan", "--task", "wrap", "--frames", "frames.json"])
            .args(extra)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: Value = serde_json::from_slice(&out.stdout).unwrap();
        let w = v["waypoints"]
            .as_array()
            .unwrap()
            .iter()
            .find(|w| w["name"] == "grasp")
            .unwrap()
            .clone();
        [0, 1, 2].map(|i| w["tcp"][i][3].as_f64().unwrap())
    };
    let raw = grasp_at(&[]);
    let seen = grasp_at(&["--eye", "1.2,0,0.5", "--table-z", "0"]);
    let d = [seen[0] - raw[0], seen[1] - raw[1], seen[2] - raw[2]];
    assert!(
        (d[0] + r).abs() < 1e-6 && d[1].abs() < 1e-6 && d[2].abs() < 1e-6,
        "{d:?}"
    );
    for bad in [
        vec!["--eye", "1,2"],
        vec!["--eye", "nan,0,1"],
        vec!["--table-z", "0"],
    ] {
        let out = affkp()
            .current_dir(dir.path())
            .args(["plan", "--task", "wrap", "--frames", "frames.json"])
            .args(&bad)
            .output()
            .unwrap();
        assert!(!out.status.success(), "{bad:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains("--eye") || err.contains("--table-z"),
            "{bad:?}: {err}"
        );
    }
}
