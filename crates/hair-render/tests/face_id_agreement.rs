//! The face-id buffer agrees with independent ray casts (parry3d's BVH) at pixel centres.
//!
//! Done-when criterion of the render issue: ≥ 99.9 % of covered pixels agree; the rest are at
//! triangle edges (the ray hits a face sharing the pixel's surface point at the same depth, or
//! slips through the crack between two faces to a farther surface: never a nearer one), or
//! at depth ties between coincident faces.

use glam::Vec3;
use hair_mesh::{TriMesh, Validation};
use hair_render::procedural::{grooved_head, unit_hash};
use hair_render::{NO_FACE, RasterOptions, ViewOptions, rasterize, standard_views};
use parry3d::query::Ray;
use parry3d::shape::{CompositeShapeRef, TriMesh as ParryMesh};

struct Agreement {
    covered: usize,
    agree: usize,
    edge_disagree: usize,
    other_disagree: usize,
    empty_but_hit: usize,
}

fn check(mesh: &TriMesh, size: u32) -> Agreement {
    let parry = ParryMesh::new(mesh.positions().to_vec(), mesh.triangles().to_vec())
        .expect("valid mesh for parry");
    let (lo, hi) = mesh.bounding_box();
    let views = standard_views(lo, hi, &ViewOptions::default().with_size(size)).unwrap();
    let mut a = Agreement {
        covered: 0,
        agree: 0,
        edge_disagree: 0,
        other_disagree: 0,
        empty_but_hit: 0,
    };
    for v in &views {
        let cam = &v.camera;
        let g = rasterize(mesh, cam, &RasterOptions::default()).unwrap();
        for y in 0..cam.height {
            for x in 0..cam.width {
                let i = g.index(x, y);
                let (o, d) = cam.ray(hair_render::Camera::pixel_center(x, y));
                let hit = CompositeShapeRef(&parry).cast_local_ray_and_get_normal(
                    &Ray::new(o, d),
                    f32::MAX,
                    false,
                );
                let f = g.face_id[i];
                match (f == NO_FACE, hit) {
                    (true, None) => {}
                    (true, Some(_)) => a.empty_but_hit += 1,
                    (false, None) => {
                        a.covered += 1;
                        // A silhouette pixel whose centre parry's f32 ray test misses.
                        let [b1, b2] = g.bary[i];
                        let min_bary = (1.0 - b1 - b2).min(b1).min(b2);
                        if min_bary < 0.02 {
                            a.edge_disagree += 1;
                        } else {
                            eprintln!(
                                "{}: pixel {x},{y} face {f} bary {:?}: ray missed",
                                v.name, g.bary[i]
                            );
                            a.other_disagree += 1;
                        }
                    }
                    (false, Some((tri, h))) => {
                        a.covered += 1;
                        if tri == f {
                            a.agree += 1;
                            continue;
                        }
                        // Same surface point (depth) and the pixel lies on the face's edge.
                        let p_hit = o + d * h.time_of_impact;
                        let p_ras = g.world_point(cam, x, y).unwrap();
                        let [b1, b2] = g.bary[i];
                        let min_bary = (1.0 - b1 - b2).min(b1).min(b2);
                        let scale = (hi - lo).length();
                        let t_ras = (p_ras - o).length();
                        let same_point = (p_hit - p_ras).length() < 1e-3 * scale;
                        // At an edge the f32 ray test may also slip through the crack between
                        // two faces and hit a farther surface; the raster must never be farther.
                        let crack = t_ras < h.time_of_impact;
                        // Coincident faces (duplicated card geometry) tie in depth anywhere.
                        let coincident = (p_hit - p_ras).length() < 1e-5 * scale;
                        if coincident || (min_bary < 0.02 && (same_point || crack)) {
                            a.edge_disagree += 1;
                        } else {
                            eprintln!(
                                "{}: pixel {x},{y} raster face {f} at {p_ras:?} bary {:?}, ray face {tri} at {p_hit:?}",
                                v.name, g.bary[i]
                            );
                            a.other_disagree += 1;
                        }
                    }
                }
            }
        }
    }
    a
}

fn assert_agreement(name: &str, a: &Agreement) {
    let frac = a.agree as f64 / a.covered as f64;
    eprintln!(
        "{name}: covered {}, agree {} ({:.4} %), edge/depth ties {}, other {}, empty-but-hit {}",
        a.covered,
        a.agree,
        100.0 * frac,
        a.edge_disagree,
        a.other_disagree,
        a.empty_but_hit
    );
    assert!(a.covered > 10_000, "{name}: too few covered pixels");
    assert!(frac >= 0.999, "{name}: agreement {frac}");
    // Every disagreement is an edge tie, and silhouettes agree up to edge ties.
    assert_eq!(a.other_disagree, 0, "{name}");
    assert!(
        (a.empty_but_hit as f64) < 1e-3 * a.covered as f64,
        "{name}: {} empty pixels hit by rays",
        a.empty_but_hit
    );
}

#[test]
fn agrees_on_a_closed_grooved_head() {
    let mesh = grooved_head(60, 120, 24, 0.04);
    let a = check(&mesh, 160);
    assert_agreement("grooved head", &a);
}

#[test]
fn agrees_on_a_soup() {
    // Head + a second, interpenetrating shell with flipped winding + random loose triangles.
    let head = grooved_head(40, 80, 16, 0.05);
    let (mut p, mut t, _) = head.into_parts();
    let shell = grooved_head(30, 50, 10, 0.02);
    let n = p.len() as u32;
    p.extend(
        shell
            .positions()
            .iter()
            .map(|q| *q * Vec3::new(1.1, 0.8, 1.05) + Vec3::new(0.0, 0.04, -0.02)),
    );
    t.extend(
        shell
            .triangles()
            .iter()
            .map(|f| [f[0] + n, f[2] + n, f[1] + n]),
    );
    for k in 0..300u64 {
        let c = Vec3::new(
            unit_hash(1, 3 * k) - 0.5,
            unit_hash(1, 3 * k + 1) - 0.5,
            unit_hash(1, 3 * k + 2) - 0.5,
        ) * 0.3;
        let b = p.len() as u32;
        for j in 0..3u64 {
            let e = Vec3::new(
                unit_hash(2, 9 * k + 3 * j) - 0.5,
                unit_hash(2, 9 * k + 3 * j + 1) - 0.5,
                unit_hash(2, 9 * k + 3 * j + 2) - 0.5,
            ) * 0.04;
            p.push(c + e);
        }
        t.push([b, b + 1, b + 2]);
    }
    let mesh = TriMesh::new(p, t, Validation::Clean).unwrap().0;
    let a = check(&mesh, 160);
    assert_agreement("soup", &a);
}

fn fixture(rel: &str) -> TriMesh {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures")
        .join(rel);
    hair_mesh::io::read_mesh(&path, Validation::Clean)
        .unwrap_or_else(|e| panic!("fixture {rel}: {e}"))
        .0
}

/// Bust + hair as one scene (the hair's faces come after the bust's), framed on the hair.
fn bust_with(hair: &str) -> TriMesh {
    let bust = fixture("bust/bust.obj");
    let hair = fixture(&format!("hair/{hair}/hair.obj"));
    let (mut p, mut t, _) = bust.into_parts();
    let n = p.len() as u32;
    p.extend_from_slice(hair.positions());
    t.extend(hair.triangles().iter().map(|f| f.map(|i| i + n)));
    TriMesh::new(p, t, Validation::Clean).unwrap().0
}

#[test]
fn agrees_on_the_bust_and_hair_fixtures() {
    for hair in ["long01", "ponytail01"] {
        let mesh = bust_with(hair);
        let a = check(&mesh, 256);
        assert_agreement(hair, &a);
    }
}
