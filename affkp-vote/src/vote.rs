//! From per-point labels and keypoint offsets to affordance regions with
//! four keypoints each (paper, Sec. III, "3D Keypoints Offsets Decoder":
//! clustering separates the regions of one label, then the points of a
//! region vote; PVN3D's instance clustering followed by per-keypoint mean
//! shift).
//!
//! Sign convention (the affkp-model convention): `offsets[i][j] = kp_j -
//! x_i` in metres, camera frame, so point `i` votes `vkp_i^j = x_i +
//! offsets[i][j]` for keypoint `j` (paper: `vkp_i^j = x_i + of_i^j`).
//!
//! Element type: points, probabilities and offsets are all `f32` (a
//! network's input cloud and outputs) or all `f64`. The views are read in
//! place, each element widened to `f64` ([`VoteScalar`]); all arithmetic is
//! `f64`.

use affkp_core::{Affordance, Keypoints, Region};
use nalgebra::Point3;
use ndarray::{ArrayView2, ArrayView3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{Result, VoteError};
use crate::extent::{ExtentRefinement, refine_region};
use crate::meanshift::{Kernel, MeanShift};
use crate::scalar::VoteScalar;
use crate::tree::PointIndex;

/// Per-point classes: probabilities or hard labels.
///
/// `T` is the element type of the probabilities, `f32` or `f64`; [`vote`]
/// takes it to be that of the points and offsets too, so a `Labels` value
/// gets it from them.
#[derive(Clone, Copy, Debug)]
pub enum PointClasses<'a, T: VoteScalar = f64> {
    /// Class probabilities `[N, 7]` in label order (0 background .. 6
    /// wrap-grasp); each point takes its most probable class (ties: the
    /// lower id, as `numpy.argmax`).
    Probabilities(ArrayView2<'a, T>),
    /// Hard labels `[N]`, ids 0..=6.
    Labels(&'a [u8]),
}

/// Parameters of [`vote`]. JSON uses the field names; missing fields take
/// their defaults.
///
/// ```
/// use affkp_vote::VoteConfig;
/// let c: VoteConfig = serde_json::from_str(r#"{"min_points": 50}"#).unwrap();
/// assert_eq!(c.min_points, 50);
/// assert_eq!(c, VoteConfig { min_points: 50, ..VoteConfig::default() });
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct VoteConfig {
    /// Bandwidth (metres) of the flat mean shift that separates instances
    /// by their voted centres (default 0.05).
    pub instance_bandwidth_m: f64,
    /// Bandwidth (metres) of the per-keypoint densest-mode search
    /// (default 0.02).
    pub keypoint_bandwidth_m: f64,
    /// Kernel of the per-keypoint search (default Gaussian, as PVN3D).
    pub keypoint_kernel: Kernel,
    /// Instances with fewer member points are dropped (default 20).
    pub min_points: usize,
    /// Points whose winning class probability is below this are ignored
    /// (default 0: every point counts). Unused with hard labels.
    pub min_probability: f64,
    /// Maximum mean-shift iterations (default 300).
    pub max_iter: usize,
    /// Convergence threshold as a fraction of the bandwidth (default 1e-3).
    pub tolerance: f64,
    /// Seeds per mode search (instances and keypoints): the most populated
    /// bins of a grid with the bandwidth as spacing (default 4).
    pub max_seeds: usize,
    /// Truncation of the Gaussian kernel in bandwidths (default 3).
    pub gaussian_cutoff: f64,
    /// Whether each region keeps its member point indices (default true).
    pub keep_members: bool,
    /// Share in (0, 1] of a region's points that vote for each keypoint:
    /// those whose predicted offset to it is shortest (default 1: every
    /// member votes, as PVN3D). A network's offsets are most accurate near
    /// the keypoint and fall short of distant ones (an L1 regression
    /// returns the conditional median when a point cannot see how far
    /// the keypoint lies); a share below 1 lets the near points decide.
    /// At least `min(members, min_points)` points vote.
    pub keypoint_vote_share: f64,
    /// Extent refinements after the modes ([`refine_extents`](crate::refine_extents)), applied in
    /// order: each names its classes and pairs, which move to the region's
    /// extent along their axes (default empty: the modes as they are, as
    /// PVN3D).
    pub extent: Vec<ExtentRefinement>,
}

impl Default for VoteConfig {
    fn default() -> Self {
        VoteConfig {
            instance_bandwidth_m: 0.05,
            keypoint_bandwidth_m: 0.02,
            keypoint_kernel: Kernel::Gaussian,
            min_points: 20,
            min_probability: 0.0,
            max_iter: 300,
            tolerance: 1e-3,
            max_seeds: 4,
            gaussian_cutoff: 3.0,
            keep_members: true,
            keypoint_vote_share: 1.0,
            extent: Vec::new(),
        }
    }
}

/// Largest bandwidth (metres) that [`VoteConfig::validate`] accepts.
pub const MAX_BANDWIDTH_M: f64 = 10.0;

impl VoteConfig {
    /// The instance-separating mean shift: the scikit-learn-compatible flat
    /// clustering with bin seeding, points beyond one bandwidth from every
    /// instance centre left out. Only bins with at least `min_points / 8`
    /// centres seed, so that sparse outlier bins cost nothing: an instance
    /// of `min_points` voted centres inside a cube one bandwidth wide (2
    /// bins per axis) always has such a bin; an instance spread wider than
    /// that may go unseeded (voted centres of one instance are tight by
    /// design).
    pub fn instance_mean_shift(&self) -> MeanShift {
        MeanShift {
            bandwidth_m: self.instance_bandwidth_m,
            kernel: Kernel::Flat,
            max_iter: self.max_iter,
            tolerance: self.tolerance,
            bin_seeding: true,
            min_bin_freq: (self.min_points / 8).max(1),
            max_seeds: None,
            cluster_all: false,
            gaussian_cutoff: self.gaussian_cutoff,
        }
    }

    /// The per-keypoint densest-mode mean shift.
    pub fn keypoint_mean_shift(&self) -> MeanShift {
        MeanShift {
            bandwidth_m: self.keypoint_bandwidth_m,
            kernel: self.keypoint_kernel,
            max_iter: self.max_iter,
            tolerance: self.tolerance,
            bin_seeding: true,
            min_bin_freq: 1,
            max_seeds: Some(self.max_seeds),
            cluster_all: true,
            gaussian_cutoff: self.gaussian_cutoff,
        }
    }

    /// Checks every parameter.
    ///
    /// # Errors
    /// [`VoteError::InvalidBandwidth`] or [`VoteError::InvalidConfig`] naming
    /// the field.
    pub fn validate(&self) -> Result<()> {
        for (field, v) in [
            ("instance_bandwidth_m", self.instance_bandwidth_m),
            ("keypoint_bandwidth_m", self.keypoint_bandwidth_m),
        ] {
            // A region is an object part: a bandwidth beyond 10 m (or a
            // non-positive one) is a unit mistake, not a setting.
            if !(v.is_finite() && v > 0.0) {
                return Err(VoteError::InvalidBandwidth(v));
            }
            if v > MAX_BANDWIDTH_M {
                return Err(VoteError::InvalidConfig {
                    field,
                    value: v.to_string(),
                    reason: "must be in (0, 10] metres",
                });
            }
        }
        self.instance_mean_shift().validate()?;
        self.keypoint_mean_shift().validate()?;
        if !(self.keypoint_vote_share > 0.0 && self.keypoint_vote_share <= 1.0) {
            return Err(VoteError::InvalidConfig {
                field: "keypoint_vote_share",
                value: self.keypoint_vote_share.to_string(),
                reason: "must be in (0, 1]",
            });
        }
        for extent in &self.extent {
            extent.validate()?;
        }
        if !(0.0..=1.0).contains(&self.min_probability) {
            return Err(VoteError::InvalidConfig {
                field: "min_probability",
                value: self.min_probability.to_string(),
                reason: "must be in [0, 1]",
            });
        }
        Ok(())
    }
}

/// What [`vote_with_report`] found besides the regions.
#[derive(Clone, Debug, PartialEq)]
pub struct VoteReport {
    /// The regions, by affordance id, then strongest instance first.
    pub regions: Vec<Region>,
    /// Foreground points skipped because the point or one of its votes is not
    /// finite (e.g. a NaN point from missing depth).
    pub skipped_points: usize,
    /// Foreground points in no region: outliers of the instance clustering
    /// or members of instances below `min_points`.
    pub unassigned_points: usize,
}

/// Regions from per-point classes and keypoint offsets: see
/// [`vote_with_report`], which also counts skipped points.
///
/// A network's `f32` outputs go in as they are, without a copy to `f64`:
///
/// ```
/// use affkp_vote::{vote, PointClasses, VoteConfig};
/// use ndarray::{Array2, Array3};
/// // 40 points of a wrap-grasp region (id 6), all voting for the same four
/// // keypoints; offsets are `kp_j - x_i` in metres.
/// let kp = [[0.0f32, 0.0, 0.5], [0.1, 0.0, 0.5], [0.05, 0.01, 0.5], [0.05, -0.01, 0.5]];
/// let points = Array2::from_shape_fn((40, 3), |(i, a)| if a == 0 { i as f32 * 0.001 } else { 0.5 * (a - 1) as f32 });
/// let offsets = Array3::from_shape_fn((40, 4, 3), |(i, j, a)| kp[j][a] - points[[i, a]]);
/// let probs = Array2::from_shape_fn((40, 7), |(_, c)| if c == 6 { 0.9f32 } else { 0.01 });
/// let regions = vote(points.view(), PointClasses::Probabilities(probs.view()), offsets.view(), &VoteConfig::default()).unwrap();
/// assert_eq!(regions.len(), 1);
/// assert_eq!(regions[0].affordance.name(), "wrap-grasp");
/// assert_eq!(regions[0].points, 40);
/// // The keypoint is the vote `x_i + offset` of an f32 input, to f32 rounding.
/// assert!((regions[0].keypoints.0[1].x - 0.1).abs() < 1e-6);
/// ```
///
/// # Errors
/// As [`vote_with_report`].
pub fn vote<T: VoteScalar>(
    points: ArrayView2<'_, T>,
    classes: PointClasses<'_, T>,
    offsets: ArrayView3<'_, T>,
    config: &VoteConfig,
) -> Result<Vec<Region>> {
    vote_with_report(points, classes, offsets, config).map(|r| r.regions)
}

/// The foreground points of one label and their votes.
#[derive(Default)]
struct LabelVotes {
    members: Vec<usize>,
    centers: Vec<[f64; 3]>,
    votes: [Vec<[f64; 3]>; 4],
    /// Squared length of each vote's offset; empty unless
    /// `keypoint_vote_share` is below 1, the one use of them.
    lengths: [Vec<f64>; 4],
}

/// Regions from points `[N, 3]` (metres, camera frame), classes (`[N, 7]`
/// probabilities or `[N]` labels) and offsets `[N, 4, 3]`, where
/// `offsets[i][j] = kp_j - x_i` in metres, so point `i` votes `x_i +
/// offsets[i][j]` for keypoint `j`.
///
/// The arrays are all `f32` (a network's input cloud and outputs) or all
/// `f64`. The views are read in place (any strides), each element widened
/// to `f64`; all arithmetic is `f64`, so `f32` inputs give exactly the
/// regions of the same values in `f64`.
///
/// For each foreground label: the points' voted centres (the mean of their
/// four votes) are clustered with the flat, scikit-learn-compatible mean
/// shift ([`MeanShift::fit`] with [`VoteConfig::instance_mean_shift`]) to
/// separate instances: each point joins its nearest instance centre within
/// one bandwidth (else it is unassigned), and instances with fewer than
/// `min_points` members are dropped. (Peeling modes off instead, as FFB6D
/// does, lets the outlier shell around a removed instance form a false
/// one.) Keypoint `j` of an instance is the densest mode of its members'
/// votes for `j` (with [`VoteConfig::keypoint_vote_share`] below 1, of the
/// votes of the members whose offsets to `j` are shortest): the densest
/// flat mode from the `max_seeds` densest bins
/// ([`MeanShift::densest_mode`]), then, for the Gaussian kernel, the
/// Gaussian mode reached from it (the flat search finds the basin without
/// an `exp` per vote). The score is the mean over the four keypoints of the
/// share of the votes cast for it that lie within one keypoint bandwidth of
/// it.
/// Points that are not finite, or whose votes overflow, are skipped and
/// counted.
///
/// ```
/// use affkp_vote::{vote, PointClasses, VoteConfig};
/// use ndarray::{Array2, Array3};
/// // 40 grasp points on a line, all voting for the same four keypoints.
/// let kp = [[0.0, 0.0, 0.5], [0.1, 0.0, 0.5], [0.05, 0.01, 0.5], [0.05, -0.01, 0.5]];
/// let points = Array2::from_shape_fn((40, 3), |(i, a)| if a == 0 { i as f64 * 0.001 } else { 0.5 * (a - 1) as f64 });
/// let offsets = Array3::from_shape_fn((40, 4, 3), |(i, j, a)| kp[j][a] - points[[i, a]]);
/// let labels = vec![1u8; 40];
/// let regions = vote(points.view(), PointClasses::Labels(&labels), offsets.view(), &VoteConfig::default()).unwrap();
/// assert_eq!(regions.len(), 1);
/// assert_eq!(regions[0].affordance.name(), "grasp");
/// assert_eq!(regions[0].points, 40);
/// assert!((regions[0].keypoints.0[1].x - 0.1).abs() < 1e-9);
/// assert_eq!(regions[0].score, 1.0);
/// ```
///
/// # Errors
/// [`VoteError::EmptyInput`] for no points; [`VoteError::ShapeMismatch`]
/// for arrays of the wrong shape or length; [`VoteError::NonFinite`] for a
/// NaN or infinite offset or probability; [`VoteError::InvalidLabel`] for a
/// hard label above 6; invalid parameters (see [`VoteConfig::validate`]).
pub fn vote_with_report<T: VoteScalar>(
    points: ArrayView2<'_, T>,
    classes: PointClasses<'_, T>,
    offsets: ArrayView3<'_, T>,
    config: &VoteConfig,
) -> Result<VoteReport> {
    config.validate()?;
    let n = points.nrows();
    if n == 0 {
        return Err(VoteError::EmptyInput { what: "points" });
    }
    if points.ncols() != 3 {
        return Err(shape("points", points.shape(), "[N, 3]".into()));
    }
    if offsets.shape() != [n, 4, 3] {
        return Err(shape("offsets", offsets.shape(), format!("[{n}, 4, 3]")));
    }
    let bad_offset = offsets.outer_iter().enumerate().find_map(|(i, row)| {
        row.iter()
            .map(|v| v.to_f64())
            .find(|v| !v.is_finite())
            .map(|v| (i, v))
    });
    if let Some((index, value)) = bad_offset {
        return Err(VoteError::NonFinite {
            what: "offsets",
            index,
            value,
        });
    }
    let labels = point_labels(classes, n, config.min_probability)?;

    let mut per_label: Vec<LabelVotes> = (0..Affordance::COUNT)
        .map(|_| LabelVotes::default())
        .collect();
    let mut skipped_points = 0;
    let keep_lengths = config.keypoint_vote_share < 1.0;
    for (i, label) in labels.iter().enumerate() {
        let Some(label) = *label else { continue };
        let x: [f64; 3] = std::array::from_fn(|a| points[[i, a]].to_f64());
        let votes: [[f64; 3]; 4] =
            std::array::from_fn(|j| std::array::from_fn(|a| x[a] + offsets[[i, j, a]].to_f64()));
        let center: [f64; 3] =
            std::array::from_fn(|a| (0..4).map(|j| votes[j][a]).sum::<f64>() / 4.0);
        if !center
            .iter()
            .chain(votes.iter().flatten())
            .all(|v| v.is_finite())
        {
            skipped_points += 1;
            continue;
        }
        let lv = &mut per_label[label as usize];
        lv.members.push(i);
        lv.centers.push(center);
        for (j, v) in votes.iter().enumerate() {
            lv.votes[j].push(*v);
            if keep_lengths {
                lv.lengths[j].push((0..3).map(|a| (v[a] - x[a]).powi(2)).sum());
            }
        }
    }
    let foreground: usize = per_label.iter().map(|l| l.members.len()).sum();

    // Instances per label, then keypoints per instance, all in parallel;
    // `collect` keeps label and instance order.
    let instance_ms = config.instance_mean_shift();
    let instances: Vec<(Affordance, &LabelVotes, Vec<usize>)> = per_label
        .par_iter()
        .enumerate()
        .filter(|(_, lv)| !lv.members.is_empty())
        .map(
            |(label, lv)| -> Result<Vec<(Affordance, &LabelVotes, Vec<usize>)>> {
                let affordance = Affordance::ALL[label];
                // No bin dense enough to seed: no instance worth keeping.
                let seeds = instance_ms.seeds(&lv.centers);
                if seeds.is_empty() {
                    return Ok(Vec::new());
                }
                let clustering = instance_ms.fit_with_seeds(&lv.centers, &seeds)?;
                let mut groups = vec![Vec::new(); clustering.centers.len()];
                for (k, l) in clustering.labels.iter().enumerate() {
                    if let Some(l) = l {
                        groups[*l].push(k);
                    }
                }
                Ok(groups
                    .into_iter()
                    .filter(|g| g.len() >= config.min_points.max(1))
                    .map(|g| (affordance, lv, g))
                    .collect())
            },
        )
        .collect::<Result<Vec<_>>>()?
        .into_iter()
        .flatten()
        .collect();

    let keypoint_ms = config.keypoint_mean_shift();
    let flat_ms = MeanShift {
        kernel: Kernel::Flat,
        ..keypoint_ms.clone()
    };
    let regions: Vec<Region> = instances
        .par_iter()
        .map(|(affordance, lv, group)| -> Result<Region> {
            // Each keypoint's mode and the share of its votes near it.
            let found: Vec<([f64; 3], f64)> = (0..4)
                .into_par_iter()
                .map(|j| -> Result<([f64; 3], f64)> {
                    let votes = keypoint_votes(lv, group, j, config);
                    let index = PointIndex::for_wide_windows(&votes)?;
                    // The basin: the densest flat mode (cheap, no exp); then
                    // the configured kernel's mode from there.
                    let coarse = flat_ms.densest_in(&index);
                    let n = votes.len() as f64;
                    if keypoint_ms.kernel == Kernel::Flat {
                        return Ok((coarse.center, coarse.inliers.len() as f64 / n));
                    }
                    let fine = keypoint_ms.shift_seed(&index, coarse.center, false);
                    Ok((fine.center, fine.strength as f64 / n))
                })
                .collect::<Result<_>>()?;
            let keypoints = Keypoints::new(std::array::from_fn(|j| {
                let c = found[j].0;
                Point3::new(c[0], c[1], c[2])
            }));
            let score = found.iter().map(|f| f.1).sum::<f64>() / 4.0;
            let members: Vec<usize> = group.iter().map(|&k| lv.members[k]).collect();
            let mut region = Region::new(*affordance, keypoints, members, score);
            // `validate` checked the refinements; the members index `points`.
            let mut ts = Vec::new();
            for extent in config
                .extent
                .iter()
                .filter(|e| e.affordances.contains(affordance))
            {
                refine_region(&mut region, points, extent, &mut ts);
            }
            if !config.keep_members {
                region.members = Vec::new();
            }
            Ok(region)
        })
        .collect::<Result<_>>()?;

    let assigned: usize = regions.iter().map(|r| r.points).sum();
    Ok(VoteReport {
        regions,
        skipped_points,
        unassigned_points: foreground - assigned,
    })
}

/// The votes of an instance's members for keypoint `j`: all of them, or
/// the `keypoint_vote_share` of them with the shortest offsets (at least
/// `min(members, min_points)`; ties broken by member order).
fn keypoint_votes(
    lv: &LabelVotes,
    group: &[usize],
    j: usize,
    config: &VoteConfig,
) -> Vec<[f64; 3]> {
    let n = group.len();
    let keep = ((config.keypoint_vote_share * n as f64).ceil() as usize)
        .max(config.min_points.min(n))
        .clamp(1, n);
    if keep == n {
        return group.iter().map(|&k| lv.votes[j][k]).collect();
    }
    let mut order: Vec<usize> = group.to_vec();
    let len = &lv.lengths[j];
    order.select_nth_unstable_by(keep - 1, |&a, &b| len[a].total_cmp(&len[b]).then(a.cmp(&b)));
    order.truncate(keep);
    order.sort_unstable();
    order.iter().map(|&k| lv.votes[j][k]).collect()
}

/// Each point's foreground label, or `None` for background and for points
/// below `min_probability`.
fn point_labels<T: VoteScalar>(
    classes: PointClasses<'_, T>,
    n: usize,
    min_probability: f64,
) -> Result<Vec<Option<u8>>> {
    match classes {
        PointClasses::Labels(labels) => {
            if labels.len() != n {
                return Err(shape("labels", &[labels.len()], format!("[{n}]")));
            }
            labels
                .iter()
                .enumerate()
                .map(|(index, &label)| match label {
                    0 => Ok(None),
                    1..=6 => Ok(Some(label)),
                    _ => Err(VoteError::InvalidLabel { index, label }),
                })
                .collect()
        }
        PointClasses::Probabilities(probs) => {
            if probs.shape() != [n, Affordance::COUNT] {
                return Err(shape("probabilities", probs.shape(), format!("[{n}, 7]")));
            }
            probs
                .outer_iter()
                .enumerate()
                .map(|(index, row)| {
                    let (mut best, mut best_p) = (0, f64::NEG_INFINITY);
                    for (c, p) in row.iter().enumerate() {
                        let p = p.to_f64();
                        if !p.is_finite() {
                            return Err(VoteError::NonFinite {
                                what: "probabilities",
                                index,
                                value: p,
                            });
                        }
                        if p > best_p {
                            (best, best_p) = (c, p);
                        }
                    }
                    Ok((best != 0 && best_p >= min_probability).then_some(best as u8))
                })
                .collect()
        }
    }
}

fn shape(what: &'static str, actual: &[usize], expected: String) -> VoteError {
    VoteError::ShapeMismatch {
        what,
        actual: actual.to_vec(),
        expected,
    }
}
