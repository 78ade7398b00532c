//! Neighbour queries on a `kiddo` k-d tree over a fixed point set.

use kiddo::{ImmutableKdTree, SquaredEuclidean};

use crate::error::{Result, VoteError};

/// A point set with a k-d tree for radius and nearest-neighbour queries.
///
/// Distances are squared Euclidean, summed over the axes in order, which is
/// what scikit-learn's `KDTree` compares (`rdist <= r * r`,
/// `sklearn/neighbors/_binary_tree.pxi`), so boundary decisions match it.
pub(crate) struct PointIndex<'a, const D: usize> {
    points: &'a [[f64; D]],
    tree: ImmutableKdTree<f64, D>,
}

impl<'a, const D: usize> PointIndex<'a, D> {
    /// Builds the tree. The points must be finite (callers check).
    pub(crate) fn new(points: &'a [[f64; D]]) -> Result<Self> {
        if points.is_empty() {
            return Err(VoteError::EmptyInput { what: "point set" });
        }
        let tree =
            ImmutableKdTree::new_from_slice(points).map_err(|e| VoteError::Tree(e.to_string()))?;
        Ok(PointIndex { points, tree })
    }

    /// The indexed points.
    pub(crate) fn points(&self) -> &'a [[f64; D]] {
        self.points
    }

    /// Calls `f(index, squared_distance)` for every point with squared
    /// distance `<= radius2` from `q` (inclusive, as scikit-learn), in an
    /// unspecified order.
    #[inline]
    pub(crate) fn for_each_within(
        &self,
        q: &[f64; D],
        radius2: f64,
        mut f: impl FnMut(usize, f64),
    ) {
        self.tree
            .query(q)
            .within::<SquaredEuclidean<f64>>(radius2)
            .unsorted()
            .visit(|it| f(it.item as usize, it.distance));
    }

    /// The nearest point to `q` and its squared distance; among equally near
    /// points the lowest index wins, so the answer does not depend on the
    /// tree's layout.
    pub(crate) fn nearest(&self, q: &[f64; D]) -> (usize, f64) {
        let best = self
            .tree
            .query(q)
            .nearest_one::<SquaredEuclidean<f64>>()
            .execute();
        let d2 = best.distance;
        let mut index = best.item as usize;
        // Ties: every point at exactly the minimal distance is within d2.
        self.for_each_within(q, d2, |i, d| {
            if d == d2 && i < index {
                index = i;
            }
        });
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
        let index = PointIndex::new(&pts).unwrap();
        let mut found = Vec::new();
        index.for_each_within(&[0.0, 0.0], 1.0, |i, _| found.push(i));
        found.sort_unstable();
        assert_eq!(found, vec![0, 1, 2]);
        // (0.5, 0) is equally far from points 0 and 1.
        assert_eq!(index.nearest(&[0.5, 0.0]), (0, 0.25));
        // (-0.5, 0) is equally far from points 0 and 2.
        assert_eq!(index.nearest(&[-0.5, 0.0]), (0, 0.25));
        assert_eq!(index.nearest(&[1.5, 0.0]).0, 1);
        assert!(matches!(
            PointIndex::<3>::new(&[]),
            Err(VoteError::EmptyInput { .. })
        ));
    }
}
