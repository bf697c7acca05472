//! Tracing the ground-truth orientation field of the hair-synth fixtures reproduces the GT groom.
//!
//! Per style: the field of [`hair_testkit::trace`] (Ω = `full.glb \ bust`; volume samples
//! carrying the GT oriented tangent, [`trace::gt_orientation`]; scalp samples carrying the
//! scalp's outward normal). The tracer then grows as many strands as the GT has (fixed seed) and
//! the result is scored against the GT groom: F1 at (3 mm, 30°) on both grooms resampled every
//! 1 mm, and the volume coverage (fraction of volume samples with a traced point within `r`).

use glam::Vec3;
use hair_align::SubtractOptions;
use hair_eval::{OrientedPoints, Threshold, precision_recall_f1};
use hair_groom::Groom;
use hair_testkit::trace::{self, Case, FieldOptions, Setup};
use hair_trace::{Blend, StopReason, TraceOptions, TraceReport};

struct Outcome {
    f1: f64,
    precision: f64,
    recall: f64,
    coverage: f64,
    report: TraceReport,
    /// Forward strands by why they stopped: (left Ω, entered the bust, sharp turn).
    forward_tips: [usize; 3],
    /// The traced groom.
    groom: Groom,
}

/// Which F1 implementation scores a case.
#[derive(Clone, Copy, PartialEq)]
enum Scorer {
    /// [`hair_eval::precision_recall_f1`] (and [`fast_f1`], asserted equal).
    Both,
    /// [`fast_f1`] only (the medium cases: ~1M points a side, where hair-eval's visit-all
    /// radius query takes minutes in the test profile).
    Fast,
}

/// Precision, recall and F1 at (`radius`, `angle`) of `pred` against `reference` (both
/// resampled at 1 mm): a point matches when a point of the other set lies within `radius` with
/// `|cos ∠| ≥ cos angle` — hair-eval's definition, with a hash grid of cell `radius` and an early
/// exit at the first match (asserted equal to hair-eval on the committed fixtures).
fn fast_f1(
    pred: &OrientedPoints,
    reference: &OrientedPoints,
    radius: f32,
    angle_deg: f32,
) -> (f64, f64, f64) {
    use rayon::prelude::*;
    use std::collections::HashMap;
    let min_cos = angle_deg.to_radians().cos();
    let key = |p: Vec3| (p / radius).floor().as_ivec3();
    let fraction = |query: &OrientedPoints, target: &OrientedPoints| {
        let mut cells: HashMap<glam::IVec3, Vec<u32>> = HashMap::new();
        for (i, &p) in target.positions().iter().enumerate() {
            cells.entry(key(p)).or_default().push(i as u32);
        }
        let (tp, tt) = (target.positions(), target.tangents());
        let r2 = radius * radius;
        let hits = query
            .positions()
            .par_iter()
            .zip(query.tangents().par_iter())
            .filter(|&(&q, &t)| {
                let c = key(q);
                let matches = |d: glam::IVec3| {
                    cells.get(&(c + d)).is_some_and(|v| {
                        v.iter().any(|&j| {
                            let j = j as usize;
                            tp[j].distance_squared(q) <= r2 && tt[j].dot(t).abs() >= min_cos
                        })
                    })
                };
                // The own cell first: in dense hair the match is nearly always there.
                matches(glam::IVec3::ZERO)
                    || (-1..=1).any(|dz| {
                        (-1..=1).any(|dy| {
                            (-1..=1).any(|dx| {
                                let d = glam::IVec3::new(dx, dy, dz);
                                d != glam::IVec3::ZERO && matches(d)
                            })
                        })
                    })
            })
            .count();
        hits as f64 / query.len() as f64
    };
    let precision = fraction(pred, reference);
    let recall = fraction(reference, pred);
    let f1 = if precision + recall > 0.0 {
        2.0 * precision * recall / (precision + recall)
    } else {
        0.0
    };
    (precision, recall, f1)
}

fn run(case: &Case, scorer: Scorer) -> Outcome {
    run_with(case, scorer, Blend::default())
}

fn run_with(case: &Case, scorer: Scorer, blend: Blend) -> Outcome {
    let reference = &case.reference;
    let gt = reference.groom();
    let vol = trace::omega(&case.full, &SubtractOptions::default());
    let setup = Setup::new(vol, reference, &FieldOptions::default());
    let options = TraceOptions::default()
        .with_strands(gt.strand_count())
        .with_seed(trace::SEED)
        .with_blend(blend);
    let traced = hair_trace::trace(
        &setup.field,
        &setup.domain(Some(0.0)),
        &setup.scalp,
        &options,
    )
    .expect("trace");
    let points = OrientedPoints::from_groom(&traced.groom, 1e-3).expect("traced points");
    let gt_points = OrientedPoints::from_groom(gt, 1e-3).expect("GT points");
    let (precision, recall, f1) = fast_f1(&points, &gt_points, 3e-3, 30.0);
    if scorer == Scorer::Both {
        let score = precision_recall_f1(
            &traced.groom,
            gt,
            1e-3,
            &[Threshold::from_mm_deg(3.0, 30.0)],
        )
        .expect("F1")[0];
        assert_eq!(
            (score.precision, score.recall),
            (precision, recall),
            "fast_f1 differs from hair-eval"
        );
    }
    let coverage = setup.coverage(&points, traced.report.r);
    let mut forward_tips = [0usize; 3];
    for (o, s) in traced.groom.origins().iter().zip(&traced.tip_stops) {
        if *o == hair_groom::StrandOrigin::RootTraced {
            match s {
                StopReason::LeftHair => forward_tips[0] += 1,
                StopReason::EnteredBust => forward_tips[1] += 1,
                StopReason::SharpTurn => forward_tips[2] += 1,
                _ => {}
            }
        }
    }
    Outcome {
        f1,
        precision,
        recall,
        coverage,
        report: traced.report,
        forward_tips,
        groom: traced.groom,
    }
}

fn committed(style: &str) -> Outcome {
    let out = run(&Case::fixture(style), Scorer::Both);
    eprintln!(
        "{style}: F1 {:.3} (P {:.3}, R {:.3}), coverage {:.3}; {:?}",
        out.f1, out.precision, out.recall, out.coverage, out.report
    );
    out
}

/// A generated case of `strands` strands (seed 7): its GT groom and its LRM-like surface
/// (the envelope ∪ bust of [`hair_synth::envelope::build`], [`Case::generated`]).
fn generated(style: hair_synth::Style, strands: usize) -> Outcome {
    let opts = hair_synth::SynthOptions::small()
        .with_strands(strands)
        .with_build_inputs(false);
    let out = run(&Case::generated(style, &opts), Scorer::Both);
    eprintln!(
        "{} ({strands} strands, generated): F1 {:.3} (P {:.3}, R {:.3}), coverage {:.3}; {:?}",
        style.name(),
        out.f1,
        out.precision,
        out.recall,
        out.coverage,
        out.report
    );
    out
}

/// Target: F1 ≥ 0.9 and coverage ≥ 95 %, met on the medium ponytail below; the committed small
/// ponytail (1600 strands) reaches F1 0.862, coverage 0.929. Forward stops
/// (`cargo xtask lab trace-stops --size small`): 647 entered the bust and 818 left Ω; 498 of the
/// bust stops and 295 of the left-Ω stops lie within 8 cm of the root, all in the gathering region,
/// i.e. strands run into the scalp on the way to the tie (eroding the bust by 1.75 voxels turns
/// them into left-Ω stops at the same places: Ω's inner boundary is the bust surface). The scalp
/// samples' normals, sign-aligned to the heading, pull a strand that heads slightly inward further
/// in: with the scalp samples carrying the GT tangent instead, 1–8 cm bust stops fall from 393 to
/// 45 and F1 rises to 0.875. The rest of the gap is GT density (the small bob has the same F1
/// limit, see below). These floors guard against regressions; they are not the target.
#[test]
fn ponytail_gt_field_regression_floor() {
    let out = committed("ponytail");
    assert!(out.f1 >= 0.84, "F1 {}", out.f1);
    assert!(out.coverage >= 0.9, "coverage {}", out.coverage);
}

/// Target: coverage ≥ 95 % (met: 0.981). F1 (0.865 measured, target 0.9) is limited by the
/// fixture's density: at 2000 strands two independently rooted GT bobs score only F1 0.835
/// against each other at (3 mm, 30°) (bob strands lie farther apart than 3 mm), so F1 there
/// measures root placement, not tracing; F1 is asserted on a dense bob below (5000 strands,
/// GT-vs-GT 0.983). The F1 floor guards against regressions (0.789 on the previous 2000-strand
/// fixture, 0.865 on the 1600-strand one).
#[test]
fn bob_gt_field_covers_the_volume() {
    let out = committed("bob");
    assert!(out.coverage >= 0.95, "coverage {}", out.coverage);
    assert!(out.f1 >= 0.75, "F1 {}", out.f1);
}

/// Target met: F1 ≥ 0.9 and coverage ≥ 95 % (measured 0.951, 0.985).
#[test]
fn dense_bob_gt_field_reproduces_the_groom() {
    let out = generated(hair_synth::Style::Bob, 5000);
    assert!(out.f1 >= 0.9, "F1 {}", out.f1);
    assert!(out.coverage >= 0.95, "coverage {}", out.coverage);
}

/// A [`hair_synth::SynthOptions::medium`] case (6000 strands, 5 mm envelope voxels, seed 7):
/// its GT groom and LRM-like surface, traced with as many strands as the GT has.
fn medium(style: hair_synth::Style) -> Outcome {
    let opts = hair_synth::SynthOptions::medium().with_build_inputs(false);
    let out = run(&Case::generated(style, &opts), Scorer::Fast);
    eprintln!(
        "{} (medium): F1 {:.3} (P {:.3}, R {:.3}), coverage {:.3}; forward tips (left Ω, bust, turn) {:?}; {:?}",
        style.name(),
        out.f1,
        out.precision,
        out.recall,
        out.coverage,
        out.forward_tips,
        out.report
    );
    out
}

/// Target met on the medium ponytail (measured F1 0.968, coverage 0.998), although 2689 of its
/// 6000 forward strands still stop entering the bust in the gathering region (1367 within 4 cm):
/// the ~1800 that reach the tail are enough at this density.
#[test]
fn medium_ponytail_gt_field_reproduces_the_groom() {
    let out = medium(hair_synth::Style::Ponytail);
    assert!(out.f1 >= 0.9, "F1 {}", out.f1);
    assert!(out.coverage >= 0.95, "coverage {}", out.coverage);
}

/// Target met on the medium bob (release measurement: F1 0.978, coverage 1.000).
#[test]
fn medium_bob_gt_field_reproduces_the_groom() {
    let out = medium(hair_synth::Style::Bob);
    assert!(out.f1 >= 0.9, "F1 {}", out.f1);
    assert!(out.coverage >= 0.95, "coverage {}", out.coverage);
}

/// Target met on the medium long straight style (release measurement: F1 0.973, coverage 0.988).
#[test]
fn medium_long_straight_gt_field_reproduces_the_groom() {
    let out = medium(hair_synth::Style::LongStraight);
    assert!(out.f1 >= 0.9, "F1 {}", out.f1);
    assert!(out.coverage >= 0.95, "coverage {}", out.coverage);
}

/// With every sample's sign right (the GT field), the paper's oriented blend runs the strands
/// root → tip: measured reversed 0.4 % of the matched GT points (0.0 % on the last third),
/// matched 86.9 %, F1 0.888. The default aligned blend fixes a strand's sense at its root: on
/// this fixture's GT field as `cargo xtask lab trace-diag --style ponytail` builds it (its own
/// GT tangent average) it reverses 14 % (39 % on the first third), so it has no such bound
/// (docs/decisions/005-trace-aligned-blend.md).
#[test]
fn ponytail_gt_field_oriented_blend_runs_root_to_tip() {
    let case = Case::fixture("ponytail");
    let out = run_with(&case, Scorer::Fast, Blend::Oriented);
    let o = hair_eval::oriented_strand_error(
        &out.groom,
        case.reference.groom(),
        None,
        1e-3,
        &hair_eval::OrientedOptions::default(),
    )
    .expect("oriented error");
    let reversed = o.overall.reversed_fraction.expect("matches");
    let last = o.by_arc_length.last.reversed_fraction.expect("matches");
    eprintln!(
        "ponytail, oriented blend: F1 {:.3}, matched {:.3}, reversed {:.4} (last third {:.4})",
        out.f1, o.overall.matched_fraction, reversed, last
    );
    assert!(reversed <= 0.01, "reversed {reversed}");
    assert!(last <= 0.01, "reversed on the last third {last}");
    assert!(
        o.overall.matched_fraction >= 0.85,
        "matched {}",
        o.overall.matched_fraction
    );
    assert!(out.f1 >= 0.87, "F1 {}", out.f1);
}
