//! The policies on small graphs with hand-made entropies.

use super::*;
use crate::sequencer::RegionGraph;
use rand::SeedableRng;

fn view<'a>(
    graph: &'a RegionGraph,
    current: usize,
    entropy: &'a [f64],
    visits: &'a [usize],
) -> PolicyView<'a> {
    PolicyView {
        graph,
        current,
        moves_made: 0,
        moves_total: 20,
        region_entropy: entropy,
        region_weight: entropy,
        planner: crate::sim::planning::PlannerSpec::default(),
        region_probability: entropy,
        visits,
    }
}

#[test]
fn random_is_uniform_over_out_neighbours_and_never_stays() {
    let g = RegionGraph::tank_grid(false);
    let h = vec![0.5; 9];
    let v = vec![0; 9];
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut counts = [0usize; 9];
    for _ in 0..8000 {
        counts[RandomPolicy
            .choose(&view(&g, 4, &h, &v), &mut rng)
            .unwrap()
            .next] += 1;
    }
    // Region 4's out-neighbours are 1, 3, 5, 7: 2000 each (sd ~39).
    for r in 0..9 {
        if [1, 3, 5, 7].contains(&r) {
            assert!((counts[r] as f64 - 2000.0).abs() < 160.0, "{counts:?}");
        } else {
            assert_eq!(counts[r], 0, "{counts:?}");
        }
    }
    // On the directed grid, 1 -> 4 is one-way: from 4 the robot cannot go to 1.
    let g = RegionGraph::tank_grid(true);
    for _ in 0..200 {
        assert_ne!(
            RandomPolicy
                .choose(&view(&g, 4, &h, &v), &mut rng)
                .unwrap()
                .next,
            1
        );
    }
}

#[test]
fn greedy_takes_the_most_uncertain_neighbour_and_breaks_ties_at_random() {
    let g = RegionGraph::tank_grid(false);
    let v = vec![0; 9];
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    // The current region has the highest entropy, but greedy never stays.
    let h = [0.1, 0.3, 0.2, 0.6, 0.69, 0.5, 0.0, 0.65, 0.4];
    assert_eq!(
        GreedyPolicy
            .choose(&view(&g, 4, &h, &v), &mut rng)
            .unwrap()
            .next,
        7
    );
    let h = [0.1, 0.6, 0.2, 0.6, 0.69, 0.5, 0.0, 0.6, 0.4];
    let mut seen = [0usize; 9];
    for _ in 0..3000 {
        seen[GreedyPolicy
            .choose(&view(&g, 4, &h, &v), &mut rng)
            .unwrap()
            .next] += 1;
    }
    assert_eq!(seen[5], 0);
    for r in [1, 3, 7] {
        assert!((seen[r] as f64 - 1000.0).abs() < 120.0, "{seen:?}");
    }
}

#[test]
fn ergodic_moves_to_the_plans_second_region_and_replans_as_told() {
    let g = RegionGraph::tank_grid(false);
    let h = [0.2, 0.3, 0.4, 0.5, 0.6, 0.2, 0.3, 0.4, 0.5];
    let v = vec![0; 9];
    for method in [MethodName::Mh, MethodName::Mub] {
        let options = ErgodicOptions {
            method,
            ..ErgodicOptions::default()
        };
        let mut p = PolicySpec::Ergodic(options).build();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let c = p.choose(&view(&g, 0, &h, &v), &mut rng).unwrap();
        let plan = c.plan.expect("a plan record");
        assert_eq!(plan.sequence.len(), 10);
        assert_eq!(plan.sequence[0], 0);
        assert_eq!(c.next, plan.sequence[1]);
        assert!(plan.replanned && !plan.all_known);
        let total: f64 = h.iter().sum();
        for (wi, hi) in plan.target_w.iter().zip(&h) {
            assert!((wi - hi / total).abs() < 1e-12);
        }
        // The chain is column-stochastic with P w = w.
        let chain = plan.chain.expect("the chain");
        for j in 0..9 {
            assert!((chain.column(j).sum() - 1.0).abs() < 1e-9);
            let pw: f64 = (0..9).map(|k| chain[(j, k)] * plan.target_w[k]).sum();
            assert!((pw - plan.target_w[j]).abs() < 1e-6);
        }
        assert!(
            (crate::sequencer::tv_distance(&plan.sequence, &plan.target_w) - plan.tv).abs() < 1e-15
        );
        // Same target again: the chain is reused, not designed again.
        let c2 = p.choose(&view(&g, c.next, &h, &v), &mut rng).unwrap();
        assert_eq!(c2.plan.unwrap().sequence[0], c.next);
        let s = p.stats();
        assert_eq!(
            (s.chain_designs, s.chain_reuses, s.plans),
            (1, 1, 2),
            "{method:?}"
        );
    }
    // Replanning every 3 moves follows the plan in between.
    let options = ErgodicOptions {
        replan_every: 3,
        method: MethodName::Mh,
        ..ErgodicOptions::default()
    };
    let mut p = PolicySpec::Ergodic(options).build();
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let first = p.choose(&view(&g, 0, &h, &v), &mut rng).unwrap();
    let seq = first.plan.as_ref().unwrap().sequence.clone();
    let mut at = first.next;
    for &planned in &seq[2..=3] {
        let c = p.choose(&view(&g, at, &h, &v), &mut rng).unwrap();
        assert_eq!(c.next, planned);
        assert!(!c.plan.unwrap().replanned);
        at = c.next;
    }
    let c = p.choose(&view(&g, at, &h, &v), &mut rng).unwrap();
    assert!(c.plan.unwrap().replanned);
    assert_eq!(p.stats().plans, 2);
}

#[test]
fn ergodic_exact_plans_the_tv_optimal_walk() {
    let g = RegionGraph::path(3).unwrap();
    // w = (0.2, 0.6, 0.2) over 5 visits from region 0: the optimum visits 0 once, 1 three times,
    // 2 once: 0 1 1 2 1 (or 0 1 2 1 1...): TV 0; the exact search returns the lexicographically first.
    let h = [0.2, 0.6, 0.2];
    let v = vec![0; 3];
    let options = ErgodicOptions {
        horizon: 5,
        ..ErgodicOptions::default()
    };
    let mut p = PolicySpec::ErgodicExact(options).build();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let c = p.choose(&view(&g, 0, &h, &v), &mut rng).unwrap();
    let plan = c.plan.unwrap();
    assert!(plan.tv < 1e-12, "{plan:?}");
    assert_eq!(plan.sequence, vec![0, 1, 1, 1, 2]);
    assert!(plan.chain.is_none());
    assert_eq!(c.next, 1);
}

#[test]
fn when_every_region_is_known_the_planner_says_so_and_patrols_uniformly() {
    let g = RegionGraph::tank_grid(false);
    let h = [0.0; 9];
    let v = vec![0; 9];
    for spec in [
        PolicySpec::Ergodic(ErgodicOptions::default()),
        PolicySpec::ErgodicExact(ErgodicOptions::default()),
    ] {
        let mut p = spec.build();
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        let c = p.choose(&view(&g, 4, &h, &v), &mut rng).unwrap();
        let plan = c.plan.unwrap();
        assert!(plan.all_known);
        assert!(plan.target_w.iter().all(|&w| (w - 1.0 / 9.0).abs() < 1e-15));
        assert!(g.has_edge(4, c.next) || c.next == 4);
        assert_eq!(p.stats().all_known, 1);
    }
}

#[test]
fn parameters_are_checked_by_name() {
    let field = |spec: PolicySpec| match spec.check(9) {
        Err(crate::sim::ScenarioError::Invalid { field, .. }) => field,
        other => panic!("{other:?}"),
    };
    let o = ErgodicOptions::default();
    assert_eq!(
        field(PolicySpec::Ergodic(ErgodicOptions {
            horizon: 0,
            ..o.clone()
        })),
        "horizon"
    );
    assert_eq!(
        field(PolicySpec::ErgodicExact(ErgodicOptions {
            horizon: 1,
            ..o.clone()
        })),
        "horizon"
    );
    assert_eq!(
        field(PolicySpec::Ergodic(ErgodicOptions {
            rollouts: 0,
            ..o.clone()
        })),
        "rollouts"
    );
    assert_eq!(
        field(PolicySpec::Ergodic(ErgodicOptions {
            replan_every: 0,
            ..o.clone()
        })),
        "replan_every"
    );
    assert_eq!(
        field(PolicySpec::Ergodic(ErgodicOptions {
            w_min: 0.2,
            ..o.clone()
        })),
        "w_min"
    );
    assert!(PolicySpec::Ergodic(o.clone()).check(9).is_ok());
    assert!(PolicySpec::Random.check(9).is_ok());
}

#[test]
fn policy_lists_parse() {
    let o = ErgodicOptions {
        method: MethodName::Fmrmc,
        ..ErgodicOptions::default()
    };
    let labels = |text: &str| {
        PolicySpec::parse_list(text, &o)
            .unwrap()
            .iter()
            .map(PolicySpec::label)
            .collect::<Vec<_>>()
    };
    assert_eq!(
        labels("all"),
        ["random", "greedy", "ergodic-fmrmc", "ergodic-exact"]
    );
    assert_eq!(labels("paper"), ["random", "greedy", "ergodic-fmrmc"]);
    assert_eq!(labels("greedy, random,greedy"), ["greedy", "random"]);
    let e = PolicySpec::parse_list("random,sideways", &o).unwrap_err();
    assert!(
        e.to_string()
            .contains("--policy: unknown policy \"sideways\""),
        "{e}"
    );
    assert!(PolicySpec::parse_list(" , ", &o).is_err());
    assert_eq!(
        PolicySpec::Ergodic(ErgodicOptions::default()).paper_figures(),
        Some((0.355, 0.525))
    );
    assert_eq!(PolicySpec::Ergodic(o).paper_figures(), None);
}

#[test]
fn history_target_scores_the_whole_trial() {
    // For any plan from the current region, K · TV(plan, w') = (H + K − 1) · TV(history + plan[1..], w).
    use rand::RngExt;
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    for _ in 0..200 {
        let n = 5;
        let mut w: Vec<f64> = (0..n).map(|_| rng.random::<f64>() + 0.01).collect();
        let s: f64 = w.iter().sum();
        w.iter_mut().for_each(|x| *x /= s);
        let history: Vec<usize> = (0..rng.random_range(1..15))
            .map(|_| rng.random_range(0..n))
            .collect();
        let current = *history.last().unwrap();
        let mut visits = vec![0; n];
        history.iter().for_each(|&r| visits[r] += 1);
        let k = rng.random_range(2..8);
        let plan: Vec<usize> = std::iter::once(current)
            .chain((1..k).map(|_| rng.random_range(0..n)))
            .collect();
        let target = history_target(&w, &visits, current, k);
        assert!((target.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        let whole: Vec<usize> = history.iter().chain(&plan[1..]).copied().collect();
        let lhs = k as f64 * crate::sequencer::tv_distance(&plan, &target);
        let rhs = whole.len() as f64 * crate::sequencer::tv_distance(&whole, &w);
        assert!((lhs - rhs).abs() < 1e-9, "{lhs} vs {rhs}");
    }
}

#[test]
fn every_policy_name_has_its_own_label_and_title() {
    let options = ErgodicOptions::default();
    let specs: Vec<PolicySpec> = POLICY_NAMES
        .iter()
        .map(|n| PolicySpec::named(n, &options).expect("a known name"))
        .collect();
    for (a, sa) in specs.iter().enumerate() {
        for sb in &specs[a + 1..] {
            assert_ne!(sa.label(), sb.label());
            assert_ne!(sa.title(), sb.title(), "{} and {}", sa.label(), sb.label());
        }
    }
    assert!(
        specs[4].title().ends_with("with visit memory"),
        "{}",
        specs[4].title()
    );
}

fn with_planner<'a>(mut v: PolicyView<'a>, weight: &'a [f64], stay: bool) -> PolicyView<'a> {
    v.region_weight = weight;
    v.planner.stay = stay;
    v
}

#[test]
fn with_stay_random_and_greedy_consider_the_current_region() {
    let g = RegionGraph::tank_grid(false);
    let h = [0.1, 0.3, 0.2, 0.6, 0.69, 0.5, 0.0, 0.65, 0.4];
    let v = vec![0; 9];
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    // Greedy stays where the current region's weight is the highest (the seed code's self-loop).
    let view_stay = with_planner(view(&g, 4, &h, &v), &h, true);
    assert_eq!(GreedyPolicy.choose(&view_stay, &mut rng).unwrap().next, 4);
    // Random: uniform over {1, 3, 4, 5, 7}, 1000 each of 5000 (sd ~28).
    let mut counts = [0usize; 9];
    for _ in 0..5000 {
        counts[RandomPolicy.choose(&view_stay, &mut rng).unwrap().next] += 1;
    }
    for r in 0..9 {
        if [1, 3, 4, 5, 7].contains(&r) {
            assert!((counts[r] as f64 - 1000.0).abs() < 120.0, "{counts:?}");
        } else {
            assert_eq!(counts[r], 0);
        }
    }
    // Greedy scores the planning weight, not the entropy: with weights favouring 1 it goes to 1.
    let w = [0.0, 9.0, 0.0, 1.0, 2.0, 1.0, 0.0, 1.0, 0.0];
    let by_weight = with_planner(view(&g, 4, &h, &v), &w, false);
    assert_eq!(GreedyPolicy.choose(&by_weight, &mut rng).unwrap().next, 1);
    // Without self-loops staying is never a candidate.
    let loopless = RegionGraph::new(2, &[(0, 1), (1, 0)], false).unwrap();
    let (h2, v2) = ([0.6, 0.1], [0usize; 2]);
    let no_loops = with_planner(view(&loopless, 0, &h2, &v2), &h2, true);
    assert_eq!(no_loops.candidates(), vec![1]);
}

#[test]
fn ergodic_chain_samples_the_column_and_redesigns_every_horizon_moves() {
    let g = RegionGraph::tank_grid(false);
    let h = [0.2, 0.3, 0.4, 0.5, 0.6, 0.2, 0.3, 0.4, 0.5];
    let h2 = [0.6, 0.3, 0.4, 0.5, 0.1, 0.2, 0.3, 0.4, 0.5];
    let v = vec![0; 9];
    let options = ErgodicOptions {
        method: MethodName::Demc,
        horizon: 3,
        ..ErgodicOptions::default()
    };
    let spec = PolicySpec::ErgodicChain(options.clone());
    assert_eq!(spec.label(), "ergodic-chain-demc");
    let mut p = spec.build();
    assert_eq!(p.label(), "ergodic-chain-demc");
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let mut at = |p: &mut Box<dyn Policy>, moves: usize, current: usize, h: &[f64]| {
        let mut vw = view(&g, current, h, &v);
        vw.moves_made = moves;
        p.choose(&vw, &mut rng).unwrap()
    };
    let c0 = at(&mut p, 0, 4, &h);
    let plan = c0.plan.clone().unwrap();
    assert!(plan.replanned);
    assert_eq!(plan.sequence, vec![4, c0.next]);
    let chain = plan.chain.clone().unwrap();
    assert!(chain[(c0.next, 4)] > 0.0, "a move the chain allows");
    // Moves 1 and 2 keep the chain even though the target changed; move 3 redesigns it.
    let c1 = at(&mut p, 1, c0.next, &h2);
    assert!(!c1.plan.as_ref().unwrap().replanned);
    assert_eq!(c1.plan.as_ref().unwrap().chain.as_ref().unwrap(), &chain);
    let c3 = at(&mut p, 3, c1.next, &h2);
    assert!(c3.plan.as_ref().unwrap().replanned);
    assert_ne!(c3.plan.as_ref().unwrap().chain.as_ref().unwrap(), &chain);
    assert_eq!(p.stats().chain_designs, 2);
    // The next region follows the column: from region 4 over many draws, frequencies ≈ P[·][4].
    let mut p = PolicySpec::ErgodicChain(ErgodicOptions {
        horizon: 1000,
        ..options
    })
    .build();
    let mut counts = [0usize; 9];
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    for k in 0..4000 {
        let mut vw = view(&g, 4, &h, &v);
        vw.moves_made = k + 1;
        counts[p.choose(&vw, &mut rng).unwrap().next] += 1;
    }
    let mut vw = view(&g, 4, &h, &v);
    vw.moves_made = 1;
    let column = p
        .choose(&vw, &mut rng)
        .unwrap()
        .plan
        .unwrap()
        .chain
        .unwrap();
    for r in 0..9 {
        let want = 4000.0 * column[(r, 4)];
        assert!(
            (counts[r] as f64 - want).abs() < 5.0 * want.max(1.0).sqrt() + 1.0,
            "{counts:?} vs {want}"
        );
    }
}

#[test]
fn ergodic_on_a_large_graph_walks_the_sparse_metropolis_chain() {
    // 13 × 20 = 260 regions: above the crossover, so the chain is sparse.
    let g = RegionGraph::grid(13, 20).unwrap();
    let n = g.len();
    let h: Vec<f64> = (0..n).map(|i| 0.1 + (i * 37 % 11) as f64 / 20.0).collect();
    let v = vec![0; n];
    for planner in [Planner::Rollouts, Planner::Chain] {
        let options = ErgodicOptions {
            method: MethodName::Mh,
            ..ErgodicOptions::default()
        };
        let mut p = ErgodicPolicy::new(options, planner);
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let c = p.choose(&view(&g, 27, &h, &v), &mut rng).unwrap();
        let plan = c.plan.expect("a plan record");
        assert!(plan.chain.is_none() && plan.slem.is_none());
        let sparse = plan.sparse_chain.expect("the sparse chain");
        // The dense Metropolis-Hastings design of the same target, entry for entry.
        let dense = crate::sequencer::design_chain(
            &g,
            &plan.target_w,
            crate::sequencer::ChainMethod::MetropolisHastings,
            &crate::sequencer::DesignOptions::default(),
        )
        .unwrap();
        assert!((sparse.to_dense() - &dense.p).abs().max() < 1e-15);
        assert!(c.next == 27 || g.out_neighbours(27).contains(&c.next));
        for s in plan.sequence.windows(2) {
            assert!(sparse.get(s[1], s[0]) > 0.0, "move {s:?} not in P");
        }
        assert!(
            (crate::sequencer::tv_distance(&plan.sequence, &plan.target_w) - plan.tv).abs() < 1e-12
        );
    }
    // The upper bound takes the first-order solver too; without self-loops it (like every design
    // but MH) is refused before any trial, naming the policy.
    let spec = PolicySpec::Ergodic(ErgodicOptions {
        method: MethodName::Ub,
        ..ErgodicOptions::default()
    });
    assert!(spec.check_graph(&g).is_ok());
    let err = spec
        .check_graph(&g.clone().with_self_loops(false))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("ergodic-ub") && err.contains("260 regions"),
        "{err}"
    );
    assert!(
        PolicySpec::ErgodicExact(ErgodicOptions::default())
            .check_graph(&g)
            .is_ok()
    );
}

/// On a small graph (the dense solver's) the upper bound's optimum for a target far from uniform
/// can cut regions off (12-cell double bottom, log-normal region weights). The policy mixes it with
/// a tenth of Metropolis-Hastings's chain: the chain it walks is irreducible, keeps the target, its
/// SLEM is below 1, and the design is counted mixed (not reducible). FMRMC's optimum for the same
/// target is irreducible, used as designed and counted in neither.
#[test]
fn reducible_dense_designs_are_mixed_and_counted() {
    use crate::sequencer::graph::DoubleBottom;
    use crate::sequencer::{Chain, ChainMethod, DesignOptions, design_chain, slem};
    use nalgebra::DVector;
    use rand::RngExt;
    let g = DoubleBottom {
        bays: 2,
        frames: 3,
        sides: 2,
        seed: 1,
        ..DoubleBottom::default()
    }
    .generate()
    .unwrap();
    let n = g.len();
    let v = vec![0; n];
    let options = |method| ErgodicOptions {
        method,
        ..ErgodicOptions::default()
    };
    let design = |w: &[f64], m| design_chain(&g, w, m, &DesignOptions::default()).unwrap();
    // the first of a few log-normal weightings whose target has a reducible UB optimum
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let h = (0..8)
        .map(|_| -> Vec<f64> {
            (0..n)
                .map(|_| rng.random_range(-3.0..3.0f64).exp())
                .collect()
        })
        .find(|h| {
            let vw = view(&g, 0, h, &v);
            let w = vw.planner.target(h, options(MethodName::Ub).w_min).unwrap();
            !design(&w, ChainMethod::UpperBound).is_irreducible()
        })
        .expect("a target with a reducible upper-bound optimum");
    let walk = |method: MethodName| {
        let mut p = ErgodicPolicy::new(options(method), Planner::Chain);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let c = p.choose(&view(&g, 0, &h, &v), &mut rng).unwrap();
        (p.stats(), c.plan.expect("a plan record"))
    };
    let (ub, plan) = walk(MethodName::Ub);
    assert_eq!(
        (ub.chain_designs, ub.chains_reducible, ub.chains_mixed),
        (1, 0, 1)
    );
    let p = plan.chain.expect("the dense chain");
    let w = DVector::from_column_slice(&plan.target_w);
    let designed = design(&plan.target_w, ChainMethod::UpperBound);
    let mh = design(&plan.target_w, ChainMethod::MetropolisHastings);
    assert!((&p - (&designed.p * 0.9 + &mh.p * 0.1)).abs().max() < 1e-15);
    let e = (&p * &w - &w).abs().max();
    assert!(e < 1e-9, "P w = w: {e:e}");
    let walked = Chain {
        p: p.clone(),
        ..designed
    };
    assert!(walked.is_irreducible());
    let s = plan.slem.expect("a dense SLEM");
    assert!(s < 1.0 && (s - slem(&p).unwrap()).abs() < 1e-15, "SLEM {s}");
    let (fmrmc, plan) = walk(MethodName::Fmrmc);
    assert_eq!(
        (
            fmrmc.chain_designs,
            fmrmc.chains_reducible,
            fmrmc.chains_mixed
        ),
        (1, 0, 0)
    );
    let designed = design(&plan.target_w, ChainMethod::Fmrmc);
    assert_eq!(plan.chain.expect("the dense chain"), designed.p);
}

/// Above the crossover (a 260-cell double bottom: first-order designs) the upper bound's optimum
/// for a target far from uniform cuts regions off, as on the small graph above. The policy walks
/// the design mixed with a tenth of Metropolis-Hastings's chain and counts it mixed: the count a
/// study's `diagnostics.totals.chains_mixed` sums. The chain it walks is irreducible and keeps
/// the target, and its SLEM is below 1. The next design, for a target near uniform, is used as
/// designed and counted in neither.
#[test]
fn reducible_first_order_designs_are_mixed_and_counted() {
    use crate::sequencer::graph::DoubleBottom;
    let g = DoubleBottom {
        bays: 13,
        frames: 10,
        sides: 2,
        seed: 1,
        ..DoubleBottom::default()
    }
    .generate()
    .unwrap();
    let n = g.len();
    assert!(n == 260 && super::scale::is_large(&g));
    let far: Vec<f64> = (0..n)
        .map(|i| [0.05, 6.0, 0.3, 1.0][i % 4] * (1.0 + 0.1 * i as f64))
        .collect();
    let near: Vec<f64> = (0..n).map(|i| 1.0 + 0.01 * (i % 7) as f64).collect();
    let v = vec![0; n];
    let options = ErgodicOptions {
        method: MethodName::Ub,
        ..ErgodicOptions::default()
    };
    let mut policy = ErgodicPolicy::new(options, Planner::Chain);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut walk = |h: &[f64]| {
        let c = policy.choose(&view(&g, 0, h, &v), &mut rng).unwrap();
        (policy.stats(), c.plan.expect("a plan record"))
    };
    let (stats, plan) = walk(&far);
    assert_eq!(
        (
            stats.chain_designs,
            stats.chains_reducible,
            stats.chains_mixed
        ),
        (1, 0, 1)
    );
    assert!(plan.chain.is_none());
    let p = plan.sparse_chain.expect("the sparse chain");
    assert!(p.unreached_regions().is_empty());
    let e = p
        .mul_vec(&plan.target_w)
        .iter()
        .zip(&plan.target_w)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(e < 1e-12, "P w = w: {e:e}");
    let s = plan.slem.expect("the design's SLEM");
    assert!(s < 1.0, "SLEM {s}");
    let (stats, _) = walk(&near);
    assert_eq!(
        (
            stats.chain_designs,
            stats.chains_reducible,
            stats.chains_mixed
        ),
        (2, 0, 1)
    );
}
