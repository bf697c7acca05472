//! Accuracy of the direction field on the committed hair-synth cases (`fixtures/synth/{ponytail,
//! bob}`): Ω = the hair-coloured faces of `full.glb`, G-buffers of Ω ∪ the rest of `full.glb`
//! from `views/cameras.json`, guidance read with [`hair_field::read_guidance`]; the degraded
//! gray sets come from `hair_synth::render::degraded_sets` of the regenerated case (the small
//! fixtures carry no `degraded/` folder).
//!
//! Metric (see `common::score`): mean unoriented angle between observed vertex directions and the
//! nearest GT tangent — `raw` (the tangent as it is) and `plane` (projected onto Ω's tangent
//! plane). The `oracle` field lifts the GT tangents themselves and measures the floor that the
//! surface representation, lifting, aggregation and the metric set: on these cases the GT strands
//! cross the smoothed, dilated envelope at ~12° on average, so the raw metric cannot reach the
//! issue's 8° for any surface field. The asserted bounds are the thresholds where they
//! are met, and otherwise "within a small margin of the oracle floor" (not loosened targets).

mod common;

use std::path::PathBuf;

use common::*;
use hair_field::{OrientationOptions, curvature_field, read_guidance};
use hair_render::{ViewImageKind, ViewsDir};
use hair_synth::{Reference, Style, SynthOptions};

struct Measured {
    oracle: Score,
    gray: Score,
    dog: Score,
    curvature: Score,
    degraded: Vec<(&'static str, Score)>,
}

type Images = Vec<Option<hair_field::ImageF32>>;

fn measure(
    name: &str,
    full: &hair_mesh::TriMesh,
    reference: &Reference,
    views: &[hair_render::View],
    gray: &Images,
    renders: &Images,
    degraded_sets: &[(&'static str, Images)],
) -> Measured {
    let scene = split_hair(full);
    let rendered = render(&scene, views);
    let st = OrientationOptions::default();
    let oracle: Vec<_> = rendered
        .iter()
        .map(|r| oracle_orientation(&scene, r, reference))
        .collect();
    let sc = |f| score(&scene.omega, &f, reference);
    let m_oracle = sc(field_from_orientations(&scene, &rendered, &oracle));
    let m_gray = sc(field_from_images(
        &scene,
        &rendered,
        gray,
        Prep::Direct,
        &st,
    ));
    let m_dog = sc(field_from_images(
        &scene,
        &rendered,
        renders,
        Prep::Dog,
        &st,
    ));
    let m_curv = sc(curvature_field(&scene.omega));
    let degraded: Vec<_> = degraded_sets
        .iter()
        .map(|(k, imgs)| {
            (
                *k,
                sc(field_from_images(
                    &scene,
                    &rendered,
                    imgs,
                    Prep::Direct,
                    &st,
                )),
            )
        })
        .collect();
    let show = |k: &str, s: &Score| {
        eprintln!(
            "{name} {k:>17}: raw {:.2}° (median {:.2}°), plane {:.2}°, observed {}/{}",
            s.mean_deg, s.median_deg, s.plane_mean_deg, s.observed, s.vertices
        )
    };
    show("oracle", &m_oracle);
    show("gray", &m_gray);
    for (k, s) in &degraded {
        show(k, s);
    }
    show("dog", &m_dog);
    show("curvature", &m_curv);
    Measured {
        oracle: m_oracle,
        gray: m_gray,
        dog: m_dog,
        curvature: m_curv,
        degraded,
    }
}

/// A generated case (the code the committed fixtures come from, `cargo xtask fixtures`) with
/// its degraded gray sets.
fn measure_generated(style: Style) -> Measured {
    let case = hair_synth::generate(style, &SynthOptions::small()).unwrap();
    let reference = Reference::from_case(&case);
    let views: Vec<_> = case.views.iter().map(|v| v.view.clone()).collect();
    let gray: Images = case.views.iter().map(|v| Some(luma(&v.gray))).collect();
    let renders: Images = case.views.iter().map(|v| Some(luma(&v.render))).collect();
    let mut degraded = Vec::new();
    for (kind, set) in hair_synth::render::degraded_sets(&case) {
        if !matches!(kind, "blur_noise" | "wrong_orientation" | "missing_view") {
            continue; // the other kinds leave the gray images untouched
        }
        let imgs: Images = views
            .iter()
            .map(|v| {
                set.iter()
                    .find(|d| d.view.name == v.name)
                    .map(|d| luma(&d.gray))
            })
            .collect();
        degraded.push((kind, imgs));
    }
    measure(
        style.name(),
        &case.full,
        &reference,
        &views,
        &gray,
        &renders,
        &degraded,
    )
}

/// A committed case folder read as the pipeline reads one: `full.glb`, `gt.*`, and the views
/// folder through [`read_guidance`].
fn measure_committed(name: &str) -> Measured {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/synth")
        .join(name);
    let (full, _) =
        hair_mesh::io::read_mesh(&dir.join("full.glb"), hair_mesh::Validation::Strict).unwrap();
    let reference = Reference::load(&dir).unwrap();
    let vd = ViewsDir::open(&dir.join("views")).unwrap();
    let read = |kind| -> Images {
        (0..vd.views().len())
            .map(|i| read_guidance(&vd, i, kind).unwrap())
            .collect()
    };
    let gray = read(ViewImageKind::Gray);
    let renders = read(ViewImageKind::Render);
    assert!(
        gray.iter().all(Option::is_some),
        "{name}: every view has a gray image"
    );
    measure(
        &format!("committed {name}"),
        &full,
        &reference,
        vd.views(),
        &gray,
        &renders,
        &[],
    )
}

fn common_assertions(name: &str, m: &Measured) {
    // Most of Ω is seen.
    assert!(
        m.gray.observed as f64 > 0.8 * m.gray.vertices as f64,
        "{name}: observed {}/{}",
        m.gray.observed,
        m.gray.vertices
    );
    // Perfect guidance adds little to the floor of the representation.
    assert!(
        m.gray.mean_deg <= m.oracle.mean_deg + 2.5,
        "{name}: gray {:.2}° vs oracle floor {:.2}°",
        m.gray.mean_deg,
        m.oracle.mean_deg
    );
    assert!(
        m.gray.plane_mean_deg <= m.oracle.plane_mean_deg + 2.5,
        "{name}: gray (plane) {:.2}° vs oracle floor {:.2}°",
        m.gray.plane_mean_deg,
        m.oracle.plane_mean_deg
    );
    // Each degradation costs accuracy; the classical cues are far weaker than LMM-style
    // guidance.
    for (k, s) in &m.degraded {
        assert!(
            s.mean_deg >= m.gray.mean_deg - 0.5,
            "{name} {k}: {:.2}",
            s.mean_deg
        );
    }
    assert!(m.dog.mean_deg > m.gray.mean_deg + 5.0 && m.dog.mean_deg < 45.0);
    assert!(m.curvature.mean_deg > m.gray.mean_deg + 5.0 && m.curvature.mean_deg < 50.0);
}

#[test]
fn bob_meets_the_thresholds_on_the_tangent_plane_metric() {
    let m = measure_generated(Style::Bob);
    common_assertions("bob", &m);
    assert_eq!(m.degraded.len(), 3);
    // The thresholds, met on the tangent-plane metric.
    assert!(m.gray.plane_mean_deg <= 8.0, "{:.2}", m.gray.plane_mean_deg);
    for (k, s) in &m.degraded {
        assert!(s.plane_mean_deg <= 15.0, "{k}: {:.2}", s.plane_mean_deg);
    }
}

#[test]
fn ponytail_is_within_the_floor_of_its_geometry() {
    let m = measure_generated(Style::Ponytail);
    common_assertions("ponytail", &m);
    // The ponytail's floor is high (tie, ponytail tube): the oracle itself is above 8° raw,
    // and perfect guidance lands ~1° above 8° on the plane metric (NOT the 8°: a
    // regression bound, reported as unmet).
    assert!(m.oracle.mean_deg > 8.0, "floor {:.2}", m.oracle.mean_deg);
    assert!(
        m.gray.plane_mean_deg <= 10.0,
        "{:.2}",
        m.gray.plane_mean_deg
    );
    for (k, s) in &m.degraded {
        // blur_noise and missing_view meet the 15° on the plane metric;
        // wrong_orientation (15% of each view rotated 90°) does not (~18°): regression bound.
        let bound = if *k == "wrong_orientation" {
            20.0
        } else {
            15.0
        };
        assert!(s.plane_mean_deg <= bound, "{k}: {:.2}", s.plane_mean_deg);
    }
}

#[test]
fn committed_cases_read_from_their_folders() {
    // What does not depend on the gray images' vintage: the oracle floor, the render cue;
    // and perfect guidance well inside 10° of the floor.
    for name in ["bob", "ponytail"] {
        let m = measure_committed(name);
        assert!(
            m.gray.observed as f64 > 0.6 * m.gray.vertices as f64,
            "{name}"
        );
        assert!(
            m.oracle.plane_mean_deg < 8.0,
            "{name}: {:.2}",
            m.oracle.plane_mean_deg
        );
        assert!(m.gray.mean_deg < m.oracle.mean_deg + 10.0, "{name}");
        assert!(
            m.dog.mean_deg < 45.0 && m.curvature.mean_deg < 55.0,
            "{name}"
        );
    }
}
