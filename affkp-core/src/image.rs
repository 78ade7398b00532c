//! Depth, colour and label images, with PNG / JPEG input and output.
//!
//! Arrays are `ndarray` in row-major `(height, width[, channel])` order, so
//! `image[[v, u]]` is the pixel at column `u`, row `v`.

use ndarray::{Array2, Array3};

use crate::camera::CameraIntrinsics;
use crate::error::{CoreError, Result};

/// A depth image in millimetres (`u16`), 0 meaning "no depth".
///
/// Depth must be registered to the colour image (pixel `(u, v)` of both
/// sees the same ray, as RealSense's `align` / Azure Kinect's
/// `depth_image_to_color_camera` give it) and is back-projected with the
/// pinhole model of [`CameraIntrinsics`]: lens distortion is not
/// modelled, so undistort images from a lens with noticeable distortion
/// first. Sensors that write other units are read with
/// [`DepthImage::from_scaled`] (e.g. the RealSense D405's 0.1 mm units,
/// `depth_scale_m = 1e-4`) or [`DepthImage::from_metres`] (float metres),
/// both rounding to the nearest millimetre.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DepthImage {
    data: Array2<u16>,
}

/// An 8-bit RGB image.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RgbImage {
    data: Array3<u8>,
}

/// An 8-bit label image holding affordance ids 0..=6 (see
/// [`crate::Affordance`]), or instance ids.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LabelImage {
    data: Array2<u8>,
}

/// The array in standard (row-major, contiguous) layout, copying only when needed.
fn standard<T: Clone>(data: Array2<T>) -> Array2<T> {
    if data.is_standard_layout() {
        data
    } else {
        data.as_standard_layout().into_owned()
    }
}

fn check_camera_size(
    what: &'static str,
    actual: (usize, usize),
    camera: &CameraIntrinsics,
) -> Result<()> {
    let expected = camera.size();
    if actual != expected {
        return Err(CoreError::SizeMismatch {
            what,
            actual,
            expected,
        });
    }
    Ok(())
}

/// The accessors shared by the single-channel images.
macro_rules! single_channel_image {
    ($ty:ident, $elem:ty, $what:literal, $unit:literal) => {
        impl $ty {
            #[doc = concat!("Wraps a `(height, width)` array of ", $unit, ".")]
            pub fn from_array(data: Array2<$elem>) -> Self {
                $ty {
                    data: standard(data),
                }
            }

            /// Builds an image from a row-major buffer.
            ///
            /// # Errors
            /// [`CoreError::LengthMismatch`] when `data.len() != width * height`.
            pub fn from_vec(width: usize, height: usize, data: Vec<$elem>) -> Result<Self> {
                let expected = width.saturating_mul(height);
                let actual = data.len();
                Array2::from_shape_vec((height, width), data)
                    .map(|data| $ty { data })
                    .map_err(|_| CoreError::LengthMismatch {
                        what: concat!($what, " buffer"),
                        actual,
                        expected,
                    })
            }

            /// Width in pixels.
            pub fn width(&self) -> usize {
                self.data.ncols()
            }

            /// Height in pixels.
            pub fn height(&self) -> usize {
                self.data.nrows()
            }

            /// Size as `(width, height)`.
            pub fn size(&self) -> (usize, usize) {
                (self.width(), self.height())
            }

            #[doc = concat!("The ", $unit, " at column `u`, row `v`; `None` outside the image.")]
            pub fn get(&self, u: usize, v: usize) -> Option<$elem> {
                self.data.get([v, u]).copied()
            }

            /// The pixels in row-major order.
            pub fn as_slice(&self) -> &[$elem] {
                self.data
                    .as_slice()
                    .expect("single-channel images keep a standard-layout array")
            }

            /// The underlying `(height, width)` array.
            pub fn as_array(&self) -> &Array2<$elem> {
                &self.data
            }

            /// The underlying array, by value.
            pub fn into_array(self) -> Array2<$elem> {
                self.data
            }

            /// Checks that the image has the camera's size.
            ///
            /// # Errors
            /// [`CoreError::SizeMismatch`] naming both sizes.
            pub fn check_camera(&self, camera: &CameraIntrinsics) -> Result<()> {
                check_camera_size(concat!($what, " image"), self.size(), camera)
            }
        }
    };
}

single_channel_image!(DepthImage, u16, "depth", "millimetres");
single_channel_image!(LabelImage, u8, "label", "ids");

/// The usual depth unit (1 mm), the scale of a 16-bit depth PNG.
pub const DEFAULT_DEPTH_SCALE_M: f64 = 0.001;

impl DepthImage {
    /// A depth image from raw sensor units of `depth_scale_m` metres each
    /// (row-major, `width * height` values, 0 = no depth), rounded to the
    /// nearest millimetre: `1e-3` for millimetre PNGs, `1e-4` for a
    /// RealSense D405 (its `depth_units`).
    ///
    /// ```
    /// use affkp_core::DepthImage;
    /// let d405 = DepthImage::from_scaled(2, 1, &[8000, 0], 1e-4)?;
    /// assert_eq!(d405.as_slice(), &[800, 0]);
    /// # Ok::<(), affkp_core::CoreError>(())
    /// ```
    ///
    /// # Errors
    /// [`CoreError::OutOfRange`] for a scale that is not finite and in
    /// (0, 1] m, or a depth beyond 65.535 m (the largest millimetre
    /// value); [`CoreError::LengthMismatch`] when `raw` has not
    /// `width * height` values.
    pub fn from_scaled(
        width: usize,
        height: usize,
        raw: &[u16],
        depth_scale_m: f64,
    ) -> Result<Self> {
        if !(depth_scale_m.is_finite() && depth_scale_m > 0.0 && depth_scale_m <= 1.0) {
            return Err(CoreError::OutOfRange {
                what: "depth_scale_m",
                value: depth_scale_m,
                allowed: "(0, 1] m",
            });
        }
        let mm = raw
            .iter()
            .map(|&z| to_mm(f64::from(z) * depth_scale_m))
            .collect::<Result<Vec<u16>>>()?;
        Self::from_vec(width, height, mm)
    }

    /// A depth image from float metres (row-major, `width * height`
    /// values), as many tools write it (`.npy`, 32-bit TIFF or EXR):
    /// NaN, infinite, zero or negative values mean "no depth"; the rest is
    /// rounded to the nearest millimetre.
    ///
    /// # Errors
    /// [`CoreError::OutOfRange`] for a depth beyond 65.535 m;
    /// [`CoreError::LengthMismatch`] when `metres` has not `width * height`
    /// values.
    pub fn from_metres(width: usize, height: usize, metres: &[f32]) -> Result<Self> {
        let mm = metres
            .iter()
            .map(|&z| {
                let z = f64::from(z);
                if z.is_finite() && z > 0.0 {
                    to_mm(z)
                } else {
                    Ok(0)
                }
            })
            .collect::<Result<Vec<u16>>>()?;
        Self::from_vec(width, height, mm)
    }
}

fn to_mm(z_m: f64) -> Result<u16> {
    let mm = (z_m * 1000.0).round();
    if mm > f64::from(u16::MAX) {
        return Err(CoreError::OutOfRange {
            what: "depth (m)",
            value: z_m,
            allowed: "at most 65.535 m",
        });
    }
    Ok(mm as u16)
}

impl RgbImage {
    /// Wraps a `(height, width, 3)` array.
    ///
    /// # Errors
    /// [`CoreError::LengthMismatch`] when the last axis is not 3 long.
    pub fn from_array(data: Array3<u8>) -> Result<Self> {
        if data.shape()[2] != 3 {
            return Err(CoreError::LengthMismatch {
                what: "RGB channel axis",
                actual: data.shape()[2],
                expected: 3,
            });
        }
        Ok(RgbImage {
            data: if data.is_standard_layout() {
                data
            } else {
                data.as_standard_layout().into_owned()
            },
        })
    }

    /// Builds an image from a row-major interleaved RGB buffer.
    ///
    /// # Errors
    /// [`CoreError::LengthMismatch`] when `data.len() != width * height * 3`.
    pub fn from_vec(width: usize, height: usize, data: Vec<u8>) -> Result<Self> {
        let expected = width
            .checked_mul(height)
            .and_then(|n| n.checked_mul(3))
            .unwrap_or(usize::MAX);
        if data.len() != expected {
            return Err(CoreError::LengthMismatch {
                what: "RGB buffer",
                actual: data.len(),
                expected,
            });
        }
        let data = Array3::from_shape_vec((height, width, 3), data).map_err(|_| {
            CoreError::LengthMismatch {
                what: "RGB buffer",
                actual: 0,
                expected,
            }
        })?;
        Ok(RgbImage { data })
    }

    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.data.shape()[1]
    }

    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.data.shape()[0]
    }

    /// Size as `(width, height)`.
    pub fn size(&self) -> (usize, usize) {
        (self.width(), self.height())
    }

    /// Colour at column `u`, row `v`; `None` outside the image.
    pub fn get(&self, u: usize, v: usize) -> Option<[u8; 3]> {
        if u >= self.width() || v >= self.height() {
            return None;
        }
        Some([
            self.data[[v, u, 0]],
            self.data[[v, u, 1]],
            self.data[[v, u, 2]],
        ])
    }

    /// The underlying `(height, width, 3)` array.
    pub fn as_array(&self) -> &Array3<u8> {
        &self.data
    }

    /// The underlying array, by value.
    pub fn into_array(self) -> Array3<u8> {
        self.data
    }

    /// Checks that the image has the camera's size.
    ///
    /// # Errors
    /// [`CoreError::SizeMismatch`] naming both sizes.
    pub fn check_camera(&self, camera: &CameraIntrinsics) -> Result<()> {
        check_camera_size("RGB image", self.size(), camera)
    }
}

impl LabelImage {
    /// Checks that every pixel holds an affordance id 0..=6.
    ///
    /// # Errors
    /// [`CoreError::UnknownAffordanceId`] with the first bad id.
    pub fn check_affordance_ids(&self) -> Result<()> {
        match self
            .data
            .iter()
            .find(|&&id| id as usize >= crate::Affordance::COUNT)
        {
            Some(&id) => Err(CoreError::UnknownAffordanceId(id)),
            None => Ok(()),
        }
    }
}

#[cfg(feature = "image")]
mod io {
    use super::*;
    use crate::npy::NpyData;
    use image::{ImageBuffer, Luma, Rgb};
    use std::path::Path;

    /// Decodes an image file whose size is within [`crate::MAX_IMAGE_SIDE`]
    /// and [`crate::MAX_IMAGE_PIXELS`]; the size is read from the header
    /// before any pixel buffer is allocated.
    fn open(path: &Path) -> Result<image::DynamicImage> {
        let bytes = crate::files::read_limited(path, crate::files::MAX_DATA_BYTES)?;
        let bad = |e: image::ImageError| CoreError::Image {
            path: path.to_owned(),
            reason: e.to_string(),
        };
        let reader = || {
            image::ImageReader::new(std::io::Cursor::new(&bytes[..]))
                .with_guessed_format()
                .map_err(|e| CoreError::io(path, e))
        };
        let (w, h) = reader()?.into_dimensions().map_err(bad)?;
        crate::limits::check_image_size(&path.display().to_string(), u64::from(w), u64::from(h))?;
        let mut limits = image::Limits::default();
        limits.max_image_width = Some(crate::MAX_IMAGE_SIDE);
        limits.max_image_height = Some(crate::MAX_IMAGE_SIDE);
        limits.max_alloc = Some(crate::MAX_IMAGE_PIXELS * 16);
        let mut r = reader()?;
        r.limits(limits);
        r.decode().map_err(bad)
    }

    /// Encodes `buf` and writes it atomically ([`crate::write_atomic`]).
    fn save<P, C>(buf: &ImageBuffer<P, C>, path: &Path, format: image::ImageFormat) -> Result<()>
    where
        P: image::PixelWithColorType,
        [P::Subpixel]: image::EncodableLayout,
        C: std::ops::Deref<Target = [P::Subpixel]>,
    {
        let mut bytes = Vec::new();
        buf.write_to(&mut std::io::Cursor::new(&mut bytes), format)
            .map_err(|e| CoreError::Image {
                path: path.to_owned(),
                reason: e.to_string(),
            })?;
        crate::files::write_bytes(path, &bytes)
    }

    impl DepthImage {
        /// Reads a 16-bit greyscale PNG of millimetres.
        ///
        /// # Errors
        /// [`CoreError::Io`] when the file cannot be read;
        /// [`CoreError::Image`] when it cannot be decoded or is not 16-bit
        /// greyscale (an 8-bit image cannot hold millimetres).
        pub fn read_png(path: impl AsRef<Path>) -> Result<Self> {
            let path = path.as_ref();
            match open(path)? {
                image::DynamicImage::ImageLuma16(buf) => {
                    let (w, h) = buf.dimensions();
                    Self::from_vec(w as usize, h as usize, buf.into_raw())
                }
                other => Err(CoreError::Image {
                    path: path.to_owned(),
                    reason: format!(
                        "a depth image must be 16-bit greyscale, this one is {:?}",
                        other.color()
                    ),
                }),
            }
        }

        /// Reads a depth image in the forms sensors and tools write, with
        /// `depth_scale_m` metres per stored unit:
        ///
        /// - a 16-bit greyscale PNG (`None`: millimetres, `1e-3`; a
        ///   RealSense D405 writes `1e-4`);
        /// - a `.npy` array `[H, W]` of float32 / float64 (`None`: metres,
        ///   `1.0`; NaN, infinite, zero or negative = no depth) or of
        ///   int32 / int64 (`None`: `1e-3`; zero or negative = no depth).
        ///
        /// The result is millimetres, as every [`DepthImage`]. The depth
        /// must be registered to the colour image (one camera, one size);
        /// lens distortion is not modelled (rectify first).
        ///
        /// # Errors
        /// Those of [`DepthImage::read_png`], [`crate::read_npy`] and
        /// [`DepthImage::from_scaled`]; [`CoreError::Npy`] for an array that
        /// is not 2-D or holds bytes or booleans.
        pub fn read_scaled(path: impl AsRef<Path>, depth_scale_m: Option<f64>) -> Result<Self> {
            let path = path.as_ref();
            let is_npy = path
                .extension()
                .and_then(|e| e.to_str())
                .is_some_and(|e| e.eq_ignore_ascii_case("npy"));
            if !is_npy {
                let mm = Self::read_png(path)?;
                return match depth_scale_m {
                    None => Ok(mm),
                    Some(s) => {
                        let (w, h) = mm.size();
                        Self::from_scaled(w, h, mm.as_slice(), s)
                    }
                };
            }
            let npy = crate::npy::read_npy(path)?;
            let bad = |reason: String| CoreError::Npy {
                path: path.to_owned(),
                reason,
            };
            let &[h, w] = npy.shape.as_slice() else {
                return Err(bad(format!(
                    "a depth array must be 2-D [H, W], this one has shape {:?}",
                    npy.shape
                )));
            };
            let float = matches!(npy.data, NpyData::F32(_) | NpyData::F64(_));
            let integer = matches!(npy.data, NpyData::I32(_) | NpyData::I64(_));
            if !(float || integer) {
                return Err(bad(format!(
                    "a depth array must hold floats (metres) or integers (sensor units), not {}",
                    npy.dtype()
                )));
            }
            let scale = depth_scale_m.unwrap_or(if float { 1.0 } else { DEFAULT_DEPTH_SCALE_M });
            if !(scale.is_finite() && scale > 0.0 && scale <= 1.0) {
                return Err(CoreError::OutOfRange {
                    what: "depth_scale_m",
                    value: scale,
                    allowed: "(0, 1] m",
                });
            }
            let values: Vec<f64> = match npy.to_f64() {
                Some(f) => f.into_iter().collect(),
                None => npy
                    .to_i64()
                    .expect("an integer array")
                    .into_iter()
                    .map(|x| x as f64)
                    .collect(),
            };
            let metres: Vec<f32> = values
                .iter()
                .map(|&x| {
                    let m = x * scale;
                    if m.is_finite() && m > 0.0 {
                        m as f32
                    } else {
                        0.0
                    }
                })
                .collect();
            Self::from_metres(w, h, &metres)
        }

        /// Writes a 16-bit greyscale PNG.
        ///
        /// # Errors
        /// [`CoreError::Write`] or [`CoreError::Image`] when writing fails
        /// (atomically: a previous file stays whole).
        pub fn write_png(&self, path: impl AsRef<Path>) -> Result<()> {
            let path = path.as_ref();
            let (w, h) = self.size();
            let raw: Vec<u16> = self.data.iter().copied().collect();
            let buf: ImageBuffer<Luma<u16>, Vec<u16>> =
                ImageBuffer::from_raw(w as u32, h as u32, raw).expect("size matches buffer");
            save(&buf, path, image::ImageFormat::Png)
        }
    }

    impl RgbImage {
        /// Reads a PNG or JPEG (format from the content); greyscale and
        /// alpha images are converted to RGB.
        ///
        /// # Errors
        /// [`CoreError::Io`] when the file cannot be read;
        /// [`CoreError::Image`] when it cannot be decoded.
        pub fn read(path: impl AsRef<Path>) -> Result<Self> {
            let path = path.as_ref();
            let buf = open(path)?.into_rgb8();
            let (w, h) = buf.dimensions();
            Self::from_vec(w as usize, h as usize, buf.into_raw())
        }

        /// Writes a PNG, or a JPEG when the extension is `.jpg` / `.jpeg`.
        ///
        /// # Errors
        /// [`CoreError::Write`] or [`CoreError::Image`] when writing fails
        /// (atomically: a previous file stays whole).
        pub fn write(&self, path: impl AsRef<Path>) -> Result<()> {
            let path = path.as_ref();
            let (w, h) = self.size();
            let raw: Vec<u8> = self.data.iter().copied().collect();
            let buf: ImageBuffer<Rgb<u8>, Vec<u8>> =
                ImageBuffer::from_raw(w as u32, h as u32, raw).expect("size matches buffer");
            let jpeg = path
                .extension()
                .and_then(|e| e.to_str())
                .is_some_and(|e| e.eq_ignore_ascii_case("jpg") || e.eq_ignore_ascii_case("jpeg"));
            let format = if jpeg {
                image::ImageFormat::Jpeg
            } else {
                image::ImageFormat::Png
            };
            save(&buf, path, format)
        }
    }

    impl LabelImage {
        /// Reads an 8-bit greyscale PNG.
        ///
        /// # Errors
        /// [`CoreError::Io`] when the file cannot be read;
        /// [`CoreError::Image`] when it cannot be decoded or is not 8-bit
        /// greyscale.
        pub fn read_png(path: impl AsRef<Path>) -> Result<Self> {
            let path = path.as_ref();
            match open(path)? {
                image::DynamicImage::ImageLuma8(buf) => {
                    let (w, h) = buf.dimensions();
                    let data = Array2::from_shape_vec((h as usize, w as usize), buf.into_raw())
                        .expect("size matches buffer");
                    Ok(LabelImage { data })
                }
                other => Err(CoreError::Image {
                    path: path.to_owned(),
                    reason: format!(
                        "a label image must be 8-bit greyscale, this one is {:?}",
                        other.color()
                    ),
                }),
            }
        }

        /// Writes an 8-bit greyscale PNG.
        ///
        /// # Errors
        /// [`CoreError::Write`] or [`CoreError::Image`] when writing fails
        /// (atomically: a previous file stays whole).
        pub fn write_png(&self, path: impl AsRef<Path>) -> Result<()> {
            let path = path.as_ref();
            let (w, h) = self.size();
            let raw: Vec<u8> = self.data.iter().copied().collect();
            let buf: ImageBuffer<Luma<u8>, Vec<u8>> =
                ImageBuffer::from_raw(w as u32, h as u32, raw).expect("size matches buffer");
            save(&buf, path, image::ImageFormat::Png)
        }
    }
}
