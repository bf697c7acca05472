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
