//! Every reader on malformed input: typed errors naming the file and the line / byte offset,
//! and never a panic (proptest garbage, truncations and byte flips of valid files).

use hair_mesh::io::{self, Format, IoError, Location, PlyEncoding};
use hair_mesh::primitives::icosphere;
use hair_mesh::{Texture, TriMesh, Validation, VertexAttributes};
use proptest::prelude::*;

fn small_mesh() -> TriMesh {
    let (p, t, _) = icosphere(1.0, 0).into_parts();
    let n = p.len();
    let attrs = VertexAttributes {
        normals: Some(p.iter().map(|v| v.normalize()).collect()),
        colors: Some(vec![[0.2, 0.4, 0.6, 1.0]; n]),
        uvs: Some(p.iter().map(|v| glam::Vec2::new(v.x, v.y)).collect()),
        texture: Some(Texture {
            width: 2,
            height: 2,
            rgba: vec![200; 16],
        }),
    };
    TriMesh::with_attributes(p, t, attrs, Validation::Strict)
        .unwrap()
        .0
}

fn obj_bytes() -> Vec<u8> {
    let mut b = Vec::new();
    io::write_obj_to(&mut b, &small_mesh(), None).unwrap();
    b
}
fn ply_bytes(enc: PlyEncoding) -> Vec<u8> {
    let mut b = Vec::new();
    io::write_ply_to(&mut b, &small_mesh(), enc, None).unwrap();
    b
}
fn glb_bytes() -> Vec<u8> {
    io::write_glb_to_vec(&small_mesh()).unwrap()
}

/// Runs every reader on `bytes`; they may succeed or fail, but must not panic.
fn all_readers(bytes: &[u8]) {
    let _ = io::read_obj_from(bytes, None, Validation::Clean);
    let _ = io::read_obj_from(bytes, None, Validation::Strict);
    let _ = io::read_ply_from(bytes, None, Validation::Clean);
    let _ = io::read_ply_from(bytes, None, Validation::Strict);
    let _ = io::read_gltf_from_slice(bytes, Validation::Clean);
}

fn line_of(e: &IoError) -> Option<usize> {
    match e.location() {
        Location::Line(l) => Some(l),
        _ => None,
    }
}

#[test]
fn obj_errors_name_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.obj");
    let cases: [(&str, usize, &str); 6] = [
        ("v 0 0 0\nv 1 0 0\nv 0 x 0\nf 1 2 3\n", 3, "bad vertex y"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", 4, "out of range"),
        (
            "v 0 0 0\nv 1 0 0\nv 0 1 0\n\n# c\nf 1 2 -4\n",
            6,
            "out of range",
        ),
        ("v 0 0 0\nv 1 0 0\nf 1 2\n", 3, "at least 3 corners"),
        ("v 0 0 0\nv 1 0 0 0.5 0.5 0.5\n", 2, "colours"),
        (
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3\n",
            5,
            "texture coordinates",
        ),
    ];
    for (text, line, needle) in cases {
        std::fs::write(&path, text).unwrap();
        let e = io::read_mesh(&path, Validation::Strict).unwrap_err();
        assert_eq!(line_of(&e), Some(line), "{text:?}: {e}");
        let msg = e.to_string();
        assert!(msg.contains("bad.obj:"), "{msg}");
        assert!(msg.contains(needle), "{msg} lacks {needle:?}");
        assert_eq!(e.path(), path.as_path());
    }
}

#[test]
fn obj_missing_mtl_and_texture_are_reported() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("m.obj");
    std::fs::write(
        &path,
        "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\n",
    )
    .unwrap();
    let e = io::read_mesh(&path, Validation::Strict).unwrap_err();
    assert!(
        matches!(&e, IoError::MissingResource { resource, .. } if resource.ends_with("m.mtl")),
        "{e}"
    );
    std::fs::write(dir.path().join("m.mtl"), "newmtl a\nmap_Kd tex.png\n").unwrap();
    let e = io::read_mesh(&path, Validation::Strict).unwrap_err();
    // No UVs: the texture is not needed, so the mesh loads without it.
    assert!(e.to_string().contains("tex.png") || matches!(e, IoError::MissingResource { .. }));
}

#[test]
fn ply_errors_name_line_or_byte() {
    // ascii: a bad number on line 9 (8 header lines).
    let text = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 zz\n3 0 1 2\n";
    let e = io::read_ply_from(text.as_bytes(), None, Validation::Strict).unwrap_err();
    assert_eq!(line_of(&e), Some(12), "{e}");
    assert!(matches!(
        e,
        IoError::Malformed {
            format: Format::Ply,
            ..
        }
    ));
    // ascii truncated: the face line is missing.
    let good = text.replace("zz", "0");
    let cut = good.rsplit_once("3 0 1 2").unwrap().0;
    let e = io::read_ply_from(cut.as_bytes(), None, Validation::Strict).unwrap_err();
    assert!(matches!(e, IoError::Truncated { .. }), "{e}");
    // header error
    let e = io::read_ply_from(
        &b"ply\nformat ascii 1.0\nelement vertex x\n"[..],
        None,
        Validation::Strict,
    )
    .unwrap_err();
    assert_eq!(line_of(&e), Some(3));
    // binary truncated: byte offset at the end of the data.
    let b = ply_bytes(PlyEncoding::BinaryLittleEndian);
    let e = io::read_ply_from(&b[..b.len() - 5], None, Validation::Strict).unwrap_err();
    assert!(
        matches!(
            e,
            IoError::Truncated {
                location: Location::Byte(_),
                ..
            }
        ),
        "{e}"
    );
    // Through a file, the path is named.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cut.ply");
    std::fs::write(&path, &b[..b.len() - 5]).unwrap();
    let e = io::read_mesh(&path, Validation::Strict).unwrap_err();
    assert!(e.to_string().contains("cut.ply @ byte"), "{e}");
}

#[test]
fn ply_polygons_are_fans_and_bad_indices_are_validated() {
    let quad = "ply\nformat ascii 1.0\nelement vertex 4\nproperty double x\nproperty double y\nproperty double z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nelement face 1\nproperty list uchar uint vertex_index\nend_header\n0 0 0 255 0 0\n1 0 0 0 255 0\n1 1 0 0 0 255\n0 1 0 255 255 255\n4 0 1 2 3\n";
    let (m, _) = io::read_ply_from(quad.as_bytes(), None, Validation::Strict).unwrap();
    assert_eq!(m.triangles(), &[[0, 1, 2], [0, 2, 3]]);
    assert_eq!(m.colors().unwrap()[1], [0.0, 1.0, 0.0, 1.0]);
    let bad = quad.replace("4 0 1 2 3", "3 0 1 9");
    let e = io::read_ply_from(bad.as_bytes(), None, Validation::Strict).unwrap_err();
    assert!(matches!(e, IoError::Mesh { .. }), "{e}");
    // Clean mode drops the bad face and counts it.
    let two = quad
        .replace("4 0 1 2 3", "4 0 1 2 3\n3 0 1 9")
        .replace("element face 1", "element face 2");
    let (m, d) = io::read_ply_from(two.as_bytes(), None, Validation::Clean).unwrap();
    assert_eq!(d.out_of_range_faces, 1);
    assert_eq!(m.face_count(), 2);
}

#[test]
fn glb_truncation_is_reported_with_offset() {
    let b = glb_bytes();
    let e = io::read_gltf_from_slice(&b[..b.len() / 2], Validation::Strict).unwrap_err();
    assert!(
        matches!(
            e,
            IoError::Truncated {
                format: Format::Glb,
                location: Location::Byte(_),
                ..
            }
        ),
        "{e}"
    );
    let e = io::read_gltf_from_slice(&b[..7], Validation::Strict).unwrap_err();
    assert!(matches!(e, IoError::Truncated { .. }), "{e}");
    let e = io::read_gltf_from_slice(b"{ not json", Validation::Strict).unwrap_err();
    assert!(
        matches!(
            e,
            IoError::Malformed {
                format: Format::Gltf,
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn every_prefix_of_small_valid_files_is_handled() {
    for bytes in [
        obj_bytes(),
        ply_bytes(PlyEncoding::Ascii),
        ply_bytes(PlyEncoding::BinaryLittleEndian),
        ply_bytes(PlyEncoding::BinaryBigEndian),
        glb_bytes(),
    ] {
        let step = (bytes.len() / 400).max(1);
        for cut in (0..bytes.len()).step_by(step) {
            all_readers(&bytes[..cut]);
        }
        // The full file still reads in its own format.
        let ok = io::read_obj_from(&bytes[..], None, Validation::Strict).is_ok()
            || io::read_ply_from(&bytes[..], None, Validation::Strict).is_ok()
            || io::read_gltf_from_slice(&bytes, Validation::Strict).is_ok();
        assert!(ok);
    }
}

#[test]
fn truncated_binary_files_are_errors_not_meshes() {
    for bytes in [ply_bytes(PlyEncoding::BinaryLittleEndian), glb_bytes()] {
        for cut in [bytes.len() - 1, bytes.len() - 13, bytes.len() * 3 / 4] {
            assert!(io::read_ply_from(&bytes[..cut], None, Validation::Clean).is_err());
            assert!(io::read_gltf_from_slice(&bytes[..cut], Validation::Clean).is_err());
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..512)) {
        all_readers(&bytes);
    }

    #[test]
    fn random_bytes_after_valid_headers_never_panic(
        which in 0usize..5,
        tail in proptest::collection::vec(any::<u8>(), 0..256),
    ) {
        let mut b = match which {
            0 => b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf ".to_vec(),
            1 => b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n".to_vec(),
            2 => b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n".to_vec(),
            3 => glb_bytes()[..40].to_vec(),
            _ => b"{\"asset\":{\"version\":\"2.0\"},\"buffers\":[{\"byteLength\":".to_vec(),
        };
        b.extend_from_slice(&tail);
        all_readers(&b);
    }

    #[test]
    fn byte_flips_in_valid_files_never_panic(
        which in 0usize..4,
        flips in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..8),
    ) {
        let mut b = match which {
            0 => obj_bytes(),
            1 => ply_bytes(PlyEncoding::Ascii),
            2 => ply_bytes(PlyEncoding::BinaryLittleEndian),
            _ => glb_bytes(),
        };
        for (i, v) in flips {
            let k = i.index(b.len());
            b[k] = v;
        }
        all_readers(&b);
    }

    #[test]
    fn obj_text_from_tokens_never_panics(
        lines in proptest::collection::vec(
            (prop::sample::select(vec!["v", "vt", "vn", "f", "g", "usemtl", "mtllib", "o", "#"]),
             proptest::collection::vec(
                 prop::sample::select(vec!["1", "-1", "0", "2/1", "3//2", "1/1/1", "-9", "nan", "1e40", "x", "4294967297", "-0", "/", "1.5"]),
                 0..6)),
            0..20),
    ) {
        let text: String = lines
            .iter()
            .map(|(k, w)| format!("{k} {}\n", w.join(" ")))
            .collect();
        all_readers(text.as_bytes());
    }
}
