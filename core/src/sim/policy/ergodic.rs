//! `ergodic` and `ergodic-exact`: the paper's entropy-ergodic traversal (SPEC 2.4 and 3.3).
//!
//! At each (re)planning step the target is `w = target_distribution(h, w_min)` from the region
//! entropies `h`. `ergodic` designs a chain with `P w = w` on the graph (any chain method; default the
//! paper's modified upper bound), samples `rollouts` sequences of length `horizon` from the current
//! region and keeps the one closest to `w` in TV distance; `ergodic-exact` asks the sequencer for the
//! exact TV-optimal sequence of that length instead (no chain at all), which shows whether the chain or
//! the target is what helps. The robot moves to the plan's second element and replans after
//! `replan_every` moves (SPEC: 1).
//!
//! When every region is known (all entropies zero) there is nothing to learn: the planner says so
//! (`all_known` in the plan record) and the policy keeps patrolling with the uniform target
//! `w = 1/n` (**[choice]**), so the study still makes its moves.
//!
//! With `reuse_chain` (default on) a chain is designed only when `w` differs from the last one
//! designed (bit for bit); the chain design is deterministic, so this gives the same numbers as
//! designing it every time, and most steps of the paper's study leave `w` unchanged.
//!
//! With `memory` (an extension, off by default; not in the paper or SPEC) a plan is scored by the TV
//! distance of the whole trial's visits (those made so far plus the plan's) to `w`, instead of the
//! plan's own: the receding horizon then no longer forgets where the robot has been (see
//! [`history_target`]). The chain is still designed for `w`.
//!
//! A chain design can fail (an SDP solver that stops without an accurate answer). The policy then
//! designs the `fallback` method's chain for the same `w` (**[choice]**: Metropolis-Hastings, closed
//! form, same stationary distribution, slower mixing) and counts it in [`PolicyStats::chain_fallbacks`],
//! which the study reports; with `fallback: None` the trial fails with the solver's message.
//!
//! On graphs above [`crate::sequencer::sparse::FIRST_ORDER_CROSSOVER`] regions the chain is sparse
//! and designed as `--solver auto` designs it (see [`super::scale`]); the rollouts then walk its
//! compressed columns ([`rollout_plan_sparse`]) and the plan records share it instead of copying
//! `n × n` numbers a move.
//!
//! **[choice]** There a redesign starts from the policy's previous design of the trial (same
//! graph, same method): its variables projected onto the new target's chains and its Ritz vectors,
//! with a quarter of the first-order solver's evaluations
//! ([`crate::sequencer::sparse::design_sparse_warm`]; the first design of a trial, and one after a
//! fallback to another method, start cold). Consecutive targets differ in a few regions' entropies,
//! so the previous optimum is near the new one and most of a cold solve's evaluations only walk back
//! to it from Metropolis-Hastings. The chain is still checked and never worse than MH's by the
//! design's objective. A trial's designs then depend on its earlier ones, but only on them: the
//! policy is built afresh for every trial, so a trial's numbers are the same on any thread count and
//! in any order of trials. With `reuse_chain` off a repeated `w` is redesigned from the last
//! design, so the chain can differ from the reused one.

use super::super::backend::{
    ChainMethod, DesignOptions, design_chain, exact_plan, rollout_plan, tv_distance,
};
use super::scale::{design_large, is_large};
use super::{Choice, PlanRecord, Policy, PolicyError, PolicyStats, PolicyView};
use crate::sequencer::plan::{Plan, rollout_plan_sparse};
use crate::sequencer::sparse::{CONNECTING_SHARE, SparseChain, WarmStart};
use crate::sequencer::{Chain, ChainError};
use crate::sim::error::ScenarioError;
use nalgebra::DMatrix;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// A chain design method by its command-line name.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MethodName {
    /// Metropolis-Hastings.
    Mh,
    /// Fastest mixing reversible chain.
    Fmrmc,
    /// Upper bound.
    Ub,
    /// Modified upper bound (the paper's).
    #[default]
    Mub,
    /// Time-discounted ergodic chain (the authors' follow-up and code).
    Demc,
}

impl MethodName {
    pub fn name(self) -> &'static str {
        match self {
            MethodName::Mh => "mh",
            MethodName::Fmrmc => "fmrmc",
            MethodName::Ub => "ub",
            MethodName::Mub => "mub",
            MethodName::Demc => "demc",
        }
    }

    pub fn parse(text: &str) -> Option<Self> {
        Some(match text {
            "mh" => MethodName::Mh,
            "fmrmc" => MethodName::Fmrmc,
            "ub" => MethodName::Ub,
            "mub" => MethodName::Mub,
            "demc" => MethodName::Demc,
            _ => return None,
        })
    }

    pub fn method(self) -> ChainMethod {
        match self {
            MethodName::Mh => ChainMethod::MetropolisHastings,
            MethodName::Fmrmc => ChainMethod::Fmrmc,
            MethodName::Ub => ChainMethod::UpperBound,
            MethodName::Mub => ChainMethod::ModifiedUpperBound,
            MethodName::Demc => ChainMethod::DiscountedErgodic,
        }
    }
}

/// Parameters of the ergodic policies.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ErgodicOptions {
    /// Chain design method (`ergodic` only).
    #[serde(default)]
    pub method: MethodName,
    /// Plan length `K`, the current region included (SPEC: 10).
    #[serde(default = "default_horizon")]
    pub horizon: usize,
    /// Rollouts `M` per plan (`ergodic` only; SPEC: 1000).
    #[serde(default = "default_rollouts")]
    pub rollouts: usize,
    /// Moves between replans (SPEC: 1).
    #[serde(default = "one")]
    pub replan_every: usize,
    /// Floor of the target distribution before normalising (SPEC 1.5: 1e-3).
    #[serde(default = "default_w_min")]
    pub w_min: f64,
    /// Design a new chain only when `w` changed (same numbers, fewer solves).
    #[serde(default = "yes")]
    pub reuse_chain: bool,
    /// When the chain design fails (a solver that stops inaccurate), design this one instead
    /// (**[choice]**: Metropolis-Hastings, closed form) and count it; `None`: the trial fails.
    #[serde(default = "default_fallback")]
    pub fallback: Option<MethodName>,
    /// Score plans by the visit frequencies of the whole trial so far plus the plan, instead of the
    /// plan alone (an extension, not the paper's: see the module docs). Default off.
    #[serde(default)]
    pub memory: bool,
}

fn default_fallback() -> Option<MethodName> {
    Some(MethodName::Mh)
}

fn default_horizon() -> usize {
    10
}
fn default_rollouts() -> usize {
    1000
}
fn one() -> usize {
    1
}
fn default_w_min() -> f64 {
    1e-3
}
fn yes() -> bool {
    true
}

impl Default for ErgodicOptions {
    fn default() -> Self {
        Self {
            method: MethodName::Mub,
            horizon: default_horizon(),
            rollouts: default_rollouts(),
            replan_every: 1,
            w_min: default_w_min(),
            reuse_chain: true,
            fallback: default_fallback(),
            memory: false,
        }
    }
}

impl ErgodicOptions {
    /// Checks the parameters for a graph of `regions` regions.
    pub fn check(&self, regions: usize, uses_rollouts: bool) -> Result<(), ScenarioError> {
        let bad =
            |field: &str, reason: String| Err(ScenarioError::invalid("policy", field, reason));
        if self.horizon < 2 {
            return bad(
                "horizon",
                format!(
                    "{} is too short: a plan holds the current region and at least one move (>= 2)",
                    self.horizon
                ),
            );
        }
        if uses_rollouts && self.rollouts == 0 {
            return bad("rollouts", "must be at least 1".into());
        }
        if self.replan_every == 0 {
            return bad("replan_every", "must be at least 1".into());
        }
        if !(self.w_min.is_finite() && self.w_min > 0.0 && self.w_min * regions as f64 <= 1.0) {
            return bad(
                "w_min",
                format!(
                    "{} must be positive and at most 1/n = {} for {regions} regions",
                    self.w_min,
                    1.0 / regions as f64
                ),
            );
        }
        Ok(())
    }
}

/// How the ergodic policy turns a target into a sequence.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Planner {
    /// Chain + best of `rollouts` sampled sequences.
    Rollouts,
    /// The sequencer's exact TV-optimal search.
    Exact,
    /// No plan: the next region is drawn from the chain's column of the current region, and the
    /// chain is redesigned every `horizon` moves (the seed authors' code).
    Chain,
}

/// A designed chain: dense up to the crossover, sparse above it.
enum Designed {
    Dense(DMatrix<f64>),
    Sparse(Arc<SparseChain>),
}

impl Designed {
    /// The best of `rollouts` walks of `horizon` regions from `from`, scored against `w`.
    fn rollouts(
        &self,
        w: &[f64],
        from: usize,
        horizon: usize,
        rollouts: usize,
        rng: &mut ChaCha8Rng,
    ) -> Plan {
        match self {
            Designed::Dense(p) => rollout_plan(p, w, from, horizon, rollouts, rng),
            Designed::Sparse(p) => rollout_plan_sparse(p, w, from, horizon, rollouts, rng),
        }
    }

    /// The record's copy of the chain: the dense matrix, or the shared sparse one.
    fn record(&self) -> (Option<DMatrix<f64>>, Option<Arc<SparseChain>>) {
        match self {
            Designed::Dense(p) => (Some(p.clone()), None),
            Designed::Sparse(p) => (None, Some(Arc::clone(p))),
        }
    }
}

/// The entropy-ergodic policy.
pub struct ErgodicPolicy {
    options: ErgodicOptions,
    planner: Planner,
    /// The current plan and how far along it the robot is.
    plan: Option<(PlanRecord, usize)>,
    /// The last chain designed and its target.
    chain: Option<(Vec<f64>, Designed, f64)>,
    /// Whether the last chain was designed for "every region known" (the uniform target).
    chain_all_known: bool,
    /// What the next large design starts from (the last first-order design of this trial).
    warm: Option<WarmStart>,
    stats: PolicyStats,
}

impl ErgodicPolicy {
    pub fn new(options: ErgodicOptions, planner: Planner) -> Self {
        Self {
            options,
            planner,
            plan: None,
            chain: None,
            chain_all_known: false,
            warm: None,
            stats: PolicyStats::default(),
        }
    }

    /// The target for this view: the planner's target of the region weights, or uniform when every
    /// region is known (counted).
    fn target(&mut self, view: &PolicyView<'_>) -> (Vec<f64>, bool) {
        let n = view.graph.len();
        match view.planner.target(view.region_weight, self.options.w_min) {
            Ok(w) => (w, false),
            Err(_) => {
                self.stats.all_known += 1;
                (vec![1.0 / n as f64; n], true)
            }
        }
    }

    /// Makes `self.chain` the chain for `w`: reused when `w` is the last design's (and reuse is
    /// on), else designed, falling back to `options.fallback` when the design fails (counted).
    fn design(&mut self, view: &PolicyView<'_>, w: &[f64]) -> Result<(), PolicyError> {
        let reuse =
            self.options.reuse_chain && self.chain.as_ref().is_some_and(|(last, _, _)| last == w);
        if reuse {
            self.stats.chain_reuses += 1;
            return Ok(());
        }
        self.stats.chain_designs += 1;
        let (chain, slem, note) = match design_one(view, w, self.options.method, &mut self.warm) {
            Ok(chain) => chain,
            Err(first) => {
                let fail = |e: String| PolicyError(format!("chain design for w = {w:?}: {e}"));
                let Some(fallback) = self.options.fallback.filter(|f| *f != self.options.method)
                else {
                    return Err(fail(first.to_string()));
                };
                self.stats.chain_fallbacks += 1;
                design_one(view, w, fallback, &mut self.warm).map_err(|e| {
                    fail(format!(
                        "{first}; then the fallback {}: {e}",
                        fallback.name()
                    ))
                })?
            }
        };
        self.stats.chains_mixed += usize::from(note.mixed);
        self.stats.chains_reducible += usize::from(note.reducible);
        self.chain = Some((w.to_vec(), chain, slem));
        Ok(())
    }

    fn replan(
        &mut self,
        view: &PolicyView<'_>,
        rng: &mut ChaCha8Rng,
    ) -> Result<PlanRecord, PolicyError> {
        let (w, all_known) = self.target(view);
        let horizon = self.options.horizon;
        self.stats.plans += 1;
        let scored = if self.options.memory {
            history_target(&w, view.visits, view.current, horizon)
        } else {
            w.clone()
        };
        match self.planner {
            Planner::Rollouts | Planner::Chain => {
                self.design(view, &w)?;
                let Some((_, p, slem)) = self.chain.as_ref() else {
                    return Err(PolicyError("no chain".into()));
                };
                let plan = p.rollouts(&scored, view.current, horizon, self.options.rollouts, rng);
                let (chain, sparse_chain) = p.record();
                Ok(PlanRecord {
                    tv: tv_distance(&plan.sequence, &w),
                    target_w: w,
                    chain,
                    sparse_chain,
                    slem: slem.is_finite().then_some(*slem),
                    sequence: plan.sequence,
                    all_known,
                    replanned: true,
                })
            }
            Planner::Exact => {
                // The exact search takes non-negative weights: a region already visited more than
                // its share gets weight 0.
                let mut clamped: Vec<f64> = scored.iter().map(|x| x.max(0.0)).collect();
                let total: f64 = clamped.iter().sum();
                clamped.iter_mut().for_each(|x| *x /= total);
                let plan = exact_plan(view.graph, &clamped, view.current, horizon)
                    .map_err(|e| PolicyError(format!("exact plan: {e}")))?;
                Ok(PlanRecord {
                    tv: tv_distance(&plan.sequence, &w),
                    target_w: w,
                    chain: None,
                    sparse_chain: None,
                    slem: None,
                    sequence: plan.sequence,
                    all_known,
                    replanned: true,
                })
            }
        }
    }

    /// `ergodic-chain`: the next region is drawn from the chain's column of the current region; the
    /// chain is redesigned for the current target every `horizon` moves (at moves 0, K, 2K, ...).
    fn sample_chain(
        &mut self,
        view: &PolicyView<'_>,
        rng: &mut ChaCha8Rng,
    ) -> Result<Choice, PolicyError> {
        let due = self.chain.is_none() || view.moves_made.is_multiple_of(self.options.horizon);
        if due {
            let (w, all_known) = self.target(view);
            self.design(view, &w)?;
            self.chain_all_known = all_known;
        }
        let Some((w, p, slem)) = self.chain.as_ref() else {
            return Err(PolicyError("no chain".into()));
        };
        let step = p.rollouts(w, view.current, 2, 1, rng);
        let next = step.sequence.get(1).copied().unwrap_or(view.current);
        let (chain, sparse_chain) = p.record();
        Ok(Choice {
            next,
            plan: Some(PlanRecord {
                target_w: w.clone(),
                chain,
                sparse_chain,
                slem: slem.is_finite().then_some(*slem),
                tv: step.tv,
                sequence: step.sequence,
                all_known: self.chain_all_known,
                replanned: due,
            }),
        })
    }
}

/// What a design was, beside its chain: reducible and mixed with Metropolis-Hastings's, and
/// whether it was still reducible after that (Metropolis-Hastings's own chain reducible, on a
/// graph whose openings both ways do not join every region).
#[derive(Clone, Copy, Debug, Default)]
struct Reducibility {
    mixed: bool,
    reducible: bool,
}

/// `method`'s chain for `w` on the view's graph, its SLEM (`NaN` where not computed) and whether
/// it was reducible: dense up to the crossover (as before, bit for bit, where the design is
/// irreducible), sparse above it (from `warm`, which it updates). A reducible design (the upper
/// bound's optimum can be) is mixed with Metropolis-Hastings's chain for the same target, a
/// [`CONNECTING_SHARE`] of it, on both paths: a walk on it would otherwise stay in the part of the
/// graph it starts in.
fn design_one(
    view: &PolicyView<'_>,
    w: &[f64],
    method: MethodName,
    warm: &mut Option<WarmStart>,
) -> Result<(Designed, f64, Reducibility), crate::sequencer::ChainError> {
    if is_large(view.graph) {
        let (p, slem, mixed) = design_large(view.graph, w, method, warm)?;
        let note = Reducibility {
            mixed,
            reducible: false,
        };
        return Ok((Designed::Sparse(Arc::new(p)), slem, note));
    }
    let opts = DesignOptions::default();
    let chain = design_chain(view.graph, w, method.method(), &opts)?;
    if chain.is_irreducible() {
        return Ok((
            Designed::Dense(chain.p),
            chain.slem,
            Reducibility::default(),
        ));
    }
    let mh = design_chain(view.graph, w, ChainMethod::MetropolisHastings, &opts)?;
    let t = CONNECTING_SHARE;
    let p = &chain.p * (1.0 - t) + &mh.p * t;
    let slem = crate::sequencer::slem(&p).map_err(|source| ChainError::Spectrum {
        method: chain.method,
        source,
    })?;
    let mixed = Chain { p, slem, ..chain };
    let note = Reducibility {
        mixed: true,
        reducible: !mixed.is_irreducible(),
    };
    Ok((Designed::Dense(mixed.p), slem, note))
}

/// The target a plan is scored against when it remembers the trial so far: with `c` the visits so
/// far (the current region's included), `H = Σ c` and a plan of `K` regions starting at the current
/// one (`K − 1` new visits), the whole trial's frequencies are closest to `w` exactly when the plan's
/// own frequencies are closest to `w'_i = ((H + K − 1) w_i − c_i + [i = current]) / K`, which sums to 1
/// (its entries can be negative: regions visited more than their share).
pub fn history_target(w: &[f64], visits: &[usize], current: usize, horizon: usize) -> Vec<f64> {
    let h: usize = visits.iter().sum();
    let k = horizon as f64;
    let span = (h + horizon).saturating_sub(1) as f64;
    w.iter()
        .zip(visits)
        .enumerate()
        .map(|(i, (&wi, &c))| (span * wi - c as f64 + f64::from(u8::from(i == current))) / k)
        .collect()
}

impl Policy for ErgodicPolicy {
    fn label(&self) -> String {
        let base = match self.planner {
            Planner::Rollouts => format!("ergodic-{}", self.options.method.name()),
            Planner::Chain => format!("ergodic-chain-{}", self.options.method.name()),
            Planner::Exact => "ergodic-exact".into(),
        };
        if self.options.memory {
            format!("{base}-memory")
        } else {
            base
        }
    }

    fn choose(
        &mut self,
        view: &PolicyView<'_>,
        rng: &mut ChaCha8Rng,
    ) -> Result<Choice, PolicyError> {
        if self.planner == Planner::Chain {
            return self.sample_chain(view, rng);
        }
        // Follow the current plan while it lasts and replanning is not due.
        if let Some((plan, pos)) = self.plan.as_mut() {
            let due = *pos >= self.options.replan_every;
            let on_plan = plan.sequence.get(*pos) == Some(&view.current);
            if !due && on_plan && *pos + 1 < plan.sequence.len() {
                *pos += 1;
                let mut record = plan.clone();
                record.replanned = false;
                let next = plan.sequence[*pos];
                return Ok(Choice {
                    next,
                    plan: Some(record),
                });
            }
        }
        let plan = self.replan(view, rng)?;
        if plan.sequence.first() != Some(&view.current) || plan.sequence.len() < 2 {
            return Err(PolicyError(format!(
                "the planner returned {:?}, which does not start at region {} with a move",
                plan.sequence, view.current
            )));
        }
        let next = plan.sequence[1];
        self.plan = Some((plan.clone(), 1));
        Ok(Choice {
            next,
            plan: Some(plan),
        })
    }

    fn stats(&self) -> PolicyStats {
        self.stats
    }
}
