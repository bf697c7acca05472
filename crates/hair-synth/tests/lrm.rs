//! LRM-like inputs (`hair_synth::lrm`): determinism, the frame truth, parts through the file,
//! part shares, hair volumes, spec errors, and the committed `fixtures/lrm` variants.

use std::path::PathBuf;
use std::sync::OnceLock;

use glam::Vec3;
use hair_mesh::{MeshQuery, Validation};
use hair_synth::SynthError;
use hair_synth::lrm::{
    ColourStorage, Extent, FrameConvention, HairSource, Layout, LrmAssets, LrmCase, LrmSpec, Part,
    Units, fixture_specs, hair_sdf_at, hair_volumes, lrm_case, read_lrm_truth, small_specs,
    write_lrm_case,
};

fn fixtures() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fixtures")
}

fn assets() -> &'static LrmAssets {
    static A: OnceLock<LrmAssets> = OnceLock::new();
    A.get_or_init(|| LrmAssets::load(&fixtures()).expect("fixtures: run `cargo xtask assets`"))
}

/// The six CI variants, generated once.
fn small_cases() -> &'static Vec<(String, LrmCase)> {
    static C: OnceLock<Vec<(String, LrmCase)>> = OnceLock::new();
    C.get_or_init(|| {
        small_specs()
            .into_iter()
            .map(|(id, s)| {
                let t = std::time::Instant::now();
                let c = lrm_case(assets(), &s).unwrap_or_else(|e| panic!("{id}: {e}"));
                eprintln!(
                    "{id}: {} vertices, {} faces, {:.2} s",
                    c.mesh.vertex_count(),
                    c.mesh.face_count(),
                    t.elapsed().as_secs_f32()
                );
                (id, c)
            })
            .collect()
    })
}

fn to_bust(case: &LrmCase, p: Vec3) -> Vec3 {
    case.input_from_bust.apply_inverse(p.as_dvec3()).as_vec3()
}

#[test]
fn same_spec_and_seed_give_the_same_bytes_on_any_thread_count() {
    let (_, spec) = small_specs().swap_remove(1);
    let a = lrm_case(assets(), &spec).unwrap();
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let b = one.install(|| lrm_case(assets(), &spec).unwrap());
    assert_eq!(a.glb, b.glb);
    assert_eq!(a.parts, b.parts);
    assert_eq!(a.hair_volume_m3, b.hair_volume_m3);
    // Another seed moves things.
    let c = lrm_case(assets(), &spec.clone().with_seed(spec.seed + 1)).unwrap();
    assert_ne!(a.glb, c.glb);
}

/// The landmarks on the surface (nose tip, chin) and the face's skin, carried into the input
/// frame by `input_from_bust`, lie on the written mesh within the voxel tolerance; a frame off
/// by 2.5 tolerances does not.
#[test]
fn the_frame_truth_puts_the_face_on_the_mesh() {
    let body = assets().body();
    let lm = *assets().landmarks();
    let eye = lm.mid_eye();
    // Skin vertices of the face: front of the head between the chin and the brows, away from
    // the eyes' openings and the nostrils (which the voxel closes).
    let face: Vec<Vec3> = body
        .positions()
        .iter()
        .copied()
        .filter(|p| {
            p.x.abs() < 0.045
                && p.y > lm.chin.y + 0.005
                && p.y < eye.y + 0.035
                && p.z > eye.z - 0.005
                && (p.y - eye.y).abs() > 0.012
        })
        .collect();
    assert!(face.len() > 100, "{}", face.len());
    for (id, case) in small_cases() {
        if case.spec.beard {
            continue; // the beard covers the chin
        }
        let q = MeshQuery::new(&case.mesh);
        let s = case.input_from_bust.scale as f32;
        let tol = s * (1.5 * case.spec.voxel_m + 2.0 * case.spec.noise_m + 0.001);
        let dist = |p: Vec3, t: &hair_synth::lrm::FrameTruth| {
            q.closest_point(t.apply(p.as_dvec3()).as_vec3()).distance
        };
        let truth = case.input_from_bust;
        for (name, p) in [("nose tip", lm.nose_tip), ("chin", lm.chin)] {
            let d = dist(p, &truth);
            assert!(
                d < tol,
                "{id}: {name} is {d} from the mesh (tolerance {tol})"
            );
        }
        let mut d: Vec<f32> = face.iter().map(|&p| dist(p, &truth)).collect();
        d.sort_by(f32::total_cmp);
        let p95 = d[d.len() * 95 / 100];
        assert!(p95 < tol, "{id}: face p95 {p95} (tolerance {tol})");
        // Negative control: a rotation about the vertical through the head joint that moves
        // the face (about 10 cm from it) by 2.5 tolerances, i.e. 10–25°.
        let mut off = truth;
        let pivot = assets().joints().head.as_dvec3();
        let angle = (2.5 * f64::from(tol) / truth.scale / 0.1).min(0.6);
        let r = glam::DQuat::from_rotation_y(angle);
        off.translation = truth.apply(pivot) - truth.rotation * (r * pivot) * truth.scale;
        off.rotation = truth.rotation * r;
        let mut d: Vec<f32> = face.iter().map(|&p| dist(p, &off)).collect();
        d.sort_by(f32::total_cmp);
        assert!(
            d[d.len() * 95 / 100] > tol,
            "{id}: an error of {:.0}° is not detected",
            angle.to_degrees()
        );
    }
}

/// Mesh and parts read back from the written files agree with the case, and the labels mean
/// what they say: hair vertices lie on H's surface, skin vertices on the body's.
#[test]
fn parts_survive_the_file_in_both_layouts() {
    let dir = tempfile::tempdir().unwrap();
    let mut layouts = std::collections::BTreeSet::new();
    for (id, case) in small_cases() {
        layouts.insert(format!("{:?}", case.spec.layout));
        let d = dir.path().join(id);
        write_lrm_case(&d, case).unwrap();
        let (mesh, _) = hair_mesh::io::read_gltf(&d.join("mesh.glb"), Validation::Strict).unwrap();
        assert_eq!(mesh.positions(), case.mesh.positions(), "{id}");
        assert_eq!(mesh.triangles(), case.mesh.triangles(), "{id}");
        let truth = read_lrm_truth(&d.join("truth.json")).unwrap();
        let parts = truth.parts().unwrap();
        assert_eq!(parts, case.parts, "{id}");
        assert_eq!(truth.vertices, mesh.vertex_count());
        // JSON keeps the shortest round-trip digits; serde_json's parser may land an ulp off.
        let (a, b) = (truth.input_from_bust, case.input_from_bust);
        assert!((a.scale - b.scale).abs() <= 1e-12 * b.scale, "{id}");
        assert!(
            (a.translation - b.translation).length() <= 1e-12 * b.scale.max(1.0),
            "{id}"
        );
        assert!(a.rotation.dot(b.rotation).abs() > 1.0 - 1e-12, "{id}");
        // Colour storage as asked.
        assert_eq!(
            mesh.colors().is_some(),
            case.spec.colour != ColourStorage::Texture,
            "{id}"
        );
        assert_eq!(
            mesh.texture().is_some(),
            case.spec.colour != ColourStorage::VertexColours,
            "{id}"
        );
        // Semantics of the labels (bust frame).
        let tol = 1.5 * case.spec.voxel_m + 2.0 * case.spec.noise_m;
        let hair: Vec<Vec3> = mesh
            .positions()
            .iter()
            .zip(&parts)
            .filter(|(_, p)| **p == Part::Hair)
            .map(|(v, _)| to_bust(case, *v))
            .collect();
        assert!(hair.len() > 50, "{id}: {} hair vertices", hair.len());
        let f = hair_sdf_at(assets(), &case.spec, &hair).unwrap();
        let bad = f.iter().filter(|d| d.abs() > tol).count();
        assert!(
            bad * 100 <= hair.len(),
            "{id}: {bad} of {} hair vertices are off H's surface",
            hair.len()
        );
        let body = MeshQuery::new(assets().body());
        let lm = assets().landmarks();
        let skin: Vec<Vec3> = mesh
            .positions()
            .iter()
            .zip(&parts)
            .filter(|(_, p)| **p == Part::Skin)
            .map(|(v, _)| to_bust(case, *v))
            .collect();
        // On the body, on an eyeball, or on the crop's cap.
        let on_skin = |p: Vec3| {
            body.closest_point(p).distance < tol
                || (p - lm.left_eye).length().min((p - lm.right_eye).length())
                    < hair_synth::lrm::EYE_RADIUS_M + tol
                || case.cut_y_m.is_some_and(|c| (p.y - c).abs() < tol)
        };
        let bad = skin.iter().filter(|&&p| !on_skin(p)).count();
        assert!(
            bad * 100 <= skin.len(),
            "{id}: {bad} of {} skin vertices are off the body",
            skin.len()
        );
    }
    assert_eq!(layouts.len(), 2, "both layouts are covered: {layouts:?}");
}

/// The written frame truth composes: the same bust-frame case in two frames maps one onto
/// the other through `input_from_bust_b ∘ input_from_bust_a⁻¹`.
#[test]
fn frames_compose() {
    let base = LrmSpec::small(HairSource::Proxy("short02".into()), Extent::Head)
        .with_tilt_deg(9.0)
        .with_seed(5);
    let a = lrm_case(assets(), &base.clone()).unwrap();
    let b = lrm_case(
        assets(),
        &base
            .clone()
            .with_frame(FrameConvention::Z_UP_FACE_NY)
            .with_units(Units::Centimetres),
    )
    .unwrap();
    assert_eq!(a.mesh.vertex_count(), b.mesh.vertex_count());
    let s = b.input_from_bust.scale as f32;
    for (pa, pb) in a.mesh.positions().iter().zip(b.mesh.positions()) {
        let p = b
            .input_from_bust
            .apply(a.input_from_bust.apply_inverse(pa.as_dvec3()));
        assert!((p.as_vec3() - *pb).length() < 1e-4 * s, "{p} vs {pb}");
    }
    // z-up, face toward −Y: the head is at +Z, the nose in front (−Y) of the eyes.
    let lm = assets().landmarks();
    let nose = b.input_from_bust.apply(lm.nose_tip.as_dvec3());
    let eye = b.input_from_bust.apply(lm.mid_eye().as_dvec3());
    let chin = b.input_from_bust.apply(lm.chin.as_dvec3());
    assert!(nose.y < eye.y - 2.0, "{nose} {eye}");
    assert!(chin.z < eye.z - 5.0, "{chin} {eye}");
    // Unit cube: the longest side is 1, centred.
    let c = lrm_case(assets(), &base.clone().with_units(Units::UnitCube)).unwrap();
    let (lo, hi) = c.mesh.bounding_box();
    assert!(((hi - lo).max_element() - 1.0).abs() < 1e-4, "{lo} {hi}");
    assert!((0.5 * (lo + hi)).length() < 1e-4);
}

/// Hair's share of the vertices is plausible for the style and extent.
#[test]
fn part_shares_are_plausible() {
    for (id, case) in small_cases() {
        let n = case.parts.len() as f32;
        let share = |p: Part| case.parts.iter().filter(|&&q| q == p).count() as f32 / n;
        let hair = share(Part::Hair);
        let (lo, hi) = match case.spec.extent {
            // A mohawk leaves the sides of the head bare.
            Extent::Head if case.spec.hair == HairSource::Spikes => (0.05, 0.4),
            Extent::Head => (0.25, 0.8),
            Extent::Bust => (0.1, 0.6),
            Extent::HalfBody => (0.04, 0.45),
            Extent::FullBody => (0.01, 0.3),
        };
        assert!((lo..hi).contains(&hair), "{id}: hair share {hair}");
        assert!(share(Part::Skin) > 0.1, "{id}: skin {}", share(Part::Skin));
        if case.spec.beard {
            assert!(
                share(Part::Beard) > 0.005,
                "{id}: beard {}",
                share(Part::Beard)
            );
        } else {
            assert_eq!(share(Part::Beard), 0.0, "{id}");
        }
        if case.spec.shirt && case.spec.extent != Extent::Head {
            assert!(
                share(Part::Shirt) > 0.05,
                "{id}: shirt {}",
                share(Part::Shirt)
            );
        }
        if case.spec.floaters > 0 {
            assert!(share(Part::Floater) > 0.0, "{id}: no floater vertices");
        }
    }
}

/// The hair volume: Ω ⊂ H, the estimator converges (4 mm vs 2 mm within 1 %), and the
/// crop's Ω is smaller for a head crop of long hair.
#[test]
fn hair_volumes_are_consistent() {
    let spec = LrmSpec::small(HairSource::Proxy("long01".into()), Extent::Head);
    let fine = hair_volumes(assets(), &spec, 0.002).unwrap();
    let coarse = hair_volumes(assets(), &spec, 0.004).unwrap();
    let rel = (fine.hair_minus_bust_m3 - coarse.hair_minus_bust_m3).abs() / fine.hair_minus_bust_m3;
    assert!(rel < 0.01, "{fine:?} vs {coarse:?}");
    assert!(fine.hair_minus_bust_m3 < fine.hair_m3);
    assert!(fine.hair_minus_body_m3 <= fine.hair_minus_bust_m3 + 1e-9);
    assert!(
        fine.hair_minus_bust_in_extent_m3 < 0.8 * fine.hair_minus_bust_m3,
        "{fine:?}"
    );
    // Waist-long cards thickened to about 2 cm: 3–12 litres.
    assert!(
        (0.003..0.012).contains(&fine.hair_minus_bust_m3),
        "{fine:?}"
    );
}

#[test]
fn bad_specs_are_typed_errors() {
    let spec = LrmSpec::small(HairSource::Proxy("no_such_hair".into()), Extent::Head);
    match lrm_case(assets(), &spec) {
        Err(SynthError::UnknownProxy { name, available }) => {
            assert_eq!(name, "no_such_hair");
            assert!(available.iter().any(|n| n == "short02"), "{available:?}");
        }
        other => panic!("expected UnknownProxy, got {other:?}"),
    }
    let spec = LrmSpec::small(HairSource::Spikes, Extent::Head).with_voxel_m(0.0);
    assert!(matches!(
        lrm_case(assets(), &spec),
        Err(SynthError::InvalidOption {
            name: "voxel_m",
            ..
        })
    ));
    let spec = LrmSpec::small(HairSource::Spikes, Extent::Head).with_frame(FrameConvention {
        up: hair_synth::lrm::Axis::PosY,
        facing: hair_synth::lrm::Axis::NegY,
    });
    assert!(matches!(
        lrm_case(assets(), &spec),
        Err(SynthError::InvalidFrame { .. })
    ));
    let e = LrmAssets::load(std::path::Path::new("/nonexistent/fixtures")).unwrap_err();
    assert!(e.to_string().contains("body.glb"), "{e}");
}

/// `fixtures/lrm` is what `cargo xtask lrm --fixtures` writes today (byte for byte).
#[test]
fn committed_lrm_fixtures_are_current() {
    let dir = tempfile::tempdir().unwrap();
    for (id, spec) in fixture_specs() {
        let case = lrm_case(assets(), &spec).unwrap();
        write_lrm_case(&dir.path().join(&id), &case).unwrap();
        for f in ["mesh.glb", "truth.json"] {
            let committed = std::fs::read(fixtures().join("lrm").join(&id).join(f))
                .unwrap_or_else(|e| panic!("fixtures/lrm/{id}/{f}: {e}"));
            let fresh = std::fs::read(dir.path().join(&id).join(f)).unwrap();
            assert!(
                committed == fresh,
                "fixtures/lrm/{id}/{f} is stale: run `cargo xtask lrm --fixtures`"
            );
        }
    }
}

/// The nodes layout stores its meshes in their own frames under a matrix node, a rotation
/// node and per-mesh translation nodes: with the node transforms removed from the file, the
/// same vertices read back elsewhere.
#[test]
fn the_nodes_layout_carries_the_frame_in_its_nodes() {
    let (id, case) = small_cases()
        .iter()
        .find(|(_, c)| c.spec.layout == Layout::Nodes)
        .expect("a nodes variant");
    let glb = &case.glb;
    let json_len = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
    let mut doc: serde_json::Value = serde_json::from_slice(&glb[20..20 + json_len]).unwrap();
    let nodes = doc["nodes"].as_array().unwrap().clone();
    assert!(nodes[0].get("matrix").is_some(), "{id}: {nodes:?}");
    assert!(nodes[1].get("rotation").is_some(), "{id}");
    assert!(nodes.len() > 3, "{id}: several meshes");
    assert!(
        nodes[2..]
            .iter()
            .all(|n| n.get("translation").is_some() && n.get("mesh").is_some())
    );
    // Strip the transforms and re-encode.
    for n in doc["nodes"].as_array_mut().unwrap() {
        let o = n.as_object_mut().unwrap();
        o.remove("matrix");
        o.remove("rotation");
        o.remove("translation");
    }
    let mut json = serde_json::to_vec(&doc).unwrap();
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    let bin = &glb[20 + json_len..];
    let mut out = Vec::new();
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&((12 + 8 + json.len() + bin.len()) as u32).to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json);
    out.extend_from_slice(bin);
    let (raw, _) = hair_mesh::io::read_gltf_from_slice(&out, Validation::Strict).unwrap();
    assert_eq!(raw.vertex_count(), case.mesh.vertex_count());
    let (lo, hi) = case.mesh.bounding_box();
    let (rlo, rhi) = raw.bounding_box();
    assert!(
        (rlo - lo).length() + (rhi - hi).length() > 0.2 * (hi - lo).length(),
        "{id}: the stored vertices are already in the input frame ({rlo} {rhi} vs {lo} {hi})"
    );
    // With the transforms, the read mesh is the truth's: the nose tip is on it.
    let q = MeshQuery::new(&case.mesh);
    let nose = case
        .input_from_bust
        .apply(case.landmarks.nose_tip.as_dvec3())
        .as_vec3();
    let s = case.input_from_bust.scale as f32;
    assert!(q.closest_point(nose).distance < s * 2.0 * case.spec.voxel_m);
}

/// The procedural ringlets hang beside the face: hair below the eyes at the cheeks' sides,
/// in front of the ears.
#[test]
fn ringlets_frame_the_face() {
    let spec = LrmSpec::small(HairSource::Ringlets, Extent::Head)
        .with_voxel_m(0.005)
        .with_truth_voxel_m(0.004)
        .with_seed(3);
    let case = lrm_case(assets(), &spec).unwrap();
    let eye = assets().landmarks().mid_eye();
    let beside_face = case
        .mesh
        .positions()
        .iter()
        .zip(&case.parts)
        .filter(|(_, p)| **p == Part::Hair)
        .map(|(v, _)| to_bust(&case, *v))
        .filter(|p| p.y < eye.y - 0.04 && p.x.abs() > 0.06 && p.z > eye.z - 0.08)
        .count();
    assert!(
        beside_face > 200,
        "{beside_face} hair vertices beside the face"
    );
    assert!(
        (0.0003..0.003).contains(&case.hair_volume_m3),
        "{}",
        case.hair_volume_m3
    );
}
