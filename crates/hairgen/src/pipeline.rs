//! The pipeline: stage calls in order, timings and counts into a [`Report`].
//!
//! One entry point, [`reconstruct`], takes an [`Input`]; all three share one back half:
//!
//! - [`Input::Mesh`]: a head+hair mesh (an LRM's output, any frame) plus an optional
//!   views folder (cameras + LMM guidance, docs/design.md §2) → Ω = full \ bust → G-buffers →
//!   direction field (the folder's `gray.png` where present, else the classical cue) →
//!   semantic partition (the folder's red/blue overlays, else the user's parting hint and the
//!   geometric ponytail/bun detector) → sample graph with barrier cuts → Stages I–III → strands.
//! - [`Input::Cards`]: hair given as textured cards (a MakeHuman proxy): Ω = envelope of
//!   the cards \ bust, guidance = the structure tensor of the cards' textured render.
//! - [`Input::Volume`]: Ω from an earlier [`hair_volume`] (the CLI renders the views an LMM
//!   answers from it first), so stage 1 does not run twice.
//!
//! Each step is a public function ([`hair_volume`], [`render_views`], [`direction_field`],
//! [`semantic_partition`], [`orientation_field`], [`trace_strands`]) so a library user can run
//! one stage or all. Nothing algorithmic lives here: every step calls a stage crate.

use std::time::Instant;

use glam::Vec3;
use hair_align::HairVolume;
use hair_diffuse::{EdgeFilter, VertexData, build_graph, diffuse, sample_nodes};
use hair_field::{ImageF32, ViewEvidence, aggregate_views};
use hair_groom::Groom;
use hair_mesh::{MeshQuery, TriMesh, Validation};
use hair_render::{GBuffer, NO_FACE, RasterOptions, View, ViewImageKind, ViewsDir, rasterize};
use hair_semantics::{BarrierSet, ConstrainedFallback, Region, SemanticsInput, SurfacePartition};
use hair_trace::{OrientationField, SampleKind, Scalp, SdfDomain};
use image::RgbImage;
use rayon::prelude::*;

use crate::bust::BustTemplate;
use crate::config::{AlignMode, Config, Guidance, OutputOptions, RootUv, StrandColor};

pub use crate::error::{ErrorKind, PipelineError};

/// What the semantic stage found, for the report.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct SemanticsReport {
    /// Vertices per region kind: scalp, loose, gathering, constrained.
    pub vertices: [usize; 4],
    /// Constrained structures (ponytails, buns).
    pub groups: u32,
    /// Parting curves after merging.
    pub partings: usize,
    /// Barrier triangles.
    pub barrier_triangles: usize,
    /// Views whose parting / constrained overlays were given.
    pub overlay_views: [usize; 2],
    /// Geometric detections `(confidence)`, when the detector ran.
    pub detections: Vec<f32>,
    /// The stage's diagnostics, one line each.
    pub diagnostics: Vec<String>,
}

/// Timings, counts and parameters of one run (`report.json`).
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct Report {
    /// hairgen version.
    pub version: String,
    /// The configuration used (every parameter).
    pub config: Option<Config>,
    /// Input files and their SHA-256 (filled by the caller, e.g. the CLI).
    pub inputs: Vec<(String, String)>,
    /// Seconds per stage, in order.
    pub stage_seconds: Vec<(String, f64)>,
    /// The alignment of the input mesh to the bust.
    pub alignment: Option<AlignSummary>,
    /// Hair volume (cubic metres).
    pub hair_volume_m3: f64,
    /// Faces of Ω.
    pub hair_faces: usize,
    /// Ω vertices on the scalp.
    pub scalp_vertices: usize,
    /// Where the direction evidence came from, per view (`gray.png`, `classical`, `texture`,
    /// `none`).
    pub guidance: Vec<(String, String)>,
    /// Views used and their lifting statistics.
    pub views: Vec<hair_field::ViewStats>,
    /// Ω vertices with direction evidence.
    pub observed_vertices: usize,
    /// Semantic partition summary.
    pub semantics: SemanticsReport,
    /// Poisson radius of the graph nodes (metres).
    pub sample_radius: f32,
    /// Surface nodes.
    pub surface_nodes: usize,
    /// Volume nodes.
    pub volume_nodes: usize,
    /// Graph statistics (edges cut by barriers / outside Ω).
    pub graph: hair_diffuse::GraphStats,
    /// Stage I / III solver reports.
    pub solves: Vec<hair_diffuse::SolveReport>,
    /// Stage II counts.
    pub orientation: hair_diffuse::OrientReport,
    /// Tracing report.
    pub trace: Option<hair_trace::TraceReport>,
    /// The written groom: point budget, widths, root UVs, colours ([`written_groom`]).
    pub groom: Option<GroomReport>,
    /// Per groom file written: its name, bytes and write seconds (filled by
    /// [`crate::output`]; the seconds vary from run to run, the files do not).
    pub files: Vec<FileReport>,
    /// Per answer of the views folder: its size, whether it was resampled to the camera's,
    /// its registration to the render (shift, scale, silhouette IoU before/after, outcome).
    pub answers: Vec<hair_render::AnswerReport>,
    /// What the landmark detector found, when one ran (`run --detect-landmarks`).
    pub landmark_detector: Option<crate::models::LandmarkReport>,
    /// The curl layer: what was estimated and done (`None`: `curl.enabled = false`).
    pub curl: Option<CurlReport>,
    /// Warnings.
    pub warnings: Vec<String>,
}

/// What [`written_groom`] did to the traced strands, for the report.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct GroomReport {
    /// Strands written.
    pub strands: usize,
    /// Points as traced.
    pub traced_points: usize,
    /// Points written.
    pub written_points: usize,
    /// The point budget applied.
    pub budget: Option<hair_groom::PointBudget>,
    /// Strands the cap stopped above the tolerance.
    pub strands_at_cap: usize,
    /// Largest distance of a traced point from its written strand (metres; 0 with a fixed
    /// count, which does not measure it).
    pub max_deviation_m: f32,
    /// Root → tip widths (metres).
    pub widths_m: [f32; 2],
    /// How the root UVs were made (`spherical about [x, y, z]`, `none`).
    pub root_uv: String,
    /// Where the colours came from (`input vertex colours`, `input texture`, `none: …`).
    pub color: String,
    /// Median distance from a colour station to the input hair surface it was sampled on
    /// (metres; 0 without colours).
    pub color_distance_median_m: f32,
}

/// One groom file of the output folder.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct FileReport {
    /// File name (`strands.abc`).
    pub name: String,
    /// Size in bytes.
    pub bytes: u64,
    /// Seconds to write it (files are written in parallel, one task per file).
    pub write_seconds: f64,
}

/// Receives stage start/end events (the CLI draws progress spinners from them).
pub trait Progress: Sync {
    /// A stage starts.
    fn begin(&self, _stage: &str) {}
    /// A stage ended after `seconds`.
    fn end(&self, _stage: &str, _seconds: f64) {}
}

/// A [`Progress`] that ignores everything.
#[derive(Clone, Copy, Debug, Default)]
pub struct Silent;
impl Progress for Silent {}

impl Report {
    fn time<T>(&mut self, p: &dyn Progress, name: &str, f: impl FnOnce() -> T) -> T {
        p.begin(name);
        let t = Instant::now();
        let out = f();
        let s = t.elapsed().as_secs_f64();
        p.end(name, s);
        self.stage_seconds.push((name.to_string(), s));
        out
    }

    /// An empty report that records this version and `cfg`.
    pub fn for_config(cfg: &Config) -> Report {
        Report {
            version: env!("CARGO_PKG_VERSION").to_string(),
            config: Some(cfg.clone()),
            ..Report::default()
        }
    }

    /// Total seconds over all stages.
    pub fn total_seconds(&self) -> f64 {
        self.stage_seconds.iter().map(|(_, s)| s).sum()
    }
}

/// What a reconstruction produces besides files.
#[derive(Clone, Debug)]
pub struct Reconstruction {
    /// The strands.
    pub groom: Groom,
    /// The hair volume's surface.
    pub hair_mesh: TriMesh,
    /// Views used (cameras).
    pub views: Vec<View>,
    /// Shaded grey renders of Ω ∪ bust per view (what an LMM would see).
    pub renders: Vec<RgbImage>,
    /// The head the strands grow on (the bust template, in the bust frame): the previews draw
    /// it under the strands.
    pub head: TriMesh,
    /// The diffused orientation field the strands were traced through (graph nodes).
    pub samples: OrientationSamples,
    /// Timings and counts.
    pub report: Report,
}

/// One rendered view of the scene Ω ∪ bust.
#[derive(Clone, Debug)]
pub struct SceneView {
    /// The view.
    pub view: View,
    /// G-buffer of Ω ∪ bust: face ids `< Ω.face_count()` are hair, larger ones the bust.
    pub gbuffer: GBuffer,
    /// Untextured grey render (the LMM's input): of the aligned input, or of Ω ∪ bust for
    /// hair cards ([`Shown`]).
    pub render: RgbImage,
    /// The aligned input's colours rendered unlit where it is visible and covers Ω
    /// ([`Shown::Mesh`] with colours or a texture; `None` otherwise): the texture cue.
    pub texture: Option<RgbImage>,
    /// Per pixel: the shown mesh is visible there (`[width · height]`; `None` for
    /// [`Shown::Scene`]).
    pub shown_mask: Option<Vec<bool>>,
}

impl SceneView {
    /// `true` on pixels where Ω is the visible surface. Shape `[width · height]`.
    pub fn hair_mask(&self, hair_faces: usize) -> Vec<bool> {
        self.gbuffer
            .face_id
            .iter()
            .map(|&f| f != NO_FACE && (f as usize) < hair_faces)
            .collect()
    }
}

/// Concatenates meshes (vertex indices offset), as one scene for rendering.
fn concat(a: &TriMesh, b: &TriMesh) -> Result<TriMesh, PipelineError> {
    let off = a.vertex_count() as u32;
    let mut p = a.positions().to_vec();
    p.extend_from_slice(b.positions());
    let mut t = a.triangles().to_vec();
    t.extend(b.triangles().iter().map(|f| f.map(|i| i + off)));
    TriMesh::new(p, t, Validation::Clean)
        .map(|(m, _)| m)
        .map_err(|e| PipelineError::Internal(format!("scene assembly: {e}")))
}

/// What the alignment stage did, for the report.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct AlignSummary {
    /// `auto` (region + similarity alignment) or `off` (already in the bust frame).
    pub mode: String,
    /// Which landmarks refined the alignment (`points`, `views`, `geometric`, `none`).
    pub landmark_source: String,
    /// Scale applied to the input.
    pub scale: f64,
    /// Rotation applied to the input (unit quaternion `[x, y, z, w]`).
    pub rotation: glam::DQuat,
    /// Translation applied (metres).
    pub translation_m: [f64; 3],
    /// RMS of the face/neck ICP residuals (metres).
    pub rms_m: f64,
    /// Share of the input's vertices labelled hair.
    pub hair_share: f64,
    /// Faces re-oriented by the soup repair.
    pub flipped_faces: usize,
    /// The input's own frame as found (up, facing, units, extent, crop; `None` with
    /// [`hair_align::FrameSearch::Upright`] or alignment off).
    pub frame: Option<hair_align::CanonicalFrame>,
    /// What the scalp prior kept as hair and excluded (beard, torso/shirt, unconnected).
    pub hair_prior: Option<hair_align::ScalpPriorReport>,
    /// What the clean-up of Ω removed (non-hair slivers, pieces off the scalp).
    pub omega_cleanup: Option<hair_align::OmegaCleanup>,
    /// The stage's warnings.
    pub warnings: Vec<String>,
}

/// What step 1 produced: Ω, the report's summary and the input in the bust frame.
#[derive(Clone, Debug)]
pub struct VolumeStage {
    /// Ω in the bust frame.
    pub volume: HairVolume,
    /// For `report.json`.
    pub summary: AlignSummary,
    /// The input mesh moved into the bust frame (welded, re-oriented, with its colours or
    /// texture): the views show it, as the paper's views show the image-to-3D mesh.
    pub input: TriMesh,
    /// Per vertex of the input as given: hair (`None` with alignment off).
    pub input_hair: Option<Vec<bool>>,
    /// Per vertex of [`VolumeStage::input`]: hair (`None` with alignment off).
    pub input_hair_vertices: Option<Vec<bool>>,
}

/// Step 1: Ω = the input mesh brought into the bust frame, minus the bust (hair-align), with
/// scalp labels. With [`AlignMode::Auto`] the input's frame and head are found
/// (`cfg.frame`: any frame and extent by default), the hair region comes from the mesh's
/// colours and the scalp prior, and the mesh is aligned to the bust by a similarity (landmarks
/// from `cfg.mesh_landmarks` when given); with [`AlignMode::Off`] the mesh is taken as already
/// in the bust frame.
pub fn hair_volume(
    full: &TriMesh,
    bust: &BustTemplate,
    cfg: &Config,
) -> Result<VolumeStage, PipelineError> {
    hair_volume_with_landmarks(full, bust, cfg, config_landmarks(cfg))
}

/// The landmark evidence of `cfg`: its `mesh_landmarks`, else none (geometric fallback).
pub fn config_landmarks(cfg: &Config) -> hair_align::LandmarkInput {
    match cfg.mesh_landmarks {
        Some(l) => hair_align::LandmarkInput::Points(l),
        None => hair_align::LandmarkInput::None,
    }
}

/// [`hair_volume`] with the landmark evidence given explicitly (e.g. 2D landmarks a detector
/// found in a view of the input, [`crate::models::detect_mesh_landmarks`]) instead of
/// `cfg.mesh_landmarks`. Ignored with [`AlignMode::Off`].
pub fn hair_volume_with_landmarks(
    full: &TriMesh,
    bust: &BustTemplate,
    cfg: &Config,
    landmarks: hair_align::LandmarkInput,
) -> Result<VolumeStage, PipelineError> {
    match cfg.align_mode {
        AlignMode::Off => {
            let v = hair_align::subtract_bust(full, &bust.mesh, &bust.scalp_patch, &cfg.subtract)
                .map_err(PipelineError::from)?;
            Ok(VolumeStage {
                volume: v,
                summary: AlignSummary {
                    mode: "off".into(),
                    scale: 1.0,
                    ..AlignSummary::default()
                },
                input: full.clone(),
                input_hair: None,
                input_hair_vertices: None,
            })
        }
        AlignMode::Auto => {
            let opts = hair_align::FromFullOptions::default()
                .with_frame(cfg.frame)
                .with_canonical(cfg.canonical.clone())
                .with_region(cfg.region.clone())
                .with_scalp_prior(cfg.scalp_prior.clone())
                .with_align(cfg.align.clone())
                .with_subtract(cfg.subtract.clone());
            let f = hair_align::hair_volume_from_full(full, &bust.align_ref(), landmarks, &opts)
                .map_err(PipelineError::from)?;
            let sim = &f.alignment.similarity;
            let summary = AlignSummary {
                mode: "auto".into(),
                landmark_source: f.alignment.landmark_source.name().to_string(),
                scale: sim.scale,
                rotation: sim.rotation,
                translation_m: sim.translation.to_array(),
                rms_m: f.alignment.rms_m,
                hair_share: f.region.share,
                flipped_faces: f.flipped_faces,
                frame: f.frame,
                hair_prior: Some(f.prior),
                omega_cleanup: Some(f.cleanup),
                warnings: f.alignment.report.warnings.clone(),
            };
            Ok(VolumeStage {
                volume: f.volume,
                summary,
                input: f.aligned,
                input_hair: Some(f.region.hair),
                input_hair_vertices: Some(f.region.welded_hair),
            })
        }
    }
}

/// The six standard views framing Ω (docs/design.md §3), at `cfg.view_size`.
pub fn standard_views_for(omega: &TriMesh, cfg: &Config) -> Result<Vec<View>, PipelineError> {
    let (lo, hi) = omega.bounding_box();
    let vopts = hair_render::ViewOptions::default().with_size(cfg.view_size);
    hair_render::standard_views(lo, hi, &vopts).map_err(PipelineError::from)
}

/// What the grey renders of [`render_views`] show.
#[derive(Clone, Copy, Debug)]
pub enum Shown<'a> {
    /// Ω ∪ bust (hair given as cards has no input surface of its own).
    Scene,
    /// This mesh in the bust frame: the aligned input ([`VolumeStage::input`]), with its own
    /// relief, face and body, as the paper sends the image-to-3D mesh to the LMM.
    Mesh(&'a TriMesh),
}

/// Step 2: G-buffers of Ω ∪ bust (pixels to Ω's faces, for lifting) and untextured grey
/// renders of `shown` (what the LMM sees) for every view.
pub fn render_views(
    omega: &TriMesh,
    bust: &TriMesh,
    shown: Shown<'_>,
    views: &[View],
) -> Result<Vec<SceneView>, PipelineError> {
    let scene = concat(omega, bust)?;
    let raster = RasterOptions::default();
    let shade = hair_render::ShadeOptions::default();
    views
        .iter()
        .map(|v| {
            let g = rasterize(&scene, &v.camera, &raster).map_err(PipelineError::from)?;
            let (render, texture, shown_mask) = match shown {
                Shown::Scene => (
                    hair_render::shade_grey(&scene, &v.camera, &g, &shade)
                        .map_err(PipelineError::from)?,
                    None,
                    None,
                ),
                Shown::Mesh(m) => {
                    let gm = rasterize(m, &v.camera, &raster).map_err(PipelineError::from)?;
                    let grey = hair_render::shade_grey(m, &v.camera, &gm, &shade)
                        .map_err(PipelineError::from)?;
                    let coloured =
                        m.colors().is_some() || (m.uvs().is_some() && m.texture().is_some());
                    let texture = coloured
                        .then(|| {
                            hair_render::shade_textured(
                                m,
                                &v.camera,
                                &gm,
                                &hair_render::TextureOptions::default(),
                            )
                        })
                        .transpose()
                        .map_err(PipelineError::from)?;
                    let mask = gm.face_id.iter().map(|f| *f != NO_FACE).collect();
                    (grey, texture, Some(mask))
                }
            };
            Ok(SceneView {
                view: v.clone(),
                gbuffer: g,
                render,
                texture,
                shown_mask,
            })
        })
        .collect()
}

/// Per-view guidance images handed to [`direction_field`] and [`semantic_partition`].
#[derive(Clone, Debug, Default)]
pub struct ViewGuidance {
    /// Grayscale strand guidance (`gray.png`), if the LMM / the user gave one.
    pub gray: Option<ImageF32>,
    /// `parting.png`.
    pub parting: Option<RgbImage>,
    /// `constrained.png`.
    pub constrained: Option<RgbImage>,
}

/// The guidance of a views folder, on the cameras' pixels, and what reading it did.
#[derive(Clone, Debug, Default)]
pub struct GuidanceRead {
    /// Per view, in the folder's order.
    pub guidance: Vec<ViewGuidance>,
    /// Per answer file found: size, resampling, registration.
    pub answers: Vec<hair_render::AnswerReport>,
}

/// Reads the guidance of every view from a views folder (missing files = no evidence): each
/// answer is resampled to its camera's size and registered to the render `scene[i]` (its hair
/// are the faces `< hair_faces`), per `opts` ([`hair_render::answer`]). A refused answer (blank,
/// or it cannot be registered) gives no evidence; its report says why.
///
/// # Errors
/// An unreadable file, an answer of another aspect ratio (naming the view and the file), a
/// `scene` that is not one render per view of `dir`.
pub fn read_guidance(
    dir: &ViewsDir,
    scene: &[SceneView],
    hair_faces: usize,
    opts: &hair_render::AnswerOptions,
) -> Result<GuidanceRead, PipelineError> {
    if scene.len() != dir.views().len() {
        return Err(PipelineError::Internal(format!(
            "read_guidance: {} renders for {} views",
            scene.len(),
            dir.views().len()
        )));
    }
    // Views in parallel (registration searches dominate); results and the first error in the
    // folder's order, whatever the thread count.
    let per_view: Vec<Result<(ViewGuidance, Vec<hair_render::AnswerReport>), PipelineError>> =
        scene
            .par_iter()
            .enumerate()
            .map(|(i, s)| {
                let mut target =
                    hair_render::RenderSilhouettes::from_gbuffer(&s.gbuffer, hair_faces);
                if let Some(shown) = &s.shown_mask {
                    // The render shows the aligned input: its silhouette, not Ω ∪ bust's, is
                    // what an answer painted over the render carries.
                    target.scene = shown.clone();
                }
                let mut reports = Vec::new();
                let mut read = |k| -> Result<Option<image::DynamicImage>, PipelineError> {
                    match dir
                        .read_registered(i, k, &target, opts)
                        .map_err(PipelineError::from)?
                    {
                        Some((img, report)) => {
                            reports.push(report);
                            Ok(img)
                        }
                        None => Ok(None),
                    }
                };
                let g = ViewGuidance {
                    gray: read(ViewImageKind::Gray)?.map(|g| ImageF32::from_dynamic(&g)),
                    parting: read(ViewImageKind::Parting)?.map(|g| g.to_rgb8()),
                    constrained: read(ViewImageKind::Constrained)?.map(|g| g.to_rgb8()),
                };
                Ok((g, reports))
            })
            .collect();
    let mut out = GuidanceRead::default();
    for r in per_view {
        let (g, reports) = r?;
        out.guidance.push(g);
        out.answers.extend(reports);
    }
    Ok(out)
}

/// The per-vertex direction field with its lifting statistics and, per view, the cue used.
#[derive(Clone, Debug)]
pub struct DirectionField {
    /// Per-vertex tensors, directions, confidences.
    pub field: hair_field::VertexField,
    /// Lifting statistics.
    pub diagnostics: hair_field::LiftDiagnostics,
    /// `(view, cue)`: `gray.png`, `classical`, `texture`, `curvature` or `none`.
    pub cues: Vec<(String, String)>,
    /// Per view, the guidance image the cue was computed from (`None`: no image, e.g. the
    /// curvature cue): what the curl estimate reads.
    pub sources: Vec<Option<ImageF32>>,
}

/// Step 3: the per-vertex direction field of Ω from the views' guidance, per `cfg.guidance`
/// ([`Guidance`]): the LMM's `gray.png`, the classical DoG of the grey render, or the surface
/// curvature. Returns the field and, per view, which cue was used.
pub fn direction_field(
    omega: &TriMesh,
    scene: &[SceneView],
    guidance: &[ViewGuidance],
    cfg: &Config,
) -> Result<DirectionField, PipelineError> {
    if cfg.guidance == Guidance::Curvature {
        let f = hair_field::curvature_field(omega);
        let d = hair_field::LiftDiagnostics {
            observed_vertices: f.observed_count(),
            ..Default::default()
        };
        let used = scene
            .iter()
            .map(|s| (s.view.name.clone(), "curvature".to_string()))
            .collect();
        return Ok(DirectionField {
            field: f,
            diagnostics: d,
            cues: used,
            sources: vec![None; scene.len()],
        });
    }
    let nf = omega.face_count();
    let per_view: Vec<Option<hair_field::ViewCue>> = scene
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let images = hair_field::CueImages {
                gray: guidance.get(i).and_then(|g| g.gray.as_ref()),
                render: &s.render,
                texture: s.texture.as_ref(),
                shown: s.shown_mask.as_deref(),
            };
            hair_field::view_orientation(
                cfg.guidance,
                &images,
                &s.hair_mask(nf),
                &cfg.classical,
                &cfg.orientation,
            )
        })
        .collect::<Result<_, _>>()?;
    let evidence: Vec<ViewEvidence> = scene
        .iter()
        .zip(&per_view)
        .filter_map(|(s, c)| {
            c.as_ref().map(|c| ViewEvidence {
                name: &s.view.name,
                camera: &s.view.camera,
                gbuffer: &s.gbuffer,
                orientation: &c.orientation,
            })
        })
        .collect();
    let (field, diag) =
        aggregate_views(omega, &evidence, &cfg.lift).map_err(PipelineError::from)?;
    drop(evidence);
    let mut used = Vec::with_capacity(scene.len());
    let mut sources = Vec::with_capacity(scene.len());
    for (s, c) in scene.iter().zip(per_view) {
        let cue = c.as_ref().map_or("none", |c| c.cue);
        used.push((s.view.name.clone(), cue.to_string()));
        sources.push(c.map(|c| c.source));
    }
    Ok(DirectionField {
        field,
        diagnostics: diag,
        cues: used,
        sources,
    })
}

/// Step 4: the semantic partition of Ω (hair-semantics): overlays where given, else the
/// configured parting hint and (if enabled) the geometric ponytail/bun detector.
///
/// `detector_mesh`: run the geometric detector on this mesh instead of Ω (the hair cards an
/// envelope Ω was built from).
pub fn semantic_partition(
    vol: &HairVolume,
    bust: &BustTemplate,
    scene: &[SceneView],
    guidance: &[ViewGuidance],
    detector_mesh: Option<&TriMesh>,
    cfg: &Config,
) -> Result<SurfacePartition, PipelineError> {
    let mut views = Vec::new();
    let mut any_constrained = false;
    for (i, s) in scene.iter().enumerate() {
        let Some(g) = guidance.get(i) else { continue };
        if g.parting.is_none() && g.constrained.is_none() {
            continue;
        }
        any_constrained |= g.constrained.is_some();
        // The scene's G-buffer: face ids ≥ Ω's face count are the bust, which hair-semantics
        // treats as occluders.
        views.push(hair_semantics::ViewInput {
            view: &s.view,
            gbuffer: Some(&s.gbuffer),
            parting: g.parting.as_ref(),
            constrained: g.constrained.as_ref(),
        });
    }
    let fallback = if !any_constrained && cfg.detect_constrained {
        ConstrainedFallback::Detect
    } else {
        ConstrainedFallback::Off
    };
    let input = SemanticsInput {
        views,
        parting_hint: cfg.parting_hint.clone(),
        scalp_mesh: Some(&bust.scalp_patch),
        head: Some(&bust.mesh),
        constrained_fallback: fallback,
        detector_mesh,
    };
    hair_semantics::partition(&vol.mesh, &vol.scalp, &input, &cfg.semantics)
        .map_err(PipelineError::from)
}

/// Graph edge filter: cut edges that cross a parting barrier or whose midpoint leaves Ω.
struct Filter<'a> {
    sdf: &'a hair_mesh::volume::SdfGrid,
    barriers: &'a BarrierSet,
}

impl EdgeFilter for Filter<'_> {
    fn crosses_barrier(&self, p: Vec3, q: Vec3) -> bool {
        self.barriers.crosses(p, q)
    }
    fn inside_volume(&self, p: Vec3) -> bool {
        self.sdf.sample(p) < 0.5 * self.sdf.grid().voxel
    }
}

/// The diffused orientation field on the sample graph (step 5's output).
#[derive(Clone, Debug)]
pub struct OrientationSamples {
    /// Node positions (metres).
    pub positions: Vec<Vec3>,
    /// Unit orientations.
    pub orientations: Vec<Vec3>,
    /// Node kinds for tracing.
    pub kinds: Vec<SampleKind>,
}

/// The diffusion's label of a hair-semantics region (the same four classes).
fn node_region(r: Region) -> hair_diffuse::Region {
    match r {
        Region::Loose => hair_diffuse::Region::Loose,
        Region::Scalp => hair_diffuse::Region::Scalp,
        Region::Gathering { group } => hair_diffuse::Region::Gathering { group },
        Region::Constrained { group } => hair_diffuse::Region::Constrained { group },
    }
}

/// Step 5: sample graph + Stages I–III (hair-diffuse) from the surface field and partition.
pub fn orientation_field(
    vol: &HairVolume,
    field: &hair_field::VertexField,
    part: &SurfacePartition,
    cfg: &Config,
    report: &mut Report,
    p: &dyn Progress,
) -> Result<OrientationSamples, PipelineError> {
    let regions: Vec<hair_diffuse::Region> = part.regions.iter().map(|&r| node_region(r)).collect();
    let nodes = report
        .time(p, "samples", || {
            sample_nodes(
                &vol.mesh,
                &vol.sdf,
                VertexData {
                    tensors: &field.tensors,
                    confidence: &field.confidence,
                    parting: &part.parting_vertices,
                    regions: &regions,
                },
                &cfg.nodes.clone().with_seed(cfg.seed),
            )
        })
        .map_err(PipelineError::from)?;
    report.sample_radius = nodes.radius;
    report.surface_nodes = nodes.surface.len();
    report.volume_nodes = nodes.volume.len();
    let filter = Filter {
        sdf: &vol.sdf,
        barriers: &part.barriers,
    };
    let graph = report
        .time(p, "graph", || {
            build_graph(&nodes.surface, &nodes.volume, &cfg.graph, &filter)
        })
        .map_err(PipelineError::from)?;
    report.graph = graph.stats().clone();
    let d = report
        .time(p, "diffuse", || {
            diffuse(&graph, &nodes.inputs, &cfg.diffusion)
        })
        .map_err(PipelineError::from)?;
    report.solves = vec![d.stage1.solve.clone(), d.stage3.solve.clone()];
    report.orientation = d.stage2.report.clone();
    let mut out = OrientationSamples {
        positions: Vec::new(),
        orientations: Vec::new(),
        kinds: Vec::new(),
    };
    for (i, o) in d.stage3.orientations.iter().enumerate() {
        if *o == Vec3::ZERO {
            continue;
        }
        out.positions.push(graph.positions()[i]);
        out.orientations.push(*o);
        out.kinds.push(if !graph.is_surface(i) {
            SampleKind::Volume
        } else if nodes.inputs.regions[i] == hair_diffuse::Region::Scalp {
            SampleKind::Scalp
        } else {
            SampleKind::Surface
        });
    }
    Ok(out)
}

/// Step 6: strands traced from the bust's scalp through the field (hair-trace). The bust is
/// eroded by `cfg.bust_erosion_voxels` grid voxels for the "entered the bust" stop, so roots
/// that start on the scalp surface are not stopped at once.
pub fn trace_strands(
    vol: &HairVolume,
    bust: &BustTemplate,
    samples: OrientationSamples,
    cfg: &Config,
) -> Result<hair_trace::Traced, PipelineError> {
    let of = OrientationField::new(samples.positions, samples.orientations, samples.kinds)
        .map_err(PipelineError::from)?;
    let scalp = Scalp::from_mesh(&bust.scalp_patch).map_err(PipelineError::from)?;
    let erosion = cfg.bust_erosion_voxels * vol.bust_sdf.grid().voxel;
    let domain = SdfDomain {
        hair: |p: Vec3| vol.sdf.sample(p),
        bust: |p: Vec3| vol.bust_sdf.sample(p) < -erosion,
    };
    let topts = cfg.trace.clone().with_seed(cfg.seed);
    hair_trace::trace(&of, &domain, &scalp, &topts).map_err(PipelineError::from)
}

/// What the curl estimate found and the layer did (`report.json` `curl`).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct CurlReport {
    /// Tiles with enough hair pixels, over all views.
    pub tiles: usize,
    /// Of those, tiles with a periodic pattern and a curl (`k ≥ min_slope`).
    pub curled_tiles: usize,
    /// Share of Ω's vertices whose estimated radius reaches `curl.layer.min_amplitude_m`.
    pub curled_vertex_share: f32,
    /// Median period over those vertices (metres; 0 when none).
    pub median_period_m: f32,
    /// Median radius over those vertices (metres; 0 when none).
    pub median_amplitude_m: f32,
    /// Share of those vertices estimated right-handed.
    pub right_handed_share: f32,
    /// What the layer did (`None`: not run, nothing could curl).
    pub layer: Option<hair_groom::modifiers::CurlLayerReport>,
}

/// The curl estimate: the field over Ω and its summary.
#[derive(Clone, Debug)]
pub struct CurlEstimate {
    /// Period, radius and handedness at any point near Ω.
    pub field: hair_field::CurlField,
    /// For the report.
    pub report: CurlReport,
}

/// Step 3b (beyond the paper): the curl of the hair from each view's guidance image (the one
/// the direction field read: `sources`, per view), smoothed over Ω ([`hair_field::curl`]).
pub fn curl_estimate(
    omega: &TriMesh,
    scene: &[SceneView],
    sources: &[Option<ImageF32>],
    cfg: &Config,
) -> Result<CurlEstimate, PipelineError> {
    let nf = omega.face_count();
    let per_view: Vec<Vec<hair_field::CurlSample>> = scene
        .par_iter()
        .zip(sources)
        .map(|(s, g)| match g {
            Some(g) => hair_field::view_curl_samples(
                &hair_field::CurlView {
                    name: &s.view.name,
                    camera: &s.view.camera,
                    gbuffer: &s.gbuffer,
                    guidance: g,
                    hair_faces: nf,
                },
                &cfg.curl.estimate,
            )
            .map_err(PipelineError::Curl),
            None => Ok(Vec::new()),
        })
        .collect::<Result<_, _>>()?;
    let samples: Vec<hair_field::CurlSample> = per_view.into_iter().flatten().collect();
    let (lo, hi) = omega.bounding_box();
    let field = hair_field::CurlField::from_samples(&samples, lo, hi, &cfg.curl.estimate)
        .map_err(PipelineError::Curl)?;
    let at: Vec<hair_field::CurlParams> =
        omega.positions().par_iter().map(|&v| field.at(v)).collect();
    let min_a = cfg.curl.layer.min_amplitude_m.max(1e-9);
    let curled: Vec<&hair_field::CurlParams> = at
        .iter()
        .filter(|c| c.period_m > 0.0 && c.amplitude_m >= min_a)
        .collect();
    let median = |mut v: Vec<f32>| {
        v.sort_by(f32::total_cmp);
        v.get(v.len() / 2).copied().unwrap_or(0.0)
    };
    let report = CurlReport {
        tiles: samples.len(),
        curled_tiles: samples.iter().filter(|s| s.period_m > 0.0).count(),
        curled_vertex_share: curled.len() as f32 / at.len().max(1) as f32,
        median_period_m: median(curled.iter().map(|c| c.period_m).collect()),
        median_amplitude_m: median(curled.iter().map(|c| c.amplitude_m).collect()),
        right_handed_share: curled.iter().filter(|c| c.handedness > 0.0).count() as f32
            / curled.len().max(1) as f32,
        layer: None,
    };
    Ok(CurlEstimate { field, report })
}

/// Step 6b: the curl layer on the traced strands ([`hair_groom::modifiers::curl_layer`]):
/// curled points stay inside Ω and out of the bust. `cfg.curl.period_m` / `amplitude_m`, when
/// set, replace the estimate's values everywhere.
pub fn curl_strands(
    traced: &Groom,
    curl: &hair_field::CurlField,
    vol: &HairVolume,
    cfg: &Config,
) -> Result<(Groom, hair_groom::modifiers::CurlLayerReport), PipelineError> {
    let (period, amplitude) = (cfg.curl.period_m, cfg.curl.amplitude_m);
    let local = |p: Vec3| {
        let c = curl.at(p);
        hair_groom::modifiers::LocalCurl {
            period_m: period.unwrap_or(c.period_m),
            amplitude_m: amplitude.unwrap_or(c.amplitude_m),
            handedness: c.handedness,
        }
    };
    let keep = |q: Vec3| vol.sdf.sample(q) < 0.0 && vol.bust_sdf.sample(q) > 0.0;
    let opts = cfg.curl.layer.with_seed(cfg.seed ^ 0xC0_11);
    hair_groom::modifiers::curl_layer(traced, local, keep, &opts).map_err(PipelineError::from)
}

/// The input surface strands take their colours from: the aligned input's hair faces (all three
/// corners labelled hair) with its vertex colours or texture, and a closest-point query on them.
pub struct ColorSurface {
    mesh: TriMesh,
    query: MeshQuery,
    source: &'static str,
}

impl std::fmt::Debug for ColorSurface {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ColorSurface")
            .field("faces", &self.mesh.face_count())
            .field("source", &self.source)
            .finish()
    }
}

impl ColorSurface {
    /// The faces of `mesh` whose corners are all hair (`hair` per vertex; every face when
    /// `None` or of the wrong length), or `Err` with the reason there is no colour to sample
    /// (no vertex colours and no textured UVs, no hair face).
    pub fn new(mesh: &TriMesh, hair: Option<&[bool]>) -> Result<ColorSurface, String> {
        let source = if mesh.colors().is_some() {
            "input vertex colours"
        } else if mesh.uvs().is_some() && mesh.texture().is_some() {
            "input texture"
        } else {
            return Err("the input has no vertex colours or texture".into());
        };
        let hair = hair.filter(|h| h.len() == mesh.vertex_count());
        let faces: Vec<usize> = (0..mesh.face_count())
            .filter(|&f| match hair {
                Some(h) => mesh.triangles()[f].iter().all(|&v| h[v as usize]),
                None => true,
            })
            .collect();
        if faces.is_empty() {
            return Err("the input has no hair face".into());
        }
        let (mesh, _) =
            hair_mesh::topology::extract_faces(mesh, &faces).map_err(|e| e.to_string())?;
        let query = MeshQuery::new(&mesh);
        Ok(ColorSurface {
            mesh,
            query,
            source,
        })
    }

    /// Linear RGB colours and distances of the surface nearest to `points`, read through a
    /// lattice of spacing [`COLOR_LATTICE_M`]: the nearest surface point is found once per
    /// lattice corner that a point's cell touches (in parallel, corners sorted, so the result
    /// does not depend on the thread count), and each point gets the trilinear blend of its
    /// cell's eight corners. Strand stations lie millimetres to centimetres inside the hair
    /// surface, where a closest-point query has to examine many triangles; 250k stations of a
    /// 50k-strand groom touch about 50k corners, and the colours the stations take vary over
    /// centimetres (root-to-tip gradients), far more slowly than the lattice.
    fn sample(&self, points: &[Vec3]) -> Vec<(Vec3, f32)> {
        let h = COLOR_LATTICE_M;
        let cell = |p: Vec3| {
            let c = (p / h).floor();
            ([c.x as i32, c.y as i32, c.z as i32], p / h - c)
        };
        let mut corners: Vec<[i32; 3]> = points
            .iter()
            .filter(|p| p.is_finite())
            .flat_map(|&p| {
                let ([i, j, k], _) = cell(p);
                (0..8).map(move |b| [i + (b & 1), j + ((b >> 1) & 1), k + ((b >> 2) & 1)])
            })
            .collect();
        corners.sort_unstable();
        corners.dedup();
        let at_corner: Vec<(Vec3, f32)> = corners
            .par_iter()
            .with_min_len(64)
            .map(|c| {
                let q = Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32) * h;
                let hit = self.query.closest_point(q);
                let rgb = self
                    .mesh
                    .color_at(hit.face as usize, hit.barycentric)
                    .unwrap_or([0.0; 3]);
                (
                    Vec3::from_array(rgb).clamp(Vec3::ZERO, Vec3::ONE),
                    hit.distance,
                )
            })
            .collect();
        points
            .iter()
            .map(|&p| {
                if !p.is_finite() {
                    return (Vec3::ZERO, f32::INFINITY);
                }
                let ([i, j, k], f) = cell(p);
                let (mut rgb, mut dist) = (Vec3::ZERO, 0.0f32);
                for b in 0..8 {
                    let (dx, dy, dz) = (b & 1, (b >> 1) & 1, (b >> 2) & 1);
                    let w = if dx == 1 { f.x } else { 1.0 - f.x }
                        * if dy == 1 { f.y } else { 1.0 - f.y }
                        * if dz == 1 { f.z } else { 1.0 - f.z };
                    let key = [i + dx, j + dy, k + dz];
                    let idx = corners
                        .binary_search(&key)
                        .expect("every corner of a point's cell was queried");
                    let (c, d) = at_corner[idx];
                    rgb += c * w;
                    dist += d * w;
                }
                (rgb.clamp(Vec3::ZERO, Vec3::ONE), dist)
            })
            .collect()
    }
}

/// Spacing of the lattice through which strand stations read the input's colours (see
/// [`ColorSurface`]): 4 mm, a quarter of the smallest colour feature a portrait's hair texture
/// carries over a strand's length (root-to-tip gradients and highlights span centimetres).
pub const COLOR_LATTICE_M: f32 = 0.004;

/// Step 7: the groom that is written and scored, made from the traced one:
///
/// 1. the point budget ([`hair_groom::apply_budget`]: within `opts.tolerance_m` of the traced
///    strand, or `opts.points_per_strand` points);
/// 2. per-point widths tapering linearly in arc length from `opts.root_width_m` to
///    `opts.tip_width_m` ([`Groom::with_width_taper`]);
/// 3. root UVs ([`RootUv`]; spherical about the centre of the scalp patch's bounding box);
/// 4. colours ([`StrandColor`]): at `opts.color_stations` stations evenly spaced in arc length
///    (root and tip included) the colour of the nearest point of `colors`, and between
///    stations the linear blend in arc length — a root-to-tip gradient. Without a colour surface
///    the groom carries no colours and the report says why;
/// 5. positions rounded to 1 µm, widths to 0.1 µm, colours to 1/1000 (short numbers in the text
///    formats).
pub fn written_groom(
    traced: &Groom,
    colors: Result<&ColorSurface, &str>,
    bust: &BustTemplate,
    opts: &OutputOptions,
) -> Result<(Groom, GroomReport), PipelineError> {
    opts.validate().map_err(PipelineError::Config)?;
    let (groom, budget) =
        hair_groom::apply_budget(traced, &opts.budget()).map_err(PipelineError::from)?;
    let mut groom = groom
        .with_width_taper(opts.root_width_m, opts.tip_width_m)
        .map_err(PipelineError::from)?;
    let root_uv = match opts.root_uv {
        RootUv::Spherical => {
            let (lo, hi) = bust.scalp_patch.bounding_box();
            let center = (lo + hi) * 0.5;
            groom = groom
                .with_spherical_root_uvs(center)
                .map_err(PipelineError::from)?;
            format!(
                "spherical about [{:.4}, {:.4}, {:.4}]",
                center.x, center.y, center.z
            )
        }
        RootUv::None => {
            groom.set_root_uvs(None).map_err(PipelineError::from)?;
            "none".to_string()
        }
    };
    let mut color = "none".to_string();
    let mut color_distance_median_m = 0.0;
    if opts.color == StrandColor::Input {
        match colors {
            Err(why) => color = format!("none: {why}"),
            Ok(surface) if !groom.is_empty() => {
                let k = opts.color_stations;
                // Stations at arc lengths j L / (k − 1) of every strand.
                let mut stations = Vec::with_capacity(groom.strand_count() * k);
                let mut arcs = Vec::with_capacity(groom.strand_count());
                for s in groom.strands() {
                    let arc = arc_lengths(s.points);
                    let len = *arc.last().expect("a strand has >= 2 points");
                    let mut seg = 0;
                    for j in 0..k {
                        let target = len * j as f64 / (k - 1) as f64;
                        stations.push(point_at(s.points, &arc, target, &mut seg));
                    }
                    arcs.push(arc);
                }
                let sampled = surface.sample(&stations);
                let mut colors = Vec::with_capacity(groom.point_count());
                for (i, arc) in arcs.iter().enumerate() {
                    let c = &sampled[i * k..(i + 1) * k];
                    let len = *arc.last().expect("a strand has >= 2 points");
                    colors.extend(arc.iter().map(|&a| {
                        let x = if len > 0.0 {
                            (a / len * (k - 1) as f64).clamp(0.0, (k - 1) as f64)
                        } else {
                            0.0
                        };
                        let j = (x.floor() as usize).min(k - 2);
                        c[j].0.lerp(c[j + 1].0, (x - j as f64) as f32)
                    }));
                }
                groom
                    .set_point_colors(Some(colors))
                    .map_err(PipelineError::from)?;
                let mut d: Vec<f32> = sampled.iter().map(|c| c.1).collect();
                d.sort_by(f32::total_cmp);
                color_distance_median_m = d[d.len() / 2];
                color = surface.source.to_string();
            }
            Ok(_) => {}
        }
    }
    let groom = quantized(groom)?;
    let report = GroomReport {
        strands: groom.strand_count(),
        traced_points: budget.points_before,
        written_points: groom.point_count(),
        budget: Some(opts.budget()),
        strands_at_cap: budget.strands_at_cap,
        max_deviation_m: budget.max_deviation_m,
        widths_m: [opts.root_width_m, opts.tip_width_m],
        root_uv,
        color,
        color_distance_median_m,
    };
    Ok((groom, report))
}

/// Rounds positions to 1 µm, widths to 0.1 µm and colours to 1/1000, so that text formats
/// print short numbers (an f32 prints as the shortest decimal that reads back to it:
/// `1.623457`, not `1.6234568`); the binary formats do not change size. A point moves by at most
/// √3/2 µm, far inside the point budget's tolerance.
fn quantized(groom: Groom) -> Result<Groom, PipelineError> {
    let q = |x: f32, step: f64| ((f64::from(x) / step).round() * step) as f32;
    let mut parts = groom.into_parts();
    for p in &mut parts.points {
        *p = Vec3::new(q(p.x, 1e-6), q(p.y, 1e-6), q(p.z, 1e-6));
    }
    for w in &mut parts.width {
        *w = q(*w, 1e-7);
    }
    for w in parts.point_width.iter_mut().flatten() {
        *w = q(*w, 1e-7);
    }
    for c in parts.point_color.iter_mut().flatten() {
        *c = Vec3::new(q(c.x, 1e-3), q(c.y, 1e-3), q(c.z, 1e-3));
    }
    Groom::new(parts).map_err(PipelineError::from)
}

/// Cumulative arc length at each point (`0` first), in f64.
fn arc_lengths(points: &[Vec3]) -> Vec<f64> {
    let mut acc = 0.0f64;
    std::iter::once(0.0)
        .chain(points.windows(2).map(|w| {
            acc += f64::from(w[1].distance(w[0]));
            acc
        }))
        .collect()
}

/// The point at arc length `target` (`seg`: the segment to start the search from, advanced).
fn point_at(points: &[Vec3], arc: &[f64], target: f64, seg: &mut usize) -> Vec3 {
    let last = points.len() - 1;
    while *seg + 1 < last && arc[*seg + 1] < target {
        *seg += 1;
    }
    let d = arc[*seg + 1] - arc[*seg];
    let t = if d > 0.0 {
        ((target - arc[*seg]) / d).clamp(0.0, 1.0) as f32
    } else {
        0.0
    };
    points[*seg].lerp(points[*seg + 1], t)
}

fn summarise_semantics(part: &SurfacePartition, guidance: &[ViewGuidance]) -> SemanticsReport {
    let mut vertices = [0usize; 4];
    for r in &part.regions {
        let k = match r {
            Region::Scalp => 0,
            Region::Loose => 1,
            Region::Gathering { .. } => 2,
            Region::Constrained { .. } => 3,
        };
        vertices[k] += 1;
    }
    SemanticsReport {
        vertices,
        groups: part.group_count,
        partings: part.partings.len(),
        barrier_triangles: part.barriers.triangles().len(),
        overlay_views: [
            guidance.iter().filter(|g| g.parting.is_some()).count(),
            guidance.iter().filter(|g| g.constrained.is_some()).count(),
        ],
        detections: part.detections.iter().map(|d| d.confidence).collect(),
        diagnostics: part
            .diagnostics
            .iter()
            .map(|d| match &d.view {
                Some(v) => format!("{v}: {}", d.message),
                None => d.message.clone(),
            })
            .collect(),
    }
}

/// The back half shared by both entry points: field → semantics → diffusion → tracing.
#[allow(clippy::too_many_arguments)] // private: the two entry points' state, passed once
fn from_volume(
    vol: HairVolume,
    bust: &BustTemplate,
    scene: Vec<SceneView>,
    guidance: &[ViewGuidance],
    field: Option<DirectionField>,
    detector_mesh: Option<&TriMesh>,
    colors: Result<ColorSurface, String>,
    cfg: &Config,
    mut report: Report,
    p: &dyn Progress,
) -> Result<Reconstruction, PipelineError> {
    let omega = &vol.mesh;
    let DirectionField {
        field,
        diagnostics: diag,
        cues: used,
        sources,
    } = match field {
        Some(f) => f,
        None => report.time(p, "field", || direction_field(omega, &scene, guidance, cfg))?,
    };
    let curl = if cfg.curl.enabled {
        // Only the LMM's line art, unless `curl.classical_cues` (see its docs).
        let sources: Vec<Option<ImageF32>> = sources
            .into_iter()
            .zip(&used)
            .map(|(s, (_, cue))| s.filter(|_| cue == "gray.png" || cfg.curl.classical_cues))
            .collect();
        Some(report.time(p, "curl", || curl_estimate(omega, &scene, &sources, cfg))?)
    } else {
        None
    };
    report.views = diag.views;
    report.observed_vertices = diag.observed_vertices;
    report.guidance = used;
    if report.observed_vertices == 0 {
        report.warnings.push(
            "no view gave direction evidence: the field is gravity + scalp normals only".into(),
        );
    }
    let part = report.time(p, "semantics", || {
        semantic_partition(&vol, bust, &scene, guidance, detector_mesh, cfg)
    })?;
    report.semantics = summarise_semantics(&part, guidance);
    let samples = orientation_field(&vol, &field, &part, cfg, &mut report, p)?;
    let traced = report.time(p, "trace", || {
        trace_strands(&vol, bust, samples.clone(), cfg)
    })?;
    report.trace = Some(traced.report.clone());
    if traced.groom.strand_count() == 0 {
        report.warnings.push("tracing produced no strands".into());
    }
    let traced_groom = match curl {
        // Nothing can curl (the gate is closed and no artist's radius): skip the layer.
        Some(c) if !c.field.curls_anywhere() && cfg.curl.amplitude_m.is_none() => {
            report.curl = Some(c.report);
            traced.groom
        }
        Some(c) => {
            let (g, layer) = report.time(p, "curl layer", || {
                curl_strands(&traced.groom, &c.field, &vol, cfg)
            })?;
            let mut r = c.report;
            r.layer = Some(layer);
            report.curl = Some(r);
            g
        }
        None => traced.groom,
    };
    let (groom, groom_report) = report.time(p, "groom", || {
        written_groom(
            &traced_groom,
            colors.as_ref().map_err(String::as_str),
            bust,
            &cfg.output,
        )
    })?;
    drop(traced_groom);
    if groom_report.strands_at_cap > 0 {
        report.warnings.push(format!(
            "{} strands reached output.max_points = {} before the tolerance (largest deviation {:.3} mm)",
            groom_report.strands_at_cap,
            cfg.output.max_points,
            groom_report.max_deviation_m * 1e3
        ));
    }
    report.groom = Some(groom_report);
    let mut views = Vec::with_capacity(scene.len());
    let mut renders = Vec::with_capacity(scene.len());
    for s in scene {
        views.push(s.view);
        renders.push(s.render);
    }
    Ok(Reconstruction {
        groom,
        hair_mesh: vol.mesh,
        views,
        renders,
        head: bust.mesh.clone(),
        samples,
        report,
    })
}

/// What [`reconstruct`] starts from.
#[non_exhaustive]
pub enum Input<'a> {
    /// A head+hair mesh (an LRM's output or the user's; any frame, units and extent): stage 1
    /// canonicalises and aligns it and subtracts the bust. `views`: a views folder with the LMM's
    /// guidance (any subset of views and images; docs/design.md §2); without one the six standard
    /// views are rendered and the classical cues are used. `landmarks`: the alignment's landmark
    /// evidence (`None`: `cfg.mesh_landmarks`, see [`hair_volume_with_landmarks`]).
    Mesh {
        /// The mesh.
        full: &'a TriMesh,
        /// The views folder, if any.
        views: Option<&'a ViewsDir>,
        /// Landmark evidence instead of the configuration's.
        landmarks: Option<hair_align::LandmarkInput>,
    },
    /// A hair volume the caller already has from [`hair_volume`] (e.g. after rendering views for
    /// an LMM from it): no second alignment or subtraction. `scene`: the renders of those views
    /// from [`render_views`], if the caller has them (one per view of `views`, same cameras), so
    /// they are not rendered again.
    Volume {
        /// Stage 1's result.
        stage1: Box<VolumeStage>,
        /// The views folder, if any.
        views: Option<&'a ViewsDir>,
        /// The views' renders, if already made.
        scene: Option<Vec<SceneView>>,
    },
    /// Hair given as textured **cards** (e.g. a MakeHuman proxy) on the bust: Ω = envelope(cards)
    /// \ bust; guidance = the structure tensor of the cards' textured render in each of the six
    /// standard views (the strand texture is the classical cue).
    Cards(&'a TriMesh),
}

impl<'a> Input<'a> {
    /// [`Input::Mesh`] with the configuration's landmarks.
    pub fn mesh(full: &'a TriMesh, views: Option<&'a ViewsDir>) -> Self {
        Input::Mesh {
            full,
            views,
            landmarks: None,
        }
    }
}

/// Reconstructs strands from `input` (a mesh, a hair volume from stage 1, or hair cards) on
/// `bust` with `cfg`, reporting stage starts/ends to `p` ([`Silent`] for none): stage 1 where
/// the input needs it, then the views, the direction field, the curl, the semantic partition,
/// the diffusion, the tracing and the written groom.
pub fn reconstruct(
    input: Input<'_>,
    bust: &BustTemplate,
    cfg: &Config,
    p: &dyn Progress,
) -> Result<Reconstruction, PipelineError> {
    cfg.validate().map_err(PipelineError::Config)?;
    let mut report = Report::for_config(cfg);
    match input {
        Input::Mesh {
            full,
            views,
            landmarks,
        } => {
            let landmarks = landmarks.unwrap_or_else(|| config_landmarks(cfg));
            let stage1 = report.time(p, "align+subtract", || {
                hair_volume_with_landmarks(full, bust, cfg, landmarks)
            })?;
            volume_to_strands(stage1, views, None, bust, cfg, report, p)
        }
        Input::Volume {
            stage1,
            views,
            scene,
        } => volume_to_strands(*stage1, views, scene, bust, cfg, report, p),
        Input::Cards(cards) => cards_to_strands(cards, bust, cfg, report, p),
    }
}

#[allow(clippy::too_many_arguments)]
fn volume_to_strands(
    stage1: VolumeStage,
    views_dir: Option<&ViewsDir>,
    scene: Option<Vec<SceneView>>,
    bust: &BustTemplate,
    cfg: &Config,
    mut report: Report,
    p: &dyn Progress,
) -> Result<Reconstruction, PipelineError> {
    let VolumeStage {
        volume: vol,
        summary: align,
        input,
        input_hair_vertices,
        ..
    } = stage1;
    report
        .warnings
        .extend(align.warnings.iter().map(|w| format!("alignment: {w}")));
    report.alignment = Some(align);
    report.hair_volume_m3 = vol.volume_m3;
    report.hair_faces = vol.mesh.face_count();
    report.scalp_vertices = vol.scalp.iter().filter(|s| **s).count();
    let views = match views_dir {
        Some(d) => d.views().to_vec(),
        None => standard_views_for(&vol.mesh, cfg)?,
    };
    // Renders the caller already has are used when they are of exactly these views.
    let scene = scene.filter(|s| {
        s.len() == views.len()
            && s.iter()
                .zip(&views)
                .all(|(sv, v)| sv.view.name == v.name && sv.view.camera == v.camera)
    });
    let scene = match scene {
        Some(s) => s,
        None => report.time(p, "render", || {
            render_views(&vol.mesh, &bust.mesh, Shown::Mesh(&input), &views)
        })?,
    };
    let colors = match cfg.output.color {
        StrandColor::Input => report.time(p, "colors", || {
            ColorSurface::new(&input, input_hair_vertices.as_deref())
        }),
        StrandColor::None => Err("not asked for (output.color = none)".into()),
    };
    drop(input);
    let guidance = match views_dir {
        Some(d) => {
            let read = report.time(p, "read views", || {
                read_guidance(d, &scene, vol.mesh.face_count(), &cfg.answers)
            })?;
            report
                .warnings
                .extend(read.answers.iter().filter_map(|a| a.warning()));
            report.answers = read.answers;
            read.guidance
        }
        None => vec![ViewGuidance::default(); scene.len()],
    };
    from_volume(
        vol, bust, scene, &guidance, None, None, colors, cfg, report, p,
    )
}

fn cards_to_strands(
    cards: &TriMesh,
    bust: &BustTemplate,
    cfg: &Config,
    mut report: Report,
    p: &dyn Progress,
) -> Result<Reconstruction, PipelineError> {
    let vol = report
        .time(p, "subtract", || {
            hair_align::envelope_minus_bust(
                cards,
                cfg.card_thickness,
                &bust.mesh,
                &bust.scalp_patch,
                &cfg.subtract,
            )
        })
        .map_err(PipelineError::from)?;
    report.hair_volume_m3 = vol.volume_m3;
    report.hair_faces = vol.mesh.face_count();
    report.scalp_vertices = vol.scalp.iter().filter(|s| **s).count();
    let views = standard_views_for(&vol.mesh, cfg)?;
    let scene = report.time(p, "render", || {
        render_views(&vol.mesh, &bust.mesh, Shown::Scene, &views)
    })?;
    let nf = vol.mesh.face_count();
    let raster = RasterOptions::default();
    let field = report.time(p, "field", || -> Result<_, PipelineError> {
        let mut grays = Vec::with_capacity(scene.len());
        let orientations = scene
            .iter()
            .map(|s| {
                let gc = rasterize(cards, &s.view.camera, &raster).map_err(PipelineError::from)?;
                let tex = hair_render::shade_textured(
                    cards,
                    &s.view.camera,
                    &gc,
                    &hair_render::TextureOptions::default(),
                )
                .map_err(PipelineError::from)?;
                let gray = ImageF32::from_dynamic(&image::DynamicImage::ImageRgb8(tex));
                let mask: Vec<bool> = s
                    .hair_mask(nf)
                    .iter()
                    .zip(&gc.face_id)
                    .map(|(h, c)| *h && *c != NO_FACE)
                    .collect();
                let o = hair_field::estimate_orientation(&gray, Some(&mask), &cfg.orientation)
                    .map_err(PipelineError::from)?;
                grays.push(gray);
                Ok(o)
            })
            .collect::<Result<Vec<_>, PipelineError>>()?;
        let evidence: Vec<ViewEvidence> = scene
            .iter()
            .zip(&orientations)
            .map(|(s, o)| ViewEvidence {
                name: &s.view.name,
                camera: &s.view.camera,
                gbuffer: &s.gbuffer,
                orientation: o,
            })
            .collect();
        let (f, d) =
            aggregate_views(&vol.mesh, &evidence, &cfg.lift).map_err(PipelineError::from)?;
        let used = scene
            .iter()
            .map(|s| (s.view.name.clone(), "texture".to_string()))
            .collect();
        Ok(DirectionField {
            field: f,
            diagnostics: d,
            cues: used,
            sources: grays.into_iter().map(Some).collect(),
        })
    })?;
    let guidance = vec![ViewGuidance::default(); scene.len()];
    // The cards' own texture is the hair's colour.
    let colors = match cfg.output.color {
        StrandColor::Input => report.time(p, "colors", || ColorSurface::new(cards, None)),
        StrandColor::None => Err("not asked for (output.color = none)".into()),
    };
    from_volume(
        vol,
        bust,
        scene,
        &guidance,
        Some(field),
        Some(cards),
        colors,
        cfg,
        report,
        p,
    )
}
