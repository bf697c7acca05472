//! A small GLB writer for LRM-like outputs: several meshes under a node hierarchy, `COLOR_0`
//! as normalised u8, a JPEG or PNG base-colour texture shared by every primitive.

use serde_json::{Value, json};

use crate::SynthError;

/// One primitive (in its own mesh).
pub(crate) struct GlbPrimitive {
    /// Positions in the primitive's node frame.
    pub positions: Vec<[f32; 3]>,
    /// Triangles.
    pub triangles: Vec<[u32; 3]>,
    /// `COLOR_0`, RGBA (linear, as glTF defines it), normalised u8.
    pub colours: Option<Vec<[u8; 4]>>,
    /// `TEXCOORD_0` in glTF's convention (origin top left, v down).
    pub uvs: Option<Vec<[f32; 2]>>,
}

/// The node layout.
pub(crate) enum GlbNodes {
    /// One node holding the one mesh.
    Single,
    /// `node 0` (matrix, column-major) → `node 1` (rotation quaternion, xyzw) → one node per
    /// primitive with a translation.
    Hierarchy {
        root_matrix: [f32; 16],
        rotation: [f32; 4],
        translations: Vec<[f32; 3]>,
    },
}

fn pad4(v: &mut Vec<u8>, byte: u8) {
    while !v.len().is_multiple_of(4) {
        v.push(byte);
    }
}

/// Encodes the primitives as GLB bytes. `image` is `(encoded bytes, mime type)`.
pub(crate) fn encode(
    prims: &[GlbPrimitive],
    nodes: &GlbNodes,
    image: Option<(&[u8], &str)>,
) -> Result<Vec<u8>, SynthError> {
    let mut bin: Vec<u8> = Vec::new();
    let mut views: Vec<Value> = Vec::new();
    let mut accessors: Vec<Value> = Vec::new();
    let mut push_view = |bin: &mut Vec<u8>, bytes: &[u8], target: Option<u32>| {
        pad4(bin, 0);
        let start = bin.len();
        bin.extend_from_slice(bytes);
        let mut v = json!({"buffer": 0, "byteOffset": start, "byteLength": bytes.len()});
        if let Some(t) = target {
            v["target"] = json!(t);
        }
        views.push(v);
        views.len() - 1
    };
    const ARRAY_BUFFER: u32 = 34962;
    const ELEMENT_ARRAY_BUFFER: u32 = 34963;
    let material = image.is_some();
    let mut meshes = Vec::new();
    for p in prims {
        let n = p.positions.len();
        let mut attributes = serde_json::Map::new();
        let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
        let mut bytes = Vec::with_capacity(n * 12);
        for q in &p.positions {
            for k in 0..3 {
                lo[k] = lo[k].min(q[k]);
                hi[k] = hi[k].max(q[k]);
                bytes.extend_from_slice(&q[k].to_le_bytes());
            }
        }
        let v = push_view(&mut bin, &bytes, Some(ARRAY_BUFFER));
        accessors.push(json!({"bufferView": v, "componentType": 5126, "count": n,
            "type": "VEC3", "min": lo, "max": hi}));
        attributes.insert("POSITION".into(), json!(accessors.len() - 1));
        if let Some(uvs) = &p.uvs {
            let bytes: Vec<u8> = uvs.iter().flatten().flat_map(|x| x.to_le_bytes()).collect();
            let v = push_view(&mut bin, &bytes, Some(ARRAY_BUFFER));
            accessors
                .push(json!({"bufferView": v, "componentType": 5126, "count": n, "type": "VEC2"}));
            attributes.insert("TEXCOORD_0".into(), json!(accessors.len() - 1));
        }
        if let Some(cs) = &p.colours {
            let bytes: Vec<u8> = cs.iter().flatten().copied().collect();
            let v = push_view(&mut bin, &bytes, Some(ARRAY_BUFFER));
            accessors.push(
                json!({"bufferView": v, "componentType": 5121, "normalized": true,
                "count": n, "type": "VEC4"}),
            );
            attributes.insert("COLOR_0".into(), json!(accessors.len() - 1));
        }
        let bytes: Vec<u8> = p
            .triangles
            .iter()
            .flatten()
            .flat_map(|i| i.to_le_bytes())
            .collect();
        let v = push_view(&mut bin, &bytes, Some(ELEMENT_ARRAY_BUFFER));
        accessors.push(json!({"bufferView": v, "componentType": 5125,
            "count": p.triangles.len() * 3, "type": "SCALAR"}));
        let mut prim = json!({"attributes": attributes, "indices": accessors.len() - 1, "mode": 4});
        if material {
            prim["material"] = json!(0);
        }
        meshes.push(json!({"primitives": [prim]}));
    }
    let node_list: Vec<Value> = match nodes {
        GlbNodes::Single => vec![json!({"name": "geometry_0", "mesh": 0})],
        GlbNodes::Hierarchy {
            root_matrix,
            rotation,
            translations,
        } => {
            let mut v = vec![
                json!({"name": "world", "matrix": root_matrix, "children": [1]}),
                json!({"name": "model", "rotation": rotation,
                    "children": (0..translations.len()).map(|k| k + 2).collect::<Vec<_>>()}),
            ];
            for (k, t) in translations.iter().enumerate() {
                v.push(json!({"name": format!("geometry_{k}"), "translation": t, "mesh": k}));
            }
            v
        }
    };
    let mut root = json!({
        "asset": {"version": "2.0", "generator": "hair-synth lrm"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": node_list,
        "meshes": meshes,
    });
    if let Some((bytes, mime)) = image {
        let v = push_view(&mut bin, bytes, None);
        root["images"] = json!([{"bufferView": v, "mimeType": mime}]);
        root["samplers"] = json!([{"magFilter": 9729, "minFilter": 9729}]);
        root["textures"] = json!([{"source": 0, "sampler": 0}]);
        root["materials"] = json!([{"name": "material_0", "pbrMetallicRoughness": {
            "baseColorTexture": {"index": 0}, "metallicFactor": 0.0, "roughnessFactor": 1.0}}]);
    }
    pad4(&mut bin, 0);
    root["buffers"] = json!([{"byteLength": bin.len()}]);
    root["bufferViews"] = Value::Array(views);
    root["accessors"] = Value::Array(accessors);
    let mut json_bytes =
        serde_json::to_vec(&root).map_err(|e| SynthError::Internal(format!("GLB JSON: {e}")))?;
    pad4(&mut json_bytes, b' ');
    let total = 12 + 8 + json_bytes.len() + 8 + bin.len();
    if total > u32::MAX as usize {
        return Err(SynthError::InvalidOption {
            name: "voxel_m",
            value: total as f64,
            hint: "the GLB would exceed 4 GiB; raise the voxel",
        });
    }
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json_bytes.len() as u32).to_le_bytes());
    out.extend_from_slice(&0x4E4F_534Au32.to_le_bytes());
    out.extend_from_slice(&json_bytes);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(&0x004E_4942u32.to_le_bytes());
    out.extend_from_slice(&bin);
    Ok(out)
}
