//! Config-file selection of backends: `[lrm] backend = "tripo" ...`, `[lmm] backend = "gemini" ...`.
//!
//! These enums (de)serialise the backend choice and its options; they never hold a key. Keys come
//! from the variable named in the options (`api_key_env`) or from an explicit [`Secret`] the caller
//! read from its own config file.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use crate::backends::command::{CommandEditor, CommandImageTo3d, CommandLandmarks, CommandOptions};
use crate::backends::gemini::{GeminiEditor, GeminiLandmarks, GeminiOptions};
use crate::backends::openai::{OpenAiEditor, OpenAiOptions};
use crate::backends::replay::{ReplayEditor, ReplayImageTo3d, ReplayLandmarks};
use crate::backends::selfhosted::{SelfHostedImageTo3d, SelfHostedOptions};
use crate::backends::tripo::{TripoImageTo3d, TripoOptions};
use crate::error::ClientError;
use crate::secret::Secret;
use crate::types::{ImageEditor, ImageTo3d, LandmarkDetector};

/// Which LRM (image → mesh) backend to use.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "backend", rename_all = "snake_case")]
#[non_exhaustive]
pub enum LrmConfig {
    /// Tripo 3D.
    Tripo(TripoOptions),
    /// A self-hosted HTTP server.
    SelfHosted(SelfHostedOptions),
    /// A local program.
    Command(CommandOptions),
    /// A mesh file or folder.
    Replay {
        /// File, or folder holding `mesh.glb`/`mesh.obj`/...
        path: PathBuf,
    },
}

/// Which LMM (image editor) backend to use.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "backend", rename_all = "snake_case")]
#[non_exhaustive]
pub enum LmmConfig {
    /// Google Gemini image models.
    Gemini(GeminiOptions),
    /// OpenAI image edits.
    #[serde(rename = "openai")]
    OpenAi(OpenAiOptions),
    /// A local program.
    Command(CommandOptions),
    /// Answers saved in the views folder (manual workflow).
    Replay {
        /// The views folder.
        dir: PathBuf,
    },
}

/// Which facial-landmark detector to use (the alignment's landmark refinement).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "backend", rename_all = "snake_case")]
#[non_exhaustive]
pub enum LandmarkConfig {
    /// A Gemini model prompted for landmark JSON. Built from a config file, `model` defaults to
    /// the image model (it answers text too); [`GeminiOptions::landmarks`] picks the text model.
    Gemini(GeminiOptions),
    /// A local program writing landmark JSON.
    Command(CommandOptions),
    /// A landmark JSON file (or `landmarks.json` in a folder).
    Replay {
        /// File or folder.
        path: PathBuf,
    },
}

/// A boxed LRM backend.
pub type DynImageTo3d = Box<dyn ImageTo3d + Send + Sync>;
/// A boxed LMM backend.
pub type DynImageEditor = Box<dyn ImageEditor + Send + Sync>;
/// A boxed landmark detector.
pub type DynLandmarkDetector = Box<dyn LandmarkDetector + Send + Sync>;

/// Builds the LRM backend of `cfg`; `key` overrides the environment variable.
///
/// # Errors
/// [`ClientError::MissingApiKey`] and [`ClientError::InvalidConfig`].
pub fn build_lrm(cfg: &LrmConfig, key: Option<Secret>) -> Result<DynImageTo3d, ClientError> {
    Ok(match cfg {
        LrmConfig::Tripo(o) => {
            let key = match key {
                Some(k) => k,
                None => Secret::from_env(&o.api_key_env)?,
            };
            Box::new(TripoImageTo3d::new(o.clone(), key)?)
        }
        LrmConfig::SelfHosted(o) => match key {
            Some(k) => Box::new(SelfHostedImageTo3d::new(o.clone(), Some(k))?),
            None => Box::new(SelfHostedImageTo3d::from_env(o.clone())?),
        },
        LrmConfig::Command(o) => Box::new(CommandImageTo3d::new(o.clone())?),
        LrmConfig::Replay { path } => Box::new(ReplayImageTo3d::new(path.clone())),
    })
}

/// Builds the LMM backend of `cfg`; `key` overrides the environment variable.
///
/// # Errors
/// [`ClientError::MissingApiKey`] and [`ClientError::InvalidConfig`].
pub fn build_lmm(cfg: &LmmConfig, key: Option<Secret>) -> Result<DynImageEditor, ClientError> {
    Ok(match cfg {
        LmmConfig::Gemini(o) => {
            let key = match key {
                Some(k) => k,
                None => Secret::from_env(&o.api_key_env)?,
            };
            Box::new(GeminiEditor::new(o.clone(), key)?)
        }
        LmmConfig::OpenAi(o) => {
            let key = match key {
                Some(k) => k,
                None => Secret::from_env(&o.api_key_env)?,
            };
            Box::new(OpenAiEditor::new(o.clone(), key)?)
        }
        LmmConfig::Command(o) => Box::new(CommandEditor::new(o.clone())?),
        LmmConfig::Replay { dir } => Box::new(ReplayEditor::new(dir.clone())),
    })
}

/// Builds the landmark detector of `cfg`; `key` overrides the environment variable.
///
/// # Errors
/// [`ClientError::MissingApiKey`] and [`ClientError::InvalidConfig`].
pub fn build_landmarks(
    cfg: &LandmarkConfig,
    key: Option<Secret>,
) -> Result<DynLandmarkDetector, ClientError> {
    Ok(match cfg {
        LandmarkConfig::Gemini(o) => {
            let key = match key {
                Some(k) => k,
                None => Secret::from_env(&o.api_key_env)?,
            };
            Box::new(GeminiLandmarks::new(o.clone(), key)?)
        }
        LandmarkConfig::Command(o) => Box::new(CommandLandmarks::new(o.clone())?),
        LandmarkConfig::Replay { path } => Box::new(ReplayLandmarks::new(path.clone())),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn toml_round_trip_and_build() {
        let text = "backend = \"gemini\"\nmodel = \"gemini-3-pro-image-preview\"\n\n[http]\nmax_response_bytes = 1000\n";
        let cfg: LmmConfig = toml::from_str(text).unwrap();
        let LmmConfig::Gemini(o) = &cfg else {
            panic!("{cfg:?}")
        };
        assert_eq!(o.model, "gemini-3-pro-image-preview");
        assert_eq!(o.http.max_response_bytes, 1000);
        assert_eq!(o.http.retry.max_attempts, crate::http::DEFAULT_MAX_ATTEMPTS);
        let back: LmmConfig = toml::from_str(&toml::to_string(&cfg).unwrap()).unwrap();
        assert_eq!(back, cfg);
        let key = Secret::new("k-123456", "test").unwrap();
        let editor = build_lmm(&cfg, Some(key)).unwrap();
        assert_eq!(editor.id().model, "gemini-3-pro-image-preview");

        let replay: LrmConfig =
            toml::from_str("backend = \"replay\"\npath = \"mesh.glb\"\n").unwrap();
        assert!(build_lrm(&replay, None).is_ok());
        let openai: LmmConfig = toml::from_str(
            "backend = \"openai\"\napi_key_env = \"HAIRGEN_TEST_UNSET_KEY_VAR_1\"\n",
        )
        .unwrap();
        assert!(matches!(
            build_lmm(&openai, None),
            Err(ClientError::MissingApiKey { .. })
        ));
    }
}
