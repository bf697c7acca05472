//! End-to-end tests of `partition` on a procedural two-shell hair mesh seen by hair-render,
//! with synthetic overlays drawn at known pixels (shifted by one pixel and colour-jittered
//! like an image model's output).

use glam::Vec3;
use hair_mesh::primitives::icosphere;
use hair_mesh::{TriMesh, Validation};
use hair_render::procedural::unit_hash;
use hair_render::{GBuffer, RasterOptions, View, ViewOptions, rasterize, standard_views};
use hair_semantics::parting::polyline_hausdorff;
use hair_semantics::{
    ConstrainedFallback, DiagnosticCode, PartingHint, Region, SemanticsInput, SemanticsOptions,
    ViewInput, partition,
};
use image::{Rgb, RgbImage};

const R_OUT: f32 = 0.12;
const R_IN: f32 = 0.10;

/// Ω between two spheres: outer (outward) and inner = scalp (reversed). Returns mesh and flags.
fn shell() -> (TriMesh, Vec<bool>) {
    let outer = icosphere(R_OUT, 4);
    let inner = icosphere(R_IN, 4);
    let mut p = outer.positions().to_vec();
    let off = p.len() as u32;
    let mut t = outer.triangles().to_vec();
    p.extend_from_slice(inner.positions());
    t.extend(
        inner
            .triangles()
            .iter()
            .map(|&[a, b, c]| [a + off, c + off, b + off]),
    );
    let n = p.len();
    let (m, _) = TriMesh::new(p, t, Validation::Strict).expect("valid shell");
    let flags = (0..n).map(|v| v >= off as usize).collect();
    (m, flags)
}

fn gt_constrained(p: Vec3) -> bool {
    p.z < -0.05 && p.y < 0.02
}

fn gt_parting(p: Vec3) -> bool {
    p.x.abs() < 0.003 && p.y > 0.03 && p.z > -0.02
}

fn views() -> Vec<View> {
    let b = Vec3::splat(R_OUT);
    standard_views(-b, b, &ViewOptions::default().with_size(256)).expect("views")
}

/// Grey render with jitter; pixels whose surface point (one pixel to the left) satisfies `label`
/// are painted `colour` (anti-aliased fringe = half blend).
fn overlay(
    mesh: &TriMesh,
    g: &GBuffer,
    label: impl Fn(Vec3) -> bool,
    colour: [u8; 3],
    seed: u64,
) -> RgbImage {
    let (w, h) = (g.width, g.height);
    RgbImage::from_fn(w, h, |x, y| {
        let i = g.index(x, y);
        let jitter = |k: u64| ((unit_hash(seed, 3 * i as u64 + k) - 0.5) * 30.0) as i32;
        let base = if g.is_covered(i) { 150 } else { 20 };
        let src = if x > 0 { g.index(x - 1, y) } else { i };
        let on = g.surface_point(mesh, src).is_some_and(&label);
        let c: [i32; 3] = if on { colour.map(i32::from) } else { [base; 3] };
        Rgb([0, 1, 2].map(|k| (c[k] + jitter(k as u64)).clamp(0, 255) as u8))
    })
}

struct Scene {
    mesh: TriMesh,
    scalp: Vec<bool>,
    views: Vec<View>,
    gbuffers: Vec<GBuffer>,
}

fn scene() -> Scene {
    let (mesh, scalp) = shell();
    let views = views();
    let gbuffers = views
        .iter()
        .map(|v| rasterize(&mesh, &v.camera, &RasterOptions::default()).expect("raster"))
        .collect();
    Scene {
        mesh,
        scalp,
        views,
        gbuffers,
    }
}

#[test]
fn overlays_project_to_labels_parting_and_barrier() {
    let s = scene();
    let parting: Vec<RgbImage> = s
        .gbuffers
        .iter()
        .enumerate()
        .map(|(k, g)| overlay(&s.mesh, g, gt_parting, [255, 0, 0], k as u64))
        .collect();
    let constrained: Vec<RgbImage> = s
        .gbuffers
        .iter()
        .enumerate()
        .map(|(k, g)| overlay(&s.mesh, g, gt_constrained, [0, 0, 255], 100 + k as u64))
        .collect();
    let input = SemanticsInput {
        views: (0..s.views.len())
            .map(|k| ViewInput {
                view: &s.views[k],
                gbuffer: Some(&s.gbuffers[k]),
                parting: Some(&parting[k]),
                constrained: Some(&constrained[k]),
            })
            .collect(),
        ..SemanticsInput::default()
    };
    let out =
        partition(&s.mesh, &s.scalp, &input, &SemanticsOptions::default()).expect("partition");
    let p = s.mesh.positions();
    // Constrained label accuracy on the outer shell.
    let outer: Vec<usize> = (0..p.len()).filter(|&v| !s.scalp[v]).collect();
    let correct = outer
        .iter()
        .filter(|&&v| matches!(out.regions[v], Region::Constrained { .. }) == gt_constrained(p[v]))
        .count();
    let acc = correct as f32 / outer.len() as f32;
    eprintln!("constrained accuracy {acc}");
    assert!(acc >= 0.97, "constrained accuracy {acc}");
    assert_eq!(out.group_count, 1);
    assert!(
        s.scalp
            .iter()
            .zip(&out.regions)
            .all(|(&f, r)| f == (*r == Region::Scalp))
    );
    // The rest of the outer shell gathers into the one tie (no barrier closes it off).
    assert!(outer.iter().all(|&v| matches!(
        out.regions[v],
        Region::Constrained { group: 0 } | Region::Gathering { group: 0 }
    )));
    assert_eq!(out.interfaces.len(), 1);
    assert!(out.interfaces[0].1.len() > 10);
    for &v in &out.interfaces[0].1 {
        assert!((p[v as usize].z + 0.05).abs() < 0.02 || (p[v as usize].y - 0.02).abs() < 0.02);
    }
    // One parting, on the scalp, within 1 cm of the ground-truth arc.
    assert_eq!(out.partings.len(), 1, "{:?}", out.diagnostics);
    let gt: Vec<Vec3> = (0..=200)
        .map(|k| {
            let a = (14.5f32 + (99.6 - 14.5) * k as f32 / 200.0).to_radians();
            Vec3::new(0.0, a.sin(), a.cos()) * R_IN
        })
        .collect();
    let h = polyline_hausdorff(&out.partings[0].scalp, &gt);
    eprintln!(
        "parting Hausdorff {h} m, {} points, diagnostics {:?}",
        out.partings[0].scalp.len(),
        out.diagnostics
    );
    assert!(h < 0.01, "parting Hausdorff {h} m");
    for q in &out.partings[0].scalp {
        assert!((q.length() - R_IN).abs() < 0.002, "{q}");
    }
    // Barrier: cut across the parting between the shells, not elsewhere.
    assert!(
        out.barriers
            .crosses(Vec3::new(-0.01, 0.105, 0.04), Vec3::new(0.01, 0.105, 0.04))
    );
    assert!(
        !out.barriers
            .crosses(Vec3::new(0.02, 0.105, 0.04), Vec3::new(0.04, 0.105, 0.04))
    );
    assert!(!out.barriers.crosses(
        Vec3::new(-0.01, -0.105, 0.04),
        Vec3::new(0.01, -0.105, 0.04)
    ));
    // Parting vertices: near the plane x = 0 on top, none far from it.
    let flagged: Vec<usize> = (0..p.len()).filter(|&v| out.parting_vertices[v]).collect();
    assert!(flagged.len() > 10);
    assert!(
        flagged
            .iter()
            .all(|&v| p[v].x.abs() < 0.012 && p[v].y > 0.0)
    );
}

#[test]
fn garbage_overlays_give_diagnostics_or_errors() {
    let s = scene();
    let all_red = RgbImage::from_pixel(256, 256, Rgb([255, 0, 0]));
    let all_blue = RgbImage::from_pixel(256, 256, Rgb([0, 0, 255]));
    let black = RgbImage::new(256, 256);
    let input = SemanticsInput {
        views: vec![
            ViewInput {
                view: &s.views[0],
                gbuffer: Some(&s.gbuffers[0]),
                parting: Some(&all_red),
                constrained: Some(&all_blue),
            },
            ViewInput {
                view: &s.views[1],
                gbuffer: Some(&s.gbuffers[1]),
                parting: Some(&black),
                constrained: Some(&black),
            },
            // No G-buffer given: rasterized here.
            ViewInput {
                view: &s.views[2],
                gbuffer: None,
                parting: Some(&all_blue),
                constrained: Some(&all_red),
            },
        ],
        ..SemanticsInput::default()
    };
    let out = partition(&s.mesh, &s.scalp, &input, &SemanticsOptions::default())
        .expect("garbage is not an error");
    assert!(out.partings.is_empty());
    assert_eq!(out.group_count, 0);
    assert!(
        out.regions
            .iter()
            .zip(&s.scalp)
            .all(|(r, &f)| *r == if f { Region::Scalp } else { Region::Loose })
    );
    for (k, view) in s.views.iter().take(3).enumerate() {
        let dropped: Vec<_> = out
            .diagnostics
            .iter()
            .filter(|d| d.view.as_deref() == Some(view.name.as_str()))
            .map(|d| d.code)
            .collect();
        assert!(
            dropped.contains(&DiagnosticCode::PartingDropped),
            "view {k}: {dropped:?}"
        );
        assert!(
            dropped.contains(&DiagnosticCode::ConstrainedDropped),
            "view {k}: {dropped:?}"
        );
    }
    // Wrong size: an error naming the view.
    let small = RgbImage::new(128, 128);
    let input = SemanticsInput {
        views: vec![ViewInput {
            view: &s.views[3],
            gbuffer: Some(&s.gbuffers[3]),
            parting: Some(&small),
            constrained: None,
        }],
        ..SemanticsInput::default()
    };
    let e = partition(&s.mesh, &s.scalp, &input, &SemanticsOptions::default()).unwrap_err();
    assert!(e.to_string().contains(&s.views[3].name), "{e}");
    // Wrong scalp flag length.
    assert!(
        partition(
            &s.mesh,
            &s.scalp[1..],
            &SemanticsInput::default(),
            &SemanticsOptions::default()
        )
        .is_err()
    );
}

#[test]
fn hint_partings_centre_left_right_and_polyline() {
    let s = scene();
    let o = SemanticsOptions::default();
    let run = |hint: PartingHint| {
        let input = SemanticsInput {
            parting_hint: Some(hint),
            ..SemanticsInput::default()
        };
        partition(&s.mesh, &s.scalp, &input, &o).expect("partition")
    };
    let side = R_IN * o.hint_side_angle_deg.to_radians().sin();
    for (hint, x) in [
        (PartingHint::Centre, 0.0),
        (PartingHint::Left, side),
        (PartingHint::Right, -side),
    ] {
        let out = run(hint.clone());
        assert_eq!(out.partings.len(), 1, "{hint:?}");
        let pt = &out.partings[0];
        for (sc, ou) in pt.scalp.iter().zip(&pt.outer) {
            assert!((sc.x - x).abs() < 0.003, "{hint:?} {sc}");
            assert!((sc.length() - R_IN).abs() < 0.002, "{sc}");
            assert!((ou.length() - R_OUT).abs() < 0.003, "outer {ou}");
        }
        assert!(pt.length() > 0.1, "{}", pt.length());
    }
    assert!(run(PartingHint::None).partings.is_empty());
    let poly =
        PartingHint::from_polyline_json(r#"{"points": [[0.05, 0.2, 0.0], [0.0, 0.2, -0.05]]}"#)
            .unwrap();
    let out = run(poly);
    assert_eq!(out.partings.len(), 1);
    assert!(
        out.partings[0]
            .scalp
            .iter()
            .all(|q| (q.length() - R_IN).abs() < 0.002 && q.y > 0.05)
    );
    assert!(PartingHint::from_polyline_json("[[0,0,0]]").is_err());
    assert!(PartingHint::from_polyline_json("{\"pts\": 3}").is_err());
    assert_eq!(PartingHint::from_name("Center"), Some(PartingHint::Centre));
    // Detector on the plain shell finds nothing (no structure far from the head).
    let input = SemanticsInput {
        constrained_fallback: ConstrainedFallback::Detect,
        ..SemanticsInput::default()
    };
    let out = partition(&s.mesh, &s.scalp, &input, &o).unwrap();
    assert_eq!(out.group_count, 0);
}
