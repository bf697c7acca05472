//! The "sample graph" target of docs/design.md §5: graph nodes (`hair_diffuse::sample_nodes`:
//! Poisson volume samples inside Ω, Poisson surface samples carrying the vertex field) plus the
//! kNN graph with pruning (`build_graph`), at 10k and 100k nodes, on a procedural hair volume
//! Ω (a shell around a sphere head with a ponytail lobe) whose SDF grid has the facade's voxel
//! (3 mm, `hair_align::DEFAULT_VOXEL`) and band (2 voxels), and whose surface is extracted from
//! that grid as `hair_align` does. Targets: samples + graph ≤ 40 ms at 10k, ≤ 0.4 s at 100k.
//!
//! Also times the parts of `sample_nodes` (inside volume, surface area, volume sampler,
//! surface sampler) so the profile is visible without perf, and first prints a table of
//! timing sections: per part the median wall time and the median CPU time of the whole
//! process (all threads, from `/proc/self/task/*/schedstat`) over 15 runs. On a loaded machine
//! the CPU time is the steadier number (it includes rayon workers' spinning while idle);
//! `SG_SECTIONS=0` skips the table.

use criterion::{Criterion, criterion_group, criterion_main};
use glam::Vec3;
use hair_diffuse::Region;
use hair_diffuse::{EdgeFilter, GraphOptions, NodeOptions, VertexData, build_graph, sample_nodes};
use hair_mesh::sampling::{PoissonOptions, poisson_in_sdf_below, poisson_surface, surface_area};
use hair_mesh::volume::{Grid3, SdfGrid, SurfaceOptions, extract_surface};
use hair_mesh::{Sym3, TriMesh};
use rand::{RngExt, SeedableRng};
use std::hint::black_box;
use std::time::Instant;

/// CPU time of every thread of this process so far (ns), from `/proc/self/task/*/schedstat`
/// (0 where that is not readable).
fn process_cpu_ns() -> u64 {
    let Ok(dir) = std::fs::read_dir("/proc/self/task") else {
        return 0;
    };
    dir.filter_map(|e| e.ok())
        .filter_map(|e| std::fs::read_to_string(e.path().join("schedstat")).ok())
        .filter_map(|s| s.split_whitespace().next()?.parse::<u64>().ok())
        .sum()
}

/// Median wall and CPU milliseconds of `f` over `runs` runs (after one warm-up run).
fn section<R>(runs: usize, mut f: impl FnMut() -> R) -> (f64, f64) {
    if runs == 0 {
        return (0.0, 0.0);
    }
    black_box(f());
    let mut wall = Vec::with_capacity(runs);
    let mut cpu = Vec::with_capacity(runs);
    for _ in 0..runs {
        let (c0, t0) = (process_cpu_ns(), Instant::now());
        black_box(f());
        wall.push(t0.elapsed().as_secs_f64() * 1e3);
        cpu.push((process_cpu_ns() - c0) as f64 * 1e-6);
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    (median(&mut wall), median(&mut cpu))
}

/// Head radius, hair shell outer radius (metres).
const HEAD: f32 = 0.09;
const SHELL: f32 = 0.118;
/// Facade voxel (hair_align::DEFAULT_VOXEL) and SDF band (2 voxels).
const VOXEL: f32 = 0.003;

fn capsule(p: Vec3, a: Vec3, b: Vec3, r: f32) -> f32 {
    let ab = b - a;
    let t = ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0);
    (p - (a + ab * t)).length() - r
}

/// Signed distance of Ω: (cap shell ∪ ponytail lobe) \ head.
fn omega_sdf(p: Vec3) -> f32 {
    let l = p.length();
    let shell = (l - SHELL).max(-(p.y + 0.02));
    let tie = Vec3::new(0.0, 0.02, -0.105);
    let lobe = capsule(p, tie, Vec3::new(0.0, -0.16, -0.15), 0.028);
    let neck = capsule(p, tie, Vec3::new(0.0, 0.04, -0.085), 0.02);
    shell.min(lobe).min(neck).max(HEAD - l)
}

struct Volume {
    mesh: TriMesh,
    sdf: SdfGrid,
    tensors: Vec<Sym3>,
    confidence: Vec<f32>,
    parting: Vec<bool>,
    regions: Vec<Region>,
}

fn volume() -> Volume {
    let band = 2.0 * VOXEL;
    let grid = Grid3::around(
        Vec3::new(-SHELL, -0.2, -0.19),
        Vec3::new(SHELL, SHELL, SHELL),
        VOXEL,
        2,
        64 << 20,
    )
    .expect("grid");
    let sdf = SdfGrid::from_fn(grid, band, |p| omega_sdf(p).clamp(-band, band));
    let mesh = extract_surface(&sdf, &SurfaceOptions::default()).expect("surface");
    let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
    let nv = mesh.vertex_count();
    let mut tensors = Vec::with_capacity(nv);
    let mut regions = Vec::with_capacity(nv);
    for p in mesh.positions() {
        let d = Vec3::new(
            rng.random_range(-1.0..1.0),
            -1.0,
            rng.random_range(-1.0..1.0),
        );
        tensors.push(Sym3::from_direction(d.normalize()));
        regions.push(if p.length() < HEAD + 0.004 {
            Region::Scalp
        } else if p.z < -0.09 && p.y < 0.03 {
            Region::Constrained { group: 0 }
        } else {
            Region::Loose
        });
    }
    let confidence = (0..nv).map(|_| rng.random_range(0.0..1.0)).collect();
    let parting = (0..nv).map(|i| i % 97 == 0).collect();
    Volume {
        mesh,
        sdf,
        tensors,
        confidence,
        parting,
        regions,
    }
}

struct Filter<'a>(&'a SdfGrid);
impl EdgeFilter for Filter<'_> {
    fn inside_volume(&self, p: Vec3) -> bool {
        self.0.sample(p) < 0.5 * self.0.grid().voxel
    }
}

fn bench(c: &mut Criterion) {
    let v = volume();
    let data = VertexData {
        tensors: &v.tensors,
        confidence: &v.confidence,
        parting: &v.parting,
        regions: &v.regions,
    };
    eprintln!(
        "Ω: {} faces, {} vertices, volume {:.3e} m³, area {:.3} m², SDF grid {:?} at {} m",
        v.mesh.face_count(),
        v.mesh.vertex_count(),
        v.sdf.inside_volume(),
        surface_area(&v.mesh),
        v.sdf.grid().dims,
        VOXEL
    );
    for total in [10_000usize, 100_000] {
        let opts = NodeOptions::default().with_target_samples(total);
        let nodes = sample_nodes(&v.mesh, &v.sdf, data, &opts).expect("nodes");
        let r = nodes.radius;
        eprintln!(
            "{total}: r = {:.2} mm, {} volume + {} surface nodes",
            r * 1e3,
            nodes.volume.len(),
            nodes.surface.len()
        );
        let popts = PoissonOptions::default();
        let filter = Filter(&v.sdf);
        let gopts = GraphOptions::default();
        let runs = if std::env::var("SG_SECTIONS").is_ok_and(|v| v == "0") {
            0
        } else {
            15
        };
        let parts: [(&str, (f64, f64)); 5] = [
            (
                "volume Poisson",
                section(runs, || poisson_in_sdf_below(&v.sdf, -0.25 * r, r, &popts)),
            ),
            (
                "surface Poisson",
                section(runs, || poisson_surface(&v.mesh, r, &popts)),
            ),
            (
                "samples (sample_nodes)",
                section(runs, || sample_nodes(&v.mesh, &v.sdf, data, &opts)),
            ),
            (
                "kNN + pruning (build_graph)",
                section(runs, || {
                    build_graph(&nodes.surface, &nodes.volume, &gopts, &filter)
                }),
            ),
            (
                "samples + kNN + pruning",
                section(runs, || {
                    let n = sample_nodes(&v.mesh, &v.sdf, data, &opts).expect("nodes");
                    build_graph(&n.surface, &n.volume, &gopts, &filter)
                }),
            ),
        ];
        for (name, (wall, cpu)) in parts.into_iter().filter(|_| runs > 0) {
            eprintln!("  section {total}: {name:<28} wall {wall:8.2} ms   cpu {cpu:8.2} ms");
        }
        let mut group = c.benchmark_group(format!("sample_graph_{}k", total / 1000));
        group.sample_size(10);
        group.bench_function("inside_volume", |b| {
            b.iter(|| black_box(&v.sdf).inside_volume())
        });
        group.bench_function("surface_area", |b| {
            b.iter(|| surface_area(black_box(&v.mesh)))
        });
        group.bench_function("poisson_volume", |b| {
            b.iter(|| poisson_in_sdf_below(black_box(&v.sdf), -0.25 * r, r, &popts).expect("vol"))
        });
        group.bench_function("poisson_surface", |b| {
            b.iter(|| poisson_surface(black_box(&v.mesh), r, &popts).expect("surf"))
        });
        group.bench_function("samples", |b| {
            b.iter(|| sample_nodes(black_box(&v.mesh), &v.sdf, data, &opts).expect("nodes"))
        });
        group.bench_function("samples_and_graph", |b| {
            b.iter(|| {
                let n = sample_nodes(black_box(&v.mesh), &v.sdf, data, &opts).expect("nodes");
                build_graph(&n.surface, &n.volume, &GraphOptions::default(), &filter)
                    .expect("graph")
            })
        });
        group.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
