//! The study under several [readings](super::reading::Reading), side by side: tables I and II with
//! the policies as rows and the readings as columns, and the verdict the issue asks for — under which
//! readings the ergodic policy is best on both tables (the paper's ordering), by what margin.
//!
//! The margin of a policy is paired over the trials (common random numbers: the same tanks, priors
//! and scans in every policy of one reading): `BCE(policy) − BCE(best of random and greedy)`, the
//! best being the one with the lower mean; negative means the policy is ahead.

use serde::{Deserialize, Serialize};

use super::reading::Reading;
use super::score::Summary;
use super::study::StudyResult;
use super::trial::TrialOutcome;

/// A paired difference against the better baseline.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Margin {
    /// The policy's label.
    pub policy: String,
    /// The baseline it is compared with on each table (`random` or `greedy`).
    pub baseline_anomalous: String,
    pub baseline_all: String,
    /// `BCE(policy) − BCE(baseline)` over the trials, table I (trials with an anomalous region).
    pub anomalous: Summary,
    /// The same on table II.
    pub all: Summary,
    /// Whether the policy is best on both tables (both margins negative).
    pub paper_ordering: bool,
    /// Whether it is so beyond noise: both margins below −2 standard errors.
    pub clear: bool,
}

/// One reading's results.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReadingResult {
    pub reading: String,
    pub title: String,
    /// The label of the reading's own ergodic policy.
    pub ergodic: String,
    pub study: StudyResult,
    /// Every policy but random and greedy against the better of the two.
    pub margins: Vec<Margin>,
}

/// Every reading.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReadingsReport {
    pub format: String,
    pub version: u32,
    pub readings: Vec<ReadingResult>,
}

/// The paired margins of every non-baseline policy of one study (`outcomes` per policy, in trial
/// order, as [`super::study::run_outcomes`] returns them). Empty without both baselines.
pub fn margins(study: &StudyResult, outcomes: &[Vec<TrialOutcome>]) -> Vec<Margin> {
    let find = |label: &str| study.policies.iter().position(|p| p.label == label);
    let (Some(r), Some(g)) = (find("random"), find("greedy")) else {
        return Vec::new();
    };
    let better = |pick: &dyn Fn(usize) -> f64| if pick(r) <= pick(g) { r } else { g };
    let base_i = better(&|k| study.policies[k].anomalous.mean);
    let base_ii = better(&|k| study.policies[k].all.mean);
    let last = study.steps;
    study
        .policies
        .iter()
        .enumerate()
        .filter(|(k, _)| *k != r && *k != g)
        .map(|(k, p)| {
            let diff_i: Vec<f64> = outcomes[k]
                .iter()
                .zip(&outcomes[base_i])
                .filter_map(|(a, b)| Some(a.bce_anomalous[last]? - b.bce_anomalous[last]?))
                .collect();
            let diff_ii: Vec<f64> = outcomes[k]
                .iter()
                .zip(&outcomes[base_ii])
                .map(|(a, b)| a.bce_all[last] - b.bce_all[last])
                .collect();
            let (anomalous, all) = (Summary::of(&diff_i), Summary::of(&diff_ii));
            Margin {
                policy: p.label.clone(),
                baseline_anomalous: study.policies[base_i].label.clone(),
                baseline_all: study.policies[base_ii].label.clone(),
                paper_ordering: anomalous.mean < 0.0 && all.mean < 0.0,
                clear: anomalous.mean < -2.0 * anomalous.se && all.mean < -2.0 * all.se,
                anomalous,
                all,
            }
        })
        .collect()
}

impl ReadingResult {
    pub fn new(reading: Reading, study: StudyResult, outcomes: &[Vec<TrialOutcome>]) -> Self {
        Self {
            reading: reading.name().into(),
            title: reading.title().into(),
            ergodic: reading.ergodic_label(),
            margins: margins(&study, outcomes),
            study,
        }
    }
}

impl ReadingsReport {
    pub fn new(readings: Vec<ReadingResult>) -> Self {
        Self {
            format: "ergoscan-readings".into(),
            version: 1,
            readings,
        }
    }

    /// Tables I and II (rows: policies, columns: readings) and the verdict, as Markdown.
    pub fn markdown(&self) -> String {
        let mut s = String::new();
        let Some(first) = self.readings.first() else {
            return s;
        };
        s.push_str(&format!(
            "# Inspection study by reading: {}\n\n{} trials, {} moves, seed {}; BCE after the last step, mean ± standard error.\n",
            first.study.scenario, first.study.trials, first.study.steps, first.study.seed
        ));
        let mut labels: Vec<(String, String)> = Vec::new();
        for r in &self.readings {
            for p in &r.study.policies {
                if !labels.iter().any(|(l, _)| *l == p.label) {
                    labels.push((p.label.clone(), p.title.clone()));
                }
            }
        }
        for (table, pick) in [
            ("Table I: anomalous regions", true),
            ("Table II: all regions", false),
        ] {
            s.push_str(&format!("\n## {table}\n\n| policy |"));
            for r in &self.readings {
                s.push_str(&format!(" {} |", r.title));
            }
            s.push_str("\n|---|");
            s.push_str(&"---|".repeat(self.readings.len()));
            s.push('\n');
            for (label, title) in &labels {
                s.push_str(&format!("| {title} |"));
                for r in &self.readings {
                    let cell = r.study.policies.iter().find(|p| p.label == *label).map_or(
                        " — |".to_string(),
                        |p| {
                            let v = if pick { p.anomalous } else { p.all };
                            let bold = r.ergodic == *label;
                            if bold {
                                format!(" **{:.3} ± {:.3}** |", v.mean, v.se)
                            } else {
                                format!(" {:.3} ± {:.3} |", v.mean, v.se)
                            }
                        },
                    );
                    s.push_str(&cell);
                }
                s.push('\n');
            }
        }
        s.push_str(
            "\n## Verdict: the paper's ordering (ergodic best on both tables)\n\n\
             Margin = BCE(ergodic) − BCE(better of random and greedy), paired over the trials; negative: ergodic ahead.\n\n\
             | reading | its ergodic policy | margin, table I | margin, table II | paper's ordering | other policies with it |\n|---|---|---|---|---|---|\n",
        );
        for r in &self.readings {
            let own = r.margins.iter().find(|m| m.policy == r.ergodic);
            let others: Vec<String> = r
                .margins
                .iter()
                .filter(|m| m.paper_ordering && m.policy != r.ergodic)
                .map(|m| {
                    if m.clear {
                        m.policy.clone()
                    } else {
                        format!("{} (within 2 SE)", m.policy)
                    }
                })
                .collect();
            let others = if others.is_empty() {
                "none".to_string()
            } else {
                others.join(", ")
            };
            match own {
                Some(m) => s.push_str(&format!(
                    "| {} | {} | {:+.3} ± {:.3} (vs {}) | {:+.3} ± {:.3} (vs {}) | {} | {} |\n",
                    r.title,
                    m.policy,
                    m.anomalous.mean,
                    m.anomalous.se,
                    m.baseline_anomalous,
                    m.all.mean,
                    m.all.se,
                    m.baseline_all,
                    match (m.paper_ordering, m.clear) {
                        (true, true) => "**yes**",
                        (true, false) => "yes, within 2 SE",
                        _ => "no",
                    },
                    others
                )),
                None => s.push_str(&format!(
                    "| {} | {} (not run) | | | | {} |\n",
                    r.title, r.ergodic, others
                )),
            }
        }
        s
    }
}
