//! [`AffordanceNetwork`], the one interface every network answers through,
//! and [`GroundTruthNetwork`], a stand-in that answers from ground truth.

use affkp_data::Sample;
use ndarray::{Array2, Array3};
use rand::rngs::StdRng;
use rand::seq::SliceRandom;
use rand::{RngExt, SeedableRng};

use affkp_core::{Affordance, Symmetry};

use crate::error::{ModelError, Result};
use crate::input::{NUM_CLASSES, NetworkInput, Prediction};

/// A network that predicts, for every point of a [`NetworkInput`], class
/// probabilities and offsets to the four keypoints of the point's region.
///
/// Object-safe: pipelines hold a `Box<dyn AffordanceNetwork>` (what
/// [`crate::load_model`] returns), so a user can plug in their own network
/// (an ONNX runtime, a Python service, ...) by implementing this one method:
///
/// ```
/// use affkp_model::{AffordanceNetwork, ModelError, NetworkInput, Prediction};
/// use ndarray::{Array2, Array3};
///
/// /// Calls every point background with no offsets.
/// struct AllBackground;
///
/// impl AffordanceNetwork for AllBackground {
///     fn predict(&self, input: &NetworkInput) -> Result<Prediction, ModelError> {
///         let n = input.len();
///         let mut probabilities = Array2::zeros((n, 7));
///         probabilities.column_mut(0).fill(1.0);
///         Ok(Prediction { probabilities, offsets: Array3::zeros((n, 4, 3)), sides: None })
///     }
/// }
///
/// let net: Box<dyn AffordanceNetwork> = Box::new(AllBackground);
/// # let _ = net;
/// ```
///
/// Contract: `probabilities` is `[N, 7]` with rows summing to 1 in label
/// order (0 background, 1 grasp, 2 cut, 3 scoop, 4 contain, 5 pound,
/// 6 wrap-grasp); `offsets` is `[N, 4, 3]` with `offsets[i][j] = kp_j - x_i`
/// in metres, camera frame.
pub trait AffordanceNetwork: Send + Sync {
    /// Predicts for every point of `input`.
    ///
    /// # Errors
    /// Implementation-specific; affkp's networks return
    /// [`ModelError::ShapeMismatch`] and friends for malformed inputs.
    fn predict(&self, input: &NetworkInput) -> Result<Prediction>;

    /// A short name for reports (e.g. the model folder or `ground-truth`).
    fn name(&self) -> String {
        "network".into()
    }
}

/// A stand-in network that answers from a sample's ground truth: one-hot
/// probabilities of the label under each point's pixel and the exact
/// offsets to the keypoints of the region under it (instance image +
/// label), optionally with seeded Gaussian offset noise and a rate of
/// labels flipped to a random other class.
///
/// Use it to check an evaluation or a pipeline end to end without a trained
/// model: through voting it reproduces the ground-truth keypoints.
#[derive(Clone, Debug)]
pub struct GroundTruthNetwork {
    sample: Sample,
    offset_noise_m: f64,
    flip_rate: f64,
    seed: u64,
}

impl GroundTruthNetwork {
    /// Answers for inputs sampled from `sample`'s images.
    pub fn new(sample: Sample) -> Self {
        GroundTruthNetwork {
            sample,
            offset_noise_m: 0.0,
            flip_rate: 0.0,
            seed: 0,
        }
    }

    /// Adds Gaussian noise of deviation `sigma_m` (metres) to each offset
    /// component of points in regions.
    pub fn with_offset_noise(mut self, sigma_m: f64, seed: u64) -> Self {
        self.offset_noise_m = if sigma_m.is_finite() {
            sigma_m.max(0.0)
        } else {
            0.0
        };
        self.seed = seed;
        self
    }

    /// Flips each point's label to a uniformly drawn other class with
    /// probability `rate` (clamped to [0, 1]).
    pub fn with_label_flips(mut self, rate: f64, seed: u64) -> Self {
        self.flip_rate = if rate.is_finite() {
            rate.clamp(0.0, 1.0)
        } else {
            0.0
        };
        self.seed = seed;
        self
    }

    /// The sample it answers from.
    pub fn sample(&self) -> &Sample {
        &self.sample
    }
}

/// A standard normal deviate (Box-Muller).
fn gaussian(rng: &mut StdRng) -> f64 {
    let u1: f64 = rng.random::<f64>().max(f64::MIN_POSITIVE);
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

impl AffordanceNetwork for GroundTruthNetwork {
    fn predict(&self, input: &NetworkInput) -> Result<Prediction> {
        input.validate()?;
        let s = &self.sample;
        if (s.label.width(), s.label.height()) != input.rgb.size() {
            return Err(ModelError::GroundTruth(format!(
                "the sample is {}x{} but the input's image is {}x{}",
                s.label.width(),
                s.label.height(),
                input.rgb.width(),
                input.rgb.height()
            )));
        }
        let n = input.len();
        let mut rng = StdRng::seed_from_u64(self.seed);
        let mut probabilities = Array2::<f32>::zeros((n, NUM_CLASSES));
        let mut offsets = Array3::<f32>::zeros((n, 4, 3));
        for i in 0..n {
            let (u, v) = (input.pixels[[i, 0]] as usize, input.pixels[[i, 1]] as usize);
            let label = s.label.get(u, v).unwrap_or(0);
            let region = s.region_at(u, v);
            let mut shown = label.min(NUM_CLASSES as u8 - 1);
            if self.flip_rate > 0.0 && rng.random::<f64>() < self.flip_rate {
                let other = rng.random_range(0..NUM_CLASSES as u8 - 1);
                shown = if other >= shown { other + 1 } else { other };
            }
            probabilities[[i, shown as usize]] = 1.0;
            if let Some(r) = region {
                for (j, kp) in s.regions[r].keypoints.0.iter().enumerate() {
                    for a in 0..3 {
                        let mut o = kp[a] - f64::from(input.points[[i, a]]);
                        if self.offset_noise_m > 0.0 {
                            o += self.offset_noise_m * gaussian(&mut rng);
                        }
                        offsets[[i, j, a]] = o as f32;
                    }
                }
            }
        }
        Ok(Prediction {
            probabilities,
            offsets,
            sides: None,
        })
    }

    fn name(&self) -> String {
        "ground-truth".into()
    }
}

/// Which output a [`MixedNetwork`] takes from its second network.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Borrowed {
    /// The class probabilities (segmentation).
    Labels,
    /// The keypoint offsets.
    Offsets,
}

/// A network answering with one output of `base` and the other of `other`.
///
/// With a trained model as `base` and a [`GroundTruthNetwork`] as `other`
/// it is an oracle ablation: `Borrowed::Labels` scores the model's offsets
/// on perfect segmentation (how good the keypoint head is), and
/// `Borrowed::Offsets` its segmentation with perfect offsets (how much
/// the regions found, and their clustering, cost).
pub struct MixedNetwork<'a> {
    base: &'a dyn AffordanceNetwork,
    other: &'a dyn AffordanceNetwork,
    borrowed: Borrowed,
}

impl<'a> MixedNetwork<'a> {
    /// `base`'s answers with the `borrowed` output replaced by `other`'s.
    pub fn new(
        base: &'a dyn AffordanceNetwork,
        other: &'a dyn AffordanceNetwork,
        borrowed: Borrowed,
    ) -> Self {
        MixedNetwork {
            base,
            other,
            borrowed,
        }
    }
}

impl AffordanceNetwork for MixedNetwork<'_> {
    fn predict(&self, input: &NetworkInput) -> Result<Prediction> {
        let mut p = self.base.predict(input)?;
        let o = self.other.predict(input)?;
        o.validate(input.points.nrows())?;
        match self.borrowed {
            Borrowed::Labels => p.probabilities = o.probabilities,
            Borrowed::Offsets => {
                // The sides describe the pairs of the offsets they come with.
                p.offsets = o.offsets;
                p.sides = o.sides;
            }
        }
        Ok(p)
    }

    fn name(&self) -> String {
        let what = match self.borrowed {
            Borrowed::Labels => "labels",
            Borrowed::Offsets => "offsets",
        };
        format!(
            "{} with the {what} of {}",
            self.base.name(),
            self.other.name()
        )
    }
}

/// A network run on a cloud larger than it was trained on, in chunks of
/// the size it was trained on.
///
/// A network trained on N points per image sees, in every set-abstraction
/// ball, the point density of N points over the image. Run directly on 3 N
/// points it sees three times that density, which it never trained on;
/// run on three disjoint uniform subsets of N points it sees its own
/// density three times, and the union of the three answers gives the vote
/// and the dense label map three times the points. The input's points are
/// dealt to `ceil(len / chunk)` chunks of near-equal size (at most
/// `chunk`) by a seeded shuffle, each chunk keeping the input's order (a
/// cloud sampled from a depth image comes in raster order, as in
/// training); an input of at most `chunk` points goes to `base` whole.
///
/// ```
/// use affkp_model::{AffordanceNetwork, ChunkedNetwork, GroundTruthNetwork, NetworkInput};
/// use affkp_core::{CloudConfig, PointCloud};
/// let sample = affkp_data::generate(&affkp_data::SceneConfig::with_size(80, 60)?, 3)?;
/// let cloud = PointCloud::from_depth(&sample.depth, Some(&sample.rgb), &sample.camera,
///     &CloudConfig { num_points: Some(600), min_valid: 50, ..CloudConfig::default() })?;
/// let input = NetworkInput::from_cloud(&cloud, &sample.rgb)?;
/// let truth = GroundTruthNetwork::new(sample);
/// // Three chunks of 200 points; the truth answers each point alike.
/// let chunked = ChunkedNetwork::new(&truth, 200, 0)?;
/// assert_eq!(chunked.predict(&input)?, truth.predict(&input)?);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub struct ChunkedNetwork<'a> {
    base: &'a dyn AffordanceNetwork,
    chunk: usize,
    seed: u64,
}

impl<'a> ChunkedNetwork<'a> {
    /// `base` on chunks of at most `chunk` points, dealt by `seed`.
    ///
    /// # Errors
    /// [`ModelError::InvalidConfig`] for a chunk of 0 points.
    pub fn new(base: &'a dyn AffordanceNetwork, chunk: usize, seed: u64) -> Result<Self> {
        if chunk == 0 {
            return Err(ModelError::InvalidConfig(
                "a chunk must hold at least one point".into(),
            ));
        }
        Ok(ChunkedNetwork { base, chunk, seed })
    }

    /// The point indices of each chunk, each chunk in increasing order.
    pub fn chunks(&self, n: usize) -> Vec<Vec<usize>> {
        if n <= self.chunk {
            return vec![(0..n).collect()];
        }
        let k = n.div_ceil(self.chunk);
        let mut order: Vec<usize> = (0..n).collect();
        order.shuffle(&mut StdRng::seed_from_u64(self.seed));
        (0..k)
            .map(|c| {
                let mut part = order[c * n / k..(c + 1) * n / k].to_vec();
                part.sort_unstable();
                part
            })
            .collect()
    }
}

impl AffordanceNetwork for ChunkedNetwork<'_> {
    fn predict(&self, input: &NetworkInput) -> Result<Prediction> {
        input.validate()?;
        let n = input.len();
        if n <= self.chunk {
            return self.base.predict(input);
        }
        let mut probabilities = Array2::<f32>::zeros((n, NUM_CLASSES));
        let mut offsets = Array3::<f32>::zeros((n, 4, 3));
        let mut sides = Some(Array2::<f32>::zeros((n, 2)));
        for part in self.chunks(n) {
            let sub = NetworkInput {
                rgb: input.rgb.clone(),
                points: input.points.select(ndarray::Axis(0), &part),
                normals: input.normals.select(ndarray::Axis(0), &part),
                colors: input.colors.select(ndarray::Axis(0), &part),
                pixels: input.pixels.select(ndarray::Axis(0), &part),
            };
            let p = self.base.predict(&sub)?;
            p.validate(part.len())?;
            for (k, &i) in part.iter().enumerate() {
                probabilities.row_mut(i).assign(&p.probabilities.row(k));
                offsets
                    .index_axis_mut(ndarray::Axis(0), i)
                    .assign(&p.offsets.index_axis(ndarray::Axis(0), k));
            }
            // Sides only where every chunk has them.
            match (&mut sides, &p.sides) {
                (Some(all), Some(part_sides)) => {
                    for (k, &i) in part.iter().enumerate() {
                        all.row_mut(i).assign(&part_sides.row(k));
                    }
                }
                _ => sides = None,
            }
        }
        Ok(Prediction {
            probabilities,
            offsets,
            sides,
        })
    }

    fn name(&self) -> String {
        format!("{} in chunks of {} points", self.base.name(), self.chunk)
    }
}

/// The in-plane mirrors a [`MirroredNetwork`] averages over, besides the
/// image as it is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mirrors {
    /// The image and its left-right mirror (2 runs).
    LeftRight,
    /// The image and its up-down mirror (2 runs).
    UpDown,
    /// The image, both mirrors and the two together, a half turn (4 runs):
    /// the four views `affkp_data::Augment::training` trains on.
    All,
}

impl Mirrors {
    /// The views besides the image, for reports: "its left-right mirror",
    /// "its up-down mirror" or "its three mirrors".
    pub const fn views(self) -> &'static str {
        match self {
            Mirrors::LeftRight => "its left-right mirror",
            Mirrors::UpDown => "its up-down mirror",
            Mirrors::All => "its three mirrors",
        }
    }

    /// The mirrored runs, as (left-right, up-down) flags.
    pub const fn flips(self) -> &'static [(bool, bool)] {
        match self {
            Mirrors::LeftRight => &[(true, false)],
            Mirrors::UpDown => &[(false, true)],
            Mirrors::All => &[(true, false), (false, true), (true, true)],
        }
    }
}

/// The keypoint pairs of a class that the synthetic data's conventions
/// order by handedness (see `affkp_data`'s augmentations), so that a mirror
/// exchanges them: the contacts across a handle or a scoop's bowl (kp3 /
/// kp4), a rim's two diameters (both pairs), a cylinder's ends across the
/// line of sight (kp1 / kp2), and a two-faced head (a mallet's, kp1 / kp2;
/// a hammer's back and face are named, but which a head has is not known
/// at prediction time). Cut's spine / edge and blade ends are all named.
pub const fn mirrored_pairs(affordance: Affordance) -> Symmetry {
    match affordance {
        Affordance::Grasp | Affordance::Scoop => Symmetry::Swap34,
        Affordance::Contain => Symmetry::Both,
        Affordance::Pound | Affordance::WrapGrasp => Symmetry::Swap12,
        Affordance::Background | Affordance::Cut => Symmetry::None,
    }
}

/// Test-time mirror averaging: `base` on the input and on its in-plane
/// mirrors, with the answers mapped back and averaged point by point.
///
/// A left-right mirror flips the RGB image's columns, moves each pixel to
/// `(W - 1 - u, v)` and each point and normal to `(-x, y, z)` (the camera
/// of `affkp_data`'s flip augmentation, whose principal point moves to
/// `W - 1 - cx`); an up-down mirror does the same to rows and `y`. Each
/// run's points are put in the mirrored image's raster order (row by row,
/// left to right, as a cloud sampled from that image comes: PointNet++'s
/// ball query groups a ball's first points in index order, so a network
/// trained on raster-ordered clouds expects it), and its answers are put
/// back in the input's order with their offsets mirrored back. A keypoint pair that the data orders
/// by handedness comes back exchanged: for each point, the pairs that
/// [`mirrored_pairs`] names for the class the unmirrored run gives it are
/// put in whichever order lies nearer to the unmirrored run's. Then the
/// probabilities and the offsets of all runs are averaged. A network
/// trained with flip augmentation answers every view alike in
/// expectation; the average lowers the variance of its answers (flip
/// test-time augmentation, common with segmentation networks; PVN3D and
/// the FAKP-Net paper report single views). It costs one run of `base`
/// per view.
///
/// ```
/// use affkp_model::{AffordanceNetwork, MirroredNetwork, Mirrors, ModelError, NetworkInput, Prediction};
/// use affkp_core::{CloudConfig, PointCloud};
/// use ndarray::{Array2, Array3};
///
/// /// Every point grasp, its four keypoints at (0, 0, 1) on the optical
/// /// axis: an answer that every mirror maps onto itself.
/// struct OnAxis;
///
/// impl AffordanceNetwork for OnAxis {
///     fn predict(&self, x: &NetworkInput) -> Result<Prediction, ModelError> {
///         let n = x.len();
///         let mut probabilities = Array2::zeros((n, 7));
///         probabilities.column_mut(1).fill(1.0);
///         let offsets = Array3::from_shape_fn((n, 4, 3), |(i, _, a)| {
///             [0.0, 0.0, 1.0][a] - x.points[[i, a]]
///         });
///         Ok(Prediction { probabilities, offsets, sides: None })
///     }
/// }
///
/// let sample = affkp_data::generate(&affkp_data::SceneConfig::with_size(80, 60)?, 3)?;
/// let cloud = PointCloud::from_depth(&sample.depth, Some(&sample.rgb), &sample.camera,
///     &CloudConfig { num_points: Some(300), min_valid: 50, ..CloudConfig::default() })?;
/// let input = NetworkInput::from_cloud(&cloud, &sample.rgb)?;
/// let plain = OnAxis.predict(&input)?;
/// // Four runs (the image, both mirrors, the half turn), averaged.
/// let averaged = MirroredNetwork::new(&OnAxis, Mirrors::All).predict(&input)?;
/// assert_eq!(averaged.probabilities, plain.probabilities);
/// assert!(averaged.offsets.iter().zip(&plain.offsets).all(|(a, b)| (a - b).abs() < 1e-6));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub struct MirroredNetwork<'a> {
    base: &'a dyn AffordanceNetwork,
    mirrors: Mirrors,
}

impl<'a> MirroredNetwork<'a> {
    /// `base` averaged over the views of `mirrors`.
    pub fn new(base: &'a dyn AffordanceNetwork, mirrors: Mirrors) -> Self {
        MirroredNetwork { base, mirrors }
    }
}

/// `input` mirrored left-right and / or up-down, its points in the same
/// order.
///
/// # Errors
/// Those of [`NetworkInput::validate`] (a pixel outside the image, say).
pub fn mirror_input(input: &NetworkInput, left_right: bool, up_down: bool) -> Result<NetworkInput> {
    input.validate()?;
    let (w, h) = input.rgb.size();
    let mut rgb = input.rgb.as_array().view();
    if left_right {
        rgb.invert_axis(ndarray::Axis(1));
    }
    if up_down {
        rgb.invert_axis(ndarray::Axis(0));
    }
    let rgb = affkp_core::RgbImage::from_array(rgb.as_standard_layout().into_owned())
        .map_err(|e| ModelError::InvalidConfig(format!("mirroring the RGB image: {e}")))?;
    let mut points = input.points.clone();
    let mut normals = input.normals.clone();
    let mut pixels = input.pixels.clone();
    for (flip, axis, size) in [(left_right, 0, w), (up_down, 1, h)] {
        if flip {
            points.column_mut(axis).mapv_inplace(|x| -x);
            normals.column_mut(axis).mapv_inplace(|x| -x);
            pixels
                .column_mut(axis)
                .mapv_inplace(|p| (size as u32).saturating_sub(1).saturating_sub(p));
        }
    }
    Ok(NetworkInput {
        rgb,
        points,
        normals,
        colors: input.colors.clone(),
        pixels,
    })
}

/// The squared distance between two offset rows.
fn dist2(a: ndarray::ArrayView1<'_, f32>, b: ndarray::ArrayView1<'_, f32>) -> f32 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

impl AffordanceNetwork for MirroredNetwork<'_> {
    fn predict(&self, input: &NetworkInput) -> Result<Prediction> {
        input.validate()?;
        let n = input.len();
        let reference = self.base.predict(input)?;
        reference.validate(n)?;
        let classes: Vec<Affordance> = reference
            .probabilities
            .axis_iter(ndarray::Axis(0))
            .map(|row| {
                let best = row
                    .iter()
                    .enumerate()
                    .fold(
                        (0, f32::NEG_INFINITY),
                        |b, (k, &p)| if p > b.1 { (k, p) } else { b },
                    )
                    .0;
                Affordance::ALL[best]
            })
            .collect();
        let mut probabilities = reference.probabilities.clone();
        let mut offsets = reference.offsets.clone();
        let mut sides = reference.sides.clone();
        for &(left_right, up_down) in self.mirrors.flips() {
            let view = mirror_input(input, left_right, up_down)?;
            // The mirrored view's points in its own raster order, as a
            // cloud sampled from the mirrored image would come, then the
            // answers back in the input's order.
            let mut order: Vec<usize> = (0..n).collect();
            order.sort_by_key(|&i| (view.pixels[[i, 1]], view.pixels[[i, 0]], i));
            let view = NetworkInput {
                rgb: view.rgb,
                points: view.points.select(ndarray::Axis(0), &order),
                normals: view.normals.select(ndarray::Axis(0), &order),
                colors: view.colors.select(ndarray::Axis(0), &order),
                pixels: view.pixels.select(ndarray::Axis(0), &order),
            };
            let q = self.base.predict(&view)?;
            q.validate(n)?;
            let mut p = Prediction {
                probabilities: Array2::zeros((n, NUM_CLASSES)),
                offsets: Array3::zeros((n, 4, 3)),
                sides: None,
            };
            for (k, &i) in order.iter().enumerate() {
                p.probabilities.row_mut(i).assign(&q.probabilities.row(k));
                p.offsets
                    .index_axis_mut(ndarray::Axis(0), i)
                    .assign(&q.offsets.index_axis(ndarray::Axis(0), k));
            }
            // A point's nearer end of a named pair is the same in every
            // view: the sides average as they are (where every view has
            // them).
            match (&mut sides, &q.sides) {
                (Some(sum), Some(view_sides)) => {
                    for (k, &i) in order.iter().enumerate() {
                        let mut row = sum.row_mut(i);
                        row += &view_sides.row(k);
                    }
                }
                _ => sides = None,
            }
            for (flip, axis) in [(left_right, 0), (up_down, 1)] {
                if flip {
                    p.offsets
                        .index_axis_mut(ndarray::Axis(2), axis)
                        .mapv_inplace(|x| -x);
                }
            }
            for ((want, mut got), &class) in reference
                .offsets
                .outer_iter()
                .zip(p.offsets.outer_iter_mut())
                .zip(&classes)
            {
                let pairs = mirrored_pairs(class);
                for (a, b, allowed) in [
                    (0, 1, matches!(pairs, Symmetry::Swap12 | Symmetry::Both)),
                    (2, 3, matches!(pairs, Symmetry::Swap34 | Symmetry::Both)),
                ] {
                    if !allowed {
                        continue;
                    }
                    let kept = dist2(want.row(a), got.row(a)) + dist2(want.row(b), got.row(b));
                    let swapped = dist2(want.row(a), got.row(b)) + dist2(want.row(b), got.row(a));
                    if swapped < kept {
                        for c in 0..3 {
                            got.swap([a, c], [b, c]);
                        }
                    }
                }
            }
            probabilities += &p.probabilities;
            offsets += &p.offsets;
        }
        let runs = (self.mirrors.flips().len() + 1) as f32;
        probabilities /= runs;
        offsets /= runs;
        if let Some(s) = sides.as_mut() {
            *s /= runs;
        }
        Ok(Prediction {
            probabilities,
            offsets,
            sides,
        })
    }

    fn name(&self) -> String {
        format!(
            "{} averaged with {}",
            self.base.name(),
            self.mirrors.views()
        )
    }
}
