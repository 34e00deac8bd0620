//! The pure-Rust SDP path gives the same chain designs on `wasm32-unknown-unknown` as natively:
//! builds the `ergoscan-wasm-parity` module for WASM, runs it with Node.js (`WebAssembly.instantiate`,
//! no bindings) and compares every objective and SLEM with the native values (1e-6).
//!
//! Needs the `wasm32-unknown-unknown` Rust target (`scripts/setup --test` adds it) and `node`
//! (`scripts/setup --test` installs Debian's `nodejs`); skips with a message only when `node` is
//! absent.

use std::path::{Path, PathBuf};
use std::process::Command;

const TOL: f64 = 1e-6;

fn node_available() -> bool {
    Command::new("node")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success())
}

/// Builds the module into its own target directory (a nested cargo must not wait on the lock of
/// the one running this test) and returns the `.wasm` path.
fn build_module() -> PathBuf {
    let workspace = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let target_dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("wasm-parity");
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let output = Command::new(cargo)
        .current_dir(&workspace)
        .args([
            "build",
            "--quiet",
            "-p",
            "ergoscan-wasm-parity",
            "--target",
            "wasm32-unknown-unknown",
            "--release",
        ])
        .env("CARGO_TARGET_DIR", &target_dir)
        .output()
        .expect("cargo runs");
    assert!(
        output.status.success(),
        "building the WASM parity module failed (is the wasm32-unknown-unknown target installed? \
         `rustup target add wasm32-unknown-unknown`):\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
    target_dir.join("wasm32-unknown-unknown/release/ergoscan_wasm_parity.wasm")
}

fn run_in_node(module: &Path) -> Vec<Option<f64>> {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../wasm-parity/run.mjs");
    let output = Command::new("node")
        .arg(&script)
        .arg(module)
        .output()
        .expect("node runs");
    assert!(
        output.status.success(),
        "node failed:\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
    serde_json::from_slice(&output.stdout).expect("a JSON array of numbers")
}

#[test]
fn wasm_and_native_designs_agree() {
    if !node_available() {
        println!("skipped: `node` not found (install Node.js, e.g. `apt-get install nodejs`)");
        return;
    }
    let native = ergoscan_wasm_parity::parity_values();
    let instances = ergoscan_wasm_parity::instances();
    assert_eq!(native.len(), 2 * instances.len());
    let wasm = run_in_node(&build_module());
    assert_eq!(wasm.len(), native.len(), "value count");
    let mut worst: f64 = 0.0;
    let mut solved = 0;
    for (k, (name, ..)) in instances.iter().enumerate() {
        for (j, what) in ["objective", "SLEM"].iter().enumerate() {
            let n = native[2 * k + j];
            let w = wasm[2 * k + j];
            // Every instance applies and solves natively (NaN would hide a failure on both sides).
            assert!(n.is_finite(), "{name}: native {what} is {n}");
            let w = w.unwrap_or_else(|| panic!("{name}: WASM {what} is NaN, native {n}"));
            let diff = (n - w).abs();
            worst = worst.max(diff);
            assert!(diff <= TOL, "{name}: {what} native {n} vs WASM {w}");
        }
        solved += 1;
    }
    println!(
        "{solved} programmes: objectives and SLEMs agree between wasm32 and native, worst |Δ| {worst:.1e}"
    );
}
