//! Volumes: SDF grids against analytic distances, booleans of spheres (closed, manifold,
//! genus 0, analytic volumes within 3%), surface extraction of analytic fields, soups with holes.

use glam::Vec3;
use hair_mesh::TriMesh;
use hair_mesh::primitives::icosphere;
use hair_mesh::query::MeshQuery;
use hair_mesh::volume::{
    self, BooleanOp, BooleanOptions, Grid3, SdfGrid, SdfOptions, SurfaceOptions, VolumeError,
};
use std::collections::{HashMap, HashSet};
use std::f64::consts::PI;

/// Checks that `m` is a closed, consistently oriented 2-manifold and returns
/// `(Euler characteristic, connected components)`.
fn closed_manifold(m: &TriMesh) -> (i64, usize) {
    let mut directed: HashMap<(u32, u32), u32> = HashMap::new();
    for t in m.triangles() {
        for k in 0..3 {
            let e = (t[k], t[(k + 1) % 3]);
            *directed.entry(e).or_default() += 1;
        }
    }
    for (&(a, b), &n) in &directed {
        assert_eq!(
            n, 1,
            "directed edge {a}->{b} used {n} times (orientation or non-manifold)"
        );
        assert_eq!(
            directed.get(&(b, a)),
            Some(&1),
            "edge {a}-{b} has no opposite half-edge (boundary)"
        );
    }
    // Vertex manifoldness: the faces around each vertex form one cycle.
    let mut around: HashMap<u32, Vec<(u32, u32)>> = HashMap::new();
    for t in m.triangles() {
        for k in 0..3 {
            around
                .entry(t[k])
                .or_default()
                .push((t[(k + 1) % 3], t[(k + 2) % 3]));
        }
    }
    for (v, fan) in &around {
        let next: HashMap<u32, u32> = fan.iter().copied().collect();
        assert_eq!(next.len(), fan.len(), "vertex {v}: repeated fan edge");
        let mut steps = 1;
        let start = fan[0].0;
        let mut c = next[&start];
        while c != start {
            c = *next
                .get(&c)
                .unwrap_or_else(|| panic!("vertex {v}: open fan"));
            steps += 1;
            assert!(steps <= fan.len(), "vertex {v}: fan does not close");
        }
        assert_eq!(steps, fan.len(), "vertex {v}: more than one fan (pinched)");
    }
    let used: HashSet<u32> = m.triangles().iter().flatten().copied().collect();
    let v = used.len() as i64;
    let e = directed.len() as i64 / 2;
    let f = m.face_count() as i64;
    // Components by union-find over faces' vertices.
    let mut parent: Vec<u32> = (0..m.vertex_count() as u32).collect();
    fn find(p: &mut [u32], x: u32) -> u32 {
        let mut x = x;
        while p[x as usize] != x {
            p[x as usize] = p[p[x as usize] as usize];
            x = p[x as usize];
        }
        x
    }
    for t in m.triangles() {
        for k in 1..3 {
            let (a, b) = (find(&mut parent, t[0]), find(&mut parent, t[k]));
            parent[a as usize] = b;
        }
    }
    let roots: HashSet<u32> = used.iter().map(|&x| find(&mut parent, x)).collect();
    (v - e + f, roots.len())
}

/// Signed volume by the divergence theorem (positive for outward orientation).
fn volume_of(m: &TriMesh) -> f64 {
    (0..m.face_count())
        .map(|f| {
            let [a, b, c] = m.face_positions(f).map(|p| p.as_dvec3());
            a.dot(b.cross(c)) / 6.0
        })
        .sum()
}

fn sphere(c: Vec3, r: f32, subdivisions: u32) -> TriMesh {
    let mut m = icosphere(r, subdivisions);
    m.transform(|p| p + c, None);
    m
}

/// Volume of the lens `B(0, R) ∩ B(d·x, r)`.
fn lens(big_r: f64, r: f64, d: f64) -> f64 {
    PI * (big_r + r - d).powi(2)
        * (d * d + 2.0 * d * r - 3.0 * r * r + 2.0 * d * big_r + 6.0 * r * big_r
            - 3.0 * big_r * big_r)
        / (12.0 * d)
}

fn ball(r: f64) -> f64 {
    4.0 / 3.0 * PI * r.powi(3)
}

#[test]
fn difference_of_overlapping_spheres_is_closed_manifold_with_lens_volume() {
    let (ra, rb, d) = (0.1f32, 0.08f32, 0.1f32);
    let a = sphere(Vec3::ZERO, ra, 4);
    let b = sphere(Vec3::new(d, 0.0, 0.0), rb, 4);
    let out = volume::difference(&a, &b, 0.004, &BooleanOptions::default()).unwrap();
    let (chi, comps) = closed_manifold(&out);
    assert_eq!((chi, comps), (2, 1), "a sphere-like result");
    let expected = ball(ra as f64) - lens(ra as f64, rb as f64, d as f64);
    let got = volume_of(&out);
    assert!((got / expected - 1.0).abs() < 0.03, "{got} vs {expected}");
    // Nothing of the result is inside B.
    let qb = MeshQuery::new(&b);
    let deep_in_b = out
        .positions()
        .iter()
        .filter(|p| qb.closest_point(**p).distance > 0.006 && qb.is_inside(**p))
        .count();
    assert_eq!(deep_in_b, 0);
}

#[test]
fn difference_margin_grows_the_subtrahend() {
    let (ra, rb, d, m) = (0.1f32, 0.08f32, 0.1f32, 0.008f32);
    let a = sphere(Vec3::ZERO, ra, 4);
    let b = sphere(Vec3::new(d, 0.0, 0.0), rb, 4);
    let o = BooleanOptions::default().with_difference_margin_m(m);
    let out = volume::difference(&a, &b, 0.004, &o).unwrap();
    assert_eq!(closed_manifold(&out), (2, 1));
    let expected = ball(ra as f64) - lens(ra as f64, (rb + m) as f64, d as f64);
    let got = volume_of(&out);
    assert!((got / expected - 1.0).abs() < 0.03, "{got} vs {expected}");
}

#[test]
fn union_and_intersection_volumes() {
    let (ra, rb, d) = (0.1f32, 0.08f32, 0.1f32);
    let a = sphere(Vec3::ZERO, ra, 4);
    let b = sphere(Vec3::new(0.0, d, 0.0), rb, 4);
    let l = lens(ra as f64, rb as f64, d as f64);
    let opts = BooleanOptions::default();
    let u = volume::union(&a, &b, 0.004, &opts).unwrap();
    assert_eq!(closed_manifold(&u), (2, 1));
    let vu = ball(ra as f64) + ball(rb as f64) - l;
    assert!((volume_of(&u) / vu - 1.0).abs() < 0.03);
    let i = volume::intersection(&a, &b, 0.004, &opts).unwrap();
    assert_eq!(closed_manifold(&i), (2, 1));
    assert!(
        (volume_of(&i) / l - 1.0).abs() < 0.03,
        "{} vs {l}",
        volume_of(&i)
    );
}

#[test]
fn difference_that_cuts_through_gives_two_components_or_a_torus() {
    // A thin slab through the middle of a sphere cuts it into two caps.
    let a = sphere(Vec3::ZERO, 0.1, 4);
    let slab = {
        let mut m = icosphere(1.0, 3);
        m.transform(|p| p * Vec3::new(0.3, 0.02, 0.3), None);
        m
    };
    let out = volume::difference(&a, &slab, 0.004, &BooleanOptions::default()).unwrap();
    let (chi, comps) = closed_manifold(&out);
    assert_eq!((chi, comps), (4, 2));
    // A cylinder-like ellipsoid through the sphere: a torus (χ = 0).
    let rod = {
        let mut m = icosphere(1.0, 3);
        m.transform(|p| p * Vec3::new(0.03, 0.3, 0.03), None);
        m
    };
    let out = volume::difference(&a, &rod, 0.004, &BooleanOptions::default()).unwrap();
    assert_eq!(closed_manifold(&out), (0, 1));
}

#[test]
fn sdf_matches_analytic_sphere() {
    let r = 0.1f32;
    let m = icosphere(r, 5);
    let q = MeshQuery::new(&m);
    let h = 0.005;
    let sdf = volume::sdf_grid(&q, h, &SdfOptions::default()).unwrap();
    let g = *sdf.grid();
    let band = sdf.band();
    assert!((band - 2.0 * h).abs() < 1e-6);
    let mut checked = 0;
    for k in 0..g.dims[2] {
        for j in 0..g.dims[1] {
            for i in 0..g.dims[0] {
                let p = g.position(i, j, k);
                let exact = p.length() - r;
                let v = sdf.value(i, j, k);
                // Signs everywhere (nodes on the chordal gap excepted), values in the band.
                if exact.abs() > 2e-4 {
                    assert_eq!(v < 0.0, exact < 0.0, "sign at {p}: {v} vs {exact}");
                }
                if exact.abs() < band * 0.9 {
                    assert!((v - exact).abs() < 3e-4, "{v} vs {exact}");
                    checked += 1;
                } else {
                    assert!((v.abs() - band).abs() < 1e-6 || (v.abs() >= band * 0.85));
                }
            }
        }
    }
    assert!(checked > 1000);
    // Trilinear sample and gradient.
    let p = Vec3::new(0.03, 0.07, -0.065);
    assert!((sdf.sample(p) - (p.length() - r)).abs() < 2e-3);
    let n = sdf.gradient(p);
    assert!(n.normalize().dot(p.normalize()) > 0.98, "{n}");
    assert!((n.length() - 1.0).abs() < 0.1);
    // Outside the grid: positive and growing.
    assert!(sdf.sample(Vec3::new(5.0, 0.0, 0.0)) > 4.0);
    assert!(sdf.sample(Vec3::splat(f32::NAN)).is_nan());
    let occ = sdf.occupancy();
    assert_eq!(occ.len(), g.node_count());
    let v = sdf.inside_volume();
    assert!((v / ball(r as f64) - 1.0).abs() < 0.05, "{v}");
    assert_eq!(sdf.stats().leaky_regions, 0);
}

#[test]
fn sdf_of_a_soup_with_a_hole_closes_the_hole() {
    // A sphere with a cap removed: the winding number spans the opening; the extracted surface
    // is closed and its volume close to the full ball's.
    let m = icosphere(0.1, 4);
    let tris: Vec<[u32; 3]> = (0..m.face_count())
        .filter(|&f| {
            let [a, b, c] = m.face_positions(f);
            ((a + b + c) / 3.0).normalize().y < 0.9
        })
        .map(|f| m.triangles()[f])
        .collect();
    let holed = TriMesh::new(m.positions().to_vec(), tris, hair_mesh::Validation::Strict)
        .unwrap()
        .0;
    assert!(holed.face_count() < m.face_count());
    let q = MeshQuery::new(&holed);
    let sdf = volume::sdf_grid(&q, 0.004, &SdfOptions::default()).unwrap();
    assert!(sdf.stats().leaky_regions >= 1, "{:?}", sdf.stats());
    let surf = volume::extract_surface(&sdf, &SurfaceOptions::default()).unwrap();
    assert_eq!(closed_manifold(&surf), (2, 1));
    let v = volume_of(&surf);
    assert!((v / ball(0.1) - 1.0).abs() < 0.05, "{v}");
    // The shortcuts (regions, blocks) give every node the sign of its own winding number.
    let g = *sdf.grid();
    let mut mismatches = 0;
    for n in (0..g.node_count()).step_by(3) {
        let [i, j, k] = g.coords(n);
        let w = q.winding_number(g.position(i, j, k));
        if (w - 0.5).abs() > 0.02 && (w > 0.5) != (sdf.values()[n] < 0.0) {
            mismatches += 1;
        }
    }
    assert_eq!(mismatches, 0);
    assert!(
        sdf.stats().winding_evaluations < g.node_count() * 3 / 4,
        "{:?}",
        sdf.stats()
    );
}

#[test]
fn extraction_of_analytic_fields_is_manifold_including_a_torus() {
    let grid = Grid3::around(Vec3::splat(-0.15), Vec3::splat(0.15), 0.01, 1, 1 << 24).unwrap();
    let torus = SdfGrid::from_fn(grid, f32::INFINITY, |p| {
        let q = glam::Vec2::new(glam::Vec2::new(p.x, p.z).length() - 0.09, p.y);
        q.length() - 0.035
    });
    let m = volume::extract_surface(&torus, &SurfaceOptions::default()).unwrap();
    assert_eq!(closed_manifold(&m), (0, 1));
    let exact = 2.0 * PI * PI * 0.09 * 0.035f64.powi(2);
    assert!(
        (volume_of(&m) / exact - 1.0).abs() < 0.06,
        "{}",
        volume_of(&m)
    );
    // A field that touches the grid boundary is still closed (boundary nodes count as outside).
    let slab = SdfGrid::from_fn(grid, f32::INFINITY, |p| p.y.abs() - 0.05);
    let s = volume::extract_surface(&slab, &SurfaceOptions::default()).unwrap();
    assert_eq!(closed_manifold(&s), (2, 1));
    // Node values exactly zero count as outside: no vertex sits on a node, no zero-area face.
    let zeros = SdfGrid::from_fn(grid, f32::INFINITY, |p| {
        ((p.x.abs().max(p.y.abs()).max(p.z.abs()) - 0.05) / 0.01).round() * 0.01
    });
    let zero_nodes = zeros.values().iter().filter(|&&v| v == 0.0).count();
    assert!(zero_nodes > 100);
    let z = volume::extract_surface(&zeros, &SurfaceOptions::default()).unwrap();
    assert_eq!(closed_manifold(&z), (2, 1));
}

#[test]
fn taubin_smoothing_keeps_it_closed_and_the_volume() {
    let a = sphere(Vec3::ZERO, 0.1, 4);
    let b = sphere(Vec3::new(0.1, 0.0, 0.0), 0.08, 4);
    let opts = BooleanOptions::default()
        .with_surface(SurfaceOptions::default().with_smoothing_iterations(5));
    let raw = volume::difference(&a, &b, 0.004, &BooleanOptions::default()).unwrap();
    let smooth = volume::difference(&a, &b, 0.004, &opts).unwrap();
    assert_eq!(closed_manifold(&smooth), (2, 1));
    assert_eq!(smooth.face_count(), raw.face_count());
    assert!(smooth.positions() != raw.positions());
    let expected = ball(0.1) - lens(0.1, 0.08, 0.1);
    assert!((volume_of(&smooth) / expected - 1.0).abs() < 0.03);
}

#[test]
fn errors_are_typed() {
    let a = sphere(Vec3::ZERO, 0.1, 2);
    let inner = sphere(Vec3::ZERO, 0.05, 2);
    let o = BooleanOptions::default();
    assert!(matches!(
        volume::difference(&a, &a, 0.0, &o),
        Err(VolumeError::InvalidVoxelSize { .. })
    ));
    assert!(matches!(
        volume::difference(&a, &a, f32::NAN, &o),
        Err(VolumeError::InvalidVoxelSize { .. })
    ));
    // Everything removed.
    assert_eq!(
        volume::difference(&inner, &a, 0.01, &o).unwrap_err(),
        VolumeError::EmptySurface
    );
    // Disjoint intersection.
    let far = sphere(Vec3::new(1.0, 0.0, 0.0), 0.05, 2);
    assert_eq!(
        volume::intersection(&a, &far, 0.01, &o).unwrap_err(),
        VolumeError::EmptySurface
    );
    // Grid too large.
    let q = MeshQuery::new(&a);
    assert!(matches!(
        volume::sdf_grid(&q, 1e-5, &SdfOptions::default()),
        Err(VolumeError::GridTooLarge { .. })
    ));
    // Mismatched grids.
    let g1 = Grid3::around(Vec3::ZERO, Vec3::ONE, 0.5, 1, 1000).unwrap();
    let g2 = Grid3::around(Vec3::ZERO, Vec3::ONE, 0.25, 1, 1000).unwrap();
    let s1 = SdfGrid::from_fn(g1, 1.0, |_| 1.0);
    let s2 = SdfGrid::from_fn(g2, 1.0, |_| 1.0);
    assert!(matches!(
        s1.combine(&s2, f32::max),
        Err(VolumeError::GridMismatch { .. })
    ));
    assert!(SdfGrid::from_values(g1, vec![0.0; 3], 1.0).is_none());
    // A field with no inside node.
    assert_eq!(
        volume::extract_surface(&s1, &SurfaceOptions::default()).unwrap_err(),
        VolumeError::EmptySurface
    );
}

#[test]
fn boolean_on_prebuilt_queries_matches_mesh_version() {
    let a = sphere(Vec3::ZERO, 0.1, 3);
    let b = sphere(Vec3::new(0.05, 0.05, 0.0), 0.07, 3);
    let (qa, qb) = (MeshQuery::new(&a), MeshQuery::new(&b));
    let o = BooleanOptions::default();
    let x = volume::boolean(BooleanOp::Difference, &qa, &qb, 0.005, &o).unwrap();
    let y = volume::difference(&a, &b, 0.005, &o).unwrap();
    assert_eq!(x.positions(), y.positions());
    assert_eq!(x.triangles(), y.triangles());
}

#[test]
fn bust_with_hair_envelope_minus_bust() {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/bust/bust.obj");
    if !path.exists() {
        // The bust lands with the assets issue; until then the sphere tests above stand in.
        eprintln!("{} not present yet; skipped", path.display());
        return;
    }
    let bust = hair_mesh::io::read_mesh(&path, hair_mesh::Validation::Clean)
        .unwrap()
        .0;
    let (lo, hi) = bust.bounding_box();
    // A hair-like envelope: an ellipsoid around the top of the head.
    let top = Vec3::new((lo.x + hi.x) * 0.5, hi.y - 0.09, (lo.z + hi.z) * 0.5);
    let mut envelope = icosphere(1.0, 4);
    envelope.transform(|p| top + p * Vec3::new(0.1, 0.11, 0.12), None);
    let o = BooleanOptions::default();
    let hair_and_bust = volume::union(&bust, &envelope, 0.004, &o).unwrap();
    let hair = volume::difference(&hair_and_bust, &bust, 0.004, &o).unwrap();
    let (chi, comps) = closed_manifold(&hair);
    assert!(
        comps >= 1 && chi <= 2 * comps as i64,
        "χ = {chi}, {comps} components"
    );
    // Its volume is vol(U) − vol(bust ∩ U) = vol(U) − vol(bust) (the bust is inside U).
    let expected = volume_of(&hair_and_bust) - volume_of(&bust);
    let got = volume_of(&hair);
    eprintln!(
        "bust envelope: hair volume {got} m³ vs {expected} m³, χ = {chi}, {comps} components"
    );
    assert!((got / expected - 1.0).abs() < 0.03, "{got} vs {expected}");
}
