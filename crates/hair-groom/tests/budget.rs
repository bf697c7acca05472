//! Point budgets ([`hair_groom::budget`]): the simplified strand stays within the tolerance of the
//! traced one (symmetric Hausdorff distance, polyline to polyline), keeps its root, tip and
//! per-point attributes, respects the floor and the cap, and is idempotent and deterministic.
//! Also the strand attributes written with it: width taper and spherical root UVs.

use glam::{DVec3, Vec2, Vec3};
use hair_groom::budget::{PointBudget, apply_budget, simplify_polyline};
use hair_groom::{Groom, GroomBuilder, StrandAttributes};
use proptest::prelude::*;

/// Distance from `p` to the segment `[a, b]`.
fn point_segment(p: DVec3, a: DVec3, b: DVec3) -> f64 {
    let ab = b - a;
    let l2 = ab.length_squared();
    let t = if l2 > 0.0 {
        ((p - a).dot(ab) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    p.distance(a + ab * t)
}

/// Distance from `p` to the polyline `line`.
fn point_polyline(p: DVec3, line: &[Vec3]) -> f64 {
    line.windows(2)
        .map(|w| point_segment(p, w[0].as_dvec3(), w[1].as_dvec3()))
        .fold(f64::INFINITY, f64::min)
}

/// Directed Hausdorff distance from polyline `a` to polyline `b`, with every segment of `a`
/// sampled at `samples + 1` points (the distance to `b` is 1-Lipschitz along `a`, so the true
/// value exceeds this by at most half the sample spacing).
fn directed_hausdorff(a: &[Vec3], b: &[Vec3], samples: usize) -> f64 {
    let mut worst = 0.0f64;
    for w in a.windows(2) {
        let (p, q) = (w[0].as_dvec3(), w[1].as_dvec3());
        for k in 0..=samples {
            let t = k as f64 / samples as f64;
            worst = worst.max(point_polyline(p.lerp(q, t), b));
        }
    }
    worst
}

fn hausdorff(a: &[Vec3], b: &[Vec3]) -> f64 {
    directed_hausdorff(a, b, 24).max(directed_hausdorff(b, a, 24))
}

/// A random-walk strand: `n` points, steps of 0.5–2 mm, a heading that turns by up to `turn`
/// radians per step (smooth to kinked).
fn strand(n: usize, seed: u64, turn: f32) -> Vec<Vec3> {
    let mut state = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    let mut next = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 33) as f32) / (u32::MAX >> 1) as f32 * 2.0 - 1.0
    };
    let mut p = Vec3::new(0.0, 1.6, 0.1);
    let mut dir = Vec3::new(0.0, -1.0, 0.2).normalize();
    let mut pts = Vec::with_capacity(n);
    for _ in 0..n {
        pts.push(p);
        let kick = Vec3::new(next(), next(), next()) * turn;
        dir = (dir + kick).normalize_or(Vec3::Y);
        p += dir * (1.25e-3 + 0.75e-3 * next());
    }
    pts
}

/// A groom of random strands; per-point widths and colours encode the point's global index, so a
/// test can tell which original point a written point came from.
fn groom(strands: &[(usize, u64, f32)]) -> Groom {
    let mut b = GroomBuilder::new();
    let mut index = 0usize;
    for (i, &(n, seed, turn)) in strands.iter().enumerate() {
        let pts = strand(n, seed, turn);
        let widths: Vec<f32> = (0..n).map(|k| (index + k) as f32 * 1e-7).collect();
        let colors: Vec<Vec3> = (0..n)
            .map(|k| Vec3::new((index + k) as f32, 0.5, 0.25))
            .collect();
        index += n;
        let attrs = StrandAttributes::default()
            .with_guide(i % 3 == 0)
            .with_root_uv(Some(Vec2::new(i as f32 * 0.01, 0.5)));
        b.push_strand_full(&pts, attrs, Some(&widths), Some(&colors));
    }
    b.build().unwrap()
}

fn strands_strategy() -> impl Strategy<Value = Vec<(usize, u64, f32)>> {
    prop::collection::vec((2usize..70, any::<u64>(), 0.0f32..0.6), 1..6)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn tolerance_budget_bounds_hausdorff_and_keeps_ends_and_attributes(
        strands in strands_strategy(),
        tolerance_m in 1e-5f32..1.5e-3,
        min_points in 2usize..8,
        extra in 0usize..80,
    ) {
        let g = groom(&strands);
        let max_points = min_points + extra;
        let budget = PointBudget::Tolerance { tolerance_m, min_points, max_points };
        let (out, report) = apply_budget(&g, &budget).unwrap();
        prop_assert_eq!(out.strand_count(), g.strand_count());
        prop_assert_eq!(report.points_after, out.point_count());
        let all_colors = g.point_colors().unwrap();
        let mut at_cap = 0;
        for (s, o) in g.strands().zip(out.strands()) {
            // Root and tip exactly; strand attributes unchanged.
            prop_assert_eq!(o.root(), s.root());
            prop_assert_eq!(o.tip(), s.tip());
            prop_assert_eq!(o.attributes, s.attributes);
            // Floor and cap.
            prop_assert!(o.len() >= min_points.min(s.len()), "{} < floor", o.len());
            prop_assert!(o.len() <= max_points.max(2), "{} > cap", o.len());
            // Kept points keep their own width and colour.
            for k in 0..o.len() {
                let c = o.point_color.unwrap()[k];
                let j = c.x as usize;
                prop_assert_eq!(o.points[k], g.points()[j]);
                prop_assert_eq!(c, all_colors[j]);
                prop_assert_eq!(o.point_width.unwrap()[k], g.point_widths().unwrap()[j]);
            }
            let h = hausdorff(s.points, o.points);
            let capped = o.len() == max_points && h > f64::from(tolerance_m);
            at_cap += usize::from(capped);
            if !capped {
                prop_assert!(
                    h <= f64::from(tolerance_m) + 1e-7,
                    "Hausdorff {h} > tolerance {tolerance_m} ({} of {} points)", o.len(), s.len()
                );
            }
        }
        prop_assert!(at_cap <= report.strands_at_cap);
        if report.strands_at_cap == 0 {
            prop_assert!(report.max_deviation_m <= tolerance_m);
        }
        // Idempotent: simplifying again changes nothing.
        let (again, _) = apply_budget(&out, &budget).unwrap();
        prop_assert_eq!(&again, &out);
    }

    #[test]
    fn count_budget_gives_exact_counts_and_keeps_ends(
        strands in strands_strategy(),
        points in 2usize..70,
    ) {
        let g = groom(&strands);
        let (out, _) = apply_budget(&g, &PointBudget::Count { points }).unwrap();
        for (s, o) in g.strands().zip(out.strands()) {
            prop_assert_eq!(o.len(), points);
            prop_assert_eq!(o.root(), s.root());
            prop_assert_eq!(o.tip(), s.tip());
            // Every resampled point lies on the traced polyline.
            for p in o.points {
                prop_assert!(point_polyline(p.as_dvec3(), s.points) < 1e-6);
            }
            // Interpolated widths stay between their strand's extremes.
            let w = s.point_width.unwrap();
            let (lo, hi) = (w[0].min(w[w.len() - 1]), w[0].max(w[w.len() - 1]));
            prop_assert!(o.point_width.unwrap().iter().all(|&x| x >= lo - 1e-9 && x <= hi + 1e-9));
        }
    }
}

#[test]
fn budget_is_deterministic_at_any_thread_count() {
    let g = groom(&(0..64).map(|i| (150, i as u64, 0.3)).collect::<Vec<_>>());
    let budget = PointBudget::tolerance(1e-4);
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| apply_budget(&g, &budget).unwrap());
    let many = rayon::ThreadPoolBuilder::new()
        .num_threads(4)
        .build()
        .unwrap()
        .install(|| apply_budget(&g, &budget).unwrap());
    assert_eq!(one, many);
}

#[test]
fn an_arc_needs_the_points_its_sagitta_asks_for() {
    // Quarter circle of radius 10 cm, 1000 points: a chord of angle θ deviates R(1 − cos θ/2),
    // so 0.1 mm allows θ ≤ 0.0894 rad: at least 18 segments. RDP on an arc halves angles, so it
    // keeps at most twice that.
    let r = 0.1f32;
    let pts: Vec<Vec3> = (0..1000)
        .map(|k| {
            let a = std::f32::consts::FRAC_PI_2 * k as f32 / 999.0;
            Vec3::new(r * a.cos(), r * a.sin(), 0.0)
        })
        .collect();
    let s = simplify_polyline(&pts, 1e-4, 4, 256);
    let kept = s.indices.len();
    assert!((19..=40).contains(&kept), "{kept} points kept");
    assert!(s.deviation_m <= 1e-4);
    // A straight strand keeps only the floor.
    let line: Vec<Vec3> = (0..300)
        .map(|k| Vec3::new(0.0, -1e-3 * k as f32, 0.0))
        .collect();
    assert_eq!(simplify_polyline(&line, 1e-4, 4, 256).indices.len(), 4);
    // The cap wins over the tolerance, and is reported.
    let g = Groom::from_polylines([pts]).unwrap();
    let (out, report) = apply_budget(
        &g,
        &PointBudget::Tolerance {
            tolerance_m: 1e-4,
            min_points: 4,
            max_points: 8,
        },
    )
    .unwrap();
    assert_eq!(out.point_count(), 8);
    assert_eq!(report.strands_at_cap, 1);
    assert!(report.max_deviation_m > 1e-4);
}

#[test]
fn bad_budgets_name_the_parameter() {
    let g = groom(&[(10, 1, 0.2)]);
    for (budget, name) in [
        (PointBudget::Count { points: 1 }, "points_per_strand"),
        (PointBudget::tolerance(-1.0), "tolerance_m"),
        (PointBudget::tolerance(f32::NAN), "tolerance_m"),
        (
            PointBudget::Tolerance {
                tolerance_m: 1e-4,
                min_points: 1,
                max_points: 8,
            },
            "min_points",
        ),
        (
            PointBudget::Tolerance {
                tolerance_m: 1e-4,
                min_points: 8,
                max_points: 4,
            },
            "max_points",
        ),
    ] {
        let e = apply_budget(&g, &budget).unwrap_err().to_string();
        assert!(e.contains(name), "{e}");
    }
}

#[test]
fn taper_runs_root_to_tip_in_arc_length() {
    let pts: Vec<Vec3> = [0.0, 1.0, 3.0, 4.0]
        .iter()
        .map(|&y| Vec3::new(0.0, -y * 0.01, 0.0))
        .collect();
    let g = Groom::from_polylines([pts]).unwrap();
    let t = g.with_width_taper(80e-6, 20e-6).unwrap();
    let w = t.point_widths().unwrap();
    let expected = [80e-6, 65e-6, 35e-6, 20e-6];
    for (a, b) in w.iter().zip(expected) {
        assert!((a - b).abs() < 1e-10, "{w:?}");
    }
    assert_eq!(t.widths(), &[80e-6]);
    assert!(g.with_width_taper(-1.0, 0.0).is_err());
}

#[test]
fn spherical_root_uvs_put_the_face_at_half_and_the_crown_on_top() {
    let c = Vec3::new(0.0, 1.6, 0.0);
    let roots = [
        (Vec3::new(0.0, 0.0, 0.1), Vec2::new(0.5, 0.5)), // face (+Z), equator
        (Vec3::new(0.0, 0.1, 0.0), Vec2::new(0.5, 1.0)), // crown
        (Vec3::new(0.1, 0.0, 0.0), Vec2::new(0.75, 0.5)), // +X side
        (Vec3::new(-0.1, 0.0, 0.0), Vec2::new(0.25, 0.5)),
    ];
    let g = Groom::from_polylines(roots.iter().map(|(d, _)| vec![c + *d, c + *d * 1.5])).unwrap();
    let uv = g.with_spherical_root_uvs(c).unwrap();
    for (got, (_, want)) in uv.root_uvs().unwrap().iter().zip(roots) {
        assert!((*got - want).length() < 1e-6, "{got} vs {want}");
    }
}

/// The default budget has room for curled hair: a 20 cm coil (8 mm period, 4 mm radius) and a
/// 30 cm curl (18 mm, 6 mm), the longest of hair-synth's coily and curly styles, sampled every
/// 0.2 mm, are written within the tolerance, below the cap.
#[test]
fn the_default_cap_holds_curled_strands_within_the_tolerance() {
    let helix = |length: f32, period: f32, radius: f32| -> Vec<Vec3> {
        (0..(length / 2e-4) as usize)
            .map(|i| {
                let s = i as f32 * 2e-4;
                let t = std::f32::consts::TAU * s / period;
                Vec3::new(radius * t.cos(), -s, radius * t.sin())
            })
            .collect()
    };
    let mut b = GroomBuilder::new();
    for (length, period, radius) in [(0.2, 0.008, 0.004), (0.3, 0.018, 0.006)] {
        let pts = helix(length, period, radius);
        b.push_strand_full(&pts, StrandAttributes::default(), None, None);
    }
    let g = b.build().unwrap();
    let budget = PointBudget::default();
    let (out, report) = apply_budget(&g, &budget).unwrap();
    assert_eq!(report.strands_at_cap, 0, "{report:?}");
    let PointBudget::Tolerance {
        tolerance_m,
        max_points,
        ..
    } = budget
    else {
        unreachable!("the default budget is the tolerance mode")
    };
    assert!(report.max_deviation_m <= tolerance_m * 1.001, "{report:?}");
    let counts: Vec<usize> = out.offsets().windows(2).map(|w| w[1] - w[0]).collect();
    assert!(counts.iter().all(|&n| n < max_points), "{counts:?}");
    // The coil needs more than a cap of 256 points would give it.
    assert!(counts[0] > 256, "{counts:?}");
}
