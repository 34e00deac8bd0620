//! `ergoscan plan`: a sequence of regions from the current one, by rollouts of a designed chain
//! (SPEC 2.4) or by the exact TV-optimal search on the graph (`--exact`).

use super::chain::{Designed, GraphTarget, SolverArg, design_any, parse_method};
use super::error::CliError;
use super::stdout::emit;
use ergoscan_core::sequencer::plan::exact::MAX_EXACT_HORIZON;
use ergoscan_core::sequencer::{ChainMethod, exact_plan, rollout_plan, rollout_plan_sparse};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub input: GraphTarget,
    /// The current region (index or name): the first of the sequence.
    #[arg(long, value_name = "R")]
    pub from: String,
    /// Number of regions in the sequence, the current one included (the paper's K).
    #[arg(long, value_name = "K")]
    pub horizon: usize,
    /// Number of rollouts of the chain (the best is kept).
    #[arg(long, value_name = "M", default_value_t = 1000)]
    pub rollouts: usize,
    /// The exact TV-optimal walk on the graph (branch and bound, no chain) instead of rollouts.
    #[arg(long)]
    pub exact: bool,
    /// Seed of the rollouts.
    #[arg(long, value_name = "S", default_value_t = 0)]
    pub seed: u64,
    /// Chain design the rollouts sample from.
    #[arg(long, value_parser = parse_method, default_value = "mub")]
    pub method: ChainMethod,
    /// Solver for fmrmc, ub, mub and demc.
    #[arg(long, value_enum, default_value = "auto")]
    pub solver: SolverArg,
    /// Print JSON: {"sequence", "tv", "planner"}.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: Args) -> Result<(), CliError> {
    let (graph, w) = args.input.load()?;
    let from = graph.find_region(&args.from).ok_or_else(|| {
        CliError::new(format!(
            "--from: no region {:?} (regions are 0..{} or their names)",
            args.from,
            graph.len()
        ))
    })?;
    if args.horizon == 0 {
        return Err(CliError::new(
            "--horizon must be at least 1 (the sequence includes the current region)",
        ));
    }
    if args.rollouts == 0 {
        return Err(CliError::new("--rollouts must be at least 1"));
    }
    let (plan, planner) = if args.exact {
        if args.horizon > MAX_EXACT_HORIZON {
            return Err(CliError::new(format!(
                "--horizon: the exact search takes at most {MAX_EXACT_HORIZON}"
            )));
        }
        let plan =
            exact_plan(&graph, &w, from, args.horizon).map_err(|e| CliError::new(e.to_string()))?;
        (plan, "exact".to_string())
    } else {
        let mut rng = ChaCha8Rng::seed_from_u64(args.seed);
        let plan = match design_any(&graph, &w, args.method, args.solver)?.0 {
            Designed::Dense(chain) => {
                rollout_plan(&chain.p, &w, from, args.horizon, args.rollouts, &mut rng)
            }
            Designed::Sparse(design) => rollout_plan_sparse(
                &design.chain,
                &w,
                from,
                args.horizon,
                args.rollouts,
                &mut rng,
            ),
        };
        (plan, format!("rollouts:{}", args.method.short_name()))
    };
    if args.json {
        let doc = serde_json::json!({
            "sequence": plan.sequence,
            "tv": plan.tv,
            "planner": planner,
        });
        return emit(&format!("{doc}\n"));
    }
    let labels: Vec<String> = plan
        .sequence
        .iter()
        .map(|&r| match graph.name(r) {
            Some(name) => name.to_string(),
            None => r.to_string(),
        })
        .collect();
    let planner_text = if args.exact {
        "exact search".to_string()
    } else {
        format!(
            "best of {} rollouts of the {} chain (seed {})",
            args.rollouts,
            args.method.long_name(),
            args.seed
        )
    };
    emit(&format!(
        "sequence  {}\nTV        {:.6}\nplanner   {planner_text}\n",
        labels.join(" "),
        plan.tv
    ))
}
