//! The geometric ponytail/bun detector on the bundled MakeHuman hair proxies (cards on the hm08
//! bust): `ponytail01` has one constrained structure, `bob01`, `long01` and `short02` none.

use std::path::PathBuf;

use hair_mesh::io::read_mesh;
use hair_mesh::{MeshQuery, TriMesh, Validation};
use hair_semantics::SemanticsOptions;
use hair_semantics::fallback::{detect_constrained, fit_sphere};

fn fixture(rel: &str) -> TriMesh {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures")
        .join(rel);
    read_mesh(&p, Validation::Clean).expect("fixture").0
}

#[test]
fn detector_on_makehuman_proxies() {
    let bust = fixture("bust/bust.obj");
    let scalp = fixture("bust/scalp.obj");
    let (_, head_radius) = fit_sphere(scalp.positions()).expect("scalp sphere");
    assert!((0.07..0.13).contains(&head_radius), "{head_radius}");
    let head = MeshQuery::new(&bust);
    let o = SemanticsOptions::default();
    for (name, expect) in [
        ("ponytail01", 1),
        ("bob01", 0),
        ("long01", 0),
        ("short02", 0),
    ] {
        let hair = fixture(&format!("hair/{name}/hair.obj"));
        let flags = vec![false; hair.vertex_count()];
        let dets = detect_constrained(&hair, &flags, &head, head_radius, &o);
        for d in &dets {
            eprintln!(
                "{name}: {} verts, neck {:.3} m, rho {:.3}, len {:.3}, narrowing {:.2}, conf {:.2}",
                d.vertices.len(),
                d.neck_distance,
                d.neck_radius,
                d.length,
                d.narrowing,
                d.confidence
            );
        }
        let used = dets
            .iter()
            .filter(|d| d.confidence >= o.detector_min_confidence)
            .count();
        assert_eq!(
            used,
            expect,
            "{name}: {dets:?}",
            dets = dets
                .iter()
                .map(|d| (d.vertices.len(), d.confidence))
                .collect::<Vec<_>>()
        );
        if expect == 1 {
            // The tail hangs behind the head: its vertices are behind (−Z of) the bust's head.
            let d = &dets[0];
            let p = hair.positions();
            let behind = d
                .vertices
                .iter()
                .filter(|&&v| p[v as usize].z < -0.03)
                .count();
            assert!(
                behind * 10 >= d.vertices.len() * 9,
                "{behind}/{}",
                d.vertices.len()
            );
        }
    }
}

#[test]
fn partition_with_detector_fallback_on_proxies() {
    use hair_semantics::{ConstrainedFallback, DiagnosticCode, Region, SemanticsInput, partition};
    let bust = fixture("bust/bust.obj");
    let scalp = fixture("bust/scalp.obj");
    for (name, groups) in [("ponytail01", 1), ("bob01", 0)] {
        let hair = fixture(&format!("hair/{name}/hair.obj"));
        let flags = vec![false; hair.vertex_count()];
        let input = SemanticsInput {
            scalp_mesh: Some(&scalp),
            head: Some(&bust),
            constrained_fallback: ConstrainedFallback::Detect,
            ..SemanticsInput::default()
        };
        let out = partition(&hair, &flags, &input, &SemanticsOptions::default()).unwrap();
        assert_eq!(out.group_count, groups, "{name}");
        let constrained = out
            .regions
            .iter()
            .filter(|r| matches!(r, Region::Constrained { .. }))
            .count();
        assert_eq!(constrained > 0, groups > 0, "{name}");
        assert_eq!(
            out.diagnostics
                .iter()
                .any(|d| d.code == DiagnosticCode::Detection),
            groups > 0,
            "{name}: {:?}",
            out.diagnostics
        );
    }
}

/// A thick envelope Ω of card hair hides the ponytail's neck from the detector; running the
/// detector on the cards (`detector_mesh`) and transferring to Ω finds it, behind the head.
#[test]
fn detector_on_the_cards_transfers_to_their_envelope() {
    use hair_semantics::{ConstrainedFallback, Region, SemanticsInput, partition};
    let bust = fixture("bust/bust.obj");
    let scalp = fixture("bust/scalp.obj");
    let cards = fixture("hair/ponytail01/hair.obj");
    let vol = hair_align::envelope_minus_bust(
        &cards,
        0.010,
        &bust,
        &scalp,
        &hair_align::SubtractOptions::default().with_voxel(0.004),
    )
    .expect("envelope");
    let groups_with = |detector_mesh| {
        let input = SemanticsInput {
            scalp_mesh: Some(&scalp),
            head: Some(&bust),
            constrained_fallback: ConstrainedFallback::Detect,
            detector_mesh,
            ..SemanticsInput::default()
        };
        partition(&vol.mesh, &vol.scalp, &input, &SemanticsOptions::default()).unwrap()
    };
    let on_omega = groups_with(None);
    let on_cards = groups_with(Some(&cards));
    assert_eq!(on_omega.group_count, 0, "the envelope's neck is too wide");
    assert_eq!(on_cards.group_count, 1);
    let p = vol.mesh.positions();
    let tied: Vec<usize> = (0..p.len())
        .filter(|&v| matches!(on_cards.regions[v], Region::Constrained { .. }))
        .collect();
    assert!(tied.len() > 500, "{} constrained vertices", tied.len());
    let behind = tied.iter().filter(|&&v| p[v].z < -0.03).count();
    assert!(behind * 10 >= tied.len() * 9, "{behind}/{}", tied.len());
}
