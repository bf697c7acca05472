//! Modifier tests: length scale, fuzz, clump, curl, densify, guide selection.

use glam::{Vec2, Vec3};
use hair_groom::io::{self, Format};
use hair_groom::modifiers::*;
use hair_groom::{Groom, GroomBuilder, StrandAttributes};
use proptest::prelude::*;

/// Strands rooted on a 10 cm hemisphere, growing out then falling (+ a wiggle), `n` points each,
/// with root UVs and per-point widths.
fn head_groom(strands: usize, n: usize) -> Groom {
    let mut b = GroomBuilder::new();
    for i in 0..strands {
        let a = i as f32 * 2.399_963; // golden angle
        let h = 1.0 - (i as f32 + 0.5) / strands as f32; // height fraction on the hemisphere
        let r = (1.0 - h * h).sqrt();
        let dir = Vec3::new(r * a.cos(), h, r * a.sin());
        let root = dir * 0.1;
        let pts: Vec<Vec3> = (0..n)
            .map(|k| {
                let s = k as f32 / (n - 1) as f32;
                root + dir * 0.02 * s + Vec3::new(0.003 * (9.0 * s).sin(), -0.2 * s * s, 0.0)
            })
            .collect();
        let w: Vec<f32> = (0..n)
            .map(|k| 1e-4 * (1.0 - 0.5 * k as f32 / n as f32))
            .collect();
        b.push_strand_full(
            &pts,
            StrandAttributes::default()
                .with_width(1e-4)
                .with_root_uv(Some(Vec2::new(a.cos() * 0.5 + 0.5, h))),
            Some(&w),
            None,
        );
    }
    b.build().unwrap()
}

fn hair_bytes(g: &Groom) -> Vec<u8> {
    let mut out = Vec::new();
    io::write_groom_to(Format::Hair, g, &mut out).unwrap();
    out
}

fn roots_equal(a: &Groom, b: &Groom) {
    assert_eq!(a.strand_count(), b.strand_count());
    for i in 0..a.strand_count() {
        assert_eq!(a.root(i), b.root(i), "root {i} moved");
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    #[test]
    fn length_scale_multiplies_lengths_with_roots_fixed(factor in 0.05f32..3.0, strands in 1usize..20, n in 2usize..30) {
        let g = head_groom(strands, n);
        let h = scale_length(&g, &LengthScaleOptions::default().with_factor(factor)).unwrap();
        roots_equal(&g, &h);
        for (s, t) in g.strands().zip(h.strands()) {
            let want = s.length() * factor;
            prop_assert!((t.length() - want).abs() <= 1e-5 * want.max(1e-3), "{} vs {want}", t.length());
            // Trimmed strands follow the original polyline: every kept point is an original one.
            if factor < 1.0 {
                prop_assert_eq!(&t.points[..t.len() - 1], &s.points[..t.len() - 1]);
            }
            prop_assert_eq!(t.point_width.unwrap().len(), t.len());
        }
    }
}

#[test]
fn length_scale_half_halves_and_jitter_stays_in_range() {
    let g = head_groom(50, 16);
    let h = scale_length(&g, &LengthScaleOptions::default().with_factor(0.5)).unwrap();
    roots_equal(&g, &h);
    let ratio = h.total_length() / g.total_length();
    assert!((ratio - 0.5).abs() < 1e-6, "ratio {ratio}");
    let j = scale_length(
        &g,
        &LengthScaleOptions::default()
            .with_factor(0.5)
            .with_jitter(0.2)
            .with_seed(3),
    )
    .unwrap();
    let ratios: Vec<f32> = g
        .strands()
        .zip(j.strands())
        .map(|(a, b)| b.length() / a.length())
        .collect();
    assert!(
        ratios
            .iter()
            .all(|&r| (0.4 - 1e-5..=0.6 + 1e-5).contains(&r))
    );
    assert!(
        ratios.iter().any(|&r| (r - 0.5).abs() > 0.01),
        "jitter had no effect"
    );
    assert!(scale_length(&g, &LengthScaleOptions::default().with_factor(0.0)).is_err());
    assert!(scale_length(&g, &LengthScaleOptions::default().with_factor(f32::NAN)).is_err());
}

#[test]
fn fuzz_zero_is_identity_and_grows_toward_tip() {
    let g = head_groom(40, 30);
    let same = fuzz(&g, &FuzzOptions::default().with_amplitude(0.0).with_seed(9)).unwrap();
    assert_eq!(hair_bytes(&same), hair_bytes(&g));
    assert_eq!(same, g);
    let f = fuzz(
        &g,
        &FuzzOptions::default().with_amplitude(0.01).with_seed(9),
    )
    .unwrap();
    roots_equal(&g, &f);
    let (mut mid, mut tip) = (0.0f32, 0.0f32);
    for (a, b) in g.strands().zip(f.strands()) {
        mid += a.points[a.len() / 2].distance(b.points[b.len() / 2]);
        tip += a.tip().distance(b.tip());
        // Bounded by amplitude · √3 (noise in the unit cube, projected).
        for (p, q) in a.points.iter().zip(b.points) {
            assert!(p.distance(*q) <= 0.01 * 3f32.sqrt() + 1e-6);
        }
    }
    assert!(tip > 2.0 * mid, "tip {tip} vs mid {mid}");
    assert!(tip / 40.0 > 0.002, "mean tip displacement {}", tip / 40.0);
    // strand_fraction 0 moves nothing.
    let none = fuzz(&g, &FuzzOptions::default().with_strand_fraction(0.0)).unwrap();
    assert_eq!(none, g);
    assert!(fuzz(&g, &FuzzOptions::default().with_wavelength(0.0)).is_err());
}

#[test]
fn same_seed_same_bytes_different_seed_different_bytes() {
    let g = select_guides(
        &head_groom(60, 12),
        &GuideSelectionOptions::default().with_count(GuideCount::Count(6)),
    )
    .unwrap();
    type Run = Box<dyn Fn(&Groom, u64) -> Groom>;
    let runs: Vec<(&str, Run)> = vec![
        (
            "scale",
            Box::new(|g, s| {
                scale_length(
                    g,
                    &LengthScaleOptions::default()
                        .with_factor(0.7)
                        .with_jitter(0.3)
                        .with_seed(s),
                )
                .unwrap()
            }),
        ),
        (
            "fuzz",
            Box::new(|g, s| fuzz(g, &FuzzOptions::default().with_seed(s)).unwrap()),
        ),
        (
            "clump",
            Box::new(|g, s| {
                clump(g, &ClumpOptions::default().with_jitter(0.5).with_seed(s)).unwrap()
            }),
        ),
        (
            "curl",
            Box::new(|g, s| curl(g, &CurlOptions::default().with_seed(s)).unwrap()),
        ),
        (
            "densify",
            Box::new(|g, s| densify(g, &DensifyOptions::default().with_seed(s)).unwrap()),
        ),
        (
            "guides",
            Box::new(|g, s| {
                select_guides(
                    g,
                    &GuideSelectionOptions::default()
                        .with_count(GuideCount::Count(5))
                        .with_seed(s),
                )
                .unwrap()
            }),
        ),
    ];
    for (name, run) in &runs {
        let a = run(&g, 42);
        let b = run(&g, 42);
        let c = run(&g, 43);
        let (ba, bb, bc) = (hair_bytes(&a), hair_bytes(&b), hair_bytes(&c));
        assert_eq!(ba, bb, "{name}: same seed, different bytes");
        if *name == "guides" {
            assert_ne!(a.guides(), c.guides(), "{name}: seed has no effect");
        } else {
            assert_ne!(ba, bc, "{name}: seed has no effect");
        }
    }
}

#[test]
fn clump_pulls_tips_onto_guides() {
    let g = head_groom(30, 20);
    assert!(matches!(
        clump(&g, &ClumpOptions::default()),
        Err(ModifierError::NoGuides)
    ));
    let g = select_guides(
        &g,
        &GuideSelectionOptions::default().with_count(GuideCount::Count(3)),
    )
    .unwrap();
    let guide_tips: Vec<Vec3> = g
        .strands()
        .filter(|s| s.attributes.guide)
        .map(|s| s.tip())
        .collect();
    let full = clump(&g, &ClumpOptions::default().with_amount(1.0)).unwrap();
    roots_equal(&g, &full);
    for (a, b) in g.strands().zip(full.strands()) {
        if a.attributes.guide {
            assert_eq!(a.points, b.points, "guides must not move");
        } else {
            let d = guide_tips
                .iter()
                .map(|t| t.distance(b.tip()))
                .fold(f32::INFINITY, f32::min);
            assert!(d < 1e-5, "tip {} is {d} m from every guide tip", a.index);
        }
    }
    let zero = clump(&g, &ClumpOptions::default().with_amount(0.0)).unwrap();
    assert_eq!(zero, g);
    // A zero radius clumps nothing but the guides' own roots.
    let none = clump(
        &g,
        &ClumpOptions::default()
            .with_amount(1.0)
            .with_radius(Some(0.0)),
    )
    .unwrap();
    assert_eq!(none, g);
}

#[test]
fn curl_makes_a_helix_of_the_given_radius() {
    // A straight 0.2 m strand down −Y, 201 points.
    let pts: Vec<Vec3> = (0..201)
        .map(|k| Vec3::new(0.0, -0.001 * k as f32, 0.0))
        .collect();
    let g = Groom::from_polylines([pts.clone()]).unwrap();
    let c = curl(
        &g,
        &CurlOptions::default()
            .with_radius(0.005)
            .with_frequency(50.0)
            .with_ramp(0.02),
    )
    .unwrap();
    let p = c.strand(0).unwrap().points;
    assert_eq!(p[0], pts[0]);
    for k in 0..201 {
        let s = 0.001 * k as f32;
        let r = Vec2::new(p[k].x, p[k].z).length();
        let want = 0.005 * (s / 0.02).min(1.0);
        assert!((r - want).abs() < 1e-5, "k {k}: r {r} want {want}");
        assert!(
            (p[k].y - pts[k].y).abs() < 1e-6,
            "a straight strand curls in its normal plane"
        );
    }
    // 50 turns/m over 0.2 m = 10 turns: the angle advances 2π·50·0.001 per point.
    let angle = |q: Vec3| q.z.atan2(q.x);
    let d = (angle(p[101]) - angle(p[100])).rem_euclid(std::f32::consts::TAU);
    assert!(
        (d - std::f32::consts::TAU * 0.05).abs() < 1e-3,
        "step angle {d}"
    );
    assert_eq!(
        curl(&g, &CurlOptions::default().with_radius(0.0)).unwrap(),
        g
    );
}

#[test]
fn densify_interpolates_children_from_guides() {
    let g = head_groom(40, 10);
    let g = select_guides(
        &g,
        &GuideSelectionOptions::default().with_count(GuideCount::Count(8)),
    )
    .unwrap();
    let d = densify(&g, &DensifyOptions::default().with_children_per_source(5)).unwrap();
    assert_eq!(d.strand_count(), 40 + 8 * 5);
    assert_eq!(&d.guides()[..40], g.guides());
    assert!(d.guides()[40..].iter().all(|&x| !x));
    assert!(d.root_uvs().is_some() && d.point_widths().is_some());
    let children = densify(
        &g,
        &DensifyOptions::default().with_output(DensifyOutput::ChildrenOnly),
    )
    .unwrap();
    assert_eq!(children.strand_count(), 8 * 4);
    // Child roots are convex combinations of neighbouring roots: inside the 0.1 m sphere, and
    // with only 8 guides on the hemisphere (≈ 6 cm apart) at most a few cm below its surface.
    for r in children.roots() {
        assert!(
            r.length() <= 0.1 + 1e-6 && r.length() > 0.06,
            "child root {r}"
        );
    }
    // Children of identical (translated) guides are those guides translated to the child root.
    let shape: Vec<Vec3> = (0..6)
        .map(|k| Vec3::new(0.01 * k as f32, -0.05 * k as f32, 0.0))
        .collect();
    let mut b = GroomBuilder::new();
    for x in [0.0f32, 0.01, 0.02] {
        let pts: Vec<Vec3> = shape.iter().map(|p| *p + Vec3::X * x).collect();
        b.push_strand(&pts, StrandAttributes::default().with_guide(true));
    }
    let guides = b.build().unwrap();
    let kids = interpolate_children(
        &guides,
        &[Vec3::new(0.005, 0.0, 0.001)],
        None,
        &InterpolateOptions::default(),
    )
    .unwrap();
    let k0 = kids.strand(0).unwrap();
    for (q, p) in k0.points.iter().zip(&shape) {
        assert!((*q - (*p + Vec3::new(0.005, 0.0, 0.001))).length() < 1e-6);
    }
    assert!(matches!(
        densify(&head_groom(3, 3), &DensifyOptions::default()),
        Err(ModifierError::NoGuides)
    ));
    let all = densify(
        &head_groom(3, 3),
        &DensifyOptions::default().with_sources(DensifySources::AllStrands),
    )
    .unwrap();
    assert_eq!(all.strand_count(), 3 + 12);
}

#[test]
fn farthest_point_guides_are_spread_out() {
    // A 10 × 10 grid of roots; 4 guides by FPS must include far-apart points.
    let pts: Vec<Vec3> = (0..100)
        .map(|i| Vec3::new((i % 10) as f32, 0.0, (i / 10) as f32))
        .collect();
    let picked = farthest_point_sample(&pts, 4, 1);
    assert_eq!(picked.len(), 4);
    let mut min_d = f32::INFINITY;
    for a in 0..4 {
        for b in a + 1..4 {
            min_d = min_d.min(pts[picked[a]].distance(pts[picked[b]]));
        }
    }
    assert!(min_d >= 5.0, "min pairwise distance {min_d}");
    assert_eq!(farthest_point_sample(&pts, 1000, 1).len(), 100);
    let g = select_guides(&head_groom(100, 3), &GuideSelectionOptions::default()).unwrap();
    assert_eq!(g.guides().iter().filter(|&&x| x).count(), 2);
}

/// A straight strand down −Y from the origin: `n` points over `len` metres.
fn straight(n: usize, len: f32) -> Vec<Vec3> {
    (0..n)
        .map(|k| Vec3::new(0.0, -len * k as f32 / (n - 1) as f32, 0.0))
        .collect()
}

#[test]
fn curl_layer_makes_the_helix_the_field_says() {
    let g = Groom::from_polylines([straight(101, 0.2)]).unwrap();
    let (period, amp) = (0.016f32, 0.004f32);
    let mut o = CurlLayerOptions::default();
    o.period_jitter = 0.0;
    o.amplitude_jitter = 0.0;
    o.ramp_m = 0.0;
    let field = |_: Vec3| LocalCurl {
        period_m: period,
        amplitude_m: amp,
        handedness: 1.0,
    };
    let (c, report) = curl_layer(&g, field, |_| true, &o).unwrap();
    assert_eq!(report.curled_strands, 1);
    let p = c.strand(0).unwrap().points;
    assert_eq!(p[0], Vec3::ZERO, "the root does not move");
    // Each 2 mm segment split so that a step is at most 16 mm / 12: in two, 201 points.
    assert_eq!(p.len(), 201);
    for q in &p[1..] {
        let r = Vec2::new(q.x, q.z).length();
        assert!((r - amp).abs() < 1e-5, "radius {r}");
    }
    // Right-handed about the strand's direction −Y: the angle around −Y grows with arc length,
    // 2π per period.
    let angle = |q: Vec3| (-q.x).atan2(q.z);
    let d = (angle(p[2]) - angle(p[1])).rem_euclid(std::f32::consts::TAU);
    let step = std::f32::consts::TAU * 0.001 / period;
    assert!((d - step).abs() < 1e-3 || (std::f32::consts::TAU - d - step).abs() < 1e-3);
    let turn = |k: usize| {
        let (a, b) = (p[k], p[k + 1]);
        Vec3::new(0.0, -1.0, 0.0).dot(Vec3::new(a.x, 0.0, a.z).cross(Vec3::new(b.x, 0.0, b.z)))
    };
    let left = {
        let f = |_: Vec3| LocalCurl {
            period_m: period,
            amplitude_m: amp,
            handedness: -1.0,
        };
        curl_layer(&g, f, |_| true, &o).unwrap().0
    };
    let lp = left.strand(0).unwrap().points;
    let lturn = {
        let (a, b) = (lp[10], lp[11]);
        Vec3::new(0.0, -1.0, 0.0).dot(Vec3::new(a.x, 0.0, a.z).cross(Vec3::new(b.x, 0.0, b.z)))
    };
    assert!(
        turn(10) > 0.0 && lturn < 0.0,
        "handedness {} {lturn}",
        turn(10)
    );
    // Length: √(1 + (2πA/P)²) times the macro length.
    let want = 0.2 * (1.0 + (std::f32::consts::TAU * amp / period).powi(2)).sqrt();
    let l = report.length_m[1] as f32;
    assert!((l / want - 1.0).abs() < 0.01, "length {l} want {want}");
    // No curl where the field has none: the groom is unchanged.
    let none = |_: Vec3| LocalCurl::default();
    assert_eq!(curl_layer(&g, none, |_| true, &o).unwrap().0, g);
    // Bad options name the option.
    o.samples_per_turn = 1.0;
    let e = curl_layer(&g, field, |_| true, &o).unwrap_err();
    assert!(e.to_string().contains("samples_per_turn"), "{e}");
}

/// Distance from `q` to the polyline `p`.
fn polyline_distance(p: &[Vec3], q: Vec3) -> f32 {
    p.windows(2)
        .map(|w| {
            let (a, b) = (w[0], w[1]);
            let ab = b - a;
            let t = if ab.length_squared() > 0.0 {
                ((q - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0)
            } else {
                0.0
            };
            q.distance(a + ab * t)
        })
        .fold(f32::INFINITY, f32::min)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    /// Every curled point is allowed by `keep` (here: outside a ball, inside a slab) or lies on
    /// its macro strand; roots never move; no point is farther from its macro strand than the
    /// largest radius; the same seed gives the same groom; a curled strand is not shorter than
    /// its macro strand.
    #[test]
    fn curl_layer_stays_allowed(
        period in 0.006f32..0.04,
        amp in 0.0005f32..0.008,
        half in 0.01f32..0.1,
        hand in prop::bool::ANY,
        seed in 0u64..1000,
    ) {
        let g = head_groom(12, 30);
        let field = move |_: Vec3| LocalCurl {
            period_m: period,
            amplitude_m: amp,
            handedness: if hand { 1.0 } else { -1.0 },
        };
        let keep = move |q: Vec3| q.length() > 0.098 && q.z.abs() < half;
        let o = CurlLayerOptions::default().with_seed(seed);
        let (c, report) = curl_layer(&g, field, keep, &o).unwrap();
        let (c2, _) = curl_layer(&g, field, keep, &o).unwrap();
        prop_assert_eq!(&c, &c2);
        prop_assert_eq!(c.strand_count(), g.strand_count());
        let rmax = amp * (1.0 + o.amplitude_jitter) + 1e-6;
        for (a, b) in g.strands().zip(c.strands()) {
            prop_assert_eq!(a.points[0], b.points[0]);
            for q in &b.points[1..] {
                let d = polyline_distance(a.points, *q);
                prop_assert!(d <= rmax, "point {} is {} m from its macro strand", q, d);
                prop_assert!(keep(*q) || d < 1e-6, "point {} is neither allowed nor on the macro strand", q);
            }
        }
        prop_assert!(report.length_m[1] >= report.length_m[0] * 0.999);
    }
}
