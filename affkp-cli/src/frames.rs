//! `affkp frames`: regions (keypoint quadruplets) to executable frames.

use std::path::PathBuf;

use affkp_core::Region;
use affkp_core::nalgebra;
use affkp_frames::{
    AffordanceFrame, FrameTolerance, Preference, frame_from_with, isometry_from_rows,
    natural_symmetry, preferred_frame,
};
use anyhow::{Context, Result, bail};

/// Arguments of `affkp frames`.
#[derive(clap::Args)]
pub struct Args {
    /// Regions JSON: an array of regions as `affkp vote` prints them
    /// ({"affordance", "keypoints": [[x,y,z] x4], ...}), camera frame, metres.
    #[arg(long)]
    regions: PathBuf,
    /// Extrinsic JSON: base_T_camera as a 4x4 row-major matrix
    /// [[...],[...],[...],[0,0,0,1]]; frames are printed in the base frame.
    #[arg(long)]
    extrinsic: Option<PathBuf>,
    /// Use the keypoints exactly in the given order. By default, for
    /// affordances with interchangeable keypoint pairs (grasp and scoop
    /// kp3/kp4, contain both pairs, wrap-grasp kp1/kp2) the ordering whose
    /// approach axis (x for contain and scoop, z otherwise) best follows
    /// --prefer is used.
    #[arg(long, conflicts_with = "prefer")]
    exact: bool,
    /// Where approach axes should point: `camera` (toward the camera) or
    /// `up` (along the base's +z; needs --extrinsic).
    #[arg(long, value_enum, default_value_t = Prefer::Camera)]
    prefer: Prefer,
    /// Keypoint pairs not farther apart than this (metres) are degenerate.
    #[arg(long, default_value_t = FrameTolerance::default().min_separation_m)]
    min_separation_m: f64,
    /// A Gram-Schmidt pair within this angle (degrees) of the task axis is degenerate.
    #[arg(long, default_value_t = FrameTolerance::default().min_angle_rad.to_degrees())]
    min_angle_deg: f64,
}

/// The `--prefer` choices.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum Prefer {
    /// Toward the camera centre.
    Camera,
    /// Along the robot base's +z ("approach from above").
    Up,
}

/// Runs `affkp frames`: prints a JSON array with one frame per region, in
/// the shared frame form (affordance, origin, rotation, quaternion, extras).
pub fn run(args: Args) -> Result<()> {
    let tolerance = FrameTolerance {
        min_separation_m: args.min_separation_m,
        min_angle_rad: args.min_angle_deg.to_radians(),
    };
    tolerance.validate()?;
    let regions: Vec<Region> = crate::output::read_json(&args.regions, "regions")?;
    let base_t_camera = match &args.extrinsic {
        Some(path) => {
            let rows: [[f64; 4]; 4] =
                crate::output::read_json(path, "extrinsic (a 4x4 row-major matrix)")?;
            Some(
                isometry_from_rows(&rows)
                    .with_context(|| format!("extrinsic {}", path.display()))?,
            )
        }
        None => None,
    };
    // Frames are chosen in the camera frame, where the keypoints are (the
    // camera sits at its origin), and then moved; "up" is the base's +z
    // seen from the camera, R^T e_z.
    let preference = match (args.prefer, &base_t_camera) {
        (Prefer::Camera, _) => Preference::default(),
        (Prefer::Up, Some(t)) => {
            Preference::AlongDirection(t.rotation.inverse() * nalgebra::Vector3::z())
        }
        (Prefer::Up, None) => bail!("--prefer up needs --extrinsic (where is up?)"),
    };
    let frames = regions
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let frame = if args.exact {
                frame_from_with(r.affordance, &r.keypoints, &tolerance)
            } else {
                preferred_frame(
                    r.affordance,
                    &r.keypoints,
                    natural_symmetry(r.affordance),
                    &preference,
                    &tolerance,
                )
            }
            .with_context(|| format!("region {i} ({})", r.affordance))?;
            Ok(match &base_t_camera {
                Some(t) => frame.transformed(t),
                None => frame,
            })
        })
        .collect::<Result<Vec<AffordanceFrame>>>()?;
    crate::output::print(serde_json::to_string_pretty(&frames)?)
}
