//! Tests of the `Groom` type: validation, views, transforms, resampling, smoothing, concat/filter.

use glam::{Affine3A, Quat, Vec2, Vec3};
use hair_groom::{Groom, GroomBuilder, GroomError, GroomParts, StrandAttributes, StrandOrigin};

fn two_strands() -> Groom {
    let mut b = GroomBuilder::new();
    b.push_strand(
        &[
            Vec3::ZERO,
            Vec3::new(0.0, -0.1, 0.0),
            Vec3::new(0.0, -0.2, 0.0),
        ],
        StrandAttributes::default()
            .with_width(1e-4)
            .with_root_uv(Some(Vec2::new(0.1, 0.2))),
    );
    b.push_strand(
        &[Vec3::X, Vec3::new(1.0, 0.0, 0.3)],
        StrandAttributes::default()
            .with_guide(true)
            .with_origin(StrandOrigin::GapFilled)
            .with_root_uv(Some(Vec2::new(0.5, 0.5))),
    );
    b.build().unwrap()
}

#[test]
fn counts_views_and_bbox() {
    let g = two_strands();
    assert_eq!(g.strand_count(), 2);
    assert_eq!(g.point_count(), 5);
    assert_eq!(g.offsets(), &[0, 3, 5]);
    let s1 = g.strand(1).unwrap();
    assert_eq!(s1.points, &[Vec3::X, Vec3::new(1.0, 0.0, 0.3)]);
    assert!(s1.attributes.guide);
    assert_eq!(s1.attributes.origin, StrandOrigin::GapFilled);
    assert_eq!(s1.attributes.root_uv, Some(Vec2::new(0.5, 0.5)));
    assert!(g.strand(2).is_none());
    assert!((g.strand(0).unwrap().length() - 0.2).abs() < 1e-6);
    let bb = g.bounding_box().unwrap();
    assert_eq!(bb.min, Vec3::new(0.0, -0.2, 0.0));
    assert_eq!(bb.max, Vec3::new(1.0, 0.0, 0.3));
    assert_eq!(g.strands().len(), 2);
    assert!(Groom::empty().bounding_box().is_none());
}

#[test]
fn validation_rejects_bad_input() {
    let one_point = GroomParts::from_points(vec![Vec3::ZERO], vec![0, 1]);
    assert_eq!(
        Groom::new(one_point),
        Err(GroomError::TooFewPoints {
            strand: 0,
            count: 1
        })
    );
    let nan = GroomParts::from_points(
        vec![Vec3::ZERO, Vec3::X, Vec3::ZERO, Vec3::NAN],
        vec![0, 2, 4],
    );
    assert!(matches!(
        Groom::new(nan),
        Err(GroomError::NonFinitePoint {
            strand: 1,
            point: 3,
            ..
        })
    ));
    let bad_end = GroomParts::from_points(vec![Vec3::ZERO, Vec3::X], vec![0, 3]);
    assert!(matches!(
        Groom::new(bad_end),
        Err(GroomError::BadOffsets { .. })
    ));
    let mut short_width = GroomParts::from_points(vec![Vec3::ZERO, Vec3::X], vec![0, 2]);
    short_width.width.clear();
    assert!(matches!(
        Groom::new(short_width),
        Err(GroomError::AttributeLength {
            attribute: "width",
            expected: 1,
            found: 0
        })
    ));
    let mut neg = GroomParts::from_points(vec![Vec3::ZERO, Vec3::X], vec![0, 2]);
    neg.width[0] = -1.0;
    assert!(matches!(Groom::new(neg), Err(GroomError::BadWidth { .. })));
    // Mixed root UVs in the builder.
    let mut b = GroomBuilder::new();
    b.push_strand(&[Vec3::ZERO, Vec3::X], StrandAttributes::default());
    b.push_strand(
        &[Vec3::ZERO, Vec3::X],
        StrandAttributes::default().with_root_uv(Some(Vec2::ZERO)),
    );
    assert!(matches!(
        b.build(),
        Err(GroomError::MixedRootUv { strand: 1, .. })
    ));
}

#[test]
fn similarity_transform_moves_points_and_scales_widths() {
    let g = two_strands();
    let t = Affine3A::from_scale_rotation_translation(
        Vec3::splat(2.0),
        Quat::from_rotation_y(0.7),
        Vec3::new(1.0, 2.0, 3.0),
    );
    let h = g.transformed(&t).unwrap();
    for (a, b) in g.points().iter().zip(h.points()) {
        assert!((t.transform_point3(*a) - *b).length() < 1e-6);
    }
    assert!((h.widths()[0] - 2e-4).abs() < 1e-9);
    let len0 = g.strand(0).unwrap().length();
    assert!((h.strand(0).unwrap().length() - 2.0 * len0).abs() < 1e-5);
    assert!(g.scaled(0.0).is_err());
}

#[test]
fn resampling_gives_uniform_spacing_and_keeps_ends() {
    // An L-shaped strand of length 0.3 m.
    let g = Groom::from_polylines([vec![
        Vec3::ZERO,
        Vec3::new(0.0, -0.2, 0.0),
        Vec3::new(0.1, -0.2, 0.0),
    ]])
    .unwrap();
    let r = g.resampled(0.01).unwrap();
    let s = r.strand(0).unwrap();
    assert_eq!(s.len(), 31);
    assert_eq!(s.root(), Vec3::ZERO);
    assert_eq!(s.tip(), Vec3::new(0.1, -0.2, 0.0));
    for w in s.points.windows(2) {
        // Spacing is exact along straight pieces; only the corner segment may be shorter.
        let d = w[0].distance(w[1]);
        assert!(d <= 0.01 + 1e-6 && d > 0.007, "spacing {d}");
    }
    assert!((s.length() - 0.3).abs() < 3e-3);
    assert_eq!(g.resampled_to_count(5).unwrap().point_count(), 5);
}

#[test]
fn smoothing_fixes_root_and_reduces_zigzag() {
    let zig: Vec<Vec3> = (0..10)
        .map(|k| Vec3::new(if k % 2 == 0 { 0.0 } else { 0.01 }, -0.01 * k as f32, 0.0))
        .collect();
    let g = Groom::from_polylines([zig.clone()]).unwrap();
    let s = g.smoothed(5, 0.5).unwrap();
    let p = s.strand(0).unwrap().points;
    assert_eq!(p[0], zig[0]);
    let amp = |pts: &[Vec3]| {
        pts[3..7]
            .iter()
            .map(|q| (q.x - 0.005).abs())
            .fold(0.0f32, f32::max)
    };
    assert!(amp(p) < 0.5 * amp(&zig), "{} vs {}", amp(p), amp(&zig));
    assert_eq!(g.smoothed(0, 0.5).unwrap(), g);
}

#[test]
fn concat_and_filter() {
    let g = two_strands();
    let c = Groom::concat(&[&g, &g]).unwrap();
    assert_eq!(c.strand_count(), 4);
    assert_eq!(c.strand(3).unwrap().points, g.strand(1).unwrap().points);
    let guides = c.filter(|s| s.attributes.guide);
    assert_eq!(guides.strand_count(), 2);
    assert!(guides.guides().iter().all(|&x| x));
    // Groom without UVs does not concat with one that has them.
    let plain = Groom::from_polylines([vec![Vec3::ZERO, Vec3::Y]]).unwrap();
    assert!(Groom::concat(&[&g, &plain]).is_err());
    assert_eq!(Groom::concat(&[&Groom::empty(), &plain]).unwrap(), plain);
}
