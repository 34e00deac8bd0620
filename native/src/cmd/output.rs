//! Writing result files so that a failure loses nothing: every output goes to a temporary file in
//! the destination's folder (`.ergoscan-*.tmp`, created with the folder if missing), is flushed to
//! disk, given ordinary permissions (0644 on Unix; tempfile creates 0600), and renamed over the
//! destination. An older file of the same name stays as it was until the rename.

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};

use super::error::CliError;

/// Writes `bytes` to `path` atomically; errors are one line naming `path` and the step that failed.
/// The bytes are flushed to disk behind the writing, as [`write_atomic_with`]'s.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), CliError> {
    write_atomic_with(path, |f| f.write_all(bytes))
}

/// [`write_atomic`] of what `fill` writes into the temporary file (a large output streamed in
/// blocks instead of held whole), flushed to disk behind the writing ([`write_behind`]). A
/// failing `fill` leaves the destination as it was.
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
    write_behind(tmp.as_file_mut(), fill).map_err(|e| fail("write", e))?;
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

/// Bytes written between two flushes behind the writing.
const BEHIND_BYTES: u64 = 4 << 20;

/// What `fill` writes into `file`, flushed to disk as it comes: every [`BEHIND_BYTES`] a thread
/// of its own syncs what is written by then (`sync_data`) while `fill` goes on, so that the
/// closing `sync_all` flushes the last stretch only. On a virtual disk a flush costs about as long
/// as its bytes take to reach the host's disk (here 1.3 ms a MB): a 1M-point belief PLY, 32 MB,
/// waited 40 ms for its one flush after the last byte, and waits about 6 ms now. The same bytes
/// and the same guarantee (the closing `sync_all` before the rename); an error of a flush behind
/// is returned, not dropped (the kernel reports a write-back error to one sync only).
fn write_behind(
    file: &mut File,
    fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let flushing = file.try_clone()?;
    // (one request waiting is enough: a flush syncs every byte written before it starts)
    let (ask, asked) = sync_channel(1);
    std::thread::scope(|s| {
        let flusher = s.spawn(move || flush_when_asked(&flushing, asked));
        let mut w = Behind {
            file: &mut *file,
            ask,
            unflushed: 0,
        };
        let filled = fill(&mut w);
        // (the request channel closes here, so the flusher's loop ends)
        drop(w);
        let flushed = flusher
            .join()
            .unwrap_or_else(|p| std::panic::resume_unwind(p));
        filled.and(flushed)
    })?;
    file.sync_all()
}

/// Syncs `file` once a request, until the requests end or a sync fails.
fn flush_when_asked(file: &File, asked: Receiver<()>) -> std::io::Result<()> {
    for () in asked {
        file.sync_data()?;
    }
    Ok(())
}

/// The file being filled, asking for a flush behind it every [`BEHIND_BYTES`].
struct Behind<'a> {
    file: &'a mut File,
    ask: SyncSender<()>,
    unflushed: u64,
}

impl Write for Behind<'_> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        // (no write goes past the next step, so that a large buffer, written whole by the
        // caller, is flushed in steps behind its own writing too)
        let room = (BEHIND_BYTES - self.unflushed) as usize;
        let n = self.file.write(&buf[..buf.len().min(room)])?;
        self.unflushed += n as u64;
        if self.unflushed >= BEHIND_BYTES {
            self.unflushed = 0;
            // Full: a flush is already asked for, and covers these bytes too. Disconnected: a
            // flush failed, and its error is what the write returns in the end.
            let _ = self.ask.try_send(());
        }
        Ok(n)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.file.flush()
    }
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
    fn a_stream_of_many_flushes_behind_is_written_whole_and_in_order() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("big.ply");
        // 2.5 flush steps, in blocks of an odd size, each block's bytes telling its number
        let blocks = (5 * BEHIND_BYTES / 2).div_ceil(100_003) as usize;
        write_atomic_with(&path, |f| {
            for b in 0..blocks {
                f.write_all(&vec![(b % 251) as u8; 100_003])?;
            }
            Ok(())
        })
        .unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(bytes.len(), blocks * 100_003);
        for (b, block) in bytes.chunks(100_003).enumerate() {
            assert!(block.iter().all(|&x| x == (b % 251) as u8), "block {b}");
        }
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn a_buffer_of_many_steps_written_at_once_is_written_whole() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("big.las");
        let bytes: Vec<u8> = (0..(9 * BEHIND_BYTES / 4))
            .map(|i| (i % 253) as u8)
            .collect();
        write_atomic(&path, &bytes).unwrap();
        assert!(std::fs::read(&path).unwrap() == bytes);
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
