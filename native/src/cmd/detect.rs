//! `ergoscan detect`: a reference model and one or more scans in, one belief per reference point out.
//!
//! Reads the files (the core parses bytes), builds the detector, folds the scans in the order given,
//! and writes the belief PLY (and the summary JSON) through a temporary file in the same folder that
//! is renamed into place, so a failure never leaves a half-written output. Every error is one line
//! that names the file or the flag at fault.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use ergoscan_core::detector::{
    Detector, DetectorParams, Hypothesis, Neighbourhood, ReferenceIndex, ReferenceModel,
    ReferenceTail, SUPPORT_SMOOTHING, SupportSizing,
};
use ergoscan_core::io::{
    self, PlyEncoding, ReferenceBeliefs,
    regions::{Region, parse_regions, region_members, summarise_regions},
    summary::{
        Cluster, DetectSummary, ReferenceSummary, SUMMARY_FORMAT, SUMMARY_VERSION, ScanSummary,
        belief_summary, typical_spacing,
    },
};

use super::detect_scans::{self, ScanOptions};
use super::error::CliError;
use super::output::{write_atomic, write_atomic_with};
use super::stages::Stages;
use super::stdout::outln;

const DEFAULT_POINTS: usize = 100_000;

/// The flags of `ergoscan detect` (boxed: they are many, and `main`'s subcommand enum stays small).
#[derive(clap::Args)]
#[command(
    allow_negative_numbers = true,
    about = "Run the Bayesian anomaly detector: reference model + scans -> per-point beliefs",
    long_about = "Run the Bayesian anomaly detector (SPEC section 1): sample the reference model into \
points with normals, fold each scan into one belief P(H1) per reference point (H1: the structure there \
lies at least EPSILON outside the model), and write the beliefs as a PLY.\n\n\
Lengths are in the units of the files (EPSILON, --sigma's variances in units squared): the defaults \
are the paper's millimetre-scale values; for a model in metres use e.g. --epsilon 0.02.",
    after_help = "Examples:\n  ergoscan detect --reference examples/beam.stl --points 10000 \\\n    \
--scan examples/beam-scan-1.ply examples/beam-scan-2.json --sigma 40,40,40 \\\n    \
--regions examples/beam-regions.json --out out/beliefs.ply --summary out/summary.json\n  \
ergoscan detect --reference tank.stl --points 400000 --epsilon 0.02 --sigma 9e-6 \\\n    \
--scan stations.e57 --e57-scan 0 --e57-scan east --out out/beliefs.ply --out-las out/beliefs.las"
)]
pub struct Args {
    #[command(flatten)]
    flags: Box<Flags>,
}

#[derive(clap::Args)]
pub struct Flags {
    /// Reference model: a mesh (.stl binary or ASCII, .obj, .ply with faces), sampled uniformly by
    /// area, or a point cloud with normals nx ny nz (.ply without faces, .pcd), used as it is.
    #[arg(long, value_name = "FILE")]
    reference: PathBuf,

    /// Reference points to sample from a mesh [default: 100000]. Not for point-cloud references.
    #[arg(long, value_name = "N")]
    points: Option<usize>,

    /// Seed of the reference sampling (same seed, same points on every machine).
    #[arg(long, value_name = "S", default_value_t = 0)]
    seed: u64,

    /// Scans, folded in the order given: point clouds in the model's frame (.ply ASCII/binary,
    /// .pcd ascii/binary/binary_compressed, .las/.laz with the header's scale and offset), E57
    /// files (.e57: every scan in the file, in order, each moved to the model's frame by its
    /// pose; see --e57-scan) or scan manifests (.json: points in a sensor frame with a pose and
    /// pose covariance; see docs/FORMATS.md). LAS, LAZ and E57 are read --chunk points at a time.
    /// Repeat the flag or list several files.
    #[arg(long, value_name = "FILE", num_args = 1.., required = true)]
    scan: Vec<PathBuf>,

    /// Which scans of the E57 files to fold, by 0-based index or by name, in the order given
    /// (e.g. --e57-scan 0 --e57-scan "Station 3"; default: all, in file order).
    #[arg(long = "e57-scan", value_name = "INDEX|NAME")]
    e57_scan: Vec<String>,

    /// Points read and folded at a time from LAS, LAZ and E57 scans (the result is the same for
    /// any value).
    #[arg(long, value_name = "N", default_value_t = 1_000_000)]
    chunk: usize,

    /// Drop the points of LAS, LAZ and E57 scans whose intensity is below F, a fraction of the
    /// file's range in [0, 1] (LAS: intensity >= F x 65,535; E57: normalised by each scan's
    /// intensity limits), before they are folded: weak returns (grazing angles, dark or wet
    /// surfaces, mixed pixels at edges) are a scan's noisiest points. Default: every point
    /// counts, intensity unread. An E57 scan without intensity is an error, and so are PLY, PCD
    /// and manifest scans.
    #[arg(long = "min-intensity", value_name = "F")]
    min_intensity: Option<f64>,

    /// Shared sensor noise, the variances of x, y and z in units squared (e.g. 40,40,40 for
    /// σ ≈ 6.3 mm; one number V means V,V,V). Used for every scan that has neither per-point
    /// covariances (cxx cxy cxz cyy cyz czz) nor a point_covariance in its manifest; LAS, LAZ and
    /// E57 scans need it (for E57, in the scanner's frame: it turns with each scan's pose).
    #[arg(long, value_name = "VX,VY,VZ", value_parser = parse_sigma)]
    sigma: Option<[f64; 3]>,

    /// ε: how far outside the surface (model units) a point must lie to count as an anomaly (> 0).
    #[arg(long, value_name = "E", default_value_t = DetectorParams::default().epsilon)]
    epsilon: f64,

    /// k: neighbourhood size of the χ² test (≥ 1, at most the smallest scan in scan mode).
    #[arg(long, value_name = "K", default_value_t = DetectorParams::default().k)]
    k: usize,

    /// c: smoothing constant added to both likelihoods in the Bayes update (≥ 0) [default: 0.01
    /// in support mode (one update pools a support), 0.5 in scan and reference modes (SPEC)].
    #[arg(long, value_name = "C")]
    smoothing: Option<f64>,

    /// Prior belief P(H1) of every reference point, in [0, 1].
    #[arg(long, value_name = "B", default_value_t = 0.5)]
    prior: f64,

    /// Degrees of freedom each point adds to the χ² test (> 0; the paper's 3).
    #[arg(long, value_name = "D", default_value_t = DetectorParams::default().dof_per_point)]
    dof_per_point: f64,

    /// Where the likelihood pools evidence: `support` (default: each reference point pools the
    /// signed offsets of the scan points around it, within a radius sized from the scan's
    /// density and noise, and tests their mean), `scan` (the paper: the k nearest scan points of
    /// each observed point) or `reference` (the seed code: the k reference neighbours of its
    /// nearest reference point).
    #[arg(long, value_name = "MODE", default_value = "support",
          value_parser = ["support", "scan", "reference"])]
    neighbourhood: String,

    /// The change looked for (support mode): `outward` (SPEC: at least EPSILON outside the
    /// model), `inward` (a dent or lost material: at least EPSILON behind it) or `two-sided`.
    #[arg(long, value_name = "H", default_value = "outward",
          value_parser = ["outward", "inward", "two-sided"])]
    hypothesis: String,

    /// Support radius in model units (support mode; > 0). Default: sized per scan so that a
    /// support holds about (8 σ / EPSILON)² of its points (at least 25, at most 400, and at
    /// least the reference spacing).
    #[arg(long, value_name = "R")]
    radius: Option<f64>,

    /// The tail of reference mode: `chi2` (χ² of the summed squared distances) or `normal` (the
    /// seed code's final version: the normal tail of the summed signed distances over √count).
    #[arg(long, value_name = "TAIL", default_value = "chi2", value_parser = ["chi2", "normal"])]
    tail: String,

    /// Belief above which a point counts as flagged in the summaries.
    #[arg(long, value_name = "T", default_value_t = 0.9)]
    flag_threshold: f64,

    /// Named regions (.json: axis-aligned boxes or index lists) to summarise: points, max entropy,
    /// anomaly probability (max belief), mean belief.
    #[arg(long, value_name = "FILE")]
    regions: Option<PathBuf>,

    /// Output: the reference points as PLY with float x y z nx ny nz belief entropy (binary little
    /// endian). Its folder is created if needed.
    #[arg(long, value_name = "FILE.ply")]
    out: PathBuf,

    /// Write the PLY as ASCII instead of binary.
    #[arg(long)]
    ascii: bool,

    /// Also write the beliefs as LAS 1.4 (point format 0; extra bytes nx ny nz belief entropy,
    /// described for PDAL, CloudCompare and LAStools).
    #[arg(long, value_name = "FILE.las")]
    out_las: Option<PathBuf>,

    /// Also write the run summary (JSON) to this file.
    #[arg(long, value_name = "FILE.json")]
    summary: Option<PathBuf>,

    /// Print the run summary as JSON on stdout instead of the human summary.
    #[arg(long)]
    json: bool,

    /// Print on stderr where the wall time went: reading and sampling the reference, its tree,
    /// reading the scans, the detector's updates, the summary, writing.
    #[arg(long)]
    timings: bool,
}

fn parse_sigma(s: &str) -> Result<[f64; 3], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let nums = parts
        .iter()
        .map(|p| {
            p.parse::<f64>()
                .map_err(|_| format!("`{p}` is not a number (expected VX,VY,VZ)"))
        })
        .collect::<Result<Vec<f64>, String>>()?;
    match nums[..] {
        [v] => Ok([v, v, v]),
        [x, y, z] => Ok([x, y, z]),
        _ => Err(format!(
            "expected three variances VX,VY,VZ (or one for all axes), got {}",
            nums.len()
        )),
    }
}

fn show(p: &Path) -> String {
    p.display().to_string()
}

fn read(path: &Path) -> Result<Vec<u8>, CliError> {
    std::fs::read(path).map_err(|e| CliError::new(format!("{}: cannot read: {e}", show(path))))
}

fn io_err(e: io::IoError) -> CliError {
    CliError::new(e.to_string())
}

/// Checks the flags that need no file, with the flag's name in the message.
/// A shared sensor covariance (3×3), as `--sigma` gives it.
type Covariance = [[f64; 3]; 3];

fn check_flags(a: &Flags) -> Result<(DetectorParams, Option<Covariance>), CliError> {
    let bad = |flag: &str, what: &str, v: f64| {
        Err(CliError::new(format!("--{flag} must be {what}, got {v}")))
    };
    if !(a.epsilon.is_finite() && a.epsilon > 0.0) {
        return bad("epsilon", "a finite number > 0", a.epsilon);
    }
    if a.k == 0 {
        return Err(CliError::new("--k must be at least 1, got 0"));
    }
    let neighbourhood = match a.neighbourhood.as_str() {
        "reference" => Neighbourhood::Reference,
        "scan" => Neighbourhood::Scan,
        _ => Neighbourhood::Support,
    };
    let smoothing = a.smoothing.unwrap_or(match neighbourhood {
        Neighbourhood::Support => SUPPORT_SMOOTHING,
        _ => DetectorParams::default().smoothing,
    });
    if !(smoothing.is_finite() && smoothing >= 0.0) {
        return bad("smoothing", "a finite number >= 0", smoothing);
    }
    if !(a.dof_per_point.is_finite() && a.dof_per_point > 0.0) {
        return bad("dof-per-point", "a finite number > 0", a.dof_per_point);
    }
    if !(0.0..=1.0).contains(&a.prior) {
        return bad("prior", "in [0, 1]", a.prior);
    }
    if !(0.0..=1.0).contains(&a.flag_threshold) {
        return bad("flag-threshold", "in [0, 1]", a.flag_threshold);
    }
    if a.points == Some(0) {
        return Err(CliError::new("--points must be at least 1, got 0"));
    }
    if a.chunk == 0 {
        return Err(CliError::new("--chunk must be at least 1, got 0"));
    }
    if let Some(f) = a.min_intensity
        && !(0.0..=1.0).contains(&f)
    {
        return bad("min-intensity", "in [0, 1]", f);
    }
    if !a.e57_scan.is_empty() && !a.scan.iter().any(|p| io::e57::is_e57(&show(p))) {
        return Err(CliError::new(
            "--e57-scan picks scans of E57 files, but no --scan file ends in .e57",
        ));
    }
    if let Some(p) = &a.out_las
        && (!io::las::is_las(&show(p)) || show(p).to_ascii_lowercase().ends_with(".laz"))
    {
        return Err(CliError::new(format!(
            "--out-las {}: the output is a LAS file; give a name ending in .las",
            show(p)
        )));
    }
    if a.out
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        != Some("ply".into())
    {
        return Err(CliError::new(format!(
            "--out {}: the output is a PLY file; give a name ending in .ply",
            show(&a.out)
        )));
    }
    let sigma = match &a.sigma {
        None => None,
        Some(v) => {
            Some(io::diagonal_covariance(*v).map_err(|m| CliError::new(format!("--sigma: {m}")))?)
        }
    };
    let params = DetectorParams {
        epsilon: a.epsilon,
        k: a.k,
        smoothing,
        dof_per_point: a.dof_per_point,
        neighbourhood,
        tail: if a.tail == "normal" {
            ReferenceTail::Normal
        } else {
            ReferenceTail::Chi2
        },
        hypothesis: match a.hypothesis.as_str() {
            "inward" => Hypothesis::Inward,
            "two-sided" => Hypothesis::TwoSided,
            _ => Hypothesis::Outward,
        },
        radius: a.radius,
    };
    if let Some(r) = a.radius
        && !(r.is_finite() && r > 0.0)
    {
        return bad("radius", "a finite number > 0", r);
    }
    if params.neighbourhood != Neighbourhood::Support {
        if a.radius.is_some() {
            return Err(CliError::new(format!(
                "--radius applies to --neighbourhood support, not {}",
                a.neighbourhood
            )));
        }
        if params.hypothesis != Hypothesis::Outward {
            return Err(CliError::new(format!(
                "--hypothesis {} needs --neighbourhood support (the {} mode tests outward only)",
                a.hypothesis, a.neighbourhood
            )));
        }
    }
    params
        .validate()
        .map_err(|e| CliError::new(e.to_string()))?;
    Ok((params, sigma))
}

/// Reads the reference: a mesh (sampled) or a point cloud with normals.
fn read_reference(a: &Flags) -> Result<(ReferenceModel, ReferenceSummary), CliError> {
    let name = show(&a.reference);
    let bytes = read(&a.reference)?;
    if a.points.is_some() && io::inputs::reference_is_cloud(&name, &bytes) {
        return Err(CliError::new(format!(
            "{name}: --points samples a mesh, but this reference is a point cloud (used as it is)"
        )));
    }
    let n = a.points.unwrap_or(DEFAULT_POINTS);
    io::inputs::read_reference(&bytes, &name, n, a.seed).map_err(io_err)
}

pub fn run(args: Args) -> Result<(), CliError> {
    let args = *args.flags;
    let mut stages = Stages::start();
    let (params, sigma) = check_flags(&args)?;
    crate::allocator::purge_at_once(crate::allocator::memory_bound(&args.scan));
    // The region file is checked before the heavy work, so a typo fails fast.
    let regions = read_regions(&args)?;
    let (model, reference) = read_reference(&args)?;
    stages.lap("reference read and sampled");
    let index = Arc::new(
        ReferenceIndex::new(model)
            .map_err(|e| CliError::new(format!("{}: {e}", reference.file)))?,
    );
    stages.lap("reference tree");
    let members = match &regions {
        None => None,
        Some((r, name)) => Some(region_members(r, &index.model().points, name).map_err(io_err)?),
    };
    let mut detector = Detector::with_prior(Arc::clone(&index), args.prior, params)
        .map_err(|e| CliError::new(format!("{}: {e}", show(&args.reference))))?;
    let folds = fold_scans(&mut detector, &args, sigma)?;
    let read_s: f64 = folds.scans.iter().map(|s| s.read_seconds).sum();
    let update_s: f64 = folds.scans.iter().map(|s| s.update_seconds).sum();
    stages.lap_parts(
        "regions and detector set-up",
        &[("scans read", read_s), ("detector updates", update_s)],
    );
    let entropies = detector.entropies();
    let change = detector.change();
    // the detector goes now (its beliefs are taken, not copied), so that its memory is free for
    // the summary and the outputs
    let beliefs = detector.into_beliefs();
    if let Some(i) = beliefs.iter().position(|b| !(0.0..=1.0).contains(b)) {
        // Never expected: the detector guarantees beliefs in [0, 1]. Refuse to write nonsense.
        return Err(CliError::new(format!(
            "internal error: belief of reference point {i} is {} (not in [0, 1]); nothing written",
            beliefs[i]
        )));
    }
    let rows = ReferenceBeliefs::new(&index, &beliefs, &entropies)
        .ok_or_else(|| CliError::new("internal error: a belief or entropy per reference point"))?;
    // The belief PLY is encoded, written and synced on a thread of its own while the summary is
    // made: the write waits mostly on the disk, the summary on the processor (1M reference
    // points: the summary's 0.03 s inside the write's 0.1 s).
    let observed = folds.observed.iter().filter(|&&o| o).count();
    let scans = folds.scans;
    let (written, summary) = std::thread::scope(|s| {
        let ply = s.spawn(|| {
            let t = std::time::Instant::now();
            write_belief_ply(&args, &rows, change.as_deref()).map(|()| t.elapsed().as_secs_f64())
        });
        let summary = summarise(Summarised {
            args: &args,
            reference,
            params,
            scans,
            index: &index,
            beliefs: &beliefs,
            entropies: &entropies,
            observed,
            regions: regions
                .as_ref()
                .map(|(r, _)| r.as_slice())
                .zip(members.as_deref()),
        });
        stages.lap("summary (beside the belief PLY)");
        let written = ply.join().unwrap_or_else(|p| std::panic::resume_unwind(p));
        (written, summary)
    });
    let ply_seconds = written?;
    let (summary, json) = summary?;
    stages.lap(&format!(
        "belief PLY written (after the summary; {ply_seconds:.3} in all)"
    ));
    write_other_outputs(&args, &rows, &json)?;
    stages.lap("other files written");
    if args.timings {
        eprintln!("{}", stages.line());
    }
    if args.json {
        outln!("{json}");
    } else {
        for (file, z) in &folds.supports {
            outln!(
                "support of {file}: radius {:.4} (density {:.4e} points per unit area, σ {:.3e} \
                 along the normals)",
                z.radius,
                z.density,
                z.sigma
            );
        }
        print_human(&summary, args.summary.as_deref(), stages.seconds())?;
    }
    Ok(())
}

/// The region file of `--regions`, parsed, with its name.
fn read_regions(args: &Flags) -> Result<Option<(Vec<Region>, String)>, CliError> {
    let Some(p) = &args.regions else {
        return Ok(None);
    };
    let name = show(p);
    let text = String::from_utf8(read(p)?)
        .map_err(|_| CliError::new(format!("{name}: a region file must be UTF-8 JSON")))?;
    Ok(Some((parse_regions(&text, &name).map_err(io_err)?, name)))
}

/// What folding every scan left beside the beliefs.
struct Folds {
    scans: Vec<ScanSummary>,
    /// Per scan of the support neighbourhood: its file and the radius sizing.
    supports: Vec<(String, SupportSizing)>,
    /// Per reference point: whether any scan updated it.
    observed: Vec<bool>,
}

/// Folds every scan of `--scan` into the detector, in order.
fn fold_scans(
    detector: &mut Detector,
    args: &Flags,
    sigma: Option<Covariance>,
) -> Result<Folds, CliError> {
    let mut out = Folds {
        scans: Vec::new(),
        supports: Vec::new(),
        observed: vec![false; detector.beliefs().len()],
    };
    let scan_options = ScanOptions {
        sigma,
        chunk: args.chunk,
        min_intensity: args.min_intensity,
        e57_scans: &args.e57_scan,
        progress: !args.json && detect_scans::stderr_is_terminal(),
    };
    for path in &args.scan {
        for folded in detect_scans::fold_file(detector, path, &scan_options)? {
            for &i in &folded.report.updated {
                out.observed[i] = true;
            }
            if let Some(z) = detector.support_sizing() {
                out.supports.push((folded.file.clone(), z));
            }
            out.scans.push(ScanSummary {
                file: folded.file,
                frame: folded.frame,
                points: folded.points,
                reference_points_updated: folded.report.updated.len(),
                updates: folded.report.updates,
                read_seconds: folded.read_seconds,
                update_seconds: folded.update_seconds,
                below_min_intensity: folded.below_min_intensity,
            });
        }
    }
    Ok(out)
}

/// What the run's summary is made of.
struct Summarised<'a> {
    args: &'a Flags,
    reference: ReferenceSummary,
    params: DetectorParams,
    scans: Vec<ScanSummary>,
    index: &'a ReferenceIndex,
    beliefs: &'a [f64],
    entropies: &'a [f64],
    /// Reference points any scan updated.
    observed: usize,
    /// The regions of `--regions` with the reference points of each.
    regions: Option<(&'a [Region], &'a [Vec<usize>])>,
}

/// The run's summary, and the same as pretty JSON.
fn summarise(s: Summarised) -> Result<(DetectSummary, String), CliError> {
    let summary = DetectSummary {
        format: SUMMARY_FORMAT.into(),
        version: SUMMARY_VERSION,
        reference: s.reference,
        params: s.params,
        prior: s.args.prior,
        scans: s.scans,
        // Median nearest-neighbour distance ≈ half the mean spacing: link flagged points ~3
        // spacings apart.
        beliefs: belief_summary(
            s.index,
            s.beliefs,
            s.entropies,
            s.observed,
            s.args.flag_threshold,
            6.0 * typical_spacing(s.index),
        ),
        regions: match s.regions {
            Some((r, m)) => summarise_regions(r, m, s.beliefs, s.args.flag_threshold),
            None => Vec::new(),
        },
        output: show(&s.args.out),
    };
    let json = serde_json::to_string_pretty(&summary)
        .map_err(|e| CliError::new(format!("cannot format the summary: {e}")))?;
    Ok((summary, json))
}

/// The belief PLY, written atomically. The rows are read from the reference index as it holds
/// them (tree order, gathered a block of rows at a time), not from a copy of the model moved back
/// into model order: at scanner scale that copy is 48 bytes a point of fresh memory (issue 12).
fn write_belief_ply(
    args: &Flags,
    rows: &ReferenceBeliefs,
    change: Option<&[f64]>,
) -> Result<(), CliError> {
    let encoding = if args.ascii {
        PlyEncoding::Ascii
    } else {
        PlyEncoding::BinaryLittleEndian
    };
    // streamed: encoded a block at a time into the file, never held whole
    write_atomic_with(&args.out, |f| {
        io::ply::write_belief_ply_into(f, rows, change, encoding)
    })
}

/// The LAS and the summary where asked, each written atomically.
fn write_other_outputs(args: &Flags, rows: &ReferenceBeliefs, json: &str) -> Result<(), CliError> {
    if let Some(p) = &args.out_las {
        write_atomic(p, &io::las::write_belief_las(rows).map_err(io_err)?)?;
    }
    if let Some(p) = &args.summary {
        write_atomic(p, format!("{json}\n").as_bytes())?;
    }
    Ok(())
}

/// One line of the flagged clusters: its number, size and place (a single point at its place,
/// not a range of one value).
fn cluster_line(number: usize, c: &Cluster) -> String {
    let p = c.centroid;
    if c.points == 1 {
        return format!(
            "  {number}. 1 point at ({:.4}, {:.4}, {:.4}), belief {:.3}",
            p[0], p[1], p[2], c.max_belief
        );
    }
    format!(
        "  {number}. {} points around ({:.4}, {:.4}, {:.4}), x {:.4}..{:.4}, y {:.4}..{:.4}, z \
         {:.4}..{:.4}, max belief {:.3}",
        c.points,
        p[0],
        p[1],
        p[2],
        c.min[0],
        c.max[0],
        c.min[1],
        c.max[1],
        c.min[2],
        c.max[2],
        c.max_belief
    )
}

fn print_human(
    s: &DetectSummary,
    summary_file: Option<&Path>,
    seconds: f64,
) -> Result<(), CliError> {
    let r = &s.reference;
    match (r.triangles, r.area) {
        (Some(t), Some(area)) => outln!(
            "reference {}: {} points sampled from {} triangles (area {:.4e}, seed {})",
            r.file,
            r.points,
            t,
            area,
            r.seed.unwrap_or(0)
        ),
        _ => outln!("reference {}: {} points with normals", r.file, r.points),
    }
    for sc in &s.scans {
        let weak = match sc.below_min_intensity {
            0 => String::new(),
            n => format!(" ({n} below --min-intensity dropped)"),
        };
        outln!(
            "scan {} ({} frame): {} points{weak}, {} reference points updated (read {:.2} s, \
             detector {:.2} s)",
            sc.file,
            sc.frame,
            sc.points,
            sc.reference_points_updated,
            sc.read_seconds,
            sc.update_seconds
        );
    }
    let b = &s.beliefs;
    outln!(
        "beliefs: {} of {} reference points observed; {} flagged (belief > {}){}",
        b.observed,
        r.points,
        b.flagged,
        b.flag_threshold,
        match b.clusters.len() {
            0 => String::new(),
            1 => " in 1 cluster:".into(),
            n => format!(" in {n} clusters:"),
        }
    );
    for (i, c) in b.clusters.iter().enumerate().take(10) {
        outln!("{}", cluster_line(i + 1, c));
    }
    if b.clusters.len() > 10 {
        outln!("  ... and {} smaller clusters", b.clusters.len() - 10);
    }
    if !s.regions.is_empty() {
        let w = s
            .regions
            .iter()
            .map(|r| r.name.len())
            .max()
            .unwrap_or(6)
            .max(6);
        outln!(
            "  {:<w$}  {:>7}  {:>11}  {:>11}  {:>11}  {:>7}",
            "region",
            "points",
            "anomaly P",
            "max H (nat)",
            "mean belief",
            "flagged"
        );
        for g in &s.regions {
            outln!(
                "  {:<w$}  {:>7}  {:>11.4}  {:>11.4}  {:>11.4}  {:>7}",
                g.name,
                g.points,
                g.anomaly_probability,
                g.max_entropy,
                g.mean_belief,
                g.flagged
            );
        }
    }
    match summary_file {
        Some(p) => outln!("wrote {} and {} in {seconds:.2} s", s.output, show(p)),
        None => outln!("wrote {} in {seconds:.2} s", s.output),
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cluster(points: usize, centroid: [f64; 3], min: [f64; 3], max: [f64; 3]) -> Cluster {
        Cluster {
            points,
            centroid,
            min,
            max,
            max_belief: 0.9641,
        }
    }

    #[test]
    fn a_cluster_of_one_point_is_said_as_one_point_at_its_place() {
        let p = [4.95712, 2.46789, 0.0];
        assert_eq!(
            cluster_line(2, &cluster(1, p, p, p)),
            "  2. 1 point at (4.9571, 2.4679, 0.0000), belief 0.964"
        );
        let five = cluster(
            5,
            [5.0112, 2.4854, 0.0],
            [4.9928, 2.4631, 0.0],
            [5.0363, 2.5173, 0.0],
        );
        assert_eq!(
            cluster_line(1, &five),
            "  1. 5 points around (5.0112, 2.4854, 0.0000), x 4.9928..5.0363, y 2.4631..2.5173, \
             z 0.0000..0.0000, max belief 0.964"
        );
    }
}
