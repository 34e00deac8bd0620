use ergoscan_core::sim::*;
fn main() {
    let file = scenario::builtin("paper-tank").unwrap();
    let scn = Scenario::build(&file, "builtin", None).unwrap();
    let trials: usize = std::env::args().nth(1).map(|s| s.parse().unwrap()).unwrap_or(100);
    let cfg = StudyConfig { trials, steps: 20, seed: 1, policies: PolicySpec::parse_list("random,greedy,ergodic", &ErgodicOptions::default()).unwrap(), bce_clamp: 1e-12 };
    let t = std::time::Instant::now();
    let r = run_study(&scn, &cfg, &|| {}).unwrap();
    eprintln!("{:?}", t.elapsed());
    println!("{}", r.tables_markdown());
    for p in &r.policies { println!("{} {:?} {:?}", p.label, p.diagnostics.totals, p.by_step.iter().map(|s| (s.anomalous.mean*1000.0).round()/1000.0).collect::<Vec<_>>()); }
}
