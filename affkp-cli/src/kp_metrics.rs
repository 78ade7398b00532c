//! `affkp kp-metrics`: NMSE and PCK3D of predicted keypoints against ground
//! truth, printed as the evaluation report's JSON.

use std::path::PathBuf;

use affkp_metrics::{
    GtSet, MetricsError, PckRule, PredSet, Report, evaluate_keypoints, write_pck_curves_png,
};
use anyhow::Result;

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

/// Runs `affkp kp-metrics`.
pub fn run(args: Args) -> Result<()> {
    if !args.threshold.is_finite() || args.threshold < 0.0 {
        return Err(MetricsError::InvalidThreshold(args.threshold).into());
    }
    let gt: GtSet = crate::output::read_json(&args.gt, "ground-truth")?;
    let pred: PredSet = crate::output::read_json(&args.pred, "predictions")?;
    let eval = evaluate_keypoints(&gt.images, &pred.images)?;
    if let Some(path) = &args.plot {
        write_pck_curves_png(&eval, args.rule, path)?;
    }
    let report = Report::new().with_keypoints(&eval, args.threshold, args.rule);
    if args.markdown {
        crate::output::print_raw(report.to_markdown())
    } else {
        crate::output::print(serde_json::to_string_pretty(&report)?)
    }
}
