//! The first-order chain designs (issue 14) against the dense interior-point optimum, known optima,
//! Metropolis-Hastings, and the validity of their lower bounds.

use ergoscan_core::sequencer::graph::DoubleBottom;
use ergoscan_core::sequencer::sparse::{
    CONNECTING_SHARE, Certificate, FirstOrderOptions, SparseChain, SparseDesign,
    check_sparse_chain, design_sparse, design_sparse_warm,
};
use ergoscan_core::sequencer::{ChainMethod, DesignOptions, RegionGraph, design_chain};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// FMRMC of the uniform target by the first-order solver with its default options.
fn fmrmc_uniform(graph: &RegionGraph) -> SparseDesign {
    let w = vec![1.0; graph.len()];
    design_sparse(graph, &w, ChainMethod::Fmrmc, &FirstOrderOptions::default()).unwrap()
}

/// A generated double bottom of `bays × frames × 2` cells.
fn double_bottom(bays: usize, frames: usize, seed: u64) -> RegionGraph {
    DoubleBottom {
        bays,
        frames,
        sides: 2,
        seed,
        ..DoubleBottom::default()
    }
    .generate()
    .unwrap()
}

fn target(n: usize, seed: u64) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n).map(|_| 0.2 + rng.random::<f64>()).collect()
}

/// FMRMC on square grids of 9 to 49 regions: the first-order value within 1e-3 of the dense
/// optimum relative to the gap `1 − SLEM`, and its lower bound below the optimum.
#[test]
fn fmrmc_matches_the_interior_point_optimum_on_grids() {
    for side in 3..=7 {
        let graph = RegionGraph::grid(side, side).unwrap();
        let n = graph.len();
        let w = target(n, side as u64);
        let dense =
            design_chain(&graph, &w, ChainMethod::Fmrmc, &DesignOptions::default()).unwrap();
        let fo = design_sparse(
            &graph,
            &w,
            ChainMethod::Fmrmc,
            &FirstOrderOptions::default(),
        )
        .unwrap();
        let gap = 1.0 - dense.slem;
        let rel = (fo.slem - dense.slem) / gap;
        assert!(
            rel < 1e-3,
            "{side}×{side}: first-order {} vs dense {} ({rel:.2e} of the gap)",
            fo.slem,
            dense.slem
        );
        // The chain's SLEM as the dense eigenvalue routine computes it agrees with the Krylov one.
        let exact = ergoscan_core::sequencer::slem(&fo.chain.to_dense()).unwrap();
        assert!((exact - fo.slem).abs() < 1e-9, "{exact} vs {}", fo.slem);
        assert!(fo.slem <= fo.metropolis_slem);
        let Certificate::LowerBound { bound } = fo.certificate else {
            panic!("{:?}", fo.certificate)
        };
        assert!(
            bound <= dense.slem + 1e-7,
            "{side}: bound {bound} above the optimum {}",
            dense.slem
        );
        check_sparse_chain(ChainMethod::Fmrmc, &graph, &fo.target, &fo.chain, 1e-9).unwrap();
    }
}

/// The path with a uniform target: the fastest reversible chain moves with probability ½ along
/// every edge, SLEM cos(π/n) (Boyd, Diaconis and Xiao 2004; here MH is that chain too), and the
/// bound certifies it.
#[test]
fn the_path_reaches_its_closed_form() {
    let n = 12;
    let graph = RegionGraph::path(n).unwrap();
    let fo = fmrmc_uniform(&graph);
    let optimum = (std::f64::consts::PI / n as f64).cos();
    assert!(
        (fo.slem - optimum) / (1.0 - optimum) < 1e-3,
        "{} vs {optimum}",
        fo.slem
    );
    assert!(fo.slem >= optimum - 1e-9);
    assert!(fo.relative_gap().unwrap() < 0.05, "{:?}", fo.relative_gap());
}

/// A 300-cell double bottom with one-way openings: the chains are valid and never worse than MH
/// (FMRMC's gap `1 − SLEM` is 1.38× MH's: 0.993934 against 0.995615, certified within 6.4 % of
/// its gap), the lower bound lies below the returned SLEM, MUB and the upper bound use no one-way
/// edge and say so; graphs without self-loops are refused.
#[test]
fn a_double_bottom_is_never_worse_than_metropolis_and_reports_what_it_proved() {
    let graph = double_bottom(15, 5, 9);
    let w = target(graph.len(), 4);
    let opts = FirstOrderOptions {
        max_iterations: 400,
        ..FirstOrderOptions::default()
    };
    let fmrmc = design_sparse(&graph, &w, ChainMethod::Fmrmc, &opts).unwrap();
    assert!(
        fmrmc.slem <= fmrmc.metropolis_slem + 1e-12,
        "{} vs {}",
        fmrmc.slem,
        fmrmc.metropolis_slem
    );
    check_sparse_chain(
        ChainMethod::Fmrmc,
        &graph,
        &fmrmc.target,
        &fmrmc.chain,
        1e-9,
    )
    .unwrap();
    let ratio = (1.0 - fmrmc.slem) / (1.0 - fmrmc.metropolis_slem);
    assert!(ratio > 1.3 && !fmrmc.fell_back, "gap ratio {ratio}");
    assert!(
        fmrmc.relative_gap().unwrap() < 0.1,
        "{:?}",
        fmrmc.relative_gap()
    );
    let Certificate::LowerBound { bound } = fmrmc.certificate else {
        panic!("{:?}", fmrmc.certificate)
    };
    assert!(
        bound < fmrmc.slem && bound > 0.0,
        "{bound} vs {}",
        fmrmc.slem
    );
    let mh = design_sparse(&graph, &w, ChainMethod::MetropolisHastings, &opts).unwrap();
    assert_eq!(mh.certificate, Certificate::ClosedForm);
    assert!((mh.slem - fmrmc.metropolis_slem).abs() < 1e-12);
    let mub = design_sparse(&graph, &w, ChainMethod::ModifiedUpperBound, &opts).unwrap();
    assert!(matches!(
        mub.certificate,
        Certificate::NotCertified {
            restricted_bound: Some(_),
            ..
        }
    ));
    assert!(mub.slem <= mub.metropolis_slem + 1e-12);
    let demc = design_sparse(&graph, &w, ChainMethod::DiscountedErgodic, &opts).unwrap();
    // λ_max on q⊥ of a chain no worse than MH's, hence at most MH's SLEM.
    assert!(demc.objective <= demc.metropolis_slem + 1e-12);
    let ub = design_sparse(&graph, &w, ChainMethod::UpperBound, &opts).unwrap();
    assert!(ub.objective <= ub.metropolis_objective + 1e-12);
    assert!(matches!(
        ub.certificate,
        Certificate::NotCertified {
            restricted_bound: Some(b),
            ..
        } if b <= ub.objective
    ));
    check_sparse_chain(ChainMethod::UpperBound, &graph, &ub.target, &ub.chain, 1e-9).unwrap();
    let err = design_sparse(
        &graph.clone().with_self_loops(false),
        &w,
        ChainMethod::Fmrmc,
        &opts,
    )
    .unwrap_err();
    assert!(err.to_string().contains("self-loops"), "{err}");
}

/// The even cycle of 300 regions with a uniform target: Metropolis-Hastings moves with
/// probability ½ each way and never stays, so it is periodic (SLEM 1); the fastest reversible
/// chain (by the rotations' symmetry, the same `p` on every edge, eigenvalues
/// `1 − 2p + 2p cos(2πk/n)`) balances the second eigenvalue against `1 − 4p`:
/// `p = 1/(3 − c)`, SLEM `(1 + c)/(3 − c)` with `c = cos(2π/n)` (Boyd, Diaconis and Xiao 2004),
/// a gap `1 − SLEM` of 2.2e-4. Both ends of the spectrum bind and their eigenvalues come in
/// pairs, as at ship scale.
#[test]
fn the_even_cycle_reaches_its_closed_form() {
    let n = 300;
    let graph = RegionGraph::cycle(n).unwrap();
    let fo = fmrmc_uniform(&graph);
    let c = (2.0 * std::f64::consts::PI / n as f64).cos();
    let optimum = (1.0 + c) / (3.0 - c);
    assert!(
        (fo.metropolis_slem - 1.0).abs() < 1e-9,
        "{}",
        fo.metropolis_slem
    );
    assert!(!fo.fell_back);
    let rel = (fo.slem - optimum) / (1.0 - optimum);
    // Measured: 1.3e-8 of the gap, the bound 1.4e-5 of the gap below (355 evaluations).
    assert!(rel < 1e-4, "{} vs {optimum}: {rel:.2e} of the gap", fo.slem);
    assert!(
        fo.slem >= optimum - 1e-9,
        "{} below the optimum {optimum}",
        fo.slem
    );
    let Certificate::LowerBound { bound } = fo.certificate else {
        panic!("{:?}", fo.certificate)
    };
    assert!(
        bound <= optimum + 1e-12,
        "bound {bound} above the optimum {optimum}"
    );
    assert!(fo.relative_gap().unwrap() < 1e-4, "{:?}", fo.relative_gap());
    check_sparse_chain(ChainMethod::Fmrmc, &graph, &fo.target, &fo.chain, 1e-9).unwrap();
}

/// The solver's block Krylov work runs on rayon's threads in units whose arithmetic does not depend
/// on the thread count: the same design, bit for bit, on 1 and 2 threads.
#[test]
fn the_design_is_the_same_bits_on_one_and_two_threads() {
    let graph = double_bottom(15, 10, 3);
    let w = target(graph.len(), 6);
    let opts = FirstOrderOptions {
        max_iterations: 30,
        ..FirstOrderOptions::default()
    };
    let on = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| design_sparse(&graph, &w, ChainMethod::Fmrmc, &opts).unwrap())
    };
    let (one, two) = (on(1), on(2));
    assert_eq!(one.slem.to_bits(), two.slem.to_bits());
    assert_eq!(one.metropolis_slem.to_bits(), two.metropolis_slem.to_bits());
    assert_eq!(one.slem_residual.to_bits(), two.slem_residual.to_bits());
    assert_eq!(one, two);
    // And the design did something: 30 evaluations improve on Metropolis-Hastings's SLEM.
    assert!(
        one.slem < one.metropolis_slem && !one.fell_back,
        "{} vs {}",
        one.slem,
        one.metropolis_slem
    );
}

/// `‖P − w1ᵀ‖₂` computed densely (nalgebra's SVD).
fn dense_upper_bound(chain: &SparseChain, w: &[f64]) -> f64 {
    let mut b = chain.to_dense();
    for j in 0..b.ncols() {
        for (i, wi) in w.iter().enumerate() {
            b[(i, j)] -= wi;
        }
    }
    b.singular_values().max()
}

/// The upper bound by the first-order solver on small graphs against the dense interior-point
/// optimum: with a uniform target (on an undirected graph a symmetric chain is optimal, so the
/// optimum over the reversible chains is the dense one) within 1e-3 of the gap and certified; with
/// a target far from uniform, over the reversible chains only, at least the dense optimum, at most
/// Metropolis-Hastings's value, with its restricted bound below, and that bound above the dense
/// optimum: the reversible restriction is not exact for such targets. The reported objective is the
/// dense `‖P − w1ᵀ‖₂` of the returned chain. Measured (first-order, dense): 3×3 uniform 0.6925691,
/// 0.6925512 (5.8e-5 of the gap); 7×7 uniform 0.94175815, 0.94175802; 3×3 non-uniform 0.846054
/// (restricted bound 0.846006), 0.839088; the 50-cell double bottom, non-uniform, 1.0000586
/// (bound 0.99974; Metropolis-Hastings 1.1356), 0.996888.
#[test]
fn the_upper_bound_against_the_interior_point_optimum() {
    let bottom = double_bottom(5, 5, 2);
    let graphs = [
        ("3×3", RegionGraph::grid(3, 3).unwrap()),
        ("5×5", RegionGraph::grid(5, 5).unwrap()),
        ("7×7", RegionGraph::grid(7, 7).unwrap()),
        ("double bottom", bottom),
    ];
    for (name, graph) in &graphs {
        let n = graph.len();
        for (uniform, w) in [(true, vec![1.0; n]), (false, target(n, n as u64))] {
            let dense = design_chain(
                graph,
                &w,
                ChainMethod::UpperBound,
                &DesignOptions::default(),
            )
            .unwrap();
            let fo = design_sparse(
                graph,
                &w,
                ChainMethod::UpperBound,
                &FirstOrderOptions::default(),
            )
            .unwrap();
            let exact = dense_upper_bound(&fo.chain, &fo.target);
            let rel = (fo.objective - dense.objective) / (1.0 - dense.objective).abs();
            assert!(
                (exact - fo.objective).abs() < 1e-8,
                "{name}: {exact} vs {}",
                fo.objective
            );
            assert!(fo.objective <= fo.metropolis_objective + 1e-12);
            assert!(
                fo.objective >= dense.objective - 1e-9,
                "{name}: {} below the optimum {}",
                fo.objective,
                dense.objective
            );
            check_sparse_chain(ChainMethod::UpperBound, graph, &fo.target, &fo.chain, 1e-9)
                .unwrap();
            let bound = match fo.certificate {
                Certificate::LowerBound { bound } => {
                    assert!(uniform && graph.is_undirected());
                    assert!(rel < 1e-3, "{name}: {rel:.2e} of the gap");
                    assert!(bound <= dense.objective + 1e-7, "{bound}");
                    bound
                }
                Certificate::NotCertified {
                    restricted_bound: Some(bound),
                    ..
                } => {
                    assert!(!uniform || !graph.is_undirected());
                    // Within 1.5e-3 of the gap of the optimum over the reversible chains, by the
                    // bound (measured on the grids: 3.1e-4, 3.5e-4, 1.2e-3).
                    if !name.starts_with("double") {
                        let certified = (fo.objective - bound) / (1.0 - fo.objective);
                        assert!(certified < 1.5e-3, "{name}: {certified:.2e}");
                    }
                    if !uniform {
                        // The reversible chains lose: their optimum is at least the bound, which
                        // lies above the optimum of all chains (3×3: 0.846006 against 0.839088).
                        assert!(bound > dense.objective + 1e-3, "{name}: {bound}");
                    }
                    bound
                }
                ref other => panic!("{other:?}"),
            };
            assert!(bound <= fo.objective, "{bound} vs {}", fo.objective);
        }
    }
}

/// A redesign for a nearby target (six regions' weights cut to a tenth, as after visits) started
/// from the previous design on the same graph gets a quarter of the evaluations and ends within 1e-3
/// of the gap of the cold design (measured: SLEM 0.9930957 after 500 evaluations against 0.9930910
/// after 2,001, 6.8e-4 of the gap; MH 0.9955135), no worse than MH, checked; the same bits on 1 and 2 threads; from another
/// method's design it is the cold design, bit for bit.
#[test]
fn a_warm_started_redesign_for_a_nearby_target() {
    let graph = double_bottom(15, 5, 5);
    let n = graph.len();
    let w1 = target(n, 8);
    let mut w2 = w1.clone();
    for i in [3, 40, 41, 77, 120, 121] {
        w2[i] *= 0.1;
    }
    let opts = FirstOrderOptions::default();
    let method = ChainMethod::Fmrmc;
    let (_, warm) = design_sparse_warm(&graph, &w1, method, &opts, None).unwrap();
    let warm = warm.expect("a first-order design leaves a warm start");
    let cold = design_sparse(&graph, &w2, method, &opts).unwrap();
    let on = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| design_sparse_warm(&graph, &w2, method, &opts, Some(&warm)).unwrap())
    };
    let (hot, next) = on(1);
    assert_eq!((hot.clone(), next), on(2));
    let rel = (hot.slem - cold.slem) / (1.0 - cold.slem);
    assert!(
        hot.iterations <= cold.iterations / 4 + 1,
        "{}",
        hot.iterations
    );
    assert!(rel < 1e-3, "{rel:.2e} of the gap");
    assert!(hot.slem <= hot.metropolis_slem && !hot.fell_back);
    check_sparse_chain(method, &graph, &hot.target, &hot.chain, 1e-9).unwrap();
    // Another method's warm start is not used.
    let (demc, _) = design_sparse_warm(
        &graph,
        &w2,
        ChainMethod::DiscountedErgodic,
        &opts,
        Some(&warm),
    )
    .unwrap();
    let demc_cold = design_sparse(&graph, &w2, ChainMethod::DiscountedErgodic, &opts).unwrap();
    assert_eq!(demc, demc_cold);
}

/// The upper bound's optimum for a target far from uniform cuts regions off (12-cell double bottom,
/// weights from 0.05 to 11). The returned chain is the solver's mixed with a tenth of
/// Metropolis-Hastings's: irreducible, valid, its objective below MH's and its gap `1 − SLEM` at
/// least a tenth of MH's (measured: objective 1.39994 against MH's 1.51485; SLEM 0.999222 against
/// 0.998223, 44 % of MH's gap). A uniform target's optimum is irreducible and left alone.
#[test]
fn a_reducible_upper_bound_is_mixed_with_metropolis() {
    let graph = double_bottom(2, 3, 1);
    let n = graph.len();
    let w: Vec<f64> = (0..n)
        .map(|i| [0.05, 6.0, 0.3, 1.0][i % 4] * (1.0 + 0.1 * i as f64))
        .collect();
    let d = design_sparse(
        &graph,
        &w,
        ChainMethod::UpperBound,
        &FirstOrderOptions::default(),
    )
    .unwrap();
    assert_eq!(d.metropolis_share, CONNECTING_SHARE);
    assert!(d.chain.unreached_regions().is_empty());
    check_sparse_chain(ChainMethod::UpperBound, &graph, &d.target, &d.chain, 1e-9).unwrap();
    assert!((dense_upper_bound(&d.chain, &d.target) - d.objective).abs() < 1e-8);
    assert!(
        d.objective < d.metropolis_objective,
        "{} vs {}",
        d.objective,
        d.metropolis_objective
    );
    assert!(
        1.0 - d.slem >= CONNECTING_SHARE * (1.0 - d.metropolis_slem) - 1e-9,
        "SLEM {} against MH's {}",
        d.slem,
        d.metropolis_slem
    );
    let uniform = design_sparse(
        &graph,
        &vec![1.0; n],
        ChainMethod::UpperBound,
        &FirstOrderOptions::default(),
    )
    .unwrap();
    assert_eq!(uniform.metropolis_share, 0.0);
    assert!(uniform.slem < 1.0);
}
