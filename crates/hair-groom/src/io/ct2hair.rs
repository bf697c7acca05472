//! CT2Hair `.bin` strands (Shen et al., "CT2Hair: High-Fidelity 3D Hair Modeling using Computed
//! Tomography").
//!
//! Layout, little-endian: `i32` strand count `S`, then per strand `i32` point count `n` followed by
//! `n × 7 f32`: position `x y z`, tangent `tx ty tz`, label. On read the tangent and label are
//! ignored (tangents are recomputed from the polyline where needed). On write the tangent is the
//! unit forward difference `(p_{k+1} − p_k)/‖·‖` (backward at the tip; zero for a zero-length
//! segment) and the label is 0.

use std::io::Write;

use glam::Vec3;

use super::usc::{read_strided, write_i32_counted};
use super::{FormatError, ReadOptions, ReadOutcome};
use crate::groom::Groom;

const FORMAT: &str = "CT2Hair .bin";

/// Reads a `.bin` file (strict: short strands are an error).
pub fn read(bytes: &[u8]) -> Result<Groom, FormatError> {
    read_with(bytes, &ReadOptions::default()).map(|o| o.groom)
}

/// Reads a `.bin` file with options.
pub fn read_with(bytes: &[u8], options: &ReadOptions) -> Result<ReadOutcome, FormatError> {
    read_strided(bytes, options, FORMAT, 7)
}

/// Writes a `.bin` file: positions, forward-difference tangents, label 0.
pub fn write<W: Write>(groom: &Groom, writer: W) -> Result<(), FormatError> {
    write_i32_counted(groom, writer, FORMAT, |w, p| {
        for k in 0..p.len() {
            let t = if k + 1 < p.len() {
                p[k + 1] - p[k]
            } else {
                p[k] - p[k - 1]
            };
            w.vec3(p[k])?;
            w.vec3(t.normalize_or(Vec3::ZERO))?;
            w.f32(0.0)?;
        }
        Ok(())
    })
}
