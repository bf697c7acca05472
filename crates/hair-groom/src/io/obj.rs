//! Wavefront OBJ polylines (`.obj`): `v x y z` vertices and `l i j k …` lines.
//!
//! Each `l` statement is one strand, root first. Indices are 1-based; negative indices count back
//! from the last vertex read; `i/t` forms keep the vertex part. Consecutive `l` statements where the
//! first index of one equals the last index of the previous are joined (exporters such as Blender
//! write one `l a b` per edge). Every other statement (`vn`, `vt`, `o`, `g`, `f`, …) is ignored.
//! Only positions are stored; values are written with Rust's shortest round-trip formatting, so
//! positions round-trip exactly.

use std::io::Write;

use glam::Vec3;

use super::bytes::ChunkWriter;
use super::{FormatError, RawStrands, ReadOptions, ReadOutcome};
use crate::groom::Groom;

const FORMAT: &str = "OBJ";

/// Reads OBJ polylines (strict: short strands are an error).
pub fn read(bytes: &[u8]) -> Result<Groom, FormatError> {
    read_with(bytes, &ReadOptions::default()).map(|o| o.groom)
}

/// Reads OBJ polylines with options.
pub fn read_with(bytes: &[u8], options: &ReadOptions) -> Result<ReadOutcome, FormatError> {
    let text = super::utf8_text(bytes, FORMAT)?;
    let err = |line: usize, message: String| FormatError::Parse {
        format: FORMAT,
        line,
        message,
    };
    let mut verts: Vec<Vec3> = Vec::new();
    // Strands as index lists into `verts` (flattened with counts).
    let mut idx: Vec<usize> = Vec::new();
    let mut counts: Vec<usize> = Vec::new();
    let mut last_end: Option<usize> = None;
    for (i, line) in text.lines().enumerate() {
        let ln = i + 1;
        let line = line.split('#').next().unwrap_or("");
        let mut tok = line.split_ascii_whitespace();
        match tok.next() {
            Some("v") => {
                let mut c = [0.0f32; 3];
                for v in &mut c {
                    *v = tok
                        .next()
                        .and_then(|t| t.parse::<f32>().ok())
                        .ok_or_else(|| err(ln, "a v statement needs three numbers".into()))?;
                }
                verts.push(Vec3::from_array(c));
            }
            Some("l") => {
                let mut line_idx = Vec::new();
                for t in tok {
                    let v = t.split('/').next().unwrap_or("");
                    let k: i64 = v
                        .parse()
                        .map_err(|_| err(ln, format!("bad vertex index {t:?}")))?;
                    let n = verts.len() as i64;
                    let resolved = if k > 0 { k - 1 } else { n + k };
                    if k == 0 || resolved < 0 || resolved >= n {
                        return Err(err(
                            ln,
                            format!("vertex index {k} out of range (1..={n} or negative)"),
                        ));
                    }
                    line_idx.push(resolved as usize);
                }
                if line_idx.is_empty() {
                    return Err(err(ln, "an l statement needs at least one index".into()));
                }
                let first = line_idx[0];
                let end = line_idx[line_idx.len() - 1];
                if last_end == Some(first) && line_idx.len() >= 2 {
                    // Continue the previous strand.
                    idx.extend_from_slice(&line_idx[1..]);
                    *counts.last_mut().expect("last_end implies a strand") += line_idx.len() - 1;
                } else {
                    counts.push(line_idx.len());
                    idx.extend_from_slice(&line_idx);
                }
                last_end = Some(end);
            }
            _ => {}
        }
    }
    RawStrands {
        points: idx.iter().map(|&i| verts[i]).collect(),
        counts,
        ..RawStrands::default()
    }
    .finish(FORMAT, options)
}

/// Writes OBJ polylines: one `v` per point, one `l` per strand.
pub fn write<W: Write>(groom: &Groom, writer: W) -> Result<(), FormatError> {
    let mut w = ChunkWriter::new(writer);
    w.bytes(b"# hairgen hair-groom strands; units: metres, +Y up\n")?;
    let mut line = String::new();
    for p in groom.points() {
        line.clear();
        line.push_str(&format!("v {} {} {}\n", p.x, p.y, p.z));
        w.bytes(line.as_bytes())?;
    }
    for win in groom.offsets().windows(2) {
        line.clear();
        line.push('l');
        for k in win[0]..win[1] {
            line.push_str(&format!(" {}", k + 1));
        }
        line.push('\n');
        w.bytes(line.as_bytes())?;
    }
    w.finish()?;
    Ok(())
}
