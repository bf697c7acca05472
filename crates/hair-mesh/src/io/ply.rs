//! Stanford PLY reading and writing (ascii, binary little endian, binary big endian), by hand.
//!
//! Read: any elements and properties (unknown ones are skipped). The `vertex` element gives
//! `x y z`, optional `nx ny nz`, colours `red green blue [alpha]` (also `r g b a` or
//! `diffuse_red ...`; 8-bit values `/255`, 16-bit `/65535`, floats as is) and UVs
//! (`s t`, `u v`, `texture_u texture_v` or `texture_s texture_t`). The `face` element's list
//! property `vertex_indices` (or `vertex_index`) gives polygons, triangulated as fans
//! `(0, i, i+1)`. A `comment TextureFile <name>` (MeshLab convention) names the texture.

use std::io::Write;
use std::path::{Path, PathBuf};

use glam::{Vec2, Vec3};

use super::{
    Format, IoError, Location, encode_png, io_error, load_texture_file, malformed, memory_path,
    mesh_error, read_file, truncated, unsupported, write_atomic,
};
use crate::mesh::{MeshDiagnostics, TriMesh, Validation, VertexAttributes};

/// How a PLY body is encoded.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum PlyEncoding {
    /// Whitespace-separated text, one element per line.
    Ascii,
    /// Binary, little endian (what [`write_ply`] writes).
    #[default]
    BinaryLittleEndian,
    /// Binary, big endian.
    BinaryBigEndian,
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
    /// Divisor that maps this type's full range to `[0, 1]` for colours.
    fn color_scale(self) -> f64 {
        match self {
            Scalar::U8 => 255.0,
            Scalar::I8 => 127.0,
            Scalar::U16 => 65535.0,
            Scalar::I16 => 32767.0,
            Scalar::U32 => u32::MAX as f64,
            Scalar::I32 => i32::MAX as f64,
            Scalar::F32 | Scalar::F64 => 1.0,
        }
    }
    /// Decodes one value from `b` (exactly `self.size()` bytes).
    #[inline]
    fn decode(self, b: &[u8], big: bool) -> f64 {
        macro_rules! num {
            ($t:ty, $n:expr) => {{
                let mut a = [0u8; $n];
                a.copy_from_slice(&b[..$n]);
                (if big {
                    <$t>::from_be_bytes(a)
                } else {
                    <$t>::from_le_bytes(a)
                }) as f64
            }};
        }
        match self {
            Scalar::I8 => b[0] as i8 as f64,
            Scalar::U8 => b[0] as f64,
            Scalar::I16 => num!(i16, 2),
            Scalar::U16 => num!(u16, 2),
            Scalar::I32 => num!(i32, 4),
            Scalar::U32 => num!(u32, 4),
            Scalar::F32 => num!(f32, 4),
            Scalar::F64 => num!(f64, 8),
        }
    }
}

#[derive(Clone, Debug)]
enum Kind {
    Scalar(Scalar),
    List { count: Scalar, item: Scalar },
}

#[derive(Clone, Debug)]
struct Property {
    name: String,
    kind: Kind,
}

#[derive(Clone, Debug)]
struct Element {
    name: String,
    count: usize,
    props: Vec<Property>,
}

struct Header {
    encoding: PlyEncoding,
    elements: Vec<Element>,
    texture_file: Option<String>,
    /// Byte offset of the body.
    body_start: usize,
    /// Number of header lines (the body's first line is `header_lines + 1`).
    header_lines: usize,
}

fn header_error(line: usize, message: impl Into<String>) -> IoError {
    malformed(Format::Ply, Location::Line(line), message)
}

fn parse_header(bytes: &[u8]) -> Result<Header, IoError> {
    if !bytes.starts_with(b"ply") {
        return Err(header_error(1, "the file does not start with `ply`"));
    }
    let mut pos = 0usize;
    let mut lineno = 0usize;
    let mut encoding = None;
    let mut elements: Vec<Element> = Vec::new();
    let mut texture_file = None;
    loop {
        let Some(nl) = bytes[pos..].iter().position(|&b| b == b'\n') else {
            return Err(truncated(
                Format::Ply,
                Location::Line(lineno + 1),
                "`end_header`",
            ));
        };
        lineno += 1;
        let raw = &bytes[pos..pos + nl];
        pos += nl + 1;
        let line = std::str::from_utf8(raw)
            .map_err(|_| header_error(lineno, "the header is not text"))?
            .trim_end_matches('\r');
        let mut w = line.split_ascii_whitespace();
        let key = w.next().unwrap_or("");
        match key {
            "ply" if lineno == 1 => {}
            "" if lineno > 1 => {}
            "format" => {
                encoding = Some(match (w.next(), w.next()) {
                    (Some("ascii"), Some(_)) => PlyEncoding::Ascii,
                    (Some("binary_little_endian"), Some(_)) => PlyEncoding::BinaryLittleEndian,
                    (Some("binary_big_endian"), Some(_)) => PlyEncoding::BinaryBigEndian,
                    _ => {
                        return Err(header_error(
                            lineno,
                            format!("unknown format line {line:?}"),
                        ));
                    }
                });
            }
            "comment" => {
                let rest = line["comment".len()..].trim();
                if let Some(name) = rest.strip_prefix("TextureFile") {
                    let name = name.trim();
                    if !name.is_empty() {
                        texture_file = Some(name.to_string());
                    }
                }
            }
            "obj_info" => {}
            "element" => {
                let (Some(name), Some(count)) = (w.next(), w.next()) else {
                    return Err(header_error(lineno, "`element` needs a name and a count"));
                };
                let count: usize = count
                    .parse()
                    .map_err(|_| header_error(lineno, format!("bad element count {count:?}")))?;
                elements.push(Element {
                    name: name.to_string(),
                    count,
                    props: Vec::new(),
                });
            }
            "property" => {
                let Some(el) = elements.last_mut() else {
                    return Err(header_error(lineno, "`property` before any `element`"));
                };
                let bad = || header_error(lineno, format!("bad property line {line:?}"));
                let t = w.next().ok_or_else(bad)?;
                let kind = if t == "list" {
                    let c = w.next().and_then(Scalar::parse).ok_or_else(bad)?;
                    let i = w.next().and_then(Scalar::parse).ok_or_else(bad)?;
                    if c.is_float() {
                        return Err(header_error(lineno, "a list count must be an integer type"));
                    }
                    Kind::List { count: c, item: i }
                } else {
                    Kind::Scalar(Scalar::parse(t).ok_or_else(bad)?)
                };
                let name = w.next().ok_or_else(bad)?;
                el.props.push(Property {
                    name: name.to_string(),
                    kind,
                });
            }
            "end_header" => break,
            _ => {
                return Err(header_error(
                    lineno,
                    format!("unknown header line {line:?}"),
                ));
            }
        }
    }
    let encoding =
        encoding.ok_or_else(|| header_error(lineno, "the header has no `format` line"))?;
    Ok(Header {
        encoding,
        elements,
        texture_file,
        body_start: pos,
        header_lines: lineno,
    })
}

/// Index of the vertex property with one of `names`.
fn find(props: &[Property], names: &[&str]) -> Option<(usize, Scalar)> {
    props.iter().enumerate().find_map(|(i, p)| match p.kind {
        Kind::Scalar(s) if names.contains(&p.name.as_str()) => Some((i, s)),
        _ => None,
    })
}

/// Where each vertex attribute lives among the vertex properties.
/// A vertex property: its index among the element's properties and its type.
type Slot = (usize, Scalar);

struct VertexLayout {
    pos: [Slot; 3],
    normal: Option<[Slot; 3]>,
    /// `red green blue` and optional `alpha`.
    color: Option<([Slot; 3], Option<Slot>)>,
    uv: Option<[(usize, Scalar); 2]>,
}

fn vertex_layout(el: &Element) -> Result<VertexLayout, IoError> {
    let p = &el.props;
    let triple = |a: &[&str], b: &[&str], c: &[&str]| match (find(p, a), find(p, b), find(p, c)) {
        (Some(x), Some(y), Some(z)) => Some([x, y, z]),
        _ => None,
    };
    let pos = triple(&["x"], &["y"], &["z"]).ok_or_else(|| {
        unsupported(
            Format::Ply,
            Location::File,
            "the vertex element has no `x y z` scalar properties",
        )
    })?;
    let normal = triple(&["nx"], &["ny"], &["nz"]);
    let color = triple(
        &["red", "r", "diffuse_red"],
        &["green", "g", "diffuse_green"],
        &["blue", "b", "diffuse_blue"],
    )
    .map(|rgb| (rgb, find(p, &["alpha", "a", "diffuse_alpha"])));
    let uv = [
        ("s", "t"),
        ("u", "v"),
        ("texture_u", "texture_v"),
        ("texture_s", "texture_t"),
    ]
    .iter()
    .find_map(|(u, v)| match (find(p, &[u]), find(p, &[v])) {
        (Some(a), Some(b)) => Some([a, b]),
        _ => None,
    });
    Ok(VertexLayout {
        pos,
        normal,
        color,
        uv,
    })
}

#[derive(Default)]
struct Out {
    positions: Vec<Vec3>,
    normals: Option<Vec<Vec3>>,
    colors: Option<Vec<[f32; 4]>>,
    uvs: Option<Vec<Vec2>>,
    triangles: Vec<[u32; 3]>,
}

impl Out {
    fn start(&mut self, layout: &VertexLayout, cap: usize) {
        self.positions = Vec::with_capacity(cap);
        self.normals = layout.normal.map(|_| Vec::with_capacity(cap));
        self.colors = layout.color.map(|_| Vec::with_capacity(cap));
        self.uvs = layout.uv.map(|_| Vec::with_capacity(cap));
    }
    /// Adds one vertex whose property values are given by `get(property index)`.
    #[inline]
    fn push_vertex(&mut self, layout: &VertexLayout, get: impl Fn(usize, Scalar) -> f64) {
        let g = |(i, s): (usize, Scalar)| get(i, s) as f32;
        let [x, y, z] = layout.pos;
        self.positions.push(Vec3::new(g(x), g(y), g(z)));
        if let (Some(ns), Some([a, b, c])) = (self.normals.as_mut(), layout.normal) {
            ns.push(Vec3::new(g(a), g(b), g(c)));
        }
        if let (Some(cs), Some((rgb, alpha))) = (self.colors.as_mut(), layout.color) {
            let gc = |(i, s): (usize, Scalar)| (get(i, s) / s.color_scale()) as f32;
            cs.push([
                gc(rgb[0]),
                gc(rgb[1]),
                gc(rgb[2]),
                alpha.map(gc).unwrap_or(1.0),
            ]);
        }
        if let (Some(us), Some([u, v])) = (self.uvs.as_mut(), layout.uv) {
            us.push(Vec2::new(g(u), g(v)));
        }
    }
    /// Adds the fan triangulation of a polygon with `n` corners given by `corner(k)`.
    #[inline]
    fn push_polygon(&mut self, n: usize, corner: impl Fn(usize) -> f64) {
        let idx = |k: usize| {
            let v = corner(k);
            if v >= 0.0 && v < u32::MAX as f64 && v.fract() == 0.0 {
                v as u32
            } else {
                u32::MAX // out of range: reported by validation
            }
        };
        if n < 3 {
            // Degenerate: kept as a repeated-index triangle so validation reports it.
            let a = if n > 0 { idx(0) } else { 0 };
            self.triangles.push([a, a, a]);
            return;
        }
        let a = idx(0);
        let mut b = idx(1);
        for k in 2..n {
            let c = idx(k);
            self.triangles.push([a, b, c]);
            b = c;
        }
    }
}

fn face_list(el: &Element) -> Option<usize> {
    el.props.iter().position(|p| {
        matches!(p.kind, Kind::List { .. })
            && (p.name == "vertex_indices" || p.name == "vertex_index")
    })
}

fn read_binary(bytes: &[u8], header: &Header, out: &mut Out) -> Result<(), IoError> {
    let big = header.encoding == PlyEncoding::BinaryBigEndian;
    let mut pos = header.body_start;
    let trunc =
        |at: usize, what: &str| truncated(Format::Ply, Location::Byte(at as u64), what.to_string());
    for el in &header.elements {
        let is_vertex = el.name == "vertex";
        let face_prop = (el.name == "face").then(|| face_list(el)).flatten();
        let fixed: Option<Vec<usize>> = el
            .props
            .iter()
            .scan(0usize, |off, p| match p.kind {
                Kind::Scalar(s) => {
                    let o = *off;
                    *off += s.size();
                    Some(Some(o))
                }
                Kind::List { .. } => Some(None),
            })
            .collect();
        if let Some(offsets) = fixed {
            // Fixed-size records: check the whole block once, then decode in bulk.
            let size: usize = el
                .props
                .iter()
                .map(|p| match p.kind {
                    Kind::Scalar(s) => s.size(),
                    Kind::List { .. } => 0,
                })
                .sum();
            let len = el
                .count
                .checked_mul(size)
                .filter(|l| pos.checked_add(*l).is_some_and(|e| e <= bytes.len()));
            let Some(len) = len else {
                return Err(trunc(
                    bytes.len(),
                    &format!("{} `{}` records of {size} bytes", el.count, el.name),
                ));
            };
            let block = &bytes[pos..pos + len];
            if is_vertex {
                let layout = vertex_layout(el)?;
                out.start(&layout, el.count);
                // size > 0: the layout found x y z.
                for rec in block.chunks_exact(size.max(1)) {
                    out.push_vertex(&layout, |i, s| s.decode(&rec[offsets[i]..], big));
                }
            }
            pos += len;
            continue;
        }
        // Records with lists: walk them one by one.
        let layout = if is_vertex {
            Some(vertex_layout(el)?)
        } else {
            None
        };
        if let Some(l) = &layout {
            out.start(l, el.count.min(bytes.len() / 4));
        }
        if face_prop.is_some() {
            out.triangles.reserve(el.count.min(bytes.len() / 4));
        }
        let mut offs = vec![0usize; el.props.len()];
        for r in 0..el.count {
            for (k, p) in el.props.iter().enumerate() {
                offs[k] = pos;
                let need = match p.kind {
                    Kind::Scalar(s) => s.size(),
                    Kind::List { count, item } => {
                        let Some(cb) = bytes.get(pos..pos + count.size()) else {
                            return Err(trunc(
                                pos,
                                &format!("`{}` record {r} of {}", el.name, el.count),
                            ));
                        };
                        let n = count.decode(cb, big);
                        if n < 0.0 {
                            return Err(malformed(
                                Format::Ply,
                                Location::Byte(pos as u64),
                                format!("negative list length {n} in `{}` record {r}", el.name),
                            ));
                        }
                        let n = n as usize;
                        let need = count.size() + n.saturating_mul(item.size());
                        if pos.saturating_add(need) > bytes.len() {
                            return Err(trunc(
                                pos,
                                &format!("`{}` record {r} of {}", el.name, el.count),
                            ));
                        }
                        if face_prop == Some(k) {
                            let data = &bytes[pos + count.size()..pos + need];
                            let isz = item.size();
                            out.push_polygon(n, |c| item.decode(&data[c * isz..], big));
                        }
                        need
                    }
                };
                if pos.saturating_add(need) > bytes.len() {
                    return Err(trunc(
                        pos,
                        &format!("`{}` record {r} of {}", el.name, el.count),
                    ));
                }
                pos += need;
            }
            if let Some(l) = &layout {
                out.push_vertex(l, |i, s| s.decode(&bytes[offs[i]..], big));
            }
        }
    }
    Ok(())
}

fn parse_number(tok: &str, s: Scalar) -> Option<f64> {
    if s.is_float() {
        tok.parse::<f64>().ok()
    } else {
        tok.parse::<i64>()
            .ok()
            .map(|v| v as f64)
            .or_else(|| tok.parse::<f64>().ok())
    }
}

fn read_ascii(bytes: &[u8], header: &Header, out: &mut Out) -> Result<(), IoError> {
    let body = &bytes[header.body_start..];
    let mut lines = body.split(|&b| b == b'\n').enumerate();
    let first_line = header.header_lines + 1;
    let mut vals: Vec<f64> = Vec::new();
    for el in &header.elements {
        let layout = if el.name == "vertex" {
            let l = vertex_layout(el)?;
            out.start(&l, el.count.min(body.len() / 2));
            Some(l)
        } else {
            None
        };
        let face_prop = (el.name == "face").then(|| face_list(el)).flatten();
        if face_prop.is_some() {
            out.triangles.reserve(el.count.min(body.len() / 2));
        }
        let mut r = 0;
        while r < el.count {
            let Some((i, raw)) = lines.next() else {
                return Err(truncated(
                    Format::Ply,
                    Location::Line(first_line + body.split(|&b| b == b'\n').count()),
                    format!("{} more `{}` records", el.count - r, el.name),
                ));
            };
            let lineno = first_line + i;
            let line = std::str::from_utf8(raw)
                .map_err(|_| malformed(Format::Ply, Location::Line(lineno), "not text"))?;
            let mut toks = line.split_ascii_whitespace().peekable();
            if toks.peek().is_none() {
                continue; // blank line
            }
            let err = |m: String| malformed(Format::Ply, Location::Line(lineno), m);
            vals.clear();
            let mut face: Option<(usize, usize)> = None; // (start in vals, n)
            for (k, p) in el.props.iter().enumerate() {
                match p.kind {
                    Kind::Scalar(s) => {
                        let t = toks.next().ok_or_else(|| {
                            err(format!(
                                "`{}` record has too few values (missing `{}`)",
                                el.name, p.name
                            ))
                        })?;
                        vals.push(
                            parse_number(t, s)
                                .ok_or_else(|| err(format!("bad number {t:?} for `{}`", p.name)))?,
                        );
                    }
                    Kind::List { count, item } => {
                        let t = toks.next().ok_or_else(|| {
                            err(format!(
                                "`{}` record has too few values (missing `{}`)",
                                el.name, p.name
                            ))
                        })?;
                        let n = parse_number(t, count)
                            .filter(|n| *n >= 0.0 && n.fract() == 0.0)
                            .ok_or_else(|| err(format!("bad list length {t:?}")))?
                            as usize;
                        let start = vals.len();
                        for _ in 0..n {
                            let t = toks.next().ok_or_else(|| {
                                err(format!(
                                    "list `{}` announces {n} values but the line ends",
                                    p.name
                                ))
                            })?;
                            vals.push(
                                parse_number(t, item).ok_or_else(|| {
                                    err(format!("bad number {t:?} in `{}`", p.name))
                                })?,
                            );
                        }
                        if face_prop == Some(k) {
                            face = Some((start, n));
                        }
                        vals.push(n as f64); // keep indices of later scalars aligned per property
                    }
                }
            }
            if toks.next().is_some() {
                return Err(err(format!(
                    "`{}` record has more values than the header declares",
                    el.name
                )));
            }
            if let Some(l) = &layout {
                if el.props.iter().all(|p| matches!(p.kind, Kind::Scalar(_))) {
                    out.push_vertex(l, |i, _| vals[i]);
                } else {
                    return Err(unsupported(
                        Format::Ply,
                        Location::Line(lineno),
                        "list properties in the vertex element of an ascii PLY",
                    ));
                }
            }
            if let Some((start, n)) = face {
                out.push_polygon(n, |c| vals[start + c]);
            }
            r += 1;
        }
    }
    Ok(())
}

fn read_ply_bytes(
    bytes: &[u8],
    base_dir: Option<&Path>,
    validation: Validation,
) -> Result<(TriMesh, MeshDiagnostics), IoError> {
    let header = parse_header(bytes)?;
    if !header.elements.iter().any(|e| e.name == "vertex") {
        return Err(unsupported(
            Format::Ply,
            Location::File,
            "the file has no `vertex` element",
        ));
    }
    if !header
        .elements
        .iter()
        .any(|e| e.name == "face" && face_list(e).is_some())
    {
        return Err(unsupported(
            Format::Ply,
            Location::File,
            "the file has no `face` element with a `vertex_indices` list (point clouds are not meshes)",
        ));
    }
    let mut out = Out::default();
    match header.encoding {
        PlyEncoding::Ascii => read_ascii(bytes, &header, &mut out)?,
        _ => read_binary(bytes, &header, &mut out)?,
    }
    let texture = match (&header.texture_file, base_dir) {
        (Some(name), Some(dir)) if out.uvs.is_some() => {
            Some(load_texture_file(&dir.join(name), &memory_path())?)
        }
        _ => None,
    };
    let attributes = VertexAttributes {
        normals: out.normals,
        colors: out.colors,
        uvs: out.uvs,
        texture,
    };
    TriMesh::with_attributes(out.positions, out.triangles, attributes, validation)
        .map_err(mesh_error)
}

/// Reads a PLY file (ascii, binary little or big endian). A `comment TextureFile` texture is
/// loaded from the file's directory when the vertices have UVs.
///
/// # Errors
/// [`IoError`] naming the file and the line (header, ascii body) or byte offset (binary body).
pub fn read_ply(
    path: &Path,
    validation: Validation,
) -> Result<(TriMesh, MeshDiagnostics), IoError> {
    let bytes = read_file(path)?;
    let base = dir_of(path);
    read_ply_bytes(&bytes, Some(&base), validation).map_err(|e| e.at_path(path))
}

/// Reads PLY data from `reader`. `base_dir` is where a `comment TextureFile` texture is looked
/// up; with `None` the texture reference is ignored. See [`read_ply`].
pub fn read_ply_from(
    mut reader: impl std::io::Read,
    base_dir: Option<&Path>,
    validation: Validation,
) -> Result<(TriMesh, MeshDiagnostics), IoError> {
    let bytes = super::read_all(&mut reader)?;
    read_ply_bytes(&bytes, base_dir, validation)
}

pub(crate) fn dir_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

fn write_ply_file(path: &Path, mesh: &TriMesh, encoding: PlyEncoding) -> Result<(), IoError> {
    let texture_name = match (mesh.texture(), mesh.uvs()) {
        (Some(tex), Some(_)) => {
            let stem = path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "mesh".into());
            let name = format!("{stem}.png");
            let png_path = dir_of(path).join(&name);
            write_atomic(&png_path, &encode_png(tex, &png_path)?)?;
            Some(name)
        }
        _ => None,
    };
    let mut buf = Vec::with_capacity(mesh.vertex_count() * 40 + mesh.face_count() * 13 + 512);
    write_ply_to(&mut buf, mesh, encoding, texture_name.as_deref())
        .map_err(|e| io_error(path, e))?;
    write_atomic(path, &buf)
}

/// Writes `mesh` as binary little-endian PLY (and `<stem>.png` next to it when the mesh has a
/// texture and UVs, referenced by `comment TextureFile`).
pub fn write_ply(path: &Path, mesh: &TriMesh) -> Result<(), IoError> {
    write_ply_file(path, mesh, PlyEncoding::BinaryLittleEndian)
}

/// Writes `mesh` as ascii PLY (and its texture as `<stem>.png`, as [`write_ply`] does).
pub fn write_ply_ascii(path: &Path, mesh: &TriMesh) -> Result<(), IoError> {
    write_ply_file(path, mesh, PlyEncoding::Ascii)
}

/// Writes `mesh` as PLY to `out`: vertex `float x y z`, `float nx ny nz`, `uchar red green blue
/// alpha` (colours × 255, rounded, clamped), `float s t` (each when present); face
/// `list uchar int vertex_indices`. `texture_file` adds `comment TextureFile <name>`.
pub fn write_ply_to(
    out: impl Write,
    mesh: &TriMesh,
    encoding: PlyEncoding,
    texture_file: Option<&str>,
) -> std::io::Result<()> {
    let mut w = std::io::BufWriter::with_capacity(1 << 20, out);
    let fmt = match encoding {
        PlyEncoding::Ascii => "ascii",
        PlyEncoding::BinaryLittleEndian => "binary_little_endian",
        PlyEncoding::BinaryBigEndian => "binary_big_endian",
    };
    writeln!(w, "ply\nformat {fmt} 1.0\ncomment written by hair-mesh")?;
    if let Some(t) = texture_file {
        writeln!(w, "comment TextureFile {t}")?;
    }
    writeln!(w, "element vertex {}", mesh.vertex_count())?;
    writeln!(w, "property float x\nproperty float y\nproperty float z")?;
    let (ns, cs, uvs) = (mesh.normals(), mesh.colors(), mesh.uvs());
    if ns.is_some() {
        writeln!(w, "property float nx\nproperty float ny\nproperty float nz")?;
    }
    if cs.is_some() {
        writeln!(
            w,
            "property uchar red\nproperty uchar green\nproperty uchar blue\nproperty uchar alpha"
        )?;
    }
    if uvs.is_some() {
        writeln!(w, "property float s\nproperty float t")?;
    }
    writeln!(
        w,
        "element face {}\nproperty list uchar int vertex_indices\nend_header",
        mesh.face_count()
    )?;
    let q = |c: f32| (c.clamp(0.0, 1.0) * 255.0).round() as u8;
    let big = encoding == PlyEncoding::BinaryBigEndian;
    let f = |x: f32| {
        if big {
            x.to_be_bytes()
        } else {
            x.to_le_bytes()
        }
    };
    let mut rec: Vec<u8> = Vec::with_capacity(64);
    for (i, p) in mesh.positions().iter().enumerate() {
        if encoding == PlyEncoding::Ascii {
            write!(w, "{} {} {}", p.x, p.y, p.z)?;
            if let Some(ns) = ns {
                let n = ns[i];
                write!(w, " {} {} {}", n.x, n.y, n.z)?;
            }
            if let Some(cs) = cs {
                let c = cs[i];
                write!(w, " {} {} {} {}", q(c[0]), q(c[1]), q(c[2]), q(c[3]))?;
            }
            if let Some(uvs) = uvs {
                write!(w, " {} {}", uvs[i].x, uvs[i].y)?;
            }
            writeln!(w)?;
        } else {
            rec.clear();
            for x in p.to_array() {
                rec.extend_from_slice(&f(x));
            }
            if let Some(ns) = ns {
                for x in ns[i].to_array() {
                    rec.extend_from_slice(&f(x));
                }
            }
            if let Some(cs) = cs {
                rec.extend(cs[i].map(q));
            }
            if let Some(uvs) = uvs {
                rec.extend_from_slice(&f(uvs[i].x));
                rec.extend_from_slice(&f(uvs[i].y));
            }
            w.write_all(&rec)?;
        }
    }
    for t in mesh.triangles() {
        if encoding == PlyEncoding::Ascii {
            writeln!(w, "3 {} {} {}", t[0], t[1], t[2])?;
        } else {
            let mut r = [0u8; 13];
            r[0] = 3;
            for (k, &i) in t.iter().enumerate() {
                let b = if big {
                    (i as i32).to_be_bytes()
                } else {
                    (i as i32).to_le_bytes()
                };
                r[1 + 4 * k..5 + 4 * k].copy_from_slice(&b);
            }
            w.write_all(&r)?;
        }
    }
    w.flush()
}
