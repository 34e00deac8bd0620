//! The scenario file format (JSON, version 1), as plain serde data. Parsing checks the `format` and
//! `version` first, then the fields (unknown fields are errors), then the values ([`ScenarioFile::check`]).
//! Building the runtime [`super::Scenario`] is [`super::Scenario::build`].

use super::super::error::ScenarioError;
use super::super::geometry::IBeam;
use super::super::planning::PlannerSpec;
use crate::detector::DetectorParams;
use serde::{Deserialize, Serialize};

/// The `format` field of every scenario file.
pub const SCENARIO_FORMAT: &str = "ergoscan-scenario";
/// The version this build reads and writes.
pub const SCENARIO_VERSION: u32 = 1;

/// A whole scenario file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    pub format: String,
    pub version: u32,
    pub name: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    /// Informational: the length unit of every coordinate, `epsilon` and the noise (e.g. "mm", "m").
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub units: Option<String>,
    pub structure: StructureSpec,
    pub regions: Vec<RegionSpec>,
    pub graph: GraphSpec,
    /// The detector's parameters (SPEC 1; every field optional, SPEC's defaults: `epsilon` 20, `k` 5,
    /// `smoothing` 0.5, `dof_per_point` 3, `neighbourhood` "scan"). `epsilon` is in scenario units.
    #[serde(default)]
    pub detector: DetectorParams,
    #[serde(default)]
    pub sensor: SensorSpec,
    pub anomaly: AnomalySpec,
    #[serde(default)]
    pub trial: TrialSpec,
    /// How the planners read the beliefs (region weight, target floor, whether random and greedy
    /// may stay); SPEC's defaults, left out of the file when unchanged.
    #[serde(default, skip_serializing_if = "PlannerSpec::is_default")]
    pub planner: PlannerSpec,
    /// The region the robot starts in (SPEC: 0).
    #[serde(default)]
    pub start: usize,
    /// Moves per trial after the first observation (SPEC 3.3 **[choice]**: 20).
    #[serde(default = "default_steps")]
    pub steps: usize,
}

fn default_steps() -> usize {
    20
}

/// Where the reference points come from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "kebab-case", deny_unknown_fields)]
pub enum StructureSpec {
    /// One I-beam per region, its bottom face centred on the region's `position` (SPEC 3.3).
    IBeams {
        #[serde(default)]
        beam: IBeam,
        /// Reference points per beam, uniform by area with the face normals (SPEC: 500).
        #[serde(default = "default_beam_points")]
        points_per_region: usize,
        /// Seed of the reference point sampling (the same in every trial).
        #[serde(default)]
        seed: u64,
    },
    /// A CAD mesh (STL, OBJ, PLY), sampled uniformly by area, cut into regions by their `box`.
    Mesh {
        /// The mesh file, relative to the scenario file (the command line's `--model` overrides it).
        path: String,
        /// Reference points sampled over the whole mesh before it is cut into regions.
        #[serde(default = "default_mesh_points")]
        points: usize,
        #[serde(default)]
        seed: u64,
    },
}

fn default_beam_points() -> usize {
    500
}

fn default_mesh_points() -> usize {
    20_000
}

/// One region.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RegionSpec {
    pub name: String,
    /// Where the region is drawn (and, for I-beams, where its beam stands). Required for I-beams;
    /// for meshes the centre of `box` when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub position: Option<[f64; 3]>,
    /// For meshes: the axis-aligned box whose reference points make the region. A point inside
    /// several boxes belongs to the first; points inside none are dropped from the model.
    #[serde(default, rename = "box", skip_serializing_if = "Option::is_none")]
    pub bounds: Option<Bounds>,
}

/// An axis-aligned box by its corners.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Bounds {
    pub min: [f64; 3],
    pub max: [f64; 3],
}

impl Bounds {
    pub fn contains(&self, p: [f64; 3]) -> bool {
        (0..3).all(|i| self.min[i] <= p[i] && p[i] <= self.max[i])
    }
    pub fn centre(&self) -> [f64; 3] {
        [0, 1, 2].map(|i| 0.5 * (self.min[i] + self.max[i]))
    }
}

/// The region graph: directed edges `[from, to]`, edges usable both ways, and self-loops.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GraphSpec {
    /// One-way edges `[from, to]`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub edges: Vec<[usize; 2]>,
    /// Two-way edges `[a, b]` (shorthand for `[a, b]` and `[b, a]`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub two_way: Vec<[usize; 2]>,
    /// Whether the chain may stay in a region (SPEC 2.1 **[choice]**: yes).
    #[serde(default = "yes")]
    pub self_loops: bool,
}

fn yes() -> bool {
    true
}

impl GraphSpec {
    /// All directed edges (no self-loops), in file order: `edges`, then both directions of `two_way`.
    pub fn directed_edges(&self) -> Vec<(usize, usize)> {
        let mut out: Vec<(usize, usize)> = self.edges.iter().map(|e| (e[0], e[1])).collect();
        for e in &self.two_way {
            out.push((e[0], e[1]));
            out.push((e[1], e[0]));
        }
        out
    }
}

/// The simulated sensor.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorSpec {
    /// Per-axis noise variances (SPEC 3.3 **[choice]**: diag(40, 40, 40) read as variances).
    /// Give this or `noise_covariance`, not both.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub noise_variances: Option<[f64; 3]>,
    /// A full 3×3 noise covariance (rows), symmetric positive definite.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub noise_covariance: Option<[[f64; 3]; 3]>,
    /// Points drawn without replacement from a region's true points at each visit (paper: 250);
    /// all of them when the region has fewer.
    #[serde(default = "default_points_per_visit")]
    pub points_per_visit: usize,
}

fn default_points_per_visit() -> usize {
    250
}

impl Default for SensorSpec {
    fn default() -> Self {
        Self {
            noise_variances: None,
            noise_covariance: None,
            points_per_visit: default_points_per_visit(),
        }
    }
}

impl SensorSpec {
    /// The covariance the spec describes (the paper's `diag(40, 40, 40)` when neither field is set).
    pub fn covariance(&self) -> [[f64; 3]; 3] {
        if let Some(c) = self.noise_covariance {
            return c;
        }
        let v = self.noise_variances.unwrap_or([40.0; 3]);
        [[v[0], 0.0, 0.0], [0.0, v[1], 0.0], [0.0, 0.0, v[2]]]
    }
}

/// What an anomaly is.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "kebab-case", deny_unknown_fields)]
pub enum AnomalySpec {
    /// SPEC 3.3: a cube resting on the top of the region's structure (the top of its reference points'
    /// bounding box) at a uniformly random position along its longer horizontal axis, centred across.
    CubeOnTop {
        #[serde(default = "default_cube_size")]
        size: f64,
        /// Surface points of the cube, uniform by area over its faces.
        #[serde(default = "default_anomaly_points")]
        points: usize,
        /// Leave out the face the cube rests on (**[choice]**: yes; nothing can see it).
        #[serde(default = "yes")]
        skip_bottom: bool,
    },
    /// Placed objects (boxes by centre and size) for real models. A region that has objects gets one
    /// of them (uniformly at random) when it is anomalous; a region without objects is never anomalous.
    Objects { objects: Vec<ObjectSpec> },
    /// No anomalies at all (every region is clean).
    None,
}

fn default_cube_size() -> f64 {
    100.0
}
fn default_anomaly_points() -> usize {
    250
}

/// One placed object.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectSpec {
    /// The region it belongs to; when absent, the first region whose box contains its centre.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub region: Option<usize>,
    pub centre: [f64; 3],
    pub size: [f64; 3],
    #[serde(default = "default_anomaly_points")]
    pub points: usize,
    #[serde(default = "yes")]
    pub skip_bottom: bool,
}

/// How a trial draws its truth and priors (SPEC 3.3).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrialSpec {
    #[serde(default)]
    pub anomaly_probability: ProbabilitySpec,
    #[serde(default)]
    pub prior: PriorSpec,
}

/// The per-region anomaly probability `a_i`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum ProbabilitySpec {
    /// `a_i ~ U[lo, hi]` per region and trial (SPEC: [0.25, 0.75]).
    Range([f64; 2]),
    /// Fixed `a_i`, one per region.
    Values(Vec<f64>),
}

impl Default for ProbabilitySpec {
    fn default() -> Self {
        Self::Range([0.25, 0.75])
    }
}

/// The prior belief given to every reference point of a region.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum PriorSpec {
    /// `a_i + N(0, sd²)`, redrawn until in [0, 1] (SPEC: sd 0.2).
    NoiseSd(f64),
    /// Fixed priors, one per region.
    Values(Vec<f64>),
}

impl Default for PriorSpec {
    fn default() -> Self {
        Self::NoiseSd(0.2)
    }
}

/// Just the two fields read before anything else, so a file of another version gets a version error.
#[derive(Deserialize)]
struct Probe {
    format: Option<String>,
    version: Option<u32>,
}

impl ScenarioFile {
    /// Parses and checks a scenario file. `source` names it in errors (e.g. its path).
    pub fn from_json(bytes: &[u8], source: &str) -> Result<Self, ScenarioError> {
        let parse_err = |e: serde_json::Error| ScenarioError::Parse {
            source_name: source.to_string(),
            message: e.to_string(),
        };
        let probe: Probe = serde_json::from_slice(bytes).map_err(parse_err)?;
        match probe.format.as_deref() {
            Some(SCENARIO_FORMAT) => {}
            Some(other) => {
                return Err(ScenarioError::Format {
                    source_name: source.into(),
                    found: other.into(),
                });
            }
            None => {
                return Err(ScenarioError::invalid(
                    source,
                    "format",
                    "missing (expected \"ergoscan-scenario\")",
                ));
            }
        }
        match probe.version {
            Some(SCENARIO_VERSION) => {}
            Some(v) => {
                return Err(ScenarioError::Version {
                    source_name: source.into(),
                    found: v,
                    supported: SCENARIO_VERSION,
                });
            }
            None => return Err(ScenarioError::invalid(source, "version", "missing")),
        }
        let file: ScenarioFile = serde_json::from_slice(bytes).map_err(parse_err)?;
        file.check(source)?;
        Ok(file)
    }

    /// Pretty JSON of the file (what `from_json` reads back).
    pub fn to_json(&self) -> String {
        // Serialising plain data with finite numbers cannot fail.
        serde_json::to_string_pretty(self).unwrap_or_default()
    }
}

/// The lower Cholesky factor of a symmetric positive definite 3×3 matrix, or `None`.
pub fn cholesky(c: &[[f64; 3]; 3]) -> Option<[[f64; 3]; 3]> {
    let m = nalgebra::Matrix3::from_fn(|i, j| c[i][j]);
    let asymmetry = (m - m.transpose()).abs().max();
    if !m.iter().all(|x| x.is_finite()) || asymmetry > 1e-12 * m.abs().max() {
        return None;
    }
    let l = nalgebra::Cholesky::new(m)?.l();
    Some([0, 1, 2].map(|i| [0, 1, 2].map(|j| l[(i, j)])))
}
