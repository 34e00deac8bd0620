//! The detector's parameters (SPEC 1.2-1.4), with SPEC's defaults and their validation.

use serde::{Deserialize, Serialize};

use super::DetectorError;

/// Where a point's likelihood gathers its evidence (SPEC 1.3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Neighbourhood {
    /// The paper's rule (default): for each observed point `p`, the `k` nearest points of the
    /// same scan (`p` itself included), each with its own `D0`, `D1` computed against its own
    /// nearest reference point, give `P(χ²_{dof·k} > Σ D)`. One update of `p`'s nearest
    /// reference point per observed point, in scan order.
    #[default]
    Scan,
    /// The seed authors' code: each observed point's `D0`, `D1` are added to the `k` reference
    /// neighbours of its nearest reference point; each reference point that received `count`
    /// contributions in this scan is updated once with `P(χ²_{dof·count} > Σ D)`.
    Reference,
}

/// Which tail turns a reference point's summed evidence into a likelihood in
/// [`Neighbourhood::Reference`] mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ReferenceTail {
    /// `P(χ²_{dof·count} > Σ D)` of the summed squared halfspace distances (default; with
    /// `dof_per_point = 1` the seed code's April 2024 version, commit `637b7a3`).
    #[default]
    Chi2,
    /// The seed code's final version (`anomaly_detector.py`, `detect`): the distances are the
    /// *signed*, unsquared `z0 = n·(p − μ)/√s` and `z1 = (ε − n·(p − μ))/√s`, and the likelihood
    /// is the normal tail `P(Z > Σ z / √count)`.
    Normal,
}

impl ReferenceTail {
    fn is_default(&self) -> bool {
        *self == ReferenceTail::Chi2
    }
}

/// The detector's parameters. `Default` gives SPEC's (the paper's) values.
///
/// `epsilon` is a length in the units of the coordinates: the default 20 is the paper's
/// simulation value and must be set for real data (e.g. 0.02 for 2 cm on a model in metres).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DetectorParams {
    /// `ε`: how far outside the surface a point must lie to count as an anomaly (> 0).
    pub epsilon: f64,
    /// `k`: neighbourhood size (≥ 1; at most the scan size in [`Neighbourhood::Scan`] mode).
    pub k: usize,
    /// `c`: smoothing constant added to both likelihoods (≥ 0; the paper uses 0.5).
    pub smoothing: f64,
    /// Degrees of freedom each point contributes to the χ² test (> 0; the paper's 3).
    pub dof_per_point: f64,
    /// Where the likelihood gathers its evidence.
    pub neighbourhood: Neighbourhood,
    /// The tail of reference mode (`"chi2"`, default, or the seed code's `"normal"`; only with
    /// `neighbourhood = "reference"`). Not written when it is the default.
    #[serde(skip_serializing_if = "ReferenceTail::is_default")]
    pub tail: ReferenceTail,
}

impl Default for DetectorParams {
    fn default() -> Self {
        DetectorParams {
            epsilon: 20.0,
            k: 5,
            smoothing: 0.5,
            dof_per_point: 3.0,
            neighbourhood: Neighbourhood::Scan,
            tail: ReferenceTail::Chi2,
        }
    }
}

impl DetectorParams {
    /// Checks every parameter on its own. (`k` against the scan size is checked at each update.)
    pub fn validate(&self) -> Result<(), DetectorError> {
        if !(self.epsilon.is_finite() && self.epsilon > 0.0) {
            return Err(DetectorError::InvalidEpsilon(self.epsilon));
        }
        if self.k == 0 {
            return Err(DetectorError::ZeroK);
        }
        if !(self.smoothing.is_finite() && self.smoothing >= 0.0) {
            return Err(DetectorError::InvalidSmoothing(self.smoothing));
        }
        if !(self.dof_per_point.is_finite() && self.dof_per_point > 0.0) {
            return Err(DetectorError::InvalidDofPerPoint(self.dof_per_point));
        }
        if self.tail == ReferenceTail::Normal && self.neighbourhood != Neighbourhood::Reference {
            return Err(DetectorError::NormalTailNeedsReference);
        }
        Ok(())
    }
}

/// Checks one prior belief: it must lie in `[0, 1]` (NaN is rejected).
pub fn validate_prior(index: usize, value: f64) -> Result<(), DetectorError> {
    if (0.0..=1.0).contains(&value) {
        Ok(())
    } else {
        Err(DetectorError::InvalidPrior { index, value })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_specs() {
        let p = DetectorParams::default();
        assert_eq!(p.epsilon, 20.0);
        assert_eq!(p.k, 5);
        assert_eq!(p.smoothing, 0.5);
        assert_eq!(p.dof_per_point, 3.0);
        assert_eq!(p.neighbourhood, Neighbourhood::Scan);
        assert_eq!(p.validate(), Ok(()));
    }

    #[test]
    fn each_bad_parameter_is_named() {
        let d = DetectorParams::default();
        for eps in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let p = DetectorParams { epsilon: eps, ..d };
            assert!(matches!(
                p.validate(),
                Err(DetectorError::InvalidEpsilon(_))
            ));
            assert!(p.validate().unwrap_err().to_string().contains("epsilon"));
        }
        let p = DetectorParams { k: 0, ..d };
        assert_eq!(p.validate(), Err(DetectorError::ZeroK));
        for c in [-0.1, f64::NAN, f64::INFINITY] {
            let p = DetectorParams { smoothing: c, ..d };
            assert!(p.validate().unwrap_err().to_string().contains("smoothing"));
        }
        assert_eq!(
            DetectorParams {
                smoothing: 0.0,
                ..d
            }
            .validate(),
            Ok(())
        );
        for dof in [0.0, -3.0, f64::NAN] {
            let p = DetectorParams {
                dof_per_point: dof,
                ..d
            };
            assert!(
                p.validate()
                    .unwrap_err()
                    .to_string()
                    .contains("dof_per_point")
            );
        }
    }

    #[test]
    fn priors_outside_unit_interval_are_rejected() {
        assert_eq!(validate_prior(0, 0.0), Ok(()));
        assert_eq!(validate_prior(0, 1.0), Ok(()));
        for v in [-1e-12, 1.0 + 1e-12, f64::NAN, f64::INFINITY] {
            let e = validate_prior(7, v).unwrap_err();
            assert!(e.to_string().contains("reference point 7"), "{e}");
        }
    }

    #[test]
    fn params_read_from_json_with_defaults() {
        let p: DetectorParams =
            serde_json::from_str(r#"{"epsilon": 0.02, "neighbourhood": "reference"}"#).unwrap();
        assert_eq!(p.epsilon, 0.02);
        assert_eq!(p.k, 5);
        assert_eq!(p.neighbourhood, Neighbourhood::Reference);
        assert!(serde_json::from_str::<DetectorParams>(r#"{"epsilon": 1, "kk": 3}"#).is_err());
        // The tail: default not written, the seed code's read and written.
        assert!(!serde_json::to_string(&p).unwrap().contains("tail"));
        let q: DetectorParams =
            serde_json::from_str(r#"{"neighbourhood": "reference", "tail": "normal"}"#).unwrap();
        assert_eq!(q.tail, ReferenceTail::Normal);
        assert_eq!(q.validate(), Ok(()));
        assert!(
            serde_json::to_string(&q)
                .unwrap()
                .contains(r#""tail":"normal""#)
        );
        let bad = DetectorParams {
            tail: ReferenceTail::Normal,
            ..DetectorParams::default()
        };
        assert_eq!(bad.validate(), Err(DetectorError::NormalTailNeedsReference));
    }
}
