//! Occupancy grids and the scalp: baking, lookups, sampling by area, closest points, errors.

use crate::common;
use common::*;
use glam::{Vec2, Vec3};
use hair_trace::{GridError, Lookup, OccupancyGrid, Scalp, ScalpError};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;

fn sphere(p: Vec3) -> bool {
    p.length() < 0.1
}

#[test]
fn occupancy_grid_bakes_a_predicate() {
    let g = OccupancyGrid::from_fn(Vec3::splat(-0.12), Vec3::splat(0.12), 0.01, sphere).unwrap();
    assert_eq!(g.dims(), [24, 24, 24]);
    // At voxel centres the grid is the predicate.
    for k in 0..24 {
        for j in 0..24 {
            for i in 0..24 {
                let c = g.min() + (Vec3::new(i as f32, j as f32, k as f32) + 0.5) * g.voxel();
                assert_eq!(g.contains(c), sphere(c), "{c:?}");
            }
        }
    }
    // Inside-voxel volume ≈ sphere volume (4/3 π 0.1³ = 4.19e-3 m³).
    let vol = g.inside_count() as f32 * 1e-6;
    assert!((vol - 4.18879e-3).abs() < 0.1 * 4.18879e-3, "{vol}");
    // Outside the grid: outside.
    assert!(!g.contains(Vec3::splat(0.5)));
    assert!(!g.contains(Vec3::splat(f32::NAN)));
    // Every query point within one voxel diagonal of the sphere surface may differ; beyond it,
    // nearest and trilinear lookups agree with the predicate.
    let t = g.clone().with_lookup(Lookup::Trilinear);
    let mut rng = Pcg64Mcg::seed_from_u64(1);
    for _ in 0..5000 {
        let p = (Vec3::new(rng.random(), rng.random(), rng.random()) - 0.5) * 0.24;
        if (p.length() - 0.1).abs() > 0.0175 {
            assert_eq!(g.contains(p), sphere(p), "{p:?}");
            assert_eq!(t.contains(p), sphere(p), "{p:?}");
        }
    }
}

#[test]
fn occupancy_grid_errors() {
    let f = |_: Vec3| true;
    assert!(matches!(
        OccupancyGrid::from_fn(Vec3::ZERO, Vec3::ONE, 0.0, f),
        Err(GridError::BadVoxel { .. })
    ));
    assert!(matches!(
        OccupancyGrid::from_fn(Vec3::ONE, Vec3::ZERO, 0.1, f),
        Err(GridError::BadBounds { .. })
    ));
    assert!(matches!(
        OccupancyGrid::from_fn(Vec3::ZERO, Vec3::splat(f32::INFINITY), 0.1, f),
        Err(GridError::BadBounds { .. })
    ));
    assert!(matches!(
        OccupancyGrid::from_fn(Vec3::ZERO, Vec3::ONE, 1e-4, f),
        Err(GridError::TooManyVoxels { .. })
    ));
    assert!(matches!(
        OccupancyGrid::from_cells(Vec3::ZERO, 0.1, [2, 2, 2], vec![true; 7]),
        Err(GridError::CellCount { expected: 8, .. })
    ));
    let g = OccupancyGrid::from_cells(Vec3::ZERO, 0.5, [2, 1, 1], vec![false, true]).unwrap();
    assert!(!g.contains(Vec3::new(0.25, 0.25, 0.25)));
    assert!(g.contains(Vec3::new(0.75, 0.25, 0.25)));
}

#[test]
fn roots_are_uniform_by_area() {
    // Two triangles with areas 1 : 3.
    let positions = vec![
        Vec3::ZERO,
        Vec3::X,
        Vec3::Z,
        Vec3::new(2.0, 0.0, 0.0),
        Vec3::new(5.0, 0.0, 0.0),
        Vec3::new(2.0, 0.0, 2.0),
    ];
    let scalp = Scalp::new(positions, vec![[0, 2, 1], [3, 5, 4]], None, None).unwrap();
    assert!((scalp.area() - 3.5).abs() < 1e-9);
    let mut rng = Pcg64Mcg::seed_from_u64(3);
    let n = 40_000;
    let mut first = 0;
    let mut centroid = Vec3::ZERO;
    for _ in 0..n {
        let p = scalp.sample(rng.random(), rng.random(), rng.random());
        assert_eq!(p.position.y, 0.0);
        assert_eq!(p.normal, Vec3::Y, "CCW seen from +Y gives +Y normals");
        if p.face == 0 {
            first += 1;
        } else {
            centroid += p.position;
        }
    }
    let frac = first as f64 / n as f64;
    assert!((frac - 0.5 / 3.5).abs() < 0.01, "{frac}");
    // Uniform within the triangle: the mean is its centroid (3, 0, 2/3).
    let c = centroid / (n - first) as f32;
    assert!(c.distance(Vec3::new(3.0, 0.0, 2.0 / 3.0)) < 0.02, "{c:?}");
}

#[test]
fn closest_point_matches_brute_force() {
    let scalp = cap_scalp(0.09, 1.2, 10, 30);
    // Dense samples of the scalp bound the closest distance from above.
    let mut rng = Pcg64Mcg::seed_from_u64(8);
    let samples: Vec<Vec3> = (0..20_000)
        .map(|_| {
            scalp
                .sample(rng.random(), rng.random(), rng.random())
                .position
        })
        .collect();
    for _ in 0..300 {
        let q = (Vec3::new(rng.random(), rng.random(), rng.random()) - 0.5) * 0.4;
        let (cp, d) = scalp.closest_point(q);
        assert!((cp.position.distance(q) - d).abs() < 1e-6);
        // No sampled scalp point is closer than the closest point.
        let best = samples
            .iter()
            .map(|s| s.distance(q))
            .fold(f32::INFINITY, f32::min);
        assert!(d <= best + 1e-6, "{d} > {best}");
        // And the closest point is on the scalp: projecting it again finds itself.
        let (again, d2) = scalp.closest_point(cp.position);
        assert!(d2 < 1e-6 && again.position.distance(cp.position) < 1e-6);
        assert!((cp.normal.length() - 1.0).abs() < 1e-5);
        let uv = cp.uv.unwrap();
        assert!((0.0..=1.0).contains(&uv.y));
    }
}

#[test]
fn scalp_errors() {
    assert_eq!(
        Scalp::new(vec![Vec3::ZERO], vec![], None, None).unwrap_err(),
        ScalpError::Empty
    );
    assert!(matches!(
        Scalp::new(vec![Vec3::ZERO, Vec3::X], vec![[0, 1, 2]], None, None),
        Err(ScalpError::IndexOutOfRange { vertex: 2, .. })
    ));
    assert!(matches!(
        Scalp::new(
            vec![Vec3::ZERO, Vec3::X, Vec3::NAN],
            vec![[0, 1, 2]],
            None,
            None
        ),
        Err(ScalpError::NonFiniteVertex { index: 2 })
    ));
    assert_eq!(
        Scalp::new(
            vec![Vec3::ZERO, Vec3::X, Vec3::X * 2.0],
            vec![[0, 1, 2]],
            None,
            None
        )
        .unwrap_err(),
        ScalpError::ZeroArea
    );
    let tri = vec![Vec3::ZERO, Vec3::X, Vec3::Z];
    assert!(matches!(
        Scalp::new(tri.clone(), vec![[0, 2, 1]], Some(vec![Vec3::Y; 2]), None),
        Err(ScalpError::AttributeLength {
            attribute: "normals",
            ..
        })
    ));
    assert!(matches!(
        Scalp::new(
            tri.clone(),
            vec![[0, 2, 1]],
            None,
            Some(vec![Vec2::ZERO; 4])
        ),
        Err(ScalpError::AttributeLength {
            attribute: "uvs",
            ..
        })
    ));
    assert!(matches!(
        Scalp::new(
            tri.clone(),
            vec![[0, 2, 1]],
            Some(vec![Vec3::Y, Vec3::ZERO, Vec3::Y]),
            None
        ),
        Err(ScalpError::BadNormal { index: 1, .. })
    ));
    // From a mesh.
    let (mesh, _) =
        hair_mesh::TriMesh::new(tri, vec![[0, 2, 1]], hair_mesh::Validation::Strict).unwrap();
    let s = Scalp::from_mesh(&mesh).unwrap();
    assert_eq!(s.triangle_count(), 1);
    assert!(!s.has_uvs());
    assert!((s.area() - 0.5).abs() < 1e-9);
}
