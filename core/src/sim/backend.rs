//! The detector and sequencer names the simulation uses, in one place (see docs/ARCHITECTURE.md).

pub use crate::detector::{
    AllRegionsKnown, Detector, DetectorParams, ReferenceIndex, ReferenceModel, ReferenceTail, Scan,
    ScanCovariance, UpdateReport, point_entropy, region_anomaly_probability, region_entropy,
    target_distribution,
};
pub use crate::sequencer::plan::{exact_plan, rollout_plan, tv_distance};
pub use crate::sequencer::{
    ChainMethod, DesignOptions, Region as GraphRegion, RegionGraph, design_chain,
};

/// The reference indices a detector update changed (ascending, each once).
pub fn changed_indices(report: &UpdateReport) -> &[usize] {
    &report.updated
}
