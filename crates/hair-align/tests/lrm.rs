//! The whole first stage on LRM-like inputs (hair-synth's `lrm` cases: the hm08 body with
//! hair, eyebrows, a beard, a shirt, floaters, fused into one soup or packed as nodes, painted
//! as a texture or vertex colours, in the frames, units and extents image-to-3D models use),
//! scored against their exact ground truth.

use crate::common;
use common::*;
use hair_align::{FromFullOptions, LandmarkInput, SubtractOptions, hair_volume_from_full};
use hair_synth::lrm::{
    FirstStageScore, FrameTruth, LrmAssets, LrmCase, lrm_case, score_first_stage, small_specs,
};

/// Scores of a stage result on a case.
fn score(
    bust: &hair_align::BustRef,
    case: &LrmCase,
    out: &hair_align::FromFull,
) -> FirstStageScore {
    let a = out.alignment.similarity;
    let found = FrameTruth {
        scale: a.scale,
        rotation: a.rotation,
        translation: a.translation,
    };
    let face: Vec<glam::Vec3> = bust
        .face_vertices()
        .iter()
        .map(|&i| bust.mesh.positions()[i as usize])
        .collect();
    let scalp = hair_mesh::MeshQuery::new(&bust.scalp_patch);
    score_first_stage(
        case.truth(),
        case.mesh.positions(),
        &found,
        &out.region.hair,
        out.volume.volume_m3,
        &face,
        &scalp,
    )
    .expect("score")
}

#[test]
fn small_lrm_cases_align_and_find_the_hair() {
    let bust = bust();
    let assets = LrmAssets::load(&fixtures()).expect("lrm assets");
    let opts =
        FromFullOptions::default().with_subtract(SubtractOptions::default().with_voxel(0.004));
    let mut failures = Vec::new();
    for (id, spec) in small_specs() {
        let case = lrm_case(&assets, &spec).expect(&id);
        let out = match hair_volume_from_full(&case.mesh, &bust, LandmarkInput::None, &opts) {
            Ok(o) => o,
            Err(e) => {
                failures.push(format!("{id}: {e}"));
                continue;
            }
        };
        let sc = score(&bust, &case, &out);
        let (rms, iou, vol) = (sc.face_rms_m, sc.hair_iou, sc.omega_ratio);
        let truth_m3 = case.volumes.hair_minus_bust_in_extent_m3;
        let beard_kept = sc.kept_beard_shirt_brows;
        let f = out.frame.as_ref().expect("frame");
        eprintln!(
            "{id}: {} faces, up {} facing {} extent {:?}, face rms {:.2} mm, hair IoU {:.3}, Ω {:.3} L / true {:.3} L ({vol:.3}), beard/shirt/brow kept {beard_kept}, prior {:?}, cleanup {:?}",
            case.mesh.face_count(),
            f.up_axis,
            f.facing_axis,
            f.extent,
            rms * 1e3,
            iou,
            out.volume.volume_m3 * 1e3,
            truth_m3 * 1e3,
            out.prior,
            out.cleanup,
        );
        if rms > 0.003 || iou < 0.9 || !(0.9..=1.1).contains(&vol) {
            failures.push(format!(
                "{id}: rms {:.2} mm, IoU {iou:.3}, volume ratio {vol:.3}",
                rms * 1e3
            ));
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}
