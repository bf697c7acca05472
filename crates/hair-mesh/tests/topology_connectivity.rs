//! Topology: CSR adjacency, edges, boundary loops, components, non-manifold reports,
//! welding and sub-mesh extraction, checked on closed, open and soup meshes.

use glam::{Vec2, Vec3};
use hair_mesh::primitives::{cylinder, grid, icosphere};
use hair_mesh::topology::{self, TopologyError};
use hair_mesh::{TriMesh, Validation, VertexAttributes};
use proptest::prelude::*;

fn concat(a: &TriMesh, b: &TriMesh) -> TriMesh {
    let mut p = a.positions().to_vec();
    let n = p.len() as u32;
    p.extend_from_slice(b.positions());
    let mut t = a.triangles().to_vec();
    t.extend(b.triangles().iter().map(|f| f.map(|i| i + n)));
    TriMesh::new(p, t, Validation::Strict).unwrap().0
}

/// Every face gets its own three vertices (a "soup" as LRMs produce).
fn explode(m: &TriMesh) -> TriMesh {
    let mut p = Vec::new();
    let mut t = Vec::new();
    for f in 0..m.face_count() {
        let k = p.len() as u32;
        p.extend(m.face_positions(f));
        t.push([k, k + 1, k + 2]);
    }
    TriMesh::new(p, t, Validation::Strict).unwrap().0
}

#[test]
fn closed_sphere_counts() {
    let m = icosphere(1.0, 2);
    let (v, f) = (m.vertex_count(), m.face_count());
    let e = topology::edges(&m);
    assert_eq!(e.len() * 2, 3 * f);
    assert_eq!(
        v as i64 - e.len() as i64 + f as i64,
        2,
        "Euler characteristic"
    );
    assert!((0..e.len()).all(|i| e.faces_of(i).len() == 2));
    assert!(topology::is_closed_manifold(&m));
    assert!(topology::is_consistently_oriented(&m));
    assert!(topology::boundary_loops(&m).is_empty());
    assert!(topology::non_manifold(&m).is_empty());

    let vf = topology::vertex_faces(&m);
    let nb = topology::vertex_neighbors(&m);
    assert_eq!(vf.rows(), v);
    assert_eq!(vf.indices.len(), 3 * f);
    for i in 0..v {
        let valence = vf.row(i).len();
        assert!(valence == 5 || valence == 6);
        assert_eq!(nb.row(i).len(), valence);
        assert!(nb.row(i).windows(2).all(|w| w[0] < w[1]));
        for &j in nb.row(i) {
            assert!(nb.row(j as usize).contains(&(i as u32)), "symmetric");
            assert!(e.find(i as u32, j).is_some());
        }
        for &fi in vf.row(i) {
            assert!(m.triangles()[fi as usize].contains(&(i as u32)));
        }
    }
}

#[test]
fn boundary_loops_of_grid_and_tube() {
    let g = grid(2.0, 1.0, 4, 3);
    let loops = topology::boundary_loops(&g);
    assert_eq!(loops.len(), 1);
    let l = &loops[0];
    assert!(l.closed);
    assert_eq!(l.vertices.len(), 2 * (4 + 3));
    // Ordered: consecutive vertices are joined by boundary edges.
    let e = topology::edges(&g);
    for k in 0..l.vertices.len() {
        let (a, b) = (l.vertices[k], l.vertices[(k + 1) % l.vertices.len()]);
        let id = e
            .find(a, b)
            .expect("consecutive loop vertices share an edge");
        assert_eq!(e.faces_of(id).len(), 1);
    }
    // Oriented like the faces (counter-clockwise seen from +Z): positive signed area.
    let p = g.positions();
    let area: f32 = (0..l.vertices.len())
        .map(|k| {
            let a = p[l.vertices[k] as usize];
            let b = p[l.vertices[(k + 1) % l.vertices.len()] as usize];
            a.x * b.y - b.x * a.y
        })
        .sum::<f32>()
        / 2.0;
    assert!((area - 2.0).abs() < 1e-5, "signed area {area}");

    let c = cylinder(0.1, 0.3, 16, 4);
    let loops = topology::boundary_loops(&c);
    assert_eq!(loops.len(), 2);
    assert!(loops.iter().all(|l| l.closed && l.vertices.len() == 16));
    assert!(!topology::is_closed_manifold(&c));
}

#[test]
fn components_and_largest() {
    let a = icosphere(1.0, 1); // 80 faces
    let b = icosphere(0.5, 0).into_parts(); // 20 faces
    let b = TriMesh::new(
        b.0.iter().map(|p| *p + Vec3::X * 5.0).collect(),
        b.1,
        Validation::Strict,
    )
    .unwrap()
    .0;
    let m = concat(&b, &a);
    let c = topology::connected_components(&m);
    assert_eq!(c.count(), 2);
    assert_eq!(c.sizes, vec![20, 80]);
    assert_eq!(c.largest(), 1);
    assert_eq!(c.faces_of(1), (20..100).collect::<Vec<_>>());
    // A soup of the sphere has one component per face until welded.
    let s = explode(&a);
    assert_eq!(topology::connected_components(&s).count(), 80);
}

#[test]
fn non_manifold_edges_and_vertices() {
    // Three faces on the edge (0, 1).
    let p = vec![
        Vec3::ZERO,
        Vec3::X,
        Vec3::Y,
        Vec3::Z,
        Vec3::new(0.5, -1.0, 0.0),
    ];
    let m = TriMesh::new(p, vec![[0, 1, 2], [1, 0, 3], [0, 1, 4]], Validation::Strict)
        .unwrap()
        .0;
    let nm = topology::non_manifold(&m);
    assert_eq!(nm.edges, vec![([0, 1], 3)]);
    // Bow-tie: two triangles touching at vertex 0 only.
    let p = vec![Vec3::ZERO, Vec3::X, Vec3::Y, -Vec3::X, -Vec3::Y];
    let m = TriMesh::new(p, vec![[0, 1, 2], [0, 3, 4]], Validation::Strict)
        .unwrap()
        .0;
    let nm = topology::non_manifold(&m);
    assert!(nm.edges.is_empty());
    assert_eq!(nm.vertices, vec![0]);
    assert!(!topology::is_closed_manifold(&m));
}

#[test]
fn flipped_face_breaks_orientation() {
    let (p, mut t, _) = icosphere(1.0, 1).into_parts();
    t[7] = [t[7][0], t[7][2], t[7][1]];
    let m = TriMesh::new(p, t, Validation::Strict).unwrap().0;
    assert!(topology::is_closed_manifold(&m));
    assert!(!topology::is_consistently_oriented(&m));
}

#[test]
fn weld_restores_the_soup() {
    let a = icosphere(0.2, 2);
    let s = explode(&a);
    assert_eq!(s.vertex_count(), 3 * a.face_count());
    let (w, remap) = topology::weld_vertices(&s, 1e-5).unwrap();
    assert_eq!(w.vertex_count(), a.vertex_count());
    assert_eq!(w.face_count(), a.face_count());
    assert_eq!(remap.len(), s.vertex_count());
    for (old, &new) in remap.iter().enumerate() {
        assert!((s.positions()[old] - w.positions()[new as usize]).length() <= 1e-5);
    }
    assert!(topology::is_closed_manifold(&w));
    assert!(topology::is_consistently_oriented(&w));
    // Exact mode finds the same duplicates here.
    let (w0, _) = topology::weld_vertices(&s, 0.0).unwrap();
    assert_eq!(w0.vertex_count(), a.vertex_count());
}

#[test]
fn weld_collapses_short_edges() {
    // A thin sliver whose two close vertices weld: the face disappears, the quad stays.
    let p = vec![
        Vec3::ZERO,
        Vec3::X,
        Vec3::new(1.0, 1.0, 0.0),
        Vec3::new(1.0, 1.0001, 0.0),
        Vec3::Y,
    ];
    let m = TriMesh::new(p, vec![[0, 1, 2], [0, 2, 4], [2, 3, 4]], Validation::Strict)
        .unwrap()
        .0;
    let (w, remap) = topology::weld_vertices(&m, 1e-3).unwrap();
    assert_eq!(remap[3], remap[2]);
    assert_eq!(w.vertex_count(), 4);
    assert_eq!(w.face_count(), 2);
}

#[test]
fn extract_faces_keeps_attributes_and_maps_back() {
    let c = cylinder(0.1, 0.3, 8, 4); // has UVs
    let n = c.vertex_count();
    let (p, t, mut attrs) = c.into_parts();
    attrs.colors = Some(
        (0..n)
            .map(|i| [i as f32 / n as f32, 0.0, 0.0, 1.0])
            .collect(),
    );
    let c = TriMesh::with_attributes(p, t, attrs, Validation::Strict)
        .unwrap()
        .0;
    // The bottom ring of faces.
    let faces: Vec<usize> = (0..16).collect();
    let (sub, old) = topology::extract_faces(&c, &faces).unwrap();
    assert_eq!(sub.face_count(), 16);
    assert_eq!(sub.vertex_count(), 16);
    assert!(old.windows(2).all(|w| w[0] < w[1]));
    for (new, &o) in old.iter().enumerate() {
        assert_eq!(sub.positions()[new], c.positions()[o as usize]);
        assert_eq!(sub.uvs().unwrap()[new], c.uvs().unwrap()[o as usize]);
        assert_eq!(sub.colors().unwrap()[new], c.colors().unwrap()[o as usize]);
    }
    for (f, t) in faces.iter().zip(sub.triangles()) {
        assert_eq!(t.map(|i| old[i as usize]), c.triangles()[*f]);
    }
    assert_eq!(topology::boundary_loops(&sub).len(), 2);
    assert_eq!(
        topology::extract_faces(&c, &[999]).unwrap_err(),
        TopologyError::FaceOutOfRange {
            face: 999,
            face_count: 64
        }
    );
    assert!(topology::extract_faces(&c, &[]).is_err());
    let _ = Vec2::ZERO;
    let _ = VertexAttributes::default();
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 32, ..ProptestConfig::default() })]

    /// Welding a jittered soup (jitter ≪ tolerance ≪ edge length) restores the closed sphere,
    /// wherever the sphere sits and however it is scaled.
    #[test]
    fn weld_is_translation_and_scale_invariant(
        off in prop::array::uniform3(-100.0f32..100.0),
        scale in 0.01f32..10.0,
        seed in any::<u64>(),
    ) {
        let a = icosphere(scale, 1);
        let s = explode(&a);
        let mut rng = seed;
        let mut jitter = || {
            rng = rng.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((rng >> 40) as f32 / (1u64 << 24) as f32 - 0.5) * 1e-4 * scale
        };
        let p: Vec<Vec3> = s
            .positions()
            .iter()
            .map(|p| *p + Vec3::from(off) + Vec3::new(jitter(), jitter(), jitter()))
            .collect();
        let s = TriMesh::new(p, s.triangles().to_vec(), Validation::Strict).unwrap().0;
        let (w, _) = topology::weld_vertices(&s, 1e-2 * scale).unwrap();
        prop_assert_eq!(w.vertex_count(), a.vertex_count());
        prop_assert!(topology::is_closed_manifold(&w));
        prop_assert_eq!(topology::connected_components(&w).count(), 1);
    }
}

/// The welding rule by brute force: vertex `i` at the bit-identical position (`+0.0 = −0.0`)
/// of an earlier vertex goes where that one went; otherwise it joins the earlier
/// representative `r` within the tolerance whose tolerance-cube offset `(dx, dy, dz)` from
/// `i`'s, then index, is smallest; else it becomes one. Exact mode: duplicates only.
fn reference_weld(p: &[Vec3], tol: f32) -> Vec<u32> {
    let mut reps: Vec<usize> = Vec::new();
    let mut remap: Vec<u32> = Vec::with_capacity(p.len());
    let inv = 1.0 / tol as f64;
    let cell = |q: Vec3| [q.x, q.y, q.z].map(|c| (c as f64 * inv).floor() as i64);
    let key = |v: Vec3| (v + Vec3::ZERO).to_array().map(f32::to_bits);
    for (i, &q) in p.iter().enumerate() {
        if let Some(j) = (0..i).find(|&j| key(p[j]) == key(q)) {
            remap.push(remap[j]);
            continue;
        }
        let best = if tol > 0.0 {
            let c = cell(q);
            reps.iter()
                .enumerate()
                .filter(|(_, r)| (p[**r] - q).length_squared() <= tol * tol)
                .map(|(n, r)| {
                    let d: [i64; 3] = std::array::from_fn(|a| cell(p[*r])[a] - c[a]);
                    (d, n)
                })
                .filter(|(d, _)| d.iter().all(|x| x.abs() <= 1))
                .min()
                .map(|e| e.1)
        } else {
            None
        };
        remap.push(match best {
            Some(n) => n as u32,
            None => {
                reps.push(i);
                (reps.len() - 1) as u32
            }
        });
    }
    remap
}

/// A mesh over `points` (consecutive triples as faces, after one large face far away that
/// never collapses), so every vertex takes part in welding.
fn mesh_over(points: &[Vec3]) -> TriMesh {
    let mut p = vec![
        Vec3::new(100.0, 0.0, 0.0),
        Vec3::new(101.0, 0.0, 0.0),
        Vec3::new(100.0, 1.0, 0.0),
    ];
    p.extend_from_slice(points);
    let t = (0..p.len() / 3)
        .map(|f| [3 * f as u32, 3 * f as u32 + 1, 3 * f as u32 + 2])
        .collect();
    TriMesh::new(p, t, Validation::Clean).unwrap().0
}

fn check_weld(m: &TriMesh, tol: f32) {
    let (w, remap) = topology::weld_vertices(m, tol).unwrap();
    let want = reference_weld(m.positions(), tol);
    assert_eq!(remap, want, "tolerance {tol}");
    let reps = want.iter().copied().max().map_or(0, |x| x as usize + 1);
    assert_eq!(w.vertex_count(), reps);
    for (old, &new) in remap.iter().enumerate() {
        let d2 = (m.positions()[old] - w.positions()[new as usize]).length_squared();
        assert!(d2 <= tol.max(0.0) * tol.max(0.0));
    }
}

#[test]
fn weld_equals_the_serial_rule_on_jittered_soups() {
    let s = explode(&icosphere(0.1, 4));
    for (jitter, tol) in [
        (0.0, 0.0),
        (0.0, 1e-6),
        (1e-7, 1e-5),
        (2e-6, 1e-4),
        (3e-3, 4e-3),
    ] {
        let p: Vec<Vec3> = s
            .positions()
            .iter()
            .enumerate()
            .map(|(i, q)| {
                let h = (i as u32).wrapping_mul(2_654_435_761);
                let d = Vec3::new(
                    (h & 0xff) as f32 / 255.0 - 0.5,
                    (h >> 8 & 0xff) as f32 / 255.0 - 0.5,
                    (h >> 16 & 0xff) as f32 / 255.0 - 0.5,
                );
                *q + jitter * d
            })
            .collect();
        let m = TriMesh::new(p, s.triangles().to_vec(), Validation::Clean)
            .unwrap()
            .0;
        check_weld(&m, tol);
    }
}

#[test]
fn weld_across_cell_faces_and_in_crowded_cells() {
    // Copies straddling a face of the sorted grid's cells (64 tolerances) still weld.
    let tol = 1e-3f32;
    let face = (topology::WELD_CELL_TOLERANCES as f32) * tol * 3.0;
    let p = vec![
        Vec3::new(face - 1e-4, 0.01, 0.02),
        Vec3::new(0.5, 0.01, 0.02),
        Vec3::new(0.3, 0.4, 0.02),
        Vec3::new(face + 1e-4, 0.01, 0.02),
    ];
    let m = TriMesh::new(p, vec![[0, 1, 2], [3, 2, 1]], Validation::Strict)
        .unwrap()
        .0;
    let (w, remap) = topology::weld_vertices(&m, tol).unwrap();
    assert_eq!(remap, vec![0, 1, 2, 0]);
    assert_eq!(w.vertex_count(), 3);
    // More than WELD_MAX_CELL_VERTICES vertices in one cell: the serial path, same rule.
    let n = 3 * topology::WELD_MAX_CELL_VERTICES;
    let pts: Vec<Vec3> = (0..n)
        .map(|i| {
            let h = (i as u32).wrapping_mul(2_654_435_761);
            Vec3::new(
                (h & 0x3ff) as f32,
                (h >> 10 & 0x3ff) as f32,
                (h >> 20 & 0x3ff) as f32,
            ) * 1e-5
        })
        .collect();
    check_weld(&mesh_over(&pts), 1e-3);
    // Every face collapses: an error, not a panic; an infinite tolerance too.
    let s = explode(&icosphere(0.1, 1));
    assert!(topology::weld_vertices(&s, 1.0).is_err());
    assert!(topology::weld_vertices(&s, f32::INFINITY).is_err());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    /// Dense random clouds (tolerances up to a third of the cloud, so chains and the search
    /// order matter), placed across cell faces: the parallel weld follows the serial rule.
    #[test]
    fn weld_follows_the_serial_rule(
        unit in proptest::collection::vec((0.0f32..1.0, 0.0f32..1.0, 0.0f32..1.0), 3..240),
        dup in proptest::collection::vec(0usize..240, 0..60),
        tol_frac in prop_oneof![Just(0.0f32), 0.005f32..0.3],
        offset in 0.0f32..200.0, scale in 0.01f32..2.0,
    ) {
        let tol = tol_frac * scale;
        let mut pts: Vec<Vec3> = unit
            .iter()
            .map(|&(x, y, z)| Vec3::new(x, y, z) * scale + Vec3::splat(offset * tol))
            .collect();
        // Exact copies (for exact mode and ties).
        for d in dup {
            let q = pts[d % pts.len()];
            pts.push(q);
        }
        check_weld(&mesh_over(&pts), tol);
    }
}
