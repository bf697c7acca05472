//! Length scale: multiply strand lengths with the roots fixed.

use glam::Vec3;
use rand::RngExt;
use serde::{Deserialize, Serialize};

use super::{MAX_POINTS_PER_STRAND, ModifierError, check, strand_rng};
use crate::groom::{Groom, GroomBuilder, arc_lengths};

/// Options of [`scale_length`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
#[non_exhaustive]
pub struct LengthScaleOptions {
    /// Length factor (> 0): 0.5 halves every strand, 2 doubles it.
    pub factor: f32,
    /// Per-strand random variation in `[0, 1)`: strand `i` uses `factor · (1 + jitter · u_i)`,
    /// `u_i` uniform in `[−1, 1]`.
    pub jitter: f32,
    /// Seed of the per-strand variation.
    pub seed: u64,
}

impl LengthScaleOptions {
    /// Default [`LengthScaleOptions::factor`].
    pub const DEFAULT_FACTOR: f32 = 1.0;
    /// Default [`LengthScaleOptions::jitter`].
    pub const DEFAULT_JITTER: f32 = 0.0;
    /// Default [`LengthScaleOptions::seed`].
    pub const DEFAULT_SEED: u64 = 0;

    /// Sets the factor.
    pub fn with_factor(mut self, factor: f32) -> Self {
        self.factor = factor;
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

impl Default for LengthScaleOptions {
    fn default() -> Self {
        Self {
            factor: Self::DEFAULT_FACTOR,
            jitter: Self::DEFAULT_JITTER,
            seed: Self::DEFAULT_SEED,
        }
    }
}

/// Scales every strand's length by its factor `f` with the root fixed.
///
/// `f ≤ 1` trims: the points with `s < f L` are kept and a last point is interpolated at
/// `s = f L`. `f > 1` extends: points are appended along the tip direction (the last non-zero
/// segment) at the strand's mean spacing `L / (n − 1)`, the last exactly at `s = f L`. The new
/// length is `f L` up to f32 rounding. Per-point widths and colours are interpolated at the cut or
/// copied from the tip. A zero-length strand is left as it is.
pub fn scale_length(groom: &Groom, options: &LengthScaleOptions) -> Result<Groom, ModifierError> {
    check(
        "factor",
        options.factor,
        options.factor > 0.0,
        "a finite length factor > 0",
    )?;
    check(
        "jitter",
        options.jitter,
        (0.0..1.0).contains(&options.jitter),
        "a jitter in [0, 1)",
    )?;
    let mut b = GroomBuilder::with_capacity(groom.strand_count(), groom.point_count());
    let (mut pts, mut pw, mut pc) = (Vec::new(), Vec::new(), Vec::new());
    for s in groom.strands() {
        let factor = if options.jitter > 0.0 {
            let u: f32 = strand_rng(options.seed, s.index).random_range(-1.0..=1.0);
            options.factor * (1.0 + options.jitter * u)
        } else {
            options.factor
        };
        let arc = arc_lengths(s.points);
        let n = s.points.len();
        let len = arc[n - 1];
        let target = len * f64::from(factor);
        pts.clear();
        pw.clear();
        pc.clear();
        if len == 0.0 || factor == 1.0 {
            pts.extend_from_slice(s.points);
            pw.extend_from_slice(s.point_width.unwrap_or(&[]));
            pc.extend_from_slice(s.point_color.unwrap_or(&[]));
        } else if factor < 1.0 {
            // Keep every point strictly before the cut, then the cut point.
            let keep = arc.partition_point(|&a| a < target).max(1);
            pts.extend_from_slice(&s.points[..keep]);
            let seg = keep - 1;
            let d = arc[seg + 1] - arc[seg];
            let f = if d > 0.0 {
                ((target - arc[seg]) / d).clamp(0.0, 1.0) as f32
            } else {
                0.0
            };
            pts.push(s.points[seg].lerp(s.points[seg + 1], f));
            if let Some(w) = s.point_width {
                pw.extend_from_slice(&w[..keep]);
                pw.push(w[seg] + (w[seg + 1] - w[seg]) * f);
            }
            if let Some(c) = s.point_color {
                pc.extend_from_slice(&c[..keep]);
                pc.push(c[seg].lerp(c[seg + 1], f));
            }
        } else {
            let spacing = len / (n - 1) as f64;
            let extra = ((target - len) / spacing).ceil().max(1.0);
            if extra + n as f64 > MAX_POINTS_PER_STRAND as f64 {
                return Err(ModifierError::TooManyPoints {
                    strand: s.index,
                    points: (extra + n as f64) as usize,
                    max: MAX_POINTS_PER_STRAND,
                });
            }
            let extra = extra as usize;
            let dir = s
                .points
                .windows(2)
                .rev()
                .map(|w| w[1] - w[0])
                .find(|d| d.length_squared() > 0.0)
                .map_or(Vec3::NEG_Y, |d| d.normalize());
            let tip = s.points[n - 1];
            pts.extend_from_slice(s.points);
            for j in 1..=extra {
                let ds = if j == extra {
                    target - len
                } else {
                    spacing * j as f64
                };
                pts.push(tip + dir * ds as f32);
            }
            if let Some(w) = s.point_width {
                pw.extend_from_slice(w);
                pw.extend(std::iter::repeat_n(w[n - 1], extra));
            }
            if let Some(c) = s.point_color {
                pc.extend_from_slice(c);
                pc.extend(std::iter::repeat_n(c[n - 1], extra));
            }
        }
        b.push_strand_full(
            &pts,
            s.attributes,
            s.point_width.map(|_| &pw[..]),
            s.point_color.map(|_| &pc[..]),
        );
    }
    Ok(b.build()?)
}
