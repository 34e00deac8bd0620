//! Built-in graphs: the paper's 3×3 tank grid (SPEC 3.1) and the families with known fastest-mixing
//! chains (paths, stars, cycles, complete graphs) and square grids, for tests and benchmarks.
//! All have self-loops; switch them off with [`RegionGraph::with_self_loops`].

use super::{GraphError, Region, RegionGraph};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Distance between neighbouring bay centres of the tank grid (model units, SPEC 3.1).
pub const TANK_BAY_SPACING: f64 = 1500.0;

impl RegionGraph {
    /// The 9-region tank graph of SPEC 3.1: a 3×3 grid numbered row by row, bay centres
    /// [`TANK_BAY_SPACING`] apart (`[1500·col, 1500·row, 0]`). `directed` makes `1 -> 4` and
    /// `6 -> 7` one-way.
    pub fn tank_grid(directed: bool) -> Self {
        let mut edges = Vec::new();
        for (a, b) in grid_pairs(3, 3) {
            edges.push((a, b));
            let one_way = directed && ((a, b) == (1, 4) || (a, b) == (6, 7));
            if !one_way {
                edges.push((b, a));
            }
        }
        let regions = (0..9)
            .map(|i| Region {
                name: None,
                position: Some([
                    TANK_BAY_SPACING * (i % 3) as f64,
                    TANK_BAY_SPACING * (i / 3) as f64,
                    0.0,
                ]),
            })
            .collect();
        // The grid is strongly connected in both versions.
        Self::with_regions(regions, &edges, true).expect("the tank grid is a valid graph")
    }

    /// The path `0 - 1 - … - (n−1)`.
    pub fn path(n: usize) -> Result<Self, GraphError> {
        undirected(n, (1..n).map(|i| (i - 1, i)).collect())
    }

    /// The star with centre 0 and leaves `1..n`.
    pub fn star(n: usize) -> Result<Self, GraphError> {
        undirected(n, (1..n).map(|i| (0, i)).collect())
    }

    /// The cycle `0 - 1 - … - (n−1) - 0` (for `n ≤ 2`, the path).
    pub fn cycle(n: usize) -> Result<Self, GraphError> {
        let mut pairs: Vec<(usize, usize)> = (1..n).map(|i| (i - 1, i)).collect();
        if n >= 3 {
            pairs.push((n - 1, 0));
        }
        undirected(n, pairs)
    }

    /// The complete graph on `n` regions.
    pub fn complete(n: usize) -> Result<Self, GraphError> {
        undirected(
            n,
            (0..n)
                .flat_map(|a| (a + 1..n).map(move |b| (a, b)))
                .collect(),
        )
    }

    /// The `rows × cols` grid numbered row by row, neighbours joined both ways, with positions
    /// [`TANK_BAY_SPACING`] apart as for the tank grid.
    pub fn grid(rows: usize, cols: usize) -> Result<Self, GraphError> {
        let n = rows * cols;
        let regions = (0..n)
            .map(|i| Region {
                name: None,
                position: Some([
                    TANK_BAY_SPACING * (i % cols.max(1)) as f64,
                    TANK_BAY_SPACING * (i / cols.max(1)) as f64,
                    0.0,
                ]),
            })
            .collect();
        let edges: Vec<(usize, usize)> = grid_pairs(rows, cols)
            .into_iter()
            .flat_map(|(a, b)| [(a, b), (b, a)])
            .collect();
        Self::with_regions(regions, &edges, true)
    }
}

impl RegionGraph {
    /// A random strongly connected graph on `n` regions (seeded): a random spanning tree joined both
    /// ways, plus every other pair with probability `density`, which is one-way (random direction)
    /// with probability `one_way`. For tests and solver cross-checks.
    pub fn random(n: usize, density: f64, one_way: f64, seed: u64) -> Result<Self, GraphError> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut tree = std::collections::HashSet::new();
        let mut edges = Vec::new();
        for b in 1..n {
            let a = rng.random_range(0..b);
            tree.insert((a, b));
            edges.push((a, b));
            edges.push((b, a));
        }
        for a in 0..n {
            for b in a + 1..n {
                if tree.contains(&(a, b)) || rng.random::<f64>() >= density {
                    continue;
                }
                if rng.random::<f64>() < one_way {
                    if rng.random::<bool>() {
                        edges.push((a, b));
                    } else {
                        edges.push((b, a));
                    }
                } else {
                    edges.push((a, b));
                    edges.push((b, a));
                }
            }
        }
        RegionGraph::new(n, &edges, true)
    }
}

/// Neighbouring pairs `(a, b)`, `a < b`, of a `rows × cols` grid numbered row by row.
fn grid_pairs(rows: usize, cols: usize) -> Vec<(usize, usize)> {
    let mut pairs = Vec::new();
    for r in 0..rows {
        for c in 0..cols {
            let i = r * cols + c;
            if c + 1 < cols {
                pairs.push((i, i + 1));
            }
            if r + 1 < rows {
                pairs.push((i, i + cols));
            }
        }
    }
    pairs
}

fn undirected(n: usize, pairs: Vec<(usize, usize)>) -> Result<RegionGraph, GraphError> {
    let edges: Vec<(usize, usize)> = pairs
        .into_iter()
        .flat_map(|(a, b)| [(a, b), (b, a)])
        .collect();
    RegionGraph::new(n, &edges, true)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tank_grid_matches_spec() {
        let g = RegionGraph::tank_grid(false);
        assert_eq!(g.len(), 9);
        assert_eq!(g.edges().len(), 24);
        assert!(g.is_undirected());
        for (a, b) in [
            (0, 1),
            (1, 2),
            (3, 4),
            (4, 5),
            (6, 7),
            (7, 8),
            (0, 3),
            (3, 6),
            (1, 4),
            (4, 7),
            (2, 5),
            (5, 8),
        ] {
            assert!(g.is_two_way(a, b), "{a}-{b}");
        }
        assert_eq!(g.position(5), Some([3000.0, 1500.0, 0.0]));
        let d = RegionGraph::tank_grid(true);
        assert_eq!(d.edges().len(), 22);
        assert!(d.has_edge(1, 4) && !d.has_edge(4, 1));
        assert!(d.has_edge(6, 7) && !d.has_edge(7, 6));
        assert!(d.is_two_way(0, 1));
    }

    #[test]
    fn families() {
        assert_eq!(RegionGraph::path(5).unwrap().edges().len(), 8);
        assert_eq!(
            RegionGraph::star(5).unwrap().out_neighbours(0),
            &[1, 2, 3, 4]
        );
        assert_eq!(RegionGraph::cycle(6).unwrap().edges().len(), 12);
        assert_eq!(RegionGraph::cycle(2).unwrap().edges().len(), 2);
        assert_eq!(RegionGraph::complete(4).unwrap().edges().len(), 12);
        let g = RegionGraph::grid(4, 4).unwrap();
        assert_eq!(g.edges().len(), 2 * 24);
        assert_eq!(
            RegionGraph::grid(3, 3).unwrap().edges(),
            RegionGraph::tank_grid(false).edges()
        );
        assert_eq!(RegionGraph::path(0), Err(GraphError::Empty));
        assert_eq!(RegionGraph::path(1).unwrap().len(), 1);
        let r = RegionGraph::random(12, 0.3, 0.5, 7).unwrap();
        assert_eq!(r, RegionGraph::random(12, 0.3, 0.5, 7).unwrap());
        assert!(r.edges().len() >= 22);
    }
}
