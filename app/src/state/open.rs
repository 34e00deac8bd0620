//! Opening files: bytes and a name in, content out, with the kind told from the name and the
//! bytes (an episode `.jsonl`, a scenario `.json`, a belief `.ply`). The same code serves the
//! command line's flags, a file dropped on the window or the page, and the Open dialog.

use std::sync::Arc;

use ergoscan_core::io::{MeshFormat, read_mesh, sample_mesh};
use ergoscan_core::sim::episode::{self, Episode};
use ergoscan_core::sim::scenario::{Scenario, ScenarioFile, StructureSpec};

use crate::error::AppError;
use crate::options::NamedBytes;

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
}

/// Tells a file's kind: an `ergoscan-episode` first line, else by extension.
pub fn kind_of(name: &str, bytes: &[u8]) -> Option<FileKind> {
    let head = &bytes[..bytes.len().min(256)];
    let head = String::from_utf8_lossy(head);
    let lower = name.to_ascii_lowercase();
    if head.contains("\"ergoscan-episode\"") || lower.ends_with(".jsonl") {
        Some(FileKind::Episode)
    } else if lower.ends_with(".json") {
        Some(FileKind::Scenario)
    } else if lower.ends_with(".ply") || head.starts_with("ply") {
        Some(FileKind::BeliefPly)
    } else {
        None
    }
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
        assert_eq!(kind_of("b.ply", b"ply\n"), Some(FileKind::BeliefPly));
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
