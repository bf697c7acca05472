//! glTF 2.0 / GLB reading and GLB writing.
//!
//! Reading deserialises the JSON into `gltf::json::Root` (the `gltf` crate's schema types) and
//! walks it with checked indices. We do not use the crate's `Document` wrapper: its validation
//! and accessors index arrays without bounds checks (fuzzing found panics on a bad POSITION
//! accessor index and on an image without `mimeType`), and it rejects POSITION accessors
//! without `min`/`max`, which real exporters omit. The GLB container, buffers, accessors and
//! images are decoded here with explicit bounds checks.
//!
//! What image-to-3D tools write and how it is read: several primitives and nodes (merged),
//! base-colour factors, textures and `KHR_texture_transform` (`material`: one texture per
//! mesh, an atlas when the parts have several), WebP images (`EXT_texture_webp`, the `image`
//! crate's pure-Rust decoder), quantised attributes (`KHR_mesh_quantization`) and compressed
//! geometry (`compressed`: `KHR_draco_mesh_compression`, `EXT_meshopt_compression`).

use std::borrow::Cow;
use std::path::Path;

use ::gltf::json;
use base64::Engine as _;
use glam::{Mat3, Mat4, Quat, Vec2, Vec3};
use json::accessor::{ComponentType, Type};
use json::mesh::{Mode, Semantic};
use json::validation::Checked;

use super::{
    Format, IoError, Location, decode_texture, encode_png, malformed, memory_path, mesh_error,
    read_file, truncated, unsupported, write_atomic,
};
use crate::io::ply::dir_of;
use crate::mesh::{MeshDiagnostics, Texture, TriMesh, Validation, VertexAttributes};
use material::Part;

mod compressed;
mod material;

/// Reads a `.gltf` or `.glb` file: every triangle primitive of every node of the default
/// scene (else the first scene, else every root node; depth first, in file order), with node
/// transforms applied to positions (and the inverse-transpose to normals; winding flipped
/// under mirroring). Attributes: `POSITION`, `NORMAL`, the base-colour texture's `TEXCOORD_n`
/// (v flipped to v-up), `COLOR_0` (float, normalised u8/u16; RGB or RGBA), each as floats,
/// normalised or not per the accessor (`KHR_mesh_quantization`), or decoded from Draco
/// (`KHR_draco_mesh_compression`) or meshopt (`EXT_meshopt_compression`) data.
///
/// Colour follows glTF's base colour, `baseColorFactor × texture(uv) × COLOR_0`, with the
/// texture's `KHR_texture_transform` and sampler wrap modes applied to the UVs; the images
/// (PNG, JPEG, WebP; buffer view, data URI or file next to the glTF) become one texture. One
/// image keeps its size (the factor multiplied into its texels); several images, or textured
/// next to untextured primitives, become an atlas of at most 8192 px a side (tiles downscaled
/// by a common factor when they would not fit), each primitive's UVs mapped into its tile.
/// Vertex colours, when any primitive has `COLOR_0` (or, without textures, a factor other
/// than white), carry the whole base colour at each vertex (the rules in full:
/// `src/io/gltf/material.rs`).
///
/// Primitives are merged; a primitive without `COLOR_0` gets white, one without UVs gets
/// `(0, 0)`, and if any primitive lacks `NORMAL` the merged mesh has no normals.
///
/// # Errors
/// [`IoError`] naming the file (byte offsets for GLB container errors, lines for JSON syntax
/// errors in `.gltf`) and the mesh, primitive, accessor, buffer view, material, texture or
/// image at fault; non-triangle modes, sparse accessors, required extensions other than the
/// ones above and `KHR_materials_*`, and images in formats other than PNG, JPEG and WebP
/// (`KHR_texture_basisu`) are [`IoError::Unsupported`]; an image that does not decode is
/// [`IoError::GltfImage`]; Draco or meshopt data that does not decode is
/// [`IoError::Malformed`].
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

/// Splits a GLB into its JSON chunk and optional BIN chunk, checking every bound.
fn split_glb(bytes: &[u8]) -> Result<(&[u8], Option<&[u8]>), IoError> {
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
    let mut json_chunk = None;
    let mut bin_chunk = None;
    while at < length {
        let (Some(len), Some(kind)) = (u32_at(bytes, at), u32_at(bytes, at + 4)) else {
            return Err(t(at, "a GLB chunk header"));
        };
        let end = (at + 8).checked_add(len as usize).filter(|&e| e <= length);
        let Some(end) = end else {
            return Err(t(
                length,
                &format!("a GLB chunk of {len} bytes starting at byte {at}"),
            ));
        };
        let data = &bytes[at + 8..end];
        match kind {
            CHUNK_JSON if json_chunk.is_none() && at == 12 => json_chunk = Some(data),
            CHUNK_BIN if json_chunk.is_some() && bin_chunk.is_none() => bin_chunk = Some(data),
            _ if at == 12 => {
                return Err(malformed(
                    Format::Glb,
                    Location::Byte(16),
                    "the first GLB chunk is not JSON",
                ));
            }
            _ => {} // unknown chunks are skipped, as the spec says
        }
        at = end;
    }
    match json_chunk {
        Some(j) => Ok((j, bin_chunk)),
        None => Err(t(12, "a GLB JSON chunk")),
    }
}

/// Percent-decodes a relative URI (`%20` → space); undecodable input is used as is.
fn percent_decode(uri: &str) -> String {
    let b = uri.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        let hex = |c: u8| (c as char).to_digit(16);
        if b[i] == b'%'
            && i + 2 < b.len()
            && let (Some(h), Some(l)) = (hex(b[i + 1]), hex(b[i + 2]))
        {
            out.push((h * 16 + l) as u8);
            i += 3;
            continue;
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

/// The parsed document and its loaded buffers.
struct Doc<'a> {
    root: json::Root,
    buffers: Vec<Cow<'a, [u8]>>,
    format: Format,
}

impl Doc<'_> {
    fn bad(&self, m: impl Into<String>) -> IoError {
        malformed(self.format, Location::File, m)
    }
    fn unsupported(&self, m: impl Into<String>) -> IoError {
        unsupported(self.format, Location::File, m)
    }
}

/// A checked view of one accessor: `count` elements of `dims` components every `stride` bytes.
struct View<'a> {
    data: &'a [u8],
    stride: usize,
    count: usize,
    ty: ComponentType,
    dims: usize,
    normalized: bool,
}

fn accessor_view<'a>(
    doc: &'a Doc<'_>,
    index: &json::Index<json::Accessor>,
    what: &str,
) -> Result<View<'a>, IoError> {
    let i = index.value();
    let acc = doc
        .root
        .accessors
        .get(i)
        .ok_or_else(|| doc.bad(format!("{what} accessor index {i} out of range")))?;
    let bad = |m: String| doc.bad(format!("{what} accessor {i}: {m}"));
    if acc.sparse.is_some() {
        return Err(doc.unsupported(format!("sparse accessor {i} ({what})")));
    }
    let Some(view_index) = acc.buffer_view.as_ref() else {
        return Err(doc.unsupported(format!("accessor {i} ({what}) without a buffer view")));
    };
    let ty = match acc.component_type {
        Checked::Valid(t) => t.0,
        Checked::Invalid => return Err(bad("invalid componentType".into())),
    };
    let dims = match acc.type_ {
        Checked::Valid(t) => t.multiplicity(),
        Checked::Invalid => return Err(bad("invalid type".into())),
    };
    let view = doc
        .root
        .buffer_views
        .get(view_index.value())
        .ok_or_else(|| bad("buffer view index out of range".into()))?;
    let elem = ty.size() * dims;
    let stride = view.byte_stride.map(|s| s.0).unwrap_or(elem);
    if stride < elem {
        return Err(bad(format!("byte stride {stride} < element size {elem}")));
    }
    let buf = doc
        .buffers
        .get(view.buffer.value())
        .ok_or_else(|| bad("buffer index out of range".into()))?;
    let to_usize = |x: u64| usize::try_from(x).ok();
    let vstart = view.byte_offset.map(|o| o.0).unwrap_or(0);
    let (Some(vstart), Some(vlen)) = (to_usize(vstart), to_usize(view.byte_length.0)) else {
        return Err(bad("buffer view range overflows".into()));
    };
    let Some(vend) = vstart.checked_add(vlen).filter(|&e| e <= buf.len()) else {
        return Err(truncated(
            doc.format,
            Location::File,
            format!(
                "buffer view {} (bytes {vstart}..+{vlen}) inside a buffer of {} bytes",
                view_index.value(),
                buf.len()
            ),
        ));
    };
    let offset = acc.byte_offset.map(|o| o.0).unwrap_or(0);
    let (Some(offset), Some(count)) = (to_usize(offset), to_usize(acc.count.0)) else {
        return Err(bad("offset or count overflows".into()));
    };
    let need = if count == 0 {
        Some(offset)
    } else {
        stride
            .checked_mul(count - 1)
            .and_then(|x| x.checked_add(elem))
            .and_then(|x| x.checked_add(offset))
    };
    let Some(need) = need.filter(|&n| n <= vend - vstart) else {
        return Err(bad(format!(
            "{count} elements of {elem} bytes (stride {stride}, offset {offset}) do not fit in buffer view {} of {vlen} bytes",
            view_index.value()
        )));
    };
    Ok(View {
        data: &buf[vstart + offset..vstart + need],
        stride,
        count,
        ty,
        dims,
        normalized: acc.normalized,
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
        ComponentType::F32 => {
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
        ComponentType::U8 => go!(1, |a: [u8; 1]| if norm {
            a[0] as f32 / 255.0
        } else {
            a[0] as f32
        }),
        ComponentType::I8 => go!(1, |a: [u8; 1]| {
            let x = a[0] as i8 as f32;
            if norm { (x / 127.0).max(-1.0) } else { x }
        }),
        ComponentType::U16 => go!(2, |a: [u8; 2]| {
            let x = u16::from_le_bytes(a) as f32;
            if norm { x / 65535.0 } else { x }
        }),
        ComponentType::I16 => go!(2, |a: [u8; 2]| {
            let x = i16::from_le_bytes(a) as f32;
            if norm { (x / 32767.0).max(-1.0) } else { x }
        }),
        ComponentType::U32 => go!(4, |a: [u8; 4]| u32::from_le_bytes(a) as f32),
    }
    out
}

fn decode_indices(v: &View<'_>, doc: &Doc<'_>) -> Result<Vec<u32>, IoError> {
    if v.dims != 1 {
        return Err(doc.bad("an index accessor is not SCALAR"));
    }
    let mut out = Vec::with_capacity(v.count);
    match v.ty {
        ComponentType::U8 => out.extend((0..v.count).map(|i| v.data[i * v.stride] as u32)),
        ComponentType::U16 => out.extend((0..v.count).map(|i| {
            let o = i * v.stride;
            u16::from_le_bytes([v.data[o], v.data[o + 1]]) as u32
        })),
        ComponentType::U32 => out.extend((0..v.count).map(|i| {
            let o = i * v.stride;
            u32::from_le_bytes([v.data[o], v.data[o + 1], v.data[o + 2], v.data[o + 3]])
        })),
        other => return Err(doc.bad(format!("index component type {other:?} (must be unsigned)"))),
    }
    Ok(out)
}

/// One primitive's vertex data before merging, in the primitive's own frame.
struct PrimitiveData {
    /// Positions.
    positions: Vec<Vec3>,
    /// Normals, if the primitive has them.
    normals: Option<Vec<Vec3>>,
    /// `COLOR_0` as linear RGBA, if present.
    colors: Option<Vec<[f32; 4]>>,
    /// The material's `TEXCOORD_n` set, glTF convention (v down), if present.
    uvs: Option<Vec<Vec2>>,
    /// Triangle indices (`None`: vertices in order).
    indices: Option<Vec<u32>>,
}

#[derive(Default)]
struct Merged {
    positions: Vec<Vec3>,
    triangles: Vec<[u32; 3]>,
    normals: Vec<Vec3>,
    all_normals: bool,
    /// `COLOR_0` per vertex (white where a primitive has none).
    colors: Vec<[f32; 4]>,
    any_colors: bool,
    /// The material's UV set per vertex, glTF convention (`(0, 0)` where a primitive has none).
    uvs: Vec<Vec2>,
    any_uvs: bool,
    parts: Vec<Part>,
}

fn dims_of(doc: &Doc<'_>, index: &json::Index<json::Accessor>) -> Option<Type> {
    match doc.root.accessors.get(index.value())?.type_ {
        Checked::Valid(t) => Some(t),
        Checked::Invalid => None,
    }
}

/// The bytes of buffer view `index`, bounds-checked; `what` names it in errors.
fn view_bytes<'a>(doc: &'a Doc<'_>, index: usize, what: &str) -> Result<&'a [u8], IoError> {
    let view = doc
        .root
        .buffer_views
        .get(index)
        .ok_or_else(|| doc.bad(format!("{what}: buffer view index out of range")))?;
    let buf = doc
        .buffers
        .get(view.buffer.value())
        .ok_or_else(|| doc.bad(format!("{what}: buffer index out of range")))?;
    let s = view.byte_offset.map(|o| o.0).unwrap_or(0);
    usize::try_from(s)
        .ok()
        .and_then(|s| Some((s, s.checked_add(usize::try_from(view.byte_length.0).ok()?)?)))
        .and_then(|(s, e)| buf.get(s..e))
        .ok_or_else(|| {
            truncated(
                doc.format,
                Location::File,
                format!("{what} in bounds of its buffer of {} bytes", buf.len()),
            )
        })
}

/// Reads a primitive's attributes from its accessors.
fn read_accessors(
    doc: &Doc<'_>,
    prim: &json::mesh::Primitive,
    uv_set: u32,
) -> Result<PrimitiveData, IoError> {
    let attr = |s: Semantic| prim.attributes.get(&Checked::Valid(s));
    let Some(pos_index) = attr(Semantic::Positions) else {
        return Err(doc.bad("a primitive has no POSITION attribute"));
    };
    let pv = accessor_view(doc, pos_index, "POSITION")?;
    if dims_of(doc, pos_index) != Some(Type::Vec3) {
        return Err(doc.bad("POSITION is not VEC3"));
    }
    let n = pv.count;
    let positions = decode_floats(&pv, false)
        .chunks_exact(3)
        .map(|c| Vec3::new(c[0], c[1], c[2]))
        .collect();
    let check_count = |name: &str, c: usize| {
        if c == n {
            Ok(())
        } else {
            Err(doc.bad(format!("{name} has {c} elements but POSITION has {n}")))
        }
    };
    let normals = match attr(Semantic::Normals) {
        Some(acc) => {
            let v = accessor_view(doc, acc, "NORMAL")?;
            if dims_of(doc, acc) != Some(Type::Vec3) {
                return Err(doc.bad("NORMAL is not VEC3"));
            }
            check_count("NORMAL", v.count)?;
            let f = decode_floats(&v, false);
            Some(
                f.chunks_exact(3)
                    .map(|c| Vec3::new(c[0], c[1], c[2]))
                    .collect(),
            )
        }
        None => None,
    };
    let colors = match attr(Semantic::Colors(0)) {
        Some(acc) => {
            let v = accessor_view(doc, acc, "COLOR_0")?;
            let dims = match dims_of(doc, acc) {
                Some(Type::Vec3) => 3,
                Some(Type::Vec4) => 4,
                _ => return Err(doc.bad("COLOR_0 is not VEC3/VEC4")),
            };
            check_count("COLOR_0", v.count)?;
            let f = decode_floats(&v, true);
            Some(
                f.chunks_exact(dims)
                    .map(|c| [c[0], c[1], c[2], if dims == 4 { c[3] } else { 1.0 }])
                    .collect(),
            )
        }
        None => None,
    };
    let uv_name = format!("TEXCOORD_{uv_set}");
    let uvs = match attr(Semantic::TexCoords(uv_set)) {
        Some(acc) => {
            let v = accessor_view(doc, acc, &uv_name)?;
            if dims_of(doc, acc) != Some(Type::Vec2) {
                return Err(doc.bad(format!("{uv_name} is not VEC2")));
            }
            check_count(&uv_name, v.count)?;
            let f = decode_floats(&v, false);
            Some(f.chunks_exact(2).map(|c| Vec2::new(c[0], c[1])).collect())
        }
        None => None,
    };
    let indices = match &prim.indices {
        Some(acc) => Some(decode_indices(&accessor_view(doc, acc, "indices")?, doc)?),
        None => None,
    };
    Ok(PrimitiveData {
        positions,
        normals,
        colors,
        uvs,
        indices,
    })
}

/// Reads one primitive (from accessors, or from its Draco data) and appends it, transformed
/// by `world`, to `m`. `what` names the primitive in errors.
fn add_primitive(
    doc: &Doc<'_>,
    prim: &json::mesh::Primitive,
    world: Mat4,
    m: &mut Merged,
    what: &str,
) -> Result<(), IoError> {
    match prim.mode {
        Checked::Valid(Mode::Triangles) => {}
        Checked::Valid(mode) => {
            return Err(doc.unsupported(format!(
                "{what}: primitive mode {mode:?} (only TRIANGLES; re-export with triangulation)"
            )));
        }
        Checked::Invalid => return Err(doc.bad(format!("{what}: invalid primitive mode"))),
    }
    let colour = material::base_colour(doc, prim.material.as_ref())?;
    let data = match compressed::draco_extension(prim) {
        Some(ext) => compressed::read_draco(doc, prim, ext, colour.uv_set(), what)?,
        None => read_accessors(doc, prim, colour.uv_set())?,
    };
    let PrimitiveData {
        positions,
        normals,
        colors,
        uvs,
        indices,
    } = data;
    let n = positions.len();
    let base = m.positions.len();
    if base + n > u32::MAX as usize {
        return Err(doc.unsupported("more than 2^32 vertices"));
    }
    let count = |name: &str, c: usize| {
        if c == n {
            Ok(())
        } else {
            Err(doc.bad(format!(
                "{what}: {name} has {c} elements but POSITION has {n}"
            )))
        }
    };
    m.positions
        .extend(positions.iter().map(|p| world.transform_point3(*p)));

    // Normals (inverse-transpose of the node transform).
    let normal_matrix = Mat3::from_mat4(world).inverse().transpose();
    match normals {
        Some(ns) if m.all_normals => {
            count("NORMAL", ns.len())?;
            m.normals.extend(
                ns.iter()
                    .map(|nv| (normal_matrix * *nv).normalize_or_zero()),
            );
        }
        Some(_) => {}
        None => {
            m.all_normals = false;
            m.normals = Vec::new();
        }
    }

    match colors {
        Some(cs) => {
            count("COLOR_0", cs.len())?;
            m.colors.extend(cs);
            m.any_colors = true;
        }
        None => m.colors.resize(base + n, [1.0; 4]),
    }
    match uvs {
        Some(uv) => {
            count("TEXCOORD", uv.len())?;
            m.uvs.extend(uv);
            m.any_uvs = true;
        }
        None => m.uvs.resize(base + n, Vec2::ZERO),
    }

    // Triangles.
    let flip = world.determinant() < 0.0;
    let idx = indices.unwrap_or_else(|| (0..n as u32).collect());
    if !idx.len().is_multiple_of(3) {
        return Err(doc.bad(format!(
            "{what}: {} indices is not a multiple of 3",
            idx.len()
        )));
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
    m.parts.push(Part {
        start: base,
        len: n,
        colour,
    });
    Ok(())
}

fn node_matrix(node: &json::Node) -> Mat4 {
    if let Some(m) = node.matrix {
        return Mat4::from_cols_array(&m);
    }
    let t = node.translation.map(Vec3::from).unwrap_or(Vec3::ZERO);
    let s = node.scale.map(Vec3::from).unwrap_or(Vec3::ONE);
    let r = node
        .rotation
        .map(|q| Quat::from_array(q.0).normalize())
        .filter(|q| q.is_finite())
        .unwrap_or(Quat::IDENTITY);
    Mat4::from_scale_rotation_translation(s, r, t)
}

/// Extensions a file may require that this reader handles.
const EXTENSIONS_READ: [&str; 5] = [
    "KHR_texture_transform",
    "KHR_mesh_quantization",
    "EXT_texture_webp",
    compressed::DRACO,
    compressed::MESHOPT,
];

/// Decodes glTF image `i` (buffer view, data URI or file next to the glTF).
fn load_image(doc: &Doc<'_>, i: usize, base: Option<&Path>) -> Result<Texture, IoError> {
    let root = &doc.root;
    let image = root
        .images
        .get(i)
        .ok_or_else(|| doc.bad(format!("image index {i} out of range")))?;
    material::check_mime(doc, i)?;
    let what = material::describe_image(doc, i);
    let encoded: Cow<'_, [u8]> = match (&image.buffer_view, &image.uri) {
        (Some(view), _) => Cow::Borrowed(view_bytes(doc, view.value(), &what)?),
        (None, Some(uri)) => Cow::Owned(read_uri(uri, base, doc.format)?),
        (None, None) => return Err(doc.bad(format!("{what} has neither bufferView nor uri"))),
    };
    decode_texture(&encoded, &memory_path()).map_err(|e| match e {
        IoError::Image { path, source } => IoError::GltfImage {
            path,
            image: what,
            source,
        },
        other => other,
    })
}

fn read_gltf_bytes(
    bytes: &[u8],
    base: Option<&Path>,
    validation: Validation,
) -> Result<(TriMesh, MeshDiagnostics), IoError> {
    let (format, json_bytes, bin) = if bytes.starts_with(GLB_MAGIC) {
        let (j, b) = split_glb(bytes)?;
        (Format::Glb, j, b)
    } else {
        (Format::Gltf, bytes, None)
    };
    let root: json::Root = serde_json::from_slice(json_bytes).map_err(|e| {
        let location = match format {
            Format::Gltf => Location::Line(e.line()),
            _ => Location::File,
        };
        let kind = if e.is_eof() {
            "ends early"
        } else {
            "is invalid"
        };
        malformed(format, location, format!("the glTF JSON {kind}: {e}"))
    })?;
    for ext in &root.extensions_required {
        let ok = ext.starts_with("KHR_materials_") || EXTENSIONS_READ.contains(&ext.as_str());
        if !ok {
            return Err(unsupported(
                format,
                Location::File,
                format!("required extension {ext} (re-export without it)"),
            ));
        }
    }

    // Buffers: the GLB BIN chunk (no uri), data URIs or files; a meshopt fallback buffer
    // without a uri has no data.
    let mut buffers: Vec<Cow<'_, [u8]>> = Vec::with_capacity(root.buffers.len());
    for (i, buffer) in root.buffers.iter().enumerate() {
        let data: Cow<'_, [u8]> = match &buffer.uri {
            None if i > 0 && compressed::is_fallback_buffer(buffer) => {
                buffers.push(Cow::Borrowed(&[]));
                continue;
            }
            None => match bin {
                Some(b) => Cow::Borrowed(b),
                None if compressed::is_fallback_buffer(buffer) => {
                    buffers.push(Cow::Borrowed(&[]));
                    continue;
                }
                None => {
                    return Err(malformed(
                        format,
                        Location::File,
                        format!("buffer {i} refers to a missing GLB BIN chunk"),
                    ));
                }
            },
            Some(uri) => Cow::Owned(read_uri(uri, base, format)?),
        };
        if (data.len() as u64) < buffer.byte_length.0 {
            return Err(truncated(
                format,
                Location::File,
                format!(
                    "buffer {i} of {} bytes (found {})",
                    buffer.byte_length.0,
                    data.len()
                ),
            ));
        }
        buffers.push(data);
    }
    let mut doc = Doc {
        root,
        buffers,
        format,
    };
    compressed::decode_meshopt_views(&mut doc)?;
    let doc = doc;
    let root = &doc.root;

    // Nodes to visit, with their world transforms.
    let scene = root
        .scene
        .as_ref()
        .map(|s| s.value())
        .or((!root.scenes.is_empty()).then_some(0));
    let roots: Vec<usize> = match scene {
        Some(s) => root
            .scenes
            .get(s)
            .ok_or_else(|| doc.bad(format!("scene {s} does not exist")))?
            .nodes
            .iter()
            .map(|n| n.value())
            .collect(),
        None => {
            let mut is_child = vec![false; root.nodes.len()];
            for n in &root.nodes {
                for c in n.children.iter().flatten() {
                    if let Some(f) = is_child.get_mut(c.value()) {
                        *f = true;
                    }
                }
            }
            (0..root.nodes.len()).filter(|&i| !is_child[i]).collect()
        }
    };
    let node_count = root.nodes.len();
    // Depth first, children in file order (the stack holds them reversed).
    let mut stack: Vec<(usize, Mat4, usize)> = roots
        .into_iter()
        .rev()
        .map(|n| (n, Mat4::IDENTITY, 0))
        .collect();
    let mut merged = Merged {
        all_normals: true,
        ..Default::default()
    };
    let mut visits = 0usize;
    while let Some((index, parent, depth)) = stack.pop() {
        visits += 1;
        if depth > node_count || visits > node_count.saturating_mul(64).max(1024) {
            return Err(doc.bad("the node hierarchy has a cycle"));
        }
        let node = root
            .nodes
            .get(index)
            .ok_or_else(|| doc.bad(format!("node index {index} out of range")))?;
        let world = parent * node_matrix(node);
        if !world.is_finite() {
            return Err(doc.bad(format!("node {index} has a non-finite transform")));
        }
        if let Some(mesh) = &node.mesh {
            let mi = mesh.value();
            let mesh = root
                .meshes
                .get(mi)
                .ok_or_else(|| doc.bad(format!("node {index}: mesh index out of range")))?;
            for (pi, prim) in mesh.primitives.iter().enumerate() {
                let what = format!("mesh {mi} primitive {pi}");
                add_primitive(&doc, prim, world, &mut merged, &what)?;
            }
        }
        for child in node.children.iter().flatten().rev() {
            stack.push((child.value(), world, depth + 1));
        }
    }
    if merged.positions.is_empty() {
        return Err(mesh_error(crate::mesh::MeshError::Empty));
    }

    let Merged {
        positions,
        triangles,
        normals,
        all_normals,
        colors,
        any_colors,
        uvs,
        any_uvs,
        parts,
    } = merged;
    let resolved = material::resolve(&parts, colors, any_colors, uvs, any_uvs, |i| {
        load_image(&doc, i, base)
    })?;
    let attributes = VertexAttributes {
        normals: (all_normals && normals.len() == positions.len()).then_some(normals),
        colors: resolved.colors,
        uvs: resolved.uvs,
        texture: resolved.texture,
    };
    TriMesh::with_attributes(positions, triangles, attributes, validation).map_err(mesh_error)
}

/// Writes `mesh` as a GLB file (atomically). See [`write_glb_to_vec`].
pub fn write_glb(path: &Path, mesh: &TriMesh) -> Result<(), IoError> {
    let bytes = write_glb_to_vec(mesh).map_err(|e| e.at_path(path))?;
    write_atomic(path, &bytes)
}

fn pad4(v: &mut Vec<u8>, byte: u8) {
    while !v.len().is_multiple_of(4) {
        v.push(byte);
    }
}

/// Encodes `mesh` as GLB bytes: one node, one mesh, one triangle primitive with `POSITION`
/// (with min/max), `NORMAL`, `COLOR_0` (float RGBA), `TEXCOORD_0` (v flipped to glTF's v down)
/// when present, `u32` indices, and, with a texture, a material whose base-colour texture is
/// an embedded PNG.
///
/// glTF multiplies `COLOR_0` by the texture, so a mesh with both reads back (by
/// [`read_gltf`] or any glTF viewer) with that product as its colour.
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
