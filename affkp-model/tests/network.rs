//! FAKP-Net: shapes, gradients, training, model folders, the ground-truth
//! stand-in through voting.

mod common;

use affkp_model::burn::module::Module;
use affkp_model::{
    AffordanceNetwork, FakpConfig, FakpModel, FakpNet, GroundTruthNetwork, ModelError,
    NetworkInput, Trainer, default_device, load_model,
};
use affkp_vote::{PointClasses, VoteConfig, vote};
use common::{example, tiny};

fn data<const D: usize>(t: affkp_model::burn::tensor::Tensor<D>) -> Vec<f32> {
    t.into_data().try_to_vec::<f32>().unwrap()
}

#[test]
fn small_config_gives_the_contracts_shapes_and_probabilities_sum_to_one() {
    let c = tiny(512);
    let ex = example(1, 160, 120, 512);
    let net = FakpNet::new(&c, &default_device()).unwrap();
    let model = FakpModel::new(c, &net, default_device());
    let p = model.predict(&NetworkInput::from_example(&ex)).unwrap();
    assert_eq!(p.probabilities.dim(), (512, 7));
    assert_eq!(p.offsets.dim(), (512, 4, 3));
    for row in p.probabilities.rows() {
        assert!((row.sum() - 1.0).abs() < 1e-5);
        assert!(row.iter().all(|&x| (0.0..=1.0).contains(&x)));
    }
}

#[test]
fn paper_config_has_pvn3d_sizes_and_runs_with_fewer_points() {
    let mut c = FakpConfig::paper();
    assert_eq!(c.point_feature_width(), 1792);
    assert_eq!(c.num_points, 12_288);
    assert_eq!(
        c.sa.iter().map(|s| s.out_channels()).collect::<Vec<_>>(),
        vec![96, 256, 512, 1024]
    );
    assert_eq!(affkp_model::feature_map_size(&c), (480, 640));
    c.num_points = 1024;
    let ex = example(2, 640, 480, 1024);
    let net = FakpNet::new(&c, &default_device()).unwrap();
    // ResNet34 + PSP + 3 up stages + PointNet++ + fusion + heads.
    assert!(net.num_params() > 21_000_000, "{}", net.num_params());
    let model = FakpModel::new(c, &net, default_device());
    let p = model.predict(&NetworkInput::from_example(&ex)).unwrap();
    assert_eq!(p.probabilities.dim(), (1024, 7));
    assert_eq!(p.offsets.dim(), (1024, 4, 3));
}

#[test]
fn ablations_build_without_the_other_branch() {
    let ex = example(3, 160, 120, 256);
    for (rgb, geometry) in [(true, false), (false, true)] {
        let mut c = tiny(256);
        c.rgb = rgb;
        c.geometry = geometry;
        let net = FakpNet::new(&c, &default_device()).unwrap();
        assert_eq!(net.rgb.is_some(), rgb);
        assert_eq!(net.geometry.is_some(), geometry);
        assert!(net.fusion.is_none());
        let p = FakpModel::new(c, &net, default_device())
            .predict(&NetworkInput::from_example(&ex))
            .unwrap();
        assert_eq!(p.probabilities.dim(), (256, 7));
    }
    let mut c = tiny(256);
    c.rgb = false;
    c.geometry = false;
    assert!(matches!(
        FakpNet::new(&c, &default_device()),
        Err(ModelError::InvalidConfig(_))
    ));
}

#[test]
fn one_step_changes_every_part() {
    let c = tiny(256);
    let ex = example(4, 160, 120, 256);
    let mut tr = Trainer::new(&c, 7).unwrap();
    let snapshot = |n: &FakpNet| {
        let rgb = n.rgb.as_ref().unwrap();
        let geo = n.geometry.as_ref().unwrap();
        let fus = n.fusion.as_ref().unwrap();
        vec![
            ("rgb.resnet.conv1", data(rgb.resnet.conv1.weight.val())),
            ("rgb.psp", data(rgb.psp[0].conv.weight.val())),
            ("rgb.head", data(rgb.head.weight.val())),
            (
                "geometry.sa0",
                data(geo.sa[0].scales[0].layers[0].linear.weight.val()),
            ),
            (
                "geometry.fp_last",
                data(geo.fp.last().unwrap().layers[0].linear.weight.val()),
            ),
            ("fusion.rgb_local", data(fus.rgb_local.weight.val())),
            ("fusion.geo_local", data(fus.geo_local.weight.val())),
            ("fusion.global", data(fus.global[0].weight.val())),
            ("seg.out", data(n.seg.out.weight.val())),
            ("kp.out", data(n.kp.out.weight.val())),
        ]
    };
    let before = snapshot(tr.net());
    tr.step(&[&ex], 1e-3).unwrap();
    let after = snapshot(tr.net());
    for ((name, b), (_, a)) in before.iter().zip(&after) {
        let changed = b.iter().zip(a).filter(|(x, y)| x != y).count();
        assert!(
            changed > b.len() / 2,
            "{name}: only {changed} of {} weights changed",
            b.len()
        );
    }
}

#[test]
fn training_on_two_examples_lowers_the_loss_clearly() {
    let c = tiny(512);
    let exs = [example(5, 160, 120, 512), example(6, 160, 120, 512)];
    let mut tr = Trainer::new(&c, 11).unwrap();
    let mut losses = Vec::new();
    for k in 0..40 {
        let l = tr.step(&[&exs[k % 2]], 2e-3).unwrap();
        losses.push(l.total);
    }
    let first = (losses[0] + losses[1]) / 2.0;
    let last = losses[36..].iter().sum::<f64>() / 4.0;
    assert!(
        last < first / 3.0,
        "loss {first:.4} -> {last:.4}: {losses:?}"
    );
}

#[test]
fn the_same_seed_gives_the_same_run() {
    let c = tiny(256);
    let ex = example(8, 160, 120, 256);
    let run = || {
        let mut tr = Trainer::new(&c, 3).unwrap();
        (0..3)
            .map(|_| tr.step(&[&ex], 1e-3).unwrap().total)
            .collect::<Vec<_>>()
    };
    assert_eq!(run(), run());
}

#[test]
fn save_and_load_give_bit_identical_predictions() {
    let c = tiny(256);
    let ex = example(9, 160, 120, 256);
    let mut tr = Trainer::new(&c, 5).unwrap();
    tr.step(&[&ex], 1e-3).unwrap();
    let dir = tempfile::tempdir().unwrap();
    tr.save_model(dir.path()).unwrap();
    let input = NetworkInput::from_example(&ex);
    let want = tr.model().predict(&input).unwrap();
    let got = load_model(dir.path()).unwrap().predict(&input).unwrap();
    let d = want
        .probabilities
        .iter()
        .zip(got.probabilities.iter())
        .map(|(a, b)| (a - b).abs())
        .fold(0f32, f32::max);
    let d2 = want
        .offsets
        .iter()
        .zip(got.offsets.iter())
        .map(|(a, b)| (a - b).abs())
        .fold(0f32, f32::max);
    assert_eq!(want, got, "max differences {d} {d2}");
    let cfg = affkp_model::read_config(&dir.path().join("config.json")).unwrap();
    assert_eq!(cfg, c);
}

#[test]
fn trainer_state_resumes_the_same_steps() {
    let c = tiny(256);
    let ex = example(10, 160, 120, 256);
    let mut a = Trainer::new(&c, 2).unwrap();
    a.step(&[&ex], 1e-3).unwrap();
    let dir = tempfile::tempdir().unwrap();
    a.save_state(dir.path()).unwrap();
    let mut b = Trainer::new(&c, 99).unwrap();
    b.load_state(dir.path()).unwrap();
    a.device().seed(4);
    let la = a.step(&[&ex], 1e-3).unwrap();
    b.device().seed(4);
    let lb = b.step(&[&ex], 1e-3).unwrap();
    assert_eq!(la, lb);
    // The second step used the restored Adam moments: a fresh optimiser
    // would have stepped differently (its first step is lr * sign(g)).
    let input = NetworkInput::from_example(&ex);
    assert_eq!(
        a.model().predict(&input).unwrap(),
        b.model().predict(&input).unwrap()
    );
    let mut fresh = Trainer::new(&c, 99).unwrap();
    fresh.load_weights(&dir.path().join("model.bpk")).unwrap();
    fresh.device().seed(4);
    fresh.step(&[&ex], 1e-3).unwrap();
    assert_ne!(
        a.model().predict(&input).unwrap(),
        fresh.model().predict(&input).unwrap()
    );
}

#[test]
fn bad_model_folders_are_clear_errors() {
    let c = tiny(256);
    let tr = Trainer::new(&c, 1).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let err = |p: &std::path::Path| load_model(p).err().expect("must fail").to_string();

    assert!(err(&dir.path().join("nope")).contains("not a model folder"));
    tr.save_model(dir.path()).unwrap();
    let weights = dir.path().join("model.bpk");
    let bytes = std::fs::read(&weights).unwrap();

    // Truncated weights.
    std::fs::write(&weights, &bytes[..bytes.len() / 2]).unwrap();
    assert!(err(dir.path()).contains("model.bpk"), "{}", err(dir.path()));
    // Missing weights.
    std::fs::remove_file(&weights).unwrap();
    assert!(err(dir.path()).contains("no such file"));
    std::fs::write(&weights, &bytes).unwrap();
    assert!(load_model(dir.path()).is_ok());

    // Weights of another config.
    let mut other = c.clone();
    other.seg_head = vec![32, 16];
    std::fs::write(
        dir.path().join("config.json"),
        serde_json::to_string(&other).unwrap(),
    )
    .unwrap();
    let e = err(dir.path());
    assert!(e.contains("another config") && e.contains("seg.mlp"), "{e}");

    // A config of another version, with other fields.
    std::fs::write(
        dir.path().join("config.json"),
        r#"{"version": 2, "layers": 7}"#,
    )
    .unwrap();
    assert!(err(dir.path()).contains("version 2"));
    // Not JSON.
    std::fs::write(dir.path().join("config.json"), "{").unwrap();
    assert!(err(dir.path()).contains("config.json"));
}

#[test]
fn config_round_trips_through_json() {
    for c in [FakpConfig::paper(), FakpConfig::small()] {
        let text = serde_json::to_string(&c).unwrap();
        let back = affkp_model::parse_config(&text, std::path::Path::new("c.json")).unwrap();
        assert_eq!(back, c);
    }
    assert!(FakpConfig::preset("medium").is_err());
}

#[test]
fn ground_truth_network_through_vote_reproduces_the_keypoints() {
    let ex = example(12, 320, 240, 4096);
    let input = NetworkInput::from_example(&ex);
    let p = GroundTruthNetwork::new(ex.sample.clone())
        .predict(&input)
        .unwrap();
    assert_eq!(p.labels(), ex.labels.to_vec());
    let regions = vote(
        input.points.view(),
        PointClasses::Probabilities(p.probabilities.view()),
        p.offsets.view(),
        &VoteConfig::default(),
    )
    .unwrap();
    let mut checked = 0;
    for (k, gt) in ex.sample.regions.iter().enumerate() {
        if ex.region.iter().filter(|&&r| r == k as i32).count() < 40 {
            continue;
        }
        let best = regions
            .iter()
            .filter(|r| r.affordance == gt.affordance)
            .map(|r| {
                (0..4)
                    .map(|j| (r.keypoints.0[j] - gt.keypoints.0[j]).norm())
                    .fold(0.0, f64::max)
            })
            .fold(f64::INFINITY, f64::min);
        assert!(
            best < 1e-4,
            "{:?}: keypoints {best} m from the truth",
            gt.affordance
        );
        checked += 1;
    }
    assert!(checked >= 2, "only {checked} regions checked");
    // Label flips and noise are seeded and change the answer.
    let noisy = GroundTruthNetwork::new(ex.sample.clone())
        .with_offset_noise(0.003, 1)
        .with_label_flips(0.1, 1)
        .predict(&input)
        .unwrap();
    let flipped = noisy
        .labels()
        .iter()
        .zip(ex.labels.iter())
        .filter(|(a, b)| a != b)
        .count();
    assert!((200..=640).contains(&flipped), "{flipped} of 4096 flipped");
    assert_ne!(noisy.offsets, p.offsets);
    assert_eq!(
        noisy,
        GroundTruthNetwork::new(ex.sample.clone())
            .with_offset_noise(0.003, 1)
            .with_label_flips(0.1, 1)
            .predict(&input)
            .unwrap()
    );
}

#[test]
fn inputs_from_a_cloud_and_bad_inputs() {
    use affkp_core::{CloudConfig, PointCloud};
    let ex = example(13, 160, 120, 256);
    let s = &ex.sample;
    let cloud = PointCloud::from_depth(
        &s.depth,
        Some(&s.rgb),
        &s.camera,
        &CloudConfig {
            num_points: Some(300),
            min_valid: 50,
            ..CloudConfig::default()
        },
    )
    .unwrap();
    let input = NetworkInput::from_cloud(&cloud, &s.rgb).unwrap();
    assert_eq!(input.len(), 300);
    assert!(input.colors.iter().all(|&c| (0.0..=1.0).contains(&c)));
    let bare = PointCloud::new(cloud.points().to_vec());
    assert!(matches!(
        NetworkInput::from_cloud(&bare, &s.rgb),
        Err(ModelError::MissingPixels)
    ));
    let mut bad = input.clone();
    bad.points[[7, 1]] = f32::NAN;
    assert!(matches!(
        bad.validate(),
        Err(ModelError::NonFinite { row: 7, .. })
    ));
    let mut bad = input.clone();
    bad.pixels[[3, 0]] = 10_000;
    assert!(matches!(
        bad.validate(),
        Err(ModelError::PixelOutOfImage { index: 3, .. })
    ));
}

#[test]
fn offset_scale_multiplies_the_keypoint_head_and_nothing_else() {
    let mut c = tiny(256);
    c.offset_scale_m = None;
    let ex = example(12, 160, 120, 256);
    let input = NetworkInput::from_example(&ex);
    let mut net = FakpNet::new(&c, &default_device()).unwrap();
    let raw = FakpModel::new(c.clone(), &net, default_device())
        .predict(&input)
        .unwrap();
    net.offset_scale_m = Some(0.25);
    let mut scaled_config = c.clone();
    scaled_config.offset_scale_m = Some(0.25);
    let scaled = FakpModel::new(scaled_config, &net, default_device())
        .predict(&input)
        .unwrap();
    assert_eq!(scaled.probabilities, raw.probabilities);
    // x 0.25 is exact in binary floating point.
    assert_eq!(scaled.offsets, raw.offsets.mapv(|v| v * 0.25));
    assert!(raw.offsets.iter().any(|&v| v != 0.0));
}

#[test]
fn offset_scale_is_validated_and_absent_in_old_configs_means_metres() {
    let small = FakpConfig::small();
    assert_eq!(
        small.offset_scale_m,
        Some(affkp_model::SMALL_OFFSET_SCALE_M)
    );
    for bad in [0.0, -0.05, f32::NAN, f32::INFINITY] {
        let mut c = small.clone();
        c.offset_scale_m = Some(bad);
        let e = c.validate().unwrap_err().to_string();
        assert!(e.contains("offset_scale_m"), "{e}");
    }
    // A config written before the field existed (the RGB-only ablation model
    // in models/) reads as raw metres.
    let mut v = serde_json::to_value(&small).unwrap();
    for field in [
        "offset_scale_m",
        "normalize_xyz",
        "fp_rel_xyz",
        "shuffle_points",
        "class_logit_bias",
    ] {
        v.as_object_mut().unwrap().remove(field);
    }
    let old = affkp_model::parse_config(&v.to_string(), std::path::Path::new("c.json")).unwrap();
    assert_eq!(old.offset_scale_m, None);
    assert_eq!((old.normalize_xyz, old.fp_rel_xyz), (None, None));
    assert_eq!(old.class_logit_bias, None);
    assert_eq!(FakpConfig::paper().offset_scale_m, None);
    assert_eq!(FakpConfig::paper().fp_rel_xyz, None);
    assert_eq!(small.fp_rel_xyz, Some(true));
    assert_eq!(old.shuffle_points, None);
    assert_eq!(small.shuffle_points, Some(true));
    assert_eq!(FakpConfig::paper().shuffle_points, Some(true));
}

#[test]
fn class_logit_bias_reweights_the_probabilities_by_its_exponentials_at_inference() {
    let c = tiny(256);
    let ex = example(4, 160, 120, 256);
    let net = FakpNet::new(&c, &default_device()).unwrap();
    let input = NetworkInput::from_example(&ex);
    let plain = FakpModel::new(c.clone(), &net, default_device())
        .predict(&input)
        .unwrap();
    let bias = [2f32.ln(), 0.0, 0.0, 0.0, 0.0, 0.0, -1.0];
    let mut shifted_config = c.clone();
    shifted_config.class_logit_bias = Some(bias.to_vec());
    let shifted = FakpModel::new(shifted_config, &net, default_device())
        .predict(&input)
        .unwrap();
    // softmax(z + b)_c = p_c e^{b_c} / sum_k p_k e^{b_k}.
    for (p, q) in plain
        .probabilities
        .rows()
        .into_iter()
        .zip(shifted.probabilities.rows())
    {
        let z: f32 = p.iter().zip(&bias).map(|(x, b)| x * b.exp()).sum();
        for k in 0..7 {
            let want = p[k] * bias[k].exp() / z;
            assert!((q[k] - want).abs() < 1e-5, "{} vs {want}", q[k]);
        }
    }
    // Offsets are untouched.
    assert_eq!(plain.offsets, shifted.offsets);
    // Validated: seven finite numbers.
    for bad in [vec![0.0; 6], vec![0.0, 0.0, 0.0, f32::NAN, 0.0, 0.0, 0.0]] {
        let mut b = c.clone();
        b.class_logit_bias = Some(bad);
        let e = b.validate().unwrap_err().to_string();
        assert!(e.contains("class_logit_bias"), "{e}");
    }
    assert_eq!(FakpConfig::small().class_logit_bias, None);
}

/// `example` with every region's keypoints stored in the other order its
/// symmetry allows (both pairs where it allows both), targets to match.
fn stored_the_other_way(ex: &affkp_data::TrainingExample) -> affkp_data::TrainingExample {
    let mut out = ex.clone();
    let swaps: Vec<(bool, bool)> = out
        .sample
        .regions
        .iter()
        .map(|g| *g.symmetry.orderings().last().unwrap())
        .collect();
    for (g, &(a, b)) in out.sample.regions.iter_mut().zip(&swaps) {
        g.truth.keypoints = g.truth.keypoints.swapped(a, b);
    }
    for i in 0..out.region.len() {
        let Ok(r) = usize::try_from(out.region[i]) else {
            continue;
        };
        let (a, b) = swaps[r];
        let row: Vec<f32> = out
            .offsets
            .slice(ndarray::s![i, .., ..])
            .iter()
            .copied()
            .collect();
        let src = [
            usize::from(a),
            usize::from(!a),
            2 + usize::from(b),
            2 + usize::from(!b),
        ];
        for (j, &s) in src.iter().enumerate() {
            for c in 0..3 {
                out.offsets[[i, j, c]] = row[s * 3 + c];
            }
        }
    }
    out
}

#[test]
fn best_ordering_makes_the_keypoint_loss_blind_to_the_stored_order_of_symmetric_pairs() {
    use affkp_model::{LossConfig, OffsetSymmetry};
    let c = tiny(512);
    let ex = example(5, 160, 120, 512);
    let swappable = ex
        .sample
        .regions
        .iter()
        .filter(|g| g.symmetry.orderings().len() > 1)
        .count();
    assert!(
        swappable > 0,
        "the scene needs a region whose pairs may swap"
    );
    let other = stored_the_other_way(&ex);
    assert_ne!(ex.offsets, other.offsets);
    // The reordered targets still point from each point to its region's
    // (reordered) keypoints.
    for i in 0..other.region.len() {
        let Ok(r) = usize::try_from(other.region[i]) else {
            continue;
        };
        for (j, kp) in other.sample.regions[r].keypoints.0.iter().enumerate() {
            for c in 0..3 {
                let v = f64::from(other.points[[i, c]] + other.offsets[[i, j, c]]);
                assert!((v - kp[c]).abs() < 1e-5, "point {i} keypoint {j}");
            }
        }
    }
    let mut tr = Trainer::new(&c, 4).unwrap();
    for _ in 0..3 {
        tr.step(&[&ex], 2e-3).unwrap();
    }
    let with = |s| {
        let t = Trainer::from_net(
            c.clone(),
            tr.net().clone(),
            tr.device().clone(),
            affkp_model::DEFAULT_CLIP_NORM,
        )
        .with_loss(LossConfig {
            offset_symmetry: s,
            ..LossConfig::default()
        });
        (t.loss(&[&ex]).unwrap(), t.loss(&[&other]).unwrap())
    };
    let (fixed, fixed_other) = with(OffsetSymmetry::Fixed);
    let (best, best_other) = with(OffsetSymmetry::BestOrdering);
    // The stored order matters to the paper's loss, not to the aligned one.
    assert!((fixed.keypoints - fixed_other.keypoints).abs() > 1e-6);
    assert_eq!(best.keypoints, best_other.keypoints);
    // Aligning can only lower it, and the semantic term is untouched.
    assert!(best.keypoints <= fixed.keypoints.min(fixed_other.keypoints) + 1e-7);
    assert_eq!(best.semantic, fixed.semantic);
}

/// A mixed network takes one output from each of its two networks: the
/// labels of one and the offsets of the other, and the reverse.
#[test]
fn a_mixed_network_borrows_one_output() {
    use affkp_model::{Borrowed, MixedNetwork};
    let ex = example(14, 160, 120, 512);
    let input = NetworkInput::from_example(&ex);
    let exact = GroundTruthNetwork::new(ex.sample.clone());
    let noisy = GroundTruthNetwork::new(ex.sample.clone())
        .with_offset_noise(0.01, 2)
        .with_label_flips(0.3, 2);
    let (e, n) = (
        exact.predict(&input).unwrap(),
        noisy.predict(&input).unwrap(),
    );
    assert!(e.probabilities != n.probabilities && e.offsets != n.offsets);
    let labels = MixedNetwork::new(&noisy, &exact, Borrowed::Labels)
        .predict(&input)
        .unwrap();
    assert_eq!(labels.probabilities, e.probabilities);
    assert_eq!(labels.offsets, n.offsets);
    let offsets = MixedNetwork::new(&noisy, &exact, Borrowed::Offsets);
    let p = offsets.predict(&input).unwrap();
    assert_eq!(p.probabilities, n.probabilities);
    assert_eq!(p.offsets, e.offsets);
    assert!(offsets.name().contains("offsets"), "{}", offsets.name());
}

#[test]
fn grafting_fp_rel_xyz_keeps_the_outputs_and_the_new_inputs_learn() {
    let mut c = tiny(256);
    c.fp_rel_xyz = None;
    let ex = example(12, 160, 120, 256);
    let input = NetworkInput::from_example(&ex);
    // A trained-looking network: one step away from its initial weights.
    let mut tr = Trainer::new(&c, 3).unwrap();
    tr.step(&[&ex], 1e-3).unwrap();
    let net = tr.net().valid();
    let before = FakpModel::new(c.clone(), &net, default_device())
        .predict(&input)
        .unwrap();
    let (grafted, wide) = net.clone().graft_fp_rel_xyz(&c).unwrap();
    assert_eq!(wide.fp_rel_xyz, Some(true));
    let mut expect = c.clone();
    expect.fp_rel_xyz = Some(true);
    assert_eq!(wide, expect);
    // Each FP layer's first weight gained 9 zero rows at the end; the rows
    // before them are the old ones.
    let (old_geo, new_geo) = (
        net.geometry.as_ref().unwrap(),
        grafted.geometry.as_ref().unwrap(),
    );
    for (o, n) in old_geo.fp.iter().zip(&new_geo.fp) {
        let (ow, nw) = (
            o.layers[0].linear.weight.val(),
            n.layers[0].linear.weight.val(),
        );
        let ([oi, oo], [ni, no]) = (ow.dims(), nw.dims());
        assert_eq!((ni, no), (oi + 9, oo));
        let (ow, nw) = (data(ow), data(nw));
        assert_eq!(&nw[..oi * oo], &ow[..]);
        assert!(nw[oi * oo..].iter().all(|&v| v == 0.0));
    }
    // The widened network, run with the offsets as inputs, predicts what
    // the old one did (zero weights times the offsets add exact zeros).
    let after = FakpModel::new(wide.clone(), &grafted, default_device())
        .predict(&input)
        .unwrap();
    let close = |a: &ndarray::ArrayViewD<f32>, b: &ndarray::ArrayViewD<f32>| {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f32::max)
    };
    assert!(
        close(
            &after.probabilities.view().into_dyn(),
            &before.probabilities.view().into_dyn()
        ) < 1e-6
    );
    assert!(
        close(
            &after.offsets.view().into_dyn(),
            &before.offsets.view().into_dyn()
        ) < 1e-6
    );
    // The new rows learn: one training step makes them non-zero.
    let device = default_device().autodiff();
    let (g, wide) = FakpNet::new(&c, &device)
        .unwrap()
        .graft_fp_rel_xyz(&c)
        .unwrap();
    let mut tr = Trainer::from_net(wide, g, device, affkp_model::DEFAULT_CLIP_NORM);
    tr.step(&[&ex], 1e-3).unwrap();
    let geo = tr.net().geometry.as_ref().unwrap();
    for fp in &geo.fp {
        let w = fp.layers[0].linear.weight.val();
        let [i, o] = w.dims();
        let w = data(w);
        let moved = w[(i - 9) * o..].iter().filter(|&&v| v != 0.0).count();
        assert!(
            moved > 9 * o / 2,
            "only {moved} of {} new weights moved",
            9 * o
        );
    }
    // Grafting twice, or a network without the geometry branch, is refused.
    let mut expect_wide = c.clone();
    expect_wide.fp_rel_xyz = Some(true);
    assert!(matches!(
        grafted.graft_fp_rel_xyz(&expect_wide),
        Err(ModelError::InvalidConfig(_))
    ));
    let mut rgb_only = c.clone();
    rgb_only.geometry = false;
    let n = FakpNet::new(&rgb_only, &default_device()).unwrap();
    assert!(matches!(
        n.graft_fp_rel_xyz(&rgb_only),
        Err(ModelError::InvalidConfig(_))
    ));
}

#[test]
fn grafting_up_skips_keeps_the_outputs_and_the_skips_learn() {
    let c = tiny(256);
    assert_eq!(c.up_skips, None);
    let ex = example(12, 160, 120, 256);
    let input = NetworkInput::from_example(&ex);
    let mut tr = Trainer::new(&c, 3).unwrap();
    tr.step(&[&ex], 1e-3).unwrap();
    let net = tr.net().valid();
    let before = FakpModel::new(c.clone(), &net, default_device())
        .predict(&input)
        .unwrap();
    let (grafted, wide) = net.clone().graft_up_skips(&c).unwrap();
    let mut expect = c.clone();
    expect.up_skips = Some(true);
    assert_eq!(wide, expect);
    // Stage 0 (stride 8 -> 4) gains layer 1's 16 channels, stage 1
    // (4 -> 2) the stem's 16, all zero; the old inputs keep their weights.
    let (old, new) = (
        &net.rgb.as_ref().unwrap().up,
        &grafted.rgb.as_ref().unwrap().up,
    );
    assert_eq!(old.len(), 2);
    for (k, (o, n)) in old.iter().zip(new).enumerate() {
        let (ow, nw) = (o.conv.weight.val(), n.conv.weight.val());
        let ([oo, oi, kh, kw], [no, ni, ..]) = (ow.dims(), nw.dims());
        let extra = [c.resnet_widths[0], c.resnet_stem][k];
        assert_eq!((no, ni), (oo, oi + extra));
        assert_eq!(wide.up_skip_channels(k), extra);
        let (ow, nw) = (data(ow), data(nw));
        let per = kh * kw;
        for out in 0..oo {
            let (orow, nrow) = (
                &ow[out * oi * per..][..oi * per],
                &nw[out * ni * per..][..ni * per],
            );
            assert_eq!(&nrow[..oi * per], orow);
            assert!(nrow[oi * per..].iter().all(|&v| v == 0.0));
        }
    }
    // The widened network predicts what the old one did.
    let after = FakpModel::new(wide.clone(), &grafted, default_device())
        .predict(&input)
        .unwrap();
    let gap = |a: &[f32], b: &[f32]| {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f32::max)
    };
    assert!(
        gap(
            after.probabilities.as_slice().unwrap(),
            before.probabilities.as_slice().unwrap()
        ) < 1e-6
    );
    assert!(
        gap(
            after.offsets.as_slice().unwrap(),
            before.offsets.as_slice().unwrap()
        ) < 1e-6
    );
    // The skip inputs learn: one step moves most of their weights.
    let device = default_device().autodiff();
    let (g, wide) = FakpNet::new(&c, &device)
        .unwrap()
        .graft_up_skips(&c)
        .unwrap();
    let mut tr = Trainer::from_net(wide.clone(), g, device, affkp_model::DEFAULT_CLIP_NORM);
    tr.step(&[&ex], 1e-3).unwrap();
    for (k, st) in tr.net().rgb.as_ref().unwrap().up.iter().enumerate() {
        let w = st.conv.weight.val();
        let [o, i, kh, kw] = w.dims();
        let extra = wide.up_skip_channels(k);
        let w = data(w);
        let (mut moved, mut total) = (0, 0);
        for out in 0..o {
            let row = &w[out * i * kh * kw..][..i * kh * kw];
            moved += row[(i - extra) * kh * kw..]
                .iter()
                .filter(|&&v| v != 0.0)
                .count();
            total += extra * kh * kw;
        }
        assert!(
            moved > total / 2,
            "stage {k}: {moved} of {total} skip weights moved"
        );
    }
    // A network built with the skips, at an input size not divisible by 8
    // (the skips are resampled onto the upsampled grid), and with three
    // stages (the image itself joins the last) runs and gives probabilities.
    for (w, h, stages) in [(100, 76, 2), (64, 48, 3)] {
        let mut s = wide.clone();
        s.image_width = w;
        s.image_height = h;
        s.up_channels = vec![16; stages];
        assert_eq!(s.up_skip_channels(2), 3);
        let net = FakpNet::new(&s, &default_device()).unwrap();
        let p = FakpModel::new(s.clone(), &net, default_device())
            .predict(&input)
            .unwrap();
        for row in p.probabilities.rows() {
            assert!((row.sum() - 1.0).abs() < 1e-4);
        }
    }
    // Grafting twice, or without the RGB branch, is refused.
    assert!(matches!(
        grafted.graft_up_skips(&expect),
        Err(ModelError::InvalidConfig(_))
    ));
    let mut geo_only = c.clone();
    geo_only.rgb = false;
    let n = FakpNet::new(&geo_only, &default_device()).unwrap();
    assert!(matches!(
        n.graft_up_skips(&geo_only),
        Err(ModelError::InvalidConfig(_))
    ));
    geo_only.up_skips = Some(true);
    assert!(geo_only.validate().is_err());
}

#[test]
fn heads_on_the_fused_feature_match_the_materialised_feature() {
    use affkp_model::burn::nn::LinearConfig;
    use affkp_model::burn::tensor::{Distribution, Tensor};
    use affkp_model::{Fused, Head, SharedMlp};
    let dev = default_device();
    let c = FakpConfig::small();
    let net = FakpNet::new(&c, &dev).unwrap();
    // Two samples of five points, each sample with its own global row,
    // through both of the small config's heads and a head without hidden
    // layers (the output layer is then the split one).
    let global = c.fusion_global.last().copied().unwrap();
    let local = c.point_feature_width() - global;
    let (b, n) = (2, 5);
    let f = Fused {
        local: Tensor::<2>::random([b * n, local], Distribution::Normal(0.0, 1.0), &dev),
        global: Some(Tensor::<2>::random(
            [b, global],
            Distribution::Normal(0.0, 1.0),
            &dev,
        )),
        b,
        n,
    };
    let full = f.materialise();
    assert_eq!(full.dims(), [b * n, c.point_feature_width()]);
    // The materialised rows: point i of sample s ends with global row s.
    let (fv, gv) = (data(full.clone()), data(f.global.clone().unwrap()));
    let width = c.point_feature_width();
    for s in 0..b {
        for i in 0..n {
            let row = &fv[(s * n + i) * width..(s * n + i + 1) * width];
            assert_eq!(&row[local..], &gv[s * global..(s + 1) * global]);
        }
    }
    let bare = Head {
        mlp: SharedMlp { layers: vec![] },
        out: LinearConfig::new(width, 12).init(&dev),
    };
    for head in [&net.seg, &net.kp, &bare] {
        let split = data(head.forward_fused(&f));
        let direct = data(head.forward(full.clone()));
        assert_eq!(split.len(), direct.len());
        for (a, d) in split.iter().zip(&direct) {
            assert!((a - d).abs() <= 1e-4 * (1.0 + d.abs()), "{a} vs {d}");
        }
    }
    // Without a global part the fused feature is its local columns.
    let plain = Fused::local(full.clone(), b, n);
    assert_eq!(data(plain.materialise()), fv);
    assert_eq!(
        data(net.kp.forward_fused(&plain)),
        data(net.kp.forward(full))
    );
}

#[test]
fn a_grafted_side_head_keeps_the_other_outputs_and_learns_the_sides() {
    let c = tiny(512);
    assert_eq!(c.side_head, None);
    let exs = [example(5, 160, 120, 512), example(6, 160, 120, 512)];
    let input = NetworkInput::from_example(&exs[0]);
    let mut tr = Trainer::new(&c, 5).unwrap();
    tr.step(&[&exs[0]], 1e-3).unwrap();
    assert_eq!(
        tr.loss(&[&exs[0]]).unwrap().sides,
        0.0,
        "no head, no side loss"
    );
    let dev = tr.device().clone();
    let before = FakpModel::new(c.clone(), tr.net(), default_device())
        .predict(&input)
        .unwrap();
    assert!(before.sides.is_none());
    let (grafted, wide) = tr.net().clone().graft_side_head(&c, &[32], &dev).unwrap();
    assert_eq!(wide.side_head, Some(vec![32]));
    let mut after = FakpModel::new(wide.clone(), &grafted, default_device())
        .predict(&input)
        .unwrap();
    // The head adds outputs and changes none: the trunk and the other
    // heads are the same weights.
    let sides = after.sides.take().unwrap();
    assert_eq!(after, before);
    assert_eq!(sides.dim(), (512, 2));
    assert!(sides.iter().all(|p| (0.0..=1.0).contains(p)));
    // Grafting twice is refused, as is a zero width.
    assert!(grafted.clone().graft_side_head(&wide, &[8], &dev).is_err());
    assert!(tr.net().clone().graft_side_head(&c, &[0], &dev).is_err());
    // The side loss falls clearly when the network trains with it.
    let mut tr = Trainer::from_net(wide.clone(), grafted, dev, 10.0);
    let mut side = Vec::new();
    for k in 0..40 {
        side.push(tr.step(&[&exs[k % 2]], 2e-3).unwrap().sides);
    }
    let first = (side[0] + side[1]) / 2.0;
    let last = side[36..].iter().sum::<f64>() / 4.0;
    assert!(
        first > 0.3 && last < first / 2.0,
        "side loss {first:.4} -> {last:.4}: {side:?}"
    );
    // A model folder with a side head loads with it, bit for bit.
    let dir = tempfile::tempdir().unwrap();
    tr.save_model(dir.path()).unwrap();
    let saved = tr.model().predict_raw(&input).unwrap();
    let loaded = FakpModel::load(dir.path()).unwrap();
    assert_eq!(loaded.config().side_head, Some(vec![32]));
    assert_eq!(loaded.predict_raw(&input).unwrap(), saved);
    // predict keeps the offsets and the sides (side_decoding unset:
    // orient after voting); `raw` drops the sides; `near-far` names the
    // pairs by the sides.
    assert_eq!(loaded.predict(&input).unwrap(), saved);
    let mut raw = wide.clone();
    raw.side_decoding = Some(affkp_model::SideDecoding::Raw);
    let plain = FakpModel::new(raw, tr.net(), default_device());
    let p = plain.predict(&input).unwrap();
    assert!(p.sides.is_none());
    assert_eq!(p.offsets, saved.offsets);
    let mut nf = wide.clone();
    nf.side_decoding = Some(affkp_model::SideDecoding::NearFar);
    let named = FakpModel::new(nf, tr.net(), default_device())
        .predict(&input)
        .unwrap();
    let mut want = saved.clone();
    affkp_model::name_pairs(&mut want, saved.sides.as_ref().unwrap()).unwrap();
    assert_eq!(named, want);
    // Configs written before the fields have no side head.
    let mut v = serde_json::to_value(&wide).unwrap();
    for f in ["side_head", "side_decoding"] {
        v.as_object_mut().unwrap().remove(f);
    }
    let old = affkp_model::parse_config(&v.to_string(), std::path::Path::new("c.json")).unwrap();
    assert_eq!((old.side_head, old.side_decoding), (None, None));
    let mut bad = wide;
    bad.side_head = Some(vec![16, 0]);
    assert!(
        bad.validate()
            .unwrap_err()
            .to_string()
            .contains("side_head")
    );
}

#[test]
fn near_far_training_reorders_the_targets_of_sided_pairs_only() {
    let mut c = tiny(512);
    c.side_head = Some(vec![16]);
    let ex = example(5, 160, 120, 512);
    let has_sided = ex.labels.iter().any(|&l| {
        affkp_core::Affordance::from_id(l)
            .map(|a| affkp_model::sided_pairs(a).contains(&true))
            .unwrap_or(false)
    });
    assert!(
        has_sided,
        "the example has grasp / cut / scoop / pound / wrap points"
    );
    let tr = Trainer::new(&c, 9).unwrap();
    let named = tr.loss(&[&ex]).unwrap();
    let mut nf = c.clone();
    nf.side_decoding = Some(affkp_model::SideDecoding::NearFar);
    let tr_nf = Trainer::from_net(nf, tr.net().clone(), tr.device().clone(), 10.0);
    let near_far = tr_nf.loss(&[&ex]).unwrap();
    // Same network, same side loss and semantic loss; the keypoint loss
    // differs because the targets of sided pairs were put near / far.
    assert_eq!(named.semantic, near_far.semantic);
    assert_eq!(named.sides, near_far.sides);
    assert_ne!(named.keypoints, near_far.keypoints);
    // An example whose regions are all contain (no sided pair): the same.
    let mut only_contain = ex.clone();
    for (l, r) in only_contain
        .labels
        .iter_mut()
        .zip(only_contain.region.iter_mut())
    {
        if *l != affkp_core::Affordance::Contain.id() {
            *l = 0;
            *r = -1;
        }
    }
    only_contain
        .offsets
        .outer_iter_mut()
        .zip(&only_contain.region)
        .for_each(|(mut o, &r)| {
            if r < 0 {
                o.fill(0.0);
            }
        });
    let a = tr.loss(&[&only_contain]).unwrap();
    let b = tr_nf.loss(&[&only_contain]).unwrap();
    assert_eq!(a.keypoints, b.keypoints);
}

#[test]
fn training_the_side_head_alone_keeps_every_other_weight() {
    let mut c = tiny(256);
    let ex = example(5, 160, 120, 256);
    assert!(
        Trainer::new(&c, 1).unwrap().with_side_head_only().is_err(),
        "no side head"
    );
    c.side_head = Some(vec![16]);
    let mut tr = Trainer::new(&c, 2).unwrap().with_side_head_only().unwrap();
    let weights = |net: &FakpNet| {
        (
            data(net.kp.out.weight.val()),
            data(net.seg.out.weight.val()),
            data(net.side.as_ref().unwrap().out.weight.val()),
            data(net.fusion.as_ref().unwrap().global[0].weight.val()),
        )
    };
    let before = weights(tr.net());
    let mut side = Vec::new();
    for _ in 0..15 {
        side.push(tr.step(&[&ex], 3e-3).unwrap().sides);
    }
    let after = weights(tr.net());
    assert_eq!(after.0, before.0, "the keypoint head is kept");
    assert_eq!(after.1, before.1, "the segmentation head is kept");
    assert_eq!(after.3, before.3, "the trunk is kept");
    assert_ne!(after.2, before.2, "the side head trains");
    assert!(side[14] < side[0], "the side loss falls: {side:?}");
}
