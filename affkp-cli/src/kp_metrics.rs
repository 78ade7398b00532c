//! `affkp kp-metrics`: NMSE and PCK3D of predicted keypoints against ground
//! truth, printed as the evaluation report's JSON.

use std::path::{Path, PathBuf};

use affkp_metrics::{
    GtSet, MetricsError, PckRule, PredSet, Report, evaluate_keypoints, write_pck_curves_png,
};
use anyhow::{Context, Result};

/// Arguments of `affkp kp-metrics`.
#[derive(clap::Args)]
pub struct Args {
    /// Predictions JSON: {"images": [{"name": ..., "regions": [region, ...]}]}.
    #[arg(long)]
    pred: PathBuf,
    /// Ground-truth JSON: {"images": [{"name": ..., "regions": [{"affordance", "keypoints", "symmetry"}]}]}.
    #[arg(long)]
    gt: PathBuf,
    /// PCK threshold in units of d_aff.
    #[arg(long, default_value_t = 0.3, allow_negative_numbers = true)]
    threshold: f64,
    /// When a quadruplet is correct: mean of its four errors, all four, or count keypoints.
    #[arg(long, default_value_t = PckRule::Mean)]
    rule: PckRule,
    /// Also write the PCK curves (thresholds 0..1) as a PNG picture.
    #[arg(long)]
    plot: Option<PathBuf>,
    /// Print the report as Markdown (the paper's tables) instead of JSON.
    #[arg(long)]
    markdown: bool,
}

fn read_json<T: serde::de::DeserializeOwned>(path: &Path, what: &str) -> Result<T> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    serde_json::from_str(&text)
        .with_context(|| format!("{} is not a valid {what} file", path.display()))
}

/// Runs `affkp kp-metrics`.
pub fn run(args: Args) -> Result<()> {
    if !args.threshold.is_finite() || args.threshold < 0.0 {
        return Err(MetricsError::InvalidThreshold(args.threshold).into());
    }
    let gt: GtSet = read_json(&args.gt, "ground-truth")?;
    let pred: PredSet = read_json(&args.pred, "predictions")?;
    let eval = evaluate_keypoints(&gt.images, &pred.images)?;
    if let Some(path) = &args.plot {
        write_pck_curves_png(&eval, args.rule, path)?;
    }
    let report = Report::new().with_keypoints(&eval, args.threshold, args.rule);
    if args.markdown {
        print!("{}", report.to_markdown());
    } else {
        println!("{}", serde_json::to_string_pretty(&report)?);
    }
    Ok(())
}
