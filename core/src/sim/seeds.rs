//! Seed derivation: one independent RNG stream per piece of work, named by what it is for.
//!
//! A study's numbers must not depend on the thread count, nor on which other policies run beside a
//! policy, so no RNG is ever shared between work items. Every stream is
//! `ChaCha8Rng::seed_from_u64(derive(seed, [stream, a, b, c]))`, where `derive` folds the words with
//! the SplitMix64 finaliser (a bijective 64-bit mixer). The streams in use:
//!
//! | stream | words | what it drives |
//! |---|---|---|
//! | [`Stream::Region`] | trial, region | `a_i`, the anomaly's presence and placement, the prior (common to every policy) |
//! | [`Stream::Scan`] | trial, region, visit | the points drawn and their noise on the `visit`-th visit to `region` (common to every policy) |
//! | [`Stream::Policy`] | trial, hash of the policy label | the policy's own choices (ties, rollouts) |
//! | [`Stream::Reference`] | region | the reference points of generated structures (I-beams) |

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// What a derived stream is for (its first word).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u64)]
pub enum Stream {
    Region = 1,
    Scan = 2,
    Policy = 3,
    Reference = 4,
}

/// SplitMix64's finaliser: a bijection of `u64` with good avalanche.
pub fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Folds `seed`, the stream and `words` into one 64-bit seed.
pub fn derive(seed: u64, stream: Stream, words: &[u64]) -> u64 {
    let mut h = mix(seed ^ mix(stream as u64));
    for &w in words {
        h = mix(h ^ mix(w));
    }
    h
}

/// The RNG of one stream.
pub fn rng(seed: u64, stream: Stream, words: &[u64]) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(derive(seed, stream, words))
}

/// FNV-1a of a label (stable across platforms and releases, unlike `std`'s hasher).
pub fn label_hash(label: &str) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in label.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_differ_by_every_word() {
        let base = derive(7, Stream::Scan, &[1, 2, 3]);
        assert_ne!(base, derive(8, Stream::Scan, &[1, 2, 3]));
        assert_ne!(base, derive(7, Stream::Region, &[1, 2, 3]));
        assert_ne!(base, derive(7, Stream::Scan, &[1, 2, 4]));
        assert_ne!(base, derive(7, Stream::Scan, &[2, 1, 3]));
        assert_eq!(base, derive(7, Stream::Scan, &[1, 2, 3]));
    }

    #[test]
    fn fnv1a_known_values() {
        // Reference values of 64-bit FNV-1a.
        assert_eq!(label_hash(""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(label_hash("a"), 0xaf63_dc4c_8601_ec8c);
    }
}
