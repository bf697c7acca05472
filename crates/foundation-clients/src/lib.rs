//! Pluggable image-to-3D (LRM) and image-editing (LMM) backends: HTTP, command, replay, cache.
//!
//! Part of the hairgen workspace; see `docs/ARCHITECTURE.md`.
//!
//! **Architecture Invariant:** this crate depends on no geometry crate, and no geometry crate
//! depends on it. Meshes cross this boundary as bytes + [`MeshFormat`]; images as encoded bytes.
//!
//! - Traits: [`ImageTo3d`] (LRM), [`ImageEditor`] (LMM), [`LandmarkDetector`] — narrow and
//!   object-safe (`Box<dyn ImageEditor>`).
//! - Backends ([`backends`]): Tripo 3D, Gemini `generateContent`, OpenAI image edits,
//!   self-hosted HTTP, local command, replay folder. [`config`] builds one from a config file.
//! - [`cache`]: content-addressed response cache (`--no-cache` = [`CacheMode::Off`]).
//! - [`prompts`]: the paper's three prompts (editable TOML); [`manual`] writes `PROMPTS.md`.
//! - [`http`]: timeouts, retries with backoff + jitter honouring `Retry-After`, response cap.
//! - [`validate`]: answers are checked (image decodes, right size, not black; GLB container).
//! - [`secret`]: API keys only from env vars or explicit config values, never printed, logged,
//!   cached or serialised.

pub mod backends;
pub mod cache;
pub mod config;
pub mod error;
pub mod http;
pub mod manual;
pub mod prompts;
pub mod secret;
pub mod types;
pub mod validate;

pub use backends::command::{CommandEditor, CommandImageTo3d, CommandLandmarks, CommandOptions};
pub use backends::gemini::{DEFAULT_LANDMARK_PROMPT, GeminiEditor, GeminiLandmarks, GeminiOptions};
pub use backends::openai::{OpenAiEditor, OpenAiOptions};
pub use backends::replay::{
    ReplayEditor, ReplayImageTo3d, ReplayLandmarks, ViewEvidence, views_inventory,
};
pub use backends::selfhosted::{SelfHostedImageTo3d, SelfHostedOptions, UploadStyle};
pub use backends::tripo::{PollOptions, TripoImageTo3d, TripoOptions};
pub use cache::{Cache, CacheMode, CacheOptions, CachedEditor, CachedImageTo3d, cache_key};
pub use config::{
    DynImageEditor, DynImageTo3d, DynLandmarkDetector, LandmarkConfig, LmmConfig, LrmConfig,
    build_landmarks, build_lmm, build_lrm,
};
pub use error::ClientError;
pub use http::{HttpOptions, RetryOptions};
pub use manual::{prompts_markdown, write_prompts_md};
pub use prompts::PromptSet;
pub use secret::{HTTP_LOG_FILTER, Secret};
pub use types::{
    BackendId, CacheStatus, CallInfo, EditOutcome, EditRequest, EditedImage, ImageEditor,
    ImageInput, ImageTo3d, LandmarkDetector, Landmarks, MeshFormat, MeshOutput, PromptKind,
    SizeCheck, ViewTarget,
};
pub use validate::{ImageChecks, validate_glb, validate_image, validate_mesh};
