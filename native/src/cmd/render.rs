//! `ergoscan render`: beliefs, a scenario or an episode step, offscreen to PNG.
//!
//! Builds a [`Scene`] from the files, renders it with the offscreen renderer (any wgpu adapter;
//! `WGPU_BACKEND` picks the backend) and writes the PNG through a temporary file and a rename.

use std::path::{Path, PathBuf};

use ergoscan_core::render::inputs::{BeliefInputs, Named, belief_scene};
use ergoscan_core::render::{
    CameraSpec, OffscreenOptions, OffscreenRenderer, PointSize, Scene, encode_png, simulation,
};
use ergoscan_core::sim::episode;

use super::error::CliError;
use super::output::write_atomic;
use super::scenario_arg::load_scenario;

/// The flags of `ergoscan render` (boxed: they are many, and the subcommand enum stays small).
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    options: Box<Options>,
}

#[derive(clap::Args)]
#[command(group(clap::ArgGroup::new("source").required(true).args(["scenario", "episode", "beliefs"])))]
struct Options {
    /// A built-in scenario (paper-tank, paper-tank-directed) or a scenario file (as `ergoscan
    /// simulate` takes them), drawn at step 0: the reference points coloured by the priors of one
    /// trial (--trial, --seed), the region graph with its self-loops, the robot at the start.
    #[arg(long, value_name = "NAME|FILE")]
    scenario: Option<String>,
    /// The mesh of a mesh scenario (overrides the path in the scenario file).
    #[arg(long, value_name = "MESH")]
    model: Option<PathBuf>,
    /// The seed the scenario's trial is drawn from (as `ergoscan simulate --seed`) [default: 1].
    #[arg(long, value_name = "S")]
    seed: Option<u64>,
    /// The trial whose priors colour the scenario (as `ergoscan simulate --trial`) [default: 0].
    #[arg(long, value_name = "T")]
    trial: Option<usize>,
    /// A recorded episode (`ergoscan simulate --record FILE`): draws one step's beliefs, its scan in
    /// grey, the region entropies, the robot's region, and the chain (arrow widths) and plan made
    /// after it.
    #[arg(long, value_name = "FILE", conflicts_with = "beliefs")]
    episode: Option<PathBuf>,
    /// The episode step to draw: 0 is the first observation [default: the last step].
    #[arg(long, value_name = "N")]
    step: Option<usize>,
    /// A belief PLY (`x y z nx ny nz belief [entropy]`, as `ergoscan detect` writes it).
    #[arg(long, value_name = "FILE.ply", conflicts_with = "scenario")]
    beliefs: Option<PathBuf>,
    /// The latest scan (PLY or PCD point cloud), drawn in grey over the beliefs.
    #[arg(long, value_name = "FILE", requires = "beliefs")]
    scan: Option<PathBuf>,
    /// A region graph (JSON) to draw over the beliefs.
    #[arg(long, value_name = "G.json", requires = "beliefs")]
    graph: Option<PathBuf>,
    /// A region file (JSON, `ergoscan-regions`): region entropies tint the graph's nodes; regions
    /// without a position in the graph are drawn at the centroid of their points.
    #[arg(long, value_name = "R.json", requires = "graph")]
    regions: Option<PathBuf>,
    /// A chain (JSON with `"P"`: rows, `P[i][j]` = from j to i): arrow widths follow it.
    #[arg(long, value_name = "CHAIN.json", requires = "graph")]
    chain: Option<PathBuf>,
    /// The robot's region (index or name).
    #[arg(long, value_name = "REGION", requires = "graph")]
    current: Option<String>,
    /// A planned sequence of regions, comma separated (the first is the robot's region).
    #[arg(
        long,
        value_name = "R0,R1,...",
        value_delimiter = ',',
        requires = "graph"
    )]
    plan: Vec<String>,
    /// Image width in pixels.
    #[arg(long, default_value_t = 1280)]
    width: u32,
    /// Image height in pixels.
    #[arg(long, default_value_t = 800)]
    height: u32,
    /// The camera in one flag: `eye=x,y,z;target=x,y,z;fov=deg;up=x,y,z` (any subset).
    #[arg(long, value_name = "SPEC")]
    camera: Option<String>,
    /// Camera position (default: framed from the bounds, from the front left above).
    #[arg(long, value_name = "X,Y,Z")]
    eye: Option<String>,
    /// The point the camera looks at (default: the centre of the bounds).
    #[arg(long, value_name = "X,Y,Z")]
    target: Option<String>,
    /// Vertical field of view in degrees (default 40).
    #[arg(long, value_name = "DEG")]
    fov: Option<f64>,
    /// The world's up direction (default 0,0,1).
    #[arg(long, value_name = "X,Y,Z")]
    up: Option<String>,
    /// Splat radius: `3px` (pixels) or `12` (scene units). Default: from the data.
    #[arg(long, value_name = "SIZE")]
    point_size: Option<String>,
    /// Samples per pixel (1 or 4).
    #[arg(long, default_value_t = 4, value_parser = parse_samples)]
    samples: u32,
    /// Text at the top left (default: the input's name); `--title ''` for none.
    #[arg(long)]
    title: Option<String>,
    /// Leave out the legend panel (colour bar, graph symbols).
    #[arg(long)]
    no_legend: bool,
    /// Write each edge's probability next to its arrow.
    #[arg(long)]
    edge_labels: bool,
    /// Eye-dome lighting strength: darkens pixels whose neighbours are nearer, so edges, steps and
    /// silhouettes show as dark lines (0 turns it off; 2-3 is strong) [default: 1].
    #[arg(long, value_name = "STRENGTH", value_parser = parse_edl)]
    edl: Option<f32>,
    /// The PNG to write.
    #[arg(long, short, value_name = "FILE.png")]
    out: PathBuf,
}

fn parse_edl(s: &str) -> Result<f32, String> {
    match s.trim().parse::<f32>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
        _ => Err(format!(
            "the eye-dome lighting strength must be a number >= 0 (0: off), got '{s}'"
        )),
    }
}

fn parse_samples(s: &str) -> Result<u32, String> {
    match s.trim() {
        "1" => Ok(1),
        "4" => Ok(4),
        _ => Err(format!("samples per pixel must be 1 or 4, got '{s}'")),
    }
}

/// Parses `x,y,z`.
fn parse_vec3(what: &str, s: &str) -> Result<[f64; 3], CliError> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let bad = || CliError::new(format!("{what}: expected three numbers x,y,z, got '{s}'"));
    if parts.len() != 3 {
        return Err(bad());
    }
    let mut out = [0.0; 3];
    for (o, p) in out.iter_mut().zip(&parts) {
        *o = p.parse::<f64>().map_err(|_| bad())?;
        if !o.is_finite() {
            return Err(bad());
        }
    }
    Ok(out)
}

/// Parses `--camera eye=..;target=..;fov=..;up=..` and the separate flags (which win).
fn camera_spec(args: &Options) -> Result<CameraSpec, CliError> {
    let mut spec = CameraSpec::default();
    if let Some(c) = &args.camera {
        for part in c.split(';').map(str::trim).filter(|p| !p.is_empty()) {
            let (key, value) = part.split_once('=').ok_or_else(|| {
                CliError::new(format!("--camera: expected key=value, got '{part}'"))
            })?;
            match key.trim() {
                "eye" => spec.eye = Some(parse_vec3("--camera eye", value)?),
                "target" => spec.target = Some(parse_vec3("--camera target", value)?),
                "up" => spec.up = Some(parse_vec3("--camera up", value)?),
                "fov" => {
                    spec.fov_y_deg = Some(value.trim().parse().map_err(|_| {
                        CliError::new(format!("--camera fov: expected degrees, got '{value}'"))
                    })?)
                }
                other => {
                    return Err(CliError::new(format!(
                        "--camera: unknown key '{other}' (expected eye, target, fov or up)"
                    )));
                }
            }
        }
    }
    if let Some(e) = &args.eye {
        spec.eye = Some(parse_vec3("--eye", e)?);
    }
    if let Some(t) = &args.target {
        spec.target = Some(parse_vec3("--target", t)?);
    }
    if let Some(u) = &args.up {
        spec.up = Some(parse_vec3("--up", u)?);
    }
    if let Some(f) = args.fov {
        spec.fov_y_deg = Some(f);
    }
    Ok(spec)
}

/// `3px` -> pixels, `12` -> scene units.
fn parse_point_size(s: &str) -> Result<PointSize, CliError> {
    let bad = || {
        CliError::new(format!(
            "--point-size: expected e.g. '3px' (pixels) or '12' (scene units), got '{s}'"
        ))
    };
    let s = s.trim();
    let (number, pixels) = match s.strip_suffix("px") {
        Some(n) => (n.trim(), true),
        None => (s, false),
    };
    let r: f32 = number.parse().map_err(|_| bad())?;
    if !(r.is_finite() && r > 0.0) {
        return Err(bad());
    }
    Ok(if pixels {
        PointSize::Pixels(r)
    } else {
        PointSize::World(r)
    })
}

fn read_file(path: &Path) -> Result<Vec<u8>, CliError> {
    std::fs::read(path).map_err(|e| CliError::new(format!("cannot read {}: {e}", path.display())))
}

fn read_text(path: &Path) -> Result<String, CliError> {
    String::from_utf8(read_file(path)?)
        .map_err(|_| CliError::new(format!("{}: not UTF-8 text", path.display())))
}

fn named(f: &Option<(String, String)>) -> Option<Named<'_, str>> {
    f.as_ref().map(|(name, data)| Named {
        name: name.as_str(),
        data: data.as_str(),
    })
}

/// The scene for `--beliefs FILE.ply [--graph G.json ...]`: the files are read here, parsed in core.
fn beliefs_scene(args: &Options, path: &Path) -> Result<Scene, CliError> {
    let text = |p: &Option<PathBuf>| -> Result<Option<(String, String)>, CliError> {
        p.as_ref()
            .map(|p| Ok((p.display().to_string(), read_text(p)?)))
            .transpose()
    };
    let beliefs = read_file(path)?;
    let scan = args
        .scan
        .as_ref()
        .map(|p| Ok::<_, CliError>((p.display().to_string(), read_file(p)?)))
        .transpose()?;
    let beliefs_name = path.display().to_string();
    let (graph, regions, chain) = (text(&args.graph)?, text(&args.regions)?, text(&args.chain)?);
    let point_size = point_size(args)?;
    let inputs = BeliefInputs {
        beliefs: Named {
            name: &beliefs_name,
            data: &beliefs,
        },
        scan: scan.as_ref().map(|(name, data)| Named {
            name: name.as_str(),
            data: data.as_slice(),
        }),
        graph: named(&graph),
        regions: named(&regions),
        chain: named(&chain),
        current: args.current.as_deref(),
        plan: &args.plan,
        point_size,
        image_height: args.height,
    };
    belief_scene(&inputs).map_err(|e| CliError::new(e.to_string()))
}

fn point_size(args: &Options) -> Result<Option<PointSize>, CliError> {
    args.point_size.as_deref().map(parse_point_size).transpose()
}

/// `--scenario NAME|FILE`: step 0 with the priors of one trial.
fn scenario_scene(args: &Options, name: &str) -> Result<Scene, CliError> {
    let scenario = load_scenario(name, args.model.as_deref())?;
    Ok(simulation::scenario_scene(
        &scenario,
        args.seed.unwrap_or(1),
        args.trial.unwrap_or(0),
        point_size(args)?,
    ))
}

/// `--episode FILE [--step N]`.
fn episode_scene(args: &Options, path: &Path) -> Result<Scene, CliError> {
    let bytes = read_file(path)?;
    let ep = episode::from_bytes(&bytes)
        .map_err(|e| CliError::new(format!("{}: {e}", path.display())))?;
    let last = simulation::last_step(&ep)
        .ok_or_else(|| CliError::new(format!("{}: the episode has no steps", path.display())))?;
    let step = args.step.unwrap_or(last);
    if step > last {
        return Err(CliError::new(format!(
            "--step {step}: the episode has steps 0..={last}"
        )));
    }
    simulation::episode_scene(&ep, step, point_size(args)?)
        .map_err(|e| CliError::new(format!("{}: {e}", path.display())))
}

pub fn run(args: Args) -> Result<(), CliError> {
    let args = *args.options;
    if args.beliefs.is_none() {
        for (given, flag) in [
            (args.scan.is_some(), "--scan"),
            (args.graph.is_some(), "--graph"),
            (args.regions.is_some(), "--regions"),
            (args.chain.is_some(), "--chain"),
            (args.current.is_some(), "--current"),
            (!args.plan.is_empty(), "--plan"),
        ] {
            if given {
                return Err(CliError::new(format!(
                    "{flag} goes with --beliefs FILE.ply (a scenario or an episode brings its own graph)"
                )));
            }
        }
    }
    check_source_flags(&args)?;
    check_output(&args.out)?;
    let mut scene = if let Some(path) = &args.episode {
        episode_scene(&args, path)?
    } else if let Some(path) = &args.beliefs {
        beliefs_scene(&args, path)?
    } else if let Some(name) = &args.scenario {
        scenario_scene(&args, name)?
    } else {
        return Err(CliError::new("give --scenario, --episode or --beliefs"));
    };
    scene.camera = camera_spec(&args)?;
    scene.style.legend = !args.no_legend;
    scene.style.edge_labels = args.edge_labels;
    if let Some(edl) = args.edl {
        scene.style.edl = edl;
    }
    if let Some(t) = &args.title {
        scene.title = (!t.is_empty()).then(|| t.clone());
    }

    let options = OffscreenOptions {
        sample_count: args.samples,
        backends: None,
    };
    let mut renderer = pollster::block_on(OffscreenRenderer::new(options))
        .map_err(|e| CliError::new(e.to_string()))?;
    let image = pollster::block_on(renderer.render(&scene, args.width, args.height))
        .map_err(|e| CliError::new(e.to_string()))?;
    let png = encode_png(&image).map_err(|e| CliError::new(e.to_string()))?;
    write_atomic(&args.out, &png)?;
    let info = renderer.adapter_info();
    let points: usize = scene.points.iter().map(|l| l.positions.len()).sum();
    eprintln!(
        "wrote {} ({}x{}, {} points, {} on {:?})",
        args.out.display(),
        args.width,
        args.height,
        points,
        info.name,
        info.backend
    );
    Ok(())
}

/// The flags that belong to one source (clap's `requires` does not hold them to it here, the
/// sources being one group).
fn check_source_flags(args: &Options) -> Result<(), CliError> {
    let owned = [
        (args.model.is_some(), "--model MESH", "--scenario"),
        (args.seed.is_some(), "--seed S", "--scenario"),
        (args.trial.is_some(), "--trial T", "--scenario"),
        (args.step.is_some(), "--step N", "--episode"),
    ];
    for (given, flag, source) in owned {
        let has = match source {
            "--scenario" => args.scenario.is_some(),
            _ => args.episode.is_some(),
        };
        if given && !has {
            return Err(CliError::new(format!("{flag} goes with {source}")));
        }
    }
    Ok(())
}

fn check_output(out: &Path) -> Result<(), CliError> {
    if out
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.eq_ignore_ascii_case("png"))
        != Some(true)
    {
        return Err(CliError::new(format!(
            "--out {}: the output must be a .png file",
            out.display()
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        args: Args,
    }

    fn parse(extra: &[&str]) -> Result<Options, clap::Error> {
        let mut v = vec!["render"];
        v.extend_from_slice(extra);
        Cli::try_parse_from(v).map(|c| *c.args.options)
    }

    #[test]
    fn camera_flags_combine_and_separate_flags_win() {
        let a = parse(&[
            "--scenario",
            "paper-tank",
            "--camera",
            "eye=1,2,3; target=0,0,0;fov=30",
            "--fov",
            "50",
            "-o",
            "x.png",
        ])
        .unwrap();
        let c = camera_spec(&a).unwrap();
        assert_eq!(c.eye, Some([1.0, 2.0, 3.0]));
        assert_eq!(c.target, Some([0.0; 3]));
        assert_eq!(c.fov_y_deg, Some(50.0));
        let a = parse(&[
            "--scenario",
            "paper-tank",
            "--camera",
            "eye=1,2",
            "-o",
            "x.png",
        ])
        .unwrap();
        assert!(
            camera_spec(&a)
                .unwrap_err()
                .to_string()
                .contains("three numbers")
        );
        let a = parse(&[
            "--scenario",
            "paper-tank",
            "--camera",
            "zoom=2",
            "-o",
            "x.png",
        ])
        .unwrap();
        assert!(
            camera_spec(&a)
                .unwrap_err()
                .to_string()
                .contains("unknown key 'zoom'")
        );
    }

    #[test]
    fn sources_are_exclusive_and_required() {
        assert!(parse(&["-o", "x.png"]).is_err());
        assert!(
            parse(&[
                "--scenario",
                "paper-tank",
                "--beliefs",
                "b.ply",
                "-o",
                "x.png"
            ])
            .is_err()
        );
        assert!(parse(&["--beliefs", "b.ply", "--graph", "g.json", "-o", "x.png"]).is_ok());
        let a = Args {
            options: Box::new(
                parse(&[
                    "--scenario",
                    "paper-tank",
                    "--graph",
                    "g.json",
                    "-o",
                    "x.png",
                ])
                .unwrap(),
            ),
        };
        assert!(
            run(a)
                .unwrap_err()
                .to_string()
                .contains("--graph goes with --beliefs")
        );
        assert!(parse(&["--scenario", "paper-tank", "--samples", "2", "-o", "x.png"]).is_err());
        // Each source's own flags need it.
        for (args, message) in [
            (
                &["--scenario", "paper-tank", "--step", "3"][..],
                "--step N goes with --episode",
            ),
            (
                &["--episode", "e.jsonl", "--seed", "3"],
                "--seed S goes with --scenario",
            ),
            (
                &["--episode", "e.jsonl", "--trial", "3"],
                "--trial T goes with --scenario",
            ),
            (
                &["--episode", "e.jsonl", "--model", "m.stl"],
                "--model MESH goes with --scenario",
            ),
        ] {
            let mut v = args.to_vec();
            v.extend_from_slice(&["-o", "x.png"]);
            let a = parse(&v).unwrap();
            assert_eq!(
                check_source_flags(&a).unwrap_err().to_string(),
                message,
                "{args:?}"
            );
        }
        assert!(
            parse(&[
                "--episode",
                "e.jsonl",
                "--scenario",
                "paper-tank",
                "-o",
                "x.png"
            ])
            .is_err()
        );
        let a = parse(&["--episode", "e.jsonl", "--step", "3", "-o", "x.png"]).unwrap();
        assert!(check_source_flags(&a).is_ok());
        let a = parse(&[
            "--scenario",
            "paper-tank",
            "--seed",
            "4",
            "--trial",
            "2",
            "-o",
            "x.png",
        ])
        .unwrap();
        assert!(check_source_flags(&a).is_ok());
    }

    #[test]
    fn point_sizes_parse() {
        assert_eq!(parse_point_size("3px").unwrap(), PointSize::Pixels(3.0));
        assert_eq!(parse_point_size("12.5").unwrap(), PointSize::World(12.5));
        assert!(parse_point_size("-1").is_err());
        assert!(parse_point_size("big").is_err());
    }

    #[test]
    fn edl_strengths_parse() {
        assert_eq!(parse_edl("0").unwrap(), 0.0);
        assert_eq!(parse_edl(" 2.5").unwrap(), 2.5);
        assert!(parse_edl("-1").is_err());
        assert!(parse_edl("inf").is_err());
        assert!(parse_edl("on").is_err());
        let a = parse(&["--scenario", "paper-tank", "--edl", "0", "-o", "x.png"]).unwrap();
        assert_eq!(a.edl, Some(0.0));
    }

    #[test]
    fn output_must_be_png() {
        assert!(check_output(Path::new("a.png")).is_ok());
        assert!(check_output(Path::new("a.jpg")).is_err());
    }
}
