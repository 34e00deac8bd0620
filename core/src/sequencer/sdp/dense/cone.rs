//! The cone `K = ℝ₊ⁿ × S₊^{n₁} × … × S₊^{n_k}`: its elements, the Nesterov–Todd scaling of a pair
//! `(s, z)` of interior points, and the step to the boundary.
//!
//! NT scaling of an SDP block (as in SDPT3): with `s = L Lᵀ` and the eigendecomposition
//! `Lᵀ z L = Q Λ² Qᵀ`, `R = L Q Λ^{-1/2}` gives `W(u) = Rᵀ u R`, `W^{-T}(u) = R⁻¹ u R^{-T}`, and
//! `W(z) = W^{-T}(s) = Λ` (the scaled point, diagonal). `R^{-T} = z R Λ⁻¹`, so
//! `H⁻¹(u) = (WᵀW)⁻¹(u) = V u V` with `V = R^{-T} R⁻¹`. On the orthant `W = diag(√(s/z))`, `λ = √(sz)`.
//! (CVXOPT takes an SVD of `L_zᵀ L` instead, avoiding the square; nalgebra 0.35's SVD is not reliable,
//! dimforge/nalgebra#1172, its symmetric eigensolver is.)

use super::linalg::{cholesky_in_place, congruence_tr, sym_product};
use nalgebra::{DMatrix, DVector, SymmetricEigen};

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
            if b.nrows() > 0 {
                let eig = b.symmetric_eigenvalues();
                worst = worst.max(-eig.min());
            }
        }
        worst
    }
}

/// The NT scaling of one SDP block and its workspaces.
#[derive(Clone, Debug)]
pub(super) struct BlockScaling {
    /// `R`, `Rᵀ`, `V = R^{-T} R⁻¹`.
    pub r: DMatrix<f64>,
    pub rt: DMatrix<f64>,
    pub winv: DMatrix<f64>,
    /// The scaled point `Λ` (its diagonal).
    pub lambda: DVector<f64>,
    l1: DMatrix<f64>,
    p: DMatrix<f64>,
    rti: DMatrix<f64>,
    tmp: DMatrix<f64>,
    tmp2: DMatrix<f64>,
}

/// Why a scaling could not be computed: an iterate left the interior (round-off).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct NotInterior;

impl BlockScaling {
    pub fn new(n: usize) -> Self {
        let z = || DMatrix::zeros(n, n);
        Self {
            r: z(),
            rt: z(),
            winv: z(),
            lambda: DVector::zeros(n),
            l1: z(),
            p: z(),
            rti: z(),
            tmp: z(),
            tmp2: z(),
        }
    }

    pub fn compute(&mut self, s: &DMatrix<f64>, z: &DMatrix<f64>) -> Result<(), NotInterior> {
        let n = s.nrows();
        if n == 0 {
            return Ok(());
        }
        self.l1.copy_from(s);
        if !cholesky_in_place(&mut self.l1) {
            return Err(NotInterior);
        }
        // Lᵀ z L.
        congruence_tr(&self.l1, z, &mut self.tmp, &mut self.p);
        if !self.p.iter().all(|v| v.is_finite()) {
            return Err(NotInterior);
        }
        let eig = SymmetricEigen::new(self.p.clone());
        for (i, &e) in eig.eigenvalues.iter().enumerate() {
            if !(e > 0.0 && e.is_finite()) {
                return Err(NotInterior);
            }
            self.lambda[i] = e.sqrt();
        }
        // R = L Q Λ^{-1/2}; R^{-T} = z R Λ⁻¹.
        self.r.gemm(1.0, &self.l1, &eig.eigenvectors, 0.0);
        for j in 0..n {
            self.r.column_mut(j).scale_mut(1.0 / self.lambda[j].sqrt());
        }
        self.rti.gemm(1.0, z, &self.r, 0.0);
        for j in 0..n {
            self.rti.column_mut(j).scale_mut(1.0 / self.lambda[j]);
        }
        self.r.transpose_to(&mut self.rt);
        self.rti.transpose_to(&mut self.tmp);
        self.winv.gemm(1.0, &self.rti, &self.tmp, 0.0);
        super::linalg::symmetrise(&mut self.winv);
        Ok(())
    }

    /// `out = W(u) = Rᵀ u R`.
    pub fn apply_w(&mut self, u: &DMatrix<f64>, out: &mut DMatrix<f64>) {
        congruence_tr(&self.r, u, &mut self.tmp, out);
    }

    /// `out = Wᵀ(u) = R u Rᵀ`.
    pub fn apply_wt(&mut self, u: &DMatrix<f64>, out: &mut DMatrix<f64>) {
        congruence_tr(&self.rt, u, &mut self.tmp, out);
    }

    /// `out = W^{-T}(u) = R⁻¹ u R^{-T}`.
    pub fn apply_wit(&mut self, u: &DMatrix<f64>, out: &mut DMatrix<f64>) {
        congruence_tr(&self.rti, u, &mut self.tmp, out);
    }

    /// `out = H⁻¹(u) = V u V`.
    pub fn apply_hinv(&mut self, u: &DMatrix<f64>, out: &mut DMatrix<f64>) {
        congruence_tr(&self.winv, u, &mut self.tmp, out);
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

    /// The largest `α ≥ 0` (∞ if none) with `Λ + α d ⪰ 0` for the scaled direction `d`.
    pub fn max_step(&mut self, d: &DMatrix<f64>) -> f64 {
        let n = self.lambda.len();
        if n == 0 {
            return f64::INFINITY;
        }
        for j in 0..n {
            for i in 0..n {
                self.tmp2[(i, j)] = d[(i, j)] / (self.lambda[i] * self.lambda[j]).sqrt();
            }
        }
        if !self.tmp2.iter().all(|v| v.is_finite()) {
            return 0.0;
        }
        let min = self.tmp2.symmetric_eigenvalues().min();
        if min < 0.0 { -1.0 / min } else { f64::INFINITY }
    }
}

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

    /// `out = W(u)`.
    pub fn apply_w(&mut self, u: &ConeVec, out: &mut ConeVec) {
        out.lp.copy_from(&u.lp);
        out.lp.component_mul_assign(&self.d);
        for ((b, ub), ob) in self.blocks.iter_mut().zip(&u.sdp).zip(&mut out.sdp) {
            b.apply_w(ub, ob);
        }
    }

    /// `out = Wᵀ(u)`.
    pub fn apply_wt(&mut self, u: &ConeVec, out: &mut ConeVec) {
        // The orthant's W is diagonal: Wᵀ = W.
        out.lp.copy_from(&u.lp);
        out.lp.component_mul_assign(&self.d);
        for ((b, ub), ob) in self.blocks.iter_mut().zip(&u.sdp).zip(&mut out.sdp) {
            b.apply_wt(ub, ob);
        }
    }

    /// `out = W^{-T}(u)`.
    pub fn apply_wit(&mut self, u: &ConeVec, out: &mut ConeVec) {
        out.lp.copy_from(&u.lp);
        out.lp.component_div_assign(&self.d);
        for ((b, ub), ob) in self.blocks.iter_mut().zip(&u.sdp).zip(&mut out.sdp) {
            b.apply_wit(ub, ob);
        }
    }

    /// `out = H⁻¹(u) = W⁻¹W^{-T}(u)`.
    pub fn apply_hinv(&mut self, u: &ConeVec, out: &mut ConeVec) {
        for i in 0..u.lp.len() {
            out.lp[i] = u.lp[i] / (self.d[i] * self.d[i]);
        }
        for ((b, ub), ob) in self.blocks.iter_mut().zip(&u.sdp).zip(&mut out.sdp) {
            b.apply_hinv(ub, ob);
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

    /// The largest `α` with `λ + α d` in the cone, for a scaled direction `d`.
    pub fn max_step(&mut self, d: &ConeVec) -> f64 {
        let mut alpha = f64::INFINITY;
        for i in 0..d.lp.len() {
            if d.lp[i] < 0.0 {
                alpha = alpha.min(-self.lambda_lp[i] / d.lp[i]);
            } else if !d.lp[i].is_finite() {
                return 0.0;
            }
        }
        for (b, db) in self.blocks.iter_mut().zip(&d.sdp) {
            alpha = alpha.min(b.max_step(db));
        }
        alpha
    }
}
