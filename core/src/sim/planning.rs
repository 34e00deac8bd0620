//! What the planners see of the beliefs (SPEC 1.5, and the seed authors' code as options): how a
//! region's point entropies make its *weight* (greedy's score and the ergodic target), how the
//! target is floored, and whether `random` and `greedy` may stay.
//!
//! The defaults are SPEC's: the weight is the region entropy `h_i = max_m H(b_m)`, the target is
//! `max(h_i, w_min)` normalised, and `random` and `greedy` never stay. The seed authors' code
//! (`blue-ringed-octopus/ergodic_inspection`, commit `8d30fbc`) differs in all three:
//! - `map_manager.py`, `get_entropy`: a region's weight is the **sum** of its points' entropies
//!   (earlier commits: the median, quantiles, the mean) → [`RegionWeight::Sum`];
//! - `graph_planner.py`, `discounted_ergodic_markov_chain`: `w = h/Σh`, then `w + 0.001`,
//!   normalised → [`TargetFloor::Add`];
//! - `hierarchical_graph.py`, `compute_edges`, gives every region a self-loop, and the random and
//!   greedy strategies of `graph_planner.py` choose among those edges → `stay`.

use serde::{Deserialize, Serialize};

use super::backend::{AllRegionsKnown, point_entropy, target_distribution};

/// How a region's point entropies aggregate into its planning weight.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RegionWeight {
    /// The largest point entropy (SPEC 1.5, the paper's `h_i`).
    #[default]
    Max,
    /// The mean point entropy.
    Mean,
    /// The sum of the point entropies (the seed code).
    Sum,
}

impl RegionWeight {
    /// `max`, `mean`, `sum`.
    pub fn name(self) -> &'static str {
        match self {
            RegionWeight::Max => "max",
            RegionWeight::Mean => "mean",
            RegionWeight::Sum => "sum",
        }
    }

    /// Parses `max`, `mean` or `sum`.
    pub fn parse(text: &str) -> Option<Self> {
        [RegionWeight::Max, RegionWeight::Mean, RegionWeight::Sum]
            .into_iter()
            .find(|w| w.name() == text)
    }

    /// The weight of a region with `members` under `beliefs` (0 for an empty region).
    ///
    /// # Panics
    /// If a member is out of range of `beliefs`.
    pub fn of(self, beliefs: &[f64], members: &[usize]) -> f64 {
        let entropies = members.iter().map(|&m| point_entropy(beliefs[m]));
        match self {
            RegionWeight::Max => entropies.fold(0.0, f64::max),
            RegionWeight::Sum => entropies.sum(),
            RegionWeight::Mean if members.is_empty() => 0.0,
            RegionWeight::Mean => entropies.sum::<f64>() / members.len() as f64,
        }
    }
}

/// How the target keeps every weight positive (so that `W^{-1/2}` exists).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TargetFloor {
    /// `w_i ∝ max(h_i, w_min)` (SPEC 1.5).
    #[default]
    Clamp,
    /// `w_i ∝ h_i / Σ_j h_j + w_min` (the seed code's `w + 0.001`).
    Add,
}

impl TargetFloor {
    /// `clamp`, `add`.
    pub fn name(self) -> &'static str {
        match self {
            TargetFloor::Clamp => "clamp",
            TargetFloor::Add => "add",
        }
    }

    /// Parses `clamp` or `add`.
    pub fn parse(text: &str) -> Option<Self> {
        [TargetFloor::Clamp, TargetFloor::Add]
            .into_iter()
            .find(|f| f.name() == text)
    }
}

/// The planners' reading of the beliefs: a scenario's `planner` section. Every field is optional
/// (SPEC's defaults).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlannerSpec {
    /// How point entropies make a region's weight (greedy's score, the ergodic target).
    pub region_weight: RegionWeight,
    /// How the ergodic target is floored.
    pub target_floor: TargetFloor,
    /// Whether `random` and `greedy` may choose the current region (when the graph has
    /// self-loops), as in the seed code. SPEC: they never stay.
    pub stay: bool,
}

impl PlannerSpec {
    /// Whether every field is SPEC's (then scenario files leave the section out).
    pub fn is_default(&self) -> bool {
        *self == PlannerSpec::default()
    }

    /// The ergodic target from the region weights: SPEC 1.5's [`target_distribution`] with
    /// [`TargetFloor::Clamp`]; with [`TargetFloor::Add`] `(h/Σh + w_min)` normalised. Either way
    /// every weight at or below `w_min` means every region is known ([`AllRegionsKnown`]).
    pub fn target(&self, weights: &[f64], w_min: f64) -> Result<Vec<f64>, AllRegionsKnown> {
        let clamped = target_distribution(weights, w_min)?;
        match self.target_floor {
            TargetFloor::Clamp => Ok(clamped),
            TargetFloor::Add => {
                let clean: Vec<f64> = weights
                    .iter()
                    .map(|&h| if h >= 0.0 { h } else { std::f64::consts::LN_2 })
                    .collect();
                let total: f64 = clean.iter().sum();
                let n = clean.len() as f64;
                Ok(clean
                    .iter()
                    .map(|h| (h / total + w_min) / (1.0 + n * w_min))
                    .collect())
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn region_weights() {
        let b = [0.5, 0.1, 0.9, 0.0];
        let h = |x: f64| point_entropy(x);
        let m = [0usize, 1, 2, 3];
        assert_eq!(RegionWeight::Max.of(&b, &m), h(0.5));
        let sum = h(0.5) + h(0.1) + h(0.9);
        assert!((RegionWeight::Sum.of(&b, &m) - sum).abs() < 1e-15);
        assert!((RegionWeight::Mean.of(&b, &m) - sum / 4.0).abs() < 1e-15);
        assert_eq!(RegionWeight::Mean.of(&b, &[]), 0.0);
        assert_eq!(RegionWeight::parse("sum"), Some(RegionWeight::Sum));
        assert_eq!(RegionWeight::parse("median"), None);
    }

    #[test]
    fn floors() {
        let spec = PlannerSpec {
            target_floor: TargetFloor::Add,
            ..PlannerSpec::default()
        };
        // (h/Σh + 0.001)/(1 + 3·0.001): h = (0, 1, 3).
        let w = spec.target(&[0.0, 1.0, 3.0], 1e-3).unwrap();
        let want = [0.001 / 1.003, 0.251 / 1.003, 0.751 / 1.003];
        for (a, b) in w.iter().zip(want) {
            assert!((a - b).abs() < 1e-15, "{w:?}");
        }
        assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-15);
        // SPEC's clamp: (0.001, 1, 3)/4.001.
        let w = PlannerSpec::default()
            .target(&[0.0, 1.0, 3.0], 1e-3)
            .unwrap();
        assert!((w[0] - 0.001 / 4.001).abs() < 1e-15);
        assert!(spec.target(&[0.0, 1e-4], 1e-3).is_err());
        let json = serde_json::to_string(&PlannerSpec {
            region_weight: RegionWeight::Sum,
            target_floor: TargetFloor::Add,
            stay: true,
        })
        .unwrap();
        assert_eq!(
            json,
            r#"{"region_weight":"sum","target_floor":"add","stay":true}"#
        );
        assert!(serde_json::from_str::<PlannerSpec>(r#"{"weight": "sum"}"#).is_err());
    }
}
