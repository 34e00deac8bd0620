//! Modified upper bound (SPEC 2.3 method 4, the paper's method): minimise
//! `‖W^{-1/2} P W^{1/2} − q qᵀ‖₂` (`q = √w`) subject to `1ᵀP = 1ᵀ`, `Pw = w`, `P ≥ 0`, `P = 0` off
//! the graph.
//!
//! Unknowns: the entries of `P` on the support, then `t`. LMI: `[[tI, A], [Aᵀ, tI]] ⪰ 0` with
//! `A = W^{-1/2} P W^{1/2} − q qᵀ`: `P_ij` has coefficient `√(w_j / w_i)` at `(i, n + j)`, the
//! constant is `−q_i q_j` there.
//!
//! Under the constraints `A q = 0` and `qᵀ A = 0`, so `‖A‖₂` is the norm of `A` on `q⊥`; projecting
//! the LMI onto `q⊥` would shrink it to side `2(n − 1)` but make every coefficient matrix dense, which
//! costs every solver more than the two rows it saves, so the LMI stays sparse at side `2n`.

use super::formulation::{
    Formulation, MatrixEntry, MatrixTerms, skeleton, spectral_norm_lmi, stationary_equalities,
    support_entries,
};
use super::{ChainError, ChainMethod};
use crate::sequencer::RegionGraph;

pub(crate) fn formulate(graph: &RegionGraph, w: &[f64]) -> Result<Formulation, ChainError> {
    let method = ChainMethod::ModifiedUpperBound;
    let n = graph.len();
    let q: Vec<f64> = w.iter().map(|v| v.sqrt()).collect();
    let entries = support_entries(graph);
    let m = entries.len();
    let mut problem = skeleton(m);
    problem.equalities = stationary_equalities(method, graph, w, &entries)?;
    let constant: Vec<MatrixEntry> = (0..n)
        .flat_map(|i| {
            let q = &q;
            (0..n).map(move |j| (i, j, -q[i] * q[j]))
        })
        .collect();
    let terms: MatrixTerms = entries
        .iter()
        .enumerate()
        .map(|(v, &(i, j))| (v, vec![(i, j, q[j] / q[i])]))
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
