//! One step of a live run of the paper tank, timed natively, to compare with the web page's
//! `data-step-ms` (the same steps: seed 1, trial 0, the page's default `steps=5`, so observations
//! 0 to 5; one thread, as in the page):
//!
//! ```sh
//! cargo run --release -p ergoscan-wasm-parity --example step_ms [POLICY] [STEPS] [REPEATS]
//! ```
//!
//! Prints the median step time over every repeat (and the median over a whole trial's 21 steps).

use std::time::Instant;

use ergoscan_core::sim::episode::Recorder;
use ergoscan_core::sim::scenario::builtin;
use ergoscan_core::sim::{ErgodicOptions, PolicySpec, Scenario};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[(v.len() - 1) / 2]
}

/// Each step's milliseconds (the step and the copy the page's live run makes of it).
fn step_times(scenario: &Scenario, policy: &PolicySpec, steps: usize) -> Vec<f64> {
    let mut r = Recorder::new(scenario.clone(), policy, 1, 0, steps).expect("a recorder");
    let mut out = Vec::new();
    loop {
        let t = Instant::now();
        let Some(step) = r.step().expect("a step").cloned() else {
            break;
        };
        out.push(t.elapsed().as_secs_f64() * 1e3);
        std::hint::black_box(step);
    }
    out
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let policy_name = args.first().map_or("ergodic", String::as_str);
    let steps: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(5);
    let repeats: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(20);
    let file = builtin("paper-tank").expect("the paper tank");
    let scenario = Scenario::build(&file, "paper-tank", None).expect("it builds");
    let list = PolicySpec::parse_list(policy_name, &ErgodicOptions::default()).expect("a policy");
    let policy = &list[0];
    let mut first = Vec::new();
    let mut whole = Vec::new();
    for _ in 0..repeats {
        first.extend(step_times(&scenario, policy, steps));
        whole.extend(step_times(&scenario, policy, scenario.steps));
    }
    println!(
        "{}: median step {:.2} ms over observations 0..={steps} ({} samples); {:.2} ms over a whole trial ({} observations, {} samples)",
        policy.label(),
        median(first.clone()),
        first.len(),
        median(whole.clone()),
        scenario.steps + 1,
        whole.len()
    );
}
