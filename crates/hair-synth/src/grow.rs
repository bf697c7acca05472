//! Growing the ground-truth strands: simple guide-curve grooming on the bust.
//!
//! Each strand leaves the scalp along the surface normal (the *lift*, decaying as
//! `exp(−s / LIFT_LENGTH)`), then its direction relaxes toward a style-dependent target
//! (`dir ← normalize(dir + k·(want − dir))`, `k = 1 − exp(−ds / BEND_LENGTH)`): away from the
//! parting and down for parted styles, toward the strand's slot at the tie for gathered ones,
//! then down under gravity. After every step the point is pushed out of the bust along the SDF
//! gradient to a per-strand clearance (layering gives the hair volume). Tied strands then
//! follow a shared tail centreline (ponytail, half-up) or coil around a torus (bun). Waves and
//! curls are offsets in a parallel-transported frame, added after growing.

use glam::Vec3;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::bust::Bust;
use crate::{Region, Style};

/// Lift length over which strands leave along the scalp normal.
///
/// # Units
/// Metres.
pub const LIFT_LENGTH: f32 = 0.006;
/// Bending length of the direction relaxation.
///
/// # Units
/// Metres.
pub const BEND_LENGTH: f32 = 0.012;

/// Per-style parameters (written to `gt.json`).
///
/// # Units
/// Lengths in metres.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StyleParams {
    /// Style name.
    pub style: String,
    /// x of the parting plane (centre parting: 0), if the style has a parting.
    pub parting_x: Option<f32>,
    /// Strand length range `[min, max]` (loose part, or up to the tie for gathered strands).
    pub length: [f32; 2],
    /// Strands stop when they fall below this height (± jitter).
    pub stop_y: f32,
    /// Clearance range above the bust `[min, max]`.
    pub clearance: [f32; 2],
    /// Sideways sweep strength away from the parting.
    pub sweep: f32,
    /// Backward sweep strength (toward −Z).
    pub back: f32,
    /// Tie point (centre of the bundle), if gathered.
    pub tie: Option<Vec3>,
    /// Bundle radius at the tie.
    pub tie_radius: f32,
    /// Tail length after the tie (0 for a bun).
    pub tail_length: f32,
    /// Curl/wave amplitude (0: straight).
    pub curl_amplitude: f32,
    /// Curl/wave period along the strand.
    pub curl_period: f32,
    /// `true`: helical curls; `false`: planar waves.
    pub helical: bool,
    /// Only roots above `head_centre.y + gather_above` are gathered (half-up); `None`: all.
    pub gather_above: Option<f32>,
    /// Bun: torus major radius (0 when not a bun).
    pub bun_radius: f32,
}

/// One grown strand with its labels.
#[derive(Clone, Debug)]
pub struct GrownStrand {
    /// Points, root first.
    pub points: Vec<Vec3>,
    /// Region of each point.
    pub regions: Vec<Region>,
    /// Index of the first constrained point (after the tie), if tied.
    pub tie_index: Option<usize>,
    /// Groove phase coordinate (smooth across neighbouring roots, constant along the strand).
    pub phase: f32,
}

fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// The parameters of `style` on `bust`.
pub fn style_params(style: Style, bust: &Bust) -> StyleParams {
    let c = bust.head_centre;
    let r = bust.head_radius;
    let chin = bust.chin.y;
    let base = StyleParams {
        style: style.name().to_string(),
        parting_x: None,
        length: [0.3, 0.4],
        stop_y: 0.47,
        clearance: [0.0015, 0.009],
        sweep: 1.2,
        back: 0.5,
        tie: None,
        tie_radius: 0.0,
        tail_length: 0.0,
        curl_amplitude: 0.0,
        curl_period: 0.05,
        helical: false,
        gather_above: None,
        bun_radius: 0.0,
    };
    match style {
        Style::ShortCrop => StyleParams {
            length: [0.03, 0.055],
            stop_y: c.y - 0.09,
            clearance: [0.0012, 0.005],
            sweep: 0.0,
            back: 1.0,
            ..base
        },
        Style::Bob => StyleParams {
            parting_x: Some(0.0),
            length: [0.2, 0.26],
            stop_y: chin + 0.005,
            ..base
        },
        Style::LongStraight => StyleParams {
            parting_x: Some(0.028),
            length: [0.42, 0.5],
            stop_y: 0.46,
            ..base
        },
        Style::Wavy => StyleParams {
            parting_x: Some(0.0),
            length: [0.32, 0.4],
            stop_y: 0.5,
            clearance: [0.002, 0.012],
            curl_amplitude: 0.012,
            curl_period: 0.07,
            ..base
        },
        Style::Curly => StyleParams {
            parting_x: Some(0.0),
            length: [0.22, 0.3],
            stop_y: 0.55,
            clearance: [0.003, 0.018],
            curl_amplitude: 0.006,
            curl_period: 0.018,
            helical: true,
            ..base
        },
        Style::Ponytail => StyleParams {
            length: [0.35, 0.35],
            clearance: [0.001, 0.004],
            sweep: 0.0,
            tie: Some(c + Vec3::new(0.0, 0.62, -0.78).normalize() * (r + 0.012)),
            tie_radius: 0.008,
            tail_length: 0.3,
            ..base
        },
        Style::Bun => StyleParams {
            length: [0.35, 0.35],
            clearance: [0.001, 0.004],
            sweep: 0.0,
            tie: Some(c + Vec3::new(0.0, 0.15, -1.0).normalize() * (r + 0.018)),
            tie_radius: 0.01,
            bun_radius: 0.022,
            ..base
        },
        Style::HalfUp => StyleParams {
            length: [0.4, 0.48],
            stop_y: 0.47,
            tie: Some(c + Vec3::new(0.0, 0.3, -1.0).normalize() * (r + 0.02)),
            tie_radius: 0.007,
            tail_length: 0.2,
            gather_above: Some(0.02),
            sweep: 0.0,
            ..base
        },
    }
}

/// A root on the scalp: position and outward unit normal.
#[derive(Clone, Copy, Debug)]
pub struct Root {
    /// Position on the scalp.
    pub p: Vec3,
    /// Outward unit normal of its scalp triangle.
    pub n: Vec3,
}

/// `count` area-uniform roots on the scalp patch (seeded), offset `ROOT_OFFSET` outward.
pub fn sample_roots(bust: &Bust, count: usize, seed: u64) -> Vec<Root> {
    let scalp = &bust.scalp;
    let mut cdf = Vec::with_capacity(scalp.face_count());
    let mut total = 0.0f64;
    for f in 0..scalp.face_count() {
        let [a, b, c] = scalp.face_positions(f).map(|v| v.as_dvec3());
        total += 0.5 * (b - a).cross(c - a).length();
        cdf.push(total);
    }
    let mut rng = Pcg64Mcg::seed_from_u64(seed ^ 0x5ca1_9000);
    (0..count)
        .map(|_| {
            let x: f64 = rng.random::<f64>() * total;
            let f = cdf.partition_point(|&c| c <= x).min(cdf.len() - 1);
            let (mut u, mut v): (f32, f32) = (rng.random(), rng.random());
            if u + v > 1.0 {
                u = 1.0 - u;
                v = 1.0 - v;
            }
            let [a, b, c] = scalp.face_positions(f);
            let n = (b - a).cross(c - a).normalize_or(Vec3::Y);
            let p = a * (1.0 - u - v) + b * u + c * v;
            Root {
                p: p + n * ROOT_OFFSET,
                n,
            }
        })
        .collect()
}

/// Roots sit this far outside the scalp (so that the inside test is unambiguous).
///
/// # Units
/// Metres.
pub const ROOT_OFFSET: f32 = 0.0002;

/// A centreline with a parallel-transported frame, spaced `ds`.
struct Centreline {
    points: Vec<Vec3>,
    e1: Vec<Vec3>,
    e2: Vec<Vec3>,
}

fn transport_frames(points: &[Vec3], up_hint: Vec3) -> (Vec<Vec3>, Vec<Vec3>) {
    let n = points.len();
    let mut e1 = Vec::with_capacity(n);
    let mut e2 = Vec::with_capacity(n);
    let tangent = |k: usize| -> Vec3 {
        let a = points[k.saturating_sub(1)];
        let b = points[(k + 1).min(n - 1)];
        (b - a).normalize_or(Vec3::NEG_Y)
    };
    if n == 0 {
        return (e1, e2);
    }
    let t0 = tangent(0);
    let mut u = up_hint - t0 * up_hint.dot(t0);
    if u.length_squared() < 1e-8 {
        u = t0.any_orthonormal_vector();
    }
    let mut u = u.normalize();
    for k in 0..n {
        let t = tangent(k);
        u = (u - t * u.dot(t)).normalize_or(t.any_orthonormal_vector());
        e1.push(u);
        e2.push(t.cross(u));
    }
    (e1, e2)
}

fn tail_centreline(bust: &Bust, tie: Vec3, length: f32, radius: f32, ds: f32) -> Centreline {
    let c = bust.head_centre;
    let out = (tie - c).normalize_or(Vec3::NEG_Z);
    let mut dir = (out + Vec3::new(0.0, 0.3, 0.0)).normalize();
    let mut p = tie;
    let mut points = vec![p];
    let steps = (length / ds).ceil() as usize;
    for _ in 0..steps {
        dir = (dir + Vec3::NEG_Y * (ds / 0.05)).normalize();
        let q = bust.push_out(p + dir * ds, radius * 1.6);
        dir = (q - p).normalize_or(dir);
        p = q;
        points.push(p);
    }
    let (e1, e2) = transport_frames(&points, Vec3::X);
    Centreline { points, e1, e2 }
}

/// Grows every strand of `style` from `roots`.
pub fn grow(
    style: Style,
    params: &StyleParams,
    bust: &Bust,
    roots: &[Root],
    ds: f32,
    seed: u64,
) -> Vec<GrownStrand> {
    let tail = params.tie.and_then(|t| {
        (params.tail_length > 0.0)
            .then(|| tail_centreline(bust, t, params.tail_length, params.tie_radius, ds))
    });
    roots
        .par_iter()
        .enumerate()
        .map(|(i, root)| {
            let mut rng = Pcg64Mcg::seed_from_u64(
                seed.wrapping_mul(0x9e37_79b9_7f4a_7c15)
                    ^ (i as u64).wrapping_mul(0xd1b5_4a32_d192_ed03),
            );
            grow_one(style, params, bust, root, tail.as_ref(), ds, &mut rng)
        })
        .collect()
}

#[allow(clippy::too_many_arguments)]
fn grow_one(
    _style: Style,
    prm: &StyleParams,
    bust: &Bust,
    root: &Root,
    tail: Option<&Centreline>,
    ds: f32,
    rng: &mut Pcg64Mcg,
) -> GrownStrand {
    let c = bust.head_centre;
    let r = bust.head_radius;
    let clearance = prm.clearance[0] + (prm.clearance[1] - prm.clearance[0]) * rng.random::<f32>();
    let length = prm.length[0] + (prm.length[1] - prm.length[0]) * rng.random::<f32>();
    let stop_y = prm.stop_y + (rng.random::<f32>() - 0.5) * 0.02;
    let gathered = prm.tie.is_some()
        && prm
            .gather_above
            .is_none_or(|h| root.p.y > c.y + h + (rng.random::<f32>() - 0.5) * 0.01);
    let sigma = match prm.parting_x {
        Some(xp) if (root.p.x - xp).abs() > 1e-4 => (root.p.x - xp).signum(),
        Some(_) => {
            if rng.random::<bool>() {
                1.0
            } else {
                -1.0
            }
        }
        None => 0.0,
    };
    // Parting only governs roots in front of the crown.
    let part_w = smoothstep(c.z - 0.07, c.z - 0.02, root.p.z);
    // Bundle slot at the tie (disk perpendicular to the tail's first direction).
    let (slot, slot_off) = match prm.tie {
        Some(t) if gathered => {
            let a = rng.random::<f32>() * std::f32::consts::TAU;
            let rr = prm.tie_radius * rng.random::<f32>().sqrt();
            let (e1, e2) = match tail {
                Some(cl) => (cl.e1[0], cl.e2[0]),
                None => {
                    let ax = (t - c).normalize_or(Vec3::NEG_Z);
                    let e1 = ax.cross(Vec3::Y).normalize_or(Vec3::X);
                    (e1, ax.cross(e1))
                }
            };
            let off = (rr * a.cos(), rr * a.sin());
            (Some(t + e1 * off.0 + e2 * off.1), off)
        }
        _ => (None, (0.0, 0.0)),
    };
    let k = 1.0 - (-ds / BEND_LENGTH).exp();
    let mut p = root.p;
    let mut dir = root.n;
    let mut pts = vec![p];
    let mut s = 0.0f32;
    let max_steps = ((length / ds).ceil() as usize).max(2);
    let mut reached_tie = false;
    for _ in 0..max_steps {
        let flow = if let Some(sl) = slot {
            let to = sl - p;
            if to.length() < 1.5 * ds {
                pts.push(sl);
                reached_tie = true;
                break;
            }
            to.normalize() + Vec3::NEG_Y * 0.1
        } else {
            let top_w = smoothstep(c.y - 0.05, c.y + 0.02, p.y);
            let front_w = smoothstep(c.z - 0.02, c.z + 0.06, p.z);
            let mut f = Vec3::NEG_Y;
            // The sweep away from the parting fades once the strand has passed the side of
            // the head, so the hair falls there instead of flaring out sideways.
            let side_w = 1.0 - smoothstep(0.55 * r, 0.95 * r, (p.x - c.x).abs());
            f.x += sigma * prm.sweep * top_w * part_w * side_w;
            f.z -= prm.back * (0.3 + front_w);
            // Hair in front of the ears is kept off the face.
            if p.z > c.z + 0.02 && p.y < c.y + 0.02 {
                f.x += (p.x - 0.0).signum() * 0.6 * front_w;
            }
            f
        };
        let w = (-s / LIFT_LENGTH).exp();
        let want =
            (root.n * w + flow.normalize_or(Vec3::NEG_Y) * (1.0 - w)).normalize_or(Vec3::NEG_Y);
        dir = (dir + (want - dir) * k).normalize_or(want);
        let cl = clearance.min(0.5 * s + 0.0005);
        let mut q = bust.push_out(p + dir * ds, cl);
        q = bust.exact_out(q, 0.0005);
        dir = (q - p).normalize_or(dir);
        p = q;
        pts.push(p);
        s += ds;
        if slot.is_none() && s >= MIN_LENGTH && p.y < stop_y {
            break;
        }
    }
    let mut regions = vec![
        if gathered {
            Region::Gathering
        } else {
            Region::Loose
        };
        pts.len()
    ];
    let mut tie_index = None;
    if gathered && reached_tie {
        tie_index = Some(pts.len());
        if let Some(cl) = tail {
            let frac = 0.75 + 0.25 * rng.random::<f32>();
            let n = ((cl.points.len() as f32 * frac) as usize).max(2);
            for j in 1..n {
                let spread = 1.0 + 1.2 * (j as f32 / cl.points.len() as f32);
                let q = cl.points[j] + (cl.e1[j] * slot_off.0 + cl.e2[j] * slot_off.1) * spread;
                let q = bust.exact_out(bust.push_out(q, 0.001), 0.0005);
                pts.push(q);
            }
        } else if prm.bun_radius > 0.0
            && let Some(t) = prm.tie
        {
            let ax = (t - c).normalize_or(Vec3::NEG_Z);
            let e1 = ax.cross(Vec3::Y).normalize_or(Vec3::X);
            let e2 = ax.cross(e1);
            let centre = t + ax * 0.012;
            let theta0 = slot_off.1.atan2(slot_off.0);
            let psi0 = rng.random::<f32>() * std::f32::consts::TAU;
            let rminor = 0.011 * rng.random::<f32>().sqrt();
            let turns = 1.3 + 0.7 * rng.random::<f32>();
            let dtheta = ds / prm.bun_radius;
            let n = (turns * std::f32::consts::TAU / dtheta) as usize;
            for j in 0..n {
                let th = theta0 + j as f32 * dtheta;
                let radial = e1 * th.cos() + e2 * th.sin();
                let psi = psi0 + 3.0 * j as f32 * dtheta;
                let q = centre
                    + radial * prm.bun_radius
                    + (radial * psi.cos() + ax * psi.sin()) * rminor;
                let q = bust.exact_out(bust.push_out(q, 0.001), 0.0005);
                // Fill the jump from the tie slot to the torus.
                if j == 0 {
                    let last = *pts.last().expect("strand has its root");
                    let gap = (q - last).length();
                    let m = (gap / ds).floor() as usize;
                    for h in 1..m {
                        pts.push(last + (q - last) * (h as f32 / m as f32));
                    }
                }
                pts.push(q);
            }
        }
        regions.resize(pts.len(), Region::Constrained);
    }
    if prm.curl_amplitude > 0.0 {
        // Helices need ≥ CURL_SAMPLES points per turn: resample the untied base finer.
        let fine = prm.curl_period / CURL_SAMPLES;
        if prm.helical && tie_index.is_none() && fine < ds {
            pts = resample_polyline(&pts, fine);
            regions = vec![regions[0]; pts.len()];
        }
        add_curl(&mut pts, &regions, prm, bust, rng);
    }
    // Phase: root coordinate across the local flow.
    let across = if sigma != 0.0 && part_w > 0.5 {
        root.p.z
    } else {
        let rel = root.p - c;
        rel.x.atan2(-rel.z) * bust.head_radius
    };
    GrownStrand {
        points: pts,
        regions,
        tie_index,
        phase: across + rng.random::<f32>() * 0.0015,
    }
}

fn add_curl(
    pts: &mut [Vec3],
    regions: &[Region],
    prm: &StyleParams,
    bust: &Bust,
    rng: &mut Pcg64Mcg,
) {
    let (e1, e2) = transport_frames(pts, Vec3::X);
    // Curls: independent phase per strand. Waves: neighbouring strands wave together (one
    // period, a phase jitter of ±0.35 rad), so the waves read as waves, not frizz.
    let (phase0, period) = if prm.helical {
        (
            rng.random::<f32>() * std::f32::consts::TAU,
            prm.curl_period * (0.85 + 0.3 * rng.random::<f32>()),
        )
    } else {
        ((rng.random::<f32>() - 0.5) * 0.7, prm.curl_period)
    };
    let amp = prm.curl_amplitude * (0.7 + 0.6 * rng.random::<f32>());
    let mut s = 0.0f32;
    let base: Vec<Vec3> = pts.to_vec();
    for j in 1..pts.len() {
        s += (base[j] - base[j - 1]).length();
        if regions[j] != Region::Loose {
            continue;
        }
        let ramp = smoothstep(0.03, 0.07, s);
        // Curls advance with arc length; waves with height, so that neighbouring strands of
        // different lengths above a point are in phase there (waves read as bands).
        let ph = if prm.helical {
            phase0 + std::f32::consts::TAU * s / period
        } else {
            phase0 - std::f32::consts::TAU * (base[j].y - bust.head_centre.y) / period
        };
        let off = if prm.helical {
            e1[j] * ph.cos() + e2[j] * ph.sin()
        } else {
            // Waves sway along the head's horizontal circumference (the same sense for all
            // neighbouring strands), without a component along the strand.
            let rel = base[j] - bust.head_centre;
            let around = Vec3::new(-rel.z, 0.0, rel.x).normalize_or(Vec3::X);
            let t = (base[(j + 1).min(base.len() - 1)] - base[j - 1]).normalize_or(Vec3::NEG_Y);
            (around - t * around.dot(t)).normalize_or(e1[j]) * ph.sin()
        };
        let q = base[j] + off * (amp * ramp);
        pts[j] = bust.exact_out(bust.push_out(q, 0.001), 0.0005);
    }
}

/// Samples per helix turn of curly strands (the base polyline is resampled to
/// `curl_period / CURL_SAMPLES` before the helix is added).
pub const CURL_SAMPLES: f32 = 8.0;

/// `points` resampled at arc-length spacing `step` (first and last points kept).
///
/// # Units
/// `step` in metres (> 0).
pub fn resample_polyline(points: &[Vec3], step: f32) -> Vec<Vec3> {
    if points.len() < 2 || step.is_nan() || step <= 0.0 {
        return points.to_vec();
    }
    let mut out = vec![points[0]];
    let mut carry = 0.0f32;
    for w in points.windows(2) {
        let (a, b) = (w[0], w[1]);
        let len = (b - a).length();
        let mut t = step - carry;
        while t < len {
            out.push(a + (b - a) * (t / len));
            t += step;
        }
        carry = len - (t - step);
    }
    let last = *points.last().expect("len >= 2");
    if out
        .last()
        .is_some_and(|q| (*q - last).length() > 0.25 * step)
    {
        out.push(last);
    } else if let Some(q) = out.last_mut() {
        *q = last;
    }
    out
}

/// Per-point tangents of a polyline (central differences, one-sided at the ends; unit length).
pub fn polyline_tangents(points: &[Vec3]) -> Vec<Vec3> {
    let n = points.len();
    (0..n)
        .map(|k| {
            let a = points[k.saturating_sub(1)];
            let b = points[(k + 1).min(n.saturating_sub(1))];
            (b - a).normalize_or(Vec3::ZERO)
        })
        .collect()
}

/// The GT parting curve of a parting plane `x = xp`: vertical rays onto the scalp from the front
/// hairline to behind the crown, `samples` points (misses skipped).
pub fn parting_curve(bust: &Bust, xp: f32, samples: usize) -> Vec<Vec3> {
    let (lo, hi) = bust.scalp.bounding_box();
    let z0 = hi.z - 0.01;
    let z1 = bust.head_centre.z - 0.04;
    let _ = lo;
    (0..samples)
        .filter_map(|i| {
            let t = i as f32 / (samples.max(2) - 1) as f32;
            let z = z0 + (z1 - z0) * t;
            let o = Vec3::new(xp, bust.top + 0.1, z);
            bust.scalp_query
                .ray_hit(o, Vec3::NEG_Y, 0.5)
                .map(|h| h.point)
        })
        .collect()
}

/// Loose strands are at least this long before the height stop applies.
///
/// # Units
/// Metres.
pub const MIN_LENGTH: f32 = 0.02;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resample_keeps_ends_and_spacing() {
        let pts: Vec<Vec3> = (0..7)
            .map(|i| Vec3::new(i as f32 * 0.01, (i as f32 * 0.7).sin() * 0.004, 0.0))
            .collect();
        let out = resample_polyline(&pts, 0.002);
        assert_eq!(out[0], pts[0]);
        assert_eq!(*out.last().expect("non-empty"), pts[6]);
        // Interior chords are at most the step (chords of a polyline resampled by arc length).
        for w in out.windows(2) {
            assert!((w[1] - w[0]).length() <= 0.002 * 1.26 + 1e-6);
        }
        let arc: f32 = pts.windows(2).map(|w| (w[1] - w[0]).length()).sum();
        assert!(
            (out.len() as f32 - (arc / 0.002 + 1.0)).abs() <= 1.5,
            "{}",
            out.len()
        );
        assert_eq!(resample_polyline(&pts[..1], 0.002).len(), 1);
        assert_eq!(resample_polyline(&pts, f32::NAN), pts);
    }
}
