//! Every strand format round-trips random grooms, and bad files give typed errors, never panics.

use glam::{Vec2, Vec3};
use hair_groom::io::{self, Format, FormatError, ReadOptions, ShortStrands, ply::PlyEncoding};
use hair_groom::{Groom, GroomBuilder, StrandAttributes, StrandOrigin};
use proptest::prelude::*;

/// What a format keeps.
#[derive(Clone, Copy)]
struct Keeps {
    widths: bool,
    colors: bool,
    strand_attrs: bool,
}

const POSITIONS_ONLY: Keeps = Keeps {
    widths: false,
    colors: false,
    strand_attrs: false,
};
const EVERYTHING: Keeps = Keeps {
    widths: true,
    colors: true,
    strand_attrs: true,
};

fn encode(format: Format, g: &Groom) -> Vec<u8> {
    let mut out = Vec::new();
    io::write_groom_to(format, g, &mut out).unwrap();
    out
}

fn decode(format: Format, bytes: &[u8]) -> Result<Groom, FormatError> {
    io::read_groom_bytes(format, bytes, &ReadOptions::default()).map(|o| o.groom)
}

/// Asserts `b` equals `a` in everything the format keeps (bitwise for floats).
fn assert_same(a: &Groom, b: &Groom, keeps: Keeps) {
    assert_eq!(a.strand_count(), b.strand_count());
    assert_eq!(a.point_count(), b.point_count());
    assert_eq!(a.offsets(), b.offsets());
    for (p, q) in a.points().iter().zip(b.points()) {
        assert_eq!(
            p.to_array().map(f32::to_bits),
            q.to_array().map(f32::to_bits)
        );
    }
    if keeps.widths {
        for (s, t) in a.strands().zip(b.strands()) {
            for k in 0..s.len() {
                assert_eq!(s.width_at(k), t.width_at(k), "strand {} point {k}", s.index);
            }
        }
    }
    if keeps.colors {
        assert_eq!(a.point_colors(), b.point_colors());
    }
    if keeps.strand_attrs {
        assert_eq!(a.widths(), b.widths());
        assert_eq!(a.guides(), b.guides());
        assert_eq!(a.origins(), b.origins());
        assert_eq!(a.root_uvs(), b.root_uvs());
    }
}

fn coord() -> impl Strategy<Value = f32> {
    // Mix of ordinary values, tiny and large magnitudes to stress text formatting.
    prop_oneof![
        -1.0f32..1.0,
        -1e-6f32..1e-6,
        -1e6f32..1e6,
        Just(0.0f32),
        Just(-0.0f32),
    ]
}

fn strand_strategy(
    with_pw: bool,
    with_color: bool,
    with_uv: bool,
) -> impl Strategy<Value = (Vec<Vec3>, Vec<f32>, Vec<Vec3>, f32, bool, u8, Vec2)> {
    (2usize..10).prop_flat_map(move |n| {
        (
            prop::collection::vec((coord(), coord(), coord()), n),
            prop::collection::vec(0.0f32..1e-3, if with_pw { n } else { 0 }),
            prop::collection::vec(
                (0.0f32..1.0, 0.0f32..1.0, 0.0f32..1.0),
                if with_color { n } else { 0 },
            ),
            0.0f32..1e-3,
            any::<bool>(),
            0u8..3,
            (0.0f32..1.0, 0.0f32..1.0),
        )
            .prop_map(move |(p, pw, c, w, g, o, uv)| {
                let _ = with_uv;
                (
                    p.into_iter().map(|(x, y, z)| Vec3::new(x, y, z)).collect(),
                    pw,
                    c.into_iter().map(|(r, g, b)| Vec3::new(r, g, b)).collect(),
                    w,
                    g,
                    o,
                    Vec2::new(uv.0, uv.1),
                )
            })
    })
}

fn groom_strategy() -> impl Strategy<Value = Groom> {
    (any::<bool>(), any::<bool>(), any::<bool>(), any::<bool>()).prop_flat_map(
        |(pw, color, uv, same_width)| {
            prop::collection::vec(strand_strategy(pw, color, uv), 0..12).prop_map(move |strands| {
                let mut b = GroomBuilder::new();
                for (p, w, c, width, guide, origin, root_uv) in &strands {
                    let attrs = StrandAttributes::default()
                        .with_width(if same_width { 8e-5 } else { *width })
                        .with_guide(*guide)
                        .with_origin(StrandOrigin::from_code(i64::from(*origin)).unwrap())
                        .with_root_uv(uv.then_some(*root_uv));
                    b.push_strand_full(p, attrs, pw.then_some(&w[..]), color.then_some(&c[..]));
                }
                b.build().unwrap()
            })
        },
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn hair_round_trips(g in groom_strategy()) {
        let h = decode(Format::Hair, &encode(Format::Hair, &g)).unwrap();
        assert_same(&g, &h, Keeps { widths: true, colors: true, strand_attrs: false });
    }

    #[test]
    fn usc_data_round_trips(g in groom_strategy()) {
        let h = decode(Format::UscData, &encode(Format::UscData, &g)).unwrap();
        assert_same(&g, &h, POSITIONS_ONLY);
    }

    #[test]
    fn ct2hair_bin_round_trips(g in groom_strategy()) {
        let h = decode(Format::Ct2HairBin, &encode(Format::Ct2HairBin, &g)).unwrap();
        assert_same(&g, &h, POSITIONS_ONLY);
    }

    #[test]
    fn ply_round_trips_binary_and_ascii(g in groom_strategy()) {
        for enc in [PlyEncoding::BinaryLittleEndian, PlyEncoding::Ascii] {
            let mut bytes = Vec::new();
            io::ply::write(&g, &mut bytes, enc).unwrap();
            let h = io::ply::read(&bytes).unwrap();
            assert_same(&g, &h, EVERYTHING);
        }
    }

    #[test]
    fn obj_round_trips(g in groom_strategy()) {
        let h = decode(Format::Obj, &encode(Format::Obj, &g)).unwrap();
        assert_same(&g, &h, POSITIONS_ONLY);
    }

    #[test]
    fn usda_round_trips(g in groom_strategy()) {
        let h = decode(Format::Usda, &encode(Format::Usda, &g)).unwrap();
        assert_same(&g, &h, EVERYTHING);
    }

    /// Every strict prefix of a file whose counts are declared up front (binary formats, PLY) or
    /// whose structure is closed at the end (USDA) is an error. OBJ has neither: a prefix can be a
    /// valid smaller file.
    #[test]
    fn truncated_files_are_errors(g in groom_strategy(), cut in 0.0f64..1.0) {
        prop_assume!(g.strand_count() > 0);
        for format in [Format::Hair, Format::UscData, Format::Ct2HairBin, Format::Ply, Format::Usda] {
            let bytes = encode(format, &g);
            // A text prefix that only drops trailing whitespace is still the whole file.
            let meaningful = bytes.iter().rposition(|b| !b.is_ascii_whitespace()).unwrap();
            let limit = if format == Format::Usda { meaningful } else { bytes.len() - 1 };
            let len = (((bytes.len() as f64) * cut) as usize).min(limit);
            let r = decode(format, &bytes[..len]);
            prop_assert!(r.is_err(), "{format:?} prefix {len}/{} parsed", bytes.len());
        }
    }

    /// Random bytes, with and without each format's signature, never panic.
    #[test]
    fn garbage_never_panics(mut bytes in prop::collection::vec(any::<u8>(), 0..600)) {
        for format in Format::ALL {
            let _ = decode(format, &bytes);
        }
        for prefix in [&b"HAIR"[..], b"hair", b"ply\nformat ascii 1.0\n", b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n", b"#usda 1.0\n"] {
            let mut b = prefix.to_vec();
            b.append(&mut bytes.clone());
            for format in Format::ALL {
                let _ = decode(format, &b);
            }
        }
        bytes.truncate(8);
    }

    /// Flipping bytes of a valid file gives a valid groom or a typed error, never a panic.
    #[test]
    fn mutated_files_never_panic(g in groom_strategy(), flips in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..8)) {
        for format in [Format::Hair, Format::UscData, Format::Ct2HairBin, Format::Ply, Format::Obj, Format::Usda] {
            let mut bytes = encode(format, &g);
            if bytes.is_empty() { continue; }
            for (i, v) in &flips {
                let i = i.index(bytes.len());
                bytes[i] = *v;
            }
            let _ = decode(format, &bytes);
        }
    }
}

fn small() -> Groom {
    Groom::from_polylines([
        vec![
            Vec3::ZERO,
            Vec3::new(0.0, -0.1, 0.0),
            Vec3::new(0.0, -0.2, 0.01),
        ],
        vec![Vec3::X, Vec3::new(1.0, -0.1, 0.0)],
    ])
    .unwrap()
}

#[test]
fn hair_header_layout_and_lowercase_signature() {
    let bytes = encode(Format::Hair, &small());
    assert_eq!(&bytes[0..4], b"HAIR");
    assert_eq!(u32::from_le_bytes(bytes[4..8].try_into().unwrap()), 2);
    assert_eq!(u32::from_le_bytes(bytes[8..12].try_into().unwrap()), 5);
    // segments + points bits; constant width: no thickness array.
    assert_eq!(u32::from_le_bytes(bytes[12..16].try_into().unwrap()), 0b11);
    assert_eq!(bytes.len(), 128 + 2 * 2 + 5 * 12);
    assert_eq!(u16::from_le_bytes(bytes[128..130].try_into().unwrap()), 2);
    assert_eq!(u16::from_le_bytes(bytes[130..132].try_into().unwrap()), 1);
    let mut lower = bytes.clone();
    lower[0..4].copy_from_slice(b"hair");
    assert_same(
        &small(),
        &decode(Format::Hair, &lower).unwrap(),
        POSITIONS_ONLY,
    );
}

#[test]
fn hair_without_segments_array_uses_default_segments() {
    // 2 strands × (2 segments + 1) points, no segments array, thickness 0.001.
    let mut b = Vec::new();
    b.extend_from_slice(b"HAIR");
    b.extend_from_slice(&2u32.to_le_bytes());
    b.extend_from_slice(&6u32.to_le_bytes());
    b.extend_from_slice(&io::hair::BIT_POINTS.to_le_bytes());
    b.extend_from_slice(&2u32.to_le_bytes());
    b.extend_from_slice(&0.001f32.to_le_bytes());
    b.extend_from_slice(&[0u8; 4 + 12 + 88]);
    for k in 0..6 {
        for c in [k as f32, 0.0, 0.0] {
            b.extend_from_slice(&c.to_le_bytes());
        }
    }
    let g = decode(Format::Hair, &b).unwrap();
    assert_eq!(g.offsets(), &[0, 3, 6]);
    assert_eq!(g.widths(), &[0.001, 0.001]);
    assert_eq!(g.strand(1).unwrap().root(), Vec3::new(3.0, 0.0, 0.0));
}

#[test]
fn oversized_counts_are_typed_errors() {
    // .hair: a header promising 2^32 − 1 strands.
    let mut h = encode(Format::Hair, &small());
    h[4..8].copy_from_slice(&u32::MAX.to_le_bytes());
    assert!(matches!(
        decode(Format::Hair, &h),
        Err(FormatError::BadCount { .. })
    ));
    // .hair: point count disagreeing with the segments.
    let mut h = encode(Format::Hair, &small());
    h[8..12].copy_from_slice(&6u32.to_le_bytes());
    assert!(matches!(
        decode(Format::Hair, &h),
        Err(FormatError::Inconsistent { .. })
    ));
    // .data / .bin: huge and negative strand counts, huge point counts.
    for format in [Format::UscData, Format::Ct2HairBin] {
        let mut d = encode(format, &small());
        d[0..4].copy_from_slice(&i32::MAX.to_le_bytes());
        assert!(matches!(
            decode(format, &d),
            Err(FormatError::BadCount { .. })
        ));
        d[0..4].copy_from_slice(&(-1i32).to_le_bytes());
        assert!(matches!(
            decode(format, &d),
            Err(FormatError::BadCount { .. })
        ));
        let mut d = encode(format, &small());
        d[4..8].copy_from_slice(&(1i32 << 30).to_le_bytes());
        assert!(matches!(
            decode(format, &d),
            Err(FormatError::BadCount { .. })
        ));
        // Trailing garbage.
        let mut d = encode(format, &small());
        d.push(0);
        assert!(matches!(
            decode(format, &d),
            Err(FormatError::TrailingBytes { .. })
        ));
    }
    // PLY: an element count far beyond the data.
    let mut p = Vec::new();
    io::ply::write(&small(), &mut p, PlyEncoding::BinaryLittleEndian).unwrap();
    let text =
        String::from_utf8_lossy(&p).replacen("element vertex 5", "element vertex 4000000000", 1);
    let bytes = text.as_bytes();
    assert!(matches!(
        io::ply::read(bytes),
        Err(FormatError::BadCount { .. }) | Err(FormatError::Truncated { .. })
    ));
}

#[test]
fn wrong_signatures_are_typed_errors() {
    assert!(matches!(
        decode(Format::Hair, b"HAIX\0\0\0\0"),
        Err(FormatError::BadSignature { .. })
    ));
    assert!(matches!(
        decode(Format::Ply, b"plx"),
        Err(FormatError::BadSignature { .. })
    ));
    assert!(matches!(
        decode(Format::Usda, b"#sdf 1.0"),
        Err(FormatError::BadSignature { .. })
    ));
    assert!(matches!(
        decode(Format::Hair, b"HAIR"),
        Err(FormatError::Truncated { .. })
    ));
    assert!(matches!(
        decode(Format::UscData, b"\x01\0"),
        Err(FormatError::Truncated { .. })
    ));
}

#[test]
fn nan_points_and_short_strands_are_invalid_grooms() {
    let mut d = encode(Format::UscData, &small());
    d[8..12].copy_from_slice(&f32::NAN.to_le_bytes());
    assert!(matches!(
        decode(Format::UscData, &d),
        Err(FormatError::InvalidGroom { .. })
    ));
    // A one-point strand: rejected by default, dropped and counted on request.
    let mut d = Vec::new();
    d.extend_from_slice(&2i32.to_le_bytes());
    d.extend_from_slice(&1i32.to_le_bytes());
    d.extend_from_slice(&[0u8; 12]);
    d.extend_from_slice(&2i32.to_le_bytes());
    d.extend_from_slice(&[0u8; 12]);
    d.extend_from_slice(&1.0f32.to_le_bytes());
    d.extend_from_slice(&[0u8; 8]);
    assert!(matches!(
        decode(Format::UscData, &d),
        Err(FormatError::InvalidGroom { .. })
    ));
    let o = io::usc::read_with(
        &d,
        &ReadOptions::default().with_short_strands(ShortStrands::Drop),
    )
    .unwrap();
    assert_eq!(o.dropped_short_strands, 1);
    assert_eq!(o.groom.strand_count(), 1);
    assert_eq!(o.groom.strand(0).unwrap().tip(), Vec3::X);
}

#[test]
fn obj_reads_negative_indices_and_joins_per_edge_lines() {
    let text = "# test\nv 0 0 0\nv 0 -1 0\nv 0 -2 0\nv 1 0 0\nv 1 -1 0\nl 1 2\nl 2 3\nl -2/1 -1\nvn 0 1 0\n";
    let g = decode(Format::Obj, text.as_bytes()).unwrap();
    assert_eq!(g.offsets(), &[0, 3, 5]);
    assert_eq!(g.strand(0).unwrap().tip(), Vec3::new(0.0, -2.0, 0.0));
    assert!(matches!(
        decode(Format::Obj, b"v 0 0 0\nl 1 2\n"),
        Err(FormatError::Parse { line: 2, .. })
    ));
}

#[test]
fn ply_from_other_tools_shuffled_edges_and_double_coords() {
    // Edges out of order and reversed, doubles, extra vertex property, comment.
    let text = "ply\nformat ascii 1.0\ncomment other tool\nelement vertex 5\nproperty double x\nproperty double y\nproperty double z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nelement edge 3\nproperty int vertex1\nproperty int vertex2\nend_header\n0 0 0 255 0 0\n0 -1 0 255 0 0\n0 -2 0 255 0 0\n5 0 0 0 0 255\n5 1 0 0 0 255\n2 1\n4 3\n0 1\n";
    let g = io::ply::read(text.as_bytes()).unwrap();
    assert_eq!(g.offsets(), &[0, 3, 5]);
    assert_eq!(g.strand(0).unwrap().points[2], Vec3::new(0.0, -2.0, 0.0));
    assert_eq!(g.point_colors().unwrap()[4], Vec3::new(0.0, 0.0, 1.0));
    // A branching vertex is refused.
    let branch = text
        .replace("element edge 3", "element edge 4")
        .replace("0 1\n", "0 1\n1 3\n");
    assert!(matches!(
        io::ply::read(branch.as_bytes()),
        Err(FormatError::Unsupported { .. })
    ));
}

#[test]
fn usda_metadata_units_and_z_up() {
    let text = r#"#usda 1.0
(
    metersPerUnit = 0.01
    upAxis = "Z"
)
def Xform "root" (
    kind = "component"
)
{
    def BasisCurves "c"
    {
        uniform token type = "linear"
        int[] curveVertexCounts = [2]
        point3f[] points = [(0, 0, 0), (0, 0, 100)]
        float[] widths = [1] (interpolation = "constant")
        custom string note = "ignored"
        rel material:binding = </M>
    }
}
"#;
    let g = decode(Format::Usda, text.as_bytes()).unwrap();
    assert_eq!(g.strand(0).unwrap().tip(), Vec3::new(0.0, 1.0, 0.0));
    assert!((g.widths()[0] - 0.01).abs() < 1e-9);
    let cubic = text.replace("\"linear\"", "\"cubic\"");
    assert!(matches!(
        decode(Format::Usda, cubic.as_bytes()),
        Err(FormatError::Unsupported { .. })
    ));
    let xf = text.replace(
        "custom string note = \"ignored\"",
        "uniform token[] xformOpOrder = [\"xformOp:translate\"]",
    );
    assert!(matches!(
        decode(Format::Usda, xf.as_bytes()),
        Err(FormatError::Unsupported { .. })
    ));
}

#[test]
fn usda_declares_metres_and_y_up() {
    let text = String::from_utf8(encode(Format::Usda, &small())).unwrap();
    assert!(text.starts_with("#usda 1.0\n"));
    assert!(text.contains("metersPerUnit = 1\n"));
    assert!(text.contains("upAxis = \"Y\""));
    assert!(text.contains("def BasisCurves"));
    assert!(text.contains("uniform token type = \"linear\""));
    assert!(text.contains("int[] curveVertexCounts = [3, 2]"));
    assert!(text.contains("interpolation = \"constant\""));
}

#[test]
fn files_on_disk_dispatch_by_extension() {
    let dir = tempfile::tempdir().unwrap();
    let g = small();
    // Alembic has its own round-trip tests; .glb is written only.
    for format in Format::ALL
        .into_iter()
        .filter(|f| !matches!(f, Format::Alembic | Format::Glb))
    {
        let path = dir
            .path()
            .join(format!("s.{}", format.extension().to_uppercase()));
        io::write_groom(&path, &g).unwrap();
        let h = io::read_groom(&path).unwrap();
        assert_same(&g, &h, POSITIONS_ONLY);
    }
    assert!(matches!(
        io::write_groom(dir.path().join("x.txt"), &g),
        Err(FormatError::UnknownExtension { .. })
    ));
    assert!(matches!(
        io::read_groom(dir.path().join("missing.hair")),
        Err(FormatError::File { .. })
    ));
    // Nothing but the outputs is left behind (no temporary files).
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 6);
}

#[test]
fn usda_deep_nesting_is_an_error_not_a_stack_overflow() {
    let mut text = String::from("#usda 1.0\n");
    for _ in 0..100_000 {
        text.push_str("def Xform \"x\" {\n");
    }
    assert!(matches!(
        decode(Format::Usda, text.as_bytes()),
        Err(FormatError::Parse { .. })
    ));
}
