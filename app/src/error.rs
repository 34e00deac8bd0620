//! The app's errors: each is one line naming the file, field or step at fault.

/// Why something the user asked for could not be done. The app shows it and keeps what it had.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AppError {
    /// A file could not be read or parsed (`file` is its name as the user gave it).
    #[error("{file}: {reason}")]
    File { file: String, reason: String },
    /// A file whose kind the app does not know.
    #[error(
        "{file}: not a file the viewer opens (expected an episode .jsonl, a scenario .json, a belief .ply, or a mesh with its scans)"
    )]
    UnknownKind { file: String },
    /// The simulation could not start or failed at a step.
    #[error("simulation: {0}")]
    Simulation(String),
    /// The GPU or the window could not be set up.
    #[error("{0}")]
    Gpu(String),
    /// Writing a screenshot failed.
    #[error("screenshot {file}: {reason}")]
    Screenshot { file: String, reason: String },
    /// A flag or action that does not fit what is open.
    #[error("{0}")]
    Usage(String),
}

impl AppError {
    pub fn file(file: impl Into<String>, reason: impl std::fmt::Display) -> Self {
        AppError::File {
            file: file.into(),
            reason: reason.to_string(),
        }
    }
}
