//! Benchmark of the direction-field stage (hair-field) at the size: a procedural
//! grooved head of ~1M faces seen by the six standard views at 1024² (and ~250k faces at 512²),
//! guidance = stripes along the meridians (the grooves' direction) on the hair pixels. G-buffers
//! are rasterized in setup (the pipeline has them from the render step).
//!
//! Timed: `st+lift/6views` = six structure tensors (the default kernel: 19 px at 256² scaled
//! with the view width, so 39 px at 512² and 77 px at 1024²) + lifting + per-vertex
//! aggregation (default `LiftOptions`: balanced views, 2 robust iterations); `lift/6views` =
//! lifting + aggregation alone (and, CPU report only, `lift-pooled`: the plain pooled mean);
//! `gabor/1view` = one 1024² Gabor bank (180 and 36 orientations) on its hair pixels; CPU
//! report only: `st-fixed19/6views` (the paper's fixed 19 px kernel, structure tensors alone)
//! next to `st/6views` (the default kernel, structure tensors alone).

#![allow(missing_docs)] // criterion_group! generates an undocumented `pub fn benches`.

use criterion::{Criterion, criterion_group, criterion_main};
use hair_benches::cpu_seconds;
use hair_field::{
    GaborOptions, ImageF32, LiftOptions, Orientation2d, StructureTensorOptions, ViewEvidence,
    aggregate_views, gabor_orientation, structure_tensor_orientation,
};
use hair_render::procedural::grooved_head;
use hair_render::{GBuffer, RasterOptions, ViewOptions, rasterize, standard_views};
use std::hint::black_box;

fn guidance(mesh: &hair_mesh::TriMesh, g: &GBuffer) -> (ImageF32, Vec<bool>) {
    let mut img = ImageF32::zeros(g.width, g.height);
    let mut mask = vec![false; g.face_id.len()];
    for (i, (v, m)) in img.data.iter_mut().zip(mask.iter_mut()).enumerate() {
        if let Some(p) = g.surface_point(mesh, i) {
            let phi = p.z.atan2(p.x);
            *v = 0.5 + 0.5 * (phi * 180.0).sin();
            *m = true;
        }
    }
    (img, mask)
}

/// Runs `f` `n` times and prints the median wall and CPU seconds per run.
fn cpu_report(label: &str, n: usize, mut f: impl FnMut()) {
    let mut wall = Vec::new();
    let mut cpu = Vec::new();
    for _ in 0..n {
        let (t, c) = (std::time::Instant::now(), cpu_seconds());
        f();
        wall.push(t.elapsed().as_secs_f64());
        if let (Some(a), Some(b)) = (c, cpu_seconds()) {
            cpu.push(b - a);
        }
    }
    wall.sort_by(f64::total_cmp);
    cpu.sort_by(f64::total_cmp);
    eprintln!(
        "{label}: median wall {:.3} s, median CPU {:.3} s over {n} runs",
        wall[n / 2],
        cpu.get(cpu.len() / 2).copied().unwrap_or(f64::NAN)
    );
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("field");
    group.sample_size(10);
    let st = StructureTensorOptions::default();
    let lift = LiftOptions::default();
    // Faces: 2·n_lon·(n_lat − 1).
    for ((n_lat, n_lon), size) in [((355u32, 354u32), 512u32), ((708, 707), 1024)] {
        let mesh = grooved_head(n_lat, n_lon, 36, 0.02);
        let (lo, hi) = mesh.bounding_box();
        let views = standard_views(lo, hi, &ViewOptions::default().with_size(size)).expect("views");
        let gbufs: Vec<GBuffer> = views
            .iter()
            .map(|v| rasterize(&mesh, &v.camera, &RasterOptions::default()).expect("raster"))
            .collect();
        let inputs: Vec<(ImageF32, Vec<bool>)> = gbufs.iter().map(|g| guidance(&mesh, g)).collect();
        let label = format!("{}k_faces_{size}px", mesh.face_count() / 1000);
        let run_all = || {
            let orient: Vec<Orientation2d> = inputs
                .iter()
                .map(|(img, m)| structure_tensor_orientation(img, Some(m), &st).expect("st"))
                .collect();
            let ev: Vec<ViewEvidence> = views
                .iter()
                .zip(gbufs.iter().zip(&orient))
                .map(|(v, (g, o))| ViewEvidence {
                    name: &v.name,
                    camera: &v.camera,
                    gbuffer: g,
                    orientation: o,
                })
                .collect();
            black_box(aggregate_views(&mesh, &ev, &lift).expect("aggregate"));
        };
        cpu_report(&format!("st+lift/6views/{label}"), 5, run_all);
        let fixed19 = StructureTensorOptions::default().with_kernel_size(19);
        for (name, o) in [("st", &st), ("st-fixed19", &fixed19)] {
            cpu_report(&format!("{name}/6views/{label}"), 3, || {
                for (img, m) in &inputs {
                    black_box(structure_tensor_orientation(img, Some(m), o).expect("st"));
                }
            });
        }
        group.bench_function(format!("st+lift/6views/{label}"), |b| {
            b.iter(|| {
                let orient: Vec<Orientation2d> = inputs
                    .iter()
                    .map(|(img, m)| structure_tensor_orientation(img, Some(m), &st).expect("st"))
                    .collect();
                let ev: Vec<ViewEvidence> = views
                    .iter()
                    .zip(gbufs.iter().zip(&orient))
                    .map(|(v, (g, o))| ViewEvidence {
                        name: &v.name,
                        camera: &v.camera,
                        gbuffer: g,
                        orientation: o,
                    })
                    .collect();
                black_box(aggregate_views(&mesh, &ev, &lift).expect("aggregate"))
            })
        });
        let orient: Vec<Orientation2d> = inputs
            .iter()
            .map(|(img, m)| structure_tensor_orientation(img, Some(m), &st).expect("st"))
            .collect();
        let ev: Vec<ViewEvidence> = views
            .iter()
            .zip(gbufs.iter().zip(&orient))
            .map(|(v, (g, o))| ViewEvidence {
                name: &v.name,
                camera: &v.camera,
                gbuffer: g,
                orientation: o,
            })
            .collect();
        cpu_report(&format!("lift/6views/{label}"), 5, || {
            black_box(aggregate_views(&mesh, &ev, &lift).expect("aggregate"));
        });
        let pooled = LiftOptions::default()
            .with_balance_views(false)
            .with_robust_iterations(0);
        cpu_report(&format!("lift-pooled/6views/{label}"), 5, || {
            black_box(aggregate_views(&mesh, &ev, &pooled).expect("aggregate"));
        });
        group.bench_function(format!("lift/6views/{label}"), |b| {
            b.iter(|| black_box(aggregate_views(&mesh, &ev, &lift).expect("aggregate")))
        });
        if size == 1024 {
            let (img, m) = &inputs[0];
            eprintln!(
                "gabor view: {} hair pixels of {}",
                m.iter().filter(|v| **v).count(),
                m.len()
            );
            for n in [180usize, 36] {
                let g = GaborOptions::default().with_orientations(n);
                cpu_report(&format!("gabor{n}/1view/{size}px"), 3, || {
                    black_box(gabor_orientation(img, Some(m), &g).expect("gabor"));
                });
                group.bench_function(format!("gabor{n}/1view/{size}px"), |b| {
                    b.iter(|| black_box(gabor_orientation(img, Some(m), &g).expect("gabor")))
                });
            }
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
