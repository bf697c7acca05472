//! Parting polylines: fitting ordered curves to projected parting points, and merging pieces.
//!
//! **Fitting** ([`fit_polylines`]): points are thinned on a voxel grid
//! ([`SemanticsOptions::downsample_spacing`]), linked into components (points closer than
//! [`SemanticsOptions::link_distance`]), and each component is ordered by a graph path: on the
//! link graph, Dijkstra from any point finds one end `a` (the farthest point), Dijkstra from `a`
//! gives every point its geodesic parameter `t`. Points are averaged in bins of `t` of width
//! [`SemanticsOptions::resample_spacing`], smoothed (Laplacian, ends fixed) and components
//! shorter than [`SemanticsOptions::min_parting_length`] are dropped.
//!
//! **Merging** ([`merge_partings`], paper §"Semantic Partition"): two partings merge when the
//! distance between an end of one and an end of the other is below the merge distance (paper:
//! ½ median scalp edge length) and the travel directions at the joint differ by less than
//! [`SemanticsOptions::merge_max_angle_deg`] (paper: 15°). Greedy, closest pair first, until no
//! pair qualifies.

use std::cmp::Ordering;
use std::collections::{BinaryHeap, HashMap};

use glam::Vec3;
use serde::{Deserialize, Serialize};

use crate::options::SemanticsOptions;

/// Where a parting came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PartingSource {
    /// Red overlays of the views.
    Overlay,
    /// A `centre | left | right` hint built from the scalp's geometry.
    Hint,
    /// A user polyline in world coordinates.
    Polyline,
}

/// One parting line: the curve on the scalp and the matching curve on the outer hair surface.
///
/// `scalp[i]` and `outer[i]` correspond (same length, ≥ 2 points); the barrier strip spans them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Parting {
    /// Polyline on the scalp, ordered.
    ///
    /// # Units
    /// Metres.
    pub scalp: Vec<Vec3>,
    /// Polyline on the outer hair surface above `scalp`.
    ///
    /// # Units
    /// Metres.
    pub outer: Vec<Vec3>,
    /// Origin of the parting.
    pub source: PartingSource,
}

impl Parting {
    /// Length of the scalp polyline.
    ///
    /// # Units
    /// Metres.
    pub fn length(&self) -> f32 {
        polyline_length(&self.scalp)
    }

    fn reversed(mut self) -> Parting {
        self.scalp.reverse();
        self.outer.reverse();
        self
    }
}

/// Sum of segment lengths.
///
/// # Units
/// Metres (as the points).
pub fn polyline_length(p: &[Vec3]) -> f32 {
    p.windows(2).map(|w| w[0].distance(w[1])).sum()
}

fn cell_key(p: Vec3, size: f32) -> (i32, i32, i32) {
    let c = (p / size).floor();
    (c.x as i32, c.y as i32, c.z as i32)
}

/// Voxel-grid thinning: the centroid of the points in each cell of size `spacing`, in a
/// deterministic (cell key) order.
pub fn voxel_downsample(points: &[Vec3], spacing: f32) -> Vec<Vec3> {
    let mut cells: HashMap<(i32, i32, i32), (Vec3, u32)> = HashMap::new();
    for &p in points.iter().filter(|p| p.is_finite()) {
        let e = cells.entry(cell_key(p, spacing)).or_insert((Vec3::ZERO, 0));
        e.0 += p;
        e.1 += 1;
    }
    let mut v: Vec<_> = cells.into_iter().collect();
    v.sort_unstable_by_key(|(k, _)| *k);
    v.into_iter().map(|(_, (s, n))| s / n as f32).collect()
}

/// Neighbour lists of points within `radius` (grid hashing).
fn radius_graph(points: &[Vec3], radius: f32) -> Vec<Vec<(u32, f32)>> {
    let mut grid: HashMap<(i32, i32, i32), Vec<u32>> = HashMap::new();
    for (i, &p) in points.iter().enumerate() {
        grid.entry(cell_key(p, radius)).or_default().push(i as u32);
    }
    let r2 = radius * radius;
    points
        .iter()
        .enumerate()
        .map(|(i, &p)| {
            let (x, y, z) = cell_key(p, radius);
            let mut out = Vec::new();
            for dz in -1..=1 {
                for dy in -1..=1 {
                    for dx in -1..=1 {
                        if let Some(c) = grid.get(&(x + dx, y + dy, z + dz)) {
                            for &j in c {
                                let d2 = points[j as usize].distance_squared(p);
                                if j as usize != i && d2 <= r2 {
                                    out.push((j, d2.sqrt()));
                                }
                            }
                        }
                    }
                }
            }
            out
        })
        .collect()
}

#[derive(PartialEq)]
struct Item(f32, u32);
impl Eq for Item {}
impl PartialOrd for Item {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Item {
    fn cmp(&self, o: &Self) -> Ordering {
        o.0.total_cmp(&self.0).then(o.1.cmp(&self.1))
    }
}

/// Dijkstra over `graph` from `src`, restricted to the reachable set; `f32::INFINITY` elsewhere.
fn dijkstra(graph: &[Vec<(u32, f32)>], src: u32) -> Vec<f32> {
    let mut dist = vec![f32::INFINITY; graph.len()];
    let mut heap = BinaryHeap::new();
    dist[src as usize] = 0.0;
    heap.push(Item(0.0, src));
    while let Some(Item(d, u)) = heap.pop() {
        if d > dist[u as usize] {
            continue;
        }
        for &(v, w) in &graph[u as usize] {
            let nd = d + w;
            if nd < dist[v as usize] {
                dist[v as usize] = nd;
                heap.push(Item(nd, v));
            }
        }
    }
    dist
}

/// Laplacian smoothing with fixed ends: `pᵢ ← ½pᵢ + ¼(pᵢ₋₁ + pᵢ₊₁)`, `iterations` times.
pub fn smooth_polyline(points: &mut [Vec3], iterations: u32) {
    for _ in 0..iterations {
        if points.len() < 3 {
            return;
        }
        let prev = points.to_vec();
        for i in 1..points.len() - 1 {
            points[i] = prev[i] * 0.5 + (prev[i - 1] + prev[i + 1]) * 0.25;
        }
    }
}

/// Fits ordered, resampled, smoothed polylines to unordered parting points (see the module
/// docs). Each returned polyline has ≥ 2 points and length ≥ `min_parting_length`; the second
/// value counts components dropped as too short.
///
/// # Units
/// Metres.
pub fn fit_polylines(points: &[Vec3], opts: &SemanticsOptions) -> (Vec<Vec<Vec3>>, usize) {
    let pts = voxel_downsample(points, opts.downsample_spacing);
    let graph = radius_graph(&pts, opts.link_distance);
    let mut comp = vec![u32::MAX; pts.len()];
    let mut out = Vec::new();
    let mut dropped = 0;
    for s in 0..pts.len() {
        if comp[s] != u32::MAX {
            continue;
        }
        let d0 = dijkstra(&graph, s as u32);
        let members: Vec<usize> = (0..pts.len()).filter(|&i| d0[i].is_finite()).collect();
        for &m in &members {
            comp[m] = s as u32;
        }
        let a = *members
            .iter()
            .max_by(|&&i, &&j| d0[i].total_cmp(&d0[j]).then(j.cmp(&i)))
            .expect("component contains s");
        // Parameter along the curve: the projection on the principal axis for nearly straight
        // components (robust to duplicated parallel strokes from several views, which make
        // geodesic paths zigzag), the graph-geodesic distance from one end for curved ones.
        let t = principal_parameter(&pts, &members).unwrap_or_else(|| dijkstra(&graph, a as u32));
        let bins = members
            .iter()
            .map(|&i| (t[i] / opts.resample_spacing) as usize)
            .max()
            .unwrap_or(0)
            + 1;
        let mut acc = vec![(Vec3::ZERO, 0u32); bins];
        for &i in &members {
            let b = (t[i] / opts.resample_spacing) as usize;
            acc[b].0 += pts[i];
            acc[b].1 += 1;
        }
        let mut line: Vec<Vec3> = acc
            .into_iter()
            .filter(|(_, n)| *n > 0)
            .map(|(s, n)| s / n as f32)
            .collect();
        smooth_polyline(&mut line, opts.smoothing_iterations);
        if line.len() >= 2 && polyline_length(&line) >= opts.min_parting_length {
            out.push(line);
        } else {
            dropped += 1;
        }
    }
    (out, dropped)
}

/// Largest `λ₂/λ₁` of a component's covariance for which the principal-axis ordering is used.
pub const STRAIGHT_EIGEN_RATIO: f64 = 0.05;

/// Per-point parameter `(p − c)·e₁ − min` for the component `members` when it is nearly
/// straight (`λ₂/λ₁ <` [`STRAIGHT_EIGEN_RATIO`]), `None` otherwise. Non-members get `∞`.
fn principal_parameter(pts: &[Vec3], members: &[usize]) -> Option<Vec<f32>> {
    let n = members.len() as f64;
    let c = members
        .iter()
        .map(|&i| pts[i].as_dvec3())
        .sum::<glam::DVec3>()
        / n;
    let mut m = [0f64; 6];
    for &i in members {
        let d = pts[i].as_dvec3() - c;
        m[0] += d.x * d.x;
        m[1] += d.y * d.y;
        m[2] += d.z * d.z;
        m[3] += d.x * d.y;
        m[4] += d.x * d.z;
        m[5] += d.y * d.z;
    }
    let (vals, vecs) = hair_mesh::Sym3(m.map(|v| (v / n) as f32)).eigen();
    if !(vals[0] > 0.0 && vals[1] / vals[0] < STRAIGHT_EIGEN_RATIO) {
        return None;
    }
    let e = vecs[0];
    let c = c.as_vec3();
    let mut t = vec![f32::INFINITY; pts.len()];
    let mut lo = f32::INFINITY;
    for &i in members {
        t[i] = (pts[i] - c).dot(e);
        lo = lo.min(t[i]);
    }
    for &i in members {
        t[i] -= lo;
    }
    Some(t)
}

fn end_tangent(p: &[Vec3]) -> Vec3 {
    let n = p.len();
    (p[n - 1] - p[n - 2]).normalize_or_zero()
}

fn start_tangent(p: &[Vec3]) -> Vec3 {
    (p[1] - p[0]).normalize_or_zero()
}

/// Merges partings pairwise (see the module docs); returns the merged list and the number of
/// merges done.
///
/// # Units
/// `max_angle_deg` in degrees, `max_distance` in metres.
pub fn merge_partings(
    mut partings: Vec<Parting>,
    max_angle_deg: f32,
    max_distance: f32,
) -> (Vec<Parting>, usize) {
    partings.retain(|p| p.scalp.len() >= 2 && p.scalp.len() == p.outer.len());
    let cos_max = max_angle_deg.to_radians().cos();
    let mut merges = 0;
    loop {
        // (distance, i, j, reverse_i, reverse_j): join (i maybe reversed).end → (j maybe reversed).start.
        let mut best: Option<(f32, usize, usize, bool, bool)> = None;
        for i in 0..partings.len() {
            // i < j with all four orientations covers every joint (reversing both is the
            // joint j.end → i.start).
            for j in i + 1..partings.len() {
                for (ri, rj) in [(false, false), (false, true), (true, false), (true, true)] {
                    let a = &partings[i].scalp;
                    let b = &partings[j].scalp;
                    let (a_end, a_t) = if ri {
                        (a[0], -start_tangent(a))
                    } else {
                        (a[a.len() - 1], end_tangent(a))
                    };
                    let (b_start, b_t) = if rj {
                        (b[b.len() - 1], -end_tangent(b))
                    } else {
                        (b[0], start_tangent(b))
                    };
                    let d = a_end.distance(b_start);
                    if d <= max_distance
                        && a_t.dot(b_t) >= cos_max
                        && best.is_none_or(|(bd, ..)| d < bd)
                    {
                        best = Some((d, i, j, ri, rj));
                    }
                }
            }
        }
        let Some((_, i, j, ri, rj)) = best else {
            break;
        };
        let mut b = partings.remove(j);
        let mut a = partings.remove(i);
        if ri {
            a = a.reversed();
        }
        if rj {
            b = b.reversed();
        }
        let skip = usize::from(a.scalp[a.scalp.len() - 1].distance(b.scalp[0]) < 1e-7);
        a.scalp.extend_from_slice(&b.scalp[skip..]);
        a.outer.extend_from_slice(&b.outer[skip..]);
        partings.push(a);
        merges += 1;
    }
    (partings, merges)
}

/// Hausdorff distance between two polylines, measured on their vertices against the other's
/// segments (symmetric).
///
/// # Units
/// Metres.
pub fn polyline_hausdorff(a: &[Vec3], b: &[Vec3]) -> f32 {
    fn one_way(a: &[Vec3], b: &[Vec3]) -> f32 {
        a.iter()
            .map(|&p| {
                if b.len() == 1 {
                    return p.distance(b[0]);
                }
                b.windows(2)
                    .map(|w| {
                        let d = w[1] - w[0];
                        let t = ((p - w[0]).dot(d) / d.length_squared().max(1e-20)).clamp(0.0, 1.0);
                        p.distance(w[0] + d * t)
                    })
                    .fold(f32::INFINITY, f32::min)
            })
            .fold(0.0, f32::max)
    }
    if a.is_empty() || b.is_empty() {
        return f32::INFINITY;
    }
    one_way(a, b).max(one_way(b, a))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(from: Vec3, to: Vec3, n: usize) -> Vec<Vec3> {
        (0..n)
            .map(|i| from.lerp(to, i as f32 / (n - 1) as f32))
            .collect()
    }

    fn parting(p: Vec<Vec3>) -> Parting {
        Parting {
            outer: p.iter().map(|v| *v + Vec3::Y * 0.02).collect(),
            scalp: p,
            source: PartingSource::Overlay,
        }
    }

    #[test]
    fn collinear_pieces_merge_perpendicular_do_not() {
        let a = parting(line(Vec3::ZERO, Vec3::new(0.05, 0.0, 0.0), 11));
        // Gap 3 mm, reversed order: must be flipped to join.
        let b = parting(line(
            Vec3::new(0.10, 0.0, 0.0),
            Vec3::new(0.053, 0.0, 0.0),
            11,
        ));
        let (m, n) = merge_partings(vec![a.clone(), b], 15.0, 0.004);
        assert_eq!((m.len(), n), (1, 1));
        assert_eq!(m[0].scalp.len(), 22);
        assert_eq!(m[0].outer.len(), 22);
        assert!((m[0].length() - 0.1).abs() < 1e-5);
        // Monotone in x after the merge (one orientation).
        let xs: Vec<f32> = m[0].scalp.iter().map(|p| p.x).collect();
        assert!(xs.windows(2).all(|w| w[1] > w[0]) || xs.windows(2).all(|w| w[1] < w[0]));
        // Perpendicular piece starting at the end of `a`: no merge.
        let c = parting(line(
            Vec3::new(0.052, 0.0, 0.0),
            Vec3::new(0.052, 0.0, 0.05),
            11,
        ));
        let (m, n) = merge_partings(vec![a.clone(), c], 15.0, 0.004);
        assert_eq!((m.len(), n), (2, 0));
        // 10° bend merges, 20° does not.
        for (deg, expect) in [(10.0f32, 1), (20.0, 2)] {
            let dir = Vec3::new(deg.to_radians().cos(), 0.0, deg.to_radians().sin());
            let s = Vec3::new(0.051, 0.0, 0.0);
            let d = parting(line(s, s + dir * 0.05, 11));
            let (m, _) = merge_partings(vec![a.clone(), d], 15.0, 0.004);
            assert_eq!(m.len(), expect, "{deg}°");
        }
        // Too far apart: no merge.
        let e = parting(line(
            Vec3::new(0.06, 0.0, 0.0),
            Vec3::new(0.1, 0.0, 0.0),
            11,
        ));
        assert_eq!(merge_partings(vec![a, e], 15.0, 0.004).0.len(), 2);
    }

    #[test]
    fn fit_orders_a_noisy_arc() {
        // Unordered, duplicated points on an arc of radius 0.1 (90°), ±0.5 mm jitter.
        let mut pts = Vec::new();
        for k in 0..3000u64 {
            let u = hair_render::procedural::unit_hash(7, k);
            let j = hair_render::procedural::unit_hash(8, k) - 0.5;
            let a = u * std::f32::consts::FRAC_PI_2;
            pts.push(Vec3::new(a.cos(), a.sin(), 0.0) * (0.1 + 0.001 * j));
        }
        // A second, separate short speck cluster (dropped: shorter than 2 cm).
        for k in 0..50u64 {
            pts.push(
                Vec3::new(0.3, 0.3, 0.0)
                    + Vec3::X * 0.005 * hair_render::procedural::unit_hash(9, k),
            );
        }
        let o = SemanticsOptions::default();
        let (lines, dropped) = fit_polylines(&pts, &o);
        assert_eq!((lines.len(), dropped), (1, 1));
        let l = &lines[0];
        let gt: Vec<Vec3> = (0..=90)
            .map(|d| {
                let a = (d as f32).to_radians();
                Vec3::new(a.cos(), a.sin(), 0.0) * 0.1
            })
            .collect();
        let h = polyline_hausdorff(l, &gt);
        assert!(h < 0.005, "hausdorff {h}");
        let len = polyline_length(l);
        assert!((len - 0.157).abs() < 0.01, "length {len}");
    }
}
