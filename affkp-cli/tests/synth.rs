//! `affkp synth` and `affkp show` on data sets written here.

use std::process::Command;

use affkp_data::{Dataset, Split};

fn affkp() -> Command {
    Command::new(env!("CARGO_BIN_EXE_affkp"))
}

#[test]
fn synth_writes_a_split_data_set_and_show_draws_it() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    let out = affkp()
        .args(["synth", "--out"])
        .arg(&data)
        .args([
            "--scenes",
            "5",
            "--seed",
            "3",
            "--test-share",
            "0.4",
            "--width",
            "160",
            "--height",
            "120",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(
        (report["train"].as_u64(), report["test"].as_u64()),
        (Some(3), Some(2))
    );
    let ds = Dataset::open(&data, Split::All).unwrap();
    assert_eq!(ds.len(), 5);
    assert_eq!(ds.camera().width, 160);
    let first = ds.sample(0).unwrap();

    let png = dir.path().join("show.png");
    let out = affkp()
        .args(["show", "--sample"])
        .arg(data.join(&ds.ids()[0]))
        .arg("--out")
        .arg(&png)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(report["regions"].as_u64(), Some(first.regions.len() as u64));
    let img = affkp_core::RgbImage::read(&png).unwrap();
    assert_eq!(img.size(), (160, 120));
    // A labelled pixel shows its affordance colour (mostly): red for grasp etc.
    let colours: Vec<[u8; 3]> = affkp_core::Affordance::ALL
        .iter()
        .map(|a| a.color())
        .collect();
    let mut labelled = 0;
    for v in 0..120 {
        for u in 0..160 {
            let l = first.label.get(u, v).unwrap() as usize;
            let p = img.get(u, v).unwrap();
            let c = colours[l];
            if l > 0 && (0..3).all(|k| (p[k] as i32 - c[k] as i32).abs() <= 64) {
                labelled += 1;
            }
        }
    }
    assert!(labelled > 0);

    // The same seed writes the same files.
    let again = dir.path().join("again");
    let status = affkp()
        .args(["synth", "--out"])
        .arg(&again)
        .args([
            "--scenes",
            "5",
            "--seed",
            "3",
            "--test-share",
            "0.4",
            "--width",
            "160",
            "--height",
            "120",
        ])
        .output()
        .unwrap()
        .status;
    assert!(status.success());
    for f in [
        "000004_depth.png",
        "000004_keypoints.json",
        "train.txt",
        "test.txt",
    ] {
        assert_eq!(
            std::fs::read(data.join(f)).unwrap(),
            std::fs::read(again.join(f)).unwrap(),
            "{f}"
        );
    }
}

#[test]
fn bad_input_exits_non_zero_with_a_message() {
    let dir = tempfile::tempdir().unwrap();
    let out = affkp()
        .args(["synth", "--out"])
        .arg(dir.path().join("d"))
        .args([
            "--scenes",
            "2",
            "--test-share",
            "1.5",
            "--width",
            "64",
            "--height",
            "48",
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("test share"));

    // `show` on a sample whose keypoint file is corrupt names the file.
    let data = dir.path().join("ok");
    assert!(
        affkp()
            .args(["synth", "--out"])
            .arg(&data)
            .args(["--scenes", "1", "--width", "64", "--height", "48"])
            .output()
            .unwrap()
            .status
            .success()
    );
    std::fs::write(
        data.join("000000_keypoints.json"),
        "{\"regions\": [{\"affordance\": \"hold\"",
    )
    .unwrap();
    let out = affkp()
        .args(["show", "--sample"])
        .arg(data.join("000000"))
        .arg("--out")
        .arg(dir.path().join("x.png"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("000000_keypoints.json"), "{err}");
    let out = affkp()
        .args(["show", "--sample"])
        .arg(dir.path().join("nowhere/000000"))
        .arg("--out")
        .arg(dir.path().join("x.png"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("camera.json"));
}

#[test]
fn synth_categories_limits_the_tools_and_a_bad_name_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("sausages");
    let out = affkp()
        .args(["synth", "--out"])
        .arg(&data)
        .args([
            "--scenes", "3", "--seed", "4", "--width", "160", "--height", "120",
        ])
        .args(["--categories", "sausage,Knife"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let ds = Dataset::open(&data, Split::All).unwrap();
    let mut tools = std::collections::BTreeSet::new();
    for id in ds.ids() {
        let text = std::fs::read_to_string(data.join(format!("{id}_keypoints.json"))).unwrap();
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        for r in v["regions"].as_array().unwrap() {
            tools.insert(r["tool"].as_str().unwrap().to_string());
        }
    }
    assert!(!tools.is_empty());
    assert!(
        tools.iter().all(|t| t == "sausage" || t == "knife"),
        "{tools:?}"
    );
    let out = affkp()
        .args(["synth", "--out"])
        .arg(dir.path().join("bad"))
        .args(["--scenes", "1", "--categories", "knife,spork"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--categories") && err.contains("spork"),
        "{err}"
    );
    assert!(!dir.path().join("bad").join("train.txt").exists());
}
