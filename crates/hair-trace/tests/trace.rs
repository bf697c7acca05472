//! Tracing on analytic fields: exact lengths, helices, stop rules, gap filling, determinism.

use crate::common;
use common::*;
use glam::{Vec2, Vec3};
use hair_groom::StrandOrigin;
use hair_trace::{
    Fallback, FnDomain, GridDomain, GuideSelection, Interpolation, OccupancyGrid, SdfDomain,
    TraceOptions, trace,
};

/// Box Ω `[-0.05, 0.05] × [0, 0.3] × [-0.05, 0.05]`, bust `y < 0`.
fn box_domain() -> FnDomain<impl Fn(Vec3) -> bool + Sync, impl Fn(Vec3) -> bool + Sync> {
    FnDomain {
        hair: |p: Vec3| p.x.abs() <= 0.05 && p.z.abs() <= 0.05 && (0.0..=0.3).contains(&p.y),
        bust: |p: Vec3| p.y < 0.0,
    }
}

#[test]
fn uniform_field_gives_straight_strands_of_exactly_max_length() {
    let field = field_from(box_samples(), |_| Vec3::Y);
    let scalp = square_scalp(Vec2::splat(-0.04), Vec2::splat(0.04), 0.0, 4);
    for interpolation in [Interpolation::Baked, Interpolation::Direct] {
        let opts = TraceOptions::default()
            .with_strands(200)
            .with_max_length(0.2)
            .with_interpolation(interpolation)
            .with_gap_fill(false);
        let out = trace(&field, &box_domain(), &scalp, &opts).unwrap();
        let rep = &out.report;
        // Lattice spacing 1 cm: every nearest neighbour is 1 cm away.
        assert!((rep.mean_nn_distance - 0.01).abs() < 1e-6, "{rep:?}");
        assert!((rep.step - 0.0025).abs() < 1e-7);
        assert_eq!(rep.traced, 200);
        assert_eq!(rep.forward_stops.max_length, 200);
        let expected_points = (0.2f32 / rep.step - 1e-3).ceil() as usize + 1;
        for s in out.groom.strands() {
            assert_eq!(s.points.len(), expected_points);
            let len = polyline_length(s.points);
            assert!((len - 0.2).abs() < 1e-5, "length {len}");
            let root = s.points[0];
            for p in s.points {
                assert!((p.x - root.x).abs() < 1e-6 && (p.z - root.z).abs() < 1e-6);
            }
            assert!((s.points.last().unwrap().y - 0.2).abs() < 1e-5);
        }
    }
}

#[test]
fn uniform_field_strands_end_on_the_hair_boundary() {
    // Orientations point down: the root heading follows the scalp normal, so strands still grow
    // up, and stop on Ω's top face y = 0.3 within step / 2^refinement.
    let field = field_from(box_samples(), |_| -Vec3::Y);
    let scalp = square_scalp(Vec2::splat(-0.04), Vec2::splat(0.04), 0.0, 4);
    let opts = TraceOptions::default()
        .with_strands(100)
        .with_gap_fill(false);
    let out = trace(&field, &box_domain(), &scalp, &opts).unwrap();
    assert_eq!(out.report.forward_stops.left_hair, 100);
    let tol = out.report.step / 64.0 + 1e-6;
    for s in out.groom.strands() {
        let len = polyline_length(s.points);
        assert!((0.3 - tol..=0.3 + 1e-6).contains(&len), "length {len}");
        assert!(s.points.iter().all(|p| p.y <= 0.3));
    }
}

#[test]
fn helical_field_gives_helices_within_a_millimetre() {
    // o(x) ∝ (−z, p, x): integral curves are helices about +Y, radius ρ₀, θ(y) = θ₀ + (y − y₀)/p.
    let pitch = 0.05f32;
    let inside = |p: Vec3| {
        let rho = Vec2::new(p.x, p.z).length();
        (0.01..=0.07).contains(&rho) && (0.0..=0.25).contains(&p.y)
    };
    let samples = lattice(
        Vec3::new(-0.075, -0.005, -0.075),
        Vec3::new(0.075, 0.255, 0.075),
        0.005,
        |p| {
            let rho = Vec2::new(p.x, p.z).length();
            (0.005..=0.075).contains(&rho)
        },
    );
    let field = field_from(samples, |p| Vec3::new(-p.z, pitch, p.x).normalize());
    let domain = FnDomain {
        hair: inside,
        bust: |p: Vec3| p.y < 0.0,
    };
    let scalp = annulus_scalp(0.025, 0.055, 4, 48);
    for interpolation in [Interpolation::Baked, Interpolation::Direct] {
        let opts = TraceOptions::default()
            .with_strands(60)
            .with_max_length(0.2)
            .with_interpolation(interpolation)
            .with_gap_fill(false);
        let out = trace(&field, &domain, &scalp, &opts).unwrap();
        assert_eq!(out.report.traced, 60);
        let mut worst = 0.0f32;
        for s in out.groom.strands() {
            let root = s.points[0];
            let rho0 = Vec2::new(root.x, root.z).length();
            let theta0 = root.z.atan2(root.x);
            for p in s.points {
                let theta = theta0 + (p.y - root.y) / pitch;
                let exact = Vec2::new(theta.cos(), theta.sin()) * rho0;
                worst = worst.max(Vec2::new(p.x, p.z).distance(exact));
            }
            // A helix of length 0.2 m at this pitch rises 0.2·p/√(ρ²+p²).
            let rise = s.points.last().unwrap().y;
            let expected = 0.2 * pitch / (rho0 * rho0 + pitch * pitch).sqrt();
            assert!((rise - expected).abs() < 2e-3, "rise {rise} vs {expected}");
        }
        assert!(worst < 1e-3, "{interpolation:?}: worst deviation {worst} m");
    }
}

#[test]
fn flipping_every_orientation_changes_nothing() {
    let samples = random_points(
        Vec3::new(-0.05, 0.0, -0.05),
        Vec3::new(0.05, 0.3, 0.05),
        3000,
        3,
        |_| true,
    );
    let o = |p: Vec3| Vec3::new(p.z * 3.0, 1.0, 0.5 - p.x).normalize();
    let a = field_from(samples.clone(), o);
    let b = field_from(samples, |p| -o(p));
    let scalp = square_scalp(Vec2::splat(-0.04), Vec2::splat(0.04), 0.0, 4);
    let opts = TraceOptions::default().with_strands(100);
    let ga = trace(&a, &box_domain(), &scalp, &opts).unwrap();
    let gb = trace(&b, &box_domain(), &scalp, &opts).unwrap();
    assert!(ga.groom.point_count() > 100 * 10);
    assert_eq!(ga.groom, gb.groom);
}

#[test]
fn sharp_field_turns_stop_strands() {
    // +Y below y = 0.1, +X above: with r ≪ spacing the nearest-sample fallback jumps by 90°.
    let field = field_from(box_samples(), |p| if p.y < 0.1 { Vec3::Y } else { Vec3::X });
    let scalp = square_scalp(Vec2::splat(-0.04), Vec2::splat(0.04), 0.0, 4);
    let opts = TraceOptions::default()
        .with_strands(50)
        .with_radius_factor(0.2)
        .with_step_factor(2.0)
        .with_interpolation(Interpolation::Direct)
        .with_gap_fill(false);
    let out = trace(&field, &box_domain(), &scalp, &opts).unwrap();
    assert_eq!(out.report.forward_stops.sharp_turn, 50, "{:?}", out.report);
    for s in out.groom.strands() {
        let tip = s.points.last().unwrap();
        assert!((0.09..=0.105).contains(&tip.y), "tip {tip:?}");
    }
}

#[test]
fn stop_fallback_ends_strands_where_samples_end() {
    // Samples only below y = 0.15; Ω is the whole box.
    let samples = lattice(
        Vec3::new(-0.05, 0.0, -0.05),
        Vec3::new(0.05, 0.15, 0.05),
        0.01,
        |_| true,
    );
    let field = field_from(samples, |_| Vec3::Y);
    let scalp = square_scalp(Vec2::splat(-0.04), Vec2::splat(0.04), 0.0, 4);
    for interpolation in [Interpolation::Baked, Interpolation::Direct] {
        let opts = TraceOptions::default()
            .with_strands(40)
            .with_fallback(Fallback::Stop)
            .with_interpolation(interpolation)
            .with_gap_fill(false);
        let out = trace(&field, &box_domain(), &scalp, &opts).unwrap();
        assert_eq!(out.report.forward_stops.no_field, 40, "{:?}", out.report);
        for s in out.groom.strands() {
            let tip_y = s.points.last().unwrap().y;
            // Direct: the last point within r of a sample (y ≤ 0.16) plus at most one step;
            // baked: where the non-empty nodes' trilinear weight drops below ½, half a node
            // spacing (2.5 mm) beyond that.
            assert!((0.15..=0.1651).contains(&tip_y), "tip {tip_y}");
        }
        // With the nearest fallback the same strands run on to the top of Ω.
        let opts = opts.with_fallback(Fallback::Nearest);
        let out = trace(&field, &box_domain(), &scalp, &opts).unwrap();
        assert_eq!(out.report.forward_stops.left_hair, 40);
    }
}

#[test]
fn gap_filling_reaches_the_scalp_or_drops() {
    // Flow up-right at 45°; the scalp is the left half of the floor. Forward strands from 12
    // roots leave most of the left band uncovered (gap strands root there); the floor's right
    // half is not scalp, so seeds below the diagonal x − y > 0 cannot reach it (dropped).
    let inside = |p: Vec3| p.x.abs() <= 0.05 && p.z.abs() <= 0.02 && (0.0..=0.2).contains(&p.y);
    let domain = FnDomain {
        hair: inside,
        bust: |p: Vec3| p.y < 0.0,
    };
    let samples = lattice(
        Vec3::new(-0.05, 0.0, -0.02),
        Vec3::new(0.05, 0.2, 0.02),
        0.006,
        |_| true,
    );
    let dir = Vec3::new(1.0, 1.0, 0.0).normalize();
    let field = field_from(samples.clone(), |_| dir);
    let scalp = square_scalp(Vec2::new(-0.05, -0.02), Vec2::new(0.0, 0.02), 0.0, 6);
    let opts = TraceOptions::default()
        .with_strands(12)
        .with_guide_every(5)
        .with_guides(GuideSelection::Every);
    let out = trace(&field, &domain, &scalp, &opts).unwrap();
    let rep = &out.report;
    let r = rep.r;
    assert!(rep.coverage_forward < 0.3, "{rep:?}");
    assert!(rep.gap_filled > 0 && rep.gap_dropped > 0, "{rep:?}");
    assert_eq!(
        rep.gap_seeds,
        rep.gap_filled + rep.gap_dropped + rep.gap_skipped
    );
    assert!(rep.gap_rejected <= rep.gap_dropped);
    // Without rejection every seed is traced; the coverage rejection loses stays small.
    let all = trace(
        &field,
        &domain,
        &scalp,
        &opts.clone().with_gap_reject_factor(0.0),
    )
    .unwrap();
    assert_eq!(all.report.gap_rejected, 0);
    eprintln!("with rejection {rep:?}\nwithout {:?}", all.report);
    assert!(
        all.report.coverage >= rep.coverage - 0.02,
        "{:?}",
        all.report
    );
    assert_eq!(rep.strands, rep.traced + rep.gap_filled);
    assert_eq!(out.groom.strand_count(), rep.strands);
    assert_eq!(rep.guides, rep.strands.div_ceil(5));
    assert!(rep.coverage > rep.coverage_forward);

    // Coverage, recomputed by brute force.
    let pts = out.groom.points();
    let covered = samples
        .iter()
        .filter(|s| pts.iter().any(|p| p.distance_squared(**s) <= r * r))
        .count();
    assert!((rep.coverage - covered as f64 / samples.len() as f64).abs() < 1e-12);
    // Every seed whose backward ray meets the scalp (x − y ∈ [−0.05, 0]) is covered.
    for s in &samples {
        if (-0.049..=-0.001).contains(&(s.x - s.y)) {
            assert!(pts.iter().any(|p| p.distance(*s) <= r), "uncovered {s:?}");
        }
    }
    for (i, s) in out.groom.strands().enumerate() {
        let origin = out.groom.origins()[i];
        assert_eq!(origin == StrandOrigin::GapFilled, i >= rep.traced);
        // Roots on the scalp, strands run root → tip along +dir.
        assert_eq!(s.points[0].y, 0.0);
        assert!(s.points[0].x <= 1e-6);
        for w in s.points.windows(2) {
            assert!(
                (w[1] - w[0]).dot(dir) > 0.0,
                "strand {i}: {:?}",
                &s.points[..4.min(s.points.len())]
            );
        }
        assert!(s.points.iter().all(|p| p.y >= 0.0));
    }
    // Root UVs are interpolated: u = (x + 0.05) / 0.05, v = (z + 0.02) / 0.04.
    let uvs = out.groom.root_uvs().expect("the scalp has UVs");
    for (i, uv) in uvs.iter().enumerate() {
        let root = out.groom.root(i);
        assert!((uv.x - (root.x + 0.05) / 0.05).abs() < 1e-4);
        assert!((uv.y - (root.z + 0.02) / 0.04).abs() < 1e-4);
    }
}

#[test]
fn outputs_do_not_depend_on_the_thread_count() {
    let samples = random_points(
        Vec3::new(-0.05, 0.0, -0.05),
        Vec3::new(0.05, 0.3, 0.05),
        4000,
        11,
        |_| true,
    );
    let field = field_from(samples, |p| {
        Vec3::new(p.z * 8.0, 1.0, -p.x * 5.0).normalize()
    });
    let scalp = square_scalp(Vec2::new(-0.04, -0.04), Vec2::new(0.0, 0.04), 0.0, 3);
    let opts = TraceOptions::default().with_strands(700).with_seed(5);
    let run = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| trace(&field, &box_domain(), &scalp, &opts).unwrap())
    };
    let one = run(1);
    let three = run(3);
    assert!(one.report.gap_filled > 0, "{:?}", one.report);
    assert_eq!(one.groom, three.groom);
    assert_eq!(one.report, three.report);
    // A different seed moves the roots.
    let other = trace(&field, &box_domain(), &scalp, &opts.clone().with_seed(6)).unwrap();
    assert_ne!(other.groom.root(0), one.groom.root(0));
}

#[test]
fn grid_domain_matches_the_predicates() {
    let field = field_from(box_samples(), |_| Vec3::Y);
    let scalp = square_scalp(Vec2::splat(-0.04), Vec2::splat(0.04), 0.0, 4);
    let lo = Vec3::new(-0.06, -0.05, -0.06);
    let hi = Vec3::new(0.06, 0.31, 0.06);
    let d = box_domain();
    let grid = GridDomain {
        hair: OccupancyGrid::from_fn(lo, hi, 0.002, |p| (d.hair)(p)).unwrap(),
        bust: OccupancyGrid::from_fn(lo, hi, 0.002, |p| (d.bust)(p)).unwrap(),
    };
    let opts = TraceOptions::default()
        .with_strands(50)
        .with_gap_fill(false);
    let out = trace(&field, &grid, &scalp, &opts).unwrap();
    assert_eq!(out.report.forward_stops.left_hair, 50);
    for s in out.groom.strands() {
        // The voxel boundary lies within one voxel of y = 0.3.
        let len = polyline_length(s.points);
        assert!((len - 0.3).abs() <= 0.002 + 1e-4, "length {len}");
    }
}

#[test]
fn stops_before_the_first_step_are_dropped_and_counted() {
    // No sample within r of the scalp and the `Stop` fallback: no root can take a step.
    let samples = lattice(
        Vec3::new(-0.05, 0.05, -0.05),
        Vec3::new(0.05, 0.3, 0.05),
        0.01,
        |_| true,
    );
    let field = field_from(samples, |_| Vec3::Y);
    let scalp = square_scalp(Vec2::splat(-0.04), Vec2::splat(0.04), 0.0, 2);
    let opts = TraceOptions::default()
        .with_strands(30)
        .with_fallback(Fallback::Stop)
        .with_gap_fill(false);
    let out = trace(&field, &box_domain(), &scalp, &opts).unwrap();
    assert_eq!(out.report.traced, 0);
    assert_eq!(out.report.dropped_short, 30);
    assert_eq!(out.report.forward_stops.no_field, 30);
    assert!(out.groom.is_empty());
}

#[test]
fn a_field_tangent_to_the_scalp_grows_along_it() {
    // Exactly tangent orientations: the sign alignment picks +X, steps stay on y = 0, which is
    // not inside the bust (y < 0), until the strand leaves Ω through its side.
    let field = field_from(box_samples(), |_| Vec3::X);
    let scalp = square_scalp(Vec2::splat(-0.04), Vec2::splat(0.04), 0.0, 2);
    let opts = TraceOptions::default()
        .with_strands(30)
        .with_gap_fill(false)
        .with_root_grace_factor(0.0);
    let out = trace(&field, &box_domain(), &scalp, &opts).unwrap();
    assert_eq!(out.report.traced, 30, "{:?}", out.report);
    assert_eq!(out.report.forward_stops.left_hair, 30);
    assert!(out.groom.points().iter().all(|p| p.y == 0.0));
    for s in out.groom.strands() {
        assert!((s.points.last().unwrap().x - 0.05).abs() < 1e-3);
    }
}

#[test]
fn report_counts_are_consistent_and_serialisable() {
    let samples = random_points(
        Vec3::new(-0.05, 0.0, -0.05),
        Vec3::new(0.05, 0.3, 0.05),
        2000,
        1,
        |_| true,
    );
    let field = field_from(samples.clone(), |p| {
        Vec3::new((p.y * 30.0).sin(), 1.0, 0.3).normalize()
    });
    let scalp = square_scalp(Vec2::splat(-0.05), Vec2::splat(0.05), 0.0, 4);
    let out = trace(
        &field,
        &box_domain(),
        &scalp,
        &TraceOptions::default().with_strands(300),
    )
    .unwrap();
    let rep = &out.report;
    // r is the brute-force mean nearest-neighbour distance.
    let mean: f64 = samples
        .iter()
        .enumerate()
        .map(|(i, p)| {
            samples
                .iter()
                .enumerate()
                .filter(|(j, _)| *j != i)
                .map(|(_, q)| p.distance(*q))
                .fold(f32::INFINITY, f32::min) as f64
        })
        .sum::<f64>()
        / samples.len() as f64;
    assert!(
        (rep.r as f64 - mean).abs() < 1e-6 * mean,
        "{} vs {mean}",
        rep.r
    );
    assert_eq!(rep.roots, 300);
    assert_eq!(rep.traced + rep.dropped_short, 300);
    assert_eq!(rep.forward_stops.total(), 300);
    assert_eq!(rep.points, out.groom.point_count());
    assert_eq!(rep.volume_samples, 2000);
    assert!(rep.bake_spacing.unwrap() >= 0.5 * rep.r * 0.999);
    assert!((0.0..=1.0).contains(&rep.coverage));
    assert!(rep.coverage >= rep.coverage_forward);
    let widths = out.groom.widths();
    assert!(widths.iter().all(|&w| w == hair_trace::DEFAULT_WIDTH));
    let guides = out.groom.guides().iter().filter(|&&g| g).count();
    assert_eq!(guides, rep.guides);
    // Report and options survive a serde round trip.
    let json = serde_json::to_string(rep).unwrap();
    let back: hair_trace::TraceReport = serde_json::from_str(&json).unwrap();
    assert_eq!(&back, rep);
    let opts = TraceOptions::default().with_max_turn_deg(45.0);
    let back: TraceOptions = serde_json::from_str(&serde_json::to_string(&opts).unwrap()).unwrap();
    assert_eq!(back, opts);
    // Missing fields take their defaults.
    let partial: TraceOptions = serde_json::from_str(r#"{"strands": 7}"#).unwrap();
    assert_eq!(partial, TraceOptions::default().with_strands(7));
}

#[test]
fn farthest_guides_spread_over_the_scalp() {
    // A uniform field in a slab over a square scalp: every root grows one straight strand.
    let domain = FnDomain {
        hair: |p: Vec3| p.y > 0.0 && p.y < 0.03,
        bust: |p: Vec3| p.y < 0.0,
    };
    let samples = lattice(
        Vec3::new(-0.05, 0.0, -0.05),
        Vec3::new(0.05, 0.03, 0.05),
        0.005,
        |_| true,
    );
    let field = field_from(samples, |_| Vec3::Y);
    let scalp = square_scalp(Vec2::new(-0.05, -0.05), Vec2::new(0.05, 0.05), 0.0, 8);
    let covering = |guides: GuideSelection| {
        let opts = TraceOptions::default()
            .with_strands(2000)
            .with_gap_fill(false)
            .with_guide_every(100)
            .with_guides(guides);
        let out = trace(&field, &domain, &scalp, &opts).unwrap();
        let roots = out.groom.roots();
        let flags = out.groom.guides();
        let g: Vec<Vec3> = (0..roots.len())
            .filter(|&i| flags[i])
            .map(|i| roots[i])
            .collect();
        assert_eq!(out.report.guides, g.len());
        // The largest distance from a root to its nearest guide.
        let radius = roots
            .iter()
            .map(|r| {
                g.iter()
                    .map(|q| q.distance(*r))
                    .fold(f32::INFINITY, f32::min)
            })
            .fold(0.0f32, f32::max);
        (g.len(), radius)
    };
    let (n_far, r_far) = covering(GuideSelection::Farthest { count: 20 });
    let (n_every, r_every) = covering(GuideSelection::Every);
    assert_eq!(n_far, 20);
    assert_eq!(n_every, 20);
    // 20 evenly spread guides on a 10 cm square: spacing ≈ 2.2 cm, covering radius ≲ 2 cm;
    // a random 1 % subset leaves holes about twice as wide.
    assert!(r_far < 0.02, "farthest {r_far}");
    assert!(
        r_far < 0.75 * r_every,
        "farthest {r_far} vs every-100th {r_every}"
    );
}

#[test]
fn shallow_exits_slide_along_the_boundary_and_steep_ones_stop() {
    // Up the box, leaning 25° toward +X: every strand (roots at |x| ≤ 0.04) reaches the side
    // x = 0.05 before the top (0.3 · tan 25° = 0.14 > 0.09).
    let lean = 25f32.to_radians();
    let dir = Vec3::new(lean.sin(), lean.cos(), 0.0);
    let field = field_from(box_samples(), |_| dir);
    let scalp = square_scalp(Vec2::splat(-0.04), Vec2::splat(0.04), 0.0, 4);
    let sdf_domain = SdfDomain {
        hair: box_sdf,
        bust: |p: Vec3| p.y < 0.0,
    };
    let base = TraceOptions::default()
        .with_strands(100)
        .with_gap_fill(false)
        .with_max_length(0.5);
    // The paper's rule (and a domain without a distance): stop at the side wall.
    for (out, what) in [
        (
            trace(
                &field,
                &sdf_domain,
                &scalp,
                &base.clone().with_slide_deg(0.0),
            ),
            "slide off",
        ),
        (trace(&field, &box_domain(), &scalp, &base), "no distance"),
    ] {
        let out = out.unwrap();
        assert_eq!(out.report.forward_stops.left_hair, 100, "{what}");
        for s in out.groom.strands() {
            let tip = *s.points.last().unwrap();
            assert!(
                tip.x > 0.05 - 1e-3 && tip.y < 0.3 - 0.01,
                "{what}: tip {tip}"
            );
        }
    }
    // Sliding (25° < 30°): held half a sample spacing (r = 1 cm) under the wall by default,
    // on the wall itself with depth 0; up to the top face, where the field leaves steeply.
    let held = trace(&field, &sdf_domain, &scalp, &base).unwrap();
    let r = held.report.r;
    for s in held.groom.strands() {
        // Below the top face's band (near the top the level sets turn toward +Y).
        let max_x = s
            .points
            .iter()
            .filter(|p| p.y < 0.3 - r)
            .map(|p| p.x)
            .fold(f32::MIN, f32::max);
        assert!(
            max_x < 0.05 - 0.3 * r && max_x > 0.05 - 0.7 * r,
            "max x {max_x}"
        );
    }
    let out = trace(
        &field,
        &sdf_domain,
        &scalp,
        &base.clone().with_slide_depth_factor(0.0),
    )
    .unwrap();
    let step = out.report.step;
    for (out, what) in [(&held, "held"), (&out, "on the wall")] {
        assert_eq!(out.report.forward_stops.left_hair, 100, "{what}");
    }
    for s in out.groom.strands() {
        let max_x = s.points.iter().map(|p| p.x).fold(f32::MIN, f32::max);
        assert!(max_x > 0.05 - 1e-3, "on the wall: max x {max_x}");
        // At the top edge the plain step leaves through the side again: the tip is the last
        // slid point, within one step of the top.
        let tip = *s.points.last().unwrap();
        assert!((tip.y - 0.3).abs() <= step + 1e-5, "tip {tip}");
        assert!(
            s.points.iter().all(|p| box_sdf(*p) <= 1e-6),
            "a point left Ω"
        );
        let len = polyline_length(s.points);
        assert!((0.3..0.33).contains(&len), "length {len}");
    }
    // A steep exit (60° lean > 30°) still stops at the side wall.
    let steep = 60f32.to_radians();
    let dir = Vec3::new(steep.sin(), steep.cos(), 0.0);
    let field = field_from(box_samples(), |_| dir);
    let out = trace(&field, &sdf_domain, &scalp, &base).unwrap();
    for s in out.groom.strands() {
        let tip = *s.points.last().unwrap();
        assert!(tip.x > 0.05 - 1e-3 && tip.y < 0.2, "tip {tip}");
    }
    // Bad option.
    assert!(trace(&field, &sdf_domain, &scalp, &base.with_slide_deg(90.0)).is_err());
}
