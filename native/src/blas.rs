//! A guard against Debian 12's OpenBLAS (0.3.21) on AVX-512 processors: its AVX-512 ("SkylakeX")
//! kernels give wrong results on some Xeons, and Clarabel's SDP solves (the reference and fallback
//! solver of the chain designs) then stop "Inaccurate". OpenBLAS picks its kernels when the library
//! loads, before `main`, from `OPENBLAS_CORETYPE`; so when that is unset on such a processor the
//! binary sets it to the AVX2 kernels (`Haswell`) and runs itself again, once. A core type chosen
//! by the user or the environment is left as it is.

/// The variable that marks the second run (so it never loops).
const GUARD: &str = "ERGOSCAN_BLAS_CHECKED";

/// Re-executes the binary with `OPENBLAS_CORETYPE=Haswell` when OpenBLAS would pick its AVX-512
/// kernels; returns when nothing needs doing (or the re-exec failed: then it goes on as it is).
pub fn ensure_safe_kernels() {
    #[cfg(target_os = "linux")]
    {
        use std::os::unix::process::CommandExt;
        if std::env::var_os("OPENBLAS_CORETYPE").is_some() || std::env::var_os(GUARD).is_some() {
            return;
        }
        let avx512 = std::fs::read_to_string("/proc/cpuinfo")
            .map(|c| c.split_whitespace().any(|w| w == "avx512f"))
            .unwrap_or(false);
        if !avx512 {
            return;
        }
        let Ok(exe) = std::env::current_exe() else {
            return;
        };
        // `exec` only returns on failure; then run on with the kernels OpenBLAS chose.
        let _ = std::process::Command::new(exe)
            .args(std::env::args_os().skip(1))
            .env("OPENBLAS_CORETYPE", "Haswell")
            .env(GUARD, "1")
            .exec();
    }
}
