//! Thin adapters from the other modules' types to the scene (the renderer itself knows none of
//! them): the detector's belief cloud, the sequencer's region graph and chain, the region file.

use nalgebra::DMatrix;

use super::scene::{GraphLayer, GraphNode, PointLayer, PointSize};
use crate::io::BeliefCloud;
use crate::sequencer::RegionGraph;

/// The belief cloud as a layer coloured by belief, shaded by its normals.
pub fn belief_layer(label: impl Into<String>, cloud: &BeliefCloud, size: PointSize) -> PointLayer {
    let layer = PointLayer::beliefs(label, cloud.points.clone(), cloud.beliefs.clone(), size);
    if cloud.normals.len() == cloud.points.len() {
        layer.with_normals(cloud.normals.clone())
    } else {
        layer
    }
}

/// The region graph's nodes at `positions` (one per region), labelled by name or index, its edges,
/// and a self-loop on every region when the graph allows staying.
pub fn graph_layer(graph: &RegionGraph, positions: &[[f64; 3]]) -> GraphLayer {
    let mut edges = graph.edges();
    if graph.self_loops() {
        edges.extend((0..graph.len()).map(|i| (i, i)));
    }
    let mut layer = GraphLayer::new(positions, &edges);
    for (i, node) in layer.nodes.iter_mut().enumerate() {
        if let Some(name) = graph.name(i) {
            node.label = name.to_string();
        }
    }
    layer
}

/// Sets each edge's width from a column-stochastic chain `p` (`p[(i, j)]`: from `j` to `i`).
/// Entries outside the matrix (a chain for another graph) leave the edge without a probability.
pub fn set_chain(layer: &mut GraphLayer, p: &DMatrix<f64>) {
    for e in &mut layer.edges {
        e.probability = (e.to < p.nrows() && e.from < p.ncols()).then(|| p[(e.to, e.from)]);
    }
}

/// Region entropies (SPEC 1.5: the max over the region's points of `H(b)`) from beliefs and the
/// regions' member lists.
pub fn region_entropies(beliefs: &[f64], members: &[Vec<usize>]) -> Vec<f64> {
    members
        .iter()
        .map(|m| crate::detector::region_entropy(beliefs, m))
        .collect()
}

/// The centroid of each region's points (a drawing position for regions that have none).
pub fn region_centroids(points: &[[f64; 3]], members: &[Vec<usize>]) -> Vec<Option<[f64; 3]>> {
    members
        .iter()
        .map(|m| {
            let ps: Vec<&[f64; 3]> = m.iter().filter_map(|&i| points.get(i)).collect();
            (!ps.is_empty()).then(|| {
                let n = ps.len() as f64;
                [0, 1, 2].map(|k| ps.iter().map(|p| p[k]).sum::<f64>() / n)
            })
        })
        .collect()
}

impl GraphNode {
    /// A node at `position` labelled `label`.
    pub fn new(position: [f64; 3], label: impl Into<String>) -> Self {
        Self {
            position,
            label: label.into(),
            entropy: None,
            anchor: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tank_grid_becomes_a_graph_layer_with_loops_and_chain_widths() {
        let g = RegionGraph::tank_grid(true);
        let positions: Vec<[f64; 3]> = (0..9).map(|i| g.position(i).unwrap_or([0.0; 3])).collect();
        let mut layer = graph_layer(&g, &positions);
        let loops = layer.edges.iter().filter(|e| e.from == e.to).count();
        assert_eq!(loops, if g.self_loops() { 9 } else { 0 });
        assert_eq!(layer.edges.len() - loops, 22);
        assert!(layer.edge(1, 4).is_some() && layer.edge(4, 1).is_none());
        // A random-walk chain: from j, uniform over j's out-neighbours and itself.
        let n = 9;
        let mut p = DMatrix::zeros(n, n);
        for j in 0..n {
            let outs = g.out_neighbours(j);
            let share = 1.0 / (outs.len() + 1) as f64;
            p[(j, j)] = share;
            for &i in outs {
                p[(i, j)] = share;
            }
        }
        set_chain(&mut layer, &p);
        let e = layer.edge(1, 4).unwrap();
        assert_eq!(e.probability, Some(p[(4, 1)]));
        assert!(e.probability.unwrap() > 0.0);
    }

    #[test]
    fn entropies_and_centroids_per_region() {
        let beliefs = [0.5, 0.0, 1.0, 0.1];
        let members = vec![vec![0, 1], vec![1, 2], vec![3], vec![]];
        let h = region_entropies(&beliefs, &members);
        assert!((h[0] - std::f64::consts::LN_2).abs() < 1e-12);
        assert_eq!(h[1], 0.0);
        assert!(h[2] > 0.0 && h[2] < h[0]);
        let points = [
            [0.0, 0.0, 0.0],
            [2.0, 4.0, 6.0],
            [4.0, 0.0, 0.0],
            [1.0, 1.0, 1.0],
        ];
        let c = region_centroids(&points, &members);
        assert_eq!(c[0], Some([1.0, 2.0, 3.0]));
        assert_eq!(c[3], None);
    }
}
