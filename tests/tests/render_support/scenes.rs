//! The fixed scenes of the golden images. Everything is deterministic (seeded ChaCha8).

use ergoscan_core::io::{BeliefCloud, PlyEncoding, write_belief_ply};
use ergoscan_core::render::fixtures::{
    self, POINTS_PER_BEAM, bay_centre, binary_entropy, tank_graph,
};
use ergoscan_core::render::inputs::{BeliefInputs, Named, belief_scene};
use ergoscan_core::render::{PointLayer, PointSize, SCAN_GREY, Scene};
use ergoscan_core::sequencer::{ChainMethod, DesignOptions, RegionGraph, design_chain};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Golden size: small, so the repository stays light.
pub const WIDTH: u32 = 480;
pub const HEIGHT: u32 = 320;

/// A standard normal draw (Box-Muller).
fn normal(rng: &mut ChaCha8Rng) -> f64 {
    let u: f64 = rng.random::<f64>().max(1e-300);
    let v: f64 = rng.random();
    (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
}

/// (1) The paper's tank at step 0: uniform prior 0.5, robot in region 0.
pub fn tank_step0() -> Scene {
    fixtures::paper_tank_step0(0.5, 1)
}

/// Surface points of a 100-cube standing on the top flange of beam `region` at `dx` along it
/// (its four sides and top; the bottom rests on the beam), as the simulation's anomaly.
fn cube_points(region: usize, dx: f64, n: usize, rng: &mut ChaCha8Rng) -> Vec<[f64; 3]> {
    let c = bay_centre(region);
    let (x0, y0, z0, s) = (c[0] + dx - 50.0, c[1] - 50.0, 300.0, 100.0);
    (0..n)
        .map(|_| {
            let (a, b) = (rng.random::<f64>() * s, rng.random::<f64>() * s);
            match rng.random_range(0..5) {
                0 => [x0 + a, y0 + b, z0 + s],
                1 => [x0, y0 + a, z0 + b],
                2 => [x0 + s, y0 + a, z0 + b],
                3 => [x0 + a, y0, z0 + b],
                _ => [x0 + a, y0 + s, z0 + b],
            }
        })
        .collect()
}

/// The directed grid's random-walk chain: from `j`, uniform over its out-neighbours and itself
/// (column-stochastic; one-way edges get probability).
pub fn random_walk(edges: &[(usize, usize)], n: usize) -> Vec<Vec<f64>> {
    let columns: Vec<Vec<f64>> = (0..n)
        .map(|j| {
            let outs: Vec<usize> = edges.iter().filter(|e| e.0 == j).map(|e| e.1).collect();
            let mut column = vec![0.0; n];
            for &i in &outs {
                column[i] = 1.0 / outs.len() as f64;
            }
            column
        })
        .collect();
    (0..n)
        .map(|i| columns.iter().map(|c| c[i]).collect())
        .collect()
}

/// (2) The tank after a (synthetic) episode: regions 0, 1, 3 and 4 inspected, 1 and 4 anomalous
/// (a cube on the top flange: its points' beliefs high, the rest low), the others still at
/// their priors; the robot in region 4 with its latest scan in grey; a plan of 9 moves; the
/// random-walk chain's widths.
pub fn tank_episode() -> Scene {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let (points, normals) = fixtures::tank_points(1);
    let mut beliefs = vec![0.0; points.len()];
    let priors = [0.5, 0.5, 0.62, 0.5, 0.5, 0.41, 0.55, 0.67, 0.35];
    let anomaly_dx = [(1, 220.0), (4, -260.0)];
    for (i, b) in beliefs.iter_mut().enumerate() {
        let region = i / POINTS_PER_BEAM;
        let p = points[i];
        *b = match region {
            0 | 3 => 0.02 + 0.06 * rng.random::<f64>(),
            1 | 4 => {
                let dx = anomaly_dx
                    .iter()
                    .find(|a| a.0 == region)
                    .map(|a| a.1)
                    .unwrap_or(0.0);
                let c = bay_centre(region);
                let d = ((p[0] - c[0] - dx).powi(2) + (p[1] - c[1]).powi(2)).sqrt();
                if d < 110.0 && p[2] > 250.0 {
                    0.93 + 0.06 * rng.random::<f64>()
                } else if d < 220.0 && p[2] > 250.0 {
                    0.55 + 0.2 * rng.random::<f64>()
                } else {
                    0.05 + 0.15 * rng.random::<f64>()
                }
            }
            r => priors[r],
        };
    }
    let members: Vec<Vec<usize>> = (0..9)
        .map(|r| (r * POINTS_PER_BEAM..(r + 1) * POINTS_PER_BEAM).collect())
        .collect();
    let entropies: Vec<f64> = members
        .iter()
        .map(|m| {
            m.iter()
                .map(|&i| binary_entropy(beliefs[i]))
                .fold(0.0, f64::max)
        })
        .collect();

    // The latest scan at region 4: 250 of the true points (beam + cube) with noise (σ² = 40).
    let mut truth: Vec<[f64; 3]> = points[4 * POINTS_PER_BEAM..5 * POINTS_PER_BEAM].to_vec();
    truth.extend(cube_points(4, -260.0, 250, &mut rng));
    let sigma = 40f64.sqrt();
    let scan: Vec<[f64; 3]> = (0..250)
        .map(|_| {
            let p = truth[rng.random_range(0..truth.len())];
            [
                p[0] + sigma * normal(&mut rng),
                p[1] + sigma * normal(&mut rng),
                p[2] + sigma * normal(&mut rng),
            ]
        })
        .collect();

    let mut graph = tank_graph(true, true);
    graph.set_entropies(&entropies);
    let edges: Vec<(usize, usize)> = graph.edges.iter().map(|e| (e.from, e.to)).collect();
    let p = random_walk(&edges, 9);
    graph.set_probabilities(|i, j| p[i][j]);
    graph.current = Some(4);
    graph.planned = vec![4, 5, 8, 7, 4, 4, 3, 6, 7, 8];
    Scene {
        points: vec![
            PointLayer::beliefs("reference", points, beliefs, fixtures::tank_point_size())
                .with_normals(normals),
            PointLayer::solid("latest scan", scan, SCAN_GREY, PointSize::World(14.0)),
        ],
        graph: Some(graph),
        title: Some("paper tank, step 7 (synthetic)".into()),
        ..Default::default()
    }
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
            let c = bay_centre(i);
            [c[0], c[1], 0.0]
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
    // Straight down on the grid, so the layout reads like SPEC 3.1's diagram.
    scene.camera.eye = Some([1500.0, -1500.0, 7800.0]);
    scene.camera.target = Some([1500.0, -1500.0, 0.0]);
    scene.camera.up = Some([0.0, 1.0, 0.0]);
    scene
}
