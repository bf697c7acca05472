//! Image-model answers that do not match the camera pixel for pixel: resampling to the camera's
//! size, and registration (translation + uniform scale) to the render (docs/design.md §2).
//!
//! An image model answers a `W × H` render with an image of another size (the paper's prompt asks
//! for "1024×1024 or higher"), and moves or scales the subject by a few per cent. Two steps
//! bring such an answer back onto the camera's pixels:
//!
//! 1. **Resample** ([`resample_answer`]): an answer whose aspect ratio is the camera's (within
//!    [`AnswerOptions::aspect_tolerance`], or ±1 px of rounding) is resampled to `W × H`; another
//!    aspect ratio is [`RenderError::AspectRatio`] naming the view and the file
//!    ([`check_answer_size`]). Gray line art is resampled by an antialiased triangle filter whose
//!    support grows with the reduction (a box-like area filter: a 1-px ridge at 4× stays a ridge
//!    of a quarter of its contrast). Overlays keep their marks: pixels of chroma
//!    `max(r,g,b) − min(r,g,b) ≥ mark_chroma` (the renders are grey) are marks; an output pixel
//!    whose resampled mark coverage is `≥ 0.45 / k` for a reduction by `k` takes the marks' mean
//!    colour (premultiplied resampling: `Σ wᵢ mᵢ cᵢ / Σ wᵢ mᵢ`), every other pixel the plainly
//!    resampled colour. With the triangle filter's support of `k` source pixels, a 1-px line
//!    midway between two output pixels covers `0.5 / k` of each, so every line of one source
//!    pixel stays a line of pure mark colour (1–2 px wide) instead of a pink the overlay parser
//!    rejects; a filled mark grows by at most one output pixel at its edges.
//! 2. **Register** ([`register_answer`]): the answer's silhouette — pixels whose colour differs
//!    from the answer's background by more than [`AnswerOptions::foreground_level`], the
//!    background being the per-channel median of the answer where the render shows no surface;
//!    for gray line art closed over the gaps between strands
//!    ([`AnswerOptions::close_radius_fraction`]) — is matched to the render's silhouette
//!    ([`RenderSilhouettes`], from the G-buffer): the hair for gray answers (or the whole
//!    subject, for a gray answer that kept the body), hair ∪ body for overlays, which are the
//!    render with marks painted on. The warp maps render pixel `p` to answer pixel
//!
//!    `q = c + s·(p − c) + t`,   `c` the image centre,
//!
//!    so `(t, s)` says where the answer put the subject: shifted by `t` pixels and scaled by `s`
//!    about the centre, searched within `|t| ≤ max_shift_fraction · W`,
//!    `s ∈ [min_scale, max_scale]`.
//!    - *Start*: the best silhouette IoU `Σ min(a(q(p)), r(p)) / Σ max(a(q(p)), r(p))` over the
//!      frame (`a` bilinear, continued beyond the answer's edges by its edge pixels, so a
//!      subject cut by the frame stays cut), searched exhaustively on a ≤ 64-px grid (`s` in
//!      steps of 0.02, `t` in steps of one coarse pixel); for gray answers also the target,
//!      hair or whole subject, with the higher IoU.
//!    - *Pose*: the **outline residual** is minimised by a pattern search (from the start and
//!      from the identity, down to ⅛ px of a ≤ 256-px grid): with `dᵢ` the signed distances
//!      (negative inside) of the answer's outline points, mapped into the render, to the
//!      render's outline, and `eⱼ` those of the render's outline points, mapped into the
//!      answer, to the answer's outline,
//!
//!      `R = ½ (mean min(|dᵢ − median d|, τ) + mean min(|eⱼ − median e|, τ))`,
//!
//!      `τ` = [`AnswerOptions::residual_cap_fraction`] · W (an outline piece with no
//!      counterpart costs `τ`, not its distance). A uniform inset of the answer's outline —
//!      line art stops short of the hair's outline by about half a gap between strands — moves
//!      the medians only, so it does not read as a smaller scale, as it does for the IoU;
//!      misplacement and misscale spread the distances.
//!    - *Decision*: the inset `−median d − ½` (rounded, ≤ [`AnswerOptions::max_growth_fraction`]
//!      · W) grows the answer's silhouette before the reported IoUs. An answer whose silhouette
//!      is (nearly) empty ([`AnswerOptions::blank_fraction`]), or whose best pose still has an
//!      IoU below [`AnswerOptions::min_iou_gray`] / [`AnswerOptions::min_iou_overlay`] (a gray
//!      answer with less than [`AnswerOptions::min_inside_gray`] of its silhouette on the
//!      hair: sparse line art covers the hair only partly, and its strokes all lie on it), or a
//!      residual above [`AnswerOptions::max_residual_fraction`] · W, is **refused**: no
//!      evidence from it, with the reason. Otherwise the warp is applied when it lowers the
//!      residual by at least [`AnswerOptions::min_residual_gain_fraction`] · W; below, the
//!      answer is **kept** as it is (bit for bit).
//!    - *In place* (before the start): the residual is ≥ 0, so when the identity's residual is
//!      already below [`AnswerOptions::min_residual_gain_fraction`] · W no warp can lower it by
//!      that much: the answer is not warped, whatever the search would find. The identity is
//!      therefore evaluated first — on the target of the higher identity IoU on the ≤ 256-px
//!      grid (gray answers; overlays have the one target) — and an answer below the least gain
//!      whose identity passes the refusal tests (grown IoU, residual) is kept without
//!      searching, its growth, IoUs and residuals those of the identity. Every other answer is
//!      searched as above.
//!
//! The defaults were measured on the committed fixture views (`fixtures/synth/{ponytail,bob}`,
//! 256², each answer also upscaled 2× and 4×, shifted by (7, −5) px, scaled 1.05 and
//! JPEG'd at quality 75): answers in place gain ≤ 0.29 px of residual, moved ones ≥ 0.90 px
//! (threshold 0.51 px); at the best pose the residual is ≤ 2.41 px for the right answers and
//! ≥ 2.77 px for another view's or another hairstyle's (threshold 2.59 px), the IoU ≥ 0.787 for
//! gray answers (noise ≤ 0.634; threshold 0.75) and ≥ 0.950 for overlays (another view's
//! ≤ 0.852; threshold 0.9). The registered pose of a gray answer is as good as its silhouette's
//! agreement with the hair: up to 2.5 px and 0.043 in scale off on these fixtures, whose line
//! art is drawn from strands and does not follow the render's outline; overlays, which are the
//! render, come within 0.55 px and 0.0065.

use std::borrow::Cow;
use std::path::Path;

use image::imageops::FilterType;
use image::{DynamicImage, GrayImage, ImageBuffer, Luma, Rgb, RgbImage};
use imageproc::distance_transform::Norm;
use imageproc::geometric_transformations::{Border, Interpolation, warp_with};
use serde::{Deserialize, Serialize};

use crate::camera::View;
use crate::error::RenderError;
use crate::raster::{GBuffer, NO_FACE};
use crate::views_dir::ViewImageKind;

/// Default [`AnswerOptions::aspect_tolerance`]: 1 %.
pub const DEFAULT_ASPECT_TOLERANCE: f32 = 0.01;
/// Default [`AnswerOptions::max_shift_fraction`]: 10 % of the width.
pub const DEFAULT_MAX_SHIFT_FRACTION: f32 = 0.10;
/// Default [`AnswerOptions::min_scale`].
pub const DEFAULT_MIN_SCALE: f32 = 0.85;
/// Default [`AnswerOptions::max_scale`].
pub const DEFAULT_MAX_SCALE: f32 = 1.15;
/// Default [`AnswerOptions::min_residual_gain_fraction`].
pub const DEFAULT_MIN_RESIDUAL_GAIN_FRACTION: f32 = 0.002;
/// Default [`AnswerOptions::max_growth_fraction`].
pub const DEFAULT_MAX_GROWTH_FRACTION: f32 = 0.03;
/// Default [`AnswerOptions::residual_cap_fraction`].
pub const DEFAULT_RESIDUAL_CAP_FRACTION: f32 = 0.016;
/// Default [`AnswerOptions::max_residual_fraction`].
pub const DEFAULT_MAX_RESIDUAL_FRACTION: f32 = 0.0101;
/// Default [`AnswerOptions::min_iou_gray`].
pub const DEFAULT_MIN_IOU_GRAY: f32 = 0.75;
/// Default [`AnswerOptions::min_iou_overlay`].
pub const DEFAULT_MIN_IOU_OVERLAY: f32 = 0.9;
/// Default [`AnswerOptions::min_inside_gray`].
pub const DEFAULT_MIN_INSIDE_GRAY: f32 = 0.9;
/// Default [`AnswerOptions::foreground_level`], in 8-bit levels.
pub const DEFAULT_FOREGROUND_LEVEL: f32 = 32.0;
/// Default [`AnswerOptions::close_radius_fraction`].
pub const DEFAULT_CLOSE_RADIUS_FRACTION: f32 = 0.012;
/// Default [`AnswerOptions::mark_chroma`], in 8-bit levels.
pub const DEFAULT_MARK_CHROMA: f32 = 64.0;
/// Default [`AnswerOptions::blank_fraction`].
pub const DEFAULT_BLANK_FRACTION: f32 = 0.02;

/// Width (pixels) of the grid of the exhaustive registration search, at most.
const COARSE_WIDTH: u32 = 64;
/// Width (pixels) of the grid of the registration refinement, at most.
const FINE_WIDTH: u32 = 256;
/// Scale step of the exhaustive search.
const COARSE_SCALE_STEP: f32 = 0.02;
/// Smallest shift step of the refinement, in fine-grid pixels.
const MIN_SHIFT_STEP: f32 = 0.125;

/// Whether answers are registered to the render.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RegistrationMode {
    /// Register every answer; apply the warp when it gains enough, refuse answers that cannot
    /// be registered. Default.
    #[default]
    Auto,
    /// Take answers where they are (only resampled).
    Off,
}

/// Options of [`resample_answer`] and [`register_answer`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
#[non_exhaustive]
pub struct AnswerOptions {
    /// Largest relative difference of the aspect ratios `w/h` of answer and camera that is still
    /// "the camera's aspect ratio" (default [`DEFAULT_ASPECT_TOLERANCE`]); a height within ±1 px
    /// of `w · H / W` is accepted too (rounding).
    pub aspect_tolerance: f32,
    /// Register answers or not (default [`RegistrationMode::Auto`]).
    pub registration: RegistrationMode,
    /// Largest shift searched, as a fraction of the camera's width (default
    /// [`DEFAULT_MAX_SHIFT_FRACTION`]; 25.6 px at 256²).
    pub max_shift_fraction: f32,
    /// Smallest scale searched (default [`DEFAULT_MIN_SCALE`]).
    pub min_scale: f32,
    /// Largest scale searched (default [`DEFAULT_MAX_SCALE`]).
    pub max_scale: f32,
    /// The warp is applied when it lowers the outline residual below the identity's by at
    /// least this fraction of the width (default [`DEFAULT_MIN_RESIDUAL_GAIN_FRACTION`]; 0.5 px
    /// at 256²); below, the answer is kept as it is.
    pub min_residual_gain_fraction: f32,
    /// Largest inset of an answer's outline undone by growing its silhouette, as a fraction
    /// of the width (default [`DEFAULT_MAX_GROWTH_FRACTION`]; 8 px at 256²; the fixture line
    /// art's insets are 0–5 px).
    pub max_growth_fraction: f32,
    /// Cap on one outline point's deviation in the residual, as a fraction of the width
    /// (default [`DEFAULT_RESIDUAL_CAP_FRACTION`]; 4 px at 256²): outline pieces with no
    /// counterpart (hair the line art left out) count as the cap, not as their distance.
    pub residual_cap_fraction: f32,
    /// An answer whose outline residual after registration is above this fraction of the
    /// width is refused (default [`DEFAULT_MAX_RESIDUAL_FRACTION`]; 2.59 px at 256²).
    pub max_residual_fraction: f32,
    /// A gray answer whose best silhouette IoU stays below this is refused (default
    /// [`DEFAULT_MIN_IOU_GRAY`]).
    pub min_iou_gray: f32,
    /// A parting / constrained answer whose best silhouette IoU stays below this is refused
    /// (default [`DEFAULT_MIN_IOU_OVERLAY`]).
    pub min_iou_overlay: f32,
    /// A gray answer below [`AnswerOptions::min_iou_gray`] is still accepted when at least
    /// this share of its (grown) silhouette lies inside the target's at the best pose (default
    /// [`DEFAULT_MIN_INSIDE_GRAY`]): line art that leaves hair out (strands seen end-on on the
    /// crown, dark regions without strokes) covers the hair silhouette only partly, but every
    /// stroke it has lies on the hair; unrelated content does not.
    pub min_inside_gray: f32,
    /// A pixel is the answer's foreground when a channel differs from the answer's background
    /// colour by more than this (default [`DEFAULT_FOREGROUND_LEVEL`]: above JPEG noise on a flat
    /// background; ≤ 1 % of the fixture renders' surface pixels are this close to their white
    /// background).
    ///
    /// # Units
    /// 8-bit levels.
    pub foreground_level: f32,
    /// Radius of the square closing that fills the gaps between strands of a gray answer, as
    /// a fraction of the width (default [`DEFAULT_CLOSE_RADIUS_FRACTION`]; 3 px at 256²).
    pub close_radius_fraction: f32,
    /// Chroma `max(r,g,b) − min(r,g,b)` from which an overlay pixel is a mark when resampling
    /// (default [`DEFAULT_MARK_CHROMA`]: a quarter of pure red's or blue's 255, the smallest
    /// mark coverage the overlay parser accepts).
    ///
    /// # Units
    /// 8-bit levels.
    pub mark_chroma: f32,
    /// An answer whose silhouette has fewer pixels than this fraction of the render's is blank
    /// and refused (default [`DEFAULT_BLANK_FRACTION`]).
    pub blank_fraction: f32,
}

impl Default for AnswerOptions {
    fn default() -> Self {
        AnswerOptions {
            aspect_tolerance: DEFAULT_ASPECT_TOLERANCE,
            registration: RegistrationMode::Auto,
            max_shift_fraction: DEFAULT_MAX_SHIFT_FRACTION,
            min_scale: DEFAULT_MIN_SCALE,
            max_scale: DEFAULT_MAX_SCALE,
            min_residual_gain_fraction: DEFAULT_MIN_RESIDUAL_GAIN_FRACTION,
            max_growth_fraction: DEFAULT_MAX_GROWTH_FRACTION,
            residual_cap_fraction: DEFAULT_RESIDUAL_CAP_FRACTION,
            max_residual_fraction: DEFAULT_MAX_RESIDUAL_FRACTION,
            min_iou_gray: DEFAULT_MIN_IOU_GRAY,
            min_iou_overlay: DEFAULT_MIN_IOU_OVERLAY,
            min_inside_gray: DEFAULT_MIN_INSIDE_GRAY,
            foreground_level: DEFAULT_FOREGROUND_LEVEL,
            close_radius_fraction: DEFAULT_CLOSE_RADIUS_FRACTION,
            mark_chroma: DEFAULT_MARK_CHROMA,
            blank_fraction: DEFAULT_BLANK_FRACTION,
        }
    }
}

hair_mesh::setters! {
    AnswerOptions {
        with_aspect_tolerance: aspect_tolerance: f32,
        with_registration: registration: RegistrationMode,
        with_max_shift_fraction: max_shift_fraction: f32,
        with_min_scale: min_scale: f32,
        with_max_scale: max_scale: f32,
        with_min_residual_gain_fraction: min_residual_gain_fraction: f32,
        with_max_growth_fraction: max_growth_fraction: f32,
        with_residual_cap_fraction: residual_cap_fraction: f32,
        with_max_residual_fraction: max_residual_fraction: f32,
        with_min_iou_gray: min_iou_gray: f32,
        with_min_iou_overlay: min_iou_overlay: f32,
        with_min_inside_gray: min_inside_gray: f32,
        with_foreground_level: foreground_level: f32,
        with_close_radius_fraction: close_radius_fraction: f32,
        with_mark_chroma: mark_chroma: f32,
        with_blank_fraction: blank_fraction: f32,
    }
}

impl AnswerOptions {
    /// Checks every option's range.
    ///
    /// # Errors
    /// [`RenderError::InvalidOption`] naming the option.
    pub fn validate(&self) -> Result<(), RenderError> {
        let bad = |option: &'static str, reason: String| {
            Err(RenderError::InvalidOption { option, reason })
        };
        let unit = |v: f32| v.is_finite() && (0.0..=1.0).contains(&v);
        if !unit(self.aspect_tolerance) {
            return bad(
                "aspect_tolerance",
                format!("is {}; expected 0 ≤ it ≤ 1", self.aspect_tolerance),
            );
        }
        if !unit(self.max_shift_fraction) {
            return bad(
                "max_shift_fraction",
                format!("is {}; expected 0 ≤ it ≤ 1", self.max_shift_fraction),
            );
        }
        if !(self.min_scale.is_finite()
            && self.max_scale.is_finite()
            && 0.0 < self.min_scale
            && self.min_scale <= 1.0
            && 1.0 <= self.max_scale)
        {
            return bad(
                "min_scale",
                format!(
                    "[{}, {}] must be a finite range around 1 with min_scale > 0",
                    self.min_scale, self.max_scale
                ),
            );
        }
        for (option, v) in [
            (
                "min_residual_gain_fraction",
                self.min_residual_gain_fraction,
            ),
            ("max_growth_fraction", self.max_growth_fraction),
            ("residual_cap_fraction", self.residual_cap_fraction),
            ("max_residual_fraction", self.max_residual_fraction),
            ("min_iou_gray", self.min_iou_gray),
            ("min_iou_overlay", self.min_iou_overlay),
            ("min_inside_gray", self.min_inside_gray),
            ("close_radius_fraction", self.close_radius_fraction),
            ("blank_fraction", self.blank_fraction),
        ] {
            if !unit(v) {
                return bad(option, format!("is {v}; expected 0 ≤ it ≤ 1"));
            }
        }
        for (option, v) in [
            ("foreground_level", self.foreground_level),
            ("mark_chroma", self.mark_chroma),
        ] {
            if !(v.is_finite() && (0.0..=255.0).contains(&v)) {
                return bad(option, format!("is {v}; expected 0 ≤ it ≤ 255 levels"));
            }
        }
        Ok(())
    }
}

/// Checks that an answer of size `got` has `view`'s aspect ratio: `|got.w/got.h − W/H| ≤
/// tolerance · W/H`, or `got.h` within ±1 px of `got.w · H / W`. Returns whether it needs
/// resampling (its size is not the camera's).
///
/// # Errors
/// [`RenderError::AspectRatio`] naming the view, the file and both sizes.
pub fn check_answer_size(
    view: &View,
    file: &Path,
    got: (u32, u32),
    tolerance: f32,
) -> Result<bool, RenderError> {
    let expected = (view.camera.width, view.camera.height);
    if got == expected {
        return Ok(false);
    }
    let err = || RenderError::AspectRatio {
        view: view.name.clone(),
        file: file.to_path_buf(),
        expected,
        got,
    };
    if got.0 == 0 || got.1 == 0 {
        return Err(err());
    }
    let cam = f64::from(expected.0) / f64::from(expected.1);
    let ans = f64::from(got.0) / f64::from(got.1);
    let rounded = f64::from(got.0) * f64::from(expected.1) / f64::from(expected.0);
    let within = (ans - cam).abs() <= f64::from(tolerance) * cam
        || (rounded - f64::from(got.1)).abs() <= 1.0;
    if within { Ok(true) } else { Err(err()) }
}

/// Resamples an answer of `kind` to `width × height` (see the module docs for the filters).
/// An answer of that size already is returned unchanged (the same pixels).
///
/// Gray answers come back as 16-bit luma (no level is lost to rounding before the orientation
/// analysis), the other kinds as 8-bit RGB.
pub fn resample_answer(
    image: &DynamicImage,
    kind: ViewImageKind,
    width: u32,
    height: u32,
    opts: &AnswerOptions,
) -> DynamicImage {
    if image.width() == width && image.height() == height {
        return image.clone();
    }
    match kind {
        ViewImageKind::Gray => DynamicImage::ImageLuma16(image::imageops::resize(
            &image.to_luma16(),
            width,
            height,
            FilterType::Triangle,
        )),
        _ => DynamicImage::ImageRgb8(resample_marks(
            &image.to_rgb8(),
            width,
            height,
            opts.mark_chroma,
        )),
    }
}

/// Chroma `max(r,g,b) − min(r,g,b)` of a pixel, in levels.
fn chroma(px: [u8; 3]) -> f32 {
    let hi = px.iter().max().copied().unwrap_or(0);
    let lo = px.iter().min().copied().unwrap_or(0);
    f32::from(hi - lo)
}

/// The mark-preserving resampler of overlays (module docs, step 1).
fn resample_marks(img: &RgbImage, width: u32, height: u32, mark_chroma: f32) -> RgbImage {
    let (sw, sh) = img.dimensions();
    // `imageops::resize` clamps float images to [0, 1].
    let to_f = |c: u8| f32::from(c) / 255.0;
    let plain: ImageBuffer<Rgb<f32>, Vec<f32>> =
        ImageBuffer::from_fn(sw, sh, |x, y| Rgb(img.get_pixel(x, y).0.map(to_f)));
    let mark: ImageBuffer<Luma<f32>, Vec<f32>> = ImageBuffer::from_fn(sw, sh, |x, y| {
        Luma([f32::from(u8::from(
            chroma(img.get_pixel(x, y).0) >= mark_chroma,
        ))])
    });
    let marked: ImageBuffer<Rgb<f32>, Vec<f32>> = ImageBuffer::from_fn(sw, sh, |x, y| {
        let m = mark.get_pixel(x, y).0[0];
        Rgb(plain.get_pixel(x, y).0.map(|c| c * m))
    });
    let f = FilterType::Triangle;
    let plain = image::imageops::resize(&plain, width, height, f);
    let mark = image::imageops::resize(&mark, width, height, f);
    let marked = image::imageops::resize(&marked, width, height, f);
    let reduction = (sw as f32 / width as f32)
        .max(sh as f32 / height as f32)
        .max(1.0);
    let min_coverage = 0.45 / reduction;
    let q = |v: f32| (v * 255.0).round().clamp(0.0, 255.0) as u8;
    RgbImage::from_fn(width, height, |x, y| {
        let m = mark.get_pixel(x, y).0[0];
        if m >= min_coverage {
            Rgb(marked.get_pixel(x, y).0.map(|c| q(c / m)))
        } else {
            Rgb(plain.get_pixel(x, y).0.map(q))
        }
    })
}

/// The render's silhouettes in one view, what answers are registered to. Shapes
/// `[width · height]`, row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderSilhouettes {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `true` where the hair is the visible surface.
    pub hair: Vec<bool>,
    /// `true` where any surface (hair or body) is visible.
    pub scene: Vec<bool>,
}

impl RenderSilhouettes {
    /// From a G-buffer of hair ∪ body where face ids `< hair_faces` are hair.
    pub fn from_gbuffer(gbuffer: &GBuffer, hair_faces: usize) -> RenderSilhouettes {
        RenderSilhouettes {
            width: gbuffer.width,
            height: gbuffer.height,
            hair: gbuffer
                .face_id
                .iter()
                .map(|&f| f != NO_FACE && (f as usize) < hair_faces)
                .collect(),
            scene: gbuffer.face_id.iter().map(|&f| f != NO_FACE).collect(),
        }
    }
}

/// What registration did with an answer.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AnswerOutcome {
    /// Used as it is (already in place, or registration off / impossible).
    Kept,
    /// Warped onto the render, then used.
    Warped,
    /// Not used: blank, or it cannot be registered.
    Refused,
}

/// Which render silhouette an answer was registered to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RegistrationTarget {
    /// Not registered.
    None,
    /// The hair (a gray answer that blackened the body, as the prompt asks).
    Hair,
    /// Hair and body (overlays; a gray answer that kept the body).
    Scene,
}

/// The registration of one answer (for `report.json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Registration {
    /// What was done.
    pub outcome: AnswerOutcome,
    /// The silhouette matched.
    pub target: RegistrationTarget,
    /// How far the answer's silhouette was grown before the IoU: the inset of its outline,
    /// `−median dᵢ` (module docs; gray line art stops short of the hair's outline).
    ///
    /// # Units
    /// Camera pixels.
    pub growth_px: f32,
    /// Applied shift `t` of the answer's subject (see the module docs; zero when kept).
    ///
    /// # Units
    /// Camera pixels.
    pub shift_px: [f32; 2],
    /// Applied scale `s` of the answer's subject about the image centre (1 when kept).
    pub scale: f32,
    /// Silhouette IoU of the answer as given; `None` when not registered.
    pub iou_before: Option<f32>,
    /// Silhouette IoU after the applied warp (or of the best warp found, when refused).
    pub iou_after: Option<f32>,
    /// Outline residual of the answer as given (module docs); `None` when not registered.
    ///
    /// # Units
    /// Camera pixels.
    pub residual_before_px: Option<f32>,
    /// Outline residual after the applied warp (or of the best warp found, when refused).
    ///
    /// # Units
    /// Camera pixels.
    pub residual_after_px: Option<f32>,
    /// Why, in words.
    pub note: String,
}

impl Registration {
    fn kept(note: impl Into<String>) -> Registration {
        Registration {
            outcome: AnswerOutcome::Kept,
            target: RegistrationTarget::None,
            growth_px: 0.0,
            shift_px: [0.0, 0.0],
            scale: 1.0,
            iou_before: None,
            iou_after: None,
            residual_before_px: None,
            residual_after_px: None,
            note: note.into(),
        }
    }
}

/// What reading one answer of a views folder did (for `report.json`): its size, whether it was
/// resampled, and its [`Registration`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AnswerReport {
    /// The view's name.
    pub view: String,
    /// `gray`, `parting` or `constrained`.
    pub kind: String,
    /// The answer's file.
    pub file: String,
    /// The file's size `[width, height]` in pixels.
    pub size_in: [u32; 2],
    /// Whether it was resampled to the camera's size.
    pub resampled: bool,
    /// The registration.
    #[serde(flatten)]
    pub registration: Registration,
}

impl AnswerReport {
    /// One line for the warnings of a run, when the answer was moved or refused; `None` when
    /// it was used where it was.
    pub fn warning(&self) -> Option<String> {
        let name = Path::new(&self.file)
            .file_name()
            .map_or_else(|| self.file.clone(), |n| n.to_string_lossy().into_owned());
        let iou = |v: Option<f32>| v.map_or_else(|| "n/a".to_string(), |v| format!("{v:.3}"));
        match self.registration.outcome {
            AnswerOutcome::Kept => None,
            AnswerOutcome::Warped => Some(format!(
                "view {:?}: {name} was off the render and has been registered: shift ({:.1}, {:.1}) px, \
                 scale {:.3}, silhouette IoU {} → {}",
                self.view,
                self.registration.shift_px[0],
                self.registration.shift_px[1],
                self.registration.scale,
                iou(self.registration.iou_before),
                iou(self.registration.iou_after)
            )),
            AnswerOutcome::Refused => Some(format!(
                "view {:?}: {name} skipped (no evidence from it): {}",
                self.view, self.registration.note
            )),
        }
    }
}

/// An answer brought onto the render, or refused.
#[derive(Clone, Debug)]
pub struct Registered {
    /// The answer on the camera's pixels; `None` when refused.
    pub image: Option<DynamicImage>,
    /// What registration did.
    pub registration: Registration,
}

/// A single-channel grid of values (silhouettes in `[0, 1]`, signed distances) and the image centre in its own pixel
/// coordinates (pixel `(i, j)` at `(i, j)`).
#[derive(Clone, Debug)]
struct Grid {
    w: usize,
    h: usize,
    v: Vec<f32>,
    /// `c` of the warp in this grid's coordinates.
    centre: [f32; 2],
    /// Camera pixels per grid pixel.
    factor: f32,
}

impl Grid {
    fn full(w: u32, h: u32, v: Vec<f32>) -> Grid {
        Grid {
            w: w as usize,
            h: h as usize,
            v,
            centre: [(w as f32 - 1.0) / 2.0, (h as f32 - 1.0) / 2.0],
            factor: 1.0,
        }
    }

    /// Box-averages `f × f` blocks (partial blocks at the right/bottom average what they hold).
    fn reduce(&self, f: usize) -> Grid {
        if f <= 1 {
            return self.clone();
        }
        let (w, h) = (self.w.div_ceil(f), self.h.div_ceil(f));
        let mut sum = vec![0f32; w * h];
        let mut cnt = vec![0u32; w * h];
        for y in 0..self.h {
            for x in 0..self.w {
                let k = (y / f) * w + x / f;
                sum[k] += self.v[y * self.w + x];
                cnt[k] += 1;
            }
        }
        let v = sum
            .iter()
            .zip(&cnt)
            .map(|(s, &c)| if c > 0 { s / c as f32 } else { 0.0 })
            .collect();
        let off = (f as f32 - 1.0) / 2.0;
        Grid {
            w,
            h,
            v,
            centre: [
                (self.centre[0] - off) / f as f32,
                (self.centre[1] - off) / f as f32,
            ],
            factor: self.factor * f as f32,
        }
    }

    /// Bilinear sample at `(x, y)`, the grid continued beyond its edges by its edge pixels.
    fn bilinear(&self, x: f32, y: f32) -> f32 {
        let x = x.clamp(0.0, (self.w - 1) as f32);
        let y = y.clamp(0.0, (self.h - 1) as f32);
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let (x0, y0) = (x0 as usize, y0 as usize);
        let at = |xx: usize, yy: usize| self.v[yy.min(self.h - 1) * self.w + xx.min(self.w - 1)];
        let top = at(x0, y0) * (1.0 - fx) + at(x0 + 1, y0) * fx;
        let bottom = at(x0, y0 + 1) * (1.0 - fx) + at(x0 + 1, y0 + 1) * fx;
        top * (1.0 - fy) + bottom * fy
    }
}

/// A warp `q = c + s·(p − c) + t` (`t` in camera pixels) and its silhouette IoU.
#[derive(Clone, Copy, Debug)]
struct Warp {
    t: [f32; 2],
    s: f32,
    iou: f32,
}

/// Soft IoU of answer grid `a` warped by `(t, s)` (`t` in camera pixels) against target `r`
/// (same grid) over the whole frame; beyond its edges the answer continues as its edge pixels
/// (a subject cut by the frame stays cut).
fn iou(a: &Grid, r: &Grid, t: [f32; 2], s: f32) -> f32 {
    overlap(a, r, t, s).0
}

/// `(IoU, inside)` of answer `a` mapped by `(t, s)` onto target `r` (the same grid factor):
/// `inside` = |a ∩ r| / |a|, the share of the answer's silhouette on the target's (0 for an
/// empty answer).
fn overlap(a: &Grid, r: &Grid, t: [f32; 2], s: f32) -> (f32, f32) {
    let [cx, cy] = a.centre;
    let (tx, ty) = (t[0] / a.factor, t[1] / a.factor);
    let (mut inter, mut union, mut area) = (0f64, 0f64, 0f64);
    for y in 0..r.h {
        let qy = cy + s * (y as f32 - cy) + ty;
        let (mut row_i, mut row_u, mut row_a) = (0f32, 0f32, 0f32);
        for x in 0..r.w {
            let qx = cx + s * (x as f32 - cx) + tx;
            let av = a.bilinear(qx, qy);
            let rv = r.v[y * r.w + x];
            row_i += av.min(rv);
            row_u += av.max(rv);
            row_a += av;
        }
        inter += f64::from(row_i);
        union += f64::from(row_u);
        area += f64::from(row_a);
    }
    let share = |n: f64, d: f64| if d > 0.0 { (n / d) as f32 } else { 0.0 };
    (share(inter, union), share(inter, area))
}

/// The best `(t, s, IoU)` of an exhaustive search on the coarse grids (module docs).
fn coarse_search(a: &Grid, r: &Grid, max_shift: f32, lo: f32, hi: f32) -> Warp {
    let mut best = Warp {
        t: [0.0, 0.0],
        s: 1.0,
        iou: iou(a, r, [0.0, 0.0], 1.0),
    };
    let n_t = (max_shift / a.factor).floor() as i32;
    let n_lo = ((1.0 - lo) / COARSE_SCALE_STEP).floor() as i32;
    let n_hi = ((hi - 1.0) / COARSE_SCALE_STEP).floor() as i32;
    for ks in -n_lo..=n_hi {
        let s = 1.0 + ks as f32 * COARSE_SCALE_STEP;
        for ky in -n_t..=n_t {
            for kx in -n_t..=n_t {
                let t = [kx as f32 * a.factor, ky as f32 * a.factor];
                let v = iou(a, r, t, s);
                if v > best.iou {
                    best = Warp { t, s, iou: v };
                }
            }
        }
    }
    best
}

/// Pattern search maximising `objective(t, s)` from `start`, within the bounds: steps
/// `start_step` (camera pixels) and 0.01 in scale, halved whenever no neighbour improves,
/// until the shift step is below `min_step` camera pixels.
#[allow(clippy::too_many_arguments)] // private: the search's bounds and schedule
fn pattern_search(
    objective: impl Fn([f32; 2], f32) -> f32,
    start: ([f32; 2], f32),
    start_step: f32,
    min_step: f32,
    max_shift: f32,
    lo: f32,
    hi: f32,
) -> ([f32; 2], f32, f32) {
    let (mut t, mut s) = start;
    let mut best = objective(t, s);
    let mut dt = start_step.max(min_step);
    let mut ds = COARSE_SCALE_STEP * 0.5;
    while dt >= min_step {
        let mut moved = false;
        let candidates = [
            ([t[0] + dt, t[1]], s),
            ([t[0] - dt, t[1]], s),
            ([t[0], t[1] + dt], s),
            ([t[0], t[1] - dt], s),
            (t, s + ds),
            (t, s - ds),
        ];
        for (ct, cs) in candidates {
            if ct[0].abs() > max_shift || ct[1].abs() > max_shift || cs < lo || cs > hi {
                continue;
            }
            let v = objective(ct, cs);
            if v > best {
                best = v;
                t = ct;
                s = cs;
                moved = true;
            }
        }
        if !moved {
            dt *= 0.5;
            ds *= 0.5;
        }
    }
    (t, s, best)
}

/// Signed distance to the outline of a binary mask at every pixel: `d − ½` outside (`d` the
/// Euclidean distance to the nearest mask pixel), `½ − d` inside (`d` to the nearest pixel
/// outside), so the outline lies at 0 half-way between pixels. Row-major, camera pixels.
fn signed_distance(mask: &GrayImage) -> Vec<f32> {
    let (w, h) = mask.dimensions();
    let cap = f64::from(w + h);
    let to_mask = imageproc::distance_transform::euclidean_squared_distance_transform(mask);
    let inverse = GrayImage::from_fn(w, h, |x, y| {
        Luma([if mask.get_pixel(x, y).0[0] > 0 {
            0
        } else {
            255
        }])
    });
    let to_outside = imageproc::distance_transform::euclidean_squared_distance_transform(&inverse);
    mask.pixels()
        .zip(to_mask.pixels().zip(to_outside.pixels()))
        .map(|(m, (a, b))| {
            if m.0[0] > 0 {
                (0.5 - b.0[0].sqrt().min(cap)) as f32
            } else {
                (a.0[0].sqrt().min(cap) - 0.5) as f32
            }
        })
        .collect()
}

/// The outline points of a binary mask: centres of mask pixels with a 4-neighbour outside the
/// mask, not on the image border (a subject cut by the frame has no outline there).
fn outline_points(mask: &GrayImage) -> Vec<[f32; 2]> {
    let (w, h) = mask.dimensions();
    let on = |x: u32, y: u32| mask.get_pixel(x, y).0[0] > 0;
    let mut pts = Vec::new();
    for y in 1..h.saturating_sub(1) {
        for x in 1..w.saturating_sub(1) {
            if on(x, y) && (!on(x - 1, y) || !on(x + 1, y) || !on(x, y - 1) || !on(x, y + 1)) {
                pts.push([x as f32, y as f32]);
            }
        }
    }
    pts
}

/// The outline residual of a warp (module docs): the answer's outline points mapped into the
/// render, `p = c + (q − c − t)/s`, their signed distances `dᵢ` to the render's outline, and
/// `(median dᵢ, mean min(|dᵢ − median|, cap))`. A uniform inset of the answer's outline moves
/// the median only; misplacement and misscale spread the `dᵢ`.
struct Outline {
    points: Vec<[f32; 2]>,
    sd: Grid,
    back_points: Vec<[f32; 2]>,
    back_sd: Grid,
    cap: f32,
}

/// `(median, mean min(|dᵢ − median|, cap))` of `d`; `(0, cap)` when empty.
fn median_spread(mut d: Vec<f32>, cap: f32) -> (f32, f32) {
    if d.is_empty() {
        return (0.0, cap);
    }
    let mid = d.len() / 2;
    let (_, median, _) = d.select_nth_unstable_by(mid, f32::total_cmp);
    let median = *median;
    let spread = d.iter().map(|v| (v - median).abs().min(cap)).sum::<f32>() / d.len() as f32;
    (median, spread)
}

impl Outline {
    /// The outlines of the answer's silhouette `fg` and of the render's silhouette `render`
    /// (a grid of the camera's size; inside where it is above ½), deviations capped at `cap`.
    fn new(fg: &GrayImage, render: &Grid, cap: f32) -> Outline {
        let (w, h) = fg.dimensions();
        let render_mask = GrayImage::from_fn(w, h, |x, y| {
            Luma([if render.v[(y * w + x) as usize] > 0.5 {
                255
            } else {
                0
            }])
        });
        Outline {
            points: outline_points(fg),
            sd: Grid::full(w, h, signed_distance(&render_mask)),
            back_points: outline_points(&render_mask),
            back_sd: Grid::full(w, h, signed_distance(fg)),
            cap,
        }
    }

    fn residual(&self, t: [f32; 2], s: f32) -> (f32, f32) {
        let [cx, cy] = self.sd.centre;
        let d: Vec<f32> = self
            .points
            .iter()
            .map(|q| {
                let px = cx + (q[0] - cx - t[0]) / s;
                let py = cy + (q[1] - cy - t[1]) / s;
                self.sd.bilinear(px, py)
            })
            .collect();
        let (median, spread) = median_spread(d, self.cap);
        let e: Vec<f32> = self
            .back_points
            .iter()
            .map(|p| {
                let qx = cx + s * (p[0] - cx) + t[0];
                let qy = cy + s * (p[1] - cy) + t[1];
                self.back_sd.bilinear(qx, qy) / s
            })
            .collect();
        let (_, back) = median_spread(e, self.cap);
        (median, 0.5 * (spread + back))
    }
}

/// Per-channel median of `img` over the pixels where `scene` is `false`; `None` when there is
/// none.
fn background(img: &RgbImage, scene: &[bool]) -> Option<[u8; 3]> {
    let mut hist = [[0u32; 256]; 3];
    let mut n = 0u32;
    for (px, _) in img.pixels().zip(scene).filter(|(_, s)| !**s) {
        for c in 0..3 {
            hist[c][px.0[c] as usize] += 1;
        }
        n += 1;
    }
    if n == 0 {
        return None;
    }
    let median = |h: &[u32; 256]| {
        let mut acc = 0;
        for (v, &k) in h.iter().enumerate() {
            acc += k;
            if 2 * acc >= n {
                return v as u8;
            }
        }
        255
    };
    Some([median(&hist[0]), median(&hist[1]), median(&hist[2])])
}

/// The answer's foreground: pixels differing from `bg` by more than `level` in some channel
/// (255), closed with radius `close` pixels.
fn foreground(img: &RgbImage, bg: [u8; 3], level: f32, close: u8) -> GrayImage {
    let fg = GrayImage::from_fn(img.width(), img.height(), |x, y| {
        let px = img.get_pixel(x, y).0;
        let d = (0..3)
            .map(|c| (f32::from(px[c]) - f32::from(bg[c])).abs())
            .fold(0.0, f32::max);
        Luma([if d > level { 255 } else { 0 }])
    });
    if close > 0 {
        imageproc::morphology::close(&fg, Norm::LInf, close)
    } else {
        fg
    }
}

/// A binary image as a [`Grid`] of 0/1.
fn grid_of(img: &GrayImage) -> Grid {
    Grid::full(
        img.width(),
        img.height(),
        img.pixels()
            .map(|p| f32::from(u8::from(p.0[0] > 0)))
            .collect(),
    )
}

/// A refusal with its reason.
fn refused(note: String) -> Registered {
    Registered {
        image: None,
        registration: Registration {
            outcome: AnswerOutcome::Refused,
            ..Registration::kept(note)
        },
    }
}

/// Registers an answer of `kind` (already at the camera's size, e.g. from
/// [`resample_answer`]) to the render's silhouettes `target` (module docs, step 2).
///
/// An answer already in place is kept without the search (module docs, *In place*): the
/// target is the one of the higher IoU at the identity on the fine grid (for gray answers,
/// hair before whole subject on a tie), and when the outline residual there is below the least
/// gain `min_residual_gain_fraction · max(W, H)` and that pose is not refused (grown IoU ≥
/// the kind's minimum, residual ≤ `max_residual_fraction · max(W, H)`), the answer is
/// [`AnswerOutcome::Kept`] with the identity's IoU, residual and growth. The residual is ≥ 0,
/// so no warp could have lowered it by the least gain: the searched decision would be to keep
/// it too. Other answers go through the coarse search (which picks the target by its best
/// IoU) and both pattern searches.
///
/// Never fails on user data: a blank or unrelated answer is [`AnswerOutcome::Refused`] with
/// the reason; a size that differs from `target`'s is refused too (resample first).
pub fn register_answer(
    answer: &DynamicImage,
    kind: ViewImageKind,
    target: &RenderSilhouettes,
    opts: &AnswerOptions,
) -> Registered {
    let keep = |note: &str| Registered {
        image: Some(answer.clone()),
        registration: Registration::kept(note),
    };
    if opts.registration == RegistrationMode::Off || kind == ViewImageKind::Render {
        return keep("registration off");
    }
    let (w, h) = (target.width, target.height);
    let n = w as usize * h as usize;
    if (answer.width(), answer.height()) != (w, h)
        || target.hair.len() != n
        || target.scene.len() != n
    {
        return refused(format!(
            "answer is {}x{} but the render is {w}x{h}; resample it first",
            answer.width(),
            answer.height()
        ));
    }
    let rgb = answer.to_rgb8();
    let Some(bg) = background(&rgb, &target.scene) else {
        return keep("the render shows no background to register against; kept as given");
    };
    let px = |fraction: f32| (fraction * w.max(h) as f32).round().clamp(0.0, 255.0) as u8;
    let gray = kind == ViewImageKind::Gray;
    let fg = foreground(
        &rgb,
        bg,
        opts.foreground_level,
        if gray {
            px(opts.close_radius_fraction)
        } else {
            0
        },
    );
    let as_image = |m: &[bool]| {
        GrayImage::from_fn(w, h, |x, y| {
            Luma([u8::from(m[y as usize * w as usize + x as usize]) * 255])
        })
    };
    let renders: Vec<(RegistrationTarget, Grid)> = if gray {
        vec![
            (RegistrationTarget::Hair, grid_of(&as_image(&target.hair))),
            (RegistrationTarget::Scene, grid_of(&as_image(&target.scene))),
        ]
    } else {
        vec![(RegistrationTarget::Scene, grid_of(&as_image(&target.scene)))]
    };
    let area = fg.pixels().filter(|p| p.0[0] > 0).count() as f32;
    let min_target_area = renders
        .iter()
        .map(|(_, g)| g.v.iter().sum::<f32>())
        .fold(f32::INFINITY, f32::min);
    if min_target_area <= 0.0 {
        return keep("the render shows no surface in this view; kept as given");
    }
    if area < opts.blank_fraction * min_target_area {
        return refused(format!(
            "blank: {area:.0} foreground pixels, fewer than {:.0}% of the render's {min_target_area:.0}",
            opts.blank_fraction * 100.0,
        ));
    }
    let answer_grid = grid_of(&fg);
    let f_coarse = (w.max(h) / COARSE_WIDTH).max(1) as usize;
    let f_fine = (w.max(h) / FINE_WIDTH).max(1) as usize;
    let max_shift = opts.max_shift_fraction * w as f32;
    let (lo, hi) = (opts.min_scale, opts.max_scale);
    let cap = opts.residual_cap_fraction * w.max(h) as f32;
    let min_gain = opts.min_residual_gain_fraction * w.max(h) as f32;
    let max_residual = opts.max_residual_fraction * w.max(h) as f32;
    let min_iou = if gray {
        opts.min_iou_gray
    } else {
        opts.min_iou_overlay
    };
    // Why a pose of silhouette IoU `iou` (and share `inside` of the answer on the target) and
    // outline residual `residual` does not fit; `None` when it does.
    let misfit = |(iou, inside): (f32, f32), residual: f32| {
        if iou < min_iou && !(gray && inside >= opts.min_inside_gray) {
            Some(if gray {
                format!(
                    "silhouette IoU {iou:.3} < {min_iou:.3} and {:.0}% of it on the hair < {:.0}%",
                    100.0 * inside,
                    100.0 * opts.min_inside_gray
                )
            } else {
                format!("silhouette IoU {iou:.3} < {min_iou:.3}")
            })
        } else if residual > max_residual {
            Some(format!(
                "outline residual {residual:.2} px > {max_residual:.2} px"
            ))
        } else {
            None
        }
    };
    // The answer's outline inset at a pose of outline median `median` (line art stops short of
    // the hair's outline; an outline that matches has median −½, the outline pixels' centres),
    // undone by growing its silhouette before the IoU: the growth and the grown silhouette.
    let grow = |median: f32| {
        let growth_px = (-median - 0.5)
            .round()
            .clamp(0.0, f32::from(px(opts.max_growth_fraction))) as u8;
        let grown = if growth_px > 0 {
            Cow::Owned(grid_of(&imageproc::morphology::dilate(
                &fg,
                Norm::LInf,
                growth_px,
            )))
        } else {
            Cow::Borrowed(&answer_grid)
        };
        (growth_px, grown)
    };
    // The identity first: the target of the higher identity IoU on the fine grid. An answer
    // whose residual there is below the least gain is in place (the residual is ≥ 0: no warp
    // can lower it by that much), unless it does not fit there.
    let a_fine = answer_grid.reduce(f_fine);
    let mut at_identity: Option<(RegistrationTarget, &Grid, Grid, (f32, f32))> = None;
    for (target_kind, render) in &renders {
        let r_fine = render.reduce(f_fine);
        let v = overlap(&a_fine, &r_fine, [0.0, 0.0], 1.0);
        if at_identity.as_ref().is_none_or(|b| v.0 > b.3.0) {
            at_identity = Some((*target_kind, render, r_fine, v));
        }
    }
    let (identity_kind, identity_render, identity_fine, ungrown_overlap) =
        at_identity.expect("at least one target is tried");
    let identity_outline = Outline::new(&fg, identity_render, cap);
    let (identity_median, identity_residual) = identity_outline.residual([0.0, 0.0], 1.0);
    if identity_residual < min_gain {
        let (growth_px, grown) = grow(identity_median);
        let identity_overlap = match grown {
            Cow::Borrowed(_) => ungrown_overlap,
            Cow::Owned(g) => overlap(&g.reduce(f_fine), &identity_fine, [0.0, 0.0], 1.0),
        };
        let identity_iou = identity_overlap.0;
        if misfit(identity_overlap, identity_residual).is_none() {
            return Registered {
                image: Some(answer.clone()),
                registration: Registration {
                    outcome: AnswerOutcome::Kept,
                    target: identity_kind,
                    growth_px: f32::from(growth_px),
                    shift_px: [0.0, 0.0],
                    scale: 1.0,
                    iou_before: Some(identity_iou),
                    iou_after: Some(identity_iou),
                    residual_before_px: Some(identity_residual),
                    residual_after_px: Some(identity_residual),
                    note: format!(
                        "in place: the outline residual at the identity is {identity_residual:.2} px \
                         (< {min_gain:.2}, the least gain of a warp)"
                    ),
                },
            };
        }
    }
    // The target whose coarse IoU optimum is highest.
    let a_c = answer_grid.reduce(f_coarse);
    let mut best: Option<(RegistrationTarget, Grid, Warp)> = None;
    for (target_kind, render) in renders {
        let found = coarse_search(&a_c, &render.reduce(f_coarse), max_shift, lo, hi);
        if best.as_ref().is_none_or(|b| found.iou > b.2.iou) {
            best = Some((target_kind, render, found));
        }
    }
    let (target_kind, render, start) = best.expect("at least one target is searched");
    // Refinement on the outline residual, from the coarse optimum and from the identity.
    let outline = if target_kind == identity_kind {
        identity_outline
    } else {
        Outline::new(&fg, &render, cap)
    };
    let objective = |t: [f32; 2], s: f32| -outline.residual(t, s).1;
    let min_step = MIN_SHIFT_STEP * f_fine as f32;
    let search = |from: ([f32; 2], f32), step: f32| {
        pattern_search(objective, from, step, min_step, max_shift, lo, hi)
    };
    let from_coarse = search((start.t, start.s), 0.5 * a_c.factor);
    let from_identity = search(([0.0, 0.0], 1.0), 0.5 * a_c.factor);
    let (t, s, _) = if from_identity.2 > from_coarse.2 {
        from_identity
    } else {
        from_coarse
    };
    let (median, _) = outline.residual(t, s);
    let (growth_px, grown) = grow(median);
    let (a_f, r_f) = (grown.reduce(f_fine), render.reduce(f_fine));
    let before = iou(&a_f, &r_f, [0.0, 0.0], 1.0);
    let after_overlap = overlap(&a_f, &r_f, t, s);
    let after = after_overlap.0;
    let residual_before = outline.residual([0.0, 0.0], 1.0).1;
    let residual_after = outline.residual(t, s).1;
    let reg = |outcome, shift_px, scale, iou_after, residual_px, note: String| Registration {
        outcome,
        target: target_kind,
        growth_px: f32::from(growth_px),
        shift_px,
        scale,
        iou_before: Some(before),
        iou_after: Some(iou_after),
        residual_before_px: Some(residual_before),
        residual_after_px: Some(residual_px),
        note,
    };
    // Refused when even the best pose does not fit; else warped when that pose fits enough
    // better than the identity.
    if let Some(why) = misfit(after_overlap, residual_after) {
        return Registered {
            image: None,
            registration: reg(
                AnswerOutcome::Refused,
                t,
                s,
                after,
                residual_after,
                format!("cannot be registered to the render ({why}): unrelated content?"),
            ),
        };
    }
    if residual_before - residual_after < min_gain {
        return Registered {
            image: Some(answer.clone()),
            registration: reg(
                AnswerOutcome::Kept,
                [0.0, 0.0],
                1.0,
                before,
                residual_before,
                format!(
                    "in place: the best warp lowers the outline residual by {:.2} px (< {min_gain:.2})",
                    residual_before - residual_after
                ),
            ),
        };
    }
    let image = warp_answer(answer, kind, t, s, bg);
    Registered {
        image: Some(image),
        registration: reg(
            AnswerOutcome::Warped,
            t,
            s,
            after,
            residual_after,
            format!(
                "warped: shift ({:.1}, {:.1}) px, scale {:.3}",
                t[0], t[1], s
            ),
        ),
    }
}

/// Samples `answer` at `q(p) = c + s·(p − c) + t` for every render pixel `p`: bilinear for gray
/// answers (16-bit luma), nearest for overlays (their marks keep their colour); outside the
/// answer, its background colour `bg`.
pub fn warp_answer(
    answer: &DynamicImage,
    kind: ViewImageKind,
    t: [f32; 2],
    s: f32,
    bg: [u8; 3],
) -> DynamicImage {
    let (w, h) = (answer.width(), answer.height());
    let (cx, cy) = ((w as f32 - 1.0) / 2.0, (h as f32 - 1.0) / 2.0);
    let map = move |x: f32, y: f32| (cx + s * (x - cx) + t[0], cy + s * (y - cy) + t[1]);
    match kind {
        ViewImageKind::Gray => {
            let luma = |c: [u8; 3]| {
                let l =
                    0.2126 * f32::from(c[0]) + 0.7152 * f32::from(c[1]) + 0.0722 * f32::from(c[2]);
                (l * 257.0).round().clamp(0.0, 65535.0) as u16
            };
            DynamicImage::ImageLuma16(warp_with(
                &answer.to_luma16(),
                map,
                Interpolation::Bilinear,
                Border::Constant(Luma([luma(bg)])),
            ))
        }
        _ => DynamicImage::ImageRgb8(warp_with(
            &answer.to_rgb8(),
            map,
            Interpolation::Nearest,
            Border::Constant(Rgb(bg)),
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Camera;
    use glam::Affine3A;

    fn view(w: u32, h: u32) -> View {
        let cam = Camera::new(
            w,
            h,
            w as f32,
            w as f32,
            w as f32 / 2.0,
            h as f32 / 2.0,
            Affine3A::IDENTITY,
        )
        .expect("valid camera");
        View::new("front", cam)
    }

    #[test]
    fn aspect_ratio_is_checked_with_rounding_and_names_view_and_file() {
        let v = view(256, 192);
        let f = Path::new("views/front.gray.png");
        assert!(!check_answer_size(&v, f, (256, 192), 0.01).expect("same size"));
        assert!(check_answer_size(&v, f, (1024, 768), 0.01).expect("4x"));
        // 1000 × 750 is exact; 1001 × 750 rounds; 1030 × 768 is 0.6 % off.
        assert!(check_answer_size(&v, f, (1001, 750), 0.0).expect("rounding"));
        assert!(check_answer_size(&v, f, (1030, 768), 0.01).expect("within 1 %"));
        let e = check_answer_size(&v, f, (1024, 1024), 0.01).expect_err("square for 4:3");
        let msg = e.to_string();
        assert!(
            matches!(e, RenderError::AspectRatio { .. })
                && msg.contains("front")
                && msg.contains("front.gray.png")
                && msg.contains("1024x1024")
                && msg.contains("256x192"),
            "{msg}"
        );
        assert!(check_answer_size(&v, f, (0, 0), 0.01).is_err());
    }

    #[test]
    fn one_pixel_ridge_at_4x_survives_downsampling() {
        // A 1-px bright line on black at 1024², drawn at x = 501 (not on a block boundary).
        let src = GrayImage::from_fn(1024, 1024, |x, _| Luma([if x == 501 { 255 } else { 0 }]));
        let out = resample_answer(
            &DynamicImage::ImageLuma8(src),
            ViewImageKind::Gray,
            256,
            256,
            &AnswerOptions::default(),
        );
        let DynamicImage::ImageLuma16(out) = out else {
            panic!("gray answers resample to 16-bit luma")
        };
        let row: Vec<f32> = (0..256)
            .map(|x| f32::from(out.get_pixel(x, 128).0[0]) / 257.0)
            .collect();
        let (peak_x, peak) = row
            .iter()
            .copied()
            .enumerate()
            .fold((0, 0.0), |b, (i, v)| if v > b.1 { (i, v) } else { b });
        // 501 / 4 = 125.25: the ridge is at column 125, a quarter of the line's contrast (its
        // area), with nothing two columns away.
        assert_eq!(peak_x, 125, "{:?}", &row[120..131]);
        assert!(peak >= 40.0, "peak {peak} levels");
        assert!(row[123] < 1.0 && row[127] < 1.0, "{:?}", &row[120..131]);
    }

    #[test]
    fn thin_marks_keep_their_colour_and_blobs_their_area() {
        // Grey render on white, a 1-px red line and a 100 × 60 px blue block at 4×.
        let src = RgbImage::from_fn(1024, 1024, |x, y| {
            if x == 402 && (100..900).contains(&y) {
                Rgb([255, 0, 0])
            } else if (600..700).contains(&x) && (300..360).contains(&y) {
                Rgb([0, 0, 255])
            } else if (200..800).contains(&x) {
                Rgb([150, 150, 150])
            } else {
                Rgb([255, 255, 255])
            }
        });
        let out = resample_answer(
            &DynamicImage::ImageRgb8(src),
            ViewImageKind::Parting,
            256,
            256,
            &AnswerOptions::default(),
        )
        .to_rgb8();
        for y in 30..220 {
            let reds: Vec<u32> = (0..256)
                .filter(|&x| {
                    let p = out.get_pixel(x, y).0;
                    p[0] >= 250 && p[1] <= 5 && p[2] <= 5
                })
                .collect();
            assert_eq!(reds, vec![100], "row {y}");
        }
        let blue = out
            .pixels()
            .filter(|p| p.0[2] >= 250 && p.0[0] <= 5 && p.0[1] <= 5)
            .count();
        // 25 × 15 = 375 px; marks grow by at most one output pixel per side.
        assert!((375..=27 * 17).contains(&blue), "{blue}");
        // Away from marks: the plain resampled render.
        assert_eq!(out.get_pixel(128, 10).0, [150, 150, 150]);
        assert_eq!(out.get_pixel(10, 10).0, [255, 255, 255]);
    }

    /// Silhouettes of a synthetic view: an elliptic "hair" cap over a "body" block.
    fn synthetic_target(w: u32) -> RenderSilhouettes {
        let f = w as f32 / 256.0;
        let hair = |x: f32, y: f32| {
            let (dx, dy) = ((x - 128.0 * f) / (70.0 * f), (y - 100.0 * f) / (60.0 * f));
            dx * dx + dy * dy <= 1.0 && !(y > 110.0 * f && (x - 128.0 * f).abs() < 35.0 * f)
        };
        let body = |x: f32, y: f32| {
            let (dx, dy) = ((x - 128.0 * f) / (40.0 * f), (y - 115.0 * f) / (45.0 * f));
            dx * dx + dy * dy <= 1.0 || (y > 170.0 * f && (x - 128.0 * f).abs() < 90.0 * f)
        };
        let n = (w * w) as usize;
        let mut t = RenderSilhouettes {
            width: w,
            height: w,
            hair: vec![false; n],
            scene: vec![false; n],
        };
        for y in 0..w {
            for x in 0..w {
                let (fx, fy) = (x as f32 + 0.5, y as f32 + 0.5);
                let i = (y * w + x) as usize;
                t.hair[i] = hair(fx, fy);
                t.scene[i] = t.hair[i] || body(fx, fy);
            }
        }
        t
    }

    /// A gray answer: bright strokes inside the hair, black elsewhere.
    fn strokes(t: &RenderSilhouettes) -> DynamicImage {
        DynamicImage::ImageLuma8(GrayImage::from_fn(t.width, t.height, |x, y| {
            let i = (y * t.width + x) as usize;
            let on = t.hair[i] && (x + 2 * y / 3) % 5 < 2;
            Luma([if on { 230 } else { 0 }])
        }))
    }

    /// `img` with its subject moved: answer pixel `q = c + s·(p − c) + t` shows render pixel `p`.
    fn moved(
        img: &DynamicImage,
        kind: ViewImageKind,
        t: [f32; 2],
        s: f32,
        bg: [u8; 3],
    ) -> DynamicImage {
        warp_answer(img, kind, [-t[0] / s, -t[1] / s], 1.0 / s, bg)
    }

    #[test]
    fn shifted_scaled_gray_answer_is_registered_and_one_in_place_kept_bit_for_bit() {
        let t = synthetic_target(256);
        let g = strokes(&t);
        let opts = AnswerOptions::default();
        let kept = register_answer(&g, ViewImageKind::Gray, &t, &opts);
        assert_eq!(
            kept.registration.outcome,
            AnswerOutcome::Kept,
            "{:?}",
            kept.registration
        );
        assert_eq!(kept.registration.target, RegistrationTarget::Hair);
        assert_eq!(
            kept.image.as_ref().map(DynamicImage::as_bytes),
            Some(g.as_bytes())
        );
        let m = moved(&g, ViewImageKind::Gray, [7.0, -5.0], 1.05, [0, 0, 0]);
        let r = register_answer(&m, ViewImageKind::Gray, &t, &opts);
        let reg = &r.registration;
        assert_eq!(reg.outcome, AnswerOutcome::Warped, "{reg:?}");
        assert!(
            (reg.shift_px[0] - 7.0).abs() < 1.0 && (reg.shift_px[1] + 5.0).abs() < 1.0,
            "{reg:?}"
        );
        // Measured: (7.0, −5.75) px, 1.041: within 1 px at the outline (radius ≈ 70 px).
        assert!((reg.scale - 1.05).abs() < 0.012, "{reg:?}");
        let (before, after) = (reg.iou_before.unwrap_or(0.0), reg.iou_after.unwrap_or(0.0));
        assert!(before < 0.85 && after > 0.95, "{reg:?}");
    }

    #[test]
    fn overlay_answers_register_on_the_whole_subject() {
        let t = synthetic_target(256);
        let render = DynamicImage::ImageRgb8(RgbImage::from_fn(256, 256, |x, y| {
            let i = (y * 256 + x) as usize;
            if t.hair[i] {
                Rgb([170, 170, 170])
            } else if t.scene[i] {
                Rgb([120, 120, 120])
            } else {
                Rgb([255, 255, 255])
            }
        }));
        let opts = AnswerOptions::default();
        let m = moved(
            &render,
            ViewImageKind::Constrained,
            [-6.0, 4.0],
            0.95,
            [255; 3],
        );
        let r = register_answer(&m, ViewImageKind::Constrained, &t, &opts);
        let reg = &r.registration;
        assert_eq!(reg.outcome, AnswerOutcome::Warped, "{reg:?}");
        assert_eq!(reg.target, RegistrationTarget::Scene);
        assert!(
            (reg.shift_px[0] + 6.0).abs() < 0.5 && (reg.shift_px[1] - 4.0).abs() < 0.5,
            "{reg:?}"
        );
        assert!((reg.scale - 0.95).abs() < 0.006, "{reg:?}");
    }

    /// An overlay answer that is the render of `t` itself: grey hair and body on white.
    fn overlay_render(t: &RenderSilhouettes) -> DynamicImage {
        DynamicImage::ImageRgb8(RgbImage::from_fn(t.width, t.height, |x, y| {
            let i = (y * t.width + x) as usize;
            if t.hair[i] {
                Rgb([170, 170, 170])
            } else if t.scene[i] {
                Rgb([120, 120, 120])
            } else {
                Rgb([255, 255, 255])
            }
        }))
    }

    #[test]
    fn answers_in_place_are_kept_at_the_identity_without_the_search() {
        let t = synthetic_target(256);
        let opts = AnswerOptions::default();
        let min_gain = opts.min_residual_gain_fraction * 256.0;
        for (answer, kind, target) in [
            (
                overlay_render(&t),
                ViewImageKind::Constrained,
                RegistrationTarget::Scene,
            ),
            (strokes(&t), ViewImageKind::Gray, RegistrationTarget::Hair),
        ] {
            let r = register_answer(&answer, kind, &t, &opts);
            let reg = &r.registration;
            assert_eq!(reg.outcome, AnswerOutcome::Kept, "{kind:?}: {reg:?}");
            assert!(
                reg.note.contains("in place") && reg.note.contains("at the identity"),
                "{kind:?}: {reg:?}"
            );
            assert_eq!(reg.target, target, "{reg:?}");
            assert_eq!((reg.shift_px, reg.scale), ([0.0, 0.0], 1.0), "{reg:?}");
            let residual = reg.residual_before_px.unwrap_or(f32::NAN);
            assert!(residual < min_gain, "{reg:?}");
            assert_eq!(reg.residual_after_px, reg.residual_before_px, "{reg:?}");
            assert_eq!(reg.iou_after, reg.iou_before, "{reg:?}");
            assert_eq!(
                r.image.as_ref().map(DynamicImage::as_bytes),
                Some(answer.as_bytes())
            );
            // With a least gain below that residual the search runs, and it keeps the answer
            // with the same identity IoU, residual, growth and target (an exact copy has
            // residual 0: no least gain is below it).
            let searched = register_answer(
                &answer,
                kind,
                &t,
                &opts
                    .clone()
                    .with_min_residual_gain_fraction(0.5 * residual / 256.0),
            );
            let s = &searched.registration;
            if residual > 0.0 {
                assert_eq!(s.outcome, AnswerOutcome::Kept, "{s:?}");
                assert!(s.note.contains("the best warp lowers"), "{s:?}");
                assert_eq!(
                    (s.target, s.growth_px, s.iou_before, s.residual_before_px),
                    (
                        reg.target,
                        reg.growth_px,
                        reg.iou_before,
                        reg.residual_before_px
                    ),
                    "{s:?} vs {reg:?}"
                );
            }
        }
    }

    #[test]
    fn answers_shifted_by_6_px_are_still_warped() {
        let t = synthetic_target(256);
        let opts = AnswerOptions::default();
        for (answer, kind, bg) in [
            (overlay_render(&t), ViewImageKind::Parting, [255; 3]),
            (strokes(&t), ViewImageKind::Gray, [0; 3]),
        ] {
            let m = moved(&answer, kind, [6.0, 0.0], 1.0, bg);
            let r = register_answer(&m, kind, &t, &opts);
            let reg = &r.registration;
            assert_eq!(reg.outcome, AnswerOutcome::Warped, "{kind:?}: {reg:?}");
            assert!(reg.note.starts_with("warped"), "{reg:?}");
            assert!(
                (reg.shift_px[0] - 6.0).abs() < 1.0 && reg.shift_px[1].abs() < 1.0,
                "{kind:?}: {reg:?}"
            );
            assert!((reg.scale - 1.0).abs() < 0.01, "{kind:?}: {reg:?}");
        }
    }

    /// Line art that leaves the top half of the hair out (strands seen end-on on a crown) has a
    /// silhouette IoU far below `min_iou_gray`, but every stroke lies on the hair: in place, it
    /// is kept; with `min_inside_gray` above its share it is refused, naming both numbers.
    #[test]
    fn sparse_line_art_on_the_hair_is_kept() {
        let t = synthetic_target(256);
        let half = match strokes(&t) {
            DynamicImage::ImageLuma8(mut g) => {
                for (_, y, p) in g.enumerate_pixels_mut() {
                    if y < 100 {
                        p.0[0] = 0;
                    }
                }
                DynamicImage::ImageLuma8(g)
            }
            _ => unreachable!("strokes are Luma8"),
        };
        let opts = AnswerOptions::default();
        let r = register_answer(&half, ViewImageKind::Gray, &t, &opts);
        let iou = r.registration.iou_after.expect("iou");
        assert!(iou < opts.min_iou_gray, "{:?}", r.registration);
        assert_eq!(
            r.registration.outcome,
            AnswerOutcome::Kept,
            "{:?}",
            r.registration
        );
        let strict = opts.clone().with_min_inside_gray(1.0);
        let r = register_answer(&half, ViewImageKind::Gray, &t, &strict);
        assert_eq!(
            r.registration.outcome,
            AnswerOutcome::Refused,
            "{:?}",
            r.registration
        );
        assert!(
            r.registration.note.contains("on the hair"),
            "{}",
            r.registration.note
        );
    }

    #[test]
    fn blank_and_unrelated_answers_are_refused_with_the_reason() {
        let t = synthetic_target(256);
        let opts = AnswerOptions::default();
        let blank = DynamicImage::ImageLuma8(GrayImage::new(256, 256));
        let r = register_answer(&blank, ViewImageKind::Gray, &t, &opts);
        assert_eq!(r.registration.outcome, AnswerOutcome::Refused);
        assert!(r.image.is_none() && r.registration.note.contains("blank"));
        // A tall bar at the side: nothing like the hair or the subject.
        let bar = DynamicImage::ImageLuma8(GrayImage::from_fn(256, 256, |x, _| {
            Luma([if (10..60).contains(&x) { 200 } else { 0 }])
        }));
        let r = register_answer(&bar, ViewImageKind::Gray, &t, &opts);
        assert_eq!(
            r.registration.outcome,
            AnswerOutcome::Refused,
            "{:?}",
            r.registration
        );
        assert!(r.registration.note.contains("cannot be registered"));
        // Registration off: taken as it is.
        let off = opts.clone().with_registration(RegistrationMode::Off);
        let r = register_answer(&bar, ViewImageKind::Gray, &t, &off);
        assert_eq!(r.registration.outcome, AnswerOutcome::Kept);
    }

    #[test]
    fn options_validate_and_round_trip() {
        let o = AnswerOptions::default();
        o.validate().expect("defaults are valid");
        let json = serde_json::to_string(&o).expect("serialise");
        let back: AnswerOptions = serde_json::from_str(&json).expect("deserialise");
        assert_eq!(back, o);
        let partial: AnswerOptions =
            serde_json::from_str(r#"{"min_iou_gray":0.5}"#).expect("partial");
        assert_eq!(partial.min_iou_gray, 0.5);
        assert!(o.clone().with_min_scale(1.2).validate().is_err());
        assert!(o.clone().with_min_iou_gray(f32::NAN).validate().is_err());
    }
}
