//! Checks that a covariance is what it claims to be: finite, symmetric, positive (semi)definite.

use nalgebra::{Matrix3, Matrix6, SymmetricEigen};

use super::SpdFailure;

/// Relative tolerance for symmetry: `|Σ_ij − Σ_ji| ≤ SYMMETRY_TOL · max|Σ|`.
pub(crate) const SYMMETRY_TOL: f64 = 1e-9;
/// A Cholesky pivot at or below `PIVOT_TOL · max|Σ|` counts as singular.
pub(crate) const PIVOT_TOL: f64 = 1e-14;

/// Checks that a 3×3 covariance is finite, symmetric and positive definite (LDLᵀ pivots > 0).
pub(crate) fn check_spd3(m: &[[f64; 3]; 3]) -> Result<(), SpdFailure> {
    let mut scale = 0.0_f64;
    for row in m {
        for &v in row {
            if !v.is_finite() {
                return Err(SpdFailure::NonFinite);
            }
            scale = scale.max(v.abs());
        }
    }
    let tol = SYMMETRY_TOL * scale;
    if (m[0][1] - m[1][0]).abs() > tol
        || (m[0][2] - m[2][0]).abs() > tol
        || (m[1][2] - m[2][1]).abs() > tol
    {
        return Err(SpdFailure::NotSymmetric);
    }
    // LDLᵀ of the symmetric part (lower triangle).
    let pivot_tol = PIVOT_TOL * scale;
    let d0 = m[0][0];
    if d0.is_nan() || d0 <= pivot_tol {
        return Err(SpdFailure::NotPositiveDefinite);
    }
    let (a10, a20, a21) = (m[1][0], m[2][0], m[2][1]);
    let l10 = a10 / d0;
    let l20 = a20 / d0;
    let d1 = m[1][1] - l10 * a10;
    if d1.is_nan() || d1 <= pivot_tol {
        return Err(SpdFailure::NotPositiveDefinite);
    }
    let l21 = (a21 - l20 * a10) / d1;
    let d2 = m[2][2] - l20 * a20 - l21 * l21 * d1;
    if d2.is_nan() || d2 <= pivot_tol {
        return Err(SpdFailure::NotPositiveDefinite);
    }
    Ok(())
}

/// Checks that a 6×6 covariance (of a pose) is finite, symmetric and positive semidefinite:
/// a pose may be known exactly along some directions, so eigenvalues of 0 are allowed, negative
/// ones beyond round-off (`−1e-12 · max|λ|`) are not.
pub(crate) fn check_psd6(m: &[[f64; 6]; 6]) -> Result<(), SpdFailure> {
    let mut scale = 0.0_f64;
    for row in m {
        for &v in row {
            if !v.is_finite() {
                return Err(SpdFailure::NonFinite);
            }
            scale = scale.max(v.abs());
        }
    }
    let tol = SYMMETRY_TOL * scale;
    for (i, row) in m.iter().enumerate() {
        for (j, &v) in row.iter().enumerate().take(i) {
            if (v - m[j][i]).abs() > tol {
                return Err(SpdFailure::NotSymmetric);
            }
        }
    }
    if scale == 0.0 {
        return Ok(());
    }
    let eig = SymmetricEigen::new(matrix6(m));
    let max = eig.eigenvalues.amax();
    if eig.eigenvalues.iter().any(|&l| l < -1e-12 * max) {
        return Err(SpdFailure::NotPositiveSemidefinite);
    }
    Ok(())
}

pub(crate) fn matrix3(m: &[[f64; 3]; 3]) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| m[i][j])
}

pub(crate) fn matrix6(m: &[[f64; 6]; 6]) -> Matrix6<f64> {
    Matrix6::from_fn(|i, j| m[i][j])
}

/// The symmetric part `(M + Mᵀ)/2` as plain data.
pub(crate) fn symmetric_array3(m: &Matrix3<f64>) -> [[f64; 3]; 3] {
    let mut out = [[0.0; 3]; 3];
    for (i, row) in out.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = 0.5 * (m[(i, j)] + m[(j, i)]);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spd3_accepts_covariances_and_rejects_the_rest() {
        let good = [[2.0, 0.5, 0.1], [0.5, 1.0, 0.2], [0.1, 0.2, 0.5]];
        assert_eq!(check_spd3(&good), Ok(()));
        assert_eq!(
            check_spd3(&[[1e6, 0.0, 0.0], [0.0, 1e-6, 0.0], [0.0, 0.0, 1.0]]),
            Ok(())
        );
        let mut nan = good;
        nan[1][2] = f64::NAN;
        assert_eq!(check_spd3(&nan), Err(SpdFailure::NonFinite));
        let mut asym = good;
        asym[0][1] = 0.6;
        assert_eq!(check_spd3(&asym), Err(SpdFailure::NotSymmetric));
        // rank 2: v vᵀ + w wᵀ
        let singular = [[1.0, 1.0, 0.0], [1.0, 2.0, 1.0], [0.0, 1.0, 1.0]];
        assert_eq!(check_spd3(&singular), Err(SpdFailure::NotPositiveDefinite));
        let indefinite = [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]];
        assert_eq!(
            check_spd3(&indefinite),
            Err(SpdFailure::NotPositiveDefinite)
        );
        assert_eq!(
            check_spd3(&[[0.0; 3]; 3]),
            Err(SpdFailure::NotPositiveDefinite)
        );
    }

    #[test]
    fn psd6_allows_zero_but_not_negative_eigenvalues() {
        assert_eq!(check_psd6(&[[0.0; 6]; 6]), Ok(()));
        let mut m = [[0.0; 6]; 6];
        m[0][0] = 1.0;
        m[5][5] = 0.01;
        assert_eq!(check_psd6(&m), Ok(()));
        m[2][2] = -0.1;
        assert_eq!(check_psd6(&m), Err(SpdFailure::NotPositiveSemidefinite));
        m[2][2] = 0.0;
        m[1][3] = 0.2;
        assert_eq!(check_psd6(&m), Err(SpdFailure::NotSymmetric));
    }
}
