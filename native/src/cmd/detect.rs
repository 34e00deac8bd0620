//! `ergoscan detect` (issue 2).

use super::error::CliError;

#[derive(clap::Args)]
pub struct Args {}

pub fn run(_args: Args) -> Result<(), CliError> {
    Err(CliError::new("detect is not built yet"))
}
