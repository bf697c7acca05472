//! The API key never appears in logs (ours, ureq's via the `log` bridge, at TRACE), error
//! messages (Display and Debug), cache files, serialised call records (what goes into
//! report.json), serialised options, or Debug output of the backends.
//!
//! This file is its own test binary because it installs a global subscriber.

use crate::common;
use std::io::Write;
use std::sync::{Arc, Mutex};

use common::{Mock, Reply, b64, fast_http, png, walk};
use foundation_clients::validate::minimal_glb;
use foundation_clients::{
    Cache, CacheOptions, CachedEditor, CachedImageTo3d, CallInfo, EditRequest, GeminiEditor,
    GeminiOptions, ImageEditor, ImageInput, ImageTo3d, OpenAiEditor, OpenAiOptions, PollOptions,
    Secret, SelfHostedImageTo3d, SelfHostedOptions, TripoImageTo3d, TripoOptions,
};
use serde_json::json;

const KEY: &str = "sk-LEAKCHECK-9f3a7c1e5b2d8046";

#[derive(Clone)]
struct Buf(Arc<Mutex<Vec<u8>>>);

impl Write for Buf {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        self.0.lock().unwrap().extend_from_slice(b);
        Ok(b.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// Every 8-character window of the key (catches a key split across hex-dump rows, too).
fn fragments() -> Vec<&'static str> {
    (0..=KEY.len() - 8).map(|i| &KEY[i..i + 8]).collect()
}

fn assert_clean(what: &str, text: &str) {
    for f in fragments() {
        assert!(
            !text.contains(f),
            "{what} contains key fragment {f:?}:\n{text}"
        );
    }
}

fn provider(echo_key: bool) -> Mock {
    Mock::start(move |req, _| {
        if echo_key {
            return Reply::json(
                401,
                json!({"error": {"message": format!("Incorrect API key provided: {KEY}"), "code": 401}}),
            );
        }
        let host = req.header("host").unwrap().to_owned();
        let answer = png(8, 8);
        match req.path.as_str() {
            p if p.ends_with(":generateContent") => Reply::json(
                200,
                json!({"candidates": [{"content": {"parts": [{"inlineData": {"mimeType": "image/png", "data": b64(&answer)}}]}}]}),
            ),
            "/images/edits" => Reply::json(200, json!({"data": [{"b64_json": b64(&answer)}]})),
            "/upload/sts" => Reply::json(200, json!({"code": 0, "data": {"image_token": "tok"}})),
            "/task" => Reply::json(200, json!({"code": 0, "data": {"task_id": "t-1"}})),
            "/task/t-1" => Reply::json(
                200,
                json!({"code": 0, "data": {"status": "success", "output": {"model": format!("http://{host}/m.glb")}}}),
            ),
            "/m.glb" | "/mesh" => Reply::bytes(200, "model/gltf-binary", minimal_glb()),
            _ => Reply::json(404, json!({"detail": "no route"})),
        }
    })
}

#[test]
fn key_never_leaks() {
    let logs = Arc::new(Mutex::new(Vec::new()));
    let writer = Buf(logs.clone());
    tracing_subscriber::fmt()
        // Plain "trace": the compile-time `log` cap alone must keep ureq-proto's byte dumps out.
        .with_env_filter(tracing_subscriber::EnvFilter::new("trace"))
        .with_ansi(false)
        .with_writer(move || writer.clone())
        .try_init()
        .expect("first subscriber in this test binary");

    let key = || Secret::new(KEY, "test").unwrap();
    let cache_dir = tempfile::tempdir().unwrap();
    let input = png(8, 8);
    let image = ImageInput::new(&input, "image/png");
    let request = EditRequest::new(image, "prompt");
    let mut texts: Vec<(String, String)> = Vec::new();
    let mut records: Vec<CallInfo> = Vec::new();

    for echo in [false, true] {
        // one cache per round, so the failing round cannot be served from the first one
        let dir = cache_dir.path().join(if echo { "echo" } else { "ok" });
        let cache = || Cache::new(CacheOptions::default().with_dir(&dir));
        let mock = provider(echo);
        let url = mock.url.clone();
        let gemini_opts = GeminiOptions::default()
            .with_base_url(&url)
            .with_http(fast_http());
        let openai_opts = OpenAiOptions::default()
            .with_base_url(&url)
            .with_http(fast_http());
        let tripo_opts = TripoOptions::default()
            .with_base_url(&url)
            .with_poll(PollOptions::default().with_intervals_ms(1, 1))
            .with_http(fast_http());
        let self_opts = SelfHostedOptions::for_url(format!("{url}/mesh"))
            .with_api_key_env(Some("HAIRGEN_TEST_TOKEN".into()))
            .with_http(fast_http());
        for opts in [
            serde_json::to_string(&gemini_opts).unwrap(),
            serde_json::to_string(&openai_opts).unwrap(),
            serde_json::to_string(&tripo_opts).unwrap(),
            serde_json::to_string(&self_opts).unwrap(),
        ] {
            texts.push(("serialised options".into(), opts));
        }

        let editors: Vec<Box<dyn ImageEditor>> = vec![
            Box::new(CachedEditor::new(
                GeminiEditor::new(gemini_opts, key()).unwrap(),
                cache(),
            )),
            Box::new(CachedEditor::new(
                OpenAiEditor::new(openai_opts, key()).unwrap(),
                cache(),
            )),
        ];
        for e in &editors {
            match e.edit_image(&request) {
                Ok(out) => records.push(out.into_image().unwrap().info),
                Err(err) => {
                    assert!(echo, "success expected without the echo: {err}");
                    texts.push(("error Display".into(), err.to_string()));
                    texts.push(("error Debug".into(), format!("{err:?}")));
                }
            }
        }
        let tripo = TripoImageTo3d::new(tripo_opts, key()).unwrap();
        let selfhosted = SelfHostedImageTo3d::new(self_opts, Some(key())).unwrap();
        texts.push(("backend Debug".into(), format!("{tripo:?} {selfhosted:?}")));
        let lrms: Vec<Box<dyn ImageTo3d>> = vec![
            Box::new(CachedImageTo3d::new(tripo, cache())),
            Box::new(CachedImageTo3d::new(selfhosted, cache())),
        ];
        for l in &lrms {
            match l.image_to_3d(image) {
                Ok(out) => records.push(out.info),
                Err(err) => {
                    assert!(echo, "success expected without the echo: {err}");
                    texts.push(("error Display".into(), err.to_string()));
                    texts.push(("error Debug".into(), format!("{err:?}")));
                }
            }
        }
        if echo {
            // the server really did send the key back
            let errors = texts.iter().filter(|(w, _)| w == "error Display").count();
            assert_eq!(errors, 4, "all four backends failed with the echoed key");
        }
    }

    assert_eq!(records.len(), 4);
    texts.push((
        "call records (report.json)".into(),
        serde_json::to_string(&records).unwrap(),
    ));
    let mut cache_files = 0;
    for entry in walk(cache_dir.path()) {
        cache_files += 1;
        texts.push((
            entry.display().to_string(),
            String::from_utf8_lossy(&std::fs::read(&entry).unwrap()).into_owned(),
        ));
    }
    assert_eq!(cache_files, 8, "four entries of two files each");

    let log_text = String::from_utf8_lossy(&logs.lock().unwrap()).into_owned();
    assert!(
        log_text.contains("http request"),
        "our tracing events were captured"
    );
    assert!(
        log_text.contains("ureq"),
        "ureq's log records were bridged and captured:\n{log_text}"
    );
    texts.push(("logs".into(), log_text));

    for (what, text) in &texts {
        assert_clean(what, text);
    }
    assert!(!foundation_clients::HTTP_LOG_FILTER.is_empty());
    let s = Secret::new(KEY, "t").unwrap();
    assert_clean("Secret Debug/Display", &format!("{s:?} {s}"));
}
