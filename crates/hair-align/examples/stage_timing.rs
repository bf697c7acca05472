//! Per-step timings of the whole stage on the ~1M-face GLB of `benches/align.rs`
//! (`cargo run --release -p hair-align --example stage_timing`).

use std::collections::HashMap;
use std::path::Path;
use std::time::Instant;

use glam::{DQuat, DVec3, Vec3};
use hair_align::{
    AlignOptions, BustRef, HairRegionOptions, LandmarkInput, Landmarks, Similarity,
    SubtractOptions, align_to_bust, hair_region, subtract_bust,
};
use hair_mesh::{TriMesh, Validation, VertexAttributes};

fn fixtures() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../fixtures"))
}

fn bust() -> BustRef {
    let d = fixtures().join("bust");
    let (m, _) = hair_mesh::io::read_mesh(&d.join("bust.obj"), Validation::Strict).expect("bust");
    let (s, _) = hair_mesh::io::read_mesh(&d.join("scalp.obj"), Validation::Strict).expect("scalp");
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
    let mut out = Vec::with_capacity(t.len() * 3 / 2);
    for (i, &[a, b, d]) in t.iter().enumerate() {
        if i % 4 == 0 {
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

fn main() {
    let bust = bust();
    let (glb, faces) = big_glb();
    let t = Instant::now();
    let (m, _) = hair_mesh::io::read_glb_from_slice(&glb, Validation::Clean).expect("decode");
    println!("{faces} faces; decode {:?}", t.elapsed());
    let t = Instant::now();
    let r = hair_region(&m, &HairRegionOptions::default()).expect("region");
    println!("region {:?} (share {:.3})", t.elapsed(), r.share);
    let t = Instant::now();
    let a =
        align_to_bust(&m, &r, &bust, LandmarkInput::None, &AlignOptions::default()).expect("align");
    println!("align {:?} (rms {:.3} mm)", t.elapsed(), a.rms_m * 1e3);
    let t = Instant::now();
    let (o, flipped) = hair_align::repair::orient_outward(&r.welded).expect("orient");
    println!("orient {:?} ({flipped} flipped)", t.elapsed());
    let t = Instant::now();
    let aligned = a.similarity.apply_mesh(&o);
    println!("apply {:?}", t.elapsed());
    let t = Instant::now();
    let aligned = hair_align::repair::cluster_vertices(&aligned, 0.0015).expect("cluster");
    println!(
        "cluster {:?} -> {} faces",
        t.elapsed(),
        aligned.face_count()
    );
    let t = Instant::now();
    let q = hair_mesh::MeshQuery::new(&aligned);
    println!("query build {:?}", t.elapsed());
    drop(q);
    let t = Instant::now();
    let v = subtract_bust(
        &aligned,
        &bust.mesh,
        &bust.scalp_patch,
        &SubtractOptions::default(),
    )
    .expect("subtract");
    println!(
        "subtract {:?} (volume {:.4} L, coverage {:.3}, omega faces {})",
        t.elapsed(),
        v.volume_m3 * 1e3,
        v.scalp_coverage,
        v.mesh.face_count()
    );
}
