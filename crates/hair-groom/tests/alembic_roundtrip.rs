//! Alembic round trips (ours → ours), byte layout checks, and bad inputs.

use glam::{Vec2, Vec3};
use hair_groom::alembic::core::{Pod, Property, read_archive};
use hair_groom::alembic::hash::murmur3_x64_128;
use hair_groom::alembic::ogawa::{Child, OgawaReader};
use hair_groom::alembic::{
    AbcAttributes, AbcOptions, AlembicError, CurvesSample, OwnedCurves, groom_from_abc_bytes,
    groom_to_abc_bytes, read_abc, read_curves, to_abc_bytes, write_abc,
};
use hair_groom::{GroomBuilder, StrandAttributes, StrandOrigin};
use proptest::prelude::*;

/// Random curves with every optional attribute, as owned arrays.
fn arb_curves() -> impl Strategy<Value = OwnedCurves> {
    prop::collection::vec(1u32..8, 1..12)
        .prop_flat_map(|counts| {
            let p: usize = counts.iter().map(|&c| c as usize).sum();
            let c = counts.len();
            let v3 = || {
                (-2.0f32..2.0, -2.0f32..2.0, -2.0f32..2.0).prop_map(|(x, y, z)| Vec3::new(x, y, z))
            };
            (
                Just(counts),
                prop::collection::vec(v3(), p),
                prop::collection::vec(1e-6f32..1e-3, p),
                prop::collection::vec(
                    (0.0f32..1.0, 0.0f32..1.0).prop_map(|(u, v)| Vec2::new(u, v)),
                    c,
                ),
                prop::collection::vec(any::<bool>(), c),
                prop::collection::vec(0i32..4, c),
                prop::collection::vec(prop::array::uniform3(0i32..50), c),
                prop::collection::vec(prop::array::uniform3(0.0f32..1.0), c),
                prop::collection::vec(
                    (0.0f32..1.0, 0.0f32..1.0, 0.0f32..1.0)
                        .prop_map(|(r, g, b)| Vec3::new(r, g, b)),
                    p,
                ),
            )
        })
        .prop_map(
            |(counts, points, widths, uvs, guides, groups, cg, gw, colors)| {
                let mut c = OwnedCurves::default();
                c.strand_ids = Some((0..counts.len() as i32).map(|i| 1000 + i).collect());
                c.vertex_counts = counts;
                c.points = points;
                c.widths = Some(widths);
                c.root_uvs = Some(uvs);
                c.guides = Some(guides);
                c.group_ids = Some(groups);
                c.closest_guides = Some(cg);
                c.guide_weights = Some(gw);
                c.colors = Some(colors);
                c
            },
        )
}

fn close(a: f32, b: f32) -> bool {
    (a - b).abs() <= 1e-6 * a.abs().max(b.abs()).max(1e-3)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// Every array comes back: integers exactly, floats within the rounding of ×100 / ÷100.
    #[test]
    fn curves_round_trip_in_centimetres(c in arb_curves()) {
        let bytes = to_abc_bytes(&c.as_sample(), &AbcOptions::default()).unwrap();
        let r = read_curves(&bytes).unwrap();
        prop_assert_eq!(&r.vertex_counts, &c.vertex_counts);
        prop_assert_eq!(r.points.len(), c.points.len());
        for (a, b) in r.points.iter().zip(&c.points) {
            prop_assert!(close(a.x, b.x) && close(a.y, b.y) && close(a.z, b.z), "{a} vs {b}");
        }
        for (a, b) in r.widths.as_ref().unwrap().iter().zip(c.widths.as_ref().unwrap()) {
            prop_assert!(close(*a, *b), "{a} vs {b}");
        }
        prop_assert_eq!(&r.root_uvs, &c.root_uvs);
        prop_assert_eq!(&r.guides, &c.guides);
        prop_assert_eq!(&r.group_ids, &c.group_ids);
        prop_assert_eq!(&r.strand_ids, &c.strand_ids);
        prop_assert_eq!(&r.closest_guides, &c.closest_guides);
        prop_assert_eq!(&r.guide_weights, &c.guide_weights);
        prop_assert_eq!(&r.colors, &c.colors);
        prop_assert_eq!(r.groom_version, Some((1, 5)));
        prop_assert_eq!(r.units_per_metre, 100.0);
        prop_assert!(r.units_from_file);
    }

    /// In metres (units 1) positions and widths come back bit for bit.
    #[test]
    fn curves_round_trip_exact_in_metres(c in arb_curves()) {
        let opts = AbcOptions::default().with_units_per_metre(1.0);
        let bytes = to_abc_bytes(&c.as_sample(), &opts).unwrap();
        let r = read_curves(&bytes).unwrap();
        prop_assert_eq!(&r.points, &c.points);
        prop_assert_eq!(&r.widths, &c.widths);
        // Writing what was read gives the same file.
        prop_assert_eq!(to_abc_bytes(&r.as_sample(), &opts).unwrap(), bytes);
    }

    /// Any prefix of a valid file, and any single corrupted byte, is an error or a result — never a panic.
    #[test]
    fn damaged_files_do_not_panic(c in arb_curves(), cut in 0.0f64..1.0, flip in 0.0f64..1.0, byte in any::<u8>()) {
        let bytes = to_abc_bytes(&c.as_sample(), &AbcOptions::default()).unwrap();
        let n = ((bytes.len() - 1) as f64 * cut) as usize;
        prop_assert!(read_curves(&bytes[..n]).is_err());
        let mut bad = bytes.clone();
        let i = ((bad.len() - 1) as f64 * flip) as usize;
        bad[i] = byte;
        let _ = read_curves(&bad);
    }
}

#[test]
fn curves_only_has_no_groom_attributes_but_keeps_geometry() {
    let pts = [
        Vec3::ZERO,
        Vec3::Y,
        Vec3::X,
        Vec3::new(1.0, 1.0, 0.0),
        Vec3::Z,
    ];
    let counts = [2u32, 3];
    let w = [1e-4f32; 5];
    let s = CurvesSample::new(&pts, &counts)
        .with_widths(&w)
        .with_guides(&[true, false]);
    let opts = AbcOptions::default().with_attributes(AbcAttributes::CurvesOnly);
    let r = read_curves(&to_abc_bytes(&s, &opts).unwrap()).unwrap();
    assert_eq!(r.vertex_counts, vec![2, 3]);
    assert_eq!(r.guides, None);
    assert_eq!(r.groom_version, None);
    // widths come from the schema's `width` GeomParam.
    assert!(r.widths.unwrap().iter().all(|&x| close(x, 1e-4)));
}

#[test]
fn same_input_same_bytes() {
    let pts = [Vec3::ZERO, Vec3::Y];
    let a = to_abc_bytes(&CurvesSample::new(&pts, &[2]), &AbcOptions::default()).unwrap();
    let b = to_abc_bytes(&CurvesSample::new(&pts, &[2]), &AbcOptions::default()).unwrap();
    assert_eq!(a, b);
}

#[test]
fn byte_layout_matches_the_reference_library() {
    let pts = [
        Vec3::new(0.0, 1.6, 0.0),
        Vec3::new(0.0, 1.5, 0.01),
        Vec3::new(0.1, 1.6, 0.0),
        Vec3::new(0.1, 1.5, 0.0),
    ];
    let bytes = to_abc_bytes(&CurvesSample::new(&pts, &[2, 2]), &AbcOptions::default()).unwrap();
    // Ogawa header: magic, frozen, version 1, root offset.
    assert_eq!(&bytes[0..8], b"Ogawa\xff\x00\x01");
    let o = OgawaReader::new(&bytes).unwrap();
    let root = o.root().unwrap();
    assert_eq!(root.len(), 6);
    let Child::Data(v) = root[0] else {
        panic!("version must be data")
    };
    assert_eq!(o.data(v).unwrap(), 0i32.to_le_bytes());
    let Child::Data(lib) = root[1] else {
        panic!("library version must be data")
    };
    assert_eq!(o.data(lib).unwrap(), 10812i32.to_le_bytes());
    let Child::Data(ts) = root[4] else {
        panic!("time samplings must be data")
    };
    // max samples 1, time per cycle 1.0, 1 stored time, 0.0
    let mut expect = 1u32.to_le_bytes().to_vec();
    expect.extend_from_slice(&1.0f64.to_le_bytes());
    expect.extend_from_slice(&1u32.to_le_bytes());
    expect.extend_from_slice(&0.0f64.to_le_bytes());
    assert_eq!(o.data(ts).unwrap(), &expect[..]);

    let a = read_archive(&bytes).unwrap();
    assert_eq!(a.meta.get("hairgen_units_per_metre"), "100");
    let xform = &a.top.children[0];
    assert_eq!(xform.name, "groom");
    assert_eq!(
        xform.meta.serialize(),
        "schema=AbcGeom_Xform_v3;schemaObjTitle=AbcGeom_Xform_v3:.xform"
    );
    let curves = &xform.children[0];
    assert_eq!(
        curves.meta.serialize(),
        "schema=AbcGeom_Curve_v2;schemaBaseType=AbcGeom_GeomBase_v1;schemaObjTitle=AbcGeom_Curve_v2:.geom"
    );
    let geom = curves.property(".geom").unwrap();
    let Some(Property::Array {
        pod: Pod::F32,
        extent: 3,
        bytes: p,
        len: 4,
        meta,
        ..
    }) = geom.child("P")
    else {
        panic!("P must be a float32[3] array of 4 points")
    };
    assert_eq!(meta.serialize(), "geoScope=vtx;interpretation=point");
    // centimetres: 1.6 m -> 160
    assert_eq!(f32::from_le_bytes(p[4..8].try_into().unwrap()), 160.0);
    let Some(Property::Scalar {
        pod: Pod::U8,
        extent: 4,
        bytes: bt,
        ..
    }) = geom.child("curveBasisAndType")
    else {
        panic!("curveBasisAndType must be a uint8[4] scalar")
    };
    assert_eq!(bt, &[1, 0, 0, 0]); // linear, non-periodic, no basis
    let Some(Property::Scalar {
        pod: Pod::F64,
        extent: 6,
        bytes: bb,
        ..
    }) = geom.child(".selfBnds")
    else {
        panic!(".selfBnds must be a box3d")
    };
    let bounds: Vec<f64> = bb
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
        .collect();
    let want = [0.0, 150.0, 0.0, 10.0, 160.0, 1.0];
    for (b, w) in bounds.iter().zip(want) {
        assert!((b - w).abs() < 1e-4, "{bounds:?}");
    }

    // Each stored sample starts with the MurmurHash3 digest of its bytes.
    let Child::Group(top) = root[2] else { panic!() };
    let g = o.group(top).unwrap();
    let Child::Group(xg) = g[1] else { panic!() };
    let xk = o.group(xg).unwrap();
    let Child::Group(cg) = xk[1] else { panic!() };
    let ck = o.group(cg).unwrap();
    let Child::Group(props) = ck[0] else { panic!() };
    let Child::Group(geom_g) = o.group(props).unwrap()[0] else {
        panic!()
    };
    let Child::Group(p_g) = o.group(geom_g).unwrap()[0] else {
        panic!()
    };
    let Child::Data(p_d) = o.group(p_g).unwrap()[0] else {
        panic!()
    };
    let block = o.data(p_d).unwrap();
    let digest = murmur3_x64_128(&block[16..]);
    assert_eq!(&block[..8], digest[0].to_le_bytes());
    assert_eq!(&block[8..16], digest[1].to_le_bytes());
}

#[test]
fn groom_round_trip_through_a_file() {
    let mut b = GroomBuilder::new();
    b.push_strand(
        &[
            Vec3::new(0.0, 1.6, 0.1),
            Vec3::new(0.0, 1.5, 0.12),
            Vec3::new(0.01, 1.4, 0.13),
        ],
        StrandAttributes::default()
            .with_width(70e-6)
            .with_guide(true)
            .with_root_uv(Some(Vec2::new(0.25, 0.5))),
    );
    b.push_strand(
        &[Vec3::new(0.05, 1.62, 0.05), Vec3::new(0.06, 1.52, 0.07)],
        StrandAttributes::default()
            .with_width(90e-6)
            .with_origin(StrandOrigin::GapFilled)
            .with_root_uv(Some(Vec2::new(0.75, 0.5))),
    );
    let g = b.build().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("g.abc");
    write_abc(&path, &g, &AbcOptions::default()).unwrap();
    let back = read_abc(&path).unwrap();
    assert_eq!(back.strand_count(), 2);
    assert_eq!(back.offsets(), g.offsets());
    assert_eq!(back.guides(), &[true, false]);
    assert_eq!(
        back.origins(),
        &[StrandOrigin::RootTraced, StrandOrigin::GapFilled]
    );
    assert_eq!(back.root_uvs(), g.root_uvs());
    for (a, e) in back.widths().iter().zip(g.widths()) {
        assert!(close(*a, *e), "{a} vs {e}");
    }
    for (a, e) in back.points().iter().zip(g.points()) {
        assert!((*a - *e).length() < 1e-6, "{a} vs {e}");
    }
    // bytes API agrees with the file API
    let bytes = groom_to_abc_bytes(&g, &AbcOptions::default()).unwrap();
    assert_eq!(std::fs::read(&path).unwrap(), bytes);
    assert_eq!(groom_from_abc_bytes(&bytes).unwrap(), back);
}

#[test]
fn bad_inputs_are_reported_with_what_to_fix() {
    let pts = [Vec3::ZERO, Vec3::Y, Vec3::X];
    let e = to_abc_bytes(&CurvesSample::new(&pts, &[2]), &AbcOptions::default()).unwrap_err();
    assert!(
        matches!(
            e,
            AlembicError::LengthMismatch {
                field: "points",
                expected: 2,
                found: 3,
                ..
            }
        ),
        "{e}"
    );
    let e = to_abc_bytes(&CurvesSample::new(&pts, &[3, 0]), &AbcOptions::default()).unwrap_err();
    assert!(
        matches!(e, AlembicError::BadVertexCount { curve: 1, count: 0 }),
        "{e}"
    );
    let nan = [Vec3::ZERO, Vec3::new(f32::NAN, 0.0, 0.0)];
    let e = to_abc_bytes(&CurvesSample::new(&nan, &[2]), &AbcOptions::default()).unwrap_err();
    assert!(
        matches!(
            e,
            AlembicError::NonFinite {
                field: "points",
                index: 1
            }
        ),
        "{e}"
    );
    let e = to_abc_bytes(
        &CurvesSample::new(&pts, &[3]).with_widths(&[1.0]),
        &AbcOptions::default(),
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            AlembicError::LengthMismatch {
                field: "widths",
                expected: 3,
                found: 1,
                ..
            }
        ),
        "{e}"
    );
    let e = to_abc_bytes(
        &CurvesSample::new(&pts, &[3]),
        &AbcOptions::default().with_units_per_metre(0.0),
    )
    .unwrap_err();
    assert!(matches!(e, AlembicError::BadUnits { .. }), "{e}");
    let e = to_abc_bytes(
        &CurvesSample::new(&pts, &[3]),
        &AbcOptions::default().with_curves_name("a/b"),
    )
    .unwrap_err();
    assert!(matches!(e, AlembicError::InvalidName { .. }), "{e}");
    assert!(matches!(
        read_curves(b"not an alembic file").unwrap_err(),
        AlembicError::NotOgawa { .. }
    ));
    assert!(matches!(
        read_curves(&[]).unwrap_err(),
        AlembicError::NotOgawa { .. }
    ));
}

#[test]
fn a_file_without_curves_says_so() {
    use hair_groom::alembic::core::{MetaData, Object, write_archive};
    let obj = Object {
        name: "empty".into(),
        meta: MetaData::new(),
        properties: vec![],
        children: vec![],
    };
    let bytes = write_archive(&[obj], &MetaData::new()).unwrap();
    assert!(matches!(
        read_curves(&bytes).unwrap_err(),
        AlembicError::NoCurves
    ));
}

/// Properties holding the same values (the curves' `width` and Unreal's `groom_width`, `uv` and
/// `groom_root_uv`) share one data block: the file holds each point's width once, and both
/// properties read back.
#[test]
fn equal_arrays_are_stored_once() {
    let n = 2000;
    let pts: Vec<Vec3> = (0..n)
        .map(|i| Vec3::new(0.001 * (i % 100) as f32, 1.6 - 0.0001 * i as f32, 0.1))
        .collect();
    let widths: Vec<f32> = (0..n).map(|i| 80e-6 - 2e-8 * i as f32).collect();
    let uvs = vec![Vec2::new(0.5, 0.75); 10];
    let counts = vec![200u32; 10];
    let sample = CurvesSample::new(&pts, &counts)
        .with_widths(&widths)
        .with_root_uvs(&uvs);
    let bytes = to_abc_bytes(&sample, &AbcOptions::default()).unwrap();
    // P (12 B) and one width (4 B) per point, plus headers well under 8 KB.
    let payload = n * (12 + 4);
    assert!(
        bytes.len() < payload + 8 * 1024,
        "{} bytes for a {payload}-byte payload",
        bytes.len()
    );
    let back = read_curves(&bytes).unwrap();
    let w = back.widths.expect("widths read back");
    assert_eq!(w.len(), n);
    for (a, e) in w.iter().zip(&widths) {
        assert!(close(*a, *e), "{a} vs {e}");
    }
    assert_eq!(back.root_uvs.as_deref(), Some(&uvs[..]));
    // Both width properties are there and point at the same bytes.
    let archive = read_archive(&bytes).unwrap();
    let text = format!("{archive:?}");
    assert!(text.contains("groom_width") && text.contains("\"width\""));
}
