//! The target distribution `w`: positive finite weights, normalised to sum 1.

use super::ChainError;

/// Checks `weights` (one per region, each finite and `> 0`) and scales them to sum to 1.
/// `W^{-1/2}` must exist, so a zero weight is an error, as are negative and non-finite ones; the
/// error names the index.
pub fn normalise_target(weights: &[f64], n: usize) -> Result<Vec<f64>, ChainError> {
    if weights.len() != n {
        return Err(ChainError::TargetLength {
            got: weights.len(),
            n,
        });
    }
    for (index, &value) in weights.iter().enumerate() {
        if !value.is_finite() || value <= 0.0 {
            return Err(ChainError::TargetWeight { index, value });
        }
    }
    let sum: f64 = weights.iter().sum();
    if !sum.is_finite() {
        return Err(ChainError::TargetSum);
    }
    Ok(weights.iter().map(|v| v / sum).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normalises_and_rejects() {
        assert_eq!(normalise_target(&[1.0, 3.0], 2).unwrap(), vec![0.25, 0.75]);
        assert_eq!(
            normalise_target(&[1.0, 0.0], 2),
            Err(ChainError::TargetWeight {
                index: 1,
                value: 0.0
            })
        );
        assert!(matches!(
            normalise_target(&[f64::NAN, 1.0], 2),
            Err(ChainError::TargetWeight { index: 0, .. })
        ));
        assert!(matches!(
            normalise_target(&[1.0, -2.0], 2),
            Err(ChainError::TargetWeight { index: 1, .. })
        ));
        assert_eq!(
            normalise_target(&[1.0], 2),
            Err(ChainError::TargetLength { got: 1, n: 2 })
        );
        assert_eq!(
            normalise_target(&[f64::MAX, f64::MAX], 2),
            Err(ChainError::TargetSum)
        );
    }
}
