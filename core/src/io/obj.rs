//! Wavefront OBJ reader (geometry only), hand-rolled.
//!
//! Why not `tobj` (4.0, checked): its `LoadError` says only `FaceParseError` or `PositionParseError`,
//! never which line, and a user with a 200 MB export needs the line. We need only `v` and `f`.
//!
//! Read: `v x y z [w | r g b]` and `f a b c ...` with `a`, `a/t`, `a//n` or `a/t/n` corners, 1-based or
//! negative (relative) indices; a polygon becomes a fan of triangles. Ignored: every other record
//! (`vt`, `vn`, `g`, `o`, `s`, `usemtl`, `mtllib`, `l`, `p`, comments), as OBJ viewers do.

use super::error::{IoError, Location};
use super::mesh::Mesh;
use super::stl::clip;

/// Reads an OBJ file's vertices and faces.
pub fn read_obj(bytes: &[u8], name: &str) -> Result<Mesh, IoError> {
    let mut vertices: Vec<[f64; 3]> = Vec::new();
    let mut triangles = Vec::new();
    // Faces may name vertices defined further down; checked at the end, with the face's line.
    let mut pending: Vec<(usize, usize)> = Vec::new(); // (line, first triangle of that line)
    let mut corners: Vec<u32> = Vec::new();
    for (i, raw) in bytes.split(|&b| b == b'\n').enumerate() {
        let line_no = i + 1;
        let Ok(line) = std::str::from_utf8(raw) else {
            return Err(IoError::malformed(
                name,
                Location::Line(line_no),
                "not UTF-8 text (is this really an OBJ file?)",
            ));
        };
        let line = line.split('#').next().unwrap_or("");
        let mut words = line.split_ascii_whitespace();
        match words.next() {
            Some("v") => {
                let mut p = [0.0f64; 3];
                for c in &mut p {
                    let w = words.next().ok_or_else(|| {
                        IoError::malformed(
                            name,
                            Location::Line(line_no),
                            "a `v` record needs three coordinates",
                        )
                    })?;
                    *c = w.parse().map_err(|_| {
                        IoError::malformed(
                            name,
                            Location::Line(line_no),
                            format!("expected a number (vertex coordinate), found `{}`", clip(w)),
                        )
                    })?;
                    if !c.is_finite() {
                        return Err(IoError::non_finite(
                            name,
                            Location::Line(line_no),
                            "vertex coordinate",
                        ));
                    }
                }
                vertices.push(p);
            }
            Some("f") => {
                corners.clear();
                for w in words {
                    let idx = w.split('/').next().unwrap_or("");
                    let k: i64 = idx.parse().map_err(|_| {
                        IoError::malformed(
                            name,
                            Location::Line(line_no),
                            format!("expected a vertex index, found `{}`", clip(w)),
                        )
                    })?;
                    let resolved = if k > 0 {
                        k - 1
                    } else if k < 0 {
                        vertices.len() as i64 + k
                    } else {
                        -1
                    };
                    if resolved < 0 || resolved > u32::MAX as i64 {
                        return Err(IoError::malformed(
                            name,
                            Location::Line(line_no),
                            format!("vertex index {k} out of range"),
                        ));
                    }
                    corners.push(resolved as u32);
                }
                if corners.len() < 3 {
                    return Err(IoError::malformed(
                        name,
                        Location::Line(line_no),
                        format!("a face needs at least 3 corners, found {}", corners.len()),
                    ));
                }
                pending.push((line_no, triangles.len()));
                for k in 1..corners.len() - 1 {
                    triangles.push([corners[0], corners[k], corners[k + 1]]);
                }
            }
            _ => {}
        }
    }
    for (n, &(line_no, first)) in pending.iter().enumerate() {
        let end = pending.get(n + 1).map_or(triangles.len(), |p| p.1);
        for tri in &triangles[first..end] {
            if let Some(&bad) = tri.iter().find(|&&i| i as usize >= vertices.len()) {
                return Err(IoError::malformed(
                    name,
                    Location::Line(line_no),
                    format!(
                        "vertex index {} out of range (the file has {} vertices)",
                        bad as u64 + 1,
                        vertices.len()
                    ),
                ));
            }
        }
    }
    Ok(Mesh {
        vertices,
        triangles,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_quads_slashes_and_negative_indices() {
        let text = "# a square\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0 1.0\nvn 0 0 1\n\
                    f 1//1 2//1 3//1 4//1\nf -4/1 -3 -2\n";
        let mesh = read_obj(text.as_bytes(), "q.obj").unwrap();
        assert_eq!(mesh.vertices.len(), 4);
        assert_eq!(mesh.triangles, vec![[0, 1, 2], [0, 2, 3], [0, 1, 2]]);
        assert!((mesh.area() - 1.5).abs() < 1e-12);
    }

    #[test]
    fn errors_name_the_line() {
        let msg = read_obj(b"v 0 0 0\nv 1 0 0\nf 1 2 7\n", "e.obj")
            .unwrap_err()
            .to_string();
        assert_eq!(
            msg,
            "e.obj: line 3: vertex index 7 out of range (the file has 2 vertices)"
        );
        let msg = read_obj(b"v 0 0\n", "e.obj").unwrap_err().to_string();
        assert_eq!(msg, "e.obj: line 1: a `v` record needs three coordinates");
        let msg = read_obj(b"v 0 0 inf\n", "e.obj").unwrap_err().to_string();
        assert!(
            msg.contains("line 1") && msg.contains("not finite"),
            "{msg}"
        );
        let msg = read_obj(b"v 0 0 0\nf 1 0 1\n", "e.obj")
            .unwrap_err()
            .to_string();
        assert!(msg.contains("line 2") && msg.contains("index 0"), "{msg}");
    }
}
