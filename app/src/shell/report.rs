//! What a run reports: the state as JSON on exit (`--report FILE`, for tests and tools), the
//! benchmark's lines, and the digest of an episode's steps (the web page's `data-digest`).

use ergoscan_core::sim::episode::EpisodeStep;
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

/// FNV-1a (64 bits) of `bytes`, continuing from `hash` (start from [`FNV_OFFSET`]).
pub fn fnv1a(mut hash: u64, bytes: &[u8]) -> u64 {
    for &b in bytes {
        hash = (hash ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
    }
    hash
}

/// FNV-1a's starting value.
pub const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;

/// The digest of an episode's steps: FNV-1a over their JSON lines as `ergoscan simulate --record`
/// writes them (each line with its `\n`, the header excluded), and their BCEs, kept up to date as
/// a live run adds steps (each step is hashed once). Equal digests mean equal scans, beliefs,
/// chains, plans and scores, bit for bit.
#[derive(Debug)]
pub struct StepDigest {
    source: String,
    steps: usize,
    hash: u64,
    bce: Vec<String>,
}

impl Default for StepDigest {
    fn default() -> Self {
        Self {
            source: String::new(),
            steps: 0,
            hash: FNV_OFFSET,
            bce: Vec::new(),
        }
    }
}

impl StepDigest {
    /// Takes in the steps of the episode from `source` not hashed yet (starting over for another
    /// episode); whether anything changed.
    pub fn update(&mut self, source: &str, steps: &[EpisodeStep]) -> bool {
        if source != self.source || steps.len() < self.steps {
            *self = Self {
                source: source.to_string(),
                ..Self::default()
            };
        }
        let fresh = &steps[self.steps..];
        for s in fresh {
            let mut line = serde_json::to_vec(s).unwrap_or_default();
            line.push(b'\n');
            self.hash = fnv1a(self.hash, &line);
            // `{}` of an f64 is its shortest round-trip form, as in the JSON.
            self.bce.push(format!("{}", s.bce_all));
        }
        self.steps = steps.len();
        !fresh.is_empty()
    }

    /// The steps hashed.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// The digest as 16 hex digits.
    pub fn hex(&self) -> String {
        format!("{:016x}", self.hash)
    }

    /// Every step's `bce_all`, comma-separated.
    pub fn bce(&self) -> String {
        self.bce.join(",")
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

#[cfg(test)]
mod tests {
    use super::*;
    use ergoscan_core::sim::episode;
    use ergoscan_core::sim::{PolicySpec, Scenario, scenario::builtin};

    #[test]
    fn the_digest_is_fnv_of_the_recorded_lines_and_follows_a_growing_episode() {
        assert_eq!(fnv1a(FNV_OFFSET, b""), FNV_OFFSET);
        // The published test vector: FNV-1a 64 of "a".
        assert_eq!(fnv1a(FNV_OFFSET, b"a"), 0xaf63_dc4c_8601_ec8c);
        let file = builtin("paper-tank").unwrap();
        let scenario = Scenario::build(&file, "paper-tank", None).unwrap();
        let ep = episode::record(&scenario, &PolicySpec::Random, 1, 0, 3).unwrap();
        let bytes = episode::to_bytes(&ep);
        let header_end = bytes.iter().position(|&b| b == b'\n').unwrap() + 1;
        let want = fnv1a(FNV_OFFSET, &bytes[header_end..]);
        let mut d = StepDigest::default();
        // Step by step, as a live run grows.
        for k in 0..=ep.steps.len() {
            assert_eq!(d.update("live", &ep.steps[..k]), k > 0);
            assert_eq!(d.steps(), k);
        }
        assert!(!d.update("live", &ep.steps));
        assert_eq!(d.hex(), format!("{want:016x}"));
        let bce: Vec<f64> = d.bce().split(',').map(|v| v.parse().unwrap()).collect();
        let recorded: Vec<f64> = ep.steps.iter().map(|s| s.bce_all).collect();
        assert_eq!(bce, recorded);
        // Another episode (or a restarted run) starts over.
        assert!(d.update("other", &ep.steps[..1]));
        assert_eq!(d.steps(), 1);
        assert_ne!(d.hex(), format!("{want:016x}"));
        assert!(!d.update("other", &ep.steps[..0]));
        assert_eq!(d.steps(), 0);
        assert_eq!(d.hex(), format!("{FNV_OFFSET:016x}"));
        assert_eq!(d.bce(), "");
    }
}
