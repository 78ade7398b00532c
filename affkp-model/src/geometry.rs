//! The index computations of PointNet++ (Qi et al., NeurIPS 2017, as in
//! PVN3D's `pointnet2_utils`): farthest point sampling, ball query and
//! three-nearest-neighbour interpolation weights. They run on the CPU on
//! plain `[x, y, z]` slices; the network gathers features with the indices
//! they return, so gradients flow through the gathers, not through these.

use rayon::prelude::*;

/// Farthest point sampling: `count` indices into `points`, starting at
/// index 0, each next one the point farthest (squared Euclidean distance)
/// from all chosen so far; ties go to the lower index, as in PointNet++'s
/// CUDA kernel `furthest_point_sampling_kernel`.
///
/// When `count >= points.len()` every index is returned once, in the order
/// sampled. An empty `points` gives an empty result.
pub fn farthest_point_sample(points: &[[f32; 3]], count: usize) -> Vec<u32> {
    let n = points.len();
    let count = count.min(n);
    let mut chosen = Vec::with_capacity(count);
    if count == 0 {
        return chosen;
    }
    let mut dist = vec![f32::INFINITY; n];
    let mut last = 0usize;
    chosen.push(0);
    // Chunks large enough that rayon's overhead is small next to the work.
    const CHUNK: usize = 2048;
    for _ in 1..count {
        let p = points[last];
        let update = |(offset, d): (usize, &mut [f32])| -> (f32, usize) {
            let mut best = (-1.0f32, usize::MAX);
            for (k, dk) in d.iter_mut().enumerate() {
                let q = points[offset + k];
                let e = sq(q, p);
                if e < *dk {
                    *dk = e;
                }
                if *dk > best.0 {
                    best = (*dk, offset + k);
                }
            }
            best
        };
        let best = if n >= 4 * CHUNK {
            dist.par_chunks_mut(CHUNK)
                .enumerate()
                .map(|(c, d)| update((c * CHUNK, d)))
                .reduce(|| (-1.0, usize::MAX), pick)
        } else {
            update((0, &mut dist[..]))
        };
        last = best.1;
        chosen.push(last as u32);
    }
    chosen
}

/// The larger distance; on equal distances the lower index.
fn pick(a: (f32, usize), b: (f32, usize)) -> (f32, usize) {
    if b.0 > a.0 || (b.0 == a.0 && b.1 < a.1) {
        b
    } else {
        a
    }
}

/// Squared Euclidean distance.
#[inline]
fn sq(a: [f32; 3], b: [f32; 3]) -> f32 {
    let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
}

/// Ball query: for each centre, the first `nsample` indices of `points` (in
/// index order) within `radius` (inclusive, squared distance `<= r^2`),
/// padded with the first one found, as PointNet++'s `ball_query_kernel`.
/// A centre with no point in reach (impossible when the centres are drawn
/// from `points`) gets its nearest point. Returns `centres.len() * nsample`
/// indices, row-major.
pub fn ball_query(
    points: &[[f32; 3]],
    centres: &[[f32; 3]],
    radius: f32,
    nsample: usize,
) -> Vec<u32> {
    let r2 = radius * radius;
    let mut out = vec![0u32; centres.len() * nsample];
    if nsample == 0 || points.is_empty() {
        return out;
    }
    out.par_chunks_mut(nsample)
        .zip(centres.par_iter())
        .for_each(|(row, &c)| {
            let mut k = 0;
            for (i, &p) in points.iter().enumerate() {
                if sq(p, c) <= r2 {
                    row[k] = i as u32;
                    k += 1;
                    if k == nsample {
                        break;
                    }
                }
            }
            if k == 0 {
                row[0] = nearest(points, c) as u32;
                k = 1;
            }
            let first = row[0];
            row[k..].iter_mut().for_each(|x| *x = first);
        });
    out
}

/// Index of the point nearest to `c` (lowest index on ties).
fn nearest(points: &[[f32; 3]], c: [f32; 3]) -> usize {
    let mut best = (f32::INFINITY, 0);
    for (i, &p) in points.iter().enumerate() {
        let d = sq(p, c);
        if d < best.0 {
            best = (d, i);
        }
    }
    best.1
}

/// Three nearest neighbours of each `query` among `known`, with
/// PointNet++'s inverse-distance weights `w_k = (1 / (d_k + 1e-8)) /
/// sum(...)` over the Euclidean distances `d_k` (`three_nn` and
/// `ThreeInterpolate` in `pointnet2_utils`). Returns `(indices, weights)`,
/// `3 * query.len()` each, row-major; with fewer than three known points the
/// missing neighbours repeat the farthest one found (weights still sum to 1).
///
/// Uses a k-d tree (kiddo) over `known`; ties in distance may pick either
/// point.
pub fn three_nn(known: &[[f32; 3]], query: &[[f32; 3]]) -> (Vec<u32>, Vec<f32>) {
    use kiddo::{ImmutableKdTree, SquaredEuclidean};
    let mut idx = vec![0u32; query.len() * 3];
    let mut w = vec![0f32; query.len() * 3];
    if known.is_empty() {
        return (idx, w);
    }
    let Ok(tree) = ImmutableKdTree::<f32, 3>::new_from_slice(known) else {
        return three_nn_brute(known, query);
    };
    let k = std::num::NonZero::new(known.len().min(3)).expect("known is not empty");
    idx.par_chunks_mut(3)
        .zip(w.par_chunks_mut(3))
        .zip(query.par_iter())
        .for_each(|((ir, wr), q)| {
            let nn = tree
                .query(q)
                .nearest_n::<SquaredEuclidean<f32>>(k)
                .execute();
            let found: Vec<(u32, f32)> = nn.iter().map(|m| (m.item, m.distance)).collect();
            fill_weights(&found, ir, wr);
        });
    (idx, w)
}

/// [`three_nn`] by brute force (the reference in tests, and the fallback
/// when the tree cannot be built, e.g. for non-finite points).
pub fn three_nn_brute(known: &[[f32; 3]], query: &[[f32; 3]]) -> (Vec<u32>, Vec<f32>) {
    let mut idx = vec![0u32; query.len() * 3];
    let mut w = vec![0f32; query.len() * 3];
    if known.is_empty() {
        return (idx, w);
    }
    idx.par_chunks_mut(3)
        .zip(w.par_chunks_mut(3))
        .zip(query.par_iter())
        .for_each(|((ir, wr), &q)| {
            let mut best = [(u32::MAX, f32::INFINITY); 3];
            for (i, &p) in known.iter().enumerate() {
                let d = sq(p, q);
                if d < best[2].1 {
                    best[2] = (i as u32, d);
                    if best[2].1 < best[1].1 {
                        best.swap(1, 2);
                        if best[1].1 < best[0].1 {
                            best.swap(0, 1);
                        }
                    }
                }
            }
            let found: Vec<(u32, f32)> = best.iter().copied().filter(|b| b.0 != u32::MAX).collect();
            let found = if found.is_empty() {
                vec![(0, 0.0)]
            } else {
                found
            };
            fill_weights(&found, ir, wr);
        });
    (idx, w)
}

/// Writes the indices and normalised inverse-distance weights of up to three
/// neighbours `(index, squared distance)`, nearest first; missing ones repeat
/// the nearest.
fn fill_weights(found: &[(u32, f32)], ir: &mut [u32], wr: &mut [f32]) {
    let mut recip = [0f32; 3];
    for j in 0..3 {
        let (i, d2) = found[j.min(found.len() - 1)];
        ir[j] = i;
        recip[j] = 1.0 / (d2.max(0.0).sqrt() + 1e-8);
    }
    let s: f32 = recip.iter().sum();
    for j in 0..3 {
        wr[j] = if s.is_finite() && s > 0.0 {
            recip[j] / s
        } else {
            1.0 / 3.0
        };
    }
}
