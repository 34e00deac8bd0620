//! `ergoscan simulate`: the paper's inspection study (tables I and II) on a scenario, or one recorded
//! episode.
//!
//! The core does the work ([`ergoscan_core::sim`]); this file reads the scenario (a built-in name or a
//! JSON file, and the mesh it names), runs the trials on a rayon pool of `--threads` threads with a
//! progress bar when stderr is a terminal, and writes `tables.md`, `study.json` and `bce_by_step.png`
//! (or the episode) through temporary files renamed into place. Every error is one line naming the
//! file, flag or field at fault.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::Instant;

use ergoscan_core::detector::{Neighbourhood, ReferenceTail};
use ergoscan_core::sim::readings::{ReadingResult, ReadingsReport};
use ergoscan_core::sim::score::DEFAULT_BCE_CLAMP;
use ergoscan_core::sim::study::{run_outcomes, summarise};
use ergoscan_core::sim::{
    ErgodicOptions, MethodName, PolicySpec, Reading, RegionWeight, Scenario, ScenarioFile,
    StudyConfig, StudyResult, TargetFloor, episode,
};

use super::error::CliError;
use super::output::write_atomic;
use super::scenario_arg::{build_scenario, load_scenario_file};
use super::stdout::outln;

#[derive(clap::Args)]
#[command(
    about = "Simulate inspections: the paper's study (tables I and II) or one recorded episode",
    long_about = "Simulate inspections (SPEC 3.3). A robot starts in the scenario's start region, \
observes it, then makes --steps moves chosen by a policy, observing after each; the Bayesian detector \
updates its beliefs scan by scan. The study runs --trials trials of each policy and scores the binary \
cross-entropy (BCE) of each region's anomaly probability against the truth after the last step: on the \
anomalous regions (the paper's table I) and on all regions (table II).\n\n\
Outputs in --out DIR: tables.md (the tables, with the paper's figures beside ours for the paper's \
scenario), study.json (the same numbers, the parameters, the mean BCE after every step and route \
statistics) and bce_by_step.png. With --record FILE, one trial (--trial) of one policy is written as \
an episode (JSON lines) instead.",
    after_help = "Examples:\n  ergoscan simulate --out out/study\n  \
ergoscan simulate --scenario paper-tank-directed --policy random,ergodic --method fmrmc --trials 100 --out out/directed\n  \
ergoscan simulate --policy ergodic --record out/episode.jsonl --trial 3\n  \
ergoscan simulate --scenario examples/water-tank.json --model ../shared/data/water-tank/generic_water_tank.stl --out out/water-tank\n  \
ergoscan simulate --scenario paper-tank --dump-scenario my-tank.json"
)]
pub struct Args {
    /// A built-in scenario (paper-tank, paper-tank-directed) or a scenario file (.json).
    #[arg(long, value_name = "NAME|FILE", default_value = "paper-tank")]
    scenario: String,

    /// The mesh of a mesh scenario (overrides the path in the scenario file, which is relative to it).
    #[arg(long, value_name = "FILE")]
    model: Option<PathBuf>,

    /// Policies: paper (random, greedy, ergodic), all (those and ergodic-exact), or a comma-separated
    /// list of random, greedy, ergodic, ergodic-exact, ergodic-memory, ergodic-exact-memory (the
    /// ergodic policies scoring plans with the trial's visits so far; an extension), ergodic-chain
    /// (the seed code's: sampling the chain); NAME:METHOD gives one its own chain design
    /// [default: paper; under --reading authors-chain and authors-code random,greedy,ergodic-chain].
    #[arg(long, value_name = "LIST")]
    policy: Option<String>,

    /// Chain design of the ergodic policies: mh, fmrmc, ub, mub (the paper's modified upper bound)
    /// or demc (the time-discounted ergodic chain) [default: mub; demc for the default policies of
    /// --reading authors-code].
    #[arg(long, value_name = "METHOD", value_parser = parse_method)]
    method: Option<MethodName>,

    /// Readings to run, comma-separated or all: paper (SPEC), authors-code (the seed authors' code:
    /// 1-4 together), authors-detector (1), authors-chain (2), authors-stay (3), authors-target (4).
    /// Each reading's study goes to DIR/READING/, and DIR/readings.md, readings.json put them side
    /// by side with the verdict. The flags below apply on top of every reading.
    #[arg(long, value_name = "LIST")]
    reading: Option<String>,

    /// Detector neighbourhood: scan (the paper) or reference (the seed code).
    #[arg(long, value_name = "MODE", value_parser = ["scan", "reference"])]
    neighbourhood: Option<String>,

    /// Tail of the reference neighbourhood: chi2 or normal (the seed code's).
    #[arg(long, value_name = "TAIL", value_parser = ["chi2", "normal"])]
    tail: Option<String>,

    /// How a region's point entropies make its planning weight (greedy's score, the ergodic
    /// target): max (SPEC), mean or sum (the seed code).
    #[arg(long, value_name = "AGG", value_parser = ["max", "mean", "sum"])]
    region_weight: Option<String>,

    /// Floor of the ergodic target: clamp (SPEC: max(h, w_min)) or add (the seed code: h/Σh + w_min).
    #[arg(long, value_name = "FLOOR", value_parser = ["clamp", "add"])]
    target_floor: Option<String>,

    /// random and greedy may stay in the current region (the seed code); SPEC: they never stay.
    #[arg(long)]
    stay: bool,

    /// Plan length K of the ergodic policies (the current region included).
    #[arg(long, value_name = "K", default_value_t = 10)]
    horizon: usize,

    /// Rollouts M per plan of the ergodic policy.
    #[arg(long, value_name = "M", default_value_t = 1000)]
    rollouts: usize,

    /// Moves between replans of the ergodic policies.
    #[arg(long, value_name = "R", default_value_t = 1)]
    replan_every: usize,

    /// Floor of the target distribution before normalising.
    #[arg(long, value_name = "W", default_value_t = 1e-3)]
    w_min: f64,

    /// Design a chain at every step even when the target has not changed (same numbers, slower).
    #[arg(long)]
    no_chain_reuse: bool,

    /// Fail when a chain design fails instead of falling back to Metropolis-Hastings for that step.
    #[arg(long)]
    strict_chain: bool,

    /// Trials per policy.
    #[arg(long, value_name = "N", default_value_t = 500)]
    trials: usize,

    /// Moves per trial after the first observation [default: the scenario's, 20 for the paper's].
    #[arg(long, value_name = "S")]
    steps: Option<usize>,

    /// Seed of everything random (the same seed gives the same numbers on any thread count).
    #[arg(long, value_name = "S", default_value_t = 1)]
    seed: u64,

    /// Worker threads [default: all cores].
    #[arg(long, value_name = "N")]
    threads: Option<usize>,

    /// Probabilities are clamped to [EPS, 1 - EPS] before the BCE's logarithm.
    #[arg(long, value_name = "EPS", default_value_t = DEFAULT_BCE_CLAMP)]
    bce_clamp: f64,

    /// Output folder of the study (created if missing).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,

    /// Record one trial of one policy as an episode (JSON lines) to FILE instead of running the study.
    #[arg(long, value_name = "FILE")]
    record: Option<PathBuf>,

    /// The trial to record (with --record).
    #[arg(long, value_name = "T", default_value_t = 0)]
    trial: usize,

    /// Write the scenario as a scenario file to FILE (a starting point for your own) and stop.
    #[arg(long, value_name = "FILE")]
    dump_scenario: Option<PathBuf>,

    /// No progress bar and no summary on stdout.
    #[arg(long)]
    quiet: bool,
}

/// The scenario options given on the command line, applied after any reading.
fn apply_overrides(args: &Args, file: &mut ScenarioFile) {
    if let Some(n) = &args.neighbourhood {
        file.detector.neighbourhood = if n == "reference" {
            Neighbourhood::Reference
        } else {
            Neighbourhood::Scan
        };
    }
    if let Some(t) = &args.tail {
        file.detector.tail = if t == "normal" {
            ReferenceTail::Normal
        } else {
            ReferenceTail::Chi2
        };
    }
    if let Some(w) = args.region_weight.as_deref().and_then(RegionWeight::parse) {
        file.planner.region_weight = w;
    }
    if let Some(f) = args.target_floor.as_deref().and_then(TargetFloor::parse) {
        file.planner.target_floor = f;
    }
    if args.stay {
        file.planner.stay = true;
    }
}

fn parse_method(text: &str) -> Result<MethodName, String> {
    MethodName::parse(text).ok_or_else(|| {
        format!("unknown chain method {text:?} (expected mh, fmrmc, ub, mub or demc)")
    })
}

pub fn run(args: Args) -> Result<(), CliError> {
    let (mut file, source, base) = load_scenario_file(&args.scenario)?;
    let readings = match &args.reading {
        Some(list) => Some(Reading::parse_list(list).map_err(|e| err(format!("--reading: {e}")))?),
        None => None,
    };
    if let Some(path) = &args.dump_scenario {
        if let Some([one]) = readings.as_deref() {
            one.apply(&mut file);
        }
        apply_overrides(&args, &mut file);
        write_atomic(path, file.to_json().as_bytes())?;
        if !args.quiet {
            outln!("wrote {}", path.display());
        }
        return Ok(());
    }
    if args.record.is_none() && args.out.is_none() {
        return Err(CliError::new(
            "give --out DIR for the study (or --record FILE for one episode)",
        ));
    }
    let pool = thread_pool(args.threads)?;
    let Some(readings) = readings else {
        apply_overrides(&args, &mut file);
        let started = Instant::now();
        let scenario = build_scenario(&file, &source, base.as_deref(), args.model.as_deref())?;
        let built = started.elapsed();
        let policies = policies_for(&args, None)?;
        if let Some(path) = &args.record {
            return record(&args, &pool, &scenario, &policies, path);
        }
        let out = args
            .out
            .clone()
            .ok_or_else(|| CliError::new("give --out DIR"))?;
        let (result, _) = study(&args, &pool, &scenario, policies, &out, built)?;
        if !args.quiet {
            print_summary(&result, &out)?;
        }
        return Ok(());
    };
    if args.record.is_some() && readings.len() != 1 {
        return Err(CliError::new(
            "--record records one trial: give one --reading",
        ));
    }
    let out = args.out.clone();
    let mut results = Vec::new();
    for reading in readings {
        let mut f = file.clone();
        reading.apply(&mut f);
        apply_overrides(&args, &mut f);
        let started = Instant::now();
        let scenario = build_scenario(&f, &source, base.as_deref(), args.model.as_deref())?;
        let built = started.elapsed();
        let policies = policies_for(&args, Some(reading))?;
        if let Some(path) = &args.record {
            return record(&args, &pool, &scenario, &policies, path);
        }
        let dir = out
            .as_ref()
            .ok_or_else(|| CliError::new("give --out DIR"))?
            .join(reading.name());
        let (result, outcomes) = study(&args, &pool, &scenario, policies, &dir, built)?;
        if !args.quiet {
            outln!("reading {} ({}):", reading.name(), reading.title());
            print_summary(&result, &dir)?;
        }
        results.push(ReadingResult::new(reading, result, &outcomes));
    }
    let out = out.ok_or_else(|| CliError::new("give --out DIR"))?;
    let report = ReadingsReport::new(results);
    write_atomic(&out.join("readings.md"), report.markdown().as_bytes())?;
    let json = serde_json::to_string_pretty(&report)
        .map_err(|e| CliError::new(format!("readings.json: {e}")))?;
    write_atomic(&out.join("readings.json"), json.as_bytes())?;
    if !args.quiet {
        outln!("wrote {}/readings.md, readings.json", out.display());
    }
    Ok(())
}

/// The policies of `--policy` (or the reading's default) with the ergodic options of the flags.
fn policies_for(args: &Args, reading: Option<Reading>) -> Result<Vec<PolicySpec>, CliError> {
    let reading_default = reading.unwrap_or(Reading::Paper);
    // A reading's chain (demc for authors-code) goes with its default policy list; an explicit
    // --policy list gets --method or the paper's mub, so every reading runs the same rows.
    let default_method = if args.policy.is_some() {
        MethodName::Mub
    } else {
        reading_default.default_method()
    };
    let options = ErgodicOptions {
        method: args.method.unwrap_or(default_method),
        horizon: args.horizon,
        rollouts: args.rollouts,
        replan_every: args.replan_every,
        w_min: args.w_min,
        reuse_chain: !args.no_chain_reuse,
        fallback: if args.strict_chain {
            None
        } else {
            ErgodicOptions::default().fallback
        },
        memory: false,
    };
    let list = args
        .policy
        .clone()
        .unwrap_or_else(|| reading_default.default_policies().to_string());
    PolicySpec::parse_list(&list, &options).map_err(err)
}

fn steps_of(args: &Args, scenario: &Scenario) -> Result<usize, CliError> {
    let steps = args.steps.unwrap_or(scenario.steps);
    if steps == 0 {
        return Err(CliError::new(
            "--steps: must be at least 1 (moves after the first observation)",
        ));
    }
    Ok(steps)
}

/// `--record`: one trial of one policy as an episode.
fn record(
    args: &Args,
    pool: &rayon::ThreadPool,
    scenario: &Scenario,
    policies: &[PolicySpec],
    path: &std::path::Path,
) -> Result<(), CliError> {
    let steps = steps_of(args, scenario)?;
    let [policy] = policies else {
        return Err(CliError::new(format!(
            "--record records one policy; --policy {} names {} (give one, e.g. --policy ergodic)",
            args.policy.as_deref().unwrap_or("paper"),
            policies.len()
        )));
    };
    let ep = pool
        .install(|| episode::record(scenario, policy, args.seed, args.trial, steps))
        .map_err(err)?;
    write_atomic(path, &episode::to_bytes(&ep))?;
    if !args.quiet {
        let last = ep.steps.last();
        outln!(
            "wrote {} ({} of {}, trial {}, {} steps; route {}; BCE after the last step: anomalous {}, all {:.3})",
            path.display(),
            policy.label(),
            scenario.name,
            args.trial,
            steps,
            ep.steps
                .iter()
                .map(|s| s.region.to_string())
                .collect::<Vec<_>>()
                .join(" "),
            last.and_then(|s| s.bce_anomalous)
                .map_or("-".into(), |v| format!("{v:.3}")),
            last.map_or(0.0, |s| s.bce_all)
        );
    }
    Ok(())
}

/// Runs the study of `policies` on `scenario` and writes `tables.md`, `study.json` and
/// `bce_by_step.png` in `out`; returns the result and the outcomes (per policy, in trial order).
fn study(
    args: &Args,
    pool: &rayon::ThreadPool,
    scenario: &Scenario,
    policies: Vec<PolicySpec>,
    out: &std::path::Path,
    built: std::time::Duration,
) -> Result<(StudyResult, Vec<Vec<ergoscan_core::sim::TrialOutcome>>), CliError> {
    let steps = steps_of(args, scenario)?;
    std::fs::create_dir_all(out)
        .map_err(|e| CliError::new(format!("{}: cannot create the folder: {e}", out.display())))?;
    let config = StudyConfig {
        trials: args.trials,
        steps,
        seed: args.seed,
        policies,
        bce_clamp: args.bce_clamp,
    };
    config.check(scenario).map_err(err)?;
    let total = (config.trials * config.policies.len()) as u64;
    let bar = if !args.quiet && std::io::stderr().is_terminal() {
        let bar = indicatif::ProgressBar::new(total);
        if let Ok(style) = indicatif::ProgressStyle::with_template(
            "{prefix} [{elapsed_precise}] {wide_bar} {pos}/{len} trials (eta {eta})",
        ) {
            bar.set_style(style);
        }
        bar.set_prefix(format!("simulate {}", scenario.name));
        bar
    } else {
        indicatif::ProgressBar::hidden()
    };
    let run_started = Instant::now();
    let outcomes = pool
        .install(|| run_outcomes(scenario, &config, &|| bar.inc(1)))
        .map_err(err)?;
    let result = summarise(scenario, &config, &outcomes);
    bar.finish_and_clear();
    let ran = run_started.elapsed();

    let tables = result.tables_markdown();
    write_atomic(&out.join("tables.md"), tables.as_bytes())?;
    let json = serde_json::to_string_pretty(&result)
        .map_err(|e| CliError::new(format!("study.json: {e}")))?;
    write_atomic(&out.join("study.json"), json.as_bytes())?;
    let png = plot_bce_by_step(&result)?;
    write_atomic(&out.join("bce_by_step.png"), &png)?;
    if !args.quiet {
        outln!(
            "{}: {} trials x {} policies, {} moves, seed {} ({:.1} s on {} threads; scenario built in {:.2} s)",
            scenario.name,
            config.trials,
            config.policies.len(),
            steps,
            config.seed,
            ran.as_secs_f64(),
            pool.current_num_threads(),
            built.as_secs_f64()
        );
    }
    Ok((result, outcomes))
}

fn print_summary(result: &StudyResult, out: &std::path::Path) -> Result<(), CliError> {
    for p in &result.policies {
        let paper = p.paper.map_or(String::new(), |f| {
            format!("   (paper {:.3} / {:.3})", f.anomalous, f.all)
        });
        outln!(
            "  {:<22} BCE anomalous {:.3} ± {:.3}   all {:.3} ± {:.3}{}",
            p.label,
            p.anomalous.mean,
            p.anomalous.se,
            p.all.mean,
            p.all.se,
            paper
        );
        let t = p.diagnostics.totals;
        if t.chain_fallbacks > 0 {
            outln!(
                "  {:<22} {} of {} chain designs failed and fell back to Metropolis-Hastings",
                "",
                t.chain_fallbacks,
                t.chain_designs
            );
        }
        if t.chains_mixed > 0 {
            outln!(
                "  {:<22} {} of {} chains were reducible and were mixed with a tenth of \
                 Metropolis-Hastings's, so that every region is reached",
                "",
                t.chains_mixed,
                t.chain_designs
            );
        }
        if t.chains_reducible > 0 {
            outln!(
                "  {:<22} {} of {} chains were reducible even mixed with Metropolis-Hastings's \
                 (its own chain is: such a walk stays in part of the graph)",
                "",
                t.chains_reducible,
                t.chain_designs
            );
        }
    }
    outln!(
        "wrote {}/tables.md, study.json, bce_by_step.png",
        out.display()
    );
    Ok(())
}

fn err(e: impl std::fmt::Display) -> CliError {
    CliError::new(e.to_string())
}

fn thread_pool(threads: Option<usize>) -> Result<rayon::ThreadPool, CliError> {
    if threads == Some(0) {
        return Err(CliError::new("--threads: must be at least 1"));
    }
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        builder = builder.num_threads(n);
    }
    builder
        .build()
        .map_err(|e| CliError::new(format!("--threads: cannot start the thread pool: {e}")))
}

/// The font of the plots (DejaVu Sans, see `native/assets/DejaVuSans.LICENSE.txt`).
static FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

/// Mean BCE after every step, one line per policy (with a ±1 standard error band), anomalous regions
/// on the left and all regions on the right. Returns the PNG bytes.
fn plot_bce_by_step(result: &StudyResult) -> Result<Vec<u8>, CliError> {
    use plotters::prelude::*;
    let plot_err = |e: &dyn std::fmt::Display| CliError::new(format!("bce_by_step.png: {e}"));
    plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
        .map_err(|_| CliError::new("bce_by_step.png: the embedded font is not a font"))?;
    // The legend gets its own strip under the panels (two entries a row), so it never hides a curve.
    let legend_rows = result.policies.len().div_ceil(2) as u32;
    let legend_h = 16 + 26 * legend_rows;
    let (w, h) = (1400u32, 540 + legend_h);
    let mut buf = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| plot_err(&e))?;
        let (title, body) = root.split_vertically(50);
        title
            .titled(
                &format!(
                    "{}: mean BCE after each step ({} trials, seed {}; band: ±1 standard error{})",
                    result.scenario,
                    result.trials,
                    result.seed,
                    if result.policies.iter().any(|p| p.paper.is_some()) {
                        "; ×: the paper's figure"
                    } else {
                        ""
                    }
                ),
                ("sans-serif", 22),
            )
            .map_err(|e| plot_err(&e))?;
        let (plots, legend) = body.split_vertically(h - 50 - legend_h);
        let panels = plots.split_evenly((1, 2));
        let colours = [
            RGBColor(31, 119, 180),
            RGBColor(214, 39, 40),
            RGBColor(44, 160, 44),
            RGBColor(148, 103, 189),
            RGBColor(255, 127, 14),
            RGBColor(140, 86, 75),
            RGBColor(227, 119, 194),
            RGBColor(23, 190, 207),
        ];
        for (k, panel) in panels.iter().enumerate() {
            let pick = |s: &ergoscan_core::sim::study::StepSummary| {
                if k == 0 { s.anomalous } else { s.all }
            };
            let ymax = result
                .policies
                .iter()
                .flat_map(|p| p.by_step.iter().map(|s| pick(s).mean + pick(s).se))
                .fold(0.0f64, f64::max)
                .max(0.1)
                * 1.08;
            let mut chart = ChartBuilder::on(panel)
                .caption(
                    if k == 0 {
                        "anomalous regions (table I)"
                    } else {
                        "all regions (table II)"
                    },
                    ("sans-serif", 20),
                )
                .margin(12)
                .x_label_area_size(45)
                .y_label_area_size(60)
                .build_cartesian_2d(0f64..result.steps as f64, 0f64..ymax)
                .map_err(|e| plot_err(&e))?;
            let steps = result.steps;
            chart
                .configure_mesh()
                .light_line_style(WHITE)
                .x_labels((steps + 1).min(11))
                .x_label_formatter(&|x| format!("{}", x.round() as i64))
                .y_label_formatter(&|y| format!("{y:.2}"))
                .x_desc("step (0 = first observation, then one per move)")
                .y_desc("mean BCE (nats)")
                .label_style(("sans-serif", 15))
                .axis_desc_style(("sans-serif", 16))
                .draw()
                .map_err(|e| plot_err(&e))?;
            for (i, p) in result.policies.iter().enumerate() {
                let c = colours[i % colours.len()];
                let upper: Vec<(f64, f64)> = p
                    .by_step
                    .iter()
                    .map(|s| (s.step as f64, pick(s).mean + pick(s).se))
                    .collect();
                let lower: Vec<(f64, f64)> = p
                    .by_step
                    .iter()
                    .rev()
                    .map(|s| (s.step as f64, pick(s).mean - pick(s).se))
                    .collect();
                chart
                    .draw_series(std::iter::once(Polygon::new(
                        upper.into_iter().chain(lower).collect::<Vec<_>>(),
                        c.mix(0.18).filled(),
                    )))
                    .map_err(|e| plot_err(&e))?;
                chart
                    .draw_series(LineSeries::new(
                        p.by_step.iter().map(|s| (s.step as f64, pick(s).mean)),
                        c.stroke_width(3),
                    ))
                    .map_err(|e| plot_err(&e))?;
                if let Some(f) = p.paper {
                    let v = if k == 0 { f.anomalous } else { f.all };
                    let x = result.steps as f64;
                    chart
                        .draw_series(std::iter::once(Cross::new((x, v), 7, c.stroke_width(2))))
                        .map_err(|e| plot_err(&e))?;
                }
            }
        }
        for (i, p) in result.policies.iter().enumerate() {
            let c = colours[i % colours.len()];
            let x = 90 + (i as i32 % 2) * (w as i32 / 2);
            let y = 14 + (i as i32 / 2) * 26;
            legend
                .draw(&PathElement::new(
                    vec![(x, y), (x + 34, y)],
                    c.stroke_width(3),
                ))
                .map_err(|e| plot_err(&e))?;
            legend
                .draw(&Text::new(
                    p.title.clone(),
                    (x + 44, y - 9),
                    ("sans-serif", 16).into_font(),
                ))
                .map_err(|e| plot_err(&e))?;
        }
        root.present().map_err(|e| plot_err(&e))?;
    }
    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image(&buf, w, h, image::ExtendedColorType::Rgb8)
        .map_err(|e| plot_err(&e))?;
    Ok(png)
}

use image::ImageEncoder as _;
