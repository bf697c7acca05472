//! Property tests over random fields and seeds: roots on the scalp, no point in the bust, points
//! in Ω, lengths bounded, report counts consistent.

use crate::common;
use common::*;
use glam::Vec3;
use hair_groom::StrandOrigin;
use hair_trace::{FnDomain, Interpolation, TraceOptions, trace};
use proptest::prelude::*;

const BUST: f32 = 0.09;
const OUTER: f32 = 0.14;
const FLOOR: f32 = -0.03;

fn in_hair(p: Vec3) -> bool {
    let d = p.length();
    (BUST..=OUTER).contains(&d) && p.y >= FLOOR
}

fn in_bust(p: Vec3) -> bool {
    p.length() < BUST
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 12, ..ProptestConfig::default() })]

    #[test]
    fn strands_respect_scalp_bust_and_hair(
        a in -1.0f32..1.0,
        b in -1.0f32..1.0,
        c in -1.0f32..1.0,
        axis in prop::array::uniform3(-1.0f32..1.0),
        sample_seed in 0u64..1000,
        seed in 0u64..1000,
        direct in any::<bool>(),
    ) {
        let w = Vec3::from(axis).try_normalize().unwrap_or(Vec3::Y);
        let o = move |p: Vec3| {
            let n = p.normalize();
            let v = a * n + b * -Vec3::Y + c * w.cross(p) * 20.0 + 0.05 * n;
            v.try_normalize().unwrap_or(n)
        };
        let samples = random_points(
            Vec3::new(-OUTER, FLOOR, -OUTER),
            Vec3::splat(OUTER),
            1500,
            sample_seed,
            in_hair,
        );
        let field = field_from(samples, o);
        let scalp = cap_scalp(BUST, 1.1, 8, 24);
        let domain = FnDomain { hair: in_hair, bust: in_bust };
        let interpolation = if direct { Interpolation::Direct } else { Interpolation::Baked };
        let opts = TraceOptions::default()
            .with_strands(40)
            .with_seed(seed)
            .with_max_length(0.3)
            .with_interpolation(interpolation);
        let out = trace(&field, &domain, &scalp, &opts).unwrap();
        let rep = &out.report;
        prop_assert_eq!(rep.traced + rep.dropped_short, 40);
        prop_assert_eq!(rep.forward_stops.total(), 40);
        prop_assert_eq!(rep.gap_seeds, rep.gap_filled + rep.gap_dropped + rep.gap_skipped);
        prop_assert_eq!(out.groom.strand_count(), rep.traced + rep.gap_filled);
        let grace = opts.root_grace_factor * rep.r;
        for (i, s) in out.groom.strands().enumerate() {
            let (_, d) = scalp.closest_point(s.points[0]);
            prop_assert!(d < 1e-6, "root {:?} is {} m off the scalp", s.points[0], d);
            prop_assert!(polyline_length(s.points) <= 0.3 + 1e-4);
            let gap = out.groom.origins()[i] == StrandOrigin::GapFilled;
            let mut arc = 0.0;
            for (k, p) in s.points.iter().enumerate().skip(1) {
                arc += p.distance(s.points[k - 1]);
                prop_assert!(!in_bust(*p), "strand {} point {} {:?} in the bust", i, k, p);
                if gap || arc >= grace {
                    prop_assert!(in_hair(*p), "strand {} point {} {:?} outside Ω", i, k, p);
                }
            }
        }
    }
}
