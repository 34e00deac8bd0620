//! What a region knows (SPEC 1.5): point entropy, region entropy and anomaly probability, and the
//! target distribution the sequencer aims for.

use crate::math;
use thiserror::Error;

/// The default floor of the target distribution (SPEC 1.5 **\[choice\]**).
pub const DEFAULT_W_MIN: f64 = 1e-3;

/// Binary entropy of a belief in nats: `H(b) = −b ln b − (1−b) ln(1−b)`, `H(0) = H(1) = 0`.
/// Beliefs outside `(0, 1)` (which the detector never produces) give 0.
#[inline]
pub fn point_entropy(b: f64) -> f64 {
    if !(b > 0.0 && b < 1.0) {
        return 0.0;
    }
    -b * math::ln(b) - (1.0 - b) * math::ln_1p(-b)
}

/// Region entropy `h_i = max_{m ∈ S_i} H(b_m)`; 0 for an empty region.
///
/// # Panics
/// If a member is out of range of `beliefs` (validate region files where they are read).
pub fn region_entropy(beliefs: &[f64], members: &[usize]) -> f64 {
    members
        .iter()
        .map(|&m| point_entropy(beliefs[m]))
        .fold(0.0, f64::max)
}

/// Region anomaly probability `max_{m ∈ S_i} b_m` (SPEC 1.5 **\[choice\]**); 0 for an empty region.
///
/// # Panics
/// If a member is out of range of `beliefs`.
pub fn region_anomaly_probability(beliefs: &[f64], members: &[usize]) -> f64 {
    members.iter().map(|&m| beliefs[m]).fold(0.0, f64::max)
}

/// Every region's entropy is at or below the floor: there is nothing left to learn, and the
/// planner should say so and stop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
#[error("every region is known: all region entropies are at or below the floor w_min")]
pub struct AllRegionsKnown;

/// Target distribution `w_i = max(h_i, w_min) / Σ_j max(h_j, w_min)` (SPEC 1.5; the floor makes
/// `W^{-1/2}` exist).
///
/// When every `h_i ≤ w_min` (with `w_min = 0`: every `h_i = 0`, SPEC's "all-zero entropy"), the
/// floored distribution would be uniform whatever the beliefs, so the answer is
/// [`AllRegionsKnown`] instead. With smoothing `c > 0` beliefs approach 0 or 1 but rarely reach
/// them exactly, so this threshold is what lets a planner stop. An empty list is also "known".
/// NaN or negative entropies (which [`region_entropy`] never returns) count as maximal (`ln 2`),
/// so a bad value can only draw the robot to that region, never hide it.
pub fn target_distribution(entropies: &[f64], w_min: f64) -> Result<Vec<f64>, AllRegionsKnown> {
    let w_min = if w_min.is_finite() {
        w_min.max(0.0)
    } else {
        0.0
    };
    let clean = |h: f64| if h >= 0.0 { h } else { std::f64::consts::LN_2 };
    if entropies.iter().all(|&h| clean(h) <= w_min) {
        return Err(AllRegionsKnown);
    }
    let floored: Vec<f64> = entropies.iter().map(|&h| clean(h).max(w_min)).collect();
    let total: f64 = floored.iter().sum();
    Ok(floored.into_iter().map(|h| h / total).collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::LN_2;

    #[test]
    fn entropy_values() {
        assert_eq!(point_entropy(0.0), 0.0);
        assert_eq!(point_entropy(1.0), 0.0);
        assert!((point_entropy(0.5) - LN_2).abs() < 1e-16);
        let b: f64 = 0.2;
        let want = -b * b.ln() - (1.0 - b) * (1.0 - b).ln();
        assert!((point_entropy(b) - want).abs() < 1e-16);
        assert!((point_entropy(0.2) - point_entropy(0.8)).abs() < 1e-16);
        // tiny beliefs: H ≈ b (1 − ln b)
        let b = 1e-12;
        assert!((point_entropy(b) - b * (1.0 - b.ln())).abs() < 1e-24);
        assert_eq!(point_entropy(f64::NAN), 0.0);
    }

    #[test]
    fn region_maxima() {
        let beliefs = [0.01, 0.5, 0.9, 0.99];
        assert!((region_entropy(&beliefs, &[0, 1, 2]) - LN_2).abs() < 1e-16);
        assert!((region_entropy(&beliefs, &[2, 3]) - point_entropy(0.9)).abs() < 1e-16);
        assert_eq!(region_entropy(&beliefs, &[]), 0.0);
        assert_eq!(region_anomaly_probability(&beliefs, &[0, 2, 1]), 0.9);
        assert_eq!(region_anomaly_probability(&beliefs, &[]), 0.0);
    }

    #[test]
    fn target_distribution_normalises_with_a_floor() {
        let w = target_distribution(&[0.6, 0.2, 0.0, 0.2], 1e-3).unwrap();
        let total = 1.001;
        let want = [0.6 / total, 0.2 / total, 0.001 / total, 0.2 / total];
        for (g, w) in w.iter().zip(want) {
            assert!((g - w).abs() < 1e-15);
        }
        assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-15);
        assert!(w.iter().all(|&x| x > 0.0));
    }

    #[test]
    fn all_regions_known_is_a_value() {
        assert_eq!(target_distribution(&[0.0, 0.0], 1e-3), Err(AllRegionsKnown));
        assert_eq!(
            target_distribution(&[1e-4, 0.0005], 1e-3),
            Err(AllRegionsKnown)
        );
        assert_eq!(target_distribution(&[], 1e-3), Err(AllRegionsKnown));
        assert_eq!(target_distribution(&[0.0, 0.0], 0.0), Err(AllRegionsKnown));
        let w = target_distribution(&[0.0, 1e-9], 0.0).unwrap();
        assert_eq!(w, vec![0.0, 1.0]);
        // A bad entropy draws attention rather than hiding a region.
        let w = target_distribution(&[f64::NAN, 0.0], 1e-3).unwrap();
        assert!(w[0] > 0.99);
    }
}
