//! Extreme eigenpairs of a symmetric operator given only by its product with a vector: a block
//! Krylov subspace `span{X, AX, A²X, …}` of a start block `X` (warm start: the previous call's Ritz
//! vectors), orthonormalised in full (classical Gram-Schmidt, twice) against the basis and against
//! fixed vectors to deflate, then Rayleigh-Ritz on the projected matrix `Vᵀ A V`.
//!
//! Full reorthogonalisation keeps the basis orthonormal to round-off without the selective schemes
//! of long Lanczos runs; its cost `O(n · B²)` for a basis of `B` vectors is what bounds `B` (a few
//! dozen in the first-order solver). A block rather than one vector because the optimal chains have
//! repeated extreme eigenvalues, which single-vector Krylov methods find one copy of at a time.
//!
//! At ship scale the wanted eigenvalues are within 1e-4 of each other and of 1, and a space of a
//! few dozen vectors of `A` does not separate them. [`extreme_ritz_pairs_filtered`] then builds the
//! block Krylov space of a Chebyshev polynomial `T_d(B)`, `B = (2A − (high + low)) / (high − low)`,
//! instead of `A`: `|T_d| ≤ 1` on `[low, high]` and it grows like `e^{d·acosh|x|}` outside, so each
//! block product is worth `d` products of `A` at the ends of the spectrum while the basis (whose
//! orthogonalisation, `O(n · B²)`, is what costs) stays as short. A product of `A` costs `O(edges)`,
//! about 1/30 of one vector's orthogonalisation against a 128-vector basis, so `d = 10` adds about a
//! third to an evaluation's time. Rayleigh-Ritz is still on `A` (the images `A v` are the first
//! step of the Chebyshev recurrence), so the Ritz values keep their meaning.
//!
//! **Threads** (feature `parallel`): the work is split into units whose arithmetic does not depend
//! on how many threads run them, so the results are the same bits on any thread count: each vector
//! of a block is orthogonalised against the basis built before the block (modified Gram-Schmidt,
//! twice), and multiplied and filtered, on its own; within the block the vectors are then
//! orthogonalised against each other in order, on one thread; each row of `Vᵀ A V` and each Ritz
//! vector is one unit. No sum is split across threads.

use crate::sequencer::sdp::dense::linalg::symmetric_eigen;
use nalgebra::DMatrix;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Ritz values (ascending) and their unit Ritz vectors, with residual norms `‖A u − θ u‖`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Ritz {
    pub values: Vec<f64>,
    pub vectors: Vec<Vec<f64>>,
    pub residuals: Vec<f64>,
}

/// Size of the Krylov space: `block` start vectors, `steps` products of the whole block.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KrylovSize {
    pub block: usize,
    pub steps: usize,
}

/// Lanes of [`dot`]'s sum.
const LANES: usize = 8;

/// `aᵀb` summed in [`LANES`] interleaved partial sums, then the lanes pairwise and the tail: a
/// fixed order written out, so the same bits on every target and thread count, and independent
/// additions that the compiler vectorises (a single running sum is one long chain of dependent
/// additions; the orthogonalisation is mostly dot products).
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f64; LANES];
    let (ca, cb) = (a.chunks_exact(LANES), b.chunks_exact(LANES));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for ((s, xi), yi) in acc.iter_mut().zip(x).zip(y) {
            *s += xi * yi;
        }
    }
    let mut tail = 0.0;
    for (x, y) in ra.iter().zip(rb) {
        tail += x * y;
    }
    let quads = [
        acc[0] + acc[4],
        acc[1] + acc[5],
        acc[2] + acc[6],
        acc[3] + acc[7],
    ];
    ((quads[0] + quads[2]) + (quads[1] + quads[3])) + tail
}

fn axpy(y: &mut [f64], a: f64, x: &[f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += a * xi;
    }
}

/// `f` of every item, in order: on rayon's threads with the feature `parallel` (each item one
/// unit, so the results do not depend on the thread count), else in turn.
fn map_each<T: Sync, R: Send>(items: &[T], f: impl Fn(&T) -> R + Sync + Send) -> Vec<R> {
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        items.par_iter().map(f).collect()
    }
    #[cfg(not(feature = "parallel"))]
    {
        items.iter().map(f).collect()
    }
}

/// Removes from `v` its components along `fixed` and `basis` (modified Gram-Schmidt, two passes).
fn project_out(v: &mut [f64], fixed: &[&[f64]], basis: &[Vec<f64>]) {
    for _ in 0..2 {
        for f in fixed {
            let c = dot(f, v);
            axpy(v, -c, f);
        }
        for b in basis {
            let c = dot(b, v);
            axpy(v, -c, b);
        }
    }
}

/// Orthonormalises the block against `fixed` and `basis` (each vector on its own, in parallel),
/// then each against the block's earlier vectors (in order); a vector of which little is left
/// (below 1e-10 of its norm: it lies in the span to round-off) is dropped. At most `room` vectors.
fn orthonormalise_block(
    block: Vec<Vec<f64>>,
    fixed: &[&[f64]],
    basis: &[Vec<f64>],
    room: usize,
) -> Vec<Vec<f64>> {
    let projected = map_each(&block, |v| {
        let before = dot(v, v).sqrt();
        if before == 0.0 || !before.is_finite() {
            return None;
        }
        let mut v = v.clone();
        project_out(&mut v, fixed, basis);
        Some((v, before))
    });
    let mut accepted: Vec<Vec<f64>> = Vec::with_capacity(block.len().min(room));
    for (mut v, before) in projected.into_iter().flatten() {
        if accepted.len() >= room {
            break;
        }
        project_out(&mut v, &[], &accepted);
        let after = dot(&v, &v).sqrt();
        if after <= 1e-10 * before || !after.is_finite() {
            continue;
        }
        v.iter_mut().for_each(|x| *x /= after);
        accepted.push(v);
    }
    accepted
}

/// The `keep_low` smallest and `keep_high` largest Ritz pairs of the symmetric operator `apply`
/// (`y = A x`, dimension `n`) on the complement of the unit vectors `deflate`, from the block Krylov
/// space of `start` (topped up with seeded random vectors to `size.block`). Returns them ascending,
/// each once (fewer when the space is small).
pub fn extreme_ritz_pairs(
    n: usize,
    apply: &(dyn Fn(&[f64], &mut [f64]) + Sync),
    deflate: &[&[f64]],
    start: &[Vec<f64>],
    size: KrylovSize,
    keep_low: usize,
    keep_high: usize,
) -> Ritz {
    extreme_ritz_pairs_filtered(n, apply, deflate, start, size, None, keep_low, keep_high)
}

/// A Chebyshev filter that damps `[low, high]` (see the module's notes): `degree` products of `A`
/// per block product.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Filter {
    pub low: f64,
    pub high: f64,
    pub degree: usize,
}

impl Filter {
    /// Whether it does anything: an interval of positive width and a degree above 1.
    fn active(&self) -> bool {
        self.degree > 1 && self.high > self.low && (self.high - self.low).is_finite()
    }

    /// `T_d(B) v` from `v` and `av = A v` (the recurrence `y_{k+1} = 2 B y_k − y_{k−1}`), each step
    /// rescaled to unit size (only the direction matters) so nothing overflows.
    fn apply(
        &self,
        apply: &(dyn Fn(&[f64], &mut [f64]) + Sync),
        v: &[f64],
        av: &[f64],
    ) -> Vec<f64> {
        let alpha = 2.0 / (self.high - self.low);
        let beta = -(self.high + self.low) / (self.high - self.low);
        let mut prev = v.to_vec();
        let mut cur: Vec<f64> = v
            .iter()
            .zip(av)
            .map(|(x, ax)| alpha * ax + beta * x)
            .collect();
        let mut work = vec![0.0; v.len()];
        for _ in 1..self.degree {
            apply(&cur, &mut work);
            let mut next: Vec<f64> = work
                .iter()
                .zip(&cur)
                .zip(&prev)
                .map(|((aw, c), p)| 2.0 * (alpha * aw + beta * c) - p)
                .collect();
            let scale = dot(&next, &next).sqrt();
            if scale == 0.0 || !scale.is_finite() {
                break;
            }
            next.iter_mut().for_each(|x| *x /= scale);
            cur.iter_mut().for_each(|x| *x /= scale);
            prev = std::mem::replace(&mut cur, next);
        }
        cur
    }
}

/// [`extreme_ritz_pairs`] on the block Krylov space of `filter`'s polynomial of `A` (none, or an
/// inactive one: of `A`). The filter is not used when the space fills the whole complement of
/// `deflate` (Rayleigh-Ritz is then exact anyway, and a polynomial that maps two eigenvalues to
/// the same value would stop the space short of it).
#[allow(clippy::too_many_arguments)]
pub fn extreme_ritz_pairs_filtered(
    n: usize,
    apply: &(dyn Fn(&[f64], &mut [f64]) + Sync),
    deflate: &[&[f64]],
    start: &[Vec<f64>],
    size: KrylovSize,
    filter: Option<Filter>,
    keep_low: usize,
    keep_high: usize,
) -> Ritz {
    let room = n.saturating_sub(deflate.len());
    let max_basis = (size.block * (size.steps + 1)).min(room);
    let filter = filter.filter(|f| f.active() && max_basis < room);
    let mut basis: Vec<Vec<f64>> = Vec::with_capacity(max_basis);
    let mut images: Vec<Vec<f64>> = Vec::with_capacity(max_basis);
    let mut rng = ChaCha8Rng::seed_from_u64(0x005e_ed14);
    let mut block: Vec<Vec<f64>> = start.to_vec();
    while block.len() < size.block {
        block.push((0..n).map(|_| rng.random::<f64>() - 0.5).collect());
    }
    let mut tries = 0;
    while basis.len() < max_basis && !block.is_empty() {
        let accepted = orthonormalise_block(block, deflate, &basis, max_basis - basis.len());
        // Each vector's image and filtered image on its own (the Chebyshev filter is most of the
        // products).
        let products = map_each(&accepted, |v| {
            let mut av = vec![0.0; n];
            apply(v, &mut av);
            let next = match &filter {
                Some(f) => f.apply(apply, v, &av),
                None => av.clone(),
            };
            (av, next)
        });
        let mut next = Vec::with_capacity(products.len());
        for (v, (av, filtered)) in accepted.into_iter().zip(products) {
            next.push(filtered);
            basis.push(v);
            images.push(av);
        }
        if next.is_empty() && basis.len() < max_basis && tries < 2 {
            // The block fell into the span (an invariant subspace): restart with random vectors.
            tries += 1;
            next = (0..size.block)
                .map(|_| (0..n).map(|_| rng.random::<f64>() - 0.5).collect())
                .collect();
        }
        block = next;
    }
    rayleigh_ritz(&basis, &images, keep_low, keep_high)
}

/// Rayleigh-Ritz on the basis `v` with images `av = A v`.
fn rayleigh_ritz(v: &[Vec<f64>], av: &[Vec<f64>], keep_low: usize, keep_high: usize) -> Ritz {
    let m = v.len();
    if m == 0 {
        return Ritz::default();
    }
    // Symmetric in exact arithmetic: one product per pair, a row of the upper triangle a unit.
    let rows: Vec<usize> = (0..m).collect();
    let upper = map_each(&rows, |&i| {
        (i..m).map(|j| dot(&v[i], &av[j])).collect::<Vec<f64>>()
    });
    let mut t = DMatrix::zeros(m, m);
    for (i, row) in upper.iter().enumerate() {
        for (j, &x) in (i..m).zip(row) {
            t[(i, j)] = x;
            t[(j, i)] = x;
        }
    }
    let mut d = vec![0.0; m];
    let mut e = vec![0.0; m];
    if !symmetric_eigen(&mut t, &mut d, &mut e) {
        return Ritz::default();
    }
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by(|&a, &b| d[a].total_cmp(&d[b]));
    let mut chosen: Vec<usize> = order.iter().copied().take(keep_low.min(m)).collect();
    for &k in order.iter().rev().take(keep_high.min(m)) {
        if !chosen.contains(&k) {
            chosen.push(k);
        }
    }
    chosen.sort_by(|&a, &b| d[a].total_cmp(&d[b]));
    let n = v[0].len();
    let pairs = map_each(&chosen, |&k| {
        let mut u = vec![0.0; n];
        let mut au = vec![0.0; n];
        for c in 0..m {
            axpy(&mut u, t[(c, k)], &v[c]);
            axpy(&mut au, t[(c, k)], &av[c]);
        }
        axpy(&mut au, -d[k], &u);
        (d[k], u, dot(&au, &au).sqrt())
    });
    let mut out = Ritz::default();
    for (value, u, residual) in pairs {
        out.residuals.push(residual);
        out.values.push(value);
        out.vectors.push(u);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The path Laplacian-like tridiagonal matrix `tridiag(1, 0, 1)` of side `n`: eigenvalues
    /// `2 cos(kπ/(n + 1))`, `k = 1..n`.
    fn tridiagonal(n: usize) -> impl Fn(&[f64], &mut [f64]) + Sync {
        move |x: &[f64], y: &mut [f64]| {
            for i in 0..n {
                let mut s = 0.0;
                if i > 0 {
                    s += x[i - 1];
                }
                if i + 1 < n {
                    s += x[i + 1];
                }
                y[i] = s;
            }
        }
    }

    #[test]
    fn the_lane_dot_sums_in_its_written_order() {
        // Whole numbers: exact in any order, for every length around the lane width.
        for n in 0..40 {
            let a: Vec<f64> = (0..n).map(|i| (i % 7) as f64 - 3.0).collect();
            let b: Vec<f64> = (0..n).map(|i| (i % 5) as f64 + 1.0).collect();
            let want: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
            assert_eq!(dot(&a, &b), want, "n = {n}");
        }
        // Values whose sum depends on the order: the lanes, then the pairs, then the tail.
        let a: Vec<f64> = (0..19).map(|i| 1.0 + (i as f64) * 1e-17).collect();
        let b = vec![1e16; 19];
        let lane = |l: usize| a[l] * b[l] + a[l + 8] * b[l + 8];
        let quads: Vec<f64> = (0..4).map(|l| lane(l) + lane(l + 4)).collect();
        let tail = a[16] * b[16] + a[17] * b[17] + a[18] * b[18];
        let want = ((quads[0] + quads[2]) + (quads[1] + quads[3])) + tail;
        assert_eq!(dot(&a, &b).to_bits(), (want + 0.0).to_bits());
    }

    #[test]
    fn extreme_eigenvalues_of_a_known_spectrum() {
        // A space that fills R^n: Rayleigh-Ritz is then exact.
        let n = 120;
        let op = tridiagonal(n);
        let size = KrylovSize {
            block: 4,
            steps: 40,
        };
        let r = extreme_ritz_pairs(n, &op, &[], &[], size, 2, 2);
        let exact = |k: usize| 2.0 * (k as f64 * std::f64::consts::PI / (n as f64 + 1.0)).cos();
        assert_eq!(r.values.len(), 4);
        for (got, want) in r
            .values
            .iter()
            .zip([exact(n), exact(n - 1), exact(2), exact(1)])
        {
            assert!((got - want).abs() < 1e-10, "{got} vs {want}");
        }
        for (u, &res) in r.vectors.iter().zip(&r.residuals) {
            assert!((dot(u, u) - 1.0).abs() < 1e-12);
            assert!(res < 1e-8, "{res}");
        }
    }

    #[test]
    fn a_partial_space_brackets_and_a_warm_start_improves() {
        let n = 3000;
        let op = tridiagonal(n);
        let top = 2.0 * (std::f64::consts::PI / (n as f64 + 1.0)).cos();
        let size = KrylovSize { block: 4, steps: 8 };
        let cold = extreme_ritz_pairs(n, &op, &[], &[], size, 1, 2);
        let (theta, res) = (cold.values[2], cold.residuals[2]);
        // Ritz values lie inside the spectrum; the largest is within its residual of an
        // eigenvalue, and here that is the top one (the residual is below the distance to others).
        assert!(theta <= top + 1e-12 && top - theta < 0.05, "{theta}");
        assert!(res > 0.0 && res < 0.5, "{res}");
        // Warm starts from the Ritz vectors: a space holding them gives Ritz values at least as
        // extreme (Courant-Fischer), and repeated warm starts converge.
        let mut ritz = cold.clone();
        for _ in 0..30 {
            let next = extreme_ritz_pairs(n, &op, &[], &ritz.vectors, size, 1, 2);
            assert!(next.values[2] >= ritz.values[2] - 1e-12);
            assert!(next.values[0] <= ritz.values[0] + 1e-12);
            ritz = next;
        }
        assert!(
            top - ritz.values[2] < 0.1 * (top - theta),
            "{} {theta}",
            ritz.values[2]
        );
    }

    #[test]
    fn a_chebyshev_filter_sharpens_the_ends_for_the_same_basis() {
        // tridiag(1, 0, 1) of side 3000: the top eigenvalues 2cos(kπ/3001) are 3e-6 apart, as at
        // ship scale. From the same warm start and a basis of the same size, the space of the
        // filter damping [second lowest, second highest Ritz value] ends far closer to the top.
        let n = 3000;
        let op = tridiagonal(n);
        let top = 2.0 * (std::f64::consts::PI / (n as f64 + 1.0)).cos();
        let size = KrylovSize { block: 4, steps: 8 };
        let cold = extreme_ritz_pairs(n, &op, &[], &[], size, 2, 2);
        let plain = extreme_ritz_pairs(n, &op, &[], &cold.vectors, size, 2, 2);
        let filter = Filter {
            low: cold.values[1],
            high: cold.values[2],
            degree: 10,
        };
        let filtered =
            extreme_ritz_pairs_filtered(n, &op, &[], &cold.vectors, size, Some(filter), 2, 2);
        let (e_plain, e_filtered) = (top - plain.values[3], top - filtered.values[3]);
        // Ritz values stay inside the spectrum.
        assert!(e_filtered >= -1e-12 && e_plain >= -1e-12);
        assert!(
            e_filtered < 0.1 * e_plain,
            "{e_filtered:.3e} vs {e_plain:.3e}"
        );
        // And the bottom end likewise (the spectrum is symmetric).
        assert!(filtered.values[0] + top < 0.1 * (plain.values[0] + top));
        // An inactive filter (empty interval, or degree 1) is no filter: the same bits.
        for f in [
            Filter {
                low: 1.0,
                high: 1.0,
                degree: 10,
            },
            Filter {
                degree: 1,
                ..filter
            },
        ] {
            let same = extreme_ritz_pairs_filtered(n, &op, &[], &cold.vectors, size, Some(f), 2, 2);
            assert_eq!(same, plain);
        }
    }

    #[test]
    fn deflation_and_a_full_small_space() {
        // On R^5 with the identity scaled by position, deflating e_4 leaves eigenvalues 0..3.
        let n = 5;
        let op = |x: &[f64], y: &mut [f64]| {
            for i in 0..n {
                y[i] = i as f64 * x[i];
            }
        };
        let e4 = [0.0, 0.0, 0.0, 0.0, 1.0];
        let size = KrylovSize { block: 3, steps: 5 };
        let r = extreme_ritz_pairs(n, &op, &[&e4[..]], &[], size, 1, 1);
        assert_eq!(r.values.len(), 2);
        assert!(r.values[0].abs() < 1e-12 && (r.values[1] - 3.0).abs() < 1e-12);
    }
}
