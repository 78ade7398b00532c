//! Training examples: a sample's point cloud (affkp-core's PVN3D sampling,
//! with normals and colours), per-point labels, instance ids and offset
//! targets to the keypoints of the point's region; and [`Dataset`], random
//! access to a data set folder in our layout.

use std::path::{Path, PathBuf};

use affkp_core::{CameraIntrinsics, CloudConfig, PointCloud};
use ndarray::{Array1, Array2, Array3};
use serde::{Deserialize, Serialize};

use crate::augment::Augment;
use crate::error::{DataError, Result};
use crate::rng::mix;
use crate::sample::{Sample, SampleRegion, parse_split};
use rand::SeedableRng;

/// How to turn a sample into a training example.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ExampleConfig {
    /// Point sampling and normals (its `seed` is replaced by one derived from
    /// the example's seed).
    pub cloud: CloudConfig,
    /// Augmentations applied to the sample first.
    pub augment: Augment,
    /// Draw this share of the `cloud.num_points` points from pixels inside
    /// affordance regions (label != 0) and the rest from the other valid
    /// pixels, each part uniformly without replacement, instead of drawing
    /// all of them uniformly (`None`, PVN3D's sampling). For training only:
    /// on cluttered table scenes regions cover a few per cent of the image,
    /// so uniform sampling puts a few per cent of the points, and of the
    /// keypoint-offset supervision, on them. When one part has too few
    /// pixels the other makes up the count; with fewer valid pixels than
    /// points, or no `num_points`, sampling is uniform. Must lie in [0, 1].
    pub foreground_share: Option<f64>,
}

/// One network input with its targets, for N sampled points.
///
/// Offsets follow the shared convention `offset[i][j] = kp_j - x_i`
/// (metres, camera frame), so the vote of point i for keypoint j is
/// `x_i + offset[i][j]` (the voted keypoint `vkp_i^j = x_i + of_i^j` of
/// FAKP-Net, "3D Affordance Keypoint Detection for Robotic Manipulation",
/// Sec. III, "3D Keypoints Offsets Decoder").
#[derive(Clone, Debug, PartialEq)]
pub struct TrainingExample {
    /// The (augmented) sample the points came from.
    pub sample: Sample,
    /// Points, `[N, 3]`, metres, camera frame.
    pub points: Array2<f32>,
    /// Unit normals toward the camera, `[N, 3]` (zeros when normals are off).
    pub normals: Array2<f32>,
    /// Colours in [0, 1], `[N, 3]`.
    pub colors: Array2<f32>,
    /// Source pixels `(u, v)`, `[N, 2]`.
    pub pixels: Array2<u32>,
    /// Affordance ids 0..=6, `[N]`.
    pub labels: Array1<u8>,
    /// Instance ids, 0 = none, `[N]`.
    pub instances: Array1<u8>,
    /// Index into `sample.regions` of each point's region, `-1` for none, `[N]`.
    pub region: Array1<i32>,
    /// Offsets to the four keypoints of the point's region, `[N, 4, 3]`;
    /// zero where `region` is -1.
    pub offsets: Array3<f32>,
}

/// Builds a training example from a sample: augment, sample the cloud,
/// look up each point's label, instance and region, and compute its offsets.
///
/// # Errors
/// Augmentation and cloud errors (e.g. [`affkp_core::CoreError::TooFewValidPixels`]
/// inside [`DataError::Core`]).
pub fn training_example(
    sample: &Sample,
    config: &ExampleConfig,
    seed: u64,
) -> Result<TrainingExample> {
    let sample = config.augment.apply(sample, mix(seed, 1))?;
    let cloud_cfg = CloudConfig {
        seed: mix(seed, 2),
        ..config.cloud
    };
    let chosen = match (config.foreground_share, cloud_cfg.num_points) {
        (Some(f), _) if !(0.0..=1.0).contains(&f) => {
            return Err(DataError::InvalidConfig(format!(
                "foreground_share must lie in [0, 1], got {f}"
            )));
        }
        (Some(f), Some(n)) => stratified_pixels(&sample, &cloud_cfg, n, f),
        _ => None,
    };
    let cloud = match chosen {
        Some(px) => PointCloud::from_depth_pixels(
            &sample.depth,
            Some(&sample.rgb),
            &sample.camera,
            &cloud_cfg,
            &px,
        )?,
        None => {
            PointCloud::from_depth(&sample.depth, Some(&sample.rgb), &sample.camera, &cloud_cfg)?
        }
    };
    let n = cloud.len();
    let pixels = cloud
        .pixels()
        .ok_or_else(|| DataError::Generation("cloud without pixels".into()))?;
    let mut points = Array2::<f32>::zeros((n, 3));
    let mut normals = Array2::<f32>::zeros((n, 3));
    let mut colors = Array2::<f32>::zeros((n, 3));
    let mut px = Array2::<u32>::zeros((n, 2));
    let mut labels = Array1::<u8>::zeros(n);
    let mut instances = Array1::<u8>::zeros(n);
    let mut region = Array1::<i32>::from_elem(n, -1);
    let mut offsets = Array3::<f32>::zeros((n, 4, 3));
    for (i, p) in cloud.points().iter().enumerate() {
        let [u, v] = pixels[i];
        let (uu, vv) = (u as usize, v as usize);
        for a in 0..3 {
            points[[i, a]] = p[a] as f32;
        }
        if let Some(ns) = cloud.normals() {
            for a in 0..3 {
                normals[[i, a]] = ns[i][a] as f32;
            }
        }
        if let Some(cs) = cloud.colors() {
            for a in 0..3 {
                colors[[i, a]] = cs[i][a] as f32 / 255.0;
            }
        }
        px[[i, 0]] = u;
        px[[i, 1]] = v;
        let l = sample.label.get(uu, vv).unwrap_or(0);
        let k = sample.instance.get(uu, vv).unwrap_or(0);
        labels[i] = l;
        instances[i] = k;
        let Ok(aff) = affkp_core::Affordance::from_id(l) else {
            continue;
        };
        if let Some(r) = sample.region_of(k, aff) {
            region[i] = r as i32;
            for (j, kp) in sample.regions[r].keypoints.0.iter().enumerate() {
                let off = kp - p;
                for a in 0..3 {
                    offsets[[i, j, a]] = off[a] as f32;
                }
            }
        }
    }
    Ok(TrainingExample {
        sample,
        points,
        normals,
        colors,
        pixels: px,
        labels,
        instances,
        region,
        offsets,
    })
}

/// `n` valid pixels (raster indices, raster order), `round(share n)` of
/// them labelled, for [`ExampleConfig::foreground_share`]; `None` when the
/// image has fewer than `n` valid pixels or fewer than the config's
/// minimum (uniform sampling then pads or reports it).
fn stratified_pixels(sample: &Sample, cfg: &CloudConfig, n: usize, share: f64) -> Option<Vec<u32>> {
    let width = sample.depth.size().0;
    let (mut fg, mut bg) = (Vec::new(), Vec::new());
    for (i, &z) in sample.depth.as_slice().iter().enumerate() {
        if !cfg.is_valid_depth(z) {
            continue;
        }
        let l = sample.label.get(i % width, i / width).unwrap_or(0);
        if l == 0 { &mut bg } else { &mut fg }.push(i as u32);
    }
    if fg.len() + bg.len() < n.max(cfg.min_valid) {
        return None;
    }
    let want = ((share * n as f64).round() as usize).min(n);
    let n_fg = want.min(fg.len()).max(n.saturating_sub(bg.len()));
    let mut rng = rand::rngs::StdRng::seed_from_u64(cfg.seed);
    let mut pick = |from: &[u32], k: usize| -> Vec<u32> {
        rand::seq::index::sample(&mut rng, from.len(), k)
            .into_iter()
            .map(|j| from[j])
            .collect()
    };
    let mut px = pick(&fg, n_fg);
    px.extend(pick(&bg, n - n_fg));
    px.sort_unstable();
    Some(px)
}

/// Which samples of a data set folder to use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Split {
    /// The ids in `train.txt`.
    Train,
    /// The ids in `test.txt`.
    Test,
    /// Both, train first.
    All,
}

/// A data set folder in our layout (see the crate docs), opened for random
/// access. Samples are read from disk on each access, so a training loop
/// can fetch them from several threads.
#[derive(Clone, Debug)]
pub struct Dataset {
    root: PathBuf,
    camera: CameraIntrinsics,
    ids: Vec<String>,
}

impl Dataset {
    /// Opens `root`, reading `camera.json` and the split file(s).
    ///
    /// # Errors
    /// [`DataError::Io`] / [`DataError::Json`] / [`DataError::Parse`] naming
    /// the file that is missing or bad.
    pub fn open(root: impl AsRef<Path>, split: Split) -> Result<Self> {
        let root = root.as_ref().to_owned();
        let camera = CameraIntrinsics::from_json_file(root.join("camera.json"))?;
        let read = |name: &str| {
            let p = root.join(name);
            let text = crate::error::read_text(&p)?;
            parse_split(&text, &p)
        };
        let ids = match split {
            Split::Train => read("train.txt")?,
            Split::Test => read("test.txt")?,
            Split::All => [read("train.txt")?, read("test.txt")?].concat(),
        };
        Ok(Dataset { root, camera, ids })
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.ids.len()
    }

    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.ids.is_empty()
    }

    /// The sample ids, in split-file order.
    pub fn ids(&self) -> &[String] {
        &self.ids
    }

    /// The data set's camera.
    pub fn camera(&self) -> &CameraIntrinsics {
        &self.camera
    }

    /// The folder.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// Reads sample `index`.
    ///
    /// # Errors
    /// [`DataError::IndexOutOfRange`]; the errors of [`Sample::read`].
    pub fn sample(&self, index: usize) -> Result<Sample> {
        let id = self.ids.get(index).ok_or(DataError::IndexOutOfRange {
            index,
            len: self.ids.len(),
        })?;
        Sample::read(&self.root, id, &self.camera)
    }

    /// The regions of sample `index` without reading its images.
    ///
    /// # Errors
    /// As [`Dataset::sample`], for the keypoint file only.
    pub fn regions(&self, index: usize) -> Result<Vec<SampleRegion>> {
        let id = self.ids.get(index).ok_or(DataError::IndexOutOfRange {
            index,
            len: self.ids.len(),
        })?;
        let p = crate::sample::SamplePaths::new(&self.root, id).keypoints;
        let text = crate::error::read_text(&p)?;
        crate::sample::parse_keypoints_json(&text, &p)
    }

    /// The sample indices in a seeded random order for `epoch` (every index
    /// once).
    pub fn epoch_order(&self, epoch: u64) -> Vec<usize> {
        use rand::SeedableRng;
        use rand::seq::SliceRandom;
        let mut order: Vec<usize> = (0..self.ids.len()).collect();
        order.shuffle(&mut rand::rngs::StdRng::seed_from_u64(mix(epoch, 0xe90c)));
        order
    }

    /// The training examples of `indices`, built in parallel on rayon's pool;
    /// example `k` uses seed `mix(seed, indices[k])`, so a batch does not
    /// depend on the number of threads.
    ///
    /// # Errors
    /// The first error of [`Dataset::example`] in index order.
    pub fn batch(
        &self,
        indices: &[usize],
        config: &ExampleConfig,
        seed: u64,
    ) -> Result<Vec<TrainingExample>> {
        use rayon::prelude::*;
        indices
            .par_iter()
            .map(|&i| self.example(i, config, mix(seed, i as u64)))
            .collect()
    }

    /// The training example of sample `index`; `seed` drives augmentation
    /// and point sampling (use e.g. `mix(epoch, index)`).
    ///
    /// # Errors
    /// As [`Dataset::sample`] and [`training_example`].
    pub fn example(
        &self,
        index: usize,
        config: &ExampleConfig,
        seed: u64,
    ) -> Result<TrainingExample> {
        training_example(&self.sample(index)?, config, seed)
    }
}
