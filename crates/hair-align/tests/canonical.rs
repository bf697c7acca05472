//! The canonical head frame on meshes written in the frames image-to-3D models use.

use crate::common;
use common::*;
use glam::{DMat3, DQuat, DVec3};
use hair_align::{CanonicalOptions, Similarity, canonical_frame};

/// `p_input = s·R·p_bust + t` for a convention given by where the bust's up (+Y) and facing
/// (+Z) go in the input frame, a tilt (degrees, about a fixed oblique axis), a scale and an
/// offset.
pub fn convention(
    up: DVec3,
    facing: DVec3,
    tilt_deg: f64,
    scale: f64,
    offset: DVec3,
) -> Similarity {
    let lateral = up.cross(facing);
    let r = DQuat::from_mat3(&DMat3::from_cols(lateral, up, facing));
    let tilt = DQuat::from_axis_angle(
        DVec3::new(0.6, 0.3, 0.74).normalize(),
        tilt_deg.to_radians(),
    );
    Similarity::new(scale, tilt * r, offset)
}

/// Frame conventions of image-to-3D models (name, up, facing, tilt degrees, input units per
/// metre).
const CONVENTIONS: [(&str, DVec3, DVec3, f64, f64); 6] = [
    ("y_up_face_pz", DVec3::Y, DVec3::Z, 0.0, 1.0),
    ("y_up_face_nz", DVec3::Y, DVec3::NEG_Z, 8.0, 1.0),
    ("z_up_face_ny", DVec3::Z, DVec3::NEG_Y, 12.0, 100.0),
    ("z_up_face_px", DVec3::Z, DVec3::X, 6.0, 2.2),
    ("y_up_face_px", DVec3::Y, DVec3::X, 10.0, 10.0),
    ("y_up_face_nx", DVec3::Y, DVec3::NEG_X, 15.0, 0.9),
];

#[test]
fn finds_the_frame_of_every_convention() {
    let bust = bust();
    let full = fixture_full("ponytail");
    let (welded, _) = hair_mesh::topology::weld_vertices(&full, 1e-6).expect("weld");
    for (name, up, facing, tilt, scale) in CONVENTIONS {
        let t = convention(up, facing, tilt, scale, DVec3::new(0.3, -1.0, 2.0) * scale);
        let moved = t.apply_mesh(&welded);
        let f = canonical_frame(&moved, &bust, &CanonicalOptions::default()).expect(name);
        let e = face_rms(&bust, &t, &f.similarity);
        eprintln!(
            "{name}: up {} facing {} scale err {:.3} face rms {:.2} mm, score {:.3} runner-up {:.3}, {} hyps, extent {:?}",
            f.up_axis,
            f.facing_axis,
            f.similarity.scale * scale,
            e * 1e3,
            f.face_score,
            f.runner_up_score,
            f.hypotheses,
            f.extent
        );
    }
}

#[test]
fn whole_stage_on_every_convention() {
    let bust = bust();
    let full = fixture_full("ponytail");
    let o = hair_align::FromFullOptions::default()
        .with_subtract(hair_align::SubtractOptions::default().with_voxel(0.006));
    for (name, up, facing, tilt, scale) in CONVENTIONS {
        let t = convention(up, facing, tilt, scale, DVec3::new(0.3, -1.0, 2.0) * scale);
        let moved = t.apply_mesh(&full);
        let tm = std::time::Instant::now();
        let f =
            hair_align::hair_volume_from_full(&moved, &bust, hair_align::LandmarkInput::None, &o)
                .expect(name);
        let e = face_rms(&bust, &t, &f.alignment.similarity);
        let fr = f.frame.as_ref().expect("frame");
        eprintln!(
            "{name}: coarse {:.2} mm, final {:.2} mm, vol {:.3} L, prior {:?}, cleanup {:?}, {:.2}s",
            face_rms(&bust, &t, &fr.similarity) * 1e3,
            e * 1e3,
            f.volume.volume_m3 * 1e3,
            f.prior,
            f.cleanup,
            tm.elapsed().as_secs_f32()
        );
    }
}

#[test]
fn timing_probe() {
    if std::env::var_os("CANON_TIME").is_none() {
        return;
    }
    let bust = bust();
    let full = fixture_full("ponytail");
    let (welded, _) = hair_mesh::topology::weld_vertices(&full, 1e-6).expect("weld");
    let t = convention(DVec3::Z, -DVec3::Y, 12.0, 100.0, DVec3::ZERO);
    let moved = t.apply_mesh(&welded);
    for _ in 0..3 {
        let tm = std::time::Instant::now();
        let f = canonical_frame(&moved, &bust, &CanonicalOptions::default()).expect("frame");
        eprintln!(
            "canonical {:.3}s ({} hyps)",
            tm.elapsed().as_secs_f32(),
            f.hypotheses
        );
    }
}

#[test]
fn random_similarities_probe() {
    if std::env::var_os("CANON_PROBE").is_none() {
        return;
    }
    let bust = bust();
    for style in ["ponytail", "bob"] {
        let full = fixture_full(style);
        let (welded, _) = hair_mesh::topology::weld_vertices(&full, 1e-6).expect("weld");
        let only: Option<u64> = std::env::var("CANON_SEED")
            .ok()
            .and_then(|s| s.parse().ok());
        for seed in 0..20u64 {
            if only.is_some_and(|o| o != seed) || (only.is_some() && style != "bob") {
                continue;
            }
            let t = random_similarity(seed);
            let moved = t.apply_mesh(&welded);
            match canonical_frame(&moved, &bust, &CanonicalOptions::default()) {
                Ok(f) => eprintln!(
                    "{style} {seed}: angle {:.1}°, up {} facing {}, coarse rms {:.1} mm, score {:.3}/{:.3}",
                    t.angle().to_degrees(),
                    f.up_axis,
                    f.facing_axis,
                    face_rms(&bust, &t, &f.similarity) * 1e3,
                    f.face_score,
                    f.runner_up_score
                ),
                Err(e) => eprintln!(
                    "{style} {seed}: angle {:.1}° ERROR {e}",
                    t.angle().to_degrees()
                ),
            }
        }
    }
}
