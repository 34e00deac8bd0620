//! The region sequencer end to end (design = build + solve + clean-up + checks + SLEM), with the
//! solver `DesignOptions::default()` picks (the dense interior-point solver, Clarabel as fallback).
//!
//! - `design/{mh,fmrmc,ub,mub}/{undirected,directed}`: each method on the 9-region tank grid
//!   (target: mub ≤ 2 ms median on the 2-core reference machine).
//! - `design-clarabel/mub/directed`: the same with Clarabel only, for comparison.
//! - `mub-grid/{9,16,25,36,49}`: the modified upper bound on square grids: growth with the regions.
//! - `slem-study/full`: SPEC 3.2, 2 graphs × 1000 trials × 4 methods (target ≤ 15 s), on all cores.
//! - `plan/{rollouts,exact}`: M = 1000 rollouts of K = 10, and the exact search for K = 10.
//! - `crossover/{dense,first-order}/{25,36,49,64,81,100}`: FMRMC on square grids by both solvers, for
//!   `--solver auto`'s crossover.
//! - `first-order/fmrmc/{1000,10000}`: FMRMC on generated double bottoms (`ergoscan graph
//!   double-bottom`, 50 × 10 × 2 and 500 × 10 × 2 cells; targets ≤ 10 s and ≤ 120 s). The 10,000-region
//!   group takes criterion's 10 samples, so about 10 × its time: run it alone
//!   (`-- first-order/fmrmc/10000`).
//! - `first-order/ub/1000`: the upper bound `‖P − w1ᵀ‖₂` on the 1,000-cell double bottom (over the
//!   reversible chains).
//! - `first-order/warm/1000`: a warm-started FMRMC redesign on the 1,000-cell double bottom (ten
//!   regions' weights cut to a tenth, from the design for the original target; the ergodic
//!   policies' redesigns), against `first-order/fmrmc/1000`'s cold design.
//! - `plan-sparse/rollouts/{1000,10000}`: one receding-horizon step, M = 1000 rollouts of K = 10 from
//!   the FMRMC chain of the 1,000- and 10,000-cell double bottoms (target ≤ 0.1 s at 10,000). Each
//!   designs its chain once, when the filter selects it (about 10 s and 100 s of CPU).
//!
//! Targets are fixed-seed, so every run times the same programmes.
//! `cargo bench -p ergoscan-core --bench sequencer` (filter: `-- mub-grid`).

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use ergoscan_core::sequencer::graph::DoubleBottom;
use ergoscan_core::sequencer::sparse::{
    FirstOrderOptions, SparseChain, design_sparse, design_sparse_warm,
};
use ergoscan_core::sequencer::study::{SlemStudyConfig, run_slem_study};
use ergoscan_core::sequencer::{
    ChainMethod, DesignOptions, RegionGraph, SolverChoice, design_chain, exact_plan, rollout_plan,
    rollout_plan_sparse,
};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::cell::OnceCell;
use std::hint::black_box;
use std::time::Duration;

fn target(n: usize, seed: u64) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n).map(|_| 1.0 - rng.random::<f64>()).collect()
}

fn designs(c: &mut Criterion) {
    let mut g = c.benchmark_group("design");
    g.sample_size(30).warm_up_time(Duration::from_millis(500));
    let opts = DesignOptions::default();
    let w = target(9, 42);
    for (name, graph) in [
        ("undirected", RegionGraph::tank_grid(false)),
        ("directed", RegionGraph::tank_grid(true)),
    ] {
        for method in ChainMethod::ALL {
            g.bench_with_input(
                BenchmarkId::new(method.short_name(), name),
                &graph,
                |b, graph| b.iter(|| design_chain(black_box(graph), &w, method, &opts).unwrap()),
            );
        }
    }
    g.finish();

    let mut g = c.benchmark_group("design-clarabel");
    g.sample_size(20).warm_up_time(Duration::from_millis(500));
    let clarabel = DesignOptions {
        solver: SolverChoice::Clarabel,
        ..DesignOptions::default()
    };
    let graph = RegionGraph::tank_grid(true);
    g.bench_function("mub/directed", |b| {
        b.iter(|| {
            design_chain(
                black_box(&graph),
                &w,
                ChainMethod::ModifiedUpperBound,
                &clarabel,
            )
            .unwrap()
        })
    });
    g.finish();
}

fn scaling(c: &mut Criterion) {
    let mut g = c.benchmark_group("mub-grid");
    g.sample_size(10).warm_up_time(Duration::from_millis(200));
    let opts = DesignOptions::default();
    for side in 3..=7 {
        let graph = RegionGraph::grid(side, side).unwrap();
        let n = graph.len();
        let w = target(n, 7);
        g.bench_with_input(BenchmarkId::from_parameter(n), &graph, |b, graph| {
            b.iter(|| {
                design_chain(black_box(graph), &w, ChainMethod::ModifiedUpperBound, &opts).unwrap()
            })
        });
    }
    g.finish();
}

fn study(c: &mut Criterion) {
    let mut g = c.benchmark_group("slem-study");
    g.sample_size(10).warm_up_time(Duration::from_millis(1));
    g.measurement_time(Duration::from_secs(60));
    let config = SlemStudyConfig::default();
    g.bench_function("full", |b| {
        b.iter(|| {
            let s = run_slem_study(black_box(&config), &|| {});
            assert!(s.failures().is_empty());
            s
        })
    });
    g.finish();
}

fn plans(c: &mut Criterion) {
    let graph = RegionGraph::tank_grid(true);
    let w: Vec<f64> = {
        let raw = target(9, 3);
        let s: f64 = raw.iter().sum();
        raw.iter().map(|v| v / s).collect()
    };
    let chain = design_chain(
        &graph,
        &w,
        ChainMethod::ModifiedUpperBound,
        &DesignOptions::default(),
    )
    .unwrap();
    let mut g = c.benchmark_group("plan");
    g.sample_size(30);
    g.bench_function("rollouts", |b| {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        b.iter(|| rollout_plan(black_box(&chain.p), &w, 0, 10, 1000, &mut rng))
    });
    g.bench_function("exact", |b| {
        b.iter(|| exact_plan(black_box(&graph), &w, 0, 10).unwrap())
    });
    g.finish();
}

/// A generated double bottom of `bays × 10 × 2` cells (seed 1) and a random target (seed 5).
fn ship(bays: usize) -> (RegionGraph, Vec<f64>) {
    let graph = DoubleBottom {
        bays,
        frames: 10,
        sides: 2,
        seed: 1,
        ..DoubleBottom::default()
    }
    .generate()
    .unwrap();
    let w = target(graph.len(), 5);
    (graph, w)
}

fn crossover(c: &mut Criterion) {
    let mut g = c.benchmark_group("crossover");
    g.sample_size(10).warm_up_time(Duration::from_millis(200));
    let dense = DesignOptions::default();
    let first = FirstOrderOptions::default();
    for side in [5usize, 6, 7, 8, 9, 10] {
        let graph = RegionGraph::grid(side, side).unwrap();
        let n = graph.len();
        let w = target(n, 11);
        g.bench_with_input(BenchmarkId::new("dense", n), &graph, |b, graph| {
            b.iter(|| design_chain(black_box(graph), &w, ChainMethod::Fmrmc, &dense).unwrap())
        });
        g.bench_with_input(BenchmarkId::new("first-order", n), &graph, |b, graph| {
            b.iter(|| design_sparse(black_box(graph), &w, ChainMethod::Fmrmc, &first).unwrap())
        });
    }
    g.finish();
}

fn ship_upper_bound_and_warm(c: &mut Criterion) {
    let opts = FirstOrderOptions::default();
    let (graph, w) = ship(50);
    let mut g = c.benchmark_group("first-order/ub");
    g.sample_size(10).warm_up_time(Duration::from_millis(1));
    g.bench_with_input(
        BenchmarkId::from_parameter(graph.len()),
        &graph,
        |b, graph| {
            b.iter(|| design_sparse(black_box(graph), &w, ChainMethod::UpperBound, &opts).unwrap())
        },
    );
    g.finish();
    let mut g = c.benchmark_group("first-order/warm");
    g.sample_size(10).warm_up_time(Duration::from_millis(1));
    // Made when the filter selects the benchmark (one cold design).
    let warm = OnceCell::new();
    let mut w2 = w.clone();
    for i in (0..w2.len()).step_by(97).take(10) {
        w2[i] *= 0.1;
    }
    g.bench_with_input(
        BenchmarkId::from_parameter(graph.len()),
        &graph,
        |b, graph| {
            let warm = warm.get_or_init(|| {
                design_sparse_warm(graph, &w, ChainMethod::Fmrmc, &opts, None)
                    .unwrap()
                    .1
            });
            b.iter(|| {
                design_sparse_warm(
                    black_box(graph),
                    &w2,
                    ChainMethod::Fmrmc,
                    &opts,
                    warm.as_ref(),
                )
                .unwrap()
            })
        },
    );
    g.finish();
}

fn ship_scale(c: &mut Criterion) {
    let mut g = c.benchmark_group("first-order/fmrmc");
    g.sample_size(10).warm_up_time(Duration::from_millis(1));
    let opts = FirstOrderOptions::default();
    for bays in [50usize, 500] {
        let (graph, w) = ship(bays);
        g.bench_with_input(
            BenchmarkId::from_parameter(graph.len()),
            &graph,
            |b, graph| {
                b.iter(|| design_sparse(black_box(graph), &w, ChainMethod::Fmrmc, &opts).unwrap())
            },
        );
    }
    g.finish();
}

/// The receding-horizon step on a double bottom of `bays × 10 × 2` cells: the FMRMC design's sparse
/// chain (what `plan --solver first-order` samples) and the normalised target.
fn rollout_setup(bays: usize) -> (SparseChain, Vec<f64>) {
    let (graph, w) = ship(bays);
    let sum: f64 = w.iter().sum();
    let w: Vec<f64> = w.iter().map(|v| v / sum).collect();
    let design = design_sparse(
        &graph,
        &w,
        ChainMethod::Fmrmc,
        &FirstOrderOptions::default(),
    )
    .expect("the generated double bottom has a first-order FMRMC design");
    (design.chain, w)
}

fn sparse_rollouts(c: &mut Criterion) {
    let mut g = c.benchmark_group("plan-sparse");
    g.sample_size(30);
    for bays in [50usize, 500] {
        // The design is made once, and only when the filter selects this benchmark (it takes
        // minutes at 10,000 cells).
        let setup = OnceCell::new();
        g.bench_function(BenchmarkId::new("rollouts", bays * 20), |b| {
            let (chain, w) = setup.get_or_init(|| rollout_setup(bays));
            let mut rng = ChaCha8Rng::seed_from_u64(1);
            b.iter(|| rollout_plan_sparse(black_box(chain), w, 0, 10, 1000, &mut rng))
        });
    }
    g.finish();
}

criterion_group!(
    benches,
    designs,
    scaling,
    plans,
    study,
    crossover,
    ship_scale,
    ship_upper_bound_and_warm,
    sparse_rollouts
);
criterion_main!(benches);
