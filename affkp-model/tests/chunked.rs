//! The wrappers of a network: `ChunkedNetwork` (a large cloud in disjoint
//! chunks of a network's own size, answers stitched back in the input's
//! order) and `MirroredNetwork` (test-time mirror averaging).

mod common;

use std::sync::Mutex;

use affkp_model::{
    AffordanceNetwork, ChunkedNetwork, GroundTruthNetwork, MirroredNetwork, Mirrors, ModelError,
    NetworkInput, Prediction, mirror_input,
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
        // Sides that name the point: its pixel, scaled into [0, 1].
        let sides = Array2::from_shape_fn((n, 2), |(i, a)| input.pixels[[i, a]] as f32 / 1000.0);
        Ok(Prediction {
            probabilities,
            offsets,
            sides: Some(sides),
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
        // So did its sides.
        let sides = p.sides.as_ref().unwrap();
        assert_eq!(sides[[i, 0]], input.pixels[[i, 0]] as f32 / 1000.0);
        assert_eq!(sides[[i, 1]], input.pixels[[i, 1]] as f32 / 1000.0);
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

// ---- MirroredNetwork: test-time mirror averaging ----

/// Fixed keypoints (camera frame) that the two mirrors map onto the set:
/// kp1, kp2 on the optical axis (each its own mirror image), kp3 and kp4
/// at `(+-a, 0, z)` (the left-right mirror exchanges them, the up-down one
/// keeps them).
const KEYPOINTS: [[f32; 3]; 4] = [
    [0.0, 0.0, 1.0],
    [0.0, 0.0, 1.2],
    [0.05, 0.0, 1.1],
    [-0.05, 0.0, 1.1],
];

/// A mirror-equivariant network of one class: every point, in whatever view
/// it is given, offsets to the fixed [`KEYPOINTS`].
struct Fixed {
    class: usize,
}

impl AffordanceNetwork for Fixed {
    fn predict(&self, input: &NetworkInput) -> Result<Prediction, ModelError> {
        let n = input.len();
        let mut probabilities = Array2::zeros((n, 7));
        probabilities.column_mut(self.class).fill(1.0);
        let offsets = Array3::from_shape_fn((n, 4, 3), |(i, j, a)| {
            KEYPOINTS[j][a] - input.points[[i, a]]
        });
        Ok(Prediction {
            probabilities,
            offsets,
            sides: None,
        })
    }
}

#[test]
fn a_mirror_moves_each_point_with_its_pixel_and_twice_is_the_identity() {
    let x = input(500);
    let (w, h) = x.rgb.size();
    for (lr, ud) in [(true, false), (false, true), (true, true)] {
        let m = mirror_input(&x, lr, ud).unwrap();
        for i in 0..x.len() {
            let (u, v) = (x.pixels[[i, 0]], x.pixels[[i, 1]]);
            let (u2, v2) = (m.pixels[[i, 0]], m.pixels[[i, 1]]);
            assert_eq!(u2, if lr { w as u32 - 1 - u } else { u });
            assert_eq!(v2, if ud { h as u32 - 1 - v } else { v });
            // The colour under the point travels with it.
            assert_eq!(
                m.rgb.get(u2 as usize, v2 as usize),
                x.rgb.get(u as usize, v as usize)
            );
            let sign = [
                if lr { -1.0 } else { 1.0 },
                if ud { -1.0 } else { 1.0 },
                1.0,
            ];
            for (a, s) in sign.into_iter().enumerate() {
                assert_eq!(m.points[[i, a]], s * x.points[[i, a]]);
                assert_eq!(m.normals[[i, a]], s * x.normals[[i, a]]);
                assert_eq!(m.colors[[i, a]], x.colors[[i, a]]);
            }
        }
        assert_eq!(mirror_input(&m, lr, ud).unwrap(), x);
    }
}

#[test]
fn an_equivariant_network_answers_alike_once_the_handed_pair_is_put_back() {
    // Grasp: kp3 / kp4 are ordered by handedness, so the left-right run's
    // answer comes back with them exchanged and is put back in order.
    let x = input(400);
    let net = Fixed { class: 1 };
    let plain = net.predict(&x).unwrap();
    for mirrors in [Mirrors::LeftRight, Mirrors::UpDown, Mirrors::All] {
        let avg = MirroredNetwork::new(&net, mirrors).predict(&x).unwrap();
        assert_eq!(avg.probabilities, plain.probabilities);
        for (a, b) in avg.offsets.iter().zip(&plain.offsets) {
            assert!((a - b).abs() < 1e-6, "{mirrors:?}: {a} against {b}");
        }
    }
}

#[test]
fn named_keypoints_are_averaged_as_they_come_back() {
    // Cut names all four keypoints, so nothing is reordered: the left-right
    // run's kp3 slot holds kp4, and the average of the two runs points at
    // their midpoint (0, 0, 1.1); kp1, kp2 (on the axis) are unchanged.
    let x = input(300);
    let net = Fixed { class: 2 };
    let avg = MirroredNetwork::new(&net, Mirrors::LeftRight)
        .predict(&x)
        .unwrap();
    for i in 0..x.len() {
        for (j, kp) in KEYPOINTS.into_iter().enumerate() {
            let want = match j {
                2 | 3 => [0.0, 0.0, 1.1],
                _ => kp,
            };
            for (a, w) in want.into_iter().enumerate() {
                let got = x.points[[i, a]] + avg.offsets[[i, j, a]];
                assert!(
                    (got - w).abs() < 1e-5,
                    "point {i} kp{} axis {a}: {got}",
                    j + 1
                );
            }
        }
    }
}

/// Grasp where a point lies right of the optical axis (x > 0), cut where
/// it lies left: a network that is not mirror-equivariant.
struct Sided;

impl AffordanceNetwork for Sided {
    fn predict(&self, input: &NetworkInput) -> Result<Prediction, ModelError> {
        let n = input.len();
        let mut probabilities = Array2::zeros((n, 7));
        for i in 0..n {
            probabilities[[i, if input.points[[i, 0]] > 0.0 { 1 } else { 2 }]] = 1.0;
        }
        // Sides too depend on the side of the axis: (1, 0.25) right of
        // it, (0, 0.25) left.
        let sides = Array2::from_shape_fn((n, 2), |(i, a)| match a {
            0 => f32::from(u8::from(input.points[[i, 0]] > 0.0)),
            _ => 0.25,
        });
        Ok(Prediction {
            probabilities,
            offsets: Array3::zeros((n, 4, 3)),
            sides: Some(sides),
        })
    }
}

#[test]
fn probabilities_are_the_mean_of_the_views() {
    let x = input(300);
    let lr = MirroredNetwork::new(&Sided, Mirrors::LeftRight)
        .predict(&x)
        .unwrap();
    // Up-down keeps each point's side: the average is the plain answer.
    let ud = MirroredNetwork::new(&Sided, Mirrors::UpDown)
        .predict(&x)
        .unwrap();
    let all = MirroredNetwork::new(&Sided, Mirrors::All)
        .predict(&x)
        .unwrap();
    let plain = Sided.predict(&x).unwrap();
    assert_eq!(ud.probabilities, plain.probabilities);
    for i in 0..x.len() {
        if x.points[[i, 0]] == 0.0 {
            continue;
        }
        // Half the views see the point on each side; so the sides
        // average too.
        for p in [&lr, &all] {
            assert_eq!(p.probabilities[[i, 1]], 0.5);
            assert_eq!(p.probabilities[[i, 2]], 0.5);
            let sides = p.sides.as_ref().unwrap();
            assert_eq!((sides[[i, 0]], sides[[i, 1]]), (0.5, 0.25));
        }
        assert_eq!(ud.sides, plain.sides);
    }
}

#[test]
fn mirrored_inputs_are_checked_first() {
    let mut x = input(100);
    x.pixels[[7, 0]] = 10_000;
    let err = MirroredNetwork::new(&Fixed { class: 1 }, Mirrors::All)
        .predict(&x)
        .unwrap_err();
    assert!(
        matches!(err, ModelError::PixelOutOfImage { index: 7, .. }),
        "{err}"
    );
}

/// Records whether every input it was given came in raster order (row by
/// row, left to right).
struct RasterCheck {
    orders: Mutex<Vec<bool>>,
}

impl AffordanceNetwork for RasterCheck {
    fn predict(&self, input: &NetworkInput) -> Result<Prediction, ModelError> {
        let keys: Vec<(u32, u32)> = (0..input.len())
            .map(|i| (input.pixels[[i, 1]], input.pixels[[i, 0]]))
            .collect();
        self.orders
            .lock()
            .unwrap()
            .push(keys.windows(2).all(|w| w[0] <= w[1]));
        Fixed { class: 1 }.predict(input)
    }
}

#[test]
fn each_view_reaches_the_network_in_its_own_raster_order() {
    let x = input(400);
    let keys: Vec<(u32, u32)> = (0..x.len())
        .map(|i| (x.pixels[[i, 1]], x.pixels[[i, 0]]))
        .collect();
    assert!(
        keys.windows(2).all(|w| w[0] <= w[1]),
        "a depth image's cloud comes in raster order"
    );
    let net = RasterCheck {
        orders: Mutex::new(Vec::new()),
    };
    let avg = MirroredNetwork::new(&net, Mirrors::All)
        .predict(&x)
        .unwrap();
    assert_eq!(*net.orders.lock().unwrap(), vec![true; 4]);
    // The answers went back to their points (offsets depend on the point).
    let plain = Fixed { class: 1 }.predict(&x).unwrap();
    for (a, b) in avg.offsets.iter().zip(&plain.offsets) {
        assert!((a - b).abs() < 1e-6);
    }
}
