//! The WASM parity harness: fixed-seed chain programmes solved by the pure-Rust dense SDP solver,
//! and whole recorded trials of the paper tank ([`trials`]), natively and on
//! `wasm32-unknown-unknown`, so that a test can prove both targets give the same objectives and
//! SLEMs, and the same episodes byte for byte (`tests/tests/wasm_parity.rs` builds this crate for
//! WASM, runs it with Node.js through `WebAssembly.instantiate` and compares).
//!
//! The module needs no imports. Its exports are plain `extern "C"` functions:
//! - `parity_len() -> usize` (number of `f64` values) and `parity_run() -> *const f64` (solves every
//!   instance and returns a pointer into linear memory to `parity_len()` values: for each instance
//!   its objective, then the SLEM of the solver's chain matrix; NaN where the solve did not succeed);
//! - `episodes_run() -> *const u8` and `episodes_len() -> usize`: records every trial of
//!   [`trials::trial_cases`] (once) and returns [`trials::episodes_text`] as UTF-8 bytes.

use ergoscan_core::sequencer::sdp::SolveStatus;
use ergoscan_core::sequencer::sdp::dense::{self, DenseOptions};
use ergoscan_core::sequencer::{ChainMethod, RegionGraph, formulate, slem};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

pub mod trials;

const METHODS: [ChainMethod; 3] = [
    ChainMethod::Fmrmc,
    ChainMethod::UpperBound,
    ChainMethod::ModifiedUpperBound,
];

/// The instances: `(description, graph, target weights, method)`, all from fixed seeds.
pub fn instances() -> Vec<(String, RegionGraph, Vec<f64>, ChainMethod)> {
    let mut rng = ChaCha8Rng::seed_from_u64(20_240_915);
    let mut out = Vec::new();
    let mut graphs: Vec<(String, RegionGraph)> = vec![
        ("tank grid".into(), RegionGraph::tank_grid(false)),
        ("directed tank grid".into(), RegionGraph::tank_grid(true)),
        ("grid 4x4".into(), RegionGraph::grid(4, 4).expect("a grid")),
    ];
    // A path joined both ways (so FMRMC applies) with one-way chords.
    let chords: Vec<(usize, usize)> = (0..6)
        .flat_map(|i| [(i, i + 1), (i + 1, i)])
        .chain([(6, 0), (0, 3), (4, 1)])
        .collect();
    graphs.push((
        "path with one-way chords".into(),
        RegionGraph::new(7, &chords, true).expect("strongly connected"),
    ));
    for (name, graph) in graphs {
        for method in METHODS {
            for k in 0..2 {
                let w: Vec<f64> = (0..graph.len())
                    .map(|_| rng.random_range(1e-3..1.0))
                    .collect();
                out.push((format!("{name} {method} #{k}"), graph.clone(), w, method));
            }
        }
    }
    out
}

/// For each instance, the objective and the SLEM of the solved chain (NaN when the method does not
/// apply to the graph or the solve fails).
pub fn parity_values() -> Vec<f64> {
    let opts = DenseOptions::default();
    let mut values = Vec::new();
    for (_, graph, w, method) in instances() {
        let (objective, spectrum) = match formulate(&graph, &w, method) {
            Ok(Some(f)) => match dense::solve(&f.problem, &opts) {
                Ok(sol) if sol.status == SolveStatus::Solved => {
                    let p = f.chain_matrix(&sol.x);
                    (sol.objective, slem(&p).unwrap_or(f64::NAN))
                }
                _ => (f64::NAN, f64::NAN),
            },
            _ => (f64::NAN, f64::NAN),
        };
        values.push(objective);
        values.push(spectrum);
    }
    values
}

/// Number of `f64` values [`parity_run`] writes.
#[unsafe(no_mangle)]
pub extern "C" fn parity_len() -> usize {
    2 * instances().len()
}

/// Solves every instance and returns a pointer to the [`parity_values`] (leaked: the module is run
/// once and discarded).
#[unsafe(no_mangle)]
pub extern "C" fn parity_run() -> *const f64 {
    Box::leak(parity_values().into_boxed_slice()).as_ptr()
}

static EPISODES: std::sync::OnceLock<String> = std::sync::OnceLock::new();

fn episodes() -> &'static str {
    EPISODES.get_or_init(trials::episodes_text)
}

/// Records every trial (the first call) and returns a pointer to the text's bytes.
#[unsafe(no_mangle)]
pub extern "C" fn episodes_run() -> *const u8 {
    episodes().as_ptr()
}

/// The length in bytes of the text [`episodes_run`] points to (records the trials if needed).
#[unsafe(no_mangle)]
pub extern "C" fn episodes_len() -> usize {
    episodes().len()
}
