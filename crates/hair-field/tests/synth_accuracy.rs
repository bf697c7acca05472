//! Accuracy of the direction field on hair-synth ground truth.
//!
//! Data: `SynthOptions::medium()` cases (6000 strands, 5 mm envelope voxels, 4 mm dilation,
//! 384² views; generated once per test binary), where the thresholds are asserted; and
//! the committed small cases (`fixtures/synth/{ponytail,bob}`, 12.5 mm envelope, 256² views;
//! also regenerated with their degraded sets), where bounds relative to the oracle floor are
//! asserted. Ω = the hair-coloured faces of `full.glb`, G-buffers of Ω ∪ the rest of `full.glb`
//! from the case's cameras; degraded gray sets from `hair_synth::render::degraded_sets`.
//!
//! Metric (`common::Score`): for each observed vertex `v` with direction `d`, unit normal `n`
//! and nearest GT strand point (tangent `t`, distance `δ`):
//! - **plane** (the headline): `acos |d·t̂|`, `t̂ = normalize(t − (t·n) n)` (the GT tangent
//!   projected onto the vertex's tangent plane: what a surface direction field can represent at
//!   all), averaged over the *outer layer*, the observed vertices with `δ ≤ 5 mm`
//!   (`common::OUTER_DISTANCE`);
//! - **raw**: `acos |d·t|` over all observed vertices (the literal metric; strands
//!   cross the smoothed, dilated envelope at an angle, so it carries a floor of its own).
//!
//! The `oracle` field lifts the GT tangents themselves (projected into each view) and measures
//! the floor that lifting, aggregation and the metric set.

mod common;

use std::path::PathBuf;
use std::sync::OnceLock;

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
        m.gray.observed as f64 > 0.75 * m.gray.vertices as f64,
        "{name}: observed {}/{}",
        m.gray.observed,
        m.gray.vertices
    );
    // Perfect guidance adds little to the floor of the representation.
    assert!(
        m.gray.mean_deg <= m.oracle.mean_deg + 3.0,
        "{name}: gray {:.2}° vs oracle floor {:.2}°",
        m.gray.mean_deg,
        m.oracle.mean_deg
    );
    assert!(
        m.gray.plane_mean_deg <= m.oracle.plane_mean_deg + 3.0,
        "{name}: gray (plane) {:.2}° vs oracle floor {:.2}°",
        m.gray.plane_mean_deg,
        m.oracle.plane_mean_deg
    );
    // The classical cues are far weaker than LMM-style guidance.
    assert!(
        m.dog.mean_deg > m.gray.mean_deg + 5.0 && m.dog.mean_deg < 45.0,
        "{name}: dog {:.2}",
        m.dog.mean_deg
    );
    assert!(
        m.curvature.mean_deg > m.gray.mean_deg + 5.0 && m.curvature.mean_deg < 50.0,
        "{name}: curvature {:.2}",
        m.curvature.mean_deg
    );
}

fn degraded_assertions(name: &str, m: &Measured) {
    assert_eq!(m.degraded.len(), 3, "{name}");
    for (k, s) in &m.degraded {
        // Each degradation costs accuracy ...
        assert!(
            s.mean_deg >= m.gray.mean_deg - 0.5,
            "{name} {k}: {:.2}",
            s.mean_deg
        );
        // ... blur + noise and a missing view little; 15% of each view rotated by 90° more
        // (regression bounds relative to the floor, not the 15°).
        let margin = if *k == "wrong_orientation" { 12.0 } else { 6.0 };
        assert!(
            s.plane_mean_deg <= m.oracle.plane_mean_deg + margin,
            "{name} {k}: {:.2}° vs floor {:.2}°",
            s.plane_mean_deg,
            m.oracle.plane_mean_deg
        );
    }
}

#[test]
fn bob_meets_the_perfect_threshold_on_the_tangent_plane_metric() {
    let m = measure_generated(Style::Bob);
    common_assertions("bob", &m);
    degraded_assertions("bob", &m);
    // The thresholds on the tangent-plane metric (all observed vertices): 8° with
    // perfect guidance (7.94°), 15° with each degraded set (blur + noise 10.27°, wrong
    // orientation 13.96° — 15.7° before the view-balanced robust aggregation — missing view
    // 10.17°).
    assert!(m.gray.plane_mean_deg <= 8.0, "{:.2}", m.gray.plane_mean_deg);
    for (k, s) in &m.degraded {
        assert!(s.plane_mean_deg <= 15.0, "{k}: {:.2}", s.plane_mean_deg);
    }
}

#[test]
fn ponytail_is_within_the_floor_of_its_geometry() {
    let m = measure_generated(Style::Ponytail);
    common_assertions("ponytail", &m);
    degraded_assertions("ponytail", &m);
    // The ponytail's floor is high (tie, ponytail tube, coarse envelope): the oracle itself is
    // above 8° on both metrics, so the 8° is out of reach for any surface field here.
    assert!(m.oracle.mean_deg > 8.0, "floor {:.2}", m.oracle.mean_deg);
}

#[test]
fn committed_cases_read_from_their_folders() {
    // The committed folders through read_guidance: same bounds relative to the floor.
    for name in ["bob", "ponytail"] {
        let m = measure_committed(name);
        common_assertions(&format!("committed {name}"), &m);
        assert!(
            m.oracle.plane_mean_deg < 10.0,
            "{name}: {:.2}",
            m.oracle.plane_mean_deg
        );
    }
}

// ---------------------------------------------------------------------------------------------
// Medium cases: the thresholds.

/// Scores of every cue of a medium case, by cue name.
struct MediumScores(Vec<(&'static str, Score)>);

impl MediumScores {
    fn get(&self, k: &str) -> Score {
        self.0
            .iter()
            .find(|(n, _)| *n == k)
            .unwrap_or_else(|| panic!("cue {k}"))
            .1
    }
}

/// A medium case's inputs, generated once per test binary.
fn medium_case(style: Style) -> &'static CaseInputs {
    static BOB: OnceLock<CaseInputs> = OnceLock::new();
    static PONYTAIL: OnceLock<CaseInputs> = OnceLock::new();
    let cell = match style {
        Style::Bob => &BOB,
        Style::Ponytail => &PONYTAIL,
        s => panic!("no cached medium case for {}", s.name()),
    };
    cell.get_or_init(|| {
        generated_inputs(&hair_synth::generate(style, &SynthOptions::medium()).unwrap())
    })
}

fn medium(style: Style) -> MediumScores {
    let c = medium_case(style);
    let scores: Vec<_> = cue_fields(
        c,
        &OrientationOptions::default(),
        &hair_field::LiftOptions::default(),
    )
    .into_iter()
    .map(|(k, f)| (k, score(&c.scene.omega, &f, &c.reference)))
    .collect();
    for (k, s) in &scores {
        eprintln!(
            "medium {} {k:>17}: plane(outer) {:.2}°, raw {:.2}° (outer {}/{} observed of {})",
            style.name(),
            s.outer_plane_deg,
            s.mean_deg,
            s.outer,
            s.observed,
            s.vertices
        );
    }
    assert_eq!(scores.len(), 7, "oracle, gray, 3 degraded, dog, curvature");
    MediumScores(scores)
}

fn medium_common(name: &str, m: &MediumScores) {
    let (o, g) = (m.get("oracle"), m.get("gray"));
    // Most of Ω is seen, and nearly every observed vertex is in the outer layer.
    assert!(g.observed as f64 > 0.8 * g.vertices as f64, "{name}: {g:?}");
    assert!(g.outer as f64 > 0.97 * g.observed as f64, "{name}: {g:?}");
    // The plane metric removes most of the crossing-angle floor of the raw one.
    assert!(o.outer_plane_deg < 6.0, "{name}: oracle {o:?}");
    assert!(o.mean_deg > o.outer_plane_deg + 2.0, "{name}: oracle {o:?}");
    // Perfect guidance is close to the floor on both metrics.
    assert!(
        g.outer_plane_deg <= o.outer_plane_deg + 3.5,
        "{name}: {g:?}"
    );
    assert!(g.mean_deg <= o.mean_deg + 3.5, "{name}: {g:?}");
    // Each degradation costs accuracy.
    for k in common::DEGRADED_KINDS {
        let s = m.get(k);
        assert!(s.outer_plane_deg > g.outer_plane_deg, "{name} {k}: {s:?}");
    }
    // The classical cues are far weaker than LMM-style guidance, and better than chance (the
    // mean unoriented angle of a random tangent direction is 45°).
    for k in ["dog", "curvature"] {
        let s = m.get(k);
        assert!(
            s.outer_plane_deg > g.outer_plane_deg + 10.0 && s.outer_plane_deg < 45.0,
            "{name} {k}: {s:?}"
        );
    }
}

#[test]
fn medium_bob_meets_both_thresholds() {
    let m = medium(Style::Bob);
    medium_common("bob", &m);
    // The thresholds, on the plane metric over the outer layer: ≤ 8° with perfect
    // guidance (measured 6.0°), ≤ 15° with each degraded set (blur + noise 7.4°, wrong
    // orientation 14.5°, missing view 7.9°; pooled mean without view balancing: 16.0°).
    let g = m.get("gray");
    assert!(g.outer_plane_deg <= 8.0, "{g:?}");
    for k in common::DEGRADED_KINDS {
        let s = m.get(k);
        assert!(s.outer_plane_deg <= 15.0, "{k}: {s:?}");
    }
    // Raw metric (measured 9.0° perfect): the crossing floor (oracle 7.5°) keeps it above 8°.
    assert!(g.mean_deg <= 10.0, "{g:?}");
}

#[test]
fn medium_ponytail_meets_the_degraded_threshold_and_a_floor_for_perfect() {
    let m = medium(Style::Ponytail);
    medium_common("ponytail", &m);
    // Perfect guidance: 8.3° (> 8°: floor, not the target). The oracle is 5.0°: the 3° gap is
    // the 2D estimator (kernel 19 at 384² on the narrow tail and at the tie).
    let g = m.get("gray");
    assert!(g.outer_plane_deg <= 8.8, "{g:?}");
    // Degraded: blur + noise 10.9° and missing view 9.9° meet 15°; wrong orientation 16.0°
    // (floor: 15% of each view rotated by 90°, on a surface most of which 1–2 views see).
    for k in ["blur_noise", "missing_view"] {
        let s = m.get(k);
        assert!(s.outer_plane_deg <= 15.0, "{k}: {s:?}");
    }
    let s = m.get("wrong_orientation");
    assert!(s.outer_plane_deg <= 16.5, "{s:?}");
}

/// The structure tensor's kernel (paper: 19, the default) is the bottleneck on the ponytail:
/// with kernel 31 (σ ≈ 5.2 px at 384²) every threshold holds on both medium cases. Measured:
/// ponytail gray 7.4°, blur + noise 9.0°, wrong orientation 13.4°, missing view 8.9°; bob
/// 5.7 / 6.2 / 12.4 / 7.5°.
#[test]
fn medium_cases_meet_every_threshold_with_kernel_31() {
    let orient = OrientationOptions::default()
        .with_structure_tensor(hair_field::StructureTensorOptions::default().with_kernel_size(31));
    let lift = hair_field::LiftOptions::default();
    for style in [Style::Ponytail, Style::Bob] {
        let c = medium_case(style);
        let sc = |imgs: &common::Images| {
            let f =
                field_from_images_with(&c.scene, &c.rendered, imgs, Prep::Direct, &orient, &lift);
            score(&c.scene.omega, &f, &c.reference)
        };
        let g = sc(&c.gray);
        eprintln!("{} kernel 31 gray: {:.2}°", style.name(), g.outer_plane_deg);
        assert!(g.outer_plane_deg <= 8.0, "{}: {g:?}", style.name());
        for (k, imgs) in &c.degraded {
            let s = sc(imgs);
            eprintln!("{} kernel 31 {k}: {:.2}°", style.name(), s.outer_plane_deg);
            assert!(s.outer_plane_deg <= 15.0, "{} {k}: {s:?}", style.name());
        }
    }
}
