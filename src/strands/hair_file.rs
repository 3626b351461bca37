//! Cem Yuksel's `.hair` format: reader and writer, every optional array.
//!
//! Layout (little-endian): a 128-byte header `"HAIR"`, u32 hair_count, u32 point_count, u32 flags,
//! u32 default segments, f32 default thickness, f32 default transparency, f32×3 default colour, char[88]
//! info; then, as the flags say (segments 1, points 2, thickness 4, transparency 8, colours 16),
//! u16 × hair_count, f32×3 × point_count, f32 × point_count, f32 × point_count, f32×3 × point_count.
//!
//! Thickness is a diameter: radius = thickness / 2 (exact in f32). The header's default colour and
//! transparency are not expanded into arrays when absent: [`Strands::color`] stays `None`.
//! The reader checks every count against the file length (u64 arithmetic) before it allocates, so a
//! header claiming billions of strands fails at once; it never panics.

use glam::Vec3;
use thiserror::Error;

use super::{Strands, StrandsError};

/// Size of the header, bytes.
pub const HEADER_BYTES: usize = 128;
/// Flag: the segments array (u16 per strand) is present.
pub const HAS_SEGMENTS: u32 = 1;
/// Flag: the points array (f32×3 per point) is present; a file without it is invalid.
pub const HAS_POINTS: u32 = 2;
/// Flag: the thickness array (f32 per point, a diameter) is present.
pub const HAS_THICKNESS: u32 = 4;
/// Flag: the transparency array (f32 per point) is present.
pub const HAS_TRANSPARENCY: u32 = 8;
/// Flag: the colour array (f32×3 per point) is present.
pub const HAS_COLOR: u32 = 16;

/// What is wrong with a `.hair` file, with the field and byte offset where that is known.
#[derive(Debug, Error, PartialEq)]
pub enum HairError {
    /// The file ends before a field does.
    #[error("truncated: `{field}` at byte offset {offset} needs {needed} bytes, but the file is {len} bytes")]
    Truncated {
        /// The header or array that does not fit.
        field: &'static str,
        /// Where it starts, bytes.
        offset: u64,
        /// How many bytes it needs.
        needed: u64,
        /// The file's length, bytes.
        len: u64,
    },
    /// The first four bytes are not `HAIR`.
    #[error("not a .hair file: magic at byte offset 0 is {found:?}, expected \"HAIR\"")]
    BadMagic {
        /// The four bytes found.
        found: [u8; 4],
    },
    /// The flags at byte offset 12 lack the points array.
    #[error("`flags` at byte offset 12 = {flags:#x} has no points array (bit 2): the file is invalid")]
    NoPoints {
        /// The flags found.
        flags: u32,
    },
    /// The arrays end before the file does.
    #[error("{extra} trailing bytes: the header's counts give a {expected}-byte file, but it is {len} bytes")]
    TrailingBytes {
        /// File length the counts imply, bytes.
        expected: u64,
        /// The file's length, bytes.
        len: u64,
        /// The difference, bytes.
        extra: u64,
    },
    /// The strands' point counts do not add up to the header's point_count (byte offset 8).
    #[error("`{field}` gives {implied} points in all, but `point_count` at byte offset 8 is {point_count}")]
    PointCountMismatch {
        /// `segments` (the array) or `default_segments` (header, byte offset 16).
        field: &'static str,
        /// Points the segment counts imply.
        implied: u64,
        /// The header's point count.
        point_count: u32,
    },
    /// A value is NaN, infinite or out of range.
    #[error("`{field}[{index}]` at byte offset {offset} = {value}: {expected}")]
    BadValue {
        /// The array or header field.
        field: &'static str,
        /// Index in the array (0 for a header field).
        index: u64,
        /// Where the value is, bytes.
        offset: u64,
        /// The value as printed.
        value: String,
        /// What it must be.
        expected: &'static str,
    },
    /// The strands do not form a valid groom (reader) or cannot be written (writer).
    #[error("invalid strands: {0}")]
    Invalid(#[from] StrandsError),
    /// A strand has more points than a u16 segment count can say (writer).
    #[error("strand {strand} has {points} points; .hair allows at most 65536")]
    StrandTooLong {
        /// Strand index.
        strand: usize,
        /// Its point count.
        points: usize,
    },
}

/// The fixed part of the header.
struct Header {
    hair_count: u32,
    point_count: u32,
    flags: u32,
    default_segments: u32,
    default_thickness: f32,
}

/// Little-endian reads at checked offsets; `None` past the end (already excluded by the size check).
struct Bytes<'a>(&'a [u8]);

impl Bytes<'_> {
    fn array<const N: usize>(&self, at: u64) -> [u8; N] {
        let at = at as usize;
        self.0.get(at..at + N).and_then(|s| s.try_into().ok()).unwrap_or([0; N])
    }
    fn u32(&self, at: u64) -> u32 {
        u32::from_le_bytes(self.array(at))
    }
    fn f32(&self, at: u64) -> f32 {
        f32::from_le_bytes(self.array(at))
    }
    fn vec3(&self, at: u64) -> Vec3 {
        Vec3::new(self.f32(at), self.f32(at + 4), self.f32(at + 8))
    }
}

/// Where each array starts (byte offsets), after checking that the counts match the file length.
struct Layout {
    segments: Option<u64>,
    points: u64,
    thickness: Option<u64>,
    transparency: Option<u64>,
    color: Option<u64>,
}

fn layout(h: &Header, len: u64) -> Result<Layout, HairError> {
    let (hc, pc) = (u64::from(h.hair_count), u64::from(h.point_count));
    let mut at = HEADER_BYTES as u64;
    let mut take = |present: bool, field, bytes: u64| {
        if !present {
            return Ok(None);
        }
        let start = at;
        at += bytes;
        if at > len {
            return Err(HairError::Truncated {
                field,
                offset: start,
                needed: bytes,
                len,
            });
        }
        Ok(Some(start))
    };
    let segments = take(h.flags & HAS_SEGMENTS != 0, "segments", 2 * hc)?;
    let points = take(true, "points", 12 * pc)?.unwrap_or(0);
    let thickness = take(h.flags & HAS_THICKNESS != 0, "thickness", 4 * pc)?;
    let transparency = take(h.flags & HAS_TRANSPARENCY != 0, "transparency", 4 * pc)?;
    let color = take(h.flags & HAS_COLOR != 0, "color", 12 * pc)?;
    if at < len {
        return Err(HairError::TrailingBytes {
            expected: at,
            len,
            extra: len - at,
        });
    }
    Ok(Layout {
        segments,
        points,
        thickness,
        transparency,
        color,
    })
}

fn bad(field: &'static str, index: u64, offset: u64, value: impl ToString, expected: &'static str) -> HairError {
    HairError::BadValue {
        field,
        index,
        offset,
        value: value.to_string(),
        expected,
    }
}

/// Reads `count` values of `stride` bytes from `start`, checking each with `ok`.
fn read_array<'a, T: ToString>(
    b: &Bytes<'a>,
    (field, start, stride): (&'static str, u64, u64),
    count: u32,
    read: impl Fn(&Bytes<'a>, u64) -> T,
    ok: impl Fn(&T) -> bool,
    expected: &'static str,
) -> Result<Vec<T>, HairError> {
    // `count` was checked against the file length, so this allocation is bounded by the file size.
    let mut out = Vec::with_capacity(count as usize);
    for i in 0..u64::from(count) {
        let at = start + i * stride;
        let v = read(b, at);
        if !ok(&v) {
            return Err(bad(field, i, at, v, expected));
        }
        out.push(v);
    }
    Ok(out)
}

/// Reads a `.hair` file's bytes into validated strands.
pub fn read(bytes: &[u8]) -> Result<Strands, HairError> {
    let len = bytes.len() as u64;
    if bytes.len() < HEADER_BYTES {
        return Err(HairError::Truncated {
            field: "header",
            offset: 0,
            needed: HEADER_BYTES as u64,
            len,
        });
    }
    let b = Bytes(bytes);
    let magic: [u8; 4] = b.array(0);
    if &magic != b"HAIR" {
        return Err(HairError::BadMagic { found: magic });
    }
    let h = Header {
        hair_count: b.u32(4),
        point_count: b.u32(8),
        flags: b.u32(12),
        default_segments: b.u32(16),
        default_thickness: b.f32(20),
    };
    if h.flags & HAS_POINTS == 0 {
        return Err(HairError::NoPoints { flags: h.flags });
    }
    let at = layout(&h, len)?;

    let mismatch = |field, implied| HairError::PointCountMismatch {
        field,
        implied,
        point_count: h.point_count,
    };
    let counts: Vec<u32> = match at.segments {
        Some(start) => {
            let expected = "must be ≥ 1 (a strand needs 2 points)";
            let s = read_array(
                &b,
                ("segments", start, 2),
                h.hair_count,
                |b, o| u16::from_le_bytes(b.array(o)),
                |s| *s > 0,
                expected,
            )?;
            let implied: u64 = s.iter().map(|&c| u64::from(c) + 1).sum();
            if implied != u64::from(h.point_count) {
                return Err(mismatch("segments", implied));
            }
            s.into_iter().map(|s| u32::from(s) + 1).collect()
        }
        None => {
            if h.default_segments == 0 && h.hair_count > 0 {
                return Err(bad(
                    "default_segments",
                    0,
                    16,
                    0,
                    "must be ≥ 1 (a strand needs 2 points)",
                ));
            }
            // Checked before allocating: hair_count is not bounded by the file length here.
            let implied = u64::from(h.hair_count) * (u64::from(h.default_segments) + 1);
            if implied != u64::from(h.point_count) {
                return Err(mismatch("default_segments", implied));
            }
            vec![h.default_segments.saturating_add(1); h.hair_count as usize]
        }
    };
    let mut offsets = Vec::with_capacity(counts.len() + 1);
    offsets.push(0u32);
    // implied == point_count ≤ u32::MAX, so the running sum fits.
    offsets.extend(counts.iter().scan(0u32, |acc, &c| {
        *acc += c;
        Some(*acc)
    }));

    let pc = h.point_count;
    let points = read_array(
        &b,
        ("points", at.points, 12),
        pc,
        Bytes::vec3,
        |p: &Vec3| p.is_finite(),
        "must be finite",
    )?;
    let radius = match at.thickness {
        Some(start) => read_array(
            &b,
            ("thickness", start, 4),
            pc,
            Bytes::f32,
            |t| t.is_finite() && *t > 0.0,
            "must be finite and > 0",
        )?
        .into_iter()
        .map(|t| t * 0.5)
        .collect(),
        None => {
            let t = h.default_thickness;
            if !(t.is_finite() && t > 0.0) {
                return Err(bad("default_thickness", 0, 20, t, "must be finite and > 0"));
            }
            vec![t * 0.5; pc as usize]
        }
    };
    let transparency = at
        .transparency
        .map(|start| {
            read_array(
                &b,
                ("transparency", start, 4),
                pc,
                Bytes::f32,
                |t| (0.0..=1.0).contains(t),
                "must be in [0, 1]",
            )
        })
        .transpose()?;
    let color = at
        .color
        .map(|start| {
            read_array(
                &b,
                ("color", start, 12),
                pc,
                Bytes::vec3,
                |c: &Vec3| c.is_finite(),
                "must be finite",
            )
        })
        .transpose()?;
    let strands = Strands {
        points,
        offsets,
        radius,
        color,
        transparency,
    };
    strands.validate()?;
    Ok(strands)
}

/// Writes validated strands as a `.hair` file with the segments, points and thickness arrays, and the
/// transparency and colour arrays when present. Thickness = 2 × radius.
pub fn write(strands: &Strands) -> Result<Vec<u8>, HairError> {
    strands.validate()?;
    let n = strands.point_count();
    let mut flags = HAS_SEGMENTS | HAS_POINTS | HAS_THICKNESS;
    flags |= if strands.transparency.is_some() {
        HAS_TRANSPARENCY
    } else {
        0
    };
    flags |= if strands.color.is_some() { HAS_COLOR } else { 0 };
    let mut out = Vec::with_capacity(HEADER_BYTES + 2 * strands.strand_count() + 32 * n);
    out.extend_from_slice(b"HAIR");
    let first_segments = strands.range(0).len() as u32 - 1;
    for v in [strands.strand_count() as u32, n as u32, flags, first_segments] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    for v in [strands.radius[0] * 2.0, 0.0, 1.0, 1.0, 1.0] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    let mut info = [0u8; 88];
    info[..12].copy_from_slice(b"hair-lookdev");
    out.extend_from_slice(&info);
    for (strand, r) in strands.ranges().enumerate() {
        let segments = u16::try_from(r.len() - 1).map_err(|_| HairError::StrandTooLong {
            strand,
            points: r.len(),
        })?;
        out.extend_from_slice(&segments.to_le_bytes());
    }
    let put =
        |out: &mut Vec<u8>, xs: &mut dyn Iterator<Item = f32>| xs.for_each(|x| out.extend_from_slice(&x.to_le_bytes()));
    put(&mut out, &mut strands.points.iter().flat_map(|p| p.to_array()));
    put(&mut out, &mut strands.radius.iter().map(|r| r * 2.0));
    if let Some(t) = &strands.transparency {
        put(&mut out, &mut t.iter().copied());
    }
    if let Some(c) = &strands.color {
        put(&mut out, &mut c.iter().flat_map(|c| c.to_array()));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Strands {
        let a = [
            Vec3::new(0.1, 0.2, 0.3),
            Vec3::new(1.0, -2.5, 3.25),
            Vec3::new(1e-7, 7.0, -0.0),
        ];
        let b = [Vec3::Y, Vec3::new(0.0, -3.0, 4.0)];
        let mut s = Strands::from_polylines([&a[..], &b[..]], 3.3e-5);
        s.radius[2] = 1.234_567e-4;
        s
    }

    #[test]
    fn write_read_round_trip_is_exact() {
        let mut s = sample();
        assert_eq!(read(&write(&s).unwrap()).unwrap(), s);
        s.color = Some(vec![Vec3::new(0.9, 0.6, 0.3); 5]);
        s.transparency = Some(vec![0.0, 0.25, 0.5, 0.75, 1.0]);
        assert_eq!(read(&write(&s).unwrap()).unwrap(), s);
    }

    /// A file laid out by hand from the format description, every optional array present.
    #[test]
    fn reads_a_file_built_byte_by_byte_from_the_spec() {
        let mut f: Vec<u8> = Vec::new();
        f.extend_from_slice(b"HAIR");
        f.extend_from_slice(&[2, 0, 0, 0]); // hair_count
        f.extend_from_slice(&[5, 0, 0, 0]); // point_count
        f.extend_from_slice(&[0x1f, 0, 0, 0]); // flags: all five arrays
        f.extend_from_slice(&[9, 0, 0, 0]); // default segments (overridden by the array)
        f.extend_from_slice(&[0x00, 0x00, 0x80, 0x3f]); // default thickness 1.0
        f.extend_from_slice(&[0; 4]); // default transparency 0
        f.extend_from_slice(&[0; 12]); // default colour
        let mut info = *b"exported by another tool";
        f.extend_from_slice(&info);
        f.resize(128, 0);
        info.fill(0);
        f.extend_from_slice(&[2, 0, 1, 0]); // segments: 2, 1
        let floats =
            |f: &mut Vec<u8>, xs: &[f32]| xs.iter().for_each(|x| f.extend_from_slice(&x.to_bits().to_le_bytes()));
        let pts = [
            0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.5, 2.0, 0.0, 3.0, 0.0, 0.0, 3.0, -1.0, 0.25,
        ];
        floats(&mut f, &pts);
        floats(&mut f, &[0.1, 0.08, 0.06, 0.2, 0.1]); // thickness (diameter)
        floats(&mut f, &[0.0, 0.1, 0.2, 0.3, 0.4]); // transparency
        floats(
            &mut f,
            &[
                1.0, 0.5, 0.25, 1.0, 0.5, 0.25, 0.9, 0.9, 0.9, 0.1, 0.2, 0.3, 0.0, 0.0, 1.0,
            ],
        );
        assert_eq!(f.len(), 128 + 4 + 60 + 20 + 20 + 60);

        let s = read(&f).unwrap();
        assert_eq!(s.offsets, vec![0, 3, 5]);
        assert_eq!(s.points[2], Vec3::new(0.5, 2.0, 0.0));
        assert_eq!(s.points[4], Vec3::new(3.0, -1.0, 0.25));
        assert_eq!(s.radius, vec![0.05, 0.04, 0.03, 0.1, 0.05]);
        assert_eq!(s.transparency.as_deref(), Some(&[0.0, 0.1, 0.2, 0.3, 0.4][..]));
        assert_eq!(s.color.as_ref().unwrap()[3], Vec3::new(0.1, 0.2, 0.3));
    }

    fn header(hair: u32, points: u32, flags: u32, default_segments: u32) -> Vec<u8> {
        let mut f = b"HAIR".to_vec();
        for v in [hair, points, flags, default_segments] {
            f.extend_from_slice(&v.to_le_bytes());
        }
        f.extend_from_slice(&0.1f32.to_le_bytes());
        f.resize(HEADER_BYTES, 0);
        f
    }

    #[test]
    fn defaults_apply_when_arrays_are_absent() {
        let mut f = header(2, 4, HAS_POINTS, 1);
        (0..12).for_each(|i| f.extend_from_slice(&(i as f32).to_le_bytes()));
        let s = read(&f).unwrap();
        assert_eq!(s.offsets, vec![0, 2, 4]);
        assert_eq!(s.radius, vec![0.05; 4]);
        assert_eq!((s.color, s.transparency), (None, None));
    }

    #[test]
    fn bad_files_give_clear_errors() {
        assert!(matches!(
            read(b"HAIR"),
            Err(HairError::Truncated { field: "header", .. })
        ));
        let mut f = header(1, 2, HAS_POINTS, 1);
        f[0] = b'X';
        assert!(matches!(read(&f), Err(HairError::BadMagic { .. })));
        // 4G strands claimed by a 200-byte file: fails on the size check, before any allocation.
        let mut f = header(u32::MAX, 2, HAS_POINTS | HAS_SEGMENTS, 1);
        f.resize(200, 0);
        let e = read(&f).unwrap_err();
        assert_eq!(
            e,
            HairError::Truncated {
                field: "segments",
                offset: 128,
                needed: 2 * u32::MAX as u64,
                len: 200
            }
        );
        assert!(e.to_string().contains("byte offset 128"), "{e}");
        let f = header(1, 2, HAS_SEGMENTS, 1);
        assert!(matches!(read(&f), Err(HairError::NoPoints { .. })));
        let mut f = header(1, 3, HAS_POINTS, 1);
        f.resize(128 + 36, 0);
        assert!(matches!(
            read(&f),
            Err(HairError::PointCountMismatch {
                field: "default_segments",
                implied: 2,
                ..
            })
        ));
        let mut f = header(1, 2, HAS_POINTS, 1);
        f.resize(128 + 24 + 3, 0);
        assert!(matches!(read(&f), Err(HairError::TrailingBytes { extra: 3, .. })));
        let mut f = header(1, 2, HAS_POINTS, 1);
        f.resize(128 + 24, 0);
        f[128 + 16..128 + 20].copy_from_slice(&f32::NAN.to_le_bytes());
        let e = read(&f).unwrap_err();
        assert!(
            matches!(
                e,
                HairError::BadValue {
                    field: "points",
                    index: 1,
                    offset: 140,
                    ..
                }
            ),
            "{e}"
        );
    }

    /// Thousands of corrupted and random files: each must read as valid strands or give an error.
    #[test]
    fn fuzz_corrupted_files_never_panic() {
        let mut rng = crate::strands::groom::SplitMix64::new(0x5eed);
        let mut full = sample();
        full.color = Some(vec![Vec3::splat(0.5); 5]);
        full.transparency = Some(vec![0.5; 5]);
        let seeds = [write(&sample()).unwrap(), write(&full).unwrap()];
        let (mut ok, mut err) = (0, 0);
        for i in 0..20_000 {
            let mut f = seeds[i % 2].clone();
            match rng.below(5) {
                0 => f.truncate(rng.below(f.len() as u64 + 1) as usize),
                1 => (0..1 + rng.below(8)).for_each(|_| {
                    let at = rng.below(f.len() as u64) as usize;
                    f[at] ^= 1 << rng.below(8);
                }),
                2 => {
                    let at = 4 + 4 * rng.below(4) as usize; // a header count, flags or default segments
                    f[at..at + 4].copy_from_slice(&(rng.next_u64() as u32 >> rng.below(32)).to_le_bytes());
                }
                3 => f = (0..rng.below(400)).map(|_| rng.next_u64() as u8).collect(),
                _ => {
                    let extra: Vec<u8> = (0..rng.below(64)).map(|_| rng.next_u64() as u8).collect();
                    let at = rng.below(f.len() as u64) as usize;
                    f.splice(at..at, extra);
                }
            }
            match read(&f) {
                Ok(s) => {
                    s.validate().unwrap();
                    ok += 1;
                }
                Err(e) => {
                    assert!(!e.to_string().is_empty());
                    err += 1;
                }
            }
        }
        assert!(err > 5000 && ok + err == 20_000, "ok {ok} err {err}");
    }
}
