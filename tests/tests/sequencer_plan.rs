//! Sequences: the exact TV-optimal search against brute force, rollouts against the exact optimum.

use ergoscan_core::sequencer::plan::{ExactOptions, exact_plan_with};
use ergoscan_core::sequencer::{
    ChainMethod, DesignOptions, RegionGraph, SolverChoice, design_chain, exact_plan, rollout_plan,
    tv_distance,
};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Every walk of `k` regions from `from`, in lexicographic order; the first with the least TV
/// (within 1e-12 of the least, like the search).
fn brute_force(graph: &RegionGraph, w: &[f64], from: usize, k: usize) -> (Vec<usize>, f64) {
    fn walk(
        graph: &RegionGraph,
        w: &[f64],
        k: usize,
        path: &mut Vec<usize>,
        all: &mut Vec<(Vec<usize>, f64)>,
    ) {
        if path.len() == k {
            all.push((path.clone(), tv_distance(path, w)));
            return;
        }
        let at = *path.last().unwrap();
        let mut next: Vec<usize> = graph.out_neighbours(at).to_vec();
        if graph.self_loops() {
            next.push(at);
        }
        next.sort_unstable();
        for b in next {
            path.push(b);
            walk(graph, w, k, path, all);
            path.pop();
        }
    }
    let mut all = Vec::new();
    walk(graph, w, k, &mut vec![from], &mut all);
    let best = all.iter().map(|(_, tv)| *tv).fold(f64::INFINITY, f64::min);
    // TV = S / 2K; the search compares S within 1e-12.
    let tol = 1e-12 / (2.0 * k as f64);
    all.into_iter().find(|(_, tv)| *tv <= best + tol).unwrap()
}

fn random_w(rng: &mut ChaCha8Rng, n: usize) -> Vec<f64> {
    let raw: Vec<f64> = (0..n).map(|_| rng.random::<f64>() + 1e-3).collect();
    let s: f64 = raw.iter().sum();
    raw.iter().map(|v| v / s).collect()
}

#[test]
fn exact_search_matches_brute_force() {
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let graphs = [
        RegionGraph::path(4).unwrap(),
        RegionGraph::tank_grid(true),
        RegionGraph::tank_grid(false).with_self_loops(false),
        RegionGraph::random(6, 0.4, 0.6, 2)
            .unwrap()
            .with_self_loops(false),
        RegionGraph::star(5).unwrap(),
    ];
    for (g, graph) in graphs.iter().enumerate() {
        for trial in 0..6 {
            let w = if trial == 0 {
                vec![1.0 / graph.len() as f64; graph.len()]
            } else {
                random_w(&mut rng, graph.len())
            };
            let from = trial % graph.len();
            for k in 1..=6 {
                let plan = exact_plan(graph, &w, from, k).unwrap();
                let (seq, tv) = brute_force(graph, &w, from, k);
                assert!(
                    (plan.tv - tv).abs() < 1e-12,
                    "graph {g} trial {trial} K {k}: search {} vs brute force {tv}",
                    plan.tv
                );
                assert_eq!(
                    plan.sequence, seq,
                    "graph {g} trial {trial} K {k}: tie order"
                );
                assert_eq!(plan.sequence[0], from);
                for s in plan.sequence.windows(2) {
                    assert!(graph.has_edge(s[0], s[1]));
                }
            }
        }
    }
}

#[test]
fn rollouts_never_beat_the_exact_optimum() {
    let graph = RegionGraph::tank_grid(true);
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let opts = DesignOptions {
        solver: SolverChoice::Clarabel,
        ..DesignOptions::default()
    };
    for trial in 0..4 {
        let w = random_w(&mut rng, 9);
        let chain = design_chain(&graph, &w, ChainMethod::ModifiedUpperBound, &opts).unwrap();
        let k = 10;
        let exact = exact_plan(&graph, &chain.target, 0, k).unwrap();
        let mut seeded = ChaCha8Rng::seed_from_u64(trial);
        let roll = rollout_plan(&chain.p, &chain.target, 0, k, 1000, &mut seeded);
        assert!(exact.tv <= roll.tv + 1e-12, "{} > {}", exact.tv, roll.tv);
        assert_eq!(roll.sequence.len(), k);
        for s in roll.sequence.windows(2) {
            assert!(
                graph.has_edge(s[0], s[1]),
                "rollout moves {} -> {}",
                s[0],
                s[1]
            );
        }
    }
}

#[test]
fn exact_search_handles_the_paper_horizon_and_longer() {
    // Horizon 10 (the paper's K) and 20 on the tank grid finish well within the default budget.
    let graph = RegionGraph::tank_grid(true);
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    for k in [10, 20] {
        let w = random_w(&mut rng, 9);
        let plan = exact_plan_with(
            &graph,
            &w,
            0,
            k,
            &ExactOptions {
                max_nodes: 2_000_000,
            },
        )
        .unwrap();
        assert_eq!(plan.sequence.len(), k);
        // The optimum of the relaxation (counts only) is a floor for the TV.
        assert!(plan.tv >= 0.0);
    }
}
