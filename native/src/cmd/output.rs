//! Writing result files so that a failure loses nothing: every output goes to a temporary file in
//! the destination's folder (`.ergoscan-*.tmp`, created with the folder if missing), is flushed to
//! disk, given ordinary permissions (0644 on Unix; tempfile creates 0600), and renamed over the
//! destination. An older file of the same name stays as it was until the rename.

use std::io::Write;
use std::path::{Path, PathBuf};

use super::error::CliError;

/// Writes `bytes` to `path` atomically; errors are one line naming `path` and the step that failed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), CliError> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let fail = |what: &str, e: std::io::Error| {
        CliError::new(format!("{}: cannot {what}: {e}", path.display()))
    };
    std::fs::create_dir_all(&dir).map_err(|e| fail("create its folder", e))?;
    let mut tmp = tempfile::Builder::new()
        .prefix(".ergoscan-")
        .suffix(".tmp")
        .tempfile_in(&dir)
        .map_err(|e| fail("create a temporary file beside it", e))?;
    tmp.write_all(bytes).map_err(|e| fail("write", e))?;
    tmp.as_file().sync_all().map_err(|e| fail("write", e))?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        tmp.as_file()
            .set_permissions(std::fs::Permissions::from_mode(0o644))
            .map_err(|e| fail("set the permissions of", e))?;
    }
    tmp.persist(path)
        .map_err(|e| fail("rename the temporary file onto it", e.error))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replaces_a_file_and_leaves_no_temporary_behind() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("sub/out.txt");
        write_atomic(&path, b"first").unwrap();
        write_atomic(&path, b"second").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"second");
        let names: Vec<_> = std::fs::read_dir(path.parent().unwrap())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, ["out.txt"]);
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = std::fs::metadata(&path).unwrap().permissions().mode();
            assert_eq!(mode & 0o777, 0o644);
        }
    }

    #[test]
    fn a_folder_in_the_way_is_an_error_naming_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("taken");
        std::fs::create_dir_all(path.join("x")).unwrap();
        let e = write_atomic(&path, b"data").unwrap_err().to_string();
        assert!(e.contains("taken: cannot rename"), "{e}");
        assert!(path.join("x").is_dir(), "the folder is untouched");
    }
}
