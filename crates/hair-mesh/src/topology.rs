//! Mesh connectivity: CSR vertex→face and vertex→vertex adjacency, unique edges with their
//! faces, ordered boundary loops, connected components, non-manifold reports, vertex welding
//! and sub-mesh extraction.
//!
//! Everything here accepts soups (see [`crate::mesh`]): duplicate vertices, holes, edges with
//! more than two faces and inconsistent winding are reported, never assumed away. Costs are
//! `O(F log F)` (one sort of the `3F` half-edges) or `O(F)`.

use std::collections::HashMap;

use glam::Vec3;
use rayon::prelude::*;

use crate::mesh::{MeshError, TriMesh, Validation, VertexAttributes};

/// Compressed sparse rows: row `i` is `indices[offsets[i]..offsets[i + 1]]`.
///
/// Shapes: `offsets` has `rows + 1` entries, starting at 0; `indices` has `offsets[rows]`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Csr {
    /// Row starts into `indices`, `rows + 1` entries.
    pub offsets: Vec<usize>,
    /// Concatenated rows.
    pub indices: Vec<u32>,
}

impl Csr {
    /// Row `i`.
    ///
    /// # Panics
    /// If `i >= self.rows()`.
    pub fn row(&self, i: usize) -> &[u32] {
        &self.indices[self.offsets[i]..self.offsets[i + 1]]
    }
    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }
    /// Builds rows from `(row, value)` pairs with a counting sort; values within a row keep
    /// the order of `pairs`.
    fn from_pairs(rows: usize, pairs: impl Iterator<Item = (u32, u32)> + Clone) -> Csr {
        let mut offsets = vec![0usize; rows + 1];
        for (r, _) in pairs.clone() {
            offsets[r as usize + 1] += 1;
        }
        for i in 0..rows {
            offsets[i + 1] += offsets[i];
        }
        let mut fill = offsets.clone();
        let mut indices = vec![0u32; offsets[rows]];
        for (r, v) in pairs {
            let slot = &mut fill[r as usize];
            indices[*slot] = v;
            *slot += 1;
        }
        Csr { offsets, indices }
    }
}

/// Faces incident to each vertex (CSR with one row per vertex, face indices ascending).
pub type VertexFaces = Csr;
/// Neighbouring vertices of each vertex through an edge (CSR, ascending, no duplicates).
pub type VertexNeighbors = Csr;

/// For every vertex, the faces that use it, ascending. A vertex used twice by one (degenerate)
/// face lists it once per use; validated meshes have none.
pub fn vertex_faces(mesh: &TriMesh) -> VertexFaces {
    let t = mesh.triangles();
    Csr::from_pairs(
        mesh.vertex_count(),
        t.iter()
            .enumerate()
            .flat_map(|(f, tri)| tri.iter().map(move |&v| (v, f as u32))),
    )
}

/// For every vertex, its edge neighbours, ascending and unique.
pub fn vertex_neighbors(mesh: &TriMesh) -> VertexNeighbors {
    let t = mesh.triangles();
    let mut csr = Csr::from_pairs(
        mesh.vertex_count(),
        t.iter()
            .flat_map(|&[a, b, c]| [(a, b), (a, c), (b, a), (b, c), (c, a), (c, b)]),
    );
    // Sort and deduplicate each row in place, then compact.
    let mut out_offsets = Vec::with_capacity(csr.offsets.len());
    out_offsets.push(0);
    let mut write = 0;
    for i in 0..csr.rows() {
        let (s, e) = (csr.offsets[i], csr.offsets[i + 1]);
        csr.indices[s..e].sort_unstable();
        let mut last = u32::MAX;
        for k in s..e {
            let v = csr.indices[k];
            if v != last {
                csr.indices[write] = v;
                write += 1;
                last = v;
            }
        }
        out_offsets.push(write);
    }
    csr.indices.truncate(write);
    csr.offsets = out_offsets;
    csr
}

/// The unique undirected edges of a mesh and the faces around each.
///
/// Edge `e` joins `vertices[e] = [a, b]` with `a < b`; edges are sorted by `(a, b)`. Its faces
/// are `faces_of(e)` (ascending).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Edges {
    /// Endpoints `[a, b]`, `a < b`, one per edge, sorted.
    pub vertices: Vec<[u32; 2]>,
    /// `faces[face_offsets[e]..face_offsets[e + 1]]` are the faces of edge `e`.
    pub face_offsets: Vec<usize>,
    /// Concatenated face lists.
    pub faces: Vec<u32>,
}

impl Edges {
    /// Number of edges.
    pub fn len(&self) -> usize {
        self.vertices.len()
    }
    /// True when there are no edges.
    pub fn is_empty(&self) -> bool {
        self.vertices.is_empty()
    }
    /// The faces of edge `e`.
    ///
    /// # Panics
    /// If `e >= self.len()`.
    pub fn faces_of(&self, e: usize) -> &[u32] {
        &self.faces[self.face_offsets[e]..self.face_offsets[e + 1]]
    }
    /// Index of the edge `{a, b}`, if it exists (binary search).
    pub fn find(&self, a: u32, b: u32) -> Option<usize> {
        let key = [a.min(b), a.max(b)];
        self.vertices.binary_search(&key).ok()
    }
    /// Edges with exactly one face.
    pub fn boundary(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.len()).filter(|&e| self.face_offsets[e + 1] - self.face_offsets[e] == 1)
    }
    /// Edges with more than two faces.
    pub fn non_manifold(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.len()).filter(|&e| self.face_offsets[e + 1] - self.face_offsets[e] > 2)
    }
}

/// Computes the unique edges and their faces (one sort of the `3F` half-edges).
pub fn edges(mesh: &TriMesh) -> Edges {
    let t = mesh.triangles();
    let mut half: Vec<(u64, u32)> = Vec::with_capacity(t.len() * 3);
    for (f, &[a, b, c]) in t.iter().enumerate() {
        for (x, y) in [(a, b), (b, c), (c, a)] {
            let (lo, hi) = (x.min(y) as u64, x.max(y) as u64);
            half.push(((lo << 32) | hi, f as u32));
        }
    }
    half.sort_unstable();
    let mut vertices = Vec::with_capacity(half.len() / 2 + 1);
    let mut face_offsets = Vec::with_capacity(half.len() / 2 + 2);
    let mut faces = Vec::with_capacity(half.len());
    let mut last = u64::MAX;
    for (key, f) in half {
        if key != last {
            face_offsets.push(faces.len());
            vertices.push([(key >> 32) as u32, key as u32]);
            last = key;
        }
        faces.push(f);
    }
    face_offsets.push(faces.len());
    Edges {
        vertices,
        face_offsets,
        faces,
    }
}

/// One boundary loop: vertices in order along the boundary (the closing edge from the last
/// vertex back to the first is implied).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BoundaryLoop {
    /// Vertex indices in order. Oriented like the face of the loop's first edge (for a
    /// consistently oriented surface: counter-clockwise seen from outside around the
    /// surface, i.e. the hole is on the right).
    pub vertices: Vec<u32>,
    /// False when the walk could not return to its start (boundary of a soup whose boundary
    /// vertices have an odd number of boundary edges); then `vertices` is an open chain.
    pub closed: bool,
}

/// The boundary loops (chains of edges with exactly one face), ordered, each starting at its
/// smallest boundary edge. At vertices with several boundary edges (bow-ties) the walk takes
/// the unused edge that follows the face orientation when one exists.
pub fn boundary_loops(mesh: &TriMesh) -> Vec<BoundaryLoop> {
    let e = edges(mesh);
    let t = mesh.triangles();
    // Directed boundary half-edges (following their face's winding).
    let mut directed: Vec<(u32, u32)> = Vec::new();
    for id in e.boundary() {
        let [a, b] = e.vertices[id];
        let f = t[e.faces_of(id)[0] as usize];
        let forward =
            (f[0] == a && f[1] == b) || (f[1] == a && f[2] == b) || (f[2] == a && f[0] == b);
        directed.push(if forward { (a, b) } else { (b, a) });
    }
    // Undirected incidence of boundary edges per vertex.
    let inc = Csr::from_pairs(
        mesh.vertex_count(),
        directed
            .iter()
            .enumerate()
            .flat_map(|(k, &(a, b))| [(a, k as u32), (b, k as u32)]),
    );
    let mut used = vec![false; directed.len()];
    let mut loops = Vec::new();
    for start in 0..directed.len() {
        if used[start] {
            continue;
        }
        used[start] = true;
        let (first, mut cur) = directed[start];
        let mut verts = vec![first];
        let mut closed = false;
        loop {
            if cur == first {
                closed = true;
                break;
            }
            verts.push(cur);
            // Prefer an unused edge leaving `cur` in its face direction, else any unused one.
            let row = inc.row(cur as usize);
            let next = row
                .iter()
                .copied()
                .find(|&k| !used[k as usize] && directed[k as usize].0 == cur)
                .or_else(|| row.iter().copied().find(|&k| !used[k as usize]));
            let Some(k) = next else { break };
            used[k as usize] = true;
            let (a, b) = directed[k as usize];
            cur = if a == cur { b } else { a };
        }
        loops.push(BoundaryLoop {
            vertices: verts,
            closed,
        });
    }
    loops
}

/// Connected components of faces, two faces being connected when they share a vertex.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Components {
    /// Component label of every face, in `0..count`; labels are numbered in order of each
    /// component's first face.
    pub face_labels: Vec<u32>,
    /// Number of faces in each component.
    pub sizes: Vec<usize>,
}

impl Components {
    /// Number of components.
    pub fn count(&self) -> usize {
        self.sizes.len()
    }
    /// Label of the component with the most faces (the first such on ties).
    pub fn largest(&self) -> u32 {
        let mut best = 0;
        for (i, &s) in self.sizes.iter().enumerate() {
            if s > self.sizes[best] {
                best = i;
            }
        }
        best as u32
    }
    /// Faces of component `label`, ascending.
    pub fn faces_of(&self, label: u32) -> Vec<usize> {
        (0..self.face_labels.len())
            .filter(|&f| self.face_labels[f] == label)
            .collect()
    }
}

fn find(parent: &mut [u32], mut x: u32) -> u32 {
    while parent[x as usize] != x {
        let p = parent[x as usize];
        parent[x as usize] = parent[p as usize];
        x = p;
    }
    x
}

/// Face-based connected components (union-find over vertices, `O(F α(V))`).
pub fn connected_components(mesh: &TriMesh) -> Components {
    let mut parent: Vec<u32> = (0..mesh.vertex_count() as u32).collect();
    for &[a, b, c] in mesh.triangles() {
        for (x, y) in [(a, b), (a, c)] {
            let (rx, ry) = (find(&mut parent, x), find(&mut parent, y));
            if rx != ry {
                parent[rx.max(ry) as usize] = rx.min(ry);
            }
        }
    }
    let mut label_of_root: HashMap<u32, u32> = HashMap::new();
    let mut sizes = Vec::new();
    let face_labels = mesh
        .triangles()
        .iter()
        .map(|t| {
            let r = find(&mut parent, t[0]);
            let next = label_of_root.len() as u32;
            let l = *label_of_root.entry(r).or_insert(next);
            if l as usize == sizes.len() {
                sizes.push(0);
            }
            sizes[l as usize] += 1;
            l
        })
        .collect();
    Components { face_labels, sizes }
}

/// Where a mesh fails to be a manifold.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct NonManifold {
    /// Edges (`[a, b]`, `a < b`) with more than two faces, with their face counts.
    pub edges: Vec<([u32; 2], usize)>,
    /// Vertices whose incident faces form more than one edge-connected fan (bow-ties),
    /// ascending. Unused vertices are not listed.
    pub vertices: Vec<u32>,
}

impl NonManifold {
    /// True when nothing was found.
    pub fn is_empty(&self) -> bool {
        self.edges.is_empty() && self.vertices.is_empty()
    }
}

/// Reports non-manifold edges (more than two faces) and non-manifold vertices (more than one
/// fan of faces around the vertex, connected through edges at that vertex).
pub fn non_manifold(mesh: &TriMesh) -> NonManifold {
    let e = edges(mesh);
    let edges_out = e
        .non_manifold()
        .map(|id| (e.vertices[id], e.faces_of(id).len()))
        .collect();
    let vf = vertex_faces(mesh);
    let t = mesh.triangles();
    let mut vertices = Vec::new();
    let mut group: Vec<u32> = Vec::new();
    for v in 0..mesh.vertex_count() {
        let fs = vf.row(v);
        if fs.len() < 2 {
            continue;
        }
        // Union faces of the fan that share another vertex (hence an edge through v).
        group.clear();
        group.extend(0..fs.len() as u32);
        for i in 0..fs.len() {
            for j in i + 1..fs.len() {
                let (a, b) = (t[fs[i] as usize], t[fs[j] as usize]);
                let shares = a.iter().any(|&x| x != v as u32 && b.contains(&x));
                if shares {
                    let (ri, rj) = (find(&mut group, i as u32), find(&mut group, j as u32));
                    if ri != rj {
                        group[ri.max(rj) as usize] = ri.min(rj);
                    }
                }
            }
        }
        let roots = (0..fs.len() as u32)
            .filter(|&i| find(&mut group, i) == i)
            .count();
        if roots > 1 {
            vertices.push(v as u32);
        }
    }
    NonManifold {
        edges: edges_out,
        vertices,
    }
}

/// True when every edge has exactly two faces and every used vertex has a single fan: a
/// closed 2-manifold (watertight). Orientation is not checked: see
/// [`is_consistently_oriented`].
pub fn is_closed_manifold(mesh: &TriMesh) -> bool {
    let e = edges(mesh);
    (0..e.len()).all(|id| e.faces_of(id).len() == 2) && non_manifold(mesh).vertices.is_empty()
}

/// True when every edge with two faces is traversed in opposite directions by them (the
/// winding agrees across every manifold edge). Edges with one or more than two faces are not
/// judged.
pub fn is_consistently_oriented(mesh: &TriMesh) -> bool {
    let e = edges(mesh);
    let t = mesh.triangles();
    let dir = |f: [u32; 3], a: u32, b: u32| {
        (f[0] == a && f[1] == b) || (f[1] == a && f[2] == b) || (f[2] == a && f[0] == b)
    };
    (0..e.len()).all(|id| {
        let fs = e.faces_of(id);
        if fs.len() != 2 {
            return true;
        }
        let [a, b] = e.vertices[id];
        dir(t[fs[0] as usize], a, b) != dir(t[fs[1] as usize], a, b)
    })
}

/// An error of a topology operation on its arguments.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum TopologyError {
    /// A face index is not in the mesh.
    #[error("face {face} is out of range: the mesh has {face_count} faces")]
    FaceOutOfRange {
        /// The offending index.
        face: usize,
        /// Number of faces.
        face_count: usize,
    },
    /// The result is not a valid mesh (e.g. no faces left).
    #[error(transparent)]
    Mesh(#[from] MeshError),
}

/// Gathers per-vertex attributes of `mesh` at `old` indices (texture kept).
fn gather_attributes(mesh: &TriMesh, old: &[u32]) -> VertexAttributes {
    fn pick<T: Copy>(v: Option<&[T]>, old: &[u32]) -> Option<Vec<T>> {
        v.map(|v| old.iter().map(|&i| v[i as usize]).collect())
    }
    VertexAttributes {
        normals: pick(mesh.normals(), old),
        colors: pick(mesh.colors(), old),
        uvs: pick(mesh.uvs(), old),
        texture: mesh.texture().cloned(),
    }
}

/// Merges vertices closer than `tolerance`. Vertices at the same position (`+0.0 = −0.0`)
/// always merge, into the first of them; then each distinct position, in order of first
/// occurrence, joins the first earlier representative within the tolerance, searched in a
/// grid of `tolerance`-cubes over the 27 cells `(dx, dy, dz) ∈ {−1, 0, 1}³` in that
/// lexicographic order and by index within a cell; one with none becomes a representative.
/// The merge is not transitive beyond one tolerance. `tolerance <= 0` (or NaN) merges exact
/// duplicates only.
///
/// Computed in parallel (the result does not depend on the thread count): exact duplicates by
/// a sort of the positions' bits (a triangle soup holds each position about six times); the
/// distinct positions are sorted into cells of [`WELD_CELL_TOLERANCES`] tolerances (packed u64 keys), every vertex
/// lists its earlier neighbours within the tolerance (in the search order above; flat lists,
/// in index order), and one serial pass over those short lists decides the representatives.
/// Meshes whose cells hold more than [`WELD_MAX_CELL_VERTICES`] vertices (a tolerance large
/// against the vertex spacing), or that span more than 2²¹ − 3 such cells along an axis, take
/// the serial hash-grid walk, with the same result.
///
/// Returns the welded mesh and `remap`, with `remap[old] = new` for every input vertex (shape
/// `[mesh.vertex_count()]`); new vertices are numbered in order of their representative. The
/// representative's attributes (normal, colour, UV) are kept, so welding across UV seams
/// keeps one side's UVs. Faces that collapse (two corners welded together) are removed: their
/// number is `mesh.face_count() − welded.face_count()`.
///
/// # Units
/// `tolerance` in metres.
///
/// # Errors
/// [`MeshError::Empty`] if every face collapsed.
pub fn weld_vertices(mesh: &TriMesh, tolerance: f32) -> Result<(TriMesh, Vec<u32>), MeshError> {
    let p = mesh.positions();
    let (exact_remap, exact_reps) = weld_exact(p);
    let (remap, reps) = if tolerance > 0.0 {
        // The near merge runs on the distinct positions (a triangle soup holds each about six
        // times): `reps` and `remap` compose the two merges.
        let distinct: Vec<Vec3> = exact_reps.par_iter().map(|&i| p[i as usize]).collect();
        let (near_remap, near_reps) = match weld_near_parallel(&distinct, tolerance) {
            Some(r) => r,
            None => weld_near_serial(&distinct, tolerance),
        };
        (
            exact_remap
                .par_iter()
                .map(|&d| near_remap[d as usize])
                .collect(),
            near_reps
                .par_iter()
                .map(|&d| exact_reps[d as usize])
                .collect(),
        )
    } else {
        (exact_remap, exact_reps)
    };
    let positions = reps.par_iter().map(|&i| p[i as usize]).collect();
    let triangles = mesh
        .triangles()
        .par_iter()
        .map(|t| t.map(|v| remap[v as usize]))
        .collect();
    let attributes = gather_attributes(mesh, &reps);
    let (welded, _) =
        TriMesh::with_attributes(positions, triangles, attributes, Validation::Clean)?;
    Ok((welded, remap))
}

/// Cell size of [`weld_vertices`]'s sorted grid, in tolerances: a vertex farther than two
/// tolerances from every face of its cell (most vertices) is compared within its cell only.
pub const WELD_CELL_TOLERANCES: f64 = 64.0;
/// Most vertices in one cell of the sorted grid before [`weld_vertices`] takes its serial
/// path (the parallel lists would grow with the square of a cell's population).
pub const WELD_MAX_CELL_VERTICES: usize = 512;

/// The `tolerance`-cube of `q` (the serial search's grid).
#[inline]
fn weld_cell(q: Vec3, inv: f64) -> [i64; 3] {
    [
        (q.x as f64 * inv).floor() as i64,
        (q.y as f64 * inv).floor() as i64,
        (q.z as f64 * inv).floor() as i64,
    ]
}

/// `(remap, reps)` of the serial hash-grid walk (the definition of the result).
fn weld_near_serial(p: &[Vec3], tolerance: f32) -> (Vec<u32>, Vec<u32>) {
    let mut remap = vec![0u32; p.len()];
    let mut reps: Vec<u32> = Vec::new(); // old index of each new vertex
    let inv = 1.0 / tolerance as f64;
    let tol2 = tolerance * tolerance;
    let mut grid: HashMap<[i64; 3], Vec<u32>> = HashMap::with_capacity(p.len());
    for (i, &q) in p.iter().enumerate() {
        let c = weld_cell(q, inv);
        let mut found = None;
        'search: for dx in -1..=1i64 {
            for dy in -1..=1i64 {
                for dz in -1..=1i64 {
                    let k = [
                        c[0].saturating_add(dx),
                        c[1].saturating_add(dy),
                        c[2].saturating_add(dz),
                    ];
                    if let Some(list) = grid.get(&k) {
                        for &n in list {
                            if (p[reps[n as usize] as usize] - q).length_squared() <= tol2 {
                                found = Some(n);
                                break 'search;
                            }
                        }
                    }
                }
            }
        }
        remap[i] = match found {
            Some(n) => n,
            None => {
                reps.push(i as u32);
                let n = reps.len() as u32 - 1;
                grid.entry(c).or_default().push(n);
                n
            }
        };
    }
    (remap, reps)
}

/// Vertices per parallel work item of [`weld_vertices`]'s neighbour lists.
const WELD_CHUNK: usize = 8192;
/// Bits per axis of a packed sorted-grid cell key (relative to the lowest cell).
const WELD_KEY_BITS: u32 = 21;

/// The parallel path of [`weld_vertices`]; `None` when a cell is too crowded or the sorted
/// grid does not fit packed 21-bit cell coordinates (a tolerance tiny against the extent).
fn weld_near_parallel(p: &[Vec3], tolerance: f32) -> Option<(Vec<u32>, Vec<u32>)> {
    let n = p.len();
    let inv = 1.0 / tolerance as f64;
    let big = WELD_CELL_TOLERANCES * tolerance as f64;
    let inv_big = 1.0 / big;
    if !(inv_big > 0.0 && inv_big.is_finite() && p.par_iter().all(|q| q.is_finite())) {
        return None;
    }
    // Sorted-grid cells packed into u64 keys (x in the high bits), with their vertex index.
    let (lo, hi) = p
        .par_iter()
        .map(|q| {
            let c = weld_cell(*q, inv_big);
            (c, c)
        })
        .reduce(
            || ([i64::MAX; 3], [i64::MIN; 3]),
            |(a, b), (c, d)| {
                (
                    std::array::from_fn(|k| a[k].min(c[k])),
                    std::array::from_fn(|k| b[k].max(d[k])),
                )
            },
        );
    let limit = (1i64 << WELD_KEY_BITS) - 3;
    if (0..3).any(|a| hi[a].saturating_sub(lo[a]) > limit) {
        return None;
    }
    // Cell coordinates offset to 0 ..= 2^21 − 1 (neighbour cells of the extreme ones included).
    let pack = |c: [i64; 3]| -> u64 {
        let f = |a: usize| (c[a] - lo[a] + 1) as u64;
        (f(0) << (2 * WELD_KEY_BITS)) | (f(1) << WELD_KEY_BITS) | f(2)
    };
    let mut order: Vec<(u64, u32)> = p
        .par_iter()
        .enumerate()
        .map(|(i, q)| (pack(weld_cell(*q, inv_big)), i as u32))
        .collect();
    order.par_sort_unstable();
    // Start of each entry's run (cell) in `order`, the crowding check, and each vertex's
    // place in `order`.
    let mut starts = vec![0u32; n];
    for e in 1..n {
        starts[e] = if order[e].0 == order[e - 1].0 {
            starts[e - 1]
        } else {
            e as u32
        };
        if e - starts[e] as usize >= WELD_MAX_CELL_VERTICES {
            return None;
        }
    }
    let mut slot = vec![0u32; n];
    for (s, &(_, i)) in order.iter().enumerate() {
        slot[i as usize] = s as u32;
    }
    let run_at = |start: usize| -> &[(u64, u32)] {
        let k = order[start].0;
        let len = order[start..].partition_point(|e| e.0 == k);
        &order[start..start + len]
    };
    let run = |k: u64| -> &[(u64, u32)] {
        let lo = order.partition_point(|e| e.0 < k);
        let len = order[lo..].partition_point(|e| e.0 == k);
        &order[lo..lo + len]
    };
    let tol2 = tolerance * tolerance;
    let slack = 2.0 * tolerance as f64;
    // Per vertex, in index order (chunks of WELD_CHUNK, concatenated in order): its earlier
    // neighbours within the tolerance, sorted by (offset of their tolerance-cube, index) =
    // the serial search order. Flat lists: `lens` per vertex, `items` concatenated.
    let lists: Vec<(Vec<u32>, Vec<u32>)> = (0..n.div_ceil(WELD_CHUNK))
        .into_par_iter()
        .map(|chunk| {
            let range = chunk * WELD_CHUNK..((chunk + 1) * WELD_CHUNK).min(n);
            let mut lens = Vec::with_capacity(range.len());
            let mut items = Vec::new();
            let mut found: Vec<u64> = Vec::new();
            for i in range {
                let q = p[i];
                let c = weld_cell(q, inv);
                found.clear();
                let mut scan = |r: &[(u64, u32)]| {
                    for &(_, j) in r {
                        if j as usize >= i {
                            break; // runs are sorted by index
                        }
                        let pj = p[j as usize];
                        if (pj - q).length_squared() <= tol2 {
                            let cj = weld_cell(pj, inv);
                            let d: [i64; 3] = std::array::from_fn(|a| cj[a].saturating_sub(c[a]));
                            if d.iter().all(|x| (-1..=1).contains(x)) {
                                let code = (d[0] + 1) * 9 + (d[1] + 1) * 3 + (d[2] + 1);
                                found.push(((code as u64) << 32) | u64::from(j));
                            }
                        }
                    }
                };
                let start = starts[slot[i] as usize] as usize;
                scan(run_at(start));
                // Neighbour cells across the faces q lies within two tolerances of (at most
                // one face per axis: the cell is much wider than four tolerances).
                let k = weld_cell(q, inv_big);
                let side: [i64; 3] = std::array::from_fn(|a| {
                    let (x, lo) = (q[a] as f64, k[a] as f64 * big);
                    if x - lo <= slack {
                        -1
                    } else if lo + big - x <= slack {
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
                    scan(run(pack(nk)));
                }
                found.sort_unstable();
                lens.push(found.len() as u32);
                items.extend(found.iter().map(|&e| e as u32));
            }
            (lens, items)
        })
        .collect();
    // Serial decision, in index order: the first listed representative, else a new one.
    let mut remap = vec![0u32; n];
    let mut is_rep = vec![false; n];
    let mut reps = Vec::new();
    let mut i = 0usize;
    for (lens, items) in &lists {
        let mut at = 0usize;
        for &len in lens {
            let list = &items[at..at + len as usize];
            at += len as usize;
            match list.iter().find(|&&j| is_rep[j as usize]) {
                Some(&j) => remap[i] = remap[j as usize],
                None => {
                    is_rep[i] = true;
                    remap[i] = reps.len() as u32;
                    reps.push(i as u32);
                }
            }
            i += 1;
        }
    }
    Some((remap, reps))
}

/// `(remap, reps)` merging bit-identical positions (`+0.0 = −0.0`): a sort of the keys, the
/// first occurrence representing each.
fn weld_exact(p: &[Vec3]) -> (Vec<u32>, Vec<u32>) {
    let n = p.len();
    let mut order: Vec<([u32; 3], u32)> = p
        .par_iter()
        .enumerate()
        .map(|(i, q)| ((*q + Vec3::ZERO).to_array().map(f32::to_bits), i as u32))
        .collect();
    order.par_sort_unstable();
    // first[i] = the smallest index with i's key.
    let mut first = vec![0u32; n];
    let mut e = 0;
    while e < n {
        let mut f = e + 1;
        while f < n && order[f].0 == order[e].0 {
            f += 1;
        }
        for g in &order[e..f] {
            first[g.1 as usize] = order[e].1;
        }
        e = f;
    }
    let mut remap = vec![0u32; n];
    let mut reps = Vec::new();
    for i in 0..n {
        let r = first[i] as usize;
        if r == i {
            remap[i] = reps.len() as u32;
            reps.push(i as u32);
        } else {
            remap[i] = remap[r];
        }
    }
    (remap, reps)
}

/// The sub-mesh made of `faces` (in the given order; duplicates kept), with only the vertices
/// they use, renumbered in ascending order of their old index, and their attributes (and the
/// texture). Also returns `old_vertex[new] = old` for mapping results back.
///
/// # Errors
/// [`TopologyError::FaceOutOfRange`] for a bad face index; [`MeshError::Empty`] (wrapped) for
/// an empty `faces`.
pub fn extract_faces(
    mesh: &TriMesh,
    faces: &[usize],
) -> Result<(TriMesh, Vec<u32>), TopologyError> {
    let t = mesh.triangles();
    let mut used = vec![false; mesh.vertex_count()];
    for &f in faces {
        let tri = t.get(f).ok_or(TopologyError::FaceOutOfRange {
            face: f,
            face_count: t.len(),
        })?;
        for &v in tri {
            used[v as usize] = true;
        }
    }
    let mut new_of = vec![u32::MAX; mesh.vertex_count()];
    let mut old_vertex = Vec::new();
    for (v, u) in used.iter().enumerate() {
        if *u {
            new_of[v] = old_vertex.len() as u32;
            old_vertex.push(v as u32);
        }
    }
    let positions = old_vertex
        .iter()
        .map(|&i| mesh.positions()[i as usize])
        .collect();
    let triangles = faces
        .iter()
        .map(|&f| t[f].map(|v| new_of[v as usize]))
        .collect();
    let attributes = gather_attributes(mesh, &old_vertex);
    // The faces were valid in `mesh` (and the bounding box only shrinks, so the degeneracy
    // threshold does too): Strict fails only for an empty list.
    let (sub, _) = TriMesh::with_attributes(positions, triangles, attributes, Validation::Strict)?;
    Ok((sub, old_vertex))
}
