//! Likelihoods `P(p|H0)`, `P(p|H1)` from a neighbourhood (SPEC 1.3), in log space.
//!
//! Both modes start from the same per-point evidence, computed once per observed point with one
//! nearest-reference query: the point's nearest reference point and its `D0`, `D1` against that
//! point's plane ([`PointEvidence`]).
//!
//! - [`Neighbourhood::Scan`](super::Neighbourhood::Scan) (the paper): the likelihood of point `p`
//!   sums the `D0` (and `D1`) of its `k` nearest scan points, `p` itself included, **each
//!   computed against its own nearest reference point** with its own covariance, and takes
//!   `P(χ²_{dof·k} > Σ D)`. This is our reading of the paper's "for each point in the online map,
//!   we find the closest reference point … using all the squared Mahalanobis distances of the `k`
//!   neighborhood points": every observed point has one `D0`/`D1`, defined by its own closest
//!   reference point, and the neighbourhood pools them. (Re-testing the neighbours against `p`'s
//!   plane would differ only where neighbours straddle an edge of the model, and there a
//!   neighbour on the other face would be judged against the wrong plane.)
//! - [`Neighbourhood::Reference`](super::Neighbourhood::Reference) (the seed authors' code):
//!   every observed point adds its `D0`, `D1` to the `k` reference neighbours of its nearest
//!   reference point (that point included); a reference point that received `count`
//!   contributions gets `P(χ²_{dof·count} > Σ D)`, or with the seed code's
//!   [`ReferenceTail::Normal`](super::ReferenceTail::Normal) the normal tail `P(Z > Σ z/√count)`
//!   of its summed *signed* distances `z0 = d/√s`, `z1 = (ε − d)/√s`.

use std::sync::atomic::{AtomicUsize, Ordering};

use super::chi2::{ChiSquareTail, ln_normal_sf};
use super::halfspace::distances_from_offset;
use super::kdtree::search::Neighbours;
use super::kdtree::{KdTree, LEAF};
use super::parallel::for_each_chunk;
use super::reference::ReferenceIndex;
use super::{DetectorError, ReferenceTail, Scan, ScanCovariance};

/// Points per parallel task: whole leaves, so that each task searches leaf by leaf.
const CHUNK: usize = LEAF * 256;

/// What one observed point says on its own. Packed to 20 bytes (no padding after `nearest`): a
/// scan's evidence is held beside its tree while the neighbourhoods are pooled, the peak of a
/// 50-million-point scan (1 GB at 20 bytes a point).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[repr(C, packed(4))]
pub struct PointEvidence {
    /// Index of its nearest reference point.
    pub nearest: u32,
    /// Squared Mahalanobis distance to `H0` (on or behind that reference point's plane); with
    /// [`Distances::Signed`] the signed `n·(p − μ)/√s` instead.
    pub d0: f64,
    /// Squared Mahalanobis distance to `H1` (at least `ε` outside it); with
    /// [`Distances::Signed`] the signed `(ε − n·(p − μ))/√s` instead.
    pub d1: f64,
}

const _: () = assert!(std::mem::size_of::<PointEvidence>() == 20);

/// Which distances [`observe`] records.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Distances {
    /// SPEC 1.2's squared halfspace distances `D0`, `D1` (the χ² tails).
    Squared,
    /// The seed code's signed, unsquared ones (the normal tail).
    Signed,
}

impl Distances {
    /// The distances a reference-mode tail sums.
    pub fn for_tail(tail: ReferenceTail) -> Self {
        match tail {
            ReferenceTail::Chi2 => Distances::Squared,
            ReferenceTail::Normal => Distances::Signed,
        }
    }
}

/// Log-likelihoods of one observation.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LogLikelihoods {
    /// `ln P(· | H0)`.
    pub ln_l0: f64,
    /// `ln P(· | H1)`.
    pub ln_l1: f64,
}

/// A validated scan laid out for neighbour queries: its k-d tree (whose order is the
/// processing order, see [`super::kdtree`]) and every point's evidence in that order.
pub(crate) struct Observations {
    /// The scan's tree; `tree.id(t)` is the scan index of tree position `t`.
    pub tree: KdTree,
    /// `evidence[t]`: the evidence of scan point `tree.id(t)`.
    pub evidence: Vec<PointEvidence>,
}

impl Observations {
    /// `rank[i]`: the tree position of scan point `i` (the inverse of `tree.ids()`).
    pub fn rank(&self) -> Vec<u32> {
        let mut rank = vec![0u32; self.evidence.len()];
        for (t, &i) in self.tree.ids().iter().enumerate() {
            rank[i as usize] = t as u32;
        }
        rank
    }
}

/// Lays out a validated scan and computes each point's evidence: its nearest reference point
/// (searched leaf by leaf of the scan's tree), then `D0`, `D1` in the world frame (parallel
/// with the `parallel` feature). Fails, naming the first such point, if a point's variance
/// along its reference normal is not finite and positive (possible only for covariances near
/// overflow).
pub(crate) fn observe(
    index: &ReferenceIndex,
    scan: &Scan,
    epsilon: f64,
    distances: Distances,
) -> Result<Observations, DetectorError> {
    let tree = KdTree::new(&scan.points);
    observe_tree(index, tree, &scan.covariance, epsilon, distances)
}

/// [`observe`] of a scan the caller gives up: its points go once its tree holds them.
pub(crate) fn observe_owned(
    index: &ReferenceIndex,
    scan: Scan,
    epsilon: f64,
    distances: Distances,
) -> Result<Observations, DetectorError> {
    let Scan { points, covariance } = scan;
    let tree = KdTree::new_owned(points);
    observe_tree(index, tree, &covariance, epsilon, distances)
}

/// [`observe`] of a scan laid out in its tree.
fn observe_tree(
    index: &ReferenceIndex,
    tree: KdTree,
    covariance: &ScanCovariance,
    epsilon: f64,
    distances: Distances,
) -> Result<Observations, DetectorError> {
    let mut evidence = vec![PointEvidence::default(); tree.len()];
    let first_bad = AtomicUsize::new(usize::MAX);
    let reference = index.tree();
    for_each_chunk(&mut evidence, CHUNK, |start, chunk| {
        let mut nb = Neighbours::new(1);
        for leaf in start / LEAF..(start + chunk.len()).div_ceil(LEAF) {
            nb.of_leaf(&tree, leaf, reference, false);
            for (j, t) in tree.leaf_range(leaf).enumerate() {
                let i = tree.id(t) as usize;
                let s_ref = nb.row(j)[0];
                let surface = index.surface(s_ref);
                // the point from the tree (in order in memory), not `scan.points[i]`
                let (s, d) = offset_and_variance(
                    surface.point,
                    surface.normal,
                    &tree.point(t),
                    covariance.of(i),
                );
                if !(s.is_finite() && s > 0.0) {
                    first_bad.fetch_min(i, Ordering::Relaxed);
                    continue;
                }
                let (d0, d1) = match distances {
                    Distances::Squared => {
                        let dist = distances_from_offset(d, s, epsilon);
                        (dist.d0, dist.d1)
                    }
                    Distances::Signed => {
                        let sd = s.sqrt();
                        (d / sd, (epsilon - d) / sd)
                    }
                };
                chunk[t - start] = PointEvidence {
                    nearest: reference.id(s_ref as usize),
                    d0,
                    d1,
                };
            }
        }
    });
    let bad = first_bad.into_inner();
    if bad != usize::MAX {
        // (an error path: the point's tree position by a plain search)
        let t = (0..tree.len())
            .find(|&t| tree.id(t) as usize == bad)
            .expect("every scan index is in the tree");
        let p = tree.point(t);
        let r = index.nearest(&p);
        let model = index.model();
        let (s, _) = offset_and_variance(model.points[r], model.normals[r], &p, covariance.of(bad));
        return Err(DetectorError::BadNormalVariance {
            index: bad,
            value: s,
        });
    }
    Ok(Observations { tree, evidence })
}

/// The evidence of every point of a validated scan, in scan order.
pub fn point_evidence(
    index: &ReferenceIndex,
    scan: &Scan,
    epsilon: f64,
) -> Result<Vec<PointEvidence>, DetectorError> {
    let obs = observe(index, scan, epsilon, Distances::Squared)?;
    let mut out = vec![PointEvidence::default(); obs.evidence.len()];
    for (t, &i) in obs.tree.ids().iter().enumerate() {
        out[i as usize] = obs.evidence[t];
    }
    Ok(out)
}

/// `(nᵀΣn, n·(p − μ))`.
#[inline]
pub(crate) fn offset_and_variance(
    mu: [f64; 3],
    n: [f64; 3],
    p: &[f64; 3],
    c: &[[f64; 3]; 3],
) -> (f64, f64) {
    let cn = [
        c[0][0] * n[0] + c[0][1] * n[1] + c[0][2] * n[2],
        c[1][0] * n[0] + c[1][1] * n[1] + c[1][2] * n[2],
        c[2][0] * n[0] + c[2][1] * n[1] + c[2][2] * n[2],
    ];
    let s = n[0] * cn[0] + n[1] * cn[1] + n[2] * cn[2];
    let d = n[0] * (p[0] - mu[0]) + n[1] * (p[1] - mu[1]) + n[2] * (p[2] - mu[2]);
    (s, d)
}

/// [`Neighbourhood::Scan`](super::Neighbourhood::Scan): the log-likelihoods of every observed
/// point from its `k` nearest scan points (itself included), in scan order. `points` must be
/// finite, `evidence` is in scan order, `k` must be `1..=points.len()` and `tail` the χ² tail
/// with `dof_per_point · k` degrees of freedom.
///
/// The neighbourhood of point `i` is `i` itself and the `k − 1` other points nearest to it by
/// `(dx² + dy²) + dz²` in the world frame, ties by the lower scan index; the sums add `i`'s own
/// `D` first, then the others nearest first.
pub fn scan_neighbourhood(
    points: &[[f64; 3]],
    evidence: &[PointEvidence],
    k: usize,
    tail: &ChiSquareTail,
) -> Result<Vec<LogLikelihoods>, DetectorError> {
    check_k(k, points.len())?;
    let tree = KdTree::new(points);
    let sorted: Vec<PointEvidence> = tree.ids().iter().map(|&i| evidence[i as usize]).collect();
    let lls = scan_neighbourhood_sorted(&tree, &sorted, k, tail)?;
    let mut out = vec![LogLikelihoods::default(); points.len()];
    for (t, &i) in tree.ids().iter().enumerate() {
        out[i as usize] = lls[t];
    }
    Ok(out)
}

fn check_k(k: usize, n: usize) -> Result<(), DetectorError> {
    match k {
        0 => Err(DetectorError::ZeroK),
        k if k > n => Err(DetectorError::KLargerThanScan { k, points: n }),
        _ => Ok(()),
    }
}

/// The scan-mode likelihoods of the points of `tree`, with `evidence` in tree order, in tree
/// order. The `k`-nearest-neighbour search runs leaf by leaf (an all-kNN search: one traversal
/// per leaf of [`LEAF`] points).
pub(crate) fn scan_neighbourhood_sorted(
    tree: &KdTree,
    evidence: &[PointEvidence],
    k: usize,
    tail: &ChiSquareTail,
) -> Result<Vec<LogLikelihoods>, DetectorError> {
    scan_neighbourhood_map(tree, evidence, k, |_, s0, s1| LogLikelihoods {
        ln_l0: tail.ln_sf(s0),
        ln_l1: tail.ln_sf(s1),
    })
}

/// The scan-mode neighbourhood sums of every tree position `t` of `tree` (`evidence` in tree
/// order): `f(t, Σ D0, Σ D1)` over `t` and its `k − 1` nearest other scan points, `t`'s own
/// `D` first, then the others nearest first, stored in tree order. The detector turns the sums
/// into its update weights in the same pass; [`scan_neighbourhood_sorted`] into the
/// log-likelihoods.
pub(crate) fn scan_neighbourhood_map<T, F>(
    tree: &KdTree,
    evidence: &[PointEvidence],
    k: usize,
    f: F,
) -> Result<Vec<T>, DetectorError>
where
    T: Clone + Default + Send,
    F: Fn(usize, f64, f64) -> T + Sync + Send,
{
    check_k(k, tree.len())?;
    let mut out = vec![T::default(); tree.len()];
    for_each_chunk(&mut out, CHUNK, |start, chunk| {
        let mut nb = Neighbours::new(k - 1);
        for leaf in start / LEAF..(start + chunk.len()).div_ceil(LEAF) {
            if k > 1 {
                nb.of_leaf(tree, leaf, tree, true);
            }
            for (j, t) in tree.leaf_range(leaf).enumerate() {
                let mut s0 = evidence[t].d0;
                let mut s1 = evidence[t].d1;
                if k > 1 {
                    for &u in nb.row(j) {
                        s0 += evidence[u as usize].d0;
                        s1 += evidence[u as usize].d1;
                    }
                }
                chunk[t - start] = f(t, s0, s1);
            }
        }
    });
    Ok(out)
}

/// [`Neighbourhood::Reference`](super::Neighbourhood::Reference): sums of `D0`, `D1` and counts
/// per reference point, kept between scans so that a large reference is not cleared each time.
#[derive(Debug, Clone, Default)]
pub struct ReferenceAccumulator {
    sum0: Vec<f64>,
    sum1: Vec<f64>,
    count: Vec<u32>,
    touched: Vec<u32>,
    /// χ² tails by count (`dof_per_point · count` degrees of freedom), built as needed; valid
    /// for the one `dof_per_point` an accumulator is used with.
    tails: Vec<Option<ChiSquareTail>>,
}

impl ReferenceAccumulator {
    /// Adds every point's `D0`, `D1` to the `k` reference neighbours of its nearest reference
    /// point (`table`: `k` per reference point), in the order given, and returns, for every reference
    /// point that received any, `(reference index, log-likelihoods)`, in ascending index order:
    /// `P(χ²_{dof·count} > Σ D)` with [`ReferenceTail::Chi2`] (squared distances), or
    /// `P(Z > Σ z / √count)` with [`ReferenceTail::Normal`] (signed distances in the evidence).
    pub fn likelihoods(
        &mut self,
        reference_len: usize,
        table: &[u32],
        k: usize,
        evidence: impl IntoIterator<Item = PointEvidence>,
        dof_per_point: f64,
        tail: ReferenceTail,
    ) -> Result<Vec<(usize, LogLikelihoods)>, DetectorError> {
        self.add(reference_len, table, k, evidence);
        self.finish(dof_per_point, tail)
    }

    /// The first half of [`ReferenceAccumulator::likelihoods`]: adds the evidence of some points,
    /// in the order given (a scan that arrives in chunks adds them chunk by chunk).
    pub fn add(
        &mut self,
        reference_len: usize,
        table: &[u32],
        k: usize,
        evidence: impl IntoIterator<Item = PointEvidence>,
    ) {
        if self.sum0.len() != reference_len {
            self.sum0 = vec![0.0; reference_len];
            self.sum1 = vec![0.0; reference_len];
            self.count = vec![0; reference_len];
            self.touched.clear();
        }
        for ev in evidence {
            let row = ev.nearest as usize * k;
            for &m in &table[row..row + k] {
                let m = m as usize;
                if self.count[m] == 0 {
                    self.touched.push(m as u32);
                }
                self.sum0[m] += ev.d0;
                self.sum1[m] += ev.d1;
                self.count[m] = self.count[m].saturating_add(1);
            }
        }
    }

    /// Forgets what [`ReferenceAccumulator::add`] added (a scan abandoned half way).
    pub fn clear(&mut self) {
        for &m in &self.touched {
            let m = m as usize;
            self.sum0[m] = 0.0;
            self.sum1[m] = 0.0;
            self.count[m] = 0;
        }
        self.touched.clear();
    }

    /// The second half of [`ReferenceAccumulator::likelihoods`]: the log-likelihoods of every
    /// reference point that received evidence since the last call, ascending, and the sums
    /// cleared for the next scan.
    pub fn finish(
        &mut self,
        dof_per_point: f64,
        tail: ReferenceTail,
    ) -> Result<Vec<(usize, LogLikelihoods)>, DetectorError> {
        let out = self.finish_sorted(dof_per_point, tail);
        if out.is_err() {
            self.clear();
        }
        out
    }

    fn finish_sorted(
        &mut self,
        dof_per_point: f64,
        tail: ReferenceTail,
    ) -> Result<Vec<(usize, LogLikelihoods)>, DetectorError> {
        self.touched.sort_unstable();
        let mut out = Vec::with_capacity(self.touched.len());
        for &m in &self.touched {
            let m = m as usize;
            let c = self.count[m] as usize;
            if tail == ReferenceTail::Normal {
                let root = (c as f64).sqrt();
                out.push((
                    m,
                    LogLikelihoods {
                        ln_l0: ln_normal_sf(self.sum0[m] / root),
                        ln_l1: ln_normal_sf(self.sum1[m] / root),
                    },
                ));
                self.sum0[m] = 0.0;
                self.sum1[m] = 0.0;
                self.count[m] = 0;
                continue;
            }
            if self.tails.len() <= c {
                self.tails.resize(c + 1, None);
            }
            let tail = match self.tails[c] {
                Some(t) => t,
                None => {
                    let t = ChiSquareTail::new(dof_per_point * c as f64)?;
                    self.tails[c] = Some(t);
                    t
                }
            };
            out.push((
                m,
                LogLikelihoods {
                    ln_l0: tail.ln_sf(self.sum0[m]),
                    ln_l1: tail.ln_sf(self.sum1[m]),
                },
            ));
            self.sum0[m] = 0.0;
            self.sum1[m] = 0.0;
            self.count[m] = 0;
        }
        self.touched.clear();
        Ok(out)
    }
}
