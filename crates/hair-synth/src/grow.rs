//! Growing the ground-truth strands: simple guide-curve grooming on the bust.
//!
//! Each strand leaves the scalp along the surface normal (the *lift*, decaying as
//! `exp(−s / LIFT_LENGTH)`), then its direction relaxes toward a style-dependent target
//! (`dir ← normalize(dir + k·(want − dir))`, `k = 1 − exp(−ds / BEND_LENGTH)`): away from the
//! parting and down for parted styles, toward the strand's slot at the tie for gathered ones,
//! then down under gravity. After every step the point is pushed out of the bust along the SDF
//! gradient to a per-strand clearance (layering gives the hair volume). Tied strands then
//! follow a shared tail centreline (ponytail, half-up) or coil around a torus (bun). Waves and
//! curls are offsets in a parallel-transported frame, added after growing. Face locks are a
//! steering term of the same model ([`FaceLockParams`]); the spiky and coily styles have their
//! own growth models ([`spiky`], [`coily`]).

use glam::Vec3;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::bust::Bust;
use crate::{Region, Style};

pub mod coily;
pub mod spiky;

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
    /// Spiky: the clumped spikes (absent for other styles).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spikes: Option<SpikeParams>,
    /// Coily: the rounded volume the coiled strands fill (absent for other styles).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub volume: Option<VolumeParams>,
    /// Face locks: the front locks that frame the face (absent for other styles).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub face_locks: Option<FaceLockParams>,
}

/// Parameters of the spiky style ([`spiky`]): strands gathered in clumps around seeded clump
/// centres on the scalp; each clump is a cone along its spike axis that tapers to a point.
///
/// # Units
/// Lengths in metres, angles in radians.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SpikeParams {
    /// Minimum distance between clump centres on the scalp (dart throwing). The spike lengths
    /// are [`StyleParams::length`]: `length[0]` at the lowest roots, up to `length[1]` on the
    /// crest.
    pub clump_spacing: f32,
    /// Upward bias `k_up` of the spike axis `a = normalize(n + k_up (0.3 + 0.7h)·Ŷ − k_back·Ẑ +
    /// jitter)`, `h` the clump's height weight.
    pub rise: f32,
    /// Backward bias `k_back` of the spike axis.
    pub back: f32,
    /// Half-width `w` of the crest: the length weight is `h·(0.35 + 0.65·exp(−(x/w)²))`, `h`
    /// the clump centre's height weight, `x` its offset from the midline.
    pub crest_width: f32,
    /// Taper exponent `γ`: a strand's offset from the clump spine shrinks as
    /// `(1 − t)^γ (1 + γt)` along the spike parameter `t ∈ [0, 1]`.
    pub taper: f32,
    /// Radius of the disc (across the normal, uniform by area) of the random vector added to a
    /// spike axis before normalising (about the tilt in radians).
    pub tilt: f32,
    /// Curvature of the spike: the spine is `a·L·t + k_bend·L·t²·b`, `b` the axis' downward
    /// perpendicular.
    pub bend: f32,
}

/// Parameters of the coily style ([`coily`]): a macro path leaves the scalp along the
/// normal, turns toward the radial direction of the shell centre (front strands up), runs inside
/// a sphere and slides along it once it gets there ("curves over"); the coil (a helix of
/// [`StyleParams::curl_period`], [`StyleParams::curl_amplitude`]) winds around that path.
///
/// # Units
/// Lengths in metres.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VolumeParams {
    /// Centre of the outer sphere relative to [`Bust::head_centre`].
    pub centre_offset: Vec3,
    /// Radius of the outer sphere.
    pub radius: f32,
    /// Relative shrink `κ` of that radius toward the bottom (`0`: a sphere).
    pub tuck: f32,
    /// Lift length `λ`: the macro direction blends the root normal with weight `exp(−s/λ)`.
    pub lift: f32,
    /// Bending length of the direction relaxation.
    pub bend: f32,
    /// Upward bias of strands rooted at the front (hairline hair rises before it curves back).
    pub front_rise: f32,
    /// Macro length as a fraction of the arc length at which the path reaches the sphere
    /// (`[min, max]`, uniform per strand; < 1 fills the inside, > 1 slides along the sphere).
    pub reach: [f32; 2],
    /// Arc length over which the coil amplitude ramps up from the root (smoothstep from 0).
    pub coil_ramp: f32,
}

/// Parameters of the face locks: strands rooted in front of [`FaceLockParams::root_z`] sweep
/// sideways from the parting over the temples, then hang down beside the face at a distance
/// from the bust in [`FaceLockParams::gap`] within a depth band in front of the ears, and fall
/// in front of the shoulders below the chin.
///
/// # Units
/// Lengths in metres.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FaceLockParams {
    /// Roots with `z ≥ root_z` (± 5 mm jitter) form the locks.
    pub root_z: f32,
    /// Above the eyes a lock sweeps sideways (dropping slowly) until `|x − parting_x|` exceeds
    /// this half-width of the face.
    pub face_half_width: f32,
    /// Depth band `[min, max]` (`z`) in which each lock (uniform pick) hangs beside the face.
    pub depth: [f32; 2],
    /// Distance range `[min, max]` to the bust a lock keeps beside the face (uniform pick).
    pub gap: [f32; 2],
    /// Strength of the pull toward that distance, along the direction to the closest bust point.
    pub hug: f32,
    /// Forward (`+Z`) bias below the chin, so the locks fall in front of the shoulders.
    pub forward: f32,
    /// The depth (`z`) below the chin up to which the forward bias acts.
    pub chest_depth: f32,
    /// Range `[min, max]` of the distance from the parting plane (uniform pick) at which a lock
    /// falls below the chin, in front of the shoulder.
    pub chest_x: [f32; 2],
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
        spikes: None,
        volume: None,
        face_locks: None,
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
        Style::Spiky => StyleParams {
            length: [0.03, 0.08],
            stop_y: c.y - 0.09,
            clearance: [0.001, 0.003],
            sweep: 0.0,
            back: 0.0,
            spikes: Some(SpikeParams {
                clump_spacing: 0.016,
                rise: 2.0,
                back: 0.15,
                crest_width: 0.035,
                taper: 1.5,
                tilt: 0.12,
                bend: 0.1,
            }),
            ..base
        },
        Style::Coily => StyleParams {
            length: [0.06, 0.2],
            stop_y: c.y - 0.105,
            clearance: [0.002, 0.006],
            sweep: 0.0,
            back: 0.0,
            curl_amplitude: 0.004,
            curl_period: 0.008,
            helical: true,
            volume: Some(VolumeParams {
                centre_offset: Vec3::new(0.0, 0.02, -0.02),
                radius: 0.19,
                tuck: 0.25,
                lift: 0.015,
                bend: 0.03,
                front_rise: 1.0,
                reach: [0.8, 1.3],
                coil_ramp: 0.01,
            }),
            ..base
        },
        Style::FaceLocks => StyleParams {
            parting_x: Some(0.0),
            length: [0.42, 0.5],
            stop_y: 0.46,
            face_locks: Some(FaceLockParams {
                root_z: c.z + 0.035,
                face_half_width: 0.065,
                depth: [0.075, 0.105],
                gap: [0.008, 0.018],
                hug: 1.0,
                forward: 1.0,
                chest_depth: 0.1,
                chest_x: [0.065, 0.11],
            }),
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
    if let Some(sp) = &params.spikes {
        return spiky::grow(params, sp, bust, roots, ds, seed);
    }
    if let Some(vp) = &params.volume {
        return coily::grow(params, vp, bust, roots, ds, seed);
    }
    let tail = params.tie.and_then(|t| {
        (params.tail_length > 0.0)
            .then(|| tail_centreline(bust, t, params.tail_length, params.tie_radius, ds))
    });
    roots
        .par_iter()
        .enumerate()
        .map(|(i, root)| {
            let mut rng = strand_rng(seed, i);
            grow_one(style, params, bust, root, tail.as_ref(), ds, &mut rng)
        })
        .collect()
}

/// The random stream of strand `i` (independent of the thread that grows it).
fn strand_rng(seed: u64, i: usize) -> Pcg64Mcg {
    Pcg64Mcg::seed_from_u64(
        seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ (i as u64).wrapping_mul(0xd1b5_4a32_d192_ed03),
    )
}

/// A face lock's per-strand choices.
struct Lock<'a> {
    params: &'a FaceLockParams,
    /// Depth (`z`) it hangs at beside the face.
    depth: f32,
    /// Distance it keeps from the bust there.
    gap: f32,
    /// Distance from the parting plane below the chin.
    chest_x: f32,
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
    let lock = prm.face_locks.as_ref().and_then(|fl| {
        let z0 = fl.root_z + (rng.random::<f32>() - 0.5) * 0.01;
        let depth = fl.depth[0] + (fl.depth[1] - fl.depth[0]) * rng.random::<f32>();
        let gap = fl.gap[0] + (fl.gap[1] - fl.gap[0]) * rng.random::<f32>();
        let chest_x = fl.chest_x[0] + (fl.chest_x[1] - fl.chest_x[0]) * rng.random::<f32>();
        (root.p.z >= z0).then_some(Lock {
            params: fl,
            depth,
            gap,
            chest_x,
        })
    });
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
            if let Some(lk) = &lock {
                lock_flow(&mut f, lk, prm, bust, p, sigma);
            } else {
                f.z -= prm.back * (0.3 + front_w);
                // Hair in front of the ears is kept off the face.
                if p.z > c.z + 0.02 && p.y < c.y + 0.02 {
                    f.x += (p.x - 0.0).signum() * 0.6 * front_w;
                }
            }
            f
        };
        let w = (-s / LIFT_LENGTH).exp();
        let want =
            (root.n * w + flow.normalize_or(Vec3::NEG_Y) * (1.0 - w)).normalize_or(Vec3::NEG_Y);
        dir = (dir + (want - dir) * k).normalize_or(want);
        let mut cl = clearance.min(0.5 * s + 0.0005);
        if let Some(lk) = &lock
            && p.y < c.y + 0.01
        {
            // Locks beside the face never touch it.
            cl = cl.max(0.5 * lk.gap);
        }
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
        add_curl(&mut pts, &regions, prm, bust, CURL_RAMP, rng);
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

/// Arc-length ramp `[start, end]` over which curls and waves grow from zero to full amplitude
/// (smoothstep), for the styles grown by the guide-curve model.
///
/// # Units
/// Metres.
pub const CURL_RAMP: [f32; 2] = [0.03, 0.07];

/// Adds helical curls or planar waves of `prm`'s amplitude and period to the loose points of
/// `pts`, the amplitude ramping up over the arc lengths `ramp` (metres).
/// The steering of a face lock at `p`, added to the guide-curve flow `f` (gravity and the
/// sweep away from the parting; `sigma` is the lock's side of the parting):
/// * across the forehead (between the eyes and the top of the head, in front,
///   `|x − x_p| <` the face half-width `w`): sideways, `f.x += 1.5 σ a`, `f.y ← f.y (1 − 0.8 a)`,
///   `a` the product of the four smoothstep weights;
/// * beside the face (below the temples, above the chin): toward the lock's depth,
///   `f.z += clamp((z_l − z) / 2 cm, ±1)`, and sideways toward its distance `g` from the bust,
///   `f.x += hug · clamp((d − g) / 1 cm, ±1) · (c − p).x / d`, `c` the closest bust point,
///   `d = |c − p|` (sideways only, so a lock does not wrap around the chin);
/// * below the chin (weight `b = smoothstep(y_chin + 3 cm, y_chin − 2 cm, y)`): forward until
///   the chest depth `z_c`, `f.z += forward · b · clamp((z_c − z) / 2 cm, 0, 1)`, and toward the
///   lock's distance `x_c` from the parting plane, `f.x += σ b clamp((x_c − |x − x_p|) / 2 cm, ±1)`.
fn lock_flow(f: &mut Vec3, lk: &Lock<'_>, prm: &StyleParams, bust: &Bust, p: Vec3, sigma: f32) {
    let fl = lk.params;
    let c = bust.head_centre;
    let eye = bust.mid_eye.y;
    let chin = bust.chin.y;
    let xp = prm.parting_x.unwrap_or(0.0);
    let inside = 1.0
        - smoothstep(
            fl.face_half_width - 0.01,
            fl.face_half_width + 0.005,
            (p.x - xp).abs(),
        );
    let across = inside
        * smoothstep(eye + 0.01, eye + 0.04, p.y)
        * (1.0 - smoothstep(c.y + 0.02, c.y + 0.05, p.y))
        * smoothstep(c.z, c.z + 0.04, p.z);
    f.x += sigma * 1.5 * across;
    f.y *= 1.0 - 0.8 * across;
    let face_w = (1.0 - smoothstep(c.y, c.y + 0.04, p.y)) * smoothstep(chin - 0.03, chin, p.y);
    if face_w > 0.0 {
        f.z += ((lk.depth - p.z) / 0.02).clamp(-1.0, 1.0) * face_w;
        let cp = bust.query.closest_point(p);
        if cp.distance > 1e-5 {
            let to = (cp.point.x - p.x) / cp.distance;
            f.x += to * fl.hug * ((cp.distance - lk.gap) / 0.01).clamp(-1.0, 1.0) * face_w;
        }
    }
    let chest_w = smoothstep(chin + 0.03, chin - 0.02, p.y);
    f.z += fl.forward * chest_w * ((fl.chest_depth - p.z) / 0.02).clamp(0.0, 1.0);
    f.x += sigma * chest_w * ((lk.chest_x - (p.x - xp).abs()) / 0.02).clamp(-1.0, 1.0);
}

fn add_curl(
    pts: &mut [Vec3],
    regions: &[Region],
    prm: &StyleParams,
    bust: &Bust,
    ramp: [f32; 2],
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
        let ramp = smoothstep(ramp[0], ramp[1], s);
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
