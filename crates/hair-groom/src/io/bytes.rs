//! Bounds-checked little-endian reading and chunked writing of binary arrays.

use std::io::Write;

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

    pub fn u32(&mut self, what: &'static str) -> Result<u32, FormatError> {
        Ok(u32::from_le_bytes(self.array(what)?))
    }
    pub fn i32(&mut self, what: &'static str) -> Result<i32, FormatError> {
        Ok(i32::from_le_bytes(self.array(what)?))
    }
    pub fn f32(&mut self, what: &'static str) -> Result<f32, FormatError> {
        Ok(f32::from_le_bytes(self.array(what)?))
    }

    /// Checks that `count` items of `item_bytes` each fit in the remaining bytes (so it is safe to
    /// reserve them), returning the count as usize.
    pub fn check_count(
        &self,
        count: i64,
        item_bytes: usize,
        what: &'static str,
    ) -> Result<usize, FormatError> {
        let max = (self.remaining() / item_bytes.max(1)) as u64;
        if count < 0 || count as u64 > max {
            return Err(FormatError::BadCount {
                format: self.format,
                what,
                count,
                max,
                available: self.remaining(),
            });
        }
        Ok(count as usize)
    }

    /// Reads `n` little-endian f32 triples into `out`.
    pub fn vec3s(
        &mut self,
        n: usize,
        what: &'static str,
        out: &mut Vec<Vec3>,
    ) -> Result<(), FormatError> {
        let bytes = self.take(n.saturating_mul(12), what)?;
        out.reserve(n);
        out.extend(bytes.chunks_exact(12).map(|c| {
            Vec3::new(
                f32::from_le_bytes([c[0], c[1], c[2], c[3]]),
                f32::from_le_bytes([c[4], c[5], c[6], c[7]]),
                f32::from_le_bytes([c[8], c[9], c[10], c[11]]),
            )
        }));
        Ok(())
    }

    /// Reads `n` little-endian f32.
    pub fn f32s(&mut self, n: usize, what: &'static str) -> Result<Vec<f32>, FormatError> {
        let bytes = self.take(n.saturating_mul(4), what)?;
        Ok(bytes
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect())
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

/// Buffers small little-endian writes into 64 KiB chunks.
pub(crate) struct ChunkWriter<W: Write> {
    inner: W,
    buf: Vec<u8>,
}

const CHUNK: usize = 1 << 16;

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

    pub fn finish(mut self) -> std::io::Result<()> {
        self.inner.write_all(&self.buf)?;
        self.buf.clear();
        self.inner.flush()
    }
}
