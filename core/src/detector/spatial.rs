//! How points are laid out for kiddo's k-d tree: a fixed rotation into the "tree frame", and a
//! Morton (Z-order) processing order for queries.
//!
//! **Why a rotation.** kiddo's `ImmutableKdTree` splits on the axes in turn (x, y, z, x, …). CAD
//! models and their scans are mostly axis-aligned planes: on a floor at `z ≈ 0` every z split
//! falls inside the noise, and a query must search both sides of each, so a nearest-neighbour
//! query on a 1,000,000-point plane costs ~20× one on a 3-D cloud (measured: 17.7 µs vs 0.9 µs).
//! Both trees therefore hold the points rotated by a fixed rotation `M` whose entries are all
//! ±1/3 or ±2/3: no axis-aligned or 45° plane stays thin along any tree axis. Rotations keep
//! distances, so the neighbours are the same (up to ties closer than round-off, ~1e-16 relative);
//! the distances `D0`, `D1` are still computed in the world frame.
//!
//! **Why Morton order.** Consecutive queries in Z-order touch the same leaves of the tree, which
//! halves the time of a query on large trees (cache misses dominate). The order is a function of
//! the coordinates alone (ties broken by index), so results never depend on the thread count.

#[cfg(feature = "parallel")]
use rayon::prelude::*;

/// The tree-frame rotation (orthogonal, det = +1).
const M: [[f64; 3]; 3] = [
    [2.0 / 3.0, -1.0 / 3.0, 2.0 / 3.0],
    [2.0 / 3.0, 2.0 / 3.0, -1.0 / 3.0],
    [-1.0 / 3.0, 2.0 / 3.0, 2.0 / 3.0],
];

/// `M p`: a world point in the tree frame.
#[inline]
pub(crate) fn to_tree_frame(p: &[f64; 3]) -> [f64; 3] {
    [
        M[0][0] * p[0] + M[0][1] * p[1] + M[0][2] * p[2],
        M[1][0] * p[0] + M[1][1] * p[1] + M[1][2] * p[2],
        M[2][0] * p[0] + M[2][1] * p[1] + M[2][2] * p[2],
    ]
}

/// Spreads the low 21 bits of `v` to every third bit.
#[inline]
fn spread_bits(v: u64) -> u64 {
    let mut x = v & 0x1f_ffff;
    x = (x | (x << 32)) & 0x1f_0000_0000_ffff;
    x = (x | (x << 16)) & 0x1f_0000_ff00_00ff;
    x = (x | (x << 8)) & 0x100f_00f0_0f00_f00f;
    x = (x | (x << 4)) & 0x10c3_0c30_c30c_30c3;
    x = (x | (x << 2)) & 0x1249_2492_4924_9249;
    x
}

/// The indices `0..points.len()` sorted by the Morton code of each point (21 bits per axis over
/// the points' bounding cube), ties by index. Points must be finite.
pub(crate) fn morton_order(points: &[[f64; 3]]) -> Vec<u32> {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in points {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    let extent = (0..3).map(|a| hi[a] - lo[a]).fold(0.0, f64::max);
    let scale = if extent > 0.0 {
        2_097_151.0 / extent
    } else {
        0.0
    };
    let code = |p: &[f64; 3]| -> u64 {
        let q = |a: usize| (((p[a] - lo[a]) * scale) as u64).min(2_097_151);
        spread_bits(q(0)) << 2 | spread_bits(q(1)) << 1 | spread_bits(q(2))
    };
    #[cfg(feature = "parallel")]
    let mut keyed: Vec<(u64, u32)> = points
        .par_iter()
        .enumerate()
        .map(|(i, p)| (code(p), i as u32))
        .collect();
    #[cfg(not(feature = "parallel"))]
    let mut keyed: Vec<(u64, u32)> = points
        .iter()
        .enumerate()
        .map(|(i, p)| (code(p), i as u32))
        .collect();
    #[cfg(feature = "parallel")]
    keyed.par_sort_unstable();
    #[cfg(not(feature = "parallel"))]
    keyed.sort_unstable();
    keyed.into_iter().map(|(_, i)| i).collect()
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)] // index loops read like the matrix algebra
mod tests {
    use super::*;

    #[test]
    fn rotation_is_orthonormal_and_keeps_distances() {
        for i in 0..3 {
            for j in 0..3 {
                let dot: f64 = (0..3).map(|k| M[i][k] * M[j][k]).sum();
                assert!((dot - if i == j { 1.0 } else { 0.0 }).abs() < 1e-15);
            }
        }
        let (a, b) = ([1.0, -2.0, 3.5], [0.25, 4.0, -1.0]);
        let (ra, rb) = (to_tree_frame(&a), to_tree_frame(&b));
        let d = |x: &[f64; 3], y: &[f64; 3]| (0..3).map(|k| (x[k] - y[k]).powi(2)).sum::<f64>();
        assert!((d(&a, &b) - d(&ra, &rb)).abs() < 1e-13);
    }

    #[test]
    fn morton_order_is_a_permutation_along_the_z_curve() {
        assert_eq!(spread_bits(0b111), 0b1001001);
        let pts: Vec<[f64; 3]> = (0..64)
            .map(|i| [(i % 4) as f64, ((i / 4) % 4) as f64, (i / 16) as f64])
            .collect();
        let order = morton_order(&pts);
        let mut seen = order.clone();
        seen.sort();
        assert_eq!(seen, (0..64).collect::<Vec<u32>>());
        // the first 8 in Z-order are the 2×2×2 corner cube
        let mut first: Vec<[f64; 3]> = order[..8].iter().map(|&i| pts[i as usize]).collect();
        first.sort_by(|a, b| a.partial_cmp(b).unwrap());
        assert!(first.iter().all(|p| p.iter().all(|&c| c < 2.0)));
        // identical points keep index order
        assert_eq!(morton_order(&[[1.0; 3]; 3]), vec![0, 1, 2]);
    }
}
