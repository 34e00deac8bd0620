//! The detector: one belief `P(H1)` per reference point, updated scan by scan (SPEC 1.4).

use std::sync::Arc;

use super::bayes::{
    apply_weights, bayes_update, pack_weights, unpack_weights, update_weights,
    update_weights_linear,
};
use super::chi2::ChiSquareTail;
use super::kdtree::KdTree;
use super::likelihood::{
    Distances, Observations, PointEvidence, ReferenceAccumulator, observe, observe_owned,
    scan_neighbourhood_map,
};
use super::parallel::for_each_chunk;
use super::params::validate_prior;
use super::prefetch::{AHEAD, prefetch};
use super::region::point_entropy;
use super::support::{PooledOffset, SupportSizing, SupportState};
use super::{DetectorError, DetectorParams, Neighbourhood, ReferenceIndex, Scan};

/// What one [`Detector::update`] did.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct UpdateReport {
    /// Reference points whose belief was updated, ascending, each once.
    pub updated: Vec<usize>,
    /// Number of Bayes updates applied (scan mode: one per observed point, so a reference point
    /// named by several points counts several times; reference mode: `updated.len()`).
    pub updates: usize,
}

/// The Bayesian anomaly detector over one shared reference model.
#[derive(Debug, Clone)]
pub struct Detector {
    index: Arc<ReferenceIndex>,
    beliefs: Vec<f64>,
    params: DetectorParams,
    /// `dof_per_point · k` degrees of freedom (scan mode).
    tail: ChiSquareTail,
    /// Sums of squared distances from which that tail is negligible next to the smoothing.
    negligible: f64,
    /// The reference self-neighbour table (reference mode).
    table: Option<Arc<[u32]>>,
    accumulator: ReferenceAccumulator,
    /// Support mode's gathered offsets and last sizing.
    support: Option<SupportState>,
}

impl Detector {
    /// A detector with one prior belief per reference point. Fails on invalid parameters, on a
    /// prior count that does not match the model, on a prior outside `[0, 1]` (named), and in
    /// reference mode on `k` larger than the model.
    pub fn new(
        index: Arc<ReferenceIndex>,
        priors: Vec<f64>,
        params: DetectorParams,
    ) -> Result<Self, DetectorError> {
        params.validate()?;
        if priors.len() != index.len() {
            return Err(DetectorError::PriorCount {
                priors: priors.len(),
                points: index.len(),
            });
        }
        for (i, &b) in priors.iter().enumerate() {
            validate_prior(i, b)?;
        }
        let tail = ChiSquareTail::new(params.dof_per_point * params.k as f64)?;
        let table = match params.neighbourhood {
            Neighbourhood::Scan | Neighbourhood::Support => None,
            Neighbourhood::Reference => {
                if params.k > index.len() {
                    return Err(DetectorError::KLargerThanReference {
                        k: params.k,
                        points: index.len(),
                    });
                }
                Some(index.self_neighbours(params.k))
            }
        };
        let negligible = tail.negligible_beyond(params.smoothing);
        let support = match params.neighbourhood {
            Neighbourhood::Support => Some(SupportState::new(&index)?),
            _ => None,
        };
        Ok(Detector {
            index,
            beliefs: priors,
            params,
            tail,
            negligible,
            table,
            accumulator: ReferenceAccumulator::default(),
            support,
        })
    }

    /// A detector with the same prior for every reference point.
    pub fn with_prior(
        index: Arc<ReferenceIndex>,
        prior: f64,
        params: DetectorParams,
    ) -> Result<Self, DetectorError> {
        validate_prior(0, prior)?;
        let n = index.len();
        Self::new(index, vec![prior; n], params)
    }

    /// Folds one scan into the beliefs. The scan is validated first (finite points,
    /// covariances symmetric positive definite, `k` ≤ scan size in scan mode); on any error the
    /// beliefs are unchanged. Parallel with the `parallel` feature, with the same result on any
    /// number of threads: likelihoods are computed per point, then the updates are applied in
    /// scan order (scan mode) or ascending reference order (reference mode).
    pub fn update(&mut self, scan: &Scan) -> Result<UpdateReport, DetectorError> {
        scan.validate()?;
        if let Some(support) = self.support.as_mut() {
            return support.update(&self.index, scan, &self.params, &mut self.beliefs);
        }
        let distances = self.distances_for(scan)?;
        let obs = observe(&self.index, scan, self.params.epsilon, distances)?;
        self.apply_observations(obs)
    }

    /// [`Self::update`] of a scan the caller gives up: its points (24 bytes each) are dropped
    /// as soon as the scan's tree holds them, so at scanner scale they are not held beside the
    /// tree and what is computed from it. The same result as [`Self::update`].
    pub fn update_owned(&mut self, scan: Scan) -> Result<UpdateReport, DetectorError> {
        scan.validate()?;
        let Some(support) = self.support.as_mut() else {
            let distances = self.distances_for(&scan)?;
            let obs = observe_owned(&self.index, scan, self.params.epsilon, distances)?;
            return self.apply_observations(obs);
        };
        let Scan { points, covariance } = scan;
        let tree = KdTree::new_owned(points);
        support.update_tree(
            &self.index,
            &tree,
            &covariance,
            &self.params,
            &mut self.beliefs,
        )
    }

    /// The scan and reference modes: checks `k` against a validated scan and picks the
    /// distances the mode sums.
    fn distances_for(&self, scan: &Scan) -> Result<Distances, DetectorError> {
        let k = self.params.k;
        if self.params.neighbourhood == Neighbourhood::Scan && k > scan.len() {
            return Err(DetectorError::KLargerThanScan {
                k,
                points: scan.len(),
            });
        }
        Ok(match self.params.neighbourhood {
            Neighbourhood::Reference => Distances::for_tail(self.params.tail),
            Neighbourhood::Scan | Neighbourhood::Support => Distances::Squared,
        })
    }

    fn apply_observations(&mut self, obs: Observations) -> Result<UpdateReport, DetectorError> {
        match self.table.clone() {
            Some(table) => self.update_reference_mode(&obs, &table),
            None => self.update_scan_mode(obs),
        }
    }

    /// SPEC 1.3 scan mode: one update per observed point, in scan order.
    fn update_scan_mode(&mut self, obs: Observations) -> Result<UpdateReport, DetectorError> {
        let n = obs.evidence.len();
        let c = self.params.smoothing;
        // The weights of every update, packed in one number each, in tree order (where the
        // likelihoods are computed) …
        let (tail, negligible) = (&self.tail, self.negligible);
        let steps: Vec<f64> =
            scan_neighbourhood_map(&obs.tree, &obs.evidence, self.params.k, |_, s0, s1| {
                pack_weights(scan_weights(tail, negligible, c, s0, s1))
            })?;
        // … put into scan order with the reference point each updates, each sent to its scan
        // index (the tree's points and boxes go first, its ids stay: at scanner scale the tree
        // is the largest thing held, and it would otherwise be held beside the evidence, the
        // steps and the steps in scan order; each place asked for `AHEAD` points before it is
        // written, as the places are in no order) …
        let Observations { tree, evidence } = obs;
        let ids = tree.into_ids();
        let mut in_order: Vec<(u32, f64)> = vec![(0, 0.0); n];
        for (t, ((&i, ev), &step)) in ids.iter().zip(&evidence).zip(&steps).enumerate() {
            if let Some(&ahead) = ids.get(t + AHEAD) {
                prefetch(&in_order[ahead as usize]);
            }
            in_order[i as usize] = (ev.nearest, step);
        }
        drop(evidence);
        drop(steps);
        drop(ids);
        // … and applied in scan order, on one thread (the reference points of a scan's updates
        // are in no order: split between threads by reference point, each thread read every
        // update and branched on each at random, and the 1M-point scan's updates took 10-15 ms
        // on two threads against 6-9 on one).
        let updated = if n * 8 >= self.beliefs.len() {
            let mut touched = vec![false; self.beliefs.len()];
            apply_in_order(&mut self.beliefs, &in_order, |m| touched[m] = true);
            ones(&touched)
        } else {
            let mut updated = Vec::with_capacity(n);
            apply_in_order(&mut self.beliefs, &in_order, |m| updated.push(m));
            updated.sort_unstable();
            updated.dedup();
            updated
        };
        Ok(UpdateReport {
            updated,
            updates: n,
        })
    }

    /// The seed code's reference mode: one update per reference point that received evidence,
    /// in ascending reference order, with the contributions summed in scan order.
    fn update_reference_mode(
        &mut self,
        obs: &Observations,
        table: &[u32],
    ) -> Result<UpdateReport, DetectorError> {
        let rank = obs.rank();
        let in_scan_order = rank.iter().map(|&j| obs.evidence[j as usize]);
        self.accumulate(table, in_scan_order);
        self.apply_accumulated()
    }

    /// The reference self-neighbour table (reference mode), `None` in scan mode.
    pub(crate) fn reference_table(&self) -> Option<Arc<[u32]>> {
        self.table.clone()
    }

    /// Reference mode: adds the evidence of some points, in scan order, to the per-reference sums.
    pub(crate) fn accumulate(
        &mut self,
        table: &[u32],
        in_scan_order: impl IntoIterator<Item = PointEvidence>,
    ) {
        self.accumulator
            .add(self.index.len(), table, self.params.k, in_scan_order);
    }

    /// Reference mode: forgets the sums of a scan that will not be applied.
    pub(crate) fn discard_accumulated(&mut self) {
        self.accumulator.clear();
    }

    /// Reference mode: one Bayes update per reference point that received evidence since the
    /// last application, ascending, from its summed evidence.
    pub(crate) fn apply_accumulated(&mut self) -> Result<UpdateReport, DetectorError> {
        let c = self.params.smoothing;
        let lls = self
            .accumulator
            .finish(self.params.dof_per_point, self.params.tail)?;
        let mut updated = Vec::with_capacity(lls.len());
        for (m, ll) in lls {
            self.beliefs[m] = bayes_update(self.beliefs[m], ll.ln_l0, ll.ln_l1, c);
            updated.push(m);
        }
        let updates = updated.len();
        Ok(UpdateReport { updated, updates })
    }

    /// `P(H1)` of every reference point, in reference order. Always in `[0, 1]`, never NaN.
    pub fn beliefs(&self) -> &[f64] {
        &self.beliefs
    }

    /// Support mode: the signed change of every reference point (reference order), the pooled
    /// offset of all scans so far along its normal (positive outward; 0 where no scan reached).
    /// `None` in the other modes.
    pub fn change(&self) -> Option<Vec<f64>> {
        self.support.as_ref().map(SupportState::change)
    }

    /// Support mode: what every reference point has gathered over all scans.
    pub fn pooled_offsets(&self) -> Option<&[PooledOffset]> {
        self.support.as_ref().map(SupportState::pooled)
    }

    /// Support mode: how the last scan's support was sized.
    pub fn support_sizing(&self) -> Option<SupportSizing> {
        self.support.as_ref().and_then(SupportState::last_sizing)
    }

    /// The beliefs, taken out of the detector (no copy).
    pub fn into_beliefs(self) -> Vec<f64> {
        self.beliefs
    }

    /// The entropy (nats) of every reference point's belief.
    ///
    /// Every point no scan reached still holds its prior, to the bit, and with one prior for
    /// all (the usual case) those are often a large part of a large model: a belief that equals
    /// the last belief seen twice in a row takes that one's entropy instead of two logarithms
    /// again (the same number: 1M beliefs, 41 % of them one prior, in 24 ms instead of 31 on
    /// one thread).
    pub fn entropies(&self) -> Vec<f64> {
        let mut h = vec![0.0; self.beliefs.len()];
        for_each_chunk(&mut h, 1 << 14, |start, chunk| {
            // (NaN's bits: never a belief's)
            let (mut kept, mut kept_h, mut last) = (u64::MAX, 0.0, u64::MAX);
            for (off, e) in chunk.iter_mut().enumerate() {
                let b = self.beliefs[start + off];
                let bits = b.to_bits();
                if bits == kept {
                    *e = kept_h;
                    continue;
                }
                *e = point_entropy(b);
                if bits == last {
                    (kept, kept_h) = (bits, *e);
                }
                last = bits;
            }
        });
        h
    }

    pub fn params(&self) -> &DetectorParams {
        &self.params
    }

    pub fn index(&self) -> &Arc<ReferenceIndex> {
        &self.index
    }

    /// Replaces the beliefs (e.g. to start a new trial on the same reference), with the checks
    /// of [`Detector::new`].
    pub fn reset(&mut self, priors: Vec<f64>) -> Result<(), DetectorError> {
        if priors.len() != self.index.len() {
            return Err(DetectorError::PriorCount {
                priors: priors.len(),
                points: self.index.len(),
            });
        }
        for (i, &b) in priors.iter().enumerate() {
            validate_prior(i, b)?;
        }
        self.beliefs = priors;
        if let Some(support) = self.support.as_mut() {
            support.reset();
        }
        Ok(())
    }
}

/// Applies the updates `(reference point, packed weights)` to `beliefs` in the order given,
/// telling `mark` each reference point updated. Each belief is asked for [`AHEAD`] updates
/// before it is needed: they are read at random.
fn apply_in_order(beliefs: &mut [f64], updates: &[(u32, f64)], mut mark: impl FnMut(usize)) {
    for (i, &(m, w)) in updates.iter().enumerate() {
        if let Some(&(ahead, _)) = updates.get(i + AHEAD) {
            prefetch(&beliefs[ahead as usize]);
        }
        let m = m as usize;
        beliefs[m] = apply_weights(beliefs[m], unpack_weights(w));
        mark(m);
    }
}

/// The indices of the `true`s of `flags`, ascending. Written without a branch on each flag
/// (every index is stored, the count moves on only past a `true`): the flags of a scan's
/// updates are in no order, and a branch on each missed about every other time (1M flags: 1.5
/// ms instead of 6).
fn ones(flags: &[bool]) -> Vec<usize> {
    let count = flags.iter().filter(|&&f| f).count();
    let mut out = vec![0; count + 1];
    let mut k = 0;
    for (m, &f) in flags.iter().enumerate() {
        out[k] = m;
        k += f as usize;
    }
    out.truncate(count);
    out
}

/// The update weights of one scan-mode neighbourhood from its sums `Σ D0`, `Σ D1`: with a
/// smoothing `c > 0` from the tail's probabilities themselves (0 from `negligible` on, where
/// `c` absorbs them to the bit), with `c = 0` from their logarithms, so that two astronomically
/// small likelihoods still compare.
#[inline]
fn scan_weights(
    tail: &ChiSquareTail,
    negligible: f64,
    c: f64,
    s0: f64,
    s1: f64,
) -> Option<(f64, f64)> {
    if c > 0.0 {
        let l = |s: f64| if s >= negligible { 0.0 } else { tail.sf(s) };
        update_weights_linear(l(s0), l(s1), c)
    } else {
        update_weights(tail.ln_sf(s0), tail.ln_sf(s1), 0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ones_lists_the_true_flags_in_order() {
        assert_eq!(ones(&[]), Vec::<usize>::new());
        assert_eq!(ones(&[false; 5]), Vec::<usize>::new());
        assert_eq!(ones(&[true; 3]), vec![0, 1, 2]);
        assert_eq!(
            ones(&[true, false, true, true, false, true]),
            vec![0, 2, 3, 5]
        );
        let flags: Vec<bool> = (0..1000).map(|i| (i * 7919) % 13 < 5).collect();
        let want: Vec<usize> = (0..1000).filter(|&i| flags[i]).collect();
        assert_eq!(ones(&flags), want);
    }

    #[test]
    fn entropies_are_each_beliefs_own() {
        // runs of one prior, alternations, repeats of other values, 0 and 1
        let priors: Vec<f64> = (0..5000)
            .map(|i| match i % 11 {
                0..=3 => 0.25,
                4 | 6 => 0.5,
                5 => (i as f64 + 0.5) / 5000.0,
                7 => 0.0,
                8 => 1.0,
                _ => 0.25 + (i % 3) as f64 * 0.125,
            })
            .collect();
        let n = priors.len();
        let model = super::super::ReferenceModel {
            points: (0..n).map(|i| [i as f64, 0.0, 0.0]).collect(),
            normals: vec![[0.0, 0.0, 1.0]; n],
        };
        let index = Arc::new(ReferenceIndex::new(model).unwrap());
        let det = Detector::new(index, priors.clone(), DetectorParams::default()).unwrap();
        let h = det.entropies();
        for (m, (&b, &e)) in priors.iter().zip(&h).enumerate() {
            assert_eq!(
                e.to_bits(),
                point_entropy(b).to_bits(),
                "point {m} belief {b}"
            );
        }
        assert_eq!(h[0], point_entropy(0.25));
        assert!(h[0] > 0.5 && h[7] == 0.0 && h[8] == 0.0);
    }

    #[test]
    fn updates_apply_in_the_order_given() {
        let first = Some((0.25, 1.0));
        let second = Some((1.0, 0.5));
        let updates = [
            (1, pack_weights(first)),
            (1, pack_weights(second)),
            (2, pack_weights(None)),
        ];
        let mut beliefs = vec![0.5; 3];
        let mut marked = Vec::new();
        apply_in_order(&mut beliefs, &updates, |m| marked.push(m));
        assert_eq!(marked, vec![1, 1, 2]);
        // 0.5 -> 0.5 / (0.5 + 0.25 * 0.5) = 0.8 -> 0.4 / (0.4 + 0.2) = 2/3
        assert_eq!(apply_weights(0.5, first), 0.8);
        assert!((beliefs[1] - 2.0 / 3.0).abs() < 1e-15, "{}", beliefs[1]);
        assert_eq!(beliefs[0], 0.5);
        assert_eq!(beliefs[2], 0.5);
    }
}
