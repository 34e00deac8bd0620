//! Folding a scan that arrives in chunks (issue 12): a LAS, LAZ or E57 station of tens of millions
//! of points is read a chunk at a time and never held as a file, a point cloud and a [`Scan`] at
//! once.
//!
//! The result is bit-identical to [`Detector::update`] of the whole scan, on any chunk size and
//! thread count, because every number is computed by the same code from the same inputs:
//!
//! - A point's evidence (its nearest reference point, `D0`, `D1`) depends on the point and the
//!   reference alone (the nearest-point search has a total order: distance, then index), so it is
//!   the same whichever chunk the point arrives in.
//! - [`Neighbourhood::Reference`]: each point adds its evidence to the sums of the reference
//!   neighbours of its nearest reference point; the chunks are added in scan order, so each
//!   sum sees the same additions in the same order as in the whole scan. Memory: the
//!   reference, the beliefs, the per-reference sums and one chunk.
//! - [`Neighbourhood::Scan`]: the likelihood of a point pools the `D0`, `D1` of its `k` nearest
//!   *scan* points, and those may lie in any chunk (chunks follow the file, not space: the k
//!   nearest of the last point of one chunk are often in the next, and a scanner that sweeps
//!   back over a place puts them chunks apart). So the fold keeps every scan point's position
//!   (24 bytes a point) and, at the end, builds the scan's tree and runs the whole-scan
//!   neighbourhood over them: exact, with the file's bytes, attributes and the reader's buffers
//!   held one chunk at a time.
//! - [`Neighbourhood::Support`] (issue 13): a scan's support radius comes from the whole scan's
//!   density, and a reference point pools every scan point whose foot lies within it, so the fold
//!   keeps the positions as in scan mode and runs the whole-scan update at the end.

use std::sync::Arc;

use super::covariance::check_spd3;
use super::filter::Detector;
use super::likelihood::{Distances, observe};
use super::parallel::first_index;
use super::{CovarianceOf, DetectorError, Neighbourhood, Scan, ScanCovariance, UpdateReport};

/// A scan being folded into a [`Detector`] chunk by chunk ([`Detector::fold`]). Nothing changes
/// the beliefs until [`ScanFold::finish`]; dropping a fold leaves them as they were.
pub struct ScanFold<'d> {
    detector: &'d mut Detector,
    covariance: [[f64; 3]; 3],
    /// Points pushed so far.
    seen: usize,
    /// Scan mode: every position, in scan order.
    points: Vec<[f64; 3]>,
    /// Reference mode: the per-reference sums, taken from the detector while the fold runs.
    table: Option<Arc<[u32]>>,
}

impl Detector {
    /// Starts folding a scan whose points (world frame) share one covariance; push its points
    /// in scan order with [`ScanFold::push`], then [`ScanFold::finish`]. The covariance is
    /// checked here.
    pub fn fold(&mut self, covariance: [[f64; 3]; 3]) -> Result<ScanFold<'_>, DetectorError> {
        check_spd3(&covariance).map_err(|failure| DetectorError::NotSpd {
            of: CovarianceOf::SharedScan,
            failure,
        })?;
        let table = self.reference_table();
        Ok(ScanFold {
            detector: self,
            covariance,
            seen: 0,
            points: Vec::new(),
            table,
        })
    }
}

/// `e` with a point index counted from the scan's start rather than the chunk's.
fn shift(e: DetectorError, start: usize) -> DetectorError {
    match e {
        DetectorError::NonFiniteScanPoint { index, point } => DetectorError::NonFiniteScanPoint {
            index: index + start,
            point,
        },
        DetectorError::BadNormalVariance { index, value } => DetectorError::BadNormalVariance {
            index: index + start,
            value,
        },
        e => e,
    }
}

impl ScanFold<'_> {
    /// Points pushed so far.
    pub fn len(&self) -> usize {
        self.seen
    }

    pub fn is_empty(&self) -> bool {
        self.seen == 0
    }

    /// Makes room for `points` more points where the fold keeps positions (scan and support
    /// modes), so a scan whose size is known (a LAS header, an E57 record count) is held in
    /// exactly its size. A hint: where the memory cannot be had it does nothing, and the fold
    /// grows as needed.
    pub fn reserve(&mut self, points: usize) {
        if self.table.is_none() {
            let _ = self.points.try_reserve_exact(points);
        }
    }

    /// Adds the next points of the scan, in scan order. Fails on a non-finite point (named by
    /// its index in the scan) and, in reference mode, on a point whose variance along its
    /// reference normal is not positive.
    pub fn push(&mut self, chunk: &[[f64; 3]]) -> Result<(), DetectorError> {
        if chunk.is_empty() {
            return Ok(());
        }
        let start = self.seen;
        if let Some(i) = first_index(chunk.len(), |i| chunk[i].iter().any(|v| !v.is_finite())) {
            return Err(DetectorError::NonFiniteScanPoint {
                index: start + i,
                point: chunk[i],
            });
        }
        if start + chunk.len() > u32::MAX as usize {
            return Err(DetectorError::ScanTooLarge(start + chunk.len()));
        }
        self.seen += chunk.len();
        match &self.table {
            None => self.points.extend_from_slice(chunk),
            Some(table) => {
                let scan = Scan::new(chunk.to_vec(), ScanCovariance::Shared(self.covariance));
                let params = *self.detector.params();
                let obs = observe(
                    self.detector.index(),
                    &scan,
                    params.epsilon,
                    Distances::for_tail(params.tail),
                )
                .map_err(|e| shift(e, start))?;
                let rank = obs.rank();
                let in_scan_order = rank.iter().map(|&j| obs.evidence[j as usize]);
                let table = Arc::clone(table);
                self.detector.accumulate(&table, in_scan_order);
            }
        }
        Ok(())
    }

    /// Applies the scan to the beliefs and reports what changed, as [`Detector::update`] of the
    /// whole scan would.
    pub fn finish(mut self) -> Result<UpdateReport, DetectorError> {
        let table = self.table.take();
        let points = std::mem::take(&mut self.points);
        if self.seen == 0 {
            if table.is_some() {
                self.detector.discard_accumulated();
            }
            return Err(DetectorError::EmptyScan);
        }
        match table {
            Some(_) => self.detector.apply_accumulated(),
            None => {
                debug_assert_ne!(
                    self.detector.params().neighbourhood,
                    Neighbourhood::Reference
                );
                let scan = Scan::new(points, ScanCovariance::Shared(self.covariance));
                self.detector.update_owned(scan)
            }
        }
    }
}

impl Drop for ScanFold<'_> {
    fn drop(&mut self) {
        // An abandoned fold (an error while reading) leaves no partial sums behind. After
        // `finish` the sums are already clear and this is a no-op.
        if self.table.is_some() {
            self.detector.discard_accumulated();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::detector::{DetectorParams, ReferenceIndex, ReferenceModel, ReferenceTail};
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// A wavy sheet with a bump, a scan of it with noise, points in a random (file) order.
    fn case(n_ref: usize, n_scan: usize) -> (Arc<ReferenceIndex>, Vec<[f64; 3]>) {
        let mut rng = ChaCha8Rng::seed_from_u64(12);
        let mut model = ReferenceModel::default();
        for _ in 0..n_ref {
            let (x, y): (f64, f64) = (rng.random_range(0.0..1.0), rng.random_range(0.0..1.0));
            model.points.push([x, y, 0.1 * (3.0 * x).sin()]);
            model.normals.push([-0.3 * (3.0 * x).cos(), 0.0, 1.0]);
        }
        let points = (0..n_scan)
            .map(|_| {
                let (x, y): (f64, f64) = (rng.random_range(0.0..1.0), rng.random_range(0.0..1.0));
                let bump = if (x - 0.5).abs() < 0.1 && (y - 0.5).abs() < 0.1 {
                    0.1
                } else {
                    0.0
                };
                let z = 0.1 * (3.0 * x).sin() + bump + rng.random_range(-0.03..0.03);
                [x, y, z]
            })
            .collect();
        (Arc::new(ReferenceIndex::new(model).unwrap()), points)
    }

    const COV: [[f64; 3]; 3] = [[4e-4, 0.0, 1e-5], [0.0, 4e-4, 0.0], [1e-5, 0.0, 4e-4]];

    fn modes() -> Vec<DetectorParams> {
        let p = DetectorParams {
            epsilon: 0.05,
            ..DetectorParams::default()
        };
        vec![
            p,
            DetectorParams {
                neighbourhood: Neighbourhood::Reference,
                ..p
            },
            DetectorParams {
                neighbourhood: Neighbourhood::Reference,
                tail: ReferenceTail::Normal,
                ..p
            },
            DetectorParams::support(0.05),
        ]
    }

    fn whole(
        index: &Arc<ReferenceIndex>,
        p: DetectorParams,
        points: &[[f64; 3]],
    ) -> (Vec<f64>, UpdateReport) {
        let mut d = Detector::with_prior(index.clone(), 0.5, p).unwrap();
        let scan = Scan::new(points.to_vec(), ScanCovariance::Shared(COV));
        d.update(&scan).unwrap();
        // twice, so that the second scan starts from beliefs and sums left by the first
        let r = d.update(&scan).unwrap();
        (d.beliefs().to_vec(), r)
    }

    fn chunked(
        index: &Arc<ReferenceIndex>,
        p: DetectorParams,
        points: &[[f64; 3]],
        chunk: usize,
    ) -> (Vec<f64>, UpdateReport) {
        let mut d = Detector::with_prior(index.clone(), 0.5, p).unwrap();
        let mut last = None;
        for _ in 0..2 {
            let mut f = d.fold(COV).unwrap();
            for c in points.chunks(chunk) {
                f.push(c).unwrap();
            }
            assert_eq!(f.len(), points.len());
            last = Some(f.finish().unwrap());
        }
        (d.beliefs().to_vec(), last.unwrap())
    }

    #[test]
    fn chunked_folds_equal_the_whole_scan_bit_for_bit() {
        let (index, points) = case(3000, 5000);
        for p in modes() {
            let (want, report) = whole(&index, p, &points);
            // a case where the scan moves beliefs both ways, so equality means something
            let (lo, hi) = want
                .iter()
                .fold((1.0f64, 0.0f64), |(l, h), &b| (l.min(b), h.max(b)));
            assert!(
                lo < 0.4 && hi > 0.6,
                "{:?}: beliefs in [{lo}, {hi}]",
                p.neighbourhood
            );
            for chunk in [1, 7, 1000, 4999, 5000, 1 << 20] {
                let (got, r) = chunked(&index, p, &points, chunk);
                assert_eq!(got, want, "{:?} chunk {chunk}", p.neighbourhood);
                assert_eq!(r, report);
            }
        }
    }

    #[cfg(feature = "parallel")]
    #[test]
    fn chunked_folds_do_not_depend_on_the_thread_count() {
        let (index, points) = case(2000, 20_000);
        for p in modes() {
            let (want, _) = whole(&index, p, &points);
            for threads in [1, 2, 3] {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                let (got, _) = pool.install(|| chunked(&index, p, &points, 3333));
                assert_eq!(got, want, "{:?} {threads} threads", p.neighbourhood);
            }
        }
    }

    #[test]
    fn errors_name_the_point_in_the_scan_and_leave_the_beliefs_alone() {
        let (index, mut points) = case(500, 300);
        points[250][1] = f64::NAN;
        for p in modes() {
            let mut d = Detector::with_prior(index.clone(), 0.5, p).unwrap();
            {
                let mut f = d.fold(COV).unwrap();
                f.push(&points[..200]).unwrap();
                let e = f.push(&points[200..]).unwrap_err();
                assert!(
                    matches!(e, DetectorError::NonFiniteScanPoint { index: 250, .. }),
                    "{e}"
                );
            }
            assert!(d.beliefs().iter().all(|&b| b == 0.5));
            // The abandoned fold left no sums behind: a clean scan gives what a fresh detector gives.
            let good = &points[..200];
            let mut f = d.fold(COV).unwrap();
            f.push(good).unwrap();
            f.finish().unwrap();
            let (want, _) = {
                let mut fresh = Detector::with_prior(index.clone(), 0.5, p).unwrap();
                let r = fresh
                    .update(&Scan::new(good.to_vec(), ScanCovariance::Shared(COV)))
                    .unwrap();
                (fresh.beliefs().to_vec(), r)
            };
            assert_eq!(d.beliefs(), &want[..]);
            let f = d.fold(COV).unwrap();
            assert_eq!(f.finish().unwrap_err(), DetectorError::EmptyScan);
        }
        let mut d = Detector::with_prior(index, 0.5, DetectorParams::default()).unwrap();
        let bad = [[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, -1.0]];
        assert!(matches!(
            d.fold(bad).err().unwrap(),
            DetectorError::NotSpd {
                of: CovarianceOf::SharedScan,
                ..
            }
        ));
    }
}
