//! The scalp: the triangle patch roots are sampled on, uniformly by area.
//!
//! Closest-point queries (used by gap filling to decide whether a strand end reached the scalp,
//! and to snap that end onto it) are hair-mesh's exact BVH query ([`MeshQuery`]) over the
//! scalp's non-degenerate triangles (zero-area triangles are never the unique closest point:
//! their points lie on their edges, which neighbouring triangles or their own edges' other
//! faces share; they still take no part in root sampling, having no area).

use std::fmt;

use glam::{Vec2, Vec3};
use hair_mesh::query::MeshQuery;
use hair_mesh::{TriMesh, Validation};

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
    /// Closest points over the non-degenerate triangles.
    query: MeshQuery,
    /// Scalp triangle index of each triangle of `query`.
    query_faces: Vec<u32>,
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
        for t in &triangles {
            let [a, b, c] = t.map(|i| positions[i as usize].as_dvec3());
            total += 0.5 * (b - a).cross(c - a).length();
            cdf.push(total);
        }
        if total.is_nan() || total <= 0.0 {
            return Err(ScalpError::ZeroArea);
        }
        // `Clean` drops degenerate triangles (keeping the others in order) and no vertex (all
        // are finite): walk both lists to map the kept triangles back.
        let (mesh, _) = TriMesh::new(positions.clone(), triangles.clone(), Validation::Clean)
            .map_err(|_| ScalpError::ZeroArea)?;
        let mut query_faces = Vec::with_capacity(mesh.face_count());
        let mut next = 0usize;
        for &kept in mesh.triangles() {
            while triangles[next] != kept {
                next += 1;
            }
            query_faces.push(next as u32);
            next += 1;
        }
        if query_faces.is_empty() {
            return Err(ScalpError::ZeroArea);
        }
        let query = MeshQuery::new(&mesh);
        Ok(Self {
            positions,
            triangles,
            normals,
            uvs,
            cdf,
            query,
            query_faces,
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

    /// The closest point of the scalp to `p` and its distance (metres); a non-finite `p` gives
    /// an infinite distance (and a point of triangle 0).
    pub fn closest_point(&self, p: Vec3) -> (ScalpPoint, f32) {
        let c = self.query.closest_point(p);
        let face = self
            .query_faces
            .get(c.face as usize)
            .copied()
            .unwrap_or(self.query_faces[0]) as usize;
        (self.point_at(face, c.barycentric), c.distance)
    }
}
