//! Field orientation error, roots, penetration, coverage and length statistics.

use crate::common;
use common::{flipped, head_groom};
use glam::Vec3;
use hair_eval::{
    DEFAULT_RESAMPLE_SPACING, EvalError, OrientedPoints, bust_penetration_mesh,
    bust_penetration_within, field_orientation_error, length_stats, roots_on_scalp,
    volume_coverage,
};
use hair_groom::Groom;
use hair_mesh::MeshQuery;
use hair_mesh::primitives::icosphere;

fn field_of(g: &Groom) -> (Vec<Vec3>, Vec<Vec3>) {
    let p = OrientedPoints::from_groom(g, DEFAULT_RESAMPLE_SPACING).unwrap();
    (p.positions().to_vec(), p.tangents().to_vec())
}

#[test]
fn gt_field_has_zero_error() {
    let g = head_groom(80, 4);
    let r = OrientedPoints::from_groom(&g, DEFAULT_RESAMPLE_SPACING).unwrap();
    let (x, o) = field_of(&g);
    let e = field_orientation_error(&x, &o, &r).unwrap();
    assert_eq!(e.samples, x.len());
    assert!(
        e.oriented_deg.mean < 1e-2 && e.oriented_deg.p90 < 1e-2,
        "{e:?}"
    );
    assert!(
        e.unoriented_deg.mean < 1e-2 && e.mean_reference_distance_mm < 1e-6,
        "{e:?}"
    );
}

#[test]
fn flipping_strands_raises_oriented_error_only() {
    let g = head_groom(100, 8);
    let r = OrientedPoints::from_groom(&g, DEFAULT_RESAMPLE_SPACING).unwrap();
    let mut last = -1.0;
    for k in [0usize, 10, 30, 60] {
        let (x, o) = field_of(&flipped(&g, k));
        let e = field_orientation_error(&x, &o, &r).unwrap();
        // Reversed strands score ~180° each, the rest ~0°: the mean is ≈ 180° · k%.
        assert!(e.oriented_deg.mean > last, "k = {k}: {e:?}");
        assert!(
            (e.oriented_deg.mean - 1.8 * k as f64).abs() < 3.0,
            "k = {k}: {e:?}"
        );
        assert!(
            e.unoriented_deg.mean < 0.1 && e.unoriented_deg.p90 < 0.1,
            "k = {k}: {e:?}"
        );
        last = e.oriented_deg.mean;
    }
    // 60 % flipped: the p90 is a flipped sample.
    let (x, o) = field_of(&flipped(&g, 60));
    assert!(
        field_orientation_error(&x, &o, &r)
            .unwrap()
            .oriented_deg
            .p90
            > 179.0
    );
}

#[test]
fn rotated_field_has_known_error() {
    // Reference: one straight strand along +X. Samples along it, rotated 30° about Z.
    let g = Groom::from_polylines([[Vec3::ZERO, Vec3::new(0.1, 0.0, 0.0)]]).unwrap();
    let r = OrientedPoints::from_groom(&g, 1e-3).unwrap();
    let x: Vec<Vec3> = (0..50)
        .map(|i| Vec3::new(i as f32 * 2e-3, 1e-3, 0.0))
        .collect();
    let a = 30f32.to_radians();
    let o = vec![Vec3::new(a.cos(), a.sin(), 0.0); 50];
    let e = field_orientation_error(&x, &o, &r).unwrap();
    assert!((e.oriented_deg.mean - 30.0).abs() < 1e-3, "{e:?}");
    assert!((e.unoriented_deg.mean - 30.0).abs() < 1e-3, "{e:?}");
    assert!((e.mean_reference_distance_mm - 1.0).abs() < 1e-3, "{e:?}");
    let o2 = vec![-o[0]; 50];
    let e2 = field_orientation_error(&x, &o2, &r).unwrap();
    assert!(
        (e2.oriented_deg.mean - 150.0).abs() < 1e-3 && (e2.unoriented_deg.p90 - 30.0).abs() < 1e-3
    );
    assert!(matches!(
        field_orientation_error(&x, &o[..3], &r),
        Err(EvalError::LengthMismatch { .. })
    ));
    assert!(matches!(
        field_orientation_error(&[], &[], &r),
        Err(EvalError::Empty { .. })
    ));
    assert!(matches!(
        field_orientation_error(&[Vec3::ZERO], &[Vec3::ZERO], &r),
        Err(EvalError::BadValue { .. })
    ));
}

/// Half the strands grow outward from a 0.1 m sphere, half grow inward into it.
fn sphere_groom(n: usize) -> Groom {
    let lines: Vec<Vec<Vec3>> = (0..n)
        .map(|s| {
            let d = common::strand_dir(17, s);
            let inward = s % 2 == 1;
            (0..11)
                .map(|k| {
                    let step = 0.005 * k as f32;
                    d * (0.1005 + if inward { -step } else { step })
                })
                .collect()
        })
        .collect();
    Groom::from_polylines(lines).unwrap()
}

#[test]
fn roots_and_penetration_on_a_sphere() {
    let bust = icosphere(0.1, 3);
    let q = MeshQuery::new(&bust);
    let g = sphere_groom(40);
    let roots = roots_on_scalp(&g, &q, 2e-3).unwrap();
    assert_eq!(roots.rooted_fraction, 1.0);
    assert!(roots.mean_distance_mm < 1.0, "{roots:?}");
    // Move every root 5 mm out: none is within 2 mm.
    let far = g.scaled(1.05).unwrap();
    assert_eq!(roots_on_scalp(&far, &q, 2e-3).unwrap().rooted_fraction, 0.0);

    let p = bust_penetration_mesh(&g, &bust).unwrap();
    assert_eq!(p.points, 440);
    assert!((p.inside_fraction - 10.0 / 22.0).abs() < 1e-12, "{p:?}");
    assert_eq!(p.strands_inside_fraction, 0.5);
    // Inward strands reach depths 4.5, 9.5, …, 49.5 mm below the 100 mm sphere (the icosphere's
    // flat faces sit up to ~1.2 mm inside the true sphere, so depths read a little smaller).
    assert!(
        (p.max_depth_mm - 49.5).abs() < 1.5 && (p.mean_depth_mm - 27.0).abs() < 1.5,
        "{p:?}"
    );
    assert!((p.depth_tolerance_mm - 2.0).abs() < 1e-6);
    // Every inside point is deeper than 2 mm.
    assert!((p.deep_fraction - p.inside_fraction).abs() < 1e-12, "{p:?}");
    let shallow = bust_penetration_within(&g, &q, 0.030).unwrap();
    // Depths above 30 mm: 34.5 … 49.5 → 4 of the 10 inside points of each inward strand.
    assert!(
        (shallow.deep_fraction - 4.0 / 22.0).abs() < 1e-12,
        "{shallow:?}"
    );
    assert!(bust_penetration_within(&g, &q, f32::NAN).is_err());
    let outward = g.select(&(0..40).step_by(2).collect::<Vec<_>>()).unwrap();
    assert_eq!(
        bust_penetration_mesh(&outward, &bust)
            .unwrap()
            .inside_fraction,
        0.0
    );
    assert!(matches!(
        roots_on_scalp(&g, &q, -1.0),
        Err(EvalError::BadOption { .. })
    ));
    assert!(matches!(
        bust_penetration_mesh(&Groom::empty(), &bust),
        Err(EvalError::Empty { .. })
    ));
}

#[test]
fn coverage_counts_samples_near_strands() {
    let g = Groom::from_polylines([[Vec3::ZERO, Vec3::new(0.01, 0.0, 0.0)]]).unwrap();
    let pts = OrientedPoints::from_groom(&g, 1e-3).unwrap();
    let samples = [
        Vec3::new(0.005, 0.002, 0.0),
        Vec3::new(0.005, 0.0, 0.004),
        Vec3::new(0.02, 0.0, 0.0),
        Vec3::new(0.0, 0.1, 0.0),
    ];
    let c = volume_coverage(&samples, &pts, 3e-3).unwrap();
    assert_eq!((c.samples, c.covered_fraction), (4, 0.25));
    assert_eq!(
        volume_coverage(&samples, &pts, 5e-3)
            .unwrap()
            .covered_fraction,
        0.5
    );
    assert_eq!(
        volume_coverage(&samples, &pts, 0.1)
            .unwrap()
            .covered_fraction,
        1.0
    );
    assert!(matches!(
        volume_coverage(&[], &pts, 1e-3),
        Err(EvalError::Empty { .. })
    ));
    assert!(matches!(
        volume_coverage(&samples, &pts, f32::NAN),
        Err(EvalError::BadOption { .. })
    ));
}

#[test]
fn length_percentiles_are_exact() {
    let lines: Vec<[Vec3; 3]> = (1..=10)
        .map(|k| {
            let l = 0.01 * k as f32;
            [
                Vec3::ZERO,
                Vec3::new(0.0, -l / 2.0, 0.0),
                Vec3::new(0.0, -l, 0.0),
            ]
        })
        .collect();
    let g = Groom::from_polylines(lines).unwrap();
    let s = length_stats(&g).unwrap();
    assert_eq!(s.strands, 10);
    assert!((s.mean_mm - 55.0).abs() < 1e-3, "{s:?}");
    assert!((s.p10_mm - 10.0).abs() < 1e-3 && (s.p50_mm - 50.0).abs() < 1e-3);
    assert!((s.p90_mm - 90.0).abs() < 1e-3, "{s:?}");
    assert!(matches!(
        length_stats(&Groom::empty()),
        Err(EvalError::Empty { .. })
    ));
}
