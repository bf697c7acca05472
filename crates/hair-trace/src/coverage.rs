//! Which volume samples have a strand within `r`.
//!
//! A strand "passes through the sphere of radius r" around a sample when one of its points lies
//! within `r` (points are `step ≤ r/4` apart by default, so the segment test differs from the point
//! test by at most `step²/(8r)`). The forward strands' points are indexed by [`StrandGrid`]: every
//! 4th point of each strand (and its last) counting-sorted into a uniform grid of cell size
//! `≥ r + 2 × longest segment` laid over the samples' bounding box grown by that much (points
//! outside it are too far from every sample and are skipped); a query scans the ≤ 27 cells
//! meeting its ball, checks the stored points' neighbours along their strands, and stops at the
//! first hit (exact: the same answer as testing every point). Accepted gap-filled strands go into
//! a small hash map of cells of size `≥ r`.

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

/// Every [`STRIDE`]-th point of each strand (and its last).
const STRIDE: usize = 4;

/// "Is some strand point within `r`?" over many strands, exactly, from a grid of every
/// [`STRIDE`]-th point of each strand and its last point: every point is at most `STRIDE / 2`
/// points (so `slack = STRIDE / 2 × longest segment`) from a stored point of its strand, so a
/// point within `r` of `x` exists iff some stored point `k` within `r + slack` of `x` has one of
/// `points[k − 2 ..= k + 2]` within `r`. A quarter of the points to sort.
pub(crate) struct StrandGrid<'a> {
    cells: Cells,
    points: &'a [Vec3],
    r2: f32,
    reach2: f32,
    /// `start[c]..start[c + 1]` index `order`; length `cells + 1`.
    start: Vec<u32>,
    /// Stored point indices (into `points`) sorted by cell.
    order: Vec<u32>,
}

impl<'a> StrandGrid<'a> {
    /// Indexes the strands `points[offsets[s]..offsets[s + 1]]` (fewer than `u32::MAX` points)
    /// for queries of radius `r` around points near `samples` (non-empty).
    pub(crate) fn new(samples: &[Vec3], r: f32, points: &'a [Vec3], offsets: &[usize]) -> Self {
        let strands = offsets.len().saturating_sub(1);
        let (kept, longest): (Vec<Vec<u32>>, Vec<f32>) = (0..strands)
            .into_par_iter()
            .with_min_len(64)
            .map(|s| {
                let (a, b) = (offsets[s], offsets[s + 1]);
                let mut k: Vec<u32> = (a..b).step_by(STRIDE).map(|i| i as u32).collect();
                if b > a && (b - 1 - a) % STRIDE != 0 {
                    k.push((b - 1) as u32);
                }
                let seg = points[a..b]
                    .windows(2)
                    .map(|w| w[0].distance_squared(w[1]))
                    .fold(0.0f32, f32::max);
                (k, seg)
            })
            .unzip();
        let slack = (STRIDE / 2) as f32 * longest.into_iter().fold(0.0f32, f32::max).sqrt();
        // A little extra so rounding never loses a neighbour.
        let reach = (r + slack) * 1.0001 + 1e-9;
        let cells = Cells::new(samples, reach);
        let kept: Vec<u32> = kept.concat();
        let ncells = cells.dims[0] * cells.dims[1] * cells.dims[2];
        let cell_ids: Vec<u32> = kept
            .par_iter()
            .map(|&i| {
                cells
                    .cell_of(points[i as usize])
                    .map_or(u32::MAX, |c| c as u32)
            })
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
        for (&i, &c) in kept.iter().zip(&cell_ids) {
            if c != u32::MAX {
                let k = &mut fill[c as usize];
                order[*k as usize] = i;
                *k += 1;
            }
        }
        Self {
            cells,
            points,
            r2: r * r,
            reach2: reach * reach,
            start,
            order,
        }
    }

    /// Whether some strand point lies within `r` of `x`.
    pub(crate) fn any_within(&self, x: Vec3) -> bool {
        let Some([(x0, x1), (y0, y1), (z0, z1)]) = self.cells.ranges(x) else {
            return false;
        };
        let n = self.points.len();
        let hit = |range: &[u32]| {
            range.iter().any(|&k| {
                let k = k as usize;
                let d2 = self.points[k].distance_squared(x);
                d2 <= self.r2
                    || (d2 <= self.reach2
                        && self.points[k.saturating_sub(STRIDE / 2)..(k + STRIDE / 2 + 1).min(n)]
                            .iter()
                            .any(|p| p.distance_squared(x) <= self.r2))
            })
        };
        // The query's own cell first: in dense hair a hit is nearly always there, while the
        // other 26 cells hold mostly points farther than r.
        let own = self.cells.cell_of(x);
        if let Some(c) = own
            && hit(&self.order[self.start[c] as usize..self.start[c + 1] as usize])
        {
            return true;
        }
        for z in z0..=z1 {
            for y in y0..=y1 {
                let row = (z * self.cells.dims[1] + y) * self.cells.dims[0];
                let mut a = self.start[row + x0] as usize;
                let b = self.start[row + x1 + 1] as usize;
                if let Some(c) = own
                    && (row + x0..=row + x1).contains(&c)
                {
                    // Both sides of the own cell, which was scanned already.
                    if hit(&self.order[a..self.start[c] as usize]) {
                        return true;
                    }
                    a = self.start[c + 1] as usize;
                }
                if hit(&self.order[a..b]) {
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

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

        /// The strided grid answers exactly as a test of every point: random walks of random
        /// lengths (1..40 points, so strands shorter than the stride too) with random segment
        /// lengths, queries all over their box.
        #[test]
        fn strand_grid_is_exact(
            seed in 0u64..1_000_000,
            strands in 1usize..30,
            r in 0.002f32..0.02,
        ) {
            use rand::{RngExt, SeedableRng};
            let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(seed);
            let mut points = Vec::new();
            let mut offsets = vec![0usize];
            for _ in 0..strands {
                let n = rng.random_range(1..40usize);
                let mut p = Vec3::new(rng.random(), rng.random(), rng.random()) * 0.1;
                for _ in 0..n {
                    points.push(p);
                    let d = Vec3::new(rng.random(), rng.random(), rng.random()) - 0.5;
                    p += d.normalize_or(Vec3::X) * rng.random_range(0.0..0.5) * r;
                }
                offsets.push(points.len());
            }
            // Half the queries anywhere, half at 0.5–1.5 r from a strand point (near the
            // boundary of the covered set, where a missed neighbour would show).
            let mut samples: Vec<Vec3> = (0..200)
                .map(|_| Vec3::new(rng.random(), rng.random(), rng.random()) * 0.12 - 0.01)
                .collect();
            for _ in 0..200 {
                let p = points[rng.random_range(0..points.len())];
                let d = (Vec3::new(rng.random(), rng.random(), rng.random()) - 0.5)
                    .normalize_or(Vec3::Y);
                samples.push(p + d * rng.random_range(0.5..1.5) * r);
            }
            let grid = StrandGrid::new(&samples, r, &points, &offsets);
            let (mut inside, mut outside) = (0, 0);
            for &s in &samples {
                let brute = points.iter().any(|p| p.distance_squared(s) <= r * r);
                prop_assert_eq!(grid.any_within(s), brute, "sample {:?}", s);
                if brute { inside += 1 } else { outside += 1 }
            }
            // Both answers occur (the near-boundary queries see to that).
            prop_assert!(inside > 0 && outside > 0, "{} inside, {} outside", inside, outside);
        }
    }
}
