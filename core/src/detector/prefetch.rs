//! Asking the processor for memory a loop will read a few iterations later.
//!
//! The detector's data are kept in the tree's order, and a belief file is written in the model's:
//! its writer reads every reference point through the tree position of its model index, a cache
//! miss in four lines a row (the three coordinates of a leaf block and the normal). The processor
//! overlaps only the few rows its window holds; asking for the row [`AHEAD`] rows on lets many more
//! misses run at once. On this VM the 1M-point belief PLY was encoded into memory in 28-30 ms
//! instead of 46 (medians of 15, both cores), and `detect`'s PLY stage took 0.080 s instead of
//! 0.088 (medians of 12 alternating runs). A prefetch is a hint: it changes no value and no
//! result, and on other processors it is nothing. (The trees' own gathers were measured with it
//! too, and gained nothing: their reads are fewer and spread over more work.) A scan's updates,
//! sent to their scan indices and then applied to beliefs at random places, ask the same way
//! (see `Detector::update`'s scan mode).

/// How many rows (or updates) ahead a loop asks for its memory.
pub(crate) const AHEAD: usize = 32;

/// Asks for the cache line holding `value` (for reading soon); nothing on other than x86-64.
#[inline(always)]
pub(crate) fn prefetch<T>(value: &T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch instruction (SSE, part of every x86-64 processor) never faults and
    // reads no memory the program sees; `value` is a live reference besides.
    unsafe {
        use core::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        _mm_prefetch::<_MM_HINT_T0>(std::ptr::from_ref(value).cast::<i8>());
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = value;
}
