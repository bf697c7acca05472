//! Normals, vertex areas and principal curvatures on spheres and cylinders with known values.

use glam::{Quat, Vec3};
use hair_mesh::differential::{self, VertexArea};
use hair_mesh::primitives::{cylinder, icosphere};
use hair_mesh::{TriMesh, Validation};
use proptest::prelude::*;

fn total_area(m: &TriMesh) -> f64 {
    differential::face_double_areas(m)
        .iter()
        .map(|&a| a as f64 / 2.0)
        .sum()
}

#[test]
fn sphere_normals_and_areas() {
    let r = 0.1;
    let m = icosphere(r, 3);
    let area_weighted = differential::vertex_normals(&m);
    let max_weighted = differential::vertex_normals_max(&m);
    for ((p, n), nm) in m.positions().iter().zip(&area_weighted).zip(&max_weighted) {
        let radial = p.normalize();
        assert!(
            radial.dot(*n) > 1f32.to_radians().cos(),
            "area-weighted normal off by > 1°"
        );
        assert!(
            radial.dot(*nm) > 0.05f32.to_radians().cos(),
            "Max normal off by > 0.05°"
        );
    }
    for (f, fnrm) in differential::face_normals(&m).iter().enumerate() {
        let c = m.face_positions(f).iter().copied().sum::<Vec3>() / 3.0;
        assert!(c.normalize().dot(*fnrm) > 0.99);
    }
    let area = total_area(&m);
    // A subdivided icosahedron approaches 4πr² from below.
    let sphere = 4.0 * std::f64::consts::PI * (r as f64).powi(2);
    assert!(area < sphere && area > 0.98 * sphere, "{area} vs {sphere}");
    for kind in [VertexArea::Barycentric, VertexArea::MixedVoronoi] {
        let va = differential::vertex_areas(&m, kind);
        let sum: f64 = va.iter().map(|&a| a as f64).sum();
        assert!(
            (sum - area).abs() < 1e-6 * area,
            "{kind:?}: {sum} vs {area}"
        );
        assert!(va.iter().all(|&a| a > 0.0));
    }
}

#[test]
fn mixed_voronoi_of_an_obtuse_triangle() {
    let p = vec![
        Vec3::ZERO,
        Vec3::new(4.0, 0.0, 0.0),
        Vec3::new(2.0, 0.5, 0.0),
    ];
    let m = TriMesh::new(p, vec![[0, 1, 2]], Validation::Strict)
        .unwrap()
        .0;
    let a = differential::vertex_areas(&m, VertexArea::MixedVoronoi);
    // Area 1; obtuse corner 2 gets 1/2, the others 1/4.
    assert!((a[2] - 0.5).abs() < 1e-6 && (a[0] - 0.25).abs() < 1e-6 && (a[1] - 0.25).abs() < 1e-6);
    // Right isosceles triangle: Voronoi areas 1/4, 1/4 at the legs' ends... (area 1/2):
    // the right-angle corner gets (1·cot45 + 1·cot45)/8 = 1/4, the others 1/8.
    let p = vec![Vec3::ZERO, Vec3::X, Vec3::Y];
    let m = TriMesh::new(p, vec![[0, 1, 2]], Validation::Strict)
        .unwrap()
        .0;
    let a = differential::vertex_areas(&m, VertexArea::MixedVoronoi);
    assert!(
        (a[0] - 0.25).abs() < 1e-6 && (a[1] - 0.125).abs() < 1e-6,
        "{a:?}"
    );
}

#[test]
fn sphere_curvature_is_one_over_r() {
    let r = 0.1f32;
    let m = icosphere(r, 4);
    let c = differential::principal_curvatures(&m);
    let k = 1.0 / r;
    let mut worst = 0.0f32;
    for v in 0..m.vertex_count() {
        assert!(c.k_max[v] >= c.k_min[v]);
        worst = worst
            .max((c.k_max[v] - k).abs() / k)
            .max((c.k_min[v] - k).abs() / k);
        let n = c.normals[v];
        assert!(c.dir_max[v].dot(n).abs() < 1e-4 && c.dir_min[v].dot(n).abs() < 1e-4);
        assert!((c.dir_max[v].length() - 1.0).abs() < 1e-5);
        assert!(c.dir_max[v].dot(c.dir_min[v]).abs() < 1e-4);
    }
    assert!(worst < 0.01, "worst relative error {worst}");
}

#[test]
fn cylinder_min_direction_is_the_axis() {
    let r = 0.05f32;
    let m = cylinder(r, 0.2, 48, 20);
    let c = differential::principal_curvatures(&m);
    let segs = 48;
    let mut checked = 0;
    for v in 0..m.vertex_count() {
        let ring = v / segs;
        if ring == 0 || ring == 20 {
            continue; // boundary rings: one-sided estimates
        }
        let axis_cos = c.dir_min[v].dot(Vec3::Y).abs();
        assert!(
            axis_cos > 3f32.to_radians().cos(),
            "vertex {v}: {}°",
            axis_cos.acos().to_degrees()
        );
        assert!(
            (c.k_max[v] * r - 1.0).abs() < 0.03,
            "k_max·r = {}",
            c.k_max[v] * r
        );
        assert!(
            (c.k_min[v] * r).abs() < 0.03,
            "k_min·r = {}",
            c.k_min[v] * r
        );
        checked += 1;
    }
    assert_eq!(checked, 19 * 48);
}

#[test]
fn inward_normals_flip_the_sign() {
    let (p, t, _) = icosphere(1.0, 3).into_parts();
    let t: Vec<[u32; 3]> = t.iter().map(|f| [f[0], f[2], f[1]]).collect();
    let m = TriMesh::new(p, t, Validation::Strict).unwrap().0;
    let c = differential::principal_curvatures(&m);
    assert!(c.k_max.iter().all(|&k| (k + 1.0).abs() < 0.05));
}

/// A torus around +Y with major radius `big` and minor radius `small`; returns the mesh and the
/// tube angle θ of every vertex (θ = 0 on the outer equator).
fn torus(big: f32, small: f32, nu: u32, nv: u32) -> (TriMesh, Vec<f32>) {
    let mut p = Vec::new();
    let mut theta = Vec::new();
    for j in 0..nv {
        let th = std::f32::consts::TAU * j as f32 / nv as f32;
        for i in 0..nu {
            let ph = std::f32::consts::TAU * i as f32 / nu as f32;
            let rr = big + small * th.cos();
            p.push(Vec3::new(rr * ph.cos(), small * th.sin(), -rr * ph.sin()));
            theta.push(th);
        }
    }
    let mut t = Vec::new();
    for j in 0..nv {
        for i in 0..nu {
            let a = j * nu + i;
            let b = j * nu + (i + 1) % nu;
            let c = ((j + 1) % nv) * nu + i;
            let d = ((j + 1) % nv) * nu + (i + 1) % nu;
            t.push([a, b, d]);
            t.push([a, d, c]);
        }
    }
    (TriMesh::new(p, t, Validation::Strict).unwrap().0, theta)
}

#[test]
fn torus_curvatures_match_the_analytic_values() {
    // Outward normals: k_tube = 1/r everywhere; k_ring = cos θ / (R + r cos θ), negative on
    // the inner side (a saddle there).
    let (big, small) = (0.3f32, 0.1f32);
    let (m, theta) = torus(big, small, 120, 60);
    let c = differential::principal_curvatures(&m);
    let mut worst = 0.0f32;
    for (v, th) in theta.iter().enumerate() {
        let k_tube = 1.0 / small;
        let k_ring = th.cos() / (big + small * th.cos());
        worst = worst
            .max((c.k_max[v] - k_tube).abs() / k_tube)
            .max((c.k_min[v] - k_ring).abs() / k_tube);
        // dir_min runs around the ring: horizontal (orthogonal to +Y) on the torus.
        assert!(
            c.dir_min[v].y.abs() < 0.05,
            "vertex {v}: dir_min {}",
            c.dir_min[v]
        );
    }
    assert!(worst < 0.02, "worst error relative to 1/r: {worst}");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 16, ..ProptestConfig::default() })]

    /// Rotating and scaling a cylinder moves the directions with it and scales curvature by 1/s.
    #[test]
    fn curvature_is_equivariant(
        axis in prop::array::uniform3(-1.0f32..1.0),
        angle in 0.0f32..std::f32::consts::TAU,
        scale in 0.1f32..10.0,
    ) {
        let axis = Vec3::from(axis);
        prop_assume!(axis.length() > 0.1);
        let q = Quat::from_axis_angle(axis.normalize(), angle);
        let base = cylinder(1.0, 3.0, 24, 8);
        let mut m = base.clone();
        m.transform(|p| q * (p * scale), None);
        let c0 = differential::principal_curvatures(&base);
        let c = differential::principal_curvatures(&m);
        for v in 24..24 * 8 {
            prop_assert!((c.k_max[v] * scale - c0.k_max[v]).abs() < 1e-2 * c0.k_max[v].abs().max(1.0));
            prop_assert!((c.dir_min[v].dot(q * c0.dir_min[v])).abs() > 0.999);
        }
    }
}
