//! The detector in the app: a reference model and its scans, folded scan by scan off the frame
//! loop (a worker thread natively; on the web one stage between frames), each scan's beliefs kept
//! so the timeline scrubs through them. The same core calls as `ergoscan detect` (reading through
//! `ergoscan_core::io::inputs`, then `Detector::update` per scan in the order given), so the
//! beliefs saved are the PLY that `detect` writes for the same files and settings.

use std::sync::Arc;

use ergoscan_core::detector::region::point_entropy;
use ergoscan_core::detector::{Detector, ReferenceIndex};
use ergoscan_core::io::inputs::{self, ScanInput};
use ergoscan_core::io::summary::ReferenceSummary;
use ergoscan_core::io::{BeliefCloud, PlyEncoding, diagonal_covariance, write_belief_ply};
use ergoscan_core::render::simulation::reference_point_size;
use ergoscan_core::render::{PointLayer, PointSize, SCAN_GREY, Scene, stable_order};

use crate::error::AppError;
use crate::options::{DetectSettings, NamedBytes};

/// Scan points kept for drawing each scan (a stable subsample of bigger scans).
pub const SCAN_DISPLAY_POINTS: usize = 200_000;

/// What the detector has produced since it was last asked.
pub enum DetectUpdate {
    /// The reference, sampled and indexed, with its prior beliefs.
    Reference {
        index: Arc<ReferenceIndex>,
        summary: ReferenceSummary,
        priors: Vec<f64>,
    },
    /// One scan folded in: the beliefs after it.
    Scan(Box<ScanDone>),
    Finished,
    Failed(String),
}

/// One scan folded into the beliefs.
pub struct ScanDone {
    pub name: String,
    /// `world` or `sensor` (a manifest's points, moved by its pose).
    pub frame: &'static str,
    pub points: usize,
    pub updated: usize,
    pub seconds: f64,
    pub beliefs: Vec<f64>,
    /// The scan's points in the model's frame, subsampled to [`SCAN_DISPLAY_POINTS`].
    pub display: Vec<[f64; 3]>,
}

/// The files of one detection: the reference, the scans in order, and the files manifests name.
#[derive(Clone, Debug)]
pub struct DetectFiles {
    pub reference: NamedBytes,
    pub scans: Vec<NamedBytes>,
    /// Point clouds that a manifest among `scans` names (looked up by file name).
    pub clouds: Vec<NamedBytes>,
}

/// The last path component of a name (`dir/a.ply` → `a.ply`).
fn base(name: &str) -> &str {
    name.rsplit(['/', '\\']).next().unwrap_or(name)
}

/// The work of a detection, stage by stage: the reference, then each scan.
struct Job {
    files: DetectFiles,
    settings: DetectSettings,
    detector: Option<Detector>,
    next_scan: usize,
}

impl Job {
    /// Runs the next stage (`None`: every stage is done).
    fn next(&mut self) -> Option<DetectUpdate> {
        let Some(detector) = self.detector.as_mut() else {
            return Some(self.reference());
        };
        let file = self.files.scans.get(self.next_scan)?;
        self.next_scan += 1;
        let start = web_time::Instant::now();
        let sigma = match self.settings.sigma.map(diagonal_covariance).transpose() {
            Ok(s) => s,
            Err(e) => return Some(DetectUpdate::Failed(format!("sigma: {e}"))),
        };
        let clouds = &self.files.clouds;
        let read = inputs::read_scan(&file.bytes, &file.name, sigma, |points| {
            clouds
                .iter()
                .find(|c| base(&c.name) == base(points))
                .map(|c| (c.name.clone(), c.bytes.clone()))
                .ok_or_else(|| format!("{points} was not opened with it (drop both together)"))
        });
        let ScanInput { scan, frame } = match read {
            Ok(s) => s,
            Err(e) => return Some(DetectUpdate::Failed(e.to_string())),
        };
        let report = match detector.update(&scan) {
            Ok(r) => r,
            Err(e) => return Some(DetectUpdate::Failed(format!("{}: {e}", file.name))),
        };
        let display = if scan.points.len() > SCAN_DISPLAY_POINTS {
            stable_order(scan.points.len())
                .into_iter()
                .take(SCAN_DISPLAY_POINTS)
                .map(|i| scan.points[i])
                .collect()
        } else {
            scan.points.clone()
        };
        Some(DetectUpdate::Scan(Box::new(ScanDone {
            name: file.name.clone(),
            frame,
            points: scan.points.len(),
            updated: report.updated.len(),
            seconds: start.elapsed().as_secs_f64(),
            beliefs: detector.beliefs().to_vec(),
            display,
        })))
    }

    fn reference(&mut self) -> DetectUpdate {
        match self.try_reference() {
            Ok(u) => u,
            Err(e) => {
                self.next_scan = usize::MAX;
                DetectUpdate::Failed(e.to_string())
            }
        }
    }

    fn try_reference(&mut self) -> Result<DetectUpdate, AppError> {
        let r = &self.files.reference;
        let s = &self.settings;
        let (model, summary) = inputs::read_reference(&r.bytes, &r.name, s.points, s.seed)
            .map_err(|e| AppError::Usage(e.to_string()))?;
        let index = Arc::new(ReferenceIndex::new(model).map_err(|e| AppError::file(&r.name, e))?);
        let detector = Detector::with_prior(Arc::clone(&index), s.prior, s.params)
            .map_err(|e| AppError::file(&r.name, e))?;
        let priors = detector.beliefs().to_vec();
        self.detector = Some(detector);
        Ok(DetectUpdate::Reference {
            index,
            summary,
            priors,
        })
    }
}

/// A running (or finished) detection.
pub struct DetectRun {
    pub scans: usize,
    inner: Inner,
    finished: bool,
}

#[cfg(not(target_arch = "wasm32"))]
type Inner = std::sync::mpsc::Receiver<DetectUpdate>;

/// On the web: the job itself, one stage per poll.
#[cfg(target_arch = "wasm32")]
type Inner = Option<Box<Job>>;

impl DetectRun {
    pub fn start(files: DetectFiles, settings: DetectSettings) -> Result<Self, AppError> {
        settings.check()?;
        let scans = files.scans.len();
        let job = Job {
            files,
            settings,
            detector: None,
            next_scan: 0,
        };
        #[cfg(not(target_arch = "wasm32"))]
        let inner = {
            let (tx, rx) = std::sync::mpsc::channel();
            std::thread::Builder::new()
                .name("ergoscan-detect".into())
                .spawn(move || {
                    let mut job = job;
                    while let Some(u) = job.next() {
                        let failed = matches!(u, DetectUpdate::Failed(_));
                        if tx.send(u).is_err() || failed {
                            return;
                        }
                    }
                    let _ = tx.send(DetectUpdate::Finished);
                })
                .map_err(|e| AppError::Usage(format!("cannot start a thread: {e}")))?;
            rx
        };
        #[cfg(target_arch = "wasm32")]
        let inner = Some(Box::new(job));
        Ok(Self {
            scans,
            inner,
            finished: false,
        })
    }

    pub fn is_finished(&self) -> bool {
        self.finished
    }

    /// The updates ready now (never waits natively; on the web, runs one stage).
    pub fn poll(&mut self) -> Vec<DetectUpdate> {
        let mut out = Vec::new();
        #[cfg(not(target_arch = "wasm32"))]
        while let Ok(u) = self.inner.try_recv() {
            out.push(u);
        }
        #[cfg(target_arch = "wasm32")]
        if let Some(job) = self.inner.as_mut() {
            match job.next() {
                Some(u) => {
                    if matches!(u, DetectUpdate::Failed(_)) {
                        self.inner = None;
                    }
                    out.push(u);
                }
                None => {
                    self.inner = None;
                    out.push(DetectUpdate::Finished);
                }
            }
        }
        if out
            .iter()
            .any(|u| matches!(u, DetectUpdate::Finished | DetectUpdate::Failed(_)))
        {
            self.finished = true;
        }
        out
    }
}

/// A row of the detection panel: one scan folded in.
#[derive(Clone, Debug, PartialEq)]
pub struct ScanRow {
    pub name: String,
    pub frame: &'static str,
    pub points: usize,
    pub updated: usize,
    pub seconds: f64,
}

/// A detection on the timeline: step 0 is the priors, step `k` the beliefs after scan `k`.
pub struct DetectionContent {
    pub source: String,
    pub summary: ReferenceSummary,
    pub index: Arc<ReferenceIndex>,
    /// Beliefs after each step (`history[0]`: the priors).
    pub history: Vec<Vec<f64>>,
    pub scans: Vec<ScanRow>,
    displays: Vec<Vec<[f64; 3]>>,
    pub run: Option<DetectRun>,
    pub point_size: PointSize,
}

impl DetectionContent {
    pub fn new(
        source: String,
        index: Arc<ReferenceIndex>,
        summary: ReferenceSummary,
        priors: Vec<f64>,
        run: Option<DetectRun>,
    ) -> Self {
        let point_size = reference_point_size(&index);
        Self {
            source,
            summary,
            index,
            history: vec![priors],
            scans: Vec::new(),
            displays: Vec::new(),
            run,
            point_size,
        }
    }

    pub fn push(&mut self, done: ScanDone) {
        self.scans.push(ScanRow {
            name: done.name,
            frame: done.frame,
            points: done.points,
            updated: done.updated,
            seconds: done.seconds,
        });
        self.history.push(done.beliefs);
        self.displays.push(done.display);
    }

    /// Steps on the timeline now.
    pub fn available(&self) -> usize {
        self.history.len()
    }

    /// Scans still to fold (0 once finished).
    pub fn scans_total(&self) -> usize {
        self.run
            .as_ref()
            .map_or(self.scans.len(), |r| r.scans.max(self.scans.len()))
    }

    pub fn finished(&self) -> bool {
        self.run.as_ref().is_none_or(DetectRun::is_finished)
    }

    /// The beliefs after `step` (clamped).
    pub fn beliefs(&self, step: usize) -> &[f64] {
        &self.history[step.min(self.history.len() - 1)]
    }

    /// The scene of `step`: the reference coloured by its beliefs, the scan of that step in grey.
    pub fn scene(&self, step: usize) -> Scene {
        let step = step.min(self.history.len() - 1);
        let model = self.index.model();
        let mut scene = Scene {
            points: vec![
                PointLayer::beliefs(
                    "beliefs",
                    model.points.clone(),
                    self.history[step].clone(),
                    self.point_size,
                )
                .with_normals(model.normals.clone()),
            ],
            ..Default::default()
        };
        let name = base(&self.source).to_string();
        scene.title = Some(match step {
            0 => format!("{name}\npriors, {} scans to fold", self.scans_total()),
            k => format!(
                "{name}\nafter scan {k} of {}: {}",
                self.scans_total(),
                base(&self.scans[k - 1].name)
            ),
        });
        if step > 0 && !self.displays[step - 1].is_empty() {
            let size = match self.point_size {
                PointSize::World(r) => PointSize::World(r * 0.8),
                p => p,
            };
            scene.points.push(PointLayer::solid(
                "latest scan",
                self.displays[step - 1].clone(),
                SCAN_GREY,
                size,
            ));
        }
        scene
    }

    /// The belief PLY of `step`, as `ergoscan detect --out` writes it (binary little endian).
    pub fn belief_ply(&self, step: usize) -> Vec<u8> {
        let model = self.index.model();
        let beliefs = self.beliefs(step).to_vec();
        let entropies = beliefs.iter().map(|&b| point_entropy(b)).collect();
        write_belief_ply(
            &BeliefCloud {
                points: model.points.clone(),
                normals: model.normals.clone(),
                beliefs,
                entropies,
            },
            PlyEncoding::BinaryLittleEndian,
        )
    }
}
