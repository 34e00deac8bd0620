//! `ergoscan slem-study`: the paper's SLEM study (SPEC 3.2, figures 3 and 4).
//!
//! Writes to `--out`: `slem_trials.csv` (one row per trial, graph and method, with the target),
//! `slem_summary.json` (mean, standard deviation, range per graph and method, and the paired
//! comparisons the paper makes) and `slem_undirected.png`, `slem_directed.png` (histograms).
//! Every file is written to a temporary file in `--out` and renamed, so a failure loses nothing.

use super::chain::SolverArg;
use super::error::CliError;
use super::output::write_atomic;
use super::stdout::emit;
use ergoscan_core::sequencer::study::{SlemStudy, SlemStudyConfig, StudyGraph, run_slem_study};
use ergoscan_core::sequencer::{ChainMethod, DesignOptions};
use indicatif::{ProgressBar, ProgressStyle};
use plotters::prelude::*;
use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::PathBuf;

/// DejaVu Sans (see `native/assets/DejaVuSans.LICENSE.txt`): plots need a font and the machine may
/// have none.
const FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");
const FONT_FAMILY: &str = "DejaVu Sans";

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Number of random targets.
    #[arg(long, default_value_t = 1000)]
    pub trials: usize,
    /// Seed; trial k uses stream k of it, so results do not depend on the thread count.
    #[arg(long, value_name = "S", default_value_t = 0)]
    pub seed: u64,
    /// Output directory (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// SDP solver for fmrmc, ub and mub.
    #[arg(long, value_enum, default_value = "auto")]
    pub solver: SolverArg,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Sampled walks per design for the running-average error ‖x̂_k − w‖ after 10, 20 and 50
    /// visits (0: skip it).
    #[arg(long, value_name = "N", default_value_t = 100)]
    pub walks: usize,
}

pub fn run(args: Args) -> Result<(), CliError> {
    if args.trials == 0 {
        return Err(CliError::new("--trials must be at least 1"));
    }
    if args.solver == SolverArg::FirstOrder {
        return Err(CliError::new(
            "--solver first-order: the SLEM study's 9-region graphs take the dense solvers (auto, dense, clarabel)",
        ));
    }
    std::fs::create_dir_all(&args.out).map_err(|e| {
        CliError::new(format!(
            "cannot create output directory {}: {e}",
            args.out.display()
        ))
    })?;
    let config = SlemStudyConfig {
        trials: args.trials,
        seed: args.seed,
        design: DesignOptions {
            solver: args.solver.choice(),
            ..DesignOptions::default()
        },
        walks: args.walks,
        ..SlemStudyConfig::default()
    };
    let bar = if std::io::stderr().is_terminal() {
        let bar = ProgressBar::new(args.trials as u64);
        if let Ok(style) = ProgressStyle::with_template(
            "slem-study {bar:40} {pos}/{len} trials  {elapsed} (eta {eta})",
        ) {
            bar.set_style(style);
        }
        bar
    } else {
        ProgressBar::hidden()
    };
    let start = std::time::Instant::now();
    let tick = || bar.inc(1);
    let study = match args.threads {
        Some(threads) => rayon::ThreadPoolBuilder::new()
            .num_threads(threads.max(1))
            .build()
            .map_err(|e| CliError::new(format!("--threads: {e}")))?
            .install(|| run_slem_study(&config, &tick)),
        None => run_slem_study(&config, &tick),
    };
    bar.finish_and_clear();
    let seconds = start.elapsed().as_secs_f64();

    write_atomic(
        &args.out.join("slem_trials.csv"),
        trials_csv(&study).as_bytes(),
    )?;
    let summary = summary_json(&study, seconds);
    let text = serde_json::to_string_pretty(&summary)
        .map_err(|e| CliError::new(format!("cannot encode the summary: {e}")))?;
    write_atomic(&args.out.join("slem_summary.json"), text.as_bytes())?;
    for graph in StudyGraph::ALL {
        let png = histogram_png(&study, graph)?;
        write_atomic(&args.out.join(format!("slem_{}.png", graph.name())), &png)?;
    }

    let mut t = String::new();
    let _ = writeln!(
        t,
        "SLEM over {} random targets (seed {}), {:.1} s:",
        args.trials, args.seed, seconds
    );
    let _ = writeln!(
        t,
        "{:<11} {:<22} {:>9} {:>9} {:>9} {:>9}",
        "graph", "method", "mean", "sd", "min", "max"
    );
    for s in study.summaries() {
        let _ = writeln!(
            t,
            "{:<11} {:<22} {:>9.4} {:>9.4} {:>9.4} {:>9.4}{}",
            s.graph.name(),
            s.method.long_name(),
            s.mean,
            s.sd,
            s.min,
            s.max,
            match (s.failures, s.reducible) {
                (0, 0) => String::new(),
                (f, 0) => format!("  ({f} failed)"),
                (0, r) => format!("  ({r} reducible)"),
                (f, r) => format!("  ({f} failed, {r} reducible)"),
            }
        );
    }
    if study.config.walks > 0 {
        let ks = &study.config.error_visits;
        let _ = writeln!(
            t,
            "running-average error ‖x̂_k − w‖ of a walk's visit frequencies (mean over {} walks per design, uniform start):",
            study.config.walks
        );
        let heads: Vec<String> = ks.iter().map(|k| format!("k = {k}")).collect();
        let _ = writeln!(t, "{:<11} {:<24} {}", "graph", "method", heads.join("   "));
        for graph in StudyGraph::ALL {
            for &method in &study.config.methods {
                if let Some(e) = study.walk_errors(graph, method) {
                    let cells: Vec<String> = e.iter().map(|v| format!("{v:.4}")).collect();
                    let _ = writeln!(
                        t,
                        "{:<11} {:<24} {}",
                        graph.name(),
                        method.long_name(),
                        cells.join("   ")
                    );
                }
            }
        }
    }
    let failures = study.failures();
    if let Some(first) = failures.first() {
        eprintln!(
            "warning: {} of {} designs failed (listed in slem_trials.csv); first: trial {}, {} grid: {}",
            failures.len(),
            study.results.len(),
            first.trial,
            first.graph.name(),
            first
                .outcome
                .as_ref()
                .err()
                .map(String::as_str)
                .unwrap_or("")
        );
    }
    let _ = writeln!(t, "wrote {}", args.out.display());
    emit(&t)
}

fn trials_csv(study: &SlemStudy) -> String {
    let mut out = String::from("trial,graph,method,slem,objective,solver,error");
    for i in 0..9 {
        out.push_str(&format!(",w{i}"));
    }
    out.push('\n');
    for r in &study.results {
        let (slem, objective, error) = match &r.outcome {
            Ok((s, o)) => (format!("{s:.12}"), format!("{o:.12}"), String::new()),
            Err(e) => (
                String::new(),
                String::new(),
                format!("\"{}\"", e.replace('"', "'")),
            ),
        };
        let solver = r.solver.map(|s| s.name()).unwrap_or("");
        out.push_str(&format!(
            "{},{},{},{slem},{objective},{solver},{error}",
            r.trial,
            r.graph.name(),
            r.method.short_name()
        ));
        for w in &study.targets[r.trial] {
            out.push_str(&format!(",{w:.12}"));
        }
        out.push('\n');
    }
    out
}

fn summary_json(study: &SlemStudy, seconds: f64) -> serde_json::Value {
    let mut graphs = serde_json::Map::new();
    for graph in StudyGraph::ALL {
        let mut methods = serde_json::Map::new();
        for s in study.summaries().into_iter().filter(|s| s.graph == graph) {
            methods.insert(
                s.method.short_name().into(),
                serde_json::json!({
                    "mean": s.mean, "sd": s.sd, "min": s.min, "max": s.max,
                    "count": s.count, "failures": s.failures, "reducible": s.reducible,
                }),
            );
        }
        graphs.insert(graph.name().into(), methods.into());
    }
    let (f, m, u) = (
        ChainMethod::Fmrmc,
        ChainMethod::ModifiedUpperBound,
        ChainMethod::UpperBound,
    );
    let pair = |graph, a, b, tol| {
        let c = study.compare(graph, a, b, tol);
        serde_json::json!({
            "pairs": c.pairs, "tolerance": tol,
            "fraction_a_below_b": c.fraction_below, "fraction_within": c.fraction_within,
            "max_a_minus_b": c.max_diff, "min_a_minus_b": c.min_diff,
        })
    };
    let paired = serde_json::json!({
        "undirected_mub_vs_fmrmc": pair(StudyGraph::Undirected, m, f, 1e-6),
        "undirected_fmrmc_vs_ub": pair(StudyGraph::Undirected, f, u, 1e-9),
        "directed_mub_vs_fmrmc": pair(StudyGraph::Directed, m, f, 1e-9),
    });
    let mut errors = serde_json::Map::new();
    for graph in StudyGraph::ALL {
        let mut methods = serde_json::Map::new();
        for &method in &study.config.methods {
            if let Some(e) = study.walk_errors(graph, method) {
                methods.insert(method.short_name().into(), serde_json::json!(e));
            }
        }
        errors.insert(graph.name().into(), methods.into());
    }
    serde_json::json!({
        "trials": study.config.trials,
        "seed": study.config.seed,
        "seconds": seconds,
        "walk_error": {
            "walks": study.config.walks,
            "visits": study.config.error_visits,
            "mean": errors,
        },
        "slem": graphs,
        "solvers": study
            .solver_counts()
            .into_iter()
            .map(|(s, n)| (s.name().to_string(), serde_json::Value::from(n)))
            .collect::<serde_json::Map<_, _>>(),
        "paired": paired,
    })
}

fn colour(method: ChainMethod) -> RGBColor {
    match method {
        ChainMethod::MetropolisHastings => RGBColor(214, 39, 40),
        ChainMethod::Fmrmc => RGBColor(31, 119, 180),
        ChainMethod::UpperBound => RGBColor(44, 160, 44),
        ChainMethod::ModifiedUpperBound => RGBColor(255, 127, 14),
        ChainMethod::DiscountedErgodic => RGBColor(148, 103, 189),
    }
}

fn register_font() -> Result<(), CliError> {
    static ONCE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let ok = *ONCE.get_or_init(|| {
        plotters::style::register_font(FONT_FAMILY, FontStyle::Normal, FONT).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(CliError::new("the embedded plot font could not be loaded"))
    }
}

/// The histogram of every method's SLEM on `graph`, like the paper's figures 3 and 4, as PNG bytes.
fn histogram_png(study: &SlemStudy, graph: StudyGraph) -> Result<Vec<u8>, CliError> {
    register_font()?;
    let (width, height) = (960u32, 600u32);
    let mut buf = vec![0u8; (width * height * 3) as usize];
    let plot_err =
        |e: String| CliError::new(format!("cannot draw the {} histogram: {e}", graph.name()));
    {
        let series: Vec<(ChainMethod, Vec<f64>)> = study
            .config
            .methods
            .iter()
            .map(|&m| (m, study.slems(graph, m)))
            .collect();
        let all = series.iter().flat_map(|(_, v)| v.iter().copied());
        let (lo, hi) = all.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        });
        let (lo, hi) = if lo.is_finite() && hi > lo {
            let pad = 0.02 * (hi - lo);
            (lo - pad, hi + pad)
        } else {
            (0.0, 1.0)
        };
        let bins = 40usize;
        let width_bin = (hi - lo) / bins as f64;
        let counts: Vec<(ChainMethod, Vec<usize>)> = series
            .iter()
            .map(|(m, v)| {
                let mut c = vec![0usize; bins];
                for &x in v {
                    let k = (((x - lo) / width_bin) as usize).min(bins - 1);
                    c[k] += 1;
                }
                (*m, c)
            })
            .collect();
        let ymax = counts
            .iter()
            .flat_map(|(_, c)| c.iter().copied())
            .max()
            .unwrap_or(1)
            .max(1);

        let root = BitMapBackend::with_buffer(&mut buf, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| plot_err(e.to_string()))?;
        let title = format!(
            "SLEM of {} random targets, {} 3×3 tank grid",
            study.config.trials,
            graph.name()
        );
        let mut chart = ChartBuilder::on(&root)
            .caption(title, (FONT_FAMILY, 24))
            .margin(16)
            .x_label_area_size(48)
            .y_label_area_size(60)
            .build_cartesian_2d(lo..hi, 0usize..(ymax + ymax / 8 + 1))
            .map_err(|e| plot_err(e.to_string()))?;
        chart
            .configure_mesh()
            .x_desc("SLEM (second largest eigenvalue modulus)")
            .y_desc("trials")
            .label_style((FONT_FAMILY, 15))
            .axis_desc_style((FONT_FAMILY, 17))
            .light_line_style(WHITE)
            .bold_line_style(RGBColor(225, 225, 225))
            .draw()
            .map_err(|e| plot_err(e.to_string()))?;
        let summaries = study.summaries();
        for (method, c) in &counts {
            let col = colour(*method);
            let dashed = *method == ChainMethod::ModifiedUpperBound;
            chart
                .draw_series(c.iter().enumerate().map(|(k, &n)| {
                    let x0 = lo + k as f64 * width_bin;
                    Rectangle::new([(x0, 0), (x0 + width_bin, n)], col.mix(0.12).filled())
                }))
                .map_err(|e| plot_err(e.to_string()))?;
            let mut step = vec![(lo, 0usize)];
            for (k, &n) in c.iter().enumerate() {
                let x0 = lo + k as f64 * width_bin;
                step.push((x0, n));
                step.push((x0 + width_bin, n));
            }
            step.push((hi, 0));
            let s = summaries
                .iter()
                .find(|s| s.graph == graph && s.method == *method);
            let dash_note = if dashed { " (dashed)" } else { "" };
            let label = match s {
                Some(s) => format!(
                    "{}{dash_note}: {:.4} ± {:.4}",
                    method.long_name(),
                    s.mean,
                    s.sd
                ),
                None => method.long_name().to_string(),
            };
            let style = col.stroke_width(2);
            let anno = if dashed {
                chart
                    .draw_series(DashedLineSeries::new(step, 6, 4, style))
                    .map_err(|e| plot_err(e.to_string()))?
            } else {
                chart
                    .draw_series(LineSeries::new(step, style))
                    .map_err(|e| plot_err(e.to_string()))?
            };
            anno.label(label).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 24, y)], col.stroke_width(3))
            });
        }
        chart
            .configure_series_labels()
            .label_font((FONT_FAMILY, 16))
            .background_style(WHITE.mix(0.9))
            .border_style(RGBColor(180, 180, 180))
            .position(SeriesLabelPosition::UpperLeft)
            .draw()
            .map_err(|e| plot_err(e.to_string()))?;
        root.present().map_err(|e| plot_err(e.to_string()))?;
    }
    let img = image::RgbImage::from_raw(width, height, buf)
        .ok_or_else(|| plot_err("bad image buffer".into()))?;
    let mut png = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .map_err(|e| plot_err(e.to_string()))?;
    Ok(png)
}
