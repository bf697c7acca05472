//! Behaviour of the three diffusion stages on synthetic graphs.

use glam::{Quat, Vec3};
use hair_diffuse::{
    DiffusionOptions, EdgeFilter, GraphOptions, KeepAll, SampleGraph, Solver, SurfaceInputs,
    build_graph, diffuse,
};
use hair_mesh::Sym3;
use hair_semantics::Region;
use proptest::prelude::*;
use rand::{RngExt, SeedableRng};

/// A thick spherical shell cap over a "head" of radius `r0`: surface nodes on the inner sphere
/// (scalp) and the outer sphere (observed hair surface), volume nodes in between.
struct Shell {
    surface: Vec<Vec3>,
    volume: Vec<Vec3>,
    inputs: SurfaceInputs,
}

const R0: f32 = 0.10;
const R1: f32 = 0.14;

/// The reference field on the outer surface: hair flowing down the meridians (−Y tangent).
fn meridian_down(p: Vec3) -> Vec3 {
    let n = p.normalize();
    let t = Vec3::NEG_Y - n * n.dot(Vec3::NEG_Y);
    t.normalize_or_zero()
}

fn fibonacci_sphere(n: usize, r: f32, min_y: f32) -> Vec<Vec3> {
    let golden = std::f32::consts::PI * (3.0 - 5f32.sqrt());
    (0..n)
        .map(|i| {
            let y = 1.0 - 2.0 * (i as f32 + 0.5) / n as f32;
            let rad = (1.0 - y * y).sqrt();
            let th = golden * i as f32;
            Vec3::new(rad * th.cos(), y, rad * th.sin()) * r
        })
        .filter(|p| p.y > min_y)
        .collect()
}

fn shell(seed: u64) -> Shell {
    let outer = fibonacci_sphere(1600, R1, 0.02);
    let inner = fibonacci_sphere(800, R0, 0.03);
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    let mut volume = Vec::new();
    while volume.len() < 1500 {
        let p = Vec3::new(
            rng.random_range(-R1..R1),
            rng.random_range(0.02..R1),
            rng.random_range(-R1..R1),
        );
        let l = p.length();
        if l > R0 + 0.004 && l < R1 - 0.004 {
            volume.push(p);
        }
    }
    let mut surface = outer.clone();
    surface.extend(&inner);
    let mut inputs = SurfaceInputs::default();
    for (i, p) in surface.iter().enumerate() {
        let is_outer = i < outer.len();
        let d = meridian_down(*p);
        let observed = is_outer && d != Vec3::ZERO;
        inputs.tensors.push(if observed {
            Sym3::from_direction(d)
        } else {
            Sym3::ZERO
        });
        inputs.confidence.push(if observed { 1.0 } else { 0.0 });
        inputs.parting.push(false);
        inputs.regions.push(if is_outer {
            Region::Loose
        } else {
            Region::Scalp
        });
        inputs.normals.push(p.normalize());
    }
    Shell {
        surface,
        volume,
        inputs,
    }
}

struct OutsideShell;
impl EdgeFilter for OutsideShell {
    fn inside_volume(&self, p: Vec3) -> bool {
        let l = p.length();
        (R0 - 1e-3..=R1 + 1e-3).contains(&l)
    }
}

fn angle_deg(a: Vec3, b: Vec3) -> f32 {
    a.dot(b).clamp(-1.0, 1.0).acos().to_degrees()
}

/// The shell's kNN graph (default options) pruned by `filter`.
fn shell_graph(s: &Shell, filter: &dyn EdgeFilter) -> SampleGraph {
    build_graph(&s.surface, &s.volume, &GraphOptions::default(), filter).unwrap()
}

/// Largest angle (degrees) between `map(a[i])` and `b[i]`.
fn worst_angle(a: &[Vec3], b: &[Vec3], map: impl Fn(Vec3) -> Vec3) -> f32 {
    a.iter()
        .zip(b)
        .map(|(x, y)| angle_deg(map(*x), *y))
        .fold(0.0f32, f32::max)
}

#[test]
fn shell_field_is_oriented_down_and_roots_point_out() {
    let s = shell(1);
    let g = shell_graph(&s, &OutsideShell);
    for solver in [Solver::Cholesky, Solver::default()] {
        let d = diffuse(
            &g,
            &s.inputs,
            &DiffusionOptions::default().with_solver(solver),
        )
        .unwrap();
        let o = &d.stage3.orientations;
        assert_eq!(o.len(), g.len());
        // Every orientation is a unit vector.
        for v in o {
            assert!((v.length() - 1.0).abs() < 1e-4, "{v:?}");
        }
        // Outer surface nodes (not near the pole) point down their meridian.
        let mut errs: Vec<f32> = (0..1600.min(g.surface_count()))
            .filter(|&i| s.inputs.regions[i] == Region::Loose)
            .filter(|&i| s.surface[i].y < 0.8 * R1)
            .map(|i| angle_deg(o[i], meridian_down(s.surface[i])))
            .collect();
        errs.sort_by(f32::total_cmp);
        let mean = errs.iter().sum::<f32>() / errs.len() as f32;
        assert!(mean < 10.0, "{solver:?}: mean outer error {mean}°");
        // Scalp nodes point along their outward normal.
        for (i, oi) in o.iter().enumerate().take(g.surface_count()) {
            if s.inputs.regions[i] == Region::Scalp {
                assert!(angle_deg(*oi, s.inputs.normals[i]) < 2.0);
            }
        }
        // Stage II oriented every non-scalp node and agrees with gravity on the sides.
        assert_eq!(d.stage2.report.fallback, 0);
        // Volume nodes near the scalp point outward more than along the surface flow.
        let near_scalp: Vec<usize> = (g.surface_count()..g.len())
            .filter(|&i| g.positions()[i].length() < R0 + 0.008)
            .collect();
        assert!(!near_scalp.is_empty());
        let outward = near_scalp
            .iter()
            .filter(|&&i| o[i].dot(g.positions()[i].normalize()) > 0.3)
            .count();
        assert!(
            outward * 10 >= near_scalp.len() * 8,
            "{outward}/{}",
            near_scalp.len()
        );
    }
}

#[test]
fn cholesky_and_cg_agree() {
    let s = shell(2);
    let g = shell_graph(&s, &OutsideShell);
    let a = diffuse(
        &g,
        &s.inputs,
        &DiffusionOptions::default().with_solver(Solver::Cholesky),
    )
    .unwrap();
    let b = diffuse(&g, &s.inputs, &DiffusionOptions::default()).unwrap();
    let worst = worst_angle(&a.stage3.orientations, &b.stage3.orientations, |x| x);
    assert!(worst < 0.5, "worst disagreement {worst}°");
    assert!(
        b.stage3.solve.iterations.iter().all(|&it| it < 2000),
        "{:?}",
        b.stage3.solve
    );
}

#[test]
fn constant_field_is_a_fixed_point() {
    // Every surface node observes the same direction: Stage I keeps it everywhere, Stage III
    // (no scalp) reproduces the Stage II orientation everywhere.
    let s = shell(3);
    let d0 = Vec3::new(0.2, -0.9, 0.3).normalize();
    let mut inputs = s.inputs.clone();
    for i in 0..inputs.tensors.len() {
        inputs.tensors[i] = Sym3::from_direction(d0);
        inputs.confidence[i] = 1.0;
        inputs.regions[i] = Region::Loose;
    }
    let g = shell_graph(&s, &KeepAll);
    let d = diffuse(&g, &inputs, &DiffusionOptions::default()).unwrap();
    for v in &d.stage1.directions {
        assert!(v.dot(d0).abs() > 0.99999);
    }
    for v in &d.stage3.orientations {
        assert!(angle_deg(*v, d0) < 0.01, "{v:?}");
    }
    assert_eq!(d.stage2.report.disagree_with_rule, 0);
}

#[test]
fn stage2_flips_nothing_on_a_consistent_field() {
    // A consistent downward field with a gravity rule: every orientation agrees with the
    // observed oriented field, even where |d·g| < seed threshold (polar angle < 30°) and the sign
    // must propagate. The pole itself (polar angle < 18°) is excluded: meridians converge there,
    // so the reference field is singular.
    let s = shell(4);
    let g = shell_graph(&s, &OutsideShell);
    let d = diffuse(&g, &s.inputs, &DiffusionOptions::default()).unwrap();
    for i in 0..g.surface_count() {
        if s.inputs.regions[i] != Region::Loose {
            continue;
        }
        let truth = meridian_down(s.surface[i]);
        if s.surface[i].y > 0.95 * R1 {
            continue;
        }
        let o = d.stage2.orientations[i];
        assert!(o.dot(truth) > 0.0, "node {i} flipped: {o:?} vs {truth:?}");
    }
}

#[test]
fn gathering_flows_toward_and_constrained_away_from_the_interface() {
    // A strip along +Z: gathering for z < 0, constrained for z >= 0 (a tie at z = 0). The
    // direction everywhere is ±Z. Gathering must point toward z = 0 (+Z), constrained away from
    // it (+Z as well): the flow runs through the tie.
    let mut surface = Vec::new();
    for iz in -20..20 {
        for ix in 0..4 {
            surface.push(Vec3::new(ix as f32 * 0.005, 0.0, iz as f32 * 0.005));
        }
    }
    let mut inputs = SurfaceInputs::default();
    for p in &surface {
        inputs.tensors.push(Sym3::from_direction(Vec3::Z));
        inputs.confidence.push(1.0);
        inputs.parting.push(false);
        inputs.regions.push(if p.z < 0.0 {
            Region::Gathering { group: 0 }
        } else {
            Region::Constrained { group: 0 }
        });
        inputs.normals.push(Vec3::Y);
    }
    let g = build_graph(&surface, &[], &GraphOptions::default().with_k(8), &KeepAll).unwrap();
    let d = diffuse(&g, &inputs, &DiffusionOptions::default()).unwrap();
    for o in &d.stage2.orientations {
        assert!(o.dot(Vec3::Z) > 0.99, "{o:?}");
    }
    assert_eq!(d.stage2.report.groups_without_interface, 0);
}

#[test]
fn barrier_edges_are_absent() {
    struct Plane;
    impl EdgeFilter for Plane {
        fn crosses_barrier(&self, p: Vec3, q: Vec3) -> bool {
            p.x.signum() != q.x.signum()
        }
    }
    let s = shell(5);
    let g = shell_graph(&s, &Plane);
    assert!(g.stats().cut_by_barrier > 0);
    for (i, j) in g.edges() {
        assert_eq!(g.positions()[i].x.signum(), g.positions()[j].x.signum());
    }
}

fn rotate_inputs(s: &Shell, q: Quat) -> (Vec<Vec3>, Vec<Vec3>, SurfaceInputs) {
    let surface = s.surface.iter().map(|p| q * *p).collect();
    let volume = s.volume.iter().map(|p| q * *p).collect();
    let mut inputs = s.inputs.clone();
    for (t, p) in inputs.tensors.iter_mut().zip(&s.surface) {
        if *t != Sym3::ZERO {
            *t = Sym3::from_direction(q * meridian_down(*p));
        }
    }
    for n in &mut inputs.normals {
        *n = q * *n;
    }
    (surface, volume, inputs)
}

#[test]
fn rotating_the_inputs_rotates_the_outputs() {
    let s = shell(6);
    let q = Quat::from_euler(glam::EulerRot::XYZ, 0.3, -0.7, 0.2);
    let opts = DiffusionOptions::default().with_solver(Solver::Cholesky);
    let g = shell_graph(&s, &KeepAll);
    let a = diffuse(&g, &s.inputs, &opts).unwrap();
    let (surf, vol, inputs) = rotate_inputs(&s, q);
    let g2 = build_graph(&surf, &vol, &GraphOptions::default(), &KeepAll).unwrap();
    let b = diffuse(&g2, &inputs, &opts.clone().with_gravity(q * Vec3::NEG_Y)).unwrap();
    let worst = worst_angle(&a.stage3.orientations, &b.stage3.orientations, |x| q * x);
    assert!(worst < 0.5, "worst {worst}°");
}

#[test]
fn bad_inputs_are_errors_not_panics() {
    let s = shell(7);
    let g = shell_graph(&s, &KeepAll);
    let mut short = s.inputs.clone();
    short.regions.pop();
    assert!(diffuse(&g, &short, &DiffusionOptions::default()).is_err());
    let mut nan = s.inputs.clone();
    nan.tensors[3] = Sym3([f32::NAN; 6]);
    assert!(diffuse(&g, &nan, &DiffusionOptions::default()).is_err());
    assert!(build_graph(&[Vec3::ZERO], &[], &GraphOptions::default(), &KeepAll).is_err());
    assert!(SampleGraph::from_edges(vec![Vec3::ZERO; 2], 2, &[(0, 5)]).is_err());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    /// Random graphs and random inputs: outputs are finite unit vectors (or zero where no anchor
    /// reaches), Stage I tensors stay PSD-ish with trace ≤ 1.
    #[test]
    fn outputs_are_unit_and_finite(seed in 0u64..10_000, n_s in 4usize..80, n_v in 0usize..80) {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
        let mut p = || Vec3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
        let surface: Vec<Vec3> = (0..n_s).map(|_| p()).collect();
        let volume: Vec<Vec3> = (0..n_v).map(|_| p()).collect();
        let mut inputs = SurfaceInputs::default();
        for i in 0..n_s {
            let d = p();
            let observed = i % 3 != 0;
            inputs.tensors.push(if observed { Sym3::from_direction(d) } else { Sym3::ZERO });
            inputs.confidence.push(if observed { 0.7 } else { 0.0 });
            inputs.parting.push(i % 7 == 0);
            inputs.regions.push(match i % 5 { 0 => Region::Scalp, 1 => Region::Gathering { group: 0 }, 2 => Region::Constrained { group: 0 }, _ => Region::Loose });
            inputs.normals.push(p().normalize_or(Vec3::Y));
        }
        let g = build_graph(&surface, &volume, &GraphOptions::default().with_k(5), &KeepAll).unwrap();
        let d = diffuse(&g, &inputs, &DiffusionOptions::default()).unwrap();
        for t in &d.stage1.tensors {
            prop_assert!(t.0.iter().all(|v| v.is_finite()));
            prop_assert!(t.trace() <= 1.0 + 1e-4);
        }
        for o in &d.stage3.orientations {
            prop_assert!(o.is_finite());
            let l = o.length();
            prop_assert!(l == 0.0 || (l - 1.0).abs() < 1e-4);
        }
        for (i, o) in d.stage2.orientations.iter().enumerate() {
            if inputs.regions[i] != Region::Scalp && d.stage1.directions[i] != Vec3::ZERO {
                prop_assert!((o.length() - 1.0).abs() < 1e-4);
            }
        }
    }
}
