//! Self-checks of the F1 metric: perfect on itself, monotone under jitter, equal to brute force.

use crate::common;
use common::{head_groom, jittered};
use glam::Vec3;
use hair_eval::f1::matched_fraction_brute;
use hair_eval::{
    DEFAULT_RESAMPLE_SPACING, EvalError, OrientedPoints, Threshold, default_thresholds,
    precision_recall_f1, precision_recall_f1_points,
};
use hair_groom::Groom;
use proptest::prelude::*;

#[test]
fn gt_vs_gt_is_perfect() {
    let g = head_groom(150, 7);
    let s = precision_recall_f1(&g, &g, DEFAULT_RESAMPLE_SPACING, &default_thresholds()).unwrap();
    assert_eq!(s.len(), 3);
    for (k, x) in s.iter().enumerate() {
        assert_eq!(
            (x.precision, x.recall, x.f1),
            (1.0, 1.0, 1.0),
            "threshold {k}"
        );
    }
    assert!((s[0].radius_mm - 2.0).abs() < 1e-6 && (s[0].angle_deg - 20.0).abs() < 1e-4);
    assert!((s[2].radius_mm - 4.0).abs() < 1e-6 && (s[2].angle_deg - 40.0).abs() < 1e-4);
}

#[test]
fn reversed_strands_still_match_unoriented() {
    let g = head_groom(60, 3);
    let f = common::flipped(&g, 100);
    let s = precision_recall_f1(&f, &g, DEFAULT_RESAMPLE_SPACING, &default_thresholds()).unwrap();
    for x in &s {
        assert!(x.f1 > 0.999, "{x:?}");
    }
}

#[test]
fn jitter_degrades_monotonically() {
    let g = head_groom(150, 11);
    let th = default_thresholds();
    let mut last = vec![1.0f64; th.len()];
    let mut firsts = Vec::new();
    for (step, mm) in [0.5f32, 1.0, 2.0, 4.0].into_iter().enumerate() {
        let j = jittered(&g, mm * 1e-3, 99);
        let s = precision_recall_f1(&j, &g, DEFAULT_RESAMPLE_SPACING, &th).unwrap();
        for (k, x) in s.iter().enumerate() {
            assert!(
                x.f1 <= last[k] + 1e-12,
                "jitter {mm} mm, threshold {k}: {} > {}",
                x.f1,
                last[k]
            );
            last[k] = x.f1;
        }
        if step == 0 {
            firsts = s.iter().map(|x| x.f1).collect();
        }
    }
    // Every strand moved 4 mm: at 2 mm only points near crowded neighbours (strands hang
    // together below the head) or moved along their own tangent still match; at every
    // threshold the last score is strictly lower than the first.
    assert!(last[0] < 0.5, "F1@2mm after 4 mm jitter = {}", last[0]);
    for k in 0..th.len() {
        assert!(
            last[k] < firsts[k],
            "threshold {k}: {} !< {}",
            last[k],
            firsts[k]
        );
    }
    // Half a millimetre is within every radius: still perfect.
    assert_eq!(firsts, vec![1.0; 3]);
}

#[test]
fn subset_has_full_precision_and_partial_recall() {
    let g = head_groom(120, 5);
    let half = g.select(&(0..60).collect::<Vec<_>>()).unwrap();
    let s =
        precision_recall_f1(&half, &g, DEFAULT_RESAMPLE_SPACING, &default_thresholds()).unwrap();
    let gp = g.resampled(DEFAULT_RESAMPLE_SPACING).unwrap().point_count() as f64;
    let hp = half
        .resampled(DEFAULT_RESAMPLE_SPACING)
        .unwrap()
        .point_count() as f64;
    let x = s[0];
    assert_eq!(x.precision, 1.0);
    // Recall is at least the fraction of points in the subset, and not much more (strands are
    // ~1 cm apart at the roots but crowd where they hang below the head).
    assert!(
        x.recall >= hp / gp - 1e-12 && x.recall < hp / gp + 0.2,
        "{} vs {}",
        x.recall,
        hp / gp
    );
    assert!((x.f1 - 2.0 * x.recall / (1.0 + x.recall)).abs() < 1e-12);
}

#[test]
fn precision_and_recall_swap_with_arguments() {
    let g = head_groom(80, 1);
    let h = jittered(&head_groom(80, 2), 1e-3, 5);
    let th = default_thresholds();
    let a = precision_recall_f1(&g, &h, DEFAULT_RESAMPLE_SPACING, &th).unwrap();
    let b = precision_recall_f1(&h, &g, DEFAULT_RESAMPLE_SPACING, &th).unwrap();
    for (x, y) in a.iter().zip(&b) {
        assert_eq!((x.precision, x.recall, x.f1), (y.recall, y.precision, y.f1));
    }
}

#[test]
fn bad_inputs_are_errors() {
    let g = head_groom(5, 1);
    let e = precision_recall_f1(&Groom::empty(), &g, 1e-3, &default_thresholds()).unwrap_err();
    assert!(
        matches!(
            e,
            EvalError::Empty {
                which: "predicted groom"
            }
        ),
        "{e}"
    );
    let e = precision_recall_f1(&g, &Groom::empty(), 1e-3, &default_thresholds()).unwrap_err();
    assert!(
        matches!(
            e,
            EvalError::Empty {
                which: "reference groom"
            }
        ),
        "{e}"
    );
    for bad in [
        Threshold::from_mm_deg(0.0, 20.0),
        Threshold::from_mm_deg(f32::NAN, 20.0),
        Threshold::from_mm_deg(2.0, 0.0),
        Threshold::from_mm_deg(2.0, 120.0),
    ] {
        let e = precision_recall_f1(&g, &g, 1e-3, &[bad]).unwrap_err();
        assert!(matches!(e, EvalError::BadOption { .. }), "{e}");
    }
    assert!(matches!(
        precision_recall_f1(&g, &g, -1.0, &default_thresholds()),
        Err(EvalError::Groom(_))
    ));
    assert!(matches!(
        OrientedPoints::new(vec![Vec3::ZERO], vec![Vec3::ZERO]),
        Err(EvalError::BadValue {
            what: "orientation",
            index: 0
        })
    ));
    assert!(matches!(
        OrientedPoints::new(vec![Vec3::ZERO; 2], vec![Vec3::X]),
        Err(EvalError::LengthMismatch { .. })
    ));
}

fn cloud() -> impl Strategy<Value = (Vec<Vec3>, Vec<Vec3>)> {
    prop::collection::vec(
        (
            (-0.01f32..0.01, -0.01f32..0.01, -0.01f32..0.01),
            (-1f32..1.0, -1f32..1.0, 0.1f32..1.0),
        ),
        1..60,
    )
    .prop_map(|v| {
        v.into_iter()
            .map(|((x, y, z), (a, b, c))| (Vec3::new(x, y, z), Vec3::new(a, b, c).normalize()))
            .unzip()
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn grid_search_agrees_with_brute_force((pp, pt) in cloud(), (gp, gt) in cloud(),
                                       r_mm in 0.5f32..8.0, deg in 5f32..90.0) {
        let t = Threshold::from_mm_deg(r_mm, deg);
        let p = OrientedPoints::new(pp.clone(), pt.clone()).unwrap();
        let g = OrientedPoints::new(gp.clone(), gt.clone()).unwrap();
        let s = precision_recall_f1_points(&p, &g, &[t]).unwrap()[0];
        let bp = matched_fraction_brute((&pp, &pt), (&gp, &gt), &t);
        let br = matched_fraction_brute((&gp, &gt), (&pp, &pt), &t);
        prop_assert!((s.precision - bp).abs() < 1e-12, "{} vs {}", s.precision, bp);
        prop_assert!((s.recall - br).abs() < 1e-12, "{} vs {}", s.recall, br);
        prop_assert!((0.0..=1.0).contains(&s.f1));
    }
}

/// A direction on a cube-map bin edge or corner of the matching grid (face coordinates on a
/// 1/8 lattice of [-1, 1]², the grid's 8 bins per face edge), nudged by `nudge` along a fixed
/// tangent so it lands on either side of the edge.
fn edge_dir() -> impl Strategy<Value = Vec3> {
    (
        0usize..6,
        0u8..=8,
        0u8..=8,
        prop_oneof![Just(0.0f32), -1e-6f32..1e-6],
    )
        .prop_map(|(face, i, j, nudge)| {
            let (u, v) = (f32::from(i) / 4.0 - 1.0, f32::from(j) / 4.0 - 1.0);
            let s = if face.is_multiple_of(2) { 1.0 } else { -1.0 };
            let d = match face / 2 {
                0 => Vec3::new(s, u, v),
                1 => Vec3::new(v, s, u),
                _ => Vec3::new(u, v, s),
            }
            .normalize();
            (d + d.any_orthonormal_vector() * nudge).normalize()
        })
}

/// `d` rotated by `angle` (radians) about a unit axis perpendicular to it (chosen by `phi`).
fn rotated(d: Vec3, angle: f32, phi: f32) -> Vec3 {
    let (a, b) = d.any_orthonormal_pair();
    let axis = a * phi.cos() + b * phi.sin();
    (glam::Quat::from_axis_angle(axis, angle) * d).normalize()
}

/// A dense configuration: `target` points in a cube of half-size `half` mm (dense cells of
/// thousands of points per cubic millimetre), tangents on bin edges/corners or random; `query`
/// tangents are target tangents (or their opposites) rotated by θ ± 2·10⁻⁶ rad or by random
/// angles, so many pairs sit at the angle threshold.
#[allow(clippy::type_complexity)]
fn dense_case() -> impl Strategy<Value = (Vec<Vec3>, Vec<Vec3>, Vec<Vec3>, Vec<Vec3>, f32, f32)> {
    (
        0.2f32..3.0,
        0.3f32..4.0,
        prop_oneof![1f32..89.0, Just(90.0f32), 0.01f32..1.0],
    )
        .prop_flat_map(|(half, r_mm, deg)| {
            let h = half * 1e-3;
            let pos = move || (-h..h, -h..h, -h..h).prop_map(|(x, y, z)| Vec3::new(x, y, z));
            let dir = prop_oneof![
                edge_dir(),
                (-1f32..1.0, -1f32..1.0, -1f32..1.0)
                    .prop_filter("non-zero", |v| Vec3::from(*v).length() > 0.1)
                    .prop_map(|v| Vec3::from(v).normalize()),
            ];
            let target = prop::collection::vec((pos(), dir), 64..400);
            let query = prop::collection::vec(
                (
                    pos(),
                    prop::sample::Index::arbitrary(),
                    prop_oneof![Just(0.0f32), -2e-6f32..2e-6, -1f32..1.0],
                    0f32..std::f32::consts::TAU,
                    any::<bool>(),
                ),
                1..200,
            );
            (target, query, Just(r_mm), Just(deg))
        })
        .prop_map(|(target, query, r_mm, deg)| {
            let (gp, gt): (Vec<Vec3>, Vec<Vec3>) = target.into_iter().unzip();
            let theta = deg.to_radians();
            let (qp, qt) = query
                .into_iter()
                .map(|(p, k, delta, phi, flip)| {
                    let d = gt[k.index(gt.len())];
                    // |delta| < 1e-5: at the threshold; otherwise a random angle up to ~2θ.
                    let angle = if delta.abs() < 1e-5 {
                        theta + delta
                    } else {
                        theta * (1.0 + delta)
                    };
                    let t = rotated(d, angle, phi);
                    (p, if flip { -t } else { t })
                })
                .unzip();
            (qp, qt, gp, gt, r_mm, deg)
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    #[test]
    fn grid_search_agrees_with_brute_force_on_dense_cells(
        (qp, qt, gp, gt, r_mm, deg) in dense_case()
    ) {
        let t = Threshold::from_mm_deg(r_mm, deg);
        let q = OrientedPoints::new(qp, qt).unwrap();
        let g = OrientedPoints::new(gp, gt).unwrap();
        let s = precision_recall_f1_points(&q, &g, &[t]).unwrap()[0];
        // Brute force on the stored (re-normalised) tangents: pairs at the threshold flip on
        // one ulp.
        let qs = (q.positions(), q.tangents());
        let gs = (g.positions(), g.tangents());
        let bp = matched_fraction_brute(qs, gs, &t);
        let br = matched_fraction_brute(gs, qs, &t);
        prop_assert!((s.precision - bp).abs() < 1e-12, "{} vs {}", s.precision, bp);
        prop_assert!((s.recall - br).abs() < 1e-12, "{} vs {}", s.recall, br);
    }
}
