//! Benchmark of the whole `hair-align` stage on a ~1M-face GLB: the committed ponytail fixture
//! (`fixtures/synth/ponytail/full.glb`, ~50k faces, vertex-coloured) moved by a similarity
//! (scale 1.3, ~15° tilt, 2 m offset) and upsampled by two rounds of midpoint subdivision
//! (×16) plus centroid splits (1 face → 3) of an even spread of faces to ~1.0M faces, encoded
//! as GLB bytes in setup. Each iteration: GLB decode → hair region (parallel weld, 2-means,
//! components) → alignment (no landmarks: 27 bounding-box starts + ICP, then the geometric
//! landmark detector's start) → orientation repair → vertex clustering (0.5 voxel) →
//! `Ω = aligned full \ bust` on the hair region's box (3 mm voxels) with scalp labels and
//! coverage. Also the stages alone (region; align) on the decoded mesh. Group `align_lrm`: the
//! same stage on hair-synth's ~1.07M-face textured LRM-like half body, and its canonical frame
//! alone.

#![allow(missing_docs)] // criterion_group! generates an undocumented `pub fn benches`.

use hair_testkit::fixtures::fixtures;
use std::collections::HashMap;
use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use glam::{DQuat, DVec3, Vec3};
use hair_align::{
    AlignOptions, BustRef, FromFullOptions, HairRegionOptions, LandmarkInput, Landmarks,
    Similarity, align_to_bust, hair_region, hair_volume_from_full,
};
use hair_mesh::{TriMesh, Validation, VertexAttributes};

fn bust() -> BustRef {
    let d = fixtures().join("bust");
    let (m, s) = hair_testkit::fixtures::bust();
    let l = Landmarks::from_json(&std::fs::read_to_string(d.join("landmarks.json")).expect("lm"))
        .expect("landmarks");
    BustRef::new(m, s, l)
}

/// Midpoint subdivision (each face → 4), colours averaged at the midpoints.
fn subdivide(p: &mut Vec<Vec3>, c: &mut Vec<[f32; 4]>, t: &[[u32; 3]]) -> Vec<[u32; 3]> {
    let mut mid: HashMap<(u32, u32), u32> = HashMap::with_capacity(t.len() * 2);
    let mut m = |a: u32, b: u32, p: &mut Vec<Vec3>, c: &mut Vec<[f32; 4]>| {
        *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
            p.push(0.5 * (p[a as usize] + p[b as usize]));
            let (ca, cb) = (c[a as usize], c[b as usize]);
            c.push(std::array::from_fn(|k| 0.5 * (ca[k] + cb[k])));
            (p.len() - 1) as u32
        })
    };
    let mut out = Vec::with_capacity(t.len() * 4);
    for &[a, b, d] in t {
        let (ab, bd, da) = (m(a, b, p, c), m(b, d, p, c), m(d, a, p, c));
        out.extend([[a, ab, da], [ab, b, bd], [da, bd, d], [ab, bd, da]]);
    }
    out
}

fn big_glb() -> (Vec<u8>, usize) {
    let (full, _) = hair_mesh::io::read_mesh(
        &fixtures().join("synth/ponytail/full.glb"),
        Validation::Clean,
    )
    .expect("fixture");
    let sim = Similarity::new(
        1.3,
        DQuat::from_euler(glam::EulerRot::XYZ, 0.2, -0.15, 0.1),
        DVec3::new(2.0, -1.0, 0.5),
    );
    let full = sim.apply_mesh(&full);
    let mut p = full.positions().to_vec();
    let mut c = full.colors().expect("vertex colours").to_vec();
    let mut t = full.triangles().to_vec();
    for _ in 0..2 {
        t = subdivide(&mut p, &mut c, &t);
    }
    // Centroid splits (+2 faces each) on an even spread of faces up to ~1.0M faces.
    const TARGET: usize = 1_000_000;
    let split = (TARGET.saturating_sub(t.len()) / 2).min(t.len());
    let mut out = Vec::with_capacity(t.len() + 2 * split);
    let mut acc = 0usize;
    for &[a, b, d] in &t {
        acc += split;
        if acc >= t.len() {
            acc -= t.len();
            let g = (p[a as usize] + p[b as usize] + p[d as usize]) / 3.0;
            let cc: [f32; 4] = std::array::from_fn(|k| {
                (c[a as usize][k] + c[b as usize][k] + c[d as usize][k]) / 3.0
            });
            p.push(g);
            c.push(cc);
            let e = (p.len() - 1) as u32;
            out.extend([[a, b, e], [b, d, e], [d, a, e]]);
        } else {
            out.push([a, b, d]);
        }
    }
    let faces = out.len();
    let attrs = VertexAttributes {
        colors: Some(c),
        ..Default::default()
    };
    let (m, _) = TriMesh::with_attributes(p, out, attrs, Validation::Clean).expect("mesh");
    (hair_mesh::io::write_glb_to_vec(&m).expect("glb"), faces)
}

fn bench(c: &mut Criterion) {
    let bust = bust();
    let (glb, faces) = big_glb();
    let decoded = hair_mesh::io::read_glb_from_slice(&glb, Validation::Clean)
        .expect("decode")
        .0;
    eprintln!(
        "align bench input: {faces} faces, {} vertices, {:.1} MB GLB",
        decoded.vertex_count(),
        glb.len() as f64 / 1e6
    );
    let mut group = c.benchmark_group("align");
    group.sample_size(10);
    let opts = FromFullOptions::default();
    group.bench_function(format!("whole_stage_glb_{}k_faces", faces / 1000), |b| {
        b.iter(|| {
            let (m, _) = hair_mesh::io::read_glb_from_slice(black_box(&glb), Validation::Clean)
                .expect("decode");
            let out = hair_volume_from_full(&m, &bust, LandmarkInput::None, &opts).expect("stage");
            black_box(out.volume.volume_m3)
        })
    });
    let region = hair_region(&decoded, &HairRegionOptions::default()).expect("region");
    group.bench_function("hair_region_1m_faces", |b| {
        b.iter(|| {
            black_box(
                hair_region(&decoded, &HairRegionOptions::default())
                    .expect("region")
                    .share,
            )
        })
    });
    group.bench_function("align_to_bust_1m_faces", |b| {
        b.iter(|| {
            black_box(
                align_to_bust(
                    &decoded,
                    &region,
                    &bust,
                    LandmarkInput::None,
                    &AlignOptions::default(),
                )
                .expect("align")
                .rms_m,
            )
        })
    });
    group.finish();
}

/// The first stage on a real-like image-to-3D mesh: hair-synth's ~1.07M-face textured half
/// body (`lrm::million_face_spec`: long01 hair, +Z up facing −Y, centimetres, 8° tilt), decoded
/// from its GLB bytes. Canonical frame (symmetry, width profile, ICP-verified hypotheses) →
/// crop → hair region → bust ICP → scalp prior on the whole mesh → Ω with its clean-up; and
/// the canonical frame alone.
fn bench_lrm(c: &mut Criterion) {
    let bust = bust();
    let assets = hair_synth::lrm::LrmAssets::load(&fixtures()).expect("lrm assets");
    let (id, spec) = hair_synth::lrm::million_face_spec();
    let case = hair_synth::lrm::lrm_case(&assets, &spec).expect("1M case");
    let decoded = hair_mesh::io::read_glb_from_slice(&case.glb, Validation::Clean)
        .expect("decode")
        .0;
    eprintln!(
        "align bench LRM input {id}: {} faces, {} vertices, {:.1} MB GLB",
        decoded.face_count(),
        decoded.vertex_count(),
        case.glb.len() as f64 / 1e6
    );
    let mut group = c.benchmark_group("align_lrm");
    group.sample_size(10);
    let opts = FromFullOptions::default();
    group.bench_function("whole_stage_half_body_1m_faces", |b| {
        b.iter(|| {
            let out =
                hair_volume_from_full(&decoded, &bust, LandmarkInput::None, &opts).expect("stage");
            black_box(out.volume.volume_m3)
        })
    });
    let (lo, hi) = decoded.bounding_box();
    let (welded, _) =
        hair_mesh::topology::weld_vertices(&decoded, 1e-5 * (hi - lo).length()).expect("weld");
    group.bench_function("canonical_frame_half_body_1m_faces", |b| {
        b.iter(|| {
            black_box(
                hair_align::canonical_frame(&welded, &bust, &Default::default())
                    .expect("frame")
                    .face_score,
            )
        })
    });
    group.finish();
}

criterion_group!(benches, bench, bench_lrm);
criterion_main!(benches);
