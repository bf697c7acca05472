//! Tripo 3D (the paper's LRM) through its API v2.
//!
//! All calls carry `Authorization: Bearer <key>`; every JSON answer is the envelope
//! `{"code": 0, "data": {…}}` (success) or `{"code": n, "message", "suggestion"}` (error).
//!
//! 1. `POST {base_url}{upload_path}` (default `/upload/sts`), multipart file field `file`
//!    → `data.image_token` (older deployments: `data.file_token`).
//! 2. `POST {base_url}/task` with
//!    `{"type":"image_to_model","model_version":…,"file":{"type":"png","file_token":…},"texture":…,"pbr":…}`
//!    (+ `face_limit`, `model_seed`, `texture_seed`, `orientation` when set) → `data.task_id`.
//! 3. `GET {base_url}/task/{task_id}` until `data.status` is final: `queued`/`running` keep
//!    polling (interval ×[`PollOptions::multiplier`] up to [`PollOptions::max_interval_ms`]);
//!    `success` → `data.output.{pbr_model | model | base_model}` (a URL string, or an object with
//!    `url`); `failed`/`banned`/`expired`/`cancelled`/`unknown` → [`ClientError::TaskFailed`].
//! 4. `GET` the model URL **without** credentials (it is presigned), validate the GLB.

use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};
use serde_json::{Value, json};

use crate::backends::params_json;
use crate::error::ClientError;
use crate::http::{
    Auth, Expect, HttpClient, HttpOptions, Multipart, Reply, Request, check_base_url, display_url,
    join_url,
};
use crate::secret::{Secret, TRIPO_API_KEY_ENV};
use crate::types::{BackendId, CallInfo, ImageInput, ImageTo3d, MeshFormat, MeshOutput};
use crate::validate::validate_mesh;

/// Default API root.
pub const DEFAULT_TRIPO_BASE_URL: &str = "https://api.tripo3d.ai/v2/openapi";
/// Default upload endpoint (relative to the base URL).
pub const DEFAULT_TRIPO_UPLOAD_PATH: &str = "/upload/sts";
/// Default model version (Tripo's documented default for `image_to_model`).
pub const DEFAULT_TRIPO_MODEL_VERSION: &str = "v2.5-20250123";
/// Default first poll interval.
///
/// # Units
/// milliseconds.
pub const DEFAULT_POLL_INITIAL_MS: u64 = 2_000;
/// Default largest poll interval.
///
/// # Units
/// milliseconds.
pub const DEFAULT_POLL_MAX_MS: u64 = 10_000;
/// Default poll interval growth factor.
pub const DEFAULT_POLL_MULTIPLIER: f64 = 1.5;
/// Default total polling budget (15 min).
///
/// # Units
/// milliseconds.
pub const DEFAULT_POLL_TIMEOUT_MS: u64 = 900_000;

/// Polling schedule of an asynchronous task.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
#[non_exhaustive]
pub struct PollOptions {
    /// First wait (default [`DEFAULT_POLL_INITIAL_MS`]).
    ///
    /// # Units
    /// milliseconds.
    pub initial_interval_ms: u64,
    /// Largest wait (default [`DEFAULT_POLL_MAX_MS`]).
    ///
    /// # Units
    /// milliseconds.
    pub max_interval_ms: u64,
    /// Growth per poll, ≥ 1 (default [`DEFAULT_POLL_MULTIPLIER`]).
    pub multiplier: f64,
    /// Total budget (default [`DEFAULT_POLL_TIMEOUT_MS`]).
    ///
    /// # Units
    /// milliseconds.
    pub timeout_ms: u64,
}

impl Default for PollOptions {
    fn default() -> Self {
        PollOptions {
            initial_interval_ms: DEFAULT_POLL_INITIAL_MS,
            max_interval_ms: DEFAULT_POLL_MAX_MS,
            multiplier: DEFAULT_POLL_MULTIPLIER,
            timeout_ms: DEFAULT_POLL_TIMEOUT_MS,
        }
    }
}

impl PollOptions {
    /// Sets the intervals.
    pub fn with_intervals_ms(mut self, initial: u64, max: u64) -> Self {
        self.initial_interval_ms = initial;
        self.max_interval_ms = max;
        self
    }
    /// Sets [`Self::timeout_ms`].
    pub fn with_timeout_ms(mut self, v: u64) -> Self {
        self.timeout_ms = v;
        self
    }
}

/// Options of [`TripoImageTo3d`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
#[non_exhaustive]
pub struct TripoOptions {
    /// API root (default [`DEFAULT_TRIPO_BASE_URL`]).
    pub base_url: String,
    /// Upload path (default [`DEFAULT_TRIPO_UPLOAD_PATH`]).
    pub upload_path: String,
    /// `model_version` (default [`DEFAULT_TRIPO_MODEL_VERSION`]).
    pub model_version: String,
    /// Environment variable holding the key (default `TRIPO_API_KEY`).
    pub api_key_env: String,
    /// `texture` (default true: the hair region is found from texture cues).
    pub texture: bool,
    /// `pbr` (default false).
    pub pbr: bool,
    /// `face_limit`, if set.
    pub face_limit: Option<u32>,
    /// `model_seed`, if set (geometry reproducibility).
    pub model_seed: Option<i64>,
    /// `texture_seed`, if set.
    pub texture_seed: Option<i64>,
    /// `orientation` (`default` or `align_image`), if set.
    pub orientation: Option<String>,
    /// Output fields tried in order (default `pbr_model`, `model`, `base_model`).
    pub output_preference: Vec<String>,
    /// Polling schedule.
    pub poll: PollOptions,
    /// Timeouts, size cap, retries.
    pub http: HttpOptions,
}

impl Default for TripoOptions {
    fn default() -> Self {
        TripoOptions {
            base_url: DEFAULT_TRIPO_BASE_URL.to_owned(),
            upload_path: DEFAULT_TRIPO_UPLOAD_PATH.to_owned(),
            model_version: DEFAULT_TRIPO_MODEL_VERSION.to_owned(),
            api_key_env: TRIPO_API_KEY_ENV.to_owned(),
            texture: true,
            pbr: false,
            face_limit: None,
            model_seed: None,
            texture_seed: None,
            orientation: None,
            output_preference: vec![
                "pbr_model".to_owned(),
                "model".to_owned(),
                "base_model".to_owned(),
            ],
            poll: PollOptions::default(),
            http: HttpOptions::default(),
        }
    }
}

impl TripoOptions {
    /// Sets [`Self::base_url`].
    pub fn with_base_url(mut self, v: impl Into<String>) -> Self {
        self.base_url = v.into();
        self
    }
    /// Sets [`Self::model_version`].
    pub fn with_model_version(mut self, v: impl Into<String>) -> Self {
        self.model_version = v.into();
        self
    }
    /// Sets [`Self::poll`].
    pub fn with_poll(mut self, v: PollOptions) -> Self {
        self.poll = v;
        self
    }
    /// Sets [`Self::http`].
    pub fn with_http(mut self, v: HttpOptions) -> Self {
        self.http = v;
        self
    }
    /// Sets [`Self::model_seed`].
    pub fn with_model_seed(mut self, v: Option<i64>) -> Self {
        self.model_seed = v;
        self
    }
}

/// The Tripo 3D image-to-model client.
#[derive(Debug)]
pub struct TripoImageTo3d {
    opts: TripoOptions,
    client: HttpClient,
}

const PROVIDER: &str = "tripo";

fn invalid(reason: impl Into<String>) -> ClientError {
    ClientError::InvalidResponse {
        provider: PROVIDER.to_owned(),
        reason: reason.into(),
    }
}

impl TripoImageTo3d {
    /// A client using `key`.
    ///
    /// # Errors
    /// [`ClientError::InvalidConfig`] for a bad URL, poll or HTTP option.
    pub fn new(opts: TripoOptions, key: Secret) -> Result<Self, ClientError> {
        check_base_url(PROVIDER, &opts.base_url)?;
        if opts.poll.multiplier < 1.0
            || opts.poll.initial_interval_ms == 0
            || opts.poll.timeout_ms == 0
        {
            return Err(ClientError::InvalidConfig {
                backend: PROVIDER.to_owned(),
                reason: "poll: intervals and timeout must be positive and multiplier ≥ 1"
                    .to_owned(),
            });
        }
        if opts.output_preference.is_empty() {
            return Err(ClientError::InvalidConfig {
                backend: PROVIDER.to_owned(),
                reason: "output_preference is empty: list e.g. \"pbr_model\", \"model\"".to_owned(),
            });
        }
        let client = HttpClient::new(PROVIDER, &opts.http, Some(key), Some(&opts.api_key_env))?;
        Ok(TripoImageTo3d { opts, client })
    }

    /// A client reading the key from `opts.api_key_env`.
    ///
    /// # Errors
    /// [`ClientError::MissingApiKey`] and as [`Self::new`].
    pub fn from_env(opts: TripoOptions) -> Result<Self, ClientError> {
        let key = Secret::from_env(&opts.api_key_env)?;
        TripoImageTo3d::new(opts, key)
    }

    /// `data` of a Tripo envelope, or the provider's error.
    fn data(&self, reply: &Reply) -> Result<Value, ClientError> {
        let v = reply.json(PROVIDER)?;
        let code = v.get("code").and_then(Value::as_i64).unwrap_or(0);
        if code != 0 {
            return Err(ClientError::Rejected {
                provider: PROVIDER.to_owned(),
                status: 200,
                message: self
                    .client
                    .redact(&crate::http::provider_message(&reply.body)),
                hint: "Tripo reported an error code: see its message".to_owned(),
            });
        }
        v.get("data")
            .cloned()
            .ok_or_else(|| invalid("no \"data\" in the answer"))
    }

    fn upload(&self, image: ImageInput<'_>, info: &mut CallInfo) -> Result<String, ClientError> {
        let ext = image.extension()?;
        let form =
            Multipart::default().file("file", &format!("image.{ext}"), image.mime, image.bytes);
        let url = join_url(&self.opts.base_url, &self.opts.upload_path);
        let reply = self.client.execute(
            &Request::post(url, Auth::Bearer, Expect::Json, form.finish()),
            info,
        )?;
        let data = self.data(&reply)?;
        data.get("image_token")
            .or_else(|| data.get("file_token"))
            .and_then(Value::as_str)
            .map(str::to_owned)
            .ok_or_else(|| invalid("upload answer has no data.image_token"))
    }

    fn task_body(&self, token: &str, ext: &str) -> Value {
        let o = &self.opts;
        let mut body = json!({
            "type": "image_to_model",
            "model_version": o.model_version,
            "file": { "type": ext, "file_token": token },
            "texture": o.texture,
            "pbr": o.pbr,
        });
        if let Some(v) = o.face_limit {
            body["face_limit"] = json!(v);
        }
        if let Some(v) = o.model_seed {
            body["model_seed"] = json!(v);
        }
        if let Some(v) = o.texture_seed {
            body["texture_seed"] = json!(v);
        }
        if let Some(v) = &o.orientation {
            body["orientation"] = json!(v);
        }
        body
    }

    fn create_task(
        &self,
        token: &str,
        ext: &str,
        info: &mut CallInfo,
    ) -> Result<String, ClientError> {
        let url = join_url(&self.opts.base_url, "task");
        let reply = self.client.execute(
            &Request::post_json(url, Auth::Bearer, Expect::Json, &self.task_body(token, ext)),
            info,
        )?;
        let data = self.data(&reply)?;
        let id = data
            .get("task_id")
            .and_then(Value::as_str)
            .ok_or_else(|| invalid("task answer has no data.task_id"))?;
        if id.is_empty()
            || !id
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
        {
            return Err(invalid(format!("task id {id:?} has unexpected characters")));
        }
        Ok(id.to_owned())
    }

    /// Polls until the task is final; returns the model URL.
    fn wait(&self, task_id: &str, info: &mut CallInfo) -> Result<String, ClientError> {
        let url = join_url(&self.opts.base_url, &format!("task/{task_id}"));
        let poll = &self.opts.poll;
        let start = Instant::now();
        let mut interval = poll.initial_interval_ms as f64;
        loop {
            let reply = self
                .client
                .execute(&Request::get(url.clone(), Auth::Bearer, Expect::Json), info)?;
            let data = self.data(&reply)?;
            let status = data
                .get("status")
                .and_then(Value::as_str)
                .unwrap_or("")
                .to_owned();
            let progress = data.get("progress").and_then(Value::as_i64).unwrap_or(0);
            tracing::info!(task_id, status = %status, progress, "tripo task");
            match status.as_str() {
                "success" => return self.model_url(&data),
                "queued" | "running" => {}
                "" => return Err(invalid("task answer has no data.status")),
                other => {
                    let detail = data
                        .get("error")
                        .or_else(|| data.get("message"))
                        .map(|m| match m {
                            Value::String(s) => format!(": {s}"),
                            v => format!(": {v}"),
                        })
                        .unwrap_or_default();
                    return Err(ClientError::TaskFailed {
                        provider: PROVIDER.to_owned(),
                        task_id: task_id.to_owned(),
                        status: other.to_owned(),
                        message: self.client.redact(&detail),
                    });
                }
            }
            let last_status = status;
            let waited = start.elapsed().as_millis() as u64;
            if waited >= poll.timeout_ms {
                return Err(ClientError::PollTimeout {
                    provider: PROVIDER.to_owned(),
                    task_id: task_id.to_owned(),
                    waited_ms: waited,
                    last_status,
                });
            }
            let sleep = (interval as u64)
                .min(poll.max_interval_ms)
                .min(poll.timeout_ms - waited);
            std::thread::sleep(Duration::from_millis(sleep));
            interval = (interval * poll.multiplier).min(poll.max_interval_ms as f64);
        }
    }

    fn model_url(&self, data: &Value) -> Result<String, ClientError> {
        let output = data
            .get("output")
            .ok_or_else(|| invalid("successful task without output"))?;
        for field in &self.opts.output_preference {
            let url = match output.get(field) {
                Some(Value::String(s)) => Some(s.clone()),
                Some(Value::Object(o)) => o.get("url").and_then(Value::as_str).map(str::to_owned),
                _ => None,
            };
            if let Some(u) = url.filter(|u| !u.is_empty()) {
                check_base_url(PROVIDER, &u)
                    .map_err(|_| invalid(format!("output.{field} is not an http(s) URL")))?;
                return Ok(u);
            }
        }
        Err(invalid(format!(
            "successful task has none of output.{{{}}}",
            self.opts.output_preference.join(", ")
        )))
    }
}

impl ImageTo3d for TripoImageTo3d {
    fn id(&self) -> BackendId {
        let o = &self.opts;
        BackendId {
            backend: PROVIDER.to_owned(),
            model: o.model_version.clone(),
            params: params_json(json!({
                "texture": o.texture,
                "pbr": o.pbr,
                "face_limit": o.face_limit,
                "model_seed": o.model_seed,
                "texture_seed": o.texture_seed,
                "orientation": o.orientation,
                "output_preference": o.output_preference,
            })),
        }
    }

    fn image_to_3d(&self, image: ImageInput<'_>) -> Result<MeshOutput, ClientError> {
        let ext = image.extension()?;
        let mut info = CallInfo::new(self.id());
        let token = self.upload(image, &mut info)?;
        let task_id = self.create_task(&token, ext, &mut info)?;
        tracing::info!(task_id = %task_id, model_version = %self.opts.model_version, "tripo task created");
        info.task_id = Some(task_id.clone());
        let model_url = self.wait(&task_id, &mut info)?;
        let reply = self.client.execute(
            &Request::get(model_url.clone(), Auth::None, Expect::Binary),
            &mut info,
        )?;
        let ext_in_url = display_url(&model_url)
            .rsplit('.')
            .next()
            .and_then(MeshFormat::from_extension);
        let format = MeshFormat::sniff(&reply.body)
            .filter(|f| *f == MeshFormat::Glb)
            .or_else(|| MeshFormat::from_content_type(&reply.content_type))
            .or(ext_in_url)
            .unwrap_or(MeshFormat::Glb);
        validate_mesh(
            &reply.body,
            format,
            &format!("tripo model of task {task_id}"),
        )?;
        Ok(MeshOutput {
            bytes: reply.body,
            format,
            info,
        })
    }
}
