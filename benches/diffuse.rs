//! Sample graph and the three diffusion stages at 10k and 100k nodes (docs/design.md §5 targets:
//! graph ≤ 40 ms / ≤ 0.4 s, all three stages ≤ 30 ms / ≤ 0.4 s).

use criterion::{Criterion, criterion_group, criterion_main};
use glam::Vec3;
use hair_diffuse::Region;
use hair_diffuse::{
    DiffusionOptions, EdgeFilter, EdgeWeights, GraphOptions, Solver, SurfaceInputs, build_graph,
    diffuse,
};
use hair_mesh::Sym3;
use rand::{RngExt, SeedableRng};
use std::hint::black_box;

const R0: f32 = 0.10;
const R1: f32 = 0.14;

fn fibonacci_sphere(n: usize, r: f32) -> Vec<Vec3> {
    let golden = std::f32::consts::PI * (3.0 - 5f32.sqrt());
    (0..n)
        .map(|i| {
            let y = 1.0 - 2.0 * (i as f32 + 0.5) / n as f32;
            let rad = (1.0 - y * y).sqrt();
            let th = golden * i as f32;
            Vec3::new(rad * th.cos(), y, rad * th.sin()) * r
        })
        .filter(|p| p.y > 0.0)
        .collect()
}

struct Shell;
impl EdgeFilter for Shell {
    fn inside_volume(&self, p: Vec3) -> bool {
        let l = p.length();
        (R0 - 1e-3..=R1 + 1e-3).contains(&l) && p.y > -1e-3
    }
}

/// A hair-like shell cap with `total` nodes (30% surface).
fn shell(total: usize) -> (Vec<Vec3>, Vec<Vec3>, SurfaceInputs) {
    let n_surface = total * 3 / 10;
    let outer = fibonacci_sphere(n_surface * 4 / 3, R1);
    let inner = fibonacci_sphere(n_surface * 2 / 3, R0);
    let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
    let mut volume = Vec::new();
    while volume.len() + outer.len() + inner.len() < total {
        let p = Vec3::new(
            rng.random_range(-R1..R1),
            rng.random_range(0.0..R1),
            rng.random_range(-R1..R1),
        );
        if (R0..R1).contains(&p.length()) {
            volume.push(p);
        }
    }
    let mut surface = outer.clone();
    surface.extend(&inner);
    let mut inputs = SurfaceInputs::default();
    for (i, p) in surface.iter().enumerate() {
        let outer_node = i < outer.len();
        let n = p.normalize();
        let d = (Vec3::NEG_Y - n * n.y * -1.0).normalize_or_zero();
        inputs.tensors.push(if outer_node && i % 3 != 0 {
            Sym3::from_direction(d)
        } else {
            Sym3::ZERO
        });
        inputs
            .confidence
            .push(if outer_node && i % 3 != 0 { 0.9 } else { 0.0 });
        inputs.parting.push(false);
        inputs.regions.push(if outer_node {
            Region::Loose
        } else {
            Region::Scalp
        });
        inputs.normals.push(n);
    }
    (surface, volume, inputs)
}

fn bench(c: &mut Criterion) {
    for total in [10_000usize, 100_000] {
        let (surface, volume, inputs) = shell(total);
        let mut group = c.benchmark_group(format!("diffuse_{}k", total / 1000));
        group.sample_size(10);
        group.bench_function("knn_graph_and_pruning", |b| {
            b.iter(|| {
                build_graph(
                    black_box(&surface),
                    &volume,
                    &GraphOptions::default(),
                    &Shell,
                )
                .unwrap()
            })
        });
        let g = build_graph(&surface, &volume, &GraphOptions::default(), &Shell).unwrap();
        // One-shot breakdown (printed once; criterion measures below).
        {
            let opts = DiffusionOptions::default();
            let t = std::time::Instant::now();
            let s1 = hair_diffuse::stage1_surface_directions(&g, &inputs, &opts).unwrap();
            let t1 = t.elapsed();
            let s2 = hair_diffuse::stage2_orient_surface(&g, &inputs, &s1, &opts).unwrap();
            let t2 = t.elapsed();
            let s3 = hair_diffuse::stage3_volume_orientations(&g, &inputs, &s2, &opts).unwrap();
            let t3 = t.elapsed();
            eprintln!(
                "{total} nodes ({} surface, {} edges): stage I {:?} ({:?} it), II {:?}, III {:?} ({:?} it, residuals {:?})",
                g.surface_count(),
                g.edge_count(),
                t1,
                s1.solve.iterations,
                t2 - t1,
                t3 - t2,
                s3.solve.iterations,
                s3.solve
                    .relative_residuals
                    .iter()
                    .map(|r| format!("{r:.1e}"))
                    .collect::<Vec<_>>()
            );
        }
        for (name, solver) in [
            ("stages_jacobi_cg", Solver::default()),
            (
                "stages_jacobi_cg_tol1e-6",
                Solver::JacobiCg {
                    max_iterations: 2000,
                    tolerance: 1e-6,
                },
            ),
            ("stages_cholesky", Solver::Cholesky),
        ] {
            let opts = DiffusionOptions::default().with_solver(solver);
            group.bench_function(name, |b| {
                b.iter(|| diffuse(black_box(&g), &inputs, &opts).unwrap())
            });
        }
        // The paper's w_t = 10 (the default is 1000), for the speed comparison.
        let mut paper_wt = DiffusionOptions::default();
        paper_wt.w_surface = 10.0;
        group.bench_function("stages_jacobi_cg_wt10", |b| {
            b.iter(|| diffuse(black_box(&g), &inputs, &paper_wt).unwrap())
        });
        // The paper's unit edge weights (the default is inverse-square).
        let uniform = DiffusionOptions::default().with_edge_weights(EdgeWeights::Uniform);
        group.bench_function("stages_jacobi_cg_uniform_edges", |b| {
            b.iter(|| diffuse(black_box(&g), &inputs, &uniform).unwrap())
        });
        // The same shell with its outer surface gathering above y = 5 cm and constrained
        // below (a tie group): Stage II's interface rule and Stage III's gathered scalp
        // boundary (kd-tree + hairline distance) run too.
        let mut gathered = inputs.clone();
        for (i, r) in gathered.regions.iter_mut().enumerate() {
            if *r == Region::Loose {
                *r = if surface[i].y > 0.05 {
                    Region::Gathering { group: 0 }
                } else {
                    Region::Constrained { group: 0 }
                };
            }
        }
        let opts = DiffusionOptions::default();
        group.bench_function("stages_jacobi_cg_gathered", |b| {
            b.iter(|| diffuse(black_box(&g), &gathered, &opts).unwrap())
        });
        group.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
