//! Every ground-truth style of hair-synth (the outline-changing ones included: spikes, an afro
//! volume, locks framing the face) through the whole first stage with the defaults: the frame,
//! the hair region and the alignment must survive hair that changes the head's outline. Face
//! RMS ≤ 1 mm (measured 0.14–0.26 mm); hair-vertex IoU ≥ 0.78 (measured 0.82–0.87 on the long
//! styles, whose thin layer of hair lying on the shoulders within the shirt thickness of the
//! bust reads as a shirt; ≥ 0.96 on the others).

use crate::common;
use common::*;
use glam::{DMat3, DQuat, DVec3};
use hair_align::{
    FromFullOptions, LandmarkInput, Similarity, SubtractOptions, hair_volume_from_full,
};

#[test]
fn every_style_aligns_within_a_millimetre() {
    let bust = bust();
    let opts =
        FromFullOptions::default().with_subtract(SubtractOptions::default().with_voxel(0.006));
    // A +Z-up, −Y-facing frame in centimetres, tilted 9°: the styles are also moved out of the
    // bust frame, so the frame search runs for real.
    let r = DQuat::from_mat3(&DMat3::from_cols(DVec3::X, DVec3::Z, -DVec3::Y));
    let tilt = DQuat::from_axis_angle(DVec3::new(0.3, 0.5, 0.81).normalize(), 9f64.to_radians());
    let t = Similarity::new(100.0, tilt * r, DVec3::new(3.0, -40.0, 120.0));
    let mut failures = Vec::new();
    for style in hair_synth::Style::EVERY {
        let case = hair_synth::generate(style, &hair_synth::SynthOptions::small()).expect("synth");
        let truth = truth(&case.full);
        match hair_volume_from_full(&t.apply_mesh(&case.full), &bust, LandmarkInput::None, &opts) {
            Err(e) => failures.push(format!("{}: {e}", style.name())),
            Ok(out) => {
                let e = face_rms(&bust, &t, &out.alignment.similarity);
                let (mut inter, mut union) = (0usize, 0usize);
                for (f, h) in out.region.hair.iter().zip(&truth) {
                    inter += (*f && *h) as usize;
                    union += (*f || *h) as usize;
                }
                let iou = inter as f64 / union.max(1) as f64;
                eprintln!(
                    "{}: face RMS {:.3} mm, hair IoU {iou:.3}, frame score {:.3}",
                    style.name(),
                    e * 1e3,
                    out.frame.as_ref().map_or(0.0, |f| f.face_score)
                );
                if e > 0.001 || iou < 0.78 {
                    failures.push(format!(
                        "{}: face RMS {:.3} mm, IoU {iou:.3}",
                        style.name(),
                        e * 1e3
                    ));
                }
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}
