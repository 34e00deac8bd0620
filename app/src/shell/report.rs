//! What a run reports: the state as JSON on exit (`--report FILE`, for tests and tools), and the
//! benchmark's lines.

use serde::Serialize;

use super::frames::percentile;
use crate::state::{AppState, Content, Orbit};
use crate::ui::FrameStatus;

#[derive(Debug, Serialize)]
pub struct OrbitReport {
    pub target: [f64; 3],
    pub distance: f64,
    pub azimuth_deg: f64,
    pub elevation_deg: f64,
}

impl From<&Orbit> for OrbitReport {
    fn from(o: &Orbit) -> Self {
        Self {
            target: o.target,
            distance: o.distance,
            azimuth_deg: o.azimuth.to_degrees(),
            elevation_deg: o.elevation.to_degrees(),
        }
    }
}

/// The app's state on exit.
#[derive(Debug, Serialize)]
pub struct Report {
    pub source: Option<String>,
    pub kind: &'static str,
    pub step: usize,
    pub steps: usize,
    pub finished: bool,
    pub playing: bool,
    /// The route so far (episodes).
    pub path: Vec<usize>,
    pub bce_all: Vec<f64>,
    /// The framed default camera, and the orbit the user moved to (`None`: still framed).
    pub framed: Option<OrbitReport>,
    pub orbit: Option<OrbitReport>,
    pub layers: String,
    pub panels: bool,
    pub error: Option<String>,
    pub backend: String,
    pub adapter: String,
    pub points_drawn: u64,
    /// Seconds from start to the first frame with content.
    pub first_frame_s: Option<f64>,
}

impl Report {
    pub fn of(state: &AppState, status: &FrameStatus, first_frame_s: Option<f64>) -> Self {
        let (steps, finished) = state.steps();
        let (kind, path, bce_all) = match &state.content {
            Content::Empty => ("empty", vec![], vec![]),
            Content::Starting { .. } => ("starting", vec![], vec![]),
            Content::Episode(e) => (
                if e.live.is_some() { "live" } else { "episode" },
                e.episode.steps.iter().map(|s| s.region).collect(),
                e.episode.steps.iter().map(|s| s.bce_all).collect(),
            ),
            Content::Beliefs(_) => ("beliefs", vec![], vec![]),
            Content::DetectStarting { .. } => ("detecting", vec![], vec![]),
            Content::Detection(_) => ("detection", vec![], vec![]),
        };
        Self {
            source: state.content.source().map(str::to_string),
            kind,
            step: state.timeline.step,
            steps,
            finished,
            playing: state.timeline.playing,
            path,
            bce_all,
            framed: state
                .framed
                .as_ref()
                .map(|c| OrbitReport::from(&Orbit::from_camera(c))),
            orbit: state.orbit.as_ref().map(OrbitReport::from),
            layers: format!("{:?}", state.layers),
            panels: state.panels,
            error: state.error.clone(),
            backend: status.backend.clone(),
            adapter: status.adapter.clone(),
            points_drawn: status.points_drawn,
            first_frame_s,
        }
    }

    pub fn to_json(&self) -> Vec<u8> {
        serde_json::to_vec_pretty(self).unwrap_or_default()
    }
}

/// Writes `bytes` to `path` through a temporary file in the same folder, renamed into place.
#[cfg(not(target_arch = "wasm32"))]
pub fn write_atomic(path: &str, bytes: &[u8]) -> std::io::Result<()> {
    use std::io::Write;
    let p = std::path::Path::new(path);
    let dir = p
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(std::path::Path::new("."));
    std::fs::create_dir_all(dir)?;
    let name = p
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
    }
    std::fs::rename(&tmp, p).inspect_err(|_| {
        let _ = std::fs::remove_file(&tmp);
    })
}

#[cfg(target_arch = "wasm32")]
pub fn write_atomic(_path: &str, _bytes: &[u8]) -> std::io::Result<()> {
    Ok(())
}

/// The benchmark's report: the moving frames first (`median X ms, p95 Y ms`), then at rest.
pub fn bench_lines(
    moving: &[f64],
    rest: &[f64],
    status: &FrameStatus,
    budget: Option<u64>,
    size: [u32; 2],
) -> String {
    format!(
        "median {:.1} ms, p95 {:.1} ms ({} frames orbiting, {} of {} points with a budget of {}, view {}x{}, {} on {})\n\
         at rest: median {:.1} ms, p95 {:.1} ms ({} frames, all {} points)",
        percentile(moving, 0.5),
        percentile(moving, 0.95),
        moving.len(),
        status.points_drawn.min(budget.unwrap_or(u64::MAX)),
        status.points_total,
        budget.map_or("none".into(), |b| b.to_string()),
        size[0],
        size[1],
        status.backend,
        status.adapter,
        percentile(rest, 0.5),
        percentile(rest, 0.95),
        rest.len(),
        status.points_total,
    )
}
