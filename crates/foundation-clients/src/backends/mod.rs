//! Backend implementations of [`ImageTo3d`](crate::ImageTo3d), [`ImageEditor`](crate::ImageEditor)
//! and [`LandmarkDetector`](crate::LandmarkDetector).
//!
//! | backend | trait(s) | transport |
//! | --- | --- | --- |
//! | [`tripo`] | `ImageTo3d` | Tripo 3D API v2: upload → `image_to_model` task → poll → GLB |
//! | [`gemini`] | `ImageEditor`, `LandmarkDetector` | Gemini `models/{model}:generateContent`, inline image in, image (edits) or JSON text (landmarks) out |
//! | [`openai`] | `ImageEditor` | OpenAI `images/edits` (multipart), `b64_json` out |
//! | [`selfhosted`] | `ImageTo3d` | a user's server: POST the image, get mesh bytes |
//! | [`command`] | all three | a local program with `{input}`/`{output}`/`{prompt}` placeholders |
//! | [`replay`] | all three | files in a folder (docs/design.md §2 views contract) |

pub mod command;
pub mod gemini;
pub mod openai;
pub mod replay;
pub mod selfhosted;
pub mod tripo;

use crate::error::ClientError;
use crate::types::{CallInfo, EditOutcome, EditRequest, EditedImage, sniff_image_mime};
use crate::validate::{ImageChecks, expected_size, validate_image};

/// Validates an answer image for `request` and wraps it.
pub(crate) fn finish_edit(
    bytes: Vec<u8>,
    request: &EditRequest<'_>,
    checks: &ImageChecks,
    what: &str,
    info: CallInfo,
) -> Result<EditOutcome, ClientError> {
    let expected = expected_size(request.size, request.image.bytes)?;
    let (width, height) = validate_image(&bytes, expected, checks, what)?;
    let mime = sniff_image_mime(&bytes)
        .unwrap_or("application/octet-stream")
        .to_owned();
    Ok(EditOutcome::Image(EditedImage {
        bytes,
        mime,
        width,
        height,
        info,
    }))
}

/// Checks that a model id is safe to put into a URL path segment.
pub(crate) fn check_model_id(backend: &str, model: &str) -> Result<(), ClientError> {
    let ok = !model.is_empty()
        && model
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '-' | '_'));
    if ok {
        Ok(())
    } else {
        Err(ClientError::InvalidConfig {
            backend: backend.to_owned(),
            reason: format!(
                "model id {model:?} may only contain letters, digits, '.', '-' and '_'"
            ),
        })
    }
}

/// Canonical JSON of `value` for [`BackendId::params`](crate::BackendId::params).
pub(crate) fn params_json(value: serde_json::Value) -> String {
    value.to_string()
}
