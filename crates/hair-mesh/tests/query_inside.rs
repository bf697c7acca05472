//! Queries: ray hits, closest points and the robust inside test (winding number vs ray parity on
//! a head-like mesh with punched holes, soups with self-intersections, metamorphic checks).

use glam::Vec3;
use hair_mesh::primitives::icosphere;
use hair_mesh::query::{MeshQuery, QueryOptions};
use hair_mesh::{TriMesh, Validation};
use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;

/// Closed head-like mesh: a bumpy ellipsoid (semi-axes 8 × 11 × 10 cm), 20k faces.
fn head() -> TriMesh {
    let mut m = icosphere(1.0, 5);
    m.transform(
        |p| {
            let d = p.normalize();
            let bump =
                1.0 + 0.05 * (7.0 * d.x).sin() * (5.0 * d.y).cos() + 0.03 * (11.0 * d.z).sin();
            d * Vec3::new(0.08, 0.11, 0.10) * bump
        },
        None,
    );
    m
}

/// Removes the faces whose centroid direction lies within `angle` of one of `centres`.
fn punch_holes(mesh: &TriMesh, centres: &[Vec3], angle: f32) -> TriMesh {
    let cos = angle.cos();
    let tris: Vec<[u32; 3]> = (0..mesh.face_count())
        .filter(|&f| {
            let [a, b, c] = mesh.face_positions(f);
            let d = ((a + b + c) / 3.0).normalize();
            centres.iter().all(|c| d.dot(c.normalize()) < cos)
        })
        .map(|f| mesh.triangles()[f])
        .collect();
    TriMesh::new(mesh.positions().to_vec(), tris, Validation::Strict)
        .unwrap()
        .0
}

fn random_points(lo: Vec3, hi: Vec3, n: usize, seed: u64) -> Vec<Vec3> {
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    (0..n)
        .map(|_| lo + (hi - lo) * Vec3::new(rng.random(), rng.random(), rng.random()))
        .collect()
}

/// Inside by ray parity along `dir`: counts every crossing by re-casting past each hit.
fn parity_inside(q: &MeshQuery, p: Vec3, dir: Vec3) -> bool {
    let mut origin = p;
    let mut crossings = 0;
    while let Some(hit) = q.ray_hit(origin, dir, 10.0) {
        crossings += 1;
        origin = hit.point + dir * 1e-6;
        if crossings > 1000 {
            break;
        }
    }
    crossings % 2 == 1
}

#[test]
fn holes_winding_number_agrees_with_closed_mesh_and_parity_does_not() {
    let closed = head();
    // Four patches (on the sides, top and back), about 3% of the faces.
    let centres = [
        Vec3::new(1.0, 0.2, 0.1),
        Vec3::new(-0.8, 0.3, -0.4),
        Vec3::new(0.1, 1.0, 0.2),
        Vec3::new(0.2, -0.3, -1.0),
    ];
    let holed = punch_holes(&closed, &centres, 0.2);
    let removed = 1.0 - holed.face_count() as f64 / closed.face_count() as f64;
    assert!((0.02..=0.05).contains(&removed), "removed {removed}");

    let qc = MeshQuery::new(&closed);
    let qh = MeshQuery::new(&holed);
    let (lo, hi) = closed.bounding_box();
    let pts = random_points(lo, hi, 10_000, 7);
    let truth = qc.are_inside(&pts);
    let wn = qh.are_inside(&pts);
    let agree = |a: &[bool]| a.iter().zip(&truth).filter(|(x, y)| x == y).count() as f64 / 1e4;
    let wn_agreement = agree(&wn);
    // Parity along +X: every point whose ray leaves through a hole flips.
    let dir = Vec3::new(1.0, 0.013, 0.007).normalize();
    let parity: Vec<bool> = pts.iter().map(|&p| parity_inside(&qh, p, dir)).collect();
    let parity_agreement = agree(&parity);
    eprintln!(
        "removed {:.1}% of faces; agreement with the closed mesh: winding {wn_agreement}, parity {parity_agreement}",
        removed * 100.0
    );
    assert!(wn_agreement >= 0.995, "winding agreement {wn_agreement}");
    assert!(
        parity_agreement < 0.99 && parity_agreement < wn_agreement,
        "parity {parity_agreement} vs winding {wn_agreement}"
    );
    // On the closed mesh, parity and the winding number agree (both are exact there).
    let closed_parity: Vec<bool> = pts.iter().map(|&p| parity_inside(&qc, p, dir)).collect();
    assert!(agree(&closed_parity) >= 0.999);
    // A sensible fraction is inside (ellipsoid / box ≈ π/6).
    let frac = truth.iter().filter(|&&b| b).count() as f64 / 1e4;
    assert!((0.4..0.62).contains(&frac), "{frac}");
}

#[test]
fn bust_fixture_with_holes_if_present() {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/bust/bust.obj");
    if !path.exists() {
        // The bust lands with the assets issue; until then the head-like mesh above stands in.
        eprintln!("{} not present yet; skipped", path.display());
        return;
    }
    let closed = hair_mesh::io::read_mesh(&path, Validation::Clean)
        .unwrap()
        .0;
    let (lo, hi) = closed.bounding_box();
    // Holes: faces within ρ of four surface points spread over the vertex list, with the
    // smallest ρ (in 2.5 mm steps) that removes at least 3% of the faces.
    let n = closed.vertex_count();
    let centres: Vec<Vec3> = [0, n / 4, n / 2, 3 * n / 4]
        .iter()
        .map(|&i| closed.positions()[i])
        .collect();
    let punch = |rho: f32| -> Vec<[u32; 3]> {
        (0..closed.face_count())
            .filter(|&f| {
                let [a, b, c] = closed.face_positions(f);
                let m = (a + b + c) / 3.0;
                centres.iter().all(|h| h.distance(m) > rho)
            })
            .map(|f| closed.triangles()[f])
            .collect()
    };
    let mut rho = 0.0025;
    let mut tris = punch(rho);
    while (tris.len() as f64) > 0.97 * closed.face_count() as f64 {
        rho += 0.0025;
        tris = punch(rho);
    }
    let holed = TriMesh::new(closed.positions().to_vec(), tris, Validation::Strict)
        .unwrap()
        .0;
    let removed = 1.0 - holed.face_count() as f64 / closed.face_count() as f64;
    assert!((0.03..0.08).contains(&removed), "removed {removed}");
    let qc = MeshQuery::new(&closed);
    let qh = MeshQuery::new(&holed);
    let pts = random_points(lo, hi, 10_000, 3);
    let truth = qc.are_inside(&pts);
    let got = qh.are_inside(&pts);
    let agree = |a: &[bool]| a.iter().zip(&truth).filter(|(x, y)| x == y).count() as f64 / 1e4;
    let agreement = agree(&got);
    let dir = Vec3::new(1.0, 0.013, 0.007).normalize();
    let parity: Vec<bool> = pts.iter().map(|&p| parity_inside(&qh, p, dir)).collect();
    eprintln!(
        "bust: removed {:.1}% of faces (holes of radius {rho} m); agreement winding {agreement}, parity {}",
        removed * 100.0,
        agree(&parity)
    );
    assert!(agreement >= 0.995, "bust agreement {agreement}");
    let inside = truth.iter().filter(|&&b| b).count();
    assert!(inside > 500, "{inside} of 10k inside the bust's box");
}

#[test]
fn self_intersecting_soup_of_two_spheres() {
    // Two overlapping spheres concatenated into one soup: the overlap has w ≈ 2.
    let a = icosphere(0.1, 3);
    let mut b = icosphere(0.1, 3);
    b.transform(|p| p + Vec3::new(0.12, 0.0, 0.0), None);
    let n = a.vertex_count() as u32;
    let mut pos = a.positions().to_vec();
    pos.extend_from_slice(b.positions());
    let mut tris = a.triangles().to_vec();
    tris.extend(b.triangles().iter().map(|t| t.map(|i| i + n)));
    let soup = TriMesh::new(pos, tris, Validation::Strict).unwrap().0;
    let q = MeshQuery::new(&soup);
    let w_overlap = q.winding_number(Vec3::new(0.06, 0.0, 0.0));
    assert!((w_overlap - 2.0).abs() < 0.01, "{w_overlap}");
    assert!(q.is_inside(Vec3::new(-0.05, 0.0, 0.0)));
    assert!(q.is_inside(Vec3::new(0.17, 0.0, 0.0)));
    assert!(!q.is_inside(Vec3::new(0.06, 0.095, 0.0)));
    assert!(!q.is_inside(Vec3::new(0.4, 0.0, 0.0)));
}

#[test]
fn winding_number_is_accurate_against_brute_force() {
    let m = head();
    let q = MeshQuery::new(&m);
    let exact = MeshQuery::with_options(&m, &QueryOptions::default().with_beta(1e6));
    let (lo, hi) = m.bounding_box();
    let pts = random_points(lo * 1.3, hi * 1.3, 300, 11);
    let mut max_err = 0.0f32;
    for p in pts {
        let (w, e) = (q.winding_number(p), exact.winding_number(p));
        max_err = max_err.max((w - e).abs());
        assert!(
            e.abs() < 1e-3 || (e - 1.0).abs() < 1e-3,
            "closed mesh: w = {e}"
        );
    }
    assert!(max_err < 5e-3, "max error {max_err}");
}

#[test]
fn inverted_orientation_gives_minus_one() {
    let m = icosphere(0.1, 3);
    let flipped: Vec<[u32; 3]> = m.triangles().iter().map(|t| [t[0], t[2], t[1]]).collect();
    let f = TriMesh::new(m.positions().to_vec(), flipped, Validation::Strict)
        .unwrap()
        .0;
    let w = MeshQuery::new(&f).winding_number(Vec3::ZERO);
    assert!((w + 1.0).abs() < 3e-3, "{w}");
}

#[test]
fn ray_hits_either_side_with_barycentrics() {
    let m = icosphere(0.1, 3);
    let q = MeshQuery::new(&m);
    // From outside.
    let hit = q
        .ray_hit(Vec3::new(-1.0, 0.01, 0.02), Vec3::X, 10.0)
        .unwrap();
    let expected = 1.0 - (0.01f32 - 0.0005).sqrt();
    assert!((hit.t - expected).abs() < 1e-3, "{} vs {expected}", hit.t);
    // From inside (back faces count).
    let inner = q.ray_hit(Vec3::ZERO, Vec3::Y, 10.0).unwrap();
    assert!((inner.point.length() - 0.1).abs() < 2e-3);
    for h in [hit, inner] {
        let c = m.face_positions(h.face as usize);
        let b = h.barycentric;
        assert!((b[0] + b[1] + b[2] - 1.0).abs() < 1e-5);
        assert!(b.iter().all(|&x| x > -1e-4));
        let p = c[0] * b[0] + c[1] * b[1] + c[2] * b[2];
        assert!(p.distance(h.point) < 1e-5);
    }
    // Misses, limits and garbage.
    assert!(
        q.ray_hit(Vec3::new(-1.0, 0.5, 0.0), Vec3::X, 10.0)
            .is_none()
    );
    assert!(q.ray_hit(Vec3::new(-1.0, 0.0, 0.0), Vec3::X, 0.5).is_none());
    assert!(q.ray_hit(Vec3::ZERO, Vec3::ZERO, 1.0).is_none());
    assert!(q.ray_hit(Vec3::splat(f32::NAN), Vec3::X, 1.0).is_none());
    let batch = q.ray_hits(
        &[(Vec3::new(-1.0, 0.0, 0.0), Vec3::X), (Vec3::ZERO, Vec3::Z)],
        10.0,
    );
    assert!(batch.iter().all(Option::is_some));
}

#[test]
fn closest_point_matches_brute_force() {
    let m = head();
    let q = MeshQuery::new(&m);
    let (lo, hi) = m.bounding_box();
    let pts = random_points(lo * 1.5, hi * 1.5, 200, 5);
    let got = q.closest_points(&pts);
    for (p, c) in pts.iter().zip(&got) {
        // Brute force over vertices is an upper bound; the true distance is ≤ it.
        let brute = m
            .positions()
            .iter()
            .map(|v| v.distance(*p))
            .fold(f32::MAX, f32::min);
        assert!(c.distance <= brute + 1e-6);
        assert!((c.point.distance(*p) - c.distance).abs() < 1e-6);
        let f = m.face_positions(c.face as usize);
        let b = c.barycentric;
        let rebuilt = f[0] * b[0] + f[1] * b[1] + f[2] * b[2];
        assert!(rebuilt.distance(c.point) < 1e-5);
    }
    // Within: None past the limit.
    assert!(
        q.closest_point_within(Vec3::new(0.0, 0.0, 0.5), 0.01)
            .is_none()
    );
    let far = q.closest_point(Vec3::new(0.0, 0.0, 0.5));
    assert!(far.distance > 0.35 && far.distance < 0.45);
    assert!(
        q.closest_point(Vec3::splat(f32::NAN))
            .distance
            .is_infinite()
    );
}

#[test]
fn closest_point_on_sphere_is_radial() {
    let m = icosphere(0.1, 4);
    let q = MeshQuery::new(&m);
    for p in random_points(Vec3::splat(-0.3), Vec3::splat(0.3), 100, 9) {
        if p.length() < 0.03 {
            continue;
        }
        let c = q.closest_point(p);
        assert!((c.distance - (p.length() - 0.1).abs()).abs() < 1e-3);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    /// Moving the mesh and the query together leaves the answers unchanged.
    #[test]
    fn translation_invariance(tx in -1.0f32..1.0, ty in -1.0f32..1.0, tz in -1.0f32..1.0, seed in 0u64..1000) {
        let m = icosphere(0.1, 2);
        let t = Vec3::new(tx, ty, tz);
        let mut moved = m.clone();
        moved.transform(|p| p + t, None);
        let (q0, q1) = (MeshQuery::new(&m), MeshQuery::new(&moved));
        for p in random_points(Vec3::splat(-0.15), Vec3::splat(0.15), 20, seed) {
            // Both are within the expansion error (~2e-3 at β = 2) of the exact value; the trees
            // may split ties differently after the translation.
            let (w0, w1) = (q0.winding_number(p), q1.winding_number(p + t));
            prop_assert!((w0 - w1).abs() < 5e-3);
            prop_assert_eq!(q0.is_inside(p), q1.is_inside(p + t));
            let (c0, c1) = (q0.closest_point(p), q1.closest_point(p + t));
            prop_assert!((c0.distance - c1.distance).abs() < 1e-4);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]
    /// A hint (any face, or none) changes the search, never the answer: the same face, point
    /// and distance bit for bit, ties included (mesh vertices and edge midpoints are closest to
    /// several faces at once), with and without a distance limit.
    #[test]
    fn hinted_closest_point_is_the_unhinted_one(seed in 0u64..10_000, hint_pick in 0u32..40_000, limit in 0.001f32..0.2) {
        let m = head();
        let q = MeshQuery::new(&m);
        let n = m.face_count() as u32;
        let hint = if hint_pick >= 2 * n { u32::MAX } else { hint_pick % (n + 1) };
        let mut pts = random_points(Vec3::splat(-0.15), Vec3::splat(0.15), 24, seed);
        let v = m.positions();
        pts.push(v[(seed as usize) % v.len()]);
        pts.push(0.5 * (v[(seed as usize * 7) % v.len()] + v[(seed as usize * 7 + 1) % v.len()]));
        pts.push(Vec3::ZERO);
        for p in pts {
            prop_assert_eq!(q.closest_point_hinted(p, hint), q.closest_point(p));
            prop_assert_eq!(
                q.closest_point_within_hinted(p, limit, hint),
                q.closest_point_within(p, limit)
            );
        }
    }
}
