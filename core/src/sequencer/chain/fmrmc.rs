//! FMRMC, the fastest mixing reversible Markov chain (SPEC 2.3 method 2, Boyd et al. 2004 section 6):
//! minimise `‖W^{-1/2} P W^{1/2} − q qᵀ‖₂` subject to `P W = W Pᵀ`, `1ᵀP = 1ᵀ`, `P ≥ 0`, `P = 0` off
//! the graph.
//!
//! Exact reduction: detailed balance `P_ij w_j = P_ji w_i` says that `A = W^{-1/2} P W^{1/2}` is
//! symmetric (`A_ij = P_ij √(w_j/w_i)`), so one unknown `s = A_ij = A_ji` per pair joined both ways
//! carries both `P_ij = s √(w_i/w_j)` and `P_ji = s √(w_j/w_i)`; one-way edges get 0 (they cannot be
//! balanced). With self-loops, the diagonal `d_j = P_jj = A_jj` is an unknown too. `Pw = w` follows
//! from detailed balance and the column sums, so it is not imposed. `P ≥ 0` is `s ≥ 0`, `d ≥ 0`.
//!
//! `A − qqᵀ` is symmetric, so `‖A − qqᵀ‖₂ ≤ t` is the pair of side-`n` LMIs `tI − (A − qqᵀ) ⪰ 0` and
//! `tI + (A − qqᵀ) ⪰ 0` (half the side of the general form), and the optimum is the exact SLEM.
//!
//! Equalities: the column sums, which in the flows `y_ij = P_ij w_j` read `Σ_i y_ij = w_j`, the
//! incidence matrix of the two-way graph (plus one column per self-loop). It has full rank unless the
//! graph is bipartite and has no self-loops; then the rows of one side sum to those of the other, one
//! row is dropped, and the target must put equal mass on both sides.

use super::formulation::{
    CONSISTENCY_TOL, Formulation, MatrixEntry, identity_entries, infeasible, skeleton,
};
use super::{ChainError, ChainMethod};
use crate::sequencer::RegionGraph;
use crate::sequencer::sdp::{Equality, Lmi, LmiEntry};

/// The pairs `(a, b)`, `a < b`, joined both ways.
pub(crate) fn two_way_pairs(graph: &RegionGraph) -> Vec<(usize, usize)> {
    graph
        .edges()
        .into_iter()
        .filter(|&(a, b)| a < b && graph.has_edge(b, a))
        .collect()
}

/// Regions that the two-way edges do not connect to region 0 (empty when they connect all).
pub(crate) fn not_two_way_connected(graph: &RegionGraph) -> Vec<usize> {
    let n = graph.len();
    let mut seen = vec![false; n];
    let mut stack = vec![0];
    seen[0] = true;
    while let Some(a) = stack.pop() {
        for b in graph.two_way_neighbours(a) {
            if !seen[b] {
                seen[b] = true;
                stack.push(b);
            }
        }
    }
    (0..n).filter(|&i| !seen[i]).collect()
}

/// `Ok` when the two-way edges connect every region, else the error of `method` naming the
/// regions they leave out (FMRMC and Metropolis-Hastings move only along two-way edges).
pub(crate) fn require_two_way_connected(
    graph: &RegionGraph,
    method: ChainMethod,
) -> Result<(), ChainError> {
    let unreachable = not_two_way_connected(graph);
    if unreachable.is_empty() {
        return Ok(());
    }
    Err(ChainError::NotTwoWayConnected {
        method,
        detail: graph.list(&unreachable),
        regions: unreachable,
    })
}

pub(crate) fn formulate(graph: &RegionGraph, w: &[f64]) -> Result<Formulation, ChainError> {
    let method = ChainMethod::Fmrmc;
    let n = graph.len();
    require_two_way_connected(graph, method)?;
    let q: Vec<f64> = w.iter().map(|v| v.sqrt()).collect();
    let pairs = two_way_pairs(graph);
    let n_pairs = pairs.len();
    let n_diag = if graph.self_loops() { n } else { 0 };
    let unknowns = n_pairs + n_diag;
    let t = unknowns;
    let mut problem = skeleton(unknowns);

    let mut entries: Vec<Vec<MatrixEntry>> = Vec::with_capacity(unknowns);
    let mut columns: Vec<Equality> = (0..n)
        .map(|_| Equality {
            coeffs: Vec::new(),
            rhs: 1.0,
        })
        .collect();
    for (v, &(a, b)) in pairs.iter().enumerate() {
        let ab = q[a] / q[b];
        // P_ab (from b to a) = s √(w_a/w_b), P_ba = s √(w_b/w_a).
        entries.push(vec![(a, b, ab), (b, a, 1.0 / ab)]);
        columns[b].coeffs.push((v, ab));
        columns[a].coeffs.push((v, 1.0 / ab));
    }
    for (j, column) in columns.iter_mut().enumerate().take(n_diag) {
        entries.push(vec![(j, j, 1.0)]);
        column.coeffs.push((n_pairs + j, 1.0));
    }

    if !graph.self_loops() {
        // Two-colour the (connected) two-way graph; bipartite means one redundant row.
        let mut colour = vec![usize::MAX; n];
        colour[0] = 0;
        let mut stack = vec![0];
        let mut bipartite = true;
        while let Some(a) = stack.pop() {
            for b in graph.two_way_neighbours(a) {
                if colour[b] == usize::MAX {
                    colour[b] = 1 - colour[a];
                    stack.push(b);
                } else if colour[b] == colour[a] {
                    bipartite = false;
                }
            }
        }
        if bipartite {
            let side: Vec<usize> = (0..n).filter(|&i| colour[i] == 0).collect();
            let other: Vec<usize> = (0..n).filter(|&i| colour[i] == 1).collect();
            let m0: f64 = side.iter().map(|&i| w[i]).sum();
            let m1: f64 = other.iter().map(|&i| w[i]).sum();
            if (m0 - m1).abs() > CONSISTENCY_TOL * (1.0 + m0.max(m1)) {
                return Err(infeasible(
                    method,
                    format!(
                        "without self-loops the two-way graph is bipartite and a reversible chain alternates \
                         between {} and {}, so their target weights must sum alike ({m0:.6} vs {m1:.6})",
                        graph.list(&side),
                        graph.list(&other)
                    ),
                ));
            }
            columns.pop();
        }
    }
    problem.equalities = columns;

    // ±(A − qqᵀ) blocks.
    for sign in [-1.0, 1.0] {
        let mut terms: Vec<(usize, Vec<LmiEntry>)> = Vec::with_capacity(unknowns + 1);
        for (v, &(a, b)) in pairs.iter().enumerate() {
            terms.push((
                v,
                vec![LmiEntry {
                    row: a,
                    col: b,
                    value: sign,
                }],
            ));
        }
        for j in 0..n_diag {
            terms.push((
                n_pairs + j,
                vec![LmiEntry {
                    row: j,
                    col: j,
                    value: sign,
                }],
            ));
        }
        terms.push((t, identity_entries(n)));
        let constant = (0..n)
            .flat_map(|c| {
                let q = &q;
                (0..=c).map(move |r| LmiEntry {
                    row: r,
                    col: c,
                    value: -sign * q[r] * q[c],
                })
            })
            .collect();
        problem.lmis.push(Lmi {
            size: n,
            constant,
            terms,
        });
    }
    Ok(Formulation {
        method,
        problem,
        entries,
        n,
    })
}
