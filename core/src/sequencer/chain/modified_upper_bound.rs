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

use super::formulation::{Formulation, norm_bound_formulation};
use super::{ChainError, ChainMethod};
use crate::sequencer::RegionGraph;

pub(crate) fn formulate(graph: &RegionGraph, w: &[f64]) -> Result<Formulation, ChainError> {
    let q: Vec<f64> = w.iter().map(|v| v.sqrt()).collect();
    norm_bound_formulation(
        ChainMethod::ModifiedUpperBound,
        graph,
        w,
        |i, j| -q[i] * q[j],
        |i, j| q[j] / q[i],
    )
}
