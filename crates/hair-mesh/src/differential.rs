//! Differential quantities on triangle meshes: face and vertex normals, per-vertex areas and
//! principal curvatures (values and directions).
//!
//! All sums are accumulated in `f64` and stored as `f32`. Normals follow the winding
//! (counter-clockwise ⇒ the normal points toward the viewer); on soups with inconsistent
//! winding, averaged normals partly cancel — orient the mesh first when it matters.

use glam::{DVec3, Vec3};

use crate::mesh::TriMesh;

/// Unit normal of every face, `n = (b−a)×(c−a) / ‖…‖` (zero for a numerically degenerate face).
pub fn face_normals(mesh: &TriMesh) -> Vec<Vec3> {
    (0..mesh.face_count())
        .map(|f| {
            let [a, b, c] = mesh.face_positions(f).map(|p| p.as_dvec3());
            (b - a).cross(c - a).normalize_or_zero().as_vec3()
        })
        .collect()
}

/// Twice the area of every face, `‖(b−a)×(c−a)‖`.
///
/// # Units
/// Square metres.
pub fn face_double_areas(mesh: &TriMesh) -> Vec<f32> {
    (0..mesh.face_count())
        .map(|f| {
            let [a, b, c] = mesh.face_positions(f).map(|p| p.as_dvec3());
            (b - a).cross(c - a).length() as f32
        })
        .collect()
}

/// Area-weighted vertex normals: `n_v = normalize(Σ_{f ∋ v} (b−a)×(c−a))` (the unnormalised
/// face normal has length twice the face area). Unused vertices (and vertices whose faces
/// cancel exactly) get the zero vector.
pub fn vertex_normals(mesh: &TriMesh) -> Vec<Vec3> {
    let mut acc = vec![DVec3::ZERO; mesh.vertex_count()];
    for (f, t) in mesh.triangles().iter().enumerate() {
        let [a, b, c] = mesh.face_positions(f).map(|p| p.as_dvec3());
        let n = (b - a).cross(c - a);
        for &v in t {
            acc[v as usize] += n;
        }
    }
    acc.iter()
        .map(|n| n.normalize_or_zero().as_vec3())
        .collect()
}

/// Vertex normals with Max's weights (N. Max 1999, "Weights for computing vertex normals from
/// facet normals"): `n_v = normalize(Σ (e₁×e₂) / (‖e₁‖²‖e₂‖²))` over the corners at `v`, with
/// `e₁`, `e₂` the two edges leaving `v`. Exact for vertices on a sphere however irregular the
/// tessellation (area weighting is only first-order accurate there), hence used for curvature.
pub fn vertex_normals_max(mesh: &TriMesh) -> Vec<Vec3> {
    let mut acc = vec![DVec3::ZERO; mesh.vertex_count()];
    for (f, t) in mesh.triangles().iter().enumerate() {
        let p = mesh.face_positions(f).map(|p| p.as_dvec3());
        for k in 0..3 {
            let e1 = p[(k + 1) % 3] - p[k];
            let e2 = p[(k + 2) % 3] - p[k];
            let d = e1.length_squared() * e2.length_squared();
            if d > 0.0 {
                acc[t[k] as usize] += e1.cross(e2) / d;
            }
        }
    }
    acc.iter()
        .map(|n| n.normalize_or_zero().as_vec3())
        .collect()
}

/// How a face's area is split among its corners.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum VertexArea {
    /// One third of the face area per corner.
    Barycentric,
    /// Meyer et al. 2003 "mixed Voronoi" areas: the Voronoi region of the corner inside a
    /// non-obtuse triangle, `(‖e_ab‖² cot γ + ‖e_ac‖² cot β)/8`; in an obtuse triangle half the
    /// area to the obtuse corner and a quarter to each other one.
    #[default]
    MixedVoronoi,
}

/// Per-corner areas of every face, `[f][corner]`, split as `kind` says. The three sum to the
/// face area.
///
/// # Units
/// Square metres.
pub fn corner_areas(mesh: &TriMesh, kind: VertexArea) -> Vec<[f64; 3]> {
    (0..mesh.face_count())
        .map(|f| {
            let p = mesh.face_positions(f).map(|p| p.as_dvec3());
            let area = 0.5 * (p[1] - p[0]).cross(p[2] - p[0]).length();
            match kind {
                VertexArea::Barycentric => [area / 3.0; 3],
                VertexArea::MixedVoronoi => mixed_voronoi(p, area),
            }
        })
        .collect()
}

fn mixed_voronoi(p: [DVec3; 3], area: f64) -> [f64; 3] {
    // Edge opposite corner i.
    let e = [p[2] - p[1], p[0] - p[2], p[1] - p[0]];
    let l2 = e.map(|x| x.length_squared());
    // dot products at each corner (of the two edges leaving it)
    let d = [
        -e[2].dot(e[1]), // at corner 0: (p1−p0)·(p2−p0)
        -e[0].dot(e[2]),
        -e[1].dot(e[0]),
    ];
    if area <= 0.0 {
        return [0.0; 3];
    }
    if let Some(obtuse) = (0..3).find(|&i| d[i] < 0.0) {
        let mut w = [area / 4.0; 3];
        w[obtuse] = area / 2.0;
        return w;
    }
    // cot of angle at corner i = d[i] / (2·area)
    let cot = d.map(|x| x / (2.0 * area));
    [
        (l2[2] * cot[2] + l2[1] * cot[1]) / 8.0,
        (l2[0] * cot[0] + l2[2] * cot[2]) / 8.0,
        (l2[1] * cot[1] + l2[0] * cot[0]) / 8.0,
    ]
}

/// Per-vertex area: the sum of the vertex's corner areas (see [`VertexArea`]). Over the whole
/// mesh the vertex areas sum to the surface area.
///
/// # Units
/// Square metres.
pub fn vertex_areas(mesh: &TriMesh, kind: VertexArea) -> Vec<f32> {
    let mut acc = vec![0f64; mesh.vertex_count()];
    for (t, w) in mesh.triangles().iter().zip(corner_areas(mesh, kind)) {
        for k in 0..3 {
            acc[t[k] as usize] += w[k];
        }
    }
    acc.into_iter().map(|a| a as f32).collect()
}

/// Principal curvatures of every vertex.
///
/// Sign convention: curvature is positive where the surface bends away from its normal side
/// (a sphere with outward normals has `k_max = k_min = 1/R > 0`).
///
/// Directions are unoriented (`d ≡ −d`), unit, tangent to the surface (orthogonal to the
/// vertex normal) and orthogonal to each other. Vertices without faces get zeros.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PrincipalCurvatures {
    /// Larger principal curvature `k1` per vertex (1/m).
    pub k_max: Vec<f32>,
    /// Smaller principal curvature `k2` per vertex (1/m).
    pub k_min: Vec<f32>,
    /// Direction of `k_max` per vertex.
    pub dir_max: Vec<Vec3>,
    /// Direction of `k_min` per vertex (along a cylinder's axis, along the strands of a
    /// card-like hair surface).
    pub dir_min: Vec<Vec3>,
    /// The vertex normals used ([`vertex_normals_max`]).
    pub normals: Vec<Vec3>,
}

/// Re-expresses the tangent frame `(u, v)` (normal `u×v`) in the plane with normal `n_new`,
/// by the minimal rotation taking `u×v` to `n_new`.
fn rotate_frame(u: DVec3, v: DVec3, n_new: DVec3) -> (DVec3, DVec3) {
    let n_old = u.cross(v);
    let c = n_old.dot(n_new);
    if c <= -1.0 + 1e-12 {
        return (-u, -v);
    }
    let perp = n_new - c * n_old;
    let dperp = (n_old + n_new) / (1.0 + c);
    (u - dperp * u.dot(perp), v - dperp * v.dot(perp))
}

/// Re-expresses the second fundamental form `(ku, kuv, kv)` given in frame `(ou, ov)` in frame
/// `(nu, nv)` (first rotated into the old frame's plane).
fn project_tensor(ou: DVec3, ov: DVec3, k: [f64; 3], nu: DVec3, nv: DVec3) -> [f64; 3] {
    let (ru, rv) = rotate_frame(nu, nv, ou.cross(ov));
    let (u1, v1) = (ru.dot(ou), ru.dot(ov));
    let (u2, v2) = (rv.dot(ou), rv.dot(ov));
    [
        k[0] * u1 * u1 + k[1] * 2.0 * u1 * v1 + k[2] * v1 * v1,
        k[0] * u1 * u2 + k[1] * (u1 * v2 + u2 * v1) + k[2] * v1 * v2,
        k[0] * u2 * u2 + k[1] * 2.0 * u2 * v2 + k[2] * v2 * v2,
    ]
}

/// Solves the 3×3 symmetric system `a x = b` (Cramer's rule); `None` when singular.
fn solve3(a: [[f64; 3]; 3], b: [f64; 3]) -> Option<[f64; 3]> {
    let m = glam::DMat3::from_cols_array_2d(&a).transpose();
    let det = m.determinant();
    if det.abs() < 1e-300 || !det.is_finite() {
        return None;
    }
    let x = m.inverse() * DVec3::from(b);
    Some(x.to_array())
}

/// Principal curvatures and directions per vertex by Rusinkiewicz 2004 ("Estimating
/// curvatures and their derivatives on triangle meshes"): on every face, the second
/// fundamental form `II` (2×2, in a face tangent frame) is the least-squares solution of
/// `II · [e·u, e·v]ᵀ = [Δn·u, Δn·v]ᵀ` over the three edges `e` and the differences `Δn` of the
/// vertex normals along them; each face tensor is rotated into the tangent frame of its
/// corners and averaged with [`VertexArea::MixedVoronoi`] corner weights; the eigen pairs of
/// the averaged 2×2 tensor are `(k_max, dir_max)`, `(k_min, dir_min)`. Vertex normals are
/// [`vertex_normals_max`]: with area-weighted normals the `O(h)` normal error divided by the
/// `O(h)` edge length leaves an `O(1)` curvature error (≈ 7 % on icospheres at any resolution).
///
/// Accuracy: on a uniformly tessellated sphere, `k` within a few % of `1/R`; open boundaries
/// are less accurate (one-sided). Soups: faces with inconsistent winding corrupt their
/// vertices' normals and so their curvatures.
///
/// # Units
/// Curvatures in 1/m.
pub fn principal_curvatures(mesh: &TriMesh) -> PrincipalCurvatures {
    let n_vertex = vertex_normals_max(mesh);
    let nv = mesh.vertex_count();
    let pos: Vec<DVec3> = mesh.positions().iter().map(|p| p.as_dvec3()).collect();
    let nrm: Vec<DVec3> = n_vertex.iter().map(|n| n.as_dvec3()).collect();
    let tris = mesh.triangles();

    // Initial per-vertex tangent frames: u along an edge of some face, projected.
    let mut pu = vec![DVec3::ZERO; nv];
    for t in tris {
        for k in 0..3 {
            let v = t[k] as usize;
            if pu[v] == DVec3::ZERO {
                pu[v] = pos[t[(k + 1) % 3] as usize] - pos[v];
            }
        }
    }
    let mut pv = vec![DVec3::ZERO; nv];
    for v in 0..nv {
        let n = nrm[v];
        let u = (pu[v] - n * n.dot(pu[v])).normalize_or_zero();
        let u = if u == DVec3::ZERO {
            n.any_orthonormal_vector()
        } else {
            u
        };
        pu[v] = u;
        pv[v] = n.cross(u);
    }

    let weights = corner_areas(mesh, VertexArea::MixedVoronoi);
    let mut k_acc = vec![[0f64; 3]; nv];
    let mut w_acc = vec![0f64; nv];
    for (f, t) in tris.iter().enumerate() {
        let p = t.map(|i| pos[i as usize]);
        let n = t.map(|i| nrm[i as usize]);
        let e = [p[2] - p[1], p[0] - p[2], p[1] - p[0]];
        let fnrm = e[0].cross(e[1]).normalize_or_zero();
        if fnrm == DVec3::ZERO {
            continue;
        }
        let fu = e[0].normalize();
        let fv = fnrm.cross(fu);
        // Normal equations of the 6×3 least-squares problem.
        let mut ata = [[0f64; 3]; 3];
        let mut atb = [0f64; 3];
        for j in 0..3 {
            let dn = n[(j + 2) % 3] - n[(j + 1) % 3]; // along e[j] = p[j+2] − p[j+1]
            let (eu, ev) = (e[j].dot(fu), e[j].dot(fv));
            let (nu, nvv) = (dn.dot(fu), dn.dot(fv));
            // rows: [eu, ev, 0]·x = nu ; [0, eu, ev]·x = nvv
            for (row, rhs) in [([eu, ev, 0.0], nu), ([0.0, eu, ev], nvv)] {
                for a in 0..3 {
                    for b in 0..3 {
                        ata[a][b] += row[a] * row[b];
                    }
                    atb[a] += row[a] * rhs;
                }
            }
        }
        let Some(k) = solve3(ata, atb) else { continue };
        for c in 0..3 {
            let v = t[c] as usize;
            let w = weights[f][c];
            let kv = project_tensor(fu, fv, k, pu[v], pv[v]);
            for q in 0..3 {
                k_acc[v][q] += w * kv[q];
            }
            w_acc[v] += w;
        }
    }

    let mut out = PrincipalCurvatures {
        k_max: vec![0.0; nv],
        k_min: vec![0.0; nv],
        dir_max: vec![Vec3::ZERO; nv],
        dir_min: vec![Vec3::ZERO; nv],
        normals: n_vertex,
    };
    for v in 0..nv {
        if w_acc[v] <= 0.0 {
            continue;
        }
        let [a, b, c] = k_acc[v].map(|x| x / w_acc[v]);
        // Eigen decomposition of [[a, b], [b, c]].
        let mean = 0.5 * (a + c);
        let r = (0.25 * (a - c) * (a - c) + b * b).sqrt();
        let (k1, k2) = (mean + r, mean - r);
        // Eigenvector of k1: angle θ with tan 2θ = 2b / (a − c).
        let theta = 0.5 * (2.0 * b).atan2(a - c);
        let d1 = (pu[v] * theta.cos() + pv[v] * theta.sin()).normalize_or_zero();
        let d2 = nrm[v].cross(d1).normalize_or_zero();
        out.k_max[v] = k1 as f32;
        out.k_min[v] = k2 as f32;
        out.dir_max[v] = d1.as_vec3();
        out.dir_min[v] = d2.as_vec3();
    }
    out
}
