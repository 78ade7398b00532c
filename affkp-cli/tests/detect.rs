//! `affkp detect` on a user-style image set and `affkp eval` on our layout
//! and on a tiny UMD-layout folder, all written here; bad inputs fail
//! clearly.

use std::path::Path;
use std::process::Command;

use affkp_data::{SceneConfig, SynthConfig, generate, synthesize};

fn affkp() -> Command {
    Command::new(env!("CARGO_BIN_EXE_affkp"))
}

/// rgb.png, depth.png and camera.json of a synthetic scene, as a user's
/// camera would give them.
fn user_images(dir: &Path) {
    let s = generate(&SceneConfig::default(), 31).unwrap();
    s.rgb.write(dir.join("rgb.png")).unwrap();
    s.depth.write_png(dir.join("depth.png")).unwrap();
    s.camera.write_json_file(dir.join("camera.json")).unwrap();
}

fn detect(dir: &Path, extra: &[&str]) -> std::process::Output {
    affkp()
        .arg("detect")
        .arg("--rgb")
        .arg(dir.join("rgb.png"))
        .arg("--depth")
        .arg(dir.join("depth.png"))
        .arg("--camera")
        .arg(dir.join("camera.json"))
        .arg("--out")
        .arg(dir.join("out"))
        .args(extra)
        .output()
        .unwrap()
}

#[test]
fn detect_writes_regions_frames_and_the_overlay() {
    let dir = tempfile::tempdir().unwrap();
    user_images(dir.path());
    let pose = dir.path().join("pose.json");
    std::fs::write(&pose, "[[1,0,0,0.5],[0,1,0,0],[0,0,1,0.2],[0,0,0,1]]").unwrap();
    let o = detect(dir.path(), &["--extrinsic", pose.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = dir.path().join("out");
    let regions: Vec<affkp_core::Region> = affkp_core::read_json(out.join("regions.json")).unwrap();
    let frames: Vec<affkp_frames::AffordanceFrame> =
        affkp_core::read_json(out.join("frames.json")).unwrap();
    assert!(frames.len() <= regions.len());
    // Frames are in the base: the camera's x offset of 0.5 m moved them.
    for (f, r) in frames.iter().zip(&regions) {
        assert!(f.origin().x > 0.5 - 0.3 + r.keypoints.0[0].x.min(0.0));
    }
    let img = image::open(out.join("overlay.png")).unwrap();
    assert_eq!((img.width(), img.height()), (640, 480));
    let report: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(report["frame"], "base");
    assert_eq!(report["regions"].as_u64().unwrap() as usize, regions.len());
}

/// `--points` above the model's own runs it in chunks; `--chunk 0` at
/// once; both write the same files, and too many points is refused.
#[test]
fn detect_on_more_points_runs_in_chunks() {
    let dir = tempfile::tempdir().unwrap();
    user_images(dir.path());
    for extra in [
        &["--points", "8192"][..],
        &["--points", "8192", "--chunk", "0"],
    ] {
        let o = detect(dir.path(), extra);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let regions: Vec<affkp_core::Region> =
            affkp_core::read_json(dir.path().join("out/regions.json")).unwrap();
        let report: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(report["regions"].as_u64().unwrap() as usize, regions.len());
    }
    let o = detect(dir.path(), &["--points", "100000000"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--points"));
}

#[test]
fn detect_rejects_bad_inputs_clearly() {
    let dir = tempfile::tempdir().unwrap();
    user_images(dir.path());
    let p = dir.path();
    let fails = |o: std::process::Output, needle: &str| {
        let err = String::from_utf8_lossy(&o.stderr).to_string();
        assert!(!o.status.success(), "must fail: {needle}");
        assert!(err.contains(needle), "{err:?} should name {needle:?}");
    };
    // A model folder that is not one.
    let empty = p.join("empty");
    std::fs::create_dir(&empty).unwrap();
    fails(
        detect(p, &["--model", empty.to_str().unwrap()]),
        "config.json",
    );
    // Depth of another size.
    let small = generate(&SceneConfig::with_size(320, 240).unwrap(), 1).unwrap();
    small.depth.write_png(p.join("depth.png")).unwrap();
    fails(detect(p, &[]), "320x240");
    // Empty depth: nothing to sample.
    affkp_core::DepthImage::from_vec(640, 480, vec![0; 640 * 480])
        .unwrap()
        .write_png(p.join("depth.png"))
        .unwrap();
    fails(detect(p, &[]), "valid");
    // A missing file.
    std::fs::remove_file(p.join("rgb.png")).unwrap();
    fails(detect(p, &[]), "rgb.png");
}

/// A synthetic data set of `scenes` test scenes in `dir/data`.
fn test_set(dir: &std::path::Path, scenes: usize, seed: u64) -> std::path::PathBuf {
    let data = dir.join("data");
    let cfg = SynthConfig {
        scene: SceneConfig::default(),
        scenes,
        seed,
        test_share: 1.0,
    };
    synthesize(&data, &cfg, &|| {}).unwrap();
    data
}

#[test]
fn eval_with_the_ground_truth_scores_near_perfectly_on_our_layout() {
    let dir = tempfile::tempdir().unwrap();
    let data = test_set(dir.path(), 3, 77);
    let out = dir.path().join("eval");
    let o = affkp()
        .args(["eval", "--data"])
        .arg(&data)
        .args(["--network", "ground-truth", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("| PCK@0.3 |"), "{text}");
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    for table in ["wfb", "nmse", "pck"] {
        for name in [
            "grasp",
            "cut",
            "scoop",
            "contain",
            "pound",
            "wrap-grasp",
            "mean",
        ] {
            assert!(r[table].get(name).is_some(), "{table}.{name} in {r}");
        }
    }
    // Dense maps from 12,288 sampled points: near, not exactly, 1.
    assert!(r["wfb"]["mean"].as_f64().unwrap() > 0.85, "{r}");
    // Keypoints of every region with enough points are exact; tiny
    // slivers of a region may be missed.
    assert!(r["pck"]["mean"].as_f64().unwrap() >= 80.0, "{r}");
    assert!(r["nmse"]["mean"].as_f64().unwrap() < 0.05, "{r}");
    assert!(image::open(out.join("pck.png")).is_ok());
    // The truth's offsets are the true ones: each bin's predicted mean is
    // its true mean, which lies inside the bin, with no error (f32
    // rounding aside); four pairs a region point.
    let bins = r["offset_lengths"].as_array().expect("offset_lengths");
    assert_eq!(bins.len(), 8, "{r}");
    let mut pairs = 0;
    for b in bins {
        let n = b["count"].as_u64().unwrap();
        pairs += n;
        if n == 0 {
            assert!(b["true_mean_m"].is_null(), "{b}");
            continue;
        }
        let t = b["true_mean_m"].as_f64().unwrap();
        let from = b["from_m"].as_f64().unwrap();
        assert!(
            t >= from && b["to_m"].as_f64().is_none_or(|to| t < to),
            "{b}"
        );
        assert!(
            (b["predicted_mean_m"].as_f64().unwrap() - t).abs() < 1e-6,
            "{b}"
        );
        assert!(b["error_mean_m"].as_f64().unwrap() < 1e-6, "{b}");
    }
    assert!(pairs > 0 && pairs % 4 == 0, "{pairs}");
    assert!(text.contains("| true length | pairs |"), "{text}");
}

#[test]
fn eval_reads_the_umd_layout() {
    let dir = tempfile::tempdir().unwrap();
    let tool = dir.path().join("umd/tools/knife_01");
    std::fs::create_dir_all(&tool).unwrap();
    for (k, seed) in [(1, 5u64), (2, 6)] {
        let s = generate(&SceneConfig::default(), seed).unwrap();
        let stem = tool.join(format!("knife_01_{k:08}"));
        let jpg = image::RgbImage::from_raw(640, 480, s.rgb.as_array().iter().copied().collect())
            .unwrap();
        jpg.save(format!("{}_rgb.jpg", stem.display())).unwrap();
        s.depth
            .write_png(format!("{}_depth.png", stem.display()))
            .unwrap();
        // Our ids to UMD's: wrap-grasp 6 -> 7.
        let umd = s.label.as_array().mapv(|l| if l == 6 { 7 } else { l });
        std::fs::write(
            format!("{}_label.mat", stem.display()),
            affkp_data::write_mat_u8("gt_label", &umd, true),
        )
        .unwrap();
    }
    let out = dir.path().join("eval");
    let o = affkp()
        .args(["eval", "--data"])
        .arg(dir.path().join("umd"))
        .args([
            "--split",
            "all",
            "--network",
            "ground-truth",
            "--points",
            "4096",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).starts_with("2 samples scored"));
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    // No keypoint files: segmentation only.
    assert!(r["wfb"]["mean"].as_f64().unwrap() > 0.7, "{r}");
    assert!(r["pck"]["mean"].is_null(), "{r}");
}

#[test]
fn eval_runs_a_model_on_more_points_than_it_was_trained_with() {
    let dir = tempfile::tempdir().unwrap();
    let data = test_set(dir.path(), 1, 78);
    let out = dir.path().join("eval");
    // The shipped model was trained on 4,096 points per image.
    let o = affkp()
        .args(["eval", "--data"])
        .arg(&data)
        .args(["--points", "8192", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let wfb = r["wfb"]["mean"].as_f64().unwrap();
    assert!(wfb.is_finite() && (0.0..=1.0).contains(&wfb), "{r}");
    // Too many points is refused by name, before any work.
    let o = affkp()
        .args(["eval", "--data"])
        .arg(&data)
        .args(["--points", "100000000", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--points"));
}

/// `affkp eval --data DATA EXTRA --out OUT`: its report.json (when it
/// succeeded) and its output.
fn eval(
    data: &Path,
    extra: &[&str],
    out: &Path,
) -> (Option<serde_json::Value>, std::process::Output) {
    let o = affkp()
        .args(["eval", "--data"])
        .arg(data)
        .args(extra)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    let r = o.status.success().then(|| {
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap()
    });
    (r, o)
}

/// `--mirrors`: the model's answers averaged over the image's mirrors
/// differ from its plain answers and name the views; the ground truth and
/// the oracles cannot be mirrored.
#[test]
fn eval_averages_the_model_over_mirrors() {
    let dir = tempfile::tempdir().unwrap();
    let data = test_set(dir.path(), 1, 80);
    let run = |extra: &[&str], name: &str| eval(&data, extra, &dir.path().join(name));
    let (plain, _) = run(&[], "plain");
    let (mirrored, o) = run(&["--mirrors", "left-right"], "mirrored");
    let (plain, mirrored) = (plain.unwrap(), mirrored.unwrap());
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("left-right mirror"),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    // Same points, same truth: the same number of offset pairs, other
    // predicted lengths.
    let lengths = |r: &serde_json::Value, key: &str| -> Vec<f64> {
        r["offset_lengths"]
            .as_array()
            .unwrap()
            .iter()
            .map(|b| b[key].as_f64().unwrap_or(f64::NAN))
            .collect()
    };
    assert_eq!(lengths(&plain, "count"), lengths(&mirrored, "count"));
    assert_ne!(
        lengths(&plain, "predicted_mean_m"),
        lengths(&mirrored, "predicted_mean_m")
    );
    let (none, o) = run(&["--network", "ground-truth", "--mirrors", "all"], "gt");
    assert!(none.is_none());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--mirrors"));
    let (none, o) = run(&["--oracle", "labels", "--mirrors", "all"], "oracle");
    assert!(none.is_none());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--mirrors"));
}

/// `--oracle`: the true labels with the model's offsets score the true
/// labels' wFb; the model's labels with the true offsets keep the model's
/// wFb; with `--network ground-truth` it is refused.
#[test]
fn eval_oracle_swaps_one_output_for_the_truth() {
    let dir = tempfile::tempdir().unwrap();
    let data = test_set(dir.path(), 1, 79);
    let report = |extra: &[&str], name: &str| {
        let (r, o) = eval(&data, extra, &dir.path().join(name));
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let r = r.unwrap();
        (
            r["wfb"]["mean"].as_f64().unwrap(),
            String::from_utf8_lossy(&o.stdout).into_owned(),
            r["offset_lengths"].clone(),
        )
    };
    let (model, _, model_offsets) = report(&[], "model");
    let (truth, _, _) = report(&["--network", "ground-truth", "--points", "4096"], "truth");
    let (labels, text, label_offsets) = report(&["--oracle", "labels"], "labels");
    assert!(text.contains("on the true labels"), "{text}");
    assert!((labels - truth).abs() < 1e-9, "{labels} vs {truth}");
    // The offsets are measured on the true regions' points whatever the
    // labels: the model's own, with either labels.
    assert_eq!(label_offsets, model_offsets);
    let errors = |v: &serde_json::Value| -> Vec<f64> {
        let bins = v.as_array().expect("offset_lengths");
        bins.iter()
            .filter_map(|b| b["error_mean_m"].as_f64())
            .collect()
    };
    assert!(
        errors(&model_offsets).iter().all(|&e| e > 1e-4),
        "{model_offsets}"
    );
    let (offsets, text, true_offsets) = report(&["--oracle", "offsets"], "offsets");
    assert!(text.contains("with the true offsets"), "{text}");
    assert!((offsets - model).abs() < 1e-9, "{offsets} vs {model}");
    assert!(
        errors(&true_offsets).iter().all(|&e| e < 1e-6),
        "{true_offsets}"
    );
    assert!(model < truth, "{model} vs {truth}");
    let o = affkp()
        .args(["eval", "--data"])
        .arg(&data)
        .args(["--network", "ground-truth", "--oracle", "labels"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--oracle"));
}

/// Voting parameters: a model folder's `vote.json` when it has one,
/// `--vote FILE` over it, and bad files refused by name.
#[test]
fn eval_votes_with_the_model_folders_vote_json_unless_told_otherwise() {
    let dir = tempfile::tempdir().unwrap();
    let data = test_set(dir.path(), 1, 80);
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/fakp-small");
    let model = dir.path().join("model");
    std::fs::create_dir_all(&model).unwrap();
    for f in ["config.json", "model.bpk"] {
        std::fs::copy(shipped.join(f), model.join(f)).unwrap();
    }
    let eval = |extra: &[&str], name: &str| {
        let out = dir.path().join(name);
        affkp()
            .args(["eval", "--data"])
            .arg(&data)
            .arg("--model")
            .arg(&model)
            .args(extra)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap()
    };
    let matched = |o: &std::process::Output, name: &str| -> u64 {
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let r: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(dir.path().join(name).join("report.json")).unwrap(),
        )
        .unwrap();
        r["matched"].as_u64().unwrap()
    };
    // No vote.json: the defaults.
    let plain = matched(&eval(&[], "plain"), "plain");
    assert!(plain > 0, "the shipped model finds some region in a scene");
    // A vote.json that no region can satisfy: nothing is matched.
    std::fs::write(model.join("vote.json"), r#"{"min_points": 1000000}"#).unwrap();
    assert_eq!(matched(&eval(&[], "strict"), "strict"), 0);
    // --vote overrides it; `{}` is the defaults again.
    let defaults = dir.path().join("defaults.json");
    std::fs::write(&defaults, "{}").unwrap();
    let o = eval(&["--vote", defaults.to_str().unwrap()], "defaults");
    assert_eq!(matched(&o, "defaults"), plain);
    // Repeated, each file is scored on the same network run: the first
    // report is the single run's, the second the strict one's.
    let strict = dir.path().join("strict.json");
    std::fs::write(&strict, r#"{"min_points": 1000000}"#).unwrap();
    let o = eval(
        &[
            "--vote",
            defaults.to_str().unwrap(),
            "--vote",
            strict.to_str().unwrap(),
        ],
        "both",
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let read = |path: std::path::PathBuf| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
    };
    assert_eq!(
        read(dir.path().join("both/vote-1/report.json")),
        read(dir.path().join("defaults/report.json"))
    );
    assert_eq!(
        read(dir.path().join("both/vote-2/report.json"))["matched"],
        0
    );
    let table = std::fs::read_to_string(dir.path().join("both/votes.md")).unwrap();
    assert_eq!(table.lines().count(), 4, "{table}");
    assert!(
        table.contains("strict.json") && table.contains("defaults.json"),
        "{table}"
    );
    // Invalid values and unknown fields are refused, naming what is wrong.
    std::fs::write(model.join("vote.json"), r#"{"keypoint_vote_share": 2.0}"#).unwrap();
    let o = eval(&[], "bad");
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("keypoint_vote_share") && err.contains("vote"),
        "{err}"
    );
    std::fs::write(&defaults, r#"{"min_point": 3}"#).unwrap();
    let o = eval(&["--vote", defaults.to_str().unwrap()], "typo");
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--vote") && err.contains("min_point"), "{err}");
}
