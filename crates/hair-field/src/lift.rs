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
//! with `cᵢ` the pixel's coherence (our addition: confidence weighting). One pass over pixels:
//! each sample is scattered to the three corners of its face.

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

/// Options of [`aggregate_views`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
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
}

impl Default for LiftOptions {
    fn default() -> Self {
        LiftOptions {
            min_cos_incidence: DEFAULT_MIN_COS_INCIDENCE,
            min_coherence: DEFAULT_MIN_COHERENCE,
            idw_epsilon: DEFAULT_IDW_EPSILON,
        }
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
                    let (d, c) = t.principal();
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

/// Lifts every usable hair pixel of every view and aggregates per vertex (see the module docs).
/// Views whose buffers disagree in size are an error naming the view.
pub fn aggregate_views(
    mesh: &TriMesh,
    views: &[ViewEvidence<'_>],
    opts: &LiftOptions,
) -> Result<(VertexField, LiftDiagnostics), FieldError> {
    if !(opts.idw_epsilon.is_finite() && opts.idw_epsilon > 0.0) {
        return Err(FieldError::InvalidOption(format!(
            "idw_epsilon must be positive metres, got {}",
            opts.idw_epsilon
        )));
    }
    let nf = mesh.face_count() as u32;
    let tris = mesh.triangles();
    let pos = mesh.positions();
    let mut acc = vec![[0.0f64; 6]; mesh.vertex_count()];
    let mut wsum = vec![0.0f64; mesh.vertex_count()];
    let mut count = vec![0u32; mesh.vertex_count()];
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
        // Per pixel: Some((face, point, direction, weight)) or a skip reason.
        enum Px {
            None,
            Grazing,
            Low,
            Sample(u32, Vec3, Vec3, f32),
        }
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
                let [a, b, cc] = tris[f as usize].map(|k| pos[k as usize]);
                let x = a * (1.0 - b1 - b2) + b * b1 + cc * b2;
                let n = (b - a).cross(cc - a);
                match lift_direction(v.camera, x, n, o.direction[i], opts.min_cos_incidence) {
                    Some(d) => Px::Sample(f, x, d, c),
                    None => Px::Grazing,
                }
            })
            .collect();
        let mut stats = ViewStats {
            name: v.name.to_string(),
            ..Default::default()
        };
        for p in &px {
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
                Px::Sample(f, x, d, c) => {
                    stats.hair_pixels += 1;
                    stats.used += 1;
                    let m = Sym3::from_direction(*d).0;
                    for &k in &tris[*f as usize] {
                        let k = k as usize;
                        let w = f64::from(*c)
                            / (f64::from(x.distance(pos[k])) + f64::from(opts.idw_epsilon));
                        for (a, mv) in acc[k].iter_mut().zip(m) {
                            *a += w * f64::from(mv);
                        }
                        wsum[k] += w;
                        count[k] += 1;
                    }
                }
            }
        }
        diags.views.push(stats);
    }
    let tensors: Vec<Sym3> = acc
        .iter()
        .zip(&wsum)
        .map(|(a, w)| {
            if *w > 0.0 {
                Sym3(a.map(|v| (v / w) as f32))
            } else {
                Sym3::ZERO
            }
        })
        .collect();
    let field = VertexField::from_tensors(tensors, count);
    diags.observed_vertices = field.observed_count();
    Ok((field, diags))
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
