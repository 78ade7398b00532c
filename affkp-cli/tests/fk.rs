//! `affkp fk` on files written here; expected poses from REFERENCE.md section 6.

use std::process::Command;

use serde_json::{Value, json};

fn affkp() -> Command {
    Command::new(env!("CARGO_BIN_EXE_affkp"))
}

#[test]
fn fk_prints_row_major_flange_and_tcp_poses() {
    let dir = tempfile::tempdir().unwrap();
    let q = dir.path().join("q.json");
    let pi = std::f64::consts::PI;
    std::fs::write(
        &q,
        json!([
            [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            [
                0.0,
                -pi / 4.0,
                0.0,
                -3.0 * pi / 4.0,
                0.0,
                pi / 2.0,
                pi / 4.0
            ]
        ])
        .to_string(),
    )
    .unwrap();
    for (frame, z_ready) in [("flange", 0.590282), ("tcp", 0.486882)] {
        let out = affkp()
            .args(["fk", "--joints"])
            .arg(&q)
            .args(["--robot", "fr3", "--frame", frame])
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: Value = serde_json::from_slice(&out.stdout).unwrap();
        let poses = v.as_array().unwrap();
        assert_eq!(poses.len(), 2);
        let m = |k: usize, i: usize, j: usize| poses[k][i][j].as_f64().unwrap();
        // Row-major: translation in the last column, last row 0 0 0 1.
        assert!(
            (m(1, 0, 3) - 0.306891).abs() < 2e-6
                && m(1, 1, 3).abs() < 1e-9
                && (m(1, 2, 3) - z_ready).abs() < 2e-6
        );
        assert_eq!(
            [m(1, 3, 0), m(1, 3, 1), m(1, 3, 2), m(1, 3, 3)],
            [0.0, 0.0, 0.0, 1.0]
        );
        if frame == "flange" {
            // q = 0: flange at (0.088, 0, 0.926), R = diag(1, -1, -1).
            assert!((m(0, 0, 3) - 0.088).abs() < 1e-12 && (m(0, 2, 3) - 0.926).abs() < 1e-12);
            assert!(
                (m(0, 0, 0) - 1.0).abs() < 1e-12
                    && (m(0, 1, 1) + 1.0).abs() < 1e-12
                    && (m(0, 2, 2) + 1.0).abs() < 1e-12
            );
        }
    }
}

#[test]
fn fk_rejects_bad_joint_vectors() {
    let dir = tempfile::tempdir().unwrap();
    let q = dir.path().join("q.json");
    std::fs::write(&q, "[[0, 1, 2]]").unwrap();
    let out = affkp().args(["fk", "--joints"]).arg(&q).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("expected 7"));
    let out = affkp()
        .args(["fk", "--joints", "/nonexistent/q.json"])
        .output()
        .unwrap();
    assert!(!out.status.success());
}
