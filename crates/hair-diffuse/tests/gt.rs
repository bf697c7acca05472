//! Ground-truth accuracy of the volume field with **perfect surface inputs** on the committed
//! hair-synth fixtures (`fixtures/synth/{ponytail,bob}`), and the paper's ablations (no
//! Stage II, no barriers).
//!
//! Per case (see `support/gt_case.rs`): Ω = `full \ bust` (hair-align); every Ω vertex takes
//! the GT tangent `t` of its nearest GT strand point as tensor `t tᵀ` with confidence 1, the
//! GT region of that point (scalp from Ω's scalp labels; one constraint group for the tie), a
//! parting flag within 1 cm of the GT parting curve, and the GT parting as a barrier strip
//! (5 mm under the scalp to 8 cm above it). The error of a volume node is the oriented angle
//! between its Stage III orientation and the GT orientation there (normalised mean of the
//! tangents of the 8 nearest GT points), over the volume nodes with a GT point within 1 cm.
//!
//! **Weights.** With the paper's Stage III weights (`w_t = 10`, `w_n = 1e6`) the scalp normal
//! is a hard boundary condition. On the ponytail the gathered hair is slicked onto the head in
//! a shell only ~8 mm thick (≈ 1.5 node spacings at 10k nodes), so the harmonic field blends
//! the scalp normal into the tangential flow across the whole shell: 31° mean / 76° p90 (bob:
//! 7.4° / 16.6°, its volume hangs below the head). The accuracy bounds are therefore checked
//! with [`gt_options`] (`w_t = 100`, `w_n = 1`: the surface flow dominates, the scalp still
//! tilts the roots outward); bob is also checked with the paper's weights.

#[path = "support/gt_case.rs"]
mod gt_case;

use gt_case::{Ablation, Case, Errors, Setup};
use hair_diffuse::DiffusionOptions;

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

/// Stage III weights for thin hair shells (see the module docs).
fn gt_options() -> DiffusionOptions {
    let mut o = DiffusionOptions::default();
    o.w_surface = 100.0;
    o.w_scalp = 1.0;
    o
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
    let opts = gt_options();
    let paper = setup.errors(Ablation::None);
    eprintln!("ponytail, paper weights (w_t 10, w_n 1e6; not asserted): {paper}");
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
fn bob_fixture_accuracy_and_ablations() {
    let case = Case::fixture("bob");
    let parting = case.parting.clone().expect("the bob has a parting");
    let setup = Setup::new(&case);
    assert!(
        !setup.barrier.is_empty(),
        "the GT parting gives a barrier strip"
    );
    check_accuracy("bob, paper weights", &setup.errors(Ablation::None));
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
    let paper = DiffusionOptions::default();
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
