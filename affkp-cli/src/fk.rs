//! `affkp fk`: joint vectors to flange or TCP poses (Panda / FR3), plus the
//! file helpers that `affkp ik` and `affkp plan` share.

use std::path::{Path, PathBuf};

use affkp_franka::{EndFrame, Joints, Robot, joints_from_slice, to_row_major};
use anyhow::{Context, Result};

/// Arguments of `affkp fk`.
#[derive(clap::Args)]
pub struct Args {
    /// Joints JSON: an array of 7-element joint vectors (radians).
    #[arg(long)]
    joints: PathBuf,
    /// Robot model.
    #[arg(long, value_enum, default_value_t = RobotArg::Panda)]
    robot: RobotArg,
    /// Which pose to print: the flange (O_T_F) or the Franka Hand TCP (O_T_EE).
    #[arg(long, value_enum, default_value_t = FrameArg::Tcp)]
    frame: FrameArg,
}

/// The `--robot` choices.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum RobotArg {
    /// Franka Emika Panda.
    Panda,
    /// Franka Research 3.
    Fr3,
}

impl RobotArg {
    /// The model with the Franka Hand TCP.
    pub fn robot(self) -> Robot {
        match self {
            Self::Panda => Robot::panda(),
            Self::Fr3 => Robot::fr3(),
        }
    }
}

/// The `--frame` choices.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum FrameArg {
    /// The flange.
    Flange,
    /// The Franka Hand TCP (flange * Rz(-pi/4) Tz(0.1034)).
    Tcp,
}

impl From<FrameArg> for EndFrame {
    fn from(f: FrameArg) -> Self {
        match f {
            FrameArg::Flange => EndFrame::Flange,
            FrameArg::Tcp => EndFrame::Tcp,
        }
    }
}

/// Checks a joint vector: 7 finite numbers strictly within the robot's
/// position limits ([`Robot::check_joints`], the check `plan` applies to
/// its start too).
pub fn checked_joints(robot: &Robot, q: &[f64]) -> Result<Joints> {
    let q = joints_from_slice(q)?;
    robot.check_joints(&q)?;
    Ok(q)
}

/// Reads one joint vector (7 finite numbers within `robot`'s limits).
pub fn read_joints(robot: &Robot, path: &Path) -> Result<Joints> {
    let v: Vec<f64> = crate::output::read_json(path, "joint vector (7 numbers)")?;
    checked_joints(robot, &v).with_context(|| format!("joint vector in {}", path.display()))
}

/// Runs `affkp fk`.
pub fn run(args: Args) -> Result<()> {
    let robot = args.robot.robot();
    let qs: Vec<Vec<f64>> = crate::output::read_json(&args.joints, "joint vectors")?;
    let mut out = Vec::with_capacity(qs.len());
    for (i, q) in qs.iter().enumerate() {
        let q = checked_joints(&robot, q)
            .with_context(|| format!("joint vector {i} in {}", args.joints.display()))?;
        out.push(to_row_major(&robot.fk(&q, args.frame.into())));
    }
    crate::output::print(serde_json::to_string(&out)?)
}
