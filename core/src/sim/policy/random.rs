//! `random`: a uniformly random out-neighbour; the robot never stays (SPEC 3.3), unless the
//! scenario's `planner.stay` lets it pick the current region too (the seed code).

use super::{Choice, Policy, PolicyError, PolicyView};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;

/// Uniform over the out-neighbours of the current region.
#[derive(Clone, Copy, Debug, Default)]
pub struct RandomPolicy;

impl Policy for RandomPolicy {
    fn label(&self) -> String {
        "random".into()
    }

    fn choose(
        &mut self,
        view: &PolicyView<'_>,
        rng: &mut ChaCha8Rng,
    ) -> Result<Choice, PolicyError> {
        let out = view.candidates();
        if out.is_empty() {
            return Err(PolicyError(format!(
                "region {} has no out-neighbours",
                view.current
            )));
        }
        Ok(Choice {
            next: out[rng.random_range(0..out.len())],
            plan: None,
        })
    }
}
