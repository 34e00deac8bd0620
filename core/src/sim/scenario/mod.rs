//! Inspection scenarios: regions with their structures, the region graph, the detector, the sensor,
//! the anomalies and how a trial draws its truth and priors.
//!
//! A scenario comes from a file ([`ScenarioFile`], JSON) or a built-in ([`builtin`]), and is built once
//! into a [`Scenario`]: the reference model of all regions in one [`ReferenceIndex`] (shared by every
//! trial), each region's member indices, the graph and the parameters. Trials then only draw numbers.

mod build;
mod builtin;
mod check;
mod file;
#[cfg(test)]
mod tests;

pub use builtin::{BUILTIN_NAMES, builtin, paper_tank};
pub use file::{
    AnomalySpec, Bounds, GraphSpec, ObjectSpec, PriorSpec, ProbabilitySpec, RegionSpec,
    SCENARIO_FORMAT, SCENARIO_VERSION, ScenarioFile, SensorSpec, StructureSpec, TrialSpec,
    cholesky,
};

use super::backend::{DetectorParams, ReferenceIndex, ReferenceModel, RegionGraph};
use super::geometry::{BoxShape, sample_faces};
use super::seeds::{Stream, rng};
use crate::math;
use rand::{Rng, RngExt};
use std::sync::Arc;

/// One region: a name, where it is drawn, and the indices of its reference points in the model.
#[derive(Clone, Debug, PartialEq)]
pub struct Region {
    pub name: String,
    pub position: [f64; 3],
    pub members: Vec<usize>,
    /// The bounding box of its reference points.
    pub min: [f64; 3],
    pub max: [f64; 3],
}

/// The simulated sensor: noise covariance (and its Cholesky factor), points per visit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sensor {
    pub covariance: [[f64; 3]; 3],
    /// Lower-triangular `L` with `L Lᵀ = covariance`.
    pub chol: [[f64; 3]; 3],
    pub points_per_visit: usize,
}

/// A possible anomaly of one region.
#[derive(Clone, Debug, PartialEq)]
pub enum Candidate {
    /// A cube of side `size` resting at height `z` on the region's top, its centre uniform in
    /// `[lo, hi]` along `axis` (0 = x, 1 = y) and at `across` on the other horizontal axis.
    Cube {
        size: f64,
        points: usize,
        skip_bottom: bool,
        axis: usize,
        lo: f64,
        hi: f64,
        across: f64,
        z: f64,
    },
    /// A placed box.
    Object {
        shape: BoxShape,
        points: usize,
        skip_bottom: bool,
    },
}

impl Candidate {
    /// The box this candidate becomes, drawing what is random (the cube's position).
    fn place(&self, rng: &mut impl Rng) -> (BoxShape, usize, bool) {
        match *self {
            Candidate::Cube {
                size,
                points,
                skip_bottom,
                axis,
                lo,
                hi,
                across,
                z,
            } => {
                let along = lo + (hi - lo) * rng.random::<f64>();
                let mut centre = [0.0, 0.0, z + size / 2.0];
                centre[axis] = along;
                centre[1 - axis] = across;
                (
                    BoxShape {
                        centre,
                        size: [size; 3],
                    },
                    points,
                    skip_bottom,
                )
            }
            Candidate::Object {
                shape,
                points,
                skip_bottom,
            } => (shape, points, skip_bottom),
        }
    }
}

/// How the anomaly probability `a_i` of a region is drawn.
#[derive(Clone, Debug, PartialEq)]
pub enum Presence {
    Uniform { lo: f64, hi: f64 },
    Fixed(Vec<f64>),
}

/// How the prior of a region is drawn.
#[derive(Clone, Debug, PartialEq)]
pub enum Prior {
    /// `a_i + N(0, sd²)`, redrawn until in [0, 1].
    Noisy {
        sd: f64,
    },
    Fixed(Vec<f64>),
}

/// A built scenario, ready for trials. Cheap to share: the reference index is behind an `Arc`.
#[derive(Clone)]
pub struct Scenario {
    pub name: String,
    /// The file it came from (or `builtin:NAME`), for messages.
    pub source: String,
    pub units: Option<String>,
    pub index: Arc<ReferenceIndex>,
    pub regions: Vec<Region>,
    /// For every reference point, its region.
    pub point_region: Vec<u32>,
    pub graph: RegionGraph,
    /// The directed edges (no self-loops) as given, in file order.
    pub edges: Vec<(usize, usize)>,
    pub self_loops: bool,
    pub detector: DetectorParams,
    /// How the planners read the beliefs (see [`crate::sim::planning`]).
    pub planner: crate::sim::planning::PlannerSpec,
    pub sensor: Sensor,
    /// Per region, its possible anomalies (empty: never anomalous).
    pub candidates: Vec<Vec<Candidate>>,
    pub presence: Presence,
    pub prior: Prior,
    pub start: usize,
    pub steps: usize,
    /// The file it was built from (for episodes and `--dump-scenario`).
    pub file: ScenarioFile,
}

impl std::fmt::Debug for Scenario {
    /// A summary (the reference model alone has thousands of points).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Scenario")
            .field("name", &self.name)
            .field("source", &self.source)
            .field(
                "regions",
                &self
                    .regions
                    .iter()
                    .map(|r| (&r.name, r.members.len()))
                    .collect::<Vec<_>>(),
            )
            .field("edges", &self.edges)
            .field("self_loops", &self.self_loops)
            .field("detector", &self.detector)
            .field("sensor", &self.sensor)
            .field("start", &self.start)
            .field("steps", &self.steps)
            .finish_non_exhaustive()
    }
}

/// What one trial is about: drawn once per trial index, the same for every policy.
#[derive(Clone, Debug, PartialEq)]
pub struct TrialSetup {
    pub trial: usize,
    /// `a_i` per region.
    pub anomaly_probability: Vec<f64>,
    /// The truth per region.
    pub anomalous: Vec<bool>,
    /// The prior per region (given to each of its reference points).
    pub priors: Vec<f64>,
    /// The anomaly's surface points per region (empty when clean).
    pub anomaly_points: Vec<Vec<[f64; 3]>>,
    /// The anomaly's box per region (`None` when clean).
    pub anomaly_box: Vec<Option<BoxShape>>,
}

/// Redraws of the prior before giving up and clamping to [0, 1]. Never reached in practice: for the
/// paper's `a_i ∈ [0.25, 0.75]` and sd 0.2 a draw lands in [0, 1] with probability above 0.78.
const MAX_PRIOR_DRAWS: usize = 100_000;

impl Scenario {
    /// Number of regions.
    pub fn len(&self) -> usize {
        self.regions.len()
    }

    /// Whether the scenario has no regions (never true for a built scenario).
    pub fn is_empty(&self) -> bool {
        self.regions.is_empty()
    }

    /// The reference model (all regions' points and normals).
    pub fn model(&self) -> &ReferenceModel {
        self.index.model()
    }

    /// Draws trial `trial`'s truth and priors from `seed`. Each region has its own stream
    /// ([`Stream::Region`]), drawn in this order: `a_i`, presence (`u < a_i`), the prior, the
    /// anomaly's candidate and placement (only when present).
    pub fn draw_trial(&self, seed: u64, trial: usize) -> TrialSetup {
        let n = self.len();
        let mut setup = TrialSetup {
            trial,
            anomaly_probability: Vec::with_capacity(n),
            anomalous: Vec::with_capacity(n),
            priors: Vec::with_capacity(n),
            anomaly_points: Vec::with_capacity(n),
            anomaly_box: Vec::with_capacity(n),
        };
        for r in 0..n {
            let mut g = rng(seed, Stream::Region, &[trial as u64, r as u64]);
            let a = match &self.presence {
                Presence::Uniform { lo, hi } => lo + (hi - lo) * g.random::<f64>(),
                Presence::Fixed(v) => v[r],
            };
            let u: f64 = g.random();
            let present = u < a && !self.candidates[r].is_empty();
            let prior = match &self.prior {
                Prior::Noisy { sd } => {
                    let mut value = a;
                    for _ in 0..MAX_PRIOR_DRAWS {
                        let z = math::standard_normal(&mut g);
                        value = a + sd * z;
                        if (0.0..=1.0).contains(&value) {
                            break;
                        }
                    }
                    value.clamp(0.0, 1.0)
                }
                Prior::Fixed(v) => v[r],
            };
            let (points, shape) = if present {
                let cands = &self.candidates[r];
                let c = if cands.len() == 1 {
                    0
                } else {
                    g.random_range(0..cands.len())
                };
                let (shape, count, skip_bottom) = cands[c].place(&mut g);
                let (p, _) = sample_faces(&shape.faces(skip_bottom), count, &mut g);
                (p, Some(shape))
            } else {
                (Vec::new(), None)
            };
            setup.anomaly_probability.push(a);
            setup.anomalous.push(present);
            setup.priors.push(prior);
            setup.anomaly_points.push(points);
            setup.anomaly_box.push(shape);
        }
        setup
    }

    /// The initial belief of every reference point: its region's prior.
    pub fn initial_beliefs(&self, setup: &TrialSetup) -> Vec<f64> {
        self.point_region
            .iter()
            .map(|&r| setup.priors[r as usize])
            .collect()
    }

    /// The true points of a region in a trial: its reference points, then the anomaly's points.
    pub fn true_point_count(&self, setup: &TrialSetup, region: usize) -> usize {
        self.regions[region].members.len() + setup.anomaly_points[region].len()
    }

    /// One visit's scan of `region`: `min(points_per_visit, true points)` points drawn uniformly
    /// without replacement from the region's true points, each plus Gaussian noise `N(0, Σ)`.
    pub fn draw_scan(
        &self,
        setup: &TrialSetup,
        region: usize,
        rng: &mut impl Rng,
    ) -> Vec<[f64; 3]> {
        let members = &self.regions[region].members;
        let extra = &setup.anomaly_points[region];
        let total = members.len() + extra.len();
        let m = self.sensor.points_per_visit.min(total);
        let model = self.index.model();
        let l = &self.sensor.chol;
        let picks = rand::seq::index::sample(rng, total, m);
        let mut out = Vec::with_capacity(m);
        for i in picks.iter() {
            let p = if i < members.len() {
                model.points[members[i]]
            } else {
                extra[i - members.len()]
            };
            let z: [f64; 3] = [
                math::standard_normal(rng),
                math::standard_normal(rng),
                math::standard_normal(rng),
            ];
            out.push([
                p[0] + l[0][0] * z[0],
                p[1] + l[1][0] * z[0] + l[1][1] * z[1],
                p[2] + l[2][0] * z[0] + l[2][1] * z[1] + l[2][2] * z[2],
            ]);
        }
        out
    }
}
