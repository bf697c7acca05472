//! The coily style: tight coils around macro paths that fill a large rounded volume.
//!
//! **Macro path.** From the root `p₀` with the scalp's interpolated vertex normal `n`, steps of the groom step `ds`. The
//! wanted direction at arc length `s` and point `p` is
//! `want = normalize(n·w + f·(1 − w))`, `w = exp(−s/λ)` ([`VolumeParams::lift`]), and the
//! direction relaxes toward it, `dir ← normalize(dir + k·(want − dir))`,
//! `k = 1 − exp(−ds / bend)`. Until the path reaches the outer sphere (centre
//! `o = head_centre + centre_offset`, radius `R` jittered by −3 %…0 per strand, drawn in below
//! its equator: `R(û) = R·(1 − κ·smoothstep(0, 0.8, −û.y))` in direction `û` from `o`, `κ`
//! [`VolumeParams::tuck`], so the volume's lower edge rounds in toward the neck)
//! `f = normalize(r̂ + ρ·φ·Ŷ)`, `r̂ = normalize(p − o)`, `ρ` [`VolumeParams::front_rise`] and
//! `φ = smoothstep(z_head, z_head + 6 cm, p₀.z)` (hairline hair rises); a step that would
//! leave the sphere is projected onto it. From then on (arc length `s_hit`) the path slides along
//! the sphere: `f` is the part across `r̂` of `dir + ½·g`, `g = normalize(−Ŷ(1 − φ) − Ẑφ)`
//! (side and back hair curves down, front hair curves over the top toward the back). Every
//! point is pushed out of the bust to the strand's clearance. The path ends at
//! `s = max(reach·s_hit, MIN_LENGTH)` (`reach` uniform in [`VolumeParams::reach`]; below 1 it
//! is cut back inside the sphere), below the style's stop height, or at the style's maximum
//! length.
//!
//! **Coil.** The path is resampled at `curl_period / CURL_SAMPLES` and the helix of
//! [`StyleParams::curl_amplitude`] and [`StyleParams::curl_period`] (per-strand jitter as for
//! curly hair) is added in its parallel-transported frame, ramping up over
//! [`VolumeParams::coil_ramp`] from the root.

use glam::Vec3;
use rand::RngExt;
use rand_pcg::Pcg64Mcg;
use rayon::prelude::*;

use super::{
    CURL_SAMPLES, GrownStrand, MIN_LENGTH, Root, StyleParams, VolumeParams, add_curl,
    resample_polyline, smoothstep, strand_rng,
};
use crate::Region;
use crate::bust::Bust;

/// Grows the coily strands from `roots` (see the module docs).
pub(super) fn grow(
    prm: &StyleParams,
    vp: &VolumeParams,
    bust: &Bust,
    roots: &[Root],
    ds: f32,
    seed: u64,
) -> Vec<GrownStrand> {
    let normals = hair_render::shade::vertex_normals(&bust.scalp);
    let ctx = Grower { prm, vp, bust, ds };
    roots
        .par_iter()
        .enumerate()
        .map(|(i, root)| {
            let mut rng = strand_rng(seed, i);
            let n = smooth_normal(bust, &normals, root);
            grow_one(&ctx, root, n, &mut rng)
        })
        .collect()
}

/// The scalp's interpolated vertex normal at `root` (the face normal where that fails): the
/// macro paths keep their first direction for centimetres, and the face normals' jumps between
/// scalp triangles would open wedge-shaped gaps in the volume.
fn smooth_normal(bust: &Bust, normals: &[Vec3], root: &Root) -> Vec3 {
    let cp = bust.scalp_query.closest_point(root.p);
    let n = bust
        .scalp
        .triangles()
        .get(cp.face as usize)
        .map(|t| {
            t.iter()
                .zip(cp.barycentric)
                .map(|(&v, b)| normals.get(v as usize).copied().unwrap_or(Vec3::ZERO) * b)
                .sum::<Vec3>()
        })
        .unwrap_or(Vec3::ZERO);
    match n.try_normalize() {
        Some(n) if n.dot(root.n) > 0.0 => n,
        _ => root.n,
    }
}

/// What every strand of a coily style grows with: the style, its volume, the bust and the step.
struct Grower<'a> {
    prm: &'a StyleParams,
    vp: &'a VolumeParams,
    bust: &'a Bust,
    /// Step (metres).
    ds: f32,
}

/// The macro path of one strand (before the coil), root first.
fn macro_path(g: &Grower<'_>, root: &Root, normal: Vec3, rng: &mut Pcg64Mcg) -> Vec<Vec3> {
    let (prm, vp, bust, ds) = (g.prm, g.vp, g.bust, g.ds);
    let c = bust.head_centre;
    let o = c + vp.centre_offset;
    let radius = vp.radius * (0.97 + 0.03 * rng.random::<f32>());
    let clearance = prm.clearance[0] + (prm.clearance[1] - prm.clearance[0]) * rng.random::<f32>();
    let reach = vp.reach[0] + (vp.reach[1] - vp.reach[0]) * rng.random::<f32>();
    let stop_y = prm.stop_y + (rng.random::<f32>() - 0.5) * 0.02;
    let front = smoothstep(c.z, c.z + 0.06, root.p.z);
    let pull = (Vec3::NEG_Y * (1.0 - front) + Vec3::NEG_Z * front).normalize_or(Vec3::NEG_Y);
    let k = 1.0 - (-ds / vp.bend).exp();
    let mut p = root.p;
    let mut dir = normal;
    let mut pts = vec![p];
    let mut s = 0.0f32;
    let mut hit: Option<f32> = None;
    let max_steps = ((prm.length[1] / ds).ceil() as usize).max(2);
    for _ in 0..max_steps {
        let radial = (p - o).normalize_or(normal);
        let flow = match hit {
            None => (radial + Vec3::Y * (vp.front_rise * front)).normalize_or(radial),
            Some(_) => {
                let v = dir + pull * 0.5;
                (v - radial * v.dot(radial)).normalize_or(pull)
            }
        };
        let w = (-s / vp.lift).exp();
        let want = (normal * w + flow * (1.0 - w)).normalize_or(flow);
        dir = (dir + (want - dir) * k).normalize_or(want);
        let mut q = p + dir * ds;
        let out = (q - o).normalize_or(radial);
        let bound = radius * (1.0 - vp.tuck * smoothstep(0.0, 0.8, -out.y));
        if (q - o).length() > bound {
            q = o + out * bound;
            hit.get_or_insert(s + ds);
        }
        let cl = clearance.min(0.5 * s + 0.0005);
        q = bust.exact_out(bust.push_out(q, cl), 0.0005);
        dir = (q - p).normalize_or(dir);
        p = q;
        pts.push(p);
        s += ds;
        if hit.is_some_and(|h| s >= (h * reach).max(MIN_LENGTH)) {
            break;
        }
        if s >= MIN_LENGTH && p.y < stop_y {
            break;
        }
    }
    if let Some(h) = hit
        && reach < 1.0
    {
        // Cut back inside the sphere: keep the points within arc length reach·s_hit.
        let keep = ((h * reach).max(MIN_LENGTH) / ds).floor() as usize + 1;
        let keep = keep.max(3).min(pts.len());
        pts.truncate(keep);
    }
    pts
}

fn grow_one(g: &Grower<'_>, root: &Root, normal: Vec3, rng: &mut Pcg64Mcg) -> GrownStrand {
    let (prm, vp, bust, ds) = (g.prm, g.vp, g.bust, g.ds);
    let mut pts = macro_path(g, root, normal, rng);
    let fine = prm.curl_period / CURL_SAMPLES;
    if fine < ds {
        pts = resample_polyline(&pts, fine);
    }
    let regions = vec![Region::Loose; pts.len()];
    if prm.curl_amplitude > 0.0 {
        add_curl(&mut pts, &regions, prm, bust, [0.0, vp.coil_ramp], rng);
    }
    let rel = root.p - bust.head_centre;
    GrownStrand {
        points: pts,
        regions,
        tie_index: None,
        phase: rel.x.atan2(-rel.z) * bust.head_radius + rng.random::<f32>() * 0.0015,
    }
}
