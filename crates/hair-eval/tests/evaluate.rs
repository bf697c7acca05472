//! `evaluate` end to end: GT vs GT is perfect; images, roots, penetration, JSON.

use crate::common;
use common::{flipped, head_groom, jittered};
use glam::Vec3;
use hair_eval::{
    EvalContext, EvalOptions, EvalReport, HairRegion, OrientedPoints, evaluate, image_metrics,
};
use hair_render::{ViewOptions, standard_views_for_points};

fn views(g: &hair_groom::Groom) -> Vec<hair_render::View> {
    let mut o = ViewOptions::default();
    o.size = 128;
    standard_views_for_points(g.points(), &o).unwrap()
}

#[test]
fn gt_vs_gt_scores_perfect() {
    let g = head_groom(120, 21);
    let vs = views(&g);
    let pts = OrientedPoints::from_groom(&g, 1e-3).unwrap();
    let (x, o) = (pts.positions().to_vec(), pts.tangents().to_vec());
    let samples: Vec<Vec3> = x.iter().step_by(7).copied().collect();
    let ctx = EvalContext::new()
        .with_views(&vs)
        .with_field(&x, &o)
        .with_volume_samples(&samples);
    let r = evaluate(&g, &g, &ctx, &EvalOptions::default()).unwrap();
    assert!(r.f1.iter().all(|s| s.f1 == 1.0));
    assert_eq!(r.oriented.overall.matched_fraction, 1.0);
    assert_eq!(r.oriented.overall.reversed_fraction, Some(0.0));
    assert!(r.oriented.overall.oriented_deg.unwrap().p90 < 0.05);
    assert!(r.oriented.by_region.is_none());
    let fo = r.field_orientation.unwrap();
    assert!(fo.oriented_deg.mean < 1e-2 && fo.unoriented_deg.p90 < 1e-2);
    assert_eq!(r.coverage.unwrap().covered_fraction, 1.0);
    assert_eq!(r.views.len(), 6);
    for v in &r.views {
        assert_eq!(v.metrics.iou, 1.0, "{}", v.view);
        assert!(v.metrics.intersection_pixels > 100, "{}", v.view);
        // Identical renders: only f32 rounding of unit directions (acos near 1).
        assert!(
            v.metrics.orientation_deg.p90 < 0.05,
            "{}: {:?}",
            v.view,
            v.metrics
        );
    }
    assert_eq!(r.pred_lengths, r.reference_lengths);
    assert!(r.roots.is_none() && r.penetration.is_none());
    // JSON round trip (serde_json may change the last ulp of an f64).
    let back: EvalReport = serde_json::from_str(&r.to_json()).unwrap();
    assert_eq!((back.views.len(), back.f1.len()), (6, 3));
    assert!((back.pred_lengths.mean_mm - r.pred_lengths.mean_mm).abs() < 1e-9);
    assert_eq!(back.views[0].metrics.iou, 1.0);
    assert_eq!(
        back.oriented.overall.gt_points,
        r.oriented.overall.gt_points
    );
}

#[test]
fn jitter_lowers_iou() {
    let g = head_groom(120, 21);
    let vs = views(&g);
    let opts = EvalOptions::default();
    let mut last = 1.0;
    for mm in [1.0f32, 4.0, 16.0] {
        let j = jittered(&g, mm * 1e-3, 3);
        let m = image_metrics(&j, &g, &vs[0].camera, &opts.render, opts.mask_threshold).unwrap();
        assert!(m.iou < last, "jitter {mm} mm: IoU {} !< {last}", m.iou);
        last = m.iou;
    }
    assert!(last < 0.8);
    assert!(image_metrics(&g, &g, &vs[0].camera, &opts.render, 1.5).is_err());
}

#[test]
fn evaluate_uses_bust_and_scalp() {
    let bust = hair_mesh::primitives::icosphere(0.05, 2);
    let g = head_groom(30, 2);
    let ctx = EvalContext::new().with_bust(&bust).with_scalp(&bust);
    let r = evaluate(&g, &g, &ctx, &EvalOptions::default()).unwrap();
    // The procedural head (radii ≈ 0.1 m) has strands outside a 5 cm sphere: nothing inside,
    // no root on it.
    assert_eq!(r.penetration.unwrap().inside_fraction, 0.0);
    assert_eq!(r.roots.unwrap().rooted_fraction, 0.0);
    let opts = EvalOptions::default().with_resample_spacing(0.0);
    assert!(evaluate(&g, &g, &ctx, &opts).is_err());
}

#[test]
fn evaluate_reports_oriented_error_per_gt_region() {
    // Every strand reversed; labels: the first half of each strand's points gathering, the
    // rest constrained.
    let g = head_groom(40, 5);
    let half = |i: usize| {
        let s = g.offsets().partition_point(|&o| o <= i) - 1;
        i - g.offsets()[s] < g.strand_len(s) / 2
    };
    let labels: Vec<HairRegion> = (0..g.point_count())
        .map(|i| {
            if half(i) {
                HairRegion::Gathering
            } else {
                HairRegion::Constrained
            }
        })
        .collect();
    let ctx = EvalContext::new().with_gt_regions(&labels);
    let r = evaluate(&flipped(&g, 100), &g, &ctx, &EvalOptions::default()).unwrap();
    // Reversed strands lie on the GT points: the F1 is perfect, every match is reversed.
    assert!(r.f1.iter().all(|s| s.f1 == 1.0));
    assert_eq!(r.oriented.overall.reversed_fraction, Some(1.0));
    let by = r.oriented.by_region.unwrap();
    assert_eq!(by.loose.gt_points, 0);
    assert_eq!(by.gathering.reversed_fraction, Some(1.0));
    assert_eq!(by.constrained.reversed_fraction, Some(1.0));
    let n = by.gathering.gt_points as f64 / r.oriented.overall.gt_points as f64;
    assert!((n - 0.5).abs() < 0.02, "gathering share {n}");
    // Labels that do not cover the GT points are an error.
    let ctx = EvalContext::new().with_gt_regions(&labels[1..]);
    assert!(evaluate(&g, &g, &ctx, &EvalOptions::default()).is_err());
}
