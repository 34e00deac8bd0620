//! Building a [`Scenario`] from a checked [`ScenarioFile`], step by step: the reference points of
//! every region (sampled I-beams, or a sampled mesh cut by the regions' boxes), the sensor and the
//! detector (every region's scan holds `k` points), the region graph, the anomaly candidates, and
//! the one reference index every trial shares.

use super::super::backend::{GraphRegion, ReferenceIndex, ReferenceModel, RegionGraph};
use super::super::error::ScenarioError;
use super::super::geometry::{BoxShape, IBeam, sample_faces};
use super::super::seeds::{Stream, rng};
use super::{
    AnomalySpec, Candidate, Presence, Prior, PriorSpec, ProbabilitySpec, Region, RegionSpec,
    Scenario, ScenarioFile, Sensor, StructureSpec, cholesky,
};
use std::sync::Arc;

/// The reference points and normals of all regions, region after region, and the regions with
/// their members among them.
struct Reference {
    points: Vec<[f64; 3]>,
    normals: Vec<[f64; 3]>,
    regions: Vec<Region>,
}

impl Reference {
    fn with_capacity(regions: usize) -> Self {
        Reference {
            points: Vec::new(),
            normals: Vec::new(),
            regions: Vec::with_capacity(regions),
        }
    }

    /// Appends a region made of `points` and `normals`, drawn at `position`.
    fn push_region(
        &mut self,
        name: &str,
        position: [f64; 3],
        points: impl IntoIterator<Item = ([f64; 3], [f64; 3])>,
    ) {
        let start = self.points.len();
        for (p, n) in points {
            self.points.push(p);
            self.normals.push(n);
        }
        let members = (start..self.points.len()).collect();
        self.regions
            .push(region(name.to_owned(), position, members, &self.points));
    }
}

impl Scenario {
    /// Builds a scenario from a checked file. `mesh_model` is the mesh sampled into reference points
    /// (needed when the structure is a mesh; ignored for I-beams).
    pub fn build(
        file: &ScenarioFile,
        source: &str,
        mesh_model: Option<ReferenceModel>,
    ) -> Result<Self, ScenarioError> {
        file.check(source)?;
        let Reference {
            points,
            normals,
            regions,
        } = match &file.structure {
            StructureSpec::IBeams {
                beam,
                points_per_region,
                seed,
            } => beam_regions(&file.regions, beam, *points_per_region, *seed),
            StructureSpec::Mesh { path, .. } => {
                let model = mesh_model.ok_or_else(|| ScenarioError::MeshMissing {
                    source_name: source.into(),
                    path: path.clone(),
                })?;
                mesh_regions(&file.regions, model, source)?
            }
        };
        let point_region = point_regions(&regions, points.len(), source)?;
        let sensor = sensor(file, source)?;
        check_scan_sizes(file, &regions, &sensor, source)?;
        let detector = file.detector;
        detector
            .validate()
            .map_err(|e| ScenarioError::invalid(source, "detector", e.to_string()))?;
        // (the sequencer checks the graph: known regions, no duplicate edge, strongly connected)
        let edges = file.graph.directed_edges();
        let graph = region_graph(file, &regions, &edges, source)?;
        let candidates = candidates(file, source, &regions)?;
        let index = ReferenceIndex::new(ReferenceModel { points, normals }).map_err(|e| {
            ScenarioError::Detector {
                source_name: source.into(),
                context: "reference model".into(),
                message: e.to_string(),
            }
        })?;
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
            presence: presence(&file.trial.anomaly_probability),
            prior: prior(&file.trial.prior),
            start: file.start,
            steps: file.steps,
            file: file.clone(),
        })
    }
}

/// One I-beam per region at the region's position, sampled from its own seeded stream.
fn beam_regions(specs: &[RegionSpec], beam: &IBeam, per_region: usize, seed: u64) -> Reference {
    let mut out = Reference::with_capacity(specs.len());
    for (r, spec) in specs.iter().enumerate() {
        let base = spec.position.unwrap_or([0.0; 3]);
        let mut g = rng(seed, Stream::Reference, &[r as u64]);
        let (p, n) = sample_faces(&beam.faces(base), per_region, &mut g);
        out.push_region(&spec.name, base, p.into_iter().zip(n));
    }
    out
}

/// The sampled mesh cut by the regions' boxes: a point belongs to the first region whose box holds
/// it (points in no box are left out); every region must hold some.
fn mesh_regions(
    specs: &[RegionSpec],
    model: ReferenceModel,
    source: &str,
) -> Result<Reference, ScenarioError> {
    if model.points.len() != model.normals.len() {
        return Err(ScenarioError::invalid(
            source,
            "structure",
            "the sampled model has as many normals as points",
        ));
    }
    let mut assigned: Vec<Vec<usize>> = vec![Vec::new(); specs.len()];
    for (i, p) in model.points.iter().enumerate() {
        if let Some(r) = specs
            .iter()
            .position(|s| s.bounds.is_some_and(|b| b.contains(*p)))
        {
            assigned[r].push(i);
        }
    }
    let mut out = Reference::with_capacity(specs.len());
    for (r, spec) in specs.iter().enumerate() {
        if assigned[r].is_empty() {
            return Err(ScenarioError::invalid(
                source,
                format!("regions[{r}] ({}).box", spec.name),
                format!("no reference points inside the box {:?}", spec.bounds),
            ));
        }
        let position = spec
            .position
            .or(spec.bounds.map(|b| b.centre()))
            .unwrap_or([0.0; 3]);
        let members = assigned[r]
            .iter()
            .map(|&i| (model.points[i], model.normals[i]));
        out.push_region(&spec.name, position, members);
    }
    Ok(out)
}

/// The region of every reference point; every region must have points.
fn point_regions(
    regions: &[Region],
    points: usize,
    source: &str,
) -> Result<Vec<u32>, ScenarioError> {
    let mut point_region = vec![0u32; points];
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
    Ok(point_region)
}

/// The sensor: its noise covariance with the Cholesky factor, and the points of a visit.
fn sensor(file: &ScenarioFile, source: &str) -> Result<Sensor, ScenarioError> {
    let covariance = file.sensor.covariance();
    let chol = cholesky(&covariance).ok_or_else(|| {
        ScenarioError::invalid(
            source,
            "sensor",
            format!("noise covariance {covariance:?} is not positive definite"),
        )
    })?;
    Ok(Sensor {
        covariance,
        chol,
        points_per_visit: file.sensor.points_per_visit,
    })
}

/// The detector's `k` fits in the scan of every region (a visit scans at most the region's points).
fn check_scan_sizes(
    file: &ScenarioFile,
    regions: &[Region],
    sensor: &Sensor,
    source: &str,
) -> Result<(), ScenarioError> {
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
    Ok(())
}

/// The region graph, its regions named and placed as the scenario's.
fn region_graph(
    file: &ScenarioFile,
    regions: &[Region],
    edges: &[(usize, usize)],
    source: &str,
) -> Result<RegionGraph, ScenarioError> {
    let graph_regions = regions
        .iter()
        .map(|r| GraphRegion {
            name: Some(r.name.clone()),
            position: Some(r.position),
        })
        .collect();
    RegionGraph::with_regions(graph_regions, edges, file.graph.self_loops)
        .map_err(|e| ScenarioError::invalid(source, "graph", e.to_string()))
}

fn presence(spec: &ProbabilitySpec) -> Presence {
    match spec {
        ProbabilitySpec::Range([lo, hi]) => Presence::Uniform { lo: *lo, hi: *hi },
        ProbabilitySpec::Values(v) => Presence::Fixed(v.clone()),
    }
}

fn prior(spec: &PriorSpec) -> Prior {
    match spec {
        PriorSpec::NoiseSd(sd) => Prior::Noisy { sd: *sd },
        PriorSpec::Values(v) => Prior::Fixed(v.clone()),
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
