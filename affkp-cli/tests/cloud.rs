//! `affkp cloud` on files written here.

use std::path::Path;
use std::process::{Command, Output};

use affkp_core::{CameraIntrinsics, DepthImage, PointCloud, RgbImage};

/// Runs `affkp cloud` on `rgb.png`, `depth.png` and `camera.json` in `dir`,
/// writing `cloud.ply` there, with extra arguments.
fn cloud(dir: &Path, extra: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_affkp"))
        .args(["cloud", "--rgb"])
        .arg(dir.join("rgb.png"))
        .arg("--depth")
        .arg(dir.join("depth.png"))
        .arg("--camera")
        .arg(dir.join("camera.json"))
        .arg("--out")
        .arg(dir.join("cloud.ply"))
        .args(extra)
        .output()
        .unwrap()
}

#[test]
fn writes_a_ply_with_normals_and_colours() {
    let dir = tempfile::tempdir().unwrap();
    let p = |n: &str| dir.path().join(n);
    let cam = CameraIntrinsics::new(60.0, 60.0, 20.0, 15.0, 40, 30).unwrap();
    cam.write_json_file(p("camera.json")).unwrap();
    let depth: Vec<u16> = (0..1200)
        .map(|i| if i % 7 == 0 { 0 } else { 900 })
        .collect();
    DepthImage::from_vec(40, 30, depth)
        .unwrap()
        .write_png(p("depth.png"))
        .unwrap();
    RgbImage::from_vec(40, 30, vec![77; 3600])
        .unwrap()
        .write(p("rgb.png"))
        .unwrap();
    let out = cloud(dir.path(), &["--points", "500", "--seed", "3"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let cloud = PointCloud::read_ply(p("cloud.ply")).unwrap();
    assert_eq!(cloud.len(), 500);
    assert!(cloud.colors().unwrap().iter().all(|c| *c == [77; 3]));
    assert!(cloud.points().iter().all(|q| (q.z - 0.9).abs() < 1e-6));
    let n = cloud.normals().unwrap();
    assert!(n.iter().all(|n| (n.z + 1.0).abs() < 1e-5));
}

#[test]
fn bad_inputs_exit_non_zero_with_a_message() {
    let dir = tempfile::tempdir().unwrap();
    let p = |n: &str| dir.path().join(n);
    std::fs::write(p("camera.json"), "{\"fx\": 1}").unwrap();
    let out = cloud(dir.path(), &[]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("camera.json"), "{err}");
    assert!(!dir.path().join("cloud.ply").exists());

    // A depth image of the wrong size names both sizes.
    CameraIntrinsics::umd_kinect()
        .write_json_file(p("camera.json"))
        .unwrap();
    DepthImage::from_vec(4, 4, vec![500; 16])
        .unwrap()
        .write_png(p("depth.png"))
        .unwrap();
    RgbImage::from_vec(4, 4, vec![0; 48])
        .unwrap()
        .write(p("rgb.png"))
        .unwrap();
    let out = cloud(dir.path(), &[]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("(4, 4)") && err.contains("(640, 480)"),
        "{err}"
    );
}
