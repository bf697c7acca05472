//! Guide selection by farthest-point sampling of the roots.

use glam::Vec3;
use rand::RngExt;
use serde::{Deserialize, Serialize};

use super::{ModifierError, strand_rng};
use crate::groom::Groom;

/// How many guides to pick.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum GuideCount {
    /// Exactly this many (at most the strand count).
    Count(usize),
    /// This fraction of the strands, in `(0, 1]`, rounded, at least 1.
    Fraction(f32),
}

/// Options of [`select_guides`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
#[non_exhaustive]
pub struct GuideSelectionOptions {
    /// How many guides.
    pub count: GuideCount,
    /// Seed: picks the first sample.
    pub seed: u64,
}

impl GuideSelectionOptions {
    /// Default [`GuideSelectionOptions::count`]: 2 % of the strands.
    pub const DEFAULT_COUNT: GuideCount = GuideCount::Fraction(0.02);
    /// Default [`GuideSelectionOptions::seed`].
    pub const DEFAULT_SEED: u64 = 0;

    /// Sets the count.
    pub fn with_count(mut self, count: GuideCount) -> Self {
        self.count = count;
        self
    }
    /// Sets the seed.
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }
}

impl Default for GuideSelectionOptions {
    fn default() -> Self {
        Self {
            count: Self::DEFAULT_COUNT,
            seed: Self::DEFAULT_SEED,
        }
    }
}

/// Farthest-point sampling: starts from a seeded random point, then repeatedly takes the point
/// farthest (Euclidean) from those taken (ties: lowest index). Returns `min(count, len)` distinct
/// indices in the order taken. O(len · count).
pub fn farthest_point_sample(points: &[Vec3], count: usize, seed: u64) -> Vec<usize> {
    let count = count.min(points.len());
    let mut out = Vec::with_capacity(count);
    if count == 0 {
        return out;
    }
    let first = strand_rng(seed, 0).random_range(0..points.len());
    let mut dist = vec![f32::INFINITY; points.len()];
    let mut cur = first;
    for _ in 0..count {
        out.push(cur);
        let c = points[cur];
        let mut best = (f32::NEG_INFINITY, usize::MAX);
        for (i, (d, p)) in dist.iter_mut().zip(points).enumerate() {
            *d = d.min(p.distance_squared(c));
            if *d > best.0 {
                best = (*d, i);
            }
        }
        cur = best.1;
    }
    out
}

/// Flags guides by farthest-point sampling of the roots (every other flag cleared).
pub fn select_guides(
    groom: &Groom,
    options: &GuideSelectionOptions,
) -> Result<Groom, ModifierError> {
    let n = groom.strand_count();
    let count = match options.count {
        GuideCount::Count(c) => c.min(n),
        GuideCount::Fraction(f) => {
            if !(f > 0.0 && f <= 1.0) {
                return Err(ModifierError::BadOption {
                    name: "count",
                    value: f64::from(f),
                    expected: "a fraction in (0, 1]",
                });
            }
            ((n as f64 * f64::from(f)).round() as usize).clamp(n.min(1), n)
        }
    };
    let picked = farthest_point_sample(&groom.roots(), count, options.seed);
    let mut flags = vec![false; n];
    for i in picked {
        flags[i] = true;
    }
    let mut g = groom.clone();
    g.set_guides(flags)?;
    Ok(g)
}
