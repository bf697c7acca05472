//! Curl estimation: the period, amplitude and handedness of curls too fine for the direction
//! field (beyond the paper, which lists curly hair among its failures).
//!
//! The direction field, the diffusion and the tracing reconstruct the **macro flow** (the curl
//! axis). Curls of a few millimetres around it are a second scale, estimated here from the same
//! guidance images the field uses and added to the traced strands by
//! `hair_groom::curl_layer`.
//!
//! # Per view ([`view_curl_samples`])
//! At a working resolution of about [`CurlOptions::working_width`] pixels (the 512² of an
//! answer; at 1024² the resampled lines are too soft; docs/decisions/009-curl-layer.md):
//! 1. a **fine** structure tensor (σ = [`CurlOptions::fine_sigma_px`]) gives the direction
//!    `α_f` of the strand under each line pixel (brighter than its surroundings), a **coarse**
//!    one (the fine directions' doubled angles averaged with σ = [`CurlOptions::coarse_sigma_m`])
//!    the local axis `α_c`;
//! 2. a curl of radius `A` and period `P` seen from the side is a sinusoid `x = A cos ωy`,
//!    `ω = 2π/P`: its slope against the axis is `tan δ = k sin t` with `k = Aω`, and its
//!    curvature `κ = ω k |cos t| / (1 + k² sin² t)^{3/2}`. Both are read where one strand is
//!    (along the line, one pixel each way for `κ`), so they do not depend on the neighbouring
//!    strands' phases, as an autocorrelation across the tile does (on a sheet of helices with
//!    ±5 % period jitter its peaks fall at random lags: neighbours decorrelate it within 6 px);
//! 3. per tile, the 80th percentile of `|tan δ|` gives `k` and then the 90th percentile of `κ`
//!    gives `ω`, matched to the same percentiles of the sinusoid (arc-length weighted, tabulated
//!    once); high percentiles, because the crests of a turn are in its near half, which a view
//!    shows, while a mean would depend on how much of the far half is hidden;
//! 4. in metres: the period through the G-buffer (the pixel length of the lifted axis
//!    direction, so foreshortening is undone), the amplitude `A = k/ω` at the lateral pixel
//!    size `z / f`;
//! 5. the handedness from the sign of `mean δ`: the hidden far half of each turn leaves the
//!    slope of the near half, whose sign against the axis is the helix's handedness for either
//!    sense of the axis (`−mean δ / mean |δ|` > 0: right-handed, on a sheet of helices).
//!
//! Both percentiles read low where the fine tensor blurs a tight crest (see the numbers in
//! docs/benchmark.md: periods come out long and radii short on coils of 8 mm).
//!
//! A tile whose period falls outside `[min_period_m, max_period_m]`, or with `k` below
//! [`CurlOptions::min_slope`], is evidence of **no curl** (amplitude 0): straight hair votes
//! against curling.
//!
//! # Over the hair ([`CurlField`])
//! The tiles' estimates (at their 3D points) are smoothed in a voxel grid with a Gaussian of
//! σ = [`CurlOptions::smooth_m`], weighted by each tile's coverage and coherence. A point is
//! curled where most of the evidence around it says so: its radius is the curled tiles'
//! weighted mean, faded out (smoothstep) as their share of the weight falls from 70 % to 50 %,
//! so scattered false curls on straight hair (a fifth of its tiles, at crossings and partings)
//! are outvoted; its period is the curled tiles' weighted geometric mean. A point far from every
//! tile gets radius 0. And the hair as a whole curls only when 40–60 % of all the tiles' weight
//! found a curl (docs/decisions/009-curl-layer.md).

use glam::{Vec2, Vec3};
use hair_render::{Camera, GBuffer, NO_FACE};
use serde::{Deserialize, Serialize};

use crate::{FieldError, ImageF32};

/// Options of the curl estimate.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
#[non_exhaustive]
pub struct CurlOptions {
    /// Views wider than this are box-downsampled by an integer factor to about this width.
    ///
    /// # Units
    /// Pixels.
    pub working_width: u32,
    /// σ of the fine structure tensor at the working resolution.
    ///
    /// # Units
    /// Pixels.
    pub fine_sigma_px: f32,
    /// σ of the coarse (axis) direction.
    ///
    /// # Units
    /// Metres.
    pub coarse_sigma_m: f32,
    /// Shortest period looked for.
    ///
    /// # Units
    /// Metres.
    pub min_period_m: f32,
    /// Longest period looked for (longer waves are the macro flow's).
    ///
    /// # Units
    /// Metres.
    pub max_period_m: f32,
    /// Side of a tile.
    ///
    /// # Units
    /// Metres.
    pub tile_m: f32,
    /// Pixels whose surface faces the camera less than this (`|n·l|`) are not used.
    pub min_facing: f32,
    /// Least `k = 2πA/P` for a curl (below: straight).
    pub min_slope: f32,
    /// σ of the smoothing over the hair.
    ///
    /// # Units
    /// Metres.
    pub smooth_m: f32,
}

impl CurlOptions {
    /// Default [`CurlOptions::working_width`]: 512 px.
    pub const DEFAULT_WORKING_WIDTH: u32 = 512;
    /// Default [`CurlOptions::fine_sigma_px`]: 1 px.
    pub const DEFAULT_FINE_SIGMA_PX: f32 = 1.0;
    /// Default [`CurlOptions::coarse_sigma_m`]: 8 mm.
    pub const DEFAULT_COARSE_SIGMA_M: f32 = 0.008;
    /// Default [`CurlOptions::min_period_m`]: 4 mm.
    pub const DEFAULT_MIN_PERIOD_M: f32 = 0.004;
    /// Default [`CurlOptions::max_period_m`]: 40 mm.
    pub const DEFAULT_MAX_PERIOD_M: f32 = 0.04;
    /// Default [`CurlOptions::tile_m`]: 24 mm.
    pub const DEFAULT_TILE_M: f32 = 0.024;
    /// Default [`CurlOptions::min_facing`].
    pub const DEFAULT_MIN_FACING: f32 = 0.5;
    /// Default [`CurlOptions::min_slope`] (a mean deviation of about 20°).
    pub const DEFAULT_MIN_SLOPE: f32 = 0.5;
    /// Default [`CurlOptions::smooth_m`]: 20 mm.
    pub const DEFAULT_SMOOTH_M: f32 = 0.02;

    /// Checks every option's range.
    pub fn validate(&self) -> Result<(), FieldError> {
        let bad = |what: &str, v: f32| {
            let expected = match what {
                "working_width" => "16..=8192 pixels",
                "max_period_m" => "more than min_period_m",
                "min_facing" => "0..=1",
                _ => "a positive finite number",
            };
            Err(FieldError::option(
                format!("curl.estimate.{what}"),
                v,
                expected,
            ))
        };
        if !(16..=8192).contains(&self.working_width) {
            return bad("working_width", self.working_width as f32);
        }
        for (name, v) in [
            ("fine_sigma_px", self.fine_sigma_px),
            ("coarse_sigma_m", self.coarse_sigma_m),
            ("min_period_m", self.min_period_m),
            ("max_period_m", self.max_period_m),
            ("tile_m", self.tile_m),
            ("smooth_m", self.smooth_m),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(name, v);
            }
        }
        if self.max_period_m <= self.min_period_m {
            return bad("max_period_m", self.max_period_m);
        }
        for (name, v) in [("min_facing", self.min_facing)] {
            if !(0.0..=1.0).contains(&v) {
                return bad(name, v);
            }
        }
        if !(self.min_slope.is_finite() && self.min_slope >= 0.0) {
            return bad("min_slope", self.min_slope);
        }
        Ok(())
    }
}

impl Default for CurlOptions {
    fn default() -> Self {
        Self {
            working_width: Self::DEFAULT_WORKING_WIDTH,
            fine_sigma_px: Self::DEFAULT_FINE_SIGMA_PX,
            coarse_sigma_m: Self::DEFAULT_COARSE_SIGMA_M,
            min_period_m: Self::DEFAULT_MIN_PERIOD_M,
            max_period_m: Self::DEFAULT_MAX_PERIOD_M,
            tile_m: Self::DEFAULT_TILE_M,
            min_facing: Self::DEFAULT_MIN_FACING,
            min_slope: Self::DEFAULT_MIN_SLOPE,
            smooth_m: Self::DEFAULT_SMOOTH_M,
        }
    }
}

/// The curl at a point of the hair.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CurlParams {
    /// Period along the curl axis (0 where no curl was found).
    ///
    /// # Units
    /// Metres.
    pub period_m: f32,
    /// Helix radius (0: straight).
    ///
    /// # Units
    /// Metres.
    pub amplitude_m: f32,
    /// `+1` right-handed, `−1` left-handed (the sign of the evidence; `+1` without any).
    pub handedness: f32,
    /// How much evidence there is, in `[0, 1]`.
    pub confidence: f32,
}

/// One tile's estimate.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CurlSample {
    /// The tile's surface point (world, metres).
    pub position: Vec3,
    /// Its period (metres; 0: no periodic pattern: evidence of no curl).
    pub period_m: f32,
    /// Its amplitude (metres; 0 with no curl).
    pub amplitude_m: f32,
    /// `mean δ / mean |δ|` in `[−1, 1]`: the handedness evidence.
    pub handedness: f32,
    /// Weight: share of the tile covered by usable pixels × their coarse coherence.
    pub weight: f32,
}

/// One view for [`view_curl_samples`].
#[derive(Clone, Copy, Debug)]
pub struct CurlView<'a> {
    /// View name (for errors).
    pub name: &'a str,
    /// The camera (at the G-buffer's size).
    pub camera: &'a Camera,
    /// The G-buffer (faces `< hair_faces` are hair).
    pub gbuffer: &'a GBuffer,
    /// The guidance image (LMM line art, or the classical cue), at the G-buffer's size.
    pub guidance: &'a ImageF32,
    /// Faces below this index are hair.
    pub hair_faces: usize,
}

/// Per-pixel planes at the working resolution.
struct Work {
    w: usize,
    h: usize,
    mask: Vec<bool>,
    /// Fine direction angle (radians, in `(−π/2, π/2]`) and coherence.
    alpha: Vec<f32>,
    coherence: Vec<f32>,
}

/// The tiles' estimates of one view. Errors name the view when the guidance and the G-buffer
/// differ in size; bad options are [`FieldError::InvalidOption`].
pub fn view_curl_samples(
    view: &CurlView<'_>,
    opts: &CurlOptions,
) -> Result<Vec<CurlSample>, FieldError> {
    opts.validate()?;
    let g = view.gbuffer;
    let img = view.guidance;
    if (img.width, img.height) != (g.width, g.height) {
        return Err(FieldError::ViewSize {
            view: view.name.to_string(),
            expected: (g.width, g.height),
            got: (img.width, img.height),
        });
    }
    let factor = ((g.width as f32 / opts.working_width as f32).round() as usize).max(1);
    let (w, h) = (g.width as usize / factor, g.height as usize / factor);
    if w < 8 || h < 8 {
        return Ok(Vec::new());
    }
    let cam = view.camera;
    // Working image (box average) and mask (the block's centre pixel: hair facing the camera).
    let full_w = g.width as usize;
    let mut gray = vec![0.0f32; w * h];
    let mut mask = vec![false; w * h];
    let mut depths = Vec::new();
    for y in 0..h {
        for x in 0..w {
            let mut s = 0.0;
            for dy in 0..factor {
                let row = (y * factor + dy) * full_w + x * factor;
                s += img.data[row..row + factor].iter().sum::<f32>();
            }
            gray[y * w + x] = s / (factor * factor) as f32;
            let c = centre_index(x, y, factor, full_w);
            let f = g.face_id[c];
            if f != NO_FACE && (f as usize) < view.hair_faces {
                let px = centre_px(x, y, factor);
                let (_, ray) = cam.ray(px);
                if ray.dot(g.normal[c]).abs() >= opts.min_facing {
                    mask[y * w + x] = true;
                    depths.push(g.depth[c]);
                }
            }
        }
    }
    if depths.len() < 64 {
        return Ok(Vec::new());
    }
    depths.sort_by(f32::total_cmp);
    // Metres per working pixel at the median depth.
    let pixel_m = depths[depths.len() / 2] * factor as f32 / cam.fx;
    let (alpha, coherence) = fine_directions(&gray, w, h, opts.fine_sigma_px);
    // "On a line": brighter than the image blurred over a few strand widths.
    let mut local = gray.clone();
    gaussian_blur(&mut local, w, h, 3.0 * opts.fine_sigma_px);
    let on_line: Vec<bool> = gray.iter().zip(&local).map(|(g, l)| *g > *l).collect();
    let work = Work {
        w,
        h,
        mask,
        alpha,
        coherence,
    };
    let (axis, axis_coherence) = coarse_axis(&work, opts.coarse_sigma_m / pixel_m);
    // Slope of each usable pixel against its axis.
    let n = w * h;
    let mut slope = vec![0.0f32; n];
    let mut dev = vec![0.0f32; n];
    let mut usable = vec![false; n];
    for i in 0..n {
        if work.mask[i] && on_line[i] && work.coherence[i] >= 0.3 && axis_coherence[i] >= 0.2 {
            let d = wrap_half_pi(work.alpha[i] - axis[i]);
            dev[i] = d;
            slope[i] = d.clamp(-MAX_DEVIATION, MAX_DEVIATION).tan();
            usable[i] = true;
        }
    }
    let tile = (opts.tile_m / pixel_m).round().max(8.0) as usize;
    let periods_px = (opts.min_period_m / pixel_m, opts.max_period_m / pixel_m);
    let stride = (tile / 16).max(1);
    let mut out = Vec::new();
    for ty in 0..h.div_ceil(tile) {
        for tx in 0..w.div_ceil(tile) {
            let mut bases = Vec::new();
            for y in (ty * tile..((ty + 1) * tile).min(h)).step_by(stride) {
                for x in (tx * tile..((tx + 1) * tile).min(w)).step_by(stride) {
                    if usable[y * w + x] {
                        bases.push((x, y));
                    }
                }
            }
            let cells = tile.div_ceil(stride).pow(2);
            if bases.len() * 10 < cells {
                continue;
            }
            let t = TileInput {
                work: &work,
                slope: &slope,
                dev: &dev,
                axis_coherence: &axis_coherence,
                bases: &bases,
                periods_px,
            };
            let est = t.estimate();
            // The tile's centre: the base closest to the centroid.
            let (sx, sy) = bases
                .iter()
                .fold((0.0, 0.0), |a, b| (a.0 + b.0 as f32, a.1 + b.1 as f32));
            let m = Vec2::new(sx, sy) / bases.len() as f32;
            let &(cx, cy) = bases
                .iter()
                .min_by(|a, b| {
                    let da = Vec2::new(a.0 as f32, a.1 as f32).distance_squared(m);
                    let db = Vec2::new(b.0 as f32, b.1 as f32).distance_squared(m);
                    da.total_cmp(&db)
                })
                .expect("bases is not empty");
            let c = centre_index(cx, cy, factor, full_w);
            let px = centre_px(cx, cy, factor);
            let z = g.depth[c];
            let p = cam.unproject(px, z);
            let weight = (bases.len() as f32 / cells as f32).min(1.0) * est.coherence;
            let lateral_m = z * factor as f32 / cam.fx;
            let (period_m, amplitude_m) = match est.period_px {
                Some(pp) if est.k >= opts.min_slope => {
                    // Pixels per metre along the lifted axis at this point (foreshortening).
                    let a = axis[cy * w + cx];
                    let d2 = [a.cos(), a.sin()];
                    let along = crate::lift_direction(cam, p, g.normal[c], d2, 0.05)
                        .and_then(|t3| {
                            let (q0, _) = cam.project(p)?;
                            let (q1, _) = cam.project(p + t3 * 1e-3)?;
                            Some(q0.distance(q1) * 1e3 / factor as f32)
                        })
                        .filter(|v| v.is_finite() && *v > 0.0)
                        .unwrap_or(1.0 / lateral_m);
                    (pp / along, est.k * pp / std::f32::consts::TAU * lateral_m)
                }
                _ => (0.0, 0.0),
            };
            out.push(CurlSample {
                position: p,
                period_m,
                amplitude_m,
                handedness: est.handedness,
                weight,
            });
        }
    }
    Ok(out)
}

fn centre_index(x: usize, y: usize, factor: usize, full_w: usize) -> usize {
    (y * factor + factor / 2) * full_w + x * factor + factor / 2
}

fn centre_px(x: usize, y: usize, factor: usize) -> Vec2 {
    Camera::pixel_center(
        (x * factor + factor / 2) as u32,
        (y * factor + factor / 2) as u32,
    )
}

/// `a` wrapped into `(−π/2, π/2]`.
fn wrap_half_pi(a: f32) -> f32 {
    use std::f32::consts::PI;
    let mut d = a.rem_euclid(PI);
    if d > PI / 2.0 {
        d -= PI;
    }
    d
}

/// Fine line direction (angle of the eigenvector of the smaller eigenvalue, image coordinates,
/// y down) and coherence of the structure tensor at σ.
fn fine_directions(gray: &[f32], w: usize, h: usize, sigma: f32) -> (Vec<f32>, Vec<f32>) {
    let n = w * h;
    let mut jxx = vec![0.0f32; n];
    let mut jxy = vec![0.0f32; n];
    let mut jyy = vec![0.0f32; n];
    for y in 0..h {
        for x in 0..w {
            let at = |xx: usize, yy: usize| gray[yy * w + xx];
            let gx = 0.5 * (at((x + 1).min(w - 1), y) - at(x.saturating_sub(1), y));
            let gy = 0.5 * (at(x, (y + 1).min(h - 1)) - at(x, y.saturating_sub(1)));
            let i = y * w + x;
            jxx[i] = gx * gx;
            jxy[i] = gx * gy;
            jyy[i] = gy * gy;
        }
    }
    for plane in [&mut jxx, &mut jxy, &mut jyy] {
        gaussian_blur(plane, w, h, sigma);
    }
    let mut alpha = vec![0.0f32; n];
    let mut coh = vec![0.0f32; n];
    for i in 0..n {
        let (a, b, c) = (jxx[i], jxy[i], jyy[i]);
        let tr = a + c;
        if tr <= 1e-12 {
            continue;
        }
        let (u, v) = (c - a, -2.0 * b);
        coh[i] = ((u * u + v * v).sqrt() / tr).clamp(0.0, 1.0);
        alpha[i] = wrap_half_pi(0.5 * v.atan2(u));
    }
    (alpha, coh)
}

/// The axis: the fine directions' doubled angles, weighted by coherence inside the mask,
/// Gaussian-averaged with σ (pixels); its angle and coherence (length of the mean).
fn coarse_axis(work: &Work, sigma: f32) -> (Vec<f32>, Vec<f32>) {
    let n = work.w * work.h;
    let mut cx = vec![0.0f32; n];
    let mut cy = vec![0.0f32; n];
    let mut wt = vec![0.0f32; n];
    for i in 0..n {
        if work.mask[i] {
            let c = work.coherence[i];
            cx[i] = c * (2.0 * work.alpha[i]).cos();
            cy[i] = c * (2.0 * work.alpha[i]).sin();
            wt[i] = c;
        }
    }
    for plane in [&mut cx, &mut cy, &mut wt] {
        gaussian_blur(plane, work.w, work.h, sigma);
    }
    let mut axis = vec![0.0f32; n];
    let mut coh = vec![0.0f32; n];
    for i in 0..n {
        if wt[i] > 1e-6 {
            let (u, v) = (cx[i] / wt[i], cy[i] / wt[i]);
            axis[i] = wrap_half_pi(0.5 * v.atan2(u));
            coh[i] = (u * u + v * v).sqrt().min(1.0);
        }
    }
    (axis, coh)
}

/// `0` below `e0`, `1` above `e1`, the cubic smoothstep between.
fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// In-place Gaussian blur: below σ = 3 px the exact kernel (`orient2d`'s), above it three box
/// passes per axis (clamped edges), O(1) per pixel whatever σ, which the coarse axis needs (σ of
/// tens of pixels).
fn gaussian_blur(data: &mut [f32], w: usize, h: usize, sigma: f32) {
    if sigma <= 0.3 {
        return;
    }
    if sigma < 3.0 {
        // Small σ: the exact kernel (three boxes of half-width 1 are already σ ≈ 1.4).
        let out = crate::orient2d::blur1(data, w, h, sigma);
        data.copy_from_slice(&out);
        return;
    }
    // Box half-width r with 3 passes of variance (2r+1)²−1)/12 each ≈ σ².
    let r = ((((12.0 * sigma * sigma / 3.0) + 1.0).sqrt() - 1.0) / 2.0)
        .round()
        .max(1.0) as usize;
    let mut line = Vec::new();
    for _ in 0..3 {
        for y in 0..h {
            box_line(&mut data[y * w..(y + 1) * w], r, &mut line);
        }
        let mut col = vec![0.0f32; h];
        for x in 0..w {
            for y in 0..h {
                col[y] = data[y * w + x];
            }
            box_line(&mut col, r, &mut line);
            for y in 0..h {
                data[y * w + x] = col[y];
            }
        }
    }
}

/// Running-sum box filter of half-width r on one line (edges clamped).
fn box_line(v: &mut [f32], r: usize, scratch: &mut Vec<f32>) {
    let n = v.len();
    scratch.clear();
    scratch.extend_from_slice(v);
    let at = |i: isize| scratch[i.clamp(0, n as isize - 1) as usize];
    let ri = r as isize;
    let mut s: f32 = (-ri..=ri).map(at).sum();
    let norm = 1.0 / (2 * r + 1) as f32;
    for (i, out) in v.iter_mut().enumerate() {
        *out = s * norm;
        let i = i as isize;
        s += at(i + ri + 1) - at(i - ri);
    }
}

struct TileInput<'a> {
    work: &'a Work,
    slope: &'a [f32],
    dev: &'a [f32],
    axis_coherence: &'a [f32],
    bases: &'a [(usize, usize)],
    /// Periods looked for, in working pixels.
    periods_px: (f32, f32),
}

struct TileEstimate {
    period_px: Option<f32>,
    k: f32,
    handedness: f32,
    coherence: f32,
}

/// Largest deviation the statistics use (75°): a line across the axis says nothing more.
const MAX_DEVIATION: f32 = 1.3;

/// Percentiles of the measurements matched to a sinusoid's: [`SLOPE_PERCENTILE`] of `|tan δ|`
/// and [`CURVATURE_PERCENTILE`] of `|κ|`. High percentiles, because the crests of a turn (the
/// largest slope, the largest curvature) are in its near half, which a view shows, while a mean
/// would depend on how much of the far half is hidden.
const SLOPE_PERCENTILE: f32 = 0.8;
/// See [`SLOPE_PERCENTILE`].
const CURVATURE_PERCENTILE: f32 = 0.9;

/// Over one period of the sinusoid `x = (k/ω) cos ωy` (`tan δ = k sin t`,
/// `κ/ω = k |cos t| / (1 + k² sin² t)^{3/2}`), arc-length weighted, `δ` clamped like the
/// measurements: the [`SLOPE_PERCENTILE`] of `|tan δ|` and the [`CURVATURE_PERCENTILE`] of
/// `κ/ω`.
fn sinusoid_percentiles(k: f32) -> (f32, f32) {
    const N: usize = 512;
    let mut m = Vec::with_capacity(N);
    let mut c = Vec::with_capacity(N);
    for j in 0..N {
        let t = (j as f64 + 0.5) / N as f64 * std::f64::consts::TAU;
        let s = f64::from(k) * t.sin();
        let ds = (1.0 + s * s).sqrt();
        let d = s
            .atan()
            .clamp(-f64::from(MAX_DEVIATION), f64::from(MAX_DEVIATION));
        m.push((d.tan().abs() as f32, ds as f32));
        c.push((
            (f64::from(k) * t.cos().abs() / (1.0 + s * s).powf(1.5)) as f32,
            ds as f32,
        ));
    }
    (
        weighted_percentile(&mut m, SLOPE_PERCENTILE),
        weighted_percentile(&mut c, CURVATURE_PERCENTILE),
    )
}

/// The `q` percentile of `(value, weight)` pairs (sorted in place).
fn weighted_percentile(v: &mut [(f32, f32)], q: f32) -> f32 {
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    let total: f32 = v.iter().map(|p| p.1).sum();
    let mut acc = 0.0;
    for &(x, w) in v.iter() {
        acc += w;
        if acc >= q * total {
            return x;
        }
    }
    v.last().map_or(0.0, |p| p.0)
}

/// [`sinusoid_percentiles`] on a grid of `k` (step 0.05 up to 12), computed once.
fn percentile_table() -> &'static [(f32, f32)] {
    static TABLE: std::sync::OnceLock<Vec<(f32, f32)>> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        (0..=240)
            .map(|i| sinusoid_percentiles(i as f32 * 0.05))
            .collect()
    })
}

impl TileInput<'_> {
    /// Percentiles of the tile's slope `|tan δ|` and line curvature `|κ|` matched to a
    /// sinusoid's ([`sinusoid_percentiles`]): the slope gives `k = Aω`, then the curvature `ω`.
    fn estimate(&self) -> TileEstimate {
        let w = self.work.w;
        let h = self.work.h;
        let n = self.bases.len() as f64;
        let (mut d1, mut da, mut coh) = (0.0f64, 0.0f64, 0.0f64);
        let mut slopes = Vec::with_capacity(self.bases.len());
        let mut curvatures = Vec::with_capacity(self.bases.len());
        let doubled = |x: f32, y: f32| -> Option<Vec2> {
            let (xi, yi) = (x.round(), y.round());
            if xi < 0.0 || yi < 0.0 || xi >= w as f32 || yi >= h as f32 {
                return None;
            }
            let j = yi as usize * w + xi as usize;
            let a = 2.0 * self.work.alpha[j];
            Some(Vec2::new(a.cos(), a.sin()))
        };
        for &(x, y) in self.bases {
            let i = y * w + x;
            slopes.push((self.slope[i].abs(), 1.0));
            d1 += f64::from(self.dev[i]);
            da += f64::from(self.dev[i].abs());
            coh += f64::from(self.axis_coherence[i]);
            // Curvature: the rate of turn of the line direction along itself (one pixel each way).
            let a = self.work.alpha[i];
            let (ux, uy) = (a.cos(), a.sin());
            let (xf, yf) = (x as f32, y as f32);
            if let (Some(p), Some(m)) = (doubled(xf + ux, yf + uy), doubled(xf - ux, yf - uy)) {
                let v = Vec2::new((2.0 * a).cos(), (2.0 * a).sin());
                let dv = (p - m) * 0.5;
                curvatures.push(((0.5 * v.perp_dot(dv)).abs(), 1.0));
            }
        }
        let handedness = if da > 0.0 { -(d1 / da) as f32 } else { 0.0 };
        let coherence = (coh / n) as f32;
        let m = weighted_percentile(&mut slopes, SLOPE_PERCENTILE);
        let table = percentile_table();
        // k: the first grid step whose slope percentile reaches the measured one (monotone).
        let j = table.partition_point(|t| t.0 < m).min(table.len() - 1);
        let k = if j == 0 {
            0.0
        } else {
            let (a, b) = (table[j - 1].0, table[j].0);
            let f = if b > a {
                ((m - a) / (b - a)).clamp(0.0, 1.0)
            } else {
                0.0
            };
            (j as f32 - 1.0 + f) * 0.05
        };
        if curvatures.is_empty() || k <= 0.0 {
            return TileEstimate {
                period_px: None,
                k,
                handedness,
                coherence,
            };
        }
        let c = weighted_percentile(&mut curvatures, CURVATURE_PERCENTILE);
        let ck = {
            let x = k / 0.05;
            let i = (x.floor() as usize).min(table.len() - 2);
            let f = x - i as f32;
            table[i].1 + (table[i + 1].1 - table[i].1) * f
        };
        let omega = c / ck.max(1e-6);
        let period = std::f32::consts::TAU / omega.max(1e-9);
        let (pmin, pmax) = self.periods_px;
        let period_px = (period.is_finite() && period >= pmin && period <= pmax).then_some(period);
        TileEstimate {
            period_px,
            k,
            handedness,
            coherence,
        }
    }
}

/// The curl over the hair: the tiles' estimates smoothed in a voxel grid (module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct CurlField {
    origin: Vec3,
    voxel: f32,
    dims: [usize; 3],
    /// Per cell: Σw (all tiles), Σw·A (curled tiles), Σw (curled tiles), Σw·ln P, Σw·h.
    cells: Vec<[f32; 5]>,
    /// The prior weight of "no curl".
    prior: f32,
    /// The whole hair's gate in `[0, 1]` (see [`CurlField::curled_tile_share`]).
    gate: f32,
    /// Weighted share of the tiles that found a curl, over all samples.
    share: f32,
}

/// The whole hair curls only when at least this share of its tiles' weight found a curl
/// (smoothstep from the first value to the second): crossings, partings, the crown and wave
/// crests give straight hair scattered false curls, which the gate keeps off
/// (docs/decisions/009-curl-layer.md).
const GATE: [f32; 2] = [0.4, 0.6];

impl CurlField {
    /// Whether any point can get a radius (the whole-hair gate is open).
    pub fn curls_anywhere(&self) -> bool {
        self.gate > 0.0
    }

    /// Weighted share of the tiles that found a curl: the whole hair is curled only where this
    /// reaches 40–60 % ([`CurlField::at`] fades the radius in over that range).
    pub fn curled_tile_share(&self) -> f32 {
        self.share
    }

    /// Smooths `samples` over the box `[lo, hi]` (padded by 3σ) with σ = `opts.smooth_m`.
    pub fn from_samples(
        samples: &[CurlSample],
        lo: Vec3,
        hi: Vec3,
        opts: &CurlOptions,
    ) -> Result<CurlField, FieldError> {
        opts.validate()?;
        let sigma = opts.smooth_m;
        let voxel = sigma / 2.0;
        let pad = Vec3::splat(3.0 * sigma);
        let (lo, hi) = (lo - pad, hi + pad);
        let ext = ((hi - lo) / voxel).ceil();
        if !(ext.is_finite() && ext.min_element() >= 0.0) || ext.max_element() > 4096.0 {
            return Err(FieldError::option(
                "curl.estimate.smooth_m",
                sigma,
                format!(
                    "a value whose voxels (σ/2) fill the hair's box {lo} .. {hi} with at most \
                     4096 per side"
                ),
            ));
        }
        let dims = [ext.x as usize + 1, ext.y as usize + 1, ext.z as usize + 1];
        let mut cells = vec![[0.0f32; 5]; dims[0] * dims[1] * dims[2]];
        let reach = (3.0 * sigma / voxel).ceil() as isize;
        let inv = 1.0 / (2.0 * sigma * sigma);
        for s in samples {
            if !(s.position.is_finite() && s.weight > 0.0) {
                continue;
            }
            let c = ((s.position - lo) / voxel).round();
            let (ci, cj, ck) = (c.x as isize, c.y as isize, c.z as isize);
            for k in (ck - reach).max(0)..=(ck + reach).min(dims[2] as isize - 1) {
                for j in (cj - reach).max(0)..=(cj + reach).min(dims[1] as isize - 1) {
                    for i in (ci - reach).max(0)..=(ci + reach).min(dims[0] as isize - 1) {
                        let q = lo + Vec3::new(i as f32, j as f32, k as f32) * voxel;
                        let g = s.weight * (-(q.distance_squared(s.position)) * inv).exp();
                        let cell =
                            &mut cells[(k as usize * dims[1] + j as usize) * dims[0] + i as usize];
                        cell[0] += g;
                        if s.period_m > 0.0 {
                            cell[1] += g * s.amplitude_m;
                            cell[2] += g;
                            cell[3] += g * s.period_m.ln();
                            cell[4] += g * s.handedness;
                        }
                    }
                }
            }
        }
        let (curled, all) = samples
            .iter()
            .filter(|s| s.position.is_finite() && s.weight > 0.0)
            .fold((0.0f64, 0.0f64), |(c, a), s| {
                let w = f64::from(s.weight);
                (c + if s.period_m > 0.0 { w } else { 0.0 }, a + w)
            });
        let share = if all > 0.0 {
            (curled / all) as f32
        } else {
            0.0
        };
        Ok(CurlField {
            origin: lo,
            voxel,
            dims,
            cells,
            prior: 0.05,
            gate: smoothstep(GATE[0], GATE[1], share),
            share,
        })
    }

    /// The curl at `p` (trilinear in the grid; amplitude 0 outside it).
    pub fn at(&self, p: Vec3) -> CurlParams {
        let g = (p - self.origin) / self.voxel;
        let none = CurlParams {
            handedness: 1.0,
            ..CurlParams::default()
        };
        if !g.is_finite() || g.min_element() < 0.0 {
            return none;
        }
        let (i, j, k) = (g.x as usize, g.y as usize, g.z as usize);
        if i + 1 >= self.dims[0] || j + 1 >= self.dims[1] || k + 1 >= self.dims[2] {
            return none;
        }
        let f = g - Vec3::new(i as f32, j as f32, k as f32);
        let mut acc = [0.0f32; 5];
        for dk in 0..2 {
            for dj in 0..2 {
                for di in 0..2 {
                    let wx = if di == 0 { 1.0 - f.x } else { f.x };
                    let wy = if dj == 0 { 1.0 - f.y } else { f.y };
                    let wz = if dk == 0 { 1.0 - f.z } else { f.z };
                    let c = &self.cells[((k + dk) * self.dims[1] + j + dj) * self.dims[0] + i + di];
                    for (a, v) in acc.iter_mut().zip(c) {
                        *a += wx * wy * wz * v;
                    }
                }
            }
        }
        if acc[2] <= 1e-9 {
            return CurlParams {
                confidence: acc[0] / (acc[0] + self.prior),
                ..none
            };
        }
        // Curls where most of the evidence says curl: the curled tiles' radius, faded out as
        // their share of the weight falls from 70 % to 50 % and where evidence is thin.
        let share = acc[2] / acc[0].max(1e-9);
        let confidence = acc[0] / (acc[0] + self.prior);
        CurlParams {
            period_m: (acc[3] / acc[2]).exp(),
            amplitude_m: acc[1] / acc[2] * smoothstep(0.5, 0.7, share) * confidence * self.gate,
            handedness: if acc[4] < 0.0 { -1.0 } else { 1.0 },
            confidence,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_half_pi_range() {
        for a in [-7.0f32, -3.0, -1.6, -0.2, 0.0, 1.0, 1.6, 3.2, 9.0] {
            let w = wrap_half_pi(a);
            assert!(
                w > -std::f32::consts::FRAC_PI_2 - 1e-6 && w <= std::f32::consts::FRAC_PI_2 + 1e-6
            );
            let d = (a - w) / std::f32::consts::PI;
            assert!((d - d.round()).abs() < 1e-4, "{a} -> {w}");
        }
    }

    #[test]
    fn box_blur_keeps_constants_and_mass() {
        let (w, h) = (40, 30);
        let mut c = vec![2.5f32; w * h];
        gaussian_blur(&mut c, w, h, 4.0);
        assert!(c.iter().all(|v| (v - 2.5).abs() < 1e-4));
        let mut d = vec![0.0f32; w * h];
        d[15 * w + 20] = 1.0;
        gaussian_blur(&mut d, w, h, 3.0);
        let s: f32 = d.iter().sum();
        assert!((s - 1.0).abs() < 1e-3, "mass {s}");
        // Spread ≈ σ: the second moment along x.
        let var: f32 = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .map(|(x, y)| d[y * w + x] * (x as f32 - 20.0).powi(2))
            .sum();
        assert!((var.sqrt() - 3.0).abs() < 0.5, "σ {}", var.sqrt());
    }

    #[test]
    fn sinusoid_percentiles_grow_with_k() {
        let t = percentile_table();
        assert_eq!(t[0], (0.0, 0.0));
        for w in t.windows(2).skip(1) {
            assert!(w[1].0 >= w[0].0, "slope percentile is monotone in k: {w:?}");
        }
        // Small k: |tan δ| ≈ k |sin t|, whose 80th percentile is sin(0.4 π) ≈ 0.951 k.
        let (m, _) = sinusoid_percentiles(0.1);
        assert!((m / 0.1 - 0.951).abs() < 0.01, "{m}");
    }

    #[test]
    fn bad_options_and_sizes_are_errors_naming_them() {
        let o = CurlOptions {
            max_period_m: 0.001,
            ..CurlOptions::default()
        };
        assert!(
            o.validate()
                .unwrap_err()
                .to_string()
                .contains("max_period_m")
        );
        let cam = Camera::look_at(Vec3::Z, Vec3::ZERO, Vec3::Y, 32, 32, 1.0).unwrap();
        let n = 32 * 32;
        let g = GBuffer {
            width: 32,
            height: 32,
            depth: vec![1.0; n],
            face_id: vec![0; n],
            bary: vec![[0.0; 2]; n],
            normal: vec![Vec3::Z; n],
        };
        let img = ImageF32::zeros(16, 16);
        let v = CurlView {
            name: "left",
            camera: &cam,
            gbuffer: &g,
            guidance: &img,
            hair_faces: 1,
        };
        let e = view_curl_samples(&v, &CurlOptions::default()).unwrap_err();
        assert!(e.to_string().contains("left"), "{e}");
    }

    #[test]
    fn empty_field_has_no_curl() {
        let f = CurlField::from_samples(&[], Vec3::ZERO, Vec3::ONE * 0.1, &CurlOptions::default())
            .unwrap();
        let c = f.at(Vec3::splat(0.05));
        assert_eq!(c.amplitude_m, 0.0);
        assert_eq!(f.at(Vec3::splat(5.0)).amplitude_m, 0.0);
    }
}
