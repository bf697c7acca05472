//! The spiky style: short gelled spikes standing up and out from the crown.
//!
//! **Clumps.** Clump centres `c_k` are chosen by dart throwing over [`CLUMP_CANDIDATES`]
//! area-uniform scalp samples (seeded, independent of the strand count): a candidate is kept
//! when it lies at least [`SpikeParams::clump_spacing`] from every kept one. Clump `k`, with the
//! scalp normal `n_k` at `c_k`, gets
//! * a height weight `h = smoothstep(y_head − 7 cm, y_top, c_k.y)` and a crest weight
//!   `m = 0.35 + 0.65·exp(−((c_k.x − x_head)/w)²)` (`w` the crest half-width), and the length
//!   `L_k = L₀ + (L₁ − L₀)·h·m·(0.85 + 0.3u)` (`[L₀, L₁]` the style's
//!   [`StyleParams::length`], `u` uniform in `[0, 1)`), so spikes are longest on
//!   a mohawk-like crest and shortest at the nape and above the ears;
//! * the axis `a_k = normalize(n_k + k_up (0.3 + 0.7h)·Ŷ − k_back·Ẑ + τ)`, `τ` uniform in a
//!   disc of radius [`SpikeParams::tilt`] across `n_k`: the spike leaves the scalp steeply, up
//!   on the crown, out and a little up lower down (where straight up would run into the head).
//!
//! **Strands.** A root `p` joins the clump with the nearest centre. Its strand is the curve
//! `q(t) = c_k + a_k L_k t + k_bend L_k t² b_k + (p − c_k)(1 − t)^γ (1 + γt) + e t²`,
//! with `b_k` the unit part of `−Ŷ` across `a_k` (a slight droop), `γ` the taper exponent (the
//! offset's profile is flat at the root, so strands leave the scalp along the spike, and the
//! clump narrows to a point at `t = 1`; past it the offset term is zero) and `e` a tip jitter
//! uniform in a 2 mm cube (its `t²` capped at 1). The strand is that curve cut at the arc length
//! `max(t_end·L_k, L₀)`, `t_end` uniform in `[0.75, 1]`: the clump thins toward its tip, and no
//! strand is shorter than `L₀`. The curve is resampled at the groom
//! step and each point is pushed out of the bust to the strand's clearance.

use glam::Vec3;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use rayon::prelude::*;

use super::{GrownStrand, MIN_LENGTH, Root, SpikeParams, StyleParams, smoothstep, strand_rng};
use crate::Region;
use crate::bust::Bust;

/// Scalp samples the clump centres are picked from.
pub const CLUMP_CANDIDATES: usize = 6000;

/// Samples of a strand's curve over `t ∈ [0, T_MAX]` before it is resampled at the groom step.
const CURVE_SAMPLES: usize = 144;
/// The curve parameter's range: past the tip (`t > 1`) the curve continues along the spine.
const T_MAX: f32 = 1.5;

/// One clump: its centre on the scalp, the spike axis and length.
#[derive(Clone, Copy, Debug)]
pub struct Clump {
    /// Centre on the scalp.
    ///
    /// # Units
    /// Metres.
    pub centre: Vec3,
    /// Unit spike axis.
    pub axis: Vec3,
    /// Unit droop direction across the axis.
    pub droop: Vec3,
    /// Spike length.
    ///
    /// # Units
    /// Metres.
    pub length: f32,
}

/// The clumps of the spiky style on `bust` (seeded; see the module docs).
pub fn clumps(prm: &StyleParams, sp: &SpikeParams, bust: &Bust, seed: u64) -> Vec<Clump> {
    let c = bust.head_centre;
    let candidates = super::sample_roots(bust, CLUMP_CANDIDATES, seed ^ 0x5b1c_e5c1_0a3f);
    let spacing2 = sp.clump_spacing * sp.clump_spacing;
    let mut kept: Vec<super::Root> = Vec::new();
    for cand in candidates {
        if kept
            .iter()
            .all(|k| (k.p - cand.p).length_squared() >= spacing2)
        {
            kept.push(cand);
        }
    }
    let mut rng = Pcg64Mcg::seed_from_u64(seed ^ 0x0c1a_3b5d_7e9f);
    kept.into_iter()
        .map(|k| {
            let h = smoothstep(c.y - 0.07, bust.top, k.p.y);
            let dx = (k.p.x - c.x) / sp.crest_width;
            let m = 0.35 + 0.65 * (-dx * dx).exp();
            let length = prm.length[0]
                + (prm.length[1] - prm.length[0]) * h * m * (0.85 + 0.3 * rng.random::<f32>());
            let phi = rng.random::<f32>() * std::f32::consts::TAU;
            let rad = sp.tilt * rng.random::<f32>().sqrt();
            let e1 = k.n.any_orthonormal_vector();
            let e2 = k.n.cross(e1);
            let tilt = (e1 * phi.cos() + e2 * phi.sin()) * rad;
            let up = sp.rise * (0.3 + 0.7 * h);
            let axis = (k.n + Vec3::Y * up - Vec3::Z * sp.back + tilt).normalize_or(Vec3::Y);
            let down = Vec3::NEG_Y - axis * axis.dot(Vec3::NEG_Y);
            let droop = down.try_normalize().unwrap_or(Vec3::NEG_Z);
            Clump {
                centre: k.p,
                axis,
                droop,
                length,
            }
        })
        .collect()
}

/// Grows the spiky strands from `roots` (see the module docs).
pub(super) fn grow(
    prm: &StyleParams,
    sp: &SpikeParams,
    bust: &Bust,
    roots: &[Root],
    ds: f32,
    seed: u64,
) -> Vec<GrownStrand> {
    let clumps = clumps(prm, sp, bust, seed);
    roots
        .par_iter()
        .enumerate()
        .map(|(i, root)| {
            let mut rng = strand_rng(seed, i);
            grow_one(prm, sp, bust, &clumps, root, ds, &mut rng)
        })
        .collect()
}

fn grow_one(
    prm: &StyleParams,
    sp: &SpikeParams,
    bust: &Bust,
    clumps: &[Clump],
    root: &Root,
    ds: f32,
    rng: &mut Pcg64Mcg,
) -> GrownStrand {
    let clearance = prm.clearance[0] + (prm.clearance[1] - prm.clearance[0]) * rng.random::<f32>();
    let t_end = 0.75 + 0.25 * rng.random::<f32>();
    let jitter = {
        let v = Vec3::new(
            rng.random::<f32>() - 0.5,
            rng.random::<f32>() - 0.5,
            rng.random::<f32>() - 0.5,
        );
        v * 0.002
    };
    let k = clumps
        .iter()
        .min_by(|a, b| {
            (a.centre - root.p)
                .length_squared()
                .total_cmp(&(b.centre - root.p).length_squared())
        })
        .copied()
        .unwrap_or(Clump {
            centre: root.p,
            axis: root.n,
            droop: root.n.any_orthonormal_vector(),
            length: prm.length[0],
        });
    // The strand's arc length: no strand is shorter than the shortest spike.
    let target = (t_end * k.length).max(prm.length[0]);
    let offset = root.p - k.centre;
    let at = |t: f32| -> Vec3 {
        let taper = if t < 1.0 {
            (1.0 - t).powf(sp.taper) * (1.0 + sp.taper * t)
        } else {
            0.0
        };
        k.centre
            + k.axis * (k.length * t)
            + k.droop * (sp.bend * k.length * t * t)
            + offset * taper
            + jitter * (t * t).min(1.0)
    };
    let mut curve = vec![at(0.0)];
    let mut arc = 0.0f32;
    for j in 1..=CURVE_SAMPLES {
        let q = at(T_MAX * j as f32 / CURVE_SAMPLES as f32);
        let prev = *curve.last().expect("the curve has its root");
        let len = (q - prev).length();
        if arc + len >= target {
            let f = if len > 0.0 { (target - arc) / len } else { 1.0 };
            curve.push(prev + (q - prev) * f);
            arc = target;
            break;
        }
        arc += len;
        curve.push(q);
    }
    let step = ds.min(arc / 3.0).max(MIN_LENGTH * 0.05);
    let mut pts = super::resample_polyline(&curve, step);
    pts[0] = root.p;
    let mut s = 0.0f32;
    for j in 1..pts.len() {
        s += (pts[j] - pts[j - 1]).length();
        let cl = clearance.min(0.5 * s + 0.0005);
        pts[j] = bust.exact_out(bust.push_out(pts[j], cl), 0.0005);
    }
    let rel = root.p - bust.head_centre;
    GrownStrand {
        regions: vec![Region::Loose; pts.len()],
        points: pts,
        tie_index: None,
        phase: rel.x.atan2(-rel.z) * bust.head_radius + rng.random::<f32>() * 0.0015,
    }
}
