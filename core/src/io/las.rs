//! LAS and LAZ point clouds (ASPRS LAS 1.0–1.4; LAZ through the `las` crate's `laz` feature): scans
//! in, beliefs out.
//!
//! - [`LasChunks`] reads the points of a LAS/LAZ file a chunk at a time, in file order, with the
//!   header's scale and offset applied (`x = X · scale + offset`, as the `las` crate does it), so a
//!   scan of tens of millions of points never needs its whole file in memory. Only the
//!   coordinates are read, and the intensity where a minimum is asked for
//!   ([`LasChunks::keep_intensity_at_least`]: weak returns dropped); classification, colour and
//!   the rest are ignored.
//! - [`read_las`] reads a whole file into a [`PointCloud`] (no normals, no covariances).
//! - [`write_belief_las`] writes the detector's beliefs as LAS 1.4, point format 0, with the
//!   normals, `belief` and `entropy` as extra bytes, described by an Extra Bytes VLR
//!   (LASF_Spec, record 4) so that PDAL, CloudCompare, LAStools and QGIS show them as fields.
//!
//! The reader takes any `Read + Seek` (a file on the command line, a `Cursor` over bytes in the
//! tests and the fuzz target); nothing here opens files.

use std::io::{Cursor, Read, Seek};

use super::belief_rows::BeliefRows;
use super::cloud::PointCloud;
use super::error::{IoError, Location};
use super::guard::guarded;
use super::ply::BeliefCloud;
use crate::detector::prefetch::AHEAD;

/// Points per chunk of [`read_las`] (the reader's buffer is reused between chunks).
const CHUNK: usize = 1 << 20;

/// Whether a name is a LAS or LAZ file.
pub fn is_las(name: &str) -> bool {
    let lower = name.to_ascii_lowercase();
    lower.ends_with(".las") || lower.ends_with(".laz")
}

fn las_error(name: &str, e: las::Error) -> IoError {
    // The crate's messages are one line; keep ours one line whatever they hold.
    let msg: String = e
        .to_string()
        .chars()
        .map(|c| if c.is_control() { ' ' } else { c })
        .collect();
    IoError::malformed(
        name,
        Location::File,
        format!("not a valid LAS/LAZ file: {msg}"),
    )
}

/// The points of a LAS/LAZ file, a chunk at a time, in file order.
pub struct LasChunks {
    reader: las::Reader,
    data: las::PointData,
    name: String,
    total: u64,
    read: u64,
    /// Keep only points whose intensity is at least this (in the file's 16-bit units).
    min_intensity: Option<f64>,
    dropped: u64,
}

impl LasChunks {
    /// Opens a LAS/LAZ stream and checks its header: a point count the data can hold (for
    /// uncompressed files, against the stream's length) and finite, non-zero scales.
    pub fn new<R: Read + Seek + Send + Sync + 'static>(
        mut source: R,
        name: &str,
    ) -> Result<Self, IoError> {
        let len = source
            .seek(std::io::SeekFrom::End(0))
            .and_then(|l| source.rewind().map(|_| l))
            .map_err(|e| IoError::malformed(name, Location::File, format!("cannot seek: {e}")))?;
        check_laz_chunk_table(&mut source, len, name)?;
        let reader = guarded(name, "LAS/LAZ", || las::Reader::new(source))?
            .map_err(|e| las_error(name, e))?;
        let header = reader.header();
        let total = header.number_of_points();
        let format = header.point_format();
        let t = header.transforms();
        for (axis, tr) in [("x", t.x), ("y", t.y), ("z", t.z)] {
            if !(tr.scale.is_finite() && tr.scale != 0.0 && tr.offset.is_finite()) {
                return Err(IoError::invalid(
                    name,
                    Location::Field(format!("{axis} scale factor")),
                    format!(
                        "the header's {axis} scale {} and offset {} must be finite, the scale \
                         non-zero",
                        tr.scale, tr.offset
                    ),
                ));
            }
        }
        if !format.is_compressed {
            let need = total.saturating_mul(u64::from(format.len()));
            if need > len {
                return Err(IoError::truncated(
                    name,
                    Location::File,
                    format!(
                        "the header promises {total} points of {} bytes, more than the file's \
                         {len} bytes",
                        format.len()
                    ),
                ));
            }
        }
        let data = las::PointDataBuilder::new().for_header(header).build();
        Ok(LasChunks {
            reader,
            data,
            name: name.to_owned(),
            total,
            read: 0,
            min_intensity: None,
            dropped: 0,
        })
    }

    /// From now on, drops the points whose intensity is below `fraction` (in `[0, 1]`) of the
    /// 16-bit range: kept when `intensity ≥ fraction · 65,535` (LAS stores intensity normalised
    /// to 16 bits). Weak returns (grazing angles, dark or wet surfaces, mixed pixels at edges) are
    /// the noisiest points of a scan.
    pub fn keep_intensity_at_least(&mut self, fraction: f64) {
        self.min_intensity = Some(fraction * f64::from(u16::MAX));
    }

    /// Points dropped so far for an intensity below the minimum.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    /// The number of points the header announces.
    pub fn len(&self) -> u64 {
        self.total
    }

    pub fn is_empty(&self) -> bool {
        self.total == 0
    }

    /// Points read so far.
    pub fn position(&self) -> u64 {
        self.read
    }

    /// Replaces `out` by the next at most `max` points (`max ≥ 1`; fewer, even none, where an
    /// intensity minimum dropped some); `false` when none remain. A file that ends before its
    /// header's count is truncated; a non-finite coordinate is an error naming the point (also a
    /// point the intensity minimum would drop).
    pub fn next_chunk(&mut self, max: usize, out: &mut Vec<[f64; 3]>) -> Result<bool, IoError> {
        out.clear();
        let want = (self.total - self.read).min(max.max(1) as u64);
        if want == 0 {
            return Ok(false);
        }
        let name = self.name.clone();
        let (reader, data) = (&mut self.reader, &mut self.data);
        let at = self.read;
        let got =
            guarded(&name, "LAS/LAZ", || reader.fill_points(want, data))?.map_err(|e| match e {
                las::Error::Io(io) if io.kind() == std::io::ErrorKind::UnexpectedEof => {
                    IoError::truncated(
                        &name,
                        Location::item("point", at as usize),
                        format!("the header promises {} points", self.total),
                    )
                }
                e => las_error(&name, e),
            })?;
        if got < want {
            return Err(IoError::truncated(
                &name,
                Location::item("point", (self.read + got) as usize),
                format!("the header promises {} points", self.total),
            ));
        }
        out.extend(
            self.data
                .x()
                .zip(self.data.y())
                .zip(self.data.z())
                .map(|((x, y), z)| [x, y, z]),
        );
        if let Some(i) = out.iter().position(|p| !p.iter().all(|v| v.is_finite())) {
            return Err(IoError::non_finite(
                &name,
                Location::item("point", self.read as usize + i),
                "a coordinate",
            ));
        }
        if let Some(floor) = self.min_intensity {
            let before = out.len();
            let mut intensity = self.data.intensity();
            // (`retain` visits the points once each, in order)
            out.retain(|_| intensity.next().is_some_and(|i| f64::from(i) >= floor));
            self.dropped += (before - out.len()) as u64;
        }
        self.read += got;
        Ok(true)
    }
}

/// Refuses a LAZ file whose chunk table claims more chunks than the file can hold, before the
/// `laz` crate sees it: that crate reserves memory for every claimed chunk up front (16 bytes
/// each, up to 64 GiB for a corrupt count), which aborts the process rather than failing; the
/// mutation tests found it. Every chunk starts with one uncompressed point (at least 20 bytes),
/// so a file of `len` bytes holds at most `len / 20` chunks. Anything this cannot parse is left
/// to the `las` crate, which reports it. The stream is rewound.
fn check_laz_chunk_table<R: Read + Seek>(src: &mut R, len: u64, name: &str) -> Result<(), IoError> {
    let claimed = laz_chunk_count(src, len);
    src.rewind()
        .map_err(|e| IoError::malformed(name, Location::File, format!("cannot seek: {e}")))?;
    match claimed {
        Some(n) if u64::from(n) > len / 20 + 1 => Err(IoError::malformed(
            name,
            Location::Field("LAZ chunk table".into()),
            format!("{n} chunks cannot fit in a file of {len} bytes"),
        )),
        _ => Ok(()),
    }
}

/// The chunk count of a LAZ file's chunk table, where the file is LAZ and the table can be read.
fn laz_chunk_count<R: Read + Seek>(src: &mut R, len: u64) -> Option<u32> {
    use std::io::SeekFrom;
    let mut h = [0u8; 227];
    src.rewind().ok()?;
    src.read_exact(&mut h).ok()?;
    if &h[0..4] != b"LASF" || h[104] & 0xC0 == 0 {
        return None;
    }
    let data = u64::from(u32::from_le_bytes([h[96], h[97], h[98], h[99]]));
    let mut word = [0u8; 8];
    src.seek(SeekFrom::Start(data)).ok()?;
    src.read_exact(&mut word).ok()?;
    let mut table = i64::from_le_bytes(word);
    if table <= data as i64 {
        // the writer could not go back: the offset is the file's last 8 bytes
        src.seek(SeekFrom::Start(len.checked_sub(8)?)).ok()?;
        src.read_exact(&mut word).ok()?;
        table = i64::from_le_bytes(word);
        if table <= data as i64 {
            return None;
        }
    }
    src.seek(SeekFrom::Start((table as u64).checked_add(4)?))
        .ok()?;
    let mut n = [0u8; 4];
    src.read_exact(&mut n).ok()?;
    Some(u32::from_le_bytes(n))
}

/// Reads a whole LAS/LAZ file into a point cloud (positions only).
pub fn read_las(bytes: &[u8], name: &str) -> Result<PointCloud, IoError> {
    let mut chunks = LasChunks::new(Cursor::new(bytes.to_vec()), name)?;
    let mut points = Vec::with_capacity(chunks.len().min(CHUNK as u64 * 64) as usize);
    let mut buf = Vec::new();
    while chunks.next_chunk(CHUNK, &mut buf)? {
        points.extend_from_slice(&buf);
    }
    Ok(PointCloud {
        points,
        normals: None,
        covariances: None,
    })
}

/// One field of the Extra Bytes VLR (LAS 1.4 R15, table 24: 192 bytes).
fn extra_bytes_descriptor(name: &str, data_type: u8, description: &str) -> [u8; 192] {
    let mut d = [0u8; 192];
    d[2] = data_type;
    let n = name.as_bytes();
    d[4..4 + n.len().min(32)].copy_from_slice(&n[..n.len().min(32)]);
    let s = description.as_bytes();
    d[160..160 + s.len().min(32)].copy_from_slice(&s[..s.len().min(32)]);
    d
}

/// Extra bytes of every point of the belief LAS, in order: `nx ny nz` (float), `belief` and
/// `entropy` (double).
const EXTRA: [(&str, u8, usize, &str); 5] = [
    ("nx", 9, 4, "unit normal, x"),
    ("ny", 9, 4, "unit normal, y"),
    ("nz", 9, 4, "unit normal, z"),
    ("belief", 10, 8, "P(H1): deviates from the model"),
    ("entropy", 10, 8, "entropy of the belief, nats"),
];

/// A scale (a power of ten) and offset that hold every coordinate in `lo..=hi` in an `i32` with
/// the finest step that fits, at most 1e-9 units.
fn transform_for(lo: f64, hi: f64) -> las::Transform {
    if !(lo.is_finite() && hi.is_finite()) {
        return las::Transform {
            scale: 1e-3,
            offset: 0.0,
        };
    }
    let half = ((hi - lo) / 2.0).max(1e-300);
    // |x − offset| ≤ half must stay below 2³¹ steps (with a margin for rounding).
    let mut exp = (half / 2.0e9).log10().ceil() as i32;
    exp = exp.max(-9);
    let scale = 10f64.powi(exp);
    let offset = ((lo + half) / scale).round() * scale;
    las::Transform { scale, offset }
}

/// Writes the beliefs as a LAS 1.4 file (point format 0 plus extra bytes `nx ny nz belief
/// entropy`; coordinates on a power-of-ten grid fine enough for the model, see [`transform_for`]),
/// from a [`BeliefCloud`] or straight from the reference ([`super::ReferenceBeliefs`]).
pub fn write_belief_las<R: BeliefRows + ?Sized>(rows: &R) -> Result<Vec<u8>, IoError> {
    let n = rows.len();
    let err = |e: las::Error| IoError::invalid("belief LAS", Location::File, e.to_string());
    let mut builder = las::Builder::from((1, 4));
    let mut format = las::point::Format::new(0).map_err(err)?;
    format.extra_bytes = EXTRA.iter().map(|e| e.2 as u16).sum();
    builder.point_format = format;
    builder.generating_software = "ergoscan detect".into();
    builder.system_identifier = "ergoscan beliefs".into();
    // the bounds of all three axes in one pass over the rows (each row's point may be a read
    // from the reference index's tree order)
    let (lo, hi) = (0..n).fold(
        ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]),
        |(mut lo, mut hi), r| {
            rows.prefetch(r + AHEAD);
            let p = rows.surface(r).0;
            for a in 0..3 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
            (lo, hi)
        },
    );
    builder.transforms = las::Vector {
        x: transform_for(lo[0], hi[0]),
        y: transform_for(lo[1], hi[1]),
        z: transform_for(lo[2], hi[2]),
    };
    let mut descriptors = Vec::with_capacity(192 * EXTRA.len());
    for (name, ty, _, what) in EXTRA {
        descriptors.extend_from_slice(&extra_bytes_descriptor(name, ty, what));
    }
    builder.vlrs.push(las::Vlr {
        user_id: "LASF_Spec".into(),
        record_id: 4,
        description: "ergoscan belief fields".into(),
        data: descriptors,
    });
    let header = builder.into_header().map_err(err)?;
    let mut writer = las::Writer::new(Cursor::new(Vec::new()), header).map_err(err)?;
    for i in 0..n {
        rows.prefetch(i + AHEAD);
        let (p, normal) = rows.surface(i);
        let mut extra = Vec::with_capacity(28);
        for c in normal {
            extra.extend_from_slice(&(c as f32).to_le_bytes());
        }
        extra.extend_from_slice(&rows.belief(i).to_le_bytes());
        extra.extend_from_slice(&rows.entropy(i).to_le_bytes());
        let point = las::Point {
            x: p[0],
            y: p[1],
            z: p[2],
            extra_bytes: extra,
            ..Default::default()
        };
        writer.write_point(point).map_err(err)?;
    }
    writer.close().map_err(err)?;
    let cursor = writer.into_inner().map_err(err)?;
    Ok(cursor.into_inner())
}

/// Reads a belief LAS back (as [`write_belief_las`] writes it): positions, normals, beliefs and
/// entropies, from the extra bytes at the offsets the writer uses.
pub fn read_belief_las(bytes: &[u8], name: &str) -> Result<BeliefCloud, IoError> {
    let mut source = Cursor::new(bytes.to_vec());
    check_laz_chunk_table(&mut source, bytes.len() as u64, name)?;
    let mut reader =
        guarded(name, "LAS/LAZ", || las::Reader::new(source))?.map_err(|e| las_error(name, e))?;
    let extra_len: usize = EXTRA.iter().map(|e| e.2).sum();
    if usize::from(reader.header().point_format().extra_bytes) != extra_len {
        return Err(IoError::MissingProperty {
            file: name.to_owned(),
            element: "the point format".into(),
            property: "belief".into(),
            note: format!(" (expected {extra_len} extra bytes: nx ny nz belief entropy)"),
        });
    }
    let total = reader.header().number_of_points();
    let format = *reader.header().point_format();
    if !format.is_compressed && total.saturating_mul(u64::from(format.len())) > bytes.len() as u64 {
        return Err(IoError::truncated(
            name,
            Location::File,
            format!(
                "the header promises {total} points of {} bytes",
                format.len()
            ),
        ));
    }
    let mut data = las::PointDataBuilder::new()
        .for_header(reader.header())
        .build();
    let mut out = BeliefCloud::default();
    let mut read = 0u64;
    while read < total {
        let want = (total - read).min(CHUNK as u64);
        let got = guarded(name, "LAS/LAZ", || reader.fill_points(want, &mut data))?
            .map_err(|e| las_error(name, e))?;
        if got == 0 {
            return Err(IoError::truncated(
                name,
                Location::item("point", read as usize),
                format!("the header promises {total} points"),
            ));
        }
        for (i, p) in data.points().enumerate() {
            let p = p.map_err(|e| las_error(name, e))?;
            let e = &p.extra_bytes;
            if e.len() < extra_len {
                return Err(IoError::truncated(
                    name,
                    Location::item("point", read as usize + i),
                    format!("{extra_len} extra bytes expected"),
                ));
            }
            let f = |o: usize| f32::from_le_bytes([e[o], e[o + 1], e[o + 2], e[o + 3]]) as f64;
            let d = |o: usize| {
                let mut b = [0u8; 8];
                b.copy_from_slice(&e[o..o + 8]);
                f64::from_le_bytes(b)
            };
            out.points.push([p.x, p.y, p.z]);
            out.normals.push([f(0), f(4), f(8)]);
            out.beliefs.push(d(12));
            out.entropies.push(d(20));
        }
        read += got;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn las_bytes(points: &[[f64; 3]], scale: f64, compressed: bool) -> Vec<u8> {
        las_bytes_with(points, |_| 0, scale, compressed)
    }

    fn las_bytes_with(
        points: &[[f64; 3]],
        intensity: impl Fn(usize) -> u16,
        scale: f64,
        compressed: bool,
    ) -> Vec<u8> {
        let mut b = las::Builder::from((1, 2));
        b.point_format = las::point::Format::new(if compressed { 1 } else { 0 }).unwrap();
        b.point_format.is_compressed = compressed;
        let t = las::Transform {
            scale,
            offset: 100.0,
        };
        b.transforms = las::Vector { x: t, y: t, z: t };
        let mut w = las::Writer::new(Cursor::new(Vec::new()), b.into_header().unwrap()).unwrap();
        for (i, p) in points.iter().enumerate() {
            w.write_point(las::Point {
                x: p[0],
                y: p[1],
                z: p[2],
                intensity: intensity(i),
                gps_time: compressed.then_some(0.0),
                ..Default::default()
            })
            .unwrap();
        }
        w.close().unwrap();
        w.into_inner().unwrap().into_inner()
    }

    #[test]
    fn reads_points_with_the_headers_scale_and_offset_in_any_chunk_size() {
        let pts: Vec<[f64; 3]> = (0..1000)
            .map(|i| [i as f64 * 0.001, 100.0 - i as f64 * 0.25, 101.5])
            .collect();
        for compressed in [false, true] {
            let bytes = las_bytes(&pts, 0.001, compressed);
            let cloud = read_las(&bytes, "s.las").unwrap();
            assert_eq!(cloud.points.len(), 1000);
            for (a, b) in cloud.points.iter().zip(&pts) {
                for k in 0..3 {
                    // X = round((x − offset) / scale); x' = X · scale + offset
                    let want = ((b[k] - 100.0) / 0.001).round() * 0.001 + 100.0;
                    assert_eq!(a[k], want, "{compressed}");
                }
            }
            for chunk in [1, 7, 999, 1000, 5000] {
                let mut c = LasChunks::new(Cursor::new(bytes.clone()), "s.las").unwrap();
                let (mut all, mut buf) = (Vec::new(), Vec::new());
                while c.next_chunk(chunk, &mut buf).unwrap() {
                    assert!(buf.len() <= chunk);
                    all.extend_from_slice(&buf);
                }
                assert_eq!(all, cloud.points);
            }
        }
    }

    /// With a minimum, exactly the points at or above `fraction · 65,535` come back, in file
    /// order, for any chunk size, and the rest are counted; 0 keeps every point.
    #[test]
    fn an_intensity_minimum_drops_the_weak_returns_in_any_chunk_size() {
        let pts: Vec<[f64; 3]> = (0..500).map(|i| [i as f64, 0.0, 1.0]).collect();
        let intensity = |i: usize| ((i * 7919) % 65536) as u16;
        for compressed in [false, true] {
            let bytes = las_bytes_with(&pts, intensity, 0.5, compressed);
            for (fraction, chunk) in [(0.5, 1), (0.5, 64), (0.5, 500), (0.25, 33), (0.0, 100)] {
                let mut c = LasChunks::new(Cursor::new(bytes.clone()), "s.las").unwrap();
                c.keep_intensity_at_least(fraction);
                let (mut all, mut buf) = (Vec::new(), Vec::new());
                while c.next_chunk(chunk, &mut buf).unwrap() {
                    all.extend_from_slice(&buf);
                }
                let want: Vec<[f64; 3]> = (0..pts.len())
                    .filter(|&i| f64::from(intensity(i)) >= fraction * 65535.0)
                    .map(|i| pts[i])
                    .collect();
                assert!(fraction == 0.0 || want.len() < pts.len());
                assert_eq!(all, want, "{compressed} {fraction} {chunk}");
                assert_eq!(c.dropped() as usize, pts.len() - want.len());
            }
        }
    }

    #[test]
    fn bad_files_name_the_file() {
        let pts = vec![[1.0, 2.0, 3.0]; 10];
        let bytes = las_bytes(&pts, 0.01, false);
        let e = read_las(&bytes[..bytes.len() - 5], "t.las")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("t.las: ") && e.contains("truncated"), "{e}");
        let e = read_las(b"LASX not really", "t.las")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("t.las: "), "{e}");
        let e = read_las(b"", "t.las").unwrap_err().to_string();
        assert!(e.starts_with("t.las: "), "{e}");
        // A zero scale factor (bytes 131..139 of a LAS 1.2 header are x's scale).
        let mut z = bytes.clone();
        z[131..139].copy_from_slice(&0f64.to_le_bytes());
        let e = read_las(&z, "t.las").unwrap_err().to_string();
        assert!(e.contains("x scale"), "{e}");
    }

    #[test]
    fn a_laz_chunk_table_that_claims_too_many_chunks_is_refused() {
        let pts: Vec<[f64; 3]> = (0..100).map(|i| [i as f64, 0.0, 1.0]).collect();
        let mut bytes = las_bytes(&pts, 0.01, true);
        assert_eq!(read_las(&bytes, "t.laz").unwrap().points.len(), 100);
        let data = u32::from_le_bytes(bytes[96..100].try_into().unwrap()) as usize;
        let table = i64::from_le_bytes(bytes[data..data + 8].try_into().unwrap()) as usize;
        bytes[table + 4..table + 8].copy_from_slice(&u32::MAX.to_le_bytes());
        let e = read_las(&bytes, "t.laz").unwrap_err().to_string();
        assert!(
            e.starts_with("t.laz: ") && e.contains("4294967295 chunks cannot fit"),
            "{e}"
        );
    }

    #[test]
    fn beliefs_round_trip_through_las_with_the_extra_bytes() {
        let cloud = BeliefCloud {
            points: vec![[0.0, 1.5, -2.25], [1234.5, 0.001, 7.0], [-3.0, 2.0, 1.0]],
            normals: vec![[0.0, 0.0, 1.0], [0.6, 0.8, 0.0], [1.0, 0.0, 0.0]],
            beliefs: vec![0.5, 1e-300, 0.999_999_999_9],
            entropies: vec![std::f64::consts::LN_2, 0.0, 1e-9],
        };
        let bytes = write_belief_las(&cloud).unwrap();
        let back = read_belief_las(&bytes, "b.las").unwrap();
        assert_eq!(back.beliefs, cloud.beliefs);
        assert_eq!(back.entropies, cloud.entropies);
        for (a, b) in back.points.iter().zip(&cloud.points) {
            for k in 0..3 {
                assert!((a[k] - b[k]).abs() <= 1e-6, "{a:?} {b:?}");
            }
        }
        for (a, b) in back.normals.iter().zip(&cloud.normals) {
            for k in 0..3 {
                assert_eq!(a[k], b[k] as f32 as f64);
            }
        }
        // The Extra Bytes VLR names the fields for other tools.
        let r = las::Reader::new(Cursor::new(bytes)).unwrap();
        let vlr = r
            .header()
            .vlrs()
            .iter()
            .find(|v| v.user_id == "LASF_Spec" && v.record_id == 4)
            .unwrap();
        assert_eq!(vlr.data.len(), 5 * 192);
        assert_eq!(&vlr.data[3 * 192 + 4..3 * 192 + 10], b"belief");
        assert_eq!(vlr.data[3 * 192 + 2], 10);
    }
}
