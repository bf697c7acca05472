//! Physical plausibility and shape statistics: roots on the scalp, bust penetration, volume
//! coverage, strand lengths (docs/design.md §4).

use glam::Vec3;
use hair_groom::Groom;
use hair_mesh::{MeshQuery, TriMesh};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::stats::{mean, percentile_sorted};
use crate::{EvalError, OrientedPoints};

fn check_radius(name: &'static str, r: f32) -> Result<(), EvalError> {
    if r.is_finite() && r >= 0.0 {
        Ok(())
    } else {
        Err(EvalError::BadOption {
            name,
            value: f64::from(r),
            expected: "a finite distance ≥ 0 (metres)",
        })
    }
}

/// Roots on the scalp.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RootReport {
    /// Number of strands.
    pub strands: usize,
    /// Fraction of roots within the tolerance of the scalp surface, in `[0, 1]`.
    pub rooted_fraction: f64,
    /// Mean root-to-scalp distance, millimetres.
    pub mean_distance_mm: f64,
    /// Tolerance used, millimetres.
    pub tolerance_mm: f64,
}

/// Fraction of the strands of `groom` whose root lies within `tolerance` of the `scalp`
/// surface (unsigned distance to the mesh, so a scalp patch works as well as a closed bust).
///
/// # Units
/// `tolerance` in metres.
///
/// # Errors
/// [`EvalError::Empty`] for a groom without strands, [`EvalError::BadOption`] for a bad
/// tolerance.
pub fn roots_on_scalp(
    groom: &Groom,
    scalp: &MeshQuery,
    tolerance: f32,
) -> Result<RootReport, EvalError> {
    check_radius("root_tolerance", tolerance)?;
    if groom.strand_count() == 0 {
        return Err(EvalError::Empty { which: "groom" });
    }
    let roots = groom.roots();
    let d: Vec<f64> = scalp
        .closest_points(&roots)
        .iter()
        .map(|c| f64::from(c.distance))
        .collect();
    let ok = d.iter().filter(|&&x| x <= f64::from(tolerance)).count();
    Ok(RootReport {
        strands: roots.len(),
        rooted_fraction: ok as f64 / roots.len() as f64,
        mean_distance_mm: mean(&d) * 1e3,
        tolerance_mm: f64::from(tolerance) * 1e3,
    })
}

/// Default depth below which an inside point does not count as "deep" in
/// [`PenetrationReport::deep_fraction`]: roots sit on the scalp and a strand traced on a voxel grid
/// may graze the surface by a fraction of a voxel.
///
/// # Units
/// Metres.
pub const DEFAULT_DEPTH_TOLERANCE: f32 = 0.002;

/// Points inside the bust, and how deep.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PenetrationReport {
    /// Number of points tested.
    pub points: usize,
    /// Fraction of points inside the bust (winding number > ½), in `[0, 1]`.
    pub inside_fraction: f64,
    /// Fraction of strands with at least one point inside, in `[0, 1]`.
    pub strands_inside_fraction: f64,
    /// Fraction of points inside the bust deeper than [`PenetrationReport::depth_tolerance_mm`],
    /// in `[0, 1]`.
    pub deep_fraction: f64,
    /// Mean depth (distance to the bust surface) of the inside points; 0 when none.
    ///
    /// # Units
    /// Millimetres.
    pub mean_depth_mm: f64,
    /// 90th percentile of the inside points' depth; 0 when none.
    ///
    /// # Units
    /// Millimetres.
    pub p90_depth_mm: f64,
    /// Largest depth of an inside point; 0 when none.
    ///
    /// # Units
    /// Millimetres.
    pub max_depth_mm: f64,
    /// The depth tolerance of [`PenetrationReport::deep_fraction`].
    ///
    /// # Units
    /// Millimetres.
    pub depth_tolerance_mm: f64,
}

/// Bust penetration of the points of `groom` (pass a resampled groom for a per-length measure):
/// the robust inside test of [`MeshQuery::are_inside`], then the depth of every inside point
/// (its distance to the bust surface), with [`DEFAULT_DEPTH_TOLERANCE`].
///
/// # Errors
/// [`EvalError::Empty`] for a groom without strands.
pub fn bust_penetration(groom: &Groom, bust: &MeshQuery) -> Result<PenetrationReport, EvalError> {
    bust_penetration_within(groom, bust, DEFAULT_DEPTH_TOLERANCE)
}

/// [`bust_penetration`] with an explicit depth tolerance for
/// [`PenetrationReport::deep_fraction`].
///
/// # Units
/// `tolerance`: metres.
///
/// # Errors
/// [`EvalError::Empty`] for a groom without strands; [`EvalError::BadOption`] for a negative or
/// non-finite tolerance.
pub fn bust_penetration_within(
    groom: &Groom,
    bust: &MeshQuery,
    tolerance: f32,
) -> Result<PenetrationReport, EvalError> {
    if groom.strand_count() == 0 {
        return Err(EvalError::Empty { which: "groom" });
    }
    check_radius("depth_tolerance", tolerance)?;
    let inside = bust.are_inside(groom.points());
    let off = groom.offsets();
    let strands_in = (0..groom.strand_count())
        .filter(|&s| inside[off[s]..off[s + 1]].iter().any(|&b| b))
        .count();
    let inside_points: Vec<Vec3> = groom
        .points()
        .iter()
        .zip(&inside)
        .filter(|(_, b)| **b)
        .map(|(p, _)| *p)
        .collect();
    let mut depth: Vec<f64> = bust
        .closest_points(&inside_points)
        .iter()
        .map(|c| f64::from(c.distance) * 1e3)
        .collect();
    depth.sort_by(f64::total_cmp);
    let tol_mm = f64::from(tolerance) * 1e3;
    let deep = depth.iter().filter(|&&d| d > tol_mm).count();
    let n = inside.len() as f64;
    let p90 = if depth.is_empty() {
        0.0
    } else {
        percentile_sorted(&depth, 0.9)
    };
    Ok(PenetrationReport {
        points: inside.len(),
        inside_fraction: depth.len() as f64 / n,
        strands_inside_fraction: strands_in as f64 / groom.strand_count() as f64,
        deep_fraction: deep as f64 / n,
        mean_depth_mm: mean(&depth),
        p90_depth_mm: p90,
        max_depth_mm: depth.last().copied().unwrap_or(0.0),
        depth_tolerance_mm: tol_mm,
    })
}

/// Convenience: [`bust_penetration`] against a mesh (builds the query).
///
/// # Errors
/// As [`bust_penetration`].
pub fn bust_penetration_mesh(
    groom: &Groom,
    bust: &TriMesh,
) -> Result<PenetrationReport, EvalError> {
    bust_penetration(groom, &MeshQuery::new(bust))
}

/// Volume coverage.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CoverageReport {
    /// Number of volume samples.
    pub samples: usize,
    /// Fraction of samples with a strand point within the radius, in `[0, 1]`.
    pub covered_fraction: f64,
    /// Radius used, millimetres.
    pub radius_mm: f64,
}

/// Fraction of `samples` (e.g. Poisson samples of the hair volume Ω) that have a point of
/// `strand_points` within `radius`.
///
/// # Units
/// `radius` in metres.
///
/// # Errors
/// [`EvalError::Empty`] without samples, [`EvalError::BadOption`] for a bad radius,
/// [`EvalError::BadValue`] for a non-finite sample.
pub fn volume_coverage(
    samples: &[Vec3],
    strand_points: &OrientedPoints,
    radius: f32,
) -> Result<CoverageReport, EvalError> {
    check_radius("coverage_radius", radius)?;
    if samples.is_empty() {
        return Err(EvalError::Empty {
            which: "volume sample set",
        });
    }
    if let Some(i) = samples.iter().position(|p| !p.is_finite()) {
        return Err(EvalError::BadValue {
            what: "volume sample",
            index: i,
        });
    }
    let hit = samples
        .par_iter()
        .filter(|&&q| strand_points.any_within(q, radius))
        .count();
    Ok(CoverageReport {
        samples: samples.len(),
        covered_fraction: hit as f64 / samples.len() as f64,
        radius_mm: f64::from(radius) * 1e3,
    })
}

/// Strand length distribution.
///
/// # Units
/// Millimetres.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LengthStats {
    /// Number of strands.
    pub strands: usize,
    /// Mean polyline length, mm.
    pub mean_mm: f64,
    /// 10th percentile, mm.
    pub p10_mm: f64,
    /// Median, mm.
    pub p50_mm: f64,
    /// 90th percentile, mm.
    pub p90_mm: f64,
}

/// Polyline lengths of the strands of `groom`: mean and nearest-rank p10 / p50 / p90.
///
/// # Errors
/// [`EvalError::Empty`] for a groom without strands.
pub fn length_stats(groom: &Groom) -> Result<LengthStats, EvalError> {
    if groom.strand_count() == 0 {
        return Err(EvalError::Empty { which: "groom" });
    }
    let mut l: Vec<f64> = groom
        .strands()
        .map(|s| f64::from(s.length()) * 1e3)
        .collect();
    l.sort_by(f64::total_cmp);
    Ok(LengthStats {
        strands: l.len(),
        mean_mm: mean(&l),
        p10_mm: percentile_sorted(&l, 0.1),
        p50_mm: percentile_sorted(&l, 0.5),
        p90_mm: percentile_sorted(&l, 0.9),
    })
}
