//! Which volume samples have a strand within `r`.
//!
//! A strand "passes through the sphere of radius r" around a sample when one of its points lies
//! within `r` (points are `step ≤ r/4` apart by default, so the segment test differs from the point
//! test by at most `step²/(8r)`). Strand points are counting-sorted into a uniform grid of cell
//! size ≥ `r` laid over the samples' bounding box grown by `r` (points outside it are farther than
//! `r` from every sample and are skipped); a query scans the ≤ 27 cells meeting its ball and stops
//! at the first hit. Accepted gap-filled strands go into a small hash map of the same cells.

use std::collections::HashMap;

use glam::Vec3;
use rayon::prelude::*;

use crate::field::{bounds, grid_dims, grid_spacing};

/// Largest number of cells of the coverage grid.
const MAX_CELLS: usize = 1 << 24;

/// Cell geometry shared by the static grid and the dynamic map.
#[derive(Clone, Copy)]
pub(crate) struct Cells {
    origin: Vec3,
    inv_cell: f32,
    dims: [usize; 3],
    r: f32,
}

impl Cells {
    /// Cells over the bounding box of `samples` (non-empty) grown by `r`.
    pub(crate) fn new(samples: &[Vec3], r: f32) -> Self {
        let (lo, hi) = bounds(samples);
        let origin = lo - Vec3::splat(r);
        let extent = hi + Vec3::splat(r) - origin;
        let cell = grid_spacing(extent, r, MAX_CELLS);
        Self {
            origin,
            inv_cell: 1.0 / cell,
            dims: grid_dims(extent, cell),
            r,
        }
    }

    /// The cell of `p`, or `None` outside the grid.
    #[inline]
    fn cell_of(&self, p: Vec3) -> Option<usize> {
        let g = (p - self.origin) * self.inv_cell;
        if !(g.x >= 0.0 && g.y >= 0.0 && g.z >= 0.0) {
            return None;
        }
        let (x, y, z) = (g.x as usize, g.y as usize, g.z as usize);
        if x >= self.dims[0] || y >= self.dims[1] || z >= self.dims[2] {
            return None;
        }
        Some((z * self.dims[1] + y) * self.dims[0] + x)
    }

    /// Inclusive cell ranges meeting the ball of radius `r` around `x` (clamped), or `None`.
    #[inline]
    fn ranges(&self, x: Vec3) -> Option<[(usize, usize); 3]> {
        let lo = (x - Vec3::splat(self.r) - self.origin) * self.inv_cell;
        let hi = (x + Vec3::splat(self.r) - self.origin) * self.inv_cell;
        let mut out = [(0, 0); 3];
        for a in 0..3 {
            let m = self.dims[a] as f32 - 1.0;
            if hi[a] < 0.0 || lo[a] > m {
                return None;
            }
            out[a] = (lo[a].clamp(0.0, m) as usize, hi[a].clamp(0.0, m) as usize);
        }
        Some(out)
    }
}

/// Strand points counting-sorted by cell.
pub(crate) struct PointGrid<'a> {
    cells: Cells,
    points: &'a [Vec3],
    /// `start[c]..start[c + 1]` index `order`; length `cells + 1`.
    start: Vec<u32>,
    /// Point indices sorted by cell.
    order: Vec<u32>,
}

impl<'a> PointGrid<'a> {
    /// Sorts `points` (fewer than `u32::MAX`) into `cells`.
    pub(crate) fn new(cells: Cells, points: &'a [Vec3]) -> Self {
        let ncells = cells.dims[0] * cells.dims[1] * cells.dims[2];
        let cell_ids: Vec<u32> = points
            .par_iter()
            .map(|&p| cells.cell_of(p).map_or(u32::MAX, |c| c as u32))
            .collect();
        let mut start = vec![0u32; ncells + 1];
        for &c in &cell_ids {
            if c != u32::MAX {
                start[c as usize + 1] += 1;
            }
        }
        for c in 0..ncells {
            start[c + 1] += start[c];
        }
        let mut fill = start[..ncells].to_vec();
        let mut order = vec![0u32; start[ncells] as usize];
        for (i, &c) in cell_ids.iter().enumerate() {
            if c != u32::MAX {
                let k = &mut fill[c as usize];
                order[*k as usize] = i as u32;
                *k += 1;
            }
        }
        Self {
            cells,
            points,
            start,
            order,
        }
    }

    /// Whether some point lies within `r` of `x`.
    pub(crate) fn any_within(&self, x: Vec3) -> bool {
        let Some([(x0, x1), (y0, y1), (z0, z1)]) = self.cells.ranges(x) else {
            return false;
        };
        let r2 = self.cells.r * self.cells.r;
        for z in z0..=z1 {
            for y in y0..=y1 {
                let row = (z * self.cells.dims[1] + y) * self.cells.dims[0];
                let a = self.start[row + x0] as usize;
                let b = self.start[row + x1 + 1] as usize;
                if self.order[a..b]
                    .iter()
                    .any(|&i| self.points[i as usize].distance_squared(x) <= r2)
                {
                    return true;
                }
            }
        }
        false
    }
}

/// Points added one strand at a time (accepted gap-filled strands).
pub(crate) struct PointMap {
    cells: Cells,
    map: HashMap<usize, Vec<Vec3>>,
}

impl PointMap {
    /// An empty map over `cells`.
    pub(crate) fn new(cells: Cells) -> Self {
        Self {
            cells,
            map: HashMap::new(),
        }
    }

    /// Adds points (those outside the grid are dropped: they cover no sample).
    pub(crate) fn extend(&mut self, points: &[Vec3]) {
        for &p in points {
            if let Some(c) = self.cells.cell_of(p) {
                self.map.entry(c).or_default().push(p);
            }
        }
    }

    /// Whether some added point lies within `r` of `x`.
    pub(crate) fn any_within(&self, x: Vec3) -> bool {
        if self.map.is_empty() {
            return false;
        }
        let Some([(x0, x1), (y0, y1), (z0, z1)]) = self.cells.ranges(x) else {
            return false;
        };
        let r2 = self.cells.r * self.cells.r;
        for z in z0..=z1 {
            for y in y0..=y1 {
                for xx in x0..=x1 {
                    let c = (z * self.cells.dims[1] + y) * self.cells.dims[0] + xx;
                    if let Some(pts) = self.map.get(&c)
                        && pts.iter().any(|p| p.distance_squared(x) <= r2)
                    {
                        return true;
                    }
                }
            }
        }
        false
    }
}
