//! The two foundation models, assembled: the LRM (portrait → head+hair mesh) and the LMM (each
//! view's render → grayscale guidance, parting overlay, constrained overlay), through the
//! backends of `foundation-clients`. Backends are named on the command line as:
//!
//! - LRM: `tripo`, `http:URL` (self-hosted server), `command:PROGRAM ARGS…`, `replay:PATH`
//!   (a mesh file, or a folder holding `mesh.glb`/`mesh.obj`/…);
//! - LMM: `gemini`, `openai`, `command:PROGRAM ARGS…`, `replay:DIR` (answers saved as
//!   `DIR/<view>.<gray|parting|constrained>.png`), or `classical` (no model: the pipeline's
//!   classical cues);
//! - landmark detector (alignment refinement): `gemini`, `command:PROGRAM ARGS…` (writes
//!   `{"left_eye":[x,y],…}`), `replay:PATH` (a landmark JSON file, or `landmarks.json` in a folder).

use std::path::{Path, PathBuf};

use foundation_clients::{
    CommandOptions, DynImageEditor, DynImageTo3d, DynLandmarkDetector, EditOutcome, EditRequest,
    GeminiOptions, ImageInput, LandmarkConfig, LmmConfig, LrmConfig, MeshFormat, PromptKind,
    PromptSet, SelfHostedOptions, SizeCheck,
};
use glam::Vec2;
use hair_align::align::LANDMARK_NAMES;
use hair_align::{LandmarkInput, ViewLandmarks};
use hair_mesh::{TriMesh, Validation};
use hair_render::View;
use image::RgbImage;

use crate::pipeline::PipelineError;

/// Parses an LRM spec (`tripo`, `http:URL`, `command:CMD`, `replay:PATH`).
pub fn parse_lrm(spec: &str) -> Result<LrmConfig, PipelineError> {
    let bad = || {
        PipelineError::input(
            format!("--lrm {spec:?}"),
            "expected tripo, http:URL, command:PROGRAM or replay:PATH",
        )
    };
    if spec == "tripo" {
        return Ok(LrmConfig::Tripo(Default::default()));
    }
    let (kind, rest) = spec.split_once(':').ok_or_else(bad)?;
    if rest.is_empty() {
        return Err(bad());
    }
    Ok(match kind {
        "http" | "https" => {
            let mut o = SelfHostedOptions::default();
            o.url = if rest.starts_with("//") {
                format!("{kind}:{rest}")
            } else {
                rest.to_string()
            };
            LrmConfig::SelfHosted(o)
        }
        "command" => LrmConfig::Command(command_options(rest, "glb")),
        "replay" => LrmConfig::Replay {
            path: PathBuf::from(rest),
        },
        _ => return Err(bad()),
    })
}

/// Parses an LMM spec (`gemini`, `openai`, `command:CMD`, `replay:DIR`); `classical` → `None`.
pub fn parse_lmm(spec: &str) -> Result<Option<LmmConfig>, PipelineError> {
    let bad = || {
        PipelineError::input(
            format!("--lmm {spec:?}"),
            "expected classical, gemini, openai, command:PROGRAM or replay:DIR",
        )
    };
    Ok(Some(match spec {
        "classical" => return Ok(None),
        "gemini" => LmmConfig::Gemini(Default::default()),
        "openai" => LmmConfig::OpenAi(Default::default()),
        _ => {
            let (kind, rest) = spec.split_once(':').ok_or_else(bad)?;
            if rest.is_empty() {
                return Err(bad());
            }
            match kind {
                "command" => LmmConfig::Command(command_options(rest, "png")),
                "replay" => LmmConfig::Replay {
                    dir: PathBuf::from(rest),
                },
                _ => return Err(bad()),
            }
        }
    }))
}

/// Parses a landmark detector spec (`gemini`, `command:CMD`, `replay:PATH`).
pub fn parse_landmarks(spec: &str) -> Result<LandmarkConfig, PipelineError> {
    let bad = || {
        PipelineError::input(
            format!("--detect-landmarks {spec:?}"),
            "expected gemini, command:PROGRAM or replay:PATH",
        )
    };
    if spec == "gemini" {
        return Ok(LandmarkConfig::Gemini(GeminiOptions::landmarks()));
    }
    let (kind, rest) = spec.split_once(':').ok_or_else(bad)?;
    if rest.is_empty() {
        return Err(bad());
    }
    Ok(match kind {
        "command" => LandmarkConfig::Command(command_options(rest, "json")),
        "replay" => LandmarkConfig::Replay {
            path: PathBuf::from(rest),
        },
        _ => return Err(bad()),
    })
}

/// Builds the landmark detector (API keys from the environment variables the backend names).
pub fn build_landmarks(cfg: &LandmarkConfig) -> Result<DynLandmarkDetector, PipelineError> {
    foundation_clients::build_landmarks(cfg, None)
        .map_err(|e| PipelineError::service("landmarks", e))
}

/// What the landmark detector found.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct LandmarkReport {
    /// Backend identity.
    pub backend: String,
    /// The landmarks used, by name, in pixels of the front view.
    pub found: Vec<(String, [f32; 2])>,
    /// Answers not used (unknown names, points outside the image).
    pub ignored: Vec<String>,
}

/// Facial landmarks of the input mesh from a detector, for the alignment: the mesh's front view
/// (the standard `front` view of its own frame, framed on its bounding box, `view_size`² pixels, textured render
/// with a headlight) goes to `detector`; the points it names ([`LANDMARK_NAMES`]) become
/// [`LandmarkInput::Views`], back-projected by hair-align through the view's face ids. No point
/// found → [`LandmarkInput::None`] (the geometric fallback runs).
///
/// # Errors
/// Render failures; a detector error (network, malformed answer) names the backend.
pub fn detect_mesh_landmarks(
    full: &TriMesh,
    detector: &DynLandmarkDetector,
    view_size: u32,
) -> Result<(LandmarkInput, LandmarkReport), PipelineError> {
    let render_err = |e: hair_render::RenderError| PipelineError::Render(e);
    let (lo, hi) = full.bounding_box();
    let vopts = hair_render::ViewOptions::default().with_size(view_size);
    let view = hair_render::standard_views(lo, hi, &vopts)
        .map_err(render_err)?
        .into_iter()
        .find(|v| v.name == "front")
        .expect("the standard views include `front`");
    let g = hair_render::rasterize(full, &view.camera, &hair_render::RasterOptions::default())
        .map_err(render_err)?;
    let img = hair_render::shade_textured(
        full,
        &view.camera,
        &g,
        &hair_render::TextureOptions::default(),
    )
    .map_err(render_err)?;
    let png = hair_render::io::encode_png(&image::DynamicImage::ImageRgb8(img))
        .map_err(|e| PipelineError::Internal(e.to_string()))?;
    let answer = detector
        .detect_landmarks(ImageInput::new(&png, "image/png"))
        .map_err(|e| PipelineError::service("landmarks", e))?;
    let mut report = LandmarkReport {
        backend: format!("{:?}", detector.id()),
        ..LandmarkReport::default()
    };
    let (w, h) = (view.camera.width as f32, view.camera.height as f32);
    let mut points: [Option<Vec2>; 4] = [None; 4];
    for (name, [x, y]) in &answer.points {
        match LANDMARK_NAMES.iter().position(|n| n == name) {
            Some(k) if (0.0..w).contains(x) && (0.0..h).contains(y) => {
                points[k] = Some(Vec2::new(*x, *y));
                report.found.push((name.clone(), [*x, *y]));
            }
            Some(_) => report.ignored.push(format!(
                "{name} at ({x}, {y}) lies outside the {w}x{h} image"
            )),
            None => report
                .ignored
                .push(format!("{name}: not a landmark we use")),
        }
    }
    if points.iter().all(Option::is_none) {
        return Ok((LandmarkInput::None, report));
    }
    Ok((
        LandmarkInput::Views(vec![ViewLandmarks { view, points }]),
        report,
    ))
}

fn command_options(cmd: &str, ext: &str) -> CommandOptions {
    let mut o = CommandOptions::default();
    o.argv = cmd.split_whitespace().map(str::to_string).collect();
    o.output_extension = ext.to_string();
    o
}

/// Builds the LRM backend (API keys from the environment variables the backend names).
pub fn build_lrm(cfg: &LrmConfig) -> Result<DynImageTo3d, PipelineError> {
    foundation_clients::build_lrm(cfg, None).map_err(|e| PipelineError::service("lrm", e))
}

/// Builds the LMM backend (API keys from the environment variables the backend names).
pub fn build_lmm(cfg: &LmmConfig) -> Result<DynImageEditor, PipelineError> {
    foundation_clients::build_lmm(cfg, None).map_err(|e| PipelineError::service("lmm", e))
}

fn mime_of(path: &Path) -> Result<&'static str, PipelineError> {
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("png") => Ok("image/png"),
        Some("jpg" | "jpeg") => Ok("image/jpeg"),
        Some("webp") => Ok("image/webp"),
        _ => Err(PipelineError::input(
            path.display(),
            "the portrait must be a .png, .jpg or .webp image",
        )),
    }
}

/// Runs the LRM on a portrait file and reads the returned mesh (triangle soups are cleaned).
///
/// # Errors
/// Unreadable or non-image portraits (naming the file), backend errors, meshes hair-mesh
/// cannot read (e.g. FBX).
pub fn mesh_from_portrait(portrait: &Path, lrm: &DynImageTo3d) -> Result<TriMesh, PipelineError> {
    let mime = mime_of(portrait)?;
    let bytes = std::fs::read(portrait).map_err(|e| PipelineError::input(portrait.display(), e))?;
    image::load_from_memory(&bytes).map_err(|e| {
        PipelineError::input(portrait.display(), format!("not a readable image: {e}"))
    })?;
    let out = lrm
        .image_to_3d(ImageInput::new(&bytes, mime))
        .map_err(|e| PipelineError::service("lrm", e))?;
    let ext = match out.format {
        MeshFormat::Glb => "glb",
        MeshFormat::Gltf => "gltf",
        MeshFormat::Obj => "obj",
        MeshFormat::Ply => "ply",
        other => {
            return Err(PipelineError::service(
                "lrm",
                format!(
                    "the LRM returned {other:?}, which hairgen cannot read; ask the backend for GLB"
                ),
            ));
        }
    };
    let tmp = tempfile::Builder::new()
        .suffix(&format!(".{ext}"))
        .tempfile()
        .map_err(|e| PipelineError::write(std::env::temp_dir(), e))?;
    std::fs::write(tmp.path(), &out.bytes).map_err(|e| PipelineError::write(tmp.path(), e))?;
    hair_mesh::io::read_mesh(tmp.path(), Validation::Clean)
        .map(|(m, _)| m)
        .map_err(|e| PipelineError::service("lrm", format!("the returned mesh: {e}")))
}

/// What the LMM answered, per view and prompt.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct LmmReport {
    /// Backend identity.
    pub backend: String,
    /// `(view, kind, outcome)`: `image`, `no evidence: …` or `error: …`.
    pub answers: Vec<(String, String, String)>,
}

/// Sends every view's render with each of the three prompts to `editor` and writes the answers
/// into the views folder `dir` as `<view>.<gray|parting|constrained>.png`, at the size the
/// model answered (reading the folder resamples them to the camera's and registers them,
/// [`hair_render::answer`]). An answer whose aspect ratio is not the camera's (within
/// `answers.aspect_tolerance`) is not written. A view or prompt that fails is recorded in the
/// report (no evidence from it), not fatal.
pub fn fill_views_with_lmm(
    dir: &Path,
    views: &[View],
    renders: &[RgbImage],
    editor: &DynImageEditor,
    prompts: &PromptSet,
    answers: &hair_render::AnswerOptions,
) -> Result<LmmReport, PipelineError> {
    let mut report = LmmReport {
        backend: format!("{:?}", editor.id()),
        answers: Vec::new(),
    };
    for (v, r) in views.iter().zip(renders) {
        let png = hair_render::io::encode_png(&image::DynamicImage::ImageRgb8(r.clone()))
            .map_err(|e| PipelineError::Internal(e.to_string()))?;
        for kind in PromptKind::ALL {
            let prompt = match kind {
                PromptKind::Grayscale => &prompts.grayscale,
                PromptKind::Parting => &prompts.parting,
                PromptKind::Constrained => &prompts.constrained,
            };
            // Any size: the paper's prompt asks for "1024×1024 or higher"; the aspect ratio is
            // checked below, the size is the views folder's business.
            let req = EditRequest::new(ImageInput::new(&png, "image/png"), prompt)
                .with_target(&v.name, kind)
                .with_size(SizeCheck::Any);
            let outcome = match editor.edit_image(&req) {
                Ok(EditOutcome::Image(img)) => {
                    let decoded = image::load_from_memory(&img.bytes).map_err(|e| {
                        PipelineError::service(
                            "lmm",
                            format!("view {}: {}: {e}", v.name, kind.title()),
                        )
                    })?;
                    let path = dir.join(kind.file_name(&v.name));
                    let size = (decoded.width(), decoded.height());
                    match hair_render::check_answer_size(v, &path, size, answers.aspect_tolerance) {
                        Ok(_) => {
                            hair_render::io::write_png_rgb8(&path, &decoded.to_rgb8())
                                .map_err(|e| PipelineError::Internal(e.to_string()))?;
                            "image".to_string()
                        }
                        Err(e) => format!("error: {e}"),
                    }
                }
                Ok(EditOutcome::NoEvidence { reason }) => format!("no evidence: {reason}"),
                Err(e) => format!("error: {e}"),
            };
            report
                .answers
                .push((v.name.clone(), kind.file_suffix().to_string(), outcome));
        }
    }
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn specs_parse_and_bad_ones_name_the_flag() {
        assert!(matches!(parse_lrm("tripo"), Ok(LrmConfig::Tripo(_))));
        assert!(matches!(
            parse_lrm("http://127.0.0.1:9/x"),
            Ok(LrmConfig::SelfHosted(o)) if o.url == "http://127.0.0.1:9/x"
        ));
        assert!(matches!(
            parse_lrm("replay:a.glb"),
            Ok(LrmConfig::Replay { .. })
        ));
        assert!(parse_lrm("nope").unwrap_err().to_string().contains("--lrm"));
        assert!(parse_lrm("replay:").is_err());
        assert!(matches!(parse_lmm("classical"), Ok(None)));
        assert!(matches!(
            parse_lmm("replay:v"),
            Ok(Some(LmmConfig::Replay { .. }))
        ));
        assert!(
            matches!(parse_lmm("command:echo x"), Ok(Some(LmmConfig::Command(o))) if o.argv == ["echo", "x"])
        );
        assert!(
            parse_lmm("dalle")
                .unwrap_err()
                .to_string()
                .contains("--lmm")
        );
    }
}
