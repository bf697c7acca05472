//! The canonical head frame: from the frame an image-to-3D model chose to a coarse bust frame.
//!
//! Image-to-3D models write their meshes in frames of their own: +Y or +Z up, the subject facing
//! ±X or ±Z, in metres, centimetres or normalised into a unit cube, tilted by a few degrees, and
//! holding a head, a bust, a half body or a whole body. [`canonical_frame`] finds, with geometry
//! alone (no colours, no landmarks), the similarity that brings such a mesh roughly into the
//! bust frame (metres, +Y up, face toward +Z, head on the template's head), so that the hair
//! region, the bust ICP and the subtraction can run on the head alone.
//!
//! 1. **Pieces**: connected pieces of the (welded) mesh; flat pieces (the spread of their
//!    surface along its thinnest principal axis below 8 % of the widest: a background slab, a
//!    card) and pieces with less than `min_piece_share` of the largest other piece's area
//!    (floaters, background specks) are ignored.
//! 2. **Samples**: `samples` points spread over the kept faces in proportion to area
//!    (systematic sampling of the cumulative area, a fixed low-discrepancy point per face visit:
//!    no random numbers).
//! 3. **Lateral axis**: a body is mirror-symmetric about its sagittal plane. For each input axis
//!    `a`, the samples are reflected about a plane started normal to `a` and re-fitted six
//!    times from the better half of (sample, nearest sample to its reflection) pairs: normal
//!    along their mean sign-aligned difference, offset the mean of their mid-points (this takes
//!    out tilts about the other two axes). The score is the median pair distance over the
//!    samples' RMS radius; the axes are tried in order of it, the next ones only while no
//!    hypothesis reached a clear face ([`CONFIDENT_FACE_SCORE`]).
//! 4. **Up and scale by the width profile**: for each of the four up directions `±b, ±c`
//!    normal to the fitted lateral axis, the lateral half-width of the samples per 1 cm height
//!    bin (95th percentile of `|x − x_sym|`, clipped at the template's widest half-width) is
//!    compared, from the top down, with the bust template's over a log grid of scales (metres
//!    per input unit, mesh heights of `min_height_m`…`max_height_m`) and hair heights above the
//!    crown (0–`max_hair_top_m`): `E = mean_j min(|w_mesh(j + h₀) − w_bust(j)|, cap)`, bins
//!    below the mesh's bottom counted with a fixed penalty (a head-only mesh has no
//!    shoulders). The best scale of each band of ratio `scale_band_ratio` is kept, however
//!    poor its `E`: the ICP converges from within ±15 % of the scale, and hair changes the
//!    head's outline (a big afro or curls match no bust profile), so the global minimum is not
//!    always the right one.
//! 5. **Verification by ICP**: each kept (up, scale, hair height) with both facings `±` (the
//!    third axis) is started twice at the template, the symmetry plane on x = 0 and the most
//!    frontal sample of the midline strip (±3 cm) between the eyes and the chin on the
//!    template's (the nose: hair hangs behind or beside it; the head's depth centre when the
//!    strip is empty), once with the profile's crown on the template's top and once with the
//!    most frontal midline sample of a band 4 cm wider on the template's nose height (big
//!    curls, an afro or long hair put the profile's crown centimetres off; the nose does not
//!    move with the hair). Each start runs a robust similarity ICP onto the bust
//!    (point-to-plane, Cauchy weights whose width anneals from 3 cm to 3 mm: hair and clothes
//!    weigh little once near; when the mesh has colours, the samples of the colour cluster
//!    that holds the hypothesis' crown — the hair's — are left out of the ICP and the face
//!    score, the two clusters coming from a seedless 2-means of the vertex colours): a few
//!    iterations for every hypothesis on at most 2000 (evenly strided) of the whole-mesh
//!    samples inside the template's box, scored on all of them, then `icp_iterations` on
//!    `icp_samples` fresh samples of the faces inside the box for the best four. The **face
//!    score** of a result is the mean over the bust's face vertices
//!    ([`BustRef::face_vertices`]) of
//!    `exp(−d²/2σ²)`, `d` the distance to the tangent plane of the nearest aligned sample (0
//!    when none is within 2 cm), `σ` = `face_sigma_m`: the nose, lips and chin match only in
//!    the right frame. The best score wins; below `min_face_score` the mesh is not a head seen
//!    from the front ([`AlignError::NotAHead`]).
//!
//! The result's crop height is the template's bottom minus `crop_margin_m`: below it lie
//! torso, arms and legs, which the bust does not model and which must not reach ICP or Ω.

use glam::{DMat3, DQuat, DVec3, Vec3};
use hair_mesh::TriMesh;
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use rayon::prelude::*;

use crate::AlignError;
use crate::align::{BustRef, icp_robust};
use crate::similarity::Similarity;

/// Default number of area samples for the profile and the symmetry.
pub const DEFAULT_SAMPLES: usize = 16_000;
/// Default number of samples of the faces inside the template's box per ICP hypothesis.
pub const DEFAULT_ICP_SAMPLES: usize = 3_000;
/// Default smallest piece area kept, relative to the largest piece.
pub const DEFAULT_MIN_PIECE_SHARE: f32 = 0.02;
/// Default smallest mesh height considered (metres): a head without neck.
pub const DEFAULT_MIN_HEIGHT_M: f32 = 0.2;
/// Default largest mesh height considered (metres): a tall full body with raised hair.
pub const DEFAULT_MAX_HEIGHT_M: f32 = 2.3;
/// Default largest hair height above the crown (metres): a high bun or spikes.
pub const DEFAULT_MAX_HAIR_TOP_M: f32 = 0.2;
/// Default ratio of the scale bands that each keep their best scale.
pub const DEFAULT_SCALE_BAND_RATIO: f64 = 1.3;
/// Default ICP iterations per hypothesis.
pub const DEFAULT_ICP_ITERATIONS: usize = 12;
/// Default width of the face score's kernel (metres).
pub const DEFAULT_FACE_SIGMA_M: f32 = 0.003;
/// Default smallest face score of a head (right frames of the LRM-like cases score 0.62–0.96,
/// the best wrong frame of a head at most 0.51, a chair 0.39).
pub const DEFAULT_MIN_FACE_SCORE: f32 = 0.45;
/// Default crop margin below the template's bottom (metres).
pub const DEFAULT_CROP_MARGIN_M: f32 = 0.04;

/// Height bin of the width profiles (metres).
const BIN_M: f64 = 0.01;
/// Number of log-spaced scales searched.
const SCALE_STEPS: usize = 96;
/// Cap of a bin's width error (metres).
const PROFILE_CAP_M: f64 = 0.06;
/// Error of a template bin that lies below the mesh's bottom, in units of the cap.
const MISSING_PENALTY: f64 = 0.35;
/// A face score this high on the most symmetric axis ends the search (see
/// [`DEFAULT_MIN_FACE_SCORE`]).
const CONFIDENT_FACE_SCORE: f64 = 0.6;
/// Starting width of the robust ICP's kernel (metres).
const ROBUST_C0_M: f64 = 0.03;
/// Smallest width of the robust ICP's kernel (metres).
const ROBUST_C_MIN_M: f64 = 0.003;
/// A piece whose thinnest spread is below this share of its widest is flat (module docs, step
/// 1).
const FLAT_RATIO: f64 = 0.08;
/// ICP iterations of every hypothesis before pruning.
const ROUND1_ITERATIONS: usize = 4;
/// Most samples (evenly strided) of the ICP of every hypothesis before pruning; its face score
/// sees all of them.
const ROUND1_ICP_SAMPLES: usize = 2000;
/// Hypotheses refined after the first round, per lateral axis.
const REFINED: usize = 4;
/// A face vertex with no aligned sample within this distance scores 0 (metres).
const FACE_GATE_M: f32 = 0.02;

/// Options of [`canonical_frame`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
#[non_exhaustive]
pub struct CanonicalOptions {
    /// Area samples of the whole mesh ([`DEFAULT_SAMPLES`]).
    pub samples: usize,
    /// Samples of the faces inside the template's box per hypothesis ([`DEFAULT_ICP_SAMPLES`]).
    pub icp_samples: usize,
    /// Smallest kept piece area relative to the largest ([`DEFAULT_MIN_PIECE_SHARE`]).
    pub min_piece_share: f32,
    /// Smallest mesh height considered ([`DEFAULT_MIN_HEIGHT_M`]).
    ///
    /// # Units
    /// Metres.
    pub min_height_m: f32,
    /// Largest mesh height considered ([`DEFAULT_MAX_HEIGHT_M`]).
    ///
    /// # Units
    /// Metres.
    pub max_height_m: f32,
    /// Largest hair height above the crown ([`DEFAULT_MAX_HAIR_TOP_M`]).
    ///
    /// # Units
    /// Metres.
    pub max_hair_top_m: f32,
    /// Ratio of the scale bands that each keep their best scale
    /// ([`DEFAULT_SCALE_BAND_RATIO`]; larger = fewer hypotheses).
    pub scale_band_ratio: f64,
    /// ICP iterations per hypothesis ([`DEFAULT_ICP_ITERATIONS`]).
    pub icp_iterations: usize,
    /// Kernel width of the face score ([`DEFAULT_FACE_SIGMA_M`]).
    ///
    /// # Units
    /// Metres (bust frame).
    pub face_sigma_m: f32,
    /// Smallest face score of a head ([`DEFAULT_MIN_FACE_SCORE`]).
    pub min_face_score: f32,
    /// Crop margin below the template's bottom ([`DEFAULT_CROP_MARGIN_M`]).
    ///
    /// # Units
    /// Metres (bust frame).
    pub crop_margin_m: f32,
}

impl Default for CanonicalOptions {
    fn default() -> Self {
        CanonicalOptions {
            samples: DEFAULT_SAMPLES,
            icp_samples: DEFAULT_ICP_SAMPLES,
            min_piece_share: DEFAULT_MIN_PIECE_SHARE,
            min_height_m: DEFAULT_MIN_HEIGHT_M,
            max_height_m: DEFAULT_MAX_HEIGHT_M,
            max_hair_top_m: DEFAULT_MAX_HAIR_TOP_M,
            scale_band_ratio: DEFAULT_SCALE_BAND_RATIO,
            icp_iterations: DEFAULT_ICP_ITERATIONS,
            face_sigma_m: DEFAULT_FACE_SIGMA_M,
            min_face_score: DEFAULT_MIN_FACE_SCORE,
            crop_margin_m: DEFAULT_CROP_MARGIN_M,
        }
    }
}

impl CanonicalOptions {
    /// Sets [`CanonicalOptions::min_face_score`].
    pub fn with_min_face_score(mut self, v: f32) -> Self {
        self.min_face_score = v;
        self
    }
    /// Sets [`CanonicalOptions::crop_margin_m`] (metres).
    pub fn with_crop_margin_m(mut self, v: f32) -> Self {
        self.crop_margin_m = v;
        self
    }

    fn validate(&self) -> Result<(), AlignError> {
        let bad = |name: &'static str, value: f64, expected: &'static str| {
            Err(AlignError::InvalidOption {
                name,
                value: value.to_string(),
                expected,
            })
        };
        if self.samples < 500 {
            return bad("canonical.samples", self.samples as f64, "at least 500");
        }
        if self.icp_samples < 200 {
            return bad(
                "canonical.icp_samples",
                self.icp_samples as f64,
                "at least 200",
            );
        }
        if !(self.min_height_m > 0.0 && self.max_height_m > self.min_height_m) {
            return bad(
                "canonical.max_height_m",
                self.max_height_m as f64,
                "min_height_m > 0 and max_height_m > min_height_m (metres)",
            );
        }
        if !(self.scale_band_ratio > 1.01 && self.scale_band_ratio < 4.0) {
            return bad(
                "canonical.scale_band_ratio",
                self.scale_band_ratio,
                "a ratio in (1.01, 4)",
            );
        }
        if !(0.0..=1.0).contains(&self.min_piece_share) {
            return bad(
                "canonical.min_piece_share",
                self.min_piece_share as f64,
                "a share in [0, 1]",
            );
        }
        if !(self.face_sigma_m > 0.0 && self.face_sigma_m.is_finite()) {
            return bad(
                "canonical.face_sigma_m",
                self.face_sigma_m as f64,
                "a positive length in metres",
            );
        }
        if !(self.max_hair_top_m >= 0.0 && self.crop_margin_m >= 0.0) {
            return bad(
                "canonical.max_hair_top_m",
                self.max_hair_top_m as f64,
                "non-negative lengths in metres (also crop_margin_m)",
            );
        }
        Ok(())
    }
}

/// How much of a body the mesh holds, judged by how far it reaches below the chin after the
/// canonical alignment (in head heights `h` = crown − chin of the template).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BodyExtent {
    /// Ends above `chin − 0.6 h` (a head with its neck).
    Head,
    /// Ends above `chin − 1.2 h` (head, shoulders and upper chest).
    Bust,
    /// Ends above `chin − 4 h` (down to the waist or hips).
    HalfBody,
    /// Reaches further down.
    FullBody,
}

/// The frame [`canonical_frame`] found.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct CanonicalFrame {
    /// Input frame → coarse bust frame (the ICP result of the winning hypothesis).
    pub similarity: Similarity,
    /// The subject's up direction in the input frame (unit).
    pub up: Vec3,
    /// The direction the face looks toward in the input frame (unit).
    pub facing: Vec3,
    /// The input axis nearest to `up`, e.g. `+Y`.
    pub up_axis: String,
    /// The input axis nearest to `facing`, e.g. `-Z`.
    pub facing_axis: String,
    /// Input units per metre (`1 / similarity.scale`).
    pub units_per_metre: f64,
    /// The kept mesh's height along `up`.
    ///
    /// # Units
    /// Metres.
    pub height_m: f64,
    /// What the mesh holds.
    pub extent: BodyExtent,
    /// Bust-frame height below which the mesh is cropped away.
    ///
    /// # Units
    /// Metres (bust frame).
    pub crop_below_y_m: f32,
    /// Pieces ignored as floaters.
    pub ignored_pieces: usize,
    /// Their share of the total area, in `[0, 1]`.
    pub ignored_area_share: f64,
    /// Face score of the winner, in `[0, 1]`.
    pub face_score: f64,
    /// Best face score of a hypothesis with another up or facing direction, in `[0, 1]`.
    pub runner_up_score: f64,
    /// Hypotheses verified by ICP.
    pub hypotheses: usize,
    /// Per face of the mesh: in an ignored piece (floater, flat slab).
    #[serde(skip)]
    pub ignored_faces: Vec<bool>,
}

/// An oriented surface sample: position and unit normal (input frame).
#[derive(Clone, Copy, Debug)]
struct Sample {
    p: Vec3,
    n: Vec3,
    /// The face's colour cluster (module docs, step 5).
    cluster: bool,
}

/// Connected pieces of faces (union-find over shared vertices): per face its piece, per piece
/// its area.
fn pieces(mesh: &TriMesh, areas: &[f64]) -> (Vec<u32>, Vec<f64>) {
    let nv = mesh.vertex_count();
    let mut parent: Vec<u32> = (0..nv as u32).collect();
    fn find(p: &mut [u32], mut x: u32) -> u32 {
        while p[x as usize] != x {
            let q = p[x as usize];
            p[x as usize] = p[q as usize];
            x = q;
        }
        x
    }
    for t in mesh.triangles() {
        for (a, b) in [(t[0], t[1]), (t[1], t[2])] {
            let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
            if ra != rb {
                parent[ra.max(rb) as usize] = ra.min(rb);
            }
        }
    }
    let mut id = vec![u32::MAX; nv];
    let mut area: Vec<f64> = Vec::new();
    let face_piece: Vec<u32> = mesh
        .triangles()
        .iter()
        .zip(areas)
        .map(|(t, a)| {
            let r = find(&mut parent, t[0]) as usize;
            if id[r] == u32::MAX {
                id[r] = area.len() as u32;
                area.push(0.0);
            }
            area[id[r] as usize] += a;
            id[r]
        })
        .collect();
    (face_piece, area)
}

/// Per piece: flat (its area-weighted spread of face centroids along its thinnest principal
/// axis is below [`FLAT_RATIO`] of the spread along its widest: a background slab or a card,
/// not a body).
fn flat_pieces(mesh: &TriMesh, areas: &[f64], face_piece: &[u32], n: usize) -> Vec<bool> {
    // Per piece: Σw, Σw·c, Σw·c·cᵀ (f64, in face order).
    let mut acc = vec![(0.0f64, DVec3::ZERO, DMat3::ZERO); n];
    for (f, (&piece, &a)) in face_piece.iter().zip(areas).enumerate() {
        let [p0, p1, p2] = mesh.face_positions(f);
        let c = ((p0 + p1 + p2) / 3.0).as_dvec3();
        let e = &mut acc[piece as usize];
        e.0 += a;
        e.1 += c * a;
        e.2 += DMat3::from_cols(c * c.x, c * c.y, c * c.z) * a;
    }
    acc.iter()
        .map(|(w, s1, s2)| {
            if w.is_nan() || *w <= 0.0 {
                return false;
            }
            let m = *s1 / *w;
            let cov = *s2 / *w - DMat3::from_cols(m * m.x, m * m.y, m * m.z);
            let sym = nalgebra::Matrix3::from_fn(|i, j| cov.col(j)[i]);
            let ev = sym.symmetric_eigenvalues();
            let (lo, hi) = (ev.min().max(0.0), ev.max().max(0.0));
            hi > 0.0 && lo.sqrt() < FLAT_RATIO * hi.sqrt()
        })
        .collect()
}

/// `n` samples over the faces with `keep[f]`, in proportion to area: systematic sampling of
/// the cumulative area (offset ½), each visit placed at the `k`-th point of the R2
/// low-discrepancy sequence folded into the triangle, carrying `cluster(face)`.
/// Deterministic.
fn area_samples(
    mesh: &TriMesh,
    areas: &[f64],
    keep: impl Fn(usize) -> bool,
    cluster: &(dyn Fn(usize) -> bool + Sync),
    n: usize,
) -> Vec<Sample> {
    let total: f64 = areas
        .iter()
        .enumerate()
        .filter(|(f, _)| keep(*f))
        .map(|(_, a)| *a)
        .sum();
    if total.is_nan() || total <= 0.0 || n == 0 {
        return Vec::new();
    }
    let step = total / n as f64;
    let (a1, a2) = (0.754_877_666_246_692_7_f64, 0.569_840_290_998_053_3_f64);
    let mut out = Vec::with_capacity(n);
    let mut acc = 0.0;
    let mut next = 0.5 * step;
    let mut k = 0usize;
    for (f, a) in areas.iter().enumerate() {
        if !keep(f) {
            continue;
        }
        acc += a;
        if acc <= next {
            continue;
        }
        let [p0, p1, p2] = mesh.face_positions(f);
        let nrm = (p1 - p0).cross(p2 - p0).normalize_or_zero();
        while next < acc && out.len() < n {
            let (mut u, mut v) = (
                (0.5 + a1 * k as f64).fract() as f32,
                (0.5 + a2 * k as f64).fract() as f32,
            );
            if u + v > 1.0 {
                (u, v) = (1.0 - u, 1.0 - v);
            }
            out.push(Sample {
                p: p0 + (p1 - p0) * u + (p2 - p0) * v,
                n: nrm,
                cluster: cluster(f),
            });
            k += 1;
            next += step;
        }
    }
    out
}

fn tree_of(points: &[Vec3]) -> Option<ImmutableKdTree<f32, 3>> {
    let pts: Vec<[f32; 3]> = points.iter().map(|p| p.to_array()).collect();
    ImmutableKdTree::<f32, 3>::new_from_slice(&pts).ok()
}

fn nearest(tree: &ImmutableKdTree<f32, 3>, q: Vec3) -> (usize, f32) {
    let r = tree
        .query(&q.to_array())
        .nearest_one::<SquaredEuclidean<f32>>()
        .execute();
    (r.item as usize, r.distance.sqrt())
}

/// Mirror symmetry of `points` about a plane `{x : n·x = o}` started normal to `axis` (unit):
/// the samples of a probe subset are reflected, paired with their nearest sample `q`, and the
/// plane is re-fitted six times from the better half of the pairs (`n` along the mean of the
/// sign-aligned `p − q`, `o` the mean of `n·(p + q)/2`), which takes out tilts about the other
/// two axes. Returns the score (median pair distance over `rms`), `n` and `o`.
fn symmetry(
    points: &[Vec3],
    tree: &ImmutableKdTree<f32, 3>,
    axis: Vec3,
    rms: f64,
) -> (f64, Vec3, f64) {
    let probe: Vec<Vec3> = crate::align::subsample(points, 2000);
    let mut n = axis.as_dvec3();
    let mut offset = {
        let mut v: Vec<f32> = points.iter().map(|p| p.dot(axis)).collect();
        v.sort_by(f32::total_cmp);
        v[v.len() / 2] as f64
    };
    let mut score = f64::INFINITY;
    const ROUNDS: usize = 7;
    for round in 0..ROUNDS {
        let nf = n.as_vec3();
        let pairs: Vec<(f32, DVec3, DVec3)> = probe
            .par_iter()
            .map(|p| {
                let r = *p - nf * (2.0 * (p.dot(nf) - offset as f32));
                let (j, d) = nearest(tree, r);
                (d, p.as_dvec3(), points[j].as_dvec3())
            })
            .collect();
        let mut ds: Vec<f32> = pairs.iter().map(|x| x.0).collect();
        ds.sort_by(f32::total_cmp);
        let med = ds[ds.len() / 2];
        score = med as f64 / rms.max(1e-12);
        if round + 1 == ROUNDS {
            break;
        }
        let good = || pairs.iter().filter(|x| x.0 <= med);
        let dir: DVec3 = good()
            .map(|(_, p, q)| {
                let d = *p - *q;
                if d.dot(n) < 0.0 { -d } else { d }
            })
            .sum();
        if let Some(u) = dir.try_normalize()
            && u.dot(axis.as_dvec3()) > 0.8
        {
            n = u;
        }
        let (sum, cnt) = good().fold((0.0, 0usize), |(s, c), (_, p, q)| {
            (s + n.dot(0.5 * (*p + *q)), c + 1)
        });
        if cnt > 0 {
            offset = sum / cnt as f64;
        }
    }
    (score, n.as_vec3(), offset)
}

/// Lateral half-width per height bin below the top (bin `j` covers depths
/// `[j·b, (j+1)·b)` in metres), of points given as `(depth below the top, |lateral offset|)`
/// in input units **sorted by depth**, at `s` metres per unit: the 95th percentile of the
/// clipped offsets, `None` for a bin with fewer than 3 points.
fn profile(sorted: &[(f64, f64)], s: f64, bins: usize, clip: f64) -> Vec<Option<f64>> {
    let mut out = vec![None; bins];
    let mut i = 0;
    let mut w: Vec<f64> = Vec::new();
    for (j, slot) in out.iter_mut().enumerate() {
        let hi = (j + 1) as f64 * BIN_M / s;
        let start = i;
        while i < sorted.len() && sorted[i].0 < hi {
            i += 1;
        }
        let n = i - start;
        if n >= 3 {
            w.clear();
            w.extend(sorted[start..i].iter().map(|x| (x.1 * s).min(clip)));
            let k = ((n as f64 * 0.95) as usize).min(n - 1);
            *slot = Some(*w.select_nth_unstable_by(k, f64::total_cmp).1);
        }
    }
    out
}

/// The template's profile error `E(h₀)` of a mesh profile (module docs, step 4).
fn profile_error(mesh: &[Option<f64>], bust: &[Option<f64>], h0: usize) -> f64 {
    let mut sum = 0.0;
    let mut n = 0usize;
    for (j, wb) in bust.iter().enumerate() {
        let Some(wb) = wb else { continue };
        let e = match mesh.get(j + h0).copied().flatten() {
            Some(wm) => (wm - wb).abs().min(PROFILE_CAP_M) / PROFILE_CAP_M,
            None => MISSING_PENALTY,
        };
        sum += e;
        n += 1;
    }
    // Hair above the crown must show as hair: bins above the template's top count as missing
    // when empty (a too-large h₀ slides the template down the mesh for free otherwise).
    for j in 0..h0 {
        if mesh.get(j).copied().flatten().is_none() {
            sum += MISSING_PENALTY;
            n += 1;
        }
    }
    if n == 0 {
        f64::INFINITY
    } else {
        sum / n as f64
    }
}

/// One verified hypothesis.
#[derive(Clone, Copy, Debug)]
struct Hypothesis {
    up: Vec3,
    facing: Vec3,
    sim: Similarity,
    score: f64,
}

fn axis_name(d: Vec3) -> String {
    let a = d.abs();
    let (k, name) = if a.x >= a.y && a.x >= a.z {
        (d.x, "X")
    } else if a.y >= a.z {
        (d.y, "Y")
    } else {
        (d.z, "Z")
    };
    format!("{}{name}", if k < 0.0 { "-" } else { "+" })
}

/// Rotation taking `up` to +Y and `facing` to +Z (both unit, orthogonal), +X = up × facing.
fn rotation_to_bust(up: Vec3, facing: Vec3) -> DQuat {
    let (u, f) = (up.as_dvec3(), facing.as_dvec3());
    let l = u.cross(f);
    // Columns: the images in the input frame of the bust axes; the inverse maps input → bust.
    DQuat::from_mat3(&DMat3::from_cols(l, u, f).transpose())
}

/// Face score (module docs, step 5) of samples mapped by `sim`, against `face` (bust frame).
fn face_score(face: &[Vec3], samples: &[Sample], sim: &Similarity, sigma: f32) -> f64 {
    if samples.is_empty() || face.is_empty() {
        return 0.0;
    }
    let moved: Vec<Vec3> = samples.iter().map(|s| sim.apply(s.p)).collect();
    let Some(tree) = tree_of(&moved) else {
        return 0.0;
    };
    let inv2s2 = 1.0 / (2.0 * (sigma as f64).powi(2));
    // Per-vertex terms in parallel, summed in order: the same score for any thread count.
    let terms: Vec<f64> = face
        .par_iter()
        .map(|v| {
            let (j, d) = nearest(&tree, *v);
            if d > FACE_GATE_M {
                return 0.0;
            }
            let n = sim.rotate(samples[j].n);
            let pd = ((*v - moved[j]).dot(n) as f64).abs();
            (-pd * pd * inv2s2).exp()
        })
        .collect();
    terms.iter().sum::<f64>() / face.len() as f64
}

/// Finds the canonical head frame of `mesh` (any frame, any extent; welded, so that pieces are
/// connected): see the module docs.
///
/// # Errors
/// [`AlignError::InvalidOption`] for bad options; [`AlignError::NotAHead`] when no hypothesis
/// reaches `min_face_score` (no face in the mesh: a cube, a chair, a head seen from the back
/// only), with the best score found.
pub fn canonical_frame(
    mesh: &TriMesh,
    bust: &BustRef,
    opts: &CanonicalOptions,
) -> Result<CanonicalFrame, AlignError> {
    opts.validate()?;
    let areas = hair_mesh::sampling::face_areas(mesh);
    let (face_piece, piece_area) = pieces(mesh, &areas);
    let largest = piece_area.iter().copied().fold(0.0, f64::max);
    if largest.is_nan() || largest <= 0.0 {
        return Err(AlignError::NotAHead {
            reason: "the mesh has no surface area".into(),
        });
    }
    let flat = flat_pieces(mesh, &areas, &face_piece, piece_area.len());
    let largest = piece_area
        .iter()
        .zip(&flat)
        .filter(|(_, f)| !**f)
        .map(|(a, _)| *a)
        .fold(0.0, f64::max);
    let keep_piece: Vec<bool> = piece_area
        .iter()
        .zip(&flat)
        .map(|(a, f)| !*f && *a >= opts.min_piece_share as f64 * largest)
        .collect();
    if !keep_piece.iter().any(|k| *k) {
        return Err(AlignError::NotAHead {
            reason: "every piece of the mesh is flat (a plane or a card, no body)".into(),
        });
    }
    let total_area: f64 = piece_area.iter().sum();
    let ignored_area: f64 = piece_area
        .iter()
        .zip(&keep_piece)
        .filter(|(_, k)| !**k)
        .map(|(a, _)| *a)
        .sum();
    let ignored_pieces = keep_piece.iter().filter(|k| !**k).count();
    let kept_face = |f: usize| keep_piece[face_piece[f] as usize];
    // Two colour clusters (no frame needed); per face the majority of its corners.
    let face_cluster: Vec<bool> = match crate::region::colour_of(mesh)
        .ok()
        .and_then(|(c, _)| crate::region::two_clusters(&c))
    {
        Some(label) => mesh
            .triangles()
            .iter()
            .map(|t| t.iter().filter(|&&i| label[i as usize]).count() >= 2)
            .collect(),
        None => vec![false; mesh.face_count()],
    };
    let cluster = |f: usize| face_cluster[f];
    let samples = area_samples(mesh, &areas, kept_face, &cluster, opts.samples);
    let centroids: Vec<Vec3> = (0..mesh.face_count())
        .into_par_iter()
        .map(|f| {
            let [a, b, c] = mesh.face_positions(f);
            (a + b + c) / 3.0
        })
        .collect();
    let pts: Vec<Vec3> = samples.iter().map(|s| s.p).collect();
    let Some(tree) = tree_of(&pts) else {
        return Err(AlignError::NotAHead {
            reason: "the mesh has too few faces to sample".into(),
        });
    };
    let centre = pts.iter().map(|p| p.as_dvec3()).sum::<DVec3>() / pts.len() as f64;
    let rms = (pts
        .iter()
        .map(|p| (p.as_dvec3() - centre).length_squared())
        .sum::<f64>()
        / pts.len() as f64)
        .sqrt();

    // The bust's own samples and profile (bust frame: +Y up, x lateral, symmetric about x = 0).
    let bust_areas = hair_mesh::sampling::face_areas(&bust.mesh);
    let bust_samples = area_samples(&bust.mesh, &bust_areas, |_| true, &|_| false, opts.samples);
    let (blo, bhi) = bust.mesh.bounding_box();
    let bust_top = bhi.y as f64;
    let bust_height = (bhi.y - blo.y) as f64;
    let clip = (blo.x.abs().max(bhi.x.abs())) as f64;
    let bust_bins = (bust_height / BIN_M).ceil() as usize;
    let mut bust_do: Vec<(f64, f64)> = bust_samples
        .iter()
        .map(|s| (bust_top - s.p.y as f64, (s.p.x as f64).abs()))
        .collect();
    bust_do.sort_by(|a, b| a.0.total_cmp(&b.0));
    let bust_profile = profile(&bust_do, 1.0, bust_bins, clip);
    // The template's head (top 0.25 m) depth centre, where the mesh's is matched to it.
    let head_band = 0.25f64;
    let bust_head_z = {
        let (s, n) = bust_samples
            .iter()
            .filter(|s| bust_top - (s.p.y as f64) < head_band)
            .fold((0.0, 0usize), |(s, n), x| (s + x.p.z as f64, n + 1));
        s / n.max(1) as f64
    };
    let front_band = {
        let lm = &bust.landmarks;
        let eye_y = 0.5 * (lm.left_eye.y + lm.right_eye.y) as f64;
        let chin_y = lm
            .chin
            .map_or(eye_y - 1.2 * lm.ipd() as f64, |c| c.y as f64);
        let below_top_m = (bust_top - eye_y + 0.01, bust_top - chin_y);
        let half_width_m = 0.03;
        let (front_z, nose_y) = bust_samples
            .iter()
            .filter(|s| {
                let below = bust_top - s.p.y as f64;
                below >= below_top_m.0
                    && below <= below_top_m.1
                    && (s.p.x as f64).abs() <= half_width_m
            })
            .map(|s| (s.p.z as f64, s.p.y as f64))
            .fold((bust_head_z, eye_y), |a, b| if b.0 > a.0 { b } else { a });
        FrontBand {
            below_top_m,
            half_width_m,
            front_z,
            nose_y,
            head_z: bust_head_z,
        }
    };
    let face_pts: Vec<Vec3> = bust
        .face_vertices()
        .iter()
        .map(|&i| bust.mesh.positions()[i as usize])
        .collect();

    // Lateral axis candidates, most symmetric first.
    let axes = [Vec3::X, Vec3::Y, Vec3::Z];
    let mut lateral: Vec<(f64, usize, Vec3, f64)> = axes
        .iter()
        .enumerate()
        .map(|(k, a)| {
            let (s, n, off) = symmetry(&pts, &tree, *a, rms);
            (s, k, n, off)
        })
        .collect();
    lateral.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));

    let hair_bins = (opts.max_hair_top_m as f64 / BIN_M).round() as usize;
    let mut best: Option<Hypothesis> = None;
    let mut all: Vec<Hypothesis> = Vec::new();
    for (rank, &(_, lat, l, offset)) in lateral.iter().enumerate() {
        // The most symmetric axis is verified first; the others only when it found no clear
        // face.
        if rank > 0 && best.is_some_and(|b| b.score >= CONFIDENT_FACE_SCORE) {
            break;
        }
        // The other two input axes, made orthogonal to the fitted plane normal `l`.
        let a = axes[(lat + 1) % 3];
        let a = (a - l * a.dot(l)).normalize();
        let b = l.cross(a);
        let others = [a, b];
        let ups = [others[0], -others[0], others[1], -others[1]];
        let hyps: Vec<(Vec3, Vec3, f64, usize, bool)> = ups
            .par_iter()
            .flat_map_iter(|&up| {
                let depth_axis = if up.dot(others[0]).abs() > 0.5 {
                    others[1]
                } else {
                    others[0]
                };
                let heights: Vec<f64> = pts.iter().map(|p| p.dot(up) as f64).collect();
                let top = heights.iter().copied().fold(f64::MIN, f64::max);
                let bottom = heights.iter().copied().fold(f64::MAX, f64::min);
                let h_units = (top - bottom).max(1e-12);
                let lat_off: Vec<f64> = pts
                    .iter()
                    .map(|p| (p.dot(l) as f64 - offset).abs())
                    .collect();
                let (s0, s1) = (
                    opts.min_height_m as f64 / h_units,
                    opts.max_height_m as f64 / h_units,
                );
                let mut sorted: Vec<(f64, f64)> = heights
                    .iter()
                    .zip(&lat_off)
                    .map(|(h, o)| (top - h, *o))
                    .collect();
                sorted.sort_by(|a, b| a.0.total_cmp(&b.0));
                let bins = bust_bins + hair_bins + 1;
                let mut curve: Vec<(f64, f64, usize)> = (0..SCALE_STEPS)
                    .map(|i| {
                        let s = s0 * (s1 / s0).powf(i as f64 / (SCALE_STEPS - 1) as f64);
                        let prof = profile(&sorted, s, bins, clip);
                        let (e, h0) = (0..=hair_bins)
                            .map(|h0| (profile_error(&prof, &bust_profile, h0), h0))
                            .fold((f64::INFINITY, 0), |a, b| if b.0 < a.0 { b } else { a });
                        (s, e, h0)
                    })
                    .collect();
                // The best scale of each band of ratio `scale_band_ratio` (the ICP converges
                // from within about ±15 % of the scale; the profile's global minimum is not
                // always the right one: hair changes the head's outline).
                let per_band = ((SCALE_STEPS - 1) as f64 * opts.scale_band_ratio.ln()
                    / (s1 / s0).ln())
                .round()
                .max(1.0) as usize;
                let mut minima: Vec<(f64, f64, usize)> = curve
                    .chunks(per_band)
                    .filter_map(|band| {
                        band.iter()
                            .copied()
                            .filter(|c| c.1.is_finite())
                            .min_by(|a, b| a.1.total_cmp(&b.1))
                    })
                    .collect();
                minima.sort_by(|a, b| a.1.total_cmp(&b.1));
                curve.clear();
                minima
                    .into_iter()
                    .flat_map(move |(s, _, h0)| {
                        [depth_axis, -depth_axis]
                            .into_iter()
                            .flat_map(move |f| [false, true].map(|n| (up, f, s, h0, n)))
                    })
                    .collect::<Vec<_>>()
            })
            .collect();
        // Round 1: a few ICP iterations on a third of the samples for every hypothesis; round
        // 2: the best `REFINED` continue on all of them.
        let mut round1: Vec<Hypothesis> = hyps
            .par_iter()
            .map(|&(up, facing, s, h0, nose)| {
                let start = start_pose(
                    &pts,
                    up,
                    facing,
                    l,
                    offset,
                    s,
                    h0,
                    bust_top,
                    &front_band,
                    nose,
                );
                let local = in_box(&samples, &start, bust);
                refine(
                    up,
                    facing,
                    start,
                    &local,
                    ROUND1_ITERATIONS,
                    ROUND1_ICP_SAMPLES,
                    ROBUST_C0_M,
                    bust,
                    &face_pts,
                    opts.face_sigma_m,
                )
            })
            .collect();
        round1.sort_by(|a, b| b.score.total_cmp(&a.score));
        let verified: Vec<Hypothesis> = round1
            .par_iter()
            .enumerate()
            .map(|(rank, h)| {
                if rank < REFINED {
                    // A refinement that lowers the score keeps the round-1 result.
                    let local = box_samples(
                        mesh,
                        &areas,
                        &kept_face,
                        &cluster,
                        &centroids,
                        &h.sim,
                        bust,
                        opts.icp_samples,
                    );
                    let r = refine(
                        h.up,
                        h.facing,
                        h.sim,
                        &local,
                        opts.icp_iterations,
                        usize::MAX,
                        ROBUST_C0_M * 0.7f64.powi(ROUND1_ITERATIONS as i32),
                        bust,
                        &face_pts,
                        opts.face_sigma_m,
                    );
                    if r.score >= h.score { r } else { *h }
                } else {
                    *h
                }
            })
            .collect();
        for h in verified {
            if best.is_none_or(|b| h.score > b.score) {
                best = Some(h);
            }
            all.push(h);
        }
    }
    let hypotheses = all.len();
    let Some(best) = best.filter(|b| b.score >= opts.min_face_score as f64) else {
        return Err(AlignError::NotAHead {
            reason: format!(
                "no face found in any frame: the best of {hypotheses} up/facing/scale hypotheses matches the bust's face with a score of {:.2} (need {:.2}); is it a person's head seen from the front?",
                best.map_or(0.0, |b| b.score),
                opts.min_face_score
            ),
        });
    };
    let runner_up_score = all
        .iter()
        .filter(|h| h.up.dot(best.up) < 0.9 || h.facing.dot(best.facing) < 0.9)
        .map(|h| h.score)
        .fold(0.0, f64::max);
    // Height and extent of the kept mesh in the found frame.
    let (lo_y, hi_y) = pts.iter().fold((f64::MAX, f64::MIN), |(lo, hi), p| {
        let y = best.sim.apply(*p).y as f64;
        (lo.min(y), hi.max(y))
    });
    let l = &bust.landmarks;
    let chin = l
        .chin
        .map(|c| c.y as f64)
        .unwrap_or(0.5 * (l.left_eye.y + l.right_eye.y) as f64 - 1.2 * l.ipd() as f64);
    let head_h = (bust_top - chin).max(1e-6);
    let extent = if lo_y > chin - 0.6 * head_h {
        BodyExtent::Head
    } else if lo_y > chin - 1.2 * head_h {
        BodyExtent::Bust
    } else if lo_y > chin - 4.0 * head_h {
        BodyExtent::HalfBody
    } else {
        BodyExtent::FullBody
    };
    Ok(CanonicalFrame {
        similarity: best.sim,
        up: best.up,
        facing: best.facing,
        up_axis: axis_name(best.up),
        facing_axis: axis_name(best.facing),
        units_per_metre: 1.0 / best.sim.scale,
        height_m: hi_y - lo_y,
        extent,
        crop_below_y_m: blo.y - opts.crop_margin_m,
        ignored_pieces,
        ignored_area_share: ignored_area / total_area.max(1e-300),
        face_score: best.score,
        runner_up_score,
        hypotheses,
        ignored_faces: face_piece
            .iter()
            .map(|&p| !keep_piece[p as usize])
            .collect(),
    })
}

/// The start of a hypothesis (up, facing, scale `s` metres per unit, hair height `h0` bins):
/// rotate, scale, then translate so that the lateral symmetry plane goes to x = 0, the crown to
/// the template's top and the depth centre of the mesh's head band (the 0.25 m below the
/// crown) to the template's.
#[allow(clippy::too_many_arguments)] // private: the hypothesis and the shared precomputations
fn start_pose(
    pts: &[Vec3],
    up: Vec3,
    facing: Vec3,
    lateral: Vec3,
    lateral_offset: f64,
    s: f64,
    h0: usize,
    bust_top: f64,
    front: &FrontBand,
    nose: bool,
) -> Similarity {
    let rot = rotation_to_bust(up, facing);
    let top = pts
        .iter()
        .map(|p| p.dot(up) as f64)
        .fold(f64::MIN, f64::max);
    let mut crown = top - h0 as f64 * BIN_M / s;
    if nose {
        // The crown put where the most frontal midline point of a wider band (±4 cm) goes onto
        // the template's nose: the face's height, whatever the hair above it.
        let nose_pt = pts
            .iter()
            .filter(|p| {
                let below = (crown - p.dot(up) as f64) * s;
                below >= front.below_top_m.0 - 0.04
                    && below <= front.below_top_m.1 + 0.04
                    && ((p.dot(lateral) as f64 - lateral_offset) * s).abs() <= front.half_width_m
            })
            .max_by(|a, b| a.dot(facing).total_cmp(&b.dot(facing)));
        if let Some(q) = nose_pt {
            crown = q.dot(up) as f64 + (bust_top - front.nose_y) / s;
        }
    }
    // The most frontal point of the midline strip between the eyes and the chin: the nose (hair
    // hangs behind or beside it, bangs above it).
    let z_front = pts
        .iter()
        .filter(|p| {
            let below = (crown - p.dot(up) as f64) * s;
            below >= front.below_top_m.0
                && below <= front.below_top_m.1
                && ((p.dot(lateral) as f64 - lateral_offset) * s).abs() <= front.half_width_m
        })
        .map(|p| p.dot(facing) as f64)
        .fold(f64::NAN, f64::max);
    let (z_in, z_target) = if z_front.is_finite() {
        (z_front, front.front_z)
    } else {
        let (zs, zn) = pts
            .iter()
            .filter(|p| {
                let h = p.dot(up) as f64;
                h <= crown && (crown - h) * s < 0.25
            })
            .fold((0.0, 0usize), |(a, n), p| (a + p.dot(facing) as f64, n + 1));
        (if zn > 0 { zs / zn as f64 } else { 0.0 }, front.head_z)
    };
    // (lateral, up, facing) are orthonormal input axes: the point with those coordinates.
    let p_in =
        lateral.as_dvec3() * lateral_offset + up.as_dvec3() * crown + facing.as_dvec3() * z_in;
    let target = DVec3::new(0.0, bust_top, z_target);
    Similarity::new(s, rot, target - rot * p_in * s)
}

/// The template's midline strip between the eyes and the chin, where a start pose puts the
/// mesh's most frontal point on the template's (the nose).
struct FrontBand {
    /// Depth range below the crown (metres).
    below_top_m: (f64, f64),
    /// Half-width of the strip about the symmetry plane (metres).
    half_width_m: f64,
    /// The template's most frontal z in the strip.
    front_z: f64,
    /// The height of that point.
    nose_y: f64,
    /// The template's head depth centre (fallback when the mesh has no sample in the strip).
    head_z: f64,
}

/// `n` samples of the kept faces whose centroid `start` maps into the template's box (5 cm
/// margin).
#[allow(clippy::too_many_arguments)] // private: the hypothesis and the shared precomputations
fn box_samples(
    mesh: &TriMesh,
    areas: &[f64],
    kept_face: &(dyn Fn(usize) -> bool + Sync),
    cluster: &(dyn Fn(usize) -> bool + Sync),
    centroids: &[Vec3],
    start: &Similarity,
    bust: &BustRef,
    n: usize,
) -> Vec<Sample> {
    let (blo, bhi) = padded_box(bust);
    let inside: Vec<bool> = centroids
        .par_iter()
        .enumerate()
        .map(|(f, c)| {
            kept_face(f) && {
                let m = start.apply(*c);
                m.cmpge(blo).all() && m.cmple(bhi).all()
            }
        })
        .collect();
    area_samples(mesh, areas, |f| inside[f], cluster, n)
}

/// The template's bounding box with a 5 cm margin (bust frame).
fn padded_box(bust: &BustRef) -> (Vec3, Vec3) {
    let (blo, bhi) = bust.mesh.bounding_box();
    let pad = Vec3::splat(0.05);
    (blo - pad, bhi + pad)
}

/// The samples that `start` maps into the template's box (5 cm margin).
fn in_box(samples: &[Sample], start: &Similarity, bust: &BustRef) -> Vec<Sample> {
    let (blo, bhi) = padded_box(bust);
    samples
        .iter()
        .filter(|s| {
            let m = start.apply(s.p);
            m.cmpge(blo).all() && m.cmple(bhi).all()
        })
        .copied()
        .collect()
}

/// Runs the robust ICP from `sim` on `local` for `iterations` (kernel from `c0`) and scores
/// the face.
#[allow(clippy::too_many_arguments)] // private: the hypothesis and the shared precomputations
fn refine(
    up: Vec3,
    facing: Vec3,
    sim: Similarity,
    local: &[Sample],
    iterations: usize,
    icp_max: usize,
    c0: f64,
    bust: &BustRef,
    face_pts: &[Vec3],
    sigma: f32,
) -> Hypothesis {
    if local.len() < 50 {
        return Hypothesis {
            up,
            facing,
            sim,
            score: 0.0,
        };
    }
    // The colour cluster of the crown (the top 5 cm in this hypothesis' frame) is the hair's:
    // the ICP and the face score use the other one (skin, clothes), when it has enough samples.
    let top = bust.mesh.bounding_box().1.y - 0.05;
    let (crown, crown_hair) = local.iter().fold((0usize, 0usize), |(n, h), x| {
        if sim.apply(x.p).y > top {
            (n + 1, h + x.cluster as usize)
        } else {
            (n, h)
        }
    });
    let hair_cluster = 2 * crown_hair > crown;
    let skin: Vec<Sample> = local
        .iter()
        .filter(|x| x.cluster != hair_cluster)
        .copied()
        .collect();
    let used: &[Sample] = if crown > 0 && skin.len() >= 50 {
        &skin
    } else {
        local
    };
    let stride = used.len().div_ceil(icp_max.max(1)).max(1);
    let lp: Vec<Vec3> = used.iter().step_by(stride).map(|x| x.p).collect();
    let sim = icp_robust(&lp, bust.query(), sim, iterations, c0, ROBUST_C_MIN_M);
    let score = face_score(face_pts, used, &sim, sigma);
    Hypothesis {
        up,
        facing,
        sim,
        score,
    }
}

/// The faces of `mesh` with every corner at or above `min_y` (bust frame) and not flagged in
/// `drop` (per face; e.g. [`CanonicalFrame::ignored_faces`], or empty), with their vertices
/// (attributes kept, texture shared), and per kept vertex its index in `mesh`.
///
/// # Errors
/// [`AlignError::NotAHead`] when no face is left.
pub fn crop_below(
    mesh: &TriMesh,
    min_y: f32,
    drop: &[bool],
) -> Result<(TriMesh, Vec<u32>), AlignError> {
    let p = mesh.positions();
    let keep_v: Vec<bool> = p.iter().map(|q| q.y >= min_y).collect();
    let mut new_of = vec![u32::MAX; p.len()];
    let mut old_of: Vec<u32> = Vec::new();
    let mut tris: Vec<[u32; 3]> = Vec::new();
    for (f, t) in mesh.triangles().iter().enumerate() {
        if !drop.get(f).copied().unwrap_or(false) && t.iter().all(|&i| keep_v[i as usize]) {
            tris.push(t.map(|i| {
                let i = i as usize;
                if new_of[i] == u32::MAX {
                    new_of[i] = old_of.len() as u32;
                    old_of.push(i as u32);
                }
                new_of[i]
            }));
        }
    }
    if tris.is_empty() {
        return Err(AlignError::NotAHead {
            reason: format!("nothing of the mesh lies above the crop height {min_y} m"),
        });
    }
    let pick = |v: &[Vec3]| old_of.iter().map(|&i| v[i as usize]).collect::<Vec<_>>();
    let attributes = hair_mesh::VertexAttributes {
        normals: mesh.normals().map(pick),
        colors: mesh
            .colors()
            .map(|c| old_of.iter().map(|&i| c[i as usize]).collect()),
        uvs: mesh
            .uvs()
            .map(|u| old_of.iter().map(|&i| u[i as usize]).collect()),
        texture: mesh.texture().cloned(),
    };
    let (out, _) =
        TriMesh::with_attributes(pick(p), tris, attributes, hair_mesh::Validation::Clean)
            .map_err(AlignError::Mesh)?;
    // `Clean` may drop degenerate faces but keeps every vertex in order.
    Ok((out, old_of))
}
