//! The reference model (points with unit normals, sampled from CAD) and its k-d tree.
//!
//! The tree is kiddo's `ImmutableKdTree` (`f64`, 3-D): built once, queried by every detector that
//! shares the [`ReferenceIndex`] through an `Arc` (a study runs hundreds of trials on one
//! reference). kiddo's mutable tree is not used: it drops points on coplanar CAD data. The tree
//! holds the points in the rotated "tree frame" of [`super::spatial`] (kiddo splits on the axes in
//! turn, which is slow on axis-aligned planes); queries are rotated the same way.

use std::fmt;
use std::num::NonZeroUsize;
use std::sync::{Arc, Mutex};

use kiddo::{ImmutableKdTree, SquaredEuclidean};
use serde::{Deserialize, Serialize};

use super::DetectorError;
use super::parallel::for_each_chunk;
use super::spatial::{morton_order, to_tree_frame};

pub(crate) type PointTree = ImmutableKdTree<f64, 3>;

/// A reference model: points on the CAD surface and the unit normal of the face each came from.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct ReferenceModel {
    pub points: Vec<[f64; 3]>,
    /// Unit normals, one per point (normalised by [`ReferenceIndex::new`]).
    pub normals: Vec<[f64; 3]>,
}

/// A reference point with its unit normal, as the detector reads them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct SurfacePoint {
    pub point: [f64; 3],
    pub normal: [f64; 3],
}

/// A validated [`ReferenceModel`] with its k-d tree. Build once, share with `Arc`.
///
/// Inside, the points are kept a second time in Morton order (see the module `spatial`): the tree's
/// items are positions in that order, so that the points a run of nearby queries lands on are
/// also close in memory. Every public method speaks in model indices.
pub struct ReferenceIndex {
    model: ReferenceModel,
    tree: PointTree,
    /// Points and normals in Morton order (the tree's item order).
    sorted: Vec<SurfacePoint>,
    /// `model_index[s]`: the model index of the `s`-th point in Morton order.
    model_index: Vec<u32>,
    /// `k` nearest reference points of every reference point, per `k` asked for so far
    /// ([`super::Neighbourhood::Reference`] mode).
    self_neighbours: Mutex<Vec<(usize, Arc<[u32]>)>>,
}

impl fmt::Debug for ReferenceIndex {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("ReferenceIndex")
            .field("points", &self.model.points.len())
            .finish_non_exhaustive()
    }
}

impl ReferenceIndex {
    /// Validates the model (non-empty, as many normals as points, finite coordinates, non-zero
    /// finite normals; each failure names the point) and builds the tree. Normals are
    /// normalised to unit length.
    pub fn new(mut model: ReferenceModel) -> Result<Self, DetectorError> {
        let n = model.points.len();
        if n == 0 {
            return Err(DetectorError::EmptyReference);
        }
        if model.normals.len() != n {
            return Err(DetectorError::NormalCount {
                points: n,
                normals: model.normals.len(),
            });
        }
        if n > u32::MAX as usize {
            return Err(DetectorError::ReferenceTooLarge(n));
        }
        if let Some(index) = model
            .points
            .iter()
            .position(|p| p.iter().any(|v| !v.is_finite()))
        {
            return Err(DetectorError::NonFiniteReferencePoint {
                index,
                point: model.points[index],
            });
        }
        for (index, nrm) in model.normals.iter_mut().enumerate() {
            let len = (nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]).sqrt();
            if !(len.is_finite() && len > 0.0) {
                return Err(DetectorError::BadReferenceNormal {
                    index,
                    normal: *nrm,
                });
            }
            for v in nrm.iter_mut() {
                *v /= len;
            }
        }
        let model_index = morton_order(&model.points);
        let sorted: Vec<SurfacePoint> = model_index
            .iter()
            .map(|&m| SurfacePoint {
                point: model.points[m as usize],
                normal: model.normals[m as usize],
            })
            .collect();
        let rotated: Vec<[f64; 3]> = sorted.iter().map(|s| to_tree_frame(&s.point)).collect();
        let tree =
            PointTree::new_from_slice(&rotated).map_err(|_| DetectorError::ReferenceTooLarge(n))?;
        Ok(ReferenceIndex {
            model,
            tree,
            sorted,
            model_index,
            self_neighbours: Mutex::new(Vec::new()),
        })
    }

    /// The validated model (normals of unit length).
    pub fn model(&self) -> &ReferenceModel {
        &self.model
    }

    /// Number of reference points.
    pub fn len(&self) -> usize {
        self.model.points.len()
    }

    /// Always false: an index holds at least one point.
    pub fn is_empty(&self) -> bool {
        self.model.points.is_empty()
    }

    /// Index of the reference point nearest to `p` (ties: kiddo's deterministic order).
    #[inline]
    pub fn nearest(&self, p: &[f64; 3]) -> usize {
        let s = self
            .tree
            .query(&to_tree_frame(p))
            .nearest_one::<SquaredEuclidean<f64>>()
            .execute()
            .item;
        self.model_index[s as usize] as usize
    }

    /// Indices of the `n` reference points nearest to `p`, nearest first (fewer if the model is
    /// smaller; none for `n = 0`).
    pub fn nearest_n(&self, p: &[f64; 3], n: usize) -> Vec<usize> {
        let Some(n) = NonZeroUsize::new(n.min(self.len())) else {
            return Vec::new();
        };
        self.tree
            .query(&to_tree_frame(p))
            .nearest_n::<SquaredEuclidean<f64>>(n)
            .execute()
            .into_iter()
            .map(|r| self.model_index[r.item as usize] as usize)
            .collect()
    }

    /// Reference points within distance `radius` of `p` (unordered; a point at exactly `radius`
    /// may fall either side by round-off, as the tree works in a rotated frame).
    pub fn within(&self, p: &[f64; 3], radius: f64) -> Vec<usize> {
        self.tree
            .query(&to_tree_frame(p))
            .within::<SquaredEuclidean<f64>>(radius * radius)
            .unsorted()
            .execute()
            .into_iter()
            .map(|r| self.model_index[r.item as usize] as usize)
            .collect()
    }

    /// The tree, over the points in the tree frame (query with rotated points); its items are
    /// positions `s` in Morton order.
    pub(crate) fn tree(&self) -> &PointTree {
        &self.tree
    }

    /// The point and normal at Morton position `s` (a tree item).
    #[inline]
    pub(crate) fn surface(&self, s: u32) -> &SurfacePoint {
        &self.sorted[s as usize]
    }

    /// The model index of Morton position `s` (a tree item).
    #[inline]
    pub(crate) fn model_index(&self, s: u32) -> u32 {
        self.model_index[s as usize]
    }

    /// The `k` nearest reference points of every reference point (itself first), `k` per row,
    /// computed once per `k` and cached. `k` must be `1..=len()`.
    pub(crate) fn self_neighbours(&self, k: usize) -> Arc<[u32]> {
        let mut cache = match self.self_neighbours.lock() {
            Ok(guard) => guard,
            Err(poisoned) => poisoned.into_inner(),
        };
        if let Some((_, table)) = cache.iter().find(|(kk, _)| *kk == k) {
            return Arc::clone(table);
        }
        // Rows are computed in Morton order (fast), then moved to model order with model indices.
        let rotated: Vec<[f64; 3]> = self
            .sorted
            .iter()
            .map(|s| to_tree_frame(&s.point))
            .collect();
        let by_position = neighbour_table(&self.tree, &rotated, k);
        let mut table = vec![0u32; by_position.len()];
        for (s, row) in by_position.chunks_exact(k).enumerate() {
            let m = self.model_index[s] as usize;
            for (out, &item) in table[m * k..(m + 1) * k].iter_mut().zip(row) {
                *out = self.model_index[item as usize];
            }
        }
        let table: Arc<[u32]> = table.into();
        cache.push((k, Arc::clone(&table)));
        table
    }
}

/// For every point `i` of `points` (the points `tree` was built from, in the tree's frame), its `k` nearest points,
/// with `i` itself guaranteed to be among them (first), the rest nearest first.
pub(crate) fn neighbour_table(tree: &PointTree, points: &[[f64; 3]], k: usize) -> Vec<u32> {
    let mut table = vec![0u32; points.len() * k];
    let Some(kk) = NonZeroUsize::new(k) else {
        return table;
    };
    for_each_chunk(&mut table, k * 1024, |row0, rows| {
        let first = row0 / k;
        for (r, row) in rows.chunks_exact_mut(k).enumerate() {
            let i = first + r;
            let found = tree
                .query(&points[i])
                .nearest_n::<SquaredEuclidean<f64>>(kk)
                .execute();
            row[0] = i as u32;
            let mut j = 1;
            for item in found.iter().map(|q| q.item) {
                if item as usize != i && j < k {
                    row[j] = item;
                    j += 1;
                }
            }
            // When duplicates of `i` pushed `i` itself out of the k found, the first k − 1
            // of the others fill the row; either way it is full (k ≤ points.len()).
            debug_assert_eq!(j, k);
        }
    });
    table
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(n: usize) -> ReferenceModel {
        let mut m = ReferenceModel::default();
        for i in 0..n {
            for j in 0..n {
                m.points.push([i as f64, j as f64, 0.0]);
                m.normals.push([0.0, 0.0, 2.0]);
            }
        }
        m
    }

    #[test]
    fn validates_and_normalises() {
        assert!(matches!(
            ReferenceIndex::new(ReferenceModel::default()),
            Err(DetectorError::EmptyReference)
        ));
        let mut m = grid(3);
        m.normals.pop();
        assert!(matches!(
            ReferenceIndex::new(m),
            Err(DetectorError::NormalCount {
                points: 9,
                normals: 8
            })
        ));
        let mut m = grid(3);
        m.points[4][1] = f64::NAN;
        let e = ReferenceIndex::new(m).unwrap_err();
        assert!(e.to_string().contains("reference point 4"), "{e}");
        let mut m = grid(3);
        m.normals[7] = [0.0; 3];
        let e = ReferenceIndex::new(m).unwrap_err();
        assert!(e.to_string().contains("reference point 7"), "{e}");
        let idx = ReferenceIndex::new(grid(3)).unwrap();
        assert!(idx.model().normals.iter().all(|n| *n == [0.0, 0.0, 1.0]));
    }

    #[test]
    fn coplanar_points_are_all_found() {
        // Every grid point of a plane is its own nearest neighbour: none is dropped.
        let idx = ReferenceIndex::new(grid(60)).unwrap();
        for (i, p) in idx.model().points.iter().enumerate() {
            assert_eq!(idx.nearest(p), i);
        }
        assert_eq!(idx.nearest(&[10.2, 3.9, 5.0]), 10 * 60 + 4);
        let near = idx.nearest_n(&[10.0, 10.0, 0.0], 5);
        assert_eq!(near[0], 610);
        let mut rest = near[1..].to_vec();
        rest.sort();
        assert_eq!(rest, vec![550, 609, 611, 670]);
        let mut w = idx.within(&[10.0, 10.0, 0.0], 1.0 + 1e-9);
        w.sort();
        assert_eq!(w, vec![550, 609, 610, 611, 670]);
    }

    #[test]
    fn self_neighbour_table_starts_with_itself_and_is_cached() {
        let idx = ReferenceIndex::new(grid(20)).unwrap();
        let t = idx.self_neighbours(5);
        assert_eq!(t.len(), 400 * 5);
        for i in 0..400 {
            assert_eq!(t[i * 5] as usize, i);
        }
        let again = idx.self_neighbours(5);
        assert!(Arc::ptr_eq(&t, &again));
        // duplicated points: the row still starts with the point itself
        let m = ReferenceModel {
            points: vec![[0.0; 3]; 4],
            normals: vec![[0.0, 0.0, 1.0]; 4],
        };
        let idx = ReferenceIndex::new(m).unwrap();
        let t = idx.self_neighbours(2);
        for i in 0..4 {
            assert_eq!(t[i * 2] as usize, i);
            assert_ne!(t[i * 2 + 1] as usize, i);
        }
    }
}
