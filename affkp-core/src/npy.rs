//! The NumPy `.npy` reader that every affkp command uses (format versions
//! 1.0, 2.0 and 3.0, as `numpy.lib.format` writes them).
//!
//! Every size the file declares is checked against the file's own length
//! before anything is allocated: a header may be at most
//! [`MAX_NPY_HEADER_BYTES`] long and must fit in the file, and the shape's
//! element count times the item size must equal the bytes that follow the
//! header (checked without overflow). A hostile header therefore costs
//! nothing but the bytes of the file itself.
//!
//! Accepted dtypes: little-endian (or byte-order-free) `f8`, `f4`, `u1`,
//! `b1`, `i4`, `i8`, in C or Fortran order (a Fortran array is returned in
//! C order).
//!
//! ```
//! use affkp_core::{NpyData, parse_npy};
//! let mut file = b"\x93NUMPY\x01\x00".to_vec();
//! let header = "{'descr': '<f8', 'fortran_order': False, 'shape': (2,), }";
//! let header = format!("{header:<117}\n");
//! file.extend_from_slice(&(header.len() as u16).to_le_bytes());
//! file.extend_from_slice(header.as_bytes());
//! for x in [1.5f64, -2.0] {
//!     file.extend_from_slice(&x.to_le_bytes());
//! }
//! let npy = parse_npy(&file, "a.npy".as_ref())?;
//! assert_eq!(npy.shape, vec![2]);
//! assert!(matches!(npy.data, NpyData::F64(ref v) if v == &[1.5, -2.0]));
//!
//! // A header that claims a trillion rows over 16 bytes of data is an error.
//! let bad = String::from_utf8_lossy(&file).replace("(2,)", "(1000000000000, 3)");
//! assert!(parse_npy(bad.as_bytes(), "a.npy".as_ref()).is_err());
//! # Ok::<(), affkp_core::CoreError>(())
//! ```

use std::path::Path;

use ndarray::{ArrayD, IxDyn, ShapeBuilder};

use crate::error::{CoreError, Result};
use crate::files::{MAX_DATA_BYTES, read_limited};

/// Longest `.npy` header accepted (64 KiB; NumPy itself refuses headers
/// over 10,000 bytes unless told otherwise).
pub const MAX_NPY_HEADER_BYTES: usize = 1 << 16;

/// Most dimensions accepted (NumPy's own limit is 64).
pub const MAX_NPY_DIMS: usize = 32;

/// An array read from a `.npy` file: its shape and its elements in C order.
#[derive(Clone, Debug, PartialEq)]
pub struct Npy {
    /// The shape (empty for a scalar).
    pub shape: Vec<usize>,
    /// The elements, row-major (C order).
    pub data: NpyData,
}

/// The elements of an [`Npy`] by dtype.
#[derive(Clone, Debug, PartialEq)]
pub enum NpyData {
    /// `<f8`.
    F64(Vec<f64>),
    /// `<f4`.
    F32(Vec<f32>),
    /// `|u1`.
    U8(Vec<u8>),
    /// `|b1`.
    Bool(Vec<bool>),
    /// `<i4`.
    I32(Vec<i32>),
    /// `<i8`.
    I64(Vec<i64>),
}

impl Npy {
    /// The NumPy name of the dtype (`float64`, `float32`, `uint8`, `bool`,
    /// `int32`, `int64`).
    pub fn dtype(&self) -> &'static str {
        match self.data {
            NpyData::F64(_) => "float64",
            NpyData::F32(_) => "float32",
            NpyData::U8(_) => "uint8",
            NpyData::Bool(_) => "bool",
            NpyData::I32(_) => "int32",
            NpyData::I64(_) => "int64",
        }
    }

    /// The array as float64 when it is float64 or float32.
    pub fn to_f64(&self) -> Option<ArrayD<f64>> {
        let v: Vec<f64> = match &self.data {
            NpyData::F64(v) => v.clone(),
            NpyData::F32(v) => v.iter().map(|&x| f64::from(x)).collect(),
            _ => return None,
        };
        Some(ArrayD::from_shape_vec(IxDyn(&self.shape), v).expect("size checked on reading"))
    }

    /// The array as int64 when it is an integer or bool dtype.
    pub fn to_i64(&self) -> Option<ArrayD<i64>> {
        let v: Vec<i64> = match &self.data {
            NpyData::U8(v) => v.iter().map(|&x| i64::from(x)).collect(),
            NpyData::Bool(v) => v.iter().map(|&x| i64::from(x)).collect(),
            NpyData::I32(v) => v.iter().map(|&x| i64::from(x)).collect(),
            NpyData::I64(v) => v.clone(),
            _ => return None,
        };
        Some(ArrayD::from_shape_vec(IxDyn(&self.shape), v).expect("size checked on reading"))
    }
}

/// Reads a `.npy` file (at most [`MAX_DATA_BYTES`] long).
///
/// # Errors
/// [`CoreError::Io`] or [`CoreError::FileTooLarge`] when the file cannot be
/// read; [`CoreError::Npy`] naming the file when it is not a `.npy` array
/// this reader accepts (see the module docs).
pub fn read_npy(path: impl AsRef<Path>) -> Result<Npy> {
    let path = path.as_ref();
    let bytes = read_limited(path, MAX_DATA_BYTES)?;
    parse_npy(&bytes, path)
}

/// Parses the bytes of a `.npy` file; `path` only names it in errors.
///
/// # Errors
/// As [`read_npy`].
pub fn parse_npy(bytes: &[u8], path: &Path) -> Result<Npy> {
    let bad = |reason: String| CoreError::Npy {
        path: path.to_owned(),
        reason,
    };
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        return Err(bad("not a .npy file (no \\x93NUMPY magic)".into()));
    }
    let (major, minor) = (bytes[6], bytes[7]);
    let (header_len, start) = match major {
        1 => (usize::from(u16::from_le_bytes([bytes[8], bytes[9]])), 10),
        2 | 3 if bytes.len() >= 12 => (
            u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
            12,
        ),
        2 | 3 => return Err(bad("truncated before the header length".into())),
        _ => {
            return Err(bad(format!(
                "format version {major}.{minor} (expected 1.0, 2.0 or 3.0)"
            )));
        }
    };
    if header_len > MAX_NPY_HEADER_BYTES {
        return Err(bad(format!(
            "header length {header_len} bytes exceeds the limit of {MAX_NPY_HEADER_BYTES}"
        )));
    }
    let Some(header) = bytes.get(start..start + header_len) else {
        return Err(bad(format!(
            "header length {header_len} bytes but only {} follow",
            bytes.len() - start
        )));
    };
    let Ok(header) = std::str::from_utf8(header) else {
        return Err(bad("the header is not text".into()));
    };
    let dict =
        parse_header(header).map_err(|e| bad(format!("bad header ({e}): {}", snippet(header))))?;
    let (item, parse): (usize, fn(&[u8]) -> NpyData) = match dict.descr.as_str() {
        "<f8" => (8, |b| {
            NpyData::F64(
                b.chunks_exact(8)
                    .map(|c| f64::from_le_bytes(c.try_into().expect("8")))
                    .collect(),
            )
        }),
        "<f4" => (4, |b| {
            NpyData::F32(
                b.chunks_exact(4)
                    .map(|c| f32::from_le_bytes(c.try_into().expect("4")))
                    .collect(),
            )
        }),
        "|u1" | "<u1" => (1, |b| NpyData::U8(b.to_vec())),
        "|b1" => (1, |b| NpyData::Bool(b.iter().map(|&x| x != 0).collect())),
        "<i4" => (4, |b| {
            NpyData::I32(
                b.chunks_exact(4)
                    .map(|c| i32::from_le_bytes(c.try_into().expect("4")))
                    .collect(),
            )
        }),
        "<i8" => (8, |b| {
            NpyData::I64(
                b.chunks_exact(8)
                    .map(|c| i64::from_le_bytes(c.try_into().expect("8")))
                    .collect(),
            )
        }),
        other => {
            return Err(bad(format!(
                "dtype {} is not supported (expected little-endian float64, float32, uint8, bool, int32 or int64)",
                snippet(other)
            )));
        }
    };
    let data = &bytes[start + header_len..];
    let needed = dict
        .shape
        .iter()
        .try_fold(item, |acc, &d| acc.checked_mul(d));
    if needed != Some(data.len()) {
        return Err(bad(format!(
            "the header's shape {:?} of {} needs {} bytes of data but the file holds {}",
            dict.shape,
            dict.descr,
            needed.map_or_else(|| "more than 2^64".to_string(), |n| n.to_string()),
            data.len()
        )));
    }
    let mut npy = Npy {
        shape: dict.shape,
        data: parse(data),
    };
    if dict.fortran_order && npy.shape.len() > 1 {
        npy.data = to_c_order(&npy.shape, npy.data);
    }
    Ok(npy)
}

fn reorder<T: Clone>(shape: &[usize], v: Vec<T>) -> Vec<T> {
    let a = ArrayD::from_shape_vec(IxDyn(shape).f(), v).expect("size checked");
    a.as_standard_layout().iter().cloned().collect()
}

fn to_c_order(shape: &[usize], data: NpyData) -> NpyData {
    match data {
        NpyData::F64(v) => NpyData::F64(reorder(shape, v)),
        NpyData::F32(v) => NpyData::F32(reorder(shape, v)),
        NpyData::U8(v) => NpyData::U8(reorder(shape, v)),
        NpyData::Bool(v) => NpyData::Bool(reorder(shape, v)),
        NpyData::I32(v) => NpyData::I32(reorder(shape, v)),
        NpyData::I64(v) => NpyData::I64(reorder(shape, v)),
    }
}

/// At most 60 characters of `s`, for error messages.
fn snippet(s: &str) -> String {
    let s = s.trim_end();
    if s.chars().count() <= 60 {
        format!("{s:?}")
    } else {
        let head: String = s.chars().take(60).collect();
        format!("{head:?}...")
    }
}

struct HeaderDict {
    descr: String,
    fortran_order: bool,
    shape: Vec<usize>,
}

/// Parses the Python dict literal of the header:
/// `{'descr': '<f8', 'fortran_order': False, 'shape': (3, 4), }`.
fn parse_header(h: &str) -> std::result::Result<HeaderDict, String> {
    let mut p = Lexer {
        s: h.as_bytes(),
        i: 0,
    };
    p.expect(b'{')?;
    let (mut descr, mut fortran, mut shape) = (None, None, None);
    loop {
        p.skip_ws();
        if p.eat(b'}') {
            break;
        }
        let key = p.string()?;
        p.expect(b':')?;
        match key.as_str() {
            "descr" => descr = Some(p.string()?),
            "fortran_order" => fortran = Some(p.boolean()?),
            "shape" => shape = Some(p.tuple()?),
            other => return Err(format!("unknown key {}", snippet(other))),
        }
        p.skip_ws();
        if !p.eat(b',') {
            p.expect(b'}')?;
            break;
        }
    }
    p.skip_ws();
    if p.i != p.s.len() {
        return Err("text after the dict".into());
    }
    Ok(HeaderDict {
        descr: descr.ok_or("no 'descr'")?,
        fortran_order: fortran.ok_or("no 'fortran_order'")?,
        shape: shape.ok_or("no 'shape'")?,
    })
}

struct Lexer<'a> {
    s: &'a [u8],
    i: usize,
}

impl Lexer<'_> {
    fn skip_ws(&mut self) {
        while self.s.get(self.i).is_some_and(|c| c.is_ascii_whitespace()) {
            self.i += 1;
        }
    }
    fn eat(&mut self, c: u8) -> bool {
        self.skip_ws();
        if self.s.get(self.i) == Some(&c) {
            self.i += 1;
            true
        } else {
            false
        }
    }
    fn expect(&mut self, c: u8) -> std::result::Result<(), String> {
        if self.eat(c) {
            Ok(())
        } else {
            Err(format!("expected '{}' at byte {}", c as char, self.i))
        }
    }
    fn string(&mut self) -> std::result::Result<String, String> {
        self.skip_ws();
        let q = match self.s.get(self.i) {
            Some(&q @ (b'\'' | b'"')) => q,
            _ => return Err(format!("expected a string at byte {}", self.i)),
        };
        let start = self.i + 1;
        let len = self.s[start..]
            .iter()
            .position(|&c| c == q)
            .ok_or("unterminated string")?;
        self.i = start + len + 1;
        Ok(String::from_utf8_lossy(&self.s[start..start + len]).into_owned())
    }
    fn boolean(&mut self) -> std::result::Result<bool, String> {
        self.skip_ws();
        for (word, v) in [(&b"True"[..], true), (&b"False"[..], false)] {
            if self.s[self.i..].starts_with(word) {
                self.i += word.len();
                return Ok(v);
            }
        }
        Err(format!("expected True or False at byte {}", self.i))
    }
    fn tuple(&mut self) -> std::result::Result<Vec<usize>, String> {
        self.expect(b'(')?;
        let mut dims = Vec::new();
        loop {
            if self.eat(b')') {
                return Ok(dims);
            }
            self.skip_ws();
            let start = self.i;
            while self.s.get(self.i).is_some_and(u8::is_ascii_digit) {
                self.i += 1;
            }
            let digits = std::str::from_utf8(&self.s[start..self.i]).expect("ascii digits");
            let d = digits
                .parse::<usize>()
                .map_err(|_| format!("bad dimension at byte {start}"))?;
            dims.push(d);
            if dims.len() > MAX_NPY_DIMS {
                return Err(format!("more than {MAX_NPY_DIMS} dimensions"));
            }
            if !self.eat(b',') {
                self.expect(b')')?;
                return Ok(dims);
            }
        }
    }
}
