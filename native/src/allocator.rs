//! The process's allocator: mimalloc, as rerun uses (the detector allocates and frees buffers of
//! tens of megabytes per scan, which glibc's malloc hands back to the kernel and faults in again;
//! docs/ARCHITECTURE.md), and when it returns freed memory to the kernel.

use std::path::Path;

#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// mimalloc's `mi_option_purge_delay` (the same index in its v2 and v3 headers; the sys crate
/// does not name it), in milliseconds.
const MI_OPTION_PURGE_DELAY: libmimalloc_sys::mi_option_t = 15;

/// mimalloc's own default delay.
const DEFAULT_PURGE_DELAY_MS: std::ffi::c_long = 10;

/// Scans of at least this many bytes in all (LAZ counted [`LAZ_RATIO`] times: it is compressed)
/// make a run memory-bound.
const MEMORY_BOUND_BYTES: u64 = 128 << 20;

/// About how many times smaller LAZ is than the same points in LAS.
const LAZ_RATIO: u64 = 8;

/// Whether the scans at `paths` are large enough (by their sizes on disk) that memory, not time,
/// is what a run must save. Unreadable paths count 0 (their reader reports them).
pub fn memory_bound(paths: &[impl AsRef<Path>]) -> bool {
    let bytes: u64 = paths
        .iter()
        .map(|p| {
            let p = p.as_ref();
            let len = std::fs::metadata(p).map(|m| m.len()).unwrap_or(0);
            let laz = p.extension().is_some_and(|e| e.eq_ignore_ascii_case("laz"));
            if laz {
                len.saturating_mul(LAZ_RATIO)
            } else {
                len
            }
        })
        .sum();
    bytes >= MEMORY_BOUND_BYTES
}

/// With `at_once`, memory freed goes back to the kernel at once instead of after mimalloc's
/// 10 ms: at scanner scale a freed buffer of a gigabyte (a tree's build items, a chunk's points)
/// would otherwise still count while the next is made (50M-point scan: 4.08 GB peak, 3.30 GB with
/// it). Small runs keep the delay: returning each buffer at once costs a fresh, zeroed page for
/// every later allocation, and the threads then wait on the kernel's memory map (1M scan points
/// against 1M reference points: the update benchmark 3 % slower with it). Call it before the
/// run's large allocations.
pub fn purge_at_once(at_once: bool) {
    let delay = if at_once { 0 } else { DEFAULT_PURGE_DELAY_MS };
    // SAFETY: sets a plain integer option; mimalloc documents it as callable at any time.
    unsafe { libmimalloc_sys::mi_option_set(MI_OPTION_PURGE_DELAY, delay) };
}
