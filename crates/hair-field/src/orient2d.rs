//! 2D orientation per pixel: the structure tensor (paper §"Direction Projection"), and the
//! classical guidance image (band-pass + local contrast normalisation) for offline use.
//!
//! Images here are `f32` buffers, row-major, row 0 at the top, `x` right, `y` down (image
//! coordinates). A 2D direction is unoriented: `(dx, dy) ≡ (−dx, −dy)`.

use rayon::prelude::*;

use crate::FieldError;

/// The paper's Gaussian kernel size for smoothing the structure tensor (pixels; at the
/// [`DEFAULT_REFERENCE_WIDTH`] with the default [`KernelScaling::ViewWidth`]).
pub const DEFAULT_KERNEL_SIZE: usize = 19;

/// Default image width at which [`StructureTensorOptions::kernel_size`] applies when the
/// kernel scales with the view ([`KernelScaling::ViewWidth`]): 256 px, the facade's base view
/// size, so 256² views keep the paper's 19 px.
///
/// The kernel then covers a fixed fraction of the view — a fixed world footprint for views
/// that frame the hair alike, as the facade's and hair-synth's cameras do. 19 px at 256 px =
/// 29 px at 384, 39 px at 512, 77 px at 1024 (docs/decisions/008-structure-tensor-kernel.md).
pub const DEFAULT_REFERENCE_WIDTH: u32 = 256;

/// How the structure tensor's kernel follows the image size.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
#[non_exhaustive]
pub enum KernelScaling {
    /// `kernel_size` and σ are pixels at every image size.
    Fixed,
    /// `kernel_size` and σ are pixels at an image `reference_width` pixels wide; an image `W`
    /// pixels wide uses `σ_W = σ · W / reference_width` and the odd kernel size nearest
    /// `kernel_size · W / reference_width` (at least 3): the same fraction of the view.
    ViewWidth {
        /// The width at which `kernel_size` and σ apply.
        ///
        /// # Units
        /// Pixels.
        reference_width: u32,
    },
}

impl Default for KernelScaling {
    fn default() -> Self {
        KernelScaling::ViewWidth {
            reference_width: DEFAULT_REFERENCE_WIDTH,
        }
    }
}

/// A single-channel `f32` image.
#[derive(Clone, Debug, PartialEq)]
pub struct ImageF32 {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width · height` values, row-major.
    pub data: Vec<f32>,
}

impl ImageF32 {
    /// A zero image.
    pub fn zeros(width: u32, height: u32) -> ImageF32 {
        ImageF32 {
            width,
            height,
            data: vec![0.0; width as usize * height as usize],
        }
    }
    /// From an 8-bit grey image, scaled to `[0, 1]`.
    pub fn from_gray8(img: &image::GrayImage) -> ImageF32 {
        ImageF32 {
            width: img.width(),
            height: img.height(),
            data: img.as_raw().iter().map(|&v| f32::from(v) / 255.0).collect(),
        }
    }
    /// From any image (converted to 8-bit luma first).
    pub fn from_dynamic(img: &image::DynamicImage) -> ImageF32 {
        Self::from_gray8(&img.to_luma8())
    }
    /// To an 8-bit grey image (values clamped to `[0, 1]`).
    pub fn to_gray8(&self) -> image::GrayImage {
        let raw = self
            .data
            .iter()
            .map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8)
            .collect();
        image::GrayImage::from_raw(self.width, self.height, raw)
            .expect("buffer length is width * height by construction")
    }
}

/// Options of [`structure_tensor_orientation`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
#[non_exhaustive]
pub struct StructureTensorOptions {
    /// Gaussian kernel size (odd; paper: 19). Default [`DEFAULT_KERNEL_SIZE`], in pixels at
    /// the width [`StructureTensorOptions::scaling`] names.
    pub kernel_size: usize,
    /// Gaussian σ in pixels; `None` = `kernel_size / 6` (the kernel covers ±3σ).
    pub sigma: Option<f32>,
    /// How the kernel follows the image size (default: [`KernelScaling::ViewWidth`] at
    /// [`DEFAULT_REFERENCE_WIDTH`]; see there for the measurements behind it).
    pub scaling: KernelScaling,
}

impl Default for StructureTensorOptions {
    fn default() -> Self {
        StructureTensorOptions {
            kernel_size: DEFAULT_KERNEL_SIZE,
            sigma: None,
            scaling: KernelScaling::default(),
        }
    }
}

impl StructureTensorOptions {
    /// A fixed kernel of `k` pixels at every image size ([`KernelScaling::Fixed`]).
    pub fn with_kernel_size(mut self, k: usize) -> Self {
        self.kernel_size = k;
        self.scaling = KernelScaling::Fixed;
        self
    }
    /// A kernel of `k` pixels at images `reference_width` pixels wide, scaled with the width
    /// ([`KernelScaling::ViewWidth`]).
    pub fn with_scaled_kernel(mut self, k: usize, reference_width: u32) -> Self {
        self.kernel_size = k;
        self.scaling = KernelScaling::ViewWidth { reference_width };
        self
    }
    /// Sets σ explicitly (pixels at the width the scaling names).
    pub fn with_sigma(mut self, sigma: f32) -> Self {
        self.sigma = Some(sigma);
        self
    }
    /// Sets the scaling.
    pub fn with_scaling(mut self, scaling: KernelScaling) -> Self {
        self.scaling = scaling;
        self
    }

    /// The kernel size and σ used on an image `width` pixels wide (see [`KernelScaling`]):
    /// `(odd size ≥ 3, σ)`, unchecked (validation is [`structure_tensor_orientation`]'s).
    ///
    /// # Units
    /// Pixels.
    pub fn kernel_for_width(&self, width: u32) -> (usize, f32) {
        let sigma = self.sigma.unwrap_or(self.kernel_size as f32 / 6.0);
        match self.scaling {
            KernelScaling::Fixed => (self.kernel_size, sigma),
            KernelScaling::ViewWidth { reference_width } => {
                let f = f64::from(width) / f64::from(reference_width.max(1));
                let k = self.kernel_size as f64 * f;
                // The odd integer nearest k (half-way rounds up), at least 3.
                let odd = (2.0 * ((k - 1.0) / 2.0).round() + 1.0).max(3.0);
                (odd as usize, (f64::from(sigma) * f) as f32)
            }
        }
    }
}

/// Per-pixel unoriented 2D direction and its coherence.
#[derive(Clone, Debug, PartialEq)]
pub struct Orientation2d {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Unit direction `(dx, dy)` in image coordinates (x right, y down), canonical sign
    /// (`dy ≥ 0`, or `dx > 0` when `dy = 0`); zero where undefined.
    pub direction: Vec<[f32; 2]>,
    /// Coherence `(λ₁ − λ₂)/(λ₁ + λ₂)` in `[0, 1]` (0 where undefined or isotropic).
    pub coherence: Vec<f32>,
}

fn gaussian_kernel(size: usize, sigma: f32) -> Vec<f32> {
    let r = (size / 2) as i32;
    let mut k: Vec<f32> = (-r..=r)
        .map(|i| (-(i * i) as f32 / (2.0 * sigma * sigma)).exp())
        .collect();
    let s: f32 = k.iter().sum();
    for v in &mut k {
        *v /= s;
    }
    k
}

/// Separable convolution with clamp-to-edge borders. Written here (not imageproc) because the
/// paper fixes the kernel *size* (19) independently of σ, and we blur several channels at once.
///
/// With `support = Some(mask)` the input must be zero outside `mask`, and the output is only
/// computed at `mask` pixels (zero elsewhere): the horizontal pass covers each row's masked
/// span ± the kernel radius (outside it the input it reads is zero), the vertical pass only the
/// masked pixels. At the masked pixels the result equals the full convolution.
fn blur_separable<const C: usize>(
    data: &[[f32; C]],
    w: usize,
    h: usize,
    k: &[f32],
    support: Option<&[bool]>,
) -> Vec<[f32; C]> {
    let r = (k.len() / 2) as isize;
    let ru = k.len() / 2;
    // Row `y`'s masked span widened by `pad` on both sides (the whole row without a mask;
    // `None` for a row without masked pixels).
    let span = |y: usize, pad: usize| match support {
        None => Some((0, w)),
        Some(m) => {
            let mrow = &m[y * w..(y + 1) * w];
            let lo = mrow.iter().position(|v| *v)?;
            let hi = mrow.iter().rposition(|v| *v).unwrap_or(lo);
            Some((lo.saturating_sub(pad), (hi + pad + 1).min(w)))
        }
    };
    let mut tmp = vec![[0.0f32; C]; w * h];
    tmp.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        let Some((x0, x1)) = span(y, ru) else {
            return;
        };
        let src = &data[y * w..(y + 1) * w];
        for (x, out) in row.iter_mut().enumerate().take(x1).skip(x0) {
            let mut acc = [0.0f32; C];
            for (t, kv) in k.iter().enumerate() {
                let xx = (x as isize + t as isize - r).clamp(0, w as isize - 1) as usize;
                for c in 0..C {
                    acc[c] += kv * src[xx][c];
                }
            }
            *out = acc;
        }
    });
    // Vertical pass row by row (whole rows of `tmp` per tap: contiguous, vectorisable), over
    // the row's masked span; per pixel the taps are summed in the same order as a per-pixel
    // loop would, so the masked and the full blur agree bit for bit.
    let mut out = vec![[0.0f32; C]; w * h];
    out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        let Some((x0, x1)) = span(y, 0) else {
            return;
        };
        let acc = &mut row[x0..x1];
        for (t, kv) in k.iter().enumerate() {
            let yy = (y as isize + t as isize - r).clamp(0, h as isize - 1) as usize;
            let src = &tmp[yy * w + x0..yy * w + x1];
            for (a, s) in acc.iter_mut().zip(src) {
                for c in 0..C {
                    a[c] += kv * s[c];
                }
            }
        }
        if let Some(m) = support {
            for (a, inside) in acc.iter_mut().zip(&m[y * w + x0..y * w + x1]) {
                if !inside {
                    *a = [0.0; C];
                }
            }
        }
    });
    out
}

/// The structure tensor `J = ⟨[Iₓ², IₓI_y; IₓI_y, I_y²]⟩` (Scharr gradients, Gaussian of
/// the size and σ [`StructureTensorOptions::kernel_for_width`] gives for the image's width),
/// and per pixel the eigenvector of its **smaller** eigenvalue (the direction
/// along which intensity varies least: along the strands) with coherence
/// `(λ₁ − λ₂)/(λ₁ + λ₂) = √((a−c)² + 4b²)/(a+c)`.
///
/// `mask` (optional, `width · height`) restricts evidence to hair pixels: gradients are taken
/// only where the pixel and its four neighbours are in the mask (corner neighbours are
/// read as they are), so the silhouette edge does not
/// leak into the tensor; outputs outside the mask are zero.
pub fn structure_tensor_orientation(
    image: &ImageF32,
    mask: Option<&[bool]>,
    opts: &StructureTensorOptions,
) -> Result<Orientation2d, FieldError> {
    let (w, h) = check_image_and_mask(image, mask)?;
    if opts.kernel_size < 3 || opts.kernel_size.is_multiple_of(2) || opts.kernel_size > 255 {
        return Err(FieldError::option(
            "orientation.structure_tensor.kernel_size",
            opts.kernel_size,
            "an odd number in 3..=255",
        ));
    }
    if let KernelScaling::ViewWidth { reference_width } = opts.scaling
        && reference_width < 8
    {
        return Err(FieldError::option(
            "orientation.structure_tensor.scaling.reference_width",
            reference_width,
            "at least 8 pixels",
        ));
    }
    let (k, sigma) = opts.kernel_for_width(image.width);
    if k > 255 {
        return Err(FieldError::option(
            "orientation.structure_tensor.kernel_size",
            opts.kernel_size,
            format!(
                "a size that stays ≤ 255 scaled to a {}-pixel-wide image (it is {k}); use a \
                 smaller kernel_size or a larger reference_width",
                image.width
            ),
        ));
    }
    if !(sigma.is_finite() && sigma > 0.0) {
        return Err(FieldError::option(
            "orientation.structure_tensor.sigma",
            sigma,
            "a positive number",
        ));
    }
    let inside = |x: usize, y: usize| mask.is_none_or(|m| m[y * w + x]);
    let img = &image.data;
    let mut prod = vec![[0.0f32; 3]; w * h];
    prod.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        if y == 0 || y + 1 == h {
            return;
        }
        for (x, out) in row.iter_mut().enumerate().take(w - 1).skip(1) {
            if !(inside(x, y)
                && inside(x - 1, y)
                && inside(x + 1, y)
                && inside(x, y - 1)
                && inside(x, y + 1))
            {
                continue;
            }
            // Scharr's 3×3 derivative (optimised for rotation invariance; plain central
            // differences bias thin-stripe angles by > 1° at a 6-pixel period).
            let at = |xx: usize, yy: usize| img[yy * w + xx];
            let gx = (3.0 * (at(x + 1, y - 1) - at(x - 1, y - 1))
                + 10.0 * (at(x + 1, y) - at(x - 1, y))
                + 3.0 * (at(x + 1, y + 1) - at(x - 1, y + 1)))
                / 32.0;
            let gy = (3.0 * (at(x - 1, y + 1) - at(x - 1, y - 1))
                + 10.0 * (at(x, y + 1) - at(x, y - 1))
                + 3.0 * (at(x + 1, y + 1) - at(x + 1, y - 1)))
                / 32.0;
            *out = [gx * gx, gx * gy, gy * gy];
        }
    });
    let kernel = gaussian_kernel(k, sigma);
    // `prod` is zero outside the mask, and `j` is read only inside it.
    let j = blur_separable(&prod, w, h, &kernel, mask);
    let mut direction = vec![[0.0f32; 2]; w * h];
    let mut coherence = vec![0.0f32; w * h];
    direction
        .par_iter_mut()
        .zip(coherence.par_iter_mut())
        .enumerate()
        .for_each(|(i, (d, c))| {
            if !inside(i % w, i / w) {
                return;
            }
            let [a, b, cc] = j[i].map(f64::from);
            let tr = a + cc;
            if tr <= 1e-20 {
                return;
            }
            let disc = ((a - cc).powi(2) + 4.0 * b * b).sqrt();
            // Gradient (major) direction angle; the hair runs perpendicular to it.
            let theta = 0.5 * (2.0 * b).atan2(a - cc) + std::f64::consts::FRAC_PI_2;
            let (mut dx, mut dy) = (theta.cos() as f32, theta.sin() as f32);
            if dy < 0.0 || (dy == 0.0 && dx < 0.0) {
                dx = -dx;
                dy = -dy;
            }
            *d = [dx, dy];
            *c = (disc / tr).clamp(0.0, 1.0) as f32;
        });
    Ok(Orientation2d {
        width: image.width,
        height: image.height,
        direction,
        coherence,
    })
}

/// Options of [`classical_guidance`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
#[non_exhaustive]
pub struct GuidanceOptions {
    /// Inner σ of the difference of Gaussians (pixels).
    pub sigma_fine: f32,
    /// Outer σ of the difference of Gaussians (pixels).
    pub sigma_coarse: f32,
    /// σ of the local contrast window (pixels).
    pub sigma_contrast: f32,
}

impl Default for GuidanceOptions {
    fn default() -> Self {
        GuidanceOptions {
            sigma_fine: 1.0,
            sigma_coarse: 4.0,
            sigma_contrast: 8.0,
        }
    }
}

pub(crate) fn blur1(data: &[f32], w: usize, h: usize, sigma: f32) -> Vec<f32> {
    let size = (2.0 * (3.0 * sigma).ceil() + 1.0) as usize;
    let k = gaussian_kernel(size.max(3), sigma);
    let packed: Vec<[f32; 1]> = data.iter().map(|v| [*v]).collect();
    blur_separable(&packed, w, h, &k, None)
        .into_iter()
        .map(|v| v[0])
        .collect()
}

/// Classical grayscale guidance from an untextured render, for use without an LMM: a band-pass
/// (difference of Gaussians `G_fine − G_coarse`) that keeps the sculpted strand grooves and drops
/// the broad shading, divided by the local RMS contrast (`√G_contrast(b²)`), mapped to `[0, 1]`
/// with 0.5 = no structure; zero outside `mask`. The same estimator then reads it as it reads an
/// LMM's grayscale image.
pub fn classical_guidance(
    render: &ImageF32,
    mask: Option<&[bool]>,
    opts: &GuidanceOptions,
) -> Result<ImageF32, FieldError> {
    let (w, h) = (render.width as usize, render.height as usize);
    if render.data.len() != w * h || w == 0 || h == 0 {
        return Err(FieldError::InvalidImage(
            "render size and buffer disagree".into(),
        ));
    }
    for (name, s) in [
        ("sigma_fine", opts.sigma_fine),
        ("sigma_coarse", opts.sigma_coarse),
        ("sigma_contrast", opts.sigma_contrast),
    ] {
        if !(s.is_finite() && s > 0.0 && s < 64.0) {
            return Err(FieldError::option(
                format!("classical.{name}"),
                s,
                "(0, 64) pixels",
            ));
        }
    }
    let fine = blur1(&render.data, w, h, opts.sigma_fine);
    let coarse = blur1(&render.data, w, h, opts.sigma_coarse);
    let band: Vec<f32> = fine.iter().zip(&coarse).map(|(a, b)| a - b).collect();
    let sq: Vec<f32> = band.iter().map(|v| v * v).collect();
    let energy = blur1(&sq, w, h, opts.sigma_contrast);
    let data = band
        .iter()
        .zip(&energy)
        .enumerate()
        .map(|(i, (b, e))| {
            if mask.is_some_and(|m| !m[i]) {
                0.0
            } else {
                (0.5 + 0.25 * b / (e.sqrt() + 1e-4)).clamp(0.0, 1.0)
            }
        })
        .collect();
    Ok(ImageF32 {
        width: render.width,
        height: render.height,
        data,
    })
}

/// Checks that `image` is at least 3×3 with `width · height` values and that `mask`, if any,
/// has one entry per pixel; returns `(width, height)`.
pub(crate) fn check_image_and_mask(
    image: &ImageF32,
    mask: Option<&[bool]>,
) -> Result<(usize, usize), FieldError> {
    let (w, h) = (image.width as usize, image.height as usize);
    if w < 3 || h < 3 || image.data.len() != w * h {
        return Err(FieldError::InvalidImage(format!(
            "image is {}x{} with {} values (need at least 3x3 and width*height values)",
            image.width,
            image.height,
            image.data.len()
        )));
    }
    if let Some(m) = mask
        && m.len() != w * h
    {
        return Err(FieldError::InvalidImage(format!(
            "mask has {} entries, the image has {}",
            m.len(),
            w * h
        )));
    }
    Ok((w, h))
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// The masked blur equals the full one at the mask's pixels (bit for bit), for input that
    /// is zero outside the mask, including masks touching the image border.
    #[test]
    fn masked_blur_equals_the_full_blur_on_the_mask() {
        let (w, h) = (37usize, 23usize);
        let mask: Vec<bool> = (0..w * h)
            .map(|i| {
                let (x, y) = ((i % w) as f32, (i / w) as f32);
                (x - 8.0).powi(2) / 64.0 + (y - 11.0).powi(2) / 100.0 < 1.0 || (x > 30.0 && y < 5.0)
            })
            .collect();
        let data: Vec<[f32; 3]> = (0..w * h)
            .map(|i| {
                if mask[i] {
                    let v = (i as f32 * 0.37).sin();
                    [v, v * v, 1.0 - v]
                } else {
                    [0.0; 3]
                }
            })
            .collect();
        let k = gaussian_kernel(9, 1.5);
        let full = blur_separable(&data, w, h, &k, None);
        let masked = blur_separable(&data, w, h, &k, Some(&mask));
        for i in 0..w * h {
            if mask[i] {
                assert_eq!(full[i], masked[i], "pixel {i}");
            } else {
                assert_eq!(masked[i], [0.0; 3]);
            }
        }
    }

    /// Stripes `I = ½ + ½ sin(2π (x, y)·n / λ)` run along the direction perpendicular to `n`.
    pub(crate) fn stripes(angle_deg: f32, size: u32, period: f32) -> ImageF32 {
        let (s, c) = angle_deg.to_radians().sin_cos();
        // Hair direction (c, s); the intensity varies along its normal (−s, c).
        let mut img = ImageF32::zeros(size, size);
        for y in 0..size {
            for x in 0..size {
                let t = -s * x as f32 + c * y as f32;
                img.data[(y * size + x) as usize] =
                    0.5 + 0.5 * (2.0 * std::f32::consts::PI * t / period).sin();
            }
        }
        img
    }

    #[test]
    fn stripes_recover_their_angle_within_one_degree() {
        // The paper's fixed 19 px kernel, and the default (scaled: 5 px on this 64² image).
        for opts in [
            StructureTensorOptions::default().with_kernel_size(19),
            StructureTensorOptions::default(),
        ] {
            for step in 0..36 {
                let angle = step as f32 * 5.0;
                let img = stripes(angle, 64, 6.0);
                let o = structure_tensor_orientation(&img, None, &opts).unwrap();
                let i = (32 * 64 + 32) as usize;
                let [dx, dy] = o.direction[i];
                let got = dy.atan2(dx).to_degrees().rem_euclid(180.0);
                let err = (got - angle).rem_euclid(180.0);
                let err = err.min(180.0 - err);
                assert!(err < 1.0, "{opts:?} angle {angle}: got {got} (err {err})");
                assert!(o.coherence[i] > 0.9, "coherence {}", o.coherence[i]);
            }
        }
    }

    #[test]
    fn the_default_kernel_scales_with_the_view_width() {
        let d = StructureTensorOptions::default();
        let got: Vec<usize> = [64, 256, 384, 512, 1024]
            .map(|w| d.kernel_for_width(w).0)
            .to_vec();
        assert_eq!(got, [5, 19, 29, 39, 77]);
        // σ scales exactly: 19/6 px at 256, twice that at 512.
        assert!((d.kernel_for_width(256).1 - 19.0 / 6.0).abs() < 1e-6);
        assert!((d.kernel_for_width(512).1 - 19.0 / 3.0).abs() < 1e-5);
        // Tiny images keep a 3-tap kernel; an explicit σ scales alike.
        assert_eq!(d.kernel_for_width(8).0, 3);
        let s = d.clone().with_sigma(2.0);
        assert!((s.kernel_for_width(384).1 - 3.0).abs() < 1e-6);
        // A fixed kernel ignores the width.
        let f = d.clone().with_kernel_size(31);
        assert_eq!(f.kernel_for_width(384), (31, 31.0 / 6.0));
        assert_eq!(f.kernel_for_width(1024).0, 31);
        let r = d.with_scaled_kernel(31, 384);
        assert_eq!(r.kernel_for_width(384).0, 31);
        assert_eq!(r.kernel_for_width(512).0, 41);
    }

    #[test]
    fn kernel_options_round_trip_and_old_configs_read() {
        let o = StructureTensorOptions::default().with_scaled_kernel(21, 512);
        let j = serde_json::to_string(&o).unwrap();
        assert_eq!(
            serde_json::from_str::<StructureTensorOptions>(&j).unwrap(),
            o
        );
        let f = StructureTensorOptions::default().with_kernel_size(19);
        let j = serde_json::to_string(&f).unwrap();
        assert!(j.contains("\"fixed\""), "{j}");
        assert_eq!(
            serde_json::from_str::<StructureTensorOptions>(&j).unwrap(),
            f
        );
        // A config written before `scaling` existed gets the default scaling.
        let old: StructureTensorOptions = serde_json::from_str(r#"{"kernel_size": 19}"#).unwrap();
        assert_eq!(old, StructureTensorOptions::default());
    }

    #[test]
    fn scaled_kernels_that_outgrow_the_limit_are_errors() {
        let img = stripes(10.0, 64, 6.0);
        let big = StructureTensorOptions::default().with_scaled_kernel(201, 32);
        assert!(matches!(
            structure_tensor_orientation(&img, None, &big),
            Err(FieldError::InvalidOption { .. })
        ));
        let tiny_ref = StructureTensorOptions::default().with_scaled_kernel(19, 0);
        assert!(structure_tensor_orientation(&img, None, &tiny_ref).is_err());
    }

    #[test]
    fn flat_image_has_no_direction_and_bad_options_are_errors() {
        let img = ImageF32 {
            width: 16,
            height: 16,
            data: vec![0.3; 256],
        };
        let o =
            structure_tensor_orientation(&img, None, &StructureTensorOptions::default()).unwrap();
        assert!(o.coherence.iter().all(|c| *c == 0.0));
        let even = StructureTensorOptions::default().with_kernel_size(18);
        assert!(structure_tensor_orientation(&img, None, &even).is_err());
        assert!(
            structure_tensor_orientation(
                &img,
                Some(&[true; 3]),
                &StructureTensorOptions::default()
            )
            .is_err()
        );
    }

    #[test]
    fn guidance_keeps_stripes_and_drops_shading() {
        // Stripes on a strong horizontal shading ramp: the guidance image has the stripes'
        // orientation and no ramp.
        let mut img = stripes(30.0, 96, 5.0);
        for y in 0..96 {
            for x in 0..96 {
                let v = &mut img.data[y * 96 + x];
                *v = 0.2 * *v + 0.7 * x as f32 / 96.0;
            }
        }
        let g = classical_guidance(&img, None, &GuidanceOptions::default()).unwrap();
        let left: f32 = (20..40).map(|y| g.data[y * 96 + 20]).sum::<f32>() / 20.0;
        let right: f32 = (20..40).map(|y| g.data[y * 96 + 76]).sum::<f32>() / 20.0;
        assert!(
            (left - right).abs() < 0.1,
            "ramp survived: {left} vs {right}"
        );
        let o = structure_tensor_orientation(&g, None, &StructureTensorOptions::default()).unwrap();
        let [dx, dy] = o.direction[48 * 96 + 48];
        let got = dy.atan2(dx).to_degrees().rem_euclid(180.0);
        assert!((got - 30.0).abs() < 2.0, "got {got}");
    }
}
