//! The Alembic object/property layer on top of Ogawa (what the reference library calls
//! `AbcCoreOgawa`), for single-sample (static) archives.
//!
//! Archive root group, in order:
//! ```text
//! 0 data   i32 archive format version (0)
//! 1 data   i32 library version it is compatible with (10812 = 1.8.12)
//! 2 group  the top object
//! 3 data   archive metadata "key=value;key=value" (keys sorted)
//! 4 data   time samplings: per sampling u32 max samples, f64 time per cycle, u32 n, n × f64 times
//! 5 data   indexed metadata: per entry u8 length + bytes (index 0 = "" is implicit)
//! ```
//! An object group is `[properties compound, child objects…, headers data]`, the headers data
//! being, per child, `u32 name length, name, u8 metadata index (0xff: u32 length + inline text)`,
//! followed by 32 bytes: the SpookyHash of the properties and the one of the children.
//! A compound property group is `[child properties…, property headers data]`. A scalar property
//! group holds one data block per sample; an array property two (values, dimensions). A stored
//! sample is `16-byte MurmurHash3 digest ++ raw little-endian values`.
//! Property header: `u32 info` then size-hinted integers (1, 2 or 4 bytes) — sample count, time
//! sampling index when non-zero, name length, name, metadata when not indexed. `info` bits:
//! `0..2` property type (0 compound, 1 scalar, 2 array, 3 array of one value per sample),
//! `2..4` size hint, `4..8` POD, `8` has time sampling index, `9` has first/last changed
//! indices, `10` homogeneous, `11` constant (all samples equal), `12..20` extent,
//! `20..28` metadata index.

use std::collections::BTreeMap;

use super::AlembicError;
use super::hash::{hashes_to_bytes, murmur3_x64_128, spooky_128};
use super::ogawa::{Child, EMPTY_DATA, OgawaReader, OgawaWriter};

/// The archive format version stored in root child 0 (`ALEMBIC_OGAWA_FILE_VERSION`).
pub const ARCHIVE_FORMAT_VERSION: i32 = 0;
/// The Alembic library version our layout follows (1.8.12), stored in root child 1.
pub const LIBRARY_VERSION: i32 = 10812;

/// Plain old data types, with Alembic's numbering.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Pod {
    /// `bool_t`, one byte.
    Bool = 0,
    /// `uint8_t`.
    U8 = 1,
    /// `int8_t`.
    I8 = 2,
    /// `uint16_t`.
    U16 = 3,
    /// `int16_t`.
    I16 = 4,
    /// `uint32_t`.
    U32 = 5,
    /// `int32_t`.
    I32 = 6,
    /// `uint64_t`.
    U64 = 7,
    /// `int64_t`.
    I64 = 8,
    /// `float16_t`.
    F16 = 9,
    /// `float32_t`.
    F32 = 10,
    /// `float64_t`.
    F64 = 11,
    /// Null-terminated 8-bit strings.
    String = 12,
    /// Null-terminated 32-bit strings.
    WString = 13,
}

impl Pod {
    /// Decodes the 4-bit POD field of a property header.
    pub fn from_u8(v: u8) -> Option<Self> {
        use Pod::*;
        Some(match v {
            0 => Bool,
            1 => U8,
            2 => I8,
            3 => U16,
            4 => I16,
            5 => U32,
            6 => I32,
            7 => U64,
            8 => I64,
            9 => F16,
            10 => F32,
            11 => F64,
            12 => String,
            13 => WString,
            _ => return None,
        })
    }

    /// Bytes of one value (strings: 1 / 4 per character).
    pub fn num_bytes(self) -> usize {
        use Pod::*;
        match self {
            Bool | U8 | I8 | String => 1,
            U16 | I16 | F16 => 2,
            U32 | I32 | F32 | WString => 4,
            U64 | I64 | F64 => 8,
        }
    }

    /// The name Alembic writes in `podName` metadata.
    pub fn name(self) -> &'static str {
        use Pod::*;
        match self {
            Bool => "bool_t",
            U8 => "uint8_t",
            I8 => "int8_t",
            U16 => "uint16_t",
            I16 => "int16_t",
            U32 => "uint32_t",
            I32 => "int32_t",
            U64 => "uint64_t",
            I64 => "int64_t",
            F16 => "float16_t",
            F32 => "float32_t",
            F64 => "float64_t",
            String => "string",
            WString => "wstring",
        }
    }
}

/// Alembic metadata: a sorted `key=value` map, serialised as `k1=v1;k2=v2` (empty values skipped).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct MetaData(pub BTreeMap<String, String>);

impl MetaData {
    /// Empty metadata.
    pub fn new() -> Self {
        Self::default()
    }

    /// Sets `key` to `value` (builder style).
    pub fn with(mut self, key: &str, value: &str) -> Self {
        self.0.insert(key.to_owned(), value.to_owned());
        self
    }

    /// The value of `key`, or "" when absent.
    pub fn get(&self, key: &str) -> &str {
        self.0.get(key).map(String::as_str).unwrap_or("")
    }

    /// `k1=v1;k2=v2`, keys in byte order, empty values left out (as Alembic's `TokenMap::get`).
    pub fn serialize(&self) -> String {
        let mut out = String::new();
        for (k, v) in &self.0 {
            if v.is_empty() {
                continue;
            }
            if !out.is_empty() {
                out.push(';');
            }
            out.push_str(k);
            out.push('=');
            out.push_str(v);
        }
        out
    }

    /// Parses `k1=v1;k2=v2`; pairs without `=` are skipped (tolerant to odd writers).
    pub fn deserialize(s: &str) -> Self {
        let mut m = BTreeMap::new();
        for pair in s.split(';') {
            if let Some((k, v)) = pair.split_once('=') {
                m.entry(k.to_owned()).or_insert_with(|| v.to_owned());
            }
        }
        Self(m)
    }
}

/// A property with one sample (or none, for compounds).
#[derive(Clone, Debug, PartialEq)]
pub enum Property {
    /// A named group of properties.
    Compound {
        /// Property name.
        name: String,
        /// Metadata (`schema=…` for schemas).
        meta: MetaData,
        /// Child properties, in order.
        children: Vec<Property>,
    },
    /// One value of `extent` PODs.
    Scalar {
        /// Property name.
        name: String,
        /// Metadata.
        meta: MetaData,
        /// Element type.
        pod: Pod,
        /// PODs per value (3 for a `V3f`).
        extent: u8,
        /// The value's little-endian bytes (strings: null-terminated).
        bytes: Vec<u8>,
    },
    /// An array of values of `extent` PODs.
    Array {
        /// Property name.
        name: String,
        /// Metadata.
        meta: MetaData,
        /// Element type.
        pod: Pod,
        /// PODs per value.
        extent: u8,
        /// All values' little-endian bytes (strings: each null-terminated).
        bytes: Vec<u8>,
        /// Number of values (the 1-D dimension).
        len: u64,
    },
}

impl Property {
    /// The property's name.
    pub fn name(&self) -> &str {
        match self {
            Property::Compound { name, .. }
            | Property::Scalar { name, .. }
            | Property::Array { name, .. } => name,
        }
    }

    /// The property's metadata.
    pub fn meta(&self) -> &MetaData {
        match self {
            Property::Compound { meta, .. }
            | Property::Scalar { meta, .. }
            | Property::Array { meta, .. } => meta,
        }
    }

    /// The named child of a compound.
    pub fn child(&self, name: &str) -> Option<&Property> {
        match self {
            Property::Compound { children, .. } => children.iter().find(|c| c.name() == name),
            _ => None,
        }
    }
}

/// An object: a name, metadata, properties (the object's top compound) and children.
#[derive(Clone, Debug, PartialEq)]
pub struct Object {
    /// Object name (no `/`).
    pub name: String,
    /// Metadata (`schema=…;schemaObjTitle=…`).
    pub meta: MetaData,
    /// The top compound's properties.
    pub properties: Vec<Property>,
    /// Child objects.
    pub children: Vec<Object>,
}

impl Object {
    /// The named top-level property.
    pub fn property(&self, name: &str) -> Option<&Property> {
        self.properties.iter().find(|p| p.name() == name)
    }
}

/// Indexed metadata: strings shorter than 256 bytes get an index 1..=254, others are inline (255).
#[derive(Default)]
struct MetaDataMap {
    map: BTreeMap<String, u32>,
    order: Vec<String>,
}

impl MetaDataMap {
    fn index(&mut self, s: &str) -> u32 {
        if s.is_empty() {
            return 0;
        }
        if s.len() < 256 {
            if let Some(&i) = self.map.get(s) {
                return i + 1;
            }
            if self.map.len() < 254 {
                let i = self.map.len() as u32;
                self.map.insert(s.to_owned(), i);
                self.order.push(s.to_owned());
                return i + 1;
            }
        }
        255
    }

    fn bytes(&self) -> Vec<u8> {
        let mut out = Vec::new();
        for s in &self.order {
            out.push(s.len() as u8);
            out.extend_from_slice(s.as_bytes());
        }
        out
    }
}

/// The default time sampling (index 0): uniform, 1 s per cycle, starting at 0.
const TIME_PER_CYCLE: f64 = 1.0;
const START_TIME: f64 = 0.0;

fn push_hinted(out: &mut Vec<u8>, v: u32, hint: u32) {
    match hint {
        0 => out.push(v as u8),
        1 => out.extend_from_slice(&(v as u16).to_le_bytes()),
        _ => out.extend_from_slice(&v.to_le_bytes()),
    }
}

struct ArchiveWriter {
    ogawa: OgawaWriter,
    meta_map: MetaDataMap,
    /// Array samples written so far, by digest: a property whose values equal an earlier one's
    /// (Unreal's `groom_width` and the curves' `width`, `groom_root_uv` and `uv`) points at the
    /// same data block, as the Alembic library's own writer does.
    written: std::collections::HashMap<[u64; 2], Vec<u64>>,
}

/// Serialises a static archive whose top object has `children`.
pub fn write_archive(
    top_children: &[Object],
    archive_meta: &MetaData,
) -> Result<Vec<u8>, AlembicError> {
    let mut w = ArchiveWriter {
        ogawa: OgawaWriter::new(),
        meta_map: MetaDataMap::default(),
        written: std::collections::HashMap::new(),
    };
    let v0 = w.ogawa.data(&[&ARCHIVE_FORMAT_VERSION.to_le_bytes()]);
    let v1 = w.ogawa.data(&[&LIBRARY_VERSION.to_le_bytes()]);
    let top = Object {
        name: "ABC".into(),
        meta: archive_meta.clone(),
        properties: Vec::new(),
        children: top_children.to_vec(),
    };
    let (top_group, _) = w.object(&top)?;
    let meta = archive_meta.serialize();
    let meta_data = w.ogawa.data(&[meta.as_bytes()]);
    let mut ts = Vec::new();
    ts.extend_from_slice(&1u32.to_le_bytes()); // max samples over all properties
    ts.extend_from_slice(&TIME_PER_CYCLE.to_le_bytes());
    ts.extend_from_slice(&1u32.to_le_bytes());
    ts.extend_from_slice(&START_TIME.to_le_bytes());
    let ts_data = w.ogawa.data(&[&ts]);
    let md = w.meta_map.bytes();
    let md_data = if md.is_empty() {
        EMPTY_DATA
    } else {
        w.ogawa.data(&[&md])
    };
    Ok(w.ogawa
        .finish(&[v0, v1, top_group, meta_data, ts_data, md_data]))
}

fn check_name(name: &str) -> Result<(), AlembicError> {
    if name.is_empty() || name.contains('/') {
        return Err(AlembicError::InvalidName {
            name: name.to_owned(),
        });
    }
    Ok(())
}

impl ArchiveWriter {
    /// Writes an object; returns its group word and its hash (for the parent's children hash).
    fn object(&mut self, obj: &Object) -> Result<(u64, [u64; 2]), AlembicError> {
        let (props_group, prop_hashes) = self.compound_children(&obj.properties)?;
        let mut words = vec![props_group];
        let mut child_hashes = Vec::new();
        let mut headers = Vec::new();
        for child in &obj.children {
            check_name(&child.name)?;
            let (g, h) = self.object(child)?;
            words.push(g);
            child_hashes.push(h);
            headers.extend_from_slice(&(child.name.len() as u32).to_le_bytes());
            headers.extend_from_slice(child.name.as_bytes());
            let meta = child.meta.serialize();
            let idx = self.meta_map.index(&meta);
            headers.push(idx as u8);
            if idx == 255 {
                headers.extend_from_slice(&(meta.len() as u32).to_le_bytes());
                headers.extend_from_slice(meta.as_bytes());
            }
        }
        let data_hash = spooky_128(&hashes_to_bytes(&prop_hashes));
        let children_hash = if child_hashes.is_empty() {
            [0, 0]
        } else {
            spooky_128(&hashes_to_bytes(&child_hashes))
        };
        headers.extend_from_slice(&hashes_to_bytes(&[data_hash, children_hash]));
        words.push(self.ogawa.data(&[&headers]));
        let group = self.ogawa.group(&words);
        // Object hash: Spooky(children hashes ++ properties hash ++ metadata ++ name).
        let mut h = if child_hashes.is_empty() {
            Vec::new()
        } else {
            hashes_to_bytes(&child_hashes)
        };
        h.extend_from_slice(&hashes_to_bytes(&[data_hash]));
        h.extend_from_slice(obj.meta.serialize().as_bytes());
        h.extend_from_slice(obj.name.as_bytes());
        Ok((group, spooky_128(&h)))
    }

    /// Writes a compound's children and its header block; returns the group and child hashes.
    fn compound_children(
        &mut self,
        props: &[Property],
    ) -> Result<(u64, Vec<[u64; 2]>), AlembicError> {
        let mut words = Vec::with_capacity(props.len() + 1);
        let mut hashes = Vec::with_capacity(props.len());
        let mut headers = Vec::new();
        for (i, p) in props.iter().enumerate() {
            check_name(p.name())?;
            if props[..i].iter().any(|q| q.name() == p.name()) {
                return Err(AlembicError::InvalidName {
                    name: format!("{} (duplicate property)", p.name()),
                });
            }
            let (g, h) = self.property(p)?;
            words.push(g);
            hashes.push(h);
            self.property_header(&mut headers, p);
        }
        if !headers.is_empty() {
            words.push(self.ogawa.data(&[&headers]));
        }
        Ok((self.ogawa.group(&words), hashes))
    }

    fn property(&mut self, p: &Property) -> Result<(u64, [u64; 2]), AlembicError> {
        match p {
            Property::Compound {
                name,
                meta,
                children,
            } => {
                let (g, child_hashes) = self.compound_children(children)?;
                let mut h = hashes_to_bytes(&child_hashes);
                h.extend_from_slice(&header_hash_bytes(name, meta, None));
                Ok((g, spooky_128(&h)))
            }
            Property::Scalar {
                name,
                meta,
                pod,
                extent,
                bytes,
            } => {
                let digest = murmur3_x64_128(bytes);
                let data = self.ogawa.data(&[&hashes_to_bytes(&[digest]), bytes]);
                let g = self.ogawa.group(&[data]);
                let mut h = header_hash_bytes(name, meta, Some((*pod, *extent, true)));
                h.extend_from_slice(&hashes_to_bytes(&[digest]));
                Ok((g, spooky_128(&h)))
            }
            Property::Array {
                name,
                meta,
                pod,
                extent,
                bytes,
                len,
            } => {
                let digest = murmur3_x64_128(bytes);
                let data = if bytes.is_empty() {
                    EMPTY_DATA
                } else {
                    self.array_data(digest, bytes)
                };
                // Dimensions are stored only for strings (rank 1 is implied otherwise).
                let dims = if matches!(pod, Pod::String | Pod::WString) {
                    self.ogawa.data(&[&len.to_le_bytes()])
                } else {
                    EMPTY_DATA
                };
                let g = self.ogawa.group(&[data, dims]);
                // The sample hash folds in the dimensions: Spooky(dims ++ digest).
                let mut dh = len.to_le_bytes().to_vec();
                dh.extend_from_slice(&hashes_to_bytes(&[digest]));
                let sample_hash = spooky_128(&dh);
                let mut h = header_hash_bytes(name, meta, Some((*pod, *extent, false)));
                h.extend_from_slice(&hashes_to_bytes(&[sample_hash]));
                Ok((g, spooky_128(&h)))
            }
        }
    }

    /// The data block `digest ++ bytes`, shared with an earlier array sample of the same
    /// values when there is one.
    fn array_data(&mut self, digest: [u64; 2], bytes: &[u8]) -> u64 {
        let prefix = hashes_to_bytes(&[digest]);
        if let Some(words) = self.written.get(&digest) {
            for &w in words {
                let block = self.ogawa.block(w);
                if block.len() == prefix.len() + bytes.len() && &block[prefix.len()..] == bytes {
                    return w;
                }
            }
        }
        let w = self.ogawa.data(&[&prefix, bytes]);
        self.written.entry(digest).or_default().push(w);
        w
    }

    fn property_header(&mut self, out: &mut Vec<u8>, p: &Property) {
        let meta = p.meta().serialize();
        let name = p.name();
        let num_samples: u32 = if matches!(p, Property::Compound { .. }) {
            0
        } else {
            1
        };
        let max = (meta.len() as u32).max(name.len() as u32).max(num_samples);
        let hint = if max > 255 && max < 65536 {
            1
        } else if max >= 65536 {
            2
        } else {
            0
        };
        let md_index = self.meta_map.index(&meta);
        let mut info: u32 = (hint << 2) & 0x000c;
        info |= (md_index << 20) & 0x0ff0_0000;
        match p {
            Property::Compound { .. } => {
                push_hinted(out, info, 2);
            }
            Property::Scalar { pod, extent, .. } | Property::Array { pod, extent, .. } => {
                let (ptype, scalar_like) = match p {
                    Property::Scalar { .. } => (1u32, true),
                    Property::Array { len, .. } => (2u32, *len == 1),
                    Property::Compound { .. } => unreachable!("handled above"),
                };
                info |= ptype & 0x3;
                info |= u32::from(scalar_like);
                info |= ((*pod as u32) << 4) & 0x00f0;
                info |= 0x0800; // one sample: constant, no first/last changed indices
                info |= 0x0400; // homogeneous
                info |= (u32::from(*extent) << 12) & 0x000f_f000;
                push_hinted(out, info, 2);
                push_hinted(out, num_samples, hint);
            }
        }
        push_hinted(out, name.len() as u32, hint);
        out.extend_from_slice(name.as_bytes());
        if md_index == 255 {
            push_hinted(out, meta.len() as u32, hint);
            out.extend_from_slice(meta.as_bytes());
        }
    }
}

/// What Alembic's `HashPropertyHeader` feeds the hash: name, metadata and, for scalars and
/// arrays, POD, extent, a 0 byte for scalars, and the time sampling (time per cycle, number of
/// stored times, the times).
fn header_hash_bytes(name: &str, meta: &MetaData, typed: Option<(Pod, u8, bool)>) -> Vec<u8> {
    let mut d = name.as_bytes().to_vec();
    d.extend_from_slice(meta.serialize().as_bytes());
    if let Some((pod, extent, scalar)) = typed {
        d.push(pod as u8);
        d.push(extent);
        if scalar {
            d.push(0);
        }
        d.extend_from_slice(&TIME_PER_CYCLE.to_le_bytes());
        d.extend_from_slice(&1u32.to_le_bytes());
        d.extend_from_slice(&START_TIME.to_le_bytes());
    }
    d
}

// ----------------------------------------------------------------------------------------------
// Reading

/// Objects deeper than this are refused (guards against cyclic or hostile files).
const MAX_DEPTH: usize = 256;

/// A read archive: its metadata and the top object's children.
#[derive(Clone, Debug)]
pub struct Archive {
    /// Archive metadata (`_ai_Application`, …).
    pub meta: MetaData,
    /// The library version the writer declared (e.g. 10812).
    pub library_version: i32,
    /// The top object (named "ABC").
    pub top: Object,
}

struct ArchiveReader<'a> {
    ogawa: OgawaReader<'a>,
    indexed: Vec<MetaData>,
    /// Groups read so far, and the most a file of this size can hold (each group takes ≥ 16
    /// bytes): a file whose groups refer to each other in a cycle is refused instead of being
    /// walked for ever.
    visits: std::cell::Cell<usize>,
    max_visits: usize,
}

/// Parses an Ogawa Alembic archive, reading the first sample of every property.
pub fn read_archive(bytes: &[u8]) -> Result<Archive, AlembicError> {
    let ogawa = OgawaReader::new(bytes)?;
    let root = ogawa.root()?;
    let ok_shape = root.len() > 5
        && matches!(root[0], Child::Data(_))
        && matches!(root[1], Child::Data(_))
        && matches!(root[2], Child::Group(_))
        && matches!(root[3], Child::Data(_))
        && matches!(root[4], Child::Data(_))
        && matches!(root[5], Child::Data(_));
    if !ok_shape {
        return Err(AlembicError::Malformed { what: "the root group is not [version, library version, top object, metadata, time samplings, indexed metadata]".into() });
    }
    let data_of = |c: Child| -> Result<&[u8], AlembicError> {
        match c {
            Child::Data(p) => ogawa.data(p),
            Child::Group(_) => Err(AlembicError::Malformed {
                what: "expected a data block".into(),
            }),
        }
    };
    let version = read_i32(data_of(root[0])?).unwrap_or(-1);
    if version != ARCHIVE_FORMAT_VERSION {
        return Err(AlembicError::Malformed {
            what: format!("archive format version {version}; only 0 is defined"),
        });
    }
    let library_version = read_i32(data_of(root[1])?).unwrap_or(0);
    if library_version < 9999 {
        return Err(AlembicError::Malformed {
            what: format!("library version {library_version} is below 9999"),
        });
    }
    let meta = MetaData::deserialize(&String::from_utf8_lossy(data_of(root[3])?));
    let md_bytes = data_of(root[5])?;
    let mut indexed = vec![MetaData::new()];
    let mut pos = 0usize;
    while pos < md_bytes.len() {
        let n = md_bytes[pos] as usize;
        pos += 1;
        let end = pos + n;
        let s = md_bytes.get(pos..end).ok_or(AlembicError::Malformed {
            what: "indexed metadata overruns its block".into(),
        })?;
        indexed.push(MetaData::deserialize(&String::from_utf8_lossy(s)));
        pos = end;
    }
    let reader = ArchiveReader {
        ogawa,
        indexed,
        visits: std::cell::Cell::new(0),
        max_visits: bytes.len() / 8 + 16,
    };
    let Child::Group(top_pos) = root[2] else {
        unreachable!("checked above")
    };
    let top = reader.object(top_pos, "ABC".into(), meta.clone(), 0)?;
    Ok(Archive {
        meta,
        library_version,
        top,
    })
}

fn read_i32(b: &[u8]) -> Option<i32> {
    Some(i32::from_le_bytes(b.get(0..4)?.try_into().ok()?))
}

struct Cursor<'a> {
    b: &'a [u8],
    pos: usize,
}

impl<'a> Cursor<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], AlembicError> {
        let end = self
            .pos
            .checked_add(n)
            .filter(|&e| e <= self.b.len())
            .ok_or(AlembicError::Malformed {
                what: "a header block is shorter than its fields".into(),
            })?;
        let s = &self.b[self.pos..end];
        self.pos = end;
        Ok(s)
    }

    fn u32(&mut self) -> Result<u32, AlembicError> {
        Ok(u32::from_le_bytes(
            self.take(4)?.try_into().expect("4 bytes"),
        ))
    }

    fn hinted(&mut self, hint: u32) -> Result<u32, AlembicError> {
        Ok(match hint {
            0 => u32::from(self.take(1)?[0]),
            1 => u32::from(u16::from_le_bytes(
                self.take(2)?.try_into().expect("2 bytes"),
            )),
            2 => self.u32()?,
            _ => {
                return Err(AlembicError::Malformed {
                    what: "size hint 3 in a property header".into(),
                });
            }
        })
    }

    fn done(&self) -> bool {
        self.pos >= self.b.len()
    }
}

struct PropHeader {
    name: String,
    meta: MetaData,
    kind: u32,
    pod: Option<Pod>,
    extent: u8,
    num_samples: u32,
}

impl<'a> ArchiveReader<'a> {
    fn group(&self, pos: u64) -> Result<Vec<Child>, AlembicError> {
        let n = self.visits.get() + 1;
        if n > self.max_visits {
            return Err(AlembicError::Malformed {
                what: "more groups than the file can hold (groups refer to each other in a cycle)"
                    .into(),
            });
        }
        self.visits.set(n);
        self.ogawa.group(pos)
    }

    fn meta_at(&self, idx: u32, cur: &mut Cursor<'_>, hint: u32) -> Result<MetaData, AlembicError> {
        if idx == 255 {
            let n = cur.hinted(hint)? as usize;
            Ok(MetaData::deserialize(&String::from_utf8_lossy(
                cur.take(n)?,
            )))
        } else {
            self.indexed
                .get(idx as usize)
                .cloned()
                .ok_or(AlembicError::Malformed {
                    what: format!("metadata index {idx} is not in the archive's table"),
                })
        }
    }

    fn object(
        &self,
        pos: u64,
        name: String,
        meta: MetaData,
        depth: usize,
    ) -> Result<Object, AlembicError> {
        if depth > MAX_DEPTH {
            return Err(AlembicError::Malformed {
                what: "object hierarchy deeper than 256 (cyclic file?)".into(),
            });
        }
        let kids = self.group(pos)?;
        let mut obj = Object {
            name,
            meta,
            properties: Vec::new(),
            children: Vec::new(),
        };
        if let Some(Child::Group(p)) = kids.first() {
            obj.properties = self.compound(*p, depth)?;
        }
        if let Some(Child::Data(h)) = kids.last() {
            let bytes = self.ogawa.data(*h)?;
            if bytes.len() > 32 {
                let mut cur = Cursor {
                    b: &bytes[..bytes.len() - 32],
                    pos: 0,
                };
                let mut i = 0usize;
                while !cur.done() {
                    let n = cur.u32()? as usize;
                    if n == 0 {
                        return Err(AlembicError::Malformed {
                            what: "object with an empty name".into(),
                        });
                    }
                    let cname = String::from_utf8_lossy(cur.take(n)?).into_owned();
                    let idx = u32::from(cur.take(1)?[0]);
                    let cmeta = if idx == 255 {
                        let m = cur.u32()? as usize;
                        MetaData::deserialize(&String::from_utf8_lossy(cur.take(m)?))
                    } else {
                        self.meta_at(idx, &mut cur, 0)?
                    };
                    let Some(Child::Group(cpos)) = kids.get(i + 1) else {
                        return Err(AlembicError::Malformed {
                            what: format!("object header {cname} has no group"),
                        });
                    };
                    obj.children
                        .push(self.object(*cpos, cname, cmeta, depth + 1)?);
                    i += 1;
                }
            }
        }
        Ok(obj)
    }

    fn compound(&self, pos: u64, depth: usize) -> Result<Vec<Property>, AlembicError> {
        if depth > MAX_DEPTH {
            return Err(AlembicError::Malformed {
                what: "property nesting deeper than 256".into(),
            });
        }
        let kids = self.group(pos)?;
        let Some(Child::Data(h)) = kids.last() else {
            return Ok(Vec::new());
        };
        let headers = self.property_headers(self.ogawa.data(*h)?)?;
        let mut out = Vec::with_capacity(headers.len());
        for (i, hd) in headers.into_iter().enumerate() {
            let Some(Child::Group(g)) = kids.get(i) else {
                return Err(AlembicError::Malformed {
                    what: format!("property {} has no group", hd.name),
                });
            };
            let samples = if hd.kind == 0 {
                Vec::new()
            } else {
                self.group(*g)?
            };
            let prop = match (hd.kind, hd.pod) {
                (0, _) => Property::Compound {
                    name: hd.name,
                    meta: hd.meta,
                    children: self.compound(*g, depth + 1)?,
                },
                (1, Some(pod)) => {
                    let bytes = match samples.first() {
                        Some(Child::Data(d)) if hd.num_samples > 0 => {
                            strip_digest(self.ogawa.data(*d)?)
                        }
                        _ => &[],
                    };
                    Property::Scalar {
                        name: hd.name,
                        meta: hd.meta,
                        pod,
                        extent: hd.extent,
                        bytes: bytes.to_vec(),
                    }
                }
                (_, Some(pod)) => {
                    let bytes = match samples.first() {
                        Some(Child::Data(d)) if hd.num_samples > 0 => {
                            strip_digest(self.ogawa.data(*d)?)
                        }
                        _ => &[],
                    };
                    let len = match pod {
                        Pod::String | Pod::WString => {
                            let unit = pod.num_bytes();
                            (bytes
                                .chunks_exact(unit)
                                .filter(|c| c.iter().all(|&b| b == 0))
                                .count() as u64)
                                / u64::from(hd.extent.max(1))
                        }
                        _ => {
                            let per = pod.num_bytes() * usize::from(hd.extent.max(1));
                            (bytes.len() / per) as u64
                        }
                    };
                    Property::Array {
                        name: hd.name,
                        meta: hd.meta,
                        pod,
                        extent: hd.extent,
                        bytes: bytes.to_vec(),
                        len,
                    }
                }
                (_, None) => {
                    return Err(AlembicError::Malformed {
                        what: format!("property {} has an unknown POD", hd.name),
                    });
                }
            };
            out.push(prop);
        }
        Ok(out)
    }

    fn property_headers(&self, bytes: &[u8]) -> Result<Vec<PropHeader>, AlembicError> {
        let mut cur = Cursor { b: bytes, pos: 0 };
        let mut out = Vec::new();
        while !cur.done() {
            let info = cur.u32()?;
            let kind = info & 0x3;
            let hint = (info & 0xc) >> 2;
            let mut pod = None;
            let mut extent = 0u8;
            let mut num_samples = 0;
            if kind != 0 {
                pod = Pod::from_u8(((info & 0xf0) >> 4) as u8);
                if pod.is_none() {
                    return Err(AlembicError::Malformed {
                        what: format!("property POD {} is not an Alembic type", (info & 0xf0) >> 4),
                    });
                }
                extent = ((info & 0xff000) >> 12) as u8;
                num_samples = cur.hinted(hint)?;
                if info & 0x0200 != 0 {
                    cur.hinted(hint)?;
                    cur.hinted(hint)?;
                }
                if info & 0x0100 != 0 {
                    cur.hinted(hint)?;
                }
            }
            let n = cur.hinted(hint)? as usize;
            if n == 0 {
                return Err(AlembicError::Malformed {
                    what: "property with an empty name".into(),
                });
            }
            let name = String::from_utf8_lossy(cur.take(n)?).into_owned();
            let idx = (info & 0x0ff0_0000) >> 20;
            let meta = self.meta_at(idx, &mut cur, hint)?;
            out.push(PropHeader {
                name,
                meta,
                kind,
                pod,
                extent,
                num_samples,
            });
        }
        Ok(out)
    }
}

fn strip_digest(b: &[u8]) -> &[u8] {
    if b.len() >= 16 { &b[16..] } else { &[] }
}
