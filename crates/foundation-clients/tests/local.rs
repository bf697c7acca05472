//! Cache hit/miss over real (mocked) backends, replay with partial folders, the command backend,
//! and the manual workflow end to end.

use crate::common;
use std::path::Path;

use common::{Mock, Reply, b64, fast_http, png, walk};
use foundation_clients::backends::replay::views_inventory;
use foundation_clients::validate::minimal_glb;
use foundation_clients::{
    Cache, CacheMode, CacheOptions, CacheStatus, CachedEditor, CachedImageTo3d, ClientError,
    CommandEditor, CommandImageTo3d, CommandLandmarks, CommandOptions, EditOutcome, EditRequest,
    GeminiEditor, GeminiOptions, ImageEditor, ImageInput, ImageTo3d, LandmarkDetector, MeshFormat,
    PollOptions, PromptKind, PromptSet, ReplayEditor, ReplayImageTo3d, ReplayLandmarks, Secret,
    SizeCheck, TripoImageTo3d, TripoOptions, write_prompts_md,
};
use serde_json::json;

const W: u32 = 16;
const H: u32 = 12;

fn key() -> Secret {
    Secret::new("gm-test-key-4b1d8c", "test").unwrap()
}

fn gemini_mock() -> Mock {
    Mock::start(|req, _| {
        // Answer with a picture that depends on the prompt, so hits are distinguishable.
        let prompt = serde_json::from_slice::<serde_json::Value>(&req.body).unwrap()["contents"][0]
            ["parts"][0]["text"]
            .as_str()
            .unwrap()
            .to_owned();
        let shade = (prompt.len() * 13 % 200 + 40) as u8;
        let img = image::RgbImage::from_pixel(W, H, image::Rgb([shade, shade, shade]));
        let mut bytes = Vec::new();
        image::DynamicImage::ImageRgb8(img)
            .write_to(
                &mut std::io::Cursor::new(&mut bytes),
                image::ImageFormat::Png,
            )
            .unwrap();
        Reply::json(
            200,
            json!({"candidates": [{"content": {"parts": [{"inlineData": {"mimeType": "image/png", "data": b64(&bytes)}}]}}]}),
        )
    })
}

fn gemini(mock: &Mock) -> GeminiEditor {
    GeminiEditor::new(
        GeminiOptions::default()
            .with_base_url(&mock.url)
            .with_http(fast_http()),
        key(),
    )
    .unwrap()
}

fn edit(editor: &dyn ImageEditor, input: &[u8], prompt: &str) -> foundation_clients::EditedImage {
    editor
        .edit_image(&EditRequest::new(
            ImageInput::new(input, "image/png"),
            prompt,
        ))
        .unwrap()
        .into_image()
        .expect("an image")
}

fn count_files(dir: &Path) -> usize {
    if !dir.exists() {
        return 0;
    }
    walk(dir).len()
}

#[test]
fn cache_hit_costs_no_call_and_miss_does() {
    let mock = gemini_mock();
    let dir = tempfile::tempdir().unwrap();
    let cache = Cache::new(CacheOptions::default().with_dir(dir.path()));
    let editor = CachedEditor::new(gemini(&mock), cache);
    let input = png(W, H);

    let first = edit(&editor, &input, "prompt one");
    assert_eq!(first.info.cache, CacheStatus::Miss);
    assert_eq!(first.info.attempts, 1);
    assert_eq!(mock.requests().len(), 1);
    assert_eq!(count_files(dir.path()), 2, "one .bin + one .json");

    let again = edit(&editor, &input, "prompt one");
    assert_eq!(again.info.cache, CacheStatus::Hit);
    assert_eq!(again.info.attempts, 0);
    assert_eq!(again.bytes, first.bytes);
    assert_eq!((again.width, again.height), (W, H));
    assert_eq!(mock.requests().len(), 1, "a hit makes no request");

    let other_prompt = edit(&editor, &input, "prompt two, longer");
    assert_eq!(other_prompt.info.cache, CacheStatus::Miss);
    assert_ne!(other_prompt.bytes, first.bytes);
    assert_eq!(mock.requests().len(), 2);

    let same_bytes = png(W, H);
    assert_eq!(
        edit(&editor, &same_bytes, "prompt one").info.cache,
        CacheStatus::Hit,
        "identical bytes are the same input"
    );
    let mut shifted = image::load_from_memory(&input).unwrap().to_rgb8();
    shifted.put_pixel(0, 0, image::Rgb([1, 2, 3]));
    let mut shifted_png = Vec::new();
    image::DynamicImage::ImageRgb8(shifted)
        .write_to(
            &mut std::io::Cursor::new(&mut shifted_png),
            image::ImageFormat::Png,
        )
        .unwrap();
    assert_eq!(
        edit(&editor, &shifted_png, "prompt one").info.cache,
        CacheStatus::Miss
    );
    assert_eq!(mock.requests().len(), 3);

    // A different model is a different key.
    let other_model = CachedEditor::new(
        GeminiEditor::new(
            GeminiOptions::default()
                .with_base_url(&mock.url)
                .with_model("gemini-3-pro-image-preview")
                .with_http(fast_http()),
            key(),
        )
        .unwrap(),
        Cache::new(CacheOptions::default().with_dir(dir.path())),
    );
    assert_eq!(
        edit(&other_model, &input, "prompt one").info.cache,
        CacheStatus::Miss
    );
    assert_eq!(mock.requests().len(), 4);
}

#[test]
fn cache_modes_off_and_refresh() {
    let mock = gemini_mock();
    let dir = tempfile::tempdir().unwrap();
    let input = png(W, H);
    let rw = CachedEditor::new(
        gemini(&mock),
        Cache::new(CacheOptions::default().with_dir(dir.path())),
    );
    edit(&rw, &input, "p");
    assert_eq!(mock.requests().len(), 1);

    let off = CachedEditor::new(
        gemini(&mock),
        Cache::new(
            CacheOptions::default()
                .with_dir(dir.path())
                .with_mode(CacheMode::Off),
        ),
    );
    let a = edit(&off, &input, "p");
    assert_eq!(a.info.cache, CacheStatus::NotUsed);
    edit(&off, &input, "q");
    assert_eq!(mock.requests().len(), 3, "--no-cache always calls");
    assert_eq!(count_files(dir.path()), 2, "--no-cache writes nothing");

    let refresh = CachedEditor::new(
        gemini(&mock),
        Cache::new(
            CacheOptions::default()
                .with_dir(dir.path())
                .with_mode(CacheMode::Refresh),
        ),
    );
    assert_eq!(edit(&refresh, &input, "p").info.cache, CacheStatus::Miss);
    assert_eq!(mock.requests().len(), 4);
    assert_eq!(edit(&rw, &input, "p").info.cache, CacheStatus::Hit);
}

#[test]
fn corrupted_or_mismatching_cache_entries_are_not_trusted() {
    let mock = gemini_mock();
    let dir = tempfile::tempdir().unwrap();
    let editor = CachedEditor::new(
        gemini(&mock),
        Cache::new(CacheOptions::default().with_dir(dir.path())),
    );
    let input = png(W, H);
    edit(&editor, &input, "p");
    for f in walk(dir.path())
        .into_iter()
        .filter(|p| p.extension().is_some_and(|e| e == "bin"))
    {
        std::fs::write(f, b"bit rot").unwrap();
    }
    assert_eq!(
        edit(&editor, &input, "p").info.cache,
        CacheStatus::Miss,
        "hash mismatch → refetch"
    );
    assert_eq!(mock.requests().len(), 2);
    // A hit is re-validated against the request's size check.
    let err = editor
        .edit_image(
            &EditRequest::new(ImageInput::new(&input, "image/png"), "p").with_size(
                SizeCheck::Exact {
                    width: 64,
                    height: 64,
                },
            ),
        )
        .unwrap_err();
    assert!(
        matches!(
            err,
            ClientError::ImageSizeMismatch {
                expected_width: 64,
                ..
            }
        ),
        "{err:?}"
    );
    assert_eq!(mock.requests().len(), 2);
}

#[test]
fn mesh_cache_over_tripo() {
    let mock = Mock::start(|req, _| {
        let host = req.header("host").unwrap().to_owned();
        match req.path.as_str() {
            "/upload/sts" => Reply::json(200, json!({"code": 0, "data": {"image_token": "tok"}})),
            "/task" => Reply::json(200, json!({"code": 0, "data": {"task_id": "t-9"}})),
            "/task/t-9" => Reply::json(
                200,
                json!({"code": 0, "data": {"status": "success", "progress": 100,
                    "output": {"model": {"type": "glb", "url": format!("http://{host}/m.glb")}}}}),
            ),
            "/m.glb" => Reply::bytes(200, "model/gltf-binary", minimal_glb()),
            _ => Reply::json(404, json!({"code": 2001, "message": "nope"})),
        }
    });
    let dir = tempfile::tempdir().unwrap();
    let opts = TripoOptions::default()
        .with_base_url(&mock.url)
        .with_poll(PollOptions::default().with_intervals_ms(1, 1))
        .with_http(fast_http());
    let lrm = CachedImageTo3d::new(
        TripoImageTo3d::new(opts.clone(), key()).unwrap(),
        Cache::new(CacheOptions::default().with_dir(dir.path())),
    );
    let input = png(W, H);
    let a = lrm
        .image_to_3d(ImageInput::new(&input, "image/png"))
        .unwrap();
    assert_eq!(
        (a.info.cache, a.format),
        (CacheStatus::Miss, MeshFormat::Glb)
    );
    assert_eq!(
        mock.requests().len(),
        4,
        "upload, task, poll, download (output as {{url}} object)"
    );
    let b = lrm
        .image_to_3d(ImageInput::new(&input, "image/png"))
        .unwrap();
    assert_eq!(b.info.cache, CacheStatus::Hit);
    assert_eq!(
        b.info.task_id.as_deref(),
        Some("t-9"),
        "task id kept in the entry's metadata"
    );
    assert_eq!(b.bytes, a.bytes);
    assert_eq!(mock.requests().len(), 4);
    // Another seed is another key.
    let seeded = CachedImageTo3d::new(
        TripoImageTo3d::new(opts.with_model_seed(Some(7)), key()).unwrap(),
        Cache::new(CacheOptions::default().with_dir(dir.path())),
    );
    assert_eq!(
        seeded
            .image_to_3d(ImageInput::new(&input, "image/png"))
            .unwrap()
            .info
            .cache,
        CacheStatus::Miss
    );
    assert_eq!(mock.requests().len(), 8);
}

// ---------------------------------------------------------------- replay

fn req<'a>(input: &'a [u8], view: &'a str, kind: PromptKind) -> EditRequest<'a> {
    EditRequest::new(ImageInput::new(input, "image/png"), "ignored").with_target(view, kind)
}

#[test]
fn replay_partial_folder_means_no_evidence_not_errors() {
    let dir = tempfile::tempdir().unwrap();
    let views = dir.path();
    let render = png(W, H);
    std::fs::write(views.join("front.render.png"), &render).unwrap();
    std::fs::write(views.join("front.gray.png"), png(W, H)).unwrap();
    std::fs::write(views.join("closeup.parting.png"), png(W, H)).unwrap(); // a user's extra view
    let replay = ReplayEditor::new(views);

    let got = replay
        .edit_image(&req(&render, "front", PromptKind::Grayscale))
        .unwrap();
    let EditOutcome::Image(img) = got else {
        panic!("front.gray.png exists")
    };
    assert_eq!((img.width, img.height), (W, H));
    assert!(matches!(
        replay
            .edit_image(&req(&render, "closeup", PromptKind::Parting))
            .unwrap(),
        EditOutcome::Image(_)
    ));

    for (view, kind) in [
        ("front", PromptKind::Parting),
        ("front", PromptKind::Constrained),
        ("back", PromptKind::Grayscale),
        ("top_left", PromptKind::Constrained),
    ] {
        match replay.edit_image(&req(&render, view, kind)).unwrap() {
            EditOutcome::NoEvidence { reason } => {
                assert!(reason.contains(&kind.file_name(view)), "{reason}")
            }
            EditOutcome::Image(_) => panic!("{view}/{kind:?} should be absent"),
        }
    }
    // A folder that does not exist at all is "no evidence" everywhere, too.
    let nowhere = ReplayEditor::new(views.join("missing"));
    assert!(matches!(
        nowhere
            .edit_image(&req(&render, "front", PromptKind::Grayscale))
            .unwrap(),
        EditOutcome::NoEvidence { .. }
    ));

    let inv = views_inventory(views, &["front", "back"]);
    let present: Vec<(String, PromptKind)> = inv
        .iter()
        .filter(|e| e.present)
        .map(|e| (e.view.clone(), e.kind))
        .collect();
    assert_eq!(present, vec![("front".to_owned(), PromptKind::Grayscale)]);
    assert_eq!(inv.len(), 6);
}

#[test]
fn replay_rejects_bad_files_clearly() {
    let dir = tempfile::tempdir().unwrap();
    let render = png(W, H);
    std::fs::write(dir.path().join("front.gray.png"), png(W + 1, H)).unwrap();
    std::fs::write(dir.path().join("front.parting.png"), b"not a png").unwrap();
    let replay = ReplayEditor::new(dir.path());
    let e = replay
        .edit_image(&req(&render, "front", PromptKind::Grayscale))
        .unwrap_err();
    assert!(
        matches!(
            e,
            ClientError::ImageSizeMismatch {
                got_width: 17,
                expected_width: 16,
                ..
            }
        ),
        "{e:?}"
    );
    assert!(e.to_string().contains("front.gray.png"), "{e}");
    let e = replay
        .edit_image(&req(&render, "front", PromptKind::Parting))
        .unwrap_err();
    assert!(matches!(e, ClientError::InvalidImage { .. }), "{e:?}");
    let e = replay
        .edit_image(&EditRequest::new(
            ImageInput::new(&render, "image/png"),
            "p",
        ))
        .unwrap_err();
    assert!(matches!(e, ClientError::ReplayNeedsTarget), "{e:?}");
}

#[test]
fn replay_mesh_and_landmarks() {
    let dir = tempfile::tempdir().unwrap();
    let input = png(W, H);
    let err = ReplayImageTo3d::new(dir.path())
        .image_to_3d(ImageInput::new(&input, "image/png"))
        .unwrap_err();
    assert!(matches!(err, ClientError::ReplayMissing { .. }), "{err:?}");
    assert!(err.to_string().contains("mesh.glb"), "{err}");
    std::fs::write(
        dir.path().join("mesh.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    )
    .unwrap();
    let out = ReplayImageTo3d::new(dir.path())
        .image_to_3d(ImageInput::new(&input, "image/png"))
        .unwrap();
    assert_eq!(out.format, MeshFormat::Obj);
    let glb = dir.path().join("scan.glb");
    std::fs::write(&glb, minimal_glb()).unwrap();
    assert_eq!(
        ReplayImageTo3d::new(&glb)
            .image_to_3d(ImageInput::new(&input, "image/png"))
            .unwrap()
            .format,
        MeshFormat::Glb
    );
    std::fs::write(&glb, b"glTF junk").unwrap();
    assert!(matches!(
        ReplayImageTo3d::new(&glb).image_to_3d(ImageInput::new(&input, "image/png")),
        Err(ClientError::InvalidGlb { .. })
    ));

    let lm = ReplayLandmarks::new(dir.path());
    assert!(
        lm.detect_landmarks(ImageInput::new(&input, "image/png"))
            .unwrap()
            .is_empty(),
        "missing file = no landmarks"
    );
    std::fs::write(
        dir.path().join("landmarks.json"),
        r#"{"left_eye":[410.5,380],"right_eye":[612,379.25]}"#,
    )
    .unwrap();
    let pts = lm
        .detect_landmarks(ImageInput::new(&input, "image/png"))
        .unwrap();
    assert_eq!(pts.points["left_eye"], [410.5, 380.0]);
    assert_eq!(pts.points["right_eye"], [612.0, 379.25]);
    std::fs::write(dir.path().join("landmarks.json"), r#"{"left_eye":[1]}"#).unwrap();
    assert!(matches!(
        lm.detect_landmarks(ImageInput::new(&input, "image/png")),
        Err(ClientError::InvalidLandmarks { .. })
    ));
}

#[test]
fn manual_workflow_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let views = ["front", "left"];
    let prompts = PromptSet::paper();
    let md = std::fs::read_to_string(write_prompts_md(dir.path(), &views, &prompts, W, H).unwrap())
        .unwrap();
    // The person follows the table: saves two of the six answers.
    std::fs::write(dir.path().join("front.parting.png"), png(W, H)).unwrap();
    std::fs::write(dir.path().join("left.gray.png"), png(W, H)).unwrap();
    assert!(md.contains("`front.parting.png`") && md.contains("`left.gray.png`"));
    let replay = ReplayEditor::new(dir.path());
    let render = png(W, H);
    let mut found = Vec::new();
    for v in views {
        for k in PromptKind::ALL {
            let r = EditRequest::new(ImageInput::new(&render, "image/png"), prompts.get(k))
                .with_target(v, k);
            if let EditOutcome::Image(_) = replay.edit_image(&r).unwrap() {
                found.push(k.file_name(v));
            }
        }
    }
    assert_eq!(found, ["front.parting.png", "left.gray.png"]);
}

// ---------------------------------------------------------------- command

#[test]
fn command_editor_runs_without_a_shell() {
    let dir = tempfile::tempdir().unwrap();
    let seen = dir.path().join("seen.txt");
    let canary = dir.path().join("pwned");
    let prompt = format!(
        "x'; touch {0}; $(touch {0}) `touch {0}` \"{{output}}\" {{input}}",
        canary.display()
    );
    let script =
        "printf '%s|%s|%s' \"$1\" \"$(cat \"$2\")\" \"$3-$4\" > \"$5\" && cp \"$6\" \"$7\"";
    let opts = CommandOptions::for_argv([
        "sh",
        "-c",
        script,
        "sh",
        "{prompt}",
        "{prompt_file}",
        "{view}",
        "{kind}",
        seen.to_str().unwrap(),
        "{input}",
        "{output}",
    ])
    .with_timeout_ms(10_000);
    let editor = CommandEditor::new(opts).unwrap();
    let input = png(W, H);
    let r = EditRequest::new(ImageInput::new(&input, "image/png"), &prompt)
        .with_target("front", PromptKind::Constrained);
    let img = editor.edit_image(&r).unwrap().into_image().unwrap();
    assert_eq!(img.bytes, input, "cp copied the input to {{output}}");
    let seen = std::fs::read_to_string(seen).unwrap();
    assert_eq!(
        seen,
        format!("{prompt}|{prompt}|front-constrained"),
        "prompt passed verbatim, placeholders inside it untouched"
    );
    assert!(!canary.exists(), "no shell interpreted the prompt");
}

#[test]
fn command_failures_are_explained() {
    let input = png(W, H);
    let run = |argv: &[&str], timeout_ms: u64| {
        let editor = CommandEditor::new(
            CommandOptions::for_argv(argv.iter().copied()).with_timeout_ms(timeout_ms),
        )
        .unwrap();
        editor
            .edit_image(&EditRequest::new(ImageInput::new(&input, "image/png"), "p"))
            .unwrap_err()
    };
    let e = run(
        &[
            "sh",
            "-c",
            "echo 'model weights not found' >&2; exit 3",
            "sh",
            "{output}",
        ],
        10_000,
    );
    let ClientError::CommandFailed {
        status,
        stderr_tail,
        ..
    } = &e
    else {
        panic!("{e:?}")
    };
    assert!(
        status.contains('3') && stderr_tail.contains("model weights not found"),
        "{e}"
    );

    let e = run(&["sh", "-c", "exec sleep 5", "sh", "{output}"], 200);
    assert!(
        matches!(
            e,
            ClientError::CommandTimeout {
                timeout_ms: 200,
                ..
            }
        ),
        "{e:?}"
    );

    let e = run(&["true", "{output}"], 10_000);
    assert!(matches!(e, ClientError::CommandNoOutput { .. }), "{e:?}");

    let e = run(
        &["/nonexistent/hairgen-model", "{input}", "{output}"],
        10_000,
    );
    assert!(matches!(e, ClientError::CommandSpawn { .. }), "{e:?}");

    let e = run(
        &["sh", "-c", "printf 'oops' > \"$1\"", "sh", "{output}"],
        10_000,
    );
    assert!(matches!(e, ClientError::InvalidImage { .. }), "{e:?}");
}

#[test]
fn command_mesh_and_landmarks() {
    let input = png(W, H);
    let lrm = CommandImageTo3d::new(
        CommandOptions::for_argv([
            "sh",
            "-c",
            "printf 'v 0 0 0\\nv 1 0 0\\nv 0 1 0\\nf 1 2 3\\n' > \"$1\"",
            "sh",
            "{output}",
        ])
        .with_output_extension("obj"),
    )
    .unwrap();
    let out = lrm
        .image_to_3d(ImageInput::new(&input, "image/png"))
        .unwrap();
    assert_eq!(out.format, MeshFormat::Obj);
    assert!(out.bytes.starts_with(b"v 0 0 0"));

    let lm = CommandLandmarks::new(CommandOptions::for_argv([
        "sh",
        "-c",
        "printf '{\"left_eye\":[1,2],\"right_eye\":[3.5,2]}' > \"$1\"",
        "sh",
        "{output}",
    ]))
    .unwrap();
    let pts = lm
        .detect_landmarks(ImageInput::new(&input, "image/png"))
        .unwrap();
    assert_eq!(pts.points.len(), 2);
    assert_eq!(pts.points["right_eye"], [3.5, 2.0]);
}

#[test]
fn unwritable_cache_does_not_lose_a_paid_answer() {
    let mock = gemini_mock();
    let dir = tempfile::tempdir().unwrap();
    let blocker = dir.path().join("not-a-dir");
    std::fs::write(&blocker, b"a file where the cache folder should be").unwrap();
    let editor = CachedEditor::new(
        gemini(&mock),
        Cache::new(CacheOptions::default().with_dir(&blocker)),
    );
    let input = png(W, H);
    let img = edit(&editor, &input, "p");
    assert_eq!((img.width, img.height), (W, H));
    assert_eq!(mock.requests().len(), 1);
}
