//! `affkp vote`: per-point classes and keypoint offsets (`.npy`) to
//! affordance regions (JSON).

use std::path::PathBuf;

use affkp_vote::{PointClasses, VoteConfig, vote_with_report};
use anyhow::{Context, Result};

use crate::arrays::{Classes, read_classes, read_f64_2d, read_f64_3d};
use crate::output::{note, print};

/// Arguments of `affkp vote`.
#[derive(clap::Args)]
pub struct Args {
    /// Points, an (N, 3) float64 or float32 array (metres, camera frame).
    #[arg(long)]
    points: PathBuf,
    /// Class probabilities (N, 7) float64/float32 in label order, or hard labels (N,) uint8/int32/int64.
    #[arg(long)]
    probs: PathBuf,
    /// Offsets (N, 4, 3) float64/float32: offsets[i][j] = kp_j - point_i, so the vote is point + offset.
    #[arg(long)]
    offsets: PathBuf,
    /// Voting parameters as JSON (affkp_vote::VoteConfig fields; missing ones take defaults).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Also print each region's member point indices.
    #[arg(long)]
    members: bool,
}

/// Runs `affkp vote`: prints the regions as a JSON array of
/// `{"affordance", "keypoints", "score", "points"}` (plus `"members"` with
/// `--members`); a note on stderr counts skipped non-finite points.
pub fn run(args: Args) -> Result<()> {
    let mut config = match &args.config {
        Some(path) => {
            let config: VoteConfig = crate::output::read_json(path, "vote config")?;
            config
                .validate()
                .with_context(|| format!("vote config {}", path.display()))?;
            config
        }
        None => VoteConfig::default(),
    };
    config.keep_members = args.members;
    let points = read_f64_2d(&args.points, "(N, 3) float64 or float32 points")?;
    let offsets = read_f64_3d(&args.offsets, "(N, 4, 3) float64 or float32 offsets")?;
    let classes = read_classes(&args.probs)?;
    let classes_view = match &classes {
        Classes::Probs(p) => PointClasses::Probabilities(p.view()),
        Classes::Labels(l) => PointClasses::Labels(l),
    };
    let report = vote_with_report(points.view(), classes_view, offsets.view(), &config)
        .context("voting failed")?;
    if report.skipped_points > 0 {
        note(format_args!(
            "note: {} foreground points skipped (non-finite point or vote)",
            report.skipped_points
        ));
    }
    print(serde_json::to_string_pretty(&report.regions)?)
}
