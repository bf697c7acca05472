//! Similarity alignment of a head+hair mesh to the bust template.
//!
//! Input: the full mesh in its own frame and scale (roughly upright: +Y up, face toward +Z,
//! within about ±30° per axis), its [`HairRegion`], a [`BustRef`] and optional landmarks.
//!
//! 1. **Non-hair points**: the welded non-hair vertices (face, neck, shoulders), subsampled
//!    deterministically to at most `max_points`.
//! 2. **Initial guesses**, by landmark source ([`LandmarkSource`]):
//!    - `points` / `views`: the landmarks on the full mesh (3D points given by the user, or 2D
//!      points per rendered view back-projected through the view's face-id buffer) are matched
//!      to the bust's: scale = bust IPD / mesh IPD (inter-pupillary distance), rotation and
//!      translation by Umeyama with that scale (with only the eyes the roll about the eye axis
//!      stays the smallest rotation). One start.
//!    - no landmarks given (no model): the coarse guess matches the bounding box of the
//!      non-hair part to the bust's (scale from the width and height ratios' geometric mean,
//!      x centre, bottom, z centre), tried under a grid of start rotations (`start_angles_deg`
//!      about X, Y, Z: 27 starts by default); every start runs 5 ICP iterations on half of the
//!      `start_points`, the 4 with the most inliers run `start_iterations` more on all of
//!      them, and the one with the most inliers wins. Then **geometric landmarks**
//!      ([`detect_landmarks`]: nose tip, chin, eye-socket centres as extreme points near the
//!      bust's landmarks) are detected on the coarsely aligned non-hair vertices and, by the
//!      same detector, on the bust; their Umeyama start (IPD scale) runs the same ICP and
//!      replaces the coarse result when it ends with at least as many inliers and an RMS at
//!      most 1 % larger ([`LandmarkSource::Geometric`]; else [`LandmarkSource::None`]).
//!
//!    A landmark start whose ICP ends with too few inliers or too little face coverage falls
//!    back to the geometric starts (noted in [`AlignReport::warnings`]).
//! 3. **ICP** (point-to-plane, similarity): closest points on the bust (hair-mesh
//!    [`MeshQuery`]); pairs farther than `max(trim_factor · median, min_trim)` are dropped;
//!    the linearised 7-parameter update `(ω, τ, σ)` minimising
//!    `Σ ((p − q)·n + σ (p − c)·n + ω·((p − c)×n) + τ·n)²` (c = centroid) is solved in f64
//!    (nalgebra Cholesky) and applied exactly (`p ↦ c + (1+σ) R(ω)(p − c) + τ`).
//! 4. **Check**: the share of points within `inlier_distance` of the bust must reach
//!    `min_inlier_fraction`, and the share of the bust's face vertices
//!    ([`BustRef::face_vertices`]) within `face_radius` of an aligned non-hair point must reach
//!    `min_face_coverage`, else [`AlignError::NotAHead`] (a cube, or a head whose face is hidden).

use glam::{DQuat, DVec3, Vec2, Vec3};
use hair_mesh::{MeshQuery, TriMesh};
use hair_render::{NO_FACE, RasterOptions, View, rasterize};
use rayon::prelude::*;

use crate::region::HairRegion;
use crate::similarity::Similarity;
use crate::{AlignError, region::centroid};

/// Facial landmarks (metres): eyes required, nose tip and chin optional (docs/design.md §2).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Landmarks {
    /// The subject's left eye centre (+X side in the bust frame).
    pub left_eye: Vec3,
    /// The subject's right eye centre.
    pub right_eye: Vec3,
    /// Nose tip.
    #[serde(default)]
    pub nose_tip: Option<Vec3>,
    /// Chin.
    #[serde(default)]
    pub chin: Option<Vec3>,
}

/// Landmark names in the order of [`ViewLandmarks::points`].
pub const LANDMARK_NAMES: [&str; 4] = ["left_eye", "right_eye", "nose_tip", "chin"];

impl Landmarks {
    /// Parses the landmarks JSON `{"left_eye":[x,y,z],"right_eye":[..],"nose_tip":[..],"chin":[..]}`
    /// (metres; nose tip and chin optional).
    pub fn from_json(text: &str) -> Result<Landmarks, AlignError> {
        let l: Landmarks = serde_json::from_str(text).map_err(|e| {
            AlignError::Landmarks {
                what: "JSON".into(),
                reason: format!(
                    "{e} (expected {{\"left_eye\":[x,y,z],\"right_eye\":[x,y,z],\"nose_tip\":[x,y,z],\"chin\":[x,y,z]}}, metres)"
                ),
            }
        })?;
        let all = l.as_array();
        if all.iter().flatten().any(|p| !p.is_finite()) {
            return Err(AlignError::Landmarks {
                what: "JSON".into(),
                reason: "the points must be finite numbers".into(),
            });
        }
        Ok(l)
    }
    /// The four landmarks as options, in [`LANDMARK_NAMES`] order.
    pub fn as_array(&self) -> [Option<Vec3>; 4] {
        [
            Some(self.left_eye),
            Some(self.right_eye),
            self.nose_tip,
            self.chin,
        ]
    }
    /// Inter-pupillary distance.
    ///
    /// # Units
    /// Metres.
    pub fn ipd(&self) -> f32 {
        (self.left_eye - self.right_eye).length()
    }
}

/// The bust template the mesh is aligned to, with its query structure.
#[derive(Clone, Debug)]
pub struct BustRef {
    /// The closed bust mesh (bust frame: metres, +Y up, face toward +Z).
    pub mesh: TriMesh,
    /// The scalp patch (bust faces where hair grows).
    pub scalp_patch: TriMesh,
    /// The bust's landmarks.
    pub landmarks: Landmarks,
    query: MeshQuery,
}

/// Radius of the bust's "face" region around the nose tip (or the eyes' midpoint), in IPDs.
pub const FACE_RADIUS_IPD: f32 = 1.5;

impl BustRef {
    /// A bust from its mesh, scalp patch and landmarks.
    pub fn new(mesh: TriMesh, scalp_patch: TriMesh, landmarks: Landmarks) -> BustRef {
        let query = MeshQuery::new(&mesh);
        BustRef {
            mesh,
            scalp_patch,
            landmarks,
            query,
        }
    }
    /// Closest points on the bust.
    pub fn query(&self) -> &MeshQuery {
        &self.query
    }
    /// Indices of the bust's face vertices: within [`FACE_RADIUS_IPD`] IPDs of the nose tip (the
    /// eyes' midpoint when no nose tip is given) and in front of `eye z − IPD/2`. The accuracy
    /// tests measure alignment errors on these.
    pub fn face_vertices(&self) -> Vec<u32> {
        let l = &self.landmarks;
        let ipd = l.ipd();
        let mid = 0.5 * (l.left_eye + l.right_eye);
        let c = l.nose_tip.unwrap_or(mid);
        self.mesh
            .positions()
            .iter()
            .enumerate()
            .filter(|(_, p)| (**p - c).length() < FACE_RADIUS_IPD * ipd && p.z > mid.z - 0.5 * ipd)
            .map(|(i, _)| i as u32)
            .collect()
    }
}

/// 2D landmarks seen in one rendered view of the full mesh (its own frame), e.g. from an LMM.
#[derive(Clone, Debug, PartialEq)]
pub struct ViewLandmarks {
    /// The view (camera in the full mesh's frame).
    pub view: View,
    /// Pixel positions (continuous pixel coordinates, x right, y down) in [`LANDMARK_NAMES`]
    /// order; `None` = not seen.
    pub points: [Option<Vec2>; 4],
}

/// Where the landmarks on the full mesh come from.
#[derive(Clone, Debug, Default)]
pub enum LandmarkInput {
    /// None: the geometric fallback (see the module docs).
    #[default]
    None,
    /// 3D points on the full mesh, in its frame (e.g. a user JSON).
    Points(Landmarks),
    /// 2D points per rendered view, back-projected through the views' face ids.
    Views(Vec<ViewLandmarks>),
}

/// Which landmark source the alignment used.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LandmarkSource {
    /// User 3D points ([`LandmarkInput::Points`]).
    Points,
    /// 2D points per view, back-projected ([`LandmarkInput::Views`]).
    Views,
    /// No model, no user input: landmarks detected on the mesh's geometry after the coarse
    /// alignment ([`detect_landmarks`]) refined it like user landmarks (their start won).
    Geometric,
    /// No landmarks used: bounding-box starts + ICP only (the geometric detector found none,
    /// or its start did no better).
    None,
}

impl LandmarkSource {
    /// The snake_case name.
    pub fn name(self) -> &'static str {
        match self {
            LandmarkSource::Points => "points",
            LandmarkSource::Views => "views",
            LandmarkSource::Geometric => "geometric",
            LandmarkSource::None => "none",
        }
    }
}

/// The geometric landmarks' start replaces the coarse result when it keeps as many inliers and
/// its RMS is at most this factor times the coarse one (both reach the same optimum up to
/// rounding on the fixtures).
const GEOMETRIC_RMS_TIE: f64 = 1.01;

/// Search radius of [`detect_landmarks`] around each prior landmark, in IPDs.
pub const DETECT_RADIUS_IPD: f32 = 0.5;
/// Half-width of the mid-sagittal slab in which [`detect_landmarks`] looks for the nose tip, in
/// IPDs.
pub const DETECT_SLAB_IPD: f32 = 0.25;
/// Radius (in the image plane x–y) of [`detect_landmarks`]'s eye-socket search, in IPDs.
pub const DETECT_EYE_IPD: f32 = 0.25;

/// Geometric landmarks (no model): `points` are surface points of a head already coarsely in
/// the bust frame (+Y up, face toward +Z), `prior` the bust's landmarks. Within
/// [`DETECT_RADIUS_IPD`] IPDs of each prior landmark:
/// - nose tip: the most frontal point (largest z) of the slab `|x − x_nose| < DETECT_SLAB_IPD·IPD`;
/// - chin: the point farthest along `chin − (left_eye + right_eye)/2` (down and forward);
/// - eye sockets: the deepest point (smallest z) within `DETECT_EYE_IPD·IPD` of the eye in
///   x–y (the bust's eye landmarks are eyeball centres, inside the head; this is a surface
///   point of the socket, matched to the same detector's point on the bust).
///
/// Nose tip and chin are looked for only when the prior has them. `None` when an eye has no
/// point in its search region. The same detector run on the bust's own vertices gives the
/// matching targets, so its definitions need not equal the bust's landmark conventions.
///
/// # Units
/// Metres (bust frame).
pub fn detect_landmarks(points: &[Vec3], prior: &Landmarks) -> Option<Landmarks> {
    let ipd = prior.ipd();
    if !(ipd.is_finite() && ipd > 0.0) {
        return None;
    }
    let r2 = (DETECT_RADIUS_IPD * ipd).powi(2);
    let slab = DETECT_SLAB_IPD * ipd;
    let best =
        |c: Vec3, keep: &(dyn Fn(Vec3) -> bool + Sync), score: &(dyn Fn(Vec3) -> f32 + Sync)| {
            points
                .par_iter()
                .filter(|p| (**p - c).length_squared() <= r2 && keep(**p))
                .map(|p| (OrdF64(score(*p) as f64), *p))
                .max_by(|a, b| {
                    a.0.cmp(&b.0).then(
                        a.1.to_array()
                            .map(f32::to_bits)
                            .cmp(&b.1.to_array().map(f32::to_bits)),
                    )
                })
                .map(|(_, p)| p)
        };
    let eye_r = DETECT_EYE_IPD * ipd;
    let eye = |e: Vec3| {
        best(
            e,
            &|p: Vec3| (p.truncate() - e.truncate()).length() < eye_r,
            &|p: Vec3| -p.z,
        )
    };
    let left_eye = eye(prior.left_eye)?;
    let right_eye = eye(prior.right_eye)?;
    let nose_tip = prior
        .nose_tip
        .and_then(|n| best(n, &|p: Vec3| (p.x - n.x).abs() < slab, &|p: Vec3| p.z));
    let mid = 0.5 * (prior.left_eye + prior.right_eye);
    let chin = prior.chin.and_then(|c| {
        let u = (c - mid).normalize_or_zero();
        best(c, &|_| true, &|p: Vec3| p.dot(u))
    });
    Some(Landmarks {
        left_eye,
        right_eye,
        nose_tip,
        chin,
    })
}

/// Default cap on ICP points.
pub const DEFAULT_MAX_POINTS: usize = 4000;
/// Default cap on ICP points of each geometric start.
pub const DEFAULT_START_POINTS: usize = 600;
/// Default ICP iterations of the final refinement.
pub const DEFAULT_ITERATIONS: usize = 40;
/// Default ICP iterations of each start.
pub const DEFAULT_START_ITERATIONS: usize = 12;
/// Default trim factor (pairs beyond `factor · median distance` are dropped).
pub const DEFAULT_TRIM_FACTOR: f32 = 2.5;
/// Default smallest trim distance (metres, bust frame).
pub const DEFAULT_MIN_TRIM: f32 = 0.002;
/// Default inlier distance of the final check (metres, bust frame).
pub const DEFAULT_INLIER_DISTANCE: f32 = 0.004;
/// Default smallest inlier share of the final check.
pub const DEFAULT_MIN_INLIER_FRACTION: f32 = 0.6;
/// Default radius within which a bust face vertex counts as covered by an aligned non-hair point
/// (metres, bust frame).
pub const DEFAULT_FACE_RADIUS: f32 = 0.015;
/// Default smallest share of the bust's face vertices covered after alignment.
pub const DEFAULT_MIN_FACE_COVERAGE: f32 = 0.8;
/// Default start angles about each axis (degrees).
pub const DEFAULT_START_ANGLES_DEG: [f32; 3] = [-20.0, 0.0, 20.0];

/// Options of [`align_to_bust`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
#[non_exhaustive]
pub struct AlignOptions {
    /// Cap on non-hair points in the final ICP ([`DEFAULT_MAX_POINTS`]).
    pub max_points: usize,
    /// Cap on points per geometric start ([`DEFAULT_START_POINTS`]).
    pub start_points: usize,
    /// Final ICP iterations ([`DEFAULT_ITERATIONS`]).
    pub iterations: usize,
    /// ICP iterations per start ([`DEFAULT_START_ITERATIONS`]).
    pub start_iterations: usize,
    /// Trim factor on the median distance ([`DEFAULT_TRIM_FACTOR`]).
    pub trim_factor: f32,
    /// Smallest trim distance ([`DEFAULT_MIN_TRIM`]).
    ///
    /// # Units
    /// Metres (bust frame).
    pub min_trim: f32,
    /// Inlier distance of the final check ([`DEFAULT_INLIER_DISTANCE`]).
    ///
    /// # Units
    /// Metres (bust frame).
    pub inlier_distance: f32,
    /// Smallest inlier share ([`DEFAULT_MIN_INLIER_FRACTION`]) of a bounding-box or landmark
    /// start and of the final fit from one. A [`Start::Given`] (a frame that
    /// [`crate::canonical_frame`] verified on the face) answers to the face coverage alone:
    /// in a half body's crop the shirt, the arms and the hair on the shoulders are non-hair
    /// points off the bust, so a right fit can have under 60 % inliers.
    pub min_inlier_fraction: f32,
    /// Coverage radius of the face check ([`DEFAULT_FACE_RADIUS`]).
    ///
    /// # Units
    /// Metres (bust frame).
    pub face_radius: f32,
    /// Smallest share of [`BustRef::face_vertices`] within `face_radius` of an aligned non-hair
    /// point ([`DEFAULT_MIN_FACE_COVERAGE`]): a head shows its face.
    pub min_face_coverage: f32,
    /// Start rotation angles about each of X, Y, Z ([`DEFAULT_START_ANGLES_DEG`]).
    ///
    /// # Units
    /// Degrees.
    pub start_angles_deg: Vec<f32>,
}

impl Default for AlignOptions {
    fn default() -> Self {
        AlignOptions {
            max_points: DEFAULT_MAX_POINTS,
            start_points: DEFAULT_START_POINTS,
            iterations: DEFAULT_ITERATIONS,
            start_iterations: DEFAULT_START_ITERATIONS,
            trim_factor: DEFAULT_TRIM_FACTOR,
            min_trim: DEFAULT_MIN_TRIM,
            inlier_distance: DEFAULT_INLIER_DISTANCE,
            min_inlier_fraction: DEFAULT_MIN_INLIER_FRACTION,
            face_radius: DEFAULT_FACE_RADIUS,
            min_face_coverage: DEFAULT_MIN_FACE_COVERAGE,
            start_angles_deg: DEFAULT_START_ANGLES_DEG.to_vec(),
        }
    }
}

impl AlignOptions {
    /// Sets [`AlignOptions::max_points`].
    pub fn with_max_points(mut self, v: usize) -> Self {
        self.max_points = v;
        self
    }
    /// Sets [`AlignOptions::iterations`].
    pub fn with_iterations(mut self, v: usize) -> Self {
        self.iterations = v;
        self
    }
    /// Sets [`AlignOptions::start_angles_deg`] (degrees).
    pub fn with_start_angles_deg(mut self, v: Vec<f32>) -> Self {
        self.start_angles_deg = v;
        self
    }
    /// Sets [`AlignOptions::min_inlier_fraction`].
    pub fn with_min_inlier_fraction(mut self, v: f32) -> Self {
        self.min_inlier_fraction = v;
        self
    }
}

/// What the alignment did.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AlignReport {
    /// Non-hair points used by the final ICP.
    pub points: usize,
    /// Starts tried.
    pub starts: usize,
    /// Share of final points within `inlier_distance` of the bust.
    pub inlier_fraction: f64,
    /// Share of the bust's face vertices within `face_radius` of an aligned non-hair point.
    pub face_coverage: f64,
    /// Scale of the initial guess that won.
    pub initial_scale: f64,
    /// Per landmark (in [`LANDMARK_NAMES`] order): distance after alignment between the mapped
    /// input landmark and the bust's (for [`LandmarkSource::Geometric`]: the bust's landmarks as
    /// [`detect_landmarks`] finds them), when both exist (metres).
    pub landmark_residuals_m: [Option<f64>; 4],
    /// Human-readable notes (fallbacks taken).
    pub warnings: Vec<String>,
    /// Landmarks found by [`detect_landmarks`] on the input (its frame) when no landmarks were
    /// given, whether or not their start won.
    #[serde(default)]
    pub detected_landmarks: Option<Landmarks>,
}

/// The alignment of a full mesh to the bust.
#[derive(Clone, Debug, PartialEq)]
pub struct Alignment {
    /// Full-mesh frame → bust frame.
    pub similarity: Similarity,
    /// RMS of the trimmed ICP distances at the end.
    ///
    /// # Units
    /// Metres (bust frame).
    pub rms_m: f64,
    /// The landmark source that ran.
    pub landmark_source: LandmarkSource,
    /// ICP iterations of the final refinement.
    pub iterations: usize,
    /// Details.
    pub report: AlignReport,
}

/// ICP iterations of every geometric start before pruning.
const ROUND1_ITERATIONS: usize = 5;
/// Geometric starts kept after the first round.
const KEEP: usize = 4;

/// Total order on f64 (`f64::total_cmp`) for sorting.
#[derive(PartialEq)]
struct OrdF64(f64);
impl Eq for OrdF64 {}
impl PartialOrd for OrdF64 {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for OrdF64 {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&other.0)
    }
}

pub(crate) struct IcpResult {
    pub(crate) sim: Similarity,
    pub(crate) rms: f64,
    pub(crate) inliers: usize,
    pub(crate) iterations: usize,
}

/// Which ICP pairs are kept each iteration.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Trim {
    /// Pairs within `max(factor · median distance, min)` (metres).
    Median { factor: f64, min: f64 },
}

pub(crate) fn subsample(points: &[Vec3], cap: usize) -> Vec<Vec3> {
    if points.len() <= cap || cap == 0 {
        return points.to_vec();
    }
    // Deterministic even stride over the vertex order (no RNG needed).
    let n = points.len();
    (0..cap).map(|k| points[(k * n) / cap]).collect()
}

fn face_normal(q: &MeshQuery, f: u32) -> Vec3 {
    let t = q.triangles()[f as usize];
    let p = q.positions();
    let (a, b, c) = (p[t[0] as usize], p[t[1] as usize], p[t[2] as usize]);
    (b - a).cross(c - a).normalize_or_zero()
}

fn icp(
    src: &[Vec3],
    bust: &MeshQuery,
    init: Similarity,
    iterations: usize,
    opts: &AlignOptions,
) -> IcpResult {
    let trim = Trim::Median {
        factor: opts.trim_factor as f64,
        min: opts.min_trim as f64,
    };
    icp_with(src, bust, init, iterations, trim, opts.inlier_distance)
}

/// Point-to-plane similarity ICP of `src` onto `bust` from `init` (see the module docs), with
/// the pair selection `trim`; the final score counts points within `inlier_distance` (metres).
pub(crate) fn icp_with(
    src: &[Vec3],
    bust: &MeshQuery,
    init: Similarity,
    iterations: usize,
    trim: Trim,
    inlier_distance: f32,
) -> IcpResult {
    let mut hints = vec![u32::MAX; src.len()];
    let (sim, it_done) = icp_iterate(src, bust, init, iterations, trim, &mut hints);
    // Final score.
    let ds: Vec<f64> = src
        .par_iter()
        .zip(&hints)
        .map(|(p, &hint)| bust.closest_point_hinted(sim.apply(*p), hint).distance as f64)
        .collect();
    let inl: Vec<f64> = ds
        .iter()
        .copied()
        .filter(|d| *d <= inlier_distance as f64)
        .collect();
    let rms = if inl.is_empty() {
        f64::INFINITY
    } else {
        (inl.iter().map(|d| d * d).sum::<f64>() / inl.len() as f64).sqrt()
    };
    IcpResult {
        sim,
        rms,
        inliers: inl.len(),
        iterations: it_done,
    }
}

/// The iterations of [`icp_with`] without its final score: the transform and the iterations
/// run. `hints` (one per point, `u32::MAX` for none) holds each point's closest face, updated
/// every iteration: a moved point's last face bounds its next search.
fn icp_iterate(
    src: &[Vec3],
    bust: &MeshQuery,
    init: Similarity,
    iterations: usize,
    trim: Trim,
    hints: &mut [u32],
) -> (Similarity, usize) {
    let mut sim = init;
    let mut it_done = 0;
    for _ in 0..iterations {
        it_done += 1;
        let pairs: Vec<(DVec3, DVec3, DVec3, f64)> = src
            .par_iter()
            .zip(hints.par_iter_mut())
            .map(|(p, hint)| {
                let x = sim.apply(*p);
                let c = bust.closest_point_hinted(x, *hint);
                *hint = c.face;
                let n = face_normal(bust, c.face);
                (
                    x.as_dvec3(),
                    c.point.as_dvec3(),
                    n.as_dvec3(),
                    c.distance as f64,
                )
            })
            .collect();
        let mut ds: Vec<f64> = pairs.iter().map(|p| p.3).collect();
        ds.sort_by(f64::total_cmp);
        let trim = match trim {
            Trim::Median { factor, min } => {
                (factor * ds.get(ds.len() / 2).copied().unwrap_or(0.0)).max(min)
            }
        };
        let kept: Vec<&(DVec3, DVec3, DVec3, f64)> = pairs
            .iter()
            .filter(|p| p.3 <= trim && p.2 != DVec3::ZERO)
            .collect();
        if kept.len() < 7 {
            break;
        }
        let pairs: Vec<(DVec3, DVec3, DVec3)> = kept.iter().map(|p| (p.0, p.1, p.2)).collect();
        let Some((upd, converged)) = point_to_plane_step(&pairs) else {
            break;
        };
        sim = upd.after(&sim);
        if converged {
            break;
        }
    }
    (sim, it_done)
}

/// One linearised point-to-plane similarity step on pairs `(x, q, n)` (moving point, target
/// point, target unit normal; see the module docs, step 3): the update to apply after the
/// current transform, and whether it is below the convergence threshold. `None` with fewer
/// than 7 pairs or a singular system.
pub(crate) fn point_to_plane_step(pairs: &[(DVec3, DVec3, DVec3)]) -> Option<(Similarity, bool)> {
    weighted_point_to_plane_step(pairs, None)
}

/// [`point_to_plane_step`] with a weight per pair (`None` = all 1): minimises
/// `Σ wᵢ (residualᵢ)²`.
pub(crate) fn weighted_point_to_plane_step(
    pairs: &[(DVec3, DVec3, DVec3)],
    weights: Option<&[f64]>,
) -> Option<(Similarity, bool)> {
    if pairs.len() < 7 {
        return None;
    }
    let w = |i: usize| weights.map_or(1.0, |w| w[i]);
    let wsum: f64 = (0..pairs.len()).map(w).sum();
    if wsum.is_nan() || wsum <= 0.0 {
        return None;
    }
    let c = match weights {
        None => pairs.iter().map(|p| p.0).sum::<DVec3>() / pairs.len() as f64,
        Some(_) => {
            pairs
                .iter()
                .enumerate()
                .map(|(i, p)| p.0 * w(i))
                .sum::<DVec3>()
                / wsum
        }
    };
    let mut ata = nalgebra::SMatrix::<f64, 7, 7>::zeros();
    let mut atb = nalgebra::SVector::<f64, 7>::zeros();
    let mut ext2 = 0.0;
    for (i, (x, q, n)) in pairs.iter().enumerate() {
        let r = *x - c;
        let wi = w(i);
        ext2 += wi * r.length_squared();
        let cr = r.cross(*n);
        let j = nalgebra::SVector::<f64, 7>::from([cr.x, cr.y, cr.z, n.x, n.y, n.z, r.dot(*n)]);
        let b = -(*x - *q).dot(*n);
        ata += j * j.transpose() * wi;
        atb += j * (b * wi);
    }
    let ext2 = match weights {
        None => ext2,
        Some(_) => ext2 * pairs.len() as f64 / wsum,
    };
    // Tikhonov on the scale and rotation terms, relative to the data's extent.
    let reg = 1e-9 * ext2.max(1e-12);
    for k in 0..7 {
        ata[(k, k)] += reg;
    }
    let ch = ata.cholesky()?;
    let x = ch.solve(&atb);
    let omega = DVec3::new(x[0], x[1], x[2]);
    let tau = DVec3::new(x[3], x[4], x[5]);
    let sigma = x[6].clamp(-0.2, 0.2);
    let rot = DQuat::from_scaled_axis(omega);
    let s1 = 1.0 + sigma;
    let upd = Similarity::new(s1, rot, c - rot * c * s1 + tau);
    let extent = (ext2 / pairs.len() as f64).sqrt().max(1e-9);
    let converged = omega.length() < 1e-6 && tau.length() < 1e-6 * extent && sigma.abs() < 1e-6;
    Some((upd, converged))
}

/// Robust similarity ICP of `src` onto `bust` (point-to-plane, IRLS with Cauchy weights
/// `w = 1 / (1 + (d/c)²)`, `d` the signed point-to-plane residual, positive outside the bust;
/// inside, the kernel is `3c`), the kernel width `c` annealed from `c0` by ×0.7 per iteration
/// down to `c_min` (metres): far points (hair, clothes) weigh little once near, the start may
/// be centimetres off, and skin pushed inside the bust keeps its pull. Returns the transform.
pub(crate) fn icp_robust(
    src: &[Vec3],
    bust: &MeshQuery,
    init: Similarity,
    iterations: usize,
    c0: f64,
    c_min: f64,
) -> Similarity {
    let mut sim = init;
    let mut c = c0;
    // Each point's closest face of the last iteration: the point moved little since, so that
    // face bounds the next search (the same answers, fewer tree nodes opened).
    let mut hints = vec![u32::MAX; src.len()];
    for _ in 0..iterations {
        let pairs: Vec<(DVec3, DVec3, DVec3)> = src
            .par_iter()
            .zip(hints.par_iter_mut())
            .map(|(p, hint)| {
                let x = sim.apply(*p);
                let cp = bust.closest_point_hinted(x, *hint);
                *hint = cp.face;
                let n = face_normal(bust, cp.face);
                (x.as_dvec3(), cp.point.as_dvec3(), n.as_dvec3())
            })
            .filter(|p| p.2 != DVec3::ZERO)
            .collect();
        // Outside the bust (d > 0) lie hair and clothes as well as skin: the kernel is `c`.
        // Inside it lies nothing the mesh should have there, so those residuals keep a kernel
        // three times wider: this stops the inward pull of hair from shrinking the fit.
        let (inv_out, inv_in) = (1.0 / (c * c), 1.0 / (9.0 * c * c));
        let weights: Vec<f64> = pairs
            .iter()
            .map(|(x, q, n)| {
                let d = (*x - *q).dot(*n);
                1.0 / (1.0 + d * d * if d > 0.0 { inv_out } else { inv_in })
            })
            .collect();
        let Some((upd, converged)) = weighted_point_to_plane_step(&pairs, Some(&weights)) else {
            break;
        };
        sim = upd.after(&sim);
        if converged && c <= c_min {
            break;
        }
        c = (c * 0.7).max(c_min);
    }
    sim
}

/// Share of `face` points within `radius` of some `sim(pts[i])` (brute force, parallel).
fn face_coverage(face: &[Vec3], pts: &[Vec3], sim: &Similarity, radius: f32) -> f64 {
    let aligned: Vec<Vec3> = pts.iter().map(|p| sim.apply(*p)).collect();
    let r2 = radius * radius;
    let covered = face
        .par_iter()
        .filter(|v| aligned.iter().any(|a| (*a - **v).length_squared() <= r2))
        .count();
    covered as f64 / face.len().max(1) as f64
}

fn bbox(points: &[Vec3]) -> (Vec3, Vec3) {
    points.iter().fold(
        (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
        |(lo, hi), p| (lo.min(*p), hi.max(*p)),
    )
}

/// Coarse guess under a start rotation `r`: the non-hair bbox (after rotating about its
/// centroid) matched to the bust's.
fn bbox_guess(src: &[Vec3], bust_lo: Vec3, bust_hi: Vec3, r: DQuat) -> Similarity {
    let c = centroid(src.iter().copied())
        .unwrap_or(Vec3::ZERO)
        .as_dvec3();
    let rot0 = Similarity::new(1.0, r, c - r * c);
    let moved: Vec<Vec3> = src.iter().map(|p| rot0.apply(*p)).collect();
    let (lo, hi) = bbox(&moved);
    let (e, be) = ((hi - lo).as_dvec3(), (bust_hi - bust_lo).as_dvec3());
    let s = ((be.x / e.x.max(1e-12)) * (be.y / e.y.max(1e-12))).sqrt();
    let s = if s.is_finite() && s > 0.0 { s } else { 1.0 };
    let src_anchor = DVec3::new(
        0.5 * (lo.x + hi.x) as f64,
        lo.y as f64,
        0.5 * (lo.z + hi.z) as f64,
    );
    let dst_anchor = DVec3::new(
        0.5 * (bust_lo.x + bust_hi.x) as f64,
        bust_lo.y as f64,
        0.5 * (bust_lo.z + bust_hi.z) as f64,
    );
    let scale = Similarity::new(s, DQuat::IDENTITY, dst_anchor - src_anchor * s);
    scale.after(&rot0)
}

/// Back-projects per-view 2D landmarks onto `full` (its frame): for each view the mesh is
/// rasterised, the landmark pixel (or the nearest covered pixel within 3 px) gives a face and
/// barycentrics, hence a surface point; the points of one landmark over views are averaged.
pub fn back_project(
    full: &TriMesh,
    views: &[ViewLandmarks],
) -> Result<[Option<Vec3>; 4], AlignError> {
    let mut acc = [(DVec3::ZERO, 0usize); 4];
    for vl in views {
        if vl.points.iter().all(|p| p.is_none()) {
            continue;
        }
        let g = rasterize(full, &vl.view.camera, &RasterOptions::default()).map_err(|e| {
            AlignError::Landmarks {
                what: format!("view {}", vl.view.name),
                reason: format!("cannot render the input in it: {e}"),
            }
        })?;
        for (k, p) in vl.points.iter().enumerate() {
            let Some(px) = p else { continue };
            if !px.is_finite() {
                return Err(AlignError::Landmarks {
                    what: format!("view {}", vl.view.name),
                    reason: format!("the {} pixel is not finite", LANDMARK_NAMES[k]),
                });
            }
            let (x0, y0) = (px.x.floor() as i64, px.y.floor() as i64);
            let mut best: Option<(i64, usize)> = None;
            for dy in -3i64..=3 {
                for dx in -3i64..=3 {
                    let (x, y) = (x0 + dx, y0 + dy);
                    if x < 0 || y < 0 || x >= g.width as i64 || y >= g.height as i64 {
                        continue;
                    }
                    let i = g.index(x as u32, y as u32);
                    if g.face_id[i] != NO_FACE {
                        let d = dx * dx + dy * dy;
                        if best.is_none_or(|(bd, _)| d < bd) {
                            best = Some((d, i));
                        }
                    }
                }
            }
            if let Some((_, i)) = best
                && let Some(sp) = g.surface_point(full, i)
            {
                acc[k].0 += sp.as_dvec3();
                acc[k].1 += 1;
            }
        }
    }
    Ok(acc.map(|(s, n)| (n > 0).then(|| (s / n as f64).as_vec3())))
}

fn landmark_guess(src: [Option<Vec3>; 4], bust: &Landmarks) -> Option<Similarity> {
    let (Some(le), Some(re)) = (src[0], src[1]) else {
        return None;
    };
    let ipd = (le - re).length() as f64;
    if ipd.is_nan() || ipd <= 0.0 {
        return None;
    }
    let scale = bust.ipd() as f64 / ipd;
    let dst = bust.as_array();
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for k in 0..4 {
        if let (Some(s), Some(d)) = (src[k], dst[k]) {
            a.push(s.as_dvec3());
            b.push(d.as_dvec3());
        }
    }
    Similarity::umeyama(&a, &b, None, Some(scale))
}

/// Where the ICP starts when no landmarks are given (or theirs fails).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Start {
    /// Bounding-box guesses under the grid of start rotations (the module docs, step 2): the
    /// mesh is roughly upright in its own frame.
    BoundingBox,
    /// This similarity (e.g. the identity for a mesh [`crate::canonical_frame`] has already
    /// brought near the bust); the bounding-box guesses run only when its ICP fails the
    /// checks.
    Given(Similarity),
}

/// Aligns `full` (its own frame) to `bust` from bounding-box starts ([`Start::BoundingBox`]).
/// See the module docs for the method and [`align_to_bust_from`].
pub fn align_to_bust(
    full: &TriMesh,
    hair: &HairRegion,
    bust: &BustRef,
    landmarks: LandmarkInput,
    opts: &AlignOptions,
) -> Result<Alignment, AlignError> {
    align_to_bust_from(full, hair, bust, landmarks, Start::BoundingBox, opts)
}

/// Aligns `full` (its own frame) to `bust` from `start` (landmarks, when given, go first). See
/// the module docs for the method.
///
/// # Errors
/// [`AlignError::NoHair`]-free inputs only: `hair` must come from [`crate::hair_region`] on
/// `full`. [`AlignError::NotAHead`] when too few non-hair points, or when the best alignment
/// leaves fewer than `min_inlier_fraction` of them on the bust; [`AlignError::Landmarks`] for
/// unusable landmark input.
pub fn align_to_bust_from(
    full: &TriMesh,
    hair: &HairRegion,
    bust: &BustRef,
    landmarks: LandmarkInput,
    start: Start,
    opts: &AlignOptions,
) -> Result<Alignment, AlignError> {
    if hair.hair.len() != full.vertex_count() {
        return Err(AlignError::Mismatch {
            region_vertices: hair.hair.len(),
            mesh_vertices: full.vertex_count(),
        });
    }
    let wp = hair.welded.positions();
    let mut used = vec![false; wp.len()];
    for t in hair.welded.triangles() {
        for &i in t {
            used[i as usize] = true;
        }
    }
    let skin: Vec<Vec3> = (0..wp.len())
        .filter(|&i| used[i] && !hair.welded_hair[i])
        .map(|i| wp[i])
        .collect();
    if skin.len() < 50 {
        return Err(AlignError::NotAHead {
            reason: format!(
                "only {} non-hair vertices: the face/neck must be visible to align to the bust",
                skin.len()
            ),
        });
    }
    let mut report = AlignReport::default();
    let (mut src_lm, mut source) = match &landmarks {
        LandmarkInput::None => (None, LandmarkSource::None),
        LandmarkInput::Points(l) => (Some(l.as_array()), LandmarkSource::Points),
        LandmarkInput::Views(v) => (Some(back_project(full, v)?), LandmarkSource::Views),
    };
    let q = bust.query();
    let face_pts: Vec<Vec3> = bust
        .face_vertices()
        .iter()
        .map(|&i| bust.mesh.positions()[i as usize])
        .collect();
    let small = subsample(&skin, opts.start_points.max(50));
    let big = subsample(&skin, opts.max_points.max(50));
    let mut candidates: Vec<(Similarity, f64)> = Vec::new();
    let mut landmark_start = None;
    if let Some(lm) = src_lm {
        match landmark_guess(lm, &bust.landmarks) {
            Some(g) => landmark_start = Some(g),
            None => report.warnings.push(format!(
                "landmarks from {} lack both eyes on the mesh; geometric starts used",
                source.name()
            )),
        }
    }
    let mut best: Option<IcpResult> = None;
    let mut initial_scale = 1.0;
    if let Some(g) = landmark_start {
        initial_scale = g.scale;
        let r = icp(&small, q, g, opts.start_iterations, opts);
        candidates.push((g, r.rms));
        best = Some(r);
        let ok = best.as_ref().is_some_and(|b| {
            b.inliers as f64 >= opts.min_inlier_fraction as f64 * small.len() as f64
                && face_coverage(&face_pts, &big, &b.sim, opts.face_radius)
                    >= opts.min_face_coverage as f64
        });
        if !ok {
            report.warnings.push(format!(
                "the {} landmarks gave a poor start; geometric starts used",
                source.name()
            ));
            best = None;
        }
    }
    // A given start whose fit failed the inlier share (clothes, arms or hair filling the crop)
    // still competes with the bounding-box starts on face coverage.
    let mut given: Option<(Similarity, IcpResult)> = None;
    let mut from_given = false;
    if best.is_none()
        && let Start::Given(g) = start
    {
        let r = icp(&small, q, g, opts.start_iterations, opts);
        candidates.push((g, r.rms));
        let ok = face_coverage(&face_pts, &big, &r.sim, opts.face_radius)
            >= opts.min_face_coverage as f64;
        if ok {
            initial_scale = g.scale;
            best = Some(r);
            from_given = true;
        } else {
            report
                .warnings
                .push("the given start gave a poor fit; bounding-box starts used".into());
            given = Some((g, r));
        }
    }
    if best.is_none() {
        let (blo, bhi) = bust.mesh.bounding_box();
        let angles: Vec<f64> = if opts.start_angles_deg.is_empty() {
            vec![0.0]
        } else {
            opts.start_angles_deg
                .iter()
                .map(|a| (*a as f64).to_radians())
                .collect()
        };
        // Round 1: every start, a few iterations on half the start points; round 2: the best
        // `KEEP` continue on all start points.
        let tiny = subsample(&small, small.len() / 2);
        let mut results: Vec<(Similarity, IcpResult)> = Vec::new();
        for &ax in &angles {
            for &ay in &angles {
                for &az in &angles {
                    let r = DQuat::from_euler(glam::EulerRot::XYZ, ax, ay, az);
                    let init = bbox_guess(&small, blo, bhi, r);
                    let res = icp(&tiny, q, init, ROUND1_ITERATIONS, opts);
                    candidates.push((init, res.rms));
                    results.push((init, res));
                }
            }
        }
        let key = |r: &IcpResult| (std::cmp::Reverse(r.inliers), OrdF64(r.rms));
        results.sort_by_key(|a| key(&a.1));
        results.truncate(KEEP);
        for (init, r0) in results {
            let r = icp(&small, q, r0.sim, opts.start_iterations, opts);
            let better = match &best {
                None => true,
                Some(b) => (r.inliers, -r.rms) > (b.inliers, -b.rms),
            };
            if better {
                initial_scale = init.scale;
                best = Some(r);
            }
        }
    }
    if let Some((g, r)) = given {
        let cov = |b: &IcpResult| face_coverage(&face_pts, &big, &b.sim, opts.face_radius);
        if best.as_ref().is_none_or(|b| cov(&r) > cov(b)) {
            report.warnings.push(
                "the given start covers the face better than the bounding-box starts; kept".into(),
            );
            initial_scale = g.scale;
            best = Some(r);
        }
    }
    // Geometric landmarks: detected on the coarsely aligned input and, by the same detector,
    // on the bust; their start competes with the coarse result like user landmarks would.
    let mut lm_targets = bust.landmarks;
    if matches!(landmarks, LandmarkInput::None)
        && let Some((coarse_sim, coarse_inliers, coarse_rms)) =
            best.as_ref().map(|b| (b.sim, b.inliers, b.rms))
    {
        let aligned: Vec<Vec3> = skin.par_iter().map(|p| coarse_sim.apply(*p)).collect();
        let det_in = detect_landmarks(&aligned, &bust.landmarks);
        let det_bust = detect_landmarks(bust.mesh.positions(), &bust.landmarks);
        if let (Some(di), Some(db)) = (det_in, det_bust) {
            let back = coarse_sim.inverse();
            let in_frame = Landmarks {
                left_eye: back.apply(di.left_eye),
                right_eye: back.apply(di.right_eye),
                nose_tip: di.nose_tip.map(|p| back.apply(p)),
                chin: di.chin.map(|p| back.apply(p)),
            };
            report.detected_landmarks = Some(in_frame);
            if let Some(g) = landmark_guess(in_frame.as_array(), &db) {
                let r = icp(&small, q, g, opts.start_iterations, opts);
                candidates.push((g, r.rms));
                // Ties (both starts reach the same optimum, up to rounding) go to the landmarks.
                if r.inliers >= coarse_inliers && r.rms <= GEOMETRIC_RMS_TIE * coarse_rms {
                    initial_scale = g.scale;
                    best = Some(r);
                    source = LandmarkSource::Geometric;
                    src_lm = Some(in_frame.as_array());
                    lm_targets = db;
                } else {
                    report.warnings.push(format!(
                        "the geometric landmarks' start did no better than the coarse start ({} vs {} inliers, RMS {:.3} vs {:.3} mm); not used",
                        r.inliers,
                        coarse_inliers,
                        r.rms * 1e3,
                        coarse_rms * 1e3
                    ));
                }
            }
        }
    }
    let start = best.map(|b| b.sim).unwrap_or(Similarity::IDENTITY);
    let fin = icp(&big, q, start, opts.iterations, opts);
    report.points = big.len();
    report.starts = candidates.len();
    report.initial_scale = initial_scale;
    report.inlier_fraction = fin.inliers as f64 / big.len().max(1) as f64;
    if let Some(lm) = src_lm {
        let dst = lm_targets.as_array();
        for k in 0..4 {
            if let (Some(s), Some(d)) = (lm[k], dst[k]) {
                report.landmark_residuals_m[k] = Some((fin.sim.apply(s) - d).length() as f64);
            }
        }
    }
    report.face_coverage = face_coverage(&face_pts, &big, &fin.sim, opts.face_radius);
    if report.face_coverage < opts.min_face_coverage as f64 {
        return Err(AlignError::NotAHead {
            reason: format!(
                "after alignment only {:.0}% of the bust's {} face vertices have a non-hair point within {} m (need {:.0}%): is the face visible and the mesh a head?",
                100.0 * report.face_coverage,
                face_pts.len(),
                opts.face_radius,
                100.0 * opts.min_face_coverage
            ),
        });
    }
    if !from_given && report.inlier_fraction < opts.min_inlier_fraction as f64 {
        return Err(AlignError::NotAHead {
            reason: format!(
                "after alignment only {:.0}% of the {} non-hair points lie within {} m of the bust (need {:.0}%): the mesh does not look like a head on a bust",
                100.0 * report.inlier_fraction,
                big.len(),
                opts.inlier_distance,
                100.0 * opts.min_inlier_fraction
            ),
        });
    }
    Ok(Alignment {
        similarity: fin.sim,
        rms_m: fin.rms,
        landmark_source: source,
        iterations: fin.iterations,
        report,
    })
}
