//! FAKP-Net speed: forward per 640x480 frame (points + RGB resize + both
//! branches + fusion + heads) and one training step per sample, for the
//! `small` and `paper` configs and the shipped model (`models/fakp-small`,
//! also with `up_skips` grafted on, and averaged over its mirrors),
//! on the CPU (Flex backend, all cores).
//!
//! `cargo bench -p affkp-model --bench network`

use affkp_core::CloudConfig;
use affkp_data::{ExampleConfig, SceneConfig, generate, training_example};
use affkp_model::{
    AffordanceNetwork, ChunkedNetwork, FakpConfig, FakpModel, FakpNet, MirroredNetwork, Mirrors,
    ModelError, NetworkInput, Prediction, Trainer, default_device,
};
use ndarray::{Array2, Array3};

/// A network that costs nothing: what [`MirroredNetwork`] adds around one.
struct Free;

impl AffordanceNetwork for Free {
    fn predict(&self, input: &NetworkInput) -> Result<Prediction, ModelError> {
        let n = input.len();
        let mut probabilities = Array2::zeros((n, 7));
        probabilities.column_mut(1).fill(1.0);
        Ok(Prediction {
            probabilities,
            offsets: Array3::zeros((n, 4, 3)),
            sides: None,
        })
    }
}
use criterion::{Criterion, criterion_group, criterion_main};

fn example(n: usize) -> affkp_data::TrainingExample {
    let sample = generate(&SceneConfig::default(), 7).unwrap();
    let config = ExampleConfig {
        cloud: CloudConfig {
            num_points: Some(n),
            ..CloudConfig::default()
        },
        ..ExampleConfig::default()
    };
    training_example(&sample, &config, 7).unwrap()
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("fakp");
    g.sample_size(10);
    for config in [FakpConfig::small(), FakpConfig::paper()] {
        let ex = example(config.num_points);
        let input = NetworkInput::from_example(&ex);
        let net = FakpNet::new(&config, &default_device()).unwrap();
        let model = FakpModel::new(config.clone(), &net, default_device());
        g.bench_function(
            format!("forward_{}_{}pts_640x480", config.name, config.num_points),
            |b| b.iter(|| model.predict(&input).unwrap()),
        );
        let mut tr = Trainer::new(&config, 1).unwrap();
        g.bench_function(format!("train_step_{}_per_sample", config.name), |b| {
            b.iter(|| tr.step(&[&ex], 1e-4).unwrap())
        });
    }
    // Where the small forward's time goes: each branch alone, and the CPU
    // index work of PointNet++ (FPS, ball query, 3-NN) alone.
    let small = FakpConfig::small();
    let ex = example(small.num_points);
    let input = NetworkInput::from_example(&ex);
    for (name, rgb, geometry) in [("rgb_only", true, false), ("geometry_only", false, true)] {
        let mut c = small.clone();
        c.rgb = rgb;
        c.geometry = geometry;
        let net = FakpNet::new(&c, &default_device()).unwrap();
        let model = FakpModel::new(c, &net, default_device());
        g.bench_function(format!("forward_small_{name}"), |b| {
            b.iter(|| model.predict(&input).unwrap())
        });
    }
    // Three times the points in chunks of its own (ChunkedNetwork), as
    // `affkp trial` runs it: about three forwards plus the copies.
    {
        let net = FakpNet::new(&small, &default_device()).unwrap();
        let model = FakpModel::new(small.clone(), &net, default_device());
        let big = example(3 * small.num_points);
        let input = NetworkInput::from_example(&big);
        let chunked = ChunkedNetwork::new(&model, small.num_points, 0).unwrap();
        g.bench_function("forward_small_12288pts_in_3_chunks", |b| {
            b.iter(|| chunked.predict(&input).unwrap())
        });
    }
    // The shipped model (`models/fakp-small`, 320 x 240 RGB input): what
    // the pipeline example and `affkp detect` run per frame.
    {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/fakp-small");
        let model = FakpModel::load(&dir).unwrap();
        let shipped = model.config().clone();
        let input = NetworkInput::from_example(&example(shipped.num_points));
        g.bench_function(
            format!(
                "forward_shipped_{}pts_{}x{}",
                shipped.num_points, shipped.image_width, shipped.image_height
            ),
            |b| b.iter(|| model.predict(&input).unwrap()),
        );
        // Averaged over the image and its three mirrors (`--mirrors all`):
        // four forwards, plus the mirroring, reordering and averaging that
        // `mirror_overhead` measures alone.
        let mirrored = MirroredNetwork::new(&model, Mirrors::All);
        g.bench_function(
            format!(
                "forward_shipped_mirrors_all_{}pts_{}x{}",
                shipped.num_points, shipped.image_width, shipped.image_height
            ),
            |b| b.iter(|| mirrored.predict(&input).unwrap()),
        );
        let free = MirroredNetwork::new(&Free, Mirrors::All);
        g.bench_function(
            format!("mirror_overhead_all_{}pts_640x480", shipped.num_points),
            |b| b.iter(|| free.predict(&input).unwrap()),
        );
        // The same with `up_skips` grafted on: what the skips cost.
        let (net, skips) = model.net().clone().graft_up_skips(&shipped).unwrap();
        let model = FakpModel::new(skips, &net, default_device());
        g.bench_function(
            format!(
                "forward_shipped_up_skips_{}pts_{}x{}",
                shipped.num_points, shipped.image_width, shipped.image_height
            ),
            |b| b.iter(|| model.predict(&input).unwrap()),
        );
    }
    // The shipped model (which has a side head) with its side head taken
    // off: against `forward_shipped`, what the head costs a forward; and
    // orient_regions alone on the regions voted from the shipped model.
    {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/fakp-small");
        let model = FakpModel::load(&dir).unwrap();
        let shipped = model.config().clone();
        let input = NetworkInput::from_example(&example(shipped.num_points));
        let mut bare_config = shipped.clone();
        bare_config.side_head = None;
        let mut bare = model.net().clone();
        bare.side = None;
        let bare = FakpModel::new(bare_config, &bare, default_device());
        g.bench_function(
            format!(
                "forward_shipped_without_side_head_{}pts_{}x{}",
                shipped.num_points, shipped.image_width, shipped.image_height
            ),
            |b| b.iter(|| bare.predict(&input).unwrap()),
        );
        let pred = model.predict(&input).unwrap();
        let sides = pred.sides.clone().unwrap();
        let regions = affkp_vote::vote(
            input.points.view(),
            affkp_vote::PointClasses::Probabilities(pred.probabilities.view()),
            pred.offsets.view(),
            &affkp_vote::VoteConfig::default(),
        )
        .unwrap();
        g.bench_function(format!("orient_regions_{}pts", shipped.num_points), |b| {
            b.iter_batched(
                || regions.clone(),
                |mut r| affkp_model::orient_regions(&mut r, input.points.view(), &sides).unwrap(),
                criterion::BatchSize::SmallInput,
            )
        });
    }
    let xyz: Vec<[f32; 3]> = ex
        .points
        .rows()
        .into_iter()
        .map(|r| [r[0], r[1], r[2]])
        .collect();
    g.bench_function("geometry_plan_small", |b| {
        b.iter(|| affkp_model::GeometryPlan::new(&small, std::slice::from_ref(&xyz)))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
