//! The water-tank example scenario on the real CAD model (`../shared/data/water-tank/`, metres).
//! Skips with a message when the shared data is absent.

use ergoscan_core::io::{MeshFormat, read_mesh, sample_mesh};
use ergoscan_core::sim::policy::PolicySpec;
use ergoscan_core::sim::scenario::{Scenario, ScenarioFile, StructureSpec};
use ergoscan_core::sim::{TrialOptions, TrialOutcome, TrialSetup, run_trial};
use ergoscan_tests::{repo_root, run_ergoscan, shared_dir};

fn water_tank() -> Option<Scenario> {
    let Some(shared) = shared_dir() else {
        eprintln!("skipped: ../shared (the water-tank model) is not here");
        return None;
    };
    let path = repo_root().join("examples/water-tank.json");
    let file = ScenarioFile::from_json(&std::fs::read(&path).unwrap(), "examples/water-tank.json")
        .unwrap();
    let StructureSpec::Mesh { points, seed, .. } = file.structure else {
        panic!("a mesh scenario")
    };
    let stl = shared.join("data/water-tank/generic_water_tank.stl");
    let bytes = std::fs::read(&stl).unwrap();
    let mesh = read_mesh(&bytes, "tank.stl", MeshFormat::Stl).unwrap();
    let (model, _) = sample_mesh(&mesh, points, seed, "tank.stl").unwrap();
    Some(Scenario::build(&file, "examples/water-tank.json", Some(model)).unwrap())
}

#[test]
fn the_example_cuts_the_tank_into_ten_regions_with_one_object_each() {
    let Some(s) = water_tank() else { return };
    assert_eq!(s.len(), 10);
    for (r, reg) in s.regions.iter().enumerate() {
        assert!(
            reg.members.len() > 1000,
            "{} has {} points",
            reg.name,
            reg.members.len()
        );
        assert_eq!(s.candidates[r].len(), 1, "{}", reg.name);
    }
    // Lower bays run along y in order; each upper region sits above its lower one.
    for i in 0..5 {
        assert!(s.regions[i].max[2] <= 1.7 + 1e-9 && s.regions[i + 5].min[2] >= 1.7 - 1e-9);
        assert!(s.graph.has_edge(i, i + 5) && s.graph.has_edge(i + 5, i));
    }
    for i in 0..4 {
        assert!(s.graph.has_edge(i, i + 1) && s.graph.has_edge(i + 1, i));
        assert!(s.regions[i].position[1] < s.regions[i + 1].position[1]);
    }
    assert_eq!(s.detector.epsilon, 0.02);
}

/// The trial's first observation alone (at the start region, no moves).
fn first_observation(s: &Scenario, setup: &TrialSetup) -> TrialOutcome {
    let mut p = PolicySpec::Random.build();
    let options = TrialOptions {
        steps: 0,
        bce_clamp: 1e-12,
    };
    run_trial(s, setup, 1, p.as_mut(), options, None).unwrap()
}

#[test]
fn a_visit_finds_an_object_on_the_floor() {
    let Some(s) = water_tank() else { return };
    // A trial where bay 0 (the start) has its object: the first observation finds it.
    let setup = (0..100)
        .map(|t| s.draw_trial(1, t))
        .find(|t| t.anomalous[0])
        .unwrap();
    let o = first_observation(&s, &setup);
    assert!(
        o.final_probability[0] > 0.99,
        "bay-0-lower: {}",
        o.final_probability[0]
    );
    // And a clean start region is not flagged.
    let setup = (0..100)
        .map(|t| s.draw_trial(1, t))
        .find(|t| !t.anomalous[0])
        .unwrap();
    let o = first_observation(&s, &setup);
    assert!(
        o.final_probability[0] <= setup.priors[0] + 0.05,
        "clean bay-0-lower: {} (prior {})",
        o.final_probability[0],
        setup.priors[0]
    );
}

#[test]
fn the_command_runs_the_example_study() {
    if shared_dir().is_none() {
        eprintln!("skipped: ../shared (the water-tank model) is not here");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("wt");
    let r = run_ergoscan(
        &repo_root(),
        &[
            "simulate",
            "--quiet",
            "--scenario",
            "examples/water-tank.json",
            "--trials",
            "3",
            "--steps",
            "3",
            "--policy",
            "random,greedy",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    let tables = std::fs::read_to_string(out.join("tables.md")).unwrap();
    assert!(
        tables.contains("# Inspection study: water-tank") && !tables.contains("paper)"),
        "{tables}"
    );
}
