//! Ground-truth accuracy of the volume field with **perfect surface inputs** on the committed
//! hair-synth fixtures (`fixtures/synth/{ponytail,bob}`), and the paper's ablations (no
//! Stage II, no barriers).
//!
//! Per case (see `hair_testkit::diffuse`): Ω = `full \ bust` (hair-align); every Ω vertex takes
//! the GT tangent `t` of its nearest GT strand point as tensor `t tᵀ` with confidence 1, the
//! GT region of that point (scalp from Ω's scalp labels; one constraint group for the tie), a
//! parting flag within 1 cm of the GT parting curve, and the GT parting as a barrier strip
//! (5 mm under the scalp to 8 cm above it). The error of a volume node is the oriented angle
//! between its Stage III orientation and the GT orientation there, by two metrics, both
//! printed: **knn** (normalised mean of the tangents of the 8 nearest GT points, over the
//! volume nodes with a GT point within 1 cm; the bounds are asserted on it where they
//! hold) and **coarse** (`hair_synth::Reference::coarse(p, GT_FIELD_RADIUS).orientation`, the
//! tangents averaged over a 5 mm ball, over the nodes with GT points within 5 mm).
//!
//! **Scalp boundary.** With the paper's Stage III (`w_t = 10`, `w_n = 1e6`, every scalp node
//! anchored to its normal: [`ScalpBoundary::Normal`]) the gathered shell of the ponytail — hair
//! pulled toward the tie lies on the scalp, ~1–2 cm thick — is bent toward the scalp normal
//! across its whole thickness: 32° mean / 76° p90 on the committed fixture. The default
//! [`ScalpBoundary::Gathered`] keeps the normal under loose hair and at the hairline and lays
//! the scalp target into the tangent plane under gathering hair, and the default `w_t` is 1000
//! (surface nodes keep their Stage II values): 11.2° / 25.2° (these numbers move by ~2° with the
//! node sample set). Also asserted: soft Stage III weights (`w_t = 100`, `w_n = 1`,
//! [`gt_options`]), and the medium-size cases (`SynthOptions::medium()`, 5 mm
//! envelope): ponytail and bob at the bounds, the bun at measured floors on both
//! metrics. The bun's coil: Stage II orients it by consistency (one wrap, no seam: asserted);
//! its wrap sense is not observable from unoriented inputs, both senses are reported
//! ([`CoilWrap`]).

use hair_testkit::diffuse as gt_case;

use std::sync::OnceLock;

use gt_case::{Ablation, Case, Errors, Metric, Setup};
use hair_diffuse::Region;
use hair_diffuse::{CoilWrap, DiffusionOptions, EdgeWeights, ScalpBoundary, diffuse};
use hair_synth::{Style, SynthOptions};

/// Mean oriented error bound (degrees).
const MAX_MEAN_DEG: f64 = 15.0;
/// p90 oriented error bound (degrees).
const MAX_P90_DEG: f64 = 35.0;
/// An ablation must worsen the mean by this much (degrees) ...
const WORSEN_MEAN_DEG: f64 = 3.0;
/// ... or the p90 by this much (degrees).
const WORSEN_P90_DEG: f64 = 5.0;
/// The bob's barrier ablation is also scored near the parting: volume nodes within this
/// distance of the GT parting curve (metres).
const PARTING_ZONE: f32 = 0.03;

/// Bun (medium case, default options, knn GT) mean bound: a measured floor (16.2° observed with
/// `w_t` = 1000 and the gathered scalp's lift 5° / root 30 mm; 17.2° with `w_t` = 10, lift 10°,
/// root 20 mm), not the target (degrees).
const BUN_FLOOR_MEAN_DEG: f64 = 17.0;
/// Bun (medium case, default options, knn GT) p90 bound: a measured floor (35.1° observed;
/// 38.2° with `w_t` = 10, lift 10°, root 20 mm; degrees).
const BUN_FLOOR_P90_DEG: f64 = 36.5;
/// Bun (medium case, default options, coarse GT) mean floor (15.5° observed; 16.7° with
/// `w_t` = 10, lift 10°, root 20 mm; degrees). The full-size case at 10k nodes meets the bounds on the coarse GT
/// (14.1° / 33.7°, see `xtask/src/lab/diffuse_table.rs`), not this medium one.
const BUN_COARSE_FLOOR_MEAN_DEG: f64 = 16.3;
/// Bun (medium case, default options, coarse GT) p90 floor (35.4° observed; 39.7° with
/// `w_t` = 10, lift 10°, root 20 mm; degrees).
const BUN_COARSE_FLOOR_P90_DEG: f64 = 37.0;

/// The paper's Stage III (every scalp node along its normal, `w_t = 10`).
fn paper_options() -> DiffusionOptions {
    let mut o = normal_options();
    o.w_surface = 10.0;
    o
}

/// The defaults with the paper's scalp normal (only the scalp boundary changed).
fn normal_options() -> DiffusionOptions {
    DiffusionOptions::default().with_scalp_boundary(ScalpBoundary::Normal)
}

/// A medium-size generated case, once per test binary.
fn medium(style: Style) -> &'static Setup {
    static PONYTAIL: OnceLock<Setup> = OnceLock::new();
    static BUN: OnceLock<Setup> = OnceLock::new();
    static BOB: OnceLock<Setup> = OnceLock::new();
    static WAVY: OnceLock<Setup> = OnceLock::new();
    let cell = match style {
        Style::Ponytail => &PONYTAIL,
        Style::Bun => &BUN,
        Style::Bob => &BOB,
        Style::Wavy => &WAVY,
        other => panic!("no medium case cached for {other:?}"),
    };
    cell.get_or_init(|| Setup::new(&Case::generated_with(style, &SynthOptions::medium())))
}

/// Soft Stage III weights (`w_t = 100`, `w_n = 1`) with the paper's scalp normal (see the
/// module docs).
fn gt_options() -> DiffusionOptions {
    let mut o = normal_options();
    o.w_surface = 100.0;
    o.w_scalp = 1.0;
    o
}

/// Prints both metrics of `setup` with `opts` and asserts the bounds on the knn metric
/// (they hold on it here); returns `(knn, coarse)`.
fn check_both(name: &str, setup: &Setup, opts: &DiffusionOptions) -> (Errors, Errors) {
    let s = setup.scored(Ablation::None, opts, None);
    let (knn, coarse) = (s.errors(Metric::Knn), s.errors(Metric::Coarse));
    eprintln!("{name}, coarse GT (5 mm): {coarse}");
    check_accuracy(&format!("{name}, knn GT"), &knn);
    (knn, coarse)
}

fn check_accuracy(name: &str, e: &Errors) {
    eprintln!("{name}: {e}");
    assert!(e.samples > 2000, "{name}: only {} scored nodes", e.samples);
    assert!(
        e.mean <= MAX_MEAN_DEG,
        "{name}: mean {:.2}° > {MAX_MEAN_DEG}°",
        e.mean
    );
    assert!(
        e.p90 <= MAX_P90_DEG,
        "{name}: p90 {:.2}° > {MAX_P90_DEG}°",
        e.p90
    );
}

fn check_worse(name: &str, full: &Errors, ablated: &Errors) {
    eprintln!("{name}: {ablated} (full method: {full})");
    assert!(
        ablated.mean >= full.mean + WORSEN_MEAN_DEG || ablated.p90 >= full.p90 + WORSEN_P90_DEG,
        "{name}: ablation does not worsen the error measurably: {ablated} vs {full}"
    );
}

#[test]
fn ponytail_fixture_accuracy_and_ablations() {
    let setup = Setup::new(&Case::fixture("ponytail"));
    let paper = setup.errors_with(Ablation::None, &paper_options());
    eprintln!("ponytail, paper's scalp normal (not asserted): {paper}");
    let (default, _) = check_both(
        "ponytail, defaults (gathered scalp boundary)",
        &setup,
        &DiffusionOptions::default(),
    );
    assert!(
        default.mean + 10.0 <= paper.mean,
        "the gathered scalp boundary must beat the paper's normal: {default} vs {paper}"
    );
    let defaults = DiffusionOptions::default();
    check_worse(
        "ponytail without Stage II, defaults",
        &default,
        &setup.errors_with(Ablation::NoStageTwo, &defaults),
    );
    check_worse(
        "ponytail without barriers, defaults",
        &default,
        &setup.errors_with(Ablation::NoBarriers, &defaults),
    );
    let opts = gt_options();
    let full = setup.errors_with(Ablation::None, &opts);
    check_accuracy("ponytail (w_t 100, w_n 1)", &full);
    let bfs = setup.errors_with(Ablation::NoStageTwoBfs, &opts);
    eprintln!("ponytail without Stage II, BFS-consistent signs (not asserted): {bfs}");
    check_worse(
        "ponytail without Stage II",
        &full,
        &setup.errors_with(Ablation::NoStageTwo, &opts),
    );
    // The ponytail's "barrier" is the inside-Ω pruning: without it the tail couples to the
    // hair behind it.
    check_worse(
        "ponytail without barriers",
        &full,
        &setup.errors_with(Ablation::NoBarriers, &opts),
    );
}

#[test]
fn ponytail_medium_accuracy() {
    let setup = medium(Style::Ponytail);
    let paper = setup.errors_with(Ablation::None, &paper_options());
    eprintln!("medium ponytail, paper's scalp normal (not asserted): {paper}");
    check_both(
        "medium ponytail, defaults",
        setup,
        &DiffusionOptions::default(),
    );
}

#[test]
fn bob_medium_accuracy() {
    let setup = medium(Style::Bob);
    let (default, _) = check_both("medium bob, defaults", setup, &DiffusionOptions::default());
    // No gathering on a bob: the default boundary is the paper's there.
    let normal = setup.errors_with(Ablation::None, &normal_options());
    assert!(
        (default.mean - normal.mean).abs() < 1e-9,
        "{default} vs {normal}"
    );
    // The default w_t = 1000 keeps the surface nodes at their Stage II values; the paper's 10
    // blurs the field near the surface (12.0° → 10.0° mean observed).
    let paper = setup.errors_with(Ablation::None, &paper_options());
    eprintln!("medium bob, paper's w_t = 10: {paper}");
    assert!(default.mean + 1.0 <= paper.mean, "{default} vs {paper}");
}

/// The wavy style meets the bounds on both metrics, and the default inverse-square edge
/// weights beat the paper's unit weights there (medium case, 10k nodes: knn 15.5° → 14.2°,
/// coarse 15.3° → 14.0° observed; the full-size case 15.8° → 14.3° / 15.4° → 13.9°).
#[test]
fn wavy_medium_accuracy_and_edge_weights() {
    let setup = medium(Style::Wavy);
    let (default, coarse) =
        check_both("medium wavy, defaults", setup, &DiffusionOptions::default());
    check_accuracy("medium wavy, defaults, coarse GT", &coarse);
    let uniform = setup.errors_with(
        Ablation::None,
        &DiffusionOptions::default().with_edge_weights(EdgeWeights::Uniform),
    );
    eprintln!("medium wavy, unit edge weights: {uniform}");
    assert!(
        default.mean + 0.8 <= uniform.mean,
        "inverse-square edge weights must beat unit ones: {default} vs {uniform}"
    );
}

#[test]
fn bun_medium_floor() {
    let setup = medium(Style::Bun);
    let paper = setup.errors_with(Ablation::None, &paper_options());
    let s = setup.scored(Ablation::None, &DiffusionOptions::default(), None);
    let (default, coarse) = (s.errors(Metric::Knn), s.errors(Metric::Coarse));
    eprintln!("medium bun: paper's scalp normal {paper}; defaults {default}; coarse GT {coarse}");
    assert!(default.samples > 2000, "{default}");
    assert!(
        default.mean <= BUN_FLOOR_MEAN_DEG && default.p90 <= BUN_FLOOR_P90_DEG,
        "medium bun above its floor ({BUN_FLOOR_MEAN_DEG}° / {BUN_FLOOR_P90_DEG}°): {default}"
    );
    assert!(
        coarse.mean <= BUN_COARSE_FLOOR_MEAN_DEG && coarse.p90 <= BUN_COARSE_FLOOR_P90_DEG,
        "medium bun above its coarse floor: {coarse}"
    );
    assert!(default.mean + 10.0 <= paper.mean, "{default} vs {paper}");
}

/// The bun's coil gets one wrap: no two neighbouring constrained surface nodes oppose, in
/// either wrap sense; `CoilWrap::Auto` gives the GT's sense (its coil within 60° on average),
/// `Reverse` the other (worse than 120°), and both leave the gathered hair alone.
#[test]
fn bun_coil_has_one_wrap_and_both_senses_are_reported() {
    let setup = medium(Style::Bun);
    let graph = setup.graph(true, true);
    let inputs = &setup.nodes.inputs;
    let m = graph.surface_count();
    let mut region_errors = Vec::new();
    for wrap in [CoilWrap::Auto, CoilWrap::Reverse] {
        let opts = DiffusionOptions::default().with_coil_wrap(wrap);
        let d = diffuse(&graph, inputs, &opts).expect("diffuse");
        let o = &d.stage2.orientations;
        let constrained = |i: usize| matches!(inputs.regions[i], Region::Constrained { .. });
        let (mut edges, mut oppose) = (0usize, 0usize);
        for (i, j) in graph.edges() {
            if i < m && j < m && constrained(i) && constrained(j) {
                edges += 1;
                if o[i].dot(o[j]) < -0.5 {
                    oppose += 1;
                }
            }
        }
        let rep = &d.stage2.report;
        eprintln!("medium bun, {wrap:?}: {oppose} of {edges} coil edges oppose; {rep:?}");
        assert!(edges > 300, "{edges}");
        assert_eq!(oppose, 0, "{wrap:?}: the coil has a seam");
        assert_eq!(rep.coil_pieces, 1, "{rep:?}");
        let s = setup.score_field(&graph, &d.stage3.orientations, None);
        let (all, parts) = s.by_region(Metric::Knn);
        let (call, cparts) = s.by_region(Metric::Coarse);
        eprintln!(
            "medium bun, {wrap:?}: all {all} / coarse {call}; gathering {} / coarse {}; \
             coil {} / coarse {}",
            parts[1], cparts[1], parts[2], cparts[2]
        );
        region_errors.push((parts[1], parts[2]));
    }
    let (auto, rev) = (&region_errors[0], &region_errors[1]);
    assert!(auto.1.mean < 60.0, "Auto coil {}", auto.1);
    assert!(rev.1.mean > 120.0, "Reverse coil {}", rev.1);
    assert!(
        (auto.0.mean - rev.0.mean).abs() < 1.0,
        "{} vs {}",
        auto.0,
        rev.0
    );
}

#[test]
fn bob_fixture_accuracy_and_ablations() {
    let case = Case::fixture("bob");
    let parting = case.parting.clone().expect("the bob has a parting");
    let setup = Setup::new(&case);
    assert!(
        !setup.barrier.is_empty(),
        "the GT parting gives a barrier strip"
    );
    check_both("bob, defaults", &setup, &DiffusionOptions::default());
    check_accuracy(
        "bob, paper's scalp normal",
        &setup.errors_with(Ablation::None, &paper_options()),
    );
    let opts = gt_options();
    let full = setup.errors_with(Ablation::None, &opts);
    check_accuracy("bob (w_t 100, w_n 1)", &full);
    let bfs = setup.errors_with(Ablation::NoStageTwoBfs, &opts);
    eprintln!("bob without Stage II, BFS-consistent signs (not asserted): {bfs}");
    check_worse(
        "bob without Stage II",
        &full,
        &setup.errors_with(Ablation::NoStageTwo, &opts),
    );
    // The parting barrier, by contrast, is NOT measurable with perfect inputs (Stage I has
    // nothing to fill across the parting, and parting nodes do not seed Stage II): the numbers
    // are reported, not asserted (see the crate report).
    let paper = paper_options();
    let global = setup.errors_with(Ablation::NoPartingBarrier, &paper);
    eprintln!("bob without the parting barrier, paper weights, all nodes: {global}");
    let zone = Some((parting.as_slice(), PARTING_ZONE));
    for (name, o) in [("paper weights", &paper), ("w_t 100, w_n 1", &opts)] {
        let near = setup.errors_near(Ablation::None, o, zone);
        let near_cut = setup.errors_near(Ablation::NoPartingBarrier, o, zone);
        assert!(near.samples > 100, "{near}");
        eprintln!(
            "bob within 3 cm of the parting, {name}: with barrier {near}; without {near_cut}"
        );
    }
}
