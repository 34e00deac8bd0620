//! Time-discounted ergodic chain (DEMC; SPEC 2.3 method 5; the authors' 2025 follow-up, arXiv
//! 2503.10853, and their code's `discounted_ergodic_markov_chain`): minimise
//! `λ_max(½(P̃ + P̃ᵀ))` with `P̃ = W^{-1/2} P W^{1/2} − 2 q qᵀ` (`q = √w`), subject to `1ᵀP = 1ᵀ`,
//! `Pw = w`, `P ≥ 0`, `P = 0` off the graph.
//!
//! Unknowns: the entries of `P` on the support (as for the upper bounds), then `t`. One LMI of side
//! `n`, `tI − S ⪰ 0` with `S = ½(P̃ + P̃ᵀ)`: an off-diagonal `P_ij` has coefficient
//! `−½ √(w_j / w_i)` at `(i, j)` and `(j, i)` (one upper-triangle entry), a diagonal `P_ii` has `−1`
//! at `(i, i)`, and the constant is `+2 q qᵀ` (dense).
//!
//! Under the constraints `P̃ q = P̃ᵀ q = −q`, so `S` has the eigenvalue `−1` on `q`, and on `q⊥`
//! it is the symmetric part of `W^{-1/2} P W^{1/2} − q qᵀ`: the optimum is
//! `max(−1, numerical abscissa on q⊥)`, which bounds how fast time-discounted visit frequencies
//! approach `w` (the follow-up's argument). It can be negative.

use super::formulation::{
    Formulation, MatrixEntry, MatrixTerms, identity_entries, skeleton, stationary_equalities,
    support_entries,
};
use super::{ChainError, ChainMethod};
use crate::sequencer::RegionGraph;
use crate::sequencer::sdp::{Lmi, LmiEntry};
use nalgebra::DMatrix;

pub(crate) fn formulate(graph: &RegionGraph, w: &[f64]) -> Result<Formulation, ChainError> {
    let method = ChainMethod::DiscountedErgodic;
    let n = graph.len();
    let q: Vec<f64> = w.iter().map(|v| v.sqrt()).collect();
    let entries = support_entries(graph);
    let m = entries.len();
    let mut problem = skeleton(m);
    problem.equalities = stationary_equalities(method, graph, w, &entries)?;
    let terms: MatrixTerms = entries
        .iter()
        .enumerate()
        .map(|(v, &(i, j))| {
            let c = if i == j { -1.0 } else { -0.5 * q[j] / q[i] };
            (v, vec![(i.min(j), i.max(j), c)])
        })
        .collect();
    let constant: Vec<MatrixEntry> = (0..n)
        .flat_map(|i| {
            let q = &q;
            (i..n).map(move |j| (i, j, 2.0 * q[i] * q[j]))
        })
        .collect();
    let mut lmi_terms: Vec<(usize, Vec<LmiEntry>)> = terms
        .into_iter()
        .map(|(v, list)| {
            (
                v,
                list.into_iter()
                    .map(|(row, col, value)| LmiEntry { row, col, value })
                    .collect(),
            )
        })
        .collect();
    lmi_terms.push((m, identity_entries(n)));
    problem.lmis.push(Lmi {
        size: n,
        constant: constant
            .into_iter()
            .filter(|e| e.2 != 0.0)
            .map(|(row, col, value)| LmiEntry { row, col, value })
            .collect(),
        terms: lmi_terms,
    });
    Ok(Formulation {
        method,
        problem,
        entries: entries.iter().map(|&(i, j)| vec![(i, j, 1.0)]).collect(),
        n,
    })
}

/// `½(P̃ + P̃ᵀ)` with `P̃ = W^{-1/2} P W^{1/2} − 2 q qᵀ`: the matrix whose largest eigenvalue DEMC
/// minimises.
pub fn discounted_matrix(p: &DMatrix<f64>, w: &[f64]) -> DMatrix<f64> {
    let n = w.len();
    let q: Vec<f64> = w.iter().map(|v| v.sqrt()).collect();
    let tilde = DMatrix::from_fn(n, n, |i, j| p[(i, j)] * q[j] / q[i] - 2.0 * q[i] * q[j]);
    (&tilde + tilde.transpose()) * 0.5
}
