//! Shared helpers for ergoscan's integration tests.

pub mod example;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

/// The repository root (the workspace folder).
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ has a parent")
        .to_path_buf()
}

/// `../shared/` beside the repository, if it is there (tests that need it skip with a message).
pub fn shared_dir() -> Option<PathBuf> {
    let p = repo_root().join("../shared");
    p.is_dir().then_some(p)
}

/// The `ergoscan` binary of the profile these tests were built with, built first if needed.
///
/// The binary belongs to another package, so Cargo's `CARGO_BIN_EXE_*` does not reach it and
/// `cargo test -p ergoscan-tests` would not build it: this runs `cargo build -p ergoscan` once per
/// test process (a no-op when it is up to date; Cargo does not hold its build lock while tests
/// run) and returns `<target>/<profile>/ergoscan` next to the running test executable.
pub fn ergoscan_bin() -> &'static Path {
    static BIN: OnceLock<PathBuf> = OnceLock::new();
    BIN.get_or_init(|| {
        let exe = std::env::current_exe().expect("test executable path");
        // <target>/<profile>/deps/<test>-<hash>
        let profile_dir = exe
            .parent()
            .and_then(Path::parent)
            .expect("test executable under <target>/<profile>/deps");
        let profile = match profile_dir.file_name().and_then(|s| s.to_str()) {
            Some("debug") => "dev".to_owned(),
            Some(other) => other.to_owned(),
            None => "dev".to_owned(),
        };
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let status = Command::new(cargo)
            .args(["build", "--quiet", "-p", "ergoscan", "--profile", &profile])
            .current_dir(repo_root())
            .status()
            .expect("run cargo build -p ergoscan");
        assert!(status.success(), "cargo build -p ergoscan failed");
        let bin = profile_dir.join(format!("ergoscan{}", std::env::consts::EXE_SUFFIX));
        assert!(bin.is_file(), "no binary at {}", bin.display());
        bin
    })
}

/// What a run of the binary did.
#[derive(Debug)]
pub struct Run {
    pub code: Option<i32>,
    pub stdout: String,
    pub stderr: String,
}

impl Run {
    /// Asserts the command line's failure contract and returns the error line: exit code 2, no
    /// panic, exactly one line on stderr, starting `error: ` and containing each of `needles`.
    /// `context` goes into every failure message.
    pub fn assert_one_line_error(&self, needles: &[&str], context: &str) -> &str {
        let ctx = format!(
            "{context}\nstdout: {}\nstderr: {}",
            self.stdout, self.stderr
        );
        assert_eq!(self.code, Some(2), "exit code: {ctx}");
        assert!(!self.stderr.contains("panicked"), "panic: {ctx}");
        let lines: Vec<&str> = self.stderr.trim_end().lines().collect();
        assert_eq!(lines.len(), 1, "not one line: {ctx}");
        assert!(lines[0].starts_with("error: "), "no `error: `: {ctx}");
        for needle in needles {
            assert!(lines[0].contains(needle), "missing {needle:?}: {ctx}");
        }
        lines[0]
    }
}

/// Runs `ergoscan` with `args` in `dir`.
pub fn run_ergoscan(dir: &Path, args: &[&str]) -> Run {
    let out = Command::new(ergoscan_bin())
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run ergoscan");
    Run {
        code: out.status.code(),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}
