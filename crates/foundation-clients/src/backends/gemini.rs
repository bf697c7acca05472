//! Google Gemini image models ("Nano Banana") through `generateContent`.
//!
//! Request: `POST {base_url}/models/{model}:generateContent`, header `x-goog-api-key: <key>`, body
//!
//! ```json
//! {"contents":[{"role":"user","parts":[{"text":"<prompt>"},
//!                                      {"inline_data":{"mime_type":"image/png","data":"<base64>"}}]}],
//!  "generationConfig":{"responseModalities":["TEXT","IMAGE"]}}
//! ```
//!
//! Response: the first `candidates[].content.parts[]` with `inlineData` (or `inline_data`) whose
//! MIME type is an image; its base64 `data` is the answer. With no image part the error carries
//! `finishReason`, `promptFeedback.blockReason` and whatever text the model wrote.
//! Errors: `{"error":{"code","message","status"}}`.
//!
//! [`GeminiLandmarks`] asks a text model for facial landmarks through the same endpoint: the
//! prompt ([`DEFAULT_LANDMARK_PROMPT`]) and one image in, `responseMimeType: application/json`,
//! and the first JSON object found in the answer's text parts (code fences allowed) is read as
//! `{"left_eye":[x,y],…}` in pixels.

use base64::Engine as _;
use serde::{Deserialize, Serialize};
use serde_json::json;
use sha2::{Digest, Sha256};

use crate::backends::replay::parse_landmarks;
use crate::backends::{check_model_id, finish_edit, params_json};
use crate::error::ClientError;
use crate::http::{Auth, Expect, HttpClient, HttpOptions, Request, check_base_url, join_url};
use crate::secret::{GEMINI_API_KEY_ENV, Secret};
use crate::types::{
    BackendId, CallInfo, EditOutcome, EditRequest, ImageEditor, ImageInput, LandmarkDetector,
    Landmarks,
};
use crate::validate::ImageChecks;

/// Default API root.
pub const DEFAULT_GEMINI_BASE_URL: &str = "https://generativelanguage.googleapis.com/v1beta";
/// Default model ("Nano Banana"). The paper used "Nano Banana 2"; set its id when available to you.
pub const DEFAULT_GEMINI_MODEL: &str = "gemini-2.5-flash-image";
/// Default model of [`GeminiLandmarks`] (a text-answering multimodal model).
pub const DEFAULT_GEMINI_LANDMARK_MODEL: &str = "gemini-2.5-flash";
/// Default prompt of [`GeminiLandmarks`]: the four landmarks the alignment uses, as pixel JSON.
pub const DEFAULT_LANDMARK_PROMPT: &str = "This is a render of a 3D head model seen from the front. \
Locate these facial landmarks in pixel coordinates of this image (x to the right, y down, origin at \
the top-left corner): the centre of the subject's left eye (on the image's right side), the centre \
of the subject's right eye, the tip of the nose, and the bottom of the chin. Answer with JSON only, \
exactly this shape: {\"left_eye\":[x,y],\"right_eye\":[x,y],\"nose_tip\":[x,y],\"chin\":[x,y]}. \
Leave out a landmark you cannot see; answer {} if there is no face.";

/// Options of [`GeminiEditor`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
#[non_exhaustive]
pub struct GeminiOptions {
    /// API root (default [`DEFAULT_GEMINI_BASE_URL`]); tests point it at 127.0.0.1.
    pub base_url: String,
    /// Model id (default [`DEFAULT_GEMINI_MODEL`]).
    pub model: String,
    /// Environment variable holding the key (default `GEMINI_API_KEY`).
    pub api_key_env: String,
    /// `generationConfig.responseModalities` (default `["TEXT", "IMAGE"]`).
    pub response_modalities: Vec<String>,
    /// `generationConfig.temperature`, if set.
    pub temperature: Option<f32>,
    /// Checks applied to the answer.
    pub image_checks: ImageChecks,
    /// Timeouts, size cap, retries.
    pub http: HttpOptions,
}

impl Default for GeminiOptions {
    fn default() -> Self {
        GeminiOptions {
            base_url: DEFAULT_GEMINI_BASE_URL.to_owned(),
            model: DEFAULT_GEMINI_MODEL.to_owned(),
            api_key_env: GEMINI_API_KEY_ENV.to_owned(),
            response_modalities: vec!["TEXT".to_owned(), "IMAGE".to_owned()],
            temperature: None,
            image_checks: ImageChecks::default(),
            http: HttpOptions::default(),
        }
    }
}

impl GeminiOptions {
    /// Sets [`Self::base_url`].
    pub fn with_base_url(mut self, v: impl Into<String>) -> Self {
        self.base_url = v.into();
        self
    }
    /// Sets [`Self::model`].
    pub fn with_model(mut self, v: impl Into<String>) -> Self {
        self.model = v.into();
        self
    }
    /// Sets [`Self::http`].
    pub fn with_http(mut self, v: HttpOptions) -> Self {
        self.http = v;
        self
    }
    /// The defaults with [`DEFAULT_GEMINI_LANDMARK_MODEL`] (for [`GeminiLandmarks`]).
    pub fn landmarks() -> Self {
        GeminiOptions::default().with_model(DEFAULT_GEMINI_LANDMARK_MODEL)
    }
    /// Sets [`Self::image_checks`].
    pub fn with_image_checks(mut self, v: ImageChecks) -> Self {
        self.image_checks = v;
        self
    }
}

/// The Gemini `generateContent` image editor.
#[derive(Debug)]
pub struct GeminiEditor {
    opts: GeminiOptions,
    client: HttpClient,
}

impl GeminiEditor {
    /// A client using `key`.
    ///
    /// # Errors
    /// [`ClientError::InvalidConfig`] for a bad URL/model id/HTTP option.
    pub fn new(opts: GeminiOptions, key: Secret) -> Result<Self, ClientError> {
        check_base_url("gemini", &opts.base_url)?;
        check_model_id("gemini", &opts.model)?;
        let client = HttpClient::new("gemini", &opts.http, Some(key), Some(&opts.api_key_env))?;
        Ok(GeminiEditor { opts, client })
    }

    /// A client reading the key from `opts.api_key_env`.
    ///
    /// # Errors
    /// [`ClientError::MissingApiKey`] and as [`Self::new`].
    pub fn from_env(opts: GeminiOptions) -> Result<Self, ClientError> {
        let key = Secret::from_env(&opts.api_key_env)?;
        GeminiEditor::new(opts, key)
    }

    fn extract_image(&self, v: &serde_json::Value) -> Result<Vec<u8>, ClientError> {
        let provider = "gemini";
        let candidates = v.get("candidates").and_then(|c| c.as_array());
        let mut texts = Vec::new();
        let mut finish = Vec::new();
        for cand in candidates.into_iter().flatten() {
            if let Some(r) = cand.get("finishReason").and_then(|r| r.as_str()) {
                finish.push(r.to_owned());
            }
            let parts = cand.pointer("/content/parts").and_then(|p| p.as_array());
            for part in parts.into_iter().flatten() {
                if let Some(t) = part.get("text").and_then(|t| t.as_str()) {
                    texts.push(t.to_owned());
                }
                let inline = part.get("inlineData").or_else(|| part.get("inline_data"));
                let Some(inline) = inline else { continue };
                let mime = inline
                    .get("mimeType")
                    .or_else(|| inline.get("mime_type"))
                    .and_then(|m| m.as_str())
                    .unwrap_or("");
                if !mime.starts_with("image/") {
                    continue;
                }
                let data = inline.get("data").and_then(|d| d.as_str()).ok_or_else(|| {
                    ClientError::InvalidResponse {
                        provider: provider.to_owned(),
                        reason: "inlineData without data".to_owned(),
                    }
                })?;
                return base64::engine::general_purpose::STANDARD
                    .decode(data.trim())
                    .map_err(|e| ClientError::InvalidResponse {
                        provider: provider.to_owned(),
                        reason: format!("inlineData.data is not base64 ({e})"),
                    });
            }
        }
        let mut reason = Vec::new();
        if let Some(b) = v
            .pointer("/promptFeedback/blockReason")
            .and_then(|b| b.as_str())
        {
            reason.push(format!("prompt blocked: {b}"));
        }
        if !finish.is_empty() {
            reason.push(format!("finishReason {}", finish.join(", ")));
        }
        if candidates.is_none_or(|c| c.is_empty()) {
            reason.push("no candidates".to_owned());
        }
        if !texts.is_empty() {
            let t: String = texts.join(" ").chars().take(400).collect();
            reason.push(format!("model said: {t:?}"));
        }
        Err(ClientError::NoImage {
            provider: provider.to_owned(),
            reason: self.client.redact(&reason.join("; ")),
        })
    }
}

impl ImageEditor for GeminiEditor {
    fn id(&self) -> BackendId {
        BackendId {
            backend: "gemini".to_owned(),
            model: self.opts.model.clone(),
            params: params_json(json!({
                "response_modalities": self.opts.response_modalities,
                "temperature": self.opts.temperature,
            })),
        }
    }

    fn edit_image(&self, request: &EditRequest<'_>) -> Result<EditOutcome, ClientError> {
        request.image.extension()?;
        let mut info = CallInfo::new(self.id());
        let mut generation = json!({ "responseModalities": self.opts.response_modalities });
        if let Some(t) = self.opts.temperature {
            generation["temperature"] = json!(t);
        }
        if let Some(t) = request.target {
            tracing::info!(view = t.view, kind = ?t.kind, model = %self.opts.model, "gemini edit");
        }
        let v = generate_content(
            &self.client,
            &self.opts,
            request.prompt,
            request.image,
            generation,
            &mut info,
        )?;
        let bytes = self.extract_image(&v)?;
        finish_edit(
            bytes,
            request,
            &self.opts.image_checks,
            "gemini answer",
            info,
        )
    }
}

/// One `generateContent` call: `prompt` + `image` in, the reply's JSON out.
fn generate_content(
    client: &HttpClient,
    opts: &GeminiOptions,
    prompt: &str,
    image: ImageInput<'_>,
    generation: serde_json::Value,
    info: &mut CallInfo,
) -> Result<serde_json::Value, ClientError> {
    let body = json!({
        "contents": [{
            "role": "user",
            "parts": [
                { "text": prompt },
                { "inline_data": {
                    "mime_type": image.mime,
                    "data": base64::engine::general_purpose::STANDARD.encode(image.bytes),
                }},
            ],
        }],
        "generationConfig": generation,
    });
    let url = join_url(
        &opts.base_url,
        &format!("models/{}:generateContent", opts.model),
    );
    let reply = client.execute(
        &Request::post_json(url, Auth::Header("x-goog-api-key"), Expect::Json, &body),
        info,
    )?;
    reply.json("gemini")
}

/// Facial landmarks from a Gemini text model (see the module docs).
#[derive(Debug)]
pub struct GeminiLandmarks {
    opts: GeminiOptions,
    prompt: String,
    client: HttpClient,
}

impl GeminiLandmarks {
    /// A client using `key`, with [`DEFAULT_LANDMARK_PROMPT`]. `opts.model` is used as given: pass
    /// [`GeminiOptions::landmarks`] for the text model default.
    ///
    /// # Errors
    /// [`ClientError::InvalidConfig`] for a bad URL/model id/HTTP option.
    pub fn new(opts: GeminiOptions, key: Secret) -> Result<Self, ClientError> {
        check_base_url("gemini", &opts.base_url)?;
        check_model_id("gemini", &opts.model)?;
        let client = HttpClient::new("gemini", &opts.http, Some(key), Some(&opts.api_key_env))?;
        Ok(GeminiLandmarks {
            opts,
            prompt: DEFAULT_LANDMARK_PROMPT.to_owned(),
            client,
        })
    }

    /// A client reading the key from `opts.api_key_env`.
    ///
    /// # Errors
    /// [`ClientError::MissingApiKey`] and as [`Self::new`].
    pub fn from_env(opts: GeminiOptions) -> Result<Self, ClientError> {
        let key = Secret::from_env(&opts.api_key_env)?;
        GeminiLandmarks::new(opts, key)
    }

    /// Replaces the prompt.
    pub fn with_prompt(mut self, prompt: impl Into<String>) -> Self {
        self.prompt = prompt.into();
        self
    }
}

/// The first balanced `{…}` of `text` (the model may wrap its JSON in prose or code fences).
fn first_json_object(text: &str) -> Option<&str> {
    let start = text.find('{')?;
    let mut depth = 0usize;
    let mut in_string = false;
    let mut escaped = false;
    for (i, c) in text[start..].char_indices() {
        if in_string {
            match c {
                _ if escaped => escaped = false,
                '\\' => escaped = true,
                '"' => in_string = false,
                _ => {}
            }
            continue;
        }
        match c {
            '"' => in_string = true,
            '{' => depth += 1,
            '}' => {
                depth -= 1;
                if depth == 0 {
                    return Some(&text[start..=start + i]);
                }
            }
            _ => {}
        }
    }
    None
}

impl LandmarkDetector for GeminiLandmarks {
    fn id(&self) -> BackendId {
        BackendId {
            backend: "gemini".to_owned(),
            model: self.opts.model.clone(),
            params: params_json(json!({
                "task": "landmarks",
                "prompt_sha256": crate::http::hex(&Sha256::digest(self.prompt.as_bytes())),
                "temperature": self.opts.temperature,
            })),
        }
    }

    fn detect_landmarks(&self, image: ImageInput<'_>) -> Result<Landmarks, ClientError> {
        image.extension()?;
        let mut info = CallInfo::new(self.id());
        let mut generation = json!({
            "responseModalities": ["TEXT"],
            "responseMimeType": "application/json",
        });
        if let Some(t) = self.opts.temperature {
            generation["temperature"] = json!(t);
        }
        let v = generate_content(
            &self.client,
            &self.opts,
            &self.prompt,
            image,
            generation,
            &mut info,
        )?;
        let text: String = v
            .get("candidates")
            .and_then(|c| c.as_array())
            .into_iter()
            .flatten()
            .filter_map(|c| c.pointer("/content/parts").and_then(|p| p.as_array()))
            .flatten()
            .filter_map(|p| p.get("text").and_then(|t| t.as_str()))
            .collect::<Vec<_>>()
            .join("\n");
        let Some(obj) = first_json_object(&text) else {
            let said: String = text.chars().take(200).collect();
            return Err(ClientError::InvalidLandmarks {
                what: "gemini answer".to_owned(),
                reason: self.client.redact(&format!(
                    "no JSON object in the answer (model said: {said:?})"
                )),
            });
        };
        parse_landmarks(obj.as_bytes(), "gemini answer")
    }
}
