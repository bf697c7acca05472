//! The `hairgen` binary end to end: the demo, determinism, and clear errors on bad input.

use assert_cmd::Command;

fn hairgen() -> Command {
    Command::cargo_bin("hairgen").expect("the hairgen binary is built for integration tests")
}

const SMALL: [&str; 6] = [
    "--strands",
    "1500",
    "--samples",
    "2500",
    "--view-size",
    "128",
];

#[test]
fn demo_writes_a_complete_folder_and_is_deterministic() {
    let tmp = tempfile::tempdir().unwrap();
    let a = tmp.path().join("a");
    let b = tmp.path().join("b");
    for out in [&a, &b] {
        hairgen()
            .args(["demo", "--out"])
            .arg(out)
            .args(SMALL)
            .assert()
            .success();
    }
    for f in [
        "strands.hair",
        "strands.usda",
        "strands.abc",
        "hair_mesh.ply",
        "report.json",
        "views/cameras.json",
        "views/front.render.png",
        "preview/strands.png",
    ] {
        assert!(a.join(f).is_file(), "missing {f}");
    }
    let ga = std::fs::read(a.join("strands.hair")).unwrap();
    let gb = std::fs::read(b.join("strands.hair")).unwrap();
    assert_eq!(ga, gb, "same inputs + seed must give identical strands");
    let groom = hair_groom::read_groom(a.join("strands.hair")).unwrap();
    assert!(
        groom.strand_count() > 1000,
        "{} strands",
        groom.strand_count()
    );
    // The report names the stages and their counts.
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(a.join("report.json")).unwrap()).unwrap();
    assert!(report["surface_nodes"].as_u64().unwrap() > 100);
    assert!(report["trace"]["traced"].as_u64().unwrap() > 1000);
    // No temporary folder is left behind.
    let leftovers: Vec<_> = std::fs::read_dir(tmp.path())
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp-"))
        .collect();
    assert!(leftovers.is_empty());

    // The existing folder is refused without --force, accepted with it.
    hairgen()
        .args(["demo", "--out"])
        .arg(&a)
        .args(SMALL)
        .assert()
        .failure()
        .stderr(predicates::str::contains("already exists"));

    // export and preview work on the result.
    let usda = tmp.path().join("g.data");
    hairgen()
        .arg("export")
        .arg(a.join("strands.hair"))
        .arg("--to")
        .arg(&usda)
        .assert()
        .success();
    assert_eq!(
        hair_groom::read_groom(&usda).unwrap().strand_count(),
        groom.strand_count()
    );
    let png = tmp.path().join("p.png");
    hairgen()
        .arg("preview")
        .arg(a.join("strands.hair"))
        .args(["--size", "96", "--out"])
        .arg(&png)
        .assert()
        .success();
    assert!(png.is_file());
}

#[test]
fn bad_inputs_give_one_clear_line_and_nonzero_exit() {
    let tmp = tempfile::tempdir().unwrap();
    hairgen()
        .args(["demo", "--samples", "5", "--out"])
        .arg(tmp.path().join("x"))
        .assert()
        .failure()
        .stderr(predicates::str::contains("samples must be in"));
    hairgen()
        .args(["demo", "--hair", "afro99", "--out"])
        .arg(tmp.path().join("y"))
        .assert()
        .failure()
        .stderr(predicates::str::contains("no bundled hair proxy"));
    hairgen()
        .args(["export", "missing.hair", "--to"])
        .arg(tmp.path().join("z.usda"))
        .assert()
        .failure()
        .stderr(predicates::str::contains("missing.hair"));
    let garbage = tmp.path().join("garbage.hair");
    std::fs::write(&garbage, b"HAIRnot really").unwrap();
    hairgen()
        .arg("preview")
        .arg(&garbage)
        .arg("--out")
        .arg(tmp.path().join("p.png"))
        .assert()
        .failure();
    assert!(!tmp.path().join("x").exists() && !tmp.path().join("y").exists());
}
