//! TEMPORARY (not committed): the detector contract types from docs/ARCHITECTURE.md, until the
//! detector branch lands.
#[derive(Debug, Clone, PartialEq)]
pub struct ReferenceModel {
    pub points: Vec<[f64; 3]>,
    pub normals: Vec<[f64; 3]>,
}
#[derive(Debug, Clone, PartialEq)]
pub enum ScanCovariance {
    Shared([[f64; 3]; 3]),
    PerPoint(Vec<[[f64; 3]; 3]>),
}
#[derive(Debug, Clone, PartialEq)]
pub struct Scan {
    pub points: Vec<[f64; 3]>,
    pub covariance: ScanCovariance,
}
pub fn point_entropy(b: f64) -> f64 {
    let t = |p: f64| if p > 0.0 { -p * p.ln() } else { 0.0 };
    t(b) + t(1.0 - b)
}
pub fn region_entropy(beliefs: &[f64], members: &[usize]) -> f64 {
    members
        .iter()
        .map(|&m| point_entropy(beliefs[m]))
        .fold(0.0, f64::max)
}
pub fn region_anomaly_probability(beliefs: &[f64], members: &[usize]) -> f64 {
    members.iter().map(|&m| beliefs[m]).fold(0.0, f64::max)
}
