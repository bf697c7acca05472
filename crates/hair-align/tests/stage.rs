//! The one-call stage (region → align → subtract) on moved fixtures and soups, and its errors.

use crate::common;
use common::*;
use glam::Vec3;
use hair_align::{
    AlignError, FromFullOptions, HairRegionOptions, LandmarkInput, SubtractOptions, hair_region,
    hair_volume_from_full, subtract_bust, subtract_bust_within,
};
use hair_mesh::{TriMesh, Validation, VertexAttributes};

fn opts() -> FromFullOptions {
    // 6 mm voxels keep the test short (the default is 3 mm).
    FromFullOptions::default().with_subtract(SubtractOptions::default().with_voxel(0.006))
}

#[test]
fn moved_fixture_gives_the_volume_of_the_unmoved_one() {
    let bust = bust();
    let full = fixture_full("ponytail");
    let o = opts();
    let reference = hair_volume_from_full(&full, &bust, LandmarkInput::None, &o)
        .expect("unmoved")
        .volume;
    {
        let seed = 1u64;
        let t = random_similarity(seed);
        let out = hair_volume_from_full(&t.apply_mesh(&full), &bust, LandmarkInput::None, &o)
            .expect("stage");
        let v = &out.volume;
        let rel = (v.volume_m3 - reference.volume_m3).abs() / reference.volume_m3;
        eprintln!(
            "seed {seed}: volume {:.4} L (unmoved {:.4} L, rel {rel:.4}), scalp coverage {:.3} (unmoved {:.3}), scalp vertices {}, face rms {:.3} mm",
            v.volume_m3 * 1e3,
            reference.volume_m3 * 1e3,
            v.scalp_coverage,
            reference.scalp_coverage,
            v.scalp.iter().filter(|s| **s).count(),
            face_rms(&bust, &t, &out.alignment.similarity) * 1e3
        );
        assert!(rel < 0.02, "volume differs by {rel}");
        assert!((v.scalp_coverage - reference.scalp_coverage).abs() < 0.03);
        assert!(v.scalp_coverage > 0.5, "ponytail covers most of the scalp");
        assert!(hair_mesh::topology::is_closed_manifold(&v.mesh));
    }
}

#[test]
fn soups_give_the_same_alignment_and_volume() {
    let bust = bust();
    let o = opts();
    for style in ["ponytail", "bob"] {
        let full = fixture_full(style);
        let t = random_similarity(7);
        let clean = hair_volume_from_full(&t.apply_mesh(&full), &bust, LandmarkInput::None, &o)
            .expect("clean");
        let s = soup(&t.apply_mesh(&full), 11, 6, 0.01 * t.scale as f32);
        let out = hair_volume_from_full(&s, &bust, LandmarkInput::None, &o).expect("soup");
        let e_clean = face_rms(&bust, &t, &clean.alignment.similarity);
        let e = face_rms(&bust, &t, &out.alignment.similarity);
        let rel = (out.volume.volume_m3 - clean.volume.volume_m3).abs() / clean.volume.volume_m3;
        eprintln!(
            "{style} soup: face rms {:.3} mm (clean {:.3}), volume rel diff {rel:.4}, coverage {:.3} vs {:.3}",
            e * 1e3,
            e_clean * 1e3,
            out.volume.scalp_coverage,
            clean.volume.scalp_coverage
        );
        assert!(e <= 0.003);
        assert!(rel < 0.03, "{style}: volume differs by {rel}");
        assert!((out.volume.scalp_coverage - clean.volume.scalp_coverage).abs() < 0.05);
    }
}

fn recolour(mesh: &TriMesh, f: impl Fn(Vec3) -> [f32; 4]) -> TriMesh {
    with_colours(mesh, mesh.positions().iter().map(|p| f(*p)).collect())
}

fn with_colours(mesh: &TriMesh, cols: Vec<[f32; 4]>) -> TriMesh {
    TriMesh::with_attributes(
        mesh.positions().to_vec(),
        mesh.triangles().to_vec(),
        VertexAttributes {
            colors: Some(cols),
            ..Default::default()
        },
        Validation::Clean,
    )
    .expect("mesh")
    .0
}

const HAIR: [f32; 4] = hair_synth::envelope::HAIR_COLOR;
const SKIN: [f32; 4] = hair_synth::envelope::SKIN_COLOR;

#[test]
fn no_colours_is_an_error() {
    let bust = bust();
    let e = hair_volume_from_full(&bust.mesh, &bust, LandmarkInput::None, &opts())
        .expect_err("no colours");
    assert!(
        matches!(
            e,
            AlignError::NoColours {
                has_uvs: false,
                has_texture: false
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("vertex colours"));
}

#[test]
fn one_colour_everywhere_is_no_hair() {
    let bust = bust();
    let m = recolour(&bust.mesh, |_| SKIN);
    let e = hair_volume_from_full(&m, &bust, LandmarkInput::None, &opts()).expect_err("no hair");
    assert!(matches!(e, AlignError::NoHair { .. }), "{e}");
    eprintln!("{e}");
}

#[test]
fn a_cube_is_not_a_head() {
    let bust = bust();
    // A cube of side 0.4 m (an icosphere pushed onto the cube), hair-coloured on top.
    let s = hair_mesh::primitives::icosphere(1.0, 5);
    let (p, t, _) = s.into_parts();
    let p: Vec<Vec3> = p.iter().map(|v| *v / v.abs().max_element() * 0.2).collect();
    let cube = TriMesh::new(p, t, Validation::Clean).expect("cube").0;
    let cube = recolour(&cube, |p| if p.y > 0.15 { HAIR } else { SKIN });
    let e = hair_volume_from_full(&cube, &bust, LandmarkInput::None, &opts()).expect_err("cube");
    eprintln!("{e}");
    assert!(matches!(e, AlignError::NotAHead { .. }), "{e}");
}

#[test]
fn hair_off_the_scalp_is_an_error() {
    let bust = bust();
    // The bust (skin) plus a hair-coloured ball floating 10 cm above the head.
    let (lo, hi) = bust.mesh.bounding_box();
    let c = Vec3::new(0.5 * (lo.x + hi.x), hi.y + 0.15, 0.0);
    let ball = hair_mesh::primitives::icosphere(0.05, 3);
    let (bp, bt, _) = bust.mesh.clone().into_parts();
    let (sp, st, _) = ball.into_parts();
    let n = bp.len() as u32;
    let mut p = bp;
    p.extend(sp.iter().map(|v| *v + c));
    let mut t = bt;
    t.extend(st.iter().map(|f| f.map(|i| i + n)));
    let m = TriMesh::new(p, t, Validation::Strict).expect("mesh").0;
    let m = recolour(&m, |p| if p.y > hi.y + 0.05 { HAIR } else { SKIN });
    let e = hair_volume_from_full(&m, &bust, LandmarkInput::None, &opts()).expect_err("off scalp");
    eprintln!("{e}");
    assert!(matches!(e, AlignError::NoScalpContact { .. }), "{e}");
}

fn area(m: &TriMesh) -> f64 {
    let p = m.positions();
    m.triangles()
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|k| p[k as usize]);
            0.5 * (b - a).cross(c - a).length() as f64
        })
        .sum()
}

#[test]
fn hair_box_subtraction_is_the_whole_box_result_inside_the_box() {
    let bust = bust();
    let sub = SubtractOptions::default().with_voxel(0.006);
    for style in ["ponytail", "bob"] {
        let full = fixture_full(style);
        let region = hair_region(&full, &HairRegionOptions::default()).expect("region");
        let (lo, hi) = region
            .welded
            .positions()
            .iter()
            .zip(&region.welded_hair)
            .filter(|(_, h)| **h)
            .fold(
                (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
                |(lo, hi), (p, _)| (lo.min(*p), hi.max(*p)),
            );
        let pad = Vec3::splat(4.0 * sub.voxel);
        let whole = subtract_bust(&full, &bust.mesh, &bust.scalp_patch, &sub).expect("whole");
        let boxed = subtract_bust_within(
            &full,
            bust.query(),
            &bust.scalp_patch,
            (lo - pad, hi + pad),
            &sub,
        )
        .expect("boxed");
        let (gw, gb) = (whole.sdf.grid(), boxed.sdf.grid());
        assert!(gb.node_count() < gw.node_count());
        // Same lattice: the box grid's origin is a node of the whole grid.
        let off = (gb.origin - gw.origin) / gw.voxel;
        assert!((off - off.round()).abs().max_element() < 1e-3, "{off}");
        let o = off.round().to_array().map(|x| x as usize);
        let mut max_diff = 0f32;
        for k in 0..gb.dims[2] {
            for j in 0..gb.dims[1] {
                for i in 0..gb.dims[0] {
                    let d =
                        boxed.sdf.value(i, j, k) - whole.sdf.value(i + o[0], j + o[1], k + o[2]);
                    max_diff = max_diff.max(d.abs());
                }
            }
        }
        let dv = (whole.volume_m3 - boxed.volume_m3) / whole.volume_m3;
        let da = (area(&whole.mesh) - area(&boxed.mesh)) / area(&whole.mesh);
        let scalp = |v: &hair_align::HairVolume| v.scalp.iter().filter(|s| **s).count();
        eprintln!(
            "{style}: grid {:?} → {:?}, max node diff {max_diff:e} m, volume {:.4} → {:.4} L ({dv:.4}), area ({da:.4}), scalp vertices {} → {}, coverage {:.4} → {:.4}",
            gw.dims,
            gb.dims,
            whole.volume_m3 * 1e3,
            boxed.volume_m3 * 1e3,
            scalp(&whole),
            scalp(&boxed),
            whole.scalp_coverage,
            boxed.scalp_coverage
        );
        assert!(max_diff < 1e-5, "{style}: {max_diff}");
        // The default winding-number β (1.5) gives the same signs as hair-mesh's default (2).
        let beta2 = subtract_bust(
            &full,
            &bust.mesh,
            &bust.scalp_patch,
            &sub.clone().with_winding_beta(2.0),
        )
        .expect("beta 2");
        let sign_diffs = beta2
            .sdf
            .values()
            .iter()
            .zip(whole.sdf.values())
            .filter(|(a, b)| (**a < 0.0) != (**b < 0.0))
            .count();
        assert_eq!(sign_diffs, 0, "{style}");
        assert!((0.0..0.02).contains(&dv), "{style}: volume change {dv}");
        assert!((-0.01..0.03).contains(&da), "{style}: area change {da}");
        assert!(scalp(&boxed) as f64 > 0.98 * scalp(&whole) as f64);
        assert!((whole.scalp_coverage - boxed.scalp_coverage).abs() < 0.01);
        assert!(hair_mesh::topology::is_closed_manifold(&boxed.mesh));
        // The stage with the box off is the whole-box subtraction of its aligned mesh.
        let off_opts = opts()
            .with_hair_box_margin_voxels(None)
            .with_sdf_cell_voxels(0.0);
        // The stage with the box off is the whole-box subtraction of its aligned mesh less the
        // nodes its clean-up removed (face slivers, pieces off the scalp).
        let f = hair_volume_from_full(&full, &bust, LandmarkInput::None, &off_opts).expect("off");
        let w2 = subtract_bust(&f.aligned, &bust.mesh, &bust.scalp_patch, &sub).expect("w2");
        let removed = f.cleanup.non_hair_m3 + f.cleanup.dropped_m3;
        eprintln!("{style}: clean-up {:?}", f.cleanup);
        assert!((w2.volume_m3 - f.volume.volume_m3 - removed).abs() < 1e-9);
        assert!(
            removed < 0.05 * w2.volume_m3,
            "{style}: removed {removed} m³"
        );
    }
    // A box that misses the mesh.
    let full = fixture_full("bob");
    let far = (Vec3::splat(10.0), Vec3::splat(11.0));
    let e = subtract_bust_within(&full, bust.query(), &bust.scalp_patch, far, &sub)
        .expect_err("empty box");
    assert!(matches!(e, AlignError::EmptyHair), "{e}");
}

/// A box `[lo, hi]` as a closed mesh (a subdivided icosphere pushed onto the box).
fn cuboid(lo: Vec3, hi: Vec3) -> TriMesh {
    let s = hair_mesh::primitives::icosphere(1.0, 3);
    let (p, t, _) = s.into_parts();
    let c = 0.5 * (lo + hi);
    let h = 0.5 * (hi - lo);
    let p: Vec<Vec3> = p
        .iter()
        .map(|v| c + *v / v.abs().max_element() * h)
        .collect();
    TriMesh::new(p, t, Validation::Clean).expect("box").0
}

fn concat(parts: &[TriMesh]) -> TriMesh {
    let (mut p, mut t) = (Vec::new(), Vec::new());
    for m in parts {
        let n = p.len() as u32;
        p.extend_from_slice(m.positions());
        t.extend(m.triangles().iter().map(|f| f.map(|i| i + n)));
    }
    TriMesh::new(p, t, Validation::Clean).expect("concat").0
}

#[test]
fn a_chair_is_not_a_head() {
    let bust = bust();
    // Seat, back and four legs (metres), the back's top hair-coloured: no face anywhere.
    let mut parts = vec![
        cuboid(Vec3::new(-0.22, 0.43, -0.22), Vec3::new(0.22, 0.47, 0.22)),
        cuboid(Vec3::new(-0.22, 0.47, -0.22), Vec3::new(0.22, 0.95, -0.18)),
    ];
    for (x, z) in [(-0.2, -0.2), (0.2, -0.2), (-0.2, 0.2), (0.2, 0.2)] {
        parts.push(cuboid(
            Vec3::new(x - 0.02, 0.0, z - 0.02),
            Vec3::new(x + 0.02, 0.43, z + 0.02),
        ));
    }
    let chair = recolour(&concat(&parts), |p| if p.y > 0.85 { HAIR } else { SKIN });
    let e = hair_volume_from_full(&chair, &bust, LandmarkInput::None, &opts()).expect_err("chair");
    eprintln!("{e}");
    assert!(matches!(e, AlignError::NotAHead { .. }), "{e}");
    assert!(e.to_string().contains("no face found"), "{e}");
}

#[test]
fn a_head_seen_from_the_back_only_is_not_a_head() {
    let bust = bust();
    // The ponytail fixture without its front half: hair and the back of the neck only.
    let full = fixture_full("ponytail");
    let p = full.positions();
    let keep: Vec<[u32; 3]> = full
        .triangles()
        .iter()
        .copied()
        .filter(|t| t.iter().all(|&i| p[i as usize].z < 0.02))
        .collect();
    let back = TriMesh::with_attributes(
        p.to_vec(),
        keep,
        hair_mesh::VertexAttributes {
            colors: full.colors().map(<[_]>::to_vec),
            ..Default::default()
        },
        Validation::Clean,
    )
    .expect("back")
    .0;
    let e = hair_volume_from_full(&back, &bust, LandmarkInput::None, &opts()).expect_err("back");
    eprintln!("{e}");
    assert!(matches!(e, AlignError::NotAHead { .. }), "{e}");
}

#[test]
fn a_bald_head_with_a_beard_and_brows_is_no_hair() {
    let bust = bust();
    let l = bust.landmarks;
    let eyes = 0.5 * (l.left_eye + l.right_eye);
    let chin = l.chin.expect("chin");
    let nose = l.nose_tip.expect("nose");
    // Skin everywhere, hair-coloured below the nose on the lips, chin and jaw (a beard) and
    // over the eyes (brows).
    let m = recolour(&bust.mesh, |p| {
        let beard = p.y < nose.y - 0.02 && p.y > chin.y - 0.03 && p.z > eyes.z - 0.04;
        let brows = (p.y - (eyes.y + 0.02)).abs() < 0.006 && p.z > eyes.z && p.x.abs() < 0.05;
        if beard || brows { HAIR } else { SKIN }
    });
    let e = hair_volume_from_full(&m, &bust, LandmarkInput::None, &opts()).expect_err("bald");
    eprintln!("{e}");
    assert!(matches!(e, AlignError::NoHair { .. }), "{e}");
    assert!(e.to_string().contains("bald"), "{e}");
}

/// `mesh` with `balls` (centre, radius) appended, coloured: the mesh's own vertices hair where
/// `hair`, the balls' hair.
fn with_hair_balls(mesh: &TriMesh, hair: &[bool], balls: &[(Vec3, f32)]) -> TriMesh {
    let mut parts = vec![mesh.clone()];
    for &(c, r) in balls {
        let (p, t, _) = hair_mesh::primitives::icosphere(r, 3).into_parts();
        let p = p.iter().map(|v| *v + c).collect();
        parts.push(TriMesh::new(p, t, Validation::Clean).expect("ball").0);
    }
    let n = mesh.vertex_count();
    let m = concat(&parts);
    let cols = (0..m.vertex_count())
        .map(|i| if i >= n || hair[i] { HAIR } else { SKIN })
        .collect();
    with_colours(&m, cols)
}

/// Two repairs of the scalp prior on one mesh. A fragment of hair floating 5 mm off the hair
/// (a lock an image-to-3D model broke off) joins the hair and Ω across the bridge, a ball 4 cm
/// off does not. A highlight painted in the hair (a 1.2 cm patch of skin colour on the crown)
/// is a hole the hair fills, the face (far larger) is not. With `bridge_m = 0` and
/// `hole_area_m2 = 0` neither repair happens.
#[test]
fn hair_fragments_join_and_small_holes_fill() {
    let bust = bust();
    let full = fixture_full("bob");
    let p = full.positions();
    let top = {
        let hair = truth(&full);
        (0..p.len())
            .filter(|&i| hair[i])
            .max_by(|&a, &b| p[a].y.total_cmp(&p[b].y))
            .map(|i| p[i])
            .expect("hair")
    };
    let spot = |v: Vec3| (v - top).length() < 0.012;
    let truth_hair = truth(&full);
    let painted: Vec<bool> = (0..p.len()).map(|i| truth_hair[i] && !spot(p[i])).collect();
    let spot_idx: Vec<usize> = (0..p.len())
        .filter(|&i| truth_hair[i] && !painted[i])
        .collect();
    assert!(spot_idx.len() >= 5, "{} spot vertices", spot_idx.len());
    let side = |sign: f32| {
        (0..p.len())
            .filter(|&i| truth_hair[i])
            .max_by(|&a, &b| (sign * p[a].x).total_cmp(&(sign * p[b].x)))
            .map(|i| p[i])
            .expect("hair")
    };
    let r = 0.015;
    let near = side(1.0) + Vec3::X * (r + 0.005);
    let far = side(-1.0) - Vec3::X * (r + 0.04);
    let m = with_hair_balls(&full, &painted, &[(near, r), (far, r)]);
    let n = full.vertex_count();
    let nb = (m.vertex_count() - n) / 2;
    let hair_in = |h: &[bool], range: std::ops::Range<usize>| range.filter(|&i| h[i]).count();

    let out = hair_volume_from_full(&m, &bust, LandmarkInput::None, &opts()).expect("stage");
    eprintln!("prior {:?}, cleanup {:?}", out.prior, out.cleanup);
    assert_eq!(
        hair_in(&out.region.hair, n..n + nb),
        nb,
        "the near fragment is hair"
    );
    assert_eq!(
        hair_in(&out.region.hair, n + nb..n + 2 * nb),
        0,
        "the far ball is not"
    );
    assert!(out.prior.bridged >= nb, "{:?}", out.prior);
    assert!(out.prior.unconnected >= nb, "{:?}", out.prior);
    assert!(out.cleanup.bridged_pieces >= 1, "{:?}", out.cleanup);
    assert!(
        spot_idx.iter().all(|&i| out.region.hair[i]),
        "{:?}",
        out.prior
    );
    assert!(out.prior.filled >= spot_idx.len(), "{:?}", out.prior);
    let skin_hair = (0..n)
        .filter(|&i| !truth_hair[i] && out.region.hair[i])
        .count();
    assert!(skin_hair * 100 < n, "{skin_hair} skin vertices became hair");

    let mut o = opts();
    o.scalp_prior.bridge_m = 0.0;
    o.scalp_prior.hole_area_m2 = 0.0;
    let off = hair_volume_from_full(&m, &bust, LandmarkInput::None, &o).expect("stage");
    assert_eq!(hair_in(&off.region.hair, n..n + 2 * nb), 0);
    assert!(spot_idx.iter().all(|&i| !off.region.hair[i]));
    assert_eq!((off.prior.bridged, off.prior.filled), (0, 0));
    assert_eq!(off.cleanup.bridged_pieces, 0);
    // What the two repairs add to Ω is about the fragment's volume (a 1.5 cm ball, 14 cm³; the
    // spot's few nodes are within the tolerance).
    let added = out.volume.volume_m3 - off.volume.volume_m3;
    let ball_m3 = 4.0 / 3.0 * std::f64::consts::PI * (r as f64).powi(3);
    assert!(
        (added - ball_m3).abs() < 0.35 * ball_m3,
        "added {added:.2e} m³, ball {ball_m3:.2e} m³"
    );
}

/// The cover probes of the scalp prior: on the bob fixture (skin everywhere but the hair) the
/// chest and the chin read uncovered, so hair lying on the skin is not blocked; a top of the
/// hair's colour (the chest below the neck) and a beard (lips and chin) read covered, and the
/// top's vertices are then excluded as torso.
#[test]
fn the_chest_and_chin_probes_see_a_top_and_a_beard_of_the_hairs_colour() {
    let bust = bust();
    let full = fixture_full("bob");
    let hair = truth(&full);
    let out = hair_volume_from_full(&full, &bust, LandmarkInput::None, &opts()).expect("bob");
    let (t, b) = (out.prior.torso_cover, out.prior.beard_cover);
    assert!(
        t.is_some_and(|c| c < 0.05) && b.is_some_and(|c| c < 0.05),
        "{:?}",
        out.prior
    );
    assert_eq!(out.prior.torso, 0, "{:?}", out.prior);

    let l = bust.landmarks;
    let eyes = 0.5 * (l.left_eye + l.right_eye);
    let chin = l.chin.expect("chin");
    let neck_y = chin.y - 0.06;
    let p = full.positions();
    let top = |v: Vec3| v.y < neck_y - 0.01;
    let beard =
        |v: Vec3| v.y < eyes.y - 1.0 * l.ipd() && v.y > chin.y - 0.03 && v.z > eyes.z - 0.04;
    for (what, pick) in [("top", &top as &dyn Fn(Vec3) -> bool), ("beard", &beard)] {
        let cols = (0..p.len())
            .map(|i| if hair[i] || pick(p[i]) { HAIR } else { SKIN })
            .collect();
        let m = with_colours(&full, cols);
        let out = hair_volume_from_full(&m, &bust, LandmarkInput::None, &opts()).expect(what);
        eprintln!("{what}: {:?}", out.prior);
        let cover = if what == "top" {
            out.prior.torso_cover
        } else {
            out.prior.beard_cover
        };
        // The probes are wider than the paint (the beard zone's jaw, the chest's sides).
        assert!(cover.is_some_and(|c| c > 0.6), "{what}: {:?}", out.prior);
        let painted_hair = (0..p.len())
            .filter(|&i| !hair[i] && pick(p[i]) && out.region.hair[i])
            .count();
        let painted = (0..p.len()).filter(|&i| !hair[i] && pick(p[i])).count();
        assert!(
            painted_hair * 20 < painted,
            "{what}: {painted_hair} of {painted} painted vertices became hair"
        );
    }
}
