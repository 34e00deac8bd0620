//! Opening files: bytes and a name in, content out, with the kind told from the name and the
//! bytes (an episode `.jsonl`, a scenario `.json`, a belief `.ply`). The same code serves the
//! command line's flags, a file dropped on the window or the page, and the Open dialog.

use std::sync::Arc;

use ergoscan_core::io::{MeshFormat, read_mesh, sample_mesh};
use ergoscan_core::sim::episode::{self, Episode};
use ergoscan_core::sim::scenario::{Scenario, ScenarioFile, StructureSpec};

use super::detect::DetectFiles;
use crate::error::AppError;
use crate::options::{NamedBytes, OpenRequest};

/// What a file turned out to be.
pub enum Opened {
    Episode(Box<Episode>),
    Scenario(Arc<Scenario>),
    Beliefs(NamedBytes),
}

/// Reads a file a scenario refers to (its mesh), relative to the scenario's folder; the web page
/// has none and says so.
pub type MeshLoader<'a> = &'a dyn Fn(&str) -> Result<Vec<u8>, String>;

/// The kinds of file, as told from the name and the first bytes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FileKind {
    Episode,
    Scenario,
    BeliefPly,
    /// A mesh (STL, OBJ, PLY with faces): the detector's reference.
    Mesh,
    /// A point cloud without beliefs (PLY, PCD): a scan.
    Cloud,
    /// A scan manifest (`ergoscan-scan` JSON) naming its cloud.
    Manifest,
}

/// Tells a file's kind: an `ergoscan-episode` first line, a scan manifest's format, else by
/// extension; a PLY is a mesh with faces, a belief cloud with a `belief` property, else a scan.
pub fn kind_of(name: &str, bytes: &[u8]) -> Option<FileKind> {
    let head = &bytes[..bytes.len().min(4096)];
    let head = String::from_utf8_lossy(head);
    let lower = name.to_ascii_lowercase();
    if head.contains("\"ergoscan-episode\"") || lower.ends_with(".jsonl") {
        Some(FileKind::Episode)
    } else if ergoscan_core::io::inputs::is_manifest(name, bytes) {
        Some(FileKind::Manifest)
    } else if lower.ends_with(".json") {
        Some(FileKind::Scenario)
    } else if lower.ends_with(".stl") || lower.ends_with(".obj") {
        Some(FileKind::Mesh)
    } else if lower.ends_with(".pcd") {
        Some(FileKind::Cloud)
    } else if lower.ends_with(".ply") || head.starts_with("ply") {
        let header = head.split("end_header").next().unwrap_or("");
        Some(if ergoscan_core::io::ply::ply_has_faces(bytes) {
            FileKind::Mesh
        } else if header.contains(" belief") {
            FileKind::BeliefPly
        } else {
            FileKind::Cloud
        })
    } else {
        None
    }
}

/// Files opened together (one drop, one pick), grouped into what to open: a mesh with the scans
/// (clouds and manifests, in the order given; a cloud a manifest names goes with it) becomes one
/// detection; every other file opens on its own, in order. Scans without a mesh are an error.
pub fn group(files: Vec<NamedBytes>) -> Vec<Result<OpenRequest, AppError>> {
    let kinds: Vec<Option<FileKind>> = files.iter().map(|f| kind_of(&f.name, &f.bytes)).collect();
    let named: Vec<String> = files
        .iter()
        .zip(&kinds)
        .filter(|(_, k)| **k == Some(FileKind::Manifest))
        .filter_map(|(f, _)| ergoscan_core::io::inputs::manifest_points(&f.bytes, &f.name))
        .map(|p| base(&p).to_string())
        .collect();
    let mut out = Vec::new();
    let (mut reference, mut scans, mut clouds) = (None, Vec::new(), Vec::new());
    for (f, kind) in files.into_iter().zip(kinds) {
        match kind {
            Some(FileKind::Mesh) if reference.is_none() => reference = Some(f),
            Some(FileKind::Cloud) if named.iter().any(|n| n == base(&f.name)) => clouds.push(f),
            Some(FileKind::Cloud | FileKind::Manifest) => scans.push(f),
            _ => out.push(Ok(OpenRequest::File(f))),
        }
    }
    match reference {
        Some(reference) => out.push(Ok(OpenRequest::Detect(DetectFiles {
            reference,
            scans,
            clouds,
        }))),
        None => {
            if let Some(first) = scans.first() {
                out.push(Err(AppError::file(
                    &first.name,
                    "a scan: open it together with its reference model (an STL, OBJ or PLY mesh)",
                )));
            }
        }
    }
    out
}

fn base(name: &str) -> &str {
    name.rsplit(['/', '\\']).next().unwrap_or(name)
}

/// Opens a file of any kind the viewer shows.
pub fn open_file(file: &NamedBytes, mesh: MeshLoader<'_>) -> Result<Opened, AppError> {
    match kind_of(&file.name, &file.bytes) {
        Some(FileKind::Episode) => open_episode(file).map(|e| Opened::Episode(Box::new(e))),
        Some(FileKind::Scenario) => open_scenario(file, mesh).map(Opened::Scenario),
        Some(FileKind::BeliefPly) => {
            // Parse now so a bad file is refused before anything is replaced.
            ergoscan_core::io::read_belief_ply(&file.bytes, &file.name)
                .map_err(|e| AppError::file(&file.name, strip_name(&e.to_string(), &file.name)))?;
            Ok(Opened::Beliefs(file.clone()))
        }
        Some(FileKind::Mesh) => Err(AppError::file(
            &file.name,
            "a mesh: open it together with its scans to run the detector on them",
        )),
        Some(FileKind::Cloud | FileKind::Manifest) => Err(AppError::file(
            &file.name,
            "a scan: open it together with its reference model (an STL, OBJ or PLY mesh)",
        )),
        None => Err(AppError::UnknownKind {
            file: file.name.clone(),
        }),
    }
}

/// Errors of core readers often start with the file's name already: do not say it twice.
fn strip_name(message: &str, name: &str) -> String {
    message
        .strip_prefix(name)
        .and_then(|m| m.strip_prefix(": "))
        .unwrap_or(message)
        .to_string()
}

/// A recorded episode (JSON lines), checked.
pub fn open_episode(file: &NamedBytes) -> Result<Episode, AppError> {
    episode::from_bytes(&file.bytes)
        .map_err(|e| AppError::file(&file.name, strip_name(&e.to_string(), &file.name)))
}

/// A scenario file, built (its mesh read through `mesh` and sampled).
pub fn open_scenario(file: &NamedBytes, mesh: MeshLoader<'_>) -> Result<Arc<Scenario>, AppError> {
    let sf = ScenarioFile::from_json(&file.bytes, &file.name)
        .map_err(|e| AppError::file(&file.name, strip_name(&e.to_string(), &file.name)))?;
    build_scenario(&sf, &file.name, mesh)
}

/// Builds a scenario file: for a mesh structure the mesh is read through `mesh` and sampled.
pub fn build_scenario(
    sf: &ScenarioFile,
    source: &str,
    mesh: MeshLoader<'_>,
) -> Result<Arc<Scenario>, AppError> {
    let model = match &sf.structure {
        StructureSpec::Mesh { path, points, seed } => {
            let bytes = mesh(path).map_err(|e| {
                AppError::file(
                    source,
                    format!("structure.path: cannot read the mesh {path}: {e}"),
                )
            })?;
            let format = MeshFormat::detect(path, &bytes).map_err(|e| AppError::file(path, e))?;
            let m = read_mesh(&bytes, path, format).map_err(|e| AppError::file(path, e))?;
            let (reference, _) =
                sample_mesh(&m, *points, *seed, path).map_err(|e| AppError::file(path, e))?;
            Some(reference)
        }
        StructureSpec::IBeams { .. } => None,
    };
    Scenario::build(sf, source, model)
        .map(Arc::new)
        .map_err(|e| AppError::file(source, strip_name(&e.to_string(), source)))
}

/// A built-in scenario by name (`paper-tank`, `paper-tank-directed`).
pub fn builtin_scenario(name: &str) -> Option<Result<Arc<Scenario>, AppError>> {
    let sf = ergoscan_core::sim::scenario::builtin(name)?;
    Some(build_scenario(&sf, &format!("builtin:{name}"), &|_| {
        Err("a built-in scenario has no mesh".into())
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn named(name: &str, bytes: &[u8]) -> NamedBytes {
        NamedBytes {
            name: name.into(),
            bytes: bytes.to_vec(),
        }
    }

    #[test]
    fn kinds_come_from_the_first_line_then_the_extension() {
        assert_eq!(
            kind_of("x.txt", br#"{"format":"ergoscan-episode","version":1}"#),
            Some(FileKind::Episode)
        );
        assert_eq!(kind_of("a.JSONL", b""), Some(FileKind::Episode));
        assert_eq!(kind_of("s.json", b"{}"), Some(FileKind::Scenario));
        let belief = b"ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float belief\nend_header\n";
        assert_eq!(kind_of("b.ply", belief), Some(FileKind::BeliefPly));
        assert_eq!(kind_of("scan.ply", b"ply\n"), Some(FileKind::Cloud));
        assert_eq!(kind_of("scan.PCD", b""), Some(FileKind::Cloud));
        assert_eq!(kind_of("beam.stl", b""), Some(FileKind::Mesh));
        assert_eq!(
            kind_of("s.json", br#"{"format": "ergoscan-scan", "version": 1}"#),
            Some(FileKind::Manifest)
        );
        assert_eq!(kind_of("notes.txt", b"hello"), None);
    }

    #[test]
    fn bad_files_give_one_line_naming_the_file() {
        let none: MeshLoader<'_> = &|_| Err("no files here".into());
        for (name, bytes) in [
            (
                "bad.jsonl",
                &b"{\"format\":\"ergoscan-episode\",\"version\":99}\n"[..],
            ),
            ("bad.json", &b"{\"format\": 3}"[..]),
            (
                "bad.ply",
                &b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n1\n"[..],
            ),
            ("notes.txt", &b"hello"[..]),
        ] {
            let e = match open_file(&named(name, bytes), none) {
                Ok(_) => panic!("{name} opened"),
                Err(e) => e.to_string(),
            };
            assert!(e.starts_with(name), "{e}");
            assert!(!e.contains('\n'), "{e}");
            assert!(
                !e.contains(&format!("{name}: {name}")),
                "name said twice: {e}"
            );
        }
    }

    #[test]
    fn the_builtin_tank_builds() {
        let s = builtin_scenario("paper-tank").unwrap().unwrap();
        assert_eq!(s.len(), 9);
        assert!(builtin_scenario("no-such").is_none());
    }
}
