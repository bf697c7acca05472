//! Strand file formats: read and write, little-endian, typed errors, never a panic on bad bytes.
//!
//! | extension | format | module | keeps |
//! | --- | --- | --- | --- |
//! | `.hair` | Cem Yuksel HAIR (128-byte header + arrays) | [`hair`] | points, widths (thickness), colours |
//! | `.data` | USC-HairSalon (i32 count, per strand i32 n + n×3 f32) | [`usc`] | points |
//! | `.bin` | CT2Hair (i32 count, per strand i32 n + n×7 f32: xyz, tangent, label) | [`ct2hair`] | points |
//! | `.ply` | PLY line set (`vertex` + `edge` elements), ascii or binary | [`ply`] | points, widths, colours, strand attributes |
//! | `.obj` | Wavefront OBJ `v` + `l` lines | [`obj`] | points |
//! | `.usda` | USD text layer, `BasisCurves` (linear) | [`usda`] | everything |
//! | `.abc` | Alembic (Ogawa) curves with Unreal groom attributes (cm, +Y up) | [`crate::alembic`] | points, widths, guides, origins, root UVs |
//! | `.glb` | glTF 2.0 binary, one `LINES` primitive (write only: for viewers) | [`glb`] | points, colours, guides, origins, root-to-tip parameter |
//!
//! Readers take the whole file as bytes (`&[u8]`) so they can be fuzzed and never allocate more than
//! the file can hold: every count read from a file is checked against the bytes that remain before
//! anything is reserved. Writers take any [`std::io::Write`]. [`read_groom`] / [`write_groom`]
//! dispatch on the extension; [`write_groom`] writes a temporary file and renames it into place.
//!
//! No format stores units: positions are read and written as they are (metres in this project),
//! except `.usda`, whose `metersPerUnit` and `upAxis` are honoured on read and written as 1 and "Y".
//! Imported strands get [`StrandOrigin::Synthetic`] and no guide flag unless the file says otherwise.

pub(crate) mod bytes;
pub mod ct2hair;
pub mod glb;
pub mod hair;
pub mod obj;
pub mod ply;
pub mod usc;
pub mod usda;

use std::path::{Path, PathBuf};

use glam::{Vec2, Vec3};
use serde::{Deserialize, Serialize};

use crate::groom::{DEFAULT_WIDTH, Groom, GroomError, GroomParts, StrandOrigin};

/// A strand file format.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Format {
    /// Cem Yuksel `.hair`.
    Hair,
    /// USC-HairSalon `.data`.
    UscData,
    /// CT2Hair `.bin`.
    Ct2HairBin,
    /// PLY line set `.ply` (written as binary little-endian).
    Ply,
    /// Wavefront OBJ `.obj` with `l` lines.
    Obj,
    /// USD text layer `.usda` with `BasisCurves`.
    Usda,
    /// Alembic `.abc` (provided by [`crate::alembic`]).
    Alembic,
    /// glTF 2.0 binary `.glb` line set (written only; see [`glb`]).
    Glb,
}

/// `bytes` as UTF-8 text, or [`FormatError::Parse`] at the line of the first invalid byte.
pub(crate) fn utf8_text<'a>(bytes: &'a [u8], format: &'static str) -> Result<&'a str, FormatError> {
    std::str::from_utf8(bytes).map_err(|e| FormatError::Parse {
        format,
        line: bytes[..e.valid_up_to()]
            .iter()
            .filter(|&&b| b == b'\n')
            .count()
            + 1,
        message: "not UTF-8 text".into(),
    })
}

impl Format {
    /// Every format, in table order.
    pub const ALL: [Format; 8] = [
        Format::Hair,
        Format::UscData,
        Format::Ct2HairBin,
        Format::Ply,
        Format::Obj,
        Format::Usda,
        Format::Alembic,
        Format::Glb,
    ];

    /// The file extension, without the dot.
    pub fn extension(self) -> &'static str {
        match self {
            Format::Hair => "hair",
            Format::UscData => "data",
            Format::Ct2HairBin => "bin",
            Format::Ply => "ply",
            Format::Obj => "obj",
            Format::Usda => "usda",
            Format::Alembic => "abc",
            Format::Glb => "glb",
        }
    }

    /// A short human name used in error messages.
    pub fn name(self) -> &'static str {
        match self {
            Format::Hair => "HAIR",
            Format::UscData => "USC-HairSalon .data",
            Format::Ct2HairBin => "CT2Hair .bin",
            Format::Ply => "PLY",
            Format::Obj => "OBJ",
            Format::Usda => "USDA",
            Format::Alembic => "Alembic",
            Format::Glb => "glTF",
        }
    }

    /// The format for a path's extension (case-insensitive).
    pub fn from_path(path: &Path) -> Result<Format, FormatError> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .unwrap_or_default();
        Format::ALL
            .into_iter()
            .find(|f| f.extension() == ext)
            .ok_or_else(|| FormatError::UnknownExtension {
                path: path.to_path_buf(),
            })
    }
}

/// What to do with strands of fewer than two points found in a file (some datasets, e.g.
/// USC-HairSalon, store single-point placeholder strands).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum ShortStrands {
    /// Fail with [`FormatError::InvalidGroom`] (the default: nothing is dropped silently).
    #[default]
    Reject,
    /// Drop them and count them in [`ReadOutcome::dropped_short_strands`].
    Drop,
}

/// Options for reading.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct ReadOptions {
    /// Strands with fewer than two points.
    pub short_strands: ShortStrands,
}

impl ReadOptions {
    /// Sets [`ReadOptions::short_strands`].
    pub fn with_short_strands(mut self, short_strands: ShortStrands) -> Self {
        self.short_strands = short_strands;
        self
    }
}

/// A groom read from a file, with what the reader had to leave out.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub struct ReadOutcome {
    /// The groom.
    pub groom: Groom,
    /// Strands of fewer than two points dropped under [`ShortStrands::Drop`].
    pub dropped_short_strands: usize,
}

/// Why a file could not be read or written. Variants name the format, the part of the file and
/// the numbers involved.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FormatError {
    /// Opening, reading, writing or renaming a file failed.
    #[error("{}: {source}", path.display())]
    File {
        /// The file.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// Writing to a stream failed.
    #[error("write failed: {0}")]
    Io(#[from] std::io::Error),
    /// The extension names no known format.
    #[error(
        "{}: unknown strand file extension; use .hair, .data, .bin, .ply, .obj, .usda or .abc (or .glb to write)",
        path.display()
    )]
    UnknownExtension {
        /// The path.
        path: PathBuf,
    },
    /// The file ends before `what` is complete.
    #[error(
        "{format}: file truncated in {what} at byte {offset}: need {needed} bytes, {available} left"
    )]
    Truncated {
        /// Format name.
        format: &'static str,
        /// The part being read.
        what: &'static str,
        /// Byte offset where it starts.
        offset: usize,
        /// Bytes needed.
        needed: usize,
        /// Bytes available.
        available: usize,
    },
    /// The file does not start with the format's signature.
    #[error("{format}: bad signature {found:?}; expected {expected}")]
    BadSignature {
        /// Format name.
        format: &'static str,
        /// What the file starts with (lossy text).
        found: String,
        /// What was expected.
        expected: &'static str,
    },
    /// A count in the file is negative or larger than the rest of the file can hold.
    #[error(
        "{format}: {what} = {count} is impossible: the remaining {available} bytes hold at most {max}"
    )]
    BadCount {
        /// Format name.
        format: &'static str,
        /// Which count.
        what: &'static str,
        /// The count as read.
        count: i64,
        /// Most the file could hold.
        max: u64,
        /// Bytes left.
        available: usize,
    },
    /// Two parts of the file disagree.
    #[error("{format}: inconsistent file: {message}")]
    Inconsistent {
        /// Format name.
        format: &'static str,
        /// What disagrees.
        message: String,
    },
    /// Bytes remain after the last array.
    #[error(
        "{format}: {extra} unexpected bytes after the data at byte {offset} (wrong format or corrupt file)"
    )]
    TrailingBytes {
        /// Format name.
        format: &'static str,
        /// Where they start.
        offset: usize,
        /// How many.
        extra: usize,
    },
    /// A text file has a syntax error.
    #[error("{format}: line {line}: {message}")]
    Parse {
        /// Format name.
        format: &'static str,
        /// 1-based line.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// The file uses a feature this reader does not support, or the groom has something the format
    /// cannot store.
    #[error("{format}: unsupported: {feature}")]
    Unsupported {
        /// Format name.
        format: &'static str,
        /// The feature.
        feature: String,
    },
    /// The data parsed but does not make a valid groom (NaN point, one-point strand, negative width).
    #[error("{format}: {source}")]
    InvalidGroom {
        /// Format name.
        format: &'static str,
        /// The validation error.
        #[source]
        source: GroomError,
    },
}

/// Reads a groom, choosing the format from the extension. Strict: see [`read_groom_with`].
pub fn read_groom(path: impl AsRef<Path>) -> Result<Groom, FormatError> {
    read_groom_with(path, &ReadOptions::default()).map(|o| o.groom)
}

/// Reads a groom with options, choosing the format from the extension.
pub fn read_groom_with(
    path: impl AsRef<Path>,
    options: &ReadOptions,
) -> Result<ReadOutcome, FormatError> {
    let path = path.as_ref();
    let format = Format::from_path(path)?;
    if format == Format::Hair {
        // Streamed: the arrays are decoded from 1 MiB pieces into the groom's own.
        return hair::read_file(path, options);
    }
    let bytes = std::fs::read(path).map_err(|source| FormatError::File {
        path: path.to_path_buf(),
        source,
    })?;
    read_groom_bytes(format, &bytes, options)
}

/// Reads a groom of the given format from memory.
pub fn read_groom_bytes(
    format: Format,
    bytes: &[u8],
    options: &ReadOptions,
) -> Result<ReadOutcome, FormatError> {
    match format {
        Format::Hair => hair::read_with(bytes, options),
        Format::UscData => usc::read_with(bytes, options),
        Format::Ct2HairBin => ct2hair::read_with(bytes, options),
        Format::Ply => ply::read_with(bytes, options),
        Format::Obj => obj::read_with(bytes, options),
        Format::Usda => usda::read_with(bytes, options),
        Format::Alembic => {
            let groom = crate::alembic::groom_from_abc_bytes(bytes).map_err(alembic_error)?;
            Ok(ReadOutcome {
                groom,
                dropped_short_strands: 0,
            })
        }
        Format::Glb => Err(FormatError::Unsupported {
            format: Format::Glb.name(),
            feature: "reading strands from .glb (it is written for viewers; read the groom from \
                      its .hair, .abc, .usda or .ply)"
                .into(),
        }),
    }
}

/// Writes a groom in the given format to a stream.
pub fn write_groom_to<W: std::io::Write>(
    format: Format,
    groom: &Groom,
    writer: W,
) -> Result<(), FormatError> {
    match format {
        Format::Hair => hair::write(groom, writer),
        Format::UscData => usc::write(groom, writer),
        Format::Ct2HairBin => ct2hair::write(groom, writer),
        Format::Ply => ply::write(groom, writer, ply::PlyEncoding::BinaryLittleEndian),
        Format::Obj => obj::write(groom, writer),
        Format::Usda => usda::write(groom, writer),
        Format::Alembic => {
            let bytes =
                crate::alembic::groom_to_abc_bytes(groom, &crate::alembic::AbcOptions::default())
                    .map_err(alembic_error)?;
            let mut writer = writer;
            writer.write_all(&bytes).map_err(FormatError::Io)
        }
        Format::Glb => glb::write(groom, writer),
    }
}

/// Alembic errors carry their own byte-level detail; they are reported as an inconsistent file.
fn alembic_error(e: crate::alembic::AlembicError) -> FormatError {
    FormatError::Inconsistent {
        format: Format::Alembic.name(),
        message: e.to_string(),
    }
}

/// Writes a groom to `path`, choosing the format from the extension. The file is written to a
/// temporary sibling and renamed into place, so a reader never sees a half-written file (the file
/// is not fsynced).
pub fn write_groom(path: impl AsRef<Path>, groom: &Groom) -> Result<(), FormatError> {
    let path = path.as_ref();
    let format = Format::from_path(path)?;
    let file_err = |path: &Path| {
        let path = path.to_path_buf();
        move |source| FormatError::File { path, source }
    };
    let mut tmp_name = path.file_name().unwrap_or_default().to_os_string();
    tmp_name.push(format!(".tmp-{}", std::process::id()));
    let tmp = path.with_file_name(tmp_name);
    let result = (|| {
        let file = std::fs::File::create(&tmp).map_err(file_err(&tmp))?;
        let mut w = std::io::BufWriter::with_capacity(1 << 20, file);
        write_groom_to(format, groom, &mut w)?;
        let file = w.into_inner().map_err(|e| FormatError::File {
            path: tmp.clone(),
            source: e.into_error(),
        })?;
        // No fsync: the rename makes the file appear whole to readers; durability across a
        // power cut is the caller's business (fsync costs more than the write for 100 MB).
        drop(file);
        std::fs::rename(&tmp, path).map_err(file_err(path))
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Strands as parsed from a file, before validation: the common back end of every reader.
#[derive(Debug, Default)]
pub(crate) struct RawStrands {
    pub points: Vec<Vec3>,
    /// Points per strand.
    pub counts: Vec<usize>,
    /// Per-strand widths; `None` means `default_width` for all.
    pub width: Option<Vec<f32>>,
    pub default_width: Option<f32>,
    pub point_width: Option<Vec<f32>>,
    pub point_color: Option<Vec<Vec3>>,
    pub root_uv: Option<Vec<Vec2>>,
    pub guide: Option<Vec<bool>>,
    pub origin: Option<Vec<StrandOrigin>>,
}

impl RawStrands {
    /// Drops (or rejects) short strands, collapses per-point widths that are constant within every
    /// strand into strand widths, and validates.
    pub fn finish(
        mut self,
        format: &'static str,
        options: &ReadOptions,
    ) -> Result<ReadOutcome, FormatError> {
        let total: usize = self.counts.iter().sum();
        if total != self.points.len() {
            return Err(FormatError::Inconsistent {
                format,
                message: format!(
                    "strand point counts sum to {total} but {} points were read",
                    self.points.len()
                ),
            });
        }
        let strands = self.counts.len();
        let mut dropped = 0;
        if options.short_strands == ShortStrands::Drop && self.counts.iter().any(|&c| c < 2) {
            let keep: Vec<bool> = self.counts.iter().map(|&c| c >= 2).collect();
            dropped = keep.iter().filter(|&&k| !k).count();
            let point_keep: Vec<bool> = self
                .counts
                .iter()
                .zip(&keep)
                .flat_map(|(&c, &k)| std::iter::repeat_n(k, c))
                .collect();
            fn retain<T>(v: &mut Vec<T>, keep: &[bool]) {
                let mut i = 0;
                v.retain(|_| {
                    let k = keep.get(i).copied().unwrap_or(true);
                    i += 1;
                    k
                });
            }
            retain(&mut self.points, &point_keep);
            retain(&mut self.counts, &keep);
            if let Some(w) = &mut self.width {
                retain(w, &keep);
            }
            if let Some(w) = &mut self.point_width {
                retain(w, &point_keep);
            }
            if let Some(c) = &mut self.point_color {
                retain(c, &point_keep);
            }
            if let Some(u) = &mut self.root_uv {
                retain(u, &keep);
            }
            if let Some(g) = &mut self.guide {
                retain(g, &keep);
            }
            if let Some(o) = &mut self.origin {
                retain(o, &keep);
            }
        }
        let strands_now = strands - dropped;
        let mut offsets = Vec::with_capacity(strands_now + 1);
        offsets.push(0usize);
        let mut acc = 0usize;
        for &c in &self.counts {
            acc += c;
            offsets.push(acc);
        }
        let default_width = self.default_width.unwrap_or(DEFAULT_WIDTH);
        let explicit_width = self.width.is_some();
        let mut width = self
            .width
            .unwrap_or_else(|| vec![default_width; strands_now]);
        let mut point_width = self.point_width;
        if let Some(pw) = &point_width
            && pw.len() == acc
            && width.len() == strands_now
        {
            // Without stored strand widths, a strand's width is its root's width.
            if !explicit_width {
                for (s, w) in offsets.windows(2).enumerate() {
                    if w[1] > w[0] {
                        width[s] = pw[w[0]];
                    }
                }
            }
            // Per-point widths equal to their strand's width everywhere carry nothing more.
            let redundant = offsets
                .windows(2)
                .enumerate()
                .all(|(s, w)| pw[w[0]..w[1]].iter().all(|&x| x == width[s]));
            if redundant {
                point_width = None;
            }
        }
        let parts = GroomParts {
            points: self.points,
            offsets,
            width,
            guide: self.guide.unwrap_or_else(|| vec![false; strands_now]),
            origin: self
                .origin
                .unwrap_or_else(|| vec![StrandOrigin::Synthetic; strands_now]),
            root_uv: self.root_uv,
            point_width,
            point_color: self.point_color,
        };
        let groom =
            Groom::new(parts).map_err(|source| FormatError::InvalidGroom { format, source })?;
        Ok(ReadOutcome {
            groom,
            dropped_short_strands: dropped,
        })
    }
}

/// Whether every strand has the same width and no per-point widths are stored.
pub(crate) fn constant_width(groom: &Groom) -> Option<f32> {
    if groom.point_widths().is_some() {
        return None;
    }
    let w = groom.widths();
    match w.first() {
        Some(&first) if w.iter().all(|&x| x == first) => Some(first),
        None => Some(DEFAULT_WIDTH),
        _ => None,
    }
}
