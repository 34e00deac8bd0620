//! A column-stochastic chain stored by columns (compressed sparse columns): memory linear in the
//! edges, where [`crate::sequencer::Chain`]'s dense matrix is quadratic in the regions.

use crate::sequencer::RegionGraph;
use crate::sequencer::chain::{ChainError, ChainMethod};
use nalgebra::DMatrix;

/// `P` by columns: column `j` (the moves from region `j`) holds the rows
/// `rows[col_start[j]..col_start[j + 1]]` (ascending) with the probabilities `values[..]`.
#[derive(Clone, Debug, PartialEq)]
pub struct SparseChain {
    n: usize,
    col_start: Vec<usize>,
    rows: Vec<usize>,
    values: Vec<f64>,
}

impl SparseChain {
    /// From the compressed columns (rows ascending within each column).
    pub(crate) fn from_columns(
        n: usize,
        col_start: Vec<usize>,
        rows: Vec<usize>,
        values: Vec<f64>,
    ) -> Self {
        Self {
            n,
            col_start,
            rows,
            values,
        }
    }

    /// The nonzero pattern of a dense matrix (entries exactly 0 are left out).
    pub fn from_dense(p: &DMatrix<f64>) -> Self {
        let n = p.ncols();
        let mut col_start = vec![0];
        let (mut rows, mut values) = (Vec::new(), Vec::new());
        for j in 0..n {
            for i in 0..p.nrows() {
                if p[(i, j)] != 0.0 {
                    rows.push(i);
                    values.push(p[(i, j)]);
                }
            }
            col_start.push(rows.len());
        }
        Self::from_columns(n, col_start, rows, values)
    }

    /// Number of regions.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether the chain has no regions.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Stored entries.
    pub fn nnz(&self) -> usize {
        self.values.len()
    }

    /// Column `j`: the regions reached from `j` and their probabilities.
    pub fn column(&self, j: usize) -> (&[usize], &[f64]) {
        let r = self.col_start[j]..self.col_start[j + 1];
        (&self.rows[r.clone()], &self.values[r])
    }

    /// `P[i][j]`, the probability of moving from `j` to `i` (0 off the pattern).
    pub fn get(&self, i: usize, j: usize) -> f64 {
        let (rows, values) = self.column(j);
        rows.binary_search(&i).map_or(0.0, |k| values[k])
    }

    /// `y = P x`.
    pub fn mul_vec(&self, x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; self.n];
        for (j, &xj) in x.iter().enumerate().take(self.n) {
            let (rows, values) = self.column(j);
            for (&i, &v) in rows.iter().zip(values) {
                y[i] += v * xj;
            }
        }
        y
    }

    /// The regions that region 0 does not reach or that do not reach it by moves of positive
    /// probability (empty for an irreducible chain), as [`crate::sequencer::Chain::unreached_regions`]
    /// but in time linear in the entries.
    pub fn unreached_regions(&self) -> Vec<usize> {
        let n = self.n;
        if n == 0 {
            return Vec::new();
        }
        // Moves into each region (the rows' lists), for the backward search.
        let mut into: Vec<Vec<usize>> = vec![Vec::new(); n];
        for j in 0..n {
            let (rows, values) = self.column(j);
            for (&i, &v) in rows.iter().zip(values) {
                if v > 0.0 {
                    into[i].push(j);
                }
            }
        }
        let search = |next: &dyn Fn(usize) -> Vec<usize>| {
            let mut seen = vec![false; n];
            let mut stack = vec![0usize];
            seen[0] = true;
            while let Some(a) = stack.pop() {
                for b in next(a) {
                    if !seen[b] {
                        seen[b] = true;
                        stack.push(b);
                    }
                }
            }
            seen
        };
        let forward = search(&|a| {
            let (rows, values) = self.column(a);
            rows.iter()
                .zip(values)
                .filter(|(_, v)| **v > 0.0)
                .map(|(&i, _)| i)
                .collect()
        });
        let backward = search(&|a| into[a].clone());
        (0..n).filter(|&i| !forward[i] || !backward[i]).collect()
    }

    /// The dense matrix (for small graphs and tests).
    pub fn to_dense(&self) -> DMatrix<f64> {
        let mut p = DMatrix::zeros(self.n, self.n);
        for j in 0..self.n {
            let (rows, values) = self.column(j);
            for (&i, &v) in rows.iter().zip(values) {
                p[(i, j)] = v;
            }
        }
        p
    }
}

/// The checks of [`crate::sequencer::chain::check_chain`] on a sparse chain: finite, `P ≥ 0`,
/// only moves the graph allows, columns sum to 1, `Pw = w` and, for reversible designs, detailed
/// balance, each within `tolerance`; in time and memory linear in the entries.
pub fn check_sparse_chain(
    method: ChainMethod,
    graph: &RegionGraph,
    w: &[f64],
    p: &SparseChain,
    tolerance: f64,
) -> Result<(), ChainError> {
    let n = graph.len();
    let fail = |what: String| ChainError::Check { method, what };
    if p.len() != n || w.len() != n || p.col_start.len() != n + 1 {
        return Err(fail(format!("the chain has {} regions for {n}", p.len())));
    }
    let mut pw = vec![0.0; n];
    for (j, &wj) in w.iter().enumerate() {
        let (rows, values) = p.column(j);
        if rows.windows(2).any(|r| r[0] >= r[1]) {
            return Err(fail(format!(
                "column {j} lists a row twice or out of order"
            )));
        }
        let mut sum = 0.0;
        for (&i, &v) in rows.iter().zip(values) {
            if i >= n || !v.is_finite() || v < 0.0 {
                return Err(fail(format!(
                    "entry P[{i}][{j}] = {v} is not a probability"
                )));
            }
            if v != 0.0 && !graph.has_edge(j, i) {
                return Err(fail(format!(
                    "entry P[{i}][{j}] = {v:.3e} moves from region {j} to region {i}, which the graph does not allow"
                )));
            }
            sum += v;
            pw[i] += v * wj;
        }
        if (sum - 1.0).abs() > tolerance {
            return Err(fail(format!("column {j} sums to {sum:.12}, not 1")));
        }
    }
    for i in 0..n {
        if (pw[i] - w[i]).abs() > tolerance {
            return Err(fail(format!(
                "(Pw)[{i}] = {:.12} differs from the target {:.12}",
                pw[i], w[i]
            )));
        }
    }
    if method.is_reversible() {
        for j in 0..n {
            let (rows, values) = p.column(j);
            for (&i, &v) in rows.iter().zip(values) {
                let gap = (v * w[j] - p.get(j, i) * w[i]).abs();
                if gap > tolerance {
                    return Err(fail(format!(
                        "detailed balance fails between regions {i} and {j} by {gap:.1e}"
                    )));
                }
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dense_round_trip_products_and_checks() {
        let p = DMatrix::from_row_slice(3, 3, &[0.5, 0.25, 0.0, 0.5, 0.5, 0.5, 0.0, 0.25, 0.5]);
        let s = SparseChain::from_dense(&p);
        assert_eq!(s.nnz(), 7);
        assert_eq!(s.to_dense(), p);
        assert_eq!(s.get(1, 2), 0.5);
        assert_eq!(s.get(2, 0), 0.0);
        let w = [0.25, 0.5, 0.25];
        assert_eq!(s.mul_vec(&w), vec![0.25, 0.5, 0.25]);
        let g = RegionGraph::path(3).unwrap();
        check_sparse_chain(ChainMethod::Fmrmc, &g, &w, &s, 1e-12).unwrap();
        let mut bad = p.clone();
        bad[(0, 0)] = 0.4;
        bad[(1, 0)] = 0.6;
        let err = check_sparse_chain(
            ChainMethod::Fmrmc,
            &g,
            &w,
            &SparseChain::from_dense(&bad),
            1e-9,
        )
        .unwrap_err();
        assert!(err.to_string().contains("(Pw)[0]"), "{err}");
        let mut off = p.clone();
        off[(2, 0)] = 0.1;
        off[(1, 0)] = 0.4;
        let err = check_sparse_chain(
            ChainMethod::UpperBound,
            &g,
            &w,
            &SparseChain::from_dense(&off),
            1e-9,
        )
        .unwrap_err();
        assert!(err.to_string().contains("does not allow"), "{err}");
        // Reachability: the path chain is irreducible; cutting the moves between 1 and 2 leaves
        // region 2 unreached, as the dense chain says.
        assert!(s.unreached_regions().is_empty());
        let mut cut = p.clone();
        cut[(2, 1)] = 0.0;
        cut[(1, 1)] = 1.0;
        let sc = SparseChain::from_dense(&cut);
        assert_eq!(sc.unreached_regions(), vec![2]);
        let mut one_way = p.clone();
        one_way[(1, 2)] = 0.0;
        one_way[(2, 2)] = 1.0;
        assert_eq!(
            SparseChain::from_dense(&one_way).unreached_regions(),
            vec![2]
        );
    }
}
