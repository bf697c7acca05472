//! Orientation error of a volume field against a reference (docs/design.md §4).
//!
//! For each sample `xᵢ` with predicted oriented unit vector `oᵢ`, the reference orientation
//! `tᵢ` is the oriented (root → tip) tangent of the reference point nearest to `xᵢ`. Then
//!
//! ```text
//! oriented error   eᵢ = acos(clamp(oᵢ · tᵢ, −1, 1))     ∈ [0°, 180°]
//! unoriented error uᵢ = acos(min(|oᵢ · tᵢ|, 1))          ∈ [0°, 90°]
//! ```
//!
//! reported in degrees as mean and 90th percentile (nearest rank).

use glam::Vec3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::stats::{MeanP90, mean_p90};
use crate::{EvalError, OrientedPoints};

/// Orientation error of a field (see the module docs).
///
/// # Units
/// Degrees.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct OrientationError {
    /// Number of samples scored.
    pub samples: usize,
    /// Oriented error, degrees: mean and p90.
    pub oriented_deg: MeanP90,
    /// Unoriented error (sign ignored), degrees: mean and p90.
    pub unoriented_deg: MeanP90,
    /// Mean distance from a sample to its nearest reference point, millimetres (how far the
    /// reference orientation was taken from).
    pub mean_reference_distance_mm: f64,
}

/// Orientation error of the field samples `(positions[i], orientations[i])` against
/// `reference` (e.g. [`OrientedPoints::from_groom`] of the GT groom, or GT field samples).
///
/// # Errors
/// [`EvalError::LengthMismatch`], [`EvalError::Empty`] when there are no samples,
/// [`EvalError::BadValue`] for a non-finite position or a zero / non-finite orientation.
pub fn field_orientation_error(
    positions: &[Vec3],
    orientations: &[Vec3],
    reference: &OrientedPoints,
) -> Result<OrientationError, EvalError> {
    if positions.len() != orientations.len() {
        return Err(EvalError::LengthMismatch {
            what: "field positions vs orientations",
            left: positions.len(),
            right: orientations.len(),
        });
    }
    if positions.is_empty() {
        return Err(EvalError::Empty {
            which: "field sample set",
        });
    }
    if let Some(i) = positions.iter().position(|p| !p.is_finite()) {
        return Err(EvalError::BadValue {
            what: "field position",
            index: i,
        });
    }
    if let Some(i) = orientations
        .iter()
        .position(|o| o.try_normalize().is_none())
    {
        return Err(EvalError::BadValue {
            what: "field orientation",
            index: i,
        });
    }
    let per: Vec<(f64, f64, f64)> = positions
        .par_iter()
        .zip(orientations.par_iter())
        .with_min_len(256)
        .map(|(p, o)| {
            let o = o.as_dvec3().normalize();
            let (j, d2) = reference.nearest(*p);
            let t = reference.tangents()[j].as_dvec3().normalize_or_zero();
            let c = o.dot(t);
            (
                c.clamp(-1.0, 1.0).acos().to_degrees(),
                c.abs().min(1.0).acos().to_degrees(),
                f64::from(d2).sqrt() * 1e3,
            )
        })
        .collect();
    let mut oriented: Vec<f64> = per.iter().map(|x| x.0).collect();
    let mut unoriented: Vec<f64> = per.iter().map(|x| x.1).collect();
    let dist: Vec<f64> = per.iter().map(|x| x.2).collect();
    Ok(OrientationError {
        samples: positions.len(),
        oriented_deg: mean_p90(&mut oriented),
        unoriented_deg: mean_p90(&mut unoriented),
        mean_reference_distance_mm: crate::stats::mean(&dist),
    })
}
