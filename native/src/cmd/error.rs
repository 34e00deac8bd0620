//! The error every subcommand returns; `main` prints it as one line and exits with code 2.

/// A failure, already worded for the user (it names the file, field or region at fault).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct CliError(pub String);

impl CliError {
    pub fn new(msg: impl Into<String>) -> Self {
        Self(msg.into())
    }
}
