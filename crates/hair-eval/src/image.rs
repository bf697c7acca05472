//! Image metrics from a view: silhouette IoU and 2D orientation error (docs/design.md §4).
//!
//! Both grooms are drawn by `hair_render`'s strand rasterizer with the same camera and
//! [`StrandOptions`]. The silhouette is `alpha > mask_threshold`;
//! `IoU = |A ∩ B| / |A ∪ B|` (1 when both are empty). The 2D orientation error is the mean over
//! `A ∩ B` of the unoriented angle `acos |d_A · d_B|` between the rasterizer's per-pixel
//! image-space strand directions (the projected tangent of the nearest segment).
//!
//! The paper compares **Gabor** orientation maps of the two renders; we use the rasterizer's
//! exact 2D directions instead (no filter, no ambiguity on thin strands), so numbers are not
//! directly comparable with the paper's 32.6°.

use hair_groom::Groom;
use hair_render::{Camera, StrandOptions, Strands, rasterize_strands};
use serde::{Deserialize, Serialize};

use crate::EvalError;
use crate::stats::{MeanP90, mean_p90};

/// Default silhouette threshold on strand coverage.
pub const DEFAULT_MASK_THRESHOLD: f32 = 0.25;

/// Metrics of one view.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ImageMetrics {
    /// Silhouette intersection over union, in `[0, 1]`.
    pub iou: f64,
    /// Pixels in the predicted silhouette.
    pub pred_pixels: usize,
    /// Pixels in the reference silhouette.
    pub reference_pixels: usize,
    /// Pixels in both.
    pub intersection_pixels: usize,
    /// Unoriented 2D orientation error over the intersection, degrees (zeros when the
    /// intersection is empty).
    pub orientation_deg: MeanP90,
}

/// Silhouette IoU and 2D orientation error of `pred` vs `reference` seen by `camera`.
///
/// # Errors
/// [`EvalError::Render`] for an invalid camera or strand options, [`EvalError::BadOption`]
/// for a mask threshold outside `[0, 1)`.
pub fn image_metrics(
    pred: &Groom,
    reference: &Groom,
    camera: &Camera,
    strand_options: &StrandOptions,
    mask_threshold: f32,
) -> Result<ImageMetrics, EvalError> {
    if !(0.0..1.0).contains(&mask_threshold) {
        return Err(EvalError::BadOption {
            name: "mask_threshold",
            value: f64::from(mask_threshold),
            expected: "a coverage threshold in [0, 1)",
        });
    }
    let draw = |g: &Groom| -> Result<_, EvalError> {
        let s = Strands::new(g.points(), g.offsets())?;
        Ok(rasterize_strands(&s, camera, None, strand_options)?)
    };
    let a = draw(pred)?;
    let b = draw(reference)?;
    let (ma, mb) = (a.mask(mask_threshold), b.mask(mask_threshold));
    let mut inter = 0usize;
    let mut union = 0usize;
    let mut angles = Vec::new();
    for i in 0..ma.len() {
        if ma[i] || mb[i] {
            union += 1;
        }
        if ma[i] && mb[i] {
            inter += 1;
            let c = f64::from(a.orientation[i].dot(b.orientation[i]).abs());
            angles.push(c.min(1.0).acos().to_degrees());
        }
    }
    Ok(ImageMetrics {
        iou: if union == 0 {
            1.0
        } else {
            inter as f64 / union as f64
        },
        pred_pixels: ma.iter().filter(|&&m| m).count(),
        reference_pixels: mb.iter().filter(|&&m| m).count(),
        intersection_pixels: inter,
        orientation_deg: mean_p90(&mut angles),
    })
}
