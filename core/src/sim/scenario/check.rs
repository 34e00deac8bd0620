//! The checks of a scenario file's values that need no geometry ([`ScenarioFile::check`]), one
//! function a part of the file, in the order the file reads: the structure, the regions, the graph
//! and the start, the detector, the sensor, the anomaly, the trial. The first failure is the error,
//! naming its field.

use super::super::error::ScenarioError;
use super::file::{
    AnomalySpec, GraphSpec, PriorSpec, ProbabilitySpec, RegionSpec, ScenarioFile, SensorSpec,
    StructureSpec, cholesky,
};
use crate::detector::DetectorParams;

/// A failed check: the field (as the error shows it) and why.
type Checked = Result<(), (String, String)>;

fn fail(field: impl Into<String>, reason: impl Into<String>) -> Checked {
    Err((field.into(), reason.into()))
}

impl ScenarioFile {
    /// Checks every value that can be checked without the geometry; the error names the field.
    pub fn check(&self, source: &str) -> Result<(), ScenarioError> {
        self.check_values()
            .map_err(|(field, reason)| ScenarioError::invalid(source, field, reason))
    }

    fn check_values(&self) -> Checked {
        let n = self.regions.len();
        if n == 0 {
            return fail("regions", "no regions (a scenario needs at least one)");
        }
        check_structure(&self.structure)?;
        let is_beams = matches!(self.structure, StructureSpec::IBeams { .. });
        check_regions(&self.regions, is_beams)?;
        check_graph(&self.graph, n)?;
        if self.start >= n {
            return fail(
                "start",
                format!("region {} does not exist ({n} regions)", self.start),
            );
        }
        if self.steps == 0 {
            return fail(
                "steps",
                "must be at least 1 (moves after the first observation)",
            );
        }
        check_detector(&self.detector)?;
        check_sensor(&self.sensor)?;
        if self.detector.k > self.sensor.points_per_visit {
            return fail(
                "detector.k",
                format!(
                    "{} is larger than the scan size {} (sensor.points_per_visit)",
                    self.detector.k, self.sensor.points_per_visit
                ),
            );
        }
        check_anomaly(&self.anomaly, n)?;
        check_anomaly_probability(&self.trial.anomaly_probability, n)?;
        check_prior(&self.trial.prior, n)
    }
}

fn check_structure(structure: &StructureSpec) -> Checked {
    match structure {
        StructureSpec::IBeams {
            beam,
            points_per_region,
            ..
        } => {
            if let Err((field, reason)) = beam.check() {
                return fail(format!("structure.beam.{field}"), reason);
            }
            if *points_per_region == 0 {
                return fail("structure.points_per_region", "must be at least 1");
            }
        }
        StructureSpec::Mesh { path, points, .. } => {
            if path.is_empty() {
                return fail("structure.path", "empty");
            }
            if *points == 0 {
                return fail("structure.points", "must be at least 1");
            }
        }
    }
    Ok(())
}

/// Names (present, distinct), positions (finite; required for i-beams) and boxes (required for a
/// mesh, non-empty on every axis; not for i-beams).
fn check_regions(regions: &[RegionSpec], is_beams: bool) -> Checked {
    for (i, r) in regions.iter().enumerate() {
        let field = |f: &str| format!("regions[{i}] ({}).{f}", r.name);
        if r.name.is_empty() {
            return fail(format!("regions[{i}].name"), "empty");
        }
        if let Some(p) = r.position
            && p.iter().any(|x| !x.is_finite())
        {
            return fail(field("position"), format!("not finite: {p:?}"));
        }
        if is_beams {
            if r.position.is_none() {
                return fail(
                    field("position"),
                    "required for i-beams (where the beam stands)",
                );
            }
            if r.bounds.is_some() {
                return fail(field("box"), "only meshes are cut by boxes");
            }
        } else {
            let Some(b) = r.bounds else {
                return fail(
                    field("box"),
                    "required for a mesh (the box that cuts the region out of it)",
                );
            };
            if (0..3)
                .any(|k| !(b.min[k].is_finite() && b.max[k].is_finite() && b.min[k] < b.max[k]))
            {
                return fail(
                    field("box"),
                    format!(
                        "min {:?} must be below max {:?} on every axis",
                        b.min, b.max
                    ),
                );
            }
        }
        if let Some(j) = regions[..i].iter().position(|o| o.name == r.name) {
            return fail(field("name"), format!("the same name as regions[{j}]"));
        }
    }
    Ok(())
}

/// Every edge between two existing, different regions; some edge when there is more than one
/// region.
fn check_graph(graph: &GraphSpec, n: usize) -> Checked {
    let edges = graph.edges.iter().map(|e| ("graph.edges", e));
    let two_way = graph.two_way.iter().map(|e| ("graph.two_way", e));
    for (i, (list, e)) in edges.enumerate().chain(two_way.enumerate()) {
        let field = format!("{list}[{i}]");
        if let Some(&v) = e.iter().find(|&&v| v >= n) {
            return fail(
                field,
                format!(
                    "region {v} does not exist (the scenario has {n} regions, 0..{})",
                    n - 1
                ),
            );
        }
        if e[0] == e[1] {
            return fail(field, "a self-loop; use graph.self_loops instead");
        }
    }
    if graph.edges.is_empty() && graph.two_way.is_empty() && n > 1 {
        return fail("graph", "no edges: the robot could never leave the start");
    }
    Ok(())
}

fn check_detector(d: &DetectorParams) -> Checked {
    if !(d.epsilon.is_finite() && d.epsilon > 0.0) {
        return fail(
            "detector.epsilon",
            format!("must be positive, got {}", d.epsilon),
        );
    }
    if d.k == 0 {
        return fail("detector.k", "must be at least 1");
    }
    if !(d.smoothing.is_finite() && d.smoothing >= 0.0) {
        return fail(
            "detector.smoothing",
            format!("must be >= 0, got {}", d.smoothing),
        );
    }
    if !(d.dof_per_point.is_finite() && d.dof_per_point > 0.0) {
        return fail(
            "detector.dof_per_point",
            format!("must be positive, got {}", d.dof_per_point),
        );
    }
    Ok(())
}

/// The noise (variances or a covariance, not both; positive, positive definite) and the scan size.
fn check_sensor(s: &SensorSpec) -> Checked {
    if s.noise_variances.is_some() && s.noise_covariance.is_some() {
        return fail(
            "sensor",
            "give noise_variances or noise_covariance, not both",
        );
    }
    if let Some(v) = s.noise_variances {
        for (k, x) in v.iter().enumerate() {
            if !(x.is_finite() && *x > 0.0) {
                return fail(
                    format!("sensor.noise_variances[{k}]"),
                    format!("a variance must be positive, got {x}"),
                );
            }
        }
    }
    if let Some(c) = s.noise_covariance
        && cholesky(&c).is_none()
    {
        return fail(
            "sensor.noise_covariance",
            format!("not symmetric positive definite: {c:?}"),
        );
    }
    if s.points_per_visit == 0 {
        return fail("sensor.points_per_visit", "must be at least 1");
    }
    Ok(())
}

fn check_anomaly(anomaly: &AnomalySpec, n: usize) -> Checked {
    match anomaly {
        AnomalySpec::CubeOnTop { size, points, .. } => {
            if !(size.is_finite() && *size > 0.0) {
                return fail("anomaly.size", format!("must be positive, got {size}"));
            }
            if *points == 0 {
                return fail("anomaly.points", "must be at least 1");
            }
        }
        AnomalySpec::Objects { objects } => {
            for (i, o) in objects.iter().enumerate() {
                let field = |f: &str| format!("anomaly.objects[{i}].{f}");
                if o.size.iter().any(|x| !(x.is_finite() && *x > 0.0)) {
                    return fail(field("size"), format!("must be positive, got {:?}", o.size));
                }
                if o.centre.iter().any(|x| !x.is_finite()) {
                    return fail(field("centre"), format!("not finite: {:?}", o.centre));
                }
                if o.points == 0 {
                    return fail(field("points"), "must be at least 1");
                }
                if let Some(r) = o.region
                    && r >= n
                {
                    return fail(
                        field("region"),
                        format!("region {r} does not exist ({n} regions)"),
                    );
                }
            }
        }
        AnomalySpec::None => {}
    }
    Ok(())
}

/// `x` is a probability.
fn unit(field: &str, x: f64) -> Checked {
    if (0.0..=1.0).contains(&x) {
        Ok(())
    } else {
        fail(field, format!("{x} is not a probability in [0, 1]"))
    }
}

/// One probability for each of the `n` regions.
fn check_per_region(field: &str, v: &[f64], n: usize) -> Checked {
    if v.len() != n {
        return fail(field, format!("{} values for {n} regions", v.len()));
    }
    for (i, x) in v.iter().enumerate() {
        unit(&format!("{field}[{i}]"), *x)?;
    }
    Ok(())
}

fn check_anomaly_probability(p: &ProbabilitySpec, n: usize) -> Checked {
    match p {
        ProbabilitySpec::Range([lo, hi]) => {
            unit("trial.anomaly_probability.range[0]", *lo)?;
            unit("trial.anomaly_probability.range[1]", *hi)?;
            if lo > hi {
                return fail(
                    "trial.anomaly_probability.range",
                    format!("[{lo}, {hi}] is empty"),
                );
            }
            Ok(())
        }
        ProbabilitySpec::Values(v) => check_per_region("trial.anomaly_probability.values", v, n),
    }
}

fn check_prior(prior: &PriorSpec, n: usize) -> Checked {
    match prior {
        PriorSpec::NoiseSd(sd) => {
            if !(sd.is_finite() && *sd >= 0.0) {
                return fail("trial.prior.noise_sd", format!("must be >= 0, got {sd}"));
            }
            Ok(())
        }
        PriorSpec::Values(v) => check_per_region("trial.prior.values", v, n),
    }
}
