//! Speed of the inspection simulation (issue 4): one trial of each policy, the pieces a trial is made
//! of (scenario draws, a detector update, an MUB chain design, 1000 rollouts of 10), and a slice of
//! the paper's study. The whole study (3 policies × 500 trials × 20 moves, the ergodic policy solving
//! an SDP at every step: 10,000 solves with `reuse_chain` off) is too long for criterion's repetitions:
//! `SIM_BENCH_FULL=1 cargo bench -p ergoscan-core --bench sim` times it once (both with and without
//! chain reuse), and the whole authors'-reading study (8 policies, 500 trials), and prints the
//! figures before the criterion runs.

use criterion::{Criterion, criterion_group, criterion_main};
use ergoscan_core::detector::{Detector, Scan, ScanCovariance};
use ergoscan_core::sequencer::{
    ChainMethod, DesignOptions, RegionGraph, design_chain, rollout_plan,
};
use ergoscan_core::sim::policy::PolicySpec;
use ergoscan_core::sim::scenario::{Scenario, paper_tank};
use ergoscan_core::sim::seeds::{Stream, rng};
use ergoscan_core::sim::{
    ErgodicOptions, Reading, StudyConfig, TrialOptions, run_study, run_trial,
};
use rand::SeedableRng;
use std::hint::black_box;
use std::time::Instant;

fn scenario() -> Scenario {
    Scenario::build(&paper_tank(false), "builtin:paper-tank", None).expect("the paper's tank")
}

fn paper_policies(reuse_chain: bool) -> Vec<PolicySpec> {
    vec![
        PolicySpec::Random,
        PolicySpec::Greedy,
        PolicySpec::Ergodic(ErgodicOptions {
            reuse_chain,
            ..ErgodicOptions::default()
        }),
    ]
}

fn full_study_once() {
    if std::env::var_os("SIM_BENCH_FULL").is_none() {
        return;
    }
    let s = scenario();
    for reuse in [false, true] {
        let config = StudyConfig {
            trials: 500,
            steps: 20,
            seed: 1,
            policies: paper_policies(reuse),
            bce_clamp: 1e-12,
        };
        let t = Instant::now();
        let r = run_study(&s, &config, &|| {}).expect("the study runs");
        let designs: usize = r
            .policies
            .iter()
            .map(|p| p.diagnostics.totals.chain_designs)
            .sum();
        println!(
            "sim/study/full (3 policies x 500 trials x 20 moves, reuse_chain {reuse}): {:.2} s on {} threads, {designs} chain designs",
            t.elapsed().as_secs_f64(),
            std::thread::available_parallelism().map_or(1, |n| n.get())
        );
    }
    // The whole authors'-reading study (issue 11): the seed code's options on the paper's tank,
    // every policy of the readings table (8), 500 trials. Target: 30 s on the 2-core machine.
    let mut file = paper_tank(false);
    Reading::AuthorsCode.apply(&mut file);
    let s = Scenario::build(&file, "builtin:paper-tank", None).expect("the paper's tank");
    let list = "random,greedy,ergodic,ergodic:demc,ergodic-chain,ergodic-chain:demc,\
                ergodic-memory,ergodic-memory:demc";
    let config = StudyConfig {
        trials: 500,
        steps: 20,
        seed: 1,
        policies: PolicySpec::parse_list(list, &ErgodicOptions::default()).expect("policies"),
        bce_clamp: 1e-12,
    };
    let t = Instant::now();
    run_study(&s, &config, &|| {}).expect("the study runs");
    println!(
        "sim/study/authors-code (8 policies x 500 trials x 20 moves): {:.2} s on {} threads",
        t.elapsed().as_secs_f64(),
        std::thread::available_parallelism().map_or(1, |n| n.get())
    );
}

fn benches(c: &mut Criterion) {
    full_study_once();
    let s = scenario();
    let setup = s.draw_trial(1, 0);
    let options = TrialOptions {
        steps: 20,
        bce_clamp: 1e-12,
    };

    let mut g = c.benchmark_group("sim/trial");
    g.sample_size(10);
    for spec in paper_policies(false)
        .into_iter()
        .chain([PolicySpec::ErgodicExact(ErgodicOptions::default())])
    {
        g.bench_function(spec.label(), |b| {
            b.iter(|| {
                let mut p = spec.build();
                black_box(run_trial(&s, &setup, 1, p.as_mut(), options, None).expect("a trial"))
            })
        });
    }
    g.finish();

    let mut g = c.benchmark_group("sim/pieces");
    g.bench_function("draw_trial", |b| {
        b.iter(|| black_box(s.draw_trial(1, black_box(7))))
    });
    g.bench_function("draw_scan (250 points)", |b| {
        b.iter(|| black_box(s.draw_scan(&setup, 4, &mut rng(1, Stream::Scan, &[0, 4, 0]))))
    });
    let points = s.draw_scan(&setup, 4, &mut rng(1, Stream::Scan, &[0, 4, 0]));
    let scan = Scan {
        points,
        covariance: ScanCovariance::Shared(s.sensor.covariance),
    };
    g.bench_function("detector update (250 points, 4500 reference)", |b| {
        b.iter_batched(
            || {
                Detector::new(s.index.clone(), s.initial_beliefs(&setup), s.detector)
                    .expect("a detector")
            },
            |mut d| black_box(d.update(&scan).expect("an update")),
            criterion::BatchSize::SmallInput,
        )
    });
    let grid = RegionGraph::tank_grid(false);
    let w = [0.12, 0.10, 0.11, 0.13, 0.09, 0.12, 0.10, 0.11, 0.12];
    let w: Vec<f64> = w.iter().map(|x| x / w.iter().sum::<f64>()).collect();
    g.bench_function("design_chain mub (tank grid)", |b| {
        b.iter(|| {
            black_box(
                design_chain(
                    &grid,
                    &w,
                    ChainMethod::ModifiedUpperBound,
                    &DesignOptions::default(),
                )
                .expect("a chain"),
            )
        })
    });
    let chain = design_chain(
        &grid,
        &w,
        ChainMethod::ModifiedUpperBound,
        &DesignOptions::default(),
    )
    .expect("a chain");
    g.bench_function("rollout_plan (1000 x 10)", |b| {
        let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        b.iter(|| black_box(rollout_plan(&chain.p, &w, 0, 10, 1000, &mut r)))
    });
    g.finish();

    let mut g = c.benchmark_group("sim/study");
    g.sample_size(10);
    let slice = StudyConfig {
        trials: 20,
        steps: 20,
        seed: 1,
        policies: paper_policies(false),
        bce_clamp: 1e-12,
    };
    g.bench_function(
        "slice (3 policies x 20 trials x 20 moves, no chain reuse)",
        |b| b.iter(|| black_box(run_study(&s, &slice, &|| {}).expect("a study"))),
    );
    g.finish();
}

criterion_group!(sim, benches);
criterion_main!(sim);
