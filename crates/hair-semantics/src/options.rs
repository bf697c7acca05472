//! [`SemanticsOptions`]: every threshold of the semantic stage, with documented defaults.

use serde::{Deserialize, Serialize};

use crate::error::SemanticsError;

/// Default [`SemanticsOptions::mark_min_coverage`].
pub const DEFAULT_MARK_MIN_COVERAGE: f32 = 0.25;
/// Default [`SemanticsOptions::mark_max_hue_deg`].
pub const DEFAULT_MARK_MAX_HUE_DEG: f32 = 20.0;
/// Default [`SemanticsOptions::speck_px`].
pub const DEFAULT_SPECK_PX: u32 = 12;
/// Default [`SemanticsOptions::min_parting_length_fraction`].
pub const DEFAULT_MIN_PARTING_LENGTH_FRACTION: f32 = 0.02;
/// Default [`SemanticsOptions::min_constrained_area_fraction`].
pub const DEFAULT_MIN_CONSTRAINED_AREA_FRACTION: f32 = 0.002;
/// Default [`SemanticsOptions::max_parting_fraction`].
pub const DEFAULT_MAX_PARTING_FRACTION: f32 = 0.2;
/// Default [`SemanticsOptions::max_constrained_fraction`].
pub const DEFAULT_MAX_CONSTRAINED_FRACTION: f32 = 0.9;
/// Default [`SemanticsOptions::max_foreign_fraction`].
pub const DEFAULT_MAX_FOREIGN_FRACTION: f32 = 0.5;
/// Default [`SemanticsOptions::blank_max_level`].
pub const DEFAULT_BLANK_MAX_LEVEL: f32 = 16.0;
/// Default [`SemanticsOptions::constrained_vote_threshold`].
pub const DEFAULT_CONSTRAINED_VOTE_THRESHOLD: f32 = 0.5;
/// Default [`SemanticsOptions::downsample_spacing`] (metres).
pub const DEFAULT_DOWNSAMPLE_SPACING: f32 = 0.002;
/// Default [`SemanticsOptions::link_distance`] (metres).
pub const DEFAULT_LINK_DISTANCE: f32 = 0.02;
/// Default [`SemanticsOptions::resample_spacing`] (metres).
pub const DEFAULT_RESAMPLE_SPACING: f32 = 0.005;
/// Default [`SemanticsOptions::smoothing_iterations`].
pub const DEFAULT_SMOOTHING_ITERATIONS: u32 = 2;
/// Default [`SemanticsOptions::min_parting_length`] (metres).
pub const DEFAULT_MIN_PARTING_LENGTH: f32 = 0.02;
/// Default [`SemanticsOptions::merge_max_angle_deg`] (paper: 15°).
pub const DEFAULT_MERGE_MAX_ANGLE_DEG: f32 = 15.0;
/// Default [`SemanticsOptions::merge_distance_edge_factor`] (paper: ½ median scalp edge).
pub const DEFAULT_MERGE_DISTANCE_EDGE_FACTOR: f32 = 0.5;
/// Default [`SemanticsOptions::barrier_extension`] (metres).
pub const DEFAULT_BARRIER_EXTENSION: f32 = 0.01;
/// Default [`SemanticsOptions::parting_band`] (metres).
pub const DEFAULT_PARTING_BAND: f32 = 0.005;
/// Default [`SemanticsOptions::min_constrained_vertex_fraction`].
pub const DEFAULT_MIN_CONSTRAINED_VERTEX_FRACTION: f32 = 0.002;
/// Default [`SemanticsOptions::max_hole_fraction`].
pub const DEFAULT_MAX_HOLE_FRACTION: f32 = 0.05;
/// Default [`SemanticsOptions::hint_side_angle_deg`].
pub const DEFAULT_HINT_SIDE_ANGLE_DEG: f32 = 30.0;
/// Default [`SemanticsOptions::hint_sweep_deg`].
pub const DEFAULT_HINT_SWEEP_DEG: [f32; 2] = [0.0, 110.0];
/// Default [`SemanticsOptions::default_hair_thickness`] (metres).
pub const DEFAULT_DEFAULT_HAIR_THICKNESS: f32 = 0.03;
/// Default [`SemanticsOptions::detector_band`] (metres).
pub const DEFAULT_DETECTOR_BAND: f32 = 0.01;
/// Default [`SemanticsOptions::detector_max_neck_ratio`].
pub const DEFAULT_DETECTOR_MAX_NECK_RATIO: f32 = 0.3;
/// Default [`SemanticsOptions::detector_min_confidence`].
pub const DEFAULT_DETECTOR_MIN_CONFIDENCE: f32 = 0.3;
/// Default [`SemanticsOptions::detector_max_start`] (metres).
pub const DEFAULT_DETECTOR_MAX_START: f32 = 0.06;
/// Default [`SemanticsOptions::detector_min_fraction`].
pub const DEFAULT_DETECTOR_MIN_FRACTION: f32 = 0.03;
/// Default [`SemanticsOptions::detector_min_start`] (metres).
pub const DEFAULT_DETECTOR_MIN_START: f32 = 0.02;

/// Default [`SemanticsOptions::gathering_max_scalp_distance`] (metres).
pub const DEFAULT_GATHERING_MAX_SCALP_DISTANCE: f32 = 0.04;
/// Default [`SemanticsOptions::gathering_footprint_tolerance`] (metres).
pub const DEFAULT_GATHERING_FOOTPRINT_TOLERANCE: f32 = 0.003;
/// Default [`SemanticsOptions::loose_seed_min_scalp_distance`] (metres).
pub const DEFAULT_LOOSE_SEED_MIN_SCALP_DISTANCE: f32 = 0.05;

/// Default [`SemanticsOptions::loose_flood_delay`] (metres).
pub const DEFAULT_LOOSE_FLOOD_DELAY: f32 = 0.1;

/// Default [`SemanticsOptions::min_group_relative_size`].
pub const DEFAULT_MIN_GROUP_RELATIVE_SIZE: f32 = 0.2;

/// Thresholds of overlay parsing, projection, parting fitting, regions, hints and the detector.
///
/// Marks are found by their chroma ([`crate::overlay`]): a blend of a pure mark colour with
/// coverage `a` over the grey render has mark coverage `a` and hue offset 0°. Levels are 8-bit
/// (0–255).
#[non_exhaustive]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SemanticsOptions {
    /// Minimum mark coverage of a parting (red) or constrained (blue) pixel: the pixel's
    /// chroma relative to the image's cast, projected on the pure mark's chroma, as a fraction
    /// of it (default [`DEFAULT_MARK_MIN_COVERAGE`]; see [`crate::overlay`]).
    pub mark_min_coverage: f32,
    /// Largest angle between a mark pixel's chroma (relative to the cast) and the pure mark's
    /// chroma in the Cb–Cr plane (default [`DEFAULT_MARK_MAX_HUE_DEG`]).
    ///
    /// # Units
    /// Degrees.
    pub mark_max_hue_deg: f32,
    /// Components (8-connected) with fewer pixels are specks and removed (default
    /// [`DEFAULT_SPECK_PX`]); in a parting overlay, a small component within `speck_px / 2`
    /// pixels of a kept one stays (a line drawn in pieces; see
    /// [`crate::overlay::remove_small_components_except_near`]).
    pub speck_px: u32,
    /// Parting skeleton strokes with fewer pixels than this fraction of the image diagonal are
    /// removed unless another stroke lies within that many pixels (a dotted line stays; see
    /// [`crate::overlay::remove_isolated_short_strokes`]; default
    /// [`DEFAULT_MIN_PARTING_LENGTH_FRACTION`]).
    pub min_parting_length_fraction: f32,
    /// Constrained components smaller than this fraction of the covered pixels are removed
    /// (default [`DEFAULT_MIN_CONSTRAINED_AREA_FRACTION`]).
    pub min_constrained_area_fraction: f32,
    /// A parting overlay with more red than this fraction of the covered pixels is dropped
    /// (default [`DEFAULT_MAX_PARTING_FRACTION`]).
    pub max_parting_fraction: f32,
    /// A constrained overlay with more blue than this fraction of the covered pixels is dropped
    /// (default [`DEFAULT_MAX_CONSTRAINED_FRACTION`]).
    pub max_constrained_fraction: f32,
    /// An overlay where more than this fraction of covered pixels is strongly coloured but not
    /// its own colour (e.g. an all-red constrained image) is dropped
    /// (default [`DEFAULT_MAX_FOREIGN_FRACTION`]).
    pub max_foreign_fraction: f32,
    /// An overlay whose covered pixels have a mean `max(r, g, b)` below this level is blank and
    /// dropped (default [`DEFAULT_BLANK_MAX_LEVEL`]).
    pub blank_max_level: f32,
    /// A vertex is constrained when at least this fraction of the views that see it (among
    /// views with a usable constrained overlay) call it blue
    /// (default [`DEFAULT_CONSTRAINED_VOTE_THRESHOLD`]).
    pub constrained_vote_threshold: f32,
    /// Voxel size for thinning the projected parting points (default
    /// [`DEFAULT_DOWNSAMPLE_SPACING`]).
    ///
    /// # Units
    /// Metres.
    pub downsample_spacing: f32,
    /// Parting points closer than this belong to one component (default [`DEFAULT_LINK_DISTANCE`]).
    ///
    /// # Units
    /// Metres.
    pub link_distance: f32,
    /// Spacing of the fitted parting polylines (default [`DEFAULT_RESAMPLE_SPACING`]).
    ///
    /// # Units
    /// Metres.
    pub resample_spacing: f32,
    /// Laplacian smoothing passes on fitted polylines (endpoints fixed)
    /// (default [`DEFAULT_SMOOTHING_ITERATIONS`]).
    pub smoothing_iterations: u32,
    /// Fitted partings shorter than this are dropped (default [`DEFAULT_MIN_PARTING_LENGTH`]).
    ///
    /// # Units
    /// Metres.
    pub min_parting_length: f32,
    /// Two partings merge only if their joining tangents differ by less than this
    /// (default [`DEFAULT_MERGE_MAX_ANGLE_DEG`]).
    ///
    /// # Units
    /// Degrees.
    pub merge_max_angle_deg: f32,
    /// Merge distance as a multiple of the median scalp edge length (default
    /// [`DEFAULT_MERGE_DISTANCE_EDGE_FACTOR`]); ignored when [`Self::merge_distance`] is set.
    pub merge_distance_edge_factor: f32,
    /// Explicit merge distance (endpoints closer than this may merge); `None` derives it from
    /// the scalp's median edge length (reported in the diagnostics).
    ///
    /// # Units
    /// Metres.
    pub merge_distance: Option<f32>,
    /// The barrier strip is prolonged beyond the outer parting curve by this much, so that graph
    /// edges running just outside the hair surface are cut too (default
    /// [`DEFAULT_BARRIER_EXTENSION`]).
    ///
    /// # Units
    /// Metres.
    pub barrier_extension: f32,
    /// Mesh vertices within this distance of a barrier are flagged as parting vertices
    /// (default [`DEFAULT_PARTING_BAND`]).
    ///
    /// # Units
    /// Metres.
    pub parting_band: f32,
    /// Constrained components with fewer vertices than this fraction of the mesh are removed
    /// (default [`DEFAULT_MIN_CONSTRAINED_VERTEX_FRACTION`]).
    pub min_constrained_vertex_fraction: f32,
    /// Holes (components of other labels enclosed by one region) up to this fraction of the
    /// mesh's vertices are filled (default [`DEFAULT_MAX_HOLE_FRACTION`]).
    pub max_hole_fraction: f32,
    /// Left/right hint partings lie in a plane offset sideways by this angle seen from the head
    /// centre (default [`DEFAULT_HINT_SIDE_ANGLE_DEG`]).
    ///
    /// # Units
    /// Degrees.
    pub hint_side_angle_deg: f32,
    /// Elevation range of a hint parting in its plane, from the front (0° = toward +Z) over the
    /// top (90° = +Y) toward the back (default [`DEFAULT_HINT_SWEEP_DEG`]).
    ///
    /// # Units
    /// Degrees.
    pub hint_sweep_deg: [f32; 2],
    /// Barrier height over the scalp where no outer hair surface is found along the normal
    /// (default [`DEFAULT_DEFAULT_HAIR_THICKNESS`]).
    ///
    /// # Units
    /// Metres.
    pub default_hair_thickness: f32,
    /// Distance band of the ponytail/bun detector's cross-section analysis
    /// (default [`DEFAULT_DETECTOR_BAND`]).
    ///
    /// # Units
    /// Metres.
    pub detector_band: f32,
    /// A detected structure's width (`√λ₂` of its points) must be below this multiple of the
    /// head radius
    /// (default [`DEFAULT_DETECTOR_MAX_NECK_RATIO`]).
    pub detector_max_neck_ratio: f32,
    /// Detections below this confidence are reported but not used
    /// (default [`DEFAULT_DETECTOR_MIN_CONFIDENCE`]).
    pub detector_min_confidence: f32,
    /// Smallest head distance at which the detector looks for a neck
    /// (default [`DEFAULT_DETECTOR_MIN_START`]).
    ///
    /// # Units
    /// Metres.
    pub detector_min_start: f32,
    /// Largest head distance at which a structure may separate from the hair mass: a tie sits
    /// near the head (default [`DEFAULT_DETECTOR_MAX_START`]).
    ///
    /// # Units
    /// Metres.
    pub detector_max_start: f32,
    /// Detected structures need at least this fraction of the hair vertices
    /// (default [`DEFAULT_DETECTOR_MIN_FRACTION`]).
    pub detector_min_fraction: f32,
    /// Gathering hair is combed over the scalp: a vertex can be gathering only when it lies
    /// within this distance of the scalp (default [`DEFAULT_GATHERING_MAX_SCALP_DISTANCE`]).
    ///
    /// # Units
    /// Metres.
    pub gathering_max_scalp_distance: f32,
    /// ... and when the scalp is (up to this tolerance) its closest part of the head, i.e. it
    /// lies inside the hairline's footprint (default
    /// [`DEFAULT_GATHERING_FOOTPRINT_TOLERANCE`]; only with a head mesh).
    ///
    /// # Units
    /// Metres.
    pub gathering_footprint_tolerance: f32,
    /// Hair below the tie and outside the footprint that reaches this far from the scalp is
    /// *hanging* loose hair; it claims the below-the-tie hair it connects to (default
    /// [`DEFAULT_LOOSE_SEED_MIN_SCALP_DISTANCE`]; see [`crate::partition`]'s gathering domain).
    ///
    /// # Units
    /// Metres.
    pub loose_seed_min_scalp_distance: f32,
    /// Head start of the gathering flood over a competing hanging-hair flood in
    /// [`crate::regions::label_regions_within`] (default [`DEFAULT_LOOSE_FLOOD_DELAY`]).
    /// [`crate::partition`] does not use it: hanging hair is decided before the gathering
    /// flood (the below-the-tie rule) and does not compete; the option exists so that
    /// configurations that set it parse and validate.
    ///
    /// # Units
    /// Metres.
    pub loose_flood_delay: f32,
    /// Constrained groups with fewer vertices than this fraction of the largest group are
    /// dropped (mask spill, stray blobs; default [`DEFAULT_MIN_GROUP_RELATIVE_SIZE`]).
    pub min_group_relative_size: f32,
}

impl Default for SemanticsOptions {
    fn default() -> Self {
        SemanticsOptions {
            mark_min_coverage: DEFAULT_MARK_MIN_COVERAGE,
            mark_max_hue_deg: DEFAULT_MARK_MAX_HUE_DEG,
            speck_px: DEFAULT_SPECK_PX,
            min_parting_length_fraction: DEFAULT_MIN_PARTING_LENGTH_FRACTION,
            min_constrained_area_fraction: DEFAULT_MIN_CONSTRAINED_AREA_FRACTION,
            max_parting_fraction: DEFAULT_MAX_PARTING_FRACTION,
            max_constrained_fraction: DEFAULT_MAX_CONSTRAINED_FRACTION,
            max_foreign_fraction: DEFAULT_MAX_FOREIGN_FRACTION,
            blank_max_level: DEFAULT_BLANK_MAX_LEVEL,
            constrained_vote_threshold: DEFAULT_CONSTRAINED_VOTE_THRESHOLD,
            downsample_spacing: DEFAULT_DOWNSAMPLE_SPACING,
            link_distance: DEFAULT_LINK_DISTANCE,
            resample_spacing: DEFAULT_RESAMPLE_SPACING,
            smoothing_iterations: DEFAULT_SMOOTHING_ITERATIONS,
            min_parting_length: DEFAULT_MIN_PARTING_LENGTH,
            merge_max_angle_deg: DEFAULT_MERGE_MAX_ANGLE_DEG,
            merge_distance_edge_factor: DEFAULT_MERGE_DISTANCE_EDGE_FACTOR,
            merge_distance: None,
            barrier_extension: DEFAULT_BARRIER_EXTENSION,
            parting_band: DEFAULT_PARTING_BAND,
            min_constrained_vertex_fraction: DEFAULT_MIN_CONSTRAINED_VERTEX_FRACTION,
            max_hole_fraction: DEFAULT_MAX_HOLE_FRACTION,
            hint_side_angle_deg: DEFAULT_HINT_SIDE_ANGLE_DEG,
            hint_sweep_deg: DEFAULT_HINT_SWEEP_DEG,
            default_hair_thickness: DEFAULT_DEFAULT_HAIR_THICKNESS,
            detector_band: DEFAULT_DETECTOR_BAND,
            detector_max_neck_ratio: DEFAULT_DETECTOR_MAX_NECK_RATIO,
            detector_min_confidence: DEFAULT_DETECTOR_MIN_CONFIDENCE,
            detector_min_start: DEFAULT_DETECTOR_MIN_START,
            detector_max_start: DEFAULT_DETECTOR_MAX_START,
            detector_min_fraction: DEFAULT_DETECTOR_MIN_FRACTION,
            gathering_max_scalp_distance: DEFAULT_GATHERING_MAX_SCALP_DISTANCE,
            gathering_footprint_tolerance: DEFAULT_GATHERING_FOOTPRINT_TOLERANCE,
            loose_seed_min_scalp_distance: DEFAULT_LOOSE_SEED_MIN_SCALP_DISTANCE,
            loose_flood_delay: DEFAULT_LOOSE_FLOOD_DELAY,
            min_group_relative_size: DEFAULT_MIN_GROUP_RELATIVE_SIZE,
        }
    }
}

hair_mesh::setters! {
    SemanticsOptions {
        with_mark_min_coverage: mark_min_coverage: f32,
        with_mark_max_hue_deg: mark_max_hue_deg: f32,
        with_speck_px: speck_px: u32,
        with_min_parting_length_fraction: min_parting_length_fraction: f32,
        with_min_constrained_area_fraction: min_constrained_area_fraction: f32,
        with_max_parting_fraction: max_parting_fraction: f32,
        with_max_constrained_fraction: max_constrained_fraction: f32,
        with_max_foreign_fraction: max_foreign_fraction: f32,
        with_blank_max_level: blank_max_level: f32,
        with_constrained_vote_threshold: constrained_vote_threshold: f32,
        with_downsample_spacing: downsample_spacing: f32,
        with_link_distance: link_distance: f32,
        with_resample_spacing: resample_spacing: f32,
        with_smoothing_iterations: smoothing_iterations: u32,
        with_min_parting_length: min_parting_length: f32,
        with_merge_max_angle_deg: merge_max_angle_deg: f32,
        with_merge_distance_edge_factor: merge_distance_edge_factor: f32,
        with_merge_distance: merge_distance: Option<f32>,
        with_barrier_extension: barrier_extension: f32,
        with_parting_band: parting_band: f32,
        with_min_constrained_vertex_fraction: min_constrained_vertex_fraction: f32,
        with_max_hole_fraction: max_hole_fraction: f32,
        with_hint_side_angle_deg: hint_side_angle_deg: f32,
        with_hint_sweep_deg: hint_sweep_deg: [f32; 2],
        with_default_hair_thickness: default_hair_thickness: f32,
        with_detector_band: detector_band: f32,
        with_detector_max_neck_ratio: detector_max_neck_ratio: f32,
        with_detector_min_confidence: detector_min_confidence: f32,
        with_detector_min_start: detector_min_start: f32,
        with_detector_max_start: detector_max_start: f32,
        with_detector_min_fraction: detector_min_fraction: f32,
        with_gathering_max_scalp_distance: gathering_max_scalp_distance: f32,
        with_gathering_footprint_tolerance: gathering_footprint_tolerance: f32,
        with_loose_seed_min_scalp_distance: loose_seed_min_scalp_distance: f32,
        with_loose_flood_delay: loose_flood_delay: f32,
        with_min_group_relative_size: min_group_relative_size: f32,
    }
}

impl SemanticsOptions {
    /// Checks every field's range.
    ///
    /// # Errors
    /// [`SemanticsError::InvalidOption`] naming the first bad field.
    pub fn validate(&self) -> Result<(), SemanticsError> {
        let positive: [(&'static str, f32); 11] = [
            (
                "gathering_max_scalp_distance",
                self.gathering_max_scalp_distance,
            ),
            (
                "loose_seed_min_scalp_distance",
                self.loose_seed_min_scalp_distance,
            ),
            ("downsample_spacing", self.downsample_spacing),
            ("link_distance", self.link_distance),
            ("resample_spacing", self.resample_spacing),
            ("merge_max_angle_deg", self.merge_max_angle_deg),
            ("parting_band", self.parting_band),
            ("detector_band", self.detector_band),
            ("detector_max_neck_ratio", self.detector_max_neck_ratio),
            ("default_hair_thickness", self.default_hair_thickness),
            (
                "merge_distance_edge_factor",
                self.merge_distance_edge_factor,
            ),
        ];
        for (option, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(SemanticsError::InvalidOption {
                    option,
                    reason: format!("must be positive and finite, got {v}"),
                });
            }
        }
        let fractions: [(&'static str, f32); 11] = [
            ("mark_min_coverage", self.mark_min_coverage),
            ("min_group_relative_size", self.min_group_relative_size),
            ("detector_min_fraction", self.detector_min_fraction),
            (
                "min_parting_length_fraction",
                self.min_parting_length_fraction,
            ),
            (
                "min_constrained_area_fraction",
                self.min_constrained_area_fraction,
            ),
            ("max_parting_fraction", self.max_parting_fraction),
            ("max_constrained_fraction", self.max_constrained_fraction),
            ("max_foreign_fraction", self.max_foreign_fraction),
            (
                "constrained_vote_threshold",
                self.constrained_vote_threshold,
            ),
            (
                "min_constrained_vertex_fraction",
                self.min_constrained_vertex_fraction,
            ),
            ("max_hole_fraction", self.max_hole_fraction),
        ];
        for (option, v) in fractions {
            if !(0.0..=1.0).contains(&v) {
                return Err(SemanticsError::InvalidOption {
                    option,
                    reason: format!("must be a fraction in [0, 1], got {v}"),
                });
            }
        }
        if !(self.mark_max_hue_deg.is_finite() && (0.0..=90.0).contains(&self.mark_max_hue_deg)) {
            return Err(SemanticsError::InvalidOption {
                option: "mark_max_hue_deg",
                reason: format!("must be in [0, 90] degrees, got {}", self.mark_max_hue_deg),
            });
        }
        let levels: [(&'static str, f32); 1] = [("blank_max_level", self.blank_max_level)];
        for (option, v) in levels {
            if !(0.0..=255.0).contains(&v) {
                return Err(SemanticsError::InvalidOption {
                    option,
                    reason: format!("must be an 8-bit level in [0, 255], got {v}"),
                });
            }
        }
        let nonneg: [(&'static str, f32); 7] = [
            ("loose_flood_delay", self.loose_flood_delay),
            (
                "gathering_footprint_tolerance",
                self.gathering_footprint_tolerance,
            ),
            ("detector_max_start", self.detector_max_start),
            ("min_parting_length", self.min_parting_length),
            ("barrier_extension", self.barrier_extension),
            ("detector_min_start", self.detector_min_start),
            ("detector_min_confidence", self.detector_min_confidence),
        ];
        for (option, v) in nonneg {
            if !(v.is_finite() && v >= 0.0) {
                return Err(SemanticsError::InvalidOption {
                    option,
                    reason: format!("must be finite and ≥ 0, got {v}"),
                });
            }
        }
        if let Some(d) = self.merge_distance
            && !(d.is_finite() && d >= 0.0)
        {
            return Err(SemanticsError::InvalidOption {
                option: "merge_distance",
                reason: format!("must be finite and ≥ 0 metres, got {d}"),
            });
        }
        let [a, b] = self.hint_sweep_deg;
        if !(a.is_finite() && b.is_finite() && a < b) {
            return Err(SemanticsError::InvalidOption {
                option: "hint_sweep_deg",
                reason: format!("must be an increasing pair of degrees, got [{a}, {b}]"),
            });
        }
        if !self.hint_side_angle_deg.is_finite() || self.hint_side_angle_deg.abs() >= 90.0 {
            return Err(SemanticsError::InvalidOption {
                option: "hint_side_angle_deg",
                reason: format!(
                    "must be in (-90, 90) degrees, got {}",
                    self.hint_side_angle_deg
                ),
            });
        }
        Ok(())
    }
}
