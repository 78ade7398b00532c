//! `affkp synth`: write a synthetic RGB-D affordance data set.

use std::path::PathBuf;

use affkp_core::{MAX_IMAGE_PIXELS, MAX_IMAGE_SIDE};
use affkp_data::{MAX_SCENES, SceneConfig, SynthConfig, ToolCategory, synthesize};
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
    /// The tool categories scenes draw from, comma-separated names
    /// (`knife,sausage,...`), or `all` (the 15 UMD-like categories and the
    /// sausage); default: the 15 categories without the sausage, so that
    /// data sets written before it keep their seeds.
    #[arg(long)]
    categories: Option<String>,
}

/// The categories `--categories` names.
fn parse_categories(spec: &str) -> Result<Vec<ToolCategory>> {
    if spec.trim().eq_ignore_ascii_case("all") {
        return Ok(ToolCategory::ALL.to_vec());
    }
    let mut out = Vec::new();
    for name in spec.split(',') {
        let c: ToolCategory = name.parse().map_err(|_| {
            let allowed: Vec<&str> = ToolCategory::ALL.iter().map(|c| c.name()).collect();
            crate::output::bad_flag(
                "--categories",
                name,
                format!("allowed: all, or names from {}", allowed.join(", ")),
            )
        })?;
        if !out.contains(&c) {
            out.push(c);
        }
    }
    Ok(out)
}

/// Runs `affkp synth`: generates the scenes in parallel with a progress bar
/// on stderr and prints `{"out", "train", "test"}` (sample counts) as JSON.
pub fn run(args: Args) -> Result<()> {
    crate::output::check_count(
        "--scenes",
        args.scenes,
        MAX_SCENES,
        "sample ids have six digits",
    )?;
    for (flag, v) in [("--width", args.width), ("--height", args.height)] {
        if v == 0 || v > MAX_IMAGE_SIDE {
            return Err(crate::output::bad_flag(
                flag,
                v,
                format!("must be in 1..={MAX_IMAGE_SIDE} pixels"),
            ));
        }
    }
    let pixels = u64::from(args.width) * u64::from(args.height);
    if pixels > MAX_IMAGE_PIXELS {
        return Err(crate::output::bad_flag(
            "--width x --height",
            format!("{}x{}", args.width, args.height),
            format!("at most {MAX_IMAGE_PIXELS} pixels in all"),
        ));
    }
    if !(0.0..=1.0).contains(&args.test_share) {
        return Err(crate::output::bad_flag(
            "--test-share",
            args.test_share,
            "the test share must be in [0, 1]",
        ));
    }
    let mut scene = SceneConfig::with_size(args.width, args.height)?;
    if let Some(spec) = &args.categories {
        scene.categories = parse_categories(spec)?;
    }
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
    let summary = synthesize(&args.out, &config, &|| bar.inc(1)).with_context(|| {
        bar.abandon();
        format!(
            "writing the data set to {} (incomplete: it has no train.txt / test.txt, which are written last)",
            args.out.display()
        )
    })?;
    bar.finish_and_clear();
    let report = serde_json::json!({
        "out": args.out.display().to_string(),
        "train": summary.train.len(),
        "test": summary.test.len(),
    });
    crate::output::print(report)
}
