//! The six standard views of a case and the "perfect LMM" guidance images, plus degraded
//! variants.
//!
//! Per view: `render` (untextured grey render of `full.glb`), `gray` (a seeded subset of the GT
//! strands as 1-px anti-aliased bright ridges on black with dark gaps, the top layer only, hair
//! region only: [`gray_image`]), `parting` (render + 1-px #FF0000 line on the
//! visible GT parting), `constrained` (render + solid #0000FF where the visible hair surface is
//! nearest to constrained GT points). Degraded kinds (written by [`write_views`] under
//! `degraded/<kind>/`): `blur_noise` (Gaussian blur σ = 1.5 px + uniform noise ±20 on `gray`),
//! `wrong_orientation` (square patches covering ~15% of the hair area rotated by 90° in
//! `gray`), `missing_view` (the `back` view left out), `parting_offset` (the red line drawn
//! 3 px to the right), `mask_spill` (the blue mask dilated until it grows by ≥ 5% of the hair
//! area).

use std::path::Path;

use glam::Vec3;
use hair_render::strands::{StrandShading, StrandWidth};
use hair_render::{
    Camera, GBuffer, NO_FACE, RasterOptions, ShadeOptions, StrandOptions, Strands, View,
    ViewOptions, rasterize, rasterize_strands, shade_grey, standard_views_for_points,
};
use image::{Rgb, RgbImage};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;

use crate::envelope::Envelope;
use crate::{Bust, Region, SynthCase, SynthError, SynthOptions};

/// Depth tolerance of the parting visibility test (the parting lies under the envelope).
///
/// # Units
/// Metres.
pub const PARTING_DEPTH_TOLERANCE: f32 = 0.02;
/// Pixel offset of the `parting_offset` degradation.
///
/// # Units
/// Pixels.
pub const PARTING_OFFSET_PX: i64 = 3;

/// The images of one view.
#[derive(Clone, Debug)]
pub struct ViewImages {
    /// The view (name and camera).
    pub view: View,
    /// Grey render of `full`.
    pub render: RgbImage,
    /// GT strand ridges on black.
    pub gray: RgbImage,
    /// Render + red parting line.
    pub parting: RgbImage,
    /// Render + blue constrained mask.
    pub constrained: RgbImage,
    /// Hair mask of the full mesh (row-major).
    pub hair_mask: Vec<bool>,
    /// Constrained mask (row-major).
    pub constrained_mask: Vec<bool>,
    /// Visible parting pixels `(x, y)`.
    pub parting_pixels: Vec<(i64, i64)>,
}

fn rerr(e: impl std::fmt::Display) -> SynthError {
    SynthError::Render(e.to_string())
}

/// Renders the six standard views of `case` (framed on the hair vertices of `env.mesh`).
pub fn render_views(
    case: &SynthCase,
    env: &Envelope,
    bust: &Bust,
    options: &SynthOptions,
) -> Result<Vec<ViewImages>, SynthError> {
    let mesh = &env.mesh;
    let mut frame: Vec<Vec3> = mesh
        .positions()
        .iter()
        .zip(&env.hair_vertex)
        .filter(|(p, h)| **h && p.y > bust.chin.y - 0.12)
        .map(|(p, _)| *p)
        .collect();
    frame.push(bust.chin);
    let views =
        standard_views_for_points(&frame, &ViewOptions::default().with_size(options.view_size))
            .map_err(rerr)?;
    let strands = (case.groom.points(), case.groom.offsets());
    views
        .into_iter()
        .map(|view| {
            let cam = view.camera;
            let g = rasterize(mesh, &cam, &RasterOptions::default()).map_err(rerr)?;
            let render = shade_grey(mesh, &cam, &g, &ShadeOptions::default()).map_err(rerr)?;
            let hair_mask = hair_mask(&g, mesh, &env.hair_vertex);
            let gray = gray_image(&strands, &cam, &g, &hair_mask, case.seed)?;
            let parting_pixels = match &case.parting {
                Some(curve) => parting_pixels(curve, &cam, &g),
                None => Vec::new(),
            };
            let mut parting = render.clone();
            draw_pixels(&mut parting, &parting_pixels, 0);
            let constrained_mask: Vec<bool> = (0..g.depth.len())
                .map(|i| {
                    hair_mask[i]
                        && g.surface_point(mesh, i)
                            .and_then(|p| env.nearest_point_at(p))
                            .is_some_and(|pi| case.regions[pi] == Region::Constrained)
                })
                .collect();
            let mut constrained = render.clone();
            paint_mask(&mut constrained, &constrained_mask);
            Ok(ViewImages {
                view,
                render,
                gray,
                parting,
                constrained,
                hair_mask,
                constrained_mask,
                parting_pixels,
            })
        })
        .collect()
}

/// `gray` considers the strands within this depth below the visible envelope surface: the
/// envelope lies 2.5–5 mm (its dilation) above the outer strands, and this bridges that offset
/// everywhere. Which of those strands show is decided by [`GRAY_TOP_TOLERANCE`].
///
/// # Units
/// Metres.
pub const GRAY_DEPTH_TOLERANCE: f32 = 0.012;
/// Target fraction of the hair pixels lit (coverage > 0.5) in `gray`: the drawn strand subset
/// is chosen per view so that the ridges keep dark gaps between them.
pub const GRAY_COVERAGE: f32 = 0.35;
/// The top layer of `gray`: a drawn strand shows at a pixel only when it lies at most this
/// much deeper than the front-most strand of *all* GT strands near that pixel (see
/// [`gray_image`]). A photo shows the outermost strands; deeper ones are hidden even in the
/// gaps between the strands an LMM's line drawing picks.
///
/// 2 mm (camera depth, with [`GRAY_TOP_WINDOW`] = 1 px): the outer layer of a head of hair
/// (~30 strand diameters of ~70 µm), under the depths at which layers cross in the styles (a
/// curl's 6 mm amplitude puts the front and back of a helix 12 mm apart; the bun's coil tube is
/// ≤ 11 mm). Measurements: docs/decisions/012-synth-gray-top-layer.md.
///
/// # Units
/// Metres.
pub const GRAY_TOP_TOLERANCE: f32 = 0.002;
/// Where the top layer is too sparse to light [`GRAY_COVERAGE`] + 0.05 of a view's hair pixels
/// even with every strand drawn (sparse GT: 1600 strands at 256², where a 2 mm layer lights
/// ~31 %), [`gray_image_top`] widens it to the next of these multiples of the tolerance, per
/// view: a photo's top layer covers the hair; a GT with fewer, thinner-drawn strands needs a
/// deeper layer to do so. The medium (6000 strands) and full (20 000) cases stay at 1×.
pub const GRAY_TOP_LADDER: [f32; 4] = [1.0, 1.5, 2.0, 3.0];
/// Radius of the window over which [`gray_image`] takes the front-most strand depth, so that
/// the gaps between drawn strands are held at the depth of the strands around them and not
/// filled by deeper ones (a `(2r + 1)²` square).
///
/// # Units
/// Pixels.
pub const GRAY_TOP_WINDOW: usize = 1;

/// The "perfect LMM" guidance of one view: a seeded subset of the GT strands drawn as 1-px
/// anti-aliased white lines (intensity = coverage) on black, the top layer only, masked to the
/// hair region. [`gray_image_top`] with [`GRAY_TOP_TOLERANCE`] and [`GRAY_TOP_WINDOW`].
///
/// # Errors
/// [`SynthError::Render`] when the camera or the buffers do not fit (`g` and `hair_mask` are the
/// camera's size).
pub fn gray_image(
    strands: &(&[Vec3], &[usize]),
    cam: &Camera,
    g: &GBuffer,
    hair_mask: &[bool],
    seed: u64,
) -> Result<RgbImage, SynthError> {
    gray_image_top(
        strands,
        cam,
        g,
        hair_mask,
        seed,
        GRAY_TOP_TOLERANCE,
        GRAY_TOP_WINDOW,
    )
}

/// [`gray_image`] with an explicit top-layer tolerance `top` (metres) and window radius
/// `window` (pixels).
///
/// 1. All GT strands are rasterised (1 px, flat) with the occluder `g.depth + GRAY_DEPTH_TOLERANCE`
///    ([`GRAY_DEPTH_TOLERANCE`]); per pixel their front-most camera depth below the envelope,
///    `r = z_strand − z_envelope`, is taken as the minimum over the `(2·window + 1)²` square.
///    Relative to the envelope, so that the surface's own slope across the window does not
///    count as depth; along the ray (camera depth), as occlusion in hair goes: at grazing
///    incidence the visible layer is thinner along the normal (`top·|l·n|`;
///    docs/decisions/012-synth-gray-top-layer.md).
/// 2. The layer `top` is widened along [`GRAY_TOP_LADDER`] (`top·f`) while the view's every
///    strand within it lights less than [`GRAY_COVERAGE`] + 0.05 of the hair.
/// 3. The subset is drawn with the occluder `z_envelope + min(r + top·f, GRAY_DEPTH_TOLERANCE)`
///    (pixels without any strand in their window keep `GRAY_DEPTH_TOLERANCE`). `top = ∞` gives
///    the gray before the top-layer test (every strand within [`GRAY_DEPTH_TOLERANCE`] of the
///    envelope).
///
/// Limit: where a strand's camera depth changes by more than `top` per pixel (incidence past
/// ~63° at 1 mm pixels), the rasteriser's round segment caps give a pixel the nearer depth of
/// the neighbouring segment's end, and the top layer thins out there.
///
/// The subset is the first `m` strands of a seeded permutation; `m` starts at all strands and is
/// lowered (at most 5 times) under the coverage model `lit = 1 − exp(−λ·m)` until the lit
/// fraction of the hair is ≤ [`GRAY_COVERAGE`] + 0.05. Deterministic in `seed`.
///
/// # Units
/// `top`: metres; `window`: pixels.
///
/// # Errors
/// As [`gray_image`]; also when `top` is NaN or negative.
pub fn gray_image_top(
    strands: &(&[Vec3], &[usize]),
    cam: &Camera,
    g: &GBuffer,
    hair_mask: &[bool],
    seed: u64,
    top: f32,
    window: usize,
) -> Result<RgbImage, SynthError> {
    if top.is_nan() || top < 0.0 {
        return Err(SynthError::Render(format!(
            "gray top-layer tolerance must be ≥ 0 metres (∞ for no top-layer test), got {top}"
        )));
    }
    let (points, offsets) = *strands;
    let n = offsets.len().saturating_sub(1);
    let (w, h) = (cam.width as usize, cam.height as usize);
    if g.depth.len() != w * h || hair_mask.len() != w * h {
        return Err(SynthError::Render(format!(
            "gray: G-buffer ({}) and hair mask ({}) must have {w}×{h} = {} pixels",
            g.depth.len(),
            hair_mask.len(),
            w * h
        )));
    }
    let mut order: Vec<usize> = (0..n).collect();
    let mut rng = Pcg64Mcg::seed_from_u64(seed ^ 0x6a7_5eed);
    for i in (1..n).rev() {
        order.swap(i, rng.random_range(0..=i));
    }
    let envelope: Vec<f32> = g.depth.iter().map(|d| d + GRAY_DEPTH_TOLERANCE).collect();
    // Fraction of the hair pixels a strand image lights.
    let hair_n = hair_mask.iter().filter(|&&m| m).count().max(1);
    let lit_fraction = |alpha: &[f32]| {
        let lit = alpha
            .iter()
            .zip(hair_mask)
            .filter(|(a, h)| **h && **a > 0.5)
            .count();
        lit as f32 / hair_n as f32
    };
    let opts = StrandOptions::default()
        .with_shading(StrandShading::Flat)
        .with_color([1.0, 1.0, 1.0])
        .with_width(StrandWidth::Pixels(1.0))
        .with_depth_bias(0.0);
    let occluder = if top.is_finite() {
        let all = Strands::new(points, offsets).map_err(rerr)?;
        let front = rasterize_strands(&all, cam, Some(&envelope), &opts).map_err(rerr)?;
        let rel: Vec<f32> = front
            .depth
            .iter()
            .zip(&g.depth)
            .map(|(s, e)| {
                if s.is_finite() && e.is_finite() {
                    s - e
                } else {
                    f32::INFINITY
                }
            })
            .collect();
        let rel = min_filter(&rel, w, h, window);
        let mut chosen = Vec::new();
        for (k, f) in GRAY_TOP_LADDER.iter().enumerate() {
            let t = top * f;
            chosen = g
                .depth
                .iter()
                .zip(&rel)
                .map(|(e, r)| e + (r + t).min(GRAY_DEPTH_TOLERANCE))
                .collect();
            if k + 1 == GRAY_TOP_LADDER.len() {
                break;
            }
            // Can the layer reach the coverage target at all (every strand drawn)?
            let si = rasterize_strands(&all, cam, Some(&chosen), &opts).map_err(rerr)?;
            if lit_fraction(&si.alpha) >= GRAY_COVERAGE + 0.05 {
                break;
            }
        }
        chosen
    } else {
        envelope
    };
    let mut m = n;
    let mut last = None;
    for _ in 0..6 {
        let mut pts = Vec::new();
        let mut offs = vec![0usize];
        for &i in &order[..m] {
            pts.extend_from_slice(&points[offsets[i]..offsets[i + 1]]);
            offs.push(pts.len());
        }
        let sub = Strands::new(&pts, &offs).map_err(rerr)?;
        let si = rasterize_strands(&sub, cam, Some(&occluder), &opts).map_err(rerr)?;
        let lit = lit_fraction(&si.alpha);
        last = Some(si);
        if lit <= GRAY_COVERAGE + 0.05 || m <= 1 {
            break;
        }
        let factor = if lit >= 0.995 {
            0.125
        } else {
            ((1.0 - GRAY_COVERAGE).ln() / (1.0 - lit).ln()).clamp(0.05, 0.95)
        };
        m = ((m as f32 * factor) as usize).max(1);
    }
    let mut gray = RgbImage::new(cam.width, cam.height);
    if let Some(si) = last {
        for (i, px) in gray.pixels_mut().enumerate() {
            if hair_mask[i] {
                let v = (si.alpha[i].clamp(0.0, 1.0) * 255.0).round() as u8;
                *px = Rgb([v, v, v]);
            }
        }
    }
    Ok(gray)
}

/// Minimum of `v` (row-major `w × h`) over the `(2r + 1)²` square around each pixel (clipped at
/// the borders); separable.
fn min_filter(v: &[f32], w: usize, h: usize, r: usize) -> Vec<f32> {
    if r == 0 {
        return v.to_vec();
    }
    let mut tmp = vec![f32::INFINITY; v.len()];
    for y in 0..h {
        let row = &v[y * w..(y + 1) * w];
        for x in 0..w {
            let (a, b) = (x.saturating_sub(r), (x + r).min(w - 1));
            tmp[y * w + x] = row[a..=b].iter().copied().fold(f32::INFINITY, f32::min);
        }
    }
    let mut out = vec![f32::INFINITY; v.len()];
    for x in 0..w {
        for y in 0..h {
            let (a, b) = (y.saturating_sub(r), (y + r).min(h - 1));
            out[y * w + x] = (a..=b)
                .map(|k| tmp[k * w + x])
                .fold(f32::INFINITY, f32::min);
        }
    }
    out
}

fn hair_mask(g: &GBuffer, mesh: &hair_mesh::TriMesh, hair_vertex: &[bool]) -> Vec<bool> {
    g.face_id
        .iter()
        .map(|&f| {
            f != NO_FACE && {
                let t = mesh.triangles()[f as usize];
                t.iter().filter(|&&v| hair_vertex[v as usize]).count() >= 2
            }
        })
        .collect()
}

fn parting_pixels(curve: &[Vec3], cam: &Camera, g: &GBuffer) -> Vec<(i64, i64)> {
    let mut out: Vec<(i64, i64)> = Vec::new();
    let (w, h) = (g.width as i64, g.height as i64);
    for s in curve.windows(2) {
        let (a, b) = (s[0], s[1]);
        let (Some((pa, _)), Some((pb, _))) = (cam.project(a), cam.project(b)) else {
            continue;
        };
        let n = ((pb - pa).length().ceil() as usize * 2).max(1);
        for k in 0..=n {
            let t = k as f32 / n as f32;
            let p = a + (b - a) * t;
            let Some((px, z)) = cam.project(p) else {
                continue;
            };
            let (x, y) = (px.x.floor() as i64, px.y.floor() as i64);
            if x < 0 || y < 0 || x >= w || y >= h {
                continue;
            }
            let d = g.depth[(y * w + x) as usize];
            if d.is_finite() && z <= d + PARTING_DEPTH_TOLERANCE && out.last() != Some(&(x, y)) {
                out.push((x, y));
            }
        }
    }
    out.sort_unstable();
    out.dedup();
    out
}

fn draw_pixels(img: &mut RgbImage, pixels: &[(i64, i64)], dx: i64) {
    for &(x, y) in pixels {
        let x = x + dx;
        if x >= 0 && (x as u32) < img.width() && y >= 0 && (y as u32) < img.height() {
            img.put_pixel(x as u32, y as u32, Rgb([255, 0, 0]));
        }
    }
}

fn paint_mask(img: &mut RgbImage, mask: &[bool]) {
    for (i, px) in img.pixels_mut().enumerate() {
        if mask[i] {
            *px = Rgb([0, 0, 255]);
        }
    }
}

/// Writes `img` as PNG (best compression, adaptive filter): 8-bit grey when every pixel is grey
/// (`r = g = b`: the renders, `gray`, guidance without marks), 8-bit RGB otherwise. Readers that
/// convert (`to_rgb8`, `to_luma8`) see the same values either way.
fn write_png(path: &Path, img: &RgbImage) -> Result<(), SynthError> {
    use image::ImageEncoder;
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    let werr = |e: &dyn std::fmt::Display| SynthError::Write {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let grey = img.pixels().all(|p| p[0] == p[1] && p[1] == p[2]);
    let (raw, colour): (Vec<u8>, _) = if grey {
        (
            img.pixels().map(|p| p[0]).collect(),
            image::ExtendedColorType::L8,
        )
    } else {
        (img.as_raw().clone(), image::ExtendedColorType::Rgb8)
    };
    let mut bytes = Vec::new();
    PngEncoder::new_with_quality(&mut bytes, CompressionType::Best, FilterType::Adaptive)
        .write_image(&raw, img.width(), img.height(), colour)
        .map_err(|e| werr(&e))?;
    std::fs::write(path, bytes).map_err(|e| werr(&e))
}

/// Writes `views/` (cameras.json and the four images per view) and `degraded/<kind>/` (the same
/// layout, with the degradation listed in the module docs applied; images not degraded by a
/// kind are copied unchanged so that each kind is a complete input set).
pub fn write_views(
    views_dir: &Path,
    degraded_dir: &Path,
    case: &SynthCase,
) -> Result<(), SynthError> {
    let write_set = |dir: &Path, sets: &[ViewImages]| -> Result<(), SynthError> {
        std::fs::create_dir_all(dir).map_err(|e| SynthError::Write {
            path: dir.to_path_buf(),
            message: e.to_string(),
        })?;
        let cams: Vec<View> = sets.iter().map(|v| v.view.clone()).collect();
        let cj = dir.join("cameras.json");
        hair_render::write_cameras_json(&cj, &cams).map_err(|e| SynthError::Write {
            path: cj.clone(),
            message: e.to_string(),
        })?;
        for v in sets {
            let n = &v.view.name;
            write_png(&dir.join(format!("{n}.render.png")), &v.render)?;
            write_png(&dir.join(format!("{n}.gray.png")), &v.gray)?;
            write_png(&dir.join(format!("{n}.parting.png")), &v.parting)?;
            write_png(&dir.join(format!("{n}.constrained.png")), &v.constrained)?;
        }
        Ok(())
    };
    write_set(views_dir, &case.views)?;
    if !case.write_degraded {
        return Ok(());
    }
    for (kind, sets) in degraded_sets(case) {
        write_set(&degraded_dir.join(kind), &sets)?;
    }
    Ok(())
}

/// The degraded view sets `(kind, views)` of a case (see the module docs), seeded by the case's
/// seed.
pub fn degraded_sets(case: &SynthCase) -> Vec<(&'static str, Vec<ViewImages>)> {
    let mut rng = Pcg64Mcg::seed_from_u64(case.seed ^ 0xde9a_ded0);
    let mut out = Vec::new();
    // blur + noise
    let mut set = case.views.clone();
    for v in &mut set {
        let mut g = image::imageops::blur(&v.gray, 1.5);
        for px in g.pixels_mut() {
            let n: i32 = rng.random_range(-20..=20);
            for c in px.0.iter_mut() {
                *c = (*c as i32 + n).clamp(0, 255) as u8;
            }
        }
        v.gray = g;
    }
    out.push(("blur_noise", set));
    // wrong orientation
    let mut set = case.views.clone();
    for v in &mut set {
        rotate_patches(v, 0.15, &mut rng);
    }
    out.push(("wrong_orientation", set));
    // missing view
    let set: Vec<ViewImages> = case
        .views
        .iter()
        .filter(|v| v.view.name != "back")
        .cloned()
        .collect();
    out.push(("missing_view", set));
    // parting offset
    let mut set = case.views.clone();
    for v in &mut set {
        let mut p = v.render.clone();
        draw_pixels(&mut p, &v.parting_pixels, PARTING_OFFSET_PX);
        v.parting = p;
    }
    out.push(("parting_offset", set));
    // mask spill
    let mut set = case.views.clone();
    for v in &mut set {
        let spilled = spill_mask(&v.constrained_mask, &v.hair_mask, v.render.width(), 0.05);
        let mut c = v.render.clone();
        paint_mask(&mut c, &spilled);
        v.constrained = c;
        v.constrained_mask = spilled;
    }
    out.push(("mask_spill", set));
    out
}

/// Rotates random square patches of `v.gray` by 90° until they cover `fraction` of the hair
/// pixels.
fn rotate_patches(v: &mut ViewImages, fraction: f32, rng: &mut Pcg64Mcg) {
    let (w, h) = (v.gray.width(), v.gray.height());
    let hair: usize = v.hair_mask.iter().filter(|&&m| m).count();
    if hair == 0 {
        return;
    }
    let side = (w / 16).max(4);
    let target = (fraction * hair as f32) as usize;
    let mut covered = vec![false; (w * h) as usize];
    let mut count = 0usize;
    let src = v.gray.clone();
    let hair_px: Vec<usize> = (0..v.hair_mask.len()).filter(|&i| v.hair_mask[i]).collect();
    for _ in 0..10_000 {
        if count >= target {
            break;
        }
        let c = hair_px[rng.random_range(0..hair_px.len())];
        let (cx, cy) = ((c as u32 % w) as i64, (c as u32 / w) as i64);
        let x0 = (cx - side as i64 / 2).clamp(0, (w - side) as i64) as u32;
        let y0 = (cy - side as i64 / 2).clamp(0, (h - side) as i64) as u32;
        for dy in 0..side {
            for dx in 0..side {
                let i = ((y0 + dy) * w + x0 + dx) as usize;
                if covered[i] {
                    continue;
                }
                // 90° rotation inside the patch: (dx, dy) <- (dy, side-1-dx).
                let (sx, sy) = (x0 + dy, y0 + side - 1 - dx);
                v.gray.put_pixel(x0 + dx, y0 + dy, *src.get_pixel(sx, sy));
                covered[i] = true;
                if v.hair_mask[i] {
                    count += 1;
                }
            }
        }
    }
}

/// Dilates `mask` (4-neighbourhood, restricted to the hair) until it has grown by `fraction` of
/// the hair area (or cannot grow).
fn spill_mask(mask: &[bool], hair: &[bool], w: u32, fraction: f32) -> Vec<bool> {
    let w = w as usize;
    let h = mask.len() / w.max(1);
    let hair_n = hair.iter().filter(|&&m| m).count();
    let base = mask.iter().filter(|&&m| m).count();
    let target = base + (fraction * hair_n as f32).ceil() as usize;
    let mut m = mask.to_vec();
    if base == 0 {
        return m;
    }
    let mut n = base;
    while n < target {
        let prev = m.clone();
        let mut grew = false;
        for y in 0..h {
            for x in 0..w {
                let i = y * w + x;
                if prev[i] || !hair[i] {
                    continue;
                }
                let nb = (x > 0 && prev[i - 1])
                    || (x + 1 < w && prev[i + 1])
                    || (y > 0 && prev[i - w])
                    || (y + 1 < h && prev[i + w]);
                if nb {
                    m[i] = true;
                    n += 1;
                    grew = true;
                    if n >= target {
                        return m;
                    }
                }
            }
        }
        if !grew {
            break;
        }
    }
    m
}
