//! `ergoscan chain`: design a Markov chain on a region graph with a target stationary distribution.
//!
//! Also holds what `plan` shares with it: reading the graph (`--graph`), the target (`--target`)
//! and the solver choice.

use super::error::CliError;
use super::stdout::emit;
use ergoscan_core::sequencer::sparse::{
    Certificate, FIRST_ORDER_CROSSOVER, FirstOrderOptions, SparseDesign, design_sparse,
};
use ergoscan_core::sequencer::{
    Chain, ChainMethod, DesignOptions, RegionGraph, SolverChoice, design_chain, normalise_target,
};
use std::fmt::Write as _;
use std::time::Instant;

/// `--solver`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum SolverArg {
    /// The dense interior-point solver (Clarabel if it fails) up to the measured crossover, the
    /// first-order solver above it (for the designs it handles).
    Auto,
    /// The dense interior-point solver only.
    Dense,
    /// Clarabel only.
    Clarabel,
    /// The first-order, matrix-free solver (mh, fmrmc, ub, mub, demc; graphs with self-loops; ub
    /// over the reversible chains only).
    FirstOrder,
}

impl SolverArg {
    /// The dense solver choice (`FirstOrder` is not one: callers check [`SolverArg::first_order`]).
    pub fn choice(self) -> SolverChoice {
        match self {
            SolverArg::Auto | SolverArg::FirstOrder => SolverChoice::DenseWithFallback,
            SolverArg::Dense => SolverChoice::Dense,
            SolverArg::Clarabel => SolverChoice::Clarabel,
        }
    }

    /// Whether a design on `graph` goes to the first-order solver (every method: the upper bound
    /// too, over the reversible chains).
    pub fn first_order(self, graph: &RegionGraph) -> bool {
        match self {
            SolverArg::FirstOrder => true,
            SolverArg::Auto => graph.len() > FIRST_ORDER_CROSSOVER && graph.self_loops(),
            SolverArg::Dense | SolverArg::Clarabel => false,
        }
    }
}

/// A chain from either solver.
pub enum Designed {
    Dense(Chain),
    Sparse(SparseDesign),
}

/// Designs the chain with the solver `--solver` picks, timing it.
pub fn design_any(
    graph: &RegionGraph,
    w: &[f64],
    method: ChainMethod,
    solver: SolverArg,
) -> Result<(Designed, f64), CliError> {
    if !solver.first_order(graph) {
        let (chain, seconds) = design_timed(graph, w, method, solver)?;
        return Ok((Designed::Dense(chain), seconds));
    }
    let start = Instant::now();
    let design = design_sparse(graph, w, method, &FirstOrderOptions::default())
        .map_err(|e| CliError::new(e.to_string()))?;
    let seconds = start.elapsed().as_secs_f64();
    let unreached = design.chain.unreached_regions();
    if !unreached.is_empty() {
        let list: Vec<String> = unreached.iter().take(10).map(|&i| graph.label(i)).collect();
        eprintln!(
            "warning: the {} chain is reducible (SLEM {:.9}): region 0 and {} region(s) ({}{}) do not \
             reach each other, so its visit frequencies do not converge to the target",
            method.long_name(),
            design.slem,
            unreached.len(),
            list.join(", "),
            if unreached.len() > 10 { ", ..." } else { "" }
        );
    }
    Ok((Designed::Sparse(design), seconds))
}

/// Flags shared by `chain` and `plan`: the graph and the target.
#[derive(clap::Args, Debug)]
pub struct GraphTarget {
    /// Region graph: a JSON file (see docs/FORMATS.md, "Region graph"), or `builtin:tank-grid` /
    /// `builtin:tank-grid-directed` (SPEC 3.1).
    #[arg(long, value_name = "G.json")]
    pub graph: String,
    /// Target distribution: one positive weight per region, comma-separated (normalised here),
    /// `uniform`, or `@FILE`: the weights from a text file, separated by commas, spaces or new
    /// lines (for thousands of regions, whose list is longer than a command line may be).
    #[arg(long, value_name = "w0,w1,...", allow_hyphen_values = true)]
    pub target: String,
    /// Forbid staying in a region (overrides the file's `self_loops`).
    #[arg(long)]
    pub no_self_loops: bool,
}

impl GraphTarget {
    /// The graph and the normalised target.
    pub fn load(&self) -> Result<(RegionGraph, Vec<f64>), CliError> {
        let mut graph = load_graph(&self.graph)?;
        if self.no_self_loops {
            graph = graph.with_self_loops(false);
        }
        let w = match self.target.strip_prefix('@') {
            Some(file) => {
                let text = std::fs::read_to_string(file).map_err(|e| {
                    CliError::new(format!("--target: cannot read weights file {file}: {e}"))
                })?;
                let list = text
                    .split(|c: char| c == ',' || c.is_whitespace())
                    .filter(|t| !t.is_empty())
                    .collect::<Vec<_>>()
                    .join(",");
                parse_target(&list, graph.len())
                    .map_err(|e| CliError::new(format!("{file}: {}", e.0)))?
            }
            None => parse_target(&self.target, graph.len())?,
        };
        Ok((graph, w))
    }
}

/// Reads `--graph`.
pub fn load_graph(spec: &str) -> Result<RegionGraph, CliError> {
    match spec {
        "builtin:tank-grid" => return Ok(RegionGraph::tank_grid(false)),
        "builtin:tank-grid-directed" => return Ok(RegionGraph::tank_grid(true)),
        _ if spec.starts_with("builtin:") => {
            return Err(CliError::new(format!(
                "--graph: unknown built-in graph {spec:?} (expected builtin:tank-grid or builtin:tank-grid-directed)"
            )));
        }
        _ => {}
    }
    let text = std::fs::read_to_string(spec)
        .map_err(|e| CliError::new(format!("cannot read graph file {spec}: {e}")))?;
    RegionGraph::from_json(&text).map_err(|e| CliError::new(format!("{spec}: {e}")))
}

/// Parses `--target` (`w0,w1,...` or `uniform`) for `n` regions and normalises it.
pub fn parse_target(text: &str, n: usize) -> Result<Vec<f64>, CliError> {
    let weights: Vec<f64> = if text.trim().eq_ignore_ascii_case("uniform") {
        vec![1.0; n]
    } else {
        text.split(',')
            .enumerate()
            .map(|(i, s)| {
                s.trim().parse::<f64>().map_err(|_| {
                    CliError::new(format!(
                        "--target: weight {i} ({:?}) is not a number",
                        s.trim()
                    ))
                })
            })
            .collect::<Result<_, _>>()?
    };
    normalise_target(&weights, n).map_err(|e| CliError::new(format!("--target: {e}")))
}

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub input: GraphTarget,
    /// Design: Metropolis-Hastings, FMRMC, upper bound, modified upper bound (the paper's).
    #[arg(long, value_parser = parse_method, default_value = "mub")]
    pub method: ChainMethod,
    /// SDP solver for fmrmc, ub and mub.
    #[arg(long, value_enum, default_value = "auto")]
    pub solver: SolverArg,
    /// Print JSON: {"method", "P" (rows, P[i][j] = from j to i), "slem", "objective", "solve_seconds"}.
    #[arg(long)]
    pub json: bool,
}

/// clap parser for `--method`.
pub fn parse_method(s: &str) -> Result<ChainMethod, String> {
    s.parse()
}

/// Designs the chain, timing the design (solve, clean-up, checks, SLEM).
pub fn design_timed(
    graph: &RegionGraph,
    w: &[f64],
    method: ChainMethod,
    solver: SolverArg,
) -> Result<(Chain, f64), CliError> {
    let opts = DesignOptions {
        solver: solver.choice(),
        ..DesignOptions::default()
    };
    let start = Instant::now();
    let chain = design_chain(graph, w, method, &opts).map_err(|e| CliError::new(e.to_string()))?;
    let seconds = start.elapsed().as_secs_f64();
    let unreached = chain.unreached_regions();
    if !unreached.is_empty() {
        let list: Vec<String> = unreached.iter().map(|&i| graph.label(i)).collect();
        eprintln!(
            "warning: the {} chain is reducible (SLEM {:.6}): region 0 and region(s) {} do not reach each other, \
             so its visit frequencies do not converge to the target",
            method.long_name(),
            chain.slem,
            list.join(", ")
        );
    }
    Ok((chain, seconds))
}

pub fn run(args: Args) -> Result<(), CliError> {
    let (graph, w) = args.input.load()?;
    let (chain, seconds) = match design_any(&graph, &w, args.method, args.solver)? {
        (Designed::Dense(chain), seconds) => (chain, seconds),
        (Designed::Sparse(design), seconds) => {
            return print_sparse(&graph, &design, seconds, args.json);
        }
    };
    let n = graph.len();
    let rows: Vec<Vec<f64>> = (0..n)
        .map(|i| (0..n).map(|j| chain.p[(i, j)]).collect())
        .collect();
    if args.json {
        let doc = serde_json::json!({
            "method": chain.method.short_name(),
            "P": rows,
            "slem": chain.slem,
            "objective": chain.objective,
            "solve_seconds": seconds,
        });
        return emit(&format!("{doc}\n"));
    }
    let mut t = String::new();
    let _ = writeln!(
        t,
        "method     {} ({})",
        chain.method.long_name(),
        chain.method.short_name()
    );
    let _ = writeln!(t, "regions    {n}");
    let _ = writeln!(t, "SLEM       {:.9}", chain.slem);
    let _ = writeln!(t, "objective  {:.9}", chain.objective);
    let _ = writeln!(
        t,
        "solver     {} ({} iterations, {:.2} ms)",
        chain.solver.name(),
        chain.iterations,
        seconds * 1e3
    );
    let _ = writeln!(
        t,
        "P[i][j] = probability of moving from region j (column) to region i (row):"
    );
    let _ = write!(t, "{:>6}", "");
    for j in 0..n {
        let _ = write!(t, " {:>7}", graph_label(&graph, j));
    }
    t.push('\n');
    for (i, row) in rows.iter().enumerate() {
        let _ = write!(t, "{:>6}", graph_label(&graph, i));
        for v in row {
            if *v == 0.0 {
                let _ = write!(t, " {:>7}", ".");
            } else {
                let _ = write!(t, " {v:>7.4}");
            }
        }
        t.push('\n');
    }
    emit(&t)
}

/// The first-order solver's chain: a summary (its entries with `--json`, as `[i, j, P_ij]`).
fn print_sparse(
    graph: &RegionGraph,
    d: &SparseDesign,
    seconds: f64,
    json: bool,
) -> Result<(), CliError> {
    let n = graph.len();
    let (bound, certified, why) = match &d.certificate {
        Certificate::ClosedForm => (None, false, "closed form".to_string()),
        Certificate::LowerBound { bound } => (Some(*bound), true, String::new()),
        Certificate::NotCertified {
            why,
            restricted_bound,
        } => (*restricted_bound, false, why.clone()),
    };
    if json {
        let entries: Vec<(usize, usize, f64)> = (0..n)
            .flat_map(|j| {
                let (rows, values) = d.chain.column(j);
                rows.iter()
                    .zip(values)
                    .map(move |(&i, &v)| (i, j, v))
                    .collect::<Vec<_>>()
            })
            .collect();
        let doc = serde_json::json!({
            "method": d.method.short_name(),
            "solver": "first-order",
            "regions": n,
            "P_entries": entries,
            "slem": d.slem,
            "slem_residual": d.slem_residual,
            "objective": d.objective,
            "lower_bound": bound,
            "certified": certified,
            "relative_gap": d.relative_gap(),
            "metropolis_slem": d.metropolis_slem,
            "metropolis_objective": d.metropolis_objective,
            "fell_back_to_metropolis": d.fell_back,
            "metropolis_share": d.metropolis_share,
            "iterations": d.iterations,
            "solve_seconds": seconds,
        });
        return emit(&format!("{doc}\n"));
    }
    let mut t = String::new();
    let _ = writeln!(
        t,
        "method     {} ({})",
        d.method.long_name(),
        d.method.short_name()
    );
    let _ = writeln!(t, "regions    {n} ({} entries of P)", d.chain.nnz());
    let _ = writeln!(
        t,
        "SLEM       {:.9} (Ritz residual {:.1e})",
        d.slem, d.slem_residual
    );
    let _ = writeln!(
        t,
        "objective  {:.9} (Metropolis-Hastings {:.9})",
        d.objective, d.metropolis_objective
    );
    match (&d.certificate, d.relative_gap()) {
        (Certificate::LowerBound { bound }, Some(gap)) => {
            let _ = writeln!(
                t,
                "bound      optimum ≥ {bound:.9} (gap {:.2e} of 1 − objective)",
                gap
            );
        }
        _ => {
            let _ = write!(t, "bound      not certified: {why}");
            if let Some(b) = bound {
                let _ = write!(t, " (over them, optimum ≥ {b:.9})");
            }
            t.push('\n');
        }
    }
    let _ = writeln!(
        t,
        "MH SLEM    {:.9}{}",
        d.metropolis_slem,
        if d.fell_back {
            " (no better chain found: this is Metropolis-Hastings's)"
        } else {
            ""
        }
    );
    if d.metropolis_share > 0.0 {
        let _ = writeln!(
            t,
            "mixed      the solver's chain was reducible: this is {:.2} of it and {:.2} of \
             Metropolis-Hastings's, so that every region is reached",
            1.0 - d.metropolis_share,
            d.metropolis_share
        );
    }
    let _ = writeln!(
        t,
        "solver     first-order ({} iterations, {:.2} ms)",
        d.iterations,
        seconds * 1e3
    );
    emit(&t)
}

/// A short column label: the name (up to 7 characters) or the index.
fn graph_label(graph: &RegionGraph, i: usize) -> String {
    match graph.name(i) {
        Some(name) => name.chars().take(7).collect(),
        None => i.to_string(),
    }
}
