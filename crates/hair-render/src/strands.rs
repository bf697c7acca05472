//! The strand (polyline) rasterizer: anti-aliased lines with width and a depth test, shaded by
//! tangent (Kajiya–Kay) or coloured by orientation; also the silhouette and the 2D orientation
//! map used by the metrics.
//!
//! Strands are generic input ([`Strands`]: points + CSR offsets, the layout of `hair-groom`'s
//! `Groom`), so this crate does not depend on `hair-groom`.
//!
//! # Method
//! Each segment `(a, b)` (points `i`, `i + 1` of one strand) is projected; every pixel centre `q`
//! within `r + 1` pixels of the projected segment (found row by row from the segment's strip)
//! gets coverage `c = clamp(r + ½ − dist(q, ab), 0, 1)` (a box-filtered capsule of half-width `r`;
//! lines thinner than one pixel are drawn one pixel wide with `c` scaled by the width) and the
//! depth `z` of the closest point of the segment (perspective-correct: `1/z` is linear along the
//! projected segment). Fragments behind the optional occluder depth buffer are dropped. Per
//! pixel, the fragment with the largest `1/z` wins (ties: the smallest segment id) and a `max`
//! keeps the largest coverage.
//! Segments are first binned into 64×64 tiles, and each tile is drawn by one thread into
//! tile-local buffers (the fragment traffic stays in cache; segments in increasing id order, so
//! the result does not depend on thread timing). Pixels are evaluated 4 at a time with SIMD lanes
//! (glam `Vec4`), branch-free: a narrow segment box is swept as one or two 4-pixel blocks per
//! row, a wide one along its per-row strip. A resolve pass
//! shades the nearest segment at each pixel: `colour` (linear) and `alpha` = max coverage;
//! composite with `alpha · colour + (1 − alpha) · background`.
//!
//! # Kajiya–Kay
//! With unit tangent `T`, light `L`, view `V` (camera space) and `H = (L + V)/‖L + V‖`:
//! `diffuse = √(1 − (T·L)²)`, `specular = √(1 − (T·H)²)^p`, and
//! `colour = base · (0.15 + 0.75 · diffuse) + k_s · specular` (diffuse mixes the key light, 0.6, and
//! the headlight `L = V`, 0.4), with a per-strand
//! brightness variation (±20 %, hash of the strand index) so neighbouring strands stay distinguishable.
//!
//! # Hair model
//! [`StrandShading::Hair`], the previews' shading ([`HairLighting`]), with the base colour
//! from the strands' own per-point colours when they have them ([`Strands::with_colors`]):
//! `base · (ambient + key · sin(T, L) + fill · sin(T, V))` (Kajiya–Kay diffuse under a key
//! light above the camera and a fill at the camera) plus two highlights on Kajiya–Kay cones,
//! `cos(θ_L + θ_V − 2α)^p` with `θ = asin(T·L)`, `asin(T·V)` the longitudinal angles: a white
//! primary shifted by `α = −shift` toward the root and a wider secondary tinted by the base
//! colour shifted by `1.5·shift` toward the tip (the R and TRT lobes of Marschner et al.,
//! without their azimuthal terms). After the resolve, each pixel is darkened by
//! `max(darkest, exp(−Δ / depth_darkening_m))`, `Δ` its depth behind the front-most hair within
//! `front_window_m` around it: strands seen through gaps of the outer layer, and hair curving
//! away toward the silhouette, get darker, a cheap stand-in for self-shadowing.

use glam::{Vec2, Vec3, Vec4};
use image::RgbImage;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::camera::Camera;
use crate::error::RenderError;
use crate::procedural::unit_hash;
use crate::shade::linear_to_srgb8;

/// Segment id of a pixel that no strand covers.
pub const NO_SEGMENT: u32 = u32::MAX;

/// A borrowed set of strands in CSR form: strand `s` is `points[offsets[s]..offsets[s + 1]]`.
///
/// # Units
/// Points in metres (world frame).
#[derive(Clone, Copy, Debug)]
pub struct Strands<'a> {
    points: &'a [Vec3],
    offsets: &'a [usize],
    colors: Option<&'a [Vec3]>,
}

impl<'a> Strands<'a> {
    /// Validates and wraps: `offsets` starts at 0, never decreases, ends at `points.len()`;
    /// every point is finite; fewer than `u32::MAX` points.
    pub fn new(points: &'a [Vec3], offsets: &'a [usize]) -> Result<Strands<'a>, RenderError> {
        let bad = |reason: String| Err(RenderError::InvalidStrands { reason });
        if offsets.first() != Some(&0) {
            return bad(
                "offsets must start with 0 (CSR: strand s is points[offsets[s]..offsets[s+1]])"
                    .into(),
            );
        }
        if let Some(k) = offsets.windows(2).position(|w| w[1] < w[0]) {
            return bad(format!(
                "offsets decrease at strand {k}: {} > {}",
                offsets[k],
                offsets[k + 1]
            ));
        }
        if *offsets.last().expect("non-empty") != points.len() {
            return bad(format!(
                "the last offset is {} but there are {} points",
                offsets.last().expect("non-empty"),
                points.len()
            ));
        }
        if points.len() >= u32::MAX as usize {
            return bad(format!(
                "{} points; at most 2^32 − 2 are supported",
                points.len()
            ));
        }
        if let Some(i) = points.par_iter().position_any(|p| !p.is_finite()) {
            return bad(format!("point {i} is not finite: {:?}", points[i]));
        }
        Ok(Strands {
            points,
            offsets,
            colors: None,
        })
    }

    /// The same strands with a colour per point (linear RGB, e.g. a groom's root-to-tip
    /// colours): the colour-based shadings ([`StrandShading::Hair`], [`StrandShading::KajiyaKay`],
    /// [`StrandShading::Flat`]) use them instead of [`StrandOptions::color`]. Errors: not one
    /// colour per point, or a colour that is not finite.
    pub fn with_colors(self, colors: &'a [Vec3]) -> Result<Strands<'a>, RenderError> {
        if colors.len() != self.points.len() {
            return Err(RenderError::InvalidStrands {
                reason: format!(
                    "{} colours for {} points (one per point)",
                    colors.len(),
                    self.points.len()
                ),
            });
        }
        if let Some(i) = colors.iter().position(|c| !c.is_finite()) {
            return Err(RenderError::InvalidStrands {
                reason: format!("colour {i} is not finite: {:?}", colors[i]),
            });
        }
        Ok(Strands {
            colors: Some(colors),
            ..self
        })
    }

    /// The points.
    pub fn points(&self) -> &'a [Vec3] {
        self.points
    }
    /// The per-point colours, linear RGB, when given ([`Strands::with_colors`]).
    pub fn colors(&self) -> Option<&'a [Vec3]> {
        self.colors
    }
    /// The CSR offsets, shape `[strand_count + 1]`.
    pub fn offsets(&self) -> &'a [usize] {
        self.offsets
    }
    /// Number of strands.
    pub fn strand_count(&self) -> usize {
        self.offsets.len() - 1
    }
    /// The strand that owns point `i`.
    pub fn strand_of_point(&self, i: usize) -> usize {
        self.offsets.partition_point(|&o| o <= i) - 1
    }
}

/// Strand width.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum StrandWidth {
    /// Constant width on screen.
    ///
    /// # Units
    /// Pixels.
    Pixels(f32),
    /// Physical width, projected per segment (`fx · w / z`).
    ///
    /// # Units
    /// Metres.
    Metres(f32),
}

/// How strands are coloured.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum StrandShading {
    /// Kajiya–Kay hair shading of [`StrandOptions::color`] (see the module docs).
    #[default]
    KajiyaKay,
    /// The preview's hair model ([`HairLighting`] in [`StrandOptions::lighting`]): Kajiya–Kay
    /// diffuse, a primary and a tinted secondary highlight on shifted cones, and depth
    /// darkening below the front-most hair (see the module docs).
    Hair,
    /// Debug, unoriented: RGB = `|t|` of the world tangent (x → red, y → green, z → blue).
    TangentAbs,
    /// Debug, oriented (root → tip): RGB = `0.5 + 0.5·t` of the world tangent.
    Oriented,
    /// Unlit [`StrandOptions::color`].
    Flat,
}

/// Default strand width: one pixel.
pub const DEFAULT_STRAND_WIDTH: StrandWidth = StrandWidth::Pixels(1.0);
/// Default base colour of strands (a mid brown, linear RGB).
pub const DEFAULT_STRAND_COLOR: [f32; 3] = [0.30, 0.18, 0.09];
/// Default relative depth bias of the occluder test: a fragment at `z` is hidden when
/// `z > z_occluder · (1 + bias)` (roots sit on the scalp without flickering).
pub const DEFAULT_DEPTH_BIAS: f32 = 2e-3;
/// Default Kajiya–Kay specular exponent.
pub const DEFAULT_SPECULAR_EXPONENT: f32 = 40.0;

/// Options of [`rasterize_strands`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
#[serde(default)]
pub struct StrandOptions {
    /// Width (see [`DEFAULT_STRAND_WIDTH`]).
    pub width: StrandWidth,
    /// Colouring.
    pub shading: StrandShading,
    /// Base colour, linear RGB (see [`DEFAULT_STRAND_COLOR`]).
    pub color: [f32; 3],
    /// Relative occluder depth bias (see [`DEFAULT_DEPTH_BIAS`]).
    pub depth_bias: f32,
    /// Kajiya–Kay specular exponent `p`.
    pub specular_exponent: f32,
    /// Kajiya–Kay specular weight `k_s`.
    pub specular: f32,
    /// Near-plane distance, metres.
    pub near: f32,
    /// Lighting of [`StrandShading::Hair`].
    pub lighting: HairLighting,
}

impl Default for StrandOptions {
    fn default() -> Self {
        StrandOptions {
            width: DEFAULT_STRAND_WIDTH,
            shading: StrandShading::KajiyaKay,
            color: DEFAULT_STRAND_COLOR,
            depth_bias: DEFAULT_DEPTH_BIAS,
            specular_exponent: DEFAULT_SPECULAR_EXPONENT,
            specular: 0.2,
            near: crate::raster::DEFAULT_NEAR,
            lighting: HairLighting::default(),
        }
    }
}

impl StrandOptions {
    /// Sets [`StrandOptions::width`].
    pub fn with_width(mut self, width: StrandWidth) -> Self {
        self.width = width;
        self
    }
    /// Sets [`StrandOptions::shading`].
    pub fn with_shading(mut self, shading: StrandShading) -> Self {
        self.shading = shading;
        self
    }
    /// Sets [`StrandOptions::color`].
    pub fn with_color(mut self, color: [f32; 3]) -> Self {
        self.color = color;
        self
    }
    /// Sets [`StrandOptions::depth_bias`].
    pub fn with_depth_bias(mut self, bias: f32) -> Self {
        self.depth_bias = bias;
        self
    }
    /// Sets [`StrandOptions::lighting`].
    pub fn with_lighting(mut self, lighting: HairLighting) -> Self {
        self.lighting = lighting;
        self
    }
}

/// Default key-light direction of [`HairLighting`] in camera space (x right, y down, z
/// forward), pointing from the hair toward the light: above the camera and to its left, in
/// front of the subject.
pub const DEFAULT_HAIR_KEY_DIRECTION: [f32; 3] = [-0.35, -0.75, -0.55];
/// Default cuticle tilt of [`HairLighting`]: the primary highlight's cone is shifted by
/// `−shift` toward the root, the secondary's by `+1.5·shift` toward the tip (hair cuticle scales
/// tilt 2–4°; a preview exaggerates them so the two highlights separate).
///
/// # Units
/// Degrees.
pub const DEFAULT_HIGHLIGHT_SHIFT_DEG: f32 = 4.0;
/// Default depth-darkening length of [`HairLighting`]: hair `Δ` behind the front-most hair
/// around it is darkened by `exp(−Δ / length)`.
///
/// # Units
/// Metres.
pub const DEFAULT_DEPTH_DARKENING_M: f32 = 0.02;
/// Default lateral radius of the window the front-most hair is looked for in.
///
/// # Units
/// Metres.
pub const DEFAULT_FRONT_WINDOW_M: f32 = 0.008;
/// Default floor of the depth-darkening factor. Where a lock lies centimetres in front of
/// the hair beside it (a ponytail over the back of the head), the window's front-most depth is
/// the lock's, and without a floor the hair along its edges turns black (`exp(−3)` at 6 cm): a
/// hard outline, not a shadow. At 0.5 it reads as the lock's contact shadow.
pub const DEFAULT_DARKEST: f32 = 0.5;

/// The hair model of [`StrandShading::Hair`] (see the module docs, "Hair model"). Directions in
/// camera space; weights are linear-light factors.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
#[serde(default)]
pub struct HairLighting {
    /// Key-light direction, toward the light (normalised on use; see
    /// [`DEFAULT_HAIR_KEY_DIRECTION`]).
    pub key_direction: [f32; 3],
    /// Diffuse weight of the key light.
    pub key: f32,
    /// Diffuse weight of a fill light at the camera (`L = V`).
    pub fill: f32,
    /// Ambient weight.
    pub ambient: f32,
    /// Weight of the primary (white) highlight.
    pub primary: f32,
    /// Exponent of the primary highlight.
    pub primary_exponent: f32,
    /// Weight of the secondary highlight (tinted by the hair colour).
    pub secondary: f32,
    /// Exponent of the secondary highlight (smaller: wider).
    pub secondary_exponent: f32,
    /// Cuticle tilt in degrees (see [`DEFAULT_HIGHLIGHT_SHIFT_DEG`]).
    pub shift_deg: f32,
    /// Depth-darkening length in metres (see [`DEFAULT_DEPTH_DARKENING_M`]); 0 turns it off.
    pub depth_darkening_m: f32,
    /// Lateral radius of the front-most-hair window in metres (see
    /// [`DEFAULT_FRONT_WINDOW_M`]).
    pub front_window_m: f32,
    /// The darkest depth-darkening factor (see [`DEFAULT_DARKEST`]).
    pub darkest: f32,
    /// Per-strand brightness variation: each strand's colour is scaled by a factor in
    /// `[1 − v, 1 + v]` (a hash of its index), so neighbouring strands stay distinguishable.
    pub variation: f32,
}

impl Default for HairLighting {
    fn default() -> Self {
        HairLighting {
            key_direction: DEFAULT_HAIR_KEY_DIRECTION,
            key: 0.75,
            fill: 0.35,
            ambient: 0.12,
            primary: 0.16,
            primary_exponent: 60.0,
            secondary: 0.4,
            secondary_exponent: 20.0,
            shift_deg: DEFAULT_HIGHLIGHT_SHIFT_DEG,
            depth_darkening_m: DEFAULT_DEPTH_DARKENING_M,
            front_window_m: DEFAULT_FRONT_WINDOW_M,
            darkest: DEFAULT_DARKEST,
            variation: 0.12,
        }
    }
}

/// Kajiya–Kay diffuse term of a strand with unit tangent `t` under unit light `l`:
/// `sin(t, l) = √(1 − (t·l)²)` (1 when the light is perpendicular to the strand, 0 along it).
pub fn kajiya_kay_diffuse(t: Vec3, l: Vec3) -> f32 {
    let tl = t.dot(l).clamp(-1.0, 1.0);
    (1.0 - tl * tl).max(0.0).sqrt()
}

/// Kajiya–Kay specular term on a shifted cone: with the longitudinal angles
/// `θ_l = asin(t·l)`, `θ_v = asin(t·v)` (from the plane normal to the unit tangent `t`; `l`,
/// `v` unit vectors toward the light and the eye), `max(0, cos(θ_l + θ_v − 2·shift))^exponent`.
/// With `shift = 0` it is Kajiya–Kay's highlight: 1 on the mirror cone `t·l = −t·v`, i.e.
/// where the half vector `h = (l + v)/‖l + v‖` is normal to the strand. A positive `shift`
/// (radians) moves the cone toward the tip (`+t`).
pub fn kajiya_kay_specular(t: Vec3, l: Vec3, v: Vec3, exponent: f32, shift: f32) -> f32 {
    let (a, b) = (t.dot(l).clamp(-1.0, 1.0), t.dot(v).clamp(-1.0, 1.0));
    let (ca, cb) = ((1.0 - a * a).max(0.0).sqrt(), (1.0 - b * b).max(0.0).sqrt());
    // cos and sin of θ_l + θ_v, then rotated by −2·shift.
    let (c, s) = (ca * cb - a * b, a * cb + b * ca);
    let (s2, c2) = (2.0 * shift).sin_cos();
    let cos = c * c2 + s * s2;
    cos.max(0.0).powf(exponent)
}

/// The depth-darkening factor of hair `delta` metres behind the front-most hair around it:
/// `exp(−max(0, delta) / length)` (1 at the front, falling monotonically with depth); 1 when
/// `length` is not positive.
pub fn depth_darkening(delta: f32, length: f32) -> f32 {
    if length > 0.0 && delta > 0.0 {
        (-delta / length).exp()
    } else {
        1.0
    }
}

impl HairLighting {
    /// Sets [`HairLighting::key_direction`].
    pub fn with_key_direction(mut self, direction: [f32; 3]) -> Self {
        self.key_direction = direction;
        self
    }
    /// Sets [`HairLighting::depth_darkening_m`].
    pub fn with_depth_darkening_m(mut self, length: f32) -> Self {
        self.depth_darkening_m = length;
        self
    }

    /// The unit key-light direction (camera space).
    pub fn key_light(&self) -> Vec3 {
        Vec3::from(self.key_direction).normalize_or(Vec3::NEG_Z)
    }

    /// Linear colour of a strand of colour `base` with unit camera-space tangent `t` seen along
    /// the unit vector `v` toward the eye (before depth darkening):
    /// `base · (ambient + key·sin(t, L) + fill·sin(t, V)) + primary·S(p₁, −α)
    /// + secondary·base·S(p₂, 1.5α)`, `S` = [`kajiya_kay_specular`], `α` = the shift.
    pub fn shade(&self, t: Vec3, v: Vec3, base: Vec3) -> Vec3 {
        let l = self.key_light();
        let alpha = self.shift_deg.to_radians();
        let diffuse = self.ambient
            + self.key * kajiya_kay_diffuse(t, l)
            + self.fill * kajiya_kay_diffuse(t, v);
        let primary = self.primary * kajiya_kay_specular(t, l, v, self.primary_exponent, -alpha);
        let secondary =
            self.secondary * kajiya_kay_specular(t, l, v, self.secondary_exponent, 1.5 * alpha);
        base * diffuse + Vec3::splat(primary) + base * secondary
    }
}

/// The result of [`rasterize_strands`]: row-major buffers of shape `[width · height]`.
#[derive(Clone, Debug, PartialEq)]
pub struct StrandImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Colour of the nearest strand, linear RGB, not premultiplied (black where empty).
    pub color: Vec<[f32; 3]>,
    /// Coverage in `[0, 1]` (max over fragments); 0 where empty.
    pub alpha: Vec<f32>,
    /// Camera depth `z` of the nearest strand, `+inf` where empty.
    ///
    /// # Units
    /// Metres.
    pub depth: Vec<f32>,
    /// Index of the first point of the nearest segment ([`NO_SEGMENT`] where empty).
    pub segment: Vec<u32>,
    /// Unit image-space direction of the nearest segment at the pixel (x right, y down; the
    /// strand's root→tip sense), zero where empty.
    pub orientation: Vec<Vec2>,
}

impl StrandImage {
    /// The silhouette: `alpha > threshold`.
    pub fn mask(&self, threshold: f32) -> Vec<bool> {
        self.alpha.iter().map(|&a| a > threshold).collect()
    }

    /// The unoriented 2D orientation angle per pixel in `[0, π)` (measured from +x toward +y,
    /// i.e. clockwise on screen); `NaN` where empty. The form Gabor-filter orientation maps use.
    ///
    /// # Units
    /// Radians.
    pub fn orientation_angle(&self) -> Vec<f32> {
        self.orientation
            .iter()
            .map(|d| {
                if *d == Vec2::ZERO {
                    f32::NAN
                } else {
                    let a = d.y.atan2(d.x);
                    let a = a.rem_euclid(std::f32::consts::PI);
                    if a >= std::f32::consts::PI { 0.0 } else { a }
                }
            })
            .collect()
    }

    /// The strands composited over a constant linear background colour, 8-bit sRGB.
    pub fn to_rgb(&self, background: [f32; 3]) -> RgbImage {
        let mut img = RgbImage::new(self.width, self.height);
        for (i, p) in img.pixels_mut().enumerate() {
            let a = self.alpha[i];
            let c = self.color[i];
            p.0 = [0, 1, 2].map(|k| linear_to_srgb8(a * c[k] + (1.0 - a) * background[k]));
        }
        img
    }

    /// The strands composited over an 8-bit sRGB image of the same size (e.g. the grey mesh
    /// render), blending in linear space.
    pub fn composite_over(&self, under: &RgbImage) -> Result<RgbImage, RenderError> {
        if (under.width(), under.height()) != (self.width, self.height) {
            return Err(RenderError::BufferSize {
                what: "composite background pixels",
                expected: self.width as usize * self.height as usize,
                got: under.width() as usize * under.height() as usize,
            });
        }
        let to_lin = |s: u8| {
            let s = s as f32 / 255.0;
            if s <= 0.04045 {
                s / 12.92
            } else {
                ((s + 0.055) / 1.055).powf(2.4)
            }
        };
        let mut img = under.clone();
        for (i, p) in img.pixels_mut().enumerate() {
            let a = self.alpha[i];
            if a <= 0.0 {
                continue;
            }
            let c = self.color[i];
            p.0 = [0, 1, 2].map(|k| linear_to_srgb8(a * c[k] + (1.0 - a) * to_lin(p.0[k])));
        }
        Ok(img)
    }
}

/// Side of the square screen tiles segments are binned into.
const TILE: usize = 64;

/// A projected segment ready to draw.
#[derive(Clone, Copy)]
struct Seg {
    a: Vec2,
    b: Vec2,
    /// `1/z` at `a` and `b` (camera depth, metres⁻¹).
    iza: f32,
    izb: f32,
    r: f32,
    intensity: f32,
}

/// Projection, near clipping and width of segments.
struct Setup<'a> {
    points: &'a [Vec3],
    /// Per point: `(u, v, z)`, continuous pixel coordinates and camera depth (computed once).
    screen: &'a [Vec3],
    cfw: glam::Affine3A,
    fx: f32,
    fy: f32,
    cx: f32,
    cy: f32,
    near: f32,
    width: StrandWidth,
}

impl Setup<'_> {
    /// Segment `points[i] → points[i + 1]` on screen; `None` when entirely behind the near
    /// plane.
    #[inline]
    fn segment(&self, i: usize) -> Option<Seg> {
        let (sa, sb) = (self.screen[i], self.screen[i + 1]);
        let near = self.near;
        let (a, b, za, zb) = if sa.z > near && sb.z > near {
            (sa.truncate(), sb.truncate(), sa.z, sb.z)
        } else {
            // Near-plane clipping in camera space (rare).
            let mut a = self.cfw.transform_point3(self.points[i]);
            let mut b = self.cfw.transform_point3(self.points[i + 1]);
            if a.z <= near && b.z <= near {
                return None;
            }
            if a.z <= near {
                a = b + (a - b) * ((b.z - near) / (b.z - a.z));
                a.z = near;
            } else if b.z <= near {
                b = a + (b - a) * ((a.z - near) / (a.z - b.z));
                b.z = near;
            }
            let project =
                |p: Vec3| Vec2::new(self.fx * p.x / p.z + self.cx, self.fy * p.y / p.z + self.cy);
            (project(a), project(b), a.z, b.z)
        };
        let (iza, izb) = (1.0 / za, 1.0 / zb);
        let width_px = match self.width {
            StrandWidth::Pixels(v) => v,
            StrandWidth::Metres(m) => 0.5 * self.fx * m * (iza + izb),
        };
        let (r, intensity) = if width_px >= 1.0 {
            (0.5 * width_px, 1.0)
        } else {
            (0.5, width_px)
        };
        Some(Seg {
            a,
            b,
            iza,
            izb,
            r,
            intensity,
        })
    }
}

/// `floor` without a libm call (x86-64's baseline has no SSE4.1 `roundss`); exact for
/// |x| < 2²³, saturating beyond (callers clamp to the image anyway).
#[inline(always)]
fn floor_f(x: f32) -> f32 {
    let i = x as i32 as f32;
    if x < i { i - 1.0 } else { i }
}

/// `ceil` without a libm call; see [`floor_f`].
#[inline(always)]
fn ceil_f(x: f32) -> f32 {
    let i = x as i32 as f32;
    if x > i { i + 1.0 } else { i }
}

/// Pixels per block of the inner loop: a row span is drawn 4 pixels at a time with glam's
/// [`Vec4`] (SSE2 on x86-64's baseline, NEON on aarch64, scalar elsewhere).
const LANES: usize = 4;
/// Row stride of the tile buffers: [`TILE`] plus padding, so that a block that starts at the
/// tile's last column stays inside the row (padding lanes are masked and never written to).
const STRIDE: usize = TILE + LANES;

/// The fragments of one screen tile (row stride [`STRIDE`]): inverse depth `1/z` and id of the
/// nearest fragment, max coverage, and the occluder as an inverse-depth threshold.
struct Tile {
    x0: usize,
    y0: usize,
    w: usize,
    h: usize,
    /// `1/z` of the nearest fragment; 0 where empty (every fragment has `1/z > 0`).
    inv_z: Vec<f32>,
    /// Segment id of the nearest fragment ([`NO_SEGMENT`] where empty).
    id: Vec<u32>,
    /// Max coverage.
    cover: Vec<f32>,
    /// A fragment is hidden when `1/z < hide`: `hide = 1 / (z_occluder · (1 + bias))`, 0 where
    /// nothing occludes (`+inf` in the padding).
    hide: Vec<f32>,
}

impl Tile {
    /// An empty tile at pixel `(x0, y0)` of size `w × h`, with the occluder (full-image depth,
    /// row stride `stride`) turned into inverse-depth thresholds.
    fn new(
        (x0, y0, w, h): (usize, usize, usize, usize),
        occluder: Option<&[f32]>,
        stride: usize,
        bias: f32,
    ) -> Tile {
        let mut hide = vec![f32::INFINITY; STRIDE * h];
        for y in 0..h {
            let row = &mut hide[y * STRIDE..y * STRIDE + w];
            match occluder {
                None => row.fill(0.0),
                Some(occ) => {
                    let src = &occ[(y0 + y) * stride + x0..][..w];
                    for (dst, &o) in row.iter_mut().zip(src) {
                        // Hidden iff z > o·(1 + bias), i.e. 1/z < 1/(o·(1 + bias)) for a
                        // positive threshold; a threshold ≤ 0 hides everything, NaN nothing.
                        let t = o * (1.0 + bias);
                        *dst = if t > 0.0 {
                            1.0 / t
                        } else if t.is_nan() {
                            0.0
                        } else {
                            f32::INFINITY
                        };
                    }
                }
            }
        }
        Tile {
            x0,
            y0,
            w,
            h,
            inv_z: vec![0.0; STRIDE * h],
            id: vec![NO_SEGMENT; STRIDE * h],
            cover: vec![0.0; STRIDE * h],
            hide,
        }
    }

    /// Draws `seg` (id `id`) clipped to this tile. Segments must come in increasing id order:
    /// of two fragments at the same `1/z`, the first one drawn (the smaller id) stays.
    ///
    /// Per pixel centre `q`, with `u` the unit direction and `n` the unit normal of `ab`, `L` its
    /// length: `s = (q − a)·u`, `p = (q − a)·n` (both affine along a row),
    /// `dist = √(p² + (s − clamp(s, 0, L))²)` (distance to the segment, caps included),
    /// `1/z = 1/z_a + (1/z_b − 1/z_a) · clamp(s, 0, L)/L`.
    #[inline]
    fn draw(&mut self, seg: &Seg, id: u32) {
        let Seg {
            a,
            b,
            iza,
            izb,
            r,
            intensity,
        } = *seg;
        let reach = r + 0.5;
        let lo = a.min(b) - Vec2::splat(reach);
        let hi = a.max(b) + Vec2::splat(reach);
        let (tx0, ty0) = (self.x0 as f32, self.y0 as f32);
        let (tx1, ty1) = (
            (self.x0 + self.w) as f32 - 1.0,
            (self.y0 + self.h) as f32 - 1.0,
        );
        // Pixel rows/columns (absolute) whose centres lie in [lo, hi], within the tile.
        let y0 = ceil_f(lo.y - 0.5).max(ty0);
        let y1 = floor_f(hi.y - 0.5).min(ty1);
        let x_min = ceil_f(lo.x - 0.5).max(tx0);
        let x_max = floor_f(hi.x - 0.5).min(tx1);
        if y1 < y0 || x_max < x_min {
            return;
        }
        let (y0, y1, x_min, x_max) = (y0 as usize, y1 as usize, x_min as usize, x_max as usize);
        let d = b - a;
        let len = d.length();
        // Degenerate (point-like) segments: any orthonormal pair, length 0.
        let (u, len, dz) = if len > 1e-6 {
            let inv_len = 1.0 / len;
            (d * inv_len, len, (izb - iza) * inv_len)
        } else {
            (Vec2::X, 0.0, 0.0)
        };
        let n = u.perp();
        let width = x_max + 1 - x_min;
        if width <= 2 * LANES {
            // Narrow box (steep or short segments, most of a groom): every row is the same one
            // or two blocks from x_min; pixels outside the strip get no coverage by themselves.
            let qa = Vec2::new(x_min as f32 + 0.5, y0 as f32 + 0.5) - a;
            let (mut s_row, mut p_row) = (qa.dot(u), qa.dot(n));
            for y in y0..=y1 {
                let row = (y - self.y0) * STRIDE + (x_min - self.x0);
                self.block(
                    row,
                    (s_row, p_row),
                    (u.x, n.x),
                    width,
                    (len, reach, intensity),
                    (iza, dz),
                    id,
                );
                if width > LANES {
                    let off = LANES as f32;
                    self.block(
                        row + LANES,
                        (s_row + u.x * off, p_row + n.x * off),
                        (u.x, n.x),
                        width - LANES,
                        (len, reach, intensity),
                        (iza, dz),
                        id,
                    );
                }
                s_row += u.y;
                p_row += n.y;
            }
            return;
        }
        // The strip |n·(q − a)| ≤ reach is, per row, the interval [c(qy) − half, c(qy) + half]
        // with c affine in qy.
        let strip = n.x.abs() > 1e-3;
        let inv_nx = if strip { 1.0 / n.x } else { 0.0 };
        let half = reach * inv_nx.abs();
        let dc = -n.y * inv_nx;
        for y in y0..=y1 {
            let qy = y as f32 + 0.5;
            let (mut xs, mut xe) = (x_min, x_max);
            if strip {
                let c = a.x + dc * (qy - a.y);
                let s = ceil_f(c - half - 0.5);
                let e = floor_f(c + half - 0.5);
                if e < x_min as f32 || s > x_max as f32 {
                    continue;
                }
                xs = xs.max(s as usize);
                xe = xe.min(e as usize);
            }
            let qa = Vec2::new(xs as f32 + 0.5, qy) - a;
            let (s_row, p_row) = (qa.dot(u), qa.dot(n));
            let row = (y - self.y0) * STRIDE + (xs - self.x0);
            let count = xe + 1 - xs;
            let mut done = 0;
            while done < count {
                let off = done as f32;
                self.block(
                    row + done,
                    (s_row + u.x * off, p_row + n.x * off),
                    (u.x, n.x),
                    count - done,
                    (len, reach, intensity),
                    (iza, dz),
                    id,
                );
                done += LANES;
            }
        }
    }

    /// Draws one block of [`LANES`] pixels starting at buffer index `k`: `(s, p)` at the first
    /// pixel and their steps `(ds, dp)` per pixel; only the first `active` lanes count.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn block(
        &mut self,
        k: usize,
        (s0, p0): (f32, f32),
        (ds, dp): (f32, f32),
        active: usize,
        (len, reach, intensity): (f32, f32, f32),
        (iza, dz): (f32, f32),
        id: u32,
    ) {
        const LANE: Vec4 = Vec4::new(0.0, 1.0, 2.0, 3.0);
        let s = Vec4::splat(s0) + Vec4::splat(ds) * LANE;
        let p = Vec4::splat(p0) + Vec4::splat(dp) * LANE;
        let sc = s.max(Vec4::ZERO).min(Vec4::splat(len));
        let e = s - sc;
        let dist = (p * p + e * e).sqrt();
        let c = (Vec4::splat(reach) - dist).min(Vec4::ONE) * intensity;
        let iz = Vec4::splat(iza) + Vec4::splat(dz) * sc;
        let px = k..k + LANES;
        let hide = Vec4::from_slice(&self.hide[px.clone()]);
        let visible = LANE.cmplt(Vec4::splat(active as f32)) & c.cmpgt(Vec4::ZERO) & iz.cmpge(hide);
        if !visible.any() {
            return;
        }
        let cover = Vec4::from_slice(&self.cover[px.clone()]);
        Vec4::select(visible, cover.max(c), cover).write_to_slice(&mut self.cover[px.clone()]);
        let inv_z = Vec4::from_slice(&self.inv_z[px.clone()]);
        let nearer = visible & iz.cmpgt(inv_z);
        let mask = nearer.bitmask();
        if mask != 0 {
            Vec4::select(nearer, iz, inv_z).write_to_slice(&mut self.inv_z[px]);
            for (l, slot) in self.id[k..k + LANES].iter_mut().enumerate() {
                if mask & (1 << l) != 0 {
                    *slot = id;
                }
            }
        }
    }
}

/// Rasterizes strands seen by `camera`. `occluder`, when given, is a depth buffer of the same
/// size (camera z, `+inf` where empty; e.g. [`crate::GBuffer::depth`] of the bust) that hides
/// strands behind it. See the module docs.
///
/// Points are projected once; segment ids are binned into 64×64-pixel tiles (in parallel over
/// strands; 4 bytes per segment and tile it overlaps), then each tile is drawn by one thread
/// into tile-local buffers (in parallel over tiles), so the fragment traffic stays in cache.
pub fn rasterize_strands(
    strands: &Strands<'_>,
    camera: &Camera,
    occluder: Option<&[f32]>,
    opts: &StrandOptions,
) -> Result<StrandImage, RenderError> {
    camera.validate("camera")?;
    let (w, h) = (camera.width as usize, camera.height as usize);
    if let Some(o) = occluder
        && o.len() != w * h
    {
        return Err(RenderError::BufferSize {
            what: "occluder depth",
            expected: w * h,
            got: o.len(),
        });
    }
    let width_ok = match opts.width {
        StrandWidth::Pixels(v) | StrandWidth::Metres(v) => v.is_finite() && v > 0.0,
    };
    if !width_ok {
        return Err(RenderError::InvalidOption {
            option: "width",
            reason: format!("must be positive and finite, got {:?}", opts.width),
        });
    }
    if !(opts.near.is_finite() && opts.near > 0.0) {
        return Err(RenderError::InvalidOption {
            option: "near",
            reason: format!("must be positive, got {}", opts.near),
        });
    }
    let cfw = camera.camera_from_world();
    let (fx, fy, cx, cy) = (camera.fx, camera.fy, camera.cx, camera.cy);
    let points = strands.points;
    let offsets = strands.offsets;
    let screen: Vec<Vec3> = points
        .par_iter()
        .with_min_len(4096)
        .map(|&p| {
            let c = cfw.transform_point3(p);
            Vec3::new(fx * c.x / c.z + cx, fy * c.y / c.z + cy, c.z)
        })
        .collect();
    let setup = Setup {
        points,
        screen: &screen,
        cfw,
        fx,
        fy,
        cx,
        cy,
        near: opts.near,
        width: opts.width,
    };
    let (ntx, nty) = (w.div_ceil(TILE), h.div_ceil(TILE));
    let n_tiles = ntx * nty;

    // Pass 1: bin segment ids by tile, per chunk of strands (chunk order = strand order).
    let n_strands = strands.strand_count();
    let chunk = (n_strands / (8 * rayon::current_num_threads()).max(1)).clamp(64, 4096);
    let bins: Vec<Vec<Vec<u32>>> = (0..n_strands.div_ceil(chunk))
        .into_par_iter()
        .map(|c| {
            let mut bins: Vec<Vec<u32>> = vec![Vec::new(); n_tiles];
            for s in c * chunk..((c + 1) * chunk).min(n_strands) {
                let (start, end) = (offsets[s], offsets[s + 1]);
                for i in start..end.saturating_sub(1) {
                    let Some(seg) = setup.segment(i) else {
                        continue;
                    };
                    let reach = seg.r + 0.5;
                    let lo = seg.a.min(seg.b) - Vec2::splat(reach + 0.5);
                    let hi = seg.a.max(seg.b) + Vec2::splat(reach + 0.5);
                    if !(hi.x >= 0.0 && hi.y >= 0.0 && lo.x < w as f32 && lo.y < h as f32) {
                        continue;
                    }
                    let tx0 = (lo.x.max(0.0) as usize / TILE).min(ntx - 1);
                    let tx1 = (hi.x.min(w as f32 - 1.0) as usize / TILE).min(ntx - 1);
                    let ty0 = (lo.y.max(0.0) as usize / TILE).min(nty - 1);
                    let ty1 = (hi.y.min(h as f32 - 1.0) as usize / TILE).min(nty - 1);
                    for ty in ty0..=ty1 {
                        for tx in tx0..=tx1 {
                            bins[ty * ntx + tx].push(i as u32);
                        }
                    }
                }
            }
            bins
        })
        .collect();

    // Pass 2: draw each tile from its bins (in id order: chunk order, then push order).
    let bias = opts.depth_bias.max(0.0);
    let tiles: Vec<Tile> = (0..n_tiles)
        .into_par_iter()
        .map(|t| {
            let (x0, y0) = ((t % ntx) * TILE, (t / ntx) * TILE);
            let (tw, th) = (TILE.min(w - x0), TILE.min(h - y0));
            let mut tile = Tile::new((x0, y0, tw, th), occluder, w, bias);
            for chunk_bins in &bins {
                for &i in &chunk_bins[t] {
                    if let Some(seg) = setup.segment(i as usize) {
                        tile.draw(&seg, i);
                    }
                }
            }
            tile
        })
        .collect();
    drop(bins);

    // Resolve.
    let mut out = StrandImage {
        width: camera.width,
        height: camera.height,
        color: vec![[0.0; 3]; w * h],
        alpha: vec![0.0; w * h],
        depth: vec![f32::INFINITY; w * h],
        segment: vec![NO_SEGMENT; w * h],
        orientation: vec![Vec2::ZERO; w * h],
    };
    let r_cw = cfw.matrix3;
    let light = Vec3::from(crate::shade::DEFAULT_KEY_DIRECTION).normalize();
    let base = Vec3::from(opts.color);
    out.color
        .par_chunks_mut(w)
        .zip(out.alpha.par_chunks_mut(w))
        .zip(out.depth.par_chunks_mut(w))
        .zip(out.segment.par_chunks_mut(w))
        .zip(out.orientation.par_chunks_mut(w))
        .enumerate()
        .for_each(|(y, ((((color, alpha), depth), segment), orientation))| {
            for x in 0..w {
                let tile = &tiles[(y / TILE) * ntx + x / TILE];
                let k = (y - tile.y0) * STRIDE + (x - tile.x0);
                let id = tile.id[k];
                if id == NO_SEGMENT {
                    continue;
                }
                let seg = id as usize;
                let z = 1.0 / tile.inv_z[k];
                let t_world = (points[seg + 1] - points[seg]).normalize_or_zero();
                let t_cam: Vec3 = r_cw.mul_vec3(t_world);
                let p = Vec3::new(
                    (x as f32 + 0.5 - cx) / fx * z,
                    (y as f32 + 0.5 - cy) / fy * z,
                    z,
                );
                // d(u, v)/ds along the tangent at p.
                let du = fx * (t_cam.x * p.z - p.x * t_cam.z);
                let dv = fy * (t_cam.y * p.z - p.y * t_cam.z);
                orientation[x] = Vec2::new(du, dv).normalize_or_zero();
                segment[x] = seg as u32;
                depth[x] = z;
                alpha[x] = tile.cover[k].min(1.0);
                let base = match strands.colors {
                    Some(c) => {
                        // Blend the endpoint colours at the pixel's position along the
                        // projected segment.
                        let (a, b) = (screen[seg].truncate(), screen[seg + 1].truncate());
                        let q = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                        let d = b - a;
                        let dd = d.length_squared();
                        let t = if dd > 1e-12 {
                            ((q - a).dot(d) / dd).clamp(0.0, 1.0)
                        } else {
                            0.0
                        };
                        c[seg].lerp(c[seg + 1], t)
                    }
                    None => base,
                };
                color[x] = match opts.shading {
                    StrandShading::TangentAbs => t_world.abs().to_array(),
                    StrandShading::Oriented => (t_world * 0.5 + Vec3::splat(0.5)).to_array(),
                    StrandShading::Flat => base.to_array(),
                    StrandShading::Hair => {
                        let lit = &opts.lighting;
                        let v = -p.normalize_or_zero();
                        let s = strands.strand_of_point(seg);
                        let vary = 1.0 + lit.variation * (2.0 * unit_hash(0x5eed, s as u64) - 1.0);
                        let c = lit.shade(t_cam.normalize_or_zero(), v, base * vary);
                        c.min(Vec3::ONE).to_array()
                    }
                    StrandShading::KajiyaKay => {
                        let v = -p.normalize_or_zero();
                        let tl = t_cam.dot(light);
                        let tv = t_cam.dot(v);
                        let diffuse = 0.6 * (1.0 - tl * tl).max(0.0).sqrt()
                            + 0.4 * (1.0 - tv * tv).max(0.0).sqrt();
                        let hv = (light + v).normalize_or_zero();
                        let th = t_cam.dot(hv);
                        let spec = (1.0 - th * th).max(0.0).sqrt().powf(opts.specular_exponent);
                        let s = strands.strand_of_point(seg);
                        let vary = 0.8 + 0.4 * unit_hash(0x5eed, s as u64);
                        let c = base * vary * (0.25 + 0.9 * diffuse)
                            + Vec3::splat(opts.specular * spec);
                        c.min(Vec3::ONE).to_array()
                    }
                };
            }
        });
    if opts.shading == StrandShading::Hair && opts.lighting.depth_darkening_m > 0.0 {
        darken_by_depth(&mut out, fx, &opts.lighting);
    }
    Ok(out)
}

/// Depth darkening of [`StrandShading::Hair`]: the front-most hair depth around each pixel (a
/// square min filter of half-width `fx · front_window_m / z̃` pixels, `z̃` the median hair
/// depth, clamped to 1..=48) and each pixel's colour scaled by [`depth_darkening`] of its depth
/// behind it, floored at [`HairLighting::darkest`]. Strands seen through gaps of the outer layer and hair curving away toward the
/// silhouette get darker: a cheap self-shadowing look.
fn darken_by_depth(img: &mut StrandImage, fx: f32, lit: &HairLighting) {
    let (w, h) = (img.width as usize, img.height as usize);
    let mut finite: Vec<f32> = img
        .depth
        .iter()
        .copied()
        .filter(|z| z.is_finite())
        .collect();
    if finite.is_empty() {
        return;
    }
    let mid = finite.len() / 2;
    let (_, median, _) = finite.select_nth_unstable_by(mid, f32::total_cmp);
    let radius = (fx * lit.front_window_m / *median).clamp(1.0, 48.0) as usize;
    let front = min_filter(&img.depth, w, h, radius);
    img.color
        .par_chunks_mut(w)
        .zip(img.depth.par_chunks(w))
        .zip(front.par_chunks(w))
        .for_each(|((color, depth), front)| {
            for x in 0..w {
                if depth[x].is_finite() {
                    let k = depth_darkening(depth[x] - front[x], lit.depth_darkening_m)
                        .max(lit.darkest);
                    color[x] = color[x].map(|c| c * k);
                }
            }
        });
}

/// The minimum over the `(2r + 1)²` square around every pixel (clipped to the image), as two
/// 1D passes.
fn min_filter(values: &[f32], w: usize, h: usize, r: usize) -> Vec<f32> {
    let mut rows = vec![f32::INFINITY; w * h];
    rows.par_chunks_mut(w)
        .zip(values.par_chunks(w))
        .for_each(|(out, row)| {
            for (x, o) in out.iter_mut().enumerate() {
                let (lo, hi) = (x.saturating_sub(r), (x + r).min(w - 1));
                *o = row[lo..=hi].iter().copied().fold(f32::INFINITY, f32::min);
            }
        });
    let mut out = vec![f32::INFINITY; w * h];
    out.par_chunks_mut(w).enumerate().for_each(|(y, o)| {
        let (lo, hi) = (y.saturating_sub(r), (y + r).min(h - 1));
        for yy in lo..=hi {
            let src = &rows[yy * w..(yy + 1) * w];
            for (d, s) in o.iter_mut().zip(src) {
                *d = d.min(*s);
            }
        }
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::raster::tests::ortho_cam;

    /// Brute force of the module's method: every segment against every pixel centre, nearest
    /// by `(z, id)`, max coverage. Returns `(alpha, segment, depth)`.
    fn brute_force(
        strands: &Strands<'_>,
        camera: &Camera,
        occluder: Option<&[f32]>,
        opts: &StrandOptions,
    ) -> (Vec<f32>, Vec<u32>, Vec<f32>) {
        let (w, h) = (camera.width as usize, camera.height as usize);
        let cfw = camera.camera_from_world();
        let project = |p: Vec3| {
            let c = cfw.transform_point3(p);
            (
                Vec2::new(
                    camera.fx * c.x / c.z + camera.cx,
                    camera.fy * c.y / c.z + camera.cy,
                ),
                c.z,
            )
        };
        let mut alpha = vec![0.0f32; w * h];
        let mut best = vec![(f32::INFINITY, NO_SEGMENT); w * h];
        let offsets = strands.offsets();
        for s in 0..strands.strand_count() {
            for i in offsets[s]..offsets[s + 1] - 1 {
                let (a, za) = project(strands.points()[i]);
                let (b, zb) = project(strands.points()[i + 1]);
                let width = match opts.width {
                    StrandWidth::Pixels(v) => v,
                    StrandWidth::Metres(m) => 0.5 * camera.fx * m * (1.0 / za + 1.0 / zb),
                };
                let (r, intensity) = if width >= 1.0 {
                    (0.5 * width, 1.0)
                } else {
                    (0.5, width)
                };
                let d = b - a;
                for y in 0..h {
                    for x in 0..w {
                        let q = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                        let t = if d.length_squared() > 1e-12 {
                            ((q - a).dot(d) / d.length_squared()).clamp(0.0, 1.0)
                        } else {
                            0.0
                        };
                        let dist = (q - (a + d * t)).length();
                        let c = (r + 0.5 - dist).min(1.0) * intensity;
                        if c <= 0.0 {
                            continue;
                        }
                        let z = 1.0 / (1.0 / za + (1.0 / zb - 1.0 / za) * t);
                        let k = y * w + x;
                        if let Some(o) = occluder
                            && z > o[k] * (1.0 + opts.depth_bias)
                        {
                            continue;
                        }
                        alpha[k] = alpha[k].max(c);
                        if (z, i as u32) < best[k] {
                            best[k] = (z, i as u32);
                        }
                    }
                }
            }
        }
        (
            alpha,
            best.iter().map(|b| b.1).collect(),
            best.iter().map(|b| b.0).collect(),
        )
    }

    #[test]
    fn tiled_simd_rasterizer_matches_brute_force() {
        // 150×130 px: 3×3 tiles, partial at the right and bottom. Random-walk strands with
        // steps of 0–12 px (narrow and wide segment boxes, every direction), a horizontal and a
        // vertical strand, a strand with a repeated point, and an occluder that hides part.
        let c = ortho_cam(150, 130);
        let mut points = Vec::new();
        let mut offsets = vec![0];
        for s in 0..120u64 {
            let mut p = Vec3::new(
                unit_hash(1, 3 * s) - 0.5,
                unit_hash(1, 3 * s + 1) - 0.5,
                0.4 * unit_hash(1, 3 * s + 2) - 0.2,
            ) * Vec3::new(1.6, 1.4, 1.0);
            for k in 0..12u64 {
                points.push(p);
                let step = 0.12 * unit_hash(2, 16 * s + k);
                let angle = std::f32::consts::TAU * unit_hash(3, 16 * s + k);
                p += Vec3::new(
                    angle.cos() * step,
                    angle.sin() * step,
                    0.02 * (k as f32 - 5.0),
                );
            }
            offsets.push(points.len());
        }
        for strand in [
            [
                Vec3::new(-0.6, 0.1, 0.0),
                Vec3::new(0.6, 0.1, 0.0),
                Vec3::new(0.6, 0.1, 0.1),
            ],
            [
                Vec3::new(0.2, -0.6, 0.1),
                Vec3::new(0.2, 0.6, 0.1),
                Vec3::new(0.2, 0.6, 0.1),
            ],
        ] {
            points.extend(strand);
            offsets.push(points.len());
        }
        let strands = Strands::new(&points, &offsets).unwrap();
        let occ: Vec<f32> = (0..150 * 130)
            .map(|k| if k % 150 < 60 { 1.0 } else { f32::INFINITY })
            .collect();
        let mut observed = Vec::new();
        for (width, occluder) in [
            (StrandWidth::Pixels(1.0), Some(&occ[..])),
            (StrandWidth::Pixels(0.4), None),
            (StrandWidth::Pixels(2.5), Some(&occ[..])),
            (StrandWidth::Metres(0.02), None),
        ] {
            let opts = StrandOptions::default().with_width(width);
            let fast = rasterize_strands(&strands, &c, occluder, &opts).unwrap();
            let (alpha, segment, depth) = brute_force(&strands, &c, occluder, &opts);
            let covered = alpha.iter().filter(|&&a| a > 0.0).count();
            let max_alpha_error = fast
                .alpha
                .iter()
                .zip(&alpha)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0f32, f32::max);
            let id_mismatch = (0..alpha.len())
                .filter(|&k| fast.segment[k] != segment[k])
                .count();
            // Where the winners differ, they are (numerically) tied in depth.
            let max_depth_error = (0..alpha.len())
                .filter(|&k| depth[k].is_finite() || fast.depth[k].is_finite())
                .map(|k| ((fast.depth[k] - depth[k]) / depth[k]).abs())
                .fold(0.0f32, f32::max);
            observed.push((covered, max_alpha_error, id_mismatch, max_depth_error));
            assert!(covered > 2000, "{width:?}: {covered} covered pixels");
            assert!(
                max_alpha_error < 1e-4,
                "{width:?}: alpha error {max_alpha_error}"
            );
            assert!(
                id_mismatch * 1000 <= covered,
                "{width:?}: {id_mismatch} of {covered} pixels have another nearest segment"
            );
            assert!(
                max_depth_error < 1e-5,
                "{width:?}: depth error {max_depth_error}"
            );
        }
        eprintln!("(covered, max |Δalpha|, id mismatches, max rel Δdepth): {observed:?}");
    }

    #[test]
    fn kajiya_kay_diffuse_is_full_across_the_light_and_zero_along_it() {
        let l = Vec3::new(0.3, -0.8, -0.52).normalize();
        let across = l.any_orthonormal_vector();
        assert!((kajiya_kay_diffuse(across, l) - 1.0).abs() < 1e-6);
        assert!(kajiya_kay_diffuse(l, l).abs() < 1e-3);
        assert!(kajiya_kay_diffuse(-l, l).abs() < 1e-3);
        // sin of the angle in between: 45° → √½.
        let t = (across + l).normalize();
        assert!((kajiya_kay_diffuse(t, l) - 0.5f32.sqrt()).abs() < 1e-5);
    }

    #[test]
    fn the_highlight_peaks_where_the_half_vector_is_normal_to_the_strand() {
        // Light from above the camera, eye on the axis; strands in the y–z plane at angle a.
        let l = Vec3::new(0.0, -0.6, -0.8).normalize();
        let v = Vec3::new(0.0, 0.0, -1.0);
        let h = (l + v).normalize();
        let strand = |a: f32| Vec3::new(0.0, a.cos(), a.sin());
        let angles: Vec<f32> = (0..3600)
            .map(|k| k as f32 * std::f32::consts::PI / 3600.0)
            .collect();
        let best =
            *angles
                .iter()
                .max_by(|a, b| {
                    kajiya_kay_specular(strand(**a), l, v, 60.0, 0.0)
                        .total_cmp(&kajiya_kay_specular(strand(**b), l, v, 60.0, 0.0))
                })
                .unwrap();
        assert!(
            strand(best).dot(h).abs() < 2e-3,
            "t·h = {}",
            strand(best).dot(h)
        );
        assert!((kajiya_kay_specular(strand(best), l, v, 60.0, 0.0) - 1.0).abs() < 1e-4);
        // Off the condition it falls off, faster with a larger exponent.
        let off = strand(best + 0.2);
        let (wide, narrow) = (
            kajiya_kay_specular(off, l, v, 10.0, 0.0),
            kajiya_kay_specular(off, l, v, 80.0, 0.0),
        );
        assert!(narrow < wide && wide < 1.0, "{narrow} {wide}");
        // A shift moves the peak: the shifted cone peaks at another tangent.
        let shifted =
            *angles
                .iter()
                .max_by(|a, b| {
                    kajiya_kay_specular(strand(**a), l, v, 60.0, 0.1)
                        .total_cmp(&kajiya_kay_specular(strand(**b), l, v, 60.0, 0.1))
                })
                .unwrap();
        assert!((shifted - best).abs() > 0.05, "{shifted} vs {best}");
    }

    #[test]
    fn depth_darkening_falls_monotonically_from_one() {
        assert_eq!(depth_darkening(0.0, 0.02), 1.0);
        assert_eq!(depth_darkening(-0.01, 0.02), 1.0);
        assert_eq!(depth_darkening(0.05, 0.0), 1.0);
        assert!((depth_darkening(0.02, 0.02) - (-1.0f32).exp()).abs() < 1e-6);
        let mut last = 1.0;
        for k in 1..100 {
            let d = depth_darkening(k as f32 * 1e-3, 0.02);
            assert!(d < last && d > 0.0, "{k} mm: {d}");
            last = d;
        }
    }

    #[test]
    fn hair_shading_uses_point_colours_and_darkens_hair_behind_the_front() {
        // Two parallel horizontal strands, one 3 cm behind the other but offset 2 px down, each
        // with its own colour: the front one red, the back one green.
        let p = [
            Vec3::new(-0.3, 0.0, 0.0),
            Vec3::new(0.3, 0.0, 0.0),
            Vec3::new(-0.3, -0.02, -0.03),
            Vec3::new(0.3, -0.02, -0.03),
        ];
        let colors = [
            Vec3::new(0.8, 0.1, 0.1),
            Vec3::new(0.8, 0.1, 0.1),
            Vec3::new(0.1, 0.8, 0.1),
            Vec3::new(0.1, 0.8, 0.1),
        ];
        let s = Strands::new(&p, &[0, 2, 4])
            .unwrap()
            .with_colors(&colors)
            .unwrap();
        let lit = HairLighting {
            variation: 0.0,
            primary: 0.0,
            secondary: 0.0,
            // 3 px at this camera's 100 px per metre.
            front_window_m: 0.03,
            darkest: 0.0,
            ..HairLighting::default()
        };
        let opts = StrandOptions::default()
            .with_shading(StrandShading::Hair)
            .with_width(StrandWidth::Pixels(1.5))
            .with_lighting(lit.clone());
        let img = rasterize_strands(&s, &ortho_cam(100, 100), None, &opts).unwrap();
        let (front, back) = (img.color[50 * 100 + 50], img.color[52 * 100 + 50]);
        assert!(front[0] > 3.0 * front[1], "{front:?}");
        assert!(back[1] > 3.0 * back[0], "{back:?}");
        let undarkened = rasterize_strands(
            &s,
            &ortho_cam(100, 100),
            None,
            &opts.clone().with_lighting(lit.with_depth_darkening_m(0.0)),
        )
        .unwrap();
        let back0 = undarkened.color[52 * 100 + 50];
        // The back strand lies ~3 cm behind the front one within the window: exp(−3/2).
        let ratio = back[1] / back0[1];
        assert!((ratio - (-1.5f32).exp()).abs() < 0.05, "{ratio}");
        assert_eq!(front, undarkened.color[50 * 100 + 50]);
        assert!(
            Strands::new(&p, &[0, 2, 4])
                .unwrap()
                .with_colors(&colors[..3])
                .is_err()
        );
    }

    #[test]
    fn fast_floor_and_ceil_match_std() {
        for k in -2000..2000 {
            let x = k as f32 * 0.37 - 3.0;
            assert_eq!(floor_f(x), x.floor(), "{x}");
            assert_eq!(ceil_f(x), x.ceil(), "{x}");
        }
        assert_eq!(
            (floor_f(-0.0), ceil_f(2.0), floor_f(-2.0)),
            (0.0, 2.0, -2.0)
        );
    }

    #[test]
    fn validates_csr() {
        let p = [Vec3::ZERO, Vec3::X, Vec3::Y];
        assert!(Strands::new(&p, &[0, 2, 3]).is_ok());
        assert!(Strands::new(&p, &[1, 3]).is_err());
        assert!(Strands::new(&p, &[0, 2, 1, 3]).is_err());
        assert!(Strands::new(&p, &[0, 2]).is_err());
        assert!(Strands::new(&p, &[]).is_err());
        let bad = [Vec3::ZERO, Vec3::NAN];
        let e = Strands::new(&bad, &[0, 2]).unwrap_err().to_string();
        assert!(e.contains("point 1"), "{e}");
        let s = Strands::new(&p, &[0, 2, 3]).unwrap();
        assert_eq!(
            (
                s.strand_of_point(0),
                s.strand_of_point(1),
                s.strand_of_point(2)
            ),
            (0, 0, 1)
        );
    }

    #[test]
    fn horizontal_line_has_expected_coverage_orientation_and_depth() {
        // A horizontal strand at world y = 0.0 (image row centre 50), 3 px wide.
        let p = [
            Vec3::new(-0.3, 0.0, 0.0),
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(0.3, 0.0, 0.0),
        ];
        let s = Strands::new(&p, &[0, 3]).unwrap();
        let c = ortho_cam(100, 100);
        let img = rasterize_strands(
            &s,
            &c,
            None,
            &StrandOptions::default().with_width(StrandWidth::Pixels(3.0)),
        )
        .unwrap();
        // Line centre at v = 50.0 exactly, half-width 1.5: rows 48..=51 (centres 48.5..51.5)
        // are within 1.5; coverage = clamp(2 − |v − 50|, 0, 1): rows 49, 50 → 1, rows 48, 51 → 0.5.
        for (y, expected) in [
            (46u32, 0.0f32),
            (47, 0.0),
            (48, 0.5),
            (49, 1.0),
            (50, 1.0),
            (51, 0.5),
            (52, 0.0),
        ] {
            let i = (y * 100 + 50) as usize;
            assert!(
                (img.alpha[i] - expected).abs() < 1e-5,
                "row {y}: {}",
                img.alpha[i]
            );
        }
        let i = (50 * 100 + 50) as usize;
        assert!((img.depth[i] - 1.0).abs() < 1e-6);
        assert_eq!(img.orientation[i], Vec2::X);
        assert!(img.orientation_angle()[i].abs() < 1e-6);
        assert!(img.orientation_angle()[0].is_nan());
        // The line spans u ∈ [20, 80] plus round caps.
        assert!(img.alpha[(50 * 100 + 10) as usize] == 0.0);
        assert!(img.alpha[(50 * 100 + 21) as usize] == 1.0);
        // Continuous across the 64-px tile boundary.
        for y in 47..53 {
            let (l, r) = (img.alpha[y * 100 + 63], img.alpha[y * 100 + 64]);
            assert_eq!(l, r, "row {y}");
        }
        let covered = img.mask(0.0).iter().filter(|&&m| m).count();
        assert!((240..=260).contains(&covered), "{covered}");
    }

    #[test]
    fn nearer_strand_wins_and_occluder_hides() {
        // Two crossing strands: vertical at z = 0.2 (nearer), horizontal at z = 0.
        let p = [
            Vec3::new(-0.3, 0.0, 0.0),
            Vec3::new(0.3, 0.0, 0.0),
            Vec3::new(0.0, -0.3, 0.2),
            Vec3::new(0.0, 0.3, 0.2),
        ];
        let s = Strands::new(&p, &[0, 2, 4]).unwrap();
        let c = ortho_cam(100, 100);
        let opts = StrandOptions::default().with_shading(StrandShading::TangentAbs);
        let img = rasterize_strands(&s, &c, None, &opts).unwrap();
        let centre = (50 * 100 + 50) as usize;
        assert_eq!(img.segment[centre], 2);
        assert!((img.depth[centre] - 0.8).abs() < 1e-6);
        assert_eq!(img.color[centre], [0.0, 1.0, 0.0]);
        // Vertical on screen: orientation along ±y (down the image for +world... -Y is down).
        assert!(img.orientation[centre].x.abs() < 1e-6 && img.orientation[centre].y.abs() > 0.99);
        assert!((img.orientation_angle()[centre] - std::f32::consts::FRAC_PI_2).abs() < 1e-5);
        // An occluder at depth 0.9 hides the far strand but not the near one.
        let occ = vec![0.9f32; 100 * 100];
        let img = rasterize_strands(&s, &c, Some(&occ), &opts).unwrap();
        assert_eq!(img.segment[(50 * 100 + 30) as usize], NO_SEGMENT);
        assert_eq!(img.segment[(30 * 100 + 50) as usize], 2);
        assert!(rasterize_strands(&s, &c, Some(&occ[..10]), &opts).is_err());
    }

    #[test]
    fn thin_and_metric_widths() {
        // At world y = −0.005 the line runs along v = 50.5, through row 50's pixel centres.
        let p = [Vec3::new(-0.3, -0.005, 0.0), Vec3::new(0.3, -0.005, 0.0)];
        let s = Strands::new(&p, &[0, 2]).unwrap();
        let c = ortho_cam(100, 100);
        let thin = rasterize_strands(
            &s,
            &c,
            None,
            &StrandOptions::default().with_width(StrandWidth::Pixels(0.25)),
        )
        .unwrap();
        let max = thin.alpha.iter().cloned().fold(0.0, f32::max);
        assert!((max - 0.25).abs() < 1e-5, "{max}");
        // 0.03 m at depth 1 with fx = 100 → 3 px.
        let metric = rasterize_strands(
            &s,
            &c,
            None,
            &StrandOptions::default().with_width(StrandWidth::Metres(0.03)),
        )
        .unwrap();
        let px3 = rasterize_strands(
            &s,
            &c,
            None,
            &StrandOptions::default().with_width(StrandWidth::Pixels(3.0)),
        )
        .unwrap();
        for (a, b) in metric.alpha.iter().zip(&px3.alpha) {
            assert!((a - b).abs() < 1e-3);
        }
        assert!(
            rasterize_strands(
                &s,
                &c,
                None,
                &StrandOptions::default().with_width(StrandWidth::Pixels(0.0))
            )
            .is_err()
        );
    }

    #[test]
    fn strand_crossing_the_near_plane_is_clipped() {
        // From in front of the camera to behind it.
        let p = [Vec3::new(0.0, 0.0, 0.0), Vec3::new(0.0, -0.5, 2.0)];
        let s = Strands::new(&p, &[0, 2]).unwrap();
        let img =
            rasterize_strands(&s, &ortho_cam(100, 100), None, &StrandOptions::default()).unwrap();
        let n = img.mask(0.0).iter().filter(|&&m| m).count();
        assert!(n > 40, "{n}");
        assert!(img.depth.iter().all(|d| *d > 0.0));
    }

    #[test]
    fn composites() {
        let p = [Vec3::new(-0.3, 0.0, 0.0), Vec3::new(0.3, 0.0, 0.0)];
        let s = Strands::new(&p, &[0, 2]).unwrap();
        let opts = StrandOptions::default()
            .with_shading(StrandShading::Flat)
            .with_color([0.0, 0.0, 0.0])
            .with_width(StrandWidth::Pixels(3.0));
        let img = rasterize_strands(&s, &ortho_cam(50, 40), None, &opts).unwrap();
        let rgb = img.to_rgb([1.0, 1.0, 1.0]);
        assert_eq!(rgb.get_pixel(25, 20).0, [0, 0, 0]);
        assert_eq!(rgb.get_pixel(25, 5).0, [255, 255, 255]);
        let under = RgbImage::from_pixel(50, 40, image::Rgb([10, 200, 30]));
        let over = img.composite_over(&under).unwrap();
        assert_eq!(over.get_pixel(25, 20).0, [0, 0, 0]);
        assert_eq!(over.get_pixel(25, 5).0, [10, 200, 30]);
        assert!(img.composite_over(&RgbImage::new(3, 3)).is_err());
    }
}
