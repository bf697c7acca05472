//! Geometric queries on a [`TriMesh`]: first ray hit, closest point and a robust inside test.
//!
//! [`MeshQuery`] is built once per mesh and answers many queries; the batch methods run in
//! parallel (rayon). Ray casts use parry3d's BVH (built on the first cast); closest points and
//! the inside test share our own BVH, whose nodes also carry the winding-number expansion
//! (one tree, built in parallel, no second build for 1M-face meshes). The inside test is the
//! **generalised winding number** (Jacobson et al. 2013) evaluated hierarchically (Barill et
//! al. 2018; see the `winding` source for formulas):
//!
//! ```text
//! w(q) = (1/4π) Σ_t Ω_t(q)        inside ⇔ w(q) > 1/2
//! ```
//!
//! # Why the winding number and not ray parity
//! LRM meshes are soups: holes, self-intersections, duplicated sheets. Ray parity flips the
//! answer for every point whose ray leaves through a hole, and multi-ray voting only makes that
//! less likely. The winding number of a closed surface is exactly 0/1; a hole only changes it
//! near the hole (it varies smoothly there, and `1/2` is the "soap film" spanning the hole), so
//! the inside test degrades locally instead of globally. `tests/query_inside.rs` measures both
//! on a mesh with punched holes. Orientation matters: a soup whose faces are inconsistently
//! wound should be re-oriented first (the topology module).

mod winding;

use crate::mesh::TriMesh;
use glam::Vec3;
use parry3d::query::Ray;
use parry3d::shape::{CompositeShapeRef, TriMesh as ParryTriMesh};
use rayon::prelude::*;
use std::sync::OnceLock;

/// Default acceptance ratio `β` of the far-field winding-number expansion: a cluster of radius
/// `R` whose centre is farther than `β·R` from the query is approximated (Barill et al. use 2).
pub const DEFAULT_BETA: f32 = 2.0;
/// Default number of triangles per leaf of the winding-number tree.
pub const DEFAULT_LEAF_SIZE: usize = 8;

/// Options of [`MeshQuery::with_options`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
#[serde(default)]
pub struct QueryOptions {
    /// Acceptance ratio `β` of the far-field expansion (larger = slower, more accurate; the
    /// absolute error of `w` is about 1e-3 at 2). Default [`DEFAULT_BETA`].
    pub beta: f32,
    /// Triangles per leaf of the winding-number tree. Default [`DEFAULT_LEAF_SIZE`].
    pub leaf_size: usize,
}

impl Default for QueryOptions {
    fn default() -> Self {
        QueryOptions {
            beta: DEFAULT_BETA,
            leaf_size: DEFAULT_LEAF_SIZE,
        }
    }
}

impl QueryOptions {
    /// Sets [`QueryOptions::beta`] (clamped to at least 1).
    pub fn with_beta(mut self, beta: f32) -> Self {
        self.beta = if beta.is_finite() {
            beta.max(1.0)
        } else {
            DEFAULT_BETA
        };
        self
    }
    /// Sets [`QueryOptions::leaf_size`] (clamped to at least 2).
    pub fn with_leaf_size(mut self, leaf_size: usize) -> Self {
        self.leaf_size = leaf_size.max(2);
        self
    }
}

/// The first hit of a ray (either side of a triangle counts).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RayHit {
    /// Index of the face hit.
    pub face: u32,
    /// Ray parameter: `point = origin + t·dir`.
    ///
    /// # Units
    /// Metres when `dir` is a unit vector, otherwise multiples of `|dir|`.
    pub t: f32,
    /// Barycentric coordinates of `point` with respect to the face's corners (sum to 1).
    pub barycentric: [f32; 3],
    /// The hit point.
    ///
    /// # Units
    /// Metres.
    pub point: Vec3,
}

/// The point of the mesh closest to a query point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClosestPoint {
    /// The closest point on the surface.
    ///
    /// # Units
    /// Metres.
    pub point: Vec3,
    /// Index of the face it lies on.
    pub face: u32,
    /// Barycentric coordinates of `point` on that face (sum to 1).
    pub barycentric: [f32; 3],
    /// Unsigned Euclidean distance from the query to `point`.
    ///
    /// # Units
    /// Metres.
    pub distance: f32,
}

/// Acceleration structures for queries on one mesh (a parry3d BVH for rays and closest points,
/// a winding-number tree for the inside test). Build once, query many times; `Sync`.
#[derive(Clone)]
pub struct MeshQuery {
    positions: Vec<Vec3>,
    triangles: Vec<[u32; 3]>,
    /// Built on the first ray cast (a parry3d BVH costs about 1 µs per face to build).
    parry: OnceLock<ParryTriMesh>,
    winding: winding::WindingTree,
    bbox: (Vec3, Vec3),
}

impl std::fmt::Debug for MeshQuery {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MeshQuery")
            .field("faces", &self.triangles.len())
            .field("bbox", &self.bbox)
            .finish()
    }
}

impl MeshQuery {
    /// Builds the query structures with default [`QueryOptions`].
    pub fn new(mesh: &TriMesh) -> MeshQuery {
        Self::with_options(mesh, &QueryOptions::default())
    }

    /// Builds the query structures. Cost: `O(n log n)` in the face count, parallel.
    pub fn with_options(mesh: &TriMesh, options: &QueryOptions) -> MeshQuery {
        let positions = mesh.positions().to_vec();
        let triangles = mesh.triangles().to_vec();
        let winding =
            winding::WindingTree::new(&positions, &triangles, options.leaf_size, options.beta);
        MeshQuery {
            positions,
            triangles,
            parry: OnceLock::new(),
            winding,
            bbox: mesh.bounding_box(),
        }
    }

    /// Vertex positions (metres), as in the source mesh.
    pub fn positions(&self) -> &[Vec3] {
        &self.positions
    }

    /// Triangles, as in the source mesh.
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// Axis-aligned bounding box `(min, max)` of the mesh.
    ///
    /// # Units
    /// Metres.
    pub fn bounding_box(&self) -> (Vec3, Vec3) {
        self.bbox
    }

    /// The three corners of face `f`.
    fn corners(&self, f: u32) -> [Vec3; 3] {
        self.triangles[f as usize].map(|i| self.positions[i as usize])
    }

    fn parry(&self) -> &ParryTriMesh {
        self.parry.get_or_init(|| {
            ParryTriMesh::new(self.positions.clone(), self.triangles.clone())
                .expect("a validated TriMesh has at least one face")
        })
    }

    /// The first hit of the ray `origin + t·dir`, `0 ≤ t ≤ max_t`, on either side of any
    /// triangle. `None` when nothing is hit, or when `dir` is zero or not finite.
    ///
    /// # Units
    /// `origin` in metres; `t` and `max_t` in multiples of `|dir|`.
    pub fn ray_hit(&self, origin: Vec3, dir: Vec3, max_t: f32) -> Option<RayHit> {
        if !origin.is_finite() || !dir.is_finite() || dir == Vec3::ZERO || max_t.is_nan() {
            return None;
        }
        let ray = Ray::new(origin, dir);
        let (face, t) = CompositeShapeRef(self.parry()).cast_local_ray(&ray, max_t, false)?;
        let point = origin + t * dir;
        Some(RayHit {
            face,
            t,
            barycentric: barycentric(&self.corners(face), point),
            point,
        })
    }

    /// The closest point of the surface to `p`.
    ///
    /// # Units
    /// Metres.
    pub fn closest_point(&self, p: Vec3) -> ClosestPoint {
        self.closest_point_within(p, f32::MAX)
            .unwrap_or(ClosestPoint {
                // Only reachable for a non-finite `p`.
                point: p,
                face: 0,
                barycentric: [1.0, 0.0, 0.0],
                distance: f32::INFINITY,
            })
    }

    /// The closest point of the surface to `p` if it is within `max_distance`, else `None`
    /// (faster than [`MeshQuery::closest_point`] for small `max_distance`: the BVH is pruned).
    ///
    /// # Units
    /// Metres.
    pub fn closest_point_within(&self, p: Vec3, max_distance: f32) -> Option<ClosestPoint> {
        if !p.is_finite() || max_distance.is_nan() {
            return None;
        }
        let (face, point, barycentric, d2) = self.winding.closest_point(p, max_distance)?;
        Some(ClosestPoint {
            point,
            face,
            barycentric,
            distance: d2.sqrt(),
        })
    }

    /// [`MeshQuery::closest_point`] given a face near the answer (e.g. the closest face of a
    /// nearby point, or of the same point before it moved a little): the same answer, found
    /// faster because the hint's distance prunes the search from the start. An out-of-range
    /// `hint` is ignored.
    ///
    /// # Units
    /// Metres.
    pub fn closest_point_hinted(&self, p: Vec3, hint: u32) -> ClosestPoint {
        self.closest_point_within_hinted(p, f32::MAX, hint)
            .unwrap_or_else(|| self.closest_point(p))
    }

    /// [`MeshQuery::closest_point_within`] given a face near the answer (see
    /// [`MeshQuery::closest_point_hinted`]): the same answer, found faster.
    ///
    /// # Units
    /// Metres.
    pub fn closest_point_within_hinted(
        &self,
        p: Vec3,
        max_distance: f32,
        hint: u32,
    ) -> Option<ClosestPoint> {
        if (hint as usize) >= self.triangles.len() {
            return self.closest_point_within(p, max_distance);
        }
        if !p.is_finite() || max_distance.is_nan() {
            return None;
        }
        let (face, point, barycentric, d2) =
            self.winding
                .closest_point_hinted(p, max_distance, hint, &self.corners(hint))?;
        Some(ClosestPoint {
            point,
            face,
            barycentric,
            distance: d2.sqrt(),
        })
    }

    /// The generalised winding number at `p`: ≈1 inside and ≈0 outside a closed outward
    /// surface, fractional near holes; absolute error about 1e-3 at the default `β`.
    pub fn winding_number(&self, p: Vec3) -> f32 {
        self.winding.winding_number(p)
    }

    /// Robust inside test: `winding_number(p) > 0.5`. Works on soups with holes and
    /// self-intersections (see the module docs).
    pub fn is_inside(&self, p: Vec3) -> bool {
        self.winding_number(p) > 0.5
    }

    /// [`MeshQuery::winding_number`] of many points, in parallel; same order as `points`.
    pub fn winding_numbers(&self, points: &[Vec3]) -> Vec<f32> {
        points
            .par_iter()
            .with_min_len(64)
            .map(|&p| self.winding_number(p))
            .collect()
    }

    /// [`MeshQuery::is_inside`] of many points, in parallel; same order as `points`.
    pub fn are_inside(&self, points: &[Vec3]) -> Vec<bool> {
        points
            .par_iter()
            .with_min_len(64)
            .map(|&p| self.is_inside(p))
            .collect()
    }

    /// [`MeshQuery::closest_point`] of many points, in parallel; same order as `points`.
    pub fn closest_points(&self, points: &[Vec3]) -> Vec<ClosestPoint> {
        points
            .par_iter()
            .with_min_len(64)
            .map(|&p| self.closest_point(p))
            .collect()
    }

    /// [`MeshQuery::ray_hit`] of many rays `(origin, dir)`, in parallel; same order as `rays`.
    pub fn ray_hits(&self, rays: &[(Vec3, Vec3)], max_t: f32) -> Vec<Option<RayHit>> {
        rays.par_iter()
            .with_min_len(64)
            .map(|&(o, d)| self.ray_hit(o, d, max_t))
            .collect()
    }
}

/// Barycentric coordinates of `p` (projected onto the triangle's plane) w.r.t. `t`.
fn barycentric(t: &[Vec3; 3], p: Vec3) -> [f32; 3] {
    let v0 = t[1] - t[0];
    let v1 = t[2] - t[0];
    let v2 = p - t[0];
    let d00 = v0.dot(v0);
    let d01 = v0.dot(v1);
    let d11 = v1.dot(v1);
    let d20 = v2.dot(v0);
    let d21 = v2.dot(v1);
    let denom = d00 * d11 - d01 * d01;
    if denom.abs() <= f32::MIN_POSITIVE {
        return [1.0, 0.0, 0.0];
    }
    let v = (d11 * d20 - d01 * d21) / denom;
    let w = (d00 * d21 - d01 * d20) / denom;
    [1.0 - v - w, v, w]
}
