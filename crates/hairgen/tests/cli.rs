//! The `hairgen` binary end to end: every subcommand, determinism, and one clear line + a
//! non-zero exit on bad input, with nothing half-written.

use std::path::{Path, PathBuf};

use assert_cmd::Command;
use predicates::prelude::*;
use predicates::str::contains;

fn hairgen() -> Command {
    Command::cargo_bin("hairgen").expect("the hairgen binary is built for integration tests")
}

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures")
}

fn case() -> PathBuf {
    fixtures().join("synth/ponytail")
}

/// Small sizes so the dev-profile test run stays short.
const SMALL: [&str; 6] = [
    "--strands",
    "1500",
    "--samples",
    "2500",
    "--view-size",
    "128",
];
const SMALL_NO_VIEW: [&str; 4] = ["--strands", "1500", "--samples", "2500"];

fn no_leftovers(dir: &Path) {
    let leftovers: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp-"))
        .collect();
    assert!(
        leftovers.is_empty(),
        "temporary folders left: {leftovers:?}"
    );
}

/// Every groom format, for the runs that name them all (`--formats hair,abc,usda`).
const ALL_FORMATS: [&str; 2] = ["--formats", "hair,abc,usda"];

/// Checks an output folder written with the default formats (`strands.abc` alone).
fn assert_output_folder(dir: &Path) -> hair_groom::Groom {
    assert_output_folder_with(dir, &["strands.abc"])
}

/// Checks an output folder whose groom files are `groom_files`, in `report.json`'s order.
fn assert_output_folder_with(dir: &Path, groom_files: &[&str]) -> hair_groom::Groom {
    for f in groom_files.iter().copied().chain([
        "hair_mesh.ply",
        "report.json",
        "views/cameras.json",
        "views/front.render.png",
        "preview/strands.png",
        "preview/renders.png",
    ]) {
        assert!(dir.join(f).is_file(), "missing {}", dir.join(f).display());
    }
    let groom = hair_groom::read_groom(dir.join(groom_files[0])).unwrap();
    assert!(
        groom.strand_count() > 1000,
        "{} strands",
        groom.strand_count()
    );
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("report.json")).unwrap()).unwrap();
    assert!(report["surface_nodes"].as_u64().unwrap() > 100);
    assert!(report["trace"]["traced"].as_u64().unwrap() > 1000);
    assert!(!report["stage_seconds"].as_array().unwrap().is_empty());
    assert_eq!(report["config"]["trace"]["strands"].as_u64(), Some(1500));
    // The written groom: simplified (fewer points than traced), tapered, with root UVs; the
    // report lists every groom file with its size.
    let g = &report["groom"];
    assert_eq!(
        g["written_points"].as_u64(),
        Some(groom.point_count() as u64)
    );
    assert!(
        g["written_points"].as_u64() < g["traced_points"].as_u64(),
        "{g}"
    );
    // `.abc` keeps root UVs, `.hair` has no place for them.
    let keeps_uvs = groom_files[0].ends_with(".abc");
    assert!(groom.point_widths().is_some() && groom.root_uvs().is_some() == keeps_uvs);
    let files = report["files"].as_array().unwrap();
    let names: Vec<&str> = files.iter().map(|f| f["name"].as_str().unwrap()).collect();
    assert_eq!(names, groom_files);
    for f in files {
        let on_disk = std::fs::metadata(dir.join(f["name"].as_str().unwrap()))
            .unwrap()
            .len();
        assert_eq!(f["bytes"].as_u64(), Some(on_disk), "{f}");
        assert!(f["write_seconds"].as_f64().unwrap() >= 0.0);
    }
    groom
}

#[test]
fn demo_writes_both_halves_and_is_deterministic() {
    let tmp = tempfile::tempdir().unwrap();
    let a = tmp.path().join("a");
    let b = tmp.path().join("b");
    for out in [&a, &b] {
        hairgen()
            .args(["demo", "--out"])
            .arg(out)
            .args(SMALL)
            .args(ALL_FORMATS)
            .assert()
            .success()
            .stdout(contains("vs ground truth: F1@"));
    }
    for half in ["ponytail_gt", "ponytail01_cards"] {
        assert_output_folder_with(
            &a.join(half),
            &["strands.hair", "strands.abc", "strands.usda"],
        );
        // Every groom file, byte for byte (they are written in parallel); report.json holds
        // timings and is not compared.
        for file in ["strands.hair", "strands.abc", "strands.usda"] {
            let ga = std::fs::read(a.join(half).join(file)).unwrap();
            let gb = std::fs::read(b.join(half).join(file)).unwrap();
            assert!(
                ga == gb,
                "{half}/{file}: same inputs + seed must give identical files"
            );
        }
    }
    // The GT half used the fixture's perfect guidance and found the ponytail.
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(a.join("ponytail_gt/report.json")).unwrap()).unwrap();
    assert!(
        report["guidance"]
            .as_array()
            .unwrap()
            .iter()
            .all(|v| v[1] == "gray.png"),
        "{}",
        report["guidance"]
    );
    assert_eq!(report["semantics"]["groups"].as_u64(), Some(1));
    let eval: serde_json::Value =
        serde_json::from_slice(&std::fs::read(a.join("ponytail_gt/eval.json")).unwrap()).unwrap();
    assert!(eval["f1"].as_array().is_some_and(|f| !f.is_empty()));
    no_leftovers(tmp.path());

    // The existing folder is refused without --force, replaced with it.
    hairgen()
        .args(["demo", "--out"])
        .arg(&a)
        .args(SMALL)
        .assert()
        .code(3)
        .stderr(contains("already exists"));
}

#[test]
fn views_then_reconstruct_is_the_manual_lmm_workflow() {
    let tmp = tempfile::tempdir().unwrap();
    let views = tmp.path().join("views");
    let mesh = case().join("full.glb");
    hairgen()
        .args(["views", "--mesh"])
        .arg(&mesh)
        .arg("--out")
        .arg(&views)
        .args(["--view-size", "128"])
        .assert()
        .success()
        .stdout(contains("PROMPTS.md"));
    assert!(views.join("cameras.json").is_file());
    assert!(views.join("PROMPTS.md").is_file());
    assert!(views.join("top_left.render.png").is_file());
    // Nothing filled in: the views give no LMM evidence; reconstruct falls back per view. The
    // configuration is the printed defaults on standard input (the flags override it).
    let defaults = hairgen().args(["config", "--defaults"]).output().unwrap();
    assert!(defaults.status.success());
    let out = tmp.path().join("rec");
    hairgen()
        .args(["reconstruct", "--mesh"])
        .arg(&mesh)
        .arg("--views")
        .arg(&views)
        .arg("--out")
        .arg(&out)
        .args(SMALL_NO_VIEW)
        .args(["--config", "-"])
        .write_stdin(defaults.stdout)
        .assert()
        .success();
    assert_output_folder(&out);
    // Without line art nothing is curled; an artist's curl is: every strand gets a helix, and
    // report.json says what the layer did.
    let report = |dir: &Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap()
    };
    let layer = |r: &serde_json::Value| r["curl"]["layer"].clone();
    assert!(layer(&report(&out)).is_null(), "no curl, no layer");
    let curl_cfg = tmp.path().join("curl.toml");
    std::fs::write(&curl_cfg, "[curl]\nperiod_m = 0.015\namplitude_m = 0.003\n").unwrap();
    let out_c = tmp.path().join("rec_curl");
    hairgen()
        .args(["reconstruct", "--mesh"])
        .arg(&mesh)
        .arg("--views")
        .arg(&views)
        .arg("--out")
        .arg(&out_c)
        .args(SMALL_NO_VIEW)
        .arg("--config")
        .arg(&curl_cfg)
        .assert()
        .success();
    let l = layer(&report(&out_c));
    let curled = l["curled_strands"].as_u64().unwrap();
    let strands = report(&out_c)["groom"]["strands"].as_u64().unwrap();
    assert!(
        curled * 10 >= strands * 9,
        "{curled} of {strands} strands curled"
    );
    let (before, after) = (
        l["length_m"][0].as_f64().unwrap(),
        l["length_m"][1].as_f64().unwrap(),
    );
    // A 3 mm radius at a 15 mm period: √(1 + (2π·3/15)²) ≈ 1.6 where not ramped or shrunk.
    assert!(after > 1.2 * before, "length {before} -> {after}");
    // A guidance image of another aspect ratio is an error naming the view; nothing is written.
    image::RgbImage::new(64, 48)
        .save(views.join("front.gray.png"))
        .unwrap();
    let out2 = tmp.path().join("rec2");
    hairgen()
        .args(["reconstruct", "--mesh"])
        .arg(&mesh)
        .arg("--views")
        .arg(&views)
        .arg("--out")
        .arg(&out2)
        .args(SMALL_NO_VIEW)
        .assert()
        .code(3)
        .stderr(contains("front").and(contains("64x48")));
    assert!(!out2.exists());
    no_leftovers(tmp.path());
}

#[test]
fn reconstruct_resamples_answers_at_twice_the_size_and_registers_a_shifted_one() {
    let tmp = tempfile::tempdir().unwrap();
    let fixture_views = case().join("views");
    let views = tmp.path().join("views");
    std::fs::create_dir_all(&views).unwrap();
    std::fs::copy(
        fixture_views.join("cameras.json"),
        views.join("cameras.json"),
    )
    .unwrap();
    // Every answer at 512² (the cameras are 256²), as an image model returns them.
    for v in ["front", "left", "back", "right", "top_left", "top_right"] {
        for kind in ["gray", "parting", "constrained"] {
            let name = format!("{v}.{kind}.png");
            let img = image::open(fixture_views.join(&name)).unwrap();
            let up = img.resize_exact(512, 512, image::imageops::FilterType::CatmullRom);
            let up = if kind == "gray" && v == "back" {
                // The subject moved by (+7, −5) camera pixels.
                let mut moved = image::GrayImage::new(512, 512);
                image::imageops::overlay(&mut moved, &up.to_luma8(), 14, -10);
                image::DynamicImage::ImageLuma8(moved)
            } else {
                up
            };
            up.save(views.join(&name)).unwrap();
        }
    }
    let out = tmp.path().join("rec");
    hairgen()
        .args(["reconstruct", "--mesh"])
        .arg(case().join("full.glb"))
        .arg("--views")
        .arg(&views)
        .arg("--out")
        .arg(&out)
        .args(SMALL_NO_VIEW)
        .assert()
        .success();
    assert_output_folder(&out);
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
    let answers = report["answers"].as_array().unwrap();
    assert_eq!(answers.len(), 18, "{}", report["answers"]);
    for a in answers {
        assert_eq!(a["resampled"], true, "{a}");
        assert_eq!(a["size_in"], serde_json::json!([512, 512]), "{a}");
        let moved = a["view"] == "back" && a["kind"] == "gray";
        let outcome = if moved { "warped" } else { "kept" };
        assert_eq!(a["outcome"], outcome, "{a}");
        if moved {
            let t = &a["shift_px"];
            let (tx, ty) = (t[0].as_f64().unwrap(), t[1].as_f64().unwrap());
            assert!((tx - 7.0).abs() < 2.0 && (ty + 5.0).abs() < 2.0, "{a}");
        }
    }
    assert!(
        report["guidance"]
            .as_array()
            .unwrap()
            .iter()
            .all(|v| v[1] == "gray.png"),
        "{}",
        report["guidance"]
    );
    let warnings: Vec<&str> = report["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|w| w.as_str())
        .collect();
    assert!(
        warnings
            .iter()
            .any(|w| w.contains("back.gray.png") && w.contains("registered")),
        "{warnings:?}"
    );
    no_leftovers(tmp.path());
}

#[test]
fn run_with_mesh_image_replay_lrm_and_replay_lmm() {
    let tmp = tempfile::tempdir().unwrap();
    let mesh = case().join("full.glb");
    // Classical cues, no model.
    let out = tmp.path().join("classical");
    hairgen()
        .args(["run", "--mesh"])
        .arg(&mesh)
        .arg("--out")
        .arg(&out)
        .args(SMALL)
        .assert()
        .success();
    assert_output_folder(&out);
    // A portrait through a replay LRM (the fixture mesh) and a replay LMM: answers saved for
    // the views `hairgen views` renders (the same cameras `run` renders), here the fixture's
    // perfect guidance re-rendered is not available, so the answers are the renders' own
    // classical guidance stand-in: any image of the right size is evidence.
    let answers = tmp.path().join("answers");
    hairgen()
        .args(["views", "--mesh"])
        .arg(&mesh)
        .arg("--out")
        .arg(&answers)
        .args(["--view-size", "128"])
        .assert()
        .success();
    // At twice the cameras' size, as image models answer (any size with the camera's aspect
    // ratio is resampled); one answer of another aspect ratio is not used, with a warning.
    for v in ["front", "left", "back", "right", "top_left", "top_right"] {
        image::open(answers.join(format!("{v}.render.png")))
            .unwrap()
            .resize_exact(256, 256, image::imageops::FilterType::Triangle)
            .save(answers.join(format!("{v}.gray.png")))
            .unwrap();
    }
    image::RgbImage::from_pixel(256, 200, image::Rgb([128, 128, 128]))
        .save(answers.join("left.parting.png"))
        .unwrap();
    let out = tmp.path().join("replay");
    hairgen()
        .args(["run", "--image"])
        .arg(fixtures().join("portrait/astronaut.png"))
        .arg(format!("--lrm=replay:{}", mesh.display()))
        .arg(format!("--lmm=replay:{}", answers.display()))
        .arg("--out")
        .arg(&out)
        .args(SMALL)
        .assert()
        .success();
    assert_output_folder(&out);
    assert!(out.join("views/front.gray.png").is_file());
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
    assert!(
        report["guidance"]
            .as_array()
            .unwrap()
            .iter()
            .all(|v| v[1] == "gray.png"),
        "{}",
        report["guidance"]
    );
    assert!(
        report["answers"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|a| a["kind"] == "gray")
            .all(|a| a["resampled"] == true && a["size_in"] == serde_json::json!([256, 256])),
        "{}",
        report["answers"]
    );
    assert!(
        report["warnings"].as_array().unwrap().iter().any(|w| w
            .as_str()
            .unwrap()
            .contains("left.parting")
            && w.as_str().unwrap().contains("aspect ratio")),
        "{}",
        report["warnings"]
    );
    assert!(
        report["inputs"][0][0]
            .as_str()
            .unwrap()
            .ends_with("astronaut.png")
    );
    // The views rendered for the LMM are reused: no second "render" stage.
    let stages: Vec<&str> = report["stage_seconds"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s[0].as_str().unwrap())
        .collect();
    assert!(!stages.contains(&"render"), "{stages:?}");
    assert!(stages.contains(&"semantics"), "{stages:?}");
    // No landmarks given: the geometric detector's or none (bounding box + ICP).
    let source = report["alignment"]["landmark_source"].as_str().unwrap();
    assert!(["geometric", "none"].contains(&source), "{source}");
    // A portrait that is not an image is refused before any model is called.
    let txt = tmp.path().join("portrait.txt");
    std::fs::write(&txt, "hello").unwrap();
    let bad = tmp.path().join("bad");
    let replay = format!("--lrm=replay:{}", mesh.display());
    let refused = |args: &[&std::ffi::OsStr], needle: &str| {
        hairgen()
            .args(args)
            .arg("--out")
            .arg(&bad)
            .assert()
            .code(3)
            .stderr(contains(needle));
    };
    let os = |s: &'static str| std::ffi::OsStr::new(s);
    refused(
        &[os("run"), os("--image"), txt.as_os_str(), replay.as_ref()],
        "portrait.txt",
    );
    let fake_png = tmp.path().join("fake.png");
    std::fs::write(&fake_png, "not a png").unwrap();
    refused(
        &[
            os("run"),
            os("--image"),
            fake_png.as_os_str(),
            replay.as_ref(),
        ],
        "not a readable image",
    );
    refused(
        &[
            os("run"),
            os("--mesh"),
            mesh.as_os_str(),
            os("--lmm"),
            os("dalle"),
        ],
        "--lmm",
    );
    assert!(!tmp.path().join("bad").exists());
    no_leftovers(tmp.path());
}

#[test]
fn cards_export_groom_preview_eval() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("cards");
    hairgen()
        .args(["cards", "--cards"])
        .arg(fixtures().join("hair/bob01/hair.obj"))
        .arg("--out")
        .arg(&out)
        .args(SMALL)
        .args(["--turntable", "3"])
        .assert()
        .success();
    let groom = assert_output_folder(&out);
    // --turntable 3: an animated PNG of three frames of the views' size (at most 512²).
    let apng = std::fs::read(out.join("preview/turntable.png")).unwrap();
    let dec = image::codecs::png::PngDecoder::new(std::io::Cursor::new(&apng)).unwrap();
    let frames = {
        use image::AnimationDecoder;
        dec.apng().unwrap().into_frames().collect_frames().unwrap()
    };
    assert_eq!(frames.len(), 3);
    let size = frames[0].buffer().width();
    assert!((64..=512).contains(&size) && frames[0].buffer().height() == size);
    let abc = out.join("strands.abc");

    let data = tmp.path().join("g.data");
    hairgen()
        .arg("export")
        .arg(&abc)
        .arg("--to")
        .arg(&data)
        .assert()
        .success();
    assert_eq!(
        hair_groom::read_groom(&data).unwrap().strand_count(),
        groom.strand_count()
    );

    // Scale 0.5 halves the total length; same seed ⇒ same bytes.
    let g1 = tmp.path().join("g1.hair");
    let g2 = tmp.path().join("g2.hair");
    for g in [&g1, &g2] {
        hairgen()
            .arg("groom")
            .arg(&abc)
            .args(["--scale", "0.5", "--fuzz", "0.002", "--seed", "3", "--out"])
            .arg(g)
            .assert()
            .success();
    }
    assert_eq!(std::fs::read(&g1).unwrap(), std::fs::read(&g2).unwrap());
    let len = |g: &hair_groom::Groom| -> f64 {
        g.points()
            .windows(2)
            .zip(0..)
            .filter(|(_, i)| !g.offsets().contains(&(i + 1)))
            .map(|(w, _)| f64::from((w[1] - w[0]).length()))
            .sum()
    };
    let scaled = hair_groom::read_groom(&g1).unwrap();
    let ratio = len(&scaled) / len(&groom);
    assert!((0.45..0.6).contains(&ratio), "length ratio {ratio}");
    hairgen()
        .arg("groom")
        .arg(&abc)
        .args(["--scale", "0.5", "--out"])
        .arg(&g1)
        .assert()
        .code(3)
        .stderr(contains("already exists"));

    let png = tmp.path().join("p.png");
    hairgen()
        .arg("preview")
        .arg(&abc)
        .args(["--size", "96", "--out"])
        .arg(&png)
        .assert()
        .success();
    assert!(png.is_file());

    // A groom against itself scores perfectly.
    let json = tmp.path().join("eval.json");
    hairgen()
        .args(["eval", "--pred"])
        .arg(&abc)
        .arg("--gt")
        .arg(&abc)
        .arg("--out")
        .arg(&json)
        .assert()
        .success();
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    for f in r["f1"].as_array().unwrap() {
        assert!(f["f1"].as_f64().unwrap() > 0.999, "{f}");
    }
}

#[test]
fn bench_prints_a_table() {
    hairgen()
        .args(["bench", "--size", "2500x1500"])
        .assert()
        .success()
        .stdout(
            contains("samples")
                .and(contains("trace"))
                .and(contains("2500")),
        );
}

#[test]
fn bad_inputs_give_one_clear_line_and_nonzero_exit() {
    let tmp = tempfile::tempdir().unwrap();
    let x = tmp.path().join("x");
    // Exit code 3: bad input (a file, a flag or config value the library refuses); clap's own
    // usage errors (an unknown variant, conflicting flags) keep its code 2.
    let fail_with = |code: i32, args: &[&str], needle: &str| {
        hairgen()
            .args(args)
            .arg("--out")
            .arg(&x)
            .assert()
            .code(code)
            .stderr(contains(needle));
    };
    let fail = |args: &[&str], needle: &str| fail_with(3, args, needle);
    fail(
        &["demo", "--samples", "5"],
        "nodes.target_samples: must be in",
    );
    fail(&["demo", "--strands", "0"], "trace.strands: must be in");
    fail(&["demo", "--view-size", "9"], "view_size: must be in");
    fail_with(2, &["demo", "--guidance", "magic"], "expected auto, lmm");
    fail(&["demo", "--parting", "zigzag"], "--parting");
    fail(
        &["demo", "--points-per-strand", "1"],
        "--points-per-strand 1",
    );
    fail(&["demo", "--tolerance", "-1"], "--tolerance");
    fail(
        &["demo", "--formats", "hair,fbx"],
        "unknown groom format \"fbx\"; valid formats: hair, abc, usda",
    );
    fail(&["run", "--mesh", "missing.glb"], "missing.glb");
    fail(&["views", "--mesh", "missing.glb"], "missing.glb");
    fail(
        &["run", "--mesh", "m.glb", "--detect-landmarks", "nope"],
        "--detect-landmarks",
    );
    fail_with(
        2,
        &[
            "run",
            "--mesh",
            "m.glb",
            "--detect-landmarks",
            "gemini",
            "--no-align",
        ],
        "cannot be used with",
    );
    let empty_views = tmp.path().join("empty_views");
    std::fs::create_dir_all(&empty_views).unwrap();
    let mesh = case().join("full.glb");
    fail(
        &[
            "reconstruct",
            "--mesh",
            mesh.to_str().unwrap(),
            "--views",
            empty_views.to_str().unwrap(),
        ],
        "cameras.json",
    );
    std::fs::write(
        empty_views.join("cameras.json"),
        r#"{"convention":"opencv","views":[{"name":"front","width":64}]}"#,
    )
    .unwrap();
    fail(
        &[
            "reconstruct",
            "--mesh",
            mesh.to_str().unwrap(),
            "--views",
            empty_views.to_str().unwrap(),
        ],
        "height",
    );
    let cfg = tmp.path().join("bad.toml");
    std::fs::write(&cfg, "seed = 1\nno_such_key = 2\n").unwrap();
    fail(&["demo", "--config", cfg.to_str().unwrap()], "no_such_key");
    hairgen()
        .args(["export", "missing.hair", "--to"])
        .arg(tmp.path().join("z.usda"))
        .assert()
        .code(3)
        .stderr(contains("missing.hair"));
    let garbage = tmp.path().join("garbage.hair");
    std::fs::write(&garbage, b"HAIRnot really").unwrap();
    hairgen()
        .arg("preview")
        .arg(&garbage)
        .arg("--out")
        .arg(tmp.path().join("p.png"))
        .assert()
        .code(3)
        .stderr(contains("garbage.hair"));
    assert!(!x.exists());
    no_leftovers(tmp.path());
}

#[test]
fn config_prints_the_defaults_and_a_typo_is_an_error_naming_the_key() {
    let defaults = hairgen().args(["config", "--defaults"]).output().unwrap();
    assert!(defaults.status.success());
    let text = String::from_utf8(defaults.stdout).unwrap();
    assert!(text.contains("[trace]\n") && text.contains("strands = 50000"));
    hairgen()
        .args(["config", "--check", "-"])
        .write_stdin(text)
        .assert()
        .success()
        .stdout("");
    hairgen()
        .args(["config", "--check", "-"])
        .write_stdin("[trace]\nstrand = 5000\n")
        .assert()
        .code(3)
        .stderr(
            contains("standard input")
                .and(contains("`strand`"))
                .and(contains("did you mean `strands`?")),
        );
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("my.toml");
    std::fs::write(&cfg, "[nodes]\ntarget_sample = 5000\n").unwrap();
    let out = tmp.path().join("out");
    hairgen()
        .args(["run", "--mesh"])
        .arg(case().join("full.glb"))
        .arg("--out")
        .arg(&out)
        .arg("--config")
        .arg(&cfg)
        .assert()
        .code(3)
        .stderr(contains("my.toml").and(contains("did you mean `target_samples`?")));
    assert!(!out.exists());
}

#[test]
fn exit_codes_say_whose_fault_it_is() {
    let tmp = tempfile::tempdir().unwrap();
    // 4: a model service failed (the LRM command exits 1); 3: one asked for wrongly (a command
    // template without `{output}`).
    let portrait = case().join("views/front.render.png");
    let out = tmp.path().join("from_portrait");
    hairgen()
        .args(["run", "--image"])
        .arg(&portrait)
        .args(["--lrm", "command:false {output}", "--out"])
        .arg(&out)
        .assert()
        .code(4)
        .stderr(contains("lrm").and(contains("exited with")));
    hairgen()
        .args(["run", "--image"])
        .arg(&portrait)
        .args(["--lrm", "command:false", "--out"])
        .arg(&out)
        .assert()
        .code(3)
        .stderr(contains("{output}"));
    assert!(!out.exists());
    // 5: the output cannot be written (its folder is a file).
    let blocker = tmp.path().join("a_file");
    std::fs::write(&blocker, "").unwrap();
    let to = blocker.join("x.usda");
    hairgen()
        .arg("export")
        .arg(case().join("gt.hair"))
        .arg("--to")
        .arg(&to)
        .assert()
        .code(5)
        .stderr(contains("cannot write").and(contains("x.usda")));
    // 3: bad input; 2: a bad command line (clap's).
    hairgen()
        .args(["export", "missing.hair", "--to"])
        .arg(&to)
        .assert()
        .code(3);
    hairgen()
        .args(["export", "--no-such-flag"])
        .assert()
        .code(2);
}
