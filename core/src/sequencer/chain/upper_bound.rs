//! Upper bound (SPEC 2.3 method 3, the paper's equation (Weilandt)): minimise `‖P − w1ᵀ‖₂` subject to
//! `1ᵀP = 1ᵀ`, `Pw = w`, `P ≥ 0`, `P = 0` off the graph.
//!
//! Unknowns: the entries of `P` on the support (edges and, with self-loops, the diagonal), then `t`.
//! LMI: `[[tI, A], [Aᵀ, tI]] ⪰ 0` with `A = P − w1ᵀ` (side `2n`): `P_ij` has coefficient 1 at
//! `(i, n + j)`, the constant is `−w_i` there.

use super::formulation::{Formulation, norm_bound_formulation};
use super::{ChainError, ChainMethod};
use crate::sequencer::RegionGraph;

pub(crate) fn formulate(graph: &RegionGraph, w: &[f64]) -> Result<Formulation, ChainError> {
    norm_bound_formulation(ChainMethod::UpperBound, graph, w, |i, _| -w[i], |_, _| 1.0)
}
