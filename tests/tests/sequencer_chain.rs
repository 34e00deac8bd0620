//! Chain designs held to known optima and to the invariants of SPEC 2.3.

use ergoscan_core::sequencer::{
    ChainMethod, DesignOptions, RegionGraph, SolverChoice, design_chain,
};
use std::f64::consts::PI;

fn uniform(n: usize) -> Vec<f64> {
    vec![1.0; n]
}

fn clarabel() -> DesignOptions {
    DesignOptions {
        solver: SolverChoice::Clarabel,
        ..DesignOptions::default()
    }
}

const CONVEX: [ChainMethod; 3] = [
    ChainMethod::Fmrmc,
    ChainMethod::UpperBound,
    ChainMethod::ModifiedUpperBound,
];

/// With self-loops and uniform target the three convex designs are the same programme up to
/// symmetrisation, so all reach the fastest-mixing optimum (objective and SLEM).
fn assert_optimum(graph: &RegionGraph, expected: f64, what: &str) {
    for method in CONVEX {
        let chain = design_chain(graph, &uniform(graph.len()), method, &clarabel())
            .unwrap_or_else(|e| panic!("{what} {method}: {e}"));
        assert!(
            (chain.objective - expected).abs() < 1e-6,
            "{what} {method}: objective {} vs {expected}",
            chain.objective
        );
        assert!(
            (chain.slem - expected).abs() < 1e-6,
            "{what} {method}: slem {} vs {expected}",
            chain.slem
        );
    }
}

#[test]
fn path_has_slem_cos_pi_over_n() {
    for n in [2, 3, 4, 5, 7] {
        assert_optimum(
            &RegionGraph::path(n).unwrap(),
            (PI / n as f64).cos(),
            &format!("path {n}"),
        );
    }
}

#[test]
fn star_has_slem_n_minus_2_over_n_minus_1() {
    for n in [3, 4, 6] {
        let expected = (n as f64 - 2.0) / (n as f64 - 1.0);
        assert_optimum(
            &RegionGraph::star(n).unwrap(),
            expected,
            &format!("star {n}"),
        );
    }
}

#[test]
fn even_cycle_has_known_slem() {
    for n in [4, 6, 8] {
        let c = (2.0 * PI / n as f64).cos();
        assert_optimum(
            &RegionGraph::cycle(n).unwrap(),
            (1.0 + c) / (3.0 - c),
            &format!("cycle {n}"),
        );
    }
}

#[test]
fn complete_graph_mixes_in_one_step() {
    for n in [3, 5] {
        assert_optimum(
            &RegionGraph::complete(n).unwrap(),
            0.0,
            &format!("complete {n}"),
        );
    }
}
