//! Upper bound (SPEC 2.3 method 3, the paper's equation (Weilandt)): minimise `‖P − w1ᵀ‖₂` subject to
//! `1ᵀP = 1ᵀ`, `Pw = w`, `P ≥ 0`, `P = 0` off the graph.
//!
//! Unknowns: the entries of `P` on the support (edges and, with self-loops, the diagonal), then `t`.
//! LMI: `[[tI, A], [Aᵀ, tI]] ⪰ 0` with `A = P − w1ᵀ` (side `2n`): `P_ij` has coefficient 1 at
//! `(i, n + j)`, the constant is `−w_i` there.

use super::formulation::{
    Formulation, MatrixEntry, MatrixTerms, skeleton, spectral_norm_lmi, stationary_equalities,
    support_entries,
};
use super::{ChainError, ChainMethod};
use crate::sequencer::RegionGraph;

pub(crate) fn formulate(graph: &RegionGraph, w: &[f64]) -> Result<Formulation, ChainError> {
    let method = ChainMethod::UpperBound;
    let n = graph.len();
    let entries = support_entries(graph);
    let m = entries.len();
    let mut problem = skeleton(m);
    problem.equalities = stationary_equalities(method, graph, w, &entries)?;
    let constant: Vec<MatrixEntry> = (0..n)
        .flat_map(|i| (0..n).map(move |j| (i, j, -w[i])))
        .collect();
    let terms: MatrixTerms = entries
        .iter()
        .enumerate()
        .map(|(v, &(i, j))| (v, vec![(i, j, 1.0)]))
        .collect();
    problem
        .lmis
        .push(spectral_norm_lmi(n, m, &constant, &terms));
    Ok(Formulation {
        method,
        problem,
        entries: entries.iter().map(|&(i, j)| vec![(i, j, 1.0)]).collect(),
        n,
    })
}
