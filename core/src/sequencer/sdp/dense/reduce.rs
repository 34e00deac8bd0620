//! Elimination of the equality constraints: `{x : Ax = b} = {x₀ + N u}`.
//!
//! A Householder QR factorisation with column pivoting of `Aᵀ` (LAPACK's `dgeqp3` strategy: the
//! column of largest remaining norm first) gives the numerical rank `r`, an orthonormal basis `Q₁` of
//! the row space, the least-norm particular solution `x₀ = Q₁ R₁₁⁻ᵀ (Pᵀb)₁` and the null-space basis
//! `N = Q₂`. Dependent rows (the chain designs always have one: the column sums and `Pw = w` both imply
//! `1ᵀPw = 1`) are handled by the rank; inconsistent rows make the problem infeasible.
//!
//! Hand-rolled because nalgebra 0.35's SVD returns wrong singular values for some small matrices,
//! rank-deficient ones among them (dimforge/nalgebra#1172: the 3×5 all-ones matrix gives 4.54, not
//! √15), and its `ColPivQR` pivots on the largest entry rather than the largest column norm.

use super::super::problem::ConicProblem;
use nalgebra::{DMatrix, DVector};

/// `x = x0 + basis · u`; `basis` is `None` for the identity (no equalities).
#[derive(Clone, Debug)]
pub struct Reduction {
    pub x0: DVector<f64>,
    pub basis: Option<DMatrix<f64>>,
    n_vars: usize,
}

impl Reduction {
    /// The identity reduction of `n_vars` unknowns.
    pub fn identity(n_vars: usize) -> Self {
        Self {
            x0: DVector::zeros(n_vars),
            basis: None,
            n_vars,
        }
    }

    /// Number of free unknowns `u`.
    pub fn dim(&self) -> usize {
        self.basis.as_ref().map_or(self.n_vars, |b| b.ncols())
    }

    /// `out = basis · u` (without `x0`).
    pub fn expand_direction(&self, u: &DVector<f64>, out: &mut DVector<f64>) {
        match &self.basis {
            Some(n) => out.gemv(1.0, n, u, 0.0),
            None => out.copy_from(u),
        }
    }

    /// `out = basisᵀ · g`.
    pub fn project(&self, g: &DVector<f64>, out: &mut DVector<f64>) {
        match &self.basis {
            Some(n) => out.gemv_tr(1.0, n, g, 0.0),
            None => out.copy_from(g),
        }
    }

    /// Keeps only the directions `basis · keep` (`keep` has orthonormal columns).
    pub fn restrict(&mut self, keep: &DMatrix<f64>) {
        self.basis = Some(match &self.basis {
            Some(n) => {
                let mut out = DMatrix::zeros(n.nrows(), keep.ncols());
                super::linalg::matmul(&mut out, n, keep);
                out
            }
            None => keep.clone(),
        });
    }
}

/// The reduction of `problem`'s equalities, or `None` when they are inconsistent. `rank_tol` is the
/// relative singular-value threshold of the rank.
pub fn eliminate_equalities(problem: &ConicProblem, rank_tol: f64) -> Option<Reduction> {
    let m = problem.n_vars;
    let p = problem.equalities.len();
    if p == 0 || m == 0 {
        let consistent = problem.equalities.iter().all(|e| e.rhs == 0.0);
        return consistent.then(|| Reduction::identity(m));
    }
    let mut a = DMatrix::zeros(p, m);
    let mut b = DVector::zeros(p);
    for (i, eq) in problem.equalities.iter().enumerate() {
        for &(j, v) in &eq.coeffs {
            a[(i, j)] += v;
        }
        b[i] = eq.rhs;
    }
    let qr = PivotedQr::new(a.transpose(), rank_tol);
    let r = qr.rank;
    // Rᵀ y = Pᵀ b on the first r rows; x₀ = Q₁ y.
    let mut y = DVector::zeros(m);
    for i in 0..r {
        let mut acc = b[qr.perm[i]];
        for k in 0..i {
            acc -= qr.qr[(k, i)] * y[k];
        }
        y[i] = acc / qr.qr[(i, i)];
    }
    let q = qr.full_q();
    let mut x0 = DVector::zeros(m);
    x0.gemv(1.0, &q, &y, 0.0);
    let residual = (&a * &x0 - &b).norm();
    let scale = 1.0 + b.norm() + a.norm() * x0.norm();
    if residual.is_nan() || residual > 1e-9 * scale {
        return None;
    }
    Some(Reduction {
        x0,
        basis: Some(q.columns(r, m - r).into_owned()),
        n_vars: m,
    })
}

/// `B P = Q R` for an `m × p` matrix `B`: Householder reflectors below the diagonal of `qr`, `R` on
/// and above it, column order `perm`, numerical rank `rank`.
struct PivotedQr {
    qr: DMatrix<f64>,
    /// Householder scalars `β` of `H_k = I − β v vᵀ` (`v_k = 1` implicit).
    betas: Vec<f64>,
    perm: Vec<usize>,
    rank: usize,
}

impl PivotedQr {
    fn new(mut qr: DMatrix<f64>, rank_tol: f64) -> Self {
        let (m, p) = qr.shape();
        let mut perm: Vec<usize> = (0..p).collect();
        let mut betas = Vec::new();
        let norm0 = (0..p).map(|j| qr.column(j).norm()).fold(0.0, f64::max);
        let threshold = rank_tol * norm0 * (m.max(p) as f64);
        let mut rank = 0;
        for k in 0..m.min(p) {
            // The remaining column of largest norm (recomputed exactly: the matrices are small).
            let (mut best, mut best_norm) = (k, -1.0);
            for j in k..p {
                let nrm = qr.view((k, j), (m - k, 1)).norm();
                if nrm > best_norm {
                    best = j;
                    best_norm = nrm;
                }
            }
            if best_norm.is_nan() || best_norm <= threshold {
                break;
            }
            qr.swap_columns(k, best);
            perm.swap(k, best);
            // Householder vector for column k, rows k.. : v = x − α e₁, α = −sign(x₀)‖x‖.
            let x0 = qr[(k, k)];
            let alpha = if x0 >= 0.0 { -best_norm } else { best_norm };
            let v0 = x0 - alpha;
            for i in k + 1..m {
                qr[(i, k)] /= v0;
            }
            // With v normalised to v₀ = 1: β = −v0 / α.
            let beta = -v0 / alpha;
            qr[(k, k)] = alpha;
            for j in k + 1..p {
                let mut dot = qr[(k, j)];
                for i in k + 1..m {
                    dot += qr[(i, k)] * qr[(i, j)];
                }
                let f = beta * dot;
                qr[(k, j)] -= f;
                for i in k + 1..m {
                    let vi = qr[(i, k)];
                    qr[(i, j)] -= f * vi;
                }
            }
            betas.push(beta);
            rank += 1;
        }
        Self {
            qr,
            betas,
            perm,
            rank,
        }
    }

    /// The full orthogonal `Q = H₀ H₁ ⋯ H_{r−1}` (`m × m`).
    fn full_q(&self) -> DMatrix<f64> {
        let m = self.qr.nrows();
        let mut q = DMatrix::identity(m, m);
        for k in (0..self.rank).rev() {
            let beta = self.betas[k];
            for j in 0..m {
                let mut dot = q[(k, j)];
                for i in k + 1..m {
                    dot += self.qr[(i, k)] * q[(i, j)];
                }
                let f = beta * dot;
                q[(k, j)] -= f;
                for i in k + 1..m {
                    q[(i, j)] -= f * self.qr[(i, k)];
                }
            }
        }
        q
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sequencer::sdp::problem::Equality;

    fn eq(coeffs: &[(usize, f64)], rhs: f64) -> Equality {
        Equality {
            coeffs: coeffs.to_vec(),
            rhs,
        }
    }

    #[test]
    fn null_space_and_particular_solution_with_a_dependent_row() {
        // x0 + x1 + x2 = 1, x0 − x2 = 0, and their sum (dependent): rank 2, one free direction.
        let problem = ConicProblem {
            n_vars: 3,
            objective: vec![0.0; 3],
            equalities: vec![
                eq(&[(0, 1.0), (1, 1.0), (2, 1.0)], 1.0),
                eq(&[(0, 1.0), (2, -1.0)], 0.0),
                eq(&[(0, 2.0), (1, 1.0)], 1.0),
            ],
            ..ConicProblem::default()
        };
        let red = eliminate_equalities(&problem, 1e-10).expect("consistent");
        assert_eq!(red.dim(), 1);
        let n = red.basis.as_ref().unwrap();
        assert!((n.column(0).norm() - 1.0).abs() < 1e-12);
        for e in &problem.equalities {
            let ax0: f64 = e.coeffs.iter().map(|&(j, v)| v * red.x0[j]).sum();
            let an: f64 = e.coeffs.iter().map(|&(j, v)| v * n[(j, 0)]).sum();
            assert!((ax0 - e.rhs).abs() < 1e-12);
            assert!(an.abs() < 1e-12);
        }
        // The least-norm solution is orthogonal to the null space.
        assert!(red.x0.dot(&n.column(0)).abs() < 1e-12);
    }

    #[test]
    fn inconsistent_equalities_are_detected() {
        let problem = ConicProblem {
            n_vars: 2,
            objective: vec![0.0; 2],
            equalities: vec![
                eq(&[(0, 1.0), (1, 1.0)], 1.0),
                eq(&[(0, 2.0), (1, 2.0)], 3.0),
            ],
            ..ConicProblem::default()
        };
        assert!(eliminate_equalities(&problem, 1e-10).is_none());
    }
}
