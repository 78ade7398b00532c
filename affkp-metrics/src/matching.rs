//! Optimal one-to-one assignment (the Hungarian method, Kuhn 1955 /
//! Munkres 1957, in the O(n^2 m) potential form of Jonker & Volgenant).

use ndarray::Array2;

/// The assignment of rows to columns of `cost` (rows x cols, finite
/// values) with the least total cost, pairing `min(rows, cols)` of them.
/// Returns, for each row, its column or `None` when the row is left out
/// (only possible when there are more rows than columns).
///
/// Among equally cheap assignments the result is deterministic (it depends
/// only on `cost`). Costs above 1e150, infinite or NaN are treated as 1e150
/// (so sums cannot overflow); such pairs are assigned only when nothing
/// cheaper is left.
///
/// ```
/// use affkp_metrics::optimal_assignment;
/// use ndarray::array;
/// // Greedy would pair row 0 with column 0 (cost 1) and pay 10 for row 1.
/// let cost = array![[1.0, 2.0], [1.5, 10.0]];
/// assert_eq!(optimal_assignment(&cost), vec![Some(1), Some(0)]);
/// let wide = array![[5.0, 1.0, 3.0]];
/// assert_eq!(optimal_assignment(&wide), vec![Some(1)]);
/// let tall = array![[5.0], [1.0], [3.0]];
/// assert_eq!(optimal_assignment(&tall), vec![None, Some(0), None]);
/// ```
pub fn optimal_assignment(cost: &Array2<f64>) -> Vec<Option<usize>> {
    let (rows, cols) = cost.dim();
    if rows == 0 || cols == 0 {
        return vec![None; rows];
    }
    let at = |i: usize, j: usize| {
        let c = cost[[i, j]];
        if c <= MAX_COST { c } else { MAX_COST }
    };
    if rows <= cols {
        hungarian(rows, cols, at)
    } else {
        let by_col = hungarian(cols, rows, |i, j| at(j, i));
        let mut out = vec![None; rows];
        for (c, r) in by_col.into_iter().enumerate() {
            if let Some(r) = r {
                out[r] = Some(c);
            }
        }
        out
    }
}

/// The largest cost the assignment works with.
const MAX_COST: f64 = 1e150;

/// Hungarian method for `n <= m`: every row gets a distinct column.
fn hungarian(n: usize, m: usize, a: impl Fn(usize, usize) -> f64) -> Vec<Option<usize>> {
    // 1-based arrays as in the classic formulation; column 0 is a sentinel.
    let mut u = vec![0.0; n + 1];
    let mut v = vec![0.0; m + 1];
    let mut p = vec![0usize; m + 1]; // p[j]: row matched to column j
    let mut way = vec![0usize; m + 1];
    for i in 1..=n {
        p[0] = i;
        let mut j0 = 0;
        let mut minv = vec![f64::INFINITY; m + 1];
        let mut used = vec![false; m + 1];
        loop {
            used[j0] = true;
            let i0 = p[j0];
            let mut delta = f64::INFINITY;
            // Costs are finite, so some unused column always improves on
            // infinity; start from the first one regardless, so the search
            // advances whatever the values.
            let mut j1 = (1..=m).find(|&j| !used[j]).unwrap_or(0);
            for j in 1..=m {
                if used[j] {
                    continue;
                }
                let cur = a(i0 - 1, j - 1) - u[i0] - v[j];
                if cur < minv[j] {
                    minv[j] = cur;
                    way[j] = j0;
                }
                if minv[j] < delta {
                    delta = minv[j];
                    j1 = j;
                }
            }
            for j in 0..=m {
                if used[j] {
                    u[p[j]] += delta;
                    v[j] -= delta;
                } else {
                    minv[j] -= delta;
                }
            }
            j0 = j1;
            if p[j0] == 0 {
                break;
            }
        }
        loop {
            let j1 = way[j0];
            p[j0] = p[j1];
            j0 = j1;
            if j0 == 0 {
                break;
            }
        }
    }
    let mut out = vec![None; n];
    for j in 1..=m {
        if p[j] != 0 {
            out[p[j] - 1] = Some(j - 1);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Least total cost over every injective assignment, by enumeration.
    fn brute_force(cost: &Array2<f64>) -> f64 {
        let (rows, cols) = cost.dim();
        fn rec(cost: &Array2<f64>, i: usize, used: &mut Vec<bool>, left: usize) -> f64 {
            let (rows, cols) = cost.dim();
            if left == 0 || i == rows {
                return if left == 0 { 0.0 } else { f64::INFINITY };
            }
            // Row i may be skipped only if enough rows remain for the rest.
            let mut best = if rows - i > left {
                rec(cost, i + 1, used, left)
            } else {
                f64::INFINITY
            };
            for j in 0..cols {
                if !used[j] {
                    used[j] = true;
                    best = best.min(cost[[i, j]] + rec(cost, i + 1, used, left - 1));
                    used[j] = false;
                }
            }
            best
        }
        rec(cost, 0, &mut vec![false; cols], rows.min(cols))
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]
        #[test]
        fn optimal_like_brute_force(rows in 1usize..6, cols in 1usize..6, vals in proptest::collection::vec(0u8..20, 36)) {
            let cost = Array2::from_shape_fn((rows, cols), |(i, j)| vals[i * 6 + j] as f64 * 0.25);
            let a = optimal_assignment(&cost);
            prop_assert_eq!(a.len(), rows);
            let pairs: Vec<(usize, usize)> = a.iter().enumerate().filter_map(|(i, c)| c.map(|c| (i, c))).collect();
            prop_assert_eq!(pairs.len(), rows.min(cols));
            let mut seen = vec![false; cols];
            for &(_, c) in &pairs {
                prop_assert!(!seen[c], "column {} used twice", c);
                seen[c] = true;
            }
            let total: f64 = pairs.iter().map(|&(i, c)| cost[[i, c]]).sum();
            prop_assert!((total - brute_force(&cost)).abs() < 1e-9);
        }
    }

    #[test]
    fn huge_and_non_finite_costs_still_assign() {
        let cost = ndarray::array![[f64::INFINITY, 1.0], [f64::NAN, 1e300], [2.0, 3.0]];
        let a = optimal_assignment(&cost);
        assert_eq!(a.iter().flatten().count(), 2);
        assert_eq!(a[2], Some(0)); // 2 + 1 is the only finite pairing
        assert_eq!(a[0], Some(1));
    }

    #[test]
    fn empty_inputs() {
        assert!(optimal_assignment(&Array2::zeros((0, 3))).is_empty());
        assert_eq!(optimal_assignment(&Array2::zeros((2, 0))), vec![None, None]);
    }
}
