//! The live simulation: one trial of one policy, run step by step off the frame loop (a worker
//! thread natively; on the web, where there are no threads, a step between frames), its steps
//! arriving as [`EpisodeStep`]s. It is the same code as `ergoscan simulate --record`
//! (`ergoscan_core::sim::episode`), so the trajectory and scores are the recorded episode's.

use std::sync::Arc;

use ergoscan_core::sim::episode::{Episode, EpisodeStep};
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

#[cfg(target_arch = "wasm32")]
struct Inner {
    pending: std::collections::VecDeque<LiveUpdate>,
}

/// Runs the whole trial, handing out each update as it comes.
fn run_trial(
    scenario: &Scenario,
    policy: &PolicySpec,
    settings: &RunSettings,
    steps: usize,
    mut send: impl FnMut(LiveUpdate) -> bool,
) {
    match ergoscan_core::sim::episode::record(
        scenario,
        policy,
        settings.seed,
        settings.trial,
        steps,
    ) {
        Ok(mut episode) => {
            let steps = std::mem::take(&mut episode.steps);
            if !send(LiveUpdate::Started(Box::new(episode))) {
                return;
            }
            for s in steps {
                if !send(LiveUpdate::Step(Box::new(s))) {
                    return;
                }
            }
            send(LiveUpdate::Finished);
        }
        Err(e) => {
            send(LiveUpdate::Failed(e.to_string()));
        }
    }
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
        let inner = {
            let mut pending = std::collections::VecDeque::new();
            run_trial(&scenario, &policy, &settings, steps, |u| {
                pending.push_back(u);
                true
            });
            Inner { pending }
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
        #[cfg(target_arch = "wasm32")]
        if let Some(u) = self.inner.pending.pop_front() {
            out.push(u);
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
