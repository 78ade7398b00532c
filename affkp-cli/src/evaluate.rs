//! Network + voting + metrics on a set of samples: the validation pass of
//! `affkp train` and the body of `affkp eval`.

use affkp_core::{CloudConfig, PointCloud, Symmetry};
use affkp_data::Sample;
use affkp_metrics::{
    GtImage, KeypointEvaluation, OffsetCalibration, PairDirection, PckRule, PredImage, Report,
    WfbAccumulator, evaluate_keypoints,
};
use affkp_model::{AffordanceNetwork, NetworkInput, Prediction, SideTally};
use affkp_vote::VoteConfig;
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
    /// The network's offsets against the true ones, by true length, on the
    /// points that truly lie in a region ([`offset_pairs`]).
    pub offsets: OffsetCalibration,
    /// Per class, whether the network's kp1 -> kp2 points the true way,
    /// on the same points ([`offset_pairs`]).
    pub pairs: PairDirection,
    /// Per class, how often a side head is right, on the same points
    /// (networks whose predictions carry `sides`; empty otherwise).
    pub sides: SideTally,
}

impl Evaluation {
    /// An empty evaluation.
    pub fn new() -> Self {
        Evaluation {
            wfb: WfbAccumulator::new(),
            gt: Vec::new(),
            pred: Vec::new(),
            skipped: Vec::new(),
            offsets: OffsetCalibration::default(),
            pairs: PairDirection::new(),
            sides: SideTally::default(),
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
        Self::add_each(
            std::slice::from_mut(self),
            name,
            sample,
            net,
            num_points,
            std::slice::from_ref(vote_config),
        )
    }

    /// Runs the network once on one sample and adds it to each evaluation,
    /// voted with the voting parameters of the same index: several voting
    /// configurations scored for the price of one network run. What does
    /// not depend on the voting (the masks' wFb, the offset and side
    /// tallies) goes into the first evaluation only; report the others
    /// with [`Evaluation::report_with`] and the first.
    pub fn add_each(
        evals: &mut [Evaluation],
        name: &str,
        sample: &Sample,
        net: &dyn AffordanceNetwork,
        num_points: usize,
        vote_configs: &[VoteConfig],
    ) -> Result<()> {
        anyhow::ensure!(
            evals.len() == vote_configs.len(),
            "{} evaluations but {} voting configurations",
            evals.len(),
            vote_configs.len()
        );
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
                for eval in evals.iter_mut() {
                    eval.skipped.push((name.to_owned(), e.to_string()));
                }
                return Ok(());
            }
        };
        let input = NetworkInput::from_cloud(&cloud, &sample.rgb)?;
        let p = net
            .predict(&input)
            .with_context(|| format!("{name}: network"))?;
        // What does not depend on the voting, once, into the first.
        let Some(first) = evals.first_mut() else {
            return Ok(());
        };
        offset_pairs(sample, &input, &p, &mut first.offsets, &mut first.pairs)
            .with_context(|| format!("{name}: offsets"))?;
        if let Some(sides) = &p.sides {
            tally_sides(sample, &input, sides, &mut first.sides);
        }
        let (w, h) = sample.rgb.size();
        let dense = p.dense_probabilities(input.pixels.view(), w, h)?;
        first
            .wfb
            .add_probabilities(
                dense.view().permuted_axes([1, 2, 0]),
                sample.label.as_array().view(),
            )
            .with_context(|| format!("{name}: weighted F-measure"))?;
        let truth: Vec<_> = sample.regions.iter().map(|r| r.truth.clone()).collect();
        for (eval, vote_config) in evals.iter_mut().zip(vote_configs) {
            // Voting, then the side head's order for the sided pairs.
            let regions = affkp_model::vote_prediction(input.points.view(), &p, vote_config)
                .with_context(|| format!("{name}: voting"))?;
            eval.gt.push(GtImage {
                name: name.to_owned(),
                regions: truth.clone(),
            });
            eval.pred.push(PredImage {
                name: name.to_owned(),
                regions,
            });
        }
        Ok(())
    }

    /// The keypoint evaluation and the paper's tables (PCK@`threshold`,
    /// mean rule).
    pub fn report(&self, threshold: f64) -> Result<(Report, KeypointEvaluation)> {
        self.report_with(threshold, self)
    }

    /// As [`Evaluation::report`], this evaluation's regions with the masks'
    /// wFb and the offset tallies of `shared` (the first of the
    /// evaluations [`Evaluation::add_each`] filled).
    pub fn report_with(
        &self,
        threshold: f64,
        shared: &Evaluation,
    ) -> Result<(Report, KeypointEvaluation)> {
        let kp = evaluate_keypoints(&self.gt, &self.pred)?;
        let report = Report::new()
            .with_wfb(&shared.wfb)
            .with_keypoints(&kp, threshold, PckRule::Mean)
            .with_offset_calibration(&shared.offsets)
            .with_pair_direction(&shared.pairs);
        Ok((report, kp))
    }
}

/// Adds to `calibration` the four `(true, predicted)` offset pairs of every
/// point whose pixel lies in a true region (label and instance images),
/// whatever the network labelled it: the keypoint head's answer where it
/// has one to give. The true offsets take the region's allowed ordering
/// (its symmetry) nearest the prediction, by the sum of the four
/// distances, as the metrics and the best-ordering loss do. Adds to
/// `pairs` each such point's true and predicted kp1 -> kp2 where the
/// region's symmetry keeps kp1 and kp2 apart (no `swap_12`).
/// Adds each region point's side-head answer to `tally`, against the
/// true offsets in the stored keypoint order (`affkp_model::side_targets`
/// leaves out the pairs a region's symmetry lets swap).
fn tally_sides(
    sample: &Sample,
    input: &NetworkInput,
    sides: &ndarray::Array2<f32>,
    tally: &mut SideTally,
) {
    for i in 0..input.len().min(sides.nrows()) {
        let (u, v) = (input.pixels[[i, 0]] as usize, input.pixels[[i, 1]] as usize);
        let Some(r) = sample.region_at(u, v) else {
            continue;
        };
        let region = &sample.regions[r];
        let offsets: Vec<f32> = region
            .keypoints
            .0
            .iter()
            .flat_map(|k| (0..3).map(move |a| (k[a] - f64::from(input.points[[i, a]])) as f32))
            .collect();
        tally.add(
            [sides[[i, 0]], sides[[i, 1]]],
            &offsets,
            region.affordance.id(),
            region.symmetry,
        );
    }
}

pub fn offset_pairs(
    sample: &Sample,
    input: &NetworkInput,
    p: &Prediction,
    calibration: &mut OffsetCalibration,
    pairs: &mut PairDirection,
) -> Result<()> {
    let dist = |a: [f64; 3], b: [f64; 3]| {
        ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
    };
    for i in 0..input.len() {
        let (u, v) = (input.pixels[[i, 0]] as usize, input.pixels[[i, 1]] as usize);
        let Some(r) = sample.region_at(u, v) else {
            continue;
        };
        let region = &sample.regions[r];
        let x: [f64; 3] = std::array::from_fn(|a| f64::from(input.points[[i, a]]));
        let predicted: [[f64; 3]; 4] =
            std::array::from_fn(|j| std::array::from_fn(|a| f64::from(p.offsets[[i, j, a]])));
        let truths = region.symmetry.variants(&region.keypoints).map(|kp| {
            let t: [[f64; 3]; 4] =
                std::array::from_fn(|j| std::array::from_fn(|a| kp.0[j][a] - x[a]));
            let e: f64 = (0..4).map(|j| dist(t[j], predicted[j])).sum();
            (e, t)
        });
        let Some((_, truth)) = truths.min_by(|a, b| a.0.total_cmp(&b.0)) else {
            continue;
        };
        for j in 0..4 {
            calibration.add(truth[j], predicted[j])?;
        }
        if matches!(region.symmetry, Symmetry::None | Symmetry::Swap34) {
            let d = |o: [[f64; 3]; 4]| std::array::from_fn(|a| o[1][a] - o[0][a]);
            pairs.add(region.affordance, d(truth), d(predicted))?;
        }
    }
    Ok(())
}
