//! The paper's SLEM study (SPEC 3.2, figures 3 and 4): random targets `w_i ~ U(0, 1]`, normalised,
//! and the SLEM of every design on the undirected and the directed tank grid.
//!
//! Trial `k` draws its target from `ChaCha8Rng::seed_from_u64(seed)` on stream `k`, and both graphs
//! use the same target (a paired comparison), so the results do not depend on the order or the
//! number of threads the trials run on (feature `parallel`: rayon).

use crate::sequencer::ergodicity::visit_frequency_error;
use crate::sequencer::{ChainMethod, DesignOptions, RegionGraph, SolverUsed, design_chain};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The two graphs of the study.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum StudyGraph {
    Undirected,
    Directed,
}

impl StudyGraph {
    pub const ALL: [StudyGraph; 2] = [StudyGraph::Undirected, StudyGraph::Directed];

    pub fn name(self) -> &'static str {
        match self {
            StudyGraph::Undirected => "undirected",
            StudyGraph::Directed => "directed",
        }
    }

    pub fn graph(self) -> RegionGraph {
        RegionGraph::tank_grid(self == StudyGraph::Directed)
    }
}

/// What to run.
#[derive(Clone, Debug, PartialEq)]
pub struct SlemStudyConfig {
    pub trials: usize,
    pub seed: u64,
    pub methods: Vec<ChainMethod>,
    pub graphs: Vec<StudyGraph>,
    pub design: DesignOptions,
    /// Sampled walks per design for the running-average error ([`crate::sequencer::ergodicity`];
    /// 0: not measured).
    pub walks: usize,
    /// The visit counts `k` at which the running-average error is measured.
    pub error_visits: Vec<usize>,
}

impl Default for SlemStudyConfig {
    /// SPEC 3.2: 1000 trials, both graphs; all five methods (the paper's four and DEMC), and the
    /// running-average error after 10, 20 and 50 visits over 100 walks per design.
    fn default() -> Self {
        Self {
            trials: 1000,
            seed: 0,
            methods: ChainMethod::ALL.to_vec(),
            graphs: StudyGraph::ALL.to_vec(),
            design: DesignOptions::default(),
            walks: 100,
            error_visits: vec![10, 20, 50],
        }
    }
}

/// One design in one trial. `outcome` is `(slem, objective)` or the design error's message.
#[derive(Clone, Debug, PartialEq)]
pub struct TrialResult {
    pub trial: usize,
    pub graph: StudyGraph,
    pub method: ChainMethod,
    pub outcome: Result<(f64, f64), String>,
    /// The solver that designed the chain (`None` when the design failed).
    pub solver: Option<SolverUsed>,
    /// Whether the designed chain is reducible (see [`crate::sequencer::Chain::unreached_regions`]).
    pub reducible: bool,
    /// Mean running-average error `‖x̂_k − w‖₂` over the config's walks, one per
    /// [`SlemStudyConfig::error_visits`] (empty when not measured or the design failed).
    pub walk_error: Vec<f64>,
}

/// Mean, sample standard deviation and range of the SLEM of one method on one graph.
#[derive(Clone, Debug, PartialEq)]
pub struct SlemSummary {
    pub graph: StudyGraph,
    pub method: ChainMethod,
    pub count: usize,
    pub failures: usize,
    /// Designs whose chain is reducible (counted in the statistics: it is the programme's optimum).
    pub reducible: usize,
    pub mean: f64,
    pub sd: f64,
    pub min: f64,
    pub max: f64,
}

/// [`SlemStudy::compare`]'s answer for methods `a` and `b`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairedComparison {
    pub pairs: usize,
    /// Fraction of trials with `slem_a < slem_b − tol`.
    pub fraction_below: f64,
    /// Fraction of trials with `|slem_a − slem_b| ≤ tol`.
    pub fraction_within: f64,
    /// Largest `slem_a − slem_b`.
    pub max_diff: f64,
    /// Smallest `slem_a − slem_b`.
    pub min_diff: f64,
}

/// The whole study: the targets and every result, in trial order.
#[derive(Clone, Debug, PartialEq)]
pub struct SlemStudy {
    pub config: SlemStudyConfig,
    /// `targets[k]`: trial `k`'s normalised target.
    pub targets: Vec<Vec<f64>>,
    /// Ordered by trial, then graph, then method (config order).
    pub results: Vec<TrialResult>,
}

/// Trial `k`'s target: 9 weights `U(0, 1]`, normalised.
pub fn trial_target(seed: u64, trial: usize) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(trial as u64);
    let raw: Vec<f64> = (0..9).map(|_| 1.0 - rng.random::<f64>()).collect();
    let sum: f64 = raw.iter().sum();
    raw.iter().map(|v| v / sum).collect()
}

/// Runs the study; `on_trial` is called once per finished trial (from any thread).
pub fn run_slem_study(config: &SlemStudyConfig, on_trial: &(dyn Fn() + Sync)) -> SlemStudy {
    let graphs: Vec<(StudyGraph, RegionGraph)> =
        config.graphs.iter().map(|&g| (g, g.graph())).collect();
    let one = |trial: usize| -> (Vec<f64>, Vec<TrialResult>) {
        let w = trial_target(config.seed, trial);
        let mut out = Vec::with_capacity(graphs.len() * config.methods.len());
        for (g, graph) in &graphs {
            for (m, &method) in config.methods.iter().enumerate() {
                let chain = design_chain(graph, &w, method, &config.design);
                let solver = chain.as_ref().ok().map(|c| c.solver);
                let reducible = chain.as_ref().is_ok_and(|c| !c.is_irreducible());
                let walk_error = match (&chain, config.walks) {
                    (Ok(c), walks) if walks > 0 => {
                        // Stream per (trial, graph, method): independent of the thread count.
                        let mut rng = ChaCha8Rng::seed_from_u64(config.seed ^ 0x5eed_e460);
                        rng.set_stream(((trial as u64) << 8) | ((*g as u64) << 4) | m as u64);
                        visit_frequency_error(
                            &c.p,
                            &c.target,
                            &config.error_visits,
                            walks,
                            &mut rng,
                        )
                    }
                    _ => Vec::new(),
                };
                out.push(TrialResult {
                    walk_error,
                    trial,
                    graph: *g,
                    method,
                    outcome: chain
                        .map(|c| (c.slem, c.objective))
                        .map_err(|e| e.to_string()),
                    solver,
                    reducible,
                });
            }
        }
        on_trial();
        (w, out)
    };
    #[cfg(feature = "parallel")]
    let per_trial: Vec<(Vec<f64>, Vec<TrialResult>)> = {
        use rayon::prelude::*;
        (0..config.trials).into_par_iter().map(one).collect()
    };
    #[cfg(not(feature = "parallel"))]
    let per_trial: Vec<(Vec<f64>, Vec<TrialResult>)> = (0..config.trials).map(one).collect();
    let mut targets = Vec::with_capacity(config.trials);
    let mut results = Vec::with_capacity(per_trial.len() * 8);
    for (w, r) in per_trial {
        targets.push(w);
        results.extend(r);
    }
    SlemStudy {
        config: config.clone(),
        targets,
        results,
    }
}

impl SlemStudy {
    /// The SLEMs of `method` on `graph` (successful trials, in trial order).
    pub fn slems(&self, graph: StudyGraph, method: ChainMethod) -> Vec<f64> {
        self.results
            .iter()
            .filter(|r| r.graph == graph && r.method == method)
            .filter_map(|r| r.outcome.as_ref().ok().map(|o| o.0))
            .collect()
    }

    /// How many designs each solver made.
    pub fn solver_counts(&self) -> Vec<(SolverUsed, usize)> {
        [
            SolverUsed::ClosedForm,
            SolverUsed::Dense,
            SolverUsed::Clarabel,
        ]
        .into_iter()
        .map(|s| {
            (
                s,
                self.results.iter().filter(|r| r.solver == Some(s)).count(),
            )
        })
        .filter(|(_, n)| *n > 0)
        .collect()
    }

    /// The mean running-average error of `method` on `graph` over the trials, one per
    /// [`SlemStudyConfig::error_visits`] (`None` when not measured).
    pub fn walk_errors(&self, graph: StudyGraph, method: ChainMethod) -> Option<Vec<f64>> {
        let rows: Vec<&Vec<f64>> = self
            .results
            .iter()
            .filter(|r| r.graph == graph && r.method == method && !r.walk_error.is_empty())
            .map(|r| &r.walk_error)
            .collect();
        let first = rows.first()?;
        Some(
            (0..first.len())
                .map(|i| rows.iter().map(|r| r[i]).sum::<f64>() / rows.len() as f64)
                .collect(),
        )
    }

    /// The failed designs.
    pub fn failures(&self) -> Vec<&TrialResult> {
        self.results.iter().filter(|r| r.outcome.is_err()).collect()
    }

    /// One summary per (graph, method), in config order.
    pub fn summaries(&self) -> Vec<SlemSummary> {
        let mut out = Vec::new();
        for &graph in &self.config.graphs {
            for &method in &self.config.methods {
                let v = self.slems(graph, method);
                let failures = self
                    .results
                    .iter()
                    .filter(|r| r.graph == graph && r.method == method && r.outcome.is_err())
                    .count();
                let reducible = self
                    .results
                    .iter()
                    .filter(|r| r.graph == graph && r.method == method && r.reducible)
                    .count();
                let count = v.len();
                let mean = if count > 0 {
                    v.iter().sum::<f64>() / count as f64
                } else {
                    f64::NAN
                };
                let sd = if count > 1 {
                    (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (count - 1) as f64).sqrt()
                } else {
                    f64::NAN
                };
                out.push(SlemSummary {
                    graph,
                    method,
                    count,
                    failures,
                    reducible,
                    mean,
                    sd,
                    min: v.iter().copied().fold(f64::INFINITY, f64::min),
                    max: v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                });
            }
        }
        out
    }

    /// Paired comparison over the trials where both designs succeeded: the fraction where `a`'s SLEM
    /// is below `b`'s by more than `tol`, and the largest and smallest `slem_a − slem_b`.
    pub fn compare(
        &self,
        graph: StudyGraph,
        a: ChainMethod,
        b: ChainMethod,
        tol: f64,
    ) -> PairedComparison {
        let pick = |m: ChainMethod| -> Vec<Option<f64>> {
            let mut v = vec![None; self.config.trials];
            for r in &self.results {
                if r.graph == graph && r.method == m {
                    v[r.trial] = r.outcome.as_ref().ok().map(|o| o.0);
                }
            }
            v
        };
        let (va, vb) = (pick(a), pick(b));
        let pairs: Vec<(f64, f64)> = va
            .iter()
            .zip(&vb)
            .filter_map(|(x, y)| Some(((*x)?, (*y)?)))
            .collect();
        let better = pairs.iter().filter(|(x, y)| x < &(y - tol)).count();
        let within = pairs.iter().filter(|(x, y)| (x - y).abs() <= tol).count();
        let diffs = pairs.iter().map(|(x, y)| x - y);
        PairedComparison {
            pairs: pairs.len(),
            fraction_below: better as f64 / pairs.len().max(1) as f64,
            fraction_within: within as f64 / pairs.len().max(1) as f64,
            max_diff: diffs.clone().fold(f64::NEG_INFINITY, f64::max),
            min_diff: diffs.fold(f64::INFINITY, f64::min),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn targets_are_per_trial_and_normalised() {
        let a = trial_target(7, 3);
        assert_eq!(a, trial_target(7, 3));
        assert_ne!(a, trial_target(7, 4));
        assert_ne!(a, trial_target(8, 3));
        assert!((a.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert!(a.iter().all(|&v| v > 0.0));
    }

    #[test]
    fn metropolis_only_study_summarises() {
        let config = SlemStudyConfig {
            trials: 5,
            seed: 1,
            methods: vec![ChainMethod::MetropolisHastings],
            ..SlemStudyConfig::default()
        };
        let study = run_slem_study(&config, &|| {});
        assert_eq!(study.results.len(), 10);
        let s = study.summaries();
        assert_eq!(s.len(), 2);
        assert_eq!(s[0].count, 5);
        assert!(s[0].mean > 0.0 && s[0].mean < 1.0 && s[0].sd > 0.0);
        assert!(s[0].min <= s[0].mean && s[0].mean <= s[0].max);
    }
}
