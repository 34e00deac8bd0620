//! What the three convex designs share: the [`Formulation`] (a [`ConicProblem`] plus the map from its
//! variables back to the entries of `P`), a union-find for the rank of the equality systems, and the
//! spectral-norm LMI builders.
//!
//! Conventions of every formulation: the variables are the free entries of `P` (after any exact
//! reduction), then `t` last; the objective is `t`; the orthant holds every variable but `t`; the
//! equalities are linearly independent (the redundant rows are found from the structure and dropped,
//! after checking that they are consistent, see the method modules).

use super::{ChainError, ChainMethod};
use crate::sequencer::RegionGraph;
use crate::sequencer::sdp::{ConicProblem, Lmi, LmiEntry};
use nalgebra::DMatrix;

/// An entry `(i, j, c)`: coefficient `c` at row `i`, column `j` of an `n × n` matrix.
pub type MatrixEntry = (usize, usize, f64);

/// `(variable, entries of its coefficient matrix)`.
pub(crate) type MatrixTerms = Vec<(usize, Vec<MatrixEntry>)>;

/// A chain design written as a conic programme.
#[derive(Clone, Debug, PartialEq)]
pub struct Formulation {
    pub method: ChainMethod,
    /// `minimise t` subject to the design's constraints; `t` is the last variable.
    pub problem: ConicProblem,
    /// `entries[v]`: the entries `(i, j, c)` of `P` that variable `v` sets, `P[(i, j)] += c · x_v`.
    /// One entry per variable, except FMRMC's pair variables (two: `P_ij` and `P_ji`).
    pub entries: Vec<Vec<MatrixEntry>>,
    /// Number of regions.
    pub n: usize,
}

impl Formulation {
    /// Index of `t`.
    pub fn t_index(&self) -> usize {
        self.problem.n_vars - 1
    }

    /// `P` from a solution vector.
    pub fn chain_matrix(&self, x: &[f64]) -> DMatrix<f64> {
        let mut p = DMatrix::zeros(self.n, self.n);
        for (v, list) in self.entries.iter().enumerate() {
            for &(i, j, c) in list {
                p[(i, j)] += c * x[v];
            }
        }
        p
    }
}

/// The unknown entries of `P` on the support of `graph` for the non-reversible designs (UB, MUB):
/// every edge `j -> i` and, with self-loops, every diagonal entry; ordered by column `j`, then row `i`.
pub(crate) fn support_entries(graph: &crate::sequencer::RegionGraph) -> Vec<(usize, usize)> {
    let mut list = Vec::new();
    for j in 0..graph.len() {
        let mut rows: Vec<usize> = graph.out_neighbours(j).to_vec();
        if graph.self_loops() {
            rows.push(j);
            rows.sort_unstable();
        }
        list.extend(rows.into_iter().map(|i| (i, j)));
    }
    list
}

/// Minimal union-find over `0..n`.
pub(crate) struct UnionFind {
    parent: Vec<usize>,
}

impl UnionFind {
    pub fn new(n: usize) -> Self {
        Self {
            parent: (0..n).collect(),
        }
    }

    pub fn find(&mut self, mut a: usize) -> usize {
        while self.parent[a] != a {
            self.parent[a] = self.parent[self.parent[a]];
            a = self.parent[a];
        }
        a
    }

    pub fn union(&mut self, a: usize, b: usize) {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra != rb {
            self.parent[ra.max(rb)] = ra.min(rb);
        }
    }
}

/// Upper-triangle entries `(r, c, v)` of `[[tI, A], [Aᵀ, tI]]`'s off-diagonal block for `A`'s entry
/// `(i, j)` (side `n` of `A`): the block entry is at `(i, n + j)`, always above the diagonal.
pub(crate) fn norm_block_entry(n: usize, i: usize, j: usize, value: f64) -> LmiEntry {
    LmiEntry {
        row: i,
        col: n + j,
        value,
    }
}

/// `t`'s coefficient in a block `tI` of side `size`.
pub(crate) fn identity_entries(size: usize) -> Vec<LmiEntry> {
    (0..size)
        .map(|k| LmiEntry {
            row: k,
            col: k,
            value: 1.0,
        })
        .collect()
}

/// `‖A(x)‖₂ ≤ t` as the LMI `[[tI, A],[Aᵀ, tI]] ⪰ 0` of side `2n`, for `A(x) = A0 + Σ_v x_v A_v`
/// given by `constant` (entries `(i, j, a)` of `A0`) and `terms` (`(v, entries of A_v)`).
pub(crate) fn spectral_norm_lmi(
    n: usize,
    t: usize,
    constant: &[MatrixEntry],
    terms: &[(usize, Vec<MatrixEntry>)],
) -> Lmi {
    let mut lmi_terms: Vec<(usize, Vec<LmiEntry>)> = terms
        .iter()
        .map(|(v, list)| {
            (
                *v,
                list.iter()
                    .map(|&(i, j, a)| norm_block_entry(n, i, j, a))
                    .collect(),
            )
        })
        .collect();
    lmi_terms.push((t, identity_entries(2 * n)));
    Lmi {
        size: 2 * n,
        constant: constant
            .iter()
            .filter(|e| e.2 != 0.0)
            .map(|&(i, j, a)| norm_block_entry(n, i, j, a))
            .collect(),
        terms: lmi_terms,
    }
}

/// The norm-bound designs (UB and MUB): minimise `t ≥ ‖A‖₂` over the entries of `P` on the
/// support, with `A_ij = coefficient(i, j) · P_ij + constant(i, j)`, subject to the column sums,
/// `Pw = w` and `P ≥ 0`.
pub(crate) fn norm_bound_formulation(
    method: ChainMethod,
    graph: &RegionGraph,
    w: &[f64],
    constant: impl Fn(usize, usize) -> f64,
    coefficient: impl Fn(usize, usize) -> f64,
) -> Result<Formulation, ChainError> {
    let n = graph.len();
    let entries = support_entries(graph);
    let m = entries.len();
    let mut problem = skeleton(m);
    problem.equalities = stationary_equalities(method, graph, w, &entries)?;
    let constant = &constant;
    let constant: Vec<MatrixEntry> = (0..n)
        .flat_map(|i| (0..n).map(move |j| (i, j, constant(i, j))))
        .collect();
    let terms: MatrixTerms = entries
        .iter()
        .enumerate()
        .map(|(v, &(i, j))| (v, vec![(i, j, coefficient(i, j))]))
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

/// Builds the shared skeleton: `n_vars = unknowns + 1`, objective `t`, orthant on the unknowns.
pub(crate) fn skeleton(unknowns: usize) -> ConicProblem {
    let mut objective = vec![0.0; unknowns + 1];
    objective[unknowns] = 1.0;
    ConicProblem {
        n_vars: unknowns + 1,
        objective,
        equalities: Vec::new(),
        nonneg: (0..unknowns).collect(),
        lmis: Vec::new(),
    }
}

/// Relative tolerance for the consistency of a dropped (structurally redundant) equality.
pub(crate) const CONSISTENCY_TOL: f64 = 1e-12;

/// The error for a target that no chain on this support can have as stationary distribution.
pub(crate) fn infeasible(method: ChainMethod, reason: String) -> ChainError {
    ChainError::Infeasible { method, reason }
}

/// The equalities of the non-reversible designs (UB, MUB) on the unknowns `entries` (`x_v = P_ij`):
/// column sums `Σ_i P_ij = 1` for every `j`, then `Σ_j P_ij w_j = w_i` for every `i`, with the
/// structurally redundant rows dropped.
///
/// Rank: in the flows `y_ij = P_ij w_j` the rows read `Σ_i y_ij = w_j` (column `j`) and
/// `Σ_j y_ij = w_i` (row `i`): the incidence matrix of the bipartite graph joining row node `i` to
/// column node `j` for every unknown `(i, j)`. Its rank is the number of nodes minus the number of
/// connected components, and within a component the row equations sum to the column equations. So
/// each component holds one redundant row (we drop its lowest-numbered `Pw = w` row), which is
/// consistent only if the component's rows and columns carry the same target mass. With self-loops
/// there is one component; without them several can appear (a directed cycle has one per edge), and
/// unequal mass means no chain on this graph has stationary distribution `w`.
pub(crate) fn stationary_equalities(
    method: ChainMethod,
    graph: &crate::sequencer::RegionGraph,
    w: &[f64],
    entries: &[(usize, usize)],
) -> Result<Vec<crate::sequencer::sdp::Equality>, ChainError> {
    use crate::sequencer::sdp::Equality;
    let n = w.len();
    let mut uf = UnionFind::new(2 * n);
    for &(i, j) in entries {
        uf.union(i, n + j);
    }
    let mut equalities: Vec<Equality> = (0..n)
        .map(|_| Equality {
            coeffs: Vec::new(),
            rhs: 1.0,
        })
        .collect();
    let mut row_eqs: Vec<Equality> = (0..n)
        .map(|i| Equality {
            coeffs: Vec::new(),
            rhs: w[i],
        })
        .collect();
    for (v, &(i, j)) in entries.iter().enumerate() {
        equalities[j].coeffs.push((v, 1.0));
        row_eqs[i].coeffs.push((v, w[j]));
    }
    // Components: root -> (rows, columns).
    let mut comps: std::collections::BTreeMap<usize, (Vec<usize>, Vec<usize>)> = Default::default();
    for i in 0..n {
        comps.entry(uf.find(i)).or_default().0.push(i);
    }
    for j in 0..n {
        comps.entry(uf.find(n + j)).or_default().1.push(j);
    }
    let mut dropped = vec![false; n];
    for (rows, cols) in comps.values() {
        let mass_rows: f64 = rows.iter().map(|&i| w[i]).sum();
        let mass_cols: f64 = cols.iter().map(|&j| w[j]).sum();
        if (mass_rows - mass_cols).abs() > CONSISTENCY_TOL * (1.0 + mass_rows.max(mass_cols)) {
            return Err(infeasible(
                method,
                format!(
                    "without self-loops, {} move only into {}, which are entered only from them, so their target \
                     weights must sum alike ({mass_cols:.6} vs {mass_rows:.6})",
                    graph.list(cols),
                    graph.list(rows)
                ),
            ));
        }
        if let Some(&first) = rows.first() {
            dropped[first] = true;
        }
    }
    equalities.extend(
        row_eqs
            .into_iter()
            .enumerate()
            .filter(|(i, _)| !dropped[*i])
            .map(|(_, e)| e),
    );
    Ok(equalities)
}
