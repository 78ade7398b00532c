//! Helpers shared by the affkp-model tests.
#![allow(dead_code)]

use affkp_core::CloudConfig;
use affkp_data::{ExampleConfig, SceneConfig, TrainingExample, generate, training_example};
use affkp_model::FakpConfig;

/// A training example of a synthetic `w x h` scene with `n` points: the
/// first scene from `seed` on where at least 15 % of the points lie in
/// affordance regions (so both losses have something to learn).
pub fn example(seed: u64, w: u32, h: u32, n: usize) -> TrainingExample {
    let scene = SceneConfig::with_size(w, h).unwrap();
    let config = ExampleConfig {
        cloud: CloudConfig {
            num_points: Some(n),
            min_valid: 50,
            ..CloudConfig::default()
        },
        ..ExampleConfig::default()
    };
    (seed..seed + 1000)
        .map(|s| training_example(&generate(&scene, s).unwrap(), &config, s).unwrap())
        .find(|ex| ex.region.iter().filter(|&&r| r >= 0).count() * 100 >= 15 * n)
        .expect("a scene with tools in view")
}

/// The small config with `n` points and coarser SA levels, for fast tests.
pub fn tiny(n: usize) -> FakpConfig {
    let mut c = FakpConfig::small();
    c.num_points = n;
    c.sa[0].npoint = n / 4;
    c.sa[1].npoint = n / 16;
    c.sa[2].npoint = n / 64;
    c.sa[3].npoint = 4;
    c
}
