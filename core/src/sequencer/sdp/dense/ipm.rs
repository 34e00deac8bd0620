//! The interior-point iteration: homogeneous self-dual embedding of
//!
//! ```text
//! primal  minimise cᵀu        s.t.  s = h + A u,  s ∈ K
//! dual    maximise −hᵀz       s.t.  Aᵀz = c,      z ∈ K
//! ```
//! (CVXOPT's `conelp` with `G = −A`): unknowns `(u, s, z, τ, κ)`, residuals
//! `r_x = cτ − Aᵀz`, `r_z = s − A u − hτ`, `r_τ = κ + cᵀu + hᵀz`, complementarity `s ∘ z`, `τκ`.
//! Each Newton system reduces to two solves with the Schur complement `M = Aᵀ H⁻¹ A` (one of them,
//! with right-hand side `(−c, h)`, shared by the predictor and the corrector) and a scalar equation for
//! `Δτ`.

use super::DenseOptions;
use super::cone::{ConeVec, Scaling};
use super::linalg::{cholesky_in_place, cholesky_solve, symmetric_eigen};
use super::operator::Operator;
use super::reduce::Reduction;
use super::structure::Compiled;
use crate::sequencer::sdp::problem::{ConicProblem, ConicSolution, SolveStatus};
use nalgebra::{DMatrix, DVector};

/// Convergence measures of an iterate.
#[derive(Clone, Copy, Debug)]
struct Metrics {
    pres: f64,
    dres: f64,
    gap_abs: f64,
    gap_rel: f64,
    /// Normalised residual of the primal-infeasibility certificate `z / (−hᵀz)` (∞ if `hᵀz ≥ 0`).
    pinf: f64,
    /// Normalised residual of the dual-infeasibility certificate `u / (−cᵀu)` (∞ if `cᵀu ≥ 0`).
    dinf: f64,
    /// `κ / τ`.
    kt_ratio: f64,
}

impl Metrics {
    fn solved(&self, feas: f64, gap_abs: f64, gap_rel: f64) -> bool {
        self.pres <= feas
            && self.dres <= feas
            && (self.gap_abs <= gap_abs || self.gap_rel <= gap_rel)
    }
}

/// How the iteration stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Stop {
    Solved,
    PrimalInfeasible,
    DualInfeasible,
    MaxIterations,
    /// A factorisation failed, an iterate left the interior or the step stalled.
    Numerical,
}

/// All vectors of one iteration, allocated once. A trailing `t` marks a scaled quantity
/// (`z̃ = W z`, `s̃ = W^{-T} s`).
struct Work {
    c: DVector<f64>,
    h: ConeVec,
    x: DVector<f64>,
    s: ConeVec,
    z: ConeVec,
    tau: f64,
    kappa: f64,
    // Residuals.
    rx: DVector<f64>,
    rz: ConeVec,
    /// `W^{-T} r_z`.
    rzt: ConeVec,
    rtau: f64,
    atz: DVector<f64>,
    ax: ConeVec,
    // The shared solve with right-hand side (−c, h): x1, z̃1, A x1, and W^{-T} h.
    x1: DVector<f64>,
    z1t: ConeVec,
    adx1: ConeVec,
    ht: ConeVec,
    // Newton systems.
    m: DMatrix<f64>,
    l: DMatrix<f64>,
    // Iterative refinement.
    du: DVector<f64>,
    adu: ConeVec,
    ddzt: ConeVec,
    ddz: ConeVec,
    u: ConeVec,
    t: ConeVec,
    rhs: DVector<f64>,
    dx: DVector<f64>,
    adx: ConeVec,
    dzt: ConeVec,
    dst: ConeVec,
    rc: ConeVec,
    dzt_aff: ConeVec,
    dst_aff: ConeVec,
    ds: ConeVec,
    dz: ConeVec,
    dtau: f64,
    dkappa: f64,
    // Trial point of the step.
    s_new: ConeVec,
    z_new: ConeVec,
}

pub(super) fn run(
    problem: &ConicProblem,
    compiled: &Compiled,
    reduction: Reduction,
    opts: &DenseOptions,
) -> ConicSolution {
    let c_full = DVector::from_column_slice(&problem.objective);
    let sizes: Vec<usize> = compiled.blocks.iter().map(|b| b.size).collect();
    let n_lp = compiled.nonneg.len();
    let mut op = Operator::new(compiled, reduction);
    let mut h = ConeVec::zeros(n_lp, &sizes);
    op.offset(&mut h);
    let c0 = c_full.dot(&op.red.x0);
    let Some((l, leak)) = drop_unseen_directions(&mut op, compiled, &c_full) else {
        return finish_numerical(&op);
    };
    let nz = op.dim();
    if nz == 0 {
        return fixed_point(problem, &op, &h, leak, opts);
    }
    let mut c = DVector::zeros(nz);
    op.red.project(&c_full, &mut c);
    let norm_c = c.norm();
    let norm_h = h.norm();
    let degree = compiled.degree() as f64;
    let mut w = Work::new(c, h, l, n_lp, &sizes);
    if !initial_point(&mut op, &mut w) {
        return finish_numerical(&op);
    }

    let mut scaling = Scaling::new(n_lp, &sizes);
    let mut iterations = 0;
    let mut last = None;
    let mut interior = scaling.compute(&w.s, &w.z).is_ok();
    let stop = loop {
        residuals(&mut op, &mut w);
        let metrics = measure(&w, c0, norm_c, norm_h);
        if !metrics.pres.is_finite() || !metrics.dres.is_finite() {
            break Stop::Numerical;
        }
        last = Some(metrics);
        if let Some(stop) = converged(&metrics, opts, iterations) {
            break stop;
        }
        if !interior {
            break Stop::Numerical;
        }
        if let Err(stop) = step(&mut op, &mut scaling, &mut w, &metrics, opts, degree) {
            break stop;
        }
        interior = true;
        iterations += 1;
    };

    let reduced_ok =
        last.is_some_and(|m| m.solved(opts.reduced_tol, opts.reduced_tol, opts.reduced_tol));
    let status = match stop {
        Stop::Solved => SolveStatus::Solved,
        Stop::PrimalInfeasible => SolveStatus::PrimalInfeasible,
        Stop::DualInfeasible => SolveStatus::DualInfeasible,
        Stop::MaxIterations => SolveStatus::Inaccurate,
        Stop::Numerical if reduced_ok => SolveStatus::Inaccurate,
        Stop::Numerical => SolveStatus::NumericalError,
    };
    finish(problem, &op, &w, status, leak, iterations)
}

/// The Cholesky factor of the Gram matrix `AᵀA` of the directions of `u` the cones see. Directions
/// no cone sees are dropped from `op` first (when the Gram matrix is ill-conditioned); if the
/// objective moves along one, the programme is unbounded as soon as it is feasible, and that
/// improving ray comes back with the factor. `None` when a factorisation fails.
fn drop_unseen_directions(
    op: &mut Operator,
    compiled: &Compiled,
    c_full: &DVector<f64>,
) -> Option<(DMatrix<f64>, Option<DVector<f64>>)> {
    let mut leak: Option<DVector<f64>> = None;
    let mut gram = DMatrix::zeros(op.dim(), op.dim());
    let mut l = DMatrix::zeros(op.dim(), op.dim());
    if op.dim() == 0 {
        return Some((l, leak));
    }
    op.schur(None, &mut gram);
    l.copy_from(&gram);
    if well_conditioned_cholesky(&mut l, &gram) {
        return Some((l, leak));
    }
    let nz = op.dim();
    let mut vectors = gram.clone();
    let (mut values, mut scratch) = (vec![0.0; nz], vec![0.0; nz]);
    if !symmetric_eigen(&mut vectors, &mut values, &mut scratch) {
        return None;
    }
    let max = values.iter().copied().fold(0.0, f64::max);
    let keep: Vec<usize> = (0..nz)
        .filter(|&i| values[i] > GRAM_RANK_TOL * max)
        .collect();
    let mut c_u = DVector::zeros(nz);
    op.red.project(c_full, &mut c_u);
    let mut dropped = DVector::zeros(nz);
    for i in (0..nz).filter(|i| !keep.contains(i)) {
        let v = vectors.column(i);
        dropped.axpy(v.dot(&c_u), &v, 1.0);
    }
    let dn2 = dropped.norm_squared();
    if dn2.sqrt() > 1e-9 * (1.0 + c_u.norm()) {
        let mut ray = DVector::zeros(compiled.n_vars);
        op.red.expand_direction(&(-dropped / dn2), &mut ray);
        leak = Some(ray);
    }
    let mut vk = DMatrix::zeros(nz, keep.len());
    for (k, &i) in keep.iter().enumerate() {
        vk.column_mut(k).copy_from(&vectors.column(i));
    }
    op.restrict(&vk);
    let nz = op.dim();
    gram = DMatrix::zeros(nz, nz);
    l = DMatrix::zeros(nz, nz);
    if nz > 0 {
        op.schur(None, &mut gram);
        l.copy_from(&gram);
        if !cholesky_in_place(&mut l) {
            return None;
        }
    }
    Some((l, leak))
}

impl Work {
    /// Every vector zero (τ = κ = 1), for `c`, `h` and the Gram factor `l` (of `c.len()` rows).
    fn new(c: DVector<f64>, h: ConeVec, l: DMatrix<f64>, n_lp: usize, sizes: &[usize]) -> Self {
        let nz = c.len();
        let cone = || ConeVec::zeros(n_lp, sizes);
        let vec = || DVector::<f64>::zeros(nz);
        Work {
            c,
            h,
            x: vec(),
            s: cone(),
            z: cone(),
            tau: 1.0,
            kappa: 1.0,
            rx: vec(),
            rz: cone(),
            rtau: 0.0,
            atz: vec(),
            rzt: cone(),
            ax: cone(),
            x1: vec(),
            z1t: cone(),
            adx1: cone(),
            ht: cone(),
            m: DMatrix::zeros(nz, nz),
            l,
            u: cone(),
            t: cone(),
            rhs: vec(),
            du: vec(),
            adu: cone(),
            ddzt: cone(),
            ddz: cone(),
            dx: vec(),
            adx: cone(),
            dzt: cone(),
            dst: cone(),
            rc: cone(),
            dzt_aff: cone(),
            dst_aff: cone(),
            ds: cone(),
            dz: cone(),
            dtau: 0.0,
            dkappa: 0.0,
            s_new: cone(),
            z_new: cone(),
        }
    }
}

/// The initial point (CVXOPT): the least-squares primal point ŝ = h + A û, the least-norm dual
/// point ẑ = −A v̂ with Aᵀẑ = c, each shifted into the interior of the cone when it is not inside
/// (with the Gram factor in `w.l`). False when either is not finite.
fn initial_point(op: &mut Operator, w: &mut Work) -> bool {
    op.adjoint(&w.h, &mut w.x);
    w.x.neg_mut();
    cholesky_solve(&w.l, &mut w.x);
    op.apply(&w.x, &mut w.s);
    w.s.axpy(1.0, &w.h);
    w.rhs.copy_from(&w.c);
    w.rhs.neg_mut();
    cholesky_solve(&w.l, &mut w.rhs);
    op.apply(&w.rhs, &mut w.z);
    w.z.scale(-1.0);
    for v in [&mut w.s, &mut w.z] {
        if !v.is_finite() {
            return false;
        }
        let alpha = v.max_violation();
        if alpha >= 0.0 {
            v.add_identity(1.0 + alpha);
        }
    }
    true
}

/// Where the iteration stops at an iterate of `metrics`, if it does: solved, a certificate of
/// infeasibility (once `κ/τ > 1`), or out of iterations.
fn converged(metrics: &Metrics, opts: &DenseOptions, iterations: usize) -> Option<Stop> {
    if metrics.solved(opts.tol_feas, opts.tol_gap_abs, opts.tol_gap_rel) {
        return Some(Stop::Solved);
    }
    if metrics.kt_ratio > 1.0 {
        if metrics.pinf <= opts.tol_infeas {
            return Some(Stop::PrimalInfeasible);
        }
        if metrics.dinf <= opts.tol_infeas {
            return Some(Stop::DualInfeasible);
        }
    }
    (iterations >= opts.max_iter).then_some(Stop::MaxIterations)
}

/// One predictor-corrector step from an interior iterate (`scaling` computed at it), to an
/// interior point again (`scaling` computed there). `Err` when a factorisation fails, the step
/// stalls, or no shortened step stays inside the cone.
fn step(
    op: &mut Operator,
    scaling: &mut Scaling,
    w: &mut Work,
    metrics: &Metrics,
    opts: &DenseOptions,
    degree: f64,
) -> Result<(), Stop> {
    op.schur(Some(scaling), &mut w.m);
    if !factor_regularised(&w.m, &mut w.l) {
        return Err(Stop::Numerical);
    }
    shared_solve(op, scaling, w);

    let mu = (w.s.dot(&w.z) + w.tau * w.kappa) / (degree + 1.0);
    // Predictor (affine scaling): σ = 0, r_c = −λ.
    scaling.complementarity_rhs(0.0, None, &mut w.rc);
    let rkappa = -w.tau * w.kappa;
    let alpha_aff = newton_direction(op, scaling, w, 1.0, rkappa, None);
    let gap = 1.0 - alpha_aff.min(1.0);
    let sigma = gap * gap * gap;
    // Corrector: centring plus Mehrotra's second-order term.
    std::mem::swap(&mut w.dst_aff, &mut w.dst);
    std::mem::swap(&mut w.dzt_aff, &mut w.dzt);
    let (dtau_aff, dkappa_aff) = (w.dtau, w.dkappa);
    scaling.complementarity_rhs(sigma * mu, Some((&w.dst_aff, &w.dzt_aff)), &mut w.rc);
    let rkappa = sigma * mu - w.tau * w.kappa - dtau_aff * dkappa_aff;
    let refine = metrics.dres <= REFINE_BELOW;
    let alpha_max = newton_direction(op, scaling, w, 1.0 - sigma, rkappa, Some(refine));
    let mut alpha = (opts.step_fraction * alpha_max).min(1.0);
    if alpha.is_nan() || alpha <= STALL_STEP {
        return Err(Stop::Numerical);
    }
    // ds from the primal equation −A dx + ds − h dτ = −η r_z, so that the primal residual falls
    // by exactly (1 − αη).
    w.ds.copy_from(&w.adx);
    w.ds.axpy(w.dtau, &w.h);
    w.ds.axpy(-(1.0 - sigma), &w.rz);
    // The step, shortened if round-off put the new point on the boundary (the next scaling
    // needs Cholesky factors of s and z).
    let mut interior = false;
    for _ in 0..BACKTRACKS {
        w.s_new.copy_from(&w.s);
        w.s_new.axpy(alpha, &w.ds);
        w.z_new.copy_from(&w.z);
        w.z_new.axpy(alpha, &w.dz);
        if scaling.compute(&w.s_new, &w.z_new).is_ok() {
            interior = true;
            break;
        }
        alpha *= 0.5;
    }
    if !interior {
        return Err(Stop::Numerical);
    }
    std::mem::swap(&mut w.s, &mut w.s_new);
    std::mem::swap(&mut w.z, &mut w.z_new);
    w.x.axpy(alpha, &w.dx, 1.0);
    w.tau += alpha * w.dtau;
    w.kappa += alpha * w.dkappa;
    Ok(())
}

/// Relative eigenvalue threshold of the Gram matrix `AᵀA` below which a direction counts as unseen.
const GRAM_RANK_TOL: f64 = 1e-13;
/// A step below this ends the iteration as stalled.
const STALL_STEP: f64 = 1e-10;
/// Below this relative dual residual the corrector's direction gets one step of iterative
/// refinement (see [`refine_dual`]).
const REFINE_BELOW: f64 = 1e-5;
/// At most this many refinement steps (a regularised Schur factor may need more than one).
const REFINE_STEPS: usize = 3;
/// Halvings of a step whose end point round-off put outside the cone.
const BACKTRACKS: usize = 4;

/// Cholesky of `gram` into `l`, accepted only when no pivot is tiny against the diagonal.
fn well_conditioned_cholesky(l: &mut DMatrix<f64>, gram: &DMatrix<f64>) -> bool {
    if !cholesky_in_place(l) {
        return false;
    }
    let max_diag = (0..gram.nrows()).map(|i| gram[(i, i)]).fold(0.0, f64::max);
    (0..l.nrows()).all(|i| l[(i, i)] * l[(i, i)] > GRAM_RANK_TOL * max_diag)
}

/// Cholesky of `m` into `l`, retried with growing diagonal regularisation.
fn factor_regularised(m: &DMatrix<f64>, l: &mut DMatrix<f64>) -> bool {
    let max_diag = (0..m.nrows()).map(|i| m[(i, i)]).fold(0.0, f64::max);
    if !max_diag.is_finite() {
        return false;
    }
    for delta in [0.0, 1e-14, 1e-12, 1e-10] {
        l.copy_from(m);
        for i in 0..m.nrows() {
            l[(i, i)] += delta * max_diag.max(1.0);
        }
        if cholesky_in_place(l) {
            return true;
        }
    }
    false
}

/// `r_x = cτ − Aᵀz`, `r_z = s − A u − hτ`, `r_τ = κ + cᵀu + hᵀz` (and `Aᵀz`, `Au`).
fn residuals(op: &mut Operator, w: &mut Work) {
    op.adjoint(&w.z, &mut w.atz);
    w.rx.copy_from(&w.c);
    w.rx.axpy(-1.0, &w.atz, w.tau);
    op.apply(&w.x, &mut w.ax);
    w.rz.copy_from(&w.s);
    w.rz.axpy(-1.0, &w.ax);
    w.rz.axpy(-w.tau, &w.h);
    w.rtau = w.kappa + w.c.dot(&w.x) + w.h.dot(&w.z);
}

fn measure(w: &Work, c0: f64, norm_c: f64, norm_h: f64) -> Metrics {
    let tau = w.tau;
    let cx = w.c.dot(&w.x);
    let hz = w.h.dot(&w.z);
    let pcost = cx / tau + c0;
    let dcost = -hz / tau + c0;
    let gap_abs = (pcost - dcost).abs();
    let pinf = if hz < 0.0 {
        w.atz.norm() / (-hz) / norm_c.max(1.0)
    } else {
        f64::INFINITY
    };
    let dinf = if cx < 0.0 {
        // ‖s − A u‖ / (−cᵀu): the residual of the ray (u, s) without the hτ term.
        let mut acc = 0.0;
        acc += (&w.s.lp - &w.ax.lp).norm_squared();
        for (a, b) in w.s.sdp.iter().zip(&w.ax.sdp) {
            acc += (a - b).norm_squared();
        }
        acc.sqrt() / (-cx) / norm_h.max(1.0)
    } else {
        f64::INFINITY
    };
    Metrics {
        // Relative to the terms the residuals are made of (as Clarabel does), so that the round-off
        // floor of computing them stays below the tolerance however large the iterates get.
        pres: w.rz.norm() / tau / (norm_h + (w.s.norm() + w.ax.norm()) / tau).max(1.0),
        dres: w.rx.norm() / tau / (norm_c + w.atz.norm() / tau).max(1.0),
        gap_abs,
        gap_rel: gap_abs / pcost.abs().min(dcost.abs()).max(1.0),
        pinf,
        dinf,
        kt_ratio: w.kappa / tau,
    }
}

/// The solve with right-hand side `(bx, bz) = (−c, h)` of `[0 −Aᵀ; −A −H][x; z] = [bx; bz]` (shared by
/// the predictor and the corrector), through the Schur complement `M x = bx − Aᵀ H⁻¹ bz`,
/// `W z = −W^{-T}(A x + bz)`, in scaled form: `x1`, `z̃1`, `A x1`, and `h̃ = W^{-T} h`, `r̃_z = W^{-T} r_z`.
fn shared_solve(op: &mut Operator, scaling: &mut Scaling, w: &mut Work) {
    scaling.apply_wit(&w.h, &mut w.ht);
    scaling.apply_wit(&w.rz, &mut w.rzt);
    scaling.apply_wi(&w.ht, &mut w.t);
    op.adjoint(&w.t, &mut w.rhs);
    w.rhs.axpy(-1.0, &w.c, -1.0);
    cholesky_solve(&w.l, &mut w.rhs);
    w.x1.copy_from(&w.rhs);
    op.apply(&w.x1, &mut w.adx1);
    scaling.apply_wit(&w.adx1, &mut w.z1t);
    w.z1t.axpy(1.0, &w.ht);
    w.z1t.scale(-1.0);
}

/// The Newton direction for the scaled complementarity right-hand side `w.rc`, `r_κ = rkappa` and
/// residual weight `eta`: the system
///
/// ```text
/// −Aᵀ dz + c dτ = −η r_x,   −A dx + ds − h dτ = −η r_z,   cᵀdx + hᵀdz + dκ = −η r_τ,
/// ds̃ + dz̃ = r_c,           κ dτ + τ dκ = r_κ
/// ```
/// solved with `bz = −η r_z − Wᵀ r_c`, `u = W^{-T} bz = −η r̃_z − r_c`: `M dx₂ = −η r_x − Aᵀ W⁻¹ u`,
/// `dz̃₂ = −(W^{-T} A dx₂ + u)`, then `dτ` from the scalar equation and `(dx, dz̃) = (dx₂, dz̃₂) +
/// dτ (x1, z̃1)`. Leaves `dx`, `A dx`, `dz̃`, `ds̃`, `dτ`, `dκ` in `w` and returns the largest step that
/// stays in the cone (capped).
fn newton_direction(
    op: &mut Operator,
    scaling: &mut Scaling,
    w: &mut Work,
    eta: f64,
    rkappa: f64,
    corrector: Option<bool>,
) -> f64 {
    let affine = corrector.is_none();
    w.u.copy_from(&w.rc);
    w.u.scale_add(-1.0, -eta, &w.rzt);
    scaling.apply_wi(&w.u, &mut w.t);
    op.adjoint(&w.t, &mut w.rhs);
    w.rhs.axpy(-eta, &w.rx, -1.0);
    cholesky_solve(&w.l, &mut w.rhs);
    w.dx.copy_from(&w.rhs);
    op.apply(&w.dx, &mut w.adx);
    scaling.apply_wit(&w.adx, &mut w.dzt);
    w.dzt.axpy(1.0, &w.u);
    w.dzt.scale(-1.0);
    // hᵀdz = ⟨W^{-T}h, W dz⟩.
    let tau = w.tau;
    let num = -eta * w.rtau - rkappa / tau - w.c.dot(&w.dx) - w.ht.dot(&w.dzt);
    let den = w.c.dot(&w.x1) + w.ht.dot(&w.z1t) - w.kappa / tau;
    let dtau = num / den;
    w.dx.axpy(dtau, &w.x1, 1.0);
    w.adx.axpy(dtau, &w.adx1);
    w.dzt.axpy(dtau, &w.z1t);
    w.dtau = dtau;
    w.dkappa = (rkappa - w.kappa * dtau) / tau;
    if let Some(refine) = corrector {
        scaling.apply_wi(&w.dzt, &mut w.dz);
        if refine {
            for _ in 0..REFINE_STEPS {
                if !refine_dual(op, scaling, w, eta) {
                    break;
                }
            }
        }
    }
    w.dst.copy_from(&w.rc);
    w.dst.axpy(-1.0, &w.dzt);
    // The predictor's step only sets the centring σ: a coarse value will do; the corrector's is
    // taken at a fraction (0.97) of the distance anyway.
    let rel_tol = if affine { 1e-2 } else { 1e-4 };
    let mut alpha = scaling
        .max_step(&w.dst, rel_tol)
        .min(scaling.max_step(&w.dzt, rel_tol));
    if w.dtau < 0.0 {
        alpha = alpha.min(-w.tau / w.dtau);
    }
    if w.dkappa < 0.0 {
        alpha = alpha.min(-w.kappa / w.dkappa);
    }
    if alpha.is_nan() { 0.0 } else { alpha }
}

/// One step of iterative refinement of the corrector's direction against the dual equation
/// `−Aᵀdz + c dτ = −η r_x`. The Schur complement `M` (summed from `V = R^{-T}R⁻¹`) and the
/// congruences that produce `dz` agree only to about `ε·cond(V)`, which near the optimum leaves the
/// dual residual stuck around the tolerance: with `ρ = −η r_x − c dτ + Aᵀdz`, `δx = M⁻¹ρ`,
/// `dx += δx`, `dz̃ −= W^{-T} A δx` (and `dz`, `A dx` alike).
/// Returns whether the residual was still worth correcting (above round-off of `η r_x`).
fn refine_dual(op: &mut Operator, scaling: &mut Scaling, w: &mut Work, eta: f64) -> bool {
    op.adjoint(&w.dz, &mut w.du);
    w.du.axpy(-eta, &w.rx, 1.0);
    w.du.axpy(-w.dtau, &w.c, 1.0);
    if w.du.norm() <= 1e-3 * eta * w.rx.norm() {
        return false;
    }
    cholesky_solve(&w.l, &mut w.du);
    w.dx.axpy(1.0, &w.du, 1.0);
    op.apply(&w.du, &mut w.adu);
    w.adx.axpy(1.0, &w.adu);
    scaling.apply_wit(&w.adu, &mut w.ddzt);
    w.dzt.axpy(-1.0, &w.ddzt);
    scaling.apply_wi(&w.ddzt, &mut w.ddz);
    w.dz.axpy(-1.0, &w.ddz);
    true
}

/// The solution in the original variables: `x₀ + N u / τ`.
fn original_point(op: &Operator, u: &DVector<f64>, tau: f64) -> Vec<f64> {
    let mut x = DVector::zeros(op.compiled.n_vars);
    op.red.expand_direction(&(u / tau), &mut x);
    x += &op.red.x0;
    x.as_slice().to_vec()
}

fn finish(
    problem: &ConicProblem,
    op: &Operator,
    w: &Work,
    status: SolveStatus,
    leak: Option<DVector<f64>>,
    iterations: usize,
) -> ConicSolution {
    if let Some(ray) = leak
        && matches!(
            status,
            SolveStatus::Solved | SolveStatus::Inaccurate | SolveStatus::DualInfeasible
        )
    {
        return ConicSolution {
            x: ray.as_slice().to_vec(),
            objective: f64::NEG_INFINITY,
            iterations,
            status: SolveStatus::DualInfeasible,
        };
    }
    match status {
        SolveStatus::Solved | SolveStatus::Inaccurate => {
            let x = original_point(op, &w.x, w.tau);
            ConicSolution {
                objective: problem.objective_at(&x),
                x,
                iterations,
                status,
            }
        }
        SolveStatus::DualInfeasible => {
            let cx = w.c.dot(&w.x);
            let mut ray = DVector::zeros(op.compiled.n_vars);
            op.red.expand_direction(&(&w.x / (-cx)), &mut ray);
            ConicSolution {
                x: ray.as_slice().to_vec(),
                objective: f64::NEG_INFINITY,
                iterations,
                status,
            }
        }
        SolveStatus::PrimalInfeasible => ConicSolution {
            x: original_point(op, &w.x, w.tau),
            objective: f64::INFINITY,
            iterations,
            status,
        },
        SolveStatus::NumericalError => ConicSolution {
            x: original_point(op, &w.x, w.tau),
            objective: f64::NAN,
            iterations,
            status,
        },
    }
}

/// A failure before the first iteration.
fn finish_numerical(op: &Operator) -> ConicSolution {
    ConicSolution {
        x: op.red.x0.as_slice().to_vec(),
        objective: f64::NAN,
        iterations: 0,
        status: SolveStatus::NumericalError,
    }
}

/// No free unknowns left: `x₀` is the only candidate; it is optimal when it lies in the cone.
fn fixed_point(
    problem: &ConicProblem,
    op: &Operator,
    h: &ConeVec,
    leak: Option<DVector<f64>>,
    opts: &DenseOptions,
) -> ConicSolution {
    let feasible = h.max_violation() <= opts.tol_feas * (1.0 + h.norm());
    let x = op.red.x0.as_slice().to_vec();
    match (feasible, leak) {
        (true, Some(ray)) => ConicSolution {
            x: ray.as_slice().to_vec(),
            objective: f64::NEG_INFINITY,
            iterations: 0,
            status: SolveStatus::DualInfeasible,
        },
        (true, None) => ConicSolution {
            objective: problem.objective_at(&x),
            x,
            iterations: 0,
            status: SolveStatus::Solved,
        },
        (false, _) => ConicSolution {
            x,
            objective: f64::INFINITY,
            iterations: 0,
            status: SolveStatus::PrimalInfeasible,
        },
    }
}
