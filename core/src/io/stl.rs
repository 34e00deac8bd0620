//! STL reader, binary and ASCII, hand-rolled.
//!
//! Why not `stl_io` (0.11, checked): it decides "ASCII" when the first line starts with `solid `, and
//! many CAD exporters (SolidWorks among them) write binary files whose 80-byte header starts with
//! `solid`, which it then fails to read; it rejects a bare `solid` line without a name; and its errors
//! name neither the line nor the triangle. The format is small enough to read here with exact places
//! in every error.
//!
//! Binary or ASCII: a file whose length is exactly `84 + 50 · count` (the count stored at byte 80) is
//! binary whatever its header says; otherwise a file that starts with `solid` is ASCII; anything else is
//! read as binary (and a short one is reported as truncated).
//!
//! Normals: the stored facet normal is ignored. The face normal is taken from the winding,
//! `(b − a) × (c − a)` (counter-clockwise seen from outside, as the STL specification requires), which
//! is what CAD exporters get right; the stored normal is often zero or stale after an edit.

use super::error::{IoError, Location};
use super::mesh::Mesh;

/// Reads a binary or ASCII STL file.
pub fn read_stl(bytes: &[u8], name: &str) -> Result<Mesh, IoError> {
    if let Some(count) = binary_count(bytes)
        && (bytes.len() as u64) == 84 + 50 * count as u64
    {
        return read_binary(bytes, name);
    }
    if starts_with_solid(bytes) {
        return read_ascii(bytes, name);
    }
    read_binary(bytes, name)
}

fn binary_count(bytes: &[u8]) -> Option<u32> {
    let c = bytes.get(80..84)?;
    Some(u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
}

fn starts_with_solid(bytes: &[u8]) -> bool {
    let start = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    let i = start
        .iter()
        .position(|b| !b.is_ascii_whitespace())
        .unwrap_or(start.len());
    start[i..]
        .get(..5)
        .is_some_and(|w| w.eq_ignore_ascii_case(b"solid"))
}

fn read_binary(bytes: &[u8], name: &str) -> Result<Mesh, IoError> {
    let Some(count) = binary_count(bytes) else {
        return Err(IoError::truncated(
            name,
            Location::File,
            format!(
                "{} bytes, shorter than the 84-byte binary STL header, and no ASCII `solid` line",
                bytes.len()
            ),
        ));
    };
    let count = count as usize;
    let needed = 84u64 + 50 * count as u64;
    if (bytes.len() as u64) < needed {
        return Err(IoError::truncated(
            name,
            Location::Byte(bytes.len() as u64),
            format!(
                "the header announces {count} triangles ({needed} bytes), the file has {} bytes \
                 (triangle {} is incomplete)",
                bytes.len(),
                (bytes.len().saturating_sub(84)) / 50
            ),
        ));
    }
    let mut vertices = Vec::with_capacity(3 * count);
    let mut triangles = Vec::with_capacity(count);
    for t in 0..count {
        let rec = &bytes[84 + 50 * t..84 + 50 * (t + 1)];
        let f = |k: usize| {
            let o = 12 + 4 * k;
            f32::from_le_bytes([rec[o], rec[o + 1], rec[o + 2], rec[o + 3]]) as f64
        };
        let base = vertices.len() as u32;
        for v in 0..3 {
            let p = [f(3 * v), f(3 * v + 1), f(3 * v + 2)];
            if !p.iter().all(|x| x.is_finite()) {
                return Err(IoError::non_finite(
                    name,
                    Location::item("triangle", t),
                    format!("vertex {v} coordinate"),
                ));
            }
            vertices.push(p);
        }
        triangles.push([base, base + 1, base + 2]);
    }
    Ok(Mesh {
        vertices,
        triangles,
    })
}

/// Whitespace-separated tokens with their 1-based line numbers.
struct Tokens<'a> {
    text: &'a str,
    pos: usize,
    line: usize,
}

impl<'a> Tokens<'a> {
    fn next(&mut self) -> Option<(&'a str, usize)> {
        let bytes = self.text.as_bytes();
        while self.pos < bytes.len() && bytes[self.pos].is_ascii_whitespace() {
            if bytes[self.pos] == b'\n' {
                self.line += 1;
            }
            self.pos += 1;
        }
        if self.pos >= bytes.len() {
            return None;
        }
        let start = self.pos;
        while self.pos < bytes.len() && !bytes[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
        Some((&self.text[start..self.pos], self.line))
    }

    /// Skips the rest of the current line (the solid's name).
    fn skip_line(&mut self) {
        let bytes = self.text.as_bytes();
        while self.pos < bytes.len() && bytes[self.pos] != b'\n' {
            self.pos += 1;
        }
    }
}

fn read_ascii(bytes: &[u8], name: &str) -> Result<Mesh, IoError> {
    let text = match std::str::from_utf8(bytes) {
        Ok(t) => t,
        Err(e) => {
            let line = 1 + bytes[..e.valid_up_to()]
                .iter()
                .filter(|&&b| b == b'\n')
                .count();
            return Err(IoError::malformed(
                name,
                Location::Line(line),
                "ASCII STL with bytes that are not text (or a binary STL whose size does not match \
                 its triangle count)",
            ));
        }
    };
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut parser = AsciiStl {
        tok: Tokens {
            text,
            pos: 0,
            line: 1,
        },
        name,
        last_line: 1,
        mesh: Mesh {
            vertices: Vec::new(),
            triangles: Vec::new(),
        },
    };
    parser.solids()?;
    Ok(parser.mesh)
}

/// The ASCII STL grammar, read token by token: `solid`, facets, `endsolid`, once or more.
struct AsciiStl<'a> {
    tok: Tokens<'a>,
    name: &'a str,
    /// The line of the last token read (where the file ended, if it ends early).
    last_line: usize,
    mesh: Mesh,
}

impl AsciiStl<'_> {
    fn eof(&self, expected: &str) -> IoError {
        IoError::truncated(
            self.name,
            Location::Line(self.last_line),
            format!("the file ends where `{expected}` was expected"),
        )
    }

    fn unexpected(&self, line: usize, expected: &str, found: &str) -> IoError {
        IoError::malformed(
            self.name,
            Location::Line(line),
            format!("expected {expected}, found `{}`", clip(found)),
        )
    }

    /// The next token, which must be `word` (any case).
    fn expect(&mut self, word: &str) -> Result<(), IoError> {
        match self.tok.next() {
            Some((w, l)) if w.eq_ignore_ascii_case(word) => {
                self.last_line = l;
                Ok(())
            }
            Some((w, l)) => Err(self.unexpected(l, &format!("`{word}`"), w)),
            None => Err(self.eof(word)),
        }
    }

    /// The next token as a finite number.
    fn number(&mut self, what: &str) -> Result<f64, IoError> {
        let (w, l) = self.tok.next().ok_or_else(|| self.eof(what))?;
        self.last_line = l;
        let x: f64 = w
            .parse()
            .map_err(|_| self.unexpected(l, &format!("a number ({what})"), w))?;
        if !x.is_finite() {
            return Err(IoError::non_finite(self.name, Location::Line(l), what));
        }
        Ok(x)
    }

    /// One or more `solid ... endsolid` blocks, to the end of the file.
    fn solids(&mut self) -> Result<(), IoError> {
        let mut solids = 0;
        loop {
            match self.tok.next() {
                None if solids > 0 => return Ok(()),
                None => return Err(self.eof("solid")),
                Some((w, l)) if w.eq_ignore_ascii_case("solid") => {
                    self.last_line = l;
                    // (the rest of the line is the solid's name)
                    self.tok.skip_line();
                }
                Some((w, l)) => return Err(self.unexpected(l, "`solid`", w)),
            }
            solids += 1;
            self.facets()?;
        }
    }

    /// Facets up to and including the solid's `endsolid` line.
    fn facets(&mut self) -> Result<(), IoError> {
        loop {
            match self.tok.next() {
                None => return Err(self.eof("endsolid")),
                Some((w, l)) if w.eq_ignore_ascii_case("endsolid") => {
                    self.last_line = l;
                    self.tok.skip_line();
                    return Ok(());
                }
                Some((w, l)) if w.eq_ignore_ascii_case("facet") => {
                    self.last_line = l;
                    self.facet(l)?;
                }
                Some((w, l)) => return Err(self.unexpected(l, "`facet` or `endsolid`", w)),
            }
        }
    }

    /// A facet after its `facet` word (on line `facet_line`): its normal, its loop of vertices
    /// (a polygon becomes a fan of triangles) and `endfacet`.
    fn facet(&mut self, facet_line: usize) -> Result<(), IoError> {
        self.expect("normal")?;
        for _ in 0..3 {
            // Read and checked for syntax, not used: normals come from the winding.
            let (w, l) = self.tok.next().ok_or_else(|| self.eof("normal"))?;
            self.last_line = l;
            if w.parse::<f64>().is_err() {
                return Err(self.unexpected(l, "a number (facet normal)", w));
            }
        }
        self.expect("outer")?;
        self.expect("loop")?;
        let first = self.mesh.vertices.len();
        loop {
            match self.tok.next() {
                Some((w, l)) if w.eq_ignore_ascii_case("vertex") => {
                    self.last_line = l;
                    let x = self.number("vertex coordinate")?;
                    let y = self.number("vertex coordinate")?;
                    let z = self.number("vertex coordinate")?;
                    self.mesh.vertices.push([x, y, z]);
                }
                Some((w, l)) if w.eq_ignore_ascii_case("endloop") => {
                    self.last_line = l;
                    break;
                }
                Some((w, l)) => return Err(self.unexpected(l, "`vertex` or `endloop`", w)),
                None => return Err(self.eof("endloop")),
            }
        }
        let n = self.mesh.vertices.len() - first;
        if n < 3 {
            return Err(IoError::malformed(
                self.name,
                Location::Line(facet_line),
                format!("facet with {n} vertices (a triangle needs 3)"),
            ));
        }
        let first = u32::try_from(first).map_err(|_| too_big(self.name))?;
        let n = u32::try_from(n).map_err(|_| too_big(self.name))?;
        for k in 1..n - 1 {
            self.mesh.triangles.push([first, first + k, first + k + 1]);
        }
        self.expect("endfacet")
    }
}

/// Writes a binary STL (`f32` coordinates; the stored normal is the unit winding normal, zero for a
/// degenerate triangle). Used for the bundled example and the tests.
pub fn write_binary_stl(mesh: &Mesh, header: &str) -> Vec<u8> {
    let mut out = vec![b' '; 80];
    let h = header.as_bytes();
    out[..h.len().min(80)].copy_from_slice(&h[..h.len().min(80)]);
    if out.starts_with(b"solid") {
        out[0] = b'S'; // keep readers that sniff for ASCII on the right path
    }
    out.extend_from_slice(&(mesh.triangles.len() as u32).to_le_bytes());
    for (t, tri) in mesh.triangles.iter().enumerate() {
        let c = mesh.triangle_cross(t);
        let len = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
        let n = if len > 0.0 {
            c.map(|x| x / len)
        } else {
            [0.0; 3]
        };
        for x in n {
            out.extend_from_slice(&(x as f32).to_le_bytes());
        }
        for &v in tri {
            for x in mesh.vertices[v as usize] {
                out.extend_from_slice(&(x as f32).to_le_bytes());
            }
        }
        out.extend_from_slice(&[0, 0]);
    }
    out
}

fn too_big(name: &str) -> IoError {
    IoError::Unsupported {
        file: name.to_owned(),
        at: Location::File,
        message: "more than 4 billion vertices".into(),
    }
}

/// A token as shown in an error: at most 40 characters.
pub(crate) fn clip(w: &str) -> String {
    if w.chars().count() <= 40 {
        w.to_owned()
    } else {
        format!("{}…", w.chars().take(40).collect::<String>())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn binary_stl(header: &[u8; 80], tris: &[[[f32; 3]; 3]]) -> Vec<u8> {
        let mut out = header.to_vec();
        out.extend_from_slice(&(tris.len() as u32).to_le_bytes());
        for t in tris {
            out.extend_from_slice(&[0u8; 12]); // normal: ignored
            for v in t {
                for c in v {
                    out.extend_from_slice(&c.to_le_bytes());
                }
            }
            out.extend_from_slice(&[0, 0]);
        }
        out
    }

    const TRI: [[f32; 3]; 3] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];

    #[test]
    fn binary_whose_header_starts_with_solid_is_binary() {
        let mut header = [b' '; 80];
        header[..11].copy_from_slice(b"solid  part");
        let bytes = binary_stl(&header, &[TRI, TRI]);
        let mesh = read_stl(&bytes, "a.stl").unwrap();
        assert_eq!(mesh.triangles.len(), 2);
        assert_eq!(mesh.vertices[1], [1.0, 0.0, 0.0]);
        assert_eq!(mesh.triangle_cross(0), [0.0, 0.0, 1.0]);
    }

    #[test]
    fn ascii_with_bare_solid_and_polygon_facet() {
        let text = "solid\n facet normal 0 0 0\n  outer loop\n   vertex 0 0 0\n   vertex 2 0 0\n   \
                    vertex 2 2 0\n   vertex 0 2 0\n  endloop\n endfacet\nendsolid\n";
        let mesh = read_stl(text.as_bytes(), "a.stl").unwrap();
        assert_eq!(mesh.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        assert!((mesh.area() - 4.0).abs() < 1e-12);
    }

    #[test]
    fn truncated_binary_names_the_triangle() {
        let bytes = binary_stl(&[0; 80], &[TRI, TRI, TRI]);
        let err = read_stl(&bytes[..84 + 50 + 20], "t.stl").unwrap_err();
        let msg = err.to_string();
        assert!(matches!(err, IoError::Truncated { .. }), "{msg}");
        assert!(msg.starts_with("t.stl: "), "{msg}");
        assert!(
            msg.contains("3 triangles") && msg.contains("triangle 1"),
            "{msg}"
        );
    }

    #[test]
    fn ascii_errors_name_the_line() {
        let text = "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 oops 0\n";
        let msg = read_stl(text.as_bytes(), "b.stl").unwrap_err().to_string();
        assert_eq!(
            msg,
            "b.stl: line 5: expected a number (vertex coordinate), found `oops`"
        );
        let text = "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 1 0\n";
        let msg = read_stl(text.as_bytes(), "b.stl").unwrap_err().to_string();
        assert!(msg.starts_with("b.stl: line 5: file is truncated"), "{msg}");
        let text = "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 nan\n";
        let msg = read_stl(text.as_bytes(), "b.stl").unwrap_err().to_string();
        assert!(
            msg.contains("line 4") && msg.contains("not finite"),
            "{msg}"
        );
    }

    #[test]
    fn ascii_syntax_errors_name_the_line_and_what_was_expected() {
        let facet = "facet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\n";
        let cases: [(String, &str); 9] = [
            (format!("solid x\n{facet}endsolid x\nmesh y\n"), "b.stl: line 10: expected `solid`, found `mesh`"),
            (format!("solid x\n{facet}"), "b.stl: line 8: file is truncated: the file ends where `endsolid` was expected"),
            ("solid x\nfacet vertex 0 0 1\n".into(), "b.stl: line 2: expected `normal`, found `vertex`"),
            ("solid x\nfacet normal 0 z 1\n".into(), "b.stl: line 2: expected a number (facet normal), found `z`"),
            ("solid x\nfacet normal 0 0\n".into(), "b.stl: line 2: file is truncated: the file ends where `normal` was expected"),
            ("solid x\nfacet normal 0 0 1\nouter ring\n".into(), "b.stl: line 3: expected `loop`, found `ring`"),
            ("solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nendloop\nendfacet\nendsolid\n".into(), "b.stl: line 2: facet with 2 vertices (a triangle needs 3)"),
            ("solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\ncorner 1 0 0\n".into(), "b.stl: line 5: expected `vertex` or `endloop`, found `corner`"),
            (format!("solid x\n{facet}triangle\n"), "b.stl: line 9: expected `facet` or `endsolid`, found `triangle`"),
        ];
        for (text, expected) in cases {
            let msg = read_stl(text.as_bytes(), "b.stl").unwrap_err().to_string();
            assert_eq!(msg, expected, "{text:?}");
        }
        // two solids, each named, one facet each
        let text = format!("solid a\n{facet}endsolid a\nsolid b\n{facet}endsolid b\n");
        let mesh = read_stl(text.as_bytes(), "b.stl").unwrap();
        assert_eq!((mesh.vertices.len(), mesh.triangles.len()), (6, 2));
    }

    #[test]
    fn binary_nan_is_an_error() {
        let mut t = TRI;
        t[2][1] = f32::INFINITY;
        let bytes = binary_stl(&[0; 80], &[TRI, t]);
        let msg = read_stl(&bytes, "n.stl").unwrap_err().to_string();
        assert_eq!(
            msg,
            "n.stl: triangle 1: vertex 2 coordinate is not finite (NaN or infinity)"
        );
    }

    #[test]
    fn writer_round_trips() {
        let bytes = binary_stl(&[0; 80], &[TRI, TRI]);
        let mesh = read_stl(&bytes, "a.stl").unwrap();
        let again = read_stl(&write_binary_stl(&mesh, "solid x"), "b.stl").unwrap();
        assert_eq!(mesh, again);
    }

    #[test]
    fn short_file_is_truncated() {
        let msg = read_stl(b"abc", "s.stl").unwrap_err().to_string();
        assert!(msg.contains("truncated"), "{msg}");
    }
}
