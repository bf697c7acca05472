//! Surface extraction by marching tetrahedra, and Taubin smoothing.
//!
//! See [`extract_surface`] for the construction and its guarantees.

use super::{Grid3, SdfGrid, VolumeError};
use crate::mesh::{TriMesh, Validation};
use glam::Vec3;
use rayon::prelude::*;

/// Default number of Taubin smoothing iterations (0 = the raw marching-tetrahedra surface).
pub const DEFAULT_SMOOTHING_ITERATIONS: usize = 0;
/// Default Taubin shrink factor `λ`.
pub const DEFAULT_TAUBIN_LAMBDA: f32 = 0.5;
/// Default Taubin inflate factor `μ` (negative, `|μ| > λ`).
pub const DEFAULT_TAUBIN_MU: f32 = -0.53;
/// Surface vertices stay this fraction of an edge away from either end node.
const EDGE_T_MARGIN: f32 = 1e-3;

/// Options of [`extract_surface`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
#[serde(default, deny_unknown_fields)]
pub struct SurfaceOptions {
    /// Taubin iterations (each a `λ` step and a `μ` step of the umbrella Laplacian). The
    /// connectivity is untouched, so the result stays closed and manifold (should smoothing
    /// produce a degenerate face, the unsmoothed surface is returned). Default
    /// [`DEFAULT_SMOOTHING_ITERATIONS`].
    pub smoothing_iterations: usize,
    /// `λ`. Default [`DEFAULT_TAUBIN_LAMBDA`].
    pub taubin_lambda: f32,
    /// `μ`. Default [`DEFAULT_TAUBIN_MU`].
    pub taubin_mu: f32,
}

impl Default for SurfaceOptions {
    fn default() -> Self {
        SurfaceOptions {
            smoothing_iterations: DEFAULT_SMOOTHING_ITERATIONS,
            taubin_lambda: DEFAULT_TAUBIN_LAMBDA,
            taubin_mu: DEFAULT_TAUBIN_MU,
        }
    }
}

impl SurfaceOptions {
    /// Sets [`SurfaceOptions::smoothing_iterations`].
    pub fn with_smoothing_iterations(mut self, iterations: usize) -> Self {
        self.smoothing_iterations = iterations;
        self
    }
    /// Sets [`SurfaceOptions::taubin_lambda`] and [`SurfaceOptions::taubin_mu`].
    pub fn with_taubin(mut self, lambda: f32, mu: f32) -> Self {
        self.taubin_lambda = lambda;
        self.taubin_mu = mu;
        self
    }
}

/// Offsets `(dx, dy, dz)` of the 7 edge directions from a node; code = bits − 1.
#[inline]
fn edge_code(d: [usize; 3]) -> u64 {
    (d[0] | (d[1] << 1) | (d[2] << 2)) as u64 - 1
}

const OFFSETS: [[usize; 3]; 7] = [
    [1, 0, 0],
    [0, 1, 0],
    [1, 1, 0],
    [0, 0, 1],
    [1, 0, 1],
    [0, 1, 1],
    [1, 1, 1],
];

/// The six Kuhn tetrahedra of a cube, as corner offsets.
const TETS: [[[usize; 3]; 4]; 6] = {
    const fn tet(a: usize, b: usize) -> [[usize; 3]; 4] {
        let mut v1 = [0usize; 3];
        v1[a] = 1;
        let mut v2 = v1;
        v2[b] = 1;
        [[0, 0, 0], v1, v2, [1, 1, 1]]
    }
    [
        tet(0, 1),
        tet(0, 2),
        tet(1, 0),
        tet(1, 2),
        tet(2, 0),
        tet(2, 1),
    ]
};

struct Field<'a> {
    grid: &'a Grid3,
    values: &'a [f32],
}

impl Field<'_> {
    /// Node value, with boundary nodes forced outside (non-negative).
    #[inline]
    fn value(&self, i: usize, j: usize, k: usize) -> f32 {
        let d = self.grid.dims;
        let v = self.values[self.grid.index(i, j, k)];
        let boundary =
            i == 0 || j == 0 || k == 0 || i + 1 == d[0] || j + 1 == d[1] || k + 1 == d[2];
        if boundary || v.is_nan() {
            v.abs().max(0.0)
        } else {
            v
        }
    }
    #[inline]
    fn inside(&self, i: usize, j: usize, k: usize) -> bool {
        self.value(i, j, k) < 0.0
    }
}

/// The surface `{sdf = 0}` separating inside (`< 0`) from outside (`≥ 0`), as a closed,
/// manifold, consistently outward-oriented mesh, optionally smoothed. Nodes on the grid
/// boundary count as outside.
///
/// Every grid cube is split into the six Kuhn (Freudenthal) tetrahedra that share its main
/// diagonal: for each permutation `(a, b, c)` of the axes, the path
/// `v₀ → v₀+e_a → v₀+e_a+e_b → v₀+(1,1,1)`. The split is translation invariant, so neighbouring
/// cubes split their shared faces along the same diagonal and the tetrahedra form a conforming
/// triangulation of the grid box. The field is the piecewise-linear interpolant of the node
/// values; a node is *inside* when its value is `< 0` (zero counts as outside, so no vertex lies
/// on the level set). Its zero set restricted to a tetrahedron is a triangle or a planar quad
/// with corners on distinct edges; the union over the triangulation is therefore a closed
/// 2-manifold (the level set of a PL function at a regular value), provided the grid boundary is
/// outside, which is enforced here by treating boundary nodes as outside. Surface vertices are
/// merged by grid-edge id, so the output is watertight; each polygon is oriented by the
/// gradient of the linear field on its tetrahedron (outward = toward larger values), so the
/// orientation is consistent. Vertices are kept at least `1e-3` edge lengths away from nodes to
/// avoid zero-area faces.
pub fn extract_surface(sdf: &SdfGrid, options: &SurfaceOptions) -> Result<TriMesh, VolumeError> {
    let grid = sdf.grid();
    let field = Field {
        grid,
        values: sdf.values(),
    };
    let [nx, ny, nz] = grid.dims;

    // Crossing edges, in increasing key order (node index · 7 + code).
    let edges: Vec<(u64, Vec3)> = (0..nz)
        .into_par_iter()
        .flat_map_iter(|k| {
            let field = &field;
            let mut out = Vec::new();
            for j in 0..ny {
                for i in 0..nx {
                    let va = field.value(i, j, k);
                    let ina = va < 0.0;
                    let node = grid.index(i, j, k) as u64;
                    for d in OFFSETS {
                        let (i2, j2, k2) = (i + d[0], j + d[1], k + d[2]);
                        if i2 >= nx || j2 >= ny || k2 >= nz {
                            continue;
                        }
                        let vb = field.value(i2, j2, k2);
                        if (vb < 0.0) == ina {
                            continue;
                        }
                        let t = (va / (va - vb)).clamp(EDGE_T_MARGIN, 1.0 - EDGE_T_MARGIN);
                        let pa = grid.position(i, j, k);
                        let pb = grid.position(i2, j2, k2);
                        out.push((node * 7 + edge_code(d), pa + (pb - pa) * t));
                    }
                }
            }
            out
        })
        .collect();
    if edges.is_empty() {
        return Err(VolumeError::EmptySurface);
    }
    let vertex_of = |key: u64| -> Result<u32, VolumeError> {
        edges
            .binary_search_by_key(&key, |e| e.0)
            .map(|i| i as u32)
            .map_err(|_| VolumeError::Internal(format!("surface vertex for edge {key} missing")))
    };

    let triangles: Vec<[u32; 3]> = (0..nz.saturating_sub(1))
        .into_par_iter()
        .map(|k| -> Result<Vec<[u32; 3]>, VolumeError> {
            let mut out = Vec::new();
            for j in 0..ny - 1 {
                for i in 0..nx - 1 {
                    let mut corner_inside = [false; 8];
                    for (c, ins) in corner_inside.iter_mut().enumerate() {
                        *ins = field.inside(i + (c & 1), j + ((c >> 1) & 1), k + (c >> 2));
                    }
                    if corner_inside.iter().all(|&x| x) || corner_inside.iter().all(|&x| !x) {
                        continue;
                    }
                    for tet in &TETS {
                        tet_triangles(&field, [i, j, k], tet, &edges, &vertex_of, &mut out)?;
                    }
                }
            }
            Ok(out)
        })
        .collect::<Result<Vec<_>, _>>()?
        .into_iter()
        .flatten()
        .collect();

    let mut positions: Vec<Vec3> = edges.into_iter().map(|e| e.1).collect();
    if options.smoothing_iterations > 0 {
        let raw = positions.clone();
        taubin(&mut positions, &triangles, options);
        match TriMesh::new(positions, triangles.clone(), Validation::Strict) {
            Ok((mesh, _)) => return Ok(mesh),
            // Smoothing produced a degenerate face: return the unsmoothed surface instead.
            Err(_) => positions = raw,
        }
    }
    TriMesh::new(positions, triangles, Validation::Strict)
        .map(|(m, _)| m)
        .map_err(|e| VolumeError::Internal(format!("extracted surface failed validation: {e}")))
}

#[allow(clippy::too_many_arguments)]
fn tet_triangles(
    field: &Field<'_>,
    base: [usize; 3],
    tet: &[[usize; 3]; 4],
    edges: &[(u64, Vec3)],
    vertex_of: &impl Fn(u64) -> Result<u32, VolumeError>,
    out: &mut Vec<[u32; 3]>,
) -> Result<(), VolumeError> {
    let grid = field.grid;
    let node = |c: usize| {
        [
            base[0] + tet[c][0],
            base[1] + tet[c][1],
            base[2] + tet[c][2],
        ]
    };
    let mut inside = [false; 4];
    for (c, ins) in inside.iter_mut().enumerate() {
        let [i, j, k] = node(c);
        *ins = field.inside(i, j, k);
    }
    let n_in = inside.iter().filter(|&&x| x).count();
    if n_in == 0 || n_in == 4 {
        return Ok(());
    }
    // Key of the grid edge between tet corners a and b (lower node + offset code).
    let edge_key = |a: usize, b: usize| -> u64 {
        let (pa, pb) = (tet[a], tet[b]);
        let (lo, hi) = if pa.iter().zip(&pb).all(|(x, y)| x <= y) {
            (pa, pb)
        } else {
            (pb, pa)
        };
        let d = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
        let n = grid.index(base[0] + lo[0], base[1] + lo[1], base[2] + lo[2]) as u64;
        n * 7 + edge_code(d)
    };
    let corner_pos = |c: usize| {
        let [i, j, k] = node(c);
        grid.position(i, j, k)
    };
    let (ins, outs): (Vec<usize>, Vec<usize>) = (0..4).partition(|&c| inside[c]);
    let mean = |cs: &[usize]| cs.iter().map(|&c| corner_pos(c)).sum::<Vec3>() / cs.len() as f32;
    // Outward direction: from the inside corners toward the outside corners (see module docs).
    let outward = mean(&outs) - mean(&ins);
    let pos = |v: u32| edges[v as usize].1;
    let emit = |t: [u32; 3], out: &mut Vec<[u32; 3]>| {
        let n = (pos(t[1]) - pos(t[0])).cross(pos(t[2]) - pos(t[0]));
        out.push(if n.dot(outward) >= 0.0 {
            t
        } else {
            [t[0], t[2], t[1]]
        });
    };
    match n_in {
        1 | 3 => {
            let (apex, others) = if n_in == 1 {
                (ins[0], &outs)
            } else {
                (outs[0], &ins)
            };
            let t = [
                vertex_of(edge_key(apex, others[0]))?,
                vertex_of(edge_key(apex, others[1]))?,
                vertex_of(edge_key(apex, others[2]))?,
            ];
            emit(t, out);
        }
        _ => {
            let (a, b, c, d) = (ins[0], ins[1], outs[0], outs[1]);
            // Cyclic order around the quad: ac, ad, bd, bc.
            let q = [
                vertex_of(edge_key(a, c))?,
                vertex_of(edge_key(a, d))?,
                vertex_of(edge_key(b, d))?,
                vertex_of(edge_key(b, c))?,
            ];
            let area = |x: u32, y: u32, z: u32| (pos(y) - pos(x)).cross(pos(z) - pos(x)).length();
            let split02 = area(q[0], q[1], q[2]).min(area(q[0], q[2], q[3]));
            let split13 = area(q[1], q[2], q[3]).min(area(q[1], q[3], q[0]));
            if split02 >= split13 {
                emit([q[0], q[1], q[2]], out);
                emit([q[0], q[2], q[3]], out);
            } else {
                emit([q[1], q[2], q[3]], out);
                emit([q[1], q[3], q[0]], out);
            }
        }
    }
    Ok(())
}

/// Taubin λ|μ smoothing with the umbrella operator `L(v) = mean(neighbours) − v`.
fn taubin(positions: &mut [Vec3], triangles: &[[u32; 3]], options: &SurfaceOptions) {
    let n = positions.len();
    // CSR adjacency from undirected edges (each edge listed once per direction, deduplicated).
    let mut pairs: Vec<(u32, u32)> = triangles
        .iter()
        .flat_map(|t| {
            [
                (t[0], t[1]),
                (t[1], t[0]),
                (t[1], t[2]),
                (t[2], t[1]),
                (t[2], t[0]),
                (t[0], t[2]),
            ]
        })
        .collect();
    pairs.par_sort_unstable();
    pairs.dedup();
    let mut offsets = vec![0u32; n + 1];
    for &(a, _) in &pairs {
        offsets[a as usize + 1] += 1;
    }
    for i in 0..n {
        offsets[i + 1] += offsets[i];
    }
    let nbrs: Vec<u32> = pairs.iter().map(|p| p.1).collect();
    let mut next = vec![Vec3::ZERO; n];
    for _ in 0..options.smoothing_iterations {
        for factor in [options.taubin_lambda, options.taubin_mu] {
            next.par_iter_mut().enumerate().for_each(|(v, out)| {
                let (s, e) = (offsets[v] as usize, offsets[v + 1] as usize);
                let p = positions[v];
                if e == s {
                    *out = p;
                    return;
                }
                let mean = nbrs[s..e]
                    .iter()
                    .map(|&u| positions[u as usize])
                    .sum::<Vec3>()
                    / (e - s) as f32;
                *out = p + factor * (mean - p);
            });
            positions.copy_from_slice(&next);
        }
    }
}
