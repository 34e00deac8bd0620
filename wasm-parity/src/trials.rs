//! Whole trials of the paper tank, recorded as episodes (`ergoscan simulate --record`'s bytes): every
//! policy `simulate` knows, and the ergodic policy with every chain method, so that a test can prove
//! that wasm32 and native give the same episodes byte for byte (scans, beliefs, chains, plans, BCE).

use ergoscan_core::sim::episode::{self, Episode};
use ergoscan_core::sim::policy::POLICY_NAMES;
use ergoscan_core::sim::scenario::builtin;
use ergoscan_core::sim::{ErgodicOptions, MethodName, PolicySpec, Scenario};

/// One recorded trial: a built-in scenario, a policy (as `--policy` and `--method` name it), a
/// seed and a trial number.
#[derive(Clone, Debug)]
pub struct TrialCase {
    pub scenario: &'static str,
    pub policy: &'static str,
    pub method: MethodName,
    pub seed: u64,
    pub trial: usize,
}

impl TrialCase {
    /// `scenario policy/method seed trial`, the case's line in the output.
    pub fn name(&self) -> String {
        format!(
            "{} {}/{} seed {} trial {}",
            self.scenario,
            self.policy,
            self.method.name(),
            self.seed,
            self.trial
        )
    }
}

/// The cases: every policy name on the paper tank (seed 1, trial 0: the page's default run), the
/// ergodic policy with the other chain methods and a second trial, and the directed tank once.
pub fn trial_cases() -> Vec<TrialCase> {
    let case = |scenario, policy, method, seed, trial| TrialCase {
        scenario,
        policy,
        method,
        seed,
        trial,
    };
    let mut out: Vec<TrialCase> = POLICY_NAMES
        .iter()
        .map(|&p| case("paper-tank", p, MethodName::Mub, 1, 0))
        .collect();
    for method in [MethodName::Mh, MethodName::Fmrmc, MethodName::Ub] {
        out.push(case("paper-tank", "ergodic", method, 1, 0));
    }
    out.push(case("paper-tank", "ergodic", MethodName::Mub, 7, 3));
    out.push(case(
        "paper-tank-directed",
        "ergodic",
        MethodName::Mub,
        1,
        0,
    ));
    out
}

/// Builds a built-in scenario (by its name).
fn scenario(name: &str) -> Result<Scenario, String> {
    let file = builtin(name).ok_or_else(|| format!("no built-in scenario {name}"))?;
    Scenario::build(&file, name, None).map_err(|e| e.to_string())
}

/// Records one case's whole trial (the scenario's number of moves).
pub fn record(case: &TrialCase) -> Result<Episode, String> {
    let s = scenario(case.scenario)?;
    let options = ErgodicOptions {
        method: case.method,
        ..ErgodicOptions::default()
    };
    let list = PolicySpec::parse_list(case.policy, &options).map_err(|e| e.to_string())?;
    let [policy] = list.as_slice() else {
        return Err(format!("{}: not one policy", case.policy));
    };
    episode::record(&s, policy, case.seed, case.trial, s.steps).map_err(|e| e.to_string())
}

/// Every case as `case NAME` and its episode's JSON lines (or `error: ...`).
pub fn episodes_text() -> String {
    let mut out = String::new();
    for case in trial_cases() {
        out.push_str(&format!("case {}\n", case.name()));
        match record(&case) {
            Ok(e) => out.push_str(&String::from_utf8_lossy(&episode::to_bytes(&e))),
            Err(e) => out.push_str(&format!("error: {e}\n")),
        }
    }
    out
}
