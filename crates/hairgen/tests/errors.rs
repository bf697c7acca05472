//! The facade's errors keep each stage's typed error, and say whose fault they are.

use hairgen::align::AlignError;
use hairgen::mesh::{TriMesh, Validation, VertexAttributes};
use hairgen::output::{Existing, write_output};
use hairgen::{BustTemplate, Config, ErrorKind, Input, PipelineError, Silent};

#[test]
fn a_stage_error_stays_typed_and_is_the_inputs_fault() {
    let bust = BustTemplate::bundled().unwrap();
    // The bust alone, one skin colour everywhere: a head without hair.
    let m = &bust.mesh;
    let skin = vec![[0.8, 0.6, 0.5, 1.0]; m.vertex_count()];
    let bald = TriMesh::with_attributes(
        m.positions().to_vec(),
        m.triangles().to_vec(),
        VertexAttributes {
            colors: Some(skin),
            ..Default::default()
        },
        Validation::Clean,
    )
    .unwrap()
    .0;
    let e = hairgen::reconstruct(Input::mesh(&bald, None), &bust, &Config::default(), &Silent)
        .unwrap_err();
    assert!(
        matches!(e, PipelineError::Align(AlignError::NoHair { .. })),
        "{e:?}"
    );
    assert_eq!(e.kind(), ErrorKind::Input);
    assert_eq!(e.stage(), Some("align"));
    assert!(
        e.to_string().starts_with("stage `align`: no hair found"),
        "{e}"
    );
    // The typed cause is the error's source too.
    let source = std::error::Error::source(&e).expect("the stage's error is the source");
    assert!(source.is::<AlignError>());
}

#[test]
fn an_output_that_cannot_be_written_is_an_output_error() {
    let tmp = tempfile::tempdir().unwrap();
    let blocker = tmp.path().join("a_file");
    std::fs::write(&blocker, "").unwrap();
    let bust = BustTemplate::bundled().unwrap();
    let fixtures = hairgen::bust::bundled_fixtures_dir().join("synth/ponytail");
    let (full, _) =
        hairgen::mesh::io::read_mesh(&fixtures.join("full.glb"), Validation::Clean).unwrap();
    let mut cfg = Config::default();
    cfg.view_size = 128;
    cfg.trace.strands = 300;
    cfg.nodes.target_samples = 800;
    let rec = hairgen::reconstruct(Input::mesh(&full, None), &bust, &cfg, &Silent).unwrap();
    let e = write_output(&blocker.join("out"), &rec, Existing::Refuse).unwrap_err();
    assert!(matches!(e, PipelineError::Write { .. }), "{e:?}");
    assert_eq!(e.kind(), ErrorKind::Output);
    assert!(e.to_string().contains("cannot write"), "{e}");
}

#[test]
fn services_asked_for_wrongly_are_input_errors() {
    let e = hairgen::models::parse_lrm("magic:thing").unwrap_err();
    assert!(matches!(e, PipelineError::Input { .. }), "{e:?}");
    assert_eq!(e.kind(), ErrorKind::Input);
    assert!(
        e.to_string().starts_with("--lrm \"magic:thing\": expected"),
        "{e}"
    );
}
