//! The point-by-point Bayesian anomaly detector of SPEC section 1 (issue 2).
//!
//! A reference model (points on the CAD surface with unit normals) is indexed once
//! ([`ReferenceIndex`], shared with `Arc`). A [`Detector`] holds one belief `P(H1)` ("this part of
//! the structure deviates from the model") per reference point and folds scans into them:
//!
//! 1. [`pose`]: a sensor-frame scan becomes a world-frame [`Scan`] with per-point covariances
//!    `Σ_p = J Σ_X Jᵀ + R Σ_{p/X} Rᵀ` (2-D and SE(3) poses) — [`scan_to_world`].
//! 2. [`halfspace`]: each observed point's squared Mahalanobis distances `D0` (to "on or behind
//!    the surface") and `D1` (to "at least ε outside") against its nearest reference point.
//! 3. [`likelihood`]: a neighbourhood pools them into `P(χ²_{dof·k} > Σ D)`, computed in log space
//!    by [`chi2`] (no underflow in the far tails).
//! 4. [`bayes`]: the smoothed recursive Bayes update of the reference point's belief.
//! 5. [`region`]: entropies, region anomaly probability and the sequencer's target distribution.
//!
//! Issue 13 adds a third neighbourhood, [`support`]: each reference point pools the signed
//! offsets of the observed points around it (a radius sized from the scan's density and noise)
//! and tests the mean under an outward, inward or two-sided [`Hypothesis`].
//! [`roc`] scores beliefs against a truth (ROC AUC, recall at a false-positive rate).
//!
//! Everything is plain data in and out; errors are [`DetectorError`] values that name the
//! parameter, point or matrix at fault. With the `parallel` feature the per-point work runs on
//! rayon; the numbers are the same on any thread count and without the feature (WASM).

pub mod bayes;
pub mod chi2;
mod covariance;
mod error;
mod filter;
pub mod halfspace;
mod kdtree;
pub mod likelihood;
pub(crate) mod parallel;
mod params;
pub mod pose;
pub(crate) mod prefetch;
mod reference;
pub mod region;
pub mod roc;
mod scan;
mod stream;
pub mod support;

pub use bayes::bayes_update;
pub use chi2::{ChiSquareTail, ln_chi2_sf, ln_gamma, ln_normal_sf};
pub use error::{CovarianceOf, DetectorError, SpdFailure};
pub use filter::{Detector, UpdateReport};
pub use halfspace::{HalfspaceDistances, halfspace_distances};
pub use likelihood::{LogLikelihoods, PointEvidence};
pub use params::{
    DetectorParams, Hypothesis, Neighbourhood, ReferenceTail, SUPPORT_SMOOTHING, validate_prior,
};
pub use pose::{Perturbation, Pose2, Pose3, propagate_2d, propagate_3d, scan_to_world};
pub use reference::{ReferenceIndex, ReferenceModel};
pub use region::{
    AllRegionsKnown, DEFAULT_W_MIN, point_entropy, region_anomaly_probability, region_entropy,
    target_distribution,
};
pub use scan::{Scan, ScanCovariance};
pub use stream::ScanFold;
pub use support::{PooledOffset, SupportSizing};

#[cfg(test)]
mod tests;
