//! Bit-identity of the traced strands on fixed cases: the hashes below were computed with the
//! integrator before its hot path was reworked (φ carried between steps, one SDF read for the
//! inside test), so any change of a strand point, stop reason or report count shows here.
//! New stop rules are switched off in these cases (their defaults are checked elsewhere).

use crate::common;
use common::*;
use glam::{Vec2, Vec3};
use hair_trace::{FnDomain, SdfDomain, TraceOptions, Traced, trace};

/// FNV-1a over the bits of every point, the strand offsets, the tip stops and the report's
/// counts.
fn digest(out: &Traced) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    let mut eat = |v: u64| {
        for b in v.to_le_bytes() {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    };
    for s in out.groom.strands() {
        eat(s.points.len() as u64);
        for p in s.points {
            for c in p.to_array() {
                eat(u64::from(c.to_bits()));
            }
        }
    }
    for t in &out.tip_stops {
        eat(*t as u64);
    }
    let r = &out.report;
    for v in [
        r.traced,
        r.dropped_short,
        r.gap_seeds,
        r.gap_filled,
        r.gap_dropped,
        r.gap_rejected,
        r.gap_skipped,
        r.points,
        r.forward_stops.total(),
        r.forward_stops.left_hair,
        r.forward_stops.entered_bust,
    ] {
        eat(v as u64);
    }
    h
}

const BUST: f32 = 0.09;
const OUTER: f32 = 0.13;
const FLOOR: f32 = -0.04;

/// A spherical shell above a floor (the bench's scene, smaller).
fn shell_sdf(p: Vec3) -> f32 {
    let d = p.length();
    (d - OUTER).max(BUST - d).max(FLOOR - p.y)
}

/// Down and back over the sphere with a slow outward drift (≈ 14°, so strands slide).
fn shell_flow(p: Vec3) -> Vec3 {
    let n = p.normalize();
    let g = Vec3::new(0.0, -1.0, -0.4).normalize();
    let t = (g - g.dot(n) * n).try_normalize().unwrap_or(n);
    let a = (-(p.length() - BUST) / 0.015).exp();
    (a * n + (1.0 - a) * (t + 0.25 * n))
        .try_normalize()
        .unwrap_or(n)
}

/// The options of these cases: the defaults with every rule added after the reference switched
/// off.
fn base() -> TraceOptions {
    TraceOptions::default()
        .with_slide_turn_deg(180.0)
        .with_max_slide_length(0.0)
        .with_slide_hairline_factor(0.0)
}

fn box_case(lean_deg: f32, options: &TraceOptions, with_distance: bool) -> u64 {
    let lean = lean_deg.to_radians();
    let dir = Vec3::new(lean.sin(), lean.cos(), 0.0);
    let samples = lattice(
        Vec3::new(-0.05, 0.0, -0.05),
        Vec3::new(0.05, 0.3, 0.05),
        0.01,
        |_| true,
    );
    let field = field_from(samples, |_| dir);
    let scalp = square_scalp(Vec2::splat(-0.04), Vec2::splat(0.04), 0.0, 4);
    let out = if with_distance {
        let domain = SdfDomain {
            hair: box_sdf,
            bust: |p: Vec3| p.y < 0.0,
        };
        trace(&field, &domain, &scalp, options)
    } else {
        let domain = FnDomain {
            hair: |p: Vec3| box_sdf(p) < 0.0,
            bust: |p: Vec3| p.y < 0.0,
        };
        trace(&field, &domain, &scalp, options)
    };
    digest(&out.expect("trace"))
}

fn shell_case(options: &TraceOptions) -> u64 {
    let samples = random_points(
        Vec3::new(-OUTER, FLOOR, -OUTER),
        Vec3::splat(OUTER),
        3000,
        5,
        |p| shell_sdf(p) < 0.0,
    );
    let field = field_from(samples, shell_flow);
    let scalp = cap_scalp(BUST, 1.4, 8, 32);
    let domain = SdfDomain {
        hair: shell_sdf,
        bust: |p: Vec3| p.length() < BUST - 0.002,
    };
    digest(&trace(&field, &domain, &scalp, options).expect("trace"))
}

#[test]
fn strands_are_bit_identical_to_the_reference() {
    let b = base().with_strands(200).with_max_length(0.5);
    let got = [
        box_case(25.0, &b, true),
        box_case(25.0, &b.clone().with_slide_depth_factor(0.0), true),
        box_case(60.0, &b, true),
        box_case(25.0, &b, false),
        box_case(25.0, &b.clone().with_slide_deg(0.0), true),
        shell_case(&base().with_strands(2000)),
        shell_case(&base().with_strands(2000).with_gap_fill(false)),
    ];
    eprintln!("digests {got:#x?}");
    let want: [u64; 7] = [
        11665440573897257851,
        8490817751526624746,
        582454744485427085,
        8503704067541637827,
        8503704067541637827,
        11972417463350011381,
        8798554377160103610,
    ];
    assert_eq!(got, want);
}
