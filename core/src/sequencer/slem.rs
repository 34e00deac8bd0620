//! The second largest eigenvalue modulus (SLEM) of a Markov matrix, and the spectral norms the designs
//! minimise.
//!
//! SLEM is computed from the eigenvalues of the general (non-symmetric) matrix: nalgebra's real Schur
//! decomposition, complex eigenvalues by modulus. nalgebra's implicit double-shift QR has no
//! exceptional shifts and stalls on some small Markov matrices (e.g. `[[0, ½, 0], [1, 0, 1],
//! [0, ½, 0]]`, eigenvalues 1, 0, −1, where its default never returns); when it does not converge we
//! decompose `P + σI` for a few fixed shifts `σ` instead (same Schur vectors, eigenvalues moved by
//! exactly `σ`, which we subtract), which breaks the symmetry that stalls it. Exactly one eigenvalue is dropped, the one closest to
//! 1 (the stationary one); a chain with 1 twice (reducible) or −1 (periodic) has SLEM 1.

use crate::math;
use nalgebra::{DMatrix, linalg::Schur};

/// Why an eigenvalue or singular-value computation gave no answer.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SpectrumError {
    #[error("the matrix is {rows}×{cols}, not square")]
    NotSquare { rows: usize, cols: usize },
    #[error("the matrix holds a non-finite entry")]
    NotFinite,
    #[error("the {0} did not converge")]
    NoConvergence(&'static str),
}

/// Convergence thresholds tried in turn, with [`MAX_ITERATIONS`] each. nalgebra's default
/// (`f64::EPSILON`, no iteration cap) never converges on some Markov matrices with repeated
/// eigenvalues (e.g. the optimal chain on a star, eigenvalue (n−2)/(n−1) n−2 times, after solver
/// round-off); a threshold of 1e-15 to 1e-12 relative to the neighbouring diagonal entries deflates
/// them, changing eigenvalues by no more than that.
const THRESHOLDS: [f64; 5] = [f64::EPSILON, 1e-15, 1e-14, 1e-13, 1e-12];

/// Iteration cap per threshold (the iterations converge in a few dozen for our sizes).
const MAX_ITERATIONS: usize = 2_000;

/// The eigenvalues of a square matrix as `(re, im)` pairs.
pub fn eigenvalues(p: &DMatrix<f64>) -> Result<Vec<(f64, f64)>, SpectrumError> {
    if !p.is_square() {
        return Err(SpectrumError::NotSquare {
            rows: p.nrows(),
            cols: p.ncols(),
        });
    }
    if p.iter().any(|v| !v.is_finite()) {
        return Err(SpectrumError::NotFinite);
    }
    if p.nrows() == 0 {
        return Ok(Vec::new());
    }
    let n = p.nrows();
    for shift in SHIFTS {
        let shifted = p + DMatrix::identity(n, n) * shift;
        if let Some(schur) = THRESHOLDS
            .iter()
            .find_map(|&eps| Schur::try_new(shifted.clone(), eps, MAX_ITERATIONS))
        {
            return Ok(schur
                .complex_eigenvalues()
                .iter()
                .map(|z| (z.re - shift, z.im))
                .collect());
        }
    }
    Err(SpectrumError::NoConvergence("Schur decomposition"))
}

/// Shifts `σ` tried in turn (see the module documentation); 0 first.
const SHIFTS: [f64; 4] = [0.0, 0.1, -0.3, 0.7];

/// SLEM of `p`: the largest modulus among the eigenvalues after dropping the one closest to 1.
/// A 1×1 matrix has SLEM 0.
pub fn slem(p: &DMatrix<f64>) -> Result<f64, SpectrumError> {
    let eig = eigenvalues(p)?;
    let closest = eig
        .iter()
        .enumerate()
        .min_by(|a, b| {
            let da = math::hypot(a.1.0 - 1.0, a.1.1);
            let db = math::hypot(b.1.0 - 1.0, b.1.1);
            da.total_cmp(&db)
        })
        .map(|(k, _)| k);
    Ok(eig
        .iter()
        .enumerate()
        .filter(|(k, _)| Some(*k) != closest)
        .map(|(_, z)| math::hypot(z.0, z.1))
        .fold(0.0, f64::max))
}

/// The spectral norm `‖a‖₂` (largest singular value).
pub fn spectral_norm(a: &DMatrix<f64>) -> Result<f64, SpectrumError> {
    if a.iter().any(|v| !v.is_finite()) {
        return Err(SpectrumError::NotFinite);
    }
    if a.is_empty() {
        return Ok(0.0);
    }
    if let Some(svd) = THRESHOLDS
        .iter()
        .find_map(|&eps| a.clone().try_svd(false, false, eps, MAX_ITERATIONS))
    {
        return Ok(svd.singular_values.iter().copied().fold(0.0, f64::max));
    }
    // Fallback: the largest eigenvalue of the symmetric AᵀA (relative accuracy ε), square-rooted.
    let ata = a.transpose() * a;
    let eig = THRESHOLDS
        .iter()
        .find_map(|&eps| ata.clone().try_symmetric_eigen(eps, MAX_ITERATIONS))
        .ok_or(SpectrumError::NoConvergence("singular value decomposition"))?;
    Ok(eig
        .eigenvalues
        .iter()
        .copied()
        .fold(0.0, f64::max)
        .max(0.0)
        .sqrt())
}

/// `W^{-1/2} P W^{1/2} − q qᵀ` (`q = √w`): the matrix whose norm FMRMC and the modified upper bound
/// minimise. Its eigenvalues are those of `P` with the stationary 1 replaced by 0.
pub fn similarity_deflated(p: &DMatrix<f64>, w: &[f64]) -> DMatrix<f64> {
    let n = w.len();
    let q: Vec<f64> = w.iter().map(|v| v.sqrt()).collect();
    DMatrix::from_fn(n, n, |i, j| p[(i, j)] * q[j] / q[i] - q[i] * q[j])
}

/// `P − w 1ᵀ`: the matrix whose norm the upper-bound method minimises (Wielandt deflation).
pub fn wielandt_deflated(p: &DMatrix<f64>, w: &[f64]) -> DMatrix<f64> {
    let n = w.len();
    DMatrix::from_fn(n, n, |i, j| p[(i, j)] - w[i])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slem_of_known_chains() {
        // Two states, flip with probability a and b: eigenvalues 1 and 1 − a − b.
        let p = DMatrix::from_row_slice(2, 2, &[0.7, 0.4, 0.3, 0.6]);
        assert!((slem(&p).unwrap() - 0.3).abs() < 1e-12);
        // Periodic: a rotation of 3 states has eigenvalues the cube roots of unity (modulus 1).
        let rot = DMatrix::from_row_slice(3, 3, &[0., 0., 1., 1., 0., 0., 0., 1., 0.]);
        assert!((slem(&rot).unwrap() - 1.0).abs() < 1e-12);
        // A lazy rotation: ½(I + R) has eigenvalues ½(1 + ω), |·| = cos(π/3) = ½ for ω ≠ 1.
        let lazy = (DMatrix::identity(3, 3) + &rot) * 0.5;
        assert!((slem(&lazy).unwrap() - 0.5).abs() < 1e-12);
        // Reducible: identity has 1 twice; exactly one is dropped.
        assert!((slem(&DMatrix::identity(3, 3)).unwrap() - 1.0).abs() < 1e-12);
        assert_eq!(slem(&DMatrix::from_element(1, 1, 1.0)).unwrap(), 0.0);
        assert!(matches!(
            slem(&DMatrix::zeros(2, 3)),
            Err(SpectrumError::NotSquare { .. })
        ));
        assert_eq!(
            slem(&DMatrix::from_element(2, 2, f64::NAN)),
            Err(SpectrumError::NotFinite)
        );
    }

    /// The upper-bound chain on the 6-star as Clarabel returned it: nalgebra's Schur iteration at
    /// `f64::EPSILON` never converges on it (eigenvalue 0.8 four times); ours must.
    #[test]
    fn repeated_eigenvalues_converge() {
        let data = [
            2.1103044299908112e-11,
            0.19999999999577708,
            0.19999999999577972,
            0.19999999999578055,
            0.19999999999577983,
            0.19999999999577972,
            0.199999999995777,
            0.800000000004223,
            0.0,
            0.0,
            0.0,
            0.0,
            0.1999999999957797,
            0.0,
            0.8000000000042203,
            0.0,
            0.0,
            0.0,
            0.19999999999578066,
            0.0,
            0.0,
            0.8000000000042193,
            0.0,
            0.0,
            0.19999999999577991,
            0.0,
            0.0,
            0.0,
            0.80000000000422,
            0.0,
            0.1999999999957798,
            0.0,
            0.0,
            0.0,
            0.0,
            0.8000000000042202,
        ];
        let p = DMatrix::from_column_slice(6, 6, &data);
        assert!(Schur::try_new(p.clone(), f64::EPSILON, MAX_ITERATIONS).is_none());
        assert!((slem(&p).unwrap() - 0.8).abs() < 1e-9);
    }

    /// Eigenvalues 1, 0, −1: nalgebra's unshifted iteration stalls; the shifted one does not.
    #[test]
    fn stalling_matrix_is_handled_by_a_shift() {
        let p = DMatrix::from_row_slice(3, 3, &[0.0, 0.5, 0.0, 1.0, 0.0, 1.0, 0.0, 0.5, 0.0]);
        assert!(Schur::try_new(p.clone(), 1e-12, MAX_ITERATIONS).is_none());
        let mut eig: Vec<f64> = eigenvalues(&p).unwrap().iter().map(|z| z.0).collect();
        eig.sort_by(f64::total_cmp);
        for (got, want) in eig.iter().zip([-1.0, 0.0, 1.0]) {
            assert!((got - want).abs() < 1e-12, "{eig:?}");
        }
        assert!((slem(&p).unwrap() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn deflations_have_the_chain_eigenvalues_without_one() {
        // Column-stochastic with stationary w = (0.4, 0.6)? P w = w for P = [[0.4, 0.4],[0.6, 0.6]].
        let p = DMatrix::from_row_slice(2, 2, &[0.4, 0.4, 0.6, 0.6]);
        let w = [0.4, 0.6];
        assert!(spectral_norm(&wielandt_deflated(&p, &w)).unwrap() < 1e-12);
        assert!(spectral_norm(&similarity_deflated(&p, &w)).unwrap() < 1e-12);
        assert!(
            (spectral_norm(&DMatrix::from_row_slice(2, 2, &[3., 0., 4., 0.])).unwrap() - 5.0).abs()
                < 1e-12
        );
    }
}
