//! The geometry branch: PointNet++ with multi-scale grouping (Qi et al.
//! 2017) as PVN3D uses it (`pvn3d/lib/pointnet2_utils`, `pointnet2_msg`):
//! set abstraction by farthest point sampling and ball query, feature
//! propagation by 3-NN inverse-distance interpolation.
//!
//! The index work (which points group with which centre, which three
//! neighbours interpolate a point) is computed on the CPU once per batch in
//! a [`GeometryPlan`]; the network then gathers features with those indices
//! (`Tensor::select`), which is differentiable, so gradients reach every
//! layer.

use burn::module::Module;
use burn::nn::{BatchNorm, BatchNormConfig, Linear, LinearConfig};
use burn::tensor::{Device, Int, Tensor, TensorData, activation::relu};
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand::seq::SliceRandom;

use crate::config::{FakpConfig, SaConfig};
use crate::geometry::{ball_query, farthest_point_sample, three_nn};

/// A linear layer (a 1x1 convolution over points), batch norm and ReLU.
#[derive(Module, Debug)]
pub struct MlpLayer {
    /// The linear map.
    pub linear: Linear,
    /// Batch norm over the feature channels.
    pub bn: BatchNorm,
}

impl MlpLayer {
    /// `ReLU(bn(linear(x)))` on `[M, C]` rows.
    pub fn forward(&self, x: Tensor<2>) -> Tensor<2> {
        self.activate(self.linear.forward(x))
    }

    /// `ReLU(bn(y))`: the layer after its linear map, for a caller that
    /// computed `y = linear(x)` another way (`Fused`'s split product).
    pub fn activate(&self, y: Tensor<2>) -> Tensor<2> {
        relu(self.bn.forward(y))
    }
}

/// A shared MLP: [`MlpLayer`]s applied to every row of a `[M, C]` tensor.
#[derive(Module, Debug)]
pub struct SharedMlp {
    /// The layers, in order.
    pub layers: Vec<MlpLayer>,
}

impl SharedMlp {
    /// Layers of the given output widths after an input of `c_in` channels.
    pub fn new(c_in: usize, widths: &[usize], device: &Device) -> Self {
        let mut c = c_in;
        let layers = widths
            .iter()
            .map(|&w| {
                let l = MlpLayer {
                    linear: LinearConfig::new(c, w).init(device),
                    bn: BatchNormConfig::new(w).init(device),
                };
                c = w;
                l
            })
            .collect();
        SharedMlp { layers }
    }

    /// Applies the layers to `[M, C]` rows.
    pub fn forward(&self, x: Tensor<2>) -> Tensor<2> {
        self.layers.iter().fold(x, |x, l| l.forward(x))
    }
}

/// One set-abstraction level: a shared MLP per grouping scale.
#[derive(Module, Debug)]
pub struct SaLevel {
    /// One MLP per scale.
    pub scales: Vec<SharedMlp>,
}

/// PointNet++ MSG: set-abstraction levels and feature-propagation MLPs.
#[derive(Module, Debug)]
pub struct PointNet2 {
    /// Set-abstraction levels, finest first.
    pub sa: Vec<SaLevel>,
    /// Feature-propagation MLPs, coarsest first.
    pub fp: Vec<SharedMlp>,
}

/// Number of input features per point (normal and colour).
pub const POINT_FEATURES: usize = 6;

impl PointNet2 {
    /// Builds the branch for `c` (sizes already validated).
    pub fn new(c: &FakpConfig, device: &Device) -> Self {
        let mut widths = vec![POINT_FEATURES];
        let sa =
            c.sa.iter()
                .map(|s: &SaConfig| {
                    let c_in = *widths.last().expect("one level at least") + 3;
                    widths.push(s.out_channels());
                    SaLevel {
                        scales: s
                            .mlps
                            .iter()
                            .map(|m| SharedMlp::new(c_in, m, device))
                            .collect(),
                    }
                })
                .collect();
        let levels = c.sa.len();
        let mut coarse = widths[levels];
        let fp =
            c.fp.iter()
                .enumerate()
                .map(|(k, m)| {
                    let skip = widths[levels - 1 - k];
                    let rel = if c.fp_rel_xyz.unwrap_or(false) {
                        FP_REL_FEATURES
                    } else {
                        0
                    };
                    let mlp = SharedMlp::new(coarse + skip + rel, m, device);
                    coarse = *m.last().expect("validated");
                    mlp
                })
                .collect();
        PointNet2 { sa, fp }
    }

    /// Per-point features `[B * N, C]` from the input features
    /// `[B * N, 6]` (normal, colour), with the plan's indices.
    pub fn forward(&self, plan: &GeometryPlan, feats0: Tensor<2>) -> Tensor<2> {
        let device = feats0.device();
        let mut feats = vec![feats0];
        for (sa, level) in self.sa.iter().zip(&plan.sa) {
            let prev = feats.last().expect("level 0").clone();
            let mut outs = Vec::with_capacity(sa.scales.len());
            for (mlp, g) in sa.scales.iter().zip(&level.groups) {
                let rows = g.index.len();
                let grouped = prev.clone().select(0, int_tensor(&g.index, &device));
                let rel =
                    Tensor::<2>::from_data(TensorData::new(g.rel_xyz.clone(), [rows, 3]), &device);
                let x = mlp.forward(Tensor::cat(vec![rel, grouped], 1));
                let c = x.dims()[1];
                let centres = rows / g.nsample;
                outs.push(
                    x.reshape([centres, g.nsample, c])
                        .max_dim(1)
                        .reshape([centres, c]),
                );
            }
            feats.push(Tensor::cat(outs, 1));
        }
        let levels = self.sa.len();
        let mut cur = feats[levels].clone();
        for (k, (mlp, fp)) in self.fp.iter().zip(&plan.fp).enumerate() {
            let skip = feats[levels - 1 - k].clone();
            let rows = fp.weight.len() / 3;
            let c = cur.dims()[1];
            let gathered = cur
                .select(0, int_tensor(&fp.index, &device))
                .reshape([rows, 3, c]);
            let w =
                Tensor::<3>::from_data(TensorData::new(fp.weight.clone(), [rows, 3, 1]), &device);
            let interp = (gathered * w).sum_dim(1).reshape([rows, c]);
            let mut parts = vec![interp, skip];
            if !fp.rel_xyz.is_empty() {
                parts.push(Tensor::<2>::from_data(
                    TensorData::new(fp.rel_xyz.clone(), [rows, FP_REL_FEATURES]),
                    &device,
                ));
            }
            cur = mlp.forward(Tensor::cat(parts, 1));
        }
        cur
    }
}

/// The width [`FakpConfig::fp_rel_xyz`] adds to each FP MLP's input: a
/// fine point's 3-d offsets from its three coarse neighbours.
pub(crate) const FP_REL_FEATURES: usize = 9;

/// The unit of an FP step's relative offsets ([`FakpConfig::fp_rel_xyz`]):
/// the largest ball radius of the SA level whose centres are the coarse
/// points; `None` when the option is off.
fn rel_unit(config: &FakpConfig, level: usize) -> Option<f32> {
    if !config.fp_rel_xyz.unwrap_or(false) {
        return None;
    }
    config.sa[level].radii_m.iter().copied().reduce(f32::max)
}

/// An index tensor on `device`.
pub(crate) fn int_tensor(values: &[i64], device: &Device) -> Tensor<1, Int> {
    Tensor::<1, Int>::from_data(TensorData::new(values.to_vec(), [values.len()]), device)
}

/// The grouping of one scale of one SA level, over the whole batch.
#[derive(Clone, Debug)]
pub struct Grouping {
    /// Points per group.
    pub nsample: usize,
    /// Row indices into the previous level's flattened `[B * n, C]`
    /// features, `B * npoint * nsample` of them.
    pub index: Vec<i64>,
    /// Each grouped point's offset from its centre, row-major `[.., 3]`:
    /// metres, or in units of the ball's radius with
    /// [`FakpConfig::normalize_xyz`].
    pub rel_xyz: Vec<f32>,
}

/// The order [`FakpConfig::shuffle_points`] visits `n` points in: a
/// permutation of `0..n` drawn with the seed `n`, the same on every call.
pub fn shuffled_order(n: usize) -> Vec<u32> {
    let mut rng = StdRng::seed_from_u64(n as u64);
    let mut order: Vec<u32> = (0..n as u32).collect();
    order.shuffle(&mut rng);
    order
}

/// One set-abstraction level's groupings.
#[derive(Clone, Debug)]
pub struct SaPlan {
    /// Centres per sample at this level.
    pub npoint: usize,
    /// One grouping per scale.
    pub groups: Vec<Grouping>,
}

/// One feature-propagation step's neighbours.
#[derive(Clone, Debug)]
pub struct FpPlan {
    /// Row indices into the coarse level's flattened features, 3 per fine point.
    pub index: Vec<i64>,
    /// Inverse-distance weights, 3 per fine point (each triple sums to 1).
    pub weight: Vec<f32>,
    /// With [`FakpConfig::fp_rel_xyz`]: each fine point's offset from each
    /// of its three coarse neighbours (nearest first), in units of the
    /// coarse level's largest ball radius, row-major `[.., 9]`; else empty.
    pub rel_xyz: Vec<f32>,
}

/// Every index PointNet++ needs for one batch: per SA level the ball-query
/// groups around farthest-point-sampled centres, per FP step the three
/// nearest coarse points of each fine point.
#[derive(Clone, Debug)]
pub struct GeometryPlan {
    /// SA levels, finest first.
    pub sa: Vec<SaPlan>,
    /// FP steps, coarsest first.
    pub fp: Vec<FpPlan>,
}

impl GeometryPlan {
    /// Builds the plan for a batch of point sets of equal size. A level's
    /// centre count is `min(npoint, points at the previous level)`.
    pub fn new(config: &FakpConfig, batch: &[Vec<[f32; 3]>]) -> Self {
        let b = batch.len();
        let normalize = config.normalize_xyz.unwrap_or(false);
        let mut levels: Vec<Vec<Vec<[f32; 3]>>> = vec![batch.to_vec()];
        let mut sa_plans = Vec::with_capacity(config.sa.len());
        let shuffle = config.shuffle_points.unwrap_or(false);
        for s in &config.sa {
            let prev = levels.last().expect("level 0");
            let n_prev = prev.first().map_or(0, Vec::len);
            let npoint = s.npoint.min(n_prev);
            let mut groups: Vec<Grouping> = s
                .nsamples
                .iter()
                .map(|&k| Grouping {
                    nsample: k,
                    index: Vec::with_capacity(b * npoint * k),
                    rel_xyz: Vec::with_capacity(b * npoint * k * 3),
                })
                .collect();
            let mut next = Vec::with_capacity(b);
            for (bi, pts) in prev.iter().enumerate() {
                let centres: Vec<[f32; 3]> = farthest_point_sample(pts, npoint)
                    .into_iter()
                    .map(|i| pts[i as usize])
                    .collect();
                // The finest level's ball query visits the points in a
                // shuffled order ([`FakpConfig::shuffle_points`]).
                // (The order, and the points in it.)
                let shuffled: Option<(Vec<u32>, Vec<[f32; 3]>)> = (shuffle && levels.len() == 1)
                    .then(|| {
                        let order = shuffled_order(pts.len());
                        let visited = order.iter().map(|&i| pts[i as usize]).collect();
                        (order, visited)
                    });
                for ((g, &r), &k) in groups.iter_mut().zip(&s.radii_m).zip(&s.nsamples) {
                    let idx = match &shuffled {
                        Some((order, visited)) => ball_query(visited, &centres, r, k)
                            .into_iter()
                            .map(|i| order[i as usize])
                            .collect(),
                        None => ball_query(pts, &centres, r, k),
                    };
                    let unit = if normalize { 1.0 / r } else { 1.0 };
                    for (j, &i) in idx.iter().enumerate() {
                        let c = centres[j / k];
                        let p = pts[i as usize];
                        g.index.push((bi * n_prev + i as usize) as i64);
                        g.rel_xyz.extend_from_slice(&[
                            (p[0] - c[0]) * unit,
                            (p[1] - c[1]) * unit,
                            (p[2] - c[2]) * unit,
                        ]);
                    }
                }
                next.push(centres);
            }
            sa_plans.push(SaPlan { npoint, groups });
            levels.push(next);
        }
        let nl = config.sa.len();
        let mut fp_plans = Vec::with_capacity(nl);
        for k in 0..nl {
            let coarse = &levels[nl - k];
            let fine = &levels[nl - 1 - k];
            let n_coarse = coarse.first().map_or(0, Vec::len);
            let mut plan = FpPlan {
                index: Vec::new(),
                weight: Vec::new(),
                rel_xyz: Vec::new(),
            };
            // The coarse points of FP step k are the centres of SA level
            // nl - 1 - k.
            let unit = rel_unit(config, nl - 1 - k);
            for (bi, (c, f)) in coarse.iter().zip(fine).enumerate() {
                let (idx, w) = three_nn(c, f);
                if let Some(u) = unit {
                    for (q, row) in f.iter().zip(idx.chunks(3)) {
                        for &i in row {
                            let p = c[i as usize];
                            plan.rel_xyz.extend_from_slice(&[
                                (q[0] - p[0]) / u,
                                (q[1] - p[1]) / u,
                                (q[2] - p[2]) / u,
                            ]);
                        }
                    }
                }
                plan.index
                    .extend(idx.iter().map(|&i| (bi * n_coarse + i as usize) as i64));
                plan.weight.extend_from_slice(&w);
            }
            fp_plans.push(plan);
        }
        GeometryPlan {
            sa: sa_plans,
            fp: fp_plans,
        }
    }
}
