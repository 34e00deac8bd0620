//! Policies: how the robot picks its next region. One trait, one file per policy.
//!
//! A policy sees a [`PolicyView`] after each observation (where the robot is, the graph, what each
//! region knows) and returns a [`Choice`]: the next region (an out-neighbour, or the current region
//! where the graph has self-loops) and, for planners, what it planned. A policy is built fresh for
//! every trial ([`PolicySpec::build`]) and gets its RNG from the trial seed, so trials are independent
//! and reproducible.
//!
//! Adding a policy: write `policy/NAME.rs` with a type implementing [`Policy`], add a variant to
//! [`PolicySpec`] (its name, label and `build`).

mod ergodic;
mod greedy;
mod random;
mod scale;
#[cfg(test)]
mod tests;

pub use ergodic::{ErgodicOptions, ErgodicPolicy, MethodName, Planner, history_target};
pub use greedy::GreedyPolicy;
pub use random::RandomPolicy;

use super::backend::RegionGraph;
use super::error::ScenarioError;
use super::planning::PlannerSpec;
use nalgebra::DMatrix;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// What a policy sees when it chooses.
pub struct PolicyView<'a> {
    pub graph: &'a RegionGraph,
    /// Where the robot is (it has just observed this region).
    pub current: usize,
    /// Moves made so far (0 before the first move).
    pub moves_made: usize,
    /// Moves in the whole trial.
    pub moves_total: usize,
    /// Region entropy `h_i` (nats; max over the region's points).
    pub region_entropy: &'a [f64],
    /// The planning weight of each region ([`PlannerSpec::region_weight`]; SPEC: `h_i`): greedy's
    /// score and what the ergodic target is made of.
    pub region_weight: &'a [f64],
    /// How the planners read the beliefs (target floor, whether random and greedy may stay).
    pub planner: PlannerSpec,
    /// Region anomaly probability (max belief over the region's points).
    pub region_probability: &'a [f64],
    /// Observations of each region so far.
    pub visits: &'a [usize],
}

impl PolicyView<'_> {
    /// The regions `random` and `greedy` choose among: the out-neighbours, and the current region
    /// too when [`PlannerSpec::stay`] is on and the graph has self-loops (ascending).
    pub fn candidates(&self) -> Vec<usize> {
        let mut out = self.graph.out_neighbours(self.current).to_vec();
        if self.planner.stay && self.graph.self_loops() {
            out.push(self.current);
            out.sort_unstable();
        }
        out
    }
}

/// What a planner planned when it chose (recorded in episodes).
#[derive(Clone, Debug, PartialEq)]
pub struct PlanRecord {
    /// The target visit distribution `w`.
    pub target_w: Vec<f64>,
    /// The chain `P` (column-stochastic) when the plan came from one, on graphs of up to
    /// [`crate::sequencer::sparse::FIRST_ORDER_CROSSOVER`] regions.
    pub chain: Option<DMatrix<f64>>,
    /// The chain by compressed columns on larger graphs (shared, not copied, from move to move).
    pub sparse_chain: Option<std::sync::Arc<crate::sequencer::sparse::SparseChain>>,
    /// SLEM of the chain, when known.
    pub slem: Option<f64>,
    /// The planned sequence; `sequence[0]` is the current region.
    pub sequence: Vec<usize>,
    /// TV distance of `sequence` to `target_w`.
    pub tv: f64,
    /// Every region was known (zero entropy): the planner fell back (see the policy's docs).
    pub all_known: bool,
    /// Whether this step designed a new chain/plan (false: it followed or reused an earlier one).
    pub replanned: bool,
}

/// A policy's decision.
#[derive(Clone, Debug, PartialEq)]
pub struct Choice {
    pub next: usize,
    pub plan: Option<PlanRecord>,
}

/// A policy that could not choose (its planner failed).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct PolicyError(pub String);

/// Counters a policy keeps over one trial (for the study's diagnostics).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct PolicyStats {
    /// Chains designed (SDP solves for the SDP methods).
    pub chain_designs: usize,
    /// Times a chain was reused because the target `w` had not changed.
    pub chain_reuses: usize,
    /// Chain designs that failed and were replaced by the fallback method's chain.
    pub chain_fallbacks: usize,
    /// Designs whose chain was reducible (the upper bound's optimum can be) and was mixed with
    /// Metropolis-Hastings's ([`crate::sequencer::sparse::CONNECTING_SHARE`]), on any graph.
    #[serde(default)]
    pub chains_mixed: usize,
    /// Designs on a small graph (the dense solver's) whose chain was still reducible after the
    /// mixing: Metropolis-Hastings's own chain is, where the openings both ways do not join every
    /// region. Used as they are: such a walk stays in part of the graph.
    #[serde(default)]
    pub chains_reducible: usize,
    /// Plans made (rollout searches or exact searches).
    pub plans: usize,
    /// Times every region was known and the fallback was used.
    pub all_known: usize,
}

/// A way of choosing the next region.
pub trait Policy: Send {
    /// The policy's label (also names its RNG stream): `random`, `greedy`, `ergodic-mub`, ...
    fn label(&self) -> String;
    /// The next region after an observation.
    fn choose(
        &mut self,
        view: &PolicyView<'_>,
        rng: &mut ChaCha8Rng,
    ) -> Result<Choice, PolicyError>;
    /// Counters over the trial so far.
    fn stats(&self) -> PolicyStats {
        PolicyStats::default()
    }
}

/// A borrowed policy is a policy ([`run_trial`](super::trial::run_trial) lends its policy to a
/// [`TrialRun`](super::trial::TrialRun) this way).
impl<P: Policy + ?Sized> Policy for &mut P {
    fn label(&self) -> String {
        (**self).label()
    }

    fn choose(
        &mut self,
        view: &PolicyView<'_>,
        rng: &mut ChaCha8Rng,
    ) -> Result<Choice, PolicyError> {
        (**self).choose(view, rng)
    }

    fn stats(&self) -> PolicyStats {
        (**self).stats()
    }
}

/// The policies a study can run, with their parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "policy", rename_all = "kebab-case", deny_unknown_fields)]
pub enum PolicySpec {
    /// Uniform over out-neighbours, never staying (SPEC 3.3).
    Random,
    /// The out-neighbour of highest region entropy, ties uniformly at random (SPEC 3.3).
    Greedy,
    /// Entropy-ergodic: chain design + rollouts (SPEC 2.4 and 3.3).
    Ergodic(ErgodicOptions),
    /// Entropy-ergodic with the sequencer's exact TV-optimal search instead of a chain and rollouts.
    ErgodicExact(ErgodicOptions),
    /// Entropy-ergodic as the seed authors' code runs it: no rollouts, the next region drawn from the
    /// designed chain's column of the current region, the chain redesigned every `horizon` moves.
    ErgodicChain(ErgodicOptions),
}

/// The names `--policy` accepts (besides `all` and `paper`); the `-memory` variants are the ergodic
/// policies with [`ErgodicOptions::memory`] on.
pub const POLICY_NAMES: [&str; 7] = [
    "random",
    "greedy",
    "ergodic",
    "ergodic-exact",
    "ergodic-memory",
    "ergodic-exact-memory",
    "ergodic-chain",
];

fn memory_suffix(o: &ErgodicOptions) -> &'static str {
    if o.memory { "-memory" } else { "" }
}

fn memory_title(o: &ErgodicOptions) -> &'static str {
    if o.memory { ", with visit memory" } else { "" }
}

impl PolicySpec {
    /// The label: `random`, `greedy`, `ergodic-<method>` or `ergodic-exact`.
    pub fn label(&self) -> String {
        match self {
            PolicySpec::Random => "random".into(),
            PolicySpec::Greedy => "greedy".into(),
            PolicySpec::Ergodic(o) => format!("ergodic-{}{}", o.method.name(), memory_suffix(o)),
            PolicySpec::ErgodicExact(o) => format!("ergodic-exact{}", memory_suffix(o)),
            PolicySpec::ErgodicChain(o) => format!("ergodic-chain-{}", o.method.name()),
        }
    }

    /// A longer name for tables and plots.
    pub fn title(&self) -> String {
        match self {
            PolicySpec::Random => "Random".into(),
            PolicySpec::Greedy => "Maximum entropy (greedy)".into(),
            PolicySpec::Ergodic(o) => format!(
                "Entropy ergodic ({}, K = {}, M = {}){}",
                o.method.name().to_uppercase(),
                o.horizon,
                o.rollouts,
                memory_title(o)
            ),
            PolicySpec::ErgodicExact(o) => {
                format!(
                    "Entropy ergodic, exact TV search (K = {}){}",
                    o.horizon,
                    memory_title(o)
                )
            }
            PolicySpec::ErgodicChain(o) => format!(
                "Entropy ergodic, sampling the chain ({}, redesigned every {} moves)",
                o.method.name().to_uppercase(),
                o.horizon
            ),
        }
    }

    /// The paper's figures for this policy on the paper's tank: (anomalous, all) of tables I and II
    /// (for the ergodic policy only with the paper's parameters: MUB, K = 10, M = 1000, replanning
    /// every move).
    pub fn paper_figures(&self) -> Option<(f64, f64)> {
        match self {
            PolicySpec::Random => Some((0.396, 0.532)),
            PolicySpec::Greedy => Some((0.569, 0.622)),
            PolicySpec::Ergodic(o) => {
                let d = ErgodicOptions::default();
                let papers = o.method == MethodName::Mub
                    && !o.memory
                    && (o.horizon, o.rollouts, o.replan_every)
                        == (d.horizon, d.rollouts, d.replan_every)
                    && o.w_min == d.w_min;
                papers.then_some((0.355, 0.525))
            }
            _ => None,
        }
    }

    /// Parses `--policy`: `all` (every policy), `paper` (random, greedy, ergodic) or a comma-separated
    /// list of [`POLICY_NAMES`], each optionally with `:METHOD` (e.g. `ergodic-chain:demc`) for its
    /// own chain design. Ergodic policies take `options`.
    pub fn parse_list(
        text: &str,
        options: &ErgodicOptions,
    ) -> Result<Vec<PolicySpec>, ScenarioError> {
        let mut out = Vec::new();
        for name in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            match name {
                "all" => {
                    for n in &POLICY_NAMES[..4] {
                        out.push(Self::named(n, options).unwrap_or(PolicySpec::Random));
                    }
                }
                "paper" => {
                    for n in ["random", "greedy", "ergodic"] {
                        out.push(Self::named(n, options).unwrap_or(PolicySpec::Random));
                    }
                }
                other => {
                    // `NAME:METHOD` gives one ergodic policy its own chain design.
                    let (base, method) = match other.split_once(':') {
                        Some((b, m)) => {
                            let method = MethodName::parse(m).ok_or_else(|| {
                                ScenarioError::invalid(
                                    "command line",
                                    "--policy",
                                    format!(
                                        "{other:?}: unknown chain method {m:?} (expected mh, fmrmc, ub, mub or demc)"
                                    ),
                                )
                            })?;
                            (b, Some(method))
                        }
                        None => (other, None),
                    };
                    let with_method = ErgodicOptions {
                        method: method.unwrap_or(options.method),
                        ..options.clone()
                    };
                    out.push(Self::named(base, &with_method).ok_or_else(|| {
                        ScenarioError::invalid(
                            "command line",
                            "--policy",
                            format!(
                                "unknown policy {other:?} (expected all, paper or one of {}, optionally with :METHOD)",
                                POLICY_NAMES.join(", ")
                            ),
                        )
                    })?)
                }
            }
        }
        if out.is_empty() {
            return Err(ScenarioError::invalid(
                "command line",
                "--policy",
                "no policy given",
            ));
        }
        let mut seen = Vec::new();
        out.retain(|p| {
            let l = p.label();
            let fresh = !seen.contains(&l);
            seen.push(l);
            fresh
        });
        Ok(out)
    }

    fn named(name: &str, options: &ErgodicOptions) -> Option<PolicySpec> {
        Some(match name {
            "random" => PolicySpec::Random,
            "greedy" | "max-entropy" => PolicySpec::Greedy,
            "ergodic" => PolicySpec::Ergodic(options.clone()),
            "ergodic-exact" => PolicySpec::ErgodicExact(options.clone()),
            "ergodic-memory" => PolicySpec::Ergodic(ErgodicOptions {
                memory: true,
                ..options.clone()
            }),
            "ergodic-exact-memory" => PolicySpec::ErgodicExact(ErgodicOptions {
                memory: true,
                ..options.clone()
            }),
            "ergodic-chain" => PolicySpec::ErgodicChain(ErgodicOptions {
                memory: false,
                ..options.clone()
            }),
            _ => return None,
        })
    }

    /// Checks the parameters against a scenario of `regions` regions; the error names the field.
    pub fn check(&self, regions: usize) -> Result<(), ScenarioError> {
        match self {
            PolicySpec::Random | PolicySpec::Greedy => Ok(()),
            PolicySpec::Ergodic(o) => o.check(regions, true),
            PolicySpec::ErgodicExact(o) | PolicySpec::ErgodicChain(o) => o.check(regions, false),
        }
    }

    /// Checks that the policy's chain design has a solver for `graph`'s size (see [`scale`]): the
    /// error names the policy, the design and the size.
    pub fn check_graph(&self, graph: &RegionGraph) -> Result<(), ScenarioError> {
        match self {
            PolicySpec::Ergodic(o) | PolicySpec::ErgodicChain(o) => {
                scale::check_scale(&self.label(), o.method, o.fallback, graph)
            }
            _ => Ok(()),
        }
    }

    /// A fresh policy for one trial.
    pub fn build(&self) -> Box<dyn Policy> {
        match self {
            PolicySpec::Random => Box::new(RandomPolicy),
            PolicySpec::Greedy => Box::new(GreedyPolicy),
            PolicySpec::Ergodic(o) => Box::new(ErgodicPolicy::new(o.clone(), Planner::Rollouts)),
            PolicySpec::ErgodicExact(o) => Box::new(ErgodicPolicy::new(o.clone(), Planner::Exact)),
            PolicySpec::ErgodicChain(o) => Box::new(ErgodicPolicy::new(o.clone(), Planner::Chain)),
        }
    }
}
