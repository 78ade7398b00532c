//! PLY input and output of point clouds (ASCII and binary little-endian), so
//! clouds open in MeshLab, CloudCompare or Open3D.
//!
//! Written vertices carry `float x y z` (metres), `float nx ny nz` when the
//! cloud has normals and `uchar red green blue` when it has colours
//! (the form every affkp tool writes and reads). The reader takes any PLY whose first
//! element is `vertex` with scalar properties of the standard types; it keeps
//! `x y z`, `nx ny nz` and `red green blue` and skips the rest.

use std::fs::File;
use std::io::{BufRead, BufReader, Read, Write};
use std::path::Path;

use nalgebra::{Point3, Vector3};

use crate::cloud::PointCloud;
use crate::error::{CoreError, Result};

/// The encoding of a PLY file.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PlyFormat {
    /// Human-readable text.
    Ascii,
    /// Binary little-endian (compact and fast; the default).
    #[default]
    BinaryLittleEndian,
}

impl PointCloud {
    /// Writes the cloud as PLY to any writer.
    ///
    /// # Errors
    /// [`CoreError::Write`] when writing fails (the path is reported as `<writer>`).
    pub fn write_ply_to<W: Write>(&self, mut out: W, format: PlyFormat) -> Result<()> {
        let io = |source| CoreError::Write {
            path: "<writer>".into(),
            source,
        };
        let normals = self.normals();
        let colors = self.colors();
        let mut header = String::from("ply\n");
        header += match format {
            PlyFormat::Ascii => "format ascii 1.0\n",
            PlyFormat::BinaryLittleEndian => "format binary_little_endian 1.0\n",
        };
        header += "comment written by affkp\n";
        header += &format!("element vertex {}\n", self.len());
        header += "property float x\nproperty float y\nproperty float z\n";
        if normals.is_some() {
            header += "property float nx\nproperty float ny\nproperty float nz\n";
        }
        if colors.is_some() {
            header += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
        }
        header += "end_header\n";
        out.write_all(header.as_bytes()).map_err(io)?;
        let mut line = String::new();
        let mut bytes = Vec::with_capacity(27);
        for (i, p) in self.points().iter().enumerate() {
            let n = normals.map(|n| n[i]);
            let c = colors.map(|c| c[i]);
            match format {
                PlyFormat::Ascii => {
                    use std::fmt::Write as _;
                    line.clear();
                    let _ = write!(line, "{} {} {}", p.x as f32, p.y as f32, p.z as f32);
                    if let Some(n) = n {
                        let _ = write!(line, " {} {} {}", n.x as f32, n.y as f32, n.z as f32);
                    }
                    if let Some(c) = c {
                        let _ = write!(line, " {} {} {}", c[0], c[1], c[2]);
                    }
                    line.push('\n');
                    out.write_all(line.as_bytes()).map_err(io)?;
                }
                PlyFormat::BinaryLittleEndian => {
                    bytes.clear();
                    for v in [p.x, p.y, p.z] {
                        bytes.extend_from_slice(&(v as f32).to_le_bytes());
                    }
                    if let Some(n) = n {
                        for v in [n.x, n.y, n.z] {
                            bytes.extend_from_slice(&(v as f32).to_le_bytes());
                        }
                    }
                    if let Some(c) = c {
                        bytes.extend_from_slice(&c);
                    }
                    out.write_all(&bytes).map_err(io)?;
                }
            }
        }
        out.flush().map_err(io)
    }

    /// Writes the cloud as a PLY file.
    ///
    /// # Errors
    /// [`CoreError::Write`] naming the file when it cannot be written; the
    /// write is atomic ([`crate::write_atomic`]), so a previous file stays
    /// whole.
    pub fn write_ply(&self, path: impl AsRef<Path>, format: PlyFormat) -> Result<()> {
        crate::files::write_atomic(path, |w| {
            self.write_ply_to(w, format).map_err(|e| match e {
                CoreError::Write { source, .. } => source,
                other => std::io::Error::other(other.to_string()),
            })
        })
    }

    /// Reads a PLY file (see the module docs for what is kept).
    ///
    /// # Errors
    /// [`CoreError::Io`] when the file cannot be read; [`CoreError::Ply`]
    /// when it is not a PLY point cloud this reader understands, or is
    /// truncated.
    pub fn read_ply(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let file = File::open(path).map_err(|e| CoreError::io(path, e))?;
        Self::read_ply_from(BufReader::new(file)).map_err(|e| match e {
            CoreError::Ply(msg) => CoreError::Ply(format!("{}: {msg}", path.display())),
            other => other,
        })
    }

    /// Reads a PLY point cloud from any buffered reader.
    ///
    /// # Errors
    /// As [`PointCloud::read_ply`].
    pub fn read_ply_from<R: BufRead>(mut input: R) -> Result<Self> {
        let header = read_header(&mut input)?;
        let n = header.count;
        // The header's count is not trusted for the allocation: a short
        // file fails on reading, not on reserving.
        let mut points = Vec::with_capacity(n.min(1 << 16));
        let mut normals = Vec::new();
        let mut colors = Vec::new();
        let find = |name: &str| header.props.iter().position(|p| p.name == name);
        let xyz = match (find("x"), find("y"), find("z")) {
            (Some(x), Some(y), Some(z)) => [x, y, z],
            _ => return Err(CoreError::Ply("vertex has no x, y, z properties".into())),
        };
        let nxyz = match (find("nx"), find("ny"), find("nz")) {
            (Some(x), Some(y), Some(z)) => Some([x, y, z]),
            _ => None,
        };
        let rgb = match (find("red"), find("green"), find("blue")) {
            (Some(r), Some(g), Some(b)) => Some([r, g, b]),
            _ => None,
        };
        let mut values = vec![0.0f64; header.props.len()];
        let mut line = String::new();
        for i in 0..n {
            match header.format {
                PlyFormat::Ascii => {
                    line.clear();
                    let read = input
                        .read_line(&mut line)
                        .map_err(|e| CoreError::Ply(format!("reading vertex {i}: {e}")))?;
                    if read == 0 {
                        return Err(CoreError::Ply(format!(
                            "truncated: {i} of {n} vertices present"
                        )));
                    }
                    let mut fields = line.split_ascii_whitespace();
                    for (k, v) in values.iter_mut().enumerate() {
                        let f = fields.next().ok_or_else(|| {
                            CoreError::Ply(format!("vertex {i} has too few values"))
                        })?;
                        *v = f.parse().map_err(|_| {
                            CoreError::Ply(format!(
                                "vertex {i}: bad value {f:?} for {}",
                                header.props[k].name
                            ))
                        })?;
                    }
                }
                PlyFormat::BinaryLittleEndian => {
                    for (k, v) in values.iter_mut().enumerate() {
                        *v = header.props[k].kind.read_le(&mut input).map_err(|_| {
                            CoreError::Ply(format!("truncated: {i} of {n} vertices present"))
                        })?;
                    }
                }
            }
            points.push(Point3::new(values[xyz[0]], values[xyz[1]], values[xyz[2]]));
            if let Some(k) = nxyz {
                normals.push(Vector3::new(values[k[0]], values[k[1]], values[k[2]]));
            }
            if let Some(k) = rgb {
                colors.push(k.map(|k| values[k].clamp(0.0, 255.0) as u8));
            }
        }
        let mut cloud = PointCloud::new(points);
        if nxyz.is_some() {
            cloud = cloud.with_normals(normals)?;
        }
        if rgb.is_some() {
            cloud = cloud.with_colors(colors)?;
        }
        Ok(cloud)
    }
}

#[derive(Clone, Copy, Debug)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(name: &str) -> Option<Self> {
        Some(match name {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }

    fn read_le<R: Read>(self, r: &mut R) -> std::io::Result<f64> {
        let mut b = [0u8; 8];
        Ok(match self {
            Scalar::I8 => {
                r.read_exact(&mut b[..1])?;
                f64::from(b[0] as i8)
            }
            Scalar::U8 => {
                r.read_exact(&mut b[..1])?;
                f64::from(b[0])
            }
            Scalar::I16 => {
                r.read_exact(&mut b[..2])?;
                f64::from(i16::from_le_bytes([b[0], b[1]]))
            }
            Scalar::U16 => {
                r.read_exact(&mut b[..2])?;
                f64::from(u16::from_le_bytes([b[0], b[1]]))
            }
            Scalar::I32 => {
                r.read_exact(&mut b[..4])?;
                f64::from(i32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            }
            Scalar::U32 => {
                r.read_exact(&mut b[..4])?;
                f64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            }
            Scalar::F32 => {
                r.read_exact(&mut b[..4])?;
                f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            }
            Scalar::F64 => {
                r.read_exact(&mut b)?;
                f64::from_le_bytes(b)
            }
        })
    }
}

struct Property {
    name: String,
    kind: Scalar,
}

struct Header {
    format: PlyFormat,
    count: usize,
    props: Vec<Property>,
}

fn read_header<R: BufRead>(input: &mut R) -> Result<Header> {
    let mut line = String::new();
    let mut next = |line: &mut String| -> Result<bool> {
        line.clear();
        let n = input
            .read_line(line)
            .map_err(|e| CoreError::Ply(format!("reading header: {e}")))?;
        Ok(n > 0)
    };
    if !next(&mut line)? || line.trim_end() != "ply" {
        return Err(CoreError::Ply("missing the 'ply' magic line".into()));
    }
    let mut format = None;
    let mut count = None;
    let mut props = Vec::new();
    let mut in_vertex = false;
    let mut seen_element = false;
    loop {
        if !next(&mut line)? {
            return Err(CoreError::Ply("header has no end_header".into()));
        }
        let words: Vec<&str> = line.split_ascii_whitespace().collect();
        match words.as_slice() {
            ["end_header"] => break,
            ["comment", ..] | ["obj_info", ..] | [] => {}
            ["format", "ascii", _] => format = Some(PlyFormat::Ascii),
            ["format", "binary_little_endian", _] => format = Some(PlyFormat::BinaryLittleEndian),
            ["format", other, ..] => {
                return Err(CoreError::Ply(format!("unsupported format {other}")));
            }
            ["element", name, n] => {
                if !seen_element {
                    if *name != "vertex" {
                        return Err(CoreError::Ply(format!(
                            "the first element is {name:?}, expected vertex"
                        )));
                    }
                    count = Some(
                        n.parse::<usize>()
                            .map_err(|_| CoreError::Ply(format!("bad vertex count {n:?}")))?,
                    );
                    in_vertex = true;
                } else {
                    in_vertex = false;
                }
                seen_element = true;
            }
            ["property", "list", ..] if in_vertex => {
                return Err(CoreError::Ply(
                    "list properties on vertices are not supported".into(),
                ));
            }
            ["property", ty, name] if in_vertex => {
                let kind = Scalar::parse(ty)
                    .ok_or_else(|| CoreError::Ply(format!("unknown property type {ty:?}")))?;
                props.push(Property {
                    name: (*name).to_owned(),
                    kind,
                });
            }
            ["property", ..] => {}
            _ => {
                return Err(CoreError::Ply(format!(
                    "unexpected header line {:?}",
                    line.trim_end()
                )));
            }
        }
    }
    Ok(Header {
        format: format.ok_or_else(|| CoreError::Ply("header has no format line".into()))?,
        count: count.ok_or_else(|| CoreError::Ply("header has no vertex element".into()))?,
        props,
    })
}
