//! The machine-readable summary of a detector run (`ergoscan detect --summary FILE` / `--json`):
//! what was read, the parameters, per scan what changed, the beliefs overall, the flagged points
//! grouped into clusters (where the anomalies are), and the per-region figures.

use serde::{Deserialize, Serialize};

use super::regions::RegionSummary;
use crate::detector::{DetectorParams, ReferenceIndex};

/// The `format` value of a summary.
pub const SUMMARY_FORMAT: &str = "ergoscan-detect-summary";
/// The summary version this build writes.
pub const SUMMARY_VERSION: u32 = 1;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DetectSummary {
    pub format: String,
    pub version: u32,
    pub reference: ReferenceSummary,
    pub params: DetectorParams,
    pub prior: f64,
    pub scans: Vec<ScanSummary>,
    pub beliefs: BeliefSummary,
    /// Per region, in the order of the region file; empty without `--regions`.
    pub regions: Vec<RegionSummary>,
    /// The belief PLY written.
    pub output: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReferenceSummary {
    pub file: String,
    /// `"mesh"` (sampled) or `"points"` (a point cloud with normals, used as it is).
    pub kind: String,
    pub points: usize,
    /// Mesh only: triangles read, triangles skipped for zero area, sampled area, sampling seed.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub triangles: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub degenerate_triangles: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub area: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub seed: Option<u64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScanSummary {
    pub file: String,
    /// `"world"`, `"sensor"` (from a manifest).
    pub frame: String,
    pub points: usize,
    /// Reference points whose belief this scan changed.
    pub reference_points_updated: usize,
    /// Bayes updates applied.
    pub updates: usize,
    /// Wall-clock seconds spent reading the scan (and moving it to the world frame) and in the
    /// detector's update (measured by the caller; 0 where not measured).
    #[serde(default)]
    pub read_seconds: f64,
    #[serde(default)]
    pub update_seconds: f64,
    /// Points dropped before the fold for an intensity below `--min-intensity` (not written
    /// when 0).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub below_min_intensity: u64,
}

fn is_zero(n: &u64) -> bool {
    *n == 0
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BeliefSummary {
    pub min: f64,
    pub max: f64,
    pub mean: f64,
    /// Largest point entropy (nats).
    pub max_entropy: f64,
    /// Reference points updated by at least one scan.
    pub observed: usize,
    /// A point is flagged when its belief is above this.
    pub flag_threshold: f64,
    pub flagged: usize,
    /// The flagged points grouped by proximity, largest first.
    pub clusters: Vec<Cluster>,
}

/// Flagged reference points that lie together (single linkage within `link` distance).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Cluster {
    pub points: usize,
    pub centroid: [f64; 3],
    pub min: [f64; 3],
    pub max: [f64; 3],
    pub max_belief: f64,
}

/// Summary statistics of the beliefs, with the flagged points clustered.
///
/// Clusters join flagged points closer than `link` (single linkage through the reference k-d
/// tree); pass e.g. three times the reference point spacing ([`typical_spacing`]).
pub fn belief_summary(
    index: &ReferenceIndex,
    beliefs: &[f64],
    entropies: &[f64],
    observed: usize,
    flag_threshold: f64,
    link: f64,
) -> BeliefSummary {
    let n = beliefs.len().max(1) as f64;
    let flagged: Vec<usize> = (0..beliefs.len())
        .filter(|&i| beliefs[i] > flag_threshold)
        .collect();
    BeliefSummary {
        min: beliefs.iter().copied().fold(f64::INFINITY, f64::min),
        max: beliefs.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        mean: beliefs.iter().sum::<f64>() / n,
        max_entropy: entropies.iter().copied().fold(0.0, f64::max),
        observed,
        flag_threshold,
        flagged: flagged.len(),
        clusters: clusters(index, beliefs, &flagged, link),
    }
}

fn find(parent: &mut [usize], mut i: usize) -> usize {
    while parent[i] != i {
        parent[i] = parent[parent[i]];
        i = parent[i];
    }
    i
}

fn clusters(index: &ReferenceIndex, beliefs: &[f64], flagged: &[usize], link: f64) -> Vec<Cluster> {
    // Position in `flagged` of each flagged reference point.
    let mut slot = std::collections::HashMap::with_capacity(flagged.len());
    for (s, &i) in flagged.iter().enumerate() {
        slot.insert(i, s);
    }
    let mut parent: Vec<usize> = (0..flagged.len()).collect();
    for (s, &i) in flagged.iter().enumerate() {
        for j in index.within(&index.point(i), link) {
            if let Some(&t) = slot.get(&j) {
                let (a, b) = (find(&mut parent, s), find(&mut parent, t));
                if a != b {
                    parent[a.max(b)] = a.min(b);
                }
            }
        }
    }
    let mut groups: std::collections::BTreeMap<usize, Vec<usize>> = Default::default();
    for (s, &i) in flagged.iter().enumerate() {
        let r = find(&mut parent, s);
        groups.entry(r).or_default().push(i);
    }
    let mut out: Vec<Cluster> = groups
        .into_values()
        .map(|members| {
            let mut min = [f64::INFINITY; 3];
            let mut max = [f64::NEG_INFINITY; 3];
            let mut sum = [0.0; 3];
            let mut best: f64 = 0.0;
            for &i in &members {
                let p = index.point(i);
                for k in 0..3 {
                    min[k] = min[k].min(p[k]);
                    max[k] = max[k].max(p[k]);
                    sum[k] += p[k];
                }
                best = best.max(beliefs[i]);
            }
            let m = members.len() as f64;
            Cluster {
                points: members.len(),
                centroid: sum.map(|s| s / m),
                min,
                max,
                max_belief: best,
            }
        })
        .collect();
    out.sort_by_key(|c| std::cmp::Reverse(c.points));
    out
}

/// The median distance from a reference point to its nearest other reference point, over up to
/// 2000 points spread evenly through the model (0 for a single point).
pub fn typical_spacing(index: &ReferenceIndex) -> f64 {
    let n = index.len();
    if n < 2 {
        return 0.0;
    }
    let step = (n / 2000).max(1);
    let mut d: Vec<f64> = (0..n)
        .step_by(step)
        .map(|i| {
            let p = index.point(i);
            let nn = index.nearest_n(&p, 2);
            let j = if nn[0] == i { nn[1] } else { nn[0] };
            let q = index.point(j);
            ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
        })
        .collect();
    d.sort_by(f64::total_cmp);
    d[d.len() / 2]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::detector::{ReferenceModel, point_entropy};

    #[test]
    fn flagged_points_cluster_by_proximity() {
        // A line of points 1 apart; flagged: 2, 3, 4 (one group) and 10 (another).
        let points: Vec<[f64; 3]> = (0..20).map(|i| [i as f64, 0.0, 0.0]).collect();
        let index = ReferenceIndex::new(ReferenceModel {
            normals: vec![[0.0, 0.0, 1.0]; points.len()],
            points,
        })
        .unwrap();
        let mut beliefs = vec![0.1; 20];
        for i in [2, 3, 4] {
            beliefs[i] = 0.95;
        }
        beliefs[10] = 0.99;
        assert!((typical_spacing(&index) - 1.0).abs() < 1e-12);
        let h: Vec<f64> = beliefs.iter().map(|&b| point_entropy(b)).collect();
        let s = belief_summary(&index, &beliefs, &h, 20, 0.9, 1.5);
        // the largest entropy is that of the 0.1 beliefs
        assert_eq!(s.max_entropy, point_entropy(0.1));
        assert_eq!(s.flagged, 4);
        assert_eq!(s.clusters.len(), 2);
        assert_eq!(s.clusters[0].points, 3);
        assert_eq!(s.clusters[0].centroid, [3.0, 0.0, 0.0]);
        assert_eq!(s.clusters[0].min, [2.0, 0.0, 0.0]);
        assert_eq!(s.clusters[1].max_belief, 0.99);
        assert!((s.mean - (16.0 * 0.1 + 3.0 * 0.95 + 0.99) / 20.0).abs() < 1e-12);
        // A wider link joins them.
        assert_eq!(
            belief_summary(&index, &beliefs, &h, 20, 0.9, 6.5)
                .clusters
                .len(),
            1
        );
    }
}
