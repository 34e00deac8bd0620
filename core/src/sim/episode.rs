//! Recorded episodes: one trial, step by step, for the renderer, the window and the web page.
//!
//! # Format (`ergoscan-episode`, version 1): JSON lines
//! Line 1 is the [`EpisodeHeader`]: `format`, `version`, the scenario (every reference point with its
//! normal and region, region names and positions, the graph, detector and sensor parameters), the
//! trial's truth (which regions are anomalous, the anomaly boxes and points), the policy, the seed, and
//! the initial belief of every reference point. Each following line is one [`EpisodeStep`]: step 0 is
//! the first observation at the start region, step `s` the observation after move `s`. A step holds the
//! region observed, the scan's points, the beliefs that changed (`indices` ascending, `values` after the
//! update), the region entropies and anomaly probabilities, the BCE so far, and the policy's decision
//! made after it (`next`, and for planners the target `w`, the chain `P` as rows — `chain_p[i][j]` is
//! the probability of moving from `j` to `i`, column-stochastic — and the planned sequence, whose first
//! element is the step's region). The last step has no decision.
//!
//! Numbers are written in the shortest form that reads back to the same `f64`, so a write/read round
//! trip is exact. [`read`] rejects another `format` or `version` with a clear error before it reads
//! the rest. To draw step `N`, use [`Episode::beliefs_at`] (the initial beliefs with the changes of
//! steps `0..=N` applied) or [`Episode::replay`] (every step in turn, without copying).
//!
//! To record live (a step per frame, or on a thread), use a [`Recorder`]: [`record`] is one run to
//! the end, so both give the same bytes.

use super::backend::DetectorParams;
use super::error::{EpisodeError, SimError};
use super::geometry::BoxShape;
use super::policy::{PlanRecord, PolicySpec};
use super::scenario::{Scenario, TrialSetup};
use super::score::DEFAULT_BCE_CLAMP;
use super::trial::{StepEvent, TrialOptions, TrialOutcome, TrialRun};
use serde::{Deserialize, Serialize};
use std::borrow::Cow;
use std::io::{BufRead, BufReader, Read, Write};

/// The `format` of an episode.
pub const EPISODE_FORMAT: &str = "ergoscan-episode";
/// The version this build reads and writes.
pub const EPISODE_VERSION: u32 = 1;

/// An episode: its header and its steps.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Episode {
    pub header: EpisodeHeader,
    pub steps: Vec<EpisodeStep>,
}

/// Line 1 of an episode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EpisodeHeader {
    pub format: String,
    pub version: u32,
    pub scenario: EpisodeScenario,
    pub truth: EpisodeTruth,
    /// The policy's label (`random`, `greedy`, `ergodic-mub`, ...).
    pub policy: String,
    pub policy_spec: PolicySpec,
    pub seed: u64,
    pub trial: usize,
    /// Moves after the first observation (the episode has `steps + 1` step lines).
    pub steps: usize,
    pub bce_clamp: f64,
    /// The belief of every reference point before the first observation.
    pub initial_beliefs: Vec<f64>,
}

/// Enough of the scenario to redraw it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EpisodeScenario {
    pub name: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub units: Option<String>,
    /// Every reference point (the regions' members index into this).
    pub points: Vec<[f64; 3]>,
    /// Unit normal of every reference point.
    pub normals: Vec<[f64; 3]>,
    pub regions: Vec<EpisodeRegion>,
    pub graph: EpisodeGraph,
    pub detector: DetectorParams,
    /// The sensor noise covariance (rows).
    pub noise_covariance: [[f64; 3]; 3],
    pub points_per_visit: usize,
    pub start: usize,
}

/// One region of an episode's scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EpisodeRegion {
    pub name: String,
    pub position: [f64; 3],
    /// Indices of its reference points.
    pub members: Vec<usize>,
}

/// The region graph: directed edges `[from, to]` (no self-loops) and whether staying is allowed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EpisodeGraph {
    pub edges: Vec<[usize; 2]>,
    pub self_loops: bool,
}

/// The trial's truth.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EpisodeTruth {
    pub anomalous: Vec<bool>,
    /// `a_i` per region.
    pub anomaly_probability: Vec<f64>,
    /// The prior per region.
    pub priors: Vec<f64>,
    /// The anomaly's box per region (`null` when clean).
    pub anomaly_boxes: Vec<Option<BoxShape>>,
    /// The anomaly's surface points per region (empty when clean).
    pub anomaly_points: Vec<Vec<[f64; 3]>>,
}

/// The beliefs one scan changed.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BeliefChanges {
    /// Reference point indices, ascending.
    pub indices: Vec<usize>,
    /// Their beliefs after the update.
    pub values: Vec<f64>,
}

/// What a planner planned (see [`PlanRecord`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EpisodePlan {
    pub target_w: Vec<f64>,
    /// The chain as rows: `chain_p[i][j]` = probability of moving from `j` to `i`. Left out on
    /// graphs above [`crate::sequencer::sparse::FIRST_ORDER_CROSSOVER`] regions, whose chains are
    /// sparse (`n²` numbers a step would dwarf the episode).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub chain_p: Option<Vec<Vec<f64>>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub slem: Option<f64>,
    /// The planned sequence; its first element is the step's region.
    pub sequence: Vec<usize>,
    pub tv: f64,
    pub all_known: bool,
    /// Whether the plan was made at this step (false: the robot follows an earlier plan).
    pub replanned: bool,
}

/// One observation and the decision after it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EpisodeStep {
    pub step: usize,
    pub region: usize,
    pub scan: Vec<[f64; 3]>,
    pub changed: BeliefChanges,
    pub region_entropy: Vec<f64>,
    pub region_probability: Vec<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bce_anomalous: Option<f64>,
    pub bce_all: f64,
    /// The region the policy chose next (`None` after the last move).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub next: Option<usize>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plan: Option<EpisodePlan>,
}

impl EpisodePlan {
    fn from_record(p: &PlanRecord) -> Self {
        Self {
            target_w: p.target_w.clone(),
            chain_p: p.chain.as_ref().map(|m| {
                (0..m.nrows())
                    .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
                    .collect()
            }),
            slem: p.slem,
            sequence: p.sequence.clone(),
            tv: p.tv,
            all_known: p.all_known,
            replanned: p.replanned,
        }
    }
}

/// The header of the episode of trial `setup.trial` (drawn by [`Scenario::draw_trial`] from `seed`)
/// of `policy` on `scenario`, with `steps` moves.
pub fn header(
    scenario: &Scenario,
    setup: &TrialSetup,
    policy: &PolicySpec,
    seed: u64,
    steps: usize,
) -> EpisodeHeader {
    let model = scenario.model();
    EpisodeHeader {
        format: EPISODE_FORMAT.into(),
        version: EPISODE_VERSION,
        scenario: EpisodeScenario {
            name: scenario.name.clone(),
            units: scenario.units.clone(),
            points: model.points.clone(),
            normals: model.normals.clone(),
            regions: scenario
                .regions
                .iter()
                .map(|r| EpisodeRegion {
                    name: r.name.clone(),
                    position: r.position,
                    members: r.members.clone(),
                })
                .collect(),
            graph: EpisodeGraph {
                edges: scenario.edges.iter().map(|&(a, b)| [a, b]).collect(),
                self_loops: scenario.self_loops,
            },
            detector: scenario.detector,
            noise_covariance: scenario.sensor.covariance,
            points_per_visit: scenario.sensor.points_per_visit,
            start: scenario.start,
        },
        truth: EpisodeTruth {
            anomalous: setup.anomalous.clone(),
            anomaly_probability: setup.anomaly_probability.clone(),
            priors: setup.priors.clone(),
            anomaly_boxes: setup.anomaly_box.clone(),
            anomaly_points: setup.anomaly_points.clone(),
        },
        policy: policy.label(),
        policy_spec: policy.clone(),
        seed,
        trial: setup.trial,
        steps,
        bce_clamp: DEFAULT_BCE_CLAMP,
        initial_beliefs: scenario.initial_beliefs(setup),
    }
}

/// The episode line of one step.
pub fn step_record(e: &StepEvent<'_>) -> EpisodeStep {
    EpisodeStep {
        step: e.step,
        region: e.region,
        scan: e.scan.to_vec(),
        changed: BeliefChanges {
            indices: e.changed.to_vec(),
            values: e.changed.iter().map(|&i| e.beliefs[i]).collect(),
        },
        region_entropy: e.region_entropy.to_vec(),
        region_probability: e.region_probability.to_vec(),
        bce_anomalous: e.bce_anomalous,
        bce_all: e.bce_all,
        next: e.choice.map(|c| c.next),
        plan: e
            .choice
            .and_then(|c| c.plan.as_ref())
            .map(EpisodePlan::from_record),
    }
}

/// An episode recorded as it runs: each [`step`](Self::step) runs one step of the trial and appends
/// its line; [`episode`](Self::episode) is the episode so far (complete once
/// [`is_done`](Self::is_done)). [`record`] is `new`, `step` until `None`, `into_episode`, so a live
/// episode equals the recorded one bit for bit.
///
/// The scenario is borrowed or owned, as for [`TrialRun`]: `Recorder<'static>` (from an owned
/// `Scenario`, a cheap clone) can be kept between frames or moved to a thread.
pub struct Recorder<'s> {
    run: TrialRun<'s>,
    episode: Episode,
}

impl<'s> Recorder<'s> {
    /// Checks `policy` against the scenario, draws trial `trial` from `seed`, writes the header and
    /// starts the trial (`steps` moves, the default BCE clamp). No step yet.
    pub fn new(
        scenario: impl Into<Cow<'s, Scenario>>,
        policy: &PolicySpec,
        seed: u64,
        trial: usize,
        steps: usize,
    ) -> Result<Self, SimError> {
        let scenario = scenario.into();
        policy.check(scenario.len())?;
        policy.check_graph(&scenario.graph)?;
        let setup = scenario.draw_trial(seed, trial);
        let header = header(&scenario, &setup, policy, seed, steps);
        let options = TrialOptions {
            steps,
            bce_clamp: DEFAULT_BCE_CLAMP,
        };
        let run = TrialRun::new(scenario, setup, seed, policy.build(), options)?;
        Ok(Self {
            run,
            episode: Episode {
                header,
                steps: Vec::with_capacity(steps + 1),
            },
        })
    }

    /// Runs the next step and appends its line; `Ok(None)` once every step is recorded (or after
    /// an error: see [`TrialRun`]).
    pub fn step(&mut self) -> Result<Option<&EpisodeStep>, SimError> {
        let Some(event) = self.run.step()? else {
            return Ok(None);
        };
        self.episode.steps.push(step_record(&event));
        Ok(self.episode.steps.last())
    }

    /// Whether every step is recorded (or a step failed).
    pub fn is_done(&self) -> bool {
        self.run.is_done()
    }

    /// The number of the step the next [`step`](Self::step) records.
    pub fn next_step(&self) -> usize {
        self.run.next_step()
    }

    /// The episode so far: the header and the steps recorded.
    pub fn episode(&self) -> &Episode {
        &self.episode
    }

    /// The trial being run.
    pub fn run(&self) -> &TrialRun<'s> {
        &self.run
    }

    /// The episode so far.
    pub fn into_episode(self) -> Episode {
        self.episode
    }

    /// The episode and the trial's outcome so far (see [`TrialRun::finish`]).
    pub fn finish(self) -> (Episode, TrialOutcome) {
        (self.episode, self.run.finish())
    }
}

/// Runs trial `trial` of `policy` on `scenario` and records it (a [`Recorder`] run to the end).
pub fn record(
    scenario: &Scenario,
    policy: &PolicySpec,
    seed: u64,
    trial: usize,
    steps: usize,
) -> Result<Episode, SimError> {
    let mut recorder = Recorder::new(scenario, policy, seed, trial, steps)?;
    while recorder.step()?.is_some() {}
    Ok(recorder.into_episode())
}

/// Writes an episode as JSON lines.
pub fn write(episode: &Episode, mut out: impl Write) -> std::io::Result<()> {
    serde_json::to_writer(&mut out, &episode.header)?;
    out.write_all(b"\n")?;
    for s in &episode.steps {
        serde_json::to_writer(&mut out, s)?;
        out.write_all(b"\n")?;
    }
    out.flush()
}

/// The episode as bytes (what [`write`] writes).
pub fn to_bytes(episode: &Episode) -> Vec<u8> {
    let mut v = Vec::new();
    // Writing to a Vec cannot fail.
    let _ = write(episode, &mut v);
    v
}

#[derive(Deserialize)]
struct Probe {
    format: Option<String>,
    version: Option<u32>,
}

/// Reads an episode written by [`write`], checking its format, version and consistency.
pub fn read(input: impl Read) -> Result<Episode, EpisodeError> {
    let reader = BufReader::new(input);
    let mut header: Option<EpisodeHeader> = None;
    let mut steps = Vec::new();
    for (i, line) in reader.lines().enumerate() {
        let line = line?;
        let number = i + 1;
        if line.trim().is_empty() {
            continue;
        }
        let json_err = |e: serde_json::Error| EpisodeError::Json {
            line: number,
            message: e.to_string(),
        };
        match &header {
            None => {
                let probe: Probe = serde_json::from_str(&line).map_err(json_err)?;
                match probe.format.as_deref() {
                    Some(EPISODE_FORMAT) => {}
                    other => {
                        return Err(EpisodeError::Format {
                            found: other.unwrap_or("(none)").to_string(),
                        });
                    }
                }
                match probe.version {
                    Some(EPISODE_VERSION) => {}
                    Some(v) => {
                        return Err(EpisodeError::Version {
                            found: v,
                            supported: EPISODE_VERSION,
                        });
                    }
                    None => {
                        return Err(EpisodeError::Invalid {
                            line: number,
                            reason: "no version".into(),
                        });
                    }
                }
                header = Some(serde_json::from_str(&line).map_err(json_err)?);
            }
            Some(_) => steps.push(serde_json::from_str::<EpisodeStep>(&line).map_err(json_err)?),
        }
    }
    let header = header.ok_or(EpisodeError::Empty)?;
    let episode = Episode { header, steps };
    episode.check()?;
    Ok(episode)
}

/// Reads an episode from bytes.
pub fn from_bytes(bytes: &[u8]) -> Result<Episode, EpisodeError> {
    read(bytes)
}

impl Episode {
    /// Checks that the steps fit the header (indices in range, lengths, step numbers in order).
    /// Errors give the line number of the step at fault (header = line 1).
    pub fn check(&self) -> Result<(), EpisodeError> {
        let h = &self.header;
        let sc = &h.scenario;
        let np = sc.points.len();
        let nr = sc.regions.len();
        let bad = |line: usize, reason: String| Err(EpisodeError::Invalid { line, reason });
        if sc.normals.len() != np || h.initial_beliefs.len() != np {
            return bad(
                1,
                format!(
                    "{np} points, {} normals, {} initial beliefs",
                    sc.normals.len(),
                    h.initial_beliefs.len()
                ),
            );
        }
        for (r, reg) in sc.regions.iter().enumerate() {
            if let Some(&m) = reg.members.iter().find(|&&m| m >= np) {
                return bad(1, format!("region {r} names point {m} of {np}"));
            }
        }
        if sc.graph.edges.iter().any(|e| e[0] >= nr || e[1] >= nr) {
            return bad(1, "an edge names a region that does not exist".into());
        }
        let t = &h.truth;
        if t.anomalous.len() != nr
            || t.priors.len() != nr
            || t.anomaly_points.len() != nr
            || t.anomaly_boxes.len() != nr
        {
            return bad(
                1,
                format!("the truth does not have one entry per region ({nr})"),
            );
        }
        for (k, s) in self.steps.iter().enumerate() {
            let line = k + 2;
            if s.step != k {
                return bad(line, format!("step {} where step {k} was expected", s.step));
            }
            if s.region >= nr || s.next.is_some_and(|n| n >= nr) {
                return bad(line, "a region that does not exist".into());
            }
            if s.changed.indices.len() != s.changed.values.len() {
                return bad(
                    line,
                    "changed.indices and changed.values differ in length".into(),
                );
            }
            if s.changed.indices.windows(2).any(|w| w[0] >= w[1])
                || s.changed.indices.last().is_some_and(|&i| i >= np)
            {
                return bad(
                    line,
                    "changed.indices must be ascending indices of reference points".into(),
                );
            }
            if s.region_entropy.len() != nr || s.region_probability.len() != nr {
                return bad(
                    line,
                    format!("region_entropy/region_probability must have {nr} values"),
                );
            }
        }
        Ok(())
    }

    /// The beliefs after step `step`'s observation (`None` when there is no such step).
    pub fn beliefs_at(&self, step: usize) -> Option<Vec<f64>> {
        if step >= self.steps.len() {
            return None;
        }
        let mut b = self.header.initial_beliefs.clone();
        for s in &self.steps[..=step] {
            apply(&mut b, &s.changed);
        }
        Some(b)
    }

    /// Replays the beliefs step by step without copying them: each `next` applies one step.
    pub fn replay(&self) -> BeliefReplay<'_> {
        BeliefReplay {
            episode: self,
            beliefs: self.header.initial_beliefs.clone(),
            next: 0,
        }
    }
}

fn apply(beliefs: &mut [f64], changes: &BeliefChanges) {
    for (&i, &v) in changes.indices.iter().zip(&changes.values) {
        if let Some(b) = beliefs.get_mut(i) {
            *b = v;
        }
    }
}

/// Steps through an episode's beliefs (see [`Episode::replay`]).
pub struct BeliefReplay<'a> {
    episode: &'a Episode,
    beliefs: Vec<f64>,
    next: usize,
}

impl BeliefReplay<'_> {
    /// The beliefs before the first observation, or after the last step applied.
    pub fn beliefs(&self) -> &[f64] {
        &self.beliefs
    }

    /// Applies the next step; returns it and the beliefs after it, or `None` at the end.
    #[allow(clippy::should_implement_trait)]
    pub fn next(&mut self) -> Option<(&EpisodeStep, &[f64])> {
        let s = self.episode.steps.get(self.next)?;
        apply(&mut self.beliefs, &s.changed);
        self.next += 1;
        Some((s, &self.beliefs))
    }
}
