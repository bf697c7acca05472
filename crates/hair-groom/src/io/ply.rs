//! PLY line sets (`.ply`): a `vertex` element (x, y, z and optional per-point attributes) and an
//! `edge` element (`vertex1`, `vertex2`); ascii, binary little- and big-endian on read.
//!
//! Strands are recovered from the edges as paths: every connected component of the edge graph must
//! be a simple path (a vertex with three or more edges, or a cycle, is [`FormatError::Unsupported`]).
//! A path is oriented from its lower-index end, which is the root in files this module writes
//! (points stored strand by strand, root first); strands come in the order of their first vertex.
//!
//! Written layout (binary little-endian by default):
//! ```text
//! element vertex P: float x, y, z [, float width] [, float red, green, blue]
//! element edge E:   int vertex1, vertex2            (consecutive points of each strand)
//! element strand S: float width, uchar guide, uchar origin [, float root_u, root_v]
//! ```
//! `strand` is this crate's own element (other readers skip unknown elements); on read it restores
//! per-strand attributes when its count equals the number of strands found. Vertex colours are read
//! as `red/green/blue` (uchar scaled by 1/255, or float as is); widths as `width` or `thickness`.

use std::io::Write;

use glam::{Vec2, Vec3};

use super::bytes::ChunkWriter;
use super::{FormatError, RawStrands, ReadOptions, ReadOutcome};
use crate::groom::{Groom, StrandOrigin};

const FORMAT: &str = "PLY";

/// PLY encodings for writing.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum PlyEncoding {
    /// Text.
    Ascii,
    /// Binary, little-endian (the default: compact and exact).
    #[default]
    BinaryLittleEndian,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(s: &str) -> Option<Scalar> {
        Some(match s {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }
    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }
    fn is_float(self) -> bool {
        matches!(self, Scalar::F32 | Scalar::F64)
    }
}

#[derive(Debug)]
enum Property {
    Scalar { name: String, ty: Scalar },
    List { count: Scalar, item: Scalar },
}

#[derive(Debug)]
struct Element {
    name: String,
    count: usize,
    props: Vec<Property>,
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Encoding {
    Ascii,
    Le,
    Be,
}

/// Reads a PLY line set (strict: short strands are an error).
pub fn read(bytes: &[u8]) -> Result<Groom, FormatError> {
    read_with(bytes, &ReadOptions::default()).map(|o| o.groom)
}

fn parse_err(line: usize, message: impl Into<String>) -> FormatError {
    FormatError::Parse {
        format: FORMAT,
        line,
        message: message.into(),
    }
}

/// Finds `end_header` + its newline; returns (header text, data start).
fn split_header(bytes: &[u8]) -> Result<(&str, usize), FormatError> {
    if !bytes.starts_with(b"ply") {
        return Err(FormatError::BadSignature {
            format: FORMAT,
            found: String::from_utf8_lossy(&bytes[..bytes.len().min(8)]).into_owned(),
            expected: "\"ply\"",
        });
    }
    let key = b"end_header";
    let pos = bytes
        .windows(key.len())
        .position(|w| w == key)
        .ok_or(FormatError::Truncated {
            format: FORMAT,
            what: "header (no end_header)",
            offset: 0,
            needed: bytes.len() + 1,
            available: bytes.len(),
        })?;
    let mut data = pos + key.len();
    // The header's last line ends with "\n" or "\r\n".
    if bytes.get(data) == Some(&b'\r') {
        data += 1;
    }
    if bytes.get(data) == Some(&b'\n') {
        data += 1;
    } else if data < bytes.len() {
        return Err(parse_err(0, "end_header is not followed by a newline"));
    }
    let header = std::str::from_utf8(&bytes[..pos])
        .map_err(|_| parse_err(0, "the header is not ASCII/UTF-8 text"))?;
    Ok((header, data))
}

fn parse_header(header: &str) -> Result<(Encoding, Vec<Element>), FormatError> {
    let mut encoding = None;
    let mut elements: Vec<Element> = Vec::new();
    for (i, line) in header.lines().enumerate() {
        let ln = i + 1;
        let mut tok = line.split_ascii_whitespace();
        match tok.next() {
            None | Some("ply") | Some("comment") | Some("obj_info") => {}
            Some("format") => {
                encoding = Some(match (tok.next(), tok.next()) {
                    (Some("ascii"), Some("1.0")) => Encoding::Ascii,
                    (Some("binary_little_endian"), Some("1.0")) => Encoding::Le,
                    (Some("binary_big_endian"), Some("1.0")) => Encoding::Be,
                    _ => return Err(parse_err(ln, format!("unknown format line {line:?}"))),
                });
            }
            Some("element") => {
                let name = tok
                    .next()
                    .ok_or_else(|| parse_err(ln, "element without a name"))?;
                let count = tok
                    .next()
                    .and_then(|c| c.parse::<usize>().ok())
                    .ok_or_else(|| parse_err(ln, "element count is not a non-negative integer"))?;
                elements.push(Element {
                    name: name.to_string(),
                    count,
                    props: Vec::new(),
                });
            }
            Some("property") => {
                let el = elements
                    .last_mut()
                    .ok_or_else(|| parse_err(ln, "property before any element"))?;
                let ty = tok
                    .next()
                    .ok_or_else(|| parse_err(ln, "property without a type"))?;
                let prop = if ty == "list" {
                    let count = tok.next().and_then(Scalar::parse);
                    let item = tok.next().and_then(Scalar::parse);
                    match (count, item, tok.next()) {
                        (Some(count), Some(item), Some(_)) if !count.is_float() => {
                            Property::List { count, item }
                        }
                        _ => return Err(parse_err(ln, format!("bad list property {line:?}"))),
                    }
                } else {
                    let ty = Scalar::parse(ty)
                        .ok_or_else(|| parse_err(ln, format!("unknown property type {ty:?}")))?;
                    let name = tok
                        .next()
                        .ok_or_else(|| parse_err(ln, "property without a name"))?;
                    Property::Scalar {
                        name: name.to_string(),
                        ty,
                    }
                };
                el.props.push(prop);
            }
            Some(other) => {
                return Err(parse_err(ln, format!("unknown header keyword {other:?}")));
            }
        }
    }
    let encoding = encoding.ok_or_else(|| parse_err(1, "no format line"))?;
    Ok((encoding, elements))
}

/// Value source over the data section.
enum Values<'a> {
    Ascii {
        tokens: std::str::SplitAsciiWhitespace<'a>,
    },
    Binary {
        data: &'a [u8],
        pos: usize,
        big_endian: bool,
        offset: usize,
    },
}

impl Values<'_> {
    fn next(&mut self, ty: Scalar) -> Result<f64, FormatError> {
        match self {
            Values::Ascii { tokens } => {
                let t = tokens.next().ok_or(FormatError::Truncated {
                    format: FORMAT,
                    what: "ascii data",
                    offset: 0,
                    needed: 1,
                    available: 0,
                })?;
                let v = match ty {
                    Scalar::F32 => t.parse::<f32>().map(f64::from).ok(),
                    Scalar::F64 => t.parse::<f64>().ok(),
                    _ => t.parse::<i64>().ok().map(|v| v as f64),
                };
                v.ok_or_else(|| parse_err(0, format!("bad {ty:?} value {t:?} in the data")))
            }
            Values::Binary {
                data,
                pos,
                big_endian,
                offset,
            } => {
                let n = ty.size();
                if data.len() - *pos < n {
                    return Err(FormatError::Truncated {
                        format: FORMAT,
                        what: "binary data",
                        offset: *offset + *pos,
                        needed: n,
                        available: data.len() - *pos,
                    });
                }
                let mut b = [0u8; 8];
                b[..n].copy_from_slice(&data[*pos..*pos + n]);
                *pos += n;
                if *big_endian {
                    b[..n].reverse();
                }
                Ok(match ty {
                    Scalar::I8 => f64::from(b[0] as i8),
                    Scalar::U8 => f64::from(b[0]),
                    Scalar::I16 => f64::from(i16::from_le_bytes([b[0], b[1]])),
                    Scalar::U16 => f64::from(u16::from_le_bytes([b[0], b[1]])),
                    Scalar::I32 => f64::from(i32::from_le_bytes([b[0], b[1], b[2], b[3]])),
                    Scalar::U32 => f64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]])),
                    Scalar::F32 => f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
                    Scalar::F64 => f64::from_le_bytes(b),
                })
            }
        }
    }

    fn remaining_bytes(&self) -> usize {
        match self {
            Values::Ascii { .. } => usize::MAX,
            Values::Binary { data, pos, .. } => data.len() - *pos,
        }
    }
}

/// Parsed columns of one element: scalar columns by name.
struct Columns {
    names: Vec<String>,
    types: Vec<Scalar>,
    data: Vec<Vec<f64>>,
}

impl Columns {
    fn get(&self, name: &str) -> Option<(&[f64], Scalar)> {
        let i = self.names.iter().position(|n| n == name)?;
        Some((&self.data[i], self.types[i]))
    }
}

fn read_element(
    el: &Element,
    values: &mut Values<'_>,
    data_len: usize,
) -> Result<Columns, FormatError> {
    // Bound the count by what the data can hold before reserving anything.
    let min_bytes: usize = el
        .props
        .iter()
        .map(|p| match p {
            Property::Scalar { ty, .. } => ty.size(),
            Property::List { count, .. } => count.size(),
        })
        .sum();
    let limit = match values {
        // Every ascii value takes at least one character and one separator.
        Values::Ascii { .. } => data_len / (2 * el.props.len().max(1)) + 1,
        Values::Binary { .. } => values.remaining_bytes() / min_bytes.max(1),
    };
    if el.count > limit && !el.props.is_empty() {
        return Err(FormatError::BadCount {
            format: FORMAT,
            what: "element count",
            count: i64::try_from(el.count).unwrap_or(i64::MAX),
            max: limit as u64,
            available: values.remaining_bytes().min(data_len),
        });
    }
    let mut cols = Columns {
        names: Vec::new(),
        types: Vec::new(),
        data: Vec::new(),
    };
    for p in &el.props {
        if let Property::Scalar { name, ty } = p {
            cols.names.push(name.clone());
            cols.types.push(*ty);
            cols.data.push(Vec::with_capacity(el.count));
        }
    }
    if el.props.is_empty() {
        return Ok(cols);
    }
    for _ in 0..el.count {
        let mut c = 0;
        for p in &el.props {
            match p {
                Property::Scalar { ty, .. } => {
                    let v = values.next(*ty)?;
                    cols.data[c].push(v);
                    c += 1;
                }
                Property::List { count, item } => {
                    let n = values.next(*count)?;
                    if !(0.0..=values.remaining_bytes().min(data_len) as f64).contains(&n) {
                        return Err(FormatError::BadCount {
                            format: FORMAT,
                            what: "list length",
                            count: n as i64,
                            max: values.remaining_bytes().min(data_len) as u64,
                            available: values.remaining_bytes().min(data_len),
                        });
                    }
                    for _ in 0..n as usize {
                        values.next(*item)?;
                    }
                }
            }
        }
    }
    Ok(cols)
}

/// Reads a PLY line set with options.
pub fn read_with(bytes: &[u8], options: &ReadOptions) -> Result<ReadOutcome, FormatError> {
    let (header, data_start) = split_header(bytes)?;
    let (encoding, elements) = parse_header(header)?;
    let data = &bytes[data_start..];
    let mut values = match encoding {
        Encoding::Ascii => Values::Ascii {
            tokens: std::str::from_utf8(data)
                .map_err(|_| parse_err(0, "ascii PLY data is not text"))?
                .split_ascii_whitespace(),
        },
        Encoding::Le | Encoding::Be => Values::Binary {
            data,
            pos: 0,
            big_endian: encoding == Encoding::Be,
            offset: data_start,
        },
    };
    let mut vertex = None;
    let mut edge = None;
    let mut strand = None;
    for el in &elements {
        let cols = read_element(el, &mut values, data.len())?;
        match el.name.as_str() {
            "vertex" => vertex = Some(cols),
            "edge" => edge = Some(cols),
            "strand" => strand = Some(cols),
            _ => {}
        }
    }
    let vertex = vertex.ok_or_else(|| FormatError::Unsupported {
        format: FORMAT,
        feature: "no vertex element".into(),
    })?;
    let edge = edge.ok_or_else(|| FormatError::Unsupported {
        format: FORMAT,
        feature: "no edge element: not a line set (point clouds and meshes are not strands)".into(),
    })?;
    let coord = |n: &str| {
        vertex
            .get(n)
            .map(|(c, _)| c)
            .ok_or_else(|| FormatError::Unsupported {
                format: FORMAT,
                feature: format!("vertex element without property {n}"),
            })
    };
    let (x, y, z) = (coord("x")?, coord("y")?, coord("z")?);
    let nv = x.len();
    let (v1, v2) = match (edge.get("vertex1"), edge.get("vertex2")) {
        (Some((a, _)), Some((b, _))) => (a, b),
        _ => {
            return Err(FormatError::Unsupported {
                format: FORMAT,
                feature: "edge element without vertex1/vertex2".into(),
            });
        }
    };
    // Adjacency with at most two neighbours per vertex.
    const NONE: usize = usize::MAX;
    let mut nb = vec![[NONE; 2]; nv];
    for (e, (&a, &b)) in v1.iter().zip(v2).enumerate() {
        let ok = |v: f64| v >= 0.0 && v < nv as f64 && v.fract() == 0.0;
        if !ok(a) || !ok(b) || a == b {
            return Err(FormatError::Inconsistent {
                format: FORMAT,
                message: format!(
                    "edge {e} ({a}, {b}) is not a pair of distinct vertex indices < {nv}"
                ),
            });
        }
        let (a, b) = (a as usize, b as usize);
        for (u, v) in [(a, b), (b, a)] {
            let slot =
                nb[u]
                    .iter()
                    .position(|&s| s == NONE)
                    .ok_or_else(|| FormatError::Unsupported {
                        format: FORMAT,
                        feature: format!("vertex {u} has more than two edges (branching strands)"),
                    })?;
            if nb[u][1 - slot] == v {
                return Err(FormatError::Inconsistent {
                    format: FORMAT,
                    message: format!("duplicate edge between {u} and {v}"),
                });
            }
            nb[u][slot] = v;
        }
    }
    let degree = |v: usize| nb[v].iter().filter(|&&s| s != NONE).count();
    let mut visited = vec![false; nv];
    let mut order = Vec::with_capacity(nv);
    let mut counts = Vec::new();
    for start in 0..nv {
        if visited[start] || degree(start) == 2 {
            continue;
        }
        let begin = order.len();
        let (mut prev, mut cur) = (NONE, start);
        loop {
            visited[cur] = true;
            order.push(cur);
            let next = nb[cur].iter().copied().find(|&n| n != NONE && n != prev);
            match next {
                Some(n) if !visited[n] => {
                    prev = cur;
                    cur = n;
                }
                _ => break,
            }
        }
        counts.push(order.len() - begin);
    }
    if let Some(v) = visited.iter().position(|&s| !s) {
        return Err(FormatError::Unsupported {
            format: FORMAT,
            feature: format!("vertex {v} lies on a closed loop of edges (cyclic strands)"),
        });
    }
    let points: Vec<Vec3> = order
        .iter()
        .map(|&i| Vec3::new(x[i] as f32, y[i] as f32, z[i] as f32))
        .collect();
    let point_width = vertex
        .get("width")
        .or_else(|| vertex.get("thickness"))
        .map(|(w, _)| order.iter().map(|&i| w[i] as f32).collect::<Vec<_>>());
    let point_color = match (vertex.get("red"), vertex.get("green"), vertex.get("blue")) {
        (Some((r, tr)), Some((g, _)), Some((b, _))) => {
            let scale = if tr.is_float() { 1.0 } else { 1.0 / 255.0 };
            Some(
                order
                    .iter()
                    .map(|&i| {
                        Vec3::new(
                            (r[i] * scale) as f32,
                            (g[i] * scale) as f32,
                            (b[i] * scale) as f32,
                        )
                    })
                    .collect::<Vec<_>>(),
            )
        }
        _ => None,
    };
    let mut raw = RawStrands {
        points,
        counts,
        point_width,
        point_color,
        ..RawStrands::default()
    };
    if let Some(st) = strand {
        let s = raw.counts.len();
        let matches = |c: &[f64]| c.len() == s;
        if let Some((w, _)) = st.get("width")
            && matches(w)
        {
            raw.width = Some(w.iter().map(|&v| v as f32).collect());
        }
        if let Some((g, _)) = st.get("guide")
            && matches(g)
        {
            raw.guide = Some(g.iter().map(|&v| v != 0.0).collect());
        }
        if let Some((o, _)) = st.get("origin")
            && matches(o)
        {
            let origins: Option<Vec<StrandOrigin>> = o
                .iter()
                .map(|&v| StrandOrigin::from_code(v as i64))
                .collect();
            raw.origin = Some(origins.ok_or_else(|| FormatError::Inconsistent {
                format: FORMAT,
                message: "strand origin codes must be 0, 1 or 2".into(),
            })?);
        }
        if let (Some((u, _)), Some((v, _))) = (st.get("root_u"), st.get("root_v"))
            && matches(u)
            && matches(v)
        {
            raw.root_uv = Some(
                u.iter()
                    .zip(v)
                    .map(|(&u, &v)| Vec2::new(u as f32, v as f32))
                    .collect(),
            );
        }
        // A per-point width column overrides per-strand widths except at the root, which
        // `finish` takes from the points; keep the strand element's widths when there is none.
    }
    raw.finish(FORMAT, options)
}

/// Writes a PLY line set (see the module docs for the layout).
///
/// Fails with [`FormatError::Unsupported`] beyond `i32::MAX` points (the edge indices are `int`).
pub fn write<W: Write>(groom: &Groom, writer: W, encoding: PlyEncoding) -> Result<(), FormatError> {
    let np = groom.point_count();
    if i32::try_from(np).is_err() {
        return Err(FormatError::Unsupported {
            format: FORMAT,
            feature: "more than i32::MAX points".into(),
        });
    }
    let ne = np - groom.strand_count();
    let pw = groom.point_widths();
    let pc = groom.point_colors();
    let uv = groom.root_uvs();
    let mut h = String::new();
    h.push_str("ply\n");
    h.push_str(match encoding {
        PlyEncoding::Ascii => "format ascii 1.0\n",
        PlyEncoding::BinaryLittleEndian => "format binary_little_endian 1.0\n",
    });
    h.push_str("comment hairgen hair-groom strands; units: metres, +Y up\n");
    h.push_str(&format!(
        "element vertex {np}\nproperty float x\nproperty float y\nproperty float z\n"
    ));
    if pw.is_some() {
        h.push_str("property float width\n");
    }
    if pc.is_some() {
        h.push_str("property float red\nproperty float green\nproperty float blue\n");
    }
    h.push_str(&format!(
        "element edge {ne}\nproperty int vertex1\nproperty int vertex2\n"
    ));
    h.push_str(&format!(
        "element strand {}\nproperty float width\nproperty uchar guide\nproperty uchar origin\n",
        groom.strand_count()
    ));
    if uv.is_some() {
        h.push_str("property float root_u\nproperty float root_v\n");
    }
    h.push_str("end_header\n");
    let mut w = ChunkWriter::new(writer);
    w.bytes(h.as_bytes())?;
    let ascii = encoding == PlyEncoding::Ascii;
    let mut line = String::new();
    for (i, p) in groom.points().iter().enumerate() {
        if ascii {
            line.clear();
            line.push_str(&format!("{} {} {}", p.x, p.y, p.z));
            if let Some(pw) = pw {
                line.push_str(&format!(" {}", pw[i]));
            }
            if let Some(pc) = pc {
                line.push_str(&format!(" {} {} {}", pc[i].x, pc[i].y, pc[i].z));
            }
            line.push('\n');
            w.bytes(line.as_bytes())?;
        } else {
            w.vec3(*p)?;
            if let Some(pw) = pw {
                w.f32(pw[i])?;
            }
            if let Some(pc) = pc {
                w.vec3(pc[i])?;
            }
        }
    }
    for win in groom.offsets().windows(2) {
        for a in win[0]..win[1] - 1 {
            // a + 1 < np ≤ i32::MAX, checked above.
            if ascii {
                w.bytes(format!("{} {}\n", a, a + 1).as_bytes())?;
            } else {
                w.i32(a as i32)?;
                w.i32(a as i32 + 1)?;
            }
        }
    }
    for s in groom.strands() {
        let a = s.attributes;
        if ascii {
            line.clear();
            line.push_str(&format!(
                "{} {} {}",
                a.width,
                u8::from(a.guide),
                a.origin.code()
            ));
            if let Some(uv) = a.root_uv {
                line.push_str(&format!(" {} {}", uv.x, uv.y));
            }
            line.push('\n');
            w.bytes(line.as_bytes())?;
        } else {
            w.f32(a.width)?;
            w.bytes(&[u8::from(a.guide), a.origin.code()])?;
            if let Some(uv) = a.root_uv {
                w.f32(uv.x)?;
                w.f32(uv.y)?;
            }
        }
    }
    w.finish()?;
    Ok(())
}
