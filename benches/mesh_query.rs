//! Benchmarks of `hair_mesh::query`: building a `MeshQuery`, 100k inside tests (fast winding
//! number) and 100k closest points near the surface, on procedural bumpy ellipsoids of 327k and
//! 1.31M faces (head-sized: semi-axes 8 × 11 × 10 cm).

#![allow(missing_docs)] // criterion_group! generates an undocumented `pub fn benches`.

use criterion::{Criterion, criterion_group, criterion_main};
use glam::Vec3;
use hair_mesh::TriMesh;
use hair_mesh::primitives::icosphere;
use hair_mesh::query::MeshQuery;
use rand::{RngExt, SeedableRng};
use std::hint::black_box;

/// A bumpy head-sized ellipsoid with `20·4^s` faces.
fn bumpy(s: u32) -> TriMesh {
    let mut m = icosphere(1.0, s);
    m.transform(
        |p| {
            let d = p.normalize();
            let bump =
                1.0 + 0.05 * (7.0 * d.x).sin() * (5.0 * d.y).cos() + 0.03 * (11.0 * d.z).sin();
            d * Vec3::new(0.08, 0.11, 0.10) * bump
        },
        None,
    );
    m
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("mesh_query");
    group.sample_size(10);
    for s in [7u32, 8] {
        let mesh = bumpy(s);
        let label = format!("{}k_faces", mesh.face_count() / 1000);
        let (lo, hi) = mesh.bounding_box();
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(1);
        let points: Vec<Vec3> = (0..100_000)
            .map(|_| lo + (hi - lo) * Vec3::new(rng.random(), rng.random(), rng.random()))
            .collect();
        // 100k points about 2 mm off the surface (where SDF bands and projections query).
        let step = (mesh.vertex_count() / 100_000).max(1);
        let near: Vec<Vec3> = mesh
            .positions()
            .iter()
            .step_by(step)
            .take(100_000)
            .map(|p| *p * 1.02)
            .collect();
        group.bench_function(format!("build/{label}"), |b| {
            b.iter(|| MeshQuery::new(black_box(&mesh)))
        });
        let q = MeshQuery::new(&mesh);
        group.bench_function(format!("inside_100k/{label}"), |b| {
            b.iter(|| q.are_inside(black_box(&points)))
        });
        group.bench_function(format!("closest_near_100k/{label}"), |b| {
            b.iter(|| q.closest_points(black_box(&near)))
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
