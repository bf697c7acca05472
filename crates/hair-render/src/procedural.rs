//! Deterministic procedural geometry for tests and benchmarks: a head-sized ellipsoid with
//! sculpted strand grooves, and strands flowing over it.
//!
//! Not ground truth for any stage (that is `hair-synth`'s job): these exist so the renderer can
//! be tested and benchmarked without fixtures.

use glam::Vec3;
use hair_mesh::{TriMesh, Validation, VertexAttributes};

/// Semi-axes of the procedural head `(x, y, z)`.
///
/// # Units
/// Metres.
pub const HEAD_RADII: Vec3 = Vec3::new(0.095, 0.115, 0.105);

/// `splitmix64`: a tiny deterministic hash used for jitter.
pub fn splitmix64(mut x: u64) -> u64 {
    x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    x ^ (x >> 31)
}

/// A uniform value in `[0, 1)` from a hash of `seed` and `i`.
pub fn unit_hash(seed: u64, i: u64) -> f32 {
    (splitmix64(seed ^ splitmix64(i)) >> 40) as f32 / (1u64 << 24) as f32
}

/// The groove profile's radial scale at polar angle `theta` (from +Y) and azimuth `phi` (from
/// +Z toward +X): `1 − depth·g(θ, φ)·(1 − |sin(k φ / 2)|^0.4)`, `k = grooves`; `g` fades the
/// grooves in near the crown and is zero on the face (front, below the forehead).
pub fn groove_scale(theta: f32, phi: f32, grooves: u32, depth: f32) -> f32 {
    let t = theta / std::f32::consts::PI;
    let smooth = |a: f32, b: f32, x: f32| {
        let s = ((x - a) / (b - a)).clamp(0.0, 1.0);
        s * s * (3.0 - 2.0 * s)
    };
    let crown = smooth(0.04, 0.2, t);
    // Face: front (|phi| < 55°) and below t = 0.38.
    let front = 1.0 - smooth(0.75, 1.05, phi.cos().acos().abs().min(std::f32::consts::PI));
    let face = front * smooth(0.3, 0.38, t);
    let g = crown * (1.0 - face);
    let s = (0.5 * grooves as f32 * phi).sin().abs().powf(0.4);
    1.0 - depth * g * (1.0 - s)
}

/// A closed, consistently oriented (outward) UV-sphere head with grooves running from the
/// crown downward, `2 · n_lon · (n_lat − 1)` faces, with area-weighted vertex normals.
/// `grooves` grooves around, each `depth` (relative radius, e.g. 0.03) deep. Centre at the
/// origin, radii [`HEAD_RADII`].
///
/// `n_lat ≥ 2`, `n_lon ≥ 3` (smaller values are raised to these).
pub fn grooved_head(n_lat: u32, n_lon: u32, grooves: u32, depth: f32) -> TriMesh {
    let n_lat = n_lat.max(2);
    let n_lon = n_lon.max(3);
    let mut p = Vec::with_capacity((n_lat as usize - 1) * n_lon as usize + 2);
    let point = |theta: f32, phi: f32| {
        let s = groove_scale(theta, phi, grooves, depth);
        let dir = Vec3::new(
            theta.sin() * phi.sin(),
            theta.cos(),
            theta.sin() * phi.cos(),
        );
        dir * HEAD_RADII * s
    };
    p.push(point(0.0, 0.0));
    for i in 1..n_lat {
        let theta = std::f32::consts::PI * i as f32 / n_lat as f32;
        for j in 0..n_lon {
            let phi = std::f32::consts::TAU * j as f32 / n_lon as f32 - std::f32::consts::PI;
            p.push(point(theta, phi));
        }
    }
    let south = p.len() as u32;
    p.push(point(std::f32::consts::PI, 0.0));
    let ring = |i: u32, j: u32| 1 + (i - 1) * n_lon + (j % n_lon);
    let mut t = Vec::with_capacity(2 * n_lon as usize * (n_lat as usize - 1));
    for j in 0..n_lon {
        t.push([0, ring(1, j), ring(1, j + 1)]);
    }
    for i in 1..n_lat - 1 {
        for j in 0..n_lon {
            let (a, b, c, d) = (
                ring(i, j),
                ring(i, j + 1),
                ring(i + 1, j),
                ring(i + 1, j + 1),
            );
            t.push([a, d, b]);
            t.push([a, c, d]);
        }
    }
    for j in 0..n_lon {
        t.push([south, ring(n_lat - 1, j + 1), ring(n_lat - 1, j)]);
    }
    let mut n = vec![Vec3::ZERO; p.len()];
    for f in &t {
        let [a, b, c] = f.map(|i| p[i as usize]);
        let fnrm = (b - a).cross(c - a);
        for &i in f {
            n[i as usize] += fnrm;
        }
    }
    let n = n.into_iter().map(|v| v.normalize_or(Vec3::Y)).collect();
    TriMesh::with_attributes(
        p,
        t,
        VertexAttributes {
            normals: Some(n),
            ..Default::default()
        },
        Validation::Clean,
    )
    .expect("the procedural head is valid by construction")
    .0
}

/// `n_strands` strands of `n_points` points each flowing over the procedural head: roots spread
/// over the scalp (polar angle < 0.45π, hashed from `seed`), each following its meridian
/// downward at 2–5 % above the surface with a slight wave, length about 0.25 m.
/// Returns `(points, offsets)` in CSR form: strand `i` is `points[offsets[i]..offsets[i + 1]]`.
pub fn strands_on_head(n_strands: usize, n_points: usize, seed: u64) -> (Vec<Vec3>, Vec<usize>) {
    let n_points = n_points.max(2);
    let mut points = Vec::with_capacity(n_strands * n_points);
    let mut offsets = Vec::with_capacity(n_strands + 1);
    offsets.push(0);
    for s in 0..n_strands as u64 {
        let u = unit_hash(seed, 3 * s);
        let v = unit_hash(seed, 3 * s + 1);
        let w = unit_hash(seed, 3 * s + 2);
        let theta0 = (1.0 - u * (1.0 - (0.45 * std::f32::consts::PI).cos())).acos();
        let phi0 = std::f32::consts::TAU * v - std::f32::consts::PI;
        let length = 0.2 + 0.1 * w;
        for k in 0..n_points {
            let a = k as f32 / (n_points - 1) as f32;
            let arc = a * length;
            let theta = (theta0 + arc / HEAD_RADII.y).min(0.8 * std::f32::consts::PI);
            let hang =
                (theta0 + arc / HEAD_RADII.y - 0.8 * std::f32::consts::PI).max(0.0) * HEAD_RADII.y;
            let phi = phi0 + 0.03 * (40.0 * arc + 6.0 * w).sin();
            let dir = Vec3::new(
                theta.sin() * phi.sin(),
                theta.cos(),
                theta.sin() * phi.cos(),
            );
            let lift = 1.02 + 0.03 * a;
            points.push(dir * HEAD_RADII * lift - Vec3::Y * hang);
        }
        offsets.push(points.len());
    }
    (points, offsets)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn head_has_expected_size_and_is_closed() {
        let m = grooved_head(20, 40, 24, 0.03);
        assert_eq!(m.face_count(), 2 * 40 * 19);
        assert_eq!(m.vertex_count(), 19 * 40 + 2);
        // Closed: every undirected edge is used by exactly two faces, in opposite directions.
        let mut edges = std::collections::HashMap::new();
        for t in m.triangles() {
            for k in 0..3 {
                *edges.entry((t[k], t[(k + 1) % 3])).or_insert(0) += 1;
            }
        }
        for (&(a, b), &c) in &edges {
            assert_eq!(c, 1);
            assert_eq!(edges.get(&(b, a)), Some(&1));
        }
        let (lo, hi) = m.bounding_box();
        assert!((hi.y - HEAD_RADII.y).abs() < 1e-4 && (lo.y + HEAD_RADII.y).abs() < 1e-3);
        // Outward normals.
        for (p, n) in m.positions().iter().zip(m.normals().unwrap()) {
            assert!(p.dot(*n) > 0.0);
        }
    }

    #[test]
    fn grooves_are_indented_only_off_the_face() {
        let back = std::f32::consts::PI; // phi = π: the back of the head
        let crease = groove_scale(0.5 * std::f32::consts::PI, back, 20, 0.03);
        let ridge = groove_scale(
            0.5 * std::f32::consts::PI,
            back + std::f32::consts::PI / 20.0,
            20,
            0.03,
        );
        assert!(
            (crease - 0.97).abs() < 1e-3 && (ridge - 1.0).abs() < 1e-4,
            "{crease} {ridge}"
        );
        assert_eq!(
            groove_scale(0.6 * std::f32::consts::PI, 0.0, 20, 0.03),
            1.0,
            "the face is smooth"
        );
    }

    #[test]
    fn strands_are_csr_and_deterministic() {
        let (p, o) = strands_on_head(10, 8, 7);
        assert_eq!(o.len(), 11);
        assert_eq!(*o.last().unwrap(), p.len());
        assert_eq!(p.len(), 80);
        assert_eq!(strands_on_head(10, 8, 7).0, p);
        assert_ne!(strands_on_head(10, 8, 8).0, p);
    }
}
