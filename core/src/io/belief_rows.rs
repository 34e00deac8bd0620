//! The rows of a belief file (one per reference point, in model order), read where they are held.
//!
//! A belief file's writer asks each row for its point, unit normal, belief and entropy. A
//! [`BeliefCloud`] holds them in model order; a [`ReferenceBeliefs`] reads the point and normal
//! from a [`ReferenceIndex`], which keeps them in its tree's order, so that `detect` writes its
//! file without first moving the whole model back into model order (48 bytes a point of fresh
//! memory, issue 12).

use super::ply::BeliefCloud;
use crate::detector::ReferenceIndex;

/// One belief file's rows, in model order.
pub trait BeliefRows: Sync {
    /// Number of rows (reference points).
    fn len(&self) -> usize;
    /// Whether there are no rows.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// The point and unit normal of row `r`.
    fn surface(&self, r: usize) -> ([f64; 3], [f64; 3]);
    /// A hint that [`BeliefRows::surface`] of row `r` is read soon (a writer calls it a few rows
    /// ahead), so that rows gathered from elsewhere start loading. Nothing by default; never a
    /// result.
    #[inline]
    fn prefetch(&self, _r: usize) {}
    /// `P(H1)` of row `r`.
    fn belief(&self, r: usize) -> f64;
    /// The entropy (nats) of row `r`.
    fn entropy(&self, r: usize) -> f64;
}

/// A cloud's four columns must have the same length: a writer asks for the length first, and
/// columns of different lengths panic there (a programming error, not bad input).
impl BeliefRows for BeliefCloud {
    fn len(&self) -> usize {
        let n = self.points.len();
        assert!(
            self.normals.len() == n && self.beliefs.len() == n && self.entropies.len() == n,
            "a belief cloud with columns of different lengths"
        );
        n
    }
    fn surface(&self, r: usize) -> ([f64; 3], [f64; 3]) {
        (self.points[r], self.normals[r])
    }
    fn belief(&self, r: usize) -> f64 {
        self.beliefs[r]
    }
    fn entropy(&self, r: usize) -> f64 {
        self.entropies[r]
    }
}

/// A detector's beliefs and entropies (reference order) beside the reference they belong to.
#[derive(Debug, Clone, Copy)]
pub struct ReferenceBeliefs<'a> {
    index: &'a ReferenceIndex,
    beliefs: &'a [f64],
    entropies: &'a [f64],
}

impl<'a> ReferenceBeliefs<'a> {
    /// `None` unless `beliefs` and `entropies` have one value per reference point.
    pub fn new(
        index: &'a ReferenceIndex,
        beliefs: &'a [f64],
        entropies: &'a [f64],
    ) -> Option<Self> {
        (beliefs.len() == index.len() && entropies.len() == index.len()).then_some(Self {
            index,
            beliefs,
            entropies,
        })
    }
}

impl BeliefRows for ReferenceBeliefs<'_> {
    fn len(&self) -> usize {
        self.index.len()
    }
    #[inline]
    fn surface(&self, r: usize) -> ([f64; 3], [f64; 3]) {
        self.index.point_and_normal(r)
    }
    #[inline]
    fn prefetch(&self, r: usize) {
        self.index.prefetch(r);
    }
    #[inline]
    fn belief(&self, r: usize) -> f64 {
        self.beliefs[r]
    }
    #[inline]
    fn entropy(&self, r: usize) -> f64 {
        self.entropies[r]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::detector::ReferenceModel;
    use crate::io::ply::{PlyEncoding, write_belief_ply_into};

    #[test]
    fn a_reference_writes_the_bytes_of_its_model_in_model_order() {
        // Points in an order far from any tree's, with normals to be normalised.
        let n = 70_000;
        let f = |i: usize, k: usize| ((i * 7919 + k * 104_729) % 10_007) as f64 / 97.0;
        let model = ReferenceModel {
            points: (0..n).map(|i| [f(i, 0), f(i, 1), -f(i, 2)]).collect(),
            normals: (0..n)
                .map(|i| [1.0 + f(i, 3), 2.0, f(i, 4) - 50.0])
                .collect(),
        };
        let index = ReferenceIndex::new(model).unwrap();
        let beliefs: Vec<f64> = (0..n).map(|i| (i % 101) as f64 / 100.0).collect();
        let entropies: Vec<f64> = (0..n).map(|i| (i % 13) as f64 / 20.0).collect();
        let rows = ReferenceBeliefs::new(&index, &beliefs, &entropies).unwrap();
        let m = index.model();
        let cloud = BeliefCloud {
            points: m.points.clone(),
            normals: m.normals.clone(),
            beliefs: beliefs.clone(),
            entropies: entropies.clone(),
        };
        let change: Vec<f64> = (0..n).map(|i| i as f64 * -1e-4).collect();
        for enc in [PlyEncoding::Ascii, PlyEncoding::BinaryLittleEndian] {
            let (mut a, mut b) = (Vec::new(), Vec::new());
            write_belief_ply_into(&mut a, &rows, Some(&change), enc).unwrap();
            write_belief_ply_into(&mut b, &cloud, Some(&change), enc).unwrap();
            assert!(a == b, "{enc:?}: the index's rows differ from the model's");
        }
        for r in [0, 1, 4096, n - 1] {
            assert_eq!(rows.surface(r), (m.points[r], m.normals[r]));
        }
    }

    #[test]
    fn columns_of_other_lengths_are_refused() {
        let model = ReferenceModel {
            points: vec![[0.0; 3], [1.0, 0.0, 0.0]],
            normals: vec![[0.0, 0.0, 1.0]; 2],
        };
        let index = ReferenceIndex::new(model).unwrap();
        assert!(ReferenceBeliefs::new(&index, &[0.5], &[0.1, 0.2]).is_none());
        assert!(ReferenceBeliefs::new(&index, &[0.5, 0.5], &[0.1]).is_none());
        assert_eq!(
            ReferenceBeliefs::new(&index, &[0.5, 0.5], &[0.1, 0.2]).map(|r| r.len()),
            Some(2)
        );
    }
}
