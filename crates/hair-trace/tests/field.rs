//! Field interpolation: validation, the blend against brute force, baked against direct.

use crate::common;
use common::*;
use glam::{Vec2, Vec3};
use hair_trace::{
    Blend, FieldError, Interpolation, OrientationField, SampleKind, TraceError, TraceOptions,
    field_sampler,
};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;

#[test]
fn bad_fields_are_typed_errors() {
    let p = vec![Vec3::ZERO, Vec3::X];
    let o = vec![Vec3::Y, Vec3::Y];
    let k = vec![SampleKind::Volume; 2];
    assert!(matches!(
        OrientationField::new(p.clone(), o.clone(), vec![SampleKind::Volume]),
        Err(FieldError::LengthMismatch { kinds: 1, .. })
    ));
    assert!(matches!(
        OrientationField::new(vec![Vec3::ZERO, Vec3::NAN], o.clone(), k.clone()),
        Err(FieldError::NonFinitePosition { index: 1, .. })
    ));
    assert!(matches!(
        OrientationField::new(p.clone(), vec![Vec3::Y, Vec3::ZERO], k.clone()),
        Err(FieldError::BadOrientation { index: 1, .. })
    ));
    assert!(matches!(
        OrientationField::new(
            p.clone(),
            vec![Vec3::Y, Vec3::splat(f32::INFINITY)],
            k.clone()
        ),
        Err(FieldError::BadOrientation { index: 1, .. })
    ));
    // Orientations are normalised.
    let f = OrientationField::new(p.clone(), vec![Vec3::Y * 3.0, Vec3::X * 0.5], k).unwrap();
    assert_eq!(f.orientations(), &[Vec3::Y, Vec3::X]);
    // One volume sample (the other is surface): no radius.
    let f = OrientationField::new(
        p.clone(),
        o.clone(),
        vec![SampleKind::Volume, SampleKind::Surface],
    )
    .unwrap();
    assert_eq!(
        f.mean_nearest_neighbour_distance(),
        Err(FieldError::TooFewVolumeSamples { count: 1 })
    );
    // Coincident volume samples.
    let f = OrientationField::from_volume(vec![Vec3::X; 3], vec![Vec3::Y; 3]).unwrap();
    assert!(matches!(
        f.mean_nearest_neighbour_distance(),
        Err(FieldError::DegenerateSpacing { .. })
    ));
    // The stage reports it.
    let scalp = square_scalp(Vec2::splat(-1.0), Vec2::splat(1.0), 0.0, 1);
    let domain = hair_trace::FnDomain {
        hair: |_: Vec3| true,
        bust: |_: Vec3| false,
    };
    assert!(matches!(
        hair_trace::trace(&f, &domain, &scalp, &TraceOptions::default()),
        Err(TraceError::Field(FieldError::DegenerateSpacing { .. }))
    ));
}

#[test]
fn bad_options_are_typed_errors() {
    let field = field_from(lattice(Vec3::ZERO, Vec3::ONE * 0.1, 0.01, |_| true), |_| {
        Vec3::Y
    });
    let scalp = square_scalp(Vec2::ZERO, Vec2::splat(0.1), 0.0, 1);
    let domain = hair_trace::FnDomain {
        hair: |_: Vec3| true,
        bust: |_: Vec3| false,
    };
    let base = TraceOptions::default().with_strands(1);
    let cases = [
        ("step_factor", base.clone().with_step_factor(0.0)),
        ("radius_factor", base.clone().with_radius_factor(f32::NAN)),
        ("max_length", base.clone().with_max_length(-1.0)),
        ("max_turn_deg", base.clone().with_max_turn_deg(0.0)),
        ("max_turn_deg", base.clone().with_max_turn_deg(200.0)),
        (
            "bake_spacing_factor",
            base.clone().with_bake_spacing_factor(0.0),
        ),
        (
            "scalp_tolerance_factor",
            base.clone().with_scalp_tolerance_factor(-1.0),
        ),
        (
            "root_grace_factor",
            base.clone().with_root_grace_factor(f32::INFINITY),
        ),
        (
            "boundary_refinement",
            base.clone().with_boundary_refinement(99),
        ),
        ("width", base.clone().with_width(-1.0)),
        ("guide_every", base.clone().with_guide_every(0)),
        (
            "gap_reject_factor",
            base.clone().with_gap_reject_factor(-1.0),
        ),
    ];
    for (name, opts) in cases {
        match hair_trace::trace(&field, &domain, &scalp, &opts) {
            Err(TraceError::BadOption { option, .. }) => assert_eq!(option, name),
            other => panic!("{name}: {other:?}"),
        }
    }
    // 1 km strands at a 2.5 mm step: too many steps.
    assert!(matches!(
        hair_trace::trace(&field, &domain, &scalp, &base.with_max_length(1.0e4)),
        Err(TraceError::TooManySteps { .. })
    ));
}

/// The aligned blend (`Blend::Aligned`: each sample sign-aligned to `heading`) by brute force over
/// every sample.
fn brute_blend(field: &OrientationField, r: f32, x: Vec3, heading: Vec3) -> Option<Vec3> {
    brute_blend_signed(field, r, x, Some(heading))
}

/// The inverse-distance blend of the samples within `r` of `x`, by brute force: each sample
/// aligned to `heading` when one is given, else with its own sign.
fn brute_blend_signed(
    field: &OrientationField,
    r: f32,
    x: Vec3,
    heading: Option<Vec3>,
) -> Option<Vec3> {
    let mut acc = Vec3::ZERO;
    let mut any = false;
    for (p, o) in field.positions().iter().zip(field.orientations()) {
        let d = p.distance(x);
        if d <= r {
            let w = 1.0 / d.max(1e-3 * r);
            let flip = heading.is_some_and(|h| o.dot(h) < 0.0);
            acc += if flip { -w } else { w } * *o;
            any = true;
        }
    }
    if any { acc.try_normalize() } else { None }
}

#[test]
fn direct_blend_matches_brute_force_and_aligns_with_the_heading() {
    let points = random_points(Vec3::ZERO, Vec3::splat(0.1), 3000, 21, |_| true);
    let mut rng = Pcg64Mcg::seed_from_u64(5);
    // Random signs: the blend must not care.
    let signs: Vec<f32> = (0..points.len())
        .map(|_| if rng.random::<bool>() { 1.0 } else { -1.0 })
        .collect();
    let orientations = points
        .iter()
        .zip(&signs)
        .map(|(p, s)| *s * Vec3::new(1.0 + 5.0 * p.y, 0.3, -4.0 * p.x).normalize())
        .collect();
    let field = OrientationField::from_volume(points, orientations).unwrap();
    let opts = TraceOptions::default().with_interpolation(Interpolation::Direct);
    let (sampler, r) = field_sampler(&field, &opts).unwrap();
    let mut nearest_used = 0;
    for _ in 0..2000 {
        let x = Vec3::new(rng.random(), rng.random(), rng.random()) * 0.1;
        let heading = Vec3::new(rng.random::<f32>() - 0.5, rng.random(), rng.random()).normalize();
        let got = sampler
            .orientation(x, heading)
            .expect("nearest fallback never fails");
        assert!(got.dot(heading) >= 0.0);
        assert!((got.length() - 1.0).abs() < 1e-5);
        match brute_blend(&field, r, x, heading) {
            Some(want) => assert!(angle_deg(got, want) < 0.05, "{got:?} vs {want:?}"),
            None => {
                // Fallback: the nearest sample's orientation, aligned.
                let o = nearest_orientation(&field, x);
                let want = if o.dot(heading) < 0.0 { -o } else { o };
                assert!(angle_deg(got, want) < 0.01);
                nearest_used += 1;
            }
        }
    }
    assert!(nearest_used > 0, "the test should exercise the fallback");
}

/// The orientation of the sample nearest to `x`, by brute force.
fn nearest_orientation(field: &OrientationField, x: Vec3) -> Vec3 {
    let (i, _) = field
        .positions()
        .iter()
        .enumerate()
        .map(|(i, p)| (i, p.distance(x)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap();
    field.orientations()[i]
}

/// The paper's oriented blend (`Blend::Oriented`: every sample with its own sign) by brute force.
fn brute_blend_oriented(field: &OrientationField, r: f32, x: Vec3) -> Option<Vec3> {
    brute_blend_signed(field, r, x, None)
}

#[test]
fn oriented_direct_blend_matches_brute_force_and_ignores_the_heading() {
    let points = random_points(Vec3::ZERO, Vec3::splat(0.1), 3000, 21, |_| true);
    let mut rng = Pcg64Mcg::seed_from_u64(6);
    // A smooth field with a few flipped samples: they must pull against their neighbours.
    let orientations = points
        .iter()
        .map(|p| {
            let s = if rng.random::<f32>() < 0.1 { -1.0 } else { 1.0 };
            s * Vec3::new(1.0 + 5.0 * p.y, 0.3, -4.0 * p.x).normalize()
        })
        .collect();
    let field = OrientationField::from_volume(points, orientations).unwrap();
    let opts = TraceOptions::default()
        .with_interpolation(Interpolation::Direct)
        .with_blend(Blend::Oriented);
    let (sampler, r) = field_sampler(&field, &opts).unwrap();
    let mut nearest_used = 0;
    for _ in 0..2000 {
        let x = Vec3::new(rng.random(), rng.random(), rng.random()) * 0.1;
        let heading = Vec3::new(rng.random::<f32>() - 0.5, rng.random(), rng.random()).normalize();
        let got = sampler.orientation(x, heading).expect("nearest fallback");
        assert_eq!(sampler.orientation(x, -heading), Some(got));
        match brute_blend_oriented(&field, r, x) {
            Some(want) => assert!(angle_deg(got, want) < 0.05, "{got:?} vs {want:?}"),
            None => {
                // Fallback: the nearest sample's orientation, as it is.
                assert!(angle_deg(got, nearest_orientation(&field, x)) < 0.01);
                nearest_used += 1;
            }
        }
    }
    assert!(nearest_used > 0, "the test should exercise the fallback");
}

/// Angles (degrees) between the baked and direct evaluations (both with `blend`), and of each
/// against the analytic field, at random points of a helical field sampled on a lattice of
/// spacing 6 mm jittered by `jitter · spacing`.
fn baked_vs_direct(jitter: f32, blend: Blend) -> (Vec<f32>, f64, f64) {
    let mut rng = Pcg64Mcg::seed_from_u64(9);
    let h = 0.006;
    let pitch = 0.04;
    let exact = |p: Vec3| Vec3::new(-p.z, pitch, p.x).normalize();
    let points: Vec<Vec3> = lattice(Vec3::splat(-0.06), Vec3::splat(0.06), h, |_| true)
        .into_iter()
        .map(|p| {
            let j = Vec3::new(rng.random(), rng.random(), rng.random()) - 0.5;
            p + j * (jitter * h)
        })
        .collect();
    let field = field_from(points, exact);
    let options = TraceOptions::default().with_blend(blend);
    let (direct, r) = field_sampler(
        &field,
        &options.clone().with_interpolation(Interpolation::Direct),
    )
    .unwrap();
    let (baked, r2) = field_sampler(&field, &options).unwrap();
    assert_eq!(r, r2);
    let mut diffs = Vec::new();
    let (mut direct_err, mut baked_err) = (0.0f64, 0.0f64);
    while diffs.len() < 4000 {
        let x = (Vec3::new(rng.random(), rng.random(), rng.random()) - 0.5) * 0.1;
        if Vec2::new(x.x, x.z).length() < 0.01 {
            continue; // the helix axis, where the field turns fastest
        }
        let heading = exact(x);
        let a = direct.orientation(x, heading).unwrap();
        let b = baked.orientation(x, heading).unwrap();
        diffs.push(angle_deg(a, b));
        direct_err += f64::from(angle_deg(a, heading));
        baked_err += f64::from(angle_deg(b, heading));
    }
    diffs.sort_by(f32::total_cmp);
    let n = diffs.len() as f64;
    (diffs, direct_err / n, baked_err / n)
}

#[test]
fn baked_field_matches_the_direct_blend_within_two_degrees() {
    for blend in [Blend::Aligned, Blend::Oriented] {
        baked_matches_direct(blend);
    }
}

fn baked_matches_direct(blend: Blend) {
    // Samples on a lattice: everywhere within 2°.
    let (diffs, _, baked_err) = baked_vs_direct(0.0, blend);
    assert!(
        *diffs.last().unwrap() < 2.0,
        "{blend:?}: worst {}°",
        diffs.last().unwrap()
    );
    assert!(baked_err < 0.2, "{blend:?}: baked vs exact {baked_err}°");
    // Jittered samples: the direct blend itself jumps by a few degrees where a sample crosses
    // the r-sphere, which a continuous bake cannot follow; 95 % of points are within 2°, and the
    // bake is no farther from the analytic field than the direct blend.
    let (diffs, direct_err, baked_err) = baked_vs_direct(0.3, blend);
    let p95 = diffs[diffs.len() * 95 / 100];
    let mean = diffs.iter().map(|&d| f64::from(d)).sum::<f64>() / diffs.len() as f64;
    assert!(p95 < 2.0, "{blend:?}: p95 {p95}°");
    assert!(mean < 1.0, "{blend:?}: mean {mean}°");
    assert!(
        baked_err <= direct_err,
        "{blend:?}: baked {baked_err}° vs direct {direct_err}°"
    );
}
