//! Writing a whole synthetic data set, scenes in parallel.

use std::path::Path;

use rand::SeedableRng;
use rand::rngs::StdRng;
use rand::seq::SliceRandom;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{DataError, Result};
use crate::rng::mix;
use crate::scene::{SceneConfig, generate};

/// A synthetic data set to write.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SynthConfig {
    /// The scenes' configuration.
    pub scene: SceneConfig,
    /// Number of samples.
    pub scenes: usize,
    /// Master seed: sample `i` is `generate(scene, mix(seed, i))`.
    pub seed: u64,
    /// Share of samples in `test.txt` (rounded to the nearest count).
    pub test_share: f64,
}

impl Default for SynthConfig {
    fn default() -> Self {
        SynthConfig {
            scene: SceneConfig::default(),
            scenes: 100,
            seed: 0,
            test_share: 0.2,
        }
    }
}

/// What [`synthesize`] wrote.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SynthSummary {
    /// Ids in `train.txt`.
    pub train: Vec<String>,
    /// Ids in `test.txt`.
    pub test: Vec<String>,
}

/// Most samples one data set may have: ids are six digits.
pub const MAX_SCENES: usize = 1_000_000;

/// The id of sample `i`: six digits, zero-padded.
pub fn sample_id(i: usize) -> String {
    format!("{i:06}")
}

/// The test ids' indices: a seeded shuffle's first `round(share * n)`.
fn test_indices(n: usize, share: f64, seed: u64) -> Vec<bool> {
    let k = ((share * n as f64).round() as usize).min(n);
    let mut idx: Vec<usize> = (0..n).collect();
    idx.shuffle(&mut StdRng::seed_from_u64(mix(seed, u64::MAX)));
    let mut test = vec![false; n];
    for &i in &idx[..k] {
        test[i] = true;
    }
    test
}

/// Writes `config.scenes` samples, `camera.json`, `train.txt` and
/// `test.txt` into `out` (created if missing), generating scenes in
/// parallel on rayon's pool; `progress` is called once per finished sample,
/// from any thread. The result is the same for any number of threads.
///
/// Every file is written atomically, and `train.txt` / `test.txt` (removed
/// first when present) are written last: a folder holding both is a
/// complete data set; after a failure it holds neither.
///
/// # Errors
/// [`DataError::InvalidConfig`] for a bad configuration, test share or
/// more than [`MAX_SCENES`] scenes;
/// generation and file errors (the first one met).
pub fn synthesize(
    out: &Path,
    config: &SynthConfig,
    progress: &(dyn Fn() + Sync),
) -> Result<SynthSummary> {
    config.scene.validate()?;
    if !(0.0..=1.0).contains(&config.test_share) {
        return Err(DataError::InvalidConfig(format!(
            "test share {} (must lie in [0, 1])",
            config.test_share
        )));
    }
    if config.scenes > MAX_SCENES {
        return Err(DataError::InvalidConfig(format!(
            "scenes = {} (at most {MAX_SCENES}: sample ids have six digits)",
            config.scenes
        )));
    }
    std::fs::create_dir_all(out).map_err(|e| DataError::write(out, e))?;
    // The split lists are what makes the folder a data set: an old pair
    // goes first and the new pair is written last, so a run that fails
    // half-way leaves a folder without train.txt / test.txt, never lists
    // that name samples of another run.
    for name in ["train.txt", "test.txt"] {
        let p = out.join(name);
        match std::fs::remove_file(&p) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(DataError::write(&p, e)),
        }
    }
    config
        .scene
        .camera
        .write_json_file(out.join("camera.json"))?;
    (0..config.scenes).into_par_iter().try_for_each(|i| {
        let sample = generate(&config.scene, mix(config.seed, i as u64))?;
        sample.write(out, &sample_id(i))?;
        progress();
        Ok::<(), DataError>(())
    })?;
    let test = test_indices(config.scenes, config.test_share, config.seed);
    let (mut train_ids, mut test_ids) = (Vec::new(), Vec::new());
    for (i, t) in test.iter().enumerate() {
        if *t { &mut test_ids } else { &mut train_ids }.push(sample_id(i));
    }
    for (name, ids) in [("train.txt", &train_ids), ("test.txt", &test_ids)] {
        let p = out.join(name);
        let text: String = ids.iter().map(|id| format!("{id}\n")).collect();
        affkp_core::write_bytes(&p, text.as_bytes())?;
    }
    Ok(SynthSummary {
        train: train_ids,
        test: test_ids,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn test_share_is_exact_and_seeded() {
        for (n, share, k) in [
            (10, 0.2, 2),
            (7, 0.5, 4),
            (5, 0.0, 0),
            (5, 1.0, 5),
            (0, 0.3, 0),
        ] {
            let t = test_indices(n, share, 3);
            assert_eq!(t.iter().filter(|&&b| b).count(), k, "{n} {share}");
            assert_eq!(t, test_indices(n, share, 3));
        }
        assert_ne!(test_indices(100, 0.5, 1), test_indices(100, 0.5, 2));
    }
}
