//! Clean-up of solver round-off, and the checks every designed `P` passes before it is returned.
//!
//! Clean-up, in this order (`raw` = the matrix built from the solver's variables, which is zero off
//! the support by construction):
//! 1. **Clip**: entries in `[−clip, zero_below)` become 0 (interior-point solvers leave the entries
//!    that are 0 at the optimum at about 1e-10, and negatives of round-off size); an entry below
//!    `−clip` is an error.
//! 2. **Project** onto the equalities `1ᵀP = 1ᵀ`, `Pw = w`, moving only the positive entries, by the
//!    weighted least-squares correction `min Σ_k δ_k² / p_k` subject to `M(p + δ) = b`, i.e.
//!    `δ = D Mᵀ λ` with `(M D Mᵀ) λ = b − Mp`, `D = diag(p)`. Each entry moves in proportion to its
//!    size, so zeros stay zero (support and sparsity are kept) and small entries stay non-negative
//!    (`p_k + δ_k = p_k (1 + (Mᵀλ)_k)`); any entry that still goes below 0 is clipped.
//! 3. **Balance** (reversible designs only, FMRMC and Metropolis-Hastings): the flows `F = P W` are
//!    replaced by `(F + Fᵀ)/2`. This keeps `1ᵀP = 1ᵀ`, `Pw = w`, `P ≥ 0` and the support, and makes
//!    detailed balance exact.
//!
//! The clean-up may move no entry by more than `max_change` (default 1e-6): a bigger correction means
//! the solver did not solve the programme, and is an error. Then the checks, each within `tolerance`
//! (default 1e-9): every entry finite and `≥ 0`, zero off the graph, `|Σ_i P_ij − 1|`, `|(Pw)_i − w_i|`,
//! and for reversible designs `|P_ij w_j − P_ji w_i|`.

use super::{ChainError, ChainMethod};
use crate::sequencer::RegionGraph;
use nalgebra::DMatrix;

/// Tolerances of the clean-up and of the checks (see the module documentation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CleanupTolerances {
    /// Negative entries down to `−clip` are round-off and become 0.
    pub clip: f64,
    /// Entries below this (probabilities) become 0.
    pub zero_below: f64,
    /// The clean-up may move no entry by more than this.
    pub max_change: f64,
    /// Column sums, `Pw = w` and detailed balance must hold to this after the clean-up.
    pub tolerance: f64,
}

impl Default for CleanupTolerances {
    fn default() -> Self {
        Self {
            clip: 1e-7,
            zero_below: 1e-9,
            max_change: 1e-6,
            tolerance: 1e-9,
        }
    }
}

/// Cleans `raw` up; returns the chain and the largest change made to an entry.
pub(crate) fn clean_up(
    method: ChainMethod,
    graph: &RegionGraph,
    w: &[f64],
    raw: &DMatrix<f64>,
    tol: &CleanupTolerances,
) -> Result<(DMatrix<f64>, f64), ChainError> {
    let n = w.len();
    let fail = |what: String| ChainError::Check { method, what };
    if let Some((k, v)) = raw.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(fail(format!(
            "the solver returned a non-finite entry P[{}][{}] = {v}",
            k % n,
            k / n
        )));
    }
    // 1. Clip.
    let mut p = raw.clone();
    for j in 0..n {
        for i in 0..n {
            let v = p[(i, j)];
            if v < -tol.clip {
                return Err(fail(format!(
                    "entry P[{i}][{j}] = {v:.3e} is negative beyond round-off ({:.0e})",
                    tol.clip
                )));
            }
            if v < tol.zero_below {
                p[(i, j)] = 0.0;
            }
        }
    }
    // 2. Project onto 1ᵀP = 1ᵀ, Pw = w over the positive entries.
    let positive: Vec<(usize, usize)> = (0..n)
        .flat_map(|j| (0..n).map(move |i| (i, j)))
        .filter(|&(i, j)| p[(i, j)] > 0.0)
        .collect();
    // Rows 0..n: column sums; rows n..2n: (Pw)_i.
    let mut residual = nalgebra::DVector::zeros(2 * n);
    for j in 0..n {
        residual[j] = 1.0 - p.column(j).sum();
    }
    for i in 0..n {
        residual[n + i] = w[i] - (0..n).map(|j| p[(i, j)] * w[j]).sum::<f64>();
    }
    if residual.amax() > 0.0 {
        let mut g = DMatrix::zeros(2 * n, 2 * n);
        for &(i, j) in &positive {
            // Column of M for entry (i, j): 1 at row j, w_j at row n + i; weight p_ij.
            let d = p[(i, j)];
            g[(j, j)] += d;
            g[(j, n + i)] += d * w[j];
            g[(n + i, j)] += d * w[j];
            g[(n + i, n + i)] += d * w[j] * w[j];
        }
        let svd = g
            .try_svd(true, true, f64::EPSILON, 100_000)
            .ok_or_else(|| fail("the clean-up projection did not converge".into()))?;
        let smax = svd.singular_values.amax();
        let lambda = svd
            .solve(&residual, smax * 1e-12)
            .map_err(|e| fail(format!("the clean-up projection failed: {e}")))?;
        for &(i, j) in &positive {
            let step = p[(i, j)] * (lambda[j] + w[j] * lambda[n + i]);
            p[(i, j)] = (p[(i, j)] + step).max(0.0);
        }
    }
    // 3. Balance the flows of reversible designs.
    if method.is_reversible() {
        for j in 0..n {
            for i in 0..j {
                let f = 0.5 * (p[(i, j)] * w[j] + p[(j, i)] * w[i]);
                p[(i, j)] = f / w[j];
                p[(j, i)] = f / w[i];
            }
        }
    }
    let change = (&p - raw).amax();
    if change > tol.max_change {
        return Err(fail(format!(
            "the solver's matrix is {change:.1e} away from a chain with this target (more than {:.0e}): \
             the programme was not solved accurately",
            tol.max_change
        )));
    }
    check_chain(method, graph, w, &p, tol.tolerance)?;
    Ok((p, change))
}

/// The checks of a designed chain: finite, `P ≥ 0`, zero off the graph, columns sum to 1, `Pw = w`
/// and, for reversible designs, detailed balance, each within `tolerance`. The error says which
/// entry fails and by how much.
pub fn check_chain(
    method: ChainMethod,
    graph: &RegionGraph,
    w: &[f64],
    p: &DMatrix<f64>,
    tolerance: f64,
) -> Result<(), ChainError> {
    let n = graph.len();
    let fail = |what: String| ChainError::Check { method, what };
    if p.nrows() != n || p.ncols() != n || w.len() != n {
        return Err(fail(format!(
            "the matrix is {}×{} for {n} regions",
            p.nrows(),
            p.ncols()
        )));
    }
    for j in 0..n {
        for i in 0..n {
            let v = p[(i, j)];
            if !v.is_finite() || v < 0.0 {
                return Err(fail(format!(
                    "entry P[{i}][{j}] = {v} is not a probability"
                )));
            }
            if v != 0.0 && !graph.has_edge(j, i) {
                return Err(fail(format!(
                    "entry P[{i}][{j}] = {v:.3e} moves from region {j} to region {i}, which the graph does not allow"
                )));
            }
        }
        let sum = p.column(j).sum();
        if (sum - 1.0).abs() > tolerance {
            return Err(fail(format!("column {j} sums to {sum:.12}, not 1")));
        }
    }
    for i in 0..n {
        let pw: f64 = (0..n).map(|j| p[(i, j)] * w[j]).sum();
        if (pw - w[i]).abs() > tolerance {
            return Err(fail(format!(
                "(Pw)[{i}] = {pw:.12} differs from the target {:.12}",
                w[i]
            )));
        }
    }
    if method.is_reversible() {
        for j in 0..n {
            for i in 0..j {
                let gap = (p[(i, j)] * w[j] - p[(j, i)] * w[i]).abs();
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

    fn graph() -> RegionGraph {
        RegionGraph::path(3).unwrap()
    }

    #[test]
    fn small_round_off_is_removed_and_bounded() {
        let w = [0.25, 0.5, 0.25];
        // An exact reversible chain on the path (flows 0.125 on each edge).
        let exact = DMatrix::from_row_slice(3, 3, &[0.5, 0.25, 0.0, 0.5, 0.5, 0.5, 0.0, 0.25, 0.5]);
        check_chain(ChainMethod::Fmrmc, &graph(), &w, &exact, 1e-12).unwrap();
        let mut noisy = exact.clone();
        noisy[(0, 0)] += 3e-9;
        noisy[(1, 2)] -= 2e-9;
        noisy[(0, 2)] = -1e-10; // off-support round-off below zero: clipped
        let (clean, change) = clean_up(
            ChainMethod::Fmrmc,
            &graph(),
            &w,
            &noisy,
            &CleanupTolerances::default(),
        )
        .unwrap();
        assert!(change < 1e-8, "{change}");
        assert!((&clean - &exact).amax() < 1e-8);
        check_chain(ChainMethod::Fmrmc, &graph(), &w, &clean, 1e-14).unwrap();
    }

    #[test]
    fn big_errors_are_refused() {
        let w = [0.25, 0.5, 0.25];
        let mut bad =
            DMatrix::from_row_slice(3, 3, &[0.5, 0.25, 0.0, 0.5, 0.5, 0.5, 0.0, 0.25, 0.5]);
        bad[(0, 0)] += 1e-3;
        let err = clean_up(
            ChainMethod::ModifiedUpperBound,
            &graph(),
            &w,
            &bad,
            &CleanupTolerances::default(),
        )
        .unwrap_err();
        assert!(err.to_string().contains("away from a chain"), "{err}");
        bad[(0, 0)] = -1e-3;
        let err = clean_up(
            ChainMethod::ModifiedUpperBound,
            &graph(),
            &w,
            &bad,
            &CleanupTolerances::default(),
        )
        .unwrap_err();
        assert!(
            err.to_string().contains("negative beyond round-off"),
            "{err}"
        );
        let mut off =
            DMatrix::from_row_slice(3, 3, &[0.5, 0.25, 0.0, 0.5, 0.5, 0.5, 0.0, 0.25, 0.5]);
        off[(2, 0)] = 0.1;
        off[(1, 0)] = 0.4;
        let err = check_chain(ChainMethod::UpperBound, &graph(), &w, &off, 1e-9).unwrap_err();
        assert!(err.to_string().contains("does not allow"), "{err}");
    }
}
