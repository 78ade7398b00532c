//! Hostile files and absurd parameters (issue 14): every one gets a clear
//! error (non-zero exit, one short message naming the flag, file or limit),
//! in bounded time and memory (the binary runs under a 1 GiB address-space
//! limit and a 60 s deadline), and a failed write never damages a previous
//! good output. One section per class of the issue.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use serde_json::{Value, json};

/// Address space given to the binary, KiB (1 GiB).
const MEMORY_KIB: u64 = 1 << 20;
const DEADLINE: Duration = Duration::from_secs(60);

/// Runs `affkp ARGS` under `ulimit -v` (and an optional `ulimit -f` in
/// 512-byte blocks, with SIGXFSZ ignored so that a write past it fails with
/// EFBIG, like a full disk, instead of killing the process) and a deadline.
fn run_limited(dir: &Path, args: &[&str], file_blocks: Option<u64>) -> Output {
    let mut script = format!("ulimit -v {MEMORY_KIB}; ");
    if let Some(b) = file_blocks {
        script += &format!("trap '' XFSZ; ulimit -f {b}; ");
    }
    script += "exec \"$0\" \"$@\"";
    let mut child = Command::new("sh")
        .current_dir(dir)
        .arg("-c")
        .arg(script)
        .arg(env!("CARGO_BIN_EXE_affkp"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Drain the pipes on threads so that a large output cannot block.
    let mut so = child.stdout.take().unwrap();
    let mut se = child.stderr.take().unwrap();
    let t_out = std::thread::spawn(move || {
        let mut v = Vec::new();
        let _ = so.read_to_end(&mut v);
        v
    });
    let t_err = std::thread::spawn(move || {
        let mut v = Vec::new();
        let _ = se.read_to_end(&mut v);
        v
    });
    let start = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if start.elapsed() > DEADLINE {
            let _ = child.kill();
            let _ = child.wait();
            panic!("affkp {args:?} ran for more than {DEADLINE:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    Output {
        status,
        stdout: t_out.join().unwrap(),
        stderr: t_err.join().unwrap(),
    }
}

fn affkp(dir: &Path, args: &[&str]) -> Output {
    run_limited(dir, args, None)
}

fn ok(o: &Output) -> String {
    assert!(
        o.status.success(),
        "expected success, stderr: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout.clone()).unwrap()
}

/// A clean failure: exit code 1 (not a signal, abort or panic), one short
/// `error:` line holding every needle.
fn fails(o: &Output, needles: &[&str]) -> String {
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(
        o.status.code(),
        Some(1),
        "expected a clean failure (exit 1), got {:?}; stderr: {err}",
        o.status
    );
    assert!(err.starts_with("error: "), "stderr: {err}");
    assert!(!err.contains("panicked"), "stderr: {err}");
    assert!(
        err.len() < 2000,
        "{} bytes of stderr: {err:.300}",
        err.len()
    );
    assert_eq!(err.matches("error: ").count(), 1, "stderr: {err}");
    for n in needles {
        assert!(err.contains(n), "stderr {err:?} lacks {n:?}");
    }
    err
}

fn write(dir: &Path, name: &str, text: impl AsRef<[u8]>) -> String {
    std::fs::write(dir.join(name), text).unwrap();
    name.to_owned()
}

fn write_json(dir: &Path, name: &str, v: &Value) -> String {
    write(dir, name, v.to_string())
}

/// A `.npy` file with the given header dict and data bytes (format 1.0).
fn npy(dict: &str, data: &[u8]) -> Vec<u8> {
    let mut header = dict.to_owned();
    while !(10 + header.len() + 1).is_multiple_of(64) {
        header.push(' ');
    }
    header.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    out.extend_from_slice(data);
    out
}

fn f64_npy(shape: &str, values: &[f64]) -> Vec<u8> {
    let data: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    npy(
        &format!("{{'descr': '<f8', 'fortran_order': False, 'shape': {shape}, }}"),
        &data,
    )
}

/// One synthetic 64x48 sample in `dir` (camera.json, 000000_*).
fn sample(dir: &Path) {
    ok(&affkp(
        dir,
        &[
            "synth", "--out", ".", "--scenes", "1", "--width", "64", "--height", "48", "--seed",
            "3",
        ],
    ));
}

fn cloud_args<'a>(extra: &[&'a str]) -> Vec<&'a str> {
    let mut v = vec![
        "cloud",
        "--rgb",
        "000000_rgb.png",
        "--depth",
        "000000_depth.png",
        "--camera",
        "camera.json",
        "--out",
        "cloud.ply",
        "--points",
        "500",
    ];
    v.extend_from_slice(extra);
    v
}

fn vote_inputs(dir: &Path) {
    let n = 40;
    let pts: Vec<f64> = (0..n * 3).map(|i| (i % 7) as f64 * 0.001).collect();
    write(dir, "points.npy", f64_npy(&format!("({n}, 3)"), &pts));
    write(
        dir,
        "offsets.npy",
        f64_npy(&format!("({n}, 4, 3)"), &vec![0.01; n * 12]),
    );
    write(
        dir,
        "labels.npy",
        npy(
            &format!("{{'descr': '|u1', 'fortran_order': False, 'shape': ({n},), }}"),
            &vec![1u8; n],
        ),
    );
}

fn vote_args<'a>(extra: &[&'a str]) -> Vec<&'a str> {
    let mut v = vec![
        "vote",
        "--points",
        "points.npy",
        "--probs",
        "labels.npy",
        "--offsets",
        "offsets.npy",
    ];
    v.extend_from_slice(extra);
    v
}

const H: f64 = std::f64::consts::FRAC_1_SQRT_2;

fn frames() -> Value {
    json!([
        {"affordance": "wrap-grasp", "origin": [0.55, 0.0, 0.08], "rotation": [[0, 0, -1], [0, 1, 0], [1, 0, 0]],
         "quaternion": [0, -H, 0, H], "width_m": 0.07},
        {"affordance": "grasp", "origin": [0.5, 0.15, 0.04], "rotation": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "quaternion": [0, 0, 0, 1], "width_m": 0.06},
        {"affordance": "contain", "origin": [0.45, -0.2, 0.05], "rotation": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "quaternion": [0, 0, 0, 1],
         "opening_center": [0.45, -0.2, 0.09], "opening_size_m": [0.16, 0.16]}
    ])
}

fn plan_with_config(dir: &Path, config: &Value) -> Output {
    write_json(dir, "frames.json", &frames());
    write_json(dir, "plan.json", config);
    affkp(
        dir,
        &[
            "plan",
            "--task",
            "wrap",
            "--frames",
            "frames.json",
            "--config",
            "plan.json",
        ],
    )
}

fn quad(x: f64) -> Value {
    json!([
        [x - 0.1, 0.0, 1.0],
        [x + 0.1, 0.0, 1.0],
        [x, 0.1, 1.0],
        [x, -0.1, 1.0]
    ])
}

fn crc32(bytes: &[u8]) -> u32 {
    let mut c = !0u32;
    for &b in bytes {
        c ^= u32::from(b);
        for _ in 0..8 {
            c = if c & 1 != 0 {
                0xEDB8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
    }
    !c
}

/// A PNG whose header claims `w` x `h` 16-bit greyscale pixels and that
/// holds no pixel data.
fn png_header_only(w: u32, h: u32) -> Vec<u8> {
    let mut ihdr = b"IHDR".to_vec();
    ihdr.extend_from_slice(&w.to_be_bytes());
    ihdr.extend_from_slice(&h.to_be_bytes());
    ihdr.extend_from_slice(&[16, 0, 0, 0, 0]);
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    png.extend_from_slice(&13u32.to_be_bytes());
    png.extend_from_slice(&ihdr);
    png.extend_from_slice(&crc32(&ihdr).to_be_bytes());
    png.extend_from_slice(&0u32.to_be_bytes());
    png.extend_from_slice(b"IDAT");
    png.extend_from_slice(&crc32(b"IDAT").to_be_bytes());
    png.extend_from_slice(&0u32.to_be_bytes());
    png.extend_from_slice(b"IEND");
    png.extend_from_slice(&crc32(b"IEND").to_be_bytes());
    png
}

// ---- 1. Memory from an untrusted header ------------------------------------

#[test]
fn npy_headers_claiming_huge_arrays_are_refused_before_allocating() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let huge = f64_npy("(1000000000000, 3)", &[0.0; 6]);
    write(d, "huge.npy", &huge);
    vote_inputs(d);
    for args in [
        vec!["meanshift", "--points", "huge.npy", "--bandwidth", "1"],
        vote_args(&[])
            .iter()
            .map(|a| if *a == "points.npy" { "huge.npy" } else { a })
            .collect(),
        vec!["wfb", "--pred", "huge.npy", "--gt", "huge.npy"],
    ] {
        fails(&affkp(d, &args), &["huge.npy", "1000000000000", "needs"]);
    }
    // A shape whose byte count overflows 64 bits.
    write(
        d,
        "overflow.npy",
        f64_npy("(4294967296, 4294967296, 8)", &[0.0; 6]),
    );
    fails(
        &affkp(
            d,
            &["meanshift", "--points", "overflow.npy", "--bandwidth", "1"],
        ),
        &["overflow.npy", "more than 2^64"],
    );
    // A version-2 header length of 0xFFFFFFFF.
    let mut v2 = b"\x93NUMPY\x02\x00\xff\xff\xff\xff".to_vec();
    v2.extend_from_slice(b"{'descr': '<f8'");
    write(d, "v2.npy", &v2);
    fails(
        &affkp(d, &["meanshift", "--points", "v2.npy", "--bandwidth", "1"]),
        &["v2.npy", "header length 4294967295", "65536"],
    );
}

#[test]
fn png_headers_claiming_huge_images_are_refused_before_allocating() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    sample(d);
    write(d, "huge.png", png_header_only(100_000, 100_000));
    let args: Vec<&str> = cloud_args(&[])
        .into_iter()
        .map(|a| {
            if a == "000000_depth.png" {
                "huge.png"
            } else {
                a
            }
        })
        .collect();
    fails(&affkp(d, &args), &["huge.png", "100000x100000", "8192"]);
}

// ---- 2. Sizes from flags ------------------------------------------------------

#[test]
fn counts_and_sizes_from_flags_have_clear_bounds() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    sample(d);
    for n in ["18446744073709551615", "100000000000"] {
        let mut args = cloud_args(&[]);
        let i = args.iter().position(|a| *a == "500").unwrap();
        args[i] = n;
        fails(&affkp(d, &args), &["--points", n, "at most 4194304"]);
    }
    // A network's sample per image: at least one point, in eval as in trial.
    for cmd in [
        &[
            "eval",
            "--data",
            "nowhere",
            "--network",
            "ground-truth",
            "--points",
            "0",
        ][..],
        &[
            "trial",
            "--task",
            "wrap",
            "--trials",
            "1",
            "--network",
            "ground-truth",
            "--out",
            "t",
            "--points",
            "0",
        ][..],
    ] {
        fails(&affkp(d, cmd), &["--points", "at least 1"]);
    }
    fails(
        &affkp(
            d,
            &[
                "synth", "--out", "big", "--scenes", "1", "--width", "100000", "--height", "100000",
            ],
        ),
        &["--width", "100000", "8192"],
    );
    fails(
        &affkp(
            d,
            &[
                "synth", "--out", "big", "--scenes", "1", "--width", "8192", "--height", "8192",
            ],
        ),
        &["--width x --height", "16777216"],
    );
    fails(
        &affkp(d, &["synth", "--out", "many", "--scenes", "100000000"]),
        &["--scenes", "1000000"],
    );
    assert!(!d.join("big").exists() && !d.join("many").exists());
    vote_inputs(d);
    fails(
        &affkp(
            d,
            &[
                "meanshift",
                "--points",
                "points.npy",
                "--bandwidth",
                "1",
                "--max-iter",
                "1000000000",
            ],
        ),
        &["--max-iter", "100000"],
    );
}

// ---- 3. Unbounded work ---------------------------------------------------------

#[test]
fn iteration_counts_and_output_sizes_are_capped() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    vote_inputs(d);
    write_json(
        d,
        "vote.json",
        &json!({"tolerance": 0, "max_iter": 1_000_000_000_000_000_000u64}),
    );
    fails(
        &affkp(d, &vote_args(&["--config", "vote.json"])),
        &["vote.json", "max_iter", "100000"],
    );
    for (config, needles) in [
        (
            json!({"continuity": {"q7_grid": 100_000_000}}),
            ["q7_grid", "1000"],
        ),
        (
            json!({"continuity": {"max_candidates": 100_000_000}}),
            ["max_candidates", "10000"],
        ),
        (
            json!({"trajectory": {"sample_period_s": 1e-6}}),
            ["sample_period_s", "0.001"],
        ),
        (json!({"task": {"hold_s": 90000}}), ["hold_s", "60"]),
        (
            json!({"numeric": {"max_restarts": 100_000_000}}),
            ["max_restarts", "10000"],
        ),
    ] {
        let mut n = vec!["plan.json"];
        n.extend(needles);
        fails(&plan_with_config(d, &config), &n);
    }
    // Valid scales that would make a trajectory of a billion samples.
    fails(
        &plan_with_config(d, &json!({"trajectory": {"velocity_scale": 1e-9}})),
        &["sample_period_s", "100000 samples"],
    );
    // 4000 regions of one class in one image: refused, not minutes of
    // cubic matching.
    let regions: Vec<Value> = (0..4000)
        .map(|i| json!({"affordance": "grasp", "keypoints": quad(i as f64 * 0.001)}))
        .collect();
    let gt = json!({"images": [{"name": "a", "regions": regions}]});
    write_json(d, "gt.json", &gt);
    write_json(d, "pred.json", &gt);
    fails(
        &affkp(d, &["kp-metrics", "--pred", "pred.json", "--gt", "gt.json"]),
        &["4000 grasp regions", "at most 512"],
    );
}

// ---- 4. Finite but absurd values ------------------------------------------------

#[test]
fn absurd_finite_values_are_rejected_not_turned_into_nan() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    sample(d);
    let good: Value =
        serde_json::from_slice(&std::fs::read(d.join("camera.json")).unwrap()).unwrap();
    for (field, value, needle) in [("cx", 1e308, "cx"), ("fx", 1e-320, "fx"), ("fy", 1e9, "fy")] {
        let mut cam = good.clone();
        cam[field] = json!(value);
        write_json(d, "camera.json", &cam);
        fails(
            &affkp(d, &cloud_args(&[])),
            &["camera.json", needle, "out of range"],
        );
    }
    write_json(d, "camera.json", &good);
    vote_inputs(d);
    write_json(d, "vote.json", &json!({"keypoint_bandwidth_m": 1e300}));
    fails(
        &affkp(d, &vote_args(&["--config", "vote.json"])),
        &["vote.json", "keypoint_bandwidth_m", "10"],
    );
    // An extent refinement's quantile past the median, and a class that
    // does not exist.
    write_json(d, "vote.json", &json!({"extent": [{"quantile": 0.7}]}));
    fails(
        &affkp(d, &vote_args(&["--config", "vote.json"])),
        &["vote.json", "extent.quantile", "[0, 0.5)"],
    );
    write_json(
        d,
        "vote.json",
        &json!({"extent": [{"affordances": ["hold"]}]}),
    );
    fails(
        &affkp(d, &vote_args(&["--config", "vote.json"])),
        &["vote.json", "hold"],
    );
    // Two axes for one refinement.
    write_json(
        d,
        "vote.json",
        &json!({"extent": [{"across": true, "principal": true}]}),
    );
    fails(
        &affkp(d, &vote_args(&["--config", "vote.json"])),
        &["vote.json", "extent.principal", "not with extent.across"],
    );
    // Keypoints at 1e200 m: an error, not an NMSE of null.
    let far = json!({"images": [{"name": "a", "regions": [
        {"affordance": "grasp", "keypoints": [[1e200, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1]]}
    ]}]});
    let near = json!({"images": [{"name": "a", "regions": [{"affordance": "grasp", "keypoints": quad(0.0)}]}]});
    write_json(d, "far.json", &far);
    write_json(d, "near.json", &near);
    fails(
        &affkp(
            d,
            &["kp-metrics", "--pred", "far.json", "--gt", "near.json"],
        ),
        &["far.json", "kp1.x", "1e4"],
    );
    write_json(d, "regions.json", &far["images"][0]["regions"]);
    fails(
        &affkp(d, &["frames", "--regions", "regions.json"]),
        &["regions.json", "kp1.x", "1e4"],
    );
}

// ---- 5. Physical limits --------------------------------------------------------

#[test]
fn the_robots_physical_limits_are_enforced_by_every_command() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for (config, needles) in [
        (
            json!({"task": {"max_gripper_width_m": 10}}),
            ["max_gripper_width_m", "0.08"],
        ),
        (json!({"continuity": {"step_m": 0}}), ["step_m", "1e-4"]),
        (
            json!({"analytic": {"sweep_step_rad": 0}}),
            ["sweep_step_rad", "1e-4"],
        ),
        (
            json!({"task": {"approach_m": 50}}),
            ["approach_m", "[0, 1] m"],
        ),
    ] {
        let mut n = vec!["plan.json"];
        n.extend(needles);
        fails(&plan_with_config(d, &config), &n);
    }
    let mut f = frames();
    f[2]["opening_size_m"] = json!([-0.1, 0.16]);
    write_json(d, "bad_frames.json", &f);
    fails(
        &affkp(
            d,
            &["plan", "--task", "tomato", "--frames", "bad_frames.json"],
        ),
        &["bad_frames.json", "opening_size_m"],
    );
    let cut = json!([
        {"affordance": "grasp", "origin": [0.5, 0.15, 0.04], "rotation": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "quaternion": [0, 0, 0, 1], "width_m": 0.02},
        {"affordance": "cut", "origin": [0.5, 0.0, 0.04], "rotation": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "quaternion": [0, 0, 0, 1],
         "contact": [50.5, 0.0, 0.04], "direction": [1e300, 1e300, 0]}
    ]);
    write_json(d, "cut.json", &cut);
    fails(
        &affkp(d, &["plan", "--task", "cut", "--frames", "cut.json"]),
        &["contact point is 50.000 m", "0.3"],
    );
    // Joints beyond the Panda's q1 limit (2.8973 rad): fk, ik --start and
    // plan --start all refuse them the same way.
    let q = json!([3.0, 0.0, 0.0, -1.5, 0.0, 1.5, 0.7]);
    write_json(d, "q.json", &json!([q]));
    write_json(d, "start.json", &q);
    write_json(
        d,
        "poses.json",
        &json!([[[1, 0, 0, 0.4], [0, -1, 0, 0], [0, 0, -1, 0.4], [0, 0, 0, 1]]]),
    );
    write_json(d, "frames.json", &frames());
    for args in [
        vec!["fk", "--joints", "q.json"],
        vec!["ik", "--poses", "poses.json", "--start", "start.json"],
        vec![
            "plan",
            "--task",
            "wrap",
            "--frames",
            "frames.json",
            "--start",
            "start.json",
        ],
    ] {
        fails(&affkp(d, &args), &["joint 1 = 3 rad is outside its limits"]);
    }
}

// ---- 6. Silently ignored configuration ---------------------------------------

#[test]
fn every_configuration_file_rejects_unknown_keys() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    fails(
        &plan_with_config(d, &json!({"trajectory": {"velocty_scale": 0.1}})),
        &[
            "plan.json",
            "unknown field `velocty_scale`",
            "velocity_scale",
        ],
    );
    fails(
        &plan_with_config(d, &json!({"foo": 1})),
        &["plan.json", "unknown field `foo`", "trajectory"],
    );
    for section in ["task", "analytic", "numeric", "continuity"] {
        fails(
            &plan_with_config(d, &json!({section: {"typo": 1}})),
            &["plan.json", "unknown field `typo`", "expected one of"],
        );
    }
    vote_inputs(d);
    write_json(d, "vote.json", &json!({"foo": 1}));
    fails(
        &affkp(d, &vote_args(&["--config", "vote.json"])),
        &["vote.json", "unknown field `foo`", "keypoint_bandwidth_m"],
    );
}

// ---- 7. Damaged output -----------------------------------------------------------

/// The files in `dir` whose name starts with a dot (temporary files).
fn temporaries(dir: &Path) -> Vec<PathBuf> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.file_name().unwrap().to_string_lossy().starts_with('.'))
        .collect()
}

#[test]
fn a_failed_write_leaves_the_previous_good_output_whole() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    sample(d);
    // cloud: a good PLY, then a re-run (another seed) whose write fails
    // after 512 bytes (ulimit -f: works for root too, like a full disk).
    ok(&affkp(d, &cloud_args(&[])));
    let before = std::fs::read(d.join("cloud.ply")).unwrap();
    assert!(before.len() > 4096);
    let o = run_limited(d, &cloud_args(&["--seed", "9"]), Some(1));
    fails(&o, &["cannot write cloud.ply", "File too large"]);
    assert_eq!(std::fs::read(d.join("cloud.ply")).unwrap(), before);
    assert!(temporaries(d).is_empty(), "{:?}", temporaries(d));

    // show
    ok(&affkp(
        d,
        &["show", "--sample", "000000", "--out", "show.png"],
    ));
    let before = std::fs::read(d.join("show.png")).unwrap();
    fails(
        &run_limited(
            d,
            &["show", "--sample", "000000", "--out", "show.png"],
            Some(1),
        ),
        &["cannot write show.png"],
    );
    assert_eq!(std::fs::read(d.join("show.png")).unwrap(), before);

    // kp-metrics --plot
    let gt = json!({"images": [{"name": "a", "regions": [{"affordance": "grasp", "keypoints": quad(0.0)}]}]});
    write_json(d, "gt.json", &gt);
    let args = [
        "kp-metrics",
        "--pred",
        "gt.json",
        "--gt",
        "gt.json",
        "--plot",
        "pck.png",
    ];
    ok(&affkp(d, &args));
    let before = std::fs::read(d.join("pck.png")).unwrap();
    assert!(before.len() > 1024);
    fails(&run_limited(d, &args, Some(1)), &["cannot write pck.png"]);
    assert_eq!(std::fs::read(d.join("pck.png")).unwrap(), before);
    assert!(temporaries(d).is_empty(), "{:?}", temporaries(d));

    // synth: a failed re-run says the data set is incomplete and leaves no
    // split lists that would name a mix of two runs' samples.
    let set = d.join("set");
    std::fs::create_dir(&set).unwrap();
    let args = [
        "synth", "--out", ".", "--scenes", "2", "--width", "64", "--height", "48",
    ];
    ok(&affkp(&set, &args));
    assert!(set.join("train.txt").exists() && set.join("test.txt").exists());
    fails(
        &run_limited(
            &set,
            &["synth", "--out", ".", "--scenes", "2", "--seed", "5"],
            Some(4),
        ),
        &["incomplete", "train.txt", "cannot write"],
    );
    assert!(!set.join("train.txt").exists() && !set.join("test.txt").exists());
    assert!(temporaries(&set).is_empty(), "{:?}", temporaries(&set));
}

// ---- 8. Error messages -----------------------------------------------------------

#[test]
fn errors_have_one_style_and_say_each_thing_once() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for args in [
        vec!["meanshift", "--points", "missing.npy", "--bandwidth", "1"],
        vec!["fk", "--joints", "missing.json"],
        vec![
            "kp-metrics",
            "--pred",
            "missing.json",
            "--gt",
            "missing.json",
        ],
        vec![
            "cloud",
            "--rgb",
            "missing.png",
            "--depth",
            "missing.png",
            "--camera",
            "missing.json",
            "--out",
            "x.ply",
        ],
    ] {
        let err = fails(&affkp(d, &args), &["cannot read", "missing."]);
        assert_eq!(err.matches("os error 2").count(), 1, "{err}");
    }
    vote_inputs(d);
    fails(
        &affkp(
            d,
            &["meanshift", "--points", "points.npy", "--bandwidth", "-1"],
        ),
        &["invalid --bandwidth -1", "> 0"],
    );
    let mut labels = vec![1u8; 40];
    labels[3] = 9;
    write(
        d,
        "labels.npy",
        npy(
            "{'descr': '|u1', 'fortran_order': False, 'shape': (40,), }",
            &labels,
        ),
    );
    fails(
        &affkp(d, &vote_args(&[])),
        &["labels.npy", "label 9 at point 3", "0..=6"],
    );
    let i64_labels: Vec<u8> = (0..40i64)
        .flat_map(|i| if i == 5 { -2i64 } else { 1 }.to_le_bytes())
        .collect();
    write(
        d,
        "labels.npy",
        npy(
            "{'descr': '<i8', 'fortran_order': False, 'shape': (40,), }",
            &i64_labels,
        ),
    );
    fails(&affkp(d, &vote_args(&[])), &["label -2 at point 5"]);
    // A malformed 60 KB header is quoted once, briefly.
    let junk = format!("{{'descr': '<f8', 'shape': ({}), }}", "9, ".repeat(15_000));
    write(d, "junk.npy", npy(&junk, &[]));
    fails(
        &affkp(
            d,
            &["meanshift", "--points", "junk.npy", "--bandwidth", "1"],
        ),
        &["junk.npy", "bad header"],
    );
}

// ---- 9. A closed stdout ------------------------------------------------------------

#[test]
fn a_closed_stdout_ends_the_command_quietly() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_json(d, "frames.json", &frames());
    write_json(
        d,
        "q.json",
        &json!([[0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]]),
    );
    for args in [
        vec!["plan", "--task", "wrap", "--frames", "frames.json"],
        vec!["fk", "--joints", "q.json"],
    ] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_affkp"))
            .current_dir(d)
            .args(&args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        drop(child.stdout.take());
        let o = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            o.status.success(),
            "{args:?}: {:?}, stderr: {err}",
            o.status
        );
        assert!(
            !err.contains("panicked") && !err.contains("Broken pipe"),
            "{err}"
        );
    }
}
