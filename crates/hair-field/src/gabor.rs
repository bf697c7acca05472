//! 2D orientation per pixel with a bank of oriented Gabor filters (the estimator of the hair
//! literature: Paris et al. 2004, Chai et al. 2012), an alternative to the structure tensor.
//!
//! Filter `k` (of `n`) oscillates across the angle `θₖ = k·π/n`:
//!
//! `K_θ(u, v) = exp(−½ (ũ²/σx² + ṽ²/σy²)) · cos(2π ũ / λ)`,
//! `ũ = u cos θ + v sin θ`, `ṽ = −u sin θ + v cos θ`
//!
//! (even-symmetric, zero mean: its DC is subtracted so flat regions respond 0) and its odd
//! (sine) quadrature partner `K'_θ`. The response is the local energy
//! `F(θ) = √((K_θ ∗ I)² + (K'_θ ∗ I)²)` (independent of the stripe phase under the pixel); the hair runs along `θ̂ + 90°` where `θ̂` maximises `F` (refined between
//! bins by a parabola through the peak and its two neighbours). Confidence from the spread of
//! the responses: `c = 1 − mean_θ F / max_θ F ∈ [0, 1]` (0 for flat or isotropic texture).
//!
//! Cost: direct convolution, evaluated only inside the mask, `r = ⌈3 max(σx, σy)⌉`; a
//! coarse-to-fine search over the orientations evaluates ≈ `36 + 2·n/36` of the `n` filters
//! (both parities) per pixel: 180 orientations and the defaults below give ≈ 46 · 2 · 17² ≈ 27k
//! multiply-adds per pixel.

use rayon::prelude::*;

use crate::FieldError;
use crate::orient2d::{ImageF32, Orientation2d, check_image_and_mask};

/// Default number of orientations in `[0, π)` (1° bins, as in the hair literature).
pub const DEFAULT_ORIENTATIONS: usize = 180;
/// Default σ across the stripes.
///
/// # Units
/// Pixels.
pub const DEFAULT_SIGMA_X: f32 = 1.8;
/// Default σ along the stripes.
///
/// # Units
/// Pixels.
pub const DEFAULT_SIGMA_Y: f32 = 2.4;
/// Default wavelength of the cosine.
///
/// # Units
/// Pixels.
pub const DEFAULT_WAVELENGTH: f32 = 4.0;

/// Options of [`gabor_orientation`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
#[non_exhaustive]
pub struct GaborOptions {
    /// Number of orientations in `[0, π)` (2..=720; default [`DEFAULT_ORIENTATIONS`]).
    pub orientations: usize,
    /// σ across the stripes ([`DEFAULT_SIGMA_X`]).
    ///
    /// # Units
    /// Pixels.
    pub sigma_x: f32,
    /// σ along the stripes ([`DEFAULT_SIGMA_Y`]).
    ///
    /// # Units
    /// Pixels.
    pub sigma_y: f32,
    /// Wavelength λ ([`DEFAULT_WAVELENGTH`]).
    ///
    /// # Units
    /// Pixels.
    pub wavelength: f32,
}

impl Default for GaborOptions {
    fn default() -> Self {
        GaborOptions {
            orientations: DEFAULT_ORIENTATIONS,
            sigma_x: DEFAULT_SIGMA_X,
            sigma_y: DEFAULT_SIGMA_Y,
            wavelength: DEFAULT_WAVELENGTH,
        }
    }
}

impl GaborOptions {
    /// Sets the number of orientations.
    pub fn with_orientations(mut self, n: usize) -> Self {
        self.orientations = n;
        self
    }
    /// Sets σx and σy (pixels).
    pub fn with_sigmas(mut self, sigma_x: f32, sigma_y: f32) -> Self {
        self.sigma_x = sigma_x;
        self.sigma_y = sigma_y;
        self
    }
    /// Sets the wavelength λ (pixels).
    pub fn with_wavelength(mut self, wavelength: f32) -> Self {
        self.wavelength = wavelength;
        self
    }

    fn validate(&self) -> Result<(), FieldError> {
        if !(2..=720).contains(&self.orientations) {
            return Err(FieldError::option(
                "orientation.gabor.orientations",
                self.orientations,
                "2..=720",
            ));
        }
        for (name, v) in [
            ("sigma_x", self.sigma_x),
            ("sigma_y", self.sigma_y),
            ("wavelength", self.wavelength),
        ] {
            if !(v.is_finite() && (0.3..=32.0).contains(&v)) {
                return Err(FieldError::option(
                    format!("orientation.gabor.{name}"),
                    v,
                    "0.3..=32 pixels",
                ));
            }
        }
        Ok(())
    }
}

/// The bank: per orientation an even (cosine, zero mean) and an odd (sine) kernel of
/// `(2r+1)²` taps, row-major, padded to a multiple of 8 taps with zeros.
struct Bank {
    r: usize,
    even: Vec<Vec<f32>>,
    odd: Vec<Vec<f32>>,
}

fn padded_len(taps: usize) -> usize {
    taps.div_ceil(8) * 8
}

fn bank(opts: &GaborOptions) -> Bank {
    let r = (3.0 * opts.sigma_x.max(opts.sigma_y)).ceil() as usize;
    let side = 2 * r + 1;
    let n = opts.orientations;
    let (sx, sy) = (f64::from(opts.sigma_x), f64::from(opts.sigma_y));
    let lambda = f64::from(opts.wavelength);
    let mut even = Vec::with_capacity(n);
    let mut odd = Vec::with_capacity(n);
    for k in 0..n {
        let th = k as f64 * std::f64::consts::PI / n as f64;
        let (s, c) = th.sin_cos();
        let mut ke = Vec::with_capacity(side * side);
        let mut ko = Vec::with_capacity(side * side);
        for v in 0..side {
            for u in 0..side {
                let (u, v) = (u as f64 - r as f64, v as f64 - r as f64);
                let ut = u * c + v * s;
                let vt = -u * s + v * c;
                let g = (-0.5 * (ut * ut / (sx * sx) + vt * vt / (sy * sy))).exp();
                let ph = 2.0 * std::f64::consts::PI * ut / lambda;
                ke.push(g * ph.cos());
                ko.push(g * ph.sin());
            }
        }
        let mean = ke.iter().sum::<f64>() / ke.len() as f64;
        let mut ke: Vec<f32> = ke.into_iter().map(|v| (v - mean) as f32).collect();
        let mut ko: Vec<f32> = ko.into_iter().map(|v| v as f32).collect();
        ke.resize(padded_len(side * side), 0.0);
        ko.resize(padded_len(side * side), 0.0);
        even.push(ke);
        odd.push(ko);
    }
    Bank { r, even, odd }
}

/// `Σ a·b` over slices whose length is a multiple of 8 (eight lanes so it vectorises).
fn dot8(a: &[f32], b: &[f32]) -> f32 {
    let mut acc = [0.0f32; 8];
    for (ca, cb) in a.chunks_exact(8).zip(b.chunks_exact(8)) {
        for l in 0..8 {
            acc[l] += ca[l] * cb[l];
        }
    }
    acc.iter().sum()
}

/// Per-pixel orientation from the Gabor bank (see the module docs).
///
/// `mask` (optional, `width · height`) restricts the output to hair pixels; pixels outside it
/// are replaced by the mean of the pixels inside before filtering (so the silhouette edge
/// against a black background is damped) and get zero direction and confidence. Borders clamp
/// to the edge. The output has the conventions of [`Orientation2d`] (its `coherence` holds the
/// Gabor confidence).
pub fn gabor_orientation(
    image: &ImageF32,
    mask: Option<&[bool]>,
    opts: &GaborOptions,
) -> Result<Orientation2d, FieldError> {
    let (w, h) = check_image_and_mask(image, mask)?;
    opts.validate()?;
    let inside = |i: usize| mask.is_none_or(|m| m[i]);
    // Fill the outside with the inside mean.
    let (sum, cnt) = image
        .data
        .iter()
        .enumerate()
        .filter(|(i, _)| inside(*i))
        .fold((0.0f64, 0usize), |(s, c), (_, v)| {
            (s + f64::from(*v), c + 1)
        });
    let fill = if cnt > 0 {
        (sum / cnt as f64) as f32
    } else {
        0.0
    };
    let img: Vec<f32> = image
        .data
        .iter()
        .enumerate()
        .map(|(i, v)| if inside(i) { *v } else { fill })
        .collect();
    let b = bank(opts);
    let r = b.r as isize;
    let side = 2 * b.r + 1;
    let n = opts.orientations;
    // Coarse-to-fine search: responses at every `step`-th orientation (≈ 36 of them; the
    // angular response of the bank is ~15° wide, so it is smooth at that spacing), then every
    // orientation within one coarse step of the coarse maximum. Equal to the full search for a
    // unimodal response at a fraction of the cost; the mean for the confidence comes from the
    // coarse (uniform) subsample.
    let step = (n / 36).max(1);
    let response = |patch: &[f32], k: usize| -> f32 {
        let e = dot8(&b.even[k], patch);
        let o = dot8(&b.odd[k], patch);
        (e * e + o * o).sqrt()
    };
    let mut direction = vec![[0.0f32; 2]; w * h];
    let mut coherence = vec![0.0f32; w * h];
    direction
        .par_chunks_mut(w)
        .zip(coherence.par_chunks_mut(w))
        .enumerate()
        .for_each(|(y, (drow, crow))| {
            let mut patch = vec![0.0f32; padded_len(side * side)];
            let mut resp = vec![f32::NAN; n];
            for x in 0..w {
                if !inside(y * w + x) {
                    continue;
                }
                let (mut lo, mut hi) = (f32::MAX, f32::MIN);
                for dv in 0..side {
                    let yy = (y as isize + dv as isize - r).clamp(0, h as isize - 1) as usize;
                    let row = &img[yy * w..(yy + 1) * w];
                    for du in 0..side {
                        let xx = (x as isize + du as isize - r).clamp(0, w as isize - 1) as usize;
                        let v = row[xx];
                        patch[dv * side + du] = v;
                        lo = lo.min(v);
                        hi = hi.max(v);
                    }
                }
                if hi - lo <= 1e-6 {
                    continue; // flat window: no direction
                }
                resp.iter_mut().for_each(|v| *v = f32::NAN);
                let (mut kc, mut fc, mut sum, mut cnt) = (0usize, f32::MIN, 0.0f64, 0usize);
                for k in (0..n).step_by(step) {
                    let f = response(&patch, k);
                    resp[k] = f;
                    sum += f64::from(f);
                    cnt += 1;
                    if f > fc {
                        (kc, fc) = (k, f);
                    }
                }
                let mean = sum / cnt as f64;
                let (mut kmax, mut fmax) = (kc, fc);
                if step > 1 {
                    for d in 1..step {
                        for k in [(kc + d) % n, (kc + n - d) % n] {
                            let f = response(&patch, k);
                            resp[k] = f;
                            if f > fmax {
                                (kmax, fmax) = (k, f);
                            }
                        }
                    }
                }
                let mut at = |k: usize| {
                    if resp[k].is_nan() {
                        resp[k] = response(&patch, k);
                    }
                    f64::from(resp[k])
                };
                // Parabolic refinement on the circular (period π) response.
                let fl = at((kmax + n - 1) % n);
                let fr = at((kmax + 1) % n);
                let fm = f64::from(fmax);
                let den = fl - 2.0 * fm + fr;
                let off = if den < -1e-20 {
                    (0.5 * (fl - fr) / den).clamp(-0.5, 0.5)
                } else {
                    0.0
                };
                let theta = (kmax as f64 + off) * std::f64::consts::PI / n as f64
                    + std::f64::consts::FRAC_PI_2;
                let (mut dx, mut dy) = (theta.cos() as f32, theta.sin() as f32);
                if dy < 0.0 || (dy == 0.0 && dx < 0.0) {
                    dx = -dx;
                    dy = -dy;
                }
                drow[x] = [dx, dy];
                crow[x] = (1.0 - mean / fm).clamp(0.0, 1.0) as f32;
            }
        });
    Ok(Orientation2d {
        width: image.width,
        height: image.height,
        direction,
        coherence,
    })
}

/// Which 2D estimator reads the guidance images.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum OrientationMethod {
    /// The structure tensor (paper; [`crate::structure_tensor_orientation`]).
    #[default]
    StructureTensor,
    /// The Gabor filter bank ([`gabor_orientation`]).
    Gabor,
}

/// Options of [`estimate_orientation`]: the method and each method's options.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
#[non_exhaustive]
pub struct OrientationOptions {
    /// The estimator (default: structure tensor).
    pub method: OrientationMethod,
    /// Structure tensor options.
    pub structure_tensor: crate::StructureTensorOptions,
    /// Gabor bank options.
    pub gabor: GaborOptions,
}

impl OrientationOptions {
    /// Sets the method.
    pub fn with_method(mut self, method: OrientationMethod) -> Self {
        self.method = method;
        self
    }
    /// Sets the structure tensor options.
    pub fn with_structure_tensor(mut self, o: crate::StructureTensorOptions) -> Self {
        self.structure_tensor = o;
        self
    }
    /// Sets the Gabor options.
    pub fn with_gabor(mut self, o: GaborOptions) -> Self {
        self.gabor = o;
        self
    }
}

/// The 2D orientation of `image` by the method `opts.method` selects.
pub fn estimate_orientation(
    image: &ImageF32,
    mask: Option<&[bool]>,
    opts: &OrientationOptions,
) -> Result<Orientation2d, FieldError> {
    match opts.method {
        OrientationMethod::StructureTensor => {
            crate::structure_tensor_orientation(image, mask, &opts.structure_tensor)
        }
        OrientationMethod::Gabor => gabor_orientation(image, mask, &opts.gabor),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::orient2d::tests::stripes;

    fn angle_of(o: &Orientation2d, i: usize) -> f32 {
        let [dx, dy] = o.direction[i];
        dy.atan2(dx).to_degrees().rem_euclid(180.0)
    }

    fn err_deg(a: f32, b: f32) -> f32 {
        let e = (a - b).rem_euclid(180.0);
        e.min(180.0 - e)
    }

    #[test]
    fn gabor_recovers_stripe_angles_within_one_degree() {
        // A 20×20 image whose centre window sees no border; a mask covering all but a corner.
        let mut mask = vec![true; 400];
        mask[0] = false;
        let mut worst = 0.0f32;
        for step in 0..72 {
            // λ = 4 is the bank's wavelength; hair stripes of that period.
            let angle = step as f32 * 2.5 + 0.3;
            let o = gabor_orientation(
                &stripes(angle, 20, 4.0),
                Some(&mask),
                &GaborOptions::default(),
            )
            .unwrap();
            // Three pixels at different stripe phases.
            for (x, y) in [(10, 10), (9, 10), (10, 11)] {
                let i = y * 20 + x;
                let e = err_deg(angle_of(&o, i), angle);
                worst = worst.max(e);
                assert!(
                    e < 1.0,
                    "angle {angle} at ({x},{y}): got {} (err {e})",
                    angle_of(&o, i)
                );
                assert!(o.coherence[i] > 0.5, "confidence {}", o.coherence[i]);
            }
            assert_eq!(o.coherence[0], 0.0, "outside the mask");
            assert_eq!(o.direction[0], [0.0, 0.0], "outside the mask");
        }
        eprintln!("gabor stripes: worst error {worst:.3}°");
        assert!(worst < 1.0);
    }

    #[test]
    fn coarser_bank_and_other_periods_stay_within_two_degrees() {
        // 36 orientations (5° bins) with the parabolic refinement; stripes of period 6 px.
        let opts = GaborOptions::default().with_orientations(36);
        for step in 0..18 {
            let angle = step as f32 * 10.0 + 1.7;
            let img = stripes(angle, 24, 6.0);
            let o = gabor_orientation(&img, None, &opts).unwrap();
            let i = 12 * 24 + 12;
            let e = err_deg(angle_of(&o, i), angle);
            assert!(e < 2.0, "angle {angle}: err {e}");
        }
    }

    #[test]
    fn flat_image_has_no_confidence_bad_options_are_errors_and_dispatch_works() {
        let img = ImageF32 {
            width: 12,
            height: 12,
            data: vec![0.4; 144],
        };
        let o = gabor_orientation(&img, None, &GaborOptions::default()).unwrap();
        assert!(o.coherence.iter().all(|c| *c == 0.0));
        assert!(
            gabor_orientation(&img, None, &GaborOptions::default().with_orientations(1)).is_err()
        );
        assert!(
            gabor_orientation(
                &img,
                None,
                &GaborOptions::default().with_wavelength(f32::NAN)
            )
            .is_err()
        );
        assert!(gabor_orientation(&img, Some(&[true; 5]), &GaborOptions::default()).is_err());
        let stripes = stripes(40.0, 32, 5.0);
        let st = estimate_orientation(&stripes, None, &OrientationOptions::default()).unwrap();
        let gb = estimate_orientation(
            &stripes,
            None,
            &OrientationOptions::default()
                .with_method(OrientationMethod::Gabor)
                .with_gabor(GaborOptions::default().with_orientations(90)),
        )
        .unwrap();
        let i = 16 * 32 + 16;
        assert!(err_deg(angle_of(&st, i), 40.0) < 1.0);
        assert!(err_deg(angle_of(&gb, i), 40.0) < 1.5);
        // serde names of the method (config files).
        let o = OrientationOptions::default().with_method(OrientationMethod::Gabor);
        let json = serde_json::to_string(&o).unwrap();
        assert!(json.contains(r#""method":"gabor""#), "{json}");
        let back: OrientationOptions = serde_json::from_str(&json).unwrap();
        assert_eq!(back, o);
        let partial: OrientationOptions = serde_json::from_str(r#"{"method":"gabor"}"#).unwrap();
        assert_eq!(partial.gabor, GaborOptions::default());
    }
}
