//! The region sequencer end to end (design = build + solve + clean-up + checks + SLEM), with the
//! solver `DesignOptions::default()` picks (the dense interior-point solver, Clarabel as fallback).
//!
//! - `design/{mh,fmrmc,ub,mub}/{undirected,directed}`: each method on the 9-region tank grid
//!   (target: mub ≤ 2 ms median on the 2-core reference machine).
//! - `design-clarabel/mub/directed`: the same with Clarabel only, for comparison.
//! - `mub-grid/{9,16,25,36,49}`: the modified upper bound on square grids: growth with the regions.
//! - `slem-study/full`: SPEC 3.2, 2 graphs × 1000 trials × 4 methods (target ≤ 15 s), on all cores.
//! - `plan/{rollouts,exact}`: M = 1000 rollouts of K = 10, and the exact search for K = 10.
//!
//! Targets are fixed-seed, so every run times the same programmes.
//! `cargo bench -p ergoscan-core --bench sequencer` (filter: `-- mub-grid`).

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use ergoscan_core::sequencer::study::{SlemStudyConfig, run_slem_study};
use ergoscan_core::sequencer::{
    ChainMethod, DesignOptions, RegionGraph, SolverChoice, design_chain, exact_plan, rollout_plan,
};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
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

criterion_group!(benches, designs, scaling, plans, study);
criterion_main!(benches);
