//! Bounds-checked little-endian reading and chunked writing of binary arrays.
//!
//! Reading has two sources behind one trait, [`Source`]: a byte slice ([`Reader`], what the fuzz
//! targets and `read_groom_bytes` use) and a file read in 1 MiB pieces ([`FileReader`], so that a
//! 100 MB array is decoded straight into its final `Vec` without a second whole-file buffer).

use std::io::{Read, Write};
use std::path::{Path, PathBuf};

use glam::Vec3;

use super::FormatError;

/// A cursor over a byte slice whose every read is bounds-checked into [`FormatError::Truncated`].
pub(crate) struct Reader<'a> {
    data: &'a [u8],
    pos: usize,
    format: &'static str,
}

impl<'a> Reader<'a> {
    pub fn new(data: &'a [u8], format: &'static str) -> Self {
        Self {
            data,
            pos: 0,
            format,
        }
    }

    pub fn remaining(&self) -> usize {
        self.data.len() - self.pos
    }

    pub fn take(&mut self, n: usize, what: &'static str) -> Result<&'a [u8], FormatError> {
        if n > self.remaining() {
            return Err(FormatError::Truncated {
                format: self.format,
                what,
                offset: self.pos,
                needed: n,
                available: self.remaining(),
            });
        }
        let s = &self.data[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }

    fn array<const N: usize>(&mut self, what: &'static str) -> Result<[u8; N], FormatError> {
        let s = self.take(N, what)?;
        let mut a = [0u8; N];
        a.copy_from_slice(s);
        Ok(a)
    }

    pub fn i32(&mut self, what: &'static str) -> Result<i32, FormatError> {
        Ok(i32::from_le_bytes(self.array(what)?))
    }

    /// Fails with [`FormatError::TrailingBytes`] unless everything was read.
    pub fn finish(&self) -> Result<(), FormatError> {
        if self.remaining() > 0 {
            return Err(FormatError::TrailingBytes {
                format: self.format,
                offset: self.pos,
                extra: self.remaining(),
            });
        }
        Ok(())
    }
}

/// Where binary readers take their bytes from: every read is bounds-checked against the bytes
/// that remain, and fails with [`FormatError::Truncated`] past the end.
pub(crate) trait Source {
    /// Format name for errors.
    fn format(&self) -> &'static str;
    /// Bytes consumed so far.
    fn position(&self) -> usize;
    /// Bytes left.
    fn remaining(&self) -> usize;
    /// The next `n` bytes.
    fn bytes(&mut self, n: usize, what: &'static str) -> Result<&[u8], FormatError>;
    /// Feeds the next `n` bytes to `f` in pieces whose lengths are multiples of `item` (`n` is a
    /// multiple of `item`).
    fn for_each_piece(
        &mut self,
        n: usize,
        item: usize,
        what: &'static str,
        f: &mut dyn FnMut(&[u8]),
    ) -> Result<(), FormatError>;

    /// `Ok` when `n` more bytes are there, [`FormatError::Truncated`] otherwise.
    fn check_available(&self, n: usize, what: &'static str) -> Result<(), FormatError> {
        if n > self.remaining() {
            return Err(FormatError::Truncated {
                format: self.format(),
                what,
                offset: self.position(),
                needed: n,
                available: self.remaining(),
            });
        }
        Ok(())
    }
    /// A little-endian `u32`.
    fn read_u32(&mut self, what: &'static str) -> Result<u32, FormatError> {
        let b = self.bytes(4, what)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }
    /// A little-endian `f32`.
    fn read_f32(&mut self, what: &'static str) -> Result<f32, FormatError> {
        Ok(f32::from_bits(self.read_u32(what)?))
    }
    /// Checks that `count` items of `item_bytes` each fit in the remaining bytes (so it is safe
    /// to reserve them), returning the count as usize.
    fn count(
        &self,
        count: i64,
        item_bytes: usize,
        what: &'static str,
    ) -> Result<usize, FormatError> {
        let max = (self.remaining() / item_bytes.max(1)) as u64;
        if count < 0 || count as u64 > max {
            return Err(FormatError::BadCount {
                format: self.format(),
                what,
                count,
                max,
                available: self.remaining(),
            });
        }
        Ok(count as usize)
    }
    /// Skips `n` bytes.
    fn skip(&mut self, n: usize, what: &'static str) -> Result<(), FormatError> {
        self.for_each_piece(n, 1, what, &mut |_| {})
    }
    /// Reads `n` little-endian f32 triples into `out` (reserving only after the bounds check).
    fn read_vec3s(
        &mut self,
        n: usize,
        what: &'static str,
        out: &mut Vec<Vec3>,
    ) -> Result<(), FormatError> {
        let bytes = n.saturating_mul(12);
        self.check_available(bytes, what)?;
        out.reserve(n);
        self.for_each_piece(bytes, 12, what, &mut |piece| {
            out.extend(piece.chunks_exact(12).map(|c| {
                Vec3::new(
                    f32::from_le_bytes([c[0], c[1], c[2], c[3]]),
                    f32::from_le_bytes([c[4], c[5], c[6], c[7]]),
                    f32::from_le_bytes([c[8], c[9], c[10], c[11]]),
                )
            }))
        })
    }
    /// Reads `n` little-endian f32.
    fn read_f32s(&mut self, n: usize, what: &'static str) -> Result<Vec<f32>, FormatError> {
        let bytes = n.saturating_mul(4);
        self.check_available(bytes, what)?;
        let mut out = Vec::with_capacity(n);
        self.for_each_piece(bytes, 4, what, &mut |piece| {
            out.extend(
                piece
                    .chunks_exact(4)
                    .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])),
            )
        })?;
        Ok(out)
    }
}

impl Source for Reader<'_> {
    fn format(&self) -> &'static str {
        self.format
    }
    fn position(&self) -> usize {
        self.pos
    }
    fn remaining(&self) -> usize {
        Reader::remaining(self)
    }
    fn bytes(&mut self, n: usize, what: &'static str) -> Result<&[u8], FormatError> {
        self.take(n, what)
    }
    fn for_each_piece(
        &mut self,
        n: usize,
        _item: usize,
        what: &'static str,
        f: &mut dyn FnMut(&[u8]),
    ) -> Result<(), FormatError> {
        f(self.take(n, what)?);
        Ok(())
    }
}

/// Size of the pieces [`FileReader`] reads (fits the L2 cache of common CPUs).
const READ_PIECE: usize = 1 << 20;

/// A file read front to back in pieces; the length is taken once when it is opened.
pub(crate) struct FileReader {
    file: std::fs::File,
    path: PathBuf,
    len: usize,
    pos: usize,
    buf: Vec<u8>,
    format: &'static str,
}

impl FileReader {
    pub fn open(path: &Path, format: &'static str) -> Result<FileReader, FormatError> {
        let file_err = |source| FormatError::File {
            path: path.to_path_buf(),
            source,
        };
        let file = std::fs::File::open(path).map_err(file_err)?;
        let len = file.metadata().map_err(file_err)?.len();
        let len = usize::try_from(len).map_err(|_| FormatError::Unsupported {
            format,
            feature: format!("a file of {len} bytes on this platform"),
        })?;
        Ok(FileReader {
            file,
            path: path.to_path_buf(),
            len,
            pos: 0,
            buf: Vec::new(),
            format,
        })
    }

    /// Reads exactly `n` bytes into `self.buf[..n]`.
    fn fill(&mut self, n: usize, what: &'static str) -> Result<(), FormatError> {
        if self.buf.len() < n {
            self.buf.resize(n, 0);
        }
        match self.file.read_exact(&mut self.buf[..n]) {
            Ok(()) => {
                self.pos += n;
                Ok(())
            }
            // The file shrank after it was opened.
            Err(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => {
                Err(FormatError::Truncated {
                    format: self.format,
                    what,
                    offset: self.pos,
                    needed: n,
                    available: 0,
                })
            }
            Err(source) => Err(FormatError::File {
                path: self.path.clone(),
                source,
            }),
        }
    }
}

impl Source for FileReader {
    fn format(&self) -> &'static str {
        self.format
    }
    fn position(&self) -> usize {
        self.pos
    }
    fn remaining(&self) -> usize {
        self.len.saturating_sub(self.pos)
    }
    fn bytes(&mut self, n: usize, what: &'static str) -> Result<&[u8], FormatError> {
        self.check_available(n, what)?;
        self.fill(n, what)?;
        Ok(&self.buf[..n])
    }
    fn for_each_piece(
        &mut self,
        n: usize,
        item: usize,
        what: &'static str,
        f: &mut dyn FnMut(&[u8]),
    ) -> Result<(), FormatError> {
        self.check_available(n, what)?;
        let item = item.max(1);
        let piece = (READ_PIECE / item).max(1) * item;
        let mut left = n;
        while left > 0 {
            let m = left.min(piece);
            self.fill(m, what)?;
            f(&self.buf[..m]);
            left -= m;
        }
        Ok(())
    }
}

/// Buffers small little-endian writes into 1 MiB chunks (the size of the `BufWriter` that
/// [`super::write_groom`] wraps the file in, so full chunks go straight to the file).
pub(crate) struct ChunkWriter<W: Write> {
    inner: W,
    buf: Vec<u8>,
}

const CHUNK: usize = 1 << 20;

impl<W: Write> ChunkWriter<W> {
    pub fn new(inner: W) -> Self {
        Self {
            inner,
            buf: Vec::with_capacity(CHUNK + 64),
        }
    }

    fn maybe_flush(&mut self) -> std::io::Result<()> {
        if self.buf.len() >= CHUNK {
            self.inner.write_all(&self.buf)?;
            self.buf.clear();
        }
        Ok(())
    }

    pub fn bytes(&mut self, b: &[u8]) -> std::io::Result<()> {
        if b.len() >= CHUNK {
            self.inner.write_all(&self.buf)?;
            self.buf.clear();
            return self.inner.write_all(b);
        }
        self.buf.extend_from_slice(b);
        self.maybe_flush()
    }
    pub fn u32(&mut self, v: u32) -> std::io::Result<()> {
        self.buf.extend_from_slice(&v.to_le_bytes());
        self.maybe_flush()
    }
    pub fn i32(&mut self, v: i32) -> std::io::Result<()> {
        self.buf.extend_from_slice(&v.to_le_bytes());
        self.maybe_flush()
    }
    pub fn f32(&mut self, v: f32) -> std::io::Result<()> {
        self.buf.extend_from_slice(&v.to_le_bytes());
        self.maybe_flush()
    }
    pub fn vec3(&mut self, v: Vec3) -> std::io::Result<()> {
        self.buf.extend_from_slice(&v.x.to_le_bytes());
        self.buf.extend_from_slice(&v.y.to_le_bytes());
        self.buf.extend_from_slice(&v.z.to_le_bytes());
        self.maybe_flush()
    }
    /// Writes many triples in blocks (one bounds check per block, not per float).
    pub fn vec3s(&mut self, vs: &[Vec3]) -> std::io::Result<()> {
        for block in vs.chunks(CHUNK / 12) {
            let start = self.buf.len();
            self.buf.resize(start + block.len() * 12, 0);
            for (dst, v) in self.buf[start..].chunks_exact_mut(12).zip(block) {
                dst[0..4].copy_from_slice(&v.x.to_le_bytes());
                dst[4..8].copy_from_slice(&v.y.to_le_bytes());
                dst[8..12].copy_from_slice(&v.z.to_le_bytes());
            }
            self.maybe_flush()?;
        }
        Ok(())
    }

    /// Writes many f32 in blocks.
    pub fn f32s(&mut self, vs: &[f32]) -> std::io::Result<()> {
        for block in vs.chunks(CHUNK / 4) {
            let start = self.buf.len();
            self.buf.resize(start + block.len() * 4, 0);
            for (dst, v) in self.buf[start..].chunks_exact_mut(4).zip(block) {
                dst.copy_from_slice(&v.to_le_bytes());
            }
            self.maybe_flush()?;
        }
        Ok(())
    }

    /// Writes `count` copies of `v`, in blocks.
    pub fn f32_repeated(&mut self, v: f32, count: usize) -> std::io::Result<()> {
        let bytes = v.to_le_bytes();
        let mut left = count;
        while left > 0 {
            let m = left.min(CHUNK / 4);
            let start = self.buf.len();
            self.buf.resize(start + m * 4, 0);
            for dst in self.buf[start..].chunks_exact_mut(4) {
                dst.copy_from_slice(&bytes);
            }
            self.maybe_flush()?;
            left -= m;
        }
        Ok(())
    }

    pub fn finish(mut self) -> std::io::Result<()> {
        self.inner.write_all(&self.buf)?;
        self.buf.clear();
        self.inner.flush()
    }
}
