//! Fast generalised winding number (Jacobson et al. 2013; hierarchical evaluation after
//! Barill et al. 2018, "Fast Winding Numbers for Soups and Clouds").
//!
//! The generalised winding number of a point `q` with respect to a triangle soup is
//!
//! ```text
//! w(q) = (1/4π) Σ_t Ω_t(q),
//! tan(Ω_t/2) = a·(b×c) / (|a||b||c| + (a·b)|c| + (b·c)|a| + (c·a)|b|),   a,b,c = corners − q
//! ```
//!
//! (Van Oosterom & Strackee). It is 1 inside and 0 outside a closed, outward-oriented surface,
//! and degrades gracefully (smoothly) across holes and self-intersections.
//!
//! Far from a cluster of triangles with area-weighted centre `p̃`, the sum over the cluster is
//! replaced by a Taylor expansion of the dipole kernel `F(r) = r / (4π|r|³)`, `r = p̃ − q`:
//!
//! ```text
//! w_cluster(q) ≈ D·F(r) + J_F(r) : C + ½ H_F(r) ⋮ T,
//! D = Σ_t a_t n_t                                  (vector area, "dipole"),
//! C = Σ_t a_t n_t ⊗ (c_t − p̃)                      (3×3, first moment),
//! T = Σ_t n_t ⊗ ∫_t (x − p̃) ⊗ (x − p̃) dA            (3×3×3, second moment),
//! ∫_t δδᵀ dA = a_t/12 · (Σ_v δ_v δ_vᵀ + 9 δ_g δ_gᵀ)   (corners v, centroid g),
//! J_F(r) : C = (tr C / |r|³ − 3 rᵀ C r / |r|⁵) / 4π,
//! H_F(r) ⋮ T = (−3 (2 Σ_i (T_i r)_i + Σ_i r_i tr T_i) / |r|⁵ + 15 Σ_i r_i rᵀ T_i r / |r|⁷) / 4π,
//! ```
//!
//! (`T_i` = the symmetric 3×3 slice `T[i, ·, ·]`). The remainder is `O((R/|r|)³)` relative to
//! the cluster's contribution; the second-moment term matters: without it the error at the
//! centre of a sphere is ~5% at β = 2, with it ~0.3%.
//!
//! accepted when `|r| > β·R` (`R` = radius of the cluster's bounding sphere around `p̃`).
//! Clusters are the nodes of a balanced binary BVH (median split on the longest centroid axis);
//! leaves that are too close are summed exactly.

use glam::{DVec3, Vec3};
use rayon::prelude::*;

/// `1/4π`.
const INV_4PI: f32 = 0.25 * std::f32::consts::FRAC_1_PI;

/// Slices longer than this are split in parallel while building.
const PARALLEL_BUILD_LEN: usize = 8192;

/// A node of the winding-number tree (complete binary tree in heap order).
#[derive(Clone, Copy, Debug, Default)]
struct Node {
    /// Area-weighted centre `p̃` (metres).
    center: Vec3,
    /// Radius of a sphere around `center` containing every corner (metres).
    radius: f32,
    /// `D = Σ a_t n_t` (m²).
    dipole: Vec3,
    /// Sum of triangle areas (m²).
    area: f32,
    /// `C = Σ a_t n_t ⊗ (c_t − p̃)` row-major (`C[3i+j] = Σ a n_i δ_j`, m³).
    moment: [f32; 9],
    /// `T[i] = Σ a_t n_t,i ∫ δδᵀ dA / a_t` as symmetric 3×3 `[xx, yy, zz, xy, xz, yz]` (m⁴).
    second: [[f32; 6]; 3],
    /// Bounding box of the cluster's corners (metres).
    lo: Vec3,
    /// Upper corner of the bounding box.
    hi: Vec3,
    /// First triangle (in `tris` order).
    start: u32,
    /// One past the last triangle.
    end: u32,
}

/// The hierarchy for fast winding-number queries. Immutable once built.
#[derive(Clone, Debug)]
pub(crate) struct WindingTree {
    /// Triangle corners, permuted into leaf order.
    tris: Vec<[Vec3; 3]>,
    /// Source face id of each entry of `tris`.
    faces: Vec<u32>,
    /// Nodes in heap order: children of `i` are `2i+1`, `2i+2`; nodes `>= first_leaf` are leaves.
    nodes: Vec<Node>,
    first_leaf: usize,
    /// Acceptance ratio `β` of the far-field expansion.
    beta: f32,
}

#[derive(Clone, Copy)]
struct Item {
    centroid: Vec3,
    face: u32,
}

fn split_items(items: &mut [Item], depth: u32) {
    if depth == 0 || items.len() < 2 {
        return;
    }
    let (lo, hi) = items.iter().fold(
        (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
        |(lo, hi), it| (lo.min(it.centroid), hi.max(it.centroid)),
    );
    let ext = hi - lo;
    let axis = if ext.x >= ext.y && ext.x >= ext.z {
        0
    } else if ext.y >= ext.z {
        1
    } else {
        2
    };
    let mid = items.len() / 2;
    items.select_nth_unstable_by(mid, |a, b| a.centroid[axis].total_cmp(&b.centroid[axis]));
    let (left, right) = items.split_at_mut(mid);
    if left.len() + right.len() > PARALLEL_BUILD_LEN {
        rayon::join(
            || split_items(left, depth - 1),
            || split_items(right, depth - 1),
        );
    } else {
        split_items(left, depth - 1);
        split_items(right, depth - 1);
    }
}

fn leaf_node(tris: &[[Vec3; 3]], start: u32, end: u32) -> Node {
    let ts = &tris[start as usize..end as usize];
    let mut area = 0.0f64;
    let mut weighted = DVec3::ZERO;
    let mut mean = DVec3::ZERO;
    let mut dipole = DVec3::ZERO;
    for t in ts {
        let [a, b, c] = t.map(|v| v.as_dvec3());
        let vec_area = 0.5 * (b - a).cross(c - a);
        let ar = vec_area.length();
        let centroid = (a + b + c) / 3.0;
        area += ar;
        weighted += ar * centroid;
        mean += centroid;
        dipole += vec_area;
    }
    let center = if area > 0.0 {
        weighted / area
    } else {
        mean / ts.len().max(1) as f64
    };
    let mut moment = [0.0f64; 9];
    let mut radius = 0.0f64;
    let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
    for t in ts {
        for v in t {
            lo = lo.min(*v);
            hi = hi.max(*v);
        }
    }
    let mut second = [[0.0f64; 6]; 3];
    for t in ts {
        let [a, b, c] = t.map(|v| v.as_dvec3());
        let vec_area = 0.5 * (b - a).cross(c - a);
        let delta = (a + b + c) / 3.0 - center;
        for i in 0..3 {
            for j in 0..3 {
                moment[3 * i + j] += vec_area[i] * delta[j];
            }
        }
        // ∫ δδᵀ dA / a = (Σ_v δ_v δ_vᵀ + 9 δ_g δ_gᵀ) / 12.
        let mut m2 = [0.0f64; 6];
        for v in [a - center, b - center, c - center] {
            add_outer(&mut m2, v, v, 1.0 / 12.0);
        }
        add_outer(&mut m2, delta, delta, 9.0 / 12.0);
        for i in 0..3 {
            for k in 0..6 {
                second[i][k] += vec_area[i] * m2[k];
            }
        }
        for v in [a, b, c] {
            radius = radius.max((v - center).length());
        }
    }
    Node {
        center: center.as_vec3(),
        radius: radius as f32,
        dipole: dipole.as_vec3(),
        area: area as f32,
        moment: moment.map(|m| m as f32),
        second: second.map(|r| r.map(|m| m as f32)),
        lo,
        hi,
        start,
        end,
    }
}

fn parent_node(l: &Node, r: &Node) -> Node {
    let (al, ar) = (l.area as f64, r.area as f64);
    let (cl, cr) = (l.center.as_dvec3(), r.center.as_dvec3());
    let center = if al + ar > 0.0 {
        (al * cl + ar * cr) / (al + ar)
    } else {
        0.5 * (cl + cr)
    };
    let mut moment = [0.0f64; 9];
    let mut second = [[0.0f64; 6]; 3];
    for (child, cc) in [(l, cl), (r, cr)] {
        let shift = cc - center;
        let d = child.dipole.as_dvec3();
        for i in 0..3 {
            for j in 0..3 {
                moment[3 * i + j] += child.moment[3 * i + j] as f64 + d[i] * shift[j];
            }
            // T_ijk += C_ij s_k + C_ik s_j + d_i s_j s_k.
            let ci = DVec3::new(
                child.moment[3 * i] as f64,
                child.moment[3 * i + 1] as f64,
                child.moment[3 * i + 2] as f64,
            );
            for (acc, &c) in second[i].iter_mut().zip(&child.second[i]) {
                *acc += c as f64;
            }
            add_outer(&mut second[i], ci, shift, 1.0);
            add_outer(&mut second[i], shift, ci, 1.0);
            add_outer(&mut second[i], shift, shift, d[i]);
        }
    }
    let radius =
        ((cl - center).length() + l.radius as f64).max((cr - center).length() + r.radius as f64);
    Node {
        center: center.as_vec3(),
        radius: radius as f32,
        dipole: l.dipole + r.dipole,
        area: (al + ar) as f32,
        moment: moment.map(|m| m as f32),
        second: second.map(|r| r.map(|m| m as f32)),
        lo: l.lo.min(r.lo),
        hi: l.hi.max(r.hi),
        start: l.start,
        end: r.end,
    }
}

/// `m += w · (u vᵀ + v uᵀ)/2` restricted to the symmetric layout `[xx, yy, zz, xy, xz, yz]`
/// (callers add both orders where the tensor is not symmetric by itself).
fn add_outer(m: &mut [f64; 6], u: DVec3, v: DVec3, w: f64) {
    m[0] += w * u.x * v.x;
    m[1] += w * u.y * v.y;
    m[2] += w * u.z * v.z;
    m[3] += w * 0.5 * (u.x * v.y + u.y * v.x);
    m[4] += w * 0.5 * (u.x * v.z + u.z * v.x);
    m[5] += w * 0.5 * (u.y * v.z + u.z * v.y);
}

/// Exact solid angle of triangle `(a, b, c)` seen from `q`, divided by 4π (signed; positive when
/// `q` is on the side opposite to the normal `(b−a)×(c−a)`, i.e. inside a CCW-outward surface).
#[inline]
pub(crate) fn triangle_winding(t: &[Vec3; 3], q: Vec3) -> f32 {
    let a = t[0] - q;
    let b = t[1] - q;
    let c = t[2] - q;
    let (la, lb, lc) = (a.length(), b.length(), c.length());
    let num = a.dot(b.cross(c));
    let den = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
    // atan2(0, 0) = 0: q on the triangle's plane/edge contributes nothing.
    2.0 * num.atan2(den) * INV_4PI
}

impl WindingTree {
    /// Builds the tree over `triangles` of `positions`, with at most `leaf_size` triangles per
    /// leaf and acceptance ratio `beta`.
    pub(crate) fn new(
        positions: &[Vec3],
        triangles: &[[u32; 3]],
        leaf_size: usize,
        beta: f32,
    ) -> WindingTree {
        let leaf_size = leaf_size.max(2);
        let n = triangles.len();
        // Depth D: the smallest d with ceil(n / 2^d) <= leaf_size. All leaves sit at depth D and
        // hold between floor(n/2^D) >= 1 and ceil(n/2^D) <= leaf_size triangles.
        let mut depth = 0u32;
        while n.div_ceil(1usize << depth) > leaf_size {
            depth += 1;
        }
        let mut items: Vec<Item> = triangles
            .par_iter()
            .enumerate()
            .map(|(f, t)| {
                let [a, b, c] = t.map(|i| positions[i as usize]);
                Item {
                    centroid: (a + b + c) / 3.0,
                    face: f as u32,
                }
            })
            .collect();
        split_items(&mut items, depth);
        let tris: Vec<[Vec3; 3]> = items
            .par_iter()
            .map(|it| triangles[it.face as usize].map(|i| positions[i as usize]))
            .collect();
        let faces: Vec<u32> = items.iter().map(|it| it.face).collect();

        // Leaf ranges, level by level (the split of [s, e) is at s + (e − s)/2, as in split_items).
        let mut ranges = vec![(0u32, n as u32)];
        for _ in 0..depth {
            ranges = ranges
                .iter()
                .flat_map(|&(s, e)| {
                    let m = s + (e - s) / 2;
                    [(s, m), (m, e)]
                })
                .collect();
        }
        let first_leaf = (1usize << depth) - 1;
        let mut nodes = vec![Node::default(); (1usize << (depth + 1)) - 1];
        nodes[first_leaf..]
            .par_iter_mut()
            .zip(ranges.par_iter())
            .for_each(|(node, &(s, e))| *node = leaf_node(&tris, s, e));
        for level in (0..depth).rev() {
            let first = (1usize << level) - 1;
            let (upper, lower) = nodes.split_at_mut((1usize << (level + 1)) - 1);
            let lower = &*lower;
            upper[first..]
                .par_iter_mut()
                .enumerate()
                .for_each(|(k, node)| {
                    *node = parent_node(&lower[2 * k], &lower[2 * k + 1]);
                });
        }
        WindingTree {
            tris,
            faces,
            nodes,
            first_leaf,
            beta,
        }
    }

    /// The generalised winding number at `q` (≈1 inside, ≈0 outside).
    pub(crate) fn winding_number(&self, q: Vec3) -> f32 {
        let beta2 = self.beta * self.beta;
        let mut stack = [0u32; 96];
        let mut top = 1usize;
        let mut w = 0.0f32;
        while top > 0 {
            top -= 1;
            let i = stack[top] as usize;
            let node = &self.nodes[i];
            let r = node.center - q;
            let d2 = r.length_squared();
            if d2 > beta2 * node.radius * node.radius {
                let inv = d2.sqrt().recip();
                let inv2 = inv * inv;
                let inv3 = inv2 * inv;
                let m = &node.moment;
                let trace = m[0] + m[4] + m[8];
                let cr = Vec3::new(
                    m[0] * r.x + m[1] * r.y + m[2] * r.z,
                    m[3] * r.x + m[4] * r.y + m[5] * r.z,
                    m[6] * r.x + m[7] * r.y + m[8] * r.z,
                );
                let order1 = node.dipole.dot(r) * inv3;
                let order2 = inv3 * (trace - 3.0 * inv2 * r.dot(cr));
                let (mut a1, mut a2, mut a3) = (0.0f32, 0.0f32, 0.0f32);
                for (i, t) in node.second.iter().enumerate() {
                    let tr = Vec3::new(
                        t[0] * r.x + t[3] * r.y + t[4] * r.z,
                        t[3] * r.x + t[1] * r.y + t[5] * r.z,
                        t[4] * r.x + t[5] * r.y + t[2] * r.z,
                    );
                    a1 += tr[i];
                    a2 += r[i] * (t[0] + t[1] + t[2]);
                    a3 += r[i] * r.dot(tr);
                }
                let inv5 = inv3 * inv2;
                let order3 = 0.5 * (-3.0 * (2.0 * a1 + a2) * inv5 + 15.0 * a3 * inv5 * inv2);
                w += (order1 + order2 + order3) * INV_4PI;
            } else if i >= self.first_leaf {
                for t in &self.tris[node.start as usize..node.end as usize] {
                    w += triangle_winding(t, q);
                }
            } else {
                // Depth is at most ~40 for any mesh that fits in memory, so 96 slots suffice.
                stack[top] = (2 * i + 1) as u32;
                stack[top + 1] = (2 * i + 2) as u32;
                top += 2;
            }
        }
        w
    }

    /// The closest point of any triangle to `q` with distance `< max_distance`:
    /// `(source face, point, barycentrics, squared distance)`.
    pub(crate) fn closest_point(
        &self,
        q: Vec3,
        max_distance: f32,
    ) -> Option<(u32, Vec3, [f32; 3], f32)> {
        self.closest_point_from(q, squared_limit(max_distance), None)
    }

    /// [`WindingTree::closest_point`] with a known candidate: `(source face, its corners)`,
    /// e.g. the answer for a nearby point. Its distance bounds the search from the start, so
    /// fewer nodes are opened; the answer is the same as without the candidate (every node
    /// holding a triangle at the final distance is still visited, in the same order, and the
    /// last one visited wins, as without).
    pub(crate) fn closest_point_hinted(
        &self,
        q: Vec3,
        max_distance: f32,
        face: u32,
        corners: &[Vec3; 3],
    ) -> Option<(u32, Vec3, [f32; 3], f32)> {
        let max2 = squared_limit(max_distance);
        let (p, bary) = closest_on_triangle(corners, q);
        let e2 = p.distance_squared(q);
        if e2 <= max2 {
            self.closest_point_from(q, e2, Some((face, p, bary)))
        } else {
            self.closest_point_from(q, max2, None)
        }
    }

    fn closest_point_from(
        &self,
        q: Vec3,
        mut best2: f32,
        mut best: Option<(u32, Vec3, [f32; 3])>,
    ) -> Option<(u32, Vec3, [f32; 3], f32)> {
        let mut stack = [(0u32, 0.0f32); 96];
        let mut top = 1usize;
        while top > 0 {
            top -= 1;
            let (i, d2) = stack[top];
            if d2 > best2 {
                continue;
            }
            let i = i as usize;
            let node = &self.nodes[i];
            if i >= self.first_leaf {
                for k in node.start as usize..node.end as usize {
                    let (p, bary) = closest_on_triangle(&self.tris[k], q);
                    let e2 = p.distance_squared(q);
                    if e2 <= best2 {
                        best2 = e2;
                        best = Some((self.faces[k], p, bary));
                    }
                }
            } else {
                let (l, r) = (2 * i + 1, 2 * i + 2);
                let dl = aabb_distance2(&self.nodes[l], q);
                let dr = aabb_distance2(&self.nodes[r], q);
                // Push the farther child first so that the nearer one is visited first.
                let (near, far) = if dl <= dr {
                    ((l, dl), (r, dr))
                } else {
                    ((r, dr), (l, dl))
                };
                if far.1 <= best2 {
                    stack[top] = (far.0 as u32, far.1);
                    top += 1;
                }
                if near.1 <= best2 {
                    stack[top] = (near.0 as u32, near.1);
                    top += 1;
                }
            }
        }
        best.map(|(f, p, b)| (f, p, b, best2))
    }

    /// Exact winding number by brute force over every triangle (for tests and tiny meshes).
    #[cfg(test)]
    pub(crate) fn winding_number_exact(&self, q: Vec3) -> f32 {
        self.tris
            .iter()
            .map(|t| triangle_winding(t, q) as f64)
            .sum::<f64>() as f32
    }
}

/// Squared distance from `q` to a node's bounding box (0 inside).
#[inline]
fn aabb_distance2(node: &Node, q: Vec3) -> f32 {
    let d = (node.lo - q).max(q - node.hi).max(Vec3::ZERO);
    d.length_squared()
}

/// The squared search limit of a closest-point query (`∞` for an infinite `max_distance`).
fn squared_limit(max_distance: f32) -> f32 {
    if max_distance.is_finite() {
        max_distance * max_distance
    } else {
        f32::INFINITY
    }
}

/// Closest point of triangle `t` to `q` and its barycentric coordinates (Ericson, *Real-Time
/// Collision Detection*, §5.1.5: Voronoi regions of the vertices, edges and face).
#[inline]
pub(crate) fn closest_on_triangle(t: &[Vec3; 3], q: Vec3) -> (Vec3, [f32; 3]) {
    let [a, b, c] = *t;
    let ab = b - a;
    let ac = c - a;
    let ap = q - a;
    let d1 = ab.dot(ap);
    let d2 = ac.dot(ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, [1.0, 0.0, 0.0]);
    }
    let bp = q - b;
    let d3 = ab.dot(bp);
    let d4 = ac.dot(bp);
    if d3 >= 0.0 && d4 <= d3 {
        return (b, [0.0, 1.0, 0.0]);
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (a + v * ab, [1.0 - v, v, 0.0]);
    }
    let cp = q - c;
    let d5 = ab.dot(cp);
    let d6 = ac.dot(cp);
    if d6 >= 0.0 && d5 <= d6 {
        return (c, [0.0, 0.0, 1.0]);
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (a + w * ac, [1.0 - w, 0.0, w]);
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (b + w * (c - b), [0.0, 1.0 - w, w]);
    }
    let denom = 1.0 / (va + vb + vc);
    let v = vb * denom;
    let w = vc * denom;
    (a + ab * v + ac * w, [1.0 - v - w, v, w])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A unit octahedron, CCW outward.
    fn octahedron() -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let p = vec![
            Vec3::X,
            Vec3::NEG_X,
            Vec3::Y,
            Vec3::NEG_Y,
            Vec3::Z,
            Vec3::NEG_Z,
        ];
        let t = vec![
            [0, 2, 4],
            [2, 1, 4],
            [1, 3, 4],
            [3, 0, 4],
            [2, 0, 5],
            [1, 2, 5],
            [3, 1, 5],
            [0, 3, 5],
        ];
        (p, t)
    }

    #[test]
    fn triangle_sign_convention() {
        // Normal +Z, q below: inside of an outward surface.
        let t = [Vec3::ZERO, Vec3::X, Vec3::Y];
        assert!(triangle_winding(&t, Vec3::new(0.2, 0.2, -1.0)) > 0.0);
        assert!(triangle_winding(&t, Vec3::new(0.2, 0.2, 1.0)) < 0.0);
        // A point just below the centre sees almost a half sphere: 1/2.
        let w = triangle_winding(&t, Vec3::new(0.25, 0.25, -1e-6));
        assert!((w - 0.5).abs() < 1e-3, "{w}");
    }

    #[test]
    fn octahedron_inside_outside() {
        let (p, t) = octahedron();
        let tree = WindingTree::new(&p, &t, 2, 2.0);
        assert!((tree.winding_number(Vec3::ZERO) - 1.0).abs() < 1e-5);
        assert!((tree.winding_number_exact(Vec3::ZERO) - 1.0).abs() < 1e-6);
        assert!(tree.winding_number_exact(Vec3::new(3.0, 1.0, 0.0)).abs() < 1e-6);
        assert!((tree.winding_number(Vec3::new(0.2, 0.1, -0.3)) - 1.0).abs() < 1e-5);
        assert!(tree.winding_number(Vec3::new(3.0, 1.0, 0.0)).abs() < 1e-3);
    }
}
