//! `affkp wfb`: the weighted F-measure of one foreground map against one
//! ground-truth mask, both `.npy`.

use std::io::Cursor;
use std::path::{Path, PathBuf};

use affkp_metrics::wfb;
use anyhow::{Context, Result, bail};
use ndarray::Array2;
use ndarray_npy::{ReadNpyError, ReadNpyExt};

/// Arguments of `affkp wfb`.
#[derive(clap::Args)]
pub struct Args {
    /// Foreground map (H, W): float64 or float32 in [0, 1], or uint8 (read as v / 255).
    #[arg(long)]
    pred: PathBuf,
    /// Ground-truth mask (H, W): bool, or uint8 with nonzero = foreground.
    #[arg(long)]
    gt: PathBuf,
}

/// A foreground map in one of the accepted dtypes.
enum Map {
    F64(Array2<f64>),
    F32(Array2<f32>),
    U8(Array2<u8>),
}

/// Tries `T`; `Ok(None)` when the file holds another dtype.
fn try_read<T: ndarray_npy::ReadableElement>(
    bytes: &[u8],
    path: &Path,
) -> Result<Option<Array2<T>>> {
    match Array2::<T>::read_npy(Cursor::new(bytes)) {
        Ok(a) => Ok(Some(a)),
        Err(ReadNpyError::WrongDescriptor(_)) => Ok(None),
        Err(e) => {
            Err(e).with_context(|| format!("cannot read {} as a 2-D .npy array", path.display()))
        }
    }
}

fn read_bytes(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))
}

fn read_map(path: &Path) -> Result<Map> {
    let bytes = read_bytes(path)?;
    if let Some(a) = try_read::<f64>(&bytes, path)? {
        return Ok(Map::F64(a));
    }
    if let Some(a) = try_read::<f32>(&bytes, path)? {
        return Ok(Map::F32(a));
    }
    if let Some(a) = try_read::<u8>(&bytes, path)? {
        return Ok(Map::U8(a));
    }
    bail!(
        "{}: unsupported dtype (expected float64, float32 or uint8)",
        path.display()
    )
}

fn read_mask(path: &Path) -> Result<Array2<bool>> {
    let bytes = read_bytes(path)?;
    if let Some(a) = try_read::<bool>(&bytes, path)? {
        return Ok(a);
    }
    if let Some(a) = try_read::<u8>(&bytes, path)? {
        return Ok(a.mapv(|v| v != 0));
    }
    bail!(
        "{}: unsupported dtype (expected bool or uint8)",
        path.display()
    )
}

/// Runs `affkp wfb`: prints the score as a bare number, or `none` when the
/// ground truth has no foreground pixel.
pub fn run(args: Args) -> Result<()> {
    let gt = read_mask(&args.gt)?;
    let pred = read_map(&args.pred)?;
    let score = match &pred {
        Map::F64(a) => wfb(a.view(), gt.view()),
        Map::F32(a) => wfb(a.view(), gt.view()),
        Map::U8(a) => wfb(a.view(), gt.view()),
    }
    .with_context(|| {
        format!(
            "scoring {} against {}",
            args.pred.display(),
            args.gt.display()
        )
    })?;
    match score {
        Some(q) => println!("{q}"),
        None => println!("none"),
    }
    Ok(())
}
