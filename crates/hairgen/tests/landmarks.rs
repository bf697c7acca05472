//! The landmark-detector path of the alignment: a detector's 2D answer on the input's front view
//! becomes view landmarks, the alignment uses them, and bad answers are reported, not fatal.

use std::path::PathBuf;

use hairgen::align::{LandmarkInput, Similarity};
use hairgen::models::{build_landmarks, detect_mesh_landmarks, parse_landmarks};
use hairgen::{BustTemplate, Config};

fn fixture_full() -> hairgen::mesh::TriMesh {
    let p =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/synth/ponytail/full.glb");
    hairgen::mesh::io::read_mesh(&p, hairgen::mesh::Validation::Clean)
        .expect("fixture reads")
        .0
}

fn write_json(dir: &tempfile::TempDir, text: &str) -> String {
    let p = dir.path().join("landmarks.json");
    std::fs::write(&p, text).unwrap();
    format!("replay:{}", p.display())
}

#[test]
fn detector_landmarks_drive_the_alignment() {
    let bust = BustTemplate::bundled().unwrap();
    let t = Similarity::new(
        1.4,
        glam::DQuat::from_euler(glam::EulerRot::YXZ, 0.15, -0.1, 0.05),
        glam::DVec3::new(0.3, -1.2, 0.4),
    );
    let moved = t.apply_mesh(&fixture_full());
    // The true landmarks (bust frame) carried to the moved input and projected into its front
    // view: what a perfect detector would answer.
    let (lo, hi) = moved.bounding_box();
    let size = 256;
    let front = hairgen::render::standard_views(
        lo,
        hi,
        &hairgen::render::ViewOptions::default().with_size(size),
    )
    .unwrap()
    .into_iter()
    .find(|v| v.name == "front")
    .unwrap();
    let names = ["left_eye", "right_eye", "nose_tip", "chin"];
    let mut json = serde_json::Map::new();
    for (name, p) in names.iter().zip(bust.landmarks.as_array()) {
        let (px, _) = front.camera.project(t.apply(p.unwrap())).unwrap();
        json.insert(name.to_string(), serde_json::json!([px.x, px.y]));
    }
    json.insert("left_ear".into(), serde_json::json!([10.0, 10.0]));
    let dir = tempfile::tempdir().unwrap();
    let spec = write_json(&dir, &serde_json::Value::Object(json).to_string());
    let det = build_landmarks(&parse_landmarks(&spec).unwrap()).unwrap();
    let (input, report) = detect_mesh_landmarks(&moved, &det, size).unwrap();
    assert_eq!(report.found.len(), 4, "{report:?}");
    assert_eq!(report.ignored.len(), 1, "{report:?}");
    assert!(report.ignored[0].contains("left_ear"));
    let LandmarkInput::Views(v) = &input else {
        panic!("{input:?}")
    };
    assert!(v[0].points.iter().all(Option::is_some));

    let stage1 =
        hairgen::pipeline::hair_volume_with_landmarks(&moved, &bust, &Config::default(), input)
            .unwrap();
    let (vol, summary) = (stage1.volume, stage1.summary);
    assert_eq!(summary.landmark_source, "views");
    // The recovered scale undoes the 1.4 of the move.
    assert!((summary.scale * 1.4 - 1.0).abs() < 0.01, "{summary:?}");
    assert!(summary.rms_m < 0.003, "{summary:?}");
    assert!(vol.scalp.iter().any(|s| *s));
}

#[test]
fn useless_or_broken_answers() {
    let full = fixture_full();
    let dir = tempfile::tempdir().unwrap();
    // Every point outside the image: no evidence, the geometric fallback runs.
    let spec = write_json(&dir, r#"{"left_eye":[-5,3],"chin":[3,99999]}"#);
    let det = build_landmarks(&parse_landmarks(&spec).unwrap()).unwrap();
    let (input, report) = detect_mesh_landmarks(&full, &det, 128).unwrap();
    assert!(matches!(input, LandmarkInput::None), "{input:?}");
    assert_eq!(report.ignored.len(), 2);
    // A malformed answer is an error naming the stage and the file.
    let spec = write_json(&dir, r#"{"left_eye":"here"}"#);
    let det = build_landmarks(&parse_landmarks(&spec).unwrap()).unwrap();
    let err = detect_mesh_landmarks(&full, &det, 128)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("landmarks") && err.contains("left_eye"),
        "{err}"
    );
    // Bad specs name the flag.
    for bad in ["nope", "replay:", "tripo"] {
        let e = parse_landmarks(bad).unwrap_err().to_string();
        assert!(e.contains("--detect-landmarks"), "{e}");
    }
}
