//! Poisson-disk sampling inside a volume and on a surface (seeded, radius in metres).
//!
//! * [`poisson_volume`]: Bridson's algorithm ("Fast Poisson disk sampling in arbitrary
//!   dimensions", 2007) with a background grid: grow from an active list, `attempts` candidates
//!   per active sample in the shell `r ≤ |x − s| ≤ 2r`, followed by a scan that throws one dart
//!   into every empty cell of side just under `r/√3` (and grows again from each accepted dart). The scan makes
//!   the result *maximal* in the following sense: no ball of radius `2r` that lies inside the
//!   region is empty (its central ball of radius `r` contains a whole scan cell, whose dart
//!   conflicts with no sample). It also finds disconnected parts of the region.
//! * [`poisson_surface`]: dart throwing over area-stratified random candidates on the faces,
//!   Euclidean distance, accepted in random order slab by slab (two phases of parallel slabs);
//!   returns points with their faces and barycentric coordinates.
//! * [`radius_for_volume_count`], [`radius_for_area_count`]: the radius that gives about
//!   `count` samples, from the packing densities measured for these samplers.
//!
//! Every result satisfies `|x_i − x_j| ≥ r` for `i ≠ j` and is a deterministic function of the
//! inputs and the seed.

use crate::mesh::TriMesh;
use crate::volume::SdfGrid;
use glam::Vec3;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use rayon::prelude::*;

/// Default candidates per active sample in Bridson's algorithm. Bridson suggests 30; 12 is
/// about twice as fast and only 5% less dense, and the final dart scan keeps the result
/// maximal (no empty `2r` ball) either way.
pub const DEFAULT_ATTEMPTS: usize = 12;
/// Default seed.
pub const DEFAULT_SEED: u64 = 0x5EED;
/// Default upper bound on background-grid cells (16 Mi cells = 64 MB).
pub const DEFAULT_MAX_CELLS: usize = 16 << 20;
/// Default number of surface candidates per `r²` of area.
pub const DEFAULT_SURFACE_CANDIDATES_PER_R2: f32 = 8.0;
/// Samples per `r⁻³·m³` that [`poisson_volume`] produces deep inside a region with the default
/// attempts: `count ≈ VOLUME_DENSITY · V / r³` (measured: 0.55 at k = 12, 0.58 at k = 30; see
/// `tests/sampling_poisson.rs`). Regions thin compared with `r` hold more per volume.
pub const VOLUME_DENSITY: f64 = 0.55;
/// Samples per `r⁻²·m²` that [`poisson_surface`] produces with the default candidates:
/// `count ≈ AREA_DENSITY · A / r²` (measured: 0.57 at 8 candidates per r², 0.61 at 16).
pub const AREA_DENSITY: f64 = 0.57;

/// Errors of the samplers.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SamplingError {
    /// The radius is not a positive finite length.
    #[error("Poisson radius {radius} m is not a positive finite length")]
    InvalidRadius {
        /// The value passed.
        radius: f32,
    },
    /// The box is empty or not finite.
    #[error("sampling box {lo:?}..{hi:?} is empty or not finite")]
    InvalidBox {
        /// Lower corner.
        lo: [f32; 3],
        /// Upper corner.
        hi: [f32; 3],
    },
    /// The background grid would be too large.
    #[error(
        "the background grid would have {cells} cells (limit {max_cells}); use a larger radius or raise PoissonOptions::max_cells"
    )]
    TooManyCells {
        /// Cells needed.
        cells: usize,
        /// The configured limit.
        max_cells: usize,
    },
    /// The per-face areas passed do not match the mesh.
    #[error(
        "{areas} face areas were passed for a mesh of {faces} faces; compute them with sampling::face_areas(mesh)"
    )]
    AreaCount {
        /// Entries passed.
        areas: usize,
        /// Faces of the mesh.
        faces: usize,
    },
    /// A target count or measure is not positive.
    #[error("cannot derive a radius for {count} samples in a measure of {measure}")]
    InvalidCount {
        /// The count asked for.
        count: usize,
        /// The volume (m³) or area (m²) given.
        measure: f64,
    },
}

/// Options of the samplers. The radius is a separate argument (it depends on the scale).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
#[serde(default)]
pub struct PoissonOptions {
    /// Seed of the `Pcg64Mcg` generator. Default [`DEFAULT_SEED`].
    pub seed: u64,
    /// Candidates per active sample (Bridson's `k`). Default [`DEFAULT_ATTEMPTS`].
    pub attempts: usize,
    /// Upper bound on background-grid cells. Default [`DEFAULT_MAX_CELLS`].
    pub max_cells: usize,
    /// Surface candidates per `r²` of area. Default [`DEFAULT_SURFACE_CANDIDATES_PER_R2`].
    pub surface_candidates_per_r2: f32,
}

impl Default for PoissonOptions {
    fn default() -> Self {
        PoissonOptions {
            seed: DEFAULT_SEED,
            attempts: DEFAULT_ATTEMPTS,
            max_cells: DEFAULT_MAX_CELLS,
            surface_candidates_per_r2: DEFAULT_SURFACE_CANDIDATES_PER_R2,
        }
    }
}

impl PoissonOptions {
    /// Sets [`PoissonOptions::seed`].
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }
    /// Sets [`PoissonOptions::attempts`] (at least 1).
    pub fn with_attempts(mut self, attempts: usize) -> Self {
        self.attempts = attempts.max(1);
        self
    }
    /// Sets [`PoissonOptions::max_cells`].
    pub fn with_max_cells(mut self, max_cells: usize) -> Self {
        self.max_cells = max_cells;
        self
    }
    /// Sets [`PoissonOptions::surface_candidates_per_r2`].
    pub fn with_surface_candidates_per_r2(mut self, per_r2: f32) -> Self {
        self.surface_candidates_per_r2 = per_r2;
        self
    }
}

/// Samples on a surface with where they lie.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SurfaceSamples {
    /// Sample positions (metres).
    pub points: Vec<Vec3>,
    /// Face of each sample.
    pub faces: Vec<u32>,
    /// Barycentric coordinates of each sample on its face (sum to 1).
    pub barycentrics: Vec<[f32; 3]>,
}

const NONE: u32 = u32::MAX;
/// Side of a scan cell over `r`: just under `1/√3` (see the module docs).
const SCAN_CELL: f32 = 0.999 / 1.732_050_8;

/// Background grid of cell size `r` with per-cell linked lists of samples.
struct HashGrid {
    origin: Vec3,
    inv_cell: f32,
    dims: [usize; 3],
    head: Vec<u32>,
    next: Vec<u32>,
    points: Vec<Vec3>,
    r2: f32,
}

impl HashGrid {
    fn new(lo: Vec3, hi: Vec3, r: f32, max_cells: usize) -> Result<HashGrid, SamplingError> {
        let ext = (hi - lo) / r;
        let mut dims = [0usize; 3];
        let mut cells = 1usize;
        for a in 0..3 {
            let d = ext[a].floor() as f64 + 1.0;
            if d > max_cells as f64 {
                return Err(SamplingError::TooManyCells {
                    cells: usize::MAX,
                    max_cells,
                });
            }
            dims[a] = d as usize;
            cells = cells.saturating_mul(dims[a]);
        }
        if cells > max_cells {
            return Err(SamplingError::TooManyCells { cells, max_cells });
        }
        Ok(HashGrid {
            origin: lo,
            inv_cell: 1.0 / r,
            dims,
            head: vec![NONE; cells],
            next: Vec::new(),
            points: Vec::new(),
            r2: r * r,
        })
    }

    #[inline]
    fn cell_of(&self, p: Vec3) -> [usize; 3] {
        let u = (p - self.origin) * self.inv_cell;
        [0, 1, 2].map(|a| (u[a].max(0.0) as usize).min(self.dims[a] - 1))
    }

    /// True when some sample lies strictly closer than `r` to `p`.
    #[inline]
    fn conflicts(&self, p: Vec3) -> bool {
        let c = self.cell_of(p);
        let [nx, ny, nz] = self.dims;
        let hit_in = |cell: usize| {
            let mut s = self.head[cell];
            while s != NONE {
                if self.points[s as usize].distance_squared(p) < self.r2 {
                    return true;
                }
                s = self.next[s as usize];
            }
            false
        };
        // The own cell first: it is the likeliest to hold a conflicting sample.
        let own = c[0] + nx * (c[1] + ny * c[2]);
        if hit_in(own) {
            return true;
        }
        for z in c[2].saturating_sub(1)..=(c[2] + 1).min(nz - 1) {
            for y in c[1].saturating_sub(1)..=(c[1] + 1).min(ny - 1) {
                let row = nx * (y + ny * z);
                for x in c[0].saturating_sub(1)..=(c[0] + 1).min(nx - 1) {
                    if row + x != own && hit_in(row + x) {
                        return true;
                    }
                }
            }
        }
        false
    }

    fn insert(&mut self, p: Vec3) -> u32 {
        let c = self.cell_of(p);
        let cell = c[0] + self.dims[0] * (c[1] + self.dims[1] * c[2]);
        let id = self.points.len() as u32;
        self.points.push(p);
        self.next.push(self.head[cell]);
        self.head[cell] = id;
        id
    }
}

fn check_radius(radius: f32) -> Result<(), SamplingError> {
    if radius.is_finite() && radius > 0.0 {
        Ok(())
    } else {
        Err(SamplingError::InvalidRadius { radius })
    }
}

/// A uniform random offset in the spherical shell `r ≤ |x| ≤ 2r` (rejection from the cube
/// `[−2r, 2r]³`, acceptance 46%; cheaper than trigonometry and a cube root).
#[inline]
fn shell_offset(rng: &mut Pcg64Mcg, r: f32) -> Vec3 {
    let (r2, r2_4) = (r * r, 4.0 * r * r);
    loop {
        let v = Vec3::new(
            rng.random_range(-2.0..2.0),
            rng.random_range(-2.0..2.0),
            rng.random_range(-2.0..2.0),
        ) * r;
        let l2 = v.length_squared();
        if (r2..=r2_4).contains(&l2) {
            return v;
        }
    }
}

/// Poisson-disk samples inside the region `{p : inside(p)}` within the box `[lo, hi]`, with
/// minimum distance `radius` (see the module docs). `inside` is called a few tens of times per
/// sample: pass something fast (e.g. [`SdfGrid::is_inside`]; [`poisson_in_sdf`] does).
///
/// # Units
/// `lo`, `hi`, `radius` in metres.
pub fn poisson_volume(
    inside: impl Fn(Vec3) -> bool + Sync,
    lo: Vec3,
    hi: Vec3,
    radius: f32,
    options: &PoissonOptions,
) -> Result<Vec<Vec3>, SamplingError> {
    volume_core(inside, None, lo, hi, radius, options)
}

/// [`poisson_volume`] with an optional mask of lattice cells that cannot hold an inside point
/// (the scan skips them without a dart but advances the random stream as if it had thrown
/// one, so the result is identical to the unmasked run).
fn volume_core(
    inside: impl Fn(Vec3) -> bool + Sync,
    mask: Option<&ScanMask>,
    lo: Vec3,
    hi: Vec3,
    radius: f32,
    options: &PoissonOptions,
) -> Result<Vec<Vec3>, SamplingError> {
    check_radius(radius)?;
    if !(lo.is_finite() && hi.is_finite()) || lo.cmpgt(hi).any() {
        return Err(SamplingError::InvalidBox {
            lo: lo.to_array(),
            hi: hi.to_array(),
        });
    }
    // Global lattice of cells of side c < r/√3 (see the module docs): at most one sample per
    // cell, and the scan throws one dart into each empty cell.
    let c = SCAN_CELL * radius;
    let ext = hi - lo;
    let steps = [0, 1, 2].map(|a| ((ext[a] / c).floor() as usize).saturating_add(1));
    let cells = steps
        .iter()
        .fold(1usize, |acc, &s| acc.saturating_mul(s.saturating_add(8)));
    if cells > options.max_cells {
        return Err(SamplingError::TooManyCells {
            cells,
            max_cells: options.max_cells,
        });
    }
    // Slabs along the longest axis, whole lattice rows each, at least SLAB_MIN_ROWS rows (> 4r)
    // thick. The count depends only on the geometry, never on the thread count.
    let ax = longest_axis(ext);
    let n_slabs = (steps[ax] / SLAB_MIN_ROWS).clamp(1, MAX_SLABS);
    let mut even: Vec<Slab> = Vec::with_capacity(n_slabs.div_ceil(2));
    let mut odd: Vec<Slab> = Vec::with_capacity(n_slabs / 2);
    for s in 0..n_slabs {
        let rows = (steps[ax] * s / n_slabs, steps[ax] * (s + 1) / n_slabs);
        let slab = Slab::new(
            lo,
            hi,
            c,
            steps,
            ax,
            rows,
            s + 1 == n_slabs,
            radius,
            options.seed,
            s,
        );
        if s % 2 == 0 {
            even.push(slab);
        } else {
            odd.push(slab);
        }
    }
    let attempts = options.attempts.max(1);
    // Phase 1: even slabs (pairwise farther apart than r), in parallel; phase 2: odd slabs,
    // checking against their finished even neighbours.
    even.par_iter_mut()
        .for_each(|slab| slab.run([None, None], attempts, &inside, mask));
    odd.par_iter_mut().enumerate().for_each(|(i, slab)| {
        slab.run([even.get(i), even.get(i + 1)], attempts, &inside, mask);
    });
    let mut points = Vec::new();
    for i in 0..n_slabs {
        let slab = if i % 2 == 0 {
            &even[i / 2]
        } else {
            &odd[i / 2]
        };
        points.extend_from_slice(&slab.points);
    }
    Ok(points)
}

/// Lattice rows per slab at least (≈ 4.6 r: same-phase slabs stay more than `r` apart).
const SLAB_MIN_ROWS: usize = 8;
/// At most this many slabs.
const MAX_SLABS: usize = 16;
/// Padding cells of a slab's grid along the slab axis (neighbour queries reach 4 rows out).
const PAD_AX: usize = 4;
/// Padding cells across the slab axis.
const PAD: usize = 2;

/// One slab of the volume sampler: its lattice rows, a one-sample-per-cell grid over them
/// (padded), its samples and its random stream.
struct Slab {
    /// Lattice origin (global).
    lo: Vec3,
    hi: Vec3,
    c: f32,
    steps: [usize; 3],
    ax: usize,
    rows: (usize, usize),
    last: bool,
    r2: f32,
    /// Padded dims of `cells`.
    dims: [usize; 3],
    cells: Vec<u32>,
    points: Vec<Vec3>,
    /// Linear offsets of the cells that can hold a sample closer than r.
    offsets: Vec<isize>,
    rng: Pcg64Mcg,
}

impl Slab {
    #[allow(clippy::too_many_arguments)]
    fn new(
        lo: Vec3,
        hi: Vec3,
        c: f32,
        steps: [usize; 3],
        ax: usize,
        rows: (usize, usize),
        last: bool,
        radius: f32,
        seed: u64,
        index: usize,
    ) -> Slab {
        let mut dims = [0usize; 3];
        for a in 0..3 {
            dims[a] = if a == ax {
                rows.1 - rows.0 + 2 * PAD_AX
            } else {
                steps[a] + 2 * PAD
            };
        }
        // Cells (dx, dy, dz) whose gap to the centre cell is below r: Σ max(|d|−1, 0)² c² < r².
        let mut offs: Vec<(i64, isize)> = Vec::new();
        let lim = (radius / c).ceil() as i64 + 1;
        for dz in -lim..=lim {
            for dy in -lim..=lim {
                for dx in -lim..=lim {
                    let gap = |d: i64| ((d.abs() - 1).max(0) as f32) * c;
                    let g2 = gap(dx).powi(2) + gap(dy).powi(2) + gap(dz).powi(2);
                    if g2 < radius * radius {
                        let lin = dx as isize
                            + dims[0] as isize * (dy as isize + dims[1] as isize * dz as isize);
                        offs.push((dx * dx + dy * dy + dz * dz, lin));
                    }
                }
            }
        }
        offs.sort();
        Slab {
            lo,
            hi,
            c,
            steps,
            ax,
            rows,
            last,
            r2: radius * radius,
            dims,
            cells: vec![NONE; dims[0] * dims[1] * dims[2]],
            points: Vec::new(),
            offsets: offs.into_iter().map(|o| o.1).collect(),
            rng: Pcg64Mcg::seed_from_u64(
                seed ^ (index as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15),
            ),
        }
    }

    /// Padded-grid cell of `p` (clamped).
    #[inline]
    fn cell_of(&self, p: Vec3) -> usize {
        let u = (p - self.lo) / self.c;
        let mut idx = [0usize; 3];
        for a in 0..3 {
            let (first, pad) = if a == self.ax {
                (self.rows.0 as f32, PAD_AX as f32)
            } else {
                (0.0, PAD as f32)
            };
            // Truncation is floor for the non-negative values kept by max.
            let g = (u[a] - first + pad).max(0.0) as usize;
            idx[a] = g.min(self.dims[a] - 1);
        }
        idx[0] + self.dims[0] * (idx[1] + self.dims[1] * idx[2])
    }

    /// True when a sample of this slab lies closer than r to `p`. `p` must be within 2 cells
    /// (own rows) or 4 rows along the slab axis (neighbour queries) of the padded interior.
    #[inline]
    fn conflicts(&self, p: Vec3) -> bool {
        let base = self.cell_of(p) as isize;
        // A negative index wraps to a huge one, which `get` rejects like one past the end.
        self.offsets.iter().any(|&o| {
            matches!(self.cells.get((base + o) as usize), Some(&s)
                if s != NONE && self.points[s as usize].distance_squared(p) < self.r2)
        })
    }

    /// Padded-grid cell of global lattice cell `g` (which must be in this slab's rows).
    #[inline]
    fn lattice_cell(&self, g: [usize; 3]) -> usize {
        let local = |a: usize| {
            if a == self.ax {
                g[a] - self.rows.0 + PAD_AX
            } else {
                g[a] + PAD
            }
        };
        local(0) + self.dims[0] * (local(1) + self.dims[1] * local(2))
    }

    #[inline]
    fn in_slab(&self, p: Vec3) -> bool {
        let ax = self.ax;
        let start = self.lo[ax] + self.rows.0 as f32 * self.c;
        let end = self.lo[ax] + self.rows.1 as f32 * self.c;
        p.cmpge(self.lo).all()
            && p.cmple(self.hi).all()
            && p[ax] >= start
            && (self.last || p[ax] < end)
    }

    fn insert(&mut self, p: Vec3) {
        let cell = self.cell_of(p);
        self.cells[cell] = self.points.len() as u32;
        self.points.push(p);
    }

    /// Bridson growth from every dart of the scan over this slab's lattice cells.
    fn run(
        &mut self,
        neighbours: [Option<&Slab>; 2],
        attempts: usize,
        inside: &(impl Fn(Vec3) -> bool + Sync),
        mask: Option<&ScanMask>,
    ) {
        let ax = self.ax;
        let r = self.r2.sqrt();
        let start = self.lo[ax] + self.rows.0 as f32 * self.c;
        let end = self.lo[ax] + self.rows.1 as f32 * self.c;
        // Conflict with a sample of this slab or of a finished neighbour slab.
        let blocked = |slab: &Slab, p: Vec3| {
            slab.conflicts(p)
                || (p[ax] - start < r && neighbours[0].is_some_and(|g| g.conflicts(p)))
                || (end - p[ax] < r && neighbours[1].is_some_and(|g| g.conflicts(p)))
        };
        let ok = |slab: &Slab, p: Vec3| slab.in_slab(p) && !blocked(slab, p) && inside(p);
        let mut active: Vec<u32> = Vec::new();
        let (a1, a2) = ((ax + 1) % 3, (ax + 2) % 3);
        // With a mask: the voxel range along a1 of each lattice column, the row's merged
        // voxel mask, and the random draws owed for skipped cells (3 per cell).
        let spans: Vec<(usize, usize)> = mask
            .map(|m| {
                (0..self.steps[a1])
                    .map(|i| m.span(a1, self.lo[a1] + i as f32 * self.c, self.c))
                    .collect()
            })
            .unwrap_or_default();
        let mut row_mask: Vec<bool> = Vec::new();
        let mut owed: u128 = 0;
        let mut g = [0usize; 3];
        for row in self.rows.0..self.rows.1 {
            g[ax] = row;
            for j in 0..self.steps[a2] {
                g[a2] = j;
                if let Some(m) = mask {
                    let span_ax = m.span(ax, self.lo[ax] + row as f32 * self.c, self.c);
                    let span_a2 = m.span(a2, self.lo[a2] + j as f32 * self.c, self.c);
                    if !m.merge_row(span_ax, span_a2, &mut row_mask) {
                        // Nothing of the row can be inside, so no sample lies in it.
                        owed += 3 * self.steps[a1] as u128;
                        continue;
                    }
                }
                for i in 0..self.steps[a1] {
                    g[a1] = i;
                    if let Some(&(v0, v1)) = spans.get(i)
                        && !row_mask[v0..=v1].iter().any(|&b| b)
                    {
                        owed += 3;
                        continue;
                    }
                    let corner =
                        self.lo + Vec3::new(g[0] as f32, g[1] as f32, g[2] as f32) * self.c;
                    if self.cells[self.lattice_cell(g)] != NONE {
                        continue;
                    }
                    if owed > 0 {
                        self.rng.advance(owed);
                        owed = 0;
                    }
                    let u = Vec3::new(self.rng.random(), self.rng.random(), self.rng.random());
                    let p = corner + u * self.c;
                    if !self.in_slab(p) || !inside(p) || blocked(self, p) {
                        continue;
                    }
                    active.push(self.points.len() as u32);
                    self.insert(p);
                    // Newest active sample first: the front stays compact and cache-warm.
                    while let Some(&a) = active.last() {
                        let s = self.points[a as usize];
                        let mut found = false;
                        for _ in 0..attempts {
                            let q = s + shell_offset(&mut self.rng, r);
                            if ok(self, q) {
                                active.push(self.points.len() as u32);
                                self.insert(q);
                                found = true;
                                break;
                            }
                        }
                        if !found {
                            active.pop();
                        }
                    }
                }
            }
        }
    }
}

/// [`poisson_volume`] inside `{sdf < 0}` over the SDF grid's box.
///
/// # Units
/// `radius` in metres.
pub fn poisson_in_sdf(
    sdf: &SdfGrid,
    radius: f32,
    options: &PoissonOptions,
) -> Result<Vec<Vec3>, SamplingError> {
    poisson_in_sdf_below(sdf, 0.0, radius, options)
}

/// [`poisson_volume`] inside `{p : sdf.sample(p) < level}` over the SDF grid's box (e.g. a
/// negative `level` keeps samples that far inside the surface). The result is identical to
/// `poisson_volume(|p| sdf.sample(p) < level, origin, max_corner, radius, options)`, but
/// lattice cells whose voxels all have corner values `≥ level` (trilinear interpolation stays
/// within its corners) are skipped without evaluating the SDF, so the cost follows the volume
/// of the region rather than that of the grid's box.
///
/// # Units
/// `level` and `radius` in metres.
pub fn poisson_in_sdf_below(
    sdf: &SdfGrid,
    level: f32,
    radius: f32,
    options: &PoissonOptions,
) -> Result<Vec<Vec3>, SamplingError> {
    check_radius(radius)?;
    let g = sdf.grid();
    let (lo, hi) = (g.origin, g.max_corner());
    let ext = hi - lo;
    let ax = longest_axis(ext);
    let mask = (g.dims.iter().all(|&d| d >= 2) && level.is_finite())
        .then(|| ScanMask::new(sdf, level, ax));
    volume_core(
        |p| sdf.sample(p) < level,
        mask.as_ref(),
        lo,
        hi,
        radius,
        options,
    )
}

/// The slab axis of [`poisson_volume`]: the longest side of the box (first on ties).
fn longest_axis(ext: Vec3) -> usize {
    if ext.x >= ext.y && ext.x >= ext.z {
        0
    } else if ext.y >= ext.z {
        1
    } else {
        2
    }
}

/// Voxels of an SDF grid that may hold a point with `sample(p) < level` (some corner below
/// `level`, with a small margin for rounding), laid out as `[i_ax][i_a2][i_a1]` with `a1 =
/// (ax + 1) % 3`, `a2 = (ax + 2) % 3`: the volume scan's rows run along `a1`.
struct ScanMask {
    origin: Vec3,
    voxel: f32,
    /// Voxel counts along x, y, z.
    counts: [usize; 3],
    /// The scan axes `(ax, a1, a2)`.
    axes: [usize; 3],
    /// Per voxel, indexed `(i_ax · counts[a2] + i_a2) · counts[a1] + i_a1`.
    bits: Vec<bool>,
    /// Per `(i_ax, i_a2)` column: some voxel of it is set.
    column_any: Vec<bool>,
}

impl ScanMask {
    fn new(sdf: &SdfGrid, level: f32, ax: usize) -> ScanMask {
        let g = sdf.grid();
        let (a1, a2) = ((ax + 1) % 3, (ax + 2) % 3);
        let counts = [0, 1, 2].map(|a| g.dims[a] - 1);
        // Trilinear values lie within their corners up to rounding (~1e-7 relative).
        let cut = level + 1e-4 * g.voxel + 1e-6 * level.abs();
        let values = sdf.values();
        let n1 = counts[a1];
        // Per-voxel minimum of the 8 corners, separably: the x–y pairs in the SDF's own
        // layout (sequential), then the z pair while gathering into the scan layout. NaN
        // corners are ignored (`f32::min`), as `any(v < cut)` ignores them.
        let [nx, ny, _] = g.dims;
        let [vx, vy, _] = counts;
        let plane = vx * vy;
        let mut mxy = vec![0f32; plane * g.dims[2]];
        mxy.par_chunks_mut(plane)
            .zip(values.par_chunks(nx * ny))
            .for_each(|(out, vals)| {
                for j in 0..vy {
                    let (r0, r1) = (
                        &vals[j * nx..(j + 1) * nx],
                        &vals[(j + 1) * nx..(j + 2) * nx],
                    );
                    let o = &mut out[j * vx..(j + 1) * vx];
                    for ((o, a), b) in o.iter_mut().zip(r0.windows(2)).zip(r1.windows(2)) {
                        *o = a[0].min(a[1]).min(b[0].min(b[1]));
                    }
                }
            });
        let mut bits = vec![false; counts[ax] * counts[a2] * n1];
        bits.par_chunks_mut(n1).enumerate().for_each(|(col, out)| {
            let mut v = [0usize; 3];
            v[ax] = col / counts[a2];
            v[a2] = col % counts[a2];
            for (i, bit) in out.iter_mut().enumerate() {
                v[a1] = i;
                let at = v[0] + vx * v[1] + plane * v[2];
                *bit = mxy[at].min(mxy[at + plane]) < cut;
            }
        });
        let column_any = bits.par_chunks(n1).map(|c| c.contains(&true)).collect();
        ScanMask {
            origin: g.origin,
            voxel: g.voxel,
            counts,
            axes: [ax, a1, a2],
            bits,
            column_any,
        }
    }

    /// Voxel indices `(first, last)` along axis `a` that the interval `[start, start + len]`
    /// touches (widened by 1e-3 voxel for rounding, clamped to the grid).
    #[inline]
    fn span(&self, a: usize, start: f32, len: f32) -> (usize, usize) {
        let u0 = (start - self.origin[a]) / self.voxel - 1e-3;
        let u1 = (start + len - self.origin[a]) / self.voxel + 1e-3;
        let top = self.counts[a] - 1;
        // Truncation is floor for the non-negative values kept by max.
        let f = |u: f32| (u.max(0.0) as usize).min(top);
        (f(u0), f(u1))
    }

    /// ORs the `a1` rows of the voxel columns `span_ax × span_a2` into `out` (length
    /// `counts[a1]`); false when none of them has a set voxel.
    fn merge_row(
        &self,
        span_ax: (usize, usize),
        span_a2: (usize, usize),
        out: &mut Vec<bool>,
    ) -> bool {
        let [_, a1, a2] = self.axes;
        let (n1, n2) = (self.counts[a1], self.counts[a2]);
        let mut first = true;
        for i_ax in span_ax.0..=span_ax.1 {
            for i_a2 in span_a2.0..=span_a2.1 {
                let col = i_ax * n2 + i_a2;
                if !self.column_any[col] {
                    continue;
                }
                let src = &self.bits[col * n1..(col + 1) * n1];
                if first {
                    out.clear();
                    out.extend_from_slice(src);
                    first = false;
                } else {
                    for (o, &b) in out.iter_mut().zip(src) {
                        *o |= b;
                    }
                }
            }
        }
        !first
    }
}

/// Total surface area of a mesh, `Σ ½‖(b−a)×(c−a)‖` (face areas in parallel, summed in face
/// order, so the result does not depend on the thread count).
///
/// # Units
/// Square metres.
pub fn surface_area(mesh: &TriMesh) -> f64 {
    face_areas(mesh).iter().sum()
}

/// Per-face areas `½‖(b−a)×(c−a)‖` in f64, computed in parallel (shape `[face_count]`;
/// [`surface_area`] is their sum in face order).
///
/// # Units
/// Square metres.
pub fn face_areas(mesh: &TriMesh) -> Vec<f64> {
    (0..mesh.face_count())
        .into_par_iter()
        .with_min_len(4096)
        .map(|f| {
            let [a, b, c] = mesh.face_positions(f).map(|v| v.as_dvec3());
            0.5 * (b - a).cross(c - a).length()
        })
        .collect()
}

/// Faces per candidate chunk of [`poisson_surface`] (fixed, so the candidates do not depend on
/// the thread count).
pub const SURFACE_CHUNK_FACES: usize = 1024;
/// Random draws per surface candidate (face, two barycentric coordinates, acceptance key).
const DRAWS_PER_CANDIDATE: u128 = 4;
/// At most this many slabs of [`poisson_surface`].
pub const MAX_SURFACE_SLABS: usize = 32;

/// Poisson-disk samples on the surface of `mesh` with minimum Euclidean distance `radius`:
/// `N = ⌈surface_candidates_per_r2 · A / r²⌉` area-uniform candidates, accepted in random order
/// when no accepted sample is closer than `radius`.
///
/// The algorithm, a deterministic function of the mesh, the radius and the seed (independent of
/// the thread count):
/// 1. Faces are split into chunks of [`SURFACE_CHUNK_FACES`]; chunk `c` with cumulative areas
///    `P_c ≤ … < P_{c+1}` gets candidates `⌊N·P_c/A⌋ .. ⌊N·P_{c+1}/A⌋` (area-stratified).
///    Candidate `i` takes draws `4i .. 4i+3` of one `Pcg64Mcg` stream seeded with the seed: a
///    uniform f64 `U` that places the chunk's `t`-th of `m` candidates at the area position
///    `(t + U)/m · A_c` within the chunk (jittered strata; the face is the first whose
///    cumulative area exceeds it), `u, v` (reflected onto the triangle: barycentrics
///    `[1 − u − v, u, v]`) and a u32 key. Chunks run in parallel.
/// 2. The bounding box is cut across its longest axis (the first of equal ones) into
///    `n = clamp(⌊L / 2r⌋, 1, MAX_SURFACE_SLABS)` slabs
///    of equal thickness `≥ 2r`; each candidate belongs to the slab of its position.
/// 3. Even slabs, then odd slabs (each phase in parallel: same-phase slabs are more than `r`
///    apart) accept their candidates in the order of `(key, index)`, each one unless an
///    accepted sample of its own or a neighbouring (finished) slab lies closer than `r`.
///
/// Samples are returned slab by slab, in acceptance order.
///
/// # Units
/// `radius` in metres.
pub fn poisson_surface(
    mesh: &TriMesh,
    radius: f32,
    options: &PoissonOptions,
) -> Result<SurfaceSamples, SamplingError> {
    check_radius(radius)?;
    poisson_surface_with_areas(mesh, &face_areas(mesh), radius, options)
}

/// [`poisson_surface`] with the per-face areas already computed (by [`face_areas`]; a caller
/// that needs the total area first computes them once). `areas` must have one entry per face.
///
/// # Units
/// `areas` in square metres, `radius` in metres.
///
/// # Errors
/// As [`poisson_surface`]; [`SamplingError::AreaCount`] when `areas` has the wrong length.
pub fn poisson_surface_with_areas(
    mesh: &TriMesh,
    areas: &[f64],
    radius: f32,
    options: &PoissonOptions,
) -> Result<SurfaceSamples, SamplingError> {
    check_radius(radius)?;
    if areas.len() != mesh.face_count() {
        return Err(SamplingError::AreaCount {
            areas: areas.len(),
            faces: mesh.face_count(),
        });
    }
    let (lo, hi) = mesh.bounding_box();
    // Chunk areas (f64, summed in face order per chunk) and their prefix.
    let chunk_area: Vec<f64> = areas
        .par_chunks(SURFACE_CHUNK_FACES)
        .map(|c| c.iter().sum())
        .collect();
    let mut prefix = Vec::with_capacity(chunk_area.len() + 1);
    let mut total = 0.0f64;
    prefix.push(0.0);
    for a in &chunk_area {
        total += a;
        prefix.push(total);
    }
    let per_r2 = if options.surface_candidates_per_r2.is_finite() {
        options.surface_candidates_per_r2.max(0.1) as f64
    } else {
        DEFAULT_SURFACE_CANDIDATES_PER_R2 as f64
    };
    let candidates = (per_r2 * total / (radius as f64 * radius as f64)).ceil();
    if candidates > 64.0 * options.max_cells as f64 || candidates >= u32::MAX as f64 {
        return Err(SamplingError::TooManyCells {
            cells: candidates as usize,
            max_cells: options.max_cells,
        });
    }
    // NaN (a non-finite mesh) or no area: nothing to sample.
    if candidates.is_nan() || candidates < 1.0 || total.is_nan() || total <= 0.0 {
        return Ok(SurfaceSamples::default());
    }
    let n = candidates as usize;
    let ext = hi - lo;
    let ax = longest_axis(ext);
    let n_slabs = ((ext[ax] / (2.0 * radius)).floor() as usize).clamp(1, MAX_SURFACE_SLABS);
    // Every slab grid together spans the box once (plus one cell of padding per side).
    let cells = [0, 1, 2].iter().fold(1f64, |acc, &a| {
        let d = if a == ax {
            (ext[a] / radius).floor() as f64 + 1.0 + 3.0 * n_slabs as f64
        } else {
            (ext[a] / radius).floor() as f64 + 1.0
        };
        acc * d
    });
    if cells.is_nan() || cells > options.max_cells as f64 {
        return Err(SamplingError::TooManyCells {
            cells: if cells.is_finite() {
                cells as usize
            } else {
                usize::MAX
            },
            max_cells: options.max_cells,
        });
    }
    // 1. Candidates, chunk by chunk in parallel (collect keeps the chunk order).
    let bound = |c: usize| -> usize {
        if c + 1 >= prefix.len() {
            n
        } else {
            ((n as f64 * prefix[c] / total).floor() as usize).min(n)
        }
    };
    let cands: Vec<Candidate> = areas
        .par_chunks(SURFACE_CHUNK_FACES)
        .enumerate()
        .flat_map_iter(|(c, chunk)| {
            let (start, end) = (bound(c), bound(c + 1).max(bound(c)));
            let first = c * SURFACE_CHUNK_FACES;
            let mut local = Vec::with_capacity(chunk.len());
            let mut acc = 0.0f64;
            for a in chunk {
                acc += a;
                local.push(acc);
            }
            let mut rng = Pcg64Mcg::seed_from_u64(options.seed);
            rng.advance(DRAWS_PER_CANDIDATE * start as u128);
            // Jittered strata: candidate t of m lies at area (t + U) / m · A_c of the chunk,
            // increasing in t, so the face is found by walking the chunk's cumulative areas.
            let m = (end - start) as f64;
            let mut walk = 0usize;
            (0..end - start).map(move |t| {
                let x: f64 = (t as f64 + rng.random::<f64>()) / m * acc;
                while walk + 1 < local.len() && local[walk] <= x {
                    walk += 1;
                }
                let f = first + walk;
                // Uniform barycentrics: reflect the unit square onto the triangle.
                let (mut u, mut v): (f32, f32) = (rng.random(), rng.random());
                if u + v > 1.0 {
                    u = 1.0 - u;
                    v = 1.0 - v;
                }
                let key: u32 = rng.random();
                let [a, b, c] = mesh.face_positions(f);
                let p = (a.as_dvec3() * (1.0 - u - v) as f64
                    + b.as_dvec3() * u as f64
                    + c.as_dvec3() * v as f64)
                    .as_vec3();
                Candidate {
                    p,
                    face: f as u32,
                    u,
                    v,
                    key,
                }
            })
        })
        .collect();
    // 2. Slabs across the longest axis; each lists its candidates as `key << 32 | index`.
    let width = ext[ax] / n_slabs as f32;
    let slab_of = |p: Vec3| -> usize {
        let s = ((p[ax] - lo[ax]) / width).floor();
        if s >= 0.0 {
            (s as usize).min(n_slabs - 1)
        } else {
            0
        }
    };
    let mut orders: Vec<Vec<u64>> = vec![Vec::new(); n_slabs];
    for (i, c) in cands.iter().enumerate() {
        orders[slab_of(c.p)].push((u64::from(c.key) << 32) | i as u64);
    }
    let mut even = Vec::with_capacity(n_slabs.div_ceil(2));
    let mut odd = Vec::with_capacity(n_slabs / 2);
    for (s, order) in orders.into_iter().enumerate() {
        let start = lo[ax] + s as f32 * width;
        let end = if s + 1 == n_slabs {
            hi[ax]
        } else {
            lo[ax] + (s + 1) as f32 * width
        };
        let mut slo = lo;
        let mut shi = hi;
        slo[ax] = start - radius;
        shi[ax] = end + radius;
        let slab = SurfaceSlab {
            grid: HashGrid::new(slo, shi, radius, options.max_cells)?,
            start,
            end,
            order,
            accepted: Vec::new(),
        };
        if s % 2 == 0 {
            even.push(slab);
        } else {
            odd.push(slab);
        }
    }
    // 3. Even slabs, then odd slabs against their finished even neighbours.
    even.par_iter_mut()
        .for_each(|slab| slab.run(&cands, ax, radius, [None, None]));
    odd.par_iter_mut().enumerate().for_each(|(i, slab)| {
        slab.run(&cands, ax, radius, [even.get(i), even.get(i + 1)]);
    });
    let total_accepted: usize = even.iter().chain(&odd).map(|s| s.accepted.len()).sum();
    let mut out = SurfaceSamples {
        points: Vec::with_capacity(total_accepted),
        faces: Vec::with_capacity(total_accepted),
        barycentrics: Vec::with_capacity(total_accepted),
    };
    for s in 0..n_slabs {
        let slab = if s % 2 == 0 {
            &even[s / 2]
        } else {
            &odd[s / 2]
        };
        for &i in &slab.accepted {
            let c = &cands[i as usize];
            out.points.push(c.p);
            out.faces.push(c.face);
            out.barycentrics.push([1.0 - c.u - c.v, c.u, c.v]);
        }
    }
    Ok(out)
}

/// A surface candidate of [`poisson_surface`].
struct Candidate {
    p: Vec3,
    face: u32,
    u: f32,
    v: f32,
    key: u32,
}

/// One slab of [`poisson_surface`]: its accepted samples in a grid (padded by `r` along the
/// slab axis), its candidates in acceptance order, the accepted candidates' indices.
struct SurfaceSlab {
    grid: HashGrid,
    start: f32,
    end: f32,
    order: Vec<u64>,
    accepted: Vec<u32>,
}

impl SurfaceSlab {
    fn run(&mut self, cands: &[Candidate], ax: usize, r: f32, neighbours: [Option<&Self>; 2]) {
        self.order.sort_unstable();
        for &key in &self.order {
            let i = key as u32;
            let p = cands[i as usize].p;
            let blocked = self.grid.conflicts(p)
                || (p[ax] - self.start < r && neighbours[0].is_some_and(|g| g.grid.conflicts(p)))
                || (self.end - p[ax] < r && neighbours[1].is_some_and(|g| g.grid.conflicts(p)));
            if !blocked {
                self.grid.insert(p);
                self.accepted.push(i);
            }
        }
    }
}

/// The radius for about `count` samples of [`poisson_volume`] in a region of volume
/// `volume_m3`: `r = (VOLUME_DENSITY · V / count)^(1/3)` (regions thin compared with `r`
/// get fewer).
///
/// # Units
/// `volume_m3` in cubic metres; the result in metres.
pub fn radius_for_volume_count(volume_m3: f64, count: usize) -> Result<f32, SamplingError> {
    if count == 0 || !(volume_m3.is_finite() && volume_m3 > 0.0) {
        return Err(SamplingError::InvalidCount {
            count,
            measure: volume_m3,
        });
    }
    Ok((VOLUME_DENSITY * volume_m3 / count as f64).cbrt() as f32)
}

/// The radius for about `count` samples of [`poisson_surface`] (default candidates) on a
/// surface of area `area_m2`: `r = (AREA_DENSITY · A / count)^(1/2)`.
///
/// # Units
/// `area_m2` in square metres; the result in metres.
pub fn radius_for_area_count(area_m2: f64, count: usize) -> Result<f32, SamplingError> {
    if count == 0 || !(area_m2.is_finite() && area_m2 > 0.0) {
        return Err(SamplingError::InvalidCount {
            count,
            measure: area_m2,
        });
    }
    Ok((AREA_DENSITY * area_m2 / count as f64).sqrt() as f32)
}
