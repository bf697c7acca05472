//! The whole first stage, [`hair_volume_from_full`]: from an image-to-3D mesh in any frame to
//! Ω in the bust frame.

use crate::subtract::{HairLabels, subtract_labelled};
use crate::{
    AlignError, AlignOptions, Alignment, BustRef, CanonicalFrame, CanonicalOptions, HairRegion,
    HairRegionOptions, HairVolume, LandmarkInput, LandmarkSource, Landmarks, OmegaCleanup,
    ScalpPriorOptions, ScalpPriorReport, Similarity, SubtractOptions, align, back_project,
    canonical, canonical_frame, prior, region, repair,
};
use glam::Vec3;
use hair_mesh::TriMesh;

/// How [`hair_volume_from_full`] finds the frame of its input.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FrameSearch {
    /// Any frame, any extent: [`canonical_frame`] finds up, facing, scale and the head, and
    /// the mesh is cropped to the bust's extent before the hair region and the bust ICP.
    #[default]
    Canonical,
    /// The mesh is a head (and neck) already roughly upright in its own frame (+Y up, face
    /// toward +Z, any scale, tilts of ±20°): the bust ICP starts from bounding-box guesses.
    Upright,
}

/// Options of [`hair_volume_from_full`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
#[non_exhaustive]
pub struct FromFullOptions {
    /// How the input's frame is found.
    pub frame: FrameSearch,
    /// Canonical-frame options ([`FrameSearch::Canonical`]).
    pub canonical: CanonicalOptions,
    /// Hair region options.
    pub region: HairRegionOptions,
    /// The scalp prior that tells hair from beards, brows and shirts of the hair's colour.
    pub scalp_prior: ScalpPriorOptions,
    /// Alignment options.
    pub align: AlignOptions,
    /// Subtraction options.
    pub subtract: SubtractOptions,
    /// Before the subtraction, vertices of the aligned mesh are clustered in cubes of
    /// `sdf_cell_voxels · subtract.voxel` ([`repair::cluster_vertices`]; default
    /// [`DEFAULT_SDF_CELL_VOXELS`], 0 = off): a 1M-face LRM mesh is far finer than the SDF grid.
    pub sdf_cell_voxels: f32,
    /// The subtraction grid covers the aligned hair region's bounding box grown by
    /// `hair_box_margin_voxels · subtract.voxel` on every side ([`subtract_bust_within`];
    /// default [`DEFAULT_HAIR_BOX_MARGIN_VOXELS`]); `None` = the whole aligned mesh's box
    /// ([`subtract_bust`]).
    pub hair_box_margin_voxels: Option<f32>,
}

/// Default [`FromFullOptions::hair_box_margin_voxels`], in subtraction voxels.
pub const DEFAULT_HAIR_BOX_MARGIN_VOXELS: f32 = 4.0;

/// Default clustering cell of [`FromFullOptions::sdf_cell_voxels`], in subtraction voxels.
/// Coarser cells barely move Ω (0.75: within 0.5 % on the LRM-like cases; 1.0 loses 1–1.5 %
/// of ringlets and spikes) and save a tenth of the 1M-face stage, but they move the demo's
/// ponytail F1@2 mm by up to 0.09 through the strands that reach the tie: not worth it.
pub const DEFAULT_SDF_CELL_VOXELS: f32 = 0.5;

impl Default for FromFullOptions {
    fn default() -> Self {
        FromFullOptions {
            frame: FrameSearch::default(),
            canonical: CanonicalOptions::default(),
            region: HairRegionOptions::default(),
            scalp_prior: ScalpPriorOptions::default(),
            align: AlignOptions::default(),
            subtract: SubtractOptions::default(),
            sdf_cell_voxels: DEFAULT_SDF_CELL_VOXELS,
            hair_box_margin_voxels: Some(DEFAULT_HAIR_BOX_MARGIN_VOXELS),
        }
    }
}

impl FromFullOptions {
    /// Sets [`FromFullOptions::frame`].
    pub fn with_frame(mut self, v: FrameSearch) -> Self {
        self.frame = v;
        self
    }
    /// Sets [`FromFullOptions::canonical`].
    pub fn with_canonical(mut self, v: CanonicalOptions) -> Self {
        self.canonical = v;
        self
    }
    /// Sets [`FromFullOptions::region`].
    pub fn with_region(mut self, v: HairRegionOptions) -> Self {
        self.region = v;
        self
    }
    /// Sets [`FromFullOptions::scalp_prior`].
    pub fn with_scalp_prior(mut self, v: ScalpPriorOptions) -> Self {
        self.scalp_prior = v;
        self
    }
    /// Sets [`FromFullOptions::align`].
    pub fn with_align(mut self, v: AlignOptions) -> Self {
        self.align = v;
        self
    }
    /// Sets [`FromFullOptions::sdf_cell_voxels`].
    pub fn with_sdf_cell_voxels(mut self, v: f32) -> Self {
        self.sdf_cell_voxels = v;
        self
    }
    /// Sets [`FromFullOptions::hair_box_margin_voxels`] (`None` = the whole mesh's box).
    pub fn with_hair_box_margin_voxels(mut self, v: Option<f32>) -> Self {
        self.hair_box_margin_voxels = v;
        self
    }
    /// Sets [`FromFullOptions::subtract`].
    pub fn with_subtract(mut self, v: SubtractOptions) -> Self {
        self.subtract = v;
        self
    }
}

/// What [`hair_volume_from_full`] produced.
#[derive(Clone, Debug)]
pub struct FromFull {
    /// Ω in the bust frame, its scalp labels, volume and scalp coverage.
    pub volume: HairVolume,
    /// The hair region on the input mesh after the scalp prior: `hair` per input vertex,
    /// `welded` the input welded (its frame), `welded_hair` per welded vertex; the colour
    /// centroids and component counts are those of the head's 2-means.
    pub region: HairRegion,
    /// The alignment input → bust frame (canonical frame and bust ICP composed).
    pub alignment: Alignment,
    /// The canonical frame found ([`FrameSearch::Canonical`]).
    pub frame: Option<CanonicalFrame>,
    /// What the scalp prior kept and excluded.
    pub prior: ScalpPriorReport,
    /// What the clean-up of Ω removed.
    pub cleanup: OmegaCleanup,
    /// What was subtracted: the input welded ([`HairRegion::welded`]), consistently re-oriented
    /// ([`repair::orient_outward`]) and moved into the bust frame, with its attributes (colours,
    /// UVs, texture).
    pub aligned: TriMesh,
    /// Faces the orientation repair flipped.
    pub flipped_faces: usize,
}

/// The whole stage: frame ([`canonical_frame`], crop) → [`hair_region`] → [`align_to_bust`] →
/// [`scalp_prior`] → `Ω = aligned \ bust` within the hair region's box, where the nearest
/// input surface is hair, in pieces that touch the scalp; Ω's scalp labels, volume and scalp
/// coverage.
///
/// `landmarks` are in the input's frame (points, or views whose cameras see the input).
///
/// # Errors
/// [`AlignError::NoColours`], [`AlignError::NoHair`] (no hair told apart, or none connected to
/// the scalp), [`AlignError::NotAHead`] (no face found: a cube, a chair, a head seen from the
/// back), [`AlignError::EmptyHair`] / [`AlignError::NoScalpContact`] (the hair does not reach
/// the scalp), [`AlignError::Grid`], [`AlignError::InvalidOption`].
pub fn hair_volume_from_full(
    full: &TriMesh,
    bust: &BustRef,
    landmarks: LandmarkInput,
    opts: &FromFullOptions,
) -> Result<FromFull, AlignError> {
    if full.colors().is_none() && (full.uvs().is_none() || full.texture().is_none()) {
        return Err(AlignError::NoColours {
            has_uvs: full.uvs().is_some(),
            has_texture: full.texture().is_some(),
        });
    }
    // Landmarks given on views are resolved on the input itself, in its frame (and reported
    // as coming from the views).
    let from_views = matches!(landmarks, LandmarkInput::Views(_));
    let landmarks = match landmarks {
        LandmarkInput::Views(v) => {
            let pts = back_project(full, &v)?;
            match (pts[0], pts[1]) {
                (Some(left_eye), Some(right_eye)) => LandmarkInput::Points(Landmarks {
                    left_eye,
                    right_eye,
                    nose_tip: pts[2],
                    chin: pts[3],
                }),
                _ => LandmarkInput::None,
            }
        }
        other => other,
    };
    let (lo, hi) = full.bounding_box();
    let diag = (hi - lo).length();
    let (welded, remap) =
        hair_mesh::topology::weld_vertices(full, opts.region.weld_relative.max(0.0) * diag)?;
    // The head (cropped to the bust's extent) is what the colour seeds, the 2-means and the bust
    // ICP see; hair below the crop (long hair down the back) comes back with the whole mesh.
    let (frame, to_coarse, head) = match opts.frame {
        FrameSearch::Upright => (None, Similarity::IDENTITY, welded.clone()),
        FrameSearch::Canonical => {
            let frame = canonical_frame(&welded, bust, &opts.canonical)?;
            let coarse = frame.similarity.apply_mesh(&welded);
            let (head, _) =
                canonical::crop_below(&coarse, frame.crop_below_y_m, &frame.ignored_faces)?;
            let sim = frame.similarity;
            (Some(frame), sim, head)
        }
    };
    let landmarks = match landmarks {
        LandmarkInput::Points(l) => LandmarkInput::Points(Landmarks {
            left_eye: to_coarse.apply(l.left_eye),
            right_eye: to_coarse.apply(l.right_eye),
            nose_tip: l.nose_tip.map(|p| to_coarse.apply(p)),
            chin: l.chin.map(|p| to_coarse.apply(p)),
        }),
        other => other,
    };
    // The head is welded already: the region's weld must not merge further.
    let region_opts = opts.region.clone().with_weld_relative(0.0);
    let skin = match frame {
        Some(_) => region::SkinSeeds::BustFrame(bust),
        None => region::SkinSeeds::Relative,
    };
    let head_region = region::hair_region_seeded(&head, &region_opts, skin)?;
    let start = match frame {
        Some(_) => align::Start::Given(Similarity::IDENTITY),
        None => align::Start::BoundingBox,
    };
    let mut alignment =
        align::align_to_bust_from(&head, &head_region, bust, landmarks, start, &opts.align)?;
    alignment.similarity = alignment.similarity.after(&to_coarse);
    if from_views && alignment.landmark_source == LandmarkSource::Points {
        alignment.landmark_source = LandmarkSource::Views;
    }
    drop(head);
    // The whole welded input in the bust frame, labelled by the head's two colour centroids.
    let coloured =
        region::colour_labels(&welded, head_region.hair_colour, head_region.skin_colour)?;
    let (oriented, flipped_faces) = repair::orient_outward(&welded)?;
    let aligned = alignment.similarity.apply_mesh(&oriented);
    drop(oriented);
    let (aligned_hair, prior) = prior::scalp_prior(&aligned, &coloured, bust, &opts.scalp_prior)?;
    if prior.hair == 0 {
        return Err(AlignError::NoHair {
            reason: format!(
                "{} vertices have the hair's colour but none is connected to the scalp ({} on the beard zone, {} on the torso, {} elsewhere); is the head bald?",
                prior.coloured, prior.beard, prior.torso, prior.unconnected
            ),
        });
    }
    let thin = repair::cluster_vertices(&aligned, opts.sdf_cell_voxels * opts.subtract.voxel)?;
    let bounds = match opts.hair_box_margin_voxels {
        Some(m) => {
            let (lo, hi) = aligned
                .positions()
                .iter()
                .zip(&aligned_hair)
                .filter(|(_, h)| **h)
                .fold(
                    (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
                    |(lo, hi), (p, _)| (lo.min(*p), hi.max(*p)),
                );
            let pad = Vec3::splat(m.max(0.0) * opts.subtract.voxel);
            (lo - pad, hi + pad)
        }
        None => thin.bounding_box(),
    };
    let labels = HairLabels::new(aligned.positions(), &aligned_hair);
    let (volume, cleanup) = subtract_labelled(
        &thin,
        bust,
        bounds,
        &labels,
        &opts.subtract,
        opts.scalp_prior.bridge_m,
    )?;
    let hair: Vec<bool> = remap.iter().map(|&w| aligned_hair[w as usize]).collect();
    let share = hair.iter().filter(|h| **h).count() as f64 / hair.len().max(1) as f64;
    let region = HairRegion {
        hair,
        weld_remap: remap,
        welded,
        welded_hair: aligned_hair.clone(),
        share,
        ..head_region
    };
    Ok(FromFull {
        volume,
        region,
        alignment,
        frame,
        prior,
        cleanup,
        aligned,
        flipped_faces,
    })
}
