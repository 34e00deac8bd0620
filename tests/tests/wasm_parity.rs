//! wasm32 computes what native computes, bit for bit: builds the `ergoscan-wasm-parity` module for
//! `wasm32-unknown-unknown`, runs it with Node.js (`WebAssembly.instantiate`, no bindings) and
//! compares with the same functions run natively (as `ergoscan` runs them: rayon, Clarabel as the
//! fallback solver):
//! - the chain designs: every objective and SLEM, as f64 bit patterns;
//! - whole recorded trials of the paper tank (every policy, every chain method of the ergodic
//!   policy): the episodes' JSON lines byte for byte, so every scan, belief, chain, plan and score;
//! - the module links none of the C math library's transcendental functions (compiler-builtins'
//!   port of libm on wasm32, glibc's natively: they differ in the last bit for ~10 % of `exp`
//!   arguments), which is why the rest holds: core calls the `libm` crate on every target.
//!
//! Needs the `wasm32-unknown-unknown` Rust target (`scripts/setup --test` adds it) and `node`
//! (`scripts/setup --test` installs Debian's `nodejs`); skips with a message only when `node` is
//! absent.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

fn node_available() -> bool {
    Command::new("node")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success())
}

/// The module, built once for all tests of this file.
fn module() -> &'static Path {
    static MODULE: OnceLock<PathBuf> = OnceLock::new();
    MODULE.get_or_init(build_module)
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

/// Runs `wasm-parity/run.mjs` on the module in `mode`; its standard output.
fn run_in_node(mode: &str) -> Vec<u8> {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../wasm-parity/run.mjs");
    let output = Command::new("node")
        .arg(&script)
        .arg(module())
        .arg(mode)
        .output()
        .expect("node runs");
    assert!(
        output.status.success(),
        "node failed:\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
    output.stdout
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
    let wasm: Vec<Option<f64>> =
        serde_json::from_slice(&run_in_node("designs")).expect("a JSON array of numbers");
    assert_eq!(wasm.len(), native.len(), "value count");
    let mut solved = 0;
    for (k, (name, ..)) in instances.iter().enumerate() {
        for (j, what) in ["objective", "SLEM"].iter().enumerate() {
            let n = native[2 * k + j];
            let w = wasm[2 * k + j];
            // Every instance applies and solves natively (NaN would hide a failure on both sides).
            assert!(n.is_finite(), "{name}: native {what} is {n}");
            let w = w.unwrap_or_else(|| panic!("{name}: WASM {what} is NaN, native {n}"));
            // JSON numbers round-trip f64 exactly: equal bits or a failure.
            assert_eq!(
                n.to_bits(),
                w.to_bits(),
                "{name}: {what} native {n:e} vs WASM {w:e} (|Δ| {:.1e})",
                (n - w).abs()
            );
        }
        solved += 1;
    }
    println!("{solved} programmes: objectives and SLEMs equal bit for bit on wasm32 and natively");
}

/// Splits the module's text into `(case name, lines)`.
fn cases(text: &str) -> Vec<(String, Vec<&str>)> {
    let mut out: Vec<(String, Vec<&str>)> = Vec::new();
    for line in text.lines() {
        if let Some(name) = line.strip_prefix("case ") {
            out.push((name.to_string(), Vec::new()));
        } else {
            out.last_mut().expect("a case line first").1.push(line);
        }
    }
    out
}

/// Where two JSON values first differ: a path (`changed.values[7]`) and both values.
fn first_difference(path: &str, n: &serde_json::Value, w: &serde_json::Value) -> Option<String> {
    use serde_json::Value;
    match (n, w) {
        (Value::Object(a), Value::Object(b)) => a.iter().find_map(|(k, v)| match b.get(k) {
            Some(u) => first_difference(&format!("{path}.{k}"), v, u),
            None => Some(format!("{path}.{k}: missing on WASM")),
        }),
        (Value::Array(a), Value::Array(b)) if a.len() == b.len() => a
            .iter()
            .zip(b)
            .enumerate()
            .find_map(|(k, (v, u))| first_difference(&format!("{path}[{k}]"), v, u)),
        _ if n == w => None,
        _ => Some(format!("{path}: native {n:.60} vs WASM {w:.60}")),
    }
}

/// What differs between two episode lines.
fn differing_fields(native: &str, wasm: &str) -> String {
    let n: serde_json::Value = serde_json::from_str(native).expect("native JSON");
    let w: serde_json::Value = serde_json::from_str(wasm).expect("WASM JSON");
    first_difference("", &n, &w).unwrap_or_else(|| "the same values, written differently".into())
}

#[test]
fn wasm_and_native_record_the_same_trials_byte_for_byte() {
    if !node_available() {
        println!("skipped: `node` not found (install Node.js, e.g. `apt-get install nodejs`)");
        return;
    }
    let native = ergoscan_wasm_parity::trials::episodes_text();
    let wasm = String::from_utf8(run_in_node("episodes")).expect("UTF-8");
    let (native, wasm) = (cases(&native), cases(&wasm));
    let expected = ergoscan_wasm_parity::trials::trial_cases();
    assert_eq!(native.len(), expected.len(), "native cases");
    assert_eq!(wasm.len(), expected.len(), "WASM cases");
    let mut steps = 0;
    for ((name, n), (wname, w)) in native.iter().zip(&wasm) {
        assert_eq!(name, wname);
        // Every case records natively: a header and 21 observations (20 moves).
        assert!(!n[0].starts_with("error"), "{name}: native {}", n[0]);
        assert_eq!(n.len(), 22, "{name}: native lines");
        assert!(!w[0].starts_with("error"), "{name}: WASM {}", w[0]);
        assert_eq!(w.len(), n.len(), "{name}: WASM lines");
        for (k, (a, b)) in n.iter().zip(w).enumerate() {
            assert!(
                a == b,
                "{name}: line {} (step {}) differs: {}",
                k + 1,
                k as i64 - 1,
                differing_fields(a, b)
            );
        }
        steps += n.len() - 1;
    }
    println!(
        "{} trials ({steps} observations): the episodes are equal byte for byte on wasm32 and natively",
        native.len()
    );
}

/// The C math library's functions that are not exact (correctly rounded) operations, by the names
/// compiler-builtins gives them on wasm32.
const LIBM_SYMBOLS: [&str; 38] = [
    "exp", "exp2", "expm1", "log", "log2", "log10", "log1p", "pow", "sin", "cos", "tan", "sincos",
    "asin", "acos", "atan", "atan2", "sinh", "cosh", "tanh", "hypot", "cbrt", "expf", "exp2f",
    "expm1f", "logf", "log2f", "log10f", "log1pf", "powf", "sinf", "cosf", "tanf", "atan2f",
    "hypotf", "cbrtf", "asinf", "acosf", "atanf",
];

#[test]
fn the_module_links_no_c_math_function() {
    if !node_available() {
        println!("skipped: `node` not found (install Node.js, e.g. `apt-get install nodejs`)");
        return;
    }
    let names = String::from_utf8(run_in_node("functions")).expect("UTF-8");
    let names: Vec<&str> = names.lines().collect();
    // The name section is there (the release profile keeps it), with the module's own exports.
    assert!(
        names.contains(&"episodes_run"),
        "no name section? {} names",
        names.len()
    );
    let linked: Vec<&str> = LIBM_SYMBOLS
        .iter()
        .copied()
        .filter(|s| names.contains(s))
        .collect();
    assert!(
        linked.is_empty(),
        "the module calls the target's C math functions {linked:?} (std's f64::exp, ln, hypot, ...): \
         call ergoscan_core::math (the libm crate) instead, so that every target computes the same"
    );
}
