//! Self-checks of the F1 metric: perfect on itself, monotone under jitter, equal to brute force.

mod common;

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
