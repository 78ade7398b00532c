//! `affkp vote`: per-point classes and keypoint offsets (`.npy`) to
//! affordance regions (JSON).

use std::io::Cursor;
use std::path::{Path, PathBuf};

use affkp_vote::{PointClasses, VoteConfig, vote_with_report};
use anyhow::{Context, Result, bail};
use ndarray::{Array1, Array2, Array3};
use ndarray_npy::{ReadNpyError, ReadNpyExt, ReadableElement};

use crate::meanshift::read_f64_2d;

/// Arguments of `affkp vote`.
#[derive(clap::Args)]
pub struct Args {
    /// Points, an (N, 3) float64 or float32 array (metres, camera frame).
    #[arg(long)]
    points: PathBuf,
    /// Class probabilities (N, 7) float64/float32 in label order, or hard labels (N,) uint8/int32/int64.
    #[arg(long)]
    probs: PathBuf,
    /// Offsets (N, 4, 3) float64/float32: offsets[i][j] = kp_j - point_i, so the vote is point + offset.
    #[arg(long)]
    offsets: PathBuf,
    /// Voting parameters as JSON (affkp_vote::VoteConfig fields; missing ones take defaults).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Also print each region's member point indices.
    #[arg(long)]
    members: bool,
}

fn read_bytes(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))
}

/// Reads `A` from `bytes`; `Ok(None)` for another dtype or dimensionality.
fn try_read<A: ReadNpyExt>(bytes: &[u8], path: &Path) -> Result<Option<A>> {
    match A::read_npy(Cursor::new(bytes)) {
        Ok(a) => Ok(Some(a)),
        Err(ReadNpyError::WrongDescriptor(_) | ReadNpyError::WrongNdim(_, _)) => Ok(None),
        Err(e) => Err(e).with_context(|| format!("cannot read {}", path.display())),
    }
}

fn read_offsets(path: &Path) -> Result<Array3<f64>> {
    let bytes = read_bytes(path)?;
    if let Some(a) = try_read::<Array3<f64>>(&bytes, path)? {
        return Ok(a);
    }
    if let Some(a) = try_read::<Array3<f32>>(&bytes, path)? {
        return Ok(a.mapv(f64::from));
    }
    bail!(
        "{}: expected an (N, 4, 3) float64 or float32 array",
        path.display()
    )
}

/// Probabilities or hard labels, as read.
enum Classes {
    Probs(Array2<f64>),
    Labels(Vec<u8>),
}

fn labels_from<T: ReadableElement + Copy + TryInto<u8>>(
    bytes: &[u8],
    path: &Path,
) -> Result<Option<Vec<u8>>> {
    let Some(a) = try_read::<Array1<T>>(bytes, path)? else {
        return Ok(None);
    };
    a.iter()
        .enumerate()
        .map(|(i, &v)| {
            v.try_into()
                .map_err(|_| anyhow::anyhow!("{}: label {i} is not in 0..=6", path.display()))
        })
        .collect::<Result<Vec<u8>>>()
        .map(Some)
}

fn read_classes(path: &Path) -> Result<Classes> {
    let bytes = read_bytes(path)?;
    if let Some(a) = try_read::<Array2<f64>>(&bytes, path)? {
        return Ok(Classes::Probs(a));
    }
    if let Some(a) = try_read::<Array2<f32>>(&bytes, path)? {
        return Ok(Classes::Probs(a.mapv(f64::from)));
    }
    if let Some(l) = labels_from::<u8>(&bytes, path)? {
        return Ok(Classes::Labels(l));
    }
    if let Some(l) = labels_from::<i64>(&bytes, path)? {
        return Ok(Classes::Labels(l));
    }
    if let Some(l) = labels_from::<i32>(&bytes, path)? {
        return Ok(Classes::Labels(l));
    }
    bail!(
        "{}: expected (N, 7) float64/float32 probabilities or (N,) uint8/int32/int64 labels",
        path.display()
    )
}

/// Runs `affkp vote`: prints the regions as a JSON array of
/// `{"affordance", "keypoints", "score", "points"}` (plus `"members"` with
/// `--members`); a note on stderr counts skipped non-finite points.
pub fn run(args: Args) -> Result<()> {
    let mut config = match &args.config {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("cannot read {}", path.display()))?;
            serde_json::from_str::<VoteConfig>(&text)
                .with_context(|| format!("bad vote config {}", path.display()))?
        }
        None => VoteConfig::default(),
    };
    config.keep_members = args.members;
    let points = read_f64_2d(&args.points)?;
    let offsets = read_offsets(&args.offsets)?;
    let classes = read_classes(&args.probs)?;
    let classes_view = match &classes {
        Classes::Probs(p) => PointClasses::Probabilities(p.view()),
        Classes::Labels(l) => PointClasses::Labels(l),
    };
    let report = vote_with_report(points.view(), classes_view, offsets.view(), &config)
        .context("voting failed")?;
    if report.skipped_points > 0 {
        eprintln!(
            "note: {} foreground points skipped (non-finite point or vote)",
            report.skipped_points
        );
    }
    println!("{}", serde_json::to_string_pretty(&report.regions)?);
    Ok(())
}
