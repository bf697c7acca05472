//! Clumping: pull strands toward their nearest guide, more toward the tip.

use rand::RngExt;
use serde::{Deserialize, Serialize};

use super::{ModifierError, check, map_points, sample_at, strand_rng};
use crate::groom::{Groom, arc_lengths};
use crate::spatial::KdTree;

/// Options of [`clump`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
#[non_exhaustive]
pub struct ClumpOptions {
    /// Pull at the tip, in `[0, 1]`: 1 puts the tip on the guide's tip; 0 is the identity.
    pub amount: f32,
    /// Profile: the pull at parameter `t` is `amount · t^exponent` (> 0).
    pub exponent: f32,
    /// Only strands whose root lies within this distance of their guide's root are clumped
    /// (`None`: all).
    ///
    /// # Units
    /// Metres.
    pub radius: Option<f32>,
    /// Per-strand random reduction of the amount in `[0, 1]`: amount · (1 − jitter · u).
    pub jitter: f32,
    /// Seed of the jitter.
    pub seed: u64,
}

impl ClumpOptions {
    /// Default [`ClumpOptions::amount`].
    pub const DEFAULT_AMOUNT: f32 = 0.5;
    /// Default [`ClumpOptions::exponent`].
    pub const DEFAULT_EXPONENT: f32 = 1.5;
    /// Default [`ClumpOptions::radius`].
    pub const DEFAULT_RADIUS: Option<f32> = None;
    /// Default [`ClumpOptions::jitter`].
    pub const DEFAULT_JITTER: f32 = 0.0;
    /// Default [`ClumpOptions::seed`].
    pub const DEFAULT_SEED: u64 = 0;

    /// Sets the amount.
    pub fn with_amount(mut self, amount: f32) -> Self {
        self.amount = amount;
        self
    }
    /// Sets the exponent.
    pub fn with_exponent(mut self, exponent: f32) -> Self {
        self.exponent = exponent;
        self
    }
    /// Sets the radius (metres).
    pub fn with_radius(mut self, radius: Option<f32>) -> Self {
        self.radius = radius;
        self
    }
    /// Sets the jitter.
    pub fn with_jitter(mut self, jitter: f32) -> Self {
        self.jitter = jitter;
        self
    }
    /// Sets the seed.
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }
}

impl Default for ClumpOptions {
    fn default() -> Self {
        Self {
            amount: Self::DEFAULT_AMOUNT,
            exponent: Self::DEFAULT_EXPONENT,
            radius: Self::DEFAULT_RADIUS,
            jitter: Self::DEFAULT_JITTER,
            seed: Self::DEFAULT_SEED,
        }
    }
}

/// Moves each non-guide strand toward the guide whose root is nearest its root:
/// `p_k ← p_k + a t_k^e (g(t_k) − p_k)`, where `t_k = s_k / L` and `g(t)` is the guide's point at
/// the same fraction of its own length. Guides do not move; roots never move (`t_0 = 0`).
/// Fails with [`ModifierError::NoGuides`] when no strand is a guide.
pub fn clump(groom: &Groom, options: &ClumpOptions) -> Result<Groom, ModifierError> {
    check(
        "amount",
        options.amount,
        (0.0..=1.0).contains(&options.amount),
        "an amount in [0, 1]",
    )?;
    check(
        "exponent",
        options.exponent,
        options.exponent > 0.0,
        "a finite exponent > 0",
    )?;
    check(
        "jitter",
        options.jitter,
        (0.0..=1.0).contains(&options.jitter),
        "a jitter in [0, 1]",
    )?;
    if let Some(r) = options.radius {
        check("radius", r, r >= 0.0, "a finite radius >= 0 (metres)")?;
    }
    let guide_ids: Vec<usize> = (0..groom.strand_count())
        .filter(|&i| groom.guides()[i])
        .collect();
    if guide_ids.is_empty() {
        return Err(ModifierError::NoGuides);
    }
    let guide_roots: Vec<_> = guide_ids.iter().map(|&i| groom.root(i)).collect();
    let guide_arcs: Vec<Vec<f64>> = guide_ids
        .iter()
        .map(|&i| arc_lengths(groom.strand(i).expect("guide index < strand_count").points))
        .collect();
    let tree = KdTree::new(&guide_roots);
    let o = *options;
    map_points(groom, |i, p, arc| {
        if groom.guides()[i] {
            return p.to_vec();
        }
        let (j, d2) = tree.nearest(p[0], 1)[0];
        if let Some(r) = o.radius
            && d2 > r * r
        {
            return p.to_vec();
        }
        let u: f32 = strand_rng(o.seed, i).random();
        let amount = o.amount * (1.0 - o.jitter * u);
        let g = groom
            .strand(guide_ids[j])
            .expect("guide index < strand_count")
            .points;
        let garc = &guide_arcs[j];
        let glen = garc[garc.len() - 1];
        let len = arc[arc.len() - 1];
        let mut out = Vec::with_capacity(p.len());
        out.push(p[0]);
        for k in 1..p.len() {
            let t = if len > 0.0 { arc[k] / len } else { 0.0 };
            let (target, _, _) = sample_at(g, garc, t * glen);
            let w = amount * (t as f32).powf(o.exponent);
            out.push(p[k] + (target - p[k]) * w);
        }
        out
    })
}
