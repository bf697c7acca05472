//! Consistent face orientation of a (welded) soup, so that winding numbers and signed distances
//! work on meshes with flipped faces.
//!
//! Faces are visited breadth-first across *manifold* edges (exactly two faces); a neighbour that
//! runs along the shared edge in the same direction as the current face is flipped. Each
//! connected piece is then flipped as a whole when its signed volume
//! `Σ (a − c)·((b − c)×(d − c)) / 6` (c = the piece's centroid, so holes matter little) is
//! negative, making closed pieces outward-oriented. Non-manifold edges do not propagate: pieces
//! joined only through them are oriented independently.
//!
//! Written here because hair-mesh has no orientation repair and no crate of the workspace offers
//! one; cost `O(F)` (half-edges bucketed by vertex with a counting sort).

use glam::{DVec3, Vec3};
use hair_mesh::{TriMesh, Validation, VertexAttributes};
use rayon::prelude::*;

use crate::AlignError;

/// Returns `mesh` with consistently oriented, outward faces (see the module docs) and the number
/// of faces flipped. Vertices and attributes are unchanged.
pub fn orient_outward(mesh: &TriMesh) -> Result<(TriMesh, usize), AlignError> {
    let tris = mesh.triangles();
    let nf = tris.len();
    // Half-edges bucketed by their edge's smaller vertex (a counting sort, O(F)), each bucket
    // ordered by the larger vertex (stable: faces stay in index order): (max, face, forward?).
    let nv = mesh.vertex_count();
    let mut start = vec![0u32; nv + 1];
    for t in tris {
        for k in 0..3 {
            start[t[k].min(t[(k + 1) % 3]) as usize + 1] += 1;
        }
    }
    for v in 0..nv {
        start[v + 1] += start[v];
    }
    let mut he: Vec<(u32, u32, bool)> = vec![(0, 0, false); 3 * nf];
    let mut next = start.clone();
    for (f, t) in tris.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            let slot = &mut next[a.min(b) as usize];
            he[*slot as usize] = (a.max(b), f as u32, a < b);
            *slot += 1;
        }
    }
    // Adjacency: per face up to 3 (neighbour, same_direction) across manifold edges.
    let mut adj: Vec<[(u32, bool); 3]> = vec![[(u32::MAX, false); 3]; nf];
    let mut fill = vec![0u8; nf];
    for v in 0..nv {
        let bucket = &mut he[start[v] as usize..start[v + 1] as usize];
        bucket.sort_by_key(|e| e.0);
        let mut i = 0;
        while i < bucket.len() {
            let mut j = i + 1;
            while j < bucket.len() && bucket[j].0 == bucket[i].0 {
                j += 1;
            }
            if j - i == 2 {
                let (x, y) = (bucket[i], bucket[i + 1]);
                let same = x.2 == y.2;
                for (f, g) in [(x.1, y.1), (y.1, x.1)] {
                    let s = &mut fill[f as usize];
                    if (*s as usize) < 3 {
                        adj[f as usize][*s as usize] = (g, same);
                        *s += 1;
                    }
                }
            }
            i = j;
        }
    }
    let mut flip = vec![false; nf];
    let mut seen = vec![false; nf];
    let p = mesh.positions();
    let mut flipped = 0usize;
    let mut queue = std::collections::VecDeque::new();
    let mut piece = Vec::new();
    for start in 0..nf {
        if seen[start] {
            continue;
        }
        piece.clear();
        seen[start] = true;
        queue.push_back(start as u32);
        while let Some(f) = queue.pop_front() {
            piece.push(f);
            for &(g, same) in &adj[f as usize][..fill[f as usize] as usize] {
                if !seen[g as usize] {
                    seen[g as usize] = true;
                    // Same direction on the shared edge → inconsistent → flip relative to f.
                    flip[g as usize] = flip[f as usize] ^ same;
                    queue.push_back(g);
                }
            }
        }
        let corners = |f: u32| {
            let t = tris[f as usize];
            let [a, b, c] = t.map(|i| p[i as usize].as_dvec3());
            if flip[f as usize] {
                [a, c, b]
            } else {
                [a, b, c]
            }
        };
        let mut c = DVec3::ZERO;
        for &f in &piece {
            let [a, b, d] = corners(f);
            c += (a + b + d) / 3.0;
        }
        c /= piece.len() as f64;
        let vol: f64 = piece
            .iter()
            .map(|&f| {
                let [a, b, d] = corners(f);
                (a - c).dot((b - c).cross(d - c))
            })
            .sum();
        if vol < 0.0 {
            for &f in &piece {
                flip[f as usize] = !flip[f as usize];
            }
        }
    }
    let out: Vec<[u32; 3]> = tris
        .par_iter()
        .zip(&flip)
        .map(|(t, &fl)| if fl { [t[0], t[2], t[1]] } else { *t })
        .collect();
    flipped += flip.iter().filter(|f| **f).count();
    let attrs = VertexAttributes {
        normals: mesh.normals().map(<[_]>::to_vec),
        colors: mesh.colors().map(<[_]>::to_vec),
        uvs: mesh.uvs().map(<[_]>::to_vec),
        texture: mesh.texture().cloned(),
    };
    let (m, _) = TriMesh::with_attributes(p.to_vec(), out, attrs, Validation::Clean)?;
    Ok((m, flipped))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flipped_faces_of_a_sphere_are_restored_and_inside_out_is_turned() {
        let s = hair_mesh::primitives::icosphere(1.0, 2);
        let (p, t, _) = s.clone().into_parts();
        let bad: Vec<[u32; 3]> = t
            .iter()
            .enumerate()
            .map(|(i, f)| if i % 3 == 0 { [f[0], f[2], f[1]] } else { *f })
            .collect();
        let m = TriMesh::new(p.clone(), bad, Validation::Strict)
            .expect("m")
            .0;
        assert!(!hair_mesh::topology::is_consistently_oriented(&m));
        let (o, n) = orient_outward(&m).expect("orient");
        assert_eq!(o.triangles(), s.triangles());
        assert_eq!(n, t.len().div_ceil(3));
        let inside_out: Vec<[u32; 3]> = t.iter().map(|f| [f[0], f[2], f[1]]).collect();
        let m = TriMesh::new(p, inside_out, Validation::Strict)
            .expect("m")
            .0;
        let (o, n) = orient_outward(&m).expect("orient");
        assert_eq!(o.triangles(), s.triangles());
        assert_eq!(n, t.len());
    }
}

/// Vertex clustering: vertices in the same cube of side `cell` (a grid anchored at the origin)
/// merge into their mean; faces that collapse are dropped; orientation is kept. Used to thin
/// very fine meshes before an SDF on a much coarser grid (the Hausdorff error is below the cell
/// diagonal `√3·cell`). Returns the mesh unchanged when `cell` is not a positive length.
///
/// Written here (hair-mesh has no decimation); a sort by cell key, `O(V log V + F)`.
///
/// # Units
/// `cell` in metres.
pub fn cluster_vertices(mesh: &TriMesh, cell: f32) -> Result<TriMesh, AlignError> {
    if !(cell.is_finite() && cell > 0.0) {
        return Ok(mesh.clone());
    }
    let p = mesh.positions();
    let inv = 1.0 / cell as f64;
    let key = |q: Vec3| -> (i64, i64, i64) {
        (
            (q.x as f64 * inv).floor() as i64,
            (q.y as f64 * inv).floor() as i64,
            (q.z as f64 * inv).floor() as i64,
        )
    };
    let keys: Vec<(i64, i64, i64)> = p.par_iter().map(|q| key(*q)).collect();
    let mut order: Vec<u32> = (0..p.len() as u32).collect();
    order.par_sort_unstable_by_key(|&i| keys[i as usize]);
    let mut remap = vec![0u32; p.len()];
    let mut sums: Vec<(DVec3, u32)> = Vec::new();
    let mut prev = None;
    for &i in &order {
        let k = keys[i as usize];
        if prev != Some(k) {
            sums.push((DVec3::ZERO, 0));
            prev = Some(k);
        }
        let s = sums.last_mut().expect("pushed above");
        s.0 += p[i as usize].as_dvec3();
        s.1 += 1;
        remap[i as usize] = (sums.len() - 1) as u32;
    }
    let positions: Vec<Vec3> = sums
        .iter()
        .map(|(s, n)| (*s / *n as f64).as_vec3())
        .collect();
    let tris: Vec<[u32; 3]> = mesh
        .triangles()
        .iter()
        .map(|t| t.map(|i| remap[i as usize]))
        .filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
        .collect();
    let (m, _) = TriMesh::new(positions, tris, Validation::Clean)?;
    Ok(m)
}

#[cfg(test)]
mod cluster_tests {
    use super::*;

    #[test]
    fn clustering_thins_a_fine_sphere_and_keeps_its_shape() {
        let s = hair_mesh::primitives::icosphere(0.1, 5);
        let same = cluster_vertices(&s, 0.0).expect("off");
        assert_eq!(same.face_count(), s.face_count());
        let c = cluster_vertices(&s, 0.01).expect("cluster");
        assert!(c.face_count() < s.face_count() / 2, "{}", c.face_count());
        for p in c.positions() {
            assert!((p.length() - 0.1).abs() < 0.01 * 3f32.sqrt(), "{p}");
        }
        let q = MeshQueryAlias::new(&c);
        assert!(q.is_inside(Vec3::ZERO));
        assert!(!q.is_inside(Vec3::splat(0.09)));
    }
    use hair_mesh::MeshQuery as MeshQueryAlias;
}
