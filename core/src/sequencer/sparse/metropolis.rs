//! Metropolis-Hastings as a [`SparseChain`]: the closed form of the dense design
//! (`chain::metropolis`), entry for entry, in time and memory linear in the edges (no `n × n`
//! matrix, no clean-up pass: the entries are non-negative and the columns sum to 1 by construction).

use super::chain::{SparseChain, check_sparse_chain};
use crate::sequencer::RegionGraph;
use crate::sequencer::chain::{ChainError, ChainMethod, metropolis, normalise_target};

/// The Metropolis-Hastings chain for the target `weights` (normalised here) on `graph`, checked:
/// `P_ij = (1/d_j) min(1, w_i d_j / (w_j d_i))` over the `d_j` regions joined to `j` both ways, the
/// diagonal the rest. Errors as the dense design: two-way edges that do not connect the regions, or
/// no self-loops while a rejected proposal would have to stay put (by more than `stay_tolerance`).
pub fn metropolis_sparse(
    graph: &RegionGraph,
    weights: &[f64],
    stay_tolerance: f64,
) -> Result<SparseChain, ChainError> {
    let n = graph.len();
    let w = normalise_target(weights, n)?;
    let mut col_start = Vec::with_capacity(n + 1);
    col_start.push(0);
    let (mut rows, mut values) = (Vec::new(), Vec::new());
    for (j, col) in metropolis::columns(graph, &w, stay_tolerance)?
        .into_iter()
        .enumerate()
    {
        let mut entries = col.moves;
        if graph.self_loops() && col.stay > 0.0 {
            entries.push((j, col.stay));
        }
        entries.sort_unstable_by_key(|&(i, _)| i);
        for (i, v) in entries {
            rows.push(i);
            values.push(v);
        }
        col_start.push(rows.len());
    }
    let chain = SparseChain::from_columns(n, col_start, rows, values);
    check_sparse_chain(ChainMethod::MetropolisHastings, graph, &w, &chain, 1e-9)?;
    Ok(chain)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sequencer::{DesignOptions, design_chain};

    #[test]
    fn equals_the_dense_design_entry_for_entry() {
        let g = RegionGraph::grid(3, 4).unwrap();
        let w: Vec<f64> = (0..12).map(|i| 1.0 + (i * 7 % 5) as f64).collect();
        let dense = design_chain(
            &g,
            &w,
            ChainMethod::MetropolisHastings,
            &DesignOptions::default(),
        )
        .unwrap();
        let sparse = metropolis_sparse(&g, &w, 1e-9).unwrap();
        let diff = (sparse.to_dense() - &dense.p).abs().max();
        assert!(diff < 1e-15, "largest difference {diff}");
        // A grid of 3 × 4 has 17 pairs: 34 off-diagonal entries and at most 12 diagonal ones.
        assert!(sparse.nnz() <= 34 + 12 && sparse.nnz() >= 34);
    }

    #[test]
    fn no_self_loops_where_a_proposal_is_rejected() {
        let g = RegionGraph::path(3).unwrap().with_self_loops(false);
        // Region 0 proposes its one neighbour, which accepts with probability ½.
        let err = metropolis_sparse(&g, &[1.0, 1.0, 1.0], 1e-9).unwrap_err();
        assert!(
            matches!(err, ChainError::NeedsSelfLoops { region: 0, stay, .. } if (stay - 0.5).abs() < 1e-15),
            "{err}"
        );
    }
}
