//! The detector and sequencer names the simulation uses, in one place (see docs/ARCHITECTURE.md).

pub use super::standin::detector::{
    Detector, DetectorParams, Neighbourhood, ReferenceIndex,
    ReferenceModel, Scan, ScanCovariance, region_anomaly_probability, region_entropy,
    target_distribution,
};
pub use super::standin::sequencer::{
    ChainMethod, DesignOptions, RegionGraph,
    design_chain, exact_plan, rollout_plan,
};

/// The reference indices a detector update changed.
pub fn changed_indices(report: &super::standin::detector::UpdateReport) -> &[usize] {
    &report.changed
}
