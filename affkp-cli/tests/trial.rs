//! `affkp trial`: simulated trials write one JSON line per trial, the
//! Table III summary and a picture; bad arguments fail clearly.

use std::process::Command;

fn affkp() -> Command {
    Command::new(env!("CARGO_BIN_EXE_affkp"))
}

#[test]
fn ground_truth_trials_write_their_lines_summary_and_picture() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("wrap");
    let o = affkp()
        .args(["trial", "--task", "wrap", "--trials", "2", "--seed", "3"])
        .args(["--network", "ground-truth", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    let text = std::fs::read_to_string(out.join("trials.jsonl")).unwrap();
    let lines: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 2);
    let mut successes = 0;
    for (i, l) in lines.iter().enumerate() {
        assert_eq!(l["task"], "wrap");
        assert_eq!(l["trial"], i);
        assert!(l["seed"].is_u64());
        assert!(l["planned"].is_boolean());
        let ok = l["success"].as_bool().unwrap();
        // A failure says why; a success has no reason.
        assert_eq!(l["reason"].is_null(), ok, "{l}");
        // The truth's frames are the frames: no perception error.
        assert_eq!(l["perception_error_m"].as_f64(), Some(0.0), "{l}");
        // The frames perception gave, counted and named: the cup's own.
        let names = l["affordances"].as_array().unwrap();
        assert_eq!(Some(names.len() as u64), l["frames"].as_u64(), "{l}");
        assert!(names.iter().any(|n| n == "wrap-grasp"), "{l}");
        let errors = l["frame_errors"].as_array().unwrap();
        assert_eq!(errors.len(), 1, "{l}");
        assert_eq!(errors[0]["affordance"], "wrap-grasp");
        assert_eq!(errors[0]["error_m"].as_f64(), Some(0.0), "{l}");
        assert_eq!(
            errors[0]["offset_m"],
            serde_json::json!([0.0, 0.0, 0.0]),
            "{l}"
        );
        // A wrap-grasp frame has a gripper width; the found one is the truth.
        let w = errors[0]["true_width_m"].as_f64().unwrap();
        assert!(w > 0.0 && w < 0.2, "{l}");
        assert_eq!(errors[0]["width_m"].as_f64(), Some(w), "{l}");
        successes += usize::from(ok);
    }
    let summary = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(summary.contains("| wrap | ground truth | "), "{summary}");
    assert!(summary.contains(&format!("| {successes}/2 |")), "{summary}");
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("| Task | Perception | Planned | Success | Rate |"));
    let png = std::fs::read(out.join("trial-0.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    // `--picture K` draws trial K instead of the first.
    let other = dir.path().join("wrap-1");
    let o = affkp()
        .args(["trial", "--task", "wrap", "--trials", "2", "--seed", "3"])
        .args(["--network", "ground-truth", "--picture", "1", "--out"])
        .arg(&other)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(other.join("trial-1.png").is_file());
    assert!(!other.join("trial-0.png").exists());
}

#[test]
fn bad_trial_arguments_fail_clearly() {
    let dir = tempfile::tempdir().unwrap();
    let o = affkp()
        .args(["trial", "--task", "juggle", "--trials", "1", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("juggle"));
    // Collision checks are the default; asking for and against them at once
    // is refused.
    let o = affkp()
        .args(["trial", "--task", "cut", "--trials", "1", "--collisions"])
        .args(["--no-collisions", "--network", "ground-truth", "--out"])
        .arg(dir.path().join("both"))
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--no-collisions"));
    let o = affkp()
        .args(["trial", "--task", "cut", "--trials", "1", "--model"])
        .arg(dir.path().join("no-model"))
        .arg("--out")
        .arg(dir.path().join("o"))
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--model") && err.contains("no-model"), "{err}");
    let o = affkp()
        .args([
            "trial",
            "--task",
            "cut",
            "--trials",
            "100001",
            "--network",
            "ground-truth",
        ])
        .arg("--out")
        .arg(dir.path().join("o2"))
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--trials"));
    // Mirror averaging needs a model: the truth has no views to average.
    let o = affkp()
        .args([
            "trial",
            "--task",
            "cut",
            "--trials",
            "1",
            "--mirrors",
            "all",
        ])
        .args(["--network", "ground-truth", "--out"])
        .arg(dir.path().join("o4"))
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--mirrors"));
    for points in ["0", "4194305"] {
        let o = affkp()
            .args([
                "trial", "--task", "wrap", "--trials", "1", "--points", points,
            ])
            .arg("--out")
            .arg(dir.path().join("o3"))
            .output()
            .unwrap();
        assert!(!o.status.success());
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains("--points") && err.contains(points), "{err}");
    }
}

#[test]
fn a_plan_file_replaces_only_the_fields_it_names() {
    let dir = tempfile::tempdir().unwrap();
    let run = |name: &str, plan: Option<&str>| {
        let out = dir.path().join(name);
        let mut c = affkp();
        c.args(["trial", "--task", "cut", "--trials", "2", "--seed", "0"])
            .args(["--network", "ground-truth", "--no-collisions", "--out"])
            .arg(&out);
        if let Some(p) = plan {
            let f = dir.path().join(format!("{name}.json"));
            std::fs::write(&f, p).unwrap();
            c.arg("--plan").arg(&f);
        }
        let o = c.output().unwrap();
        (o, out)
    };
    let lines = |out: &std::path::Path| -> Vec<serde_json::Value> {
        std::fs::read_to_string(out.join("trials.jsonl"))
            .unwrap()
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect()
    };
    let (o, plain) = run("plain", None);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // One task field named, at the trial's own default: the same trials.
    // (Had the file's `task` replaced the whole TaskConfig, its other
    // fields would be affkp-franka's defaults: a 3 cm stroke, not 12.)
    let (o, same) = run("same", Some(r#"{"task": {"release_height_m": 0.06}}"#));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(lines(&plain), lines(&same));
    // A stroke 4 cm longer runs longer, each trial.
    let (o, long) = run("long", Some(r#"{"task": {"cut_depth_m": 0.16}}"#));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for (a, b) in lines(&plain).iter().zip(lines(&long)) {
        let (ta, tb) = (a["sim_time_s"].as_f64(), b["sim_time_s"].as_f64());
        assert!(tb > ta, "{a}\n{b}");
    }
    // Bad fields are named.
    for (plan, needle) in [
        (r#"{"task": {"cut_depth_m": -1}}"#, "cut_depth_m"),
        (r#"{"tsk": {}}"#, "tsk"),
        (r#"{"scoop_tilt_rad": 3}"#, "scoop_tilt_rad"),
        ("[1, 2", "--plan"),
    ] {
        let (o, _) = run("bad", Some(plan));
        assert!(!o.status.success(), "{plan}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(needle), "{plan}: {err}");
    }
}
