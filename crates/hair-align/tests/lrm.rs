//! The whole first stage on LRM-like inputs (hair-synth's `lrm` cases: the hm08 body with
//! hair, eyebrows, a beard, a shirt, floaters, fused into one soup or packed as nodes, painted
//! as a texture or vertex colours, in the frames, units and extents image-to-3D models use),
//! scored against their exact ground truth.

mod common;

use common::*;
use hair_align::{
    FromFullOptions, LandmarkInput, Similarity, SubtractOptions, hair_volume_from_full,
};
use hair_synth::lrm::{LrmAssets, LrmCase, Part, lrm_case, small_specs};

/// Face RMS of the found input → bust similarity against the truth (metres).
fn face_rms_lrm(bust: &hair_align::BustRef, case: &LrmCase, found: &Similarity) -> f64 {
    let t = case.input_from_bust;
    let truth = Similarity::new(t.scale, t.rotation, t.translation);
    face_rms(bust, &truth, found)
}

/// IoU of the found hair vertices with the true hair vertices. Skin within 5 mm of the bust's
/// scalp patch is left out: the skin texture paints stubble there, and a hair-coloured surface
/// lying on the scalp is short hair to any observer (it adds no volume to Ω either way).
fn hair_iou(found: &[bool], case: &LrmCase, bust: &hair_align::BustRef) -> f64 {
    let scalp = hair_mesh::MeshQuery::new(&bust.scalp_patch);
    let (mut inter, mut union) = (0usize, 0usize);
    for ((f, p), v) in found.iter().zip(&case.parts).zip(case.mesh.positions()) {
        if *p == Part::Skin {
            let b = case.input_from_bust.apply_inverse(v.as_dvec3()).as_vec3();
            if scalp.closest_point_within(b, 0.005).is_some() {
                continue;
            }
        }
        let t = *p == Part::Hair;
        inter += (*f && t) as usize;
        union += (*f || t) as usize;
    }
    inter as f64 / union.max(1) as f64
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
        let rms = face_rms_lrm(&bust, &case, &out.alignment.similarity);
        let iou = hair_iou(&out.region.hair, &case, &bust);
        let truth_m3 = case.volumes.hair_minus_bust_in_extent_m3;
        let vol = out.volume.volume_m3 / truth_m3;
        let beard_kept = out
            .region
            .hair
            .iter()
            .zip(&case.parts)
            .filter(|(h, p)| **h && matches!(p, Part::Beard | Part::Shirt | Part::Eyebrow))
            .count();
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
        if std::env::var_os("LRM_DETAIL").is_some() {
            // Where the errors are: per part, found-as-hair counts; missed hair by bust-frame
            // height band.
            let sim = out.alignment.similarity;
            let mut by_part = std::collections::BTreeMap::new();
            let mut missed = std::collections::BTreeMap::new();
            for ((h, p), v) in out
                .region
                .hair
                .iter()
                .zip(&case.parts)
                .zip(case.mesh.positions())
            {
                let e = by_part.entry(p.name()).or_insert((0usize, 0usize));
                e.0 += *h as usize;
                e.1 += 1;
                let q = sim.apply(*v);
                let y = (q.y * 20.0).floor() / 20.0;
                if *p == Part::Hair && !*h {
                    *missed.entry(format!("{y:.2}")).or_insert(0usize) += 1;
                }
                if *p != Part::Hair && *h {
                    *missed
                        .entry(format!(
                            "FP {} {y:.2} z{:.1}",
                            p.name(),
                            (q.z * 10.0).round() / 10.0
                        ))
                        .or_insert(0usize) += 1;
                }
            }
            eprintln!("  found-as-hair by part {by_part:?}\n  missed hair by y {missed:?}");
            if let Some(cols) = case.mesh.colors() {
                let mut acc = ([0f64; 3], 0usize);
                for ((h, p), c) in out.region.hair.iter().zip(&case.parts).zip(cols) {
                    if *h && *p == Part::Skin {
                        for k in 0..3 {
                            acc.0[k] += c[k] as f64;
                        }
                        acc.1 += 1;
                    }
                }
                eprintln!(
                    "  FP skin mean colour {:.2?} ({}), hair centroid {:.2?} skin centroid {:.2?}",
                    acc.0.map(|v| v / acc.1.max(1) as f64),
                    acc.1,
                    out.region.hair_colour,
                    out.region.skin_colour
                );
            }
        }
        if rms > 0.003 || iou < 0.9 || !(0.9..=1.1).contains(&vol) {
            failures.push(format!(
                "{id}: rms {:.2} mm, IoU {iou:.3}, volume ratio {vol:.3}",
                rms * 1e3
            ));
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn lrm_probe() {
    let Ok(only) = std::env::var("LRM_PROBE") else {
        return;
    };
    let bust = bust();
    let assets = LrmAssets::load(&fixtures()).expect("lrm assets");
    for (id, spec) in small_specs() {
        if !id.contains(&only) {
            continue;
        }
        let case = lrm_case(&assets, &spec).expect(&id);
        let (lo, hi) = case.mesh.bounding_box();
        let (welded, _) = hair_mesh::topology::weld_vertices(&case.mesh, 1e-5 * (hi - lo).length())
            .expect("weld");
        let f = hair_align::canonical_frame(&welded, &bust, &Default::default()).expect("frame");
        let t = case.input_from_bust;
        let truth = Similarity::new(t.scale, t.rotation, t.translation);
        eprintln!(
            "{id}: frame {} {} coarse rms {:.1} mm score {:.3}",
            f.up_axis,
            f.facing_axis,
            face_rms(&bust, &truth, &f.similarity) * 1e3,
            f.face_score
        );
        let coarse = f.similarity.apply_mesh(&welded);
        let (head, _) =
            hair_align::canonical::crop_below(&coarse, f.crop_below_y_m, &f.ignored_faces)
                .expect("crop");
        let r = hair_align::hair_region_seeded(
            &head,
            &hair_align::HairRegionOptions::default().with_weld_relative(0.0),
            hair_align::SkinSeeds::BustFrame(&bust),
        )
        .expect("region");
        eprintln!(
            "  region hair {:?} skin {:?} share {:.3}",
            r.hair_colour, r.skin_colour, r.share
        );
        let mut counts = std::collections::BTreeMap::new();
        for (p, c) in case
            .parts
            .iter()
            .zip(case.mesh.colors().map(|c| c.to_vec()).unwrap_or_default())
        {
            let e = counts.entry(p.name()).or_insert(([0f64; 3], 0usize));
            for k in 0..3 {
                e.0[k] += c[k] as f64;
            }
            e.1 += 1;
        }
        for (k, (s, n)) in counts {
            eprintln!(
                "  part {k}: {n} vertices, mean colour {:.2?}",
                s.map(|v| v / n as f64)
            );
        }
    }
}
