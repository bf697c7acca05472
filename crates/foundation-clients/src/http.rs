//! Blocking HTTP with timeouts, retries, a response-size cap and provider-message extraction.
//!
//! One [`HttpOptions`] per backend. Each request is retried on HTTP 429 and 5xx and on dropped
//! connections (refused, reset, truncated body), up to [`RetryOptions::max_attempts`] attempts.
//! The wait before retry *n* (1-based) is
//!
//! ```text
//! wait_n = Retry-After · 1000                                        if the server sent Retry-After: <seconds>
//!        = min(max_backoff, initial_backoff · 2^(n−1)) · (1 + jitter · (2u − 1))   otherwise, u ~ U[0,1)
//! ```
//!
//! with `u` drawn from a PCG32 seeded by [`RetryOptions::seed`] (deterministic). Timeouts are not
//! retried (a slow generation would be paid for twice). Other 4xx statuses fail at once with the
//! provider's own message ([`ClientError::Rejected`]). Bodies above
//! [`HttpOptions::max_response_bytes`] are refused from `Content-Length` before reading, or while
//! streaming when the length is not declared; nothing larger than the cap is ever allocated.
//!
//! Authenticated requests never follow redirects (a redirect could carry the key elsewhere);
//! downloads of provider result URLs are sent without credentials and may follow up to 5.

use std::io::Read;
use std::sync::Mutex;
use std::time::Duration;

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg32;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::error::ClientError;
use crate::secret::{Secret, redact_opt};

/// Default TCP connect timeout.
///
/// # Units
/// milliseconds.
pub const DEFAULT_CONNECT_TIMEOUT_MS: u64 = 10_000;
/// Default timeout of each socket read (including the wait for the response headers: image models
/// take tens of seconds before answering).
///
/// # Units
/// milliseconds.
pub const DEFAULT_READ_TIMEOUT_MS: u64 = 180_000;
/// Default limit for one whole request (connect + send + receive), per attempt.
///
/// # Units
/// milliseconds.
pub const DEFAULT_OVERALL_TIMEOUT_MS: u64 = 300_000;
/// Default cap on a response body: 64 MiB.
///
/// # Units
/// bytes.
pub const DEFAULT_MAX_RESPONSE_BYTES: u64 = 64 * 1024 * 1024;
/// Default number of attempts per request (1 = no retry).
pub const DEFAULT_MAX_ATTEMPTS: u32 = 5;
/// Default first backoff.
///
/// # Units
/// milliseconds.
pub const DEFAULT_INITIAL_BACKOFF_MS: u64 = 1_000;
/// Default largest backoff.
///
/// # Units
/// milliseconds.
pub const DEFAULT_MAX_BACKOFF_MS: u64 = 30_000;
/// Default relative jitter (±25 %).
pub const DEFAULT_JITTER: f64 = 0.25;
/// Default largest `Retry-After` honoured; longer requests fail with [`ClientError::RateLimited`].
///
/// # Units
/// milliseconds.
pub const DEFAULT_MAX_RETRY_AFTER_MS: u64 = 120_000;
/// Default seed of the jitter generator.
pub const DEFAULT_RETRY_SEED: u64 = 0x6861_6972; // "hair"

/// Largest error body read to extract the provider's message.
const ERROR_BODY_LIMIT: u64 = 64 * 1024;
/// Longest provider message kept in an error.
const MESSAGE_LIMIT: usize = 600;
/// Redirects followed by unauthenticated downloads.
const DOWNLOAD_MAX_REDIRECTS: u32 = 5;

/// Retry policy for 429/5xx/dropped connections.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
#[non_exhaustive]
pub struct RetryOptions {
    /// Attempts per request, ≥ 1 (default [`DEFAULT_MAX_ATTEMPTS`]).
    pub max_attempts: u32,
    /// First backoff (default [`DEFAULT_INITIAL_BACKOFF_MS`]).
    ///
    /// # Units
    /// milliseconds.
    pub initial_backoff_ms: u64,
    /// Backoff cap (default [`DEFAULT_MAX_BACKOFF_MS`]).
    ///
    /// # Units
    /// milliseconds.
    pub max_backoff_ms: u64,
    /// Relative jitter in [0, 1] (default [`DEFAULT_JITTER`]).
    pub jitter: f64,
    /// Largest Retry-After honoured (default [`DEFAULT_MAX_RETRY_AFTER_MS`]).
    ///
    /// # Units
    /// milliseconds.
    pub max_retry_after_ms: u64,
    /// Seed of the jitter generator (default [`DEFAULT_RETRY_SEED`]).
    pub seed: u64,
}

impl Default for RetryOptions {
    fn default() -> Self {
        RetryOptions {
            max_attempts: DEFAULT_MAX_ATTEMPTS,
            initial_backoff_ms: DEFAULT_INITIAL_BACKOFF_MS,
            max_backoff_ms: DEFAULT_MAX_BACKOFF_MS,
            jitter: DEFAULT_JITTER,
            max_retry_after_ms: DEFAULT_MAX_RETRY_AFTER_MS,
            seed: DEFAULT_RETRY_SEED,
        }
    }
}

impl RetryOptions {
    /// Sets [`Self::max_attempts`].
    pub fn with_max_attempts(mut self, v: u32) -> Self {
        self.max_attempts = v;
        self
    }
    /// Sets [`Self::initial_backoff_ms`] and [`Self::max_backoff_ms`].
    pub fn with_backoff_ms(mut self, initial: u64, max: u64) -> Self {
        self.initial_backoff_ms = initial;
        self.max_backoff_ms = max;
        self
    }
    /// Sets [`Self::jitter`].
    pub fn with_jitter(mut self, v: f64) -> Self {
        self.jitter = v;
        self
    }
    /// Sets [`Self::max_retry_after_ms`].
    pub fn with_max_retry_after_ms(mut self, v: u64) -> Self {
        self.max_retry_after_ms = v;
        self
    }
    /// Sets [`Self::seed`].
    pub fn with_seed(mut self, v: u64) -> Self {
        self.seed = v;
        self
    }

    /// Backoff before retry `retry` (1-based) without jitter:
    /// `min(max_backoff, initial_backoff · 2^(retry−1))`.
    ///
    /// # Units
    /// milliseconds.
    pub fn base_backoff_ms(&self, retry: u32) -> u64 {
        let shift = retry.saturating_sub(1).min(40);
        self.initial_backoff_ms
            .saturating_mul(1u64 << shift)
            .min(self.max_backoff_ms)
    }
}

/// Timeouts, size cap and retries of one backend's HTTP traffic.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
#[non_exhaustive]
pub struct HttpOptions {
    /// Connect timeout (default [`DEFAULT_CONNECT_TIMEOUT_MS`]).
    ///
    /// # Units
    /// milliseconds.
    pub connect_timeout_ms: u64,
    /// Per-read timeout (default [`DEFAULT_READ_TIMEOUT_MS`]).
    ///
    /// # Units
    /// milliseconds.
    pub read_timeout_ms: u64,
    /// Whole-request timeout per attempt (default [`DEFAULT_OVERALL_TIMEOUT_MS`]).
    ///
    /// # Units
    /// milliseconds.
    pub overall_timeout_ms: u64,
    /// Response body cap (default [`DEFAULT_MAX_RESPONSE_BYTES`]).
    ///
    /// # Units
    /// bytes.
    pub max_response_bytes: u64,
    /// Retry policy.
    pub retry: RetryOptions,
}

impl Default for HttpOptions {
    fn default() -> Self {
        HttpOptions {
            connect_timeout_ms: DEFAULT_CONNECT_TIMEOUT_MS,
            read_timeout_ms: DEFAULT_READ_TIMEOUT_MS,
            overall_timeout_ms: DEFAULT_OVERALL_TIMEOUT_MS,
            max_response_bytes: DEFAULT_MAX_RESPONSE_BYTES,
            retry: RetryOptions::default(),
        }
    }
}

impl HttpOptions {
    /// Sets the three timeouts (connect, per read, overall).
    pub fn with_timeouts_ms(mut self, connect: u64, read: u64, overall: u64) -> Self {
        self.connect_timeout_ms = connect;
        self.read_timeout_ms = read;
        self.overall_timeout_ms = overall;
        self
    }
    /// Sets [`Self::max_response_bytes`].
    pub fn with_max_response_bytes(mut self, v: u64) -> Self {
        self.max_response_bytes = v;
        self
    }
    /// Sets [`Self::retry`].
    pub fn with_retry(mut self, v: RetryOptions) -> Self {
        self.retry = v;
        self
    }

    fn validate(&self, provider: &str) -> Result<(), ClientError> {
        let bad = |reason: &str| {
            Err(ClientError::InvalidConfig {
                backend: provider.to_owned(),
                reason: reason.to_owned(),
            })
        };
        if self.retry.max_attempts == 0 {
            return bad("http.retry.max_attempts must be at least 1");
        }
        if !(0.0..=1.0).contains(&self.retry.jitter) {
            return bad("http.retry.jitter must be in [0, 1]");
        }
        if self.connect_timeout_ms == 0 || self.read_timeout_ms == 0 || self.overall_timeout_ms == 0
        {
            return bad("http timeouts must be positive (milliseconds)");
        }
        if self.max_response_bytes == 0 {
            return bad("http.max_response_bytes must be positive");
        }
        Ok(())
    }
}

/// How a request authenticates.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Auth {
    /// No credentials (downloads of presigned URLs).
    None,
    /// `Authorization: Bearer <key>`.
    Bearer,
    /// `<name>: <key>` (e.g. `x-goog-api-key`).
    Header(&'static str),
}

/// What the successful response must be.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Expect {
    /// `application/json` (or `+json`).
    Json,
    /// Binary payload: anything but HTML or JSON.
    Binary,
}

/// A request body.
pub(crate) struct Body {
    pub content_type: String,
    pub bytes: Vec<u8>,
}

/// One HTTP request description.
pub(crate) struct Request {
    pub url: String,
    pub auth: Auth,
    pub body: Option<Body>,
    pub expect: Expect,
    /// Extra headers (never credentials).
    pub headers: Vec<(&'static str, String)>,
}

impl Request {
    pub fn get(url: String, auth: Auth, expect: Expect) -> Self {
        Request {
            url,
            auth,
            body: None,
            expect,
            headers: Vec::new(),
        }
    }

    pub fn post(url: String, auth: Auth, expect: Expect, body: Body) -> Self {
        Request {
            url,
            auth,
            body: Some(body),
            expect,
            headers: Vec::new(),
        }
    }

    pub fn post_json(url: String, auth: Auth, expect: Expect, json: &serde_json::Value) -> Self {
        let bytes = serde_json::to_vec(json).expect("serde_json::Value always serialises");
        Request::post(
            url,
            auth,
            expect,
            Body {
                content_type: "application/json".to_owned(),
                bytes,
            },
        )
    }
}

/// A successful (2xx) response.
#[derive(Debug)]
pub(crate) struct Reply {
    pub content_type: String,
    pub body: Vec<u8>,
}

impl Reply {
    /// Parses the body as JSON.
    pub fn json(&self, provider: &str) -> Result<serde_json::Value, ClientError> {
        serde_json::from_slice(&self.body).map_err(|e| ClientError::InvalidResponse {
            provider: provider.to_owned(),
            reason: format!("body is not valid JSON ({e})"),
        })
    }
}

/// Outcome of a single attempt.
enum Attempt {
    Done(Reply),
    /// Retryable failure: description and optional Retry-After seconds.
    Retry(String, Option<u64>),
    Fatal(ClientError),
}

/// An HTTP client for one provider: agents, key, options and the jitter generator.
pub(crate) struct HttpClient {
    provider: String,
    key_env: Option<String>,
    secret: Option<Secret>,
    opts: HttpOptions,
    api_agent: ureq::Agent,
    download_agent: ureq::Agent,
    rng: Mutex<Pcg32>,
}

impl std::fmt::Debug for HttpClient {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("HttpClient")
            .field("provider", &self.provider)
            .field("secret", &self.secret)
            .field("opts", &self.opts)
            .finish_non_exhaustive()
    }
}

fn ms(v: u64) -> Option<Duration> {
    Some(Duration::from_millis(v))
}

/// rustls' `ring` provider: TLS 1.2/1.3 with X25519/P-256/P-384 key exchange and AES-GCM /
/// ChaCha20-Poly1305. rustls marks it deprecated because it has no post-quantum hybrid key
/// exchange (its aws-lc-rs provider does); we accept that for API calls that send portraits and
/// meshes, to keep aws-lc-sys (a large C build) out of the workspace.
#[allow(deprecated)]
fn ring_provider() -> rustls::crypto::CryptoProvider {
    rustls::crypto::ring::default_provider()
}

impl HttpClient {
    /// A client for `provider`; `key_env` only feeds error hints.
    pub fn new(
        provider: &str,
        opts: &HttpOptions,
        secret: Option<Secret>,
        key_env: Option<&str>,
    ) -> Result<Self, ClientError> {
        opts.validate(provider)?;
        let agent = |redirects: u32| -> ureq::Agent {
            let cfg = ureq::Agent::config_builder()
                .http_status_as_error(false)
                .timeout_connect(ms(opts.connect_timeout_ms))
                .timeout_per_read(ms(opts.read_timeout_ms))
                .timeout_global(ms(opts.overall_timeout_ms))
                .max_redirects(redirects)
                .max_redirects_will_error(false)
                .tls_config(
                    ureq::tls::TlsConfig::builder()
                        .provider(ureq::tls::TlsProvider::Rustls)
                        .unversioned_rustls_crypto_provider(std::sync::Arc::new(ring_provider()))
                        .build(),
                )
                .user_agent(concat!(
                    "hairgen-foundation-clients/",
                    env!("CARGO_PKG_VERSION")
                ))
                .build();
            ureq::Agent::new_with_config(cfg)
        };
        Ok(HttpClient {
            provider: provider.to_owned(),
            key_env: key_env.map(str::to_owned),
            secret,
            opts: opts.clone(),
            api_agent: agent(0),
            download_agent: agent(DOWNLOAD_MAX_REDIRECTS),
            rng: Mutex::new(Pcg32::seed_from_u64(opts.retry.seed)),
        })
    }

    /// Redacts the key out of `text`.
    pub fn redact(&self, text: &str) -> String {
        redact_opt(self.secret.as_ref(), text)
    }

    /// Sends `req`, retrying per the policy; records attempts and waits in `info`.
    pub fn execute(&self, req: &Request, info: &mut crate::CallInfo) -> Result<Reply, ClientError> {
        let retry = &self.opts.retry;
        let shown = display_url(&req.url);
        let mut last = String::new();
        for attempt in 1..=retry.max_attempts {
            info.attempts += 1;
            tracing::debug!(provider = %self.provider, url = %shown, attempt, "http request");
            let retry_after = match self.attempt(req) {
                Attempt::Done(reply) => {
                    tracing::debug!(provider = %self.provider, url = %shown, bytes = reply.body.len(), "http ok");
                    return Ok(reply);
                }
                Attempt::Fatal(e) => return Err(e),
                Attempt::Retry(why, retry_after) => {
                    last = why;
                    retry_after
                }
            };
            if attempt == retry.max_attempts {
                break;
            }
            let wait_ms = match retry_after {
                Some(s) => {
                    let wanted = s.saturating_mul(1000);
                    if wanted > retry.max_retry_after_ms {
                        return Err(ClientError::RateLimited {
                            provider: self.provider.clone(),
                            retry_after_s: s,
                            limit_ms: retry.max_retry_after_ms,
                        });
                    }
                    wanted
                }
                None => self.jittered_backoff(attempt),
            };
            tracing::warn!(provider = %self.provider, url = %shown, attempt, wait_ms, failure = %last, "retrying");
            info.retry_waits_ms.push(wait_ms);
            std::thread::sleep(Duration::from_millis(wait_ms));
        }
        Err(ClientError::RetriesExhausted {
            provider: self.provider.clone(),
            attempts: retry.max_attempts,
            last,
        })
    }

    fn jittered_backoff(&self, retry: u32) -> u64 {
        let base = self.opts.retry.base_backoff_ms(retry) as f64;
        let u: f64 = match self.rng.lock() {
            Ok(mut g) => g.random::<f64>(),
            Err(poisoned) => poisoned.into_inner().random::<f64>(),
        };
        let factor = 1.0 + self.opts.retry.jitter * (2.0 * u - 1.0);
        (base * factor).round().max(0.0) as u64
    }

    fn attempt(&self, req: &Request) -> Attempt {
        let agent = match req.auth {
            Auth::None => &self.download_agent,
            _ => &self.api_agent,
        };
        let auth_header = match (req.auth, self.secret.as_ref()) {
            (Auth::None, _) => None,
            (Auth::Bearer, Some(s)) => Some(("authorization", format!("Bearer {}", s.expose()))),
            (Auth::Header(name), Some(s)) => Some((name, s.expose().to_owned())),
            (_, None) => {
                return Attempt::Fatal(ClientError::MissingApiKey {
                    var: self
                        .key_env
                        .clone()
                        .unwrap_or_else(|| "the backend's key variable".to_owned()),
                });
            }
        };
        let result = match &req.body {
            None => {
                let mut b = agent.get(&req.url);
                for (k, v) in &req.headers {
                    b = b.header(*k, v);
                }
                if let Some((k, v)) = &auth_header {
                    b = b.header(*k, v);
                }
                b.call()
            }
            Some(body) => {
                let mut b = agent
                    .post(&req.url)
                    .header("content-type", &body.content_type);
                for (k, v) in &req.headers {
                    b = b.header(*k, v);
                }
                if let Some((k, v)) = &auth_header {
                    b = b.header(*k, v);
                }
                b.send(&body.bytes[..])
            }
        };
        let mut resp = match result {
            Ok(r) => r,
            Err(e) => return self.map_transport(e, &req.url),
        };
        let status = resp.status().as_u16();
        let header = |name: &str| {
            resp.headers()
                .get(name)
                .and_then(|v| v.to_str().ok())
                .map(str::to_owned)
        };
        let content_type = header("content-type").unwrap_or_default();
        let retry_after = header("retry-after").and_then(|v| v.trim().parse::<u64>().ok());
        let content_length = header("content-length").and_then(|v| v.trim().parse::<u64>().ok());
        let location = header("location").map(|l| display_url(&l).to_owned());

        if !(200..300).contains(&status) {
            let body = read_prefix(resp.body_mut().as_reader(), ERROR_BODY_LIMIT);
            let message = self.redact(&provider_message(&body));
            if status == 429 || (500..600).contains(&status) {
                return Attempt::Retry(format!("HTTP {status}: {message}"), retry_after);
            }
            return Attempt::Fatal(ClientError::Rejected {
                provider: self.provider.clone(),
                status,
                message,
                hint: if req.auth == Auth::None && matches!(status, 401 | 403) {
                    "The download link was refused: provider result links expire after a few minutes, run again".to_owned()
                } else {
                    status_hint(status, self.key_env.as_deref(), location.as_deref())
                },
            });
        }

        let ct = content_type.to_ascii_lowercase();
        let is_json = ct.contains("json");
        let type_ok = match req.expect {
            Expect::Json => is_json,
            Expect::Binary => !is_json && !ct.starts_with("text/html"),
        };
        if !type_ok {
            let body = read_prefix(resp.body_mut().as_reader(), 512);
            let snippet: String = String::from_utf8_lossy(&body).chars().take(160).collect();
            return Attempt::Fatal(ClientError::UnexpectedContentType {
                provider: self.provider.clone(),
                expected: match req.expect {
                    Expect::Json => "application/json".to_owned(),
                    Expect::Binary => "binary data (not HTML/JSON)".to_owned(),
                },
                got: content_type,
                snippet: self.redact(&snippet),
            });
        }

        let cap = self.opts.max_response_bytes;
        if content_length.is_some_and(|n| n > cap) {
            return Attempt::Fatal(self.too_large());
        }
        match resp.body_mut().with_config().limit(cap).read_to_vec() {
            Ok(body) => Attempt::Done(Reply { content_type, body }),
            Err(e) => self.map_transport(e, &req.url),
        }
    }

    fn too_large(&self) -> ClientError {
        ClientError::ResponseTooLarge {
            provider: self.provider.clone(),
            limit_bytes: self.opts.max_response_bytes,
        }
    }

    fn timeout(&self, phase: &'static str) -> ClientError {
        let limit_ms = match phase {
            "connect" => self.opts.connect_timeout_ms,
            "read" => self.opts.read_timeout_ms,
            _ => self.opts.overall_timeout_ms,
        };
        ClientError::Timeout {
            provider: self.provider.clone(),
            phase,
            limit_ms,
        }
    }

    fn map_transport(&self, e: ureq::Error, url: &str) -> Attempt {
        use ureq::Timeout as T;
        let transport = |message: String| ClientError::Transport {
            provider: self.provider.clone(),
            url: display_url(url).to_owned(),
            message: self.redact(&message),
        };
        match e {
            ureq::Error::Timeout(t) => Attempt::Fatal(self.timeout(match t {
                T::Resolve | T::Connect => "connect",
                T::Global | T::PerCall => "overall",
                _ => "read",
            })),
            ureq::Error::BodyExceedsLimit(_) => Attempt::Fatal(self.too_large()),
            ureq::Error::Io(io) if io.kind() == std::io::ErrorKind::TimedOut => {
                Attempt::Fatal(self.timeout("read"))
            }
            ureq::Error::Io(io) => {
                Attempt::Retry(self.redact(&format!("connection error: {io}")), None)
            }
            ureq::Error::ConnectionFailed => Attempt::Retry("connection failed".to_owned(), None),
            ureq::Error::Protocol(p) => {
                Attempt::Retry(self.redact(&format!("malformed HTTP: {p}")), None)
            }
            other => Attempt::Fatal(transport(other.to_string())),
        }
    }
}

/// Reads at most `limit` bytes, ignoring errors (used for error bodies and snippets).
fn read_prefix(reader: impl Read, limit: u64) -> Vec<u8> {
    let mut buf = Vec::new();
    let _ = reader.take(limit).read_to_end(&mut buf);
    buf
}

/// `url` without its query string (presigned URLs carry signatures there).
pub(crate) fn display_url(url: &str) -> &str {
    url.split(['?', '#']).next().unwrap_or(url)
}

/// `base` + `/` + `path`, with exactly one slash between them.
pub(crate) fn join_url(base: &str, path: &str) -> String {
    format!(
        "{}/{}",
        base.trim_end_matches('/'),
        path.trim_start_matches('/')
    )
}

/// Checks that `url` is an absolute http(s) URL.
pub(crate) fn check_base_url(backend: &str, url: &str) -> Result<(), ClientError> {
    if url.starts_with("http://") || url.starts_with("https://") {
        Ok(())
    } else {
        Err(ClientError::InvalidConfig {
            backend: backend.to_owned(),
            reason: format!(
                "URL {:?} must start with http:// or https://",
                display_url(url)
            ),
        })
    }
}

/// What to tell the user for a non-retryable status.
fn status_hint(status: u16, key_env: Option<&str>, location: Option<&str>) -> String {
    let key = key_env.unwrap_or("the API key setting");
    match status {
        400 => "The request was invalid: check the model id, the options and the input image (format, size)".to_owned(),
        401 => format!("The API key was not accepted: check {key}"),
        402 | 403 => format!("The key lacks permission or credits: check your account and {key}"),
        404 => "Not found: check the base URL, the model id/version and the task id".to_owned(),
        413 => "The input is too large: send a smaller image".to_owned(),
        300..=399 => format!(
            "Unexpected redirect to {}: authenticated requests do not follow redirects, set the base URL to the final address",
            location.unwrap_or("an unknown location")
        ),
        _ => "Check the request options and the provider's documentation".to_owned(),
    }
}

/// Extracts a human message from an error body: the JSON shapes of Tripo
/// (`{"code","message","suggestion"}`), Gemini (`{"error":{"code","message","status"}}`),
/// OpenAI (`{"error":{"message","type","code"}}`) and FastAPI-style servers (`{"detail"}`),
/// else the start of the body as text.
pub(crate) fn provider_message(body: &[u8]) -> String {
    let text = |v: &serde_json::Value| -> Option<String> {
        match v {
            serde_json::Value::String(s) => Some(s.clone()),
            serde_json::Value::Null => None,
            other => Some(other.to_string()),
        }
    };
    let mut out = String::new();
    if let Ok(v) = serde_json::from_slice::<serde_json::Value>(body) {
        let err = v.get("error").filter(|e| e.is_object()).unwrap_or(&v);
        let message = err
            .get("message")
            .and_then(text)
            .or_else(|| v.get("error").and_then(text))
            .or_else(|| v.get("detail").and_then(text))
            .or_else(|| v.get("msg").and_then(text));
        if let Some(m) = message {
            out.push_str(&m);
        }
        let mut extra = Vec::new();
        for field in ["status", "type", "code"] {
            if let Some(x) = err.get(field).and_then(text) {
                extra.push(format!("{field} {x}"));
            }
        }
        if let Some(s) = v.get("suggestion").and_then(text) {
            extra.push(format!("suggestion: {s}"));
        }
        if !extra.is_empty() {
            if !out.is_empty() {
                out.push(' ');
            }
            out.push_str(&format!("[{}]", extra.join(", ")));
        }
    }
    if out.is_empty() {
        out = String::from_utf8_lossy(body).trim().to_owned();
    }
    if out.is_empty() {
        out = "(empty body)".to_owned();
    }
    if out.chars().count() > MESSAGE_LIMIT {
        out = out.chars().take(MESSAGE_LIMIT).collect::<String>() + "…";
    }
    out
}

/// A `multipart/form-data` body, written by hand (ureq's `multipart` feature draws a random
/// boundary; ours is derived from the content, so bodies are byte-identical across runs).
#[derive(Default)]
pub(crate) struct Multipart {
    parts: Vec<Part>,
}

/// One form field: name, optional (file name, content type), bytes.
type Part = (String, Option<(String, String)>, Vec<u8>);

impl Multipart {
    /// Adds a text field.
    pub fn text(mut self, name: &str, value: &str) -> Self {
        self.parts
            .push((name.to_owned(), None, value.as_bytes().to_vec()));
        self
    }

    /// Adds a file field.
    pub fn file(mut self, name: &str, filename: &str, content_type: &str, bytes: &[u8]) -> Self {
        self.parts.push((
            name.to_owned(),
            Some((filename.to_owned(), content_type.to_owned())),
            bytes.to_vec(),
        ));
        self
    }

    /// The encoded body and its `Content-Type` header value.
    pub fn finish(self) -> Body {
        let mut h = Sha256::new();
        for (name, file, bytes) in &self.parts {
            h.update(name.as_bytes());
            if let Some((f, c)) = file {
                h.update(f.as_bytes());
                h.update(c.as_bytes());
            }
            h.update(bytes);
        }
        let digest = h.finalize();
        let mut salt = 0u32;
        loop {
            let boundary = format!("hairgen-{}-{salt}", hex(&digest[..12]));
            let body = self.encode(&boundary);
            if !self
                .parts
                .iter()
                .any(|(_, _, b)| b.windows(boundary.len()).any(|w| w == boundary.as_bytes()))
            {
                return Body {
                    content_type: format!("multipart/form-data; boundary={boundary}"),
                    bytes: body,
                };
            }
            salt += 1;
        }
    }

    fn encode(&self, boundary: &str) -> Vec<u8> {
        let mut out = Vec::new();
        for (name, file, bytes) in &self.parts {
            out.extend_from_slice(format!("--{boundary}\r\n").as_bytes());
            match file {
                Some((filename, ct)) => out.extend_from_slice(
                    format!(
                        "Content-Disposition: form-data; name=\"{name}\"; filename=\"{filename}\"\r\nContent-Type: {ct}\r\n\r\n"
                    )
                    .as_bytes(),
                ),
                None => out.extend_from_slice(
                    format!("Content-Disposition: form-data; name=\"{name}\"\r\n\r\n").as_bytes(),
                ),
            }
            out.extend_from_slice(bytes);
            out.extend_from_slice(b"\r\n");
        }
        out.extend_from_slice(format!("--{boundary}--\r\n").as_bytes());
        out
    }
}

/// Lower-case hex of `bytes`.
pub(crate) fn hex(bytes: &[u8]) -> String {
    use std::fmt::Write;
    let mut s = String::with_capacity(bytes.len() * 2);
    for b in bytes {
        let _ = write!(s, "{b:02x}");
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// HTTPS goes through rustls with the ring provider: the agent opens a TLS handshake (a
    /// ClientHello record, content type 0x16) instead of panicking for want of a provider, and
    /// a peer that closes the connection is a transport error. Loopback only.
    #[test]
    fn https_starts_a_tls_handshake_with_the_ring_provider() {
        use std::io::Read;
        let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        let port = listener.local_addr().unwrap().port();
        let peer = std::thread::spawn(move || {
            let (mut s, _) = listener.accept().unwrap();
            let mut first = [0u8; 3];
            s.read_exact(&mut first).unwrap();
            first
        });
        let opts = HttpOptions::default()
            .with_retry(RetryOptions::default().with_max_attempts(1))
            .with_timeouts_ms(2000, 2000, 5000);
        let client = HttpClient::new("t", &opts, None, None).unwrap();
        let req = Request::get(
            format!("https://127.0.0.1:{port}/x"),
            Auth::None,
            Expect::Json,
        );
        let id = crate::BackendId {
            backend: "t".into(),
            model: "m".into(),
            params: String::new(),
        };
        let mut info = crate::CallInfo::new(id);
        assert!(client.execute(&req, &mut info).is_err());
        let first = peer.join().unwrap();
        assert_eq!(first[0], 0x16, "a TLS handshake record: {first:?}");
        assert_eq!(first[1], 0x03, "TLS major version 3: {first:?}");
    }

    #[test]
    fn backoff_doubles_and_caps() {
        let r = RetryOptions::default().with_backoff_ms(100, 1000);
        assert_eq!(
            (1..=6).map(|n| r.base_backoff_ms(n)).collect::<Vec<_>>(),
            vec![100, 200, 400, 800, 1000, 1000]
        );
        assert_eq!(r.base_backoff_ms(200), 1000);
    }

    #[test]
    fn jitter_stays_in_band_and_is_seeded() {
        let opts = HttpOptions::default().with_retry(
            RetryOptions::default()
                .with_backoff_ms(1000, 1000)
                .with_jitter(0.25),
        );
        let a = HttpClient::new("t", &opts, None, None).unwrap();
        let b = HttpClient::new("t", &opts, None, None).unwrap();
        let wa: Vec<u64> = (1..50).map(|n| a.jittered_backoff(n)).collect();
        let wb: Vec<u64> = (1..50).map(|n| b.jittered_backoff(n)).collect();
        assert_eq!(wa, wb, "same seed, same waits");
        assert!(wa.iter().all(|&w| (750..=1250).contains(&w)), "{wa:?}");
        assert!(wa.iter().any(|&w| w != wa[0]), "jitter varies");
    }

    #[test]
    fn provider_messages() {
        let tripo = br#"{"code":2002,"message":"This task type is not supported","suggestion":"Refer to docs"}"#;
        let m = provider_message(tripo);
        assert!(
            m.contains("This task type is not supported")
                && m.contains("code 2002")
                && m.contains("Refer to docs"),
            "{m}"
        );
        let gemini =
            br#"{"error":{"code":400,"message":"API key not valid.","status":"INVALID_ARGUMENT"}}"#;
        let m = provider_message(gemini);
        assert!(
            m.starts_with("API key not valid.") && m.contains("INVALID_ARGUMENT"),
            "{m}"
        );
        let openai =
            br#"{"error":{"message":"Invalid image","type":"invalid_request_error","code":null}}"#;
        let m = provider_message(openai);
        assert_eq!(m, "Invalid image [type invalid_request_error]");
        assert_eq!(provider_message(br#"{"detail":"busy"}"#), "busy");
        assert_eq!(
            provider_message(b"<h1>Bad Gateway</h1>"),
            "<h1>Bad Gateway</h1>"
        );
        assert_eq!(provider_message(b""), "(empty body)");
        let long = vec![b'x'; 5000];
        assert!(provider_message(&long).chars().count() <= MESSAGE_LIMIT + 1);
    }

    #[test]
    fn multipart_is_deterministic_and_well_formed() {
        let mk = || {
            Multipart::default()
                .text("model", "gpt-image-1")
                .file("image", "image.png", "image/png", b"\x89PNGdata")
                .finish()
        };
        let a = mk();
        let b = mk();
        assert_eq!(a.bytes, b.bytes);
        let boundary = a.content_type.split("boundary=").nth(1).unwrap().to_owned();
        let text = String::from_utf8_lossy(&a.bytes);
        assert!(text.starts_with(&format!("--{boundary}\r\n")));
        assert!(text.ends_with(&format!("--{boundary}--\r\n")));
        assert!(text.contains("name=\"image\"; filename=\"image.png\"\r\nContent-Type: image/png\r\n\r\n\u{FFFD}PNGdata\r\n"));
    }

    #[test]
    fn urls() {
        assert_eq!(join_url("http://a/b/", "/c"), "http://a/b/c");
        assert_eq!(
            display_url("https://s3/x.glb?X-Amz-Signature=abc"),
            "https://s3/x.glb"
        );
        assert!(check_base_url("t", "ftp://x").is_err());
        assert!(check_base_url("t", "http://127.0.0.1:1").is_ok());
    }

    #[test]
    fn invalid_options_are_rejected() {
        let o = HttpOptions::default().with_retry(RetryOptions::default().with_max_attempts(0));
        assert!(matches!(
            HttpClient::new("t", &o, None, None),
            Err(ClientError::InvalidConfig { .. })
        ));
        let o = HttpOptions::default().with_retry(RetryOptions::default().with_jitter(2.0));
        assert!(HttpClient::new("t", &o, None, None).is_err());
    }
}
