//! The framework-free contract of a network: [`NetworkInput`] in,
//! [`Prediction`] out.

use affkp_core::{Affordance, PointCloud, RgbImage};
use affkp_data::TrainingExample;
use ndarray::{Array2, Array3, ArrayView2, ArrayView3, Axis};

use crate::error::{ModelError, Result};

/// Number of classes: background and the six affordances (ids 0..=6,
/// [`Affordance`] order).
pub const NUM_CLASSES: usize = 7;

/// What a network sees for one RGB-D frame: the RGB image and N points
/// sampled from the depth image, each with its normal, colour and pixel.
///
/// Conventions: metres, OpenCV camera frame (x right, y down, z forward);
/// normals are unit vectors toward the camera (zeros where the depth image
/// gives none); colours in `[0, 1]`; pixel `(u, v)` = (column, row) of the
/// point in `rgb`, which must be registered to the depth image the points
/// came from.
#[derive(Clone, Debug, PartialEq)]
pub struct NetworkInput {
    /// The RGB image, registered to the depth image.
    pub rgb: RgbImage,
    /// Points `[N, 3]`, metres, camera frame.
    pub points: Array2<f32>,
    /// Unit normals `[N, 3]` (zeros where unknown).
    pub normals: Array2<f32>,
    /// Colours `[N, 3]` in `[0, 1]`.
    pub colors: Array2<f32>,
    /// Pixels `[N, 2]` as `(u, v)`.
    pub pixels: Array2<u32>,
}

impl NetworkInput {
    /// The input of a cloud sampled from a depth image (e.g. with
    /// [`PointCloud::from_depth`]) and the RGB image registered to it: the
    /// path of a user with their own camera. Colours come from the cloud, or
    /// from `rgb` at each point's pixel when the cloud has none; missing
    /// normals are zeros.
    ///
    /// # Errors
    /// [`ModelError::EmptyInput`], [`ModelError::MissingPixels`],
    /// [`ModelError::PixelOutOfImage`], [`ModelError::NonFinite`].
    pub fn from_cloud(cloud: &PointCloud, rgb: &RgbImage) -> Result<Self> {
        let n = cloud.len();
        if n == 0 {
            return Err(ModelError::EmptyInput);
        }
        let pixels = cloud.pixels().ok_or(ModelError::MissingPixels)?;
        let mut points = Array2::<f32>::zeros((n, 3));
        let mut normals = Array2::<f32>::zeros((n, 3));
        let mut colors = Array2::<f32>::zeros((n, 3));
        let mut px = Array2::<u32>::zeros((n, 2));
        for (i, p) in cloud.points().iter().enumerate() {
            let [u, v] = pixels[i];
            let Some(c) = rgb.get(u as usize, v as usize) else {
                return Err(ModelError::PixelOutOfImage {
                    index: i,
                    u,
                    v,
                    width: rgb.width(),
                    height: rgb.height(),
                });
            };
            let c = cloud.colors().map_or(c, |cs| cs[i]);
            for a in 0..3 {
                points[[i, a]] = p[a] as f32;
                colors[[i, a]] = f32::from(c[a]) / 255.0;
            }
            if let Some(ns) = cloud.normals() {
                for a in 0..3 {
                    normals[[i, a]] = ns[i][a] as f32;
                }
            }
            px[[i, 0]] = u;
            px[[i, 1]] = v;
        }
        let input = NetworkInput {
            rgb: rgb.clone(),
            points,
            normals,
            colors,
            pixels: px,
        };
        input.validate()?;
        Ok(input)
    }

    /// The input part of a training example (its augmented sample's RGB
    /// image and its sampled points).
    pub fn from_example(example: &TrainingExample) -> Self {
        NetworkInput {
            rgb: example.sample.rgb.clone(),
            points: example.points.clone(),
            normals: example.normals.clone(),
            colors: example.colors.clone(),
            pixels: example.pixels.clone(),
        }
    }

    /// Number of points N.
    pub fn len(&self) -> usize {
        self.points.nrows()
    }

    /// Whether there are no points.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Checks shapes, finiteness and that every pixel lies in the image.
    ///
    /// # Errors
    /// [`ModelError::EmptyInput`], [`ModelError::ShapeMismatch`],
    /// [`ModelError::NonFinite`], [`ModelError::PixelOutOfImage`].
    pub fn validate(&self) -> Result<()> {
        let n = self.len();
        if n == 0 {
            return Err(ModelError::EmptyInput);
        }
        let want = |what, a: ArrayView2<'_, f32>| -> Result<()> {
            if a.dim() != (n, 3) {
                return Err(ModelError::ShapeMismatch {
                    what,
                    actual: a.shape().to_vec(),
                    expected: format!("[{n}, 3]"),
                });
            }
            if let Some(row) = a
                .axis_iter(Axis(0))
                .position(|r| r.iter().any(|x| !x.is_finite()))
            {
                return Err(ModelError::NonFinite { what, row });
            }
            Ok(())
        };
        want("points", self.points.view())?;
        want("normals", self.normals.view())?;
        want("colors", self.colors.view())?;
        if self.pixels.dim() != (n, 2) {
            return Err(ModelError::ShapeMismatch {
                what: "pixels",
                actual: self.pixels.shape().to_vec(),
                expected: format!("[{n}, 2]"),
            });
        }
        let (w, h) = self.rgb.size();
        for (i, p) in self.pixels.axis_iter(Axis(0)).enumerate() {
            if p[0] as usize >= w || p[1] as usize >= h {
                return Err(ModelError::PixelOutOfImage {
                    index: i,
                    u: p[0],
                    v: p[1],
                    width: w,
                    height: h,
                });
            }
        }
        Ok(())
    }

    /// The points as `[x, y, z]` rows.
    pub(crate) fn xyz(&self) -> Vec<[f32; 3]> {
        self.points
            .axis_iter(Axis(0))
            .map(|r| [r[0], r[1], r[2]])
            .collect()
    }
}

/// What a network predicts for the N points of a [`NetworkInput`].
///
/// Offsets follow affkp-vote's convention: `offsets[i][j] = kp_j - x_i`
/// (metres, camera frame), so point i votes `x_i + offsets[i][j]` for
/// keypoint j (the paper's `vkp_i^j = x_i + of_i^j`). Pass both to
/// `affkp_vote::vote` through [`Prediction::probabilities`] and
/// [`Prediction::offsets`] views, without a copy.
#[derive(Clone, Debug, PartialEq)]
pub struct Prediction {
    /// Class probabilities `[N, 7]` in label order; each row sums to 1.
    pub probabilities: Array2<f32>,
    /// Offsets `[N, 4, 3]` to the four keypoints of the point's region.
    pub offsets: Array3<f32>,
    /// With a side head (`FakpConfig::side_head`): per point, the
    /// probabilities `[N, 2]` that it lies nearer kp2 than kp1 and nearer
    /// kp4 than kp3, for [`crate::orient_regions`] after voting; `None`
    /// for networks without one.
    pub sides: Option<Array2<f32>>,
}

impl Prediction {
    /// Checks the shapes against `n` points and that rows are finite.
    ///
    /// # Errors
    /// [`ModelError::ShapeMismatch`], [`ModelError::NonFinite`].
    pub fn validate(&self, n: usize) -> Result<()> {
        if self.probabilities.dim() != (n, NUM_CLASSES) {
            return Err(ModelError::ShapeMismatch {
                what: "probabilities",
                actual: self.probabilities.shape().to_vec(),
                expected: format!("[{n}, 7]"),
            });
        }
        if self.offsets.dim() != (n, 4, 3) {
            return Err(ModelError::ShapeMismatch {
                what: "offsets",
                actual: self.offsets.shape().to_vec(),
                expected: format!("[{n}, 4, 3]"),
            });
        }
        if let Some(sides) = &self.sides
            && sides.dim() != (n, 2)
        {
            return Err(ModelError::ShapeMismatch {
                what: "sides",
                actual: sides.shape().to_vec(),
                expected: format!("[{n}, 2]"),
            });
        }
        if let Some(row) = self
            .probabilities
            .axis_iter(Axis(0))
            .position(|r| r.iter().any(|x| !x.is_finite()))
        {
            return Err(ModelError::NonFinite {
                what: "probabilities",
                row,
            });
        }
        Ok(())
    }

    /// The most probable class of each point (ties: the lower id).
    pub fn labels(&self) -> Vec<u8> {
        self.probabilities
            .axis_iter(Axis(0))
            .map(|r| {
                let mut best = 0;
                for c in 1..r.len() {
                    if r[c] > r[best] {
                        best = c;
                    }
                }
                best as u8
            })
            .collect()
    }

    /// A view of the offsets, `[N, 4, 3]`.
    pub fn offsets_view(&self) -> ArrayView3<'_, f32> {
        self.offsets.view()
    }

    /// Dense per-pixel class probabilities `[7, height, width]` (planar, the
    /// layout affkp-metrics' weighted F-measure reads fastest): each pixel
    /// takes the probabilities of the nearest sampled point in the image
    /// (a multi-source breadth-first fill over the 4-connected grid, so
    /// "nearest" is in city-block distance; ties go to the point reached
    /// first in raster order). This is how a per-point network is scored
    /// with a per-pixel metric; pixels where no point lands take their
    /// neighbours' values.
    ///
    /// # Errors
    /// [`ModelError::ShapeMismatch`] when `pixels` is not `[N, 2]`;
    /// [`ModelError::PixelOutOfImage`] for a pixel outside `width x height`.
    pub fn dense_probabilities(
        &self,
        pixels: ArrayView2<'_, u32>,
        width: usize,
        height: usize,
    ) -> Result<Array3<f32>> {
        let n = self.probabilities.nrows();
        if pixels.dim() != (n, 2) {
            return Err(ModelError::ShapeMismatch {
                what: "pixels",
                actual: pixels.shape().to_vec(),
                expected: format!("[{n}, 2]"),
            });
        }
        let mut owner = vec![u32::MAX; width * height];
        let mut queue = std::collections::VecDeque::with_capacity(width * height);
        let mut seeds: Vec<(usize, u32)> = Vec::with_capacity(n);
        for (i, p) in pixels.axis_iter(Axis(0)).enumerate() {
            let (u, v) = (p[0] as usize, p[1] as usize);
            if u >= width || v >= height {
                return Err(ModelError::PixelOutOfImage {
                    index: i,
                    u: p[0],
                    v: p[1],
                    width,
                    height,
                });
            }
            seeds.push((v * width + u, i as u32));
        }
        // Raster order decides which point owns a pixel hit twice.
        seeds.sort_unstable();
        for (k, i) in seeds {
            if owner[k] == u32::MAX {
                owner[k] = i;
                queue.push_back(k);
            }
        }
        while let Some(k) = queue.pop_front() {
            let (u, v) = (k % width, k / width);
            let o = owner[k];
            let mut visit = |kk: usize| {
                if owner[kk] == u32::MAX {
                    owner[kk] = o;
                    queue.push_back(kk);
                }
            };
            if v > 0 {
                visit(k - width);
            }
            if u > 0 {
                visit(k - 1);
            }
            if u + 1 < width {
                visit(k + 1);
            }
            if v + 1 < height {
                visit(k + width);
            }
        }
        let mut out = Array3::<f32>::zeros((NUM_CLASSES, height, width));
        if n == 0 {
            out.index_axis_mut(Axis(0), 0).fill(1.0);
            return Ok(out);
        }
        for (k, &o) in owner.iter().enumerate() {
            let (u, v) = (k % width, k / width);
            let row = self.probabilities.row(o as usize);
            for c in 0..NUM_CLASSES {
                out[[c, v, u]] = row[c];
            }
        }
        Ok(out)
    }
}

/// The label names in class order, for tables.
pub fn class_names() -> [&'static str; NUM_CLASSES] {
    let mut names = [""; NUM_CLASSES];
    for (c, name) in names.iter_mut().enumerate() {
        *name = Affordance::from_id(c as u8).map_or("?", |a| a.name());
    }
    names
}
