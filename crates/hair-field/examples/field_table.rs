//! Accuracy table of the direction field on hair-synth ground truth: per style (8 styles,
//! generated with `SynthOptions::small()`) × cue, `raw / plane`: the mean unoriented angle in
//! degrees between observed vertex directions and the nearest GT tangent (raw), and the same
//! against that tangent projected onto Ω's tangent plane (plane); and the observed fraction.
//! The `oracle` column lifts the GT tangents themselves (projected into each view): the floor
//! that lifting, aggregation and the metric set.
//!
//! Cues: `gray` (perfect LMM-style guidance, structure tensor), `gray-gabor` (same images,
//! Gabor bank), `blur_noise` / `wrong_orient` / `missing_view` (the degraded gray sets),
//! `dog` (difference of Gaussians + local contrast of the untextured render), `curvature`
//! (minimum principal curvature direction of Ω).
//!
//! Run: `cargo run -p hair-field --example field_table [style ...]`.

#[path = "../tests/common/mod.rs"]
mod common;

use std::time::Instant;

use common::{Prep, field_from_images, luma, render, score, split_hair};
use hair_field::{GaborOptions, OrientationMethod, OrientationOptions, curvature_field};
use hair_synth::{Reference, Style, SynthOptions};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let styles: Vec<Style> = if args.is_empty() {
        Style::ALL.to_vec()
    } else {
        args.iter()
            .map(|a| Style::from_name(a).unwrap_or_else(|| panic!("unknown style {a}")))
            .collect()
    };
    let st = OrientationOptions::default();
    let gabor = OrientationOptions::default()
        .with_method(OrientationMethod::Gabor)
        .with_gabor(GaborOptions::default());
    println!(
        "| style | oracle | gray | gray-gabor | blur_noise | wrong_orient | missing_view | dog | curvature | observed |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for style in styles {
        let t0 = Instant::now();
        let case = hair_synth::generate(style, &SynthOptions::small()).expect("generate");
        let t_gen = t0.elapsed().as_secs_f64();
        let reference = Reference::from_case(&case);
        let scene = split_hair(&case.full);
        let views: Vec<_> = case.views.iter().map(|v| v.view.clone()).collect();
        let rendered = render(&scene, &views);
        let gray: Vec<_> = case.views.iter().map(|v| Some(luma(&v.gray))).collect();
        let renders: Vec<_> = case.views.iter().map(|v| Some(luma(&v.render))).collect();
        let mut cells = Vec::new();
        let oracle: Vec<_> = rendered
            .iter()
            .map(|r| common::oracle_orientation(&scene, r, &reference))
            .collect();
        let cell = |s: common::Score| format!("{:.1} / {:.1}", s.mean_deg, s.plane_mean_deg);
        let f = common::field_from_orientations(&scene, &rendered, &oracle);
        cells.push(cell(score(&scene.omega, &f, &reference)));
        let f = field_from_images(&scene, &rendered, &gray, Prep::Direct, &st);
        let s_gray = score(&scene.omega, &f, &reference);
        cells.push(cell(s_gray));
        let t1 = Instant::now();
        let f = field_from_images(&scene, &rendered, &gray, Prep::Direct, &gabor);
        let t_gabor = t1.elapsed().as_secs_f64();
        cells.push(cell(score(&scene.omega, &f, &reference)));
        let degraded = hair_synth::render::degraded_sets(&case);
        for kind in ["blur_noise", "wrong_orientation", "missing_view"] {
            let (_, set) = degraded
                .iter()
                .find(|(k, _)| *k == kind)
                .expect("degraded kind");
            let imgs: Vec<_> = case
                .views
                .iter()
                .map(|v| {
                    set.iter()
                        .find(|d| d.view.name == v.view.name)
                        .map(|d| luma(&d.gray))
                })
                .collect();
            let f = field_from_images(&scene, &rendered, &imgs, Prep::Direct, &st);
            cells.push(cell(score(&scene.omega, &f, &reference)));
        }
        let f = field_from_images(&scene, &rendered, &renders, Prep::Dog, &st);
        cells.push(cell(score(&scene.omega, &f, &reference)));
        let f = curvature_field(&scene.omega);
        cells.push(cell(score(&scene.omega, &f, &reference)));
        println!(
            "| {} | {} | {}/{} |",
            style.name(),
            cells.join(" | "),
            s_gray.observed,
            s_gray.vertices
        );
        eprintln!(
            "{}: generate {t_gen:.1} s, gabor field {t_gabor:.1} s, total {:.1} s",
            style.name(),
            t0.elapsed().as_secs_f64()
        );
    }
}
