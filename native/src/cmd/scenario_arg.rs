//! `--scenario NAME|FILE [--model MESH]`, shared by `ergoscan simulate` and `ergoscan render`: a
//! built-in name or a scenario file (JSON), and for a mesh scenario the mesh it names (relative to
//! the file) or the one `--model` gives, sampled into the reference points.

use std::path::{Path, PathBuf};

use ergoscan_core::io::{MeshFormat, read_mesh, sample_mesh};
use ergoscan_core::sim::scenario::{self, BUILTIN_NAMES, Scenario, ScenarioFile, StructureSpec};

use super::error::CliError;

fn err(e: impl std::fmt::Display) -> CliError {
    CliError::new(e.to_string())
}

/// The scenario file, its display name, and the folder relative paths in it are resolved against.
pub fn load_scenario_file(name: &str) -> Result<(ScenarioFile, String, Option<PathBuf>), CliError> {
    if let Some(file) = scenario::builtin(name) {
        return Ok((file, format!("builtin:{name}"), None));
    }
    let path = Path::new(name);
    if !path.exists() {
        return Err(CliError::new(format!(
            "--scenario {name}: no such built-in scenario ({}) or file",
            BUILTIN_NAMES.join(", ")
        )));
    }
    let bytes =
        std::fs::read(path).map_err(|e| CliError::new(format!("{name}: cannot read: {e}")))?;
    let file = ScenarioFile::from_json(&bytes, name).map_err(err)?;
    Ok((file, name.to_string(), path.parent().map(Path::to_path_buf)))
}

/// Builds the scenario of a loaded file: reads and samples its mesh (`model` overrides the file's
/// path), or checks that an I-beam scenario was given no mesh.
pub fn build_scenario(
    file: &ScenarioFile,
    source: &str,
    base: Option<&Path>,
    model: Option<&Path>,
) -> Result<Scenario, CliError> {
    let mesh_model = match &file.structure {
        StructureSpec::Mesh { path, points, seed } => {
            let mesh_path = match model {
                Some(m) => m.to_path_buf(),
                None => base.map_or_else(|| PathBuf::from(path), |b| b.join(path)),
            };
            let name = mesh_path.display().to_string();
            let bytes = std::fs::read(&mesh_path).map_err(|e| {
                CliError::new(format!(
                    "{source}: structure.path: cannot read the mesh {name}: {e} (give it with --model PATH)"
                ))
            })?;
            let format = MeshFormat::detect(&name, &bytes).map_err(err)?;
            let mesh = read_mesh(&bytes, &name, format).map_err(err)?;
            let (reference, _report) = sample_mesh(&mesh, *points, *seed, &name).map_err(err)?;
            Some(reference)
        }
        StructureSpec::IBeams { .. } => {
            if model.is_some() {
                return Err(CliError::new(format!(
                    "--model: the scenario {source} builds its own I-beams; it takes no mesh"
                )));
            }
            None
        }
    };
    Scenario::build(file, source, mesh_model).map_err(err)
}

/// [`load_scenario_file`] then [`build_scenario`].
pub fn load_scenario(name: &str, model: Option<&Path>) -> Result<Scenario, CliError> {
    let (file, source, base) = load_scenario_file(name)?;
    build_scenario(&file, &source, base.as_deref(), model)
}
