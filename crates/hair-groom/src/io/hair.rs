//! Cem Yuksel's HAIR format (`.hair`), as specified at cemyuksel.com/research/hairmodels.
//!
//! Layout, little-endian:
//!
//! | bytes | field |
//! | --- | --- |
//! | 0–3 | signature `"HAIR"` (lowercase `"hair"` also accepted on read) |
//! | 4–7 | `u32` hair (strand) count `S` |
//! | 8–11 | `u32` point count `P` |
//! | 12–15 | `u32` array bits: 0 segments, 1 points, 2 thickness, 3 transparency, 4 colours |
//! | 16–19 | `u32` default segment count (used when there is no segments array) |
//! | 20–23 | `f32` default thickness |
//! | 24–27 | `f32` default transparency |
//! | 28–39 | `f32×3` default colour |
//! | 40–127 | 88 bytes of file information (text, NUL-padded) |
//!
//! then, in order and only when flagged: segments `u16×S` (points per strand = segments + 1),
//! points `f32×3×P`, thickness `f32×P`, transparency `f32×P`, colours `f32×3×P`.
//!
//! Mapping: thickness ↔ width (diameter, metres, no unit conversion); colours ↔ per-point colours;
//! transparency is read and discarded (the groom has no such attribute) and written only as the
//! default 0. Guide flags, origins and root UVs are not stored by this format.

use std::io::Write;
use std::path::Path;

use glam::Vec3;

use super::bytes::{ChunkWriter, FileReader, Reader, Source};
use super::{FormatError, RawStrands, ReadOptions, ReadOutcome, constant_width};
use crate::groom::Groom;

const FORMAT: &str = "HAIR";

/// Size of the header in bytes.
pub const HEADER_BYTES: usize = 128;
/// Bit: the file has a segments array.
pub const BIT_SEGMENTS: u32 = 1;
/// Bit: the file has a points array.
pub const BIT_POINTS: u32 = 1 << 1;
/// Bit: the file has a thickness array.
pub const BIT_THICKNESS: u32 = 1 << 2;
/// Bit: the file has a transparency array.
pub const BIT_TRANSPARENCY: u32 = 1 << 3;
/// Bit: the file has a colour array.
pub const BIT_COLORS: u32 = 1 << 4;
/// Most points one strand can have (`u16` segment count + 1).
pub const MAX_POINTS_PER_STRAND: usize = u16::MAX as usize + 1;

/// Text written into the header's file-information field.
const INFO: &[u8] = b"hairgen hair-groom; units: metres, +Y up";

/// Reads a `.hair` file (strict: short strands are an error).
pub fn read(bytes: &[u8]) -> Result<Groom, FormatError> {
    read_with(bytes, &ReadOptions::default()).map(|o| o.groom)
}

/// Reads a `.hair` file with options.
pub fn read_with(bytes: &[u8], options: &ReadOptions) -> Result<ReadOutcome, FormatError> {
    parse(&mut Reader::new(bytes, FORMAT), options)
}

/// Reads a `.hair` file from disk in 1 MiB pieces, decoding the arrays straight into the groom's
/// (no whole-file buffer). Same checks and errors as [`read_with`].
pub(crate) fn read_file(path: &Path, options: &ReadOptions) -> Result<ReadOutcome, FormatError> {
    parse(&mut FileReader::open(path, FORMAT)?, options)
}

fn parse<S: Source>(r: &mut S, options: &ReadOptions) -> Result<ReadOutcome, FormatError> {
    let total = r.remaining();
    let sig = r.bytes(4, "header")?;
    if sig != b"HAIR" && sig != b"hair" {
        return Err(FormatError::BadSignature {
            format: FORMAT,
            found: String::from_utf8_lossy(sig).into_owned(),
            expected: "\"HAIR\"",
        });
    }
    if total < HEADER_BYTES {
        return Err(FormatError::Truncated {
            format: FORMAT,
            what: "header",
            offset: 0,
            needed: HEADER_BYTES,
            available: total,
        });
    }
    let hair_count = r.read_u32("header")?;
    let point_count = r.read_u32("header")?;
    let bits = r.read_u32("header")?;
    let default_segments = r.read_u32("header")?;
    let default_thickness = r.read_f32("header")?;
    let _default_transparency = r.read_f32("header")?;
    let default_color = Vec3::new(
        r.read_f32("header")?,
        r.read_f32("header")?,
        r.read_f32("header")?,
    );
    r.skip(88, "header")?;
    if bits & BIT_POINTS == 0 {
        return Err(FormatError::Unsupported {
            format: FORMAT,
            feature: "a file without a points array has no geometry".into(),
        });
    }
    let strands = if bits & BIT_SEGMENTS != 0 {
        r.count(i64::from(hair_count), 2, "hair count")?
    } else {
        // Every strand has the default segment count: each needs ≥ 12 bytes of points.
        r.count(i64::from(hair_count), 12, "hair count")?
    };
    let mut counts = Vec::with_capacity(strands);
    if bits & BIT_SEGMENTS != 0 {
        let seg = r.bytes(strands * 2, "segments array")?;
        counts.extend(
            seg.chunks_exact(2)
                .map(|c| usize::from(u16::from_le_bytes([c[0], c[1]])) + 1),
        );
    } else {
        let per = u64::from(default_segments) + 1;
        if per > MAX_POINTS_PER_STRAND as u64 {
            return Err(FormatError::Inconsistent {
                format: FORMAT,
                message: format!(
                    "default segment count {default_segments} exceeds the 16-bit limit 65535"
                ),
            });
        }
        counts.resize(strands, per as usize);
    }
    let total: u64 = counts.iter().map(|&c| c as u64).sum();
    if total != u64::from(point_count) {
        return Err(FormatError::Inconsistent {
            format: FORMAT,
            message: format!(
                "the header says {point_count} points but the {strands} strands have {total} (segments + 1 each)"
            ),
        });
    }
    let n = r.count(i64::from(point_count), 12, "point count")?;
    let mut points = Vec::new();
    r.read_vec3s(n, "points array", &mut points)?;
    let point_width = if bits & BIT_THICKNESS != 0 {
        Some(r.read_f32s(n, "thickness array")?)
    } else {
        None
    };
    if bits & BIT_TRANSPARENCY != 0 {
        r.skip(n * 4, "transparency array")?;
    }
    let point_color = if bits & BIT_COLORS != 0 {
        let mut c = Vec::new();
        r.read_vec3s(n, "colors array", &mut c)?;
        Some(c)
    } else {
        None
    };
    // Like the reference reader, stop after the last flagged array: bytes after it are ignored.
    let _ = default_color;
    RawStrands {
        points,
        counts,
        default_width: Some(default_thickness),
        point_width,
        point_color,
        ..RawStrands::default()
    }
    .finish(FORMAT, options)
}

/// Writes a `.hair` file: segments and points always; thickness when widths vary (per point or per
/// strand), otherwise the default thickness; colours when the groom has them.
///
/// Fails with [`FormatError::Unsupported`] for a strand of more than
/// [`MAX_POINTS_PER_STRAND`] points or more than `u32::MAX` points in all.
pub fn write<W: Write>(groom: &Groom, writer: W) -> Result<(), FormatError> {
    let strands = u32::try_from(groom.strand_count()).map_err(|_| FormatError::Unsupported {
        format: FORMAT,
        feature: "more than 2^32 - 1 strands".into(),
    })?;
    let points = u32::try_from(groom.point_count()).map_err(|_| FormatError::Unsupported {
        format: FORMAT,
        feature: "more than 2^32 - 1 points".into(),
    })?;
    if let Some(s) = groom.strands().find(|s| s.len() > MAX_POINTS_PER_STRAND) {
        return Err(FormatError::Unsupported {
            format: FORMAT,
            feature: format!(
                "strand {} has {} points; the format allows at most {MAX_POINTS_PER_STRAND} (resample it)",
                s.index,
                s.len()
            ),
        });
    }
    let constant = constant_width(groom);
    let mut bits = BIT_SEGMENTS | BIT_POINTS;
    if constant.is_none() {
        bits |= BIT_THICKNESS;
    }
    if groom.point_colors().is_some() {
        bits |= BIT_COLORS;
    }
    let default_segments = groom.strand(0).map_or(0, |s| s.len() as u32 - 1);
    let mut w = ChunkWriter::new(writer);
    w.bytes(b"HAIR")?;
    w.u32(strands)?;
    w.u32(points)?;
    w.u32(bits)?;
    w.u32(default_segments)?;
    w.f32(constant.unwrap_or_else(|| groom.widths().first().copied().unwrap_or(0.0)))?;
    w.f32(0.0)?;
    for _ in 0..3 {
        w.f32(0.5)?;
    }
    let mut info = [0u8; 88];
    info[..INFO.len()].copy_from_slice(INFO);
    w.bytes(&info)?;
    let mut segments = Vec::with_capacity(2 * groom.strand_count());
    for win in groom.offsets().windows(2) {
        // Proven above: len ≤ 65536, so len − 1 fits in u16.
        segments.extend_from_slice(&((win[1] - win[0] - 1) as u16).to_le_bytes());
    }
    w.bytes(&segments)?;
    w.vec3s(groom.points())?;
    if constant.is_none() {
        match groom.point_widths() {
            Some(pw) => w.f32s(pw)?,
            None => {
                for (win, &width) in groom.offsets().windows(2).zip(groom.widths()) {
                    w.f32_repeated(width, win[1] - win[0])?;
                }
            }
        }
    }
    if let Some(c) = groom.point_colors() {
        w.vec3s(c)?;
    }
    w.finish()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{GroomBuilder, StrandAttributes};

    /// Strands of 2, 7 and 3 × 40 000 points (1.4 MB of points: more than one 1 MiB read piece),
    /// per-point widths and colours.
    fn groom() -> Groom {
        let mut b = GroomBuilder::new();
        for (s, n) in [2usize, 7, 40_000, 40_000, 40_000].into_iter().enumerate() {
            let pts: Vec<Vec3> = (0..n)
                .map(|k| Vec3::new(s as f32, k as f32 * 1e-4, (k as f32 * 0.01).sin()))
                .collect();
            let widths: Vec<f32> = (0..n).map(|k| 1e-4 - (k % 50) as f32 * 1e-6).collect();
            let colors: Vec<Vec3> = (0..n).map(|k| Vec3::splat((k % 7) as f32 / 7.0)).collect();
            b.push_strand_full(
                &pts,
                StrandAttributes::default(),
                Some(&widths),
                Some(&colors),
            );
        }
        b.build().unwrap()
    }

    #[test]
    fn file_reader_matches_memory_reader_and_its_errors() {
        let g = groom();
        let mut bytes = Vec::new();
        write(&g, &mut bytes).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("g.hair");
        std::fs::write(&path, &bytes).unwrap();
        let from_file = read_file(&path, &ReadOptions::default()).unwrap();
        assert!(from_file == read_with(&bytes, &ReadOptions::default()).unwrap());
        // What the format keeps (not guides, origins, root UVs).
        let same = |h: &Groom| {
            h.points() == g.points()
                && h.offsets() == g.offsets()
                && h.point_widths() == g.point_widths()
                && h.point_colors() == g.point_colors()
        };
        assert!(same(&from_file.groom));
        // Truncated anywhere (header, segments, points in the first or second piece, widths,
        // colours): the same error from both readers.
        let n = bytes.len();
        for cut in [0, 3, 4, 100, 130, 140, 5000, 1 << 20, (1 << 20) + 5, n - 1] {
            let short = &bytes[..cut];
            std::fs::write(&path, short).unwrap();
            let a = read_file(&path, &ReadOptions::default()).unwrap_err();
            let b = read_with(short, &ReadOptions::default()).unwrap_err();
            assert_eq!(a.to_string(), b.to_string(), "cut at {cut}");
            assert!(
                matches!(
                    a,
                    FormatError::Truncated { .. } | FormatError::BadCount { .. }
                ),
                "cut at {cut}: {a}"
            );
        }
        // Bytes after the last array are ignored by both.
        let mut long = bytes.clone();
        long.extend_from_slice(b"trailing");
        std::fs::write(&path, &long).unwrap();
        assert!(same(
            &read_file(&path, &ReadOptions::default()).unwrap().groom
        ));
        let missing = dir.path().join("missing.hair");
        assert!(matches!(
            read_file(&missing, &ReadOptions::default()),
            Err(FormatError::File { .. })
        ));
    }
}
