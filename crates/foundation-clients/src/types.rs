//! The narrow, object-safe backend traits and the values they exchange.
//!
//! - [`ImageTo3d`] — the LRM: portrait image → mesh bytes (+ [`MeshFormat`]).
//! - [`ImageEditor`] — the LMM: render + prompt → edited image (or [`EditOutcome::NoEvidence`]).
//! - [`LandmarkDetector`] — image → named 2D points, for the alignment stage.
//!
//! Nothing here knows about geometry: meshes stay bytes, decoded by `hair-mesh` downstream.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::error::ClientError;

/// Identity of a backend configuration, used for cache keys and `report.json`.
///
/// Never contains an API key.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct BackendId {
    /// Backend family: `tripo`, `gemini`, `openai`, `selfhosted`, `command`, `replay`.
    pub backend: String,
    /// Model id / version (`v2.5-20250123`, `gemini-2.5-flash-image`, program name, ...).
    pub model: String,
    /// Canonical text of every other option that changes the output (JSON), for the cache key.
    pub params: String,
}

/// Mesh file formats an [`ImageTo3d`] backend may return.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
#[non_exhaustive]
pub enum MeshFormat {
    /// Binary glTF 2.0.
    Glb,
    /// JSON glTF 2.0 (self-contained, buffers as data URIs).
    Gltf,
    /// Wavefront OBJ.
    Obj,
    /// Stanford PLY (ASCII or binary).
    Ply,
    /// STL (ASCII or binary).
    Stl,
    /// Autodesk FBX (returned by Tripo with `quad = true`; not readable by `hair-mesh`).
    Fbx,
}

impl MeshFormat {
    /// File extension without the dot.
    pub fn extension(self) -> &'static str {
        match self {
            MeshFormat::Glb => "glb",
            MeshFormat::Gltf => "gltf",
            MeshFormat::Obj => "obj",
            MeshFormat::Ply => "ply",
            MeshFormat::Stl => "stl",
            MeshFormat::Fbx => "fbx",
        }
    }

    /// Format for a file extension (case-insensitive, without the dot).
    pub fn from_extension(ext: &str) -> Option<Self> {
        match ext.to_ascii_lowercase().as_str() {
            "glb" => Some(MeshFormat::Glb),
            "gltf" => Some(MeshFormat::Gltf),
            "obj" => Some(MeshFormat::Obj),
            "ply" => Some(MeshFormat::Ply),
            "stl" => Some(MeshFormat::Stl),
            "fbx" => Some(MeshFormat::Fbx),
            _ => None,
        }
    }

    /// Guesses the format from the first bytes: `glTF` magic → GLB, `ply\n` → PLY,
    /// `Kaydara FBX Binary` → FBX, `solid ` → STL, a JSON object with `"asset"` → glTF,
    /// lines starting with `v `/`f `/`o `/`#` → OBJ.
    pub fn sniff(bytes: &[u8]) -> Option<Self> {
        if bytes.starts_with(b"glTF") {
            return Some(MeshFormat::Glb);
        }
        if bytes.starts_with(b"ply\n") || bytes.starts_with(b"ply\r\n") {
            return Some(MeshFormat::Ply);
        }
        if bytes.starts_with(b"Kaydara FBX Binary") {
            return Some(MeshFormat::Fbx);
        }
        if bytes.starts_with(b"solid ") {
            return Some(MeshFormat::Stl);
        }
        let head = String::from_utf8_lossy(&bytes[..bytes.len().min(4096)]);
        let trimmed = head.trim_start();
        if trimmed.starts_with('{') && trimmed.contains("\"asset\"") {
            return Some(MeshFormat::Gltf);
        }
        let obj_like = trimmed.lines().take(64).any(|l| {
            let l = l.trim_start();
            l.starts_with("v ")
                || l.starts_with("f ")
                || l.starts_with("vn ")
                || l.starts_with("o ")
        });
        if obj_like {
            return Some(MeshFormat::Obj);
        }
        None
    }

    /// Format for a `Content-Type` header value, if it names one.
    pub fn from_content_type(content_type: &str) -> Option<Self> {
        let ct = content_type
            .split(';')
            .next()
            .unwrap_or("")
            .trim()
            .to_ascii_lowercase();
        match ct.as_str() {
            "model/gltf-binary" => Some(MeshFormat::Glb),
            "model/gltf+json" => Some(MeshFormat::Gltf),
            "model/obj" | "text/x-wavefront-obj" => Some(MeshFormat::Obj),
            "model/ply" | "application/ply" => Some(MeshFormat::Ply),
            "model/stl" | "application/sla" => Some(MeshFormat::Stl),
            _ => None,
        }
    }
}

/// Whether a result came from the cache.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CacheStatus {
    /// Served from the cache: no API call was made.
    Hit,
    /// Not in the cache: the backend was called (and the answer stored).
    Miss,
    /// The cache is off for this call ([`CacheMode::Off`](crate::CacheMode::Off)) or not used.
    NotUsed,
}

/// What happened during one backend call; goes into `report.json` (never contains a key).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct CallInfo {
    /// Which backend/model answered.
    pub backend: BackendId,
    /// Cache use.
    pub cache: CacheStatus,
    /// HTTP attempts made over all requests of the call (0 for cache hits and non-HTTP backends).
    pub attempts: u32,
    /// Every wait between retries, in order.
    ///
    /// # Units
    /// milliseconds.
    pub retry_waits_ms: Vec<u64>,
    /// Provider task id, for asynchronous APIs (Tripo).
    pub task_id: Option<String>,
}

impl CallInfo {
    /// A record with no attempts yet.
    pub fn new(backend: BackendId) -> Self {
        CallInfo {
            backend,
            cache: CacheStatus::NotUsed,
            attempts: 0,
            retry_waits_ms: Vec::new(),
            task_id: None,
        }
    }
}

/// An input image for a backend: encoded bytes and their MIME type.
#[derive(Debug, Clone, Copy)]
pub struct ImageInput<'a> {
    /// Encoded image (PNG, JPEG or WebP).
    pub bytes: &'a [u8],
    /// `image/png`, `image/jpeg` or `image/webp`.
    pub mime: &'a str,
}

impl<'a> ImageInput<'a> {
    /// Wraps bytes with a MIME type.
    pub fn new(bytes: &'a [u8], mime: &'a str) -> Self {
        ImageInput { bytes, mime }
    }

    /// Wraps bytes, taking the MIME type from their magic number.
    ///
    /// # Errors
    /// [`ClientError::UnsupportedMime`] when the bytes are not PNG/JPEG/WebP.
    pub fn sniffed(bytes: &'a [u8]) -> Result<Self, ClientError> {
        let mime = sniff_image_mime(bytes).ok_or_else(|| ClientError::UnsupportedMime {
            mime: "unknown (not PNG/JPEG/WebP)".to_owned(),
        })?;
        Ok(ImageInput { bytes, mime })
    }

    /// File extension matching [`Self::mime`] (`png`, `jpg`, `webp`).
    ///
    /// # Errors
    /// [`ClientError::UnsupportedMime`] for any other type.
    pub fn extension(&self) -> Result<&'static str, ClientError> {
        mime_extension(self.mime)
    }
}

/// The MIME type of encoded image bytes, from their magic number (PNG, JPEG, WebP).
pub fn sniff_image_mime(bytes: &[u8]) -> Option<&'static str> {
    if bytes.starts_with(b"\x89PNG\r\n\x1a\n") {
        Some("image/png")
    } else if bytes.starts_with(&[0xFF, 0xD8, 0xFF]) {
        Some("image/jpeg")
    } else if bytes.len() >= 12 && &bytes[..4] == b"RIFF" && &bytes[8..12] == b"WEBP" {
        Some("image/webp")
    } else {
        None
    }
}

/// File extension for an accepted image MIME type.
///
/// # Errors
/// [`ClientError::UnsupportedMime`] for types other than PNG/JPEG/WebP.
pub fn mime_extension(mime: &str) -> Result<&'static str, ClientError> {
    match mime
        .split(';')
        .next()
        .unwrap_or("")
        .trim()
        .to_ascii_lowercase()
        .as_str()
    {
        "image/png" => Ok("png"),
        "image/jpeg" | "image/jpg" => Ok("jpg"),
        "image/webp" => Ok("webp"),
        _ => Err(ClientError::UnsupportedMime {
            mime: mime.to_owned(),
        }),
    }
}

/// A mesh returned by an [`ImageTo3d`] backend.
#[derive(Debug, Clone)]
pub struct MeshOutput {
    /// Encoded mesh file.
    pub bytes: Vec<u8>,
    /// Its format.
    pub format: MeshFormat,
    /// What happened.
    pub info: CallInfo,
}

/// The LRM capability: one portrait image → one mesh file.
///
/// Object-safe: pipelines hold a `Box<dyn ImageTo3d>`.
pub trait ImageTo3d {
    /// Identity of this backend configuration (cache key, report).
    fn id(&self) -> BackendId;

    /// Reconstructs a mesh from `image`. The result is validated (GLB header and chunks, or
    /// text-format sanity) before it is returned.
    ///
    /// # Errors
    /// Any [`ClientError`]; none contains an API key.
    fn image_to_3d(&self, image: ImageInput<'_>) -> Result<MeshOutput, ClientError>;
}

/// The three LMM tasks of the paper (appendix) and the view file each one fills
/// (docs/design.md §2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PromptKind {
    /// Prompt 1: grayscale strand texture → `views/<name>.gray.png`.
    Grayscale,
    /// Prompt 2: red `#FF0000` parting line → `views/<name>.parting.png`.
    Parting,
    /// Prompt 3: blue `#0000FF` mask of bound hair → `views/<name>.constrained.png`.
    Constrained,
}

impl PromptKind {
    /// All kinds, in the paper's order.
    pub const ALL: [PromptKind; 3] = [
        PromptKind::Grayscale,
        PromptKind::Parting,
        PromptKind::Constrained,
    ];

    /// The middle part of the view file name: `gray`, `parting`, `constrained`.
    pub fn file_suffix(self) -> &'static str {
        match self {
            PromptKind::Grayscale => "gray",
            PromptKind::Parting => "parting",
            PromptKind::Constrained => "constrained",
        }
    }

    /// `<view>.<suffix>.png`, the file this kind's answer for `view` lives in.
    pub fn file_name(self, view: &str) -> String {
        format!("{view}.{}.png", self.file_suffix())
    }

    /// Short human title.
    pub fn title(self) -> &'static str {
        match self {
            PromptKind::Grayscale => "grayscale strand texture",
            PromptKind::Parting => "parting line (red #FF0000)",
            PromptKind::Constrained => "bound-hair mask (blue #0000FF)",
        }
    }
}

/// Which view file an edit corresponds to (used by the replay backend and for log lines).
#[derive(Debug, Clone, Copy)]
pub struct ViewTarget<'a> {
    /// View name, e.g. `front` (any user view name works).
    pub view: &'a str,
    /// Which task.
    pub kind: PromptKind,
}

/// What size the edited image must have.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SizeCheck {
    /// Same width and height as the input image (the camera's; docs/design.md §2). Default.
    #[default]
    SameAsInput,
    /// Exactly this size, in pixels.
    Exact {
        /// Width in pixels.
        width: u32,
        /// Height in pixels.
        height: u32,
    },
    /// Any size.
    Any,
}

/// One image-edit request.
#[derive(Debug, Clone, Copy)]
pub struct EditRequest<'a> {
    /// The image to edit (a render).
    pub image: ImageInput<'a>,
    /// The instruction.
    pub prompt: &'a str,
    /// Which view file this is for; required by the replay backend, optional otherwise.
    pub target: Option<ViewTarget<'a>>,
    /// Size the answer must have.
    pub size: SizeCheck,
}

impl<'a> EditRequest<'a> {
    /// A request with no target and [`SizeCheck::SameAsInput`].
    pub fn new(image: ImageInput<'a>, prompt: &'a str) -> Self {
        EditRequest {
            image,
            prompt,
            target: None,
            size: SizeCheck::SameAsInput,
        }
    }

    /// Sets the view target.
    pub fn with_target(mut self, view: &'a str, kind: PromptKind) -> Self {
        self.target = Some(ViewTarget { view, kind });
        self
    }

    /// Sets the size check.
    pub fn with_size(mut self, size: SizeCheck) -> Self {
        self.size = size;
        self
    }
}

/// An edited image.
#[derive(Debug, Clone)]
pub struct EditedImage {
    /// Encoded image (as the provider returned it, usually PNG).
    pub bytes: Vec<u8>,
    /// Its MIME type.
    pub mime: String,
    /// Width in pixels (validated).
    pub width: u32,
    /// Height in pixels (validated).
    pub height: u32,
    /// What happened.
    pub info: CallInfo,
}

/// Result of an edit: an image, or "no evidence" (a replay folder without that file).
#[derive(Debug, Clone)]
pub enum EditOutcome {
    /// The edited image.
    Image(EditedImage),
    /// No image for this view/kind; the pipeline uses no evidence from it. Not an error.
    NoEvidence {
        /// Why (e.g. the path that does not exist).
        reason: String,
    },
}

impl EditOutcome {
    /// The image, if any.
    pub fn into_image(self) -> Option<EditedImage> {
        match self {
            EditOutcome::Image(i) => Some(i),
            EditOutcome::NoEvidence { .. } => None,
        }
    }
}

/// The LMM capability: image + prompt → edited image.
///
/// Object-safe: pipelines hold a `Box<dyn ImageEditor>`.
pub trait ImageEditor {
    /// Identity of this backend configuration (cache key, report).
    fn id(&self) -> BackendId;

    /// Edits `request.image` following `request.prompt`. The answer is validated: it decodes, has
    /// the requested size, and is not all black.
    ///
    /// # Errors
    /// Any [`ClientError`]; none contains an API key.
    fn edit_image(&self, request: &EditRequest<'_>) -> Result<EditOutcome, ClientError>;
}

/// Named 2D points found in an image (e.g. `left_eye`, `right_eye`, `nose_tip`, `chin`).
///
/// Pixel coordinates, origin at the top-left pixel corner, x right, y down (OpenCV).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Landmarks {
    /// Points by name.
    ///
    /// # Units
    /// pixels.
    pub points: BTreeMap<String, [f32; 2]>,
}

impl Landmarks {
    /// True when nothing was found ("no evidence").
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }
}

/// The landmark capability used by the alignment stage (eyes are what IPD alignment needs).
pub trait LandmarkDetector {
    /// Identity of this backend configuration.
    fn id(&self) -> BackendId;

    /// Finds landmarks in `image`. An empty result means "no evidence", not an error.
    ///
    /// # Errors
    /// Any [`ClientError`] (malformed answers, failed programs).
    fn detect_landmarks(&self, image: ImageInput<'_>) -> Result<Landmarks, ClientError>;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sniff_formats() {
        assert_eq!(MeshFormat::sniff(b"glTF\x02\0\0\0"), Some(MeshFormat::Glb));
        assert_eq!(
            MeshFormat::sniff(b"ply\nformat ascii 1.0\n"),
            Some(MeshFormat::Ply)
        );
        assert_eq!(
            MeshFormat::sniff(b"# obj\nv 0 0 0\nf 1 2 3\n"),
            Some(MeshFormat::Obj)
        );
        assert_eq!(
            MeshFormat::sniff(b"{\"asset\":{\"version\":\"2.0\"}}"),
            Some(MeshFormat::Gltf)
        );
        assert_eq!(MeshFormat::sniff(b"<html>"), None);
        assert_eq!(
            MeshFormat::from_content_type("model/gltf-binary; x=y"),
            Some(MeshFormat::Glb)
        );
        for f in [
            MeshFormat::Glb,
            MeshFormat::Obj,
            MeshFormat::Ply,
            MeshFormat::Fbx,
        ] {
            assert_eq!(MeshFormat::from_extension(f.extension()), Some(f));
        }
    }

    #[test]
    fn image_mime_sniffing() {
        assert_eq!(
            sniff_image_mime(b"\x89PNG\r\n\x1a\nxxxx"),
            Some("image/png")
        );
        assert_eq!(
            sniff_image_mime(&[0xFF, 0xD8, 0xFF, 0xE0]),
            Some("image/jpeg")
        );
        assert_eq!(
            sniff_image_mime(b"RIFF\0\0\0\0WEBPVP8 "),
            Some("image/webp")
        );
        assert_eq!(sniff_image_mime(b"GIF89a"), None);
        assert!(mime_extension("image/gif").is_err());
        assert_eq!(mime_extension("image/jpeg").unwrap(), "jpg");
    }

    #[test]
    fn view_file_names_follow_the_contract() {
        assert_eq!(PromptKind::Grayscale.file_name("front"), "front.gray.png");
        assert_eq!(PromptKind::Parting.file_name("left"), "left.parting.png");
        assert_eq!(
            PromptKind::Constrained.file_name("top_l"),
            "top_l.constrained.png"
        );
    }
}
