//! Write → read round-trips for OBJ, PLY (ascii, binary LE/BE) and GLB, with colours, UVs,
//! normals and textures (GLB's vertex colours come back multiplied by the texture, glTF's
//! base colour); dispatch by extension; glTF read-back by the `gltf` crate itself.

use std::path::Path;

use glam::{Vec2, Vec3};
use hair_mesh::io::{self, IoError, PlyEncoding};
use hair_mesh::primitives::{cylinder, icosphere};
use hair_mesh::{Texture, TriMesh, Validation, VertexAttributes};

/// An icosphere with every attribute: normals, colours (multiples of 1/255 so 8-bit PLY is
/// exact), UVs and a 4×2 texture with distinct pixels.
fn full_mesh() -> TriMesh {
    let (p, t, _) = icosphere(0.1, 2).into_parts();
    let n = p.len();
    let normals = p.iter().map(|v| v.normalize()).collect();
    let colors = (0..n)
        .map(|i| {
            [
                (i % 256) as f32 / 255.0,
                ((i * 7) % 256) as f32 / 255.0,
                ((i * 13) % 256) as f32 / 255.0,
                1.0,
            ]
        })
        .collect();
    let uvs = p
        .iter()
        .map(|v| Vec2::new(0.5 + v.x * 4.0, 0.5 + v.y * 4.0))
        .collect();
    let texture = Texture {
        width: 4,
        height: 2,
        rgba: (0..32).map(|i| (i * 8) as u8).collect(),
    };
    let attrs = VertexAttributes {
        normals: Some(normals),
        colors: Some(colors),
        uvs: Some(uvs),
        texture: Some(texture),
    };
    TriMesh::with_attributes(p, t, attrs, Validation::Strict)
        .unwrap()
        .0
}

/// The sRGB transfer function, 8-bit code → linear.
fn srgb_to_linear(c: u8) -> f32 {
    let s = c as f32 / 255.0;
    if s <= 0.04045 {
        s / 12.92
    } else {
        ((s + 0.055) / 1.055).powf(2.4)
    }
}

/// `m` as a glTF reader sees it: glTF's base colour is `COLOR_0 × texture(uv)` (texture sRGB),
/// and hair-mesh's reader puts that whole product into the vertex colours.
fn as_gltf_base_colour(m: &TriMesh) -> TriMesh {
    let (p, t, mut attrs) = m.clone().into_parts();
    if let (Some(cs), Some(uvs), Some(tex)) = (&mut attrs.colors, &attrs.uvs, &attrs.texture) {
        for (c, uv) in cs.iter_mut().zip(uvs) {
            let s = tex.sample(*uv).map(|x| (x * 255.0).round() as u8);
            let texel = [
                srgb_to_linear(s[0]),
                srgb_to_linear(s[1]),
                srgb_to_linear(s[2]),
                s[3] as f32 / 255.0,
            ];
            *c = std::array::from_fn(|k| c[k] * texel[k]);
        }
    }
    TriMesh::with_attributes(p, t, attrs, Validation::Strict)
        .unwrap()
        .0
}

fn assert_same(a: &TriMesh, b: &TriMesh, color_tol: f32, what: &str) {
    assert_eq!(a.vertex_count(), b.vertex_count(), "{what}: vertex count");
    assert_eq!(a.triangles(), b.triangles(), "{what}: triangles");
    for (p, q) in a.positions().iter().zip(b.positions()) {
        assert!((*p - *q).length() < 1e-6, "{what}: position {p} vs {q}");
    }
    match (a.normals(), b.normals()) {
        (Some(x), Some(y)) => {
            for (p, q) in x.iter().zip(y) {
                assert!((*p - *q).length() < 1e-5, "{what}: normal");
            }
        }
        (None, None) => {}
        _ => panic!("{what}: normals presence differs"),
    }
    match (a.colors(), b.colors()) {
        (Some(x), Some(y)) => {
            for (p, q) in x.iter().zip(y) {
                for k in 0..4 {
                    assert!(
                        (p[k] - q[k]).abs() <= color_tol,
                        "{what}: colour {p:?} vs {q:?}"
                    );
                }
            }
        }
        (None, None) => {}
        _ => panic!("{what}: colours presence differs"),
    }
    match (a.uvs(), b.uvs()) {
        (Some(x), Some(y)) => {
            for (p, q) in x.iter().zip(y) {
                assert!((*p - *q).length() < 1e-6, "{what}: uv {p} vs {q}");
            }
        }
        (None, None) => {}
        _ => panic!("{what}: uvs presence differs"),
    }
    assert_eq!(a.texture(), b.texture(), "{what}: texture");
}

#[test]
fn every_format_round_trips_all_attributes() {
    let dir = tempfile::tempdir().unwrap();
    let m = full_mesh();
    for name in ["m.obj", "m.ply", "m.glb", "M.GLB"] {
        let path = dir.path().join(name);
        io::write_mesh(&path, &m).unwrap();
        let (back, diag) = io::read_mesh(&path, Validation::Strict).unwrap();
        assert!(diag.is_clean());
        // OBJ and GLB keep float colours; PLY stores 8 bits (exact for k/255 values). glTF
        // multiplies COLOR_0 by the texture.
        let expected = if name.to_ascii_lowercase().ends_with(".glb") {
            as_gltf_base_colour(&m)
        } else {
            m.clone()
        };
        assert_same(&expected, &back, 1e-6, name);
    }
    let path = dir.path().join("a.ply");
    io::write_ply_ascii(&path, &m).unwrap();
    let (back, _) = io::read_mesh(&path, Validation::Strict).unwrap();
    assert_same(&m, &back, 1e-6, "ascii ply");
    assert!(dir.path().join("a.png").exists());
    assert!(dir.path().join("m.mtl").exists());
}

#[test]
fn ply_encodings_in_memory() {
    let m = full_mesh();
    for enc in [
        PlyEncoding::Ascii,
        PlyEncoding::BinaryLittleEndian,
        PlyEncoding::BinaryBigEndian,
    ] {
        let mut buf = Vec::new();
        io::write_ply_to(&mut buf, &m, enc, None).unwrap();
        let (back, _) = io::read_ply_from(&buf[..], None, Validation::Strict).unwrap();
        // No base dir: no texture.
        assert!(back.texture().is_none());
        assert_eq!(back.triangles(), m.triangles(), "{enc:?}");
        assert_eq!(back.colors().unwrap(), m.colors().unwrap(), "{enc:?}");
    }
}

#[test]
fn glb_in_memory_and_read_by_gltf_crate() {
    let m = full_mesh();
    let bytes = io::write_glb_to_vec(&m).unwrap();
    let (back, _) = io::read_glb_from_slice(&bytes, Validation::Strict).unwrap();
    assert_same(&as_gltf_base_colour(&m), &back, 1e-6, "glb slice");

    // The gltf crate's own importer reads it, with the image decoded.
    let (doc, buffers, images) = gltf::import_slice(&bytes).unwrap();
    assert_eq!(images.len(), 1);
    assert_eq!((images[0].width, images[0].height), (4, 2));
    let prim = doc.meshes().next().unwrap().primitives().next().unwrap();
    let reader = prim.reader(|b| Some(&buffers[b.index()]));
    let pos: Vec<[f32; 3]> = reader.read_positions().unwrap().collect();
    assert_eq!(pos.len(), m.vertex_count());
    assert_eq!(pos[5], m.positions()[5].to_array());
    let uv: Vec<[f32; 2]> = reader.read_tex_coords(0).unwrap().into_f32().collect();
    // glTF stores v down.
    assert!((uv[3][1] - (1.0 - m.uvs().unwrap()[3].y)).abs() < 1e-6);
    let idx: Vec<u32> = reader.read_indices().unwrap().into_u32().collect();
    assert_eq!(idx.len(), 3 * m.face_count());
    let acc = prim.get(&gltf::Semantic::Positions).unwrap();
    let (lo, hi) = m.bounding_box();
    assert_eq!(acc.min().unwrap(), serde_json::json!(lo.to_array()));
    assert_eq!(acc.max().unwrap(), serde_json::json!(hi.to_array()));
}

#[test]
fn minimal_mesh_round_trips_without_attributes() {
    let dir = tempfile::tempdir().unwrap();
    let (p, t, _) = cylinder(0.05, 0.2, 12, 3).into_parts();
    let m = TriMesh::new(p, t, Validation::Strict).unwrap().0;
    for name in ["c.obj", "c.ply", "c.glb"] {
        let path = dir.path().join(name);
        io::write_mesh(&path, &m).unwrap();
        let (back, _) = io::read_mesh(&path, Validation::Strict).unwrap();
        assert_same(&m, &back, 0.0, name);
    }
}

#[test]
fn unknown_extension_and_missing_file_name_the_path() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("mesh.stl");
    let e = io::read_mesh(&p, Validation::Strict).unwrap_err();
    assert!(matches!(&e, IoError::UnknownExtension { extension, .. } if extension == "stl"));
    assert!(e.to_string().contains("mesh.stl"));
    let e = io::write_mesh(&p, &icosphere(1.0, 0)).unwrap_err();
    assert!(matches!(e, IoError::UnknownExtension { .. }));
    let missing = dir.path().join("nope.obj");
    let e = io::read_mesh(&missing, Validation::Strict).unwrap_err();
    assert!(matches!(&e, IoError::Io { .. }));
    assert_eq!(e.path(), missing.as_path());
    let _ = Path::new("");
    let _ = Vec3::ZERO;
}
