//! Known optima, infeasible and unbounded programmes, and agreement with Clarabel.

use super::*;
use crate::sequencer::sdp::problem::{Equality, Lmi, LmiEntry};
use nalgebra::DMatrix;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn entry(row: usize, col: usize, value: f64) -> LmiEntry {
    LmiEntry { row, col, value }
}

fn solve_default(problem: &ConicProblem) -> ConicSolution {
    solve(problem, &DenseOptions::default()).expect("well-formed problem")
}

fn solved(problem: &ConicProblem) -> ConicSolution {
    let sol = solve_default(problem);
    assert_eq!(sol.status, SolveStatus::Solved, "{sol:?}");
    sol
}

/// Upper-triangle entries of a dense symmetric matrix (zeros dropped), scaled by `f`.
fn upper(m: &DMatrix<f64>, f: f64) -> Vec<LmiEntry> {
    let mut out = Vec::new();
    for c in 0..m.ncols() {
        for r in 0..=c {
            if m[(r, c)] != 0.0 {
                out.push(entry(r, c, f * m[(r, c)]));
            }
        }
    }
    out
}

fn random_symmetric(n: usize, rng: &mut ChaCha8Rng) -> DMatrix<f64> {
    let a = DMatrix::from_fn(n, n, |_, _| rng.random_range(-1.0..1.0));
    (&a + a.transpose()) * 0.5
}

/// A random symmetric matrix with zero trace: never definite, so `λ_max(A₀ + Σ x_i A_i)` is bounded
/// below (by `tr(A₀)/n`).
fn random_traceless(n: usize, rng: &mut ChaCha8Rng) -> DMatrix<f64> {
    let mut a = random_symmetric(n, rng);
    let t = a.trace() / n as f64;
    for i in 0..n {
        a[(i, i)] -= t;
    }
    a
}

/// minimise t s.t. [[t, a], [a, t]] ⪰ 0  →  t = |a|.
#[test]
fn two_by_two_lmi_gives_absolute_value() {
    for a in [-3.0, -0.5, 0.0, 1e-3, 1.0, 7.5] {
        let problem = ConicProblem {
            n_vars: 1,
            objective: vec![1.0],
            lmis: vec![Lmi {
                size: 2,
                constant: vec![entry(0, 1, a)],
                terms: vec![(0, vec![entry(0, 0, 1.0), entry(1, 1, 1.0)])],
            }],
            ..ConicProblem::default()
        };
        let sol = solved(&problem);
        let want = f64::abs(a);
        assert!(
            (sol.objective - want).abs() < 1e-7 * (1.0 + want),
            "a = {a}: {sol:?}"
        );
        assert!((sol.x[0] - want).abs() < 1e-7 * (1.0 + want));
    }
}

/// minimise λ_max(A₀ + Σ x_i A_i) over x: t I − A₀ − Σ x_i A_i ⪰ 0. At the optimum the largest
/// eigenvalue (nalgebra) equals t, and the objective matches Clarabel's.
#[test]
fn largest_eigenvalue_minimisation() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for trial in 0..20 {
        let n = 2 + trial % 5;
        let k = 1 + trial % 4;
        let a0 = random_symmetric(n, &mut rng);
        let ai: Vec<_> = (0..k).map(|_| random_traceless(n, &mut rng)).collect();
        let mut terms = vec![(0, (0..n).map(|i| entry(i, i, 1.0)).collect::<Vec<_>>())];
        for (i, a) in ai.iter().enumerate() {
            terms.push((i + 1, upper(a, -1.0)));
        }
        let problem = ConicProblem {
            n_vars: k + 1,
            objective: {
                let mut c = vec![0.0; k + 1];
                c[0] = 1.0;
                c
            },
            lmis: vec![Lmi {
                size: n,
                constant: upper(&a0, -1.0),
                terms,
            }],
            ..ConicProblem::default()
        };
        let sol = solve_default(&problem);
        assert_eq!(sol.status, SolveStatus::Solved, "trial {trial}: {sol:?}");
        let mut m = a0.clone();
        for (i, a) in ai.iter().enumerate() {
            m += a * sol.x[i + 1];
        }
        let lmax = m.symmetric_eigenvalues().max();
        assert!(
            (lmax - sol.objective).abs() < 1e-7,
            "trial {trial}: {lmax} vs {}",
            sol.objective
        );
        #[cfg(feature = "clarabel")]
        {
            let reference = crate::sequencer::sdp::clarabel::solve(
                &problem,
                &crate::sequencer::sdp::clarabel::ClarabelSettings::default(),
            )
            .unwrap();
            assert_eq!(reference.status, SolveStatus::Solved);
            assert!(
                (reference.objective - sol.objective).abs() < 1e-7,
                "trial {trial}: clarabel {} dense {}",
                reference.objective,
                sol.objective
            );
        }
    }
}

/// maximise x₀ + x₁ s.t. x₀ + 2x₁ + s₀ = 4, 3x₀ + x₁ + s₁ = 6, x, s ≥ 0: optimum (1.6, 1.2), 2.8.
#[test]
fn linear_programme_with_known_vertex() {
    let problem = ConicProblem {
        n_vars: 4,
        objective: vec![-1.0, -1.0, 0.0, 0.0],
        equalities: vec![
            Equality {
                coeffs: vec![(0, 1.0), (1, 2.0), (2, 1.0)],
                rhs: 4.0,
            },
            Equality {
                coeffs: vec![(0, 3.0), (1, 1.0), (3, 1.0)],
                rhs: 6.0,
            },
        ],
        nonneg: vec![0, 1, 2, 3],
        lmis: vec![],
    };
    let sol = solved(&problem);
    assert!((sol.objective + 2.8).abs() < 1e-7, "{sol:?}");
    assert!((sol.x[0] - 1.6).abs() < 1e-6 && (sol.x[1] - 1.2).abs() < 1e-6);
}

/// A degenerate LP: minimise Σ x s.t. Σ x = 1 on 5 variables with duplicated equality rows; every
/// vertex is optimal (objective 1).
#[test]
fn degenerate_lp_with_dependent_equalities() {
    let row = Equality {
        coeffs: (0..5).map(|j| (j, 1.0)).collect(),
        rhs: 1.0,
    };
    let problem = ConicProblem {
        n_vars: 5,
        objective: vec![1.0; 5],
        equalities: vec![row.clone(), row.clone(), row],
        nonneg: (0..5).collect(),
        lmis: vec![],
    };
    let sol = solved(&problem);
    assert!((sol.objective - 1.0).abs() < 1e-8);
    assert!(problem.max_equality_residual(&sol.x) < 1e-12);
}

/// Equalities, orthant and an LMI: minimise x₀ + x₁ s.t. x₀ = x₁, x ≥ 0, [[x₀, 1], [1, x₁]] ⪰ 0.
#[test]
fn equalities_orthant_and_lmi_together() {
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
    let sol = solved(&problem);
    assert!((sol.objective - 2.0).abs() < 1e-7);
    assert!((sol.x[0] - 1.0).abs() < 1e-6 && (sol.x[1] - 1.0).abs() < 1e-6);
}

#[test]
fn infeasible_programmes_are_reported() {
    // x ≥ 0 and x = −1: no free unknowns after the equalities.
    let fixed = ConicProblem {
        n_vars: 1,
        objective: vec![1.0],
        equalities: vec![Equality {
            coeffs: vec![(0, 1.0)],
            rhs: -1.0,
        }],
        nonneg: vec![0],
        lmis: vec![],
    };
    assert_eq!(solve_default(&fixed).status, SolveStatus::PrimalInfeasible);
    // x₀ + x₁ = −1, x ≥ 0: the interior-point iteration finds the certificate.
    let lp = ConicProblem {
        n_vars: 2,
        objective: vec![1.0, 2.0],
        equalities: vec![Equality {
            coeffs: vec![(0, 1.0), (1, 1.0)],
            rhs: -1.0,
        }],
        nonneg: vec![0, 1],
        lmis: vec![],
    };
    let sol = solve_default(&lp);
    assert_eq!(sol.status, SolveStatus::PrimalInfeasible, "{sol:?}");
    assert_eq!(sol.objective, f64::INFINITY);
    // [[x, 1], [1, −x]] ⪰ 0 has no solution (determinant −x² − 1).
    let sdp = ConicProblem {
        n_vars: 1,
        objective: vec![1.0],
        lmis: vec![Lmi {
            size: 2,
            constant: vec![entry(0, 1, 1.0)],
            terms: vec![(0, vec![entry(0, 0, 1.0), entry(1, 1, -1.0)])],
        }],
        ..ConicProblem::default()
    };
    assert_eq!(solve_default(&sdp).status, SolveStatus::PrimalInfeasible);
    // Inconsistent equalities.
    let inconsistent = ConicProblem {
        n_vars: 2,
        objective: vec![0.0, 0.0],
        equalities: vec![
            Equality {
                coeffs: vec![(0, 1.0), (1, 1.0)],
                rhs: 1.0,
            },
            Equality {
                coeffs: vec![(0, 1.0), (1, 1.0)],
                rhs: 2.0,
            },
        ],
        ..ConicProblem::default()
    };
    assert_eq!(
        solve_default(&inconsistent).status,
        SolveStatus::PrimalInfeasible
    );
}

#[test]
fn unbounded_programmes_are_reported() {
    // minimise −x₀ − x₁ s.t. x₀ − x₁ = 0, x ≥ 0.
    let lp = ConicProblem {
        n_vars: 2,
        objective: vec![-1.0, -1.0],
        equalities: vec![Equality {
            coeffs: vec![(0, 1.0), (1, -1.0)],
            rhs: 0.0,
        }],
        nonneg: vec![0, 1],
        lmis: vec![],
    };
    let sol = solve_default(&lp);
    assert_eq!(sol.status, SolveStatus::DualInfeasible, "{sol:?}");
    // The ray improves the objective and stays feasible.
    assert!((problem_cost(&lp, &sol.x) + 1.0).abs() < 1e-6);
    assert!(sol.x[0] >= -1e-9 && (sol.x[0] - sol.x[1]).abs() < 1e-9);
    // minimise −y s.t. [[y, 1], [1, y]] ⪰ 0.
    let sdp = ConicProblem {
        n_vars: 1,
        objective: vec![-1.0],
        lmis: vec![Lmi {
            size: 2,
            constant: vec![entry(0, 1, 1.0)],
            terms: vec![(0, vec![entry(0, 0, 1.0), entry(1, 1, 1.0)])],
        }],
        ..ConicProblem::default()
    };
    assert_eq!(solve_default(&sdp).status, SolveStatus::DualInfeasible);
    // A variable no constraint sees, with a cost: unbounded.
    let free = ConicProblem {
        n_vars: 2,
        objective: vec![1.0, 1.0],
        nonneg: vec![0],
        ..ConicProblem::default()
    };
    let sol = solve_default(&free);
    assert_eq!(sol.status, SolveStatus::DualInfeasible, "{sol:?}");
    assert!((problem_cost(&free, &sol.x) + 1.0).abs() < 1e-9);
}

fn problem_cost(problem: &ConicProblem, x: &[f64]) -> f64 {
    problem.objective_at(x)
}

/// A variable no cone sees and that costs nothing is left at the least-norm value.
#[test]
fn unseen_free_variable_without_cost_is_harmless() {
    let problem = ConicProblem {
        n_vars: 3,
        objective: vec![1.0, 0.0, 0.0],
        equalities: vec![Equality {
            coeffs: vec![(0, 1.0), (1, 1.0), (2, 1.0)],
            rhs: 3.0,
        }],
        nonneg: vec![0],
        lmis: vec![],
    };
    let sol = solved(&problem);
    assert!(sol.objective.abs() < 1e-8, "{sol:?}");
    assert!(problem.max_equality_residual(&sol.x) < 1e-12);
}

/// A dense coefficient matrix exercises the dense path of the Schur complement.
#[test]
fn dense_and_sparse_schur_formulas_agree() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let n = 6;
    let a0 = random_symmetric(n, &mut rng);
    let dense = random_symmetric(n, &mut rng);
    let block = structure::Compiled::new(&ConicProblem {
        n_vars: 2,
        objective: vec![0.0, 0.0],
        lmis: vec![Lmi {
            size: n,
            constant: upper(&a0, 1.0),
            terms: vec![
                (0, upper(&dense, 1.0)),
                (1, vec![entry(0, 3, 1.0), entry(2, 2, 0.5)]),
            ],
        }],
        ..ConicProblem::default()
    });
    let b = &block.blocks[0];
    let v = {
        let r = random_symmetric(n, &mut rng);
        &r * &r + DMatrix::identity(n, n)
    };
    let mut m = DMatrix::zeros(2, 2);
    let mut work = structure::BlockWork::new(n);
    b.add_schur(&v, &mut m, &mut work);
    // Reference: tr(G_a V G_b V) with dense matrices.
    let g1 = {
        let mut g = DMatrix::zeros(n, n);
        g[(0, 3)] = 1.0;
        g[(3, 0)] = 1.0;
        g[(2, 2)] = 0.5;
        g
    };
    let gs = [dense.clone(), g1];
    for a in 0..2 {
        for c in 0..2 {
            let want = (&gs[a] * &v * &gs[c] * &v).trace();
            assert!(
                (m[(a, c)] - want).abs() < 1e-10,
                "({a}, {c}): {} vs {want}",
                m[(a, c)]
            );
        }
    }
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
        solve(&problem, &DenseOptions::default()),
        Err(ProblemError::VariableOutOfRange { index: 3, .. })
    ));
}
