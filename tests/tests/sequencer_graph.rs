//! Region graphs: the format document's example file, built-ins through the JSON format, random graphs.

use ergoscan_core::sequencer::{GraphError, RegionGraph};
use std::path::Path;

#[test]
fn readme_example_is_the_directed_tank_grid() {
    let readme = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/FORMATS.md");
    let text = std::fs::read_to_string(&readme).expect("docs/FORMATS.md");
    let section = text
        .find("## Region graph (JSON)")
        .expect("the graph format section");
    let start = text[section..].find("```json").expect("a json block") + section + "```json".len();
    let end = text[start..].find("```").expect("end of block") + start;
    let graph = RegionGraph::from_json(&text[start..end]).expect("the documented example parses");
    assert_eq!(graph.edges(), RegionGraph::tank_grid(true).edges());
}

#[test]
fn built_ins_round_trip_through_json() {
    for graph in [
        RegionGraph::tank_grid(false),
        RegionGraph::tank_grid(true),
        RegionGraph::grid(4, 5).unwrap(),
        RegionGraph::random(10, 0.3, 0.5, 1)
            .unwrap()
            .with_self_loops(false),
    ] {
        assert_eq!(RegionGraph::from_json(&graph.to_json()).unwrap(), graph);
    }
}

#[test]
fn random_graphs_are_strongly_connected_and_seeded() {
    for seed in 0..50 {
        let g = RegionGraph::random(9, 0.25, 0.7, seed).unwrap();
        for a in 0..9 {
            assert!(g.distances_from(a).iter().all(|&d| d != usize::MAX));
        }
        assert_eq!(g, RegionGraph::random(9, 0.25, 0.7, seed).unwrap());
    }
}

#[test]
fn one_way_ring_with_a_spur_names_both_sides() {
    // 0 -> 1 -> 2 -> 0 plus 3 -> 0: region 3 is never reached; it can leave.
    let err = RegionGraph::new(4, &[(0, 1), (1, 2), (2, 0), (3, 0)], true).unwrap_err();
    match err {
        GraphError::NotStronglyConnected {
            unreachable,
            cannot_return,
            ..
        } => {
            assert_eq!(unreachable, vec![3]);
            assert!(cannot_return.is_empty());
        }
        other => panic!("{other:?}"),
    }
}
