//! Neighbour queries on a `kiddo` k-d tree over a fixed point set.

use std::num::NonZeroUsize;

use kiddo::{ImmutableKdTree, SquaredEuclidean};

use crate::error::{Result, VoteError};

/// Up to this many points, a search whose windows cover most of the set
/// (the densest-mode search) scans them linearly: about 1 ns per point
/// against about 6 ns per *found* point in the tree (measured on the
/// 2-core CI machine). scikit-learn likewise falls back to brute force for
/// small sets.
pub(crate) const LINEAR_SCAN_MAX: usize = 4096;

const TWO: NonZeroUsize = NonZeroUsize::new(2).unwrap();

/// A point set with a k-d tree (or a linear scan) for radius and
/// nearest-neighbour queries.
///
/// Distances are squared Euclidean, summed over the axes in order, which is
/// what scikit-learn's `KDTree` compares (`rdist <= r * r`,
/// `sklearn/neighbors/_binary_tree.pxi`), so boundary decisions match it;
/// both back ends decide every point identically.
pub(crate) struct PointIndex<'a, const D: usize> {
    points: &'a [[f64; D]],
    tree: Option<ImmutableKdTree<f64, D>>,
}

impl<'a, const D: usize> PointIndex<'a, D> {
    /// Builds the k-d tree. The points must be finite (callers check).
    pub(crate) fn new(points: &'a [[f64; D]]) -> Result<Self> {
        if points.is_empty() {
            return Err(VoteError::EmptyInput { what: "point set" });
        }
        let tree =
            ImmutableKdTree::new_from_slice(points).map_err(|e| VoteError::Tree(e.to_string()))?;
        Ok(PointIndex {
            points,
            tree: Some(tree),
        })
    }

    /// An index for queries whose windows cover most of the points: a linear
    /// scan up to [`LINEAR_SCAN_MAX`] points, the k-d tree above.
    pub(crate) fn for_wide_windows(points: &'a [[f64; D]]) -> Result<Self> {
        if points.is_empty() {
            return Err(VoteError::EmptyInput { what: "point set" });
        }
        if points.len() > LINEAR_SCAN_MAX {
            return Self::new(points);
        }
        Self::linear(points)
    }

    /// An index that scans the points linearly.
    pub(crate) fn linear(points: &'a [[f64; D]]) -> Result<Self> {
        if points.is_empty() {
            return Err(VoteError::EmptyInput { what: "point set" });
        }
        Ok(PointIndex { points, tree: None })
    }

    /// Whether queries go through the k-d tree.
    #[cfg(test)]
    pub(crate) fn uses_tree(&self) -> bool {
        self.tree.is_some()
    }

    /// The indexed points.
    pub(crate) fn points(&self) -> &'a [[f64; D]] {
        self.points
    }

    /// Calls `f(index, squared_distance)` for every point with squared
    /// distance `<= radius2` from `q` (inclusive, as scikit-learn), in an
    /// unspecified order.
    #[inline]
    pub(crate) fn for_each_within(&self, q: &[f64; D], radius2: f64, f: impl FnMut(usize, f64)) {
        self.for_each_within_expecting(q, radius2, 0, f);
    }

    /// [`Self::for_each_within`] when about `expected` points will be found
    /// (e.g. the previous window of a mean-shift seed): when that is more
    /// than a sixth of the set, a linear scan is cheaper than the tree (about
    /// 1 ns per scanned point against 6 ns per found point). Both decide
    /// every point identically, so the choice never changes a result.
    #[inline]
    pub(crate) fn for_each_within_expecting(
        &self,
        q: &[f64; D],
        radius2: f64,
        expected: usize,
        mut f: impl FnMut(usize, f64),
    ) {
        match &self.tree {
            Some(tree) if expected * 6 <= self.points.len() => tree
                .query(q)
                .within::<SquaredEuclidean<f64>>(radius2)
                .unsorted()
                .visit(|it| f(it.item as usize, it.distance)),
            _ => {
                for (i, p) in self.points.iter().enumerate() {
                    let d = dist2(p, q);
                    if d <= radius2 {
                        f(i, d);
                    }
                }
            }
        }
    }

    /// The sum and number of the points within `radius2` of `q` (inclusive),
    /// choosing the back end as [`Self::for_each_within_expecting`]; the scan
    /// is branch-free.
    #[inline]
    pub(crate) fn sum_within_expecting(
        &self,
        q: &[f64; D],
        radius2: f64,
        expected: usize,
    ) -> ([f64; D], usize) {
        let mut sum = [0.0; D];
        if self.tree.is_some() && expected * 6 <= self.points.len() {
            let mut n = 0;
            self.for_each_within_expecting(q, radius2, expected, |i, _| {
                for (s, x) in sum.iter_mut().zip(&self.points[i]) {
                    *s += x;
                }
                n += 1;
            });
            return (sum, n);
        }
        let mut n = 0.0;
        for p in self.points {
            let inside = if dist2(p, q) <= radius2 { 1.0 } else { 0.0 };
            for (s, x) in sum.iter_mut().zip(p) {
                *s += inside * x;
            }
            n += inside;
        }
        (sum, n as usize)
    }

    /// The nearest point to `q` and its squared distance; among equally near
    /// points the lowest index wins, so the answer does not depend on the
    /// tree's layout.
    pub(crate) fn nearest(&self, q: &[f64; D]) -> (usize, f64) {
        let Some(tree) = &self.tree else {
            let mut best = (0, f64::INFINITY);
            for (i, p) in self.points.iter().enumerate() {
                let d = dist2(p, q);
                if d < best.1 {
                    best = (i, d);
                }
            }
            return best;
        };
        // The two nearest: a tie needs a second look only when they are
        // equally far.
        let two = tree
            .query(q)
            .nearest_n::<SquaredEuclidean<f64>>(TWO)
            .execute();
        let d2 = two[0].distance;
        let mut index = two[0].item as usize;
        if two.len() > 1 && two[1].distance == d2 {
            // Every point at exactly the minimal distance is within d2.
            self.for_each_within(q, d2, |i, d| {
                if d == d2 && i < index {
                    index = i;
                }
            });
        }
        (index, d2)
    }
}

/// Squared Euclidean distance, summed over the axes in order.
#[inline]
pub(crate) fn dist2<const D: usize>(a: &[f64; D], b: &[f64; D]) -> f64 {
    let mut s = 0.0;
    for k in 0..D {
        let d = a[k] - b[k];
        s += d * d;
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn within_is_inclusive_and_nearest_breaks_ties_low() {
        let pts = [[0.0, 0.0], [1.0, 0.0], [-1.0, 0.0], [2.0, 0.0]];
        let tree = PointIndex::new(&pts).unwrap();
        let linear = PointIndex::for_wide_windows(&pts).unwrap();
        assert!(tree.uses_tree() && !linear.uses_tree());
        for index in [tree, linear] {
            let mut found = Vec::new();
            index.for_each_within(&[0.0, 0.0], 1.0, |i, _| found.push(i));
            found.sort_unstable();
            assert_eq!(found, vec![0, 1, 2]);
            // Expecting a wide window switches the tree to a scan: same set.
            let mut scanned = Vec::new();
            index.for_each_within_expecting(&[0.0, 0.0], 1.0, 4, |i, _| scanned.push(i));
            assert_eq!(scanned, vec![0, 1, 2]);
            // (0.5, 0) is equally far from points 0 and 1.
            assert_eq!(index.nearest(&[0.5, 0.0]), (0, 0.25));
            // (-0.5, 0) is equally far from points 0 and 2.
            assert_eq!(index.nearest(&[-0.5, 0.0]), (0, 0.25));
            assert_eq!(index.nearest(&[1.5, 0.0]).0, 1);
        }
        assert!(matches!(
            PointIndex::<3>::new(&[]),
            Err(VoteError::EmptyInput { .. })
        ));
    }
}
