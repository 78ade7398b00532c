//! `affkp detect`: regions, frames and an overlay picture from one RGB-D
//! frame, with the shipped model or a model folder.

use std::path::{Path, PathBuf};

use affkp::pipeline::{DetectConfig, detect, draw_overlay, frames_in_base, model_vote_config};
use affkp_core::{CameraIntrinsics, DepthImage, RgbImage, write_json};
use affkp_frames::isometry_from_rows;
use affkp_model::FakpModel;
use affkp_vote::VoteConfig;
use anyhow::{Context, Result, bail};

/// Arguments of `affkp detect`.
#[derive(clap::Args)]
pub struct Args {
    /// RGB image (8-bit PNG or JPEG), registered to the depth image.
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
    /// Camera intrinsics JSON (`fx, fy, cx, cy, width, height`).
    #[arg(long)]
    camera: PathBuf,
    /// A model folder (config.json + model.bpk); default: the shipped `models/fakp-small`.
    #[arg(long)]
    model: Option<PathBuf>,
    /// A 4x4 row-major pose (JSON) of the camera in the robot base: frames are written in the base.
    #[arg(long)]
    extrinsic: Option<PathBuf>,
    /// Output folder: regions.json, frames.json, overlay.png.
    #[arg(long)]
    out: PathBuf,
    /// Seed of the point sampling.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Voting parameters: a VoteConfig JSON file (missing fields take
    /// their defaults); default: the model folder's `vote.json`, else the
    /// defaults.
    #[arg(long)]
    vote: Option<PathBuf>,
    /// Points sampled from the depth image (default: the model's
    /// `num_points`). More than that run the model on disjoint chunks of
    /// its own size (see --chunk) and vote on their union: 12,288 find
    /// small parts that 4,096 leave too sparse to vote.
    #[arg(long)]
    points: Option<usize>,
    /// The chunk size of the network's runs (default: the model's
    /// `num_points`; 0: the whole cloud at once).
    #[arg(long)]
    chunk: Option<usize>,
    /// Test-time mirror averaging: the model also runs on the image's
    /// mirrors and its answers are averaged (affkp_model::MirroredNetwork;
    /// 2 or 4 runs).
    #[arg(long, value_enum)]
    mirrors: Option<MirrorsArg>,
}

/// The shipped model folder: `$AFFKP_MODEL`, else `models/fakp-small` of
/// this source tree.
pub fn default_model_dir() -> PathBuf {
    std::env::var_os("AFFKP_MODEL").map_or_else(
        || Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/fakp-small"),
        PathBuf::from,
    )
}

/// `--model` or the shipped model's folder.
pub fn model_dir(model: Option<&Path>) -> PathBuf {
    model.map_or_else(default_model_dir, Path::to_path_buf)
}

/// Loads `--model` or the shipped model, naming the folder on failure.
pub fn load(model: Option<&Path>) -> Result<FakpModel> {
    let dir = model_dir(model);
    FakpModel::load(&dir)
        .with_context(|| format!("--model {}: not a usable model folder", dir.display()))
}

/// The voting parameters: `--vote FILE` (a VoteConfig JSON, missing fields
/// defaulted), else those the model folder ships (its `vote.json`, see
/// `affkp::pipeline::model_vote_config`), else the defaults (`model_dir`
/// `None`: the ground truth).
pub fn vote_config(vote: Option<&Path>, model_dir: Option<&Path>) -> Result<VoteConfig> {
    let config = match (vote, model_dir) {
        (Some(path), _) => {
            let c: VoteConfig = crate::output::read_json(path, "--vote (a VoteConfig JSON)")?;
            c.validate()
                .with_context(|| format!("--vote {}", path.display()))?;
            c
        }
        (None, Some(dir)) => model_vote_config(dir)
            .with_context(|| format!("the voting parameters of {}", dir.display()))?,
        (None, None) => VoteConfig::default(),
    };
    Ok(config)
}

/// Test-time mirror averaging (`--mirrors`, affkp_model::Mirrors).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum MirrorsArg {
    /// The image and its left-right mirror (2 runs).
    LeftRight,
    /// The image and its up-down mirror (2 runs).
    UpDown,
    /// The image, both mirrors and the half turn (4 runs).
    All,
}

impl From<MirrorsArg> for affkp_model::Mirrors {
    fn from(m: MirrorsArg) -> Self {
        match m {
            MirrorsArg::LeftRight => affkp_model::Mirrors::LeftRight,
            MirrorsArg::UpDown => affkp_model::Mirrors::UpDown,
            MirrorsArg::All => affkp_model::Mirrors::All,
        }
    }
}

/// The chunk size a model runs in (`DetectConfig::chunk_points`):
/// `--chunk`, else the model's own `num_points`; `None` where it would not
/// split a cloud of `points` (0 turns chunks off).
pub fn chunk_points(chunk: Option<usize>, model_points: usize, points: usize) -> Option<usize> {
    Some(chunk.unwrap_or(model_points)).filter(|&c| c > 0 && c < points)
}

/// Runs `affkp detect`.
pub fn run(args: Args) -> Result<()> {
    let camera = CameraIntrinsics::from_json_file(&args.camera)
        .with_context(|| format!("--camera {}", args.camera.display()))?;
    let rgb = RgbImage::read(&args.rgb).with_context(|| format!("--rgb {}", args.rgb.display()))?;
    let depth = DepthImage::read_scaled(&args.depth, args.depth_scale_m)
        .with_context(|| format!("--depth {}", args.depth.display()))?;
    if rgb.size() != depth.size() {
        bail!(
            "--rgb is {}x{} but --depth is {}x{}: the images must be registered, of one size",
            rgb.width(),
            rgb.height(),
            depth.width(),
            depth.height()
        );
    }
    let base_from_camera = match &args.extrinsic {
        Some(p) => {
            let rows: [[f64; 4]; 4] =
                crate::output::read_json(p, "--extrinsic (a 4x4 row-major matrix)")?;
            Some(
                isometry_from_rows(&rows)
                    .with_context(|| format!("--extrinsic {}", p.display()))?,
            )
        }
        None => None,
    };
    if let Some(n) = args.points {
        crate::output::check_points(n)?;
    }
    let model = load(args.model.as_deref())?;
    let num_points = args.points.unwrap_or(model.config().num_points);
    let config = DetectConfig {
        num_points,
        chunk_points: chunk_points(args.chunk, model.config().num_points, num_points),
        mirrors: args.mirrors.map(Into::into),
        seed: args.seed,
        vote: vote_config(
            args.vote.as_deref(),
            Some(&model_dir(args.model.as_deref())),
        )?,
        ..DetectConfig::default()
    };
    let d = detect(&model, &rgb, &depth, &camera, &config)?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let labels = d.label_image()?;
    let overlay = draw_overlay(&rgb, &labels, &d.regions, &d.frames, &camera);
    let frames = match &base_from_camera {
        Some(t) => frames_in_base(&d.frames, t),
        None => d.frames.clone(),
    };
    write_json(args.out.join("regions.json"), &d.regions)?;
    write_json(args.out.join("frames.json"), &frames)?;
    overlay.write(args.out.join("overlay.png"))?;
    crate::output::print(serde_json::json!({
        "out": args.out.display().to_string(),
        "regions": d.regions.len(),
        "frames": frames.len(),
        "frame": if base_from_camera.is_some() { "base" } else { "camera" },
        "timings_ms": {
            "cloud": d.timings.cloud_ms, "network": d.timings.network_ms,
            "voting": d.timings.voting_ms, "frames": d.timings.frames_ms,
        },
    }))
}
