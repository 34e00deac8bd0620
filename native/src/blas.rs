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

#[cfg(all(test, target_os = "linux"))]
mod tests {
    use super::*;

    /// Threads of this process that carry the process's own name: the main thread, and threads
    /// started before `main` (OpenBLAS's) or by them. The test harness names its threads after
    /// the tests, and rayon's threads take the name of the test thread that started them.
    fn threads_named_as_the_process() -> usize {
        let own = std::fs::read_to_string("/proc/self/comm").expect("/proc/self/comm");
        std::fs::read_dir("/proc/self/task")
            .expect("/proc/self/task")
            .filter_map(|t| std::fs::read_to_string(t.ok()?.path().join("comm")).ok())
            .filter(|c| *c == own)
            .count()
    }

    #[test]
    fn openblas_workers_are_stopped_and_blas_runs_after() {
        // (this test binary links OpenBLAS through Clarabel; its pthreads build starts a worker
        // for every thread it may use beyond the caller's, before `main`)
        let workers = if pthreads_build() {
            let threads = openblas_function(c"openblas_get_num_threads").map_or(1, |f| f());
            threads.max(1) as usize - 1
        } else {
            0
        };
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        assert!(
            cores == 1 || !pthreads_build() || workers >= 1,
            "no OpenBLAS worker on {cores} cores"
        );
        let before = threads_named_as_the_process();
        stop_idle_threads();
        assert_eq!(threads_named_as_the_process(), before - workers);
        // BLAS still answers after it (Clarabel's SDP solve calls it): the fastest-mixing chain
        // on a path of 5 regions has SLEM cos(π/5).
        use ergoscan_core::sequencer::{
            ChainMethod, DesignOptions, RegionGraph, SolverChoice, design_chain,
        };
        let options = DesignOptions {
            solver: SolverChoice::Clarabel,
            ..DesignOptions::default()
        };
        let path = RegionGraph::path(5).expect("a path graph");
        let chain = design_chain(&path, &[1.0; 5], ChainMethod::Fmrmc, &options).expect("a chain");
        let expected = (std::f64::consts::PI / 5.0).cos();
        assert!(
            (chain.slem - expected).abs() < 1e-6,
            "SLEM {} vs {expected}",
            chain.slem
        );
    }
}
