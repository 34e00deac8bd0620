//! The fixed scenes of the golden images. Everything is deterministic (seeded ChaCha8).

use ergoscan_core::io::{BeliefCloud, PlyEncoding, write_belief_ply};
use ergoscan_core::render::inputs::{BeliefInputs, Named, belief_scene};
use ergoscan_core::render::{Scene, simulation};
use ergoscan_core::sequencer::{ChainMethod, DesignOptions, RegionGraph, design_chain};
use ergoscan_core::sim::episode::{self, Episode};
use ergoscan_core::sim::scenario::paper_tank;
use ergoscan_core::sim::{ErgodicOptions, PolicySpec, Scenario};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Golden size: small, so the repository stays light.
pub const WIDTH: u32 = 480;
pub const HEIGHT: u32 = 320;

/// `H(b)` in nats.
fn binary_entropy(b: f64) -> f64 {
    ergoscan_core::detector::point_entropy(b)
}

/// The paper's tank (SPEC 3.1, 3.3), built as `ergoscan simulate --scenario NAME` builds it.
pub fn paper_tank_scenario(directed: bool) -> Scenario {
    let name = if directed {
        "builtin:paper-tank-directed"
    } else {
        "builtin:paper-tank"
    };
    Scenario::build(&paper_tank(directed), name, None).unwrap_or_else(|e| panic!("{e}"))
}

/// (1) The paper's tank at step 0 (`ergoscan render --scenario paper-tank`): the priors of trial 0
/// drawn from seed 1, the robot at region 0, the undirected grid with self-loops.
pub fn tank_step0() -> Scene {
    simulation::scenario_scene(&paper_tank_scenario(false), 1, 0, None)
}

/// Moves of [`tank_episode`]'s recorded trial.
pub const EPISODE_MOVES: usize = 5;
/// The step [`tank_episode`] draws: the last one with a decision after it.
pub const EPISODE_STEP: usize = 4;

/// A real episode: the paper's ergodic policy (modified upper bound, K = 10, M = 1000) on the
/// directed tank, seed 1, trial 0, five moves (`ergoscan simulate --scenario paper-tank-directed
/// --policy ergodic --steps 5 --record FILE`), through the episode file format and back.
pub fn recorded_episode() -> Episode {
    let policy = PolicySpec::Ergodic(ErgodicOptions::default());
    let ep = episode::record(&paper_tank_scenario(true), &policy, 1, 0, EPISODE_MOVES)
        .unwrap_or_else(|e| panic!("{e}"));
    episode::from_bytes(&episode::to_bytes(&ep)).unwrap_or_else(|e| panic!("{e}"))
}

/// (2) The tank after that episode's step 4 (`ergoscan render --episode FILE --step 4`): the beliefs
/// after five observations, step 4's scan in grey, the region entropies, the robot's region, the
/// chain's widths and the plan for the last move.
pub fn tank_episode() -> Scene {
    simulation::episode_scene(&recorded_episode(), EPISODE_STEP, None)
        .unwrap_or_else(|e| panic!("{e}"))
}

/// A cylindrical tank (radius 2000, height 2500, open top) with a floor: 24 000 wall and 6 000
/// floor points with normals; a dent on the wall facing the default camera (beliefs near 1), a
/// sector at the back not inspected yet (0.5), the rest inspected and clean (near 0).
pub fn cylinder_beliefs() -> BeliefCloud {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let (r, h) = (2000.0, 2500.0);
    let dent = (-115f64.to_radians(), 1200.0);
    let mut cloud = BeliefCloud::default();
    for k in 0..30_000 {
        let (p, n) = if k < 24_000 {
            let (t, z) = (
                rng.random::<f64>() * std::f64::consts::TAU - std::f64::consts::PI,
                rng.random::<f64>() * h,
            );
            ([r * t.cos(), r * t.sin(), z], [t.cos(), t.sin(), 0.0])
        } else {
            let (t, s) = (
                rng.random::<f64>() * std::f64::consts::TAU,
                r * rng.random::<f64>().sqrt(),
            );
            ([s * t.cos(), s * t.sin(), 0.0], [0.0, 0.0, 1.0])
        };
        let angle = p[1].atan2(p[0]);
        let on_wall = k < 24_000;
        let dist = if on_wall {
            let da = (angle - dent.0 + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
                - std::f64::consts::PI;
            ((da * r).powi(2) + (p[2] - dent.1).powi(2)).sqrt()
        } else {
            f64::MAX
        };
        let b = if dist < 260.0 {
            0.9 + 0.09 * rng.random::<f64>()
        } else if dist < 450.0 {
            0.4 + 0.3 * rng.random::<f64>()
        } else if on_wall && (40f64.to_radians()..110f64.to_radians()).contains(&angle) {
            0.5
        } else {
            0.02 + 0.1 * rng.random::<f64>()
        };
        cloud.points.push(p);
        cloud.normals.push(n);
        cloud.beliefs.push(b);
        cloud.entropies.push(binary_entropy(b));
    }
    cloud
}

/// Four quadrant regions of the cylinder (boxes), named like the graph's regions.
pub const CYLINDER_REGIONS: &str = r#"{"format": "ergoscan-regions", "version": 1, "regions": [
    {"name": "NE", "box": {"min": [0, 0, -1], "max": [2100, 2100, 2600]}},
    {"name": "NW", "box": {"min": [-2100, 0, -1], "max": [-0.001, 2100, 2600]}},
    {"name": "SW", "box": {"min": [-2100, -2100, -1], "max": [-0.001, -0.001, 2600]}},
    {"name": "SE", "box": {"min": [0, -2100, -1], "max": [2100, -0.001, 2600]}}]}"#;

/// The graph of the four quadrants: a ring, both ways, with self-loops; positions from the
/// regions' centroids.
pub const CYLINDER_GRAPH: &str = r#"{"regions": [{"name": "NE"}, {"name": "NW"}, {"name": "SW"}, {"name": "SE"}],
    "undirected": [[0, 1], [1, 2], [2, 3], [3, 0]], "self_loops": true}"#;

/// (3) The cylinder's belief PLY, written to bytes and read back through the same path as
/// `ergoscan render --beliefs tank.ply --graph g.json --regions r.json --plan SW,SE,NE`.
pub fn belief_ply_scene(dir: &std::path::Path) -> Scene {
    let path = dir.join("cylinder.ply");
    std::fs::write(
        &path,
        write_belief_ply(&cylinder_beliefs(), PlyEncoding::BinaryLittleEndian),
    )
    .unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let plan = vec!["SW".to_string(), "SE".to_string(), "NE".to_string()];
    let inputs = BeliefInputs {
        beliefs: Named {
            name: "cylinder.ply",
            data: &bytes,
        },
        scan: None,
        graph: Some(Named {
            name: "g.json",
            data: CYLINDER_GRAPH,
        }),
        regions: Some(Named {
            name: "r.json",
            data: CYLINDER_REGIONS,
        }),
        chain: None,
        current: None,
        plan: &plan,
        point_size: None,
        image_height: HEIGHT,
    };
    belief_scene(&inputs).unwrap_or_else(|e| panic!("{e}"))
}

/// The target weights of (4).
pub const DIRECTED_W: [f64; 9] = [0.05, 0.2, 0.08, 0.1, 0.15, 0.04, 0.18, 0.12, 0.08];

/// (4) The directed tank grid with the Metropolis-Hastings chain for [`DIRECTED_W`] (closed form,
/// from the sequencer): the one-way edges `1 -> 4` and `6 -> 7` get probability 0 (dashed), the
/// two-way ones their widths; probabilities written next to the arrows; no points.
pub fn directed_chain() -> Scene {
    let g = RegionGraph::tank_grid(true).with_self_loops(true);
    let chain = design_chain(
        &g,
        &DIRECTED_W,
        ChainMethod::MetropolisHastings,
        &DesignOptions::default(),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let positions: Vec<[f64; 3]> = (0..9)
        .map(|i| {
            g.position(i)
                .unwrap_or_else(|| panic!("tank grid region {i} has no position"))
        })
        .collect();
    let mut layer = ergoscan_core::render::adapters::graph_layer(&g, &positions);
    ergoscan_core::render::adapters::set_chain(&mut layer, &chain.p);
    // Entropies in proportion to the targets (w ∝ h, SPEC 1.5), the largest at ln 2.
    layer.set_entropies(
        &DIRECTED_W
            .iter()
            .map(|w| w / 0.2 * std::f64::consts::LN_2)
            .collect::<Vec<_>>(),
    );
    let mut scene = Scene {
        graph: Some(layer),
        title: Some("directed grid, Metropolis-Hastings".into()),
        ..Default::default()
    };
    scene.style.edge_labels = true;
    // Straight down on the grid (row r at y = 1500 r, as everywhere): x to the right, y up, so
    // row 0 is at the bottom, as in the 3/4 views.
    scene.camera.eye = Some([1500.0, 1500.0, 7800.0]);
    scene.camera.target = Some([1500.0, 1500.0, 0.0]);
    scene.camera.up = Some([0.0, 1.0, 0.0]);
    scene
}
