//! Volumes: regular grids, signed-distance grids of meshes, booleans and surface extraction.
//!
//! * [`Grid3`]: an axis-aligned lattice of nodes `origin + (i, j, k)·voxel`.
//! * [`SdfGrid`]: a signed distance sampled at the nodes, **negative inside**, exact within a
//!   narrow band around the surface and clamped to `±band` beyond it.
//! * [`sdf_grid`]: the SDF of a mesh (a soup is fine): exact unsigned distances in the band
//!   (closest points, parry3d BVH), signs from the generalised winding number (see
//!   [`crate::query`]), evaluated per node only in a thin shell around the surface and once per
//!   connected region elsewhere.
//! * [`boolean`], [`difference`], [`union`], [`intersection`]: `A \ B` is the surface of
//!   `max(d_A, −d_B) < 0`, `A ∪ B` of `min(d_A, d_B)`, `A ∩ B` of `max(d_A, d_B)`.
//! * [`extract_surface`]: marching tetrahedra on the Kuhn (Freudenthal) 6-tetrahedra split of
//!   each cube; the result is **closed, manifold and consistently oriented** by construction
//!   (see [`extract_surface`]), optionally Taubin-smoothed.
//!
//! # Sign algorithm of [`sdf_grid`]
//! 1. Mark every node inside the band-expanded bounding box of some triangle, and compute the
//!    exact unsigned distance `d` of marked nodes within the band (others get `d = band`).
//! 2. The *shell* `{d ≤ 0.55·voxel}` gets its sign from the winding number of each node.
//! 3. Outside the shell, a grid edge cannot cross the surface (a crossing is within half an edge
//!    of one of its end nodes), so each 6-connected component of the remaining nodes lies on one
//!    side of the surface. The winding number is evaluated at up to [`SIGN_SAMPLES_PER_REGION`]
//!    nodes of each component; if they agree, the whole component takes that sign. If they do
//!    not (the region leaks through a hole of the soup), the winding number is evaluated on a
//!    lattice of stride 4; a 4³-cell block that holds no band node contains no surface, so the
//!    winding number is harmonic in it, and when its 8 corners all clear `1/2 ± 1/4` on the same
//!    side its nodes take that sign. The remaining nodes of the region are evaluated one by one.

mod extract;

pub use extract::{SurfaceOptions, extract_surface};

use crate::mesh::TriMesh;
use crate::query::MeshQuery;
use glam::Vec3;
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};

/// Default half-width of the exact narrow band, in voxels.
pub const DEFAULT_BAND_VOXELS: f32 = 2.0;
/// Default empty margin around the mesh's bounding box, in voxels.
pub const DEFAULT_PADDING_VOXELS: usize = 2;
/// Default upper bound on the number of grid nodes (64 Mi nodes = 256 MB per `f32` array).
pub const DEFAULT_MAX_NODES: usize = 64 << 20;
/// Winding-number samples per connected region outside the shell (see the module docs).
pub const SIGN_SAMPLES_PER_REGION: usize = 128;
/// Shell half-width (in voxels) within which every node's sign is evaluated on its own. Must
/// exceed 0.5 (see the module docs); the margin covers rounding.
const SHELL_VOXELS: f32 = 0.55;
/// Stride of the lattice from which region sign samples are drawn.
const SAMPLE_STRIDE: usize = 4;
/// Block size (in cells) of the corner test in leaky regions.
const BLOCK: usize = 4;
/// Winding-number margin around 1/2 that a block's corners must clear to fill the block.
const BLOCK_MARGIN: f32 = 0.25;

/// Errors of the volume functions.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum VolumeError {
    /// The voxel size is not a positive finite number.
    #[error("voxel size {voxel_m} m is not a positive finite length; pass e.g. 0.002 (2 mm)")]
    InvalidVoxelSize {
        /// The value passed.
        voxel_m: f32,
    },
    /// The grid would have more nodes than allowed.
    #[error(
        "a grid of {dims:?} nodes ({nodes} in all) exceeds the limit of {max_nodes}; use a larger voxel size or raise SdfOptions::max_nodes"
    )]
    GridTooLarge {
        /// Nodes per axis.
        dims: [usize; 3],
        /// Total node count.
        nodes: usize,
        /// The configured limit.
        max_nodes: usize,
    },
    /// Two grids that must coincide do not.
    #[error("the two SDF grids differ ({a:?} vs {b:?}); compute both on the same Grid3")]
    GridMismatch {
        /// First grid.
        a: Grid3,
        /// Second grid.
        b: Grid3,
    },
    /// The region is empty (or fills no node), so there is no surface.
    #[error(
        "the extracted surface is empty (the region covers no grid node); use a smaller voxel size or check the operands overlap"
    )]
    EmptySurface,
    /// A bug in this crate; please report it.
    #[error("internal error (please report): {0}")]
    Internal(String),
}

/// A regular lattice of nodes `origin + (i, j, k)·voxel`, `0 ≤ i < dims[0]` etc. Node `(i, j, k)`
/// is stored at `i + dims[0]·(j + dims[1]·k)`.
///
/// # Units
/// `origin` and `voxel` in metres.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Grid3 {
    /// Position of node `(0, 0, 0)`.
    pub origin: Vec3,
    /// Node spacing (edge length of a voxel).
    pub voxel: f32,
    /// Nodes per axis (each ≥ 2).
    pub dims: [usize; 3],
}

impl Grid3 {
    /// The grid covering the box `[lo, hi]` plus `padding_voxels` voxels on every side, with at
    /// most `max_nodes` nodes.
    ///
    /// # Units
    /// `lo`, `hi`, `voxel_m` in metres.
    pub fn around(
        lo: Vec3,
        hi: Vec3,
        voxel_m: f32,
        padding_voxels: usize,
        max_nodes: usize,
    ) -> Result<Grid3, VolumeError> {
        if !(voxel_m.is_finite() && voxel_m > 0.0) {
            return Err(VolumeError::InvalidVoxelSize { voxel_m });
        }
        let (lo, hi) = (lo.min(hi), lo.max(hi));
        let pad = padding_voxels as f32 * voxel_m;
        let origin = lo - Vec3::splat(pad);
        let ext = (hi + Vec3::splat(pad)) - origin;
        let mut dims = [0usize; 3];
        for (a, d) in dims.iter_mut().enumerate() {
            let cells = (ext[a] / voxel_m).ceil();
            if !cells.is_finite() || cells > 1e9 {
                return Err(VolumeError::GridTooLarge {
                    dims: [usize::MAX; 3],
                    nodes: usize::MAX,
                    max_nodes,
                });
            }
            *d = (cells as usize).max(1) + 1;
        }
        let nodes = dims[0].saturating_mul(dims[1]).saturating_mul(dims[2]);
        if nodes > max_nodes || nodes > u32::MAX as usize / 8 {
            return Err(VolumeError::GridTooLarge {
                dims,
                nodes,
                max_nodes,
            });
        }
        Ok(Grid3 {
            origin,
            voxel: voxel_m,
            dims,
        })
    }

    /// Total number of nodes.
    pub fn node_count(&self) -> usize {
        self.dims[0] * self.dims[1] * self.dims[2]
    }

    /// Linear index of node `(i, j, k)`.
    #[inline]
    pub fn index(&self, i: usize, j: usize, k: usize) -> usize {
        i + self.dims[0] * (j + self.dims[1] * k)
    }

    /// `(i, j, k)` of linear node index `n`.
    #[inline]
    pub fn coords(&self, n: usize) -> [usize; 3] {
        let i = n % self.dims[0];
        let r = n / self.dims[0];
        [i, r % self.dims[1], r / self.dims[1]]
    }

    /// Position of node `(i, j, k)`.
    ///
    /// # Units
    /// Metres.
    #[inline]
    pub fn position(&self, i: usize, j: usize, k: usize) -> Vec3 {
        self.origin + Vec3::new(i as f32, j as f32, k as f32) * self.voxel
    }

    /// The cell holding `p` and `p`'s offset in it: `(c, f)` with `c` the cell's lowest node
    /// (each `c[a] ≤ dims[a] − 2`) and `f ∈ [0, 1]³`, the trilinear weights' fractions. `p` is
    /// clamped into the grid first.
    pub fn locate(&self, p: Vec3) -> ([usize; 3], Vec3) {
        let u = (p - self.origin) / self.voxel;
        let mut cell = [0usize; 3];
        let mut f = Vec3::ZERO;
        for a in 0..3 {
            let max_cell = self.dims[a] - 2;
            let x = u[a].clamp(0.0, (max_cell + 1) as f32);
            // `x ≥ 0`: truncation is `floor` (without a libm call on baseline x86-64).
            let c = (x as usize).min(max_cell);
            cell[a] = c;
            f[a] = x - c as f32;
        }
        (cell, f)
    }

    /// The far corner (position of the last node).
    ///
    /// # Units
    /// Metres.
    pub fn max_corner(&self) -> Vec3 {
        self.position(self.dims[0] - 1, self.dims[1] - 1, self.dims[2] - 1)
    }
}

/// Options of [`sdf_grid`] and [`sdf_on_grid`]. The voxel size is a separate argument: its right
/// value depends on the mesh's scale.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
#[serde(default)]
pub struct SdfOptions {
    /// Half-width of the band of exact distances, in voxels (≥ 1). Default
    /// [`DEFAULT_BAND_VOXELS`].
    pub band_voxels: f32,
    /// Empty margin around the mesh's bounding box, in voxels (≥ 1 so that the grid boundary is
    /// outside). Default [`DEFAULT_PADDING_VOXELS`].
    pub padding_voxels: usize,
    /// Upper bound on the node count. Default [`DEFAULT_MAX_NODES`].
    pub max_nodes: usize,
}

impl Default for SdfOptions {
    fn default() -> Self {
        SdfOptions {
            band_voxels: DEFAULT_BAND_VOXELS,
            padding_voxels: DEFAULT_PADDING_VOXELS,
            max_nodes: DEFAULT_MAX_NODES,
        }
    }
}

impl SdfOptions {
    /// Sets [`SdfOptions::band_voxels`] (clamped to at least 1).
    pub fn with_band_voxels(mut self, band_voxels: f32) -> Self {
        self.band_voxels = if band_voxels.is_finite() {
            band_voxels.max(1.0)
        } else {
            DEFAULT_BAND_VOXELS
        };
        self
    }
    /// Sets [`SdfOptions::padding_voxels`] (clamped to at least 1).
    pub fn with_padding_voxels(mut self, padding_voxels: usize) -> Self {
        self.padding_voxels = padding_voxels.max(1);
        self
    }
    /// Sets [`SdfOptions::max_nodes`].
    pub fn with_max_nodes(mut self, max_nodes: usize) -> Self {
        self.max_nodes = max_nodes;
        self
    }
    fn band_voxels_clamped(&self) -> f32 {
        if self.band_voxels.is_finite() {
            self.band_voxels.max(1.0)
        } else {
            DEFAULT_BAND_VOXELS
        }
    }
}

/// What [`sdf_grid`] computed, for reports.
#[derive(Clone, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct SdfStats {
    /// Nodes with an exact distance (within the band).
    pub band_nodes: usize,
    /// Nodes whose sign came from their own winding number.
    pub winding_evaluations: usize,
    /// Connected regions outside the shell.
    pub regions: usize,
    /// Regions whose samples disagreed (leaks through holes), evaluated node by node.
    pub leaky_regions: usize,
}

/// A signed distance sampled on a [`Grid3`]: negative inside, exact within `±band` of the
/// surface, clamped to `±band` beyond.
///
/// # Units
/// Values and `band` in metres.
#[derive(Clone, Debug, PartialEq)]
pub struct SdfGrid {
    grid: Grid3,
    values: Vec<f32>,
    band: f32,
    stats: SdfStats,
}

impl SdfGrid {
    /// A grid filled with `f(position)` at every node (in parallel), e.g. an analytic SDF.
    /// `band` is informative (the clamp used by the caller, or `f32::INFINITY`).
    pub fn from_fn(grid: Grid3, band: f32, f: impl Fn(Vec3) -> f32 + Sync) -> SdfGrid {
        let values = (0..grid.node_count())
            .into_par_iter()
            .with_min_len(4096)
            .map(|n| {
                let [i, j, k] = grid.coords(n);
                f(grid.position(i, j, k))
            })
            .collect();
        SdfGrid {
            grid,
            values,
            band,
            stats: SdfStats::default(),
        }
    }

    /// A grid from explicit node values (`values.len() == grid.node_count()`, else `None`).
    pub fn from_values(grid: Grid3, values: Vec<f32>, band: f32) -> Option<SdfGrid> {
        (values.len() == grid.node_count()).then_some(SdfGrid {
            grid,
            values,
            band,
            stats: SdfStats::default(),
        })
    }

    /// The lattice.
    pub fn grid(&self) -> &Grid3 {
        &self.grid
    }
    /// Node values, indexed as [`Grid3::index`].
    ///
    /// # Units
    /// Metres.
    pub fn values(&self) -> &[f32] {
        &self.values
    }
    /// The clamp magnitude of far values.
    ///
    /// # Units
    /// Metres.
    pub fn band(&self) -> f32 {
        self.band
    }
    /// How the grid was computed (zero for grids not made by [`sdf_grid`]).
    pub fn stats(&self) -> &SdfStats {
        &self.stats
    }

    /// Value at node `(i, j, k)`.
    pub fn value(&self, i: usize, j: usize, k: usize) -> f32 {
        self.values[self.grid.index(i, j, k)]
    }

    /// Occupancy: `true` where the node value is negative (inside), indexed as
    /// [`Grid3::index`].
    pub fn occupancy(&self) -> Vec<bool> {
        self.values.par_iter().map(|&v| v < 0.0).collect()
    }

    /// Volume of the inside region estimated as (inside nodes)·voxel³.
    ///
    /// # Units
    /// Cubic metres.
    pub fn inside_volume(&self) -> f64 {
        let n = self.values.par_iter().filter(|&&v| v < 0.0).count();
        n as f64 * (self.grid.voxel as f64).powi(3)
    }

    #[inline]
    fn corners(&self, c: [usize; 3]) -> [f32; 8] {
        let g = &self.grid;
        let base = g.index(c[0], c[1], c[2]);
        let (sx, sy) = (1, g.dims[0]);
        let sz = g.dims[0] * g.dims[1];
        let v = &self.values;
        [
            v[base],
            v[base + sx],
            v[base + sy],
            v[base + sx + sy],
            v[base + sz],
            v[base + sx + sz],
            v[base + sy + sz],
            v[base + sx + sy + sz],
        ]
    }

    /// Trilinear interpolation at `p`. Outside the grid the value at the nearest point of the
    /// grid's box plus the distance to that box (so it stays positive there); NaN `p` gives NaN.
    ///
    /// # Units
    /// `p` and the result in metres.
    #[inline]
    pub fn sample(&self, p: Vec3) -> f32 {
        if p.is_nan() {
            return f32::NAN;
        }
        let clamped = p.clamp(self.grid.origin, self.grid.max_corner());
        let (c, f) = self.grid.locate(clamped);
        let v = self.corners(c);
        let x00 = v[0] + (v[1] - v[0]) * f.x;
        let x10 = v[2] + (v[3] - v[2]) * f.x;
        let x01 = v[4] + (v[5] - v[4]) * f.x;
        let x11 = v[6] + (v[7] - v[6]) * f.x;
        let y0 = x00 + (x10 - x00) * f.y;
        let y1 = x01 + (x11 - x01) * f.y;
        y0 + (y1 - y0) * f.z + (p - clamped).length()
    }

    /// `true` when [`SdfGrid::sample`] is negative.
    pub fn is_inside(&self, p: Vec3) -> bool {
        self.sample(p) < 0.0
    }

    /// Gradient of the trilinear interpolant at `p` (clamped into the grid), per metre
    /// (≈ the outward unit normal near the surface).
    pub fn gradient(&self, p: Vec3) -> Vec3 {
        if !p.is_finite() {
            return Vec3::ZERO;
        }
        let clamped = p.clamp(self.grid.origin, self.grid.max_corner());
        let (c, f) = self.grid.locate(clamped);
        let v = self.corners(c);
        let lerp = |a: f32, b: f32, t: f32| a + (b - a) * t;
        let dx = lerp(
            lerp(v[1] - v[0], v[3] - v[2], f.y),
            lerp(v[5] - v[4], v[7] - v[6], f.y),
            f.z,
        );
        let dy = lerp(
            lerp(v[2] - v[0], v[3] - v[1], f.x),
            lerp(v[6] - v[4], v[7] - v[5], f.x),
            f.z,
        );
        let dz = lerp(
            lerp(v[4] - v[0], v[5] - v[1], f.x),
            lerp(v[6] - v[2], v[7] - v[3], f.x),
            f.y,
        );
        Vec3::new(dx, dy, dz) / self.grid.voxel
    }

    /// Combines two grids on the same lattice node by node: `f(a, b)`.
    pub fn combine(
        &self,
        other: &SdfGrid,
        f: impl Fn(f32, f32) -> f32 + Sync,
    ) -> Result<SdfGrid, VolumeError> {
        if self.grid != other.grid {
            return Err(VolumeError::GridMismatch {
                a: self.grid,
                b: other.grid,
            });
        }
        let values = self
            .values
            .par_iter()
            .zip(other.values.par_iter())
            .map(|(&a, &b)| f(a, b))
            .collect();
        Ok(SdfGrid {
            grid: self.grid,
            values,
            band: self.band.max(other.band),
            stats: SdfStats::default(),
        })
    }
}

/// The SDF of `query`'s mesh on a grid around its bounding box (see [`SdfOptions`] and the
/// module docs for the algorithm).
///
/// # Units
/// `voxel_m` in metres.
pub fn sdf_grid(
    query: &MeshQuery,
    voxel_m: f32,
    options: &SdfOptions,
) -> Result<SdfGrid, VolumeError> {
    let (lo, hi) = query.bounding_box();
    let grid = Grid3::around(
        lo,
        hi,
        voxel_m,
        options.padding_voxels.max(1),
        options.max_nodes,
    )?;
    Ok(sdf_on_grid(query, &grid, options))
}

/// The SDF of `query`'s mesh on a given grid (which need not contain the mesh). Nodes on the
/// grid's boundary are not forced positive here; [`extract_surface`] does that.
pub fn sdf_on_grid(query: &MeshQuery, grid: &Grid3, options: &SdfOptions) -> SdfGrid {
    let h = grid.voxel;
    let band = options.band_voxels_clamped() * h;
    let n = grid.node_count();
    let dims = grid.dims;

    // 1. Candidate nodes: inside some triangle's band-expanded bounding box.
    let marked: Vec<AtomicBool> = (0..n).map(|_| AtomicBool::new(false)).collect();
    let positions = query.positions();
    query
        .triangles()
        .par_iter()
        .with_min_len(1024)
        .for_each(|t| {
            let [a, b, c] = t.map(|i| positions[i as usize]);
            let lo = (a.min(b).min(c) - Vec3::splat(band) - grid.origin) / h;
            let hi = (a.max(b).max(c) + Vec3::splat(band) - grid.origin) / h;
            let mut r0 = [0usize; 3];
            let mut r1 = [0usize; 3];
            for ax in 0..3 {
                let l = lo[ax].ceil().max(0.0);
                let u = hi[ax].floor().min((dims[ax] - 1) as f32);
                if l > u {
                    return;
                }
                r0[ax] = l as usize;
                r1[ax] = u as usize;
            }
            for k in r0[2]..=r1[2] {
                for j in r0[1]..=r1[1] {
                    let row = grid.index(0, j, k);
                    for m in &marked[row + r0[0]..=row + r1[0]] {
                        m.store(true, Ordering::Relaxed);
                    }
                }
            }
        });
    let candidates: Vec<u32> = (0..n as u32)
        .into_par_iter()
        .with_min_len(4096)
        .filter(|&i| marked[i as usize].load(Ordering::Relaxed))
        .collect();
    drop(marked);

    // Exact distances within the band. Candidates are in index order (x fastest), so each
    // node's closest face is a good hint for the next one in its chunk.
    let cand_dist: Vec<f32> = candidates
        .par_chunks(64)
        .flat_map_iter(|chunk| {
            let mut hint = u32::MAX;
            chunk.iter().map(move |&i| {
                let [x, y, z] = grid.coords(i as usize);
                match query.closest_point_within_hinted(grid.position(x, y, z), band, hint) {
                    Some(c) => {
                        hint = c.face;
                        c.distance.min(band)
                    }
                    None => band,
                }
            })
        })
        .collect();
    let mut dist = vec![band; n];
    let mut band_nodes = 0;
    for (&i, &d) in candidates.iter().zip(&cand_dist) {
        dist[i as usize] = d;
        if d < band {
            band_nodes += 1;
        }
    }

    // 2. Shell nodes: their own winding number.
    let shell = SHELL_VOXELS * h;
    let shell_nodes: Vec<u32> = candidates
        .iter()
        .zip(&cand_dist)
        .filter(|&(_, &d)| d <= shell)
        .map(|(&i, _)| i)
        .collect();
    let node_pos = |i: u32| {
        let [x, y, z] = grid.coords(i as usize);
        grid.position(x, y, z)
    };
    let shell_inside: Vec<bool> = shell_nodes
        .par_iter()
        .with_min_len(64)
        .map(|&i| query.is_inside(node_pos(i)))
        .collect();

    // 3. Regions of the rest (6-connected), one sign each unless leaky.
    const SHELL: u32 = u32::MAX - 1;
    const UNSET: u32 = u32::MAX;
    let mut label = vec![UNSET; n];
    for &i in &shell_nodes {
        label[i as usize] = SHELL;
    }
    let mut regions = 0u32;
    let mut first_node: Vec<u32> = Vec::new();
    let mut queue: Vec<u32> = Vec::new();
    let (sx, sy, sz) = (1usize, dims[0], dims[0] * dims[1]);
    for start in 0..n {
        if label[start] != UNSET {
            continue;
        }
        label[start] = regions;
        first_node.push(start as u32);
        queue.clear();
        queue.push(start as u32);
        while let Some(v) = queue.pop() {
            let v = v as usize;
            let [x, y, z] = grid.coords(v);
            let mut visit = |u: usize| {
                if label[u] == UNSET {
                    label[u] = regions;
                    queue.push(u as u32);
                }
            };
            if x > 0 {
                visit(v - sx);
            }
            if x + 1 < dims[0] {
                visit(v + sx);
            }
            if y > 0 {
                visit(v - sy);
            }
            if y + 1 < dims[1] {
                visit(v + sy);
            }
            if z > 0 {
                visit(v - sz);
            }
            if z + 1 < dims[2] {
                visit(v + sz);
            }
        }
        regions += 1;
    }
    let regions = regions as usize;
    // Samples: lattice nodes of each region, thinned to SIGN_SAMPLES_PER_REGION, plus its first.
    let mut lattice: Vec<Vec<u32>> = vec![Vec::new(); regions];
    for z in (0..dims[2]).step_by(SAMPLE_STRIDE) {
        for y in (0..dims[1]).step_by(SAMPLE_STRIDE) {
            for x in (0..dims[0]).step_by(SAMPLE_STRIDE) {
                let i = grid.index(x, y, z);
                let l = label[i];
                if l < SHELL {
                    lattice[l as usize].push(i as u32);
                }
            }
        }
    }
    let samples: Vec<(u32, u32)> = lattice
        .iter()
        .enumerate()
        .flat_map(|(r, nodes)| {
            let step = nodes.len().div_ceil(SIGN_SAMPLES_PER_REGION).max(1);
            std::iter::once((r as u32, first_node[r]))
                .chain(nodes.iter().step_by(step).map(move |&i| (r as u32, i)))
        })
        .collect();
    let sample_inside: Vec<bool> = samples
        .par_iter()
        .with_min_len(16)
        .map(|&(_, i)| query.is_inside(node_pos(i)))
        .collect();
    // Per region: 0 = unknown, 1 = outside, 2 = inside, 3 = mixed.
    let mut region_state = vec![0u8; regions];
    for (&(r, _), &inside) in samples.iter().zip(&sample_inside) {
        region_state[r as usize] |= if inside { 2 } else { 1 };
    }
    let leaky_regions = region_state.iter().filter(|&&s| s == 3).count();
    let leaky_nodes: Vec<u32> = if leaky_regions > 0 {
        (0..n as u32)
            .into_par_iter()
            .with_min_len(4096)
            .filter(|&i| {
                let l = label[i as usize];
                l < SHELL && region_state[l as usize] == 3
            })
            .collect()
    } else {
        Vec::new()
    };
    // Leaky regions: blocks of BLOCK³ cells that hold no band node contain no surface, so the
    // winding number is harmonic (smooth) there; when the block's 8 corners agree with a margin,
    // its nodes take their sign. Other leaky nodes are evaluated one by one.
    let mut block_evaluations = 0usize;
    let leaky_inside: Vec<bool> = if leaky_nodes.is_empty() {
        Vec::new()
    } else {
        let bd = dims.map(|d| (d - 1).div_ceil(BLOCK));
        let block_index = |b: [usize; 3]| b[0] + bd[0] * (b[1] + bd[1] * b[2]);
        let mut dirty = vec![false; bd[0] * bd[1] * bd[2]];
        for (&i, &d) in candidates.iter().zip(&cand_dist) {
            if d < band {
                let c = grid.coords(i as usize);
                // Every block that contains node c (it may sit on block faces).
                let lo = c.map(|x| x.saturating_sub(1) / BLOCK);
                let hi = [0, 1, 2].map(|a| (c[a] / BLOCK).min(bd[a] - 1));
                for bz in lo[2]..=hi[2] {
                    for by in lo[1]..=hi[1] {
                        for bx in lo[0]..=hi[0] {
                            dirty[block_index([bx, by, bz])] = true;
                        }
                    }
                }
            }
        }
        // Partial blocks at the far faces have no far corners: dirty.
        for bz in 0..bd[2] {
            for by in 0..bd[1] {
                for bx in 0..bd[0] {
                    let b = [bx, by, bz];
                    if (0..3).any(|a| (b[a] + 1) * BLOCK > dims[a] - 1) {
                        dirty[block_index(b)] = true;
                    }
                }
            }
        }
        let lattice_nodes: Vec<u32> = (0..n as u32)
            .into_par_iter()
            .with_min_len(4096)
            .filter(|&i| grid.coords(i as usize).iter().all(|&x| x % BLOCK == 0))
            .collect();
        let lattice_w: Vec<f32> = lattice_nodes
            .par_iter()
            .with_min_len(16)
            .map(|&i| query.winding_number(node_pos(i)))
            .collect();
        block_evaluations = lattice_nodes.len();
        let corner_w = |c: [usize; 3]| -> f32 {
            let i = grid.index(c[0], c[1], c[2]) as u32;
            lattice_nodes
                .binary_search(&i)
                .map_or(0.5, |k| lattice_w[k])
        };
        // Per block: Some(inside) when its corners agree with margin, None otherwise.
        let block_sign: Vec<Option<bool>> = (0..dirty.len())
            .into_par_iter()
            .map(|b| {
                if dirty[b] {
                    return None;
                }
                let bx = b % bd[0];
                let by = (b / bd[0]) % bd[1];
                let bz = b / (bd[0] * bd[1]);
                let mut all_in = true;
                let mut all_out = true;
                for corner in 0..8 {
                    let c = [
                        (bx + (corner & 1)) * BLOCK,
                        (by + ((corner >> 1) & 1)) * BLOCK,
                        (bz + (corner >> 2)) * BLOCK,
                    ];
                    let w = corner_w(c);
                    all_in &= w > 0.5 + BLOCK_MARGIN;
                    all_out &= w < 0.5 - BLOCK_MARGIN;
                }
                if all_in {
                    Some(true)
                } else if all_out {
                    Some(false)
                } else {
                    None
                }
            })
            .collect();
        let evaluated = std::sync::atomic::AtomicUsize::new(0);
        let result = leaky_nodes
            .par_iter()
            .with_min_len(64)
            .map(|&i| {
                let c = grid.coords(i as usize);
                let b = [0, 1, 2].map(|a| (c[a] / BLOCK).min(bd[a] - 1));
                match block_sign[block_index(b)] {
                    Some(inside) => inside,
                    None => {
                        evaluated.fetch_add(1, Ordering::Relaxed);
                        query.is_inside(node_pos(i))
                    }
                }
            })
            .collect();
        block_evaluations += evaluated.into_inner();
        result
    };

    // 4. Values.
    let mut values: Vec<f32> = dist
        .par_iter()
        .zip(label.par_iter())
        .map(|(&d, &l)| {
            if l < SHELL && region_state[l as usize] == 2 {
                -d
            } else {
                d
            }
        })
        .collect();
    for (&i, &inside) in shell_nodes.iter().zip(&shell_inside) {
        if inside {
            values[i as usize] = -dist[i as usize];
        }
    }
    for (&i, &inside) in leaky_nodes.iter().zip(&leaky_inside) {
        values[i as usize] = if inside {
            -dist[i as usize]
        } else {
            dist[i as usize]
        };
    }

    SdfGrid {
        grid: *grid,
        values,
        band,
        stats: SdfStats {
            band_nodes,
            winding_evaluations: shell_nodes.len() + samples.len() + block_evaluations,
            regions,
            leaky_regions,
        },
    }
}

/// A boolean operation on two solids.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum BooleanOp {
    /// `A ∪ B`: `min(d_A, d_B)`.
    Union,
    /// `A ∩ B`: `max(d_A, d_B)`.
    Intersection,
    /// `A \ B`: `max(d_A, −d_B)`.
    Difference,
}

/// Default [`BooleanOptions::difference_margin_m`]: none.
pub const DEFAULT_DIFFERENCE_MARGIN_M: f32 = 0.0;

/// Options of [`boolean`] and friends.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
#[serde(default)]
pub struct BooleanOptions {
    /// How the operands' SDFs are computed.
    pub sdf: SdfOptions,
    /// How the surface is extracted.
    pub surface: SurfaceOptions,
    /// For [`BooleanOp::Difference`]: `B` is grown by this distance before it is subtracted,
    /// `max(d_A, −(d_B − margin))`. Where `A`'s and `B`'s surfaces (nearly) coincide, e.g.
    /// `(bust ∪ hair) \ bust`, a margin of about one voxel removes the paper-thin slivers that
    /// the two discretisations leave. Default [`DEFAULT_DIFFERENCE_MARGIN_M`].
    ///
    /// # Units
    /// Metres.
    pub difference_margin_m: f32,
}

impl BooleanOptions {
    /// Sets [`BooleanOptions::sdf`].
    pub fn with_sdf(mut self, sdf: SdfOptions) -> Self {
        self.sdf = sdf;
        self
    }
    /// Sets [`BooleanOptions::surface`].
    pub fn with_surface(mut self, surface: SurfaceOptions) -> Self {
        self.surface = surface;
        self
    }
    /// Sets [`BooleanOptions::difference_margin_m`] (non-finite values count as 0).
    ///
    /// # Units
    /// Metres.
    pub fn with_difference_margin_m(mut self, margin_m: f32) -> Self {
        self.difference_margin_m = if margin_m.is_finite() { margin_m } else { 0.0 };
        self
    }
}

/// The SDF of `op(A, B)` on a grid covering the result (`A`'s box for a difference, the union
/// of the boxes for a union, their intersection for an intersection).
///
/// # Units
/// `voxel_m` in metres.
pub fn boolean_sdf(
    op: BooleanOp,
    a: &MeshQuery,
    b: &MeshQuery,
    voxel_m: f32,
    options: &SdfOptions,
) -> Result<SdfGrid, VolumeError> {
    boolean_sdf_with_margin(op, a, b, voxel_m, options, 0.0)
}

fn boolean_sdf_with_margin(
    op: BooleanOp,
    a: &MeshQuery,
    b: &MeshQuery,
    voxel_m: f32,
    options: &SdfOptions,
    margin: f32,
) -> Result<SdfGrid, VolumeError> {
    let (alo, ahi) = a.bounding_box();
    let (blo, bhi) = b.bounding_box();
    let (lo, hi) = match op {
        BooleanOp::Difference => (alo, ahi),
        BooleanOp::Union => (alo.min(blo), ahi.max(bhi)),
        BooleanOp::Intersection => {
            let (lo, hi) = (alo.max(blo), ahi.min(bhi));
            if lo.cmpgt(hi).any() {
                return Err(VolumeError::EmptySurface);
            }
            (lo, hi)
        }
    };
    let grid = Grid3::around(
        lo,
        hi,
        voxel_m,
        options.padding_voxels.max(1),
        options.max_nodes,
    )?;
    // B's values must stay exact a voxel beyond the margin, or the clamp would hide the offset.
    let b_options = if margin > 0.0 {
        let needed = margin / grid.voxel + 1.0;
        options
            .clone()
            .with_band_voxels(options.band_voxels_clamped().max(needed))
    } else {
        options.clone()
    };
    let (da, db) = rayon::join(
        || sdf_on_grid(a, &grid, options),
        || sdf_on_grid(b, &grid, &b_options),
    );
    match op {
        BooleanOp::Union => da.combine(&db, f32::min),
        BooleanOp::Intersection => da.combine(&db, f32::max),
        BooleanOp::Difference => da.combine(&db, |x, y| x.max(margin - y)),
    }
}

/// `op(A, B)` as a closed manifold mesh (see the module docs).
///
/// # Units
/// `voxel_m` in metres.
pub fn boolean(
    op: BooleanOp,
    a: &MeshQuery,
    b: &MeshQuery,
    voxel_m: f32,
    options: &BooleanOptions,
) -> Result<TriMesh, VolumeError> {
    let margin = if options.difference_margin_m.is_finite() {
        options.difference_margin_m
    } else {
        0.0
    };
    let sdf = boolean_sdf_with_margin(op, a, b, voxel_m, &options.sdf, margin)?;
    extract_surface(&sdf, &options.surface)
}

fn boolean_meshes(
    op: BooleanOp,
    a: &TriMesh,
    b: &TriMesh,
    voxel_m: f32,
    options: &BooleanOptions,
) -> Result<TriMesh, VolumeError> {
    if !(voxel_m.is_finite() && voxel_m > 0.0) {
        return Err(VolumeError::InvalidVoxelSize { voxel_m });
    }
    let (qa, qb) = rayon::join(|| MeshQuery::new(a), || MeshQuery::new(b));
    boolean(op, &qa, &qb, voxel_m, options)
}

/// `A \ B` (points of `A` not in `B`) as a closed manifold mesh; see [`boolean`].
///
/// # Units
/// `voxel_m` in metres.
pub fn difference(
    a: &TriMesh,
    b: &TriMesh,
    voxel_m: f32,
    options: &BooleanOptions,
) -> Result<TriMesh, VolumeError> {
    boolean_meshes(BooleanOp::Difference, a, b, voxel_m, options)
}

/// `A ∪ B` as a closed manifold mesh; see [`boolean`].
///
/// # Units
/// `voxel_m` in metres.
pub fn union(
    a: &TriMesh,
    b: &TriMesh,
    voxel_m: f32,
    options: &BooleanOptions,
) -> Result<TriMesh, VolumeError> {
    boolean_meshes(BooleanOp::Union, a, b, voxel_m, options)
}

/// `A ∩ B` as a closed manifold mesh; see [`boolean`].
///
/// # Units
/// `voxel_m` in metres.
pub fn intersection(
    a: &TriMesh,
    b: &TriMesh,
    voxel_m: f32,
    options: &BooleanOptions,
) -> Result<TriMesh, VolumeError> {
    boolean_meshes(BooleanOp::Intersection, a, b, voxel_m, options)
}
