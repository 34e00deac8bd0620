//! Reversible chains on a sparse graph with self-loops, as one variable per pair joined both ways.
//!
//! As in FMRMC's formulation, `A = W^{-1/2} P W^{1/2}` is symmetric for a reversible `P`; its
//! off-diagonal entry on the pair `e = {a, b}` is the variable `s_e = P_ab √(w_b/w_a)`, and the
//! diagonal takes the rest of each column, `A_jj = P_jj = 1 − Σ_{e∋j} c_{e,j} s_e` with
//! `c_{e,j} = q_other / q_j` (`q = √w`). The feasible set is the polytope
//! `F = {s ≥ 0, Σ_{e∋j} c_{e,j} s_e ≤ 1 for every j}`; `Pw = w` and detailed balance hold by
//! construction. `M(s) = A(s) − q qᵀ` has `q` in its kernel and the eigenvalues of `P` but the
//! stationary 1 on `q⊥`, so `‖M(s)‖₂` is the SLEM of `P`.

use super::chain::SparseChain;
use crate::sequencer::RegionGraph;

/// The pairs, the adjacency of every region, and `q`.
#[derive(Clone, Debug)]
pub(crate) struct ReversibleSpace {
    pub q: Vec<f64>,
    /// `(a, b)`, `a < b`, joined both ways.
    pub pairs: Vec<(usize, usize)>,
    /// Adjacency in compressed rows: region `j`'s neighbours are `other[start[j]..start[j + 1]]`
    /// (sorted), through the pairs `pair_of[..]`.
    start: Vec<usize>,
    other: Vec<usize>,
    pair_of: Vec<usize>,
}

impl ReversibleSpace {
    pub fn new(graph: &RegionGraph, w: &[f64]) -> Self {
        let n = graph.len();
        let q: Vec<f64> = w.iter().map(|v| v.sqrt()).collect();
        let mut pairs = Vec::new();
        for a in 0..n {
            for &b in graph.out_neighbours(a) {
                if a < b && graph.has_edge(b, a) {
                    pairs.push((a, b));
                }
            }
        }
        let mut lists: Vec<Vec<(usize, usize)>> = vec![Vec::new(); n];
        for (e, &(a, b)) in pairs.iter().enumerate() {
            lists[a].push((b, e));
            lists[b].push((a, e));
        }
        let mut start = Vec::with_capacity(n + 1);
        let (mut other, mut pair_of) = (Vec::new(), Vec::new());
        start.push(0);
        for mut list in lists {
            list.sort_unstable();
            for (o, e) in list {
                other.push(o);
                pair_of.push(e);
            }
            start.push(other.len());
        }
        Self {
            q,
            pairs,
            start,
            other,
            pair_of,
        }
    }

    pub fn n(&self) -> usize {
        self.q.len()
    }

    /// Number of variables (pairs).
    pub fn m(&self) -> usize {
        self.pairs.len()
    }

    /// `(neighbour, pair)` of region `j`, neighbours ascending.
    pub fn neighbours(&self, j: usize) -> impl Iterator<Item = (usize, usize)> + '_ {
        let r = self.start[j]..self.start[j + 1];
        self.other[r.clone()]
            .iter()
            .copied()
            .zip(self.pair_of[r].iter().copied())
    }

    /// `c_{e,j} = q_other / q_j`: the weight of `s_e` in region `j`'s column sum.
    pub fn coefficient(&self, j: usize, other: usize) -> f64 {
        self.q[other] / self.q[j]
    }

    /// `Σ_{e∋j} c_{e,j} s_e` for every region: `1 − P_jj`.
    pub fn column_use(&self, s: &[f64]) -> Vec<f64> {
        (0..self.n())
            .map(|j| {
                self.neighbours(j)
                    .map(|(o, e)| self.coefficient(j, o) * s[e])
                    .sum()
            })
            .collect()
    }

    /// `L² ≥ ‖s ↦ M(s) − M(0)‖²` (Frobenius, so also the operator norm): `2 + 2 max_j Σ c²`.
    pub fn lipschitz_squared(&self) -> f64 {
        let worst = (0..self.n())
            .map(|j| {
                self.neighbours(j)
                    .map(|(o, _)| {
                        let c = self.coefficient(j, o);
                        c * c
                    })
                    .sum::<f64>()
            })
            .fold(0.0, f64::max);
        2.0 + 2.0 * worst
    }

    /// `s` laid out along the adjacency, a value per neighbour slot: what [`Self::apply_slots`]
    /// reads, so that the many products of one evaluation skip the lookup through the pairs.
    pub fn slot_values(&self, s: &[f64]) -> Vec<f64> {
        self.pair_of.iter().map(|&e| s[e]).collect()
    }

    /// [`Self::apply`] from [`Self::slot_values`]: the same operations in the same order, so
    /// the same bits.
    pub fn apply_slots(&self, slots: &[f64], diag: &[f64], x: &[f64], y: &mut [f64]) {
        for j in 0..self.n() {
            let mut acc = diag[j] * x[j];
            let r = self.start[j]..self.start[j + 1];
            for (&v, &o) in slots[r.clone()].iter().zip(&self.other[r]) {
                acc += v * x[o];
            }
            y[j] = acc;
        }
    }

    /// `y = A(s) x` with `diag` = the diagonal of `A(s)` (see [`ReversibleSpace::diagonal`]).
    pub fn apply(&self, s: &[f64], diag: &[f64], x: &[f64], y: &mut [f64]) {
        for j in 0..self.n() {
            let mut acc = diag[j] * x[j];
            for (o, e) in self.neighbours(j) {
                acc += s[e] * x[o];
            }
            y[j] = acc;
        }
    }

    /// The diagonal of `A(s)` as an affine map of `s`, `1 − Σ_{e∋j} c_{e,j} s_e` (negative off `F`).
    pub fn linear_diagonal(&self, s: &[f64]) -> Vec<f64> {
        self.column_use(s).into_iter().map(|u| 1.0 - u).collect()
    }

    /// The diagonal of `A(s)`: `1 − Σ_{e∋j} c_{e,j} s_e`, clipped at 0 (the chain's stay
    /// probabilities).
    pub fn diagonal(&self, s: &[f64]) -> Vec<f64> {
        self.column_use(s)
            .into_iter()
            .map(|u| (1.0 - u).max(0.0))
            .collect()
    }

    /// For `Y = Σ_k ω_k u_k u_kᵀ`: the constant and the gradient of the affine map
    /// `s ↦ ⟨Y, M(s)⟩ = constant + gᵀ s`: `constant = Σ_k ω_k (‖u_k‖² − (qᵀu_k)²)`,
    /// `g_e = Σ_k ω_k (2 u_a u_b − c_{e,a} u_a² − c_{e,b} u_b²)`.
    pub fn pairing(&self, weights: &[f64], vectors: &[Vec<f64>]) -> (f64, Vec<f64>) {
        let mut g = vec![0.0; self.m()];
        let mut constant = 0.0;
        for (&om, u) in weights.iter().zip(vectors) {
            if om == 0.0 {
                continue;
            }
            let qu: f64 = self.q.iter().zip(u).map(|(a, b)| a * b).sum();
            let uu: f64 = u.iter().map(|v| v * v).sum();
            constant += om * (uu - qu * qu);
            for (e, &(a, b)) in self.pairs.iter().enumerate() {
                let (ua, ub) = (u[a], u[b]);
                g[e] += om
                    * (2.0 * ua * ub
                        - self.coefficient(a, b) * ua * ua
                        - self.coefficient(b, a) * ub * ub);
            }
        }
        (constant, g)
    }

    /// `y = B(s) x` with `B = P − w1ᵀ = D M(s) D⁻¹` (`D = diag(q)`, so `P = D A D⁻¹`):
    /// `B x = D A D⁻¹ x − w (1ᵀx)` (the upper bound's matrix, `P − w1ᵀ`, by its product).
    pub fn apply_deviation(&self, s: &[f64], diag: &[f64], x: &[f64], y: &mut [f64]) {
        let scaled: Vec<f64> = x.iter().zip(&self.q).map(|(a, q)| a / q).collect();
        self.apply(s, diag, &scaled, y);
        let total: f64 = x.iter().sum();
        for (j, yj) in y.iter_mut().enumerate() {
            let qj = self.q[j];
            *yj = qj * *yj - qj * qj * total;
        }
    }

    /// `y = B(s)ᵀ x = D⁻¹ A D x − 1 (wᵀx)`.
    pub fn apply_deviation_transpose(&self, s: &[f64], diag: &[f64], x: &[f64], y: &mut [f64]) {
        let scaled: Vec<f64> = x.iter().zip(&self.q).map(|(a, q)| a * q).collect();
        self.apply(s, diag, &scaled, y);
        let weighted: f64 = scaled.iter().zip(&self.q).map(|(a, q)| a * q).sum();
        for (j, yj) in y.iter_mut().enumerate() {
            *yj = *yj / self.q[j] - weighted;
        }
    }

    /// For unit pairs `(u_k, v_k)` and weights `ω_k`: the constant and the gradient of the affine
    /// map `s ↦ Σ_k ω_k u_kᵀ B(s) v_k = constant + gᵀ s` (the upper bound's pairing with
    /// `Y = Σ ω_k u_k v_kᵀ`). With `a = D u`, `b = D⁻¹ v`, `uᵀ B v = aᵀ M b`:
    /// `constant = Σ_k ω_k (aᵀb − (qᵀa)(qᵀb))`,
    /// `g_e = Σ_k ω_k (a_x b_y + a_y b_x − c_{e,x} a_x b_x − c_{e,y} a_y b_y)` on the pair `{x, y}`
    /// ([`ReversibleSpace::pairing`] is the case `a = b`).
    pub fn pairing_bilinear(
        &self,
        weights: &[f64],
        left: &[Vec<f64>],
        right: &[Vec<f64>],
    ) -> (f64, Vec<f64>) {
        let mut g = vec![0.0; self.m()];
        let mut constant = 0.0;
        for ((&om, u), v) in weights.iter().zip(left).zip(right) {
            if om == 0.0 {
                continue;
            }
            let a: Vec<f64> = u.iter().zip(&self.q).map(|(x, q)| x * q).collect();
            let b: Vec<f64> = v.iter().zip(&self.q).map(|(x, q)| x / q).collect();
            let qa: f64 = self.q.iter().zip(&a).map(|(x, y)| x * y).sum();
            let qb: f64 = self.q.iter().zip(&b).map(|(x, y)| x * y).sum();
            let ab: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
            constant += om * (ab - qa * qb);
            for (e, &(x, y)) in self.pairs.iter().enumerate() {
                g[e] += om
                    * (a[x] * b[y] + a[y] * b[x]
                        - self.coefficient(x, y) * a[x] * b[x]
                        - self.coefficient(y, x) * a[y] * b[y]);
            }
        }
        (constant, g)
    }

    /// A lower bound on `min_{s ∈ F} constant + gᵀs` by LP duality: `constant − Σ_j μ_j` for any
    /// `μ ≥ 0` with `g_e + c_{e,a} μ_a + c_{e,b} μ_b ≥ 0` on every pair. `μ` starts feasible
    /// (each end covers the whole deficit of every pair) and is lowered region by region, each to
    /// the least value that keeps its pairs covered, for `sweeps` sweeps.
    pub fn dual_bound(&self, constant: f64, g: &[f64], sweeps: usize) -> f64 {
        let n = self.n();
        let mut mu = vec![0.0f64; n];
        for (e, &(a, b)) in self.pairs.iter().enumerate() {
            let deficit = (-g[e]).max(0.0);
            if deficit > 0.0 {
                let (ca, cb) = (self.coefficient(a, b), self.coefficient(b, a));
                mu[a] = mu[a].max(deficit / ca);
                mu[b] = mu[b].max(deficit / cb);
            }
        }
        for _ in 0..sweeps {
            for j in 0..n {
                let mut need = 0.0f64;
                for (o, e) in self.neighbours(j) {
                    let deficit = -g[e] - self.coefficient(o, j) * mu[o];
                    if deficit > 0.0 {
                        need = need.max(deficit / self.coefficient(j, o));
                    }
                }
                mu[j] = need;
            }
        }
        // Round-off in the sweeps must not make the bound invalid: check the cover and repair.
        for (e, &(a, b)) in self.pairs.iter().enumerate() {
            let (ca, cb) = (self.coefficient(a, b), self.coefficient(b, a));
            let short = -g[e] - ca * mu[a] - cb * mu[b];
            if short > 0.0 {
                mu[a] += short / ca * (1.0 + 1e-12) + f64::MIN_POSITIVE;
            }
        }
        constant - mu.iter().sum::<f64>()
    }

    /// Metropolis-Hastings with proposals uniform over the two-way neighbours:
    /// `s_e = min(q_b / (q_a d_b), q_a / (q_b d_a))` (`d` = two-way degree), a point of `F`.
    pub fn metropolis(&self) -> Vec<f64> {
        let degree: Vec<f64> = (0..self.n())
            .map(|j| (self.start[j + 1] - self.start[j]) as f64)
            .collect();
        self.pairs
            .iter()
            .map(|&(a, b)| {
                let (qa, qb) = (self.q[a], self.q[b]);
                (qb / (qa * degree[b])).min(qa / (qb * degree[a]))
            })
            .collect()
    }

    /// The chain of `s` (column-stochastic, `P_ij` from `j` to `i`): `P_oj = s_e q_o / q_j` and
    /// the diagonal takes the rest.
    pub fn chain(&self, s: &[f64]) -> SparseChain {
        let n = self.n();
        let diag = self.diagonal(s);
        let mut col_start = Vec::with_capacity(n + 1);
        let mut rows = Vec::with_capacity(self.other.len() + n);
        let mut values = Vec::with_capacity(self.other.len() + n);
        col_start.push(0);
        for (j, &dj) in diag.iter().enumerate() {
            let mut placed = false;
            for (o, e) in self.neighbours(j) {
                if !placed && o > j {
                    rows.push(j);
                    values.push(dj);
                    placed = true;
                }
                rows.push(o);
                values.push(s[e] * self.q[o] / self.q[j]);
            }
            if !placed {
                rows.push(j);
                values.push(dj);
            }
            col_start.push(rows.len());
        }
        SparseChain::from_columns(n, col_start, rows, values)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metropolis_matches_the_dense_design() {
        let g = RegionGraph::tank_grid(true);
        let w: Vec<f64> = (1..=9).map(|i| i as f64 / 45.0).collect();
        let space = ReversibleSpace::new(&g, &w);
        // 12 neighbour pairs, two made one-way.
        assert_eq!(space.m(), 10);
        let sparse = space.chain(&space.metropolis()).to_dense();
        let dense = crate::sequencer::design_chain(
            &g,
            &w,
            crate::sequencer::ChainMethod::MetropolisHastings,
            &Default::default(),
        )
        .unwrap()
        .p;
        assert!((&sparse - &dense).amax() < 1e-15);
    }

    /// A 3 × 4 grid with an uneven target, and its reversible space.
    fn grid_space() -> (Vec<f64>, ReversibleSpace) {
        let g = RegionGraph::grid(3, 4).unwrap();
        let w: Vec<f64> = (0..12).map(|i| 1.0 + (i % 5) as f64).collect();
        let sum: f64 = w.iter().sum();
        let w: Vec<f64> = w.iter().map(|v| v / sum).collect();
        let space = ReversibleSpace::new(&g, &w);
        (w, space)
    }

    /// `P − w1ᵀ`.
    fn deviation(p: &nalgebra::DMatrix<f64>, w: &[f64]) -> nalgebra::DMatrix<f64> {
        nalgebra::DMatrix::from_fn(p.nrows(), p.ncols(), |i, j| p[(i, j)] - w[i])
    }

    #[test]
    fn the_slot_product_is_the_product_bit_for_bit() {
        let (_, space) = grid_space();
        let s: Vec<f64> = (0..space.m())
            .map(|e| 0.01 + ((e * 7 % 11) as f64) / 97.0)
            .collect();
        let diag = space.linear_diagonal(&s);
        let x: Vec<f64> = (0..12).map(|i| ((i * 5 % 7) as f64 - 3.0) / 3.0).collect();
        let (mut y, mut z) = (vec![0.0; 12], vec![0.0; 12]);
        space.apply(&s, &diag, &x, &mut y);
        space.apply_slots(&space.slot_values(&s), &diag, &x, &mut z);
        assert_eq!(
            y.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            z.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
        assert!(y.iter().any(|&v| v != 0.0));
    }

    #[test]
    fn the_deviation_products_and_the_bilinear_pairing_match_the_dense_matrix() {
        let (w, space) = grid_space();
        let s = space.metropolis();
        let diag = space.linear_diagonal(&s);
        let b = deviation(&space.chain(&s).to_dense(), &w);
        let x: Vec<f64> = (0..12).map(|i| ((i * 5 % 7) as f64 - 3.0) / 4.0).collect();
        let (mut bx, mut btx) = (vec![0.0; 12], vec![0.0; 12]);
        space.apply_deviation(&s, &diag, &x, &mut bx);
        space.apply_deviation_transpose(&s, &diag, &x, &mut btx);
        let xv = nalgebra::DVector::from_vec(x.clone());
        let (want, want_t) = (&b * &xv, b.transpose() * &xv);
        for i in 0..12 {
            assert!(
                (bx[i] - want[i]).abs() < 1e-14,
                "{i}: {} vs {}",
                bx[i],
                want[i]
            );
            assert!((btx[i] - want_t[i]).abs() < 1e-14);
        }
        // Σ ω uᵀ B(s) v as an affine map of s, at s and at half of s.
        let u: Vec<f64> = (0..12).map(|i| ((i * 7 % 5) as f64 - 2.0) / 6.0).collect();
        let v: Vec<f64> = (0..12).map(|i| ((i * 3 % 4) as f64 - 1.5) / 5.0).collect();
        let (weights, left, right) = ([0.6, 0.4], [u.clone(), v.clone()], [v.clone(), u.clone()]);
        let (constant, grad) = space.pairing_bilinear(&weights, &left, &right);
        for scale in [1.0, 0.5] {
            let si: Vec<f64> = s.iter().map(|x| x * scale).collect();
            let bi = deviation(&space.chain(&si).to_dense(), &w);
            let mut direct = 0.0;
            for ((om, l), r) in weights.iter().zip(&left).zip(&right) {
                let (l, r) = (
                    nalgebra::DVector::from_vec(l.clone()),
                    nalgebra::DVector::from_vec(r.clone()),
                );
                direct += om * l.dot(&(&bi * r));
            }
            let affine = constant + grad.iter().zip(&si).map(|(a, b)| a * b).sum::<f64>();
            assert!((direct - affine).abs() < 1e-13, "{direct} vs {affine}");
        }
    }

    #[test]
    fn pairing_is_the_inner_product_and_the_dual_bound_holds() {
        let (_, space) = grid_space();
        let s = space.metropolis();
        let u1: Vec<f64> = (0..12).map(|i| ((i * 7 % 5) as f64 - 2.0) / 6.0).collect();
        let u2: Vec<f64> = (0..12).map(|i| ((i * 3 % 4) as f64 - 1.5) / 5.0).collect();
        let (weights, vectors) = ([0.7, -0.3], [u1.clone(), u2.clone()]);
        let (constant, grad) = space.pairing(&weights, &vectors);
        // ⟨Y, M(s)⟩ directly: M = A − qqᵀ from the dense chain.
        let p = space.chain(&s).to_dense();
        let q = &space.q;
        let mut direct = 0.0;
        for (om, u) in weights.iter().zip(&vectors) {
            for i in 0..12 {
                for j in 0..12 {
                    let m = p[(i, j)] * q[j] / q[i] - q[i] * q[j];
                    direct += om * u[i] * m * u[j];
                }
            }
        }
        let affine = constant + grad.iter().zip(&s).map(|(a, b)| a * b).sum::<f64>();
        assert!((direct - affine).abs() < 1e-13, "{direct} vs {affine}");
        // The LP bound is below the value at every feasible point (MH, zero, scaled MH).
        let bound = space.dual_bound(constant, &grad, 10);
        for scale in [0.0, 0.5, 1.0] {
            let v = constant + grad.iter().zip(&s).map(|(a, b)| a * b * scale).sum::<f64>();
            assert!(bound <= v + 1e-14, "{bound} > {v}");
        }
    }
}
