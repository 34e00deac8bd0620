//! A command's report on stdout. A closed pipe (`ergoscan detect ... | head -1`) is not an error:
//! the command goes on (its files are still written) and exits as it would have, with no panic,
//! as `println!` would give at the first line after the reader has gone. Any other failure to
//! write is the command's error.

use std::io::Write as _;

use super::error::CliError;

/// Writes `text` to stdout; a closed pipe is not an error.
pub fn emit(text: &str) -> Result<(), CliError> {
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|_| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
            Err(CliError::new(format!("cannot write to stdout: {e}")))
        }
        _ => Ok(()),
    }
}

/// `println!` through [`emit`], returning its error from the enclosing function (which returns
/// `Result<_, CliError>`).
macro_rules! outln {
    ($($arg:tt)*) => {
        $crate::cmd::stdout::emit(&format!("{}\n", format_args!($($arg)*)))?
    };
}
pub(crate) use outln;
