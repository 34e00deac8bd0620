//! The reference model (points with unit normals, sampled from CAD) and its k-d tree.
//!
//! The tree is kiddo's `ImmutableKdTree` (`f64`, 3-D): built once, queried by every detector that
//! shares the [`ReferenceIndex`] through an `Arc` (a study runs hundreds of trials on one
//! reference). kiddo's mutable tree is not used: it drops points on coplanar CAD data.

use std::fmt;
use std::num::NonZeroUsize;
use std::sync::{Arc, Mutex};

use kiddo::{ImmutableKdTree, SquaredEuclidean};
use serde::{Deserialize, Serialize};

use super::DetectorError;
use super::parallel::for_each_chunk;

pub(crate) type PointTree = ImmutableKdTree<f64, 3>;

/// A reference model: points on the CAD surface and the unit normal of the face each came from.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct ReferenceModel {
    pub points: Vec<[f64; 3]>,
    /// Unit normals, one per point (normalised by [`ReferenceIndex::new`]).
    pub normals: Vec<[f64; 3]>,
}

/// A validated [`ReferenceModel`] with its k-d tree. Build once, share with `Arc`.
pub struct ReferenceIndex {
    model: ReferenceModel,
    tree: PointTree,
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
        let tree = PointTree::new_from_slice(&model.points)
            .map_err(|_| DetectorError::ReferenceTooLarge(n))?;
        Ok(ReferenceIndex {
            model,
            tree,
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
        self.tree
            .query(p)
            .nearest_one::<SquaredEuclidean<f64>>()
            .execute()
            .item as usize
    }

    /// Indices of the `n` reference points nearest to `p`, nearest first (fewer if the model is
    /// smaller; none for `n = 0`).
    pub fn nearest_n(&self, p: &[f64; 3], n: usize) -> Vec<usize> {
        let Some(n) = NonZeroUsize::new(n.min(self.len())) else {
            return Vec::new();
        };
        self.tree
            .query(p)
            .nearest_n::<SquaredEuclidean<f64>>(n)
            .execute()
            .into_iter()
            .map(|r| r.item as usize)
            .collect()
    }

    /// Reference points within distance `radius` of `p` (unordered).
    pub fn within(&self, p: &[f64; 3], radius: f64) -> Vec<usize> {
        self.tree
            .query(p)
            .within::<SquaredEuclidean<f64>>(radius * radius)
            .unsorted()
            .execute()
            .into_iter()
            .map(|r| r.item as usize)
            .collect()
    }

    pub(crate) fn tree(&self) -> &PointTree {
        &self.tree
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
        let table: Arc<[u32]> = neighbour_table(&self.tree, &self.model.points, k).into();
        cache.push((k, Arc::clone(&table)));
        table
    }
}

/// For every point `i` of `points` (the points `tree` was built from), its `k` nearest points,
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
        assert!(matches!(ReferenceIndex::new(m), Err(DetectorError::NormalCount { points: 9, normals: 8 })));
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
        let mut w = idx.within(&[10.0, 10.0, 0.0], 1.0);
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
        let m = ReferenceModel { points: vec![[0.0; 3]; 4], normals: vec![[0.0, 0.0, 1.0]; 4] };
        let idx = ReferenceIndex::new(m).unwrap();
        let t = idx.self_neighbours(2);
        for i in 0..4 {
            assert_eq!(t[i * 2] as usize, i);
            assert_ne!(t[i * 2 + 1] as usize, i);
        }
    }
}
