//! Groom modifiers: the artist edits of the paper's Fig. "scale" and "fuzz", and the usual
//! companions — each a free function `fn modifier(&Groom, &Options) -> Result<Groom, ModifierError>`.
//!
//! - [`scale_length`]: lengths × factor with roots fixed (trim or extend along the strand);
//! - [`fuzz`]: smooth random displacement growing toward the tip (frizz);
//! - [`clump`]: pull strands toward their nearest guide, more toward the tip;
//! - [`curl`]: helical offset around the strand (radius, turns per metre);
//! - [`curl_layer`]: helical offset whose period, radius and handedness vary along the strand
//!   (an estimated curl field), kept inside an allowed region;
//! - [`densify`] / [`interpolate_children`]: children interpolated from the k nearest guides;
//! - [`select_guides`] / [`farthest_point_sample`]: guides by farthest-point sampling of roots.
//!
//! Randomness comes only from each options struct's `seed`: every strand draws from its own
//! generator seeded with `(seed, strand index)`, so the same groom and options give byte-identical
//! output, also when strands are processed in parallel.
//!
//! Arc length along a strand is `s` (metres); the normalised parameter is `t = s / L ∈ [0, 1]`.

mod clump;
mod curl;
mod densify;
mod fuzz;
mod guides;
mod length;

pub use clump::{ClumpOptions, clump};
pub use curl::{CurlLayerOptions, CurlLayerReport, CurlOptions, LocalCurl, curl, curl_layer};
pub use densify::{
    DensifyOptions, DensifyOutput, DensifySources, InterpolateOptions, densify,
    interpolate_children,
};
pub use fuzz::{FuzzOptions, fuzz};
pub use guides::{GuideCount, GuideSelectionOptions, farthest_point_sample, select_guides};
pub use length::{LengthScaleOptions, scale_length};

use glam::Vec3;
use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;
use rayon::prelude::*;

use crate::groom::{Groom, GroomError, arc_lengths};

/// Why a modifier refused to run.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ModifierError {
    /// An option is out of range.
    #[error("option {name} = {value} is invalid: {expected}")]
    BadOption {
        /// Option name.
        name: &'static str,
        /// Value given.
        value: f64,
        /// What is allowed.
        expected: &'static str,
    },
    /// The modifier needs guide strands and the groom has none.
    #[error("the groom has no guide strands; flag some first (e.g. with select_guides)")]
    NoGuides,
    /// A strand would get more points than allowed.
    #[error(
        "strand {strand} would get {points} points (max {max}); use a smaller factor or resample first"
    )]
    TooManyPoints {
        /// Strand index.
        strand: usize,
        /// Points it would get.
        points: usize,
        /// The limit.
        max: usize,
    },
    /// The result failed validation (e.g. an option produced a non-finite point).
    #[error(transparent)]
    Groom(#[from] GroomError),
}

/// Most points a modifier may give one strand.
pub const MAX_POINTS_PER_STRAND: usize = 1 << 20;

pub(crate) fn check(
    name: &'static str,
    value: f32,
    ok: bool,
    expected: &'static str,
) -> Result<(), ModifierError> {
    if ok && value.is_finite() {
        Ok(())
    } else {
        Err(ModifierError::BadOption {
            name,
            value: f64::from(value),
            expected,
        })
    }
}

/// The generator of strand `index` for `seed` (SplitMix64-mixed so nearby seeds and indices
/// give unrelated streams).
pub(crate) fn strand_rng(seed: u64, index: usize) -> Pcg64Mcg {
    let mut z = seed ^ (index as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    Pcg64Mcg::seed_from_u64(z)
}

/// Unit tangents at every point: central differences inside, one-sided at the ends; a degenerate
/// difference falls back to the previous tangent (or +Y down the strand: `-Y`).
pub(crate) fn tangents(points: &[Vec3]) -> Vec<Vec3> {
    let n = points.len();
    let mut t = Vec::with_capacity(n);
    let mut last = Vec3::NEG_Y;
    for k in 0..n {
        let d = if k == 0 {
            points[1] - points[0]
        } else if k + 1 == n {
            points[k] - points[k - 1]
        } else {
            points[k + 1] - points[k - 1]
        };
        let u = d.normalize_or(last);
        last = u;
        t.push(u);
    }
    t
}

/// Position on a polyline at arc length `target` (clamped to `[0, L]`), given its cumulative arc
/// lengths; also returns the segment and the fraction within it.
pub(crate) fn sample_at(points: &[Vec3], arc: &[f64], target: f64) -> (Vec3, usize, f32) {
    let last = points.len() - 1;
    let target = target.clamp(0.0, arc[last]);
    let seg = arc.partition_point(|&s| s <= target).clamp(1, last) - 1;
    let d = arc[seg + 1] - arc[seg];
    let f = if d > 0.0 {
        ((target - arc[seg]) / d).clamp(0.0, 1.0) as f32
    } else {
        0.0
    };
    (points[seg].lerp(points[seg + 1], f), seg, f)
}

/// Replaces every strand's points by `f(strand index, points, arc lengths)` (same count), in
/// parallel, keeping every attribute.
pub(crate) fn map_points(
    groom: &Groom,
    f: impl Fn(usize, &[Vec3], &[f64]) -> Vec<Vec3> + Sync,
) -> Result<Groom, ModifierError> {
    let offsets = groom.offsets();
    let pts = groom.points();
    let per: Vec<Vec<Vec3>> = (0..groom.strand_count())
        .into_par_iter()
        .map(|i| {
            let p = &pts[offsets[i]..offsets[i + 1]];
            let arc = arc_lengths(p);
            let out = f(i, p, &arc);
            debug_assert_eq!(out.len(), p.len());
            out
        })
        .collect();
    Ok(groom.with_points(per.concat())?)
}
