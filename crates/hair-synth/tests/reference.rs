//! `Reference`: the committed cases load to the same GT as regenerating them, and bad case
//! folders are typed errors.

use std::path::PathBuf;

use hair_synth::{Reference, Region, Style, SynthError, SynthOptions, generate};

fn committed(style: Style) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/synth")
        .join(style.name())
}

#[test]
fn committed_cases_load_equal_to_regenerated() {
    for style in [Style::Ponytail, Style::Bob] {
        let loaded = Reference::load(&committed(style)).expect("committed case loads");
        let case =
            generate(style, &SynthOptions::small().with_build_inputs(false)).expect("generate");
        let fresh = Reference::from_case(&case);
        assert_eq!(
            loaded.groom().offsets(),
            fresh.groom().offsets(),
            "{style:?}"
        );
        assert_eq!(loaded.groom().points(), fresh.groom().points(), "{style:?}");
        assert_eq!(loaded.regions(), fresh.regions(), "{style:?}");
        assert_eq!(loaded.tie_index(), fresh.tie_index(), "{style:?}");
        assert_eq!(loaded.parting(), fresh.parting(), "{style:?}");
        assert_eq!(
            loaded.constrained_structures(),
            fresh.constrained_structures()
        );
        // Spot check: the same query gives the same sample.
        let p = fresh.groom().points()[1234];
        assert_eq!(loaded.nearest(p), fresh.nearest(p));
    }
    let pony = Reference::load(&committed(Style::Ponytail)).expect("loads");
    assert_eq!(pony.constrained_structures(), 1);
    assert!(pony.regions().contains(&Region::Constrained));
    let bob = Reference::load(&committed(Style::Bob)).expect("loads");
    assert_eq!(bob.constrained_structures(), 0);
    assert!(bob.parting().is_some_and(|p| p.len() > 10));
}

#[test]
fn bad_case_folders_are_read_errors() {
    let dir = tempfile::tempdir().expect("tempdir");
    assert!(matches!(
        Reference::load(dir.path()),
        Err(SynthError::Read { .. })
    ));
    // gt.hair of one case with gt.json of another: counts disagree.
    let src = committed(Style::Ponytail);
    std::fs::copy(src.join("gt.hair"), dir.path().join("gt.hair")).expect("copy");
    std::fs::copy(
        committed(Style::Bob).join("gt.json"),
        dir.path().join("gt.json"),
    )
    .expect("copy");
    match Reference::load(dir.path()) {
        Err(SynthError::Read { message, .. }) => {
            assert!(message.contains("regenerate"), "{message}")
        }
        other => panic!("expected a read error, got {other:?}"),
    }
    std::fs::write(dir.path().join("gt.json"), "{ not json").expect("write");
    assert!(matches!(
        Reference::load(dir.path()),
        Err(SynthError::Read { .. })
    ));
}
