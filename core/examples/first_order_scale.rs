//! Single timed runs of the first-order chain designs (issue 14), for the README's table: the same
//! graphs and targets as the `crossover`, `first-order` and `plan-sparse` groups of
//! `core/benches/sequencer.rs`, one run each (the 10,000-region group takes criterion ten samples).
//!
//! `cargo run --release -p ergoscan-core --no-default-features --example first_order_scale -- WHAT`
//! with `WHAT` one of
//! - `grids`: FMRMC on square grids of 9 to 100 regions by the dense and the first-order solver
//!   (time each, and the first-order SLEM's distance to the dense optimum relative to `1 − SLEM`);
//! - `ship BAYS [METHOD]`: a double bottom of `BAYS × 10 × 2` cells (seed 1), a random target
//!   (seed 5): time, SLEM, Metropolis-Hastings's SLEM, the certificate;
//! - `geometric N`: the same on a random geometric graph of `N` regions (degree 6, seed 1);
//! - `rollouts BAYS`: the receding-horizon step (1000 rollouts of 10) from the FMRMC chain;
//! - `crossover BAYS...`: FMRMC on double bottoms of `BAYS × 10 × 2` cells by both solvers (time,
//!   SLEM each; what `--solver auto`'s crossover is measured from).

use ergoscan_core::sequencer::graph::{DoubleBottom, RandomGeometric};
use ergoscan_core::sequencer::sparse::{
    Certificate, FirstOrderOptions, SparseDesign, design_sparse,
};
use ergoscan_core::sequencer::{
    ChainMethod, DesignOptions, RegionGraph, design_chain, rollout_plan_sparse,
};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::time::Instant;

/// The benchmark's targets: `1 − U[0, 1)` per region, seeded.
fn target(n: usize, seed: u64) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n).map(|_| 1.0 - rng.random::<f64>()).collect()
}

fn ship(bays: usize) -> RegionGraph {
    DoubleBottom {
        bays,
        frames: 10,
        sides: 2,
        seed: 1,
        ..DoubleBottom::default()
    }
    .generate()
    .expect("a valid double bottom")
}

fn report(name: &str, graph: &RegionGraph, d: &SparseDesign, seconds: f64) {
    let pairs = graph
        .edges()
        .iter()
        .filter(|&&(a, b)| a < b && graph.has_edge(b, a))
        .count();
    let cert = match &d.certificate {
        Certificate::ClosedForm => "closed form".to_string(),
        Certificate::LowerBound { bound } => format!(
            "bound {bound:.6} (gap {:.2e} of 1 − SLEM)",
            d.relative_gap().unwrap_or(f64::NAN)
        ),
        Certificate::NotCertified {
            restricted_bound, ..
        } => format!("not certified (reversible bound {restricted_bound:?})"),
    };
    println!(
        "| {name} | {} | {pairs} | {} | {seconds:.2} s | {:.8} | {:.8} | {:.2} | {cert} | {} |",
        graph.len(),
        d.method.short_name(),
        d.slem,
        d.metropolis_slem,
        (1.0 - d.slem) / (1.0 - d.metropolis_slem),
        d.iterations,
    );
}

fn header() {
    println!(
        "| graph | regions | two-way pairs | method | time | SLEM | MH SLEM | gap ratio | proved | evaluations |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
}

/// The defaults, with `FO_STEPS`, `FO_PAIRS`, `FO_ITERS`, `FO_WORK`, `FO_FINAL`, `FO_DEGREE`
/// overriding `krylov_steps`, `ritz_pairs`, `max_iterations`, `work`, `final_steps` and
/// `filter_degree` (for trying settings).
fn options_from_env() -> FirstOrderOptions {
    let get = |name: &str| {
        std::env::var(name)
            .ok()
            .and_then(|v| v.parse::<usize>().ok())
    };
    let d = FirstOrderOptions::default();
    FirstOrderOptions {
        krylov_steps: get("FO_STEPS").unwrap_or(d.krylov_steps),
        ritz_pairs: get("FO_PAIRS").unwrap_or(d.ritz_pairs),
        max_iterations: get("FO_ITERS").unwrap_or(d.max_iterations),
        work: get("FO_WORK").unwrap_or(d.work),
        final_steps: get("FO_FINAL").unwrap_or(d.final_steps),
        filter_degree: get("FO_DEGREE").unwrap_or(d.filter_degree),
        ..d
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let what = args.first().map_or("grids", String::as_str);
    let number = |k: usize, default: usize| {
        args.get(k)
            .and_then(|s| s.parse::<usize>().ok())
            .unwrap_or(default)
    };
    let opts = options_from_env();
    match what {
        "grids" => {
            println!(
                "| grid | regions | dense time | first-order time | dense SLEM | first-order SLEM | (fo − dense)/(1 − dense) | evaluations |"
            );
            println!("|---|---|---|---|---|---|---|---|");
            let sides: Vec<usize> = args[1..].iter().filter_map(|s| s.parse().ok()).collect();
            let sides = if sides.is_empty() {
                (3..=10).collect()
            } else {
                sides
            };
            for side in sides {
                let graph = RegionGraph::grid(side, side).expect("a grid");
                let w = target(graph.len(), 11);
                let t = Instant::now();
                let dense = design_chain(&graph, &w, ChainMethod::Fmrmc, &DesignOptions::default())
                    .expect("dense FMRMC");
                let td = t.elapsed().as_secs_f64();
                let t = Instant::now();
                let fo = design_sparse(&graph, &w, ChainMethod::Fmrmc, &opts).expect("first-order");
                let tf = t.elapsed().as_secs_f64();
                println!(
                    "| {side}×{side} | {} | {:.3} s | {:.3} s | {:.6} | {:.6} | {:.1e} | {} |",
                    graph.len(),
                    td,
                    tf,
                    dense.slem,
                    fo.slem,
                    (fo.slem - dense.slem) / (1.0 - dense.slem),
                    fo.iterations
                );
            }
        }
        "ship" | "geometric" => {
            let method = args
                .get(2)
                .and_then(|m| m.parse::<ChainMethod>().ok())
                .unwrap_or(ChainMethod::Fmrmc);
            let (name, graph) = if what == "ship" {
                let bays = number(1, 50);
                (format!("double bottom {bays}×10×2"), ship(bays))
            } else {
                let n = number(1, 1000);
                let g = RandomGeometric {
                    regions: n,
                    seed: 1,
                    ..RandomGeometric::default()
                }
                .generate()
                .expect("a valid geometric graph");
                ("random geometric".to_string(), g)
            };
            let w = target(graph.len(), 5);
            let t = Instant::now();
            let d = design_sparse(&graph, &w, method, &opts).expect("first-order design");
            header();
            report(&name, &graph, &d, t.elapsed().as_secs_f64());
        }
        "crossover" => {
            println!(
                "| cells | dense time | first-order time | dense SLEM | first-order SLEM | MH SLEM | (fo − dense)/(1 − dense) | evaluations |"
            );
            println!("|---|---|---|---|---|---|---|---|");
            let bays: Vec<usize> = args[1..].iter().filter_map(|s| s.parse().ok()).collect();
            for b in bays {
                let graph = ship(b);
                let w = target(graph.len(), 5);
                let t = Instant::now();
                let fo = design_sparse(&graph, &w, ChainMethod::Fmrmc, &opts).expect("first-order");
                let tf = t.elapsed().as_secs_f64();
                let t = Instant::now();
                let dense = design_chain(&graph, &w, ChainMethod::Fmrmc, &DesignOptions::default())
                    .expect("dense FMRMC");
                let td = t.elapsed().as_secs_f64();
                println!(
                    "| {} | {td:.2} s | {tf:.2} s | {:.6} | {:.6} | {:.6} | {:.2e} | {} |",
                    graph.len(),
                    dense.slem,
                    fo.slem,
                    fo.metropolis_slem,
                    (fo.slem - dense.slem) / (1.0 - dense.slem),
                    fo.iterations
                );
            }
        }
        "rollouts" => {
            let graph = ship(number(1, 500));
            let w = target(graph.len(), 5);
            let d = design_sparse(&graph, &w, ChainMethod::Fmrmc, &opts).expect("first-order");
            let mut rng = ChaCha8Rng::seed_from_u64(1);
            let steps = 20;
            let t = Instant::now();
            let mut from = 0;
            for _ in 0..steps {
                let plan = rollout_plan_sparse(&d.chain, &d.target, from, 10, 1000, &mut rng);
                from = plan.sequence.get(1).copied().unwrap_or(from);
            }
            println!(
                "{} regions: {:.2} ms per receding-horizon step (1000 rollouts of 10, mean of {steps})",
                graph.len(),
                t.elapsed().as_secs_f64() * 1e3 / steps as f64
            );
        }
        other => {
            eprintln!(
                "unknown {other:?}: grids | ship BAYS [METHOD] | geometric N | rollouts BAYS | crossover BAYS..."
            )
        }
    }
}
