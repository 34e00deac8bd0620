//! The region graph file format (JSON):
//!
//! ```json
//! { "regions": 9,                                   // or [{"name": "...", "position": [x, y, z]}, ...]
//!   "edges": [[1, 4], [6, 7]],                      // one-way a -> b (optional)
//!   "undirected": [[0, 1], [1, 2]],                 // both ways (optional)
//!   "self_loops": true }                            // optional, default true
//! ```
//! Unknown fields are rejected (a misspelt `"undirected"` must not silently drop edges).

use super::{GraphError, Region, RegionGraph};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

fn default_true() -> bool {
    true
}

/// The JSON document of a region graph.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GraphFile {
    pub regions: RegionsSpec,
    /// One-way edges `[a, b]`: the move from `a` to `b`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub edges: Vec<[usize; 2]>,
    /// Pairs `[a, b]` joined both ways.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub undirected: Vec<[usize; 2]>,
    #[serde(default = "default_true")]
    pub self_loops: bool,
}

/// `"regions"`: a count, or one entry per region.
#[derive(Clone, Debug, PartialEq)]
pub enum RegionsSpec {
    Count(usize),
    List(Vec<RegionSpec>),
}

/// One region in the list form.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RegionSpec {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub position: Option<[f64; 3]>,
}

impl Serialize for RegionsSpec {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            RegionsSpec::Count(n) => s.serialize_u64(*n as u64),
            RegionsSpec::List(list) => list.serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for RegionsSpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visitor;
        impl<'de> serde::de::Visitor<'de> for Visitor {
            type Value = RegionsSpec;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a region count or a list of regions")
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<RegionsSpec, E> {
                usize::try_from(v)
                    .map(RegionsSpec::Count)
                    .map_err(|_| E::custom("region count too large"))
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                mut seq: A,
            ) -> Result<RegionsSpec, A::Error> {
                let mut list = Vec::new();
                while let Some(r) = seq.next_element::<RegionSpec>()? {
                    list.push(r);
                }
                Ok(RegionsSpec::List(list))
            }
        }
        d.deserialize_any(Visitor)
    }
}

impl GraphFile {
    /// Validates and builds the graph.
    pub fn into_graph(self) -> Result<RegionGraph, GraphError> {
        let regions: Vec<Region> = match self.regions {
            RegionsSpec::Count(n) => vec![Region::default(); n],
            RegionsSpec::List(list) => list
                .into_iter()
                .map(|r| Region {
                    name: r.name,
                    position: r.position,
                })
                .collect(),
        };
        let mut edges: Vec<(usize, usize)> = self.edges.iter().map(|e| (e[0], e[1])).collect();
        for e in &self.undirected {
            edges.push((e[0], e[1]));
            edges.push((e[1], e[0]));
        }
        RegionGraph::with_regions(regions, &edges, self.self_loops)
    }

    /// The file form of a graph: pairs joined both ways go to `undirected` (smaller id first), the
    /// rest to `edges`; the plain count when no region has a name or position.
    pub fn from_graph(graph: &RegionGraph) -> Self {
        let mut edges = Vec::new();
        let mut undirected = Vec::new();
        for (a, b) in graph.edges() {
            if graph.has_edge(b, a) {
                if a < b {
                    undirected.push([a, b]);
                }
            } else {
                edges.push([a, b]);
            }
        }
        let plain = graph
            .regions()
            .iter()
            .all(|r| r.name.is_none() && r.position.is_none());
        let regions = if plain {
            RegionsSpec::Count(graph.len())
        } else {
            RegionsSpec::List(
                graph
                    .regions()
                    .iter()
                    .map(|r| RegionSpec {
                        name: r.name.clone(),
                        position: r.position,
                    })
                    .collect(),
            )
        };
        Self {
            regions,
            edges,
            undirected,
            self_loops: graph.self_loops(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn count_form_with_both_edge_kinds() {
        let g = RegionGraph::from_json(
            r#"{"regions": 3, "edges": [[0, 1], [1, 2]], "undirected": [[2, 0]], "self_loops": false}"#,
        )
        .unwrap();
        assert_eq!(g.len(), 3);
        assert!(g.has_edge(0, 1) && !g.has_edge(1, 0));
        assert!(g.has_edge(2, 0) && g.has_edge(0, 2));
        assert!(!g.self_loops());
    }

    #[test]
    fn list_form_with_names_and_positions_round_trips() {
        let text = r#"{"regions": [{"name": "a", "position": [0, 0, 0]}, {"name": "b"}],
                       "undirected": [[0, 1]]}"#;
        let g = RegionGraph::from_json(text).unwrap();
        assert!(g.self_loops());
        assert_eq!(g.name(1), Some("b"));
        assert_eq!(g.position(0), Some([0.0, 0.0, 0.0]));
        assert_eq!(g.position(1), None);
        assert_eq!(g.find_region("b"), Some(1));
        let back = RegionGraph::from_json(&g.to_json()).unwrap();
        assert_eq!(back, g);
    }

    #[test]
    fn errors_are_specific() {
        let err = |t: &str| RegionGraph::from_json(t).unwrap_err().to_string();
        assert!(
            err(r#"{"regions": 2, "undirectd": [[0, 1]]}"#).contains("unknown field `undirectd`")
        );
        assert!(err(r#"{"regions": "two"}"#).contains("a region count or a list of regions"));
        assert!(err(r#"{"regions": 2, "edges": [[0, 1, 2]]}"#).contains("line 1"));
        assert!(err(r#"{"regions": [{"nmae": "x"}]}"#).contains("unknown field `nmae`"));
        assert_eq!(
            RegionGraph::from_json(r#"{"regions": 2, "undirected": [[0, 1]], "edges": [[0, 1]]}"#),
            Err(GraphError::DuplicateEdge { from: 0, to: 1 })
        );
        assert!(err(r#"{"regions": 2, "edges": [[0, 1]]}"#).contains("not strongly connected"));
        assert_eq!(
            RegionGraph::from_json(
                r#"{"regions": [{"name": "x"}, {"name": "x"}], "undirected": [[0, 1]]}"#
            ),
            Err(GraphError::DuplicateName {
                first: 0,
                second: 1,
                name: "x".into()
            })
        );
    }
}
