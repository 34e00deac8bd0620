//! The cone `K = ℝ₊ⁿ × S₊^{n₁} × … × S₊^{n_k}`: its elements, the Nesterov–Todd scaling of a pair
//! `(s, z)` of interior points, and the step to the boundary.
//!
//! NT scaling of an SDP block (as in SDPT3): with `s = L Lᵀ` and the eigendecomposition
//! `Lᵀ z L = Q Λ² Qᵀ`, `R = L Q Λ^{-1/2}` gives `W(u) = Rᵀ u R`, `W^{-T}(u) = R⁻¹ u R^{-T}`, and
//! `W(z) = W^{-T}(s) = Λ` (the scaled point, diagonal). `R^{-T} = z R Λ⁻¹ = z L Q Λ^{-3/2}`, so
//! `H⁻¹(u) = (WᵀW)⁻¹(u) = V u V` with `V = R^{-T} R⁻¹`. The iteration only needs `W^{-T}`, `W⁻¹`
//! and `V`, so `R` itself is never formed. On the orthant `W = diag(√(s/z))`, `λ = √(sz)`.
//! (CVXOPT takes an SVD of `L_zᵀ L` instead, avoiding the square; nalgebra 0.35's SVD is not reliable,
//! dimforge/nalgebra#1172, its symmetric eigensolver is.)

use super::linalg::{
    cholesky_in_place, congruence, matmul, min_eigenvalue, sym_product, symmetric_eigen,
};
use nalgebra::{DMatrix, DVector};

/// An element of the cone's space: the orthant part and one symmetric matrix per LMI block.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct ConeVec {
    pub lp: DVector<f64>,
    pub sdp: Vec<DMatrix<f64>>,
}

impl ConeVec {
    pub fn zeros(n_lp: usize, sizes: &[usize]) -> Self {
        Self {
            lp: DVector::zeros(n_lp),
            sdp: sizes.iter().map(|&n| DMatrix::zeros(n, n)).collect(),
        }
    }

    pub fn copy_from(&mut self, other: &ConeVec) {
        self.lp.copy_from(&other.lp);
        for (a, b) in self.sdp.iter_mut().zip(&other.sdp) {
            a.copy_from(b);
        }
    }

    /// `⟨self, other⟩ = Σ lp·lp + Σ tr(AB)`.
    pub fn dot(&self, other: &ConeVec) -> f64 {
        self.lp.dot(&other.lp)
            + self
                .sdp
                .iter()
                .zip(&other.sdp)
                .map(|(a, b)| a.dot(b))
                .sum::<f64>()
    }

    pub fn norm(&self) -> f64 {
        self.dot(self).sqrt()
    }

    /// `self += alpha · other`.
    pub fn axpy(&mut self, alpha: f64, other: &ConeVec) {
        self.lp.axpy(alpha, &other.lp, 1.0);
        for (a, b) in self.sdp.iter_mut().zip(&other.sdp) {
            for (x, y) in a.as_mut_slice().iter_mut().zip(b.as_slice()) {
                *x += alpha * y;
            }
        }
    }

    /// `self *= f`.
    pub fn scale(&mut self, f: f64) {
        self.lp.scale_mut(f);
        for b in &mut self.sdp {
            b.scale_mut(f);
        }
    }

    /// `self = alpha · self + beta · other`.
    pub fn scale_add(&mut self, alpha: f64, beta: f64, other: &ConeVec) {
        self.lp.axpy(beta, &other.lp, alpha);
        for (a, b) in self.sdp.iter_mut().zip(&other.sdp) {
            for (x, y) in a.as_mut_slice().iter_mut().zip(b.as_slice()) {
                *x = alpha * *x + beta * y;
            }
        }
    }

    /// `self += alpha · e` (e: ones on the orthant, identities on the blocks).
    pub fn add_identity(&mut self, alpha: f64) {
        self.lp.add_scalar_mut(alpha);
        for b in &mut self.sdp {
            for i in 0..b.nrows() {
                b[(i, i)] += alpha;
            }
        }
    }

    pub fn is_finite(&self) -> bool {
        self.lp.iter().all(|v| v.is_finite())
            && self.sdp.iter().all(|b| b.iter().all(|v| v.is_finite()))
    }

    /// The largest `α` with `self + α e ⪰ 0` failing, i.e. `−min eigenvalue` over all blocks
    /// (`−∞` for an empty cone). Requires finite entries.
    pub fn max_violation(&self) -> f64 {
        let mut worst = f64::NEG_INFINITY;
        for &v in self.lp.iter() {
            worst = worst.max(-v);
        }
        for b in &self.sdp {
            let n = b.nrows();
            if n > 0 {
                let (mut work, mut d, mut e) = (b.clone(), vec![0.0; n], vec![0.0; n]);
                worst = worst.max(-min_eigenvalue(&mut work, &mut d, &mut e, 0.0));
            }
        }
        worst
    }
}

/// The NT scaling of one SDP block and its workspaces.
#[derive(Clone, Debug)]
pub(super) struct BlockScaling {
    /// `V = R^{-T} R⁻¹`, the `H⁻¹` of the Schur complement.
    pub winv: DMatrix<f64>,
    /// The scaled point `Λ` (its diagonal), and `Λ^{-1/2}`.
    pub lambda: DVector<f64>,
    inv_sqrt_lambda: DVector<f64>,
    /// `R^{-T}` and `R⁻¹`.
    rti: DMatrix<f64>,
    rtit: DMatrix<f64>,
    l: DMatrix<f64>,
    lt: DMatrix<f64>,
    p: DMatrix<f64>,
    tmp: DMatrix<f64>,
    tmp2: DMatrix<f64>,
    d: Vec<f64>,
    e: Vec<f64>,
}

/// Why a scaling could not be computed: an iterate left the interior (round-off).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct NotInterior;

impl BlockScaling {
    pub fn new(n: usize) -> Self {
        let z = || DMatrix::zeros(n, n);
        Self {
            winv: z(),
            lambda: DVector::zeros(n),
            inv_sqrt_lambda: DVector::zeros(n),
            rti: z(),
            rtit: z(),
            l: z(),
            lt: z(),
            p: z(),
            tmp: z(),
            tmp2: z(),
            d: vec![0.0; n],
            e: vec![0.0; n],
        }
    }

    pub fn compute(&mut self, s: &DMatrix<f64>, z: &DMatrix<f64>) -> Result<(), NotInterior> {
        let n = s.nrows();
        if n == 0 {
            return Ok(());
        }
        self.l.copy_from(s);
        if !cholesky_in_place(&mut self.l) {
            return Err(NotInterior);
        }
        // Lᵀ z L (leaves z L in tmp).
        self.l.transpose_to(&mut self.lt);
        congruence(&self.lt, &self.l, z, &mut self.tmp, &mut self.p);
        if !self.p.iter().all(|v| v.is_finite()) {
            return Err(NotInterior);
        }
        // Q and Λ² in place of Lᵀ z L.
        if !symmetric_eigen(&mut self.p, &mut self.d, &mut self.e) {
            return Err(NotInterior);
        }
        for i in 0..n {
            let e = self.d[i];
            if !(e > 0.0 && e.is_finite()) {
                return Err(NotInterior);
            }
            self.lambda[i] = e.sqrt();
            self.inv_sqrt_lambda[i] = 1.0 / self.lambda[i].sqrt();
        }
        // R^{-T} = z R Λ⁻¹ = (z L) Q Λ^{-3/2}.
        matmul(&mut self.rti, &self.tmp, &self.p);
        for j in 0..n {
            let f = self.inv_sqrt_lambda[j] / self.lambda[j];
            self.rti.column_mut(j).scale_mut(f);
        }
        self.rti.transpose_to(&mut self.rtit);
        matmul(&mut self.winv, &self.rti, &self.rtit);
        super::linalg::symmetrise(&mut self.winv);
        Ok(())
    }

    /// `out = W^{-T}(u) = R⁻¹ u R^{-T}`.
    pub fn apply_wit(&mut self, u: &DMatrix<f64>, out: &mut DMatrix<f64>) {
        congruence(&self.rtit, &self.rti, u, &mut self.tmp, out);
    }

    /// `out = W⁻¹(u) = R^{-T} u R⁻¹`.
    pub fn apply_wi(&mut self, u: &DMatrix<f64>, out: &mut DMatrix<f64>) {
        congruence(&self.rti, &self.rtit, u, &mut self.tmp, out);
    }

    /// `out = λ ⋄ (σμ I − Λ² − corr)`, the solution `x` of `Λ ∘ x = σμ I − Λ² − corr`
    /// (`corr` = `None` for zero).
    pub fn complementarity_rhs(
        &mut self,
        sigma_mu: f64,
        corr: Option<(&DMatrix<f64>, &DMatrix<f64>)>,
        out: &mut DMatrix<f64>,
    ) {
        let n = self.lambda.len();
        match corr {
            Some((a, b)) => {
                sym_product(a, b, &mut self.tmp2);
                out.copy_from(&self.tmp2);
                out.neg_mut();
            }
            None => out.fill(0.0),
        }
        for i in 0..n {
            out[(i, i)] += sigma_mu - self.lambda[i] * self.lambda[i];
        }
        for j in 0..n {
            for i in 0..n {
                out[(i, j)] *= 2.0 / (self.lambda[i] + self.lambda[j]);
            }
        }
    }

    /// The largest `α ≥ 0` with `Λ + α d ⪰ 0` for the scaled direction `d`, capped at
    /// [`STEP_CAP`]: a lower bound within `rel_tol` (relative) below the cap.
    pub fn max_step(&mut self, d: &DMatrix<f64>, rel_tol: f64) -> f64 {
        let n = self.lambda.len();
        if n == 0 {
            return STEP_CAP;
        }
        // Y = Λ^{-1/2} d Λ^{-1/2} (lower triangle); α_max = −1 / λ_min(Y).
        for j in 0..n {
            let fj = self.inv_sqrt_lambda[j];
            for i in j..n {
                let v = d[(i, j)] * self.inv_sqrt_lambda[i] * fj;
                self.tmp2[(i, j)] = v;
                self.tmp[(i, j)] = v;
            }
            self.tmp[(j, j)] += 1.0 / STEP_CAP;
        }
        if !self.tmp2.iter().all(|v| v.is_finite()) {
            return 0.0;
        }
        // α_max ≥ STEP_CAP iff Y + I / STEP_CAP ⪰ 0: one Cholesky settles most steps.
        if cholesky_in_place(&mut self.tmp) {
            return STEP_CAP;
        }
        let min = min_eigenvalue(&mut self.tmp2, &mut self.d, &mut self.e, rel_tol);
        if min < 0.0 {
            (-1.0 / min).min(STEP_CAP)
        } else {
            STEP_CAP
        }
    }
}

/// Steps to the boundary are resolved up to this length (longer ones are reported as it); the
/// iteration never takes more than a full step.
pub(super) const STEP_CAP: f64 = 2.0;

/// The NT scaling of the whole cone.
#[derive(Clone, Debug)]
pub(super) struct Scaling {
    /// Orthant: `W = diag(d)`, `d = √(s/z)`, and `λ = √(sz)`.
    pub d: DVector<f64>,
    pub lambda_lp: DVector<f64>,
    pub blocks: Vec<BlockScaling>,
}

impl Scaling {
    pub fn new(n_lp: usize, sizes: &[usize]) -> Self {
        Self {
            d: DVector::zeros(n_lp),
            lambda_lp: DVector::zeros(n_lp),
            blocks: sizes.iter().map(|&n| BlockScaling::new(n)).collect(),
        }
    }

    pub fn compute(&mut self, s: &ConeVec, z: &ConeVec) -> Result<(), NotInterior> {
        for i in 0..s.lp.len() {
            let (si, zi) = (s.lp[i], z.lp[i]);
            if !(si > 0.0 && zi > 0.0 && si.is_finite() && zi.is_finite()) {
                return Err(NotInterior);
            }
            self.d[i] = (si / zi).sqrt();
            self.lambda_lp[i] = (si * zi).sqrt();
        }
        for ((b, sb), zb) in self.blocks.iter_mut().zip(&s.sdp).zip(&z.sdp) {
            b.compute(sb, zb)?;
        }
        Ok(())
    }

    /// `out = W^{-T}(u)`.
    pub fn apply_wit(&mut self, u: &ConeVec, out: &mut ConeVec) {
        out.lp.copy_from(&u.lp);
        out.lp.component_div_assign(&self.d);
        for ((b, ub), ob) in self.blocks.iter_mut().zip(&u.sdp).zip(&mut out.sdp) {
            b.apply_wit(ub, ob);
        }
    }

    /// `out = W⁻¹(u)` (on the orthant W is diagonal, so the same as `W^{-T}`).
    pub fn apply_wi(&mut self, u: &ConeVec, out: &mut ConeVec) {
        out.lp.copy_from(&u.lp);
        out.lp.component_div_assign(&self.d);
        for ((b, ub), ob) in self.blocks.iter_mut().zip(&u.sdp).zip(&mut out.sdp) {
            b.apply_wi(ub, ob);
        }
    }

    /// `out = λ ⋄ (σμ e − λ∘λ − a∘b)` (the scaled right-hand side of the linearised
    /// complementarity); `corr = Some((a, b))` adds Mehrotra's second-order term.
    pub fn complementarity_rhs(
        &mut self,
        sigma_mu: f64,
        corr: Option<(&ConeVec, &ConeVec)>,
        out: &mut ConeVec,
    ) {
        for i in 0..out.lp.len() {
            let l = self.lambda_lp[i];
            let c = corr.map_or(0.0, |(a, b)| a.lp[i] * b.lp[i]);
            out.lp[i] = (sigma_mu - l * l - c) / l;
        }
        for (k, (b, ob)) in self.blocks.iter_mut().zip(&mut out.sdp).enumerate() {
            b.complementarity_rhs(sigma_mu, corr.map(|(x, y)| (&x.sdp[k], &y.sdp[k])), ob);
        }
    }

    /// The largest `α` with `λ + α d` in the cone, for a scaled direction `d` (capped at
    /// [`STEP_CAP`]; within `rel_tol` below the exact value).
    pub fn max_step(&mut self, d: &ConeVec, rel_tol: f64) -> f64 {
        let mut alpha = STEP_CAP;
        for i in 0..d.lp.len() {
            if d.lp[i] < 0.0 {
                alpha = alpha.min(-self.lambda_lp[i] / d.lp[i]);
            } else if !d.lp[i].is_finite() {
                return 0.0;
            }
        }
        for (b, db) in self.blocks.iter_mut().zip(&d.sdp) {
            alpha = alpha.min(b.max_step(db, rel_tol));
        }
        alpha
    }
}
