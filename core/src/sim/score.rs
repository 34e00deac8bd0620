//! Scores: binary cross-entropy of region anomaly probabilities against the truth, and the mean ±
//! standard error over trials.

use crate::math;
use serde::{Deserialize, Serialize};

/// The default clamp of probabilities before the logarithm: a belief of exactly 0 or 1 scores
/// `-ln(1e-12) ≈ 27.6` when wrong instead of infinity.
pub const DEFAULT_BCE_CLAMP: f64 = 1e-12;

/// `-(y ln p + (1 - y) ln(1 - p))` with `p` clamped to `[clamp, 1 - clamp]`.
pub fn bce(p: f64, truth: bool, clamp: f64) -> f64 {
    let p = p.clamp(clamp, 1.0 - clamp);
    if truth {
        -math::ln(p)
    } else {
        -math::ln(1.0 - p)
    }
}

/// Mean BCE over the anomalous regions (`None` when there are none) and over all regions.
pub fn region_bce(probabilities: &[f64], truth: &[bool], clamp: f64) -> (Option<f64>, f64) {
    let mut anomalous = (0.0, 0usize);
    let mut all = 0.0;
    for (&p, &t) in probabilities.iter().zip(truth) {
        let b = bce(p, t, clamp);
        all += b;
        if t {
            anomalous.0 += b;
            anomalous.1 += 1;
        }
    }
    let n = probabilities.len().max(1) as f64;
    (
        (anomalous.1 > 0).then(|| anomalous.0 / anomalous.1 as f64),
        all / n,
    )
}

/// Mean and standard error (sample standard deviation over `sqrt(n)`) of a set of values.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    pub mean: f64,
    /// Standard error of the mean; 0 for fewer than two values.
    pub se: f64,
    /// How many values (trials) went in.
    pub n: usize,
}

impl Summary {
    pub fn of(values: &[f64]) -> Self {
        let n = values.len();
        if n == 0 {
            return Self {
                mean: 0.0,
                se: 0.0,
                n,
            };
        }
        let mean = values.iter().sum::<f64>() / n as f64;
        let se = if n > 1 {
            let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
            (var / n as f64).sqrt()
        } else {
            0.0
        };
        Self { mean, se, n }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bce_closed_forms() {
        assert!((bce(0.5, true, 1e-12) - std::f64::consts::LN_2).abs() < 1e-15);
        assert!((bce(0.25, false, 1e-12) - (4.0f64 / 3.0).ln()).abs() < 1e-15);
        assert!((bce(0.0, true, 1e-12) - 12.0 * std::f64::consts::LN_10).abs() < 1e-9);
        assert!((bce(1.0, false, 1e-6) - 6.0 * std::f64::consts::LN_10).abs() < 1e-9);
        assert_eq!(bce(1.0, true, 1e-12), -(1.0f64 - 1e-12).ln());
    }

    #[test]
    fn region_bce_averages_each_set() {
        let (a, all) = region_bce(&[0.5, 0.25, 0.75], &[true, false, false], 1e-12);
        assert!((a.unwrap() - 2f64.ln()).abs() < 1e-15);
        let expected = (2f64.ln() + (4.0f64 / 3.0).ln() + 4f64.ln()) / 3.0;
        assert!((all - expected).abs() < 1e-15);
        assert_eq!(region_bce(&[0.5], &[false], 1e-12).0, None);
    }

    #[test]
    fn summary_of_known_values() {
        let s = Summary::of(&[1.0, 2.0, 3.0, 4.0]);
        assert_eq!(s.mean, 2.5);
        // sample sd = sqrt(5/3); se = sd / 2
        assert!((s.se - (5.0f64 / 3.0).sqrt() / 2.0).abs() < 1e-15);
        assert_eq!(s.n, 4);
        assert_eq!(Summary::of(&[7.0]).se, 0.0);
    }
}
