//! Built-in scenarios: the paper's tank (SPEC 3.1 and 3.3), undirected and directed.

use super::file::{
    AnomalySpec, GraphSpec, RegionSpec, SCENARIO_FORMAT, SCENARIO_VERSION, ScenarioFile,
    SensorSpec, StructureSpec, TrialSpec,
};
use crate::detector::DetectorParams;
use crate::sim::geometry::IBeam;

/// The names [`builtin`] knows.
pub const BUILTIN_NAMES: [&str; 2] = ["paper-tank", "paper-tank-directed"];

/// Bay centres are this far apart on the grid (SPEC 3.1).
const BAY_SPACING: f64 = 1500.0;

/// A built-in scenario by name, or `None`.
pub fn builtin(name: &str) -> Option<ScenarioFile> {
    match name {
        "paper-tank" => Some(paper_tank(false)),
        "paper-tank-directed" => Some(paper_tank(true)),
        _ => None,
    }
}

/// SPEC 3.1 + 3.3: nine bays on a 3×3 grid (numbered row by row, 1500 apart), an I-beam in each,
/// 500 reference points per beam, the 100-cube anomaly, `diag(40, 40, 40)` noise, 250 points per
/// visit, `ε = 20`, `c = 0.5`, `k = 5`, `a_i ~ U[0.25, 0.75]`, prior noise 0.2, start 0, 20 moves.
/// `directed` makes `1 -> 4` and `6 -> 7` one-way.
pub fn paper_tank(directed: bool) -> ScenarioFile {
    let regions = (0..9)
        .map(|r| RegionSpec {
            name: format!("bay-{r}"),
            // As the sequencer's `RegionGraph::tank_grid`: [1500 col, 1500 row, 0].
            position: Some([
                BAY_SPACING * (r % 3) as f64,
                BAY_SPACING * (r / 3) as f64,
                0.0,
            ]),
            bounds: None,
        })
        .collect();
    let undirected: [[usize; 2]; 12] = [
        [0, 1],
        [1, 2],
        [3, 4],
        [4, 5],
        [6, 7],
        [7, 8],
        [0, 3],
        [3, 6],
        [1, 4],
        [4, 7],
        [2, 5],
        [5, 8],
    ];
    let one_way = [[1, 4], [6, 7]];
    let (edges, two_way) = if directed {
        (
            one_way.to_vec(),
            undirected
                .iter()
                .copied()
                .filter(|e| !one_way.contains(e))
                .collect(),
        )
    } else {
        (Vec::new(), undirected.to_vec())
    };
    ScenarioFile {
        format: SCENARIO_FORMAT.into(),
        version: SCENARIO_VERSION,
        name: if directed {
            "paper-tank-directed".into()
        } else {
            "paper-tank".into()
        },
        description: Some(format!(
            "The paper's inspection study (SPEC 3.3): a 3x3 grid of tank bays, an I-beam in each{}.",
            if directed {
                "; edges 1->4 and 6->7 one-way"
            } else {
                ""
            }
        )),
        units: Some("mm".into()),
        structure: StructureSpec::IBeams {
            beam: IBeam::default(),
            points_per_region: 500,
            seed: 0,
        },
        regions,
        graph: GraphSpec {
            edges,
            two_way,
            self_loops: true,
        },
        detector: DetectorParams::default(),
        sensor: SensorSpec {
            noise_variances: Some([40.0; 3]),
            noise_covariance: None,
            points_per_visit: 250,
        },
        anomaly: AnomalySpec::CubeOnTop {
            size: 100.0,
            points: 250,
            skip_bottom: true,
        },
        trial: TrialSpec::default(),
        planner: Default::default(),
        start: 0,
        steps: 20,
    }
}
