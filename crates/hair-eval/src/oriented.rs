//! Oriented strand error: do the predicted strands run root → tip the same way as the GT?
//!
//! Every strand in a DCC tool is parameterised from its root (first point) to its tip: width
//! taper, colour gradients along the strand, clumping (clumps gather toward the tips) and
//! physics (the root is pinned) all read that parameter, so a strand stored tip → root shades
//! and simulates wrongly even where it lies exactly on a GT strand. The F1 of [`crate::f1`]
//! is unoriented (`|t_p · t_g|`) and cannot see it; this metric can.
//!
//! Both grooms are resampled every `spacing` (1 mm by default, as for the F1) and every point
//! carries its root → tip unit tangent (central differences). For each GT point `g` with
//! tangent `t_g`, the candidates are its [`OrientedOptions::neighbours`] nearest predicted points
//! (k-d tree) within [`OrientedOptions::radius`] (3 mm, inclusive). The match `p` is the
//! candidate most parallel *unoriented* (largest `|t_p · t_g|`), so a reversed strand is
//! still found; between candidates whose `|cos|` differ by at most 10⁻⁶ (f32 rounding of
//! parallel tangents) the nearer one wins. Then
//!
//! ```text
//! oriented angle  e_g = acos(clamp(t_p · t_g, −1, 1))      ∈ [0°, 180°]
//! reversed            t_p · t_g < 0                       (e_g > 90°)
//! ```
//!
//! A GT point without a predicted point within the radius is unmatched. The report gives, over
//! the matched points, the mean and p90 (nearest rank) of `e_g`, the reversed fraction, and the
//! matched fraction of the GT points — overall, per third of the GT strand's arc length (point
//! `k` of a resampled strand of `n` points is at arc fraction `k / (n − 1)`: first `< 1/3`,
//! middle `< 2/3`, last the rest) and, when per-point GT labels are given, per region
//! ([`HairRegion`]: loose, gathering, constrained). A zero tangent (a strand whose points
//! coincide) counts as perpendicular to every tangent.

use std::num::NonZeroUsize;

use glam::Vec3;
use hair_groom::Groom;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::f1::rename_empty;
use crate::stats::{MeanP90, mean, percentile_sorted};
use crate::{EvalError, OrientedPoints};

/// Default [`OrientedOptions::radius`]: 3 mm, the F1@3mm/30° radius.
///
/// # Units
/// Metres.
pub const DEFAULT_ORIENTED_RADIUS: f32 = 3e-3;

/// Default [`OrientedOptions::neighbours`]: 8 nearest predicted points per GT point.
pub const DEFAULT_ORIENTED_NEIGHBOURS: usize = 8;

/// Candidates whose `|cos|` differ by at most this are tied; the nearer one is kept.
const PARALLEL_TIE: f64 = 1e-6;

/// Region label of a GT strand point (hair-synth's GT labels; hair-semantics' partition uses
/// the same three kinds of hair).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HairRegion {
    /// Free hair under gravity.
    Loose,
    /// Between the root and a tie, combed toward it.
    Gathering,
    /// Beyond a tie (tail, bun).
    Constrained,
}

/// Options of [`oriented_strand_error`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
#[serde(default)]
pub struct OrientedOptions {
    /// Largest GT-to-predicted point distance of a match, metres ([`DEFAULT_ORIENTED_RADIUS`]).
    pub radius: f32,
    /// Nearest predicted points considered per GT point ([`DEFAULT_ORIENTED_NEIGHBOURS`]).
    pub neighbours: usize,
}

impl Default for OrientedOptions {
    fn default() -> Self {
        OrientedOptions {
            radius: DEFAULT_ORIENTED_RADIUS,
            neighbours: DEFAULT_ORIENTED_NEIGHBOURS,
        }
    }
}

impl OrientedOptions {
    /// Sets [`OrientedOptions::radius`] (metres).
    pub fn with_radius(mut self, radius: f32) -> Self {
        self.radius = radius;
        self
    }
    /// Sets [`OrientedOptions::neighbours`].
    pub fn with_neighbours(mut self, neighbours: usize) -> Self {
        self.neighbours = neighbours;
        self
    }

    pub(crate) fn validate(&self) -> Result<NonZeroUsize, EvalError> {
        if !(self.radius.is_finite() && self.radius > 0.0) {
            return Err(EvalError::BadOption {
                name: "oriented.radius",
                value: f64::from(self.radius),
                expected: "a finite radius > 0 (metres)",
            });
        }
        NonZeroUsize::new(self.neighbours).ok_or(EvalError::BadOption {
            name: "oriented.neighbours",
            value: 0.0,
            expected: "at least 1 neighbour",
        })
    }
}

/// Oriented error of one set of GT points (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct OrientedStats {
    /// GT points in the set (after resampling).
    pub gt_points: usize,
    /// Of those, points with a predicted point within the radius.
    pub matched_points: usize,
    /// `matched_points / gt_points` in `[0, 1]` (0 for an empty set).
    pub matched_fraction: f64,
    /// Fraction of the matched points whose match runs the other way (`t_p · t_g < 0`), in
    /// `[0, 1]`; `None` without matched points.
    pub reversed_fraction: Option<f64>,
    /// Oriented angle between the root → tip tangents of the matched points: mean and p90.
    /// `None` without matched points.
    ///
    /// # Units
    /// Degrees, in `[0, 180]`.
    pub oriented_deg: Option<MeanP90>,
}

/// [`OrientedStats`] per third of the GT strands' arc length, root first.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ArcThirds {
    /// Arc fraction in `[0, 1/3)`: near the roots.
    pub first: OrientedStats,
    /// Arc fraction in `[1/3, 2/3)`.
    pub middle: OrientedStats,
    /// Arc fraction in `[2/3, 1]`: toward the tips (tails of tied hair).
    pub last: OrientedStats,
}

/// [`OrientedStats`] per GT region.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RegionStats {
    /// [`HairRegion::Loose`] points.
    pub loose: OrientedStats,
    /// [`HairRegion::Gathering`] points.
    pub gathering: OrientedStats,
    /// [`HairRegion::Constrained`] points.
    pub constrained: OrientedStats,
}

/// Everything [`oriented_strand_error`] measured.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct OrientedReport {
    /// Match radius used.
    ///
    /// # Units
    /// Millimetres.
    pub radius_mm: f64,
    /// Nearest predicted points considered per GT point.
    pub neighbours: usize,
    /// Every GT point.
    pub overall: OrientedStats,
    /// Per third of the GT strands' arc length.
    pub by_arc_length: ArcThirds,
    /// Per GT region, when per-point labels were given.
    pub by_region: Option<RegionStats>,
}

/// Oriented strand error of `pred` against the reference `gt` (see the module docs), both
/// resampled every `spacing` first. `gt_regions`, if given, labels every point of `gt` (before
/// resampling, `gt.point_count()` entries); a resampled point takes the label of the original
/// point of its strand nearest in arc length.
///
/// # Units
/// `spacing` in metres ([`crate::DEFAULT_RESAMPLE_SPACING`] = 1 mm); the report in
/// millimetres and degrees.
///
/// # Errors
/// [`EvalError::Empty`] for a groom without strands, [`EvalError::Groom`] for a bad spacing,
/// [`EvalError::BadOption`] for a bad option, [`EvalError::LengthMismatch`] when `gt_regions`
/// does not hold one label per GT point.
pub fn oriented_strand_error(
    pred: &Groom,
    gt: &Groom,
    gt_regions: Option<&[HairRegion]>,
    spacing: f32,
    opts: &OrientedOptions,
) -> Result<OrientedReport, EvalError> {
    opts.validate()?;
    check_regions(gt, gt_regions)?;
    let pp = OrientedPoints::from_groom(pred, spacing)
        .map_err(|e| rename_empty(e, "predicted groom"))?;
    let gt_r = gt.resampled(spacing)?;
    let gp =
        OrientedPoints::from_groom_points(&gt_r).map_err(|e| rename_empty(e, "reference groom"))?;
    oriented_strand_error_resampled(&pp, gt, &gt_r, &gp, gt_regions, opts)
}

/// `Err` unless `gt_regions` is absent or holds one label per point of `gt`.
pub(crate) fn check_regions(
    gt: &Groom,
    gt_regions: Option<&[HairRegion]>,
) -> Result<(), EvalError> {
    match gt_regions {
        Some(r) if r.len() != gt.point_count() => Err(EvalError::LengthMismatch {
            what: "GT region labels vs GT points",
            left: r.len(),
            right: gt.point_count(),
        }),
        _ => Ok(()),
    }
}

/// [`oriented_strand_error`] on already resampled point sets: `pred` (predicted points),
/// `gt_r` (`gt` resampled) and `gp` (its points, in order). `gt_regions` labels `gt`'s points
/// and must have passed [`check_regions`].
pub(crate) fn oriented_strand_error_resampled(
    pred: &OrientedPoints,
    gt: &Groom,
    gt_r: &Groom,
    gp: &OrientedPoints,
    gt_regions: Option<&[HairRegion]>,
    opts: &OrientedOptions,
) -> Result<OrientedReport, EvalError> {
    let k = opts.validate()?;
    let r2 = opts.radius * opts.radius;
    let thirds = arc_thirds(gt_r);
    let regions = gt_regions.map(|r| resampled_regions(gt, gt_r, r));
    let matches: Vec<Option<Match>> = gp
        .positions()
        .par_iter()
        .zip(gp.tangents().par_iter())
        .with_min_len(256)
        .map(|(g, t)| best_match(pred, *g, *t, k, r2))
        .collect();
    let stats_of = |keep: &dyn Fn(usize) -> bool| stats(&matches, keep);
    let third = |which: u8| stats_of(&|i: usize| thirds[i] == which);
    let by_region = regions.as_ref().map(|r| {
        let of = |which: HairRegion| stats_of(&|i: usize| r[i] == which);
        RegionStats {
            loose: of(HairRegion::Loose),
            gathering: of(HairRegion::Gathering),
            constrained: of(HairRegion::Constrained),
        }
    });
    Ok(OrientedReport {
        radius_mm: f64::from(opts.radius) * 1e3,
        neighbours: opts.neighbours,
        overall: stats_of(&|_| true),
        by_arc_length: ArcThirds {
            first: third(0),
            middle: third(1),
            last: third(2),
        },
        by_region,
    })
}

/// The match of one GT point: oriented angle (degrees) and whether it is reversed.
#[derive(Clone, Copy)]
struct Match {
    angle_deg: f32,
    reversed: bool,
}

/// The most parallel (unoriented) of the `k` nearest predicted points within `√r2` of `g`.
fn best_match(pred: &OrientedPoints, g: Vec3, t: Vec3, k: NonZeroUsize, r2: f32) -> Option<Match> {
    let t = t.as_dvec3().normalize_or_zero();
    let mut best: Option<(f64, f64)> = None; // (|cos|, cos)
    // Ascending distance: a farther candidate must beat a nearer one by more than the tie.
    for (j, d2) in pred.nearest_k(g, k) {
        if d2 > r2 {
            break;
        }
        let c = pred.tangents()[j].as_dvec3().normalize_or_zero().dot(t);
        if best.is_none_or(|(a, _)| c.abs() > a + PARALLEL_TIE) {
            best = Some((c.abs(), c));
        }
    }
    best.map(|(_, c)| Match {
        angle_deg: c.clamp(-1.0, 1.0).acos().to_degrees() as f32,
        reversed: c < 0.0,
    })
}

/// [`OrientedStats`] of the points `i` with `keep(i)`.
fn stats(matches: &[Option<Match>], keep: &dyn Fn(usize) -> bool) -> OrientedStats {
    let mut gt_points = 0usize;
    let mut reversed = 0usize;
    let mut angles = Vec::new();
    for (i, m) in matches.iter().enumerate() {
        if !keep(i) {
            continue;
        }
        gt_points += 1;
        if let Some(m) = m {
            angles.push(f64::from(m.angle_deg));
            reversed += usize::from(m.reversed);
        }
    }
    let matched = angles.len();
    let oriented_deg = (matched > 0).then(|| {
        let mean = mean(&angles);
        angles.par_sort_unstable_by(f64::total_cmp);
        MeanP90 {
            mean,
            p90: percentile_sorted(&angles, 0.9),
        }
    });
    OrientedStats {
        gt_points,
        matched_points: matched,
        matched_fraction: if gt_points > 0 {
            matched as f64 / gt_points as f64
        } else {
            0.0
        },
        reversed_fraction: (matched > 0).then(|| reversed as f64 / matched as f64),
        oriented_deg,
    }
}

/// Per point of `g` (in order): 0, 1 or 2 for the first, middle or last third of its strand's
/// arc length (point `k` of `n` at fraction `k / (n − 1)`; `g` is uniformly resampled).
fn arc_thirds(g: &Groom) -> Vec<u8> {
    let offsets = g.offsets();
    (0..g.strand_count())
        .into_par_iter()
        .flat_map_iter(|s| {
            let n = offsets[s + 1] - offsets[s];
            let last = n.saturating_sub(1).max(1);
            (0..n).map(move |k| {
                if 3 * k < last {
                    0
                } else if 3 * k < 2 * last {
                    1
                } else {
                    2
                }
            })
        })
        .collect()
}

/// Labels of the points of `resampled` (`original` resampled, same strands in the same order):
/// each takes the label of the original point of its strand nearest in arc length (the lower
/// one on a tie).
fn resampled_regions(
    original: &Groom,
    resampled: &Groom,
    labels: &[HairRegion],
) -> Vec<HairRegion> {
    let (oo, ro) = (original.offsets(), resampled.offsets());
    let pts = original.points();
    (0..original.strand_count())
        .into_par_iter()
        .flat_map_iter(|s| {
            let p = &pts[oo[s]..oo[s + 1]];
            let lab = &labels[oo[s]..oo[s + 1]];
            let mut arc = Vec::with_capacity(p.len());
            let mut acc = 0.0f64;
            arc.push(0.0);
            for w in p.windows(2) {
                acc += f64::from(w[0].distance(w[1]));
                arc.push(acc);
            }
            let n = ro[s + 1] - ro[s];
            let mut j = 0usize;
            (0..n)
                .map(|k| {
                    let target = acc * k as f64 / n.saturating_sub(1).max(1) as f64;
                    while j + 1 < arc.len() && arc[j + 1] <= target {
                        j += 1;
                    }
                    let nearer_next = j + 1 < arc.len() && arc[j + 1] - target < target - arc[j];
                    lab[if nearer_next { j + 1 } else { j }]
                })
                .collect::<Vec<_>>()
        })
        .collect()
}
