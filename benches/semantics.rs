//! Benchmark of the whole `hair-semantics` stage: a procedural two-shell hair mesh (outer
//! grooved head + inner scalp shell; ~250k and ~1M faces) seen by the six standard views
//! (512² and 1024²) with synthetic red parting and blue constrained overlays. G-buffers are
//! rasterized once in setup (the pipeline has them from the render step); `partition` parses
//! the 12 overlays, projects, votes, fits and merges partings, builds barriers and labels
//! regions. Also the barrier query alone (1M random short segments near the parting).

#![allow(missing_docs)] // criterion_group! generates an undocumented `pub fn benches`.

use criterion::{Criterion, criterion_group, criterion_main};
use glam::Vec3;
use hair_mesh::{TriMesh, Validation};
use hair_render::procedural::{grooved_head, unit_hash};
use hair_render::{GBuffer, RasterOptions, ViewOptions, rasterize, standard_views};
use hair_semantics::{SemanticsInput, SemanticsOptions, ViewInput, partition};
use image::{Rgb, RgbImage};
use std::hint::black_box;

/// Outer grooved head (scaled 1.2) + inner head (scaled 1.0, reversed) flagged as scalp.
fn shell(n_lat: u32, n_lon: u32) -> (TriMesh, Vec<bool>) {
    let outer = grooved_head(n_lat, n_lon, 36, 0.02);
    let inner = grooved_head(n_lat, n_lon, 0, 0.0);
    let mut p: Vec<Vec3> = outer.positions().iter().map(|&q| q * 1.2).collect();
    let off = p.len() as u32;
    let mut t = outer.triangles().to_vec();
    p.extend_from_slice(inner.positions());
    t.extend(
        inner
            .triangles()
            .iter()
            .map(|&[a, b, c]| [a + off, c + off, b + off]),
    );
    let n = p.len();
    let (m, _) = TriMesh::new(p, t, Validation::Clean).expect("valid shell");
    let flags = (0..n).map(|v| v >= off as usize).collect();
    (m, flags)
}

fn paint(
    mesh: &TriMesh,
    g: &GBuffer,
    label: impl Fn(Vec3) -> bool,
    colour: [u8; 3],
    seed: u64,
) -> RgbImage {
    RgbImage::from_fn(g.width, g.height, |x, y| {
        let i = g.index(x, y);
        let j = ((unit_hash(seed, i as u64) - 0.5) * 24.0) as i32;
        let on = g.surface_point(mesh, i).is_some_and(&label);
        let c = if on { colour.map(i32::from) } else { [140; 3] };
        Rgb(c.map(|v| (v + j).clamp(0, 255) as u8))
    })
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("semantics");
    group.sample_size(10);
    let opts = SemanticsOptions::default();
    // Faces: 2 shells × 2·n_lon·(n_lat − 1).
    for ((n_lat, n_lon), size) in [((251u32, 250u32), 512u32), ((501, 500), 1024)] {
        let (mesh, scalp) = shell(n_lat, n_lon);
        let label = format!("{}k_faces_{size}px", mesh.face_count() / 1000);
        let (lo, hi) = mesh.bounding_box();
        let views = standard_views(lo, hi, &ViewOptions::default().with_size(size)).unwrap();
        let gbuffers: Vec<GBuffer> = views
            .iter()
            .map(|v| rasterize(&mesh, &v.camera, &RasterOptions::default()).unwrap())
            .collect();
        let parting_gt = |p: Vec3| p.x.abs() < 0.003 && p.y > 0.04 && p.z > -0.03;
        let constrained_gt = |p: Vec3| p.z < -0.06 && p.y < 0.0;
        let parting: Vec<RgbImage> = gbuffers
            .iter()
            .enumerate()
            .map(|(k, g)| paint(&mesh, g, parting_gt, [255, 0, 0], k as u64))
            .collect();
        let constrained: Vec<RgbImage> = gbuffers
            .iter()
            .enumerate()
            .map(|(k, g)| paint(&mesh, g, constrained_gt, [0, 0, 255], 50 + k as u64))
            .collect();
        let input = SemanticsInput {
            views: (0..views.len())
                .map(|k| ViewInput {
                    view: &views[k],
                    gbuffer: Some(&gbuffers[k]),
                    parting: Some(&parting[k]),
                    constrained: Some(&constrained[k]),
                })
                .collect(),
            ..SemanticsInput::default()
        };
        let out = partition(&mesh, &scalp, &input, &opts).unwrap();
        eprintln!(
            "{label}: {} vertices, {} partings, {} groups, {} barrier triangles",
            mesh.vertex_count(),
            out.partings.len(),
            out.group_count,
            out.barriers.triangles().len()
        );
        group.bench_function(format!("partition_six_views/{label}"), |b| {
            b.iter(|| black_box(partition(&mesh, &scalp, &input, &opts).unwrap()))
        });
        if size == 1024 {
            let segs: Vec<(Vec3, Vec3)> = (0..1_000_000u64)
                .map(|k| {
                    let h = |s: u64| unit_hash(s, k) - 0.5;
                    let p = Vec3::new(h(1) * 0.1, 0.08 + h(2) * 0.1, h(3) * 0.2);
                    (p, p + Vec3::new(h(4), h(5), h(6)) * 0.01)
                })
                .collect();
            let barriers = out.barriers.clone();
            group.bench_function("barrier_crosses_1M_segments", |b| {
                b.iter(|| {
                    black_box(
                        segs.iter()
                            .filter(|(p, q)| barriers.crosses(*p, *q))
                            .count(),
                    )
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
