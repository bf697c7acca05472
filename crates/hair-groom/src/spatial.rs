//! A small static kd-tree over 3D points for k-nearest-neighbour queries on strand roots.
//!
//! Written here rather than taken from `kiddo` so the crate keeps its only-`glam` dependency
//! promise for DCC tools; roots number in the tens of thousands and queries are few per strand.

use glam::Vec3;

/// Static kd-tree (implicit layout: each range's median is its node).
#[derive(Clone, Debug)]
pub struct KdTree {
    points: Vec<Vec3>,
    idx: Vec<u32>,
    axis: Vec<u8>,
}

impl KdTree {
    /// Builds the tree. Points must be finite (roots of a valid groom are). At most `u32::MAX`
    /// points.
    pub fn new(points: &[Vec3]) -> KdTree {
        let mut t = KdTree {
            points: points.to_vec(),
            idx: (0..points.len() as u32).collect(),
            axis: vec![0; points.len()],
        };
        t.build(0, points.len());
        t
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    fn build(&mut self, lo: usize, hi: usize) {
        if hi - lo <= 1 {
            return;
        }
        let (mut mn, mut mx) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
        for &i in &self.idx[lo..hi] {
            mn = mn.min(self.points[i as usize]);
            mx = mx.max(self.points[i as usize]);
        }
        let ext = mx - mn;
        let axis = if ext.x >= ext.y && ext.x >= ext.z {
            0
        } else if ext.y >= ext.z {
            1
        } else {
            2
        };
        let mid = (lo + hi) / 2;
        let pts = &self.points;
        self.idx[lo..hi].select_nth_unstable_by(mid - lo, |&a, &b| {
            pts[a as usize][axis]
                .total_cmp(&pts[b as usize][axis])
                .then(a.cmp(&b))
        });
        self.axis[mid] = axis as u8;
        self.build(lo, mid);
        self.build(mid + 1, hi);
    }

    /// The `k` nearest points to `q` as `(index, squared distance)`, nearest first (ties by
    /// index).
    pub fn nearest(&self, q: Vec3, k: usize) -> Vec<(usize, f32)> {
        let mut best: Vec<(f32, u32)> = Vec::with_capacity(k + 1);
        if k > 0 {
            self.search(0, self.points.len(), q, k, &mut best);
        }
        best.into_iter().map(|(d, i)| (i as usize, d)).collect()
    }

    fn search(&self, lo: usize, hi: usize, q: Vec3, k: usize, best: &mut Vec<(f32, u32)>) {
        if lo >= hi {
            return;
        }
        let mid = (lo + hi) / 2;
        let i = self.idx[mid];
        let p = self.points[i as usize];
        let d2 = p.distance_squared(q);
        if best.len() < k || (d2, i) < best[best.len() - 1] {
            let pos = best.partition_point(|e| *e < (d2, i));
            best.insert(pos, (d2, i));
            best.truncate(k);
        }
        if hi - lo == 1 {
            return;
        }
        let axis = self.axis[mid] as usize;
        let diff = q[axis] - p[axis];
        let (near, far) = if diff < 0.0 {
            ((lo, mid), (mid + 1, hi))
        } else {
            ((mid + 1, hi), (lo, mid))
        };
        self.search(near.0, near.1, q, k, best);
        if best.len() < k || diff * diff <= best[best.len() - 1].0 {
            self.search(far.0, far.1, q, k, best);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn matches_brute_force() {
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(7);
        let pts: Vec<Vec3> = (0..500)
            .map(|_| Vec3::new(rng.random(), rng.random(), rng.random()))
            .collect();
        let tree = KdTree::new(&pts);
        for _ in 0..50 {
            let q = Vec3::new(rng.random(), rng.random(), rng.random());
            let got = tree.nearest(q, 7);
            let mut all: Vec<(f32, usize)> = pts
                .iter()
                .enumerate()
                .map(|(i, p)| (p.distance_squared(q), i))
                .collect();
            all.sort_by(|a, b| a.partial_cmp(b).unwrap());
            let want: Vec<usize> = all[..7].iter().map(|e| e.1).collect();
            assert_eq!(got.iter().map(|e| e.0).collect::<Vec<_>>(), want);
        }
        assert!(KdTree::new(&[]).nearest(Vec3::ZERO, 3).is_empty());
    }
}
