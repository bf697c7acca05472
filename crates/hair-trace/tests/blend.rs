//! `Blend::Oriented` (the paper's blend, strands follow the oriented field) against
//! `Blend::Aligned` (samples sign-aligned to the heading): reversals, identity on uniform fields,
//! gap-strand roots, the config spelling.

use crate::common;
use common::*;
use glam::Vec3;
use hair_groom::StrandOrigin;
use hair_trace::{Blend, FnDomain, Interpolation, Scalp, StopReason, TraceOptions, trace};

/// Ω is the box `[0, 0.3] × [−0.05, 0.05]²` (the flow runs along +X), the bust `x < 0`.
fn x_box() -> FnDomain<impl Fn(Vec3) -> bool + Sync, impl Fn(Vec3) -> bool + Sync> {
    FnDomain {
        hair: |p: Vec3| (0.0..=0.3).contains(&p.x) && p.y.abs() <= 0.05 && p.z.abs() <= 0.05,
        bust: |p: Vec3| p.x < 0.0,
    }
}

/// Lattice samples (1 cm, so `r` = 1 cm) filling [`x_box`].
fn x_box_samples() -> Vec<Vec3> {
    lattice(
        Vec3::new(0.0, -0.05, -0.05),
        Vec3::new(0.3, 0.05, 0.05),
        0.01,
        |_| true,
    )
}

/// The scalp: the square `x = 0`, `y, z ∈ [−0.04, 0.04]`, outward normal +X.
fn x_scalp() -> Scalp {
    let positions = vec![
        Vec3::new(0.0, -0.04, -0.04),
        Vec3::new(0.0, 0.04, -0.04),
        Vec3::new(0.0, 0.04, 0.04),
        Vec3::new(0.0, -0.04, 0.04),
    ];
    let normals = vec![Vec3::X; 4];
    Scalp::new(positions, vec![[0, 1, 2], [0, 2, 3]], Some(normals), None).expect("valid scalp")
}

/// +X everywhere except the block `0.1 ≤ x ≤ 0.15` (lattice samples x = 0.10 … 0.15), where the
/// field is reversed (−X).
fn reversed_block(p: Vec3) -> Vec3 {
    if (0.095..=0.155).contains(&p.x) {
        -Vec3::X
    } else {
        Vec3::X
    }
}

fn options(interpolation: Interpolation, blend: Blend) -> TraceOptions {
    TraceOptions::default()
        .with_strands(60)
        .with_interpolation(interpolation)
        .with_blend(blend)
        .with_gap_fill(false)
}

#[test]
fn oriented_strands_stop_where_the_field_reverses_and_aligned_ones_pass() {
    let field = field_from(x_box_samples(), reversed_block);
    for interpolation in [Interpolation::Direct, Interpolation::Baked] {
        // Aligned: the −X samples are flipped toward the heading; every strand crosses the
        // block and ends on Ω's far face x = 0.3.
        let aligned = trace(
            &field,
            &x_box(),
            &x_scalp(),
            &options(interpolation, Blend::Aligned),
        )
        .unwrap();
        let rep = &aligned.report;
        assert_eq!(rep.traced, 60, "{interpolation:?}: {rep:?}");
        assert_eq!(
            rep.forward_stops.left_hair, 60,
            "{interpolation:?}: {rep:?}"
        );
        assert_eq!(rep.forward_stops.against_field, 0);
        for s in aligned.groom.strands() {
            assert!(s.points.last().unwrap().x > 0.299, "{interpolation:?}");
        }

        // Oriented: the blend is exactly ±X (every sample is); it turns to −X between the last
        // +X samples (x = 0.09) and the first −X ones (x = 0.10), and the strand stops there.
        let oriented = trace(
            &field,
            &x_box(),
            &x_scalp(),
            &options(interpolation, Blend::Oriented),
        )
        .unwrap();
        let rep = &oriented.report;
        assert_eq!(rep.traced, 60, "{interpolation:?}: {rep:?}");
        assert_eq!(
            rep.forward_stops.against_field, 60,
            "{interpolation:?}: {rep:?}"
        );
        assert_eq!(rep.forward_stops.total(), 60);
        assert!(
            oriented
                .tip_stops
                .iter()
                .all(|&s| s == StopReason::AgainstField)
        );
        for s in oriented.groom.strands() {
            let tip = s.points.last().unwrap().x;
            assert!(
                (0.09 - rep.step..=0.10).contains(&tip),
                "{interpolation:?}: tip at x = {tip}"
            );
            // Up to the stop the strand runs along +X, as the field does.
            for w in s.points.windows(2) {
                assert!((w[1] - w[0]).dot(Vec3::X) > 0.0);
            }
        }

        // Gap strands meet the same rule and are counted with the gap stops: the seeds beyond
        // the block cannot reach the scalp through it.
        let with_gaps = trace(
            &field,
            &x_box(),
            &x_scalp(),
            &options(interpolation, Blend::Oriented).with_gap_fill(true),
        )
        .unwrap();
        let rep = &with_gaps.report;
        assert!(
            rep.gap_stops.against_field > 0,
            "{interpolation:?}: {rep:?}"
        );
        for (s, origin) in with_gaps.groom.strands().zip(with_gaps.groom.origins()) {
            if *origin == StrandOrigin::GapFilled {
                assert!(s.points.iter().all(|p| p.x < 0.10), "{interpolation:?}");
            }
        }
    }
}

#[test]
fn a_uniform_oriented_field_traces_identically_in_both_blends() {
    let field = field_from(x_box_samples(), |_| Vec3::X);
    for interpolation in [Interpolation::Direct, Interpolation::Baked] {
        // Few roots, so that gap filling traces both halves of many seeds.
        let opts = TraceOptions::default()
            .with_strands(20)
            .with_max_length(0.2)
            .with_interpolation(interpolation);
        let a = trace(
            &field,
            &x_box(),
            &x_scalp(),
            &opts.clone().with_blend(Blend::Aligned),
        )
        .unwrap();
        let o = trace(
            &field,
            &x_box(),
            &x_scalp(),
            &opts.with_blend(Blend::Oriented),
        )
        .unwrap();
        assert!(a.report.gap_filled > 0, "{:?}", a.report);
        assert_eq!(a.report, o.report, "{interpolation:?}");
        assert_eq!(a.tip_stops, o.tip_stops);
        assert_eq!(a.groom.strand_count(), o.groom.strand_count());
        for (sa, so) in a.groom.strands().zip(o.groom.strands()) {
            assert_eq!(sa.points.len(), so.points.len());
            for (pa, po) in sa.points.iter().zip(so.points) {
                assert!(pa.distance(*po) <= 1e-6, "{interpolation:?}: {pa} vs {po}");
            }
        }
    }
}

#[test]
fn oriented_gap_strands_root_upstream_only() {
    // The field flows into the scalp (−X). Aligned tracing reads it as unoriented: forward
    // strands grow out along the scalp normal. Oriented tracing follows it: forward strands
    // enter the bust at once (dropped), and every gap seed's +o half reaches the scalp while
    // its −o half runs away from it, so no strand is rooted (`gap_wrong_end`).
    let field = field_from(x_box_samples(), |_| -Vec3::X);
    let opts = TraceOptions::default().with_strands(20);
    let aligned = trace(&field, &x_box(), &x_scalp(), &opts).unwrap();
    assert_eq!(aligned.report.traced, 20, "{:?}", aligned.report);
    assert_eq!(aligned.report.gap_wrong_end, 0);
    let oriented = trace(
        &field,
        &x_box(),
        &x_scalp(),
        &opts.with_blend(Blend::Oriented),
    )
    .unwrap();
    let rep = &oriented.report;
    assert_eq!(rep.traced, 0, "{rep:?}");
    assert_eq!(rep.dropped_short, 20);
    assert_eq!(rep.forward_stops.entered_bust, 20);
    assert_eq!(rep.gap_filled, 0);
    assert!(rep.gap_wrong_end > 0, "{rep:?}");
    assert!(rep.gap_wrong_end <= rep.gap_dropped - rep.gap_rejected);
    assert_eq!(oriented.groom.strand_count(), 0);

    // Flowing out of the scalp, gap strands are rooted at their −o end and run along +X.
    let field = field_from(x_box_samples(), |_| Vec3::X);
    let out = trace(
        &field,
        &x_box(),
        &x_scalp(),
        &TraceOptions::default()
            .with_strands(20)
            .with_blend(Blend::Oriented),
    )
    .unwrap();
    assert!(out.report.gap_filled > 0, "{:?}", out.report);
    assert_eq!(out.report.gap_wrong_end, 0);
    for s in out.groom.strands() {
        assert!(s.points[0].x.abs() < 1e-6, "root {:?}", s.points[0]);
        // The first segment joins the traced end to its closest scalp point (sideways for the
        // seeds of Ω's rim beside the scalp); the traced points run along +X.
        for w in s.points[1..].windows(2) {
            assert!((w[1] - w[0]).dot(Vec3::X) > 0.0, "{:?}", &s.points[..3]);
        }
    }
}

#[test]
fn the_blend_is_spelt_in_snake_case_and_typos_are_errors() {
    let parsed: TraceOptions = toml::from_str("blend = \"oriented\"\n").unwrap();
    assert_eq!(parsed, TraceOptions::default().with_blend(Blend::Oriented));
    let parsed: TraceOptions = toml::from_str("blend = \"aligned\"\n").unwrap();
    assert_eq!(parsed, TraceOptions::default());
    assert_eq!(TraceOptions::default().blend, Blend::Aligned);
    // Round trip through TOML.
    let opts = TraceOptions::default()
        .with_blend(Blend::Oriented)
        .with_strands(123);
    let text = toml::to_string(&opts).unwrap();
    assert!(text.contains("blend = \"oriented\""), "{text}");
    assert_eq!(toml::from_str::<TraceOptions>(&text).unwrap(), opts);
    // A misspelt value names the key and the accepted values.
    let err = toml::from_str::<TraceOptions>("blend = \"orientd\"\n")
        .unwrap_err()
        .to_string();
    assert!(err.contains("blend"), "{err}");
    assert!(err.contains("aligned") && err.contains("oriented"), "{err}");
    // So does a misspelt key.
    let err = toml::from_str::<TraceOptions>("blnd = \"oriented\"\n")
        .unwrap_err()
        .to_string();
    assert!(err.contains("blnd"), "{err}");
}

/// Ω for [`junction`]: the box `[0, 0.2] × [−0.12, 0.12] × [−0.05, 0.05]`, the bust `x < 0`.
fn junction_box() -> FnDomain<impl Fn(Vec3) -> bool + Sync, impl Fn(Vec3) -> bool + Sync> {
    FnDomain {
        hair: |p: Vec3| (0.0..=0.2).contains(&p.x) && p.y.abs() <= 0.12 && p.z.abs() <= 0.05,
        bust: |p: Vec3| p.x < 0.0,
    }
}

/// A strand entering a coil: +X from the scalp for `x < 0.08`, then the oriented field runs
/// across the heading, `+Y` leaning back by `atan 0.1` (≈ 6°): the heading `+X` meets the
/// unoriented lines at 96° / 84°, so aligning each sample to it picks `−Y`.
fn junction(p: Vec3) -> Vec3 {
    if p.x < 0.08 {
        Vec3::X
    } else {
        Vec3::new(-0.1, 1.0, 0.0).normalize()
    }
}

#[test]
fn guided_strands_take_the_oriented_sense_where_the_field_turns_across_them() {
    let samples = lattice(
        Vec3::new(0.0, -0.12, -0.05),
        Vec3::new(0.2, 0.12, 0.05),
        0.01,
        |_| true,
    );
    let field = field_from(samples, junction);
    for interpolation in [Interpolation::Direct, Interpolation::Baked] {
        let run = |blend| {
            let opts = options(interpolation, blend).with_max_turn_deg(90.0);
            trace(&field, &junction_box(), &x_scalp(), &opts).unwrap()
        };
        // Share of the points past the turn (more than 3 cm off the scalp's square sideways)
        // that each groom has on the +Y side.
        let plus_y = |g: &hair_groom::Groom| {
            let past: Vec<Vec3> = g
                .strands()
                .flat_map(|s| s.points.iter().copied())
                .filter(|p| p.y.abs() > 0.07)
                .collect();
            assert!(past.len() > 100, "{interpolation:?}: {} points", past.len());
            past.iter().filter(|p| p.y > 0.0).count() as f64 / past.len() as f64
        };
        let aligned = run(Blend::Aligned);
        let guided = run(Blend::Guided);
        let (a, g) = (plus_y(&aligned.groom), plus_y(&guided.groom));
        assert!(a < 0.1, "{interpolation:?}: aligned +Y share {a}");
        assert!(g > 0.9, "{interpolation:?}: guided +Y share {g}");
        assert_eq!(guided.report.traced, 60, "{:?}", guided.report);
    }
}

#[test]
fn guided_is_aligned_where_the_field_runs_along_the_heading() {
    // The reversed block of the first test: the guide (the oriented blend) points against the
    // heading there, `h + λσm` stays on the heading's side, and guided strands cross the block
    // exactly as aligned ones do.
    let field = field_from(x_box_samples(), reversed_block);
    for interpolation in [Interpolation::Direct, Interpolation::Baked] {
        let a = trace(
            &field,
            &x_box(),
            &x_scalp(),
            &options(interpolation, Blend::Aligned),
        )
        .unwrap();
        let g = trace(
            &field,
            &x_box(),
            &x_scalp(),
            &options(interpolation, Blend::Guided),
        )
        .unwrap();
        assert_eq!(a.report, g.report, "{interpolation:?}");
        assert_eq!(a.groom, g.groom, "{interpolation:?}");
    }
    // The weight is checked.
    let err = trace(
        &field,
        &x_box(),
        &x_scalp(),
        &options(Interpolation::Baked, Blend::Guided).with_sense_weight(1.5),
    )
    .unwrap_err();
    assert!(err.to_string().contains("sense_weight"), "{err}");
}
