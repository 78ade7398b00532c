//! `ChunkedNetwork`: a large cloud in disjoint chunks of a network's own
//! size, answers stitched back in the input's order.

mod common;

use std::sync::Mutex;

use affkp_model::{
    AffordanceNetwork, ChunkedNetwork, GroundTruthNetwork, ModelError, NetworkInput, Prediction,
};
use ndarray::{Array2, Array3};
use proptest::prelude::*;

/// Answers each point from the chunk it was given: its offsets hold the
/// point's own coordinates (a per-point answer) and the size and mean x of
/// its chunk (what a chunk-dependent network could see); records the
/// chunks' sizes.
struct Recorder {
    sizes: Mutex<Vec<usize>>,
}

impl AffordanceNetwork for Recorder {
    fn predict(&self, input: &NetworkInput) -> Result<Prediction, ModelError> {
        let n = input.len();
        self.sizes.lock().unwrap().push(n);
        let mean_x = input.points.column(0).sum() / n as f32;
        let mut probabilities = Array2::zeros((n, 7));
        probabilities.column_mut(1).fill(1.0);
        let offsets = Array3::from_shape_fn((n, 4, 3), |(i, j, a)| match j {
            0 => input.points[[i, a]],
            1 => n as f32,
            2 => mean_x,
            _ => input.pixels[[i, a.min(1)]] as f32,
        });
        Ok(Prediction {
            probabilities,
            offsets,
        })
    }
}

fn input(n: usize) -> NetworkInput {
    let ex = common::example(3, 80, 60, n);
    NetworkInput::from_example(&ex)
}

#[test]
fn chunks_are_disjoint_of_near_equal_size_and_answers_return_to_their_points() {
    let input = input(1000);
    let rec = Recorder {
        sizes: Mutex::new(Vec::new()),
    };
    let chunked = ChunkedNetwork::new(&rec, 300, 7).unwrap();
    let p = chunked.predict(&input).unwrap();
    // ceil(1000 / 300) = 4 chunks of 250.
    assert_eq!(*rec.sizes.lock().unwrap(), vec![250; 4]);
    for i in 0..1000 {
        // Each point's own answer came back to it, pixel and all.
        for a in 0..3 {
            assert_eq!(p.offsets[[i, 0, a]], input.points[[i, a]]);
        }
        assert_eq!(p.offsets[[i, 3, 0]], input.pixels[[i, 0]] as f32);
        assert_eq!(p.offsets[[i, 3, 1]], input.pixels[[i, 1]] as f32);
        assert_eq!(p.offsets[[i, 1, 0]], 250.0);
    }
    // Four chunks: four distinct chunk means, each shared by 250 points.
    let mut means: Vec<f32> = (0..1000).map(|i| p.offsets[[i, 2, 0]]).collect();
    means.sort_by(f32::total_cmp);
    means.dedup();
    assert_eq!(means.len(), 4);
    // The same seed deals the same chunks; another seed others.
    assert_eq!(chunked.predict(&input).unwrap(), p);
    let other = ChunkedNetwork::new(&rec, 300, 8).unwrap();
    assert_ne!(other.predict(&input).unwrap(), p);
}

#[test]
fn a_cloud_that_fits_one_chunk_goes_whole() {
    let input = input(200);
    let rec = Recorder {
        sizes: Mutex::new(Vec::new()),
    };
    let chunked = ChunkedNetwork::new(&rec, 200, 0).unwrap();
    assert_eq!(
        chunked.predict(&input).unwrap(),
        rec.predict(&input).unwrap()
    );
    assert_eq!(*rec.sizes.lock().unwrap(), vec![200, 200]);
    assert_eq!(chunked.chunks(200), vec![(0..200).collect::<Vec<_>>()]);
}

#[test]
fn a_per_point_network_answers_alike_in_chunks_or_whole() {
    let ex = common::example(5, 80, 60, 700);
    let input = NetworkInput::from_example(&ex);
    let truth = GroundTruthNetwork::new(ex.sample.clone());
    for chunk in [1, 64, 350, 699] {
        let chunked = ChunkedNetwork::new(&truth, chunk, 1).unwrap();
        assert_eq!(
            chunked.predict(&input).unwrap(),
            truth.predict(&input).unwrap()
        );
    }
}

#[test]
fn a_chunk_of_no_points_is_refused() {
    let rec = Recorder {
        sizes: Mutex::new(Vec::new()),
    };
    assert!(matches!(
        ChunkedNetwork::new(&rec, 0, 0),
        Err(ModelError::InvalidConfig(_))
    ));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    /// The chunks partition 0..n, each in increasing order (a raster-order
    /// cloud stays in raster order), at most `chunk` long, their lengths
    /// differing by at most one, and no more of them than needed.
    #[test]
    fn chunks_partition_the_points(n in 1usize..5000, chunk in 1usize..2000, seed in 0u64..1000) {
        let rec = Recorder { sizes: Mutex::new(Vec::new()) };
        let chunks = ChunkedNetwork::new(&rec, chunk, seed).unwrap().chunks(n);
        prop_assert_eq!(chunks.len(), n.div_ceil(chunk));
        let mut all: Vec<usize> = chunks.iter().flatten().copied().collect();
        all.sort_unstable();
        prop_assert_eq!(all, (0..n).collect::<Vec<_>>());
        let (lo, hi) = (
            chunks.iter().map(Vec::len).min().unwrap(),
            chunks.iter().map(Vec::len).max().unwrap(),
        );
        prop_assert!(hi <= chunk && hi - lo <= 1, "{lo}..{hi}");
        for c in &chunks {
            prop_assert!(c.windows(2).all(|w| w[0] < w[1]));
        }
    }
}
