//! Inspection scenarios, policies, the inspection study and recorded episodes (SPEC section 3.3).
//!
//! - [`scenario`]: the scenario file format and built-ins (`paper-tank`, `paper-tank-directed`), built
//!   into a [`Scenario`] once (reference index shared by every trial), which draws each trial's truth
//!   and priors ([`Scenario::draw_trial`]) and each visit's scan ([`Scenario::draw_scan`]).
//! - [`policy`]: the [`Policy`] trait and `random`, `greedy`, `ergodic`, `ergodic-exact`.
//! - [`trial`]: one trial, scored by BCE after every observation; [`TrialRun`] runs it step by step.
//! - [`study`]: many trials of several policies in parallel, summarised as the paper's tables.
//! - [`episode`]: one trial recorded step by step (JSON lines), read back for drawing;
//!   [`episode::Recorder`] records it live.
//! - [`geometry`]: I-beams and boxes as rectangles, sampled by area; [`seeds`]: the RNG streams.

mod backend;
pub mod episode;
pub mod error;
pub mod geometry;
pub mod planning;
pub mod policy;
pub mod reading;
pub mod readings;
pub mod scenario;
pub mod score;
pub mod seeds;
pub mod study;
pub mod trial;

pub use error::{EpisodeError, ScenarioError, SimError};
pub use planning::{PlannerSpec, RegionWeight, TargetFloor};
pub use policy::{Choice, ErgodicOptions, MethodName, Policy, PolicySpec, PolicyView};
pub use reading::Reading;
pub use scenario::{Scenario, ScenarioFile, TrialSetup};
pub use study::{StudyConfig, StudyResult, run_study};
pub use trial::{StepEvent, TrialOptions, TrialOutcome, TrialRun, run_trial};
