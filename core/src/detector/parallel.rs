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

/// [`for_each_chunk`] over two slices of the same length at once: `f(first_index, a, b)`.
pub(crate) fn for_each_chunk_pair<T, U, F>(a: &mut [T], b: &mut [U], chunk: usize, f: F)
where
    T: Send,
    U: Send,
    F: Fn(usize, &mut [T], &mut [U]) + Sync + Send,
{
    assert_eq!(a.len(), b.len(), "slices of one length");
    let chunk = chunk.max(1);
    #[cfg(feature = "parallel")]
    a.par_chunks_mut(chunk)
        .zip(b.par_chunks_mut(chunk))
        .enumerate()
        .for_each(|(c, (x, y))| f(c * chunk, x, y));
    #[cfg(not(feature = "parallel"))]
    a.chunks_mut(chunk)
        .zip(b.chunks_mut(chunk))
        .enumerate()
        .for_each(|(c, (x, y))| f(c * chunk, x, y));
}

/// The `n` values `f(0), …, f(n − 1)`, made side by side with the `parallel` feature, each
/// written once by the thread that makes it: a large vector's fresh pages are then first touched
/// (and zeroed by the kernel) on every core, not on one, as `vec![x; n]` and a serial `collect`
/// would.
pub(crate) fn collect_indexed<T, F>(n: usize, f: F) -> Vec<T>
where
    T: Send,
    F: Fn(usize) -> T + Sync + Send,
{
    #[cfg(feature = "parallel")]
    return (0..n)
        .into_par_iter()
        .with_min_len(1 << 12)
        .map(f)
        .collect();
    #[cfg(not(feature = "parallel"))]
    return (0..n).map(f).collect();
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
