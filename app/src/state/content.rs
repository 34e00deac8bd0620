//! What is open: an episode (recorded, or growing from a live run) or a belief cloud, and what the
//! panels read from it (regions, the chain, the BCE curves, a picked point).

use std::sync::Arc;

use ergoscan_core::detector::{ReferenceIndex, ReferenceModel};
use ergoscan_core::render::inputs::{BeliefInputs, Named, belief_scene};
use ergoscan_core::render::simulation::{episode_scene, reference_point_size};
use ergoscan_core::render::{PointColour, PointSize, Scene};
use ergoscan_core::sim::Scenario;
use ergoscan_core::sim::episode::Episode;

use super::layers::entropy;
use super::live::LiveRun;
use crate::error::AppError;
use crate::options::NamedBytes;

/// An episode on the timeline.
pub struct EpisodeContent {
    pub episode: Episode,
    /// Where it came from (a file name, or `builtin:paper-tank` for a live run).
    pub source: String,
    /// The live run filling it (`None`: recorded).
    pub live: Option<LiveRun>,
    /// The scenario of a live run (to run again with other settings).
    pub scenario: Option<Arc<Scenario>>,
    pub point_size: PointSize,
    /// Every true anomaly point of the trial (the "reveal truth" layer).
    pub truth_points: Vec<[f64; 3]>,
}

/// A belief cloud (the output of `ergoscan detect`), with its optional graph and regions.
pub struct BeliefsContent {
    pub source: String,
    pub scene: Scene,
    pub beliefs: Vec<f64>,
}

/// What the viewer shows.
#[derive(Default)]
pub enum Content {
    #[default]
    Empty,
    /// A live run whose first step has not arrived yet.
    Starting {
        source: String,
        live: LiveRun,
        scenario: Arc<Scenario>,
    },
    Episode(Box<EpisodeContent>),
    Beliefs(Box<BeliefsContent>),
    /// The detector reading its reference before the first step.
    DetectStarting {
        source: String,
        run: super::detect::DetectRun,
    },
    /// The detector's beliefs, scan by scan.
    Detection(Box<super::detect::DetectionContent>),
}

/// One row of the regions panel.
#[derive(Clone, Debug, PartialEq)]
pub struct RegionRow {
    pub name: String,
    pub visits: usize,
    pub probability: f64,
    pub max_entropy: f64,
    /// The planner's target weight at this step (planners only).
    pub target_w: Option<f64>,
    /// Whether the region is anomalous (known for simulations).
    pub truth: Option<bool>,
}

/// The chain the planner designed at a step.
#[derive(Clone, Debug, PartialEq)]
pub struct ChainInfo {
    pub policy: String,
    pub slem: Option<f64>,
    /// Rows: `p[i][j]` = from `j` to `i`.
    pub p: Option<Vec<Vec<f64>>>,
    pub sequence: Vec<usize>,
    pub replanned: bool,
}

/// A picked reference point.
#[derive(Clone, Debug, PartialEq)]
pub struct PointInfo {
    pub index: usize,
    pub position: [f64; 3],
    pub belief: f64,
    pub entropy: f64,
    pub region: Option<String>,
}

impl EpisodeContent {
    /// An episode to show: the point size is the one `ergoscan render --episode` chooses.
    pub fn new(
        episode: Episode,
        source: String,
        live: Option<LiveRun>,
        scenario: Option<Arc<Scenario>>,
    ) -> Result<Self, AppError> {
        let sc = &episode.header.scenario;
        let point_size = match &scenario {
            Some(s) => reference_point_size(&s.index),
            None => {
                let index = ReferenceIndex::new(ReferenceModel {
                    points: sc.points.clone(),
                    normals: sc.normals.clone(),
                })
                .map_err(|e| AppError::file(&source, format!("reference points: {e}")))?;
                reference_point_size(&index)
            }
        };
        let truth_points = episode
            .header
            .truth
            .anomaly_points
            .iter()
            .flatten()
            .copied()
            .collect();
        Ok(Self {
            episode,
            source,
            live,
            scenario,
            point_size,
            truth_points,
        })
    }

    pub fn available(&self) -> usize {
        self.episode.steps.len()
    }

    /// Whether no more steps will come.
    pub fn finished(&self) -> bool {
        self.live.as_ref().is_none_or(LiveRun::is_finished)
    }

    /// The scene of `step`, as `ergoscan render --episode FILE --step N` draws it.
    pub fn scene(&self, step: usize) -> Result<Scene, AppError> {
        episode_scene(&self.episode, step, Some(self.point_size))
            .map_err(|e| AppError::file(&self.source, e))
    }

    /// Region rows after `step`.
    pub fn region_rows(&self, step: usize) -> Vec<RegionRow> {
        let h = &self.episode.header;
        let Some(s) = self.episode.steps.get(step) else {
            return Vec::new();
        };
        let mut visits = vec![0usize; h.scenario.regions.len()];
        for st in &self.episode.steps[..=step] {
            if let Some(v) = visits.get_mut(st.region) {
                *v += 1;
            }
        }
        let w = s.plan.as_ref().map(|p| &p.target_w);
        h.scenario
            .regions
            .iter()
            .enumerate()
            .map(|(r, region)| RegionRow {
                name: region.name.clone(),
                visits: visits[r],
                probability: s.region_probability.get(r).copied().unwrap_or(f64::NAN),
                max_entropy: s.region_entropy.get(r).copied().unwrap_or(f64::NAN),
                target_w: w.and_then(|w| w.get(r).copied()),
                truth: h.truth.anomalous.get(r).copied(),
            })
            .collect()
    }

    /// The chain and plan decided after `step` (or the latest one before it, for a plan that is
    /// being followed).
    pub fn chain(&self, step: usize) -> Option<ChainInfo> {
        let s = self.episode.steps.get(step)?;
        let plan = s.plan.as_ref();
        Some(ChainInfo {
            policy: self.episode.header.policy.clone(),
            slem: plan.and_then(|p| p.slem),
            p: plan.and_then(|p| p.chain_p.clone()),
            sequence: plan
                .map(|p| p.sequence.clone())
                .or_else(|| s.next.map(|n| vec![s.region, n]))
                .unwrap_or_default(),
            replanned: plan.is_some_and(|p| p.replanned),
        })
    }

    /// BCE after each step so far: (all regions, anomalous regions).
    pub fn bce(&self) -> (Vec<f64>, Vec<Option<f64>>) {
        let s = &self.episode.steps;
        (
            s.iter().map(|s| s.bce_all).collect(),
            s.iter().map(|s| s.bce_anomalous).collect(),
        )
    }

    /// The reference point `index` after `step`.
    pub fn point(&self, index: usize, step: usize) -> Option<PointInfo> {
        let sc = &self.episode.header.scenario;
        let position = *sc.points.get(index)?;
        let mut belief = *self.episode.header.initial_beliefs.get(index)?;
        for s in self.episode.steps.iter().take(step + 1) {
            if let Ok(k) = s.changed.indices.binary_search(&index) {
                belief = s.changed.values[k];
            }
        }
        let region = sc
            .regions
            .iter()
            .find(|r| r.members.binary_search(&index).is_ok() || r.members.contains(&index))
            .map(|r| r.name.clone());
        Some(PointInfo {
            index,
            position,
            belief,
            entropy: entropy(belief),
            region,
        })
    }
}

impl BeliefsContent {
    /// A belief PLY with its optional graph and region file.
    pub fn open(
        beliefs: &NamedBytes,
        graph: Option<&NamedBytes>,
        regions: Option<&NamedBytes>,
        image_height: u32,
    ) -> Result<Self, AppError> {
        let text = |f: &NamedBytes| {
            String::from_utf8(f.bytes.clone())
                .map_err(|_| AppError::file(&f.name, "not UTF-8 text"))
        };
        let graph_text = graph.map(text).transpose()?;
        let regions_text = regions.map(text).transpose()?;
        let inputs = BeliefInputs {
            beliefs: Named {
                name: &beliefs.name,
                data: &beliefs.bytes[..],
            },
            scan: None,
            graph: graph.zip(graph_text.as_deref()).map(|(g, t)| Named {
                name: &g.name,
                data: t,
            }),
            regions: regions.zip(regions_text.as_deref()).map(|(r, t)| Named {
                name: &r.name,
                data: t,
            }),
            chain: None,
            current: None,
            plan: &[],
            point_size: None,
            image_height,
        };
        let mut scene = belief_scene(&inputs).map_err(|e| AppError::file(&beliefs.name, e))?;
        if scene.title.is_none() {
            scene.title = Some(beliefs.name.clone());
        }
        let beliefs_values = match scene.points.first().map(|l| &l.colour) {
            Some(PointColour::Belief(b)) => b.clone(),
            _ => Vec::new(),
        };
        Ok(Self {
            source: beliefs.name.clone(),
            scene,
            beliefs: beliefs_values,
        })
    }

    pub fn point(&self, index: usize) -> Option<PointInfo> {
        let position = *self.scene.points.first()?.positions.get(index)?;
        let belief = *self.beliefs.get(index)?;
        Some(PointInfo {
            index,
            position,
            belief,
            entropy: entropy(belief),
            region: None,
        })
    }
}

impl Content {
    /// The source's name for the title bar and status line.
    pub fn source(&self) -> Option<&str> {
        match self {
            Content::Empty => None,
            Content::Starting { source, .. } => Some(source),
            Content::Episode(e) => Some(&e.source),
            Content::Beliefs(b) => Some(&b.source),
            Content::DetectStarting { source, .. } => Some(source),
            Content::Detection(d) => Some(&d.source),
        }
    }
}
