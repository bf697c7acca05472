//! Projection of overlay labels onto the hair mesh through the views' G-buffers, and multi-view
//! voting for constrained vertices.
//!
//! A labelled pixel is mapped to the face visible there (`GBuffer::face_id`) and its surface
//! point (barycentrics). **Parting** skeleton pixels give points on the outer hair surface.
//! **Constrained** voting: in each view with a usable constrained overlay, a vertex is *seen*
//! when some covered pixel shows one of its faces, and *called blue* when at least half of those
//! pixels are blue. A vertex is constrained when
//! `blue_views / seen_views ≥ constrained_vote_threshold`; vertices no such view sees are
//! `None` (filled later from their neighbours).

use glam::Vec3;
use hair_mesh::TriMesh;
use hair_mesh::Validation;
use hair_render::{Camera, GBuffer, NO_FACE, RasterOptions, View, rasterize};
use image::RgbImage;
use rayon::prelude::*;

use crate::error::{Diagnostic, DiagnosticCode, SemanticsError};
use crate::options::SemanticsOptions;
use crate::overlay::{OverlayKind, parse_overlay};

/// One view's evidence. Missing overlays mean "no evidence from that view".
#[derive(Clone, Copy, Debug)]
pub struct ViewInput<'a> {
    /// The view (name and camera).
    pub view: &'a View,
    /// The hair mesh's G-buffer for this view; rasterized here when `None`. Face ids at or
    /// above the mesh's face count are occluders (e.g. a G-buffer of `hair ∪ bust` with the
    /// bust's faces numbered after the hair's): their pixels count as not hair, so such a
    /// buffer needs no filtering (see also [`occluded_gbuffer`]).
    pub gbuffer: Option<&'a GBuffer>,
    /// `views/<name>.parting.png`: render + red parting lines.
    pub parting: Option<&'a RgbImage>,
    /// `views/<name>.constrained.png`: render + blue bound-hair mask.
    pub constrained: Option<&'a RgbImage>,
}

/// The G-buffer of `mesh` as seen with `occluder` (e.g. the bust) in the scene: `mesh ∪
/// occluder` is rasterized, and pixels where the occluder is in front become empty
/// ([`NO_FACE`], infinite depth), so face ids index `mesh` only. Overlays drawn on a render of
/// hair ∪ bust must be projected through this buffer, else hair hidden behind the head would
/// take the labels of the head's silhouette.
///
/// # Errors
/// [`SemanticsError::Occluder`] when the two meshes cannot be joined, [`SemanticsError::Render`]
/// when rasterization fails (`view` names the camera in the message).
pub fn occluded_gbuffer(
    mesh: &TriMesh,
    occluder: &TriMesh,
    camera: &Camera,
    view: &str,
    opts: &RasterOptions,
) -> Result<GBuffer, SemanticsError> {
    let off = u32::try_from(mesh.vertex_count()).map_err(|_| SemanticsError::Occluder {
        reason: "more than u32::MAX vertices".into(),
    })?;
    let mut p = mesh.positions().to_vec();
    p.extend_from_slice(occluder.positions());
    let mut t = mesh.triangles().to_vec();
    t.extend(occluder.triangles().iter().map(|f| f.map(|i| i + off)));
    // Both meshes are valid, so their disjoint union is too: Strict keeps the face order.
    let (scene, _) =
        TriMesh::new(p, t, Validation::Strict).map_err(|e| SemanticsError::Occluder {
            reason: e.to_string(),
        })?;
    let mut g = rasterize(&scene, camera, opts).map_err(|source| SemanticsError::Render {
        view: view.to_string(),
        source,
    })?;
    let nf = mesh.face_count() as u32;
    for i in 0..g.face_id.len() {
        if g.face_id[i] != NO_FACE && g.face_id[i] >= nf {
            g.face_id[i] = NO_FACE;
            g.depth[i] = f32::INFINITY;
            g.bary[i] = [0.0, 0.0];
            g.normal[i] = Vec3::ZERO;
        }
    }
    Ok(g)
}

/// Labels of all views projected onto the mesh.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Projection {
    /// Outer-surface points under parting skeleton pixels, all views together.
    ///
    /// # Units
    /// Metres.
    pub parting_points: Vec<Vec3>,
    /// Scalp points under parting skeleton pixels (the pixel ray's first hit on the scalp mesh,
    /// when one was given and the hit lies within [`MAX_PARTING_DEPTH`] behind the outer
    /// surface), all views together. Aligned with [`Projection::parting_scalp_outer`].
    ///
    /// # Units
    /// Metres.
    pub parting_scalp_points: Vec<Vec3>,
    /// The outer-surface point of the same pixel as each [`Projection::parting_scalp_points`]
    /// entry.
    ///
    /// # Units
    /// Metres.
    pub parting_scalp_outer: Vec<Vec3>,
    /// Views whose parting overlay was used.
    pub parting_views: usize,
    /// Views whose constrained overlay was used.
    pub constrained_views: usize,
    /// Per vertex: number of used constrained views that see it. Shape `[vertices]`.
    pub seen_views: Vec<u16>,
    /// Per vertex: number of those that call it blue. Shape `[vertices]`.
    pub blue_views: Vec<u16>,
}

impl Projection {
    /// Per-vertex vote: `Some(true)` constrained, `Some(false)` not, `None` unseen.
    pub fn constrained_votes(&self, threshold: f32) -> Vec<Option<bool>> {
        self.seen_views
            .iter()
            .zip(&self.blue_views)
            .map(|(&s, &b)| (s > 0).then(|| f32::from(b) >= threshold * f32::from(s)))
            .collect()
    }
}

/// Largest distance between a parting pixel's outer-surface point and its scalp hit for the
/// pair to count (deeper hits went through a gap in the hair).
///
/// # Units
/// Metres.
pub const MAX_PARTING_DEPTH: f32 = 0.05;

struct ViewResult {
    diagnostics: Vec<Diagnostic>,
    parting: Option<Vec<Vec3>>,
    /// (scalp hit, outer point) pairs.
    parting_scalp: Vec<(Vec3, Vec3)>,
    /// (seen, blue) flags per vertex.
    votes: Option<(Vec<bool>, Vec<bool>)>,
}

fn project_one(
    mesh: &TriMesh,
    scalp: Option<&TriMesh>,
    input: &ViewInput<'_>,
    opts: &SemanticsOptions,
) -> Result<ViewResult, SemanticsError> {
    let name = input.view.name.as_str();
    let cam = &input.view.camera;
    let mut diagnostics = Vec::new();
    if input.parting.is_none() && input.constrained.is_none() {
        diagnostics.push(Diagnostic::view(
            name,
            DiagnosticCode::Source,
            "no overlays given for this view: no evidence from it",
        ));
        return Ok(ViewResult {
            diagnostics,
            parting: None,
            parting_scalp: Vec::new(),
            votes: None,
        });
    }
    let owned;
    let g = match input.gbuffer {
        Some(g) => g,
        None => {
            owned = rasterize(mesh, cam, &RasterOptions::default()).map_err(|source| {
                SemanticsError::Render {
                    view: name.to_string(),
                    source,
                }
            })?;
            &owned
        }
    };
    if (g.width, g.height) != (cam.width, cam.height) {
        return Err(SemanticsError::GBufferSize {
            view: name.to_string(),
            expected: (cam.width, cam.height),
            got: (g.width, g.height),
        });
    }
    // Face ids ≥ the mesh's face count are occluders (e.g. the bust rasterized with the hair):
    // such a pixel is not hair and shows nothing of the mesh (like `NO_FACE`).
    let nf = mesh.face_count() as u32;
    let own = |i: usize| g.face_id[i] < nf;
    let coverage: Vec<bool> = g.face_id.iter().map(|&f| f < nf).collect();
    let size = (cam.width, cam.height);
    let mut parting = None;
    let mut parting_scalp = Vec::new();
    if let Some(img) = input.parting
        && let Some(m) = parse_overlay(
            name,
            OverlayKind::Parting,
            img,
            size,
            Some(&coverage),
            opts,
            &mut diagnostics,
        )?
    {
        let pixels: Vec<usize> = m
            .mask
            .iter()
            .enumerate()
            .filter(|&(_, &on)| on)
            .map(|(i, _)| i)
            .collect();
        parting = Some(
            pixels
                .iter()
                .filter(|&&i| own(i))
                .filter_map(|&i| g.surface_point(mesh, i))
                .collect(),
        );
        if let Some(sm) = scalp
            && !pixels.is_empty()
        {
            let gs = rasterize(sm, cam, &RasterOptions::default()).map_err(|source| {
                SemanticsError::Render {
                    view: name.to_string(),
                    source,
                }
            })?;
            parting_scalp = pixels
                .iter()
                .filter(|&&i| own(i))
                .filter_map(|&i| Some((gs.surface_point(sm, i)?, g.surface_point(mesh, i)?)))
                .filter(|(s, o)| s.distance(*o) <= MAX_PARTING_DEPTH)
                .collect();
        }
    }
    let mut votes = None;
    if let Some(img) = input.constrained
        && let Some(m) = parse_overlay(
            name,
            OverlayKind::Constrained,
            img,
            size,
            Some(&coverage),
            opts,
            &mut diagnostics,
        )?
    {
        let nv = mesh.vertex_count();
        let (mut seen_px, mut blue_px) = (vec![0u32; nv], vec![0u32; nv]);
        let tris = mesh.triangles();
        for (i, &f) in g.face_id.iter().enumerate() {
            if f >= nf {
                continue;
            }
            let b = u32::from(m.mask[i]);
            for &v in &tris[f as usize] {
                seen_px[v as usize] += 1;
                blue_px[v as usize] += b;
            }
        }
        votes = Some((
            seen_px.iter().map(|&s| s > 0).collect(),
            seen_px
                .iter()
                .zip(&blue_px)
                .map(|(&s, &b)| s > 0 && 2 * b >= s)
                .collect(),
        ));
    }
    Ok(ViewResult {
        diagnostics,
        parting,
        parting_scalp,
        votes,
    })
}

/// Parses and projects every view's overlays (views in parallel). Diagnostics are appended in
/// view order.
///
/// # Errors
/// Wrong image or G-buffer size, rasterization failure.
pub fn project_views(
    mesh: &TriMesh,
    views: &[ViewInput<'_>],
    opts: &SemanticsOptions,
    diagnostics: &mut Vec<Diagnostic>,
) -> Result<Projection, SemanticsError> {
    project_views_with_scalp(mesh, None, views, opts, diagnostics)
}

/// [`project_views`], also casting the parting pixels onto `scalp` (rasterized per view with a
/// parting overlay): fills [`Projection::parting_scalp_points`].
///
/// # Errors
/// As [`project_views`].
pub fn project_views_with_scalp(
    mesh: &TriMesh,
    scalp: Option<&TriMesh>,
    views: &[ViewInput<'_>],
    opts: &SemanticsOptions,
    diagnostics: &mut Vec<Diagnostic>,
) -> Result<Projection, SemanticsError> {
    let results: Vec<Result<ViewResult, SemanticsError>> = views
        .par_iter()
        .map(|v| project_one(mesh, scalp, v, opts))
        .collect();
    let nv = mesh.vertex_count();
    let mut out = Projection {
        seen_views: vec![0; nv],
        blue_views: vec![0; nv],
        ..Projection::default()
    };
    for r in results {
        let r = r?;
        diagnostics.extend(r.diagnostics);
        if let Some(p) = r.parting {
            out.parting_views += 1;
            out.parting_points.extend(p);
        }
        for (sp, op) in r.parting_scalp {
            out.parting_scalp_points.push(sp);
            out.parting_scalp_outer.push(op);
        }
        if let Some((seen, blue)) = r.votes {
            out.constrained_views += 1;
            for v in 0..nv {
                out.seen_views[v] += u16::from(seen[v]);
                out.blue_views[v] += u16::from(blue[v]);
            }
        }
    }
    if out.parting_views + out.constrained_views == 0 && !views.is_empty() {
        diagnostics.push(Diagnostic::global(
            DiagnosticCode::Source,
            "no usable overlay in any view",
        ));
    }
    Ok(out)
}
