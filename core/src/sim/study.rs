//! The inspection study (SPEC 3.3, the paper's tables I and II): many trials of several policies on
//! one scenario, scored by BCE after the last step, with the per-step means for the plot.
//!
//! Common random numbers: trial `t` has the same truth, anomaly placement and priors for every policy
//! ([`Scenario::draw_trial`]), and the `v`-th visit to region `r` in trial `t` draws the same scan
//! whichever policy makes it. Only the route differs, which sharpens the comparison between policies
//! (the differences have less noise than the numbers themselves). Every work item has its own RNG
//! streams (see [`super::seeds`]), so the numbers do not depend on the thread count, nor on which
//! other policies run alongside.

use super::error::{ScenarioError, SimError};
use super::policy::{PolicySpec, PolicyStats};
use super::scenario::Scenario;
use super::score::Summary;
use super::trial::{TrialOptions, TrialOutcome, run_trial};
use serde::{Deserialize, Serialize};

/// The `format` of `study.json`.
pub const STUDY_FORMAT: &str = "ergoscan-study";
/// Its version.
pub const STUDY_VERSION: u32 = 1;

/// What to run.
#[derive(Clone, Debug, PartialEq)]
pub struct StudyConfig {
    pub trials: usize,
    /// Moves per trial after the first observation.
    pub steps: usize,
    pub seed: u64,
    pub policies: Vec<PolicySpec>,
    pub bce_clamp: f64,
}

impl StudyConfig {
    /// Checks the parameters against the scenario; errors name the parameter.
    pub fn check(&self, scenario: &Scenario) -> Result<(), ScenarioError> {
        let bad = |field: &str, reason: String| Err(ScenarioError::invalid("study", field, reason));
        if self.trials == 0 {
            return bad("trials", "must be at least 1".into());
        }
        if self.steps == 0 {
            return bad(
                "steps",
                "must be at least 1 (moves after the first observation)".into(),
            );
        }
        if !(self.bce_clamp > 0.0 && self.bce_clamp < 0.5) {
            return bad(
                "bce_clamp",
                format!("{} must be in (0, 0.5)", self.bce_clamp),
            );
        }
        if self.policies.is_empty() {
            return bad("policies", "no policy".into());
        }
        for p in &self.policies {
            p.check(scenario.len())?;
            p.check_graph(&scenario.graph)?;
        }
        Ok(())
    }
}

/// The paper's figures (tables I and II) for one policy.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PaperFigures {
    pub anomalous: f64,
    pub all: f64,
}

/// Means after one step over the trials.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StepSummary {
    /// 0 is the first observation; step `s` follows move `s`.
    pub step: usize,
    pub anomalous: Summary,
    pub all: Summary,
}

/// Route statistics that explain the scores.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Diagnostics {
    /// Distinct regions observed per trial.
    pub distinct_regions: Summary,
    /// Fraction of a trial's anomalous regions observed at least once (trials with any).
    pub anomalous_found: Summary,
    /// Moves that stayed in the same region.
    pub stays: Summary,
    /// Observations of the most observed region.
    pub max_visits: Summary,
    /// Policy counters summed over all trials.
    pub totals: PolicyStats,
}

/// One policy's results.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PolicyResult {
    pub label: String,
    pub title: String,
    pub spec: PolicySpec,
    /// Table I: mean BCE over the anomalous regions after the last step (trials with any).
    pub anomalous: Summary,
    /// Table II: mean BCE over all regions after the last step.
    pub all: Summary,
    /// The paper's figures, when this is one of its policies on its scenario.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub paper: Option<PaperFigures>,
    /// The priors alone (before the first observation).
    pub prior: StepSummary,
    /// After every observation, `0..=steps`.
    pub by_step: Vec<StepSummary>,
    pub diagnostics: Diagnostics,
}

/// The whole study (what `study.json` holds).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StudyResult {
    pub format: String,
    pub version: u32,
    pub scenario: String,
    pub regions: usize,
    pub trials: usize,
    pub steps: usize,
    pub seed: u64,
    pub bce_clamp: f64,
    pub policies: Vec<PolicyResult>,
}

/// Whether a study is the paper's: a built-in paper tank, unchanged, with its 20 moves (then the
/// paper's figures are shown beside ours).
pub fn is_paper_study(scenario: &Scenario, steps: usize) -> bool {
    super::scenario::builtin(&scenario.name).is_some_and(|b| b == scenario.file && steps == b.steps)
}

/// Runs every (trial, policy) pair, in parallel with the `parallel` feature (on the current rayon
/// pool), and returns the outcomes per policy in trial order. `progress` is called once per finished
/// pair, from any thread.
pub fn run_outcomes(
    scenario: &Scenario,
    config: &StudyConfig,
    progress: &(dyn Fn() + Sync),
) -> Result<Vec<Vec<TrialOutcome>>, SimError> {
    config.check(scenario)?;
    let np = config.policies.len();
    let items: Vec<(usize, usize)> = (0..config.trials)
        .flat_map(|t| (0..np).map(move |p| (t, p)))
        .collect();
    let options = TrialOptions {
        steps: config.steps,
        bce_clamp: config.bce_clamp,
    };
    let run = |&(t, p): &(usize, usize)| -> Result<TrialOutcome, SimError> {
        let setup = scenario.draw_trial(config.seed, t);
        let mut policy = config.policies[p].build();
        let out = run_trial(
            scenario,
            &setup,
            config.seed,
            policy.as_mut(),
            options,
            None,
        );
        progress();
        out
    };
    #[cfg(feature = "parallel")]
    let flat: Vec<TrialOutcome> = {
        use rayon::prelude::*;
        items.par_iter().map(run).collect::<Result<_, _>>()?
    };
    #[cfg(not(feature = "parallel"))]
    let flat: Vec<TrialOutcome> = items.iter().map(run).collect::<Result<_, _>>()?;
    let mut per_policy: Vec<Vec<TrialOutcome>> =
        (0..np).map(|_| Vec::with_capacity(config.trials)).collect();
    for (i, o) in flat.into_iter().enumerate() {
        per_policy[i % np].push(o);
    }
    Ok(per_policy)
}

/// Runs the study and summarises it.
pub fn run_study(
    scenario: &Scenario,
    config: &StudyConfig,
    progress: &(dyn Fn() + Sync),
) -> Result<StudyResult, SimError> {
    let outcomes = run_outcomes(scenario, config, progress)?;
    Ok(summarise(scenario, config, &outcomes))
}

/// Summarises outcomes (per policy, in trial order) into the study's tables.
pub fn summarise(
    scenario: &Scenario,
    config: &StudyConfig,
    outcomes: &[Vec<TrialOutcome>],
) -> StudyResult {
    let paper = is_paper_study(scenario, config.steps);
    let policies = config
        .policies
        .iter()
        .zip(outcomes)
        .map(|(spec, outs)| {
            let step_summary = |step: usize, a: Vec<f64>, all: Vec<f64>| StepSummary {
                step,
                anomalous: Summary::of(&a),
                all: Summary::of(&all),
            };
            let by_step: Vec<StepSummary> = (0..=config.steps)
                .map(|s| {
                    step_summary(
                        s,
                        outs.iter().filter_map(|o| o.bce_anomalous[s]).collect(),
                        outs.iter().map(|o| o.bce_all[s]).collect(),
                    )
                })
                .collect();
            let prior = step_summary(
                0,
                outs.iter().filter_map(|o| o.prior_bce_anomalous).collect(),
                outs.iter().map(|o| o.prior_bce_all).collect(),
            );
            let last = by_step[config.steps];
            let per_trial = |f: &dyn Fn(&TrialOutcome) -> Option<f64>| {
                Summary::of(&outs.iter().filter_map(f).collect::<Vec<_>>())
            };
            let mut totals = PolicyStats::default();
            for o in outs {
                totals.chain_designs += o.stats.chain_designs;
                totals.chain_reuses += o.stats.chain_reuses;
                totals.chain_fallbacks += o.stats.chain_fallbacks;
                totals.chains_mixed += o.stats.chains_mixed;
                totals.chains_reducible += o.stats.chains_reducible;
                totals.plans += o.stats.plans;
                totals.all_known += o.stats.all_known;
            }
            let diagnostics = Diagnostics {
                distinct_regions: per_trial(&|o| {
                    Some(o.visits.iter().filter(|&&v| v > 0).count() as f64)
                }),
                anomalous_found: per_trial(&|o| {
                    let total = o.anomalous.iter().filter(|&&a| a).count();
                    let found = o
                        .anomalous
                        .iter()
                        .zip(&o.visits)
                        .filter(|(a, v)| **a && **v > 0)
                        .count();
                    (total > 0).then(|| found as f64 / total as f64)
                }),
                stays: per_trial(&|o| {
                    Some(o.path.windows(2).filter(|w| w[0] == w[1]).count() as f64)
                }),
                max_visits: per_trial(&|o| o.visits.iter().copied().max().map(|v| v as f64)),
                totals,
            };
            PolicyResult {
                label: spec.label(),
                title: spec.title(),
                spec: spec.clone(),
                anomalous: last.anomalous,
                all: last.all,
                paper: if paper {
                    spec.paper_figures()
                        .map(|(anomalous, all)| PaperFigures { anomalous, all })
                } else {
                    None
                },
                prior,
                by_step,
                diagnostics,
            }
        })
        .collect();
    StudyResult {
        format: STUDY_FORMAT.into(),
        version: STUDY_VERSION,
        scenario: scenario.name.clone(),
        regions: scenario.len(),
        trials: config.trials,
        steps: config.steps,
        seed: config.seed,
        bce_clamp: config.bce_clamp,
        policies,
    }
}

impl StudyResult {
    /// The study as Markdown in the shape of the paper's tables I and II, the paper's figures beside
    /// ours where it has them.
    pub fn tables_markdown(&self) -> String {
        let mut s = String::new();
        let paper = self.policies.iter().any(|p| p.paper.is_some());
        s.push_str(&format!(
            "# Inspection study: {}\n\n{} trials, {} moves after the first observation, seed {}; BCE after the last step, \
             mean ± standard error over trials (probabilities clamped to [{:e}, 1 - {:e}]).\n",
            self.scenario, self.trials, self.steps, self.seed, self.bce_clamp, self.bce_clamp
        ));
        if paper {
            s.push_str(
                "\nThe paper's figures (Wong et al. 2023, tables I and II) are beside ours. Our I-beams, cube and \
                 graph are a reconstruction (SPEC 3.1, 3.3), so compare the ordering and the gaps, not the digits.\n",
            );
        }
        let table = |s: &mut String, title: &str, pick: &dyn Fn(&PolicyResult) -> (crate::sim::score::Summary, Option<f64>)| {
            s.push_str(&format!("\n## {title}\n\n"));
            if paper {
                s.push_str("| Method | BCE (ours) | BCE (paper) |\n|---|---|---|\n");
            } else {
                s.push_str("| Method | BCE |\n|---|---|\n");
            }
            for p in &self.policies {
                let (ours, theirs) = pick(p);
                if paper {
                    let t = theirs.map_or("—".to_string(), |v| format!("{v:.3}"));
                    s.push_str(&format!("| {} | {:.3} ± {:.3} | {} |\n", p.title, ours.mean, ours.se, t));
                } else {
                    s.push_str(&format!("| {} | {:.3} ± {:.3} |\n", p.title, ours.mean, ours.se));
                }
            }
        };
        table(&mut s, "Table I: BCE loss on the anomalous regions", &|p| {
            (p.anomalous, p.paper.map(|f| f.anomalous))
        });
        table(&mut s, "Table II: BCE loss on all regions", &|p| {
            (p.all, p.paper.map(|f| f.all))
        });
        s.push_str("\n## Routes\n\n| Method | distinct regions seen | anomalous regions seen | stays | most visits to one region |\n|---|---|---|---|---|\n");
        for p in &self.policies {
            let d = &p.diagnostics;
            s.push_str(&format!(
                "| {} | {:.2} ± {:.2} | {:.1} % | {:.2} | {:.2} |\n",
                p.title,
                d.distinct_regions.mean,
                d.distinct_regions.se,
                100.0 * d.anomalous_found.mean,
                d.stays.mean,
                d.max_visits.mean
            ));
        }
        if let Some(n) = self.policies.first().map(|p| p.anomalous.n) {
            s.push_str(&format!(
                "\nTable I averages over the {n} of {} trials that have at least one anomalous region.\n",
                self.trials
            ));
        }
        s
    }
}
