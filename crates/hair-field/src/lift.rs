//! Lifting 2D pixel directions onto the hair surface and aggregating them per vertex.
//!
//! Paper §"Direction Projection": for each hair pixel, the camera ray `l` hits the hair mesh at
//! `x` on a face with normal `n`; the image direction, taken as a world vector `d_world` in the
//! camera's image plane, is projected onto the face's tangent plane *along the ray*:
//!
//! `d_proj = d_world − (d_world·n)/(l·n) · l`
//!
//! (to first order, moving along `d_proj` on the surface moves the pixel along the image
//! direction). Each vertex then takes the inverse-distance-weighted mean of `d dᵀ` over the
//! projected samples on its adjacent faces, across all views:
//!
//! `M_v = Σᵢ wᵢ dᵢdᵢᵀ / Σᵢ wᵢ`,  `wᵢ = cᵢ / (‖xᵢ − v‖ + ε)`
//!
//! with `cᵢ` the pixel's coherence (our addition: confidence weighting). Further additions, all
//! configurable in [`LiftOptions`] (docs/decisions/007-lift-consensus.md):
//!
//! - **balanced views** (default on, [`LiftOptions::balance_views`]): each view `j` first forms
//!   its own mean `T_j` at the vertex (weights `wᵢ` as above, weight sum `W_j`, `n_j` samples);
//!   the views then vote with `α_j = W_j/(n_j + n₀)`, so a view that sees a face frontally with
//!   many pixels does not outvote two oblique views that agree.
//! - **robust re-weighting** (Cauchy, iteratively re-weighted): with the current consensus
//!   direction `e`, view `j` keeps the factor `r_j = 1/(1 + (1 − eᵀT_j e)/s²)` (`1 − eᵀT_j e` =
//!   the part of the view's tensor off `e`; sin² of the angle for a single `d dᵀ`; `s` =
//!   [`LiftOptions::robust_scale`]). `robust_iterations − 1` re-weighted votes find `e`; the
//!   final tensor is `Σ W_j r_j² T_j / Σ W_j r_j²`: the views that agree with the consensus,
//!   weighted like the plain pooled mean. With clean guidance every `r_j ≈ 1` and this is the
//!   pooled mean; where a view's guidance is locally wrong (rotated patches, occluder edges) it
//!   is dropped instead of averaging the tensor to isotropy. With `balance_views = false` the
//!   same Cauchy factor acts per sample on the pooled mean.
//! - **incidence weight**: `wᵢ = cᵢ |lᵢ·nᵢ|^p / (‖xᵢ − v‖ + ε)`. The lift divides by `l·n`, so
//!   a 2D error is amplified by up to `1/|l·n|` on obliquely seen faces; those samples can
//!   count less (default `p = 0`: off, see [`DEFAULT_INCIDENCE_POWER`]).
//!
//! - **spatial consensus** (default σ 20 mm, [`LiftOptions::spatial_sigma`]): where the views
//!   at a vertex disagree and none is a clear majority (two views, one wrong), their own
//!   consensus cannot tell which is right. The per-vertex result is blurred in space (anisotropy-
//!   weighted `d dᵀ`, Gaussian σ, on a grid of σ/2 voxels) and each vertex's views are then
//!   re-weighted against that neighbourhood's direction instead of their own mean: the view that
//!   continues the surrounding field wins. A guidance error smaller than σ (a mis-drawn patch)
//!   is outvoted by the field around it; one view alone at a vertex is kept as it is.
//! - **tangent projection and smoothing** (default on, 3 rings: [`LiftOptions::tangent_projection`],
//!   [`LiftOptions::smooth_rings`]): every sample lies in its face's tangent plane, but a vertex
//!   averages faces with different normals, so its tensor leans out of the surface; it is
//!   projected onto the vertex's tangent plane (`P M P`, `P = I − n nᵀ`) after each of a few
//!   Jacobi steps that add the observed edge neighbours' tensors (the per-vertex noise of sparse
//!   guidance averages out over a few rings).
//!
//! Samples are produced in one parallel pass over pixels per view and scattered to the three
//! corners of their face (no per-vertex search); views are accumulated in parallel, and each
//! vertex combines its views' votes independently (in parallel, deterministic).

use glam::Vec3;
use hair_mesh::{Sym3, TriMesh};
use hair_render::{Camera, GBuffer, NO_FACE};
use rayon::prelude::*;

use crate::FieldError;
use crate::orient2d::Orientation2d;

/// Default minimum `|l·n|` (cosine of the incidence angle): grazing pixels are skipped.
pub const DEFAULT_MIN_COS_INCIDENCE: f32 = 0.15;
/// Default minimum pixel coherence.
pub const DEFAULT_MIN_COHERENCE: f32 = 0.05;
/// Default IDW distance offset ε (metres).
pub const DEFAULT_IDW_EPSILON: f32 = 5e-4;
/// Default exponent `p` of the incidence weight `|l·n|^p` (0 = no incidence weighting;
/// docs/decisions/007-lift-consensus.md).
pub const DEFAULT_INCIDENCE_POWER: f32 = 0.0;
/// Default number of robust re-weighting iterations (0 = the plain weighted mean).
pub const DEFAULT_ROBUST_ITERATIONS: usize = 2;
/// Default of [`LiftOptions::balance_views`].
pub const DEFAULT_BALANCE_VIEWS: bool = true;
/// Default sample count `n₀` at which a view's vote at a vertex reaches half its weight (see
/// [`LiftOptions::balance_views`]).
pub const DEFAULT_VIEW_SATURATION: f32 = 4.0;
/// Default scale `s` of the robust (Cauchy) weight, as the sine of an angle: a sample (or a
/// view's tensor) at `asin(s)` = 30° from the vertex direction keeps half its weight.
pub const DEFAULT_ROBUST_SCALE: f32 = 0.5;

/// Default σ of the spatial consensus ([`LiftOptions::spatial_sigma`], metres; 0 = off):
/// 20 mm (docs/decisions/007-lift-consensus.md).
pub const DEFAULT_SPATIAL_SIGMA: f32 = 0.02;
/// Default of [`LiftOptions::tangent_projection`].
pub const DEFAULT_TANGENT_PROJECTION: bool = true;
/// Default of [`LiftOptions::smooth_rings`]: 3 Jacobi steps (docs/decisions/007-lift-consensus.md).
pub const DEFAULT_SMOOTH_RINGS: usize = 3;

/// Options of [`aggregate_views`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
#[non_exhaustive]
pub struct LiftOptions {
    /// Skip pixels with `|l·n|` below this (default [`DEFAULT_MIN_COS_INCIDENCE`]).
    pub min_cos_incidence: f32,
    /// Skip pixels with coherence below this (default [`DEFAULT_MIN_COHERENCE`]).
    pub min_coherence: f32,
    /// ε of the inverse-distance weight.
    ///
    /// # Units
    /// Metres (default [`DEFAULT_IDW_EPSILON`]).
    pub idw_epsilon: f32,
    /// Exponent `p` of the incidence weight `|l·n|^p` (default [`DEFAULT_INCIDENCE_POWER`];
    /// 0 disables it).
    pub incidence_power: f32,
    /// Robust re-weighting iterations (default [`DEFAULT_ROBUST_ITERATIONS`]; 0 = plain mean).
    pub robust_iterations: usize,
    /// Scale of the robust weight, the sine of an angle in `(0, 1]` (default
    /// [`DEFAULT_ROBUST_SCALE`]).
    pub robust_scale: f32,
    /// Balance the views (default [`DEFAULT_BALANCE_VIEWS`]): each view first forms its own
    /// mean tensor `T_j` at the vertex, and the vertex tensor is the mean of the views' tensors
    /// weighted by `α_j = W_j/(n_j + n₀)` (`W_j` = the view's weight sum there, `n_j` its sample
    /// count, `n₀` = [`LiftOptions::view_saturation`]): a view that sees a face frontally, with many
    /// pixels, does not outvote two oblique views that agree. The robust re-weighting then
    /// acts per view (`r_j = 1/(1 + (1 − eᵀT_j e)/s²)`): `robust_iterations − 1` re-weighted
    /// votes find the consensus `e`, and the final tensor is `Σ W_j r_j² T_j / Σ W_j r_j²` (the
    /// views that agree with the consensus, weighted like the pooled mean: with clean guidance
    /// that is the pooled mean). `false`: one pooled mean over all samples.
    pub balance_views: bool,
    /// `n₀` of the view votes, in samples (default [`DEFAULT_VIEW_SATURATION`]; large values
    /// approach the pooled mean).
    pub view_saturation: f32,
    /// Spatial consensus (0 = off; default [`DEFAULT_SPATIAL_SIGMA`]): the per-vertex result is
    /// blurred in space with a Gaussian of this σ, and each vertex's views are re-weighted
    /// against that neighbourhood consensus instead of their own mean, so that where two views
    /// disagree the one that continues the surrounding field wins.
    ///
    /// Acts with `balance_views` only (the pooled mean re-weights per sample).
    ///
    /// # Units
    /// Metres.
    pub spatial_sigma: f32,
    /// Project each vertex's tensor onto the vertex's tangent plane, `P M P` with
    /// `P = I − n nᵀ` (`n` = area-weighted vertex normal), and trace-normalise (default
    /// [`DEFAULT_TANGENT_PROJECTION`]). Every sample lies in its face's tangent plane, but a
    /// vertex averages the samples of faces with different normals, so without this its
    /// direction leans out of the surface by the faces' spread.
    pub tangent_projection: bool,
    /// Smoothing rings (default [`DEFAULT_SMOOTH_RINGS`]; 0 = off): this many Jacobi steps in
    /// which an observed vertex's tensor becomes the sum of its own and its observed edge
    /// neighbours' (then projected as [`LiftOptions::tangent_projection`] says, and
    /// trace-normalised). Unobserved vertices stay unobserved.
    pub smooth_rings: usize,
}

impl Default for LiftOptions {
    fn default() -> Self {
        LiftOptions {
            min_cos_incidence: DEFAULT_MIN_COS_INCIDENCE,
            min_coherence: DEFAULT_MIN_COHERENCE,
            idw_epsilon: DEFAULT_IDW_EPSILON,
            incidence_power: DEFAULT_INCIDENCE_POWER,
            robust_iterations: DEFAULT_ROBUST_ITERATIONS,
            robust_scale: DEFAULT_ROBUST_SCALE,
            balance_views: DEFAULT_BALANCE_VIEWS,
            view_saturation: DEFAULT_VIEW_SATURATION,
            spatial_sigma: DEFAULT_SPATIAL_SIGMA,
            tangent_projection: DEFAULT_TANGENT_PROJECTION,
            smooth_rings: DEFAULT_SMOOTH_RINGS,
        }
    }
}

impl LiftOptions {
    /// Sets the minimum `|l·n|`.
    pub fn with_min_cos_incidence(mut self, v: f32) -> Self {
        self.min_cos_incidence = v;
        self
    }
    /// Sets the minimum coherence.
    pub fn with_min_coherence(mut self, v: f32) -> Self {
        self.min_coherence = v;
        self
    }
    /// Sets ε of the inverse-distance weight (metres).
    pub fn with_idw_epsilon(mut self, v: f32) -> Self {
        self.idw_epsilon = v;
        self
    }
    /// Sets the incidence weight exponent.
    pub fn with_incidence_power(mut self, p: f32) -> Self {
        self.incidence_power = p;
        self
    }
    /// Sets the robust re-weighting iterations.
    pub fn with_robust_iterations(mut self, n: usize) -> Self {
        self.robust_iterations = n;
        self
    }
    /// Sets view balancing.
    pub fn with_balance_views(mut self, on: bool) -> Self {
        self.balance_views = on;
        self
    }
    /// Sets `n₀` of the view votes (samples).
    pub fn with_view_saturation(mut self, n0: f32) -> Self {
        self.view_saturation = n0;
        self
    }
    /// Sets σ of the spatial consensus (metres; 0 = off).
    pub fn with_spatial_sigma(mut self, sigma: f32) -> Self {
        self.spatial_sigma = sigma;
        self
    }
    /// Sets the projection of the vertex tensors onto the tangent planes.
    pub fn with_tangent_projection(mut self, on: bool) -> Self {
        self.tangent_projection = on;
        self
    }
    /// Sets the smoothing rings.
    pub fn with_smooth_rings(mut self, rings: usize) -> Self {
        self.smooth_rings = rings;
        self
    }
    /// Sets the robust scale (sine of an angle).
    pub fn with_robust_scale(mut self, s: f32) -> Self {
        self.robust_scale = s;
        self
    }
}

/// One view's evidence: its camera, its G-buffer (face ids index the hair mesh; ids at or past
/// the mesh's face count are occluders such as the bust and are ignored) and its 2D field.
#[derive(Clone, Copy, Debug)]
pub struct ViewEvidence<'a> {
    /// View name (for diagnostics).
    pub name: &'a str,
    /// The camera.
    pub camera: &'a Camera,
    /// Its G-buffer.
    pub gbuffer: &'a GBuffer,
    /// The 2D orientation of its guidance image.
    pub orientation: &'a Orientation2d,
}

/// Per-vertex direction field of the hair mesh.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct VertexField {
    /// Mean tensor `Σ w d dᵀ / Σ w` (trace 1 where observed, zero elsewhere).
    pub tensors: Vec<Sym3>,
    /// Principal direction (canonical sign; zero where unobserved).
    pub directions: Vec<Vec3>,
    /// Anisotropy `(λ₁−λ₂)/(λ₁+λ₂)` of the mean tensor in `[0, 1]`: how much the samples agree.
    pub confidence: Vec<f32>,
    /// True where at least one sample landed.
    pub observed: Vec<bool>,
    /// Number of samples per vertex.
    pub samples: Vec<u32>,
}

impl VertexField {
    /// Builds a field from tensors (already normalised or not; they are trace-normalised).
    pub fn from_tensors(tensors: Vec<Sym3>, samples: Vec<u32>) -> VertexField {
        // Per vertex independently (eigen-decompositions in parallel; deterministic).
        let per: Vec<(Sym3, Vec3, f32, bool)> = tensors
            .into_par_iter()
            .zip(samples.par_iter())
            .with_min_len(4096)
            .map(|(t, &n)| {
                let t = t.normalized_trace();
                let observed = n > 0 && t != Sym3::ZERO;
                if observed {
                    let (d, c) = principal_fast(&t);
                    (t, d, c, true)
                } else {
                    (Sym3::ZERO, Vec3::ZERO, 0.0, false)
                }
            })
            .collect();
        let mut samples = samples;
        samples.truncate(per.len());
        let mut out = VertexField {
            tensors: Vec::with_capacity(per.len()),
            directions: Vec::with_capacity(per.len()),
            confidence: Vec::with_capacity(per.len()),
            observed: Vec::with_capacity(per.len()),
            samples,
        };
        for (t, d, c, o) in per {
            out.tensors.push(t);
            out.directions.push(d);
            out.confidence.push(c);
            out.observed.push(o);
        }
        out
    }

    /// Number of observed vertices.
    pub fn observed_count(&self) -> usize {
        self.observed.iter().filter(|o| **o).count()
    }
}

/// [`Sym3::principal`] in closed form (about 10× cheaper than the iterative eigen solver; the
/// aggregation calls it once per observed vertex): eigenvalues of the symmetric 3×3 matrix by
/// the trigonometric method (f64), the principal eigenvector as the largest cross product of
/// two rows of `M − λ₁I`. Falls back to [`Sym3::principal`] where the principal eigenvalue is
/// (nearly) repeated and that vector is ill-conditioned.
pub fn principal_fast(t: &Sym3) -> (Vec3, f32) {
    let [a, d, f, b, c, e] = t.0.map(f64::from); // xx yy zz xy xz yz
    let p1 = b * b + c * c + e * e;
    let q = (a + d + f) / 3.0;
    let p2 = (a - q).powi(2) + (d - q).powi(2) + (f - q).powi(2) + 2.0 * p1;
    let p = (p2 / 6.0).sqrt();
    if p.is_nan() || p <= 1e-12 * q.abs().max(1e-30) {
        return t.principal();
    }
    // B = (A − qI)/p, r = det(B)/2.
    let (ba, bd, bf, bb, bc, be) = ((a - q) / p, (d - q) / p, (f - q) / p, b / p, c / p, e / p);
    let det = ba * (bd * bf - be * be) - bb * (bb * bf - be * bc) + bc * (bb * be - bd * bc);
    let phi = (det / 2.0).clamp(-1.0, 1.0).acos() / 3.0;
    let l1 = q + 2.0 * p * phi.cos();
    let l3 = q + 2.0 * p * (phi + 2.0 * std::f64::consts::PI / 3.0).cos();
    let l2 = 3.0 * q - l1 - l3;
    if l1 - l2 < 1e-6 * l1.abs().max(1e-30) {
        return t.principal();
    }
    let r0 = glam::DVec3::new(a - l1, b, c);
    let r1 = glam::DVec3::new(b, d - l1, e);
    let r2 = glam::DVec3::new(c, e, f - l1);
    let best = [r0.cross(r1), r0.cross(r2), r1.cross(r2)]
        .into_iter()
        .max_by(|x, y| x.length_squared().total_cmp(&y.length_squared()))
        .expect("three candidates");
    let scale = (l1 - l2) * (l1 - l3).abs().max(l1 - l2);
    let len2 = best.length_squared();
    if len2.is_nan() || len2 <= 1e-12 * scale * scale {
        return t.principal();
    }
    let v = best.normalize().as_vec3();
    let (l1p, l2p) = (l1.max(0.0), l2.max(0.0));
    let conf = if l1p + l2p > 0.0 {
        ((l1p - l2p) / (l1p + l2p)) as f32
    } else {
        0.0
    };
    (hair_mesh::tensor::canonical_sign(v), conf.clamp(0.0, 1.0))
}

/// What happened to one view's pixels.
#[derive(Clone, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct ViewStats {
    /// View name.
    pub name: String,
    /// Pixels covering a hair-mesh face.
    pub hair_pixels: usize,
    /// Pixels lifted and aggregated.
    pub used: usize,
    /// Pixels skipped as grazing.
    pub grazing: usize,
    /// Pixels skipped for low coherence.
    pub low_coherence: usize,
}

/// Diagnostics of [`aggregate_views`].
#[derive(Clone, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct LiftDiagnostics {
    /// One entry per view.
    pub views: Vec<ViewStats>,
    /// Vertices with at least one sample.
    pub observed_vertices: usize,
}

/// Lifts the image direction `(dx, dy)` (pixels, x right, y down) seen at surface point `x` with
/// face normal `n` to a unit tangent direction, or `None` when grazing (`|l·n| < min_cos`).
pub fn lift_direction(
    camera: &Camera,
    x: Vec3,
    n: Vec3,
    d2: [f32; 2],
    min_cos: f32,
) -> Option<Vec3> {
    let l = (x - camera.position()).normalize_or_zero();
    let n = n.normalize_or_zero();
    let ln = l.dot(n);
    if ln.abs() < min_cos.max(1e-6) {
        return None;
    }
    let axes = camera.world_from_camera.matrix3;
    let d_world = Vec3::from(axes.x_axis) * (d2[0] / camera.fx)
        + Vec3::from(axes.y_axis) * (d2[1] / camera.fy);
    let d = d_world - (d_world.dot(n) / ln) * l;
    let d = d.normalize_or_zero();
    (d != Vec3::ZERO).then_some(d)
}

/// One lifted pixel: its face, unit tangent direction and its weight at each face corner.
#[derive(Clone, Copy)]
struct Sample {
    face: u32,
    d: Vec3,
    w: [f32; 3],
}

/// Scatters `samples` into per-vertex `(Σ w d dᵀ, Σ w, count)`; with `dirs`, each weight is
/// multiplied by the Cauchy factor `1/(1 + (1 − (d·e)²)/s²)` of the corner's direction `e`.
fn scatter(
    tris: &[[u32; 3]],
    n_vertices: usize,
    samples: &[Sample],
    robust: Option<(&[Vec3], f32)>,
) -> (Vec<[f64; 6]>, Vec<f64>, Vec<u32>) {
    let mut acc = vec![[0.0f64; 6]; n_vertices];
    let mut wsum = vec![0.0f64; n_vertices];
    let mut count = vec![0u32; n_vertices];
    for s in samples {
        let m = Sym3::from_direction(s.d).0;
        for (&k, &w) in tris[s.face as usize].iter().zip(&s.w) {
            let k = k as usize;
            let mut w = f64::from(w);
            if let Some((dirs, scale)) = robust {
                let e = dirs[k];
                if e != Vec3::ZERO {
                    let c = f64::from(s.d.dot(e));
                    let sin2 = (1.0 - c * c).max(0.0);
                    w /= 1.0 + sin2 / f64::from(scale * scale);
                }
            }
            for (a, mv) in acc[k].iter_mut().zip(m) {
                *a += w * f64::from(mv);
            }
            wsum[k] += w;
            count[k] += 1;
        }
    }
    (acc, wsum, count)
}

fn mean_tensors(acc: &[[f64; 6]], wsum: &[f64]) -> Vec<Sym3> {
    acc.iter()
        .zip(wsum)
        .map(|(a, w)| {
            if *w > 0.0 {
                Sym3(a.map(|v| (v / w) as f32))
            } else {
                Sym3::ZERO
            }
        })
        .collect()
}

/// Lifts every usable hair pixel of every view and aggregates per vertex (see the module docs:
/// weighted mean of `d dᵀ`, then `robust_iterations` Cauchy re-weightings).
/// Views whose buffers disagree in size are an error naming the view; out-of-range options
/// are [`FieldError::InvalidOption`].
pub fn aggregate_views(
    mesh: &TriMesh,
    views: &[ViewEvidence<'_>],
    opts: &LiftOptions,
) -> Result<(VertexField, LiftDiagnostics), FieldError> {
    if !(opts.idw_epsilon.is_finite() && opts.idw_epsilon > 0.0) {
        return Err(FieldError::option(
            "lift.idw_epsilon",
            opts.idw_epsilon,
            "positive metres",
        ));
    }
    if !(opts.incidence_power.is_finite() && (0.0..=8.0).contains(&opts.incidence_power)) {
        return Err(FieldError::option(
            "lift.incidence_power",
            opts.incidence_power,
            "in [0, 8]",
        ));
    }
    if !(opts.robust_scale.is_finite() && opts.robust_scale > 0.0 && opts.robust_scale <= 1.0) {
        return Err(FieldError::option(
            "lift.robust_scale",
            opts.robust_scale,
            "the sine of an angle in (0, 1]",
        ));
    }
    if !(opts.view_saturation.is_finite() && opts.view_saturation >= 0.0) {
        return Err(FieldError::option(
            "lift.view_saturation",
            opts.view_saturation,
            "a non-negative sample count",
        ));
    }
    if !(opts.spatial_sigma.is_finite() && opts.spatial_sigma >= 0.0) {
        return Err(FieldError::option(
            "lift.spatial_sigma",
            opts.spatial_sigma,
            "non-negative metres",
        ));
    }
    if opts.smooth_rings > 64 {
        return Err(FieldError::option(
            "lift.smooth_rings",
            opts.smooth_rings,
            "at most 64",
        ));
    }
    if opts.robust_iterations > 16 {
        return Err(FieldError::option(
            "lift.robust_iterations",
            opts.robust_iterations,
            "at most 16",
        ));
    }
    let nf = mesh.face_count() as u32;
    let tris = mesh.triangles();
    let pos = mesh.positions();
    let mut per_view: Vec<Vec<Sample>> = Vec::new();
    let mut diags = LiftDiagnostics::default();
    for v in views {
        let g = v.gbuffer;
        let o = v.orientation;
        if g.width != v.camera.width
            || g.height != v.camera.height
            || o.width != g.width
            || o.height != g.height
        {
            return Err(FieldError::ViewSize {
                view: v.name.to_string(),
                expected: (v.camera.width, v.camera.height),
                got: (o.width, o.height),
            });
        }
        // Per pixel: a sample or a skip reason.
        enum Px {
            None,
            Grazing,
            Low,
            Sample(Sample),
        }
        let eye = v.camera.position();
        let px: Vec<Px> = (0..g.face_id.len())
            .into_par_iter()
            .with_min_len(4096)
            .map(|i| {
                let f = g.face_id[i];
                if f == NO_FACE || f >= nf {
                    return Px::None;
                }
                let c = o.coherence[i];
                if c < opts.min_coherence || o.direction[i] == [0.0, 0.0] {
                    return Px::Low;
                }
                let [b1, b2] = g.bary[i];
                let corners = tris[f as usize].map(|k| pos[k as usize]);
                let [a, b, cc] = corners;
                let x = a * (1.0 - b1 - b2) + b * b1 + cc * b2;
                let n = (b - a).cross(cc - a).normalize_or_zero();
                match lift_direction(v.camera, x, n, o.direction[i], opts.min_cos_incidence) {
                    Some(d) => {
                        let ln = (x - eye).normalize_or_zero().dot(n).abs();
                        let base = if opts.incidence_power == 0.0 {
                            c
                        } else {
                            c * ln.powf(opts.incidence_power)
                        };
                        let w = corners.map(|p| base / (x.distance(p) + opts.idw_epsilon));
                        Px::Sample(Sample { face: f, d, w })
                    }
                    None => Px::Grazing,
                }
            })
            .collect();
        let mut stats = ViewStats {
            name: v.name.to_string(),
            ..Default::default()
        };
        let mut samples = Vec::new();
        for p in px {
            match p {
                Px::None => {}
                Px::Grazing => {
                    stats.hair_pixels += 1;
                    stats.grazing += 1;
                }
                Px::Low => {
                    stats.hair_pixels += 1;
                    stats.low_coherence += 1;
                }
                Px::Sample(s) => {
                    stats.hair_pixels += 1;
                    stats.used += 1;
                    samples.push(s);
                }
            }
        }
        diags.views.push(stats);
        per_view.push(samples);
    }
    let nv = mesh.vertex_count();
    let (mut tensors, count) = if opts.balance_views {
        balanced(tris, pos, nv, &per_view, opts)
    } else {
        pooled(tris, nv, &per_view.concat(), opts)
    };
    if opts.smooth_rings > 0 || opts.tangent_projection {
        tensors = smooth_tensors(
            mesh,
            tensors,
            &count,
            opts.smooth_rings,
            opts.tangent_projection,
        );
    }
    let field = VertexField::from_tensors(tensors, count);
    diags.observed_vertices = field.observed_count();
    Ok((field, diags))
}

/// `P M P` with `P = I − n nᵀ`: the tensor restricted to the plane with unit normal `n`.
fn project_to_plane(m: &Sym3, n: Vec3) -> Sym3 {
    let p = |a: Vec3| a - n * n.dot(a);
    let [c0, c1, c2] = [Vec3::X, Vec3::Y, Vec3::Z].map(|e| p(m.mul_vec(p(e))));
    Sym3([c0.x, c1.y, c2.z, c1.x, c2.x, c2.y])
}

/// [`LiftOptions::smooth_rings`] Jacobi steps of tensor averaging over the observed edge
/// neighbours (each vertex with weight 1 and its observed neighbours with weight 1 each), each
/// step (or, with no rings, the field once) projected onto the vertex tangent planes when
/// `project`, trace-normalised. Observed as [`VertexField::from_tensors`] has it (samples and a
/// non-zero tensor); the others stay zero. Vertices in parallel; deterministic.
fn smooth_tensors(
    mesh: &TriMesh,
    tensors: Vec<Sym3>,
    samples: &[u32],
    rings: usize,
    project: bool,
) -> Vec<Sym3> {
    let nb = (rings > 0).then(|| hair_mesh::topology::vertex_neighbors(mesh));
    let normals = project.then(|| hair_mesh::differential::vertex_normals(mesh));
    let mut t: Vec<Sym3> = tensors
        .into_iter()
        .zip(samples)
        .map(|(t, &n)| {
            if n > 0 {
                t.normalized_trace()
            } else {
                Sym3::ZERO
            }
        })
        .collect();
    let observed: Vec<bool> = t.iter().map(|t| *t != Sym3::ZERO).collect();
    for _ in 0..rings.max(1) {
        t = (0..t.len())
            .into_par_iter()
            .with_min_len(4096)
            .map(|v| {
                if !observed[v] {
                    return Sym3::ZERO;
                }
                let mut m = t[v].0;
                for &u in nb.as_ref().map_or(&[][..], |nb| nb.row(v)) {
                    if observed[u as usize] {
                        for (mi, ui) in m.iter_mut().zip(t[u as usize].0) {
                            *mi += ui;
                        }
                    }
                }
                let m = Sym3(m);
                match &normals {
                    // (A tensor along the normal keeps its own direction: no tangent part.)
                    Some(n) if n[v] != Vec3::ZERO => {
                        let p = project_to_plane(&m, n[v]);
                        if p.trace() > 1e-6 * m.trace() { p } else { m }
                    }
                    _ => m,
                }
                .normalized_trace()
            })
            .collect();
    }
    t
}

/// One pooled weighted mean over all samples, then the per-sample robust re-weighting.
/// Returns the per-vertex mean tensors and sample counts.
fn pooled(
    tris: &[[u32; 3]],
    nv: usize,
    samples: &[Sample],
    opts: &LiftOptions,
) -> (Vec<Sym3>, Vec<u32>) {
    let (acc, wsum, count) = scatter(tris, nv, samples, None);
    let mut tensors = mean_tensors(&acc, &wsum);
    for _ in 0..opts.robust_iterations {
        let dirs: Vec<Vec3> = tensors
            .par_iter()
            .with_min_len(4096)
            .map(|t| {
                if *t == Sym3::ZERO {
                    Vec3::ZERO
                } else {
                    t.principal().0
                }
            })
            .collect();
        let (acc, wsum, _) = scatter(tris, nv, samples, Some((&dirs, opts.robust_scale)));
        tensors = mean_tensors(&acc, &wsum);
    }
    (tensors, count)
}

/// One view's vote at a vertex: `(vertex, T_j, α_j, W_j, n_j)`.
type Vote = (u32, Sym3, f64, f64, u32);

/// The principal eigenvector of the positive semi-definite `t` by `iterations` power
/// iterations from `e` (a seed, or the consensus of the previous re-weighting).
fn power_step(t: &Sym3, mut e: Vec3, iterations: usize) -> Vec3 {
    for _ in 0..iterations {
        let n = t.mul_vec(e).normalize_or_zero();
        if n == Vec3::ZERO {
            break;
        }
        e = n;
    }
    e
}

/// Combines the views' votes `(T_j, α_j, W_j)` at one vertex (see
/// [`LiftOptions::balance_views`]); with `reference`, the robust re-weighting starts from that
/// direction (the spatial consensus, [`LiftOptions::spatial_sigma`]) instead of the views' own
/// mean.
fn combine_views(vs: &[(Sym3, f64, f64)], opts: &LiftOptions, reference: Option<Vec3>) -> Sym3 {
    let s2 = f64::from(opts.robust_scale) * f64::from(opts.robust_scale);
    // `pooled`: weights `W_j` (as the pooled mean) instead of the votes `α_j`, with the robust
    // factor squared.
    let combine = |e: Option<Vec3>, pooled: bool| {
        let mut m = [0.0f64; 6];
        let mut ws = 0.0f64;
        for (t, a, wj) in vs {
            let mut w = if pooled { *wj } else { *a };
            if let Some(e) = e {
                let along = f64::from(t.mul_vec(e).dot(e));
                let r = 1.0 / (1.0 + (1.0 - along).max(0.0) / s2);
                w *= if pooled { r * r } else { r };
            }
            for (mi, ti) in m.iter_mut().zip(t.0) {
                *mi += w * f64::from(ti);
            }
            ws += w;
        }
        if ws > 0.0 {
            Sym3(m.map(|v| (v / ws) as f32))
        } else {
            Sym3::ZERO
        }
    };
    if vs.len() == 1 {
        return vs[0].0; // one view: every weighting gives its own mean
    }
    if vs.is_empty() || opts.robust_iterations == 0 {
        return combine(None, false);
    }
    let mut e = match reference {
        Some(e) if e != Vec3::ZERO => e,
        _ => {
            let t = combine(None, false);
            if t == Sym3::ZERO {
                return t;
            }
            // Seed: the column of the largest diagonal entry (not orthogonal to the principal
            // eigenvector of a positive semi-definite tensor unless that one is degenerate).
            let [xx, yy, zz, xy, xz, yz] = t.0;
            let seed = if xx >= yy && xx >= zz {
                Vec3::new(xx, xy, xz)
            } else if yy >= zz {
                Vec3::new(xy, yy, yz)
            } else {
                Vec3::new(xz, yz, zz)
            };
            power_step(&t, seed.normalize_or(Vec3::X), 12)
        }
    };
    for _ in 1..opts.robust_iterations {
        let t = combine(Some(e), false);
        e = power_step(&t, e, 6);
    }
    // Final mean: the views that agree with the consensus, weighted like the pooled mean (a
    // frontal view with many pixels is the more accurate one when it agrees).
    combine(Some(e), true)
}

/// The spatial consensus direction at every vertex: the vertices' trace-1 tensors, weighted by
/// their anisotropy, blurred with a Gaussian of `sigma` metres (splatted trilinearly on a grid
/// of `sigma/2` voxels, blurred separably, read back trilinearly) and their principal
/// eigenvectors, at the observed (non-zero) vertices; zero elsewhere.
fn spatial_reference(pos: &[Vec3], tensors: &[Sym3], sigma: f32) -> Vec<Vec3> {
    let observed: Vec<usize> = (0..tensors.len())
        .filter(|&k| tensors[k] != Sym3::ZERO)
        .collect();
    if observed.is_empty() {
        return vec![Vec3::ZERO; tensors.len()];
    }
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for &k in &observed {
        lo = lo.min(pos[k]);
        hi = hi.max(pos[k]);
    }
    let voxel = sigma * 0.5;
    let reach = (2.5 * sigma / voxel).ceil() as usize;
    let Ok(grid) = hair_mesh::volume::Grid3::around(lo, hi, voxel, reach + 1, 1 << 26) else {
        return vec![Vec3::ZERO; tensors.len()];
    };
    let [nx, ny, nz] = grid.dims;
    // The 8 nodes around `p` (inside the grid: the observed vertices are, with padding) and
    // their trilinear weights times `scale`.
    let corners = |p: Vec3, scale: f32| {
        let ([i, j, l], f) = grid.locate(p);
        let mut out = [(0usize, 0.0f32); 8];
        let mut n = 0;
        for (dz, wz) in [(0, 1.0 - f.z), (1, f.z)] {
            for (dy, wy) in [(0, 1.0 - f.y), (1, f.y)] {
                for (dx, wx) in [(0, 1.0 - f.x), (1, f.x)] {
                    out[n] = (grid.index(i + dx, j + dy, l + dz), scale * wx * wy * wz);
                    n += 1;
                }
            }
        }
        out
    };
    let mut acc = vec![[0.0f32; 6]; grid.node_count()];
    for &k in &observed {
        let t = tensors[k];
        let (_, c) = principal_fast(&t);
        for (node, w) in corners(pos[k], c) {
            for (ai, ti) in acc[node].iter_mut().zip(t.0) {
                *ai += w * ti;
            }
        }
    }
    // Separable Gaussian blur along x, y, z (lines in parallel).
    let kernel: Vec<f32> = (0..=reach)
        .map(|d| (-0.5 * (d as f32 * voxel / sigma).powi(2)).exp())
        .collect();
    let blur_axis = |acc: &[[f32; 6]], axis: usize| -> Vec<[f32; 6]> {
        let dims = [nx, ny, nz];
        let n = dims[axis];
        let stride = [1, nx, nx * ny][axis];
        let mut out = vec![[0.0f32; 6]; acc.len()];
        out.par_iter_mut()
            .enumerate()
            .with_min_len(1024)
            .for_each(|(idx, o)| {
                let c = (idx / stride) % n;
                let lo = c.saturating_sub(reach);
                let hi = (c + reach).min(n - 1);
                for q in lo..=hi {
                    let w = kernel[q.abs_diff(c)];
                    let src = &acc[idx - c * stride + q * stride];
                    for (oi, si) in o.iter_mut().zip(src) {
                        *oi += w * si;
                    }
                }
            });
        out
    };
    let acc = blur_axis(&acc, 0);
    let acc = blur_axis(&acc, 1);
    let acc = blur_axis(&acc, 2);
    // Read back where it is used: at the observed vertices (the others have no views to
    // re-weight).
    pos.par_iter()
        .zip(tensors.par_iter())
        .with_min_len(4096)
        .map(|(&p, t)| {
            if *t == Sym3::ZERO {
                return Vec3::ZERO;
            }
            let mut m = [0.0f32; 6];
            for (node, w) in corners(p, 1.0) {
                for (mi, ai) in m.iter_mut().zip(acc[node]) {
                    *mi += w * ai;
                }
            }
            let t = Sym3(m);
            if t.0[0] + t.0[1] + t.0[2] <= 0.0 {
                return Vec3::ZERO;
            }
            principal_fast(&t).0
        })
        .collect()
}

/// Per-view means `T_j` with votes `α_j`, combined per vertex, then the per-view robust
/// re-weighting (see [`LiftOptions::balance_views`]); returns the per-vertex tensors and sample
/// counts.
fn balanced(
    tris: &[[u32; 3]],
    pos: &[Vec3],
    nv: usize,
    per_view: &[Vec<Sample>],
    opts: &LiftOptions,
) -> (Vec<Sym3>, Vec<u32>) {
    // Per view (views in parallel), only the vertices it reaches: (vertex, T_j, α_j, W_j, n_j).
    let votes: Vec<Vec<Vote>> = per_view
        .par_iter()
        .map(|samples| {
            let (acc, wsum, n) = scatter(tris, nv, samples, None);
            let mut out = Vec::new();
            for k in 0..nv {
                if n[k] == 0 || wsum[k] <= 0.0 {
                    continue;
                }
                let t = Sym3(acc[k].map(|v| (v / wsum[k]) as f32));
                let alpha = wsum[k] / (f64::from(n[k]) + f64::from(opts.view_saturation));
                out.push((k as u32, t, alpha, wsum[k], n[k]));
            }
            out
        })
        .collect();
    let mut count = vec![0u32; nv];
    for v in &votes {
        for (k, .., n) in v {
            count[*k as usize] += n;
        }
    }
    // Gather per vertex (views in order: deterministic).
    let mut start = vec![0usize; nv + 1];
    for v in &votes {
        for (k, ..) in v {
            start[*k as usize + 1] += 1;
        }
    }
    for k in 0..nv {
        start[k + 1] += start[k];
    }
    let mut fill = start.clone();
    let mut flat = vec![(Sym3::ZERO, 0.0f64, 0.0f64); start[nv]];
    for v in &votes {
        for (k, t, a, w, _) in v {
            let k = *k as usize;
            flat[fill[k]] = (*t, *a, *w);
            fill[k] += 1;
        }
    }
    let vote = |k: usize, reference: Option<Vec3>| {
        combine_views(&flat[start[k]..start[k + 1]], opts, reference)
    };
    let mut tensors: Vec<Sym3> = (0..nv)
        .into_par_iter()
        .with_min_len(4096)
        .map(|k| vote(k, None))
        .collect();
    if opts.spatial_sigma > 0.0 {
        let reference = spatial_reference(pos, &tensors, opts.spatial_sigma);
        tensors = (0..nv)
            .into_par_iter()
            .with_min_len(4096)
            .map(|k| vote(k, Some(reference[k])))
            .collect();
    }
    (tensors, count)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{Affine3A, Mat3};

    fn oblique_camera() -> Camera {
        // Looking at the origin from (0.3, 0.4, 1.0), OpenCV axes.
        let eye = Vec3::new(0.3, 0.4, 1.0);
        let z = (-eye).normalize();
        let x = Vec3::Y.cross(z).normalize();
        let y = z.cross(x);
        Camera {
            width: 256,
            height: 256,
            fx: 300.0,
            fy: 280.0,
            cx: 128.0,
            cy: 128.0,
            world_from_camera: Affine3A::from_mat3_translation(Mat3::from_cols(x, y, z), eye),
        }
    }

    /// A plane seen obliquely: projecting a tangent direction to the image and lifting it back
    /// recovers it.
    #[test]
    fn lifting_is_exact_for_a_plane_seen_obliquely() {
        let cam = oblique_camera();
        let n = Vec3::new(0.1, 1.0, 0.2).normalize();
        for k in 0..12 {
            let a = k as f32 * std::f32::consts::PI / 12.0;
            let u = n.any_orthonormal_vector();
            let v = n.cross(u);
            let t = (u * a.cos() + v * a.sin()).normalize();
            let x = Vec3::new(0.01, 0.0, -0.02);
            let eps = 1e-4;
            let (p0, _) = cam.project(x).unwrap();
            let (p1, _) = cam.project(x + t * eps).unwrap();
            let d2 = (p1 - p0).normalize();
            let d = lift_direction(&cam, x, n, [d2.x, d2.y], 0.05).unwrap();
            let err = d.dot(t).abs().min(1.0).acos().to_degrees();
            assert!(err < 0.05, "angle {a}: error {err}°");
            assert!(
                d.dot(n).abs() < 1e-5,
                "lifted direction leaves the tangent plane"
            );
        }
    }

    #[test]
    fn grazing_pixels_are_skipped() {
        let cam = oblique_camera();
        let x = Vec3::ZERO;
        let l = (x - cam.position()).normalize();
        let n = l.any_orthonormal_vector(); // perpendicular to the ray: fully grazing
        assert!(lift_direction(&cam, x, n, [1.0, 0.0], 0.15).is_none());
    }

    /// The 2D field of a view of a plane whose true direction is `t`: at each covered pixel,
    /// the image projection of `t` (rotated by 90° in the image where `rotate(x)` holds for the
    /// pixel's surface point `x`), coherence 1.
    fn projected_field(
        mesh: &TriMesh,
        cam: &Camera,
        g: &GBuffer,
        t: Vec3,
        rotate: impl Fn(Vec3) -> bool,
    ) -> Orientation2d {
        let n = g.face_id.len();
        let mut direction = vec![[0.0f32; 2]; n];
        let mut coherence = vec![0.0f32; n];
        for i in 0..n {
            let Some(x) = g.surface_point(mesh, i) else {
                continue;
            };
            let (p0, _) = cam.project(x).unwrap();
            let (p1, _) = cam.project(x + t * 1e-3).unwrap();
            let d = (p1 - p0).normalize();
            direction[i] = if rotate(x) { [-d.y, d.x] } else { [d.x, d.y] };
            coherence[i] = 1.0;
        }
        Orientation2d {
            width: g.width,
            height: g.height,
            direction,
            coherence,
        }
    }

    /// A view of the plane `mesh` per `(eye, size, wrong)`, looking at `c` with field of view
    /// `fov`: its camera, G-buffer and the projected field of `t`, rotated by 90° where the view
    /// is `wrong` and `rotate(x)` holds.
    fn plane_views<const N: usize>(
        mesh: &TriMesh,
        c: Vec3,
        t: Vec3,
        fov: f32,
        cams: [(Vec3, u32, bool); N],
        rotate: impl Fn(Vec3) -> bool,
    ) -> [(Camera, GBuffer, Orientation2d); N] {
        cams.map(|(eye, size, wrong)| {
            let cam = Camera::look_at(eye, c, Vec3::Y, size, size, fov).unwrap();
            let g =
                hair_render::rasterize(mesh, &cam, &hair_render::RasterOptions::default()).unwrap();
            let o = projected_field(mesh, &cam, &g, t, |x| wrong && rotate(x));
            (cam, g, o)
        })
    }

    /// The views' evidence, in order.
    fn evidence(views: &[(Camera, GBuffer, Orientation2d)]) -> Vec<ViewEvidence<'_>> {
        views
            .iter()
            .map(|(cam, g, o)| ViewEvidence {
                name: "v",
                camera: cam,
                gbuffer: g,
                orientation: o,
            })
            .collect()
    }

    /// One frontal view with many pixels says the plane's direction is wrong; two oblique views
    /// with few pixels agree on the right one. The pooled mean follows the pixel majority (the
    /// wrong view); balanced views + robust re-weighting follow the view majority.
    #[test]
    fn balanced_views_outvote_a_wrong_frontal_view() {
        let mesh = hair_mesh::primitives::grid(0.2, 0.2, 10, 10);
        let c = Vec3::new(0.1, 0.1, 0.0);
        let t = Vec3::new(1.0, 0.3, 0.0).normalize();
        let cams = [
            (Vec3::new(0.1, 0.1, 0.45), 128, true),
            (Vec3::new(0.4, 0.05, 0.3), 40, false),
            (Vec3::new(-0.15, 0.2, 0.3), 40, false),
        ];
        let cams = plane_views(&mesh, c, t, 0.8, cams, |_| true);
        let ev = evidence(&cams);
        // Vertices every view sees.
        let mut seen_by_all = vec![true; mesh.vertex_count()];
        for e in &ev {
            let (f, _) = aggregate_views(&mesh, &[*e], &LiftOptions::default()).unwrap();
            for (a, o) in seen_by_all.iter_mut().zip(&f.observed) {
                *a &= *o;
            }
        }
        let n_all = seen_by_all.iter().filter(|a| **a).count();
        assert!(n_all > 30, "{n_all} vertices seen by all views");
        // Fraction of those whose direction is within 2° of the truth.
        let right = |f: &VertexField| {
            let k = f
                .directions
                .iter()
                .zip(&seen_by_all)
                .filter(|(d, o)| **o && d.dot(t).abs().min(1.0).acos().to_degrees() < 2.0)
                .count();
            k as f32 / n_all as f32
        };
        let pooled = LiftOptions::default()
            .with_balance_views(false)
            .with_robust_iterations(0);
        let (fp, _) = aggregate_views(&mesh, &ev, &pooled).unwrap();
        let (fb, d) = aggregate_views(&mesh, &ev, &LiftOptions::default()).unwrap();
        assert!(
            d.views[0].used > 4 * (d.views[1].used + d.views[2].used),
            "{d:?}"
        );
        let (rp, rb) = (right(&fp), right(&fb));
        // Border vertices, where the oblique views have only a few samples, stay with the
        // frontal view (a view's vote saturates with its sample count). Measured: pooled 0,
        // balanced 0.91 of 120 vertices.
        assert!(rp < 0.05, "pooled: {rp} right");
        assert!(rb > 0.85, "balanced: {rb} right");
        assert_eq!(fp.observed, fb.observed);
        assert_eq!(fp.samples, fb.samples);
    }

    /// Two views see a plane; the one with more pixels is rotated by 90° inside a 1.5 cm disc.
    /// Where both views see the disc they tie, and their own consensus follows the heavier,
    /// wrong view; the spatial consensus (σ 2 cm) follows the field around the disc.
    #[test]
    fn spatial_consensus_breaks_a_tie_with_the_surrounding_field() {
        let mesh = hair_mesh::primitives::grid(0.3, 0.3, 75, 75);
        let c = Vec3::new(0.15, 0.15, 0.0);
        let t = Vec3::new(1.0, 0.2, 0.0).normalize();
        let in_disc = |x: Vec3| x.distance(c) < 0.015;
        let views = [
            (Vec3::new(0.15, 0.12, 0.5), 160, true),
            (Vec3::new(0.45, 0.2, 0.4), 64, false),
        ];
        let views = plane_views(&mesh, c, t, 0.9, views, in_disc);
        let ev = evidence(&views);
        // The disc's vertices that both views see.
        let seen = |e: &ViewEvidence| {
            aggregate_views(&mesh, &[*e], &LiftOptions::default())
                .unwrap()
                .0
                .observed
        };
        let (s0, s1) = (seen(&ev[0]), seen(&ev[1]));
        let disc: Vec<usize> = (0..mesh.vertex_count())
            .filter(|&k| s0[k] && s1[k] && mesh.positions()[k].distance(c) < 0.012)
            .collect();
        let right = |sigma: f32| {
            let o = LiftOptions::default()
                .with_spatial_sigma(sigma)
                .with_smooth_rings(0);
            let (f, _) = aggregate_views(&mesh, &ev, &o).unwrap();
            assert!(disc.iter().all(|&k| f.observed[k]));
            let k = disc
                .iter()
                .filter(|&&k| f.directions[k].dot(t).abs().min(1.0).acos().to_degrees() < 5.0)
                .count();
            k as f32 / disc.len() as f32
        };
        let (own, spatial) = (right(0.0), right(0.02));
        // Measured: 0 and 1 of 22 disc vertices.
        assert!(disc.len() > 15, "{} disc vertices", disc.len());
        assert!(own < 0.1, "own consensus: {own} right");
        assert!(spatial > 0.95, "spatial consensus: {spatial} right");
    }

    /// [`smooth_tensors`] on a field.
    fn smooth_field(mesh: &TriMesh, f: VertexField, rings: usize, project: bool) -> VertexField {
        let t = smooth_tensors(mesh, f.tensors, &f.samples, rings, project);
        VertexField::from_tensors(t, f.samples)
    }

    /// A field on a sphere with directions leaning out of the surface: projected (with or
    /// without smoothing rings) every observed direction is tangent, the unobserved vertices
    /// stay unobserved, every tensor has trace 1.
    #[test]
    fn projected_directions_are_tangent() {
        let mesh = hair_mesh::primitives::icosphere(0.1, 3);
        let normals = hair_mesh::differential::vertex_normals(&mesh);
        let n = mesh.vertex_count();
        let tensors: Vec<Sym3> = (0..n)
            .map(|k| {
                if k % 7 == 0 {
                    return Sym3::ZERO;
                }
                let tangent = normals[k].any_orthonormal_vector();
                Sym3::from_direction(tangent + normals[k] * (0.2 + (k % 5) as f32 * 0.3))
            })
            .collect();
        let samples = (0..n).map(|k| u32::from(k % 7 != 0)).collect();
        let field = VertexField::from_tensors(tensors, samples);
        for rings in [0, 1, 4] {
            let f = smooth_field(&mesh, field.clone(), rings, true);
            assert_eq!(f.observed, field.observed, "rings {rings}");
            for (k, nk) in normals.iter().enumerate() {
                if f.observed[k] {
                    assert!(
                        f.directions[k].dot(*nk).abs() < 1e-3,
                        "rings {rings} vertex {k}"
                    );
                    assert!((f.tensors[k].trace() - 1.0).abs() < 1e-4);
                } else {
                    assert_eq!(f.tensors[k], Sym3::ZERO);
                }
            }
        }
    }

    /// On a plane, a constant tangent field is a fixed point of the smoothing, and per-vertex
    /// noise of ±25° shrinks.
    #[test]
    fn smoothing_fixes_a_constant_field_and_shrinks_noise() {
        let mesh = hair_mesh::primitives::grid(0.2, 0.2, 20, 20);
        let n = mesh.vertex_count();
        let t = Vec3::new(0.8, 0.6, 0.0);
        let constant = VertexField::from_tensors(vec![Sym3::from_direction(t); n], vec![1; n]);
        let f = smooth_field(&mesh, constant.clone(), 3, true);
        for k in 0..n {
            assert!(f.directions[k].dot(t).abs() > 1.0 - 1e-5, "vertex {k}");
        }
        // Deterministic noise: a golden-ratio sequence of angles in ±25°.
        let noisy: Vec<Sym3> = (0..n)
            .map(|k| {
                let a = ((k as f32 * 0.618_034).fract() - 0.5) * 50f32.to_radians();
                let (s, c) = a.sin_cos();
                Sym3::from_direction(Vec3::new(t.x * c - t.y * s, t.x * s + t.y * c, 0.0))
            })
            .collect();
        let noisy = VertexField::from_tensors(noisy, vec![1; n]);
        let err = |f: &VertexField| {
            f.directions
                .iter()
                .map(|d| d.dot(t).abs().min(1.0).acos().to_degrees())
                .sum::<f32>()
                / n as f32
        };
        let (before, after) = (
            err(&noisy),
            err(&smooth_field(&mesh, noisy.clone(), 3, true)),
        );
        assert!(after < 0.5 * before, "{before}° → {after}°");
    }

    #[test]
    fn out_of_range_options_are_errors() {
        let mesh = hair_mesh::primitives::grid(0.2, 0.2, 2, 2);
        for o in [
            LiftOptions::default().with_idw_epsilon(0.0),
            LiftOptions::default().with_incidence_power(f32::NAN),
            LiftOptions::default().with_incidence_power(-1.0),
            LiftOptions::default().with_robust_scale(0.0),
            LiftOptions::default().with_robust_scale(1.5),
            LiftOptions::default().with_robust_iterations(100),
            LiftOptions::default().with_view_saturation(-1.0),
            LiftOptions::default().with_spatial_sigma(-0.01),
            LiftOptions::default().with_spatial_sigma(f32::INFINITY),
            LiftOptions::default().with_smooth_rings(65),
        ] {
            let r = aggregate_views(&mesh, &[], &o);
            assert!(
                matches!(r, Err(FieldError::InvalidOption { .. })),
                "{o:?}: {r:?}"
            );
        }
        let (f, _) = aggregate_views(&mesh, &[], &LiftOptions::default()).unwrap();
        assert_eq!(f.observed_count(), 0);
    }

    mod closed_form {
        use super::*;
        use proptest::prelude::*;

        fn dir(a: f32, b: f32) -> Vec3 {
            Vec3::new(a.cos() * b.sin(), a.sin() * b.sin(), b.cos())
        }

        proptest! {
            #![proptest_config(ProptestConfig::with_cases(256))]
            /// The closed-form principal direction and confidence agree with the eigen
            /// solver on mixtures of three `d dᵀ` (any weights, any directions).
            #[test]
            fn principal_fast_matches_the_eigen_solver(
                a in proptest::collection::vec(0.0f32..6.3, 3),
                b in proptest::collection::vec(0.0f32..3.2, 3),
                w in proptest::collection::vec(0.0f32..1.0, 3),
            ) {
                let mut m = [0.0f32; 6];
                for i in 0..3 {
                    let t = Sym3::from_direction(dir(a[i], b[i]));
                    for (x, y) in m.iter_mut().zip(t.0) {
                        *x += w[i] * y;
                    }
                }
                let t = Sym3(m);
                let (d0, c0) = t.principal();
                let (d1, c1) = principal_fast(&t);
                prop_assert!((c0 - c1).abs() < 1e-4, "{c0} vs {c1} for {t:?}");
                if c0 > 1e-2 {
                    prop_assert!(d0.dot(d1).abs() > 1.0 - 1e-4, "{d0} vs {d1} for {t:?}");
                }
            }
        }

        #[test]
        fn degenerate_tensors_fall_back() {
            for t in [
                Sym3::ZERO,
                Sym3([1.0, 1.0, 1.0, 0.0, 0.0, 0.0]),
                Sym3([0.5, 0.5, 0.0, 0.0, 0.0, 0.0]),
            ] {
                assert_eq!(principal_fast(&t), t.principal(), "{t:?}");
            }
            let t = Sym3::from_direction(Vec3::new(0.0, 0.0, -1.0));
            let (d, c) = principal_fast(&t);
            assert!(
                (d - Vec3::Z).length() < 1e-6 && (c - 1.0).abs() < 1e-6,
                "{d} {c}"
            );
        }
    }

    mod sign_invariance {
        use super::*;
        use proptest::prelude::*;

        /// A 0.2 m plane grid seen obliquely, rasterized at 48².
        fn setup() -> (TriMesh, Camera, GBuffer) {
            let mesh = hair_mesh::primitives::grid(0.2, 0.2, 8, 8);
            let eye = Vec3::new(0.18, 0.28, 0.4);
            let cam = Camera::look_at(eye, Vec3::new(0.1, 0.1, 0.0), Vec3::Y, 48, 48, 0.9).unwrap();
            let g = hair_render::rasterize(&mesh, &cam, &hair_render::RasterOptions::default())
                .unwrap();
            (mesh, cam, g)
        }

        proptest! {
            #![proptest_config(ProptestConfig::with_cases(24))]
            /// Flipping the sign of any pixel's 2D direction changes nothing in the field.
            #[test]
            fn flipping_signs_changes_nothing(
                angles in proptest::collection::vec(0.0f32..std::f32::consts::PI, 48 * 48),
                flips in proptest::collection::vec(any::<bool>(), 48 * 48),
            ) {
                let (mesh, cam, g) = setup();
                prop_assume!(g.covered_count() > 100);
                let dir: Vec<[f32; 2]> = angles.iter().map(|a| [a.cos(), a.sin()]).collect();
                let flipped: Vec<[f32; 2]> = dir
                    .iter()
                    .zip(&flips)
                    .map(|(d, f)| if *f { [-d[0], -d[1]] } else { *d })
                    .collect();
                let o = |direction: Vec<[f32; 2]>| Orientation2d {
                    width: 48,
                    height: 48,
                    direction,
                    coherence: vec![0.8; 48 * 48],
                };
                let (a, b) = (o(dir), o(flipped));
                let ev = |o| ViewEvidence { name: "v", camera: &cam, gbuffer: &g, orientation: o };
                let (fa, _) = aggregate_views(&mesh, &[ev(&a)], &LiftOptions::default()).unwrap();
                let (fb, _) = aggregate_views(&mesh, &[ev(&b)], &LiftOptions::default()).unwrap();
                prop_assert!(fa.observed_count() > 0);
                prop_assert_eq!(&fa.observed, &fb.observed);
                for (ta, tb) in fa.tensors.iter().zip(&fb.tensors) {
                    for (x, y) in ta.0.iter().zip(tb.0) {
                        prop_assert!((x - y).abs() <= 1e-6, "{:?} vs {:?}", ta, tb);
                    }
                }
                for (da, db) in fa.directions.iter().zip(&fb.directions) {
                    prop_assert!(da.dot(*db).abs() >= 1.0 - 1e-5 || *da == Vec3::ZERO);
                }
            }
        }
    }
}
