//! Shared helpers of the hair-align tests: the bundled bust, the committed synth fixtures,
//! random similarity transforms and the error on the bust's face vertices.
#![allow(dead_code)]

use std::path::PathBuf;

use glam::{DQuat, DVec3};
use hair_align::{BustRef, Landmarks, Similarity};
use hair_mesh::{TriMesh, Validation};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;

pub fn fixtures() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fixtures")
}

pub fn bust() -> BustRef {
    let dir = fixtures().join("bust");
    let (mesh, _) =
        hair_mesh::io::read_mesh(&dir.join("bust.obj"), Validation::Strict).expect("bust");
    let (scalp, _) =
        hair_mesh::io::read_mesh(&dir.join("scalp.obj"), Validation::Strict).expect("scalp");
    let lm =
        Landmarks::from_json(&std::fs::read_to_string(dir.join("landmarks.json")).expect("lm"))
            .expect("landmarks");
    BustRef::new(mesh, scalp, lm)
}

pub fn fixture_full(style: &str) -> TriMesh {
    let p = fixtures().join("synth").join(style).join("full.glb");
    hair_mesh::io::read_mesh(&p, Validation::Clean)
        .expect("full.glb")
        .0
}

/// Truth per vertex: the vertex colour is nearer the synth hair colour than the skin colour.
pub fn truth(mesh: &TriMesh) -> Vec<bool> {
    let h = hair_synth::envelope::HAIR_COLOR;
    let s = hair_synth::envelope::SKIN_COLOR;
    let d = |a: &[f32; 4], b: &[f32; 4]| (0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f32>();
    mesh.colors()
        .expect("vertex colours")
        .iter()
        .map(|c| d(c, &h) < d(c, &s))
        .collect()
}

/// A random similarity: scale log-uniform in [0.5, 2], Euler angles uniform in ±20° about each
/// axis, translation uniform in ±5 m per axis.
pub fn random_similarity(seed: u64) -> Similarity {
    let mut rng = Pcg64::seed_from_u64(seed);
    let s = (rng.random_range(-1.0f64..1.0) * std::f64::consts::LN_2).exp();
    let a = 20f64.to_radians();
    let r = DQuat::from_euler(
        glam::EulerRot::XYZ,
        rng.random_range(-a..a),
        rng.random_range(-a..a),
        rng.random_range(-a..a),
    );
    let t = DVec3::new(
        rng.random_range(-5.0..5.0),
        rng.random_range(-5.0..5.0),
        rng.random_range(-5.0..5.0),
    );
    Similarity::new(s, r, t)
}

/// RMS over the bust's face vertices `v` of `|A(T(v)) − v|` (metres).
pub fn face_rms(bust: &BustRef, moved_by: &Similarity, aligned_by: &Similarity) -> f64 {
    let face = bust.face_vertices();
    let p = bust.mesh.positions();
    let s: f64 = face
        .iter()
        .map(|&i| {
            let v = p[i as usize].as_dvec3();
            (aligned_by.apply_f64(moved_by.apply_f64(v)) - v).length_squared()
        })
        .sum();
    (s / face.len().max(1) as f64).sqrt()
}

/// The same mesh with its vertex colours baked into a UV texture (one texel per vertex, UVs at
/// texel centres) and the vertex colours removed.
pub fn bake_texture(mesh: &TriMesh) -> TriMesh {
    let n = mesh.vertex_count();
    let w = (n as f64).sqrt().ceil() as u32;
    let h = (n as u32).div_ceil(w);
    let mut rgba = vec![0u8; (w * h * 4) as usize];
    let cols = mesh.colors().expect("vertex colours");
    let mut uvs = Vec::with_capacity(n);
    for (i, c) in cols.iter().enumerate() {
        let (x, y) = (i as u32 % w, i as u32 / w);
        for k in 0..4 {
            rgba[((y * w + x) * 4 + k) as usize] =
                (c[k as usize].clamp(0.0, 1.0) * 255.0).round() as u8;
        }
        // Row 0 is the top: v = 1 − (y + ½)/h.
        uvs.push(glam::Vec2::new(
            (x as f32 + 0.5) / w as f32,
            1.0 - (y as f32 + 0.5) / h as f32,
        ));
    }
    let attrs = hair_mesh::VertexAttributes {
        uvs: Some(uvs),
        texture: Some(hair_mesh::Texture {
            width: w,
            height: h,
            rgba,
        }),
        ..Default::default()
    };
    TriMesh::with_attributes(
        mesh.positions().to_vec(),
        mesh.triangles().to_vec(),
        attrs,
        Validation::Strict,
    )
    .expect("textured")
    .0
}

/// A soup of `mesh`: every face with its own three vertices (colours copied), every third face
/// flipped, and the faces within `hole_radius` of `holes` random vertices removed.
pub fn soup(mesh: &TriMesh, seed: u64, holes: usize, hole_radius: f32) -> TriMesh {
    let mut rng = Pcg64::seed_from_u64(seed);
    let p = mesh.positions();
    let centres: Vec<glam::Vec3> = (0..holes)
        .map(|_| p[rng.random_range(0..p.len())])
        .collect();
    let cols = mesh.colors();
    let (mut pos, mut tri, mut col) = (Vec::new(), Vec::new(), Vec::new());
    for (f, t) in mesh.triangles().iter().enumerate() {
        let c = (p[t[0] as usize] + p[t[1] as usize] + p[t[2] as usize]) / 3.0;
        if centres.iter().any(|h| (c - *h).length() < hole_radius) {
            continue;
        }
        let b = pos.len() as u32;
        for &i in t {
            pos.push(p[i as usize]);
            if let Some(cs) = cols {
                col.push(cs[i as usize]);
            }
        }
        tri.push(if f % 3 == 0 {
            [b, b + 2, b + 1]
        } else {
            [b, b + 1, b + 2]
        });
    }
    let attrs = hair_mesh::VertexAttributes {
        colors: cols.map(|_| col),
        ..Default::default()
    };
    TriMesh::with_attributes(pos, tri, attrs, Validation::Strict)
        .expect("soup")
        .0
}

/// Share of vertices where `a` and `b` agree.
pub fn agreement(a: &[bool], b: &[bool]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).filter(|(x, y)| x == y).count() as f64 / a.len().max(1) as f64
}
