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

/// A [`ConicProblem`] whose sizes or indices do not fit together.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ProblemError {
    #[error("objective has {got} coefficients, the problem has {n_vars} variables")]
    ObjectiveLength { got: usize, n_vars: usize },
    #[error("{what} refers to variable {index}, the problem has {n_vars} variables")]
    VariableOutOfRange {
        what: &'static str,
        index: usize,
        n_vars: usize,
    },
    #[error(
        "LMI block {block} (side {size}) has an entry at ({row}, {col}): outside the block or below the diagonal"
    )]
    LmiEntryOutOfRange {
        block: usize,
        size: usize,
        row: usize,
        col: usize,
    },
    #[error("{what} holds a non-finite number")]
    NotFinite { what: &'static str },
}

impl Lmi {
    /// The full symmetric matrix `C + Σ_j x_j G_j` at `x` (row-major `size × size`, both triangles).
    pub fn matrix_at(&self, x: &[f64]) -> Vec<f64> {
        let n = self.size;
        let mut m = vec![0.0; n * n];
        let mut add = |e: &LmiEntry, scale: f64| {
            m[e.row * n + e.col] += scale * e.value;
            if e.row != e.col {
                m[e.col * n + e.row] += scale * e.value;
            }
        };
        for e in &self.constant {
            add(e, 1.0);
        }
        for (j, entries) in &self.terms {
            for e in entries {
                add(e, x[*j]);
            }
        }
        m
    }
}

impl ConicProblem {
    /// Checks that every size and index fits and every number is finite.
    pub fn validate(&self) -> Result<(), ProblemError> {
        let n_vars = self.n_vars;
        if self.objective.len() != n_vars {
            return Err(ProblemError::ObjectiveLength {
                got: self.objective.len(),
                n_vars,
            });
        }
        if self.objective.iter().any(|v| !v.is_finite()) {
            return Err(ProblemError::NotFinite { what: "objective" });
        }
        let var = |what, index: usize| {
            if index < n_vars {
                Ok(())
            } else {
                Err(ProblemError::VariableOutOfRange {
                    what,
                    index,
                    n_vars,
                })
            }
        };
        for eq in &self.equalities {
            for &(j, a) in &eq.coeffs {
                var("an equality", j)?;
                if !a.is_finite() {
                    return Err(ProblemError::NotFinite {
                        what: "an equality",
                    });
                }
            }
            if !eq.rhs.is_finite() {
                return Err(ProblemError::NotFinite {
                    what: "an equality",
                });
            }
        }
        for &j in &self.nonneg {
            var("the orthant", j)?;
        }
        for (block, lmi) in self.lmis.iter().enumerate() {
            let check = |e: &LmiEntry| {
                if e.row > e.col || e.col >= lmi.size {
                    Err(ProblemError::LmiEntryOutOfRange {
                        block,
                        size: lmi.size,
                        row: e.row,
                        col: e.col,
                    })
                } else if !e.value.is_finite() {
                    Err(ProblemError::NotFinite {
                        what: "an LMI block",
                    })
                } else {
                    Ok(())
                }
            };
            for e in &lmi.constant {
                check(e)?;
            }
            for (j, entries) in &lmi.terms {
                var("an LMI block", *j)?;
                for e in entries {
                    check(e)?;
                }
            }
        }
        Ok(())
    }

    /// `cᵀ x`.
    pub fn objective_at(&self, x: &[f64]) -> f64 {
        self.objective.iter().zip(x).map(|(c, v)| c * v).sum()
    }

    /// The largest `|Σ_j a_ij x_j − b_i|` over the equalities (0 when there are none).
    pub fn max_equality_residual(&self, x: &[f64]) -> f64 {
        self.equalities
            .iter()
            .map(|eq| (eq.coeffs.iter().map(|&(j, a)| a * x[j]).sum::<f64>() - eq.rhs).abs())
            .fold(0.0, f64::max)
    }
}
