//! The matching search of the F1 metric: "is there a target point within `r` of `q` whose
//! unit tangent makes an unoriented angle ≤ θ with `t`?" for millions of queries.
//!
//! Target points are bucketed in cubic cells of edge `r (1 + 10⁻⁴)` (the 27 cells around a query hold
//! every candidate) and, inside each cell, sorted by a direction bin: a cube map of the unit
//! sphere with [`BINS_PER_FACE`]² bins per face (zero tangents in one extra bin). A cell with
//! at least [`DENSE_CELL`] points keeps a bit set of its non-empty bins and the start of each,
//! so a query scans only the non-empty bins that can hold a direction within θ of `±t` (one
//! AND of two bit sets finds them): dense regions such as a bun's tie, where cells hold
//! hundreds of points in few or many directions; smaller cells are scanned whole.
//!
//! The pruning is conservative and every candidate gets the exact test of the brute-force
//! definition (`‖p − q‖² ≤ r²` and `|t_p · t| ≥ cos θ`, both in f32), so the answer is the
//! brute-force answer:
//!
//! - bin `b` has centre direction `c_b` and angular radius `ρ_b` (largest angle from `c_b` to a
//!   corner of the bin; the bin is the geodesic hull of its corners, which the cap of radius
//!   `ρ_b < 90°` contains). A direction `d` of bin `b` with `∠(d, ±t) ≤ θ'` and a query
//!   tangent `t` of bin `q` have `∠(c_b, ±c_q) ≤ ρ_b + θ' + ρ_q` (triangle inequality), so a
//!   query of bin `q` skips bin `b` only when `|c_b · c_q| < cos(ρ_b + ρ_q + θ' + 10⁻⁴)` (one
//!   bit set per query bin, precomputed). `θ' = acos(cos θ − 10⁻⁵)` bounds the true angle of
//!   any pair that passes the f32 test (f32 rounding of the dot product and of non-exactly-unit
//!   tangents); the 10⁻⁴ rad covers the f32 rounding of the bin assignment.
//! - a neighbour cell is skipped when the query's distance to it, in cell units from the same
//!   f32 cell coordinates that bucket the points, exceeds `1 + 10⁻³ + 10⁻⁶ · |coordinate|`
//!   (the cell edge is a hair above `r`; the slack covers the rounding of those coordinates).
//! - with `cos θ ≤ 0` (θ = 90°) or a zero query tangent no bin is skipped.

use glam::{DVec3, Vec3};
use rayon::prelude::*;

/// Cube-map bins per face edge: `6 · BINS_PER_FACE²` direction bins (plus one for zero
/// tangents). 8 gives bins of angular radius ≤ 10.2°.
pub(crate) const BINS_PER_FACE: usize = 8;
/// Number of direction bins, the zero-tangent bin included.
const BINS: usize = 6 * BINS_PER_FACE * BINS_PER_FACE + 1;
/// Index of the zero-tangent bin.
const ZERO_BIN: usize = BINS - 1;
/// Cells with at least this many points keep per-bin starts (smaller ones are scanned whole:
/// a few dozen points cost less to test than to index).
pub(crate) const DENSE_CELL: usize = 64;

/// Direction bin of a tangent (scale-invariant; zero and non-finite → [`ZERO_BIN`]).
fn dir_bin(t: Vec3) -> usize {
    let a = t.abs();
    if !(t.is_finite() && a.max_element() > 0.0) {
        return ZERO_BIN;
    }
    // Major axis (ties: first), its sign, and the two other coordinates in [-1, 1].
    let (axis, m) = if a.x >= a.y && a.x >= a.z {
        (0, t.x)
    } else if a.y >= a.z {
        (1, t.y)
    } else {
        (2, t.z)
    };
    let (u, v) = match axis {
        0 => (t.y, t.z),
        1 => (t.z, t.x),
        _ => (t.x, t.y),
    };
    let am = m.abs();
    let n = BINS_PER_FACE as f32;
    let cell = |x: f32| (((x / am + 1.0) * 0.5 * n) as usize).min(BINS_PER_FACE - 1);
    let face = 2 * axis + usize::from(m < 0.0);
    (face * BINS_PER_FACE + cell(u)) * BINS_PER_FACE + cell(v)
}

/// The unit direction of cube face `face` (`2·axis + [negative]`) at face coordinates
/// `(u, v)` ∈ [−1, 1]² (the same coordinates as [`dir_bin`]).
fn face_point(face: usize, u: f64, v: f64) -> DVec3 {
    let s = if face.is_multiple_of(2) { 1.0 } else { -1.0 };
    match face / 2 {
        0 => DVec3::new(s, u, v),
        1 => DVec3::new(v, s, u),
        _ => DVec3::new(u, v, s),
    }
    .normalize()
}

/// Centre direction and angular radius (radians) of every non-zero bin.
fn bin_geometry() -> Vec<(DVec3, f64)> {
    let n = BINS_PER_FACE;
    let coord = |k: usize| 2.0 * k as f64 / n as f64 - 1.0;
    let mut out = Vec::with_capacity(BINS - 1);
    for face in 0..6 {
        for i in 0..n {
            for j in 0..n {
                let (u0, u1) = (coord(i), coord(i + 1));
                let (v0, v1) = (coord(j), coord(j + 1));
                let centre = face_point(face, 0.5 * (u0 + u1), 0.5 * (v0 + v1));
                let radius = [(u0, v0), (u0, v1), (u1, v0), (u1, v1)]
                    .iter()
                    .map(|&(u, v)| centre.dot(face_point(face, u, v)).clamp(-1.0, 1.0).acos())
                    .fold(0.0, f64::max);
                out.push((centre, radius));
            }
        }
    }
    out
}

/// Words of a bit set over the non-zero direction bins.
const MASK_WORDS: usize = (BINS - 1).div_ceil(64);
/// A bit set over the non-zero direction bins.
type BinMask = [u64; MASK_WORDS];

/// One occupied cell: its slice of the sorted points, and its direction index (dense cells
/// only).
#[derive(Clone, Copy)]
struct Cell {
    start: u32,
    end: u32,
    /// Index into [`MatchGrid::dense`], or `u32::MAX` for a cell scanned whole.
    dense: u32,
}

/// The direction index of a dense cell: which non-zero bins hold points, and where the k-th
/// non-empty bin's slice starts (`offsets[at + k]`; `offsets[at + count]` ends the last one,
/// before the cell's zero-tangent points).
#[derive(Clone, Copy)]
struct DenseCell {
    mask: BinMask,
    at: u32,
}

/// The target points of one `(r, θ)` threshold, bucketed by cell and direction bin.
pub(crate) struct MatchGrid {
    inv_cell: f32,
    r2: f32,
    min_cos: f32,
    /// Positions / tangents sorted by (cell, bin).
    pos: Vec<Vec3>,
    tan: Vec<Vec3>,
    cells: std::collections::HashMap<[i32; 3], Cell, foldhash::fast::FixedState>,
    dense: Vec<DenseCell>,
    /// Absolute starts of the non-empty bins of the dense cells (see [`DenseCell`]).
    offsets: Vec<u32>,
    /// Candidate bins per non-zero query bin (never the zero bin: a zero tangent fails
    /// `|t_p · t| ≥ cos θ > 0`).
    candidates: Vec<BinMask>,
    /// Whether every bin must be visited (`cos θ ≤ 0`).
    all_bins: bool,
}

/// The 26 neighbour offsets, nearest first (faces, edges, corners).
const NEIGHBOURS: [[i32; 3]; 26] = {
    let mut out = [[0i32; 3]; 26];
    let mut n = 0;
    let mut order = 1;
    while order <= 3 {
        let mut dz = -1;
        while dz <= 1 {
            let mut dy = -1;
            while dy <= 1 {
                let mut dx = -1;
                while dx <= 1 {
                    if dx * dx + dy * dy + dz * dz == order {
                        out[n] = [dx, dy, dz];
                        n += 1;
                    }
                    dx += 1;
                }
                dy += 1;
            }
            dz += 1;
        }
        order += 1;
    }
    out
};

impl MatchGrid {
    /// Buckets `positions` / unit-or-zero `tangents` for queries at radius `radius` and
    /// `|t_p · t| ≥ min_cos`. Query tangents must be unit or zero too (the direction pruning
    /// assumes `|t| ≈ 1`; [`crate::OrientedPoints`] guarantees it).
    pub(crate) fn new(positions: &[Vec3], tangents: &[Vec3], radius: f32, min_cos: f32) -> Self {
        // A hair wider than r: a point within r of a query is within one cell of it on every
        // axis even after the rounding of the cell coordinates.
        let inv_cell = 1.0 / (radius * (1.0 + 1e-4));
        let mut keyed: Vec<([i32; 3], u16, u32)> = positions
            .par_iter()
            .zip(tangents.par_iter())
            .enumerate()
            .map(|(i, (&p, &t))| (cell_key(p * inv_cell), dir_bin(t) as u16, i as u32))
            .collect();
        keyed.par_sort_unstable();
        let pos = keyed.par_iter().map(|k| positions[k.2 as usize]).collect();
        let tan = keyed.par_iter().map(|k| tangents[k.2 as usize]).collect();
        let mut cells =
            std::collections::HashMap::with_hasher(foldhash::fast::FixedState::default());
        let mut dense = Vec::new();
        let mut offsets = Vec::new();
        let mut a = 0;
        while a < keyed.len() {
            let mut b = a + 1;
            while b < keyed.len() && keyed[b].0 == keyed[a].0 {
                b += 1;
            }
            let index = if b - a >= DENSE_CELL {
                let mut cell = DenseCell {
                    mask: [0; MASK_WORDS],
                    at: offsets.len() as u32,
                };
                let mut k = a;
                while k < b && usize::from(keyed[k].1) != ZERO_BIN {
                    let bin = usize::from(keyed[k].1);
                    cell.mask[bin / 64] |= 1 << (bin % 64);
                    offsets.push(k as u32);
                    while k < b && usize::from(keyed[k].1) == bin {
                        k += 1;
                    }
                }
                offsets.push(k as u32);
                dense.push(cell);
                (dense.len() - 1) as u32
            } else {
                u32::MAX
            };
            cells.insert(
                keyed[a].0,
                Cell {
                    start: a as u32,
                    end: b as u32,
                    dense: index,
                },
            );
            a = b;
        }

        let all_bins = min_cos <= 0.0;
        // θ': the largest true angle of a pair passing the f32 test (module docs).
        let theta = (f64::from(min_cos) - 1e-5).clamp(-1.0, 1.0).acos();
        let geometry = bin_geometry();
        let visit_cos = |angle: f64| {
            if angle >= std::f64::consts::FRAC_PI_2 {
                -1.0
            } else {
                angle.cos()
            }
        };
        let candidates = (0..BINS)
            .map(|q| {
                let mut mask = [0; MASK_WORDS];
                if all_bins || q == ZERO_BIN {
                    // Unused: such queries scan whole cells.
                    return mask;
                }
                let (cq, rq) = geometry[q];
                for (b, &(cb, rb)) in geometry.iter().enumerate() {
                    if cb.dot(cq).abs() >= visit_cos(rb + rq + theta + 1e-4) {
                        mask[b / 64] |= 1 << (b % 64);
                    }
                }
                mask
            })
            .collect();
        MatchGrid {
            inv_cell,
            r2: radius * radius,
            min_cos,
            pos,
            tan,
            cells,
            dense,
            offsets,
            candidates,
            all_bins,
        }
    }

    /// Whether the points `lo..hi` of the sorted arrays hold a match of `(q, t)`.
    #[inline]
    fn scan(&self, lo: u32, hi: u32, q: Vec3, t: Vec3) -> bool {
        let (lo, hi) = (lo as usize, hi as usize);
        self.pos[lo..hi]
            .iter()
            .zip(&self.tan[lo..hi])
            .any(|(p, d)| p.distance_squared(q) <= self.r2 && d.dot(t).abs() >= self.min_cos)
    }

    /// Whether some target point lies within `r` of `q` (inclusive) with `|t_p · t| ≥ cos θ`.
    pub(crate) fn has_match(&self, q: Vec3, t: Vec3) -> bool {
        let s = q * self.inv_cell;
        let c = cell_key(s);
        let frac = s - s.floor();
        // Squared distance (cell units) beyond which a neighbour cannot hold a point within r.
        let reach = 1.0 + 1e-3 + 1e-6 * s.abs().max_element();
        let reach2 = reach * reach;
        let bin_q = dir_bin(t);
        let whole = self.all_bins || bin_q == ZERO_BIN;
        let visit_cell = |key: [i32; 3]| -> bool {
            let Some(cell) = self.cells.get(&key) else {
                return false;
            };
            if cell.dense == u32::MAX || whole {
                return self.scan(cell.start, cell.end, q, t);
            }
            let dense = &self.dense[cell.dense as usize];
            let want = &self.candidates[bin_q];
            let mut rank = dense.at as usize;
            for (&have, &want) in dense.mask.iter().zip(want.iter()) {
                let mut hit = have & want;
                while hit != 0 {
                    let bit = hit.trailing_zeros();
                    hit &= hit - 1;
                    // Rank of this bin among the cell's non-empty bins.
                    let k = rank + (have & ((1u64 << bit) - 1)).count_ones() as usize;
                    if self.scan(self.offsets[k], self.offsets[k + 1], q, t) {
                        return true;
                    }
                }
                rank += have.count_ones() as usize;
            }
            false
        };
        if visit_cell(c) {
            return true;
        }
        for d in NEIGHBOURS {
            let mut gap2 = 0.0;
            for k in 0..3 {
                let g = match d[k] {
                    -1 => frac[k],
                    1 => 1.0 - frac[k],
                    _ => 0.0,
                };
                gap2 += g * g;
            }
            if gap2 > reach2 {
                continue;
            }
            if visit_cell([c[0] + d[0], c[1] + d[1], c[2] + d[2]]) {
                return true;
            }
        }
        false
    }
}

/// The cell of a point given in cell units.
#[inline]
fn cell_key(s: Vec3) -> [i32; 3] {
    let c = s.floor();
    [c.x as i32, c.y as i32, c.z as i32]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bins_cover_the_sphere_and_contain_their_directions() {
        let geometry = bin_geometry();
        assert_eq!(geometry.len(), BINS - 1);
        let mut seen = vec![0usize; BINS];
        let mut k = 0u64;
        for i in 0..200 {
            for j in 0..100 {
                let z = -1.0 + 2.0 * (i as f64 + 0.5) / 200.0;
                let phi = std::f64::consts::TAU * (j as f64 + 0.37) / 100.0;
                let r = (1.0 - z * z).sqrt();
                let d = DVec3::new(r * phi.cos(), r * phi.sin(), z);
                let b = dir_bin(d.as_vec3());
                assert!(b < ZERO_BIN);
                seen[b] += 1;
                let (c, rho) = geometry[b];
                let angle = c
                    .dot(d.as_vec3().as_dvec3().normalize())
                    .clamp(-1.0, 1.0)
                    .acos();
                assert!(angle <= rho + 1e-6, "bin {b}: {angle} > {rho}");
                k += 1;
            }
        }
        assert_eq!(k, 20_000);
        assert!(seen[..ZERO_BIN].iter().all(|&n| n > 0), "every bin is hit");
        let max_rho = geometry.iter().map(|g| g.1).fold(0.0, f64::max);
        assert!(max_rho.to_degrees() < 10.5, "{}", max_rho.to_degrees());
        assert_eq!(dir_bin(Vec3::ZERO), ZERO_BIN);
        assert_eq!(dir_bin(Vec3::NAN), ZERO_BIN);
        // Scale-invariant, and opposite directions on opposite faces.
        assert_eq!(
            dir_bin(Vec3::new(0.3, 0.2, 0.1)),
            dir_bin(Vec3::new(3.0, 2.0, 1.0))
        );
        assert_ne!(dir_bin(Vec3::X), dir_bin(-Vec3::X));
    }

    #[test]
    fn neighbours_are_the_26_offsets_nearest_first() {
        let mut seen = std::collections::HashSet::new();
        let mut last = 0;
        for d in NEIGHBOURS {
            let n = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
            assert!((1..=3).contains(&n) && n >= last);
            last = n;
            assert!(seen.insert(d));
        }
        assert_eq!(seen.len(), 26);
    }

    /// The worst case of the direction pruning: a target tangent `d` at a corner of bin `b`
    /// and a query tangent `t` rotated away from `b`'s centre by just under θ, so
    /// `∠(c_b, t) = ∠(c_b, d) + θ` is at the edge of the visit test (for the farthest corner,
    /// exactly `ρ_b + θ`). Every bin, every corner, four angles; each case sits in its own
    /// dense cell padded with 100 points whose tangent ⊥ `d` never matches.
    #[test]
    fn tangents_at_bin_corners_rotated_by_theta_still_match() {
        let geometry = bin_geometry();
        let n = BINS_PER_FACE;
        let coord = |k: usize| 2.0 * k as f64 / n as f64 - 1.0;
        for deg in [1.0f32, 5.0, 20.0, 40.0] {
            let r = 0.002f32;
            let theta = deg.to_radians();
            let min_cos = theta.cos();
            let (mut gp, mut gt, mut queries) = (Vec::new(), Vec::new(), Vec::new());
            for face in 0..6 {
                for i in 0..n {
                    for j in 0..n {
                        let (centre, _) = geometry[(face * n + i) * n + j];
                        for (u, v) in [(i, j), (i, j + 1), (i + 1, j), (i + 1, j + 1)] {
                            let d = face_point(face, coord(u), coord(v));
                            let axis = centre.cross(d).normalize();
                            let t = (glam::DQuat::from_axis_angle(axis, f64::from(theta) - 1e-5)
                                * d)
                                .as_vec3();
                            let d = d.as_vec3();
                            assert!(d.dot(t).abs() >= min_cos, "the pair passes the f32 test");
                            // Its own cell, 10 r from the previous case.
                            let q = Vec3::new(
                                10.0 * r * queries.len() as f32 + 0.5 * r,
                                0.5 * r,
                                0.5 * r,
                            );
                            gp.push(q);
                            gt.push(d);
                            let pad = d.any_orthonormal_vector();
                            for _ in 0..100 {
                                gp.push(q);
                                gt.push(pad);
                            }
                            queries.push((q, t));
                        }
                    }
                }
            }
            let grid = MatchGrid::new(&gp, &gt, r, min_cos);
            assert!(
                grid.cells.values().all(|c| c.dense != u32::MAX),
                "every cell is dense"
            );
            let missed = queries
                .iter()
                .filter(|(q, t)| !grid.has_match(*q, *t))
                .count();
            assert_eq!(missed, 0, "{deg}°: {missed} of {} missed", queries.len());
            // Just past θ the same pairs fail (the cases sit at the threshold).
            let past = queries
                .iter()
                .filter(|(q, t)| {
                    let d = gt[gp.iter().position(|p| p == q).expect("own point")];
                    let axis = d.cross(*t).normalize();
                    let t2 = glam::Quat::from_axis_angle(axis, 2e-3) * *t;
                    grid.has_match(*q, t2)
                })
                .count();
            assert_eq!(past, 0, "{deg}°");
        }
    }
}
