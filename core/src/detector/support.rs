//! The support neighbourhood (issue 13): each reference point pools the scan points whose
//! nearest reference point (their *foot*) lies within a support radius of it, and tests the
//! pooled offset.
//!
//! Every observed point `i` has one foot `a(i)` and one signed offset `d_i = n_a·(p_i − μ_a)`
//! with variance `s_i = n_aᵀ Σ_i n_a` along that foot's normal (the same per-point reading as
//! SPEC 1.3's scan mode: each point against its own nearest reference point, so curvature and
//! edges of the model add no bias). A reference point `m` gathers every point whose foot lies
//! within the radius `r` of `m` (`|μ_a − μ_m| ≤ r`) and whose normal is within 60° of `m`'s
//! ([`MAX_NORMAL_ANGLE_COS`]: not the far face of a thin wall), and pools them by inverse variance:
//! `d̄ = Σ(d_i/s_i) / Σ(1/s_i)` with variance `S = 1 / Σ(1/s_i)`. The hypotheses test `d̄`
//! ([`hypothesis_distances`](super::halfspace::hypothesis_distances)) and the likelihoods are
//! `P(χ²_1 > D)` (the pooled offset is one number: one degree of freedom). Each reference
//! point whose support the scan covers gets one smoothed Bayes update per scan (SPEC 1.4).
//!
//! Coverage: every reference point within `r` of some observed point's foot gets evidence, so
//! a reference point that is no point's nearest (17 % of them in issue 13's case) still learns
//! from the points around it — but only where the scan covers its support: the feet the scan
//! touched within `r` of `m` must be centred where the model's points within `r` are (their
//! centroids at most [`MAX_SUPPORT_OFFSET`]` · r` apart). Without that, a reference point just
//! beyond the edge of a scan's coverage (still within `r` of the last feet) pooled only the few
//! points at the edge, as few as one, whose noise then decided its belief: on the bundled beam a
//! web point 24 mm past the end of the first scan took a support of one point 3σ out and was
//! flagged (issue 13). A fully covered support has both centroids together (to noise); at an
//! edge of the model both move alike; a reference point on the coverage edge itself (half its
//! disc observed) is `4r/(3π) ≈ 0.42 r` off, one beyond it farther.
//!
//! Sizing by the data ([`SupportSizing`]): unless a radius is given, each scan's radius holds
//! about `n* = (2 z σ / ε)²` of its points (`z` = [`SIZING_Z`], `σ²` the median variance along
//! the normals), so that the pooled offset's standard error is `ε / (2z)`: a change of `ε` and
//! none are `2z` standard errors apart. `n*` is clamped to
//! [`MIN_SUPPORT_POINTS`]..=[`MAX_SUPPORT_POINTS`], the radius comes from the scan's point
//! density (points per unit area, from the distance to each sampled point's
//! [`DENSITY_NEIGHBOURS`]-th neighbour), and it is at least the reference spacing (so that
//! every reference point between feet is covered).

use super::bayes::bayes_update;
use super::chi2::ChiSquareTail;
use super::halfspace::hypothesis_distances;
use super::kdtree::search::Neighbours;
use super::kdtree::{KdTree, LEAF, dist2};
use super::likelihood::{LogLikelihoods, offset_and_variance};
use super::parallel::for_each_chunk;
use super::{
    DetectorError, DetectorParams, Hypothesis, ReferenceIndex, Scan, ScanCovariance, UpdateReport,
};

/// Standard errors between "no change" and a change of `ε`, halved: the support holds
/// `(2 z σ / ε)²` points.
pub const SIZING_Z: f64 = 4.0;
/// The fewest points a sized support aims at, also when `ε ≫ σ`: on issue 13's floor (one scan,
/// plates and dents of 3 and 4 σ) supports of 10 points recalled 0.97–0.98 at 1 % false
/// positives, of 25 points 1.00 (fewer points make the support's edge and count noisier).
pub const MIN_SUPPORT_POINTS: f64 = 25.0;
/// The most points a sized support aims at (when `ε ≪ σ`; beyond this the support blurs the
/// change more than it averages the noise).
pub const MAX_SUPPORT_POINTS: f64 = 400.0;
/// The neighbour whose distance gives a sampled scan point's local density.
pub const DENSITY_NEIGHBOURS: usize = 8;
/// At most this many leaves (of [`LEAF`] points) are sampled for the density and the noise.
const SAMPLE_LEAVES: usize = 512;
/// A foot pools into a reference point only when their normals are within 60° (cosine 0.5).
/// On a thin-walled CAD mesh (the water tank's 5 mm sheet) a point's nearest reference point is
/// often on the far face, its offset along that face's normal off by the wall's thickness; such
/// feet must not bias the near face's supports.
pub const MAX_NORMAL_ANGLE_COS: f64 = 0.5;
/// The most a support's observed centroid may lie from its model centroid, in radii (see the
/// module notes): a reference point on the edge of a scan's coverage sits at `4/(3π) ≈ 0.42`.
pub const MAX_SUPPORT_OFFSET: f64 = 0.5;
/// Points per parallel task of the per-point offsets.
const CHUNK: usize = LEAF * 256;
/// Reference points per parallel task of the coverage check.
const COVER_CHUNK: usize = 1024;

/// Inverse-variance sums of signed offsets: one scan's support of one reference point, or
/// everything a reference point has gathered so far.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PooledOffset {
    /// `Σ 1/s_i`.
    pub weight: f64,
    /// `Σ d_i/s_i`.
    pub weighted_offset: f64,
    /// Number of points.
    pub count: u32,
}

impl PooledOffset {
    /// Adds one point with offset `d` and variance `s > 0`.
    pub fn add(&mut self, d: f64, s: f64) {
        self.weight += 1.0 / s;
        self.weighted_offset += d / s;
        self.count = self.count.saturating_add(1);
    }

    /// Adds the points of `other`.
    pub fn merge(&mut self, other: &PooledOffset) {
        self.weight += other.weight;
        self.weighted_offset += other.weighted_offset;
        self.count = self.count.saturating_add(other.count);
    }

    /// `d̄ = Σ(d/s) / Σ(1/s)`, or `None` for no points.
    pub fn mean(&self) -> Option<f64> {
        (self.count > 0 && self.weight > 0.0).then(|| self.weighted_offset / self.weight)
    }

    /// `S = 1 / Σ(1/s)`, the variance of [`PooledOffset::mean`] (`+∞` for no points).
    pub fn variance(&self) -> f64 {
        1.0 / self.weight
    }
}

/// How one scan's support was sized.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SupportSizing {
    /// The support radius (model units).
    pub radius: f64,
    /// Scan points per unit area (median of the sampled local densities; 0 when unknown).
    pub density: f64,
    /// Median standard deviation of the points along their feet's normals.
    pub sigma: f64,
    /// The points per support aimed at, `n*` (0 when the radius was given).
    pub target_points: f64,
}

/// `n* = (2 z σ / ε)²` rounded up, clamped to `MIN_SUPPORT_POINTS..=MAX_SUPPORT_POINTS`.
pub fn support_points(sigma: f64, epsilon: f64) -> f64 {
    let root = 2.0 * SIZING_Z * sigma / epsilon;
    let n = (root * root).ceil();
    if n.is_nan() {
        return MIN_SUPPORT_POINTS;
    }
    n.clamp(MIN_SUPPORT_POINTS, MAX_SUPPORT_POINTS)
}

/// The pooled offset's log-likelihoods `ln P(χ²_1 > D0)`, `ln P(χ²_1 > D1)` under
/// `hypothesis`; `tail` is the χ² tail with one degree of freedom.
pub fn pooled_log_likelihoods(
    pooled: &PooledOffset,
    epsilon: f64,
    hypothesis: Hypothesis,
    tail: &ChiSquareTail,
) -> Option<LogLikelihoods> {
    let mean = pooled.mean()?;
    let d = hypothesis_distances(mean, pooled.variance(), epsilon, hypothesis);
    Some(LogLikelihoods {
        ln_l0: tail.ln_sf(d.d0),
        ln_l1: tail.ln_sf(d.d1),
    })
}

/// One observed point's foot (a reference tree position), offset and variance along the foot's
/// normal.
#[derive(Debug, Clone, Copy, Default)]
struct Foot {
    foot: u32,
    d: f64,
    s: f64,
}

/// What the support mode keeps between scans.
#[derive(Debug, Clone)]
pub(crate) struct SupportState {
    /// Twice the median nearest-neighbour distance of the reference (about its mean spacing):
    /// the smallest sized radius.
    reference_spacing: f64,
    /// `P(χ²_1 > ·)`.
    tail: ChiSquareTail,
    /// Everything each reference point (model order) has gathered over all scans.
    change: Vec<PooledOffset>,
    /// The last scan's sizing.
    last: Option<SupportSizing>,
}

impl SupportState {
    pub fn new(index: &ReferenceIndex) -> Result<Self, DetectorError> {
        Ok(SupportState {
            reference_spacing: 2.0 * median_nearest_distance(index.tree()),
            tail: ChiSquareTail::new(1.0)?,
            change: vec![PooledOffset::default(); index.len()],
            last: None,
        })
    }

    /// Forgets the gathered offsets (with new priors).
    pub fn reset(&mut self) {
        self.change.fill(PooledOffset::default());
        self.last = None;
    }

    /// The signed change of every reference point (model order): the pooled offset over all
    /// scans so far, positive outward along the normal; 0 where no scan reached.
    pub fn change(&self) -> Vec<f64> {
        self.change
            .iter()
            .map(|p| p.mean().unwrap_or(0.0))
            .collect()
    }

    /// What every reference point has gathered over all scans (model order).
    pub fn pooled(&self) -> &[PooledOffset] {
        &self.change
    }

    pub fn last_sizing(&self) -> Option<SupportSizing> {
        self.last
    }

    /// Folds one validated scan into `beliefs` (model order): one update per reference point
    /// whose support the scan covers, in ascending model order.
    pub fn update(
        &mut self,
        index: &ReferenceIndex,
        scan: &Scan,
        params: &DetectorParams,
        beliefs: &mut [f64],
    ) -> Result<UpdateReport, DetectorError> {
        let tree = KdTree::new(&scan.points);
        self.update_tree(index, &tree, &scan.covariance, params, beliefs)
    }

    /// [`Self::update`] of a scan whose points are given as their tree (the points themselves
    /// may be gone: at scanner scale the fold drops them once the tree holds them).
    pub fn update_tree(
        &mut self,
        index: &ReferenceIndex,
        tree: &KdTree,
        covariance: &ScanCovariance,
        params: &DetectorParams,
        beliefs: &mut [f64],
    ) -> Result<UpdateReport, DetectorError> {
        let sums = foot_sums(index, covariance, tree)?;
        let sizing = match params.radius {
            Some(radius) => SupportSizing {
                radius,
                density: 0.0,
                sigma: sums.sigma(),
                target_points: 0.0,
            },
            None => self.size(tree, sums.sigma(), params.epsilon),
        };
        self.last = Some(sizing);
        let gathered = gather(index, sums, sizing.radius);
        let reference = index.tree();
        let mut updated: Vec<(usize, PooledOffset)> = gathered
            .into_iter()
            .map(|(t, p)| (reference.id(t as usize) as usize, p))
            .collect();
        updated.sort_unstable_by_key(|&(m, _)| m);
        let c = params.smoothing;
        for (m, pooled) in &updated {
            if let Some(ll) =
                pooled_log_likelihoods(pooled, params.epsilon, params.hypothesis, &self.tail)
            {
                beliefs[*m] = bayes_update(beliefs[*m], ll.ln_l0, ll.ln_l1, c);
            }
            self.change[*m].merge(pooled);
        }
        let updated: Vec<usize> = updated.into_iter().map(|(m, _)| m).collect();
        let updates = updated.len();
        Ok(UpdateReport { updated, updates })
    }

    /// The radius of one scan from its density and noise (see the module notes).
    fn size(&self, tree: &KdTree, sigma: f64, epsilon: f64) -> SupportSizing {
        let target = support_points(sigma, epsilon);
        let density = scan_density(tree);
        let from_density = if density > 0.0 {
            (target / (std::f64::consts::PI * density)).sqrt()
        } else {
            0.0
        };
        SupportSizing {
            radius: from_density.max(self.reference_spacing),
            density,
            sigma,
            target_points: target,
        }
    }
}

/// Points of the scan's tree whose feet are found side by side before they are summed: the
/// feet of one batch are held at a time, never the whole scan's (24 bytes a point).
const FOOT_BATCH: usize = 1 << 18;

/// The offsets of the scan's points summed by foot, and the variances [`FootSums::sigma`] samples.
struct FootSums {
    /// Per reference tree position: the pooled offsets of the points whose foot it is.
    by_foot: Vec<PooledOffset>,
    /// The feet with any point, ascending.
    touched: Vec<u32>,
    /// The variance along the normal of every `step`-th point in tree order.
    sampled: Vec<f64>,
}

impl FootSums {
    fn sigma(&self) -> f64 {
        median(&mut self.sampled.clone()).unwrap_or(0.0).sqrt()
    }
}

/// Every point's foot, offset and variance, summed by foot in the order of the scan's tree
/// (the feet found in parallel a batch at a time, summed in order: the same bits on any thread
/// count and batch size). Fails, naming the first such point, when a variance along a normal
/// is not finite and positive.
fn foot_sums(
    index: &ReferenceIndex,
    covariance: &ScanCovariance,
    tree: &KdTree,
) -> Result<FootSums, DetectorError> {
    let reference = index.tree();
    let step = sample_step(tree.len());
    let mut sums = FootSums {
        by_foot: vec![PooledOffset::default(); reference.len()],
        touched: Vec::new(),
        sampled: Vec::new(),
    };
    let mut bad: Option<(usize, f64)> = None;
    let mut feet = vec![Foot::default(); FOOT_BATCH.min(tree.len())];
    for first in (0..tree.len()).step_by(FOOT_BATCH) {
        let batch = &mut feet[..FOOT_BATCH.min(tree.len() - first)];
        for_each_chunk(batch, CHUNK, |start, chunk| {
            let start = first + start;
            let mut nb = Neighbours::new(1);
            for leaf in start / LEAF..(start + chunk.len()).div_ceil(LEAF) {
                nb.of_leaf(tree, leaf, reference, false);
                for (j, t) in tree.leaf_range(leaf).enumerate() {
                    let foot = nb.row(j)[0];
                    let surface = index.surface(foot);
                    let (s, d) = offset_and_variance(
                        surface.point,
                        surface.normal,
                        &tree.point(t),
                        covariance.of(tree.id(t) as usize),
                    );
                    chunk[t - start] = Foot { foot, d, s };
                }
            }
        });
        for (off, f) in batch.iter().enumerate() {
            let t = first + off;
            if !(f.s.is_finite() && f.s > 0.0) {
                let i = tree.id(t) as usize;
                if bad.is_none_or(|(b, _)| i < b) {
                    bad = Some((i, f.s));
                }
                continue;
            }
            if t % step == 0 {
                sums.sampled.push(f.s);
            }
            let b = &mut sums.by_foot[f.foot as usize];
            if b.count == 0 {
                sums.touched.push(f.foot);
            }
            b.add(f.d, f.s);
        }
    }
    if let Some((index, value)) = bad {
        return Err(DetectorError::BadNormalVariance { index, value });
    }
    sums.touched.sort_unstable();
    Ok(sums)
}

/// The pooled offsets of every reference point (tree position) within `radius` of some foot
/// whose support the scan covers ([`covered`]), ascending by tree position. Each foot's points
/// are summed first (in the scan tree's order), then each foot's sums go to the reference points
/// around it, feet in ascending order: the same bits on any thread count.
fn gather(index: &ReferenceIndex, sums: FootSums, radius: f64) -> Vec<(u32, PooledOffset)> {
    let reference = index.tree();
    let FootSums {
        by_foot, touched, ..
    } = sums;
    let mut pooled = vec![PooledOffset::default(); reference.len()];
    let mut seen = vec![Centroid::default(); reference.len()];
    let mut reached = Vec::new();
    let r2 = radius * radius;
    for &a in &touched {
        let sums = by_foot[a as usize];
        let pa = reference.point(a as usize);
        let na = index.surface(a).normal;
        for m in reference.within(&pa, r2) {
            if !same_side(&na, &index.surface(m as u32).normal) {
                continue;
            }
            if pooled[m].count == 0 {
                reached.push(m as u32);
            }
            pooled[m].merge(&sums);
            seen[m].add(&pa);
        }
    }
    reached.sort_unstable();
    let mut keep = vec![false; reached.len()];
    for_each_chunk(&mut keep, COVER_CHUNK, |start, chunk| {
        for (j, k) in chunk.iter_mut().enumerate() {
            let m = reached[start + j] as usize;
            *k = covered(index, m, &seen[m], radius);
        }
    });
    reached
        .into_iter()
        .zip(keep)
        .filter(|&(_, k)| k)
        .map(|(m, _)| (m, pooled[m as usize]))
        .collect()
}

/// A sum of positions and their count.
#[derive(Debug, Clone, Copy, Default)]
struct Centroid {
    sum: [f64; 3],
    count: u32,
}

impl Centroid {
    fn add(&mut self, p: &[f64; 3]) {
        for (s, v) in self.sum.iter_mut().zip(p) {
            *s += v;
        }
        self.count += 1;
    }

    fn mean(&self) -> [f64; 3] {
        let n = f64::from(self.count.max(1));
        self.sum.map(|s| s / n)
    }
}

/// Whether the scan covers the support of reference point `m` (tree position): the centroid of
/// the touched feet within `radius` of it (`seen`) lies within [`MAX_SUPPORT_OFFSET`]` · radius`
/// of the centroid of all the reference points within `radius` on its side (the model's
/// surface there).
fn covered(index: &ReferenceIndex, m: usize, seen: &Centroid, radius: f64) -> bool {
    let reference = index.tree();
    let nm = index.surface(m as u32).normal;
    let mut model = Centroid::default();
    for a in reference.within(&reference.point(m), radius * radius) {
        if same_side(&nm, &index.surface(a as u32).normal) {
            model.add(&reference.point(a));
        }
    }
    let limit = MAX_SUPPORT_OFFSET * radius;
    dist2(&seen.mean(), &model.mean()) <= limit * limit
}

/// Whether a foot with normal `a` may pool into a reference point with normal `b` (unit
/// normals within [`MAX_NORMAL_ANGLE_COS`]): the offsets of points measured against the far
/// face of a thin wall, or against the other face of an edge, stay out of this face's supports.
#[inline]
fn same_side(a: &[f64; 3], b: &[f64; 3]) -> bool {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2] >= MAX_NORMAL_ANGLE_COS
}

/// The leaves sampled for the density and the noise: at most [`SAMPLE_LEAVES`], evenly spaced.
fn sampled_leaves(tree: &KdTree) -> impl Iterator<Item = usize> {
    let leaves = tree.leaves();
    let step = leaves.div_ceil(SAMPLE_LEAVES).max(1);
    (0..leaves).step_by(step)
}

/// Median of the sampled points' `DENSITY_NEIGHBOURS / (π r²)`, `r` the distance to their
/// `DENSITY_NEIGHBOURS`-th nearest other point (fewer for a small scan); 0 for one point.
fn scan_density(tree: &KdTree) -> f64 {
    let k = DENSITY_NEIGHBOURS.min(tree.len().saturating_sub(1));
    if k == 0 {
        return 0.0;
    }
    let mut nb = Neighbours::new(k);
    let mut densities = Vec::new();
    for leaf in sampled_leaves(tree) {
        nb.of_leaf(tree, leaf, tree, true);
        for (j, t) in tree.leaf_range(leaf).enumerate() {
            let Some(&far) = nb.row(j).last() else {
                continue;
            };
            let r2 = dist2(&tree.point(t), &tree.point(far as usize));
            if r2 > 0.0 {
                densities.push(k as f64 / (std::f64::consts::PI * r2));
            }
        }
    }
    median(&mut densities).unwrap_or(0.0)
}

/// Median nearest-neighbour distance of the sampled points of `tree` (0 for one point).
fn median_nearest_distance(tree: &KdTree) -> f64 {
    if tree.len() < 2 {
        return 0.0;
    }
    let mut nb = Neighbours::new(1);
    let mut d = Vec::new();
    for leaf in sampled_leaves(tree) {
        nb.of_leaf(tree, leaf, tree, true);
        for (j, t) in tree.leaf_range(leaf).enumerate() {
            if let Some(&u) = nb.row(j).first() {
                d.push(dist2(&tree.point(t), &tree.point(u as usize)).sqrt());
            }
        }
    }
    median(&mut d).unwrap_or(0.0)
}

/// Median standard deviation along the normals of the sampled feet (every point of a small
/// scan).
/// Every how many points (in tree order) [`FootSums::sigma`] samples a variance: every point
/// of a small scan.
fn sample_step(points: usize) -> usize {
    (points / (SAMPLE_LEAVES * LEAF)).max(1)
}

fn median(v: &mut [f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_unstable_by(f64::total_cmp);
    Some(v[v.len() / 2])
}

#[cfg(test)]
#[path = "support_tests.rs"]
mod tests;
