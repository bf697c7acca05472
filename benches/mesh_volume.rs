//! Benchmarks of `hair_mesh::volume` and `hair_mesh::sampling`: the boolean `A \ B` at 2 mm
//! voxels (query builds, both SDFs and the surface extraction included) with `A` a bumpy
//! head-sized ellipsoid of 327k / 1.31M faces and `B` a 20k-face sphere cutting its top, and
//! Poisson-disk sampling of 10k / 100k samples inside `A`'s 2 mm SDF.

#![allow(missing_docs)] // criterion_group! generates an undocumented `pub fn benches`.

use criterion::{Criterion, criterion_group, criterion_main};
use glam::Vec3;
use hair_mesh::TriMesh;
use hair_mesh::primitives::icosphere;
use hair_mesh::query::MeshQuery;
use hair_mesh::sampling::{self, PoissonOptions};
use hair_mesh::volume::{self, BooleanOptions, SdfOptions};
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
    let mut group = c.benchmark_group("mesh_volume");
    group.sample_size(10);
    let mut cutter = icosphere(0.06, 5);
    cutter.transform(|p| p + Vec3::new(0.0, 0.09, 0.0), None);
    for s in [7u32, 8] {
        let mesh = bumpy(s);
        let label = format!("{}k_faces", mesh.face_count() / 1000);
        group.bench_function(format!("difference_2mm/{label}"), |b| {
            b.iter(|| {
                volume::difference(
                    black_box(&mesh),
                    black_box(&cutter),
                    0.002,
                    &BooleanOptions::default(),
                )
                .unwrap()
            })
        });
    }
    let q = MeshQuery::new(&bumpy(7));
    let sdf = volume::sdf_grid(&q, 0.002, &SdfOptions::default()).unwrap();
    let vol = sdf.inside_volume();
    for n in [10_000usize, 100_000] {
        let r = sampling::radius_for_volume_count(vol, n).unwrap();
        group.bench_function(format!("poisson_volume/{}k", n / 1000), |b| {
            b.iter(|| sampling::poisson_in_sdf(black_box(&sdf), r, &PoissonOptions::default()))
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
