//! Analytic fields, domains and scalps shared by the integration tests.
#![allow(dead_code)]

use glam::{Vec2, Vec3};
use hair_trace::{OrientationField, SampleKind, Scalp};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;

/// Lattice points of spacing `h` inside `min..max` that satisfy `keep`.
pub fn lattice(min: Vec3, max: Vec3, h: f32, keep: impl Fn(Vec3) -> bool) -> Vec<Vec3> {
    let n = ((max - min) / h).floor().as_uvec3();
    let mut out = Vec::new();
    for k in 0..=n.z {
        for j in 0..=n.y {
            for i in 0..=n.x {
                let p = min + Vec3::new(i as f32, j as f32, k as f32) * h;
                if keep(p) {
                    out.push(p);
                }
            }
        }
    }
    out
}

/// Uniform random points in `min..max` satisfying `keep` (rejection), seeded.
pub fn random_points(
    min: Vec3,
    max: Vec3,
    count: usize,
    seed: u64,
    keep: impl Fn(Vec3) -> bool,
) -> Vec<Vec3> {
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    let mut out = Vec::with_capacity(count);
    let mut tries = 0;
    while out.len() < count && tries < count * 1000 {
        tries += 1;
        let u = Vec3::new(rng.random(), rng.random(), rng.random());
        let p = min + (max - min) * u;
        if keep(p) {
            out.push(p);
        }
    }
    out
}

/// A volume field sampling `o(p)` at `points`.
pub fn field_from(points: Vec<Vec3>, o: impl Fn(Vec3) -> Vec3) -> OrientationField {
    let orientations = points.iter().map(|&p| o(p)).collect();
    let kinds = vec![SampleKind::Volume; points.len()];
    OrientationField::new(points, orientations, kinds).expect("valid test field")
}

/// A grid of `n × n` quads on the plane `y = y0`, `x, z ∈ [lo, hi]`, normals +Y, UVs =
/// `(x, z)` mapped affinely to `[0, 1]²`.
pub fn square_scalp(lo: Vec2, hi: Vec2, y0: f32, n: u32) -> Scalp {
    let mut positions = Vec::new();
    let mut uvs = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            let u = i as f32 / n as f32;
            let v = j as f32 / n as f32;
            positions.push(Vec3::new(
                lo.x + (hi.x - lo.x) * u,
                y0,
                lo.y + (hi.y - lo.y) * v,
            ));
            uvs.push(Vec2::new(u, v));
        }
    }
    let mut triangles = Vec::new();
    let idx = |i: u32, j: u32| j * (n + 1) + i;
    for j in 0..n {
        for i in 0..n {
            // Counter-clockwise seen from +Y.
            triangles.push([idx(i, j), idx(i, j + 1), idx(i + 1, j)]);
            triangles.push([idx(i + 1, j), idx(i, j + 1), idx(i + 1, j + 1)]);
        }
    }
    Scalp::new(positions, triangles, None, Some(uvs)).expect("valid square scalp")
}

/// An annulus `r0 ≤ ρ ≤ r1` on `y = 0` (normals +Y, no UVs).
pub fn annulus_scalp(r0: f32, r1: f32, rings: u32, sectors: u32) -> Scalp {
    let mut positions = Vec::new();
    for j in 0..=rings {
        let rho = r0 + (r1 - r0) * j as f32 / rings as f32;
        for i in 0..sectors {
            let phi = std::f32::consts::TAU * i as f32 / sectors as f32;
            positions.push(Vec3::new(rho * phi.cos(), 0.0, rho * phi.sin()));
        }
    }
    let idx = |i: u32, j: u32| j * sectors + (i % sectors);
    let mut triangles = Vec::new();
    for j in 0..rings {
        for i in 0..sectors {
            triangles.push([idx(i, j), idx(i + 1, j), idx(i, j + 1)]);
            triangles.push([idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1)]);
        }
    }
    let normals = vec![Vec3::Y; positions.len()];
    Scalp::new(positions, triangles, Some(normals), None).expect("valid annulus scalp")
}

/// A spherical cap of radius `radius` around the origin, polar angle `0..theta_max` from +Y,
/// outward normals, UVs `(φ/2π, θ/θmax)`.
pub fn cap_scalp(radius: f32, theta_max: f32, rings: u32, sectors: u32) -> Scalp {
    let mut positions = vec![Vec3::Y * radius];
    let mut uvs = vec![Vec2::new(0.0, 0.0)];
    for j in 1..=rings {
        let theta = theta_max * j as f32 / rings as f32;
        for i in 0..sectors {
            let phi = std::f32::consts::TAU * i as f32 / sectors as f32;
            positions.push(
                radius
                    * Vec3::new(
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
    Scalp::new(positions, triangles, Some(normals), Some(uvs)).expect("valid cap scalp")
}

/// Arc length of a polyline.
pub fn polyline_length(points: &[Vec3]) -> f32 {
    points.windows(2).map(|w| w[0].distance(w[1])).sum()
}

/// Angle between two vectors, degrees.
pub fn angle_deg(a: Vec3, b: Vec3) -> f32 {
    a.normalize()
        .dot(b.normalize())
        .clamp(-1.0, 1.0)
        .acos()
        .to_degrees()
}

/// The box Ω `[-0.05, 0.05] × [0, 0.3] × [-0.05, 0.05]` as a signed distance (negative inside;
/// exact inside, the box's outside distance outside).
pub fn box_sdf(p: Vec3) -> f32 {
    let c = Vec3::new(0.0, 0.15, 0.0);
    let h = Vec3::new(0.05, 0.15, 0.05);
    let q = (p - c).abs() - h;
    q.max(Vec3::ZERO).length() + q.max_element().min(0.0)
}

/// Lattice samples (1 cm) filling the box of [`box_sdf`].
pub fn box_samples() -> Vec<Vec3> {
    lattice(
        Vec3::new(-0.05, 0.0, -0.05),
        Vec3::new(0.05, 0.3, 0.05),
        0.01,
        |_| true,
    )
}
