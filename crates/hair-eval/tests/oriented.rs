//! Oriented strand error: reversed strands and tails are seen, unmatched points counted,
//! regions and arc-length thirds reported, empty inputs refused.
//!
//! The groom: a 10 × 10 grid of strands 2 mm apart (so every GT point has predicted points of
//! neighbouring strands within the 3 mm radius), each 60 mm long, hanging along −Y with a
//! sideways sway (amplitude 2 mm, wavelength 30 mm) of its own phase, 31 points 2 mm apart in
//! height. Two whole sway periods make every strand ≈ 63 mm of arc: the metric's 1 mm
//! resampling gives each strand the same number of points ([`points_per_strand`]).

use glam::Vec3;
use hair_eval::{
    DEFAULT_RESAMPLE_SPACING, EvalError, HairRegion, OrientedOptions, OrientedReport,
    oriented_strand_error,
};
use hair_groom::Groom;

const POINTS: usize = 31;
const STEP: f32 = 2e-3;

fn strand(root: Vec3, phase: f32) -> Vec<Vec3> {
    (0..POINTS)
        .map(|i| {
            let y = i as f32 * STEP;
            let sway = 2e-3 * (std::f32::consts::TAU * y / 30e-3 + phase).sin();
            root + Vec3::new(sway, -y, 0.0)
        })
        .collect()
}

/// The 10 × 10 grid of swaying strands.
fn grid() -> Vec<Vec<Vec3>> {
    (0..100)
        .map(|s| {
            let root = Vec3::new((s % 10) as f32 * 2e-3, 0.0, (s / 10) as f32 * 2e-3);
            strand(root, s as f32 * 2.4)
        })
        .collect()
}

fn groom(strands: &[Vec<Vec3>]) -> Groom {
    Groom::from_polylines(strands).expect("test strands are valid")
}

/// The grid with the strands `s` for which `reverse(s)` stored tip → root.
fn reversed_where(reverse: impl Fn(usize) -> bool) -> Groom {
    let mut strands = grid();
    for (s, p) in strands.iter_mut().enumerate() {
        if reverse(s) {
            p.reverse();
        }
    }
    groom(&strands)
}

/// Points per strand of the grid after the metric's resampling (the same for every strand).
fn points_per_strand() -> usize {
    let r = groom(&grid()).resampled(DEFAULT_RESAMPLE_SPACING).unwrap();
    let n = r.strand_len(0);
    assert!((0..r.strand_count()).all(|s| r.strand_len(s) == n));
    assert!((60..=66).contains(&n), "{n} points");
    n
}

fn score(pred: &Groom, gt: &Groom) -> OrientedReport {
    oriented_strand_error(
        pred,
        gt,
        None,
        DEFAULT_RESAMPLE_SPACING,
        &OrientedOptions::default(),
    )
    .unwrap()
}

/// Share of the resampled GT points that lie on the strands `s` with `pick(s)`.
fn point_share(gt: &Groom, pick: impl Fn(usize) -> bool) -> f64 {
    let r = gt.resampled(DEFAULT_RESAMPLE_SPACING).unwrap();
    let picked: usize = (0..r.strand_count())
        .filter(|&s| pick(s))
        .map(|s| r.strand_len(s))
        .sum();
    picked as f64 / r.point_count() as f64
}

#[test]
fn gt_vs_itself_has_no_reversed_points() {
    let gt = groom(&grid());
    let n = points_per_strand();
    let r = score(&gt, &gt);
    assert_eq!(r.overall.gt_points, 100 * n, "{r:?}");
    assert_eq!(r.overall.matched_fraction, 1.0, "{r:?}");
    assert_eq!(r.overall.reversed_fraction, Some(0.0), "{r:?}");
    // Identical points: only the f32 rounding of unit tangents (acos near 1).
    let o = r.overall.oriented_deg.unwrap();
    assert!(o.mean < 0.05 && o.p90 < 0.05, "{r:?}");
    for t in [
        r.by_arc_length.first,
        r.by_arc_length.middle,
        r.by_arc_length.last,
    ] {
        assert_eq!(t.reversed_fraction, Some(0.0), "{r:?}");
        // Point k of n is in the third of k / (n − 1): a third of the points, ± 1 per strand.
        assert!(t.gt_points.abs_diff(100 * n / 3) <= 100, "{t:?}");
    }
    assert!(r.by_region.is_none());
    assert!(
        (r.radius_mm - 3.0).abs() < 1e-6 && r.neighbours == 8,
        "{r:?}"
    );
}

/// Each GT point's own predicted copy lies at ~0 mm (f32 rounding of the resampling) with
/// `|cos| = 1` to f32 rounding, so it is the match (nearest, and no candidate can be more
/// parallel by more than the 10⁻⁶ tie): the reversed fraction is the share of GT points on
/// reversed strands, up to rounding ties. A tolerance of 1 percentage point allows a handful
/// of such ties among the ~6400 points and fails for any systematic mismatch.
fn assert_reversed_share(pick: impl Fn(usize) -> bool + Copy, about: f64) {
    let gt = groom(&grid());
    let expected = point_share(&gt, pick);
    assert!((expected - about).abs() < 1e-9, "share {expected}");
    let r = score(&reversed_where(pick), &gt);
    assert_eq!(r.overall.matched_fraction, 1.0, "{r:?}");
    let rev = r.overall.reversed_fraction.unwrap();
    assert!(
        (rev - expected).abs() < 0.01,
        "reversed {rev} vs {expected}"
    );
    // Reversed points score ~180°, the others ~0°.
    let o = r.overall.oriented_deg.unwrap();
    assert!((o.mean - 180.0 * expected).abs() < 2.0, "{o:?}");
    // Whole strands are reversed: every third sees the same share.
    for t in [
        r.by_arc_length.first,
        r.by_arc_length.middle,
        r.by_arc_length.last,
    ] {
        let rev = t.reversed_fraction.unwrap();
        assert!((rev - expected).abs() < 0.02, "{t:?} vs {expected}");
    }
}

#[test]
fn every_other_strand_reversed_is_half_reversed() {
    assert_reversed_share(|s| s % 2 == 1, 0.5);
    let gt = groom(&grid());
    let r = score(&reversed_where(|s| s % 2 == 1), &gt);
    assert!(r.overall.oriented_deg.unwrap().p90 > 179.0, "{r:?}");
}

#[test]
fn every_tenth_strand_reversed_is_ten_percent() {
    assert_reversed_share(|s| s % 10 == 0, 0.1);
}

/// Every strand cut at its point `cut`; the piece after the cut stored tip → root (the same
/// points, so the F1 would not change).
fn tail_reversed(cut: usize) -> Groom {
    let mut pieces = Vec::new();
    for p in grid() {
        pieces.push(p[..=cut].to_vec());
        let mut tail = p[cut..].to_vec();
        tail.reverse();
        pieces.push(tail);
    }
    groom(&pieces)
}

#[test]
fn reversed_tail_shows_in_the_last_third() {
    let gt = groom(&grid());
    // Cut at 40 mm of height: the last third of the arc length (two whole sway periods lie
    // above the cut, so its arc fraction is 2/3 to within the resampling).
    let r = score(&tail_reversed(20), &gt);
    assert_eq!(r.overall.matched_fraction, 1.0, "{r:?}");
    let (first, middle, last) = (
        r.by_arc_length.first.reversed_fraction.unwrap(),
        r.by_arc_length.middle.reversed_fraction.unwrap(),
        r.by_arc_length.last.reversed_fraction.unwrap(),
    );
    // Points near the cut may match either piece: at most ~1 point per strand on each side.
    assert_eq!(first, 0.0, "{r:?}");
    assert!(middle < 0.06, "{r:?}");
    assert!(last > 0.94, "{r:?}");
    let all = r.overall.reversed_fraction.unwrap();
    assert!((all - 1.0 / 3.0).abs() < 0.03, "{r:?}");
}

#[test]
fn regions_follow_the_gt_labels_through_resampling() {
    // GT labels: points 0..12 gathering, 12.. constrained (the tie at 24 mm of height); the
    // prediction's constrained part runs tip → root.
    let gt = groom(&grid());
    let tie = 12;
    let labels: Vec<HairRegion> = (0..gt.point_count())
        .map(|i| {
            if i % POINTS < tie {
                HairRegion::Gathering
            } else {
                HairRegion::Constrained
            }
        })
        .collect();
    let r = oriented_strand_error(
        &tail_reversed(tie),
        &gt,
        Some(&labels),
        DEFAULT_RESAMPLE_SPACING,
        &OrientedOptions::default(),
    )
    .unwrap();
    let by = r.by_region.unwrap();
    assert_eq!(by.loose.gt_points, 0, "{by:?}");
    assert_eq!(by.loose.reversed_fraction, None, "{by:?}");
    assert_eq!(by.loose.oriented_deg, None, "{by:?}");
    assert_eq!(
        by.gathering.gt_points + by.constrained.gt_points,
        r.overall.gt_points
    );
    // The tie at 24 mm of 60 mm of height, nearly the same share of the arc (whole sway
    // periods above and below would make it exact: 0.8 of one lies above): ~40 % of the points.
    let share = by.gathering.gt_points as f64 / r.overall.gt_points as f64;
    assert!((share - 0.4).abs() < 0.03, "{share} {by:?}");
    // Only the points at the cut may match the other piece.
    assert!(by.gathering.reversed_fraction.unwrap() < 0.02, "{by:?}");
    assert!(by.constrained.reversed_fraction.unwrap() > 0.95, "{by:?}");
    // Labels must cover the GT points.
    let err = oriented_strand_error(
        &gt,
        &gt,
        Some(&labels[1..]),
        DEFAULT_RESAMPLE_SPACING,
        &OrientedOptions::default(),
    )
    .unwrap_err();
    assert!(matches!(err, EvalError::LengthMismatch { .. }), "{err}");
}

#[test]
fn strand_shifted_5mm_is_unmatched() {
    // Two strands 30 mm apart; the prediction moves the second one 5 mm across its sway plane
    // (every GT point then lies exactly 5 mm from the predicted strand).
    let a = strand(Vec3::ZERO, 0.0);
    let b = strand(Vec3::new(30e-3, 0.0, 0.0), 1.0);
    let gt = groom(&[a.clone(), b.clone()]);
    let shifted = |dz: f32| {
        let moved: Vec<Vec3> = b.iter().map(|p| *p + Vec3::new(0.0, 0.0, dz)).collect();
        groom(&[a.clone(), moved])
    };
    let n = points_per_strand();
    let r = score(&shifted(5e-3), &gt);
    assert_eq!(r.overall.gt_points, 2 * n, "{r:?}");
    assert_eq!(r.overall.matched_points, n, "{r:?}");
    assert_eq!(r.overall.matched_fraction, 0.5, "{r:?}");
    assert_eq!(r.overall.reversed_fraction, Some(0.0), "{r:?}");
    // Within the radius, every point matches.
    let r = score(&shifted(2.5e-3), &gt);
    assert_eq!(r.overall.matched_fraction, 1.0, "{r:?}");
    // Nothing within the radius at all: no angle, no reversed fraction.
    let far = groom(&[a
        .iter()
        .map(|p| *p + Vec3::new(0.0, 0.0, 0.1))
        .collect::<Vec<_>>()]);
    let r = score(&far, &groom(std::slice::from_ref(&a)));
    assert_eq!(r.overall.matched_points, 0, "{r:?}");
    assert_eq!(r.overall.reversed_fraction, None, "{r:?}");
    assert_eq!(r.overall.oriented_deg, None, "{r:?}");
}

#[test]
fn empty_grooms_and_bad_options_are_errors() {
    let gt = groom(&grid());
    let run = |pred: &Groom, gt: &Groom, opts: OrientedOptions| {
        oriented_strand_error(pred, gt, None, DEFAULT_RESAMPLE_SPACING, &opts).unwrap_err()
    };
    let e = run(&Groom::empty(), &gt, OrientedOptions::default());
    assert!(
        matches!(
            e,
            EvalError::Empty {
                which: "predicted groom"
            }
        ),
        "{e}"
    );
    let e = run(&gt, &Groom::empty(), OrientedOptions::default());
    assert!(
        matches!(
            e,
            EvalError::Empty {
                which: "reference groom"
            }
        ),
        "{e}"
    );
    for opts in [
        OrientedOptions::default().with_radius(0.0),
        OrientedOptions::default().with_radius(f32::NAN),
        OrientedOptions::default().with_neighbours(0),
    ] {
        let e = run(&gt, &gt, opts);
        assert!(matches!(e, EvalError::BadOption { .. }), "{e}");
    }
    // One neighbour: the nearest predicted point is the match.
    let one = oriented_strand_error(
        &gt,
        &gt,
        None,
        DEFAULT_RESAMPLE_SPACING,
        &OrientedOptions::default().with_neighbours(1),
    )
    .unwrap();
    assert_eq!(one.overall.reversed_fraction, Some(0.0));
}
