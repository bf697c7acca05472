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
