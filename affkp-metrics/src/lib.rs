//! Evaluation metrics of FAKP-Net ("3D Affordance Keypoint Detection for
//! Robotic Manipulation", Sec. IV-B), computed exactly as the reference
//! implementations that published numbers come from:
//!
//! - [`wfb`]: the weighted F-measure F^w_beta (Margolin, Zelnik-Manor & Tal,
//!   CVPR 2014), step by step as the authors' `WFb.m` (beta = 1, Gaussian
//!   7x7 with sigma 5 and zero padding, alpha = ln(0.5)/5), with the nearest
//!   GT pixel chosen by scipy's exact feature transform ([`feature_transform`],
//!   integer arithmetic, same ties), so scores match PySODMetrics/scipy to
//!   1e-9. An empty GT is "not scored" (`None`), never 0.
//! - [`WfbAccumulator`]: per-class wFb over a set of images (AffKp's
//!   `myEvaluationWFB_bg.m`), from probability maps or hard label maps.
//! - [`evaluate_keypoints`]: d_aff, NMSE_aff and PCK_aff@t (any threshold,
//!   three [`PckRule`]s, PCK curves), symmetric swaps per GT region
//!   ([`affkp_core::Symmetry`]), optimal one-to-one matching per class.
//! - [`OffsetCalibration`]: a diagnostic beyond the paper, a network's
//!   per-point keypoint offsets binned by their true length (does it
//!   shrink long parts?), and [`PairDirection`]: the share of points whose
//!   predicted kp1 -> kp2 points the true way (does it know a blade's edge
//!   side?).
//! - [`Report`]: the paper's Tables I and II as Markdown and as JSON; with
//!   the default `plot` feature, PCK-curve PNGs ([`write_pck_curves_png`]).
//!
//! ```
//! use affkp_core::{Affordance, Keypoints, Region, Symmetry};
//! use affkp_metrics::{GtImage, GtRegion, PckRule, PredImage, Report, WfbAccumulator, evaluate_keypoints};
//! use ndarray::{Array2, s};
//!
//! // Segmentation: a label image with a grasp and a cut part; the
//! // prediction finds the grasp part and half of the cut part.
//! let mut gt = Array2::<u8>::zeros((40, 40));
//! gt.slice_mut(s![5..15, 5..30]).fill(1);
//! gt.slice_mut(s![20..35, 10..30]).fill(2);
//! let mut pred = gt.clone();
//! pred.slice_mut(s![20..35, 20..30]).fill(0);
//! let mut wfb = WfbAccumulator::new();
//! wfb.add_labels(pred.view(), gt.view()).unwrap();
//! assert_eq!(wfb.class_score(Affordance::Grasp), Some(1.0));
//! let cut = wfb.class_score(Affordance::Cut).unwrap();
//! assert!(cut > 0.3 && cut < 0.8);
//!
//! // Keypoints: one grasp region, predicted 1 cm off in every keypoint.
//! let kp = Keypoints::from_arrays([[0.0, 0.0, 0.6], [0.1, 0.0, 0.6], [0.05, 0.02, 0.6], [0.05, -0.02, 0.6]]);
//! let off = Keypoints(kp.0.map(|p| p + nalgebra::Vector3::new(0.0, 0.0, 0.01)));
//! let gt_images = vec![GtImage {
//!     name: "knife_01_00000001".into(),
//!     regions: vec![GtRegion { affordance: Affordance::Grasp, keypoints: kp, symmetry: Symmetry::Swap34 }],
//! }];
//! let pred_images = vec![PredImage {
//!     name: "knife_01_00000001".into(),
//!     regions: vec![Region::new(Affordance::Grasp, off, vec![], 0.9)],
//! }];
//! let kp_eval = evaluate_keypoints(&gt_images, &pred_images).unwrap();
//! let grasp = kp_eval.class(Affordance::Grasp).unwrap();
//! let d_aff = grasp.d_aff.unwrap(); // mean distance of the keypoints to their centre
//! assert!((grasp.nmse().unwrap() - 0.01 / d_aff).abs() < 1e-12);
//!
//! let report = Report::new().with_wfb(&wfb).with_keypoints(&kp_eval, 0.3, PckRule::Mean);
//! assert_eq!(report.to_json()["wfb"]["grasp"], 1.0);
//! assert!(report.to_json()["pck"]["scoop"].is_null());
//! println!("{}", report.to_markdown());
//! ```
//!
//! # Files of `affkp kp-metrics`
//!
//! Ground truth (`--gt`): an object with `images`, each a `name` and its
//! `regions` ([`GtRegion`]: `affordance`, `keypoints` in metres, optional
//! `symmetry` flag 0..=3 as AffKp's `func_sym_flag`):
//!
//! ```json
//! {"images": [
//!   {"name": "knife_01_00000001",
//!    "regions": [{"affordance": "grasp", "symmetry": 2,
//!                 "keypoints": [[0.0,0.0,0.6],[0.1,0.0,0.6],[0.05,0.02,0.6],[0.05,-0.02,0.6]]}]}
//! ]}
//! ```
//!
//! Predictions (`--pred`): the same with `regions` as affkp-vote writes them
//! (the region JSON form of `affkp_core::Region`: `affordance`, `keypoints`,
//! `score`, `points`, optional `members`); unknown fields are ignored:
//!
//! ```json
//! {"images": [
//!   {"name": "knife_01_00000001",
//!    "regions": [{"affordance": "grasp", "score": 0.9, "points": 812,
//!                 "keypoints": [[0.0,0.0,0.61],[0.1,0.0,0.61],[0.05,0.02,0.61],[0.05,-0.02,0.61]]}]}
//! ]}
//! ```
//!
//! Images are tied by `name`; a GT image missing from the predictions has
//! all its regions missed; a prediction for an unknown image is an error.
//! The printed report is [`Report`]'s JSON (see its module docs for the shape).
mod classwise;
mod edt;
mod error;
mod gaussian;
mod keypoint_metrics;
mod matching;
mod offsets;
#[cfg(feature = "plot")]
mod plot;
mod report;
mod sources;
mod wfb;

pub use classwise::{ImageScores, WfbAccumulator};
pub use edt::{FeatureTransform, feature_transform};
pub use error::{MetricsError, Result};
pub use gaussian::{GAUSSIAN_SIGMA, GAUSSIAN_SIZE, gaussian_filter, gaussian_kernel_1d};
pub use keypoint_metrics::{
    ClassKeypoints, GtImage, GtRegion, GtSet, KeypointEvaluation, MAX_REGIONS_PER_CLASS, PckRule,
    PredImage, PredSet, best_ordering_errors, curve_thresholds, evaluate_keypoints,
};
pub use matching::optimal_assignment;
pub use offsets::{
    MAX_OFFSET_BINS, OffsetBin, OffsetCalibration, PairDirection, PairDirectionClass,
};
#[cfg(feature = "plot")]
pub use plot::{Series, render_line_chart, render_pck_curves, write_pck_curves_png};
pub use report::{ClassCounts, ClassTable, RegionCounts, Report};
pub use sources::MapValue;
pub use wfb::{WFB_ALPHA, WfbEvaluator, wfb};
