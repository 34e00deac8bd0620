//! The one form every SDP solver in ergoscan accepts.
//!
//! ```text
//! minimise    cᵀ x
//! subject to  Σ_j a_ij x_j = b_i                  (equalities, sparse rows)
//!             x_j ≥ 0            for j in nonneg   (orthant)
//!             G_k(x) = C_k + Σ_j x_j G_kj ⪰ 0      (one symmetric LMI block per k)
//! ```
//! LMI blocks are stored by their upper triangle (row ≤ col) as sparse entries; the matrices are
//! symmetric, so an entry at (r, c) with r < c stands for both (r, c) and (c, r).

/// One upper-triangle entry of an LMI block: `value` at (`row`, `col`), `row <= col`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LmiEntry {
    pub row: usize,
    pub col: usize,
    pub value: f64,
}

/// A symmetric linear matrix inequality `C + Σ_j x_j G_j ⪰ 0` of side `size`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Lmi {
    pub size: usize,
    /// Upper-triangle entries of the constant matrix `C`.
    pub constant: Vec<LmiEntry>,
    /// `(j, entries)`: upper-triangle entries of the coefficient matrix `G_j` of variable `x_j`.
    /// Variables that do not appear in this block are absent.
    pub terms: Vec<(usize, Vec<LmiEntry>)>,
}

/// A sparse equality row: `Σ coeffs[(j, a)] a x_j = rhs`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Equality {
    pub coeffs: Vec<(usize, f64)>,
    pub rhs: f64,
}

/// A small conic programme: linear objective, equalities, an orthant and LMI blocks.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ConicProblem {
    pub n_vars: usize,
    pub objective: Vec<f64>,
    pub equalities: Vec<Equality>,
    /// Indices of variables constrained to be non-negative.
    pub nonneg: Vec<usize>,
    pub lmis: Vec<Lmi>,
}

/// How a solve ended. Anything but `Solved` is an error at the chain-design level.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SolveStatus {
    Solved,
    /// Stopped at the iteration limit, or accuracy only at a reduced tolerance.
    Inaccurate,
    PrimalInfeasible,
    DualInfeasible,
    NumericalError,
}

/// What a solver returns for a [`ConicProblem`].
#[derive(Clone, Debug, PartialEq)]
pub struct ConicSolution {
    pub x: Vec<f64>,
    pub objective: f64,
    pub iterations: usize,
    pub status: SolveStatus,
}
