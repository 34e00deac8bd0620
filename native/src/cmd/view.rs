//! `ergoscan view`: the interactive viewer in a window (see `ergoscan_app`). This module only turns
//! the flags into the app's options, reads the files named on the command line, and checks that
//! there is a display to open a window on.

use std::path::{Path, PathBuf};

use ergoscan_app::options::{NamedBytes, OpenRequest, RunSettings, ViewOptions};
use ergoscan_core::sim::MethodName;

use super::error::CliError;
use super::scenario_arg::load_scenario;
use super::stdout::outln;

/// The flags of `ergoscan view` (boxed: the subcommand enum stays small).
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    options: Box<Options>,
}

#[derive(clap::Args)]
#[command(group(clap::ArgGroup::new("source").args(["scenario", "episode", "beliefs", "reference"])))]
struct Options {
    /// Run a scenario live: a built-in (paper-tank, paper-tank-directed) or a scenario file.
    #[arg(long, value_name = "NAME|FILE")]
    scenario: Option<String>,
    /// The mesh of a mesh scenario (overrides the path in the scenario file).
    #[arg(long, value_name = "MESH", requires = "scenario")]
    model: Option<PathBuf>,
    /// Play back a recorded episode (`ergoscan simulate --record FILE`).
    #[arg(long, value_name = "FILE.jsonl")]
    episode: Option<PathBuf>,
    /// Show a belief cloud (`ergoscan detect --out FILE.ply`).
    #[arg(long, value_name = "FILE.ply")]
    beliefs: Option<PathBuf>,
    /// A region graph (JSON) to draw over the beliefs.
    #[arg(long, value_name = "G.json", requires = "beliefs")]
    graph: Option<PathBuf>,
    /// A region file (`ergoscan-regions`) for the beliefs' graph.
    #[arg(long, value_name = "R.json", requires = "graph")]
    regions: Option<PathBuf>,
    /// Run the detector in the viewer: the reference model (a mesh to sample, or a point cloud
    /// with normals), folded with the --scan files one by one, each a step of the timeline.
    #[arg(long, value_name = "MODEL", requires = "scan")]
    reference: Option<PathBuf>,
    /// Scans for --reference, in order: clouds in the model's frame (.ply, .pcd) or scan
    /// manifests (.json; the cloud they name is read next to them).
    #[arg(long, value_name = "SCAN", num_args = 1.., requires = "reference")]
    scan: Vec<PathBuf>,
    /// Shared sensor noise of the scans, variances x,y,z (as `ergoscan detect --sigma`).
    #[arg(long, value_name = "VX,VY,VZ", value_parser = parse_sigma, requires = "reference")]
    sigma: Option<[f64; 3]>,
    /// Reference points sampled from a mesh (as `ergoscan detect --points`).
    #[arg(long, value_name = "N", default_value_t = ergoscan_app::options::DEFAULT_REFERENCE_POINTS)]
    points: usize,
    /// Anomaly height ε in model units (as `ergoscan detect --epsilon`).
    #[arg(long, value_name = "E", default_value_t = ergoscan_core::detector::DetectorParams::default().epsilon)]
    epsilon: f64,
    /// Write the detector's beliefs of the step reached to this PLY (as `ergoscan detect --out`;
    /// with --exit, for batch runs).
    #[arg(long, value_name = "FILE.ply", requires = "reference")]
    save_beliefs: Option<PathBuf>,
    /// The live run's policy (random, greedy, ergodic, ergodic-exact, ergodic-memory,
    /// ergodic-exact-memory, ergodic-chain).
    #[arg(long, default_value = "ergodic")]
    policy: String,
    /// The chain design of the ergodic policies: mh, fmrmc, ub, mub, demc.
    #[arg(long, default_value = "mub", value_parser = parse_method)]
    method: MethodName,
    /// The seed the trial is drawn from (as `ergoscan simulate --seed`).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// The trial (as `ergoscan simulate --trial`).
    #[arg(long, default_value_t = 0)]
    trial: usize,
    /// Go to this step at start; with --play, play until it is reached.
    #[arg(long, value_name = "N")]
    steps: Option<usize>,
    /// Moves of the live run after the first observation [default: the scenario's].
    #[arg(long, value_name = "N")]
    moves: Option<usize>,
    /// Start playing.
    #[arg(long)]
    play: bool,
    /// Playback speed, steps per second.
    #[arg(long, default_value_t = 2.0)]
    speed: f64,
    /// Write what the 3-D view shows as a PNG once the step is reached (the same picture as
    /// `ergoscan render` of the same state and size).
    #[arg(long, value_name = "FILE.png")]
    screenshot: Option<PathBuf>,
    /// Write the whole window, panels included, as a PNG once the step is reached.
    #[arg(long, value_name = "FILE.png")]
    window_screenshot: Option<PathBuf>,
    /// The screenshot's size [default: the view's size in the window].
    #[arg(long, value_name = "WxH", value_parser = parse_size)]
    screenshot_size: Option<[u32; 2]>,
    /// Exit once the step is reached and the screenshot written (scripted runs).
    #[arg(long)]
    exit: bool,
    /// Window size in logical pixels.
    #[arg(long, value_name = "WxH", default_value = "1280x800", value_parser = parse_size)]
    size: [u32; 2],
    /// Start with the panels hidden (Tab shows them).
    #[arg(long)]
    hide_panels: bool,
    /// Orbit the camera for N frames, print the frame times (`median X ms, p95 Y ms`) and exit.
    #[arg(long, value_name = "N")]
    bench_frames: Option<usize>,
    /// Points drawn at most while the camera moves (0: no budget).
    #[arg(long, value_name = "N", default_value_t = ergoscan_app::options::DEFAULT_POINT_BUDGET)]
    point_budget: u64,
    /// While the camera moves, the budget shrinks until a frame takes at most this long (0: the
    /// budget stays fixed).
    #[arg(long, value_name = "MS", default_value_t = ergoscan_app::options::DEFAULT_MOVING_FRAME_MS)]
    moving_frame_ms: f64,
    /// Open these files as if dropped on the window, once the first content shows.
    #[arg(long, value_name = "FILE")]
    drop: Vec<String>,
    /// Write the app's state as JSON on exit (camera, step, error; for tests and tools).
    #[arg(long, value_name = "FILE.json")]
    report: Option<PathBuf>,
    /// Eye-dome lighting strength at start (0: off), as `ergoscan render --edl`.
    #[arg(long, value_name = "STRENGTH")]
    edl: Option<f32>,
    /// Graphics backend: vulkan or gl [default: WGPU_BACKEND, else the best there is].
    #[arg(long, value_name = "NAME")]
    backend: Option<String>,
}

fn parse_method(s: &str) -> Result<MethodName, String> {
    match s {
        "mh" => Ok(MethodName::Mh),
        "fmrmc" => Ok(MethodName::Fmrmc),
        "ub" => Ok(MethodName::Ub),
        "mub" => Ok(MethodName::Mub),
        _ => Err(format!(
            "unknown method {s:?} (expected mh, fmrmc, ub or mub)"
        )),
    }
}

fn parse_size(s: &str) -> Result<[u32; 2], String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("{s:?}: expected WIDTHxHEIGHT, e.g. 1280x800"))?;
    let n = |v: &str| {
        v.trim()
            .parse::<u32>()
            .ok()
            .filter(|&v| (16..=16384).contains(&v))
            .ok_or_else(|| {
                format!("{s:?}: width and height must be whole numbers of 16 to 16384 pixels")
            })
    };
    Ok([n(w)?, n(h)?])
}

fn read(path: &Path) -> Result<NamedBytes, CliError> {
    let name = path.display().to_string();
    let bytes =
        std::fs::read(path).map_err(|e| CliError::new(format!("{name}: cannot read: {e}")))?;
    Ok(NamedBytes { name, bytes })
}

/// `40,40,40` or `40` (the same for x, y and z), as `ergoscan detect --sigma`.
fn parse_sigma(s: &str) -> Result<[f64; 3], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("{s:?}: expected VX,VY,VZ (variances), or one number for all"))?;
    match v.as_slice() {
        [a] => Ok([*a; 3]),
        [a, b, c] => Ok([*a, *b, *c]),
        _ => Err(format!("{s:?}: expected three variances VX,VY,VZ, or one")),
    }
}

fn open_request(o: &Options) -> Result<Option<OpenRequest>, CliError> {
    if let Some(r) = &o.reference {
        let reference = read(r)?;
        let mut scans = Vec::new();
        let mut clouds = Vec::new();
        for s in &o.scan {
            let file = read(s)?;
            if let Some(points) =
                ergoscan_core::io::inputs::manifest_points(&file.bytes, &file.name)
            {
                let dir = s.parent().unwrap_or_else(|| Path::new(""));
                clouds.push(read(&dir.join(points))?);
            }
            scans.push(file);
        }
        return Ok(Some(OpenRequest::Detect(
            ergoscan_app::state::DetectFiles {
                reference,
                scans,
                clouds,
            },
        )));
    }
    if let Some(s) = &o.scenario {
        let scenario = load_scenario(s, o.model.as_deref())?;
        return Ok(Some(OpenRequest::Scenario(std::sync::Arc::new(scenario))));
    }
    if let Some(e) = &o.episode {
        let file = read(e)?;
        // Check it here so a bad file on the command line is an error with exit code 2.
        ergoscan_app::state::open::open_episode(&file).map_err(|e| CliError::new(e.to_string()))?;
        return Ok(Some(OpenRequest::Episode(file)));
    }
    if let Some(b) = &o.beliefs {
        let beliefs = read(b)?;
        let graph = o.graph.as_deref().map(read).transpose()?;
        let regions = o.regions.as_deref().map(read).transpose()?;
        ergoscan_app::state::BeliefsContent::open(
            &beliefs,
            graph.as_ref(),
            regions.as_ref(),
            o.size[1],
        )
        .map_err(|e| CliError::new(e.to_string()))?;
        return Ok(Some(OpenRequest::Beliefs {
            beliefs,
            graph,
            regions,
        }));
    }
    Ok(None)
}

/// Whether there is a display to open a window on (Linux and the BSDs: X11 or Wayland).
fn display_missing() -> bool {
    if !cfg!(all(unix, not(target_os = "macos"))) {
        return false;
    }
    let set = |v: &str| std::env::var_os(v).is_some_and(|s| !s.is_empty());
    !set("DISPLAY") && !set("WAYLAND_DISPLAY") && !set("WAYLAND_SOCKET")
}

pub fn run(args: Args) -> Result<(), CliError> {
    let o = *args.options;
    if o.exit
        && o.screenshot.is_none()
        && o.window_screenshot.is_none()
        && o.steps.is_none()
        && o.bench_frames.is_none()
        && o.save_beliefs.is_none()
    {
        return Err(CliError::new(
            "--exit: give what to do first (--screenshot FILE, --window-screenshot FILE, --steps N or --bench-frames N)",
        ));
    }
    if o.speed.is_nan() || o.speed <= 0.0 {
        return Err(CliError::new(
            "--speed: must be a positive number of steps per second",
        ));
    }
    if o.edl.is_some_and(|e| !(e.is_finite() && e >= 0.0)) {
        return Err(CliError::new(
            "--edl: must be a strength of 0 (off) or more",
        ));
    }
    if display_missing() {
        return Err(CliError::new(
            "no display (DISPLAY and WAYLAND_DISPLAY are unset): run it under `xvfb-run -a ergoscan view ...`, or draw pictures with `ergoscan render`",
        ));
    }
    let detect = ergoscan_app::options::DetectSettings {
        // `detect`'s default mode (the support neighbourhood) with the given epsilon.
        params: ergoscan_core::detector::DetectorParams::support(o.epsilon),
        points: o.points,
        sigma: o.sigma,
        ..Default::default()
    };
    detect.check().map_err(|e| CliError::new(e.to_string()))?;
    let open = open_request(&o)?;
    let options = ViewOptions {
        open,
        run: RunSettings {
            policy: o.policy.clone(),
            method: o.method,
            seed: o.seed,
            trial: o.trial,
            steps: o.moves,
        },
        play: o.play,
        steps: o.steps,
        size: o.size,
        hide_panels: o.hide_panels,
        screenshot: o.screenshot.as_ref().map(|p| p.display().to_string()),
        window_screenshot: o
            .window_screenshot
            .as_ref()
            .map(|p| p.display().to_string()),
        screenshot_size: o.screenshot_size,
        exit: o.exit,
        bench_frames: o.bench_frames,
        report: o.report.as_ref().map(|p| p.display().to_string()),
        detect,
        save_beliefs: o.save_beliefs.as_ref().map(|p| p.display().to_string()),
        point_budget: (o.point_budget > 0).then_some(o.point_budget),
        moving_frame_ms: (o.moving_frame_ms > 0.0).then_some(o.moving_frame_ms),
        speed: o.speed,
        drop_after: o.drop.clone(),
        backend: o.backend.clone(),
        edl: o.edl,
        vsync: o.bench_frames.is_none(),
        ..ViewOptions::default()
    };
    let outcome = ergoscan_app::run_native(options).map_err(|e| CliError::new(e.to_string()))?;
    if let Some(lines) = outcome.bench {
        outln!("{lines}");
    }
    Ok(())
}
