//! Every HTTP backend end-to-end against a loopback mock that speaks the provider's documented
//! request/response shapes, under the same list of faults: success, 429-then-success with
//! Retry-After, 5xx until giving up, 401 with a message, truncated body, wrong content type,
//! a 50 MB body (capped), a slow server, an invalid payload (GLB / image).

use crate::common;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

use common::{Mock, Recorded, Reply, b64, fast_http, png, unb64};
use foundation_clients::validate::minimal_glb;
use foundation_clients::{
    CallInfo, ClientError, EditOutcome, EditRequest, GeminiEditor, GeminiOptions, HttpOptions,
    ImageEditor, ImageInput, ImageTo3d, MeshFormat, OpenAiEditor, OpenAiOptions, PollOptions,
    Secret, SelfHostedImageTo3d, SelfHostedOptions, TripoImageTo3d, TripoOptions,
};
use serde_json::{Value, json};

const KEY: &str = "sk-test-Zq8rT3vW9xY2pL5mN7kJ";
const PROMPT: &str = "Draw exactly ONE thin red line (#FF0000) along the parting.";
const W: u32 = 16;
const H: u32 = 12;

fn input_png() -> Vec<u8> {
    png(W, H)
}

fn answer_png() -> Vec<u8> {
    let img = image::RgbImage::from_fn(W, H, |x, _| image::Rgb([255, (x * 9) as u8, 0]));
    let mut out = Vec::new();
    image::DynamicImage::ImageRgb8(img)
        .write_to(&mut std::io::Cursor::new(&mut out), image::ImageFormat::Png)
        .unwrap();
    out
}

fn key() -> Secret {
    Secret::new(KEY, "test").unwrap()
}

type Handler = Box<dyn Fn(&Recorded) -> Reply + Send + Sync>;

/// One backend under test.
struct Case {
    name: &'static str,
    /// The provider behaving correctly.
    make_handler: fn() -> Handler,
    /// The authenticated request faults are injected into.
    api_target: fn(&Recorded) -> bool,
    /// The request whose body carries the payload (large/truncated/invalid faults).
    payload_target: fn(&Recorded) -> bool,
    /// Error body in the provider's shape.
    error_body: fn(u16, &str) -> Value,
    /// A well-formed answer whose payload is garbage.
    invalid_payload: fn() -> Reply,
    /// Runs one call against `base`.
    call: fn(&str, HttpOptions) -> Result<CallInfo, ClientError>,
    /// Asserts the requests of a successful call.
    check: fn(&[Recorded]),
}

// ---------------------------------------------------------------- Gemini

fn gemini_handler() -> Handler {
    Box::new(|_req| {
        Reply::json(
            200,
            json!({
                "candidates": [{
                    "content": {"role": "model", "parts": [
                        {"text": "Here is the annotated image."},
                        {"inlineData": {"mimeType": "image/png", "data": b64(&answer_png())}}
                    ]},
                    "finishReason": "STOP"
                }],
                "usageMetadata": {"promptTokenCount": 300}
            }),
        )
    })
}

fn gemini_call(base: &str, http: HttpOptions) -> Result<CallInfo, ClientError> {
    let editor = GeminiEditor::new(
        GeminiOptions::default()
            .with_base_url(format!("{base}/v1beta"))
            .with_http(http),
        key(),
    )?;
    let input = input_png();
    let out = editor.edit_image(&EditRequest::new(
        ImageInput::new(&input, "image/png"),
        PROMPT,
    ))?;
    let EditOutcome::Image(img) = out else {
        panic!("gemini: no image")
    };
    assert_eq!((img.width, img.height), (W, H));
    assert_eq!(img.bytes, answer_png());
    assert_eq!(img.mime, "image/png");
    Ok(img.info)
}

fn gemini_check(reqs: &[Recorded]) {
    assert_eq!(reqs.len(), 1);
    let r = &reqs[0];
    assert_eq!(r.method, "POST");
    assert_eq!(
        r.path,
        "/v1beta/models/gemini-2.5-flash-image:generateContent"
    );
    assert_eq!(r.header("x-goog-api-key"), Some(KEY));
    assert_eq!(
        r.header("authorization"),
        None,
        "Gemini uses x-goog-api-key only"
    );
    assert!(!r.path.contains("key="), "no key in the URL");
    assert!(
        r.header("content-type")
            .unwrap()
            .starts_with("application/json")
    );
    let v = r.json();
    let parts = &v["contents"][0]["parts"];
    assert_eq!(parts[0]["text"], PROMPT);
    assert_eq!(parts[1]["inline_data"]["mime_type"], "image/png");
    assert_eq!(
        unb64(parts[1]["inline_data"]["data"].as_str().unwrap()),
        input_png()
    );
    assert_eq!(
        v["generationConfig"]["responseModalities"],
        json!(["TEXT", "IMAGE"])
    );
}

fn google_error(status: u16, msg: &str) -> Value {
    let s = match status {
        401 => "UNAUTHENTICATED",
        429 => "RESOURCE_EXHAUSTED",
        _ => "INTERNAL",
    };
    json!({"error": {"code": status, "message": msg, "status": s}})
}

fn gemini_invalid() -> Reply {
    Reply::json(
        200,
        json!({"candidates": [{"content": {"parts": [{"inlineData": {"mimeType": "image/png", "data": b64(b"definitely not a png")}}]}}]}),
    )
}

// ---------------------------------------------------------------- OpenAI

fn openai_handler() -> Handler {
    Box::new(|_req| {
        Reply::json(
            200,
            json!({"created": 1_713_833_628, "data": [{"b64_json": b64(&answer_png())}]}),
        )
    })
}

fn openai_call(base: &str, http: HttpOptions) -> Result<CallInfo, ClientError> {
    let editor = OpenAiEditor::new(
        OpenAiOptions::default()
            .with_base_url(format!("{base}/v1"))
            .with_size(Some("auto".into()))
            .with_http(http),
        key(),
    )?;
    let input = input_png();
    let out = editor.edit_image(&EditRequest::new(
        ImageInput::new(&input, "image/png"),
        PROMPT,
    ))?;
    let img = out.into_image().expect("openai: image");
    assert_eq!(img.bytes, answer_png());
    Ok(img.info)
}

fn openai_check(reqs: &[Recorded]) {
    assert_eq!(reqs.len(), 1);
    let r = &reqs[0];
    assert_eq!(
        (r.method.as_str(), r.path.as_str()),
        ("POST", "/v1/images/edits")
    );
    assert_eq!(
        r.header("authorization"),
        Some(format!("Bearer {KEY}").as_str())
    );
    assert!(
        r.header("content-type")
            .unwrap()
            .starts_with("multipart/form-data; boundary=")
    );
    let parts = r.multipart();
    let names: Vec<&str> = parts.iter().map(|p| p.0.as_str()).collect();
    assert_eq!(names, ["model", "prompt", "n", "size", "image"]);
    assert_eq!(r.part("model"), b"gpt-image-1");
    assert_eq!(r.part("prompt"), PROMPT.as_bytes());
    assert_eq!(r.part("size"), b"auto");
    let image = parts.iter().find(|p| p.0 == "image").unwrap();
    assert_eq!(image.1.as_deref(), Some("image.png"));
    assert_eq!(image.2.as_deref(), Some("image/png"));
    assert_eq!(image.3, input_png());
}

fn openai_error(status: u16, msg: &str) -> Value {
    json!({"error": {"message": msg, "type": "invalid_request_error", "param": null, "code": if status == 401 { json!("invalid_api_key") } else { Value::Null }}})
}

fn openai_invalid() -> Reply {
    Reply::json(
        200,
        json!({"created": 1, "data": [{"b64_json": b64(b"\x89PNG but broken")}]}),
    )
}

// ---------------------------------------------------------------- Tripo

fn tripo_handler() -> Handler {
    let polls = Arc::new(AtomicUsize::new(0));
    Box::new(move |req| {
        let host = req.header("host").unwrap_or("127.0.0.1").to_owned();
        match (req.method.as_str(), req.path.as_str()) {
            ("POST", "/v2/openapi/upload/sts") => Reply::json(
                200,
                json!({"code": 0, "data": {"image_token": "ce85f375-3ccc-440b-b847-571588872ec2"}}),
            ),
            ("POST", "/v2/openapi/task") => Reply::json(
                200,
                json!({"code": 0, "data": {"task_id": "1ec04ced-4b87-44f6-a296-beee80777941"}}),
            ),
            ("GET", "/v2/openapi/task/1ec04ced-4b87-44f6-a296-beee80777941") => {
                let n = polls.fetch_add(1, Ordering::SeqCst);
                let (status, progress, output) = match n {
                    0 => ("queued", 0, json!({})),
                    1 => ("running", 60, json!({})),
                    _ => (
                        "success",
                        100,
                        json!({
                            "pbr_model": format!("http://{host}/files/model.glb?X-Amz-Signature=abc"),
                            "rendered_image": format!("http://{host}/files/preview.webp")
                        }),
                    ),
                };
                Reply::json(
                    200,
                    json!({"code": 0, "data": {
                        "task_id": "1ec04ced-4b87-44f6-a296-beee80777941", "type": "image_to_model",
                        "status": status, "input": {}, "output": output, "progress": progress,
                        "create_time": 1_709_048_933
                    }}),
                )
            }
            ("GET", "/files/model.glb?X-Amz-Signature=abc") => {
                Reply::bytes(200, "application/octet-stream", minimal_glb())
            }
            _ => Reply::json(
                404,
                json!({"code": 2001, "message": "not found", "suggestion": "check the path"}),
            ),
        }
    })
}

fn tripo_opts(base: &str, http: HttpOptions) -> TripoOptions {
    TripoOptions::default()
        .with_base_url(format!("{base}/v2/openapi"))
        .with_model_version("v3.0-20250812")
        .with_poll(
            PollOptions::default()
                .with_intervals_ms(1, 2)
                .with_timeout_ms(5_000),
        )
        .with_http(http)
}

fn tripo_call(base: &str, http: HttpOptions) -> Result<CallInfo, ClientError> {
    let lrm = TripoImageTo3d::new(tripo_opts(base, http), key())?;
    let input = input_png();
    let out = lrm.image_to_3d(ImageInput::new(&input, "image/png"))?;
    assert_eq!(out.format, MeshFormat::Glb);
    assert_eq!(out.bytes, minimal_glb());
    assert_eq!(
        out.info.task_id.as_deref(),
        Some("1ec04ced-4b87-44f6-a296-beee80777941")
    );
    Ok(out.info)
}

fn tripo_check(reqs: &[Recorded]) {
    let paths: Vec<String> = reqs
        .iter()
        .map(|r| format!("{} {}", r.method, r.path))
        .collect();
    assert_eq!(
        paths,
        [
            "POST /v2/openapi/upload/sts",
            "POST /v2/openapi/task",
            "GET /v2/openapi/task/1ec04ced-4b87-44f6-a296-beee80777941",
            "GET /v2/openapi/task/1ec04ced-4b87-44f6-a296-beee80777941",
            "GET /v2/openapi/task/1ec04ced-4b87-44f6-a296-beee80777941",
            "GET /files/model.glb?X-Amz-Signature=abc",
        ]
    );
    for r in &reqs[..5] {
        assert_eq!(
            r.header("authorization"),
            Some(format!("Bearer {KEY}").as_str()),
            "{}",
            r.path
        );
    }
    assert_eq!(
        reqs[5].header("authorization"),
        None,
        "the presigned download carries no key"
    );
    let upload = reqs[0].multipart();
    assert_eq!(upload.len(), 1);
    assert_eq!(upload[0].0, "file");
    assert_eq!(upload[0].2.as_deref(), Some("image/png"));
    assert_eq!(upload[0].3, input_png());
    let task = reqs[1].json();
    assert_eq!(
        task,
        json!({
            "type": "image_to_model",
            "model_version": "v3.0-20250812",
            "file": {"type": "png", "file_token": "ce85f375-3ccc-440b-b847-571588872ec2"},
            "texture": true,
            "pbr": false
        })
    );
}

fn tripo_error(status: u16, msg: &str) -> Value {
    let code = match status {
        401 => 1002,
        429 => 2000,
        _ => 1000,
    };
    json!({"code": code, "message": msg, "suggestion": "Please retry later"})
}

fn tripo_invalid() -> Reply {
    Reply::bytes(
        200,
        "model/gltf-binary",
        b"glTF\x02\0\0\0\xff\xff\0\0 this is not really a glb".to_vec(),
    )
}

// ---------------------------------------------------------------- self-hosted

fn selfhosted_handler() -> Handler {
    Box::new(|_req| Reply::bytes(200, "model/gltf-binary", minimal_glb()))
}

fn selfhosted_call(base: &str, http: HttpOptions) -> Result<CallInfo, ClientError> {
    let opts = SelfHostedOptions::for_url(format!("{base}/generate"))
        .with_api_key_env(Some("HAIRGEN_SELFHOSTED_TOKEN".into()))
        .with_http(http);
    let lrm = SelfHostedImageTo3d::new(opts, Some(key()))?;
    let input = input_png();
    let out = lrm.image_to_3d(ImageInput::new(&input, "image/png"))?;
    assert_eq!(out.format, MeshFormat::Glb);
    assert_eq!(out.bytes, minimal_glb());
    Ok(out.info)
}

fn selfhosted_check(reqs: &[Recorded]) {
    assert_eq!(reqs.len(), 1);
    let r = &reqs[0];
    assert_eq!((r.method.as_str(), r.path.as_str()), ("POST", "/generate"));
    assert_eq!(
        r.header("authorization"),
        Some(format!("Bearer {KEY}").as_str())
    );
    assert_eq!(r.part("image"), input_png());
}

fn plain_error(_status: u16, msg: &str) -> Value {
    json!({"detail": msg})
}

fn selfhosted_invalid() -> Reply {
    Reply::bytes(
        200,
        "model/gltf-binary",
        b"\0\0\0\0 garbage instead of a mesh".to_vec(),
    )
}

// ---------------------------------------------------------------- the table

fn cases() -> Vec<Case> {
    vec![
        Case {
            name: "gemini",
            make_handler: gemini_handler,
            api_target: |_| true,
            payload_target: |_| true,
            error_body: google_error,
            invalid_payload: gemini_invalid,
            call: gemini_call,
            check: gemini_check,
        },
        Case {
            name: "openai",
            make_handler: openai_handler,
            api_target: |_| true,
            payload_target: |_| true,
            error_body: openai_error,
            invalid_payload: openai_invalid,
            call: openai_call,
            check: openai_check,
        },
        Case {
            name: "tripo",
            make_handler: tripo_handler,
            api_target: |r| r.method == "POST" && r.path == "/v2/openapi/task",
            payload_target: |r| r.path.starts_with("/files/"),
            error_body: tripo_error,
            invalid_payload: tripo_invalid,
            call: tripo_call,
            check: tripo_check,
        },
        Case {
            name: "selfhosted",
            make_handler: selfhosted_handler,
            api_target: |_| true,
            payload_target: |_| true,
            error_body: plain_error,
            invalid_payload: selfhosted_invalid,
            call: selfhosted_call,
            check: selfhosted_check,
        },
    ]
}

#[derive(Clone, Copy, Debug)]
enum Fault {
    None,
    RateLimitOnce,
    Always(u16),
    Unauthorized,
    Truncated,
    Html,
    Huge { declared: bool },
    Stall,
    InvalidPayload,
}

const UNAUTHORIZED_MSG: &str = "Incorrect API key provided: sk-test-Zq8rT3vW9xY2pL5mN7kJ. You can find your API key in your account.";

/// Starts a mock serving `case` with `fault` injected; returns it and the number of faulted hits.
fn serve(case: &Case, fault: Fault) -> (Mock, Arc<AtomicUsize>) {
    let inner = (case.make_handler)();
    let hits = Arc::new(AtomicUsize::new(0));
    let api_target = case.api_target;
    let payload_target = case.payload_target;
    let error_body = case.error_body;
    let invalid_payload = case.invalid_payload;
    let h = hits.clone();
    let mock = Mock::start(move |req, _| {
        let on_api = api_target(req);
        let on_payload = payload_target(req);
        let faulted = match fault {
            Fault::None => false,
            Fault::Truncated | Fault::Huge { .. } | Fault::InvalidPayload => on_payload,
            _ => on_api,
        };
        if !faulted {
            return inner(req);
        }
        let n = h.fetch_add(1, Ordering::SeqCst);
        let payload_ct = || match inner(req) {
            Reply::Full { headers, .. } => headers
                .into_iter()
                .find(|(k, _)| k == "Content-Type")
                .map(|(_, v)| v)
                .unwrap(),
            _ => unreachable!("handlers answer Full"),
        };
        match fault {
            Fault::None => unreachable!(),
            Fault::RateLimitOnce if n == 0 => {
                Reply::json(429, error_body(429, "Rate limit exceeded, slow down"))
                    .with_header("Retry-After", "1")
            }
            Fault::RateLimitOnce => inner(req),
            Fault::Always(s) => Reply::json(s, error_body(s, "upstream exploded")),
            Fault::Unauthorized => Reply::json(401, error_body(401, UNAUTHORIZED_MSG)),
            Fault::Html => Reply::bytes(
                200,
                "text/html; charset=utf-8",
                b"<html><body>502 Proxy Error</body></html>".to_vec(),
            ),
            Fault::Stall => Reply::Stall(Duration::from_millis(1500)),
            Fault::Truncated => {
                let body = match inner(req) {
                    Reply::Full { body, .. } => body,
                    _ => unreachable!(),
                };
                Reply::Truncated {
                    content_type: payload_ct(),
                    declared: body.len() + 5000,
                    body: body[..body.len() / 2].to_vec(),
                }
            }
            Fault::Huge { declared } => Reply::Zeros {
                content_type: payload_ct(),
                len: 50 * 1024 * 1024,
                declare_length: declared,
            },
            Fault::InvalidPayload => invalid_payload(),
        }
    });
    (mock, hits)
}

/// Runs `f` for every case in parallel; panics name the case.
fn for_each_case(f: impl Fn(&Case) + Sync) {
    let cases = cases();
    std::thread::scope(|s| {
        let handles: Vec<_> = cases.iter().map(|c| (c.name, s.spawn(|| f(c)))).collect();
        for (name, h) in handles {
            if h.join().is_err() {
                panic!("case {name} failed (see the message above)");
            }
        }
    });
}

#[test]
fn success_with_documented_request_shapes() {
    for_each_case(|case| {
        let (mock, _) = serve(case, Fault::None);
        let info =
            (case.call)(&mock.url, fast_http()).unwrap_or_else(|e| panic!("{}: {e}", case.name));
        assert!(info.retry_waits_ms.is_empty(), "{}", case.name);
        assert_eq!(
            info.attempts as usize,
            mock.requests().len(),
            "{}: one attempt per request",
            case.name
        );
        (case.check)(&mock.requests());
    });
}

#[test]
fn rate_limit_then_success_honours_retry_after() {
    for_each_case(|case| {
        let (mock, hits) = serve(case, Fault::RateLimitOnce);
        let info =
            (case.call)(&mock.url, fast_http()).unwrap_or_else(|e| panic!("{}: {e}", case.name));
        assert_eq!(
            info.retry_waits_ms,
            vec![1000],
            "{}: waited Retry-After: 1 s",
            case.name
        );
        assert_eq!(hits.load(Ordering::SeqCst), 2, "{}", case.name);
        assert_eq!(
            info.attempts as usize,
            mock.requests().len(),
            "{}",
            case.name
        );
    });
}

#[test]
fn retry_after_longer_than_the_limit_fails_fast() {
    let case = &cases()[0];
    let (mock, hits) = serve(case, Fault::RateLimitOnce);
    let mut http = fast_http();
    http.retry.max_retry_after_ms = 500;
    let err = (case.call)(&mock.url, http).unwrap_err();
    assert!(
        matches!(
            err,
            ClientError::RateLimited {
                retry_after_s: 1,
                limit_ms: 500,
                ..
            }
        ),
        "{err}"
    );
    assert_eq!(hits.load(Ordering::SeqCst), 1);
}

#[test]
fn server_errors_until_giving_up() {
    for_each_case(|case| {
        for status in [500, 503] {
            let (mock, hits) = serve(case, Fault::Always(status));
            let err = (case.call)(&mock.url, fast_http()).unwrap_err();
            match &err {
                ClientError::RetriesExhausted { attempts, last, .. } => {
                    assert_eq!(*attempts, 3, "{}", case.name);
                    assert!(
                        last.contains(&format!("HTTP {status}")),
                        "{}: {last}",
                        case.name
                    );
                    assert!(
                        last.contains("upstream exploded"),
                        "{}: provider message kept: {last}",
                        case.name
                    );
                }
                other => panic!("{}: expected RetriesExhausted, got {other:?}", case.name),
            }
            assert_eq!(
                hits.load(Ordering::SeqCst),
                3,
                "{}: exactly max_attempts requests",
                case.name
            );
        }
    });
}

#[test]
fn unauthorized_carries_the_provider_message_without_the_key() {
    for_each_case(|case| {
        let (mock, hits) = serve(case, Fault::Unauthorized);
        let err = (case.call)(&mock.url, fast_http()).unwrap_err();
        let ClientError::Rejected {
            status,
            message,
            hint,
            ..
        } = &err
        else {
            panic!("{}: expected Rejected, got {err:?}", case.name)
        };
        assert_eq!(*status, 401, "{}", case.name);
        assert!(
            message.contains("Incorrect API key provided: [REDACTED]"),
            "{}: {message}",
            case.name
        );
        assert!(hint.contains("API key"), "{}: {hint}", case.name);
        for text in [err.to_string(), format!("{err:?}")] {
            assert!(!text.contains(KEY), "{}: key leaked into {text}", case.name);
        }
        assert_eq!(
            hits.load(Ordering::SeqCst),
            1,
            "{}: 401 is not retried",
            case.name
        );
    });
}

#[test]
fn truncated_body_is_a_transport_failure() {
    for_each_case(|case| {
        let (mock, hits) = serve(case, Fault::Truncated);
        let err = (case.call)(&mock.url, fast_http()).unwrap_err();
        match &err {
            ClientError::RetriesExhausted { last, .. } => {
                assert!(
                    last.contains("connection error") || last.contains("malformed"),
                    "{}: {last}",
                    case.name
                )
            }
            other => panic!(
                "{}: expected RetriesExhausted after truncation, got {other:?}",
                case.name
            ),
        }
        assert_eq!(hits.load(Ordering::SeqCst), 3, "{}", case.name);
    });
}

#[test]
fn wrong_content_type_is_reported_with_a_snippet() {
    for_each_case(|case| {
        let (mock, _) = serve(case, Fault::Html);
        let err = (case.call)(&mock.url, fast_http()).unwrap_err();
        let ClientError::UnexpectedContentType { got, snippet, .. } = &err else {
            panic!("{}: expected UnexpectedContentType, got {err:?}", case.name)
        };
        assert!(got.starts_with("text/html"), "{}", case.name);
        assert!(
            snippet.contains("502 Proxy Error"),
            "{}: {snippet}",
            case.name
        );
    });
}

#[test]
fn fifty_megabyte_body_is_capped() {
    for_each_case(|case| {
        for declared in [true, false] {
            let (mock, _) = serve(case, Fault::Huge { declared });
            let http = fast_http().with_max_response_bytes(1024 * 1024);
            let err = (case.call)(&mock.url, http).unwrap_err();
            assert!(
                matches!(
                    err,
                    ClientError::ResponseTooLarge {
                        limit_bytes: 1_048_576,
                        ..
                    }
                ),
                "{} (declared length: {declared}): {err:?}",
                case.name
            );
        }
    });
}

#[test]
fn slow_server_times_out_without_retrying() {
    for_each_case(|case| {
        let (mock, hits) = serve(case, Fault::Stall);
        let err = (case.call)(&mock.url, fast_http()).unwrap_err();
        assert!(
            matches!(
                err,
                ClientError::Timeout {
                    phase: "read",
                    limit_ms: 300,
                    ..
                }
            ),
            "{}: {err:?}",
            case.name
        );
        assert_eq!(hits.load(Ordering::SeqCst), 1, "{}", case.name);
    });
}

#[test]
fn invalid_payload_is_rejected() {
    for_each_case(|case| {
        let (mock, _) = serve(case, Fault::InvalidPayload);
        let err = (case.call)(&mock.url, fast_http()).unwrap_err();
        let ok = match case.name {
            "gemini" | "openai" => matches!(err, ClientError::InvalidImage { .. }),
            _ => matches!(err, ClientError::InvalidGlb { .. }),
        };
        assert!(ok, "{}: {err:?}", case.name);
    });
}

#[test]
fn connection_refused_is_retried_then_reported() {
    // Bind and drop a listener: nothing listens on that port any more.
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let err = gemini_call(&format!("http://127.0.0.1:{port}"), fast_http()).unwrap_err();
    assert!(
        matches!(err, ClientError::RetriesExhausted { attempts: 3, .. }),
        "{err:?}"
    );
}

// ---------------------------------------------------------------- backend-specific behaviour

#[test]
fn gemini_without_image_reports_why() {
    let mock = Mock::start(|_, _| {
        Reply::json(
            200,
            json!({"candidates": [{"content": {"parts": [{"text": "I can't edit this image."}]}, "finishReason": "IMAGE_SAFETY"}],
                   "promptFeedback": {"blockReason": "OTHER"}}),
        )
    });
    let err = gemini_call(&mock.url, fast_http()).unwrap_err();
    let ClientError::NoImage { reason, .. } = &err else {
        panic!("{err:?}")
    };
    assert!(
        reason.contains("IMAGE_SAFETY")
            && reason.contains("OTHER")
            && reason.contains("can't edit"),
        "{reason}"
    );
}

#[test]
fn gemini_answer_of_the_wrong_size_or_black_is_rejected() {
    for (bytes, want) in [
        (png(W * 2, H * 2), "size"),
        (common::black_png(W, H), "black"),
    ] {
        let data = b64(&bytes);
        let mock = Mock::start(move |_, _| {
            Reply::json(
                200,
                json!({"candidates": [{"content": {"parts": [{"inline_data": {"mime_type": "image/png", "data": data}}]}}]}),
            )
        });
        let err = gemini_call(&mock.url, fast_http()).unwrap_err();
        match want {
            "size" => assert!(
                matches!(
                    err,
                    ClientError::ImageSizeMismatch {
                        expected_width: W,
                        got_width: 32,
                        ..
                    }
                ),
                "{err:?}"
            ),
            _ => assert!(matches!(err, ClientError::BlackImage { .. }), "{err:?}"),
        }
    }
}

#[test]
fn openai_url_answer_is_not_an_image() {
    let mock = Mock::start(|_, _| {
        Reply::json(
            200,
            json!({"data": [{"url": "https://example.invalid/x.png"}]}),
        )
    });
    let err = openai_call(&mock.url, fast_http()).unwrap_err();
    assert!(matches!(err, ClientError::NoImage { .. }), "{err:?}");
}

fn tripo_with_poll_answer(status: &'static str) -> Mock {
    Mock::start(
        move |req, _| match (req.method.as_str(), req.path.as_str()) {
            ("POST", "/v2/openapi/upload/sts") => {
                Reply::json(200, json!({"code": 0, "data": {"file_token": "tok"}}))
            }
            ("POST", "/v2/openapi/task") => {
                Reply::json(200, json!({"code": 0, "data": {"task_id": "t-1"}}))
            }
            ("GET", "/v2/openapi/task/t-1") => Reply::json(
                200,
                json!({"code": 0, "data": {"task_id": "t-1", "status": status, "output": {}, "progress": 10}}),
            ),
            _ => Reply::json(404, json!({"code": 2001, "message": "Task not found."})),
        },
    )
}

#[test]
fn tripo_failed_task_and_poll_timeout() {
    let input = input_png();
    for status in ["failed", "banned", "expired"] {
        let mock = tripo_with_poll_answer(status);
        let lrm = TripoImageTo3d::new(tripo_opts(&mock.url, fast_http()), key()).unwrap();
        let err = lrm
            .image_to_3d(ImageInput::new(&input, "image/png"))
            .unwrap_err();
        let ClientError::TaskFailed {
            task_id, status: s, ..
        } = &err
        else {
            panic!("{err:?}")
        };
        assert_eq!((task_id.as_str(), s.as_str()), ("t-1", status));
    }
    let mock = tripo_with_poll_answer("running");
    let opts = tripo_opts(&mock.url, fast_http()).with_poll(
        PollOptions::default()
            .with_intervals_ms(5, 10)
            .with_timeout_ms(60),
    );
    let lrm = TripoImageTo3d::new(opts, key()).unwrap();
    let err = lrm
        .image_to_3d(ImageInput::new(&input, "image/png"))
        .unwrap_err();
    let ClientError::PollTimeout { last_status, .. } = &err else {
        panic!("{err:?}")
    };
    assert_eq!(last_status, "running");
    let polls = mock
        .requests()
        .iter()
        .filter(|r| r.path == "/v2/openapi/task/t-1")
        .count();
    assert!(
        (2..=20).contains(&polls),
        "polled {polls} times in 60 ms with 5–10 ms intervals"
    );
}

#[test]
fn tripo_error_envelope_with_http_200_is_rejected() {
    let mock = Mock::start(|req, _| match req.path.as_str() {
        "/v2/openapi/upload/sts" => {
            Reply::json(200, json!({"code": 0, "data": {"image_token": "tok"}}))
        }
        _ => Reply::json(
            200,
            json!({"code": 2010, "message": "You need more credits to start a new task.", "suggestion": "Review your usage at Billing"}),
        ),
    });
    let lrm = TripoImageTo3d::new(tripo_opts(&mock.url, fast_http()), key()).unwrap();
    let input = input_png();
    let err = lrm
        .image_to_3d(ImageInput::new(&input, "image/png"))
        .unwrap_err();
    let ClientError::Rejected { message, .. } = &err else {
        panic!("{err:?}")
    };
    assert!(
        message.contains("more credits") && message.contains("2010"),
        "{message}"
    );
}

#[test]
fn selfhosted_raw_upload_and_obj_answer() {
    let obj = b"# from my server\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n".to_vec();
    let body = obj.clone();
    let mock = Mock::start(move |_, _| Reply::bytes(200, "model/obj", body.clone()));
    let opts = SelfHostedOptions::for_url(format!("{}/mesh", mock.url))
        .with_upload(foundation_clients::UploadStyle::Raw)
        .with_http(fast_http());
    let lrm = SelfHostedImageTo3d::new(opts, None).unwrap();
    let input = input_png();
    let out = lrm
        .image_to_3d(ImageInput::new(&input, "image/png"))
        .unwrap();
    assert_eq!(out.format, MeshFormat::Obj);
    assert_eq!(out.bytes, obj);
    let reqs = mock.requests();
    assert_eq!(reqs[0].header("content-type"), Some("image/png"));
    assert_eq!(reqs[0].header("authorization"), None);
    assert_eq!(reqs[0].body, input);
}

#[test]
fn redirects_are_not_followed_with_credentials() {
    let mock = Mock::start(|req, _| {
        if req.path.starts_with("/v1beta") {
            Reply::bytes(307, "text/plain", Vec::new())
                .with_header("Location", "http://127.0.0.1:9/elsewhere?token=x")
        } else {
            Reply::json(500, json!({}))
        }
    });
    let err = gemini_call(&mock.url, fast_http()).unwrap_err();
    let ClientError::Rejected {
        status: 307, hint, ..
    } = &err
    else {
        panic!("{err:?}")
    };
    assert!(
        hint.contains("redirect") && !hint.contains("token=x"),
        "{hint}"
    );
    assert_eq!(mock.requests().len(), 1);
}

#[test]
fn client_errors_carry_message_and_hint_and_are_not_retried() {
    for (status, msg, hint_part) in [
        (400, "Invalid value for 'size'", "request was invalid"),
        (
            403,
            "You need more credits to start a new task.",
            "permission or credits",
        ),
        (
            404,
            "models/gemini-9 is not found for API version v1beta",
            "check the base URL",
        ),
    ] {
        let mock = Mock::start(move |_, _| Reply::json(status, google_error(status, msg)));
        let err = gemini_call(&mock.url, fast_http()).unwrap_err();
        let ClientError::Rejected {
            status: s,
            message,
            hint,
            ..
        } = &err
        else {
            panic!("{err:?}")
        };
        assert_eq!(*s, status);
        assert!(message.contains(msg), "{message}");
        assert!(hint.contains(hint_part), "{hint}");
        assert_eq!(mock.requests().len(), 1, "HTTP {status} is not retried");
    }
}

#[test]
fn backends_are_send_and_sync() {
    fn ok<T: Send + Sync>() {}
    ok::<GeminiEditor>();
    ok::<OpenAiEditor>();
    ok::<TripoImageTo3d>();
    ok::<SelfHostedImageTo3d>();
    ok::<foundation_clients::CommandEditor>();
    ok::<foundation_clients::ReplayEditor>();
    ok::<foundation_clients::CachedEditor<GeminiEditor>>();
}
