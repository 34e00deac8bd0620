//! One trial (SPEC 3.3): the robot starts at the scenario's start region, observes it, then makes
//! `steps` moves chosen by a policy, observing after each. BCE is scored after every observation.
//!
//! [`TrialRun`] is the trial as a stepper (one observation and the policy's choice per
//! [`TrialRun::step`]), for callers that run a trial live; [`run_trial`] is a loop over it, so both
//! give the same numbers bit for bit.

use super::backend::{
    Detector, Scan, ScanCovariance, UpdateReport, changed_indices, region_anomaly_probability,
    region_entropy,
};
use super::error::SimError;
use super::planning::RegionWeight;
use super::policy::{Choice, Policy, PolicyStats, PolicyView};
use super::scenario::{Scenario, TrialSetup};
use super::score::region_bce;
use super::seeds::{Stream, label_hash, rng};
use rand_chacha::ChaCha8Rng;
use std::borrow::Cow;

/// What happened at one step, for recorders (episodes): what [`TrialRun::step`] returns.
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

/// One trial as a stepper: each [`step`](Self::step) makes one observation and, but after the last,
/// the policy's choice of the next region. A trial has `options.steps + 1` steps; [`run_trial`] is
/// `new`, `step` until `None`, `finish`.
///
/// The scenario and the setup are borrowed or owned (`&Scenario` or `Scenario`, the same for the
/// setup; see the `From` impls of `Cow`): an owned run (`TrialRun<'static>`, with a
/// `Box<dyn Policy>` from [`PolicySpec::build`](super::policy::PolicySpec::build)) can be kept
/// between frames or moved to a thread (it is `Send`, as every [`Policy`] is).
///
/// After `step` returns an error the run is over: `step` returns `Ok(None)` from then on and
/// [`is_done`](Self::is_done) is true ([`run_trial`] returns the error).
pub struct TrialRun<'s> {
    scenario: Cow<'s, Scenario>,
    setup: Cow<'s, TrialSetup>,
    seed: u64,
    policy: Box<dyn Policy + 's>,
    label: String,
    options: TrialOptions,
    policy_rng: ChaCha8Rng,
    detector: Detector,
    entropy: Vec<f64>,
    /// The planning weight of each region (equal to `entropy` with SPEC's `max`).
    weight: Vec<f64>,
    probability: Vec<f64>,
    /// Regions whose entropy and probability the last scan made stale (all false between steps).
    touched: Vec<bool>,
    outcome: TrialOutcome,
    /// The region the next observation is made at.
    current: usize,
    /// The next step's number (`options.steps + 1` when done).
    next_step: usize,
    failed: bool,
    // The last step's scan, detector report and choice (what the step's event borrows).
    scan: Vec<[f64; 3]>,
    report: UpdateReport,
    choice: Option<Choice>,
}

impl<'s> From<&'s Scenario> for Cow<'s, Scenario> {
    fn from(s: &'s Scenario) -> Self {
        Cow::Borrowed(s)
    }
}

impl From<Scenario> for Cow<'_, Scenario> {
    fn from(s: Scenario) -> Self {
        Cow::Owned(s)
    }
}

impl<'s> From<&'s TrialSetup> for Cow<'s, TrialSetup> {
    fn from(s: &'s TrialSetup) -> Self {
        Cow::Borrowed(s)
    }
}

impl From<TrialSetup> for Cow<'_, TrialSetup> {
    fn from(s: TrialSetup) -> Self {
        Cow::Owned(s)
    }
}

impl<'s> TrialRun<'s> {
    /// Starts trial `setup.trial` of `policy` on `setup` (drawn by [`Scenario::draw_trial`] from the
    /// same `seed`): builds the detector on the priors and scores them. No observation yet.
    pub fn new(
        scenario: impl Into<Cow<'s, Scenario>>,
        setup: impl Into<Cow<'s, TrialSetup>>,
        seed: u64,
        policy: Box<dyn Policy + 's>,
        options: TrialOptions,
    ) -> Result<Self, SimError> {
        let scenario = scenario.into();
        let setup = setup.into();
        let n = scenario.len();
        let trial = setup.trial;
        let label = policy.label();
        let policy_rng = rng(seed, Stream::Policy, &[trial as u64, label_hash(&label)]);
        let detector = Detector::new(
            scenario.index.clone(),
            scenario.initial_beliefs(&setup),
            scenario.detector,
        )
        .map_err(|e| SimError::Detector {
            trial,
            step: 0,
            region: scenario.start,
            message: e.to_string(),
        })?;
        let members = |r: usize| scenario.regions[r].members.as_slice();
        let entropy: Vec<f64> = (0..n)
            .map(|r| region_entropy(detector.beliefs(), members(r)))
            .collect();
        let probability: Vec<f64> = (0..n)
            .map(|r| region_anomaly_probability(detector.beliefs(), members(r)))
            .collect();
        let weight: Vec<f64> = (0..n)
            .map(|r| region_weight(&scenario, detector.beliefs(), r, entropy[r]))
            .collect();
        let (prior_bce_anomalous, prior_bce_all) =
            region_bce(&probability, &setup.anomalous, options.bce_clamp);
        let outcome = TrialOutcome {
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
        let current = scenario.start;
        Ok(Self {
            scenario,
            setup,
            seed,
            policy,
            label,
            options,
            policy_rng,
            detector,
            entropy,
            weight,
            probability,
            touched: vec![false; n],
            outcome,
            current,
            next_step: 0,
            failed: false,
            scan: Vec::new(),
            report: UpdateReport {
                updated: Vec::new(),
                updates: 0,
            },
            choice: None,
        })
    }

    /// The next step: observes the current region, scores, and (but at the last step) asks the
    /// policy for the next region. `Ok(None)` once all `steps + 1` observations are made.
    pub fn step(&mut self) -> Result<Option<StepEvent<'_>>, SimError> {
        if self.is_done() {
            return Ok(None);
        }
        match self.advance() {
            Ok(()) => {}
            Err(e) => {
                self.failed = true;
                return Err(e);
            }
        }
        let step = self.next_step - 1;
        Ok(Some(StepEvent {
            step,
            region: self.outcome.path[step],
            scan: &self.scan,
            changed: changed_indices(&self.report),
            beliefs: self.detector.beliefs(),
            region_entropy: &self.entropy,
            region_probability: &self.probability,
            bce_anomalous: self.outcome.bce_anomalous[step],
            bce_all: self.outcome.bce_all[step],
            choice: self.choice.as_ref(),
        }))
    }

    /// One observation and choice; the event's data is left in `self`.
    fn advance(&mut self) -> Result<(), SimError> {
        let scenario: &Scenario = &self.scenario;
        let setup: &TrialSetup = &self.setup;
        let n = scenario.len();
        let trial = setup.trial;
        let step = self.next_step;
        let current = self.current;
        let members = |r: usize| scenario.regions[r].members.as_slice();
        // Observe.
        let visit = self.outcome.visits[current];
        let mut scan_rng = rng(
            self.seed,
            Stream::Scan,
            &[trial as u64, current as u64, visit as u64],
        );
        let points = scenario.draw_scan(setup, current, &mut scan_rng);
        let scan = Scan {
            points,
            covariance: ScanCovariance::Shared(scenario.sensor.covariance),
        };
        self.choice = None;
        self.report = self
            .detector
            .update(&scan)
            .map_err(|e| SimError::Detector {
                trial,
                step,
                region: current,
                message: e.to_string(),
            })?;
        self.scan = scan.points;
        self.outcome.visits[current] += 1;
        self.outcome.path.push(current);
        for &i in changed_indices(&self.report) {
            self.touched[scenario.point_region[i] as usize] = true;
        }
        for r in 0..n {
            if self.touched[r] {
                self.entropy[r] = region_entropy(self.detector.beliefs(), members(r));
                self.probability[r] =
                    region_anomaly_probability(self.detector.beliefs(), members(r));
                self.weight[r] =
                    region_weight(scenario, self.detector.beliefs(), r, self.entropy[r]);
                self.touched[r] = false;
            }
        }
        let (bce_anomalous, bce_all) =
            region_bce(&self.probability, &setup.anomalous, self.options.bce_clamp);
        self.outcome.bce_anomalous.push(bce_anomalous);
        self.outcome.bce_all.push(bce_all);
        // Choose the next region.
        if step < self.options.steps {
            let view = PolicyView {
                graph: &scenario.graph,
                current,
                moves_made: step,
                moves_total: self.options.steps,
                region_entropy: &self.entropy,
                region_weight: &self.weight,
                planner: scenario.planner,
                region_probability: &self.probability,
                visits: &self.outcome.visits,
            };
            let choice = self
                .policy
                .choose(&view, &mut self.policy_rng)
                .map_err(|e| SimError::Policy {
                    trial,
                    step,
                    policy: self.label.clone(),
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
                    policy: self.label.clone(),
                    from: current,
                    to: choice.next,
                });
            }
            self.current = choice.next;
            self.choice = Some(choice);
        }
        self.next_step += 1;
        Ok(())
    }

    /// Whether every step is made (or a step failed).
    pub fn is_done(&self) -> bool {
        self.failed || self.next_step > self.options.steps
    }

    /// The number of the step the next [`step`](Self::step) makes (`steps + 1` when done).
    pub fn next_step(&self) -> usize {
        self.next_step
    }

    /// The setup of the trial.
    pub fn setup(&self) -> &TrialSetup {
        &self.setup
    }

    /// The trial's options.
    pub fn options(&self) -> TrialOptions {
        self.options
    }

    /// The outcome: after the last step, the trial's; before it, the steps made so far (the final
    /// probabilities are those after the last step made).
    pub fn finish(self) -> TrialOutcome {
        let mut outcome = self.outcome;
        outcome.final_probability = self.probability;
        outcome.stats = self.policy.stats();
        outcome
    }
}

/// Region `r`'s planning weight ([`crate::sim::planning::RegionWeight`]); `entropy` is its region
/// entropy (the weight itself under SPEC's `max`).
fn region_weight(scenario: &Scenario, beliefs: &[f64], r: usize, entropy: f64) -> f64 {
    match scenario.planner.region_weight {
        RegionWeight::Max => entropy,
        other => other.of(beliefs, &scenario.regions[r].members),
    }
}

/// Runs one trial of `policy` on `setup` (drawn by [`Scenario::draw_trial`] from the same `seed`).
/// `observer` sees every step (pass `None` in studies: it costs nothing then). A loop over
/// [`TrialRun`].
pub fn run_trial(
    scenario: &Scenario,
    setup: &TrialSetup,
    seed: u64,
    policy: &mut dyn Policy,
    options: TrialOptions,
    mut observer: Option<&mut dyn FnMut(&StepEvent<'_>)>,
) -> Result<TrialOutcome, SimError> {
    let mut run = TrialRun::new(scenario, setup, seed, Box::new(policy), options)?;
    while let Some(event) = run.step()? {
        if let Some(obs) = observer.as_mut() {
            obs(&event);
        }
    }
    Ok(run.finish())
}
