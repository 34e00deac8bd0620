//! PCD (the Point Cloud Library's format) reader, hand-rolled: `DATA ascii`, `binary` and
//! `binary_compressed` (LZF).
//!
//! Why not `pcd-rs` (0.13, checked): on a `binary_compressed` file whose stated uncompressed size is
//! smaller than `POINTS ×` the record size it indexes past its buffer and panics, it allocates whatever
//! sizes the file states before checking them, and its dynamic reader needs `regex` and `itertools`
//! for a header of ten lines. Here every size is checked against the bytes that are there.
//!
//! Fields read: `x y z`; normals `normal_x normal_y normal_z` (PCL's names; `nx ny nz` also accepted);
//! per-point covariance `cxx cxy cxz cyy cyz czz` (our names, as in PLY). Other fields, fields with
//! `COUNT` > 1 and padding `_` are skipped. `VIEWPOINT` is ignored, as PCL itself does when it loads
//! points: coordinates are taken as stored. Binary data is little endian (what PCL writes).

use super::cloud::{PointCloud, covariance_from_upper};
use super::error::{IoError, Location};
use super::stl::clip;

#[derive(Debug, Clone, Copy, PartialEq)]
enum Kind {
    I,
    U,
    F,
}

#[derive(Debug, Clone)]
struct Field {
    name: String,
    size: usize,
    kind: Kind,
    count: usize,
    /// Byte offset inside a row-major record.
    offset: usize,
}

impl Field {
    fn width(&self) -> usize {
        self.size * self.count
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Data {
    Ascii,
    Binary,
    Compressed,
}

struct Header {
    fields: Vec<Field>,
    points: usize,
    data: Data,
    /// Byte offset of the data section.
    start: usize,
    /// Lines in the header (the first data line of an ASCII file is `lines + 1`).
    lines: usize,
}

/// The header's lines as read, before their values are checked together.
#[derive(Default)]
struct HeaderLines {
    names: Option<Vec<String>>,
    sizes: Option<Vec<usize>>,
    types: Option<Vec<Kind>>,
    counts: Option<Vec<usize>>,
    width: Option<usize>,
    height: Option<usize>,
    points: Option<usize>,
}

fn header(bytes: &[u8], name: &str) -> Result<Header, IoError> {
    let (lines, data, start, line_no) = header_lines(bytes, name)?;
    let fields = fields(&lines, name)?;
    let points = point_count(&lines, name)?;
    Ok(Header {
        fields,
        points,
        data,
        start,
        lines: line_no,
    })
}

/// Reads the header up to and including its `DATA` line: the lines, the data's encoding, the byte
/// offset of the data and the number of header lines.
fn header_lines(bytes: &[u8], name: &str) -> Result<(HeaderLines, Data, usize, usize), IoError> {
    let mut h = HeaderLines::default();
    let mut pos = 0;
    let mut line_no = 0;
    loop {
        if pos >= bytes.len() {
            return Err(IoError::truncated(
                name,
                Location::Line(line_no.max(1)),
                "the header ends before its `DATA` line",
            ));
        }
        let end = bytes[pos..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(bytes.len(), |i| pos + i);
        line_no += 1;
        let raw = &bytes[pos..end];
        pos = (end + 1).min(bytes.len());
        let at = Location::Line(line_no);
        let line = std::str::from_utf8(raw)
            .map_err(|_| IoError::malformed(name, at.clone(), "header line is not text"))?
            .trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let mut words = line.split_ascii_whitespace();
        let key = words.next().unwrap_or("");
        let rest: Vec<&str> = words.collect();
        let uints = |what: &str| whole_numbers(&rest, what, name, &at);
        let one = |what: &str| -> Result<usize, IoError> {
            let v = uints(what)?;
            if v.len() != 1 {
                return Err(IoError::malformed(
                    name,
                    at.clone(),
                    format!("{what} takes one number"),
                ));
            }
            Ok(v[0])
        };
        match key.to_ascii_uppercase().as_str() {
            "VERSION" | "VIEWPOINT" => {}
            "FIELDS" => h.names = Some(rest.iter().map(|s| s.to_string()).collect()),
            "SIZE" => h.sizes = Some(uints("SIZE")?),
            "COUNT" => h.counts = Some(uints("COUNT")?),
            "TYPE" => h.types = Some(kinds(&rest, name, &at)?),
            "WIDTH" => h.width = Some(one("WIDTH")?),
            "HEIGHT" => h.height = Some(one("HEIGHT")?),
            "POINTS" => h.points = Some(one("POINTS")?),
            "DATA" => return Ok((h, encoding(&rest, name, at)?, pos, line_no)),
            _ => {
                return Err(IoError::malformed(
                    name,
                    at,
                    format!("unknown header line `{}`", clip(key)),
                ));
            }
        }
    }
}

/// The words of a `SIZE`, `COUNT`, `WIDTH`, `HEIGHT` or `POINTS` line as whole numbers.
fn whole_numbers(
    words: &[&str],
    what: &str,
    name: &str,
    at: &Location,
) -> Result<Vec<usize>, IoError> {
    words
        .iter()
        .map(|w| {
            w.parse::<usize>().map_err(|_| {
                IoError::malformed(
                    name,
                    at.clone(),
                    format!("{what}: expected a whole number, found `{}`", clip(w)),
                )
            })
        })
        .collect()
}

/// The words of the `TYPE` line.
fn kinds(words: &[&str], name: &str, at: &Location) -> Result<Vec<Kind>, IoError> {
    words
        .iter()
        .map(|w| match *w {
            "I" | "i" => Ok(Kind::I),
            "U" | "u" => Ok(Kind::U),
            "F" | "f" => Ok(Kind::F),
            _ => Err(IoError::malformed(
                name,
                at.clone(),
                format!("TYPE: expected I, U or F, found `{}`", clip(w)),
            )),
        })
        .collect()
}

/// The word of the `DATA` line.
fn encoding(words: &[&str], name: &str, at: Location) -> Result<Data, IoError> {
    match words.first().map(|s| s.to_ascii_lowercase()).as_deref() {
        Some("ascii") => Ok(Data::Ascii),
        Some("binary") => Ok(Data::Binary),
        Some("binary_compressed") => Ok(Data::Compressed),
        _ => Err(IoError::malformed(
            name,
            at,
            "DATA must be ascii, binary or binary_compressed",
        )),
    }
}

/// The fields from `FIELDS`, `SIZE`, `TYPE` and `COUNT` (1 each when absent), which must agree in
/// number, with their offsets in a record.
fn fields(h: &HeaderLines, name: &str) -> Result<Vec<Field>, IoError> {
    let missing = |line: &str| {
        IoError::malformed(
            name,
            Location::File,
            format!("the header has no {line} line"),
        )
    };
    let names = h.names.as_ref().ok_or_else(|| missing("FIELDS"))?;
    let n = names.len();
    let sizes = h.sizes.as_ref().ok_or_else(|| missing("SIZE"))?;
    let types = h.types.as_ref().ok_or_else(|| missing("TYPE"))?;
    let counts = h.counts.clone().unwrap_or_else(|| vec![1; n]);
    if sizes.len() != n || types.len() != n || counts.len() != n {
        return Err(IoError::malformed(
            name,
            Location::File,
            format!(
                "FIELDS names {n} fields but SIZE has {}, TYPE {}, COUNT {}",
                sizes.len(),
                types.len(),
                counts.len()
            ),
        ));
    }
    let mut fields = Vec::with_capacity(n);
    let mut offset = 0usize;
    for i in 0..n {
        let ok = match types[i] {
            Kind::F => matches!(sizes[i], 4 | 8),
            _ => matches!(sizes[i], 1 | 2 | 4 | 8),
        };
        if !ok {
            return Err(IoError::malformed(
                name,
                Location::File,
                format!(
                    "field `{}`: SIZE {} is not valid for TYPE {:?}",
                    names[i], sizes[i], types[i]
                ),
            ));
        }
        if counts[i] == 0 || counts[i] > 1 << 20 {
            return Err(IoError::malformed(
                name,
                Location::File,
                format!("field `{}`: COUNT {} out of range", names[i], counts[i]),
            ));
        }
        let f = Field {
            name: names[i].clone(),
            size: sizes[i],
            kind: types[i],
            count: counts[i],
            offset,
        };
        offset += f.width();
        fields.push(f);
    }
    Ok(fields)
}

/// The number of points: `POINTS`, or `WIDTH × HEIGHT` (`HEIGHT` 1 when absent); both must agree
/// where both are given.
fn point_count(h: &HeaderLines, name: &str) -> Result<usize, IoError> {
    let wh =
        match h.width {
            Some(w) => Some(w.checked_mul(h.height.unwrap_or(1)).ok_or_else(|| {
                IoError::malformed(name, Location::File, "WIDTH × HEIGHT overflows")
            })?),
            None => None,
        };
    match (h.points, wh) {
        (Some(p), Some(wh)) if p != wh => Err(IoError::malformed(
            name,
            Location::File,
            format!("POINTS {p} differs from WIDTH × HEIGHT = {wh}"),
        )),
        (Some(p), _) => Ok(p),
        (None, Some(wh)) => Ok(wh),
        (None, None) => Err(IoError::malformed(
            name,
            Location::File,
            "the header gives neither POINTS nor WIDTH",
        )),
    }
}

fn value(bytes: &[u8], kind: Kind) -> f64 {
    let a = |n: usize| -> [u8; 8] {
        let mut b = [0u8; 8];
        b[..n].copy_from_slice(&bytes[..n]);
        b
    };
    match (kind, bytes.len()) {
        (Kind::F, 4) => f32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]) as f64,
        (Kind::F, _) => f64::from_le_bytes(a(8)),
        (Kind::I, 1) => bytes[0] as i8 as f64,
        (Kind::I, 2) => i16::from_le_bytes([bytes[0], bytes[1]]) as f64,
        (Kind::I, 4) => i32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]) as f64,
        (Kind::I, _) => i64::from_le_bytes(a(8)) as f64,
        (Kind::U, 1) => bytes[0] as f64,
        (Kind::U, 2) => u16::from_le_bytes([bytes[0], bytes[1]]) as f64,
        (Kind::U, 4) => u32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]) as f64,
        (Kind::U, _) => u64::from_le_bytes(a(8)) as f64,
    }
}

/// Which field (index) holds each of the values we want, if any.
struct Wanted {
    xyz: [usize; 3],
    normal: Option<[usize; 3]>,
    cov: Option<[usize; 6]>,
}

fn wanted(h: &Header, name: &str) -> Result<Wanted, IoError> {
    let find = |n: &str| {
        h.fields
            .iter()
            .position(|f| f.name == n && f.count == 1 && f.name != "_")
    };
    let mut xyz = [0; 3];
    for (k, n) in ["x", "y", "z"].iter().enumerate() {
        xyz[k] = find(n).ok_or_else(|| IoError::MissingProperty {
            file: name.to_owned(),
            element: "FIELDS".into(),
            property: (*n).into(),
            note: String::new(),
        })?;
    }
    let normal = match (
        find("normal_x").or_else(|| find("nx")),
        find("normal_y").or_else(|| find("ny")),
        find("normal_z").or_else(|| find("nz")),
    ) {
        (Some(a), Some(b), Some(c)) => Some([a, b, c]),
        _ => None,
    };
    let cn = ["cxx", "cxy", "cxz", "cyy", "cyz", "czz"];
    let found: Vec<Option<usize>> = cn.iter().map(|n| find(n)).collect();
    let cov = if found.iter().all(|f| f.is_none()) {
        None
    } else if let Some(k) = found.iter().position(|f| f.is_none()) {
        return Err(IoError::MissingProperty {
            file: name.to_owned(),
            element: "FIELDS".into(),
            property: cn[k].into(),
            note: " (a per-point covariance needs all six of cxx cxy cxz cyy cyz czz)".into(),
        });
    } else {
        let mut c = [0; 6];
        for (k, f) in found.iter().enumerate() {
            c[k] = f.unwrap_or(0);
        }
        Some(c)
    };
    Ok(Wanted { xyz, normal, cov })
}

/// Reads a PCD point cloud.
pub fn read_pcd(bytes: &[u8], name: &str) -> Result<PointCloud, IoError> {
    let h = header(bytes, name)?;
    let w = wanted(&h, name)?;
    let record: usize = h.fields.iter().map(Field::width).sum();
    let needed = h.points.checked_mul(record).ok_or_else(|| {
        IoError::malformed(name, Location::File, "POINTS × record size overflows")
    })?;
    let rows = match h.data {
        Data::Ascii => ascii_rows(&h, &bytes[h.start..], name)?,
        Data::Binary => binary_rows(&h, bytes, record, needed, name)?,
        Data::Compressed => compressed_rows(&h, bytes, record, needed, name)?,
    };
    cloud(&rows, &w, name)
}

/// Per point, the first value of every field (by field index), from ASCII data: one point a line
/// (blank lines skipped), every value of every field present and a number.
fn ascii_rows(h: &Header, data: &[u8], name: &str) -> Result<Vec<Vec<f64>>, IoError> {
    let text = std::str::from_utf8(data)
        .map_err(|_| IoError::malformed(name, Location::File, "ASCII data is not text"))?;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let mut rows = Vec::with_capacity(h.points.min(1 << 20));
    for p in 0..h.points {
        let Some((li, line)) = lines.next() else {
            return Err(IoError::truncated(
                name,
                Location::item("point", p),
                format!("POINTS says {}, the file has {p}", h.points),
            ));
        };
        let at = Location::Line(h.lines + li + 1);
        let mut words = line.split_ascii_whitespace();
        let mut row = vec![0.0; h.fields.len()];
        for (fi, f) in h.fields.iter().enumerate() {
            for c in 0..f.count {
                let word = words.next().ok_or_else(|| {
                    IoError::malformed(
                        name,
                        at.clone(),
                        format!("expected {} values per point", record_values(h)),
                    )
                })?;
                let x: f64 = word.parse().map_err(|_| {
                    IoError::malformed(
                        name,
                        at.clone(),
                        format!(
                            "field `{}`: expected a number, found `{}`",
                            f.name,
                            clip(word)
                        ),
                    )
                })?;
                if c == 0 {
                    row[fi] = x;
                }
            }
        }
        rows.push(row);
    }
    Ok(rows)
}

/// The rows of binary data: `record` bytes a point, `needed` bytes in all.
fn binary_rows(
    h: &Header,
    bytes: &[u8],
    record: usize,
    needed: usize,
    name: &str,
) -> Result<Vec<Vec<f64>>, IoError> {
    let data = &bytes[h.start..];
    if data.len() < needed {
        return Err(IoError::truncated(
            name,
            Location::Byte(bytes.len() as u64),
            format!(
                "POINTS {} × {record} bytes needs {needed} bytes of data, the file has {} \
                 (point {} is incomplete)",
                h.points,
                data.len(),
                data.len() / record.max(1)
            ),
        ));
    }
    Ok((0..h.points)
        .map(|p| {
            let rec = &data[p * record..(p + 1) * record];
            h.fields
                .iter()
                .map(|f| value(&rec[f.offset..f.offset + f.size], f.kind))
                .collect()
        })
        .collect())
}

/// The rows of `binary_compressed` data: the two sizes, then one LZF block holding the fields
/// column by column (all of field 0, then all of field 1, ...).
fn compressed_rows(
    h: &Header,
    bytes: &[u8],
    record: usize,
    needed: usize,
    name: &str,
) -> Result<Vec<Vec<f64>>, IoError> {
    let data = &bytes[h.start..];
    if data.len() < 8 {
        return Err(IoError::truncated(
            name,
            Location::Byte(bytes.len() as u64),
            "binary_compressed data needs its two 4-byte sizes",
        ));
    }
    let compressed = u32::from_le_bytes([data[0], data[1], data[2], data[3]]) as usize;
    let uncompressed = u32::from_le_bytes([data[4], data[5], data[6], data[7]]) as usize;
    if uncompressed != needed {
        return Err(IoError::malformed(
            name,
            Location::Byte(h.start as u64 + 4),
            format!(
                "uncompressed size {uncompressed} differs from POINTS {} × {record} bytes",
                h.points
            ),
        ));
    }
    if data.len() - 8 < compressed {
        return Err(IoError::truncated(
            name,
            Location::Byte(bytes.len() as u64),
            format!(
                "the compressed block has {compressed} bytes, the file has {} after the sizes",
                data.len() - 8
            ),
        ));
    }
    let raw = lzf_decompress(&data[8..8 + compressed], uncompressed)
        .map_err(|m| IoError::malformed(name, Location::Byte(h.start as u64 + 8), m))?;
    let mut col_start = Vec::with_capacity(h.fields.len());
    let mut off = 0;
    for f in &h.fields {
        col_start.push(off);
        off += f.width() * h.points;
    }
    Ok((0..h.points)
        .map(|p| {
            h.fields
                .iter()
                .enumerate()
                .map(|(fi, f)| {
                    let s = col_start[fi] + p * f.width();
                    value(&raw[s..s + f.size], f.kind)
                })
                .collect()
        })
        .collect())
}

/// The cloud from the rows: finite coordinates, and the normals and covariances where the file
/// has them.
fn cloud(rows: &[Vec<f64>], w: &Wanted, name: &str) -> Result<PointCloud, IoError> {
    let mut points = Vec::with_capacity(rows.len());
    for (p, r) in rows.iter().enumerate() {
        let q = w.xyz.map(|f| r[f]);
        if !q.iter().all(|x| x.is_finite()) {
            return Err(IoError::non_finite(
                name,
                Location::item("point", p),
                "coordinate",
            ));
        }
        points.push(q);
    }
    let normals = w
        .normal
        .map(|nf| rows.iter().map(|r| nf.map(|f| r[f])).collect());
    let covariances = match w.cov {
        None => None,
        Some(cf) => Some(
            rows.iter()
                .enumerate()
                .map(|(p, r)| {
                    covariance_from_upper(cf.map(|f| r[f]), name, Location::item("point", p))
                })
                .collect::<Result<Vec<_>, _>>()?,
        ),
    };
    Ok(PointCloud {
        points,
        normals,
        covariances,
    })
}

fn record_values(h: &Header) -> usize {
    h.fields.iter().map(|f| f.count).sum()
}

/// LZF decompression (the algorithm PCL uses for `binary_compressed`), into exactly `len` bytes.
///
/// The output size is capped by what LZF can expand `input` to (a 2-byte back reference yields at
/// most 264 bytes) before anything is allocated, so a lying header cannot make us allocate gigabytes.
pub(crate) fn lzf_decompress(input: &[u8], len: usize) -> Result<Vec<u8>, String> {
    if len > input.len().saturating_mul(132).saturating_add(32) {
        return Err(format!(
            "uncompressed size {len} is impossible for {} compressed bytes",
            input.len()
        ));
    }
    let mut out = Vec::with_capacity(len);
    let mut i = 0;
    while i < input.len() {
        let ctrl = input[i] as usize;
        i += 1;
        if ctrl < 32 {
            let run = ctrl + 1;
            if i + run > input.len() {
                return Err("LZF literal run past the end of the compressed block".into());
            }
            if out.len() + run > len {
                return Err("LZF data expands past the stated uncompressed size".into());
            }
            out.extend_from_slice(&input[i..i + run]);
            i += run;
        } else {
            let mut run = ctrl >> 5;
            if run == 7 {
                let Some(&extra) = input.get(i) else {
                    return Err("LZF back reference cut short".into());
                };
                run += extra as usize;
                i += 1;
            }
            run += 2;
            let Some(&low) = input.get(i) else {
                return Err("LZF back reference cut short".into());
            };
            i += 1;
            let back = ((ctrl & 0x1f) << 8) + low as usize + 1;
            if back > out.len() {
                return Err("LZF back reference before the start of the data".into());
            }
            if out.len() + run > len {
                return Err("LZF data expands past the stated uncompressed size".into());
            }
            let from = out.len() - back;
            for k in 0..run {
                let b = out[from + k];
                out.push(b);
            }
        }
    }
    if out.len() != len {
        return Err(format!(
            "LZF data expands to {} bytes, the header states {len}",
            out.len()
        ));
    }
    Ok(out)
}

/// LZF compression (simple greedy matcher with a hash of 3-byte prefixes). Used to write
/// `binary_compressed` test files; PCL reads its output.
pub fn lzf_compress(input: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(input.len() + input.len() / 32 + 8);
    let mut table = vec![usize::MAX; 1 << 14];
    let hash = |p: usize| {
        let v = (input[p] as usize) << 16 | (input[p + 1] as usize) << 8 | input[p + 2] as usize;
        (v.wrapping_mul(2654435761) >> 10) & ((1 << 14) - 1)
    };
    let mut lit_start = 0;
    let mut i = 0;
    let flush = |out: &mut Vec<u8>, from: usize, to: usize| {
        let mut s = from;
        while s < to {
            let n = (to - s).min(32);
            out.push((n - 1) as u8);
            out.extend_from_slice(&input[s..s + n]);
            s += n;
        }
    };
    while i + 2 < input.len() {
        let h = hash(i);
        let cand = table[h];
        table[h] = i;
        if cand != usize::MAX && i - cand <= 8192 && input[cand..cand + 3] == input[i..i + 3] {
            let max = (input.len() - i).min(264);
            let mut l = 3;
            while l < max && input[cand + l] == input[i + l] {
                l += 1;
            }
            flush(&mut out, lit_start, i);
            let off = i - cand - 1;
            let lenc = l - 2;
            if lenc < 7 {
                out.push(((lenc << 5) | (off >> 8)) as u8);
            } else {
                out.push(((7 << 5) | (off >> 8)) as u8);
                out.push((lenc - 7) as u8);
            }
            out.push((off & 0xff) as u8);
            i += l;
            lit_start = i;
        } else {
            i += 1;
        }
    }
    flush(&mut out, lit_start, input.len());
    out
}

/// How the data section of a written PCD is stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PcdData {
    Ascii,
    Binary,
    BinaryCompressed,
}

/// Writes a point cloud as PCD v0.7 (fields `x y z`, then `normal_x normal_y normal_z` and
/// `cxx cxy cxz cyy cyz czz` when present; all `F 8`, or all `F 4` with `single`). Used for tests
/// and examples.
pub fn write_pcd(cloud: &PointCloud, data: PcdData, single: bool) -> Vec<u8> {
    let width = if single { "4" } else { "8" };
    let put = |out: &mut Vec<u8>, x: f64| {
        if single {
            out.extend_from_slice(&(x as f32).to_le_bytes());
        } else {
            out.extend_from_slice(&x.to_le_bytes());
        }
    };
    let mut names = vec!["x", "y", "z"];
    if cloud.normals.is_some() {
        names.extend(["normal_x", "normal_y", "normal_z"]);
    }
    if cloud.covariances.is_some() {
        names.extend(["cxx", "cxy", "cxz", "cyy", "cyz", "czz"]);
    }
    let n = cloud.points.len();
    let row = |p: usize| -> Vec<f64> {
        let mut r = cloud.points[p].to_vec();
        if let Some(nn) = &cloud.normals {
            r.extend_from_slice(&nn[p]);
        }
        if let Some(c) = &cloud.covariances {
            let c = c[p];
            r.extend_from_slice(&[c[0][0], c[0][1], c[0][2], c[1][1], c[1][2], c[2][2]]);
        }
        r
    };
    let k = names.len();
    let mut out = format!(
        "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS {}\nSIZE {}\nTYPE {}\n\
         COUNT {}\nWIDTH {n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA {}\n",
        names.join(" "),
        vec![width; k].join(" "),
        vec!["F"; k].join(" "),
        vec!["1"; k].join(" "),
        match data {
            PcdData::Ascii => "ascii",
            PcdData::Binary => "binary",
            PcdData::BinaryCompressed => "binary_compressed",
        }
    )
    .into_bytes();
    match data {
        PcdData::Ascii => {
            for p in 0..n {
                let line: Vec<String> = row(p)
                    .iter()
                    .map(|&x| {
                        if single {
                            format!("{}", x as f32)
                        } else {
                            format!("{x}")
                        }
                    })
                    .collect();
                out.extend_from_slice(line.join(" ").as_bytes());
                out.push(b'\n');
            }
        }
        PcdData::Binary => {
            for p in 0..n {
                for x in row(p) {
                    put(&mut out, x);
                }
            }
        }
        PcdData::BinaryCompressed => {
            let rows: Vec<Vec<f64>> = (0..n).map(row).collect();
            let mut raw = Vec::with_capacity(n * k * 8);
            for f in 0..k {
                for r in &rows {
                    put(&mut raw, r[f]);
                }
            }
            let c = lzf_compress(&raw);
            out.extend_from_slice(&(c.len() as u32).to_le_bytes());
            out.extend_from_slice(&(raw.len() as u32).to_le_bytes());
            out.extend_from_slice(&c);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cloud() -> PointCloud {
        PointCloud {
            points: (0..50)
                .map(|i| [i as f64 * 0.5, 1.0, -(i as f64)])
                .collect(),
            normals: Some(vec![[0.0, 0.0, 1.0]; 50]),
            covariances: Some(vec![
                [[1.0, 0.1, 0.0], [0.1, 2.0, 0.0], [0.0, 0.0, 3.0]];
                50
            ]),
        }
    }

    #[test]
    fn round_trips_in_every_data_kind() {
        for d in [PcdData::Ascii, PcdData::Binary, PcdData::BinaryCompressed] {
            let bytes = write_pcd(&cloud(), d, false);
            assert_eq!(read_pcd(&bytes, "c.pcd").unwrap(), cloud(), "{d:?}");
            // Single precision: the values of this cloud are exact in f32 except 0.1.
            let back = read_pcd(&write_pcd(&cloud(), d, true), "c.pcd").unwrap();
            assert_eq!(back.points, cloud().points, "{d:?}");
            let c = back.covariances.unwrap()[0];
            assert!((c[0][1] - 0.1).abs() < 1e-8 && c[0][1] != 0.0);
        }
    }

    #[test]
    fn lzf_round_trip_and_refusals() {
        let data: Vec<u8> = (0..5000u32)
            .map(|i| (i % 251) as u8 ^ (i / 700) as u8)
            .collect();
        let c = lzf_compress(&data);
        assert!(c.len() < data.len());
        assert_eq!(lzf_decompress(&c, data.len()).unwrap(), data);
        assert!(lzf_decompress(&c, data.len() + 1).is_err());
        assert!(lzf_decompress(&[0x20, 0x00], 3).is_err()); // back reference before start
        assert!(lzf_decompress(&[5, 1], 6).is_err()); // literal run past the end
        assert!(lzf_decompress(&[0], 1 << 30).is_err()); // impossible size, nothing allocated
    }

    #[test]
    fn pcl_style_header_with_rgb_and_ascii() {
        let text = "# .PCD v.7 - Point Cloud Data file format\nVERSION .7\nFIELDS x y z rgb\n\
                    SIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\nWIDTH 2\nHEIGHT 1\n\
                    VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA ascii\n0.93773 0.33763 0 4.2108e+06\n\
                    0.90805 0.35641 0 4.2108e+06\n";
        let c = read_pcd(text.as_bytes(), "pcl.pcd").unwrap();
        assert_eq!(
            c.points,
            vec![[0.93773, 0.33763, 0.0], [0.90805, 0.35641, 0.0]]
        );
        assert!(c.normals.is_none() && c.covariances.is_none());
    }

    #[test]
    fn errors_name_the_place() {
        let mut bytes = write_pcd(&cloud(), PcdData::Binary, false);
        bytes.truncate(bytes.len() - 3);
        let msg = read_pcd(&bytes, "b.pcd").unwrap_err().to_string();
        assert!(
            msg.starts_with("b.pcd: byte ") && msg.contains("point 49 is incomplete"),
            "{msg}"
        );
        let text = "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 2\nDATA ascii\n1 2 3\n4 x 6\n";
        let msg = read_pcd(text.as_bytes(), "a.pcd").unwrap_err().to_string();
        assert_eq!(
            msg,
            "a.pcd: line 7: field `y`: expected a number, found `x`"
        );
        let text = "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 2\nDATA ascii\n1 2 3\nnan 2 3\n";
        let msg = read_pcd(text.as_bytes(), "a.pcd").unwrap_err().to_string();
        assert_eq!(
            msg,
            "a.pcd: point 1: coordinate is not finite (NaN or infinity)"
        );
        let text = "FIELDS x y\nSIZE 4 4\nTYPE F F\nPOINTS 1\nDATA ascii\n1 2\n";
        let msg = read_pcd(text.as_bytes(), "a.pcd").unwrap_err().to_string();
        assert_eq!(msg, "a.pcd: FIELDS has no property `z`");
    }

    #[test]
    fn header_errors_name_the_line_or_the_field() {
        let ok = "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 1\n";
        let cases: [(String, &str); 13] = [
            (
                format!("{ok}COLOR 3\nDATA ascii\n"),
                "a.pcd: line 5: unknown header line `COLOR`",
            ),
            (
                format!("{ok}DATA zip\n"),
                "a.pcd: line 5: DATA must be ascii, binary or binary_compressed",
            ),
            (
                "FIELDS x y z\nSIZE 4 4 4\nTYPE F F D\nPOINTS 1\nDATA ascii\n".into(),
                "a.pcd: line 3: TYPE: expected I, U or F, found `D`",
            ),
            (
                "FIELDS x y z\nSIZE 4 four 4\nTYPE F F F\nPOINTS 1\nDATA ascii\n".into(),
                "a.pcd: line 2: SIZE: expected a whole number, found `four`",
            ),
            (
                "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1 2\nDATA ascii\n".into(),
                "a.pcd: line 4: WIDTH takes one number",
            ),
            (
                "SIZE 4 4 4\nTYPE F F F\nPOINTS 1\nDATA ascii\n".into(),
                "a.pcd: the header has no FIELDS line",
            ),
            (
                "FIELDS x y z\nTYPE F F F\nPOINTS 1\nDATA ascii\n".into(),
                "a.pcd: the header has no SIZE line",
            ),
            (
                "FIELDS x y z\nSIZE 4 4\nTYPE F F F\nPOINTS 1\nDATA ascii\n".into(),
                "a.pcd: FIELDS names 3 fields but SIZE has 2, TYPE 3, COUNT 3",
            ),
            (
                "FIELDS x y z\nSIZE 4 4 2\nTYPE F F F\nPOINTS 1\nDATA ascii\n".into(),
                "a.pcd: field `z`: SIZE 2 is not valid for TYPE F",
            ),
            (
                "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 0 1\nPOINTS 1\nDATA ascii\n".into(),
                "a.pcd: field `y`: COUNT 0 out of range",
            ),
            (
                "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nHEIGHT 2\nPOINTS 3\nDATA ascii\n"
                    .into(),
                "a.pcd: POINTS 3 differs from WIDTH × HEIGHT = 4",
            ),
            (
                "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nDATA ascii\n".into(),
                "a.pcd: the header gives neither POINTS nor WIDTH",
            ),
            (
                ok.into(),
                "a.pcd: line 4: file is truncated: the header ends before its `DATA` line",
            ),
        ];
        for (text, expected) in cases {
            let msg = read_pcd(text.as_bytes(), "a.pcd").unwrap_err().to_string();
            assert_eq!(msg, expected, "{text:?}");
        }
        // WIDTH alone gives the count (HEIGHT 1)
        let text = "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nDATA ascii\n1 2 3\n4 5 6\n";
        assert_eq!(read_pcd(text.as_bytes(), "a.pcd").unwrap().points.len(), 2);
    }
}
