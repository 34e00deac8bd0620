//! In-place Cholesky factorisation and triangular solves on nalgebra's column-major storage.
//!
//! Written out (rather than `nalgebra::Cholesky`) so that the factor overwrites a preallocated
//! workspace and a failure leaves the caller's matrix to retry with regularisation; every loop runs
//! down a column, the contiguous direction.

use nalgebra::{DMatrix, DVector};

/// Overwrites the lower triangle of the symmetric matrix `a` (only its lower triangle is read) with its
/// Cholesky factor `L` (`a = L Lᵀ`) and zeroes the strict upper triangle. Returns `false` (leaving `a`
/// partly overwritten) when a pivot is not positive and finite.
pub(super) fn cholesky_in_place(a: &mut DMatrix<f64>) -> bool {
    let n = a.nrows();
    debug_assert_eq!(n, a.ncols());
    let data = a.as_mut_slice();
    for j in 0..n {
        let d = data[j + j * n];
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        let ljj = d.sqrt();
        data[j + j * n] = ljj;
        let inv = 1.0 / ljj;
        for i in j + 1..n {
            data[i + j * n] *= inv;
        }
        // Trailing update: column k −= L[k, j] · L[k.., j].
        for k in j + 1..n {
            let lkj = data[k + j * n];
            if lkj == 0.0 {
                continue;
            }
            let (left, right) = data.split_at_mut(k * n);
            let col_j = &left[j * n..j * n + n];
            let col_k = &mut right[..n];
            for i in k..n {
                col_k[i] -= col_j[i] * lkj;
            }
        }
    }
    for j in 1..n {
        for i in 0..j {
            data[i + j * n] = 0.0;
        }
    }
    true
}

/// Solves `L Lᵀ x = b` in place (`b` becomes `x`) with the factor from [`cholesky_in_place`].
pub(super) fn cholesky_solve(l: &DMatrix<f64>, b: &mut DVector<f64>) {
    let n = l.nrows();
    let data = l.as_slice();
    let x = b.as_mut_slice();
    for j in 0..n {
        let xj = x[j] / data[j + j * n];
        x[j] = xj;
        for i in j + 1..n {
            x[i] -= data[i + j * n] * xj;
        }
    }
    for j in (0..n).rev() {
        let mut acc = x[j];
        for i in j + 1..n {
            acc -= data[i + j * n] * x[i];
        }
        x[j] = acc / data[j + j * n];
    }
}

/// `out = a ∘ b = (a b + b a) / 2` for symmetric `a`, `b`.
pub(super) fn sym_product(a: &DMatrix<f64>, b: &DMatrix<f64>, out: &mut DMatrix<f64>) {
    out.gemm(0.5, a, b, 0.0);
    let n = out.nrows();
    for j in 0..n {
        for i in 0..j {
            let s = out[(i, j)] + out[(j, i)];
            out[(i, j)] = s;
            out[(j, i)] = s;
        }
        out[(j, j)] *= 2.0;
    }
}

/// `out = pᵀ x p` for symmetric `x` (`tmp` is scratch of the same size).
pub(super) fn congruence_tr(
    p: &DMatrix<f64>,
    x: &DMatrix<f64>,
    tmp: &mut DMatrix<f64>,
    out: &mut DMatrix<f64>,
) {
    tmp.gemm(1.0, x, p, 0.0);
    out.gemm_tr(1.0, p, tmp, 0.0);
    symmetrise(out);
}

/// Replaces `a` by `(a + aᵀ) / 2`.
pub(super) fn symmetrise(a: &mut DMatrix<f64>) {
    let n = a.nrows();
    for j in 0..n {
        for i in 0..j {
            let s = 0.5 * (a[(i, j)] + a[(j, i)]);
            a[(i, j)] = s;
            a[(j, i)] = s;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_factor_and_solve_match_a_known_system() {
        let a = DMatrix::from_row_slice(3, 3, &[4.0, 2.0, 0.4, 2.0, 5.0, 1.0, 0.4, 1.0, 3.0]);
        let mut l = a.clone();
        assert!(cholesky_in_place(&mut l));
        let back = &l * l.transpose();
        assert!((back - &a).norm() < 1e-12);
        let x_true = DVector::from_vec(vec![1.0, -2.0, 0.5]);
        let mut b = &a * &x_true;
        cholesky_solve(&l, &mut b);
        assert!((b - x_true).norm() < 1e-12);
    }

    #[test]
    fn cholesky_rejects_an_indefinite_matrix() {
        let mut a = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
        assert!(!cholesky_in_place(&mut a));
    }

    #[test]
    fn congruences_and_symmetric_product() {
        let p = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 0.5, -1.0]);
        let x = DMatrix::from_row_slice(2, 2, &[2.0, 0.3, 0.3, 1.0]);
        let mut tmp = DMatrix::zeros(2, 2);
        let mut out = DMatrix::zeros(2, 2);
        congruence_tr(&p, &x, &mut tmp, &mut out);
        assert!((&out - p.transpose() * &x * &p).norm() < 1e-12);
        let y = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 1.0, 3.0]);
        sym_product(&x, &y, &mut out);
        assert!((&out - (&x * &y + &y * &x) * 0.5).norm() < 1e-12);
    }
}
