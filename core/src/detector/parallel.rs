//! Data parallelism behind the `parallel` feature: rayon on native, a plain loop without it
//! (WASM). Work is split into fixed chunks whose results come back in chunk order, so the
//! numbers never depend on the thread count.

#[cfg(feature = "parallel")]
use rayon::prelude::*;

/// Calls `f(first_index, chunk)` on consecutive chunks of `out` of `chunk` elements (the last
/// may be shorter), in parallel with the `parallel` feature.
pub(crate) fn for_each_chunk<T, F>(out: &mut [T], chunk: usize, f: F)
where
    T: Send,
    F: Fn(usize, &mut [T]) + Sync + Send,
{
    let chunk = chunk.max(1);
    #[cfg(feature = "parallel")]
    out.par_chunks_mut(chunk)
        .enumerate()
        .for_each(|(c, slice)| f(c * chunk, slice));
    #[cfg(not(feature = "parallel"))]
    out.chunks_mut(chunk)
        .enumerate()
        .for_each(|(c, slice)| f(c * chunk, slice));
}

/// The smallest `i < n` for which `bad(i)` holds, searched in parallel with the `parallel`
/// feature (the answer is the same either way).
pub(crate) fn first_index<F>(n: usize, bad: F) -> Option<usize>
where
    F: Fn(usize) -> bool + Sync + Send,
{
    const CHUNK: usize = 8192;
    let chunks = n.div_ceil(CHUNK);
    let in_chunk = |c: usize| (c * CHUNK..((c + 1) * CHUNK).min(n)).find(|&i| bad(i));
    #[cfg(feature = "parallel")]
    return (0..chunks)
        .into_par_iter()
        .map(in_chunk)
        .find_first(Option::is_some)
        .flatten();
    #[cfg(not(feature = "parallel"))]
    return (0..chunks).find_map(in_chunk);
}
