//! Diagnostics of the field accuracy on one generated style: oracle 2D (GT tangents projected)
//! lifted and aggregated, and per-view 2D errors of the estimators against the oracle.
//!
//! Run: `cargo run -p hair-field --example field_diag [style]`.

#[path = "../tests/common/mod.rs"]
mod common;

use common::*;
use hair_field::{OrientationOptions, estimate_orientation};
use hair_synth::{Reference, Style, SynthOptions};

fn main() {
    let style = std::env::args()
        .nth(1)
        .and_then(|a| Style::from_name(&a))
        .unwrap_or(Style::Ponytail);
    let case = hair_synth::generate(style, &SynthOptions::small()).expect("generate");
    let reference = Reference::from_case(&case);
    let scene = split_hair(&case.full);
    let views: Vec<_> = case.views.iter().map(|v| v.view.clone()).collect();
    let rendered = render(&scene, &views);
    let oracle: Vec<_> = rendered
        .iter()
        .map(|r| oracle_orientation(&scene, r, &reference))
        .collect();
    let f = field_from_orientations(&scene, &rendered, &oracle);
    let s = score(&scene.omega, &f, &reference);
    println!(
        "oracle 2D lifted: mean {:.2}° median {:.2}° over {}/{}",
        s.mean_deg, s.median_deg, s.observed, s.vertices
    );
    // Floor of any surface field: the GT tangent's angle to the surface's tangent plane.
    let nrm = hair_mesh::differential::vertex_normals(&scene.omega);
    let mut out_of_plane = Vec::new();
    let mut dist = Vec::new();
    let mut err_near = (0.0f64, 0usize);
    for (i, p) in scene.omega.positions().iter().enumerate() {
        if !f.observed[i] {
            continue;
        }
        let g = reference.nearest(*p).unwrap();
        out_of_plane.push(
            f64::from(g.tangent.dot(nrm[i]).abs())
                .min(1.0)
                .asin()
                .to_degrees(),
        );
        dist.push(f64::from(g.distance) * 1000.0);
        if g.distance < 0.004 {
            let c = f64::from(f.directions[i].dot(g.tangent).abs()).min(1.0);
            err_near.0 += c.acos().to_degrees();
            err_near.1 += 1;
        }
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    println!(
        "GT tangent vs surface tangent plane: mean {:.2}°; GT distance mean {:.1} mm; oracle error over vertices with GT < 4 mm: {:.2}° ({} vertices)",
        mean(&out_of_plane),
        mean(&dist),
        err_near.0 / err_near.1 as f64,
        err_near.1
    );
    for lim in [10.0, 20.0, 30.0] {
        let k = out_of_plane.iter().filter(|a| **a > lim).count();
        println!(
            "  out of plane > {lim}°: {:.1}% of vertices",
            100.0 * k as f64 / out_of_plane.len() as f64
        );
    }
    let gray: Vec<_> = case.views.iter().map(|v| Some(luma(&v.gray))).collect();
    for k in [7usize, 11, 15, 19, 25] {
        let o = OrientationOptions::default().with_structure_tensor(
            hair_field::StructureTensorOptions::default().with_kernel_size(k),
        );
        let f = field_from_images(&scene, &rendered, &gray, Prep::Direct, &o);
        let s = score(&scene.omega, &f, &reference);
        println!(
            "gray, kernel {k}: raw {:.2}° plane {:.2}°",
            s.mean_deg, s.plane_mean_deg
        );
    }
    let st = OrientationOptions::default();
    for (v, (r, o)) in case.views.iter().zip(rendered.iter().zip(&oracle)) {
        let g = estimate_orientation(&luma(&v.gray), Some(&r.mask), &st).unwrap();
        let (e, n) = angle_2d(&g, o, 0.0);
        let (e5, n5) = angle_2d(&g, o, 0.5);
        let dog =
            hair_field::classical_guidance(&luma(&v.render), Some(&r.mask), &Default::default())
                .unwrap();
        let d = estimate_orientation(&dog, Some(&r.mask), &st).unwrap();
        let (ed, _) = angle_2d(&d, o, 0.0);
        println!(
            "{:>10}: gray 2D err {e:.1}° over {n} px ({e5:.1}° over {n5} px with coherence ≥ 0.5); dog {ed:.1}°",
            v.view.name
        );
    }
}
