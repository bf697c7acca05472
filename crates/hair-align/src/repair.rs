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
    let (m, _) = TriMesh::with_attributes(p.to_vec(), out, attrs, Validation::Clean)
        .map_err(|e| AlignError::Mesh(e.to_string()))?;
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
    let (m, _) = TriMesh::new(positions, tris, Validation::Clean)
        .map_err(|e| AlignError::Mesh(e.to_string()))?;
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

/// Cell size of [`weld_vertices`]'s hash grid, in tolerances: a vertex farther than the
/// tolerance from every face of its cell (most vertices) is only compared within its cell.
const WELD_CELL_TOLERANCES: f64 = 64.0;

/// Merges vertices closer than `tolerance`, like `hair_mesh::topology::weld_vertices` but
/// sort-based and parallel (that one walks a `HashMap` grid serially: ~1 s on 500k vertices).
///
/// Each vertex `i` points to the smallest index `j` with `|p_j − p_i| ≤ tolerance` (found in
/// its cell of a grid of [`WELD_CELL_TOLERANCES`]-tolerance cubes, and in the neighbouring
/// cells only across the faces it lies within `tolerance` of); chains are followed, so a vertex
/// joins the smallest index of its chain. New vertices are numbered in order of their
/// representative (first occurrence), whose attributes (normal, colour, UV) they keep; faces
/// that collapse are removed. For clusters of copies much tighter than `tolerance` and farther
/// apart than it (a soup's duplicated vertices) this is exactly the hair-mesh result.
/// `tolerance ≤ 0`, NaN or infinite merges exact duplicates only.
///
/// Returns the welded mesh and `remap` (`remap[old] = new`, shape `[mesh.vertex_count()]`).
///
/// # Units
/// `tolerance` in metres.
///
/// # Errors
/// [`AlignError::Mesh`] when every face collapsed.
pub fn weld_vertices(mesh: &TriMesh, tolerance: f32) -> Result<(TriMesh, Vec<u32>), AlignError> {
    let p = mesh.positions();
    let n = p.len();
    let exact = !(tolerance.is_finite() && tolerance > 0.0);
    let cell = WELD_CELL_TOLERANCES * tolerance as f64;
    let inv = if exact { 0.0 } else { 1.0 / cell };
    let key_of = |q: Vec3| -> [i64; 3] {
        if exact {
            // +0.0 and −0.0 weld together.
            (q + Vec3::ZERO).to_array().map(|c| c.to_bits() as i64)
        } else {
            [q.x, q.y, q.z].map(|c| (c as f64 * inv).floor() as i64)
        }
    };
    let mut order: Vec<([i64; 3], u32)> = p
        .par_iter()
        .enumerate()
        .map(|(i, q)| (key_of(*q), i as u32))
        .collect();
    order.par_sort_unstable();
    // The run of `order` holding cell `k` (ascending vertex index within it).
    let run = |k: [i64; 3]| -> &[([i64; 3], u32)] {
        let lo = order.partition_point(|e| e.0 < k);
        let hi = lo + order[lo..].partition_point(|e| e.0 == k);
        &order[lo..hi]
    };
    let tol2 = tolerance * tolerance;
    // First vertex of a run within the tolerance of q (the run is sorted by index).
    let first_near = |r: &[([i64; 3], u32)], q: Vec3| -> Option<u32> {
        r.iter()
            .map(|e| e.1)
            .find(|&j| exact || (p[j as usize] - q).length_squared() <= tol2)
    };
    let mut rep: Vec<u32> = order
        .par_iter()
        .with_min_len(1024)
        .enumerate()
        .map(|(s, &(k, i))| {
            let q = p[i as usize];
            // This cell's run: from the first entry with key k.
            let start = s - order[..s].iter().rev().take_while(|e| e.0 == k).count();
            let end = s + order[s..].iter().take_while(|e| e.0 == k).count();
            let mut best = first_near(&order[start..end], q).unwrap_or(i).min(i);
            if !exact {
                // Neighbour cells across the faces q is within the tolerance of (at most one
                // face per axis: the cell is much wider than two tolerances).
                let side: [i64; 3] = std::array::from_fn(|a| {
                    let (c, lo) = (q[a] as f64, k[a] as f64 * cell);
                    if c - lo <= tolerance as f64 {
                        -1
                    } else if lo + cell - c <= tolerance as f64 {
                        1
                    } else {
                        0
                    }
                });
                for mask in 1..8usize {
                    if (0..3).any(|a| mask >> a & 1 == 1 && side[a] == 0) {
                        continue;
                    }
                    let nk: [i64; 3] = std::array::from_fn(|a| {
                        k[a] + if mask >> a & 1 == 1 { side[a] } else { 0 }
                    });
                    if let Some(j) = first_near(run(nk), q) {
                        best = best.min(j);
                    }
                }
            }
            best
        })
        .collect();
    // `rep` is in `order` order: scatter to vertex order, then follow chains (rep[i] ≤ i, so
    // one pass in index order resolves them).
    let mut to_vertex = vec![0u32; n];
    for (&(_, i), &r) in order.iter().zip(&rep) {
        to_vertex[i as usize] = r;
    }
    rep = to_vertex;
    let mut remap = vec![0u32; n];
    let mut reps: Vec<u32> = Vec::new();
    for i in 0..n {
        let r = rep[rep[i] as usize];
        rep[i] = r;
        remap[i] = if r as usize == i {
            reps.push(i as u32);
            (reps.len() - 1) as u32
        } else {
            remap[r as usize]
        };
    }
    let positions = reps.iter().map(|&i| p[i as usize]).collect();
    let triangles = mesh
        .triangles()
        .par_iter()
        .map(|t| t.map(|v| remap[v as usize]))
        .collect();
    fn pick<T: Copy + Send + Sync>(v: Option<&[T]>, old: &[u32]) -> Option<Vec<T>> {
        v.map(|v| old.par_iter().map(|&i| v[i as usize]).collect())
    }
    let attrs = VertexAttributes {
        normals: pick(mesh.normals(), &reps),
        colors: pick(mesh.colors(), &reps),
        uvs: pick(mesh.uvs(), &reps),
        texture: mesh.texture().cloned(),
    };
    let (welded, _) = TriMesh::with_attributes(positions, triangles, attrs, Validation::Clean)
        .map_err(|e| AlignError::Mesh(format!("welding: {e}")))?;
    Ok((welded, remap))
}

#[cfg(test)]
mod weld_tests {
    use super::*;

    /// A soup of `mesh` (three own vertices per face) with copies jittered by `jitter`.
    fn soup(mesh: &TriMesh, jitter: f32) -> TriMesh {
        let p = mesh.positions();
        let mut pos = Vec::new();
        let mut tri = Vec::new();
        for (f, t) in mesh.triangles().iter().enumerate() {
            let b = pos.len() as u32;
            for (c, &i) in t.iter().enumerate() {
                // Deterministic pseudo-random jitter per copy.
                let h = ((f * 3 + c) as u32).wrapping_mul(2_654_435_761);
                let d = Vec3::new(
                    (h & 0xff) as f32 / 255.0 - 0.5,
                    (h >> 8 & 0xff) as f32 / 255.0 - 0.5,
                    (h >> 16 & 0xff) as f32 / 255.0 - 0.5,
                );
                pos.push(p[i as usize] + jitter * d);
            }
            tri.push([b, b + 1, b + 2]);
        }
        TriMesh::new(pos, tri, Validation::Strict).expect("soup").0
    }

    #[test]
    fn weld_matches_hair_mesh_on_soups_and_restores_the_indexed_mesh() {
        let s = hair_mesh::primitives::icosphere(0.1, 4);
        for (jitter, tol) in [(0.0, 0.0), (0.0, 1e-6), (1e-7, 1e-5), (2e-6, 1e-4)] {
            let m = soup(&s, jitter);
            let (a, ra) = weld_vertices(&m, tol).expect("weld");
            let (b, rb) = hair_mesh::topology::weld_vertices(&m, tol).expect("hair-mesh weld");
            assert_eq!(ra, rb, "jitter {jitter} tol {tol}");
            assert_eq!(a.triangles(), b.triangles());
            assert_eq!(a.positions(), b.positions());
            assert_eq!(
                a.vertex_count(),
                s.vertex_count(),
                "jitter {jitter} tol {tol}"
            );
            assert_eq!(a.face_count(), s.face_count());
        }
        // Too small a tolerance for the jitter: nothing welds.
        let m = soup(&s, 1e-4);
        let (a, _) = weld_vertices(&m, 1e-7).expect("weld");
        assert_eq!(a.vertex_count(), m.vertex_count());
        // Every face collapses into one vertex: an error, not a panic.
        assert!(weld_vertices(&m, 1.0).is_err());
        assert!(weld_vertices(&m, f32::INFINITY).is_ok());
    }

    #[test]
    fn weld_across_cell_faces() {
        // Copies straddling a grid cell face (the cell is 64 tolerances) still weld.
        let tol = 1e-3f32;
        let face = (WELD_CELL_TOLERANCES as f32) * tol * 3.0;
        let p = vec![
            Vec3::new(face - 1e-4, 0.01, 0.02),
            Vec3::new(0.5, 0.01, 0.02),
            Vec3::new(0.3, 0.4, 0.02),
            Vec3::new(face + 1e-4, 0.01, 0.02),
        ];
        let m = TriMesh::new(p, vec![[0, 1, 2], [3, 2, 1]], Validation::Strict)
            .expect("m")
            .0;
        let (w, remap) = weld_vertices(&m, tol).expect("weld");
        assert_eq!(remap, vec![0, 1, 2, 0]);
        assert_eq!(w.vertex_count(), 3);
    }
}
