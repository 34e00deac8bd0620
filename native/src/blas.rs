//! OpenBLAS as the binary loads it (Clarabel's SDP solves call it; nothing else does), and two
//! things it does when it loads that the binary undoes at start.
//!
//! **Kernels.** Debian 12's OpenBLAS (0.3.21) has AVX-512 ("SkylakeX") kernels that give wrong
//! results on some Xeons, and Clarabel's SDP solves (the reference and fallback solver of the chain
//! designs) then stop "Inaccurate". OpenBLAS picks its kernels when the library loads, before
//! `main`, from `OPENBLAS_CORETYPE`; so when that is unset on such a processor the binary sets it to
//! the AVX2 kernels (`Haswell`) and runs itself again, once. A core type chosen by the user or the
//! environment is left as it is.
//!
//! **Threads.** Its pthreads build also starts a worker thread per extra core when it loads, and
//! each spins (`sched_yield`) for about 2²⁸ cycles waiting for work before it sleeps: on this
//! project's 2-core machines, a tenth of a second of CPU taken from the rayon threads of every
//! command, none of which calls BLAS in that time (issue 12: `detect`'s reference tree 0.10 →
//! 0.07 s). [`stop_idle_threads`] stops them at start; OpenBLAS starts them again by itself on the
//! first BLAS call that wants threads, so Clarabel's solves are as before.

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

/// Stops the worker threads OpenBLAS's pthreads build started when it loaded (see the module
/// comment). Looked up at run time, so that a sequential or OpenMP build of the library (which
/// Debian's alternatives may put in its place) is left alone, and a build without the functions
/// is not a link error.
pub fn stop_idle_threads() {
    #[cfg(target_os = "linux")]
    if pthreads_build()
        && let Some(shutdown) = openblas_function(c"blas_thread_shutdown_")
    {
        shutdown();
    }
}

/// Whether the OpenBLAS loaded is its pthreads build (`openblas_get_parallel() == 1`).
#[cfg(target_os = "linux")]
fn pthreads_build() -> bool {
    openblas_function(c"openblas_get_parallel").is_some_and(|parallel| parallel() == 1)
}

/// One of OpenBLAS's exported `int f(void)` functions, where the process has it.
#[cfg(target_os = "linux")]
fn openblas_function(name: &std::ffi::CStr) -> Option<extern "C" fn() -> std::ffi::c_int> {
    // SAFETY: `dlsym` with `RTLD_DEFAULT` and a NUL-terminated name only looks a symbol up.
    let f = unsafe { libc::dlsym(libc::RTLD_DEFAULT, name.as_ptr()) };
    // SAFETY: the names asked for are OpenBLAS functions of type `int f(void)`.
    (!f.is_null()).then(|| unsafe {
        std::mem::transmute::<*mut libc::c_void, extern "C" fn() -> std::ffi::c_int>(f)
    })
}
