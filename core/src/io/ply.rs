//! PLY: meshes (`vertex` + `face`), point clouds with optional normals and per-point covariances, and
//! the belief PLY that `ergoscan detect` writes (and the renderer reads back).
//!
//! Reading uses `ply-rs-bw` (the maintained fork of `ply-rs`): checked for this job, it reports errors
//! as values with the line, caps the memory it reserves from header counts, and never panicked on our
//! fuzzing (see `tests::fuzz` in this module family). ASCII, binary little endian and binary big endian
//! are read; every scalar type is accepted for every property and converted to `f64`.
//!
//! Property names (element `vertex`):
//! - position `x y z`; normal `nx ny nz`;
//! - per-point covariance, the upper triangle of the symmetric 3×3 matrix in squared length units:
//!   `cxx cxy cxz cyy cyz czz` (all six or none);
//! - belief PLY: `belief` (P(H1), the probability that the point deviates from the model) and
//!   `entropy` (nats).
//!
//! Faces: element `face` with a list property `vertex_indices` (or `vertex_index`); polygons become
//! fans of triangles.
//!
//! Writing is hand-rolled: the belief PLY is a fixed layout of eight `float` properties with a standard
//! header, which CloudCompare (scalar fields `belief`, `entropy`) and Open3D (`x y z nx ny nz`) read.

use std::io::Write;

use ply_rs_bw::parser::{ParseError, Parser, Reader};
use ply_rs_bw::ply::{Encoding, Header, Property, PropertyAccess, PropertyType};

use super::belief_rows::BeliefRows;
use super::cloud::{PointCloud, covariance_from_upper};
use super::error::{IoError, Location};
use super::mesh::{Mesh, check_indices};
use crate::detector::parallel::for_each_chunk;
use crate::detector::point_entropy;
use crate::detector::prefetch::AHEAD;

/// The vertex properties we read, by slot.
const SLOTS: [&str; 14] = [
    "x", "y", "z", "nx", "ny", "nz", "cxx", "cxy", "cxz", "cyy", "cyz", "czz", "belief", "entropy",
];
const NORMAL: [usize; 3] = [3, 4, 5];
const COV: [usize; 6] = [6, 7, 8, 9, 10, 11];
const BELIEF: usize = 12;
const ENTROPY: usize = 13;

fn slot(name: &str) -> Option<usize> {
    SLOTS.iter().position(|s| *s == name)
}

#[derive(Clone)]
struct VertexRec {
    v: [f64; SLOTS.len()],
}

fn scalar_f64(p: &Property) -> Option<f64> {
    Some(match *p {
        Property::Char(x) => x as f64,
        Property::UChar(x) => x as f64,
        Property::Short(x) => x as f64,
        Property::UShort(x) => x as f64,
        Property::Int(x) => x as f64,
        Property::UInt(x) => x as f64,
        Property::Float(x) => x as f64,
        Property::Double(x) => x,
        _ => return None,
    })
}

impl PropertyAccess for VertexRec {
    fn new() -> Self {
        VertexRec {
            v: [0.0; SLOTS.len()],
        }
    }
    fn set_property(
        &mut self,
        name: &str,
        property: Property,
    ) -> ply_rs_bw::ply::PropertyAccessResult {
        use ply_rs_bw::ply::PropertyAccessResult as R;
        match (slot(name), scalar_f64(&property)) {
            (Some(s), Some(x)) => {
                self.v[s] = x;
                R::Set
            }
            // Lists and unknown names: ignored (the header check already refused lists we need).
            _ => R::Ignored,
        }
    }
}

#[derive(Clone, Default)]
struct FaceRec {
    corners: Vec<i64>,
}

fn list_i64(p: Property) -> Option<Vec<i64>> {
    Some(match p {
        Property::ListChar(v) => v.into_iter().map(i64::from).collect(),
        Property::ListUChar(v) => v.into_iter().map(i64::from).collect(),
        Property::ListShort(v) => v.into_iter().map(i64::from).collect(),
        Property::ListUShort(v) => v.into_iter().map(i64::from).collect(),
        Property::ListInt(v) => v.into_iter().map(i64::from).collect(),
        Property::ListUInt(v) => v.into_iter().map(i64::from).collect(),
        // Float indices: only whole numbers make sense; anything else becomes -1 (out of range).
        Property::ListFloat(v) => v
            .into_iter()
            .map(|x| if x.fract() == 0.0 { x as i64 } else { -1 })
            .collect(),
        Property::ListDouble(v) => v
            .into_iter()
            .map(|x| if x.fract() == 0.0 { x as i64 } else { -1 })
            .collect(),
        _ => return None,
    })
}

impl PropertyAccess for FaceRec {
    fn new() -> Self {
        FaceRec::default()
    }
    fn set_property(
        &mut self,
        name: &str,
        property: Property,
    ) -> ply_rs_bw::ply::PropertyAccessResult {
        use ply_rs_bw::ply::PropertyAccessResult as R;
        if (name == "vertex_indices" || name == "vertex_index")
            && let Some(c) = list_i64(property)
        {
            self.corners = c;
            return R::Set;
        }
        R::Ignored
    }
}

/// An element we do not need: read (the format has no other way to skip it) and dropped.
struct Skip;
impl PropertyAccess for Skip {
    fn new() -> Self {
        Skip
    }
}

/// What a PLY file holds, as far as ergoscan cares.
struct PlyContent {
    vertices: Vec<VertexRec>,
    /// Which slots the header declares for `vertex`.
    has: [bool; SLOTS.len()],
    faces: Option<Vec<FaceRec>>,
    encoding: Encoding,
}

fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

fn header_error(name: &str, e: &ParseError) -> IoError {
    let msg = one_line(&e.to_string());
    let msg = strip_line_prefix(&msg);
    match e.line() {
        Some(l) if e.kind() == std::io::ErrorKind::UnexpectedEof => {
            IoError::truncated(name, Location::Line(l), format!("in the header: {msg}"))
        }
        Some(l) => IoError::malformed(name, Location::Line(l), msg),
        None => IoError::malformed(name, Location::File, format!("in the header: {msg}")),
    }
}

fn strip_line_prefix(msg: &str) -> String {
    // ply-rs-bw writes "Line N: ..."; we print the place in our own form.
    if let Some(rest) = msg.strip_prefix("Line ")
        && let Some((n, tail)) = rest.split_once(": ")
        && n.chars().all(|c| c.is_ascii_digit())
    {
        return tail.to_owned();
    }
    msg.to_owned()
}

fn payload_error(name: &str, element: &str, encoding: Encoding, e: &ParseError) -> IoError {
    let mut msg = strip_line_prefix(&one_line(&e.to_string()));
    // ply-rs-bw's ASCII errors quote the line twice and the grammar's expectations; say it shortly.
    if let Some(start) = msg.find("String: '")
        && let Some(len) = msg[start + 9..].find('\'')
    {
        let line = msg[start + 9..start + 9 + len].trim().to_owned();
        msg = format!(
            "cannot read `{}` as the element's numbers",
            super::stl::clip(&line)
        );
    }
    let at = match (encoding, e.line()) {
        (Encoding::Ascii, Some(l)) => Location::Line(l),
        _ => Location::File,
    };
    if e.kind() == std::io::ErrorKind::UnexpectedEof {
        // "... (expected N, got M) ..." → the counts in our words.
        if let Some(i) = msg.find("(expected ")
            && let Some((n, rest)) = msg[i + 10..].split_once(", got ")
            && let Some((m, _)) = rest.split_once(')')
        {
            return IoError::truncated(
                name,
                at,
                format!("the header announces {n} `{element}` elements, the file holds {m}"),
            );
        }
        IoError::truncated(name, at, format!("element `{element}`: {msg}"))
    } else {
        IoError::malformed(name, at, format!("element `{element}`: {msg}"))
    }
}

fn read_content(bytes: &[u8], name: &str) -> Result<PlyContent, IoError> {
    if !bytes.starts_with(b"ply") {
        return Err(IoError::malformed(
            name,
            Location::Line(1),
            "a PLY file starts with the line `ply`",
        ));
    }
    let mut reader = Reader::new(bytes);
    let header: Header = Parser::<Skip>::new()
        .read_header(&mut reader)
        .map_err(|e| header_error(name, &e))?;
    let mut has = [false; SLOTS.len()];
    let Some(vdef) = header.elements.get("vertex") else {
        return Err(IoError::Malformed {
            file: name.to_owned(),
            at: Location::File,
            message: "the header declares no `vertex` element".into(),
        });
    };
    for (pname, pdef) in &vdef.properties {
        if let Some(s) = slot(pname) {
            if matches!(pdef.data_type, PropertyType::List(..)) {
                return Err(IoError::malformed(
                    name,
                    Location::File,
                    format!("vertex property `{pname}` is a list; a number was expected"),
                ));
            }
            has[s] = true;
        }
    }
    for p in ["x", "y", "z"] {
        if !vdef.properties.contains_key(p) {
            return Err(IoError::MissingProperty {
                file: name.to_owned(),
                element: "element `vertex`".into(),
                property: p.into(),
                note: String::new(),
            });
        }
    }
    let mut vertices = None;
    let mut faces = None;
    for (ename, edef) in &header.elements {
        match ename.as_str() {
            "vertex" => {
                vertices = Some(
                    Parser::<VertexRec>::new()
                        .read_payload_for_element(&mut reader, edef, &header)
                        .map_err(|e| payload_error(name, ename, header.encoding, &e))?,
                );
            }
            "face" => {
                let face_list = edef
                    .properties
                    .iter()
                    .find(|(n, _)| n.as_str() == "vertex_indices" || n.as_str() == "vertex_index");
                match face_list {
                    Some((_, p)) if matches!(p.data_type, PropertyType::List(..)) => {}
                    _ if edef.count == 0 => {}
                    _ => {
                        return Err(IoError::MissingProperty {
                            file: name.to_owned(),
                            element: "element `face`".into(),
                            property: "vertex_indices".into(),
                            note: " (a list of vertex indices)".into(),
                        });
                    }
                }
                faces = Some(
                    Parser::<FaceRec>::new()
                        .read_payload_for_element(&mut reader, edef, &header)
                        .map_err(|e| payload_error(name, ename, header.encoding, &e))?,
                );
            }
            _ => {
                Parser::<Skip>::new()
                    .read_payload_for_element(&mut reader, edef, &header)
                    .map_err(|e| payload_error(name, ename, header.encoding, &e))?;
            }
        }
    }
    Ok(PlyContent {
        vertices: vertices.unwrap_or_default(),
        has,
        faces,
        encoding: header.encoding,
    })
}

fn positions(c: &PlyContent, name: &str) -> Result<Vec<[f64; 3]>, IoError> {
    c.vertices
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let p = [r.v[0], r.v[1], r.v[2]];
            if p.iter().all(|x| x.is_finite()) {
                Ok(p)
            } else {
                Err(IoError::non_finite(
                    name,
                    Location::item("vertex", i),
                    "coordinate",
                ))
            }
        })
        .collect()
}

/// Whether a PLY file (by its header) holds faces, so that it is a mesh rather than a point cloud.
/// Returns `false` for anything that is not a readable PLY header.
pub fn ply_has_faces(bytes: &[u8]) -> bool {
    let mut reader = Reader::new(bytes);
    Parser::<Skip>::new()
        .read_header(&mut reader)
        .map(|h| h.elements.get("face").is_some_and(|f| f.count > 0))
        .unwrap_or(false)
}

/// Reads a PLY mesh: `vertex` positions and `face` index lists.
pub fn read_ply_mesh(bytes: &[u8], name: &str) -> Result<Mesh, IoError> {
    let c = read_content(bytes, name)?;
    let vertices = positions(&c, name)?;
    let Some(faces) = &c.faces else {
        return Err(IoError::NoTriangles {
            file: name.to_owned(),
            triangles: 0,
        });
    };
    let mut triangles = Vec::with_capacity(faces.len());
    for (f, face) in faces.iter().enumerate() {
        if face.corners.len() < 3 {
            return Err(IoError::malformed(
                name,
                Location::item("face", f),
                format!(
                    "a face needs at least 3 corners, found {}",
                    face.corners.len()
                ),
            ));
        }
        let mut idx = Vec::with_capacity(face.corners.len());
        for &k in &face.corners {
            match u32::try_from(k) {
                Ok(k) if (k as usize) < vertices.len() => idx.push(k),
                _ => {
                    return Err(IoError::malformed(
                        name,
                        Location::item("face", f),
                        format!(
                            "vertex index {k} out of range (the file has {} vertices)",
                            vertices.len()
                        ),
                    ));
                }
            }
        }
        for k in 1..idx.len() - 1 {
            triangles.push([idx[0], idx[k], idx[k + 1]]);
        }
    }
    check_indices(name, vertices.len(), &triangles, "triangle")?;
    Ok(Mesh {
        vertices,
        triangles,
    })
}

/// Reads a PLY point cloud: positions, and normals / covariances where the header declares them.
pub fn read_ply_cloud(bytes: &[u8], name: &str) -> Result<PointCloud, IoError> {
    if let Some(cloud) = super::ply_records::read_binary_cloud(bytes) {
        return Ok(cloud);
    }
    read_ply_cloud_general(bytes, name)
}

/// [`read_ply_cloud`] without the fast path of [`super::ply_records`]: every PLY, every error.
pub(crate) fn read_ply_cloud_general(bytes: &[u8], name: &str) -> Result<PointCloud, IoError> {
    let c = read_content(bytes, name)?;
    let points = positions(&c, name)?;
    let normals = if NORMAL.iter().all(|&s| c.has[s]) {
        Some(
            c.vertices
                .iter()
                .map(|r| [r.v[NORMAL[0]], r.v[NORMAL[1]], r.v[NORMAL[2]]])
                .collect(),
        )
    } else {
        None
    };
    let ncov = COV.iter().filter(|&&s| c.has[s]).count();
    let covariances = match ncov {
        0 => None,
        6 => {
            let mut out = Vec::with_capacity(points.len());
            for (i, r) in c.vertices.iter().enumerate() {
                let upper = COV.map(|s| r.v[s]);
                out.push(covariance_from_upper(
                    upper,
                    name,
                    Location::item("vertex", i),
                )?);
            }
            Some(out)
        }
        _ => {
            let missing = COV
                .iter()
                .find(|&&s| !c.has[s])
                .map_or("cxx", |&s| SLOTS[s]);
            return Err(IoError::MissingProperty {
                file: name.to_owned(),
                element: "element `vertex`".into(),
                property: missing.into(),
                note: " (a per-point covariance needs all six of cxx cxy cxz cyy cyz czz)".into(),
            });
        }
    };
    let _ = c.encoding;
    Ok(PointCloud {
        points,
        normals,
        covariances,
    })
}

/// How a PLY payload is encoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PlyEncoding {
    /// Text, one element per line.
    Ascii,
    /// Binary, little endian (the default: compact, and what most tools write).
    #[default]
    BinaryLittleEndian,
    /// Binary, big endian.
    BinaryBigEndian,
}

impl PlyEncoding {
    fn header_name(self) -> &'static str {
        match self {
            PlyEncoding::Ascii => "ascii",
            PlyEncoding::BinaryLittleEndian => "binary_little_endian",
            PlyEncoding::BinaryBigEndian => "binary_big_endian",
        }
    }
}

/// Fills a block of rows' values (see [`Columns::fill`]).
type FillRows<'a> = dyn Fn(usize, &mut [f64]) + Sync + 'a;

/// Columns of `f32` or `f64` written as one PLY `vertex` element.
struct Columns<'a> {
    names: Vec<&'a str>,
    double: bool,
    rows: usize,
    /// Fills `values` with the rows from `first` on, one after another, a value per name each
    /// (`values` holds a whole number of rows). A block at a time, not a row: a writer whose rows
    /// are gathered from elsewhere (the reference index's tree order) keeps many reads in flight.
    fill: Box<FillRows<'a>>,
}

/// Rows filled at a time by [`Columns::fill`].
const FILL_ROWS: usize = 2048;

impl Columns<'_> {
    /// Calls `each(values)` for every row of `rows` in order, filled [`FILL_ROWS`] at a time.
    fn for_each_row(&self, rows: std::ops::Range<usize>, mut each: impl FnMut(&[f64])) {
        let width = self.names.len();
        let mut values = vec![0.0; FILL_ROWS.min(rows.len()) * width];
        for first in rows.clone().step_by(FILL_ROWS) {
            let n = FILL_ROWS.min(rows.end - first);
            let block = &mut values[..n * width];
            (self.fill)(first, block);
            block.chunks_exact(width.max(1)).for_each(&mut each);
        }
    }
}

fn write_vertex_ply(cols: &Columns, encoding: PlyEncoding, comments: &[&str]) -> Vec<u8> {
    let mut bytes = Vec::new();
    stream_vertex_ply(cols, encoding, comments, &mut bytes)
        .expect("writing into a Vec<u8> does not fail");
    bytes
}

/// Rows encoded at a time by [`stream_vertex_ply`]: 2 MB of eight `float`s, so the buffer stays in
/// the cache and the file is never held whole.
const STREAM_ROWS: usize = 1 << 16;

/// The vertex PLY into `w`: the header, then the rows in blocks of [`STREAM_ROWS`], each encoded
/// into one reused buffer (binary blocks in parallel) and written before the next.
fn stream_vertex_ply(
    cols: &Columns,
    encoding: PlyEncoding,
    comments: &[&str],
    w: &mut dyn Write,
) -> std::io::Result<()> {
    let ty = if cols.double { "double" } else { "float" };
    let mut head = format!("ply\nformat {} 1.0\n", encoding.header_name());
    for c in comments {
        head.push_str(&format!("comment {}\n", one_line(c)));
    }
    head.push_str(&format!("element vertex {}\n", cols.rows));
    for n in &cols.names {
        head.push_str(&format!("property {ty} {n}\n"));
    }
    head.push_str("end_header\n");
    w.write_all(head.as_bytes())?;
    let mut block = Vec::new();
    for first in (0..cols.rows).step_by(STREAM_ROWS) {
        let rows = first..(first + STREAM_ROWS).min(cols.rows);
        block.clear();
        if encoding == PlyEncoding::Ascii {
            write_ascii_rows(cols, rows, &mut block);
        } else {
            write_binary_rows(
                cols,
                rows,
                encoding == PlyEncoding::BinaryLittleEndian,
                &mut block,
            );
        }
        w.write_all(&block)?;
    }
    Ok(())
}

fn write_ascii_rows(cols: &Columns, rows: std::ops::Range<usize>, bytes: &mut Vec<u8>) {
    cols.for_each_row(rows, |values| {
        for (c, &x) in values.iter().enumerate() {
            if c > 0 {
                bytes.push(b' ');
            }
            let s = if cols.double {
                format!("{x}")
            } else {
                format!("{}", x as f32)
            };
            bytes.extend_from_slice(s.as_bytes());
        }
        bytes.push(b'\n');
    });
}

/// The binary records of `rows`, filled in parallel blocks of rows (the same bytes on any thread
/// count).
fn write_binary_rows(
    cols: &Columns,
    rows: std::ops::Range<usize>,
    little: bool,
    bytes: &mut Vec<u8>,
) {
    let width = if cols.double { 8 } else { 4 };
    let row = (cols.names.len() * width).max(1);
    let start = bytes.len();
    bytes.resize(start + rows.len() * row, 0);
    const ROWS: usize = 8192;
    for_each_chunk(&mut bytes[start..], ROWS * row, |first, block| {
        let first_row = rows.start + first / row;
        let last_row = first_row + block.len() / row;
        let mut records = block.chunks_exact_mut(row);
        cols.for_each_row(first_row..last_row, |values| {
            let rec = records.next().expect("a record per row");
            for (field, &x) in rec.chunks_exact_mut(width).zip(values) {
                match (cols.double, little) {
                    (false, true) => field.copy_from_slice(&(x as f32).to_le_bytes()),
                    (false, false) => field.copy_from_slice(&(x as f32).to_be_bytes()),
                    (true, true) => field.copy_from_slice(&x.to_le_bytes()),
                    (true, false) => field.copy_from_slice(&x.to_be_bytes()),
                }
            }
        });
    });
}

/// The reference points with their beliefs, as the detector leaves them (and as the renderer reads
/// them back).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BeliefCloud {
    pub points: Vec<[f64; 3]>,
    /// Unit normals.
    pub normals: Vec<[f64; 3]>,
    /// P(H1) per point, in [0, 1].
    pub beliefs: Vec<f64>,
    /// Entropy per point in nats.
    pub entropies: Vec<f64>,
}

/// Writes a belief PLY: `float` properties `x y z nx ny nz belief entropy`, one vertex per reference
/// point. All four slices must have the same length (else this panics: a programming error, not bad
/// input).
pub fn write_belief_ply(cloud: &BeliefCloud, encoding: PlyEncoding) -> Vec<u8> {
    write_belief_ply_with_change(cloud, None, encoding)
}

/// [`write_belief_ply`], with one more `float` property, `change`, where `change` is given: the
/// signed change of each reference point along its normal in model units (positive outward,
/// negative inward; 0 where no scan reached), as the detector's support mode estimates it
/// ([`crate::detector::Detector::change`], issue 13). `change` must have one value per point
/// (else this panics, as [`write_belief_ply`]).
pub fn write_belief_ply_with_change(
    cloud: &BeliefCloud,
    change: Option<&[f64]>,
    encoding: PlyEncoding,
) -> Vec<u8> {
    let mut bytes = Vec::new();
    write_belief_ply_into(&mut bytes, cloud, change, encoding)
        .expect("writing into a Vec<u8> does not fail");
    bytes
}

/// [`write_belief_ply_with_change`] streamed into `w` (a file: the records go out in blocks of
/// 65,536 rows, so the file is never held in memory); the same bytes. Fails only as `w` does.
pub fn write_belief_ply_into<R: BeliefRows + ?Sized>(
    w: &mut dyn Write,
    rows: &R,
    change: Option<&[f64]>,
    encoding: PlyEncoding,
) -> std::io::Result<()> {
    let n = rows.len();
    assert!(
        change.is_none_or(|c| c.len() == n),
        "write_belief_ply: columns of different lengths"
    );
    let mut names = vec!["x", "y", "z", "nx", "ny", "nz", "belief", "entropy"];
    let mut comments = vec![
        "ergoscan beliefs: belief = P(H1), probability that the point deviates from the model",
        "entropy in nats",
    ];
    if change.is_some() {
        names.push("change");
        comments.push(
            "change: signed offset along the normal in model units (+ outward, - inward, 0 unseen)",
        );
    }
    let width = names.len();
    let cols = Columns {
        names,
        double: false,
        rows: n,
        fill: Box::new(move |first, values| {
            for (j, v) in values.chunks_exact_mut(width).enumerate() {
                let r = first + j;
                rows.prefetch(r + AHEAD);
                let (p, nrm) = rows.surface(r);
                v[..3].copy_from_slice(&p);
                v[3..6].copy_from_slice(&nrm);
                v[6] = rows.belief(r);
                v[7] = rows.entropy(r);
                if let Some(ch) = change {
                    v[8] = ch[r];
                }
            }
        }),
    };
    stream_vertex_ply(&cols, encoding, &comments, w)
}

/// Reads a belief PLY (as [`write_belief_ply`] writes it, or any PLY with `x y z nx ny nz belief`;
/// `entropy` is recomputed when absent). Beliefs outside [0, 1] are an error.
pub fn read_belief_ply(bytes: &[u8], name: &str) -> Result<BeliefCloud, IoError> {
    let c = read_content(bytes, name)?;
    let points = positions(&c, name)?;
    for (s, what) in [(NORMAL[0], "nx"), (NORMAL[1], "ny"), (NORMAL[2], "nz")]
        .into_iter()
        .chain([(BELIEF, "belief")])
    {
        if !c.has[s] {
            return Err(IoError::MissingProperty {
                file: name.to_owned(),
                element: "element `vertex`".into(),
                property: what.into(),
                note: String::new(),
            });
        }
    }
    let mut out = BeliefCloud {
        points,
        ..Default::default()
    };
    for (i, r) in c.vertices.iter().enumerate() {
        let n = [r.v[NORMAL[0]], r.v[NORMAL[1]], r.v[NORMAL[2]]];
        if !n.iter().all(|x| x.is_finite()) {
            return Err(IoError::non_finite(
                name,
                Location::item("vertex", i),
                "normal",
            ));
        }
        let b = r.v[BELIEF];
        if !(0.0..=1.0).contains(&b) {
            return Err(IoError::invalid(
                name,
                Location::item("vertex", i),
                format!("belief {b} is outside [0, 1]"),
            ));
        }
        let h = if c.has[ENTROPY] && r.v[ENTROPY].is_finite() {
            r.v[ENTROPY]
        } else {
            point_entropy(b)
        };
        out.normals.push(n);
        out.beliefs.push(b);
        out.entropies.push(h);
    }
    Ok(out)
}

/// Writes a point cloud as PLY: `x y z`, then `nx ny nz` and `cxx cxy cxz cyy cyz czz` when given
/// (upper triangle of each covariance), all `double` (or all `float` with `single`). Used for the
/// bundled example and the tests.
pub fn write_cloud_ply(cloud: &PointCloud, encoding: PlyEncoding, single: bool) -> Vec<u8> {
    let mut names = vec!["x", "y", "z"];
    if cloud.normals.is_some() {
        names.extend(["nx", "ny", "nz"]);
    }
    if cloud.covariances.is_some() {
        names.extend(["cxx", "cxy", "cxz", "cyy", "cyz", "czz"]);
    }
    let width = names.len();
    let cols = Columns {
        names,
        double: !single,
        rows: cloud.points.len(),
        fill: Box::new(move |first, values| {
            for (j, v) in values.chunks_exact_mut(width).enumerate() {
                let r = first + j;
                v[..3].copy_from_slice(&cloud.points[r]);
                let mut c = 3;
                if let Some(n) = &cloud.normals {
                    v[c..c + 3].copy_from_slice(&n[r]);
                    c += 3;
                }
                if let Some(cov) = &cloud.covariances {
                    let m = &cov[r];
                    let upper = [m[0][0], m[0][1], m[0][2], m[1][1], m[1][2], m[2][2]];
                    v[c..c + 6].copy_from_slice(&upper);
                }
            }
        }),
    };
    write_vertex_ply(&cols, encoding, &["written by ergoscan"])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cloud() -> PointCloud {
        PointCloud {
            points: vec![[0.0, 1.0, 2.0], [-3.5, 4.25, 1e-3], [7.0, 8.0, 9.0]],
            normals: Some(vec![[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]),
            covariances: Some(vec![
                [[2.0, 0.5, 0.0], [0.5, 1.0, 0.0], [0.0, 0.0, 3.0]],
                [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
                [[4.0, 0.0, 1.0], [0.0, 4.0, 0.0], [1.0, 0.0, 4.0]],
            ]),
        }
    }

    #[test]
    fn cloud_round_trips_in_every_encoding() {
        for enc in [
            PlyEncoding::Ascii,
            PlyEncoding::BinaryLittleEndian,
            PlyEncoding::BinaryBigEndian,
        ] {
            let bytes = write_cloud_ply(&cloud(), enc, false);
            let back = read_ply_cloud(&bytes, "c.ply").unwrap();
            assert_eq!(back, cloud(), "{enc:?}");
        }
    }

    #[test]
    fn a_belief_ply_of_several_blocks_streams_the_same_bytes_and_reads_back() {
        // Three blocks of rows and a partial one: every row lands at its place.
        let n = 2 * STREAM_ROWS + 1234;
        let f = |i: usize, k: usize| ((i * 7 + k * 13) % 1000) as f64 / 8.0;
        let b = BeliefCloud {
            points: (0..n).map(|i| [f(i, 0), f(i, 1), -f(i, 2)]).collect(),
            normals: (0..n)
                .map(|i| [0.0, (i % 2) as f64, 1.0 - (i % 2) as f64])
                .collect(),
            beliefs: (0..n).map(|i| (i % 257) as f64 / 256.0).collect(),
            entropies: (0..n)
                .map(|i| point_entropy((i % 257) as f64 / 256.0))
                .collect(),
        };
        let change: Vec<f64> = (0..n).map(|i| (i as f64) * 1e-3).collect();
        for enc in [
            PlyEncoding::Ascii,
            PlyEncoding::BinaryLittleEndian,
            PlyEncoding::BinaryBigEndian,
        ] {
            let whole = write_belief_ply_with_change(&b, Some(&change), enc);
            let back = read_belief_ply(&whole, "b.ply").unwrap();
            assert_eq!(back.points.len(), n);
            for i in [0, STREAM_ROWS - 1, STREAM_ROWS, 2 * STREAM_ROWS + 7, n - 1] {
                assert_eq!(
                    back.points[i],
                    b.points[i].map(|v| v as f32 as f64),
                    "{enc:?} {i}"
                );
                assert_eq!(back.beliefs[i], b.beliefs[i] as f32 as f64, "{enc:?} {i}");
            }
        }
        // Every record of the little-endian file, streamed into a writer, byte for byte against
        // its nine floats encoded here: no row lost, doubled or moved at a block's edge.
        let mut le = Vec::new();
        write_belief_ply_into(&mut le, &b, Some(&change), PlyEncoding::BinaryLittleEndian).unwrap();
        let want: Vec<u8> = (0..n)
            .flat_map(|r| {
                let p = b.points[r];
                let q = b.normals[r];
                [
                    p[0],
                    p[1],
                    p[2],
                    q[0],
                    q[1],
                    q[2],
                    b.beliefs[r],
                    b.entropies[r],
                    change[r],
                ]
            })
            .flat_map(|v| (v as f32).to_le_bytes())
            .collect();
        assert_eq!(&le[le.len() - want.len()..], &want[..]);
        assert!(le[..le.len() - want.len()].ends_with(b"end_header\n"));
    }

    #[test]
    fn belief_ply_round_trips() {
        let b = BeliefCloud {
            points: vec![[0.5, 1.5, -2.0], [1.0, 2.0, 3.0]],
            normals: vec![[0.0, 0.0, 1.0], [0.0, -1.0, 0.0]],
            beliefs: vec![0.25, 0.999],
            entropies: vec![point_entropy(0.25), point_entropy(0.999)],
        };
        for enc in [PlyEncoding::Ascii, PlyEncoding::BinaryLittleEndian] {
            let bytes = write_belief_ply(&b, enc);
            let text = String::from_utf8_lossy(&bytes).to_string();
            assert!(text.contains("property float belief\nproperty float entropy\nend_header\n"));
            let back = read_belief_ply(&bytes, "b.ply").unwrap();
            assert_eq!(back.points, b.points);
            assert_eq!(back.normals, b.normals);
            for i in 0..2 {
                assert!((back.beliefs[i] - b.beliefs[i]).abs() < 1e-6);
                assert!((back.entropies[i] - b.entropies[i]).abs() < 1e-6);
            }
        }
        assert!((point_entropy(0.5) - std::f64::consts::LN_2).abs() < 1e-15);
    }

    #[test]
    fn belief_ply_with_change_reads_back() {
        let b = BeliefCloud {
            points: vec![[0.5, 1.5, -2.0], [1.0, 2.0, 3.0]],
            normals: vec![[0.0, 0.0, 1.0], [0.0, -1.0, 0.0]],
            beliefs: vec![0.25, 0.999],
            entropies: vec![point_entropy(0.25), point_entropy(0.999)],
        };
        let bytes = write_belief_ply_with_change(&b, Some(&[0.0125, -0.5]), PlyEncoding::Ascii);
        let text = String::from_utf8(bytes.clone()).unwrap();
        assert!(text.contains("property float entropy\nproperty float change\nend_header\n"));
        let rows: Vec<&str> = text.split("end_header\n").nth(1).unwrap().lines().collect();
        assert!(rows[0].ends_with(" 0.0125"), "{}", rows[0]);
        assert!(rows[1].ends_with(" -0.5"), "{}", rows[1]);
        // A belief reader takes it as a belief PLY.
        let back = read_belief_ply(&bytes, "b.ply").unwrap();
        assert_eq!(back.beliefs.len(), 2);
        assert!((back.beliefs[1] - 0.999).abs() < 1e-6);
    }

    #[test]
    fn mesh_with_polygon_and_extra_elements() {
        let text = "ply\nformat ascii 1.0\ncomment hi\nelement vertex 4\nproperty float x\n\
                    property float y\nproperty float z\nproperty uchar red\nelement face 1\n\
                    property list uchar int vertex_indices\nelement edge 1\nproperty int a\n\
                    property int b\nend_header\n0 0 0 1\n1 0 0 1\n1 1 0 1\n0 1 0 1\n4 0 1 2 3\n0 1\n";
        let m = read_ply_mesh(text.as_bytes(), "m.ply").unwrap();
        assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        assert!(ply_has_faces(text.as_bytes()));
    }

    #[test]
    fn errors_name_file_and_place() {
        let text = "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n\
                    property float z\nelement face 1\nproperty list uchar int vertex_indices\n\
                    end_header\n0 0 0\n1 0 0\n3 0 1 5\n";
        let msg = read_ply_mesh(text.as_bytes(), "m.ply")
            .unwrap_err()
            .to_string();
        assert_eq!(
            msg,
            "m.ply: face 0: vertex index 5 out of range (the file has 2 vertices)"
        );
        let text = "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n\
                    end_header\n0 0\n";
        let err = read_ply_cloud(text.as_bytes(), "p.ply").unwrap_err();
        assert_eq!(
            err.to_string(),
            "p.ply: element `vertex` has no property `z`"
        );
        let text = "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n\
                    property float z\nend_header\n0 0 0\n1 nan 0\n";
        let msg = read_ply_cloud(text.as_bytes(), "p.ply")
            .unwrap_err()
            .to_string();
        assert_eq!(
            msg,
            "p.ply: line 9: element `vertex`: cannot read `1 nan 0` as the element's numbers"
        );
        let mut c = cloud();
        c.points[1][2] = f64::NAN;
        let bytes = write_cloud_ply(&c, PlyEncoding::BinaryBigEndian, false);
        let msg = read_ply_cloud(&bytes, "p.ply").unwrap_err().to_string();
        assert_eq!(
            msg,
            "p.ply: vertex 1: coordinate is not finite (NaN or infinity)"
        );
        let mut bytes = write_cloud_ply(&cloud(), PlyEncoding::BinaryLittleEndian, false);
        bytes.truncate(bytes.len() - 5);
        let err = read_ply_cloud(&bytes, "t.ply").unwrap_err();
        assert!(matches!(err, IoError::Truncated { .. }), "{err}");
        assert!(err.to_string().starts_with("t.ply: "), "{err}");
    }

    #[test]
    fn non_spd_per_point_covariance_is_refused() {
        let mut c = cloud();
        c.covariances.as_mut().unwrap()[1] = [[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let bytes = write_cloud_ply(&c, PlyEncoding::Ascii, false);
        let msg = read_ply_cloud(&bytes, "c.ply").unwrap_err().to_string();
        assert!(
            msg.starts_with("c.ply: vertex 1: covariance is not symmetric positive definite"),
            "{msg}"
        );
    }
}
