//! Shared harness of the ground-truth accuracy tests and `cargo xtask lab field-table`: a synth
//! case's hair surface Ω, per-view evidence from a cue, and the mean unoriented angle between
//! the vertex directions and the GT tangents.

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
    field_from_images_with(
        scene,
        rendered,
        images,
        prep,
        orient,
        &LiftOptions::default(),
    )
}

/// [`field_from_images`] with explicit lifting options.
pub fn field_from_images_with(
    scene: &Scene,
    rendered: &[Rendered],
    images: &[Option<ImageF32>],
    prep: Prep,
    orient: &OrientationOptions,
    lift: &LiftOptions,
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
    aggregate(scene, keep.iter().map(|(r, o)| (*r, o)), lift)
}

/// Lifts and aggregates per-view 2D orientations `(view, its orientation)` onto Ω.
fn aggregate<'a>(
    scene: &Scene,
    views: impl Iterator<Item = (&'a Rendered, &'a hair_field::Orientation2d)>,
    lift: &LiftOptions,
) -> VertexField {
    let ev: Vec<ViewEvidence> = views
        .map(|(r, o)| ViewEvidence {
            name: &r.view.name,
            camera: &r.view.camera,
            gbuffer: &r.g,
            orientation: o,
        })
        .collect();
    aggregate_views(&scene.omega, &ev, lift)
        .expect("aggregate")
        .0
}

/// Default "outer layer" distance of [`score`]: vertices whose nearest GT point is farther than
/// this are left out of the `outer_*` means (they lie on envelope surface that no strand runs
/// along: the dilation's rim, filled gaps between locks).
///
/// # Units
/// Metres.
pub const OUTER_DISTANCE: f32 = 0.005;

/// Accuracy of a field over its observed vertices, in degrees (unoriented angles `acos |d·t|`).
///
/// For an observed vertex `v` with direction `d`, unit normal `n` (area-weighted vertex normal
/// of Ω) and nearest GT strand point with unit tangent `t` at distance `δ`:
/// - `raw`: `acos |d·t|` (the metric, the tangent as it is);
/// - `plane`: `acos |d·t̂|` with `t̂ = normalize(t − (t·n) n)`, the tangent projected onto the
///   vertex's tangent plane: what a surface direction field can represent at all (strands
///   cross the smoothed, dilated envelope at an angle, see the oracle);
/// - `outer_*`: the same over the observed vertices with `δ ≤ max_distance` only (the outer
///   layer of strands the envelope wraps);
/// - `coarse`: `acos |d·ĉ|`, `ĉ` = the coarse-grained GT ([`Reference::coarse`] at
///   [`hair_synth::GT_FIELD_RADIUS`], 5 mm: GT tangents averaged over a ball, the voxel-scale
///   GT of orientation fields) `orientation` (oriented mean, then sign-folded) projected onto
///   the tangent plane, over the outer layer; `coarse_dir` the same with its unoriented
///   `direction` (principal eigenvector of the mean `t tᵀ`; across a curl where the tangents
///   spread past 54.7° about the flow, see [`hair_synth::CoarseGt::direction`]). Where
///   strands interleave (helical curls with a random phase per strand, bun coils) the nearest
///   strand's tangent is not a field; the coarse one is what a direction field can represent.
#[derive(Clone, Copy, Debug)]
pub struct Score {
    /// Mean raw angle over all observed vertices.
    pub mean_deg: f64,
    /// Median raw angle over all observed vertices.
    pub median_deg: f64,
    /// Mean tangent-plane angle over all observed vertices.
    pub plane_mean_deg: f64,
    /// Mean raw angle over the outer layer.
    pub outer_raw_deg: f64,
    /// Mean tangent-plane angle over the outer layer (the headline metric).
    pub outer_plane_deg: f64,
    /// Mean tangent-plane angle to the coarse-grained GT orientation over the outer layer.
    pub coarse_deg: f64,
    /// Mean tangent-plane angle to the coarse-grained GT direction over the outer layer.
    pub coarse_dir_deg: f64,
    /// Observed vertices in the outer layer.
    pub outer: usize,
    /// Observed vertices scored.
    pub observed: usize,
    /// Vertices of Ω.
    pub vertices: usize,
}

/// Scores `field` on Ω against `reference` with the outer layer at [`OUTER_DISTANCE`].
pub fn score(omega: &TriMesh, field: &VertexField, reference: &Reference) -> Score {
    score_within(omega, field, reference, OUTER_DISTANCE)
}

/// The GT at each vertex of Ω, computed once per case and shared by the scores of every cue.
pub struct VertexGt {
    /// Area-weighted unit vertex normals of Ω.
    pub normals: Vec<Vec3>,
    /// Nearest GT point's `(tangent, distance)` per vertex.
    pub nearest: Vec<Option<(Vec3, f32)>>,
    /// Coarse-grained GT `(orientation, direction)` at [`hair_synth::GT_FIELD_RADIUS`] per
    /// vertex within `max_distance` of a GT point (`None` elsewhere or where the oriented
    /// tangents cancel).
    pub coarse: Vec<Option<(Vec3, Vec3)>>,
    /// The outer layer's distance.
    ///
    /// # Units
    /// Metres.
    pub max_distance: f32,
}

/// The GT at every vertex of Ω with the outer layer at `max_distance` metres.
pub fn vertex_gt(omega: &TriMesh, reference: &Reference, max_distance: f32) -> VertexGt {
    use rayon::prelude::*;
    let normals = hair_mesh::differential::vertex_normals(omega);
    type PerVertex = (Option<(Vec3, f32)>, Option<(Vec3, Vec3)>);
    let per: Vec<PerVertex> = omega
        .positions()
        .par_iter()
        .map(|p| {
            let Some(s) = reference.nearest(*p) else {
                return (None, None);
            };
            let coarse = (s.distance <= max_distance)
                .then(|| reference.coarse(*p, hair_synth::GT_FIELD_RADIUS))
                .flatten()
                .filter(|c| c.orientation != Vec3::ZERO)
                .map(|c| (c.orientation, c.direction));
            (Some((s.tangent, s.distance)), coarse)
        })
        .collect();
    let (nearest, coarse) = per.into_iter().unzip();
    VertexGt {
        normals,
        nearest,
        coarse,
        max_distance,
    }
}

/// Scores `field` on Ω against `reference`; the outer layer is `δ ≤ max_distance` metres.
pub fn score_within(
    omega: &TriMesh,
    field: &VertexField,
    reference: &Reference,
    max_distance: f32,
) -> Score {
    score_gt(field, &vertex_gt(omega, reference, max_distance))
}

/// Scores `field` against the per-vertex GT `gt` (see [`Score`]).
pub fn score_gt(field: &VertexField, gt: &VertexGt) -> Score {
    let ang = |a: Vec3, b: Vec3| {
        f64::from(a.normalize_or_zero().dot(b.normalize_or_zero()).abs())
            .min(1.0)
            .acos()
            .to_degrees()
    };
    let plane = |t: Vec3, n: Vec3| t - t.dot(n) * n;
    // (raw, plane, outer, coarse orientation, coarse direction); coarse NaN where undefined.
    let pairs: Vec<(f64, f64, bool, f64, f64)> = (0..gt.nearest.len())
        .filter(|i| field.observed[*i])
        .filter_map(|i| {
            let (t, dist) = gt.nearest[i]?;
            let d = field.directions[i];
            let n = gt.normals[i];
            let outer = dist <= gt.max_distance;
            let (co, cd) = match gt.coarse[i] {
                Some((o, c)) if outer => (ang(d, plane(o, n)), ang(d, plane(c, n))),
                _ => (f64::NAN, f64::NAN),
            };
            Some((ang(d, t), ang(d, plane(t, n)), outer, co, cd))
        })
        .collect();
    let mut a: Vec<f64> = pairs.iter().map(|p| p.0).collect();
    a.sort_by(f64::total_cmp);
    let n = a.len();
    let mean = |v: &mut dyn Iterator<Item = f64>| {
        let (s, k) = v.fold((0.0, 0usize), |(s, k), x| (s + x, k + 1));
        if k > 0 { s / k as f64 } else { f64::NAN }
    };
    Score {
        mean_deg: mean(&mut a.iter().copied()),
        median_deg: if n > 0 { a[n / 2] } else { f64::NAN },
        plane_mean_deg: mean(&mut pairs.iter().map(|p| p.1)),
        outer_raw_deg: mean(&mut pairs.iter().filter(|p| p.2).map(|p| p.0)),
        outer_plane_deg: mean(&mut pairs.iter().filter(|p| p.2).map(|p| p.1)),
        coarse_deg: mean(&mut pairs.iter().filter(|p| p.2 && !p.3.is_nan()).map(|p| p.3)),
        coarse_dir_deg: mean(&mut pairs.iter().filter(|p| p.2 && !p.4.is_nan()).map(|p| p.4)),
        outer: pairs.iter().filter(|p| p.2).count(),
        observed: n,
        vertices: gt.nearest.len(),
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
    field_from_orientations_with(scene, rendered, orient, &LiftOptions::default())
}

/// [`field_from_orientations`] with explicit lifting options.
pub fn field_from_orientations_with(
    scene: &Scene,
    rendered: &[Rendered],
    orient: &[hair_field::Orientation2d],
    lift: &LiftOptions,
) -> VertexField {
    aggregate(scene, rendered.iter().zip(orient), lift)
}

/// Per-view images of one cue (`None`: the view has no image).
pub type Images = Vec<Option<ImageF32>>;

/// A case's inputs for the field: Ω and the scene, rendered views, the reference, the gray
/// (perfect guidance) and render images, and the degraded gray sets `(kind, images)`.
pub struct CaseInputs {
    /// Ω and the scene.
    pub scene: Scene,
    /// G-buffers per view.
    pub rendered: Vec<Rendered>,
    /// The GT.
    pub reference: Reference,
    /// Perfect guidance per view.
    pub gray: Images,
    /// Untextured renders per view.
    pub renders: Images,
    /// Degraded gray sets.
    pub degraded: Vec<(&'static str, Images)>,
    /// The GT per vertex of Ω (outer layer at [`OUTER_DISTANCE`]).
    pub gt: VertexGt,
    /// The case's style, its parameters and seed (what [`regenerated_gray`] needs).
    pub case: (hair_synth::Style, hair_synth::StyleParams, u64),
}

impl CaseInputs {
    /// [`score`] of `field` with the case's cached per-vertex GT.
    pub fn score(&self, field: &VertexField) -> Score {
        score_gt(field, &self.gt)
    }
}

/// The degraded kinds that change the gray images.
pub const DEGRADED_KINDS: [&str; 3] = ["blur_noise", "wrong_orientation", "missing_view"];

/// The degraded gray sets of a case (`hair_synth::render::degraded_sets`, the kinds of
/// [`DEGRADED_KINDS`] in its order) as `(kind, images)`, the images in the order of `views`
/// (`None` where a set has no image of a view).
pub fn degraded_gray(case: &hair_synth::SynthCase, views: &[View]) -> Vec<(&'static str, Images)> {
    let mut degraded = Vec::new();
    for (kind, set) in hair_synth::render::degraded_sets(case) {
        let Some(kind) = DEGRADED_KINDS.iter().find(|k| **k == kind) else {
            continue; // the other kinds leave the gray images untouched
        };
        let imgs: Images = views
            .iter()
            .map(|v| {
                set.iter()
                    .find(|d| d.view.name == v.name)
                    .map(|d| luma(&d.gray))
            })
            .collect();
        degraded.push((*kind, imgs));
    }
    degraded
}

/// Inputs of a generated case (degraded sets from `hair_synth::render::degraded_sets`).
pub fn generated_inputs(case: &hair_synth::SynthCase) -> CaseInputs {
    let views: Vec<_> = case.views.iter().map(|v| v.view.clone()).collect();
    let guidance = Guidance {
        gray: case.views.iter().map(|v| Some(luma(&v.gray))).collect(),
        renders: case.views.iter().map(|v| Some(luma(&v.render))).collect(),
        degraded: degraded_gray(case, &views),
    };
    CaseInputs::assemble(
        &case.full,
        &views,
        Reference::from_case(case),
        guidance,
        (case.style, case.params.clone(), case.seed),
    )
}

/// A case's guidance images per view: `gray`, `render`, and each degraded gray set.
struct Guidance {
    gray: Images,
    renders: Images,
    degraded: Vec<(&'static str, Images)>,
}

impl CaseInputs {
    /// Ω and the render scene split from `full`, rendered from `views`, with the GT per Ω
    /// vertex.
    fn assemble(
        full: &TriMesh,
        views: &[View],
        reference: Reference,
        guidance: Guidance,
        case: (hair_synth::Style, hair_synth::StyleParams, u64),
    ) -> CaseInputs {
        let scene = split_hair(full);
        let rendered = render(&scene, views);
        let gt = vertex_gt(&scene.omega, &reference, OUTER_DISTANCE);
        CaseInputs {
            scene,
            rendered,
            reference,
            gray: guidance.gray,
            renders: guidance.renders,
            degraded: guidance.degraded,
            gt,
            case,
        }
    }
}

/// Inputs of a case folder written by `hair_synth::write_case` (`full.glb`, `gt.*`, `views/`,
/// `degraded/<kind>/` where present), read as the pipeline reads them.
pub fn folder_inputs(dir: &std::path::Path) -> CaseInputs {
    use hair_render::{ViewImageKind, ViewsDir};
    let (full, _) =
        hair_mesh::io::read_mesh(&dir.join("full.glb"), Validation::Strict).expect("full.glb");
    let reference = Reference::load(dir).expect("gt");
    let vd = ViewsDir::open(&dir.join("views")).expect("views");
    let views = vd.views().to_vec();
    let read = |vd: &ViewsDir, kind| -> Images {
        views
            .iter()
            .map(|v| {
                let i = vd.views().iter().position(|w| w.name == v.name)?;
                hair_field::read_guidance(vd, i, kind).expect("read guidance")
            })
            .collect()
    };
    let gray = read(&vd, ViewImageKind::Gray);
    let renders = read(&vd, ViewImageKind::Render);
    let mut degraded = Vec::new();
    for kind in DEGRADED_KINDS {
        let d = dir.join("degraded").join(kind);
        if let Ok(dv) = ViewsDir::open(&d) {
            degraded.push((kind, read(&dv, ViewImageKind::Gray)));
        }
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("gt.json")).expect("gt.json"))
            .expect("gt.json is JSON");
    let style = json["style"]
        .as_str()
        .and_then(hair_synth::Style::from_name)
        .expect("gt.json style");
    let params: hair_synth::StyleParams =
        serde_json::from_value(json["params"].clone()).expect("gt.json params");
    let seed = json["seed"].as_u64().expect("gt.json seed");
    let guidance = Guidance {
        gray,
        renders,
        degraded,
    };
    CaseInputs::assemble(&full, &views, reference, guidance, (style, params, seed))
}

/// The perfect gray images of a case redrawn from its GT with
/// `hair_synth::render::gray_image_top(top, window)` (`top` metres, `window` pixels), and the
/// degraded gray sets derived from them by `hair_synth::render::degraded_sets` (same seed):
/// `(gray, degraded)` in the layout of [`CaseInputs`]. For case folders written before the
/// current gray (the full-size data under target/synth) and for sweeps of the top layer.
pub fn regenerated_gray(
    c: &CaseInputs,
    top: f32,
    window: usize,
) -> (Images, Vec<(&'static str, Images)>) {
    use rayon::prelude::*;
    let groom = c.reference.groom();
    let strands = (groom.points(), groom.offsets());
    let (style, params, seed) = c.case.clone();
    let grays: Vec<image::RgbImage> = c
        .rendered
        .par_iter()
        .map(|r| {
            hair_synth::render::gray_image_top(
                &strands,
                &r.view.camera,
                &r.g,
                &r.mask,
                seed,
                top,
                window,
            )
            .expect("gray")
        })
        .collect();
    let views: Vec<hair_synth::ViewImages> = c
        .rendered
        .iter()
        .zip(&grays)
        .map(|(r, g)| hair_synth::ViewImages {
            view: r.view.clone(),
            render: g.clone(),
            gray: g.clone(),
            parting: g.clone(),
            constrained: g.clone(),
            hair_mask: r.mask.clone(),
            constrained_mask: vec![false; r.mask.len()],
            parting_pixels: Vec::new(),
        })
        .collect();
    let case = hair_synth::SynthCase {
        style,
        params,
        seed,
        groom: groom.clone(),
        regions: Vec::new(),
        tie_index: Vec::new(),
        phase: Vec::new(),
        parting: None,
        full: c.scene.scene.clone(),
        envelope: None,
        views,
        write_degraded: true,
    };
    let gray: Images = grays.iter().map(|g| Some(luma(g))).collect();
    let views: Vec<View> = c.rendered.iter().map(|r| r.view.clone()).collect();
    (gray, degraded_gray(&case, &views))
}

/// The fields of a case's guidance: `oracle`, `gray` and each degraded kind (in this order),
/// with the given estimator and lifting options.
pub fn guidance_fields(
    c: &CaseInputs,
    orient: &OrientationOptions,
    lift: &LiftOptions,
) -> Vec<(&'static str, VertexField)> {
    let oracle: Vec<_> = c
        .rendered
        .iter()
        .map(|r| oracle_orientation(&c.scene, r, &c.reference))
        .collect();
    let mut out = vec![(
        "oracle",
        field_from_orientations_with(&c.scene, &c.rendered, &oracle, lift),
    )];
    out.push((
        "gray",
        field_from_images_with(&c.scene, &c.rendered, &c.gray, Prep::Direct, orient, lift),
    ));
    for (k, imgs) in &c.degraded {
        out.push((
            k,
            field_from_images_with(&c.scene, &c.rendered, imgs, Prep::Direct, orient, lift),
        ));
    }
    out
}

/// The field of every cue of a case: [`guidance_fields`], then the classical `dog` and
/// `curvature` (in this order), with the given estimator and lifting options.
pub fn cue_fields(
    c: &CaseInputs,
    orient: &OrientationOptions,
    lift: &LiftOptions,
) -> Vec<(&'static str, VertexField)> {
    let mut out = guidance_fields(c, orient, lift);
    out.push((
        "dog",
        field_from_images_with(&c.scene, &c.rendered, &c.renders, Prep::Dog, orient, lift),
    ));
    out.push(("curvature", hair_field::curvature_field(&c.scene.omega)));
    out
}
