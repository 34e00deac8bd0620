//! Errors of the simulation: a scenario (or study parameter) that cannot be used, a run that failed,
//! an episode file that cannot be read. Every variant names the file, field, region, trial or step.

/// A scenario file, built-in scenario or study parameter that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// Not JSON, a missing or unknown field, a value of the wrong type (serde's message names it).
    #[error("{source_name}: {message}")]
    Parse {
        source_name: String,
        message: String,
    },
    /// The `format` field is not `ergoscan-scenario`.
    #[error("{source_name}: format is {found:?}, expected \"ergoscan-scenario\"")]
    Format { source_name: String, found: String },
    /// A scenario file of a version this build does not read.
    #[error(
        "{source_name}: version {found} is not supported (this build reads version {supported})"
    )]
    Version {
        source_name: String,
        found: u32,
        supported: u32,
    },
    /// A field whose value is impossible (negative noise, a probability outside [0, 1], ...).
    #[error("{source_name}: {field}: {reason}")]
    Invalid {
        source_name: String,
        field: String,
        reason: String,
    },
    /// The structure is a mesh, but no mesh was given to build it from.
    #[error("{source_name}: structure is a mesh ({path}); give the mesh (e.g. --model PATH)")]
    MeshMissing { source_name: String, path: String },
    /// The reference model could not be indexed or a detector could not be made from it.
    #[error("{source_name}: {context}: {message}")]
    Detector {
        source_name: String,
        context: String,
        message: String,
    },
}

impl ScenarioError {
    pub(crate) fn invalid(
        source: &str,
        field: impl Into<String>,
        reason: impl Into<String>,
    ) -> Self {
        Self::Invalid {
            source_name: source.to_string(),
            field: field.into(),
            reason: reason.into(),
        }
    }
}

/// A failure while running trials.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// The detector rejected a scan.
    #[error("trial {trial}, step {step}, region {region}: detector: {message}")]
    Detector {
        trial: usize,
        step: usize,
        region: usize,
        message: String,
    },
    /// A policy could not choose its next region (a chain design or plan failed).
    #[error("trial {trial}, step {step}: policy {policy}: {message}")]
    Policy {
        trial: usize,
        step: usize,
        policy: String,
        message: String,
    },
    /// A policy chose a move the graph does not allow (a bug in the policy).
    #[error(
        "trial {trial}, step {step}: policy {policy} moved {from} -> {to}, which is not an edge"
    )]
    IllegalMove {
        trial: usize,
        step: usize,
        policy: String,
        from: usize,
        to: usize,
    },
}

/// An episode file that cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum EpisodeError {
    #[error("episode: {0}")]
    Io(#[from] std::io::Error),
    #[error("episode line {line}: {message}")]
    Json { line: usize, message: String },
    #[error("episode: format is {found:?}, expected \"ergoscan-episode\"")]
    Format { found: String },
    #[error("episode: version {found} is not supported (this build reads version {supported})")]
    Version { found: u32, supported: u32 },
    #[error("episode line {line}: {reason}")]
    Invalid { line: usize, reason: String },
    #[error("episode: empty (no header line)")]
    Empty,
}
