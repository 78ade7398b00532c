//! `affkp cloud`: RGB-D image to a PLY point cloud with normals.

use std::path::PathBuf;

use affkp_core::{
    CameraIntrinsics, CloudConfig, DepthImage, MAX_CLOUD_POINTS, PlyFormat, PointCloud, RgbImage,
};
use anyhow::{Context, Result};

use crate::output::{check_count, print};

/// Arguments of `affkp cloud`.
#[derive(clap::Args)]
pub struct Args {
    /// RGB image (PNG or JPEG), the camera's size.
    #[arg(long)]
    rgb: PathBuf,
    /// Depth image registered to the RGB image: a 16-bit greyscale PNG
    /// (millimetres unless --depth-scale-m says otherwise, 0 = no depth) or
    /// a `.npy` [H, W] array (float metres, or integer millimetres).
    #[arg(long)]
    depth: PathBuf,
    /// Metres per stored depth unit (RealSense D405: 0.0001); default: 0.001
    /// for PNG and integer arrays, 1 for float arrays.
    #[arg(long)]
    depth_scale_m: Option<f64>,
    /// Camera intrinsics JSON: {"fx", "fy", "cx", "cy", "width", "height"}.
    #[arg(long)]
    camera: PathBuf,
    /// Output PLY file (x y z, nx ny nz, red green blue).
    #[arg(long)]
    out: PathBuf,
    /// Number of points to sample (PVN3D uses 12288); 0 keeps every valid pixel.
    #[arg(long, default_value_t = 12288)]
    points: usize,
    /// Seed of the sampling.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Depths above this many millimetres are treated as missing.
    #[arg(long, default_value_t = 2000)]
    max_depth_mm: u16,
    /// Write ASCII PLY instead of binary little-endian.
    #[arg(long)]
    ascii: bool,
}

/// Runs `affkp cloud`.
pub fn run(args: Args) -> Result<()> {
    check_count(
        "--points",
        args.points,
        MAX_CLOUD_POINTS,
        "PVN3D samples 12288; wrap padding repeats valid pixels up to the limit",
    )?;
    let camera = CameraIntrinsics::from_json_file(&args.camera)?;
    let depth = DepthImage::read_scaled(&args.depth, args.depth_scale_m)?;
    let rgb = RgbImage::read(&args.rgb)?;
    let config = CloudConfig {
        num_points: (args.points > 0).then_some(args.points),
        max_depth_mm: args.max_depth_mm,
        seed: args.seed,
        ..CloudConfig::default()
    };
    let cloud = PointCloud::from_depth(&depth, Some(&rgb), &camera, &config)
        .with_context(|| format!("building a cloud from {}", args.depth.display()))?;
    let format = if args.ascii {
        PlyFormat::Ascii
    } else {
        PlyFormat::BinaryLittleEndian
    };
    cloud.write_ply(&args.out, format)?;
    print(serde_json::json!({
        "points": cloud.len(),
        "out": args.out.display().to_string(),
    }))
}
