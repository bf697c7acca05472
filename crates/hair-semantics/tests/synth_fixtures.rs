//! Ground-truth checks on the hair-synth fixtures (`fixtures/synth/<style>/`: the LRM-like
//! `full.glb`, six views with "perfect LMM" overlays, `gt.json`). The bust's scalp patch is the
//! scalp mesh; the surface has no scalp flags (full.glb is one surface).
//!
//! These tests run on `full.glb` directly (no Ω); per-vertex accuracy on Ω = full \ bust with
//! per-vertex ground truth is in the test kit's `tests/semantics.rs`.

use std::path::{Path, PathBuf};

use glam::Vec3;
use hair_mesh::io::read_mesh;
use hair_mesh::{TriMesh, Validation};
use hair_render::read_cameras_json;
use hair_semantics::parting::polyline_hausdorff;
use hair_semantics::{Region, SemanticsInput, SemanticsOptions, ViewInput, partition};
use image::RgbImage;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fixtures")
}

fn mesh(p: &Path) -> TriMesh {
    read_mesh(p, Validation::Clean).expect("mesh").0
}

fn run(
    style: &str,
) -> (
    TriMesh,
    hair_semantics::SurfacePartition,
    hair_synth::GtJson,
) {
    let dir = root().join("synth").join(style);
    let full = mesh(&dir.join("full.glb"));
    let scalp = mesh(&root().join("bust/scalp.obj"));
    let views = read_cameras_json(&dir.join("views/cameras.json")).expect("cameras");
    let load = |name: &str, kind: &str| -> Option<RgbImage> {
        image::open(dir.join(format!("views/{name}.{kind}.png")))
            .ok()
            .map(|i| i.to_rgb8())
    };
    let parting: Vec<Option<RgbImage>> = views.iter().map(|v| load(&v.name, "parting")).collect();
    let constrained: Vec<Option<RgbImage>> =
        views.iter().map(|v| load(&v.name, "constrained")).collect();
    let input = SemanticsInput {
        views: (0..views.len())
            .map(|k| ViewInput {
                view: &views[k],
                gbuffer: None,
                parting: parting[k].as_ref(),
                constrained: constrained[k].as_ref(),
            })
            .collect(),
        scalp_mesh: Some(&scalp),
        ..SemanticsInput::default()
    };
    let flags = vec![false; full.vertex_count()];
    let out = partition(&full, &flags, &input, &SemanticsOptions::default()).expect("partition");
    let gt: hair_synth::GtJson =
        serde_json::from_str(&std::fs::read_to_string(dir.join("gt.json")).unwrap()).unwrap();
    (full, out, gt)
}

#[test]
fn bob_parting_within_1cm_of_ground_truth() {
    let (_, out, gt) = run("bob");
    let gt_parting: Vec<Vec3> = gt.parting.unwrap().into_iter().map(Vec3::from).collect();
    assert!(gt_parting.len() >= 2);
    for pt in &out.partings {
        eprintln!(
            "parting: {} points, length {:.4}, ends {} {}",
            pt.scalp.len(),
            pt.length(),
            pt.scalp[0],
            pt.scalp[pt.scalp.len() - 1]
        );
    }
    eprintln!(
        "gt parting: {} points, ends {} {}",
        gt_parting.len(),
        gt_parting[0],
        gt_parting[gt_parting.len() - 1]
    );
    assert_eq!(out.partings.len(), 1, "{:?}", out.diagnostics);
    // The overlays show only the front part of the GT parting (the rest is hidden in these
    // 256² views): the symmetric Hausdorff distance is reported, the one-sided distance (every
    // fitted point to the GT curve) is asserted.
    let fitted = &out.partings[0].scalp;
    let h = polyline_hausdorff(fitted, &gt_parting);
    let one_sided = fitted
        .iter()
        .map(|&q| {
            gt_parting
                .iter()
                .map(|g| g.distance(q))
                .fold(f32::INFINITY, f32::min)
        })
        .fold(0.0f32, f32::max);
    eprintln!("bob parting: symmetric Hausdorff {h:.4} m, fitted to GT {one_sided:.4} m");
    assert!(one_sided < 0.01, "fitted to GT {one_sided} m");
    assert_eq!(out.group_count, 0);
}

#[test]
fn ponytail_has_one_constrained_region_at_the_tie() {
    let (full, out, gt) = run("ponytail");
    eprintln!("ponytail diagnostics {:?}", out.diagnostics);
    assert_eq!(out.group_count, 1);
    let tie = gt.params.tie.unwrap();
    let tail = gt.params.tail_length;
    let p = full.positions();
    let c: Vec<usize> = (0..p.len())
        .filter(|&v| matches!(out.regions[v], Region::Constrained { .. }))
        .collect();
    let near = c
        .iter()
        .filter(|&&v| p[v].distance(tie) <= tail + 0.03)
        .count();
    eprintln!(
        "constrained {} vertices, {near} within tail length of the tie",
        c.len()
    );
    assert!(near as f32 >= 0.95 * c.len() as f32);
    // The interface (where gathering meets the tail) lies near the tie.
    let iface = &out.interfaces[0].1;
    assert!(!iface.is_empty());
    let mean: f32 = iface
        .iter()
        .map(|&v| p[v as usize].distance(tie))
        .sum::<f32>()
        / iface.len() as f32;
    eprintln!(
        "interface {} vertices, mean distance to the tie {mean:.4} m",
        iface.len()
    );
    assert!(mean < 0.05, "{mean}");
}
