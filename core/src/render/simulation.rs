//! Scenes of the simulation ([`crate::sim`]): a scenario before its first observation, and a
//! recorded episode at any step. Plain data in (a built [`Scenario`] or an [`Episode`]), a
//! [`Scene`] out.
//!
//! What is drawn:
//! - The reference points, coloured by belief (`P(anomaly)`, viridis) and shaded by their normals:
//!   at step 0 of a scenario the priors of one trial ([`Scenario::draw_trial`] for a seed and trial,
//!   the same priors `ergoscan simulate --record --seed S --trial T` starts from); for an episode
//!   the beliefs after step `N`'s observation ([`Episode::beliefs_at`]).
//! - For an episode, the scan of step `N` in neutral grey ([`SCAN_GREY`]).
//! - The region graph: a node per region at its position (for a floor plan of regions, like the
//!   paper's tank, raised to the top of its region's points and floated above the structure with a
//!   stem down to it, so discs and arrows do not hide the points); the directed edges and, when the graph allows staying, a self-loop per region. Nodes
//!   are labelled with the region's name when it fits in the disc (two characters), else with its
//!   index (the paper tank's `bay-4` is drawn as `4`).
//! - Node tint: the region entropy (SPEC 1.5), from the beliefs at step 0, from
//!   `steps[N].region_entropy` for an episode.
//! - The robot's region (`steps[N].region`; the scenario's start at step 0) ringed.
//! - The decision made after step `N`: for a planner, arrow widths from its chain
//!   (`chain_p[i][j]` = from `j` to `i`, column-stochastic; see [`crate::render::graph`] for the
//!   width scale) and its planned sequence; for a policy without a chain (random, greedy,
//!   ergodic-exact) every arrow has the same width and the "planned" route is the one move it chose
//!   (`steps[N].next`). The last step has no decision: no widths, no route.

use super::adapters;
use super::error::RenderError;
use super::scene::{GraphLayer, PointLayer, PointSize, SCAN_GREY, Scene};
use crate::detector::{ReferenceIndex, ReferenceModel};
use crate::sim::Scenario;
use crate::sim::episode::Episode;

/// Splat radius as a multiple of the median distance between neighbouring reference points: large
/// enough that randomly sampled surfaces close (at 2.2 a disc covers ~4 of its neighbours' spacings
/// squared, about 97 % of the surface), so the eye-dome lighting sees one surface per face and
/// draws its edges, not a dark speck wherever a point far behind shows through a gap.
pub const SPLAT_PER_SPACING: f64 = 2.2;
/// The scan's splats are this much smaller than the reference points' (they lie on top).
pub const SCAN_SPLAT_RATIO: f32 = 0.8;
/// Reference points sampled for the spacing estimate (evenly through the list).
const SPACING_SAMPLE: usize = 2000;

/// Labels that fit in a node's disc (longer names are replaced by the region's index).
const MAX_LABEL_CHARS: usize = 2;

/// A region as the graph layer needs it.
struct RegionView<'a> {
    name: &'a str,
    position: [f64; 3],
    members: &'a [usize],
}

/// The median distance from a reference point to its nearest neighbour (over an even sample of at
/// most 2000 points), or `None` when it is not a positive number (one point, all coincident).
pub fn median_spacing(index: &ReferenceIndex) -> Option<f64> {
    let points = &index.model().points;
    if points.len() < 2 {
        return None;
    }
    let stride = points.len().div_ceil(SPACING_SAMPLE).max(1);
    let mut d: Vec<f64> = points
        .iter()
        .step_by(stride)
        .filter_map(|p| {
            index
                .nearest_n(p, 2)
                .into_iter()
                .map(|j| {
                    let q = points[j];
                    ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
                })
                .find(|&dist| dist > 0.0)
        })
        .collect();
    if d.is_empty() {
        return None;
    }
    d.sort_by(f64::total_cmp);
    let m = d[d.len() / 2];
    (m.is_finite() && m > 0.0).then_some(m)
}

/// The default splat size of a reference model: [`SPLAT_PER_SPACING`] of its median spacing (scene
/// units), or 2 pixels when the spacing is not known.
pub fn reference_point_size(index: &ReferenceIndex) -> PointSize {
    match median_spacing(index) {
        Some(s) => PointSize::World((SPLAT_PER_SPACING * s) as f32),
        None => PointSize::Pixels(2.0),
    }
}

fn scan_size(reference: PointSize) -> PointSize {
    match reference {
        PointSize::World(r) => PointSize::World(r * SCAN_SPLAT_RATIO),
        PointSize::Pixels(r) => PointSize::Pixels(r),
    }
}

/// The axis-aligned bounds of `points` (`None` when empty).
fn points_bounds(points: &[[f64; 3]]) -> Option<([f64; 3], [f64; 3])> {
    let first = *points.first()?;
    Some(points.iter().fold((first, first), |(lo, hi), p| {
        (
            [0, 1, 2].map(|k| lo[k].min(p[k])),
            [0, 1, 2].map(|k| hi[k].max(p[k])),
        )
    }))
}

/// Regions whose positions differ in height by at most this fraction of the structure's height
/// are a floor plan (the paper's tank): their nodes float above the structure. Others (regions
/// stacked in height, like the water tank's lower and upper bays) are drawn where they are.
pub const FLOOR_PLAN_SPREAD: f64 = 0.1;

/// The graph layer: edges plus a self-loop per region when staying is allowed; nodes at the
/// regions' positions, for a floor plan ([`FLOOR_PLAN_SPREAD`]) raised to the top of their
/// region's points and floated above `bounds` (the stem shows where they belong).
fn graph_layer(
    regions: &[RegionView<'_>],
    points: &[[f64; 3]],
    edges: &[(usize, usize)],
    self_loops: bool,
    bounds: Option<([f64; 3], [f64; 3])>,
) -> GraphLayer {
    let (z_lo, z_hi) = regions
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), r| {
            (a.min(r.position[2]), b.max(r.position[2]))
        });
    let floor_plan = bounds.filter(|(lo, hi)| z_hi - z_lo <= FLOOR_PLAN_SPREAD * (hi[2] - lo[2]));
    let positions: Vec<[f64; 3]> = regions
        .iter()
        .map(|r| {
            if floor_plan.is_none() {
                return r.position;
            }
            let top = r
                .members
                .iter()
                .filter_map(|&i| points.get(i))
                .map(|p| p[2])
                .fold(f64::NEG_INFINITY, f64::max);
            [r.position[0], r.position[1], r.position[2].max(top)]
        })
        .collect();
    let mut all: Vec<(usize, usize)> = edges.iter().copied().filter(|e| e.0 != e.1).collect();
    if self_loops {
        all.extend((0..regions.len()).map(|i| (i, i)));
    }
    let mut layer = GraphLayer::new(&positions, &all);
    for (node, r) in layer.nodes.iter_mut().zip(regions) {
        if !r.name.is_empty() && r.name.chars().count() <= MAX_LABEL_CHARS {
            node.label = r.name.to_string();
        }
    }
    if let Some(b) = floor_plan {
        layer.float_above(b);
    }
    layer
}

/// The scenario before its first observation, with the priors of trial `trial` drawn from `seed`:
/// reference points coloured by the priors, node tints from them, the robot at the start region,
/// the graph with self-loops, no chain yet. `point_size` overrides the default
/// ([`reference_point_size`]).
pub fn scenario_scene(
    scenario: &Scenario,
    seed: u64,
    trial: usize,
    point_size: Option<PointSize>,
) -> Scene {
    let setup = scenario.draw_trial(seed, trial);
    let beliefs = scenario.initial_beliefs(&setup);
    let model = scenario.model();
    let size = point_size.unwrap_or_else(|| reference_point_size(&scenario.index));
    let mut scene = Scene {
        points: vec![
            PointLayer::beliefs("reference", model.points.clone(), beliefs.clone(), size)
                .with_normals(model.normals.clone()),
        ],
        title: Some(format!(
            "{}, step 0\npriors of trial {trial}, seed {seed}",
            scenario.name
        )),
        ..Default::default()
    };
    let regions: Vec<RegionView<'_>> = scenario
        .regions
        .iter()
        .map(|r| RegionView {
            name: &r.name,
            position: r.position,
            members: &r.members,
        })
        .collect();
    let members: Vec<Vec<usize>> = scenario.regions.iter().map(|r| r.members.clone()).collect();
    let mut layer = graph_layer(
        &regions,
        &model.points,
        &scenario.edges,
        scenario.self_loops,
        points_bounds(&model.points),
    );
    layer.set_entropies(&adapters::region_entropies(&beliefs, &members));
    layer.current = Some(scenario.start);
    scene.graph = Some(layer);
    scene
}

/// The last step of an episode (`None` when it has no steps).
pub fn last_step(episode: &Episode) -> Option<usize> {
    episode.steps.len().checked_sub(1)
}

/// Episode step `step`: the beliefs after its observation, its scan in grey, the graph tinted by
/// its region entropies, the robot's region, and the decision made after it (see the module doc).
/// `point_size` overrides the default ([`reference_point_size`] of the episode's points).
///
/// Errors: a step the episode does not have (naming the range it has), or an episode whose steps do
/// not fit its header (only possible for an episode that skipped [`Episode::check`]).
pub fn episode_scene(
    episode: &Episode,
    step: usize,
    point_size: Option<PointSize>,
) -> Result<Scene, RenderError> {
    let h = &episode.header;
    let sc = &h.scenario;
    let input = |reason: String| RenderError::Input {
        file: "episode".into(),
        reason,
    };
    let last = last_step(episode).ok_or_else(|| input("the episode has no steps".into()))?;
    let s = episode
        .steps
        .get(step)
        .ok_or_else(|| input(format!("step {step}: the episode has steps 0..={last}")))?;
    let beliefs = episode
        .beliefs_at(step)
        .ok_or_else(|| input(format!("step {step}: the episode has steps 0..={last}")))?;
    let size = match point_size {
        Some(s) => s,
        None => {
            let index = ReferenceIndex::new(ReferenceModel {
                points: sc.points.clone(),
                normals: sc.normals.clone(),
            })
            .map_err(|e| input(format!("reference points: {e}")))?;
            reference_point_size(&index)
        }
    };
    let mut scene = Scene {
        points: vec![
            PointLayer::beliefs("reference", sc.points.clone(), beliefs, size)
                .with_normals(sc.normals.clone()),
        ],
        ..Default::default()
    };
    if !s.scan.is_empty() {
        scene.points.push(PointLayer::solid(
            "latest scan",
            s.scan.clone(),
            SCAN_GREY,
            scan_size(size),
        ));
    }
    let bce = match s.bce_anomalous {
        Some(a) => format!("BCE all {:.3}, anomalous {a:.3}", s.bce_all),
        None => format!("BCE all {:.3}", s.bce_all),
    };
    scene.title = Some(format!(
        "{}, {}, trial {}\nstep {step}/{last}, {bce}",
        sc.name, h.policy, h.trial
    ));

    let regions: Vec<RegionView<'_>> = sc
        .regions
        .iter()
        .map(|r| RegionView {
            name: &r.name,
            position: r.position,
            members: &r.members,
        })
        .collect();
    let edges: Vec<(usize, usize)> = sc.graph.edges.iter().map(|e| (e[0], e[1])).collect();
    // The bounds of the reference points only: a scan's noisy outliers must not lift the nodes.
    let bounds = points_bounds(&sc.points);
    let mut layer = graph_layer(&regions, &sc.points, &edges, sc.graph.self_loops, bounds);
    layer.set_entropies(&s.region_entropy);
    layer.current = Some(s.region);
    let n = sc.regions.len();
    if let Some(plan) = &s.plan {
        if let Some(p) = &plan.chain_p {
            if p.len() != n || p.iter().any(|row| row.len() != n) {
                return Err(input(format!(
                    "step {step}: chain_p is not {n}x{n} for {n} regions"
                )));
            }
            layer.set_probabilities(|i, j| p[i][j]);
        }
        layer.planned = plan.sequence.clone();
    } else if let Some(next) = s.next {
        layer.planned = vec![s.region, next];
    }
    scene.graph = Some(layer);
    scene.validate()?;
    Ok(scene)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::episode;
    use crate::sim::scenario::{Scenario, paper_tank};
    use crate::sim::{ErgodicOptions, MethodName, PolicySpec};

    fn tank(directed: bool) -> Scenario {
        Scenario::build(&paper_tank(directed), "builtin", None).unwrap()
    }

    #[test]
    fn a_scenario_at_step_0_shows_one_trials_priors_on_the_plus_y_grid() {
        let s = tank(false);
        let scene = scenario_scene(&s, 1, 0, None);
        scene.validate().unwrap();
        let setup = s.draw_trial(1, 0);
        let layer = &scene.points[0];
        assert_eq!(layer.positions.len(), 4500);
        let crate::render::PointColour::Belief(b) = &layer.colour else {
            panic!("beliefs expected")
        };
        for (r, region) in s.regions.iter().enumerate() {
            assert!(region.members.iter().all(|&i| b[i] == setup.priors[r]));
        }
        let g = scene.graph.as_ref().unwrap();
        // Row r at +1500 r, as the sequencer's tank grid; raised to the beam's top (300), floated.
        assert_eq!(g.nodes[4].anchor, Some([1500.0, 1500.0, 300.0]));
        assert_eq!(g.nodes[7].anchor, Some([1500.0, 3000.0, 300.0]));
        assert!(g.nodes[4].position[2] > 300.0);
        assert_eq!(g.nodes[4].label, "4");
        // 24 directed edges of the undirected grid and 9 self-loops.
        assert_eq!(g.edges.len(), 24 + 9);
        assert!(g.edge(4, 4).is_some() && g.edge(4, 1).is_some());
        assert_eq!(g.current, Some(0));
        assert!(g.planned.is_empty());
        let h = crate::detector::point_entropy(setup.priors[2]);
        assert!((g.nodes[2].entropy.unwrap() - h).abs() < 1e-12);
        assert!(scene.title.as_deref().unwrap().contains("trial 0, seed 1"));
        // 2.2 spacings of 500 points on a beam: splats that close its faces.
        let PointSize::World(r) = layer.size else {
            panic!("world-sized splats expected")
        };
        assert!((34.0..85.0).contains(&r), "{r}");
    }

    #[test]
    fn an_episode_step_draws_its_beliefs_scan_chain_and_plan() {
        let s = tank(true);
        let policy = PolicySpec::Ergodic(ErgodicOptions {
            method: MethodName::Mh,
            rollouts: 100,
            ..ErgodicOptions::default()
        });
        let ep = episode::record(&s, &policy, 3, 0, 3).unwrap();
        let scene = episode_scene(&ep, 1, None).unwrap();
        let st = &ep.steps[1];
        let crate::render::PointColour::Belief(b) = &scene.points[0].colour else {
            panic!()
        };
        assert_eq!(*b, ep.beliefs_at(1).unwrap());
        assert_eq!(scene.points[1].positions, st.scan);
        let g = scene.graph.as_ref().unwrap();
        assert!(g.edge(1, 4).is_some() && g.edge(4, 1).is_none());
        let p = st.plan.as_ref().unwrap().chain_p.as_ref().unwrap();
        // The edge 1 -> 4 carries P[4][1] (from 1 to 4); the loop at 4 carries P[4][4].
        assert_eq!(g.edge(1, 4).unwrap().probability, Some(p[4][1]));
        assert_eq!(g.edge(4, 4).unwrap().probability, Some(p[4][4]));
        assert_eq!(g.current, Some(st.region));
        assert_eq!(g.planned, st.plan.as_ref().unwrap().sequence);
        for (node, &h) in g.nodes.iter().zip(&st.region_entropy) {
            assert_eq!(node.entropy, Some(h));
        }
        let title = scene.title.unwrap();
        assert!(
            title.starts_with("paper-tank-directed, ergodic-mh, trial 0\nstep 1/3, BCE all"),
            "{title}"
        );
        // The last step has no decision: no widths, no route.
        let end = episode_scene(&ep, 3, None).unwrap();
        let g = end.graph.unwrap();
        assert!(g.edges.iter().all(|e| e.probability.is_none()));
        assert!(g.planned.is_empty());
        let e = episode_scene(&ep, 4, None).unwrap_err().to_string();
        assert!(e.contains("step 4: the episode has steps 0..=3"), "{e}");
    }

    #[test]
    fn stacked_regions_stay_where_they_are_a_floor_plan_floats() {
        let points = [
            [0.0, 0.0, 0.0],
            [0.0, 0.0, 1.0],
            [0.0, 0.0, 4.0],
            [1.0, 0.0, 5.0],
        ];
        let (low, high) = ([0usize, 1], [2usize, 3]);
        let stacked = [
            RegionView {
                name: "lower",
                position: [0.0, 0.0, 0.5],
                members: &low,
            },
            RegionView {
                name: "U",
                position: [0.5, 0.0, 4.5],
                members: &high,
            },
        ];
        let bounds = points_bounds(&points);
        let g = graph_layer(&stacked, &points, &[(0, 1), (1, 0)], false, bounds);
        assert_eq!(g.nodes[0].position, [0.0, 0.0, 0.5]);
        assert_eq!(g.nodes[1].position, [0.5, 0.0, 4.5]);
        assert!(g.nodes.iter().all(|n| n.anchor.is_none()));
        // Long names become the index, short ones stay.
        assert_eq!(
            (g.nodes[0].label.as_str(), g.nodes[1].label.as_str()),
            ("0", "U")
        );
        assert_eq!(g.edges.len(), 2);
        // Side by side at one height: raised to their tops, floated above the bounds (top 5 plus
        // 0.3 of the height 5).
        let side = [
            RegionView {
                position: [0.0, 0.0, 0.0],
                ..stacked[0]
            },
            RegionView {
                position: [1.0, 0.0, 0.0],
                ..stacked[1]
            },
        ];
        let g = graph_layer(&side, &points, &[(0, 1), (1, 0)], true, bounds);
        assert_eq!(g.nodes[0].anchor, Some([0.0, 0.0, 1.0]));
        assert_eq!(g.nodes[1].anchor, Some([1.0, 0.0, 5.0]));
        assert!((g.nodes[1].position[2] - 6.5).abs() < 1e-12);
        assert_eq!(g.edges.len(), 4);
    }

    #[test]
    fn a_policy_without_a_chain_shows_its_one_move_at_even_widths() {
        let s = tank(false);
        let ep = episode::record(&s, &PolicySpec::Greedy, 3, 0, 2).unwrap();
        let scene = episode_scene(&ep, 0, Some(PointSize::Pixels(2.0))).unwrap();
        let g = scene.graph.unwrap();
        assert!(g.edges.iter().all(|e| e.probability.is_none()));
        assert_eq!(g.planned, vec![0, ep.steps[0].next.unwrap()]);
        assert_eq!(scene.points[0].size, PointSize::Pixels(2.0));
    }
}
