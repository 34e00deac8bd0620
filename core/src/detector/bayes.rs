//! The smoothed recursive Bayes update of one belief (SPEC 1.4, the paper's (12)-(13)).
//!
//! `b ← (L1 + c) b / ((L1 + c) b + (L0 + c)(1 − b))` with `L0 = P(p|H0)`, `L1 = P(p|H1)` given
//! as logarithms (they come from [`super::chi2`], where they may be far below the smallest
//! `f64`). With `c > 0` the likelihoods are exponentiated (a log below −745 becomes 0, which is
//! exact enough next to `c`) and both weights are at least `c`; with `c = 0` the update works on
//! the log ratio `ln L1 − ln L0`, so two astronomically small likelihoods still compare
//! correctly. Either way the weights are scaled so that the larger is 1, which keeps the
//! denominator at least `min(b, 1 − b) > 0`: no NaN can arise. A belief of exactly 0 or 1 stays
//! where it is.

use crate::math;

/// One update of belief `b = P(H1)` (in `[0, 1]`) with log-likelihoods `ln_l0`, `ln_l1` (≤ 0)
/// and smoothing `c ≥ 0`. The result lies in `[0, 1]`. A NaN likelihood carries no information
/// and leaves `b` unchanged. Same as [`apply_weights`] of [`update_weights`].
#[inline]
pub fn bayes_update(b: f64, ln_l0: f64, ln_l1: f64, c: f64) -> f64 {
    apply_weights(b, update_weights(ln_l0, ln_l1, c))
}

/// The weights `(w0, w1) ∝ (L0 + c, L1 + c)` of one update, scaled so that the larger is 1, or
/// `None` when the observation carries no information (a NaN likelihood, or `c = 0` with both
/// likelihoods exactly 0). Computing these apart from the belief lets the detector do the
/// expensive part in parallel and apply the updates in order.
#[inline]
pub fn update_weights(ln_l0: f64, ln_l1: f64, c: f64) -> Option<(f64, f64)> {
    if ln_l0.is_nan() || ln_l1.is_nan() {
        return None;
    }
    if c > 0.0 {
        let a0 = math::exp(ln_l0) + c;
        let a1 = math::exp(ln_l1) + c;
        // both ≥ c > 0: the ratio is finite and positive
        return Some(if a1 >= a0 {
            (a0 / a1, 1.0)
        } else {
            (1.0, a1 / a0)
        });
    }
    // c = 0: divide both likelihoods by the larger one in log space.
    let delta = ln_l1 - ln_l0;
    if delta.is_nan() {
        None // both likelihoods are exactly 0
    } else if delta >= 0.0 {
        Some((math::exp(-delta), 1.0))
    } else {
        Some((1.0, math::exp(delta)))
    }
}

/// [`update_weights`] from the likelihoods themselves, for a smoothing `c > 0` (both weights
/// are then at least `c`, so likelihoods that underflowed to 0 lose nothing): `(L0 + c,
/// L1 + c)` scaled so that the larger is 1, or `None` for a NaN likelihood. The detector's scan
/// mode uses it with [`super::chi2::ChiSquareTail::sf`], so that no likelihood is taken to a
/// logarithm and back.
#[inline]
pub fn update_weights_linear(l0: f64, l1: f64, c: f64) -> Option<(f64, f64)> {
    debug_assert!(c > 0.0, "linear weights need a smoothing c > 0");
    if l0.is_nan() || l1.is_nan() {
        return None;
    }
    let a0 = l0 + c;
    let a1 = l1 + c;
    Some(if a1 >= a0 {
        (a0 / a1, 1.0)
    } else {
        (1.0, a1 / a0)
    })
}

/// `b ← w1 b / (w1 b + w0 (1 − b))` for weights from [`update_weights`] (the larger is 1, so the
/// denominator is at least `min(b, 1 − b)`); a belief of exactly 0 or 1 stays.
#[inline]
pub fn apply_weights(b: f64, weights: Option<(f64, f64)>) -> f64 {
    let Some((w0, w1)) = weights else {
        return b;
    };
    if b <= 0.0 || b >= 1.0 {
        return b;
    }
    let num = w1 * b;
    num / (num + w0 * (1.0 - b))
}

/// The weights of [`update_weights`] in one `f64` (the detector keeps one per scan point): the
/// smaller weight, positive (`+0.0` included) when it is `w0` (so `w1 = 1`), negative when it is
/// `w1` (so `w0 = 1`), NaN for `None`. [`unpack_weights`] gives back the same pair, bit for bit.
#[inline]
pub fn pack_weights(weights: Option<(f64, f64)>) -> f64 {
    match weights {
        None => f64::NAN,
        Some((w0, 1.0)) => w0,
        Some((w0, w1)) => {
            debug_assert_eq!(w0, 1.0, "update weights are scaled so that the larger is 1");
            -w1
        }
    }
}

/// The pair [`pack_weights`] packed.
#[inline]
pub fn unpack_weights(packed: f64) -> Option<(f64, f64)> {
    if packed.is_nan() {
        None
    } else if packed.is_sign_negative() {
        Some((1.0, -packed))
    } else {
        Some((packed, 1.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn packed_weights_come_back_bit_for_bit() {
        let cases = [
            None,
            Some((0.25, 1.0)),
            Some((1.0, 0.25)),
            Some((1.0, 1.0)),
            Some((0.0, 1.0)),
            Some((1.0, 0.0)),
            Some((f64::MIN_POSITIVE, 1.0)),
        ];
        for w in cases {
            let back = unpack_weights(pack_weights(w));
            assert_eq!(
                back.map(|(a, b)| (a.to_bits(), b.to_bits())),
                w.map(|(a, b)| (a.to_bits(), b.to_bits())),
                "{w:?}"
            );
        }
        for (l0, l1, c) in [
            (-0.1, -3.0, 0.5),
            (-3.0, -0.1, 0.5),
            (-800.0, -1.0, 0.0),
            (-1.0, -900.0, 0.0),
        ] {
            let w = update_weights(l0, l1, c);
            assert_eq!(unpack_weights(pack_weights(w)), w);
        }
    }

    #[test]
    fn linear_weights_are_the_log_weights() {
        for (l0, l1, c) in [
            (0.2_f64, 0.6_f64, 0.5),
            (0.6, 0.2, 0.01),
            (0.0, 0.3, 0.01),
            (0.3, 0.0, 1e-6),
            (0.0, 0.0, 0.01),
            (1.0, 1.0, 0.5),
        ] {
            let (w0, w1) = update_weights_linear(l0, l1, c).unwrap();
            let (v0, v1) = update_weights(l0.ln(), l1.ln(), c).unwrap();
            assert!(
                (w0 - v0).abs() < 1e-15 && (w1 - v1).abs() < 1e-15,
                "{l0} {l1} {c}"
            );
            // the larger is exactly 1
            assert_eq!(w0.max(w1), 1.0);
        }
        assert_eq!(update_weights_linear(f64::NAN, 0.5, 0.01), None);
        assert_eq!(update_weights_linear(0.5, f64::NAN, 0.01), None);
    }

    #[test]
    fn matches_the_formula() {
        let (b, l0, l1, c) = (0.3_f64, 0.2_f64, 0.6_f64, 0.5);
        let want = (l1 + c) * b / ((l1 + c) * b + (l0 + c) * (1.0 - b));
        let got = bayes_update(b, l0.ln(), l1.ln(), c);
        assert!((got - want).abs() < 1e-15);
        // c = 0 is Bayes' rule.
        let got = bayes_update(b, l0.ln(), l1.ln(), 0.0);
        assert!((got - l1 * b / (l1 * b + l0 * (1.0 - b))).abs() < 1e-15);
    }

    #[test]
    fn equal_likelihoods_leave_the_belief() {
        for b in [0.0, 1e-300, 0.1, 0.5, 0.97, 1.0] {
            for ln_l in [0.0, -3.0, -800.0, -1e6, f64::NEG_INFINITY] {
                for c in [0.0, 0.5, 2.0] {
                    let got = bayes_update(b, ln_l, ln_l, c);
                    assert!(
                        (got - b).abs() <= 1e-15 * b,
                        "b={b} lnL={ln_l} c={c}: {got}"
                    );
                }
            }
        }
    }

    #[test]
    fn extreme_likelihoods_are_bounded_by_the_smoothing() {
        // With c = 0.5 one update multiplies the odds by at most (1 + c)/c = 3.
        let b = bayes_update(0.5, f64::NEG_INFINITY, 0.0, 0.5);
        assert!((b - 0.75).abs() < 1e-15);
        let b = bayes_update(0.5, 0.0, -1e300, 0.5);
        assert!((b - 0.25).abs() < 1e-15);
        // c = 0 with two astronomically small likelihoods still decides by their ratio.
        let b = bayes_update(0.5, -1e4, -1e4 + 2f64.ln(), 0.0);
        assert!((b - 2.0 / 3.0).abs() < 1e-12);
        assert_eq!(bayes_update(0.5, f64::NEG_INFINITY, -5.0, 0.0), 1.0);
        assert_eq!(
            bayes_update(0.5, f64::NEG_INFINITY, f64::NEG_INFINITY, 0.0),
            0.5
        );
        assert_eq!(bayes_update(0.0, f64::NEG_INFINITY, 0.0, 0.0), 0.0);
        assert_eq!(bayes_update(0.4, f64::NAN, 0.0, 0.5), 0.4);
    }

    #[test]
    fn updates_commute_up_to_round_off() {
        let obs = [
            (-0.1, -30.0),
            (-2.0, -0.5),
            (-1e3, -0.01),
            (-0.7, -0.7),
            (-5.0, -4.0),
        ];
        let forward = obs
            .iter()
            .fold(0.3, |b, &(l0, l1)| bayes_update(b, l0, l1, 0.5));
        let backward = obs
            .iter()
            .rev()
            .fold(0.3, |b, &(l0, l1)| bayes_update(b, l0, l1, 0.5));
        assert!((forward - backward).abs() < 1e-14);
    }

    proptest! {
        #[test]
        fn beliefs_stay_in_the_unit_interval(
            b in 0.0f64..=1.0, l0 in -1e6f64..=0.0, l1 in -1e6f64..=0.0, c in 0.0f64..10.0
        ) {
            let got = bayes_update(b, l0, l1, c);
            prop_assert!((0.0..=1.0).contains(&got), "{got}");
        }

        #[test]
        fn belief_is_monotone_in_the_likelihood_ratio(
            b in 0.01f64..0.99, l0 in -50f64..=0.0, l1 in -50f64..=0.0, up in 0.0f64..10.0, c in 0.0f64..2.0
        ) {
            // Raising L1 (or lowering L0) never lowers the posterior.
            let base = bayes_update(b, l0, l1, c);
            let more = bayes_update(b, l0, (l1 + up).min(0.0), c);
            let less0 = bayes_update(b, l0 - up, l1, c);
            prop_assert!(more >= base - 1e-15);
            prop_assert!(less0 >= base - 1e-15);
            // And the posterior sits on the side of the prior that the ratio points to.
            if l1 > l0 { prop_assert!(base >= b - 1e-15); }
            if l1 < l0 { prop_assert!(base <= b + 1e-15); }
        }
    }
}
