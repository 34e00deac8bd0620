//! Building the tree: median splits on the widest axis, then the node boxes bottom-up.

use super::{Aabb, KdTree, LEAF, LeafBlock, StoredBox};
use crate::detector::parallel::collect_indexed;

/// A point being placed, with its index in the caller's slice. The split positions only
/// decide the tree's shape, never a search result (searches prune with the exact boxes of the
/// `f64` points), so the placement runs on `f32` copies: half the memory to move.
#[derive(Debug, Clone, Copy)]
struct Item {
    p: [f32; 3],
    id: u32,
}

/// Subtrees with fewer points than this are built on one thread.
#[cfg(feature = "parallel")]
const PARALLEL_MIN: usize = 1 << 14;

impl KdTree {
    /// Builds the tree over `points` (finite, at most `u32::MAX`; may be empty). The result
    /// depends on the points alone, never on the thread count.
    pub fn new(points: &[[f64; 3]]) -> KdTree {
        let mut tree = KdTree::without_boxes(points);
        tree.compute_boxes();
        tree
    }

    /// [`KdTree::new`] of points the caller gives up: they are dropped as soon as the leaf
    /// blocks hold them, before the boxes are made, so that at scanner scale the points, the
    /// blocks and the boxes (24, 24 and ~6 bytes a point) are never all held at once. The same
    /// tree.
    pub fn new_owned(points: Vec<[f64; 3]>) -> KdTree {
        let mut tree = KdTree::without_boxes(&points);
        drop(points);
        tree.compute_boxes();
        tree
    }

    /// The tree with its points placed and every box still empty.
    fn without_boxes(points: &[[f64; 3]]) -> KdTree {
        let n = points.len();
        let leaves = n.div_ceil(LEAF).max(1);
        let depth = leaves.next_power_of_two().trailing_zeros();
        // (every buffer here is made side by side, not filled first on one thread: at 1M
        // points their fresh pages are 50 MB a tree)
        let mut items: Vec<Item> = collect_indexed(n, |i| Item {
            p: points[i].map(|v| v as f32),
            id: i as u32,
        });
        place(&mut items, depth);
        // The order placed, then the items go before the blocks are made: at scanner scale
        // (tens of millions of points) the caller's points, the items and the blocks would
        // otherwise all be held at once.
        let slots = n.div_ceil(LEAF) * LEAF;
        let ids: Vec<u32> = collect_indexed(slots, |t| items.get(t).map_or(u32::MAX, |it| it.id));
        drop(items);
        let blocks = collect_indexed(n.div_ceil(LEAF), |j| {
            let mut b = LeafBlock::PADDING;
            for (i, &id) in ids[j * LEAF..((j + 1) * LEAF).min(n)].iter().enumerate() {
                let p = points[id as usize];
                b.x[i] = p[0];
                b.y[i] = p[1];
                b.z[i] = p[2];
            }
            b
        });
        KdTree {
            blocks,
            ids,
            n,
            boxes: Vec::new(),
            depth,
        }
    }

    /// The boxes, leaves first (from their points), then the inner nodes from the deepest level
    /// up (node i's children are 2i and 2i + 1), each the union of its children's stored boxes
    /// (so it contains them), all rounded outward as stored.
    fn compute_boxes(&mut self) {
        let first_leaf = 1usize << self.depth;
        let blocks = &self.blocks;
        let n = self.n;
        // the inner nodes' slots (first) stay empty until the loop below
        self.boxes = collect_indexed(2 * first_leaf, |node| {
            let Some(j) = node.checked_sub(first_leaf) else {
                return StoredBox::EMPTY;
            };
            let mut exact = Aabb::EMPTY;
            for t in j * LEAF..((j + 1) * LEAF).min(n) {
                let (blk, i) = (&blocks[j], t % LEAF);
                exact.grow([blk.x[i], blk.y[i], blk.z[i]]);
            }
            StoredBox::from_exact(&exact)
        });
        let (inner, leaves) = self.boxes.split_at_mut(first_leaf);
        for i in (1..first_leaf).rev() {
            let child = |c: usize| {
                if c >= first_leaf {
                    leaves[c - first_leaf].get()
                } else {
                    inner[c].get()
                }
            };
            inner[i] = StoredBox::from_exact(&child(2 * i).union(&child(2 * i + 1)));
        }
    }
}

/// Orders `items`, the points of a subtree whose leaves are `levels` levels below it, so that
/// the first `LEAF << (levels − 1)` of them (the left subtree, filled first) are those with the
/// smallest coordinate along the widest axis of the subtree's points.
fn place(items: &mut [Item], levels: u32) {
    if levels == 0 || items.len() <= LEAF {
        return;
    }
    let left = LEAF << (levels - 1);
    if items.len() <= left {
        return place(items, levels - 1);
    }
    let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
    for it in items.iter() {
        for a in 0..3 {
            lo[a] = if it.p[a] < lo[a] { it.p[a] } else { lo[a] };
            hi[a] = if it.p[a] > hi[a] { it.p[a] } else { hi[a] };
        }
    }
    let ext = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
    let axis = if ext[0] >= ext[1] && ext[0] >= ext[2] {
        0
    } else if ext[1] >= ext[2] {
        1
    } else {
        2
    };
    // one key per axis, so that each reads a fixed field: the coordinate's bits mapped to an
    // integer that orders as the number does (coordinates are never NaN), compared as integers
    fn by<const A: usize>(it: &Item) -> u32 {
        let bits = it.p[A].to_bits();
        bits ^ (((bits as i32) >> 31) as u32 | 0x8000_0000)
    }
    match axis {
        0 => items.select_nth_unstable_by_key(left, by::<0>),
        1 => items.select_nth_unstable_by_key(left, by::<1>),
        _ => items.select_nth_unstable_by_key(left, by::<2>),
    };
    let (a, b) = items.split_at_mut(left);
    #[cfg(feature = "parallel")]
    if a.len() + b.len() >= PARALLEL_MIN {
        rayon::join(|| place(a, levels - 1), || place(b, levels - 1));
        return;
    }
    place(a, levels - 1);
    place(b, levels - 1);
}
