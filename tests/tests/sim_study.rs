//! Trials and studies on the paper's tank: walks on the graph, common random numbers across
//! policies, what one visit does to the beliefs, and the same numbers on any thread count.

use ergoscan_core::sim::policy::PolicySpec;
use ergoscan_core::sim::scenario::{self, Scenario};
use ergoscan_core::sim::score::DEFAULT_BCE_CLAMP;
use ergoscan_core::sim::study::run_outcomes;
use ergoscan_core::sim::{ErgodicOptions, MethodName, StudyConfig, TrialOptions, run_trial};

fn paper(directed: bool) -> Scenario {
    Scenario::build(&scenario::paper_tank(directed), "builtin", None).unwrap()
}

fn mh() -> ErgodicOptions {
    // Metropolis-Hastings is closed form: fast, and needs no SDP solver.
    ErgodicOptions {
        method: MethodName::Mh,
        rollouts: 200,
        ..ErgodicOptions::default()
    }
}

#[test]
fn a_trial_is_a_walk_on_the_graph_scored_after_every_step() {
    for directed in [false, true] {
        let s = paper(directed);
        for spec in [
            PolicySpec::Random,
            PolicySpec::Greedy,
            PolicySpec::Ergodic(mh()),
        ] {
            for t in 0..3 {
                let setup = s.draw_trial(11, t);
                let mut p = spec.build();
                let o = run_trial(
                    &s,
                    &setup,
                    11,
                    p.as_mut(),
                    TrialOptions {
                        steps: 20,
                        bce_clamp: DEFAULT_BCE_CLAMP,
                    },
                    None,
                )
                .unwrap();
                assert_eq!(o.path.len(), 21);
                assert_eq!(o.path[0], 0);
                for w in o.path.windows(2) {
                    assert!(
                        w[0] == w[1] || s.graph.has_edge(w[0], w[1]),
                        "{} moved {} -> {}",
                        spec.label(),
                        w[0],
                        w[1]
                    );
                    if !matches!(spec, PolicySpec::Ergodic(_)) {
                        assert_ne!(w[0], w[1], "{} stayed", spec.label());
                    }
                }
                assert_eq!(o.visits.iter().sum::<usize>(), 21);
                assert_eq!(o.bce_all.len(), 21);
                assert!(o.bce_all.iter().all(|b| b.is_finite() && *b >= 0.0));
                assert_eq!(
                    o.bce_anomalous.iter().all(Option::is_some),
                    setup.anomalous.iter().any(|&a| a)
                );
                // Same seed, same trial.
                let mut p2 = spec.build();
                let o2 = run_trial(
                    &s,
                    &setup,
                    11,
                    p2.as_mut(),
                    TrialOptions {
                        steps: 20,
                        bce_clamp: DEFAULT_BCE_CLAMP,
                    },
                    None,
                )
                .unwrap();
                assert_eq!(o, o2);
            }
        }
    }
}

#[test]
fn every_policy_sees_the_same_first_observation() {
    // Common random numbers: same truth, priors and first scan (at region 0) for every policy.
    let s = paper(false);
    for t in 0..5 {
        let setup = s.draw_trial(3, t);
        let outcomes: Vec<_> = [
            PolicySpec::Random,
            PolicySpec::Greedy,
            PolicySpec::Ergodic(mh()),
        ]
        .iter()
        .map(|spec| {
            let mut p = spec.build();
            run_trial(
                &s,
                &setup,
                3,
                p.as_mut(),
                TrialOptions {
                    steps: 2,
                    bce_clamp: DEFAULT_BCE_CLAMP,
                },
                None,
            )
            .unwrap()
        })
        .collect();
        for o in &outcomes[1..] {
            assert_eq!(o.bce_all[0], outcomes[0].bce_all[0]);
            assert_eq!(o.prior_bce_all, outcomes[0].prior_bce_all);
            assert_eq!(o.anomalous, outcomes[0].anomalous);
        }
    }
}

#[test]
fn one_visit_finds_the_cube_and_leaves_a_clean_beam_at_its_prior() {
    // What the tables rest on: after one visit, an anomalous region's anomaly probability (max
    // belief) is near 1; a clean region's stays at its prior, because the 250 points of a visit touch
    // only about half of its 500 reference points and the untouched ones keep the prior.
    let s = paper(false);
    let (mut found, mut anomalous, mut clean_at_prior, mut clean) = (0, 0, 0, 0);
    for t in 0..40 {
        let setup = s.draw_trial(5, t);
        let mut p = PolicySpec::Random.build();
        let o = run_trial(
            &s,
            &setup,
            5,
            p.as_mut(),
            TrialOptions {
                steps: 0,
                bce_clamp: DEFAULT_BCE_CLAMP,
            },
            None,
        );
        // steps 0 is refused by the study, not by run_trial: one observation at region 0.
        let o = o.unwrap();
        if setup.anomalous[0] {
            anomalous += 1;
            if o.final_probability[0] > 0.99 {
                found += 1;
            }
        } else {
            clean += 1;
            if (o.final_probability[0] - setup.priors[0]).abs() < 1e-12 {
                clean_at_prior += 1;
            }
        }
        // Regions not visited keep their prior exactly.
        for r in 1..9 {
            assert_eq!(o.final_probability[r], setup.priors[r]);
        }
    }
    assert!(anomalous > 10 && clean > 10);
    assert_eq!(found, anomalous, "every visited cube found");
    assert_eq!(
        clean_at_prior, clean,
        "clean beams stay at their prior after one visit"
    );
}

#[test]
fn the_numbers_do_not_depend_on_the_thread_count() {
    let s = paper(true);
    let config = StudyConfig {
        trials: 12,
        steps: 6,
        seed: 99,
        policies: vec![
            PolicySpec::Random,
            PolicySpec::Greedy,
            PolicySpec::Ergodic(mh()),
        ],
        bce_clamp: DEFAULT_BCE_CLAMP,
    };
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| run_outcomes(&s, &config, &|| {})).unwrap()
    };
    let one = run(1);
    assert_eq!(one, run(2));
    assert_eq!(one, run(3));
    // A policy's numbers do not depend on which other policies run beside it.
    let alone = StudyConfig {
        policies: vec![PolicySpec::Greedy],
        ..config.clone()
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let greedy = pool.install(|| run_outcomes(&s, &alone, &|| {})).unwrap();
    assert_eq!(greedy[0], one[1]);
}

#[test]
fn study_parameters_are_checked_by_name() {
    let s = paper(false);
    let base = StudyConfig {
        trials: 2,
        steps: 2,
        seed: 1,
        policies: vec![PolicySpec::Random],
        bce_clamp: 1e-12,
    };
    let field = |c: StudyConfig| c.check(&s).unwrap_err().to_string();
    assert!(
        field(StudyConfig {
            trials: 0,
            ..base.clone()
        })
        .contains("trials")
    );
    assert!(
        field(StudyConfig {
            steps: 0,
            ..base.clone()
        })
        .contains("steps")
    );
    assert!(
        field(StudyConfig {
            bce_clamp: 0.0,
            ..base.clone()
        })
        .contains("bce_clamp")
    );
    assert!(
        field(StudyConfig {
            policies: vec![],
            ..base.clone()
        })
        .contains("policies")
    );
    let bad = PolicySpec::Ergodic(ErgodicOptions {
        horizon: 0,
        ..ErgodicOptions::default()
    });
    assert!(
        field(StudyConfig {
            policies: vec![bad],
            ..base.clone()
        })
        .contains("horizon")
    );
}

#[test]
fn reusing_an_unchanged_chain_gives_the_same_trial_as_designing_it_every_step() {
    // The paper's MUB design (the dense SDP solver): reuse must change the solve count, nothing else.
    let s = paper(false);
    let options = TrialOptions {
        steps: 20,
        bce_clamp: DEFAULT_BCE_CLAMP,
    };
    let mut reused_somewhere = false;
    for t in 0..4 {
        let setup = s.draw_trial(5, t);
        let run = |reuse_chain: bool| {
            let spec = PolicySpec::Ergodic(ErgodicOptions {
                reuse_chain,
                rollouts: 200,
                ..ErgodicOptions::default()
            });
            let mut p = spec.build();
            run_trial(&s, &setup, 5, p.as_mut(), options, None).unwrap()
        };
        let (a, b) = (run(true), run(false));
        assert_eq!(b.stats.chain_reuses, 0);
        assert_eq!(b.stats.chain_designs, 20);
        assert_eq!(a.stats.chain_designs + a.stats.chain_reuses, 20);
        reused_somewhere |= a.stats.chain_reuses > 0;
        assert_eq!(a.path, b.path, "trial {t}");
        assert_eq!(a.bce_all, b.bce_all, "trial {t}");
        assert_eq!(a.bce_anomalous, b.bce_anomalous, "trial {t}");
        assert_eq!(a.final_probability, b.final_probability, "trial {t}");
    }
    assert!(
        reused_somewhere,
        "no trial reused a chain: the test shows nothing"
    );
}
