//! `affkp cloud`: RGB-D image to a PLY point cloud with normals.

use std::path::PathBuf;

use anyhow::Result;

/// Arguments of `affkp cloud`.
#[derive(clap::Args)]
pub struct Args {
    /// RGB image (PNG or JPEG).
    #[arg(long)]
    rgb: PathBuf,
    /// Depth image (16-bit PNG, millimetres).
    #[arg(long)]
    depth: PathBuf,
    /// Camera intrinsics JSON.
    #[arg(long)]
    camera: PathBuf,
    /// Output PLY file.
    #[arg(long)]
    out: PathBuf,
    /// Number of points to sample.
    #[arg(long, default_value_t = 12288)]
    points: usize,
    /// Seed of the sampling.
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

/// Runs `affkp cloud`.
pub fn run(args: Args) -> Result<()> {
    let _ = args;
    anyhow::bail!("affkp cloud is being written")
}
