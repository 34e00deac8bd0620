//! The tree against brute force, on inputs with many exact ties (grids, duplicates, planes).

use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::search::Neighbours;
use super::{KdTree, LEAF, dist2};

/// Brute force: the `c` nearest of `pts` to `q` by `(dist2, index)`, skipping index `skip`.
fn brute(pts: &[[f64; 3]], q: &[f64; 3], c: usize, skip: Option<usize>) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..pts.len()).filter(|&i| Some(i) != skip).collect();
    // a stable sort keeps equal distances in index order
    idx.sort_by(|&a, &b| dist2(&pts[a], q).total_cmp(&dist2(&pts[b], q)));
    idx.truncate(c);
    idx
}

fn ids(tree: &KdTree, row: &[u32]) -> Vec<usize> {
    row.iter().map(|&t| tree.id(t as usize) as usize).collect()
}

/// Every point's `c` nearest other points (all-kNN through leaf groups) and the `c` nearest
/// points of a second set, both against brute force.
fn check(pts: &[[f64; 3]], queries: &[[f64; 3]], c: usize) {
    let tree = KdTree::new(pts);
    assert_eq!(tree.len(), pts.len());
    let mut seen: Vec<u32> = tree.ids().to_vec();
    seen.sort_unstable();
    assert_eq!(seen, (0..pts.len() as u32).collect::<Vec<_>>());
    for t in 0..tree.len() {
        assert_eq!(tree.point(t), pts[tree.id(t) as usize]);
        // the descent towards a point ends in a real leaf (never a padding one); the searches
        // below start there and stay exact
        assert!(tree.leaf_towards(&tree.point(t)) < tree.leaves());
    }
    let mut nb = Neighbours::new(c);
    for leaf in 0..tree.leaves() {
        nb.of_leaf(&tree, leaf, &tree, true);
        for (j, t) in tree.leaf_range(leaf).enumerate() {
            let i = tree.id(t) as usize;
            assert_eq!(
                ids(&tree, nb.row(j)),
                brute(pts, &pts[i], c, Some(i)),
                "all-kNN of point {i}"
            );
        }
    }
    let qtree = KdTree::new(queries);
    for leaf in 0..qtree.leaves() {
        nb.of_leaf(&qtree, leaf, &tree, false);
        for (j, t) in qtree.leaf_range(leaf).enumerate() {
            let q = queries[qtree.id(t) as usize];
            assert_eq!(
                ids(&tree, nb.row(j)),
                brute(pts, &q, c, None),
                "query {q:?}"
            );
        }
    }
    for q in queries.iter().take(50) {
        nb.of_points(std::slice::from_ref(q), &tree);
        assert_eq!(ids(&tree, nb.row(0)), brute(pts, q, c, None));
        let r2 = 0.3;
        let mut got: Vec<usize> = tree
            .within(q, r2)
            .into_iter()
            .map(|t| tree.id(t) as usize)
            .collect();
        got.sort_unstable();
        let want: Vec<usize> = (0..pts.len())
            .filter(|&i| dist2(&pts[i], q) <= r2)
            .collect();
        assert_eq!(got, want);
    }
}

fn grid(n: usize, step: f64) -> Vec<[f64; 3]> {
    let mut v = Vec::new();
    for i in 0..n {
        for j in 0..n {
            v.push([i as f64 * step, j as f64 * step, 0.0]);
        }
    }
    v
}

#[test]
fn random_cloud_matches_brute_force() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let pts: Vec<[f64; 3]> = (0..700)
        .map(|_| {
            [
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            ]
        })
        .collect();
    let qs: Vec<[f64; 3]> = (0..300)
        .map(|_| {
            [
                rng.random_range(-1.5..1.5),
                rng.random_range(-1.5..1.5),
                rng.random_range(-1.5..1.5),
            ]
        })
        .collect();
    for c in [1, 4, 9] {
        check(&pts, &qs, c);
    }
}

#[test]
fn grids_break_ties_by_index() {
    // A planar grid: every interior point has 4 neighbours at exactly the same distance, and
    // the queries at cell centres and on grid points tie 4 and 5 ways.
    let pts = grid(23, 0.5);
    let mut qs = Vec::new();
    for i in 0..12 {
        for j in 0..12 {
            qs.push([i as f64 + 0.25, j as f64 + 0.25, 0.0]);
            qs.push([i as f64, j as f64 * 0.5, 0.0]);
            qs.push([i as f64 * 0.5, j as f64 * 0.5, 0.7]);
        }
    }
    for c in [1, 2, 4, 5, 8] {
        check(&pts, &qs, c);
    }
    // a 3-D lattice, tilted so that no axis is special
    let mut lat = Vec::new();
    for i in 0..9 {
        for j in 0..9 {
            for k in 0..9 {
                let (a, b, c) = (i as f64, j as f64, k as f64);
                lat.push([a + 0.5 * b, b - 0.25 * c, c]);
            }
        }
    }
    check(&lat, &qs, 6);
}

#[test]
fn duplicates_and_tiny_sets() {
    let dup = vec![[1.0, 2.0, 3.0]; 30];
    check(&dup, &[[1.0, 2.0, 3.0], [0.0; 3]], 4);
    let mut mixed = vec![[0.0; 3]; 9];
    mixed.extend(grid(4, 1.0));
    mixed.extend(vec![[1.0, 1.0, 0.0]; 5]);
    check(&mixed, &[[1.0, 1.0, 0.0], [0.5, 0.5, 0.0]], 7);
    for n in [0usize, 1, 2, LEAF - 1, LEAF, LEAF + 1, 3 * LEAF + 2] {
        let pts: Vec<[f64; 3]> = (0..n).map(|i| [i as f64, (i % 3) as f64, 0.0]).collect();
        check(&pts, &[[0.2, 0.1, 0.0], [5.0, 5.0, 5.0]], 3);
    }
}

#[test]
fn thin_planes_of_any_orientation() {
    // Noisy axis-aligned and tilted walls, the geometry CAD scans are made of.
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let mut pts = Vec::new();
    for _ in 0..400 {
        let (s, t): (f64, f64) = (rng.random_range(0.0..2.0), rng.random_range(0.0..1.0));
        let e = rng.random_range(-1e-3..1e-3);
        pts.push([s, t, e]);
        pts.push([e, s, t]);
        pts.push([s, s + e, t]);
    }
    let qs: Vec<[f64; 3]> = pts
        .iter()
        .step_by(7)
        .map(|p| [p[0], p[1], p[2] + 0.01])
        .collect();
    check(&pts, &qs, 4);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn small_integer_clouds_match_brute_force(
        raw in prop::collection::vec(prop::array::uniform3(-3i8..4), 1..120),
        qraw in prop::collection::vec(prop::array::uniform3(-4i8..5), 1..20),
        c in 1usize..12,
    ) {
        // integer coordinates: ties everywhere
        let pts: Vec<[f64; 3]> = raw.iter().map(|p| p.map(|v| v as f64)).collect();
        let qs: Vec<[f64; 3]> = qraw.iter().map(|p| p.map(|v| v as f64 * 0.5)).collect();
        check(&pts, &qs, c);
    }
}

#[test]
fn stored_boxes_contain_their_points_and_round_outward_by_one_f32_step() {
    use super::{Aabb, StoredBox};
    // Coordinates that f32 cannot hold (so every bound rounds), near 0, huge and infinite.
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let pts: Vec<[f64; 3]> = (0..5000)
        .map(|_| {
            [
                rng.random_range(-1.0..1.0) * 1e-30,
                rng.random_range(-1e6..1e6) + 0.1,
                rng.random_range(-1e300..1e300),
            ]
        })
        .collect();
    let tree = KdTree::new(&pts);
    for j in 0..tree.leaves() {
        let b = tree.leaf_box(j);
        for t in tree.leaf_range(j) {
            let p = tree.point(t);
            for a in 0..3 {
                assert!(b.lo[a] <= p[a] && p[a] <= b.hi[a], "leaf {j} axis {a}");
            }
        }
    }
    // every inner box contains its children's
    for i in 1..(1usize << tree.depth) {
        let (b, l, r) = (
            tree.node_box(i),
            tree.node_box(2 * i),
            tree.node_box(2 * i + 1),
        );
        for a in 0..3 {
            assert!(b.lo[a] <= l.lo[a].min(r.lo[a]) && b.hi[a] >= l.hi[a].max(r.hi[a]));
        }
    }
    // outward by at most one f32 step; exact where f32 holds the value; ±∞ kept
    let exact = Aabb {
        lo: [0.1, 0.5, f64::NEG_INFINITY],
        hi: [0.1, 1e300, -1e300],
    };
    let s = StoredBox::from_exact(&exact).get();
    // 0.1 lies strictly between two neighbouring f32 values: lo is the lower, hi the upper
    assert!(s.lo[0] < 0.1 && f64::from((s.lo[0] as f32).next_up()) > 0.1);
    assert!(s.hi[0] > 0.1 && f64::from((s.hi[0] as f32).next_down()) < 0.1);
    assert_eq!((s.lo[1], s.hi[1]), (0.5, f64::INFINITY));
    assert_eq!((s.lo[2], s.hi[2]), (f64::NEG_INFINITY, -(f32::MAX as f64)));
    assert_eq!(StoredBox::from_exact(&Aabb::EMPTY).get(), Aabb::EMPTY);
}

#[test]
fn a_row_of_candidates_gives_its_worst_and_sorts_from_any_order() {
    // every order of four keys (the network) and of three and six (the general sort)
    fn orders(v: Vec<u128>) -> Vec<Vec<u128>> {
        if v.len() <= 1 {
            return vec![v];
        }
        let mut out = Vec::new();
        for i in 0..v.len() {
            let mut rest = v.clone();
            let x = rest.remove(i);
            for mut o in orders(rest) {
                o.insert(0, x);
                out.push(o);
            }
        }
        out
    }
    // keys apart in the high half (the distance) and, at one distance, in the low half alone
    let keys = [
        1u128 << 64 | 9,
        1 << 64 | 10,
        2 << 64,
        2 << 64 | 3,
        5 << 64 | 1,
        7 << 64,
    ];
    for n in [3, 4, 6] {
        let want = keys[..n].to_vec();
        for mut row in orders(want.clone()) {
            // the largest and where it is (the four-key tournament, the loop for the others)
            let slot = row.iter().position(|&k| k == want[n - 1]).unwrap();
            assert_eq!(super::search::worst_of(&row), (want[n - 1], slot));
            super::search::sort_small(&mut row);
            assert_eq!(row, want);
        }
    }
}
