//! The linear map `A : u ↦ (cone part of) G(x₀ + N u) − G(x₀)` of the reduced programme, its adjoint
//! and the Schur complement `Aᵀ H⁻¹ A`, all through the sparse coefficients in the original variables.

use super::cone::{ConeVec, Scaling};
use super::reduce::Reduction;
use super::structure::{BlockWork, Compiled};
use nalgebra::{DMatrix, DVector};

pub(super) struct Operator<'a> {
    pub compiled: &'a Compiled,
    pub red: Reduction,
    /// Scratch in the original variables.
    xf: DVector<f64>,
    gf: DVector<f64>,
    mx: DMatrix<f64>,
    mxn: DMatrix<f64>,
    /// `Nᵀ` (plain products are faster than nalgebra's transposed ones).
    basis_t: Option<DMatrix<f64>>,
    work: Vec<BlockWork>,
}

impl<'a> Operator<'a> {
    pub fn new(compiled: &'a Compiled, red: Reduction) -> Self {
        let m = compiled.n_vars;
        let nz = red.dim();
        Self {
            compiled,
            xf: DVector::zeros(m),
            gf: DVector::zeros(m),
            mx: DMatrix::zeros(m, m),
            mxn: DMatrix::zeros(m, nz),
            work: compiled
                .blocks
                .iter()
                .map(|b| BlockWork::new(b.size))
                .collect(),
            basis_t: red.basis.as_ref().map(|n| n.transpose()),
            red,
        }
    }

    /// Replaces the reduction (after dropping directions no cone sees).
    pub fn restrict(&mut self, keep: &DMatrix<f64>) {
        self.red.restrict(keep);
        self.mxn = DMatrix::zeros(self.compiled.n_vars, self.red.dim());
        self.basis_t = self.red.basis.as_ref().map(|n| n.transpose());
    }

    pub fn dim(&self) -> usize {
        self.red.dim()
    }

    /// `h = G(x₀)`: the cone part at the particular solution, constants included.
    pub fn offset(&self, out: &mut ConeVec) {
        let x0 = self.red.x0.as_slice();
        for (i, &j) in self.compiled.nonneg.iter().enumerate() {
            out.lp[i] = x0[j];
        }
        for (b, ob) in self.compiled.blocks.iter().zip(&mut out.sdp) {
            ob.fill(0.0);
            b.add_constant(ob);
            b.add_linear(x0, ob);
        }
    }

    /// `out = A u`.
    pub fn apply(&mut self, u: &DVector<f64>, out: &mut ConeVec) {
        self.red.expand_direction(u, &mut self.xf);
        self.apply_full(out);
    }

    /// `out = A` applied to a direction already in the original variables (in `xf`).
    fn apply_full(&self, out: &mut ConeVec) {
        let x = self.xf.as_slice();
        for (i, &j) in self.compiled.nonneg.iter().enumerate() {
            out.lp[i] = x[j];
        }
        for (b, ob) in self.compiled.blocks.iter().zip(&mut out.sdp) {
            ob.fill(0.0);
            b.add_linear(x, ob);
        }
    }

    /// `out = Aᵀ z`.
    pub fn adjoint(&mut self, z: &ConeVec, out: &mut DVector<f64>) {
        self.gf.fill(0.0);
        let g = self.gf.as_mut_slice();
        for (i, &j) in self.compiled.nonneg.iter().enumerate() {
            g[j] += z.lp[i];
        }
        for (b, zb) in self.compiled.blocks.iter().zip(&z.sdp) {
            b.add_adjoint(zb, g);
        }
        self.red.project(&self.gf, out);
    }

    /// `out = Aᵀ H⁻¹ A` with the scaling's `H`, or `AᵀA` (`H = I`) for `None`.
    pub fn schur(&mut self, scaling: Option<&Scaling>, out: &mut DMatrix<f64>) {
        self.mx.fill(0.0);
        for (i, &j) in self.compiled.nonneg.iter().enumerate() {
            let w = scaling.map_or(1.0, |s| 1.0 / (s.d[i] * s.d[i]));
            self.mx[(j, j)] += w;
        }
        for (k, b) in self.compiled.blocks.iter().enumerate() {
            match scaling {
                Some(s) => b.add_schur(&s.blocks[k].winv, &mut self.mx, &mut self.work[k]),
                None => {
                    let eye = DMatrix::identity(b.size, b.size);
                    b.add_schur(&eye, &mut self.mx, &mut self.work[k]);
                }
            }
        }
        match (&self.red.basis, &self.basis_t) {
            (Some(n), Some(nt)) => {
                super::linalg::matmul(&mut self.mxn, &self.mx, n);
                super::linalg::matmul(out, nt, &self.mxn);
                super::linalg::symmetrise(out);
            }
            _ => out.copy_from(&self.mx),
        }
    }
}
