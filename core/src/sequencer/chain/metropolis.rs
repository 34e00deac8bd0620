//! Metropolis-Hastings (SPEC 2.3 method 1; Boyd et al. 2004 section 1.2.2 generalised to target `w`):
//! the proposal is uniform over the `d_j` regions joined to `j` both ways, and
//! `P_ij = (1/d_j) min(1, w_i d_j / (w_j d_i))`; the diagonal takes the rest. One-way edges cannot
//! be used (the acceptance ratio needs the reverse proposal). Closed form, no solver.

use super::fmrmc::require_two_way_connected;
use super::{ChainError, ChainMethod};
use crate::sequencer::RegionGraph;
use nalgebra::DMatrix;

/// The Metropolis-Hastings chain, or an error when the two-way edges do not connect the regions, or
/// when the graph has no self-loops but a rejected proposal would have to stay put.
pub(crate) fn design(
    graph: &RegionGraph,
    w: &[f64],
    stay_tolerance: f64,
) -> Result<DMatrix<f64>, ChainError> {
    let method = ChainMethod::MetropolisHastings;
    let n = graph.len();
    require_two_way_connected(graph, method)?;
    let neighbours: Vec<Vec<usize>> = (0..n).map(|j| graph.two_way_neighbours(j)).collect();
    let degree: Vec<f64> = neighbours.iter().map(|l| l.len() as f64).collect();
    let mut p = DMatrix::zeros(n, n);
    for j in 0..n {
        let mut stay = 1.0;
        for &i in &neighbours[j] {
            let pij = (1.0 / degree[j]) * (w[i] * degree[j] / (w[j] * degree[i])).min(1.0);
            p[(i, j)] = pij;
            stay -= pij;
        }
        let stay = stay.max(0.0);
        if !graph.self_loops() && stay > stay_tolerance {
            return Err(ChainError::NeedsSelfLoops {
                method,
                region: j,
                stay,
            });
        }
        p[(j, j)] = if graph.self_loops() { stay } else { 0.0 };
    }
    Ok(p)
}
