//! Training examples: labels, instances and offsets agree with the sample,
//! before and after augmentation.

use affkp_core::{CloudConfig, CoreError};
use affkp_data::{Augment, DataError, ExampleConfig, SceneConfig, generate, training_example};
use proptest::prelude::*;

fn config(augment: Augment) -> ExampleConfig {
    ExampleConfig {
        cloud: CloudConfig {
            num_points: None,
            min_valid: 100,
            ..CloudConfig::default()
        },
        augment,
        foreground_share: None,
    }
}

fn check(seed: u64, augment: Augment) -> Result<(), TestCaseError> {
    let sample = generate(&SceneConfig::with_size(96, 72).unwrap(), seed).unwrap();
    let ex = training_example(&sample, &config(augment), seed).unwrap();
    let s = &ex.sample;
    // Every valid pixel becomes a point.
    let valid: Vec<(usize, usize)> = (0..s.depth.height())
        .flat_map(|v| (0..s.depth.width()).map(move |u| (u, v)))
        .filter(|&(u, v)| s.depth.get(u, v).is_some_and(|z| z > 0 && z <= 2000))
        .collect();
    let n = valid.len();
    prop_assert_eq!(ex.points.dim(), (n, 3));
    let labelled = valid
        .iter()
        .filter(|&&(u, v)| s.label.get(u, v) != Some(0))
        .count();
    let mut in_regions = 0;
    for i in 0..n {
        let (u, v) = (ex.pixels[[i, 0]] as usize, ex.pixels[[i, 1]] as usize);
        prop_assert_eq!(Some(ex.labels[i]), s.label.get(u, v));
        prop_assert_eq!(Some(ex.instances[i]), s.instance.get(u, v));
        // The point projects back to its pixel with the example's camera.
        let p = nalgebra::Point3::new(
            ex.points[[i, 0]] as f64,
            ex.points[[i, 1]] as f64,
            ex.points[[i, 2]] as f64,
        );
        let uv = s.camera.project(&p).unwrap();
        prop_assert!((uv.x - u as f64).abs() < 1e-3 && (uv.y - v as f64).abs() < 1e-3);
        // The depth is the (augmented) depth image's.
        prop_assert!((p.z * 1000.0 - s.depth.get(u, v).unwrap() as f64).abs() < 1e-3);
        let n = (0..3)
            .map(|a| (ex.normals[[i, a]] as f64).powi(2))
            .sum::<f64>()
            .sqrt();
        prop_assert!(n == 0.0 || (n - 1.0).abs() < 1e-4);
        if ex.region[i] < 0 {
            prop_assert_eq!(ex.labels[i], 0, "every labelled pixel has a region");
            prop_assert!(
                ex.offsets
                    .slice(ndarray::s![i, .., ..])
                    .iter()
                    .all(|&o| o == 0.0)
            );
            continue;
        }
        in_regions += 1;
        let r = &s.regions[ex.region[i] as usize];
        prop_assert_eq!(
            (r.instance, r.affordance.id()),
            (ex.instances[i], ex.labels[i])
        );
        // offset = kp - x, so x + offset is the keypoint (the design's vote).
        for j in 0..4 {
            for a in 0..3 {
                let vote = ex.points[[i, a]] + ex.offsets[[i, j, a]];
                prop_assert!((vote as f64 - r.keypoints.0[j][a]).abs() < 1e-5);
            }
        }
    }
    prop_assert_eq!(in_regions, labelled);
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]

    #[test]
    fn targets_are_consistent(seed in 0u64..10_000) {
        check(seed, Augment::default())?;
    }

    #[test]
    fn targets_stay_consistent_under_augmentation(seed in 0u64..10_000) {
        check(seed, Augment::training())?;
    }
}

#[test]
fn too_little_depth_is_a_typed_error() {
    let sample = generate(&SceneConfig::with_size(64, 48).unwrap(), 1).unwrap();
    let cfg = ExampleConfig {
        cloud: CloudConfig {
            min_valid: 10_000,
            ..CloudConfig::default()
        },
        ..ExampleConfig::default()
    };
    assert!(matches!(
        training_example(&sample, &cfg, 0),
        Err(DataError::Core(CoreError::TooFewValidPixels {
            required: 10_000,
            ..
        }))
    ));
}

#[test]
fn foreground_share_draws_that_share_of_points_from_labelled_pixels() {
    let sample = generate(&SceneConfig::with_size(160, 120).unwrap(), 3).unwrap();
    let valid: Vec<(usize, usize)> = (0..120)
        .flat_map(|v| (0..160).map(move |u| (u, v)))
        .filter(|&(u, v)| sample.depth.get(u, v).is_some_and(|z| z > 0 && z <= 2000))
        .collect();
    let fg = valid
        .iter()
        .filter(|&&(u, v)| sample.label.get(u, v) != Some(0))
        .count();
    let n = 1000;
    assert!(
        fg > 300 && valid.len() - fg > n,
        "scene: {fg} labelled of {}",
        valid.len()
    );
    let cfg = |share| ExampleConfig {
        cloud: CloudConfig {
            num_points: Some(n),
            min_valid: 100,
            ..CloudConfig::default()
        },
        augment: Augment::default(),
        foreground_share: share,
    };
    let labelled = |ex: &affkp_data::TrainingExample| ex.labels.iter().filter(|&&l| l != 0).count();
    for (share, want) in [(0.3, 300), (0.0, 0), (1.0, fg)] {
        let ex = training_example(&sample, &cfg(Some(share)), 5).unwrap();
        assert_eq!(ex.points.dim(), (n, 3));
        // With too few labelled pixels (share 1) all of them are taken and
        // the rest comes from the background.
        assert_eq!(labelled(&ex), want, "share {share}");
        let mut px: Vec<(u32, u32)> = (0..n)
            .map(|i| (ex.pixels[[i, 1]], ex.pixels[[i, 0]]))
            .collect();
        let sorted = px.clone();
        px.sort_unstable();
        assert_eq!(px, sorted, "raster order");
        px.dedup();
        assert_eq!(px.len(), n, "without replacement");
        for i in 0..n {
            let (u, v) = (ex.pixels[[i, 0]] as usize, ex.pixels[[i, 1]] as usize);
            assert_eq!(Some(ex.labels[i]), sample.label.get(u, v));
            // Offsets still point at the region's keypoints.
            if ex.region[i] >= 0 {
                let kp = &sample.regions[ex.region[i] as usize].keypoints.0[0];
                for a in 0..3 {
                    let want = (kp[a] - f64::from(ex.points[[i, a]])) as f32;
                    assert!((ex.offsets[[i, 0, a]] - want).abs() < 1e-5);
                }
            }
        }
        assert_eq!(
            ex,
            training_example(&sample, &cfg(Some(share)), 5).unwrap(),
            "seeded"
        );
    }
    // Uniform sampling puts about the labelled pixels' own share there.
    let uniform = labelled(&training_example(&sample, &cfg(None), 5).unwrap());
    let expect = n as f64 * fg as f64 / valid.len() as f64;
    assert!(
        (uniform as f64 - expect).abs() < 5.0 * expect.sqrt() + 5.0,
        "{uniform} vs {expect}"
    );
    for bad in [-0.1, 1.5, f64::NAN] {
        let e = training_example(&sample, &cfg(Some(bad)), 5).unwrap_err();
        assert!(e.to_string().contains("foreground_share"), "{e}");
    }
}
