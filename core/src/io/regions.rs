//! The region file (`--regions FILE.json`): named sets of reference points, as axis-aligned boxes or
//! as index lists, and the per-region summary the detector's beliefs give.
//!
//! ```json
//! {
//!   "format": "ergoscan-regions",
//!   "version": 1,
//!   "regions": [
//!     { "name": "west wall", "box": { "min": [0.0, 0.0, 0.0], "max": [0.1, 6.2, 5.3] } },
//!     { "name": "weld 7", "indices": [12, 13, 14, 15] }
//!   ]
//! }
//! ```
//! A box holds the reference points with `min ≤ p ≤ max` in every coordinate (bounds included); indices
//! are 0-based into the reference points in the order of the belief PLY. Unknown fields are refused.

use serde::{Deserialize, Serialize};

use super::error::{IoError, Location};

/// The `format` value every region file carries.
pub const REGIONS_FORMAT: &str = "ergoscan-regions";
/// The region file version this build reads.
pub const REGIONS_VERSION: u32 = 1;

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct RegionFile {
    format: String,
    version: u32,
    regions: Vec<RegionDef>,
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct RegionDef {
    name: String,
    #[serde(rename = "box", default)]
    bounds: Option<BoxDef>,
    #[serde(default)]
    indices: Option<Vec<usize>>,
}

#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct BoxDef {
    min: [f64; 3],
    max: [f64; 3],
}

/// How a region picks its reference points.
#[derive(Debug, Clone, PartialEq)]
pub enum RegionShape {
    /// Axis-aligned box, bounds included.
    Box { min: [f64; 3], max: [f64; 3] },
    /// 0-based reference point indices.
    Indices(Vec<usize>),
}

/// One named region.
#[derive(Debug, Clone, PartialEq)]
pub struct Region {
    pub name: String,
    pub shape: RegionShape,
}

/// Parses a region file. `name` is its display name, for errors.
pub fn parse_regions(text: &str, name: &str) -> Result<Vec<Region>, IoError> {
    let file: RegionFile = serde_json::from_str(text).map_err(|e| IoError::json(name, &e))?;
    if file.format != REGIONS_FORMAT {
        return Err(IoError::invalid(
            name,
            Location::Field("format".into()),
            format!(
                "expected \"{REGIONS_FORMAT}\", found \"{}\" (is this a region file?)",
                file.format
            ),
        ));
    }
    if file.version != REGIONS_VERSION {
        return Err(IoError::invalid(
            name,
            Location::Field("version".into()),
            format!(
                "version {} is not supported (this ergoscan reads version {REGIONS_VERSION})",
                file.version
            ),
        ));
    }
    if file.regions.is_empty() {
        return Err(IoError::Empty {
            file: name.to_owned(),
            what: "the region list".into(),
        });
    }
    let mut out: Vec<Region> = Vec::with_capacity(file.regions.len());
    for (i, r) in file.regions.into_iter().enumerate() {
        let at = Location::Field(format!("regions[{i}]"));
        if r.name.trim().is_empty() {
            return Err(IoError::invalid(
                name,
                at,
                "a region needs a non-empty name",
            ));
        }
        if out.iter().any(|o| o.name == r.name) {
            return Err(IoError::invalid(
                name,
                at,
                format!("region name \"{}\" is used twice", r.name),
            ));
        }
        let shape = match (r.bounds, r.indices) {
            (Some(b), None) => {
                if !b.min.iter().chain(&b.max).all(|x| x.is_finite()) {
                    return Err(IoError::non_finite(
                        name,
                        Location::Field(format!("regions[{i}].box")),
                        "a bound",
                    ));
                }
                if (0..3).any(|k| b.min[k] > b.max[k]) {
                    return Err(IoError::invalid(
                        name,
                        Location::Field(format!("regions[{i}].box")),
                        format!("region \"{}\": min is above max in some coordinate", r.name),
                    ));
                }
                RegionShape::Box {
                    min: b.min,
                    max: b.max,
                }
            }
            (None, Some(ix)) => RegionShape::Indices(ix),
            _ => {
                return Err(IoError::invalid(
                    name,
                    at,
                    format!(
                        "region \"{}\" needs exactly one of \"box\" and \"indices\"",
                        r.name
                    ),
                ));
            }
        };
        out.push(Region {
            name: r.name,
            shape,
        });
    }
    Ok(out)
}

/// The reference point indices of every region (sorted, no repeats). A region with no points, or an
/// index past the end, is an error naming the region.
pub fn region_members(
    regions: &[Region],
    points: &[[f64; 3]],
    name: &str,
) -> Result<Vec<Vec<usize>>, IoError> {
    let mut out = Vec::with_capacity(regions.len());
    for (i, r) in regions.iter().enumerate() {
        let at = Location::Field(format!("regions[{i}]"));
        let mut members: Vec<usize> = match &r.shape {
            RegionShape::Box { min, max } => points
                .iter()
                .enumerate()
                .filter(|(_, p)| (0..3).all(|k| p[k] >= min[k] && p[k] <= max[k]))
                .map(|(j, _)| j)
                .collect(),
            RegionShape::Indices(ix) => {
                if let Some(&bad) = ix.iter().find(|&&j| j >= points.len()) {
                    return Err(IoError::invalid(
                        name,
                        at,
                        format!(
                            "region \"{}\": index {bad} is past the {} reference points",
                            r.name,
                            points.len()
                        ),
                    ));
                }
                ix.clone()
            }
        };
        members.sort_unstable();
        members.dedup();
        if members.is_empty() {
            return Err(IoError::invalid(
                name,
                at,
                format!(
                    "region \"{}\" holds no reference points (check its units against the model's)",
                    r.name
                ),
            ));
        }
        out.push(members);
    }
    Ok(out)
}

/// What the beliefs say about one region.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RegionSummary {
    pub name: String,
    /// Reference points in the region.
    pub points: usize,
    /// `max H(b)` over the region's points (nats): the region entropy of SPEC 1.5.
    pub max_entropy: f64,
    /// `max b` over the region's points: the region anomaly probability of SPEC 1.5.
    pub anomaly_probability: f64,
    /// Mean belief over the region's points.
    pub mean_belief: f64,
    /// Points whose belief is above the flag threshold.
    pub flagged: usize,
}

/// Summarises the beliefs per region. `members` from [`region_members`].
pub fn summarise_regions(
    regions: &[Region],
    members: &[Vec<usize>],
    beliefs: &[f64],
    flag_threshold: f64,
) -> Vec<RegionSummary> {
    regions
        .iter()
        .zip(members)
        .map(|(r, m)| RegionSummary {
            name: r.name.clone(),
            points: m.len(),
            max_entropy: crate::detector::region_entropy(beliefs, m),
            anomaly_probability: crate::detector::region_anomaly_probability(beliefs, m),
            mean_belief: m.iter().map(|&j| beliefs[j]).sum::<f64>() / m.len() as f64,
            flagged: m.iter().filter(|&&j| beliefs[j] > flag_threshold).count(),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = r#"{ "format": "ergoscan-regions", "version": 1, "regions": [
        { "name": "low", "box": { "min": [0, 0, 0], "max": [1, 1, 1] } },
        { "name": "picked", "indices": [2, 0, 2] } ] }"#;

    #[test]
    fn parses_and_summarises() {
        let regions = parse_regions(TEXT, "r.json").unwrap();
        let points = [[0.5, 0.5, 0.5], [2.0, 0.0, 0.0], [1.0, 1.0, 1.0]];
        let members = region_members(&regions, &points, "r.json").unwrap();
        assert_eq!(members, vec![vec![0, 2], vec![0, 2]]);
        let beliefs = [0.5, 0.99, 0.1];
        let s = summarise_regions(&regions, &members, &beliefs, 0.4);
        assert_eq!(s[0].points, 2);
        assert_eq!(s[0].anomaly_probability, 0.5);
        assert!((s[0].max_entropy - std::f64::consts::LN_2).abs() < 1e-12);
        assert!((s[0].mean_belief - 0.3).abs() < 1e-12);
        assert_eq!(s[0].flagged, 1);
    }

    #[test]
    fn refusals_name_the_field() {
        let e = parse_regions(&TEXT.replace("\"min\"", "\"mni\""), "r.json").unwrap_err();
        assert!(e.to_string().starts_with("r.json: line 2, column "), "{e}");
        assert!(e.to_string().contains("unknown field `mni`"), "{e}");
        let e = parse_regions(&TEXT.replace("\"version\": 1", "\"version\": 2"), "r.json");
        assert_eq!(
            e.unwrap_err().to_string(),
            "r.json: field `version`: version 2 is not supported (this ergoscan reads version 1)"
        );
        let regions = parse_regions(TEXT, "r.json").unwrap();
        let e = region_members(&regions, &[[5.0; 3]], "r.json").unwrap_err();
        assert_eq!(
            e.to_string(),
            "r.json: field `regions[0]`: region \"low\" holds no reference points (check its \
             units against the model's)"
        );
        let e = region_members(&regions[1..], &[[0.0; 3]], "r.json").unwrap_err();
        assert!(
            e.to_string()
                .contains("index 2 is past the 1 reference points")
        );
    }
}
