//! Tracing the ground-truth orientation field of the hair-synth fixtures reproduces the GT groom.
//!
//! Per style: Ω = `full.glb \ bust` ([`hair_align::subtract_bust`]); volume samples are Poisson
//! samples inside Ω, each carrying the GT oriented tangent there (root → tip: the
//! distance-weighted mean of the [`K`] nearest GT tangents, [`Reference::orientation_at`]); scalp samples are Poisson samples of the bust's scalp patch carrying its outward
//! normal. The tracer then grows as many strands as the GT has (fixed seed) and the result is
//! scored against the GT groom: F1 at (3 mm, 30°) on both grooms resampled every 1 mm, and the
//! volume coverage (fraction of volume samples with a traced point within `r`).

use std::path::PathBuf;
use std::sync::OnceLock;

use glam::Vec3;
use hair_align::{SubtractOptions, subtract_bust};
use hair_eval::{OrientedPoints, Threshold, precision_recall_f1, volume_coverage};
use hair_mesh::sampling::{
    PoissonOptions, poisson_in_sdf, poisson_surface, radius_for_area_count,
    radius_for_volume_count, surface_area,
};
use hair_mesh::{TriMesh, Validation};
use hair_synth::Bust;
use hair_synth::reference::Reference;
use hair_trace::{
    FnDomain, OrientationField, SampleKind, Scalp, StopReason, TraceOptions, TraceReport, trace,
};

/// GT tangents averaged per volume sample.
const K: usize = 8;
/// Volume samples (the paper's ~10k samples in all).
const VOLUME_SAMPLES: usize = 8_000;
/// Scalp samples.
const SCALP_SAMPLES: usize = 1_000;
/// Seed of the root sampler.
const SEED: u64 = 11;

fn fixtures() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fixtures")
}

fn bust() -> &'static Bust {
    static BUST: OnceLock<Bust> = OnceLock::new();
    BUST.get_or_init(|| {
        Bust::load(
            &fixtures().join("bust"),
            hair_synth::bust::DEFAULT_COLLISION_VOXEL,
        )
        .expect("bundled bust")
    })
}

/// The GT oriented tangent at `p` ([`Reference::orientation_at`] over the [`K`] nearest GT
/// points), the nearest GT tangent where those cancel.
fn gt_orientation(reference: &Reference, p: Vec3) -> Vec3 {
    reference
        .orientation_at(p, K, f32::INFINITY)
        .or_else(|| reference.nearest(p).map(|s| s.tangent))
        .expect("a non-empty GT groom")
}

struct Outcome {
    f1: f64,
    precision: f64,
    recall: f64,
    coverage: f64,
    report: TraceReport,
    /// Forward strands by why they stopped: (left Ω, entered the bust, sharp turn).
    forward_tips: [usize; 3],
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

fn run(full: &TriMesh, reference: &Reference, scorer: Scorer) -> Outcome {
    let gt = reference.groom();
    let bust = bust();
    let vol = subtract_bust(full, &bust.mesh, &bust.scalp, &SubtractOptions::default()).expect("Ω");
    let rv = radius_for_volume_count(vol.volume_m3, VOLUME_SAMPLES).expect("radius");
    let volume = poisson_in_sdf(&vol.sdf, rv, &PoissonOptions::default().with_seed(1))
        .expect("volume samples");
    let scalp = Scalp::from_mesh(&bust.scalp).expect("scalp");
    let rs = radius_for_area_count(surface_area(&bust.scalp), SCALP_SAMPLES).expect("radius");
    let scalp_samples = poisson_surface(&bust.scalp, rs, &PoissonOptions::default().with_seed(2))
        .expect("scalp samples");
    let mut positions = volume.clone();
    let mut orientations: Vec<Vec3> = volume
        .iter()
        .map(|&p| gt_orientation(reference, p))
        .collect();
    let mut kinds = vec![SampleKind::Volume; volume.len()];
    for &p in &scalp_samples.points {
        positions.push(p);
        orientations.push(scalp.closest_point(p).0.normal);
        kinds.push(SampleKind::Scalp);
    }
    let field = OrientationField::new(positions, orientations, kinds).expect("field");
    let domain = FnDomain {
        hair: |p: Vec3| vol.sdf.sample(p) < 0.0,
        bust: |p: Vec3| vol.bust_sdf.sample(p) < 0.0,
    };
    let options = TraceOptions::default()
        .with_strands(gt.strand_count())
        .with_seed(SEED);
    let traced = trace(&field, &domain, &scalp, &options).expect("trace");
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
    let coverage = volume_coverage(&volume, &points, traced.report.r)
        .expect("coverage")
        .covered_fraction;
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
    }
}

fn committed(style: &str) -> Outcome {
    let dir = fixtures().join("synth").join(style);
    let full = hair_mesh::io::read_mesh(&dir.join("full.glb"), Validation::Clean)
        .expect("full.glb")
        .0;
    let reference = Reference::load(&dir).expect("gt.hair + gt.json");
    let out = run(&full, &reference, Scorer::Both);
    eprintln!(
        "{style}: F1 {:.3} (P {:.3}, R {:.3}), coverage {:.3}; {:?}",
        out.f1, out.precision, out.recall, out.coverage, out.report
    );
    out
}

/// A generated case of `strands` strands (seed 7): its GT groom and its LRM-like surface
/// (the envelope ∪ bust of [`hair_synth::envelope::build`]).
fn generated(style: hair_synth::Style, strands: usize) -> Outcome {
    let opts = hair_synth::SynthOptions::small()
        .with_strands(strands)
        .with_build_inputs(false);
    let case = hair_synth::generate(style, &opts).expect("GT case");
    let full = hair_synth::envelope::build(&case, bust(), &opts)
        .expect("envelope")
        .mesh;
    let out = run(&full, &Reference::from_case(&case), Scorer::Both);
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

/// Target (issue 9): F1 ≥ 0.9 and coverage ≥ 95 %. **Not met** on the committed small ponytail
/// (1600 strands; measured F1 0.862, coverage 0.929); met on the medium one below. Forward stops
/// (`examples/stops.rs`): 647 entered the bust and 818 left Ω; 498 of the bust stops and 295 of
/// the left-Ω stops lie within 8 cm of the root, all in the gathering region, i.e. strands run
/// into the scalp on the way to the tie (eroding the bust by 1.75 voxels turns them into left-Ω
/// stops at the same places: Ω's inner boundary is the bust surface). The scalp samples' normals,
/// sign-aligned to the heading, pull a strand that heads slightly inward further in: with the
/// scalp samples carrying the GT tangent instead, 1–8 cm bust stops fall from 393 to 45 and F1
/// rises to 0.875. The rest of the gap is GT density (the small bob has the same F1 limit, see
/// below). These floors guard against regressions; they are not the target.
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
    let case = hair_synth::generate(style, &opts).expect("GT case");
    let full = hair_synth::envelope::build(&case, bust(), &opts)
        .expect("envelope")
        .mesh;
    let out = run(&full, &Reference::from_case(&case), Scorer::Fast);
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
