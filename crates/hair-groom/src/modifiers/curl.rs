//! Curl: a helical offset around each strand.

use std::f32::consts::TAU;

use glam::{Quat, Vec3};
use rand::RngExt;
use serde::{Deserialize, Serialize};

use super::{ModifierError, check, map_points, strand_rng, tangents};
use crate::groom::Groom;

/// Options of [`curl`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
#[non_exhaustive]
pub struct CurlOptions {
    /// Helix radius (≥ 0); 0 is the identity.
    ///
    /// # Units
    /// Metres.
    pub radius: f32,
    /// Turns per metre of strand (≥ 0).
    ///
    /// # Units
    /// 1 / metres.
    pub frequency: f32,
    /// Arc length over which the radius ramps up from 0 at the root (≥ 0).
    ///
    /// # Units
    /// Metres.
    pub ramp: f32,
    /// Per-strand random radius variation in `[0, 1]`: radius · (1 − jitter · u), u ∈ [0, 1].
    pub radius_jitter: f32,
    /// Seed (random phase per strand, radius jitter).
    pub seed: u64,
}

impl CurlOptions {
    /// Default [`CurlOptions::radius`]: 4 mm.
    pub const DEFAULT_RADIUS: f32 = 0.004;
    /// Default [`CurlOptions::frequency`]: 40 turns per metre (a 2.5 cm period).
    pub const DEFAULT_FREQUENCY: f32 = 40.0;
    /// Default [`CurlOptions::ramp`]: 2 cm.
    pub const DEFAULT_RAMP: f32 = 0.02;
    /// Default [`CurlOptions::radius_jitter`].
    pub const DEFAULT_RADIUS_JITTER: f32 = 0.0;
    /// Default [`CurlOptions::seed`].
    pub const DEFAULT_SEED: u64 = 0;

    /// Sets the radius (metres).
    pub fn with_radius(mut self, radius: f32) -> Self {
        self.radius = radius;
        self
    }
    /// Sets the frequency (turns per metre).
    pub fn with_frequency(mut self, frequency: f32) -> Self {
        self.frequency = frequency;
        self
    }
    /// Sets the ramp (metres).
    pub fn with_ramp(mut self, ramp: f32) -> Self {
        self.ramp = ramp;
        self
    }
    /// Sets the radius jitter.
    pub fn with_radius_jitter(mut self, radius_jitter: f32) -> Self {
        self.radius_jitter = radius_jitter;
        self
    }
    /// Sets the seed.
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }
}

impl Default for CurlOptions {
    fn default() -> Self {
        Self {
            radius: Self::DEFAULT_RADIUS,
            frequency: Self::DEFAULT_FREQUENCY,
            ramp: Self::DEFAULT_RAMP,
            radius_jitter: Self::DEFAULT_RADIUS_JITTER,
            seed: Self::DEFAULT_SEED,
        }
    }
}

/// Offsets every point by `r(s) (cos θ N + sin θ B)`, `θ = 2π f s + φ`, where `(T, N, B)` is a
/// rotation-minimising frame transported along the strand, `φ` a random phase per strand and
/// `r(s) = radius · min(1, s / ramp)` (so the root, `s = 0`, never moves). Resample strands first
/// so that the spacing is well below the period `1 / frequency`.
pub fn curl(groom: &Groom, options: &CurlOptions) -> Result<Groom, ModifierError> {
    check(
        "radius",
        options.radius,
        options.radius >= 0.0,
        "a finite radius >= 0 (metres)",
    )?;
    check(
        "frequency",
        options.frequency,
        options.frequency >= 0.0,
        "a finite frequency >= 0 (turns per metre)",
    )?;
    check(
        "ramp",
        options.ramp,
        options.ramp >= 0.0,
        "a finite ramp >= 0 (metres)",
    )?;
    check(
        "radius_jitter",
        options.radius_jitter,
        (0.0..=1.0).contains(&options.radius_jitter),
        "a jitter in [0, 1]",
    )?;
    let o = *options;
    map_points(groom, |i, p, arc| {
        let mut rng = strand_rng(o.seed, i);
        let phase: f32 = rng.random_range(0.0..TAU);
        let u: f32 = rng.random();
        let radius = o.radius * (1.0 - o.radius_jitter * u);
        let tan = tangents(p);
        // Initial normal: any unit vector perpendicular to the root tangent.
        let mut normal = tan[0].any_orthonormal_vector();
        let mut out = Vec::with_capacity(p.len());
        out.push(p[0]);
        for k in 1..p.len() {
            normal = Quat::from_rotation_arc(tan[k - 1], tan[k]) * normal;
            // Re-orthogonalise against drift.
            normal = (normal - tan[k] * tan[k].dot(normal))
                .normalize_or(tan[k].any_orthonormal_vector());
            let binormal = tan[k].cross(normal);
            let s = arc[k] as f32;
            let r = if o.ramp > 0.0 {
                radius * (s / o.ramp).min(1.0)
            } else {
                radius
            };
            let theta = TAU * o.frequency * s + phase;
            let offset: Vec3 = (normal * theta.cos() + binormal * theta.sin()) * r;
            out.push(p[k] + offset);
        }
        out
    })
}
