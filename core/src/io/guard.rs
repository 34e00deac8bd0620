//! Calls into the scanner-format crates (`las`/`laz`, `e57`) that may panic on a malformed file:
//! [`guarded`] turns such a panic into a one-line [`IoError`], and [`install_quiet_panic_hook`] keeps
//! the default hook from printing the panic's message and backtrace note for a panic it caught, so a
//! user sees only the one line. Panics anywhere else still print as before.

use super::error::{IoError, Location};
use std::cell::Cell;

thread_local! {
    /// How many [`guarded`] calls this thread is inside (they may nest).
    static DEPTH: Cell<u32> = const { Cell::new(0) };
}

/// True while this thread runs inside [`guarded`]: a panic here is caught and reported as an error.
pub fn in_guarded_call() -> bool {
    DEPTH.with(|d| d.get() > 0)
}

/// Installs a panic hook that stays silent for panics inside [`guarded`] and hands every other
/// panic to the hook that was installed before. For binaries; a library does not call it.
pub fn install_quiet_panic_hook() {
    let previous = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        if !in_guarded_call() {
            previous(info);
        }
    }));
}

/// Runs `f`, a call into a format crate on the file `name`, turning a panic into the error
/// "not a valid FORMAT file (the reader gave up)".
pub(crate) fn guarded<T>(name: &str, format: &str, f: impl FnOnce() -> T) -> Result<T, IoError> {
    struct Depth;
    impl Drop for Depth {
        fn drop(&mut self) {
            DEPTH.with(|d| d.set(d.get() - 1));
        }
    }
    DEPTH.with(|d| d.set(d.get() + 1));
    let _depth = Depth;
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).map_err(|_| {
        IoError::malformed(
            name,
            Location::File,
            format!("not a valid {format} file (the reader gave up)"),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_panic_inside_becomes_an_error_naming_the_file_and_the_depth_unwinds() {
        install_quiet_panic_hook();
        let got: Result<(), IoError> = guarded("scan.laz", "LAS/LAZ", || {
            assert!(in_guarded_call());
            panic!("chunk table too large")
        });
        let msg = got.expect_err("the panic is an error").to_string();
        assert!(msg.contains("scan.laz"), "{msg}");
        assert!(msg.contains("not a valid LAS/LAZ file"), "{msg}");
        assert!(!in_guarded_call());
        assert_eq!(guarded("a.e57", "E57", || 7).ok(), Some(7));
        assert!(!in_guarded_call());
    }
}
