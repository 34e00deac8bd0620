//! The cone constraints of a [`ConicProblem`] in the layout the solver works on: the orthant as a list
//! of variable indices, each LMI block as sparse coefficient matrices grouped by variable (duplicate
//! entries summed, zeros dropped), and the operations on them: apply `x ↦ Σ_j x_j G_j`, its adjoint
//! `Z ↦ (⟨G_j, Z⟩)_j`, and the block's part of the Schur complement `tr(G_a V G_b V)`.

use super::super::problem::{ConicProblem, LmiEntry};
use nalgebra::DMatrix;
use std::collections::BTreeMap;

/// One symmetric LMI block `C + Σ_j x_j G_j`.
#[derive(Clone, Debug)]
pub(super) struct SparseBlock {
    pub size: usize,
    /// Upper-triangle entries `(row, col, value)` of `C`.
    pub constant: Vec<(usize, usize, f64)>,
    /// The variables with a nonzero coefficient matrix, ascending.
    pub vars: Vec<usize>,
    /// `upper[ptr[k]..ptr[k + 1]]`: upper-triangle entries of `G_{vars[k]}`.
    pub ptr: Vec<usize>,
    pub upper: Vec<(usize, usize, f64)>,
    /// `full[fptr[k]..fptr[k + 1]]`: the same matrix with both triangles written out.
    pub fptr: Vec<usize>,
    pub full: Vec<(usize, usize, f64)>,
}

/// The orthant and the LMI blocks of a problem.
#[derive(Clone, Debug)]
pub(super) struct Compiled {
    pub n_vars: usize,
    /// Variables constrained to be non-negative, ascending, without repeats.
    pub nonneg: Vec<usize>,
    pub blocks: Vec<SparseBlock>,
}

fn merge(map: &mut BTreeMap<(usize, usize), f64>, e: &LmiEntry) {
    *map.entry((e.row, e.col)).or_insert(0.0) += e.value;
}

impl Compiled {
    /// Compiles a validated problem.
    pub fn new(problem: &ConicProblem) -> Self {
        let mut nonneg = problem.nonneg.clone();
        nonneg.sort_unstable();
        nonneg.dedup();
        let blocks = problem
            .lmis
            .iter()
            .map(|lmi| {
                let mut constant = BTreeMap::new();
                for e in &lmi.constant {
                    merge(&mut constant, e);
                }
                let mut by_var: BTreeMap<usize, BTreeMap<(usize, usize), f64>> = BTreeMap::new();
                for (j, entries) in &lmi.terms {
                    let m = by_var.entry(*j).or_default();
                    for e in entries {
                        merge(m, e);
                    }
                }
                let mut block = SparseBlock {
                    size: lmi.size,
                    constant: constant
                        .into_iter()
                        .filter(|&(_, v)| v != 0.0)
                        .map(|((r, c), v)| (r, c, v))
                        .collect(),
                    vars: Vec::new(),
                    ptr: vec![0],
                    upper: Vec::new(),
                    fptr: vec![0],
                    full: Vec::new(),
                };
                for (j, entries) in by_var {
                    let nonzero: Vec<_> = entries.into_iter().filter(|&(_, v)| v != 0.0).collect();
                    if nonzero.is_empty() {
                        continue;
                    }
                    block.vars.push(j);
                    for ((r, c), v) in nonzero {
                        block.upper.push((r, c, v));
                        block.full.push((r, c, v));
                        if r != c {
                            block.full.push((c, r, v));
                        }
                    }
                    block.ptr.push(block.upper.len());
                    block.fptr.push(block.full.len());
                }
                block
            })
            .collect();
        Self {
            n_vars: problem.n_vars,
            nonneg,
            blocks,
        }
    }

    /// The total degree of the cone: orthant size plus the sides of the LMI blocks.
    pub fn degree(&self) -> usize {
        self.nonneg.len() + self.blocks.iter().map(|b| b.size).sum::<usize>()
    }
}

impl SparseBlock {
    /// `out += C`.
    pub fn add_constant(&self, out: &mut DMatrix<f64>) {
        for &(r, c, v) in &self.constant {
            out[(r, c)] += v;
            if r != c {
                out[(c, r)] += v;
            }
        }
    }

    /// `out += Σ_j x_j G_j`.
    pub fn add_linear(&self, x: &[f64], out: &mut DMatrix<f64>) {
        for (k, &j) in self.vars.iter().enumerate() {
            let xj = x[j];
            if xj == 0.0 {
                continue;
            }
            for &(r, c, v) in &self.full[self.fptr[k]..self.fptr[k + 1]] {
                out[(r, c)] += xj * v;
            }
        }
    }

    /// `out[j] += ⟨G_j, Z⟩ = tr(G_j Z)` for symmetric `Z`.
    pub fn add_adjoint(&self, z: &DMatrix<f64>, out: &mut [f64]) {
        for (k, &j) in self.vars.iter().enumerate() {
            let mut acc = 0.0;
            for &(r, c, v) in &self.upper[self.ptr[k]..self.ptr[k + 1]] {
                acc += if r == c {
                    v * z[(r, r)]
                } else {
                    v * (z[(r, c)] + z[(c, r)])
                };
            }
            out[j] += acc;
        }
    }

    /// Number of stored (both-triangle) entries of `G_{vars[k]}`.
    fn nnz(&self, k: usize) -> usize {
        self.fptr[k + 1] - self.fptr[k]
    }

    /// `m[(a, b)] += tr(G_a V G_b V)` for all variables `a`, `b` of this block (both triangles of `m`
    /// written), with `V` symmetric. `work` holds three `size × size` scratch matrices.
    ///
    /// Per variable `a`, the cheaper of two ways (the F3 and F1 formulas of SDPA): summing
    /// `v_a v_b V[c_a, r_b] V[c_b, r_a]` over pairs of nonzeros, or forming `B = V G_a V` densely and
    /// taking `⟨G_b, B⟩` over the nonzeros of `G_b`.
    pub fn add_schur(&self, v: &DMatrix<f64>, m: &mut DMatrix<f64>, work: &mut BlockWork) {
        let n = self.size;
        let nv = self.vars.len();
        // Suffix sums of nonzero counts: the cost of the pairs (a, b ≥ a).
        let mut rest = self.full.len();
        for ka in 0..nv {
            let a = self.vars[ka];
            let ea = self.nnz(ka);
            let f3 = ea * rest;
            let f1 = (ea.min(2 * n) * n * n) + rest;
            let entries_a = &self.full[self.fptr[ka]..self.fptr[ka + 1]];
            if f3 <= f1 {
                let vd = v.as_slice();
                for kb in ka..nv {
                    let b = self.vars[kb];
                    let entries_b = &self.full[self.fptr[kb]..self.fptr[kb + 1]];
                    let mut acc = 0.0;
                    for &(r, c, va) in entries_a {
                        // V[c, p] = vd[c + p n] and V[q, r] = vd[q + r n] (= V[r, q]).
                        let col_r = &vd[r * n..r * n + n];
                        let mut inner = 0.0;
                        for &(p, q, vb) in entries_b {
                            inner += vb * vd[c + p * n] * col_r[q];
                        }
                        acc += va * inner;
                    }
                    m[(a, b)] += acc;
                    if a != b {
                        m[(b, a)] += acc;
                    }
                }
            } else {
                // B = V G_a V.
                let bmat = &mut work.b;
                if ea <= 2 * n {
                    bmat.fill(0.0);
                    // Σ v V[:, r] V[c, :] over the entries (r, c, v) of G_a.
                    for &(r, c, va) in entries_a {
                        for col in 0..n {
                            let f = va * v[(c, col)];
                            if f == 0.0 {
                                continue;
                            }
                            for row in 0..n {
                                bmat[(row, col)] += f * v[(row, r)];
                            }
                        }
                    }
                } else {
                    let g = &mut work.g;
                    g.fill(0.0);
                    for &(r, c, va) in entries_a {
                        g[(r, c)] += va;
                    }
                    super::linalg::matmul(&mut work.t, g, v);
                    super::linalg::matmul(bmat, v, &work.t);
                }
                for kb in ka..nv {
                    let b = self.vars[kb];
                    let mut acc = 0.0;
                    for &(p, q, vb) in &self.full[self.fptr[kb]..self.fptr[kb + 1]] {
                        acc += vb * bmat[(q, p)];
                    }
                    m[(a, b)] += acc;
                    if a != b {
                        m[(b, a)] += acc;
                    }
                }
            }
            rest -= ea;
        }
    }
}

/// Scratch matrices for [`SparseBlock::add_schur`].
#[derive(Clone, Debug)]
pub(super) struct BlockWork {
    b: DMatrix<f64>,
    g: DMatrix<f64>,
    t: DMatrix<f64>,
}

impl BlockWork {
    pub fn new(n: usize) -> Self {
        Self {
            b: DMatrix::zeros(n, n),
            g: DMatrix::zeros(n, n),
            t: DMatrix::zeros(n, n),
        }
    }
}
