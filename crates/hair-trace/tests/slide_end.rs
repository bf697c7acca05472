//! Where a slide along Ω's boundary ends: at the hairline (the bust just inward), when the
//! strand turns back (a field that makes sliding strands circle a cylinder), and at the slide
//! length cap.

use crate::common;
use common::*;
use glam::{Vec2, Vec3};
use hair_trace::{SdfDomain, StopReason, TraceOptions, Traced, trace};

/// Up the box leaning 25° toward +X (strands reach the side x = 0.05 by y ≈ 0.11 and slide up
/// it, held ½ r under it), with a bust `y < 0` plus the inside of the box deeper than `depth`
/// from that side above y = 0.2 (skin under a thin layer of hair there).
fn hairline_case(depth: f32, options: &TraceOptions) -> Traced {
    let lean = 25f32.to_radians();
    let dir = Vec3::new(lean.sin(), lean.cos(), 0.0);
    let field = field_from(box_samples(), |_| dir);
    let scalp = square_scalp(Vec2::new(0.0, -0.04), Vec2::new(0.04, 0.04), 0.0, 4);
    let domain = SdfDomain {
        hair: box_sdf,
        bust: move |p: Vec3| p.y < 0.0 || (p.y > 0.2 && p.x < 0.05 - depth),
    };
    trace(&field, &domain, &scalp, options).expect("trace")
}

fn base() -> TraceOptions {
    TraceOptions::default()
        .with_strands(60)
        .with_gap_fill(false)
        .with_max_length(0.6)
}

#[test]
fn sliding_stops_at_the_hairline_only_where_the_hair_is_thin() {
    // r = 1 cm: strands held 5 mm under the side; the probe (1 r) reaches 1.5 cm under it.
    let thin = hairline_case(0.012, &base());
    let step = thin.report.step;
    assert_eq!(thin.report.forward_stops.hairline, 60);
    for s in thin.groom.strands() {
        let tip = *s.points.last().unwrap();
        assert!(
            tip.y > 0.2 - step && tip.y < 0.2 + 2.0 * step,
            "thin: tip {tip}"
        );
        assert!(tip.x > 0.05 - 0.012, "thin: tip {tip} in the bust");
    }
    // Off: up to the top, as without the rule.
    let off = hairline_case(0.012, &base().with_slide_hairline_factor(0.0));
    assert_eq!(off.report.forward_stops.hairline, 0);
    assert_eq!(off.report.forward_stops.left_hair, 60);
    for s in off.groom.strands() {
        let tip = *s.points.last().unwrap();
        assert!(tip.y > 0.3 - 2.0 * step, "off: tip {tip}");
    }
    // Thick hair over the skin (3 cm): the probe stays in Ω, strands reach the top.
    let thick = hairline_case(0.03, &base());
    assert_eq!(thick.report.forward_stops.hairline, 0);
    for s in thick.groom.strands() {
        let tip = *s.points.last().unwrap();
        assert!(tip.y > 0.3 - 2.0 * step, "thick: tip {tip}");
    }
    // Bad option.
    assert!(trace_err(&base().with_slide_hairline_factor(-1.0)));
}

fn trace_err(options: &TraceOptions) -> bool {
    let field = field_from(box_samples(), |_| Vec3::Y);
    let scalp = square_scalp(Vec2::splat(-0.04), Vec2::splat(0.04), 0.0, 2);
    let domain = SdfDomain {
        hair: box_sdf,
        bust: |p: Vec3| p.y < 0.0,
    };
    trace(&field, &domain, &scalp, options).is_err()
}

const R: f32 = 0.05;

/// Ω a cylinder of radius 5 cm around +Y, `0 < y < 0.4`.
fn cylinder_sdf(p: Vec3) -> f32 {
    let radial = Vec2::new(p.x, p.z).length() - R;
    radial.max(-p.y).max(p.y - 0.4)
}

/// A swirl round the axis drifting outward (11°) and slowly up: strands spiral out to the wall
/// and then circle along it (they would loop until `max_length`).
fn swirl(p: Vec3) -> Vec3 {
    let rho = Vec3::new(p.x, 0.0, p.z).normalize_or(Vec3::X);
    let theta = Vec3::Y.cross(rho);
    (theta + 0.2 * rho + 0.1 * Vec3::Y).normalize()
}

fn cylinder_case(options: &TraceOptions) -> Traced {
    let samples = lattice(Vec3::new(-R, 0.0, -R), Vec3::new(R, 0.4, R), 0.008, |p| {
        cylinder_sdf(p) < 0.0
    });
    let field = field_from(samples, swirl);
    let scalp = annulus_scalp(0.02, 0.035, 2, 12);
    let domain = SdfDomain {
        hair: cylinder_sdf,
        bust: |p: Vec3| p.y < 0.0,
    };
    trace(&field, &domain, &scalp, options).expect("trace")
}

fn lengths(out: &Traced) -> Vec<f32> {
    out.groom
        .strands()
        .map(|s| polyline_length(s.points))
        .collect()
}

#[test]
fn a_strand_circling_the_boundary_stops_when_it_turns_back() {
    let opts = base().with_strands(40).with_max_length(1.0);
    // Off: every strand circles the wall to the maximum length.
    let off = cylinder_case(&opts.clone().with_slide_turn_deg(180.0));
    assert_eq!(off.report.forward_stops.max_length, 40, "{:?}", off.report);
    // Default (120°): each stops about a third of a turn after reaching the wall.
    let on = cylinder_case(&opts);
    assert_eq!(on.report.forward_stops.turned_back, 40, "{:?}", on.report);
    let step = on.report.step;
    for (s, stop) in on.groom.strands().zip(&on.tip_stops) {
        assert_eq!(*stop, StopReason::TurnedBack);
        let p = s.points;
        let n = p.len();
        let tip_heading = (p[n - 1] - p[n - 2]).normalize();
        // The first point within ½ r + 1 mm of the wall: about where the slide began.
        let first = p
            .iter()
            .position(|q| Vec2::new(q.x, q.z).length() - R > -0.5 * on.report.r - 1e-3)
            .expect("reached the wall");
        let start_heading = (p[first] - p[first.saturating_sub(1)]).normalize();
        let turn = tip_heading
            .dot(start_heading)
            .clamp(-1.0, 1.0)
            .acos()
            .to_degrees();
        assert!((100.0..=125.0).contains(&turn), "turn {turn}°");
        // A third of a turn round the wall is ≈ 2π·5 cm / 3 ≈ 10 cm.
        let slid: f32 = p[first..].windows(2).map(|w| w[0].distance(w[1])).sum();
        assert!((0.06..0.14).contains(&slid), "slid {slid} m");
        assert!(n > 10 && step > 0.0);
    }
    // Bad option.
    assert!(trace_err(&base().with_slide_turn_deg(0.0)));
    assert!(trace_err(&base().with_slide_turn_deg(181.0)));
}

#[test]
fn the_slide_length_cap_ends_slides_at_that_arc_length() {
    let opts = base()
        .with_strands(40)
        .with_max_length(1.0)
        .with_slide_turn_deg(180.0);
    let short = cylinder_case(&opts.clone().with_max_slide_length(0.05));
    let long = cylinder_case(&opts.clone().with_max_slide_length(0.10));
    let step = short.report.step;
    assert_eq!(short.report.forward_stops.slide_limit, 40);
    assert_eq!(long.report.forward_stops.slide_limit, 40);
    // Same strands up to the first cap: the longer cap adds 5 cm of slide to each.
    for (a, b) in lengths(&short).iter().zip(lengths(&long)) {
        assert!(
            (b - a - 0.05).abs() <= 2.0 * step,
            "cap 5 cm: {a} m, cap 10 cm: {b} m"
        );
    }
    assert!(trace_err(&base().with_max_slide_length(-0.1)));
    assert!(trace_err(&base().with_max_slide_length(f32::NAN)));
}
