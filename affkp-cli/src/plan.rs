//! `affkp plan`: one of the paper's four tasks from affordance frames (robot
//! base frame, the JSON `affkp frames --extrinsic` prints) to a timed joint
//! trajectory.
//!
//! What FRAMES.json must contain per task (other frames are ignored):
//! `tomato`: a `grasp` frame (the tomato; `width_m` optional) and a `contain`
//! frame (the bowl; `opening_center` optional); `cut`: a `grasp` frame (the
//! knife handle) and a `cut` frame with `contact` (and `direction`, default
//! its y axis); `scoop`: `grasp` (spoon handle), `scoop` and `contain`;
//! `wrap`: a `wrap-grasp` frame with `width_m`.
//!
//! With `--scene CLOUD.ply` (obstacle points in the robot base frame,
//! optionally `--table-z` and `--object-radius-m`) the plan is
//! collision-checked (`affkp_franka::plan_task_in_scene`): a transfer that
//! would collide detours (its waypoint gains a `via` list in the JSON), and
//! a collision that cannot be avoided is an error naming the waypoint.
//!
//! With `--eye X,Y,Z` (the camera's position in the base frame) the frames
//! are taken as perceived ones and go through `affkp_franka::perceived`
//! first (a round body's centre from the side it was seen from, a flat
//! tool's frames levelled from its two region origins, the tomato's top
//! grasp from its `wrap-grasp` frame, the cut target from a sausage's
//! `wrap-grasp` frame, the spoon pitched over the bowl); `--table-z` is
//! then also the table those bodies lie on.

use std::path::PathBuf;

use affkp_core::PointCloud;
use affkp_franka::{
    AffordanceFrame, Perceived, PlanConfig, Q_READY, Scene, Task, plan_task, plan_task_in_scene,
    takes_an_object,
};
use anyhow::{Context, Result};

use crate::fk::{RobotArg, read_joints};

/// Arguments of `affkp plan`.
#[derive(clap::Args)]
pub struct Args {
    /// Task.
    #[arg(long, value_enum)]
    task: TaskArg,
    /// Frames JSON: an array of frames in the robot base frame
    /// ({"affordance", "origin", "rotation" (row-major, columns = axes), extras}).
    #[arg(long)]
    frames: PathBuf,
    /// Robot model.
    #[arg(long, value_enum, default_value_t = RobotArg::Panda)]
    robot: RobotArg,
    /// Start joints JSON (7 numbers); default q_ready.
    #[arg(long)]
    start: Option<PathBuf>,
    /// Plan configuration JSON (affkp_franka::PlanConfig; missing fields take
    /// their defaults), e.g. {"task": {"approach_m": 0.08}, "trajectory": {"velocity_scale": 0.3}}.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Cut task: where the blade's contact point starts cutting (x,y,z in
    /// metres, base frame); default: where the knife is after lifting.
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    cut_target: Option<String>,
    /// Obstacles: a PLY point cloud in the robot base frame (metres). The
    /// plan is then collision-checked and transfers detour around them.
    #[arg(long, value_name = "CLOUD.ply")]
    scene: Option<PathBuf>,
    /// With --scene: a table at this base height (m); its points leave the
    /// obstacles and the fingertips may touch it at the grasp. With --eye:
    /// the table the perceived bodies lie on.
    #[arg(long, value_name = "Z", allow_hyphen_values = true)]
    table_z: Option<f64>,
    /// The frames are perceived, by a camera at X,Y,Z (metres, base frame):
    /// plan through affkp_franka::perceived (module docs).
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    eye: Option<String>,
    /// With --scene: points within this distance (m) of a grasp or
    /// wrap-grasp frame's origin are the object, which the fingers may
    /// touch (default: affkp_franka::grasped_object_radius_m of each frame,
    /// half its width + 4 cm, at least 8 cm, 11 cm for a wrap-grasp).
    #[arg(long, value_name = "R", requires = "scene")]
    object_radius_m: Option<f64>,
}

/// The `--task` choices.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum TaskArg {
    /// Put a tomato into a bowl.
    Tomato,
    /// Cut a sausage with a knife.
    Cut,
    /// Scoop from a bowl.
    Scoop,
    /// Wrap-grasp and lift a cup.
    Wrap,
}

/// Three finite numbers `X,Y,Z` (metres) for the flag `flag`.
fn parse_xyz(flag: &str, t: &str) -> Result<[f64; 3]> {
    let v: Vec<f64> = t
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<std::result::Result<_, _>>()
        .with_context(|| format!("{flag} {t:?}: expected X,Y,Z in metres"))?;
    anyhow::ensure!(
        v.len() == 3 && v.iter().all(|x| x.is_finite()),
        "{flag} {t:?}: expected 3 finite numbers X,Y,Z"
    );
    Ok([v[0], v[1], v[2]])
}

/// Runs `affkp plan`.
pub fn run(args: Args) -> Result<()> {
    let robot = args.robot.robot();
    let task = match args.task {
        TaskArg::Tomato => Task::Tomato,
        TaskArg::Cut => Task::Cut,
        TaskArg::Scoop => Task::Scoop,
        TaskArg::Wrap => Task::Wrap,
    };
    let start = match &args.start {
        Some(p) => read_joints(&robot, p)?,
        None => Q_READY,
    };
    let mut config: PlanConfig = match &args.config {
        Some(p) => {
            let config: PlanConfig = crate::output::read_json(p, "plan config")?;
            config
                .validate()
                .with_context(|| format!("plan config {}", p.display()))?;
            config
        }
        None => PlanConfig::default(),
    };
    if let Some(t) = &args.cut_target {
        config.task.cut_target = Some(parse_xyz("--cut-target", t)?);
    }
    anyhow::ensure!(
        args.table_z.is_none() || args.scene.is_some() || args.eye.is_some(),
        "--table-z needs --scene or --eye"
    );
    if let Some(e) = &args.eye {
        let eye = parse_xyz("--eye", e)?;
        let p = Perceived {
            eye: eye.into(),
            table_z_m: args.table_z,
            ..config.perceived.unwrap_or_default()
        };
        p.validate().context("--eye / --table-z")?;
        config.perceived = Some(p);
    }
    let frames: Vec<AffordanceFrame> = crate::output::read_json(&args.frames, "frames")?;
    let plan = match &args.scene {
        None => plan_task(&robot, task, &frames, &start, &config)?,
        Some(path) => {
            let cloud = PointCloud::read_ply(path)?;
            let mut scene = Scene::new(cloud.points(), config.collision.scene)
                .with_context(|| format!("--scene {}", path.display()))?;
            if let Some(z) = args.table_z {
                scene = scene.with_table(z).context("--table-z")?;
            }
            match args.object_radius_m {
                None => scene = scene.with_grasped_frames(&frames)?,
                Some(r) => {
                    for f in frames.iter().filter(|f| takes_an_object(f.affordance)) {
                        scene = scene
                            .with_object(&f.origin(), r)
                            .context("--object-radius-m")?;
                    }
                }
            }
            plan_task_in_scene(&robot, task, &frames, &start, &config, &scene)?
        }
    };

    // The document is derived once, in affkp-franka (`PlanReport`).
    let report = plan.report(&robot);
    let summary = &report.summary;
    crate::output::note(format_args!(
        "{task} on {}: {} waypoints, {:.2} s, {} samples, peak {:.0} % of velocity and {:.0} % of acceleration limits",
        robot.kind(),
        summary.waypoints,
        summary.duration_s,
        summary.samples,
        summary.max_velocity_fraction * 100.0,
        summary.max_acceleration_fraction * 100.0
    ));
    crate::output::print(serde_json::to_string(&report)?)
}
