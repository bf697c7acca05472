//! Curl: a helical offset around each strand.

use std::f32::consts::TAU;

use glam::{Quat, Vec3};
use rand::RngExt;
use serde::{Deserialize, Serialize};

use super::{MAX_POINTS_PER_STRAND, ModifierError, check, map_points, strand_rng, tangents};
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

/// The curl at a point of the macro strand, for [`curl_layer`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LocalCurl {
    /// Period along the macro strand (metres; ≤ 0: no curl here).
    pub period_m: f32,
    /// Helix radius (metres; ≤ 0: no curl here).
    pub amplitude_m: f32,
    /// `+1` right-handed, `−1` left-handed.
    pub handedness: f32,
}

/// Options of [`curl_layer`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
#[non_exhaustive]
pub struct CurlLayerOptions {
    /// Arc length over which the radius ramps up from 0 at the root (smoothstep).
    ///
    /// # Units
    /// Metres.
    pub ramp_m: f32,
    /// Strands whose largest radius stays below this are left as they are.
    ///
    /// # Units
    /// Metres.
    pub min_amplitude_m: f32,
    /// Points per turn of the curled strand (the macro strand is resampled to
    /// `period / samples_per_turn` where it curls).
    pub samples_per_turn: f32,
    /// Per-strand period factor `1 + period_jitter · (2u − 1)`.
    pub period_jitter: f32,
    /// Per-strand radius factor `1 + amplitude_jitter · (2u − 1)`.
    pub amplitude_jitter: f32,
    /// Seed (phase and jitters per strand).
    pub seed: u64,
}

impl CurlLayerOptions {
    /// Default [`CurlLayerOptions::ramp_m`]: 2 cm.
    pub const DEFAULT_RAMP_M: f32 = 0.02;
    /// Default [`CurlLayerOptions::min_amplitude_m`]: 0.5 mm.
    pub const DEFAULT_MIN_AMPLITUDE_M: f32 = 0.0005;
    /// Default [`CurlLayerOptions::samples_per_turn`].
    pub const DEFAULT_SAMPLES_PER_TURN: f32 = 12.0;
    /// Default [`CurlLayerOptions::period_jitter`] (± 10 %).
    pub const DEFAULT_PERIOD_JITTER: f32 = 0.1;
    /// Default [`CurlLayerOptions::amplitude_jitter`] (± 25 %).
    pub const DEFAULT_AMPLITUDE_JITTER: f32 = 0.25;

    /// Sets the seed.
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    /// Checks every option's range.
    pub fn validate(&self) -> Result<(), ModifierError> {
        check(
            "ramp_m",
            self.ramp_m,
            self.ramp_m >= 0.0,
            "a ramp >= 0 (metres)",
        )?;
        check(
            "min_amplitude_m",
            self.min_amplitude_m,
            self.min_amplitude_m >= 0.0,
            "a radius >= 0 (metres)",
        )?;
        check(
            "samples_per_turn",
            self.samples_per_turn,
            (4.0..=64.0).contains(&self.samples_per_turn),
            "4 to 64 points per turn",
        )?;
        check(
            "period_jitter",
            self.period_jitter,
            (0.0..0.9).contains(&self.period_jitter),
            "a jitter in [0, 0.9)",
        )?;
        check(
            "amplitude_jitter",
            self.amplitude_jitter,
            (0.0..=1.0).contains(&self.amplitude_jitter),
            "a jitter in [0, 1]",
        )
    }
}

impl Default for CurlLayerOptions {
    fn default() -> Self {
        Self {
            ramp_m: Self::DEFAULT_RAMP_M,
            min_amplitude_m: Self::DEFAULT_MIN_AMPLITUDE_M,
            samples_per_turn: Self::DEFAULT_SAMPLES_PER_TURN,
            period_jitter: Self::DEFAULT_PERIOD_JITTER,
            amplitude_jitter: Self::DEFAULT_AMPLITUDE_JITTER,
            seed: 0,
        }
    }
}

/// What [`curl_layer`] did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CurlLayerReport {
    /// Strands that got a curl.
    pub curled_strands: usize,
    /// Points whose offset was shrunk to stay allowed (`keep`).
    pub shrunk_points: usize,
    /// Points left on the macro strand because no shrunk offset was allowed.
    pub flattened_points: usize,
    /// Total length before and after (metres).
    pub length_m: [f64; 2],
}

/// Curls every strand around itself with the curl of where it passes (beyond the paper):
/// at macro arc length `s`, the point moves to
/// `p(s) + r(s) (cos θ(s) N + sin θ(s) B)`, with `(T, N, B)` a rotation-minimising frame,
/// `θ(s) = φ + h 2π ∫₀ˢ dσ / (j_P P(σ))` (`h` the handedness of the strand's curl, a majority
/// of its points; `φ` a random phase; `j_P` the strand's period factor) and
/// `r(s) = j_A A(s) smoothstep(0, ramp, s)`. `curl(p)` gives `P` and `A` at a macro point.
/// The macro strand is first resampled where it curls, to `samples_per_turn` points per turn.
/// A point `keep` refuses (outside the hair volume, inside the head) has its offset halved up
/// to three times, then stays on the macro strand. Roots never move. A curled strand is longer
/// than its macro strand by about `√(1 + (2πA/P)²)`.
///
/// Per-point widths and colours follow the nearest macro point; other attributes are kept.
pub fn curl_layer(
    groom: &Groom,
    curl: impl Fn(Vec3) -> LocalCurl + Sync,
    keep: impl Fn(Vec3) -> bool + Sync,
    options: &CurlLayerOptions,
) -> Result<(Groom, CurlLayerReport), ModifierError> {
    use rayon::prelude::*;
    options.validate()?;
    let o = *options;
    let offsets = groom.offsets();
    let pts = groom.points();
    // Which macro point each output point came from: only needed for per-point attributes.
    let track = groom.point_widths().is_some() || groom.point_colors().is_some();
    struct Out {
        points: Vec<Vec3>,
        source: Vec<usize>,
        curled: bool,
        shrunk: usize,
        flat: usize,
        len: [f64; 2],
    }
    let per: Vec<Out> = (0..groom.strand_count())
        .into_par_iter()
        .map(|i| {
            let p = &pts[offsets[i]..offsets[i + 1]];
            let arc = crate::groom::arc_lengths(p);
            let len0 = arc.last().copied().unwrap_or(0.0);
            let plain = |len| Out {
                points: p.to_vec(),
                source: if track {
                    (0..p.len()).collect()
                } else {
                    Vec::new()
                },
                curled: false,
                shrunk: 0,
                flat: 0,
                len: [len, len],
            };
            if p.len() < 2 {
                return plain(len0);
            }
            let local: Vec<LocalCurl> = p.iter().map(|&q| curl(q)).collect();
            let active = |c: &LocalCurl| {
                c.period_m > 0.0 && c.amplitude_m.is_finite() && c.period_m.is_finite()
            };
            let amax = local
                .iter()
                .filter(|c| active(c))
                .map(|c| c.amplitude_m)
                .fold(0.0f32, f32::max);
            if amax < o.min_amplitude_m.max(1e-9) {
                return plain(len0);
            }
            let mut rng = strand_rng(o.seed, i);
            let phase: f32 = rng.random_range(0.0..TAU);
            let jp = 1.0 + o.period_jitter * (2.0 * rng.random::<f32>() - 1.0);
            let ja = 1.0 + o.amplitude_jitter * (2.0 * rng.random::<f32>() - 1.0);
            let hand = if local
                .iter()
                .filter(|c| active(c))
                .map(|c| c.handedness)
                .sum::<f32>()
                < 0.0
            {
                -1.0
            } else {
                1.0
            };
            // Resample: each segment split so that no step exceeds period / samples_per_turn.
            let mut base = vec![p[0]];
            let mut src = if track { vec![0usize] } else { Vec::new() };
            let mut par: Vec<(f32, f32)> = vec![pr(&local[0], active(&local[0]))];
            for k in 1..p.len() {
                let seg = (arc[k] - arc[k - 1]) as f32;
                let (c0, c1) = (&local[k - 1], &local[k]);
                let per_min = [c0, c1]
                    .iter()
                    .filter(|c| active(c) && c.amplitude_m > 0.0)
                    .map(|c| c.period_m * jp)
                    .fold(f32::INFINITY, f32::min);
                let m = if per_min.is_finite() {
                    ((seg * o.samples_per_turn / per_min).ceil() as usize).clamp(1, 4096)
                } else {
                    1
                };
                let (a, b) = (pr(c0, active(c0)), pr(c1, active(c1)));
                for h in 1..=m {
                    let t = h as f32 / m as f32;
                    base.push(p[k - 1].lerp(p[k], t));
                    if track {
                        src.push(if t < 0.5 { k - 1 } else { k });
                    }
                    par.push(lerp_curl(a, b, t));
                }
            }
            if base.len() > MAX_POINTS_PER_STRAND {
                return plain(len0);
            }
            let tan = tangents(&base);
            let mut normal = tan[0].any_orthonormal_vector();
            let mut out = Vec::with_capacity(base.len());
            out.push(base[0]);
            let (mut s, mut theta) = (0.0f32, phase);
            let (mut shrunk, mut flat) = (0usize, 0usize);
            let mut len1 = 0.0f64;
            for k in 1..base.len() {
                // Transport by projection onto the new normal plane: rotation-minimising to
                // first order in the turn per step (≥ 12 steps per turn of the curl, far more
                // per turn of the macro strand), and cheaper than a rotation per point.
                normal = (normal - tan[k] * tan[k].dot(normal))
                    .normalize_or(tan[k].any_orthonormal_vector());
                let binormal = tan[k].cross(normal);
                let ds = base[k].distance(base[k - 1]);
                s += ds;
                let (period, amp) = par[k];
                if period > 0.0 {
                    theta += hand * TAU * ds / (period * jp);
                }
                let ramp = smoothstep(0.0, o.ramp_m, s);
                let mut r = amp * ja * ramp;
                let (sin, cos) = theta.sin_cos();
                let dir = normal * cos + binormal * sin;
                let mut q = base[k] + dir * r;
                let mut tries = 0;
                while r > 0.0 && !keep(q) {
                    tries += 1;
                    if tries > 3 {
                        r = 0.0;
                        q = base[k];
                        flat += 1;
                        break;
                    }
                    r *= 0.5;
                    q = base[k] + dir * r;
                }
                if tries > 0 && r > 0.0 {
                    shrunk += 1;
                }
                len1 += f64::from(q.distance(out[k - 1]));
                out.push(q);
            }
            Out {
                points: out,
                source: src,
                curled: true,
                shrunk,
                flat,
                len: [len0, len1],
            }
        })
        .collect();
    let mut report = CurlLayerReport::default();
    let mut parts = groom.clone().into_parts();
    let mut points = Vec::with_capacity(per.iter().map(|o| o.points.len()).sum());
    let mut offs = Vec::with_capacity(per.len() + 1);
    offs.push(0);
    let mut source = Vec::with_capacity(points.capacity());
    for (i, o) in per.into_iter().enumerate() {
        report.curled_strands += usize::from(o.curled);
        report.shrunk_points += o.shrunk;
        report.flattened_points += o.flat;
        report.length_m[0] += o.len[0];
        report.length_m[1] += o.len[1];
        source.extend(o.source.iter().map(|k| offsets[i] + k));
        points.extend(o.points);
        offs.push(points.len());
    }
    if let Some(w) = parts.point_width.take() {
        parts.point_width = Some(source.iter().map(|&k| w[k]).collect());
    }
    if let Some(c) = parts.point_color.take() {
        parts.point_color = Some(source.iter().map(|&k| c[k]).collect());
    }
    parts.points = points;
    parts.offsets = offs;
    Ok((Groom::new(parts)?, report))
}

/// `(period, amplitude)` of a local curl (zero amplitude where inactive).
fn pr(c: &LocalCurl, active: bool) -> (f32, f32) {
    if active {
        (c.period_m, c.amplitude_m.max(0.0))
    } else {
        (0.0, 0.0)
    }
}

/// Interpolates `(period, amplitude)`: the amplitude linearly, the period geometrically where
/// both ends have one (else the end that has one).
fn lerp_curl(a: (f32, f32), b: (f32, f32), t: f32) -> (f32, f32) {
    let amp = a.1 + (b.1 - a.1) * t;
    let period = match (a.0 > 0.0, b.0 > 0.0) {
        (true, true) => (a.0.ln() + (b.0.ln() - a.0.ln()) * t).exp(),
        (true, false) => a.0,
        (false, true) => b.0,
        (false, false) => 0.0,
    };
    (period, amp)
}

fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    if e1 <= e0 {
        return if x >= e1 { 1.0 } else { 0.0 };
    }
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}
