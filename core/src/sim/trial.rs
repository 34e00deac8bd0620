//! One trial (SPEC 3.3): the robot starts at the scenario's start region, observes it, then makes
//! `steps` moves chosen by a policy, observing after each. BCE is scored after every observation.

use super::backend::{
    Detector, Scan, ScanCovariance, changed_indices, region_anomaly_probability, region_entropy,
};
use super::error::SimError;
use super::policy::{Choice, Policy, PolicyStats, PolicyView};
use super::scenario::{Scenario, TrialSetup};
use super::score::region_bce;
use super::seeds::{Stream, label_hash, rng};

/// What happened at one step, for recorders (episodes).
pub struct StepEvent<'a> {
    /// 0 is the first observation (at the start region); step `s` follows move `s`.
    pub step: usize,
    pub region: usize,
    /// The scan taken at this step.
    pub scan: &'a [[f64; 3]],
    /// Reference indices whose belief this scan changed (ascending).
    pub changed: &'a [usize],
    /// All beliefs after the update.
    pub beliefs: &'a [f64],
    pub region_entropy: &'a [f64],
    pub region_probability: &'a [f64],
    pub bce_anomalous: Option<f64>,
    pub bce_all: f64,
    /// The policy's choice of the next region (`None` after the last move).
    pub choice: Option<&'a Choice>,
}

/// The outcome of one trial of one policy.
#[derive(Clone, Debug, PartialEq)]
pub struct TrialOutcome {
    pub trial: usize,
    /// Mean BCE over anomalous regions after each observation (`None`: the trial has none).
    pub bce_anomalous: Vec<Option<f64>>,
    /// Mean BCE over all regions after each observation.
    pub bce_all: Vec<f64>,
    /// BCE of all regions before any observation (the priors alone).
    pub prior_bce_anomalous: Option<f64>,
    pub prior_bce_all: f64,
    /// The region observed at each step (`path[0]` is the start).
    pub path: Vec<usize>,
    /// Observations per region.
    pub visits: Vec<usize>,
    pub anomalous: Vec<bool>,
    pub final_probability: Vec<f64>,
    pub stats: PolicyStats,
}

/// Trial parameters that are not in the scenario.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrialOptions {
    /// Moves after the first observation.
    pub steps: usize,
    /// Probability clamp of the BCE ([`super::score::DEFAULT_BCE_CLAMP`]).
    pub bce_clamp: f64,
}

/// Runs one trial of `policy` on `setup` (drawn by [`Scenario::draw_trial`] from the same `seed`).
/// `observer` sees every step (pass `None` in studies: it costs nothing then).
pub fn run_trial(
    scenario: &Scenario,
    setup: &TrialSetup,
    seed: u64,
    policy: &mut dyn Policy,
    options: TrialOptions,
    mut observer: Option<&mut dyn FnMut(&StepEvent<'_>)>,
) -> Result<TrialOutcome, SimError> {
    let n = scenario.len();
    let trial = setup.trial;
    let label = policy.label();
    let mut policy_rng = rng(seed, Stream::Policy, &[trial as u64, label_hash(&label)]);
    let mut detector = Detector::new(
        scenario.index.clone(),
        scenario.initial_beliefs(setup),
        scenario.detector,
    )
    .map_err(|e| SimError::Detector {
        trial,
        step: 0,
        region: scenario.start,
        message: e.to_string(),
    })?;
    let members = |r: usize| scenario.regions[r].members.as_slice();
    let mut entropy: Vec<f64> = (0..n)
        .map(|r| region_entropy(detector.beliefs(), members(r)))
        .collect();
    let mut probability: Vec<f64> = (0..n)
        .map(|r| region_anomaly_probability(detector.beliefs(), members(r)))
        .collect();
    let (prior_bce_anomalous, prior_bce_all) =
        region_bce(&probability, &setup.anomalous, options.bce_clamp);
    let mut outcome = TrialOutcome {
        trial,
        bce_anomalous: Vec::with_capacity(options.steps + 1),
        bce_all: Vec::with_capacity(options.steps + 1),
        prior_bce_anomalous,
        prior_bce_all,
        path: Vec::with_capacity(options.steps + 1),
        visits: vec![0; n],
        anomalous: setup.anomalous.clone(),
        final_probability: Vec::new(),
        stats: PolicyStats::default(),
    };
    let mut touched = vec![false; n];
    let mut current = scenario.start;
    for step in 0..=options.steps {
        // Observe.
        let visit = outcome.visits[current];
        let mut scan_rng = rng(
            seed,
            Stream::Scan,
            &[trial as u64, current as u64, visit as u64],
        );
        let points = scenario.draw_scan(setup, current, &mut scan_rng);
        let scan = Scan {
            points,
            covariance: ScanCovariance::Shared(scenario.sensor.covariance),
        };
        let report = detector.update(&scan).map_err(|e| SimError::Detector {
            trial,
            step,
            region: current,
            message: e.to_string(),
        })?;
        outcome.visits[current] += 1;
        outcome.path.push(current);
        let changed = changed_indices(&report);
        for &i in changed {
            touched[scenario.point_region[i] as usize] = true;
        }
        for r in 0..n {
            if touched[r] {
                entropy[r] = region_entropy(detector.beliefs(), members(r));
                probability[r] = region_anomaly_probability(detector.beliefs(), members(r));
                touched[r] = false;
            }
        }
        let (bce_anomalous, bce_all) =
            region_bce(&probability, &setup.anomalous, options.bce_clamp);
        outcome.bce_anomalous.push(bce_anomalous);
        outcome.bce_all.push(bce_all);
        // Choose the next region.
        let choice = if step < options.steps {
            let view = PolicyView {
                graph: &scenario.graph,
                current,
                moves_made: step,
                moves_total: options.steps,
                region_entropy: &entropy,
                region_probability: &probability,
                visits: &outcome.visits,
            };
            let choice = policy
                .choose(&view, &mut policy_rng)
                .map_err(|e| SimError::Policy {
                    trial,
                    step,
                    policy: label.clone(),
                    message: e.to_string(),
                })?;
            let allowed = if choice.next == current {
                scenario.self_loops
            } else {
                scenario
                    .graph
                    .out_neighbours(current)
                    .contains(&choice.next)
            };
            if !allowed {
                return Err(SimError::IllegalMove {
                    trial,
                    step,
                    policy: label,
                    from: current,
                    to: choice.next,
                });
            }
            Some(choice)
        } else {
            None
        };
        if let Some(obs) = observer.as_mut() {
            obs(&StepEvent {
                step,
                region: current,
                scan: &scan.points,
                changed,
                beliefs: detector.beliefs(),
                region_entropy: &entropy,
                region_probability: &probability,
                bce_anomalous,
                bce_all,
                choice: choice.as_ref(),
            });
        }
        if let Some(c) = choice {
            current = c.next;
        }
    }
    outcome.final_probability = probability;
    outcome.stats = policy.stats();
    Ok(outcome)
}
