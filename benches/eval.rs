//! hair-eval: 3D precision/recall/F1 at the three default thresholds, 50k strands × 100
//! points against a jittered copy of the same size (5M points each), and a 5k-strand size.

use criterion::{Criterion, criterion_group, criterion_main};
use hair_eval::{OrientedPoints, default_thresholds, precision_recall_f1_points};
use hair_groom::{Groom, GroomParts};
use hair_render::procedural::strands_on_head;

fn groom(n: usize, seed: u64) -> Groom {
    let (p, o) = strands_on_head(n, 100, seed);
    Groom::new(GroomParts::from_points(p, o)).expect("procedural groom is valid")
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
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
