//! `affkp train` and `affkp plot-metrics` on a tiny data set written here:
//! metrics.jsonl, SIGKILL and resume, a corrupt sample, a resumed run of
//! another config.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn affkp() -> Command {
    Command::new(env!("CARGO_BIN_EXE_affkp"))
}

/// A tiny data set (12 scenes of 160x120) and a tiny config (256 points).
fn setup(dir: &Path) -> (PathBuf, PathBuf) {
    let data = dir.join("data");
    let out = affkp()
        .args(["synth", "--out"])
        .arg(&data)
        .args([
            "--scenes",
            "12",
            "--seed",
            "5",
            "--test-share",
            "0",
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
    let mut c = affkp_model::FakpConfig::small();
    c.name = "tiny".into();
    c.num_points = 256;
    for (s, n) in c.sa.iter_mut().zip([64, 16, 8, 4]) {
        s.npoint = n;
    }
    let config = dir.join("tiny.json");
    std::fs::write(&config, serde_json::to_string(&c).unwrap()).unwrap();
    (data, config)
}

fn train(data: &Path, config: &Path, out: &Path, epochs: u32, extra: &[&str]) -> Command {
    let mut cmd = affkp();
    cmd.args(["train", "--data"])
        .arg(data)
        .arg("--config")
        .arg(config)
        .args([
            "--epochs",
            &epochs.to_string(),
            "--batch",
            "2",
            "--seed",
            "3",
            "--threads",
            "1",
            "--out",
        ])
        .arg(out)
        .args(extra);
    cmd
}

fn metrics(out: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(out.join("metrics.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

#[test]
fn metrics_have_one_line_per_epoch_and_the_best_folder_loads() {
    let dir = tempfile::tempdir().unwrap();
    let (data, config) = setup(dir.path());
    let out = dir.path().join("run");
    let o = train(&data, &config, &out, 2, &["--val-share", "0.25"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let m = metrics(&out);
    assert_eq!(m.len(), 2);
    for (k, line) in m.iter().enumerate() {
        assert_eq!(line["epoch"], k as u64 + 1);
        for key in [
            "train_loss",
            "train_loss_sem",
            "train_loss_kp",
            "val_wfb_mean",
            "lr",
            "seconds",
        ] {
            assert!(line[key].is_number(), "{key} in {line}");
        }
        // Undefined until a region is matched (null, never a made-up 0).
        for key in ["val_pck_mean", "val_nmse_mean"] {
            assert!(
                line[key].is_number() || line[key].is_null(),
                "{key} in {line}"
            );
            assert!(line.get(key).is_some());
        }
        let (l, s, kp) = (
            line["train_loss"].as_f64().unwrap(),
            line["train_loss_sem"].as_f64().unwrap(),
            line["train_loss_kp"].as_f64().unwrap(),
        );
        assert!((l - (kp + 100.0 * s)).abs() < 1e-4 * l.max(1.0), "{line}");
        assert_eq!(line["val_samples"], 3);
    }
    // 9 training samples, batch 2: 5 steps an epoch.
    assert_eq!(m[1]["step"], 10);
    assert!(affkp_model::load_model(out.join("best")).is_ok());
    assert!(out.join("curve.png").is_file());
    let png = dir.path().join("c.png");
    let o = affkp()
        .arg("plot-metrics")
        .arg(out.join("metrics.jsonl"))
        .arg("--out")
        .arg(&png)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(image::open(&png).unwrap().width() > 100);

    // Fine-tuning from the best folder with PVN3D's offset normalisation and
    // another semantic weight: the loss lines follow those weights, the run
    // state keeps them, and a resume with other weights is refused.
    let tuned = dir.path().join("tuned");
    let best = out.join("best");
    let o = train(&data, &config, &tuned, 1, &["--init"])
        .arg(&best)
        .args(["--offset-norm", "region-points", "--sem-weight", "10"])
        .args(["--offset-symmetry", "best-ordering"])
        .args(["--offset-weight", "cut=4", "--offset-weight", "scoop=0.5"])
        .args(["--foreground-share", "0.5"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let t = metrics(&tuned);
    assert_eq!(t.len(), 1);
    let (l, s, kp) = (
        t[0]["train_loss"].as_f64().unwrap(),
        t[0]["train_loss_sem"].as_f64().unwrap(),
        t[0]["train_loss_kp"].as_f64().unwrap(),
    );
    assert!((l - (kp + 10.0 * s)).abs() < 1e-4 * l.max(1.0), "{}", t[0]);
    let state: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(tuned.join("state.json")).unwrap()).unwrap();
    assert_eq!(state["loss"]["semantic_weight"], 10.0);
    assert_eq!(state["loss"]["offset_normalisation"], "region-points");
    assert_eq!(state["loss"]["offset_symmetry"], "best-ordering");
    assert_eq!(
        state["loss"]["offset_class_weights"],
        serde_json::json!([1.0, 1.0, 4.0, 0.5, 1.0, 1.0, 1.0])
    );
    assert!(state["init"].as_str().unwrap().ends_with("best"));
    assert_eq!(state["foreground_share"], 0.5);
    // The best folder carries the prior correction for half the points on
    // regions: the background, rarer under uniform sampling, is raised and
    // every affordance that was seen is lowered; the run's config is not.
    let best_cfg = affkp_model::read_config(&tuned.join("best/config.json")).unwrap();
    let bias = best_cfg.class_logit_bias.expect("a prior correction");
    assert_eq!(bias.len(), 7);
    assert!(bias[0] > 0.0, "{bias:?}");
    assert!(
        bias[1..].iter().all(|&b| b <= 0.0) && bias[1..].iter().any(|&b| b < 0.0),
        "{bias:?}"
    );
    assert_eq!(t[0]["class_logit_bias"].as_array().unwrap().len(), 7);
    assert!(
        state["config"]["class_logit_bias"].is_null(),
        "{}",
        state["config"]
    );
    let o = train(&data, &config, &tuned, 2, &["--resume"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--sem-weight"), "{err}");
    assert!(err.contains("--offset-symmetry"), "{err}");
    let same_loss = [
        "--resume",
        "--offset-norm",
        "region-points",
        "--sem-weight",
        "10",
        "--offset-symmetry",
        "best-ordering",
        "--offset-weight",
        "cut=4",
        "--offset-weight",
        "scoop=0.5",
    ];
    let o = train(&data, &config, &tuned, 2, &same_loss)
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--foreground-share"), "{err}");
    let o = train(
        &data,
        &config,
        &dir.path().join("bad-share"),
        1,
        &["--foreground-share", "2"],
    )
    .output()
    .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--foreground-share 2"), "{err}");
    // A weight on the background, a negative one or no `=` is refused by
    // the parser, naming the argument.
    for bad in ["background=2", "cut=-1", "cut", "blade=2"] {
        let o = train(&data, &config, &dir.path().join("bad-weight"), 1, &[])
            .args(["--offset-weight", bad])
            .output()
            .unwrap();
        assert!(!o.status.success(), "{bad}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(bad), "{bad}: {err}");
    }
    // --init from a folder of another config names both.
    let o = train(
        &data,
        Path::new("small"),
        &dir.path().join("bad"),
        1,
        &["--init"],
    )
    .arg(&best)
    .output()
    .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--init") && err.contains("tiny"), "{err}");

    // A new run into a folder that holds one is refused; --resume on
    // another config is a clear error.
    let o = train(&data, &config, &out, 3, &[]).output().unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--resume"));
    let o = train(&data, Path::new("small"), &out, 3, &["--resume"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("tiny") && err.contains("small"), "{err}");
}

#[test]
fn a_run_killed_mid_epoch_resumes_from_its_last_checkpoint() {
    let dir = tempfile::tempdir().unwrap();
    let (data, config) = setup(dir.path());
    let out = dir.path().join("run");
    // Epoch 1 finishes; epoch 2 is killed while it runs.
    let mut child = train(&data, &config, &out, 50, &["--val-share", "0.25"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while !(out.join("metrics.jsonl").is_file() && metrics(&out).len() == 1) {
        assert!(
            start.elapsed() < Duration::from_secs(300),
            "epoch 1 never finished"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(300));
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let done = metrics(&out).len();
    assert!(done >= 1);
    let state: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("state.json")).unwrap()).unwrap();
    let epoch = state["epoch"].as_u64().unwrap();
    assert!(
        epoch >= 1 && epoch as usize <= done,
        "state after epoch {epoch}, {done} metric lines"
    );

    let o = train(
        &data,
        &config,
        &out,
        epoch as u32 + 2,
        &["--val-share", "0.25", "--resume"],
    )
    .output()
    .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains(&format!("after epoch {epoch}")));
    let m = metrics(&out);
    assert_eq!(m.len(), epoch as usize + 2);
    let epochs: Vec<u64> = m.iter().map(|l| l["epoch"].as_u64().unwrap()).collect();
    assert_eq!(epochs, (1..=epoch + 2).collect::<Vec<_>>());
    // The steps go on from the checkpoint: 5 per epoch.
    assert_eq!(m.last().unwrap()["step"], 5 * (epoch + 2));

    // The same two epochs trained without the kill give the same losses.
    let clean = dir.path().join("clean");
    let o = train(
        &data,
        &config,
        &clean,
        epoch as u32 + 2,
        &["--val-share", "0.25"],
    )
    .output()
    .unwrap();
    assert!(o.status.success());
    let c = metrics(&clean);
    for (a, b) in c.iter().zip(&m) {
        let (x, y) = (
            a["train_loss"].as_f64().unwrap(),
            b["train_loss"].as_f64().unwrap(),
        );
        assert!(
            (x - y).abs() <= 1e-5 * x.abs().max(1.0),
            "epoch {}: {x} vs {y}",
            a["epoch"]
        );
    }
}

#[test]
fn a_corrupt_sample_is_skipped_and_named() {
    let dir = tempfile::tempdir().unwrap();
    let (data, config) = setup(dir.path());
    let ids = std::fs::read_to_string(data.join("train.txt")).unwrap();
    let victim = ids.lines().nth(4).unwrap().to_owned();
    std::fs::write(data.join(format!("{victim}_depth.png")), b"not a png").unwrap();
    let out = dir.path().join("run");
    let o = train(&data, &config, &out, 1, &["--val-share", "0"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("skipping sample") && err.contains(&victim),
        "{err}"
    );
    let m = metrics(&out);
    assert_eq!(m[0]["skipped"], 1);
    assert_eq!(m[0]["train_samples"], 11);
}

#[test]
fn init_widens_a_model_trained_without_fp_rel_xyz_up_skips_or_a_side_head() {
    let dir = tempfile::tempdir().unwrap();
    let (data, wide_config) = setup(dir.path());
    let mut c = affkp_model::read_config(&wide_config).unwrap();
    assert_eq!((c.fp_rel_xyz, c.shuffle_points), (Some(true), Some(true)));
    // As the shipped model was trained: neither option.
    c.fp_rel_xyz = None;
    c.shuffle_points = None;
    let narrow_config = dir.path().join("narrow.json");
    std::fs::write(&narrow_config, serde_json::to_string(&c).unwrap()).unwrap();
    let narrow = dir.path().join("narrow");
    let o = train(&data, &narrow_config, &narrow, 1, &[])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // The narrow model's weights into the config that turns the option on.
    let wide = dir.path().join("wide");
    let o = train(&data, &wide_config, &wide, 1, &["--init"])
        .arg(narrow.join("best"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("fp_rel_xyz turned on"), "{err}");
    let best = affkp_model::read_config(&wide.join("best/config.json")).unwrap();
    assert_eq!(
        (best.fp_rel_xyz, best.shuffle_points),
        (Some(true), Some(true))
    );
    assert!(affkp_model::load_model(wide.join("best")).is_ok());
    // Both options at once: fp_rel_xyz and the RGB branch's skips.
    let mut skips = affkp_model::read_config(&wide_config).unwrap();
    skips.up_skips = Some(true);
    let skips_config = dir.path().join("skips.json");
    std::fs::write(&skips_config, serde_json::to_string(&skips).unwrap()).unwrap();
    let skipped = dir.path().join("skipped");
    let o = train(&data, &skips_config, &skipped, 1, &["--init"])
        .arg(narrow.join("best"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("fp_rel_xyz turned on") && err.contains("up_skips turned on"),
        "{err}"
    );
    let best = affkp_model::FakpModel::load(&skipped.join("best")).unwrap();
    assert_eq!(best.config().up_skips, Some(true));
    // A side head added to the trained model, freshly initialised; its
    // loss and validation accuracy go into metrics.jsonl.
    let mut sided = affkp_model::read_config(&wide_config).unwrap();
    sided.side_head = Some(vec![16]);
    let sided_config = dir.path().join("sided.json");
    std::fs::write(&sided_config, serde_json::to_string(&sided).unwrap()).unwrap();
    let sided_out = dir.path().join("sided");
    let o = train(
        &data,
        &sided_config,
        &sided_out,
        1,
        &["--side-weight", "0.3", "--init"],
    )
    .arg(wide.join("best"))
    .output()
    .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("side head [16] added"), "{err}");
    let m = metrics(&sided_out);
    let side = m[0]["train_loss_side"].as_f64().unwrap();
    assert!(side.is_finite() && side > 0.0, "{}", m[0]);
    assert!(m[0]["val_side"].is_object(), "{}", m[0]);
    assert!(
        m[0]["val_side"]["contain"].is_null(),
        "contain has no sided pair"
    );
    let best = affkp_model::FakpModel::load(&sided_out.join("best")).unwrap();
    assert_eq!(best.config().side_head, Some(vec![16]));
    // The side head alone: the offsets' weights stay as they were.
    let alone = dir.path().join("alone");
    let o = train(
        &data,
        &sided_config,
        &alone,
        1,
        &["--train-only", "side-head", "--init"],
    )
    .arg(sided_out.join("best"))
    .output()
    .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("training the side head alone"), "{err}");
    let after = affkp_model::FakpModel::load(&alone.join("best")).unwrap();
    let w = |m: &affkp_model::FakpModel| m.net().kp.out.weight.val().into_data();
    assert_eq!(w(&after), w(&best));
    // Without a side head the metrics have none.
    assert!(metrics(&wide)[0]["train_loss_side"].is_null());
    // shuffle_points alone changes no weight: the weights load as they are.
    c.shuffle_points = Some(true);
    let shuffled_config = dir.path().join("shuffled.json");
    std::fs::write(&shuffled_config, serde_json::to_string(&c).unwrap()).unwrap();
    let o = train(
        &data,
        &shuffled_config,
        &dir.path().join("shuffled"),
        1,
        &["--init"],
    )
    .arg(narrow.join("best"))
    .output()
    .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("shuffle_points None -> Some(true)") && !err.contains("fp_rel_xyz turned on"),
        "{err}"
    );
    // The RGB input's size changes no weight either: the narrow model
    // fine-tunes at twice its image size.
    let mut big = c.clone();
    big.image_width *= 2;
    big.image_height *= 2;
    let big_config = dir.path().join("big.json");
    std::fs::write(&big_config, serde_json::to_string(&big).unwrap()).unwrap();
    let o = train(&data, &big_config, &dir.path().join("big"), 1, &["--init"])
        .arg(narrow.join("best"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let size = format!(
        "RGB input {}x{} -> {}x{}",
        c.image_width, c.image_height, big.image_width, big.image_height
    );
    assert!(err.contains(&size), "{err}");
    let best = affkp_model::read_config(&dir.path().join("big/best/config.json")).unwrap();
    assert_eq!(
        (best.image_width, best.image_height),
        (big.image_width, big.image_height)
    );
    // The other way round is no graft: refused, naming --init.
    let o = train(
        &data,
        &narrow_config,
        &dir.path().join("back"),
        1,
        &["--init"],
    )
    .arg(wide.join("best"))
    .output()
    .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("--init") && err.contains("fp_rel_xyz"),
        "{err}"
    );
}

#[test]
fn the_split_seed_fixes_the_held_out_samples_whatever_the_seed() {
    let dir = tempfile::tempdir().unwrap();
    let (data, config) = setup(dir.path());
    let held_out = |out: &Path| std::fs::read_to_string(out.join("val-samples.txt")).unwrap();
    // One epoch of two samples, a quarter held out (3 of 12).
    let run = |out: &Path, epochs: u32, seed: &str, extra: &[&str]| {
        let mut cmd = affkp();
        cmd.args(["train", "--data"])
            .arg(&data)
            .arg("--config")
            .arg(&config)
            .args([
                "--epochs",
                &epochs.to_string(),
                "--batch",
                "2",
                "--threads",
                "1",
            ])
            .args(["--seed", seed, "--val-share", "0.25", "--max-train", "2"])
            .args(extra)
            .arg("--out")
            .arg(out);
        cmd.output().unwrap()
    };
    let (a, b, c) = (
        dir.path().join("a"),
        dir.path().join("b"),
        dir.path().join("c"),
    );
    for (out, seed, extra) in [
        (&a, "3", &["--split-seed", "9"][..]),
        (&b, "4", &["--split-seed", "9"][..]),
        (&c, "3", &[][..]),
    ] {
        let o = run(out, 1, seed, extra);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let (va, vb, vc) = (held_out(&a), held_out(&b), held_out(&c));
    assert_eq!(va.lines().count(), 3, "{va}");
    // Another --seed, the same split seed: the same held-out samples.
    assert_eq!(va, vb);
    // The default splits by --seed: another held-out set here.
    assert_ne!(va, vc);
    let state: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(a.join("state.json")).unwrap()).unwrap();
    assert_eq!(state["split_seed"], 9);
    // A resume with another split seed, or another seed, is refused.
    for (seed, split) in [("3", "8"), ("5", "9")] {
        let o = run(&a, 2, seed, &["--resume", "--split-seed", split]);
        assert!(!o.status.success());
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains("--split-seed") && err.contains("--seed"),
            "{err}"
        );
    }
    // The run's own values resume.
    let o = run(&a, 2, "3", &["--resume", "--split-seed", "9"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(held_out(&a), va);
}
