//! Loading (and writing) a 1M-face mesh as GLB, OBJ and binary PLY, at two sizes (250k, 1M
//! faces) so the growth is visible. Files are generated procedurally into a temp dir.
//! Target (docs/design.md §5): load ≤ 2 s for 1M faces.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use glam::{Vec2, Vec3};
use hair_mesh::{TriMesh, Validation, VertexAttributes, io};

/// A wavy `n × n/2` grid with normals and UVs: `n·n` faces.
fn wavy(n: u32) -> TriMesh {
    let (nx, ny) = (n, n / 2);
    let mut p = Vec::with_capacity(((nx + 1) * (ny + 1)) as usize);
    let mut uv = Vec::with_capacity(p.capacity());
    for j in 0..=ny {
        for i in 0..=nx {
            let (u, v) = (i as f32 / nx as f32, j as f32 / ny as f32);
            p.push(Vec3::new(
                u,
                v * 0.5,
                0.02 * (u * 40.0).sin() * (v * 30.0).cos(),
            ));
            uv.push(Vec2::new(u, v));
        }
    }
    let w = nx + 1;
    let mut t = Vec::with_capacity((2 * nx * ny) as usize);
    for j in 0..ny {
        for i in 0..nx {
            let a = j * w + i;
            t.push([a, a + 1, a + w + 1]);
            t.push([a, a + w + 1, a + w]);
        }
    }
    let mesh = TriMesh::new(p, t, Validation::Strict).unwrap().0;
    let normals = hair_mesh::differential::vertex_normals(&mesh);
    let (p, t, _) = mesh.into_parts();
    let attrs = VertexAttributes {
        normals: Some(normals),
        uvs: Some(uv),
        ..Default::default()
    };
    TriMesh::with_attributes(p, t, attrs, Validation::Strict)
        .unwrap()
        .0
}

fn bench(c: &mut Criterion) {
    let dir = tempfile::tempdir().unwrap();
    let mut g = c.benchmark_group("mesh_io");
    g.sample_size(10);
    for (label, n) in [("250k", 500u32), ("1M", 1000u32)] {
        let mesh = wavy(n);
        for ext in ["glb", "obj", "ply"] {
            let path = dir.path().join(format!("m{n}.{ext}"));
            io::write_mesh(&path, &mesh).unwrap();
            g.bench_function(format!("read_{ext}_{label}_faces"), |b| {
                b.iter(|| {
                    let (m, _) = io::read_mesh(black_box(&path), Validation::Clean).unwrap();
                    assert_eq!(m.face_count(), mesh.face_count());
                    m
                })
            });
        }
        if n == 1000 {
            for ext in ["glb", "obj", "ply"] {
                let path = dir.path().join(format!("w{n}.{ext}"));
                g.bench_function(format!("write_{ext}_{label}_faces"), |b| {
                    b.iter(|| io::write_mesh(black_box(&path), &mesh).unwrap())
                });
            }
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
