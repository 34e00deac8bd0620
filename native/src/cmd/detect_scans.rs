//! `ergoscan detect`'s scans: each `--scan` file folded into the detector, in the order given.
//!
//! - PLY, PCD and manifests are read whole (the core parses their bytes) and folded with
//!   `Detector::update`.
//! - LAS/LAZ files and the scans of E57 files stream: the file is read `--chunk` points at a
//!   time and each chunk is pushed into a `ScanFold`, so memory holds the reference, the beliefs
//!   and one chunk (plus, in the `scan` neighbourhood, every point's position: see
//!   `ergoscan_core::detector::ScanFold`). An E57 file gives one scan per station (all, or those
//!   `--e57-scan` picks), each moved to the model's frame by its pose, its noise (`--sigma`, in
//!   the scanner's frame) turned with it.
//!
//! A progress bar on stderr (only on a terminal) counts the points read, with points per second.

use std::fs::File;
use std::io::{BufReader, IsTerminal};
use std::path::Path;
use std::time::{Duration, Instant};

use ergoscan_core::detector::{Detector, Scan, UpdateReport};
use ergoscan_core::io::{self, IoError, e57::E57File, las::LasChunks};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use super::error::CliError;

/// A shared sensor covariance (3×3), as `--sigma` gives it.
pub type Covariance = [[f64; 3]; 3];

/// What one folded scan did, for the summary.
pub struct Folded {
    /// The file, and for an E57 scan which one (`tank.e57 scan 1 "east"`).
    pub file: String,
    /// `world` (points in the model's frame), `sensor` (moved by a manifest's or E57 pose).
    pub frame: String,
    pub points: usize,
    pub report: UpdateReport,
    pub read_seconds: f64,
    pub update_seconds: f64,
    /// Points dropped for an intensity below `--min-intensity`.
    pub below_min_intensity: u64,
}

/// How scans are read.
pub struct ScanOptions<'a> {
    pub sigma: Option<Covariance>,
    /// Points per chunk of a streamed scan.
    pub chunk: usize,
    /// E57 scans to fold (index or name); empty: all, in file order.
    pub e57_scans: &'a [String],
    /// `--min-intensity`: keep LAS/LAZ/E57 points whose intensity is at least this fraction of
    /// the file's range.
    pub min_intensity: Option<f64>,
    /// Show a progress bar (stderr is a terminal and no `--json`).
    pub progress: bool,
}

fn show(p: &Path) -> String {
    p.display().to_string()
}

fn io_err(e: IoError) -> CliError {
    CliError::new(e.to_string())
}

fn open(path: &Path) -> Result<BufReader<File>, CliError> {
    File::open(path)
        .map(|f| BufReader::with_capacity(1 << 20, f))
        .map_err(|e| CliError::new(format!("{}: cannot read: {e}", show(path))))
}

/// Folds every scan of one `--scan` file; returns one [`Folded`] per scan folded.
pub fn fold_file(
    detector: &mut Detector,
    path: &Path,
    opts: &ScanOptions,
) -> Result<Vec<Folded>, CliError> {
    let name = show(path);
    if io::e57::is_e57(&name) {
        return fold_e57(detector, path, opts);
    }
    if io::las::is_las(&name) {
        let sigma = need_sigma(&name, opts.sigma)?;
        let t0 = Instant::now();
        let mut chunks = LasChunks::new(open(path)?, &name).map_err(io_err)?;
        if let Some(f) = opts.min_intensity {
            chunks.keep_intensity_at_least(f);
        }
        let bar = progress(opts.progress, chunks.len(), &name);
        let mut reader = |buf: &mut Vec<[f64; 3]>| chunks.next_chunk(opts.chunk, buf);
        let folded = fold_chunks(detector, &name, "world", sigma, &mut reader, &bar, t0);
        let (dropped, usable) = (chunks.dropped(), chunks.position());
        let mut folded = all_weak(folded, &name, opts.min_intensity, dropped, usable)?;
        folded.below_min_intensity = dropped;
        return Ok(vec![folded]);
    }
    if opts.min_intensity.is_some() {
        return Err(CliError::new(format!(
            "{name}: --min-intensity reads the intensity of LAS, LAZ and E57 scans; this scan is \
             not one"
        )));
    }
    fold_whole(detector, path, opts.sigma).map(|f| vec![f])
}

/// A fold that failed with every point read dropped by `--min-intensity` (`dropped` of them)
/// fails saying so, rather than only that the scan has no points.
fn all_weak(
    folded: Result<Folded, CliError>,
    file: &str,
    min_intensity: Option<f64>,
    dropped: u64,
    usable: u64,
) -> Result<Folded, CliError> {
    match (folded, min_intensity) {
        (Err(_), Some(min)) if dropped > 0 && dropped == usable => Err(CliError::new(format!(
            "{file}: every point ({dropped}) is below --min-intensity {min}: the file's \
             intensities are lower than that fraction of their range (or it records none: all 0)"
        ))),
        (folded, _) => folded,
    }
}

fn need_sigma(name: &str, sigma: Option<Covariance>) -> Result<Covariance, CliError> {
    sigma.ok_or_else(|| {
        CliError::new(format!(
            "{name}: the scan has no covariance: give --sigma VX,VY,VZ (LAS, LAZ and E57 scans \
             carry none)"
        ))
    })
}

fn progress(show_bar: bool, total: u64, name: &str) -> ProgressBar {
    // Small scans finish before a bar would be read.
    if !show_bar || total < 2_000_000 {
        // hidden, but it knows the scan's size (the fold reserves it)
        return ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::hidden());
    }
    let bar = ProgressBar::new(total);
    if let Ok(style) = ProgressStyle::with_template(
        "{prefix} [{elapsed_precise}] {wide_bar} {human_pos}/{human_len} points \
         ({per_sec}, eta {eta}) {msg}",
    ) {
        bar.set_style(style);
    }
    bar.set_prefix(format!("detect {name}"));
    bar
}

/// Fills the buffer with the next chunk of a scan; `false` at its end.
type NextChunk<'a> = dyn FnMut(&mut Vec<[f64; 3]>) -> Result<bool, IoError> + 'a;

/// Pushes the chunks `next` gives into a fold of `detector` and finishes it.
fn fold_chunks(
    detector: &mut Detector,
    file: &str,
    frame: &str,
    covariance: Covariance,
    next: &mut NextChunk,
    bar: &ProgressBar,
    started: Instant,
) -> Result<Folded, CliError> {
    let detector_err =
        |e: ergoscan_core::detector::DetectorError| CliError::new(format!("{file}: {e}"));
    let mut fold = detector.fold(covariance).map_err(detector_err)?;
    if let Some(points) = bar.length() {
        fold.reserve(usize::try_from(points).unwrap_or(usize::MAX));
    }
    let mut buf = Vec::new();
    let mut reading = Duration::ZERO;
    loop {
        let t = Instant::now();
        let more = next(&mut buf).map_err(io_err)?;
        reading += t.elapsed();
        if !more {
            break;
        }
        fold.push(&buf).map_err(detector_err)?;
        bar.inc(buf.len() as u64);
    }
    let points = fold.len();
    drop(buf);
    bar.set_message("detector");
    let report = fold.finish().map_err(detector_err)?;
    bar.finish_and_clear();
    let total = started.elapsed();
    Ok(Folded {
        file: file.to_owned(),
        frame: frame.to_owned(),
        points,
        report,
        read_seconds: reading.as_secs_f64(),
        update_seconds: (total - reading).as_secs_f64(),
        below_min_intensity: 0,
    })
}

/// Every scan of an E57 file (or those picked), in order, each with its pose.
fn fold_e57(
    detector: &mut Detector,
    path: &Path,
    opts: &ScanOptions,
) -> Result<Vec<Folded>, CliError> {
    let name = show(path);
    let sigma = need_sigma(&name, opts.sigma)?;
    let mut file = E57File::new(open(path)?, &name).map_err(io_err)?;
    let picks = file.select(opts.e57_scans).map_err(io_err)?;
    let mut out = Vec::with_capacity(picks.len());
    for i in picks {
        let t0 = Instant::now();
        let scan = file.scans()[i].clone();
        let label = format!("{name} {}", scan.label());
        let covariance = scan.world_covariance(&sigma);
        let mut chunks = file.chunks(i).map_err(io_err)?;
        if let Some(f) = opts.min_intensity {
            chunks.keep_intensity_at_least(f).map_err(io_err)?;
        }
        let bar = progress(opts.progress, scan.records, &label);
        let mut reader = |buf: &mut Vec<[f64; 3]>| chunks.next_chunk(opts.chunk, buf);
        let folded = fold_chunks(
            detector,
            &label,
            "sensor",
            covariance,
            &mut reader,
            &bar,
            t0,
        );
        let (dropped, usable) = (chunks.dropped(), chunks.position() - chunks.skipped());
        let mut folded = all_weak(folded, &label, opts.min_intensity, dropped, usable)?;
        folded.below_min_intensity = dropped;
        out.push(folded);
    }
    Ok(out)
}

/// A PLY, PCD or manifest scan, read whole.
fn fold_whole(
    detector: &mut Detector,
    path: &Path,
    sigma: Option<Covariance>,
) -> Result<Folded, CliError> {
    let t0 = Instant::now();
    let (scan, frame) = read_scan(path, sigma)?;
    let t1 = Instant::now();
    let points = scan.points.len();
    let report = detector
        .update_owned(scan)
        .map_err(|e| CliError::new(format!("{}: {e}", show(path))))?;
    let t2 = Instant::now();
    Ok(Folded {
        file: show(path),
        frame,
        points,
        report,
        read_seconds: (t1 - t0).as_secs_f64(),
        update_seconds: (t2 - t1).as_secs_f64(),
        below_min_intensity: 0,
    })
}

/// Reads one scan (a cloud or a manifest and its cloud, next to it) into a world-frame scan.
fn read_scan(path: &Path, sigma: Option<Covariance>) -> Result<(Scan, String), CliError> {
    let name = show(path);
    let bytes =
        std::fs::read(path).map_err(|e| CliError::new(format!("{name}: cannot read: {e}")))?;
    let dir = path.parent().unwrap_or_else(|| Path::new(""));
    let input = io::inputs::read_scan(&bytes, &name, sigma, |points| {
        let p = dir.join(points);
        let shown = show(&p);
        std::fs::read(&p)
            .map(|b| (shown.clone(), b))
            .map_err(|e| format!("cannot read {shown}: {e}"))
    })
    .map_err(io_err)?;
    Ok((input.scan, input.frame.into()))
}

/// Whether stderr can show a bar.
pub fn stderr_is_terminal() -> bool {
    std::io::stderr().is_terminal()
}
