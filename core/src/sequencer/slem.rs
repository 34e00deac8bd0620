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
    if n == 2 {
        return Ok(eigenvalues_2x2(p));
    }
    // Then the same with a fixed diagonal similarity `D P D⁻¹` (same eigenvalues): a symmetric
    // matrix with a repeated eigenvalue, e.g. `(J − I)/(n − 1)`, stays symmetric under every shift
    // and stalls the QR iteration under all of them.
    let scaled = DMatrix::from_fn(n, n, |i, j| {
        p[(i, j)] * (1.0 + 0.37 * i as f64) / (1.0 + 0.37 * j as f64)
    });
    for m in [p, &scaled] {
        for shift in SHIFTS {
            let shifted = m + DMatrix::identity(n, n) * shift;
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
    }
    Err(SpectrumError::NoConvergence("Schur decomposition"))
}

/// The eigenvalues of a 2×2 matrix in closed form (nalgebra's Schur form fails to converge on
/// e.g. the flip `[[0, 1], [1, 0]]` after solver round-off, and any shift keeps it symmetric).
fn eigenvalues_2x2(p: &DMatrix<f64>) -> Vec<(f64, f64)> {
    let (a, b, c, d) = (p[(0, 0)], p[(0, 1)], p[(1, 0)], p[(1, 1)]);
    let half_trace = 0.5 * (a + d);
    let half_gap = 0.5 * (a - d);
    let disc = half_gap * half_gap + b * c;
    if disc >= 0.0 {
        let r = disc.sqrt();
        vec![(half_trace + r, 0.0), (half_trace - r, 0.0)]
    } else {
        let r = (-disc).sqrt();
        vec![(half_trace, r), (half_trace, -r)]
    }
}

/// Shifts `σ` tried in turn (see the module documentation); 0 first.
const SHIFTS: [f64; 4] = [0.0, 0.1, -0.3, 0.7];

/// SLEM of `p`: the largest modulus among the eigenvalues after dropping the one closest to 1.
/// A 1×1 matrix has SLEM 0.
pub fn slem(p: &DMatrix<f64>) -> Result<f64, SpectrumError> {
    let eig = match eigenvalues(p) {
        Ok(eig) => eig,
        Err(SpectrumError::NoConvergence(_)) if is_column_stochastic(p) => {
            return Ok(deflated_spectral_radius(p));
        }
        Err(e) => return Err(e),
    };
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

/// Columns sum to 1 within 1e-9 and entries are non-negative within 1e-9.
fn is_column_stochastic(p: &DMatrix<f64>) -> bool {
    p.iter().all(|&v| v >= -1e-9) && p.column_iter().all(|c| (c.sum() - 1.0).abs() <= 1e-9)
}

/// Squarings in [`deflated_spectral_radius`]: the estimate is `‖B^k‖^{1/k}` with `k = 2^60`.
const SQUARINGS: usize = 60;

/// The SLEM of a column-stochastic `p` without its eigenvalues, for the matrices whose Schur form
/// nalgebra does not converge on (e.g. `(J − I)/(n − 1)` after solver round-off, a symmetric
/// matrix with one eigenvalue `n − 1` times, which stalls it under every shift and scaling tried).
/// `1ᵀ` is a left eigenvector of `p` for 1, so `B = P − (1/n) 1 1ᵀ` has the eigenvalues of `P` with
/// that 1 replaced by `1 − 1ᵀ(1/n)1 = 0` (Brauer), and its spectral radius is
/// `lim ‖B^k‖^{1/k}`: here `B` is squared 60 times, normalised each time (the logarithms of the
/// norms carry the scale). A Jordan block of size `j` biases the estimate by about
/// `(j − 1) ln k / k`, far below 1e-12; a defective eigenvalue is, as always, determined only to
/// about the square root of the round-off (1e-8).
fn deflated_spectral_radius(p: &DMatrix<f64>) -> f64 {
    let n = p.nrows();
    let mut b = p - DMatrix::from_element(n, n, 1.0 / n as f64);
    // ln ‖B^{2^m}‖ / 2^m, built up as Σ_i ln(s_i) / 2^i with s_i the norm removed at step i.
    let mut log_rate = 0.0;
    let mut weight = 1.0;
    for _ in 0..SQUARINGS {
        let s = b.norm();
        if s == 0.0 || !s.is_finite() {
            return 0.0;
        }
        b /= s;
        log_rate += weight * math::ln(s);
        weight *= 0.5;
        b = &b * &b;
    }
    let s = b.norm();
    if s == 0.0 || !s.is_finite() {
        return 0.0;
    }
    math::exp(log_rate + weight * math::ln(s))
}

/// The largest eigenvalue of the symmetric matrix `a` (only its symmetric part is read).
pub fn largest_symmetric_eigenvalue(a: &DMatrix<f64>) -> Result<f64, SpectrumError> {
    if a.iter().any(|v| !v.is_finite()) {
        return Err(SpectrumError::NotFinite);
    }
    if a.is_empty() {
        return Ok(0.0);
    }
    let sym = (a + a.transpose()) * 0.5;
    let eig = THRESHOLDS
        .iter()
        .find_map(|&eps| sym.clone().try_symmetric_eigen(eps, MAX_ITERATIONS))
        .ok_or(SpectrumError::NoConvergence("symmetric eigendecomposition"))?;
    Ok(eig
        .eigenvalues
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max))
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
    fn symmetric_repeated_eigenvalues_converge() {
        // (J − I)/(n − 1): eigenvalue 1 once and −1/(n − 1) n − 1 times; symmetric under every
        // shift, where the QR iteration stalls.
        for n in [4usize, 6] {
            let p = DMatrix::from_fn(
                n,
                n,
                |i, j| {
                    if i == j { 0.0 } else { 1.0 / (n as f64 - 1.0) }
                },
            );
            let s = slem(&p).unwrap();
            assert!((s - 1.0 / (n as f64 - 1.0)).abs() < 1e-9, "n = {n}: {s}");
        }
        // Clarabel's answer for that chain on 4 regions, on which no Schur form converges: the
        // SLEM comes from the deflated spectral radius.
        let v = [
            4.551485593284235e-13,
            0.33333333333046905,
            0.3333333333276065,
            0.3333333333414694,
            0.3333333333358944,
            4.55045038156863e-13,
            0.3333333333359586,
            0.33333333332769216,
            0.3333333333387567,
            0.33333333333040477,
            4.551210177191066e-13,
            0.33333333333038345,
            0.3333333333248938,
            0.3333333333386713,
            0.3333333333359799,
            4.550204348528193e-13,
        ];
        let p = DMatrix::from_column_slice(4, 4, &v);
        assert!(eigenvalues(&p).is_err());
        let s = slem(&p).unwrap();
        assert!((s - 1.0 / 3.0).abs() < 1e-9, "{s}");
        // The fallback agrees with the eigenvalues where both work (a chain with distinct
        // eigenvalues; a defective one is determined only to about √ε by either).
        let q = DMatrix::from_row_slice(3, 3, &[0.5, 0.2, 0.1, 0.3, 0.5, 0.4, 0.2, 0.3, 0.5]);
        let (a, b) = (deflated_spectral_radius(&q), slem(&q).unwrap());
        assert!((a - b).abs() < 1e-9, "{a} vs {b}");
    }

    #[test]
    fn two_by_two_eigenvalues_are_closed_form() {
        // The flip (eigenvalues 1 and −1) with solver round-off, which Schur does not converge on.
        let p = DMatrix::from_row_slice(2, 2, &[1e-10, 1.0 - 1e-10, 1.0 - 1e-10, 1e-10]);
        assert!((slem(&p).unwrap() - 1.0).abs() < 1e-9);
        // Flip probabilities a, b: eigenvalues 1 and 1 − a − b.
        let p = DMatrix::from_row_slice(2, 2, &[0.7, 0.4, 0.3, 0.6]);
        assert!((slem(&p).unwrap() - 0.3).abs() < 1e-15);
        // A rotation by 90°: ±i.
        let r = DMatrix::from_row_slice(2, 2, &[0.0, -1.0, 1.0, 0.0]);
        let mut e = eigenvalues(&r).unwrap();
        e.sort_by(|x, y| x.1.total_cmp(&y.1));
        assert_eq!(e, vec![(0.0, -1.0), (0.0, 1.0)]);
    }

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
