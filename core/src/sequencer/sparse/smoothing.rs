//! The first-order method: an accelerated projected gradient method on a smoothed spectral
//! objective over the reversible chains `F` (see docs/DESIGN.md, "First-order solver").
//!
//! Objective: `f(s) = ‖M(s)‖₂ = max_i |λ_i|` over the eigenvalues of `M(s)` on `q⊥` (FMRMC; both
//! ends of the spectrum), or `λ_max` (the time-discounted design; the top end only). Smoothing: the
//! entropy (log-sum-exp) smoothing `f_μ = μ ln Σ_i (e^{λ_i/μ} + e^{−λ_i/μ})` over the Ritz pairs of
//! a block Krylov space at each end, whose gradient `Σ_i ω_i ∇λ_i` spreads the weight over a cluster
//! of (near-)repeated eigenvalues instead of picking one eigenvector as a subgradient does: that is
//! what keeps the method from zig-zagging between the copies of the optimum's repeated eigenvalue.
//! Steps: FISTA (accelerated projected gradient) on `f_μ` with backtracking that also lets the step
//! grow (×1.25 after each step, halved while a step fails the quadratic model's decrease: the
//! worst-case step `μ / L²` is orders of magnitude too small on large graphs, whose eigenvectors
//! spread over thousands of regions), momentum restarted when `f_μ` rises, and `μ` halved
//! (relative to the current gap `1 − f`) every `stage` steps. Only projected points (chains) are
//! candidates for the result; the extrapolated points only give gradients.
//! Every evaluation gives `Y = Σ ω_i u_i u_iᵀ` with `‖Y‖_* ≤ 1`, hence the lower bound
//! `min_F ⟨Y, M(s)⟩ ≤ min_F f` by LP duality ([`ReversibleSpace::dual_bound`]); the best bound is
//! kept and the method stops once it certifies the requested relative gap.

use super::krylov::{Filter, KrylovSize, Ritz, extreme_ritz_pairs_filtered};
use super::projection::project;
use super::reversible::ReversibleSpace;
use crate::math;

/// Which end(s) of the spectrum of `M(s)` on `q⊥` the objective is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Sides {
    /// `max |λ|` (the SLEM of a reversible chain).
    Both,
    /// `λ_max`.
    Top,
    /// `σ_max(B(s))`, `B = P − w1ᵀ = D M(s) D⁻¹` (the upper bound; `D = diag(q)`): the top
    /// eigenpairs `(σ², v)` of `BᵀB` (positive semidefinite, side `n`, two products a step), the
    /// left vectors `u = B v / ‖B v‖`.
    Norm,
}

impl Sides {
    /// The scale `μ` and the stopping test are relative to: the gap `1 − f` (at least 1e-12);
    /// for the upper bound, whose `f` exceeds 1 for targets far from uniform (`‖P − w1ᵀ‖₂ ≥
    /// ‖w‖√n` at `P = I`), `max(f − 1, f/100)` there.
    fn scale(self, f: f64) -> f64 {
        match self {
            Sides::Norm if f >= 1.0 => (f - 1.0).max(0.01 * f),
            _ => (1.0 - f).max(1e-12),
        }
    }
}

/// Settings of the first-order solver.
#[derive(Clone, Debug, PartialEq)]
pub struct FirstOrderOptions {
    /// Evaluations of the objective (block Krylov solves) at most.
    pub max_iterations: usize,
    /// And at most `max(300, work / n)` evaluations on `n` regions: each costs time linear in `n`,
    /// so this bounds the solve's work on large graphs (a count, not a clock: the same chain on
    /// every machine).
    pub work: usize,
    /// Stop once the certified gap `(f − bound) / (1 − f)` is at most this.
    pub tolerance: f64,
    /// Ritz pairs kept at each end of the spectrum (the block of the Krylov space is twice this
    /// for FMRMC).
    pub ritz_pairs: usize,
    /// Block products per evaluation (the Krylov space holds `block × (steps + 1)` vectors).
    pub krylov_steps: usize,
    /// Degree of the Chebyshev filter of each block product once there is a warm start (1: none;
    /// see [`super::krylov`]) at up to 1,000 regions: products of `M(s)` per block product. Above
    /// that it grows like `√(n / 1000)` up to 4× (the wanted eigenvalues' separation shrinks like
    /// the inverse square of the graph's length, and a Chebyshev polynomial's reach grows with
    /// its degree): 10 gives 10 at 1,000 regions and 32 at 10,000.
    pub filter_degree: usize,
    /// Steps per smoothing stage (`μ` halves after each).
    pub stage: usize,
    /// First and smallest `μ`, relative to `1 − f`.
    pub mu_start: f64,
    pub mu_min: f64,
    /// Krylov steps of the final, more accurate evaluation of the returned and the
    /// Metropolis-Hastings chain.
    pub final_steps: usize,
    /// The share of the evaluation budget (`max_iterations` and the `work` bound, rounded up) a
    /// redesign warm-started from the previous design on the same graph gets
    /// ([`super::design_sparse_warm`]).
    pub warm_budget: f64,
}

impl Default for FirstOrderOptions {
    fn default() -> Self {
        Self {
            max_iterations: 3000,
            work: 300_000,
            tolerance: 1e-4,
            ritz_pairs: 4,
            krylov_steps: 8,
            filter_degree: 10,
            stage: 100,
            mu_start: 0.05,
            mu_min: 2e-5,
            final_steps: 20,
            warm_budget: 0.25,
        }
    }
}

/// One evaluation of the objective at a point.
#[derive(Clone, Debug)]
pub(crate) struct Evaluation {
    /// `f` from the Ritz values (a lower estimate of the exact value, within the residuals).
    pub value: f64,
    pub smoothed: f64,
    /// The Ritz pairs (ascending) and the weights `ω` of `Y`. For [`Sides::Norm`]: the singular
    /// values `σ` (square roots of the Ritz values of `BᵀB`), the right vectors `v`, and the
    /// residuals `‖H z − σ z‖` of `z = (u, v)/√2` for the dilation `H = [[0, B], [Bᵀ, 0]]`.
    pub ritz: Ritz,
    pub weights: Vec<f64>,
    /// The left singular vectors `u` ([`Sides::Norm`] only; else empty).
    pub left: Vec<Vec<f64>>,
}

/// How an evaluation's Krylov space is built: `pairs` Ritz pairs at each end, `steps` block
/// products, each filtered with a Chebyshev polynomial of `degree` (1: none).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Krylov {
    pub pairs: usize,
    pub steps: usize,
    pub degree: usize,
}

impl Krylov {
    pub fn of(opts: &FirstOrderOptions, steps: usize, n: usize) -> Self {
        let base = opts.filter_degree;
        let scaled = (base as f64 * (n as f64 / 1000.0).sqrt()).round() as usize;
        Self {
            pairs: opts.ritz_pairs,
            steps,
            degree: scaled.clamp(base, 4 * base),
        }
    }
}

/// The Ritz pairs of `M(s)` on `q⊥` and the smoothed objective with parameter `mu`.
pub(crate) fn evaluate(
    space: &ReversibleSpace,
    s: &[f64],
    sides: Sides,
    mu: f64,
    warm: &[Vec<f64>],
    krylov: Krylov,
) -> Evaluation {
    let n = space.n();
    let pairs = krylov.pairs;
    let diag = space.linear_diagonal(s);
    let slots = space.slot_values(s);
    let apply = |x: &[f64], y: &mut [f64]| space.apply_slots(&slots, &diag, x, y);
    let normal = |x: &[f64], y: &mut [f64]| {
        let mut bx = vec![0.0; x.len()];
        space.apply_deviation(s, &diag, x, &mut bx);
        space.apply_deviation_transpose(s, &diag, &bx, y);
    };
    let op: &(dyn Fn(&[f64], &mut [f64]) + Sync) = match sides {
        Sides::Norm => &normal,
        _ => &apply,
    };
    let (low, block) = match sides {
        Sides::Both => (pairs, 2 * pairs),
        Sides::Top | Sides::Norm => (0, pairs.max(2)),
    };
    let filter = if krylov.degree > 1 {
        filter_interval(space, s, &diag, op, warm, sides, pairs).map(|(lo, hi)| Filter {
            low: lo,
            high: hi,
            degree: krylov.degree,
        })
    } else {
        None
    };
    let q = space.q.as_slice();
    // `BᵀB` has `w` in its kernel, not `q`: nothing to deflate.
    let deflate: &[&[f64]] = match sides {
        Sides::Norm => &[],
        _ => &[q],
    };
    let mut ritz = extreme_ritz_pairs_filtered(
        n,
        op,
        deflate,
        warm,
        KrylovSize {
            block,
            steps: krylov.steps,
        },
        filter,
        low,
        pairs,
    );
    let left = match sides {
        Sides::Norm => singular_pairs(space, s, &diag, &mut ritz),
        _ => Vec::new(),
    };
    let (value, smoothed, weights) = smooth(&ritz.values, sides, mu);
    Evaluation {
        value,
        smoothed,
        ritz,
        weights,
        left,
    }
}

/// Turns the Ritz pairs `(θ, v)` of `BᵀB` into singular triples: `σ = √θ` (θ clipped at 0), the
/// left vectors `u = B v / ‖B v‖` (returned; 0 where `B v = 0`, which keeps `‖Y‖_* ≤ 1`), and the
/// residual `‖BᵀB v − θ v‖` into the dilation's `‖Bᵀu − σ v‖ / √2` (`B v = σ u` exactly), so an
/// eigenvalue of `H`, a singular value of `B`, lies within it of `σ`.
fn singular_pairs(
    space: &ReversibleSpace,
    s: &[f64],
    diag: &[f64],
    ritz: &mut Ritz,
) -> Vec<Vec<f64>> {
    let n = space.n();
    let mut left = Vec::with_capacity(ritz.vectors.len());
    for k in 0..ritz.vectors.len() {
        let mut u = vec![0.0; n];
        space.apply_deviation(s, diag, &ritz.vectors[k], &mut u);
        let norm = u.iter().map(|x| x * x).sum::<f64>().sqrt();
        let sigma = ritz.values[k].max(0.0).sqrt();
        if norm > 0.0 && norm.is_finite() {
            u.iter_mut().for_each(|x| *x /= norm);
        } else {
            u.iter_mut().for_each(|x| *x = 0.0);
        }
        ritz.residuals[k] = if sigma > 0.0 {
            ritz.residuals[k] / (sigma * std::f64::consts::SQRT_2)
        } else {
            ritz.residuals[k].sqrt()
        };
        ritz.values[k] = sigma;
        left.push(u);
    }
    left
}

/// The affine map `s ↦ ⟨Y, ·⟩` of the evaluation's `Y` (its constant and gradient): the objective's
/// gradient when `ω` are the smoothing's weights.
pub(crate) fn gradient(space: &ReversibleSpace, ev: &Evaluation, sides: Sides) -> (f64, Vec<f64>) {
    match sides {
        Sides::Norm => space.pairing_bilinear(&ev.weights, &ev.left, &ev.ritz.vectors),
        _ => space.pairing(&ev.weights, &ev.ritz.vectors),
    }
}

/// The interval the Chebyshev filter damps, from the warm start (the last evaluation's Ritz
/// vectors, ascending): their Rayleigh quotients at `s`, sorted; above the `pairs`-th largest and
/// (both ends) below the `pairs`-th smallest is what is wanted. For the top end only, the lower end
/// is Gershgorin's bound on the spectrum of `A(s)` (rows of `W^{-1/2} A W^{1/2}`, which has the
/// same eigenvalues); for the upper bound's `BᵀB`, 0 (it is positive semidefinite). `None` without
/// a warm start of a block's size, or an empty interval.
fn filter_interval(
    space: &ReversibleSpace,
    s: &[f64],
    diag: &[f64],
    op: &(dyn Fn(&[f64], &mut [f64]) + Sync),
    warm: &[Vec<f64>],
    sides: Sides,
    pairs: usize,
) -> Option<(f64, f64)> {
    let wanted = match sides {
        Sides::Both => 2 * pairs,
        Sides::Top | Sides::Norm => pairs,
    };
    if pairs == 0 || warm.len() < wanted {
        return None;
    }
    let mut image = vec![0.0; space.n()];
    let mut quotients: Vec<f64> = warm
        .iter()
        .map(|u| {
            op(u, &mut image);
            let uu: f64 = u.iter().map(|x| x * x).sum();
            u.iter().zip(&image).map(|(a, b)| a * b).sum::<f64>() / uu
        })
        .collect();
    if quotients.iter().any(|v| !v.is_finite()) {
        return None;
    }
    quotients.sort_by(f64::total_cmp);
    let high = quotients[quotients.len() - pairs];
    let low = match sides {
        Sides::Both => quotients[pairs - 1],
        Sides::Norm => 0.0,
        Sides::Top => (0..space.n())
            .map(|j| {
                let off: f64 = space
                    .neighbours(j)
                    .map(|(o, e)| s[e].abs() * space.coefficient(j, o))
                    .sum();
                diag[j] - off
            })
            .fold(f64::INFINITY, f64::min),
    };
    (high > low).then_some((low, high))
}

/// `(f, f_μ, ω)` from the Ritz values. No Ritz values (the Krylov space was empty: a point with
/// non-finite entries, or a failed eigensolve) read as `f = +∞`, so such a point is never taken as
/// the best one nor passes a step's decrease test (it read as 0 before, and a 10,000-region solve
/// stopped on it as "certified").
fn smooth(values: &[f64], sides: Sides, mu: f64) -> (f64, f64, Vec<f64>) {
    if values.is_empty() || values.iter().any(|v| !v.is_finite()) {
        return (f64::INFINITY, f64::INFINITY, vec![0.0; values.len()]);
    }
    let top = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let value = match sides {
        Sides::Both => values.iter().fold(0.0f64, |m, v| m.max(v.abs())),
        Sides::Top | Sides::Norm => top,
    };
    let mut z = 0.0;
    let mut weights: Vec<f64> = values
        .iter()
        .map(|&v| {
            let up = math::exp((v - value) / mu);
            match sides {
                Sides::Both => {
                    let down = math::exp((-v - value) / mu);
                    z += up + down;
                    up - down
                }
                Sides::Top | Sides::Norm => {
                    z += up;
                    up
                }
            }
        })
        .collect();
    weights.iter_mut().for_each(|w| *w /= z);
    (value, value + mu * math::ln(z), weights)
}

/// What the solver found.
#[derive(Clone, Debug)]
pub(crate) struct Solution {
    pub s: Vec<f64>,
    /// `f` at `s` (Ritz estimate, as evaluated during the iterations).
    pub value: f64,
    /// The best lower bound on `min_F f` found.
    pub bound: f64,
    pub iterations: usize,
    /// The Ritz vectors at `s` (a warm start for a final evaluation).
    pub vectors: Vec<Vec<f64>>,
    /// The last iterate and its Ritz vectors: a second candidate (the ranking by [`score`] is
    /// pessimistic where the residuals are of the order of the differences between points).
    pub last: Vec<f64>,
    pub last_vectors: Vec<Vec<f64>>,
}

/// How a point ranks as a candidate: `f` plus the largest Ritz residual (an eigenvalue lies within
/// it of each Ritz value). The Ritz value alone underestimates `f`, the more so the less converged
/// the space: at 1,000 regions a first, cold evaluation read 0.99426 for a chain whose SLEM was
/// 0.9996, was kept as the best point, and the solve returned Metropolis-Hastings's chain.
fn score(ev: &Evaluation) -> f64 {
    ev.value + ev.ritz.residuals.iter().copied().fold(0.0, f64::max)
}

/// Minimises `f` over `F` from the feasible point `start`, its Ritz vectors `warm` (if known) the
/// first Krylov space's start.
pub(crate) fn minimise(
    space: &ReversibleSpace,
    start: Vec<f64>,
    warm: &[Vec<f64>],
    sides: Sides,
    opts: &FirstOrderOptions,
) -> Solution {
    let krylov = Krylov::of(opts, opts.krylov_steps, space.n());
    let eval = |s: &[f64], mu: f64, warm: &[Vec<f64>]| evaluate(space, s, sides, mu, warm, krylov);
    let max_evaluations = opts
        .max_iterations
        .min((opts.work / space.n().max(1)).max(300));
    let mut lambda = vec![0.0; space.n()];
    let mut rel_mu = opts.mu_start;
    let mut x = start;
    let first = eval(&x, 1.0, warm);
    let mut mu = rel_mu * sides.scale(first.value);
    let mut ev_x = resmooth(first, sides, mu);
    let mut best = Solution {
        value: ev_x.value,
        s: x.clone(),
        bound: f64::NEG_INFINITY,
        iterations: 0,
        vectors: ev_x.ritz.vectors.clone(),
        last: Vec::new(),
        last_vectors: Vec::new(),
    };
    // The step adapts to the local curvature (backtracking, growth) from a start at the scale of
    // the problem: a step that moves the largest entry by a tenth of the largest `s`. (The
    // worst-case `μ / L²` is 10⁸–10¹⁰ times too small at ship scale, where the gradient's entries
    // are products of eigenvectors spread over thousands of regions: growing from there took the
    // whole budget of evaluations.)
    let mut tau = initial_step(space, &x, &ev_x, sides).max(mu / space.lipschitz_squared());
    let mut y = x.clone();
    let mut t = 1.0f64;
    let mut warm = ev_x.ritz.vectors.clone();
    let (mut evaluations, mut steps) = (1usize, 0usize);
    let mut best_score = score(&ev_x);
    'outer: while evaluations < max_evaluations {
        // Gradient at the extrapolated point (not always a chain: `f` is defined on all of R^m).
        let ev_y = eval(&y, mu, &warm);
        evaluations += 1;
        let (_, g) = gradient(space, &ev_y, sides);
        warm = ev_y.ritz.vectors.clone();
        // Backtracking: the projected step must decrease f_μ as its quadratic model promises.
        let (x_new, ev_new) = loop {
            let target: Vec<f64> = y.iter().zip(&g).map(|(a, gi)| a - tau * gi).collect();
            let x_new = project(space, &target, &mut lambda);
            let ev_new = eval(&x_new, mu, &warm);
            evaluations += 1;
            if score(&ev_new) < best_score {
                best_score = score(&ev_new);
                best.value = ev_new.value;
                best.s = x_new.clone();
                best.vectors = ev_new.ritz.vectors.clone();
            }
            let (mut lin, mut sq) = (0.0, 0.0);
            for ((a, b), gi) in x_new.iter().zip(&y).zip(&g) {
                let d = a - b;
                lin += gi * d;
                sq += d * d;
            }
            let model = ev_y.smoothed + lin + sq / (2.0 * tau);
            if ev_new.smoothed <= model + 1e-14 * model.abs() || evaluations >= max_evaluations {
                break (x_new, ev_new);
            }
            tau *= 0.5;
        };
        steps += 1;
        if steps % 10 == 1 {
            let (constant, g_new) = gradient(space, &ev_new, sides);
            best.bound = best.bound.max(space.dual_bound(constant, &g_new, 20));
        }
        // FISTA's momentum, restarted when the smoothed value rises.
        if ev_new.smoothed > ev_x.smoothed {
            t = 1.0;
            y = x_new.clone();
        } else {
            let t_next = 0.5 * (1.0 + (1.0 + 4.0 * t * t).sqrt());
            let beta = (t - 1.0) / t_next;
            y = x_new
                .iter()
                .zip(&x)
                .map(|(a, b)| a + beta * (a - b))
                .collect();
            t = t_next;
        }
        x = x_new;
        warm = ev_new.ritz.vectors.clone();
        ev_x = ev_new;
        tau *= 1.25;
        // The Ritz value underestimates f; adding the largest residual makes the stop stricter
        // (an eigenvalue lies within it of each Ritz value, though not always the extreme one,
        // so this is not a certified upper estimate; the returned chain's SLEM is re-evaluated).
        let upper = best_score;
        let room = match sides {
            Sides::Norm => sides.scale(upper),
            _ => 1.0 - upper,
        };
        if upper - best.bound <= opts.tolerance * room {
            break 'outer;
        }
        if steps % opts.stage.max(1) == 0 {
            rel_mu = (0.5 * rel_mu).max(opts.mu_min);
            let new_mu = rel_mu * sides.scale(best.value);
            tau *= new_mu / mu;
            mu = new_mu;
            ev_x = resmooth(ev_x, sides, mu);
            t = 1.0;
            y = x.clone();
        }
    }
    // The last bounds at the best point, with the weights of several smoothings.
    let at_best = eval(&best.s, mu, &best.vectors);
    best.bound = best.bound.max(best_bound(space, at_best, sides));
    best.iterations = evaluations;
    best.last_vectors = ev_x.ritz.vectors;
    best.last = x;
    best
}

/// `0.1 max|s| / max|∇f_μ|` at the start (0 where either is 0 or not finite).
fn initial_step(space: &ReversibleSpace, s: &[f64], ev: &Evaluation, sides: Sides) -> f64 {
    let (_, g) = gradient(space, ev, sides);
    let largest = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let step = 0.1 * largest(s) / largest(&g);
    if step.is_finite() { step } else { 0.0 }
}

/// The best of the dual bounds from the Ritz pairs of `ev` weighted by the smoothing at
/// `μ = ρ (1 − f)` for `ρ` from 1 down to 1e-5.
fn best_bound(space: &ReversibleSpace, ev: Evaluation, sides: Sides) -> f64 {
    let gap = sides.scale(ev.value);
    let mut bound = f64::NEG_INFINITY;
    let mut rho = 1.0;
    let mut ev = ev;
    while rho >= 1e-5 {
        ev = resmooth(ev, sides, rho * gap);
        let (constant, g) = gradient(space, &ev, sides);
        bound = bound.max(space.dual_bound(constant, &g, 50));
        rho *= 0.5;
    }
    bound
}

/// The same Ritz pairs smoothed with another `mu`.
fn resmooth(mut ev: Evaluation, sides: Sides, mu: f64) -> Evaluation {
    let (value, smoothed, weights) = smooth(&ev.ritz.values, sides, mu);
    ev.value = value;
    ev.smoothed = smoothed;
    ev.weights = weights;
    ev
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn smoothing_bounds_the_maximum() {
        let values = [-0.9, -0.2, 0.5, 0.85];
        let (f, fmu, w) = smooth(&values, Sides::Both, 0.01);
        assert_eq!(f, 0.9);
        assert!(fmu >= f && fmu <= f + 0.01 * (8.0f64).ln() + 1e-15);
        // The weight goes to the extreme eigenvalue, with its sign; |ω| sums to at most 1.
        assert!(w[0] < -0.99 && w.iter().map(|x| x.abs()).sum::<f64>() <= 1.0 + 1e-15);
        let (f, _, w) = smooth(&values, Sides::Top, 0.01);
        assert_eq!(f, 0.85);
        assert!(w[3] > 0.99 && w[0] >= 0.0);
        // A repeated top eigenvalue shares the weight equally.
        let (_, _, w) = smooth(&[0.1, 0.7, 0.7], Sides::Top, 0.001);
        assert!((w[1] - 0.5).abs() < 1e-12 && (w[2] - 0.5).abs() < 1e-12);
        // Nothing evaluated: never a candidate.
        let (f, fmu, w) = smooth(&[], Sides::Both, 0.01);
        assert!(f == f64::INFINITY && fmu == f64::INFINITY && w.is_empty());
    }
}
