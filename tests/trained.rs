//! The pipeline with a network: the ground-truth stand-in through
//! `affkp::pipeline::detect` reproduces the truth, and the shipped model
//! loads and finds regions on scenes it never saw.

use affkp::data::{Scene, SceneConfig, ToolCategory};
use affkp::metrics::{GtImage, PckRule, PredImage, evaluate_keypoints};
use affkp::model::{FakpModel, GroundTruthNetwork};
use affkp::pipeline::{DetectConfig, detect, draw_overlay, labelled_cloud};

fn scene(seed: u64) -> affkp::data::Sample {
    let config = SceneConfig {
        categories: vec![
            ToolCategory::Knife,
            ToolCategory::Mug,
            ToolCategory::Bowl,
            ToolCategory::Hammer,
        ],
        min_tools: 2,
        max_tools: 3,
        ..SceneConfig::default()
    };
    Scene::random(&config, seed)
        .unwrap()
        .render(&config.noise, seed)
}

/// PCK@0.3 (mean rule, percent) of the regions of `sample` seen by at
/// least 1000 pixels, for detections by the ground-truth network.
fn ground_truth_pck(seed: u64, noise_m: f64) -> (f64, usize) {
    let sample = scene(seed);
    let net = GroundTruthNetwork::new(sample.clone()).with_offset_noise(noise_m, seed);
    let config = DetectConfig {
        num_points: 12_288,
        ..DetectConfig::default()
    };
    let d = detect(&net, &sample.rgb, &sample.depth, &sample.camera, &config).unwrap();
    let gt = vec![GtImage {
        name: "s".into(),
        regions: sample
            .regions
            .iter()
            .filter(|r| r.points >= 1000)
            .map(|r| r.truth.clone())
            .collect(),
    }];
    let n = gt[0].regions.len();
    let pred = vec![PredImage {
        name: "s".into(),
        regions: d.regions.clone(),
    }];
    let eval = evaluate_keypoints(&gt, &pred).unwrap();
    let correct: f64 = affkp::Affordance::FOREGROUND
        .iter()
        .filter_map(|&a| {
            eval.class(a)
                .map(|c| c.pck(0.3, PckRule::Mean).unwrap_or(0.0) * c.gt_regions as f64)
        })
        .sum();
    (100.0 * correct / n.max(1) as f64, n)
}

#[test]
fn ground_truth_network_through_the_pipeline_reproduces_the_truth() {
    let mut regions = 0;
    for seed in [101, 102, 103] {
        let (pck, n) = ground_truth_pck(seed, 0.0);
        assert_eq!(pck, 100.0, "seed {seed}: PCK@0.3 {pck} over {n} regions");
        regions += n;
    }
    assert!(regions >= 6, "{regions} regions checked");
    // With 3 mm of offset noise per component (measured: 100 % on these
    // scenes; the mean shift averages the noise away).
    for seed in [101, 102, 103] {
        let (pck, _) = ground_truth_pck(seed, 0.003);
        assert!(pck >= 90.0, "seed {seed}: PCK@0.3 {pck} with 3 mm noise");
    }
}

#[test]
fn the_shipped_model_loads_and_finds_regions_on_fresh_scenes() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/fakp-small");
    let model = FakpModel::load(&dir).unwrap();
    let config = DetectConfig {
        num_points: model.config().num_points,
        ..DetectConfig::default()
    };
    let mut found = 0;
    for seed in [90_001, 90_002] {
        let sample = scene(seed);
        let d = detect(&model, &sample.rgb, &sample.depth, &sample.camera, &config).unwrap();
        for row in d.prediction.probabilities.rows() {
            assert!((row.sum() - 1.0).abs() < 1e-4);
        }
        found += d.regions.len();
        // Every region carries finite keypoints near the table (0.3 .. 2 m away).
        for r in &d.regions {
            assert!(
                r.keypoints.0.iter().all(|k| k.z > 0.3 && k.z < 2.0),
                "{r:?}"
            );
        }
        let labels = d.label_image().unwrap();
        let overlay = draw_overlay(&sample.rgb, &labels, &d.regions, &d.frames, &sample.camera);
        assert_eq!(overlay.size(), sample.rgb.size());
        assert_ne!(overlay, sample.rgb);
        let cloud = labelled_cloud(&d).unwrap();
        assert_eq!(cloud.len(), d.cloud.len() + 28 * d.regions.len());
    }
    assert!(found >= 2, "{found} regions on two scenes");
}

#[test]
fn the_rgb_only_baseline_loads_without_a_geometry_branch_and_finds_regions() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/fakp-small-rgb");
    let model = FakpModel::load(&dir).unwrap();
    assert!(model.config().rgb && !model.config().geometry);
    let config = DetectConfig {
        num_points: model.config().num_points,
        ..DetectConfig::default()
    };
    let sample = scene(90_003);
    let d = detect(&model, &sample.rgb, &sample.depth, &sample.camera, &config).unwrap();
    for row in d.prediction.probabilities.rows() {
        assert!((row.sum() - 1.0).abs() < 1e-4);
    }
    assert!(!d.regions.is_empty(), "no region on a fresh scene");
    for r in &d.regions {
        assert!(
            r.keypoints.0.iter().all(|k| k.z > 0.3 && k.z < 2.0),
            "{r:?}"
        );
    }
}

/// The shipped model on three times its points, in chunks of its own: the
/// answers are those of the model run alone on each chunk, stitched back,
/// and the regions are voted on the whole cloud with the folder's voting
/// parameters.
#[test]
fn the_shipped_model_runs_on_more_points_in_chunks_of_its_own() {
    use affkp::model::{AffordanceNetwork, ChunkedNetwork, NetworkInput};
    use affkp::pipeline::model_vote_config;
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/fakp-small");
    let model = FakpModel::load(&dir).unwrap();
    let n = model.config().num_points;
    let config = DetectConfig {
        num_points: 3 * n,
        seed: 5,
        vote: model_vote_config(&dir).unwrap(),
        chunk_points: Some(n),
        ..DetectConfig::default()
    };
    let sample = scene(90_004);
    let d = detect(&model, &sample.rgb, &sample.depth, &sample.camera, &config).unwrap();
    assert_eq!(d.prediction.probabilities.nrows(), 3 * n);
    // The same answer from the chunks by hand: the second chunk alone.
    let chunker = ChunkedNetwork::new(&model, n, 5).unwrap();
    let chunks = chunker.chunks(3 * n);
    assert_eq!(chunks.len(), 3);
    let part = &chunks[1];
    let sub = NetworkInput {
        rgb: d.input.rgb.clone(),
        points: d.input.points.select(affkp::ndarray::Axis(0), part),
        normals: d.input.normals.select(affkp::ndarray::Axis(0), part),
        colors: d.input.colors.select(affkp::ndarray::Axis(0), part),
        pixels: d.input.pixels.select(affkp::ndarray::Axis(0), part),
    };
    let alone = model.predict(&sub).unwrap();
    for (k, &i) in part.iter().enumerate() {
        for c in 0..7 {
            assert_eq!(
                d.prediction.probabilities[[i, c]],
                alone.probabilities[[k, c]]
            );
        }
    }
    assert!(!d.regions.is_empty(), "no region on a fresh scene");
    for r in &d.regions {
        assert!(r.points >= config.vote.min_points, "{r:?}");
    }
}

#[test]
fn detect_with_mirrors_averages_the_model_over_the_views() {
    use affkp::model::{AffordanceNetwork, MirroredNetwork, Mirrors};
    use affkp::pipeline::model_vote_config;
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/fakp-small");
    let model = FakpModel::load(&dir).unwrap();
    let config = DetectConfig {
        num_points: model.config().num_points,
        seed: 3,
        vote: model_vote_config(&dir).unwrap(),
        mirrors: Some(Mirrors::LeftRight),
        ..DetectConfig::default()
    };
    let sample = scene(90_005);
    let d = detect(&model, &sample.rgb, &sample.depth, &sample.camera, &config).unwrap();
    let by_hand = MirroredNetwork::new(&model, Mirrors::LeftRight)
        .predict(&d.input)
        .unwrap();
    assert_eq!(d.prediction, by_hand);
    // The mirrored view is a second, different look: the average is not
    // the plain answer.
    assert_ne!(d.prediction, model.predict(&d.input).unwrap());
    assert!(!d.regions.is_empty(), "no region on a fresh scene");
}
