//! The perception pipeline in one call: an RGB-D frame through a network,
//! voting and frames ([`detect`]), and its pictures: the overlay of labels,
//! numbered keypoints and frame axes ([`draw_overlay`]) and a point cloud
//! coloured by label ([`labelled_cloud`]).

use std::time::Instant;

use affkp_core::{
    Affordance, CameraIntrinsics, Canvas, CloudConfig, DepthImage, LabelImage, PointCloud, Region,
    RgbImage,
};
use affkp_frames::{
    AffordanceFrame, FrameTolerance, Preference, fit_round_body, frame_on_cylinder,
    natural_symmetry, preferred_frame, width_across_axis,
};
use affkp_model::{
    AffordanceNetwork, ChunkedNetwork, MirroredNetwork, Mirrors, NetworkInput, Prediction,
};
use affkp_vote::VoteConfig;
use nalgebra::{Isometry3, Point3, Vector3};

/// What can go wrong in [`detect`].
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PipelineError {
    /// Images, camera or cloud (e.g. too few valid depth pixels).
    #[error(transparent)]
    Core(#[from] affkp_core::CoreError),
    /// The network.
    #[error(transparent)]
    Model(#[from] affkp_model::ModelError),
    /// Voting.
    #[error(transparent)]
    Vote(#[from] affkp_vote::VoteError),
}

/// Parameters of [`detect`].
#[derive(Clone, Debug, PartialEq)]
pub struct DetectConfig {
    /// Points sampled from the depth image (the network's `num_points`).
    pub num_points: usize,
    /// Seed of the point sampling.
    pub seed: u64,
    /// Voting parameters.
    pub vote: VoteConfig,
    /// A grasp frame's `width_m` measured from its region's points
    /// ([`affkp_frames::width_across_axis`]) where they are elongated
    /// enough, instead of `|kp3 - kp4|` (default true).
    pub width_from_points: bool,
    /// A wrap-grasp frame rebuilt on the cylinder fitted to its region's
    /// points ([`affkp_frames::fit_round_body`], [`affkp_frames::frame_on_cylinder`])
    /// where they lie on one (a sausage, a cup; not a tomato), instead of
    /// from its four voted keypoints (default true).
    pub round_bodies_from_points: bool,
    /// Run the network on chunks of at most this many points
    /// ([`affkp_model::ChunkedNetwork`]): a model's own `num_points`, when
    /// `num_points` is larger, so that it sees the point density it was
    /// trained on (default `None`: the whole cloud at once).
    pub chunk_points: Option<usize>,
    /// Test-time mirror averaging ([`affkp_model::MirroredNetwork`]): the
    /// network also runs on the image's mirrors (2 or 4 runs in all) and
    /// the answers are averaged (default `None`: one run). With all four
    /// views the twelfth fine-tune's test PCK@0.3 rose from 31.05 to 36.20
    /// (4,096 points, seed-2 test scenes) for four times the network time.
    pub mirrors: Option<Mirrors>,
}

impl Default for DetectConfig {
    /// 4,096 points (the shipped `small` model), seed 0, default voting.
    fn default() -> Self {
        DetectConfig {
            num_points: 4096,
            seed: 0,
            vote: VoteConfig::default(),
            width_from_points: true,
            round_bodies_from_points: true,
            chunk_points: None,
            mirrors: None,
        }
    }
}

/// The file of a model folder that holds the voting parameters tuned for
/// that model: an [`affkp_vote::VoteConfig`] in JSON, missing fields taking
/// their defaults.
pub const VOTE_FILE: &str = "vote.json";

/// The voting parameters of a model folder: its [`VOTE_FILE`] when it has
/// one, else [`VoteConfig::default`] (PVN3D's voting).
///
/// A model's offsets and class probabilities have their own error profile,
/// so the parameters that vote them best (how many points a region needs,
/// the keypoint bandwidth, which share of a region votes) are measured per
/// model on scenes it was not trained on, and shipped beside its weights.
///
/// ```
/// let dir = tempfile::tempdir().unwrap();
/// assert_eq!(affkp::pipeline::model_vote_config(dir.path()).unwrap(), affkp::vote::VoteConfig::default());
/// std::fs::write(dir.path().join("vote.json"), r#"{"min_points": 10}"#).unwrap();
/// assert_eq!(affkp::pipeline::model_vote_config(dir.path()).unwrap().min_points, 10);
/// ```
///
/// # Errors
/// [`PipelineError::Core`] when the file cannot be read or is not a
/// `VoteConfig`; [`PipelineError::Vote`] when its values are invalid
/// ([`VoteConfig::validate`]).
pub fn model_vote_config(dir: &std::path::Path) -> Result<VoteConfig, PipelineError> {
    let path = dir.join(VOTE_FILE);
    if !path.is_file() {
        return Ok(VoteConfig::default());
    }
    let config: VoteConfig = affkp_core::read_json(&path)?;
    config.validate()?;
    Ok(config)
}

/// Milliseconds per stage of [`detect`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Timings {
    /// Depth to cloud with normals.
    pub cloud_ms: f64,
    /// The network.
    pub network_ms: f64,
    /// Clustering and mean-shift voting.
    pub voting_ms: f64,
    /// Keypoints to frames.
    pub frames_ms: f64,
}

/// Everything [`detect`] found in one frame, in the camera frame.
#[derive(Clone, Debug)]
pub struct Detection {
    /// The sampled cloud (with normals, colours and pixels).
    pub cloud: PointCloud,
    /// What the network saw.
    pub input: NetworkInput,
    /// What it predicted per point.
    pub prediction: Prediction,
    /// Regions with four keypoints each.
    pub regions: Vec<Region>,
    /// One frame per region whose keypoints give one (camera frame).
    pub frames: Vec<AffordanceFrame>,
    /// Regions without a frame and why (degenerate keypoints).
    pub frame_errors: Vec<(Affordance, String)>,
    /// Time per stage.
    pub timings: Timings,
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// Runs the pipeline on one registered RGB-D frame: samples the cloud
/// (PVN3D's sampling, with normals), runs `net`, votes regions on that same
/// cloud from the predicted probabilities and offsets, and turns each
/// region into a frame (symmetric keypoint pairs ordered so the approach
/// faces the camera). A grasp frame's width is measured from its region's
/// points ([`affkp_frames::width_across_axis`]) where they are elongated
/// enough, unless [`DetectConfig::width_from_points`] is off: on thin
/// handles `|kp3 - kp4|` of voted keypoints ran 2-4 times too wide (a
/// spoon's 1 cm handle seen 3-5 cm wide by the shipped model). Likewise a
/// wrap-grasp frame is rebuilt on the cylinder fitted to its region's
/// points ([`affkp_frames::fit_round_body`]: a sausage's axis from its
/// points, a cup's about its voted or principal axes) where they lie on
/// one, unless [`DetectConfig::round_bodies_from_points`] is off: with the
/// shipped model's votes the sausage's frame (8.5 mm off, median) was the
/// cause of most failed cuts in affkp's simulated trials, the fitted one
/// 2.0 mm.
///
/// # Errors
/// [`PipelineError`] from the cloud (sizes, too few valid pixels), the
/// network or voting.
pub fn detect(
    net: &dyn AffordanceNetwork,
    rgb: &RgbImage,
    depth: &DepthImage,
    camera: &CameraIntrinsics,
    config: &DetectConfig,
) -> Result<Detection, PipelineError> {
    let mut timings = Timings::default();
    let t = Instant::now();
    let cloud_cfg = CloudConfig {
        num_points: Some(config.num_points),
        seed: config.seed,
        ..CloudConfig::default()
    };
    let cloud = PointCloud::from_depth(depth, Some(rgb), camera, &cloud_cfg)?;
    timings.cloud_ms = ms(t);
    let t = Instant::now();
    let input = NetworkInput::from_cloud(&cloud, rgb)?;
    let chunked;
    let net = match config.chunk_points {
        Some(chunk) => {
            chunked = ChunkedNetwork::new(net, chunk, config.seed)?;
            &chunked as &dyn AffordanceNetwork
        }
        None => net,
    };
    let prediction = match config.mirrors {
        Some(m) => MirroredNetwork::new(net, m).predict(&input)?,
        None => net.predict(&input)?,
    };
    timings.network_ms = ms(t);
    let t = Instant::now();
    // A network with a side head: each region's sided pairs in the order
    // its points' side head says.
    let regions = affkp_model::vote_prediction(input.points.view(), &prediction, &config.vote)?;
    timings.voting_ms = ms(t);
    let t = Instant::now();
    let mut frames = Vec::new();
    let mut frame_errors = Vec::new();
    for r in &regions {
        match preferred_frame(
            r.affordance,
            &r.keypoints,
            natural_symmetry(r.affordance),
            &Preference::default(),
            &FrameTolerance::default(),
        ) {
            Ok(mut f) => {
                // The cloud the network's input (and so the vote) came from.
                let members = || -> Vec<Point3<f64>> {
                    r.members
                        .iter()
                        .filter_map(|&i| cloud.points().get(i).copied())
                        .collect()
                };
                if config.width_from_points
                    && r.affordance == Affordance::Grasp
                    && let Some(w) = width_across_axis(&members())
                {
                    f.width_m = Some(w);
                }
                if config.round_bodies_from_points
                    && r.affordance == Affordance::WrapGrasp
                    && let Some(body) = fit_round_body(&members(), &f.x_axis())
                    && let Some(on) = frame_on_cylinder(&f, &body, &Point3::origin())
                {
                    // (The camera is the cloud's origin.)
                    f = on;
                }
                frames.push(f)
            }
            Err(e) => frame_errors.push((r.affordance, e.to_string())),
        }
    }
    timings.frames_ms = ms(t);
    Ok(Detection {
        cloud,
        input,
        prediction,
        regions,
        frames,
        frame_errors,
        timings,
    })
}

impl Detection {
    /// The per-pixel label image: each pixel the most probable class of the
    /// nearest sampled point ([`Prediction::dense_probabilities`]).
    ///
    /// # Errors
    /// As [`Prediction::dense_probabilities`].
    pub fn label_image(&self) -> Result<LabelImage, PipelineError> {
        let (w, h) = self.input.rgb.size();
        let dense = self
            .prediction
            .dense_probabilities(self.input.pixels.view(), w, h)?;
        let mut labels = vec![0u8; w * h];
        for (k, l) in labels.iter_mut().enumerate() {
            let (v, u) = (k / w, k % w);
            let mut best = 0;
            for c in 1..7 {
                if dense[[c, v, u]] > dense[[best, v, u]] {
                    best = c;
                }
            }
            *l = best as u8;
        }
        Ok(LabelImage::from_vec(w, h, labels)?)
    }
}

/// The cloud with each point coloured by its predicted label (the paper's
/// colours) and each region's keypoints marked by a small cross of black
/// points (kp1) to light grey (kp4), 5 mm across.
pub fn labelled_cloud(d: &Detection) -> Result<PointCloud, PipelineError> {
    let labels = d.prediction.labels();
    let mut points: Vec<Point3<f64>> = d.cloud.points().to_vec();
    let mut normals: Vec<Vector3<f64>> = d
        .cloud
        .normals()
        .map_or_else(|| vec![Vector3::zeros(); points.len()], <[_]>::to_vec);
    let mut colors: Vec<[u8; 3]> = labels
        .iter()
        .map(|&l| Affordance::from_id(l).map_or([0, 0, 0], |a| a.color()))
        .collect();
    for r in &d.regions {
        for (j, kp) in r.keypoints.0.iter().enumerate() {
            let g = (j * 60) as u8;
            for off in [
                Vector3::zeros(),
                Vector3::x(),
                -Vector3::x(),
                Vector3::y(),
                -Vector3::y(),
                Vector3::z(),
                -Vector3::z(),
            ] {
                points.push(kp + off * 0.0025);
                normals.push(Vector3::zeros());
                colors.push([g, g, g]);
            }
        }
    }
    Ok(PointCloud::new(points)
        .with_normals(normals)?
        .with_colors(colors)?)
}

/// The paper's Fig. 4 for a detection: predicted labels in the paper's
/// colours (background white, grasp red, cut green, scoop blue, contain
/// yellow, pound cyan, wrap-grasp purple) blended over the RGB image,
/// each region's keypoints as numbered dots, each frame's axes drawn 5 cm
/// long as the paper does (x black, y green, z blue), and a legend of the
/// affordances present.
///
/// `frames` must be in the camera frame (as [`Detection::frames`]).
pub fn draw_overlay(
    rgb: &RgbImage,
    labels: &LabelImage,
    regions: &[Region],
    frames: &[AffordanceFrame],
    camera: &CameraIntrinsics,
) -> RgbImage {
    let (w, h) = rgb.size();
    let mut px: Vec<u8> = rgb.as_array().iter().copied().collect();
    let mut present = [false; 7];
    for v in 0..h {
        for u in 0..w {
            let l = labels.get(u, v).unwrap_or(0);
            if l == 0 {
                continue;
            }
            present[l as usize] = true;
            if let Ok(a) = Affordance::from_id(l) {
                let c = a.color();
                let k = 3 * (v * w + u);
                for (x, &ci) in px[k..k + 3].iter_mut().zip(&c) {
                    *x = ((u16::from(*x) + 2 * u16::from(ci)) / 3) as u8;
                }
            }
        }
    }
    let mut cv = Canvas::from_image(
        RgbImage::from_vec(w, h, px).expect("the buffer keeps the image's size"),
    );
    let project = |p: &Point3<f64>| camera.project(p).map(|q| (q.x, q.y));
    for f in frames {
        let o = f.origin();
        if let Some(po) = project(&o) {
            for (axis, color) in [
                (f.x_axis(), [0, 0, 0]),
                (f.y_axis(), [0, 160, 0]),
                (f.z_axis(), [0, 0, 230]),
            ] {
                if let Some(pe) = project(&(o + axis.into_inner() * 0.05)) {
                    cv.line(po, pe, 1.0, color);
                }
            }
        }
    }
    for r in regions {
        let c = r.affordance.color();
        for (j, kp) in r.keypoints.0.iter().enumerate() {
            if let Some((u, v)) = project(kp) {
                cv.disc(u, v, 4.0, [0, 0, 0]);
                cv.disc(u, v, 3.0, c);
                cv.text(
                    u.round() as i64 + 6,
                    v.round() as i64 - 5,
                    2,
                    &(j + 1).to_string(),
                    [0, 0, 0],
                );
            }
        }
    }
    // Legend.
    let names: Vec<Affordance> = Affordance::FOREGROUND
        .iter()
        .copied()
        .filter(|a| present[a.id() as usize] || regions.iter().any(|r| r.affordance == *a))
        .collect();
    let rows = names.len() as i64 + 1;
    cv.rect(4, 4, 130, 8 + 14 * rows, [255, 255, 255]);
    for (k, a) in names.iter().enumerate() {
        let y = 8 + 14 * k as i64;
        cv.rect(8, y, 18, y + 10, a.color());
        cv.text(24, y, 2, a.name(), [0, 0, 0]);
    }
    let y = 8 + 14 * names.len() as i64;
    for (k, (name, c)) in [("x", [0, 0, 0]), ("y", [0, 160, 0]), ("z", [0, 0, 230])]
        .iter()
        .enumerate()
    {
        let x = 8 + 40 * k as i64;
        cv.rect(x, y + 4, x + 14, y + 6, *c);
        cv.text(x + 18, y, 2, name, *c);
    }
    cv.into_image()
}

/// `base_from_camera` applied to every frame (camera frame to robot base).
pub fn frames_in_base(
    frames: &[AffordanceFrame],
    base_from_camera: &Isometry3<f64>,
) -> Vec<AffordanceFrame> {
    frames
        .iter()
        .map(|f| f.transformed(base_from_camera))
        .collect()
}
