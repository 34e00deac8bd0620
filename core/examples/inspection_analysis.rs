//! Why the policies rank as they do on the paper's tank (README, "Inspection study"): what one visit
//! does to a region's anomaly probability and entropy, how often each policy reaches the anomalous
//! regions by prior, and where the policies spend their moves.
//!
//! `cargo run --release -p ergoscan-core --example inspection_analysis [TRIALS] [SCENARIO.json]`
//! (an I-beam scenario file, e.g. one written by `ergoscan simulate --dump-scenario`).

use ergoscan_core::detector::point_entropy;
use ergoscan_core::sim::policy::PolicySpec;
use ergoscan_core::sim::scenario::{Scenario, ScenarioFile, paper_tank};
use ergoscan_core::sim::trial::StepEvent;
use ergoscan_core::sim::{ErgodicOptions, TrialOptions, run_trial};

#[derive(Default, Clone)]
struct Tally {
    /// Anomalous regions reached, by prior quarter: (reached, total).
    reached: [(usize, usize); 4],
    /// BCE left on unreached anomalous regions, by prior quarter (sum).
    unreached_bce: [f64; 4],
    /// First visits: anomalous max belief after it; clean max belief minus prior.
    first_anomalous: Vec<f64>,
    first_clean_delta: Vec<f64>,
    /// Region entropy right after the first visit, relative to H(prior): anomalous / clean.
    entropy_ratio_anomalous: Vec<f64>,
    entropy_ratio_clean: Vec<f64>,
    /// Moves into anomalous regions seen before (already settled) / moves / stays.
    moves_to_found: usize,
    moves: usize,
    stays: usize,
    distinct: usize,
}

fn main() {
    let mut args = std::env::args().skip(1);
    let trials: usize = args.next().map_or(500, |s| s.parse().expect("TRIALS"));
    let file = match args.next() {
        Some(path) => {
            ScenarioFile::from_json(&std::fs::read(&path).expect("read"), &path).expect("scenario")
        }
        None => paper_tank(false),
    };
    let s = Scenario::build(&file, "analysis", None).expect("an I-beam scenario");
    let seed = 1;
    let policies = [
        PolicySpec::Random,
        PolicySpec::Greedy,
        PolicySpec::Ergodic(ErgodicOptions::default()),
        PolicySpec::ErgodicExact(ErgodicOptions::default()),
    ];
    let mut finals: Vec<(String, Vec<f64>)> = Vec::new();
    for spec in policies {
        let mut tallies = Vec::with_capacity(trials);
        let mut final_bce = Vec::with_capacity(trials);
        for t in 0..trials {
            let setup = s.draw_trial(seed, t);
            let n = s.len();
            let mut tally = Tally::default();
            let mut seen = vec![false; n];
            let mut last = usize::MAX;
            let mut observer = |e: &StepEvent<'_>| {
                let r = e.region;
                if e.step > 0 {
                    tally.moves += 1;
                    if r == last {
                        tally.stays += 1;
                    }
                }
                if !seen[r] {
                    seen[r] = true;
                    let h0 = point_entropy(setup.priors[r]).max(1e-12);
                    if setup.anomalous[r] {
                        tally.first_anomalous.push(e.region_probability[r]);
                        tally.entropy_ratio_anomalous.push(e.region_entropy[r] / h0);
                    } else {
                        tally
                            .first_clean_delta
                            .push(e.region_probability[r] - setup.priors[r]);
                        tally.entropy_ratio_clean.push(e.region_entropy[r] / h0);
                    }
                } else if e.step > 0 && setup.anomalous[r] {
                    tally.moves_to_found += 1;
                }
                last = r;
            };
            let mut p = spec.build();
            let options = TrialOptions {
                steps: s.steps,
                bce_clamp: 1e-12,
            };
            let o = run_trial(&s, &setup, seed, p.as_mut(), options, Some(&mut observer))
                .expect("a trial");
            tally.distinct = o.visits.iter().filter(|&&v| v > 0).count();
            final_bce.push(o.bce_anomalous[s.steps]);
            for r in 0..n {
                if setup.anomalous[r] {
                    let q = ((setup.priors[r] * 4.0) as usize).min(3);
                    tally.reached[q].1 += 1;
                    if o.visits[r] > 0 {
                        tally.reached[q].0 += 1;
                    } else {
                        tally.unreached_bce[q] += -setup.priors[r].max(1e-12).ln();
                    }
                }
            }
            tallies.push(tally);
        }
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
        let all = |f: &dyn Fn(&Tally) -> &Vec<f64>| {
            tallies
                .iter()
                .flat_map(|t| f(t).iter().copied())
                .collect::<Vec<f64>>()
        };
        let first_a = all(&|t| &t.first_anomalous);
        let first_c = all(&|t| &t.first_clean_delta);
        println!("== {} ({trials} trials)", spec.label());
        println!(
            "  first visit: anomalous max belief mean {:.4}, min {:.4}; clean max belief - prior: mean {:.2e}, max {:.2e}",
            mean(&first_a),
            first_a.iter().copied().fold(1.0, f64::min),
            mean(&first_c),
            first_c.iter().copied().fold(f64::NEG_INFINITY, f64::max)
        );
        println!(
            "  region entropy after the first visit / H(prior): anomalous {:.3}, clean {:.3}",
            mean(&all(&|t| &t.entropy_ratio_anomalous)),
            mean(&all(&|t| &t.entropy_ratio_clean))
        );
        let moves: usize = tallies.iter().map(|t| t.moves).sum();
        println!(
            "  distinct regions {:.2}; stays {:.1} % of moves; moves back into anomalous regions already seen {:.1} %",
            mean(
                &tallies
                    .iter()
                    .map(|t| t.distinct as f64)
                    .collect::<Vec<_>>()
            ),
            100.0 * tallies.iter().map(|t| t.stays).sum::<usize>() as f64 / moves as f64,
            100.0 * tallies.iter().map(|t| t.moves_to_found).sum::<usize>() as f64 / moves as f64
        );
        let mut line = String::from(
            "  anomalous regions reached, by prior [0,.25) [.25,.5) [.5,.75) [.75,1]:",
        );
        for q in 0..4 {
            let (a, b) = tallies
                .iter()
                .fold((0, 0), |(x, y), t| (x + t.reached[q].0, y + t.reached[q].1));
            let left: f64 = tallies.iter().map(|t| t.unreached_bce[q]).sum();
            line.push_str(&format!(
                "  {:.0} % of {b} (BCE left {:.0})",
                100.0 * a as f64 / b.max(1) as f64,
                left
            ));
        }
        println!("{line}");
        finals.push((
            spec.label(),
            final_bce
                .into_iter()
                .map(|b| b.unwrap_or(f64::NAN))
                .collect(),
        ));
    }
    // Paired differences over the same trials (common random numbers): policy minus random.
    let (_, base) = &finals[0];
    for (label, values) in &finals[1..] {
        let d: Vec<f64> = values
            .iter()
            .zip(base)
            .filter(|(a, b)| a.is_finite() && b.is_finite())
            .map(|(a, b)| a - b)
            .collect();
        let m = d.iter().sum::<f64>() / d.len() as f64;
        let sd = (d.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (d.len() - 1) as f64).sqrt();
        println!(
            "paired table I difference {label} - random: {m:.3} ± {:.3} (standard error, {} trials)",
            sd / (d.len() as f64).sqrt(),
            d.len()
        );
    }
}
