//! Per-solve time of the chain programmes: the dense interior-point solver against Clarabel.
//!
//! - `mub/tank-grid-{undirected,directed}`: the modified upper bound on the 9-region tank grid (the
//!   planner's per-step programme; target ≤ 2 ms median on the 2-core reference machine).
//! - `fmrmc/…`, `ub/…`: the other two convex designs on the undirected tank grid.
//! - `mub-grid/{9,16,25,36,49}`: square grids, how solve time grows with the number of regions.
//!   Clarabel runs up to 16 regions by default (seconds per solve beyond, tens of seconds at 49); set
//!   `ERGOSCAN_BENCH_SLOW=1` to include 25, 36 and 49.
//!
//! Targets are fixed-seed `U[0, 1]` weights, so every run times the same programmes.
//! `cargo bench -p ergoscan-core --bench sdp`.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use ergoscan_core::sequencer::sdp::ConicProblem;
use ergoscan_core::sequencer::sdp::dense::{self, DenseOptions};
use ergoscan_core::sequencer::{ChainMethod, RegionGraph, formulate};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;
use std::time::Duration;

fn target(n: usize, seed: u64) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n).map(|_| rng.random_range(1e-3..1.0)).collect()
}

fn programme(graph: &RegionGraph, method: ChainMethod) -> ConicProblem {
    formulate(graph, &target(graph.len(), 42), method)
        .expect("a valid design")
        .expect("a convex design")
        .problem
}

fn bench_pair(c: &mut Criterion, group: &str, id: &str, problem: &ConicProblem, clarabel: bool) {
    let mut g = c.benchmark_group(group);
    g.sample_size(20)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    let opts = DenseOptions::default();
    g.bench_with_input(BenchmarkId::new("dense", id), problem, |b, p| {
        b.iter(|| dense::solve(black_box(p), &opts).unwrap())
    });
    #[cfg(feature = "clarabel")]
    if clarabel {
        let settings = ergoscan_core::sequencer::sdp::clarabel::ClarabelSettings::default();
        g.sample_size(10);
        g.bench_with_input(BenchmarkId::new("clarabel", id), problem, |b, p| {
            b.iter(|| {
                ergoscan_core::sequencer::sdp::clarabel::solve(black_box(p), &settings).unwrap()
            })
        });
    }
    #[cfg(not(feature = "clarabel"))]
    let _ = clarabel;
    g.finish();
}

fn tank_grid(c: &mut Criterion) {
    for directed in [false, true] {
        let name = if directed {
            "tank-grid-directed"
        } else {
            "tank-grid-undirected"
        };
        let g = RegionGraph::tank_grid(directed);
        bench_pair(
            c,
            "mub",
            name,
            &programme(&g, ChainMethod::ModifiedUpperBound),
            true,
        );
    }
    let g = RegionGraph::tank_grid(false);
    bench_pair(
        c,
        "fmrmc",
        "tank-grid-undirected",
        &programme(&g, ChainMethod::Fmrmc),
        true,
    );
    bench_pair(
        c,
        "ub",
        "tank-grid-undirected",
        &programme(&g, ChainMethod::UpperBound),
        true,
    );
}

fn grids(c: &mut Criterion) {
    let slow = std::env::var_os("ERGOSCAN_BENCH_SLOW").is_some();
    for side in 3..=7usize {
        let g = RegionGraph::grid(side, side).expect("a grid");
        let problem = programme(&g, ChainMethod::ModifiedUpperBound);
        bench_pair(
            c,
            "mub-grid",
            &format!("{}", side * side),
            &problem,
            side <= 4 || slow,
        );
    }
}

criterion_group!(benches, tank_grid, grids);
criterion_main!(benches);
