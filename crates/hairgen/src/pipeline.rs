//! The pipeline: stage calls in order, timings and counts into a [`Report`].

use std::time::Instant;

use glam::Vec3;
use hair_diffuse::{EdgeFilter, VertexData, build_graph, diffuse, sample_nodes};
use hair_field::{ImageF32, ViewEvidence, aggregate_views, structure_tensor_orientation};
use hair_groom::Groom;
use hair_mesh::{TriMesh, Validation};
use hair_render::{GBuffer, RasterOptions, View, rasterize};
use hair_semantics::Region;
use hair_trace::{FnDomain, OrientationField, SampleKind, Scalp};
use image::RgbImage;

use crate::bust::BustTemplate;
use crate::config::Config;

/// Errors of the pipeline; each names the stage or input.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PipelineError {
    /// Bad user input (file, parameter).
    #[error("{0}")]
    Input(String),
    /// A stage failed.
    #[error("stage `{stage}`: {message}")]
    Stage {
        /// Stage name.
        stage: &'static str,
        /// What went wrong.
        message: String,
    },
    /// A bug of ours.
    #[error("internal error (please report): {0}")]
    Internal(String),
}

fn stage<E: std::fmt::Display>(stage: &'static str) -> impl Fn(E) -> PipelineError {
    move |e| PipelineError::Stage {
        stage,
        message: e.to_string(),
    }
}

/// Timings, counts and parameters of one run (`report.json`).
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct Report {
    /// Seconds per stage, in order.
    pub stage_seconds: Vec<(String, f64)>,
    /// Hair volume (cubic metres) and its mesh size.
    pub hair_volume_m3: f64,
    /// Faces of Ω.
    pub hair_faces: usize,
    /// Ω vertices on the scalp.
    pub scalp_vertices: usize,
    /// Views used and their lifting statistics.
    pub views: Vec<hair_field::ViewStats>,
    /// Ω vertices with direction evidence.
    pub observed_vertices: usize,
    /// Poisson radius of the graph nodes (metres).
    pub sample_radius: f32,
    /// Surface and volume nodes.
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
    /// Warnings.
    pub warnings: Vec<String>,
}

impl Report {
    fn time<T>(&mut self, name: &str, f: impl FnOnce() -> T) -> T {
        let t = Instant::now();
        let out = f();
        self.stage_seconds
            .push((name.to_string(), t.elapsed().as_secs_f64()));
        out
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
    /// Bust depth per view (for strand previews).
    pub bust_depth: Vec<Vec<f32>>,
    /// Timings and counts.
    pub report: Report,
}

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

struct InsideOmega<'a>(&'a hair_mesh::volume::SdfGrid);
impl EdgeFilter for InsideOmega<'_> {
    fn inside_volume(&self, p: Vec3) -> bool {
        self.0.sample(p) < 0.5 * self.0.grid().voxel
    }
}

/// Reconstructs strands from hair given as textured **cards** (e.g. a MakeHuman proxy) on the
/// bust: Ω = envelope(cards) \ bust; guidance = the structure tensor of the cards' textured
/// render in each of the six standard views (the strand texture is the classical cue); the
/// diffusion and tracing stages as in the paper. No semantics yet: every non-scalp vertex is
/// loose (gravity rule) — the semantic partition lands with hair-semantics.
pub fn reconstruct_cards(
    cards: &TriMesh,
    bust: &BustTemplate,
    cfg: &Config,
) -> Result<Reconstruction, PipelineError> {
    cfg.validate().map_err(PipelineError::Input)?;
    let mut report = Report::default();
    let vol = report
        .time("subtract", || {
            hair_align::envelope_minus_bust(
                cards,
                cfg.card_thickness,
                &bust.mesh,
                &bust.scalp_patch,
                &cfg.subtract,
            )
        })
        .map_err(stage("subtract"))?;
    let omega = &vol.mesh;
    report.hair_volume_m3 = vol.volume_m3;
    report.hair_faces = omega.face_count();
    report.scalp_vertices = vol.scalp.iter().filter(|s| **s).count();

    // Views, G-buffers of Ω ∪ bust, grey renders, card textures as guidance.
    let (lo, hi) = omega.bounding_box();
    let mut vopts = hair_render::views::ViewOptions::default();
    vopts.size = cfg.view_size;
    let views = hair_render::standard_views(lo, hi, &vopts).map_err(stage("views"))?;
    let scene = concat(omega, &bust.mesh)?;
    let raster = RasterOptions::default();
    struct PerView {
        g: GBuffer,
        render: RgbImage,
        orientation: hair_field::Orientation2d,
        bust_depth: Vec<f32>,
    }
    let per_view: Vec<PerView> = report.time("render+field2d", || {
        views
            .iter()
            .map(|v| -> Result<PerView, PipelineError> {
                let g = rasterize(&scene, &v.camera, &raster).map_err(stage("render"))?;
                let render = hair_render::shade_grey(
                    &scene,
                    &v.camera,
                    &g,
                    &hair_render::ShadeOptions::default(),
                )
                .map_err(stage("render"))?;
                let gc = rasterize(cards, &v.camera, &raster).map_err(stage("render"))?;
                let tex = hair_render::shade_textured(
                    cards,
                    &v.camera,
                    &gc,
                    &hair_render::TextureOptions::default(),
                )
                .map_err(stage("render"))?;
                let gb = rasterize(&bust.mesh, &v.camera, &raster).map_err(stage("render"))?;
                let gray = ImageF32::from_dynamic(&image::DynamicImage::ImageRgb8(tex));
                let nf = omega.face_count() as u32;
                let mask: Vec<bool> = (0..g.face_id.len())
                    .map(|i| g.face_id[i] < nf && gc.face_id[i] != hair_render::NO_FACE)
                    .collect();
                let orientation =
                    structure_tensor_orientation(&gray, Some(&mask), &cfg.structure_tensor)
                        .map_err(stage("field"))?;
                Ok(PerView {
                    g,
                    render,
                    orientation,
                    bust_depth: gb.depth,
                })
            })
            .collect::<Result<Vec<_>, _>>()
    })?;
    let evidence: Vec<ViewEvidence> = views
        .iter()
        .zip(&per_view)
        .map(|(v, p)| ViewEvidence {
            name: &v.name,
            camera: &v.camera,
            gbuffer: &p.g,
            orientation: &p.orientation,
        })
        .collect();
    let (field, diag) = report
        .time("lift", || aggregate_views(omega, &evidence, &cfg.lift))
        .map_err(stage("field"))?;
    report.views = diag.views;
    report.observed_vertices = diag.observed_vertices;

    // Semantics (scalp from the bust; the rest loose until hair-semantics lands).
    let regions: Vec<Region> = vol
        .scalp
        .iter()
        .map(|&s| if s { Region::Scalp } else { Region::Loose })
        .collect();
    let parting = vec![false; omega.vertex_count()];
    let nodes = report
        .time("samples", || {
            sample_nodes(
                omega,
                &vol.sdf,
                VertexData {
                    tensors: &field.tensors,
                    confidence: &field.confidence,
                    parting: &parting,
                    regions: &regions,
                },
                &cfg.nodes.clone().with_seed(cfg.seed),
            )
        })
        .map_err(stage("samples"))?;
    report.sample_radius = nodes.radius;
    report.surface_nodes = nodes.surface.len();
    report.volume_nodes = nodes.volume.len();
    let graph = report
        .time("graph", || {
            build_graph(
                &nodes.surface,
                &nodes.volume,
                &cfg.graph,
                &InsideOmega(&vol.sdf),
            )
        })
        .map_err(stage("graph"))?;
    report.graph = graph.stats().clone();
    let d = report
        .time("diffuse", || diffuse(&graph, &nodes.inputs, &cfg.diffusion))
        .map_err(stage("diffuse"))?;
    report.solves = vec![d.stage1.solve.clone(), d.stage3.solve.clone()];
    report.orientation = d.stage2.report.clone();

    // Tracing.
    let mut pos = Vec::new();
    let mut ori = Vec::new();
    let mut kinds = Vec::new();
    for (i, o) in d.stage3.orientations.iter().enumerate() {
        if *o == Vec3::ZERO {
            continue;
        }
        pos.push(graph.positions()[i]);
        ori.push(*o);
        kinds.push(if !graph.is_surface(i) {
            SampleKind::Volume
        } else if nodes.inputs.regions[i] == Region::Scalp {
            SampleKind::Scalp
        } else {
            SampleKind::Surface
        });
    }
    let of = OrientationField::new(pos, ori, kinds).map_err(stage("trace"))?;
    let scalp = Scalp::from_mesh(&bust.scalp_patch).map_err(stage("trace"))?;
    let domain = FnDomain {
        hair: |p: Vec3| vol.sdf.sample(p) < 0.0,
        bust: |p: Vec3| vol.bust_sdf.sample(p) < 0.0,
    };
    let topts = cfg.trace.clone().with_seed(cfg.seed);
    let traced = report
        .time("trace", || hair_trace::trace(&of, &domain, &scalp, &topts))
        .map_err(stage("trace"))?;
    report.trace = Some(traced.report.clone());
    if traced.groom.strand_count() == 0 {
        report.warnings.push("tracing produced no strands".into());
    }
    let (renders, bust_depth) = per_view
        .into_iter()
        .map(|p| (p.render, p.bust_depth))
        .unzip();
    Ok(Reconstruction {
        groom: traced.groom,
        hair_mesh: vol.mesh.clone(),
        views,
        renders,
        bust_depth,
        report,
    })
}
