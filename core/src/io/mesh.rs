//! The triangle mesh every mesh reader produces, and the choice of reader from a file's name and bytes.

use super::error::{IoError, Location};
use super::{obj, ply, stl};

/// A triangle mesh: vertex positions and triangles as indices into them.
///
/// Orientation: a triangle `[a, b, c]` faces the side from which `a → b → c` runs counter-clockwise
/// (right-hand rule, `n = (b − a) × (c − a)`). That is the convention of STL, OBJ and PLY alike, and of
/// every CAD exporter we know; the normal field that STL also stores is ignored (see [`stl`]).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Mesh {
    pub vertices: Vec<[f64; 3]>,
    pub triangles: Vec<[u32; 3]>,
}

impl Mesh {
    /// The unnormalised normal `(b − a) × (c − a)` of triangle `t` (its length is twice the area).
    pub fn triangle_cross(&self, t: usize) -> [f64; 3] {
        let [a, b, c] = self.triangles[t].map(|i| self.vertices[i as usize]);
        let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
        [
            u[1] * v[2] - u[2] * v[1],
            u[2] * v[0] - u[0] * v[2],
            u[0] * v[1] - u[1] * v[0],
        ]
    }

    /// Whether triangle `t` has zero area (up to rounding): repeated or collinear corners.
    ///
    /// The test is relative to the triangle's size: `|(b − a) × (c − a)| ≤ 1e-12 · max edge²`, so it
    /// does not depend on the unit of length.
    pub fn is_degenerate(&self, t: usize) -> bool {
        let [a, b, c] = self.triangles[t].map(|i| self.vertices[i as usize]);
        let d2 = |p: [f64; 3], q: [f64; 3]| {
            (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)
        };
        let longest = d2(a, b).max(d2(b, c)).max(d2(c, a));
        let n = self.triangle_cross(t);
        let cross = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        // Degenerate unless clearly larger; a NaN compares as unordered, so it is degenerate too.
        cross.partial_cmp(&(1e-12 * longest)) != Some(std::cmp::Ordering::Greater)
    }

    /// Total area of the non-degenerate triangles.
    pub fn area(&self) -> f64 {
        (0..self.triangles.len())
            .filter(|&t| !self.is_degenerate(t))
            .map(|t| {
                let n = self.triangle_cross(t);
                0.5 * (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt()
            })
            .sum()
    }
}

/// The mesh file formats we read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MeshFormat {
    /// STL, binary or ASCII (told apart from the bytes).
    Stl,
    /// Wavefront OBJ (`v` and `f` records).
    Obj,
    /// PLY with a `vertex` and a `face` element (ASCII, binary little or big endian).
    Ply,
}

impl MeshFormat {
    /// The format a file name's extension names (case-insensitive), if any.
    pub fn from_name(name: &str) -> Option<Self> {
        let ext = name.rsplit_once('.')?.1.to_ascii_lowercase();
        match ext.as_str() {
            "stl" => Some(MeshFormat::Stl),
            "obj" => Some(MeshFormat::Obj),
            "ply" => Some(MeshFormat::Ply),
            _ => None,
        }
    }

    /// The format from the name, else from the first bytes (`ply` magic; else STL, which has none).
    pub fn detect(name: &str, bytes: &[u8]) -> Result<Self, IoError> {
        if let Some(f) = Self::from_name(name) {
            return Ok(f);
        }
        if bytes.starts_with(b"ply") {
            return Ok(MeshFormat::Ply);
        }
        let text_start = String::from_utf8_lossy(&bytes[..bytes.len().min(256)]).to_string();
        if text_start
            .lines()
            .any(|l| l.trim_start().starts_with("v ") || l.trim_start().starts_with("f "))
        {
            return Ok(MeshFormat::Obj);
        }
        if bytes.len() >= 84 {
            return Ok(MeshFormat::Stl);
        }
        Err(IoError::UnknownFormat {
            file: name.to_owned(),
            message: "expected a mesh file ending in .stl, .obj or .ply".into(),
        })
    }
}

/// Reads a mesh in the given format. `name` is the file's display name, used in errors.
///
/// Non-finite vertex coordinates and triangle indices out of range are errors; degenerate triangles
/// are kept here (the sampler skips them) so that counts match the file.
pub fn read_mesh(bytes: &[u8], name: &str, format: MeshFormat) -> Result<Mesh, IoError> {
    let mesh = match format {
        MeshFormat::Stl => stl::read_stl(bytes, name)?,
        MeshFormat::Obj => obj::read_obj(bytes, name)?,
        MeshFormat::Ply => ply::read_ply_mesh(bytes, name)?,
    };
    if mesh.triangles.is_empty() {
        return Err(IoError::NoTriangles {
            file: name.to_owned(),
            triangles: 0,
        });
    }
    Ok(mesh)
}

/// Checks that a triangle list only names existing vertices (used by the OBJ and PLY readers).
pub(crate) fn check_indices(
    name: &str,
    vertices: usize,
    triangles: &[[u32; 3]],
    kind: &str,
) -> Result<(), IoError> {
    for (t, tri) in triangles.iter().enumerate() {
        for &i in tri {
            if i as usize >= vertices {
                return Err(IoError::malformed(
                    name,
                    Location::item(kind, t),
                    format!("vertex index {i} out of range (the file has {vertices} vertices)"),
                ));
            }
        }
    }
    Ok(())
}
