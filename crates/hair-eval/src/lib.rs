//! Metrics of a reconstructed groom against a reference groom or images (docs/design.md §4).
//!
//! Part of the hairgen workspace; see `docs/ARCHITECTURE.md`.
//!
//! - [`evaluate()`]: every metric in one call ([`EvalContext`], [`EvalOptions`], [`EvalReport`]).
//! - [`f1`]: 3D precision / recall / F1 of strand points at `(r, θ)` thresholds.
//! - [`oriented`]: oriented strand error — GT points matched unoriented, then checked for
//!   strands that run tip → root (reversed fraction, oriented angle; per arc-length third and
//!   GT region).
//! - [`points`]: [`OrientedPoints`], points + unit tangents + k-d tree, shared by the metrics.
//! - [`image`]: silhouette IoU and 2D orientation error from a view.
//! - [`orientation`]: oriented / unoriented error of a volume field against a reference.
//! - [`physical`]: roots on the scalp, bust penetration, volume coverage, strand lengths.
//! - [`stats`]: mean and nearest-rank percentiles.
//!
//! # Units
//! Metres and radians in code and options; millimetres and degrees in the report structs
//! (their field names say so).
#![warn(missing_docs)]

pub mod error;
pub mod evaluate;
pub mod f1;
pub mod image;
mod match_grid;
pub mod orientation;
pub mod oriented;
pub mod physical;
pub mod points;
pub mod stats;

pub use error::EvalError;
pub use evaluate::{
    DEFAULT_COVERAGE_RADIUS, DEFAULT_RENDER_WIDTH, DEFAULT_ROOT_TOLERANCE, EvalContext,
    EvalOptions, EvalReport, ViewMetrics, evaluate,
};
pub use f1::{
    F1Score, Threshold, default_thresholds, precision_recall_f1, precision_recall_f1_points,
};
pub use image::{DEFAULT_MASK_THRESHOLD, ImageMetrics, image_metrics};
pub use orientation::{OrientationError, field_orientation_error};
pub use oriented::{
    ArcThirds, DEFAULT_ORIENTED_NEIGHBOURS, DEFAULT_ORIENTED_RADIUS, HairRegion, OrientedOptions,
    OrientedReport, OrientedStats, RegionStats, oriented_strand_error,
};
pub use physical::{
    CoverageReport, DEFAULT_DEPTH_TOLERANCE, LengthStats, PenetrationReport, RootReport,
    bust_penetration, bust_penetration_mesh, bust_penetration_within, length_stats, roots_on_scalp,
    volume_coverage,
};
pub use points::OrientedPoints;
pub use stats::MeanP90;

/// Default resampling spacing of both grooms before the point metrics: 1 mm.
///
/// # Units
/// Metres.
pub const DEFAULT_RESAMPLE_SPACING: f32 = 1e-3;
