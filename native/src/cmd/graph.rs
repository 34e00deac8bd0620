//! `ergoscan graph`: generate a large region graph (a ship's double bottom or a random geometric
//! graph) and write it in the region-graph JSON format (docs/FORMATS.md).

use super::error::CliError;
use super::output::write_atomic;
use super::stdout::emit;
use ergoscan_core::sequencer::RegionGraph;
use ergoscan_core::sequencer::graph::{DoubleBottom, RandomGeometric};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(subcommand)]
    pub kind: Kind,
}

#[derive(clap::Subcommand, Debug)]
pub enum Kind {
    /// A double bottom: bays × (sides × frames) cells joined through openings to their neighbours.
    DoubleBottom(DoubleBottomArgs),
    /// Random points in a square, pairs closer than a radius joined.
    Geometric(GeometricArgs),
}

/// Flags every generator takes.
#[derive(clap::Args, Debug)]
pub struct Common {
    /// Probability that an opening is one-way (its direction at random).
    #[arg(long, value_name = "P", default_value_t = 0.1)]
    pub one_way: f64,
    /// Seed: the same flags and seed give the same graph.
    #[arg(long, value_name = "S", default_value_t = 0)]
    pub seed: u64,
    /// Output file (JSON); without it the graph goes to stdout.
    #[arg(long, value_name = "G.json")]
    pub out: Option<PathBuf>,
}

#[derive(clap::Args, Debug)]
pub struct DoubleBottomArgs {
    /// Cells along the ship (between floors).
    #[arg(long, default_value_t = 20)]
    pub bays: usize,
    /// Cells across each half (between side girders).
    #[arg(long, default_value_t = 5)]
    pub frames: usize,
    /// Halves (split by the centre girder).
    #[arg(long, default_value_t = 2)]
    pub sides: usize,
    /// Bay length along the ship, metres.
    #[arg(long, value_name = "M", default_value_t = 2.4)]
    pub bay_length: f64,
    /// Cell width across the ship, metres.
    #[arg(long, value_name = "M", default_value_t = 3.0)]
    pub cell_width: f64,
    /// Probability that neighbouring cells have an opening (beyond a spanning tree that keeps
    /// every cell reachable; through the centre girder half this).
    #[arg(long, value_name = "P", default_value_t = 0.7)]
    pub open: f64,
    /// Also write an inspection scenario on this graph (`ergoscan simulate --scenario FILE`): one
    /// I-beam per cell, cube anomalies at random (docs/FORMATS.md, "Generated graphs").
    #[arg(long, value_name = "S.json")]
    pub scenario: Option<PathBuf>,
    #[command(flatten)]
    pub common: Common,
}

#[derive(clap::Args, Debug)]
pub struct GeometricArgs {
    /// Number of regions.
    #[arg(long, default_value_t = 1000)]
    pub regions: usize,
    /// Mean number of neighbours (sets the joining radius).
    #[arg(long, default_value_t = 6.0)]
    pub degree: f64,
    /// Side of the square, metres.
    #[arg(long, value_name = "M", default_value_t = 100.0)]
    pub size: f64,
    #[command(flatten)]
    pub common: Common,
}

pub fn run(args: Args) -> Result<(), CliError> {
    let mut scenario_out = None;
    let (graph, common) = match args.kind {
        Kind::DoubleBottom(a) => {
            scenario_out = a.scenario.clone();
            let spec = DoubleBottom {
                bays: a.bays,
                frames: a.frames,
                sides: a.sides,
                bay_length: a.bay_length,
                cell_width: a.cell_width,
                open: a.open,
                one_way: a.common.one_way,
                seed: a.common.seed,
            };
            (spec.generate(), a.common)
        }
        Kind::Geometric(a) => {
            let spec = RandomGeometric {
                regions: a.regions,
                degree: a.degree,
                size: a.size,
                one_way: a.common.one_way,
                seed: a.common.seed,
            };
            (spec.generate(), a.common)
        }
    };
    let graph = graph.map_err(|e| CliError::new(format!("ergoscan graph: --{e}")))?;
    if let Some(path) = &scenario_out {
        let text = serde_json::to_string_pretty(&ship_scenario(&graph, common.seed))
            .map_err(|e| CliError::new(format!("{}: {e}", path.display())))?;
        write_atomic(path, (text + "\n").as_bytes())?;
        eprintln!("{}: scenario on {} cells", path.display(), graph.len());
    }
    let json = graph.to_json() + "\n";
    match &common.out {
        Some(path) => {
            write_atomic(path, json.as_bytes())?;
            eprintln!("{}: {}", path.display(), summary(&graph));
            Ok(())
        }
        None => emit(&json),
    }
}

/// An inspection scenario on a generated double bottom (metres): one I-beam (2 m long, 0.3 m
/// high) per cell at its centre, 200 reference points each, 100 scanned per visit with the paper's
/// noise scaled to metres (σ ≈ 6 mm), a 0.1 m cube on top of a beam as the anomaly, present with
/// probability U[0.25, 0.75] per cell and trial, 50 moves per trial.
fn ship_scenario(graph: &RegionGraph, seed: u64) -> serde_json::Value {
    let regions: Vec<serde_json::Value> = (0..graph.len())
        .map(|i| {
            serde_json::json!({
                "name": graph.name(i).map_or_else(|| i.to_string(), str::to_string),
                "position": graph.position(i).unwrap_or([0.0; 3]),
            })
        })
        .collect();
    let mut two_way = Vec::new();
    let mut edges = Vec::new();
    for (a, b) in graph.edges() {
        if graph.has_edge(b, a) {
            if a < b {
                two_way.push([a, b]);
            }
        } else {
            edges.push([a, b]);
        }
    }
    serde_json::json!({
        "format": "ergoscan-scenario",
        "version": 1,
        "name": format!("double-bottom-{}", graph.len()),
        "units": "m",
        "description": "a generated double bottom (ergoscan graph double-bottom --scenario): one I-beam per cell",
        "structure": {
            "type": "i-beams",
            "beam": { "length": 2.0, "height": 0.3, "flange_width": 0.2,
                      "flange_thickness": 0.02, "web_thickness": 0.02 },
            "points_per_region": 200,
            "seed": seed,
        },
        "regions": regions,
        "graph": { "two_way": two_way, "edges": edges, "self_loops": graph.self_loops() },
        "detector": { "epsilon": 0.02 },
        "sensor": { "noise_variances": [4e-5, 4e-5, 4e-5], "points_per_visit": 100 },
        "anomaly": { "type": "cube-on-top", "size": 0.1, "points": 100, "skip_bottom": true },
        "trial": { "anomaly_probability": { "range": [0.25, 0.75] }, "prior": { "noise_sd": 0.2 } },
        "start": 0,
        "steps": 50,
    })
}

/// `1000 regions, 1480 pairs joined both ways, 160 one-way edges`.
fn summary(graph: &RegionGraph) -> String {
    let edges = graph.edges();
    let one_way = edges
        .iter()
        .filter(|&&(a, b)| !graph.has_edge(b, a))
        .count();
    let pairs = (edges.len() - one_way) / 2;
    format!(
        "{} regions, {pairs} pairs joined both ways, {one_way} one-way edges",
        graph.len()
    )
}
