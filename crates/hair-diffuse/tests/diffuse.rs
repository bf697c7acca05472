//! Behaviour of the three diffusion stages on synthetic graphs.

use glam::{Quat, Vec3};
use hair_diffuse::Region;
use hair_diffuse::{
    CoilWrap, DEFAULT_GATHERED_LIFT_DEG, DiffuseError, DiffusionOptions, EdgeFilter, GraphOptions,
    KeepAll, LooseSigns, SampleGraph, ScalpBoundary, Solver, SurfaceInputs, build_graph, diffuse,
    stage1_surface_directions,
};
use hair_mesh::Sym3;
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
/// Stage III orientations of the shell's graph under a scalp boundary.
fn stage3_with(g: &SampleGraph, s: &Shell, b: ScalpBoundary) -> Vec<Vec3> {
    diffuse(
        g,
        &s.inputs,
        &DiffusionOptions::default().with_scalp_boundary(b),
    )
    .unwrap()
    .stage3
    .orientations
}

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

/// The shell with its outer surface gathering above `tie_y` and constrained below (one tie
/// group; the flow runs down the meridians in both, so Stage II orients it down). With `rim`,
/// an unobserved gathering annulus at `y = 0.025` closes the shell's bottom: Ω's rim, where
/// the scalp nodes at the bottom edge have a non-scalp surface node within ~5 mm (a hairline).
fn gathered_shell(seed: u64, tie_y: f32, rim: bool) -> Shell {
    let mut s = shell(seed);
    for (i, p) in s.surface.iter().enumerate() {
        if s.inputs.regions[i] == Region::Loose {
            s.inputs.regions[i] = if p.y > tie_y {
                Region::Gathering { group: 0 }
            } else {
                Region::Constrained { group: 0 }
            };
        }
    }
    if rim {
        for ir in 0..9 {
            let rad = R0 + (R1 - R0) * ir as f32 / 8.0;
            let count = (std::f32::consts::TAU * rad / 0.005) as usize;
            for k in 0..count {
                let a = std::f32::consts::TAU * k as f32 / count as f32;
                s.surface
                    .push(Vec3::new(rad * a.cos(), 0.025, rad * a.sin()));
                s.inputs.tensors.push(Sym3::ZERO);
                s.inputs.confidence.push(0.0);
                s.inputs.parting.push(false);
                s.inputs.regions.push(Region::Gathering { group: 0 });
                s.inputs.normals.push(Vec3::NEG_Y);
            }
        }
    }
    s
}

/// Region of the outer surface node nearest to `p`.
fn region_above(s: &Shell, p: Vec3) -> Region {
    let (k, _) = s
        .surface
        .iter()
        .enumerate()
        .filter(|(k, _)| s.inputs.regions[*k] != Region::Scalp)
        .map(|(k, q)| (k, q.distance(p)))
        .fold((0, f32::INFINITY), |a, b| if b.1 < a.1 { b } else { a });
    s.inputs.regions[k]
}

#[test]
fn gathered_scalp_lies_along_the_flow_and_loose_scalp_keeps_its_normal() {
    let s = gathered_shell(3, 0.05, false);
    let g = shell_graph(&s, &OutsideShell);
    let m = g.surface_count();
    let pos = g.positions();
    let run = |b: ScalpBoundary| stage3_with(&g, &s, b);
    let paper = run(ScalpBoundary::Normal);
    let ours = run(ScalpBoundary::default());
    assert_eq!(
        DiffusionOptions::default().scalp_boundary,
        ScalpBoundary::default()
    );
    let lift = DEFAULT_GATHERED_LIFT_DEG;
    let (mut gathered, mut other) = (0, 0);
    for i in 0..m {
        if s.inputs.regions[i] != Region::Scalp {
            continue;
        }
        let n = s.inputs.normals[i];
        // The paper: every scalp node along its normal.
        assert!(angle_deg(paper[i], n) < 2.0, "node {i}: {:?}", paper[i]);
        if matches!(region_above(&s, pos[i]), Region::Gathering { .. }) {
            // No hairline in this shell (uniformly 4 cm thick): the target is the flow
            // above, lifted by `lift` out of the tangent plane.
            gathered += 1;
            let elevation = 90.0 - angle_deg(ours[i], n);
            assert!(
                (elevation - lift).abs() < 3.0,
                "node {i}: elevation {elevation}°"
            );
            if pos[i].y < 0.8 * R0 {
                // Away from the pole (where "down the meridian" is undefined).
                assert!(
                    ours[i].dot(Vec3::NEG_Y) > 0.0,
                    "node {i} points up: {:?}",
                    ours[i]
                );
            }
        } else {
            other += 1;
            assert!(angle_deg(ours[i], n) < 2.0, "node {i}: {:?}", ours[i]);
        }
    }
    assert!(
        gathered > 200 && other > 10,
        "{gathered} gathered, {other} other"
    );
    // Volume nodes just above gathered scalp follow the surface flow instead of rising.
    let near: Vec<usize> = (m..g.len())
        .filter(|&i| pos[i].length() < R0 + 0.01 && pos[i].y > 0.06 && pos[i].y < 0.8 * R0)
        .collect();
    assert!(near.len() > 20, "{}", near.len());
    let mean = |o: &[Vec3]| {
        near.iter()
            .map(|&i| angle_deg(o[i], meridian_down(pos[i])))
            .sum::<f32>()
            / near.len() as f32
    };
    let (e_paper, e_ours) = (mean(&paper), mean(&ours));
    assert!(e_ours < 20.0, "gathered boundary: {e_ours}° from the flow");
    assert!(
        e_paper > e_ours + 20.0,
        "paper {e_paper}° vs ours {e_ours}°"
    );
}

#[test]
fn gathered_scalp_rises_at_the_hairline() {
    let s = gathered_shell(4, 0.03, true);
    let g = shell_graph(&s, &OutsideShell);
    let run = |rim: f32| {
        let b = ScalpBoundary::Gathered {
            lift_deg: DEFAULT_GATHERED_LIFT_DEG,
            hairline_rim: rim,
            root_length: 0.02,
        };
        stage3_with(&g, &s, b)
    };
    let gathered_scalp: Vec<usize> = (0..g.surface_count())
        .filter(|&i| {
            s.inputs.regions[i] == Region::Scalp
                && matches!(region_above(&s, g.positions()[i]), Region::Gathering { .. })
        })
        .collect();
    let elevation = |o: &[Vec3], i: usize| 90.0 - angle_deg(o[i], s.inputs.normals[i]);
    // A rim wider than the shell's 4 cm: every scalp node is on the hairline (distance 0), so
    // every target is the normal.
    let o = run(0.05);
    for &i in &gathered_scalp {
        assert!(elevation(&o, i) > 88.0, "node {i}: {}°", elevation(&o, i));
    }
    // The default rim finds the annulus: elevation falls from 90° at the bottom edge (the
    // scalp nodes there are ~12 mm apart, so the lowest band averages ~35°) to the lift a few
    // root lengths up.
    let o = run(hair_diffuse::DEFAULT_HAIRLINE_RIM);
    let mean = |sel: &dyn Fn(f32) -> bool| {
        let v: Vec<f32> = gathered_scalp
            .iter()
            .filter(|&&i| sel(g.positions()[i].y))
            .map(|&i| elevation(&o, i))
            .collect();
        assert!(v.len() > 20, "{} nodes", v.len());
        v.iter().sum::<f32>() / v.len() as f32
    };
    let low = mean(&|y| y < 0.04);
    let high = mean(&|y| y > 0.09);
    assert!(
        low > 30.0 && low > high + 20.0,
        "near the hairline {low}°, far {high}°"
    );
    assert!(high < DEFAULT_GATHERED_LIFT_DEG + 8.0, "far {high}°");
}

#[test]
fn bad_scalp_boundary_is_an_error() {
    let s = gathered_shell(5, 0.05, false);
    let g = shell_graph(&s, &OutsideShell);
    for (lift_deg, hairline_rim, root_length) in [
        (-1.0, 0.008, 0.02),
        (91.0, 0.008, 0.02),
        (f32::NAN, 0.008, 0.02),
        (10.0, -0.001, 0.02),
        (10.0, 0.008, 0.0),
        (10.0, 0.008, f32::INFINITY),
    ] {
        let b = ScalpBoundary::Gathered {
            lift_deg,
            hairline_rim,
            root_length,
        };
        let r = diffuse(
            &g,
            &s.inputs,
            &DiffusionOptions::default().with_scalp_boundary(b),
        );
        assert!(
            matches!(r, Err(hair_diffuse::DiffuseError::InvalidOption { .. })),
            "{b:?}: {r:?}"
        );
    }
}

#[test]
fn options_round_trip_through_serde() {
    let o = DiffusionOptions::default();
    let j = serde_json::to_string(&o).unwrap();
    let back: DiffusionOptions = serde_json::from_str(&j).unwrap();
    assert_eq!(back, o);
    // Older configs without the field get the default; the paper's boundary is selectable.
    let old: DiffusionOptions = serde_json::from_str(r#"{"w_scalp": 1e6}"#).unwrap();
    assert_eq!(old.scalp_boundary, ScalpBoundary::default());
    let paper: DiffusionOptions =
        serde_json::from_str(r#"{"scalp_boundary": {"kind": "normal"}}"#).unwrap();
    assert_eq!(paper.scalp_boundary, ScalpBoundary::Normal);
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
    let (g, inputs) = tie_strip(|_| Vec3::Z);
    let d = diffuse(&g, &inputs, &DiffusionOptions::default()).unwrap();
    for o in &d.stage2.orientations {
        assert!(o.dot(Vec3::Z) > 0.99, "{o:?}");
    }
    assert_eq!(d.stage2.report.groups_without_interface, 0);
}

/// A flat bun: gathering hair on an annulus `ρ ∈ [40, 80] mm` flowing radially inward to a
/// constrained annulus `ρ ∈ [15, 40) mm` whose hair goes round (`θ̂`, a closed coil); the
/// rule "away from the interface" (inward) is perpendicular to the coil everywhere.
fn flat_bun() -> (SampleGraph, SurfaceInputs) {
    let mut surface = Vec::new();
    let mut inputs = SurfaceInputs::default();
    for ix in -27..=27 {
        for iy in -27..=27 {
            let p = Vec3::new(ix as f32 * 0.003, iy as f32 * 0.003, 0.0);
            let rho = p.length();
            if !(0.015..=0.08).contains(&rho) {
                continue;
            }
            let radial = p / rho;
            let (dir, region) = if rho < 0.04 {
                (Vec3::Z.cross(radial), Region::Constrained { group: 0 })
            } else {
                (-radial, Region::Gathering { group: 0 })
            };
            surface.push(p);
            inputs.tensors.push(Sym3::from_direction(dir));
            inputs.confidence.push(1.0);
            inputs.parting.push(false);
            inputs.regions.push(region);
            inputs.normals.push(Vec3::Z);
        }
    }
    let g = build_graph(&surface, &[], &GraphOptions::default().with_k(8), &KeepAll).unwrap();
    (g, inputs)
}

#[test]
fn a_closed_coil_gets_one_wrap_and_reverse_flips_only_it() {
    let (g, inputs) = flat_bun();
    let pos = g.positions();
    let wrap = |o: &[Vec3]| -> (usize, usize) {
        // (coil nodes going counter-clockwise about +Z, clockwise)
        let mut n = (0, 0);
        for (i, r) in inputs.regions.iter().enumerate() {
            if matches!(r, Region::Constrained { .. }) {
                if Vec3::Z.cross(pos[i]).dot(o[i]) > 0.0 {
                    n.0 += 1;
                } else {
                    n.1 += 1;
                }
            }
        }
        n
    };
    let auto = diffuse(&g, &inputs, &DiffusionOptions::default()).unwrap();
    let rev = diffuse(
        &g,
        &inputs,
        &DiffusionOptions::default().with_coil_wrap(CoilWrap::Reverse),
    )
    .unwrap();
    let coil = inputs
        .regions
        .iter()
        .filter(|r| matches!(r, Region::Constrained { .. }))
        .count();
    assert!(coil > 300, "{coil}");
    let (a, r) = (&auto.stage2.orientations, &rev.stage2.orientations);
    let (ccw, cw) = wrap(a);
    assert!(
        ccw == coil || cw == coil,
        "the coil fragments: {ccw} ccw, {cw} cw"
    );
    // No seam: no coil edge joins opposing orientations.
    for (i, j) in g.edges() {
        if matches!(inputs.regions[i], Region::Constrained { .. })
            && matches!(inputs.regions[j], Region::Constrained { .. })
        {
            assert!(a[i].dot(a[j]) > 0.0, "seam at {i}–{j}");
        }
    }
    // Reverse flips exactly the coil; the gathering hair points inward either way.
    for i in 0..g.surface_count() {
        let inward = -pos[i].normalize();
        match inputs.regions[i] {
            Region::Constrained { .. } => assert!(a[i].dot(r[i]) < -0.999, "{i}"),
            _ => {
                assert!(a[i].dot(r[i]) > 0.999, "{i}");
                assert!(a[i].dot(inward) > 0.99, "{i}: {:?}", a[i]);
            }
        }
    }
    for d in [&auto, &rev] {
        let rep = &d.stage2.report;
        assert_eq!(rep.coil_pieces, 1, "{rep:?}");
        assert_eq!(rep.constrained_by_piece, coil, "{rep:?}");
        assert!(rep.piece_coherence[0] < 0.1, "{rep:?}");
    }
}

#[test]
fn a_tail_is_one_decisive_piece() {
    // The strip of `gathering_flows_toward_…`: the constrained half is one piece voting ~1.
    let (g, inputs) = tie_strip(|_| Vec3::Z);
    for wrap in [CoilWrap::Auto, CoilWrap::Reverse] {
        let d = diffuse(
            &g,
            &inputs,
            &DiffusionOptions::default().with_coil_wrap(wrap),
        )
        .unwrap();
        let rep = &d.stage2.report;
        assert_eq!((rep.constrained_pieces, rep.coil_pieces), (1, 0), "{rep:?}");
        assert!(rep.piece_coherence[0] > 0.85, "{rep:?}"); // 0.91 observed
        assert_eq!(rep.constrained_by_piece, 80, "{rep:?}");
        assert!(d.stage2.orientations.iter().all(|o| o.z > 0.99));
    }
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

/// A strip of 4 × 40 surface nodes (5 mm apart) along Z in the plane y = 0: gathering for
/// z < 0, constrained for z ≥ 0 (a tie at z = 0), normals +Y, full confidence, the observed
/// direction `dir(p)` per node; kNN graph with k = 8.
fn tie_strip(dir: impl Fn(Vec3) -> Vec3) -> (SampleGraph, SurfaceInputs) {
    let mut surface = Vec::new();
    for iz in -20..20 {
        for ix in 0..4 {
            surface.push(Vec3::new(ix as f32 * 0.005, 0.0, iz as f32 * 0.005));
        }
    }
    let mut inputs = SurfaceInputs::default();
    for p in &surface {
        inputs.tensors.push(Sym3::from_direction(dir(*p)));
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
    (g, inputs)
}

/// The tie strip of `gathering_flows_toward_…` (flow +Z, tie between z = −5 mm and z = 0)
/// with the observations of the two rows at the tie corrupted to ±X at full confidence (an
/// estimated surface field at a tie).
fn corrupted_tie_strip() -> (SampleGraph, SurfaceInputs) {
    tie_strip(|p| {
        if (-0.0051..=0.0001).contains(&p.z) {
            Vec3::X
        } else {
            Vec3::Z
        }
    })
}

#[test]
fn interface_trust_lets_neighbours_override_bad_observations_at_the_tie() {
    let (g, inputs) = corrupted_tie_strip();
    let pos = g.positions();
    let off = stage1_surface_directions(&g, &inputs, &DiffusionOptions::default()).unwrap();
    let on = stage1_surface_directions(
        &g,
        &inputs,
        &DiffusionOptions::default().with_interface_trust_radius(0.03),
    )
    .unwrap();
    let (mut bad, mut far) = (0, 0);
    for (i, p) in pos.iter().enumerate().take(g.surface_count()) {
        let z = p.z.abs();
        if (-0.0051..=0.0001).contains(&p.z) {
            bad += 1;
            // Off (the default): the full-confidence observation wins.
            assert!(off.directions[i].dot(Vec3::X).abs() > 0.99, "{i}");
            // On: the well-observed hair on both sides decides.
            let c = on.directions[i].dot(Vec3::Z).abs();
            assert!(c > 0.9, "{i} at z = {z}: |d·z| = {c}");
        } else if z >= 0.03 {
            far += 1;
            // Outside the radius (3 cm) observations stay anchored.
            assert!(on.directions[i].dot(Vec3::Z).abs() > 0.999, "{i}");
        }
    }
    assert_eq!(bad, 8);
    assert!(far > 40, "{far}");
    // Radius 0 is exactly the default.
    let zero = stage1_surface_directions(
        &g,
        &inputs,
        &DiffusionOptions::default().with_interface_trust_radius(0.0),
    )
    .unwrap();
    assert_eq!(zero.tensors, off.tensors);
    // Everything downstream still orients the flow through the tie.
    let d = diffuse(
        &g,
        &inputs,
        &DiffusionOptions::default().with_interface_trust_radius(0.03),
    )
    .unwrap();
    for o in &d.stage2.orientations {
        assert!(o.z > 0.9, "{o:?}");
    }
}

#[test]
fn bad_interface_trust_is_an_error() {
    let (g, inputs) = corrupted_tie_strip();
    for (radius, floor) in [(-0.01, 1e-6), (f32::NAN, 1e-6), (0.02, 0.0), (0.02, 2.0)] {
        let mut o = DiffusionOptions::default().with_interface_trust_radius(radius);
        o.interface_trust_floor = floor;
        let e = stage1_surface_directions(&g, &inputs, &o);
        assert!(
            matches!(e, Err(DiffuseError::InvalidOption { .. })),
            "{radius} {floor}: {e:?}"
        );
    }
}

/// Loose hair leaning 64° from gravity (`|d·g| = 0.44`, below the seed threshold) with one
/// rising arc (`d·g = −0.54`): flow along +X everywhere (`|lean·rise| = 0.52`, above the
/// piece agreement).
fn leaning_loose_strip() -> (SampleGraph, SurfaceInputs, Vec<Vec3>) {
    let lean = Vec3::new(64f32.to_radians().sin(), -64f32.to_radians().cos(), 0.0);
    let rise = Vec3::new(33f32.to_radians().cos(), 33f32.to_radians().sin(), 0.0);
    let mut surface = Vec::new();
    let mut truth = Vec::new();
    for ix in 0..40 {
        for iz in 0..3 {
            surface.push(Vec3::new(ix as f32 * 0.005, 0.0, iz as f32 * 0.005));
            truth.push(if (18..22).contains(&ix) { rise } else { lean });
        }
    }
    let mut inputs = SurfaceInputs::default();
    for t in &truth {
        inputs.tensors.push(Sym3::from_direction(*t));
        inputs.confidence.push(1.0);
        inputs.parting.push(false);
        inputs.regions.push(Region::Loose);
        inputs.normals.push(Vec3::Z);
    }
    let g = build_graph(&surface, &[], &GraphOptions::default().with_k(8), &KeepAll).unwrap();
    (g, inputs, truth)
}

#[test]
fn loose_piece_vote_survives_a_rising_arc_that_misleads_the_seeds() {
    let (g, inputs, truth) = leaning_loose_strip();
    let n = g.surface_count();
    let agree = |o: &[Vec3]| (0..n).filter(|&i| o[i].dot(truth[i]) > 0.99).count();
    let seeds = diffuse(&g, &inputs, &DiffusionOptions::default()).unwrap();
    let vote = diffuse(
        &g,
        &inputs,
        &DiffusionOptions::default().with_loose_signs(LooseSigns::PieceVote),
    )
    .unwrap();
    // The paper's seeds: only the rising arc is decisive, and it points the whole strip
    // backwards.
    assert_eq!(agree(&seeds.stage2.orientations), 0);
    assert_eq!(seeds.stage2.report.seeds, 12);
    // The piece's gravity vote (108 × 0.44 against 12 × 0.54) orients it along the flow.
    assert_eq!(agree(&vote.stage2.orientations), n);
    assert_eq!(vote.stage2.report.loose_pieces, 1);
    assert_eq!(vote.stage2.report.constrained_by_piece, n);
}

#[test]
fn loose_piece_vote_flips_nothing_on_hanging_hair() {
    let s = shell(3);
    let g = shell_graph(&s, &KeepAll);
    let opts = DiffusionOptions::default().with_loose_signs(LooseSigns::PieceVote);
    let d = diffuse(&g, &s.inputs, &opts).unwrap();
    let base = diffuse(&g, &s.inputs, &DiffusionOptions::default()).unwrap();
    let mut checked = 0;
    for i in 0..g.surface_count() {
        let truth = meridian_down(s.surface[i]);
        if s.inputs.regions[i] != Region::Loose || s.surface[i].y > 0.95 * R1 {
            continue;
        }
        checked += 1;
        assert!(d.stage2.orientations[i].dot(truth) > 0.0, "{i}");
        assert!(
            d.stage2.orientations[i].dot(base.stage2.orientations[i]) > 0.999,
            "{i}"
        );
    }
    assert!(checked > 500, "{checked}");
}
