//! What the time-discounted ergodic chain is for: how fast a walk's visit frequencies approach the
//! target. The *running-average error* after `k` visits is `‖x̂_k − w‖₂` with
//! `x̂_k = (1/k) Σ_{t<k} e_{X_t}` the visit frequencies of the walk's first `k` regions (the start
//! included, as a plan of `K` regions counts them, SPEC 2.2); the start is uniform over the regions
//! (the authors' study code draws it so). [`expected_frequency_error`] is the same for the expected
//! frequencies `(1/k) Σ_{t<k} P^t x_0` (what the authors' `graph_planner.py` plots), averaged over
//! the starts; [`visit_frequency_error`] the mean over sampled walks.

use nalgebra::{DMatrix, DVector};

use super::walk::ColumnSampler;
use rand::{Rng, RngExt};

/// Mean over `walks` sampled walks (uniform start) of `‖x̂_k − w‖₂` for each `k` of `visits`
/// (ascending or not; each at least 1). `p` is column-stochastic; a column without positive entries
/// keeps the walk where it is. One uniform draw for the start and one per move, from `rng`.
pub fn visit_frequency_error(
    p: &DMatrix<f64>,
    w: &[f64],
    visits: &[usize],
    walks: usize,
    rng: &mut impl Rng,
) -> Vec<f64> {
    let n = w.len();
    let longest = visits.iter().copied().max().unwrap_or(0);
    let mut totals = vec![0.0; visits.len()];
    if n == 0 || walks == 0 || longest == 0 {
        return totals;
    }
    let columns = ColumnSampler::new(p);
    let mut counts = vec![0usize; n];
    for _ in 0..walks {
        counts.iter_mut().for_each(|c| *c = 0);
        let mut cur = rng.random_range(0..n);
        for k in 1..=longest {
            counts[cur] += 1;
            for (slot, _) in visits.iter().enumerate().filter(|(_, v)| **v == k) {
                totals[slot] += error(&counts, k, w);
            }
            if !columns.is_stuck(cur) {
                cur = columns.step(cur, rng.random::<f64>());
            }
        }
    }
    totals.iter().map(|t| t / walks as f64).collect()
}

fn error(counts: &[usize], k: usize, w: &[f64]) -> f64 {
    counts
        .iter()
        .zip(w)
        .map(|(&c, &wi)| (c as f64 / k as f64 - wi).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// `‖(1/k) Σ_{t<k} P^t e_s − w‖₂` averaged over the starts `s`, for each `k` of `visits`.
pub fn expected_frequency_error(p: &DMatrix<f64>, w: &[f64], visits: &[usize]) -> Vec<f64> {
    let n = w.len();
    let longest = visits.iter().copied().max().unwrap_or(0);
    let mut totals = vec![0.0; visits.len()];
    if n == 0 {
        return totals;
    }
    let target = DVector::from_column_slice(w);
    for s in 0..n {
        let mut x = DVector::zeros(n);
        x[s] = 1.0;
        let mut sum = DVector::zeros(n);
        for k in 1..=longest {
            sum += &x;
            for (slot, _) in visits.iter().enumerate().filter(|(_, v)| **v == k) {
                totals[slot] += (&sum / k as f64 - &target).norm();
            }
            x = p * x;
        }
    }
    totals.iter().map(|t| t / n as f64).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn a_chain_that_jumps_to_w_has_the_closed_form_error() {
        // P = w 1ᵀ: every move is an independent draw from w. Uniform w on 2 regions, start uniform:
        // after k visits the count of region 0 is Binomial(k, ½), so ‖x̂ − w‖₂ = √2 |c/k − ½|;
        // E|c/k − ½| for k = 1 is ½, for k = 2 is ¼.
        let w = [0.5, 0.5];
        let p = DMatrix::from_element(2, 2, 0.5);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let e = visit_frequency_error(&p, &w, &[1, 2], 40_000, &mut rng);
        let want = [0.5 * 2f64.sqrt(), 0.25 * 2f64.sqrt()];
        for (a, b) in e.iter().zip(want) {
            assert!((a - b).abs() < 0.01, "{e:?} vs {want:?}");
        }
        // Expected frequencies: after the first visit (1/k)(e_s + (k − 1) w): error √2 · ½ / k.
        let e = expected_frequency_error(&p, &w, &[1, 2, 10]);
        for (k, v) in [1.0, 2.0, 10.0].iter().zip(e) {
            assert!((v - 0.5 * 2f64.sqrt() / k).abs() < 1e-12);
        }
        // The same seed, the same numbers.
        let a = visit_frequency_error(&p, &w, &[5], 100, &mut ChaCha8Rng::seed_from_u64(1));
        let b = visit_frequency_error(&p, &w, &[5], 100, &mut ChaCha8Rng::seed_from_u64(1));
        assert_eq!(a, b);
    }
}
