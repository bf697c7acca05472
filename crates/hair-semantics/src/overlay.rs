//! Parsing the red parting / blue constrained overlays an image model draws over a render.
//!
//! Marks are found by their **chroma** in JPEG's colour plane (ITU-R BT.601 / JFIF),
//! `u = (Cb, Cr) = (−0.1687 r − 0.3313 g + 0.5 b, 0.5 r − 0.4187 g − 0.0813 b)`, which is
//! zero on grey and linear in the colour. The renders are grey, so an anti-aliased stroke of
//! pure mark colour `m` with coverage `a` over the render has chroma `a · u(m)`; JPEG moves
//! chroma (subsampling spreads a 1-px line's chroma over 2 × 2 blocks, quantisation shifts it)
//! and a tone change adds a cast. So, with the image's **cast** `κ` — the per-component median
//! of `u` over the covered pixels whose `|u|` is below half a mark's (no mark at coverage ≥ ½
//! can be among them) — a pixel's chroma relative to the render is `v = u − κ`, and it is a
//! mark of colour `m` when
//!
//! - its **mark coverage** `a = v · u(m) / |u(m)|²` reaches
//!   [`SemanticsOptions::mark_min_coverage`], and
//! - its **hue offset** `∠(v, u(m))` is at most [`SemanticsOptions::mark_max_hue_deg`].
//!
//! Red `#FF0000` has `u = (−43.0, 127.5)`, blue `#0000FF` `u = (127.5, −20.7)`: 118° apart, so
//! the two tests never claim one pixel for both. Then:
//!
//! - parting: 8-connected components with fewer than `speck_px` pixels are removed, the rest is
//!   thinned to a one-pixel skeleton (Zhang–Suen), and skeleton components shorter than
//!   `min_parting_length_fraction · diagonal` are removed;
//! - constrained: components smaller than `speck_px` or `min_constrained_area_fraction` of the
//!   covered pixels are removed.
//!
//! A view is **dropped** (its overlay gives no evidence, with a diagnostic) when the image is
//! blank (mean `max(r,g,b)` over covered pixels below `blank_max_level`), when too many
//! covered pixels carry the colour (`max_parting_fraction`, `max_constrained_fraction`), or when
//! most covered pixels are strongly coloured in the *other* colour (`max_foreign_fraction`).
//! A tiny shift or rescale of the drawing is tolerated: labels are looked up per pixel in the
//! G-buffer, so a stroke shifted by a few pixels still lands on nearby faces. A different image
//! size is an error naming the view (docs/design.md §2).

use image::{GrayImage, Luma, RgbImage};
use imageproc::region_labelling::{Connectivity, connected_components};

use crate::error::{Diagnostic, DiagnosticCode, SemanticsError};
use crate::options::SemanticsOptions;

/// Which overlay an image is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OverlayKind {
    /// Red `#FF0000` parting lines.
    Parting,
    /// Blue `#0000FF` bound-hair masks.
    Constrained,
}

impl OverlayKind {
    fn name(self) -> &'static str {
        match self {
            OverlayKind::Parting => "parting",
            OverlayKind::Constrained => "constrained",
        }
    }
}

/// A parsed overlay: a row-major label mask of shape `[width · height]`.
#[derive(Clone, Debug, PartialEq)]
pub struct OverlayMask {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `true` at labelled pixels (parting: the one-pixel skeleton; constrained: the cleaned
    /// mask). Shape `[width · height]`.
    pub mask: Vec<bool>,
}

impl OverlayMask {
    /// Number of labelled pixels.
    pub fn count(&self) -> usize {
        self.mask.iter().filter(|&&m| m).count()
    }
}

/// Chroma `(Cb, Cr)` of a pixel in JPEG's colour plane (BT.601 / JFIF, without the +128
/// offset): zero on grey.
///
/// # Units
/// 8-bit levels.
pub fn chroma_cbcr(px: [u8; 3]) -> [f32; 2] {
    let [r, g, b] = px.map(f32::from);
    [
        -0.168_736 * r - 0.331_264 * g + 0.5 * b,
        0.5 * r - 0.418_688 * g - 0.081_312 * b,
    ]
}

impl OverlayKind {
    /// The chroma of the pure mark colour (`#FF0000` or `#0000FF`), in levels.
    pub fn mark_chroma(self) -> [f32; 2] {
        match self {
            OverlayKind::Parting => chroma_cbcr([255, 0, 0]),
            OverlayKind::Constrained => chroma_cbcr([0, 0, 255]),
        }
    }

    fn other(self) -> OverlayKind {
        match self {
            OverlayKind::Parting => OverlayKind::Constrained,
            OverlayKind::Constrained => OverlayKind::Parting,
        }
    }
}

/// The image's colour cast `κ` (module docs): per-component median chroma of the covered
/// pixels whose chroma magnitude is below half the smaller pure mark's; zero when there is
/// none.
///
/// # Units
/// 8-bit levels.
pub fn colour_cast(image: &RgbImage, coverage: Option<&[bool]>) -> [f32; 2] {
    let half = 0.5
        * [OverlayKind::Parting, OverlayKind::Constrained]
            .map(|k| {
                let [a, b] = k.mark_chroma();
                a.hypot(b)
            })
            .into_iter()
            .fold(f32::INFINITY, f32::min);
    let covered = |i: usize| coverage.is_none_or(|c| c.get(i).copied().unwrap_or(false));
    let (mut cb, mut cr): (Vec<f32>, Vec<f32>) = image
        .pixels()
        .enumerate()
        .filter(|(i, _)| covered(*i))
        .map(|(_, p)| chroma_cbcr(p.0))
        .filter(|u| u[0].hypot(u[1]) < half)
        .map(|u| (u[0], u[1]))
        .unzip();
    if cb.is_empty() {
        return [0.0, 0.0];
    }
    let median = |v: &mut Vec<f32>| {
        v.sort_by(f32::total_cmp);
        let n = v.len();
        if n % 2 == 1 {
            v[n / 2]
        } else {
            0.5 * (v[n / 2 - 1] + v[n / 2])
        }
    };
    [median(&mut cb), median(&mut cr)]
}

/// Mark coverage `a = v · u(m) / |u(m)|²` and hue offset `∠(v, u(m))` (degrees, 0 when
/// `v = 0`) of a pixel for mark `kind`, with `v = u(px) − cast` (module docs).
pub fn mark_coverage(px: [u8; 3], cast: [f32; 2], kind: OverlayKind) -> (f32, f32) {
    let u = chroma_cbcr(px);
    let v = [u[0] - cast[0], u[1] - cast[1]];
    let m = kind.mark_chroma();
    let mm = m[0] * m[0] + m[1] * m[1];
    let dot = v[0] * m[0] + v[1] * m[1];
    let cross = v[0] * m[1] - v[1] * m[0];
    let hue = if v == [0.0, 0.0] {
        0.0
    } else {
        cross.abs().atan2(dot).to_degrees()
    };
    (dot / mm, hue)
}

/// Whether a pixel is a mark of `kind` under `opts` (module docs).
fn is_mark(px: [u8; 3], cast: [f32; 2], kind: OverlayKind, opts: &SemanticsOptions) -> bool {
    let (a, hue) = mark_coverage(px, cast, kind);
    a >= opts.mark_min_coverage && hue <= opts.mark_max_hue_deg
}

/// Parses one overlay image of view `view` with `(width, height)` camera size.
///
/// `coverage` (shape `[width · height]`, `true` where the hair mesh covers the pixel) is used for
/// the plausibility fractions; without it the whole image counts as covered.
///
/// Returns `Ok(None)` when the overlay is implausible (dropped, with a diagnostic pushed),
/// `Ok(Some(mask))` otherwise (possibly empty: "nothing drawn" is evidence too).
///
/// # Errors
/// [`SemanticsError::ImageSize`] when the image size differs from the camera's.
pub fn parse_overlay(
    view: &str,
    kind: OverlayKind,
    image: &RgbImage,
    camera_size: (u32, u32),
    coverage: Option<&[bool]>,
    opts: &SemanticsOptions,
    diagnostics: &mut Vec<Diagnostic>,
) -> Result<Option<OverlayMask>, SemanticsError> {
    let (w, h) = image.dimensions();
    if (w, h) != camera_size {
        return Err(SemanticsError::ImageSize {
            view: view.to_string(),
            overlay: kind.name(),
            expected: camera_size,
            got: (w, h),
        });
    }
    let n = (w as usize) * (h as usize);
    let covered = |i: usize| coverage.is_none_or(|c| c.get(i).copied().unwrap_or(false));
    let (mut n_cov, mut level_sum, mut own, mut foreign) = (0usize, 0f64, 0usize, 0usize);
    let cast = colour_cast(image, coverage);
    let mut raw = vec![false; n];
    for (i, px) in image.pixels().enumerate() {
        let is_own = is_mark(px.0, cast, kind, opts);
        raw[i] = is_own;
        if covered(i) {
            n_cov += 1;
            level_sum += f64::from(*px.0.iter().max().expect("3 channels"));
            own += usize::from(is_own);
            foreign += usize::from(is_mark(px.0, cast, kind.other(), opts));
        }
    }
    let code = match kind {
        OverlayKind::Parting => DiagnosticCode::PartingDropped,
        OverlayKind::Constrained => DiagnosticCode::ConstrainedDropped,
    };
    if n_cov == 0 {
        diagnostics.push(Diagnostic::view(
            view,
            DiagnosticCode::NoCoverage,
            format!(
                "{} overlay ignored: the hair mesh covers no pixel of this view",
                kind.name()
            ),
        ));
        return Ok(None);
    }
    let mean_level = level_sum / n_cov as f64;
    if mean_level < f64::from(opts.blank_max_level) {
        diagnostics.push(Diagnostic::view(
            view,
            code,
            format!(
                "{} overlay dropped: the image is blank (mean level {mean_level:.1} < {} over the hair)",
                kind.name(),
                opts.blank_max_level
            ),
        ));
        return Ok(None);
    }
    let own_frac = own as f32 / n_cov as f32;
    let max_frac = match kind {
        OverlayKind::Parting => opts.max_parting_fraction,
        OverlayKind::Constrained => opts.max_constrained_fraction,
    };
    if own_frac > max_frac {
        diagnostics.push(Diagnostic::view(
            view,
            code,
            format!(
                "{} overlay dropped: {:.1}% of the hair pixels carry its colour (plausible ≤ {:.1}%)",
                kind.name(),
                own_frac * 100.0,
                max_frac * 100.0
            ),
        ));
        return Ok(None);
    }
    let foreign_frac = foreign as f32 / n_cov as f32;
    if foreign_frac > opts.max_foreign_fraction {
        diagnostics.push(Diagnostic::view(
            view,
            code,
            format!(
                "{} overlay dropped: {:.1}% of the hair pixels carry the other overlay's colour \
                 (plausible ≤ {:.1}%); wrong file?",
                kind.name(),
                foreign_frac * 100.0,
                opts.max_foreign_fraction * 100.0
            ),
        ));
        return Ok(None);
    }
    let raw_count = raw.iter().filter(|&&m| m).count();
    let min_area = match kind {
        OverlayKind::Parting => opts.speck_px as usize,
        OverlayKind::Constrained => (opts.speck_px as usize)
            .max((opts.min_constrained_area_fraction * n_cov as f32).ceil() as usize),
    };
    // The cleaning runs on the labelled pixels' bounding box (+1 px: thinning skips a crop's
    // border; outside the box everything is unset anyway), pasted back afterwards.
    let (cx, cy, cw, ch) = bounding_box(&raw, w, h, 1).unwrap_or((0, 0, 0, 0));
    let crop: Vec<bool> = (0..ch)
        .flat_map(|y| {
            let row = (cy + y) as usize * w as usize + cx as usize;
            raw[row..row + cw as usize].iter().copied()
        })
        .collect();
    let (mut sub, removed) = match kind {
        OverlayKind::Parting => {
            remove_small_components_except_near(&crop, cw, ch, min_area, (min_area / 2).max(1))
        }
        OverlayKind::Constrained => remove_small_components(&crop, cw, ch, min_area),
    };
    if kind == OverlayKind::Parting {
        zhang_suen_thin(&mut sub, cw as usize, ch as usize);
        let diag = ((w as f32).hypot(h as f32) * opts.min_parting_length_fraction).ceil() as usize;
        let (m2, removed2) = remove_isolated_short_strokes(&sub, cw, ch, diag.max(1));
        sub = m2;
        if removed2 > 0 && removed == 0 {
            diagnostics.push(Diagnostic::view(
                view,
                DiagnosticCode::SpecksRemoved,
                format!(
                    "parting: {removed2} skeleton pixels in strokes shorter than {diag} px removed"
                ),
            ));
        }
    }
    let mut mask = vec![false; n];
    for y in 0..ch as usize {
        let row = (cy as usize + y) * w as usize + cx as usize;
        mask[row..row + cw as usize].copy_from_slice(&sub[y * cw as usize..(y + 1) * cw as usize]);
    }
    let kept = mask.iter().filter(|&&m| m).count();
    if raw_count > 0 && kept == 0 {
        diagnostics.push(Diagnostic::view(
            view,
            DiagnosticCode::OnlySpecks,
            format!(
                "{} overlay: only specks ({raw_count} px in small components); read as nothing drawn",
                kind.name()
            ),
        ));
    } else if removed > 0 {
        diagnostics.push(Diagnostic::view(
            view,
            DiagnosticCode::SpecksRemoved,
            format!(
                "{} overlay: {removed} px in components under {min_area} px removed",
                kind.name()
            ),
        ));
    }
    Ok(Some(OverlayMask {
        width: w,
        height: h,
        mask,
    }))
}

/// The 8-connected components of a row-major mask: labels (0 = background) and each label's
/// pixels.
struct Components {
    labels: image::ImageBuffer<Luma<u32>, Vec<u32>>,
    pixels: Vec<Vec<(i64, i64)>>,
    width: i64,
    height: i64,
}

impl Components {
    fn of(mask: &[bool], width: u32, height: u32) -> Self {
        let img = GrayImage::from_fn(width, height, |x, y| {
            Luma([u8::from(mask[y as usize * width as usize + x as usize]) * 255])
        });
        let labels = connected_components(&img, Connectivity::Eight, Luma([0u8]));
        let mut pixels: Vec<Vec<(i64, i64)>> = Vec::new();
        for (x, y, l) in labels.enumerate_pixels() {
            let l = l.0[0] as usize;
            if l > 0 {
                if pixels.len() <= l {
                    pixels.resize(l + 1, Vec::new());
                }
                pixels[l].push((i64::from(x), i64::from(y)));
            }
        }
        Components {
            labels,
            pixels,
            width: i64::from(width),
            height: i64::from(height),
        }
    }

    fn label(&self, x: i64, y: i64) -> usize {
        self.labels.get_pixel(x as u32, y as u32).0[0] as usize
    }

    /// Whether a pixel of component `l` has, within `r` pixels (Chebyshev), a pixel of a
    /// component `m > 0` with `accept(m)`.
    fn near(&self, l: usize, r: i64, accept: impl Fn(usize) -> bool) -> bool {
        let (w, h) = (self.width, self.height);
        self.pixels[l].iter().any(|&(x, y)| {
            ((y - r).max(0)..=(y + r).min(h - 1)).any(|yy| {
                ((x - r).max(0)..=(x + r).min(w - 1)).any(|xx| {
                    let m = self.label(xx, yy);
                    m > 0 && accept(m)
                })
            })
        })
    }

    /// The mask of the components with `keep(label)`, and the number of pixels dropped.
    fn keep(&self, keep: impl Fn(usize) -> bool) -> (Vec<bool>, usize) {
        let mut removed = 0;
        let out = self
            .labels
            .pixels()
            .map(|p| {
                let l = p.0[0] as usize;
                if l == 0 {
                    false
                } else if keep(l) {
                    true
                } else {
                    removed += 1;
                    false
                }
            })
            .collect();
        (out, removed)
    }
}

/// Removes 8-connected components of fewer than `min_pixels` pixels; returns the cleaned mask
/// and the number of pixels removed.
pub fn remove_small_components(
    mask: &[bool],
    width: u32,
    height: u32,
    min_pixels: usize,
) -> (Vec<bool>, usize) {
    let c = Components::of(mask, width, height);
    c.keep(|l| c.pixels[l].len() >= min_pixels)
}

/// Bounding box `(x, y, width, height)` of the set pixels of a row-major mask, grown by
/// `margin` pixels and clipped to the image; `None` when no pixel is set.
fn bounding_box(mask: &[bool], w: u32, h: u32, margin: u32) -> Option<(u32, u32, u32, u32)> {
    let (mut x0, mut y0, mut x1, mut y1) = (u32::MAX, u32::MAX, 0, 0);
    for (i, _) in mask.iter().enumerate().filter(|(_, m)| **m) {
        let (x, y) = ((i % w as usize) as u32, (i / w as usize) as u32);
        x0 = x0.min(x);
        y0 = y0.min(y);
        x1 = x1.max(x);
        y1 = y1.max(y);
    }
    if x0 == u32::MAX {
        return None;
    }
    let (x0, y0) = (x0.saturating_sub(margin), y0.saturating_sub(margin));
    let (x1, y1) = ((x1 + margin).min(w - 1), (y1 + margin).min(h - 1));
    Some((x0, y0, x1 - x0 + 1, y1 - y0 + 1))
}

/// [`remove_small_components`] with hysteresis: a small component survives when one of its
/// pixels lies within `radius` pixels (Chebyshev) of a surviving one, grown from the components
/// of at least `min_pixels` (repeated until nothing changes). So a line drawn in pieces (a
/// parting visible only in places, its end pieces under `min_pixels`) keeps its pieces, while
/// specks away from any line go. Returns the cleaned mask and the number of pixels removed.
pub fn remove_small_components_except_near(
    mask: &[bool],
    width: u32,
    height: u32,
    min_pixels: usize,
    radius: usize,
) -> (Vec<bool>, usize) {
    let c = Components::of(mask, width, height);
    let mut keep: Vec<bool> = c.pixels.iter().map(|p| p.len() >= min_pixels).collect();
    let r = radius as i64;
    loop {
        let grow: Vec<usize> = (1..c.pixels.len())
            .filter(|&l| !keep[l] && c.near(l, r, |m| keep[m]))
            .collect();
        if grow.is_empty() {
            break;
        }
        for l in grow {
            keep[l] = true;
        }
    }
    c.keep(|l| keep[l])
}

/// Removes 8-connected skeleton strokes of fewer than `min_pixels` pixels **that have no
/// pixel of another stroke within `min_pixels` pixels** (Chebyshev distance): an isolated short
/// stroke is a speck, but a line drawn dotted (a parting visible only in places, each piece
/// shorter than `min_pixels`) is kept whole. Returns the cleaned mask and the number of pixels
/// removed.
pub fn remove_isolated_short_strokes(
    mask: &[bool],
    width: u32,
    height: u32,
    min_pixels: usize,
) -> (Vec<bool>, usize) {
    let c = Components::of(mask, width, height);
    let r = min_pixels as i64;
    c.keep(|l| c.pixels[l].len() >= min_pixels || c.near(l, r, |m| m != l))
}

/// Zhang–Suen thinning (Zhang & Suen 1984, CACM 27(3)) with the Lü–Wang correction (Lü &
/// Wang 1986, Pattern Recognit. Lett. 4: a pixel needs at least 3 set neighbours, not 2, to be
/// deleted, so 2-pixel-thick diagonal strokes are not eroded away from their ends) of a
/// row-major mask in place: reduces strokes to 8-connected (nearly) one-pixel skeletons,
/// preserving their connectivity and end points. Written here because imageproc has no
/// thinning.
pub fn zhang_suen_thin(mask: &mut [bool], w: usize, h: usize) {
    if w < 3 || h < 3 {
        return;
    }
    let mut to_clear = Vec::new();
    loop {
        let mut changed = false;
        for pass in 0..2 {
            to_clear.clear();
            for y in 1..h - 1 {
                for x in 1..w - 1 {
                    if !mask[y * w + x] {
                        continue;
                    }
                    let at = |dx: isize, dy: isize| {
                        mask[(y as isize + dy) as usize * w + (x as isize + dx) as usize]
                    };
                    // P2..P9 clockwise from north.
                    let p = [
                        at(0, -1),
                        at(1, -1),
                        at(1, 0),
                        at(1, 1),
                        at(0, 1),
                        at(-1, 1),
                        at(-1, 0),
                        at(-1, -1),
                    ];
                    let b = p.iter().filter(|&&v| v).count();
                    // Lü–Wang: B ≥ 3 (Zhang–Suen's B ≥ 2 erodes 2-px-thick diagonals away).
                    if !(3..=6).contains(&b) {
                        continue;
                    }
                    let a = (0..8).filter(|&k| !p[k] && p[(k + 1) % 8]).count();
                    if a != 1 {
                        continue;
                    }
                    let (p2, p4, p6, p8) = (p[0], p[2], p[4], p[6]);
                    let ok = if pass == 0 {
                        // P2·P4·P6 = 0 and P4·P6·P8 = 0.
                        !(p4 && p6 && (p2 || p8))
                    } else {
                        // P2·P4·P8 = 0 and P2·P6·P8 = 0.
                        !(p2 && p8 && (p4 || p6))
                    };
                    if ok {
                        to_clear.push(y * w + x);
                    }
                }
            }
            for &i in &to_clear {
                mask[i] = false;
            }
            changed |= !to_clear.is_empty();
        }
        if !changed {
            break;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Rgb;

    /// [`parse_overlay`] with the default options and no coverage mask.
    fn parse(
        view: &str,
        kind: OverlayKind,
        image: &RgbImage,
        camera_size: (u32, u32),
        diagnostics: &mut Vec<Diagnostic>,
    ) -> Result<Option<OverlayMask>, SemanticsError> {
        let o = SemanticsOptions::default();
        parse_overlay(view, kind, image, camera_size, None, &o, diagnostics)
    }

    fn grey(w: u32, h: u32) -> RgbImage {
        RgbImage::from_pixel(w, h, Rgb([128, 128, 128]))
    }

    #[test]
    fn pieces_of_a_line_survive_isolated_specks_do_not() {
        let (w, h) = (64u32, 64u32);
        let mut m = vec![false; 64 * 64];
        let mut set = |x: usize, y: usize| m[y * 64 + x] = true;
        for x in 5..26 {
            set(x, 20); // one long stroke (21 px)
        }
        for x in (28..32).chain(34..38).chain(41..45) {
            set(x, 20); // three 4-px pieces, gaps of 2 and 3 px
        }
        for x in 50..53 {
            set(x, 50); // an isolated 3-px speck
        }
        set(10, 40); // and a 1-px one
        let (out, removed) = remove_small_components_except_near(&m, w, h, 12, 6);
        assert_eq!(removed, 4);
        for x in (5..26).chain(28..32).chain(34..38).chain(41..45) {
            assert!(out[20 * 64 + x], "x = {x}");
        }
        assert!(!out[50 * 64 + 51] && !out[40 * 64 + 10]);
        // Without the long stroke nothing is anchored: every piece goes.
        let (plain, removed) = remove_small_components(&m, w, h, 12);
        assert_eq!(removed, 16);
        assert_eq!(plain.iter().filter(|&&b| b).count(), 21);
        // Skeleton strokes: short ones near others stay, isolated short ones go.
        let (skel, removed) = remove_isolated_short_strokes(&m, w, h, 11);
        assert_eq!(removed, 4);
        assert!(skel[20 * 64 + 29] && !skel[50 * 64 + 50]);
    }

    #[test]
    fn two_pixel_diagonal_survives_thinning() {
        // A 2-px-thick staircase diagonal (Zhang–Suen alone erodes it from its ends).
        let (w, h) = (40usize, 40usize);
        let mut m = vec![false; w * h];
        for k in 5..30 {
            m[k * w + (35 - k)] = true;
            m[k * w + (36 - k)] = true;
        }
        zhang_suen_thin(&mut m, w, h);
        let rows = (5..30).filter(|&y| (0..w).any(|x| m[y * w + x])).count();
        assert!(rows >= 23, "{rows} of 25 rows kept");
    }

    #[test]
    fn thick_anti_aliased_line_thins_to_one_pixel() {
        let mut img = grey(64, 64);
        for y in 10..54 {
            for x in 28..35 {
                // Core pure red, fringe blended half-way and JPEG-drifted.
                let px = if (30..33).contains(&x) {
                    Rgb([240, 20, 15])
                } else {
                    Rgb([190, 70, 60])
                };
                img.put_pixel(x, y, px);
            }
        }
        let mut diags = vec![];
        let m = parse_overlay(
            "v",
            OverlayKind::Parting,
            &img,
            (64, 64),
            None,
            &SemanticsOptions::default(),
            &mut diags,
        )
        .unwrap()
        .unwrap();
        // One pixel per row (± the end rows).
        for y in 14..50 {
            let row = (0..64).filter(|&x| m.mask[y * 64 + x]).count();
            assert_eq!(row, 1, "row {y}");
        }
        assert!(m.count() >= 36 && m.count() <= 46, "{}", m.count());
    }

    #[test]
    fn all_red_black_all_blue_and_wrong_size() {
        let mut d = vec![];
        let red = RgbImage::from_pixel(32, 32, Rgb([255, 0, 0]));
        assert!(
            parse("front", OverlayKind::Parting, &red, (32, 32), &mut d)
                .unwrap()
                .is_none()
        );
        assert_eq!(d.last().unwrap().code, DiagnosticCode::PartingDropped);
        assert!(d.last().unwrap().message.contains("100.0%"));
        // All red drawn as a constrained mask: the other colour → dropped too.
        assert!(
            parse("front", OverlayKind::Constrained, &red, (32, 32), &mut d)
                .unwrap()
                .is_none()
        );
        assert_eq!(d.last().unwrap().code, DiagnosticCode::ConstrainedDropped);
        let blue = RgbImage::from_pixel(32, 32, Rgb([0, 0, 255]));
        assert!(
            parse("back", OverlayKind::Constrained, &blue, (32, 32), &mut d)
                .unwrap()
                .is_none()
        );
        assert_eq!(d.last().unwrap().view.as_deref(), Some("back"));
        let black = RgbImage::new(32, 32);
        assert!(
            parse("left", OverlayKind::Constrained, &black, (32, 32), &mut d)
                .unwrap()
                .is_none()
        );
        assert!(d.last().unwrap().message.contains("blank"));
        let e = parse("top", OverlayKind::Parting, &red, (64, 32), &mut d).unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("top") && msg.contains("(32, 32)") && msg.contains("(64, 32)"),
            "{msg}"
        );
    }

    #[test]
    fn specks_only_and_blue_blob_kept() {
        let mut d = vec![];
        let mut img = grey(100, 100);
        for k in 0..10 {
            img.put_pixel(5 + 9 * k, 50, Rgb([255, 0, 0]));
            img.put_pixel(5 + 9 * k, 30, Rgb([0, 0, 255]));
        }
        let m = parse("v", OverlayKind::Parting, &img, (100, 100), &mut d)
            .unwrap()
            .unwrap();
        assert_eq!(m.count(), 0);
        assert_eq!(d.last().unwrap().code, DiagnosticCode::OnlySpecks);
        for y in 60..80 {
            for x in 40..70 {
                img.put_pixel(x, y, Rgb([30, 40, 220]));
            }
        }
        let m = parse("v", OverlayKind::Constrained, &img, (100, 100), &mut d)
            .unwrap()
            .unwrap();
        assert_eq!(m.count(), 600);
        assert_eq!(d.last().unwrap().code, DiagnosticCode::SpecksRemoved);
    }

    /// What a typical JPEG encoder does to colour: chroma averaged over 2 × 2 blocks (4:2:0),
    /// then baseline JPEG at `quality`.
    fn jpeg_420(img: &RgbImage, quality: u8) -> RgbImage {
        let (w, h) = img.dimensions();
        let ycc: Vec<[f32; 3]> = img
            .pixels()
            .map(|p| {
                let [r, g, b] = p.0.map(f32::from);
                let [cb, cr] = chroma_cbcr(p.0);
                [0.299 * r + 0.587 * g + 0.114 * b, cb, cr]
            })
            .collect();
        let sub = RgbImage::from_fn(w, h, |x, y| {
            let (bx, by) = (x / 2 * 2, y / 2 * 2);
            let (mut cb, mut cr, mut k) = (0.0, 0.0, 0.0);
            for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                if bx + dx < w && by + dy < h {
                    let q = ycc[((by + dy) * w + bx + dx) as usize];
                    cb += q[1];
                    cr += q[2];
                    k += 1.0;
                }
            }
            let (cb, cr) = (cb / k, cr / k);
            let l = ycc[(y * w + x) as usize][0];
            let c = |v: f32| v.round().clamp(0.0, 255.0) as u8;
            Rgb([
                c(l + 1.402 * cr),
                c(l - 0.344_136 * cb - 0.714_136 * cr),
                c(l + 1.772 * cb),
            ])
        });
        let mut bytes = Vec::new();
        let enc = image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, quality);
        image::DynamicImage::ImageRgb8(sub)
            .write_with_encoder(enc)
            .expect("encode");
        image::load_from_memory(&bytes).expect("decode").to_rgb8()
    }

    /// A grey render with 1-px red lines: vertical at x = 50 and diagonal `x = 20 + y / 2`.
    fn thin_red_lines() -> RgbImage {
        let mut img = grey(128, 128);
        for y in 8..120 {
            img.put_pixel(50, y, Rgb([255, 0, 0]));
            img.put_pixel(20 + y / 2, y, Rgb([255, 0, 0]));
        }
        img
    }

    /// Rows 12..116 where the parsed skeleton has a pixel within 1 px of each line, in that row.
    fn rows_found(m: &OverlayMask) -> (usize, usize) {
        let near = |y: usize, x0: usize| (x0 - 1..=x0 + 1).any(|x| m.mask[y * 128 + x]);
        (
            (12..116).filter(|&y| near(y, 50)).count(),
            (12..116).filter(|&y| near(y, 20 + y / 2)).count(),
        )
    }

    #[test]
    fn thin_lines_survive_jpeg_with_chroma_subsampling() {
        let img = jpeg_420(&thin_red_lines(), 75);
        let parse = |o: &SemanticsOptions| {
            let mut d = vec![];
            parse_overlay("v", OverlayKind::Parting, &img, (128, 128), None, o, &mut d)
                .expect("right size")
                .expect("plausible")
        };
        let (vertical, diagonal) = rows_found(&parse(&SemanticsOptions::default()));
        // A stricter test, coverage ≥ 0.376 with any red-ish hue (what `r − max(g, b) ≥ 96`
        // accepts), loses
        // the diagonal where its chroma is shared with a 2 × 2 block's three grey pixels.
        let strict = SemanticsOptions::default()
            .with_mark_min_coverage(96.0 / 255.0)
            .with_mark_max_hue_deg(60.0);
        let (v_strict, d_strict) = rows_found(&parse(&strict));
        // Measured: 104 and 103 of 104 rows; the strict test keeps 104 and 89.
        assert!(
            vertical >= 102 && diagonal >= 100,
            "{vertical}, {diagonal} of 104 rows"
        );
        assert!(
            v_strict >= 100 && d_strict <= 95,
            "strict {v_strict}, {d_strict}"
        );
    }

    #[test]
    fn a_colour_cast_is_not_a_mark() {
        // A strong warm cast over the whole image (r − max(g, b) = 100 everywhere) and a red
        // line on it: the cast is the image's, the line is the mark.
        let mut img = RgbImage::from_pixel(96, 96, Rgb([230, 130, 120]));
        for y in 10..86 {
            img.put_pixel(40, y, Rgb([255, 10, 10]));
        }
        let cast = colour_cast(&img, None);
        let (a, _) = mark_coverage([230, 130, 120], cast, OverlayKind::Parting);
        assert!(a.abs() < 1e-3, "{a}");
        let mut d = vec![];
        let m = parse_overlay(
            "v",
            OverlayKind::Parting,
            &img,
            (96, 96),
            None,
            &SemanticsOptions::default(),
            &mut d,
        )
        .expect("right size")
        .expect("plausible");
        assert!((70..=78).contains(&m.count()), "{} {d:?}", m.count());
        assert!((12..=83).all(|y| m.mask[y * 96 + 40]));
        // Blended strokes: coverage is linear in the blend, hue offset 0.
        let (a, hue) = mark_coverage([192, 96, 96], [0.0, 0.0], OverlayKind::Parting);
        assert!((a - 96.0 / 255.0).abs() < 0.01 && hue < 0.5, "{a} {hue}");
        let (a, _) = mark_coverage([0, 0, 255], [0.0, 0.0], OverlayKind::Parting);
        assert!(a < 0.0, "blue is not red: {a}");
    }

    #[test]
    fn coverage_restricts_fractions() {
        // Red covers 10% of the image but 100% of the (tiny) covered area → dropped.
        let o = SemanticsOptions::default();
        let mut img = grey(10, 10);
        let mut cov = vec![false; 100];
        for x in 0..10 {
            img.put_pixel(x, 0, Rgb([255, 0, 0]));
            cov[x as usize] = true;
        }
        let mut d = vec![];
        assert!(
            parse_overlay(
                "v",
                OverlayKind::Parting,
                &img,
                (10, 10),
                Some(&cov),
                &o,
                &mut d
            )
            .unwrap()
            .is_none()
        );
        let m = parse("v", OverlayKind::Parting, &img, (10, 10), &mut d).unwrap();
        assert!(m.is_some());
    }
}
