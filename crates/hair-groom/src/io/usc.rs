//! USC-HairSalon `.data` strands (Hu et al., "Single-View Hair Modeling Using A Hairstyle Database").
//!
//! Layout, little-endian: `i32` strand count `S`, then per strand `i32` point count `n` followed by
//! `n × (f32 x, f32 y, f32 z)`. Nothing else: widths, guides, origins and UVs are not stored. The
//! dataset stores single-point placeholder strands; read them with [`ShortStrands::Drop`].
//!
//! [`ShortStrands::Drop`]: super::ShortStrands::Drop

use std::io::Write;

use glam::Vec3;

use super::bytes::{ChunkWriter, Reader, Source};
use super::{FormatError, RawStrands, ReadOptions, ReadOutcome};
use crate::groom::Groom;

const FORMAT: &str = "USC-HairSalon .data";

/// Reads a `.data` file (strict: short strands are an error).
pub fn read(bytes: &[u8]) -> Result<Groom, FormatError> {
    read_with(bytes, &ReadOptions::default()).map(|o| o.groom)
}

/// Reads a `.data` file with options.
pub fn read_with(bytes: &[u8], options: &ReadOptions) -> Result<ReadOutcome, FormatError> {
    read_strided(bytes, options, FORMAT, 3)
}

/// Shared reader for the `i32 S; S × (i32 n; n × stride f32)` layouts (`.data`, CT2Hair `.bin`):
/// keeps the first three floats of each point.
pub(crate) fn read_strided(
    bytes: &[u8],
    options: &ReadOptions,
    format: &'static str,
    stride: usize,
) -> Result<ReadOutcome, FormatError> {
    let mut r = Reader::new(bytes, format);
    let count = r.i32("strand count")?;
    // Each strand needs at least its 4-byte point count.
    let strands = r.count(i64::from(count), 4, "strand count")?;
    let mut counts = Vec::with_capacity(strands);
    let mut points = Vec::new();
    let point_bytes = 4 * stride;
    for _ in 0..strands {
        let n = r.i32("strand point count")?;
        let n = r.count(i64::from(n), point_bytes, "strand point count")?;
        let data = r.take(n * point_bytes, "strand points")?;
        points.reserve(n);
        points.extend(data.chunks_exact(point_bytes).map(|c| {
            glam::Vec3::new(
                f32::from_le_bytes([c[0], c[1], c[2], c[3]]),
                f32::from_le_bytes([c[4], c[5], c[6], c[7]]),
                f32::from_le_bytes([c[8], c[9], c[10], c[11]]),
            )
        }));
        counts.push(n);
    }
    r.finish()?;
    RawStrands {
        points,
        counts,
        ..RawStrands::default()
    }
    .finish(format, options)
}

/// Checks that the groom fits the `i32` counts of the strided formats.
pub(crate) fn check_i32_counts(groom: &Groom, format: &'static str) -> Result<(), FormatError> {
    let too_big = |what: &str| FormatError::Unsupported {
        format,
        feature: format!("{what} beyond i32::MAX"),
    };
    i32::try_from(groom.strand_count()).map_err(|_| too_big("strand count"))?;
    if groom.strands().any(|s| i32::try_from(s.len()).is_err()) {
        return Err(too_big("points per strand"));
    }
    Ok(())
}

/// Writes a `.data` file (positions only).
pub fn write<W: Write>(groom: &Groom, writer: W) -> Result<(), FormatError> {
    write_i32_counted(groom, writer, FORMAT, |w, points| w.vec3s(points))
}

/// Writes the layout `.data` and `.bin` share: the strand count, then per strand its point
/// count (both `i32`, checked to fit) and `point` of its points.
pub(crate) fn write_i32_counted<W: Write>(
    groom: &Groom,
    writer: W,
    format: &'static str,
    mut point: impl FnMut(&mut ChunkWriter<W>, &[Vec3]) -> std::io::Result<()>,
) -> Result<(), FormatError> {
    check_i32_counts(groom, format)?;
    let mut w = ChunkWriter::new(writer);
    // Counts proven to fit in i32 above.
    w.i32(groom.strand_count() as i32)?;
    for s in groom.strands() {
        w.i32(s.len() as i32)?;
        point(&mut w, s.points)?;
    }
    w.finish()?;
    Ok(())
}
