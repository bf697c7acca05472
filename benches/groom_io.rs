//! `.hair` write and read at 10k and 100k strands × 100 points (target of docs/design.md §5:
//! ≤ 0.3 s each for 100k × 100 on 2 cores), to memory and through a file, plus USDA write/read
//! at 10k for scale.

// criterion_group! generates an undocumented `pub fn`.
#![allow(missing_docs)]

use criterion::{Criterion, criterion_group, criterion_main};
use glam::Vec3;
use hair_groom::io::{self, Format, ReadOptions};
use hair_groom::{Groom, GroomBuilder, StrandAttributes};
use std::hint::black_box;

/// `strands` strands of `points` points rooted on a 10 cm hemisphere, falling with a wiggle.
fn groom(strands: usize, points: usize) -> Groom {
    let mut b = GroomBuilder::with_capacity(strands, strands * points);
    let mut pts = Vec::with_capacity(points);
    for i in 0..strands {
        let a = i as f32 * 2.399_963;
        let h = 1.0 - (i as f32 + 0.5) / strands as f32;
        let r = (1.0 - h * h).sqrt();
        let dir = Vec3::new(r * a.cos(), h, r * a.sin());
        pts.clear();
        for k in 0..points {
            let s = k as f32 / (points - 1) as f32;
            pts.push(
                dir * (0.1 + 0.02 * s) + Vec3::new(0.003 * (9.0 * s + a).sin(), -0.25 * s * s, 0.0),
            );
        }
        b.push_strand(
            &pts,
            StrandAttributes::default().with_width(6e-5 + 4e-5 * h),
        );
    }
    b.build().expect("procedural groom is valid")
}

fn bench(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("temp dir");
    for strands in [10_000usize, 100_000] {
        let g = groom(strands, 100);
        let mut bytes = Vec::new();
        io::write_groom_to(Format::Hair, &g, &mut bytes).expect("write");
        let path = dir.path().join(format!("bench_{strands}.hair"));
        let mut group = c.benchmark_group(format!("hair_{}k_x100", strands / 1000));
        group.sample_size(10);
        group.bench_function("write_memory", |b| {
            b.iter(|| {
                let mut out = Vec::with_capacity(bytes.len());
                io::write_groom_to(Format::Hair, black_box(&g), &mut out).expect("write");
                out
            })
        });
        group.bench_function("write_file", |b| {
            b.iter(|| io::write_groom(&path, black_box(&g)).expect("write"))
        });
        group.bench_function("read_memory", |b| {
            b.iter(|| io::hair::read(black_box(&bytes)).expect("read"))
        });
        io::write_groom(&path, &g).expect("write");
        group.bench_function("read_file", |b| {
            b.iter(|| io::read_groom(black_box(&path)).expect("read"))
        });
        group.finish();
    }
    let g = groom(10_000, 100);
    let mut usda = Vec::new();
    io::write_groom_to(Format::Usda, &g, &mut usda).expect("write");
    let mut group = c.benchmark_group("usda_10k_x100");
    group.sample_size(10);
    group.bench_function("write_memory", |b| {
        b.iter(|| {
            let mut out = Vec::new();
            io::write_groom_to(Format::Usda, black_box(&g), &mut out).expect("write");
            out
        })
    });
    group.bench_function("read_memory", |b| {
        b.iter(|| {
            io::read_groom_bytes(Format::Usda, black_box(&usda), &ReadOptions::default())
                .expect("read")
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
