//! Replay / manual backends: answers are files in a folder (docs/design.md §2 views contract).
//!
//! ```text
//! views/<name>.render.png       what was (or would be) sent to the LMM
//! views/<name>.gray.png         answer to prompt 1   — optional
//! views/<name>.parting.png      answer to prompt 2   — optional
//! views/<name>.constrained.png  answer to prompt 3   — optional
//! ```
//!
//! A missing answer is [`EditOutcome::NoEvidence`], never an error; a present one must decode,
//! have the requested size and not be all black. [`ReplayImageTo3d`] reads a mesh file (required)
//! and [`ReplayLandmarks`] a `landmarks.json` (`{"left_eye":[x,y],...}`, pixels; missing = none).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde_json::json;

use crate::backends::{finish_edit, params_json};
use crate::error::ClientError;
use crate::types::{
    BackendId, CallInfo, EditOutcome, EditRequest, ImageEditor, ImageInput, ImageTo3d,
    LandmarkDetector, Landmarks, MeshFormat, MeshOutput, PromptKind,
};
use crate::validate::{ImageChecks, validate_mesh};

/// File names tried, in order, when [`ReplayImageTo3d`] is given a folder.
pub const REPLAY_MESH_NAMES: [&str; 5] =
    ["mesh.glb", "mesh.gltf", "mesh.obj", "mesh.ply", "mesh.stl"];
/// File name [`ReplayLandmarks`] reads when given a folder.
pub const REPLAY_LANDMARKS_NAME: &str = "landmarks.json";

/// Reads edited images from a views folder.
#[derive(Debug, Clone)]
pub struct ReplayEditor {
    views_dir: PathBuf,
    checks: ImageChecks,
}

impl ReplayEditor {
    /// Reads from `views_dir`.
    pub fn new(views_dir: impl Into<PathBuf>) -> Self {
        ReplayEditor {
            views_dir: views_dir.into(),
            checks: ImageChecks::default(),
        }
    }

    /// Sets the checks applied to the files found.
    pub fn with_checks(mut self, checks: ImageChecks) -> Self {
        self.checks = checks;
        self
    }

    /// The folder.
    pub fn views_dir(&self) -> &Path {
        &self.views_dir
    }
}

impl ImageEditor for ReplayEditor {
    fn id(&self) -> BackendId {
        BackendId {
            backend: "replay".to_owned(),
            model: "files".to_owned(),
            params: params_json(json!({ "dir": self.views_dir.display().to_string() })),
        }
    }

    fn edit_image(&self, request: &EditRequest<'_>) -> Result<EditOutcome, ClientError> {
        let target = request.target.ok_or(ClientError::ReplayNeedsTarget)?;
        let path = self.views_dir.join(target.kind.file_name(target.view));
        let bytes = match std::fs::read(&path) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                tracing::info!(path = %path.display(), "no evidence: file absent");
                return Ok(EditOutcome::NoEvidence {
                    reason: format!("{} does not exist", path.display()),
                });
            }
            Err(e) => return Err(ClientError::io("reading", path, e)),
        };
        finish_edit(
            bytes,
            request,
            &self.checks,
            &path.display().to_string(),
            CallInfo::new(self.id()),
        )
    }
}

/// One row of [`views_inventory`].
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct ViewEvidence {
    /// View name.
    pub view: String,
    /// Which answer.
    pub kind: PromptKind,
    /// Where it is (or would be).
    pub path: PathBuf,
    /// Whether the file exists.
    pub present: bool,
}

/// Which answers exist in `views_dir` for `views` (for reports and the manual workflow).
pub fn views_inventory(views_dir: &Path, views: &[&str]) -> Vec<ViewEvidence> {
    let mut out = Vec::new();
    for view in views {
        for kind in PromptKind::ALL {
            let path = views_dir.join(kind.file_name(view));
            let present = path.is_file();
            out.push(ViewEvidence {
                view: (*view).to_owned(),
                kind,
                path,
                present,
            });
        }
    }
    out
}

/// Reads a mesh produced elsewhere (a file, or a folder holding one of [`REPLAY_MESH_NAMES`]).
#[derive(Debug, Clone)]
pub struct ReplayImageTo3d {
    path: PathBuf,
}

impl ReplayImageTo3d {
    /// Reads from `path` (file or folder).
    pub fn new(path: impl Into<PathBuf>) -> Self {
        ReplayImageTo3d { path: path.into() }
    }

    fn candidates(&self) -> Vec<PathBuf> {
        if self.path.is_dir() {
            REPLAY_MESH_NAMES
                .iter()
                .map(|n| self.path.join(n))
                .collect()
        } else {
            vec![self.path.clone()]
        }
    }
}

impl ImageTo3d for ReplayImageTo3d {
    fn id(&self) -> BackendId {
        BackendId {
            backend: "replay".to_owned(),
            model: "files".to_owned(),
            params: params_json(json!({ "path": self.path.display().to_string() })),
        }
    }

    fn image_to_3d(&self, _image: ImageInput<'_>) -> Result<MeshOutput, ClientError> {
        let candidates = self.candidates();
        for path in &candidates {
            let bytes = match std::fs::read(path) {
                Ok(b) => b,
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => continue,
                Err(e) => return Err(ClientError::io("reading", path.clone(), e)),
            };
            let ext = path
                .extension()
                .and_then(|e| e.to_str())
                .and_then(MeshFormat::from_extension);
            let format =
                MeshFormat::sniff(&bytes)
                    .or(ext)
                    .ok_or_else(|| ClientError::InvalidMesh {
                        what: path.display().to_string(),
                        format: "unknown".to_owned(),
                        reason: "unrecognised format; name it .glb/.gltf/.obj/.ply/.stl".to_owned(),
                    })?;
            validate_mesh(&bytes, format, &path.display().to_string())?;
            return Ok(MeshOutput {
                bytes,
                format,
                info: CallInfo::new(self.id()),
            });
        }
        Err(ClientError::ReplayMissing {
            what: "mesh".to_owned(),
            looked_for: candidates
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", "),
        })
    }
}

/// Parses `{"name":[x,y],...}` (pixels).
///
/// # Errors
/// [`ClientError::InvalidLandmarks`] for other shapes or non-finite numbers.
pub fn parse_landmarks(bytes: &[u8], what: &str) -> Result<Landmarks, ClientError> {
    let bad = |reason: String| ClientError::InvalidLandmarks {
        what: what.to_owned(),
        reason,
    };
    let raw: BTreeMap<String, Vec<f64>> = serde_json::from_slice(bytes)
        .map_err(|e| bad(format!("expected {{\"left_eye\":[x,y],...}} ({e})")))?;
    let mut points = BTreeMap::new();
    for (name, xy) in raw {
        match xy.as_slice() {
            [x, y] if x.is_finite() && y.is_finite() => {
                points.insert(name, [*x as f32, *y as f32]);
            }
            _ => return Err(bad(format!("{name:?} must be two finite numbers [x, y]"))),
        }
    }
    Ok(Landmarks { points })
}

/// Reads landmarks from a file (or `landmarks.json` in a folder). Missing file = no landmarks.
#[derive(Debug, Clone)]
pub struct ReplayLandmarks {
    path: PathBuf,
}

impl ReplayLandmarks {
    /// Reads from `path` (file or folder).
    pub fn new(path: impl Into<PathBuf>) -> Self {
        ReplayLandmarks { path: path.into() }
    }
}

impl LandmarkDetector for ReplayLandmarks {
    fn id(&self) -> BackendId {
        BackendId {
            backend: "replay".to_owned(),
            model: "files".to_owned(),
            params: params_json(json!({ "path": self.path.display().to_string() })),
        }
    }

    fn detect_landmarks(&self, _image: ImageInput<'_>) -> Result<Landmarks, ClientError> {
        let path = if self.path.is_dir() {
            self.path.join(REPLAY_LANDMARKS_NAME)
        } else {
            self.path.clone()
        };
        match std::fs::read(&path) {
            Ok(b) => parse_landmarks(&b, &path.display().to_string()),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(Landmarks::default()),
            Err(e) => Err(ClientError::io("reading", path, e)),
        }
    }
}
