//! The detector's k-d tree: exact nearest-neighbour searches in the world frame, with ties broken
//! by point index, and the batched ("leaf against tree") searches a scan needs.
//!
//! **Why hand-rolled.** The field's crate, kiddo (`ImmutableKdTree`), was used first. It has no
//! all-k-nearest-neighbours search (the scan mode's "the `k` nearest scan points of every scan
//! point"), so each point paid a full independent query (1.0 µs of the 2.2 µs a point cost, with
//! another 0.3-0.7 µs in the nearest-reference query); it splits on x, y, z in turn, which is ~20×
//! slower on the axis-aligned planes CAD models are made of, so points had to be rotated into a
//! "tree frame" (and neighbours could then differ from the world-frame ones in near-ties); and it
//! breaks exact ties in "unspecified traversal order". This tree
//! - splits at the median of the **widest** axis of each node's points, so planes of any
//!   orientation cost the same and no rotation is needed;
//! - stores each node's tight bounding box and prunes with box distances computed in the same
//!   floating-point operations as point distances, so a search is **exact**: it returns what a
//!   brute-force scan of `(dx² + dy²) + dz²` returns, ties by the lower point index;
//! - answers queries for a whole leaf of query points at once ([`search`]), sharing one
//!   traversal between neighbouring points. A scan's own tree doubles as its processing order:
//!   consecutive points of a leaf are close, so their searches touch the same memory.
//!
//! Layout: an implicit, left-balanced binary tree over leaves of [`LEAF`] consecutive points in
//! tree order (a heap: node 1 is the root, node `i` has children `2i`, `2i + 1`, and leaf `j` is
//! node `2^depth + j`); the points are stored in tree order, coordinates as separate arrays.
//!
//! Memory (issue 12: a 50-million-point scan's tree is the largest thing the detector holds): 24
//! bytes of coordinates and 4 of id a point, and one box of 24 bytes a node. Boxes are stored in
//! `f32`, each bound rounded **outward** ([`StoredBox`]): a looser box only prunes less, so every
//! search stays exact, at half the memory of `f64` boxes.

// Points, boxes and query slots are parallel coordinate arrays, indexed together.
#![allow(clippy::needless_range_loop)]

mod build;
pub(crate) mod search;

use super::prefetch::prefetch;

#[cfg(test)]
mod tests;

/// Points per leaf. 8 measured fastest for the detector's k = 5 (16 was within noise, 4 slower).
pub(crate) const LEAF: usize = 8;

// (the leaf scan's tournaments halve the slots)
const _: () = assert!(LEAF.is_power_of_two());

/// An axis-aligned bounding box; the empty box has `lo = +∞`, `hi = −∞`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Aabb {
    pub lo: [f64; 3],
    pub hi: [f64; 3],
}

/// `max(a, b)` for numbers that are never NaN here (finite coordinates, `±∞` box bounds), in
/// one instruction (`f64::max` also handles NaN).
#[inline]
fn max(a: f64, b: f64) -> f64 {
    if a > b { a } else { b }
}

/// `min(a, b)`, the same way.
#[inline]
pub(crate) fn min(a: f64, b: f64) -> f64 {
    if a < b { a } else { b }
}

/// The gap from `p` to `[lo, hi]` along one axis (0 inside).
#[inline]
fn gap(lo: f64, hi: f64, p: f64) -> f64 {
    max(max(lo - p, p - hi), 0.0)
}

impl Aabb {
    pub const EMPTY: Aabb = Aabb {
        lo: [f64::INFINITY; 3],
        hi: [f64::NEG_INFINITY; 3],
    };

    #[inline]
    pub fn grow(&mut self, p: [f64; 3]) {
        for a in 0..3 {
            self.lo[a] = min(self.lo[a], p[a]);
            self.hi[a] = max(self.hi[a], p[a]);
        }
    }

    #[inline]
    pub fn union(&self, o: &Aabb) -> Aabb {
        let mut u = *self;
        for a in 0..3 {
            u.lo[a] = min(u.lo[a], o.lo[a]);
            u.hi[a] = max(u.hi[a], o.hi[a]);
        }
        u
    }

    /// The centre of the box (NaN for the empty box).
    #[inline]
    pub fn centre(&self) -> [f64; 3] {
        [0, 1, 2].map(|a| 0.5 * (self.lo[a] + self.hi[a]))
    }

    /// A lower bound on the computed squared distance from `p` to any point in the box (`+∞`
    /// for the empty box). Each per-axis gap is no larger than the rounded difference to any
    /// point inside (rounding is monotone), so `dist2_to_point(p) ≤ dist2(p, q)` holds for the
    /// floating-point values themselves, not just the exact ones.
    #[inline]
    pub fn dist2_to_point(&self, p: &[f64; 3]) -> f64 {
        let gx = gap(self.lo[0], self.hi[0], p[0]);
        let gy = gap(self.lo[1], self.hi[1], p[1]);
        let gz = gap(self.lo[2], self.hi[2], p[2]);
        gx * gx + gy * gy + gz * gz
    }

    /// A lower bound on the computed squared distance between any point of `self` and any point
    /// of `o` (same argument as [`Aabb::dist2_to_point`]).
    #[inline]
    pub fn dist2_to_box(&self, o: &Aabb) -> f64 {
        let g = |a: usize| max(max(o.lo[a] - self.hi[a], self.lo[a] - o.hi[a]), 0.0);
        let (gx, gy, gz) = (g(0), g(1), g(2));
        gx * gx + gy * gy + gz * gz
    }
}

/// `v` rounded to an `f32` no larger than it (`-∞` stays).
#[inline]
fn f32_down(v: f64) -> f32 {
    let f = v as f32;
    if f as f64 > v { f.next_down() } else { f }
}

/// `v` rounded to an `f32` no smaller than it (`+∞` stays).
#[inline]
fn f32_up(v: f64) -> f32 {
    let f = v as f32;
    if (f as f64) < v { f.next_up() } else { f }
}

/// A node's box as the tree stores it: the bounds of an [`Aabb`] rounded outward to `f32`, so
/// that it contains every point the exact box does (the empty box stays empty: `±∞` are exact).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct StoredBox {
    lo: [f32; 3],
    hi: [f32; 3],
}

impl StoredBox {
    pub const EMPTY: StoredBox = StoredBox {
        lo: [f32::INFINITY; 3],
        hi: [f32::NEG_INFINITY; 3],
    };

    #[inline]
    pub fn from_exact(b: &Aabb) -> StoredBox {
        StoredBox {
            lo: b.lo.map(f32_down),
            hi: b.hi.map(f32_up),
        }
    }

    /// The box in `f64` (exactly the stored bounds).
    #[inline]
    pub fn get(&self) -> Aabb {
        Aabb {
            lo: self.lo.map(f64::from),
            hi: self.hi.map(f64::from),
        }
    }
}

/// The squared distance every search (and every brute-force check) uses: `(dx² + dy²) + dz²`.
#[inline]
pub(crate) fn dist2(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    let dx = a[0] - b[0];
    let dy = a[1] - b[1];
    let dz = a[2] - b[2];
    dx * dx + dy * dy + dz * dz
}

/// The points of one leaf, coordinates as separate arrays (three cache lines) so that the
/// distances from a query to all of them vectorise; their ids are the tree's `ids` of the leaf.
/// Slots past the leaf's length hold NaN coordinates (so their distances are NaN, which every
/// comparison of the searches rejects).
#[derive(Debug, Clone, Copy)]
#[repr(C, align(64))]
pub(crate) struct LeafBlock {
    pub x: [f64; LEAF],
    pub y: [f64; LEAF],
    pub z: [f64; LEAF],
}

impl LeafBlock {
    /// A block of padding slots only.
    pub const PADDING: LeafBlock = LeafBlock {
        x: [f64::NAN; LEAF],
        y: [f64::NAN; LEAF],
        z: [f64::NAN; LEAF],
    };

    /// The squared distances ([`dist2`]) from `q` to every slot.
    #[inline]
    pub fn dist2(&self, q: &[f64; 3]) -> [f64; LEAF] {
        let mut d = [0.0; LEAF];
        for i in 0..LEAF {
            let dx = self.x[i] - q[0];
            let dy = self.y[i] - q[1];
            let dz = self.z[i] - q[2];
            d[i] = dx * dx + dy * dy + dz * dz;
        }
        d
    }
}

/// A k-d tree over a fixed set of finite points (at most `u32::MAX`).
#[derive(Debug, Clone)]
pub(crate) struct KdTree {
    /// The points in tree order, [`LEAF`] per block.
    blocks: Vec<LeafBlock>,
    /// `ids[t]`: the index (in the caller's slice) of the point at tree position `t`; padded
    /// with `u32::MAX` to a whole number of leaves.
    ids: Vec<u32>,
    /// Number of points (the unpadded length of `ids`).
    n: usize,
    /// Node boxes in heap order (index 0 unused); `2^(depth + 1)` of them.
    boxes: Vec<StoredBox>,
    /// Leaves are the nodes at this depth.
    depth: u32,
}

impl KdTree {
    /// Number of points.
    #[inline]
    pub fn len(&self) -> usize {
        self.n
    }

    /// Number of (non-empty) leaves.
    #[inline]
    pub fn leaves(&self) -> usize {
        self.blocks.len()
    }

    /// The caller's index of the point at tree position `t`.
    #[inline]
    pub fn id(&self, t: usize) -> u32 {
        self.ids[t]
    }

    /// The caller's index of every tree position.
    #[inline]
    pub fn ids(&self) -> &[u32] {
        &self.ids[..self.n]
    }

    /// [`KdTree::ids`], the rest of the tree (its points and boxes) dropped.
    pub fn into_ids(self) -> Vec<u32> {
        let mut ids = self.ids;
        ids.truncate(self.n);
        ids
    }

    /// The ids of leaf `j`'s slots (`u32::MAX` past the leaf's length).
    #[inline]
    pub fn leaf_ids(&self, j: usize) -> &[u32; LEAF] {
        self.ids[j * LEAF..(j + 1) * LEAF]
            .try_into()
            .expect("ids are padded to whole leaves")
    }

    /// Asks for the memory of the point at tree position `t` ([`prefetch`]).
    #[inline]
    pub fn prefetch_point(&self, t: usize) {
        if let Some(b) = self.blocks.get(t / LEAF) {
            let i = t % LEAF;
            // (the three coordinates lie in three cache lines)
            prefetch(&b.x[i]);
            prefetch(&b.y[i]);
            prefetch(&b.z[i]);
        }
    }

    /// The point at tree position `t`.
    #[inline]
    pub fn point(&self, t: usize) -> [f64; 3] {
        let b = &self.blocks[t / LEAF];
        let i = t % LEAF;
        [b.x[i], b.y[i], b.z[i]]
    }

    /// Tree positions of leaf `j`.
    #[inline]
    pub fn leaf_range(&self, j: usize) -> std::ops::Range<usize> {
        j * LEAF..((j + 1) * LEAF).min(self.len())
    }

    /// The points of leaf `j`.
    #[inline]
    pub fn leaf_block(&self, j: usize) -> &LeafBlock {
        &self.blocks[j]
    }

    /// A bounding box of leaf `j` (its points' box, rounded outward).
    #[inline]
    pub fn leaf_box(&self, j: usize) -> Aabb {
        self.boxes[(1usize << self.depth) + j].get()
    }

    /// A bounding box of node `i` (heap order), rounded outward.
    #[inline]
    pub fn node_box(&self, i: usize) -> Aabb {
        self.boxes[i].get()
    }
}
