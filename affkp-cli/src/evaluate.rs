//! Network + voting + metrics on a set of samples: the validation pass of
//! `affkp train` and the body of `affkp eval`.

use affkp_core::{CloudConfig, PointCloud};
use affkp_data::Sample;
use affkp_metrics::{
    GtImage, KeypointEvaluation, PckRule, PredImage, Report, WfbAccumulator, evaluate_keypoints,
};
use affkp_model::{AffordanceNetwork, NetworkInput};
use affkp_vote::{PointClasses, VoteConfig, vote};
use anyhow::{Context, Result};

/// What one evaluation accumulates.
pub struct Evaluation {
    /// Per-class weighted F-measure of the dense probability maps.
    pub wfb: WfbAccumulator,
    /// Ground truth per image.
    pub gt: Vec<GtImage>,
    /// Predicted regions per image.
    pub pred: Vec<PredImage>,
    /// Samples skipped (with the reason), e.g. too few valid depth pixels.
    pub skipped: Vec<(String, String)>,
}

impl Evaluation {
    /// An empty evaluation.
    pub fn new() -> Self {
        Evaluation {
            wfb: WfbAccumulator::new(),
            gt: Vec::new(),
            pred: Vec::new(),
            skipped: Vec::new(),
        }
    }

    /// Runs the network and voting on one sample and adds it.
    pub fn add(
        &mut self,
        name: &str,
        sample: &Sample,
        net: &dyn AffordanceNetwork,
        num_points: usize,
        vote_config: &VoteConfig,
    ) -> Result<()> {
        let cloud_cfg = CloudConfig {
            num_points: Some(num_points),
            seed: 0,
            ..CloudConfig::default()
        };
        let cloud = match PointCloud::from_depth(
            &sample.depth,
            Some(&sample.rgb),
            &sample.camera,
            &cloud_cfg,
        ) {
            Ok(c) => c,
            Err(e) => {
                self.skipped.push((name.to_owned(), e.to_string()));
                return Ok(());
            }
        };
        let input = NetworkInput::from_cloud(&cloud, &sample.rgb)?;
        let p = net
            .predict(&input)
            .with_context(|| format!("{name}: network"))?;
        let regions = vote(
            input.points.view(),
            PointClasses::Probabilities(p.probabilities.view()),
            p.offsets.view(),
            vote_config,
        )
        .with_context(|| format!("{name}: voting"))?;
        let (w, h) = sample.rgb.size();
        let dense = p.dense_probabilities(input.pixels.view(), w, h)?;
        self.wfb
            .add_probabilities(
                dense.view().permuted_axes([1, 2, 0]),
                sample.label.as_array().view(),
            )
            .with_context(|| format!("{name}: weighted F-measure"))?;
        self.gt.push(GtImage {
            name: name.to_owned(),
            regions: sample.regions.iter().map(|r| r.truth.clone()).collect(),
        });
        self.pred.push(PredImage {
            name: name.to_owned(),
            regions,
        });
        Ok(())
    }

    /// The keypoint evaluation and the paper's tables (PCK@`threshold`,
    /// mean rule).
    pub fn report(&self, threshold: f64) -> Result<(Report, KeypointEvaluation)> {
        let kp = evaluate_keypoints(&self.gt, &self.pred)?;
        let report =
            Report::new()
                .with_wfb(&self.wfb)
                .with_keypoints(&kp, threshold, PckRule::Mean);
        Ok((report, kp))
    }
}
