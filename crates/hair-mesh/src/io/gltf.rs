//! glTF 2.0 / GLB reading (via the `gltf` crate for JSON, validation and the GLB container;
//! buffers, accessors and images decoded here with explicit bounds checks) and GLB writing.

use std::borrow::Cow;
use std::path::Path;

use ::gltf::Semantic;
use ::gltf::accessor::{DataType, Dimensions};
use ::gltf::mesh::Mode;
use base64::Engine as _;
use glam::{Mat3, Mat4, Vec2, Vec3};

use super::{
    Format, IoError, Location, decode_texture, encode_png, malformed, memory_path, mesh_error,
    read_file, truncated, unsupported, write_atomic,
};
use crate::io::ply::dir_of;
use crate::mesh::{MeshDiagnostics, Texture, TriMesh, Validation, VertexAttributes};

/// Reads a `.gltf` or `.glb` file: every triangle primitive of every node of the default
/// scene (else the first scene, else every root node), with node transforms applied to
/// positions (and the inverse-transpose to normals; winding flipped under mirroring).
/// Attributes: `POSITION`, `NORMAL`, `TEXCOORD_0` (v flipped to v-up), `COLOR_0` (float,
/// normalised u8/u16; RGB or RGBA). The base-colour texture (buffer view, data URI or file next
/// to the glTF) becomes the mesh texture.
///
/// Primitives are merged; a primitive without `COLOR_0` gets white, one without `TEXCOORD_0`
/// gets `(0, 0)`, and if any primitive lacks `NORMAL` the merged mesh has no normals.
///
/// # Errors
/// [`IoError`] naming the file (byte offsets for GLB container errors); non-triangle modes,
/// sparse accessors, compressed meshes (Draco, meshopt) and several different base-colour
/// textures are [`IoError::Unsupported`].
pub fn read_gltf(
    path: &Path,
    validation: Validation,
) -> Result<(TriMesh, MeshDiagnostics), IoError> {
    let bytes = read_file(path)?;
    let base = dir_of(path);
    read_gltf_bytes(&bytes, Some(&base), validation).map_err(|e| e.at_path(path))
}

/// Reads glTF JSON or GLB bytes from memory. External files (buffers or images referenced by a
/// relative URI) cannot be resolved and are [`IoError::MissingResource`]; data URIs and GLB
/// chunks work. See [`read_gltf`].
pub fn read_gltf_from_slice(
    bytes: &[u8],
    validation: Validation,
) -> Result<(TriMesh, MeshDiagnostics), IoError> {
    read_gltf_bytes(bytes, None, validation)
}

const GLB_MAGIC: &[u8; 4] = b"glTF";
const CHUNK_JSON: u32 = 0x4E4F_534A;
const CHUNK_BIN: u32 = 0x004E_4942;

fn u32_at(b: &[u8], at: usize) -> Option<u32> {
    Some(u32::from_le_bytes(b.get(at..at + 4)?.try_into().ok()?))
}

/// Checks the GLB container (header and chunk bounds) so truncation is reported with an offset.
fn check_glb(bytes: &[u8]) -> Result<(), IoError> {
    let t =
        |at: usize, what: &str| truncated(Format::Glb, Location::Byte(at as u64), what.to_string());
    if bytes.len() < 12 {
        return Err(t(bytes.len(), "a 12-byte GLB header"));
    }
    let version = u32_at(bytes, 4).unwrap_or(0);
    if version != 2 {
        return Err(unsupported(
            Format::Glb,
            Location::Byte(4),
            format!("GLB version {version} (only glTF 2.0 is read)"),
        ));
    }
    let length = u32_at(bytes, 8).unwrap_or(0) as usize;
    if length > bytes.len() {
        return Err(t(
            bytes.len(),
            &format!("{length} bytes as the GLB header declares"),
        ));
    }
    let mut at = 12;
    let mut first = true;
    while at < length {
        let (Some(len), Some(kind)) = (u32_at(bytes, at), u32_at(bytes, at + 4)) else {
            return Err(t(at, "a GLB chunk header"));
        };
        if first && kind != CHUNK_JSON {
            return Err(malformed(
                Format::Glb,
                Location::Byte(at as u64 + 4),
                "the first GLB chunk is not JSON",
            ));
        }
        let end = (at + 8).checked_add(len as usize).filter(|&e| e <= length);
        let Some(end) = end else {
            return Err(t(
                length,
                &format!("a GLB chunk of {len} bytes starting at byte {at}"),
            ));
        };
        first = false;
        at = end;
    }
    if first {
        return Err(t(12, "a GLB JSON chunk"));
    }
    Ok(())
}

fn map_gltf_error(e: ::gltf::Error, format: Format) -> IoError {
    match e {
        ::gltf::Error::Binary(b) => {
            malformed(format, Location::File, format!("GLB container: {b}"))
        }
        ::gltf::Error::Deserialize(j) => malformed(
            format,
            Location::File,
            format!("JSON at line {} column {}: {j}", j.line(), j.column()),
        ),
        ::gltf::Error::Validation(v) => {
            let list: Vec<String> = v
                .iter()
                .take(5)
                .map(|(p, e)| format!("{}: {e}", p.as_str()))
                .collect();
            malformed(
                format,
                Location::File,
                format!("invalid glTF: {}", list.join("; ")),
            )
        }
        other => malformed(format, Location::File, other.to_string()),
    }
}

/// Percent-decodes a relative URI (`%20` → space); undecodable input is used as is.
fn percent_decode(uri: &str) -> String {
    let b = uri.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        let hex = |c: u8| (c as char).to_digit(16);
        if b[i] == b'%' && i + 2 < b.len() {
            if let (Some(h), Some(l)) = (hex(b[i + 1]), hex(b[i + 2])) {
                out.push((h * 16 + l) as u8);
                i += 3;
                continue;
            }
        }
        out.push(b[i]);
        i += 1;
    }
    String::from_utf8(out).unwrap_or_else(|_| uri.to_string())
}

/// Resolves a URI to bytes: `data:` (base64) or a file relative to `base`.
fn read_uri(uri: &str, base: Option<&Path>, format: Format) -> Result<Vec<u8>, IoError> {
    if let Some(rest) = uri.strip_prefix("data:") {
        let Some((_, data)) = rest.split_once(";base64,") else {
            return Err(unsupported(
                format,
                Location::File,
                "a data URI that is not base64",
            ));
        };
        return base64::engine::general_purpose::STANDARD
            .decode(data.trim())
            .map_err(|e| {
                malformed(
                    format,
                    Location::File,
                    format!("bad base64 in a data URI: {e}"),
                )
            });
    }
    if uri.contains("://") {
        return Err(unsupported(
            format,
            Location::File,
            format!("URI scheme of {uri:?} (only data: and relative files)"),
        ));
    }
    let rel = percent_decode(uri.strip_prefix("file:").unwrap_or(uri));
    let Some(base) = base else {
        return Err(IoError::MissingResource {
            path: memory_path(),
            resource: rel.into(),
            reason: "external files cannot be resolved when reading from memory".into(),
        });
    };
    let full = base.join(&rel);
    std::fs::read(&full).map_err(|e| IoError::MissingResource {
        path: memory_path(),
        resource: full,
        reason: e.to_string(),
    })
}

/// A checked view of one accessor: `count` elements of `elem` bytes every `stride` bytes.
struct View<'a> {
    data: &'a [u8],
    stride: usize,
    count: usize,
    ty: DataType,
    dims: usize,
    normalized: bool,
}

fn accessor_view<'a>(
    acc: &::gltf::Accessor<'_>,
    buffers: &'a [Cow<'_, [u8]>],
    format: Format,
    what: &str,
) -> Result<View<'a>, IoError> {
    let bad = |m: String| {
        malformed(
            format,
            Location::File,
            format!("{what} accessor {}: {m}", acc.index()),
        )
    };
    if acc.sparse().is_some() {
        return Err(unsupported(
            format,
            Location::File,
            format!("sparse accessor {} ({what})", acc.index()),
        ));
    }
    let Some(view) = acc.view() else {
        return Err(unsupported(
            format,
            Location::File,
            format!("accessor {} ({what}) without a buffer view", acc.index()),
        ));
    };
    let ty = acc.data_type();
    let dims = acc.dimensions().multiplicity();
    let elem = ty.size() * dims;
    let stride = view.stride().unwrap_or(elem);
    if stride < elem {
        return Err(bad(format!("byte stride {stride} < element size {elem}")));
    }
    let buf = buffers
        .get(view.buffer().index())
        .ok_or_else(|| bad("buffer index out of range".into()))?;
    let vstart = view.offset();
    let vend = vstart
        .checked_add(view.length())
        .filter(|&e| e <= buf.len())
        .ok_or_else(|| {
            truncated(
                format,
                Location::File,
                format!(
                    "buffer view {} bytes {vstart}..+{} inside a buffer of {} bytes",
                    view.index(),
                    view.length(),
                    buf.len()
                ),
            )
        })?;
    let count = acc.count();
    let need = if count == 0 {
        Some(0)
    } else {
        stride
            .checked_mul(count - 1)
            .and_then(|x| x.checked_add(elem))
            .and_then(|x| x.checked_add(acc.offset()))
    };
    let Some(need) = need.filter(|&n| n <= vend - vstart) else {
        return Err(bad(format!(
            "{count} elements of {elem} bytes (stride {stride}, offset {}) do not fit in buffer view {} of {} bytes",
            acc.offset(),
            view.index(),
            view.length()
        )));
    };
    let start = vstart + acc.offset();
    Ok(View {
        data: &buf[start..vstart + need.max(acc.offset())],
        stride,
        count,
        ty,
        dims,
        normalized: acc.normalized(),
    })
}

/// Decodes an accessor into `count * dims` floats. Integer components are mapped to `[0, 1]`
/// (unsigned) or `[-1, 1]` (signed) when `normalized` (or `force_normalized`), else cast.
fn decode_floats(v: &View<'_>, force_normalized: bool) -> Vec<f32> {
    let mut out = Vec::with_capacity(v.count * v.dims);
    let norm = v.normalized || force_normalized;
    macro_rules! go {
        ($n:expr, $conv:expr) => {{
            for i in 0..v.count {
                let base = i * v.stride;
                for c in 0..v.dims {
                    let o = base + c * $n;
                    let mut a = [0u8; $n];
                    a.copy_from_slice(&v.data[o..o + $n]);
                    out.push($conv(a));
                }
            }
        }};
    }
    match v.ty {
        DataType::F32 => {
            if v.stride == 4 * v.dims {
                out.extend(
                    v.data[..v.count * v.stride]
                        .chunks_exact(4)
                        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])),
                );
            } else {
                go!(4, f32::from_le_bytes)
            }
        }
        DataType::U8 => go!(1, |a: [u8; 1]| if norm {
            a[0] as f32 / 255.0
        } else {
            a[0] as f32
        }),
        DataType::I8 => go!(1, |a: [u8; 1]| {
            let x = a[0] as i8 as f32;
            if norm { (x / 127.0).max(-1.0) } else { x }
        }),
        DataType::U16 => go!(2, |a: [u8; 2]| {
            let x = u16::from_le_bytes(a) as f32;
            if norm { x / 65535.0 } else { x }
        }),
        DataType::I16 => go!(2, |a: [u8; 2]| {
            let x = i16::from_le_bytes(a) as f32;
            if norm { (x / 32767.0).max(-1.0) } else { x }
        }),
        DataType::U32 => go!(4, |a: [u8; 4]| u32::from_le_bytes(a) as f32),
    }
    out
}

fn decode_indices(v: &View<'_>, format: Format) -> Result<Vec<u32>, IoError> {
    if v.dims != 1 {
        return Err(malformed(
            format,
            Location::File,
            "an index accessor is not SCALAR",
        ));
    }
    let mut out = Vec::with_capacity(v.count);
    match v.ty {
        DataType::U8 => out.extend((0..v.count).map(|i| v.data[i * v.stride] as u32)),
        DataType::U16 => out.extend((0..v.count).map(|i| {
            let o = i * v.stride;
            u16::from_le_bytes([v.data[o], v.data[o + 1]]) as u32
        })),
        DataType::U32 => out.extend((0..v.count).map(|i| {
            let o = i * v.stride;
            u32::from_le_bytes([v.data[o], v.data[o + 1], v.data[o + 2], v.data[o + 3]])
        })),
        other => {
            return Err(malformed(
                format,
                Location::File,
                format!("index component type {other:?} (must be unsigned)"),
            ));
        }
    }
    Ok(out)
}

#[derive(Default)]
struct Merged {
    positions: Vec<Vec3>,
    triangles: Vec<[u32; 3]>,
    normals: Vec<Vec3>,
    all_normals: bool,
    colors: Vec<[f32; 4]>,
    any_colors: bool,
    uvs: Vec<Vec2>,
    any_uvs: bool,
    image: Option<usize>,
}

fn add_primitive(
    prim: &::gltf::Primitive<'_>,
    world: Mat4,
    buffers: &[Cow<'_, [u8]>],
    format: Format,
    m: &mut Merged,
) -> Result<(), IoError> {
    if prim.mode() != Mode::Triangles {
        return Err(unsupported(
            format,
            Location::File,
            format!(
                "primitive mode {:?} (only TRIANGLES; re-export with triangulation)",
                prim.mode()
            ),
        ));
    }
    let Some(pos_acc) = prim.get(&Semantic::Positions) else {
        return Err(malformed(
            format,
            Location::File,
            "a primitive has no POSITION attribute",
        ));
    };
    if pos_acc.dimensions() != Dimensions::Vec3 {
        return Err(malformed(format, Location::File, "POSITION is not VEC3"));
    }
    let pv = accessor_view(&pos_acc, buffers, format, "POSITION")?;
    let n = pv.count;
    let pos = decode_floats(&pv, false);
    let check_count = |name: &str, c: usize| {
        if c == n {
            Ok(())
        } else {
            Err(malformed(
                format,
                Location::File,
                format!("{name} has {c} elements but POSITION has {n}"),
            ))
        }
    };
    let base = m.positions.len();
    if base + n > u32::MAX as usize {
        return Err(unsupported(
            format,
            Location::File,
            "more than 2^32 vertices",
        ));
    }
    m.positions.extend(
        pos.chunks_exact(3)
            .map(|c| world.transform_point3(Vec3::new(c[0], c[1], c[2]))),
    );

    // Normals.
    let normal_matrix = Mat3::from_mat4(world).inverse().transpose();
    match prim.get(&Semantic::Normals) {
        Some(acc) if m.all_normals || base == 0 => {
            if acc.dimensions() != Dimensions::Vec3 {
                return Err(malformed(format, Location::File, "NORMAL is not VEC3"));
            }
            let v = accessor_view(&acc, buffers, format, "NORMAL")?;
            check_count("NORMAL", v.count)?;
            let f = decode_floats(&v, false);
            m.normals.extend(
                f.chunks_exact(3)
                    .map(|c| (normal_matrix * Vec3::new(c[0], c[1], c[2])).normalize_or_zero()),
            );
            m.all_normals = true;
        }
        Some(_) => {}
        None => {
            m.all_normals = false;
            m.normals.clear();
        }
    }

    // Colours.
    match prim.get(&Semantic::Colors(0)) {
        Some(acc) => {
            let dims = match acc.dimensions() {
                Dimensions::Vec3 => 3,
                Dimensions::Vec4 => 4,
                d => {
                    return Err(malformed(
                        format,
                        Location::File,
                        format!("COLOR_0 is {d:?}, not VEC3/VEC4"),
                    ));
                }
            };
            let v = accessor_view(&acc, buffers, format, "COLOR_0")?;
            check_count("COLOR_0", v.count)?;
            let f = decode_floats(&v, true);
            if !m.any_colors {
                m.colors.resize(base, [1.0; 4]);
                m.any_colors = true;
            }
            m.colors.extend(
                f.chunks_exact(dims)
                    .map(|c| [c[0], c[1], c[2], if dims == 4 { c[3] } else { 1.0 }]),
            );
        }
        None => {
            if m.any_colors {
                m.colors.resize(base + n, [1.0; 4]);
            }
        }
    }

    // UVs (glTF v down → v up).
    match prim.get(&Semantic::TexCoords(0)) {
        Some(acc) => {
            if acc.dimensions() != Dimensions::Vec2 {
                return Err(malformed(format, Location::File, "TEXCOORD_0 is not VEC2"));
            }
            let v = accessor_view(&acc, buffers, format, "TEXCOORD_0")?;
            check_count("TEXCOORD_0", v.count)?;
            let f = decode_floats(&v, false);
            if !m.any_uvs {
                m.uvs.resize(base, Vec2::ZERO);
                m.any_uvs = true;
            }
            m.uvs
                .extend(f.chunks_exact(2).map(|c| Vec2::new(c[0], 1.0 - c[1])));
        }
        None => {
            if m.any_uvs {
                m.uvs.resize(base + n, Vec2::ZERO);
            }
        }
    }

    // Triangles.
    let flip = world.determinant() < 0.0;
    let idx: Vec<u32> = match prim.indices() {
        Some(acc) => decode_indices(&accessor_view(&acc, buffers, format, "indices")?, format)?,
        None => (0..n as u32).collect(),
    };
    if idx.len() % 3 != 0 {
        return Err(malformed(
            format,
            Location::File,
            format!("{} indices is not a multiple of 3", idx.len()),
        ));
    }
    let b = base as u32;
    m.triangles.extend(idx.chunks_exact(3).map(|c| {
        // Out-of-range indices stay out of range (u32::MAX) so validation reports them.
        let g = |i: u32| if (i as usize) < n { i + b } else { u32::MAX };
        if flip {
            [g(c[0]), g(c[2]), g(c[1])]
        } else {
            [g(c[0]), g(c[1]), g(c[2])]
        }
    }));

    // Base-colour texture.
    if let Some(info) = prim
        .material()
        .pbr_metallic_roughness()
        .base_color_texture()
    {
        let img = info.texture().source().index();
        match m.image {
            None => m.image = Some(img),
            Some(i) if i != img => {
                return Err(unsupported(
                    format,
                    Location::File,
                    "several different base-colour textures; a TriMesh has one texture: bake them into one atlas",
                ));
            }
            _ => {}
        }
    }
    Ok(())
}

fn read_gltf_bytes(
    bytes: &[u8],
    base: Option<&Path>,
    validation: Validation,
) -> Result<(TriMesh, MeshDiagnostics), IoError> {
    let format = if bytes.starts_with(GLB_MAGIC) {
        check_glb(bytes)?;
        Format::Glb
    } else {
        Format::Gltf
    };
    let gltf = ::gltf::Gltf::from_slice(bytes).map_err(|e| map_gltf_error(e, format))?;
    for ext in gltf.document.extensions_required() {
        if matches!(
            ext,
            "KHR_draco_mesh_compression" | "EXT_meshopt_compression"
        ) || !(ext.starts_with("KHR_materials_")
            || ext == "KHR_texture_transform"
            || ext == "KHR_mesh_quantization")
        {
            return Err(unsupported(
                format,
                Location::File,
                format!("required extension {ext} (re-export without compression)"),
            ));
        }
    }

    // Buffers.
    let mut buffers: Vec<Cow<'_, [u8]>> = Vec::new();
    for buffer in gltf.document.buffers() {
        let data: Cow<'_, [u8]> = match buffer.source() {
            ::gltf::buffer::Source::Bin => match gltf.blob.as_deref() {
                Some(b) => Cow::Borrowed(b),
                None => {
                    return Err(malformed(
                        format,
                        Location::File,
                        "a buffer refers to a missing GLB BIN chunk",
                    ));
                }
            },
            ::gltf::buffer::Source::Uri(uri) => Cow::Owned(read_uri(uri, base, format)?),
        };
        if data.len() < buffer.length() {
            return Err(truncated(
                format,
                Location::File,
                format!(
                    "buffer {} of {} bytes (found {})",
                    buffer.index(),
                    buffer.length(),
                    data.len()
                ),
            ));
        }
        buffers.push(data);
    }

    // Nodes to visit, with their world transforms.
    let doc = &gltf.document;
    let roots: Vec<::gltf::Node<'_>> = match doc.default_scene().or_else(|| doc.scenes().next()) {
        Some(scene) => scene.nodes().collect(),
        None => {
            let mut is_child = vec![false; doc.nodes().len()];
            for n in doc.nodes() {
                for c in n.children() {
                    if let Some(f) = is_child.get_mut(c.index()) {
                        *f = true;
                    }
                }
            }
            doc.nodes().filter(|n| !is_child[n.index()]).collect()
        }
    };
    let node_count = doc.nodes().len();
    let mut stack: Vec<(::gltf::Node<'_>, Mat4, usize)> =
        roots.into_iter().map(|n| (n, Mat4::IDENTITY, 0)).collect();
    let mut merged = Merged {
        all_normals: true,
        ..Default::default()
    };
    let mut visits = 0usize;
    while let Some((node, parent, depth)) = stack.pop() {
        visits += 1;
        if depth > node_count || visits > node_count.saturating_mul(64).max(1024) {
            return Err(malformed(
                format,
                Location::File,
                "the node hierarchy has a cycle",
            ));
        }
        let world = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
        if !world.is_finite() {
            return Err(malformed(
                format,
                Location::File,
                format!("node {} has a non-finite transform", node.index()),
            ));
        }
        if let Some(mesh) = node.mesh() {
            for prim in mesh.primitives() {
                add_primitive(&prim, world, &buffers, format, &mut merged)?;
            }
        }
        for child in node.children() {
            stack.push((child, world, depth + 1));
        }
    }
    if merged.positions.is_empty() {
        return Err(mesh_error(crate::mesh::MeshError::Empty));
    }

    let texture: Option<Texture> = match merged.image.and_then(|i| doc.images().nth(i)) {
        Some(image) => {
            let encoded: Cow<'_, [u8]> = match image.source() {
                ::gltf::image::Source::View { view, .. } => {
                    let buf = buffers.get(view.buffer().index()).ok_or_else(|| {
                        malformed(format, Location::File, "image buffer index out of range")
                    })?;
                    let s = view.offset();
                    let slice = s
                        .checked_add(view.length())
                        .and_then(|e| buf.get(s..e))
                        .ok_or_else(|| {
                            truncated(
                                format,
                                Location::File,
                                format!("image buffer view {} in bounds", view.index()),
                            )
                        })?;
                    Cow::Borrowed(slice)
                }
                ::gltf::image::Source::Uri { uri, .. } => Cow::Owned(read_uri(uri, base, format)?),
            };
            Some(decode_texture(&encoded, &memory_path())?)
        }
        None => None,
    };

    let Merged {
        positions,
        triangles,
        normals,
        all_normals,
        colors,
        any_colors,
        uvs,
        any_uvs,
        ..
    } = merged;
    let attributes = VertexAttributes {
        normals: (all_normals && normals.len() == positions.len()).then_some(normals),
        colors: any_colors.then_some(colors),
        uvs: any_uvs.then_some(uvs),
        texture: if any_uvs { texture } else { None },
    };
    TriMesh::with_attributes(positions, triangles, attributes, validation).map_err(mesh_error)
}

/// Writes `mesh` as a GLB file (atomically). See [`write_glb_to_vec`].
pub fn write_glb(path: &Path, mesh: &TriMesh) -> Result<(), IoError> {
    let bytes = write_glb_to_vec(mesh).map_err(|e| e.at_path(path))?;
    write_atomic(path, &bytes)
}

fn pad4(v: &mut Vec<u8>, byte: u8) {
    while v.len() % 4 != 0 {
        v.push(byte);
    }
}

/// Encodes `mesh` as GLB bytes: one node, one mesh, one triangle primitive with `POSITION`
/// (with min/max), `NORMAL`, `COLOR_0` (float RGBA), `TEXCOORD_0` (v flipped to glTF's v down)
/// when present, `u32` indices, and, with a texture, a material whose base-colour texture is
/// an embedded PNG.
pub fn write_glb_to_vec(mesh: &TriMesh) -> Result<Vec<u8>, IoError> {
    use serde_json::{Value, json};
    let mut bin: Vec<u8> = Vec::with_capacity(mesh.vertex_count() * 48 + mesh.face_count() * 12);
    let mut views: Vec<Value> = Vec::new();
    let mut accessors: Vec<Value> = Vec::new();
    let mut attributes = serde_json::Map::new();
    let n = mesh.vertex_count();
    let push_view = |bin: &mut Vec<u8>,
                     views: &mut Vec<Value>,
                     data: &mut dyn FnMut(&mut Vec<u8>),
                     target: Option<u32>| {
        pad4(bin, 0);
        let start = bin.len();
        data(bin);
        let mut v = json!({"buffer": 0, "byteOffset": start, "byteLength": bin.len() - start});
        if let Some(t) = target {
            v["target"] = json!(t);
        }
        views.push(v);
        views.len() - 1
    };
    let f32s = |bin: &mut Vec<u8>, it: &mut dyn Iterator<Item = f32>| {
        for x in it {
            bin.extend_from_slice(&x.to_le_bytes());
        }
    };
    const ARRAY_BUFFER: u32 = 34962;
    const ELEMENT_ARRAY_BUFFER: u32 = 34963;

    let (lo, hi) = mesh.bounding_box();
    let v = push_view(
        &mut bin,
        &mut views,
        &mut |b| f32s(b, &mut mesh.positions().iter().flat_map(|p| p.to_array())),
        Some(ARRAY_BUFFER),
    );
    accessors.push(
        json!({"bufferView": v, "componentType": 5126, "count": n, "type": "VEC3",
        "min": lo.to_array(), "max": hi.to_array()}),
    );
    attributes.insert("POSITION".into(), json!(accessors.len() - 1));
    if let Some(ns) = mesh.normals() {
        let v = push_view(
            &mut bin,
            &mut views,
            &mut |b| f32s(b, &mut ns.iter().flat_map(|p| p.to_array())),
            Some(ARRAY_BUFFER),
        );
        accessors.push(json!({"bufferView": v, "componentType": 5126, "count": n, "type": "VEC3"}));
        attributes.insert("NORMAL".into(), json!(accessors.len() - 1));
    }
    if let Some(cs) = mesh.colors() {
        let v = push_view(
            &mut bin,
            &mut views,
            &mut |b| f32s(b, &mut cs.iter().flatten().copied()),
            Some(ARRAY_BUFFER),
        );
        accessors.push(json!({"bufferView": v, "componentType": 5126, "count": n, "type": "VEC4"}));
        attributes.insert("COLOR_0".into(), json!(accessors.len() - 1));
    }
    if let Some(uvs) = mesh.uvs() {
        let v = push_view(
            &mut bin,
            &mut views,
            &mut |b| f32s(b, &mut uvs.iter().flat_map(|t| [t.x, 1.0 - t.y])),
            Some(ARRAY_BUFFER),
        );
        accessors.push(json!({"bufferView": v, "componentType": 5126, "count": n, "type": "VEC2"}));
        attributes.insert("TEXCOORD_0".into(), json!(accessors.len() - 1));
    }
    let v = push_view(
        &mut bin,
        &mut views,
        &mut |b| {
            for t in mesh.triangles() {
                for i in t {
                    b.extend_from_slice(&i.to_le_bytes());
                }
            }
        },
        Some(ELEMENT_ARRAY_BUFFER),
    );
    accessors.push(json!({"bufferView": v, "componentType": 5125, "count": mesh.face_count() * 3, "type": "SCALAR"}));
    let indices = accessors.len() - 1;

    let mut primitive = json!({"attributes": attributes, "indices": indices, "mode": 4});
    let mut root = json!({
        "asset": {"version": "2.0", "generator": "hair-mesh"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
    });
    if let (Some(tex), Some(_)) = (mesh.texture(), mesh.uvs()) {
        let png = encode_png(tex, &memory_path())?;
        let v = push_view(
            &mut bin,
            &mut views,
            &mut |b| b.extend_from_slice(&png),
            None,
        );
        root["images"] = json!([{"bufferView": v, "mimeType": "image/png"}]);
        root["samplers"] = json!([{}]);
        root["textures"] = json!([{"source": 0, "sampler": 0}]);
        root["materials"] = json!([{"pbrMetallicRoughness": {
            "baseColorTexture": {"index": 0}, "metallicFactor": 0.0, "roughnessFactor": 1.0}}]);
        primitive["material"] = json!(0);
    }
    pad4(&mut bin, 0);
    root["meshes"] = json!([{"primitives": [primitive]}]);
    root["buffers"] = json!([{"byteLength": bin.len()}]);
    root["bufferViews"] = Value::Array(views);
    root["accessors"] = Value::Array(accessors);

    let mut json_bytes = serde_json::to_vec(&root)
        .map_err(|e| malformed(Format::Glb, Location::File, format!("JSON encoding: {e}")))?;
    pad4(&mut json_bytes, b' ');
    let total = 12 + 8 + json_bytes.len() + 8 + bin.len();
    if total > u32::MAX as usize {
        return Err(unsupported(
            Format::Glb,
            Location::File,
            "a GLB larger than 4 GiB",
        ));
    }
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(GLB_MAGIC);
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json_bytes.len() as u32).to_le_bytes());
    out.extend_from_slice(&CHUNK_JSON.to_le_bytes());
    out.extend_from_slice(&json_bytes);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(&CHUNK_BIN.to_le_bytes());
    out.extend_from_slice(&bin);
    Ok(out)
}
