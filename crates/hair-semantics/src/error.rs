//! Errors and per-stage diagnostics of the semantic partition.

use serde::{Deserialize, Serialize};

/// Bad input to the semantic stage (what to fix is in each message).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SemanticsError {
    /// An overlay image does not have its camera's size.
    #[error(
        "view `{view}`: the {overlay} overlay is {got:?} pixels but the camera is {expected:?}; \
         resize the image to the camera (or fix cameras.json)"
    )]
    ImageSize {
        /// View name.
        view: String,
        /// `"parting"` or `"constrained"`.
        overlay: &'static str,
        /// Camera `(width, height)`.
        expected: (u32, u32),
        /// Image `(width, height)`.
        got: (u32, u32),
    },
    /// A G-buffer does not have its camera's size.
    #[error(
        "view `{view}`: G-buffer is {got:?} but the camera is {expected:?}; rasterize with this view's camera"
    )]
    GBufferSize {
        /// View name.
        view: String,
        /// Camera `(width, height)`.
        expected: (u32, u32),
        /// G-buffer `(width, height)`.
        got: (u32, u32),
    },
    /// A G-buffer references a face the mesh does not have. Not returned by
    /// [`crate::partition`]: face ids beyond the mesh are occluders (see
    /// [`crate::ViewInput::gbuffer`]); the variant exists for callers matching on it.
    #[error(
        "view `{view}`: G-buffer face id {face} but the mesh has {face_count} faces; rasterize this mesh"
    )]
    FaceOutOfRange {
        /// View name.
        view: String,
        /// Offending face id.
        face: u32,
        /// Faces of the mesh.
        face_count: usize,
    },
    /// A per-vertex input has the wrong length.
    #[error("`{what}` has {got} entries but the mesh has {expected} vertices")]
    VertexCount {
        /// Which input.
        what: &'static str,
        /// Vertices of the mesh.
        expected: usize,
        /// Entries given.
        got: usize,
    },
    /// An option is out of range.
    #[error("option `{option}`: {reason}")]
    InvalidOption {
        /// Option name.
        option: &'static str,
        /// What is wrong and what is accepted.
        reason: String,
    },
    /// A parting polyline JSON could not be read.
    #[error(
        "parting polyline JSON: {reason}; expected {{\"points\": [[x,y,z], ...]}} or [[x,y,z], ...] in metres"
    )]
    PartingJson {
        /// Parse error.
        reason: String,
    },
    /// The hair mesh and its occluder cannot be assembled into one scene.
    #[error("occluded G-buffer: {reason}; pass a valid occluder mesh (e.g. the bust)")]
    Occluder {
        /// What is wrong.
        reason: String,
    },
    /// Rasterizing a view failed.
    #[error("view `{view}`: rasterization failed: {source}")]
    Render {
        /// View name.
        view: String,
        /// Cause.
        #[source]
        source: hair_render::RenderError,
    },
}

/// What a diagnostic reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum DiagnosticCode {
    /// A view's parting overlay was implausible and ignored.
    PartingDropped,
    /// A view's constrained overlay was implausible and ignored.
    ConstrainedDropped,
    /// An overlay contained only specks (no usable label; counts as "nothing drawn").
    OnlySpecks,
    /// Small components were removed from an overlay.
    SpecksRemoved,
    /// The view's G-buffer covers no pixel.
    NoCoverage,
    /// Parting polylines were merged.
    PartingsMerged,
    /// A parting component was too short or too small and dropped.
    PartingComponentDropped,
    /// A parting could not be projected (no scalp).
    NoScalp,
    /// Small constrained components were removed or holes filled.
    RegionCleanup,
    /// Vertices no view saw got labels from their neighbours.
    UnseenFilled,
    /// Information about which source was used (overlays, hint, detector).
    Source,
    /// A geometric detection of a constrained structure (with confidence).
    Detection,
}

/// One message about what the stage did with its input, for `report.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Diagnostic {
    /// The view concerned, if any.
    pub view: Option<String>,
    /// Machine-readable kind.
    pub code: DiagnosticCode,
    /// Human-readable explanation with the numbers involved.
    pub message: String,
}

impl Diagnostic {
    /// A diagnostic about `view`.
    pub fn view(view: &str, code: DiagnosticCode, message: impl Into<String>) -> Diagnostic {
        Diagnostic {
            view: Some(view.to_string()),
            code,
            message: message.into(),
        }
    }
    /// A diagnostic about the whole stage.
    pub fn global(code: DiagnosticCode, message: impl Into<String>) -> Diagnostic {
        Diagnostic {
            view: None,
            code,
            message: message.into(),
        }
    }
}
