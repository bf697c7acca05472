//! Barrier surfaces behind parting lines and the fast "does segment `p–q` cross a barrier" query.
//!
//! Each parting gives a quad strip between its outer curve (on the hair surface, prolonged
//! outward by [`crate::SemanticsOptions::barrier_extension`]) and its scalp curve; each quad is
//! split into two triangles. Hair must not flow through it: the graph builder cuts every edge
//! that crosses it. [`BarrierSet`] bins the triangles in a uniform grid (at most
//! [`MAX_GRID_DIM`] cells per axis, cell ≈ the median triangle size), so a query costs an AABB
//! rejection for edges far from every parting and a few segment–triangle tests near one.

use glam::Vec3;

/// Most cells along one axis of the barrier grid.
pub const MAX_GRID_DIM: usize = 128;

/// Triangles of a quad strip between `top[i]` and `bottom[i]` (`(top[i], top[i+1],
/// bottom[i+1])` and `(top[i], bottom[i+1], bottom[i])`); the shorter length is used.
pub fn strip_triangles(top: &[Vec3], bottom: &[Vec3]) -> Vec<[Vec3; 3]> {
    let n = top.len().min(bottom.len());
    let mut out = Vec::with_capacity(2 * n.saturating_sub(1));
    for i in 1..n {
        out.push([top[i - 1], top[i], bottom[i]]);
        out.push([top[i - 1], bottom[i], bottom[i - 1]]);
    }
    out
}

/// True when the closed segment `p–q` meets triangle `tri` (Möller–Trumbore with the ray
/// parameter restricted to `[0, 1]`). Segments lying in the triangle's plane do not count.
pub fn segment_intersects_triangle(p: Vec3, q: Vec3, tri: &[Vec3; 3]) -> bool {
    let d = q - p;
    let e1 = tri[1] - tri[0];
    let e2 = tri[2] - tri[0];
    let h = d.cross(e2);
    let det = e1.dot(h);
    let scale = e1.length_squared().max(e2.length_squared()) * d.length();
    if det.abs() <= 1e-9 * scale || scale == 0.0 {
        return false;
    }
    let inv = 1.0 / det;
    let s = p - tri[0];
    let u = inv * s.dot(h);
    if !(0.0..=1.0).contains(&u) {
        return false;
    }
    let qv = s.cross(e1);
    let v = inv * d.dot(qv);
    if v < 0.0 || u + v > 1.0 {
        return false;
    }
    let t = inv * e2.dot(qv);
    (0.0..=1.0).contains(&t)
}

/// The point of triangle `tri` closest to `p` (Ericson, *Real-Time Collision Detection* §5.1.5).
pub fn closest_point_on_triangle(p: Vec3, tri: &[Vec3; 3]) -> Vec3 {
    let [a, b, c] = *tri;
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(ap);
    let d2 = ac.dot(ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = p - b;
    let d3 = ab.dot(bp);
    let d4 = ac.dot(bp);
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return a + ab * v;
    }
    let cp = p - c;
    let d5 = ab.dot(cp);
    let d6 = ac.dot(cp);
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return a + ac * w;
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return b + (c - b) * w;
    }
    let denom = 1.0 / (va + vb + vc);
    let v = vb * denom;
    let w = vc * denom;
    a + ab * v + ac * w
}

/// Barrier triangles with a uniform acceleration grid. `Sync`; build once, query millions of
/// times.
#[derive(Clone, Debug, Default)]
pub struct BarrierSet {
    triangles: Vec<[Vec3; 3]>,
    min: Vec3,
    max: Vec3,
    cell: f32,
    dims: [usize; 3],
    /// CSR: triangles of cell `c` are `items[starts[c]..starts[c + 1]]`.
    starts: Vec<u32>,
    items: Vec<u32>,
}

impl BarrierSet {
    /// An empty set: nothing is ever crossed.
    pub fn empty() -> BarrierSet {
        BarrierSet::default()
    }

    /// Builds the set from triangles (non-finite ones are skipped).
    ///
    /// # Units
    /// Metres.
    pub fn new(triangles: Vec<[Vec3; 3]>) -> BarrierSet {
        let triangles: Vec<[Vec3; 3]> = triangles
            .into_iter()
            .filter(|t| t.iter().all(|v| v.is_finite()))
            .collect();
        if triangles.is_empty() {
            return BarrierSet::default();
        }
        let mut min = Vec3::splat(f32::INFINITY);
        let mut max = Vec3::splat(f32::NEG_INFINITY);
        let mut sizes: Vec<f32> = Vec::with_capacity(triangles.len());
        for t in &triangles {
            let (lo, hi) = tri_aabb(t);
            min = min.min(lo);
            max = max.max(hi);
            sizes.push((hi - lo).max_element());
        }
        sizes.sort_unstable_by(f32::total_cmp);
        let ext = (max - min).max(Vec3::splat(1e-6));
        let pad = ext.max_element() * 1e-4;
        min -= Vec3::splat(pad);
        max += Vec3::splat(pad);
        let ext = max - min;
        let median = sizes[sizes.len() / 2].max(1e-6);
        let cell = median.max(ext.max_element() / MAX_GRID_DIM as f32);
        let dims = [0, 1, 2].map(|k| ((ext[k] / cell).ceil() as usize).clamp(1, MAX_GRID_DIM));
        let n_cells = dims[0] * dims[1] * dims[2];
        let mut set = BarrierSet {
            triangles,
            min,
            max,
            cell,
            dims,
            starts: vec![0; n_cells + 1],
            items: Vec::new(),
        };
        // Counting sort of (cell, triangle) pairs.
        let mut pairs: Vec<(u32, u32)> = Vec::new();
        for (ti, t) in set.triangles.iter().enumerate() {
            let (lo, hi) = tri_aabb(t);
            let (a, b) = (set.cell_of(lo), set.cell_of(hi));
            for z in a[2]..=b[2] {
                for y in a[1]..=b[1] {
                    for x in a[0]..=b[0] {
                        pairs.push((set.flat([x, y, z]) as u32, ti as u32));
                    }
                }
            }
        }
        for &(c, _) in &pairs {
            set.starts[c as usize + 1] += 1;
        }
        for c in 0..n_cells {
            set.starts[c + 1] += set.starts[c];
        }
        let mut fill = set.starts.clone();
        set.items = vec![0; pairs.len()];
        for (c, t) in pairs {
            set.items[fill[c as usize] as usize] = t;
            fill[c as usize] += 1;
        }
        set
    }

    /// The barrier triangles.
    pub fn triangles(&self) -> &[[Vec3; 3]] {
        &self.triangles
    }

    /// True when there are no barriers.
    pub fn is_empty(&self) -> bool {
        self.triangles.is_empty()
    }

    fn cell_of(&self, p: Vec3) -> [usize; 3] {
        let r = (p - self.min) / self.cell;
        [0, 1, 2].map(|k| (r[k].max(0.0) as usize).min(self.dims[k] - 1))
    }

    fn flat(&self, c: [usize; 3]) -> usize {
        (c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0]
    }

    fn for_cells_in(&self, lo: Vec3, hi: Vec3, mut f: impl FnMut(u32) -> bool) -> bool {
        let (a, b) = (self.cell_of(lo), self.cell_of(hi));
        for z in a[2]..=b[2] {
            for y in a[1]..=b[1] {
                for x in a[0]..=b[0] {
                    let c = self.flat([x, y, z]);
                    let (s, e) = (self.starts[c] as usize, self.starts[c + 1] as usize);
                    for &t in &self.items[s..e] {
                        if f(t) {
                            return true;
                        }
                    }
                }
            }
        }
        false
    }

    /// True when segment `p–q` crosses any barrier triangle (see
    /// [`segment_intersects_triangle`]). Cost: O(1) for segments away from the barriers; near
    /// them, the triangles of the grid cells the segment's box overlaps.
    ///
    /// # Units
    /// Metres.
    pub fn crosses(&self, p: Vec3, q: Vec3) -> bool {
        if self.triangles.is_empty() {
            return false;
        }
        let lo = p.min(q);
        let hi = p.max(q);
        if lo.cmpgt(self.max).any()
            || hi.cmplt(self.min).any()
            || !(lo.is_finite() && hi.is_finite())
        {
            return false;
        }
        self.for_cells_in(lo, hi, |t| {
            segment_intersects_triangle(p, q, &self.triangles[t as usize])
        })
    }

    /// Brute-force version of [`Self::crosses`] (tests every triangle), for checking.
    pub fn crosses_brute_force(&self, p: Vec3, q: Vec3) -> bool {
        self.triangles
            .iter()
            .any(|t| segment_intersects_triangle(p, q, t))
    }

    /// The distance from `p` to the nearest barrier triangle if it is at most `max_distance`.
    ///
    /// # Units
    /// Metres.
    pub fn distance_within(&self, p: Vec3, max_distance: f32) -> Option<f32> {
        if self.triangles.is_empty() || !p.is_finite() {
            return None;
        }
        let r = Vec3::splat(max_distance);
        let (lo, hi) = (p - r, p + r);
        if lo.cmpgt(self.max).any() || hi.cmplt(self.min).any() {
            return None;
        }
        let mut best = max_distance * max_distance;
        let mut found = false;
        self.for_cells_in(lo, hi, |t| {
            let c = closest_point_on_triangle(p, &self.triangles[t as usize]);
            let d2 = c.distance_squared(p);
            if d2 <= best {
                best = d2;
                found = true;
            }
            false
        });
        found.then(|| best.sqrt())
    }
}

fn tri_aabb(t: &[Vec3; 3]) -> (Vec3, Vec3) {
    (t[0].min(t[1]).min(t[2]), t[0].max(t[1]).max(t[2]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn wall() -> BarrierSet {
        // A curved wall: x in [-0.1, 0.1], z = 0.02 sin(20 x), y from 0 to 0.05.
        let top: Vec<Vec3> = (0..41)
            .map(|i| {
                let x = -0.1 + 0.005 * i as f32;
                Vec3::new(x, 0.05, 0.02 * (20.0 * x).sin())
            })
            .collect();
        let bottom: Vec<Vec3> = top.iter().map(|p| Vec3::new(p.x, 0.0, p.z)).collect();
        BarrierSet::new(strip_triangles(&top, &bottom))
    }

    #[test]
    fn known_crossings() {
        let b = wall();
        assert_eq!(b.triangles().len(), 80);
        assert!(b.crosses(Vec3::new(0.0, 0.02, -0.01), Vec3::new(0.0, 0.02, 0.01)));
        assert!(!b.crosses(Vec3::new(0.0, 0.06, -0.01), Vec3::new(0.0, 0.06, 0.01)));
        assert!(!b.crosses(Vec3::new(0.0, 0.02, 0.001), Vec3::new(0.0, 0.02, 0.01)));
        assert!(!b.crosses(Vec3::new(0.2, 0.02, -0.01), Vec3::new(0.2, 0.02, 0.01)));
        assert!(!BarrierSet::empty().crosses(Vec3::ZERO, Vec3::ONE));
        let d = b
            .distance_within(Vec3::new(0.0, 0.02, 0.003), 0.01)
            .unwrap();
        // Wall slope 0.4 at x = 0: perpendicular distance 0.003·cos(atan 0.4) ≈ 0.00279.
        assert!((d - 0.002785).abs() < 5e-5, "{d}");
        assert!(b.distance_within(Vec3::new(0.0, 0.2, 0.0), 0.01).is_none());
    }

    #[test]
    fn closest_point_regions() {
        let t = [Vec3::ZERO, Vec3::X, Vec3::Y];
        assert!(
            (closest_point_on_triangle(Vec3::new(0.2, 0.2, 1.0), &t) - Vec3::new(0.2, 0.2, 0.0))
                .length()
                < 1e-6
        );
        assert_eq!(
            closest_point_on_triangle(Vec3::new(-1.0, -1.0, 0.0), &t),
            Vec3::ZERO
        );
        assert_eq!(
            closest_point_on_triangle(Vec3::new(0.5, -1.0, 0.0), &t),
            Vec3::new(0.5, 0.0, 0.0)
        );
        let c = closest_point_on_triangle(Vec3::new(1.0, 1.0, 0.0), &t);
        assert!((c - Vec3::new(0.5, 0.5, 0.0)).length() < 1e-6);
    }

    proptest! {
        #[test]
        fn grid_query_matches_brute_force(
            seg in prop::collection::vec(-0.15f32..0.15, 6),
            scale in 0.01f32..0.3,
        ) {
            let b = wall();
            let p = Vec3::new(seg[0], seg[1] + 0.025, seg[2]);
            let q = p + Vec3::new(seg[3], seg[4], seg[5]) * scale;
            prop_assert_eq!(b.crosses(p, q), b.crosses_brute_force(p, q));
            let db = b.triangles().iter().map(|t| closest_point_on_triangle(p, t).distance(p)).fold(f32::INFINITY, f32::min);
            match b.distance_within(p, 0.02) {
                Some(d) => prop_assert!((d - db).abs() < 1e-6),
                None => prop_assert!(db > 0.02 - 1e-6),
            }
        }
    }
}
