//! The reference model (points with unit normals, sampled from CAD) and its k-d tree.
//!
//! The tree ([`super::kdtree`]) is built once and queried by every detector that shares the
//! [`ReferenceIndex`] through an `Arc` (a study runs hundreds of trials on one reference). Its
//! searches are exact in the world frame, ties going to the lower model index.

use std::fmt;
use std::sync::{Arc, Mutex};

use serde::{Deserialize, Serialize};

use super::DetectorError;
use super::kdtree::search::Neighbours;
use super::kdtree::{KdTree, LEAF};
use super::parallel::{first_index, for_each_chunk};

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
/// Inside, the tree keeps the points a second time in its own order, and the normals are kept in
/// that order too, so that a run of nearby queries reads nearby memory. Every public method speaks
/// in model indices.
pub struct ReferenceIndex {
    /// Shared, so a viewer can keep the points for drawing without a copy.
    model: Arc<ReferenceModel>,
    /// Over the model's points; its ids are model indices.
    tree: KdTree,
    /// Normals in tree order (the points in that order are the tree's own).
    normals: Vec<[f64; 3]>,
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
        let pts = &model.points;
        if let Some(index) = first_index(n, |i| pts[i].iter().any(|v| !v.is_finite())) {
            return Err(DetectorError::NonFiniteReferencePoint {
                index,
                point: model.points[index],
            });
        }
        let length = |nrm: &[f64; 3]| (nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]).sqrt();
        let nrms = &model.normals;
        if let Some(index) = first_index(n, |i| {
            let len = length(&nrms[i]);
            !(len.is_finite() && len > 0.0)
        }) {
            return Err(DetectorError::BadReferenceNormal {
                index,
                normal: model.normals[index],
            });
        }
        for_each_chunk(&mut model.normals, 1 << 14, |_, chunk| {
            for nrm in chunk {
                let len = length(nrm);
                for v in nrm.iter_mut() {
                    *v /= len;
                }
            }
        });
        let tree = KdTree::new(&model.points);
        let mut normals = vec![[0.0; 3]; n];
        for_each_chunk(&mut normals, 1 << 14, |start, chunk| {
            for (off, nrm) in chunk.iter_mut().enumerate() {
                *nrm = model.normals[tree.id(start + off) as usize];
            }
        });
        Ok(ReferenceIndex {
            model: Arc::new(model),
            tree,
            normals,
            self_neighbours: Mutex::new(Vec::new()),
        })
    }

    /// The validated model (normals of unit length).
    pub fn model(&self) -> &ReferenceModel {
        &self.model
    }

    /// The validated model, taken out of the index (no copy when nothing else shares it).
    pub fn into_model(self) -> ReferenceModel {
        Arc::try_unwrap(self.model).unwrap_or_else(|shared| (*shared).clone())
    }

    /// The validated model, shared (no copy of the points).
    pub fn shared_model(&self) -> Arc<ReferenceModel> {
        Arc::clone(&self.model)
    }

    /// Number of reference points.
    pub fn len(&self) -> usize {
        self.model.points.len()
    }

    /// Always false: an index holds at least one point.
    pub fn is_empty(&self) -> bool {
        self.model.points.is_empty()
    }

    /// Index of the reference point nearest to `p` (exact; ties: the lower index). `p` must be
    /// finite.
    pub fn nearest(&self, p: &[f64; 3]) -> usize {
        let mut nb = Neighbours::new(1);
        nb.of_points(std::slice::from_ref(p), &self.tree);
        self.tree.id(nb.row(0)[0] as usize) as usize
    }

    /// Indices of the `n` reference points nearest to `p`, nearest first, ties by index (fewer
    /// if the model is smaller; none for `n = 0`).
    pub fn nearest_n(&self, p: &[f64; 3], n: usize) -> Vec<usize> {
        let n = n.min(self.len());
        if n == 0 {
            return Vec::new();
        }
        let mut nb = Neighbours::new(n);
        nb.of_points(std::slice::from_ref(p), &self.tree);
        nb.row(0)
            .iter()
            .map(|&t| self.tree.id(t as usize) as usize)
            .collect()
    }

    /// Reference points within distance `radius` of `p`, i.e. with
    /// `(dx² + dy²) + dz² ≤ radius²` (unordered).
    pub fn within(&self, p: &[f64; 3], radius: f64) -> Vec<usize> {
        self.tree
            .within(p, radius * radius)
            .into_iter()
            .map(|t| self.tree.id(t) as usize)
            .collect()
    }

    /// The tree over the model's points (ids are model indices).
    pub(crate) fn tree(&self) -> &KdTree {
        &self.tree
    }

    /// The point and normal at tree position `t`.
    #[inline]
    pub(crate) fn surface(&self, t: u32) -> SurfacePoint {
        SurfacePoint {
            point: self.tree.point(t as usize),
            normal: self.normals[t as usize],
        }
    }

    /// The `k` nearest reference points of every reference point (itself first, then the
    /// others nearest first, ties by index), `k` per row, computed once per `k` and cached.
    /// `k` must be `1..=len()`.
    pub(crate) fn self_neighbours(&self, k: usize) -> Arc<[u32]> {
        let mut cache = match self.self_neighbours.lock() {
            Ok(guard) => guard,
            Err(poisoned) => poisoned.into_inner(),
        };
        if let Some((_, table)) = cache.iter().find(|(kk, _)| *kk == k) {
            return Arc::clone(table);
        }
        // Rows are computed leaf by leaf in tree order, then moved to model order.
        let by_position = neighbour_table(&self.tree, k);
        let mut table = vec![0u32; by_position.len()];
        for (t, row) in by_position.chunks_exact(k).enumerate() {
            let m = self.tree.id(t) as usize;
            table[m * k..(m + 1) * k].copy_from_slice(row);
        }
        let table: Arc<[u32]> = table.into();
        cache.push((k, Arc::clone(&table)));
        table
    }
}

/// For every tree position `t`, the ids of its `k` nearest points of `tree`: its own id first,
/// then the `k − 1` nearest others (ties by id). `k` must be `1..=tree.len()`.
fn neighbour_table(tree: &KdTree, k: usize) -> Vec<u32> {
    let mut table = vec![0u32; tree.len() * k];
    if k == 0 {
        return table;
    }
    for_each_chunk(&mut table, k * LEAF * 64, |row0, rows| {
        let mut nb = Neighbours::new(k - 1);
        let first = row0 / k;
        for leaf in first / LEAF..(first + rows.len() / k).div_ceil(LEAF) {
            if k > 1 {
                nb.of_leaf(tree, leaf, tree, true);
            }
            for (j, t) in tree.leaf_range(leaf).enumerate() {
                let row = &mut rows[(t - first) * k..(t - first + 1) * k];
                row[0] = tree.id(t);
                if k > 1 {
                    for (out, &u) in row[1..].iter_mut().zip(nb.row(j)) {
                        *out = tree.id(u as usize);
                    }
                }
            }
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
