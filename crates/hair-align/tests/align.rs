//! Alignment accuracy on the committed synth fixtures (and generated cases) moved by random
//! similarity transforms (metamorphic: the truth is the transform itself). Error: RMS over the
//! bust's face vertices `v` of `|A(T(v)) − v|`, `T` the random transform, `A` the alignment.

use crate::common;
use common::*;
use hair_align::{
    AlignOptions, HairRegionOptions, LandmarkInput, LandmarkSource, Landmarks, Similarity,
    ViewLandmarks, align_to_bust, hair_region,
};
use hair_mesh::TriMesh;

fn align_one(
    full: &TriMesh,
    bust: &hair_align::BustRef,
    t: &Similarity,
    lm: impl Fn(&TriMesh) -> LandmarkInput,
) -> (f64, hair_align::Alignment) {
    let moved = t.apply_mesh(full);
    let region = hair_region(&moved, &HairRegionOptions::default()).expect("region");
    let a =
        align_to_bust(&moved, &region, bust, lm(&moved), &AlignOptions::default()).expect("align");
    (face_rms(bust, t, &a.similarity), a)
}

/// Worst face RMS over the seeds. With `require_geometric` every seed must have used the
/// geometric landmarks (else either source may run).
fn sweep(name: &str, full: &TriMesh, seeds: std::ops::Range<u64>, require_geometric: bool) -> f64 {
    let bust = bust();
    let mut worst: f64 = 0.0;
    let mut sum2 = 0.0;
    let n = seeds.end - seeds.start;
    for seed in seeds {
        let t = random_similarity(seed);
        let (e, a) = align_one(full, &bust, &t, |_| LandmarkInput::None);
        eprintln!(
            "{name} seed {seed}: {:?}, face RMS {:.3} mm, residuals {:?}, warnings {:?}",
            a.landmark_source,
            e * 1e3,
            a.report.landmark_residuals_m,
            a.report.warnings
        );
        assert!(a.report.detected_landmarks.is_some(), "{name} seed {seed}");
        match a.landmark_source {
            LandmarkSource::Geometric => {
                // Detected input landmarks land within 1 cm of the bust's detected ones.
                for r in a.report.landmark_residuals_m {
                    assert!(
                        r.expect("all four detected") < 0.01,
                        "{name} seed {seed}: {r:?}"
                    );
                }
            }
            LandmarkSource::None => assert!(!require_geometric, "{name} seed {seed}"),
            other => panic!("{name} seed {seed}: source {other:?}"),
        }
        assert!(
            a.report.face_coverage > 0.95,
            "{name} seed {seed}: {:?}",
            a.report
        );
        if seed == 0 || seed == 100 {
            eprintln!("{name}: report {:?}", a.report);
        }
        assert!(
            (a.similarity.scale * t.scale - 1.0).abs() < 0.01,
            "{name} seed {seed}: scale {} vs true {}",
            a.similarity.scale,
            1.0 / t.scale
        );
        worst = worst.max(e);
        sum2 += e * e;
    }
    eprintln!(
        "{name}: {n} seeds, face RMS mean-square-root {:.3} mm, worst {:.3} mm",
        (sum2 / n as f64).sqrt() * 1e3,
        worst * 1e3
    );
    worst
}

#[test]
fn ponytail_20_random_similarities_within_3mm() {
    let worst = sweep("ponytail", &fixture_full("ponytail"), 0..20, true);
    assert!(worst <= 0.003, "worst face RMS {:.2} mm", worst * 1e3);
}

#[test]
fn bob_20_random_similarities_within_3mm() {
    let worst = sweep("bob", &fixture_full("bob"), 100..120, true);
    assert!(worst <= 0.003, "worst face RMS {:.2} mm", worst * 1e3);
}

#[test]
fn generated_styles_within_3mm() {
    // Fewer seeds here to keep the run short; the 20-seed sweeps are on the committed fixtures.
    for style in [hair_synth::Style::ShortCrop, hair_synth::Style::Curly] {
        let t0 = std::time::Instant::now();
        let case = hair_synth::generate(style, &hair_synth::SynthOptions::small()).expect("synth");
        eprintln!("generated {} in {:?}", style.name(), t0.elapsed());
        let worst = sweep(style.name(), &case.full, 200..202, false);
        assert!(
            worst <= 0.003,
            "{}: worst face RMS {:.2} mm",
            style.name(),
            worst * 1e3
        );
    }
}

fn moved_landmarks(bust: &hair_align::BustRef, t: &Similarity) -> Landmarks {
    let l = bust.landmarks;
    Landmarks {
        left_eye: t.apply(l.left_eye),
        right_eye: t.apply(l.right_eye),
        nose_tip: l.nose_tip.map(|p| t.apply(p)),
        chin: l.chin.map(|p| t.apply(p)),
    }
}

#[test]
fn user_3d_landmarks_are_used_and_reported() {
    let bust = bust();
    let full = fixture_full("bob");
    for seed in 300..303 {
        let t = random_similarity(seed);
        let lm = moved_landmarks(&bust, &t);
        let (e, a) = align_one(&full, &bust, &t, |_| LandmarkInput::Points(lm));
        eprintln!(
            "points seed {seed}: face RMS {:.3} mm, report {:?}",
            e * 1e3,
            a.report
        );
        assert_eq!(a.landmark_source, LandmarkSource::Points);
        assert_eq!(
            a.report.starts, 1,
            "a good landmark start needs no geometric starts"
        );
        assert!(a.report.warnings.is_empty(), "{:?}", a.report.warnings);
        assert!(e <= 0.003, "face RMS {:.2} mm", e * 1e3);
        for r in a.report.landmark_residuals_m.iter().flatten() {
            assert!(*r < 0.002, "landmark residual {r} m");
        }
    }
}

#[test]
fn wrong_landmarks_fall_back_to_geometric_starts() {
    let bust = bust();
    let full = fixture_full("bob");
    let t = random_similarity(310);
    let mut lm = moved_landmarks(&bust, &t);
    // The left eye on the chin, the chin on the top of the head, the nose behind the neck.
    lm.left_eye = lm.chin.expect("chin");
    lm.chin = Some(t.apply(glam::Vec3::new(0.0, 0.85, 0.0)));
    lm.nose_tip = Some(t.apply(glam::Vec3::new(0.0, 0.5, -0.2)));
    let (e, a) = align_one(&full, &bust, &t, |_| LandmarkInput::Points(lm));
    eprintln!(
        "bad landmarks: face RMS {:.3} mm, warnings {:?}",
        e * 1e3,
        a.report.warnings
    );
    assert_eq!(a.landmark_source, LandmarkSource::Points);
    assert!(!a.report.warnings.is_empty());
    assert!(a.report.starts > 1);
    assert!(e <= 0.003, "face RMS {:.2} mm", e * 1e3);
}

#[test]
fn landmarks_from_2d_views_are_back_projected() {
    let bust = bust();
    let full = fixture_full("ponytail");
    for seed in 320..322 {
        let t = random_similarity(seed);
        let lm = moved_landmarks(&bust, &t);
        let moved = t.apply_mesh(&full);
        let (lo, hi) = moved.bounding_box();
        let views = hair_render::standard_views(
            lo,
            hi,
            &hair_render::views::ViewOptions::default().with_size(256),
        )
        .expect("views");
        let front = views
            .into_iter()
            .find(|v| v.name == "front")
            .expect("front");
        let points = lm
            .as_array()
            .map(|p| p.and_then(|p| front.camera.project(p).map(|(px, _)| px)));
        let vl = vec![ViewLandmarks {
            view: front,
            points,
        }];
        let back = hair_align::back_project(&moved, &vl).expect("back-project");
        for (k, b) in back.iter().enumerate() {
            let b = b.expect("every landmark hits the mesh");
            let truth = lm.as_array()[k].expect("all four");
            // The surface point in front of each landmark: within 2 cm (bust units × scale).
            assert!(
                (b - truth).length() < 0.02 * t.scale as f32,
                "{}: {} m off",
                hair_align::align::LANDMARK_NAMES[k],
                (b - truth).length()
            );
        }
        let (e, a) = align_one(&full, &bust, &t, |_| LandmarkInput::Views(vl.clone()));
        eprintln!(
            "views seed {seed}: face RMS {:.3} mm, residuals {:?}",
            e * 1e3,
            a.report.landmark_residuals_m
        );
        assert_eq!(a.landmark_source, LandmarkSource::Views);
        assert_eq!(a.report.starts, 1);
        assert!(e <= 0.003, "face RMS {:.2} mm", e * 1e3);
    }
}

#[test]
fn a_user_supplied_bust_works_too() {
    // Another bust in our frame: the bundled one 12% larger, raised 4 cm and turned 5° about Y,
    // with its landmarks moved along; the head fitted to it is the fixture moved the same way.
    let b = bust();
    let u = Similarity::new(
        1.12,
        glam::DQuat::from_rotation_y(5f64.to_radians()),
        glam::DVec3::new(0.0, 0.04, 0.0),
    );
    let user = hair_align::BustRef::new(
        u.apply_mesh(&b.mesh),
        u.apply_mesh(&b.scalp_patch),
        moved_landmarks(&b, &u),
    );
    let full = u.apply_mesh(&fixture_full("bob"));
    for seed in 400..402 {
        let t = random_similarity(seed);
        let (e, a) = align_one(&full, &user, &t, |_| LandmarkInput::None);
        eprintln!("user bust seed {seed}: face RMS {:.3} mm", e * 1e3);
        assert!(e <= 0.003, "face RMS {:.2} mm", e * 1e3);
        assert!((a.similarity.scale * t.scale - 1.0).abs() < 0.01);
    }
}

#[test]
fn geometric_detector_finds_the_bust_features_and_rejects_garbage() {
    let bust = bust();
    let l = bust.landmarks;
    let d = hair_align::detect_landmarks(bust.mesh.positions(), &l).expect("detected on the bust");
    let ipd = l.ipd();
    let near = |a: glam::Vec3, b: glam::Vec3| (a - b).length();
    eprintln!(
        "bust: detected − given: eyes {:.1} / {:.1} mm, nose {:.1} mm, chin {:.1} mm",
        near(d.left_eye, l.left_eye) * 1e3,
        near(d.right_eye, l.right_eye) * 1e3,
        near(d.nose_tip.expect("nose"), l.nose_tip.expect("nose")) * 1e3,
        near(d.chin.expect("chin"), l.chin.expect("chin")) * 1e3
    );
    // Within the search radius by construction; the nose tip is the most frontal point.
    for (a, b) in [(d.left_eye, l.left_eye), (d.right_eye, l.right_eye)] {
        assert!(near(a, b) <= hair_align::align::DETECT_RADIUS_IPD * ipd);
    }
    let nose = d.nose_tip.expect("nose");
    assert!(nose.z >= l.nose_tip.expect("nose").z - 1e-6);
    // Eyes left/right of the nose, nose in front of the eyes, chin below the nose.
    assert!(d.left_eye.x > nose.x && d.right_eye.x < nose.x);
    assert!(nose.z > d.left_eye.z && nose.z > d.right_eye.z);
    assert!(d.chin.expect("chin").y < nose.y);
    // Nothing near the landmarks: no detection; a bad prior: no detection.
    let far: Vec<glam::Vec3> = bust
        .mesh
        .positions()
        .iter()
        .map(|p| *p + glam::Vec3::X)
        .collect();
    assert!(hair_align::detect_landmarks(&far, &l).is_none());
    let mut bad = l;
    bad.right_eye = bad.left_eye;
    assert!(hair_align::detect_landmarks(bust.mesh.positions(), &bad).is_none());
    assert!(hair_align::detect_landmarks(&[], &l).is_none());
}
