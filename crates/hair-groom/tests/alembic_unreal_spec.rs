//! The `groom_*` attributes we write, checked against Epic's table.
//!
//! Source of the table below: Epic Games, "Alembic for Grooms Specification" (Unreal Engine
//! documentation, "using-alembic-for-grooms-in-unreal-engine", schema version 1.5): sections
//! "General Properties" (on the topmost `IXform` or `ICurves`), "Geometry Parameters", and "Width"
//! (curve widths may be constant, uniform or vertex scope; `groom_width` is the importer's name
//! for them, see also `HairAttributes.cpp`: `Vertex::Width`, `Strand::Width`, `Groom::Width`).

use glam::{Vec2, Vec3};
use hair_groom::alembic::core::{Pod, Property, read_archive};
use hair_groom::alembic::unreal::{self, GeomScope, Holder};
use hair_groom::alembic::{AbcOptions, CurvesSample, to_abc_bytes};

#[derive(Debug)]
struct SpecRow {
    name: &'static str,
    /// Allowed POD types.
    pods: &'static [Pod],
    /// Values per element.
    extent: u8,
    /// Allowed scopes.
    scopes: &'static [GeomScope],
    /// General properties live on the topmost node.
    general: bool,
}

use GeomScope::{Constant as C, Uniform as U, Vertex as V};

/// Epic's table, transcribed (type "int8/16/32" → three PODs, "float32/64\[2\]" → two PODs, extent 2).
const SPEC: &[SpecRow] = &[
    SpecRow {
        name: "groom_version_major",
        pods: &[Pod::I16],
        extent: 1,
        scopes: &[C],
        general: true,
    },
    SpecRow {
        name: "groom_version_minor",
        pods: &[Pod::I16],
        extent: 1,
        scopes: &[C],
        general: true,
    },
    SpecRow {
        name: "groom_tool",
        pods: &[Pod::String],
        extent: 1,
        scopes: &[C],
        general: true,
    },
    SpecRow {
        name: "groom_properties",
        pods: &[Pod::String],
        extent: 1,
        scopes: &[C],
        general: true,
    },
    SpecRow {
        name: "groom_guide",
        pods: &[Pod::I8, Pod::I16, Pod::I32],
        extent: 1,
        scopes: &[C, U],
        general: false,
    },
    SpecRow {
        name: "groom_group_id",
        pods: &[Pod::I32],
        extent: 1,
        scopes: &[C, U],
        general: false,
    },
    SpecRow {
        name: "groom_root_uv",
        pods: &[Pod::F32, Pod::F64],
        extent: 2,
        scopes: &[U],
        general: false,
    },
    SpecRow {
        name: "groom_id",
        pods: &[Pod::I32],
        extent: 1,
        scopes: &[U],
        general: false,
    },
    SpecRow {
        name: "groom_color",
        pods: &[Pod::F32, Pod::F64],
        extent: 3,
        scopes: &[V],
        general: false,
    },
    SpecRow {
        name: "groom_closest_guides",
        pods: &[Pod::I32],
        extent: 3,
        scopes: &[U],
        general: false,
    },
    SpecRow {
        name: "groom_guide_weights",
        pods: &[Pod::F32],
        extent: 3,
        scopes: &[U],
        general: false,
    },
    SpecRow {
        name: "groom_width",
        pods: &[Pod::F32],
        extent: 1,
        scopes: &[C, U, V],
        general: false,
    },
];

fn spec(name: &str) -> &'static SpecRow {
    SPEC.iter()
        .find(|r| r.name == name)
        .unwrap_or_else(|| panic!("{name} is not in Epic's groom specification"))
}

fn full_sample_bytes() -> Vec<u8> {
    let pts = [
        Vec3::ZERO,
        Vec3::Y,
        Vec3::X,
        Vec3::new(1.0, 1.0, 0.0),
        Vec3::Z,
        Vec3::ONE,
    ];
    let counts = [2u32, 2, 2];
    let w = [1e-4f32; 6];
    let col = [Vec3::splat(0.5); 6];
    let uv = [Vec2::ZERO, Vec2::X, Vec2::Y];
    let s = CurvesSample::new(&pts, &counts)
        .with_widths(&w)
        .with_colors(&col)
        .with_root_uvs(&uv)
        .with_guides(&[true, false, false])
        .with_group_ids(&[0, 0, 1])
        .with_closest_guides(&[[0, 0, 0]; 3])
        .with_guide_weights(&[[1.0, 0.0, 0.0]; 3]);
    to_abc_bytes(&s, &AbcOptions::default()).unwrap()
}

/// (property, holder) for every `groom_*` property in the file.
fn groom_properties(bytes: &[u8]) -> Vec<(Property, Holder)> {
    let a = read_archive(bytes).unwrap();
    let xform = &a.top.children[0];
    let curves = &xform.children[0];
    let mut out = Vec::new();
    let holders = [
        (
            xform
                .property(".xform")
                .and_then(|x| x.child(".arbGeomParams")),
            Holder::Xform,
        ),
        (
            curves
                .property(".geom")
                .and_then(|g| g.child(".arbGeomParams")),
            Holder::Curves,
        ),
    ];
    for (arb, holder) in holders {
        if let Some(Property::Compound { children, .. }) = arb {
            for c in children {
                assert!(
                    c.name().starts_with("groom_"),
                    "{} lacks the groom_ prefix",
                    c.name()
                );
                out.push((c.clone(), holder));
            }
        }
    }
    out
}

#[test]
fn written_attributes_follow_epics_table() {
    let props = groom_properties(&full_sample_bytes());
    assert_eq!(
        props.len(),
        11,
        "{:?}",
        props
            .iter()
            .map(|p| p.0.name().to_owned())
            .collect::<Vec<_>>()
    );
    for (p, holder) in &props {
        let row = spec(p.name());
        let Property::Array {
            pod,
            extent,
            meta,
            len,
            ..
        } = p
        else {
            panic!("{} must be a GeomParam array", p.name())
        };
        assert!(
            row.pods.contains(pod),
            "{}: {pod:?} not in {:?}",
            row.name,
            row.pods
        );
        assert_eq!(*extent, row.extent, "{}", row.name);
        let scope = GeomScope::from_token(meta.get("geoScope")).unwrap();
        assert!(
            row.scopes.contains(&scope),
            "{}: {scope:?} not in {:?}",
            row.name,
            row.scopes
        );
        assert_eq!(
            row.general,
            *holder == Holder::Xform,
            "{}: general properties go on the topmost node",
            row.name
        );
        // GeomParam metadata, as Alembic's OTypedGeomParam writes it.
        assert_eq!(meta.get("isGeomParam"), "true");
        assert_eq!(meta.get("podName"), pod.name());
        assert_eq!(meta.get("podExtent"), extent.to_string());
        assert_eq!(meta.get("arrayExtent"), "1");
        // Unreal reads vectors through IV2f/IV3f/IV3i GeomParams, which require interpretation=vector.
        assert_eq!(
            meta.get("interpretation"),
            if *extent > 1 { "vector" } else { "" },
            "{}",
            row.name
        );
        let expected_len = match scope {
            GeomScope::Constant => 1,
            GeomScope::Uniform => 3,
            _ => 6,
        };
        assert_eq!(*len, expected_len, "{}", row.name);
    }
}

#[test]
fn our_attribute_table_is_the_one_written_and_is_in_the_spec() {
    let props = groom_properties(&full_sample_bytes());
    for a in unreal::ALL {
        let row = spec(a.name);
        assert!(
            row.pods.contains(&a.pod) && row.extent == a.extent && row.scopes.contains(&a.scope),
            "{a:?}"
        );
        let (p, holder) = props
            .iter()
            .find(|(p, _)| p.name() == a.name)
            .unwrap_or_else(|| panic!("{} not written", a.name));
        assert_eq!(*holder, a.holder);
        let Property::Array { pod, extent, .. } = p else {
            panic!()
        };
        assert_eq!((*pod, *extent), (a.pod, a.extent));
    }
}

#[test]
fn version_is_1_5_and_tool_is_named() {
    let props = groom_properties(&full_sample_bytes());
    let get = |n: &str| {
        props
            .iter()
            .find(|(p, _)| p.name() == n)
            .map(|(p, _)| p.clone())
            .unwrap()
    };
    let Property::Array { bytes, .. } = get("groom_version_major") else {
        panic!()
    };
    assert_eq!(bytes, 1i16.to_le_bytes());
    let Property::Array { bytes, .. } = get("groom_version_minor") else {
        panic!()
    };
    assert_eq!(bytes, 5i16.to_le_bytes());
    let Property::Array { bytes, .. } = get("groom_tool") else {
        panic!()
    };
    assert!(
        bytes.starts_with(b"hairgen ") && bytes.ends_with(&[0]),
        "{:?}",
        String::from_utf8_lossy(&bytes)
    );
}

#[test]
fn curve_schema_properties_have_alembic_types() {
    let a = read_archive(&full_sample_bytes()).unwrap();
    let geom = a.top.children[0].children[0]
        .property(".geom")
        .unwrap()
        .clone();
    let Property::Compound { meta, .. } = &geom else {
        panic!()
    };
    assert_eq!(
        meta.serialize(),
        "schema=AbcGeom_Curve_v2;schemaBaseType=AbcGeom_GeomBase_v1"
    );
    let check = |name: &str, want_pod: Pod, want_extent: u8, scope: &str| {
        let Some(Property::Array {
            pod, extent, meta, ..
        }) = geom.child(name)
        else {
            panic!("{name} missing")
        };
        assert_eq!((*pod, *extent), (want_pod, want_extent), "{name}");
        assert_eq!(meta.get("geoScope"), scope, "{name}");
    };
    check("P", Pod::F32, 3, "vtx");
    check("nVertices", Pod::I32, 1, "");
    check("width", Pod::F32, 1, "vtx");
    check("uv", Pod::F32, 2, "uni");
}
