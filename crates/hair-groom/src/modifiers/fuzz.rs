//! Fuzz (frizz): smooth random displacement that grows from the root to the tip.

use glam::Vec3;
use rand::RngExt;
use serde::{Deserialize, Serialize};

use super::{ModifierError, check, map_points, strand_rng, tangents};
use crate::groom::Groom;

/// Options of [`fuzz`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
#[non_exhaustive]
pub struct FuzzOptions {
    /// Displacement at the tip (≥ 0); 0 is the identity.
    ///
    /// # Units
    /// Metres.
    pub amplitude: f32,
    /// Length over which the noise varies (> 0): knots of the noise are this far apart along
    /// the strand.
    ///
    /// # Units
    /// Metres.
    pub wavelength: f32,
    /// Growth toward the tip: the displacement is scaled by `t^exponent` (> 0).
    pub exponent: f32,
    /// Fraction of strands that get fuzz, in `[0, 1]` (chosen at random per strand).
    pub strand_fraction: f32,
    /// Seed.
    pub seed: u64,
}

impl FuzzOptions {
    /// Default [`FuzzOptions::amplitude`]: 5 mm.
    pub const DEFAULT_AMPLITUDE: f32 = 0.005;
    /// Default [`FuzzOptions::wavelength`]: 1 cm.
    pub const DEFAULT_WAVELENGTH: f32 = 0.01;
    /// Default [`FuzzOptions::exponent`].
    pub const DEFAULT_EXPONENT: f32 = 2.0;
    /// Default [`FuzzOptions::strand_fraction`].
    pub const DEFAULT_STRAND_FRACTION: f32 = 1.0;
    /// Default [`FuzzOptions::seed`].
    pub const DEFAULT_SEED: u64 = 0;

    /// Sets the amplitude (metres).
    pub fn with_amplitude(mut self, amplitude: f32) -> Self {
        self.amplitude = amplitude;
        self
    }
    /// Sets the wavelength (metres).
    pub fn with_wavelength(mut self, wavelength: f32) -> Self {
        self.wavelength = wavelength;
        self
    }
    /// Sets the exponent.
    pub fn with_exponent(mut self, exponent: f32) -> Self {
        self.exponent = exponent;
        self
    }
    /// Sets the strand fraction.
    pub fn with_strand_fraction(mut self, strand_fraction: f32) -> Self {
        self.strand_fraction = strand_fraction;
        self
    }
    /// Sets the seed.
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }
}

impl Default for FuzzOptions {
    fn default() -> Self {
        Self {
            amplitude: Self::DEFAULT_AMPLITUDE,
            wavelength: Self::DEFAULT_WAVELENGTH,
            exponent: Self::DEFAULT_EXPONENT,
            strand_fraction: Self::DEFAULT_STRAND_FRACTION,
            seed: Self::DEFAULT_SEED,
        }
    }
}

/// Moves every point of a fuzzed strand by
/// `Δ(s) = amplitude · t^exponent · P_⊥(s) n(s)`, `t = s / L`, where `n` is C¹ value noise along
/// the arc length (independent random vectors in the unit cube at knots `wavelength` apart,
/// smoothstep-interpolated) and `P_⊥ = I − T Tᵀ` removes the component along the local tangent
/// (so fuzz bends the strand rather than bunching it). The root never moves; amplitude 0 returns
/// the points unchanged, bit for bit.
pub fn fuzz(groom: &Groom, options: &FuzzOptions) -> Result<Groom, ModifierError> {
    check(
        "amplitude",
        options.amplitude,
        options.amplitude >= 0.0,
        "a finite amplitude >= 0 (metres)",
    )?;
    check(
        "wavelength",
        options.wavelength,
        options.wavelength > 0.0,
        "a finite wavelength > 0 (metres)",
    )?;
    check(
        "exponent",
        options.exponent,
        options.exponent > 0.0,
        "a finite exponent > 0",
    )?;
    check(
        "strand_fraction",
        options.strand_fraction,
        (0.0..=1.0).contains(&options.strand_fraction),
        "a fraction in [0, 1]",
    )?;
    let o = *options;
    map_points(groom, |i, p, arc| {
        let mut rng = strand_rng(o.seed, i);
        let selected: f32 = rng.random();
        let len = arc[arc.len() - 1];
        if selected >= o.strand_fraction || len == 0.0 {
            return p.to_vec();
        }
        let knots = (len / f64::from(o.wavelength)).ceil() as usize + 2;
        let knot: Vec<Vec3> = (0..knots.min(1 << 20))
            .map(|_| {
                Vec3::new(
                    rng.random_range(-1.0..=1.0),
                    rng.random_range(-1.0..=1.0),
                    rng.random_range(-1.0..=1.0),
                )
            })
            .collect();
        let tan = tangents(p);
        let mut out = Vec::with_capacity(p.len());
        out.push(p[0]);
        for k in 1..p.len() {
            let x = arc[k] / f64::from(o.wavelength);
            let j = (x.floor() as usize).min(knot.len() - 2);
            let f = (x - j as f64).clamp(0.0, 1.0) as f32;
            let f = f * f * (3.0 - 2.0 * f);
            let n = knot[j].lerp(knot[j + 1], f);
            let n = n - tan[k] * tan[k].dot(n);
            let t = (arc[k] / len) as f32;
            out.push(p[k] + n * (o.amplitude * t.powf(o.exponent)));
        }
        out
    })
}
