//! The live simulation: one trial of one policy, run step by step off the frame loop (a worker
//! thread natively; on the web, where there are no threads, a step between frames), its steps
//! arriving as [`EpisodeStep`]s from an [`ergoscan_core::sim::episode::Recorder`]. It is the same code as `ergoscan simulate --record`
//! (`ergoscan_core::sim::episode`), so the trajectory and scores are the recorded episode's.

use std::sync::Arc;

use ergoscan_core::sim::episode::{Episode, EpisodeStep, Recorder};
use ergoscan_core::sim::{ErgodicOptions, PolicySpec, Scenario};

use crate::error::AppError;
use crate::options::RunSettings;

/// What the runner has produced since it was last asked.
pub enum LiveUpdate {
    /// The episode's header (with no steps yet).
    Started(Box<Episode>),
    Step(Box<EpisodeStep>),
    Finished,
    Failed(String),
}

/// The policy of `settings`, checked against the scenario.
pub fn policy_of(settings: &RunSettings, scenario: &Scenario) -> Result<PolicySpec, AppError> {
    let options = ErgodicOptions {
        method: settings.method,
        ..ErgodicOptions::default()
    };
    let list = PolicySpec::parse_list(&settings.policy, &options)
        .map_err(|e| AppError::Usage(e.to_string()))?;
    let [one] = list.as_slice() else {
        return Err(AppError::Usage(format!(
            "policy {:?}: a live run takes one policy",
            settings.policy
        )));
    };
    one.check(scenario.len())
        .map_err(|e| AppError::Usage(e.to_string()))?;
    Ok(one.clone())
}

/// A running (or finished) live trial.
pub struct LiveRun {
    pub settings: RunSettings,
    pub steps: usize,
    inner: Inner,
    finished: bool,
}

#[cfg(not(target_arch = "wasm32"))]
type Inner = std::sync::mpsc::Receiver<LiveUpdate>;

/// On the web: the recorder itself, run one step per poll (between frames).
#[cfg(target_arch = "wasm32")]
struct Inner {
    recorder: Option<Box<Recorder<'static>>>,
    started: bool,
}

/// Starts recording trial `settings.trial` (the header, no step yet).
fn recorder(
    scenario: &Scenario,
    policy: &PolicySpec,
    settings: &RunSettings,
    steps: usize,
) -> Result<Recorder<'static>, String> {
    Recorder::new(
        scenario.clone(),
        policy,
        settings.seed,
        settings.trial,
        steps,
    )
    .map_err(|e| e.to_string())
}

/// The header of the recorder's episode, with no steps (a live run's first update).
fn started(recorder: &Recorder<'_>) -> LiveUpdate {
    let e = recorder.episode();
    LiveUpdate::Started(Box::new(Episode {
        header: e.header.clone(),
        steps: Vec::new(),
    }))
}

/// Runs the recorder's next step: the update it gives (`None`: every step is done).
fn next_update(recorder: &mut Recorder<'_>) -> Option<LiveUpdate> {
    match recorder.step() {
        Ok(Some(step)) => Some(LiveUpdate::Step(Box::new(step.clone()))),
        Ok(None) => None,
        Err(e) => Some(LiveUpdate::Failed(e.to_string())),
    }
}

/// Runs the whole trial (natively, on the worker thread), handing out each update as it comes:
/// the header, then each step as soon as it is computed.
#[cfg(not(target_arch = "wasm32"))]
fn run_trial(
    scenario: &Scenario,
    policy: &PolicySpec,
    settings: &RunSettings,
    steps: usize,
    mut send: impl FnMut(LiveUpdate) -> bool,
) {
    let mut r = match recorder(scenario, policy, settings, steps) {
        Ok(r) => r,
        Err(e) => {
            send(LiveUpdate::Failed(e));
            return;
        }
    };
    if !send(started(&r)) {
        return;
    }
    while let Some(u) = next_update(&mut r) {
        let failed = matches!(u, LiveUpdate::Failed(_));
        if !send(u) || failed {
            return;
        }
    }
    send(LiveUpdate::Finished);
}

impl LiveRun {
    /// Starts trial `settings.trial` of `settings.policy` on `scenario`.
    pub fn start(scenario: Arc<Scenario>, settings: RunSettings) -> Result<Self, AppError> {
        let policy = policy_of(&settings, &scenario)?;
        let steps = settings.steps.unwrap_or(scenario.steps);
        if steps == 0 {
            return Err(AppError::Usage(
                "steps: must be at least 1 (moves after the first observation)".into(),
            ));
        }
        #[cfg(not(target_arch = "wasm32"))]
        let inner = {
            let (tx, rx) = std::sync::mpsc::channel();
            let s = settings.clone();
            std::thread::Builder::new()
                .name("ergoscan-live".into())
                .spawn(move || run_trial(&scenario, &policy, &s, steps, |u| tx.send(u).is_ok()))
                .map_err(|e| AppError::Simulation(format!("cannot start a thread: {e}")))?;
            rx
        };
        #[cfg(target_arch = "wasm32")]
        let inner = Inner {
            recorder: Some(Box::new(
                recorder(&scenario, &policy, &settings, steps).map_err(AppError::Simulation)?,
            )),
            started: false,
        };
        Ok(Self {
            settings,
            steps,
            inner,
            finished: false,
        })
    }

    /// Whether the trial has ended (all steps delivered, or failed).
    pub fn is_finished(&self) -> bool {
        self.finished
    }

    /// The updates that are ready now (never waits).
    pub fn poll(&mut self) -> Vec<LiveUpdate> {
        let mut out = Vec::new();
        #[cfg(not(target_arch = "wasm32"))]
        while let Ok(u) = self.inner.try_recv() {
            out.push(u);
        }
        // One step per poll: a frame waits for one step of the trial at most.
        #[cfg(target_arch = "wasm32")]
        if let Some(r) = self.inner.recorder.as_mut() {
            if !self.inner.started {
                self.inner.started = true;
                out.push(started(r));
            } else {
                match next_update(r) {
                    Some(u) => {
                        if matches!(u, LiveUpdate::Failed(_)) {
                            self.inner.recorder = None;
                        }
                        out.push(u);
                    }
                    None => {
                        self.inner.recorder = None;
                        out.push(LiveUpdate::Finished);
                    }
                }
            }
        }
        if out
            .iter()
            .any(|u| matches!(u, LiveUpdate::Finished | LiveUpdate::Failed(_)))
        {
            self.finished = true;
        }
        out
    }

    /// Waits for the next update (scripted runs and tests); `None` once finished.
    #[cfg(not(target_arch = "wasm32"))]
    pub fn wait(&mut self) -> Option<LiveUpdate> {
        if self.finished {
            return None;
        }
        let u = self.inner.recv().ok()?;
        if matches!(u, LiveUpdate::Finished | LiveUpdate::Failed(_)) {
            self.finished = true;
        }
        Some(u)
    }
}
