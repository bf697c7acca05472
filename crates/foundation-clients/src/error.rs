//! [`ClientError`]: every way a backend call can fail, each saying how to fix it.
//!
//! No variant ever holds an API key: provider messages are scrubbed with
//! [`Secret::redact_in`](crate::Secret::redact_in) before they are stored here.

use std::path::PathBuf;

/// Error of a foundation-model call (HTTP, command, replay), of the cache or of the prompt file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ClientError {
    /// The environment variable that should hold the API key is not set.
    #[error(
        "API key missing: set the environment variable {var} (or give the key in the config file)"
    )]
    MissingApiKey {
        /// Variable that was read, e.g. `TRIPO_API_KEY`.
        var: String,
    },
    /// The API key is blank.
    #[error("API key from {source_name} is empty: paste the whole key")]
    EmptyApiKey {
        /// Where the key came from (variable name or "config").
        source_name: String,
    },
    /// The provider refused the request (HTTP 400/401/403/404/...): its own message is included.
    #[error("{provider} rejected the request (HTTP {status}): {message} — {hint}")]
    Rejected {
        /// Backend name, e.g. `tripo`.
        provider: String,
        /// HTTP status (or 200 when the provider signals failure in the JSON body).
        status: u16,
        /// Message from the provider's response body (key redacted).
        message: String,
        /// What to do about it.
        hint: String,
    },
    /// Retryable failures (429, 5xx, dropped connections) went on until the attempt budget ran out.
    #[error(
        "{provider}: gave up after {attempts} attempts; last failure: {last}. \
         The service is overloaded or down: retry later, or raise retry.max_attempts"
    )]
    RetriesExhausted {
        /// Backend name.
        provider: String,
        /// Attempts made.
        attempts: u32,
        /// Description of the last failure (status + provider message, key redacted).
        last: String,
    },
    /// The server asked us to wait longer (Retry-After) than `retry.max_retry_after_ms` allows.
    #[error(
        "{provider}: rate limited, the server asks to wait {retry_after_s} s (more than the \
         configured limit of {limit_ms} ms): retry later or raise retry.max_retry_after_ms"
    )]
    RateLimited {
        /// Backend name.
        provider: String,
        /// Seconds the server asked for.
        retry_after_s: u64,
        /// Configured limit.
        limit_ms: u64,
    },
    /// A connect/read/overall timeout fired.
    #[error(
        "{provider}: {phase} timed out ({limit_ms} ms): the server is slow or unreachable; raise http.{phase}_timeout_ms if it is just slow"
    )]
    Timeout {
        /// Backend name.
        provider: String,
        /// `connect`, `read` or `overall`.
        phase: &'static str,
        /// The limit that fired.
        limit_ms: u64,
    },
    /// A network-level failure (refused connection, reset, truncated body, bad HTTP).
    #[error("{provider}: network error talking to {url}: {message}")]
    Transport {
        /// Backend name.
        provider: String,
        /// URL without query string.
        url: String,
        /// What happened.
        message: String,
    },
    /// The response body is larger than `http.max_response_bytes`.
    #[error(
        "{provider}: response larger than the {limit_bytes}-byte cap: raise http.max_response_bytes if this is expected"
    )]
    ResponseTooLarge {
        /// Backend name.
        provider: String,
        /// The cap.
        limit_bytes: u64,
    },
    /// The response has a content type we cannot use (e.g. an HTML error page from a proxy).
    #[error(
        "{provider}: expected {expected} but the server sent {got:?} (starts with {snippet:?}): check the base URL"
    )]
    UnexpectedContentType {
        /// Backend name.
        provider: String,
        /// What we wanted.
        expected: String,
        /// The `Content-Type` header.
        got: String,
        /// First bytes of the body, as text (key redacted).
        snippet: String,
    },
    /// The response parsed but does not have the documented shape.
    #[error("{provider}: unexpected response: {reason}")]
    InvalidResponse {
        /// Backend name.
        provider: String,
        /// What was wrong.
        reason: String,
    },
    /// The model answered without an image (refusal, safety block, text only).
    #[error("{provider}: the model returned no image ({reason}); rephrase the prompt or retry")]
    NoImage {
        /// Backend name.
        provider: String,
        /// Finish/block reason and any text the model wrote instead.
        reason: String,
    },
    /// Bytes that should be an image do not decode.
    #[error("{what} is not a decodable image: {reason}")]
    InvalidImage {
        /// Which image (e.g. `gemini response`, `views/front.gray.png`).
        what: String,
        /// Decoder message.
        reason: String,
    },
    /// An image has the wrong size (docs/design.md §2: it must equal the camera's).
    #[error(
        "{what} is {got_width}x{got_height} but {expected_width}x{expected_height} was expected: resize it to the render's size"
    )]
    ImageSizeMismatch {
        /// Which image.
        what: String,
        /// Expected width in pixels.
        expected_width: u32,
        /// Expected height in pixels.
        expected_height: u32,
        /// Actual width in pixels.
        got_width: u32,
        /// Actual height in pixels.
        got_height: u32,
    },
    /// An image is (almost) entirely black: the model failed.
    #[error(
        "{what} is all black (max channel value {max_value}): the model failed; retry or edit the image by hand"
    )]
    BlackImage {
        /// Which image.
        what: String,
        /// Largest channel value found.
        max_value: u8,
    },
    /// The input image's MIME type is not one the backends accept.
    #[error("unsupported input image type {mime:?}: use image/png, image/jpeg or image/webp")]
    UnsupportedMime {
        /// The MIME type given.
        mime: String,
    },
    /// A GLB (binary glTF) is malformed.
    #[error("{what} is not a valid GLB: {reason}")]
    InvalidGlb {
        /// Which file.
        what: String,
        /// What is wrong with the header or chunks.
        reason: String,
    },
    /// A mesh in a text format (OBJ/PLY/...) does not look like one.
    #[error("{what} is not a valid {format} mesh: {reason}")]
    InvalidMesh {
        /// Which file.
        what: String,
        /// Format name.
        format: String,
        /// What is wrong.
        reason: String,
    },
    /// An asynchronous provider task ended without success.
    #[error(
        "{provider} task {task_id} ended with status {status:?}{message}: retry, or change the input image"
    )]
    TaskFailed {
        /// Backend name.
        provider: String,
        /// Provider task id (safe to share with the provider's support).
        task_id: String,
        /// Final status (`failed`, `banned`, `expired`, ...).
        status: String,
        /// Extra detail, prefixed with ": " when present.
        message: String,
    },
    /// Polling an asynchronous task ran past `poll.timeout_ms`.
    #[error(
        "{provider} task {task_id} did not finish within {waited_ms} ms (last status {last_status:?}): raise poll.timeout_ms, or fetch it later"
    )]
    PollTimeout {
        /// Backend name.
        provider: String,
        /// Provider task id.
        task_id: String,
        /// Time spent polling.
        waited_ms: u64,
        /// Last status seen.
        last_status: String,
    },
    /// A backend option is invalid (empty URL, bad template, ...).
    #[error("invalid {backend} configuration: {reason}")]
    InvalidConfig {
        /// Backend name.
        backend: String,
        /// What to change.
        reason: String,
    },
    /// The local command could not be started.
    #[error("could not start {program:?}: {source}; check that it is installed and on PATH")]
    CommandSpawn {
        /// Program name.
        program: String,
        /// OS error.
        #[source]
        source: std::io::Error,
    },
    /// The local command exited with a failure status.
    #[error("{program:?} exited with {status}; stderr ends with: {stderr_tail}")]
    CommandFailed {
        /// Program name.
        program: String,
        /// Exit status as text.
        status: String,
        /// Last lines of its standard error.
        stderr_tail: String,
    },
    /// The local command ran past its timeout and was killed.
    #[error("{program:?} ran longer than {timeout_ms} ms and was killed: raise command.timeout_ms")]
    CommandTimeout {
        /// Program name.
        program: String,
        /// The timeout.
        timeout_ms: u64,
    },
    /// The local command succeeded but did not write its output file.
    #[error(
        "{program:?} exited successfully but wrote nothing to {path}: its template must write to {{output}}"
    )]
    CommandNoOutput {
        /// Program name.
        program: String,
        /// Expected output path.
        path: PathBuf,
    },
    /// A replay folder lacks a file that is required (a mesh; views are optional and never error).
    #[error(
        "replay: {what} not found (looked for {looked_for}): put the file there or use another backend"
    )]
    ReplayMissing {
        /// What was needed.
        what: String,
        /// Paths tried.
        looked_for: String,
    },
    /// The replay editor was called without a view target, so it cannot know which file to read.
    #[error(
        "replay: the request names no view/kind, so no file can be chosen (internal: the caller must set EditRequest::target)"
    )]
    ReplayNeedsTarget,
    /// The prompt file is malformed.
    #[error("prompt file {path}: {reason}")]
    Prompts {
        /// File path (or `<embedded>`).
        path: String,
        /// Parse error or missing prompt.
        reason: String,
    },
    /// A landmark file/answer is malformed.
    #[error("landmarks from {what}: {reason}")]
    InvalidLandmarks {
        /// Source.
        what: String,
        /// What is wrong.
        reason: String,
    },
    /// Reading or writing a file failed.
    #[error("{action} {path}: {source}")]
    Io {
        /// `reading`, `writing`, ...
        action: &'static str,
        /// The path.
        path: PathBuf,
        /// OS error.
        #[source]
        source: std::io::Error,
    },
    /// A bug in this crate: please report it.
    #[error("internal error in foundation-clients (please report): {0}")]
    Internal(String),
}

impl ClientError {
    /// Shorthand for [`ClientError::Io`].
    pub(crate) fn io(
        action: &'static str,
        path: impl Into<PathBuf>,
        source: std::io::Error,
    ) -> Self {
        ClientError::Io {
            action,
            path: path.into(),
            source,
        }
    }
}
