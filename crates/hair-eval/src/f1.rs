//! 3D precision / recall / F1 of strand points (docs/design.md §4).
//!
//! Both grooms are resampled every 1 mm (by default) and every point carries its unit tangent.
//! For a threshold `(r, θ)`:
//!
//! ```text
//! precision = |{p ∈ pred : ∃ g ∈ ref, ‖p − g‖ ≤ r, |t_p · t_g| ≥ cos θ}| / |pred|
//! recall    = |{g ∈ ref  : ∃ p ∈ pred, ‖p − g‖ ≤ r, |t_p · t_g| ≥ cos θ}| / |ref|
//! F1        = 2 · precision · recall / (precision + recall)      (0 when both are 0)
//! ```
//!
//! The angle is unoriented (a strand traced tip → root still matches). Each direction is one
//! parallel pass over the query points against a grid of the other groom's points: cells of
//! edge ≈ `r` (the 27 cells around a query hold every candidate; the query's own cell first,
//! stop at the first match, skip neighbour cells farther than `r`) and, inside dense cells
//! (≥ 64 points), direction bins, so a query scans only the bins that can hold a tangent within
//! θ of `±t` (a bun's tie, where every strand passes, holds thousands of points per cell at
//! every direction). The pruning is conservative and every candidate gets the exact test of
//! the definition above, so the result equals brute force ([`matched_fraction_brute`]).

use glam::Vec3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::match_grid::MatchGrid;
use crate::{EvalError, OrientedPoints};

/// One `(radius, angle)` threshold of the F1 metric.
///
/// # Units
/// `radius` in metres, `angle` in radians (reports print degrees).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Threshold {
    /// Distance threshold `r`, metres.
    pub radius: f32,
    /// Unoriented tangent angle threshold `θ`, radians.
    pub angle: f32,
}

impl Threshold {
    /// A threshold from millimetres and degrees, the form the paper prints.
    pub fn from_mm_deg(radius_mm: f32, angle_deg: f32) -> Self {
        Threshold {
            radius: radius_mm * 1e-3,
            angle: angle_deg.to_radians(),
        }
    }

    pub(crate) fn validate(&self) -> Result<(), EvalError> {
        if !(self.radius.is_finite() && self.radius > 0.0) {
            return Err(EvalError::BadOption {
                name: "threshold.radius",
                value: f64::from(self.radius),
                expected: "a finite radius > 0 (metres)",
            });
        }
        if !(self.angle.is_finite()
            && self.angle > 0.0
            && self.angle <= std::f32::consts::FRAC_PI_2)
        {
            return Err(EvalError::BadOption {
                name: "threshold.angle",
                value: f64::from(self.angle),
                expected: "an angle in (0, π/2] radians",
            });
        }
        Ok(())
    }
}

/// The thresholds of docs/design.md §4: (2 mm, 20°), (3 mm, 30°), (4 mm, 40°).
pub fn default_thresholds() -> Vec<Threshold> {
    vec![
        Threshold::from_mm_deg(2.0, 20.0),
        Threshold::from_mm_deg(3.0, 30.0),
        Threshold::from_mm_deg(4.0, 40.0),
    ]
}

/// Precision, recall and F1 at one threshold.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct F1Score {
    /// Distance threshold.
    ///
    /// # Units
    /// Millimetres.
    pub radius_mm: f64,
    /// Angle threshold.
    ///
    /// # Units
    /// Degrees.
    pub angle_deg: f64,
    /// Fraction of predicted points matched by a reference point, in `[0, 1]`.
    pub precision: f64,
    /// Fraction of reference points matched by a predicted point, in `[0, 1]`.
    pub recall: f64,
    /// Harmonic mean of precision and recall, in `[0, 1]`.
    pub f1: f64,
}

/// `2 p r / (p + r)`, 0 when both are 0.
pub fn harmonic_f1(precision: f64, recall: f64) -> f64 {
    if precision + recall > 0.0 {
        2.0 * precision * recall / (precision + recall)
    } else {
        0.0
    }
}

/// Fraction of `query` points that have a match in `target` under `t`.
fn matched_fraction(query: &OrientedPoints, target: &OrientedPoints, t: &Threshold) -> f64 {
    let grid = MatchGrid::new(
        target.positions(),
        target.tangents(),
        t.radius,
        t.angle.cos(),
    );
    let hits: usize = query
        .positions()
        .par_iter()
        .zip(query.tangents().par_iter())
        .with_min_len(256)
        .filter(|&(p, tg)| grid.has_match(*p, *tg))
        .count();
    hits as f64 / query.len() as f64
}

/// Precision / recall / F1 of `pred` against `reference` at each threshold (see the module
/// docs), in the order given.
///
/// # Errors
/// [`EvalError::BadOption`] for a non-positive radius or an angle outside `(0, π/2]`.
pub fn precision_recall_f1_points(
    pred: &OrientedPoints,
    reference: &OrientedPoints,
    thresholds: &[Threshold],
) -> Result<Vec<F1Score>, EvalError> {
    for t in thresholds {
        t.validate()?;
    }
    Ok(thresholds
        .iter()
        .map(|t| {
            let precision = matched_fraction(pred, reference, t);
            let recall = matched_fraction(reference, pred, t);
            F1Score {
                radius_mm: f64::from(t.radius) * 1e3,
                angle_deg: f64::from(t.angle).to_degrees(),
                precision,
                recall,
                f1: harmonic_f1(precision, recall),
            }
        })
        .collect())
}

/// Precision / recall / F1 of two grooms, both resampled every `spacing` first.
///
/// # Units
/// `spacing` in metres ([`crate::DEFAULT_RESAMPLE_SPACING`] = 1 mm).
///
/// # Errors
/// [`EvalError::Empty`] for a groom without strands, [`EvalError::Groom`] for a bad spacing,
/// [`EvalError::BadOption`] for a bad threshold.
pub fn precision_recall_f1(
    pred: &hair_groom::Groom,
    reference: &hair_groom::Groom,
    spacing: f32,
    thresholds: &[Threshold],
) -> Result<Vec<F1Score>, EvalError> {
    for t in thresholds {
        t.validate()?;
    }
    let p = OrientedPoints::from_groom(pred, spacing)
        .map_err(|e| rename_empty(e, "predicted groom"))?;
    let r = OrientedPoints::from_groom(reference, spacing)
        .map_err(|e| rename_empty(e, "reference groom"))?;
    precision_recall_f1_points(&p, &r, thresholds)
}

pub(crate) fn rename_empty(e: EvalError, which: &'static str) -> EvalError {
    match e {
        EvalError::Empty { .. } => EvalError::Empty { which },
        other => other,
    }
}

/// Brute-force reference of [`matched_fraction`] (tests only).
#[doc(hidden)]
pub fn matched_fraction_brute(
    query: (&[Vec3], &[Vec3]),
    target: (&[Vec3], &[Vec3]),
    t: &Threshold,
) -> f64 {
    let min_cos = t.angle.cos();
    let r2 = t.radius * t.radius;
    let hits = query
        .0
        .iter()
        .zip(query.1)
        .filter(|(p, tp)| {
            target
                .0
                .iter()
                .zip(target.1)
                .any(|(g, tg)| p.distance_squared(*g) <= r2 && tp.dot(*tg).abs() >= min_cos)
        })
        .count();
    hits as f64 / query.0.len() as f64
}
