//! Compressed glTF geometry: `KHR_draco_mesh_compression` primitives (decoded by the pure-Rust
//! `draco-core`) and `EXT_meshopt_compression` buffer views (decoded by the pure-Rust
//! `meshoptimizer-rs`). Both crates bound what a stream may make them allocate, and report
//! malformed streams as errors, which become [`IoError::Malformed`] naming the mesh, primitive
//! or buffer view.

use std::borrow::Cow;

use draco_core::{DataType, DecoderBuffer, Mesh as DracoMesh, MeshDecoder, PointAttribute};
use glam::{Vec2, Vec3};
use gltf::json;
use json::mesh::Semantic;
use json::validation::{Checked, USize64};
use meshoptimizer_rs::codec::{self as meshopt, Filter, Mode};
use serde_json::Value;

use super::{Doc, PrimitiveData, view_bytes};
use crate::io::{IoError, Location, truncated};

/// The name of the Draco extension.
pub(super) const DRACO: &str = "KHR_draco_mesh_compression";
/// The name of the meshopt extension.
pub(super) const MESHOPT: &str = "EXT_meshopt_compression";

/// The `KHR_draco_mesh_compression` object of a primitive, if it has one.
pub(super) fn draco_extension(prim: &json::mesh::Primitive) -> Option<&Value> {
    prim.extensions.as_ref()?.others.get(DRACO)
}

/// True when `buffer` is a meshopt fallback buffer: it may have no data at all (its views are
/// all compressed into another buffer).
pub(super) fn is_fallback_buffer(buffer: &json::Buffer) -> bool {
    buffer
        .extensions
        .as_ref()
        .and_then(|e| e.others.get(MESHOPT))
        .and_then(|m| m.get("fallback"))
        .and_then(Value::as_bool)
        .unwrap_or(false)
}

fn field_usize(obj: &Value, key: &str) -> Option<usize> {
    obj.get(key)?.as_u64().and_then(|x| usize::try_from(x).ok())
}

/// Decodes every `EXT_meshopt_compression` buffer view into a buffer of its own and points the
/// view at it, so that accessors read decoded bytes like any other.
pub(super) fn decode_meshopt_views(doc: &mut Doc<'_>) -> Result<(), IoError> {
    let mut workspace = meshoptimizer_rs::Workspace::new(meshoptimizer_rs::Limits::default());
    for i in 0..doc.root.buffer_views.len() {
        let Some(ext) = doc.root.buffer_views[i]
            .extensions
            .as_ref()
            .and_then(|e| e.others.get(MESHOPT))
            .cloned()
        else {
            continue;
        };
        let bad = |m: String| doc.bad(format!("buffer view {i}: {MESHOPT} {m}"));
        let (Some(buffer), Some(length), Some(stride), Some(count)) = (
            field_usize(&ext, "buffer"),
            field_usize(&ext, "byteLength"),
            field_usize(&ext, "byteStride"),
            field_usize(&ext, "count"),
        ) else {
            return Err(bad(
                "lacks buffer, byteLength, byteStride or count (or one is not an unsigned integer)"
                    .into(),
            ));
        };
        let offset = field_usize(&ext, "byteOffset").unwrap_or(0);
        let mode = ext
            .get("mode")
            .and_then(Value::as_str)
            .and_then(|m| Mode::parse(m).ok())
            .ok_or_else(|| {
                bad(format!(
                    "mode {:?} is not ATTRIBUTES, TRIANGLES or INDICES",
                    ext.get("mode")
                ))
            })?;
        let filter = match ext.get("filter") {
            None => Filter::None,
            Some(f) => f
                .as_str()
                .and_then(|f| Filter::parse(f).ok())
                .ok_or_else(|| {
                    bad(format!(
                        "filter {f} is not NONE, OCTAHEDRAL, QUATERNION or EXPONENTIAL"
                    ))
                })?,
        };
        let data = doc
            .buffers
            .get(buffer)
            .ok_or_else(|| bad(format!("buffer index {buffer} out of range")))?;
        let Some(source) = offset
            .checked_add(length)
            .and_then(|end| data.get(offset..end))
        else {
            return Err(truncated(
                doc.format,
                Location::File,
                format!(
                    "{MESHOPT} data of buffer view {i} (bytes {offset}..+{length}) inside buffer {buffer} of {} bytes",
                    data.len()
                ),
            ));
        };
        let decoded =
            meshopt::decode_buffer_view(mode, filter, count, stride, source, &mut workspace)
                .map_err(|e| {
                    bad(format!(
                        "data ({length} bytes in buffer {buffer}) does not decode: {e}"
                    ))
                })?;
        let new_buffer = doc.buffers.len();
        let view = &mut doc.root.buffer_views[i];
        view.buffer = json::Index::new(new_buffer as u32);
        view.byte_offset = Some(USize64(0));
        view.byte_length = USize64(decoded.len() as u64);
        doc.buffers.push(Cow::Owned(decoded));
    }
    Ok(())
}

/// `n × dims` floats of a Draco attribute; integer data divided by the type's maximum (signed
/// clamped at −1) when `normalize`.
fn draco_floats(att: &PointAttribute, n: usize, dims: usize, normalize: bool) -> Vec<f32> {
    let mut v = att.read_f32s(n, dims);
    let scale = match att.data_type() {
        DataType::Uint8 => Some(255.0),
        DataType::Int8 => Some(127.0),
        DataType::Uint16 => Some(65535.0),
        DataType::Int16 => Some(32767.0),
        DataType::Uint32 => Some(u32::MAX as f32),
        DataType::Int32 => Some(i32::MAX as f32),
        _ => None,
    };
    if let (true, Some(s)) = (normalize, scale) {
        v.iter_mut().for_each(|x| *x = (*x / s).max(-1.0));
    }
    v
}

/// Reads a `KHR_draco_mesh_compression` primitive: its compressed buffer view decoded, the
/// glTF attributes found by the Draco unique ids the extension maps them to, the faces as
/// indices. `uv_set` is the `TEXCOORD_n` set the material reads; `what` names the primitive.
pub(super) fn read_draco(
    doc: &Doc<'_>,
    prim: &json::mesh::Primitive,
    ext: &Value,
    uv_set: u32,
    what: &str,
) -> Result<PrimitiveData, IoError> {
    let bad = |m: String| doc.bad(format!("{what}: {DRACO} {m}"));
    let view =
        field_usize(ext, "bufferView").ok_or_else(|| bad("has no bufferView index".into()))?;
    let ids = ext
        .get("attributes")
        .and_then(Value::as_object)
        .ok_or_else(|| bad("has no attributes map".into()))?;
    let bytes = view_bytes(doc, view, &format!("{DRACO} buffer view {view} of {what}"))?;
    let mut buffer = DecoderBuffer::new(bytes);
    let mut mesh = DracoMesh::new();
    MeshDecoder::new()
        .decode(&mut buffer, &mut mesh)
        .map_err(|e| {
            bad(format!(
                "data (buffer view {view}, {} bytes) does not decode: {e}",
                bytes.len()
            ))
        })?;
    let n = mesh.num_points();
    let find = |name: &str| -> Result<Option<&PointAttribute>, IoError> {
        let Some(id) = ids.get(name) else {
            return Ok(None);
        };
        let id = id
            .as_u64()
            .and_then(|i| u32::try_from(i).ok())
            .ok_or_else(|| {
                bad(format!(
                    "attribute id {id} of {name} is not an unsigned integer"
                ))
            })?;
        mesh.attribute_by_unique_id(id).map(Some).ok_or_else(|| {
            bad(format!(
                "maps {name} to attribute id {id}, which the Draco data lacks"
            ))
        })
    };
    let accessor_normalized = |s: Semantic| {
        prim.attributes
            .get(&Checked::Valid(s))
            .and_then(|a| doc.root.accessors.get(a.value()))
            .is_some_and(|a| a.normalized)
    };
    let dims_of = |att: &PointAttribute, name: &str, want: &[usize]| {
        let d = att.num_components() as usize;
        if want.contains(&d) {
            Ok(d)
        } else {
            Err(bad(format!(
                "{name} has {d} components (expected {want:?})"
            )))
        }
    };

    let pos = find("POSITION")?.ok_or_else(|| bad("has no POSITION attribute".into()))?;
    dims_of(pos, "POSITION", &[3])?;
    let positions = draco_floats(pos, n, 3, accessor_normalized(Semantic::Positions))
        .chunks_exact(3)
        .map(|c| Vec3::new(c[0], c[1], c[2]))
        .collect();
    let normals = match find("NORMAL")? {
        Some(att) => {
            dims_of(att, "NORMAL", &[3])?;
            Some(
                draco_floats(att, n, 3, true)
                    .chunks_exact(3)
                    .map(|c| Vec3::new(c[0], c[1], c[2]))
                    .collect(),
            )
        }
        None => None,
    };
    let colors = match find("COLOR_0")? {
        Some(att) => {
            let d = dims_of(att, "COLOR_0", &[3, 4])?;
            Some(
                draco_floats(att, n, d, true)
                    .chunks_exact(d)
                    .map(|c| [c[0], c[1], c[2], if d == 4 { c[3] } else { 1.0 }])
                    .collect(),
            )
        }
        None => None,
    };
    let uv_name = format!("TEXCOORD_{uv_set}");
    let uvs = match find(&uv_name)? {
        Some(att) => {
            dims_of(att, &uv_name, &[2])?;
            let norm = accessor_normalized(Semantic::TexCoords(uv_set)) || att.normalized();
            Some(
                draco_floats(att, n, 2, norm)
                    .chunks_exact(2)
                    .map(|c| Vec2::new(c[0], c[1]))
                    .collect(),
            )
        }
        None => None,
    };
    let indices = mesh.faces().iter().flat_map(|f| f.map(|p| p.0)).collect();
    Ok(PrimitiveData {
        positions,
        normals,
        colors,
        uvs,
        indices: Some(indices),
    })
}
