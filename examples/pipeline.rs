//! The affkp pipeline, end to end, on its embedded default scene.
//!
//! ```text
//! cargo run --release --example pipeline [-- [--seed S] [--out DIR]]
//! ```
//!
//! 1. **Scene** (affkp-data): a reproducible table-top scene of UMD-like
//!    tools (by default a knife, a mug and a bowl), ray-cast to an RGB
//!    image, a Kinect-noise depth image and ground truth; written as
//!    `rgb.png`, `depth.png`, `label.png`, `camera.json` and a picture of the
//!    labels with numbered keypoints, `labels.png`.
//! 2. **Cloud** (affkp-core): 12,288 points with normals sampled from the
//!    files just written, as PVN3D does; written as `cloud.ply`.
//! 3. **Network**: no trained FAKP-Net ships yet (affkp-model), so its
//!    output is stood in for by the ground truth: each point's true label and
//!    its true offsets to the four keypoints plus 3 mm of seeded noise.
//! 4. **Voting** (affkp-vote): instances and four keypoints per region by
//!    mean shift; written as `regions.json`.
//! 5. **Metrics** (affkp-metrics): NMSE and PCK3D@0.3 against the truth.
//! 6. **Frames** (affkp-frames): an SE(3) frame per region, moved into the
//!    robot base (the Panda stands 0.5 m behind the table point the camera
//!    looks at); written as `frames.json`.
//! 7. **Robot** (affkp-franka): the paper's tasks that the scene allows
//!    (wrap-grasp the mug, cut with the knife, ...) as joint trajectories
//!    within the Panda's limits; written as `plan_<task>.json`.

use std::path::PathBuf;
use std::time::Instant;

use affkp::data::{GtRegion, Scene, SceneConfig, ToolCategory, draw_sample, training_example};
use affkp::frames::{
    AffordanceFrame, FrameTolerance, Preference, natural_symmetry, preferred_frame,
};
use affkp::franka::{PlanConfig, Q_READY, Robot, Task, TaskFrame, parse_frames, plan_task};
use affkp::metrics::{GtImage, PckRule, PredImage, Report, evaluate_keypoints};
use affkp::nalgebra::{Isometry3, Point3, Translation3};
use affkp::ndarray::{Array2, Array3};
use affkp::vote::{PointClasses, VoteConfig, vote};
use affkp::{CameraIntrinsics, CloudConfig, DepthImage, PlyFormat, PointCloud, Region, RgbImage};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

/// The embedded default: a scene with a knife, a mug and a bowl.
const DEFAULT_SEED: u64 = 7;

struct Options {
    seed: u64,
    out: PathBuf,
}

fn options() -> Result<Options, String> {
    let mut o = Options {
        seed: DEFAULT_SEED,
        out: PathBuf::from("out/pipeline"),
    };
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = || args.next().ok_or(format!("{a} needs a value"));
        match a.as_str() {
            "--seed" => o.seed = value()?.parse().map_err(|e| format!("--seed: {e}"))?,
            "--out" => o.out = PathBuf::from(value()?),
            "-h" | "--help" => {
                return Err("usage: pipeline [--seed S] [--out DIR]".into());
            }
            other => {
                return Err(format!(
                    "unknown argument {other:?}; usage: pipeline [--seed S] [--out DIR]"
                ));
            }
        }
    }
    Ok(o)
}

/// A normal deviate (Box-Muller).
fn gaussian(rng: &mut StdRng, sigma: f64) -> f64 {
    let u1: f64 = rng.random::<f64>().max(f64::MIN_POSITIVE);
    let u2: f64 = rng.random();
    sigma * (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// Runs `f` five times and returns its last result with the median time in
/// milliseconds (the first call also pays for page faults and cold caches).
fn timed<T>(mut f: impl FnMut() -> T) -> (T, f64) {
    let mut times = Vec::with_capacity(5);
    let mut out = None;
    for _ in 0..5 {
        let t = Instant::now();
        out = Some(f());
        times.push(ms(t));
    }
    times.sort_by(f64::total_cmp);
    (out.expect("five runs"), times[2])
}

fn main() {
    if let Err(e) = run() {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}

fn run() -> Result<(), Box<dyn std::error::Error>> {
    let opt = options()?;
    let out = &opt.out;
    std::fs::create_dir_all(out)?;
    println!(
        "affkp pipeline, scene seed {}, writing to {}",
        opt.seed,
        out.display()
    );

    // 1. Scene.
    let config = SceneConfig {
        categories: vec![ToolCategory::Knife, ToolCategory::Mug, ToolCategory::Bowl],
        min_tools: 3,
        max_tools: 3,
        ..SceneConfig::default()
    };
    let t = Instant::now();
    let scene = Scene::random(&config, opt.seed)?;
    let sample = scene.render(&config.noise, opt.seed);
    let render_ms = ms(t);
    sample.rgb.write(out.join("rgb.png"))?;
    sample.depth.write_png(out.join("depth.png"))?;
    sample.label.write_png(out.join("label.png"))?;
    sample.camera.write_json_file(out.join("camera.json"))?;
    draw_sample(&sample).write(out.join("labels.png"))?;
    let tools: Vec<&str> = scene.tools.iter().map(|t| t.tool.category.name()).collect();
    println!(
        "1 scene     {} ({} ground-truth regions), rendered in {render_ms:.1} ms",
        tools.join(", "),
        sample.regions.len()
    );

    // 2. Cloud, from the files alone (what a user with a real frame does).
    let camera = CameraIntrinsics::from_json_file(out.join("camera.json"))?;
    let depth = DepthImage::read_png(out.join("depth.png"))?;
    let rgb = RgbImage::read(out.join("rgb.png"))?;
    let (cloud, cloud_ms) =
        timed(|| PointCloud::from_depth(&depth, Some(&rgb), &camera, &CloudConfig::default()));
    let cloud = cloud?;
    cloud.write_ply(out.join("cloud.ply"), PlyFormat::BinaryLittleEndian)?;
    let with_normal = cloud
        .normals()
        .unwrap_or_default()
        .iter()
        .filter(|n| n.norm() > 0.5)
        .count();
    println!(
        "2 cloud     {} points ({with_normal} with a normal) in {cloud_ms:.2} ms (median of 5) -> cloud.ply",
        cloud.len()
    );

    // 3. The stand-in network: labels and offsets of the same sampling
    // (affkp-data builds it with affkp-core's sampler and the same seed rule).
    let ex = training_example(&sample, &Default::default(), opt.seed)?;
    let n = ex.points.nrows();
    let points: Array2<f64> = ex.points.mapv(f64::from);
    let mut rng = StdRng::seed_from_u64(opt.seed);
    let offsets = Array3::from_shape_fn((n, 4, 3), |(i, j, k)| {
        let o = f64::from(ex.offsets[[i, j, k]]);
        if ex.region[i] >= 0 {
            o + gaussian(&mut rng, 0.003)
        } else {
            o
        }
    });
    let labels = ex.labels.to_vec();
    println!(
        "3 network   ground truth + 3 mm offset noise stands in for FAKP-Net (affkp-model to come)"
    );

    // 4. Voting.
    let (regions, vote_ms) = timed(|| {
        vote(
            points.view(),
            PointClasses::Labels(&labels),
            offsets.view(),
            &VoteConfig::default(),
        )
    });
    let regions = regions?;
    affkp::write_json(out.join("regions.json"), &regions)?;
    println!(
        "4 voting    {} regions in {vote_ms:.2} ms (median of 5) -> regions.json",
        regions.len()
    );
    for r in &regions {
        let err = nearest_truth(&sample.regions, r).map(|(_, e)| e);
        println!(
            "              {:<10} {:>4} points, score {:.2}, keypoints {} from the truth",
            r.affordance.name(),
            r.points,
            r.score,
            err.map_or("-".into(), |e| format!("{:.1} mm", e * 1e3)),
        );
    }

    // 5. Metrics.
    let gt = vec![GtImage {
        name: "scene".into(),
        regions: sample
            .regions
            .iter()
            .map(|g| affkp::metrics::GtRegion {
                affordance: g.affordance,
                keypoints: g.keypoints,
                symmetry: g.symmetry,
            })
            .collect(),
    }];
    let pred = vec![PredImage {
        name: "scene".into(),
        regions: regions.clone(),
    }];
    let eval = evaluate_keypoints(&gt, &pred)?;
    let report = Report::new().with_keypoints(&eval, 0.3, PckRule::Mean);
    println!(
        "5 metrics   {} regions matched, {} missed (too few points or hidden)",
        eval.matched(),
        eval.missed()
    );
    // The keypoint table (Table II's layout); wFb needs a segmentation the
    // stand-in network does not make.
    let markdown = report.to_markdown();
    for line in markdown
        .lines()
        .skip_while(|l| !l.starts_with("| Affordance | grasp"))
    {
        println!("              {line}");
    }

    // 6. Frames, into the robot base.
    let world_from_base =
        Isometry3::from_parts(Translation3::new(-0.5, 0.0, 0.0), Default::default());
    let base_from_camera = world_from_base.inverse() * scene.camera_from_world.inverse();
    let camera_in_base = base_from_camera * Point3::origin();
    let mut frames: Vec<AffordanceFrame> = Vec::new();
    for r in &regions {
        // Symmetric keypoint pairs: the ordering whose approach faces the camera.
        match preferred_frame(
            r.affordance,
            &r.keypoints,
            natural_symmetry(r.affordance),
            &Preference::default(),
            &FrameTolerance::default(),
        ) {
            Ok(f) => frames.push(f.transformed(&base_from_camera)),
            Err(e) => println!("              no frame for a {} region: {e}", r.affordance),
        }
    }
    affkp::write_json(out.join("frames.json"), &frames)?;
    println!(
        "6 frames    {} frames in the robot base (camera at {:.2?} m) -> frames.json",
        frames.len(),
        camera_in_base.coords.as_slice()
    );
    for f in &frames {
        let o = f.origin();
        println!(
            "              {:<10} origin [{:.3}, {:.3}, {:.3}] m{}",
            f.affordance.name(),
            o.x,
            o.y,
            o.z,
            f.width_m
                .map_or(String::new(), |w| format!(", width {:.1} mm", w * 1e3))
        );
    }

    // 7. Robot tasks.
    let robot = Robot::panda();
    let task_frames = parse_frames(&serde_json::to_string(&frames)?)?;
    for (task, frames) in tasks(&task_frames) {
        let t = Instant::now();
        match plan_task(&robot, task, &frames, &Q_READY, &PlanConfig::default()) {
            Ok(plan) => {
                let samples = plan.trajectory.samples();
                let inside = samples.iter().all(|s| robot.limits().contains(&s.q));
                let file = format!("plan_{}.json", task.name());
                let json = serde_json::json!({
                    "task": task.name(),
                    "waypoints": plan.waypoints.iter().zip(plan.trajectory.waypoint_times()).map(|(w, t)| serde_json::json!({
                        "name": w.waypoint.name, "time": t, "q": w.q,
                    })).collect::<Vec<_>>(),
                    "trajectory": samples.iter().map(|s| serde_json::json!({"time": s.t, "q": s.q, "dq": s.dq})).collect::<Vec<_>>(),
                });
                affkp::write_bytes(
                    out.join(&file),
                    (serde_json::to_string(&json)? + "\n").as_bytes(),
                )?;
                println!(
                    "7 robot     {:<7} {} waypoints, {:.2} s of motion, {} samples {} the limits, planned in {:.1} ms -> {file}",
                    task.name(),
                    plan.waypoints.len(),
                    plan.trajectory.duration(),
                    samples.len(),
                    if inside { "within" } else { "OUTSIDE" },
                    ms(t)
                );
            }
            Err(e) => println!("7 robot     {:<7} not planned: {e}", task.name()),
        }
    }
    Ok(())
}

/// The ground-truth region of the same affordance nearest to `r`, and the
/// mean keypoint distance to it.
fn nearest_truth<'a>(truth: &'a [GtRegion], r: &Region) -> Option<(&'a GtRegion, f64)> {
    truth
        .iter()
        .filter(|g| g.affordance == r.affordance)
        .map(|g| (g, g.keypoints.mean_distance(&r.keypoints)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
}

/// The tasks the frames allow, each with the frames it needs: wrap-grasp
/// every wrap-grasp part, and cut with each blade held by its nearest handle.
fn tasks(frames: &[TaskFrame]) -> Vec<(Task, Vec<TaskFrame>)> {
    fn by<'a>(frames: &'a [TaskFrame], name: &'a str) -> impl Iterator<Item = &'a TaskFrame> {
        frames.iter().filter(move |f| f.affordance == name)
    }
    let mut tasks = Vec::new();
    for w in by(frames, "wrap-grasp") {
        tasks.push((Task::Wrap, vec![w.clone()]));
    }
    for c in by(frames, "cut") {
        let handle = by(frames, "grasp").min_by(|a, b| {
            let d = |f: &TaskFrame| (f.pose.translation.vector - c.pose.translation.vector).norm();
            d(a).total_cmp(&d(b))
        });
        if let Some(h) = handle {
            tasks.push((Task::Cut, vec![h.clone(), c.clone()]));
        }
    }
    tasks
}
