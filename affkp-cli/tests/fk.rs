//! `affkp fk` on files written here; expected poses from the
//! Franka FCI docs' DH table (the reference poses in affkp-franka's crate docs).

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
            [0.0, -0.3, 0.0, -2.0, 0.0, 2.0, 0.0],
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
        // The first pose lies in the x-z plane (q1 = q3 = q5 = 0).
        assert!(m(0, 1, 3).abs() < 1e-12);
    }
    // q = 0 (the DH reference pose, checked in affkp-franka's tests) has q4
    // outside its limits: fk refuses it, as plan and ik --start do.
    std::fs::write(&q, json!([[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]]).to_string()).unwrap();
    let out = affkp().args(["fk", "--joints"]).arg(&q).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("joint 4 = 0 rad is outside its limits"));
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
