//! hair-eval: 3D precision/recall/F1 at the three default thresholds, 50k strands × 100
//! points against a jittered copy of the same size (5M points each), and a 5k-strand size;
//! plus a dense case like a bun's tie: 20k reference strands all crossing a 3 cm ball in a 30°
//! cone of directions, against 50k candidate strands crossing the same ball in every direction
//! (most candidate points there have no match, the worst case of the matching search).

use criterion::{Criterion, criterion_group, criterion_main};
use glam::Vec3;
use hair_eval::{OrientedPoints, default_thresholds, precision_recall_f1_points};
use hair_groom::{Groom, GroomParts};
use hair_render::procedural::{strands_on_head, unit_hash};

fn groom(n: usize, seed: u64) -> Groom {
    let (p, o) = strands_on_head(n, 100, seed);
    Groom::new(GroomParts::from_points(p, o)).expect("procedural groom is valid")
}

/// `n` straight strands of 60 points 1 mm apart, each centred on a point of the 3 cm ball at
/// the origin, with a direction within `cone_deg` of +X (180: any direction).
fn ball_groom(n: usize, cone_deg: f32, seed: u64) -> Groom {
    let h = |i: usize, k: u64| unit_hash(seed, 8 * i as u64 + k);
    let cos_max = cone_deg.to_radians().cos();
    let mut points = Vec::with_capacity(n * 60);
    let mut offsets = Vec::with_capacity(n + 1);
    offsets.push(0usize);
    for i in 0..n {
        // Direction: uniform in the cone around +X.
        let c = 1.0 - h(i, 0) * (1.0 - cos_max);
        let s = (1.0 - c * c).max(0.0).sqrt();
        let phi = std::f32::consts::TAU * h(i, 1);
        let d = Vec3::new(c, s * phi.cos(), s * phi.sin());
        // Centre: uniform in the ball of radius 1.5 cm (rejection sampling).
        let centre = (0u64..)
            .map(|k| {
                let u = |j: u64| unit_hash(seed.wrapping_add(k + 1), 3 * i as u64 + j);
                Vec3::new(u(0), u(1), u(2)) * 2.0 - Vec3::ONE
            })
            .find(|q| q.length_squared() <= 1.0)
            .expect("a point of the cube lands in the ball")
            * 0.015;
        for k in 0..60 {
            points.push(centre + d * ((k as f32 - 29.5) * 1e-3));
        }
        offsets.push(points.len());
    }
    Groom::new(GroomParts::from_points(points, offsets)).expect("straight strands are valid")
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("eval_f1");
    g.sample_size(10);
    for n in [5_000usize, 50_000] {
        let a = OrientedPoints::from_groom_points(&groom(n, 1)).expect("non-empty");
        let b = OrientedPoints::from_groom_points(&groom(n, 2)).expect("non-empty");
        let th = default_thresholds();
        g.bench_function(format!("{n}x100"), |bch| {
            bch.iter(|| precision_recall_f1_points(&a, &b, &th).expect("valid thresholds"))
        });
    }
    let reference =
        OrientedPoints::from_groom_points(&ball_groom(20_000, 30.0, 3)).expect("non-empty");
    let candidate =
        OrientedPoints::from_groom_points(&ball_groom(50_000, 180.0, 4)).expect("non-empty");
    let th = default_thresholds();
    g.bench_function("dense_ball_50k_vs_20k", |bch| {
        bch.iter(|| {
            precision_recall_f1_points(&candidate, &reference, &th).expect("valid thresholds")
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
