//! A scan in world frame: points and their covariances `Σ_p`.

use serde::{Deserialize, Serialize};

use super::covariance::check_spd3;
use super::parallel::first_index;
use super::{CovarianceOf, DetectorError};

/// The covariance of every point of a scan (world frame).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ScanCovariance {
    /// One covariance for all points (e.g. a sensor with known noise and a known pose).
    Shared([[f64; 3]; 3]),
    /// One covariance per point, in point order (e.g. from [`super::scan_to_world`]).
    PerPoint(Vec<[[f64; 3]; 3]>),
}

impl ScanCovariance {
    /// `σ² I`.
    pub fn isotropic(sigma: f64) -> Self {
        Self::diagonal([sigma * sigma; 3])
    }

    /// `diag(vx, vy, vz)` (variances).
    pub fn diagonal(variances: [f64; 3]) -> Self {
        let [x, y, z] = variances;
        ScanCovariance::Shared([[x, 0.0, 0.0], [0.0, y, 0.0], [0.0, 0.0, z]])
    }

    /// The covariance of point `i`.
    ///
    /// # Panics
    /// For `PerPoint` with `i` out of range.
    #[inline]
    pub fn of(&self, i: usize) -> &[[f64; 3]; 3] {
        match self {
            ScanCovariance::Shared(c) => c,
            ScanCovariance::PerPoint(cs) => &cs[i],
        }
    }
}

/// Points observed in one scan, in world frame, with their covariances.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scan {
    pub points: Vec<[f64; 3]>,
    pub covariance: ScanCovariance,
}

impl Scan {
    pub fn new(points: Vec<[f64; 3]>, covariance: ScanCovariance) -> Self {
        Scan { points, covariance }
    }

    pub fn len(&self) -> usize {
        self.points.len()
    }

    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Checks the scan on its own: not empty, at most `u32::MAX` points, finite coordinates,
    /// one covariance per point when per point, each covariance symmetric positive definite.
    /// Failures name the first offending point.
    pub fn validate(&self) -> Result<(), DetectorError> {
        let n = self.points.len();
        if n == 0 {
            return Err(DetectorError::EmptyScan);
        }
        if n > u32::MAX as usize {
            return Err(DetectorError::ScanTooLarge(n));
        }
        let pts = &self.points;
        if let Some(index) = first_index(n, |i| pts[i].iter().any(|v| !v.is_finite())) {
            return Err(DetectorError::NonFiniteScanPoint {
                index,
                point: pts[index],
            });
        }
        match &self.covariance {
            ScanCovariance::Shared(c) => check_spd3(c).map_err(|failure| DetectorError::NotSpd {
                of: CovarianceOf::SharedScan,
                failure,
            }),
            ScanCovariance::PerPoint(cs) => {
                if cs.len() != n {
                    return Err(DetectorError::CovarianceCount {
                        points: n,
                        covariances: cs.len(),
                    });
                }
                match first_index(n, |i| check_spd3(&cs[i]).is_err()) {
                    None => Ok(()),
                    Some(i) => Err(DetectorError::NotSpd {
                        of: CovarianceOf::ScanPoint(i),
                        failure: check_spd3(&cs[i])
                            .err()
                            .unwrap_or(super::SpdFailure::NonFinite),
                    }),
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::detector::SpdFailure;

    #[test]
    fn validation_names_the_point() {
        let good = Scan::new(
            vec![[0.0; 3], [1.0, 2.0, 3.0]],
            ScanCovariance::isotropic(0.1),
        );
        assert_eq!(good.validate(), Ok(()));
        assert_eq!(
            Scan::new(vec![], ScanCovariance::isotropic(0.1)).validate(),
            Err(DetectorError::EmptyScan)
        );
        let mut s = good.clone();
        s.points[1][2] = f64::INFINITY;
        let e = s.validate().unwrap_err();
        assert!(
            e.to_string().starts_with("scan point 1 has a non-finite"),
            "{e}"
        );
        let s = Scan::new(good.points.clone(), ScanCovariance::isotropic(0.0));
        let e = s.validate().unwrap_err();
        assert!(e.to_string().contains("shared scan covariance"), "{e}");
        let id = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let mut asym = id;
        asym[0][2] = 0.5;
        let s = Scan::new(
            good.points.clone(),
            ScanCovariance::PerPoint(vec![id, asym]),
        );
        assert_eq!(
            s.validate(),
            Err(DetectorError::NotSpd {
                of: CovarianceOf::ScanPoint(1),
                failure: SpdFailure::NotSymmetric
            })
        );
        assert!(
            s.validate()
                .unwrap_err()
                .to_string()
                .contains("scan point 1")
        );
        let s = Scan::new(good.points.clone(), ScanCovariance::PerPoint(vec![id]));
        assert_eq!(
            s.validate(),
            Err(DetectorError::CovarianceCount {
                points: 2,
                covariances: 1
            })
        );
    }
}
