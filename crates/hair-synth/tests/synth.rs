//! Behaviour of the ground-truth generator: determinism, roots on the scalp, no penetration,
//! labels, and the `full.glb` / views inputs.

use std::collections::HashMap;
use std::sync::OnceLock;

use hair_mesh::{MeshQuery, Validation};
use hair_synth::{
    Bust, Region, Style, SynthError, SynthOptions, generate, generate_with_bust, write_case,
};

fn bust() -> &'static Bust {
    static B: OnceLock<Bust> = OnceLock::new();
    B.get_or_init(|| {
        let o = SynthOptions::default();
        Bust::load(&o.bust_dir, o.collision_voxel).expect("bundled bust loads")
    })
}

fn groom_opts(strands: usize) -> SynthOptions {
    SynthOptions::default()
        .with_strands(strands)
        .with_step(0.008)
        .with_build_inputs(false)
}

fn hair_bytes(case: &hair_synth::SynthCase) -> Vec<u8> {
    let mut v = Vec::new();
    hair_groom::io::write_groom_to(hair_groom::Format::Hair, &case.groom, &mut v).expect("writes");
    v
}

#[test]
fn same_seed_same_bytes_other_seed_differs() {
    let o = groom_opts(200).with_seed(11);
    let a = generate_with_bust(Style::Ponytail, bust(), &o).unwrap();
    let b = generate_with_bust(Style::Ponytail, bust(), &o).unwrap();
    assert_eq!(hair_bytes(&a), hair_bytes(&b));
    assert_eq!(a.regions, b.regions);
    let c = generate_with_bust(Style::Ponytail, bust(), &o.clone().with_seed(12)).unwrap();
    assert_ne!(hair_bytes(&a), hair_bytes(&c));
}

#[test]
fn every_style_has_requested_strands_roots_on_scalp_and_labels() {
    for style in Style::EVERY {
        let case = generate_with_bust(style, bust(), &groom_opts(120)).unwrap();
        assert_eq!(case.groom.strand_count(), 120, "{style:?}");
        assert_eq!(case.regions.len(), case.groom.point_count());
        for w in case.groom.offsets().windows(2) {
            assert!(
                w[1] - w[0] >= 3,
                "{style:?}: strand with {} points",
                w[1] - w[0]
            );
            let root = case.groom.points()[w[0]];
            let d = bust().scalp_query.closest_point(root).distance;
            assert!(
                d < 0.0005,
                "{style:?}: root {root:?} is {d} m from the scalp"
            );
        }
        let constrained = case
            .regions
            .iter()
            .filter(|&&r| r == Region::Constrained)
            .count();
        match style {
            Style::Ponytail | Style::Bun => {
                // Every strand is tied.
                assert!(case.tie_index.iter().all(|t| t.is_some()), "{style:?}");
                assert!(
                    constrained * 4 > case.regions.len(),
                    "{style:?}: {constrained}"
                );
            }
            Style::HalfUp => {
                let tied = case.tie_index.iter().filter(|t| t.is_some()).count();
                assert!(tied > 10 && tied < 110, "{style:?}: {tied} tied");
            }
            _ => assert_eq!(constrained, 0, "{style:?}"),
        }
        match style {
            Style::Bob | Style::LongStraight | Style::Wavy | Style::Curly | Style::FaceLocks => {
                let p = case.parting.as_ref().expect("parted style has a parting");
                assert!(p.len() >= 20, "{style:?}: {} parting points", p.len());
                let xp = case.params.parting_x.unwrap();
                for q in p {
                    assert!((q.x - xp).abs() < 1e-4);
                    assert!(bust().scalp_query.closest_point(*q).distance < 1e-4);
                }
            }
            _ => assert!(case.parting.is_none(), "{style:?}"),
        }
        // Tangents are unit and follow the polyline.
        let t = case.tangents();
        assert_eq!(t.len(), case.groom.point_count());
        assert!(t.iter().all(|v| (v.length() - 1.0).abs() < 1e-3));
    }
}

#[test]
fn style_lists_partition_every_style_and_names_round_trip() {
    assert_eq!(Style::EVERY[..Style::ALL.len()], Style::ALL);
    assert_eq!(Style::EVERY[Style::ALL.len()..], Style::EXTRA);
    for (i, s) in Style::EVERY.into_iter().enumerate() {
        assert_eq!(Style::from_name(s.name()), Some(s));
        assert!(Style::EVERY[..i].iter().all(|t| t.name() != s.name()));
    }
}

#[test]
fn no_strand_point_inside_the_bust() {
    for style in [
        Style::Ponytail,
        Style::Bob,
        Style::LongStraight,
        Style::Curly,
        Style::Spiky,
        Style::Coily,
        Style::FaceLocks,
    ] {
        let case = generate_with_bust(style, bust(), &groom_opts(80)).unwrap();
        let inside = bust().query.are_inside(case.groom.points());
        let n = inside.iter().filter(|&&b| b).count();
        assert_eq!(n, 0, "{style:?}: {n} points inside the bust");
    }
}

#[test]
fn styles_differ_in_shape() {
    let len = |s: Style| {
        let c = generate_with_bust(s, bust(), &groom_opts(100)).unwrap();
        let pts = c.groom.points();
        let min_y = pts.iter().map(|p| p.y).fold(f32::INFINITY, f32::min);
        (c.groom.point_count(), min_y)
    };
    let (crop_pts, crop_y) = len(Style::ShortCrop);
    let (bob_pts, bob_y) = len(Style::Bob);
    let (long_pts, long_y) = len(Style::LongStraight);
    assert!(crop_pts < bob_pts && bob_pts < long_pts);
    assert!(
        crop_y > bob_y && bob_y > long_y,
        "{crop_y} {bob_y} {long_y}"
    );
    // Bob ends near the chin, long hair below the shoulders.
    assert!((bob_y - bust().chin.y).abs() < 0.04, "bob min y {bob_y}");
    assert!(long_y < 0.5);
}

#[test]
fn invalid_options_are_typed_errors() {
    let e = generate(Style::Bob, &SynthOptions::default().with_strands(0)).unwrap_err();
    assert!(
        matches!(
            e,
            SynthError::InvalidOption {
                name: "strands",
                ..
            }
        ),
        "{e}"
    );
    let e = generate(Style::Bob, &SynthOptions::default().with_step(f32::NAN)).unwrap_err();
    assert!(
        matches!(e, SynthError::InvalidOption { name: "step", .. }),
        "{e}"
    );
    let e = generate(
        Style::Bob,
        &groom_opts(10).with_bust_dir("/nonexistent/bust"),
    )
    .unwrap_err();
    assert!(matches!(e, SynthError::Bust { .. }), "{e}");
    assert_eq!(Style::from_name("half_up"), Some(Style::HalfUp));
    assert_eq!(Style::from_name("face_locks"), Some(Style::FaceLocks));
    assert_eq!(Style::from_name("mohawk"), None);
}

#[test]
fn full_glb_and_views_round_trip_and_contain_the_strands() {
    let o = SynthOptions::default()
        .with_strands(400)
        .with_step(0.008)
        .with_envelope_voxel(0.006)
        .with_view_size(64);
    let case = generate_with_bust(Style::Ponytail, bust(), &o).unwrap();
    let dir = tempfile::tempdir().unwrap();
    write_case(dir.path(), &case).unwrap();
    let (mesh, _) =
        hair_mesh::io::read_mesh(&dir.path().join("full.glb"), Validation::Strict).unwrap();
    assert_eq!(mesh.face_count(), case.full.face_count());
    let colors = mesh.colors().expect("vertex colours");
    let hair = colors.iter().filter(|c| c[0] < 0.5).count();
    assert!(hair > 0 && hair < colors.len());
    // Closed: every undirected edge in exactly two faces.
    let mut edges: HashMap<(u32, u32), u32> = HashMap::new();
    for t in mesh.triangles() {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            *edges.entry((a.min(b), a.max(b))).or_default() += 1;
        }
    }
    assert!(
        edges.values().all(|&c| c == 2),
        "open or non-manifold edges"
    );
    let q = MeshQuery::new(&mesh);
    let pts = case.groom.points();
    let inside = q.are_inside(pts).iter().filter(|&&b| b).count();
    assert!(
        inside as f64 >= 0.95 * pts.len() as f64,
        "{inside} / {}",
        pts.len()
    );
    // Views: six cameras, four images each; the degraded set misses one view.
    let cams = hair_render::read_cameras_json(&dir.path().join("views/cameras.json")).unwrap();
    assert_eq!(cams.len(), 6);
    for v in &cams {
        for kind in ["render", "gray", "parting", "constrained"] {
            assert!(
                dir.path()
                    .join(format!("views/{}.{kind}.png", v.name))
                    .is_file()
            );
        }
    }
    let missing =
        hair_render::read_cameras_json(&dir.path().join("degraded/missing_view/cameras.json"))
            .unwrap();
    assert_eq!(missing.len(), 5);
    // The ponytail's back view shows blue tied hair, the spilled mask is larger.
    let back = case.views.iter().find(|v| v.view.name == "back").unwrap();
    let blue = back
        .constrained
        .pixels()
        .filter(|p| p.0 == [0, 0, 255])
        .count();
    assert!(blue > 20, "{blue} blue pixels");
    let spilled = image::open(dir.path().join("degraded/mask_spill/back.constrained.png"))
        .unwrap()
        .to_rgb8();
    let blue2 = spilled.pixels().filter(|p| p.0 == [0, 0, 255]).count();
    assert!(blue2 > blue, "{blue2} vs {blue}");
    // gt.json parses and agrees with the groom.
    let gt: hair_synth::GtJson =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("gt.json")).unwrap())
            .unwrap();
    assert_eq!(gt.strands, 400);
    assert_eq!(gt.points, case.groom.point_count());
    assert!(gt.tie_index.iter().all(|&t| t > 0));
    let back_hair = hair_groom::read_groom(dir.path().join("gt.hair")).unwrap();
    assert_eq!(back_hair.point_count(), case.groom.point_count());
}

#[test]
fn bob_parting_is_drawn_red_in_the_top_views() {
    let o = SynthOptions::default()
        .with_strands(400)
        .with_step(0.008)
        .with_envelope_voxel(0.006)
        .with_view_size(96);
    let case = generate_with_bust(Style::Bob, bust(), &o).unwrap();
    let red: usize = case
        .views
        .iter()
        .map(|v| v.parting.pixels().filter(|p| p.0 == [255, 0, 0]).count())
        .sum();
    assert!(red > 10, "{red} red pixels");
    // No constrained hair in a bob.
    assert!(
        case.views
            .iter()
            .all(|v| v.constrained_mask.iter().all(|&m| !m))
    );
}

#[test]
fn medium_preset_is_valid_and_finer_than_small() {
    let medium = SynthOptions::medium();
    let small = SynthOptions::small();
    assert!(medium.envelope_voxel < small.envelope_voxel);
    assert!(medium.strands > small.strands);
    let case = generate_with_bust(Style::Bob, bust(), &medium).expect("medium bob generates");
    assert_eq!(case.groom.strand_count(), 6000);
    assert_eq!(case.views.len(), 6);
    assert!(case.views.iter().all(|v| v.view.camera.width == 384));
    // 5 mm voxels give a surface several times denser than the small preset's 12.5 mm.
    assert!(
        case.full.face_count() > 100_000,
        "{} faces",
        case.full.face_count()
    );
}
