//! `affkp plot-metrics`: a training run's `metrics.jsonl` as a picture:
//! the training loss (the total, the keypoint term and the semantic term
//! as weighted in the total, whatever the run's `--sem-weight`) on top,
//! validation PCK@0.3 and wFb below.

use std::path::{Path, PathBuf};

use affkp_core::Affordance;
use affkp_metrics::{Series, render_line_chart};
use anyhow::{Context, Result, bail};

/// Arguments of `affkp plot-metrics`.
#[derive(clap::Args)]
pub struct Args {
    /// The `metrics.jsonl` of a training run.
    metrics: PathBuf,
    /// The PNG to write.
    #[arg(long)]
    out: PathBuf,
}

/// Runs `affkp plot-metrics`.
pub fn run(args: Args) -> Result<()> {
    plot_file(&args.metrics, &args.out)
}

/// Reads `metrics` (one JSON object per line with `epoch`, `train_loss`,
/// `train_loss_sem`, `train_loss_kp`, `val_pck_mean`, `val_wfb_mean`) and
/// writes the two charts stacked as one PNG.
pub fn plot_file(metrics: &Path, out: &Path) -> Result<()> {
    let text = std::fs::read_to_string(metrics)
        .with_context(|| format!("cannot read {}", metrics.display()))?;
    let mut rows = Vec::new();
    for (k, line) in text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
    {
        let v: serde_json::Value = serde_json::from_str(line)
            .with_context(|| format!("{} line {}: not JSON", metrics.display(), k + 1))?;
        let get = |key: &str| v[key].as_f64().unwrap_or(f64::NAN);
        rows.push([
            get("epoch"),
            get("train_loss"),
            // The semantic term as it enters the total (its weight is
            // the run's --sem-weight): total - kp.
            get("train_loss") - get("train_loss_kp"),
            get("train_loss_kp"),
            get("val_pck_mean") / 100.0,
            get("val_wfb_mean"),
        ]);
    }
    if rows.is_empty() {
        bail!("{}: no epochs yet", metrics.display());
    }
    let series = |name: &str, color: [u8; 3], col: usize| Series {
        name: name.into(),
        color,
        points: rows.iter().map(|r| (r[0], r[col])).collect(),
    };
    let last = rows.iter().map(|r| r[0]).fold(1.0, f64::max);
    let first = rows
        .iter()
        .map(|r| r[0])
        .fold(f64::INFINITY, f64::min)
        .min(last - 1.0)
        .max(0.0);
    let max_loss = rows
        .iter()
        .map(|r| r[1])
        .filter(|x| x.is_finite())
        .fold(0.0, f64::max);
    let top = render_line_chart(
        "TRAIN LOSS",
        "EPOCH",
        (first, last),
        (0.0, max_loss * 1.05),
        &[
            series("total", [20, 20, 20], 1),
            series("weighted sem", Affordance::Grasp.color(), 2),
            series("kp", Affordance::Scoop.color(), 3),
        ],
    );
    let bottom = render_line_chart(
        "VALIDATION",
        "EPOCH",
        (first, last),
        (0.0, 1.0),
        &[
            series("pck/100", Affordance::Cut.color(), 4),
            series("wfb", Affordance::Pound.color(), 5),
        ],
    );
    let stacked = ndarray::concatenate(
        ndarray::Axis(0),
        &[top.as_array().view(), bottom.as_array().view()],
    )
    .context("the two charts have one width")?;
    affkp_core::RgbImage::from_array(stacked)?
        .write(out)
        .with_context(|| format!("cannot write {}", out.display()))
}
