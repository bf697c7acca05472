//! The Ogawa container: a tree of *groups* and *data* blocks addressed by absolute file offsets.
//!
//! Layout (all integers little-endian):
//! ```text
//! 0   "Ogawa"              5-byte magic
//! 5   0xff                 "frozen" byte (0x00 while a writer is still open)
//! 6   0x00 0x01            format version 1, big-endian 16-bit
//! 8   u64                  offset of the root group
//! …   data block:  u64 size, then `size` bytes
//! …   group:       u64 n, then n u64 children
//! ```
//! A child word with the top bit set (`0x8000_0000_0000_0000 | offset`) is a data block, otherwise
//! a group. `0` is the empty group and `0x8000_0000_0000_0000` the empty data block; neither is
//! stored. Children are written before their parent, so every offset refers backwards.

use super::AlembicError;

/// The top bit: marks a child word as a data block.
pub const DATA_FLAG: u64 = 0x8000_0000_0000_0000;
/// The empty group (offset 0, never stored).
pub const EMPTY_GROUP: u64 = 0;
/// The empty data block (offset 0 with the data flag, never stored).
pub const EMPTY_DATA: u64 = DATA_FLAG;

const HEADER_LEN: usize = 16;

/// Builds an Ogawa file in memory, children first.
pub struct OgawaWriter {
    buf: Vec<u8>,
}

impl OgawaWriter {
    /// A writer holding only the 16-byte header (root offset still 0, not frozen).
    pub fn new() -> Self {
        let mut buf = Vec::with_capacity(1 << 16);
        buf.extend_from_slice(b"Ogawa");
        buf.push(0x00);
        buf.extend_from_slice(&[0x00, 0x01]);
        buf.extend_from_slice(&0u64.to_le_bytes());
        Self { buf }
    }

    /// Appends a data block made of `parts` concatenated; returns its child word.
    pub fn data(&mut self, parts: &[&[u8]]) -> u64 {
        let size: usize = parts.iter().map(|p| p.len()).sum();
        if size == 0 {
            return EMPTY_DATA;
        }
        let pos = self.buf.len() as u64;
        self.buf.extend_from_slice(&(size as u64).to_le_bytes());
        for p in parts {
            self.buf.extend_from_slice(p);
        }
        pos | DATA_FLAG
    }

    /// The bytes of a data block this writer appended (`word` as [`OgawaWriter::data`]
    /// returned it; empty for the empty block).
    pub fn block(&self, word: u64) -> &[u8] {
        if word == EMPTY_DATA {
            return &[];
        }
        let pos = (word & !DATA_FLAG) as usize;
        let mut size = [0u8; 8];
        size.copy_from_slice(&self.buf[pos..pos + 8]);
        &self.buf[pos + 8..pos + 8 + u64::from_le_bytes(size) as usize]
    }

    /// Appends a group of the given child words; returns its child word.
    pub fn group(&mut self, children: &[u64]) -> u64 {
        if children.is_empty() {
            return EMPTY_GROUP;
        }
        let pos = self.buf.len() as u64;
        self.buf
            .extend_from_slice(&(children.len() as u64).to_le_bytes());
        for c in children {
            self.buf.extend_from_slice(&c.to_le_bytes());
        }
        pos
    }

    /// Writes the root group, patches its offset into the header and freezes the file.
    pub fn finish(mut self, root_children: &[u64]) -> Vec<u8> {
        let root = self.group(root_children);
        self.buf[8..16].copy_from_slice(&root.to_le_bytes());
        self.buf[5] = 0xff;
        self.buf
    }
}

impl Default for OgawaWriter {
    fn default() -> Self {
        Self::new()
    }
}

/// A bounds-checked view of an Ogawa file.
pub struct OgawaReader<'a> {
    bytes: &'a [u8],
    root: u64,
}

/// One child of a group.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Child {
    /// A group at this offset (0 = the empty group).
    Group(u64),
    /// A data block at this offset (0 = the empty block).
    Data(u64),
}

impl<'a> OgawaReader<'a> {
    /// Checks the header and returns a reader.
    pub fn new(bytes: &'a [u8]) -> Result<Self, AlembicError> {
        if bytes.len() < HEADER_LEN || &bytes[0..5] != b"Ogawa" {
            return Err(AlembicError::NotOgawa {
                reason: "the file does not start with the \"Ogawa\" magic (HDF5 Alembic files are not supported)",
            });
        }
        if bytes[5] != 0xff {
            return Err(AlembicError::NotOgawa {
                reason: "the archive is not frozen: its writer did not finish (byte 5 is not 0xff)",
            });
        }
        let version = u16::from_be_bytes([bytes[6], bytes[7]]);
        if version != 1 {
            return Err(AlembicError::Malformed {
                what: format!("Ogawa format version {version}; only version 1 exists"),
            });
        }
        let root = u64::from_le_bytes(bytes[8..16].try_into().expect("header is 16 bytes"));
        Ok(Self { bytes, root })
    }

    /// The root group's children.
    pub fn root(&self) -> Result<Vec<Child>, AlembicError> {
        self.group(self.root)
    }

    /// The children of the group at `pos` (empty for the empty group).
    pub fn group(&self, pos: u64) -> Result<Vec<Child>, AlembicError> {
        if pos == EMPTY_GROUP {
            return Ok(Vec::new());
        }
        let n = self.u64_at(pos, "group size")?;
        let max = (self.bytes.len() as u64) / 8;
        if n > max {
            return Err(AlembicError::Truncated {
                offset: pos,
                what: "group children",
            });
        }
        let start = pos + 8;
        let mut out = Vec::with_capacity(n as usize);
        for i in 0..n {
            let w = self.u64_at(start + 8 * i, "group child")?;
            if w & DATA_FLAG != 0 {
                out.push(Child::Data(w & !DATA_FLAG));
            } else {
                if w != EMPTY_GROUP && (w < HEADER_LEN as u64 || w == pos) {
                    return Err(AlembicError::Malformed {
                        what: format!("group at {pos} has child {i} pointing at {w}"),
                    });
                }
                out.push(Child::Group(w));
            }
        }
        Ok(out)
    }

    /// The bytes of the data block at `pos` (empty for the empty block).
    pub fn data(&self, pos: u64) -> Result<&'a [u8], AlembicError> {
        if pos == 0 {
            return Ok(&[]);
        }
        let size = self.u64_at(pos, "data size")?;
        let start = pos + 8;
        let end = start.checked_add(size).ok_or(AlembicError::Truncated {
            offset: pos,
            what: "data block",
        })?;
        if end > self.bytes.len() as u64 {
            return Err(AlembicError::Truncated {
                offset: pos,
                what: "data block",
            });
        }
        Ok(&self.bytes[start as usize..end as usize])
    }

    fn u64_at(&self, pos: u64, what: &'static str) -> Result<u64, AlembicError> {
        let end = pos
            .checked_add(8)
            .ok_or(AlembicError::Truncated { offset: pos, what })?;
        if end > self.bytes.len() as u64 {
            return Err(AlembicError::Truncated { offset: pos, what });
        }
        let p = pos as usize;
        Ok(u64::from_le_bytes(
            self.bytes[p..p + 8].try_into().expect("8 bytes in range"),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_and_tree_round_trip() {
        let mut w = OgawaWriter::new();
        let d = w.data(&[b"abc", b"de"]);
        let e = w.data(&[]);
        let g = w.group(&[d, e]);
        let empty = w.group(&[]);
        let bytes = w.finish(&[g, empty, d]);
        assert_eq!(&bytes[0..8], b"Ogawa\xff\x00\x01");
        let r = OgawaReader::new(&bytes).unwrap();
        let root = r.root().unwrap();
        assert_eq!(root.len(), 3);
        let Child::Group(gp) = root[0] else {
            panic!("group expected")
        };
        let kids = r.group(gp).unwrap();
        assert_eq!(kids, vec![Child::Data(16), Child::Data(0)]);
        assert_eq!(r.data(16).unwrap(), b"abcde");
        assert_eq!(r.data(0).unwrap(), b"");
        assert_eq!(root[1], Child::Group(0));
    }

    #[test]
    fn garbage_is_an_error_not_a_panic() {
        assert!(OgawaReader::new(b"").is_err());
        assert!(OgawaReader::new(b"HDF5 is not Ogawa at all").is_err());
        let mut w = OgawaWriter::new();
        let d = w.data(&[b"xyz"]);
        let mut bytes = w.finish(&[d]);
        // Point the root past the end.
        bytes[8..16].copy_from_slice(&10_000u64.to_le_bytes());
        let r = OgawaReader::new(&bytes).unwrap();
        assert!(r.root().is_err());
    }
}
