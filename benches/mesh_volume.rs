//! Benchmarks of `hair_mesh::volume` and `hair_mesh::sampling`: the boolean `A \ B` at 2 mm
//! voxels (query builds, both SDFs and the surface extraction included) with `A` a bumpy
//! head-sized ellipsoid of 327k / 1.31M faces and `B` a 20k-face sphere cutting its top, and
//! Poisson-disk sampling of 10k / 100k samples inside `A`'s 2 mm SDF; `weld_vertices` on a
//! soup (three own vertices per face) of `A` with 82k / 327k faces (246k / 983k vertices),
//! next to a serial hash-grid walk (the baseline, remap only).

#![allow(missing_docs)] // criterion_group! generates an undocumented `pub fn benches`.

use criterion::{Criterion, criterion_group, criterion_main};
use glam::Vec3;
use hair_mesh::TriMesh;
use hair_mesh::Validation;
use hair_mesh::primitives::icosphere;
use hair_mesh::query::MeshQuery;
use hair_mesh::sampling::{self, PoissonOptions};
use hair_mesh::topology;
use hair_mesh::volume::{self, BooleanOptions, SdfOptions};
use std::collections::HashMap;
use std::hint::black_box;

/// Every face with its own three vertices.
fn soup(m: &TriMesh) -> TriMesh {
    let mut p = Vec::with_capacity(3 * m.face_count());
    let mut t = Vec::with_capacity(m.face_count());
    for f in 0..m.face_count() {
        let b = p.len() as u32;
        p.extend(m.face_positions(f));
        t.push([b, b + 1, b + 2]);
    }
    TriMesh::new(p, t, Validation::Strict).expect("soup").0
}

/// The serial weld `hair_mesh::topology::weld_vertices` used before it went parallel (the
/// remap only), as the baseline.
fn serial_weld_remap(p: &[Vec3], tol: f32) -> Vec<u32> {
    let inv = 1.0 / tol as f64;
    let cell = |q: Vec3| [q.x, q.y, q.z].map(|c| (c as f64 * inv).floor() as i64);
    let mut grid: HashMap<[i64; 3], Vec<u32>> = HashMap::with_capacity(p.len());
    let mut reps: Vec<u32> = Vec::new();
    let mut remap = vec![0u32; p.len()];
    for (i, &q) in p.iter().enumerate() {
        let c = cell(q);
        let mut found = None;
        'search: for dx in -1..=1i64 {
            for dy in -1..=1i64 {
                for dz in -1..=1i64 {
                    if let Some(list) = grid.get(&[c[0] + dx, c[1] + dy, c[2] + dz]) {
                        for &n in list {
                            if (p[reps[n as usize] as usize] - q).length_squared() <= tol * tol {
                                found = Some(n);
                                break 'search;
                            }
                        }
                    }
                }
            }
        }
        remap[i] = found.unwrap_or_else(|| {
            reps.push(i as u32);
            let n = reps.len() as u32 - 1;
            grid.entry(c).or_default().push(n);
            n
        });
    }
    remap
}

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
    for s in [6u32, 7] {
        let m = soup(&bumpy(s));
        let label = format!("{}k_vertices", m.vertex_count() / 1000);
        // hair-align's tolerance: 1e-5 of the bounding-box diagonal.
        let (lo, hi) = m.bounding_box();
        let tol = 1e-5 * (hi - lo).length();
        let (w, remap) = topology::weld_vertices(&m, tol).unwrap();
        assert_eq!(remap, serial_weld_remap(m.positions(), tol));
        eprintln!(
            "weld {label}: {} → {} vertices",
            m.vertex_count(),
            w.vertex_count()
        );
        group.bench_function(format!("weld_soup/{label}"), |b| {
            b.iter(|| topology::weld_vertices(black_box(&m), tol).unwrap())
        });
        group.bench_function(format!("weld_soup_serial_baseline/{label}"), |b| {
            b.iter(|| serial_weld_remap(black_box(m.positions()), tol))
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
