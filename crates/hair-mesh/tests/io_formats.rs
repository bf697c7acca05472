//! Format features: OBJ vertex order, seams, quads, groups, negative indices, MTL textures;
//! glTF node transforms, mirrored winding, integer colours, data URIs, multiple primitives and
//! unsupported modes; PLY big endian and alternative property names.

use base64::Engine as _;
use glam::Vec3;
use hair_mesh::io::{self, IoError};
use hair_mesh::{Texture, Validation};
use serde_json::json;

#[test]
fn obj_keeps_file_vertex_order_and_appends_seam_copies() {
    // Vertex 4 (index 3) is used with two different UVs: the first keeps index 3.
    let text = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 9 9 9\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvt 0.5 0.5\n\
                f 1/1 2/2 3/3 4/4\nf 4/5 3/3 -4/2\n";
    let (m, _) = io::read_obj_from(text.as_bytes(), None, Validation::Strict).unwrap();
    // 5 file vertices (the unused 5th kept in place) + 1 seam copy of vertex index 3.
    assert_eq!(m.vertex_count(), 6);
    assert_eq!(m.positions()[4], Vec3::splat(9.0));
    assert_eq!(m.positions()[5], m.positions()[3]);
    assert_eq!(m.triangles(), &[[0, 1, 2], [0, 2, 3], [5, 2, 1]]);
    let uv = m.uvs().unwrap();
    assert_eq!(uv[3], glam::Vec2::new(0.0, 1.0));
    assert_eq!(uv[5], glam::Vec2::new(0.5, 0.5));
}

#[test]
fn obj_groups_and_texture() {
    let dir = tempfile::tempdir().unwrap();
    let tex = Texture {
        width: 2,
        height: 1,
        rgba: vec![255, 0, 0, 255, 0, 0, 255, 255],
    };
    let png = dir.path().join("skin.png");
    image::RgbaImage::from_raw(2, 1, tex.rgba.clone())
        .unwrap()
        .save(&png)
        .unwrap();
    std::fs::write(
        dir.path().join("a.mtl"),
        "newmtl skin\nKd 1 1 1\nmap_Kd skin.png\n",
    )
    .unwrap();
    let obj = dir.path().join("a.obj");
    std::fs::write(
        &obj,
        "mtllib a.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n\
         g body\nusemtl skin\nf 1/1 2/2 3/3\ng eyes\nf 1/1 3/3 4/4\ng body\nf 2/2 3/3 4/4\n",
    )
    .unwrap();
    let (m, groups) = io::read_obj_groups(&obj).unwrap();
    assert_eq!(m.texture(), Some(&tex));
    assert_eq!(groups.len(), 2);
    assert_eq!(groups[0].name, "body");
    assert_eq!(groups[0].faces, vec![0, 2]);
    assert_eq!(groups[1].faces, vec![1]);
    // The texture sample at the right half is blue.
    assert_eq!(
        m.texture().unwrap().sample(glam::Vec2::new(0.75, 0.5)),
        [0.0, 0.0, 1.0, 1.0]
    );
}

fn b64(bytes: &[u8]) -> String {
    format!(
        "data:application/octet-stream;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(bytes)
    )
}

/// A glTF JSON with one quad (2 triangles) as two primitives, instanced by two nodes.
fn two_node_gltf(mode: u32) -> Vec<u8> {
    let mut bin = Vec::new();
    for p in [[0f32, 0., 0.], [1., 0., 0.], [1., 1., 0.], [0., 1., 0.]] {
        for x in p {
            bin.extend_from_slice(&x.to_le_bytes());
        }
    }
    // u8 normalised RGB colours at byte 48 (4 × 3 bytes, padded to 4 per element via stride 4)
    for c in [
        [255u8, 0, 0, 0],
        [0, 255, 0, 0],
        [0, 0, 255, 0],
        [255, 255, 255, 0],
    ] {
        bin.extend_from_slice(&c);
    }
    // u16 indices at byte 64
    for i in [0u16, 1, 2, 0, 2, 3] {
        bin.extend_from_slice(&i.to_le_bytes());
    }
    // u16 normalised RGBA colours at byte 76
    for c in [
        [65535u16, 0, 0, 65535],
        [0, 65535, 0, 32768],
        [0, 0, 65535, 0],
        [0, 0, 0, 65535],
    ] {
        for x in c {
            bin.extend_from_slice(&x.to_le_bytes());
        }
    }
    let doc = json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0, 1]}],
        "nodes": [
            {"mesh": 0, "translation": [10.0, 0.0, 0.0]},
            {"mesh": 0, "scale": [-1.0, 1.0, 1.0], "children": [2]},
            {"mesh": 1, "translation": [0.0, 5.0, 0.0]}
        ],
        "meshes": [
            {"primitives": [{"attributes": {"POSITION": 0, "COLOR_0": 1}, "indices": 2, "mode": mode}]},
            {"primitives": [{"attributes": {"POSITION": 0, "COLOR_0": 3}, "indices": 2}]}
        ],
        "buffers": [{"byteLength": bin.len(), "uri": b64(&bin)}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 48},
            {"buffer": 0, "byteOffset": 48, "byteLength": 16, "byteStride": 4},
            {"buffer": 0, "byteOffset": 64, "byteLength": 12},
            {"buffer": 0, "byteOffset": 76, "byteLength": 32}
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
             "min": [0.0, 0.0, 0.0], "max": [1.0, 1.0, 0.0]},
            {"bufferView": 1, "componentType": 5121, "normalized": true, "count": 4, "type": "VEC3"},
            {"bufferView": 2, "componentType": 5123, "count": 6, "type": "SCALAR"},
            {"bufferView": 3, "componentType": 5123, "normalized": true, "count": 4, "type": "VEC4"}
        ]
    });
    serde_json::to_vec(&doc).unwrap()
}

#[test]
fn gltf_nodes_transforms_colours_and_mirroring() {
    let (m, _) = io::read_gltf_from_slice(&two_node_gltf(4), Validation::Strict).unwrap();
    assert_eq!(m.vertex_count(), 12);
    assert_eq!(m.face_count(), 6);
    let p = m.positions();
    // Each node's vertices are transformed; find the translated and the mirrored copies.
    assert!(p.contains(&Vec3::new(11.0, 0.0, 0.0)));
    assert!(p.contains(&Vec3::new(-1.0, 0.0, 0.0)));
    // The child of the mirrored node inherits the mirror and adds its translation.
    assert!(p.contains(&Vec3::new(-1.0, 6.0, 0.0)));
    // All faces keep facing +Z (mirroring flipped the winding back).
    for f in 0..m.face_count() {
        let [a, b, c] = m.face_positions(f);
        assert!((b - a).cross(c - a).z > 0.0, "face {f} flipped");
    }
    let colors = m.colors().unwrap();
    assert!(colors.contains(&[1.0, 0.0, 0.0, 1.0]));
    assert!(colors.contains(&[0.0, 1.0, 0.0, 1.0]));
    let half = 32768.0 / 65535.0;
    assert!(
        colors
            .iter()
            .any(|c| c[1] == 1.0 && (c[3] - half).abs() < 1e-6)
    );
}

#[test]
fn gltf_unsupported_mode_is_an_error() {
    let e = io::read_gltf_from_slice(&two_node_gltf(0), Validation::Strict).unwrap_err();
    assert!(matches!(e, IoError::Unsupported { .. }), "{e}");
    assert!(e.to_string().contains("TRIANGLES"));
}

#[test]
fn gltf_external_buffer_file_resolves_next_to_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let glb = io::write_glb_to_vec(&hair_mesh::primitives::icosphere(1.0, 1)).unwrap();
    // Turn the GLB into a .gltf + .bin pair.
    let json_len = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
    let mut doc: serde_json::Value = serde_json::from_slice(&glb[20..20 + json_len]).unwrap();
    let bin = &glb[20 + json_len + 8..];
    doc["buffers"][0]["uri"] = json!("my%20data.bin");
    std::fs::write(dir.path().join("my data.bin"), bin).unwrap();
    let path = dir.path().join("s.gltf");
    std::fs::write(&path, serde_json::to_vec(&doc).unwrap()).unwrap();
    let (m, _) = io::read_mesh(&path, Validation::Strict).unwrap();
    assert_eq!(m.face_count(), 80);
    // From memory the external file cannot be found.
    let e =
        io::read_gltf_from_slice(&std::fs::read(&path).unwrap(), Validation::Strict).unwrap_err();
    assert!(matches!(e, IoError::MissingResource { .. }), "{e}");
}

#[test]
fn ply_alternative_names_and_float_colours() {
    let text = "ply\nformat ascii 1.0\ncomment x\nobj_info y\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nproperty float texture_u\nproperty float texture_v\nproperty float r\nproperty float g\nproperty float b\nproperty float a\nelement edge 1\nproperty int vertex1\nproperty int vertex2\nelement face 1\nproperty list uchar int vertex_indices\nproperty list uchar float texcoord\nend_header\n0 0 0 0 0 0.5 0.5 0.5 0.25\n1 0 0 1 0 1 1 1 1\n0 1 0 0 1 0 0 0 1\n0 1\n3 0 1 2 6 0 0 1 0 0 1\n";
    let (m, _) = io::read_ply_from(text.as_bytes(), None, Validation::Strict).unwrap();
    assert_eq!(m.face_count(), 1);
    assert_eq!(m.colors().unwrap()[0], [0.5, 0.5, 0.5, 0.25]);
    assert_eq!(m.uvs().unwrap()[1], glam::Vec2::new(1.0, 0.0));
}

/// Regressions found by fuzzing the `gltf` crate's `Document` (which we do not use): a bad
/// POSITION accessor index and an image without `mimeType` panicked there. Also: POSITION
/// without `min`/`max` (the crate's validation rejects it; exporters omit it) reads fine.
#[test]
fn gltf_edge_cases_from_fuzzing() {
    let mut doc: serde_json::Value = serde_json::from_slice(&two_node_gltf(4)).unwrap();
    doc["accessors"][0].as_object_mut().unwrap().remove("min");
    doc["accessors"][0].as_object_mut().unwrap().remove("max");
    let bytes = serde_json::to_vec(&doc).unwrap();
    assert_eq!(
        io::read_gltf_from_slice(&bytes, Validation::Strict)
            .unwrap()
            .0
            .face_count(),
        6
    );

    let mut bad = doc.clone();
    bad["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = json!(99);
    let e = io::read_gltf_from_slice(&serde_json::to_vec(&bad).unwrap(), Validation::Strict)
        .unwrap_err();
    assert!(e.to_string().contains("out of range"), "{e}");

    let mut glb = io::write_glb_to_vec(&{
        let (p, t, _) = hair_mesh::primitives::grid(1.0, 1.0, 2, 2).into_parts();
        let n = p.len();
        let attrs = hair_mesh::VertexAttributes {
            uvs: Some(p.iter().map(|q| glam::Vec2::new(q.x, q.y)).collect()),
            texture: Some(Texture {
                width: 1,
                height: 1,
                rgba: vec![1, 2, 3, 4],
            }),
            ..Default::default()
        };
        let _ = n;
        hair_mesh::TriMesh::with_attributes(p, t, attrs, Validation::Strict)
            .unwrap()
            .0
    })
    .unwrap();
    // Blank out `"mimeType":"image/png"` in the JSON chunk (same length, still valid JSON).
    let needle = b"\"mimeType\":\"image/png\"";
    let at = glb.windows(needle.len()).position(|w| w == needle).unwrap();
    glb[at..at + needle.len()].copy_from_slice(b"\"mimeTypX\":\"image/png\"");
    let (m, _) = io::read_gltf_from_slice(&glb, Validation::Strict).unwrap();
    assert_eq!(m.texture().unwrap().rgba, vec![1, 2, 3, 4]);
}
