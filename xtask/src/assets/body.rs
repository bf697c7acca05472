//! The whole hm08 body (group `body`) with its UVs, for the LRM-like test inputs: metres, the
//! bust's frame, vertices split where the UV layout has seams; and the joint centres that the
//! LRM generator derives its crop heights from.

use std::collections::HashMap;

use glam::{DVec2, DVec3};

use super::bust::{DM_TO_M, base_in_metres};
use super::hm08::{self, GroupedObj};

/// The joints written to `body/body.json`: (key in the file, hm08 group).
pub const JOINTS: [(&str, &str); 22] = [
    ("head", "joint-head"),
    ("head_2", "joint-head-2"),
    ("neck", "joint-neck"),
    ("jaw", "joint-jaw"),
    ("mouth", "joint-mouth"),
    ("left_eye", "joint-l-eye"),
    ("right_eye", "joint-r-eye"),
    ("spine_1", "joint-spine-1"),
    ("spine_2", "joint-spine-2"),
    ("spine_3", "joint-spine-3"),
    ("spine_4", "joint-spine-4"),
    ("pelvis", "joint-pelvis"),
    ("left_clavicle", "joint-l-clavicle"),
    ("left_shoulder", "joint-l-shoulder"),
    ("left_elbow", "joint-l-elbow"),
    ("left_hand", "joint-l-hand"),
    ("right_shoulder", "joint-r-shoulder"),
    ("right_elbow", "joint-r-elbow"),
    ("right_hand", "joint-r-hand"),
    ("left_knee", "joint-l-knee"),
    ("left_ankle", "joint-l-ankle"),
    ("ground", "joint-ground"),
];

/// The body mesh: positions in metres, one UV per vertex (OBJ convention, v up).
pub struct Body {
    /// Vertex positions (metres), one per distinct (base.obj vertex, `vt`) pair, in order of
    /// first appearance in the `body` faces.
    pub positions: Vec<DVec3>,
    /// Texture coordinates, parallel to `positions`.
    pub uvs: Vec<DVec2>,
    /// Triangles (quads split on the shorter diagonal, as the bust's).
    pub triangles: Vec<[u32; 3]>,
    /// For each vertex, its base.obj vertex index.
    pub base_vertex: Vec<u32>,
    /// Distinct base.obj vertices used.
    pub base_vertices: usize,
    /// Quads of the group.
    pub quads: usize,
}

/// Builds the body from the parsed base mesh.
pub fn build(base: &GroupedObj) -> Result<Body, String> {
    let base_m = base_in_metres(base);
    let (faces, face_uvs) = base.group_with_uvs("body")?;
    let mut key_index: HashMap<(u32, u32), u32> = HashMap::new();
    let mut positions: Vec<DVec3> = Vec::new();
    let mut uvs: Vec<DVec2> = Vec::new();
    let mut base_vertex: Vec<u32> = Vec::new();
    let mut triangles = Vec::new();
    let mut quads = 0;
    for (fi, (f, fu)) in faces.iter().zip(face_uvs).enumerate() {
        if fu.len() != f.len() {
            return Err(format!(
                "base.obj group body: face {fi} has no texture coordinates"
            ));
        }
        quads += usize::from(f.len() == 4);
        let corners: Vec<u32> = f
            .iter()
            .zip(fu)
            .map(|(&v, &t)| {
                *key_index.entry((v, t)).or_insert_with(|| {
                    positions.push(base_m[v as usize]);
                    uvs.push(base.uvs[t as usize]);
                    base_vertex.push(v);
                    (positions.len() - 1) as u32
                })
            })
            .collect();
        triangles.extend(hm08::triangulate(&corners, &positions));
    }
    let mut distinct = base_vertex.clone();
    distinct.sort_unstable();
    distinct.dedup();
    Ok(Body {
        positions,
        uvs,
        triangles,
        base_vertex,
        base_vertices: distinct.len(),
        quads,
    })
}

/// Centroid (metres) of the vertices of each group of [`JOINTS`].
pub fn joints(base: &GroupedObj) -> Result<Vec<(&'static str, DVec3)>, String> {
    JOINTS
        .iter()
        .map(|&(key, group)| {
            let idx = base.group_vertices(group)?;
            if idx.is_empty() {
                return Err(format!("base.obj group {group} has no vertices"));
            }
            let s: DVec3 = idx.iter().map(|&i| base.positions[i as usize]).sum();
            Ok((key, s / idx.len() as f64 * DM_TO_M))
        })
        .collect()
}

/// Directions on the unit sphere (a Fibonacci lattice of `n` points).
fn sphere_directions(n: usize) -> Vec<glam::Vec3> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|i| {
            let z = 1.0 - (2.0 * i as f64 + 1.0) / n as f64;
            let r = (1.0 - z * z).sqrt();
            let phi = golden * i as f64;
            glam::DVec3::new(r * phi.cos(), r * phi.sin(), z).as_vec3()
        })
        .collect()
}

/// Number of ray directions of [`hidden_faces`] (of which about half face outward).
pub const HIDDEN_RAYS: usize = 48;
/// Rays stop after this distance.
///
/// # Units
/// Metres.
pub const HIDDEN_RAY_M: f32 = 0.08;
/// A face is hidden when at least this fraction of its outward rays hit the body.
pub const HIDDEN_FRACTION: f32 = 0.9;
/// A face whose texture is the red of the inner mouth and nostrils is hidden from this
/// fraction on (half-open cavities: the nostrils open downward, the mouth corners).
pub const HIDDEN_RED_FRACTION: f32 = 0.5;

/// The red of the inner surfaces in the skin texture (also the lips', which stay exposed: most
/// of their rays escape): `r − g > 0.4` and `r − b > 0.4` (sRGB in `[0, 1]`).
fn interior_red(c: [f32; 4]) -> bool {
    c[0] - c[1] > 0.4 && c[0] - c[2] > 0.4
}

/// Faces inside cavities (the eye sockets behind the eyelids, the mouth, the nostrils, deep
/// folds): of the [`HIDDEN_RAYS`] directions with `d·n > 0.15` (`n` the outward face normal),
/// cast from the centroid lifted 0.2 mm along `n`, at least [`HIDDEN_FRACTION`] hit the body
/// within [`HIDDEN_RAY_M`], or at least [`HIDDEN_RED_FRACTION`] where the texture at the
/// face's UV centroid is the inner red. Sorted face indices.
pub fn hidden_faces(mesh: &hair_mesh::TriMesh) -> Vec<u32> {
    let q = hair_mesh::MeshQuery::new(mesh);
    let dirs = sphere_directions(HIDDEN_RAYS);
    let mut rays = Vec::new();
    let mut owner = Vec::new();
    for f in 0..mesh.face_count() {
        let [a, b, c] = mesh.face_positions(f);
        let n = (b - a).cross(c - a).normalize_or_zero();
        let o = (a + b + c) / 3.0 + n * 2e-4;
        for d in &dirs {
            if d.dot(n) > 0.15 {
                rays.push((o, *d));
                owner.push(f as u32);
            }
        }
    }
    let hits = q.ray_hits(&rays, HIDDEN_RAY_M);
    let mut count = vec![(0u32, 0u32); mesh.face_count()];
    for (f, h) in owner.iter().zip(&hits) {
        let c = &mut count[*f as usize];
        c.0 += 1;
        c.1 += u32::from(h.is_some());
    }
    let red = |f: usize| -> bool {
        match (mesh.uvs(), mesh.texture()) {
            (Some(uvs), Some(t)) => {
                let tri = mesh.triangles()[f];
                let uv = (uvs[tri[0] as usize] + uvs[tri[1] as usize] + uvs[tri[2] as usize]) / 3.0;
                interior_red(t.sample(uv))
            }
            _ => false,
        }
    };
    count
        .iter()
        .enumerate()
        .filter(|&(f, &(n, hit))| {
            let frac = hit as f32 / n.max(1) as f32;
            n > 0 && (frac >= HIDDEN_FRACTION || (frac >= HIDDEN_RED_FRACTION && red(f)))
        })
        .map(|(f, _)| f as u32)
        .collect()
}
