//! Where strands may go: the hair volume Ω and the bust.
//!
//! [`Domain`] is the tracer's only view of space. [`FnDomain`] wraps two predicates (analytic
//! shapes in tests); [`GridDomain`] holds two [`OccupancyGrid`]s, the fast form for meshes (bake a
//! grid once from any inside test — winding number, SDF sign — with [`OccupancyGrid::from_fn`]).

use glam::Vec3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// The hair volume Ω and the bust, as inside tests.
///
/// A strand point is accepted when it is inside Ω and not inside the bust. The scalp is the part
/// of the bust surface that roots grow from (see [`crate::Scalp`]); roots lie on it, so they are
/// never tested against the domain.
pub trait Domain: Sync {
    /// True when `p` (metres) lies inside the hair volume Ω.
    fn inside_hair(&self, p: Vec3) -> bool;
    /// True when `p` (metres) lies inside the bust (head and body).
    fn inside_bust(&self, p: Vec3) -> bool;
    /// Signed distance from `p` to Ω's boundary (metres, negative inside), when the domain
    /// knows it: lets a strand slide along the boundary ([`crate::TraceOptions::slide_deg`]).
    /// `None` (the default) keeps the paper's stop at the boundary.
    fn hair_distance(&self, p: Vec3) -> Option<f32> {
        let _ = p;
        None
    }
    /// [`Domain::inside_hair`] at `p` given `distance = hair_distance(p)` already evaluated (the
    /// tracer has it from the sliding rules): must answer exactly as `inside_hair(p)`. The
    /// default calls `inside_hair`; a domain whose inside test is the sign of its distance
    /// ([`SdfDomain`]) answers `distance < 0` without another lookup.
    fn inside_hair_at_distance(&self, p: Vec3, distance: f32) -> bool {
        let _ = distance;
        self.inside_hair(p)
    }
}

/// A domain given by Ω's signed distance (negative inside) and a bust inside test: strands can
/// slide along Ω's boundary ([`Domain::hair_distance`]).
#[derive(Clone, Copy, Debug)]
pub struct SdfDomain<H, B> {
    /// Signed distance to Ω's boundary, metres, negative inside (e.g. a trilinear SDF grid).
    pub hair: H,
    /// Inside test of the bust.
    pub bust: B,
}

impl<H, B> Domain for SdfDomain<H, B>
where
    H: Fn(Vec3) -> f32 + Sync,
    B: Fn(Vec3) -> bool + Sync,
{
    #[inline]
    fn inside_hair(&self, p: Vec3) -> bool {
        (self.hair)(p) < 0.0
    }
    #[inline]
    fn inside_bust(&self, p: Vec3) -> bool {
        (self.bust)(p)
    }
    #[inline]
    fn hair_distance(&self, p: Vec3) -> Option<f32> {
        Some((self.hair)(p))
    }
    #[inline]
    fn inside_hair_at_distance(&self, _p: Vec3, distance: f32) -> bool {
        distance < 0.0
    }
}

/// A domain given by two predicates.
#[derive(Clone, Copy, Debug)]
pub struct FnDomain<H, B> {
    /// Inside test of Ω.
    pub hair: H,
    /// Inside test of the bust.
    pub bust: B,
}

impl<H, B> Domain for FnDomain<H, B>
where
    H: Fn(Vec3) -> bool + Sync,
    B: Fn(Vec3) -> bool + Sync,
{
    #[inline]
    fn inside_hair(&self, p: Vec3) -> bool {
        (self.hair)(p)
    }
    #[inline]
    fn inside_bust(&self, p: Vec3) -> bool {
        (self.bust)(p)
    }
}

/// How an [`OccupancyGrid`] answers a query between voxel centres.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Lookup {
    /// The voxel containing the point decides (1 memory read; the boundary is a voxel staircase).
    #[default]
    Nearest,
    /// Trilinear blend of the 8 surrounding voxel-centre values (0 or 1), inside when ≥ ½
    /// (8 reads; a smoother boundary).
    Trilinear,
}

/// Why an [`OccupancyGrid`] could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum GridError {
    /// The voxel size is not a positive finite number.
    #[error("voxel size {voxel} must be positive and finite")]
    BadVoxel {
        /// The voxel size given (metres).
        voxel: f32,
    },
    /// The bounding box is not finite or has `min > max` on some axis.
    #[error("bounding box {min:?}..{max:?} must be finite with min ≤ max")]
    BadBounds {
        /// Minimum corner.
        min: [f32; 3],
        /// Maximum corner.
        max: [f32; 3],
    },
    /// The grid would have too many voxels.
    #[error(
        "the grid would have {voxels} voxels (max {max}); use a larger voxel size or a smaller box"
    )]
    TooManyVoxels {
        /// Voxels needed.
        voxels: u128,
        /// The limit.
        max: usize,
    },
    /// `cells` does not have `nx·ny·nz` entries.
    #[error("cells has {len} entries but dims {dims:?} need {expected}")]
    CellCount {
        /// Entries given.
        len: usize,
        /// Grid dimensions.
        dims: [usize; 3],
        /// Entries needed.
        expected: usize,
    },
}

/// Largest number of voxels of an [`OccupancyGrid`] (1 byte each).
pub const MAX_VOXELS: usize = 1 << 30;

/// A boolean voxel grid: voxel `(i, j, k)` covers `min + voxel·[i, i+1) × …` and stores whether
/// its centre is inside. Points outside the grid are outside.
///
/// # Units
/// Metres.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OccupancyGrid {
    min: Vec3,
    voxel: f32,
    inv_voxel: f32,
    dims: [usize; 3],
    /// `0`/`1` per voxel, x fastest, then y, then z.
    cells: Vec<u8>,
    lookup: Lookup,
}

impl OccupancyGrid {
    /// Bakes `inside` at the voxel centres of a grid covering `min..max` with cubic voxels of edge
    /// `voxel` (the last voxel on each axis may overhang `max`). Evaluated in parallel.
    pub fn from_fn(
        min: Vec3,
        max: Vec3,
        voxel: f32,
        inside: impl Fn(Vec3) -> bool + Sync,
    ) -> Result<Self, GridError> {
        let dims = Self::dims_for(min, max, voxel)?;
        let slab = dims[0] * dims[1];
        let mut cells = vec![0u8; slab * dims[2]];
        cells.par_chunks_mut(slab).enumerate().for_each(|(z, out)| {
            for y in 0..dims[1] {
                for x in 0..dims[0] {
                    let c = min + (Vec3::new(x as f32, y as f32, z as f32) + 0.5) * voxel;
                    out[y * dims[0] + x] = u8::from(inside(c));
                }
            }
        });
        Ok(Self {
            min,
            voxel,
            inv_voxel: 1.0 / voxel,
            dims,
            cells,
            lookup: Lookup::Nearest,
        })
    }

    /// A grid from explicit cells (`nx·ny·nz` booleans, x fastest) with its minimum corner and
    /// voxel edge.
    pub fn from_cells(
        min: Vec3,
        voxel: f32,
        dims: [usize; 3],
        cells: Vec<bool>,
    ) -> Result<Self, GridError> {
        if !(voxel.is_finite() && voxel > 0.0) {
            return Err(GridError::BadVoxel { voxel });
        }
        if !min.is_finite() {
            return Err(GridError::BadBounds {
                min: min.to_array(),
                max: min.to_array(),
            });
        }
        let expected = dims.iter().map(|&d| d as u128).product::<u128>();
        if expected > MAX_VOXELS as u128 {
            return Err(GridError::TooManyVoxels {
                voxels: expected,
                max: MAX_VOXELS,
            });
        }
        if cells.len() as u128 != expected {
            return Err(GridError::CellCount {
                len: cells.len(),
                dims,
                expected: expected as usize,
            });
        }
        Ok(Self {
            min,
            voxel,
            inv_voxel: 1.0 / voxel,
            dims,
            cells: cells.into_iter().map(u8::from).collect(),
            lookup: Lookup::Nearest,
        })
    }

    fn dims_for(min: Vec3, max: Vec3, voxel: f32) -> Result<[usize; 3], GridError> {
        if !(voxel.is_finite() && voxel > 0.0) {
            return Err(GridError::BadVoxel { voxel });
        }
        if !(min.is_finite() && max.is_finite() && min.cmple(max).all()) {
            return Err(GridError::BadBounds {
                min: min.to_array(),
                max: max.to_array(),
            });
        }
        let n = |e: f32| ((e / voxel).ceil() as u128).max(1);
        let e = max - min;
        let d = [n(e.x), n(e.y), n(e.z)];
        let voxels = d[0] * d[1] * d[2];
        if voxels > MAX_VOXELS as u128 {
            return Err(GridError::TooManyVoxels {
                voxels,
                max: MAX_VOXELS,
            });
        }
        Ok([d[0] as usize, d[1] as usize, d[2] as usize])
    }

    /// Sets how queries between voxel centres are answered.
    pub fn with_lookup(mut self, lookup: Lookup) -> Self {
        self.lookup = lookup;
        self
    }

    /// Minimum corner (metres).
    pub fn min(&self) -> Vec3 {
        self.min
    }

    /// Voxel edge length.
    ///
    /// # Units
    /// Metres.
    pub fn voxel(&self) -> f32 {
        self.voxel
    }

    /// Voxels per axis `[nx, ny, nz]`.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// Number of voxels that are inside.
    pub fn inside_count(&self) -> usize {
        self.cells.iter().filter(|&&c| c != 0).count()
    }

    #[inline]
    fn cell(&self, x: usize, y: usize, z: usize) -> u8 {
        self.cells[(z * self.dims[1] + y) * self.dims[0] + x]
    }

    /// Whether `p` is inside, by the grid's [`Lookup`]. Outside the grid: `false`.
    #[inline]
    pub fn contains(&self, p: Vec3) -> bool {
        let g = (p - self.min) * self.inv_voxel;
        let [nx, ny, nz] = self.dims;
        if !(g.x >= 0.0 && g.y >= 0.0 && g.z >= 0.0)
            || g.x >= nx as f32
            || g.y >= ny as f32
            || g.z >= nz as f32
        {
            return false;
        }
        match self.lookup {
            Lookup::Nearest => self.cell(g.x as usize, g.y as usize, g.z as usize) != 0,
            Lookup::Trilinear => {
                // Voxel centres sit at integer + ½; cells beyond the grid count as outside.
                let c = g - 0.5;
                let i = c.floor();
                let f = c - i;
                let (ix, iy, iz) = (i.x as i64, i.y as i64, i.z as i64);
                let mut acc = 0.0f32;
                for (dz, wz) in [(0, 1.0 - f.z), (1, f.z)] {
                    for (dy, wy) in [(0, 1.0 - f.y), (1, f.y)] {
                        for (dx, wx) in [(0, 1.0 - f.x), (1, f.x)] {
                            let (x, y, z) = (ix + dx, iy + dy, iz + dz);
                            let inside = x >= 0
                                && y >= 0
                                && z >= 0
                                && (x as usize) < nx
                                && (y as usize) < ny
                                && (z as usize) < nz
                                && self.cell(x as usize, y as usize, z as usize) != 0;
                            if inside {
                                acc += wx * wy * wz;
                            }
                        }
                    }
                }
                acc >= 0.5
            }
        }
    }
}

/// A domain made of two occupancy grids (they need not share bounds or voxel size).
///
/// Bake the bust **conservatively** — from an eroded inside test such as `sdf(p) < −√3·voxel`
/// — so that no bust voxel reaches above the scalp. Roots lie on the scalp and the first RK2
/// step is `r/4` long; a voxel staircase standing above the scalp by more than that stops the
/// strand at once (it is counted in `TraceReport::dropped_short`). Ω needs no erosion: leaving Ω
/// is not tested within the root grace length.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GridDomain {
    /// Occupancy of Ω.
    pub hair: OccupancyGrid,
    /// Occupancy of the bust.
    pub bust: OccupancyGrid,
}

impl Domain for GridDomain {
    #[inline]
    fn inside_hair(&self, p: Vec3) -> bool {
        self.hair.contains(p)
    }
    #[inline]
    fn inside_bust(&self, p: Vec3) -> bool {
        self.bust.contains(p)
    }
}
