//! Scenario files, built-ins, trial draws and scans.

use super::*;
use crate::sequencer::RegionGraph;
use crate::sim::ScenarioError;
use crate::sim::seeds::{Stream, rng};

fn paper() -> Scenario {
    Scenario::build(&builtin("paper-tank").unwrap(), "builtin:paper-tank", None).unwrap()
}

fn parse(text: &str) -> Result<ScenarioFile, ScenarioError> {
    ScenarioFile::from_json(text.as_bytes(), "test.json")
}

/// The paper's tank as JSON with `edit` applied to the value.
fn edited(edit: impl FnOnce(&mut serde_json::Value)) -> String {
    let mut v: serde_json::Value = serde_json::from_str(&paper_tank(false).to_json()).unwrap();
    edit(&mut v);
    v.to_string()
}

fn invalid_field(text: &str) -> String {
    match parse(text).and_then(|f| Scenario::build(&f, "test.json", None).map(|_| f)) {
        Err(ScenarioError::Invalid { field, .. }) => field,
        Err(other) => panic!("expected an invalid field, got {other}"),
        Ok(_) => panic!("expected an error"),
    }
}

#[test]
fn builtins_round_trip_through_json() {
    for name in BUILTIN_NAMES {
        let file = builtin(name).unwrap();
        assert_eq!(parse(&file.to_json()).unwrap(), file, "{name}");
    }
    assert!(builtin("no-such-tank").is_none());
}

#[test]
fn paper_tank_is_specs_scenario() {
    let s = paper();
    assert_eq!(s.len(), 9);
    assert_eq!(s.model().points.len(), 4500);
    let beam = crate::sim::geometry::IBeam::default();
    for (r, reg) in s.regions.iter().enumerate() {
        assert_eq!(reg.members, (500 * r..500 * (r + 1)).collect::<Vec<_>>());
        assert_eq!(
            reg.position,
            [1500.0 * (r % 3) as f64, 1500.0 * (r / 3) as f64, 0.0]
        );
        // Every point lies on the beam's surface (inside its bounding box, on one of the faces).
        for &m in &reg.members {
            let p = s.model().points[m];
            let n = s.model().normals[m];
            let local = [p[0] - reg.position[0], p[1] - reg.position[1], p[2]];
            assert!(local[0].abs() <= 500.0 + 1e-9 && local[1].abs() <= 100.0 + 1e-9);
            assert!((0.0..=300.0).contains(&local[2]));
            assert!((n[0].powi(2) + n[1].powi(2) + n[2].powi(2) - 1.0).abs() < 1e-12);
            let on_face = beam.faces([0.0; 3]).iter().any(|f| {
                f.normal == n && {
                    let axis = (0..3).find(|&k| n[k] != 0.0).unwrap();
                    (local[axis] - f.origin[axis]).abs() < 1e-9
                }
            });
            assert!(
                on_face,
                "point {m} {local:?} is on no face with normal {n:?}"
            );
        }
        assert_eq!(reg.max[2], reg.max[2].min(300.0));
    }
    // The graph is the sequencer's tank grid, in both versions.
    for directed in [false, true] {
        let s = Scenario::build(&paper_tank(directed), "t", None).unwrap();
        let grid = RegionGraph::tank_grid(directed);
        let mut ours = s.graph.edges();
        let mut theirs = grid.edges();
        ours.sort_unstable();
        theirs.sort_unstable();
        assert_eq!(ours, theirs, "directed = {directed}");
        assert!(s.self_loops && grid.self_loops());
    }
    assert_eq!(s.detector, crate::detector::DetectorParams::default());
    assert_eq!(
        s.sensor.covariance,
        [[40.0, 0.0, 0.0], [0.0, 40.0, 0.0], [0.0, 0.0, 40.0]]
    );
    assert_eq!((s.start, s.steps, s.sensor.points_per_visit), (0, 20, 250));
}

#[test]
fn reference_points_follow_area() {
    // The web's two sides are 520000 of the beam's 1386400 units²: 37.5 % of the points.
    let s = paper();
    let web = s
        .model()
        .normals
        .iter()
        .zip(&s.model().points)
        .filter(|(n, p)| n[1] != 0.0 && p[2] > 20.0 && p[2] < 280.0)
        .count();
    let expected = 4500.0 * 520_000.0 / 1_386_400.0;
    let sd = (4500.0 * 0.375 * 0.625f64).sqrt();
    assert!(
        (web as f64 - expected).abs() < 4.0 * sd,
        "web points {web}, expected {expected:.0} ± {sd:.0}"
    );
}

#[test]
fn trials_are_reproducible_and_follow_the_protocol() {
    let s = paper();
    assert_eq!(s.draw_trial(5, 3), s.draw_trial(5, 3));
    assert_ne!(s.draw_trial(5, 3), s.draw_trial(5, 4));
    assert_ne!(s.draw_trial(5, 3), s.draw_trial(6, 3));
    let (mut a_sum, mut present, mut prior_sum, mut n) = (0.0, 0usize, 0.0, 0usize);
    for t in 0..400 {
        let setup = s.draw_trial(1, t);
        for r in 0..9 {
            let a = setup.anomaly_probability[r];
            assert!((0.25..=0.75).contains(&a));
            assert!((0.0..=1.0).contains(&setup.priors[r]));
            a_sum += a;
            prior_sum += setup.priors[r];
            n += 1;
            if setup.anomalous[r] {
                present += 1;
                // The cube rests on the top flange (z 300..400), within the beam's length, centred across.
                let cube = setup.anomaly_box[r].unwrap();
                let pos = s.regions[r].position;
                assert_eq!(cube.size, [100.0; 3]);
                assert!((cube.centre[2] - 350.0).abs() < 1e-9);
                assert!((cube.centre[1] - pos[1]).abs() < 1e-9);
                assert!((cube.centre[0] - pos[0]).abs() <= 450.0 + 1e-9);
                assert_eq!(setup.anomaly_points[r].len(), 250);
                let grown = crate::sim::geometry::BoxShape {
                    centre: cube.centre,
                    size: [100.0 + 1e-9; 3],
                };
                for p in &setup.anomaly_points[r] {
                    assert!(grown.contains(*p));
                    assert!(
                        p[2] > 300.0 - 1e-9,
                        "no point on the face the cube rests on"
                    );
                }
            } else {
                assert!(setup.anomaly_points[r].is_empty() && setup.anomaly_box[r].is_none());
            }
        }
    }
    let n = n as f64;
    // E[a] = 0.5 (sd of the mean 0.144/sqrt(3600) = 0.0024); P(present) = E[a] = 0.5.
    assert!((a_sum / n - 0.5).abs() < 0.01);
    assert!((present as f64 / n - 0.5).abs() < 0.035);
    // The redrawn prior is symmetric about 0.5 on average.
    assert!((prior_sum / n - 0.5).abs() < 0.015);
}

#[test]
fn the_prior_is_redrawn_into_the_unit_interval() {
    // With a wide noise, most raw draws fall outside [0, 1]; every prior must still be inside and
    // spread (not clamped to the ends).
    let mut file = paper_tank(false);
    file.trial.prior = PriorSpec::NoiseSd(2.0);
    let s = Scenario::build(&file, "t", None).unwrap();
    let priors: Vec<f64> = (0..200).flat_map(|t| s.draw_trial(1, t).priors).collect();
    assert!(priors.iter().all(|p| (0.0..=1.0).contains(p)));
    assert!(priors.iter().all(|&p| p != 0.0 && p != 1.0));
    let mean = priors.iter().sum::<f64>() / priors.len() as f64;
    assert!((mean - 0.5).abs() < 0.03, "mean {mean}");
}

#[test]
fn a_scan_draws_without_replacement_from_the_true_points() {
    let mut file = paper_tank(false);
    file.sensor.noise_variances = Some([1e-30; 3]);
    let s = Scenario::build(&file, "t", None).unwrap();
    let setup = (0..50)
        .map(|t| s.draw_trial(2, t))
        .find(|t| t.anomalous[4])
        .unwrap();
    let mut g = rng(2, Stream::Scan, &[0, 4, 0]);
    let scan = s.draw_scan(&setup, 4, &mut g);
    assert_eq!(scan.len(), 250);
    let truth: Vec<[f64; 3]> = s.regions[4]
        .members
        .iter()
        .map(|&m| s.model().points[m])
        .chain(setup.anomaly_points[4].iter().copied())
        .collect();
    let mut picked: Vec<usize> = scan
        .iter()
        .map(|p| {
            truth
                .iter()
                .position(|q| (0..3).all(|k| (p[k] - q[k]).abs() < 1e-9))
                .expect("a true point")
        })
        .collect();
    picked.sort_unstable();
    picked.dedup();
    assert_eq!(picked.len(), 250, "no point drawn twice");
    // A region with fewer true points than the scan size gives all of them.
    let mut file = paper_tank(false);
    file.structure = StructureSpec::IBeams {
        beam: Default::default(),
        points_per_region: 100,
        seed: 0,
    };
    file.sensor.points_per_visit = 250;
    let s = Scenario::build(&file, "t", None).unwrap();
    let setup = s.draw_trial(1, 0);
    let mut g = rng(1, Stream::Scan, &[0, 0, 0]);
    assert_eq!(
        s.draw_scan(&setup, 0, &mut g).len(),
        s.true_point_count(&setup, 0)
    );
}

#[test]
fn scan_noise_has_the_given_covariance() {
    // The noise does not change what the RNG draws for the point choice, so the same stream with a
    // negligible covariance gives the exact points the noisy scan came from.
    let cov = [[40.0, 12.0, 0.0], [12.0, 20.0, -5.0], [0.0, -5.0, 10.0]];
    let build = |c: [[f64; 3]; 3]| {
        let mut file = paper_tank(false);
        file.sensor.noise_variances = None;
        file.sensor.noise_covariance = Some(c);
        Scenario::build(&file, "t", None).unwrap()
    };
    let noisy = build(cov);
    let exact = build([[1e-30, 0.0, 0.0], [0.0, 1e-30, 0.0], [0.0, 0.0, 1e-30]]);
    let setup = noisy.draw_trial(1, 0);
    let mut sum = [[0.0; 3]; 3];
    let mut mean = [0.0; 3];
    let mut count = 0.0;
    for v in 0..200 {
        let a = noisy.draw_scan(&setup, 0, &mut rng(9, Stream::Scan, &[0, 0, v]));
        let b = exact.draw_scan(&setup, 0, &mut rng(9, Stream::Scan, &[0, 0, v]));
        for (p, q) in a.iter().zip(&b) {
            let e = [p[0] - q[0], p[1] - q[1], p[2] - q[2]];
            for i in 0..3 {
                mean[i] += e[i];
                for j in 0..3 {
                    sum[i][j] += e[i] * e[j];
                }
            }
            count += 1.0;
        }
    }
    for i in 0..3 {
        // 50000 samples: the mean's standard error is below 0.03.
        assert!(
            (mean[i] / count).abs() < 0.15,
            "mean[{i}] = {}",
            mean[i] / count
        );
        for j in 0..3 {
            let est = sum[i][j] / count;
            // The standard error of these (co)variances is at most 0.3.
            assert!(
                (est - cov[i][j]).abs() < 1.2,
                "cov[{i}][{j}] = {est}, expected {}",
                cov[i][j]
            );
        }
    }
}

#[test]
fn format_version_and_unknown_fields_are_refused_by_name() {
    let text = paper_tank(false).to_json();
    let e = parse(&text.replace("\"version\": 1", "\"version\": 2")).unwrap_err();
    assert!(
        matches!(
            e,
            ScenarioError::Version {
                found: 2,
                supported: 1,
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("version 2"));
    let e = parse(&text.replace("ergoscan-scenario", "ergoscan-graph")).unwrap_err();
    assert!(matches!(e, ScenarioError::Format { .. }), "{e}");
    let e = parse(&edited(|v| v["sensor"]["noise"] = 3.into())).unwrap_err();
    assert!(e.to_string().contains("unknown field `noise`"), "{e}");
    let e = parse(&edited(|v| v["detector"]["eps"] = 3.into())).unwrap_err();
    assert!(e.to_string().contains("unknown field `eps`"), "{e}");
    let e = parse(&edited(|v| v["structure"]["colour"] = "red".into())).unwrap_err();
    assert!(e.to_string().contains("unknown field `colour`"), "{e}");
    let e = parse(&edited(|v| {
        v.as_object_mut().unwrap().remove("regions");
    }))
    .unwrap_err();
    assert!(e.to_string().contains("missing field `regions`"), "{e}");
    let e = parse("{\"format\": \"ergoscan-scenario\", \"version\": 1, ").unwrap_err();
    assert!(matches!(e, ScenarioError::Parse { .. }), "{e}");
    assert!(e.to_string().starts_with("test.json: "));
}

#[test]
fn impossible_values_name_their_field() {
    use serde_json::json;
    type Edit = Box<dyn FnOnce(&mut serde_json::Value)>;
    let cases: Vec<(Edit, &str)> = vec![
        (Box::new(|v| v["regions"] = json!([])), "regions"),
        (
            Box::new(|v| v["graph"]["two_way"][3] = json!([4, 12])),
            "graph.two_way[3]",
        ),
        (
            Box::new(|v| v["graph"]["two_way"][0] = json!([2, 2])),
            "graph.two_way[0]",
        ),
        (
            Box::new(|v| v["graph"]["two_way"] = json!([[0, 1], [1, 2]])),
            "graph",
        ),
        (
            Box::new(|v| v["sensor"]["noise_variances"] = json!([40, -1, 40])),
            "sensor.noise_variances[1]",
        ),
        (
            Box::new(|v| v["sensor"]["points_per_visit"] = json!(0)),
            "sensor.points_per_visit",
        ),
        (Box::new(|v| v["detector"]["k"] = json!(300)), "detector.k"),
        (
            Box::new(|v| v["detector"]["epsilon"] = json!(-2.0)),
            "detector.epsilon",
        ),
        (Box::new(|v| v["steps"] = json!(0)), "steps"),
        (Box::new(|v| v["start"] = json!(9)), "start"),
        (
            Box::new(|v| v["trial"]["anomaly_probability"] = json!({"range": [0.2, 1.5]})),
            "trial.anomaly_probability.range[1]",
        ),
        (
            Box::new(|v| v["trial"]["anomaly_probability"] = json!({"range": [0.7, 0.2]})),
            "trial.anomaly_probability.range",
        ),
        (
            Box::new(|v| v["trial"]["prior"] = json!({"values": [0.5, 0.5]})),
            "trial.prior.values",
        ),
        (
            Box::new(|v| v["trial"]["prior"] = json!({"noise_sd": -0.1})),
            "trial.prior.noise_sd",
        ),
        (
            Box::new(|v| v["structure"]["points_per_region"] = json!(0)),
            "structure.points_per_region",
        ),
        (
            Box::new(|v| v["structure"]["beam"] = json!({"height": 30.0})),
            "structure.beam.flange_thickness",
        ),
        (
            Box::new(|v| v["anomaly"]["size"] = json!(0.0)),
            "anomaly.size",
        ),
        (
            Box::new(|v| v["anomaly"]["size"] = json!(5000.0)),
            "anomaly.size",
        ),
        (
            Box::new(|v| v["regions"][2]["box"] = json!({"min": [0, 0, 0], "max": [1, 1, 1]})),
            "regions[2] (bay-2).box",
        ),
        (
            Box::new(|v| {
                v["regions"][5]
                    .as_object_mut()
                    .unwrap()
                    .remove("position")
                    .map(|_| ())
                    .unwrap()
            }),
            "regions[5] (bay-5).position",
        ),
        (
            Box::new(|v| v["regions"][1]["name"] = json!("bay-0")),
            "regions[1] (bay-0).name",
        ),
    ];
    for (edit, field) in cases {
        assert_eq!(invalid_field(&edited(edit)), field);
    }
    // A noise covariance that is not positive definite.
    let text = edited(|v| {
        v["sensor"]
            .as_object_mut()
            .unwrap()
            .remove("noise_variances");
        v["sensor"]["noise_covariance"] = json!([[1, 2, 0], [2, 1, 0], [0, 0, 1]]);
    });
    assert_eq!(invalid_field(&text), "sensor.noise_covariance");
}

#[test]
fn mesh_scenarios_cut_regions_by_boxes() {
    use serde_json::json;
    // Two flat squares, 10 apart: one region each, a third box that holds nothing.
    let mut points = Vec::new();
    for i in 0..400 {
        let (x, y) = ((i % 20) as f64 / 20.0, (i / 20) as f64 / 20.0);
        points.push([x, y, 0.0]);
        points.push([x + 10.0, y, 0.0]);
    }
    let normals = vec![[0.0, 0.0, 1.0]; points.len()];
    let model = ReferenceModel { points, normals };
    let mut v = json!({
        "format": "ergoscan-scenario", "version": 1, "name": "squares",
        "structure": {"type": "mesh", "path": "squares.stl", "points": 800},
        "regions": [
            {"name": "a", "box": {"min": [-1, -1, -1], "max": [2, 2, 1]}},
            {"name": "b", "box": {"min": [9, -1, -1], "max": [12, 2, 1]}, "position": [10.5, 0.5, 0]}
        ],
        "graph": {"two_way": [[0, 1]]},
        "detector": {"epsilon": 0.02},
        "sensor": {"noise_variances": [1e-6, 1e-6, 1e-6], "points_per_visit": 100},
        "anomaly": {"type": "objects", "objects": [{"centre": [10.5, 0.5, 0.05], "size": [0.1, 0.1, 0.1], "points": 50}]}
    });
    let file = ScenarioFile::from_json(v.to_string().as_bytes(), "squares.json").unwrap();
    let e = Scenario::build(&file, "squares.json", None).unwrap_err();
    assert!(matches!(e, ScenarioError::MeshMissing { .. }), "{e}");
    let s = Scenario::build(&file, "squares.json", Some(model.clone())).unwrap();
    assert_eq!(s.regions[0].members.len(), 400);
    assert_eq!(s.regions[1].members.len(), 400);
    assert_eq!(
        s.regions[0].position,
        [0.5, 0.5, 0.0],
        "the box centre by default"
    );
    assert_eq!(s.regions[1].position, [10.5, 0.5, 0.0]);
    assert!(
        s.candidates[0].is_empty() && s.candidates[1].len() == 1,
        "the object is in region b"
    );
    assert!(
        s.regions[1]
            .members
            .iter()
            .all(|&m| s.model().points[m][0] >= 10.0)
    );
    // A region whose box holds no reference point.
    v["regions"]
        .as_array_mut()
        .unwrap()
        .push(json!({"name": "c", "box": {"min": [50, 50, 50], "max": [51, 51, 51]}}));
    v["graph"]["two_way"] = json!([[0, 1], [1, 2]]);
    let file = ScenarioFile::from_json(v.to_string().as_bytes(), "squares.json").unwrap();
    let e = Scenario::build(&file, "squares.json", Some(model.clone())).unwrap_err();
    assert!(
        e.to_string()
            .contains("regions[2] (c).box: no reference points"),
        "{e}"
    );
    // An object outside every box.
    v["regions"].as_array_mut().unwrap().pop();
    v["graph"]["two_way"] = json!([[0, 1]]);
    v["anomaly"]["objects"][0]["centre"] = json!([30, 0, 0]);
    let file = ScenarioFile::from_json(v.to_string().as_bytes(), "squares.json").unwrap();
    let e = Scenario::build(&file, "squares.json", Some(model)).unwrap_err();
    assert!(e.to_string().contains("anomaly.objects[0].centre"), "{e}");
}
