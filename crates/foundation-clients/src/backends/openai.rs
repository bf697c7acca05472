//! OpenAI image edits (`gpt-image-1`).
//!
//! Request: `POST {base_url}/images/edits`, header `Authorization: Bearer <key>`, body
//! `multipart/form-data` with fields `model`, `prompt`, `n = 1`, the file `image` and, when set,
//! `size`, `quality`, `input_fidelity`. Response: `{"created":…, "data":[{"b64_json":"<base64>"}]}`.
//! Errors: `{"error":{"message","type","code"}}`.

use base64::Engine as _;
use serde::{Deserialize, Serialize};
use serde_json::json;

use crate::backends::{finish_edit, params_json};
use crate::error::ClientError;
use crate::http::{
    Auth, Expect, HttpClient, HttpOptions, Multipart, Request, check_base_url, join_url,
};
use crate::secret::{OPENAI_API_KEY_ENV, Secret};
use crate::types::{BackendId, CallInfo, EditOutcome, EditRequest, ImageEditor};
use crate::validate::ImageChecks;

/// Default API root.
pub const DEFAULT_OPENAI_BASE_URL: &str = "https://api.openai.com/v1";
/// Default model.
pub const DEFAULT_OPENAI_MODEL: &str = "gpt-image-1";

/// Options of [`OpenAiEditor`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
#[non_exhaustive]
pub struct OpenAiOptions {
    /// API root (default [`DEFAULT_OPENAI_BASE_URL`]).
    pub base_url: String,
    /// Model (default [`DEFAULT_OPENAI_MODEL`]).
    pub model: String,
    /// Environment variable holding the key (default `OPENAI_API_KEY`).
    pub api_key_env: String,
    /// `size` field (`1024x1024`, `1536x1024`, `auto`, ...); omitted when `None`.
    pub size: Option<String>,
    /// `quality` field (`low`, `medium`, `high`, `auto`); omitted when `None`.
    pub quality: Option<String>,
    /// `input_fidelity` field (`high` keeps the input's structure closer); omitted when `None`.
    pub input_fidelity: Option<String>,
    /// Checks applied to the answer.
    pub image_checks: ImageChecks,
    /// Timeouts, size cap, retries.
    pub http: HttpOptions,
}

impl Default for OpenAiOptions {
    fn default() -> Self {
        OpenAiOptions {
            base_url: DEFAULT_OPENAI_BASE_URL.to_owned(),
            model: DEFAULT_OPENAI_MODEL.to_owned(),
            api_key_env: OPENAI_API_KEY_ENV.to_owned(),
            size: None,
            quality: None,
            input_fidelity: None,
            image_checks: ImageChecks::default(),
            http: HttpOptions::default(),
        }
    }
}

impl OpenAiOptions {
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
    /// Sets [`Self::size`].
    pub fn with_size(mut self, v: Option<String>) -> Self {
        self.size = v;
        self
    }
    /// Sets [`Self::http`].
    pub fn with_http(mut self, v: HttpOptions) -> Self {
        self.http = v;
        self
    }
    /// Sets [`Self::image_checks`].
    pub fn with_image_checks(mut self, v: ImageChecks) -> Self {
        self.image_checks = v;
        self
    }
}

/// The OpenAI `images/edits` editor.
#[derive(Debug)]
pub struct OpenAiEditor {
    opts: OpenAiOptions,
    client: HttpClient,
}

impl OpenAiEditor {
    /// A client using `key`.
    ///
    /// # Errors
    /// [`ClientError::InvalidConfig`] for a bad URL or HTTP option.
    pub fn new(opts: OpenAiOptions, key: Secret) -> Result<Self, ClientError> {
        check_base_url("openai", &opts.base_url)?;
        if opts.model.trim().is_empty() {
            return Err(ClientError::InvalidConfig {
                backend: "openai".to_owned(),
                reason: "model is empty".to_owned(),
            });
        }
        let client = HttpClient::new("openai", &opts.http, Some(key), Some(&opts.api_key_env))?;
        Ok(OpenAiEditor { opts, client })
    }

    /// A client reading the key from `opts.api_key_env`.
    ///
    /// # Errors
    /// [`ClientError::MissingApiKey`] and as [`Self::new`].
    pub fn from_env(opts: OpenAiOptions) -> Result<Self, ClientError> {
        let key = Secret::from_env(&opts.api_key_env)?;
        OpenAiEditor::new(opts, key)
    }
}

impl ImageEditor for OpenAiEditor {
    fn id(&self) -> BackendId {
        BackendId {
            backend: "openai".to_owned(),
            model: self.opts.model.clone(),
            params: params_json(json!({
                "size": self.opts.size,
                "quality": self.opts.quality,
                "input_fidelity": self.opts.input_fidelity,
            })),
        }
    }

    fn edit_image(&self, request: &EditRequest<'_>) -> Result<EditOutcome, ClientError> {
        let ext = request.image.extension()?;
        let mut info = CallInfo::new(self.id());
        let mut form = Multipart::default()
            .text("model", &self.opts.model)
            .text("prompt", request.prompt)
            .text("n", "1");
        for (name, value) in [
            ("size", &self.opts.size),
            ("quality", &self.opts.quality),
            ("input_fidelity", &self.opts.input_fidelity),
        ] {
            if let Some(v) = value {
                form = form.text(name, v);
            }
        }
        let form = form.file(
            "image",
            &format!("image.{ext}"),
            request.image.mime,
            request.image.bytes,
        );
        let url = join_url(&self.opts.base_url, "images/edits");
        let reply = self.client.execute(
            &Request::post(url, Auth::Bearer, Expect::Json, form.finish()),
            &mut info,
        )?;
        let v = reply.json("openai")?;
        let first = v
            .pointer("/data/0")
            .ok_or_else(|| ClientError::InvalidResponse {
                provider: "openai".to_owned(),
                reason: "no data[0] in the response".to_owned(),
            })?;
        let b64 = first
            .get("b64_json")
            .and_then(|b| b.as_str())
            .ok_or_else(|| ClientError::NoImage {
                provider: "openai".to_owned(),
                reason: if first.get("url").is_some() {
                    "the answer is a URL, not b64_json: use a gpt-image model".to_owned()
                } else {
                    "data[0] has no b64_json".to_owned()
                },
            })?;
        let bytes = base64::engine::general_purpose::STANDARD
            .decode(b64.trim())
            .map_err(|e| ClientError::InvalidResponse {
                provider: "openai".to_owned(),
                reason: format!("b64_json is not base64 ({e})"),
            })?;
        finish_edit(
            bytes,
            request,
            &self.opts.image_checks,
            "openai answer",
            info,
        )
    }
}
