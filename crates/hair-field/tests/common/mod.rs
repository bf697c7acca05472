//! Shared harness of the ground-truth accuracy tests and the `field_table` example: a synth
//! case's hair surface Ω, per-view evidence from a cue, and the mean unoriented angle between
//! the vertex directions and the GT tangents.
#![allow(dead_code)]

use glam::Vec3;
use hair_field::{
    GuidanceOptions, ImageF32, LiftOptions, OrientationOptions, VertexField, ViewEvidence,
    aggregate_views, classical_guidance, estimate_orientation,
};
use hair_mesh::{TriMesh, Validation};
use hair_render::{GBuffer, RasterOptions, View, rasterize};
use hair_synth::Reference;

/// Linear RGBA of hair vertices in `full.glb` (hair_synth::envelope::HAIR_COLOR).
pub const HAIR: [f32; 4] = hair_synth::envelope::HAIR_COLOR;
/// Linear RGBA of skin vertices.
pub const SKIN: [f32; 4] = hair_synth::envelope::SKIN_COLOR;

/// Ω (the hair-coloured faces of `full`, as its own mesh) and the render scene (Ω's faces
/// first, then every other face of `full` as occluders: face ids ≥ Ω's face count are bust).
pub struct Scene {
    /// The hair surface.
    pub omega: TriMesh,
    /// Ω ∪ the rest.
    pub scene: TriMesh,
}

/// Splits `full` by vertex colour: a vertex is hair when its colour is nearer the hair colour
/// than the skin colour; a face is hair when at least two of its vertices are (the synth
/// views' hair mask rule).
pub fn split_hair(full: &TriMesh) -> Scene {
    let d2 = |a: &[f32; 4], b: &[f32; 4]| (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f32>();
    let colors = full
        .colors()
        .expect("synth full meshes are vertex-coloured");
    let hair_v: Vec<bool> = colors.iter().map(|c| d2(c, &HAIR) < d2(c, &SKIN)).collect();
    let (mut hair_t, mut rest_t) = (Vec::new(), Vec::new());
    for t in full.triangles() {
        if t.iter().filter(|&&v| hair_v[v as usize]).count() >= 2 {
            hair_t.push(*t);
        } else {
            rest_t.push(*t);
        }
    }
    // Ω with compacted vertices.
    let mut remap = vec![u32::MAX; full.vertex_count()];
    let mut pos = Vec::new();
    let omega_t: Vec<[u32; 3]> = hair_t
        .iter()
        .map(|t| {
            t.map(|v| {
                if remap[v as usize] == u32::MAX {
                    remap[v as usize] = pos.len() as u32;
                    pos.push(full.positions()[v as usize]);
                }
                remap[v as usize]
            })
        })
        .collect();
    let (omega, _) =
        TriMesh::new(pos, omega_t, Validation::Strict).expect("hair faces form a mesh");
    let mut scene_t = hair_t.clone();
    scene_t.extend_from_slice(&rest_t);
    let (scene, _) = TriMesh::new(full.positions().to_vec(), scene_t, Validation::Strict)
        .expect("full mesh reordered");
    assert_eq!(
        omega.face_count(),
        hair_t.len(),
        "Ω must keep every hair face so that scene face ids index it"
    );
    Scene { omega, scene }
}

/// Per view: its G-buffer of the scene and the hair mask (face id < Ω's face count).
pub struct Rendered {
    /// The view.
    pub view: View,
    /// G-buffer of the scene.
    pub g: GBuffer,
    /// Hair pixels.
    pub mask: Vec<bool>,
}

/// Rasterises the scene in every view.
pub fn render(scene: &Scene, views: &[View]) -> Vec<Rendered> {
    let nf = scene.omega.face_count() as u32;
    views
        .iter()
        .map(|v| {
            let g = rasterize(&scene.scene, &v.camera, &RasterOptions::default()).expect("raster");
            let mask = g.face_id.iter().map(|&f| f < nf).collect();
            Rendered {
                view: v.clone(),
                g,
                mask,
            }
        })
        .collect()
}

/// What turns a view's image into the estimator's input.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Prep {
    /// The image is the guidance (an LMM-style gray image).
    Direct,
    /// DoG + local contrast of the image (an untextured render).
    Dog,
}

/// The vertex field from per-view images (`images[i]` belongs to `rendered[i]`; `None` = no
/// evidence from that view).
pub fn field_from_images(
    scene: &Scene,
    rendered: &[Rendered],
    images: &[Option<ImageF32>],
    prep: Prep,
    orient: &OrientationOptions,
) -> VertexField {
    let mut keep = Vec::new();
    for (r, img) in rendered.iter().zip(images) {
        let Some(img) = img else { continue };
        let guide = match prep {
            Prep::Direct => img.clone(),
            Prep::Dog => {
                classical_guidance(img, Some(&r.mask), &GuidanceOptions::default()).expect("dog")
            }
        };
        let o = estimate_orientation(&guide, Some(&r.mask), orient).expect("orientation");
        keep.push((r, o));
    }
    let ev: Vec<ViewEvidence> = keep
        .iter()
        .map(|(r, o)| ViewEvidence {
            name: &r.view.name,
            camera: &r.view.camera,
            gbuffer: &r.g,
            orientation: o,
        })
        .collect();
    aggregate_views(&scene.omega, &ev, &LiftOptions::default())
        .expect("aggregate")
        .0
}

/// Accuracy of a field over its observed vertices, in degrees (unoriented angles).
///
/// `raw`: against the nearest GT point's tangent as it is (the metric). `plane`:
/// against that tangent projected onto Ω's tangent plane at the vertex (what a surface field
/// can represent at all: strands cross the smoothed, dilated envelope at an angle, see the
/// oracle in `field_diag`).
#[derive(Clone, Copy, Debug)]
pub struct Score {
    /// Mean raw angle.
    pub mean_deg: f64,
    /// Median raw angle.
    pub median_deg: f64,
    /// Mean tangent-plane angle.
    pub plane_mean_deg: f64,
    /// Observed vertices scored.
    pub observed: usize,
    /// Vertices of Ω.
    pub vertices: usize,
}

/// Scores `field` on Ω against `reference`.
pub fn score(omega: &TriMesh, field: &VertexField, reference: &Reference) -> Score {
    let nrm = hair_mesh::differential::vertex_normals(omega);
    let ang = |a: Vec3, b: Vec3| {
        f64::from(a.normalize_or_zero().dot(b.normalize_or_zero()).abs())
            .min(1.0)
            .acos()
            .to_degrees()
    };
    let pairs: Vec<(f64, f64)> = omega
        .positions()
        .iter()
        .enumerate()
        .filter(|(i, _)| field.observed[*i])
        .filter_map(|(i, p)| {
            let s = reference.nearest(*p)?;
            let d = field.directions[i];
            let n = nrm[i];
            let t_plane = s.tangent - s.tangent.dot(n) * n;
            Some((ang(d, s.tangent), ang(d, t_plane)))
        })
        .collect();
    let mut a: Vec<f64> = pairs.iter().map(|p| p.0).collect();
    a.sort_by(f64::total_cmp);
    let n = a.len();
    let mean = |v: &mut dyn Iterator<Item = f64>| {
        if n > 0 {
            v.sum::<f64>() / n as f64
        } else {
            f64::NAN
        }
    };
    Score {
        mean_deg: mean(&mut a.iter().copied()),
        median_deg: if n > 0 { a[n / 2] } else { f64::NAN },
        plane_mean_deg: mean(&mut pairs.iter().map(|p| p.1)),
        observed: n,
        vertices: omega.vertex_count(),
    }
}

/// Luma image of an RGB image.
pub fn luma(img: &image::RgbImage) -> ImageF32 {
    ImageF32::from_dynamic(&image::DynamicImage::ImageRgb8(img.clone()))
}

/// The oracle 2D field of a view: at every hair pixel, the GT tangent nearest to the pixel's
/// surface point, projected into the image (coherence 1). Lifting it back measures the floor
/// that lifting + aggregation + the metric set, independent of any guidance image.
pub fn oracle_orientation(
    scene: &Scene,
    r: &Rendered,
    reference: &Reference,
) -> hair_field::Orientation2d {
    let cam = &r.view.camera;
    let n = r.g.face_id.len();
    let mut direction = vec![[0.0f32; 2]; n];
    let mut coherence = vec![0.0f32; n];
    for i in 0..n {
        if !r.mask[i] {
            continue;
        }
        let Some(x) = r.g.surface_point(&scene.scene, i) else {
            continue;
        };
        let Some(s) = reference.nearest(x) else {
            continue;
        };
        let (Some((p0, _)), Some((p1, _))) = (cam.project(x), cam.project(x + s.tangent * 1e-3))
        else {
            continue;
        };
        let d = (p1 - p0).normalize_or_zero();
        if d == glam::Vec2::ZERO {
            continue;
        }
        let d = if d.y < 0.0 || (d.y == 0.0 && d.x < 0.0) {
            -d
        } else {
            d
        };
        direction[i] = [d.x, d.y];
        coherence[i] = 1.0;
    }
    hair_field::Orientation2d {
        width: r.g.width,
        height: r.g.height,
        direction,
        coherence,
    }
}

/// Mean unoriented angle (degrees) between two 2D fields over pixels where both are defined
/// and `a`'s coherence is at least `min_coherence`; and the number of such pixels.
pub fn angle_2d(
    a: &hair_field::Orientation2d,
    b: &hair_field::Orientation2d,
    min_coherence: f32,
) -> (f64, usize) {
    let mut s = 0.0f64;
    let mut n = 0usize;
    for i in 0..a.direction.len() {
        if a.coherence[i] < min_coherence.max(1e-9) || b.coherence[i] <= 0.0 {
            continue;
        }
        let [ax, ay] = a.direction[i];
        let [bx, by] = b.direction[i];
        let c = f64::from((ax * bx + ay * by).abs()).min(1.0);
        s += c.acos().to_degrees();
        n += 1;
    }
    (if n > 0 { s / n as f64 } else { f64::NAN }, n)
}

/// Field from explicit per-view 2D orientations.
pub fn field_from_orientations(
    scene: &Scene,
    rendered: &[Rendered],
    orient: &[hair_field::Orientation2d],
) -> VertexField {
    let ev: Vec<ViewEvidence> = rendered
        .iter()
        .zip(orient)
        .map(|(r, o)| ViewEvidence {
            name: &r.view.name,
            camera: &r.view.camera,
            gbuffer: &r.g,
            orientation: o,
        })
        .collect();
    aggregate_views(&scene.omega, &ev, &LiftOptions::default())
        .expect("aggregate")
        .0
}
