//! The `.npy` inputs of `meanshift`, `vote` and `wfb`, through affkp-core's
//! one checked reader ([`affkp_core::read_npy`]: every declared size is
//! checked against the file before anything is allocated).

use std::path::Path;

use affkp_core::{Npy, read_npy};
use anyhow::{Result, anyhow};
use ndarray::{Array1, Array2, Array3, ArrayD, Ix1, Ix2, Ix3};

fn shape_error(path: &Path, npy: &Npy, expected: &str) -> anyhow::Error {
    anyhow!(
        "{}: dtype {} and shape {:?}, expected {expected}",
        path.display(),
        npy.dtype(),
        npy.shape
    )
}

fn dims<D: ndarray::Dimension>(
    a: ArrayD<f64>,
    path: &Path,
    npy: &Npy,
    expected: &str,
) -> Result<ndarray::Array<f64, D>> {
    a.into_dimensionality::<D>()
        .map_err(|_| shape_error(path, npy, expected))
}

/// An (N, D) float64 or float32 array, as float64.
pub fn read_f64_2d(path: &Path, expected: &str) -> Result<Array2<f64>> {
    let npy = read_npy(path)?;
    let a = npy
        .to_f64()
        .ok_or_else(|| shape_error(path, &npy, expected))?;
    dims::<Ix2>(a, path, &npy, expected)
}

/// An (N, 4, 3) float64 or float32 array, as float64.
pub fn read_f64_3d(path: &Path, expected: &str) -> Result<Array3<f64>> {
    let npy = read_npy(path)?;
    let a = npy
        .to_f64()
        .ok_or_else(|| shape_error(path, &npy, expected))?;
    dims::<Ix3>(a, path, &npy, expected)
}

/// Probabilities or hard labels, as read.
pub enum Classes {
    /// (N, 7) probabilities.
    Probs(Array2<f64>),
    /// (N,) labels, each checked to be in 0..=6.
    Labels(Vec<u8>),
}

/// (N, 7) float64/float32 probabilities or (N,) uint8/int32/int64 labels.
pub fn read_classes(path: &Path) -> Result<Classes> {
    const EXPECTED: &str = "(N, 7) float64/float32 probabilities or (N,) uint8/int32/int64 labels";
    let npy = read_npy(path)?;
    if let Some(a) = npy.to_f64() {
        return Ok(Classes::Probs(dims::<Ix2>(a, path, &npy, EXPECTED)?));
    }
    let a = match (&npy.data, npy.to_i64()) {
        (affkp_core::NpyData::Bool(_), _) | (_, None) => {
            return Err(shape_error(path, &npy, EXPECTED));
        }
        (_, Some(a)) => a,
    };
    let a: Array1<i64> = a
        .into_dimensionality::<Ix1>()
        .map_err(|_| shape_error(path, &npy, EXPECTED))?;
    a.iter()
        .enumerate()
        .map(|(i, &v)| {
            u8::try_from(v).ok().filter(|&l| l <= 6).ok_or_else(|| {
                anyhow!(
                    "{}: label {v} at point {i} is not an affordance id (allowed: 0..=6)",
                    path.display()
                )
            })
        })
        .collect::<Result<Vec<u8>>>()
        .map(Classes::Labels)
}

/// A foreground map in one of the accepted dtypes.
pub enum Map {
    /// float64.
    F64(Array2<f64>),
    /// float32.
    F32(Array2<f32>),
    /// uint8 (read as v / 255).
    U8(Array2<u8>),
}

fn into_2d<T>(shape: &[usize], v: Vec<T>, path: &Path, npy_dtype: &str) -> Result<Array2<T>> {
    match shape {
        &[h, w] => Ok(Array2::from_shape_vec((h, w), v).expect("size checked by the reader")),
        _ => Err(anyhow!(
            "{}: dtype {npy_dtype} and shape {shape:?}, expected a 2-D (H, W) array",
            path.display()
        )),
    }
}

/// An (H, W) foreground map: float64, float32 or uint8.
pub fn read_map(path: &Path) -> Result<Map> {
    let npy = read_npy(path)?;
    let dtype = npy.dtype();
    match npy.data {
        affkp_core::NpyData::F64(v) => Ok(Map::F64(into_2d(&npy.shape, v, path, dtype)?)),
        affkp_core::NpyData::F32(v) => Ok(Map::F32(into_2d(&npy.shape, v, path, dtype)?)),
        affkp_core::NpyData::U8(v) => Ok(Map::U8(into_2d(&npy.shape, v, path, dtype)?)),
        _ => Err(anyhow!(
            "{}: unsupported dtype {dtype} (allowed: float64, float32 or uint8)",
            path.display()
        )),
    }
}

/// An (H, W) ground-truth mask: bool, or uint8 with nonzero = foreground.
pub fn read_mask(path: &Path) -> Result<Array2<bool>> {
    let npy = read_npy(path)?;
    let dtype = npy.dtype();
    match npy.data {
        affkp_core::NpyData::Bool(v) => into_2d(&npy.shape, v, path, dtype),
        affkp_core::NpyData::U8(v) => Ok(into_2d(&npy.shape, v, path, dtype)?.mapv(|x| x != 0)),
        _ => Err(anyhow!(
            "{}: unsupported dtype {dtype} (allowed: bool or uint8)",
            path.display()
        )),
    }
}
