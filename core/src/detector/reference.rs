//! The reference model (points with unit normals, sampled from CAD) and its k-d tree.
//!
//! The tree ([`super::kdtree`]) is built once and queried by every detector that shares the
//! [`ReferenceIndex`] through an `Arc` (a study runs hundreds of trials on one reference). Its
//! searches are exact in the world frame, ties going to the lower model index.

use std::fmt;
use std::sync::{Arc, Mutex, OnceLock};

use serde::{Deserialize, Serialize};

use super::DetectorError;
use super::kdtree::search::Neighbours;
use super::kdtree::{KdTree, LEAF};
use super::parallel::{first_index, for_each_chunk, for_each_chunk_pair};
use super::prefetch::prefetch;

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
/// Inside, the tree keeps the points in its own order, and the normals are kept in that order too,
/// so that a run of nearby queries reads nearby memory. The model itself (model order) is not kept:
/// [`ReferenceIndex::model`] rebuilds it from the tree on first ask (issue 12: it is 48 bytes a
/// point that a detector never reads, and memory freed before the scans come is memory they do not
/// take fresh from the kernel). Every public method speaks in model indices.
pub struct ReferenceIndex {
    /// The validated model in model order, rebuilt from the tree on first ask and then kept;
    /// shared, so a viewer can keep the points for drawing without a copy.
    model: OnceLock<Arc<ReferenceModel>>,
    /// The tree position of every model index, made on first ask ([`ReferenceIndex::point`]).
    positions: OnceLock<Vec<u32>>,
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
            .field("points", &self.len())
            .finish_non_exhaustive()
    }
}

impl ReferenceIndex {
    /// Validates the model (non-empty, as many normals as points, finite coordinates, non-zero
    /// finite normals; each failure names the point) and builds the tree. Normals are
    /// normalised to unit length. The model is dropped once the tree holds it (see
    /// [`ReferenceIndex::model`]).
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
        drop(model);
        Ok(ReferenceIndex {
            model: OnceLock::new(),
            positions: OnceLock::new(),
            tree,
            normals,
            self_neighbours: Mutex::new(Vec::new()),
        })
    }

    /// The validated model (normals of unit length), bit for bit the model given to
    /// [`ReferenceIndex::new`] after its normalisation. The first call rebuilds it from the tree
    /// (a pass over the points); later calls return the same one.
    pub fn model(&self) -> &ReferenceModel {
        self.model_arc()
    }

    fn model_arc(&self) -> &Arc<ReferenceModel> {
        self.model.get_or_init(|| Arc::new(self.model_order()))
    }

    /// The validated model, taken out of the index (no copy when nothing else shares it; rebuilt
    /// from the tree when never asked for).
    pub fn into_model(mut self) -> ReferenceModel {
        match self.model.take() {
            Some(model) => Arc::try_unwrap(model).unwrap_or_else(|shared| (*shared).clone()),
            None => self.model_order(),
        }
    }

    /// The validated model, shared (no copy of the points once it has been rebuilt).
    pub fn shared_model(&self) -> Arc<ReferenceModel> {
        Arc::clone(self.model_arc())
    }

    /// Whether the index holds the model in model order now (it does once it has been asked
    /// for).
    #[cfg(test)]
    pub(crate) fn holds_model(&self) -> bool {
        self.model.get().is_some()
    }

    /// Model point `m` (the same bits as `model().points[m]`), without rebuilding the model (for
    /// a few points, as a summary's spacing and clusters read them). Panics for `m ≥ len()`.
    pub fn point(&self, m: usize) -> [f64; 3] {
        self.tree.point(self.positions()[m] as usize)
    }

    /// The unit normal of model point `m` (as `model().normals[m]`). Panics for `m ≥ len()`.
    pub fn normal(&self, m: usize) -> [f64; 3] {
        self.normals[self.positions()[m] as usize]
    }

    /// The point and unit normal of model point `m` (as `model().points[m]` and
    /// `model().normals[m]`), without rebuilding the model: a belief file is written from them
    /// row by row ([`crate::io::ReferenceBeliefs`]). Panics for `m ≥ len()`.
    #[inline]
    pub fn point_and_normal(&self, m: usize) -> ([f64; 3], [f64; 3]) {
        let t = self.positions()[m] as usize;
        (self.tree.point(t), self.normals[t])
    }

    /// Asks for the memory of model point `m` and its normal, for a loop that reads the point a
    /// few iterations later ([`ReferenceIndex::point_and_normal`]). A hint: nothing for
    /// `m ≥ len()`, and it changes no result.
    #[inline]
    pub fn prefetch(&self, m: usize) {
        if let Some(&t) = self.positions().get(m) {
            let t = t as usize;
            self.tree.prefetch_point(t);
            if let Some(nrm) = self.normals.get(t) {
                prefetch(nrm);
            }
        }
    }

    fn positions(&self) -> &[u32] {
        self.positions.get_or_init(|| {
            let mut position = vec![0u32; self.tree.len()];
            for t in 0..self.tree.len() {
                position[self.tree.id(t) as usize] = t as u32;
            }
            position
        })
    }

    /// The points and normals moved from tree order back into model order (gathered in
    /// parallel through the tree position of every model index).
    fn model_order(&self) -> ReferenceModel {
        let n = self.tree.len();
        let position = self.positions();
        let mut points = vec![[0.0; 3]; n];
        let mut normals = vec![[0.0; 3]; n];
        for_each_chunk_pair(&mut points, &mut normals, 1 << 14, |start, ps, ns| {
            for (off, (p, nrm)) in ps.iter_mut().zip(ns.iter_mut()).enumerate() {
                let t = position[start + off] as usize;
                *p = self.tree.point(t);
                *nrm = self.normals[t];
            }
        });
        ReferenceModel { points, normals }
    }

    /// Number of reference points.
    pub fn len(&self) -> usize {
        self.tree.len()
    }

    /// Always false: an index holds at least one point.
    pub fn is_empty(&self) -> bool {
        self.tree.len() == 0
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

    /// A model of random points and normals of random lengths (so that the normalisation rounds).
    fn scattered(n: usize, seed: u64) -> ReferenceModel {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut m = ReferenceModel::default();
        for _ in 0..n {
            m.points
                .push(std::array::from_fn(|_| rng.random_range(-3.0..3.0)));
            m.normals
                .push(std::array::from_fn(|_| rng.random_range(0.1..7.0)));
        }
        m
    }

    #[test]
    fn the_model_comes_back_bit_for_bit_from_the_tree() {
        let given = scattered(5000, 7);
        let mut expected = given.clone();
        for nrm in &mut expected.normals {
            let len = (nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]).sqrt();
            for v in nrm.iter_mut() {
                *v /= len;
            }
        }
        let idx = ReferenceIndex::new(given.clone()).unwrap();
        assert!(!idx.holds_model(), "the index keeps only the tree's order");
        assert_eq!(idx.len(), 5000);
        // `PartialEq` on f64 arrays: equal values (and no NaN here); bits checked as well
        let bits = |m: &ReferenceModel| -> Vec<u64> {
            m.points
                .iter()
                .chain(&m.normals)
                .flatten()
                .map(|v| v.to_bits())
                .collect()
        };
        assert_eq!(bits(idx.model()), bits(&expected));
        assert!(idx.holds_model());
        assert!(
            std::ptr::eq(idx.model(), &*idx.shared_model()),
            "rebuilt once"
        );
        // taken out without having been asked for
        let idx = ReferenceIndex::new(given).unwrap();
        for m in [0, 1, 2500, 4999] {
            assert_eq!(
                idx.point(m).map(f64::to_bits),
                expected.points[m].map(f64::to_bits)
            );
            assert_eq!(
                idx.normal(m).map(f64::to_bits),
                expected.normals[m].map(f64::to_bits)
            );
        }
        assert!(!idx.holds_model(), "point() does not rebuild the model");
        assert_eq!(bits(&idx.into_model()), bits(&expected));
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
