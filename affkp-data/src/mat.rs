//! A reader (and a small writer) for MATLAB level-5 MAT-files, enough for
//! UMD's `label.mat` (`gt_label`, uint8).
//!
//! Layout (MathWorks, "MAT-File Format", R2024a, chapter 1): a 128-byte
//! header whose last two bytes are the endian indicator (`IM` little-endian,
//! `MI` big-endian), then data elements, each an 8-byte tag (type, byte
//! count) or a 4-byte "small element" tag (count in the upper 16 bits),
//! padded to 8 bytes. `miCOMPRESSED` (15) elements hold a zlib stream that
//! inflates to one element; `miMATRIX` (14) elements hold array flags
//! (class in the low byte), dimensions, the name and the real part, stored
//! column-major in any numeric type.

use std::io::Read;
use std::path::Path;

use affkp_core::{Affordance, LabelImage};
use ndarray::Array2;

use crate::error::{DataError, Result};

const MI_INT8: u32 = 1;
const MI_UINT8: u32 = 2;
const MI_INT16: u32 = 3;
const MI_UINT16: u32 = 4;
const MI_INT32: u32 = 5;
const MI_UINT32: u32 = 6;
const MI_SINGLE: u32 = 7;
const MI_DOUBLE: u32 = 9;
const MI_INT64: u32 = 12;
const MI_UINT64: u32 = 13;
const MI_MATRIX: u32 = 14;
const MI_COMPRESSED: u32 = 15;

/// Largest inflated element accepted (a 640x480 double image is 2.4 MB).
const MAX_INFLATED: u64 = 64 << 20;

/// A numeric MATLAB array: its name, dimensions and real values,
/// column-major (element `(r, c)` of a matrix is `data[c * rows + r]`).
#[derive(Clone, Debug, PartialEq)]
pub struct MatArray {
    /// The variable's name.
    pub name: String,
    /// Its dimensions (at least two).
    pub dims: Vec<usize>,
    /// The MATLAB class id (6 double, 9 uint8, ...).
    pub class: u8,
    /// The values, column-major.
    pub data: Vec<f64>,
}

struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
    big: bool,
    path: &'a Path,
}

impl<'a> Reader<'a> {
    fn err(&self, m: impl Into<String>) -> DataError {
        DataError::mat(self.path, m)
    }

    fn u32_at(&self, at: usize) -> Result<u32> {
        let b: [u8; 4] = self
            .bytes
            .get(at..at + 4)
            .and_then(|s| s.try_into().ok())
            .ok_or_else(|| self.err(format!("truncated at byte {at}")))?;
        Ok(if self.big {
            u32::from_be_bytes(b)
        } else {
            u32::from_le_bytes(b)
        })
    }

    /// The next element: `(type, data)`; `None` at the end.
    fn element(&mut self) -> Result<Option<(u32, &'a [u8])>> {
        // The end, or only zero padding left after a compressed element.
        let rest = self.bytes.get(self.pos..).unwrap_or_default();
        if rest.len() < 8 && rest.iter().all(|&b| b == 0) {
            return Ok(None);
        }
        let first = self.u32_at(self.pos)?;
        let (ty, len, start, small) = if first >> 16 != 0 {
            // Small data element: 2-byte count, 2-byte type, 4 data bytes.
            let len = (first >> 16) as usize;
            if len > 4 {
                return Err(self.err(format!("small element of {len} bytes at byte {}", self.pos)));
            }
            (first & 0xffff, len, self.pos + 4, true)
        } else {
            (
                first,
                self.u32_at(self.pos + 4)? as usize,
                self.pos + 8,
                false,
            )
        };
        let end = start
            .checked_add(len)
            .filter(|&e| e <= self.bytes.len())
            .ok_or_else(|| {
                self.err(format!(
                    "element at byte {} claims {len} bytes past the end",
                    self.pos
                ))
            })?;
        let data = &self.bytes[start..end];
        // Compressed elements are not padded; everything else is, to 8 bytes.
        self.pos = if small {
            start + 4
        } else if ty == MI_COMPRESSED {
            end
        } else {
            end.div_ceil(8) * 8
        };
        Ok(Some((ty, data)))
    }
}

fn numbers(ty: u32, data: &[u8], big: bool, path: &Path) -> Result<Vec<f64>> {
    macro_rules! conv {
        ($t:ty, $n:expr) => {{
            if data.len() % $n != 0 {
                return Err(DataError::mat(
                    path,
                    format!(
                        "{} bytes is not a whole number of {}",
                        data.len(),
                        stringify!($t)
                    ),
                ));
            }
            data.chunks_exact($n)
                .map(|c| {
                    let a: [u8; $n] = c.try_into().expect("chunk size");
                    (if big {
                        <$t>::from_be_bytes(a)
                    } else {
                        <$t>::from_le_bytes(a)
                    }) as f64
                })
                .collect()
        }};
    }
    Ok(match ty {
        MI_INT8 => data.iter().map(|&b| b as i8 as f64).collect(),
        MI_UINT8 => data.iter().map(|&b| b as f64).collect(),
        MI_INT16 => conv!(i16, 2),
        MI_UINT16 => conv!(u16, 2),
        MI_INT32 => conv!(i32, 4),
        MI_UINT32 => conv!(u32, 4),
        MI_SINGLE => conv!(f32, 4),
        MI_DOUBLE => conv!(f64, 8),
        MI_INT64 => conv!(i64, 8),
        MI_UINT64 => conv!(u64, 8),
        other => {
            return Err(DataError::mat(
                path,
                format!("unsupported numeric data type {other}"),
            ));
        }
    })
}

/// Parses one `miMATRIX` element's body; `None` for non-numeric classes
/// (cells, structs, chars, sparse), which are skipped.
fn matrix(body: &[u8], big: bool, path: &Path) -> Result<Option<MatArray>> {
    let mut r = Reader {
        bytes: body,
        pos: 0,
        big,
        path,
    };
    let missing = |what: &str| DataError::mat(path, format!("matrix without {what}"));
    let (_, flags) = r.element()?.ok_or_else(|| missing("array flags"))?;
    if flags.len() < 4 {
        return Err(DataError::mat(path, "array flags shorter than 4 bytes"));
    }
    let f = Reader {
        bytes: flags,
        pos: 0,
        big,
        path,
    }
    .u32_at(0)?;
    let class = (f & 0xff) as u8;
    let complex = f & 0x0800 != 0;
    if !(6..=15).contains(&class) {
        return Ok(None);
    }
    let (dty, dims) = r.element()?.ok_or_else(|| missing("dimensions"))?;
    let dims: Vec<usize> = numbers(dty, dims, big, path)?
        .into_iter()
        .map(|d| {
            if d >= 0.0 && d.fract() == 0.0 && d < 1e12 {
                Ok(d as usize)
            } else {
                Err(d)
            }
        })
        .collect::<std::result::Result<_, _>>()
        .map_err(|d| DataError::mat(path, format!("bad dimension {d}")))?;
    if dims.len() < 2 {
        return Err(DataError::mat(
            path,
            format!("{} dimensions (at least 2 expected)", dims.len()),
        ));
    }
    let (_, name) = r.element()?.ok_or_else(|| missing("a name"))?;
    let name = String::from_utf8_lossy(name).into_owned();
    let (rty, real) = r.element()?.ok_or_else(|| missing("data"))?;
    let data = numbers(rty, real, big, path)?;
    let count = dims.iter().try_fold(1usize, |a, &d| a.checked_mul(d));
    if count != Some(data.len()) {
        return Err(DataError::mat(
            path,
            format!("{name}: dimensions {dims:?} but {} values", data.len()),
        ));
    }
    if complex {
        return Err(DataError::mat(path, format!("{name} is complex")));
    }
    Ok(Some(MatArray {
        name,
        dims,
        class,
        data,
    }))
}

/// Parses a level-5 MAT-file held in memory and returns its numeric arrays
/// (other variables are skipped). `path` names the file in errors.
///
/// # Errors
/// [`DataError::Mat`] for a short or foreign header, truncated or
/// inconsistent elements, a corrupt zlib stream or unsupported data types.
pub fn parse_mat(bytes: &[u8], path: &Path) -> Result<Vec<MatArray>> {
    if bytes.len() < 128 {
        return Err(DataError::mat(
            path,
            format!("{} bytes, shorter than the 128-byte header", bytes.len()),
        ));
    }
    let big = match &bytes[126..128] {
        b"IM" => false,
        b"MI" => true,
        other => {
            return Err(DataError::mat(
                path,
                format!(
                    "endian indicator {other:?} is neither IM nor MI (not a level-5 MAT-file; v7.3 files are HDF5)"
                ),
            ));
        }
    };
    let version = if big {
        u16::from_be_bytes([bytes[124], bytes[125]])
    } else {
        u16::from_le_bytes([bytes[124], bytes[125]])
    };
    if version == 0x0200 {
        return Err(DataError::mat(
            path,
            "a version 7.3 (HDF5) MAT-file; save it with -v7 to read it here",
        ));
    }
    let mut out = Vec::new();
    let mut inflated: Vec<Vec<u8>> = Vec::new();
    let mut r = Reader {
        bytes: &bytes[128..],
        pos: 0,
        big,
        path,
    };
    while let Some((ty, data)) = r.element()? {
        match ty {
            MI_MATRIX => out.extend(matrix(data, big, path)?),
            MI_COMPRESSED => {
                let mut buf = Vec::new();
                flate2::read::ZlibDecoder::new(data)
                    .take(MAX_INFLATED)
                    .read_to_end(&mut buf)
                    .map_err(|e| {
                        DataError::mat(path, format!("corrupt compressed element: {e}"))
                    })?;
                inflated.push(buf);
                let buf = inflated.last().expect("just pushed");
                let mut inner = Reader {
                    bytes: buf,
                    pos: 0,
                    big,
                    path,
                };
                while let Some((ty, data)) = inner.element()? {
                    if ty == MI_MATRIX {
                        out.extend(matrix(data, big, path)?);
                    }
                }
            }
            _ => {}
        }
    }
    Ok(out)
}

/// UMD's `gt_label` from the bytes of a `label.mat`, mapped to our ids
/// (support to background, wrap-grasp 7 to 6; see
/// [`affkp_core::Affordance`]).
///
/// # Errors
/// [`DataError::Mat`] when the file does not parse or has no 2-D
/// `gt_label`; [`DataError::BadLabel`] for a value that is not a UMD id
/// (an integer 0..=7), naming its pixel.
pub fn umd_label_from_mat(bytes: &[u8], path: &Path) -> Result<LabelImage> {
    let arrays = parse_mat(bytes, path)?;
    let a = arrays
        .into_iter()
        .find(|a| a.name == "gt_label")
        .ok_or_else(|| DataError::mat(path, "no numeric variable gt_label"))?;
    if a.dims.len() != 2 || a.dims.contains(&0) {
        return Err(DataError::mat(
            path,
            format!("gt_label has dimensions {:?}, a 2-D image expected", a.dims),
        ));
    }
    let (rows, cols) = (a.dims[0], a.dims[1]);
    let mut out = Array2::<u8>::zeros((rows, cols));
    for c in 0..cols {
        for r in 0..rows {
            let x = a.data[c * rows + r];
            let bad = || DataError::BadLabel {
                path: path.to_owned(),
                u: c,
                v: r,
                id: x.clamp(0.0, 255.0) as u8,
                max: 7,
            };
            if !(x.fract() == 0.0 && (0.0..=7.0).contains(&x)) {
                return Err(bad());
            }
            out[[r, c]] = Affordance::from_umd_id(x as u8).map_err(|_| bad())?.id();
        }
    }
    Ok(LabelImage::from_array(out))
}

/// Reads UMD's `label.mat` and returns `gt_label` in our ids.
///
/// # Errors
/// [`DataError::Io`] when the file cannot be read, else as
/// [`umd_label_from_mat`].
pub fn read_umd_label(path: impl AsRef<Path>) -> Result<LabelImage> {
    let path = path.as_ref();
    let bytes = affkp_core::read_limited(path, affkp_core::MAX_DATA_BYTES)?;
    umd_label_from_mat(&bytes, path)
}

fn tag(out: &mut Vec<u8>, ty: u32, data: &[u8]) {
    out.extend_from_slice(&ty.to_le_bytes());
    out.extend_from_slice(&(data.len() as u32).to_le_bytes());
    out.extend_from_slice(data);
    out.resize(out.len().div_ceil(8) * 8, 0);
}

/// Encodes a `uint8` matrix as a little-endian level-5 MAT-file with one
/// variable `name` (as UMD's `label.mat` holds `gt_label`), optionally
/// zlib-compressed as MATLAB's `save` does by default.
pub fn write_mat_u8(name: &str, image: &Array2<u8>, compressed: bool) -> Vec<u8> {
    let (rows, cols) = image.dim();
    let mut body = Vec::new();
    tag(
        &mut body,
        MI_UINT32,
        &[9u32.to_le_bytes(), 0u32.to_le_bytes()].concat(),
    ); // class mxUINT8
    tag(
        &mut body,
        MI_INT32,
        &[(rows as i32).to_le_bytes(), (cols as i32).to_le_bytes()].concat(),
    );
    tag(&mut body, MI_INT8, name.as_bytes());
    let column_major: Vec<u8> = image.t().iter().copied().collect();
    tag(&mut body, MI_UINT8, &column_major);
    let mut element = Vec::new();
    tag(&mut element, MI_MATRIX, &body);
    let mut out = Vec::with_capacity(128 + element.len());
    let mut text = b"MATLAB 5.0 MAT-file, written by affkp-data".to_vec();
    text.resize(116, b' ');
    out.extend_from_slice(&text);
    out.extend_from_slice(&[0u8; 8]);
    out.extend_from_slice(&0x0100u16.to_le_bytes());
    out.extend_from_slice(b"IM");
    if compressed {
        use std::io::Write;
        let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
        z.write_all(&element).expect("writing to memory");
        let data = z.finish().expect("writing to memory");
        out.extend_from_slice(&MI_COMPRESSED.to_le_bytes());
        out.extend_from_slice(&(data.len() as u32).to_le_bytes());
        out.extend_from_slice(&data);
    } else {
        out.extend_from_slice(&element);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const P: &str = "label.mat";

    /// A hand-assembled big-endian file following the format document: a
    /// 2x3 double matrix `gt_label` = [0 1 7; 6 2 3] (column-major 0 6 1 2
    /// 7 3), with the name as a small data element.
    fn hand_built_big_endian() -> Vec<u8> {
        let mut f = vec![b' '; 116];
        f.extend_from_slice(&[0; 8]);
        f.extend_from_slice(&[0x01, 0x00]);
        f.extend_from_slice(b"MI");
        let mut m = Vec::new();
        // Array flags: miUINT32, 8 bytes, class 6 (double).
        m.extend_from_slice(&[0, 0, 0, 6, 0, 0, 0, 8, 0, 0, 0, 6, 0, 0, 0, 0]);
        // Dimensions: miINT32, 8 bytes: 2, 3.
        m.extend_from_slice(&[0, 0, 0, 5, 0, 0, 0, 8, 0, 0, 0, 2, 0, 0, 0, 3]);
        // Name "gt_label": 8 bytes miINT8 (not small: 8 > 4).
        m.extend_from_slice(&[0, 0, 0, 1, 0, 0, 0, 8]);
        m.extend_from_slice(b"gt_label");
        // Real part: miDOUBLE, 48 bytes.
        m.extend_from_slice(&[0, 0, 0, 9, 0, 0, 0, 48]);
        for v in [0.0f64, 6.0, 1.0, 2.0, 7.0, 3.0] {
            m.extend_from_slice(&v.to_be_bytes());
        }
        f.extend_from_slice(&[0, 0, 0, 14]);
        f.extend_from_slice(&(m.len() as u32).to_be_bytes());
        f.extend_from_slice(&m);
        f
    }

    #[test]
    fn hand_built_file_maps_umd_ids() {
        let label = umd_label_from_mat(&hand_built_big_endian(), Path::new(P)).unwrap();
        // UMD [0 1 7; 6 2 3] -> ours [0 1 6; 0 2 3] (support 6 -> 0).
        assert_eq!(label.as_array(), &ndarray::arr2(&[[0u8, 1, 6], [0, 2, 3]]));
    }

    #[test]
    fn small_element_names_parse() {
        // A 1x1 uint8 "a" = 5 with the name and the data as small elements.
        let mut f = hand_built_big_endian()[..128].to_vec();
        f[126..128].copy_from_slice(b"IM");
        let mut m = Vec::new();
        m.extend_from_slice(&[6, 0, 0, 0, 8, 0, 0, 0, 9, 0, 0, 0, 0, 0, 0, 0]);
        m.extend_from_slice(&[5, 0, 0, 0, 8, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0]);
        m.extend_from_slice(&[1, 0, 1, 0, b'a', 0, 0, 0]); // small miINT8, 1 byte
        m.extend_from_slice(&[2, 0, 1, 0, 5, 0, 0, 0]); // small miUINT8, 1 byte
        f.extend_from_slice(&14u32.to_le_bytes());
        f.extend_from_slice(&(m.len() as u32).to_le_bytes());
        f.extend_from_slice(&m);
        let arrays = parse_mat(&f, Path::new(P)).unwrap();
        assert_eq!(
            arrays,
            vec![MatArray {
                name: "a".into(),
                dims: vec![1, 1],
                class: 9,
                data: vec![5.0]
            }]
        );
    }

    #[test]
    fn writer_round_trips_compressed_and_not() {
        let img = ndarray::arr2(&[[0u8, 1, 2, 3], [4, 5, 6, 7], [7, 6, 5, 4]]);
        for compressed in [false, true] {
            let bytes = write_mat_u8("gt_label", &img, compressed);
            let a = parse_mat(&bytes, Path::new(P)).unwrap();
            assert_eq!(a[0].dims, vec![3, 4]);
            assert_eq!(a[0].data[1], 4.0, "column-major");
            let label = umd_label_from_mat(&bytes, Path::new(P)).unwrap();
            assert_eq!(label.as_array()[[1, 3]], 6, "UMD 7 -> 6");
            assert_eq!(label.as_array()[[1, 2]], 0, "support -> background");
        }
    }

    #[test]
    fn corrupt_files_are_errors() {
        let good = write_mat_u8("gt_label", &ndarray::arr2(&[[1u8, 2], [3, 4]]), true);
        assert!(
            parse_mat(&good[..100], Path::new(P))
                .unwrap_err()
                .to_string()
                .contains("header")
        );
        for cut in [130, good.len() - 3] {
            assert!(
                parse_mat(&good[..cut], Path::new(P)).is_err(),
                "cut at {cut}"
            );
        }
        let mut flipped = good.clone();
        flipped[140] ^= 0xff;
        assert!(parse_mat(&flipped, Path::new(P)).is_err());
        let mut v73 = good.clone();
        v73[124..126].copy_from_slice(&0x0200u16.to_le_bytes());
        assert!(
            parse_mat(&v73, Path::new(P))
                .unwrap_err()
                .to_string()
                .contains("7.3")
        );
        let mut foreign = good.clone();
        foreign[126..128].copy_from_slice(b"XX");
        assert!(
            parse_mat(&foreign, Path::new(P))
                .unwrap_err()
                .to_string()
                .contains("endian")
        );
        let other = write_mat_u8("labels", &ndarray::arr2(&[[1u8]]), false);
        assert!(
            umd_label_from_mat(&other, Path::new(P))
                .unwrap_err()
                .to_string()
                .contains("gt_label")
        );
        let bad_id = write_mat_u8("gt_label", &ndarray::arr2(&[[1u8, 9]]), false);
        assert!(matches!(
            umd_label_from_mat(&bad_id, Path::new(P)),
            Err(DataError::BadLabel {
                u: 1,
                v: 0,
                id: 9,
                ..
            })
        ));
    }
}
