//! The curl estimate on hair-synth ground truth: the curly style (helices of 18 mm period,
//! 6 mm radius, ±15 % / ±30 % per strand) and a straight one, at the 512² views the estimator
//! works at, from the perfect LMM gray.

use hair_field::{CurlField, CurlOptions, CurlParams, CurlView, ImageF32, view_curl_samples};
use hair_synth::{Style, SynthOptions};

use hair_testkit::field::{render, split_hair};

/// Medians over Ω's vertices of the curl field, and the share with a radius ≥ 0.5 mm.
fn estimate(style: Style) -> (f32, f32, f32) {
    let opts = SynthOptions::medium()
        .with_view_size(512)
        .with_strands(8000);
    let case = hair_synth::generate(style, &opts).expect("generate");
    let scene = split_hair(&case.full);
    let views: Vec<_> = case.views.iter().map(|v| v.view.clone()).collect();
    let rendered = render(&scene, &views);
    let nf = scene.omega.face_count();
    let co = CurlOptions::default();
    let mut samples = Vec::new();
    for (r, v) in rendered.iter().zip(&case.views) {
        let gray = ImageF32::from_dynamic(&image::DynamicImage::ImageRgb8(v.gray.clone()));
        let view = CurlView {
            name: &r.view.name,
            camera: &r.view.camera,
            gbuffer: &r.g,
            guidance: &gray,
            hair_faces: nf,
        };
        samples.extend(view_curl_samples(&view, &co).expect("curl samples"));
    }
    let (lo, hi) = scene.omega.bounding_box();
    let field = CurlField::from_samples(&samples, lo, hi, &co).expect("field");
    let at: Vec<CurlParams> = scene
        .omega
        .positions()
        .iter()
        .map(|&p| field.at(p))
        .collect();
    let curled: Vec<&CurlParams> = at
        .iter()
        .filter(|c| c.period_m > 0.0 && c.amplitude_m >= 5e-4)
        .collect();
    let median = |mut v: Vec<f32>| {
        v.sort_by(f32::total_cmp);
        v.get(v.len() / 2).copied().unwrap_or(0.0)
    };
    (
        median(curled.iter().map(|c| c.period_m).collect()),
        median(curled.iter().map(|c| c.amplitude_m).collect()),
        curled.len() as f32 / at.len() as f32,
    )
}

#[test]
fn curly_period_and_radius_from_the_gray() {
    let (period, amplitude, share) = estimate(Style::Curly);
    eprintln!("curly: period {period} m, radius {amplitude} m, curled share {share}");
    // Measured: period 20.7 mm (truth 18), radius 3.7 mm (truth 6), 80 % of Ω curled.
    assert!(share > 0.7, "curled share {share}");
    assert!((period / 0.018 - 1.0).abs() < 0.2, "period {period}");
    assert!(
        amplitude > 0.003 && amplitude < 0.0078,
        "radius {amplitude}"
    );
}

#[test]
fn straight_hair_has_no_curl() {
    let (_, amplitude, share) = estimate(Style::LongStraight);
    eprintln!("long straight: radius {amplitude} m, curled share {share}");
    // Measured: none (its tiles' curled share is far below the whole-hair gate).
    assert_eq!(share, 0.0, "curled share {share}");
}
