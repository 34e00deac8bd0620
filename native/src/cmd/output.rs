//! Writing result files so that a failure loses nothing: every output goes to a temporary file in
//! the destination's folder (`.ergoscan-*.tmp`, created with the folder if missing), is flushed to
//! disk, given ordinary permissions (0644 on Unix; tempfile creates 0600), and renamed over the
//! destination. An older file of the same name stays as it was until the rename.

use std::io::Write;
use std::path::{Path, PathBuf};

use super::error::CliError;

/// Writes `bytes` to `path` atomically; errors are one line naming `path` and the step that failed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), CliError> {
    write_atomic_with(path, |f| f.write_all(bytes))
}

/// [`write_atomic`] of what `fill` writes into the temporary file (a large output streamed in
/// blocks instead of held whole). A failing `fill` leaves the destination as it was.
pub fn write_atomic_with(
    path: &Path,
    fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<(), CliError> {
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
    fill(tmp.as_file_mut()).map_err(|e| fail("write", e))?;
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
    fn a_failing_fill_leaves_the_old_file_and_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.ply");
        write_atomic(&path, b"old").unwrap();
        let e = write_atomic_with(&path, |f| {
            f.write_all(b"half")?;
            Err(std::io::Error::other("disk full"))
        })
        .unwrap_err()
        .to_string();
        assert!(e.contains("out.ply: cannot write: disk full"), "{e}");
        assert_eq!(std::fs::read(&path).unwrap(), b"old");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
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
