//! Strand tracing (docs/design.md §5 targets on 2 cores: 50k strands ≤ 1 s on a 10k-sample field,
//! ≤ 2 s on a 100k-sample field), plus the growth with strand count (10k / 50k / 200k).
//!
//! Synthetic scene: a sphere "bust" of radius 9 cm; Ω the shell out to 13 cm above y = −4 cm,
//! voxelised at 2 mm as a mesh would be (the bust grid eroded by a voxel diagonal, see
//! `GridDomain`); the scalp a spherical cap (polar angle ≤ 1.6 rad); volume samples on a jittered
//! lattice (Poisson-like spacing); a field that leaves the scalp along the normal and bends,
//! within ~1.5 cm, into a gravity-like flow down and back over the sphere, drifting slowly
//! outward. About 85–90 % of the volume samples lie downstream of the scalp; the rest (next to
//! the bust below the hairline) cannot be reached and their gap strands are dropped.
//!
//! Each measured call is the whole stage: radius, bake, forward tracing, coverage, gap filling
//! and the groom.

use std::hint::black_box;
use std::sync::atomic::{AtomicU64, Ordering};

use criterion::{Criterion, criterion_group, criterion_main};
use glam::{Vec2, Vec3};
use hair_benches::cpu_per_call;
use hair_mesh::volume::{Grid3, SdfGrid};
use hair_trace::{
    GridDomain, Interpolation, OccupancyGrid, OrientationField, Scalp, SdfDomain, TraceOptions,
    trace,
};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;

const BUST: f32 = 0.09;
const OUTER: f32 = 0.13;
const FLOOR: f32 = -0.04;

fn in_hair(p: Vec3) -> bool {
    let d = p.length();
    (BUST..=OUTER).contains(&d) && p.y >= FLOOR
}

fn flow(p: Vec3) -> Vec3 {
    let n = p.normalize();
    let g = Vec3::new(0.0, -1.0, -0.4).normalize();
    let t = (g - g.dot(n) * n).try_normalize().unwrap_or(n);
    // Along the normal at the scalp, then down and back with a slow outward drift, so strands
    // rooted higher lie farther out and the shell fills.
    let a = (-(p.length() - BUST) / 0.015).exp();
    (a * n + (1.0 - a) * (t + 0.25 * n))
        .try_normalize()
        .unwrap_or(n)
}

/// About `target` volume samples on a jittered lattice inside Ω.
fn field(target: usize) -> OrientationField {
    let mut rng = Pcg64Mcg::seed_from_u64(1);
    let lo = Vec3::new(-OUTER, FLOOR, -OUTER);
    let hi = Vec3::splat(OUTER);
    // Ω's volume by a coarse lattice count, then the spacing for `target` points.
    let count = |h: f32| {
        let n = ((hi - lo) / h).as_uvec3();
        let mut c = 0usize;
        for k in 0..n.z {
            for j in 0..n.y {
                for i in 0..n.x {
                    c += usize::from(in_hair(lo + Vec3::new(i as f32, j as f32, k as f32) * h));
                }
            }
        }
        c as f32 * h * h * h
    };
    let h = (count(0.004) / target as f32).cbrt();
    let n = ((hi - lo) / h).as_uvec3();
    let mut positions = Vec::new();
    for k in 0..n.z {
        for j in 0..n.y {
            for i in 0..n.x {
                let jitter = Vec3::new(rng.random(), rng.random(), rng.random()) - 0.5;
                let p = lo + (Vec3::new(i as f32, j as f32, k as f32) + 0.3 * jitter) * h;
                if in_hair(p) {
                    positions.push(p);
                }
            }
        }
    }
    let orientations = positions.iter().map(|&p| flow(p)).collect();
    OrientationField::from_volume(positions, orientations).expect("finite synthetic field")
}

fn cap(rings: u32, sectors: u32, theta_max: f32) -> Scalp {
    let mut positions = vec![Vec3::Y * BUST];
    let mut uvs = vec![Vec2::ZERO];
    for j in 1..=rings {
        let theta = theta_max * j as f32 / rings as f32;
        for i in 0..sectors {
            let phi = std::f32::consts::TAU * i as f32 / sectors as f32;
            positions.push(
                BUST * Vec3::new(
                    theta.sin() * phi.cos(),
                    theta.cos(),
                    theta.sin() * phi.sin(),
                ),
            );
            uvs.push(Vec2::new(
                i as f32 / sectors as f32,
                j as f32 / rings as f32,
            ));
        }
    }
    let ring = |j: u32, i: u32| 1 + (j - 1) * sectors + (i % sectors);
    let mut triangles = Vec::new();
    for i in 0..sectors {
        triangles.push([0, ring(1, i + 1), ring(1, i)]);
    }
    for j in 1..rings {
        for i in 0..sectors {
            triangles.push([ring(j, i), ring(j, i + 1), ring(j + 1, i)]);
            triangles.push([ring(j, i + 1), ring(j + 1, i + 1), ring(j + 1, i)]);
        }
    }
    let normals = positions.iter().map(|p| p.normalize()).collect();
    Scalp::new(positions, triangles, Some(normals), Some(uvs)).expect("valid cap")
}

fn domain() -> GridDomain {
    let lo = Vec3::new(-0.16, -0.07, -0.16);
    let hi = Vec3::new(0.16, 0.16, 0.16);
    GridDomain {
        hair: OccupancyGrid::from_fn(lo, hi, 0.002, in_hair).expect("grid"),
        // Eroded by one voxel diagonal, so that no bust voxel reaches above the scalp (see
        // `GridDomain`).
        bust: OccupancyGrid::from_fn(lo, hi, 0.002, |p| p.length() < BUST - 0.0035).expect("grid"),
    }
}

/// Ω's and the bust's signed distances (negative inside) on 2 mm grids, sampled trilinearly as
/// the facade does (`SdfDomain` over `SdfGrid::sample`): strands slide along the outer shell.
fn sdf_grids() -> (SdfGrid, SdfGrid) {
    let lo = Vec3::new(-0.16, -0.07, -0.16);
    let hi = Vec3::new(0.16, 0.16, 0.16);
    let grid = Grid3::around(lo, hi, 0.002, 1, 1 << 24).expect("grid");
    let hair = SdfGrid::from_fn(grid, f32::INFINITY, |p| {
        let d = p.length();
        (d - OUTER).max(BUST - d).max(FLOOR - p.y)
    });
    let bust = SdfGrid::from_fn(grid, f32::INFINITY, |p| p.length() - BUST);
    (hair, bust)
}

fn bench_trace(c: &mut Criterion) {
    let domain = domain();
    let scalp = cap(24, 96, 1.6);
    let fields = [("10k", field(10_000)), ("100k", field(100_000))];
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get()) as f64;
    // The sliding path: Ω known by its signed distance (reads counted).
    let (hair_sdf, bust_sdf) = sdf_grids();
    let reads = AtomicU64::new(0);
    let sdf_domain = SdfDomain {
        hair: |p: Vec3| {
            reads.fetch_add(1, Ordering::Relaxed);
            hair_sdf.sample(p)
        },
        bust: |p: Vec3| bust_sdf.sample(p) < -0.0035,
    };
    for (name, f) in &fields {
        let opts = TraceOptions::default();
        reads.store(0, Ordering::Relaxed);
        let out = trace(f, &sdf_domain, &scalp, &opts).expect("trace");
        eprintln!(
            "sdf domain, field {name}: {:.3} Ω SDF reads per strand point; report {:?}",
            reads.load(Ordering::Relaxed) as f64 / out.report.points as f64,
            out.report
        );
        if let Some(cpu) = cpu_per_call(3, || {
            black_box(trace(f, &sdf_domain, &scalp, &opts).expect("trace"));
        }) {
            eprintln!(
                "cpu {name} field, 50k strands, sdf domain: {cpu:.3} s CPU per call, {:.3} s / {cores} cores",
                cpu / cores
            );
        }
    }
    // `TRACE_CPU_ONLY=sdf`: only the CPU times of the sliding path above (A/B runs on a loaded
    // machine).
    if std::env::var("TRACE_CPU_ONLY").is_ok_and(|v| v == "sdf") {
        return;
    }
    for (name, f) in &fields {
        for (what, opts) in [
            ("10k strands", TraceOptions::default().with_strands(10_000)),
            (
                "200k strands",
                TraceOptions::default().with_strands(200_000),
            ),
            ("50k strands", TraceOptions::default()),
            (
                "50k strands, no gap fill",
                TraceOptions::default().with_gap_fill(false),
            ),
            (
                "50k strands, no gap rejection",
                TraceOptions::default().with_gap_reject_factor(0.0),
            ),
        ] {
            if let Some(cpu) = cpu_per_call(3, || {
                black_box(trace(f, &domain, &scalp, &opts).expect("trace"));
            }) {
                eprintln!(
                    "cpu {name} field, {what}: {cpu:.3} s CPU per call, {:.3} s / {cores} cores",
                    cpu / cores
                );
            }
        }
    }
    let mut group = c.benchmark_group("trace");
    group.sample_size(10);
    for (name, f) in &fields {
        let opts = TraceOptions::default();
        let out = trace(f, &domain, &scalp, &opts).expect("trace");
        eprintln!("field {name}: {} samples; report {:?}", f.len(), out.report);
        group.bench_function(format!("50k_strands/{name}_field"), |b| {
            b.iter(|| black_box(trace(f, &domain, &scalp, &opts).expect("trace")))
        });
    }
    for (name, f) in &fields {
        let opts = TraceOptions::default();
        group.bench_function(format!("50k_strands/{name}_field/sdf"), |b| {
            b.iter(|| black_box(trace(f, &sdf_domain, &scalp, &opts).expect("trace")))
        });
    }
    let f10 = &fields[0].1;
    for strands in [10_000usize, 200_000] {
        let opts = TraceOptions::default().with_strands(strands);
        group.bench_function(format!("{}k_strands/10k_field", strands / 1000), |b| {
            b.iter(|| black_box(trace(f10, &domain, &scalp, &opts).expect("trace")))
        });
    }
    let opts = TraceOptions::default().with_interpolation(Interpolation::Direct);
    group.bench_function("50k_strands/10k_field/direct", |b| {
        b.iter(|| black_box(trace(f10, &domain, &scalp, &opts).expect("trace")))
    });
    group.finish();
}

criterion_group!(benches, bench_trace);
criterion_main!(benches);
