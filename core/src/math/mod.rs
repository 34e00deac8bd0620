//! The transcendental functions every result goes through, the same bits on every target.
//!
//! `f64::ln`, `exp`, `sin`, `hypot`, ... call the platform's C math library: glibc natively,
//! compiler-builtins' port of musl's libm on `wasm32-unknown-unknown`. Both are accurate to an ulp
//! but round differently: on random arguments glibc and libm disagree in the last bit for about
//! 10 % of `exp` and `hypot` calls, 3 % of `sin`/`cos`, 0.3 % of `ln`. A belief is a product of
//! hundreds of `exp`s, so the page's live run drifted from the native one in the last bits. Every
//! function here is the [`libm`] crate's (pure Rust, the same code on every target), so a seed
//! gives the same numbers natively and in the browser. `sqrt` and the arithmetic are IEEE
//! correctly rounded everywhere and stay std's. nalgebra's scalar math goes through libm too (its
//! `libm-force` feature, set in `core/Cargo.toml`): its SVD calls `hypot`.
//!
//! [`erfcx`] (`e^{x²} erfc(x)`, for the χ² tails) is Johnson's table of polynomials
//! (`math/erfcx.rs`): arithmetic only.
//!
//! [`standard_normal`] is rand_distr's ziggurat with these functions (`math/normal.rs`).

mod erfcx;
mod normal;

pub use erfcx::erfcx;
pub use normal::standard_normal;

/// Natural logarithm.
#[inline]
pub fn ln(x: f64) -> f64 {
    libm::log(x)
}

/// `ln(1 + x)`, accurate near 0.
#[inline]
pub fn ln_1p(x: f64) -> f64 {
    libm::log1p(x)
}

/// `e^x`.
#[inline]
pub fn exp(x: f64) -> f64 {
    libm::exp(x)
}

/// The complementary error function `erfc(x) = 1 − erf(x)`, accurate where it is small.
#[inline]
pub fn erfc(x: f64) -> f64 {
    libm::erfc(x)
}

/// `√(x² + y²)` without overflow.
#[inline]
pub fn hypot(x: f64, y: f64) -> f64 {
    libm::hypot(x, y)
}

/// Sine (radians).
#[inline]
pub fn sin(x: f64) -> f64 {
    libm::sin(x)
}

/// Cosine (radians).
#[inline]
pub fn cos(x: f64) -> f64 {
    libm::cos(x)
}

/// `(sin x, cos x)`.
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    libm::sincos(x)
}

/// Tangent (radians).
#[inline]
pub fn tan(x: f64) -> f64 {
    libm::tan(x)
}

/// Arc cosine, in `[0, π]`.
#[inline]
pub fn acos(x: f64) -> f64 {
    libm::acos(x)
}

/// The angle of `(x, y)`, `atan2(y, x)` in `(-π, π]`.
#[inline]
pub fn atan2(y: f64, x: f64) -> f64 {
    libm::atan2(y, x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_functions_are_accurate_to_an_ulp_of_std() {
        // Not equal to std's natively (that is the point), but within an ulp on a sweep.
        let ulps = |a: f64, b: f64| (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs();
        for k in 1..2000 {
            let x = k as f64 * 0.0137 - 9.0;
            assert!(ulps(exp(x), x.exp()) <= 1, "exp {x}");
            assert!(ulps(sin(x), x.sin()) <= 1, "sin {x}");
            assert!(ulps(cos(x), x.cos()) <= 1, "cos {x}");
            assert!(
                ulps(hypot(x, 0.7 * x + 1.0), x.hypot(0.7 * x + 1.0)) <= 1,
                "hypot {x}"
            );
            assert!(ulps(atan2(x, 1.3), x.atan2(1.3)) <= 1, "atan2 {x}");
            let y = k as f64 * 0.37;
            assert!(ulps(ln(y), y.ln()) <= 1, "ln {y}");
            let z = k as f64 / 2000.0 - 0.5;
            assert!(ulps(ln_1p(z), z.ln_1p()) <= 1, "ln_1p {z}");
            assert!(ulps(acos(z), z.acos()) <= 1, "acos {z}");
            assert_eq!(sin_cos(x), (sin(x), cos(x)), "sin_cos {x}");
        }
        assert_eq!(exp(0.0), 1.0);
        assert_eq!(ln(1.0), 0.0);
        assert_eq!(ln(0.0), f64::NEG_INFINITY);
        assert!(ln(-1.0).is_nan());
        assert_eq!(exp(-800.0), 0.0);
        assert_eq!(hypot(3.0, 4.0), 5.0);
        assert_eq!(hypot(1e300, 1e300), 1e300 * std::f64::consts::SQRT_2);
    }
}
