//! Readings of the study: the paper's (SPEC, the default), the seed authors' code
//! (`blue-ringed-octopus/ergodic_inspection`, commit `8d30fbc`), and each of the code's four
//! differences alone on top of the paper's reading:
//!
//! 1. `authors-detector`: the detector's `reference` neighbourhood with the code's normal tail
//!    (`anomaly_detector.py`: one update per reference point per scan, `P(Z > Σ z / √n)`);
//! 2. `authors-chain`: the ergodic policy samples the designed chain instead of planning with
//!    rollouts (`graph_planner.py`, `waypoint_placement_ros.py`: `ergodic-chain`, redesigned every
//!    `K = 10` moves);
//! 3. `authors-stay`: `random` and `greedy` may stay (every region has a self-loop in the code);
//! 4. `authors-target`: a region's weight is the sum of its point entropies, the target floored by
//!    `w + 0.001` (`map_manager.py`, `graph_planner.py`).
//!
//! `authors-code` switches all four on; its ergodic policy is `ergodic-chain` with the code's chain,
//! the time-discounted ergodic chain (`demc`). A reading sets every field it is about, so
//! `paper` also resets a scenario file's options to SPEC's.

use super::backend::{DetectorParams, ReferenceTail};
use super::planning::{PlannerSpec, RegionWeight, TargetFloor};
use super::policy::MethodName;
use super::scenario::ScenarioFile;
use crate::detector::Neighbourhood;

/// One reading of the study.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Reading {
    Paper,
    AuthorsCode,
    AuthorsDetector,
    AuthorsChain,
    AuthorsStay,
    AuthorsTarget,
}

impl Reading {
    /// Every reading: the paper's, the code's, then differences 1–4 alone.
    pub const ALL: [Reading; 6] = [
        Reading::Paper,
        Reading::AuthorsCode,
        Reading::AuthorsDetector,
        Reading::AuthorsChain,
        Reading::AuthorsStay,
        Reading::AuthorsTarget,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Reading::Paper => "paper",
            Reading::AuthorsCode => "authors-code",
            Reading::AuthorsDetector => "authors-detector",
            Reading::AuthorsChain => "authors-chain",
            Reading::AuthorsStay => "authors-stay",
            Reading::AuthorsTarget => "authors-target",
        }
    }

    /// A short column title.
    pub fn title(self) -> &'static str {
        match self {
            Reading::Paper => "paper (SPEC)",
            Reading::AuthorsCode => "authors' code (1-4)",
            Reading::AuthorsDetector => "1: detector",
            Reading::AuthorsChain => "2: chain sampling",
            Reading::AuthorsStay => "3: random/greedy stay",
            Reading::AuthorsTarget => "4: sum target",
        }
    }

    /// Parses a name; `all` is not a reading (see [`Reading::parse_list`]).
    pub fn parse(text: &str) -> Option<Self> {
        Reading::ALL.into_iter().find(|r| r.name() == text)
    }

    /// A comma-separated list of names, or `all`.
    pub fn parse_list(text: &str) -> Result<Vec<Reading>, String> {
        let mut out = Vec::new();
        for name in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            if name == "all" {
                out.extend(Reading::ALL);
                continue;
            }
            out.push(Reading::parse(name).ok_or_else(|| {
                format!(
                    "unknown reading {name:?} (expected all or one of {})",
                    Reading::ALL.map(|r| r.name()).join(", ")
                )
            })?);
        }
        out.dedup();
        if out.is_empty() {
            return Err("no reading given".into());
        }
        Ok(out)
    }

    fn detector(self) -> bool {
        matches!(self, Reading::AuthorsCode | Reading::AuthorsDetector)
    }
    fn chain(self) -> bool {
        matches!(self, Reading::AuthorsCode | Reading::AuthorsChain)
    }
    fn stay(self) -> bool {
        matches!(self, Reading::AuthorsCode | Reading::AuthorsStay)
    }
    fn target(self) -> bool {
        matches!(self, Reading::AuthorsCode | Reading::AuthorsTarget)
    }

    /// Sets the scenario fields of differences 1, 3 and 4 (on or off: SPEC's values when off).
    pub fn apply(self, file: &mut ScenarioFile) {
        let d = &mut file.detector;
        if self.detector() {
            d.neighbourhood = Neighbourhood::Reference;
            d.tail = ReferenceTail::Normal;
        } else {
            d.neighbourhood = DetectorParams::default().neighbourhood;
            d.tail = ReferenceTail::default();
        }
        file.planner = PlannerSpec {
            region_weight: if self.target() {
                RegionWeight::Sum
            } else {
                RegionWeight::Max
            },
            target_floor: if self.target() {
                TargetFloor::Add
            } else {
                TargetFloor::Clamp
            },
            stay: self.stay(),
        };
    }

    /// The policies `--policy` defaults to under this reading: the paper's three, with the ergodic
    /// one sampling the chain under difference 2.
    pub fn default_policies(self) -> &'static str {
        if self.chain() {
            "random,greedy,ergodic-chain"
        } else {
            "paper"
        }
    }

    /// The chain design `--method` defaults to: the code's `demc` for `authors-code`, the paper's
    /// `mub` otherwise.
    pub fn default_method(self) -> MethodName {
        if self == Reading::AuthorsCode {
            MethodName::Demc
        } else {
            MethodName::Mub
        }
    }

    /// The label of this reading's own ergodic policy (what "ergodic" means under it).
    pub fn ergodic_label(self) -> String {
        let method = self.default_method().name();
        if self.chain() {
            format!("ergodic-chain-{method}")
        } else {
            format!("ergodic-{method}")
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::scenario::paper_tank;

    #[test]
    fn readings_set_their_fields_and_nothing_else() {
        let base = paper_tank(false);
        for r in Reading::ALL {
            let mut f = base.clone();
            r.apply(&mut f);
            assert_eq!(
                f.detector.neighbourhood == Neighbourhood::Reference,
                r.detector(),
                "{r:?}"
            );
            assert_eq!(f.planner.stay, r.stay());
            assert_eq!(f.planner.region_weight == RegionWeight::Sum, r.target());
            // Everything else is the paper's.
            let mut g = f.clone();
            g.detector = base.detector;
            g.planner = base.planner;
            assert_eq!(g, base);
        }
        let mut f = base.clone();
        Reading::AuthorsCode.apply(&mut f);
        Reading::Paper.apply(&mut f);
        assert_eq!(f, base, "paper resets to SPEC");
        assert_eq!(Reading::AuthorsCode.ergodic_label(), "ergodic-chain-demc");
        assert_eq!(Reading::AuthorsChain.ergodic_label(), "ergodic-chain-mub");
        assert_eq!(Reading::AuthorsStay.ergodic_label(), "ergodic-mub");
        assert_eq!(Reading::parse_list("all").unwrap().len(), 6);
        assert!(
            Reading::parse_list("paper,code")
                .unwrap_err()
                .contains("code")
        );
    }
}
