//! `ergoscan`: the command line of ergoscan. A thin layer over `ergoscan-core`: it parses flags,
//! reads and writes files, and turns every error into one clear line on stderr and exit code 2.

mod allocator;
mod blas;
mod cmd;
mod vulkan_env;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "ergoscan",
    version,
    about = "Plan and score robot inspections of confined spaces"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run the Bayesian anomaly detector: reference model + scans -> per-point beliefs.
    Detect(cmd::detect::Args),
    /// Design a Markov chain on a region graph whose stationary distribution is a target.
    Chain(cmd::chain::Args),
    /// Generate a large region graph (a ship's double bottom, a random geometric graph) as JSON.
    Graph(cmd::graph::Args),
    /// Plan a sequence of regions from a chain (rollouts) or by exact search.
    Plan(cmd::plan::Args),
    /// The paper's SLEM study (figures 3 and 4).
    SlemStudy(cmd::slem_study::Args),
    /// Simulate inspections: the paper's study (tables I and II) or one recorded episode.
    Simulate(Box<cmd::simulate::Args>),
    /// Render beliefs, a scenario or an episode offscreen to PNG.
    Render(cmd::render::Args),
    /// The interactive viewer: episodes, live simulations and belief clouds in a window.
    View(cmd::view::Args),
}

fn main() -> ExitCode {
    blas::ensure_safe_kernels();
    blas::stop_idle_threads();
    vulkan_env::quiet_headless_device_select();
    // a malformed LAS/LAZ/E57 file may panic inside its reader crate: that panic becomes the one
    // error line below, without the default hook's message above it
    ergoscan_core::io::guard::install_quiet_panic_hook();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Detect(args) => cmd::detect::run(args),
        Command::Chain(args) => cmd::chain::run(args),
        Command::Graph(args) => cmd::graph::run(args),
        Command::Plan(args) => cmd::plan::run(args),
        Command::SlemStudy(args) => cmd::slem_study::run(args),
        Command::Simulate(args) => cmd::simulate::run(*args),
        Command::Render(args) => cmd::render::run(args),
        Command::View(args) => cmd::view::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err}");
            ExitCode::from(2)
        }
    }
}
