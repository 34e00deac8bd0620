//! `greedy` (maximum entropy): the out-neighbour whose region entropy is highest; exact ties are
//! broken uniformly at random; the robot never stays (SPEC 3.3). The score is the region's planning
//! weight (SPEC: its entropy; the scenario's `planner.region_weight`), and with `planner.stay` the
//! current region is a candidate too (the seed code).

use super::{Choice, Policy, PolicyError, PolicyView};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;

/// The out-neighbour of maximum region entropy.
#[derive(Clone, Copy, Debug, Default)]
pub struct GreedyPolicy;

impl Policy for GreedyPolicy {
    fn label(&self) -> String {
        "greedy".into()
    }

    fn choose(
        &mut self,
        view: &PolicyView<'_>,
        rng: &mut ChaCha8Rng,
    ) -> Result<Choice, PolicyError> {
        let out = view.candidates();
        let best = out
            .iter()
            .map(|&j| view.region_weight[j])
            .fold(f64::NEG_INFINITY, f64::max);
        let ties: Vec<usize> = out
            .iter()
            .copied()
            .filter(|&j| view.region_weight[j] == best)
            .collect();
        if ties.is_empty() {
            return Err(PolicyError(format!(
                "region {} has no out-neighbours",
                view.current
            )));
        }
        let next = if ties.len() == 1 {
            ties[0]
        } else {
            ties[rng.random_range(0..ties.len())]
        };
        Ok(Choice { next, plan: None })
    }
}
