//! Benchmarks of `hair-render`: the six standard 1024² views of a procedural grooved head
//! (250k and 1M faces), rasterized only and rasterized + grey-shaded (with AO); and the strand
//! preview of 12.5k and 50k strands × 100 points at 1024² (Kajiya–Kay, 1 px, with a mesh
//! occluder depth buffer).

#![allow(missing_docs)] // criterion_group! generates an undocumented `pub fn benches`.

use criterion::{Criterion, criterion_group, criterion_main};
use hair_render::procedural::{grooved_head, strands_on_head};
use hair_render::{
    RasterOptions, ShadeOptions, StrandOptions, Strands, ViewOptions, rasterize, rasterize_strands,
    shade_grey, standard_views,
};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("render");
    group.sample_size(10);
    let raster = RasterOptions::default();
    let shade = ShadeOptions::default();
    // 2·n_lon·(n_lat − 1) faces: 250k and 1M.
    for (n_lat, n_lon) in [(251u32, 500u32), (501, 1000)] {
        let mesh = grooved_head(n_lat, n_lon, 36, 0.04);
        let label = format!("{}k_faces", mesh.face_count() / 1000);
        let (lo, hi) = mesh.bounding_box();
        let views = standard_views(lo, hi, &ViewOptions::default()).unwrap();
        group.bench_function(format!("six_views_raster_1024/{label}"), |b| {
            b.iter(|| {
                for v in &views {
                    black_box(rasterize(&mesh, &v.camera, &raster).unwrap());
                }
            })
        });
        group.bench_function(format!("six_views_raster_shade_1024/{label}"), |b| {
            b.iter(|| {
                for v in &views {
                    let g = rasterize(&mesh, &v.camera, &raster).unwrap();
                    black_box(shade_grey(&mesh, &v.camera, &g, &shade).unwrap());
                }
            })
        });
    }

    let head = grooved_head(200, 400, 0, 0.0);
    let (lo, hi) = head.bounding_box();
    let front = standard_views(lo, hi, &ViewOptions::default()).unwrap()[0].clone();
    let occluder = rasterize(&head, &front.camera, &raster).unwrap().depth;
    let opts = StrandOptions::default();
    for n in [12_500usize, 50_000] {
        let (points, offsets) = strands_on_head(n, 100, 7);
        let strands = Strands::new(&points, &offsets).unwrap();
        group.bench_function(format!("strands_1024/{n}x100"), |b| {
            b.iter(|| {
                black_box(
                    rasterize_strands(&strands, &front.camera, Some(&occluder), &opts).unwrap(),
                )
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
