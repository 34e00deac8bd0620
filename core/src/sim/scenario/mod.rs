//! Inspection scenarios: regions with their structures, the region graph, the detector, the sensor,
//! the anomalies and how a trial draws its truth and priors.
//!
//! A scenario comes from a file ([`ScenarioFile`], JSON) or a built-in ([`builtin`]), and is built once
//! into a [`Scenario`]: the reference model of all regions in one [`ReferenceIndex`] (shared by every
//! trial), each region's member indices, the graph and the parameters. Trials then only draw numbers.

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

use super::backend::{DetectorParams, GraphRegion, ReferenceIndex, ReferenceModel, RegionGraph};
use super::error::ScenarioError;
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
    /// Builds a scenario from a checked file. `mesh_model` is the mesh sampled into reference points
    /// (needed when the structure is a mesh; ignored for I-beams).
    pub fn build(
        file: &ScenarioFile,
        source: &str,
        mesh_model: Option<ReferenceModel>,
    ) -> Result<Self, ScenarioError> {
        file.check(source)?;
        let n = file.regions.len();
        // 1. Reference points per region.
        let mut points = Vec::new();
        let mut normals = Vec::new();
        let mut regions = Vec::with_capacity(n);
        match &file.structure {
            StructureSpec::IBeams {
                beam,
                points_per_region,
                seed,
            } => {
                for (r, spec) in file.regions.iter().enumerate() {
                    let base = spec.position.unwrap_or([0.0; 3]);
                    let mut g = rng(*seed, Stream::Reference, &[r as u64]);
                    let (p, nn) = sample_faces(&beam.faces(base), *points_per_region, &mut g);
                    let start = points.len();
                    points.extend(p);
                    normals.extend(nn);
                    regions.push(region(
                        spec.name.clone(),
                        base,
                        (start..points.len()).collect(),
                        &points,
                    ));
                }
            }
            StructureSpec::Mesh { path, .. } => {
                let Some(model) = mesh_model else {
                    return Err(ScenarioError::MeshMissing {
                        source_name: source.into(),
                        path: path.clone(),
                    });
                };
                if model.points.len() != model.normals.len() {
                    return Err(ScenarioError::invalid(
                        source,
                        "structure",
                        "the sampled model has as many normals as points",
                    ));
                }
                let mut assigned: Vec<Vec<usize>> = vec![Vec::new(); n];
                for (i, p) in model.points.iter().enumerate() {
                    if let Some(r) = file
                        .regions
                        .iter()
                        .position(|s| s.bounds.is_some_and(|b| b.contains(*p)))
                    {
                        assigned[r].push(i);
                    }
                }
                for (r, spec) in file.regions.iter().enumerate() {
                    if assigned[r].is_empty() {
                        return Err(ScenarioError::invalid(
                            source,
                            format!("regions[{r}] ({}).box", spec.name),
                            format!("no reference points inside the box {:?}", spec.bounds),
                        ));
                    }
                    let start = points.len();
                    for &i in &assigned[r] {
                        points.push(model.points[i]);
                        normals.push(model.normals[i]);
                    }
                    let pos = spec
                        .position
                        .or(spec.bounds.map(|b| b.centre()))
                        .unwrap_or([0.0; 3]);
                    regions.push(region(
                        spec.name.clone(),
                        pos,
                        (start..points.len()).collect(),
                        &points,
                    ));
                }
            }
        }
        let mut point_region = vec![0u32; points.len()];
        for (r, reg) in regions.iter().enumerate() {
            if reg.members.is_empty() {
                return Err(ScenarioError::invalid(
                    source,
                    format!("regions[{r}] ({})", reg.name),
                    "no reference points",
                ));
            }
            for &m in &reg.members {
                point_region[m] = r as u32;
            }
        }
        // 2. Sensor and detector.
        let covariance = file.sensor.covariance();
        let chol = cholesky(&covariance).ok_or_else(|| {
            ScenarioError::invalid(
                source,
                "sensor",
                format!("noise covariance {covariance:?} is not positive definite"),
            )
        })?;
        let sensor = Sensor {
            covariance,
            chol,
            points_per_visit: file.sensor.points_per_visit,
        };
        for (r, reg) in regions.iter().enumerate() {
            let scan = sensor.points_per_visit.min(reg.members.len());
            if file.detector.k > scan {
                return Err(ScenarioError::invalid(
                    source,
                    "detector.k",
                    format!(
                        "{} is larger than the scan of region {r} ({}): it has only {} reference points",
                        file.detector.k,
                        reg.name,
                        reg.members.len()
                    ),
                ));
            }
        }
        let detector = file.detector;
        detector
            .validate()
            .map_err(|e| ScenarioError::invalid(source, "detector", e.to_string()))?;
        // 3. Graph (the sequencer checks it: known regions, no duplicate edge, strongly connected).
        let edges = file.graph.directed_edges();
        let graph_regions = regions
            .iter()
            .map(|r| GraphRegion {
                name: Some(r.name.clone()),
                position: Some(r.position),
            })
            .collect();
        let graph = RegionGraph::with_regions(graph_regions, &edges, file.graph.self_loops)
            .map_err(|e| ScenarioError::invalid(source, "graph", e.to_string()))?;
        // 4. Anomalies.
        let candidates = candidates(file, source, &regions)?;
        // 5. The index, built once.
        let index = ReferenceIndex::new(ReferenceModel { points, normals }).map_err(|e| {
            ScenarioError::Detector {
                source_name: source.into(),
                context: "reference model".into(),
                message: e.to_string(),
            }
        })?;
        let presence = match &file.trial.anomaly_probability {
            ProbabilitySpec::Range([lo, hi]) => Presence::Uniform { lo: *lo, hi: *hi },
            ProbabilitySpec::Values(v) => Presence::Fixed(v.clone()),
        };
        let prior = match &file.trial.prior {
            PriorSpec::NoiseSd(sd) => Prior::Noisy { sd: *sd },
            PriorSpec::Values(v) => Prior::Fixed(v.clone()),
        };
        Ok(Self {
            name: file.name.clone(),
            source: source.to_string(),
            units: file.units.clone(),
            index: Arc::new(index),
            regions,
            point_region,
            graph,
            edges,
            self_loops: file.graph.self_loops,
            detector,
            planner: file.planner,
            sensor,
            candidates,
            presence,
            prior,
            start: file.start,
            steps: file.steps,
            file: file.clone(),
        })
    }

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

fn region(name: String, position: [f64; 3], members: Vec<usize>, points: &[[f64; 3]]) -> Region {
    let mut min = [f64::INFINITY; 3];
    let mut max = [f64::NEG_INFINITY; 3];
    for &m in &members {
        for k in 0..3 {
            min[k] = min[k].min(points[m][k]);
            max[k] = max[k].max(points[m][k]);
        }
    }
    Region {
        name,
        position,
        members,
        min,
        max,
    }
}

fn candidates(
    file: &ScenarioFile,
    source: &str,
    regions: &[Region],
) -> Result<Vec<Vec<Candidate>>, ScenarioError> {
    let n = regions.len();
    let mut out = vec![Vec::new(); n];
    match &file.anomaly {
        AnomalySpec::CubeOnTop {
            size,
            points,
            skip_bottom,
        } => {
            for (r, reg) in regions.iter().enumerate() {
                let ext = [reg.max[0] - reg.min[0], reg.max[1] - reg.min[1]];
                let axis = if ext[1] > ext[0] { 1 } else { 0 };
                if ext[axis] < *size {
                    return Err(ScenarioError::invalid(
                        source,
                        "anomaly.size",
                        format!(
                            "a cube of {size} does not fit on region {r} ({}), {} long",
                            reg.name, ext[axis]
                        ),
                    ));
                }
                out[r].push(Candidate::Cube {
                    size: *size,
                    points: *points,
                    skip_bottom: *skip_bottom,
                    axis,
                    lo: reg.min[axis] + size / 2.0,
                    hi: reg.max[axis] - size / 2.0,
                    across: 0.5 * (reg.min[1 - axis] + reg.max[1 - axis]),
                    z: reg.max[2],
                });
            }
        }
        AnomalySpec::Objects { objects } => {
            for (i, o) in objects.iter().enumerate() {
                let r = match o.region {
                    Some(r) => r,
                    None => file
                        .regions
                        .iter()
                        .position(|s| s.bounds.is_some_and(|b| b.contains(o.centre)))
                        .ok_or_else(|| {
                            ScenarioError::invalid(
                                source,
                                format!("anomaly.objects[{i}].centre"),
                                format!(
                                    "{:?} is inside no region's box; give its region",
                                    o.centre
                                ),
                            )
                        })?,
                };
                out[r].push(Candidate::Object {
                    shape: BoxShape {
                        centre: o.centre,
                        size: o.size,
                    },
                    points: o.points,
                    skip_bottom: o.skip_bottom,
                });
            }
        }
        AnomalySpec::None => {}
    }
    Ok(out)
}
