//! Benchmark of the curl layer at the size: the estimate on six 1024² views of a
//! procedural grooved head (~1M faces; guidance = wavy lines along the meridians, 16 waves per
//! turn of the head, so every tile finds a curl), and the layer on 50k strands of 150 points
//! (20 cm, the tracer's ~1.4 mm step) with a constant 15 mm / 4 mm curl and a ball for the head.
//!
//! Timed: `estimate/6views` = six `view_curl_samples` (in parallel) + `CurlField::from_samples`;
//! `layer/50k` = `curl_layer` (field lookups, resampling to 12 points per turn, frames, the
//! allowed test).

#![allow(missing_docs)] // criterion_group! generates an undocumented `pub fn benches`.

use criterion::{Criterion, criterion_group, criterion_main};
use glam::Vec3;
use hair_field::{CurlField, CurlOptions, CurlView, ImageF32, view_curl_samples};
use hair_groom::Groom;
use hair_groom::modifiers::{CurlLayerOptions, LocalCurl, curl_layer};
use hair_render::procedural::grooved_head;
use hair_render::{GBuffer, RasterOptions, ViewOptions, rasterize, standard_views};
use rayon::prelude::*;
use std::hint::black_box;

/// Thin bright lines along the meridians, waving in longitude with the height.
fn guidance(mesh: &hair_mesh::TriMesh, g: &GBuffer) -> ImageF32 {
    let mut img = ImageF32::zeros(g.width, g.height);
    for (i, v) in img.data.iter_mut().enumerate() {
        if let Some(p) = g.surface_point(mesh, i) {
            let phi = p.z.atan2(p.x) + 0.03 * (p.y * 400.0).sin();
            *v = if (phi * 120.0).sin() > 0.9 { 1.0 } else { 0.0 };
        }
    }
    img
}

fn strands(n: usize) -> Groom {
    let polylines: Vec<Vec<Vec3>> = (0..n)
        .map(|i| {
            let a = i as f32 * 2.399_963;
            let h = 1.0 - (i as f32 + 0.5) / n as f32;
            let r = (1.0 - h * h).sqrt();
            let dir = Vec3::new(r * a.cos(), h, r * a.sin());
            (0..150)
                .map(|k| {
                    let s = k as f32 * 0.2 / 149.0;
                    dir * (0.1 + 0.1 * s) + Vec3::new(0.0, -s, 0.0)
                })
                .collect()
        })
        .collect();
    Groom::from_polylines(polylines).expect("groom")
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("curl");
    group.sample_size(10);
    let mesh = grooved_head(708, 707, 36, 0.02);
    let (lo, hi) = mesh.bounding_box();
    let views = standard_views(lo, hi, &ViewOptions::default().with_size(1024)).expect("views");
    let gbufs: Vec<GBuffer> = views
        .iter()
        .map(|v| rasterize(&mesh, &v.camera, &RasterOptions::default()).expect("raster"))
        .collect();
    let images: Vec<ImageF32> = gbufs.iter().map(|g| guidance(&mesh, g)).collect();
    let opts = CurlOptions::default();
    let nf = mesh.face_count();
    // Views in parallel, as hairgen's `curl_estimate` runs them.
    let estimate = || {
        let per: Vec<Vec<hair_field::CurlSample>> = views
            .par_iter()
            .zip(&gbufs)
            .zip(&images)
            .map(|((v, g), img)| {
                let view = CurlView {
                    name: &v.name,
                    camera: &v.camera,
                    gbuffer: g,
                    guidance: img,
                    hair_faces: nf,
                };
                view_curl_samples(&view, &opts).expect("samples")
            })
            .collect();
        let samples: Vec<hair_field::CurlSample> = per.into_iter().flatten().collect();
        CurlField::from_samples(&samples, lo, hi, &opts).expect("field")
    };
    group.bench_function(
        format!("estimate/6views/{}k_faces_1024px", nf / 1000),
        |b| b.iter(|| black_box(estimate())),
    );
    let groom = strands(50_000);
    let field = |_: Vec3| LocalCurl {
        period_m: 0.015,
        amplitude_m: 0.004,
        handedness: 1.0,
    };
    let keep = |q: Vec3| q.length() > 0.098;
    let lo_opts = CurlLayerOptions::default();
    group.bench_function("layer/50k_strands_150pts", |b| {
        b.iter(|| black_box(curl_layer(&groom, field, keep, &lo_opts).expect("layer")))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
