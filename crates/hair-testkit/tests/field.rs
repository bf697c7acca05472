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

mod curl;

use hair_testkit::field as common;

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
    let degraded = degraded_gray(&case, &views);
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
    // perfect guidance (5.78°; 7.94° without the tangent projection and smoothing), 15° with
    // each degraded set (blur + noise 7.71°, wrong orientation 8.49° — 13.96° without the
    // spatial consensus and smoothing, 15.7° without the view-balanced robust aggregation as
    // well — missing view 8.33°).
    assert!(m.gray.plane_mean_deg <= 8.0, "{:.2}", m.gray.plane_mean_deg);
    for (k, s) in &m.degraded {
        assert!(s.plane_mean_deg <= 15.0, "{k}: {:.2}", s.plane_mean_deg);
    }
}

#[test]
fn ponytail_meets_the_plane_thresholds_above_its_raw_floor() {
    let m = measure_generated(Style::Ponytail);
    common_assertions("ponytail", &m);
    degraded_assertions("ponytail", &m);
    // The raw floor is high (tie, ponytail tube, coarse envelope: the oracle is 18.0° raw), so
    // the literal 8° is out of reach for any surface field here; on the tangent-plane
    // metric (oracle 6.85°) perfect guidance gives 7.96° and the degraded sets 10.25° (blur +
    // noise), 11.38° (wrong orientation), 8.84° (missing view).
    assert!(m.oracle.mean_deg > 8.0, "floor {:.2}", m.oracle.mean_deg);
    assert!(m.gray.plane_mean_deg <= 8.0, "{:.2}", m.gray.plane_mean_deg);
    for (k, s) in &m.degraded {
        assert!(s.plane_mean_deg <= 15.0, "{k}: {:.2}", s.plane_mean_deg);
    }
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
    fn has(&self, k: &str) -> bool {
        self.0.iter().any(|(n, _)| *n == k)
    }
}

/// A medium case's inputs, generated once per test binary.
fn medium_case(style: Style) -> &'static CaseInputs {
    static CASES: [OnceLock<CaseInputs>; 8] = [const { OnceLock::new() }; 8];
    let k = Style::ALL
        .iter()
        .position(|s| *s == style)
        .expect("a style of Style::ALL");
    CASES[k].get_or_init(|| {
        generated_inputs(&hair_synth::generate(style, &SynthOptions::medium()).unwrap())
    })
}

/// Scores of every cue of a medium case at the defaults; `classical = false` leaves out the
/// DoG and curvature cues (asserted on bob and ponytail; the other styles skip them to keep
/// the test run short).
fn medium(style: Style, classical: bool) -> MediumScores {
    let c = medium_case(style);
    let orient = OrientationOptions::default();
    let lift = hair_field::LiftOptions::default();
    let fields = if classical {
        cue_fields(c, &orient, &lift)
    } else {
        guidance_fields(c, &orient, &lift)
    };
    let scores: Vec<_> = fields.into_iter().map(|(k, f)| (k, c.score(&f))).collect();
    for (k, s) in &scores {
        eprintln!(
            "medium {} {k:>17}: plane(outer) {:.2}°, coarse {:.2}°, raw {:.2}° (outer {}/{} observed of {})",
            style.name(),
            s.outer_plane_deg,
            s.coarse_deg,
            s.mean_deg,
            s.outer,
            s.observed,
            s.vertices
        );
    }
    assert_eq!(
        scores.len(),
        if classical { 7 } else { 5 },
        "oracle, gray, 3 degraded (, dog, curvature)"
    );
    MediumScores(scores)
}

/// `gap`: how far perfect guidance may sit above the oracle on the plane and coarse metrics
/// (degrees; the raw metric gets `gap + 3`).
fn medium_common(name: &str, m: &MediumScores, gap: f64) {
    let (o, g) = (m.get("oracle"), m.get("gray"));
    // Most of Ω is seen, and nearly every observed vertex is in the outer layer.
    assert!(
        g.observed as f64 > 0.55 * g.vertices as f64,
        "{name}: {g:?}"
    );
    assert!(g.outer as f64 > 0.95 * g.observed as f64, "{name}: {g:?}");
    // The plane metric removes most of the crossing-angle floor of the raw one.
    assert!(o.mean_deg > o.outer_plane_deg + 2.0, "{name}: oracle {o:?}");
    // Perfect guidance is close to the floor on every metric.
    assert!(
        g.outer_plane_deg <= o.outer_plane_deg + gap,
        "{name}: {g:?}"
    );
    assert!(g.coarse_deg <= o.coarse_deg + gap, "{name}: {g:?}");
    assert!(g.mean_deg <= o.mean_deg + gap + 3.0, "{name}: {g:?}");
    // Each degradation costs accuracy.
    for k in common::DEGRADED_KINDS {
        let s = m.get(k);
        assert!(s.outer_plane_deg > g.outer_plane_deg, "{name} {k}: {s:?}");
        assert!(s.coarse_deg > g.coarse_deg, "{name} {k}: {s:?}");
    }
    // The classical cues are far weaker than LMM-style guidance, and no better than chance
    // allows (the mean unoriented angle of a random tangent direction is 45°).
    for k in ["dog", "curvature"].into_iter().filter(|k| m.has(k)) {
        let s = m.get(k);
        assert!(
            s.coarse_deg > g.coarse_deg + 5.0 && s.coarse_deg < 45.0,
            "{name} {k}: {s:?}"
        );
    }
}

/// The thresholds on one medium case: `[gray, blur_noise, wrong_orientation,
/// missing_view]` limits on the coarse metric (`Score::coarse_deg`) and on the plane metric
/// (`Score::outer_plane_deg`); 8 / 15 where they hold, a measured floor elsewhere (the callers
/// say why).
fn medium_limits(style: Style, coarse: [f64; 4], plane: [f64; 4]) -> MediumScores {
    let m = medium(style, matches!(style, Style::Bob | Style::Ponytail));
    let name = style.name();
    // Curly: the estimator sits ~9° above the oracle (see its test).
    medium_common(name, &m, if style == Style::Curly { 10.0 } else { 6.0 });
    for (k, (c, p)) in ["gray", "blur_noise", "wrong_orientation", "missing_view"]
        .into_iter()
        .zip(coarse.into_iter().zip(plane))
    {
        let s = m.get(k);
        assert!(
            s.coarse_deg <= c,
            "{name} {k}: coarse {:.2} > {c}",
            s.coarse_deg
        );
        assert!(
            s.outer_plane_deg <= p,
            "{name} {k}: plane {:.2} > {p}",
            s.outer_plane_deg
        );
    }
    m
}

/// Bob: every threshold on both metrics at the defaults (kernel 19 px at 256², 29 px on these
/// 384² views). Measured with the top-layer gray (`hair_synth::render::gray_image_top`), the
/// spatial consensus and tangent smoothing, coarse / plane: perfect 3.7 / 3.8°, blur + noise
/// 5.2 / 5.3°, wrong orientation 8.0 / 8.1°, missing view 5.2 / 5.3°. Raw (8.8°) keeps the
/// crossing floor (oracle 8.0°).
#[test]
fn medium_bob_meets_both_thresholds() {
    let m = medium_limits(Style::Bob, [8.0, 15.0, 15.0, 15.0], [8.0, 15.0, 15.0, 15.0]);
    let g = m.get("gray");
    assert!(g.mean_deg <= 10.0, "{g:?}");
}

/// Ponytail: every threshold on both metrics at the defaults. Measured coarse / plane: perfect
/// 4.9 / 5.5°, blur + noise 6.6 / 7.0°, wrong orientation 8.1 / 8.6°, missing view 5.8 /
/// 6.3°.
#[test]
fn medium_ponytail_meets_both_thresholds() {
    medium_limits(
        Style::Ponytail,
        [8.0, 15.0, 15.0, 15.0],
        [8.0, 15.0, 15.0, 15.0],
    );
}

/// The structure tensor's kernel at a fixed 31 px (σ ≈ 5.2 px at 384²): every threshold holds
/// on both medium cases too. Measured plane: ponytail gray 5.5°, blur + noise 6.9°, wrong
/// orientation 8.5°, missing view 6.3°; bob gray 3.8°, blur + noise 5.2°, wrong orientation
/// 7.9°.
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
            c.score(&f)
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

/// Long straight: every threshold on both metrics. Measured coarse / plane: perfect 3.8 /
/// 4.1°, blur + noise 5.5 / 5.7°, wrong orientation 8.5 / 8.7°, missing view 6.5 / 6.8°.
#[test]
fn medium_long_straight_meets_both_thresholds() {
    medium_limits(
        Style::LongStraight,
        [8.0, 15.0, 15.0, 15.0],
        [8.0, 15.0, 15.0, 15.0],
    );
}

/// Half-up: every threshold on both metrics. Measured coarse / plane: perfect 4.3 / 4.6°,
/// blur + noise 6.2 / 6.5°, wrong orientation 8.4 / 8.7°, missing view 6.3 / 6.6°.
#[test]
fn medium_half_up_meets_both_thresholds() {
    medium_limits(
        Style::HalfUp,
        [8.0, 15.0, 15.0, 15.0],
        [8.0, 15.0, 15.0, 15.0],
    );
}

/// Short crop: every threshold on both metrics (perfect and wrong orientation pass with the
/// spatial consensus, tangent projection and smoothing). The oracle (GT tangents projected,
/// lifted, aggregated) is 6.2° coarse / 6.5° plane (8.0 / 8.2° without the tangent
/// projection): 5 cm strands leave the scalp steeply and turn within a few mm, so the outer
/// layer's tangents vary faster than a surface field on a 5 mm envelope resolves. Measured
/// coarse / plane: perfect 7.2 / 7.4°, blur + noise 8.7 / 8.9°, wrong orientation 11.0 /
/// 11.2°, missing view 7.5 / 7.8°. Raw 17.2° (oracle 16.7°).
#[test]
fn medium_short_crop_meets_both_thresholds() {
    medium_limits(
        Style::ShortCrop,
        [8.0, 15.0, 15.0, 15.0],
        [8.0, 15.0, 15.0, 15.0],
    );
}

/// Wavy: every threshold on the coarse metric, and the degraded ones on the plane metric;
/// perfect guidance on the plane metric is a floor (8.5° against the oracle's 6.1°).
/// Planar waves of a few cm period turn the 2D flow within the structure tensor's window
/// (smaller kernels did not help: 12.6° plane at 11 px, 11.8° at 25–29 px with the deep gray),
/// and the nearest strand's tangent swings across the wave where the coarse GT does not.
/// Measured coarse / plane: perfect 7.3 / 8.5°, blur + noise 9.5 / 10.5°, wrong orientation
/// 12.3 / 13.3°, missing view 8.7 / 9.7°.
#[test]
fn medium_wavy_meets_the_coarse_thresholds() {
    medium_limits(
        Style::Wavy,
        [8.0, 15.0, 15.0, 15.0],
        [8.9, 15.0, 15.0, 15.0],
    );
}

/// Bun: every threshold on the coarse metric, and the degraded ones on the plane metric;
/// perfect guidance on the plane metric is a floor (8.2°, oracle 4.5°). The gap to
/// the oracle is the coil: every strand winds 1.3–2 turns through it, and on the outer
/// vertices whose GT is the coil (region constrained) the front and back of the twist cross in
/// the image (`cargo xtask lab field-diag --style bun`). Measured coarse / plane: perfect
/// 7.2 / 8.2°, blur + noise 10.5 / 11.3°, wrong orientation 10.6 / 11.4°, missing view
/// 8.1 / 8.8°.
#[test]
fn medium_bun_meets_the_coarse_thresholds() {
    medium_limits(Style::Bun, [8.0, 15.0, 15.0, 15.0], [8.6, 15.0, 15.0, 15.0]);
}

/// Curly: floors on every set. Helical curls (6 mm amplitude, 18 mm period, random phase per
/// strand) put the nearest strand's tangent ~64° off the flow; no surface field represents
/// that, and the coarse GT at 5 mm hardly averages it away at the envelope's outer layer
/// (oracle 14.8° coarse, 16.1° plane; 19.0 / 19.6° without the tangent projection). Measured
/// coarse / plane: perfect 21.4 / 22.2°, blur + noise 29.3 / 30.0°, wrong orientation 25.3 /
/// 25.9°, missing view 22.6 / 23.4°.
#[test]
fn medium_curly_is_within_its_floors() {
    medium_limits(
        Style::Curly,
        [21.9, 29.8, 25.8, 23.1],
        [22.7, 30.5, 26.4, 23.9],
    );
}
