//! Metropolis-Hastings (SPEC 2.3 method 1; Boyd et al. 2004 section 1.2.2 generalised to target `w`):
//! the proposal is uniform over the `d_j` regions joined to `j` both ways, and
//! `P_ij = (1/d_j) min(1, w_i d_j / (w_j d_i))`; the diagonal takes the rest. One-way edges cannot
//! be used (the acceptance ratio needs the reverse proposal). Closed form, no solver.

use super::fmrmc::require_two_way_connected;
use super::{ChainError, ChainMethod};
use crate::sequencer::RegionGraph;
use nalgebra::DMatrix;

/// One column `j` of the Metropolis-Hastings chain: the moves to `j`'s two-way neighbours
/// `(i, P_ij)`, in the graph's neighbour order, and the probability of staying (the rest, at least
/// 0; without self-loops it must be within `stay_tolerance` of 0).
pub(crate) struct Column {
    pub moves: Vec<(usize, f64)>,
    pub stay: f64,
}

/// Every column of the Metropolis-Hastings chain, or an error when the two-way edges do not
/// connect the regions, or when the graph has no self-loops but a rejected proposal would have
/// to stay put. Shared by the dense design and the sparse one (`sparse::metropolis`).
pub(crate) fn columns(
    graph: &RegionGraph,
    w: &[f64],
    stay_tolerance: f64,
) -> Result<Vec<Column>, ChainError> {
    let method = ChainMethod::MetropolisHastings;
    let n = graph.len();
    require_two_way_connected(graph, method)?;
    let neighbours: Vec<Vec<usize>> = (0..n).map(|j| graph.two_way_neighbours(j)).collect();
    let degree: Vec<f64> = neighbours.iter().map(|l| l.len() as f64).collect();
    (0..n)
        .map(|j| {
            let mut stay = 1.0;
            let moves = neighbours[j]
                .iter()
                .map(|&i| {
                    let pij = (1.0 / degree[j]) * (w[i] * degree[j] / (w[j] * degree[i])).min(1.0);
                    stay -= pij;
                    (i, pij)
                })
                .collect();
            let stay: f64 = stay.max(0.0);
            if !graph.self_loops() && stay > stay_tolerance {
                return Err(ChainError::NeedsSelfLoops {
                    method,
                    region: j,
                    stay,
                });
            }
            Ok(Column { moves, stay })
        })
        .collect()
}

/// The Metropolis-Hastings chain as a dense matrix (errors as [`columns`]).
pub(crate) fn design(
    graph: &RegionGraph,
    w: &[f64],
    stay_tolerance: f64,
) -> Result<DMatrix<f64>, ChainError> {
    let n = graph.len();
    let mut p = DMatrix::zeros(n, n);
    for (j, col) in columns(graph, w, stay_tolerance)?.into_iter().enumerate() {
        for (i, pij) in col.moves {
            p[(i, j)] = pij;
        }
        p[(j, j)] = if graph.self_loops() { col.stay } else { 0.0 };
    }
    Ok(p)
}
