//! `affkp wfb`: the weighted F-measure of one foreground map against one
//! ground-truth mask, both `.npy`.

use std::path::PathBuf;

use affkp_metrics::wfb;
use anyhow::{Context, Result};

use crate::arrays::{Map, read_map, read_mask};
use crate::output::print;

/// Arguments of `affkp wfb`.
#[derive(clap::Args)]
pub struct Args {
    /// Foreground map (H, W): float64 or float32 in [0, 1], or uint8 (read as v / 255).
    #[arg(long)]
    pred: PathBuf,
    /// Ground-truth mask (H, W): bool, or uint8 with nonzero = foreground.
    #[arg(long)]
    gt: PathBuf,
}

/// Runs `affkp wfb`: prints the score as a bare number, or `none` when the
/// ground truth has no foreground pixel.
pub fn run(args: Args) -> Result<()> {
    let gt = read_mask(&args.gt)?;
    let pred = read_map(&args.pred)?;
    let score = match &pred {
        Map::F64(a) => wfb(a.view(), gt.view()),
        Map::F32(a) => wfb(a.view(), gt.view()),
        Map::U8(a) => wfb(a.view(), gt.view()),
    }
    .with_context(|| {
        format!(
            "scoring {} against {}",
            args.pred.display(),
            args.gt.display()
        )
    })?;
    match score {
        Some(q) => print(q),
        None => print("none"),
    }
}
