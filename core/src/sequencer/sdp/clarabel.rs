//! Clarabel as the reference (and fallback) solver of a [`ConicProblem`]. Native only: Clarabel's SDP
//! cones need BLAS/LAPACK (OpenBLAS here), which does not link on WASM.
//!
//! Clarabel solves `min ½xᵀPx + qᵀx  s.t.  Ax + s = b, s ∈ K`. We map, in this order:
//! - each equality `aᵀx = b` to a row of a `ZeroCone` (`s = b − aᵀx = 0`);
//! - each orthant variable `x_j ≥ 0` to a row `−e_j` with `b = 0` of a `NonnegativeCone` (`s = x_j`);
//! - each LMI block `C + Σ_j x_j G_j ⪰ 0` of side `n` to a `PSDTriangleCone(n)` with
//!   `s = svec(C + Σ x_j G_j)`, so `b = svec(C)` and column `j` of `A` is `−svec(G_j)`.
//!
//! `svec` is Clarabel's layout (checked against its `example_sdp.rs`): the upper triangle stacked
//! column by column, `(0,0), (0,1), (1,1), (0,2), (1,2), (2,2), …` (entry `(r, c)`, `r ≤ c`, at index
//! `c(c+1)/2 + r`), with the off-diagonal entries multiplied by `√2` so that `svec(X)ᵀsvec(Y) = tr(XY)`.

use super::problem::{ConicProblem, ConicSolution, LmiEntry, ProblemError, SolveStatus};
use ::clarabel::algebra::CscMatrix;
use ::clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, PSDTriangleConeT, SolverStatus,
    SupportedConeT, ZeroConeT,
};

/// The Clarabel settings we set explicitly (everything else is Clarabel's default).
#[derive(Clone, Debug, PartialEq)]
pub struct ClarabelSettings {
    /// Absolute duality-gap tolerance (Clarabel `tol_gap_abs`).
    pub tol_gap_abs: f64,
    /// Relative duality-gap tolerance (Clarabel `tol_gap_rel`).
    pub tol_gap_rel: f64,
    /// Primal and dual feasibility tolerance (Clarabel `tol_feas`).
    pub tol_feas: f64,
    /// Iteration limit; reaching it is [`SolveStatus::Inaccurate`].
    pub max_iter: u32,
    /// Clarabel's chordal decomposition of the PSD cones. Off by default: our LMI blocks are small
    /// and dense enough that decomposing them costs more than it saves (measured in the benchmarks).
    pub chordal_decomposition: bool,
    /// The sparse LDLᵀ factorisation Clarabel uses: `"qdldl"`, `"faer"` or `"auto"`.
    pub direct_solve_method: String,
}

impl Default for ClarabelSettings {
    fn default() -> Self {
        Self {
            tol_gap_abs: 1e-9,
            tol_gap_rel: 1e-9,
            tol_feas: 1e-9,
            max_iter: 200,
            chordal_decomposition: false,
            direct_solve_method: "qdldl".to_string(),
        }
    }
}

/// Index of upper-triangle entry `(row, col)` (`row ≤ col`) in Clarabel's column-major `svec`.
pub fn svec_index(row: usize, col: usize) -> usize {
    debug_assert!(row <= col);
    col * (col + 1) / 2 + row
}

/// The `svec` scale of an entry: 1 on the diagonal, `√2` off it.
fn svec_scale(e: &LmiEntry) -> f64 {
    if e.row == e.col {
        1.0
    } else {
        std::f64::consts::SQRT_2
    }
}

/// Solves `problem` with Clarabel. A malformed problem is an error; every way the solve itself can end
/// is a [`ConicSolution`] whose `status` says how (Clarabel's `AlmostSolved`, `MaxIterations`,
/// `MaxTime`, `InsufficientProgress` all map to [`SolveStatus::Inaccurate`]).
pub fn solve(
    problem: &ConicProblem,
    settings: &ClarabelSettings,
) -> Result<ConicSolution, ProblemError> {
    problem.validate()?;
    let n = problem.n_vars;

    // Triplets of A, and b, row by row in cone order.
    let mut rows = Vec::new();
    let mut cols = Vec::new();
    let mut vals = Vec::new();
    let mut b = Vec::new();
    let mut cones: Vec<SupportedConeT<f64>> = Vec::new();

    if !problem.equalities.is_empty() {
        for eq in &problem.equalities {
            let r = b.len();
            for &(j, a) in &eq.coeffs {
                rows.push(r);
                cols.push(j);
                vals.push(a);
            }
            b.push(eq.rhs);
        }
        cones.push(ZeroConeT(problem.equalities.len()));
    }
    if !problem.nonneg.is_empty() {
        for &j in &problem.nonneg {
            rows.push(b.len());
            cols.push(j);
            vals.push(-1.0);
            b.push(0.0);
        }
        cones.push(NonnegativeConeT(problem.nonneg.len()));
    }
    for lmi in &problem.lmis {
        let base = b.len();
        let len = lmi.size * (lmi.size + 1) / 2;
        b.resize(base + len, 0.0);
        for e in &lmi.constant {
            b[base + svec_index(e.row, e.col)] += svec_scale(e) * e.value;
        }
        for (j, entries) in &lmi.terms {
            for e in entries {
                rows.push(base + svec_index(e.row, e.col));
                cols.push(*j);
                vals.push(-svec_scale(e) * e.value);
            }
        }
        cones.push(PSDTriangleConeT(lmi.size));
    }

    let m = b.len();
    let a = CscMatrix::new_from_triplets(m, n, rows, cols, vals);
    let p = CscMatrix::zeros((n, n));
    let clarabel_settings = DefaultSettings {
        verbose: false,
        tol_gap_abs: settings.tol_gap_abs,
        tol_gap_rel: settings.tol_gap_rel,
        tol_feas: settings.tol_feas,
        max_iter: settings.max_iter,
        chordal_decomposition_enable: settings.chordal_decomposition,
        direct_solve_method: settings.direct_solve_method.clone(),
        ..DefaultSettings::default()
    };
    let mut solver =
        match DefaultSolver::new(&p, &problem.objective, &a, &b, &cones, clarabel_settings) {
            Ok(s) => s,
            // Dimensions were validated above; what is left is a settings error (e.g. an unknown
            // `direct_solve_method`), reported as a numerical failure of the solve.
            Err(_) => {
                return Ok(ConicSolution {
                    x: vec![f64::NAN; n],
                    objective: f64::NAN,
                    iterations: 0,
                    status: SolveStatus::NumericalError,
                });
            }
        };
    solver.solve();
    let sol = &solver.solution;
    Ok(ConicSolution {
        x: sol.x.clone(),
        objective: sol.obj_val,
        iterations: sol.iterations as usize,
        status: map_status(sol.status),
    })
}

/// Clarabel's status in our terms.
fn map_status(status: SolverStatus) -> SolveStatus {
    match status {
        SolverStatus::Solved => SolveStatus::Solved,
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
            SolveStatus::PrimalInfeasible
        }
        SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => {
            SolveStatus::DualInfeasible
        }
        SolverStatus::NumericalError => SolveStatus::NumericalError,
        SolverStatus::AlmostSolved
        | SolverStatus::MaxIterations
        | SolverStatus::MaxTime
        | SolverStatus::InsufficientProgress
        | SolverStatus::CallbackTerminated
        | SolverStatus::Unsolved => SolveStatus::Inaccurate,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sequencer::sdp::problem::{Equality, Lmi};

    fn entry(row: usize, col: usize, value: f64) -> LmiEntry {
        LmiEntry { row, col, value }
    }

    #[test]
    fn svec_layout_is_column_major_upper_triangle() {
        let order: Vec<(usize, usize)> =
            (0..3).flat_map(|c| (0..=c).map(move |r| (r, c))).collect();
        for (k, &(r, c)) in order.iter().enumerate() {
            assert_eq!(svec_index(r, c), k);
        }
    }

    /// minimise t  s.t.  [[t, 1], [1, t]] ⪰ 0  →  t = 1 (eigenvalues t ± 1).
    #[test]
    fn two_by_two_lmi_has_optimum_one() {
        let problem = ConicProblem {
            n_vars: 1,
            objective: vec![1.0],
            equalities: vec![],
            nonneg: vec![],
            lmis: vec![Lmi {
                size: 2,
                constant: vec![entry(0, 1, 1.0)],
                terms: vec![(0, vec![entry(0, 0, 1.0), entry(1, 1, 1.0)])],
            }],
        };
        let sol = solve(&problem, &ClarabelSettings::default()).unwrap();
        assert_eq!(sol.status, SolveStatus::Solved);
        assert!((sol.x[0] - 1.0).abs() < 1e-7, "t = {}", sol.x[0]);
        assert!((sol.objective - 1.0).abs() < 1e-7);
    }

    /// minimise t  s.t.  tI − M ⪰ 0  →  t = λ_max(M), for a fixed symmetric 3×3 M whose largest
    /// eigenvalue is known: M = [[2, 1, 0], [1, 2, 1], [0, 1, 2]] has eigenvalues 2 − √2, 2, 2 + √2.
    #[test]
    fn max_eigenvalue_problem() {
        let m = [[2.0, 1.0, 0.0], [1.0, 2.0, 1.0], [0.0, 1.0, 2.0]];
        let mut constant = Vec::new();
        for (c, row_c) in m.iter().enumerate() {
            for r in 0..=c {
                if row_c[r] != 0.0 {
                    constant.push(entry(r, c, -m[r][c]));
                }
            }
        }
        let problem = ConicProblem {
            n_vars: 1,
            objective: vec![1.0],
            equalities: vec![],
            nonneg: vec![],
            lmis: vec![Lmi {
                size: 3,
                constant,
                terms: vec![(0, (0..3).map(|i| entry(i, i, 1.0)).collect())],
            }],
        };
        let sol = solve(&problem, &ClarabelSettings::default()).unwrap();
        assert_eq!(sol.status, SolveStatus::Solved);
        let expected = 2.0 + std::f64::consts::SQRT_2;
        assert!((sol.objective - expected).abs() < 1e-7, "{}", sol.objective);
    }

    /// Equalities, orthant and LMI together: minimise x0 + x1 s.t. x0 − x1 = 0, x ≥ 0,
    /// [[x0, 1], [1, x1]] ⪰ 0 (so x0·x1 ≥ 1) → x0 = x1 = 1, objective 2.
    /// A second run maximises an off-diagonal entry: minimise −y s.t. [[1, y], [y, 1]] ⪰ 0 → y = 1
    /// (tests the √2 scaling of a variable's off-diagonal coefficient).
    #[test]
    fn equalities_orthant_and_off_diagonal_coefficients() {
        let problem = ConicProblem {
            n_vars: 2,
            objective: vec![1.0, 1.0],
            equalities: vec![Equality {
                coeffs: vec![(0, 1.0), (1, -1.0)],
                rhs: 0.0,
            }],
            nonneg: vec![0, 1],
            lmis: vec![Lmi {
                size: 2,
                constant: vec![entry(0, 1, 1.0)],
                terms: vec![(0, vec![entry(0, 0, 1.0)]), (1, vec![entry(1, 1, 1.0)])],
            }],
        };
        let sol = solve(&problem, &ClarabelSettings::default()).unwrap();
        assert_eq!(sol.status, SolveStatus::Solved);
        assert!((sol.objective - 2.0).abs() < 1e-7);
        assert!((sol.x[0] - 1.0).abs() < 1e-6 && (sol.x[1] - 1.0).abs() < 1e-6);

        let off = ConicProblem {
            n_vars: 1,
            objective: vec![-1.0],
            equalities: vec![],
            nonneg: vec![],
            lmis: vec![Lmi {
                size: 2,
                constant: vec![entry(0, 0, 1.0), entry(1, 1, 1.0)],
                terms: vec![(0, vec![entry(0, 1, 1.0)])],
            }],
        };
        let sol = solve(&off, &ClarabelSettings::default()).unwrap();
        assert_eq!(sol.status, SolveStatus::Solved);
        assert!((sol.x[0] - 1.0).abs() < 1e-7, "y = {}", sol.x[0]);
    }

    #[test]
    fn infeasible_problem_is_reported() {
        // x ≥ 0 and x = −1.
        let problem = ConicProblem {
            n_vars: 1,
            objective: vec![1.0],
            equalities: vec![Equality {
                coeffs: vec![(0, 1.0)],
                rhs: -1.0,
            }],
            nonneg: vec![0],
            lmis: vec![],
        };
        let sol = solve(&problem, &ClarabelSettings::default()).unwrap();
        assert_eq!(sol.status, SolveStatus::PrimalInfeasible);
    }

    #[test]
    fn malformed_problem_is_an_error() {
        let problem = ConicProblem {
            n_vars: 1,
            objective: vec![1.0],
            nonneg: vec![3],
            ..ConicProblem::default()
        };
        assert!(matches!(
            solve(&problem, &ClarabelSettings::default()),
            Err(ProblemError::VariableOutOfRange { index: 3, .. })
        ));
    }
}
