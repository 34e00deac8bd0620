//! Chain designs held to known optima and to the invariants of SPEC 2.3.

use ergoscan_core::sequencer::chain::check_chain;
use ergoscan_core::sequencer::slem;
use ergoscan_core::sequencer::{
    Chain, ChainError, ChainMethod, DesignOptions, RegionGraph, SolverChoice, SolverUsed,
    design_chain,
};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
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
/// Both solvers, each on its own (no fallback).
fn solvers() -> [DesignOptions; 2] {
    [
        DesignOptions {
            solver: SolverChoice::Dense,
            ..DesignOptions::default()
        },
        clarabel(),
    ]
}

fn assert_optimum(graph: &RegionGraph, expected: f64, what: &str) {
    for (method, opts) in CONVEX.into_iter().flat_map(|m| solvers().map(|o| (m, o))) {
        let what = format!("{what} {:?}", opts.solver);
        let chain = design_chain(graph, &uniform(graph.len()), method, &opts)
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

fn random_target(rng: &mut ChaCha8Rng, n: usize) -> Vec<f64> {
    // SPEC 3.2: w_i ~ U[0, 1], normalised (design_chain normalises); keep away from exact 0.
    (0..n).map(|_| rng.random::<f64>().max(1e-9)).collect()
}

fn design(graph: &RegionGraph, w: &[f64], method: ChainMethod) -> Chain {
    design_with(graph, w, method, &clarabel())
}

fn design_with(graph: &RegionGraph, w: &[f64], method: ChainMethod, opts: &DesignOptions) -> Chain {
    design_chain(graph, w, method, opts)
        .unwrap_or_else(|e| panic!("{method} {:?}: {e}", opts.solver))
}

#[test]
fn default_options_use_the_dense_solver_and_agree_with_clarabel() {
    let mut rng = ChaCha8Rng::seed_from_u64(31);
    for directed in [false, true] {
        let graph = RegionGraph::tank_grid(directed);
        for _ in 0..4 {
            let w = random_target(&mut rng, 9);
            for method in CONVEX {
                let fast = design_chain(&graph, &w, method, &DesignOptions::default()).unwrap();
                assert_eq!(fast.solver, SolverUsed::Dense, "{method}");
                let reference = design(&graph, &w, method);
                assert!(
                    (fast.objective - reference.objective).abs() < 1e-6,
                    "{method}: dense {} vs Clarabel {}",
                    fast.objective,
                    reference.objective
                );
            }
        }
    }
}

#[test]
fn invariants_on_the_undirected_tank_grid() {
    for opts in solvers() {
        undirected_invariants(&opts);
    }
}

fn undirected_invariants(opts: &DesignOptions) {
    let graph = RegionGraph::tank_grid(false);
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let (mut fmrmc_sum, mut ub_sum) = (0.0, 0.0);
    let trials = 12;
    for _ in 0..trials {
        let w = random_target(&mut rng, 9);
        let mh = design_with(&graph, &w, ChainMethod::MetropolisHastings, opts);
        let fmrmc = design_with(&graph, &w, ChainMethod::Fmrmc, opts);
        let ub = design_with(&graph, &w, ChainMethod::UpperBound, opts);
        let mub = design_with(&graph, &w, ChainMethod::ModifiedUpperBound, opts);
        // FMRMC is optimal among reversible chains and its objective is its SLEM.
        assert!((fmrmc.objective - fmrmc.slem).abs() < 1e-7);
        assert!(
            fmrmc.slem <= mh.slem + 1e-7,
            "{} > MH {}",
            fmrmc.slem,
            mh.slem
        );
        // MUB relaxes FMRMC: objective no larger; SLEM bounded by its objective.
        assert!(mub.objective <= fmrmc.objective + 1e-7);
        assert!(mub.slem <= mub.objective + 1e-7);
        assert!(ub.slem <= ub.objective + 1e-7);
        // Undirected: the optima agree exactly (the reversal average of a MUB solution is
        // reversible, feasible for FMRMC and no worse), so MUB reaches the FMRMC SLEM: its SLEM is
        // at most its objective. It can be lower when the solver returns a non-reversible optimum.
        assert!(
            (mub.objective - fmrmc.objective).abs() < 1e-6,
            "mub objective {} vs fmrmc {}",
            mub.objective,
            fmrmc.objective
        );
        assert!(
            mub.slem <= fmrmc.slem + 1e-7,
            "mub {} vs fmrmc {}",
            mub.slem,
            fmrmc.slem
        );
        // (P + W Pᵀ W⁻¹) / 2: the average of the chain and its time reversal.
        let mut averaged = mub.p.clone();
        let w = &mub.target;
        for i in 0..9 {
            for j in 0..9 {
                averaged[(i, j)] = 0.5 * (mub.p[(i, j)] + w[i] * mub.p[(j, i)] / w[j]);
            }
        }
        check_chain(ChainMethod::Fmrmc, &graph, &mub.target, &averaged, 1e-9).unwrap();
        let avg_slem = slem(&averaged).unwrap();
        assert!(
            (avg_slem - fmrmc.slem).abs() < 1e-6,
            "reversal average of MUB: slem {avg_slem} vs fmrmc {}",
            fmrmc.slem
        );
        fmrmc_sum += fmrmc.slem;
        ub_sum += ub.slem;
    }
    assert!(
        fmrmc_sum < ub_sum,
        "FMRMC must beat the upper bound on average"
    );
}

#[test]
fn invariants_on_the_directed_tank_grid() {
    for opts in solvers() {
        directed_invariants(&opts);
    }
}

fn directed_invariants(opts: &DesignOptions) {
    let graph = RegionGraph::tank_grid(true);
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let (mut fmrmc_sum, mut mub_sum) = (0.0, 0.0);
    for _ in 0..12 {
        let w = random_target(&mut rng, 9);
        let fmrmc = design_with(&graph, &w, ChainMethod::Fmrmc, opts);
        let mub = design_with(&graph, &w, ChainMethod::ModifiedUpperBound, opts);
        let ub = design_with(&graph, &w, ChainMethod::UpperBound, opts);
        // One-way edges cannot be balanced: FMRMC leaves them at 0.
        assert_eq!(fmrmc.p[(4, 1)], 0.0);
        assert_eq!(fmrmc.p[(7, 6)], 0.0);
        assert!(mub.objective <= fmrmc.objective + 1e-7);
        assert!(mub.slem <= mub.objective + 1e-7);
        assert!(ub.slem <= ub.objective + 1e-7);
        fmrmc_sum += fmrmc.slem;
        mub_sum += mub.slem;
    }
    assert!(
        mub_sum < fmrmc_sum,
        "MUB must beat FMRMC on average on the directed grid"
    );
}

/// The upper-bound programme's optimum can be reducible: here (trial 364 of the seed-0 study) it
/// makes region 1 absorbing. The modified upper bound's objective stays below 1, so its chain mixes.
#[test]
fn upper_bound_can_return_a_reducible_chain() {
    let w = [
        0.007429788235,
        0.082575221315,
        0.004161546138,
        0.046167673679,
        0.314669378046,
        0.090054478797,
        0.033568302788,
        0.293446391454,
        0.127927219549,
    ];
    let graph = RegionGraph::tank_grid(true);
    for opts in solvers() {
        let ub = design_with(&graph, &w, ChainMethod::UpperBound, &opts);
        assert!(ub.objective > 1.0);
        assert!(!ub.is_irreducible());
        assert_eq!(ub.unreached_regions(), vec![1]);
        assert!((ub.slem - 1.0).abs() < 1e-8);
        let mub = design_with(&graph, &w, ChainMethod::ModifiedUpperBound, &opts);
        assert!(mub.is_irreducible() && mub.objective < 1.0);
    }
}

#[test]
fn uniform_target_makes_upper_bounds_equal() {
    for graph in [
        RegionGraph::tank_grid(true),
        RegionGraph::random(8, 0.4, 0.5, 3).unwrap(),
    ] {
        let w = uniform(graph.len());
        let ub = design(&graph, &w, ChainMethod::UpperBound);
        let mub = design(&graph, &w, ChainMethod::ModifiedUpperBound);
        assert!(
            (ub.objective - mub.objective).abs() < 1e-6,
            "{} vs {}",
            ub.objective,
            mub.objective
        );
    }
}

#[test]
fn metropolis_hastings_uses_two_way_edges_only() {
    let graph = RegionGraph::tank_grid(true);
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let w = random_target(&mut rng, 9);
    let mh = design(&graph, &w, ChainMethod::MetropolisHastings);
    let total: f64 = w.iter().sum();
    for j in 0..9 {
        for i in 0..9 {
            if i != j && mh.p[(i, j)] > 0.0 {
                assert!(graph.is_two_way(i, j), "MH moves {j} -> {i}");
            }
        }
    }
    assert_eq!(mh.p[(4, 1)], 0.0);
    // Closed form: P_ij = (1/d_j) min(1, w_i d_j / (w_j d_i)) on two-way edges.
    let d = |k: usize| graph.two_way_neighbours(k).len() as f64;
    let expected = (1.0 / d(0)) * ((w[1] * d(0)) / (w[0] * d(1))).min(1.0);
    assert!((mh.p[(1, 0)] - expected).abs() < 1e-12);
    for i in 0..9 {
        let pw: f64 = (0..9).map(|j| mh.p[(i, j)] * w[j] / total).sum();
        assert!((pw - w[i] / total).abs() < 1e-12);
    }
    assert_eq!(mh.solver, SolverUsed::ClosedForm);
}

#[test]
fn designed_chains_pass_their_checks_tightly() {
    let graph = RegionGraph::random(10, 0.3, 0.4, 9).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let w = random_target(&mut rng, 10);
    for method in ChainMethod::ALL {
        let chain = design(&graph, &w, method);
        check_chain(method, &graph, &chain.target, &chain.p, 1e-12).unwrap();
        assert!(chain.cleanup_change < 1e-6);
        if let Some(t) = chain.solver_objective {
            assert!(
                (t - chain.objective).abs() < 1e-6,
                "{method}: t {t} vs {}",
                chain.objective
            );
        }
    }
}

#[test]
fn bad_input_gets_clear_errors() {
    let graph = RegionGraph::tank_grid(false);
    let err = design_chain(&graph, &[1.0; 8], ChainMethod::Fmrmc, &clarabel()).unwrap_err();
    assert_eq!(err.to_string(), "the target has 8 weights for 9 regions");
    let mut w = vec![1.0; 9];
    w[4] = -1.0;
    let err = design_chain(&graph, &w, ChainMethod::ModifiedUpperBound, &clarabel()).unwrap_err();
    assert_eq!(
        err,
        ChainError::TargetWeight {
            index: 4,
            value: -1.0
        }
    );
    w[4] = f64::INFINITY;
    assert!(design_chain(&graph, &w, ChainMethod::UpperBound, &clarabel()).is_err());

    // MH needs self-loops unless no proposal is ever rejected.
    let no_loops = graph.clone().with_self_loops(false);
    let err = design_chain(
        &no_loops,
        &uniform(9),
        ChainMethod::MetropolisHastings,
        &clarabel(),
    )
    .unwrap_err();
    assert!(matches!(err, ChainError::NeedsSelfLoops { .. }), "{err}");

    // A directed 3-cycle: no two-way edges; without self-loops its only chain is the rotation,
    // whose stationary distribution is uniform.
    let cycle = RegionGraph::new(3, &[(0, 1), (1, 2), (2, 0)], false).unwrap();
    let err = design_chain(&cycle, &uniform(3), ChainMethod::Fmrmc, &clarabel()).unwrap_err();
    assert!(
        matches!(err, ChainError::NotTwoWayConnected { .. }),
        "{err}"
    );
    let err = design_chain(
        &cycle,
        &[1.0, 2.0, 3.0],
        ChainMethod::ModifiedUpperBound,
        &clarabel(),
    )
    .unwrap_err();
    assert!(matches!(err, ChainError::Infeasible { .. }), "{err}");
    let rot = design_chain(
        &cycle,
        &uniform(3),
        ChainMethod::ModifiedUpperBound,
        &clarabel(),
    )
    .unwrap();
    assert!((rot.slem - 1.0).abs() < 1e-9 && (rot.p[(1, 0)] - 1.0).abs() < 1e-9);

    // The 3-path without self-loops is bipartite ({0, 2} against {1}): a reversible chain
    // alternates, so the sides need equal mass.
    let path = RegionGraph::path(3).unwrap().with_self_loops(false);
    let err = design_chain(&path, &uniform(3), ChainMethod::Fmrmc, &clarabel()).unwrap_err();
    assert!(err.to_string().contains("bipartite"), "{err}");
    let ok = design_chain(&path, &[1.0, 2.0, 1.0], ChainMethod::Fmrmc, &clarabel()).unwrap();
    assert!((ok.p[(1, 0)] - 1.0).abs() < 1e-9 && (ok.p[(0, 1)] - 0.5).abs() < 1e-9);
    assert!((ok.slem - 1.0).abs() < 1e-9, "periodic chain");
}

#[test]
fn single_region() {
    let one = RegionGraph::new(1, &[], true).unwrap();
    let chain = design_chain(&one, &[3.0], ChainMethod::ModifiedUpperBound, &clarabel()).unwrap();
    assert_eq!(chain.p[(0, 0)], 1.0);
    assert_eq!(chain.slem, 0.0);
    let stuck = one.with_self_loops(false);
    assert!(design_chain(&stuck, &[1.0], ChainMethod::Fmrmc, &clarabel()).is_err());
}

/// DEMC (SPEC 2.3 method 5) on the complete graph with self-loops and a uniform target: on `q⊥` the
/// symmetric part `S` has trace `tr P − 1 ≥ −1` over `n − 1` eigenvalues, so
/// `λ_max ≥ −1/(n − 1)`, reached by `P = (J − I)/(n − 1)`; on `q` it is −1. So the optimum is
/// `−1/(n − 1)` (−1 for two regions: the flip, whose SLEM is 1). Both solvers.
#[test]
fn discounted_ergodic_optimum_on_complete_graphs() {
    for n in [2usize, 3, 4, 6] {
        let graph = RegionGraph::complete(n).unwrap();
        let expected = -1.0 / (n as f64 - 1.0);
        for opts in solvers() {
            let chain = design_with(&graph, &uniform(n), ChainMethod::DiscountedErgodic, &opts);
            assert!(
                (chain.objective - expected).abs() < 1e-6,
                "complete {n} {:?}: objective {} vs {expected}",
                opts.solver,
                chain.objective
            );
            let t = chain.solver_objective.unwrap();
            assert!((t - expected).abs() < 1e-6, "complete {n}: t {t}");
            // The optimum is unique: zero diagonal, 1/(n − 1) elsewhere.
            for i in 0..n {
                for j in 0..n {
                    let want = if i == j { 0.0 } else { 1.0 / (n as f64 - 1.0) };
                    assert!(
                        (chain.p[(i, j)] - want).abs() < 1e-5,
                        "complete {n}: P[{i}][{j}] = {}",
                        chain.p[(i, j)]
                    );
                }
            }
        }
        if n == 2 {
            let chain = design(&graph, &uniform(2), ChainMethod::DiscountedErgodic);
            assert!((chain.slem - 1.0).abs() < 1e-6, "the flip is periodic");
        }
    }
}

/// The numerical abscissa of `B = W^{-1/2}PW^{1/2} − qqᵀ` is at most `‖B‖₂`, so DEMC's optimum is
/// at most MUB's on any graph and target; and the DEMC objective evaluated at MUB's chain is at
/// least DEMC's optimum. Dense solver against Clarabel on the way.
#[test]
fn discounted_ergodic_is_below_the_modified_upper_bound() {
    let mut rng = ChaCha8Rng::seed_from_u64(77);
    for directed in [false, true] {
        let graph = RegionGraph::tank_grid(directed);
        for _ in 0..8 {
            let w = random_target(&mut rng, 9);
            let demc = design_with(
                &graph,
                &w,
                ChainMethod::DiscountedErgodic,
                &DesignOptions::default(),
            );
            let reference = design(&graph, &w, ChainMethod::DiscountedErgodic);
            assert!((demc.objective - reference.objective).abs() < 1e-6);
            let mub = design(&graph, &w, ChainMethod::ModifiedUpperBound);
            assert!(
                demc.objective <= mub.objective + 1e-7,
                "DEMC {} above MUB {}",
                demc.objective,
                mub.objective
            );
            let at_mub = ergoscan_core::sequencer::chain::design_objective(
                ChainMethod::DiscountedErgodic,
                &mub.p,
                &demc.target,
            )
            .unwrap();
            assert!(at_mub >= demc.objective - 1e-7);
            assert!(demc.objective >= -1.0 - 1e-9);
            check_chain(
                ChainMethod::DiscountedErgodic,
                &graph,
                &demc.target,
                &demc.p,
                1e-9,
            )
            .unwrap();
        }
    }
}
