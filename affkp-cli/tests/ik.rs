//! `affkp ik` on poses written here: FK round trips, per-pose errors.

use std::process::Command;

use serde_json::{Value, json};

fn affkp() -> Command {
    Command::new(env!("CARGO_BIN_EXE_affkp"))
}

fn run(args: &[&str], dir: &std::path::Path) -> Value {
    let out = affkp().current_dir(dir).args(args).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn ik_inverts_fk_with_both_solvers() {
    let dir = tempfile::tempdir().unwrap();
    let qs = json!([
        [0.3, -0.2, 0.1, -2.0, 0.2, 1.9, 0.5],
        [-0.5, 0.4, -0.3, -1.5, -0.4, 2.2, -1.0]
    ]);
    std::fs::write(dir.path().join("q.json"), qs.to_string()).unwrap();
    let poses = run(&["fk", "--joints", "q.json"], dir.path());
    std::fs::write(dir.path().join("p.json"), poses.to_string()).unwrap();
    std::fs::write(
        dir.path().join("start.json"),
        json!([0.2, -0.3, 0.0, -2.1, 0.0, 1.8, 0.4]).to_string(),
    )
    .unwrap();
    for solver in ["analytic", "numeric"] {
        let v = run(
            &[
                "ik",
                "--poses",
                "p.json",
                "--solver",
                solver,
                "--start",
                "start.json",
            ],
            dir.path(),
        );
        let res = v.as_array().unwrap();
        assert_eq!(res.len(), 2);
        for (r, p) in res.iter().zip(poses.as_array().unwrap()) {
            assert_eq!(r["ok"], true, "{r}");
            assert!(
                r["pos_err_m"].as_f64().unwrap() <= 1e-6
                    && r["rot_err_rad"].as_f64().unwrap() <= 1e-6
            );
            assert!(r["time_us"].as_f64().unwrap() >= 0.0);
            // The answer's FK is the pose asked for.
            let q = json!([r["q"].clone()]);
            std::fs::write(dir.path().join("back.json"), q.to_string()).unwrap();
            let back = run(&["fk", "--joints", "back.json"], dir.path());
            for i in 0..4 {
                for j in 0..4 {
                    let (a, b) = (back[0][i][j].as_f64().unwrap(), p[i][j].as_f64().unwrap());
                    assert!((a - b).abs() < 1e-5, "{solver}: {a} vs {b}");
                }
            }
        }
    }
}

#[test]
fn ik_reports_unreachable_and_malformed_poses_per_pose() {
    let dir = tempfile::tempdir().unwrap();
    let far = json!([[1, 0, 0, 2.0], [0, 1, 0, 0], [0, 0, 1, 0.3], [0, 0, 0, 1]]);
    let transposed = json!([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0.3, 0, 0.5, 1]]);
    std::fs::write(
        dir.path().join("p.json"),
        json!([far, transposed]).to_string(),
    )
    .unwrap();
    let v = run(
        &["ik", "--poses", "p.json", "--solver", "analytic"],
        dir.path(),
    );
    assert_eq!(v[0]["ok"], false);
    assert!(
        v[0]["error"].as_str().unwrap().contains("reach"),
        "{}",
        v[0]
    );
    assert!(v[0].get("q").is_none());
    assert_eq!(v[1]["ok"], false);
    assert!(
        v[1]["error"].as_str().unwrap().contains("last row"),
        "{}",
        v[1]
    );
    // Not a list of 4x4 matrices: the command fails.
    std::fs::write(dir.path().join("bad.json"), "[[1, 2, 3]]").unwrap();
    let out = affkp()
        .current_dir(dir.path())
        .args(["ik", "--poses", "bad.json"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    // A start outside... of length 6: fails too.
    std::fs::write(dir.path().join("s.json"), "[0, 0, 0, 0, 0, 0]").unwrap();
    let out = affkp()
        .current_dir(dir.path())
        .args(["ik", "--poses", "p.json", "--start", "s.json"])
        .output()
        .unwrap();
    assert!(!out.status.success());
}
