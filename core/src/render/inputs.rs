//! Scenes from users' files (bytes in, scene out; the command line reads the files): a belief PLY,
//! optionally with a region graph, a region file, a chain and a plan.

use nalgebra::DMatrix;

use super::adapters;
use super::error::RenderError;
use super::scene::{PointLayer, PointSize, SCAN_GREY, Scene};
use crate::io::{read_belief_ply, read_point_cloud, regions};
use crate::sequencer::RegionGraph;

/// A file's contents with the name errors should use.
#[derive(Debug)]
pub struct Named<'a, T: ?Sized> {
    pub name: &'a str,
    pub data: &'a T,
}

impl<T: ?Sized> Clone for Named<'_, T> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<T: ?Sized> Copy for Named<'_, T> {}

/// What `ergoscan render --beliefs FILE.ply [--graph ...]` was given.
#[derive(Clone, Debug)]
pub struct BeliefInputs<'a> {
    /// The belief PLY (`x y z nx ny nz belief [entropy]`).
    pub beliefs: Named<'a, [u8]>,
    /// The latest scan (a PLY or PCD point cloud), drawn in grey.
    pub scan: Option<Named<'a, [u8]>>,
    /// A region graph (JSON, the sequencer's format).
    pub graph: Option<Named<'a, str>>,
    /// A region file (`ergoscan-regions`): entropies, and positions for regions without one.
    pub regions: Option<Named<'a, str>>,
    /// A chain: JSON with `"P"` as rows (`P[i][j]` = from `j` to `i`), or a bare list of rows.
    pub chain: Option<Named<'a, str>>,
    /// The robot's region (index or name).
    pub current: Option<&'a str>,
    /// The planned sequence (indices or names); its first element is the robot's region.
    pub plan: &'a [String],
    /// Splat radius; `None`: from the points' spacing (see `default_belief_size`).
    pub point_size: Option<PointSize>,
    /// The image height the scene is meant for (sets the default point size).
    pub image_height: u32,
}

/// A pixel radius that keeps a cloud of `n` points readable at image height `h`: 1.5 px at 400 px
/// high, proportionally more for taller images, a little less for dense clouds; never below 1.
pub fn default_pixel_radius(n: usize, h: u32) -> f32 {
    let base = (h as f32 / 400.0).max(1.0);
    let density = if n > 2_000_000 {
        0.6
    } else if n > 200_000 {
        0.8
    } else {
        1.0
    };
    (1.5 * base * density).max(1.0)
}

/// The default splat of a belief cloud: [`super::simulation::SPLAT_PER_SPACING`] of its median
/// spacing in scene units (closed surfaces, as eye-dome lighting needs them), or
/// [`default_pixel_radius`] when the spacing is not known (one point, all coincident).
///
/// A cloud of more than [`SPACING_SAMPLE`] points is measured on every `n / SPACING_SAMPLE`-th point
/// and the spacing scaled by `sqrt(sample / n)` (points on a surface: the spacing goes as one over the
/// square root of the density), so a 10M-point cloud is not indexed twice just to size its splats.
fn default_belief_size(cloud: &crate::io::BeliefCloud, image_height: u32) -> PointSize {
    let n = cloud.points.len();
    let step = n.div_ceil(SPACING_SAMPLE).max(1);
    let points: Vec<[f64; 3]> = cloud.points.iter().step_by(step).copied().collect();
    let m = points.len();
    // Only the spacing is asked of the index: the normals can be anything.
    let index = crate::detector::ReferenceIndex::new(crate::detector::ReferenceModel {
        normals: vec![[0.0, 0.0, 1.0]; m],
        points,
    });
    match index.map(|i| super::simulation::reference_point_size(&i)) {
        Ok(PointSize::World(r)) if step > 1 => {
            PointSize::World(r * (m as f64 / n as f64).sqrt() as f32)
        }
        Ok(size @ PointSize::World(_)) => size,
        _ => PointSize::Pixels(default_pixel_radius(n, image_height)),
    }
}

/// Points a belief cloud's spacing is measured on at most (see `default_belief_size`).
pub const SPACING_SAMPLE: usize = 250_000;

/// The scene of a belief PLY and its optional graph, regions, chain and plan.
pub fn belief_scene(inputs: &BeliefInputs<'_>) -> Result<Scene, RenderError> {
    let name = inputs.beliefs.name;
    let cloud = read_belief_ply(inputs.beliefs.data, name)?;
    if cloud.points.is_empty() {
        return Err(RenderError::Input {
            file: name.into(),
            reason: "the belief PLY has no points".into(),
        });
    }
    let size = inputs
        .point_size
        .unwrap_or_else(|| default_belief_size(&cloud, inputs.image_height));
    // The cloud's arrays move into the layer (a big cloud is not held twice); what follows reads
    // them there.
    let crate::io::BeliefCloud {
        points,
        normals,
        beliefs,
        ..
    } = cloud;
    let has_normals = normals.len() == points.len();
    let mut layer = PointLayer::beliefs("beliefs", points, beliefs, size);
    if has_normals {
        layer = layer.with_normals(normals);
    }
    let mut scene = Scene {
        points: vec![layer],
        ..Default::default()
    };
    scene.title = Some(name.rsplit(['/', '\\']).next().unwrap_or(name).to_string());
    if let Some(scan) = inputs.scan {
        let cloud = read_point_cloud(scan.data, scan.name)?;
        let scan_size = match size {
            PointSize::Pixels(r) => PointSize::Pixels(r),
            PointSize::World(r) => PointSize::World(r * 0.8),
        };
        scene.points.push(PointLayer::solid(
            "latest scan",
            cloud.points,
            SCAN_GREY,
            scan_size,
        ));
    }
    let cloud_points: &[[f64; 3]] = &scene.points[0].positions;
    let cloud_beliefs: &[f64] = match &scene.points[0].colour {
        super::PointColour::Belief(b) => b,
        super::PointColour::Solid(_) => &[],
    };
    let Some(g) = inputs.graph else {
        if inputs.regions.is_some()
            || inputs.chain.is_some()
            || inputs.current.is_some()
            || !inputs.plan.is_empty()
        {
            return Err(RenderError::Input {
                file: name.into(),
                reason: "regions, a chain, the current region and a plan need a graph (--graph)"
                    .into(),
            });
        }
        return Ok(scene);
    };
    let graph = RegionGraph::from_json(g.data).map_err(|source| RenderError::Graph {
        file: g.name.into(),
        source,
    })?;
    let n = graph.len();
    let members = match inputs.regions {
        Some(r) => {
            let defs = regions::parse_regions(r.data, r.name)?;
            let members = regions::region_members(&defs, cloud_points, r.name)?;
            Some(match_regions(&graph, &defs, members, r.name)?)
        }
        None => None,
    };
    let centroids = members
        .as_ref()
        .map(|m| adapters::region_centroids(cloud_points, m));
    let mut positions = Vec::with_capacity(n);
    for i in 0..n {
        let p = graph
            .position(i)
            .or_else(|| centroids.as_ref().and_then(|c| c[i]));
        positions.push(p.ok_or_else(|| RenderError::Input {
            file: g.name.into(),
            reason: format!(
                "region {} has no position: give one in the graph (\"regions\": [{{\"name\": ..., \"position\": [x, y, z]}}]) \
                 or a region file to place it at its points' centroid",
                graph.label(i)
            ),
        })?);
    }
    let mut layer = adapters::graph_layer(&graph, &positions);
    if let Some(b) = scene.bounds() {
        layer.float_above(b);
    }
    if let Some(m) = &members {
        layer.set_entropies(&adapters::region_entropies(cloud_beliefs, m));
    }
    if let Some(c) = inputs.chain {
        adapters::set_chain(&mut layer, &parse_chain(c.data, c.name, n)?);
    }
    let find = |key: &str, what: &str| {
        graph.find_region(key).ok_or_else(|| RenderError::Input {
            file: g.name.into(),
            reason: format!("{what}: no region '{key}' (the graph has regions 0..{n})"),
        })
    };
    layer.planned = inputs
        .plan
        .iter()
        .map(|k| find(k, "plan"))
        .collect::<Result<_, _>>()?;
    layer.current = match inputs.current {
        Some(k) => Some(find(k, "current region")?),
        None => layer.planned.first().copied(),
    };
    if let (Some(c), Some(&first)) = (layer.current, layer.planned.first())
        && c != first
    {
        return Err(RenderError::Input {
            file: g.name.into(),
            reason: format!(
                "the plan starts at region {first} but the current region is {c}: a plan starts where the robot is"
            ),
        });
    }
    scene.graph = Some(layer);
    Ok(scene)
}

/// Orders the region file's member lists like the graph's regions: by name when every region of the
/// graph has one, else in file order (then the counts must agree).
fn match_regions(
    graph: &RegionGraph,
    defs: &[regions::Region],
    members: Vec<Vec<usize>>,
    file: &str,
) -> Result<Vec<Vec<usize>>, RenderError> {
    let n = graph.len();
    if (0..n).all(|i| graph.name(i).is_some()) {
        (0..n)
            .map(|i| {
                let want = graph.name(i).unwrap_or_default();
                defs.iter()
                    .position(|d| d.name == want)
                    .map(|k| members[k].clone())
                    .ok_or_else(|| RenderError::Input {
                        file: file.into(),
                        reason: format!("no region named \"{want}\" (region {i} of the graph)"),
                    })
            })
            .collect()
    } else if members.len() == n {
        Ok(members)
    } else {
        Err(RenderError::Input {
            file: file.into(),
            reason: format!(
                "{} regions, but the graph has {n} (the graph has no names, so they are matched in order)",
                members.len()
            ),
        })
    }
}

/// The `P` of a chain file: `{"P": [[...], ...]}` (or `"p"`, or a bare list of rows), checked to be
/// `n × n`, in `[0, 1]` and column-stochastic (within 1e-6).
pub fn parse_chain(text: &str, name: &str, n: usize) -> Result<DMatrix<f64>, RenderError> {
    let err = |reason: String| RenderError::Input {
        file: name.into(),
        reason,
    };
    let value: serde_json::Value =
        serde_json::from_str(text).map_err(|e| err(format!("not JSON: {e}")))?;
    let rows = match &value {
        serde_json::Value::Array(_) => &value,
        serde_json::Value::Object(m) => m
            .get("P")
            .or_else(|| m.get("p"))
            .ok_or_else(|| err("no field \"P\" (the chain's rows)".into()))?,
        _ => return Err(err("expected an object with \"P\" or a list of rows".into())),
    };
    let rows: Vec<Vec<f64>> = serde_json::from_value(rows.clone())
        .map_err(|e| err(format!("P: expected a list of rows of numbers: {e}")))?;
    if rows.len() != n || rows.iter().any(|r| r.len() != n) {
        return Err(err(format!("P must be {n}×{n} for a graph of {n} regions")));
    }
    for (i, r) in rows.iter().enumerate() {
        for (j, &v) in r.iter().enumerate() {
            if !(0.0..=1.0).contains(&v) {
                return Err(err(format!("P[{i}][{j}] = {v} is not a probability")));
            }
        }
    }
    for j in 0..n {
        let sum: f64 = rows.iter().map(|r| r[j]).sum();
        if (sum - 1.0).abs() > 1e-6 {
            return Err(err(format!(
                "column {j} of P sums to {sum}, not 1 (P[i][j] is the probability of moving from j to i)"
            )));
        }
    }
    Ok(DMatrix::from_fn(n, n, |i, j| rows[i][j]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::{BeliefCloud, PlyEncoding, write_belief_ply};

    #[test]
    fn a_big_clouds_spacing_measured_on_a_sample_is_the_whole_clouds() {
        // 600,000 points uniformly at random on a 10 x 10 square (SplitMix64), as a sampled mesh.
        let n = 600_000;
        let mut state = 7u64;
        let mut next = || {
            state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = state;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
        };
        let points: Vec<[f64; 3]> = (0..n)
            .map(|_| [10.0 * next(), 10.0 * next(), 0.0])
            .collect();
        let cloud = BeliefCloud {
            normals: vec![[0.0, 0.0, 1.0]; n],
            beliefs: vec![0.5; n],
            entropies: vec![0.69; n],
            points,
        };
        let PointSize::World(sampled) = default_belief_size(&cloud, 400) else {
            panic!("no spacing")
        };
        let index = crate::detector::ReferenceIndex::new(crate::detector::ReferenceModel {
            points: cloud.points.clone(),
            normals: cloud.normals.clone(),
        })
        .unwrap();
        let PointSize::World(whole) = super::super::simulation::reference_point_size(&index) else {
            panic!("no spacing")
        };
        assert!((sampled / whole - 1.0).abs() < 0.05, "{sampled} vs {whole}");
    }

    fn ply() -> Vec<u8> {
        let cloud = BeliefCloud {
            points: vec![
                [0.0, 0.0, 0.0],
                [10.0, 0.0, 0.0],
                [0.0, 10.0, 0.0],
                [10.0, 10.0, 2.0],
            ],
            normals: vec![[0.0, 0.0, 1.0]; 4],
            beliefs: vec![0.1, 0.5, 0.9, 0.0],
            entropies: vec![0.0; 4],
        };
        write_belief_ply(&cloud, PlyEncoding::BinaryLittleEndian)
    }

    const GRAPH: &str = r#"{"regions": [{"name": "a", "position": [0, 0, 0]}, {"name": "b", "position": [10, 10, 0]}],
        "edges": [[0, 1], [1, 0]], "self_loops": true}"#;
    const REGIONS: &str = r#"{"format": "ergoscan-regions", "version": 1, "regions": [
        {"name": "b", "box": {"min": [5, 5, -1], "max": [11, 11, 3]}},
        {"name": "a", "indices": [0, 1, 2]}]}"#;

    fn inputs<'a>(bytes: &'a [u8], plan: &'a [String]) -> BeliefInputs<'a> {
        BeliefInputs {
            beliefs: Named {
                name: "dir/b.ply",
                data: bytes,
            },
            scan: None,
            graph: Some(Named {
                name: "g.json",
                data: GRAPH,
            }),
            regions: Some(Named {
                name: "r.json",
                data: REGIONS,
            }),
            chain: Some(Named {
                name: "c.json",
                data: r#"{"P": [[0.25, 0.5], [0.75, 0.5]]}"#,
            }),
            current: None,
            plan,
            point_size: None,
            image_height: 800,
        }
    }

    #[test]
    fn a_belief_ply_with_graph_regions_chain_and_plan() {
        let bytes = ply();
        let plan = vec!["a".to_string(), "1".to_string()];
        let scene = belief_scene(&inputs(&bytes, &plan)).unwrap();
        scene.validate().unwrap();
        assert_eq!(scene.title.as_deref(), Some("b.ply"));
        assert_eq!(scene.points[0].positions.len(), 4);
        // 2.2 median spacings (10).
        assert_eq!(scene.points[0].size, PointSize::World(22.0));
        let g = scene.graph.unwrap();
        assert_eq!(g.nodes[0].label, "a");
        // Region "a" (points 0, 1, 2) has the belief 0.5: entropy ln 2; "b" (point 3) has 0.
        assert!((g.nodes[0].entropy.unwrap() - std::f64::consts::LN_2).abs() < 1e-6);
        assert_eq!(g.nodes[1].entropy, Some(0.0));
        assert_eq!(g.edge(0, 1).unwrap().probability, Some(0.75));
        assert_eq!(g.edge(1, 1).unwrap().probability, Some(0.5));
        assert_eq!(g.current, Some(0));
        assert_eq!(g.planned, vec![0, 1]);
        // Nodes float above the cloud: top z = 2, plus 0.3 of max(height 2, 10 / 5).
        assert!((g.nodes[1].position[2] - 2.6).abs() < 1e-9);
    }

    #[test]
    fn mismatches_are_named() {
        let bytes = ply();
        let plan = vec!["b".to_string()];
        let mut i = inputs(&bytes, &plan);
        i.current = Some("a");
        let e = belief_scene(&i).unwrap_err().to_string();
        assert!(
            e.contains("g.json") && e.contains("plan starts at region 1"),
            "{e}"
        );

        let plan = vec!["zz".to_string()];
        let e = belief_scene(&inputs(&bytes, &plan))
            .unwrap_err()
            .to_string();
        assert!(e.contains("no region 'zz'"), "{e}");

        let mut i = inputs(&bytes, &[]);
        i.regions = Some(Named {
            name: "r.json",
            data: r#"{"format": "ergoscan-regions", "version": 1, "regions": [{"name": "c", "indices": [0]}]}"#,
        });
        let e = belief_scene(&i).unwrap_err().to_string();
        assert!(
            e.contains("r.json") && e.contains("no region named \"a\""),
            "{e}"
        );

        let mut i = inputs(&bytes, &[]);
        i.graph = Some(Named {
            name: "g.json",
            data: r#"{"regions": 2, "edges": [[0, 1]], "self_loops": true}"#,
        });
        let e = belief_scene(&i).unwrap_err().to_string();
        assert!(e.contains("g.json"), "{e}");

        let mut i = inputs(&bytes, &[]);
        i.graph = None;
        assert!(
            belief_scene(&i)
                .unwrap_err()
                .to_string()
                .contains("need a graph")
        );

        let e = belief_scene(&BeliefInputs {
            beliefs: Named {
                name: "bad.ply",
                data: b"ply\nnonsense",
            },
            ..inputs(&bytes, &[])
        })
        .unwrap_err()
        .to_string();
        assert!(e.contains("bad.ply"), "{e}");
    }

    #[test]
    fn the_latest_scan_is_a_grey_layer() {
        let bytes = ply();
        let cloud = crate::io::PointCloud {
            points: vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]],
            normals: None,
            covariances: None,
        };
        let scan = crate::io::ply::write_cloud_ply(&cloud, PlyEncoding::Ascii, false);
        let mut i = inputs(&bytes, &[]);
        i.scan = Some(Named {
            name: "scan.ply",
            data: &scan,
        });
        let scene = belief_scene(&i).unwrap();
        assert_eq!(scene.points.len(), 2);
        assert_eq!(scene.points[1].positions, cloud.points);
        assert_eq!(
            scene.points[1].colour,
            crate::render::PointColour::Solid(SCAN_GREY)
        );
        i.scan = Some(Named {
            name: "scan.ply",
            data: b"ply\nbroken",
        });
        assert!(
            belief_scene(&i)
                .unwrap_err()
                .to_string()
                .contains("scan.ply")
        );
    }

    #[test]
    fn chains_are_checked() {
        let m = parse_chain(r#"{"P": [[0.5, 1.0], [0.5, 0.0]]}"#, "c", 2).unwrap();
        assert_eq!(m[(0, 1)], 1.0);
        assert_eq!(parse_chain("[[1.0]]", "c", 1).unwrap()[(0, 0)], 1.0);
        let e = parse_chain(r#"{"P": [[0.5, 1.0], [0.4, 0.0]]}"#, "c", 2)
            .unwrap_err()
            .to_string();
        assert!(e.contains("column 0"), "{e}");
        assert!(
            parse_chain("[[1.0]]", "c", 2)
                .unwrap_err()
                .to_string()
                .contains("2×2")
        );
        assert!(
            parse_chain(r#"{"P": [[1.5, 0], [-0.5, 1]]}"#, "c", 2)
                .unwrap_err()
                .to_string()
                .contains("P[0][0]")
        );
        assert!(parse_chain(r#"{"Q": 1}"#, "c", 2).is_err());
    }

    #[test]
    fn default_point_size_grows_with_the_image_and_shrinks_with_density() {
        assert_eq!(default_pixel_radius(1000, 400), 1.5);
        assert_eq!(default_pixel_radius(1000, 1200), 4.5);
        assert!(default_pixel_radius(5_000_000, 1200) < default_pixel_radius(1000, 1200));
        assert_eq!(default_pixel_radius(5_000_000, 100), 1.0);
    }
}
