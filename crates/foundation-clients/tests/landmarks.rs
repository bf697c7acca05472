//! The landmark detectors: Gemini's text answer against a loopback mock (request shape, JSON in
//! prose or code fences, no JSON, malformed points, HTTP errors), and the config builder.

use crate::common;
use common::{Mock, Reply, fast_http, png, unb64};
use foundation_clients::{
    ClientError, GeminiLandmarks, GeminiOptions, ImageInput, LandmarkConfig, LandmarkDetector,
    Secret, build_landmarks,
};
use serde_json::json;

const KEY: &str = "sk-test-Lm4rK5sQ8wE1";

fn detector(base: &str) -> GeminiLandmarks {
    GeminiLandmarks::new(
        GeminiOptions::landmarks()
            .with_base_url(format!("{base}/v1beta"))
            .with_http(fast_http()),
        Secret::new(KEY, "test").unwrap(),
    )
    .unwrap()
}

fn answer(text: &str) -> Reply {
    Reply::json(
        200,
        json!({"candidates": [{"content": {"role": "model", "parts": [{"text": text}]},
                               "finishReason": "STOP"}]}),
    )
}

#[test]
fn gemini_landmarks_request_shape_and_fenced_json() {
    let mock = Mock::start(|_, _| {
        answer(
            "Sure! ```json\n{\"left_eye\": [40.5, 30], \"right_eye\": [20, 30.25],\n \
             \"nose_tip\": [30, 45], \"chin\": [30, 70]}\n```",
        )
    });
    let img = png(64, 80);
    let l = detector(&mock.url)
        .detect_landmarks(ImageInput::new(&img, "image/png"))
        .unwrap();
    assert_eq!(l.points.len(), 4);
    assert_eq!(l.points["left_eye"], [40.5, 30.0]);
    assert_eq!(l.points["right_eye"], [20.0, 30.25]);
    assert_eq!(l.points["chin"], [30.0, 70.0]);

    let reqs = mock.requests();
    assert_eq!(reqs.len(), 1);
    let r = &reqs[0];
    assert_eq!(r.path, "/v1beta/models/gemini-2.5-flash:generateContent");
    assert_eq!(r.header("x-goog-api-key"), Some(KEY));
    let v = r.json();
    let parts = &v["contents"][0]["parts"];
    assert!(parts[0]["text"].as_str().unwrap().contains("nose"));
    assert_eq!(
        unb64(parts[1]["inline_data"]["data"].as_str().unwrap()),
        img
    );
    assert_eq!(
        v["generationConfig"]["responseMimeType"],
        "application/json"
    );
    assert_eq!(v["generationConfig"]["responseModalities"], json!(["TEXT"]));
}

#[test]
fn gemini_landmarks_empty_object_is_no_evidence_and_braces_in_strings_are_skipped() {
    let mock = Mock::start(|_, _| answer("No face here: {}"));
    let img = png(8, 8);
    let l = detector(&mock.url)
        .detect_landmarks(ImageInput::new(&img, "image/png"))
        .unwrap();
    assert!(l.is_empty());

    let mock = Mock::start(|_, _| answer("{\"note}\": [1, 2], \"chin\": [3, 4]} trailing }"));
    let l = detector(&mock.url)
        .detect_landmarks(ImageInput::new(&img, "image/png"))
        .unwrap();
    assert_eq!(l.points["chin"], [3.0, 4.0]);
    assert_eq!(l.points["note}"], [1.0, 2.0]);
}

#[test]
fn gemini_landmarks_bad_answers_are_typed_errors() {
    let img = png(8, 8);
    for (text, needle) in [
        ("I cannot help with that.", "no JSON object"),
        ("{\"left_eye\": [1]}", "left_eye"),
        ("{\"left_eye\": \"here\"}", "left_eye"),
        ("{\"left_eye\": [1, 2]", "no JSON object"),
    ] {
        let t = text.to_string();
        let mock = Mock::start(move |_, _| answer(&t));
        let err = detector(&mock.url)
            .detect_landmarks(ImageInput::new(&img, "image/png"))
            .unwrap_err();
        let ClientError::InvalidLandmarks { reason, .. } = &err else {
            panic!("{text}: {err:?}")
        };
        assert!(reason.contains(needle), "{text}: {reason}");
    }
    // An HTTP error is reported as such, with the key redacted.
    let mock = Mock::start(|_, _| {
        Reply::json(
            403,
            json!({"error": {"code": 403, "message": format!("key {KEY} denied"), "status": "PERMISSION_DENIED"}}),
        )
    });
    let err = detector(&mock.url)
        .detect_landmarks(ImageInput::new(&img, "image/png"))
        .unwrap_err();
    assert!(!err.to_string().contains(KEY), "{err}");
    assert!(
        !matches!(err, ClientError::InvalidLandmarks { .. }),
        "{err:?}"
    );
}

#[test]
fn landmark_config_round_trips_and_builds() {
    let cfg: LandmarkConfig = toml::from_str("backend = \"replay\"\npath = \"lm.json\"\n").unwrap();
    let back: LandmarkConfig = toml::from_str(&toml::to_string(&cfg).unwrap()).unwrap();
    assert_eq!(back, cfg);
    let dir = std::env::temp_dir().join(format!("fc-landmarks-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("landmarks.json"), br#"{"nose_tip":[5,6]}"#).unwrap();
    let d = build_landmarks(&LandmarkConfig::Replay { path: dir.clone() }, None).unwrap();
    let l = d
        .detect_landmarks(ImageInput::new(&png(4, 4), "image/png"))
        .unwrap();
    assert_eq!(l.points["nose_tip"], [5.0, 6.0]);
    std::fs::remove_dir_all(&dir).unwrap();

    let gem: LandmarkConfig =
        toml::from_str("backend = \"gemini\"\napi_key_env = \"HAIRGEN_TEST_UNSET_KEY_VAR_2\"\n")
            .unwrap();
    assert!(matches!(
        build_landmarks(&gem, None),
        Err(ClientError::MissingApiKey { .. })
    ));
    let d = build_landmarks(&gem, Some(Secret::new("k-abcdef12", "test").unwrap())).unwrap();
    assert_eq!(d.id().backend, "gemini");
}
