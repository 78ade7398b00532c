//! `affkp ik`: flange or TCP poses to joint vectors, analytic (He & Liu, q7
//! sweep) or numerical (Levenberg-Marquardt), one result object per pose.

use std::path::PathBuf;
use std::time::Instant;

use affkp_franka::{AnalyticIk, NumericIk, Q_READY, from_row_major};
use anyhow::Result;
use serde_json::{Value, json};

use crate::fk::{FrameArg, RobotArg, read_joints};

/// Arguments of `affkp ik`.
#[derive(clap::Args)]
pub struct Args {
    /// Poses JSON: an array of 4x4 row-major matrices [[...],[...],[...],[0,0,0,1]].
    #[arg(long)]
    poses: PathBuf,
    /// Robot model.
    #[arg(long, value_enum, default_value_t = RobotArg::Panda)]
    robot: RobotArg,
    /// Which frame the poses are of: the flange or the Franka Hand TCP.
    #[arg(long, value_enum, default_value_t = FrameArg::Tcp)]
    frame: FrameArg,
    /// Current joints JSON (7 numbers), used for every pose; default q_ready.
    /// The analytic solver starts its q7 sweep at its q7.
    #[arg(long)]
    start: Option<PathBuf>,
    /// Solver.
    #[arg(long, value_enum, default_value_t = Solver::Analytic)]
    solver: Solver,
}

/// The `--solver` choices.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum Solver {
    /// He & Liu 2021 with a q7 sweep, best-ranked solution.
    Analytic,
    /// Damped least squares / Levenberg-Marquardt with restarts.
    Numeric,
}

/// Runs `affkp ik`.
pub fn run(args: Args) -> Result<()> {
    let robot = args.robot.robot();
    let start = match &args.start {
        Some(p) => read_joints(&robot, p)?,
        None => Q_READY,
    };
    let poses: Vec<[[f64; 4]; 4]> =
        crate::output::read_json(&args.poses, "poses (4x4 row-major matrices)")?;
    let analytic = AnalyticIk::default();
    let numeric = NumericIk::default();
    let frame = args.frame.into();
    let out: Vec<Value> = poses
        .iter()
        .map(|rows| {
            let t0 = Instant::now();
            let result = from_row_major(rows).and_then(|pose| match args.solver {
                Solver::Analytic => analytic.solve(&robot, &pose, frame, &start),
                Solver::Numeric => numeric.solve(&robot, &pose, frame, &start),
            });
            let time_us = t0.elapsed().as_secs_f64() * 1e6;
            match result {
                Ok(s) => json!({"ok": true, "q": s.q, "pos_err_m": s.pos_err_m, "rot_err_rad": s.rot_err_rad, "time_us": time_us}),
                Err(e) => json!({"ok": false, "error": e.to_string(), "time_us": time_us}),
            }
        })
        .collect();
    crate::output::print(serde_json::to_string(&out)?)
}
