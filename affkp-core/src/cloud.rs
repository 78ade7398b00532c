//! Point clouds sampled from depth images, as PVN3D builds its network input
//! (`ethnhe/PVN3D`, its data set loaders: points drawn at random without
//! replacement from pixels with valid depth, 12,288 per image, padded by
//! wrapping when fewer; back-projection `x = (u - cx) z / fx`,
//! `y = (v - cy) z / fy`).

use nalgebra::{Point3, Vector3};
use ndarray::Array2;
use rand::SeedableRng;
use rand::rngs::StdRng;
use serde::{Deserialize, Serialize};

use crate::camera::CameraIntrinsics;
use crate::error::{CoreError, Result};
use crate::image::{DepthImage, RgbImage};
use crate::normals::{NormalConfig, NormalEstimator};

/// How to turn a depth image into a cloud.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CloudConfig {
    /// Number of points to sample; `None` keeps every valid pixel. With
    /// fewer valid pixels than asked, the valid ones are repeated in order
    /// (PVN3D's wrap padding).
    pub num_points: Option<usize>,
    /// Fewer valid pixels than this is an error (PVN3D skips such images).
    pub min_valid: usize,
    /// Depths above this (millimetres) are invalid, like depth 0.
    pub max_depth_mm: u16,
    /// Seed of the sampling.
    pub seed: u64,
    /// Normal estimation; `None` builds a cloud without normals.
    pub normals: Option<NormalConfig>,
}

impl CloudConfig {
    /// Whether a depth reading (millimetres) is valid for a cloud:
    /// `0 < z <= max_depth_mm`.
    pub fn is_valid_depth(&self, z: u16) -> bool {
        z != 0 && z <= self.max_depth_mm
    }
}

impl Default for CloudConfig {
    /// PVN3D's input: 12,288 points, at least 400 valid pixels, depth up to
    /// 2 m, seed 0, normals on.
    fn default() -> Self {
        CloudConfig {
            num_points: Some(12_288),
            min_valid: 400,
            max_depth_mm: 2000,
            seed: 0,
            normals: Some(NormalConfig::default()),
        }
    }
}

/// A point cloud in the camera frame (metres), with optional per-point
/// normals, colours and source pixels, all of the same length.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PointCloud {
    points: Vec<Point3<f64>>,
    normals: Option<Vec<Vector3<f64>>>,
    colors: Option<Vec<[u8; 3]>>,
    pixels: Option<Vec<[u32; 2]>>,
}

fn check_len(what: &'static str, actual: usize, expected: usize) -> Result<()> {
    if actual != expected {
        return Err(CoreError::LengthMismatch {
            what,
            actual,
            expected,
        });
    }
    Ok(())
}

impl PointCloud {
    /// A cloud of bare points.
    pub fn new(points: Vec<Point3<f64>>) -> Self {
        PointCloud {
            points,
            ..Default::default()
        }
    }

    /// Attaches one normal per point.
    ///
    /// # Errors
    /// [`CoreError::LengthMismatch`] when the counts differ.
    pub fn with_normals(mut self, normals: Vec<Vector3<f64>>) -> Result<Self> {
        check_len("normals", normals.len(), self.points.len())?;
        self.normals = Some(normals);
        Ok(self)
    }

    /// Attaches one RGB colour per point.
    ///
    /// # Errors
    /// [`CoreError::LengthMismatch`] when the counts differ.
    pub fn with_colors(mut self, colors: Vec<[u8; 3]>) -> Result<Self> {
        check_len("colours", colors.len(), self.points.len())?;
        self.colors = Some(colors);
        Ok(self)
    }

    /// Attaches the source pixel `[u, v]` of each point.
    ///
    /// # Errors
    /// [`CoreError::LengthMismatch`] when the counts differ.
    pub fn with_pixels(mut self, pixels: Vec<[u32; 2]>) -> Result<Self> {
        check_len("pixels", pixels.len(), self.points.len())?;
        self.pixels = Some(pixels);
        Ok(self)
    }

    /// Samples a cloud from a depth image (millimetres), as PVN3D does:
    /// valid pixels are those with `0 < depth <= max_depth_mm`; `num_points`
    /// of them are drawn at random without replacement (seeded) and kept in
    /// raster order, or, when fewer are valid, all of them are taken and
    /// repeated by wrapping. Each point is the back-projection of its pixel
    /// (`x = (u - cx) z / fx`), with its normal (see [`crate::normal_map`]),
    /// its colour when `rgb` is given, and its pixel.
    ///
    /// # Errors
    /// [`CoreError::InvalidIntrinsic`] / [`CoreError::InvalidCameraSize`] for
    /// a bad camera; [`CoreError::SizeMismatch`] when an image's size is not
    /// the camera's; [`CoreError::InvalidConfig`] for `num_points == Some(0)`
    /// or a bad normal configuration; [`CoreError::TooManyPoints`] when
    /// `num_points` exceeds [`crate::MAX_CLOUD_POINTS`];
    /// [`CoreError::TooFewValidPixels`] below `min_valid`;
    /// [`CoreError::EmptyCloud`] when no pixel is valid.
    ///
    /// ```
    /// use affkp_core::{CameraIntrinsics, CloudConfig, DepthImage, PointCloud};
    /// let cam = CameraIntrinsics::new(500.0, 500.0, 32.0, 24.0, 64, 48).unwrap();
    /// let depth = DepthImage::from_vec(64, 48, vec![800; 64 * 48]).unwrap();
    /// let cfg = CloudConfig { num_points: Some(1000), ..CloudConfig::default() };
    /// let cloud = PointCloud::from_depth(&depth, None, &cam, &cfg).unwrap();
    /// assert_eq!(cloud.len(), 1000);
    /// assert!(cloud.points().iter().all(|p| (p.z - 0.8).abs() < 1e-12));
    /// ```
    pub fn from_depth(
        depth: &DepthImage,
        rgb: Option<&RgbImage>,
        camera: &CameraIntrinsics,
        config: &CloudConfig,
    ) -> Result<Self> {
        check_inputs(depth, rgb, camera, config)?;
        if config.num_points == Some(0) {
            return Err(CoreError::InvalidConfig("num_points must be > 0".into()));
        }
        if let Some(n) = config.num_points
            && n > crate::limits::MAX_CLOUD_POINTS
        {
            return Err(CoreError::TooManyPoints {
                requested: n,
                max: crate::limits::MAX_CLOUD_POINTS,
            });
        }
        let d = depth.as_slice();
        let is_valid = |z: u16| config.is_valid_depth(z);
        // A branch-free count first: sampling then needs only the valid
        // pixels of the drawn ranks, not a list of every valid pixel.
        let n_valid = d.iter().filter(|&&z| is_valid(z)).count();
        if n_valid < config.min_valid {
            return Err(CoreError::TooFewValidPixels {
                valid: n_valid,
                required: config.min_valid,
            });
        }
        if n_valid == 0 {
            return Err(CoreError::EmptyCloud);
        }
        let all_valid = || -> Vec<u32> {
            d.iter()
                .enumerate()
                .filter(|&(_, &z)| is_valid(z))
                .map(|(i, _)| i as u32)
                .collect()
        };
        let chosen: Vec<u32> = match config.num_points {
            None => all_valid(),
            Some(n) if n < n_valid => {
                let mut rng = StdRng::seed_from_u64(config.seed);
                let mut ranks = rand::seq::index::sample(&mut rng, n_valid, n).into_vec();
                ranks.sort_unstable();
                // Walk the image once, emitting the valid pixel of each drawn
                // rank (ranks count valid pixels in raster order).
                let mut chosen = Vec::with_capacity(n);
                let mut next = ranks.iter().copied().peekable();
                let mut rank = 0;
                for (i, &z) in d.iter().enumerate() {
                    if !is_valid(z) {
                        continue;
                    }
                    if next.peek() == Some(&rank) {
                        chosen.push(i as u32);
                        next.next();
                        if next.peek().is_none() {
                            break;
                        }
                    }
                    rank += 1;
                }
                chosen
            }
            Some(n) => {
                let valid = all_valid();
                (0..n).map(|i| valid[i % valid.len()]).collect()
            }
        };
        Ok(assemble(depth, rgb, camera, config, &chosen))
    }

    /// A cloud of the given pixels of a depth image, each back-projected
    /// with its normal, colour and pixel exactly as [`PointCloud::from_depth`]
    /// does: for callers that choose the pixels themselves (e.g. a training
    /// loader that draws more points from labelled regions). `pixels` are
    /// raster indices `v * width + u`, in the order the points should have
    /// (repeats allowed); `config.num_points`, `seed` and `min_valid` are
    /// not used, `max_depth_mm` and `normals` are.
    ///
    /// # Errors
    /// The camera and size errors of [`PointCloud::from_depth`];
    /// [`CoreError::EmptyCloud`] for no pixels; [`CoreError::TooManyPoints`]
    /// above [`crate::MAX_CLOUD_POINTS`]; [`CoreError::InvalidConfig`]
    /// naming the first pixel outside the image or without valid depth.
    ///
    /// ```
    /// use affkp_core::{CameraIntrinsics, CloudConfig, DepthImage, PointCloud};
    /// let cam = CameraIntrinsics::new(500.0, 500.0, 32.0, 24.0, 64, 48).unwrap();
    /// let depth = DepthImage::from_vec(64, 48, vec![800; 64 * 48]).unwrap();
    /// let cfg = CloudConfig::default();
    /// let cloud = PointCloud::from_depth_pixels(&depth, None, &cam, &cfg, &[0, 65]).unwrap();
    /// assert_eq!(cloud.pixels().unwrap(), &[[0, 0], [1, 1]]);
    /// ```
    pub fn from_depth_pixels(
        depth: &DepthImage,
        rgb: Option<&RgbImage>,
        camera: &CameraIntrinsics,
        config: &CloudConfig,
        pixels: &[u32],
    ) -> Result<Self> {
        check_inputs(depth, rgb, camera, config)?;
        if pixels.is_empty() {
            return Err(CoreError::EmptyCloud);
        }
        if pixels.len() > crate::limits::MAX_CLOUD_POINTS {
            return Err(CoreError::TooManyPoints {
                requested: pixels.len(),
                max: crate::limits::MAX_CLOUD_POINTS,
            });
        }
        let (w, h) = depth.size();
        let d = depth.as_slice();
        for (k, &i) in pixels.iter().enumerate() {
            match d.get(i as usize) {
                None => {
                    return Err(CoreError::InvalidConfig(format!(
                        "pixel {k} (raster index {i}) lies outside the {w}x{h} image"
                    )));
                }
                Some(&z) if !config.is_valid_depth(z) => {
                    return Err(CoreError::InvalidConfig(format!(
                        "pixel {k} (raster index {i}) has no valid depth ({z} mm)"
                    )));
                }
                Some(_) => {}
            }
        }
        Ok(assemble(depth, rgb, camera, config, pixels))
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether the cloud has no points.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The points, metres.
    pub fn points(&self) -> &[Point3<f64>] {
        &self.points
    }

    /// The unit normals, if any (zero where the depth gave none).
    pub fn normals(&self) -> Option<&[Vector3<f64>]> {
        self.normals.as_deref()
    }

    /// The colours, if any.
    pub fn colors(&self) -> Option<&[[u8; 3]]> {
        self.colors.as_deref()
    }

    /// The source pixel `[u, v]` (column, row) of each point, if known.
    pub fn pixels(&self) -> Option<&[[u32; 2]]> {
        self.pixels.as_deref()
    }

    /// The points as an `(N, 3)` array, the layout the network and the
    /// voting take.
    pub fn points_array(&self) -> Array2<f64> {
        let mut a = Array2::zeros((self.points.len(), 3));
        for (mut row, p) in a.rows_mut().into_iter().zip(&self.points) {
            row[0] = p.x;
            row[1] = p.y;
            row[2] = p.z;
        }
        a
    }

    /// The normals as an `(N, 3)` array, if any.
    pub fn normals_array(&self) -> Option<Array2<f64>> {
        let normals = self.normals.as_ref()?;
        let mut a = Array2::zeros((normals.len(), 3));
        for (mut row, n) in a.rows_mut().into_iter().zip(normals) {
            row[0] = n.x;
            row[1] = n.y;
            row[2] = n.z;
        }
        Some(a)
    }
}

/// The checks both constructors from a depth image share.
fn check_inputs(
    depth: &DepthImage,
    rgb: Option<&RgbImage>,
    camera: &CameraIntrinsics,
    config: &CloudConfig,
) -> Result<()> {
    camera.validate()?;
    depth.check_camera(camera)?;
    if let Some(rgb) = rgb {
        rgb.check_camera(camera)?;
    }
    if let Some(n) = &config.normals {
        n.validate()?;
    }
    Ok(())
}

/// The cloud of the chosen raster indices (in the image, with valid depth).
fn assemble(
    depth: &DepthImage,
    rgb: Option<&RgbImage>,
    camera: &CameraIntrinsics,
    config: &CloudConfig,
    chosen: &[u32],
) -> PointCloud {
    let (w, _) = depth.size();
    let d = depth.as_slice();
    let max = config.max_depth_mm;
    let pixels: Vec<[u32; 2]> = chosen
        .iter()
        .map(|&i| [i % w as u32, i / w as u32])
        .collect();
    let points = pixels
        .iter()
        .zip(chosen)
        .map(|(&[u, v], &i)| {
            camera.backproject(
                f64::from(u),
                f64::from(v),
                f64::from(d[i as usize]) / 1000.0,
            )
        })
        .collect();
    let normals = config.normals.map(|cfg| {
        let est = NormalEstimator::new(depth, camera, max, &cfg);
        pixels
            .iter()
            .map(|&[u, v]| {
                let n = est.at(u as usize, v as usize);
                Vector3::new(f64::from(n[0]), f64::from(n[1]), f64::from(n[2]))
            })
            .collect()
    });
    let colors = rgb.map(|rgb| {
        let a = rgb.as_array();
        pixels
            .iter()
            .map(|&[u, v]| {
                let (u, v) = (u as usize, v as usize);
                [a[[v, u, 0]], a[[v, u, 1]], a[[v, u, 2]]]
            })
            .collect()
    });
    PointCloud {
        points,
        normals,
        colors,
        pixels: Some(pixels),
    }
}
