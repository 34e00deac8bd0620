//! From a mesh (or a point cloud with normals) to the detector's reference points.
//!
//! Sampling is uniform by area: a triangle is drawn with probability proportional to its area (a
//! binary search in the cumulative areas), then a point uniformly inside it (`√r₁` barycentric trick).
//! Every point carries its triangle's unit normal `(b − a) × (c − a)` (the winding, see [`Mesh`]).
//! One `ChaCha8Rng` stream seeded with `seed_from_u64(seed)` draws everything in order, so a seed
//! gives the same points on every machine. Every point takes exactly [`WORDS_PER_POINT`] words of
//! the stream (three `f64` draws of two 32-bit words each), so point `i`'s draws start at word
//! `6i`: chunks of points are drawn side by side, each from its own position in the one stream
//! (`set_word_pos`), with the same numbers as one pass on any thread count.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::cloud::PointCloud;
use super::error::{IoError, Location};
use super::mesh::Mesh;
use crate::detector::ReferenceModel;
use crate::detector::parallel::for_each_chunk_pair;

/// Words of the random stream one point takes: three `f64` draws of one `u64` (two words) each.
const WORDS_PER_POINT: u128 = 6;

/// Points sampled in one piece of work.
const SAMPLE_CHUNK: usize = 1 << 16;

/// What a mesh looked like to the sampler (for the summary the CLI prints).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SamplingReport {
    pub triangles: usize,
    /// Triangles skipped for zero area (repeated or collinear corners).
    pub degenerate: usize,
    /// Total area of the triangles sampled, in squared file units.
    pub area: f64,
}

/// Samples `n` points uniformly by area from the mesh's non-degenerate triangles, with unit face
/// normals. `name` is the mesh's display name, for errors.
pub fn sample_mesh(
    mesh: &Mesh,
    n: usize,
    seed: u64,
    name: &str,
) -> Result<(ReferenceModel, SamplingReport), IoError> {
    if n == 0 {
        return Err(IoError::invalid(
            name,
            Location::File,
            "cannot sample 0 reference points (give --points ≥ 1)",
        ));
    }
    let mut cum = Vec::with_capacity(mesh.triangles.len());
    let mut tris = Vec::with_capacity(mesh.triangles.len());
    let mut normals = Vec::with_capacity(mesh.triangles.len());
    let mut total = 0.0;
    for t in 0..mesh.triangles.len() {
        if mesh.is_degenerate(t) {
            continue;
        }
        let c = mesh.triangle_cross(t);
        let len = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
        total += 0.5 * len;
        cum.push(total);
        tris.push(t);
        normals.push([c[0] / len, c[1] / len, c[2] / len]);
    }
    if tris.is_empty() || !total.is_finite() || total <= 0.0 {
        return Err(IoError::NoTriangles {
            file: name.to_owned(),
            triangles: mesh.triangles.len(),
        });
    }
    let mut points = vec![[0.0; 3]; n];
    let mut point_normals = vec![[0.0; 3]; n];
    for_each_chunk_pair(
        &mut points,
        &mut point_normals,
        SAMPLE_CHUNK,
        |start, ps, ns| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_word_pos(WORDS_PER_POINT * start as u128);
            for (p, normal) in ps.iter_mut().zip(ns) {
                let u = rng.random::<f64>() * total;
                let k = cum.partition_point(|&c| c <= u).min(tris.len() - 1);
                let [a, b, c] = mesh.triangles[tris[k]].map(|i| mesh.vertices[i as usize]);
                let s = rng.random::<f64>().sqrt();
                let r2 = rng.random::<f64>();
                let (wa, wb, wc) = (1.0 - s, s * (1.0 - r2), s * r2);
                *p = [
                    wa * a[0] + wb * b[0] + wc * c[0],
                    wa * a[1] + wb * b[1] + wc * c[1],
                    wa * a[2] + wb * b[2] + wc * c[2],
                ];
                *normal = normals[k];
            }
        },
    );
    Ok((
        ReferenceModel {
            points,
            normals: point_normals,
        },
        SamplingReport {
            triangles: mesh.triangles.len(),
            degenerate: mesh.triangles.len() - tris.len(),
            area: total,
        },
    ))
}

/// A reference model from a point cloud that has normals: normals are normalised; a zero or
/// non-finite normal is an error naming the point.
pub fn reference_from_cloud(cloud: PointCloud, name: &str) -> Result<ReferenceModel, IoError> {
    let Some(normals) = cloud.normals else {
        return Err(IoError::MissingProperty {
            file: name.to_owned(),
            element: "the point cloud".into(),
            property: "nx".into(),
            note: " (a reference point cloud needs normals nx ny nz; or give a mesh)".into(),
        });
    };
    if cloud.points.is_empty() {
        return Err(IoError::Empty {
            file: name.to_owned(),
            what: "the reference point cloud".into(),
        });
    }
    let mut unit = Vec::with_capacity(normals.len());
    for (i, n) in normals.iter().enumerate() {
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        if !len.is_finite() {
            return Err(IoError::non_finite(
                name,
                Location::item("point", i),
                "normal",
            ));
        }
        if len < 1e-12 {
            return Err(IoError::invalid(
                name,
                Location::item("point", i),
                "normal has zero length",
            ));
        }
        unit.push([n[0] / len, n[1] / len, n[2] / len]);
    }
    Ok(ReferenceModel {
        points: cloud.points,
        normals: unit,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two triangles of areas 1 and 3 in the planes z = 0 and x = 5.
    fn two_triangles() -> Mesh {
        Mesh {
            vertices: vec![
                [0.0, 0.0, 0.0],
                [2.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [5.0, 0.0, 0.0],
                [5.0, 0.0, 2.0],
                [5.0, 3.0, 0.0],
                // a degenerate (collinear) triangle
                [0.0, 0.0, 0.0],
                [1.0, 1.0, 1.0],
                [2.0, 2.0, 2.0],
            ],
            triangles: vec![[0, 1, 2], [3, 5, 4], [6, 7, 8]],
        }
    }

    #[test]
    fn area_weighted_and_on_the_surface() {
        let (model, rep) = sample_mesh(&two_triangles(), 40_000, 7, "m").unwrap();
        assert_eq!(rep.degenerate, 1);
        assert!((rep.area - 4.0).abs() < 1e-12);
        let big = |n: &[f64; 3]| *n == [1.0, 0.0, 0.0];
        let on_big = model.normals.iter().filter(|n| big(n)).count();
        // Binomial(40000, 3/4): sd = 86.6; 5 sd.
        assert!((on_big as f64 - 30_000.0).abs() < 433.0, "{on_big}");
        for (p, n) in model.points.iter().zip(&model.normals) {
            if big(n) {
                // (0,3,0) × (0,0,2) = (6,0,0) → +x
                assert!((p[0] - 5.0).abs() < 1e-12);
                assert!(p[1] >= 0.0 && p[2] >= 0.0 && p[1] / 3.0 + p[2] / 2.0 <= 1.0 + 1e-12);
            } else {
                assert_eq!(p[2], 0.0);
                assert_eq!(*n, [0.0, 0.0, 1.0]);
                assert!(p[0] >= 0.0 && p[1] >= 0.0 && p[0] / 2.0 + p[1] <= 1.0 + 1e-12);
            }
        }
        // Uniform inside a triangle: the mean of the small one's points is its centroid (2/3, 1/3).
        let small: Vec<_> = (model.points.iter().zip(&model.normals))
            .filter(|(_, n)| !big(n))
            .map(|(p, _)| p)
            .collect();
        let mx = small.iter().map(|p| p[0]).sum::<f64>() / small.len() as f64;
        let my = small.iter().map(|p| p[1]).sum::<f64>() / small.len() as f64;
        assert!(
            (mx - 2.0 / 3.0).abs() < 0.02 && (my - 1.0 / 3.0).abs() < 0.01,
            "{mx} {my}"
        );
    }

    /// The chunked sampler against one pass of one generator, as the sampler was first written.
    #[test]
    fn chunks_draw_what_one_pass_draws() {
        let mesh = two_triangles();
        let n = 3 * SAMPLE_CHUNK + 17;
        let (model, report) = sample_mesh(&mesh, n, 11, "m").unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let total = report.area;
        let cum = [mesh_area(&mesh, 0), total];
        for i in 0..n {
            let u = rng.random::<f64>() * total;
            let k = cum.partition_point(|&c| c <= u).min(1);
            let [a, b, c] = mesh.triangles[k].map(|i| mesh.vertices[i as usize]);
            let s = rng.random::<f64>().sqrt();
            let r2 = rng.random::<f64>();
            let (wa, wb, wc) = (1.0 - s, s * (1.0 - r2), s * r2);
            let want = [
                wa * a[0] + wb * b[0] + wc * c[0],
                wa * a[1] + wb * b[1] + wc * c[1],
                wa * a[2] + wb * b[2] + wc * c[2],
            ];
            assert_eq!(model.points[i], want, "point {i}");
            if i == 0 {
                assert_eq!(rng.get_word_pos(), WORDS_PER_POINT, "words of one point");
            }
        }
    }

    fn mesh_area(mesh: &Mesh, t: usize) -> f64 {
        let c = mesh.triangle_cross(t);
        0.5 * (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt()
    }

    #[test]
    fn seeded() {
        let a = sample_mesh(&two_triangles(), 100, 1, "m").unwrap().0;
        let b = sample_mesh(&two_triangles(), 100, 1, "m").unwrap().0;
        let c = sample_mesh(&two_triangles(), 100, 2, "m").unwrap().0;
        assert_eq!(a.points, b.points);
        assert_ne!(a.points, c.points);
    }

    #[test]
    fn no_area_is_an_error() {
        let mut m = two_triangles();
        m.triangles = vec![[6, 7, 8], [0, 0, 1]];
        let msg = sample_mesh(&m, 10, 1, "flat.stl").unwrap_err().to_string();
        assert_eq!(
            msg,
            "flat.stl: the mesh has no triangles of non-zero area (2 triangles read)"
        );
    }

    #[test]
    fn cloud_normals_are_normalised() {
        let cloud = PointCloud {
            points: vec![[0.0; 3], [1.0; 3]],
            normals: Some(vec![[0.0, 0.0, 2.0], [3.0, 4.0, 0.0]]),
            covariances: None,
        };
        let m = reference_from_cloud(cloud.clone(), "r.ply").unwrap();
        assert_eq!(m.normals, vec![[0.0, 0.0, 1.0], [0.6, 0.8, 0.0]]);
        let mut bad = cloud;
        bad.normals.as_mut().unwrap()[1] = [0.0; 3];
        let msg = reference_from_cloud(bad, "r.ply").unwrap_err().to_string();
        assert_eq!(msg, "r.ply: point 1: normal has zero length");
    }
}
