//! Poisson-disk sampling: minimum distance (brute force), samples inside / on the surface,
//! coverage (no empty 2r ball inside), determinism per seed, disconnected regions, the
//! count ↔ radius helpers, typed errors, and the parallel paths against serial references
//! (masked SDF scan = unmasked closure; surface sampler with parallel chunks and slabs = a serial
//! brute-force reference).

use glam::Vec3;
use hair_mesh::TriMesh;
use hair_mesh::primitives::icosphere;
use hair_mesh::query::MeshQuery;
use hair_mesh::sampling::{
    self, PoissonOptions, SamplingError, SurfaceSamples, poisson_in_sdf_below, poisson_surface,
    poisson_volume, radius_for_area_count, radius_for_volume_count, surface_area,
};
use hair_mesh::volume::{Grid3, SdfGrid};
use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;

fn min_distance(points: &[Vec3]) -> f32 {
    let mut best = f32::MAX;
    for i in 0..points.len() {
        for j in i + 1..points.len() {
            best = best.min(points[i].distance(points[j]));
        }
    }
    best
}

fn nearest(points: &[Vec3], p: Vec3) -> f32 {
    points
        .iter()
        .map(|q| q.distance(p))
        .fold(f32::MAX, f32::min)
}

const R_BALL: f32 = 0.1;

fn in_ball(p: Vec3) -> bool {
    p.length() < R_BALL
}

#[test]
fn volume_min_distance_inside_and_coverage() {
    let r = 0.012;
    let lo = Vec3::splat(-R_BALL);
    let hi = Vec3::splat(R_BALL);
    let pts = poisson_volume(in_ball, lo, hi, r, &PoissonOptions::default()).unwrap();
    assert!(pts.len() > 500, "{}", pts.len());
    assert!(min_distance(&pts) >= r);
    assert!(pts.iter().all(|p| in_ball(*p)));
    // Coverage: every ball of radius 2r inside the region contains a sample.
    let mut rng = Pcg64Mcg::seed_from_u64(99);
    let mut probes = 0;
    while probes < 2000 {
        let c = Vec3::new(rng.random(), rng.random(), rng.random()) * 2.0 * R_BALL - R_BALL;
        if c.length() > R_BALL - 2.0 * r {
            continue;
        }
        probes += 1;
        let d = nearest(&pts, c);
        assert!(d < 2.0 * r, "empty ball of radius {d} at {c}");
    }
}

#[test]
fn volume_is_deterministic_per_seed() {
    let lo = Vec3::splat(-R_BALL);
    let hi = Vec3::splat(R_BALL);
    let o = PoissonOptions::default().with_seed(42);
    let a = poisson_volume(in_ball, lo, hi, 0.015, &o).unwrap();
    let b = poisson_volume(in_ball, lo, hi, 0.015, &o).unwrap();
    assert_eq!(a, b);
    let c = poisson_volume(in_ball, lo, hi, 0.015, &o.clone().with_seed(43)).unwrap();
    assert_ne!(a, c);
    // The result does not depend on the thread count.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let d = pool.install(|| poisson_volume(in_ball, lo, hi, 0.015, &o).unwrap());
    assert_eq!(a, d);
}

#[test]
fn volume_finds_disconnected_parts_and_thin_regions() {
    let r = 0.01;
    // Two small balls far apart plus a thin slab (thinner than r).
    let inside = |p: Vec3| {
        (p - Vec3::new(-0.2, 0.0, 0.0)).length() < 0.03
            || (p - Vec3::new(0.2, 0.0, 0.0)).length() < 0.03
            || (p.y.abs() < 0.002 && p.x.abs() < 0.05 && p.z.abs() < 0.05)
    };
    let pts = poisson_volume(
        inside,
        Vec3::new(-0.25, -0.05, -0.05),
        Vec3::new(0.25, 0.05, 0.05),
        r,
        &PoissonOptions::default(),
    )
    .unwrap();
    let left = pts.iter().filter(|p| p.x < -0.1).count();
    let right = pts.iter().filter(|p| p.x > 0.1).count();
    let slab = pts.iter().filter(|p| p.x.abs() < 0.06).count();
    assert!(
        left > 20 && right > 20 && slab > 10,
        "{left} {right} {slab}"
    );
    assert!(min_distance(&pts) >= r);
    assert!(pts.iter().all(|p| inside(*p)));
}

#[test]
fn count_helpers_match_the_samplers() {
    // A cube, large against r: the interior density is VOLUME_DENSITY within 5%, and the total
    // count (boundary layers pack a little denser) within 15% of the target.
    let side = 0.2f64;
    let target = 8000;
    let r = radius_for_volume_count(side.powi(3), target).unwrap();
    let h = side as f32 / 2.0;
    let pts = poisson_volume(
        |_| true,
        Vec3::splat(-h),
        Vec3::splat(h),
        r,
        &PoissonOptions::default(),
    )
    .unwrap();
    let ratio = pts.len() as f64 / target as f64;
    assert!((0.95..1.15).contains(&ratio), "volume count ratio {ratio}");
    let inner = h - 2.0 * r;
    let n_inner = pts.iter().filter(|p| p.abs().max_element() < inner).count();
    let density = n_inner as f64 * (r as f64).powi(3) / (2.0 * inner as f64).powi(3);
    assert!(
        (density / sampling::VOLUME_DENSITY - 1.0).abs() < 0.05,
        "interior density {density}"
    );
    // A sphere surface.
    let m = icosphere(0.1, 4);
    let area = surface_area(&m);
    assert!((area / (4.0 * std::f64::consts::PI * 0.01) - 1.0).abs() < 0.01);
    let r = radius_for_area_count(area, 2000).unwrap();
    let s = poisson_surface(&m, r, &PoissonOptions::default()).unwrap();
    let ratio = s.points.len() as f64 / 2000.0;
    assert!((0.95..1.05).contains(&ratio), "surface count ratio {ratio}");
    assert!(radius_for_volume_count(0.0, 10).is_err());
    assert!(radius_for_area_count(1.0, 0).is_err());
    assert!(matches!(
        radius_for_volume_count(f64::NAN, 10),
        Err(SamplingError::InvalidCount { .. })
    ));
}

#[test]
fn surface_samples_lie_on_their_faces_and_cover() {
    let m = icosphere(0.1, 4);
    let r = 0.01;
    let s = poisson_surface(&m, r, &PoissonOptions::default()).unwrap();
    assert_eq!(s.points.len(), s.faces.len());
    assert_eq!(s.points.len(), s.barycentrics.len());
    assert!(min_distance(&s.points) >= r);
    for ((p, &f), b) in s.points.iter().zip(&s.faces).zip(&s.barycentrics) {
        assert!(b.iter().all(|&x| (-1e-6..=1.0 + 1e-6).contains(&x)));
        assert!((b[0] + b[1] + b[2] - 1.0).abs() < 1e-5);
        let c = m.face_positions(f as usize);
        let q = c[0] * b[0] + c[1] * b[1] + c[2] * b[2];
        assert!(q.distance(*p) < 1e-6);
    }
    // Coverage: random points on the surface have a sample within 2r.
    let q = MeshQuery::new(&m);
    let mut rng = Pcg64Mcg::seed_from_u64(5);
    for _ in 0..1000 {
        let d = Vec3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        if d.length() < 0.1 {
            continue;
        }
        let on = q.closest_point(d.normalize() * 0.1).point;
        assert!(nearest(&s.points, on) < 2.0 * r);
    }
    let again = poisson_surface(&m, r, &PoissonOptions::default()).unwrap();
    assert_eq!(s, again);
    // Precomputed areas give the same samples; areas of another mesh are refused.
    let areas = sampling::face_areas(&m);
    assert_eq!(areas.len(), m.face_count());
    assert_eq!(areas.iter().sum::<f64>(), surface_area(&m));
    let with = sampling::poisson_surface_with_areas(&m, &areas, r, &PoissonOptions::default());
    assert_eq!(with.unwrap(), s);
    assert!(matches!(
        sampling::poisson_surface_with_areas(&m, &areas[1..], r, &PoissonOptions::default()),
        Err(SamplingError::AreaCount { areas: a, faces: f }) if a + 1 == f
    ));
    let other = poisson_surface(&m, r, &PoissonOptions::default().with_seed(1)).unwrap();
    assert_ne!(s.points, other.points);
}

#[test]
fn sampling_in_an_sdf_grid() {
    let grid = Grid3::around(Vec3::splat(-0.1), Vec3::splat(0.1), 0.005, 2, 1 << 24).unwrap();
    let sdf = SdfGrid::from_fn(grid, f32::INFINITY, |p| p.length() - 0.08);
    let pts = sampling::poisson_in_sdf(&sdf, 0.01, &PoissonOptions::default()).unwrap();
    assert!(pts.len() > 700);
    // Trilinear interpolation of a convex function over-estimates it, so these are truly inside.
    assert!(pts.iter().all(|p| p.length() < 0.08));
    assert!(min_distance(&pts) >= 0.01);
}

#[test]
fn errors_are_typed() {
    let o = PoissonOptions::default();
    let (lo, hi) = (Vec3::ZERO, Vec3::ONE);
    for r in [0.0, -1.0, f32::NAN, f32::INFINITY] {
        assert!(matches!(
            poisson_volume(|_| true, lo, hi, r, &o),
            Err(SamplingError::InvalidRadius { .. })
        ));
    }
    assert!(matches!(
        poisson_volume(|_| true, hi, lo, 0.1, &o),
        Err(SamplingError::InvalidBox { .. })
    ));
    assert!(matches!(
        poisson_volume(|_| true, lo, Vec3::splat(f32::NAN), 0.1, &o),
        Err(SamplingError::InvalidBox { .. })
    ));
    assert!(matches!(
        poisson_volume(|_| true, lo, hi, 1e-5, &o),
        Err(SamplingError::TooManyCells { .. })
    ));
    assert!(
        poisson_volume(|_| false, lo, hi, 0.1, &o)
            .unwrap()
            .is_empty()
    );
    let m = icosphere(0.1, 2);
    assert!(matches!(
        poisson_surface(&m, 1e-6, &o),
        Err(SamplingError::TooManyCells { .. })
    ));
    assert!(matches!(
        poisson_surface(&m, -1.0, &o),
        Err(SamplingError::InvalidRadius { .. })
    ));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(16))]
    #[test]
    fn min_distance_holds_for_any_radius_and_seed(r in 0.015f32..0.05, seed in 0u64..u64::MAX,
                                                   ex in 0.05f32..0.2) {
        let hi = Vec3::new(ex, 0.1, 0.07);
        let pts = poisson_volume(|p| p.x + p.y < 0.1, Vec3::ZERO, hi, r,
                                 &PoissonOptions::default().with_seed(seed)).unwrap();
        prop_assert!(!pts.is_empty());
        prop_assert!(min_distance(&pts) >= r);
        prop_assert!(pts.iter().all(|p| p.x + p.y < 0.1 && p.cmpge(Vec3::ZERO).all() && p.cmple(hi).all()));
    }
}

/// `poisson_surface`'s documented algorithm, serially and by brute force: chunk areas summed in
/// face order, area-stratified candidate counts per chunk, one stream of four draws per
/// candidate (f64 jitter of its area stratum within the chunk, located by binary search; two
/// f32 barycentrics; u32 key), acceptance
/// against every accepted sample in the order (phase, slab, key, index), output slab by slab.
fn serial_surface(mesh: &TriMesh, r: f32, seed: u64, per_r2: f64) -> SurfaceSamples {
    let areas: Vec<f64> = (0..mesh.face_count())
        .map(|f| {
            let [a, b, c] = mesh.face_positions(f).map(|v| v.as_dvec3());
            0.5 * (b - a).cross(c - a).length()
        })
        .collect();
    let chunks: Vec<&[f64]> = areas.chunks(sampling::SURFACE_CHUNK_FACES).collect();
    let mut prefix = vec![0.0f64];
    for c in &chunks {
        let sum: f64 = c.iter().sum();
        prefix.push(prefix.last().unwrap() + sum);
    }
    let total = *prefix.last().unwrap();
    let n = (per_r2 * total / (r as f64 * r as f64)).ceil() as usize;
    let bound = |c: usize| {
        if c == chunks.len() {
            n
        } else {
            (n as f64 * prefix[c] / total).floor() as usize
        }
    };
    // One stream, four draws per candidate, chunk after chunk.
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    let mut cands = Vec::new();
    for (c, chunk) in chunks.iter().enumerate() {
        let mut cdf = Vec::new();
        let mut acc = 0.0;
        for a in chunk.iter() {
            acc += a;
            cdf.push(acc);
        }
        let m = bound(c + 1) - bound(c);
        for t in 0..m {
            let x: f64 = (t as f64 + rng.random::<f64>()) / m as f64 * acc;
            let f = c * sampling::SURFACE_CHUNK_FACES
                + cdf.partition_point(|&v| v <= x).min(cdf.len() - 1);
            let (mut u, mut v): (f32, f32) = (rng.random(), rng.random());
            if u + v > 1.0 {
                u = 1.0 - u;
                v = 1.0 - v;
            }
            let key: u32 = rng.random();
            let bary = [1.0 - u - v, u, v];
            let [a, b, c] = mesh.face_positions(f);
            let p = (a.as_dvec3() * bary[0] as f64
                + b.as_dvec3() * bary[1] as f64
                + c.as_dvec3() * bary[2] as f64)
                .as_vec3();
            cands.push((p, f as u32, bary, key));
        }
    }
    // Slabs across the longest axis; even slabs first, then odd ones, each by (key, index).
    let (lo, hi) = mesh.bounding_box();
    let ext = hi - lo;
    let ax = if ext.x >= ext.y && ext.x >= ext.z {
        0
    } else if ext.y >= ext.z {
        1
    } else {
        2
    };
    let n_slabs = ((ext[ax] / (2.0 * r)).floor() as usize).clamp(1, sampling::MAX_SURFACE_SLABS);
    let width = ext[ax] / n_slabs as f32;
    let slab = |p: Vec3| (((p[ax] - lo[ax]) / width).floor().max(0.0) as usize).min(n_slabs - 1);
    let mut order: Vec<(usize, usize, u32, usize)> = cands
        .iter()
        .enumerate()
        .map(|(i, c)| (slab(c.0) % 2, slab(c.0), c.3, i))
        .collect();
    order.sort();
    let mut accepted: Vec<(usize, usize)> = Vec::new();
    let mut points: Vec<Vec3> = Vec::new();
    for &(_, s, _, i) in &order {
        let p = cands[i].0;
        if points.iter().all(|q| q.distance_squared(p) >= r * r) {
            points.push(p);
            accepted.push((s, i));
        }
    }
    // Output slab by slab, in acceptance order (a stable sort by slab).
    accepted.sort_by_key(|&(s, _)| s);
    let mut out = SurfaceSamples::default();
    for (_, i) in accepted {
        out.points.push(cands[i].0);
        out.faces.push(cands[i].1);
        out.barycentrics.push(cands[i].2);
    }
    out
}

#[test]
fn surface_area_is_the_sum_in_face_order() {
    let m = icosphere(0.1, 3);
    let mut serial = 0.0f64;
    for f in 0..m.face_count() {
        let [a, b, c] = m.face_positions(f).map(|v| v.as_dvec3());
        serial += 0.5 * (b - a).cross(c - a).length();
    }
    assert_eq!(surface_area(&m), serial);
}

/// A random union of balls as an SDF grid (clamped to a band, like the facade's grids).
fn balls_sdf(centres: &[(f32, f32, f32, f32)], voxel: f32) -> SdfGrid {
    let grid = Grid3::around(Vec3::splat(-0.1), Vec3::splat(0.1), voxel, 2, 1 << 24).unwrap();
    let band = 2.0 * voxel;
    SdfGrid::from_fn(grid, band, |p| {
        centres
            .iter()
            .map(|&(x, y, z, r)| (p - Vec3::new(x, y, z)).length() - r)
            .fold(f32::MAX, f32::min)
            .clamp(-band, band)
    })
}

#[test]
fn sdf_below_is_thread_count_independent() {
    let sdf = balls_sdf(&[(0.0, 0.0, 0.0, 0.06), (0.05, 0.05, 0.0, 0.03)], 0.004);
    let o = PoissonOptions::default().with_seed(9);
    let a = poisson_in_sdf_below(&sdf, -0.002, 0.006, &o).unwrap();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let b = pool.install(|| poisson_in_sdf_below(&sdf, -0.002, 0.006, &o).unwrap());
    assert!(a.len() > 1000, "{}", a.len());
    assert_eq!(a, b);
    assert!(a.iter().all(|p| sdf.sample(*p) < -0.002));
    let m = icosphere(0.1, 4);
    let s1 = poisson_surface(&m, 0.002, &o).unwrap();
    let s2 = pool.install(|| poisson_surface(&m, 0.002, &o).unwrap());
    assert!(s1.points.len() > 4000, "{}", s1.points.len());
    assert_eq!(s1, s2);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(6))]
    /// Skipping lattice cells by the voxel mask changes nothing: the masked sampler returns
    /// exactly the samples of the unmasked closure (same random stream, same acceptances).
    #[test]
    fn sdf_below_equals_the_unmasked_closure(
        balls in proptest::collection::vec(
            (-0.07f32..0.07, -0.07f32..0.07, -0.07f32..0.07, 0.01f32..0.05), 1..4),
        level_frac in -0.5f32..0.3, r in 0.004f32..0.012, voxel in 0.003f32..0.008,
        seed in 0u64..u64::MAX,
    ) {
        let sdf = balls_sdf(&balls, voxel);
        let level = level_frac * r;
        let o = PoissonOptions::default().with_seed(seed);
        let g = sdf.grid();
        let want = poisson_volume(|p| sdf.sample(p) < level, g.origin, g.max_corner(), r, &o)
            .unwrap();
        let got = poisson_in_sdf_below(&sdf, level, r, &o).unwrap();
        prop_assert_eq!(got, want);
    }

    /// The surface sampler (parallel candidate chunks, two phases of parallel slabs with
    /// grids) reproduces a serial brute-force reference of its documented algorithm exactly.
    #[test]
    fn surface_equals_the_serial_reference(
        radius in 0.05f32..0.2, r_frac in 0.05f32..0.08, seed in 0u64..u64::MAX,
    ) {
        let m = icosphere(radius, 3);
        let r = r_frac * radius;
        let got = poisson_surface(&m, r, &PoissonOptions::default().with_seed(seed)).unwrap();
        let want = serial_surface(&m, r, seed, sampling::DEFAULT_SURFACE_CANDIDATES_PER_R2 as f64);
        prop_assert!(got.points.len() > 100);
        prop_assert_eq!(got, want);
    }
}
