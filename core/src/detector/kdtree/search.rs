//! Exact searches: the `c` nearest points of a tree for a group of up to [`LEAF`] query points
//! (one traversal for the group), and the points within a radius.
//!
//! Order: by squared distance [`dist2`], ties by the point's index in the caller's slice (the
//! tree's `id`), lowest first. Pruning drops a node only when its box's lower bound is strictly
//! greater than the current `c`-th distance, so a tie with a lower index is never missed.

use std::hint::select_unpredictable;

use super::{Aabb, KdTree, LEAF, dist2};

/// Enough for any tree of at most `u32::MAX` points: a depth-first search holds at most one
/// pending sibling per level plus the node being expanded.
const STACK: usize = 64;

/// A candidate neighbour packed into one integer that orders as `(d2, id)`: the bits of the
/// squared distance (non-negative, so its bit pattern orders like its value; `+∞` too), the
/// point's id, then its tree position (which never decides: ids are distinct).
#[inline]
fn pack(d2: f64, id: u32, pos: usize) -> u128 {
    ((d2.to_bits() as u128) << 64) | ((id as u128) << 32) | pos as u128
}

/// Above every packed candidate at a distance up to `+∞` and below every NaN one (padding
/// slots and a query's own slot have NaN distances, whose bit patterns are larger): the
/// threshold a candidate must be below while a query has fewer than `c`.
const OPEN: u128 = (0x7FF0_0000_0000_0001u128) << 64;

/// The `c` nearest target points of each query point of a group (reused between groups).
#[derive(Debug, Clone)]
pub(crate) struct Neighbours {
    c: usize,
    m: usize,
    /// Query coordinates (slots past `m` are unused).
    qx: [f64; LEAF],
    qy: [f64; LEAF],
    qz: [f64; LEAF],
    /// Target position each query point skips (itself, when the target is its own tree).
    skip: [usize; LEAF],
    len: [usize; LEAF],
    /// The `c`-th distance found so far (`+∞` until `c` are found).
    worst: [f64; LEAF],
    /// The `c`-th candidate found so far ([`OPEN`] until `c` are found): a new one must be
    /// below it.
    worst_key: [u128; LEAF],
    /// Where in its row the `c`-th candidate is (meaningful once `c` are found).
    worst_slot: [usize; LEAF],
    /// A target leaf to scan before the traversal (`usize::MAX`: none): the group's own leaf
    /// in an all-kNN search, the target leaf nearest the group's centre in a search of another
    /// tree ([`KdTree::leaf_towards`]), else the leaf of the previous group's first answer.
    /// Scanning it first gives the traversal a tight bound from the start; it changes no
    /// result.
    hint: usize,
    /// Per query point, `c` packed candidates ([`pack`]): in no order while a search runs
    /// (kept sorted, each insertion shifted 2-3 keys on a branch that went either way: 8.6
    /// insertions a point of a 1M-point scan's all-kNN, a fifth of its instructions and a third
    /// of its mispredicted branches), ascending once it ends.
    keys: Vec<u128>,
    /// Per query point, the tree positions of its candidates (filled when a search ends).
    pos: Vec<u32>,
    /// The depth-first search's pending nodes with their boxes' distances, kept between
    /// searches (made afresh, its 1 KB were set to zero on every call: 1.4 % of a search's
    /// instructions).
    stack: Box<[(usize, f64); STACK]>,
}

impl Neighbours {
    /// Searches for `c ≥ 1` neighbours per query point.
    pub fn new(c: usize) -> Self {
        let c = c.max(1);
        Neighbours {
            c,
            m: 0,
            qx: [0.0; LEAF],
            qy: [0.0; LEAF],
            qz: [0.0; LEAF],
            skip: [usize::MAX; LEAF],
            len: [0; LEAF],
            worst: [f64::INFINITY; LEAF],
            worst_key: [OPEN; LEAF],
            worst_slot: [0; LEAF],
            hint: usize::MAX,
            keys: vec![0; LEAF * c],
            pos: vec![0; LEAF * c],
            stack: Box::new([(0, 0.0); STACK]),
        }
    }

    fn set_query(&mut self, j: usize, p: [f64; 3], skip: usize) {
        self.qx[j] = p[0];
        self.qy[j] = p[1];
        self.qz[j] = p[2];
        self.skip[j] = skip;
    }

    /// The neighbours in `target` of the points of leaf `leaf` of `queries`. With `same`
    /// (`target` is `queries`), each point's own position is skipped.
    pub fn of_leaf(&mut self, queries: &KdTree, leaf: usize, target: &KdTree, same: bool) {
        let range = queries.leaf_range(leaf);
        self.m = range.len();
        for (j, t) in range.enumerate() {
            self.set_query(j, queries.point(t), if same { t } else { usize::MAX });
        }
        let group = queries.leaf_box(leaf);
        self.hint = if same {
            leaf
        } else {
            target.leaf_towards(&group.centre())
        };
        self.run(&group, target);
    }

    /// The neighbours in `target` of up to [`LEAF`] arbitrary points.
    pub fn of_points(&mut self, points: &[[f64; 3]], target: &KdTree) {
        assert!(points.len() <= LEAF, "at most LEAF query points");
        self.m = points.len();
        let mut b = Aabb::EMPTY;
        for (j, p) in points.iter().enumerate() {
            self.set_query(j, *p, usize::MAX);
            b.grow(*p);
        }
        self.run(&b, target);
    }

    /// Target tree positions of query point `j`'s neighbours, nearest first (fewer than `c`
    /// only when the target has fewer points).
    #[inline]
    pub fn row(&self, j: usize) -> &[u32] {
        &self.pos[j * self.c..j * self.c + self.len[j]]
    }

    fn run(&mut self, group: &Aabb, target: &KdTree) {
        self.len[..self.m].fill(0);
        self.worst = [f64::INFINITY; LEAF];
        self.worst_key = [OPEN; LEAF];
        if target.len() == 0 || self.m == 0 {
            return;
        }
        let mut bound = f64::INFINITY;
        let hint = self.hint;
        if hint < target.leaves() {
            // Bottom-up from the hint leaf: every other leaf lies in exactly one sibling of a
            // node on the hint's path to the root, so searching those siblings, nearest level
            // first, examines what a search from the root would (the same pruning rule, and
            // the order never decides a result), without descending the path again.
            if !self.fill_from_own_leaf(target, hint) {
                self.scan_leaf(target, hint);
            }
            bound = self.bound();
            let mut node = (1usize << target.depth) + hint;
            while node > 1 {
                let sibling = node ^ 1;
                let lb = group.dist2_to_box(&target.node_box(sibling));
                if lb <= bound {
                    bound = self.descend(group, target, sibling, lb, bound);
                }
                node >>= 1;
            }
        } else {
            let lb = group.dist2_to_box(&target.node_box(1));
            self.descend(group, target, 1, lb, bound);
        }
        for j in 0..self.m {
            let base = j * self.c;
            let row = &mut self.keys[base..base + self.len[j]];
            sort_small(row);
            for i in base..base + self.len[j] {
                self.pos[i] = self.keys[i] as u32;
            }
        }
        if self.len[0] > 0 {
            self.hint = self.pos[0] as usize / LEAF;
        }
    }

    /// Searches the subtree of `root` (whose box is `lb` from the group) depth-first, nearer
    /// child first, skipping every node whose box is farther than the bound; returns the bound.
    fn descend(
        &mut self,
        group: &Aabb,
        target: &KdTree,
        root: usize,
        lb: f64,
        mut bound: f64,
    ) -> f64 {
        let first_leaf = 1usize << target.depth;
        let hint = self.hint;
        self.stack[0] = (root, lb);
        let mut sp = 1;
        while sp > 0 {
            sp -= 1;
            let (node, lb) = self.stack[sp];
            if lb > bound {
                continue;
            }
            if node >= first_leaf {
                // (padding leaves past the last point are empty)
                let leaf = node - first_leaf;
                if leaf < target.leaves() && leaf != hint {
                    self.scan_leaf(target, leaf);
                    bound = self.bound();
                }
                continue;
            }
            let (l, r) = (2 * node, 2 * node + 1);
            let (dl, dr) = (
                group.dist2_to_box(&target.node_box(l)),
                group.dist2_to_box(&target.node_box(r)),
            );
            // The nearer child goes on top, so it is searched first.
            let (near, dn, far, df) = if dl <= dr {
                (l, dl, r, dr)
            } else {
                (r, dr, l, dl)
            };
            if df <= bound {
                self.stack[sp] = (far, df);
                sp += 1;
            }
            if dn <= bound {
                self.stack[sp] = (near, dn);
                sp += 1;
            }
        }
        bound
    }

    /// The largest `c`-th distance of the group.
    #[inline]
    fn bound(&self) -> f64 {
        let mut b = 0.0;
        for &w in &self.worst[..self.m] {
            b = if w > b { w } else { b };
        }
        b
    }

    #[inline]
    fn scan_leaf(&mut self, target: &KdTree, leaf: usize) {
        let b = target.leaf_box(leaf);
        // the box test of all query slots at once (it vectorises)
        let mut near = [0.0; LEAF];
        for (j, n) in near.iter_mut().enumerate() {
            *n = b.dist2_to_point(&[self.qx[j], self.qy[j], self.qz[j]]);
        }
        let block = target.leaf_block(leaf);
        let ids = target.leaf_ids(leaf);
        let first = leaf * LEAF;
        // (`m ≤ LEAF` always; said so, the slots' indexing needs no bounds checks)
        for j in 0..self.m.min(LEAF) {
            if near[j] > self.worst[j] {
                continue;
            }
            // Padding slots have NaN distances; so does the query's own slot. A NaN
            // candidate packs above `OPEN`, so neither is ever taken.
            let mut d = block.dist2(&[self.qx[j], self.qy[j], self.qz[j]]);
            if let Some(own) = self.skip[j].checked_sub(first)
                && own < LEAF
            {
                d[own] = f64::NAN;
            }
            if self.c == 1 {
                // the smallest distance first (NaN slots never win), and only if it can beat
                // the best so far, the lowest key among the slots at that distance
                let mut m = f64::INFINITY;
                for &di in &d {
                    m = if di < m { di } else { m };
                }
                // (`m` is never NaN: it only takes values below it)
                if m > self.worst[j] {
                    continue;
                }
                // (every slot's key, the smallest by a tournament of selects: which slot
                // holds the minimum is at random, and a branch on it missed)
                let mut k = [0u128; LEAF];
                for (i, ki) in k.iter_mut().enumerate() {
                    *ki = pack(d[i], ids[i], first + i);
                }
                let mut width = LEAF / 2;
                while width > 0 {
                    for i in 0..width {
                        k[i] = select_unpredictable(k[i + width] < k[i], k[i + width], k[i]);
                    }
                    width /= 2;
                }
                let best = k[0];
                if best < self.worst_key[j] {
                    self.keys[j] = best;
                    self.len[j] = 1;
                    self.worst_key[j] = best;
                    self.worst[j] = d[best as u32 as usize - first];
                }
                continue;
            }
            // A candidate farther than the worst can never pack below it (and NaN fails the
            // test too): the cheap float comparison first, the packed one only for the few left.
            // (the comparisons of all slots at once, as a bit mask, then only the slots set)
            let w = self.worst[j];
            let mut mask = 0u32;
            for (i, &di) in d.iter().enumerate() {
                mask |= ((di <= w) as u32) << i;
            }
            while mask != 0 {
                let i = mask.trailing_zeros() as usize;
                mask &= mask - 1;
                let k = pack(d[i], ids[i], first + i);
                if k < self.worst_key[j] {
                    self.offer(j, k);
                }
            }
        }
    }

    /// The all-kNN's first leaf, the group's own, for the scan mode's `c = 4` of a full leaf:
    /// every query's row is the four lowest of the leaf's eight keys (its own slot's NaN one
    /// the highest), found by sorting each half with the four-key network and taking the lower
    /// half of the two halves merged (`min(a_i, b_{3−i})`), in no branch. Offered one by one,
    /// the first four filled the row and about three more of the seven replaced its worst, on a
    /// comparison that went either way. False (nothing done) for other `c`, a leaf not full,
    /// or a group that is not this leaf's own points.
    #[inline]
    fn fill_from_own_leaf(&mut self, target: &KdTree, leaf: usize) -> bool {
        let first = leaf * LEAF;
        if self.c != 4 || LEAF != 8 || self.m != LEAF || target.leaf_range(leaf).len() != LEAF {
            return false;
        }
        if (0..LEAF).any(|j| self.skip[j] != first + j) {
            return false;
        }
        let block = target.leaf_block(leaf);
        let ids = target.leaf_ids(leaf);
        for j in 0..LEAF {
            let mut d = block.dist2(&[self.qx[j], self.qy[j], self.qz[j]]);
            d[j] = f64::NAN;
            let key = |i: usize| pack(d[i], ids[i], first + i);
            let mut lo = [key(0), key(1), key(2), key(3)];
            let mut hi = [key(4), key(5), key(6), key(7)];
            sort_small(&mut lo);
            sort_small(&mut hi);
            let row = &mut self.keys[j * 4..j * 4 + 4];
            for i in 0..4 {
                row[i] = select_unpredictable(hi[3 - i] < lo[i], hi[3 - i], lo[i]);
            }
            self.len[j] = 4;
            self.find_worst(j);
        }
        true
    }

    /// Takes a candidate known to be below the current worst: into the next free slot while
    /// fewer than `c` are held, else into the worst one's slot. The row is kept unsorted (sorted
    /// once, when the search ends) and its largest key found again.
    #[inline]
    fn offer(&mut self, j: usize, key: u128) {
        let c = self.c;
        let base = j * c;
        let n = self.len[j];
        if n < c {
            self.keys[base + n] = key;
            self.len[j] = n + 1;
            if n + 1 < c {
                return;
            }
        } else {
            self.keys[base + self.worst_slot[j]] = key;
        }
        self.find_worst(j);
    }

    /// Finds the worst of query point `j`'s full row of `c` again: its key, its slot and its
    /// distance.
    #[inline]
    fn find_worst(&mut self, j: usize) {
        let base = j * self.c;
        let (w, slot) = worst_of(&self.keys[base..base + self.c]);
        self.worst_key[j] = w;
        self.worst_slot[j] = slot;
        self.worst[j] = f64::from_bits((w >> 64) as u64);
    }
}

/// The largest of a row of distinct keys and its slot. Four keys (the scan mode's row) as a
/// tournament of selects, without a branch: the comparisons go either way at random, and in a
/// loop over the row the compiler turned its selects into branches.
#[inline]
pub(super) fn worst_of(row: &[u128]) -> (u128, usize) {
    let larger = |a: (u128, usize), b: (u128, usize)| select_unpredictable(b.0 > a.0, b, a);
    if let [k0, k1, k2, k3] = *row {
        return larger(larger((k0, 0), (k1, 1)), larger((k2, 2), (k3, 3)));
    }
    let mut w = (row[0], 0);
    for (i, &k) in row.iter().enumerate().skip(1) {
        w = larger(w, (k, i));
    }
    w
}

/// Sorts a few distinct keys ascending (a search's row of `c` candidates).
#[inline]
pub(super) fn sort_small(row: &mut [u128]) {
    if let [a, b, c, d] = row {
        // the four-key network: five compare-exchanges, no branch
        fn cx(x: &mut u128, y: &mut u128) {
            let (lo, hi) = if *x < *y { (*x, *y) } else { (*y, *x) };
            *x = lo;
            *y = hi;
        }
        cx(a, b);
        cx(c, d);
        cx(a, c);
        cx(b, d);
        cx(b, c);
    } else {
        row.sort_unstable();
    }
}

impl KdTree {
    /// A leaf near `p`, found by descending from the root into the child whose box is nearer
    /// (the left one on a tie; sibling boxes may overlap, so it need not hold `p`). As the first leaf a
    /// leaf group's search scans, it gave a 1M-point scan's nearest-reference search 30 % fewer
    /// leaf scans and 45 % fewer point-by-leaf comparisons than the leaf of the previous
    /// group's answer, for 17 box tests a group.
    pub fn leaf_towards(&self, p: &[f64; 3]) -> usize {
        let first_leaf = 1usize << self.depth;
        let mut node = 1usize;
        while node < first_leaf {
            let (l, r) = (2 * node, 2 * node + 1);
            let dl = self.node_box(l).dist2_to_point(p);
            let dr = self.node_box(r).dist2_to_point(p);
            node = if dl <= dr { l } else { r };
        }
        // (a padding leaf past the last point is empty: its box is infinitely far, so the
        // descent never ends there while a real leaf is beside it)
        node - first_leaf
    }

    /// Tree positions of the points within squared distance `r2` of `p` (unordered).
    pub fn within(&self, p: &[f64; 3], r2: f64) -> Vec<usize> {
        let mut out = Vec::new();
        if self.len() == 0 {
            return out;
        }
        let first_leaf = 1usize << self.depth;
        let mut stack = [0usize; STACK];
        stack[0] = 1;
        let mut sp = 1;
        while sp > 0 {
            sp -= 1;
            let node = stack[sp];
            if self.node_box(node).dist2_to_point(p) > r2 {
                continue;
            }
            if node >= first_leaf {
                for t in self.leaf_range(node - first_leaf) {
                    if dist2(&self.point(t), p) <= r2 {
                        out.push(t);
                    }
                }
            } else {
                stack[sp] = 2 * node;
                stack[sp + 1] = 2 * node + 1;
                sp += 2;
            }
        }
        out
    }
}
