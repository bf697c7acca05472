//! The scalp: the triangle patch roots are sampled on, uniformly by area.
//!
//! Closest-point queries (used by gap filling to decide whether a strand end reached the scalp,
//! and to snap that end onto it) use a kiddo k-d tree over triangle centroids: with `d₀` the exact
//! distance to the triangle of the nearest centroid and `R` the largest centroid-to-vertex
//! distance, every triangle closer than `d₀` has its centroid within `d₀ + R`, so testing those
//! exactly gives the exact closest point. (hair-mesh's parry-based query would serve too; this
//! keeps the crate's hot path free of a BVH build for a patch of a few thousand triangles.)

use std::fmt;

use glam::{Vec2, Vec3};
use hair_mesh::TriMesh;
use kiddo::{ImmutableKdTree, SquaredEuclidean};

/// Why a [`Scalp`] could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ScalpError {
    /// No triangles.
    #[error("the scalp has no triangles; pass the scalp patch of the bust")]
    Empty,
    /// A position is not finite.
    #[error("scalp vertex {index} has a non-finite position")]
    NonFiniteVertex {
        /// Vertex index.
        index: usize,
    },
    /// A triangle references a missing vertex.
    #[error("scalp triangle {face} references vertex {vertex}, but there are {vertex_count}")]
    IndexOutOfRange {
        /// Triangle index.
        face: usize,
        /// Offending vertex index.
        vertex: u32,
        /// Number of vertices.
        vertex_count: usize,
    },
    /// The total area is zero, so no root can be sampled.
    #[error("every scalp triangle has zero area")]
    ZeroArea,
    /// A per-vertex array has the wrong length.
    #[error("scalp `{attribute}` has {len} entries but there are {vertex_count} vertices")]
    AttributeLength {
        /// `normals` or `uvs`.
        attribute: &'static str,
        /// Entries given.
        len: usize,
        /// Number of vertices.
        vertex_count: usize,
    },
    /// A given normal is zero or not finite.
    #[error("scalp normal {index} is {normal:?}; give unit outward normals")]
    BadNormal {
        /// Vertex index.
        index: usize,
        /// The normal as given.
        normal: [f32; 3],
    },
}

/// A point on the scalp with its interpolated attributes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScalpPoint {
    /// Position on the triangle (metres).
    pub position: Vec3,
    /// Unit outward normal (interpolated vertex normals; the face normal where they cancel).
    pub normal: Vec3,
    /// Interpolated UV, when the scalp has UVs.
    pub uv: Option<Vec2>,
    /// Triangle index.
    pub face: usize,
}

/// The scalp patch: triangles, outward vertex normals, optional UVs, and the area table for
/// uniform root sampling.
///
/// # Units
/// Metres.
pub struct Scalp {
    positions: Vec<Vec3>,
    triangles: Vec<[u32; 3]>,
    normals: Vec<Vec3>,
    uvs: Option<Vec<Vec2>>,
    /// Cumulative triangle areas, shape `[F]` (`f64`).
    cdf: Vec<f64>,
    centroids: ImmutableKdTree<f32, 3>,
    max_radius: f32,
}

impl fmt::Debug for Scalp {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Scalp")
            .field("vertices", &self.positions.len())
            .field("triangles", &self.triangles.len())
            .field("area", &self.area())
            .field("uvs", &self.uvs.is_some())
            .finish()
    }
}

impl Scalp {
    /// Builds a scalp from triangles. `normals` (per vertex, outward) are normalised; when `None`
    /// they are the area-weighted face normals by winding, so triangles must then be
    /// counter-clockwise seen from outside the bust. `uvs`, when given, are per vertex.
    pub fn new(
        positions: Vec<Vec3>,
        triangles: Vec<[u32; 3]>,
        normals: Option<Vec<Vec3>>,
        uvs: Option<Vec<Vec2>>,
    ) -> Result<Self, ScalpError> {
        let n = positions.len();
        if triangles.is_empty() {
            return Err(ScalpError::Empty);
        }
        if let Some(index) = positions.iter().position(|p| !p.is_finite()) {
            return Err(ScalpError::NonFiniteVertex { index });
        }
        for (face, t) in triangles.iter().enumerate() {
            if let Some(&vertex) = t.iter().find(|&&v| v as usize >= n) {
                return Err(ScalpError::IndexOutOfRange {
                    face,
                    vertex,
                    vertex_count: n,
                });
            }
        }
        if let Some(uv) = &uvs
            && uv.len() != n
        {
            return Err(ScalpError::AttributeLength {
                attribute: "uvs",
                len: uv.len(),
                vertex_count: n,
            });
        }
        let normals = match normals {
            Some(mut normals) => {
                if normals.len() != n {
                    return Err(ScalpError::AttributeLength {
                        attribute: "normals",
                        len: normals.len(),
                        vertex_count: n,
                    });
                }
                for (index, v) in normals.iter_mut().enumerate() {
                    *v = v.try_normalize().ok_or(ScalpError::BadNormal {
                        index,
                        normal: v.to_array(),
                    })?;
                }
                normals
            }
            None => {
                let mut acc = vec![Vec3::ZERO; n];
                for t in &triangles {
                    let [a, b, c] = t.map(|i| positions[i as usize]);
                    let double_area_normal = (b - a).cross(c - a);
                    for &i in t {
                        acc[i as usize] += double_area_normal;
                    }
                }
                acc.into_iter().map(|v| v.normalize_or_zero()).collect()
            }
        };
        let mut cdf = Vec::with_capacity(triangles.len());
        let mut total = 0.0f64;
        let mut centroids = Vec::with_capacity(triangles.len());
        let mut max_radius = 0.0f32;
        for t in &triangles {
            let [a, b, c] = t.map(|i| positions[i as usize]);
            let (a64, b64, c64) = (a.as_dvec3(), b.as_dvec3(), c.as_dvec3());
            total += 0.5 * (b64 - a64).cross(c64 - a64).length();
            cdf.push(total);
            let centroid = (a + b + c) / 3.0;
            max_radius = max_radius
                .max(centroid.distance(a))
                .max(centroid.distance(b))
                .max(centroid.distance(c));
            centroids.push(centroid.to_array());
        }
        if total.is_nan() || total <= 0.0 {
            return Err(ScalpError::ZeroArea);
        }
        let centroids = ImmutableKdTree::new_from_slice(&centroids)
            .expect("a k-d tree over a non-empty set of finite points builds");
        Ok(Self {
            positions,
            triangles,
            normals,
            uvs,
            cdf,
            centroids,
            max_radius,
        })
    }

    /// The scalp from a scalp-patch mesh (its normals and UVs when present).
    pub fn from_mesh(mesh: &TriMesh) -> Result<Self, ScalpError> {
        Self::new(
            mesh.positions().to_vec(),
            mesh.triangles().to_vec(),
            mesh.normals().map(<[Vec3]>::to_vec),
            mesh.uvs().map(<[Vec2]>::to_vec),
        )
    }

    /// Total area.
    ///
    /// # Units
    /// Square metres.
    pub fn area(&self) -> f64 {
        *self.cdf.last().expect("a scalp has at least one triangle")
    }

    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    /// True when the scalp carries per-vertex UVs (then every root has a UV).
    pub fn has_uvs(&self) -> bool {
        self.uvs.is_some()
    }

    /// The point for three uniform numbers in `[0, 1)`: `u0` picks a triangle with probability
    /// proportional to its area, `(u1, u2)` a uniform point in it (barycentrics
    /// `(1 − √u1, √u1 (1 − u2), √u1 u2)`).
    pub fn sample(&self, u0: f64, u1: f32, u2: f32) -> ScalpPoint {
        let target = u0.clamp(0.0, 1.0) * self.area();
        let face = self
            .cdf
            .partition_point(|&c| c <= target)
            .min(self.triangles.len() - 1);
        let s = u1.clamp(0.0, 1.0).sqrt();
        let bary = [1.0 - s, s * (1.0 - u2), s * u2];
        self.point_at(face, bary)
    }

    /// The point with barycentrics `bary` on triangle `face`.
    fn point_at(&self, face: usize, bary: [f32; 3]) -> ScalpPoint {
        let t = self.triangles[face].map(|i| i as usize);
        let [a, b, c] = t.map(|i| self.positions[i]);
        let position = a * bary[0] + b * bary[1] + c * bary[2];
        let [na, nb, nc] = t.map(|i| self.normals[i]);
        let normal = (na * bary[0] + nb * bary[1] + nc * bary[2])
            .try_normalize()
            .unwrap_or_else(|| (b - a).cross(c - a).normalize_or_zero());
        let uv = self.uvs.as_ref().map(|uv| {
            let [ua, ub, uc] = t.map(|i| uv[i]);
            ua * bary[0] + ub * bary[1] + uc * bary[2]
        });
        ScalpPoint {
            position,
            normal,
            uv,
            face,
        }
    }

    /// The closest point of the scalp to `p` and its distance (metres). Ties go to the lower
    /// triangle index.
    pub fn closest_point(&self, p: Vec3) -> (ScalpPoint, f32) {
        let q = p.to_array();
        let first = self
            .centroids
            .query(&q)
            .nearest_one::<SquaredEuclidean<f32>>()
            .execute()
            .item as usize;
        let tri = |f: usize| self.triangles[f].map(|i| self.positions[i as usize]);
        let (mut best_face, mut best_bary) = (first, closest_on_triangle(p, tri(first)).1);
        let mut best_d2 = p.distance_squared(barycentric_point(tri(first), best_bary));
        let radius = best_d2.sqrt() + self.max_radius;
        let hits = self
            .centroids
            .query(&q)
            .within::<SquaredEuclidean<f32>>(radius * radius * (1.0 + 1e-5) + 1e-12)
            .unsorted()
            .execute();
        for h in hits {
            let f = h.item as usize;
            let (x, bary) = closest_on_triangle(p, tri(f));
            let d2 = p.distance_squared(x);
            if d2 < best_d2 || (d2 == best_d2 && f < best_face) {
                (best_face, best_bary, best_d2) = (f, bary, d2);
            }
        }
        (self.point_at(best_face, best_bary), best_d2.sqrt())
    }
}

fn barycentric_point([a, b, c]: [Vec3; 3], bary: [f32; 3]) -> Vec3 {
    a * bary[0] + b * bary[1] + c * bary[2]
}

/// The closest point of triangle `abc` to `p` and its barycentrics (Voronoi-region walk over the
/// vertices, edges and face; degenerate triangles fall back to their edges).
fn closest_on_triangle(p: Vec3, [a, b, c]: [Vec3; 3]) -> (Vec3, [f32; 3]) {
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(ap);
    let d2 = ac.dot(ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, [1.0, 0.0, 0.0]);
    }
    let bp = p - b;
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
    let cp = p - c;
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
    let denom = va + vb + vc;
    if denom.is_nan() || denom.abs() <= f32::MIN_POSITIVE {
        return (a, [1.0, 0.0, 0.0]);
    }
    let v = vb / denom;
    let w = vc / denom;
    (a + ab * v + ac * w, [1.0 - v - w, v, w])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn brute(p: Vec3, tri: [Vec3; 3]) -> f32 {
        // Dense barycentric sampling: an upper bound within the grid resolution.
        let mut best = f32::INFINITY;
        let n = 200;
        for i in 0..=n {
            for j in 0..=(n - i) {
                let (u, v) = (i as f32 / n as f32, j as f32 / n as f32);
                let x = barycentric_point(tri, [1.0 - u - v, u, v]);
                best = best.min(p.distance(x));
            }
        }
        best
    }

    #[test]
    fn closest_on_triangle_matches_dense_sampling() {
        let tri = [
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.2, 0.0, 1.0),
        ];
        let probes = [
            Vec3::new(0.3, 0.5, 0.3),
            Vec3::new(-1.0, 0.2, -1.0),
            Vec3::new(2.0, -0.3, 0.0),
            Vec3::new(0.5, 0.1, 2.0),
            Vec3::new(0.8, 0.0, 0.8),
            Vec3::new(0.5, 0.0, -0.4),
        ];
        for p in probes {
            let (x, bary) = closest_on_triangle(p, tri);
            let d = p.distance(x);
            assert!(d <= brute(p, tri) + 1e-6, "{p:?}");
            assert!(d >= brute(p, tri) - 0.01, "{p:?}");
            assert!((bary.iter().sum::<f32>() - 1.0).abs() < 1e-5);
            assert!(x.distance(barycentric_point(tri, bary)) < 1e-5);
        }
    }
}
