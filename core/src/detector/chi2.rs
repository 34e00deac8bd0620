//! The χ² upper tail in log space: `ln P(χ²_ν > x) = ln Q(ν/2, x/2)` (SPEC 1.3).
//!
//! Hand-rolled on purpose. The detector's likelihoods are χ² tails of sums of squared
//! Mahalanobis distances, and a point 20 σ off the surface gives sums in the thousands: `Q` is
//! then far below the smallest `f64` (`P(χ²_15 > 10⁴) = e^{−4952.17}`). `statrs` computes the
//! survival function in linear space (and as `1 − P` in part of the range), so it returns exactly
//! 0 there and every far point looks equally impossible; the log of that is `−∞`. The field has no
//! well-kept crate with a log-space regularised incomplete gamma, so this module computes
//! `ln Q(a, y)` directly:
//! - `y < a + 1`: the power series of `P(a, y)` (Numerical Recipes' `gser`), then
//!   `ln Q = ln_1p(−P)`, exact where `P` is tiny;
//! - otherwise: the continued fraction of `Q(a, y)` (modified Lentz, NR's `gcf`), whose
//!   prefactor `y^a e^{−y} / Γ(a)` is kept as a logarithm, so nothing underflows.
//!
//! The prefactor's logarithm `a ln y − y − ln Γ(a)` cancels badly when `a` is large and `y ≈ a`
//! (both terms ~`a ln a`); for `a ≥ 10` it is computed as `a·(ln(1+t) − t) + ½ ln(a/2π) − S(a)`
//! with `t = (y − a)/a` and `S` the Stirling series, which keeps full precision for any `ν`.
//! `ln Γ` uses Lanczos (g = 7, 9 terms) below 10 and the Stirling series above.
//!
//! **Whole numbers of degrees of freedom** (the detector's: `dof_per_point · k`, 15 by default)
//! take cheaper forms of the same two expansions ([`Sums`], for `ν ≤ 60` and `y ≤ 300`, where
//! nothing underflows): the finite sums `Q(n, y) = e^{−y} Σ_{i<n} yⁱ/i!` and
//! `Q(n + ½, y) = e^{−y} (erfcx(√y) + Σ_{1≤i≤n} y^{i−½}/Γ(i + ½))` (all terms positive, so `Q` is
//! accurate to a few ulp on the whole range; `erfcx` is a table of polynomials,
//! `crate::math::erfcx`), and below `y = a + 1`, for `ln_sf` only, the series of `P` with the
//! prefactor `e^{−y} yᵃ / Γ(a)` in linear space (`yᵃ` by products) and tabulated reciprocals
//! instead of a division a term, so that `ln Q = ln_1p(−P)` keeps its precision where `Q ≈ 1`.
//! [`ChiSquareTail::sf`] takes the finite sum of `Q` on both sides: one `exp`, one `√` and two
//! short polynomials a call. The detector evaluates two tails per scan point (one, mostly: the
//! other is far beyond [`ChiSquareTail::negligible_beyond`]); a 1M-point scan's 0.96M tails
//! below `y = a + 1` took the series' 20-40 dependent steps each, 53 ns a tail on this VM,
//! now 22 ns.

use super::DetectorError;
use crate::math;

const EPS: f64 = 1e-16;
const HALF_LN_2PI: f64 = 0.918_938_533_204_672_8;

/// `ln Γ(x)` for `x > 0` (NaN for `x ≤ 0` or NaN).
pub fn ln_gamma(x: f64) -> f64 {
    if x.is_nan() || x <= 0.0 {
        return f64::NAN;
    }
    if x.is_infinite() {
        return f64::INFINITY;
    }
    if x >= 10.0 {
        return (x - 0.5) * math::ln(x) - x + HALF_LN_2PI + stirling_correction(x);
    }
    if x < 0.5 {
        // Γ(x) = Γ(x + 1) / x keeps the Lanczos sum in its accurate range.
        return lanczos_ln_gamma(x + 1.0) - math::ln(x);
    }
    lanczos_ln_gamma(x)
}

fn lanczos_ln_gamma(x: f64) -> f64 {
    const G: f64 = 7.0;
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    let x = x - 1.0;
    let mut sum = C[0];
    for (i, &c) in C.iter().enumerate().skip(1) {
        sum += c / (x + i as f64);
    }
    let t = x + G + 0.5;
    HALF_LN_2PI + (x + 0.5) * math::ln(t) - t + math::ln(sum)
}

/// `S(x) = ln Γ(x) − [(x − ½) ln x − x + ½ ln 2π]`, the Stirling series (accurate for `x ≥ 10`).
fn stirling_correction(x: f64) -> f64 {
    let r = 1.0 / x;
    let r2 = r * r;
    r * (1.0 / 12.0
        - r2 * (1.0 / 360.0
            - r2 * (1.0 / 1260.0
                - r2 * (1.0 / 1680.0
                    - r2 * (1.0 / 1188.0 - r2 * (691.0 / 360_360.0 - r2 * (1.0 / 156.0)))))))
}

/// `ln(1 + t) − t` without cancellation for small `|t|`; `ln_ratio = ln(1 + t)` when known.
fn ln1p_minus(t: f64, ln_ratio: f64) -> f64 {
    if t.abs() < 0.1 {
        // Σ_{n≥2} (−1)^{n+1} tⁿ/n = −t²/2 + t³/3 − …; 20 terms reach 1e-21 relative at |t| = 0.1.
        let mut term = t; // (−1)^{n+1} tⁿ
        let mut sum = 0.0;
        for n in 2..=20 {
            term *= -t;
            sum += term / n as f64;
        }
        sum
    } else {
        ln_ratio - t
    }
}

/// The survival function `P(χ²_ν > x)` of one fixed `ν`, in log space, with the parts that
/// depend only on `ν` computed once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChiSquareTail {
    dof: f64,
    /// `a = ν/2`.
    a: f64,
    ln_gamma_a: f64,
    /// `½ ln(a/2π) − S(a)` for the large-`a` prefactor.
    large_a_const: f64,
    max_iter: usize,
    sums: Option<Sums>,
}

/// Degrees of freedom up to this many take the finite sums.
const CLOSED_MAX_DOF: usize = 60;

/// `y = x/2` up to this takes the finite sums (`e^{−y}` and `erfc(√y)` are far from underflow).
const CLOSED_MAX_Y: f64 = 300.0;

/// The χ² tail at one `x`, before it is given as a probability or its logarithm.
enum Tail {
    /// `x` is NaN.
    Nan,
    /// `x ≤ 0`: the whole distribution lies beyond it.
    All,
    /// `x = +∞`.
    None,
    /// `Q(a, x/2)` by the finite sums (`x/2 ≥ a + 1`).
    Q(f64),
    /// `P(a, x/2)` by the finite sums (below `a + 1`).
    P(f64),
    /// Where the sums do not hold: `ln Q` by the expansions, at `y = x/2`.
    Expansion(f64),
}

/// Reciprocals `1/(a + i)` kept for the series' first terms (it needs at most ~60 below
/// `y = a + 1` for `a ≤ 30`; later terms divide).
const SERIES_TABLE: usize = 64;

/// The sums of a whole number `2a` of degrees of freedom (module doc): `Q` from the finite sum
/// `Σ c_i yⁱ` (`c_i = 1/i!`, or `1/Γ(i + 3/2)` for `a = n + ½`, the sum then times `√y`) above
/// `y = a + 1`, and `P` from the series with its prefactor `e^{−y} yᵃ/Γ(a)` in linear space
/// (`yᵃ` by products) below, so that neither needs a logarithm but the last.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Sums {
    /// `⌊a⌋`.
    n: usize,
    /// `a = n + ½`.
    half: bool,
    c: [f64; CLOSED_MAX_DOF / 2],
    /// `1/(a + i)`.
    inv: [f64; SERIES_TABLE],
    inv_gamma_a: f64,
}

impl Sums {
    fn of(dof: f64, a: f64) -> Option<Sums> {
        if dof.fract() != 0.0 || dof > CLOSED_MAX_DOF as f64 {
            return None;
        }
        let two_a = dof as usize;
        let (n, half) = (two_a / 2, two_a % 2 == 1);
        let mut c = [0.0; CLOSED_MAX_DOF / 2];
        // 1/i! (i < n), or 1/Γ(i + 3/2) from Γ(3/2) = √π/2 and Γ(x + 1) = x Γ(x)
        let mut g = if half {
            0.5 * std::f64::consts::PI.sqrt()
        } else {
            1.0
        };
        for (i, ci) in c.iter_mut().enumerate().take(n) {
            if i > 0 {
                g *= if half { i as f64 + 0.5 } else { i as f64 };
            }
            *ci = 1.0 / g;
        }
        // Γ(a) as a product (exp(−ln Γ(a)) would carry ln Γ(a)'s absolute error as a relative one):
        // Γ(n) = (n − 1)!, Γ(n + ½) = √π Π_{i<n} (i + ½)
        let gamma_a = if half {
            (0..n).fold(std::f64::consts::PI.sqrt(), |g, i| g * (i as f64 + 0.5))
        } else {
            (1..n).fold(1.0, |g, i| g * i as f64)
        };
        let mut inv = [0.0; SERIES_TABLE];
        for (i, v) in inv.iter_mut().enumerate() {
            *v = 1.0 / (a + i as f64);
        }
        Some(Sums {
            n,
            half,
            c,
            inv,
            inv_gamma_a: 1.0 / gamma_a,
        })
    }

    /// `Q(a, y)` by the finite sum, for `0 < y ≤ CLOSED_MAX_Y`: `e^{−y} Σ` for whole `a`, and
    /// for `a = n + ½` `e^{−y} (erfcx(√y) + √y Σ)` (`erfc(√y) = e^{−y} erfcx(√y)`: one `exp` for
    /// both terms, and `erfcx` is a polynomial). Every term is positive, so `Q` keeps a few ulp
    /// of relative precision on the whole range, also where it is near 1 (below `y = a + 1`,
    /// where [`ChiSquareTail::ln_sf`] still takes `P`, for its logarithm's sake).
    #[inline]
    fn q(&self, y: f64) -> f64 {
        let sum = self.c[..self.n]
            .iter()
            .rev()
            .fold(0.0, |acc, &ci| acc * y + ci);
        if self.half {
            let r = y.sqrt();
            math::exp(-y) * (math::erfcx(r) + r * sum)
        } else {
            math::exp(-y) * sum
        }
    }

    /// `P(a, y)` by the series, for `0 < y < a + 1`; `None` where `yᵃ` would lose precision
    /// to underflow.
    #[inline]
    fn p(&self, a: f64, y: f64, max_iter: usize) -> Option<f64> {
        // yᵃ = yⁿ (√y), by squaring
        let (mut ya, mut base, mut e) = (1.0, y, self.n);
        while e > 0 {
            if e & 1 == 1 {
                ya *= base;
            }
            base *= base;
            e >>= 1;
        }
        if self.half {
            ya *= y.sqrt();
        }
        if ya < 1e-250 {
            return None;
        }
        let mut del = self.inv[0];
        let mut sum = del;
        for i in 1..max_iter {
            del *= if i < SERIES_TABLE {
                y * self.inv[i]
            } else {
                y / (a + i as f64)
            };
            sum += del;
            if del < sum * EPS {
                break;
            }
        }
        Some(math::exp(-y) * ya * self.inv_gamma_a * sum)
    }
}

impl ChiSquareTail {
    /// The tail of χ² with `dof` degrees of freedom (finite, > 0).
    pub fn new(dof: f64) -> Result<Self, DetectorError> {
        if !(dof.is_finite() && dof > 0.0) {
            return Err(DetectorError::InvalidDofPerPoint(dof));
        }
        let a = 0.5 * dof;
        let large_a_const = if a >= 10.0 {
            0.5 * math::ln(a / (2.0 * std::f64::consts::PI)) - stirling_correction(a)
        } else {
            0.0
        };
        Ok(ChiSquareTail {
            dof,
            a,
            ln_gamma_a: ln_gamma(a),
            large_a_const,
            // Both expansions need O(√a) terms near y ≈ a; this bound is far above that.
            max_iter: 300 + (40.0 * a.sqrt()) as usize,
            sums: Sums::of(dof, a),
        })
    }

    /// The degrees of freedom `ν`.
    pub fn dof(&self) -> f64 {
        self.dof
    }

    /// The `x` beyond which the tail is negligible next to a smoothing `c > 0`: for every
    /// `x ≥` the returned value, `exp(ln_sf(x)) < c · 2⁻⁵⁵ · e⁻²`, so `exp(ln_sf(x)) + c == c`
    /// exactly in `f64` (half an ulp of `c` is at least `c · 2⁻⁵⁴`). The detector's update then
    /// skips the tail there with the same result to the bit. `+∞` when `c` is not a normal positive
    /// number well above the smallest `f64` (no shortcut).
    pub fn negligible_beyond(&self, c: f64) -> f64 {
        if !(c.is_finite() && c >= 1e-290) {
            return f64::INFINITY;
        }
        let target = math::ln(c) - 55.0 * std::f64::consts::LN_2 - 2.0;
        // ln_sf decreases in x: double an upper end until it is below the target, then bisect,
        // always keeping `hi` where the tail is below it.
        let (mut lo, mut hi) = (0.0_f64, (2.0 * self.dof).max(1.0));
        while self.ln_sf(hi) > target {
            lo = hi;
            hi *= 2.0;
            if !hi.is_finite() {
                return f64::INFINITY;
            }
        }
        for _ in 0..80 {
            let mid = 0.5 * (lo + hi);
            if mid <= lo || mid >= hi {
                break;
            }
            if self.ln_sf(mid) > target {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        hi
    }

    /// `P(χ²_ν > x)` itself: 1 for `x ≤ 0`, 0 for `x = +∞`, NaN for NaN, in `[0, 1]` otherwise.
    /// Where the finite sums hold it is their `Q`, on both sides of `y = a + 1` (a few ulp of
    /// relative precision; below, the series of `P` took 20-40 dependent steps a call), with
    /// none of the logarithm and exponential a caller would pay to get it back from
    /// [`ChiSquareTail::ln_sf`] (and their rounding); elsewhere `exp(ln_sf(x))`. For callers
    /// that add the likelihood to a smoothing `c > 0`: below about `1e-300` it may underflow to
    /// 0, which `c` absorbs.
    #[inline]
    pub fn sf(&self, x: f64) -> f64 {
        // the finite sum of Q on its whole range: no series of P below y = a + 1
        if let Some(sums) = &self.sums
            && x > 0.0
            && x <= 2.0 * CLOSED_MAX_Y
        {
            // (a rounding may pass 1 by an ulp where Q is 1 to the last bit)
            return sums.q(0.5 * x).min(1.0);
        }
        match self.tail_at(x) {
            Tail::Nan => f64::NAN,
            Tail::All => 1.0,
            Tail::None => 0.0,
            // (not reached: the sums' whole range returned above)
            Tail::Q(q) => q,
            Tail::P(p) => 1.0 - p,
            Tail::Expansion(y) => math::exp(self.ln_q_expansion(y)),
        }
    }

    /// `ln P(χ²_ν > x)`: 0 for `x ≤ 0`, `−∞` for `x = +∞`, NaN for NaN; finite and ≤ 0 otherwise.
    #[inline]
    pub fn ln_sf(&self, x: f64) -> f64 {
        match self.tail_at(x) {
            Tail::Nan => f64::NAN,
            Tail::All => 0.0,
            Tail::None => f64::NEG_INFINITY,
            // Q ≤ ~½ here, so ln Q keeps the sum's relative precision
            Tail::Q(q) => math::ln(q),
            Tail::P(p) => math::ln_1p(-p),
            Tail::Expansion(y) => self.ln_q_expansion(y),
        }
    }

    /// What the tail at `x` is, and the finite sums' value where they hold.
    #[inline]
    fn tail_at(&self, x: f64) -> Tail {
        if x.is_nan() {
            return Tail::Nan;
        }
        if x <= 0.0 {
            return Tail::All;
        }
        if x == f64::INFINITY {
            return Tail::None;
        }
        let a = self.a;
        let y = 0.5 * x;
        if let Some(sums) = &self.sums
            && y <= CLOSED_MAX_Y
        {
            if y >= a + 1.0 {
                return Tail::Q(sums.q(y));
            }
            if let Some(p) = sums.p(a, y, self.max_iter) {
                return Tail::P(p);
            }
        }
        Tail::Expansion(y)
    }

    /// `ln Q(a, y)` by the series or the continued fraction (module doc), for `y > 0` finite.
    fn ln_q_expansion(&self, y: f64) -> f64 {
        let a = self.a;
        if y < a + 1.0 {
            // P(a, y) = prefactor · Σ_{n≥0} yⁿ / (a (a+1) … (a+n)).
            let mut ap = a;
            let mut del = 1.0 / a;
            let mut sum = del;
            for _ in 0..self.max_iter {
                ap += 1.0;
                del *= y / ap;
                sum += del;
                if del.abs() < sum.abs() * EPS {
                    break;
                }
            }
            let ln_p = self.ln_prefactor(y) + math::ln(sum);
            math::ln_1p(-math::exp(ln_p))
        } else {
            // Q(a, y) = prefactor · 1/(y+1−a− 1(1−a)/(y+3−a− 2(2−a)/(y+5−a− …))).
            let fpmin = f64::MIN_POSITIVE / f64::EPSILON;
            let mut b = y + 1.0 - a;
            let mut c = 1.0 / fpmin;
            let mut d = 1.0 / b;
            let mut h = d;
            for i in 1..=self.max_iter {
                let fi = i as f64;
                let an = -fi * (fi - a);
                b += 2.0;
                d = an * d + b;
                if d.abs() < fpmin {
                    d = fpmin;
                }
                c = b + an / c;
                if c.abs() < fpmin {
                    c = fpmin;
                }
                d = 1.0 / d;
                let del = d * c;
                h *= del;
                if (del - 1.0).abs() <= EPS {
                    break;
                }
            }
            self.ln_prefactor(y) + math::ln(h)
        }
    }

    /// `ln(y^a e^{−y} / Γ(a))`.
    #[inline]
    fn ln_prefactor(&self, y: f64) -> f64 {
        let a = self.a;
        if a >= 10.0 {
            let t = (y - a) / a;
            a * ln1p_minus(t, math::ln(y / a)) + self.large_a_const
        } else {
            a * math::ln(y) - y - self.ln_gamma_a
        }
    }
}

/// `ln P(χ²_ν > x)` for one call; NaN when `dof` is not finite and positive.
/// Use [`ChiSquareTail`] when evaluating many `x` for one `ν`.
pub fn ln_chi2_sf(dof: f64, x: f64) -> f64 {
    match ChiSquareTail::new(dof) {
        Ok(t) => t.ln_sf(x),
        Err(_) => f64::NAN,
    }
}

/// `ln P(Z > z)` of a standard normal `Z`, without underflow: `P(Z > z) = ½ P(χ²_1 > z²)` for
/// `z ≥ 0` and `1 − ½ P(χ²_1 > z²)` below (the seed code's `norm.sf`, in log space). NaN for NaN.
pub fn ln_normal_sf(z: f64) -> f64 {
    if z.is_nan() {
        return f64::NAN;
    }
    let ln_half_tail = -std::f64::consts::LN_2 + ln_chi2_sf(1.0, z * z);
    if z >= 0.0 {
        ln_half_tail
    } else {
        math::ln_1p(-math::exp(ln_half_tail))
    }
}

#[cfg(test)]
// Reference values are quoted as mpmath printed them (20 digits).
#[allow(clippy::excessive_precision)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn normal_tail_in_log_space() {
        // Python's math.erfc (ln(½ erfc(z/√2))); z = 40 from the asymptotic series, where
        // linear space underflows.
        let cases = [
            (0.0, -std::f64::consts::LN_2),
            (1.0, -1.8410216450092634),
            (-1.0, -0.1727537790234499),
            (3.0, -6.607726221510348),
            (-3.0, -0.0013508099647482027),
            (10.0, -53.23128515051246),
            (30.0, -454.3212439563431),
            (40.0, -804.6084420137537),
        ];
        for (z, want) in cases {
            let got = ln_normal_sf(z);
            assert!(
                (got - want).abs() <= 1e-12 * want.abs().max(1.0),
                "ln P(Z > {z}) = {got}, want {want}"
            );
        }
        assert_eq!(ln_normal_sf(f64::INFINITY), f64::NEG_INFINITY);
        assert_eq!(ln_normal_sf(f64::NEG_INFINITY), 0.0);
        assert!(ln_normal_sf(f64::NAN).is_nan());
    }

    fn rel(a: f64, b: f64) -> f64 {
        ((a - b) / b).abs()
    }

    #[test]
    fn ln_gamma_matches_known_values() {
        // (x, ln Γ(x)) from mpmath at 40 digits.
        let cases = [
            (0.5, 0.572_364_942_924_700_087_07),
            (1.0, 0.0),
            (2.0, 0.0),
            (3.7, 1.428_072_326_665_388_129_2),
            (7.5, 7.534_364_236_758_732_955_2),
            (10.5, 13.940_625_219_403_763_633),
            (100.3, 360.514_705_729_058_118_15),
            (1e5, 1_051_287.708_973_656_894_9),
            (0.01, 4.599_479_878_042_021_701_6),
        ];
        for (x, want) in cases {
            let got = ln_gamma(x);
            assert!(
                (got - want).abs() <= 1e-14 * want.abs().max(1.0),
                "lnΓ({x}) = {got}, want {want}"
            );
        }
        // ln Γ(n) = ln (n−1)! on both sides of the Lanczos/Stirling switch.
        let mut ln_fact = 0.0;
        for n in 1..40 {
            assert!(
                (ln_gamma(n as f64) - ln_fact).abs() < 1e-13 * ln_fact.max(1.0),
                "n = {n}"
            );
            ln_fact += (n as f64).ln();
        }
        assert!(ln_gamma(0.0).is_nan() && ln_gamma(-1.0).is_nan());
    }

    #[test]
    fn far_tails_do_not_underflow() {
        // (ν, x, ln P(χ²_ν > x)) from mpmath (gammainc, regularized) at 40 digits.
        let cases = [
            (15.0, 1e4, -4_952.171_307_907_392_948_5),
            (15.0, 1e6, -499_922.238_989_283_572_1),
            (15.0, 1e300, -5.000_000_000_000_000_262_5e299),
            (3.0, 1e5, -49_994.469_318_620_309_609),
            (1.0, 1e3, -503.680_666_504_381_686_41),
            (15.0, 100.0, -31.970_214_843_418_893_018),
        ];
        for (nu, x, want) in cases {
            let got = ln_chi2_sf(nu, x);
            assert!(rel(got, want) < 1e-13, "ν={nu} x={x}: {got} vs {want}");
        }
    }

    #[test]
    fn moderate_and_near_values_match_references() {
        let cases = [
            (15.0, 10.0, -0.198_768_160_370_376_255_43),
            (15.0, 15.0, -0.795_363_286_779_441_500_84),
            (15.0, 0.5, -1.744_640_105_741_063_573_7e-9),
            (15.0, 1e-3, -1.244_197_592_173_292_314_4e-29),
            (1.0, 0.01, -0.083_007_412_170_328_012_265),
            (2.0, 1.0, -0.5),
            (0.2, 5.0, -5.828_054_829_144_652_201),
            (7.0, 3.3, -0.155_563_121_727_107_273_75),
        ];
        for (nu, x, want) in cases {
            let got = ln_chi2_sf(nu, x);
            assert!(rel(got, want) < 1e-12, "ν={nu} x={x}: {got} vs {want}");
        }
    }

    #[test]
    fn sf_is_the_tail_itself() {
        // The references above (mpmath), in linear space: (15, 15), (15, 10) and (7, 3.3) take
        // the finite sum's Q, (0.2, 5) the expansions.
        for (nu, x, ln_want) in [
            (15.0, 10.0, -0.198_768_160_370_376_255_43),
            (15.0, 15.0, -0.795_363_286_779_441_500_84),
            (7.0, 3.3, -0.155_563_121_727_107_273_75),
            (0.2, 5.0, -5.828_054_829_144_652_201),
            (2.0, 1.0, -0.5),
        ] {
            let got = ChiSquareTail::new(nu).unwrap().sf(x);
            let want = f64::exp(ln_want);
            assert!(rel(got, want) < 1e-13, "ν={nu} x={x}: {got} vs {want}");
        }
        // Everywhere else it agrees with exp(ln_sf), both sides of y = a + 1 and past the sums'
        // range, for whole, half-whole and other degrees of freedom.
        for nu in [1.0, 2.0, 3.0, 5.0, 7.3, 15.0, 30.0, 150.0] {
            let t = ChiSquareTail::new(nu).unwrap();
            for x in [
                1e-6, 0.3, 1.0, 4.0, 9.0, 15.0, 16.5, 17.0, 40.0, 150.0, 599.0, 601.0,
            ] {
                let want = t.ln_sf(x).exp();
                if want > 1e-290 {
                    assert!(
                        rel(t.sf(x), want) < 1e-13,
                        "ν={nu} x={x}: {} vs {want}",
                        t.sf(x)
                    );
                }
            }
            assert_eq!(t.sf(0.0), 1.0);
            assert_eq!(t.sf(-1.0), 1.0);
            assert_eq!(t.sf(f64::INFINITY), 0.0);
            assert!(t.sf(f64::NAN).is_nan());
            assert!((0.0..=1.0).contains(&t.sf(1e5)));
        }
    }

    #[test]
    fn sf_by_the_sum_of_q_matches_the_expansions_on_both_sides() {
        // sf takes the finite sum of Q (with erfcx for half-whole a) on the sums' whole range,
        // also below y = a + 1 where ln_sf takes P: the same probability as the general
        // expansions (see whole_dof_sums_match_the_expansions for their own 2e-13), never above 1
        for nu in 1..=CLOSED_MAX_DOF {
            let t = ChiSquareTail::new(nu as f64).unwrap();
            for i in 1..=2000 {
                let y = 1e-3 * 1.006_f64.powi(i);
                if y > CLOSED_MAX_Y {
                    break;
                }
                let want = t.ln_q_expansion(y).exp();
                let got = t.sf(2.0 * y);
                assert!(got <= 1.0, "ν={nu} y={y}: {got}");
                if want > 1e-290 {
                    assert!(rel(got, want) < 2e-13, "ν={nu} y={y}: {got} vs {want}");
                }
            }
        }
        // mpmath: P(χ²_15 > 10) and P(χ²_7 > 3.3) lie below y = a + 1, and near x = 0 Q is 1
        // to the bit
        assert!(
            rel(
                ChiSquareTail::new(15.0).unwrap().sf(10.0),
                0.819_739_919_503_601_5
            ) < 1e-14
        );
        assert!(
            rel(
                ChiSquareTail::new(7.0).unwrap().sf(3.3),
                0.855_933_047_251_493_1
            ) < 1e-14
        );
        assert_eq!(ChiSquareTail::new(15.0).unwrap().sf(1e-300), 1.0);
        assert_eq!(ChiSquareTail::new(16.0).unwrap().sf(1e-300), 1.0);
    }

    #[test]
    fn large_dof_keeps_precision() {
        let cases = [
            (3000.0, 3000.0, -0.700_037_990_069_292_849_29),
            (3000.0, 4000.0, -71.961_744_255_483_593_087),
            (3000.0, 2000.0, -3.152_079_337_054_168_408_2e-49),
            (30000.0, 30500.0, -3.861_329_902_562_863_140_2),
            (1e6, 1.01e6, -27.728_796_160_458_735_457),
        ];
        for (nu, x, want) in cases {
            let got = ln_chi2_sf(nu, x);
            assert!(rel(got, want) < 1e-11, "ν={nu} x={x}: {got} vs {want}");
        }
    }

    /// `P(χ²_{2m} > x) = e^{−x/2} Σ_{i<m} (x/2)^i / i!`, evaluated with a log-sum-exp.
    fn even_dof_closed_form(m: usize, x: f64) -> f64 {
        let y = x / 2.0;
        let terms: Vec<f64> = (0..m)
            .map(|i| i as f64 * y.ln() - ln_gamma(i as f64 + 1.0))
            .collect();
        let max = terms.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        -y + max + terms.iter().map(|t| (t - max).exp()).sum::<f64>().ln()
    }

    #[test]
    fn even_dof_match_the_closed_form() {
        for m in [1usize, 2, 3, 5, 8, 15, 40, 200] {
            for x in [0.7, 3.0, 10.0, 30.0, 100.0, 450.0, 2e3, 5e4] {
                let want = even_dof_closed_form(m, x);
                let got = ln_chi2_sf(2.0 * m as f64, x);
                // The closed form computes −x/2 + ln Σ: it carries an absolute error ~ε·x/2.
                let tol = 1e-12 * want.abs() + 1e-14 * (x / 2.0).max(1.0);
                assert!(
                    (got - want).abs() < tol,
                    "ν={} x={x}: {got} vs {want}",
                    2 * m
                );
            }
        }
    }

    #[test]
    fn whole_dof_sums_match_the_expansions() {
        // Every whole ν the sums take, across the range where they are used, both sides of
        // y = a + 1: the same logarithm as the general series / continued fraction to 1e-13
        // (the expansion's prefactor `exp(a ln y − …)` carries ~a|ln y|·ε: 1e-13 at ν = 60,
        // y = 1.5e-3, where the sums are within 1e-14 of mpmath, below).
        for nu in 1..=CLOSED_MAX_DOF {
            let t = ChiSquareTail::new(nu as f64).unwrap();
            assert!(t.sums.is_some(), "ν={nu}");
            for i in 1..=2000 {
                let y = 1e-3 * 1.006_f64.powi(i);
                if y > CLOSED_MAX_Y {
                    break;
                }
                let want = t.ln_q_expansion(y);
                let got = t.ln_sf(2.0 * y);
                assert!(rel(got, want) < 2e-13, "ν={nu} y={y}: {got} vs {want}");
            }
        }
        // mpmath (60 digits, ln1p(−P)), both sides of y = a + 1
        let cases = [
            (
                60.0,
                0.002915431091704653,
                -3.061_334_812_666_361_455_3e-118,
            ),
            (15.0, 6.0, -0.020_460_141_759_275_771_317),
            (15.0, 16.0, -0.962_199_439_983_311_221_65),
            (15.0, 18.0, -1.336_873_688_439_599_619_6),
            (3.0, 0.4, -0.061_617_463_754_097_931_234),
            (1.0, 4.0, -3.090_037_153_122_086_639_4),
            (60.0, 58.0, -0.599_345_619_454_453_406_77),
            (60.0, 80.0, -3.141_251_065_344_277_528),
            (4.0, 0.02, -0.000_049_669_146_831_917_151_785),
        ];
        for (nu, x, want) in cases {
            let got = ln_chi2_sf(nu, x);
            assert!(rel(got, want) < 1e-14, "ν={nu} x={x}: {got} vs {want}");
        }
        // Not whole, or too many: no sums.
        for nu in [0.5, 15.5, 61.0, 3000.0] {
            assert!(ChiSquareTail::new(nu).unwrap().sums.is_none(), "ν={nu}");
        }
        // Beyond CLOSED_MAX_Y, and where yᵃ underflows, the general expansions.
        let t = ChiSquareTail::new(15.0).unwrap();
        assert_eq!(t.ln_sf(2.0 * 400.0), t.ln_q_expansion(400.0));
        let t = ChiSquareTail::new(60.0).unwrap();
        assert_eq!(t.ln_sf(1e-12), t.ln_q_expansion(0.5e-12));
    }

    #[test]
    fn ln1p_minus_matches_both_branches() {
        // (t, ln(1+t) − t) from mpmath; |t| < 0.1 takes the series, the rest ln(1+t) − t, which
        // cancels by a factor ~2/|t| (≤ 20 here): hence the 1e-14.
        let cases = [
            (-0.5, -0.193_147_180_559_945_31),
            (-0.1, -0.005_360_515_657_826_301_2),
            (-0.0999, -0.005_349_410_719_097_487),
            (-1e-3, -5.003_335_835_335_001_4e-7),
            (1e-8, -4.999_999_966_666_666_9e-17),
            (0.05, -0.001_209_835_830_567_996_9),
            (0.0999, -0.004_680_733_419_066_091_2),
            (0.1, -0.004_689_820_195_675_14),
            (2.0, -0.901_387_711_331_890_31),
        ];
        for (t, want) in cases {
            let got = ln1p_minus(t, f64::ln_1p(t));
            assert!(rel(got, want) < 1e-14, "t={t}: {got} vs {want}");
        }
    }

    #[test]
    fn edge_arguments() {
        let t = ChiSquareTail::new(15.0).unwrap();
        assert_eq!(t.ln_sf(0.0), 0.0);
        assert_eq!(t.ln_sf(-3.0), 0.0);
        assert_eq!(t.ln_sf(f64::INFINITY), f64::NEG_INFINITY);
        assert!(t.ln_sf(f64::NAN).is_nan());
        assert!(ChiSquareTail::new(0.0).is_err());
        assert!(ChiSquareTail::new(f64::NAN).is_err());
        assert!(ln_chi2_sf(-1.0, 1.0).is_nan());
    }

    proptest! {
        #[test]
        fn tail_is_a_log_probability_and_decreasing(
            nu in 0.5f64..500.0, x in 0.0f64..1e5, dx in 0.0f64..100.0
        ) {
            let t = ChiSquareTail::new(nu).unwrap();
            let a = t.ln_sf(x);
            let b = t.ln_sf(x + dx);
            prop_assert!(a.is_finite() && a <= 0.0);
            prop_assert!(b <= a + 1e-12 * a.abs().max(1e-300));
        }
    }

    #[test]
    fn beyond_the_negligible_point_the_tail_vanishes_next_to_c() {
        for dof in [3.0, 15.0, 30.0, 150.0] {
            let t = ChiSquareTail::new(dof).unwrap();
            for c in [0.5, 1.0, 0.01, 1e-6, 3.0] {
                let x = t.negligible_beyond(c);
                assert!(x.is_finite() && x > dof, "dof {dof}, c {c}: {x}");
                // A little below it the tail is still above the bound (the shortcut is not
                // wastefully late) …
                assert!(t.ln_sf(0.98 * x) > c.ln() - 40.2 - 1.0, "dof {dof}, c {c}");
                // … and from it on, adding the likelihood to c changes nothing (not too early).
                for f in [1.0, 1.0 + 1e-12, 1.5, 3.0, 1e3] {
                    let l = t.ln_sf(f * x).exp();
                    assert_eq!(l + c, c, "dof {dof}, c {c}, x {}", f * x);
                }
            }
            assert_eq!(t.negligible_beyond(0.0), f64::INFINITY);
            assert_eq!(t.negligible_beyond(f64::NAN), f64::INFINITY);
        }
    }
}
