//! The affkp pipeline, end to end, with the shipped FAKP-Net.
//!
//! ```text
//! cargo run --release --example pipeline [-- [--seed S] [--out DIR] [--model DIR]
//!     [--network fakp|ground-truth] [--timings] [--extrinsic T.json]
//!     [--rgb RGB --depth DEPTH --camera CAMERA.json] [--mirrors left-right|up-down|all]]
//! ```
//!
//! 1. **Scene** (affkp-data): by default a seeded table-top scene (a knife,
//!    a mug and a bowl) ray-cast to RGB, Kinect-noise depth and ground
//!    truth, written as `rgb.png`, `depth.png`, `label.png`, `camera.json`
//!    and `labels.png` (the truth drawn). With `--rgb --depth --camera` the
//!    user's own registered frame is used instead (no truth then).
//! 2. **Cloud** (affkp-core): points with normals sampled from the depth
//!    image, as PVN3D does.
//! 3. **Network** (affkp-model): the shipped model `models/fakp-small`
//!    (or `--model DIR`) predicts per-point class probabilities and offsets;
//!    `--network ground-truth` answers from the scene's truth instead.
//! 4. **Voting** (affkp-vote): regions and four keypoints each, voted on
//!    that same cloud from the predicted probabilities; `regions.json`.
//! 5. **Metrics** (affkp-metrics, synthetic scene only): keypoint errors,
//!    NMSE / PCK@0.3 and wFb against the truth.
//! 6. **Frames** (affkp-frames): one SE(3) frame per region, moved into the
//!    Panda's base; `frames.json`. The camera placement: for the synthetic
//!    scene, its true pose with the Panda 0.5 m behind the table point the
//!    camera looks at; for user images, `default_base_from_camera`
//!    (camera 0.5 m in front of the base, 0.6 m up, looking down 60°);
//!    `--extrinsic T.json` (4x4 row-major, camera in base) overrides both.
//! 7. **Robot** (affkp-franka): the paper's tasks the detected affordances
//!    allow (wrap-grasp a cup or mug, cut with a knife held by its handle)
//!    as joint trajectories within the limits that avoid the stage-2 cloud
//!    (collision checks of the arm and hand, RRT-Connect detours; the
//!    grasped object and, in the synthetic scene, the table at the grasp
//!    are allowed contacts); `plan_<task>.json`.
//!
//! Besides those files: `overlay.png` (predicted labels, numbered keypoints,
//! frame axes x black / y green / z blue, legend), `result.json` (regions,
//! frames and trajectories in one file) and `cloud.ply` (points coloured by
//! predicted label, keypoints marked).

use std::path::PathBuf;
use std::time::Instant;

use affkp::data::{GtRegion, Sample, Scene, SceneConfig, ToolCategory, draw_sample};
use affkp::frames::{AffordanceFrame, isometry_from_rows};
use affkp::franka::{
    Perceived, PlanConfig, Q_READY, Robot, Scene as CollisionScene, Task, plan_task_in_scene,
};
use affkp::metrics::{GtImage, PckRule, PredImage, Report, WfbAccumulator, evaluate_keypoints};
use affkp::model::{AffordanceNetwork, FakpModel, GroundTruthNetwork, Mirrors};
use affkp::nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use affkp::pipeline::{
    DetectConfig, detect, draw_overlay, frames_in_base, labelled_cloud, model_vote_config,
};
use affkp::vote::VoteConfig;
use affkp::{Affordance, CameraIntrinsics, DepthImage, PlyFormat, Region, RgbImage};

/// The embedded default: a scene with a knife, a mug and a bowl.
const DEFAULT_SEED: u64 = 7;

/// The camera placement for user images without `--extrinsic`: 0.5 m in
/// front of the Panda's base (x), 0.6 m up (z), looking along +x and 60°
/// down (optical z), image x to the robot's right (-y).
fn default_base_from_camera() -> Isometry3<f64> {
    // Camera axes in the base: z (optical) forward and down, x to -y, y = z cross x.
    let down = 60f64.to_radians();
    let z = Vector3::new(down.cos(), 0.0, -down.sin());
    let x = Vector3::new(0.0, -1.0, 0.0);
    let y = z.cross(&x);
    let r = affkp::nalgebra::Rotation3::from_matrix_unchecked(
        affkp::nalgebra::Matrix3::from_columns(&[x, y, z]),
    );
    Isometry3::from_parts(
        Translation3::new(0.5, 0.0, 0.6),
        UnitQuaternion::from_rotation_matrix(&r),
    )
}

const USAGE: &str = "usage: pipeline [--seed S] [--out DIR] [--model DIR] [--network fakp|ground-truth] \
[--timings] [--extrinsic T.json] [--rgb RGB --depth DEPTH --camera CAMERA.json [--depth-scale-m S]] \
[--mirrors left-right|up-down|all]";

#[derive(Default)]
struct Options {
    seed: u64,
    out: PathBuf,
    model: Option<PathBuf>,
    ground_truth: bool,
    timings: bool,
    extrinsic: Option<PathBuf>,
    rgb: Option<PathBuf>,
    depth: Option<PathBuf>,
    depth_scale_m: Option<f64>,
    camera: Option<PathBuf>,
    mirrors: Option<Mirrors>,
}

fn options() -> Result<Options, String> {
    let mut o = Options {
        seed: DEFAULT_SEED,
        out: PathBuf::from("out/pipeline"),
        ..Options::default()
    };
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = || args.next().ok_or(format!("{a} needs a value; {USAGE}"));
        match a.as_str() {
            "--seed" => o.seed = value()?.parse().map_err(|e| format!("--seed: {e}"))?,
            "--out" => o.out = PathBuf::from(value()?),
            "--model" => o.model = Some(PathBuf::from(value()?)),
            "--network" => match value()?.as_str() {
                "fakp" => o.ground_truth = false,
                "ground-truth" => o.ground_truth = true,
                other => return Err(format!("--network {other:?}: allowed: fakp, ground-truth")),
            },
            "--timings" => o.timings = true,
            "--extrinsic" => o.extrinsic = Some(PathBuf::from(value()?)),
            "--rgb" => o.rgb = Some(PathBuf::from(value()?)),
            "--depth" => o.depth = Some(PathBuf::from(value()?)),
            "--camera" => o.camera = Some(PathBuf::from(value()?)),
            "--depth-scale-m" => {
                o.depth_scale_m = Some(
                    value()?
                        .parse()
                        .map_err(|e| format!("--depth-scale-m: {e}"))?,
                )
            }
            "--mirrors" => {
                o.mirrors = Some(match value()?.as_str() {
                    "left-right" => Mirrors::LeftRight,
                    "up-down" => Mirrors::UpDown,
                    "all" => Mirrors::All,
                    other => {
                        return Err(format!(
                            "--mirrors {other:?}: allowed: left-right, up-down, all"
                        ));
                    }
                })
            }
            "-h" | "--help" => return Err(USAGE.into()),
            other => return Err(format!("unknown argument {other:?}; {USAGE}")),
        }
    }
    let user = [&o.rgb, &o.depth, &o.camera]
        .iter()
        .filter(|x| x.is_some())
        .count();
    if user != 0 && user != 3 {
        return Err("--rgb, --depth and --camera go together".into());
    }
    if o.ground_truth && o.mirrors.is_some() {
        return Err("--mirrors averages a model's views; the ground truth has none".into());
    }
    if user == 3 && o.ground_truth {
        return Err(
            "--network ground-truth needs the synthetic scene (it has no truth for user images)"
                .into(),
        );
    }
    Ok(o)
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

fn main() {
    if let Err(e) = run() {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}

/// The frame to be processed, with its truth when synthetic.
struct Frame {
    rgb: RgbImage,
    depth: DepthImage,
    camera: CameraIntrinsics,
    truth: Option<Sample>,
    base_from_camera: Isometry3<f64>,
    /// The table plane's height in the base (known for the synthetic scene).
    table_z: Option<f64>,
}

fn run() -> Result<(), Box<dyn std::error::Error>> {
    let opt = options()?;
    let out = &opt.out;
    std::fs::create_dir_all(out)?;
    let t_all = Instant::now();

    // 1. The frame.
    let t = Instant::now();
    let mut frame = match (&opt.rgb, &opt.depth, &opt.camera) {
        (Some(rgb), Some(depth), Some(camera)) => {
            println!(
                "affkp pipeline on {}, writing to {}",
                rgb.display(),
                out.display()
            );
            Frame {
                rgb: RgbImage::read(rgb)?,
                depth: DepthImage::read_scaled(depth, opt.depth_scale_m)?,
                camera: CameraIntrinsics::from_json_file(camera)?,
                truth: None,
                base_from_camera: default_base_from_camera(),
                table_z: None,
            }
        }
        _ => {
            println!(
                "affkp pipeline, scene seed {}, writing to {}",
                opt.seed,
                out.display()
            );
            let config = SceneConfig {
                categories: vec![ToolCategory::Knife, ToolCategory::Mug, ToolCategory::Bowl],
                min_tools: 3,
                max_tools: 3,
                ..SceneConfig::default()
            };
            let scene = Scene::random(&config, opt.seed)?;
            let sample = scene.render(&config.noise, opt.seed);
            sample.rgb.write(out.join("rgb.png"))?;
            sample.depth.write_png(out.join("depth.png"))?;
            sample.label.write_png(out.join("label.png"))?;
            sample.camera.write_json_file(out.join("camera.json"))?;
            draw_sample(&sample).write(out.join("labels.png"))?;
            let tools: Vec<&str> = scene.tools.iter().map(|t| t.tool.category.name()).collect();
            println!(
                "1 scene     {} ({} ground-truth regions), rendered in {:.1} ms",
                tools.join(", "),
                sample.regions.len(),
                ms(t)
            );
            // The Panda stands 0.5 m behind the table point the camera looks at.
            let world_from_base =
                Isometry3::from_parts(Translation3::new(-0.5, 0.0, 0.0), Default::default());
            Frame {
                rgb: sample.rgb.clone(),
                depth: sample.depth.clone(),
                camera: sample.camera,
                base_from_camera: world_from_base.inverse() * scene.camera_from_world.inverse(),
                truth: Some(sample),
                table_z: Some(0.0),
            }
        }
    };
    if let Some(p) = &opt.extrinsic {
        let rows: [[f64; 4]; 4] = affkp::read_json(p)?;
        frame.base_from_camera = isometry_from_rows(&rows)?;
    }

    // 2-4. Cloud, network, voting, frames.
    let t = Instant::now();
    let (net, points, vote): (Box<dyn AffordanceNetwork>, usize, VoteConfig) = if opt.ground_truth {
        let truth = frame.truth.clone().ok_or("no truth")?;
        (
            Box::new(GroundTruthNetwork::new(truth)),
            12_288,
            VoteConfig::default(),
        )
    } else {
        let dir = opt
            .model
            .clone()
            .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("models/fakp-small"));
        let m = FakpModel::load(&dir).map_err(|e| format!("the model: {e}"))?;
        let n = m.config().num_points;
        // The voting parameters tuned for the model (its vote.json).
        let vote = model_vote_config(&dir)?;
        (Box::new(m), n, vote)
    };
    let load_ms = ms(t);
    let config = DetectConfig {
        num_points: points,
        seed: opt.seed,
        vote,
        mirrors: opt.mirrors,
        ..DetectConfig::default()
    };
    let d = detect(
        net.as_ref(),
        &frame.rgb,
        &frame.depth,
        &frame.camera,
        &config,
    )?;
    let labels = d.label_image()?;
    labelled_cloud(&d)?.write_ply(out.join("cloud.ply"), PlyFormat::BinaryLittleEndian)?;
    println!(
        "2 cloud     {} points with normals in {:.1} ms -> cloud.ply (coloured by predicted label)",
        d.cloud.len(),
        d.timings.cloud_ms
    );
    println!(
        "3 network   {} in {:.0} ms (loaded in {load_ms:.0} ms)",
        if opt.ground_truth {
            "the ground truth".to_string()
        } else {
            format!("FAKP-Net {}", net.name())
        },
        d.timings.network_ms
    );
    affkp::write_json(out.join("regions.json"), &d.regions)?;
    println!(
        "4 voting    {} regions in {:.1} ms -> regions.json",
        d.regions.len(),
        d.timings.voting_ms
    );
    for r in &d.regions {
        let err = frame
            .truth
            .as_ref()
            .and_then(|s| nearest_truth(&s.regions, r))
            .map(|(_, e)| e);
        println!(
            "              {:<10} {:>4} points, score {:.2}, keypoints {} from the truth",
            r.affordance.name(),
            r.members.len(),
            r.score,
            err.map_or("-".into(), |e| format!("{:.1} mm", e * 1e3)),
        );
    }
    let overlay = draw_overlay(&frame.rgb, &labels, &d.regions, &d.frames, &frame.camera);
    overlay.write(out.join("overlay.png"))?;

    // 5. Metrics against the truth.
    if let Some(sample) = &frame.truth {
        let gt = vec![GtImage {
            name: "scene".into(),
            regions: sample.regions.iter().map(|g| g.truth.clone()).collect(),
        }];
        let pred = vec![PredImage {
            name: "scene".into(),
            regions: d.regions.clone(),
        }];
        let eval = evaluate_keypoints(&gt, &pred)?;
        let mut wfb = WfbAccumulator::new();
        let (w, h) = frame.rgb.size();
        let dense = d
            .prediction
            .dense_probabilities(d.input.pixels.view(), w, h)?;
        wfb.add_probabilities(
            dense.view().permuted_axes([1, 2, 0]),
            sample.label.as_array().view(),
        )?;
        let report = Report::new()
            .with_wfb(&wfb)
            .with_keypoints(&eval, 0.3, PckRule::Mean);
        println!(
            "5 metrics   {} regions matched, {} missed",
            eval.matched(),
            eval.missed()
        );
        for line in report.to_markdown().lines() {
            println!("              {line}");
        }
    }

    // 6. Frames in the robot base.
    let frames = frames_in_base(&d.frames, &frame.base_from_camera);
    affkp::write_json(out.join("frames.json"), &frames)?;
    let camera_in_base = frame.base_from_camera * Point3::origin();
    println!(
        "6 frames    {} frames in the robot base (camera at {:.2?} m) in {:.2} ms -> frames.json, overlay.png",
        frames.len(),
        camera_in_base.coords.as_slice(),
        d.timings.frames_ms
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
    for (a, why) in &d.frame_errors {
        println!("              no frame for a {a} region: {why}");
    }

    // 7. Robot tasks.
    let t_plan = Instant::now();
    let robot = Robot::panda();
    let mut plans = Vec::new();
    // The stage-2 cloud in the base is the scene the motions must avoid;
    // the grasped objects (affkp_franka::grasped_object_radius_m around
    // grasp frames) and the table at the grasp are allowed contacts. The
    // frames are perceived ones: the plan rebuilds what each task needs
    // from their origins, the camera's position and the table
    // (affkp_franka::perceived).
    let config = PlanConfig {
        perceived: Some(Perceived {
            eye: camera_in_base,
            table_z_m: frame.table_z,
            ..Perceived::default()
        }),
        ..PlanConfig::default()
    };
    let points: Vec<Point3<f64>> = d
        .cloud
        .points()
        .iter()
        .map(|p| frame.base_from_camera * p)
        .collect();
    let mut obstacles = CollisionScene::new(&points, config.collision.scene)?;
    if let Some(z) = frame.table_z {
        obstacles = obstacles.with_table(z)?;
    }
    obstacles = obstacles.with_grasped_frames(&frames)?;
    for (task, frames) in tasks(&frames) {
        let t = Instant::now();
        match plan_task_in_scene(&robot, task, &frames, &Q_READY, &config, &obstacles) {
            Ok(plan) => {
                let samples = plan.trajectory.samples();
                let inside = samples.iter().all(|s| robot.limits().contains(&s.q));
                let file = format!("plan_{}.json", task.name());
                let json = serde_json::to_value(plan.report(&robot))?;
                affkp::write_json(out.join(&file), &json)?;
                println!(
                    "7 robot     {:<7} {} waypoints, {:.2} s of motion, {} samples {} the limits, planned in {:.1} ms -> {file}",
                    task.name(),
                    plan.waypoints.len(),
                    plan.trajectory.duration(),
                    samples.len(),
                    if inside { "within" } else { "OUTSIDE" },
                    ms(t)
                );
                plans.push(json);
            }
            Err(e) => println!("7 robot     {:<7} not planned: {e}", task.name()),
        }
    }
    if plans.is_empty() {
        println!("7 robot     no task: the detected affordances allow none of wrap-grasp or cut");
    }
    let plan_ms = ms(t_plan);
    let result = serde_json::json!({
        "regions": d.regions,
        "frames": frames,
        "frame": "base",
        "tasks": plans,
    });
    affkp::write_json(out.join("result.json"), &result)?;
    if opt.timings {
        let tm = d.timings;
        println!(
            "timings     cloud {:.1} ms, network {:.1} ms, voting {:.1} ms, frames {:.2} ms, IK and planning {:.1} ms; \
             perception {:.1} ms = {:.1} frames/s; whole run {:.0} ms",
            tm.cloud_ms,
            tm.network_ms,
            tm.voting_ms,
            tm.frames_ms,
            plan_ms,
            tm.cloud_ms + tm.network_ms + tm.voting_ms + tm.frames_ms,
            1e3 / (tm.cloud_ms + tm.network_ms + tm.voting_ms + tm.frames_ms),
            ms(t_all)
        );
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
fn tasks(frames: &[AffordanceFrame]) -> Vec<(Task, Vec<AffordanceFrame>)> {
    fn by(frames: &[AffordanceFrame], a: Affordance) -> impl Iterator<Item = &AffordanceFrame> {
        frames.iter().filter(move |f| f.affordance == a)
    }
    let mut tasks = Vec::new();
    for w in by(frames, Affordance::WrapGrasp) {
        tasks.push((Task::Wrap, vec![w.clone()]));
    }
    for c in by(frames, Affordance::Cut) {
        let handle = by(frames, Affordance::Grasp).min_by(|a, b| {
            let d = |f: &AffordanceFrame| {
                (f.pose.translation.vector - c.pose.translation.vector).norm()
            };
            d(a).total_cmp(&d(b))
        });
        if let Some(h) = handle {
            tasks.push((Task::Cut, vec![h.clone(), c.clone()]));
        }
    }
    tasks
}
