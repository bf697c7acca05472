//! Which image a view's direction evidence comes from ([`Guidance`]), and its 2D orientation.

use image::RgbImage;

use crate::{FieldError, GuidanceOptions, ImageF32, Orientation2d, OrientationOptions};

/// Where the surface direction evidence comes from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Guidance {
    /// The LMM's `gray.png` where a view has one, the classical cue elsewhere (default).
    #[default]
    Auto,
    /// Only the LMM's `gray.png`; views without one give no evidence.
    Lmm,
    /// The classical cue only: difference of Gaussians + local contrast of the grey render.
    Classical,
    /// The structure tensor of the aligned input's colours (its base-colour texture or vertex
    /// colours) rendered in each view: the strand-like streaks image-to-3D models paint on
    /// hair. Views without a textured render (hair cards, inputs without colours) give no
    /// evidence.
    Texture,
    /// The surface's minimum principal curvature direction (no images; [`crate::curvature_field`]).
    Curvature,
}

/// A view's images for [`view_orientation`].
#[derive(Clone, Copy, Debug)]
pub struct CueImages<'a> {
    /// The LMM's line art, when the view has one.
    pub gray: Option<&'a ImageF32>,
    /// The untextured grey render (the classical cue's input).
    pub render: &'a RgbImage,
    /// The textured render of the input, when it has colours.
    pub texture: Option<&'a RgbImage>,
    /// Pixels the input itself covers (the texture cue must not see the background behind it);
    /// `None`: every pixel of `mask`.
    pub shown: Option<&'a [bool]>,
}

/// A view's direction evidence: the 2D orientation, the guidance image it was read from and
/// the cue's name (`gray.png`, `classical`, `texture`).
#[derive(Clone, Debug)]
pub struct ViewCue {
    /// Per-pixel orientation of the guidance image.
    pub orientation: Orientation2d,
    /// The guidance image.
    pub source: ImageF32,
    /// Which cue: `gray.png`, `classical` or `texture`.
    pub cue: &'static str,
}

/// The direction evidence of one view under `guidance`, inside `mask` (the hair's pixels):
/// the LMM's line art (`Auto` where present, `Lmm`), the classical cue of the grey render
/// (`Auto` elsewhere, `Classical`), or the textured render (`Texture`, masked to the input's
/// own pixels). `Ok(None)`: the view gives no evidence (`Lmm` without line art, `Texture`
/// without a textured render, `Curvature`, which reads no image).
///
/// # Errors
/// Bad options or an image of another size than the mask, as [`FieldError`].
pub fn view_orientation(
    guidance: Guidance,
    images: &CueImages<'_>,
    mask: &[bool],
    classical: &GuidanceOptions,
    orientation: &OrientationOptions,
) -> Result<Option<ViewCue>, FieldError> {
    let mut mask = mask.to_vec();
    if guidance == Guidance::Texture
        && let Some(shown) = images.shown
    {
        for (m, v) in mask.iter_mut().zip(shown) {
            *m &= *v;
        }
    }
    let rgb = |img: &RgbImage| ImageF32::from_dynamic(&image::DynamicImage::ImageRgb8(img.clone()));
    let source = match (guidance, images.gray) {
        (Guidance::Curvature, _) | (Guidance::Lmm, None) => None,
        (Guidance::Auto | Guidance::Lmm, Some(g)) => Some((g.clone(), "gray.png")),
        (Guidance::Texture, _) => images.texture.map(|t| (rgb(t), "texture")),
        (Guidance::Auto | Guidance::Classical, _) => Some((
            crate::classical_guidance(&rgb(images.render), Some(&mask), classical)?,
            "classical",
        )),
    };
    let Some((source, cue)) = source else {
        return Ok(None);
    };
    let orientation = crate::estimate_orientation(&source, Some(&mask), orientation)?;
    Ok(Some(ViewCue {
        orientation,
        source,
        cue,
    }))
}
