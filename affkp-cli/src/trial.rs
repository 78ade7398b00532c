//! `affkp trial`: the paper's robot experiment (Table III) as simulated
//! trials in rapier3d (affkp-sim).
//!
//! Each trial `i` (seed `mix(--seed, i)`):
//!
//! 1. a scene with the task's objects at random poses on the table
//!    (`affkp_sim::TrialScene::random`), rendered to RGB-D by affkp-data's
//!    ray caster with Kinect noise, from a camera across the table;
//! 2. perception: with `--network fakp` (the default) the pipeline
//!    (cloud, FAKP-Net, voting, frames) on that image, the frames moved
//!    into the robot base; with `--network ground-truth` the scene's own
//!    frames (this checks the planner and the task rules alone);
//! 3. planning: the trial's TCP waypoints (`affkp_sim::hand_waypoints`)
//!    planned for the Panda from `Q_READY` (IK at every waypoint, joint
//!    limits), checked against the scene's point cloud and the robot
//!    itself with RRT-Connect detours (affkp-franka's
//!    `plan_waypoints_in_scene`; the grasped object's points may touch the
//!    hand, MoveIt's touch links, and the fingers may touch the table on
//!    the moves into and out of the grasp and on a knife's stroke);
//!    `--no-collisions` plans IK and limits only. A trial that cannot be
//!    planned fails with `planned: false`;
//! 4. execution: the Franka Hand's fingers driven along the timed TCP path
//!    in the physics world, and the task's success rule measured there.
//!
//! Output: `OUT/trials.jsonl` (one line per trial: `task`, `trial`,
//! `seed`, `planned`, `success`, `reason`, `perception_error_m`, `frames`
//! (how many frames perception gave), `affordances` (their names),
//! `frame_errors` (for each true frame the task uses, its `affordance` and
//! `error_m`, the distance to the nearest found frame of that affordance,
//! null when none was found; `width_m` and `true_width_m`, the gripper
//! widths of that found frame and of the true one, null where a frame has
//! none; `offset_m`, the found origin minus the true one `[x, y, z]` in the
//! robot base frame, z up, null when none was found), the rule's
//! `metrics`), `OUT/summary.md`
//! (Table III's form, also printed) and `OUT/trial-0.png` (snapshots of the
//! first trial; `--picture K` draws trial K instead, to look at a failure).

use std::io::Write;
use std::path::PathBuf;

use affkp::pipeline::{DetectConfig, detect, frames_in_base};
use affkp_core::{Affordance, CloudConfig, PointCloud};
use affkp_data::{DepthNoise, mix};
use affkp_franka::{
    AffordanceFrame, Q_READY, Robot, Scene, Task, plan_waypoints, plan_waypoints_in_scene,
};
use affkp_model::FakpModel;
use affkp_sim::{
    RenderConfig, SceneSpec, TrialConfig, TrialScene, ground_truth_frames, hand_trajectory,
    hand_waypoints, run_trial, save_trial_png,
};
use affkp_vote::VoteConfig;
use anyhow::{Context, Result, bail};

use crate::eval::NetworkArg;
use indicatif::{ProgressBar, ProgressStyle};

/// The task (the paper's Table III).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum TaskArg {
    /// Put a tomato into a bowl.
    Tomato,
    /// Cut a sausage with a knife.
    Cut,
    /// Scoop from a bowl with a spoon.
    Scoop,
    /// Wrap-grasp a cup and lift it.
    Wrap,
}

impl TaskArg {
    fn task(self) -> Task {
        match self {
            TaskArg::Tomato => Task::Tomato,
            TaskArg::Cut => Task::Cut,
            TaskArg::Scoop => Task::Scoop,
            TaskArg::Wrap => Task::Wrap,
        }
    }
}

/// Arguments of `affkp trial`.
#[derive(clap::Args)]
pub struct Args {
    /// The task.
    #[arg(long, value_enum)]
    task: TaskArg,
    /// Number of trials.
    #[arg(long, default_value_t = 30)]
    trials: usize,
    /// Master seed: trial i uses mix(seed, i).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// A model folder (default: the shipped models/fakp-small).
    #[arg(long)]
    model: Option<PathBuf>,
    /// Perception: FAKP-Net on the rendered image, or the scene's own frames
    /// (ground-truth: checks the planner and the task rules).
    #[arg(long, value_enum, default_value_t = NetworkArg::Fakp)]
    network: NetworkArg,
    /// Points sampled per image for the network (default 12,288, the
    /// collision checks' cloud). A model trained on fewer points runs on
    /// disjoint chunks of its own `num_points` (affkp_model::ChunkedNetwork)
    /// and votes on their union. The shipped model's own 4,096 leave a
    /// small object (a tomato) so few points that voting's `min_points`
    /// (then 20) often dropped its region: of 30 tomato trials (seed 0)
    /// 4,096 points planned 16, 12,288 all 30.
    #[arg(long, default_value_t = 12_288)]
    points: usize,
    /// The chunk size of the network's runs (default: the model's
    /// `num_points`; 0: the whole cloud at once).
    #[arg(long)]
    chunk: Option<usize>,
    /// Test-time mirror averaging: the model also runs on the image's
    /// mirrors and its answers are averaged (affkp_model::MirroredNetwork;
    /// 2 or 4 runs; not with `--network ground-truth`).
    #[arg(long, value_enum)]
    mirrors: Option<crate::detect::MirrorsArg>,
    /// Output folder (created): trials.jsonl, summary.md, trial-K.png.
    #[arg(long)]
    out: PathBuf,
    /// Voting parameters: a VoteConfig JSON file (missing fields take
    /// their defaults); default: the model folder's `vote.json`, else the
    /// defaults.
    #[arg(long)]
    vote: Option<PathBuf>,
    /// The hand's plan: an affkp_sim::PlanConfig JSON (task distances such
    /// as the cut's `task.cut_depth_m`, motion timing, the scoop's tilt)
    /// whose fields replace the trial's defaults; nested objects merge, so
    /// `{"task": {"cut_depth_m": 0.12}}` changes the cut's stroke alone.
    #[arg(long)]
    plan: Option<PathBuf>,
    /// The trial whose simulation is drawn to `trial-K.png` (a trial that
    /// is not planned draws nothing).
    #[arg(long, default_value_t = 0)]
    picture: usize,
    /// Check the planned motion against the scene's point cloud and the
    /// robot itself, with RRT-Connect detours around obstacles (the
    /// default; kept for scripts that name it).
    #[arg(long, conflicts_with = "no_collisions")]
    collisions: bool,
    /// Plan IK and joint limits only, without collision checks.
    #[arg(long)]
    no_collisions: bool,
}

/// The most trials one call runs.
const MAX_TRIALS: usize = 100_000;

/// Affordances whose frames the task uses (their origin errors make the
/// perception error).
fn task_affordances(task: Task) -> &'static [Affordance] {
    match task {
        Task::Tomato => &[Affordance::WrapGrasp, Affordance::Contain],
        Task::Cut => &[Affordance::Grasp, Affordance::Cut, Affordance::WrapGrasp],
        Task::Scoop => &[Affordance::Grasp, Affordance::Scoop, Affordance::Contain],
        Task::Wrap => &[Affordance::WrapGrasp],
    }
}

/// For each of the truth's frames of the task's affordances, its
/// affordance and the distance from it to the nearest predicted frame of
/// that affordance (metres; infinite when none was detected).
fn frame_errors(
    task: Task,
    truth: &[AffordanceFrame],
    found: &[AffordanceFrame],
) -> Vec<FrameError> {
    truth
        .iter()
        .filter(|t| task_affordances(task).contains(&t.affordance))
        .map(|t| {
            let nearest = found
                .iter()
                .filter(|f| f.affordance == t.affordance)
                .map(|f| ((f.origin() - t.origin()).norm(), f))
                .min_by(|a, b| a.0.total_cmp(&b.0));
            FrameError {
                affordance: t.affordance,
                error_m: nearest.map_or(f64::INFINITY, |n| n.0),
                offset_m: nearest.map(|n| (n.1.origin() - t.origin()).into()),
                width_m: nearest.and_then(|n| n.1.width_m),
                true_width_m: t.width_m,
            }
        })
        .collect()
}

/// One truth frame against the nearest perceived frame of its affordance.
struct FrameError {
    affordance: Affordance,
    /// Origin distance, metres (infinite: none of that affordance found).
    error_m: f64,
    /// Found origin minus true origin, base frame, metres.
    offset_m: Option<[f64; 3]>,
    /// The nearest perceived frame's gripper width, if it has one.
    width_m: Option<f64>,
    /// The truth frame's gripper width, if it has one.
    true_width_m: Option<f64>,
}

/// Mean of [`frame_errors`] (metres); `None` when an affordance was not
/// detected at all or the task has no such frame.
fn perception_error(errors: &[FrameError]) -> Option<f64> {
    let sum: f64 = errors.iter().map(|e| e.error_m).sum();
    (!errors.is_empty() && sum.is_finite()).then(|| sum / errors.len() as f64)
}

/// One trial's line of `trials.jsonl`, and its outcome's snapshots.
struct Record {
    line: serde_json::Value,
    success: bool,
    planned: bool,
}

fn one_trial(
    args: &Args,
    index: usize,
    net: Option<&FakpModel>,
    vote: &VoteConfig,
    sim_plan: &affkp_sim::PlanConfig,
    robot: &Robot,
    picture: bool,
) -> Result<Record> {
    let task = args.task.task();
    let seed = mix(args.seed, index as u64);
    let scene = TrialScene::random(task, &SceneSpec::default(), seed)?;
    let truth = ground_truth_frames(&scene)?;
    let base_from_camera = scene.camera_from_base.inverse();
    // The camera's image, rendered only when something looks at it (the
    // network, or the collision checks' cloud).
    let check = !args.no_collisions;
    let sample = (net.is_some() || check)
        .then(|| scene.to_data_scene().render(&DepthNoise::default(), seed));
    let image = || {
        sample
            .as_ref()
            .context("the trial's image was not rendered")
    };
    let frames = match net {
        None => truth.clone(),
        Some(m) => {
            let sample = image()?;
            let config = DetectConfig {
                num_points: args.points,
                seed,
                vote: vote.clone(),
                chunk_points: crate::detect::chunk_points(
                    args.chunk,
                    m.config().num_points,
                    args.points,
                ),
                mirrors: args.mirrors.map(Into::into),
                ..DetectConfig::default()
            };
            let d = detect(m, &sample.rgb, &sample.depth, &sample.camera, &config)?;
            frames_in_base(&d.frames, &base_from_camera)
        }
    };
    let errors = frame_errors(task, &truth, &frames);
    let error = perception_error(&errors);
    // Each truth frame's own error, by affordance (null: not detected),
    // and the gripper widths of it and of the frame perceived nearest it.
    let per_frame: Vec<serde_json::Value> = errors
        .iter()
        .map(|e| {
            serde_json::json!({
                "affordance": e.affordance.name(),
                "error_m": e.error_m.is_finite().then_some(e.error_m),
                "width_m": e.width_m,
                "true_width_m": e.true_width_m,
                "offset_m": e.offset_m,
            })
        })
        .collect();
    // What perception found, by name, in the order of `frames`.
    let found: Vec<&str> = frames.iter().map(|f| f.affordance.name()).collect();
    let fail = |planned: bool, reason: String| Record {
        line: serde_json::json!({
            "task": task.name(), "trial": index, "seed": seed, "planned": planned,
            "success": false, "reason": reason, "perception_error_m": error,
            "frames": frames.len(), "affordances": found, "frame_errors": per_frame,
        }),
        success: false,
        planned,
    };
    let eye = scene.camera_position();
    let waypoints = match hand_waypoints(task, &frames, &eye, sim_plan) {
        Ok(w) => w,
        Err(e) => return Ok(fail(false, format!("no task waypoints: {e}"))),
    };
    // The robot's plan of those waypoints (IK, limits), checked against
    // the scene's cloud unless --no-collisions.
    let franka = affkp_franka::PlanConfig::default();
    let planned = if check {
        let sample = image()?;
        let cloud = PointCloud::from_depth(
            &sample.depth,
            None,
            &sample.camera,
            &CloudConfig {
                num_points: Some(12_288),
                seed,
                ..CloudConfig::default()
            },
        )?;
        let points: Vec<_> = cloud
            .points()
            .iter()
            .map(|p| base_from_camera * p)
            .collect();
        let obstacles = Scene::new(&points, franka.collision.scene)?
            .with_table(0.0)?
            .with_grasped_frames(&frames)?;
        plan_waypoints_in_scene(robot, task, &waypoints, &Q_READY, &franka, &obstacles)
    } else {
        plan_waypoints(robot, task, &waypoints, &Q_READY, &franka)
    };
    if let Err(e) = planned {
        return Ok(fail(false, format!("planning: {e}")));
    }
    let path = match hand_trajectory(task, &frames, &eye, sim_plan) {
        Ok(p) => p,
        Err(e) => return Ok(fail(true, format!("no hand trajectory: {e}"))),
    };
    let config = TrialConfig {
        snapshots: if picture { 6 } else { 0 },
        ..TrialConfig::default()
    };
    let outcome = run_trial(task, &scene, &path, &config)?;
    if picture {
        let p = args.out.join(format!("trial-{index}.png"));
        save_trial_png(&p, &scene, &outcome.snapshots, &RenderConfig::default())
            .with_context(|| format!("cannot write {}", p.display()))?;
    }
    Ok(Record {
        line: serde_json::json!({
            "task": task.name(), "trial": index, "seed": seed, "planned": true,
            "success": outcome.success, "reason": outcome.reason,
            "perception_error_m": error, "frames": frames.len(), "affordances": found,
            "frame_errors": per_frame,
            "metrics": outcome.metrics, "sim_time_s": outcome.sim_time_s,
        }),
        success: outcome.success,
        planned: true,
    })
}

/// The trial's plan: affkp_sim's defaults, with the fields of `path` (a
/// PlanConfig JSON, nested objects merged into the defaults') in their
/// place, validated.
fn plan_config(path: Option<&std::path::Path>) -> Result<affkp_sim::PlanConfig> {
    let Some(path) = path else {
        return Ok(affkp_sim::PlanConfig::default());
    };
    let patch: serde_json::Value = crate::output::read_json(path, "--plan (a PlanConfig JSON)")?;
    let mut merged = serde_json::to_value(affkp_sim::PlanConfig::default())?;
    merge_json(&mut merged, patch);
    let plan: affkp_sim::PlanConfig = serde_json::from_value(merged).with_context(|| {
        format!(
            "{} is not a valid --plan (a PlanConfig JSON) file",
            path.display()
        )
    })?;
    plan.validate()
        .with_context(|| format!("--plan {}", path.display()))?;
    Ok(plan)
}

/// Writes `patch` into `base`: objects field by field (recursively), any
/// other value in place.
fn merge_json(base: &mut serde_json::Value, patch: serde_json::Value) {
    match (base, patch) {
        (serde_json::Value::Object(b), serde_json::Value::Object(p)) => {
            for (k, v) in p {
                match b.get_mut(&k) {
                    Some(slot) => merge_json(slot, v),
                    None => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (b, p) => *b = p,
    }
}

/// Runs `affkp trial`.
pub fn run(args: Args) -> Result<()> {
    crate::output::check_count(
        "--trials",
        args.trials,
        MAX_TRIALS,
        "a run of trials stays bounded",
    )?;
    crate::output::check_points(args.points)?;
    if args.network == NetworkArg::GroundTruth && args.mirrors.is_some() {
        bail!("--mirrors averages a model's views; the ground truth has none to average");
    }
    let net = match args.network {
        NetworkArg::GroundTruth => None,
        NetworkArg::Fakp => Some(crate::detect::load(args.model.as_deref())?),
    };
    let model_dir = net
        .is_some()
        .then(|| crate::detect::model_dir(args.model.as_deref()));
    let vote = crate::detect::vote_config(args.vote.as_deref(), model_dir.as_deref())?;
    let plan = plan_config(args.plan.as_deref())?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let jsonl = args.out.join("trials.jsonl");
    let mut file = std::fs::File::create(&jsonl)
        .with_context(|| format!("cannot create {}", jsonl.display()))?;
    let robot = Robot::panda();
    let bar = ProgressBar::new(args.trials as u64);
    bar.set_style(
        ProgressStyle::with_template("trials {bar:30} {pos}/{len} {msg} eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let (mut ok, mut planned) = (0usize, 0usize);
    for i in 0..args.trials {
        let r = match one_trial(
            &args,
            i,
            net.as_ref(),
            &vote,
            &plan,
            &robot,
            i == args.picture,
        ) {
            Ok(r) => r,
            // A scene or simulation error is this trial's failure, said in
            // its line; the run goes on.
            Err(e) => Record {
                line: serde_json::json!({
                    "task": args.task.task().name(), "trial": i,
                    "seed": mix(args.seed, i as u64), "planned": false, "success": false,
                    "reason": format!("error: {}", crate::output::message(&e)),
                    "perception_error_m": null,
                }),
                success: false,
                planned: false,
            },
        };
        ok += usize::from(r.success);
        planned += usize::from(r.planned);
        writeln!(file, "{}", r.line)
            .with_context(|| format!("cannot write {}", jsonl.display()))?;
        bar.inc(1);
        bar.set_message(format!("{ok} succeeded"));
    }
    bar.finish_and_clear();
    file.sync_all().ok();
    let perception = match args.network {
        NetworkArg::GroundTruth => "ground truth".to_owned(),
        NetworkArg::Fakp => format!(
            "FAKP-Net ({})",
            args.model
                .as_ref()
                .map_or_else(crate::detect::default_model_dir, PathBuf::clone)
                .display()
        ),
    };
    let n = args.trials;
    let rate = if n == 0 {
        0.0
    } else {
        100.0 * ok as f64 / n as f64
    };
    let md = format!(
        "| Task | Perception | Planned | Success | Rate |\n|---|---|---|---|---|\n| {} | {perception} | {planned}/{n} | {ok}/{n} | {rate:.1} % |\n",
        args.task.task().name()
    );
    affkp_core::write_bytes(args.out.join("summary.md"), md.as_bytes())?;
    crate::output::print(md.trim_end())
}
