//! The LMM prompt set: the paper's three prompts by default, overridable by a user file.
//!
//! The default lives in `prompts/default.toml` (embedded with `include_str!`), the exact texts of
//! the paper's appendix ("Render image 2 grayscale texture", "Parting line labeling", "Ponytail
//! masking") with LaTeX escapes removed. Users dump it ([`PromptSet::default_toml`]), edit it, and
//! load it back ([`PromptSet::load`]).

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::ClientError;
use crate::types::PromptKind;

/// The embedded default prompt file (TOML).
pub const DEFAULT_PROMPTS_TOML: &str = include_str!("../prompts/default.toml");

/// Version of the prompt file format this crate reads.
pub const PROMPTS_FORMAT_VERSION: u32 = 1;

/// One text per [`PromptKind`].
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PromptSet {
    /// File format version ([`PROMPTS_FORMAT_VERSION`]).
    pub version: u32,
    /// Prompt 1: render → grayscale strand texture.
    pub grayscale: String,
    /// Prompt 2: red parting line.
    pub parting: String,
    /// Prompt 3: blue mask of gathered hair.
    pub constrained: String,
}

impl Default for PromptSet {
    fn default() -> Self {
        PromptSet::from_toml_str(DEFAULT_PROMPTS_TOML, "<embedded default>")
            .expect("the embedded prompts/default.toml is checked by a unit test")
    }
}

impl PromptSet {
    /// The paper's prompts (same as `Default`).
    pub fn paper() -> Self {
        PromptSet::default()
    }

    /// The default file's text, comments included, for users to copy and edit.
    pub fn default_toml() -> &'static str {
        DEFAULT_PROMPTS_TOML
    }

    /// Parses a prompt file; `origin` names it in errors.
    ///
    /// # Errors
    /// [`ClientError::Prompts`] on TOML errors, unknown keys, a wrong version or an empty prompt.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, ClientError> {
        let bad = |reason: String| ClientError::Prompts {
            path: origin.to_owned(),
            reason,
        };
        let set: PromptSet = toml::from_str(text).map_err(|e| bad(e.to_string()))?;
        if set.version != PROMPTS_FORMAT_VERSION {
            return Err(bad(format!(
                "version = {} but this hairgen reads version {PROMPTS_FORMAT_VERSION}",
                set.version
            )));
        }
        for kind in PromptKind::ALL {
            if set.get(kind).trim().is_empty() {
                return Err(bad(format!("prompt `{}` is empty", key(kind))));
            }
        }
        Ok(set)
    }

    /// Reads a prompt file.
    ///
    /// # Errors
    /// [`ClientError::Io`] if unreadable, else as [`Self::from_toml_str`].
    pub fn load(path: &Path) -> Result<Self, ClientError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| ClientError::io("reading prompt file", path, e))?;
        PromptSet::from_toml_str(&text, &path.display().to_string())
    }

    /// The text for `kind`, trimmed.
    pub fn get(&self, kind: PromptKind) -> &str {
        match kind {
            PromptKind::Grayscale => self.grayscale.trim(),
            PromptKind::Parting => self.parting.trim(),
            PromptKind::Constrained => self.constrained.trim(),
        }
    }
}

/// The TOML key of `kind`.
fn key(kind: PromptKind) -> &'static str {
    match kind {
        PromptKind::Grayscale => "grayscale",
        PromptKind::Parting => "parting",
        PromptKind::Constrained => "constrained",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_default_is_the_papers_text() {
        let p = PromptSet::paper();
        assert!(
            p.get(PromptKind::Grayscale)
                .starts_with("Process this hair image into a clean grayscale texture map")
        );
        assert!(
            p.get(PromptKind::Grayscale)
                .ends_with("pure texture, no lighting artifacts.")
        );
        assert!(
            p.get(PromptKind::Parting)
                .contains("bright red line (#FF0000, 1 pixel wide")
        );
        assert!(
            p.get(PromptKind::Parting)
                .ends_with("Only add the red overlay line on top.")
        );
        assert!(p.get(PromptKind::Constrained).contains("(hex #0000FF)"));
        assert!(p.get(PromptKind::Constrained).ends_with(
            "No inpainting, background reconstruction, or content generation in masked areas."
        ));
        for k in PromptKind::ALL {
            assert!(!p.get(k).contains('\\'), "LaTeX escapes removed");
        }
    }

    #[test]
    fn user_file_overrides_and_errors_are_clear() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.toml");
        std::fs::write(
            &path,
            "version = 1\ngrayscale = 'g'\nparting = 'p'\nconstrained = 'c'\n",
        )
        .unwrap();
        let p = PromptSet::load(&path).unwrap();
        assert_eq!(
            (
                p.get(PromptKind::Grayscale),
                p.get(PromptKind::Parting),
                p.get(PromptKind::Constrained)
            ),
            ("g", "p", "c")
        );

        let missing =
            PromptSet::from_toml_str("version = 1\ngrayscale = 'g'\nparting = 'p'\n", "x.toml")
                .unwrap_err();
        assert!(missing.to_string().contains("constrained"), "{missing}");
        let unknown = PromptSet::from_toml_str(
            "version = 1\ngrayscale='g'\nparting='p'\nconstrained='c'\nextra='e'\n",
            "x.toml",
        )
        .unwrap_err();
        assert!(unknown.to_string().contains("extra"), "{unknown}");
        let empty = PromptSet::from_toml_str(
            "version = 1\ngrayscale=' '\nparting='p'\nconstrained='c'\n",
            "x.toml",
        )
        .unwrap_err();
        assert!(empty.to_string().contains("grayscale"), "{empty}");
        let version = PromptSet::from_toml_str(
            "version = 7\ngrayscale='g'\nparting='p'\nconstrained='c'\n",
            "x.toml",
        )
        .unwrap_err();
        assert!(version.to_string().contains("version"), "{version}");
        assert!(matches!(
            PromptSet::load(&dir.path().join("nope.toml")),
            Err(ClientError::Io { .. })
        ));
    }
}
