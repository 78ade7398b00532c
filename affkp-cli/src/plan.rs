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

use std::path::PathBuf;

use affkp_franka::{PlanConfig, Q_READY, Task, TaskFrame, plan_task, to_row_major};
use anyhow::{Context, Result};
use serde_json::{Value, json};

use crate::fk::{RobotArg, read_joints, read_json};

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
            let config: PlanConfig = read_json(p)?;
            config
                .validate()
                .with_context(|| format!("plan config {}", p.display()))?;
            config
        }
        None => PlanConfig::default(),
    };
    if let Some(t) = &args.cut_target {
        let v: Vec<f64> = t
            .split(',')
            .map(|x| x.trim().parse::<f64>())
            .collect::<std::result::Result<_, _>>()
            .with_context(|| format!("--cut-target {t:?}: expected X,Y,Z in metres"))?;
        anyhow::ensure!(
            v.len() == 3 && v.iter().all(|x| x.is_finite()),
            "--cut-target {t:?}: expected 3 finite numbers X,Y,Z"
        );
        config.task.cut_target = Some([v[0], v[1], v[2]]);
    }
    let frames: Vec<TaskFrame> = read_json(&args.frames)?;
    let plan = plan_task(&robot, task, &frames, &start, &config)?;

    let times = plan.trajectory.waypoint_times();
    let waypoints: Vec<Value> = plan
        .waypoints
        .iter()
        .enumerate()
        .map(|(i, w)| {
            json!({
                "name": w.waypoint.name,
                "time": times[i + 1],
                "tcp": to_row_major(&w.waypoint.pose),
                "q": w.q,
                "gripper": w.waypoint.gripper,
                "dwell_s": w.waypoint.dwell_s,
            })
        })
        .collect();
    let samples = plan.trajectory.samples();
    let l = robot.limits();
    let (mut v_ratio, mut a_ratio) = (0.0f64, 0.0f64);
    for s in &samples {
        let (lo, up) = l.velocity_bounds(&s.q);
        for i in 0..7 {
            let bound = if s.dq[i] >= 0.0 { up[i] } else { -lo[i] };
            if s.dq[i] != 0.0 {
                v_ratio = v_ratio.max(s.dq[i].abs() / bound);
            }
            a_ratio = a_ratio.max(s.ddq[i].abs() / l.ddq_max[i]);
        }
    }
    let trajectory: Vec<Value> = samples
        .iter()
        .map(|s| json!({"time": s.t, "q": s.q, "dq": s.dq}))
        .collect();
    let summary = json!({
        "waypoints": plan.waypoints.len(),
        "samples": samples.len(),
        "duration_s": plan.trajectory.duration(),
        "max_velocity_fraction": v_ratio,
        "max_acceleration_fraction": a_ratio,
        "max_pos_err_m": plan.waypoints.iter().map(|w| w.pos_err_m).fold(0.0, f64::max),
        "max_rot_err_rad": plan.waypoints.iter().map(|w| w.rot_err_rad).fold(0.0, f64::max),
    });
    crate::output::note(format_args!(
        "{task} on {}: {} waypoints, {:.2} s, {} samples, peak {:.0} % of velocity and {:.0} % of acceleration limits",
        robot.kind(),
        plan.waypoints.len(),
        plan.trajectory.duration(),
        samples.len(),
        v_ratio * 100.0,
        a_ratio * 100.0
    ));
    let out = json!({
        "task": task.name(),
        "robot": robot.kind().name(),
        "start": plan.start,
        "waypoints": waypoints,
        "trajectory": trajectory,
        "summary": summary,
    });
    crate::output::print(serde_json::to_string(&out)?)
}
