//! `ergoscan plan` (not built yet; see the issue that owns it).

use super::error::CliError;

#[derive(clap::Args)]
pub struct Args {}

pub fn run(_args: Args) -> Result<(), CliError> {
    Err(CliError::new("plan is not built yet"))
}
