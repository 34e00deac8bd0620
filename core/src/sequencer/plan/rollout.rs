//! Seeded rollouts of a chain (SPEC 2.4; the paper calls it Monte Carlo tree search).

use super::{Plan, tv_distance};
use crate::sequencer::walk::ColumnSampler;
use nalgebra::DMatrix;
use rand::{Rng, RngExt};

/// Samples `rollouts` walks of `horizon` regions from `p` starting at `from` (`sequence[0] = from`)
/// and returns the one with the least TV distance to `w` (ties: the first sampled). `horizon` and
/// `rollouts` below 1 count as 1. Each step draws one uniform number per move from `rng`, so the
/// same seed gives the same plan.
///
/// `p` is column-stochastic (`p[(i, j)]`: from `j` to `i`), as [`crate::sequencer::design_chain`]
/// returns it; negative entries count as 0, each column is used in proportion to its entries, and a
/// column without positive entries keeps the walk where it is.
///
/// # Panics
/// If `p` is not square or `from` is not a region of it.
pub fn rollout_plan(
    p: &DMatrix<f64>,
    w: &[f64],
    from: usize,
    horizon: usize,
    rollouts: usize,
    rng: &mut impl Rng,
) -> Plan {
    let n = p.nrows();
    assert!(p.is_square(), "rollout_plan: P must be square");
    assert!(from < n, "rollout_plan: region {from} outside 0..{n}");
    let columns = ColumnSampler::new(p);
    best_rollout(&columns, w, from, horizon, rollouts, rng, |s| {
        tv_distance(s, w)
    })
}

/// [`rollout_plan`] for a sparse chain (1,000+ regions): the same walks for the same stream (one
/// uniform number per move, the column's positive entries in row order), and the TV of each
/// rollout in time linear in the horizon, `½(Σ_visited |c_i/K − w_i| + Σ_i |w_i| − Σ_visited |w_i|)`
/// with `Σ_i |w_i|` summed once (equal to [`tv_distance`] up to round-off, so a near-tie can break
/// the other way; `w` may have negative entries, as a plan scored with visit memory has).
///
/// # Panics
/// If `from` is not a region of `p` or `w` has fewer entries than `p` has regions.
pub fn rollout_plan_sparse(
    p: &crate::sequencer::sparse::SparseChain,
    w: &[f64],
    from: usize,
    horizon: usize,
    rollouts: usize,
    rng: &mut impl Rng,
) -> Plan {
    let n = p.len();
    assert!(
        from < n,
        "rollout_plan_sparse: region {from} outside 0..{n}"
    );
    assert!(
        w.len() >= n,
        "rollout_plan_sparse: {} weights for {n} regions",
        w.len()
    );
    let columns = ColumnSampler::from_sparse(p);
    let mut counts = vec![0usize; n];
    let total: f64 = w.iter().map(|x| x.abs()).sum();
    best_rollout(&columns, w, from, horizon, rollouts, rng, |s| {
        short_tv(s, w, total, &mut counts)
    })
}

/// The walk of least `tv` among `rollouts` walks of `horizon` regions from `from` (ties: the
/// first sampled), one uniform number per move; `horizon` and `rollouts` below 1 count as 1.
fn best_rollout(
    columns: &ColumnSampler,
    w: &[f64],
    from: usize,
    horizon: usize,
    rollouts: usize,
    rng: &mut impl Rng,
    mut tv: impl FnMut(&[usize]) -> f64,
) -> Plan {
    let horizon = horizon.max(1);
    let mut best: Option<Plan> = None;
    let mut sequence = Vec::with_capacity(horizon);
    for _ in 0..rollouts.max(1) {
        sequence.clear();
        sequence.push(from);
        let mut cur = from;
        for _ in 1..horizon {
            let u: f64 = rng.random();
            cur = columns.step(cur, u);
            sequence.push(cur);
        }
        let tv = tv(&sequence);
        if best.as_ref().is_none_or(|b| tv < b.tv) {
            best = Some(Plan {
                sequence: sequence.clone(),
                tv,
            });
        }
    }
    best.unwrap_or(Plan {
        sequence: vec![from],
        tv: tv_distance(&[from], w),
    })
}

/// The TV of a walk over its visited regions only, `total` being `Σ_i |w_i|`; `counts` is zero on
/// entry and on return.
fn short_tv(sequence: &[usize], w: &[f64], total: f64, counts: &mut [usize]) -> f64 {
    let k = sequence.len() as f64;
    for &r in sequence {
        counts[r] += 1;
    }
    let (mut inside, mut mass) = (0.0, 0.0);
    for &r in sequence {
        if counts[r] > 0 {
            inside += (counts[r] as f64 / k - w[r]).abs();
            mass += w[r].abs();
            counts[r] = 0;
        }
    }
    0.5 * (inside + (total - mass).max(0.0))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn deterministic_walks_on_the_support() {
        // 0 <-> 1 <-> 2 path chain.
        let p = DMatrix::from_row_slice(3, 3, &[0.5, 0.25, 0.0, 0.5, 0.5, 0.5, 0.0, 0.25, 0.5]);
        let w = [0.25, 0.5, 0.25];
        let a = rollout_plan(&p, &w, 0, 8, 50, &mut ChaCha8Rng::seed_from_u64(3));
        let b = rollout_plan(&p, &w, 0, 8, 50, &mut ChaCha8Rng::seed_from_u64(3));
        assert_eq!(a, b);
        assert_eq!(a.sequence.len(), 8);
        assert_eq!(a.sequence[0], 0);
        for s in a.sequence.windows(2) {
            assert!(p[(s[1], s[0])] > 0.0, "move {} -> {} not in P", s[0], s[1]);
        }
        assert!((a.tv - tv_distance(&a.sequence, &w)).abs() < 1e-15);
        // More rollouts never do worse with the same stream prefix.
        let many = rollout_plan(&p, &w, 0, 8, 500, &mut ChaCha8Rng::seed_from_u64(3));
        assert!(many.tv <= a.tv);
    }

    #[test]
    fn sparse_rollouts_walk_as_the_dense_ones() {
        let p = DMatrix::from_row_slice(3, 3, &[0.5, 0.25, 0.0, 0.5, 0.5, 0.5, 0.0, 0.25, 0.5]);
        let w = [0.25, 0.5, 0.25];
        let sparse = crate::sequencer::sparse::SparseChain::from_dense(&p);
        for seed in 0..5 {
            let a = rollout_plan(&p, &w, 1, 9, 40, &mut ChaCha8Rng::seed_from_u64(seed));
            let b =
                rollout_plan_sparse(&sparse, &w, 1, 9, 40, &mut ChaCha8Rng::seed_from_u64(seed));
            assert_eq!(a.sequence, b.sequence);
            assert!((a.tv - b.tv).abs() < 1e-15);
        }
        let mut counts = vec![0; 3];
        assert!((short_tv(&[0, 0, 0, 1], &w, 1.0, &mut counts) - 0.5).abs() < 1e-15);
        assert_eq!(counts, vec![0, 0, 0]);
        // A target with a negative entry (visit memory): ½(|¾ − 1.2| + |¼ − 0| + |0 + 0.2|).
        let signed = [1.2, 0.0, -0.2];
        let tv = short_tv(&[0, 0, 0, 1], &signed, 1.4, &mut counts);
        assert!((tv - tv_distance(&[0, 0, 0, 1], &signed)).abs() < 1e-15);
        assert!((tv - 0.45).abs() < 1e-15, "{tv}");
    }

    #[test]
    fn degenerate_arguments() {
        let p = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 1.0, 0.0]);
        let plan = rollout_plan(&p, &[0.5, 0.5], 1, 0, 0, &mut ChaCha8Rng::seed_from_u64(1));
        assert_eq!(plan.sequence, vec![1]);
        let plan = rollout_plan(&p, &[0.5, 0.5], 0, 4, 1, &mut ChaCha8Rng::seed_from_u64(1));
        assert_eq!(plan.sequence, vec![0, 1, 0, 1]);
        assert_eq!(plan.tv, 0.0);
        // A zero column keeps the walk in place.
        let stuck = DMatrix::from_row_slice(2, 2, &[0.0, 0.0, 1.0, 0.0]);
        let plan = rollout_plan(
            &stuck,
            &[0.5, 0.5],
            0,
            3,
            1,
            &mut ChaCha8Rng::seed_from_u64(1),
        );
        assert_eq!(plan.sequence, vec![0, 1, 1]);
    }
}
