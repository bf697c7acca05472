//! The `.glb` line-set writer, read back with the `gltf` crate.

use glam::{Vec3, vec3};
use hair_groom::io::glb::{self, TriangleMesh};
use hair_groom::{Format, Groom, GroomBuilder, StrandAttributes, StrandOrigin};

fn groom(colors: bool) -> Groom {
    let mut b = GroomBuilder::new();
    for s in 0..7usize {
        let n = 2 + s % 4;
        let pts: Vec<Vec3> = (0..n)
            .map(|k| {
                vec3(
                    0.01 * s as f32,
                    1.6 - 0.013 * k as f32,
                    0.1 + 0.002 * (k * k) as f32,
                )
            })
            .collect();
        let col: Vec<Vec3> = (0..n)
            .map(|k| vec3(0.1 + 0.1 * k as f32, 0.05 * s as f32, 0.7))
            .collect();
        let origin = if s % 3 == 1 {
            StrandOrigin::GapFilled
        } else {
            StrandOrigin::RootTraced
        };
        let attrs = StrandAttributes::default()
            .with_guide(s % 2 == 0)
            .with_origin(origin);
        b.push_strand_full(&pts, attrs, None, colors.then_some(&col[..]));
    }
    b.build().unwrap()
}

fn read(bytes: &[u8]) -> (gltf::Document, Vec<gltf::buffer::Data>) {
    let (doc, buffers, _) = gltf::import_slice(bytes).expect("valid glTF");
    (doc, buffers)
}

fn attribute<'a>(prim: &gltf::Primitive<'a>, name: &str) -> Option<gltf::Accessor<'a>> {
    prim.attributes()
        .find(|(s, _)| s.to_string() == name)
        .map(|(_, a)| a)
}

fn bytes_of<'b>(acc: &gltf::Accessor<'_>, buffers: &'b [gltf::buffer::Data]) -> (&'b [u8], usize) {
    let view = acc.view().unwrap();
    let start = view.offset() + acc.offset();
    let stride = view.stride().unwrap_or(acc.size());
    (&buffers[view.buffer().index()][start..], stride)
}

#[test]
fn round_trip_counts_positions_colours_and_labels() {
    let g = groom(true);
    let bytes = glb::to_bytes(&g, &[]).unwrap();
    assert_eq!(&bytes[..4], b"glTF");
    let (doc, buffers) = read(&bytes);
    let mesh = doc.meshes().find(|m| m.name() == Some("strands")).unwrap();
    let prim = mesh.primitives().next().unwrap();
    assert_eq!(prim.mode(), gltf::mesh::Mode::Lines);
    let reader = prim.reader(|b| Some(&buffers[b.index()]));

    let pos: Vec<[f32; 3]> = reader.read_positions().unwrap().collect();
    assert_eq!(pos.len(), g.point_count());
    for (p, q) in pos.iter().zip(g.points()) {
        assert_eq!(Vec3::from(*p), *q);
    }
    let bbox = prim.bounding_box();
    let gb = g.bounding_box().unwrap();
    assert_eq!(Vec3::from(bbox.min), gb.min);
    assert_eq!(Vec3::from(bbox.max), gb.max);

    // Segments: pairs inside strands only; the runs between breaks are the strands.
    let idx: Vec<u32> = reader.read_indices().unwrap().into_u32().collect();
    assert_eq!(idx.len(), 2 * (g.point_count() - g.strand_count()));
    let mut strands = 1;
    for pair in idx.chunks(2) {
        assert_eq!(pair[1], pair[0] + 1);
    }
    for w in idx.chunks(2).collect::<Vec<_>>().windows(2) {
        if w[1][0] != w[0][1] {
            strands += 1;
        }
    }
    assert_eq!(strands, g.strand_count());
    let extras: serde_json::Value =
        serde_json::from_str(mesh.extras().as_ref().unwrap().get()).unwrap();
    assert_eq!(extras["strands"], g.strand_count());
    assert_eq!(extras["points"], g.point_count());

    let colors: Vec<[u8; 4]> = reader.read_colors(0).unwrap().into_rgba_u8().collect();
    for (c, want) in colors.iter().zip(g.point_colors().unwrap()) {
        for k in 0..3 {
            assert!((f32::from(c[k]) / 255.0 - want[k]).abs() <= 0.5 / 255.0 + 1e-6);
        }
        assert_eq!(c[3], 255);
    }

    // Custom attributes: root-to-tip parameter, guide flag, origin code.
    let t_acc = attribute(&prim, "_STRAND_T").expect("_STRAND_T");
    assert_eq!(t_acc.data_type(), gltf::accessor::DataType::F32);
    let (t_bytes, t_stride) = bytes_of(&t_acc, &buffers);
    let guide = attribute(&prim, "_GUIDE").expect("_GUIDE");
    let (g_bytes, g_stride) = bytes_of(&guide, &buffers);
    assert_eq!(g_stride, 4);
    let origin = attribute(&prim, "_ORIGIN").expect("_ORIGIN");
    let (o_bytes, o_stride) = bytes_of(&origin, &buffers);
    for s in g.strands() {
        let first = g.offsets()[s.index];
        for k in 0..s.len() {
            let i = first + k;
            let t = f32::from_le_bytes(t_bytes[i * t_stride..i * t_stride + 4].try_into().unwrap());
            if k == 0 {
                assert_eq!(t, 0.0);
            } else if k + 1 == s.len() {
                assert_eq!(t, 1.0);
            } else {
                assert!(t > 0.0 && t < 1.0);
            }
            assert_eq!(g_bytes[i * g_stride], u8::from(s.attributes.guide));
            assert_eq!(o_bytes[i * o_stride], s.attributes.origin.code());
        }
    }
}

#[test]
fn optional_attributes_are_left_out_and_meshes_added() {
    let g = groom(false);
    let mut parts = g.clone().into_parts();
    parts.guide = vec![false; parts.guide.len()];
    let g = Groom::new(parts).unwrap();
    let positions = [
        vec3(0.0, 1.5, 0.0),
        vec3(0.1, 1.5, 0.0),
        vec3(0.0, 1.6, 0.0),
    ];
    let normals = [Vec3::Z; 3];
    let head = TriangleMesh {
        name: "head",
        positions: &positions,
        normals: Some(&normals),
        triangles: &[[0, 1, 2]],
        color: [0.6, 0.6, 0.6, 1.0],
    };
    let bytes = glb::to_bytes(&g, &[head]).unwrap();
    let (doc, buffers) = read(&bytes);
    assert_eq!(doc.meshes().count(), 2);
    assert_eq!(doc.default_scene().unwrap().nodes().count(), 2);
    let strands = doc.meshes().find(|m| m.name() == Some("strands")).unwrap();
    let prim = strands.primitives().next().unwrap();
    assert!(attribute(&prim, "COLOR_0").is_none());
    assert!(attribute(&prim, "_GUIDE").is_none());
    assert!(attribute(&prim, "_ORIGIN").is_some());
    let head = doc.meshes().find(|m| m.name() == Some("head")).unwrap();
    let prim = head.primitives().next().unwrap();
    assert_eq!(prim.mode(), gltf::mesh::Mode::Triangles);
    let reader = prim.reader(|b| Some(&buffers[b.index()]));
    assert_eq!(reader.read_indices().unwrap().into_u32().count(), 3);
    assert_eq!(reader.read_normals().unwrap().count(), 3);

    // A bad index is an error, not a panic.
    let bad = TriangleMesh {
        triangles: &[[0, 1, 7]],
        ..head_like(&positions)
    };
    assert!(glb::to_bytes(&g, &[bad]).is_err());
}

fn head_like(positions: &[Vec3]) -> TriangleMesh<'_> {
    TriangleMesh {
        name: "head",
        positions,
        normals: None,
        triangles: &[],
        color: [0.6, 0.6, 0.6, 1.0],
    }
}

#[test]
fn write_groom_by_extension_and_reading_is_refused() {
    let g = groom(true);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("strands.glb");
    hair_groom::write_groom(&path, &g).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    assert_eq!(bytes, glb::to_bytes(&g, &[]).unwrap());
    assert_eq!(Format::from_path(&path).unwrap(), Format::Glb);
    let e = hair_groom::read_groom(&path).unwrap_err().to_string();
    assert!(e.contains(".glb"), "{e}");
}

#[test]
fn empty_groom_is_a_valid_file() {
    let bytes = glb::to_bytes(&Groom::empty(), &[]).unwrap();
    let (doc, _) = read(&bytes);
    assert_eq!(doc.meshes().count(), 0);
}
