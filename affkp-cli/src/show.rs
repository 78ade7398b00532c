//! `affkp show`: draw a sample's labels and keypoints.

use std::path::PathBuf;

use affkp_core::CameraIntrinsics;
use affkp_data::{Sample, draw_sample};
use anyhow::{Context, Result, bail};

/// Arguments of `affkp show`.
#[derive(clap::Args)]
pub struct Args {
    /// The sample as DIR/ID (e.g. data/000003): DIR holds camera.json and
    /// ID_rgb.png, ID_depth.png, ID_label.png, ID_instance.png, ID_keypoints.json.
    #[arg(long)]
    sample: PathBuf,
    /// Output PNG.
    #[arg(long)]
    out: PathBuf,
}

/// Runs `affkp show`: writes the picture (labels in the paper's colours,
/// numbered keypoints) and prints `{"out", "regions"}` as JSON.
pub fn run(args: Args) -> Result<()> {
    let Some(id) = args.sample.file_name().and_then(|n| n.to_str()) else {
        bail!(
            "--sample {} is not of the form DIR/ID",
            args.sample.display()
        );
    };
    let dir = match args.sample.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_owned(),
        _ => PathBuf::from("."),
    };
    let camera = CameraIntrinsics::from_json_file(dir.join("camera.json"))?;
    let sample = Sample::read(&dir, id, &camera)
        .with_context(|| format!("reading sample {}", args.sample.display()))?;
    draw_sample(&sample).write(&args.out)?;
    crate::output::print(
        serde_json::json!({"out": args.out.display().to_string(), "regions": sample.regions.len()}),
    )
}
