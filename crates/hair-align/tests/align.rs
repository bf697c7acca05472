//! Alignment accuracy on the committed synth fixtures moved by random similarity transforms
//! (metamorphic: the truth is the transform itself).

mod common;

use common::*;
use hair_align::{AlignOptions, HairRegionOptions, LandmarkInput, align_to_bust, hair_region};

fn sweep(style: &str, seeds: std::ops::Range<u64>) -> Vec<f64> {
    let bust = bust();
    let full = fixture_full(style);
    let mut out = Vec::new();
    for seed in seeds {
        let t = random_similarity(seed);
        let moved = t.apply_mesh(&full);
        let region = hair_region(&moved, &HairRegionOptions::default()).expect("region");
        let a = align_to_bust(
            &moved,
            &region,
            &bust,
            LandmarkInput::None,
            &AlignOptions::default(),
        )
        .expect("align");
        let e = face_rms(&bust, &t, &a.similarity);
        eprintln!(
            "{style} seed {seed}: face rms {:.2} mm, icp rms {:.2} mm, inliers {:.3}, scale {:.3} (true {:.3}), its {}",
            e * 1e3,
            a.rms_m * 1e3,
            a.report.inlier_fraction,
            a.similarity.scale,
            1.0 / t.scale,
            a.iterations
        );
        out.push(e);
    }
    out
}

#[test]
fn ponytail_geometric_20_seeds_within_3mm() {
    let e = sweep("ponytail", 0..20);
    let worst = e.iter().cloned().fold(0.0, f64::max);
    assert!(worst <= 0.003, "worst face RMS {:.2} mm", worst * 1e3);
}
