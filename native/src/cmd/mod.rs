//! One module per subcommand. Each has `Args` (clap) and `run(Args) -> Result<(), CliError>`.

pub mod chain;
pub mod detect;
mod detect_scans;
pub mod error;
pub mod graph;
pub mod output;
pub mod plan;
pub mod render;
pub mod scenario_arg;
pub mod simulate;
pub mod slem_study;
mod stages;
pub mod stdout;
pub mod view;
