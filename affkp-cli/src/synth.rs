//! `affkp synth`: write a synthetic RGB-D affordance data set.

use std::path::PathBuf;

use affkp_data::{SceneConfig, SynthConfig, synthesize};
use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};

/// Arguments of `affkp synth`.
#[derive(clap::Args)]
pub struct Args {
    /// Output folder (created if missing); see affkp-data's docs for the layout.
    #[arg(long)]
    out: PathBuf,
    /// Number of scenes (samples) to generate.
    #[arg(long)]
    scenes: usize,
    /// Master seed; the same seed gives the same data set.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Share of the samples listed in test.txt.
    #[arg(long, default_value_t = 0.2)]
    test_share: f64,
    /// Image width in pixels (the UMD Kinect's field of view is kept).
    #[arg(long, default_value_t = 640)]
    width: u32,
    /// Image height in pixels.
    #[arg(long, default_value_t = 480)]
    height: u32,
}

/// Runs `affkp synth`: generates the scenes in parallel with a progress bar
/// on stderr and prints `{"out", "train", "test"}` (sample counts) as JSON.
pub fn run(args: Args) -> Result<()> {
    let scene = SceneConfig::with_size(args.width, args.height).context("image size")?;
    let config = SynthConfig {
        scene,
        scenes: args.scenes,
        seed: args.seed,
        test_share: args.test_share,
    };
    let bar = ProgressBar::new(args.scenes as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} scenes, {per_sec}, eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let summary = synthesize(&args.out, &config, &|| bar.inc(1))
        .with_context(|| format!("writing the data set to {}", args.out.display()))?;
    bar.finish_and_clear();
    let report = serde_json::json!({
        "out": args.out.display().to_string(),
        "train": summary.train.len(),
        "test": summary.test.len(),
    });
    println!("{report}");
    Ok(())
}
